"""``spmkin sweep`` and ``spmkin sweep-report``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import InputError
from ..sensors import PASSIVE


def add_commands(sub, design_help: str) -> None:
    p = sub.add_parser("sweep", help="scan link angles and sensors on Dask (local or cluster)")
    p.add_argument("--alpha1", required=True, help="deg: start:stop:step or a list")
    p.add_argument("--alpha2", required=True, help="deg: start:stop:step or a list")
    p.add_argument("--beta", default="54.7356103172", help="deg (default arccos(1/sqrt 3))")
    p.add_argument("--eta0", default="0", help="deg")
    p.add_argument("--gamma", default=None, help="deg: cone bases (default orthogonal)")
    p.add_argument("--working-mode", default="+++", help="+++, ---, a comma list, or all")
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
    gamma = [None] if args.gamma is None else parse_values(args.gamma, "gamma")
    points = design_grid(parse_values(args.alpha1, "alpha1"), parse_values(args.alpha2, "alpha2"),
                         parse_values(args.beta, "beta"), parse_values(args.eta0, "eta0"),
                         gamma, parse_working_modes(args.working_mode))
    return spec, points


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
