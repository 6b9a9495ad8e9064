"""Command-line front ends of the studies: ``reproduce``, ``study ...`` and ``draw``."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from ..sensors import PASSIVE
from .args import (
    add_design_option,
    add_output_option,
    add_sensors_option,
    add_sigma_option,
    finite_float,
    int_in,
    nonneg_int,
    output_dir,
    refuse_same_file,
)

DEG = math.pi / 180.0
IMAGE_SUFFIXES = (".png", ".svg", ".pdf")


MAX_SAMPLES = 10_000_000
MAX_GRID = 4000
MAX_TRAJECTORY = 1_000_000


def add_commands(sub, design_help: str) -> None:
    """Add ``reproduce``, ``study`` (accuracy, trajectory, maps) and ``draw`` to the
    subcommands ``sub`` of the spmkin parser.

    Examples
    --------
    >>> parser = argparse.ArgumentParser(prog="spmkin")
    >>> add_commands(parser.add_subparsers(), "preset or TOML file")
    >>> args = parser.parse_args(["study", "maps", "--grid", "5", "4"])
    >>> args.study, args.grid, args.design.name, args.func is cmd_study
    ('maps', [5, 4], 'haptic', True)
    """
    seed_help = "random seed (>= 0)"
    sigma_help = "sensor noise, 1-sigma (deg)"
    p = sub.add_parser("reproduce", help="the paper's studies, figures and claims, in a report")
    p.add_argument("--out", type=output_dir, default="reproduce", metavar="DIR",
                   help="output folder, created with its parents if missing")
    add_design_option(p, design_help)
    p.add_argument("--seed", type=nonneg_int, default=0, help=seed_help)
    p.add_argument("-n", "--samples", type=int_in(10, MAX_SAMPLES), default=None, metavar="N",
                   help=f"accuracy-study samples, 10 to {MAX_SAMPLES} (default: 1000, "
                        "or 300 with --quick)")
    add_sigma_option(p, sigma_help)
    p.add_argument("--quick", action="store_true",
                   help="small sizes: a smoke test whose verdicts decide less (about 1-4 min "
                        "on a shared 2-core machine with a warm compile cache; the first run "
                        "compiles every kernel first, minutes more)")
    # h-report: repeat the accuracy Monte Carlo over K seeds (seed .. seed + K - 1)
    p.add_argument("--seeds", type=int_in(1, 1000), default=1, metavar="K",
                   help="repeat the accuracy study over K seeds (seed .. seed + K - 1) and "
                        "report the spread, 1 to 1000 (default 1)")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("study", help="run one study of the paper")
    ssub = p.add_subparsers(dest="study", required=True, metavar="STUDY")
    for name, helptext in (("accuracy", "Monte Carlo accuracy under sensor noise (Fig. 5)"),
                           ("trajectory", "phi swept through the singularity (Fig. 6b)"),
                           ("maps", "dexterity and singularity maps (Fig. 2)")):
        q = ssub.add_parser(name, help=helptext)
        add_design_option(q, design_help)
        q.add_argument("--out", type=output_dir, metavar="DIR",
                       help="folder for its figure and data, created with its parents if "
                            "missing (default: print only)")
        if name != "maps":  # the maps have no noise
            q.add_argument("--seed", type=nonneg_int, default=0, help=seed_help)
            add_sigma_option(q, sigma_help)
        if name == "accuracy":
            q.add_argument("-n", "--samples", type=int_in(10, MAX_SAMPLES), default=1000,
                           metavar="N",
                           help=f"Monte Carlo samples, 10 to {MAX_SAMPLES}")
            add_sensors_option(q, "4th-sensor placements to compare (comma separated)",
                               allowed=PASSIVE, what="passive sensor",
                               default=",".join(PASSIVE))
        if name == "trajectory":
            q.add_argument("-n", "--samples", type=int_in(2, MAX_TRAJECTORY), default=401,
                           metavar="N",
                           help=f"samples along the trajectory, 2 to {MAX_TRAJECTORY}")
        if name == "maps":
            q.add_argument("--phi-deg", type=finite_float, default=50.0,
                           help="self-rotation of the maps (deg)")
            q.add_argument("--grid", type=int_in(2, MAX_GRID), nargs=2, default=(181, 110),
                           metavar=("N_PSI", "N_THETA"),
                           help=f"grid points in psi and theta, each 2 to {MAX_GRID}")
        q.set_defaults(func=cmd_study)

    p = sub.add_parser("draw", help="a 3D picture of the mechanism at an orientation")
    add_design_option(p, design_help)
    p.add_argument("--euler", type=finite_float, nargs=3, metavar=("PSI", "THETA", "PHI"),
                   required=True, help="ZXZ Euler angles (deg), required")
    add_output_option(p, "image file, required: .png, .svg or .pdf (its folder must exist)",
                      suffixes=IMAGE_SUFFIXES, stdout=False, required=True)
    p.set_defaults(func=cmd_draw)


def cmd_reproduce(args: argparse.Namespace, run=None) -> int:
    """``spmkin reproduce``: run every study (``run``, by default
    :func:`spmkin.studies.reproduce.reproduce`) with a progress bar, print each claim's
    verdict; 130 when interrupted (the finished studies are in the report).

    Examples
    --------
    >>> import tempfile
    >>> parser = argparse.ArgumentParser(prog="spmkin")
    >>> add_commands(parser.add_subparsers(), "preset or TOML file")
    >>> args = parser.parse_args(["reproduce", "--quick", "--out", tempfile.mkdtemp()])
    >>> def interrupted(*args, **kwargs):
    ...     raise KeyboardInterrupt
    >>> cmd_reproduce(args, run=interrupted)  # doctest: +ELLIPSIS
    spmkin reproduce: design haptic, seed 0, n = 300, sigma = 0.04 deg -> .../
    130
    """
    from tqdm import tqdm  # heavy optional: only this command shows a progress bar

    # start-up: the spmkin parser imports this module for every command (stream too), so
    # the studies load only when one runs
    from ..studies.reproduce import ReproduceOptions, reproduce

    run = reproduce if run is None else run

    design = args.design
    # h-report: -n and --seeds honoured in both modes; ReproduceOptions refuses n, K < 1
    n = args.samples if args.samples is not None else (300 if args.quick else 1000)
    options = (ReproduceOptions.quick(args.seed, n=n, seeds=args.seeds,
                                      sigma=args.sigma_deg * DEG) if args.quick
               else ReproduceOptions(n=n, seed=args.seed, seeds=args.seeds,
                                     sigma=args.sigma_deg * DEG))
    print(f"spmkin reproduce: design {design.name}, seed {options.seed}, "
          f"n = {options.n}, sigma = {args.sigma_deg} deg -> {args.out}/")
    # a terminal gets a progress bar; anything else (a log, a pipe, CI) a line per step with
    # the elapsed time, flushed, so a long first run (kernels compiling) is never silent
    tty = sys.stderr.isatty()
    bar = tqdm(unit="step", file=sys.stderr, disable=not tty)
    started: list[str] = []
    t0 = time.perf_counter()

    def progress(msg: str) -> None:  # called as each step starts
        if started:
            bar.update(1)
        started.append(msg)
        bar.set_description(msg)
        if not tty:
            print(f"[{len(started)}] {time.perf_counter() - t0:7.1f} s  {msg}",
                  file=sys.stderr, flush=True)

    try:
        summary = run(design, Path(args.out), options, progress=progress,
                      **_fusion_extras())
    except KeyboardInterrupt:
        bar.close()
        print(f"interrupted: {args.out}/ is left as it was; the finished studies are in "
              f"{args.out}.interrupted/report.md, marked incomplete", file=sys.stderr)
        return 130
    bar.update(1)
    bar.close()
    for c in summary["claims"] + summary.get("spmkin_claims", []):  # h-report: 4 tiers
        print(f"  [{c.get('verdict', 'reproduced' if c['reproduced'] else 'not reproduced')}] "
              f"{c['claim']}: {c['measured']}")
    print(f"report: {args.out}/report.md and {args.out}/report.html "
          f"({summary['seconds']:.1f} s)")
    return 0


def _fusion_extras() -> dict:
    """The fusion estimators (MLE, tracker) added to the paper's estimators in the studies."""
    from ..studies.fusion_extra import accuracy_extra, trajectory_extra  # start-up (cmd_reproduce)

    return {"accuracy_extra": accuracy_extra, "trajectory_extra": trajectory_extra}


def cmd_study(args: argparse.Namespace) -> int:
    """``spmkin study accuracy|trajectory|maps``: one study, its numbers printed, and with
    ``--out`` its figure and data written.

    Examples
    --------
    >>> parser = argparse.ArgumentParser(prog="spmkin")
    >>> add_commands(parser.add_subparsers(), "preset or TOML file")
    >>> cmd_study(parser.parse_args(["study", "maps", "--grid", "5", "4"]))
    ... # doctest: +ELLIPSIS
    study maps: design haptic
    reachable ... % of the grid; eta max ...; eta_A min ...; near parallel singular ... points
    0
    """
    import numpy as np

    design = args.design
    out = Path(args.out) if args.out else None
    if out:
        (out / "figures").mkdir(parents=True, exist_ok=True)
        (out / "data").mkdir(parents=True, exist_ok=True)
    if args.study == "maps":
        print(f"study maps: design {design.name}")
    else:
        sigma = args.sigma_deg * DEG
        print(f"study {args.study}: design {design.name}, seed {args.seed}, sigma = "
              f"{args.sigma_deg} deg")
    if args.study == "accuracy":
        # start-up (see cmd_reproduce): each study loads when it runs
        from ..studies.accuracy import run_accuracy
        from ..studies.estimators import FK3, passive_estimator

        sensors = args.sensors
        acc = run_accuracy(design, n=args.samples, sigma=sigma, seed=args.seed,
                           estimators=(FK3,) + tuple(passive_estimator(s) for s in sensors),
                           extra=_fusion_extras()["accuracy_extra"])
        from ..studies.reproduce.measures import accuracy_lines  # start-up

        for line in accuracy_lines(acc):
            print(line)
        if out:
            from ..studies.figures import figure_cdf  # heavy optional: matplotlib
            from ..studies.reproduce import save_figure, write_accuracy  # start-up

            write_accuracy(out / "data", acc)
            save_figure(figure_cdf(acc, list(acc.errors), "Self-rotation error"), out,
                        "accuracy_cdf")
    elif args.study == "trajectory":
        from ..studies.reproduce import trajectory_summary  # start-up (see cmd_reproduce)
        from ..studies.trajectory import run_trajectory  # start-up

        traj = run_trajectory(design, n=args.samples, sigma=sigma, seed=args.seed,
                              extra=_fusion_extras()["trajectory_extra"])
        from ..studies.reproduce.measures import trajectory_lines  # start-up

        for line in trajectory_lines(trajectory_summary(traj), traj.phi_true.size):
            print(line)
        if out:
            from ..studies.figures import figure_trajectory  # heavy optional: matplotlib
            from ..studies.reproduce import save_figure, write_trajectory  # start-up

            write_trajectory(out / "data" / "trajectory.csv", traj)
            save_figure(figure_trajectory(traj), out, "trajectory")
    else:
        from ..studies.maps import run_maps  # start-up (see cmd_reproduce)

        maps = run_maps(design, phi=args.phi_deg * DEG, n_psi=args.grid[0],
                        n_theta=args.grid[1])
        print(f"reachable {100 * maps.reachable.mean():.1f} % of the grid; eta max "
              f"{np.nanmax(maps.eta):.4f}; eta_A min {np.nanmin(maps.eta_A):.3g}; near "
              f"parallel singular {maps.near_parallel.sum()} points")
        if out:
            from ..studies.figures import figure_maps  # heavy optional: matplotlib
            from ..studies.reproduce import save_figure, write_maps  # start-up

            write_maps(out / "data" / "maps.csv", maps)
            save_figure(figure_maps(maps), out, "maps")
    if out:
        print(f"wrote {out}/")
    return 0


def cmd_draw(args: argparse.Namespace) -> int:
    """``spmkin draw``: a 3D picture of the mechanism at ZXZ Euler angles (deg), to a file.

    Examples
    --------
    >>> import tempfile
    >>> parser = argparse.ArgumentParser(prog="spmkin")
    >>> add_commands(parser.add_subparsers(), "preset or TOML file")
    >>> out = Path(tempfile.mkdtemp()) / "m.svg"
    >>> cmd_draw(parser.parse_args(["draw", "--euler", "135", "54.7356", "30", "-o", str(out)]))
    ... # doctest: +ELLIPSIS
    wrote .../m.svg
    0
    >>> out.stat().st_size > 10_000
    True
    """
    import numpy as np

    from ..atomic import save_figure
    from ..plotting.mechanism import figure_mechanism  # heavy optional: matplotlib
    from ..rotations import rotation_from_euler

    design = args.design
    refuse_same_file({"-o/--output": args.output}, {"--design": design})
    R = rotation_from_euler(*np.radians(args.euler))
    fig = figure_mechanism(design, R)
    save_figure(fig, args.output)
    print(f"wrote {args.output}")
    return 0
