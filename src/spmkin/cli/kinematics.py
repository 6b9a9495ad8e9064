"""``spmkin ik`` and ``spmkin fk``: CSV files of poses (ZXZ Euler angles, deg) and joint angles
(deg) through the inverse and forward kinematics. Degrees in files; radians inside."""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from collections.abc import Iterator
from typing import IO

import numpy as np

from ..atomic import atomic_output
from ..errors import InputError
from ..forward import forward_kinematics
from ..inverse import inverse_kinematics
from ..redundant import forward_kinematics_redundant
from ..sensors import ACTUATED, ALL_SENSORS, PASSIVE
from ..status import Status
from .args import EXIT_BAD_INPUT, design_arg, float_in, input_file, output_file, refuse_same_file
from .orientation import (
    COV_FIELDS,
    DEFAULT,
    ORIENTATIONS,
    add_orientation_option,
    columns_from_rotations,
    covariance_six,
    rotations_from_columns,
)
from .tables import Table, TableError, read_table, write_rows

#: the readings' noise of the closed form's verdicts when --sigma-deg is not given (the paper's)
SIGMA_DEG = 0.04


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
            with atomic_output(path) as fh:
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


#: every angle of a file within this many degrees looks like radians given for degrees
RADIAN_LIKE_DEG = 2 * math.pi


def units_hint(values: np.ndarray) -> str:
    """A hint when angles given in degrees all look like radians (|value| <= 2 pi, not all 0).

    Examples
    --------
    >>> units_hint(np.array([[0.5, 1.2, -0.3]]))
    ' (the angles are read in degrees; these all lie within +-6.28: radians?)'
    >>> units_hint(np.array([[30.0, 45.0, 60.0]]))
    ''
    """
    finite = values[np.isfinite(values)]
    if finite.size and np.all(np.abs(finite) <= RADIAN_LIKE_DEG) and np.any(finite != 0):
        return (f" (the angles are read in degrees; these all lie within "
                f"+-{RADIAN_LIKE_DEG:.2f}: radians?)")
    return ""


def _report_unsolved(command: str, table: Table, labels: list[str], reasons: dict) -> None:
    """One line on stderr when some rows were not solved: how many, and the first one (with a
    hint when the file's angles look like radians)."""
    bad = [i for i, lab in enumerate(labels) if lab != "ok"]
    if bad:
        i = bad[0]
        why = reasons.get(i) or labels[i]
        print(f"spmkin {command}: {len(bad)} of {len(labels)} row(s) not solved (see the "
              f"status column); first: line {table.lines[i]}: {why}"
              f"{units_hint(table.values)}", file=sys.stderr)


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
    >>> from .main import main as _main
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "poses.csv")
    ...     with open(path, "w") as fh:
    ...         _ = fh.write("psi,theta,phi\\n0,0,30\\n")
    ...     out = io.StringIO()
    ...     with contextlib.redirect_stdout(out):
    ...         code = _main(["ik", path])
    >>> code, out.getvalue().splitlines()[0].split(",")[:3]
    (0, ['theta1A', 'theta1B', 'theta1C'])
    """
    design = args.design
    refuse_same_file({"-o/--output": args.output},
                     {"the input file": args.input, "--design": design})
    orientation = getattr(args, "orientation", None) or DEFAULT
    with _open_in(args.input) as fh:
        table = read_table(fh, ORIENTATIONS[orientation], _name(args.input),
                           status_column="status")
    n = len(table.values)
    solve = _carried(table)
    labels = list(table.status) if table.status is not None else ["ok"] * n
    joints = np.full((n, 9), np.nan)
    reasons: dict[int | np.integer, str] = {}
    if solve.any():
        rows = np.flatnonzero(solve)
        sol = inverse_kinematics(design, rotations_from_columns(table.values[solve],
                                                                orientation, rows))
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
    >>> from .main import main as _main
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "joints.csv")
    ...     with open(path, "w") as fh:
    ...         _ = fh.write("theta1A,theta1B,theta1C\\n10,20,x\\n")
    ...     err = io.StringIO()
    ...     with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
    ...         code = _main(["fk", path])
    >>> code, "not a number" in err.getvalue()  # a bad row: one line on stderr, exit code 2
    (2, True)
    """
    design = args.design
    if args.sigma_deg is not None and not args.sensor:
        raise InputError("--sigma-deg: only used with --sensor (the closed form's verdicts); "
                         "without it fk gives every assembly mode and has no noise model")
    orientation = getattr(args, "orientation", None) or DEFAULT
    covariance = bool(getattr(args, "covariance", False))
    if covariance and not args.sensor:
        raise InputError("--covariance: only with --sensor (the closed form's covariance); "
                         "without it fk gives every assembly mode and has no noise model")
    names = list(ORIENTATIONS[orientation])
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
        euler = np.full((n, len(names)), np.nan)
        six = np.full((n, 6), np.nan)
        condition = np.full(n, np.nan)
        if len(rad):
            sol = forward_kinematics_redundant(design, rad[:, :3], args.sensor, rad[:, 3],
                                               sigma=math.radians(args.sigma_deg
                                                                  or SIGMA_DEG))
            ok = sol.ok
            if ok.any():
                euler[rows_in[ok]] = columns_from_rotations(sol.R[ok], orientation)
                six[rows_in[ok]] = covariance_six(sol.covariance[ok])
            condition[rows_in] = sol.condition
            status, reason = sol.status, sol.reason  # read once (see cmd_ik)
            for k, i in enumerate(rows_in):
                labels[i] = _label(status[k])
                if not ok[k]:
                    reasons[i] = str(reason[k])
        with _open_out(args.output) as out:
            extra = list(COV_FIELDS) if covariance else []
            write_rows(out, ["sample", *names, "status", "condition", *extra],
                       ([i, *map(float, euler[i]), labels[i], float(condition[i]),
                         *(map(float, six[i]) if covariance else ())]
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
                    modes_of[i] = columns_from_rotations(fk.R[k, modes], orientation)
                    mode_labels[i] = [_label(c) for c in mode_status[k, modes]]
        nan3 = [float("nan")] * len(names)

        def rows():
            for i in range(n):
                if i in modes_of:
                    for m, e in enumerate(modes_of[i]):
                        yield [i, m, *map(float, e), mode_labels[i][m]]
                else:
                    yield [i, "", *nan3, labels[i]]

        with _open_out(args.output) as out:
            write_rows(out, ["sample", "mode", *names, "status"], rows())
    _report_unsolved("fk", table, labels, reasons)
    return _finish("fk", table)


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


def add_commands(sub, design_help: str) -> None:
    """Register ``ik`` and ``fk`` on the subparsers ``sub``.

    Examples
    --------
    >>> from .main import build_parser
    >>> build_parser().parse_args(["ik", "-"]).func is cmd_ik
    True
    """
    p = sub.add_parser("ik", help="inverse kinematics: psi,theta,phi (deg) -> joint angles",
                       epilog=IK_EPILOG)
    p.add_argument("input", type=input_file,
                   help="CSV with columns psi,theta,phi (ZXZ Euler angles, deg) and a header "
                        "row; '-' for stdin")
    p.add_argument("-o", "--output", type=output_file(), metavar="FILE",
                   help="output CSV; its folder must exist (default: stdout)")
    p.add_argument("--design", type=design_arg, default="haptic", help=design_help)
    add_orientation_option(p, "the input's orientation columns")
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
    p.add_argument("--sigma-deg", type=float_in(1e-9, 180.0, lo_open=False), default=None,
                   metavar="DEG",
                   help="with --sensor: the readings' noise (1-sigma, deg), for the closed "
                        "form's verdicts (its consistency test and uncertainty) (default: "
                        f"{SIGMA_DEG:g}, the paper's)")
    add_orientation_option(p, "the output's orientation columns")
    p.add_argument("--covariance", action="store_true",
                   help="with --sensor: add the six unique entries of the 3x3 covariance in "
                   "{B} (rad^2), cov_xx, cov_xy, cov_xz, cov_yy, cov_yz, cov_zz (the order of "
                   "sensor_msgs/Imu.orientation_covariance) (default off)")
    p.set_defaults(func=cmd_fk)
