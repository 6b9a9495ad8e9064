"""``spmkin bench``: latency and throughput against baselines timed in the same run
(:mod:`spmkin.bench`)."""

from __future__ import annotations

import argparse

from .args import add_design_option, float_in, int_in, nonneg_int, output_file, refuse_same_file

MAX_BATCH = 10_000_000


def cmd_bench(args: argparse.Namespace) -> int:
    # start-up: bench loads statistics and decimal, needed by this command only
    """``spmkin bench``: the solvers, the tracker and (unless ``--no-cli``) the command line
    against baselines timed in the same run; ``--cold-start``, ``--loop``, ``--json``.

    Examples
    --------
    >>> from .main import build_parser
    >>> args = build_parser().parse_args(["bench", "--quick", "--batch", "300", "--no-stream"])
    >>> args.func is cmd_bench, args.batch, args.no_stream
    (True, 300, True)
    """
    from ..bench import format_report, run_bench, write_json

    design = args.design
    refuse_same_file({"--json": args.json}, {"--design": design})
    if args.loop is not None:  # the soak: a real-time loop instead of the table
        from ..soak import format_loop_report, run_loop  # start-up (as above)

        loop = run_loop(design, args.loop, seed=args.seed)
        print(format_loop_report(loop))
        if args.json:
            write_json({"loop": loop}, args.json)
            print(f"wrote {args.json}")
        return 0
    report = run_bench(design, batch=args.batch, seed=args.seed, quick=args.quick)
    print(format_report(report))
    if not args.no_stream:
        from ..bench import format_stream_report, run_stream_bench  # start-up (as above)

        report["stream"] = run_stream_bench(design, quick=args.quick)
        print()
        print(format_stream_report(report["stream"]))
    if not args.no_cli:
        from ..bench import format_cli_report, run_cli_bench  # start-up (as above)

        report["cli"] = run_cli_bench(design, quick=args.quick)
        print()
        print(format_cli_report(report["cli"]))
    if args.cold_start:
        from .. import warmup as w  # start-up (as above)

        groups = w.cold_start()
        total = w.cold_warmup()
        report["cold_start"] = {"groups_s": groups, "warmup_s": total,
                                "target_group_s": w.GROUP_TARGET_S,
                                "target_total_s": w.TOTAL_TARGET_S}
        print()
        print("cold start (empty numba cache, a fresh process each):")
        for g, sec in groups.items():
            print(f"  first call of {g:10s} {sec:7.1f} s (target <= {w.GROUP_TARGET_S:g} s: "
                  f"{'met' if sec <= w.GROUP_TARGET_S else 'NOT met'})")
        print(f"  spmkin warmup, every group on every core: {total:.1f} s (target <= "
              f"{w.TOTAL_TARGET_S:g} s: {'met' if total <= w.TOTAL_TARGET_S else 'NOT met'})")
    if args.json:
        write_json(report, args.json)
        print(f"wrote {args.json}")
    return 0


def add_commands(sub, design_help: str) -> None:
    """Register ``bench`` on the subparsers ``sub``.

    Examples
    --------
    >>> from .main import build_parser
    >>> build_parser().parse_args(["bench"]).func is cmd_bench
    True
    """
    p = sub.add_parser("bench", help="latency and throughput against baselines")
    add_design_option(p, design_help)
    p.add_argument("--batch", type=int_in(300, MAX_BATCH), default=100_000, metavar="N",
                   help=f"batch size in samples, 300 to {MAX_BATCH} (at most 5000 with "
                        "--quick)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="random seed (>= 0)")
    p.add_argument("--quick", action="store_true", help="small sizes, for a smoke test")
    p.add_argument("--json", metavar="FILE", type=output_file(stdout=False),
                   help="also write the figures as JSON; its folder must exist "
                        "(default: none)")
    p.add_argument("--loop", type=float_in(0.0, 3600.0), metavar="SECONDS",
                   help="instead, run SECONDS (at most 3600) of a 1 kHz read -> track (4 "
                        "sensors) -> render loop and report its latency and deadline misses "
                        "(default: off, the benchmarks instead)")
    p.add_argument("--no-stream", action="store_true",
                   help="skip the spmkin stream subprocess measurements")
    p.add_argument("--no-cli", action="store_true",
                   help="skip the command-line measurements (spmkin ik / fk on a file against "
                        "numpy.loadtxt + the library, spmkin --help's start-up)")
    p.add_argument("--cold-start", action="store_true",
                   help="also measure the cold start: each solver group's first call and "
                        "spmkin warmup, each in a fresh process with an empty numba cache "
                        "(minutes; default off)")
    p.set_defaults(func=cmd_bench)
