"""``spmkin ik`` and ``spmkin fk``: their options (the runs are in :mod:`spmkin.cli.ikfk`,
imported when one of them runs). CSV files of poses (ZXZ Euler angles, deg) and joint angles
(deg) through the inverse and forward kinematics. Degrees in files; radians inside."""

from __future__ import annotations

import argparse

from ..sensors import PASSIVE
from .args import (
    add_design_option,
    add_orientation_option,
    add_output_option,
    add_sigma_option,
    input_file,
)

#: the readings' noise of the closed form's verdicts when --sigma-deg is not given (the paper's)
SIGMA_DEG = 0.04


def cmd_ik(args: argparse.Namespace) -> int:
    """``spmkin ik``: the nine joint angles (deg) and a status of every pose (ZXZ deg) of a
    CSV file, to standard output or ``-o`` (written atomically).

    Examples
    --------
    >>> import contextlib, io, os, tempfile
    >>> from .main import main as _main
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path, out = os.path.join(tmp, "poses.csv"), os.path.join(tmp, "joints.csv")
    ...     with open(path, "w") as fh:
    ...         _ = fh.write("psi,theta,phi\\n0,170,0\\n0,0,30\\n")
    ...     with contextlib.redirect_stderr(io.StringIO()):
    ...         code = _main(["ik", path, "-o", out])
    ...     rows = open(out).read().splitlines()
    >>> code, [r.split(",")[-1] for r in rows[1:]]  # out of reach: a status, not an error
    (0, ['ok', 'unreachable'])
    """
    from .ikfk import run_ik  # start-up: the library loads when the command runs

    return run_ik(args)


def cmd_fk(args: argparse.Namespace) -> int:
    """``spmkin fk``: the platform orientation of every row of joint angles (deg) of a CSV
    file: every assembly mode from the three actuated angles, or the closed form with its
    condition (and ``--covariance``) from a fourth sensor (``--sensor``).

    Examples
    --------
    >>> import contextlib, io, os, tempfile
    >>> from .main import main as _main
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "joints.csv")
    ...     with open(path, "w") as fh:
    ...         _ = fh.write("theta1A,theta1B,theta1C,theta3A\\n59.523035,55.046119,86.86855,"
    ...                      "41.23\\n")
    ...     out = io.StringIO()
    ...     with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
    ...         code = _main(["fk", path, "--sensor", "theta3A", "--covariance"])
    >>> out.getvalue().splitlines()[0].split(",")[:6]
    ['sample', 'psi', 'theta', 'phi', 'status', 'condition']
    """
    from .ikfk import run_fk  # start-up: the library loads when the command runs

    return run_fk(args)


IK_EPILOG = """\
Output: one row per input row, in input order: the nine joint angles theta1A ... theta3C
(deg) and a status column: ok, or why the row has no solution (unreachable: the pose is
outside the workspace of the design's working mode; bad-input, degenerate); the angles of
such a row are empty. An input that has a status column (the output of fk) is read the same
way: a row whose status is not ok is passed through unsolved. Angles with 12 decimals
(trailing zeros dropped); a row with an angle beyond 1e7 deg is bad-input.
"""

FK_EPILOG = """\
Input: the CSV written by 'spmkin ik' works as is. When it has a status column, a row whose
status is not ok (e.g. unreachable, with empty angles) is not solved: it is written with its
status and empty angles, and fk goes on. Output without --sensor: one row per real assembly
mode (sample = input row from 0, mode from 0, psi, theta, phi in deg, status ok), or one row
with an empty mode and a status (unreachable: no real assembly mode). With --sensor: one row
per input row, its status (ok, ill-posed, ...) and the closed form's condition (0 to 1).
Numbers: angles and the condition with 12 decimals (trailing zeros dropped: 1e-12 deg, far
below any encoder), the covariance (--covariance) with 16 significant digits (%.16g). A row
with an angle beyond 1e7 deg is bad-input (its angle modulo 360 deg is lost to rounding).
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
    add_output_option(p, "output CSV; its folder must exist (default: stdout)")
    add_design_option(p, design_help)
    add_orientation_option(p, "the input's orientation columns")
    p.add_argument("--continuous", action="store_true",
                   help="continuous motor commands: the rows are a path in order, and each "
                        "row's theta1A-C (deg) is on the turn nearest the row before (no jump "
                        "at +-180 deg; a half turn exactly goes forward); the passive angles "
                        "stay wrapped (default: every angle in (-180, 180])")
    p.set_defaults(func=cmd_ik)

    p = sub.add_parser("fk", help="forward kinematics: actuated angles (deg) -> orientations",
                       epilog=FK_EPILOG)
    p.add_argument("input", type=input_file,
                   help="CSV with columns theta1A,theta1B,theta1C (deg), the --sensor column "
                        "and optionally status, with a header row; '-' for stdin")
    add_output_option(p, "output CSV; its folder must exist (default: stdout)")
    add_design_option(p, design_help)
    p.add_argument("--sensor", choices=PASSIVE,
                   help="a fourth sensor on a passive joint (its column in deg): closed form, "
                        "one row per sample (default: none, every assembly mode)")
    add_sigma_option(p, "with --sensor: the readings' noise (1-sigma, deg), for the closed "
                        "form's verdicts (its consistency test and uncertainty) (default: "
                        f"{SIGMA_DEG:g}, the paper's)", default=None)
    add_orientation_option(p, "the output's orientation columns")
    p.add_argument("--covariance", action="store_true",
                   help="with --sensor: add the six unique entries of the 3x3 covariance in "
                   "{B} (rad^2), cov_xx, cov_xy, cov_xz, cov_yy, cov_yz, cov_zz (the order of "
                   "sensor_msgs/Imu.orientation_covariance), with 16 significant digits "
                   "(%%.16g, as spmkin stream: a covariance of 1e-9 rad^2 keeps its digits; "
                   "the angles have 12 decimals, 1e-12 deg) (default off)")
    p.set_defaults(func=cmd_fk)
