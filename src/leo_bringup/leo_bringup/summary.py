"""``summary.json`` of a run (DESIGN.md): what was run, the burns, the science, the cost.

Keys: ``scenario``, ``controller``, ``days``, ``epoch``, ``frame`` (the frame and time scale
of every vector and epoch in the run: ``{"name": "TOD", "ros_frame_id": "eci",
"description", "time_scale": "UTC", "epoch_utc"}``, :func:`leo_dynamics.frames.frame_block`),
``status`` (``finished``,
``failed``, ``interrupted``), ``error``, ``bag``, ``spacecraft`` (per maneuverable spacecraft
``dv_total_m_s``, ``dv_per_day_m_s``, ``burns`` and the list ``maneuvers``), ``rejections``,
``science`` (the science processor's summary, empty when no science node ran), ``wall_s``,
``sim_s``, ``messages`` (messages in the bag) and ``message_counts`` per topic; and, from
the bag (:func:`add_bag_analysis`), ``geometry`` (how well each companion holds its designed
geometry, :mod:`leo_dynamics.formation_metrics`) and per companion in ``science`` the spread
``theta_in_band_std_deg`` of the in-band view zenith.
"""

from __future__ import annotations

import json
import math
import os
import struct
from array import array
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from leo_dynamics.frames import frame_block
from leo_dynamics.timescales import EpochClock, format_utc, parse_utc


def spacecraft_block(maneuverable: Iterable[str], applied: Iterable[tuple], days: float,
                     clock: EpochClock) -> dict:
    """Per-spacecraft burn totals from ``(sc, epoch_s, dv_eci, ...)`` records."""
    out = {sc: {'dv_total_m_s': 0.0, 'dv_per_day_m_s': 0.0, 'burns': 0, 'maneuvers': []}
           for sc in maneuverable}
    for record in applied:
        sc, epoch_s, dv_eci = record[0], float(record[1]), np.asarray(record[2], float)
        entry = out.setdefault(sc, {'dv_total_m_s': 0.0, 'dv_per_day_m_s': 0.0, 'burns': 0,
                                    'maneuvers': []})
        magnitude = float(np.linalg.norm(dv_eci))
        entry['dv_total_m_s'] += magnitude
        entry['burns'] += 1
        burn = {'epoch_s': epoch_s, 'epoch_utc': format_utc(clock.utc(epoch_s)),
                'dv_eci_m_s': [float(x) for x in dv_eci], 'dv_m_s': magnitude}
        if len(record) > 5 and record[5] is not None:
            # RTN at the burn, from the state just before it (after minus the impulse).
            from leo_dynamics.frames import eci_to_rtn
            after = np.asarray(record[5], float)
            burn['dv_rtn_m_s'] = [float(x) for x in
                                  eci_to_rtn(dv_eci, after[:3], after[3:] - dv_eci)]
        entry['maneuvers'].append(burn)
    for entry in out.values():
        entry['dv_per_day_m_s'] = entry['dv_total_m_s'] / days if days > 0 else 0.0
    return out


def rejections_block(rejected: Iterable[tuple]) -> list[dict]:
    """``(sc, epoch_s, dv, frame, reason)`` records as JSON."""
    return [{'sc': sc, 'epoch_s': float(epoch) if math.isfinite(epoch) else None,
             'dv_m_s': [float(x) if math.isfinite(x) else None for x in dv], 'frame': frame,
             'reason': reason} for sc, epoch, dv, frame, reason in rejected]


def build_summary(*, scenario, days: float, status: str, error: str | None, bag_path,
                  applied, rejected, science: Mapping, wall_s: float, sim_s: float,
                  message_counts: Mapping[str, int], domain_id: int, processes: bool,
                  controller_report: Mapping | None = None) -> dict:
    """The whole document (``controller_report``: the controller's own account of its plan)."""
    clock = EpochClock(scenario.epoch)
    out = {
        'scenario': scenario.name,
        'scenario_file': scenario.source,
        'controller': scenario.controller,
        'days': days,
        'epoch': scenario.epoch,
        'frame': frame_block(format_utc(parse_utc(scenario.epoch))),
        'status': status,
        'error': error,
        'bag': str(bag_path),
        'spacecraft': spacecraft_block(scenario.maneuverable, applied, days, clock),
        'rejections': rejections_block(rejected),
        'science': dict(science),
        'wall_s': wall_s,
        'sim_s': sim_s,
        'messages': int(sum(message_counts.values())),
        'message_counts': dict(sorted(message_counts.items())),
        'ros_domain_id': domain_id,
        'processes': processes,
    }
    if scenario.released:
        out['deployment'] = deployment_block(scenario, applied, controller_report or {})
        out['formation_initialized_s'] = out['deployment']['formation_initialized_s']
        for sc, entry in out['deployment']['spacecraft'].items():
            out['spacecraft'].setdefault(sc, {})['join_error_m'] = entry['join_error_m']
    return out


def deployment_block(scenario, applied: Iterable[tuple], plan: Mapping) -> dict:
    """How each released spacecraft joined its designed orbit (the paper's Sec. 5).

    ``join_error_m`` is the distance between the spacecraft just after its second burn and
    its designed state at that time (the designed state at the epoch flown there under the
    run's force model); ``formation_initialized_s`` is when the last one joined (the paper's
    "initialized"), ``None`` while any has not. ``plan`` holds the controller's per-spacecraft
    plan (the search's figures: two-body join error, plane-change yardstick, ...).
    """
    from leo_dynamics.propagation import DEFAULT_RTOL, propagate
    force = scenario.force_model
    by_sc: dict[str, list] = {}
    for record in applied:
        by_sc.setdefault(record[0], []).append(record)
    out = {}
    for spec in scenario.spacecraft:
        if spec.release is None:
            continue
        burns = sorted(by_sc.get(spec.name, []), key=lambda r: float(r[1]))
        entry = {'parking': spec.release[0], 'release_offset_s': spec.release[1],
                 'join_s': None, 'join_error_m': None, 'join_velocity_error_m_s': None,
                 'plan': dict(plan.get(spec.name, {}))}
        if len(burns) >= 2 and len(burns[1]) > 5 and burns[1][5] is not None:
            join_s = float(burns[1][1])
            designed = propagate(np.array(spec.target_state), [join_s], force.config(),
                                 rtol=force.rtol or DEFAULT_RTOL,
                                 ballistic_coefficients=None)[0, 0]
            after = np.asarray(burns[1][5], float)
            entry.update(join_s=join_s,
                         join_error_m=float(np.linalg.norm(after[:3] - designed[:3])),
                         join_velocity_error_m_s=float(np.linalg.norm(after[3:]
                                                                      - designed[3:])))
        out[spec.name] = entry
    joined = [e['join_s'] for e in out.values()]
    return {'formation_initialized_s': (max(joined) if joined and None not in joined
                                        else None),
            'spacecraft': out}


def to_jsonable(value):
    """``value`` with numpy types as plain Python ones and NaN/inf as ``None`` (JSON has
    neither)."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        x = float(value)
        return x if math.isfinite(x) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def write_summary(path, summary: Mapping) -> Path:
    """Write atomically (a reader never sees half a file)."""
    path = Path(path)
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_text(json.dumps(to_jsonable(summary), indent=1) + '\n')
    os.replace(tmp, path)
    return path


# --- from the bag: the geometry block and the view-zenith spread ----------------------------

#: Sample spacing the geometry aims at [s] (one state per minute is ~110 per orbit).
GEOMETRY_STEP_S = 60.0
#: Most state samples per spacecraft the geometry reads (longer runs are thinned further),
#: which bounds its memory (~20 MB of states, a few times that in mean-element work).
GEOMETRY_MAX_SAMPLES = 100_000


@dataclass
class RunSeries:
    """What the analysis reads from a bag: thinned states and every view-zenith sample.

    ``t_s`` (K,) [s since the epoch] and ``states`` (K, N, 6) [m, m/s] ``eci`` of ``names``
    at the samples every state topic has; ``angles``: companion -> (t_s (M,), view zenith
    theta (M,) [deg], in band (M,) bool, the ``/science/in_band`` flag in force at the stamp).
    """

    names: tuple
    t_s: np.ndarray
    states: np.ndarray
    angles: dict
    #: name -> the states' mean elements (:class:`leo_dynamics.formation_metrics.MeanGeometry`,
    #: each (K,)), or None where they were not computed.
    means: dict | None = None


def _cdr_stamp(data: bytes) -> tuple[str, int, int]:
    """(struct byte order, header.stamp [ns], offset after header.frame_id) of a CDR message
    that starts with a std_msgs/Header."""
    order = '<' if data[1] == 1 else '>'
    sec, nanosec = struct.unpack_from(order + 'iI', data, 4)
    (length,) = struct.unpack_from(order + 'I', data, 12)
    return order, sec * 1_000_000_000 + nanosec, 16 + length


def _aligned(offset: int, size: int) -> int:
    # CDR aligns relative to the data after the 4-byte encapsulation header.
    return offset + (-(offset - 4)) % size


def odometry_state(data: bytes) -> tuple[int, tuple]:
    """(stamp [ns], (x, y, z, vx, vy, vz)) of a serialized nav_msgs/Odometry, read in place."""
    order, ns, offset = _cdr_stamp(data)
    (length,) = struct.unpack_from(order + 'I', data, _aligned(offset, 4))
    position = _aligned(_aligned(offset, 4) + 4 + length, 8)
    # pose: position (3), orientation (4), covariance (36); then twist.linear (3).
    return ns, (struct.unpack_from(order + '3d', data, position)
                + struct.unpack_from(order + '3d', data, position + 8 * 43))


def vector3_stamped(data: bytes) -> tuple[int, tuple]:
    """(stamp [ns], (x, y, z)) of a serialized geometry_msgs/Vector3Stamped."""
    order, ns, offset = _cdr_stamp(data)
    return ns, struct.unpack_from(order + '3d', data, _aligned(offset, 8))


def joint_state_layout(data: bytes) -> tuple[list, int]:
    """(``name``, byte offset of the ``position`` values) of a serialized
    sensor_msgs/JointState, the science node's named-value record (leo_science.records):
    header, ``name`` (sequence of strings), ``position`` (sequence of float64, one per name).

    Raises
    ------
    ValueError
        ``position`` does not hold one value per name.
    """
    order, _ns, offset = _cdr_stamp(data)
    unpack = struct.Struct(order + 'I').unpack_from
    pos = _aligned(offset, 4)
    (count,) = unpack(data, pos)
    pos += 4
    names = []
    for _ in range(count):
        pos = _aligned(pos, 4)
        (size,) = unpack(data, pos)
        names.append(data[pos + 4:pos + 3 + size].decode())
        pos += 4 + size
    pos = _aligned(pos, 4)
    (values,) = unpack(data, pos)
    if values != count:
        raise ValueError(f'JointState with {count} names and {values} positions')
    return names, _aligned(pos + 4, 8)


class JointStateReader:
    """(stamp [ns], position values) of the JointState records of one topic, read in place:
    the names and the offset of the values are parsed again only when the bytes before the
    values (byte order, frame id, names) differ from the last record's."""

    def __init__(self):
        self.names: list = []
        self._key = None
        self._offset = 0
        self._values = None

    def read(self, data: bytes) -> tuple[int, tuple]:
        offset = self._offset
        if self._key is None or data[1] != self._key[0] or data[12:offset] != self._key[1]:
            self.names, offset = joint_state_layout(data)
            order = '<' if data[1] == 1 else '>'
            self._key, self._offset = (data[1], bytes(data[12:offset])), offset
            self._values = struct.Struct(f'{order}{len(self.names)}d')
        order = '<' if data[1] == 1 else '>'
        sec, nanosec = struct.unpack_from(order + 'iI', data, 4)
        return sec * 1_000_000_000 + nanosec, self._values.unpack_from(data, offset)


def read_run_series(bag_path, scenario, step_s: float = GEOMETRY_STEP_S,
                    max_samples: int = GEOMETRY_MAX_SAMPLES, *, means: bool = True) -> RunSeries:
    """Read a run's bag once into :class:`RunSeries` (:class:`RunSeriesBuilder`): states
    every ``step_s`` (at most ``max_samples``, always the last), each companion's view zenith
    with its in-band flag, and (``means``) the states' mean elements.

    A complete bag is read chunk by chunk through its indexes; an incomplete one
    (``run.mcap.tmp`` of a killed run) message by message.
    """
    from .bag import bag_info
    from .namespaces import bag_namespace
    info = bag_info(bag_path)
    # A namespaced run's topics are under its namespace (leo sim --namespace).
    builder = RunSeriesBuilder(scenario, bag_namespace(bag_path, [t.name for t in info.topics]),
                               step_s=step_s, max_samples=max_samples, means=means)
    if info.complete:
        schemas = _topic_schemas(info.path)
        for records, by_topic in _indexed_chunks(info, builder.topics):
            builder.add_chunk(records, by_topic, schemas)
        return builder.finish()
    pending: dict[str, list] = {}
    for schema, topic, data in _raw_messages(info, builder.topics):
        if topic not in builder.state_topics:
            builder.add_message(schema, topic, data)
            continue
        block = pending.setdefault(topic, [])
        block.append(data)
        if len(block) >= _BLOCK_MESSAGES:
            builder.add_states(topic, *_odometry_rows(block))
            pending[topic] = []
    for topic, block in pending.items():
        if block:
            builder.add_states(topic, *_odometry_rows(block))
    return builder.finish()


#: Kept state samples of a spacecraft whose mean elements are computed together. The builder
#: converts each block as soon as it is full, so a bag read after its run and one followed
#: while it is written (:mod:`leo_bringup.bag_follower`) give the same means, bit for bit
#: (first-order Brouwer iterates a whole block until its worst sample converges).
MEAN_BLOCK_SAMPLES = 4096


class RunSeriesBuilder:
    """:class:`RunSeries` of a run's bag, fed in the bag's file order, a chunk
    (:meth:`add_chunk`) or a few messages (:meth:`add_states`, :meth:`add_message`) at a
    time; :meth:`finish` gives the series.

    States are thinned to every ``step_s`` (at most ``max_samples`` per spacecraft; the run's
    last sample is always kept) and read from the CDR bytes in place; with ``means`` each
    spacecraft's kept states are converted to mean elements
    (:func:`leo_dynamics.formation_metrics.mean_geometry`) in blocks of
    :data:`MEAN_BLOCK_SAMPLES`: as each fills with ``convert_as_read`` (a bag followed while
    it is written), else all at :meth:`finish`. The in-band flags (published on change) are
    carried forward to each angle's stamp.
    """

    def __init__(self, scenario, namespace: str = '', *, step_s: float = GEOMETRY_STEP_S,
                 max_samples: int = GEOMETRY_MAX_SAMPLES, means: bool = True,
                 convert_as_read: bool = False):
        from leo_dynamics.nodes import state_topic
        from leo_dynamics.timescales import EpochClock
        from leo_science.nodes import ANGLES_TOPIC, IN_BAND_TOPIC
        from leo_science.records import VIEW_QUANTITIES
        from .namespaces import in_namespace
        self.names = tuple(scenario.names)
        self._earth = scenario.force_model.earth
        self._epoch_ns = EpochClock(scenario.epoch).epoch_unix_ns
        self._output_ns = int(round(scenario.output_step_s * 1e9))
        n_steps = max(1, math.ceil(scenario.duration_s / scenario.output_step_s - 1e-9))
        self._stride = max(1, math.ceil(step_s / scenario.output_step_s),
                           math.ceil(n_steps / max_samples))
        self.state_topics = {in_namespace(state_topic(sc), namespace): sc for sc in self.names}
        self.angles_topic = in_namespace(ANGLES_TOPIC, namespace)
        self.in_band_topic = in_namespace(IN_BAND_TOPIC, namespace)
        self._zenith = VIEW_QUANTITIES[0][0]                    # '<sc>/view_zenith' [rad]
        self._kept = {sc: (array('q'), array('d')) for sc in self.names}
        self._last: dict = {}
        self._angles = {sc: (array('q'), array('d')) for sc in scenario.maneuverable}
        self._angle_reader = JointStateReader()
        self._zenith_names = None
        self._zenith_columns: dict = {}
        self._flags: list = []
        self._decode_flags = None
        self._means = {sc: [] for sc in self.names} if means else None
        self._converted = dict.fromkeys(self.names, 0)
        self._convert_as_read = convert_as_read

    @property
    def topics(self) -> list[str]:
        """The topics the series is read from."""
        return [*self.state_topics, self.angles_topic, self.in_band_topic]

    def add_states(self, topic: str, stamps: np.ndarray, rows: np.ndarray) -> None:
        """A state topic's next messages: stamps [ns] (n,), (position, velocity) (n, 6)."""
        sc = self.state_topics[topic]
        on_grid = (np.rint((stamps - self._epoch_ns) / self._output_ns).astype(np.int64)
                   % self._stride == 0)
        kept_t, kept_v = self._kept[sc]
        kept_t.extend(stamps[on_grid].tolist())
        kept_v.extend(rows[on_grid].reshape(-1).tolist())
        if not on_grid[-1]:
            self._last[sc] = (int(stamps[-1]), tuple(rows[-1].tolist()))
        else:
            self._last.pop(sc, None)
        if self._convert_as_read:
            self._convert(sc)

    def _convert(self, sc: str | None = None) -> None:
        """Mean elements of the kept samples not converted yet: ``sc``'s full blocks as they
        fill (``convert_as_read``), or at the end every spacecraft's remaining blocks, two
        at a time in threads (:func:`leo_dynamics.formation_metrics.mean_geometries`)."""
        if self._means is None:
            return
        from leo_dynamics.formation_metrics import mean_geometries
        blocks = []
        for name in (self.names if sc is None else (sc,)):
            kept_v = self._kept[name][1]
            total, start = len(kept_v) // 6, self._converted[name]
            while total - start >= (1 if sc is None else MEAN_BLOCK_SAMPLES):
                stop = min(total, start + MEAN_BLOCK_SAMPLES)
                # A copy of the slice: a view would stop the array from growing.
                blocks.append((name, np.frombuffer(kept_v[6 * start:6 * stop]).reshape(-1, 6)))
                start = stop
            self._converted[name] = start
        for (name, _states), mean in zip(blocks, mean_geometries([b for _n, b in blocks],
                                                                 self._earth)):
            self._means[name].append(mean)

    def add_message(self, schema, topic: str, data: bytes) -> None:
        """One ``/science/angles`` or ``/science/in_band`` message (CDR bytes)."""
        if topic == self.angles_topic:
            stamp, values = self._angle_reader.read(data)
            if self._angle_reader.names is not self._zenith_names:
                self._zenith_names = self._angle_reader.names
                self._zenith_columns = {sc: self._zenith_names.index(f'{sc}/{self._zenith}')
                                        for sc in self._angles
                                        if f'{sc}/{self._zenith}' in self._zenith_names}
            for sc, column in self._zenith_columns.items():
                stamps, theta = self._angles[sc]
                stamps.append(stamp)
                theta.append(math.degrees(values[column]))
        elif topic == self.in_band_topic:
            if data[0] == 0 and data[1] == 1:       # little-endian CDR: read in place
                from .report import decode_diagnostic_levels
                stamp, levels = decode_diagnostic_levels(data)
                self._flags.append((stamp, {hw: level == 0 for hw, level in levels}))
                return
            if self._decode_flags is None:
                from mcap_ros2.decoder import DecoderFactory
                self._decode_flags = DecoderFactory().decoder_for('cdr', schema)
            msg = self._decode_flags(data)
            self._flags.append((msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
                                {s.hardware_id: s.level == 0 for s in msg.status}))

    def add_chunk(self, records: bytes, by_topic: Mapping[str, np.ndarray],
                  schemas: Mapping | None = None) -> None:
        """One chunk's decompressed ``records`` with {topic: offsets of its Message records
        (file order)}; ``schemas`` (topic -> mcap Schema) decodes an in-band message.

        The states of every spacecraft are decoded together (:func:`chunk_odometry`), the
        angles as columns where the chunk's records share one layout
        (:func:`leo_bringup.report.decode_joint_state`), the rest one message at a time:
        the same values as :meth:`add_message` gives, bit for bit (tested).
        """
        from .report import message_data
        states = [(topic, offsets) for topic, offsets in by_topic.items()
                  if topic in self.state_topics and len(offsets)]
        if states:
            stamps, rows = chunk_odometry(records, np.concatenate([o for _t, o in states]))
            start = 0
            for topic, offsets in states:
                stop = start + len(offsets)
                self.add_states(topic, stamps[start:stop], rows[start:stop])
                start = stop
        offsets = by_topic.get(self.angles_topic)
        if offsets is not None and len(offsets) and not self._add_angle_columns(records,
                                                                               offsets):
            schema = (schemas or {}).get(self.angles_topic)
            for offset in offsets.tolist():
                self.add_message(schema, self.angles_topic, message_data(records, offset))
        offsets = by_topic.get(self.in_band_topic)
        if offsets is not None:
            schema = (schemas or {}).get(self.in_band_topic)
            for offset in offsets.tolist():
                self.add_message(schema, self.in_band_topic, message_data(records, offset))

    def _add_angle_columns(self, records: bytes, offsets: np.ndarray) -> bool:
        """The ``/science/angles`` records at ``offsets`` read as columns (little-endian CDR,
        one frame id and one list of names); False (nothing added) where they are not."""
        from .report import _little_endian_cdr, decode_joint_state
        buffer = np.frombuffer(records, dtype=np.uint8)
        offsets = offsets.astype(np.int64)
        if not _little_endian_cdr(buffer, offsets):
            return False
        decoded = decode_joint_state(buffer, offsets)
        if decoded is None:
            return False
        stamps, names, values = decoded
        for sc in self._angles:
            name = f'{sc}/{self._zenith}'
            if name in names:
                t, theta = self._angles[sc]
                t.extend(stamps.tolist())
                theta.extend(np.degrees(values[:, names.index(name)]).tolist())
        return True

    def finish(self) -> RunSeries:
        """The series of everything added (call once)."""
        names = self.names
        for sc, (ns, row) in self._last.items():      # the run's last sample, off the grid
            kept_t, kept_v = self._kept[sc]
            if not kept_t or ns > kept_t[-1]:
                kept_t.append(ns)
                kept_v.extend(row)
        self._convert()
        series = {}
        for sc, (t, v) in self._kept.items():
            t = np.frombuffer(t, dtype=np.int64)
            order = np.argsort(t, kind='stable')
            series[sc] = (t[order], np.frombuffer(v).reshape(-1, 6)[order], order)
        common = _distinct(series[names[0]][0])
        for t, _v, _order in series.values():
            # The samples every spacecraft has (sorted, distinct: intersect1d needs no sort).
            common = np.intersect1d(common, _distinct(t), assume_unique=True)
        states = np.zeros((common.size, len(names), 6))
        means = {} if self._means is not None else None
        for k, sc in enumerate(names):
            t, v, order = series[sc]
            at = np.searchsorted(t, common)
            states[:, k] = v[at]
            if means is not None:
                means[sc] = _joined_means(self._means[sc], order[at])
        flags = sorted(self._flags, key=lambda f: f[0])
        flag_t = np.array([f[0] for f in flags], dtype=np.int64)
        out_angles = {}
        for sc, (stamps, theta) in self._angles.items():
            t, values = _sorted(np.frombuffer(stamps, dtype=np.int64), np.frombuffer(theta))
            ok = np.array([f[1].get(sc, False) for f in flags], dtype=bool)
            index = np.searchsorted(flag_t, t, side='right') - 1
            in_band = np.where(index >= 0, ok[np.clip(index, 0, None)], False) if ok.size \
                else np.zeros(t.shape, dtype=bool)
            out_angles[sc] = ((t - self._epoch_ns) / 1e9, values, in_band)
        return RunSeries(names=names, t_s=(common - self._epoch_ns) / 1e9, states=states,
                         angles=out_angles, means=means)


def chunk_odometry(records: bytes, offsets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(stamps [ns] (n,), (pose.position, twist.linear) (n, 6) [m, m/s]) of the
    nav_msgs/Odometry Message records at ``offsets`` of a chunk's decompressed ``records``:
    little-endian CDR as columns in place (:func:`leo_bringup.report.decode_odometry`; no
    Python per message), a big-endian writer's one by one."""
    from .report import _little_endian_cdr, decode_odometry, message_data
    buffer = np.frombuffer(records, dtype=np.uint8)
    offsets = offsets.astype(np.int64)
    if _little_endian_cdr(buffer, offsets):
        return decode_odometry(buffer, offsets)
    return _odometry_rows([message_data(records, offset) for offset in offsets.tolist()])


def _joined_means(blocks: list, index: np.ndarray):
    """The blocks' mean elements (in kept order) joined, at ``index``."""
    from leo_dynamics.formation_metrics import MeanGeometry
    fields = ('a', 'e', 'inc', 'raan', 'argp')
    if not blocks:
        return MeanGeometry(*(np.zeros(0) for _ in fields))
    return MeanGeometry(*(np.concatenate([getattr(b, f) for b in blocks])[index]
                          for f in fields))


def _raw_messages(info, topics):
    """(schema, topic, CDR bytes) of ``topics`` in file order.

    A complete bag is read chunk by chunk through its chunk and message indexes, taking only
    these topics' records (the ``mcap`` package's log-time-ordered reader spends ~50 us a
    message on ordering and record objects, and a walk visits every record); an incomplete one
    (``run.mcap.tmp`` of a killed run) goes through :func:`leo_bringup.bag.read_messages`.
    """
    from .bag import read_messages
    if not info.complete:
        for schema, channel, message in read_messages(info.path, topics, recover=True):
            yield schema, channel.topic, message.data
        return
    from .report import message_data
    schemas = _topic_schemas(info.path)
    for records, by_topic in _indexed_chunks(info, topics):
        # The chunk's messages of these topics in file order (the bag's log-time order).
        merged = sorted((int(o), topic) for topic, offsets in by_topic.items()
                        for o in offsets.tolist())
        for offset, topic in merged:
            yield schemas[topic], topic, message_data(records, offset)


def _topic_schemas(path) -> dict:
    """topic -> mcap Schema of a complete bag (from its summary)."""
    from mcap.reader import make_reader
    with open(path, 'rb') as f:
        summary = make_reader(f).get_summary()
    return {ch.topic: summary.schemas.get(ch.schema_id) for ch in summary.channels.values()}


#: Odometry messages decoded together from a bag without indexes.
_BLOCK_MESSAGES = 4096


def _odometry_rows(messages: list) -> tuple[np.ndarray, np.ndarray]:
    """(stamps [ns] (n,), states (n, 6)) of serialized nav_msgs/Odometry messages (bytes),
    one by one with :func:`odometry_state`."""
    decoded = [odometry_state(m) for m in messages]
    return (np.array([ns for ns, _row in decoded], dtype=np.int64),
            np.array([row for _ns, row in decoded], dtype=np.float64).reshape(-1, 6))


def _indexed_chunks(info, topics):
    """Per chunk of a complete bag holding any of ``topics``: (its decompressed records,
    {topic: offsets (n,) of the topic's Message records in them, in file order}), from the
    chunk's MessageIndex records (no walk over the other topics' records)."""
    import zstandard
    from mcap.reader import make_reader
    wanted = set(topics)
    with open(info.path, 'rb') as f:
        summary = make_reader(f).get_summary()
        channels = {cid: ch.topic for cid, ch in summary.channels.items() if ch.topic in wanted}
        decompress = zstandard.ZstdDecompressor()
        for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            ours = [(cid, offset) for cid, offset in sorted(index.message_index_offsets.items())
                    if cid in channels]
            if not ours:
                continue
            records = _chunk_records(f, index, decompress, info.path)
            by_topic = {}
            for cid, offset in ours:
                f.seek(offset + 1)              # after the opcode
                (length,) = struct.unpack('<Q', f.read(8))
                _cid, offsets = message_index_offsets(f.read(length))
                if offsets.size:
                    by_topic.setdefault(channels[cid], []).append(offsets)
            if by_topic:
                yield records, merged_offsets(by_topic)


def message_index_offsets(body: bytes) -> tuple[int, np.ndarray]:
    """(channel id, offsets (n,) int64 of its Message records in the chunk) of an MCAP
    MessageIndex record's ``body``: the channel id (u16), the byte length of the records
    (u32), then (log time, offset) u64 pairs."""
    (channel_id,) = struct.unpack_from('<H', body)
    pairs = np.frombuffer(body, dtype='<u8', offset=6).reshape(-1, 2)
    return channel_id, pairs[:, 1].astype(np.int64)


def merged_offsets(by_topic: Mapping[str, list]) -> dict:
    """{topic: offsets (n,) in file order} of a chunk's {topic: [offsets of each of its
    channels]} (a topic on several channels: another writer's bag)."""
    return {topic: np.sort(np.concatenate(parts)) for topic, parts in by_topic.items()}


def _chunk_records(f, index, decompress, path) -> bytes:
    """The (decompressed) records of the chunk ``index`` points at."""
    f.seek(index.chunk_start_offset + 9)        # opcode (1) and record length (8)
    return chunk_body_records(f.read(index.chunk_length - 9), decompress, path)


def chunk_body_records(chunk: bytes, decompress, path) -> bytes:
    """The (decompressed) records of an MCAP Chunk record's body ``chunk``: start, end,
    uncompressed size (u64 each), crc (u32), compression (string), records (u64-prefixed)."""
    (size,) = struct.unpack_from('<Q', chunk, 16)
    (name_length,) = struct.unpack_from('<I', chunk, 28)
    compression = chunk[32:32 + name_length].decode()
    records = chunk[32 + name_length + 8:]      # records follow their u64 length
    if compression == 'zstd':
        return decompress.decompress(records, max_output_size=size)
    if compression:
        raise ValueError(f'{path}: chunk compression {compression!r} is not read')
    return records


def _distinct(sorted_t: np.ndarray) -> np.ndarray:
    """The distinct values of a sorted array (np.unique without its sort)."""
    if sorted_t.size == 0:
        return sorted_t
    return sorted_t[np.concatenate([[True], sorted_t[1:] != sorted_t[:-1]])]


def _sorted(t: np.ndarray, values: np.ndarray):
    order = np.argsort(t, kind='stable')
    return t[order], values[order]


def geometry_block(series: RunSeries, scenario) -> dict:
    """The ``geometry`` block of a run: :func:`leo_dynamics.formation_metrics.formation_geometry`
    of the bag's states against the scenario's designed states, per companion under
    ``spacecraft``; ``error`` says why it is missing (no reference, under two samples)."""
    from leo_dynamics.formation_metrics import formation_geometry
    names = list(series.names)
    virtual = [sc.name for sc in scenario.spacecraft if sc.virtual]
    reference = 'ref' if 'ref' in names else (virtual[0] if virtual else None)
    block: dict = {'reference': reference, 'sample_step_s': None, 'samples': int(series.t_s.size)}
    companions = [sc for sc in scenario.maneuverable if sc != reference]
    if reference is None or not companions:
        return {**block, 'error': 'the scenario has no virtual reference and companions'}
    if series.t_s.size < 2:
        return {**block, 'error': f'{series.t_s.size} state sample(s) in the bag; at least 2 '
                                  f'are needed'}
    block['sample_step_s'] = float(np.median(np.diff(series.t_s)))
    designed = scenario.designed_states0
    k_ref = names.index(reference)
    means = series.means or {}
    block['spacecraft'] = formation_geometry(
        series.t_s, series.states[:, k_ref],
        {sc: series.states[:, names.index(sc)] for sc in companions},
        designed[k_ref], {sc: designed[names.index(sc)] for sc in companions},
        scenario.force_model.earth, reference_mean=means.get(reference),
        companion_means={sc: means[sc] for sc in companions if sc in means} or None)
    return block


def view_zenith_spread(series: RunSeries) -> dict:
    """Per companion: ``theta_in_band_std_deg`` (population standard deviation of the view
    zenith over the in-band samples in the bag, null without any) and
    ``theta_in_band_samples_in_bag``."""
    out = {}
    for sc, (_t, theta, in_band) in series.angles.items():
        values = theta[in_band]
        out[sc] = {'theta_in_band_std_deg': float(np.std(values)) if values.size else None,
                   'theta_in_band_samples_in_bag': int(values.size)}
    return out


def series_analysis(series_of, scenario) -> dict:
    """``{'geometry': ..., 'zenith_spread': ...}`` (:func:`geometry_block`,
    :func:`view_zenith_spread`) of the :class:`RunSeries` that ``series_of()`` reads. A bag
    that cannot be analysed gives ``geometry.error``, never an exception."""
    try:
        series = series_of()
        return {'geometry': geometry_block(series, scenario),
                'zenith_spread': view_zenith_spread(series)}
    except Exception as err:  # a truncated bag, an orbit outside the theory: say so
        return {'geometry': {'error': f'{type(err).__name__}: {err}'}, 'zenith_spread': {}}


def apply_analysis(summary: dict, analysis: Mapping) -> dict:
    """Put a :func:`series_analysis` into ``summary`` (in place; also returned):
    ``geometry``, and each companion's view-zenith spread into ``science`` (where the science
    node ran)."""
    summary['geometry'] = analysis['geometry']
    science = summary.get('science')
    if science:
        for sc, spread in analysis['zenith_spread'].items():
            if isinstance(science.get(sc), dict):
                for key, value in spread.items():
                    science[sc].setdefault(key, value)
    return summary


def add_bag_analysis(summary: dict, scenario, bag_path) -> dict:
    """Add ``geometry`` and the view-zenith spread from the bag to ``summary``
    (:func:`apply_analysis` of :func:`series_analysis` of :func:`read_run_series`); the rest
    of the summary counts even where the bag cannot be analysed."""
    return apply_analysis(summary, series_analysis(
        lambda: read_run_series(bag_path, scenario), scenario))
