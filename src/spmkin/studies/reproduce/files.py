"""The files of a run besides the report: each figure as PNG and SVG (:func:`save_figure`) and
the raw data of each study as CSV or JSON (``write_*``), shared with ``spmkin study``."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from ..accuracy import AccuracyResult
from ..maps import MapResult
from ..stats import Interval
from ..trajectory import TrajectoryResult
from ..workspace import WorkspaceMaps
from .measures import error_intervals
from .options import DEG


def save_figure(fig, out_dir: Path, name: str) -> Path:
    """PNG (embedded in the HTML) and SVG (heat maps rasterised inside, so it stays small).

    Examples
    --------
    >>> import tempfile
    >>> from matplotlib.figure import Figure
    >>> out = Path(tempfile.mkdtemp()); (out / "figures").mkdir()
    >>> save_figure(Figure(figsize=(1, 1), dpi=20), out, "blank").name
    'blank.png'
    >>> first = (out / "figures" / "blank.svg").read_bytes()
    >>> _ = save_figure(Figure(figsize=(1, 1), dpi=20), out, "blank")
    >>> (out / "figures" / "blank.svg").read_bytes() == first  # reproducible
    True
    """
    import matplotlib  # an optional package (extra plot): only a run that draws needs it

    png = out_dir / "figures" / f"{name}.png"
    fig.savefig(png)
    # text as text (small and fast); a fixed hash salt and no date stamp, so that the same
    # run writes the same SVG bytes
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "spmkin"}):
        fig.savefig(out_dir / "figures" / f"{name}.svg", metadata={"Date": None})
    return png


def write_csv(path: Path, header: list[str], rows) -> None:
    """A CSV file: one header line, then the rows.

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "t.csv"
    >>> write_csv(p, ["a", "b"], [[1, 2.5]])
    >>> p.read_text().splitlines()
    ['a,b', '1,2.5']
    """
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def json_default(o):
    """``json.dumps``'s ``default`` for a run's summary: intervals as dicts, numpy scalars and
    arrays as numbers and lists, anything else as its text.

    Examples
    --------
    >>> json.dumps({"p90": Interval(1.0, 0.5, 2.0), "k": np.int64(3)}, default=json_default)
    '{"p90": {"value": 1.0, "low": 0.5, "high": 2.0}, "k": 3}'
    """
    if isinstance(o, Interval):
        return o.as_dict()
    if isinstance(o, (np.integer, np.floating)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def write_accuracy(data: Path, acc: AccuracyResult, prefix: str = "accuracy") -> None:
    """``{prefix}_errors.csv`` (per-sample errors, deg) and ``{prefix}_summary.json`` (the
    table and the intervals) of an accuracy study, in the folder ``data``.

    Examples
    --------
    >>> import tempfile
    >>> from spmkin import Design
    >>> from spmkin.studies.accuracy import run_accuracy
    >>> data = Path(tempfile.mkdtemp())
    >>> write_accuracy(data, run_accuracy(Design.preset("haptic"), n=20))
    >>> rows = (data / "accuracy_errors.csv").read_text().splitlines()
    >>> len(rows), rows[0].split(",")[:3]
    (21, ['sample', 'phi_true_deg', 'fk3_phi_error_deg'])
    >>> json.loads((data / "accuracy_summary.json").read_text())["n"]
    20
    """
    keys = list(acc.errors)
    header = ["sample", "phi_true_deg"] + [f"{k}_{m}_deg" for k in keys
                                           for m in ("phi_error", "geodesic_error")]
    rows = []
    for i in range(acc.n):
        row = [i, math.degrees(acc.phi_true[i])]
        for k in keys:
            e = acc.errors[k]
            row += [math.degrees(e.phi_error[i]), math.degrees(e.geodesic_error[i])]
        rows.append(row)
    write_csv(data / f"{prefix}_errors.csv", header, rows)
    (data / f"{prefix}_summary.json").write_text(json.dumps(
        {"seed": acc.seed, "n": acc.n, "sigma_deg": math.degrees(acc.sigma),
         "phi_metric": acc.phi_metric,
         "phi_range_deg": [math.degrees(x) for x in acc.phi_range],
         "estimators": acc.table(),
         "intervals": {k: {m: v.scaled(1 / DEG if "below" not in m else 1).as_dict()
                           for m, v in error_intervals(e).items()}
                       for k, e in acc.errors.items()}}, indent=2))


def write_trajectory(path: Path, traj: TrajectoryResult) -> None:
    """The tracks of a trajectory study as CSV: per sample the true phi and, per estimator, its
    phi, geodesic error (deg) and whether it was lost.

    Examples
    --------
    >>> import tempfile
    >>> from spmkin import Design
    >>> from spmkin.studies.trajectory import run_trajectory
    >>> p = Path(tempfile.mkdtemp()) / "trajectory.csv"
    >>> write_trajectory(p, run_trajectory(Design.preset("haptic"), n=11))
    >>> lines = p.read_text().splitlines()
    >>> len(lines), len(lines[0].split(","))
    (12, 11)
    """
    keys = list(traj.tracks)
    header = ["sample", "phi_true_deg"] + [f"{k}_{m}" for k in keys
                                           for m in ("phi_deg", "geodesic_error_deg", "lost")]
    rows = []
    for i in range(traj.phi_true.size):
        row = [i, math.degrees(traj.phi_true[i])]
        for k in keys:
            t = traj.tracks[k]
            row += [math.degrees(t.phi[i]), math.degrees(t.geodesic_error[i]), int(t.lost[i])]
        rows.append(row)
    write_csv(path, header, rows)


def write_maps(path: Path, maps: MapResult) -> None:
    """The maps as CSV, one row per grid point: angles (deg), reachability, the dexterities,
    the serial measure and the closed forms' conditions.

    Examples
    --------
    >>> import tempfile
    >>> from spmkin import Design
    >>> from spmkin.studies.maps import run_maps
    >>> p = Path(tempfile.mkdtemp()) / "maps.csv"
    >>> write_maps(p, run_maps(Design.preset("haptic"), n_psi=4, n_theta=3,
    ...                        sensors=("theta3A",)))
    >>> lines = p.read_text().splitlines()
    >>> len(lines), lines[0]
    (13, 'psi_deg,theta_deg,reachable,eta,eta_A,serial,condition_theta3A')
    """
    sensors = list(maps.condition)
    header = ["psi_deg", "theta_deg", "reachable", "eta", "eta_A", "serial"] + [
        f"condition_{s}" for s in sensors]
    rows = []
    for i, th in enumerate(maps.theta):
        for j, ps in enumerate(maps.psi):
            rows.append([math.degrees(ps), math.degrees(th), int(maps.reachable[i, j]),
                         maps.eta[i, j], maps.eta_A[i, j], maps.serial[i, j]]
                        + [maps.condition[s][i, j] for s in sensors])
    write_csv(path, header, rows)


def write_workspace(path: Path, ws: WorkspaceMaps) -> None:
    """The workspace maps as CSV, one row per (phi, psi, theta): reachability, eta_A, each
    estimator's predicted p90 (deg) and the closed forms' conditions.

    Examples
    --------
    >>> import tempfile
    >>> from spmkin import Design
    >>> from spmkin.studies.workspace import run_workspace_maps
    >>> ws = run_workspace_maps(Design.preset("haptic"), 0.04 * DEG, ("theta3A",),
    ...                         {"theta3A": "case 2"}, phis=(0.9,), n_psi=3, n_theta=2)
    >>> p = Path(tempfile.mkdtemp()) / "workspace.csv"
    >>> write_workspace(p, ws)
    >>> lines = p.read_text().splitlines()
    >>> len(lines), lines[0].split(",")[5]
    (7, 'p90_theta3A_deg')
    """
    assert ws.reachable is not None and ws.eta_A is not None  # run_workspace_maps sets them
    keys = list(ws.p90)
    header = ["phi_deg", "psi_deg", "theta_deg", "reachable", "eta_A"] + [
        f"p90_{k.replace(':', '_')}_deg" for k in keys] + [f"condition_{s}" for s in ws.condition]
    rows = []
    for c, ph in enumerate(ws.phis):
        for i, th in enumerate(ws.theta):
            for j, ps in enumerate(ws.psi):
                rows.append([math.degrees(ph), math.degrees(ps), math.degrees(th),
                             int(ws.reachable[c, i, j]), ws.eta_A[c, i, j]]
                            + [math.degrees(ws.p90[k][c, i, j]) for k in keys]
                            + [ws.condition[s][c, i, j] for s in ws.condition])
    write_csv(path, header, rows)
