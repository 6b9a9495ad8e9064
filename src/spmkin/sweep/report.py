"""``spmkin sweep-report``: the Pareto front (dexterity against accuracy), heat maps over
(alpha1, alpha2) per beta and sensor, and the ten best designs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..plotting.style import apply_style, estimator_color
from ..report import Report
from .engine import rate_line, read_dataset


def _accuracy(data: dict, i: int) -> float:
    v = data["mle_p90_deg"][i]
    return data["cf_p90_deg"][i] if v is None or not math.isfinite(v) else v


def eligible(data: dict, i: int) -> bool:
    """The whole task workspace reachable and no parallel singularity crossed in it.

    Examples
    --------
    >>> data = {"reachable_fraction": [1.0, 0.9], "parallel_crossed": [False, False],
    ...         "cf_p90_deg": [0.1, 0.1], "mle_p90_deg": [0.05, 0.05]}
    >>> eligible(data, 0), eligible(data, 1)
    (True, False)
    """
    return (data["reachable_fraction"][i] == 1.0 and not data["parallel_crossed"][i]
            and math.isfinite(_accuracy(data, i)))


def pareto_indices(eta: np.ndarray, err: np.ndarray) -> np.ndarray:
    """Designs that no other beats on both dexterity (higher) and error (lower).

    Examples
    --------
    >>> eta = np.array([0.5, 0.6, 0.4, 0.7])
    >>> err = np.array([0.10, 0.20, 0.30, 0.25])
    >>> pareto_indices(eta, err).tolist()  # design 2 is beaten by design 0 on both
    [0, 1, 3]
    """
    order = np.lexsort((-eta, err))
    best_eta = -np.inf
    keep = []
    for i in order:
        if eta[i] > best_eta:
            keep.append(i)
            best_eta = eta[i]
    return np.array(keep, dtype=int)


def figure_pareto(data: dict) -> Figure:
    """figure_pareto.

    Examples
    --------
    >>> data = {"sensor": ["theta3A"] * 2, "eta_mean": [0.5, 0.6], "reachable_fraction": [1.0, 1.0],
    ...         "parallel_crossed": [False, False], "cf_p90_deg": [0.1, 0.2],
    ...         "mle_p90_deg": [0.05, 0.1]}
    >>> figure_pareto(data).axes[0].get_xscale()
    'log'
    """
    fig = Figure(figsize=(6.8, 4.6), dpi=130)
    ax = fig.add_subplot()
    sensors = sorted(set(data["sensor"]))
    for sensor in sensors:
        idx = [i for i, s in enumerate(data["sensor"]) if s == sensor and eligible(data, i)]
        if not idx:
            continue
        eta = np.array([data["eta_mean"][i] for i in idx])
        err = np.array([_accuracy(data, i) for i in idx])
        c = estimator_color(sensor)
        ax.scatter(err, eta, s=10, color=c, alpha=0.35)
        front = pareto_indices(eta, err)
        ax.plot(err[front], eta[front], "-o", color=c, ms=4, label=f"4th sensor {sensor}")
    ax.set_xscale("log")
    ax.set_xlabel("p90 orientation error under noise (deg)")
    ax.set_ylabel("mean dexterity eta over the task workspace")
    ax.set_title("Pareto front: dexterity against accuracy (eligible designs)", fontsize=10)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no eligible design", transform=ax.transAxes, ha="center")
    apply_style(fig)
    fig.tight_layout()
    return fig


def figure_heatmaps(data: dict) -> Figure:
    """figure_heatmaps.

    Examples
    --------
    >>> data = {"key": ["a", "b"], "beta_deg": [60.0, 60.0], "sensor": ["theta3A"] * 2,
    ...         "alpha1_deg": [50.0, 60.0], "alpha2_deg": [90.0, 90.0], "eta_mean": [0.5, 0.6],
    ...         "reachable_fraction": [1.0, 1.0], "parallel_crossed": [False, True],
    ...         "cf_p90_deg": [0.1, 0.2], "mle_p90_deg": [0.05, 0.1]}
    >>> len(figure_heatmaps(data).axes)  # one map per (beta, sensor), and its colour bar
    2
    """
    betas = sorted(set(data["beta_deg"]))
    sensors = sorted(set(data["sensor"]))
    a1 = sorted(set(data["alpha1_deg"]))
    a2 = sorted(set(data["alpha2_deg"]))
    fig = Figure(figsize=(4.2 * len(sensors) + 1, 3.4 * len(betas) + 0.5), dpi=110)
    axes = fig.subplots(len(betas), len(sensors), squeeze=False)
    for r, beta in enumerate(betas):
        for c, sensor in enumerate(sensors):
            grid = np.full((len(a2), len(a1)), np.nan)
            for i in range(len(data["key"])):
                if data["beta_deg"][i] == beta and data["sensor"][i] == sensor \
                        and eligible(data, i):
                    j, k = a1.index(data["alpha1_deg"][i]), a2.index(data["alpha2_deg"][i])
                    v = _accuracy(data, i)
                    grid[k, j] = v if np.isnan(grid[k, j]) else min(grid[k, j], v)
            ax = axes[r, c]
            mesh = ax.pcolormesh(a1, a2, np.log10(grid), cmap="viridis_r", shading="nearest")
            fig.colorbar(mesh, ax=ax, label="log10 p90 error (deg)")
            ax.set_title(f"beta = {beta:.4g} deg, sensor {sensor}", fontsize=9)
            ax.set_xlabel("alpha1 (deg)")
            ax.set_ylabel("alpha2 (deg)")
    fig.suptitle("p90 error of eligible designs (blank: workspace not reachable or a parallel "
                 "singularity inside)", fontsize=9)
    fig.tight_layout()
    return fig


def best_designs(data: dict, n: int = 10) -> list[dict]:
    """best_designs.

    Examples
    --------
    >>> data = {"key": ["a", "b", "c"], "eta_mean": [0.5, 0.6, 0.7],
    ...         "reachable_fraction": [1.0, 1.0, 0.5], "parallel_crossed": [False] * 3,
    ...         "cf_p90_deg": [0.2, 0.1, 0.01], "mle_p90_deg": [math.nan] * 3}
    >>> [r["key"] for r in best_designs(data, n=2)]  # c is not eligible: workspace not reachable
    ['b', 'a']
    """
    idx = [i for i in range(len(data["key"])) if eligible(data, i)]
    idx.sort(key=lambda i: (_accuracy(data, i), -data["eta_mean"][i]))
    return [{k: data[k][i] for k in data} for i in idx[:n]]


def sweep_report(sweep_dir: Path) -> Path:
    """sweep_report.

    Examples
    --------
    >>> import tempfile
    >>> from .grid import design_grid
    >>> from .engine import run_sweep
    >>> from .metrics import SweepSpec
    >>> points = design_grid([90.0], [90.0, 100.0], [54.7356103172], [90.0])
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     _ = run_sweep(points, SweepSpec(sensors=("theta3A",), samples=5, mle=False), tmp,
    ...                   workers=0)
    ...     print(sweep_report(Path(tmp)).name, (Path(tmp) / "figures" / "pareto.png").exists())
    report.html True
    """
    sweep_dir = Path(sweep_dir)
    data = read_dataset(sweep_dir)
    if not data:
        raise FileNotFoundError(f"no sweep results under {sweep_dir}")
    (sweep_dir / "figures").mkdir(exist_ok=True)
    rep = Report(f"spmkin sweep: {len(set(data['key']))} designs")
    n_el = sum(eligible(data, i) for i in range(len(data["key"])))
    rep.para(f"{len(data['key'])} rows (design x sensor), {n_el} eligible: the whole task "
             "workspace reachable and no parallel singularity inside it.")
    timing = sweep_dir / "timing.json"
    if timing.exists():  # the last run (of a resumed sweep: its last part)
        summary = json.loads(timing.read_text())
        rep.para(f"Last run: {summary['designs']} designs in {summary['seconds']:.1f} s, "
                 f"{rate_line(summary)}.")
    for name, fig, caption in (("pareto", figure_pareto(data), "Dexterity against accuracy"),
                               ("heatmaps", figure_heatmaps(data), "Accuracy over the grid")):
        png = sweep_dir / "figures" / f"{name}.png"
        fig.savefig(png)
        rep.image(png, caption)
    rep.heading("The ten best designs")
    rows = best_designs(data)
    rep.table(["alpha1", "alpha2", "beta", "mode", "sensor", "eta mean", "eta min",
               "cf p90 (deg)", "mle p90 (deg)", "ill-posed", "cf flagged", "mle flagged"],
              [[r["alpha1_deg"], r["alpha2_deg"], r["beta_deg"], r["working_mode"],
                r["sensor"], r["eta_mean"], r["eta_min"], r["cf_p90_deg"], r["mle_p90_deg"],
                r["cf_ill_posed_fraction"], r.get("cf_flagged_fraction"),
                r.get("mle_flagged_fraction")] for r in rows])
    rep.write(sweep_dir)
    return sweep_dir / "report.html"
