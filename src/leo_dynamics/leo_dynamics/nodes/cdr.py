"""Canonical CDR of a ROS message object: XCDR1 little endian with every padding byte zero.

rclpy's serializer (rmw_fastrtps_cpp) leaves the alignment bytes as whatever its buffer held,
so the same message can come out as different bytes, and two runs of a scenario then record
different bags (``tests/test_namespaced_formations.py`` once caught a ``/propagator/status``
differing so). The nodes publish the messages they build as Python objects (statuses, burns,
rejections, horizons) through :func:`publish_canonical` instead, whose bytes depend on the
content only. The layout follows the rosidl type (``SLOT_TYPES``: the OMG DDS-XTypes 1.3 / CDR
rules: a 4-byte encapsulation header, primitives aligned to their size from the start of
the body, strings as uint32 length with the NUL, sequences as a uint32 count); tested against
rclpy's deserializer and rosbags' serializer, an independent implementation that zeroes its
padding.

:func:`cdr_stamps_ns` reads the other way: the stamps of many serialized messages at once.
"""

from __future__ import annotations

import struct

import numpy as np

_HEADER = b'\x00\x01\x00\x00'
#: struct format of each rosidl basic type (little endian).
_FORMATS = {'boolean': '?', 'octet': 'B', 'char': 'B', 'uint8': 'B', 'int8': 'b',
            'uint16': 'H', 'int16': 'h', 'uint32': 'I', 'int32': 'i', 'uint64': 'Q',
            'int64': 'q', 'float': 'f', 'double': 'd'}


def canonical_cdr(message) -> bytes:
    """The serialized ``message`` (a rosidl message object), padding zeroed."""
    out = bytearray(_HEADER)
    _write_message(out, message)
    return bytes(out)


def publish_canonical(publisher, message) -> None:
    """Publish ``message`` as :func:`canonical_cdr` bytes (through
    :func:`leo_dynamics.nodes.raw_publish`, which raises ``RCLError`` as ``publish`` does)."""
    from . import raw_publish
    raw_publish(publisher)(canonical_cdr(message))


def _align(out: bytearray, size: int) -> None:
    # Relative to the body, after the encapsulation header.
    out.extend(bytes(-(len(out) - len(_HEADER)) % size))


def _write_message(out: bytearray, message) -> None:
    for name, slot in zip(message.get_fields_and_field_types(), message.SLOT_TYPES):
        _write_value(out, slot, getattr(message, name))


def _write_value(out: bytearray, slot, value) -> None:
    from rosidl_parser import definition as d
    if isinstance(slot, d.BasicType):
        fmt = _FORMATS[slot.typename]
        if isinstance(value, (bytes, bytearray)):       # octet and char come as bytes
            value = value[0]
        _align(out, struct.calcsize(fmt))
        out.extend(struct.pack('<' + fmt, value))
    elif isinstance(slot, d.AbstractString):
        data = value.encode('utf-8') + b'\x00'
        _align(out, 4)
        out.extend(struct.pack('<I', len(data)))
        out.extend(data)
    elif isinstance(slot, d.NamespacedType):
        _write_message(out, value)
    elif isinstance(slot, d.Array):
        for item in value:
            _write_value(out, slot.value_type, item)
    elif isinstance(slot, d.AbstractSequence):
        _align(out, 4)
        out.extend(struct.pack('<I', len(value)))
        for item in value:
            _write_value(out, slot.value_type, item)
    else:
        raise TypeError(f'canonical_cdr: no CDR layout for {slot!r}')


#: Bytes of a CDR encapsulation header: a stamp at offset 4 is a message's first field.
HEADER_STAMP_OFFSET = 4


def cdr_stamps_ns(messages: list, offset: int = HEADER_STAMP_OFFSET) -> np.ndarray:
    """The stamps [ns] of serialized messages whose ``builtin_interfaces/Time`` (int32 sec,
    uint32 nanosec) starts at byte ``offset``: at 4, a ``std_msgs/Header``'s or a
    ``rosgraph_msgs/Clock``'s. Each message's byte order is its own CDR header's (byte 1: 1
    little endian, 0 big), as ``struct.unpack_from`` per message would read them."""
    n = len(messages)
    if n == 0:
        return np.empty(0, dtype=np.int64)
    lengths = np.fromiter(map(len, messages), dtype=np.int64, count=n)
    if int(lengths.min()) < offset + 8:
        short = int(np.argmin(lengths))
        raise ValueError(f'message of {int(lengths[short])} bytes: a stamp at byte {offset} '
                         f'needs at least {offset + 8}')
    flat = np.frombuffer(b''.join(messages), dtype=np.uint8)
    if int(lengths.max()) == int(lengths.min()):     # one size (a topic of one fixed type)
        rows = flat.reshape(n, int(lengths[0]))
        stamp = rows[:, offset:offset + 8]
        little = rows[:, 1] == 1
    else:
        starts = np.zeros(n, dtype=np.int64)
        np.cumsum(lengths[:-1], out=starts[1:])
        stamp = flat[(starts + offset)[:, None] + np.arange(8)]
        little = flat[starts + 1] == 1
    return time_fields_ns(stamp, little)


def time_fields_ns(fields: np.ndarray, little=True) -> np.ndarray:
    """Nanoseconds of CDR ``builtin_interfaces/Time`` fields: ``fields`` (n, 8) uint8 (int32
    sec, uint32 nanosec), ``little`` per row (or for all) whether its message is little
    endian."""
    fields = np.ascontiguousarray(fields)
    little = np.broadcast_to(np.asarray(little, dtype=bool), (len(fields),))
    sec = fields[:, :4].copy().view('<i4')[:, 0]
    nanosec = fields[:, 4:].copy().view('<u4')[:, 0]
    if not little.all():
        sec = np.where(little, sec, fields[:, :4].copy().view('>i4')[:, 0])
        nanosec = np.where(little, nanosec, fields[:, 4:].copy().view('>u4')[:, 0])
    return sec.astype(np.int64) * 1_000_000_000 + nanosec.astype(np.int64)
