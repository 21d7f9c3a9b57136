"""``leo report``: the paper's figures and a report page from a recorded bag alone. No rclpy.

One streaming pass over the bag's data section (:func:`collect`), in file order, one chunk
in memory at a time; what a plot cannot show is decimated on the way, so memory stays
bounded whatever the run's length (a 365-day bag: ``benchmarks/results/report.json``):

- every series is reduced into :data:`N_BINS` time bins (about one per pixel column of a
  plot) holding the count, minimum and maximum (the envelope a plot draws: the true extremes
  survive) and the first sample of the bin (the decimated points of the 3-D plot and the
  states the mean elements are computed from);
- the first :data:`HEAD_ORBITS` orbits are kept at full resolution (the paper's Figs. 10-12
  show one or two orbits against orbit-normalised time), and the last orbit of the relative
  motion;
- the flux errors are reduced to running statistics (the same ones as summary.json's
  ``science.flux`` block) and the last message of each flux topic.

Messages are decoded in place from their CDR bytes with numpy, all messages of a topic in a
chunk at once, at offsets the chunk's MessageIndex records give (a chunk without them is
walked record by record); only ``/science/in_band`` and a few rare topics go through
``mcap_ros2``'s decoder. Every value is read against its ``header.stamp`` (the real UTC of
the sample), never its log time.

What is read (``docs/graph.md``, ``src/leo_science/TOPICS.md``):

- ``/formation/<sc>/relative`` (nav_msgs/Odometry, frame ``ref/rtn``): each companion's
  position in the reference's RTN (Hill) frame [m]: x_H radial, y_H along-track, z_H
  cross-track (Hughes & Mailhe Sec. 3, Fig. 2);
- ``/formation/<sc>/state`` (nav_msgs/Odometry, ``eci``, m and m/s): Brouwer mean elements
  (:func:`leo_dynamics.mean_elements.osculating_to_mean_state`, JGM-2) of one state per bin;
- ``/science/angles`` (sensor_msgs/JointState, one record per step; leo_science.records):
  ``<sc>/view_zenith`` theta, ``<sc>/view_azimuth`` phi (from the principal plane, Sun at 0;
  TOPICS.md "Azimuth reference") and ``target/sun_zenith`` [rad], drawn in degrees;
- ``/science/in_band`` (diagnostic_msgs/DiagnosticArray, published on change): level OK =
  the sample counts; the last state holds until the next message;
- ``/science/flux`` (JointState, on the scored steps): per surface ``<surface>/reference_w_m2``,
  ``formation_w_m2``, ``ideal_w_m2`` and the relative errors ``formation_error``,
  ``placement_error``, ``ideal_error``: the flux table;
- ``/formation/<sc>/maneuver_applied`` (Vector3Stamped, ``eci``, m/s): the burns as applied;
- ``/guidance/<controller>/horizon``: the controller's name when nothing else gives it;
- the bag's MCAP Metadata records and ``summary.json`` beside the bag: the scenario's and
  the controller's names.

Figures (matplotlib, Agg): the relative motion in 3-D at equal scale and its y_H-z_H
projection (Fig. 10), the view zenith against orbit-normalised time with the in-band samples
marked and its in-band envelope over the run (Fig. 11), the view azimuth per companion with
its in-band arcs unwrapped through 0/360 deg (Fig. 12), the cumulative Delta-V and the mean
elements a, e, omega against UTC. :func:`write_report` renders everything in memory first
and then writes each file through a temporary name and a rename, so a failure leaves no
half-written page.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import os
import re
import struct
import sys
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from leo_dynamics.validation import InputError
from leo_science import nodes as _science_topics
from leo_science.records import FLUX_QUANTITIES, SUN_ZENITH_NAME, VIEW_QUANTITIES

from .summary import to_jsonable

#: Level of a DiagnosticStatus that means OK (diagnostic_msgs/DiagnosticStatus.OK).
LEVEL_OK = 0
#: The figures, in the order the page shows them.
FIGURES = ('relative_motion', 'view_zenith', 'view_azimuth', 'delta_v', 'mean_elements')
#: Time bins per series: about the pixel columns of a plot (1100 px wide at 100 dpi).
N_BINS = 1200
#: Orbits kept at full resolution from the start of the run (Figs. 10-12 show one or two).
HEAD_ORBITS = 2.0
#: How far behind the newest science stamp an angle sample waits for its in-band flag [ns]:
#: the flag (published on change) and the angles of a step come from the same node, logged
#: within a batch (tens of minutes at most) of each other; a day is far more than that.
HOLD_NS = 86_400 * 1_000_000_000
#: Longest in-band pass kept whole [samples]; a longer one is cut (bounds the memory).
PASS_MAX_SAMPLES = 10_000
#: The paper's flux requirement on the relative error (summary.json's ``requirement``).
FLUX_REQUIREMENT = 0.005
#: Colours of the spacecraft (the reference black).
COLOURS = {'ref': 'k', 'leo1': 'tab:blue', 'leo2': 'tab:orange', 'leo3': 'tab:green'}

# A run's topics, under its namespace if it had one (leo sim --namespace: /<ns>/formation/..).
_RELATIVE = re.compile(r'^(?:/.+)?/formation/([^/]+)/relative$')
_STATE = re.compile(r'^(?:/.+)?/formation/([^/]+)/state$')
#: The science node's records (sensor_msgs/JointState; leo_science.nodes, records), matched
#: at the end of a topic name (a namespaced run's are under its namespace).
ANGLES_TOPIC = '/' + _science_topics.ANGLES_TOPIC
FLUX_TOPIC = '/' + _science_topics.FLUX_TOPIC
_APPLIED = re.compile(r'^(?:/.+)?/formation/([^/]+)/maneuver_applied$')
_HORIZON = re.compile(r'^(?:/.+)?/guidance/([^/]+)/horizon$')
IN_BAND_TOPIC = '/' + _science_topics.IN_BAND_TOPIC
_ODOMETRY = 'nav_msgs/msg/Odometry'
_VECTOR3 = 'geometry_msgs/msg/Vector3Stamped'
_JOINT_STATE = 'sensor_msgs/msg/JointState'
_DIAGNOSTICS = 'diagnostic_msgs/msg/DiagnosticArray'
#: The three fluxes of a surface [W/m^2] as summary.json names them (the estimates of
#: leo_science.processor.ESTIMATES, ``reference`` for the exact flux), and their names in a
#: /science/flux record (``<surface>/<name>``, leo_science.records.FLUX_QUANTITIES).
FLUX_VALUES = tuple(estimate or 'reference' for _n, kind, estimate in FLUX_QUANTITIES
                    if kind == 'flux')
FLUX_VALUE_NAMES = tuple(name for name, kind, _e in FLUX_QUANTITIES if kind == 'flux')
#: The three relative errors of a surface, likewise.
FLUX_ERRORS = tuple(estimate for _n, kind, estimate in FLUX_QUANTITIES if kind == 'error')
FLUX_ERROR_NAMES = tuple(name for name, kind, _e in FLUX_QUANTITIES if kind == 'error')


def _utc(ns) -> str:
    """ISO 8601 UTC of a ROS stamp [ns since the Unix epoch], microseconds when present."""
    import datetime as _dt
    from leo_dynamics.timescales import format_utc
    base = _dt.datetime(1970, 1, 1, tzinfo=_dt.timezone.utc)
    return format_utc(base + _dt.timedelta(microseconds=int(ns) // 1000))


# --- decimation ----------------------------------------------------------------------------

class Binned:
    """A series of k values reduced into ``n`` equal time bins from ``t0`` [ns].

    Per bin: the sample count, the minimum and maximum of each value (so the extremes of the
    whole series survive exactly), the sum, and the first sample met (time and values).
    Stamps past the last bin double the bin width (pairs of bins merged) until they fit, so
    a bag of unknown length needs no first pass; stamps before ``t0`` go into the first bin.
    """

    def __init__(self, k: int, t0: int, width_ns: int, n: int = N_BINS):
        self.k, self.n, self.t0, self.width = k, int(n), int(t0), max(1, int(width_ns))
        self.count = np.zeros(self.n, dtype=np.int64)
        self.lo = np.full((self.n, k), np.inf)
        self.hi = np.full((self.n, k), -np.inf)
        self.sum = np.zeros((self.n, k))
        self.first_t = np.zeros(self.n, dtype=np.int64)
        self.first = np.full((self.n, k), np.nan)

    def _grow(self) -> None:
        half = self.n // 2

        def pairs(a, op, empty):
            out = np.full_like(a, empty)
            out[:half] = op(a[0:2 * half:2], a[1:2 * half:2])
            return out
        left = self.count[0:2 * half:2] > 0
        first_t = np.zeros_like(self.first_t)
        first = np.full_like(self.first, np.nan)
        first_t[:half] = np.where(left, self.first_t[0:2 * half:2], self.first_t[1:2 * half:2])
        first[:half] = np.where(left[:, None], self.first[0:2 * half:2],
                                self.first[1:2 * half:2])
        self.count = pairs(self.count, np.add, 0)
        self.lo = pairs(self.lo, np.minimum, np.inf)
        self.hi = pairs(self.hi, np.maximum, -np.inf)
        self.sum = pairs(self.sum, np.add, 0.0)
        self.first_t, self.first = first_t, first
        self.width *= 2

    def add(self, t: np.ndarray, values: np.ndarray) -> None:
        """Add samples: stamps ``t`` (m,) [ns], ``values`` (m, k)."""
        if t.size == 0:
            return
        values = np.asarray(values, dtype=float).reshape(t.size, self.k)
        while (int(t.max()) - self.t0) // self.width >= self.n:
            self._grow()
        index = np.clip((t - self.t0) // self.width, 0, self.n - 1)
        if index.size > 1 and np.any(index[1:] < index[:-1]):
            order = np.argsort(index, kind='stable')      # file order kept within a bin
            index, t, values = index[order], t[order], values[order]
        starts = np.flatnonzero(np.concatenate(([True], index[1:] != index[:-1])))
        bins = index[starts]
        empty = self.count[bins] == 0
        self.count[bins] += np.diff(np.append(starts, index.size))
        self.lo[bins] = np.fmin(self.lo[bins], np.fmin.reduceat(values, starts))
        self.hi[bins] = np.fmax(self.hi[bins], np.fmax.reduceat(values, starts))
        self.sum[bins] += np.add.reduceat(values, starts)
        self.first_t[bins[empty]] = t[starts[empty]]
        self.first[bins[empty]] = values[starts[empty]]

    def add_firsts(self, t: np.ndarray, fetch) -> None:
        """Count samples and keep the first of each bin only: ``fetch(rows)`` gives the
        values (len(rows), k) of the rows that become a bin's first. The minima, maxima and
        sums are not kept (a series whose values only the decimated points need)."""
        if t.size == 0:
            return
        while (int(t.max()) - self.t0) // self.width >= self.n:
            self._grow()
        index = np.clip((t - self.t0) // self.width, 0, self.n - 1)
        was_empty = self.count == 0
        self.count += np.bincount(index, minlength=self.n)
        # np.unique's indices are those of the first occurrences: file order, as in add().
        bins, rows = np.unique(index, return_index=True)
        new = was_empty[bins]
        if new.any():
            self.first_t[bins[new]] = t[rows[new]]
            self.first[bins[new]] = fetch(rows[new])

    @property
    def filled(self) -> np.ndarray:
        return self.count > 0

    def centres(self) -> np.ndarray:
        """Mid-bin stamps of the filled bins [ns]."""
        return self.t0 + self.width * np.flatnonzero(self.filled) + self.width // 2

    def envelope(self):
        """(bin-centre stamps [ns], minima (b, k), maxima (b, k)) of the filled bins."""
        keep = self.filled
        return self.centres(), self.lo[keep], self.hi[keep]

    def runs(self) -> list:
        """The filled bins split where a gap is more than three times the usual spacing of
        filled bins (a run per in-band pass, say): a list of index arrays into the rows of
        :meth:`envelope`."""
        filled = np.flatnonzero(self.filled)
        if filled.size < 2:
            return [np.arange(filled.size)]
        gaps = np.diff(filled)
        starts = np.flatnonzero(gaps > 3 * np.median(gaps)) + 1
        return np.split(np.arange(filled.size), starts)

    def gapped(self, values: np.ndarray, t: np.ndarray | None = None):
        """Stamps ``t`` [ns] (default: the bin centres) and ``values``, one row per filled
        bin, with a NaN row between :meth:`runs`, so that a plot breaks its line there."""
        t = self.centres() if t is None else t
        if t.size == 0:
            return t, values
        parts_t, parts_v = [], []
        for run in self.runs():
            parts_t += [t[run], t[run][-1:] + 1]
            parts_v += [values[run], np.full((1,) + values.shape[1:], np.nan)]
        return np.concatenate(parts_t[:-1]), np.concatenate(parts_v[:-1])

    def firsts(self):
        """(stamps [ns], values (b, k)) of the first sample of each filled bin."""
        keep = self.filled
        return self.first_t[keep], self.first[keep]

    def total(self) -> int:
        return int(self.count.sum())

    def extremes(self):
        """[min, max] of each value over every sample, or None for an empty series."""
        if not self.count.any():
            return None
        return self.lo.min(axis=0), self.hi.max(axis=0)


class _Window:
    """Samples (t [ns], values (m, k)) kept at full resolution: the head up to a time, or a
    tail of a given length (older batches dropped as newer ones arrive)."""

    def __init__(self, k: int):
        self.k = k
        self.parts: deque = deque()
        self.newest = None

    def add(self, t, values) -> None:
        if t.size:
            self.parts.append((t, np.asarray(values, dtype=float).reshape(t.size, self.k)))
            self.newest = int(t.max()) if self.newest is None else max(self.newest,
                                                                       int(t.max()))

    def keep_before(self, end_ns) -> None:
        kept = deque()
        for t, v in self.parts:
            sel = t <= end_ns
            if sel.any():
                kept.append((t[sel], v[sel]))
        self.parts = kept

    def keep_last(self, span_ns) -> None:
        if self.newest is None:
            return
        while self.parts and int(self.parts[0][0].max()) < self.newest - span_ns:
            self.parts.popleft()

    def arrays(self, start_ns=None, end_ns=None):
        if not self.parts:
            return np.zeros(0, dtype=np.int64), np.zeros((0, self.k))
        t = np.concatenate([p[0] for p in self.parts])
        v = np.concatenate([p[1] for p in self.parts])
        order = np.argsort(t, kind='stable')
        t, v = t[order], v[order]
        sel = np.ones(t.size, dtype=bool)
        if start_ns is not None:
            sel &= t >= start_ns
        if end_ns is not None:
            sel &= t <= end_ns
        return t[sel], v[sel]


# --- CDR, decoded in place -----------------------------------------------------------------

_MESSAGE_HEAD = 31          # opcode 1, length 8, channel 2, sequence 4, log and publish time 16


def message_data(buf, offset: int) -> bytes:
    """The serialized message of the MCAP Message record at byte ``offset`` of a chunk's
    records ``buf`` (bytes or a uint8 array): after its fixed head, to its record's end."""
    (length,) = struct.unpack_from('<Q', buf, offset + 1)
    return bytes(buf[offset + _MESSAGE_HEAD:offset + 9 + length])


def _read(buf: np.ndarray, pos: np.ndarray, dtype: str, count: int = 1) -> np.ndarray:
    """``count`` consecutive values of ``dtype`` at each byte position ``pos`` of ``buf``:
    (m, count). The buffer is viewed as ``dtype`` once per alignment residue of the
    positions, so each value is one indexed element, not ``itemsize`` indexed bytes."""
    size = np.dtype(dtype).itemsize
    out = np.empty((pos.size, count), dtype=dtype)
    residue = pos % size
    steps = np.arange(count)
    for r in np.unique(residue).tolist():
        view = buf[r:r + (buf.size - r) // size * size].view(dtype)
        sel = residue == r
        if sel.all():
            return view[((pos - r) // size)[:, None] + steps]
        out[sel] = view[((pos[sel] - r) // size)[:, None] + steps]
    return out


def _u32(buf, pos):
    return _read(buf, pos, '<u4')[:, 0].astype(np.int64)


def _align(rel, size):
    return (rel + size - 1) & ~(size - 1)


def _stamps(buf, origin):
    """header.stamp [ns] and the offset after header.frame_id (relative to ``origin``)."""
    sec = _read(buf, origin, '<i4')[:, 0].astype(np.int64)
    nanosec = _u32(buf, origin + 4)
    return sec * 1_000_000_000 + nanosec, 12 + _u32(buf, origin + 8)


def _vector3_layout(buf, offsets):
    """Stamps [ns] and the byte positions of ``vector`` of Vector3Stamped records."""
    origin = offsets + _MESSAGE_HEAD + 4
    t, rel = _stamps(buf, origin)
    return t, origin + _align(rel, 8)


def _odometry_layout(buf, offsets):
    """Stamps [ns] and the byte positions of ``pose.pose.position`` of Odometry records:
    after the header, child_frame_id (a string), then the position (3 float64)."""
    origin = offsets + _MESSAGE_HEAD + 4
    t, rel = _stamps(buf, origin)
    rel = _align(rel, 4)
    return t, origin + _align(rel + 4 + _u32(buf, origin + rel), 8)


def _odometry_values(buf, position):
    # Position (3), orientation (4) and the 36-element covariance, then twist.linear (3).
    return np.hstack([_read(buf, position, '<f8', 3), _read(buf, position + 8 * 43, '<f8', 3)])


def decode_vector3_stamped(buf: np.ndarray, offsets: np.ndarray):
    """Stamps [ns] (m,) and vectors (m, 3) of the geometry_msgs/Vector3Stamped message
    records at ``offsets`` of a chunk's records ``buf`` (little-endian CDR)."""
    t, position = _vector3_layout(buf, offsets)
    return t, _read(buf, position, '<f8', 3)


def decode_odometry(buf: np.ndarray, offsets: np.ndarray):
    """Stamps [ns] (m,) and (pose.position, twist.linear) (m, 6) of nav_msgs/Odometry
    records at ``offsets`` of a chunk's records ``buf`` (little-endian CDR)."""
    t, position = _odometry_layout(buf, offsets)
    return t, _odometry_values(buf, position)


def decode_joint_state(buf: np.ndarray, offsets: np.ndarray):
    """(stamps [ns] (m,), names, values (m, n)) of the sensor_msgs/JointState records at
    ``offsets`` of a chunk's records ``buf`` (little-endian CDR), whose frame id and names
    are those of the first record; None when any record's differ (read them one by one)."""
    from .summary import joint_state_layout
    first = int(offsets[0])
    (length,) = struct.unpack_from('<Q', buf, first + 1)
    data = bytes(buf[first + _MESSAGE_HEAD:first + 9 + length])
    try:
        names, at = joint_state_layout(data)
    except (ValueError, struct.error, UnicodeDecodeError):
        return None
    if np.any(_read(buf, offsets + 1, '<u8')[:, 0] != length):
        return None
    origin = offsets + _MESSAGE_HEAD
    # The bytes between the stamp and the values (frame id, names, padding): 8-byte words,
    # as the values start 8-aligned in the CDR body, 4 bytes into the data.
    words = (at - 12) // 8
    if words:
        fixed = np.frombuffer(data[12:12 + 8 * words], dtype='<u8')
        if not np.array_equal(_read(buf, origin + 12, '<u8', words),
                              np.broadcast_to(fixed, (offsets.size, words))):
            return None
    t, _ = _stamps(buf, origin + 4)
    return t, names, _read(buf, origin + at, '<f8', len(names))


def _decode_joint_slowly(decoder, buf, offsets):
    """Runs of (stamps, names, values) of JointState records through mcap_ros2, a run per
    change of the names (a big-endian or unusual record)."""
    runs = []
    for off in offsets.tolist():
        msg = decoder(message_data(buf, off))
        names = list(msg.name)
        if not runs or runs[-1][1] != names:
            runs.append(([], names, []))
        runs[-1][0].append(_stamp_ns(msg))
        runs[-1][2].append(list(msg.position))
    return [(np.array(t, dtype=np.int64), names, np.array(v, dtype=float).reshape(len(t), -1))
            for t, names, v in runs]


def _lazy(buf, offsets, kind):
    """Stamps and ``fetch(rows)``, which decodes the values of those rows only (for topics
    of which the report keeps a few messages: states, one per bin; flux values, the last)."""
    if kind == 'odometry':
        t, position = _odometry_layout(buf, offsets)
        return t, lambda rows: _odometry_values(buf, position[rows])
    t, position = _vector3_layout(buf, offsets)
    return t, lambda rows: _read(buf, position[rows], '<f8', 3)


def _little_endian_cdr(buf, offsets) -> bool:
    kind = buf[offsets + _MESSAGE_HEAD + 1]
    return bool(np.all(buf[offsets + _MESSAGE_HEAD] == 0) and np.all(kind == 1))


def decode_diagnostic_levels(data: bytes):
    """(header.stamp [ns], [(hardware_id, level), ...]) of a serialized (little-endian CDR)
    diagnostic_msgs/DiagnosticArray: each DiagnosticStatus is level (byte), name, message,
    hardware_id (strings) and values (a sequence of KeyValue, two strings each)."""
    u32 = struct.Struct('<I').unpack_from
    sec, nanosec, length = struct.unpack_from('<iII', data, 4)
    pos = 4 + 12 + length                                 # absolute; CDR origin at 4

    def string(pos):
        pos = 4 + _align(pos - 4, 4)
        (size,) = u32(data, pos)
        return data[pos + 4:pos + 3 + size].decode(), pos + 4 + size
    pos = 4 + _align(pos - 4, 4)
    (count,) = u32(data, pos)
    pos += 4
    out = []
    for _ in range(count):
        level = data[pos]
        _name, pos = string(pos + 1)
        _message, pos = string(pos)
        hardware_id, pos = string(pos)
        pos = 4 + _align(pos - 4, 4)
        (values,) = u32(data, pos)
        pos += 4
        for _ in range(2 * values):
            _text, pos = string(pos)
        out.append((hardware_id, level))
    return sec * 1_000_000_000 + nanosec, out


def _stamp_ns(msg) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _decode_slowly(decoder, buf, offsets, kind):
    """The same as the decoders above through mcap_ros2 (a big-endian or unusual message)."""
    t, rows = [], []
    for off in offsets.tolist():
        msg = decoder(message_data(buf, off))
        t.append(_stamp_ns(msg))
        if kind == 'odometry':
            p, v = msg.pose.pose.position, msg.twist.twist.linear
            rows.append((p.x, p.y, p.z, v.x, v.y, v.z))
        else:
            rows.append((msg.vector.x, msg.vector.y, msg.vector.z))
    return np.array(t, dtype=np.int64), np.array(rows, dtype=float).reshape(len(t), -1)


# --- the bag, walked record by record ------------------------------------------------------

_MAGIC = b'\x89MCAP0\r\n'
#: Decompressed chunk bytes handed to the decoders at once (bounds the memory of a batch).
BATCH_BYTES = 32 * 1024 * 1024
_CHUNK_FIXED = struct.Struct('<QQQI')


@dataclass
class _Stream:
    """What the walk met besides messages."""

    profile: str | None = None          # None: no complete Header record
    complete: bool = False
    problem: str | None = None
    metadata: list = field(default_factory=list)        # (name, {key: value})


def _walk_chunk(records: bytes):
    """{channel id: message record offsets} of a chunk without MessageIndex records."""
    out: dict[int, list] = {}
    pos, end = 0, len(records)
    unpack = struct.Struct('<BQH').unpack_from
    while pos + 11 <= end:
        opcode, length, channel = unpack(records, pos)
        if opcode == 0x05:
            out.setdefault(channel, []).append(pos)
        pos += 9 + length
    return {c: np.array(v, dtype=np.int64) for c, v in out.items()}


def _records(path, stream: _Stream, on_schema, on_channel, on_chunk):
    """Walk the data section of an MCAP file: schemas, channels and metadata as they come,
    each chunk (decompressed, with its message offsets per channel) to ``on_chunk``.

    Stops at the end of the data section (``stream.complete``) or, in a damaged file, at the
    first record that cannot be read (``stream.problem`` says where)."""
    import zstandard
    from mcap.data_stream import ReadDataStream
    from mcap.records import Channel, Metadata, Schema
    decompressor = zstandard.ZstdDecompressor()
    pending = None                         # (records, {channel: offsets})
    batch: list = []                       # decoded chunks not yet handed on
    batch_bytes = 0
    space = np.empty(0, dtype=np.uint8)    # reused for every batch: no new pages each time

    def hand_on():
        # Several chunks at once: numpy's per-call cost is paid per batch, not per chunk.
        nonlocal batch, batch_bytes
        if not batch:
            return
        nonlocal space
        merged: dict[int, list] = {}
        if space.size < batch_bytes:
            space = np.empty(2 * batch_bytes, dtype=np.uint8)
        base = 0
        for records, index in batch:
            for channel, offsets in index.items():
                merged.setdefault(channel, []).append(offsets + base)
            space[base:base + len(records)] = np.frombuffer(records, dtype=np.uint8)
            base += len(records)
        buf = space[:base]
        batch, batch_bytes = [], 0
        on_chunk(buf, {c: np.concatenate(v) for c, v in merged.items()})

    def flush():
        nonlocal pending, batch_bytes
        if pending is not None:
            records, index = pending
            pending = None
            if not index:
                index = _walk_chunk(bytes(records))
            batch.append((records, index))
            batch_bytes += len(records)
            if batch_bytes >= BATCH_BYTES:
                hand_on()

    def parse(cls, payload):
        return cls.read(ReadDataStream(io.BytesIO(payload)))

    with open(path, 'rb') as f:
        f.read(len(_MAGIC))
        while True:
            head = f.read(9)
            if len(head) < 9:
                stream.problem = f'ends at byte {f.tell()} inside the data section'
                break
            opcode, length = struct.unpack('<BQ', head)
            if opcode == 0x07 and pending is not None:          # MessageIndex
                payload = f.read(length)
                if len(payload) < length:
                    stream.problem = f'truncated in a message index at byte {f.tell()}'
                    pending = (pending[0], {})        # walk the chunk instead
                    break
                channel, size = struct.unpack_from('<HI', payload)
                entries = np.frombuffer(payload, dtype='<u8', count=size // 8, offset=6)
                pending[1][channel] = entries[1::2].astype(np.int64)
                continue
            if opcode == 0x05:                   # a Message outside any chunk (unchunked file)
                payload = f.read(length)
                if len(payload) < length:
                    stream.problem = f'truncated in a message at byte {f.tell()}'
                    break
                if pending is None or not isinstance(pending[0], bytearray):
                    flush()
                    pending = (bytearray(), {})
                pending[0].extend(head + payload)
                continue
            flush()
            if opcode == 0x0F:                                     # DataEnd
                stream.complete = True
                break
            if opcode not in (0x01, 0x03, 0x04, 0x06, 0x0C):
                f.seek(length, 1)
                continue
            payload = f.read(length)
            if len(payload) < length:
                stream.problem = f'truncated in a record at byte {f.tell()}'
                break
            try:
                if opcode == 0x01:                                 # Header
                    (size,) = struct.unpack_from('<I', payload)
                    stream.profile = payload[4:4 + size].decode()
                elif opcode == 0x03:
                    on_schema(parse(Schema, payload))
                elif opcode == 0x04:
                    on_channel(parse(Channel, payload))
                elif opcode == 0x0C:
                    record = parse(Metadata, payload)
                    stream.metadata.append((record.name, dict(record.metadata)))
                else:                                              # Chunk
                    _start, _end, size, _crc = _CHUNK_FIXED.unpack_from(payload)
                    (name_size,) = struct.unpack_from('<I', payload, 28)
                    compression = payload[32:32 + name_size].decode()
                    records_at = 32 + name_size + 8
                    data = payload[records_at:]
                    if compression == 'zstd':
                        data = decompressor.decompress(data, max_output_size=size)
                    elif compression == 'lz4':
                        import lz4.frame
                        data = lz4.frame.decompress(data)
                    elif compression:
                        raise ValueError(f'unknown compression {compression!r}')
                    pending = (data, {})
            except (ValueError, struct.error, UnicodeDecodeError, zstandard.ZstdError) as err:
                stream.problem = f'unreadable record at byte {f.tell() - length}: {err}'
                break
        flush()
        hand_on()


# --- the streaming pass --------------------------------------------------------------------

@dataclass
class _Flux:
    count: int = 0
    total: np.ndarray = field(default_factory=lambda: np.zeros(3))
    abs_total: np.ndarray = field(default_factory=lambda: np.zeros(3))
    square_total: np.ndarray = field(default_factory=lambda: np.zeros(3))
    abs_max: np.ndarray = field(default_factory=lambda: np.zeros(3))
    within: np.ndarray = field(default_factory=lambda: np.zeros(3, dtype=np.int64))
    last_value: tuple | None = None       # (stamp ns, (3,))
    last_error: tuple | None = None

    def add_errors(self, errors: np.ndarray) -> None:
        # The processor's statistics (leo_science.processor._ErrorStats), per column.
        for column in range(3):
            e = errors[:, column]
            e = e[np.isfinite(e)]
            if e.size:
                self.total[column] += float(e.sum())
                self.abs_total[column] += float(np.abs(e).sum())
                self.square_total[column] += float((e * e).sum())
                self.abs_max[column] = max(self.abs_max[column], float(np.abs(e).max()))
                self.within[column] += int(np.count_nonzero(np.abs(e) <= FLUX_REQUIREMENT))
        self.count += errors.shape[0]

    def statistics(self) -> dict:
        out = {}
        for column, name in enumerate(FLUX_ERRORS):
            n = self.count
            out[name] = {'samples': n,
                         'mean_error': self.total[column] / n if n else None,
                         'mean_abs_error': self.abs_total[column] / n if n else None,
                         'rms_error': math.sqrt(self.square_total[column] / n) if n else None,
                         'max_abs_error': float(self.abs_max[column]) if n else None,
                         'fraction_within_requirement': int(self.within[column]) / n
                         if n else None}
        return out


@dataclass
class ReportData:
    """Everything the report draws, after one pass (all times ns since the Unix epoch,
    positions m, velocities m/s, angles deg, Delta-V m/s)."""

    path: str
    size_bytes: int
    profile: str
    complete: bool
    problem: str | None
    topic_counts: dict
    metadata: list
    controllers: list
    start_ns: int | None
    end_ns: int | None
    period_s: float | None
    relative: dict            # sc -> Binned(3) (first per bin: decimated points)
    relative_head: dict       # sc -> (t, (m, 3)) the first HEAD_ORBITS orbits
    relative_tail: dict       # sc -> (t, (m, 3)) the last orbit
    relative_range_m: dict    # sc -> [min, max] distance to ref
    states: dict              # sc -> Binned(6) eci r, v (first per bin)
    theta: dict               # sc -> Binned(1): view zenith, all samples
    theta_in_band: dict       # sc -> Binned(1): view zenith of the samples that count
    phi_in_band: dict         # sc -> Binned(4): azimuth in band in [0, 360) and [-180, 180),
    #                           its cosine and sine (summed: the circular mean per bin)
    angles_head: dict         # sc -> (t, (m, 3): theta, phi, in band 0/1)
    azimuth_passes: dict      # sc -> Binned(3): per in-band pass (first of a bin): circular
    #                           mean, unwrapped minimum and maximum of the azimuth
    burns: dict               # sc -> Binned(1): |dv| per burn (sum per bin)
    flux: dict                # surface -> _Flux
    late_samples: int = 0     # angle samples whose in-band flag may have come too late

    @property
    def message_count(self) -> int:
        return int(sum(self.topic_counts.values()))

    @property
    def companions(self) -> list:
        return sorted(self.relative)


class _Collector:
    """The per-topic handlers of :func:`collect`."""

    def __init__(self):
        self.schemas: dict = {}
        self.handlers: dict = {}
        self.topics: dict = {}                # channel id -> topic
        self.counts: dict = {}
        self.controllers: set = set()
        # The time origin is the first stamp met; bins start a second wide and widen as the
        # run goes on (Binned), so neither the bag's length nor its log times are needed.
        self.t0 = None
        self.span = [None, None]              # first and last state / relative stamps
        self.period_ns = None
        self.relative, self.relative_range = {}, {}
        self.relative_head, self.relative_tail = {}, {}
        self.states = {}
        self.theta, self.theta_band, self.phi_band = {}, {}, {}
        self.angles_head = {}
        self.pending: dict = {}                # sc -> list of (t, values)
        self.flags: dict = {}                  # sc -> list of (t, ok)
        self.released = None
        self.progress = None
        self.late = 0
        self.burns = {}
        self.flux: dict = {}
        self.decoders: dict = {}
        self.chunks = 0
        self.pass_bins: dict = {}              # sc -> Binned(3): one in-band pass per row
        self.open_pass: dict = {}              # sc -> (t, phi) of a pass not yet ended

    # -- registration --
    def schema(self, record):
        self.schemas[record.id] = record

    def channel(self, record):
        schema = self.schemas.get(record.schema_id)
        type_name = schema.name if schema is not None else ''
        topic = record.topic
        self.topics[record.id] = topic
        self.counts.setdefault(topic, 0)
        if (m := _HORIZON.match(topic)):
            self.controllers.add(m.group(1))
        handler = None
        if type_name == _ODOMETRY and (m := _RELATIVE.match(topic)):
            handler = ('odometry', self._relative, m.group(1))
        elif type_name == _ODOMETRY and (m := _STATE.match(topic)):
            handler = ('odometry-lazy', self._state, m.group(1))
        elif type_name == _JOINT_STATE and topic.endswith(ANGLES_TOPIC):
            handler = ('joint', self._angles_record, None)
        elif type_name == _VECTOR3 and (m := _APPLIED.match(topic)):
            handler = ('vector3', self._burns, m.group(1))
        elif type_name == _JOINT_STATE and topic.endswith(FLUX_TOPIC):
            handler = ('joint', self._flux_record, None)
        elif type_name == _DIAGNOSTICS and topic.endswith(IN_BAND_TOPIC):
            handler = ('diagnostics', self._in_band, None)
        if handler is not None:
            self.handlers[record.id] = (handler, schema)

    def _decoder(self, schema):
        decoder = self.decoders.get(schema.id)
        if decoder is None:
            from mcap_ros2.decoder import DecoderFactory
            decoder = self.decoders[schema.id] = DecoderFactory().decoder_for('cdr', schema)
        return decoder

    # -- a chunk --
    def chunk(self, buf, index):
        self.chunks += 1
        for channel, offsets in index.items():
            topic = self.topics.get(channel)
            if topic is None or offsets.size == 0:
                continue
            self.counts[topic] += int(offsets.size)
            entry = self.handlers.get(channel)
            if entry is None:
                continue
            (kind, handle, key), schema = entry
            if kind == 'diagnostics':
                little = _little_endian_cdr(buf, offsets)
                decoder = None if little else self._decoder(schema)
                for off in offsets.tolist():
                    data = message_data(buf, off)
                    if little:
                        handle(key, *decode_diagnostic_levels(data))
                    else:
                        msg = decoder(data)
                        handle(key, _stamp_ns(msg), [(st.hardware_id, st.level)
                                                     for st in msg.status])
                continue
            if kind == 'joint':
                decoded = decode_joint_state(buf, offsets) \
                    if _little_endian_cdr(buf, offsets) else None
                for t, names, values in ([decoded] if decoded is not None else
                                         _decode_joint_slowly(self._decoder(schema), buf,
                                                              offsets)):
                    handle(t, names, values)
                continue
            kind, lazy = kind.split('-')[0], kind.endswith('-lazy')
            if not _little_endian_cdr(buf, offsets):
                t, values = _decode_slowly(self._decoder(schema), buf, offsets, kind)
                handle(key, t, (lambda rows, v=values: v[rows]) if lazy else values)
            elif lazy:
                handle(key, *_lazy(buf, offsets, kind))
            else:
                decode = decode_odometry if kind == 'odometry' else decode_vector3_stamped
                handle(key, *decode(buf, offsets))
        self._release()

    # -- time base --
    def _origin(self, t, span=False):
        if self.t0 is None:
            self.t0 = int(t.min())
        if span:
            lo, hi = int(t.min()), int(t.max())
            self.span[0] = lo if self.span[0] is None else min(self.span[0], lo)
            self.span[1] = hi if self.span[1] is None else max(self.span[1], hi)

    def _bins(self, k):
        return Binned(k, self.t0, 1_000_000_000)

    def _head_end(self):
        if self.period_ns is None:
            # No reference state yet (it comes in the first chunk); after that a day, so
            # that a bag without one still keeps a bounded head.
            return None if self.chunks < 2 else self.t0 + 86_400 * 1_000_000_000
        return self.t0 + int(HEAD_ORBITS * self.period_ns)

    def _keep_head(self, window: _Window):
        end = self._head_end()
        if end is not None:
            window.keep_before(end)

    # -- handlers --
    def _state(self, sc, t, fetch):
        self._origin(t, span=True)
        if sc not in self.states:
            self.states[sc] = self._bins(6)
        self.states[sc].add_firsts(t, fetch)
        if sc == 'ref' and self.period_ns is None:
            self.period_ns = int(_period_s(fetch(np.array([np.argmin(t)]))[0]) * 1e9)

    def _relative(self, sc, t, values):
        self._origin(t, span=True)
        xyz = values[:, :3]
        if sc not in self.relative:
            self.relative[sc] = self._bins(3)
            self.relative_head[sc], self.relative_tail[sc] = _Window(3), _Window(3)
            self.relative_range[sc] = [math.inf, -math.inf]
        self.relative[sc].add(t, xyz)
        head = self.relative_head[sc]
        end = self._head_end()
        if end is None or int(t.min()) <= end:
            head.add(t, xyz)
            self._keep_head(head)
        tail = self.relative_tail[sc]
        tail.add(t, xyz)
        tail.keep_last(int(1.05 * (self.period_ns or 86_400e9)))
        distance = np.linalg.norm(xyz, axis=1)
        bounds = self.relative_range[sc]
        bounds[0] = min(bounds[0], float(distance.min()))
        bounds[1] = max(bounds[1], float(distance.max()))

    def _angles_record(self, t, names, values):
        """A batch of /science/angles records [rad]: per companion (theta, phi, Sun
        zenith) in degrees, the report's unit."""
        column = {name: k for k, name in enumerate(names)}
        sun = column.get(SUN_ZENITH_NAME)
        (zenith, _), (azimuth_name, _) = VIEW_QUANTITIES
        for name, k in column.items():
            sc, _, quantity = name.rpartition('/')
            azimuth = column.get(f'{sc}/{azimuth_name}')
            if quantity != zenith or azimuth is None:
                continue
            sun_zenith = values[:, sun] if sun is not None else np.full(t.size, np.nan)
            self._angles(sc, t, np.degrees(np.column_stack([values[:, k], values[:, azimuth],
                                                            sun_zenith])))

    def _flux_record(self, t, names, values):
        """A batch of /science/flux records: per surface its three fluxes [W/m^2] and
        relative errors, in the order of FLUX_VALUES and FLUX_ERRORS."""
        column = {name: k for k, name in enumerate(names)}
        reference = '/' + FLUX_VALUE_NAMES[0]
        surfaces = [name[:-len(reference)] for name in names if name.endswith(reference)]
        for surface in surfaces:
            try:
                fluxes = [column[f'{surface}/{n}'] for n in FLUX_VALUE_NAMES]
                errors = [column[f'{surface}/{n}'] for n in FLUX_ERROR_NAMES]
            except KeyError:
                continue                           # not a record of this layout
            self._flux_value(surface, t, lambda rows, c=fluxes: values[np.ix_(rows, c)])
            self._flux_error(surface, t, values[:, errors])

    def _angles(self, sc, t, values):
        self._origin(t)
        self.pending.setdefault(sc, []).append((t, values))
        newest = int(t.max())
        self.progress = newest if self.progress is None else max(self.progress, newest)

    def _in_band(self, _key, t, statuses):
        if self.released is not None and t <= self.released:
            self.late += 1
        for hardware_id, level in statuses:
            level = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
            self.flags.setdefault(hardware_id, []).append((t, level == LEVEL_OK))
        self.progress = t if self.progress is None else max(self.progress, t)

    def _release(self, everything=False):
        """Classify the waiting angle samples whose flags are known (see HOLD_NS)."""
        if self.progress is None:
            return
        boundary = None if everything else self.progress - HOLD_NS
        for sc, parts in self.pending.items():
            if not parts:
                continue
            t = np.concatenate([p[0] for p in parts])
            v = np.concatenate([p[1] for p in parts])
            ready = np.ones(t.size, dtype=bool) if boundary is None else t <= boundary
            if not ready.any():
                continue
            self.pending[sc] = [] if ready.all() else [(t[~ready], v[~ready])]
            self._classify(sc, t[ready], v[ready])
        if boundary is not None:
            self.released = boundary if self.released is None else max(self.released,
                                                                        boundary)
            for flags in self.flags.values():
                # Keep the last flag at or before the boundary: it holds after it.
                flags.sort(key=lambda item: item[0])
                before = [i for i, (ft, _) in enumerate(flags) if ft <= boundary]
                if before:
                    del flags[:before[-1]]

    def _classify(self, sc, t, v):
        if self.released is not None:
            self.late += int(np.count_nonzero(t <= self.released))
        flags = sorted(self.flags.get(sc, []), key=lambda item: item[0])
        if flags:
            flag_t = np.array([f[0] for f in flags], dtype=np.int64)
            flag_ok = np.array([f[1] for f in flags], dtype=bool)
            index = np.searchsorted(flag_t, t, side='right') - 1
            band = np.where(index >= 0, flag_ok[np.clip(index, 0, None)], False)
        else:
            band = np.zeros(t.size, dtype=bool)
        if sc not in self.theta:
            self.theta[sc], self.theta_band[sc] = self._bins(1), self._bins(1)
            self.phi_band[sc] = self._bins(4)
            self.angles_head[sc] = _Window(3)
        self.theta[sc].add(t, v[:, :1])
        self.theta_band[sc].add(t[band], v[band, :1])
        phi = v[band, 1]
        rad = np.radians(phi)
        self.phi_band[sc].add(t[band], np.column_stack([phi % 360.0,
                                                        (phi + 180.0) % 360.0 - 180.0,
                                                        np.cos(rad), np.sin(rad)]))
        head = self.angles_head[sc]
        end = self._head_end()
        if end is None or int(t.min()) <= end:
            head.add(t, np.column_stack([v[:, 0], v[:, 1], band]))
            self._keep_head(head)
        self._passes(sc, t, v[:, 1], band)

    def _passes(self, sc, t, phi, band):
        """Cut the in-band samples into passes (runs of consecutive in-band samples) and
        bin each finished pass's azimuth: circular mean and unwrapped extent."""
        if sc not in self.pass_bins:
            self.pass_bins[sc] = self._bins(3)
        order = np.argsort(t, kind='stable')
        t, phi, band = t[order], phi[order], band[order]
        edges = np.flatnonzero(np.diff(np.concatenate(([0], band.astype(np.int8), [0]))))
        open_pass = self.open_pass.pop(sc, None)
        for first, stop in zip(edges[0::2], edges[1::2]):
            part = (t[first:stop], phi[first:stop])
            if open_pass is not None and first == 0:
                part = (np.concatenate([open_pass[0], part[0]]),
                        np.concatenate([open_pass[1], part[1]]))
            elif open_pass is not None:
                self._close_pass(sc, *open_pass)
            open_pass = None
            if stop == t.size and part[0].size < PASS_MAX_SAMPLES:
                open_pass = part               # it may go on in the next batch
            else:
                self._close_pass(sc, *part)
        if open_pass is not None and edges.size == 0 and band.size:
            self._close_pass(sc, *open_pass)   # an out-of-band batch ends it
            open_pass = None
        if open_pass is not None:
            self.open_pass[sc] = open_pass

    def _close_pass(self, sc, t, phi):
        arc = np.unwrap(phi, period=360.0)
        rad = np.radians(phi)
        middle = 0.5 * (arc.min() + arc.max())
        mean = math.degrees(math.atan2(np.sin(rad).sum(), np.cos(rad).sum()))
        mean = middle + (mean - middle + 180.0) % 360.0 - 180.0
        self.pass_bins[sc].add(t[:1], np.array([[mean, arc.min(), arc.max()]]))

    def finish(self):
        """Release every waiting sample and close the passes still open."""
        self._release(everything=True)
        for sc, (t, phi) in list(self.open_pass.items()):
            self._close_pass(sc, t, phi)
        self.open_pass.clear()

    def _burns(self, sc, t, values):
        self._origin(t)
        if sc not in self.burns:
            self.burns[sc] = self._bins(1)
        self.burns[sc].add(t, np.linalg.norm(values, axis=1)[:, None])

    def _flux_value(self, surface, t, fetch):
        flux = self.flux.setdefault(surface, _Flux())
        i = int(np.argmax(t))
        if flux.last_value is None or t[i] >= flux.last_value[0]:
            flux.last_value = (int(t[i]), fetch(np.array([i]))[0])

    def _flux_error(self, surface, t, values):
        flux = self.flux.setdefault(surface, _Flux())
        flux.add_errors(values)
        i = int(np.argmax(t))
        if flux.last_error is None or t[i] >= flux.last_error[0]:
            flux.last_error = (int(t[i]), values[i].copy())


def _period_s(state) -> float:
    """Keplerian period 2 pi sqrt(a^3 / mu) of the Brouwer mean semi-major axis of one eci
    state (r [m], v [m/s]) [s]: the unit of the paper's orbit-normalised time (Sec. 4)."""
    from leo_dynamics.constants import DEFAULT_EARTH
    from leo_dynamics.mean_elements import osculating_to_mean_state
    mean = osculating_to_mean_state(np.asarray(state[:3]), np.asarray(state[3:]))
    return 2.0 * math.pi * math.sqrt(float(mean.a) ** 3 / DEFAULT_EARTH.mu)


def collect(bag) -> ReportData:
    """Read what the report needs from a bag (a file or a run directory) in one pass.

    Raises
    ------
    InputError
        ``bag``: missing, not MCAP, not rosbag2's ``ros2`` profile, or without any
        ``/formation/<sc>/relative`` messages (nothing to plot).
    """
    from .bag import ROS2_PROFILE, _check_bag_path
    path = _check_bag_path(bag)
    collector = _Collector()
    stream = _Stream()
    _records(path, stream, collector.schema, collector.channel, collector.chunk)
    if stream.profile is None:
        raise InputError('bag', f'{path} is truncated before the end of its MCAP header '
                                f'(nothing to read)')
    if stream.profile != ROS2_PROFILE:
        raise InputError('bag', f'{path} has MCAP profile {stream.profile!r}; allowed: '
                                f'{ROS2_PROFILE!r} (a rosbag2 / leo sim bag of CDR messages)')
    collector.finish()
    counts = collector.counts
    if not any(n for topic, n in counts.items() if _RELATIVE.match(topic)):
        raise InputError('bag', f'{path} has no /formation/<sc>/relative messages; '
                                f'allowed: a bag recorded by leo sim')
    # The run's span is that of its states' stamps (not of the log times: a stamp is the
    # sample's own UTC).
    start, end = collector.span
    end_head = collector._head_end()
    return ReportData(
        path=str(path), size_bytes=path.stat().st_size, profile=stream.profile,
        complete=stream.complete, problem=stream.problem, topic_counts=dict(counts),
        metadata=stream.metadata, controllers=sorted(collector.controllers),
        start_ns=start, end_ns=end,
        period_s=None if collector.period_ns is None else collector.period_ns / 1e9,
        relative=collector.relative,
        relative_head={sc: w.arrays(end_ns=end_head) for sc, w in
                       collector.relative_head.items()},
        relative_tail={sc: w.arrays(start_ns=w.newest - (collector.period_ns or 0))
                       for sc, w in collector.relative_tail.items()},
        relative_range_m=collector.relative_range, states=collector.states,
        theta=collector.theta, theta_in_band=collector.theta_band,
        phi_in_band=collector.phi_band,
        angles_head={sc: w.arrays(end_ns=end_head) for sc, w in
                     collector.angles_head.items()},
        azimuth_passes=collector.pass_bins,
        burns=collector.burns, flux=collector.flux, late_samples=collector.late)


# --- derived series ------------------------------------------------------------------------

def azimuth_branch(binned: Binned) -> int:
    """Which azimuth range shows a companion's in-band samples without a wrap: 0 for
    [0, 360), 1 for [-180, 180) deg, the one where their extent is smaller (the rule of
    summary.json's ``phi_in_band_deg``)."""
    extremes = binned.extremes()
    if extremes is None:
        return 0
    lo, hi = extremes
    return 1 if hi[1] - lo[1] < hi[0] - lo[0] else 0


def azimuth_arcs(t, phi, in_band):
    """The in-band stretches of an azimuth series [deg], each unwrapped through 0/360 deg and
    shifted by whole turns so that its middle lies in [0, 360): a list of (t, phi). A
    stretch is a run of consecutive in-band samples."""
    band = np.asarray(in_band, dtype=bool)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], band.astype(np.int8), [0]))))
    arcs = []
    for first, stop in zip(edges[0::2], edges[1::2]):
        arc = np.unwrap(np.asarray(phi[first:stop], dtype=float), period=360.0)
        middle = 0.5 * (arc.min() + arc.max())
        arc -= 360.0 * math.floor(middle / 360.0)
        arcs.append((t[first:stop], arc))
    return arcs


def azimuth_passes(binned: Binned):
    """The in-band passes of a companion's azimuth, one per time bin: (pass start stamps
    [ns], circular mean, minimum, maximum) [deg], a NaN row between runs of bins
    (Binned.runs). Within a run the means are unwrapped from pass to pass (the curve runs on
    through 0/360 deg instead of jumping), each pass's extent moved by the same whole turns,
    and the run shifted so that its middle lies in [0, 360)."""
    t, values = binned.firsts()
    rows = np.zeros(values.shape)
    for run in binned.runs():
        if run.size == 0:
            continue
        mean = np.unwrap(values[run, 0], period=360.0)
        turns = mean - values[run, 0]
        mean_shift = 360.0 * math.floor(0.5 * (mean.min() + mean.max()) / 360.0)
        rows[run] = np.column_stack([mean, values[run, 1] + turns,
                                     values[run, 2] + turns]) - mean_shift
    stamps, rows = binned.gapped(rows, t)
    return stamps, rows[:, 0], rows[:, 1], rows[:, 2]


def _break_wraps(values: np.ndarray) -> np.ndarray:
    """An azimuth series [deg] with NaN where it wraps, so no line crosses the plot."""
    out = values.astype(float).copy()
    out[1:][np.abs(np.diff(values)) > 180.0] = np.nan
    return out


def mean_element_series(data: ReportData) -> dict:
    """sc -> (stamps [ns], a [m], e, omega [deg, unwrapped]) of the Brouwer mean elements
    (JGM-2, first order in J2) of one state per time bin."""
    from leo_dynamics.mean_elements import osculating_to_mean_state
    out = {}
    for sc, binned in sorted(data.states.items()):
        t, rv = binned.firsts()
        if t.size == 0:
            continue
        try:
            mean = osculating_to_mean_state(rv[:, :3], rv[:, 3:])
        except RuntimeError:          # the iteration did not converge: Eq. F.2 once
            mean = osculating_to_mean_state(rv[:, :3], rv[:, 3:], method='first-order')
        omega = np.unwrap(np.degrees(np.atleast_1d(mean.argp)), period=360.0)
        omega += omega[0] % 360.0 - omega[0]
        out[sc] = (t, np.atleast_1d(mean.a), np.atleast_1d(mean.e), omega)
    return out


# --- the numbers ---------------------------------------------------------------------------

def _json_value(text: str):
    text = text.strip()
    if not text or text[0] not in '{[' and ':' not in text:
        return None
    try:
        import yaml
        return yaml.safe_load(text)
    except Exception:     # noqa: BLE001 - any unparsable value is just text
        return None


def _find_key(value, key, depth=0):
    if depth > 4:
        return None
    if isinstance(value, dict):
        if isinstance(value.get(key), (str, int, float)):
            return str(value[key])
        if isinstance(value.get(key), dict) and isinstance(value[key].get('name'), str):
            return value[key]['name']
        for item in value.values():
            found = _find_key(item, key, depth + 1)
            if found is not None:
                return found
    elif isinstance(value, list):
        for item in value:
            found = _find_key(item, key, depth + 1)
            if found is not None:
                return found
    return None


def run_identity(data: ReportData) -> dict:
    """The scenario's and controller's names and where each came from: the bag's metadata
    records (any record with a ``scenario`` / ``controller`` key, at any depth of a JSON or
    YAML value), then ``summary.json`` beside the bag, then (controller only) the
    ``/guidance/<name>/horizon`` topics; otherwise ``unknown``."""
    found = {}
    for name, entries in data.metadata:
        for key in ('scenario', 'controller'):
            if key in found:
                continue
            value = entries.get(key)
            if value is None:
                for text in entries.values():
                    value = _find_key(_json_value(text), key)
                    if value is not None:
                        break
            if value is not None:
                found[key] = (str(value), f'bag metadata record {name!r}')
    summary_path = Path(data.path).with_name('summary.json')
    if len(found) < 2 and summary_path.is_file():
        try:
            summary = json.loads(summary_path.read_text())
        except (OSError, ValueError):
            summary = {}
        for key in ('scenario', 'controller'):
            if key not in found and isinstance(summary.get(key), str):
                found[key] = (summary[key], 'summary.json beside the bag')
    if 'controller' not in found and data.controllers:
        names = [c.replace('_', '-') for c in data.controllers]
        found['controller'] = (','.join(names), 'the bag\'s /guidance/<name>/horizon topics')
    return {key: {'name': found.get(key, ('unknown', 'not recorded'))[0],
                  'source': found.get(key, ('unknown', 'not recorded'))[1]}
            for key in ('scenario', 'controller')}


def _range(extremes, column=0):
    return None if extremes is None else [float(extremes[0][column]),
                                          float(extremes[1][column])]


def report_numbers(data: ReportData) -> dict:
    """The summary numbers of the report (JSON keys carry units)."""
    identity = run_identity(data)
    spacecraft = {}
    for sc in sorted(set(data.relative) | set(data.burns) | set(data.theta)):
        block: dict = {}
        if sc in data.relative:
            block['relative_samples'] = data.relative[sc].total()
            block['range_km'] = [x / 1e3 for x in data.relative_range_m[sc]]
        if sc in data.theta:
            block['angle_samples'] = data.theta[sc].total()
            block['samples_in_band'] = data.theta_in_band[sc].total()
            block['theta_deg'] = _range(data.theta[sc].extremes())
            block['theta_in_band_deg'] = _range(data.theta_in_band[sc].extremes())
            branch = azimuth_branch(data.phi_in_band[sc])
            block['phi_in_band_deg'] = _range(data.phi_in_band[sc].extremes(), branch)
        burns = data.burns.get(sc)
        block['burns'] = 0 if burns is None else burns.total()
        block['dv_total_m_s'] = 0.0 if burns is None else float(burns.sum.sum())
        spacecraft[sc] = block
    flux = {}
    for surface, f in sorted(data.flux.items()):
        flux[surface] = {
            'statistics': f.statistics(),
            'last_error': None if f.last_error is None else {
                'utc': _utc(f.last_error[0]),
                **{k: float(x) for k, x in zip(FLUX_ERRORS, f.last_error[1])}},
            'last_value_w_m2': None if f.last_value is None else {
                'utc': _utc(f.last_value[0]),
                **{k: float(x) for k, x in zip(FLUX_VALUES, f.last_value[1])}}}
    start, end = data.start_ns, data.end_ns
    return {
        'bag': data.path,
        'size_bytes': data.size_bytes,
        'complete': data.complete,
        'damage': data.problem,
        'scenario': identity['scenario']['name'],
        'scenario_source': identity['scenario']['source'],
        'controller': identity['controller']['name'],
        'controller_source': identity['controller']['source'],
        'metadata_records': [name for name, _ in data.metadata],
        'start_utc': _utc(start), 'end_utc': _utc(end),
        'start_ns': start, 'end_ns': end,
        'duration_s': (end - start) / 1e9,
        'orbit_period_s': data.period_s,
        'messages': data.message_count,
        'message_counts': dict(data.topic_counts),
        'science': bool(data.theta),
        'late_in_band_samples': data.late_samples,
        'dv_total_m_s': float(sum(b['dv_total_m_s'] for b in spacecraft.values())),
        'spacecraft': spacecraft,
        'flux': flux,
    }


# --- the figures ---------------------------------------------------------------------------

def _topics(pattern: str, names) -> str:
    """``/formation/*/state`` with the spacecraft's names: ``/formation/{leo1,leo2}/state``."""
    names = sorted(names)
    inner = names[0] if len(names) == 1 else '{' + ','.join(names) + '}'
    return pattern.replace('*', inner) if names else pattern


def _colour(sc):
    return COLOURS.get(sc, 'tab:purple')


def _colours(names):
    """name -> a colour of matplotlib's default cycle, in order (``leo compare`` uses it)."""
    import matplotlib
    cycle = matplotlib.rcParams['axes.prop_cycle'].by_key()['color']
    return {name: cycle[i % len(cycle)] for i, name in enumerate(names)}


def _png(fig, dpi: int = 110) -> bytes:
    """A figure as PNG bytes, closed afterwards (``leo compare`` uses it too)."""
    import matplotlib.pyplot as plt
    buffer = io.BytesIO()
    fig.savefig(buffer, format='png', dpi=dpi)
    plt.close(fig)
    return buffer.getvalue()


def _no_data(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha='center', va='center',
            bbox={'facecolor': 'white', 'edgecolor': '0.6'})


def _dates(t_ns):
    return np.asarray(t_ns, dtype=np.int64).astype('datetime64[ns]').astype('datetime64[ms]')


def _date_axis(ax, data: ReportData, label=True):
    import matplotlib.dates as mdates
    locator = mdates.AutoDateLocator(minticks=3, maxticks=8)
    ax.xaxis.set_major_locator(locator)
    ax.xaxis.set_major_formatter(mdates.ConciseDateFormatter(locator))
    ax.set_xlim(tuple(_dates([data.start_ns, data.end_ns])))
    if label:
        ax.set_xlabel('UTC')


def _orbits(data: ReportData, t_ns):
    return (np.asarray(t_ns, dtype=np.int64) - data.start_ns) / 1e9 / data.period_s


def _orbit_label(data: ReportData) -> str:
    return (f'orbits since {_utc(data.start_ns)} (t / T, T = {data.period_s / 60:.2f} min, '
            f'the reference\'s mean-a period)')


def _set_equal_3d(ax, points: np.ndarray) -> None:
    """Limits that hold every point and a box whose sides are proportional to them: one km
    is as long along each axis."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = 0.04 * float((hi - lo).max() or 1.0)
    lo, hi = lo - pad, hi + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))
    # Fewer ticks on a short side, so that its labels do not run into each other.
    from matplotlib.ticker import MaxNLocator
    sides = hi - lo
    for axis, side in zip((ax.xaxis, ax.yaxis, ax.zaxis), sides):
        axis.set_major_locator(MaxNLocator(max(2, int(round(5 * side / sides.max())))))


def _figure_relative(data: ReportData, plt) -> object:
    fig = plt.figure(figsize=(14, 7))
    ax3 = fig.add_subplot(1, 2, 1, projection='3d')
    ax2 = fig.add_subplot(1, 2, 2)
    period_ns = (data.period_s or 0) * 1e9
    long_run = period_ns and (data.end_ns - data.start_ns) > 1.5 * period_ns
    points = [np.zeros((1, 3))]
    for sc in data.companions:
        t, xyz = data.relative_head[sc]
        if period_ns:
            xyz = xyz[t <= data.start_ns + period_ns]
        km = xyz / 1e3
        points.append(km)
        colour = _colour(sc)
        ax3.plot(km[:, 0], km[:, 1], km[:, 2], color=colour, lw=1.6,
                 label=f'{sc}, first orbit')
        ax2.plot(km[:, 1], km[:, 2], color=colour, lw=1.6, label=f'{sc}, first orbit')
        if long_run:
            _, tail = data.relative_tail[sc]
            tail_km = tail / 1e3
            points.append(tail_km)
            ax3.plot(tail_km[:, 0], tail_km[:, 1], tail_km[:, 2], color=colour, lw=0.8,
                     ls='--', label=f'{sc}, last orbit')
            ax2.plot(tail_km[:, 1], tail_km[:, 2], color=colour, lw=0.8, ls='--',
                     label=f'{sc}, last orbit')
            _, firsts = data.relative[sc].firsts()
            every = firsts / 1e3
            points.append(every)
            ax3.scatter(every[:, 0], every[:, 1], every[:, 2], color=colour, s=1, alpha=0.25)
            ax2.plot(every[:, 1], every[:, 2], '.', color=colour, ms=1.5, alpha=0.3)
    allpts = np.concatenate(points)
    _set_equal_3d(ax3, allpts)
    # The paper's dashed lines: the first orbit projected on the local horizontal plane
    # (y_H-z_H), drawn on the floor of the box at the lowest x_H.
    floor = ax3.get_xlim()[0]
    for sc in data.companions:
        t, xyz = data.relative_head[sc]
        if period_ns:
            xyz = xyz[t <= data.start_ns + period_ns]
        km = xyz / 1e3
        ax3.plot(np.full(len(km), floor), km[:, 1], km[:, 2], color=_colour(sc), lw=0.7,
                 ls=':', alpha=0.8)
    ax3.scatter([0], [0], [0], color='k', marker='+', s=60, label='ref')
    ax3.set_xlabel('x_H radial [km]', labelpad=8)
    ax3.set_ylabel('y_H along-track [km]', labelpad=10)
    ax3.set_zlabel('z_H cross-track [km]', labelpad=10)
    ax3.set_title('3-D, equal scale (dotted: projection on y_H-z_H)', pad=0, fontsize=10)
    ax3.view_init(elev=18, azim=-60)
    ax2.plot([0], [0], 'k+', ms=10, label='ref')
    ax2.set_xlabel('y_H along-track [km]')
    ax2.set_ylabel('z_H cross-track [km]')
    ax2.set_title('y_H-z_H projection (local horizontal plane), equal scale', fontsize=10)
    ax2.set_aspect('equal', adjustable='datalim')
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=7, loc='upper left', bbox_to_anchor=(1.01, 1.0))
    extra = ('\nsolid: first orbit, dashed: last orbit, dots: one sample per time bin over the '
             'run' if long_run else '')
    fig.suptitle('Fig. 10: relative motion in the reference\'s Hill (RTN) frame '
                 f'({_topics("/formation/*/relative", data.companions)}, ref/rtn)' + extra,
                 fontsize=11)
    fig.subplots_adjust(left=0.02, right=0.86, bottom=0.12, top=0.88, wspace=0.25)
    return fig


def _figure_zenith(data: ReportData, plt) -> object:
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(11, 8.5))
    if not data.theta:
        for ax in (top, bottom):
            _no_data(ax, 'no /science/angles in this bag (run without science)')
    for sc in sorted(data.theta):
        colour = _colour(sc)
        t, v = data.angles_head[sc]
        x = _orbits(data, t) if data.period_s else (t - data.start_ns) / 3.6e12
        band = v[:, 2] > 0.5
        top.plot(x, v[:, 0], color=colour, lw=0.6, alpha=0.35)
        top.plot(x, np.where(band, v[:, 0], np.nan), color=colour, lw=2.2, label=f'{sc}')
        binned = data.theta_in_band[sc]
        _, lo, hi = binned.envelope()
        centres, band_range = binned.gapped(np.column_stack([lo[:, 0], hi[:, 0]]))
        extremes = binned.extremes()
        if centres.size:
            dates = _dates(centres)
            bottom.fill_between(dates, band_range[:, 0], band_range[:, 1], color=colour,
                                alpha=0.35, lw=0)
            bottom.plot(dates, band_range, color=colour, lw=0.8)
            bottom.plot([], [], color=colour, lw=4, alpha=0.6,
                        label=f'{sc}: {extremes[0][0]:.2f} .. {extremes[1][0]:.2f} deg')
    top.set_xlabel(_orbit_label(data) if data.period_s else 'hours since the start')
    top.set_ylabel('view zenith theta [deg]')
    top.set_title('first orbits: thick where the sample counts (sun-lit target within the '
                  'latitude band, companion above its horizon), thin outside', fontsize=9)
    top.grid(True, alpha=0.3)
    top.set_ylim(bottom=0)
    bottom.set_ylabel('view zenith in band [deg]')
    bottom.set_title('over the run: in-band minimum to maximum per time bin', fontsize=9)
    bottom.grid(True, alpha=0.3)
    _date_axis(bottom, data)
    for ax in (top, bottom):
        if data.theta:
            ax.legend(fontsize=8, loc='upper left', bbox_to_anchor=(1.01, 1.0))
    fig.suptitle(f'Fig. 11: view zenith angle (/science/angles '
                 f'{_topics("*/view_zenith", data.theta)}, rad, drawn in deg)',
                 fontsize=11)
    fig.tight_layout()
    return fig


def _figure_azimuth(data: ReportData, plt) -> object:
    names = sorted(data.theta)
    rows = max(1, len(names))
    fig, axes = plt.subplots(rows, 2, figsize=(13, max(5.0, 2.7 * rows + 1.2)), squeeze=False,
                             gridspec_kw={'width_ratios': [1.3, 1]})
    if not names:
        for ax in axes[0]:
            _no_data(ax, 'no /science/angles in this bag (run without science)')
    for row, sc in enumerate(names):
        colour = _colour(sc)
        left, right = axes[row]
        t, v = data.angles_head[sc]
        x = _orbits(data, t) if data.period_s else (t - data.start_ns) / 3.6e12
        phi = v[:, 1] % 360.0
        left.plot(x, _break_wraps(phi), color=colour, lw=0.6, alpha=0.35)
        arcs = azimuth_arcs(x, v[:, 1], v[:, 2] > 0.5)
        for i, (xa, arc) in enumerate(arcs):
            left.plot(xa, arc, color=colour, lw=2.2, label='in band' if i == 0 else None)
        values = [a for a in [phi] + [a for _, a in arcs] if a.size]
        _azimuth_limits(left, values)
        left.set_ylabel(f'{sc}\nphi [deg]')
        if arcs:
            left.legend(fontsize=7, loc='upper right')
        centres, mean, low, high = azimuth_passes(data.azimuth_passes[sc])
        if centres.size:
            dates = _dates(centres)
            right.vlines(dates, low, high, color=colour, alpha=0.35, lw=1.5)
            few = np.isfinite(mean).sum() < 60
            right.plot(dates, mean, color=colour, lw=1.2, marker='o' if few else None, ms=3)
        _azimuth_limits(right, [a for a in (low, high) if np.isfinite(a).any()])
        _date_axis(right, data, label=row == rows - 1)
        if row < rows - 1:
            left.tick_params(labelbottom=False)
            right.tick_params(labelbottom=False)
    axes[0][0].set_title('first orbits: thin all samples, thick the in-band arcs '
                         '(unwrapped through 0/360)', fontsize=9)
    axes[0][1].set_title('over the run, one in-band pass per time bin: line its circular '
                         'mean, bar its extent', fontsize=9)
    axes[-1][0].set_xlabel(_orbit_label(data) if data.period_s else 'hours since the start')
    fig.suptitle(f'Fig. 12: view azimuth angle (/science/angles '
                 f'{_topics("*/view_azimuth", names)}, rad, drawn in deg; '
                 f'from the principal '
                 'plane, Sun at 0 deg)', fontsize=11)
    fig.tight_layout()
    return fig


def _azimuth_limits(ax, values) -> None:
    """y limits holding every value (at least 0..360) with ticks every 90 deg."""
    low = min([0.0] + [float(np.nanmin(a)) for a in values])
    high = max([360.0] + [float(np.nanmax(a)) for a in values])
    low, high = 90.0 * math.floor(low / 90.0), 90.0 * math.ceil(high / 90.0)
    ax.set_ylim(low, high)
    ax.set_yticks(np.arange(low, high + 1.0, 90.0 if high - low <= 720 else 180.0))
    ax.grid(True, alpha=0.3)


def _figure_delta_v(data: ReportData, plt) -> object:
    fig, ax = plt.subplots(figsize=(11, 5))
    names = sorted(set(data.companions) | set(data.burns))
    top = 0.0
    for sc in names:
        binned = data.burns.get(sc)
        total = 0.0 if binned is None else float(binned.sum.sum())
        count = 0 if binned is None else binned.total()
        if binned is None or count == 0:
            t = np.array([data.start_ns, data.end_ns])
            cumulative = np.zeros(2)
        else:
            edges = binned.t0 + binned.width * np.arange(1, binned.n + 1)
            keep = edges <= data.end_ns + binned.width
            t = np.concatenate(([data.start_ns], edges[keep], [data.end_ns]))
            cum = np.cumsum(binned.sum[:, 0])[keep]
            cumulative = np.concatenate(([0.0], cum, [total]))
            t = np.clip(t, data.start_ns, data.end_ns)
        top = max(top, total)
        # Drawn over the axes' frame, so that a line at 0 (no burns) stays visible.
        ax.step(_dates(t), cumulative, where='post', color=_colour(sc), lw=1.5, zorder=3,
                clip_on=False,
                label=f'{sc}: {total:.4g} m/s in {count} burn{"" if count == 1 else "s"}')
    if top == 0.0:
        _no_data(ax, 'no burns in this run: Delta-V stays 0')
    ax.set_ylim(0.0, top * 1.08 if top > 0 else 1.0)
    _date_axis(ax, data)
    ax.set_ylabel('cumulative |Delta-V| [m/s]')
    ax.set_title('cumulative Delta-V per spacecraft, burns as applied '
                 '(maneuver_applied topics)', fontsize=11)
    ax.grid(True, alpha=0.3)
    if names:
        ax.legend(fontsize=8, loc='upper left')
    fig.tight_layout()
    return fig


def _figure_mean_elements(data: ReportData, plt) -> object:
    from matplotlib.ticker import ScalarFormatter
    series = mean_element_series(data)
    fig, axes = plt.subplots(3, 1, figsize=(11, 9), sharex=True)
    companions = [sc for sc in sorted(series) if sc != 'ref']
    if not companions:
        for ax in axes:
            _no_data(ax, 'no /formation/*/state in this bag')
    for sc in sorted(series):
        t, a, e, omega = series[sc]
        dates = _dates(t)
        style = {'color': _colour(sc), 'lw': 0.8, 'marker': '.', 'ms': 2, 'label': sc}
        if sc == 'ref':
            axes[0].plot(dates, a / 1e3, ls='--', **style)
            continue
        axes[0].plot(dates, a / 1e3, **style)
        axes[1].plot(dates, e, **style)
        axes[2].plot(dates, omega, **style)
    axes[0].set_ylabel('mean a [km]')
    axes[1].set_ylabel('mean e')
    axes[2].set_ylabel('mean omega [deg]\n(unwrapped)')
    for ax in axes:
        formatter = ScalarFormatter(useOffset=False)
        formatter.set_scientific(False)
        ax.yaxis.set_major_formatter(formatter)
        ax.grid(True, alpha=0.3)
        if series:
            ax.legend(fontsize=8, loc='upper left', bbox_to_anchor=(1.01, 1.0))
    _date_axis(axes[2], data)
    fig.suptitle('Brouwer mean elements (first order in J2, JGM-2) of '
                 f'{_topics("/formation/*/state", series)}, '
                 'one state per time bin', fontsize=11)
    fig.tight_layout()
    return fig


_FIGURE_BUILDERS = {'relative_motion': '_figure_relative', 'view_zenith': '_figure_zenith',
                    'view_azimuth': '_figure_azimuth', 'delta_v': '_figure_delta_v',
                    'mean_elements': '_figure_mean_elements'}


def figure(name: str, data: ReportData):
    """The matplotlib Figure ``name`` (one of :data:`FIGURES`) of ``data`` (Agg backend)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return globals()[_FIGURE_BUILDERS[name]](data, plt)


def render_figures(data: ReportData) -> dict[str, bytes]:
    """The figures as PNG bytes, keyed by :data:`FIGURES`."""
    return {name: _png(figure(name, data), dpi=100) for name in FIGURES}


# --- the page ------------------------------------------------------------------------------

def _fmt_range(value, digits=3) -> str:
    return '-' if value is None else f'{value[0]:.{digits}f} .. {value[1]:.{digits}f}'


def _fmt(value, spec='.6g') -> str:
    return '-' if value is None else format(value, spec)


def page_tables(numbers: dict) -> list:
    """(heading, column names, rows of strings) of the page, shared by HTML and Markdown."""
    run = [('scenario', f'{numbers["scenario"]} (from {numbers["scenario_source"]})'),
           ('controller', f'{numbers["controller"]} (from {numbers["controller_source"]})'),
           ('bag', numbers['bag']),
           ('size [MiB]', f'{numbers["size_bytes"] / 2**20:.1f}'),
           ('messages', str(numbers['messages'])),
           ('start (UTC)', numbers['start_utc']), ('end (UTC)', numbers['end_utc']),
           ('duration [d]', f'{numbers["duration_s"] / 86400:.4f}'),
           ('orbit period T [min]', _fmt(None if numbers['orbit_period_s'] is None
                                          else numbers['orbit_period_s'] / 60, '.3f')),
           ('bag complete', 'yes' if numbers['complete'] else
            f'no: read up to the damage ({numbers["damage"]})'),
           ('metadata records', ', '.join(numbers['metadata_records']) or 'none'),
           ('total Delta-V [m/s]', f'{numbers["dv_total_m_s"]:.6g}')]
    tables = [('run', ('', ''), run)]
    rows = []
    for sc, b in numbers['spacecraft'].items():
        rows.append((sc, _fmt_range(b.get('range_km'), 1), str(b.get('angle_samples', '-')),
                     str(b.get('samples_in_band', '-')), _fmt_range(b.get('theta_in_band_deg')),
                     _fmt_range(b.get('phi_in_band_deg'), 2), str(b['burns']),
                     f'{b["dv_total_m_s"]:.6g}'))
    tables.append(('per spacecraft', ('spacecraft', 'range to ref [km]', 'angle samples',
                                      'samples in band', 'theta in band [deg]',
                                      'phi in band [deg]', 'burns', 'Delta-V [m/s]'), rows))
    if numbers['flux']:
        stats_rows, last_rows = [], []
        for surface, block in numbers['flux'].items():
            for kind in FLUX_ERRORS:
                s = block['statistics'][kind]
                stats_rows.append((surface, kind, str(s['samples']), _fmt(s['mean_error']),
                                   _fmt(s['mean_abs_error']), _fmt(s['rms_error']),
                                   _fmt(s['max_abs_error']),
                                   _fmt(s['fraction_within_requirement'], '.4f')))
            err, val = block['last_error'] or {}, block['last_value_w_m2'] or {}
            last_rows.append((surface, val.get('utc', err.get('utc', '-')),
                              *(_fmt(val.get(k), '.10g') for k in FLUX_VALUES),
                              *(_fmt(err.get(k), '.10g') for k in FLUX_ERRORS)))
        tables.append((f'flux relative error statistics over the scored steps '
                       f'(/science/flux <surface>/formation_error, placement_error, '
                       f'ideal_error; requirement {FLUX_REQUIREMENT})',
                       ('surface', 'estimate', 'samples', 'mean error', 'mean |error|',
                        'rms error', 'max |error|', 'fraction within requirement'),
                       stats_rows))
        tables.append(('flux at the last scored step (/science/flux)',
                       ('surface', 'UTC', 'reference [W/m^2]', 'formation [W/m^2]',
                        'ideal array [W/m^2]', 'formation error',
                        'formation exact-azimuth (placement) error', 'ideal array error'),
                       last_rows))
    else:
        tables.append(('flux', ('',), [('no /science/flux records in this bag',)]))
    return tables


#: What each figure shows, under it on the page.
CAPTIONS = {
    'relative_motion': 'Hughes & Mailhe Fig. 10: each companion relative to the reference in '
                       'its RTN (Hill) frame, km, at equal scale on every axis; the first '
                       'orbit solid, its projection on the local horizontal plane dotted, the '
                       'last orbit dashed and one sample per time bin over the run as dots.',
    'view_zenith': 'Fig. 11: view zenith from the target at the top of the atmosphere; above '
                   'against orbit-normalised time over the first two orbits (thick: the '
                   'samples that count), below the in-band minimum and maximum per time bin '
                   'over the whole run (the true extremes: every sample enters its bin).',
    'view_azimuth': 'Fig. 12: view azimuth in the BRDF frame (from the principal plane, Sun '
                    'at 0 deg), one row per companion; left the first two orbits with the '
                    'in-band arcs unwrapped through 0/360 deg, right one in-band pass per time '
                    'bin over the run.',
    'delta_v': 'Cumulative |Delta-V| of the burns as applied (maneuver_applied), from 0.',
    'mean_elements': 'Brouwer mean semi-major axis, eccentricity and argument of periapsis '
                     '(first order in J2, JGM-2) of one state per time bin.',
}


def render_html(numbers: dict, figures: dict[str, bytes], title: str) -> str:
    """A plain, self-contained page: the tables, the figures inline (data URIs)."""
    esc = html.escape
    parts = []
    for heading, columns, rows in page_tables(numbers):
        parts.append(f'<h2>{esc(heading)}</h2><table>')
        if any(columns):
            parts.append('<tr>' + ''.join(f'<th>{esc(c)}</th>' for c in columns) + '</tr>')
        for row in rows:
            parts.append('<tr>' + ''.join(f'<td>{esc(str(c))}</td>' for c in row) + '</tr>')
        parts.append('</table>\n')
    images = ''.join(
        f'<h2>{esc(name.replace("_", " "))}</h2><img alt="{esc(name)}" '
        f'src="data:image/png;base64,{base64.b64encode(figures[name]).decode()}">'
        f'<p>{esc(CAPTIONS[name])}</p>\n'
        for name in FIGURES)
    return (
        '<!DOCTYPE html>\n<html><head><meta charset="utf-8">'
        f'<title>{esc(title)}</title>'
        '<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}'
        'th,td{border:1px solid #999;padding:0.2em 0.6em;text-align:left}'
        'img{max-width:100%}</style></head><body>\n'
        f'<h1>{esc(title)}</h1>\n' + ''.join(parts) + images + '</body></html>\n')


def render_markdown(numbers: dict, title: str) -> str:
    """The same tables in Markdown, the figures as the PNG files beside it."""
    def cell(text):
        return str(text).replace('|', '\\|')
    lines = [f'# {title}', '']
    for heading, columns, rows in page_tables(numbers):
        lines += [f'## {heading}', '']
        width = max(len(columns), max((len(r) for r in rows), default=1))
        head = columns if any(columns) else ('',) * width
        lines.append('| ' + ' | '.join(cell(c) for c in head) + ' |')
        lines.append('|' + '---|' * width)
        lines += ['| ' + ' | '.join(cell(c) for c in row) + ' |' for row in rows]
        lines.append('')
    for name in FIGURES:
        lines += [f'## {name.replace("_", " ")}', '', f'![{name}]({name}.png)', '',
                  CAPTIONS[name], '']
    return '\n'.join(lines)


def _write_atomically(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_bytes(data)
    os.replace(tmp, path)


def write_report(bag, out_dir) -> dict:
    """Read ``bag``, write ``out_dir/{report.html, report.md, report.json, <figure>.png}``.

    Everything is rendered before the first file is written, and each file goes through a
    temporary name and a rename. Returns the numbers of ``report.json``, with ``files``
    added (the paths written). A damaged bag is reported up to the damage, with a warning on
    stderr.

    Raises
    ------
    InputError
        ``bag`` (see :func:`collect`); ``--out`` when it names an existing file.
    """
    from .outputs import prepare_out_dir
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError('--out', f'{str(out_dir)!r} is a file; allowed: a directory '
                                  f'(created when missing)')
    data = collect(bag)
    numbers = report_numbers(data)
    if data.late_samples:
        sys.stderr.write(f'leo report: warning: {data.late_samples} view samples met their '
                         f'in-band flag more than a day of sim time out of order; their '
                         f'in-band marks may be wrong\n')
    figures = render_figures(data)
    title = (f'Leonardo-BRDF run: scenario {numbers["scenario"]}, controller '
             f'{numbers["controller"]}, {numbers["start_utc"]} to {numbers["end_utc"]}')
    numbers['title'] = title
    page = render_html(numbers, figures, title)
    markdown = render_markdown(numbers, title)
    document = json.dumps(to_jsonable(numbers), indent=1) + '\n'
    prepare_out_dir('--out', out_dir)
    files = []
    for name in FIGURES:
        path = out_dir / f'{name}.png'
        _write_atomically(path, figures[name])
        files.append(str(path))
    _write_atomically(out_dir / 'report.json', document.encode())
    _write_atomically(out_dir / 'report.md', markdown.encode())
    # The page last: once it exists, everything it describes does.
    _write_atomically(out_dir / 'report.html', page.encode())
    files += [str(out_dir / n) for n in ('report.json', 'report.md', 'report.html')]
    return dict(numbers, files=files)
