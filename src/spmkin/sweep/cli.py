"""``spmkin sweep`` and ``spmkin sweep-report``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError
from ..sensors import PASSIVE


def add_commands(sub, design_help: str) -> None:
    p = sub.add_parser("sweep", help="scan link angles and sensors on Dask (local or cluster)")
    p.add_argument("--design", default=None,
                   help=f"{design_help}: the fixed parts; each range below overrides one")
    p.add_argument("--alpha1", help="deg: start:stop:step or a list")
    p.add_argument("--alpha2", help="deg: start:stop:step or a list")
    p.add_argument("--beta", help="deg (default: the design's, else arccos(1/sqrt 3))")
    p.add_argument("--eta0", help="deg (default: the design's, else 0)")
    p.add_argument("--gamma", default=None, help="deg: cone bases (default: the design's base)")
    p.add_argument("--working-mode", default=None,
                   help="+++, ---, a comma list, or all (write --working-mode=---)")
    p.add_argument("--sensors", default="theta2A,theta3A", help="4th-sensor placements")
    p.add_argument("--workspace", default="cone:26", help="cone:HALF_ANGLE_DEG about z_c")
    p.add_argument("--phi", default="40:60", help="self-rotation range, deg (lo:hi)")
    p.add_argument("--samples", type=int, default=100, help="orientations per design")
    p.add_argument("--draws", type=int, default=1, help="noise draws per orientation")
    p.add_argument("--sigma-deg", type=float, default=0.04)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-mle", action="store_true", help="closed forms only (faster)")
    p.add_argument("--out", required=True, help="output folder (Parquet dataset)")
    p.add_argument("--resume", action="store_true", help="skip designs already stored")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (tcp://HOST:PORT)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: the cores; 0: no Dask)")
    p.add_argument("--chunk", type=int, default=None, help="designs per task (default: ~0.5 s)")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("sweep-report", help="Pareto front, heat maps, best designs of a sweep")
    p.add_argument("sweep_dir")
    p.set_defaults(func=cmd_sweep_report)


def build_spec_and_grid(args):
    from .grid import design_grid, parse_values, parse_working_modes
    from .metrics import SweepSpec

    sensors = tuple(s.strip() for s in args.sensors.split(",") if s.strip())
    for s in sensors:
        if s not in PASSIVE:
            raise InputError(f"--sensors: {s!r} is not a passive joint ({', '.join(PASSIVE)})")
    kind, _, half = args.workspace.partition(":")
    if kind != "cone" or not half:
        raise InputError(f"--workspace: expected cone:HALF_ANGLE_DEG, got {args.workspace!r}")
    lo, _, hi = args.phi.partition(":")
    try:
        phi = (float(lo), float(hi or lo))
        cone = float(half)
    except ValueError:
        raise InputError(f"--phi / --workspace: not numbers: {args.phi!r}, {half!r}") from None
    spec = SweepSpec(sensors=sensors, cone_deg=cone, phi_deg=phi, samples=args.samples,
                     draws=args.draws, sigma_deg=args.sigma_deg, seed=args.seed,
                     mle=not args.no_mle)
    fixed = _fixed_parts(args.design)
    for name in ("alpha1", "alpha2"):
        if getattr(args, name) is None and name not in fixed:
            raise InputError(f"--{name} is needed (or a --design that fixes it)")

    def values(name):
        given = getattr(args, name)
        return parse_values(given, name) if given is not None else [fixed[name]]

    gamma = ([fixed.get("gamma")] if args.gamma is None
             else parse_values(args.gamma, "gamma"))
    modes = (parse_working_modes(args.working_mode) if args.working_mode is not None
             else [fixed.get("working_mode", (1, 1, 1))])
    points = design_grid(values("alpha1"), values("alpha2"), values("beta"), values("eta0"),
                         gamma, modes)
    return spec, points


def _fixed_parts(spec) -> dict:
    """Degrees of a design (preset or TOML) for the parts a sweep does not vary."""
    import math

    if spec is None:
        return {"beta": math.degrees(math.acos(1 / math.sqrt(3))), "eta0": 0.0}
    from ..design import Design

    d = Design.from_spec(spec)
    out = {"alpha1": math.degrees(d.alpha1), "alpha2": math.degrees(d.alpha2),
           "beta": math.degrees(d.beta), "eta0": math.degrees(d.eta0),
           "working_mode": d.working_mode}
    if d.base != "orthogonal":
        out["gamma"] = math.degrees(d.base[1])
    return out


def cmd_sweep(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from .engine import run_sweep
    from .metrics import solves_per_design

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
    rate = summary["solves"] / max(summary["seconds"], 1e-9)
    print(f"{summary['designs']} designs evaluated ({summary['skipped']} already stored) in "
          f"{summary['chunks']} tasks of {summary['chunk_size']}: {summary['seconds']:.1f} s, "
          f"{rate:.3g} solves/s")
    return 0


def cmd_sweep_report(args: argparse.Namespace) -> int:
    from .report import sweep_report

    try:
        page = sweep_report(Path(args.sweep_dir))
    except FileNotFoundError as exc:
        raise InputError(str(exc)) from None
    print(f"wrote {page} and {Path(args.sweep_dir) / 'report.md'}")
    return 0
