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
"""

from __future__ import annotations

import struct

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
