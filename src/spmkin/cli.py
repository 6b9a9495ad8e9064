"""The ``spmkin`` command line. Degrees at the command line and in files; radians inside."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator
from typing import IO

import numpy as np

from .design import PRESETS, Design
from .errors import SpmkinError
from .sensors import ACTUATED, ALL_SENSORS, PASSIVE
from .tables import Table, TableError, read_table, write_rows

EXIT_BAD_INPUT = 2


def _design(spec: str) -> Design:
    return Design.from_spec(spec)


@contextlib.contextmanager
def _open_in(path: str) -> Iterator[IO[str]]:
    if path == "-":
        yield sys.stdin
    else:
        try:
            fh = open(path, newline="")
        except OSError as exc:
            raise TableError(f"cannot read {path}: {exc.strerror}") from None
        with fh:
            yield fh


@contextlib.contextmanager
def _open_out(path: str | None) -> Iterator[IO[str]]:
    if path is None or path == "-":
        yield sys.stdout
        sys.stdout.flush()
    else:
        with open(path, "w", newline="") as fh:
            yield fh


def _finish(table: Table) -> int:
    """Report a bad row after the good rows were written: non-zero exit."""
    if table.error is not None:
        print(f"spmkin: error: {table.error} ({len(table.values)} row(s) before it were "
              "processed and written)", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0


# ------------------------------------------------------------------ ik / fk
def cmd_ik(args: argparse.Namespace) -> int:
    from .inverse import inverse_kinematics
    from .rotations import rotation_from_euler

    design = _design(args.design)
    with _open_in(args.input) as fh:
        table = read_table(fh, ("psi", "theta", "phi"), args.input)
    rad = np.radians(table.values)
    R = rotation_from_euler(rad[:, 0], rad[:, 1], rad[:, 2])
    sol = inverse_kinematics(design, R)
    joints = np.degrees(sol.joints)
    ok = sol.ok
    with _open_out(args.output) as out:
        write_rows(out, list(ALL_SENSORS) + ["ok"],
                   ([*map(float, joints[i]), int(ok[i])] for i in range(len(ok))))
    for i in np.flatnonzero(~ok):
        print(f"spmkin: line {table.lines[i]}: {sol.reason[i]}", file=sys.stderr)
    return _finish(table)


def cmd_fk(args: argparse.Namespace) -> int:
    from .forward import forward_kinematics
    from .redundant import forward_kinematics_redundant
    from .rotations import euler_from_rotation

    design = _design(args.design)
    columns = ACTUATED + ((args.sensor,) if args.sensor else ())
    with _open_in(args.input) as fh:
        table = read_table(fh, columns, args.input)
    rad = np.radians(table.values)
    if args.sensor:
        sol = forward_kinematics_redundant(design, rad[:, :3], args.sensor, rad[:, 3])
        euler = np.full((len(rad), 3), np.nan)
        if sol.ok.any():
            euler[sol.ok] = np.degrees(euler_from_rotation(sol.R[sol.ok]))
        with _open_out(args.output) as out:
            write_rows(out, ["sample", "psi", "theta", "phi", "ok", "condition"],
                       ([i, *map(float, euler[i]), int(sol.ok[i]), float(sol.condition[i])]
                        for i in range(len(rad))))
        for i in np.flatnonzero(~sol.ok):
            print(f"spmkin: line {table.lines[i]}: {sol.reason[i]}", file=sys.stderr)
    else:
        sol = forward_kinematics(design, rad)
        rows = []
        for i in range(len(rad)):
            modes = np.flatnonzero(sol.valid[i])
            if modes.size == 0:
                print(f"spmkin: line {table.lines[i]}: no real assembly mode (the actuated "
                      "angles are not reachable together)", file=sys.stderr)
                continue
            euler = np.degrees(euler_from_rotation(sol.R[i, modes]))
            rows.extend([i, k, *map(float, e)] for k, e in enumerate(euler))
        with _open_out(args.output) as out:
            write_rows(out, ["sample", "mode", "psi", "theta", "phi"], iter(rows))
    return _finish(table)


def cmd_bench(args: argparse.Namespace) -> int:
    from .bench import format_report, run_bench, write_json

    design = _design(args.design)
    report = run_bench(design, batch=args.batch, seed=args.seed, quick=args.quick)
    print(format_report(report))
    if not args.no_stream:
        from .bench import format_stream_report, run_stream_bench

        report["stream"] = run_stream_bench(design, quick=args.quick)
        print()
        print(format_stream_report(report["stream"]))
    if args.json:
        write_json(report, args.json)
        print(f"wrote {args.json}")
    return 0


# ------------------------------------------------------------------ parser
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="spmkin",
        description="Kinematics of 3-RRR spherical parallel manipulators. Angles in degrees.")
    sub = parser.add_subparsers(dest="command", required=True)
    design_help = f"a preset ({', '.join(PRESETS)}) or a TOML design file (default haptic)"

    p = sub.add_parser("ik", help="inverse kinematics: psi,theta,phi (deg) -> joint angles")
    p.add_argument("input", help="CSV with columns psi,theta,phi in degrees ('-' for stdin)")
    p.add_argument("-o", "--output", help="output CSV (default stdout)")
    p.add_argument("--design", default="haptic", help=design_help)
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser("fk", help="forward kinematics: actuated angles (deg) -> orientations")
    p.add_argument("input", help="CSV with columns theta1A,theta1B,theta1C in degrees "
                   "(and the --sensor column)")
    p.add_argument("-o", "--output", help="output CSV (default stdout)")
    p.add_argument("--design", default="haptic", help=design_help)
    p.add_argument("--sensor", choices=PASSIVE,
                   help="a fourth sensor on a passive joint: closed form, one row per sample")
    p.set_defaults(func=cmd_fk)

    p = sub.add_parser("bench", help="latency and throughput against baselines")
    p.add_argument("--design", default="haptic", help=design_help)
    p.add_argument("--batch", type=int, default=100_000, help="batch size (default 1e5)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="small sizes, for a smoke test")
    p.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    p.add_argument("--no-stream", action="store_true",
                   help="skip the spmkin stream subprocess measurements")
    p.set_defaults(func=cmd_bench)

    from .stream import add_command as add_stream
    from .studies.cli import add_commands as add_studies
    from .sweep.cli import add_commands as add_sweep

    add_studies(sub, design_help)
    add_stream(sub, design_help)
    add_sweep(sub, design_help)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except SpmkinError as exc:
        print(f"spmkin: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("spmkin: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


__all__ = ["main", "build_parser", "ALL_SENSORS"]
