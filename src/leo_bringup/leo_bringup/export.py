"""Ephemeris export: CCSDS OEM (KVN) and CSV files of spacecraft states, and run metadata.

- OEM: CCSDS 502.0-B-2, *Orbit Data Messages* (Blue Book, 2009), Sec. 5 (the Orbit Ephemeris
  Message) in KVN form, version 2.0 (GMAT, Orekit and STK read it): the header
  (``CCSDS_OEM_VERS``, ``CREATION_DATE``, ``ORIGINATOR``), then one segment per spacecraft:
  ``META_START`` .. ``META_STOP`` (``OBJECT_NAME``, ``OBJECT_ID``, ``CENTER_NAME = EARTH``,
  ``REF_FRAME`` = ``EME2000`` | ``GCRF`` | ``TOD``, ``TIME_SYSTEM = UTC``, ``START_TIME``,
  ``STOP_TIME``) and data lines ``epoch x y z x_dot y_dot z_dot`` in km and km/s.
- CSV: one row per state, header ``epoch_utc,spacecraft,frame,x_km,y_km,z_km,vx_km_s,
  vy_km_s,vz_km_s``.

States come from a bag's ``/formation/<sc>/state`` (nav_msgs/Odometry in ``eci``, m and m/s;
``header.stamp`` = UTC ns since the Unix epoch, leap seconds not counted, as ROS time) or
from arrays (``leo propagate``). ``eci`` is the true equator and equinox of date (TOD) of
each state's epoch; :func:`leo_dynamics.frames.tod_to_frame` converts to EME2000 or GCRF
(IAU 2006/2000A, ERFA), each state with the TT of its own stamp.

Epochs are written to the microsecond (to the nanosecond where a stamp has them): at 7.6 km/s
a microsecond is 7.6 mm along the orbit.
"""

from __future__ import annotations

import datetime as _dt
import io
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from leo_dynamics.frames import (ECI_CCSDS_NAME, ECI_DESCRIPTION, ECI_FRAME, EXPORT_FRAMES,
                                 TIME_SCALE, TOD, rotate_states, tod_rotation)
from leo_dynamics.timescales import format_utc, format_utc_ns, jd_tt_from_unix_ns, parse_utc
from leo_dynamics.validation import InputError

#: Output formats of ``leo export`` and ``leo propagate --format``.
FORMATS = ('oem', 'csv')
#: The OEM version written.
OEM_VERSION = '2.0'
#: Default ``ORIGINATOR`` of the OEM header.
ORIGINATOR = 'LEO-BRDF-SIM'
#: CSV columns (units in the names).
CSV_COLUMNS = ('epoch_utc', 'spacecraft', 'frame', 'x_km', 'y_km', 'z_km', 'vx_km_s',
               'vy_km_s', 'vz_km_s')

_STATE_TOPIC = re.compile(r'^/formation/([^/]+)/state$')   # in the run's namespace


@dataclass
class Ephemeris:
    """One spacecraft's states: ``t_ns`` (N,) UTC [ns since the Unix epoch], strictly
    increasing; ``states`` (N, 6) [m, m/s] in ``frame`` (a CCSDS name)."""

    name: str
    t_ns: np.ndarray
    states: np.ndarray
    frame: str
    object_id: str | None = None


def convert_states(t_ns, states_tod, frame: str) -> np.ndarray:
    """States (N, 6) [m, m/s] in TOD at UTC stamps ``t_ns`` (N,) [ns], in ``frame``.

    Each state is rotated with the precession-nutation of its own TT date (each stamp's own
    TAI - UTC); the matrices are evaluated once per distinct stamp.
    """
    states_tod = np.asarray(states_tod, dtype=float).reshape(-1, 6)
    if frame == TOD:
        return states_tod.copy()
    stamps, inverse = np.unique(np.asarray(t_ns, dtype=np.int64), return_inverse=True)
    rotation, rate = tod_rotation(frame, *jd_tt_from_unix_ns(stamps))
    return rotate_states(states_tod, rotation[inverse], rate[inverse])


def check_frame(field: str, frame: str) -> str:
    """``frame`` if it is one of :data:`EXPORT_FRAMES` (an :class:`InputError` otherwise)."""
    if frame not in EXPORT_FRAMES:
        raise InputError(field, f'got {frame!r}; allowed: {", ".join(EXPORT_FRAMES)}')
    return frame


def _frame_id(data: bytes) -> str:
    """``header.frame_id`` of a CDR message that starts with a std_msgs/Header."""
    import struct
    order = '<' if data[1] == 1 else '>'
    (length,) = struct.unpack_from(order + 'I', data, 12)
    return data[16:16 + max(length - 1, 0)].decode('utf-8', 'replace')


def read_bag_states(bag, spacecraft: Sequence[str] | None = None):
    """Every ``/formation/<sc>/state`` of a bag (under the run's namespace, if it had one,
    :func:`leo_bringup.namespaces.bag_namespace`): ({sc: (t_ns (N,), states (N, 6) [m, m/s]
    in ``eci``)}, :class:`leo_bringup.bag.BagInfo`).

    States are sorted by stamp; a stamp published twice keeps its last state. Raises
    :class:`InputError` (``bag``, ``--spacecraft``) for a bag without states, a spacecraft it
    does not hold, or states in a frame other than ``eci``.
    """
    from .bag import bag_info, check_ros2_bag
    from .summary import _raw_messages, odometry_state
    info = bag_info(bag)
    check_ros2_bag(info, info.path)
    from .namespaces import bag_namespace, in_namespace, without_namespace
    namespace = bag_namespace(info.path, [t.name for t in info.topics])
    available = sorted(m.group(1) for t in info.topics
                       if (m := _STATE_TOPIC.match(without_namespace(t.name, namespace)))
                       and t.message_count)
    if not available:
        raise InputError('bag', f'{info.path} has no /formation/<sc>/state messages; allowed: '
                                f'a bag recorded by leo sim')
    wanted = list(available) if not spacecraft else list(spacecraft)
    for sc in wanted:
        if sc not in available:
            raise InputError('--spacecraft', f'got {sc!r}; allowed: {", ".join(available)}')
    topics = {in_namespace(f'/formation/{sc}/state', namespace): sc for sc in wanted}
    stamps: dict[str, list] = {sc: [] for sc in wanted}
    rows: dict[str, list] = {sc: [] for sc in wanted}
    for _schema, topic, data in _raw_messages(info, list(topics)):
        sc = topics[topic]
        if not stamps[sc]:
            frame = _frame_id(data)
            if frame != ECI_FRAME:
                raise InputError('bag', f'{topic} states are in frame {frame!r}; allowed: '
                                        f'{ECI_FRAME!r}')
        ns, row = odometry_state(data)
        stamps[sc].append(ns)
        rows[sc].append(row)
    out = {}
    for sc in wanted:
        t = np.array(stamps[sc], dtype=np.int64)
        v = np.array(rows[sc], dtype=float).reshape(-1, 6)
        order = np.argsort(t, kind='stable')
        t, v = t[order], v[order]
        # Keep the last state of each stamp (OEM epochs must increase).
        last = np.append(t[1:] != t[:-1], True)
        out[sc] = (t[last], v[last])
    return out, info


def bag_ephemerides(bag, frame: str, spacecraft: Sequence[str] | None = None):
    """The bag's states in ``frame``: ([:class:`Ephemeris`, ...], BagInfo)."""
    check_frame('--frame', frame)
    states, info = read_bag_states(bag, spacecraft)
    # One conversion for all spacecraft: they share their stamps.
    names = list(states)
    converted = convert_states(np.concatenate([states[sc][0] for sc in names]),
                               np.concatenate([states[sc][1] for sc in names]), frame)
    out, start = [], 0
    for sc in names:
        t = states[sc][0]
        out.append(Ephemeris(sc, t, converted[start:start + len(t)], frame))
        start += len(t)
    return out, info


def _km_lines(ephemeris: Ephemeris, epochs: list[str]) -> str:
    km = np.asarray(ephemeris.states, dtype=float) / 1e3
    # km to 1e-9 (a micrometre) and km/s to 1e-12 (a nanometre per second): far below
    # the 1 mm / 1 mm/s the readers are checked to.
    return ''.join(f'{e} {x:.9f} {y:.9f} {z:.9f} {vx:.12f} {vy:.12f} {vz:.12f}\n'
                   for e, (x, y, z, vx, vy, vz) in zip(epochs, km.tolist()))


def oem_text(ephemerides: Iterable[Ephemeris], *, originator: str = ORIGINATOR,
             creation_date: _dt.datetime | None = None,
             comments: Sequence[str] = ()) -> str:
    """A CCSDS OEM (KVN, version :data:`OEM_VERSION`) with one segment per ephemeris."""
    created = creation_date or _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0)
    out = io.StringIO()
    out.write(f'CCSDS_OEM_VERS = {OEM_VERSION}\n')
    for line in comments:
        out.write(f'COMMENT {line}\n')
    out.write(f'CREATION_DATE = {format_utc(created)[:-1]}\n')
    out.write(f'ORIGINATOR = {originator}\n')
    for eph in ephemerides:
        if len(eph.t_ns) == 0:
            continue
        epochs = format_utc_ns(eph.t_ns, suffix='')
        out.write('\nMETA_START\n')
        out.write(f'OBJECT_NAME = {eph.name}\n')
        out.write(f'OBJECT_ID = {eph.object_id or eph.name}\n')
        out.write('CENTER_NAME = EARTH\n')
        out.write(f'REF_FRAME = {eph.frame}\n')
        out.write(f'TIME_SYSTEM = {TIME_SCALE}\n')
        out.write(f'START_TIME = {epochs[0]}\n')
        out.write(f'STOP_TIME = {epochs[-1]}\n')
        out.write('META_STOP\n\n')
        out.write(_km_lines(eph, epochs))
    return out.getvalue()


def csv_text(ephemerides: Iterable[Ephemeris]) -> str:
    """CSV: the header :data:`CSV_COLUMNS`, then one row per state (km, km/s, UTC ``Z``)."""
    out = io.StringIO()
    out.write(','.join(CSV_COLUMNS) + '\n')
    for eph in ephemerides:
        km = np.asarray(eph.states, dtype=float) / 1e3
        prefix_rows = (f'{e},{eph.name},{eph.frame}' for e in format_utc_ns(eph.t_ns))
        out.write(''.join(f'{p},{x:.9f},{y:.9f},{z:.9f},{vx:.12f},{vy:.12f},{vz:.12f}\n'
                          for p, (x, y, z, vx, vy, vz) in zip(prefix_rows, km.tolist())))
    return out.getvalue()


def conversion_comments(frame: str) -> list[str]:
    """OEM ``COMMENT`` lines saying where the states come from and how they were converted."""
    lines = [f'States of the Leonardo-BRDF formation simulator; its {ECI_FRAME} frame is TOD.']
    if frame != TOD:
        lines.append(f'Converted TOD -> {frame} with IAU 2006 precession and IAU 2000A nutation '
                     f'(ERFA pn06a) at each epoch, frame rate included in the velocity.')
    return lines


def render(ephemerides: Sequence[Ephemeris], fmt: str, *, originator: str = ORIGINATOR,
           creation_date: _dt.datetime | None = None) -> str:
    """The file text of ``fmt`` (``oem`` or ``csv``)."""
    if fmt == 'oem':
        frames = sorted({e.frame for e in ephemerides}) or [TOD]
        return oem_text(ephemerides, originator=originator, creation_date=creation_date,
                        comments=conversion_comments(frames[0]))
    if fmt == 'csv':
        return csv_text(ephemerides)
    raise InputError('--format', f'got {fmt!r}; allowed: {", ".join(FORMATS)}')


def split_paths(out, names: Sequence[str]) -> list[Path]:
    """``--split`` file names: ``STEM_<sc>SUFFIX`` beside ``out`` (``eph.oem`` ->
    ``eph_leo1.oem``)."""
    out = Path(out)
    return [out.with_name(f'{out.stem}_{name}{out.suffix}') for name in names]


def check_out_file(field: str, path) -> Path:
    """A file path that can be written: not a directory, under an existing writable
    directory (created if missing); an :class:`InputError` naming ``field`` otherwise."""
    import os
    path = Path(path)
    if path.is_dir():
        raise InputError(field, f'{str(path)!r} is a directory; allowed: a file path')
    parent = path.parent if str(path.parent) else Path('.')
    if parent.exists() and not parent.is_dir():
        raise InputError(field, f'{str(parent)!r} is not a directory')
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise InputError(field, f'cannot create directory {str(parent)!r}: '
                                f'{err.strerror or err}') from None
    if not os.access(parent, os.W_OK | os.X_OK) or (path.exists()
                                                    and not os.access(path, os.W_OK)):
        raise InputError(field, f'{str(path)!r} is not writable')
    return path


def write_text(path, text: str) -> Path:
    """Write ``text`` atomically (a reader never sees half a file)."""
    import os
    path = Path(path)
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_text(text)
    os.replace(tmp, path)
    return path


def _software_version() -> str:
    from importlib import metadata
    try:
        version = metadata.version('leo_bringup')
    except metadata.PackageNotFoundError:
        package_xml = Path(__file__).resolve().parents[1] / 'package.xml'
        match = re.search(r'<version>([^<]+)</version>',
                          package_xml.read_text() if package_xml.is_file() else '')
        version = match.group(1) if match else 'unknown'
    return f'leo_bringup {version}'


def _force_model_text(force) -> str:
    degree = int(force.zonal_degree)
    zonal = 'two-body' if degree < 2 else ('J2' if degree == 2 else f'J2-J{degree}')
    text = f'{zonal} ({force.earth.name})'
    if force.drag_model:
        text += f' + drag ({force.drag_model})'
    return text


def run_metadata(scenario) -> dict[str, str]:
    """What a run's bag should record about its states (string -> string, for an MCAP
    metadata record): ``scenario``, ``frame`` (``TOD``), ``ros_frame_id`` (``eci``),
    ``frame_description``, ``time_scale`` (``UTC``), ``epoch_utc``, ``force_model``,
    ``software_version``."""
    return {
        'scenario': str(scenario.name),
        'frame': ECI_CCSDS_NAME,
        'ros_frame_id': ECI_FRAME,
        'frame_description': ECI_DESCRIPTION,
        'time_scale': TIME_SCALE,
        'epoch_utc': format_utc(parse_utc(scenario.epoch)),
        'force_model': _force_model_text(scenario.force_model),
        'software_version': _software_version(),
    }
