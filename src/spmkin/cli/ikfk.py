"""The runs of ``spmkin ik`` and ``spmkin fk`` (their options are in
:mod:`spmkin.cli.kinematics`, which imports this module only when one of them runs): CSV files
of poses (ZXZ Euler angles, deg) and joint angles (deg) through the inverse and forward
kinematics. Degrees in files; radians inside."""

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
from ..inverse import inverse_kinematics, unwrap_turns
from ..redundant import forward_kinematics_redundant
from ..sensors import ACTUATED, ALL_SENSORS
from ..status import Status
from .args import EXIT_BAD_INPUT, refuse_same_file
from .kinematics import SIGMA_DEG
from .orientation import (
    COV_FIELDS,
    DEFAULT,
    ORIENTATIONS,
    columns_from_rotations,
    covariance_six,
    rotations_from_columns,
)
from .tables import (
    COUNT,
    FIXED,
    SIGNIFICANT,
    TEXT,
    Table,
    TableError,
    label_codes,
    read_table,
    write_table,
)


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


def _report_unsolved(command: str, table: Table, codes: np.ndarray, reason_of_row) -> None:
    """One line on stderr when some rows were not solved (their status ``codes`` not ok): how
    many, and the first one (with a hint when the file's angles look like radians).
    ``reason_of_row(i)`` is the reason of row ``i`` ("" for its label)."""
    bad = np.flatnonzero(codes != int(Status.OK))
    if bad.size:
        i = int(bad[0])
        why = reason_of_row(i) or _KNOWN[codes[i]]
        print(f"spmkin {command}: {bad.size} of {codes.size} row(s) not solved (see the "
              f"status column); first: line {table.lines[i]}: {why}"
              f"{units_hint(table.values)}", file=sys.stderr)


# ------------------------------------------------------------------ ik / fk
#: the label of each status code, indexed by the code
_LABELS = np.array([Status(c).label if c in {int(s) for s in Status} else ""
                    for c in range(max(int(s) for s in Status) + 1)], dtype=object)


#: the labels a status code indexes (a code that is no status: "")
_KNOWN = tuple(_LABELS.tolist())


def _input_codes(table: Table) -> np.ndarray:
    """The status code of each input row (ok where the input has no status column)."""
    n = len(table.values)
    if table.status is None:
        return np.full(n, int(Status.OK), dtype=np.int64)
    if table.codes is not None:
        return table.codes.copy()
    return label_codes(table.status, _KNOWN)


def _carried(table: Table) -> np.ndarray:
    """The rows to solve: those whose input status (if any) is ok."""
    return _input_codes(table) == int(Status.OK)


#: The largest angle (deg) of an input file: beyond it a double no longer pins the angle
#: modulo 360 deg (its spacing is 1.9e-9 deg at 1e7 deg, and 360 deg from about 4e18), so
#: such a row is bad-input, not solved (a motor angle that turned 27 000 times is still read)
MAX_ANGLE_DEG = 1e7


def _huge_rows(values: np.ndarray, degrees: bool = True) -> np.ndarray:
    """The rows with an angle beyond :data:`MAX_ANGLE_DEG` (none when the columns are not
    angles).

    Examples
    --------
    >>> _huge_rows(np.array([[10.0, 1e308], [720.0, -30.0], [np.nan, 0.0]])).tolist()
    [True, False, False]
    """
    if not degrees or not len(values):
        return np.zeros(len(values), dtype=bool)
    with np.errstate(invalid="ignore"):
        return (np.abs(values) > MAX_ANGLE_DEG).any(axis=1)


def _or_huge(table: Table, huge: np.ndarray, reason_of_row):
    """``reason_of_row`` with the reason of a row of :func:`_huge_rows`."""
    def reason(i: int) -> str:
        if huge[i]:
            j = int(np.argmax(np.abs(table.values[i]) > MAX_ANGLE_DEG))
            return (f"bad-input: column {table.columns[j]} = {table.values[i, j]:g} deg, "
                    f"expected |angle| <= {MAX_ANGLE_DEG:g} deg (beyond it the angle modulo "
                    "360 deg is lost to rounding)")
        return reason_of_row(i)

    return reason


def run_ik(args: argparse.Namespace) -> int:
    """Run ``spmkin ik`` (see :func:`spmkin.cli.kinematics.cmd_ik`).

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
    codes = _input_codes(table)
    huge = _huge_rows(table.values, orientation in ("zxz-deg", "rpy-deg"))
    solve &= ~huge
    codes[huge] = int(Status.BAD_INPUT)
    joints = np.full((n, 9), np.nan)
    rows = np.flatnonzero(solve)
    if rows.size:
        R = rotations_from_columns(table.values[solve], orientation, rows)
        sol = inverse_kinematics(design, R)
        ok = sol.ok
        # what the encoders of this design read (its sensor model; the joint angles when it
        # has none), so that `spmkin fk` reads the file back as a device log
        got = sol.readings()
        readings = np.stack([got[s] for s in ALL_SENSORS], axis=-1)
        if getattr(args, "continuous", False):
            # the rows are a path in order: each actuated reading on the turn nearest the
            # solved row before it (the first as it is), as ContinuousIK.path does for theta1
            readings[:, :3] = unwrap_turns(readings[:, :3])
        joints[rows[ok]] = np.degrees(readings[ok])
        codes[rows] = sol.status
    position = np.full(n, -1)
    position[rows] = np.arange(rows.size)

    def reason_of_row(i: int) -> str:
        # only the first unsolved row is reported: its reason alone (from that row solved
        # again: the batch's reasons are one Python string per failed row)
        if position[i] < 0:
            return ""
        return str(inverse_kinematics(design, R[position[i]]).reason)

    with _open_out(args.output) as out:
        write_table(out, list(ALL_SENSORS) + ["status"],
                    [*((FIXED, joints[:, j]) for j in range(9)), (TEXT, codes)],
                    _KNOWN)
    _report_unsolved("ik", table, codes, _or_huge(table, huge, reason_of_row))
    return _finish("ik", table)


def run_fk(args: argparse.Namespace) -> int:
    """Run ``spmkin fk`` (see :func:`spmkin.cli.kinematics.cmd_fk`).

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
    codes = _input_codes(table)
    huge = _huge_rows(table.values)
    solve &= ~huge
    codes[huge] = int(Status.BAD_INPUT)
    rows_in = np.flatnonzero(solve)
    position = np.full(n, -1)
    position[rows_in] = np.arange(rows_in.size)
    rad = np.radians(table.values[solve])
    if args.sensor:
        euler = np.full((n, len(names)), np.nan)
        six = np.full((n, 6), np.nan)
        condition = np.full(n, np.nan)
        reason = np.full(0, "", dtype=object)
        if len(rad):
            sol = forward_kinematics_redundant(design, rad[:, :3], args.sensor, rad[:, 3],
                                               sigma=math.radians(args.sigma_deg
                                                                  or SIGMA_DEG))
            ok = sol.ok
            if ok.any():
                euler[rows_in[ok]] = columns_from_rotations(sol.R[ok], orientation,
                                                            check=False)
                if covariance:
                    six[rows_in[ok]] = covariance_six(sol.covariance[ok])
            condition[rows_in] = sol.condition
            codes[rows_in] = sol.status
            if not ok.all():
                reason = np.asarray(sol.reason, dtype=object).reshape(-1)

        def reason_of_row(i: int) -> str:
            return str(reason[position[i]]) if position[i] >= 0 and reason.size else ""

        with _open_out(args.output) as out:
            extra = list(COV_FIELDS) if covariance else []
            # the covariance (rad^2, of any scale): 16 significant digits, as spmkin stream
            write_table(out, ["sample", *names, "status", "condition", *extra],
                        [(COUNT, np.arange(n)),
                         *((FIXED, euler[:, j]) for j in range(len(names))),
                         (TEXT, codes), (FIXED, condition),
                         *((SIGNIFICANT, six[:, j]) for j in range(len(extra)))], _KNOWN)
    else:
        count = np.zeros(n, dtype=np.int64)  # the real assembly modes of each input row
        if len(rad):
            fk = forward_kinematics(design, rad)
            # each mode's own verdict (near-singular, outside the joint limits); read once
            mode_status = np.asarray(fk.mode_status)
            valid = np.asarray(fk.valid)
            count[rows_in] = valid.sum(axis=1)
            none = rows_in[count[rows_in] == 0]
            codes[none] = int(Status.UNREACHABLE)
            # by row, then by mode; the solver's own rotations: not tested again
            e = columns_from_rotations(fk.R[valid], orientation, check=False)
            mode_codes = mode_status[valid]
        else:
            e = np.zeros((0, len(names)))
            mode_codes = np.zeros(0, dtype=np.int64)
        # one output row per mode, or one row with an empty mode where there is none
        per_row = np.maximum(count, 1)
        sample = np.repeat(np.arange(n), per_row)
        first = np.cumsum(per_row) - per_row
        mode = np.arange(sample.size) - first[sample]
        has = count[sample] > 0
        mode = np.where(has, mode, -1)
        angles = np.full((sample.size, len(names)), np.nan)
        angles[has] = e
        status = codes[sample]
        status[has] = mode_codes

        def reason_of_row(i: int) -> str:
            if position[i] >= 0 and count[i] == 0:
                return "no real assembly mode (the actuated angles are not reachable together)"
            return ""

        with _open_out(args.output) as out:
            write_table(out, ["sample", "mode", *names, "status"],
                        [(COUNT, sample), (COUNT, mode),
                         *((FIXED, angles[:, j]) for j in range(len(names))),
                         (TEXT, status)], _KNOWN)
    _report_unsolved("fk", table, codes, _or_huge(table, huge, reason_of_row))
    return _finish("fk", table)


