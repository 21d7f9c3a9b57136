"""Just enough CDR (XCDR1, the ROS 2 default encoding) for the science node's hot path.

The node reads ~4 state messages and writes ~3 science messages per step; building and
parsing full Python message objects costs more than the science itself. These helpers read
the stamp and position of a serialized nav_msgs/Odometry and write serialized
geometry_msgs/Vector3Stamped (a std_msgs/Header, then three float64), sensor_msgs/JointState
(the science records, :class:`JointStateWriter`), visualization_msgs/MarkerArray and
diagnostic_msgs/DiagnosticArray (statuses without key/values), following
the OMG DDS-XTypes 1.3 / CDR rules: a 4-byte encapsulation header (0x0000 big-endian,
0x0001 little-endian), primitives aligned to their size from the start of the body,
strings as uint32 length (with the NUL) plus bytes. Tests compare both ways with
rclpy.serialization.
"""

from __future__ import annotations

import struct

import numpy as np

_LE_HEADER = b'\x00\x01\x00\x00'


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) & ~(size - 1)


def _odometry_pose(raw: bytes):
    """(byte order, body, header.stamp [ns], offset of pose.pose.position) of an Odometry."""
    order = '<' if raw[1] == 1 else '>'
    body = memoryview(raw)[4:]
    sec, nanosec, frame_len = struct.unpack_from(order + 'iII', body, 0)
    offset = _align(12 + frame_len, 4)
    (child_len,) = struct.unpack_from(order + 'I', body, offset)
    return order, body, sec * 1_000_000_000 + nanosec, _align(offset + 4 + child_len, 8)


def odometry_stamp_and_position(raw: bytes) -> tuple[int, float, float, float]:
    """(header.stamp [ns since the Unix epoch], x, y, z [m]) of a serialized Odometry."""
    order, body, stamp, offset = _odometry_pose(raw)
    x, y, z = struct.unpack_from(order + '3d', body, offset)
    return stamp, x, y, z


def odometry_stamp_position_velocity(raw: bytes) -> tuple[int, tuple, tuple]:
    """(header.stamp [ns], (x, y, z) [m], twist linear (vx, vy, vz) [m/s]) of a serialized
    Odometry: the twist follows the pose's orientation (4 float64) and its 36 covariances."""
    order, body, stamp, offset = _odometry_pose(raw)
    position = struct.unpack_from(order + '3d', body, offset)
    velocity = struct.unpack_from(order + '3d', body, offset + (3 + 4 + 36) * 8)
    return stamp, position, velocity


def odometry_stamps_positions_velocities(raws: list, velocities: bool = False):
    """:func:`odometry_stamp_and_position` (and with ``velocities`` the twist's linear
    velocity, :func:`odometry_stamp_position_velocity`) of many serialized Odometry messages at
    once: (stamps [ns] int64 (n,), positions [m] (n, 3), velocities [m/s] (n, 3) or None).

    Messages of one topic share their frame names, so their layout: then numpy reads the
    fields of every row; messages that differ in size, byte order or frame names are read one
    by one.
    """
    n = len(raws)
    if n == 0:
        return (np.empty(0, dtype=np.int64), np.empty((0, 3)),
                np.empty((0, 3)) if velocities else None)
    size = len(raws[0])
    _order, _body, _stamp, offset = _odometry_pose(raws[0])
    position = 4 + offset                     # of pose.pose.position in the message
    velocity = position + (3 + 4 + 36) * 8   # twist.twist.linear (see above)
    rows = None
    if all(len(raw) == size for raw in raws) and size >= velocity + 24:
        rows = np.frombuffer(b''.join(raws), dtype=np.uint8).reshape(n, size)
        # One layout: little endian and the same frame names (bytes 12 up to the pose).
        if not ((rows[:, 1] == 1).all() and (rows[:, 12:position] == rows[0, 12:position]).all()):
            rows = None
    if rows is None:
        parsed = [odometry_stamp_position_velocity(raw) for raw in raws]
        return (np.array([p[0] for p in parsed], dtype=np.int64),
                np.array([p[1] for p in parsed], dtype=float).reshape(n, 3),
                np.array([p[2] for p in parsed], dtype=float).reshape(n, 3)
                if velocities else None)
    from leo_dynamics.nodes.cdr import time_fields_ns
    stamps = time_fields_ns(rows[:, 4:12])           # little endian (checked above)
    positions = np.ascontiguousarray(rows[:, position:position + 24]).view('<f8')
    return (stamps, positions.astype(float),
            np.ascontiguousarray(rows[:, velocity:velocity + 24]).view('<f8').astype(float)
            if velocities else None)


class StampedTripleWriter:
    """Serializes Header + three float64 (Vector3Stamped, PointStamped) for one frame id."""

    def __init__(self, frame_id: str):
        name = frame_id.encode('utf-8') + b'\x00'
        head = struct.pack('<I', len(name)) + name
        self._frame = head
        self._pad = b'\x00' * (_align(8 + len(head), 8) - 8 - len(head))

    def serialize(self, stamp_ns: int, x: float, y: float, z: float) -> bytes:
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        return b''.join((_LE_HEADER, struct.pack('<iI', sec, nanosec), self._frame, self._pad,
                         struct.pack('<3d', x, y, z)))


class JointStateWriter:
    """Serializes sensor_msgs/JointState records with one frame id and one list of names:
    header, ``name``, ``position`` (the values), empty ``velocity`` and ``effort``.

    Everything but the stamp and the values is fixed, so it is written once; every padding
    byte is zero (rclpy's serializer leaves them uninitialised, which would make two runs'
    bags differ). The body always ends 4-aligned (two uint32 counts after the float64
    values), so no trailing padding is needed (XCDR1, OMG DDS-XTypes 1.3, 7.4.3.5).
    """

    _STAMP = struct.Struct('<iI')

    def __init__(self, frame_id: str, names):
        body = _Body()
        body.stamp(0)
        body.string(frame_id)
        body.uint32(len(names))
        for name in names:
            body.string(name)
        body.uint32(len(names))                 # position: one value per name
        body.align(8)
        self._fixed = body.bytes()[4 + 8:]      # after the encapsulation header and stamp
        self._values = struct.Struct(f'<{len(names)}d')
        self.size = len(names)

    def serialize(self, stamp_ns: int, values) -> bytes:
        """The record of ``values`` (one float per name) stamped ``stamp_ns`` [ns]."""
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        return b''.join((_LE_HEADER, self._STAMP.pack(sec, nanosec), self._fixed,
                         self._values.pack(*values), _EMPTY_VELOCITY_AND_EFFORT))


    def serialize_many(self, stamps_ns, values) -> list[bytes]:
        """:meth:`serialize` of each row of ``values`` (K, names) with its stamp (K,) [ns],
        the same bytes, built as one array (a batch of steps costs one copy, not K packs)."""
        stamps = np.asarray(stamps_ns, dtype=np.int64)
        values = np.ascontiguousarray(values, dtype='<f8').reshape(stamps.size, self.size)
        head = 4 + self._STAMP.size + len(self._fixed)
        size = head + 8 * self.size + len(_EMPTY_VELOCITY_AND_EFFORT)
        out = np.zeros((stamps.size, size), dtype=np.uint8)
        out[:, :4] = np.frombuffer(_LE_HEADER, dtype=np.uint8)
        sec, nanosec = np.divmod(stamps, 1_000_000_000)
        if sec.size and not -2 ** 31 <= int(sec.min()) <= int(sec.max()) < 2 ** 31:
            raise struct.error('header.stamp.sec out of the int32 range')
        out[:, 4:8] = sec.astype('<i4').view(np.uint8).reshape(-1, 4)
        out[:, 8:12] = nanosec.astype('<u4').view(np.uint8).reshape(-1, 4)
        out[:, 12:head] = np.frombuffer(self._fixed, dtype=np.uint8)
        out[:, head:head + 8 * self.size] = values.view(np.uint8).reshape(stamps.size,
                                                                          8 * self.size)
        blob = out.tobytes()
        return [blob[k:k + size] for k in range(0, len(blob), size)]


_EMPTY_VELOCITY_AND_EFFORT = bytes(8)


class _Body:
    """Little-endian CDR body with alignment counted from the start of the body."""

    def __init__(self):
        self.parts = []
        self.size = 0

    def _put(self, data: bytes) -> None:
        self.parts.append(data)
        self.size += len(data)

    def align(self, size: int) -> None:
        pad = _align(self.size, size) - self.size
        if pad:
            self._put(b'\x00' * pad)

    def uint32(self, value: int) -> None:
        self.align(4)
        self._put(struct.pack('<I', value))

    def string(self, text: str) -> None:
        data = text.encode('utf-8') + b'\x00'
        self.uint32(len(data))
        self._put(data)

    def octet(self, value: int) -> None:
        self._put(bytes((value,)))

    def int32s(self, *values: int) -> None:
        self.align(4)
        self._put(struct.pack(f'<{len(values)}i', *values))

    def float32s(self, *values: float) -> None:
        self.align(4)
        self._put(struct.pack(f'<{len(values)}f', *values))

    def float64s(self, values) -> None:
        values = [float(v) for v in values]
        self.align(8)
        self._put(struct.pack(f'<{len(values)}d', *values))

    def stamp(self, stamp_ns: int) -> None:
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        self.align(4)
        self._put(struct.pack('<iI', sec, nanosec))

    def bytes(self) -> bytes:
        return _LE_HEADER + b''.join(self.parts)


def diagnostic_array(stamp_ns: int, statuses) -> bytes:
    """A serialized DiagnosticArray with frame id '' of (level, name, message, hardware_id)."""
    body = _Body()
    body.stamp(stamp_ns)
    body.string('')
    body.uint32(len(statuses))
    for level, name, message, hardware_id in statuses:
        body.octet(level)
        body.string(name)
        body.string(message)
        body.string(hardware_id)
        body.uint32(0)  # no key/values
    return body.bytes()


def marker_array(markers, stamp_ns: int, frame_id: str) -> bytes:
    """A serialized visualization_msgs/MarkerArray (Jazzy's Marker, every padding byte zero:
    rclpy's serializer leaves alignment bytes uninitialized, which would make two runs'
    bags differ). ``markers``: (ns, id, type, position (3,), scale (3,), rgba (4,), points
    (K, 3), text) per marker; orientation identity, action ADD, lifetime 0, no per-point
    colours, texture, UV coordinates or mesh. (A bytearray written in place: this runs for
    every marker array of a run.)"""
    buf = bytearray()

    def align(n):
        pad = -len(buf) % n
        if pad:
            buf.extend(bytes(pad))

    def string(text):
        data = text.encode('utf-8') + b'\x00'
        align(4)
        buf.extend(struct.pack('<I', len(data)))
        buf.extend(data)

    def empty_strings(count):
        for _ in range(count):
            align(4)
            buf.extend(_EMPTY_STRING)

    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    stamp = struct.pack('<iI', sec, nanosec)
    buf.extend(struct.pack('<I', len(markers)))
    for ns, marker_id, kind, position, scale, rgba, points, text in markers:
        align(4)
        buf.extend(stamp)
        string(frame_id)
        string(ns)
        align(4)
        buf.extend(struct.pack('<3i', int(marker_id), int(kind), 0))     # id, type, ADD
        align(8)
        buf.extend(struct.pack('<10d', *position, 0.0, 0.0, 0.0, 1.0, *scale))  # pose, scale
        buf.extend(struct.pack('<4f', *rgba))
        buf.extend(_LIFETIME_AND_FRAME_LOCKED)            # lifetime 0 (forever), not locked
        align(4)
        buf.extend(struct.pack('<I', len(points)))
        if len(points):
            align(8)
            buf.extend(np.ascontiguousarray(points, dtype='<f8').tobytes())
        align(4)
        buf.extend(b'\x00\x00\x00\x00')              # colors
        empty_strings(1)                                 # texture_resource
        align(4)
        buf.extend(bytes(8))                             # texture.header.stamp
        empty_strings(2)                                 # texture.header.frame_id, format
        align(4)
        buf.extend(bytes(8))                             # texture.data, uv_coordinates
        string(text)
        empty_strings(2)                                 # mesh_resource, mesh_file.filename
        align(4)
        buf.extend(b'\x00\x00\x00\x00\x00')          # mesh_file.data; embedded materials
    # Padded to a multiple of 4 as the middleware pads what crosses processes (the count in
    # the encapsulation options, XCDR1), so a run in one process records the same bytes.
    pad = -len(buf) % 4
    return _LE_HEADER[:3] + bytes((pad,)) + bytes(buf) + bytes(pad)


_EMPTY_STRING = b'\x01\x00\x00\x00\x00'
_LIFETIME_AND_FRAME_LOCKED = bytes(9)
