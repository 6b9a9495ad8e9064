"""``spmkin sweep`` and ``spmkin sweep-report``."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..errors import InputError
from ..sensors import PASSIVE
from .args import (
    add_design_option,
    add_sensors_option,
    add_sigma_option,
    degree_range,
    existing_dir,
    finite_float,
    float_in,
    int_in,
    nonneg_int,
    output_dir,
    reject,
)

MAX_AXIS = 100_000  # values of one swept parameter
MAX_DESIGNS = 1_000_000  # designs of one sweep
MAX_SAMPLES = 1_000_000
MAX_DRAWS = 10_000
MAX_WORKERS = 512


def degree_values(name: str, lo: float | None = None, hi: float | None = None):
    """The type of a swept angle: ``START:STOP:STEP`` (``START:STOP``: step 1), a comma list
    or one value, in degrees; finite, ``START <= STOP``, ``STEP > 0``, at most ``MAX_AXIS``
    values, each in the open interval ``(lo, hi)`` when given.

    Examples
    --------
    >>> degree_values("alpha1", 0, 180)("30:40:5")
    [30.0, 35.0, 40.0]
    """
    def convert(text: str) -> list[float]:
        from ..sweep.grid import parse_values  # start-up: only when a value is given

        text = str(text).strip()
        form = "START:STOP:STEP, START:STOP or a comma list of degrees"
        parts = text.split(":") if ":" in text else text.split(",")
        if not text or not all(p.strip() for p in parts) or (":" in text and len(parts) > 3):
            reject(f"expected {form}, got {text!r}")
        try:
            numbers = [finite_float(p) for p in parts]
        except argparse.ArgumentTypeError:
            reject(f"expected {form} (finite numbers), got {text!r}")
        if ":" in text:
            start, stop = numbers[0], numbers[1]
            step = numbers[2] if len(numbers) == 3 else 1.0
            if step <= 0:
                reject(f"the step must be > 0, got {text!r}")
            if start > stop:
                reject(f"expected START <= STOP, got {text!r}")
            if (stop - start) / step + 1 > MAX_AXIS:
                reject(f"more than {MAX_AXIS} values in {text!r}")
            values = parse_values(text, name)
        else:
            values = numbers
        if lo is not None and hi is not None:
            bad = [v for v in values if not lo < v < hi]
            if bad:
                reject(f"{bad[0]:g} deg is outside ({lo:g}, {hi:g})")
        return values

    convert.__name__ = "degrees"
    return convert


def working_modes_arg(text: str) -> list[tuple[int, ...]]:
    """``all``, a comma list of three-sign modes (``+++,---``), or one mode as ``-1,-1,-1``.

    Examples
    --------
    >>> working_modes_arg("+-+,---")
    [(1, -1, 1), (-1, -1, -1)]
    """
    from ..sweep.grid import parse_working_modes

    text = str(text).strip()
    form = "all, +++ style modes (comma separated) or -1,-1,-1"
    if text == "all":
        return parse_working_modes(text)
    parts = [p.strip() for p in text.split(",")]
    if parts and all(len(p) == 3 and set(p) <= {"+", "-"} for p in parts):
        return parse_working_modes(",".join(parts))
    if len(parts) == 3 and all(p in ("1", "+1", "-1") for p in parts):
        return [tuple(int(p) for p in parts)]
    reject(f"expected {form}, got {text!r}")


def cone_arg(text: str) -> float:
    """``cone:HALF_ANGLE_DEG`` with ``0 < HALF_ANGLE_DEG <= 180``; returns the half angle.

    Examples
    --------
    >>> cone_arg("cone:26")
    26.0
    """
    kind, sep, half = str(text).partition(":")
    if kind.strip() != "cone" or not sep:
        reject(f"expected cone:HALF_ANGLE_DEG, got {text!r}")
    try:
        return float_in(0.0, 180.0)(half)
    except argparse.ArgumentTypeError as exc:
        reject(f"cone:HALF_ANGLE_DEG: {exc}")


def scheduler_arg(text: str) -> str:
    """A Dask scheduler address ``PROTOCOL://HOST:PORT`` (port 1 to 65535).

    Examples
    --------
    >>> scheduler_arg("tcp://127.0.0.1:8786")
    'tcp://127.0.0.1:8786'
    >>> try:
    ...     scheduler_arg("127.0.0.1")
    ... except argparse.ArgumentTypeError as exc:
    ...     print(str(exc)[:26])
    expected PROTOCOL://HOST:P
    """
    proto, sep, rest = str(text).partition("://")
    host, colon, port = rest.rpartition(":")
    if not (sep and proto and colon and host and port.isdigit() and 0 < int(port) < 65536):
        reject(f"expected PROTOCOL://HOST:PORT (e.g. tcp://127.0.0.1:8786), got {text!r}")
    return text


def add_commands(sub, design_help: str) -> None:
    """add_commands.

    Examples
    --------
    >>> from .args import Parser
    >>> parser = Parser(prog="spmkin")
    >>> add_commands(parser.add_subparsers(dest="command"), "a preset or a TOML file")
    >>> args = parser.parse_args(["sweep", "--alpha1", "50:60:5", "--alpha2", "100", "--out", "x"])
    >>> args.alpha1, args.alpha2
    ([50.0, 55.0, 60.0], [100.0])
    """
    p = sub.add_parser("sweep", help="scan link angles and sensors on Dask (local or cluster)",
                       description="Evaluate every design of a grid over a task workspace. "
                       "Ranges are START:STOP:STEP (STOP included when on the grid), "
                       "START:STOP (step 1), a comma list or one value, in degrees.")
    add_design_option(p, f"{design_help}: the parts that are not swept; each option below "
                        "overrides one (default: none: --alpha1 and --alpha2 are then "
                        "required, beta = arccos(1/sqrt 3) = 54.7356 deg, eta0 = 0, "
                        "orthogonal base, working mode +++)", default=None)
    angle = degree_values
    p.add_argument("--alpha1", type=angle("alpha1", 0, 180), metavar="RANGE",
                   help="proximal link angles (deg, in (0, 180); default: the design's)")
    p.add_argument("--alpha2", type=angle("alpha2", 0, 180), metavar="RANGE",
                   help="distal link angles (deg, in (0, 180); default: the design's)")
    p.add_argument("--beta", type=angle("beta", 0, 180), metavar="RANGE",
                   help="platform angles (deg, in (0, 180); default: the design's, else "
                        "arccos(1/sqrt 3) = 54.7356)")
    p.add_argument("--eta0", type=angle("eta0"), metavar="RANGE",
                   help="platform twists (deg; default: the design's, else 0)")
    p.add_argument("--gamma", type=angle("gamma", 0, 180), metavar="RANGE",
                   help="cone-base angles (deg, in (0, 180); default: the design's base, "
                        "else orthogonal)")
    for leg in "ABC":
        for link in ("alpha1", "alpha2"):
            p.add_argument(f"--{link}-{leg}", type=angle(f"{link}-{leg}", 0, 180),
                           metavar="RANGE", dest=f"{link}_{leg}",
                           help=f"{link} of leg {leg} alone (deg, in (0, 180)): a per-leg "
                                "(as-built) design; default: the symmetric value")
    p.add_argument("--working-mode", type=working_modes_arg, default=None, metavar="MODES",
                   help="+++, ---, a comma list, or all (write --working-mode=--- for a "
                        "leading '-'; default: the design's, else +++)")
    add_sensors_option(p, "4th-sensor placements (comma separated passive joints)",
                       allowed=PASSIVE, what="passive sensor", default="theta2A,theta3A")
    p.add_argument("--workspace", type=cone_arg, default="cone:26",
                   help="task workspace: cone:HALF_ANGLE_DEG about z_c (deg, in (0, 180])")
    p.add_argument("--phi", type=degree_range, default="40:60", metavar="LO:HI",
                   help="self-rotation range (deg, LO <= HI)")
    p.add_argument("--samples", type=int_in(1, MAX_SAMPLES), default=100, metavar="N",
                   help=f"orientations per design (1 to {MAX_SAMPLES})")
    p.add_argument("--draws", type=int_in(1, MAX_DRAWS), default=1, metavar="N",
                   help=f"noise draws per orientation (1 to {MAX_DRAWS})")
    add_sigma_option(p)
    p.add_argument("--seed", type=nonneg_int, default=0, help="random seed (>= 0)")
    p.add_argument("--no-mle", action="store_true", help="closed forms only (faster)")
    p.add_argument("--out", type=output_dir, required=True, metavar="DIR",
                   help="output folder (Parquet dataset), required; created with its parents "
                        "if missing; it must not hold a sweep already unless --resume")
    p.add_argument("--resume", action="store_true", help="skip designs already stored")
    p.add_argument("--scheduler", type=scheduler_arg, metavar="ADDRESS",
                   help="address of a running Dask scheduler, tcp://HOST:PORT (default: none, "
                        "a local cluster)")
    p.add_argument("--workers", type=int_in(0, MAX_WORKERS), default=None, metavar="N",
                   help=f"local worker processes, 0 to {MAX_WORKERS} (default: the cores; "
                        "0: in this process, no Dask)")
    p.add_argument("--chunk", type=int_in(1, MAX_DESIGNS), default=None, metavar="N",
                   help="designs per task (default: about 0.5 s of work per task)")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("sweep-report", help="Pareto front, heat maps, best designs of a sweep")
    p.add_argument("sweep_dir", type=existing_dir, help="the --out folder of a sweep")
    p.set_defaults(func=cmd_sweep_report)


def build_spec_and_grid(args):
    """build_spec_and_grid.

    Examples
    --------
    >>> from .args import Parser
    >>> parser = Parser(prog="spmkin")
    >>> add_commands(parser.add_subparsers(dest="command"), "a preset or a TOML file")
    >>> args = parser.parse_args(["sweep", "--alpha1", "50:60:5", "--alpha2", "100,105",
    ...                           "--samples", "20", "--out", "x"])
    >>> spec, points = build_spec_and_grid(args)
    >>> spec.samples, len(points), points[0].alpha1_deg
    (20, 6, 50.0)
    """
    from ..sweep.grid import PER_LEG, design_grid
    from ..sweep.metrics import SweepSpec

    spec = SweepSpec(sensors=tuple(args.sensors), cone_deg=args.workspace,
                     phi_deg=tuple(args.phi), samples=args.samples, draws=args.draws,
                     sigma_deg=args.sigma_deg, seed=args.seed, mle=not args.no_mle)
    fixed = _fixed_parts(args.design)
    for name in ("alpha1", "alpha2"):
        if getattr(args, name) is None and name not in fixed:
            raise InputError(f"--{name} is needed (or a --design that fixes it)")

    def values(name):
        given = getattr(args, name)
        return list(given) if given is not None else [fixed[name]]

    gamma = [fixed.get("gamma")] if args.gamma is None else list(args.gamma)
    modes = (args.working_mode if args.working_mode is not None
             else [fixed.get("working_mode", (1, 1, 1))])
    axes = [values("alpha1"), values("alpha2"), values("beta"), values("eta0"), gamma, modes]
    per_leg = {name: list(getattr(args, name)) for name in PER_LEG
               if getattr(args, name, None) is not None}
    sigma0 = [fixed["sigma0"]] if "sigma0" in fixed and args.gamma is None else None
    count = math.prod(len(a) for a in axes) * math.prod(len(v) for v in per_leg.values())
    if count > MAX_DESIGNS:
        raise InputError(f"the grid has {count} designs, more than {MAX_DESIGNS}: use coarser "
                         "ranges or several sweeps")
    return spec, design_grid(*axes, sigma0=sigma0, per_leg=per_leg)


def _fixed_parts(spec) -> dict:
    """Degrees of a design (preset or TOML) for the parts a sweep does not vary."""
    from ..design import Design

    if spec is None:
        return {"beta": math.degrees(math.acos(1 / math.sqrt(3))), "eta0": 0.0}
    d = Design.from_spec(spec)
    if not d.is_symmetric:
        raise InputError(f"--design: {d.name!r} is a per-leg design; a sweep starts from a "
                         "symmetric one (vary single legs with --alpha1-A ... --alpha2-C)")
    a1, a2, beta = d.symmetric_angles()
    out = {"alpha1": math.degrees(a1), "alpha2": math.degrees(a2),
           "beta": math.degrees(beta), "eta0": math.degrees(d.eta0),
           "working_mode": d.working_mode}
    if isinstance(d.base, tuple):
        out["gamma" if d.base[0] == "cone" else "sigma0"] = math.degrees(d.base[1])
    return out


def cmd_sweep(args: argparse.Namespace) -> int:
    """cmd_sweep.

    Examples
    --------
    >>> import contextlib, io, tempfile
    >>> from spmkin.cli import main
    >>> with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stderr(io.StringIO()):
    ...     code = main(["sweep", "--alpha1", "90", "--alpha2", "90", "--eta0", "90", "--samples",
    ...                  "5", "--no-mle", "--workers", "0", "--sensors", "theta3A", "--out", tmp])
    ...     print(code, len(list(Path(tmp).glob("part-*.parquet"))))  # doctest: +ELLIPSIS
    spmkin sweep: 1 designs x 1 sensors, ...
    ...
    0 1
    """
    from tqdm import tqdm  # heavy optional: tqdm

    from ..sweep.engine import run_sweep  # start-up: only sweep runs need the engine
    from ..sweep.metrics import solves_per_design

    spec, points = build_spec_and_grid(args)
    per = solves_per_design(spec)
    print(f"spmkin sweep: {len(points)} designs x {len(spec.sensors)} sensors, "
          f"{spec.samples} orientations x {spec.draws} draws, seed {spec.seed} -> {args.out}/")
    bar = tqdm(total=len(points), unit="design", file=sys.stderr, disable=None)

    def progress(done, total, seconds):
        bar.total = total
        bar.n = done
        bar.set_postfix(designs_s=f"{done / seconds:.1f}", solves_s=f"{done * per / seconds:.3g}")
        bar.refresh()

    try:
        summary = run_sweep(points, spec, Path(args.out), resume=args.resume,
                            scheduler=args.scheduler, workers=args.workers,
                            chunk_size=args.chunk, progress=progress)
    except FileExistsError as exc:
        bar.close()
        raise InputError(str(exc)) from None
    except KeyboardInterrupt:
        bar.close()
        print(f"interrupted: finished parts are kept under {args.out}/; rerun with --resume",
              file=sys.stderr)
        return 130
    bar.close()
    print(f"{summary['designs']} designs evaluated ({summary['skipped']} already stored) in "
          f"{summary['chunks']} tasks of {summary['chunk_size']}: {summary['seconds']:.1f} s")
    print(summary["rate"])
    return 0


def cmd_sweep_report(args: argparse.Namespace) -> int:
    """cmd_sweep_report.

    Examples
    --------
    >>> import contextlib, io, tempfile
    >>> from spmkin.cli import main
    >>> with tempfile.TemporaryDirectory() as tmp, contextlib.redirect_stderr(io.StringIO()) as err:
    ...     print(main(["sweep-report", tmp]))  # an empty folder: one line, exit code 2
    2
    >>> "no sweep results" in err.getvalue()
    True
    """
    from ..sweep.report import sweep_report  # start-up: the report loads matplotlib

    try:
        page = sweep_report(Path(args.sweep_dir))
    except FileNotFoundError as exc:
        raise InputError(str(exc)) from None
    print(f"wrote {page} and {Path(args.sweep_dir) / 'report.md'}")
    return 0
