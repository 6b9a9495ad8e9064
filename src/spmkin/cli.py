"""The ``spmkin`` command line. Degrees at the command line and in files; radians inside.

Every option is checked as the command line is parsed (:mod:`spmkin.cliargs`); whatever still
goes wrong in a command (a bad CSV row, a file that cannot be written) ends it with one line
on stderr and exit code 2, after the rows before a bad row were written. Exit code 1 is a bug
of spmkin (its one line asks to report it; ``SPMKIN_TRACEBACK=1`` shows the traceback).
An output file that is one of the command's inputs (the input, the log, the design file;
compared as files, so a symlink or another spelling counts) is refused with one line naming
the option and exit code 2, before anything is written
(:func:`spmkin.cliargs.refuse_same_file`).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
from collections.abc import Iterator
from typing import IO

import numpy as np

from ._version import __version__
from .calibration.cli import register as add_calibration
from .cliargs import (
    EXIT_BAD_INPUT,
    Parser,
    design_arg,
    float_in,
    input_file,
    int_in,
    nonneg_int,
    output_file,
    refuse_same_file,
)
from .design import PRESETS
from .design_cli import add_commands as add_design
from .errors import SpmkinError
from .forward import forward_kinematics
from .inverse import inverse_kinematics
from .redundant import forward_kinematics_redundant
from .rotations import euler_from_rotation, rotation_from_euler
from .sensors import ACTUATED, ALL_SENSORS, PASSIVE
from .status import Status
from .stream import add_command as add_stream
from .studies.cli import add_commands as add_studies
from .sweep.cli import add_commands as add_sweep
from .tables import Table, TableError, read_table, write_rows

EXIT_BUG = 1
MAX_BATCH = 10_000_000


@contextlib.contextmanager
def _open_in(path: str) -> Iterator[IO[bytes]]:
    """The input as bytes (decoded line by line by :func:`read_table`)."""
    if path == "-":
        yield sys.stdin.buffer
    else:
        try:
            fh = open(path, "rb")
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
        try:
            with open(path, "w", newline="") as fh:
                yield fh
        except BrokenPipeError:
            raise
        except OSError as exc:
            raise TableError(f"cannot write {path}: {exc.strerror or exc}") from None


def _finish(command: str, table: Table) -> int:
    """Report a bad row after the good rows were written: non-zero exit."""
    if table.error is not None:
        print(f"spmkin {command}: error: {table.error} ({len(table.values)} row(s) before it were "
              "processed and written)", file=sys.stderr)
        return EXIT_BAD_INPUT
    return 0


def _name(path: str) -> str:
    return "<stdin>" if path == "-" else path


def _label(code) -> str:
    return Status(int(code)).label


def _report_unsolved(command: str, table: Table, labels: list[str], reasons: dict) -> None:
    """One line on stderr when some rows were not solved: how many, and the first one."""
    bad = [i for i, lab in enumerate(labels) if lab != "ok"]
    if bad:
        i = bad[0]
        why = reasons.get(i) or labels[i]
        print(f"spmkin {command}: {len(bad)} of {len(labels)} row(s) not solved (see the "
              f"status column); first: line {table.lines[i]}: {why}", file=sys.stderr)


# ------------------------------------------------------------------ ik / fk
def _carried(table: Table) -> np.ndarray:
    """The rows to solve: those whose input status (if any) is ok."""
    if table.status is None:
        return np.ones(len(table.values), bool)
    return np.array([s == "ok" for s in table.status], bool)


def cmd_ik(args: argparse.Namespace) -> int:
    """cmd_ik.

    Examples
    --------
    >>> import contextlib, io, os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "poses.csv")
    ...     with open(path, "w") as fh:
    ...         _ = fh.write("psi,theta,phi\\n0,0,30\\n")
    ...     out = io.StringIO()
    ...     with contextlib.redirect_stdout(out):
    ...         code = main(["ik", path])
    >>> code, out.getvalue().splitlines()[0].split(",")[:3]
    (0, ['theta1A', 'theta1B', 'theta1C'])
    """
    design = args.design
    refuse_same_file({"-o/--output": args.output},
                     {"the input file": args.input, "--design": design})
    with _open_in(args.input) as fh:
        table = read_table(fh, ("psi", "theta", "phi"), _name(args.input),
                           status_column="status")
    n = len(table.values)
    solve = _carried(table)
    labels = list(table.status) if table.status is not None else ["ok"] * n
    joints = np.full((n, 9), np.nan)
    reasons: dict[int | np.integer, str] = {}
    if solve.any():
        rad = np.radians(table.values[solve])
        sol = inverse_kinematics(design, rotation_from_euler(rad[:, 0], rad[:, 1], rad[:, 2]))
        rows = np.flatnonzero(solve)
        ok = sol.ok
        # what the encoders of this design read (its sensor model; the joint angles when it
        # has none), so that `spmkin fk` reads the file back as a device log
        readings = np.stack([sol.readings()[s] for s in ALL_SENSORS], axis=-1)
        joints[rows[ok]] = np.degrees(readings[ok])
        # read once: the result's reason (and status) may be rebuilt on each access, which
        # would make this loop quadratic in the failed rows
        status, reason = sol.status, sol.reason
        for k, i in enumerate(rows):
            labels[i] = _label(status[k])
            if not ok[k]:
                reasons[i] = str(reason[k])
    with _open_out(args.output) as out:
        write_rows(out, list(ALL_SENSORS) + ["status"],
                   ([*map(float, joints[i]), labels[i]] for i in range(n)))
    _report_unsolved("ik", table, labels, reasons)
    return _finish("ik", table)


def cmd_fk(args: argparse.Namespace) -> int:
    """cmd_fk.

    Examples
    --------
    >>> import contextlib, io, os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "joints.csv")
    ...     with open(path, "w") as fh:
    ...         _ = fh.write("theta1A,theta1B,theta1C\\n10,20,x\\n")
    ...     err = io.StringIO()
    ...     with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
    ...         code = main(["fk", path])
    >>> code, "not a number" in err.getvalue()  # a bad row: one line on stderr, exit code 2
    (2, True)
    """
    design = args.design
    columns = ACTUATED + ((args.sensor,) if args.sensor else ())
    refuse_same_file({"-o/--output": args.output},
                     {"the input file": args.input, "--design": design})
    with _open_in(args.input) as fh:
        table = read_table(fh, columns, _name(args.input), status_column="status")
    n = len(table.values)
    solve = _carried(table)
    labels = list(table.status) if table.status is not None else ["ok"] * n
    reasons: dict[int | np.integer, str] = {}
    rows_in = np.flatnonzero(solve)
    rad = np.radians(table.values[solve])
    if args.sensor:
        euler = np.full((n, 3), np.nan)
        condition = np.full(n, np.nan)
        if len(rad):
            sol = forward_kinematics_redundant(design, rad[:, :3], args.sensor, rad[:, 3],
                                               sigma=math.radians(args.sigma_deg))
            ok = sol.ok
            if ok.any():
                euler[rows_in[ok]] = np.degrees(euler_from_rotation(sol.R[ok]))
            condition[rows_in] = sol.condition
            status, reason = sol.status, sol.reason  # read once (see cmd_ik)
            for k, i in enumerate(rows_in):
                labels[i] = _label(status[k])
                if not ok[k]:
                    reasons[i] = str(reason[k])
        with _open_out(args.output) as out:
            write_rows(out, ["sample", "psi", "theta", "phi", "status", "condition"],
                       ([i, *map(float, euler[i]), labels[i], float(condition[i])]
                        for i in range(n)))
    else:
        modes_of: dict[int | np.integer, np.ndarray] = {}
        mode_labels: dict[int | np.integer, list[str]] = {}
        if len(rad):
            fk = forward_kinematics(design, rad)
            # each mode's own verdict (near-singular, outside the joint limits); read once
            mode_status = np.asarray(fk.mode_status)
            valid = np.asarray(fk.valid)
            for k, i in enumerate(rows_in):
                modes = np.flatnonzero(valid[k])
                if modes.size == 0:
                    labels[i] = "unreachable"
                    reasons[i] = ("no real assembly mode (the actuated angles are not "
                                  "reachable together)")
                else:
                    modes_of[i] = np.degrees(euler_from_rotation(fk.R[k, modes]))
                    mode_labels[i] = [_label(c) for c in mode_status[k, modes]]
        nan3 = [float("nan")] * 3

        def rows():
            for i in range(n):
                if i in modes_of:
                    for m, e in enumerate(modes_of[i]):
                        yield [i, m, *map(float, e), mode_labels[i][m]]
                else:
                    yield [i, "", *nan3, labels[i]]

        with _open_out(args.output) as out:
            write_rows(out, ["sample", "mode", "psi", "theta", "phi", "status"], rows())
    _report_unsolved("fk", table, labels, reasons)
    return _finish("fk", table)


def cmd_bench(args: argparse.Namespace) -> int:
    # start-up: bench loads statistics and decimal, needed by this command only
    """cmd_bench.

    Examples
    --------
    >>> args = build_parser().parse_args(["bench", "--quick", "--batch", "300", "--no-stream"])
    >>> args.func is cmd_bench, args.batch, args.no_stream
    (True, 300, True)
    """
    from .bench import format_report, run_bench, write_json

    design = args.design
    refuse_same_file({"--json": args.json}, {"--design": design})
    report = run_bench(design, batch=args.batch, seed=args.seed, quick=args.quick)
    print(format_report(report))
    if not args.no_stream:
        from .bench import format_stream_report, run_stream_bench  # start-up (as above)

        report["stream"] = run_stream_bench(design, quick=args.quick)
        print()
        print(format_stream_report(report["stream"]))
    if args.json:
        write_json(report, args.json)
        print(f"wrote {args.json}")
    return 0


# ------------------------------------------------------------------ parser
IK_EPILOG = """\
Output: one row per input row, in input order: the nine joint angles theta1A ... theta3C
(deg) and a status column: ok, or why the row has no solution (unreachable: the pose is
outside the workspace of the design's working mode; bad-input, degenerate); the angles of
such a row are empty. An input that has a status column (the output of fk) is read the same
way: a row whose status is not ok is passed through unsolved.
"""

FK_EPILOG = """\
Input: the CSV written by 'spmkin ik' works as is. When it has a status column, a row whose
status is not ok (e.g. unreachable, with empty angles) is not solved: it is written with its
status and empty angles, and fk goes on. Output without --sensor: one row per real assembly
mode (sample = input row from 0, mode from 0, psi, theta, phi in deg, status ok), or one row
with an empty mode and a status (unreachable: no real assembly mode). With --sensor: one row
per input row, its status (ok, ill-posed, ...) and the closed form's condition (0 to 1).
"""


def build_parser() -> argparse.ArgumentParser:
    """build_parser.

    Examples
    --------
    >>> parser = build_parser()
    >>> args = parser.parse_args(["fk", "-", "--sensor", "theta3A"])
    >>> args.command, args.sensor, args.design.name
    ('fk', 'theta3A', 'haptic')
    """
    parser = Parser(
        prog="spmkin",
        description="Kinematics of 3-RRR spherical parallel manipulators. Angles in degrees. "
                    "A bad argument, file or CSV row ends a command with one line on stderr "
                    "and exit code 2.")
    parser.add_argument("--version", action="version", version=f"spmkin {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                parser_class=Parser)
    design_help = f"a preset ({', '.join(PRESETS)}) or a TOML design file (angles in degrees)"

    p = sub.add_parser("ik", help="inverse kinematics: psi,theta,phi (deg) -> joint angles",
                       epilog=IK_EPILOG)
    p.add_argument("input", type=input_file,
                   help="CSV with columns psi,theta,phi (ZXZ Euler angles, deg) and a header "
                        "row; '-' for stdin")
    p.add_argument("-o", "--output", type=output_file(), metavar="FILE",
                   help="output CSV; its folder must exist (default: stdout)")
    p.add_argument("--design", type=design_arg, default="haptic", help=design_help)
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser("fk", help="forward kinematics: actuated angles (deg) -> orientations",
                       epilog=FK_EPILOG)
    p.add_argument("input", type=input_file,
                   help="CSV with columns theta1A,theta1B,theta1C (deg), the --sensor column "
                        "and optionally status, with a header row; '-' for stdin")
    p.add_argument("-o", "--output", type=output_file(), metavar="FILE",
                   help="output CSV; its folder must exist (default: stdout)")
    p.add_argument("--design", type=design_arg, default="haptic", help=design_help)
    p.add_argument("--sensor", choices=PASSIVE,
                   help="a fourth sensor on a passive joint (its column in deg): closed form, "
                        "one row per sample (default: none, every assembly mode)")
    p.add_argument("--sigma-deg", type=float_in(1e-9, 180.0, lo_open=False), default=0.04,
                   metavar="DEG",
                   help="with --sensor: the readings' noise (1-sigma, deg), for the closed "
                        "form's verdicts (its consistency test and uncertainty) (default: "
                        "0.04, the paper's)")
    p.set_defaults(func=cmd_fk)

    p = sub.add_parser("bench", help="latency and throughput against baselines")
    p.add_argument("--design", type=design_arg, default="haptic", help=design_help)
    p.add_argument("--batch", type=int_in(300, MAX_BATCH), default=100_000, metavar="N",
                   help=f"batch size in samples, 300 to {MAX_BATCH} (at most 5000 with "
                        "--quick)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="random seed (>= 0)")
    p.add_argument("--quick", action="store_true", help="small sizes, for a smoke test")
    p.add_argument("--json", metavar="FILE", type=output_file(stdout=False),
                   help="also write the figures as JSON; its folder must exist "
                        "(default: none)")
    p.add_argument("--no-stream", action="store_true",
                   help="skip the spmkin stream subprocess measurements")
    p.set_defaults(func=cmd_bench)


    add_studies(sub, design_help)
    add_stream(sub, design_help)
    add_sweep(sub, design_help)
    add_design(sub, design_help)
    add_calibration(sub, design_help)
    return parser


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        where = f"{exc.filename}: " if exc.filename else ""
        text = f"{where}{exc.strerror}"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 2 bad input, 1 a bug, 130 ^C).

    Examples
    --------
    >>> import contextlib, io
    >>> err = io.StringIO()
    >>> with contextlib.redirect_stderr(err):
    ...     code = main(["ik", "no-such-file.csv"])
    >>> code, "does not exist" in err.getvalue()
    (2, True)
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or an argument error (already printed)
        return exc.code if isinstance(exc.code, int) else EXIT_BAD_INPUT
    prog = f"spmkin {args.command}"
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("spmkin: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout went away: stop quietly
        with contextlib.suppress(OSError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        return 0
    except (SpmkinError, OSError, ValueError) as exc:
        if os.environ.get("SPMKIN_TRACEBACK"):
            raise
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except MemoryError:
        print(f"{prog}: error: out of memory (try smaller sizes)", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # a bug: one line, and how to report it
        if os.environ.get("SPMKIN_TRACEBACK"):
            raise
        print(f"{prog}: internal error: {type(exc).__name__}: {_one_line(exc)} (a bug in "
              "spmkin: please report it with the command line; SPMKIN_TRACEBACK=1 shows the "
              "traceback)", file=sys.stderr)
        return EXIT_BUG


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())


__all__ = ["main", "build_parser", "ALL_SENSORS"]
