"""``leo report``: figures and numbers from a recorded bag, checked against sources the report
does not use: a full read of the bag through ``mcap``'s own reader and ``mcap_ros2``'s
decoder (the report decodes CDR in place and decimates), the run's summary.json (the
science processor's statistics, the propagator's burn log) and ``leo bag info``."""

import copy
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from leo_bringup import report as rep
from leo_bringup.bag import BagWriter, QosSpec, read_ros_messages
from leo_bringup.cli import main
from leo_bringup.report import FIGURES
from leo_bringup.runner import run
from leo_bringup.scenario import parse_scenario

ROOT = Path(__file__).resolve().parents[3]
SMALL = ROOT / 'tests' / 'data' / 'graph_small.yaml'
PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
#: Two accepted burns (one in RTN, one in eci): |dv| = 0.01 and sqrt(0.001^2 + 0.002^2) m/s.
BURNS = [
    {'sc': 'leo1', 'epoch_s': 90.0, 'dv_m_s': [0.0, 0.01, 0.0], 'frame': 'leo1/rtn'},
    {'sc': 'leo2', 'epoch_s': 240.0, 'dv_m_s': [0.001, 0.0, 0.002]},
]
COMPANIONS = ('leo1', 'leo2', 'leo3')


def _report(result, out):
    assert main(['report', str(result.bag_path), '--out', str(out)]) == 0
    return out


@pytest.fixture(scope='module')
def sun_run(tmp_path_factory):
    """A 0.25-day sun-synchronous run kept by chao (science and burns), and its report."""
    base = tmp_path_factory.mktemp('report_sun')
    result = run('sun-synchronous', days=0.25, out_dir=base / 'run')
    return result, _report(result, base / 'report')


@pytest.fixture(scope='module')
def critical_run(tmp_path_factory):
    """A 0.25-day run of the critical-inclination formation without control (no burns);
    its in-band azimuth arcs pass through 0/360 deg."""
    base = tmp_path_factory.mktemp('report_critical')
    result = run('critical', controller='none', days=0.25, out_dir=base / 'run')
    return result, _report(result, base / 'report')


@pytest.fixture(scope='module')
def burn_run(tmp_path_factory):
    """A short run of the small scenario with two scheduled burns, without science (~2 s)."""
    base = tmp_path_factory.mktemp('report_burns')
    doc = yaml.safe_load(SMALL.read_text())
    doc['controller'] = {'name': 'scheduled',
                         'params': {'burns': copy.deepcopy(BURNS), 'lookahead_s': 120.0}}
    result = run(parse_scenario(doc, source=str(SMALL)), days=0.01, out_dir=base / 'run',
                 science=False)
    # A run directory is accepted as well as the file.
    assert main(['report', str(base / 'run'), '--out', str(base / 'report')]) == 0
    return result, base / 'report'


def _full_read(bag):
    """Every angle sample with its in-band flag and the last flux messages, from mcap's
    reader and mcap_ros2's decoder (bag.read_ros_messages), in log-time order."""
    angles = {sc: [] for sc in COMPANIONS}
    flags = {sc: [] for sc in COMPANIONS}
    last = {}
    for topic, _log, msg in read_ros_messages(bag):
        if topic == '/science/angles':
            # One JointState per step, radians: the report draws degrees.
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            named = dict(zip(msg.name, msg.position))
            for sc in COMPANIONS:
                angles[sc].append((stamp, math.degrees(named[f'{sc}/view_zenith']),
                                   math.degrees(named[f'{sc}/view_azimuth'])))
        elif topic == '/science/in_band':
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            for status in msg.status:
                level = status.level
                level = level[0] if isinstance(level, bytes) else level
                flags[status.hardware_id].append((stamp, level == 0))
        elif topic == '/science/flux':
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            if topic not in last or stamp >= last[topic][0]:
                last[topic] = (stamp, dict(zip(msg.name, msg.position)))
    out = {}
    for sc in COMPANIONS:
        a = np.array(sorted(angles[sc]))
        f = sorted(flags[sc])
        band = np.zeros(len(a), dtype=bool)
        for i, t in enumerate(a[:, 0]):
            before = [ok for ft, ok in f if ft <= t]
            band[i] = bool(before and before[-1])
        out[sc] = (a[:, 0].astype(np.int64), a[:, 1], a[:, 2], band)
    return out, last


@pytest.fixture(scope='module')
def sun_full(sun_run):
    return _full_read(sun_run[0].bag_path)


# --- the files -----------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize('which', ['sun_run', 'critical_run', 'burn_run'])
def test_every_figure_is_a_png_image_of_a_readable_size(request, which):
    _result, out = request.getfixturevalue(which)
    for name in FIGURES:
        data = (out / f'{name}.png').read_bytes()
        assert data[:8] == PNG_SIGNATURE, name
        with Image.open(out / f'{name}.png') as image:
            image.load()                           # decodes the whole file: not truncated
            width, height = image.size
            pixels = np.asarray(image.convert('L'))
        # Readable on a screen: between 800x400 and 2000x1200 px.
        assert 800 <= width <= 2000 and 400 <= height <= 1200, (name, image.size)
        # Something is drawn: a blank canvas has one grey level.
        assert len(np.unique(pixels)) > 10, name
    assert (out / 'report.md').is_file()
    assert not list(out.glob('*.tmp'))


@pytest.mark.slow
def test_figure_texts_name_the_topics_not_a_placeholder(sun_run):
    data = rep.collect(sun_run[0].bag_path)
    for name in FIGURES:
        fig = rep.figure(name, data)
        texts = [t.get_text() for t in fig.findobj(lambda a: hasattr(a, 'get_text'))]
        assert texts and not any('<sc>' in t for t in texts), name
    fig = rep.figure('view_zenith', data)
    assert '/science/angles {leo1,leo2,leo3}/view_zenith' in fig._suptitle.get_text()


@pytest.mark.slow
def test_the_recorded_science_is_si_and_named(sun_run):
    # What a real graph recorded (decoded by mcap_ros2, not by the report): the science
    # records name their values and hold radians, zenith angles in [0, pi], azimuths in
    # [0, 2 pi), latitude in [-pi/2, pi/2], longitude in (-pi, pi]; in degrees they would
    # leave those ranges (the assertions on np.degrees show the test can fail).
    from leo_science.records import TARGET_NAMES, angle_names
    bag = sun_run[0].bag_path
    rows = {'/science/angles': [], '/science/target': []}
    for topic, _log, msg in read_ros_messages(bag, list(rows)):
        assert list(msg.name) == (angle_names(COMPANIONS) if topic == '/science/angles'
                                  else list(TARGET_NAMES)), topic
        assert len(msg.velocity) == len(msg.effort) == 0
        rows[topic].append(list(msg.position))
    angles, target = (np.array(rows[t]) for t in rows)
    assert len(angles) == len(target) == 361           # every 60 s step of 0.25 d
    zenith, azimuth = angles[:, 0:-1:2], angles[:, 1:-1:2]
    assert 0.0 <= zenith.min() and zenith.max() <= np.pi < np.degrees(zenith).max()
    assert 0.0 <= azimuth.min() and azimuth.max() < 2 * np.pi < np.degrees(azimuth).max()
    assert 0.0 <= angles[:, -1].min() and angles[:, -1].max() <= np.pi
    assert np.abs(target[:, 0]).max() <= np.pi / 2 < np.degrees(np.abs(target[:, 0])).max()
    assert -np.pi < target[:, 1].min() and target[:, 1].max() <= np.pi
    np.testing.assert_array_equal(target[:, 2], angles[:, -1])   # one Sun zenith


# --- decimation keeps what a plot must show ------------------------------------------------

@pytest.mark.slow
def test_decimated_series_keep_the_true_extremes_of_the_view_zenith(sun_run, sun_full):
    result, _ = sun_run
    data = rep.collect(result.bag_path)
    full, _ = sun_full
    for sc in COMPANIONS:
        t, theta, _phi, band = full[sc]
        assert data.theta[sc].total() == t.size
        # The envelope of the bins holds the exact extremes (same float64 values).
        lo, hi = data.theta[sc].extremes()
        assert (lo[0], hi[0]) == (theta.min(), theta.max()), sc
        lo, hi = data.theta_in_band[sc].extremes()
        assert (lo[0], hi[0]) == (theta[band].min(), theta[band].max()), sc
        assert data.theta_in_band[sc].total() == int(band.sum())
        # ... and so does every bin: each bin's envelope is that of the samples in it.
        binned = data.theta[sc]
        index = np.clip((t - binned.t0) // binned.width, 0, binned.n - 1)
        for b in np.unique(index)[::37]:
            assert binned.lo[b, 0] == theta[index == b].min()
            assert binned.hi[b, 0] == theta[index == b].max()
        # The summary's in-band range (the science processor's own statistics) agrees.
        assert [lo[0], hi[0]] == result.summary['science'][sc]['theta_in_band_deg']
    # The first orbits are kept whole: every sample of the head window, flags included.
    t_head, v_head = data.angles_head['leo2']
    t, theta, phi, band = full['leo2']
    sel = t <= t_head.max()
    assert np.array_equal(t_head, t[sel]) and np.array_equal(v_head[:, 0], theta[sel])
    assert np.array_equal(v_head[:, 2] > 0.5, band[sel])
    # The window is HEAD_ORBITS periods long, to one 60-s output step.
    assert (t_head.max() - t_head.min()) / 1e9 == pytest.approx(
        rep.HEAD_ORBITS * data.period_s, abs=61.0)


def test_binned_envelope_equals_numpy_on_the_samples_whatever_the_growth():
    rng = np.random.default_rng(7)
    t = np.sort(rng.integers(0, 10**15, 50_000))
    v = rng.normal(size=(t.size, 2))
    binned = rep.Binned(2, 0, 1, n=64)             # grows ~2^44 / 64: many merges
    for part in np.array_split(np.arange(t.size), 37):
        binned.add(t[part], v[part])
    index = (t - binned.t0) // binned.width
    assert index.max() < binned.n and binned.total() == t.size
    for b in np.unique(index):
        sel = index == b
        assert np.array_equal(binned.lo[b], v[sel].min(axis=0))
        assert np.array_equal(binned.hi[b], v[sel].max(axis=0))
        assert np.allclose(binned.sum[b], v[sel].sum(axis=0), rtol=1e-12, atol=1e-9)
        assert binned.count[b] == sel.sum()
        assert binned.first_t[b] == t[sel][0] and np.array_equal(binned.first[b], v[sel][0])
    # Keeping the firsts only (values fetched for those rows alone) gives the same points.
    firsts = rep.Binned(2, 0, 1, n=64)
    fetched = []
    for part in np.array_split(np.arange(t.size), 37):
        def fetch(rows, part=part):
            fetched.append(rows.size)
            return v[part][rows]
        firsts.add_firsts(t[part], fetch)
    assert np.array_equal(firsts.count, binned.count)
    assert np.array_equal(firsts.firsts()[0], binned.firsts()[0])
    assert np.array_equal(firsts.firsts()[1], binned.firsts()[1])
    assert sum(fetched) < t.size // 100              # a few rows per bin, not every sample


# --- Fig. 12: the in-band azimuth arcs -----------------------------------------------------

@pytest.mark.slow
def test_in_band_azimuth_arcs_run_through_0_360_without_a_jump(critical_run):
    result, _ = critical_run
    data = rep.collect(result.bag_path)
    crossed = 0
    for sc in COMPANIONS:
        t, v = data.angles_head[sc]
        band = v[:, 2] > 0.5
        phi = v[:, 1]
        # The recorded azimuth (in [0, 360)) does wrap inside the band in this scenario.
        steps = np.abs(np.diff(phi))[band[1:] & band[:-1]]
        crossed += int(np.count_nonzero(steps > 180.0))
        arcs = rep.azimuth_arcs(t, phi, band)
        assert sum(a.size for _, a in arcs) == int(band.sum())
        for t_arc, arc in arcs:
            # One 60-s step turns the azimuth by a few degrees here (view zenith >= 25 deg):
            # 30 deg is far above that and far below the 360 of a wrap.
            assert np.all(np.abs(np.diff(arc)) < 30.0), sc
            assert 0.0 <= 0.5 * (arc.min() + arc.max()) < 360.0
            # Unwrapping changes nothing but whole turns.
            assert np.allclose(np.mod(arc, 360.0), np.mod(phi[np.isin(t, t_arc)], 360.0),
                               atol=1e-9)
    assert crossed > 0


def test_azimuth_arcs_of_a_synthetic_series():
    t = np.arange(10)
    phi = np.array([300, 330, 355, 10, 40, 100, 350, 5, 20, 200], dtype=float)
    band = np.array([1, 1, 1, 1, 1, 0, 1, 1, 1, 0], dtype=bool)
    arcs = rep.azimuth_arcs(t, phi, band)
    assert [a.tolist() for _, a in arcs] == [[300, 330, 355, 370, 400], [-10, 5, 20]]


# --- Delta-V -------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize('which', ['sun_run', 'critical_run', 'burn_run'])
def test_delta_v_axis_starts_at_zero_and_holds_every_total(request, which):
    result, _ = request.getfixturevalue(which)
    data = rep.collect(result.bag_path)
    fig = rep.figure('delta_v', data)
    ax = fig.axes[0]
    low, high = ax.get_ylim()
    assert low == 0.0
    totals = [b['dv_total_m_s'] for b in result.summary['spacecraft'].values()]
    assert high >= max(totals)
    for line in ax.get_lines():
        y = np.asarray(line.get_ydata(), dtype=float)
        assert np.all(y >= 0.0) and np.all(np.diff(y) >= 0.0)     # cumulative: never falls
    assert '<sc>' not in ax.get_title()
    if which == 'critical_run':
        assert high == 1.0 and max(totals) == 0.0


@pytest.mark.slow
def test_delta_v_is_the_sum_of_the_applied_burns(burn_run):
    result, out = burn_run
    report = json.loads((out / 'report.json').read_text())
    expected = {'leo1': 0.01, 'leo2': math.hypot(0.001, 0.002), 'leo3': 0.0}
    for sc, dv in expected.items():
        block = report['spacecraft'][sc]
        # An RTN burn is rotated to eci before it is recorded: its norm survives to
        # round-off (1e-15 relative; 1e-12 allows for the rotation's few operations).
        assert block['dv_total_m_s'] == pytest.approx(dv, rel=1e-12, abs=1e-15), sc
        assert block['dv_total_m_s'] == pytest.approx(
            result.summary['spacecraft'][sc]['dv_total_m_s'], rel=1e-12, abs=1e-15)
        assert block['burns'] == result.summary['spacecraft'][sc]['burns']
        # Without science there are no angles, and the report says so instead of failing.
        assert 'angle_samples' not in block
    assert report['science'] is False and report['controller'] == 'scheduled'
    assert report['dv_total_m_s'] == pytest.approx(sum(expected.values()), rel=1e-12)


# --- the page ------------------------------------------------------------------------------

@pytest.mark.slow
def test_numbers_equal_the_runs_summary_and_bag_info(sun_run, capsys):
    result, out = sun_run
    report = json.loads((out / 'report.json').read_text())
    summary = result.summary
    assert main(['bag', 'info', str(result.bag_path), '--json']) == 0
    info = json.loads(capsys.readouterr().out)
    counts = {t['name']: t['message_count'] for t in info['topics']}
    assert report['messages'] == info['message_count'] == summary['messages']
    assert report['message_counts'] == counts
    # Stamps run from the epoch to the end of the run, 0.25 d, exactly (integer ns).
    assert report['start_utc'] == summary['epoch'] == '2000-01-01T00:00:00Z'
    assert report['duration_s'] == summary['sim_s'] == 0.25 * 86400
    for sc in COMPANIONS:
        block, science = report['spacecraft'][sc], summary['science'][sc]
        assert block['relative_samples'] == counts[f'/formation/{sc}/relative']
        assert block['angle_samples'] == counts['/science/angles']    # one record a step
        assert block['samples_in_band'] == science['samples_in_band'] > 0
        assert block['theta_in_band_deg'] == science['theta_in_band_deg']
        assert block['phi_in_band_deg'] == pytest.approx(science['phi_in_band_deg'],
                                                         abs=1e-12)
        assert block['burns'] == summary['spacecraft'][sc]['burns'] > 0
        assert block['dv_total_m_s'] == pytest.approx(
            summary['spacecraft'][sc]['dv_total_m_s'], rel=1e-12)


@pytest.mark.slow
def test_page_names_scenario_and_controller_and_holds_the_flux_table(sun_run, sun_full):
    result, out = sun_run
    page = (out / 'report.html').read_text()
    markdown = (out / 'report.md').read_text()
    report = json.loads((out / 'report.json').read_text())
    assert page.startswith('<!DOCTYPE html>') and page.rstrip().endswith('</html>')
    assert page.count('src="data:image/png;base64,') == len(FIGURES)
    assert 'http' not in page                     # nothing fetched from elsewhere
    for text in (page, markdown):
        assert 'sun-synchronous' in text and 'chao' in text
    assert report['scenario'] == result.summary['scenario'] == 'sun-synchronous'
    assert report['controller'] == result.summary['controller'] == 'chao'
    assert f'<title>{report["title"]}</title>' in page
    # The flux table: the bag's last flux messages, to the page's 10 digits and exactly
    # in report.json.
    _, last = sun_full
    _, record = last['/science/flux']
    surfaces = sorted({name.split('/')[0] for name in record})
    assert surfaces and sorted(report['flux']) == surfaces
    for surface in surfaces:
        block = report['flux'][surface]
        value = tuple(record[f'{surface}/{n}'] for n in ('reference_w_m2', 'formation_w_m2',
                                                         'ideal_w_m2'))
        error = tuple(record[f'{surface}/{n}'] for n in ('formation_error', 'placement_error',
                                                         'ideal_error'))
        assert [block['last_value_w_m2'][k] for k in rep.FLUX_VALUES] == list(value)
        assert [block['last_error'][k] for k in rep.FLUX_ERRORS] == list(error)
        for x in value + error:
            assert f'<td>{x:.10g}</td>' in page and f'| {x:.10g} |' in markdown
        # The statistics over every error message equal the science processor's own,
        # summed in another order (1e-12 relative covers the different summation).
        for kind in rep.FLUX_ERRORS:
            ours = block['statistics'][kind]
            theirs = result.summary['science']['flux'][surface][kind]
            assert ours['samples'] == theirs['samples']
            assert ours['max_abs_error'] == theirs['max_abs_error']
            assert ours['fraction_within_requirement'] == theirs['fraction_within_requirement']
            for key in ('mean_error', 'mean_abs_error', 'rms_error'):
                assert ours[key] == pytest.approx(theirs[key], rel=1e-12, abs=1e-15), key


@pytest.mark.slow
def test_a_bag_alone_names_its_controller_from_its_topics(sun_run, tmp_path):
    result, _ = sun_run
    alone = tmp_path / 'alone'
    alone.mkdir()
    shutil.copy(result.bag_path, alone / 'run.mcap')      # no summary.json beside it
    numbers = rep.report_numbers(rep.collect(alone / 'run.mcap'))
    # A run's bag names its scenario and controller in its 'leo' metadata record (read here
    # with mcap's own reader).
    from mcap.reader import make_reader
    with open(alone / 'run.mcap', 'rb') as f:
        records = list(make_reader(f).iter_metadata())
    leo = {r.name: dict(r.metadata) for r in records}['leo']
    assert (numbers['scenario'], numbers['controller']) == (leo['scenario'], leo['controller'])
    assert (numbers['scenario'], numbers['controller']) == ('sun-synchronous', 'chao')
    assert 'metadata' in numbers['controller_source']
    assert sorted(numbers['metadata_records']) == sorted(r.name for r in records)
    # Without the record (its messages alone, copied into a bag written without one): the
    # controller from its horizon topic, the scenario unknown.
    from leo_bringup.bag import BagWriter, read_messages
    bare = tmp_path / 'bare.mcap'
    writer = BagWriter(bare)
    added = set()
    for schema, channel, message in read_messages(alone / 'run.mcap'):
        if channel.topic not in added:
            writer.add_topic(channel.topic, schema.name, [])
            added.add(channel.topic)
        writer.write(channel.topic, message.data, message.log_time)
    writer.close()
    numbers = rep.report_numbers(rep.collect(bare))
    assert numbers['controller'] == 'chao' and 'horizon' in numbers['controller_source']
    assert numbers['scenario'] == 'unknown'


# --- without nodes -------------------------------------------------------------------------

def _odometry(k, frame='ref/rtn', child='leo1'):
    from builtin_interfaces.msg import Time
    from nav_msgs.msg import Odometry
    msg = Odometry()
    msg.header.stamp = Time(sec=946684800 + 60 * k, nanosec=1000 * k)
    msg.header.frame_id = frame
    msg.child_frame_id = child
    msg.pose.pose.position.x, msg.pose.pose.position.y = 1000.0 + k, -2.5 * k
    msg.pose.pose.position.z = 3.0e5 * math.sin(k)
    msg.twist.twist.linear.x, msg.twist.twist.linear.z = 7.5e3 - k, 0.1 * k
    msg.pose.covariance[5] = 42.0                  # a value the decoder must skip over
    return msg


def _record(data: bytes) -> bytes:
    import struct
    return struct.pack('<BQHIQQ', 0x05, 22 + len(data), 1, 0, 0, 0) + data


def test_in_place_decoders_equal_rclpy_for_any_frame_name_length():
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.serialization import serialize_message
    # Frame names of every length mod 8 shift the payload across every alignment.
    odometry = [_odometry(k, frame='f' * k, child='c' * (7 - k % 8)) for k in range(12)]
    vectors = []
    for k in range(12):
        msg = Vector3Stamped()
        msg.header.stamp = Time(sec=946684800 + k, nanosec=999_999_999 - k)
        msg.header.frame_id = 'b' * k
        msg.vector.x, msg.vector.y, msg.vector.z = k / 3.0, -1e300, 5e-324 * k
        vectors.append(msg)
    for messages, decode in ((odometry, rep.decode_odometry),
                             (vectors, rep.decode_vector3_stamped)):
        records = [_record(serialize_message(m)) for m in messages]
        offsets = np.cumsum([0] + [len(r) for r in records[:-1]]).astype(np.int64)
        buf = np.frombuffer(b''.join(records), dtype=np.uint8)
        t, values = decode(buf, offsets)
        for m, stamp, row in zip(messages, t, values):
            assert stamp == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
            if decode is rep.decode_odometry:
                p, v = m.pose.pose.position, m.twist.twist.linear
                assert row.tolist() == [p.x, p.y, p.z, v.x, v.y, v.z]
            else:
                assert row.tolist() == [m.vector.x, m.vector.y, m.vector.z]
    array = DiagnosticArray()
    array.header.stamp = Time(sec=946684801, nanosec=5)
    for i, sc in enumerate(COMPANIONS):
        array.status.append(DiagnosticStatus(
            level=bytes([i]), name=f'science/{sc}', message='x' * i, hardware_id=sc,
            values=[KeyValue(key='k' * j, value='v' * (i + j)) for j in range(i + 1)]))
    stamp, levels = rep.decode_diagnostic_levels(serialize_message(array))
    assert stamp == 946684801 * 10**9 + 5
    assert levels == [(sc, i) for i, sc in enumerate(COMPANIONS)]


@pytest.mark.parametrize('frame, names', [('brdf', ['leo1/view_zenith', 'leo1/view_azimuth',
                                                    'target/sun_zenith']),
                                          ('', ['ocean/reference_w_m2', 'ocean/ideal_error']),
                                          ('abcdefg', ['x' * k for k in range(1, 10)])])
def test_joint_state_decoder_equals_rclpy(frame, names):
    # The science node's records (written by leo_science's serializer) decoded in place,
    # against rclpy's deserializer; a batch whose names differ is refused (read one by one).
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from leo_science.nodes._cdr import JointStateWriter
    writer = JointStateWriter(frame, names)
    data = [writer.serialize(946684800 * 10**9 + 60 * k * 10**9 + k,
                             [k / 7.0 + i * math.pi for i in range(len(names))])
            for k in range(9)]
    records = [_record(d) for d in data]
    offsets = np.cumsum([0] + [len(r) for r in records[:-1]]).astype(np.int64)
    buf = np.frombuffer(b''.join(records), dtype=np.uint8)
    t, got_names, values = rep.decode_joint_state(buf, offsets)
    assert got_names == names
    for d, stamp, row in zip(data, t, values):
        msg = deserialize_message(d, JointState)
        assert stamp == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert row.tolist() == list(msg.position)
    renamed = names[:-1] + [names[-1][:-1] + '_']          # same length: the same layout
    other = _record(JointStateWriter(frame, renamed).serialize(0, [0.0] * len(names)))
    buf = np.frombuffer(b''.join(records + [other]), dtype=np.uint8)
    offsets = np.append(offsets, offsets[-1] + len(records[-1]))
    assert rep.decode_joint_state(buf, offsets) is None


def _synthetic_bag(path, n=200, metadata=None):
    from rclpy.serialization import serialize_message
    writer = BagWriter(path, chunk_size=4096)
    writer.add_topic('/formation/leo1/relative', 'nav_msgs/msg/Odometry', [QosSpec()])
    for k in range(n):
        writer.write('/formation/leo1/relative', serialize_message(_odometry(k)),
                     (946684800 + 60 * k) * 10**9)
    if metadata:
        for name, values in metadata.items():
            writer.set_metadata(name, values)
    writer.close()


def test_the_bags_metadata_records_name_scenario_and_controller(tmp_path):
    path = tmp_path / 'run.mcap'
    _synthetic_bag(path, metadata={'leo': {'scenario': 'critical', 'controller': 'chao'}})
    data = rep.collect(path)
    assert ('leo', {'scenario': 'critical', 'controller': 'chao'}) in data.metadata
    identity = rep.run_identity(data)
    assert identity['scenario']['name'] == 'critical'
    assert identity['controller']['name'] == 'chao'
    assert 'metadata' in identity['scenario']['source']
    # Without metadata or summary.json: unknown, said so on the page.
    bare = tmp_path / 'bare'
    bare.mkdir()
    _synthetic_bag(bare / 'run.mcap')
    numbers = rep.write_report(bare / 'run.mcap', tmp_path / 'out')
    assert numbers['scenario'] == numbers['controller'] == 'unknown'
    page = (tmp_path / 'out' / 'report.html').read_text()
    assert 'unknown (from not recorded)' in page
    # A summary.json beside the bag names them when the bag does not.
    (bare / 'summary.json').write_text(json.dumps({'scenario': 's', 'controller': 'c'}))
    assert rep.report_numbers(rep.collect(bare / 'run.mcap'))['scenario'] == 's'


def test_a_synthetic_relative_track_is_read_whole(tmp_path):
    path = tmp_path / 'run.mcap'
    _synthetic_bag(path, n=500)
    data = rep.collect(path)
    assert data.complete and data.message_count == 500
    binned = data.relative['leo1']
    assert binned.total() == 500
    lo, hi = binned.extremes()
    x = 1000.0 + np.arange(500)
    z = 3.0e5 * np.sin(np.arange(500))
    assert (lo[0], hi[0]) == (x.min(), x.max()) and (lo[2], hi[2]) == (z.min(), z.max())
    assert data.start_ns == 946684800 * 10**9
    assert data.end_ns == (946684800 + 60 * 499) * 10**9 + 1000 * 499


def _one_line_error(capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('leo report: ') and fragment in err, err


def test_bad_input_exits_2_with_one_line_naming_the_field(tmp_path, capsys):
    out = tmp_path / 'out'
    _one_line_error(capsys, ['report', str(tmp_path / 'missing.mcap'), '--out', str(out)],
                    'bag: no such file')
    not_mcap = tmp_path / 'notes.mcap'
    not_mcap.write_text('hello')
    _one_line_error(capsys, ['report', str(not_mcap), '--out', str(out)],
                    'bag: ')
    # A valid bag without the relative-motion topics.
    clock_only = tmp_path / 'clock.mcap'
    writer = BagWriter(clock_only)
    writer.add_topic('/clock', 'rosgraph_msgs/Clock')
    writer.close()
    _one_line_error(capsys, ['report', str(clock_only), '--out', str(out)],
                    'bag: ' + str(clock_only) + ' has no /formation/<sc>/relative messages')
    assert not out.exists()                       # a failed report writes nothing
    a_file = tmp_path / 'file'
    a_file.write_text('')
    _one_line_error(capsys, ['report', str(clock_only), '--out', str(a_file)], '--out: ')


def test_an_unchunked_bag_is_read_too(tmp_path):
    """Messages outside chunks (an MCAP writer without chunking) are read like chunked ones."""
    from mcap.writer import Writer
    from rclpy.serialization import serialize_message
    from leo_bringup.bag import message_definition
    chunked, flat = tmp_path / 'chunked.mcap', tmp_path / 'flat.mcap'
    _synthetic_bag(chunked, n=50)
    with open(flat, 'wb') as f:
        writer = Writer(f, use_chunking=False)
        writer.start(profile='ros2', library='test')
        schema = writer.register_schema(
            name='nav_msgs/msg/Odometry', encoding='ros2msg',
            data=message_definition('nav_msgs/msg/Odometry').encode())
        channel = writer.register_channel(topic='/formation/leo1/relative',
                                          message_encoding='cdr', schema_id=schema)
        for k in range(50):
            ns = (946684800 + 60 * k) * 10**9
            writer.add_message(channel_id=channel, log_time=ns, publish_time=ns,
                               data=serialize_message(_odometry(k)))
        writer.finish()
    a, b = rep.collect(flat), rep.collect(chunked)
    assert a.message_count == b.message_count == 50
    assert np.array_equal(a.relative['leo1'].lo, b.relative['leo1'].lo)
    assert np.array_equal(a.relative['leo1'].first_t, b.relative['leo1'].first_t)


def test_in_band_passes_are_the_same_whatever_the_batches():
    """A pass cut by batch boundaries is one pass, with the circular mean and unwrapped
    extent of all its samples (computed here directly)."""
    t = np.arange(60, dtype=np.int64) * 60 * 10**9
    phi = (330.0 + 5.0 * np.arange(60)) % 360.0             # through 0/360 in band
    band = np.zeros(60, dtype=bool)
    band[5:25] = band[40:55] = True

    def passes(cuts):
        collector = rep._Collector()
        collector.t0 = 0
        for part in np.split(np.arange(60), cuts):
            collector._passes('leo1', t[part], phi[part], band[part])
        collector.finish()
        return collector.pass_bins['leo1'].firsts()

    whole_t, whole = passes([])
    for cuts in ([10], [5, 25, 41], [24, 25, 26, 54]):
        cut_t, cut = passes(cuts)
        assert np.array_equal(cut_t, whole_t) and np.allclose(cut, whole, atol=1e-9)
    assert whole_t.tolist() == [t[5], t[40]]
    for (first, stop), row in zip(((5, 25), (40, 55)), whole):
        arc = np.unwrap(phi[first:stop], period=360.0)
        mean = np.degrees(np.arctan2(np.sin(np.radians(phi[first:stop])).sum(),
                                     np.cos(np.radians(phi[first:stop])).sum()))
        assert row[1] == arc.min() and row[2] == arc.max()
        assert math.cos(math.radians(row[0] - mean)) == pytest.approx(1.0, abs=1e-12)
        assert arc.min() <= row[0] <= arc.max()
