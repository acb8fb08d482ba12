"""ROS 2 CDR encoding of the two ROS messages a trot log carries, without a ROS install.

CDR (little-endian, XCDR1 as ROS 2 uses it) aligns every primitive to its own size, counted
from the end of the 4-byte encapsulation header; strings are a uint32 length that includes a
terminating NUL. Both messages here have a fixed frame id, so each is one ``struct`` call.
"""

from __future__ import annotations

import math
import struct

_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little-endian, no options


def string(text: str) -> bytes:
    """A ``std_msgs/msg/String``."""
    data = text.encode()
    return _ENCAPSULATION + struct.pack("<I", len(data) + 1) + data + b"\x00"


class PoseStampedEncoder:
    """``geometry_msgs/msg/PoseStamped`` of a planar pose (x, y, yaw) in one frame.

    The pose lies in the ground plane (z = 0), rotated by yaw about the world z axis.
    """

    def __init__(self, frame_id: str) -> None:
        frame = frame_id.encode() + b"\x00"
        # stamp (int32 sec, uint32 nanosec) and the string's length take 12 bytes.
        after_string = 12 + len(frame)
        pad = -after_string % 8  # the doubles of the pose align to 8
        self._frame = frame
        self._struct = struct.Struct(f"<4siII{len(frame)}s{pad}x7d")

    def encode(self, stamp_ns: int, x: float, y: float, yaw: float) -> bytes:
        """Stamp in ns since the Unix epoch; x, y in m; yaw in rad."""
        sec, nsec = divmod(stamp_ns, 1_000_000_000)
        half = 0.5 * yaw
        return self._struct.pack(
            _ENCAPSULATION,
            sec,
            nsec,
            len(self._frame),
            self._frame,
            x,
            y,
            0.0,
            0.0,
            0.0,
            math.sin(half),
            math.cos(half),
        )
