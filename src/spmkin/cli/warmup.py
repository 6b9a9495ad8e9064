"""``spmkin warmup``: compile every kernel ahead of time on every core (:mod:`spmkin.warmup`),
so that the first call of each solver is fast; ``--cold-start`` measures instead what a first
call costs with an empty cache."""

from __future__ import annotations

import argparse
import sys

from .args import WARMUP_GROUPS, int_in


def cmd_warmup(args: argparse.Namespace) -> int:
    """``spmkin warmup``: compile every kernel ahead of time (one process per core) so that no
    later first call compiles; prints what each group took.

    Examples
    --------
    >>> from .main import build_parser
    >>> args = build_parser().parse_args(["warmup", "--jobs", "1", "--group", "inverse"])
    >>> args.func is cmd_warmup, args.jobs, args.group
    (True, 1, ['inverse'])
    """
    from .. import warmup as w  # start-up: the solvers are imported only when warming up
    from ..warmup import GROUPS

    groups = tuple(args.group or GROUPS)
    if args.cold_start:
        print("first call of each solver group with an empty numba cache (s):")
        for g, sec in w.cold_start(groups).items():
            print(f"  {g:10s} {sec:8.1f}")
        return 0
    print(f"compiling the kernels of {len(groups)} solver group(s) in "
          f"{min(args.jobs or len(groups), len(groups))} process(es) ...", file=sys.stderr,
          flush=True)
    times = w.warmup(args.jobs, groups,
                     progress=lambda g, s: print(f"  {g:10s} {s:8.1f} s", flush=True))
    print(f"done in {times['total']:.1f} s; later calls load the kernels from the cache")
    return 0


def add_commands(sub, design_help: str) -> None:
    """Register ``warmup`` on the subparsers ``sub``.

    Examples
    --------
    >>> from .main import build_parser
    >>> build_parser().parse_args(["warmup"]).func is cmd_warmup
    True
    """
    p = sub.add_parser("warmup", help="compile every kernel ahead of time (once per install)")
    p.add_argument("--jobs", type=int_in(1, 64), default=None,
                   help="worker processes (default: the number of cores)")
    p.add_argument("--group", action="append", choices=WARMUP_GROUPS,
                   help="only this solver group (repeatable; default: all)")
    p.add_argument("--cold-start", action="store_true",
                   help="measure instead: each group's first call in a fresh process with an "
                        "empty numba cache")
    p.set_defaults(func=cmd_warmup)
