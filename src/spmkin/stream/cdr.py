"""CDR (little-endian XCDR1, the ROS 2 wire format) encoders for the few fixed messages the
MCAP sink writes: ``sensor_msgs/Imu``, ``geometry_msgs/QuaternionStamped`` and
``diagnostic_msgs/DiagnosticStatus``.

``mcap-ros2-support``'s general encoder walks the message definition for every message
(about 0.4 ms a message here); these write the same bytes with :mod:`struct` (tested equal to
the general encoder's output, and read back with its decoder). The rules: a 4-byte
encapsulation header ``00 01 00 00``; every primitive aligned to its size, counted from the
end of that header; a string as ``uint32`` length (with the final NUL), its UTF-8 bytes and
a NUL; a fixed array as its elements; a sequence as a ``uint32`` count and its elements.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import NamedTuple

_HEAD = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_F64 = {n: struct.Struct(f"<{n}d") for n in (4, 37)}


class _Buffer:
    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.size = 0  # bytes after the encapsulation header

    def put(self, data: bytes) -> None:
        self.parts.append(data)
        self.size += len(data)

    def align(self, n: int) -> None:
        pad = -self.size % n
        if pad:
            self.put(b"\x00" * pad)

    def string(self, text: str) -> None:
        data = text.encode() + b"\x00"
        self.align(4)
        self.put(_U32.pack(len(data)))
        self.put(data)

    def header(self, sec: int, nanosec: int, frame_id: str) -> None:
        self.put(_STAMP.pack(sec, nanosec))
        self.string(frame_id)

    def bytes(self) -> bytes:
        return _HEAD + b"".join(self.parts)


def imu(sec: int, nanosec: int, frame_id: str, values: Sequence[float]) -> bytes:
    """``sensor_msgs/Imu``: ``values`` the 37 numbers of its body in order (orientation x, y,
    z, w; its covariance (9); angular velocity (3) and covariance (9); linear acceleration
    (3) and covariance (9)).

    Examples
    --------
    >>> data = imu(1, 2, "b", [0.0] * 37)
    >>> len(data), data[:12]
    (316, b'\\x00\\x01\\x00\\x00\\x01\\x00\\x00\\x00\\x02\\x00\\x00\\x00')
    """
    b = _Buffer()
    b.header(sec, nanosec, frame_id)
    b.align(8)
    b.put(_F64[37].pack(*values))
    return b.bytes()


def quaternion_stamped(sec: int, nanosec: int, frame_id: str, q: Sequence[float]) -> bytes:
    """``geometry_msgs/QuaternionStamped``, ``q`` = (x, y, z, w).

    Examples
    --------
    >>> len(quaternion_stamped(0, 0, "", [0.0, 0.0, 0.0, 1.0]))  # 4 + 13, padded to 16, + 32
    52
    """
    b = _Buffer()
    b.header(sec, nanosec, frame_id)
    b.align(8)
    b.put(_F64[4].pack(*q))
    return b.bytes()


def joint_state_bytes(sec: int, nanosec: int, frame_id: str, names: Sequence[str],
                      position: Sequence[float]) -> bytes:
    """``sensor_msgs/JointState`` with ``names`` and ``position`` (velocity and effort
    empty), the inverse of :func:`joint_state`.

    Examples
    --------
    >>> m = joint_state(joint_state_bytes(1, 2, "", ["a", "bc"], [0.5, -1.0]))
    >>> m.name, m.position, m.velocity
    (['a', 'bc'], [0.5, -1.0], [])
    """
    b = _Buffer()
    b.header(sec, nanosec, frame_id)
    b.align(4)
    b.put(_U32.pack(len(names)))
    for n in names:
        b.string(n)
    b.align(4)
    b.put(_U32.pack(len(position)))
    if len(position):
        b.align(8)
        b.put(struct.pack(f"<{len(position)}d", *position))
    b.align(4)
    b.put(b"\x00" * 8)  # velocity, effort: empty sequences
    return b.bytes()


def diagnostic_status(level: int, name: str, message: str, hardware_id: str,
                      values: Sequence[tuple[str, str]]) -> bytes:
    """``diagnostic_msgs/DiagnosticStatus`` with its ``values`` as (key, value) pairs.

    Examples
    --------
    >>> diagnostic_status(0, "n", "ok", "", [])[4:9]
    b'\\x00\\x00\\x00\\x00\\x02'
    """
    b = _Buffer()
    b.put(bytes([level]))
    b.string(name)
    b.string(message)
    b.string(hardware_id)
    b.align(4)
    b.put(_U32.pack(len(values)))
    for key, value in values:
        b.string(key)
        b.string(value)
    return b.bytes()


class Time(NamedTuple):
    """``builtin_interfaces/Time``."""

    sec: int
    nanosec: int


class Header(NamedTuple):
    """``std_msgs/Header``."""

    stamp: Time
    frame_id: str


class JointState(NamedTuple):
    """``sensor_msgs/JointState``, decoded by :func:`joint_state`."""

    header: Header
    name: list[str]
    position: list[float]
    velocity: list[float]
    effort: list[float]


def joint_state(data: bytes) -> JointState:
    """Decode a ``sensor_msgs/JointState`` (little-endian CDR); ``ValueError`` for anything
    else (a big-endian message, a truncated one), so that the caller can fall back to the
    general decoder.

    Examples
    --------
    >>> import struct
    >>> body = (struct.pack("<iII", 3, 4, 1) + b"\\x00" + b"\\x00" * 3 + struct.pack("<I", 1)
    ...         + struct.pack("<I", 2) + b"a\\x00" + b"\\x00" * 2 + struct.pack("<I", 1)
    ...         + struct.pack("<d", 0.5) + struct.pack("<II", 0, 0))
    >>> m = joint_state(b"\\x00\\x01\\x00\\x00" + body)
    >>> m.header.stamp, m.name, m.position
    (Time(sec=3, nanosec=4), ['a'], [0.5])
    """
    if data[:2] != b"\x00\x01":
        raise ValueError("not little-endian CDR")
    view = memoryview(data)[4:]
    end = len(view)
    pos = 0

    def u32() -> int:
        nonlocal pos
        pos += -pos % 4
        if pos + 4 > end:
            raise ValueError("truncated")
        (v,) = _U32.unpack_from(view, pos)
        pos += 4
        return v

    def string() -> str:
        nonlocal pos
        n = u32()
        if n < 1 or pos + n > end:
            raise ValueError("bad string")
        text = bytes(view[pos:pos + n - 1]).decode()
        pos += n
        return text

    def doubles() -> list[float]:
        nonlocal pos
        n = u32()
        if n:
            pos += -pos % 8
            if pos + 8 * n > end:
                raise ValueError("truncated")
            out = list(struct.unpack_from(f"<{n}d", view, pos))
            pos += 8 * n
            return out
        return []

    if end < 8:
        raise ValueError("truncated")
    sec, nanosec = _STAMP.unpack_from(view, 0)
    pos = 8
    frame = string()
    names = [string() for _ in range(u32())]
    return JointState(Header(Time(sec, nanosec), frame), names, doubles(), doubles(),
                      doubles())
