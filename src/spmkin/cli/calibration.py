"""The ``calibrate`` and ``simulate-log`` commands (degrees at the command line and in files).

Log CSV: a header ``t,theta1A,...`` (the input of ``spmkin stream``), readings in degrees.
Pose CSV (``calibrate --plan`` output, ``simulate-log --poses`` input): ``t,psi,theta,phi``
(ZXZ Euler angles in degrees).

``calibrate`` prints the parameter table on stdout (on stderr with ``-o -``, which writes the
calibrated design's TOML to stdout) and exits 0 when the fit is ok. When it ran but its
verdict is not ok (it did not
converge, or it fails its goodness-of-fit test: the model does not explain the log, and its
1-sigmas are not the uncertainty) it prints the table, then one line ``spmkin calibrate:
verdict: not ok: REASON`` on stderr, still writes ``-o`` (and the report) for inspection, and
exits with :data:`EXIT_NOT_OK` (3); 2 is bad input, 1 a bug.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys

from ..errors import InputError
from ..sensors import ALL_SENSORS
from .args import (
    PRESET_NAMES,
    add_design_option,
    add_output_option,
    add_sensors_option,
    add_sigma_option,
    float_in,
    input_file,
    int_in,
    nonneg_int,
    output_dir,
    output_file,
    positive_int,
    refuse_same_file,
)

TYPE_CHECKING = False  # (typing.TYPE_CHECKING, see spmkin/__init__.py)
if TYPE_CHECKING:  # start-up: the library and numpy load when a command runs
    import numpy as np


#: Exit code of ``calibrate`` when the fit ran but its verdict is not ok (not converged, or
#: the model does not explain the log): 1 is reserved for a bug of spmkin, 2 for bad input.
EXIT_NOT_OK = 3

_DESIGN_HELP = f"a preset ({', '.join(PRESET_NAMES)}) or a TOML design file (default haptic)"


def add_commands(sub, design_help: str | None = None) -> None:
    """Add ``calibrate`` and ``simulate-log`` to the subparsers of ``spmkin``.

    Examples
    --------
    >>> from .args import Parser
    >>> parser = Parser(prog="spmkin")
    >>> add_commands(parser.add_subparsers(dest="command"))
    >>> args = parser.parse_args(["simulate-log", "-o", "log.csv", "-n", "20"])
    >>> args.samples, args.sensors, args.func is cmd_simulate_log
    (20, ('theta1A', 'theta1B', 'theta1C', 'theta2A', 'theta3A'), True)
    """
    design_help = design_help or _DESIGN_HELP
    p = sub.add_parser("calibrate", help="identify the as-built geometry and encoder offsets "
                       "from a log of redundant readings (or plan the poses of such a log)",
                       epilog="Exit code: 0 ok; 3 the fit ran but its verdict is not ok (not "
                       "converged, or the model does not explain the log: its 1-sigmas are "
                       "not trustworthy), with a last line 'verdict: not ok: REASON' on "
                       "stderr and -o still written; 2 bad input.")
    p.add_argument("log", nargs="?", type=input_file,
                   help="log CSV: t,theta1A,... in degrees (required unless --plan)")
    add_design_option(p, f"{design_help}: the nominal model (default haptic)")
    add_sensors_option(p, "comma-separated sensors to use (default: every sensor column of "
                          "the log)")
    p.add_argument("--params", default="offsets",
                   help="comma-separated groups (offsets, links, axes) and/or parameter names "
                   "(default offsets)")
    add_sigma_option(p)
    add_output_option(p, "calibrated design TOML (or poses CSV with --plan); default: none "
                        "(print the parameter table only)")
    p.add_argument("--report", metavar="DIR", type=output_dir,
                   help="write a report (Markdown, HTML, PNG) into DIR; default: none")
    p.add_argument("--truth", type=input_file,
                   help="the true design TOML of a simulated log (report only; default none)")
    p.add_argument("--truth-poses", type=input_file,
                   help="the true orientations of a simulated log, a poses CSV (report only: "
                   "accuracy against them; default none)")
    p.add_argument("--plan", type=positive_int, metavar="N",
                   help="plan N poses (D-optimal) instead of calibrating (default: calibrate)")
    p.add_argument("--candidates", type=positive_int,
                   help="with --plan: the pool of random poses to choose from (default "
                   "max(2000, 4 N))")
    p.add_argument("--seed", type=nonneg_int, default=0, help="random seed (>= 0; default 0)")
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser("simulate-log", help="readings of a simulated as-built device")
    add_design_option(p, f"{design_help}: the drawing (default haptic)")
    p.add_argument("--perturb", type=float_in(0.0, 90.0, lo_open=False), default=0.2,
                   metavar="SCALE_DEG",
                   help="1-sigma error of every parameter (deg, >= 0; default 0.2)")
    p.add_argument("-n", "--samples", type=int_in(1, 10_000_000), default=500,
                   help="random poses (default 500)")
    p.add_argument("--poses", type=input_file,
                   help="poses CSV t,psi,theta,phi (deg) instead of random ones (default none)")
    add_sensors_option(p, "comma-separated sensors of the log",
                       default="theta1A,theta1B,theta1C,theta2A,theta3A")
    add_sigma_option(p, zero=True)
    p.add_argument("--counts-per-turn", type=positive_int,
                   help="quantise the readings to this many counts per turn (default: none)")
    p.add_argument("--outliers", type=nonneg_int, default=0,
                   help="poses with a gross error (default 0)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="random seed (>= 0; default 0)")
    add_output_option(p, "log CSV, required", required=True)
    p.add_argument("--format", choices=("csv", "mcap"), default="csv",
                   help="csv (t and readings in deg) or mcap (sensor_msgs/msg/JointState on "
                   "/joint_states, positions rad; needs the extra ros) (default csv)")
    p.add_argument("--truth", type=output_file(),
                   help="write the true device as a design TOML (default: none)")
    p.add_argument("--truth-poses", type=output_file(),
                   help="write the true orientations as a poses CSV (default: none)")
    p.set_defaults(func=cmd_simulate_log)


def read_log(path: str, sensors=None) -> tuple[tuple[str, ...], np.ndarray]:
    """Sensors and readings (n, m) in rad of a log CSV (degrees).

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "log.csv")
    ...     with open(path, "w") as fh:
    ...         _ = fh.write("t,theta1A,theta1B,theta1C,theta3A\\n0,10,20,30,5\\n")
    ...     sensors, z = read_log(path)
    >>> sensors, np.round(np.degrees(z), 9).tolist()
    (('theta1A', 'theta1B', 'theta1C', 'theta3A'), [[10.0, 20.0, 30.0, 5.0]])
    """
    import numpy as np

    from .tables import TableError, read_table

    try:
        fh = open(path, newline="")
    except OSError as exc:
        raise TableError(f"cannot read {path}: {exc.strerror}") from None
    with fh:
        first = fh.readline()
        header = [h.strip() for h in next(csv.reader([first]))] if first else []
        if sensors is None:
            sensors = tuple(h for h in header if h in ALL_SENSORS)
            if not sensors:
                raise TableError(f"{path}, line 1: no sensor column (expected some of "
                                 f"{', '.join(ALL_SENSORS)}, header has "
                                 f"{', '.join(header) or 'nothing'})", 1)
        fh.seek(0)
        table = read_table(fh, sensors, path)
    if table.error is not None:
        raise table.error
    return tuple(sensors), np.radians(table.values)


def _read_poses(path: str) -> np.ndarray:
    import numpy as np

    from ..rotations import rotation_from_euler
    from .tables import TableError, read_table

    try:
        fh = open(path, newline="")
    except OSError as exc:
        raise TableError(f"cannot read {path}: {exc.strerror}") from None
    with fh:
        table = read_table(fh, ("psi", "theta", "phi"), path)
    if table.error is not None:
        raise table.error
    rad = np.radians(table.values)
    return rotation_from_euler(rad[:, 0], rad[:, 1], rad[:, 2])


def _write_poses(path: str, R: np.ndarray) -> None:
    import numpy as np

    from ..atomic import atomic_output
    from ..rotations import euler_from_rotation
    from .tables import write_rows

    e = np.degrees(euler_from_rotation(R))
    with atomic_output(path) as out:
        write_rows(out, ["t", "psi", "theta", "phi"],
                   ([float(i), *map(float, e[i])] for i in range(len(e))))


def cmd_calibrate(args: argparse.Namespace) -> int:
    """``spmkin calibrate``: self-calibrate a design from a log of redundant readings: the
    parameter table on stdout, the calibrated design as TOML (``-o``); exit code 3 when the
    fit is not ok.

    Examples
    --------
    >>> import contextlib, io, os, tempfile
    >>> from spmkin.cli import main
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     log = os.path.join(tmp, "log.csv")
    ...     # a device whose geometry is the drawing's: offsets explain it (else exit code 3)
    ...     assert main(["simulate-log", "-n", "8", "--perturb", "0", "--sigma-deg", "0.01",
    ...                  "-o", log]) == 0
    ...     out = io.StringIO()  # the parameter table goes to stdout, warnings to stderr
    ...     with contextlib.redirect_stdout(out):
    ...         code = main(["calibrate", log, "--sigma-deg", "0.01", "-o",
    ...                      os.path.join(tmp, "calibrated.toml")])
    ...     written = os.path.exists(os.path.join(tmp, "calibrated.toml"))
    >>> code, "| offset_theta3A |" in out.getvalue(), written
    (0, True, True)
    """
    import numpy as np

    from ..atomic import atomic_write_text
    from ..calibration.plan import calibration_poses  # start-up: the solver loads scipy.stats
    from ..calibration.solve import calibrate  # start-up: the solver loads scipy.stats
    from ..design import Design
    from ..rotations import euler_from_rotation
    from .tables import write_rows

    refuse_same_file({"-o/--output": args.output},
                     {"the log": args.log, "--design": args.design, "--truth": args.truth,
                      "--truth-poses": args.truth_poses})
    design = Design.from_spec(args.design)
    params = [s.strip() for s in args.params.split(",") if s.strip()]
    sigma = math.radians(args.sigma_deg)
    if not (math.isfinite(sigma) and sigma > 0):
        raise InputError(f"--sigma-deg: expected a positive number, got {args.sigma_deg}")
    if args.plan is not None:
        if args.log is not None:
            raise InputError("calibrate --plan takes no log (it plans the poses of one)")
        sensors = args.sensors or ("theta1A", "theta1B", "theta1C", "theta2A", "theta3A")
        plan = calibration_poses(design, args.plan, params, sensors, sigma, seed=args.seed,
                                 candidates=args.candidates)
        if args.output:
            _write_poses(args.output, plan.R)
        else:
            e = np.degrees(euler_from_rotation(plan.R))
            write_rows(sys.stdout, ["t", "psi", "theta", "phi"],
                       ([float(i), *map(float, e[i])] for i in range(len(e))))
        print(plan.table(), file=sys.stderr)
        return 0
    if args.log is None:
        raise InputError("calibrate: expected a log CSV (or --plan N)")
    wanted = args.sensors
    if str(args.log).endswith(".mcap"):  # a ROS 2 bag of JointState messages (docs/ROS2.md)
        from ..stream.mcap import log_from_bag

        sensors, z = log_from_bag(args.log, sensors=wanted)
    else:
        sensors, z = read_log(args.log, wanted)
    # the truth of a simulated log is read before the fit: a bad file fails at once
    truth = Design.from_toml(args.truth) if args.truth else None
    truth_R = _read_poses(args.truth_poses) if args.truth_poses else None
    if truth_R is not None and len(truth_R) != len(z):
        raise InputError(f"--truth-poses: expected {len(z)} poses (one per log row), got "
                         f"{len(truth_R)}")
    if (truth is not None or truth_R is not None) and not args.report:
        raise InputError("--truth / --truth-poses: only used by the report; give --report DIR")
    readings = {s: z[:, q] for q, s in enumerate(sensors)}
    cal = calibrate(design, readings, sigma, params=params)
    # the parameter table is the command's result (stdout), unless -o - puts the TOML there
    table_out = sys.stderr if args.output == "-" else sys.stdout
    print(cal.table(), file=table_out)
    print(cal.message, file=table_out)
    table_out.flush()
    for w in cal.warnings:
        if "held at nominal" not in w:
            print(f"spmkin: warning: {w}", file=sys.stderr)
    if args.output:
        atomic_write_text(args.output, cal.design.to_toml())
    if args.report:
        from ..calibration.report import write_report  # start-up: the solver loads scipy.stats

        path = write_report(cal, args.report, truth=truth, truth_R=truth_R)
        print(f"report: {path}", file=sys.stderr)
    if not cal.ok:
        written = f"; {args.output} written for inspection" if args.output else ""
        print(f"spmkin calibrate: verdict: not ok: {cal.reason}{written}", file=sys.stderr)
        return EXIT_NOT_OK
    return 0


def cmd_simulate_log(args: argparse.Namespace) -> int:
    """``spmkin simulate-log``: a log of simulated readings of a design (with offsets and noise),
    the input of ``spmkin calibrate`` for trying it without a device.

    Examples
    --------
    >>> import os, tempfile
    >>> from spmkin.cli import main
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     log = os.path.join(tmp, "log.csv")
    ...     code = main(["simulate-log", "-n", "3", "--sensors", "theta1A,theta1B,theta1C,theta3A",
    ...                  "-o", log, "--truth", os.path.join(tmp, "truth.toml")])
    ...     lines = open(log).read().splitlines()
    >>> code, lines[0], len(lines)
    (0, 't,theta1A,theta1B,theta1C,theta3A', 4)
    """
    import numpy as np

    from ..atomic import atomic_output, atomic_write_text
    from ..calibration.simulate import perturbed, simulate_log  # start-up: loads scipy.stats
    from ..design import Design
    from .tables import write_rows

    refuse_same_file({"-o/--output": args.output, "--truth": args.truth,
                      "--truth-poses": args.truth_poses},
                     {"--design": args.design, "--poses": args.poses})
    design = Design.from_spec(args.design)
    sensors = args.sensors
    if not (math.isfinite(args.perturb) and args.perturb >= 0):
        raise InputError(f"--perturb: expected a non-negative number (deg), got {args.perturb}")
    if args.samples < 1:
        raise InputError(f"-n: expected a positive number of poses, got {args.samples}")
    if len(sensors) < 3:
        raise InputError(f"--sensors: expected three or more sensors (three unknown angles), "
                         f"got {list(sensors)}")
    dev = perturbed(design, math.radians(args.perturb), seed=args.seed)
    poses = _read_poses(args.poses) if args.poses else None
    n_poses = len(poses) if poses is not None else args.samples
    if args.outliers > n_poses:
        raise InputError(f"--outliers: expected at most the number of poses ({n_poses}), got "
                         f"{args.outliers}")
    log = simulate_log(dev.design, args.samples, math.radians(args.sigma_deg),
                       seed=args.seed + 1, sensors=sensors, poses=poses,
                       counts_per_turn=args.counts_per_turn, outliers=args.outliers)
    if getattr(args, "format", "csv") == "mcap":  # JointState messages, rad (docs/ROS2.md)
        from ..stream.mcap import write_joint_states

        with atomic_output(args.output, binary=True) as bag:
            write_joint_states(bag, log.t, {s: log.readings[s] for s in sensors})
    else:
        with atomic_output(args.output) as out:
            cols = [np.degrees(log.readings[s]) for s in sensors]
            write_rows(out, ["t", *sensors], ([float(log.t[i]), *(float(c[i]) for c in cols)]
                                              for i in range(len(log.t))))
    if args.truth:
        atomic_write_text(args.truth, dev.design.to_toml())
    if args.truth_poses:
        _write_poses(args.truth_poses, log.R)
    return 0
