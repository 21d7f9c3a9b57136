"""MCAP bags the way rosbag2 (Jazzy) writes them, and reading them back. No rclpy here.

What goes into the file (``shared/ROSBAG2_MCAP.md``):

- header profile ``ros2``; one schema per type, encoding ``ros2msg``, named
  ``pkg/msg/Type``, holding the complete concatenated message definition
  (:func:`message_definition`);
- one channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles``
  (rosbag2's QoS YAML, :func:`qos_profiles_yaml`) and ``topic_type_hash`` (``RIHS01_...``);
- messages with sequence 0, log time = sim time [ns since the Unix epoch];
- zstd-compressed chunks, flushed to the operating system as each one closes, so that after
  a hard kill every completed chunk is still readable (:func:`read_messages` with
  ``recover=True``); on a normal close, the summary with statistics, chunk and message
  indexes;
- at close, the ``rosbag2`` metadata record (key ``serialized_metadata``: rosbag2's
  BagMetadata YAML, version 9, complete: :func:`rosbag2_metadata_yaml`) and the records set
  with :meth:`BagWriter.set_metadata`.

Reading (:func:`iter_bag`, and :func:`read_messages` / :func:`read_ros_messages` on top of
it) walks the file's records itself (:func:`scan_bag`), so a complete bag, the file of a
killed writer (no summary) and a truncated one (its last chunk cut) are read the same way: up
to the damage, with the complete messages of a cut chunk, in log-time order, ties in file
order. :func:`recover_bag` rewrites such a file into a valid, indexed bag.
"""

from __future__ import annotations

import array
import json
import os
import re
import struct
import sys
import zlib
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Iterator, Sequence

from leo_dynamics.validation import InputError

#: Line that introduces each dependency in a ``ros2msg`` schema (80 '=').
SCHEMA_SEPARATOR = '=' * 80
#: Infinite durations in rosbag2's QoS YAML.
INFINITE_DURATION = {'sec': 9223372036, 'nsec': 854775807}

_PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
_FIELD = re.compile(r'^\s*([A-Za-z0-9_/]+)(?:<=\d+)?(?:\[[^\]]*\])?\s+[A-Za-z0-9_]+')


def _share_dirs() -> list[Path]:
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return [Path(p) / 'share' for p in prefixes]


def split_type(type_name: str) -> tuple[str, str]:
    """``nav_msgs/msg/Odometry`` or ``nav_msgs/Odometry`` -> (``nav_msgs``, ``Odometry``)."""
    parts = type_name.split('/')
    if len(parts) == 3 and parts[1] == 'msg':
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise ValueError(f'not a message type name: {type_name!r}')


def _find_interface_file(package: str, name: str, suffix: str) -> Path:
    for share in _share_dirs():
        path = share / package / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
    raise FileNotFoundError(f'{package}/msg/{name}{suffix} not found under AMENT_PREFIX_PATH')


@lru_cache(maxsize=None)
def _msg_text(package: str, name: str) -> str:
    return _find_interface_file(package, name, '.msg').read_text()


def _dependencies(package: str, text: str) -> list[str]:
    """Non-primitive field types of a ``.msg`` text, in order, as ``pkg/Type``."""
    out = []
    for line in text.splitlines():
        # Constants and defaults are primitives, which the check below skips.
        line = line.split('#', 1)[0]
        match = _FIELD.match(line)
        if not match:
            continue
        base = match.group(1)
        if base in _PRIMITIVES:
            continue
        if base == 'Header':
            base = 'std_msgs/Header'
        elif '/' not in base:
            base = f'{package}/{base}'
        elif base.count('/') == 2:
            pkg, _, typ = base.split('/')
            base = f'{pkg}/{typ}'
        out.append(base)
    return out


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The complete ``ros2msg`` definition of a type, as rosbag2 stores it in the schema.

    The type's own ``.msg`` text, then each dependency once, depth first, introduced by a
    newline, a line of 80 ``=`` and ``MSG: pkg/Type``.
    """
    package, name = split_type(type_name)
    seen: set[str] = set()
    parts: list[str] = []

    def append(pkg: str, typ: str, top: bool) -> None:
        text = _msg_text(pkg, typ)
        if not top:
            parts.append(f'\n{SCHEMA_SEPARATOR}\nMSG: {pkg}/{typ}\n')
        parts.append(text)
        for dep in _dependencies(pkg, text):
            if dep not in seen:
                seen.add(dep)
                dpkg, dtyp = dep.split('/')
                append(dpkg, dtyp, False)

    append(package, name, True)
    return ''.join(parts)


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The ``RIHS01_...`` hash of a type, from the type description the wheels ship."""
    package, name = split_type(type_name)
    document = json.loads(_find_interface_file(package, name, '.json').read_text())
    full = f'{package}/msg/{name}'
    for entry in document['type_hashes']:
        if entry['type_name'] == full:
            return entry['hash_string']
    raise KeyError(f'no type hash for {full}')


def full_type_name(type_name: str) -> str:
    """``pkg/msg/Type`` for ``pkg/Type`` or ``pkg/msg/Type``."""
    package, name = split_type(type_name)
    return f'{package}/msg/{name}'


@dataclass(frozen=True)
class QosSpec:
    """One publisher's offered QoS, in rosbag2's vocabulary (strings; durations in ns)."""

    history: str = 'unknown'          # keep_last | keep_all | system_default | unknown
    depth: int = 0
    reliability: str = 'reliable'     # reliable | best_effort
    durability: str = 'volatile'      # volatile | transient_local
    deadline_ns: int | None = None    # None = infinite
    lifespan_ns: int | None = None
    liveliness: str = 'automatic'
    liveliness_lease_duration_ns: int | None = None
    avoid_ros_namespace_conventions: bool = False


def _duration(ns: int | None) -> dict:
    if ns is None:
        return dict(INFINITE_DURATION)
    return {'sec': int(ns // 1_000_000_000), 'nsec': int(ns % 1_000_000_000)}


def qos_profiles_yaml(profiles: Sequence[QosSpec]) -> str:
    """rosbag2's ``offered_qos_profiles`` YAML (a list, one map per publisher)."""
    lines = []
    for q in profiles:
        entries = [
            ('history', q.history), ('depth', str(int(q.depth))),
            ('reliability', q.reliability), ('durability', q.durability),
        ]
        lines.append(f'- {entries[0][0]}: {entries[0][1]}')
        lines.extend(f'  {k}: {v}' for k, v in entries[1:])
        for key, ns in (('deadline', q.deadline_ns), ('lifespan', q.lifespan_ns)):
            d = _duration(ns)
            lines += [f'  {key}:', f'    sec: {d["sec"]}', f'    nsec: {d["nsec"]}']
        lines.append(f'  liveliness: {q.liveliness}')
        d = _duration(q.liveliness_lease_duration_ns)
        lines += ['  liveliness_lease_duration:', f'    sec: {d["sec"]}',
                  f'    nsec: {d["nsec"]}']
        lines.append('  avoid_ros_namespace_conventions: '
                     f'{"true" if q.avoid_ros_namespace_conventions else "false"}')
    return '\n'.join(lines) if lines else '[]'


#: Name of the metadata record rosbag2 reads (its one key: ``serialized_metadata``).
ROSBAG2_METADATA = 'rosbag2'
#: Name of this project's metadata record (:meth:`BagWriter.set_metadata`), whose entries
#: are also the rosbag2 metadata's ``custom_data``.
LEO_METADATA = 'leo'
#: rosbag2's BagMetadata version as Jazzy writes it (9: ``offered_qos_profiles`` is a YAML
#: list of maps with lower-case enum names instead of a YAML text).
ROSBAG2_METADATA_VERSION = 9
#: The ROS distribution this project's bags are written for (``ros_distro``).
ROS_DISTRO = 'jazzy'


def _ns(value) -> int:
    return int(value) if value is not None else 0


def rosbag2_metadata_yaml(*, file_name: str, topics: Sequence[tuple],
                          message_count: int, start_ns: int | None, end_ns: int | None,
                          custom_data: dict[str, str] | None = None) -> str:
    """rosbag2's BagMetadata (version 9) as the YAML its MCAP plugin stores in the
    ``rosbag2`` metadata record (``serialized_metadata``), every key its reader requires.

    The keys and layout are those of ``rosbag2_storage/yaml.hpp`` (Jazzy): ``version``,
    ``storage_identifier`` (``mcap``), ``duration`` {``nanoseconds``}, ``starting_time``
    {``nanoseconds_since_epoch``}, ``message_count``, ``topics_with_message_count`` (each
    ``topic_metadata`` {``name``, ``type``, ``serialization_format``,
    ``offered_qos_profiles`` (a list of QoS maps), ``type_description_hash``} and
    ``message_count``), ``compression_format``, ``compression_mode``,
    ``relative_file_paths``, ``files`` (each ``path``, ``starting_time``, ``duration``,
    ``message_count``), ``custom_data`` and ``ros_distro``. The chunks' zstd compression is
    MCAP's own (storage level), which rosbag2 records as empty ``compression_format`` and
    ``compression_mode`` (those name rosbag2's file or message compression).

    Parameters
    ----------
    topics : sequence of (name, type, serialization_format, offered_qos_yaml, type_hash,
        message_count)
        ``offered_qos_yaml`` is the channel's ``offered_qos_profiles`` text (parsed here).
    start_ns, end_ns : int or None
        Log times of the first and last message [ns since the Unix epoch]; None if empty.
    """
    import yaml
    start = _ns(start_ns)
    duration = _ns(end_ns) - start if start_ns is not None and end_ns is not None else 0
    entries = []
    for name, type_name, serialization, qos_yaml, digest, count in topics:
        try:
            profiles = yaml.safe_load(qos_yaml) if qos_yaml else []
        except yaml.YAMLError:
            profiles = []
        entries.append({'topic_metadata': {
            'name': name, 'type': type_name, 'serialization_format': serialization,
            'offered_qos_profiles': profiles if isinstance(profiles, list) else [],
            'type_description_hash': digest}, 'message_count': int(count)})
    document = {
        'version': ROSBAG2_METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': int(duration)},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': int(message_count),
        'topics_with_message_count': entries,
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [file_name],
        'files': [{'path': file_name, 'starting_time': {'nanoseconds_since_epoch': start},
                   'duration': {'nanoseconds': int(duration)},
                   'message_count': int(message_count)}],
        'custom_data': {str(k): str(v) for k, v in (custom_data or {}).items()},
        'ros_distro': ROS_DISTRO,
    }
    return yaml.safe_dump(document, sort_keys=False, default_flow_style=False)


class _FlushingStream:
    """A file the bag writer writes whole records to; each write reaches the OS at once.

    Writes come a chunk (or a summary) at a time, so pushing each through costs one system
    call per chunk and leaves every completed chunk on disk if the process is killed.
    """

    def __init__(self, path: Path):
        self._file = open(path, 'wb', buffering=0)
        self._offset = 0
        #: The error of a write that failed (a full disk: ENOSPC); nothing is written after
        #: it, so the file ends with the records before it and a torn one at most, which
        #: the recovering reader skips.
        self.failed: OSError | None = None

    def write(self, data) -> int:
        if self.failed is not None:
            raise OSError(self.failed.errno, f'the bag stopped at an earlier write error: '
                                             f'{self.failed.strerror}', self.failed.filename)
        view = memoryview(data)
        try:
            while view:
                n = self._file.write(view)
                view = view[n:]
        except OSError as err:
            if err.filename is None:
                err.filename = self._file.name
            self.failed = err
            raise
        self._offset += len(data)
        return len(data)

    def tell(self) -> int:
        return self._offset

    def fsync(self) -> None:
        os.fsync(self._file.fileno())

    def close(self) -> None:
        self._file.close()


_MAGIC = b'\x89MCAP0\r\n'
#: Opcode, record length, channel id, sequence, log time, publish time (MCAP spec, Message).
_MESSAGE = struct.Struct('<BQHIQQ')
_MESSAGE_FIXED = _MESSAGE.size - 9


@lru_cache(maxsize=None)
def _message_dtype():
    """The Message record's fixed fields as a packed little-endian numpy dtype
    (BagWriter.write_batch; numpy is imported only by the writers that need it)."""
    import numpy as np
    return np.dtype([('opcode', 'u1'), ('length', '<u8'), ('channel', '<u2'),
                     ('sequence', '<u4'), ('log_time', '<u8'), ('publish_time', '<u8')])
#: A MessageIndex record's opcode, length, channel id and records' byte length.
_MESSAGE_INDEX_HEAD = struct.Struct('<BQHI')


def _u64_array(values):
    """``values`` (ints) as little-endian uint64 (the array module's native order is the
    machine's; MCAP is little-endian)."""
    out = array.array('Q', values)
    if sys.byteorder != 'little':
        out.byteswap()
    return out


class BagWriter:
    """Writes one rosbag2-compatible MCAP file (MCAP spec v0; the records listed above).

    The per-message path packs each Message record with one ``struct`` call into the open
    chunk (the ``mcap`` package's writer spends ~20 us a message in Python, more than the
    middleware needs to deliver it); the rarely written records use that package's record
    classes, so their layout is the reference implementation's.

    Parameters
    ----------
    path : path-like
        The ``.mcap`` file to create (its directory must exist).
    chunk_size : int
        Uncompressed bytes per chunk; a hard kill loses at most the chunk being filled.

    At :meth:`close` the data section ends with the metadata records: one per
    :meth:`set_metadata` name, and ``rosbag2`` (rosbag2's BagMetadata YAML, version 9, of what
    was written: :func:`rosbag2_metadata_yaml`), each listed in the summary's metadata index.
    """

    def __init__(self, path, chunk_size: int = 1024 * 1024):
        import zstandard
        from mcap.records import Header
        self.path = Path(path)
        self.chunk_size = int(chunk_size)
        self._stream = _FlushingStream(self.path)
        self._compressor = zstandard.ZstdCompressor()
        self._schemas: dict[str, int] = {}
        self._schema_records: list = []
        self._channels: dict[str, int] = {}
        self._channel_records: list = []
        self.counts: dict[str, int] = {}
        self._channel_counts: dict[int, int] = {}
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.closed = False
        self._chunk_parts: list[bytes] = []
        self._chunk_bytes = 0
        self._chunk_index: dict[int, list[int]] = {}   # channel -> [log, offset, log, ...]
        self._chunk_start = self._chunk_end = 0
        self._chunk_indexes: list = []
        self.message_count = 0
        self._metadata: dict[str, dict[str, str]] = {}
        self._qos_yaml: dict[str, str] = {}
        self._types: dict[str, str] = {}
        self._stream.write(_MAGIC)
        self._write_records([Header(profile='ros2', library='leo_bringup recorder')])

    def _write_records(self, records) -> None:
        from mcap.data_stream import RecordBuilder
        builder = RecordBuilder()
        for record in records:
            record.write(builder)
        self._stream.write(builder.end())

    def add_topic(self, topic: str, type_name: str, offered: Sequence[QosSpec] = ()) -> int:
        """Register a topic (once); returns its channel id."""
        if topic in self._channels:
            return self._channels[topic]
        type_name = full_type_name(type_name)
        return self.add_channel(topic, type_name, message_definition(type_name).encode(),
                                {'offered_qos_profiles': qos_profiles_yaml(offered),
                                 'topic_type_hash': type_hash(type_name)})

    def channel_id(self, topic: str) -> int:
        """The channel id of a registered ``topic``."""
        return self._channels[topic]

    def add_channel(self, topic: str, type_name: str, schema_data: bytes,
                    metadata: dict[str, str], *, schema_encoding: str = 'ros2msg',
                    message_encoding: str = 'cdr') -> int:
        """Register a topic with its schema and channel metadata as given (a copy of another
        bag's, :func:`recover_bag`); once per topic; returns its channel id."""
        from mcap.records import Channel, Schema
        if topic in self._channels:
            return self._channels[topic]
        records = []
        schema_id = self._schemas.get(type_name)
        if schema_id is None:
            schema_id = len(self._schemas) + 1
            schema = Schema(id=schema_id, name=type_name, encoding=schema_encoding,
                            data=bytes(schema_data))
            self._schemas[type_name] = schema_id
            self._schema_records.append(schema)
            records.append(schema)
        channel_id = len(self._channels) + 1
        channel = Channel(id=channel_id, schema_id=schema_id, topic=topic,
                          message_encoding=message_encoding, metadata=dict(metadata))
        self._channel_records.append(channel)
        records.append(channel)
        # Outside any chunk, at once: a reader of a killed writer's file meets every
        # channel before its first message.
        self._write_records(records)
        self._channels[topic] = channel_id
        self._channel_counts[channel_id] = 0
        self.counts[topic] = 0
        self._types[topic] = type_name
        self._qos_yaml[topic] = metadata.get('offered_qos_profiles', '')
        return channel_id

    def set_metadata(self, name: str, values: dict[str, str]) -> None:
        """Record ``values`` (text keys and values) as an MCAP Metadata record ``name``,
        written at :meth:`close` (a later call with the same name replaces it).

        The entries of ``name`` :data:`LEO_METADATA` (``'leo'``: scenario, frame, epoch, time
        scale, force model, software version, ...) also go into the rosbag2 metadata's
        ``custom_data``, which ``ros2 bag info`` and rosbags show. ``'rosbag2'`` is reserved.
        """
        if not isinstance(name, str) or not name or name == ROSBAG2_METADATA:
            raise ValueError(f'metadata name: got {name!r}; allowed: a non-empty text other '
                             f'than {ROSBAG2_METADATA!r}')
        clean = {}
        for key, value in dict(values).items():
            if not isinstance(key, str) or not isinstance(value, str):
                raise ValueError(f'metadata {name}: {key!r}: keys and values must be text, '
                                 f'got {type(key).__name__}: {type(value).__name__}')
            clean[key] = value
        self._metadata[name] = clean

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message of a registered topic."""
        channel_id = self._channels[topic]
        if not self._chunk_parts:
            self._chunk_start = self._chunk_end = log_time_ns
        elif log_time_ns < self._chunk_start:
            self._chunk_start = log_time_ns
        elif log_time_ns > self._chunk_end:
            self._chunk_end = log_time_ns
        index = self._chunk_index.get(channel_id)
        if index is None:
            index = self._chunk_index[channel_id] = []
        index.append(log_time_ns)
        index.append(self._chunk_bytes)
        self._chunk_parts.append(_MESSAGE.pack(
            0x05, _MESSAGE_FIXED + len(data), channel_id, 0, log_time_ns,
            log_time_ns if publish_time_ns is None else publish_time_ns))
        self._chunk_parts.append(data)
        self._chunk_bytes += _MESSAGE.size + len(data)
        self.counts[topic] += 1
        self._channel_counts[channel_id] += 1
        self.message_count += 1
        if self.start_ns is None or log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if self.end_ns is None or log_time_ns > self.end_ns:
            self.end_ns = log_time_ns
        if self._chunk_bytes >= self.chunk_size:
            self._close_chunk()

    def write_batch(self, channel_ids, log_ns, messages: list) -> None:
        """Append serialized messages of registered channels, in order: the same bytes as
        :meth:`write` called for each (publish time = log time), the records built with
        numpy. ``channel_ids`` (:meth:`add_topic`'s) and ``log_ns`` [ns] are arrays, one entry
        per message."""
        import numpy as np
        n = len(messages)
        if n == 0:
            return
        channel_ids = np.asarray(channel_ids, dtype=np.uint16)
        log_ns = np.asarray(log_ns, dtype=np.int64)
        if len(channel_ids) != n or len(log_ns) != n:
            raise ValueError(f'write_batch: {n} messages, {len(channel_ids)} channel ids, '
                             f'{len(log_ns)} log times; allowed: one of each per message')
        sizes = np.fromiter(map(len, messages), dtype=np.int64, count=n) + _MESSAGE.size
        ends = np.cumsum(sizes)          # the batch's bytes up to and including each message
        start = 0
        while start < n:
            before = int(ends[start - 1]) if start else 0
            # As write(): the chunk closes after the message that fills it.
            stop = int(np.searchsorted(ends, before + self.chunk_size - self._chunk_bytes))
            stop = min(max(stop, start) + 1, n)
            self._append_records(channel_ids[start:stop], log_ns[start:stop],
                                 messages[start:stop], sizes[start:stop])
            if self._chunk_bytes >= self.chunk_size:
                self._close_chunk()
            start = stop

    def _append_records(self, channel_ids, log_ns, messages: list, sizes) -> None:
        """Message records of one chunk (write_batch's part of it)."""
        import numpy as np
        m = len(messages)
        records = np.empty(m, dtype=_message_dtype())
        records['opcode'] = 0x05
        records['length'] = _MESSAGE_FIXED + (sizes - _MESSAGE.size)   # as write()
        records['channel'] = channel_ids
        records['sequence'] = 0
        records['log_time'] = log_ns
        records['publish_time'] = log_ns
        heads = records.tobytes()
        size = _MESSAGE.size
        parts: list = [None] * (2 * m)
        parts[0::2] = [heads[i:i + size] for i in range(0, size * m, size)]
        parts[1::2] = messages
        offsets = self._chunk_bytes + np.concatenate(([0], np.cumsum(sizes[:-1])))
        if not self._chunk_parts:
            self._chunk_start, self._chunk_end = int(log_ns[0]), int(log_ns[0])
        self._chunk_start = min(self._chunk_start, int(log_ns.min()))
        self._chunk_end = max(self._chunk_end, int(log_ns.max()))
        self._chunk_parts.extend(parts)
        self._chunk_bytes += int(sizes.sum())
        channels, first, counts = np.unique(channel_ids, return_index=True, return_counts=True)
        in_order = np.argsort(first)     # channels in the order of their first message
        for channel_id, count in zip(channels[in_order].tolist(), counts[in_order].tolist()):
            mine = channel_ids == channel_id
            index = self._chunk_index.get(channel_id)
            if index is None:
                index = self._chunk_index[channel_id] = []
            index.extend(np.column_stack((log_ns[mine], offsets[mine])).ravel().tolist())
            self._channel_counts[channel_id] += count
            self.counts[self._channel_records[channel_id - 1].topic] += count
        self.message_count += m
        low, high = int(log_ns.min()), int(log_ns.max())
        self.start_ns = low if self.start_ns is None else min(self.start_ns, low)
        self.end_ns = high if self.end_ns is None else max(self.end_ns, high)

    def _close_chunk(self) -> None:
        from mcap.data_stream import RecordBuilder
        from mcap.opcode import Opcode
        from mcap.records import Chunk, ChunkIndex
        if not self._chunk_parts:
            return
        data = b''.join(self._chunk_parts)
        compressed = self._compressor.compress(data)
        chunk = Chunk(message_start_time=self._chunk_start, message_end_time=self._chunk_end,
                      uncompressed_size=len(data), uncompressed_crc=zlib.crc32(data),
                      compression='zstd', data=compressed)
        builder = RecordBuilder()
        chunk.write(builder)
        parts = [builder.end()]
        chunk_length = len(parts[0])
        chunk_offset = self._stream.tell()
        offsets = {}
        position = chunk_offset + chunk_length
        for channel_id, flat in self._chunk_index.items():
            # A MessageIndex record packed whole: its (log time, offset) pairs are the flat
            # list itself, as little-endian uint64 (what mcap's MessageIndex.write emits
            # field by field, tested).
            offsets[channel_id] = position
            pairs = _u64_array(flat).tobytes()
            parts.append(_MESSAGE_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + len(pairs),
                                                    channel_id, len(pairs)))
            parts.append(pairs)
            position += _MESSAGE_INDEX_HEAD.size + len(pairs)
        index_length = position - chunk_offset - chunk_length
        self._stream.write(b''.join(parts))
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=self._chunk_start, message_end_time=self._chunk_end,
            chunk_start_offset=chunk_offset, chunk_length=chunk_length,
            message_index_offsets=offsets, message_index_length=index_length,
            compression='zstd', compressed_size=len(compressed),
            uncompressed_size=len(data)))
        self._chunk_parts = []
        self._chunk_bytes = 0
        self._chunk_index = {}

    def rosbag2_metadata(self) -> str:
        """rosbag2's BagMetadata YAML (version 9) of what has been written so far."""
        name = self.path.name
        if name.endswith('.tmp'):     # the runner renames run.mcap.tmp to run.mcap at the end
            name = name[:-len('.tmp')]
        topics = [(topic, self._types[topic], 'cdr', self._qos_yaml[topic],
                   self._channel_records[cid - 1].metadata.get('topic_type_hash', ''),
                   self._channel_counts[cid])
                  for topic, cid in self._channels.items()]
        return rosbag2_metadata_yaml(
            file_name=name, topics=topics, message_count=self.message_count,
            start_ns=self.start_ns, end_ns=self.end_ns,
            custom_data=self._metadata.get(LEO_METADATA, {}))

    def close(self) -> None:
        """Write the last chunk, the summary (statistics, indexes) and the footer; idempotent."""
        if self.closed:
            return
        self.closed = True
        if self._stream.failed is not None:
            # A write failed (a full disk): what is in the file stays as a killed run's
            # would, every finished chunk readable; writing the summary would fail again.
            self._stream.close()
            return
        from mcap.data_stream import RecordBuilder
        from mcap.opcode import Opcode
        from mcap.records import (DataEnd, Footer, Metadata, MetadataIndex, Statistics,
                                  SummaryOffset)
        try:
            self._close_chunk()
            metadata = dict(self._metadata)
            metadata[ROSBAG2_METADATA] = {'serialized_metadata': self.rosbag2_metadata()}
            metadata_indexes = []
            for name, values in metadata.items():
                offset = self._stream.tell()
                self._write_records([Metadata(name=name, metadata=values)])
                metadata_indexes.append(MetadataIndex(
                    offset=offset, length=self._stream.tell() - offset, name=name))
            self._write_records([DataEnd(data_section_crc=0)])
            summary_start = self._stream.tell()
            builder = RecordBuilder()
            groups = []
            for opcode, records in (
                    (Opcode.SCHEMA, self._schema_records),
                    (Opcode.CHANNEL, self._channel_records),
                    (Opcode.STATISTICS, [Statistics(
                        message_count=self.message_count,
                        schema_count=len(self._schema_records),
                        channel_count=len(self._channel_records), attachment_count=0,
                        metadata_count=len(metadata_indexes),
                        chunk_count=len(self._chunk_indexes),
                        message_start_time=self.start_ns or 0,
                        message_end_time=self.end_ns or 0,
                        channel_message_counts=dict(self._channel_counts))]),
                    (Opcode.METADATA_INDEX, metadata_indexes),
                    (Opcode.CHUNK_INDEX, self._chunk_indexes)):
                if not records:
                    continue
                group_start = builder.count
                for record in records:
                    record.write(builder)
                groups.append(SummaryOffset(group_opcode=opcode,
                                            group_start=summary_start + group_start,
                                            group_length=builder.count - group_start))
            summary_offset_start = summary_start + builder.count
            for group in groups:
                group.write(builder)
            summary = builder.end()
            # The footer's CRC covers the summary and the footer's own leading fields.
            crc = zlib.crc32(struct.pack('<BQQQ', Opcode.FOOTER, 20, summary_start,
                                         summary_offset_start), zlib.crc32(summary))
            self._stream.write(summary)
            self._write_records([Footer(summary_start=summary_start,
                                        summary_offset_start=summary_offset_start,
                                        summary_crc=crc)])
            self._stream.write(_MAGIC)
            self._stream.fsync()
        finally:
            self._stream.close()


# --- reading ------------------------------------------------------------------------------

@dataclass
class TopicInfo:
    """One topic of a bag."""

    name: str
    type: str
    message_count: int
    offered_qos_profiles: str = ''
    topic_type_hash: str = ''


@dataclass
class BagInfo:
    """What ``leo bag info`` shows."""

    path: str
    size_bytes: int
    profile: str
    topics: list[TopicInfo]
    message_count: int
    start_ns: int | None
    end_ns: int | None
    complete: bool = True
    chunk_count: int = 0
    compression: list[str] = field(default_factory=list)
    #: Where and why an incomplete bag's readable part ends (:attr:`BagScan.damage`).
    damage: str | None = None

    @property
    def duration_s(self) -> float:
        if self.start_ns is None or self.end_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) / 1e9

    def as_dict(self) -> dict:
        from leo_dynamics.timescales import format_utc
        import datetime as _dt

        def utc(ns):
            if ns is None:
                return None
            base = _dt.datetime(1970, 1, 1, tzinfo=_dt.timezone.utc)
            return format_utc(base + _dt.timedelta(microseconds=ns // 1000))

        return {
            'path': self.path, 'size_bytes': self.size_bytes, 'profile': self.profile,
            'complete': self.complete, 'damage': self.damage,
            'message_count': self.message_count,
            'chunk_count': self.chunk_count, 'compression': self.compression,
            'start_ns': self.start_ns, 'end_ns': self.end_ns,
            'start_utc': utc(self.start_ns), 'end_utc': utc(self.end_ns),
            'duration_s': self.duration_s,
            'topics': [{'name': t.name, 'type': t.type, 'message_count': t.message_count}
                       for t in self.topics],
        }


def _check_bag_path(path) -> Path:
    path = Path(path)
    if path.is_dir():
        # A run directory; one whose writer was killed holds only the ``.mcap.tmp``.
        candidates = sorted(path.glob('*.mcap')) or sorted(path.glob('*.mcap.tmp'))
        if len(candidates) != 1:
            raise InputError('bag', f'{path} is a directory with {len(candidates)} .mcap files; '
                                    f'give the file')
        path = candidates[0]
    if not path.is_file():
        raise InputError('bag', f'no such file {str(path)!r}')
    try:
        with open(path, 'rb') as f:
            magic = f.read(8)
    except OSError as err:
        raise InputError('bag', f'cannot read {str(path)!r}: {err.strerror or err}') from None
    if not magic:
        raise InputError('bag', f'{path} is empty (0 bytes); allowed: an MCAP file')
    if magic != b'\x89MCAP0\r\n':
        raise InputError('bag', f'{path} is not an MCAP file')
    return path


#: What a bag must be for the readers that decode it (``leo bag play``, ``leo report``,
#: ``--replay``): rosbag2's MCAP profile with CDR messages.
ROS2_PROFILE = 'ros2'


def check_ros2_bag(info: 'BagInfo', path) -> None:
    """:class:`InputError` unless the bag is rosbag2's profile (``ros2``, CDR messages)."""
    if info.profile != ROS2_PROFILE:
        raise InputError('bag', f'{path} has MCAP profile {info.profile!r}; allowed: '
                                f'{ROS2_PROFILE!r} (a rosbag2 / leo sim bag of CDR messages)')
    bad = sorted(t.name for t in info.topics if not t.type or t.type.count('/') != 2)
    if bad:
        raise InputError('bag', f'{path}: topic {bad[0]} has no ROS 2 message type; allowed: '
                                f'a rosbag2 / leo sim bag')


def bag_info(path) -> BagInfo:
    """Topics, types, counts and time span of a bag (from its summary, or by reading every
    message of a bag without one: its writer was killed, or it is truncated)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    path = _check_bag_path(path)
    with open(path, 'rb') as f:
        reader = make_reader(f)
        try:
            header = reader.get_header()
        except (McapError, EOFError, struct.error, ValueError, UnicodeDecodeError):
            raise InputError('bag', f'{path} is truncated before the end of its MCAP header '
                                    f'(nothing to read)') from None
        try:
            summary = reader.get_summary()
        except Exception:  # noqa: BLE001 - any unreadable summary: read the data section
            summary = None     # truncated: no footer, no summary (or garbage where it was)
        if summary is not None and summary.statistics is not None:
            stats = summary.statistics
            topics = []
            for cid, ch in sorted(summary.channels.items()):
                schema = summary.schemas.get(ch.schema_id)
                topics.append(TopicInfo(ch.topic, schema.name if schema else '',
                                        stats.channel_message_counts.get(cid, 0),
                                        ch.metadata.get('offered_qos_profiles', ''),
                                        ch.metadata.get('topic_type_hash', '')))
            empty = stats.message_count == 0
            return BagInfo(str(path), path.stat().st_size, header.profile, topics,
                           stats.message_count,
                           None if empty else stats.message_start_time,
                           None if empty else stats.message_end_time,
                           complete=True, chunk_count=stats.chunk_count,
                           compression=sorted({c.compression for c in
                                               summary.chunk_indexes}))
    return _scan_info(path)


def _scan_info(path: Path) -> BagInfo:
    scan = scan_bag(path)
    counts: dict[int, int] = {}
    start = end = None
    total = 0
    for _schema, channel, message in _ordered_messages(scan, None, None, None):
        counts[channel.id] = counts.get(channel.id, 0) + 1
        total += 1
        t = message.log_time
        start = t if start is None else min(start, t)
        end = t if end is None else max(end, t)
    topics = []
    for cid in sorted(scan.channels):
        channel = scan.channels[cid]
        schema = scan.schemas.get(channel.schema_id)
        topics.append(TopicInfo(channel.topic, schema.name if schema else '',
                                counts.get(cid, 0),
                                channel.metadata.get('offered_qos_profiles', ''),
                                channel.metadata.get('topic_type_hash', '')))
    return BagInfo(str(path), path.stat().st_size, scan.profile, topics, total, start, end,
                   complete=False, chunk_count=len(scan.chunks),
                   compression=sorted({c.compression for c in scan.chunks}),
                   damage=scan.damage)


# --- walking the records ------------------------------------------------------------------

_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_METADATA, _OP_DATA_END = 0x0C, 0x0F
_RECORD_NAMES = {1: 'header', 2: 'footer', 3: 'schema', 4: 'channel', 5: 'message',
                 6: 'chunk', 7: 'message index', 8: 'chunk index', 9: 'attachment',
                 0x0A: 'attachment index', 0x0B: 'statistics', 0x0C: 'metadata',
                 0x0D: 'metadata index', 0x0E: 'summary offset', 0x0F: 'data end'}
_RECORD = struct.Struct('<BQ')
#: Message record body before the data: channel id, sequence, log time, publish time.
_MESSAGE_BODY = struct.Struct('<HIQQ')
#: Chunk record body before the compression name: start, end, uncompressed size and CRC.
_CHUNK_HEAD = struct.Struct('<QQQI')


@dataclass
class ChunkRef:
    """Where one chunk's compressed records lie in the file (the chunk's own header)."""

    offset: int                # the chunk record's first byte
    start_ns: int              # message_start_time
    end_ns: int                # message_end_time
    records_offset: int        # the compressed records' first byte
    records_length: int        # bytes of them in the file (fewer than declared if cut)
    compression: str           # '' | 'zstd' | 'lz4'
    uncompressed_size: int
    uncompressed_crc: int      # 0: not computed by the writer
    cut: bool = False          # the file ends inside this chunk


@dataclass
class BagScan:
    """One walk over a bag's data section (:func:`scan_bag`): what it holds and where the
    readable part ends."""

    path: Path
    profile: str
    schemas: dict
    channels: dict
    chunks: list[ChunkRef]
    #: Messages outside any chunk (an unchunked writer): (file offset, mcap Message).
    loose: list
    #: Metadata records: name -> {key: value}.
    metadata: dict[str, dict[str, str]]
    #: The data section ended with its DataEnd record (a closed writer's file).
    finished: bool
    #: Where and why the readable part ends early (None when finished).
    damage: str | None


def _read_record_body(cls, body: bytes):
    from mcap.data_stream import ReadDataStream
    import io
    return cls.read(ReadDataStream(io.BytesIO(body)))


def scan_bag(path) -> BagScan:
    """Walk the records of a bag's data section, reading chunks' headers only.

    Stops at the DataEnd record, or where the file stops being MCAP: its end (a killed
    writer's file), a record cut by the end of the file (a truncated file; a cut chunk is
    kept, :attr:`ChunkRef.cut`, so that its complete messages can be read), or a record that
    cannot be one. Raises :class:`InputError` (``bag``) for a file that is not MCAP or ends
    before its header is complete.
    """
    from mcap.records import Channel, Header, Metadata, Schema
    path = _check_bag_path(path)
    schemas: dict = {}
    channels: dict = {}
    chunks: list[ChunkRef] = []
    loose: list = []
    metadata: dict[str, dict[str, str]] = {}
    profile = None
    finished = False
    damage = None
    with open(path, 'rb') as f:
        size = os.fstat(f.fileno()).st_size
        pos = len(_MAGIC)
        while True:
            if pos + _RECORD.size > size:
                if profile is None:
                    break
                where = ('ends' if pos == size else f'ends inside a record header at byte '
                                                     f'{pos}')
                damage = (f'{where} without the data end record (its writer was killed or '
                          f'the file is truncated)')
                break
            f.seek(pos)
            opcode, length = _RECORD.unpack(f.read(_RECORD.size))
            body_at = pos + _RECORD.size
            end = body_at + length
            name = _RECORD_NAMES.get(opcode, f'opcode {opcode:#04x}')
            if profile is None and opcode != _OP_HEADER:
                raise InputError('bag', f'{path}: the first record is a {name}, not the MCAP '
                                        f'header; allowed: an MCAP file')
            if opcode == 0 or (opcode == _OP_CHUNK and length < _CHUNK_HEAD.size + 12):
                damage = f'has an invalid {name} record at byte {pos}'
                break
            if opcode == _OP_CHUNK:
                head = f.read(_CHUNK_HEAD.size + 4)
                if len(head) < _CHUNK_HEAD.size + 4:
                    damage = f'is cut inside the header of the chunk at byte {pos}'
                    break
                t0, t1, usize, crc = _CHUNK_HEAD.unpack_from(head)
                (name_len,) = struct.unpack_from('<I', head, _CHUNK_HEAD.size)
                tail = f.read(name_len + 8)
                if name_len > 16 or len(tail) < name_len + 8:
                    damage = (f'is cut inside the header of the chunk at byte {pos}'
                              if len(tail) < name_len + 8 else
                              f'has an invalid chunk record at byte {pos}')
                    break
                compression = tail[:name_len].decode(errors='replace')
                (declared,) = struct.unpack_from('<Q', tail, name_len)
                records_at = body_at + _CHUNK_HEAD.size + 4 + name_len + 8
                available = max(0, min(declared, size - records_at))
                cut = end > size or records_at + declared > size
                chunks.append(ChunkRef(pos, t0, t1, records_at, available, compression, usize,
                                       crc, cut))
                if cut:
                    damage = (f'is cut inside the chunk at byte {pos} (its complete messages '
                              f'are read)')
                    break
                pos = end
                continue
            if end > size:
                damage = f'is cut inside the {name} record at byte {pos}'
                break
            if opcode == _OP_DATA_END:
                finished = True
                break
            if opcode == _OP_FOOTER:
                break
            if opcode in (_OP_HEADER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_METADATA):
                body = f.read(length)
                try:
                    if opcode == _OP_HEADER:
                        profile = _read_record_body(Header, body).profile
                    elif opcode == _OP_SCHEMA:
                        record = _read_record_body(Schema, body)
                        schemas[record.id] = record
                    elif opcode == _OP_CHANNEL:
                        record = _read_record_body(Channel, body)
                        channels[record.id] = record
                    elif opcode == _OP_METADATA:
                        record = _read_record_body(Metadata, body)
                        metadata[record.name] = dict(record.metadata)
                    else:
                        loose.append((pos, _message(body, 0, len(body))))
                except (struct.error, ValueError, UnicodeDecodeError, EOFError):
                    if profile is None:
                        break
                    damage = f'has an unreadable {name} record at byte {pos}'
                    break
            pos = end
    if profile is None:
        raise InputError('bag', f'{path} is truncated before the end of its MCAP header '
                                f'(nothing to read)')
    return BagScan(path, profile, schemas, channels, chunks, loose, metadata, finished,
                   damage)


def _message(data, start: int, end: int):
    from mcap.records import Message
    cid, seq, log, pub = _MESSAGE_BODY.unpack_from(data, start)
    return Message(channel_id=cid, sequence=seq, log_time=log, publish_time=pub,
                   data=bytes(data[start + _MESSAGE_BODY.size:end]))


class _DamagedChunk(Exception):
    pass


def _chunk_data(f, ref: ChunkRef) -> bytes:
    """The uncompressed records of a chunk; of a cut one, as much as its bytes give."""
    if ref.uncompressed_size > 1 << 32:     # no writer makes a 4 GiB chunk: a damaged header
        raise _DamagedChunk(f'declares {ref.uncompressed_size} bytes')
    f.seek(ref.records_offset)
    raw = f.read(ref.records_length)
    try:
        if ref.compression == '':
            data = raw
        elif ref.compression == 'zstd':
            import zstandard
            if ref.cut:      # a cut frame: the bytes its complete blocks decode to
                data = zstandard.ZstdDecompressor().decompressobj().decompress(raw)
            else:
                data = zstandard.ZstdDecompressor().decompress(
                    raw, max_output_size=max(ref.uncompressed_size, 1))
        elif ref.compression == 'lz4':
            import lz4.frame
            data = lz4.frame.decompress(raw)
        else:
            raise _DamagedChunk(f'unknown compression {ref.compression!r}')
    except _DamagedChunk:
        raise
    except Exception as err:     # zstandard.ZstdError, lz4's RuntimeError: a damaged frame
        if ref.cut:
            return b''
        raise _DamagedChunk(f'cannot be decompressed ({err})') from None
    if not ref.cut and ref.uncompressed_crc and zlib.crc32(data) != ref.uncompressed_crc:
        raise _DamagedChunk('fails its CRC check')
    return data


def _chunk_messages(f, ref: ChunkRef, scan: BagScan, keep) -> list:
    """(log_time, chunk offset, index, Message) of a chunk's complete messages that
    ``keep(channel_id)``; schema and channel records inside it are registered in ``scan``."""
    from mcap.records import Channel, Schema
    data = _chunk_data(f, ref)
    out = []
    pos, n, index = 0, len(data), 0
    unpack = _RECORD.unpack_from
    while pos + _RECORD.size <= n:
        opcode, length = unpack(data, pos)
        body = pos + _RECORD.size
        end = body + length
        if end > n:
            break            # the cut tail of a cut chunk
        if opcode == _OP_MESSAGE:
            (cid,) = struct.unpack_from('<H', data, body)
            if keep(cid):
                message = _message(data, body, end)
                out.append((message.log_time, ref.offset, index, message))
            index += 1
        elif opcode == _OP_SCHEMA:
            record = _read_record_body(Schema, data[body:end])
            scan.schemas.setdefault(record.id, record)
        elif opcode == _OP_CHANNEL:
            record = _read_record_body(Channel, data[body:end])
            scan.channels.setdefault(record.id, record)
        pos = end
    return out


def _ordered_messages(scan: BagScan, topics, start_ns, on_warning) -> Iterator:
    """(schema, channel, message) in log-time order, ties in file order.

    A k-way merge of the chunks (mcap's own reader does the same): chunks are opened in
    order of their start time, each as soon as it may hold the next message due, and a
    chunk is dropped once its messages are out, so memory holds the chunks whose time ranges
    overlap the current time (one, when the writer wrote in time order: then its messages go
    straight out without the heap). Ties across chunks go by chunk offset, within one by
    position: file order.
    """
    import heapq
    wanted = None if topics is None else set(topics)
    channels = scan.channels

    def keep(cid: int) -> bool:
        if wanted is None:
            return True
        channel = channels.get(cid)
        return channel is not None and channel.topic in wanted

    refs = sorted(scan.chunks, key=lambda r: (r.start_ns, r.offset))
    if start_ns is not None:
        refs = [r for r in refs if r.end_ns >= start_ns]
    heap: list = []     # (log time, chunk offset, index, position, items) per open chunk

    def open_chunk(f, ref) -> None:
        try:
            items = _chunk_messages(f, ref, scan, keep)
        except (_DamagedChunk, struct.error, ValueError, UnicodeDecodeError) as err:
            if on_warning is not None:
                on_warning(f'{scan.path}: the chunk at byte {ref.offset} '
                           f'{err if isinstance(err, _DamagedChunk) else "is damaged"}; its '
                           f'messages are skipped')
            return
        push(items, ref.offset)

    def push(items, offset) -> None:
        if start_ns is not None:
            items = [item for item in items if item[0] >= start_ns]
        if not items:
            return
        if any(items[k][0] > items[k + 1][0] for k in range(len(items) - 1)):
            items.sort(key=lambda item: item[:3])
        heapq.heappush(heap, (items[0][0], offset, items[0][2], 0, items))

    def out(item):
        message = item[3]
        channel = channels.get(message.channel_id)
        if channel is None:
            return None      # a message before its channel: not a valid MCAP message
        return scan.schemas.get(channel.schema_id), channel, message

    loose = [(m.log_time, offset, 0, m) for offset, m in scan.loose if keep(m.channel_id)]
    with open(scan.path, 'rb') as f:
        if loose:   # an unchunked writer's messages: one more source, by file offset
            push(loose, loose[0][1])
        i = 0
        while heap or i < len(refs):
            if i < len(refs) and (not heap or refs[i].start_ns <= heap[0][0]):
                open_chunk(f, refs[i])
                i += 1
                continue
            _log, offset, _index, pos, items = heap[0]
            if len(heap) == 1:
                # The one open chunk: out with every message before the next chunk starts.
                limit = refs[i].start_ns if i < len(refs) else None
                n = len(items)
                while pos < n and (limit is None or items[pos][0] < limit):
                    row = out(items[pos])
                    if row is not None:
                        yield row
                    pos += 1
            else:
                row = out(items[pos])
                if row is not None:
                    yield row
                pos += 1
            if pos == len(items):
                heapq.heappop(heap)
            else:
                heapq.heapreplace(heap, (items[pos][0], offset, items[pos][2], pos, items))


def iter_bag(path, topics: Sequence[str] | None = None, *, start_ns: int | None = None,
             on_warning=None, warn_incomplete: bool = True) -> Iterator:
    """(schema, channel, message) of a bag in log-time order, ties in file order, streamed.

    The one reading function of ``bag info``, ``bag play``, ``report`` and ``--replay``:
    a complete bag, a killed writer's file (no summary) and a truncated file (its last chunk
    cut) are read alike, up to the damage, with every complete message of a cut chunk.
    Memory holds one chunk (or a group of chunks whose time ranges overlap) at a time.

    Parameters
    ----------
    topics : sequence of str, optional
        Only these topics (default: all).
    start_ns : int, optional
        Skip messages logged before this time [ns since the Unix epoch] (their chunks are
        not read).
    on_warning : callable, optional
        ``on_warning(text)``, once, before the first message, when the bag is incomplete
        (where it ends and why; not with ``warn_incomplete=False``, for a caller that has
        said so from :func:`bag_info`), and for each damaged chunk skipped.

    Raises
    ------
    InputError
        ``bag``: missing, empty, not MCAP, or cut before the end of its header.
    """
    scan = scan_bag(path)
    if scan.damage is not None and on_warning is not None and warn_incomplete:
        on_warning(f'{scan.path} {scan.damage}; reading it up to there')
    yield from _ordered_messages(scan, topics, start_ns, on_warning)


def read_messages(path, topics: Sequence[str] | None = None, *,
                  recover: bool = False) -> Iterator:
    """(schema, channel, message) of a bag in log-time order, file order on ties
    (:func:`iter_bag` without warnings).

    ``recover`` is accepted for the callers written when only a recovering read could open
    a killed writer's file; every read now reads such a file (and a truncated one) up to
    the damage.
    """
    del recover
    yield from iter_bag(path, topics)


def read_ros_messages(path, topics: Sequence[str] | None = None):
    """Decoded messages: yields (topic, log_time_ns, ros_message) in log-time order."""
    from mcap_ros2.decoder import DecoderFactory
    factory = DecoderFactory()
    decoders = {}
    for schema, channel, message in read_messages(path, topics):
        decoder = decoders.get(channel.id)
        if decoder is None:
            decoder = decoders[channel.id] = factory.decoder_for('cdr', schema)
        yield channel.topic, message.log_time, decoder(message.data)


# --- recovery -----------------------------------------------------------------------------

@dataclass
class Recovery:
    """What :func:`recover_bag` wrote."""

    source: str
    out: str
    messages: int
    topics: int
    chunks_read: int
    #: Complete messages taken from a chunk cut by the end of the file.
    from_cut_chunk: int
    start_ns: int | None
    end_ns: int | None
    #: Where the source stopped being readable (None: it was a complete bag).
    damage: str | None


def recover_bag(source, out, *, chunk_size: int = 1024 * 1024) -> Recovery:
    """Rewrite what a killed or truncated run left into a valid, indexed ``ros2``-profile bag.

    Every complete message of ``source`` (:func:`iter_bag`: every finished chunk and the
    complete messages of a cut one) is written to ``out`` in log-time order, ties in file
    order, with the source's schemas, channel metadata (QoS, type hash), publish times and
    metadata records; ``out`` gets a summary, chunk and message indexes and the ``rosbag2``
    metadata record. It is written as ``out.tmp`` and renamed when complete.

    Raises
    ------
    InputError
        ``bag`` (the source cannot be read, or is not a ``ros2``-profile bag), ``out``
        (exists, is the source, or its directory does not exist).
    """
    scan = scan_bag(source)
    if scan.profile != ROS2_PROFILE:
        raise InputError('bag', f'{scan.path} has MCAP profile {scan.profile!r}; allowed: '
                                f'{ROS2_PROFILE!r} (a rosbag2 / leo sim bag of CDR messages)')
    out = Path(out)
    if out.exists():
        what = 'the bag itself' if out.resolve() == scan.path.resolve() else 'an existing file'
        raise InputError('out', f'{out} is {what}; allowed: a new file name')
    if not out.parent.is_dir():
        raise InputError('out', f'{out.parent} is not a directory; allowed: a file in an '
                                f'existing directory')
    tmp = out.with_name(out.name + '.tmp')
    writer = BagWriter(tmp, chunk_size=chunk_size)
    registered: dict[int, str] = {}

    def register(channel, schema) -> str:
        topic = channel.topic
        writer.add_channel(topic, schema.name if schema else '',
                           schema.data if schema else b'', dict(channel.metadata),
                           schema_encoding=schema.encoding if schema else 'ros2msg',
                           message_encoding=channel.message_encoding)
        registered[channel.id] = topic
        return topic

    from_cut = 0
    with open(scan.path, 'rb') as f:
        for ref in scan.chunks:
            if ref.cut:
                from_cut += len(_chunk_messages(f, ref, scan, lambda cid: True))
    try:
        for cid in sorted(scan.channels):
            channel = scan.channels[cid]
            register(channel, scan.schemas.get(channel.schema_id))
        for name, values in scan.metadata.items():
            if name != ROSBAG2_METADATA:
                writer.set_metadata(name, values)
        for schema, channel, message in _ordered_messages(scan, None, None, None):
            topic = registered.get(channel.id) or register(channel, schema)
            writer.write(topic, message.data, message.log_time, message.publish_time)
        writer.close()
    except BaseException:
        writer.close()
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, out)
    return Recovery(str(scan.path), str(out), writer.message_count, len(registered),
                    len(scan.chunks), from_cut, writer.start_ns, writer.end_ns, scan.damage)
