"""The ``spmkin stream`` command: options, their checks, and the run.

A bad option (a sensor name, a non-positive rate or threshold, a file that cannot be read or
written, a UDP address in use) stops the command before any input is read, with a one-line
message naming the option and exit code 2.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from ..errors import InputError, SpmkinError
from .args import (
    ORIENTATION_COLUMNS,
    add_design_option,
    add_output_option,
    add_sensors_option,
    add_sigma_option,
    refuse_same_file,
)

#: The ROS 2 messages of ``--mcap-out`` (see docs/ROS2.md).
MCAP_MESSAGES = ("imu", "quaternion")

EXIT_USAGE = 2


class OptionError(InputError):
    """An option of ``spmkin stream`` has a bad value.

    Examples
    --------
    >>> try:
    ...     parse_address("localhost", "--udp")
    ... except OptionError as exc:
    ...     print(isinstance(exc, InputError), str(exc)[:22])
    True --udp: expected HOST:P
    """


def parse_address(text: str, option: str = "address") -> tuple[str, int]:
    """``HOST:PORT`` -> (host, port).

    Examples
    --------
    >>> parse_address("127.0.0.1:9000")
    ('127.0.0.1', 9000)
    """
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise OptionError(f"{option}: expected HOST:PORT with a port 0-65535, got {text!r}")
    return host, int(port)


def _positive(value, option: str, unit: str) -> float | None:
    if value is None:
        return value
    if not (math.isfinite(value) and value > 0):
        raise OptionError(f"{option}: expected a number > 0 ({unit}), got {value!r}")
    return float(value)


def _os_error(option: str, path: str, exc: OSError, what: str) -> OptionError:
    return OptionError(f"{option}: cannot {what} {path!r}: {exc.strerror or exc}")


def cmd_stream(args: argparse.Namespace) -> int:
    """``spmkin stream``: solve a stream of readings (a file, stdin, UDP or a ROS 2 bag) sample by
    sample with the tracker, writing one record per sample in input order.

    Examples
    --------
    >>> import contextlib, io, os, tempfile
    >>> from spmkin.cli import main
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "log.csv")
    ...     with open(path, "w") as fh:
    ...         _ = fh.write("t,theta1A,theta1B,theta1C,theta3A\\n0.5,170,-170,10,0\\n")
    ...     out = io.StringIO()
    ...     with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
    ...         code = main(["stream", path, "--format", "jsonl"])
    >>> code, out.getvalue().count('"status": "unreachable"')
    (0, 1)
    """
    # start-up: the library and numpy load when the command runs, not when it is parsed
    import socket

    import numpy as np

    from ..atomic import atomic_output
    from ..rotations import rotation_from_euler
    from ..stream.solver import StreamSolver
    from ..stream.sources import bind_udp

    sensors = list(args.sensors)  # checked by the parser
    sigma_deg = float(args.sigma_deg)  # in [SIGMA_MIN_DEG, 180] (checked by the parser)
    near = _positive(args.near_singular, "--near-singular", "sensor sigmas")
    rate = _positive(args.rate, "--rate", "samples/s")
    idle = _positive(args.idle_timeout, "--idle-timeout", "s")
    if args.rate is not None and not args.replay:
        raise OptionError("--rate: only with --replay")
    if args.idle_timeout is not None and not args.udp:
        raise OptionError("--idle-timeout: only with --udp (a file or standard input ends "
                          "at its end)")
    design = args.design  # loaded (and checked) as the command line was parsed
    initial = None
    if args.initial is not None:
        if not all(map(math.isfinite, args.initial)):
            raise OptionError(f"--initial: expected three finite angles (deg), got "
                              f"{args.initial}")

        initial = rotation_from_euler(*np.radians(args.initial))
    assert near is not None  # the option has a default
    render = None
    if args.render is not None:
        if args.mcap_out:
            raise OptionError("--render: not with --mcap-out (the ROS 2 messages carry no "
                              "torques); write the records with -o instead")
        from ..stream.render import RenderSpecError, StreamRenderer, load_render_spec

        try:
            render = StreamRenderer(*load_render_spec(args.render, design))
        except RenderSpecError as exc:
            raise OptionError(f"--render: {exc}") from None
    joint_map = _mcap_options(args)
    solver = StreamSolver(design, sensors, math.radians(sigma_deg), near_singular=near,
                          initial=initial, unwrap=args.unwrap,
                          covariance=bool(args.covariance or args.mcap_out))
    if not solver.closed_form and initial is None:
        raise OptionError("--initial: required when --sensors does not include theta1A, "
                          "theta1B, theta1C and a passive joint (it picks the assembly mode)")
    udp_out = parse_address(args.udp_out, "--udp-out") if args.udp_out else None
    if udp_out is not None:
        if udp_out[1] == 0:
            raise OptionError(f"--udp-out: expected a destination port 1-65535, got "
                              f"{args.udp_out!r}")

        try:  # a destination that does not resolve would lose every record silently
            socket.getaddrinfo(udp_out[0], udp_out[1], socket.AF_INET, socket.SOCK_DGRAM)
        except OSError as exc:
            raise OptionError(f"--udp-out: cannot resolve {udp_out[0]!r} ({exc})") from None
    sources = [o for o, v in (("--replay", args.replay), ("--udp", args.udp),
                              ("--mcap-in", args.mcap_in),
                              ("input", args.input not in (None, "-"))) if v]
    if len(sources) > 1:
        raise OptionError(f"{sources[1]}: one input at a time, got {' and '.join(sources)}")
    # an output that is the input (or the design) would be read back as it grows: refuse
    try:
        refuse_same_file({"-o/--output": args.output, "--mcap-out": args.mcap_out},
                         {"the input file": args.input, "--replay": args.replay,
                          "--mcap-in": args.mcap_in, "--joint-map": args.joint_map,
                          "--render": args.render,
                          "--design": design})
    except InputError as exc:
        raise OptionError(str(exc)) from None
    # open the input first, then the output: a bad option leaves no half-written file
    fh = sock = None
    if args.replay:
        try:
            fh = open(args.replay, "rb")
        except OSError as exc:
            raise _os_error("--replay", args.replay, exc, "read") from None
    elif args.udp:
        host, port = parse_address(args.udp, "--udp")
        try:
            sock = bind_udp(host, port)
        except OSError as exc:
            raise OptionError(f"--udp: cannot listen on {args.udp}: "
                              f"{exc.strerror or exc}") from None
    elif args.input not in (None, "-"):
        try:
            fh = open(args.input, "rb")
        except OSError as exc:
            raise _os_error("input", args.input, exc, "read") from None
    out = None
    try:
        if args.output and args.output != "-":
            try:
                out = open(args.output, "wb")
            except OSError as exc:
                raise _os_error("-o/--output", args.output, exc, "write") from None
        stream = out if out is not None else (None if udp_out or args.mcap_out
                                              else sys.stdout)
        try:
            if args.mcap_out:
                with atomic_output(args.mcap_out, binary=True) as bag:
                    return _run(args, sensors, solver, stream, udp_out, fh, sock, rate, idle,
                                bag=bag, joint_map=joint_map)
            return _run(args, sensors, solver, stream, udp_out, fh, sock, rate, idle,
                        joint_map=joint_map, render=render)
        except BrokenPipeError:
            raise
        except OSError as exc:  # a full disk, a vanished device: the records so far stay
            raise InputError(f"reading or writing the stream failed: "
                             f"{exc.strerror or exc}") from None
    finally:
        if out is not None:
            try:
                out.close()
            except OSError:  # already reported (a full disk)
                pass
        if fh is not None:
            fh.close()
        if sock is not None:
            sock.close()


def _mcap_options(args) -> dict[str, str] | None:
    """The checks of the MCAP options before any input is read; the joint map."""
    if (args.topic is not None or args.joint_map is not None) and not args.mcap_in:
        raise OptionError(f"{'--topic' if args.topic is not None else '--joint-map'}: only "
                          "with --mcap-in")
    if args.mcap_message is not None and not args.mcap_out:
        raise OptionError("--mcap-message: only with --mcap-out")
    if not (args.mcap_in or args.mcap_out):
        return None
    from ..stream import mcap  # the optional extra ros, loaded only when asked

    try:
        mcap.ros_libraries()
    except mcap.MissingExtraError as exc:
        raise OptionError(f"{'--mcap-in' if args.mcap_in else '--mcap-out'}: {exc}") from None
    joint_map = None
    if args.joint_map is not None:
        try:
            joint_map = mcap.load_joint_map(args.joint_map)
        except SpmkinError as exc:
            raise OptionError(f"--joint-map: {exc}") from None
    if args.mcap_in:
        topic = args.topic or "/joint_states"
        try:
            topics = mcap.mcap_topics(args.mcap_in)
        except SpmkinError as exc:
            raise OptionError(f"--mcap-in: {exc}") from None
        if topic not in topics:
            raise OptionError(f"--topic: expected a topic of {args.mcap_in!r} ("
                              f"{', '.join(sorted(topics)) or 'none'}), got {topic!r}")
        if topics[topic] != mcap.JOINT_STATE:
            raise OptionError(f"--topic: expected a topic of type {mcap.JOINT_STATE}, got "
                              f"{topic!r} of type {topics[topic]}")
    return joint_map


class _Writers:
    """Several record writers as one (the text records and the bag)."""

    def __init__(self, writers):
        self.writers = writers

    @property
    def dropped(self) -> int:
        return sum(w.dropped for w in self.writers)

    def write(self, records) -> None:
        for w in self.writers:
            w.write(records)

    def warm_up(self) -> None:
        for w in self.writers:
            w.warm_up()

    def close(self) -> None:
        for w in self.writers:
            w.close()


def _run(args, sensors, solver, stream, udp_out, fh, sock, rate, idle, bag=None,
         joint_map=None, render=None) -> int:
    import gc

    from ..stream.loop import LatencyHistogram, StopGuard, run_stream
    from ..stream.parse import LineParser
    from ..stream.sinks import RecordWriter
    from ..stream.sources import MAX_REPLAY_GAP, fd_batches, replay_batches, udp_batches

    writers: list[Any] = []
    if stream is not None or udp_out is not None:
        writers.append(RecordWriter(args.format, stream, udp_out, unwrap=args.unwrap,
                                    orientation=args.orientation, covariance=args.covariance,
                                    render=render is not None))
    if bag is not None:
        from ..stream.mcap import McapRecordWriter

        writers.append(McapRecordWriter(bag, message=args.mcap_message or "imu"))
    writer: Any = writers[0] if len(writers) == 1 else _Writers(writers)
    parser: Any = LineParser(sensors)
    if args.mcap_in:
        from ..stream.mcap import JointStateParser, joint_state_batches

        parser = JointStateParser(sensors, joint_map)
    latency = LatencyHistogram()
    solver.warm_up()
    writer.warm_up()
    if render is not None:
        render.warm_up()
    # long-lived objects out of the collector's way, and fewer collections: shorter pauses
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 50, 100)
    guard = StopGuard()
    guard.install()
    if args.stats and not args.udp:
        print("spmkin stream: ready", file=sys.stderr, flush=True)
    try:
        if args.mcap_in:
            batches = joint_state_batches(args.mcap_in, args.topic or "/joint_states")
        elif args.replay:
            def on_gap(line: int, step: float) -> None:
                print(f"spmkin stream: --replay: t steps by {step:g} s at line {line}: "
                      f"replayed after {MAX_REPLAY_GAP:g} s (every gap over "
                      f"{MAX_REPLAY_GAP:g} s is shortened to it)", file=sys.stderr, flush=True)

            batches = replay_batches(fh, rate, sensors, on_gap)
        elif sock is not None:
            batches = udp_batches(sock, idle, args.busy_poll)
        elif fh is not None:
            batches = fd_batches(fh.fileno())
        else:
            batches = fd_batches(sys.stdin.fileno(), busy_poll=args.busy_poll)
        stats = run_stream(batches, parser, solver, writer, latency, guard, render=render)
    finally:
        writer.close()
        guard.uninstall()
    if args.stats:
        s = latency.summary()
        dropped = f"; {writer.dropped} datagram(s) not sent" if writer.dropped else ""
        print(f"spmkin stream: {stats.samples} records ({stats.bad} bad input) in "
              f"{stats.seconds:.3f} s; latency read->write p50 {s['p50_us']:.1f} us, p99 "
              f"{s['p99_us']:.1f} us, max {s['max_us']:.1f} us; peak memory "
              f"{_peak_memory_mb():.1f} MB{dropped}", file=sys.stderr)
    return 0


def _peak_memory_mb() -> float:
    """Peak resident memory of this process image (MB): VmHWM on Linux (reset at exec,
    unlike ru_maxrss, which a forked child inherits from its parent)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    import resource  # Unix only: the fallback when /proc is missing

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _number(text: str) -> float:
    try:
        if "_" in text or not text.isascii():  # float() reads 1_0 and fullwidth digits
            raise ValueError
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def _one_line_error(parser: argparse.ArgumentParser):
    def error(message: str):
        print(f"{parser.prog}: error: {message}", file=sys.stderr)
        sys.exit(EXIT_USAGE)

    return error


def add_commands(sub, design_help: str) -> None:
    """Register ``spmkin stream`` on the subcommands ``sub`` of the spmkin parser.

    Examples
    --------
    >>> from .args import Parser
    >>> parser = Parser(prog="spmkin")
    >>> add_commands(parser.add_subparsers(dest="command"), "a preset or a TOML file")
    >>> args = parser.parse_args(["stream", "--format", "jsonl", "--sensors",
    ...                           "theta1A,theta1B,theta1C,theta3A"])
    >>> args.format, args.func is cmd_stream
    ('jsonl', True)
    """
    p = sub.add_parser(
        "stream", help="sensor samples in, orientations out (1 kHz and more)",
        description="One record per non-blank input line, in order: t, psi, theta, phi (deg), "
        "qw..qz, sigma_deg, status (ok, near-singular, glitch, inconsistent; without an "
        "orientation: unreachable, unobservable, not-converged, no-start, bad-input), "
        "error. Input: CSV 't,<sensors>' in degrees (header optional) or JSON lines.")
    p.error = _one_line_error(p)  # one line, exit code 2, for every bad option
    p.add_argument("input", nargs="?", default="-",
                   help="input file of sample lines (default '-': standard input)")
    add_design_option(p, f"{design_help} (default haptic)")
    add_sensors_option(p, "comma-separated sensor names, in the input's column order",
                       default="theta1A,theta1B,theta1C,theta3A", minimum=3)
    add_sigma_option(p)
    p.add_argument("--format", choices=("csv", "jsonl"), default="csv",
                   help="output format (default %(default)s)")
    add_output_option(p, "output file (default: standard output)")
    p.add_argument("--udp", metavar="HOST:PORT",
                   help="read datagrams on this local address (default: off)")
    p.add_argument("--udp-out", metavar="HOST:PORT",
                   help="send each record as a datagram to this address (default: off)")
    p.add_argument("--idle-timeout", type=_number, default=None,
                   help="with --udp: stop after this many seconds without data (s, > 0; "
                   "default: never)")
    p.add_argument("--replay", metavar="LOG",
                   help="replay a recorded log file of sample lines at its own pace (its t "
                   "column, s; a gap of t over 1 s is replayed as 1 s, noted on stderr) or at "
                   "--rate (default: off)")
    p.add_argument("--rate", type=_number,
                   help="with --replay: samples per second (samples/s, > 0; default: the "
                   "log's own pace, from its t column in seconds)")
    p.add_argument("--near-singular", type=_number, default=10.0,
                   help="flag samples whose 1-sigma uncertainty exceeds this many sensor "
                   "sigmas (sensor sigmas, > 0; default %(default)s)")
    p.add_argument("--initial", type=_number, nargs=3, metavar=("PSI", "THETA", "PHI"),
                   help="starting orientation, ZXZ Euler angles (deg; default: none), needed "
                   "without theta1A-C and a passive sensor")
    p.add_argument("--stats", action="store_true",
                   help="print record count, latency and peak memory at the end (default off)")
    p.add_argument("--unwrap", action="store_true",
                   help="add a column yaw_deg: the continuous (unwrapped) rotation about the "
                        "design's symmetry axis (deg), with no jump at +-180 deg, for a "
                        "coaxial SPM that turns without limit (default: off)")
    p.add_argument("--orientation", choices=tuple(ORIENTATION_COLUMNS), default=None,
                   help="the orientation columns: zxz-deg (psi, theta, phi), rpy-deg (roll, "
                   "pitch, yaw: extrinsic xyz, ROS), quat-wxyz, quat-xyzw (ROS order) or matrix "
                   "(r11..r33), named in the header (default: psi, theta, phi and qw..qz)")
    p.add_argument("--covariance", action="store_true",
                   help="add the six unique entries of the 3x3 orientation covariance in {B} "
                   "(rad^2): cov_xx, cov_xy, cov_xz, cov_yy, cov_yz, cov_zz, the order of "
                   "sensor_msgs/Imu.orientation_covariance (default off)")
    p.add_argument("--mcap-in", metavar="BAG",
                   help="read sensor_msgs/msg/JointState messages from this MCAP file "
                   "(positions rad, header stamps as t; needs the extra ros; default: off)")
    p.add_argument("--topic", default=None,
                   help="with --mcap-in: the JointState topic (default /joint_states)")
    p.add_argument("--joint-map", metavar="TOML", default=None,
                   help="with --mcap-in: a TOML file [joints] \"ROS name\" = \"sensor\" "
                   "(default: the joint names are spmkin's sensor names)")
    p.add_argument("--mcap-out", metavar="BAG",
                   help="write each record as ROS 2 messages to this MCAP file: the "
                   "orientation on /spmkin/orientation, a DiagnosticStatus on /spmkin/status "
                   "(the text records then go only to -o; default: off)")
    p.add_argument("--mcap-message", choices=MCAP_MESSAGES, default=None,
                   help="with --mcap-out: sensor_msgs/msg/Imu (imu, with the covariance) or "
                   "geometry_msgs/msg/QuaternionStamped (quaternion) (default imu)")
    p.add_argument("--render", metavar="SPEC",
                   help="haptic rendering: a TOML file (limits_nm, optional torque_nm, [spring], "
                   "[wall]; angles in deg) whose motor torques each record gains as tau_A, "
                   "tau_B, tau_C (N m) with a render_status (default: off; not with "
                   "--mcap-out)")
    p.add_argument("--busy-poll", action="store_true",
                   help="spin instead of sleeping between samples: a busy core, lower latency "
                   "(default off)")
    p.set_defaults(func=cmd_stream)
