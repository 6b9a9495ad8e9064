"""ROS 2 messages in MCAP files: joint readings in, orientations and statuses out.

Through the ``mcap`` and ``mcap-ros2-support`` packages (the extra ``ros``: ``pip install
spmkin[ros]``), no ROS installation. See ``docs/ROS2.md`` for the mapping in full.

In: ``sensor_msgs/msg/JointState`` on one topic. Each message is one sample: ``t`` is its
header stamp (``sec + nanosec * 1e-9``, s), its positions are joint readings (rad). A joint
name is an spmkin sensor name (``theta1A`` ...) or is mapped to one by a joint map (a TOML
file, :func:`load_joint_map`). A message is one ``bad-input`` record (as a bad CSV line is)
when a sensor's joint is missing, its position is not finite or out of range, the arrays'
lengths differ, or its stamp is earlier than the previous sample's (stamps must not go
back). A topic that is not in the file, a topic of another type, and a file that is not MCAP
or whose chunks are corrupt raise :class:`McapInputError` (one line; exit 2 at the command).

Out (:class:`McapRecordWriter`), per record, stamped with its ``t``:

- ``sensor_msgs/msg/Imu`` (default) or ``geometry_msgs/msg/QuaternionStamped`` on the
  orientation topic, for every record with an orientation: the quaternion as ROS orders it,
  ``(x, y, z, w)``; ``orientation_covariance`` the 3x3 covariance (rad^2, row-major, about x,
  y, z of {B}: the conventions' error ``e = log(R_est R^T)``); where the record carries only
  its scalar ``sigma``, ``sigma^2 I`` (an upper bound). The angular velocity and the linear
  acceleration are not known to the stream: zero with ``covariance[0] = -1``, the message's
  convention for "not estimated";
- ``diagnostic_msgs/msg/DiagnosticStatus`` on the status topic, for every record (those
  without an orientation too): ``level`` OK (ok), WARN (near-singular, glitch, inconsistent)
  or ERROR (no orientation), ``message`` the status and its reason, ``values`` the keys
  ``t``, ``status`` and ``sigma_deg``.
"""

from __future__ import annotations

import math
import struct
import time
import tomllib
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import InputError
from ..extras import MissingDependencyError
from ..sensors import ALL_SENSORS, parse_sensor
from ..status import Status
from . import cdr
from .parse import MAX_ABS_DEG, ParsedBatch, clip
from .sinks import Record, RecordBatch, orientation_columns

#: The orientation message types :class:`McapRecordWriter` writes.
ORIENTATION_MESSAGES = ("imu", "quaternion")
#: Messages per batch read from a file.
BATCH = 4096

_SEP = "=" * 80 + "\n"
_TIME = "int32 sec\nuint32 nanosec\n"
_HEADER = "builtin_interfaces/Time stamp\nstring frame_id\n"
_QUATERNION = "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
_VECTOR3 = "float64 x\nfloat64 y\nfloat64 z\n"


def _msgdef(main: str, *deps: tuple[str, str]) -> str:
    return main + "".join(f"{_SEP}MSG: {name}\n{text}" for name, text in deps)


#: ROS 2 message definitions (the text a ROS 2 bag holds in its schemas).
MSGDEFS = {
    "sensor_msgs/msg/JointState": _msgdef(
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\n"
        "float64[] effort\n",
        ("std_msgs/Header", _HEADER), ("builtin_interfaces/Time", _TIME)),
    "sensor_msgs/msg/Imu": _msgdef(
        "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"
        "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n"
        "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n"
        "float64[9] linear_acceleration_covariance\n",
        ("std_msgs/Header", _HEADER), ("builtin_interfaces/Time", _TIME),
        ("geometry_msgs/Quaternion", _QUATERNION), ("geometry_msgs/Vector3", _VECTOR3)),
    "geometry_msgs/msg/QuaternionStamped": _msgdef(
        "std_msgs/Header header\ngeometry_msgs/Quaternion quaternion\n",
        ("std_msgs/Header", _HEADER), ("builtin_interfaces/Time", _TIME),
        ("geometry_msgs/Quaternion", _QUATERNION)),
    "diagnostic_msgs/msg/DiagnosticStatus": _msgdef(
        "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\n"
        "string message\nstring hardware_id\ndiagnostic_msgs/KeyValue[] values\n",
        ("diagnostic_msgs/KeyValue", "string key\nstring value\n")),
}
JOINT_STATE = "sensor_msgs/msg/JointState"
#: DiagnosticStatus levels of the statuses.
LEVEL_OK, LEVEL_WARN, LEVEL_ERROR = 0, 1, 2
_LABELS = {int(c): c.label for c in Status}
_WARN = {Status.NEAR_SINGULAR.label, Status.GLITCH.label, Status.INCONSISTENT.label}


class MissingExtraError(MissingDependencyError):
    """The packages of the extra ``ros`` are not installed (a
    :class:`spmkin.extras.MissingDependencyError`).

    Examples
    --------
    >>> str(MissingExtraError("mcap"))[:48]
    'Expected the extra ros (pip install spmkin[ros])'
    """

    def __init__(self, module: str):
        super().__init__(f"Expected the extra ros (pip install spmkin[ros]) for MCAP files, got "
                         f"no module {module!r}")


class McapInputError(InputError):
    """An MCAP file that cannot be read as asked: not MCAP, corrupt, or without the topic.

    Examples
    --------
    >>> issubclass(McapInputError, InputError)
    True
    """


def ros_libraries() -> tuple[Any, Any, Any]:
    """(mcap.reader, mcap_ros2.decoder, mcap_ros2.writer), or :class:`MissingExtraError`.

    Examples
    --------
    >>> [m.__name__ for m in ros_libraries()]
    ['mcap.reader', 'mcap_ros2.decoder', 'mcap_ros2.writer']
    """
    try:
        import mcap.reader as reader
        import mcap_ros2.decoder as decoder
        import mcap_ros2.writer as writer
    except ImportError as exc:
        raise MissingExtraError(exc.name or "mcap") from None
    return reader, decoder, writer


def load_joint_map(path_or_table) -> dict[str, str]:
    """A joint map: ROS joint name -> spmkin sensor name, from a TOML file (or its table).

    The file has one table ``[joints]`` of ``"<ROS joint name>" = "<spmkin sensor>"``
    entries. Sensor names are checked; a sensor named twice is refused.

    Examples
    --------
    >>> load_joint_map({"joints": {"motor_a": "theta1A", "passive_a": "theta3A"}})
    {'motor_a': 'theta1A', 'passive_a': 'theta3A'}
    >>> load_joint_map({"joints": {"a": "theta1A", "b": "theta1A"}})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    spmkin.errors.InputError: Expected each sensor once in the joint map, got theta1A for 'a' ...
    """
    where = "the joint map"
    if isinstance(path_or_table, Mapping):
        table = path_or_table
    else:
        where = f"joint map {str(path_or_table)!r}"
        try:
            with open(path_or_table, "rb") as fh:
                table = tomllib.load(fh)
        except OSError as exc:
            raise InputError(f"Expected a readable {where}, got {exc.strerror or exc}") from None
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"Expected {where} as TOML, got {exc}") from None
    joints = table.get("joints")
    if not isinstance(joints, Mapping) or set(table) - {"joints"}:
        raise InputError(f"Expected {where} as one table [joints] of \"ROS name\" = \"sensor\", "
                         f"got the keys {sorted(table)}")
    out: dict[str, str] = {}
    seen: dict[str, str] = {}
    for ros, sensor in joints.items():
        if not isinstance(sensor, str):
            raise InputError(f"Expected a sensor name for joint {ros!r} in {where}, got "
                             f"{sensor!r}")
        parse_sensor(sensor)  # UnknownSensorError naming it
        if sensor in seen:
            raise InputError(f"Expected each sensor once in {where}, got {sensor} for "
                             f"{seen[sensor]!r} and {ros!r}")
        seen[sensor] = ros
        out[str(ros)] = sensor
    return out


class JointStateParser:
    """``sensor_msgs/JointState`` messages -> a :class:`~spmkin.stream.parse.ParsedBatch`
    of readings (deg, or rad as stored with ``degrees=False``) in the order of ``sensors``
    (the stream's parser for MCAP input).

    Examples
    --------
    >>> from types import SimpleNamespace as M
    >>> def msg(sec, names, pos):
    ...     return M(header=M(stamp=M(sec=sec, nanosec=5 * 10**8)), name=names, position=pos)
    >>> p = JointStateParser(("theta1A", "theta1B", "theta1C"), {"m_b": "theta1B"})
    >>> b = p.parse_batch([msg(0, ["theta1A", "m_b", "theta1C"], [0.0, 0.1, 0.2]),
    ...                    msg(1, ["theta1A", "theta1C"], [0.0, 0.2])])
    >>> b.t.tolist(), b.values.round(6).tolist(), b.bad
    ([0.5], [[0.0, 5.729578, 11.459156]], [(1, 1.5, 'joint theta1B (m_b) is missing')])
    """

    def __init__(self, sensors: Sequence[str], joint_map: Mapping[str, str] | None = None,
                 degrees: bool = True):
        self.degrees = bool(degrees)
        for s in sensors:
            parse_sensor(s)
        self.sensors = tuple(sensors)
        self.to_sensor = dict(joint_map or {})
        mapped = set(self.to_sensor.values())
        self.label = {s: s for s in self.sensors}  # how a message names each sensor
        for ros, s in self.to_sensor.items():
            if s in self.label:
                self.label[s] = ros
        self.names = {s: s for s in self.sensors if s not in mapped}
        self.names.update({ros: s for ros, s in self.to_sensor.items()})
        self.previous = -math.inf

    def _one(self, msg) -> tuple[float, np.ndarray]:
        stamp = msg.header.stamp
        t = int(stamp.sec) + int(stamp.nanosec) * 1e-9
        names, pos = list(msg.name), list(msg.position)
        if len(names) != len(pos):
            raise _Bad(f"expected one position per joint name, got {len(names)} names and "
                       f"{len(pos)} positions", t)
        where: dict[str, int] = {}
        for i, name in enumerate(names):
            s = self.names.get(name)
            if s is not None:
                where.setdefault(s, i)
        values = np.empty(len(self.sensors))
        for k, s in enumerate(self.sensors):
            label = s if self.label[s] == s else f"{s} ({self.label[s]})"
            if s not in where:
                raise _Bad(f"joint {label} is missing", t)
            v = float(pos[where[s]])
            if not math.isfinite(v):
                raise _Bad(f"joint {label} is not finite: {v!r} rad", t)
            deg = math.degrees(v)
            if abs(deg) > MAX_ABS_DEG:
                raise _Bad(f"joint {label} is out of range: {v!r} rad (|value| > "
                           f"{MAX_ABS_DEG:g} deg)", t)
            values[k] = deg if self.degrees else v
        if t < self.previous:
            raise _Bad(f"stamp t = {t!r} s is before the previous sample's {self.previous!r} s "
                       "(stamps must not go back)", t)
        self.previous = t
        return t, values

    def parse_batch(self, messages: Sequence) -> ParsedBatch:
        """The readings of a batch of messages (one record each, in order).

        Examples
        --------
        >>> JointStateParser(("theta1A", "theta1B", "theta1C")).parse_batch([]).n
        0
        """
        rows, ts, values, bad = [], [], [], []
        for pos, msg in enumerate(messages):
            try:
                t, v = self._one(msg)
            except _Bad as exc:
                bad.append((pos, exc.t, clip(exc.message)))
                continue
            except (AttributeError, TypeError, ValueError) as exc:  # a malformed message
                bad.append((pos, math.nan, clip(f"not a JointState message ({exc})")))
                continue
            rows.append(pos)
            ts.append(t)
            values.append(v)
        m = len(self.sensors)
        return ParsedBatch(len(messages), np.array(rows, np.int64), np.array(ts, float),
                           np.array(values, float).reshape(-1, m), bad)


class _Bad(Exception):
    def __init__(self, message: str, t: float):
        super().__init__(message)
        self.message, self.t = message, t


def mcap_topics(path) -> dict[str, str]:
    """The topics of an MCAP file and their message types.

    Examples
    --------
    >>> import os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "x.mcap")
    ...     write_joint_states(path, [0.0], {"theta1A": [0.1]})
    ...     mcap_topics(path)
    {'/joint_states': 'sensor_msgs/msg/JointState'}
    """
    reader_mod, _, _ = ros_libraries()
    try:
        with open(path, "rb") as fh:
            summary = reader_mod.make_reader(fh).get_summary()
            if summary is None:
                raise McapInputError(f"Expected {str(path)!r} as an MCAP file with a summary, "
                                     "got none")
            return {c.topic: summary.schemas[c.schema_id].name
                    for c in summary.channels.values() if c.schema_id in summary.schemas}
    except OSError as exc:
        raise McapInputError(f"Expected a readable MCAP file {str(path)!r}, got "
                             f"{exc.strerror or exc}") from None
    except McapInputError:
        raise
    except Exception as exc:  # noqa: BLE001 - the library's errors for a file that is not MCAP
        raise McapInputError(f"Expected {str(path)!r} as an MCAP file, got "
                             f"{type(exc).__name__}: {exc}") from None


def joint_state_batches(path, topic: str, batch: int = BATCH) -> Iterator[tuple[list, float]]:
    """The decoded ``JointState`` messages of ``topic`` in file order, in batches, each with
    the ``perf_counter`` time it was read (the stream's source for MCAP input).

    The topic is checked before the first message (:class:`McapInputError` naming the
    topics there are); a corrupt chunk met on the way raises :class:`McapInputError` after
    the batches before it.

    Examples
    --------
    >>> import os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "x.mcap")
    ...     write_joint_states(path, [0.0, 0.01], {"theta1A": [0.1, 0.2]})
    ...     [len(b) for b, _ in joint_state_batches(path, "/joint_states")]
    [2]
    """
    topics = mcap_topics(path)
    if topic not in topics:
        raise McapInputError(f"Expected --topic as a topic of {str(path)!r} ("
                             f"{', '.join(sorted(topics)) or 'none'}), got {topic!r}")
    if topics[topic] != JOINT_STATE:
        raise McapInputError(f"Expected topic {topic!r} of type {JOINT_STATE}, got "
                             f"{topics[topic]}")
    reader_mod, decoder_mod, _ = ros_libraries()
    count = 0
    general = decoder_mod.DecoderFactory()
    with open(path, "rb") as fh:
        reader = reader_mod.make_reader(fh)
        it = reader.iter_messages(topics=[topic], log_time_order=False)
        out: list = []
        while True:
            try:
                schema, channel, message = next(it)
                try:  # the fixed layout by struct; anything else by the general decoder
                    decoded = cdr.joint_state(message.data)
                except (ValueError, struct.error):
                    decode = general.decoder_for(channel.message_encoding, schema)
                    if decode is None:
                        raise McapInputError(f"Expected {topic} in CDR, got "
                                             f"{channel.message_encoding!r}") from None
                    decoded = decode(message.data)
            except StopIteration:
                break
            except McapInputError:
                raise
            except Exception as exc:  # noqa: BLE001 - a corrupt chunk, a bad CRC, ...
                raise McapInputError(f"Expected {str(path)!r} as a readable MCAP file, got "
                                     f"{type(exc).__name__}: {exc} after {count} messages of "
                                     f"{topic}") from None
            out.append(decoded)
            count += 1
            if len(out) >= batch:
                yield out, time.perf_counter()
                out = []
        if out:
            yield out, time.perf_counter()


def read_joint_states(path, topic: str, sensors: Sequence[str],
                      joint_map: Mapping[str, str] | None = None) -> ParsedBatch:
    """Every sample of a ``JointState`` topic at once: times ``t`` (s), readings ``values``
    (n, m) in **rad** in the order of ``sensors``, and the bad messages as
    ``(position, t, message)`` (for calibration and other batch uses).

    Examples
    --------
    >>> import os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "x.mcap")
    ...     write_joint_states(path, [0.0, 0.01], {"theta1A": [0.1, 0.2], "theta1B": [0, 0],
    ...                                            "theta1C": [0, 0]})
    ...     got = read_joint_states(path, "/joint_states", ("theta1A", "theta1B", "theta1C"))
    >>> got.t.tolist(), got.values[:, 0].tolist(), got.bad
    ([0.0, 0.01], [0.1, 0.2], [])
    """
    parser = JointStateParser(sensors, joint_map, degrees=False)
    parts = [parser.parse_batch(msgs) for msgs, _ in joint_state_batches(path, topic)]
    offset, rows, bad = 0, [], []
    for p in parts:
        rows.append(p.rows + offset)
        bad += [(pos + offset, t, m) for pos, t, m in p.bad]
        offset += p.n
    m = len(parser.sensors)
    values = np.concatenate([p.values for p in parts]) if parts else np.empty((0, m))
    return ParsedBatch(offset, np.concatenate(rows) if rows else np.empty(0, np.int64),
                       np.concatenate([p.t for p in parts]) if parts else np.empty(0),
                       values, bad)


def log_from_bag(path, topic: str = "/joint_states", sensors: Sequence[str] | None = None,
                 joint_map: Mapping[str, str] | None = None) -> tuple[tuple[str, ...], np.ndarray]:
    """Sensors and readings (n, m) rad of a JointState topic, as ``spmkin calibrate`` reads a
    log: every message must be good (the first bad one raises :class:`McapInputError` naming
    it). Without ``sensors``, the sensors named (or mapped) in the first message.

    Examples
    --------
    >>> import os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "x.mcap")
    ...     write_joint_states(path, [0.0], {"theta1A": [0.1], "theta3A": [0.2], "x": [0.0]})
    ...     log_from_bag(path)
    (('theta1A', 'theta3A'), array([[0.1, 0.2]]))
    """
    if sensors is None:
        first = next(iter(joint_state_batches(path, topic, batch=1)), ([], 0.0))[0]
        if not first:
            raise McapInputError(f"Expected JointState messages on {topic} in {str(path)!r}, "
                                 "got none")
        known = {**{s: s for s in ALL_SENSORS}, **dict(joint_map or {})}
        sensors = tuple(dict.fromkeys(known[n] for n in first[0].name if n in known))
        if not sensors:
            raise McapInputError(f"Expected joints named as spmkin sensors (or a joint map) in "
                                 f"{str(path)!r}, got {list(first[0].name)}")
    got = read_joint_states(path, topic, sensors, joint_map)
    if got.bad:
        pos, t, message = got.bad[0]
        raise McapInputError(f"{str(path)!r}, message {pos} of {topic} (t = {t!r} s): {message}")
    return tuple(sensors), got.values


def _stamp(t: float) -> tuple[int, int]:
    ns = int(round(t * 1e9))
    return ns // 10**9, ns % 10**9


def write_joint_states(path, t, readings: Mapping[str, Sequence[float]],
                       topic: str = "/joint_states", names: Mapping[str, str] | None = None
                       ) -> None:
    """Write joint readings (rad, one array per sensor) as ``sensor_msgs/JointState``
    messages stamped ``t`` (s, >= 0) to an MCAP file, a path or an open binary file
    (``spmkin simulate-log --format mcap``).

    ``names`` maps a sensor to the joint name written (default: the sensor name).

    Examples
    --------
    >>> import os, tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = os.path.join(tmp, "x.mcap")
    ...     write_joint_states(path, [0.5], {"theta1A": [0.1]}, names={"theta1A": "motor_a"})
    ...     mcap_topics(path)
    {'/joint_states': 'sensor_msgs/msg/JointState'}
    """
    ros_libraries()
    ts = np.asarray(t, dtype=float)
    sensors = list(readings)
    cols = np.column_stack([np.asarray(readings[s], float) for s in sensors]) if sensors \
        else np.empty((len(ts), 0))
    if cols.shape[0] != ts.shape[0] or not np.isfinite(ts).all() or (ts < 0).any():
        raise InputError(f"Expected one finite time >= 0 per sample, got {ts.shape[0]} times "
                         f"for {cols.shape[0]} samples")
    label = [(names or {}).get(s, s) for s in sensors]
    if hasattr(path, "write"):  # an open binary file
        _write_joint_states(path, topic, ts, cols, label)
        return
    with open(path, "wb") as fh:
        _write_joint_states(fh, topic, ts, cols, label)


def _write_joint_states(stream, topic, ts, cols, label) -> None:
    from mcap.writer import Writer  # the container; the messages are encoded by .cdr

    w = Writer(stream)
    w.start(profile="ros2", library="spmkin")
    channel = w.register_channel(topic, "cdr", w.register_schema(
        JOINT_STATE, "ros2msg", MSGDEFS[JOINT_STATE].encode()))
    for ti, row in zip(ts.tolist(), cols.tolist(), strict=True):
        sec, nsec = _stamp(ti)
        ns = sec * 10**9 + nsec
        w.add_message(channel, log_time=ns, publish_time=ns,
                      data=cdr.joint_state_bytes(sec, nsec, "", label, row))
    w.finish()


class McapRecordWriter:
    """The stream's records as ROS 2 messages in an MCAP file (see the module): the
    orientation (``message`` ``"imu"`` or ``"quaternion"``) on ``topic`` and one
    ``DiagnosticStatus`` per record on ``status_topic``. Same methods as
    :class:`~spmkin.stream.sinks.RecordWriter`; :meth:`close` finishes the file.

    Examples
    --------
    >>> import io
    >>> from spmkin.stream.sinks import bad_record
    >>> out = io.BytesIO()
    >>> w = McapRecordWriter(out)
    >>> w.write([bad_record(0.5, "joint theta1A is missing")])
    >>> w.close()
    >>> w.counts
    {'orientation': 0, 'status': 1}
    """

    def __init__(self, stream, message: str = "imu", topic: str = "/spmkin/orientation",
                 status_topic: str = "/spmkin/status", frame_id: str = "spmkin_base"):
        if message not in ORIENTATION_MESSAGES:
            raise InputError(f"Expected message as one of {', '.join(ORIENTATION_MESSAGES)}, "
                             f"got {message!r}")
        ros_libraries()
        from mcap.writer import Writer  # the container; the messages are encoded by .cdr

        self.message, self.topic, self.status_topic = message, topic, status_topic
        self.frame_id = frame_id
        self.dropped = 0
        self.counts = {"orientation": 0, "status": 0}
        self._w = Writer(stream)
        self._w.start(profile="ros2", library="spmkin")
        kind = "sensor_msgs/msg/Imu" if message == "imu" else "geometry_msgs/msg/QuaternionStamped"
        status = "diagnostic_msgs/msg/DiagnosticStatus"
        self._channel = self._w.register_channel(
            topic, "cdr", self._w.register_schema(kind, "ros2msg", MSGDEFS[kind].encode()))
        self._status = self._w.register_channel(
            status_topic, "cdr",
            self._w.register_schema(status, "ros2msg", MSGDEFS[status].encode()))
        self._last_ns = 0
        self._finished = False

    def warm_up(self) -> None:
        """Nothing to load (the encoders are built on the first message).

        Examples
        --------
        >>> import io
        >>> McapRecordWriter(io.BytesIO()).warm_up()
        """

    def write(self, records: RecordBatch | list[Record]) -> None:
        """Write the records' messages.

        Examples
        --------
        >>> import io
        >>> w = McapRecordWriter(io.BytesIO(), message="quaternion")
        >>> rec = Record(0.25, 0, 0, 0, 1.0, 0.0, 0.0, 0.0, 0.01, "ok", "")
        >>> w.write([rec]); w.close(); w.counts
        {'orientation': 1, 'status': 1}
        """
        if isinstance(records, RecordBatch):
            table, labels, errors = (records.table, [_LABELS[c] for c in
                                                     records.status.tolist()], records.error)
        else:
            table = np.array([r[:9] + (r.yaw_deg,) + tuple(r[12:18]) for r in records],
                             dtype=float).reshape(-1, 16)
            labels, errors = [r.status for r in records], [r.error for r in records]
        if table.shape[0] == 0:
            return
        quat = orientation_columns(table, "quat-xyzw")
        has_cov = table.shape[1] >= 16
        for i in range(table.shape[0]):
            t = float(table[i, 0])
            if math.isfinite(t) and t >= 0:
                sec, nsec = _stamp(t)
                self._last_ns = sec * 10**9 + nsec
            ns = self._last_ns
            sec, nsec = divmod(ns, 10**9)
            q = quat[i]
            sigma = math.radians(table[i, 8])
            if np.isfinite(q).all():
                self._w.add_message(self._channel, log_time=ns, publish_time=ns,
                                    data=self._orientation(sec, nsec, q, table[i], has_cov,
                                                           sigma))
                self.counts["orientation"] += 1
            code = labels[i]
            level = (LEVEL_OK if code == "ok" else
                     LEVEL_WARN if code in _WARN else LEVEL_ERROR)
            text = code + (f": {errors[i]}" if errors[i] else "")
            self._w.add_message(self._status, log_time=ns, publish_time=ns,
                                data=cdr.diagnostic_status(
                                    level, "spmkin stream", text, self.frame_id,
                                    [("t", repr(t)), ("status", code),
                                     ("sigma_deg", repr(float(table[i, 8])))]))
            self.counts["status"] += 1

    def _orientation(self, sec: int, nsec: int, q, row, has_cov: bool, sigma: float) -> bytes:
        xyzw = q.tolist()
        if self.message == "quaternion":
            return cdr.quaternion_stamped(sec, nsec, self.frame_id, xyzw)
        if has_cov and np.isfinite(row[10:16]).all():
            xx, xy, xz, yy, yz, zz = row[10:16].tolist()
            cov = [xx, xy, xz, xy, yy, yz, xz, yz, zz]
        else:  # the scalar sigma only: sigma^2 I bounds the covariance from above
            s2 = sigma * sigma
            cov = [s2, 0.0, 0.0, 0.0, s2, 0.0, 0.0, 0.0, s2]
        unknown = [-1.0] + [0.0] * 8  # angular velocity, linear acceleration: not estimated
        return cdr.imu(sec, nsec, self.frame_id,
                       [*xyzw, *cov, 0.0, 0.0, 0.0, *unknown, 0.0, 0.0, 0.0, *unknown])

    def close(self) -> None:
        """Finish the file (its summary and index).

        Examples
        --------
        >>> import io
        >>> out = io.BytesIO()
        >>> w = McapRecordWriter(out)
        >>> w.close(); w.close()  # once
        >>> out.getvalue()[:5]
        b'\\x89MCAP'
        """
        if not self._finished:
            self._w.finish()
            self._finished = True
