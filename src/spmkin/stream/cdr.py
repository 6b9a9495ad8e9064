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

_HEAD = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_F64 = {n: struct.Struct(f"<{n}d") for n in (4, 37)}


class _Buffer:
    def __init__(self):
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
