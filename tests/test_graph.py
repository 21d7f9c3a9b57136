"""The whole graph through the runner and ``leo sim``: correctness, determinism, reliability.

Each run uses its own leased DDS domain with localhost-only discovery (the runner's default)
and every wait is bounded. The scenario is tests/data/graph_small.yaml (four spacecraft near
the paper's 7600 km reference, J2, 60 s output), shortened with ``days``.
"""

import contextlib
import copy
import json
import math
import os
import random
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from leo_dynamics.propagation import propagate
from leo_guidance.controllers import ControllerBase, Plan
from leo_bringup.bag import bag_info, read_messages, read_ros_messages
from leo_bringup.cli import RunFailure
from leo_bringup.runner import run
from leo_bringup.scenario import parse_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_FILE = ROOT / 'tests' / 'data' / 'graph_small.yaml'
EPOCH_NS = 946684800 * 10 ** 9

BURNS = [
    {'sc': 'leo1', 'epoch_s': 90.0, 'dv_m_s': [0.0, 0.01, 0.0], 'frame': 'leo1/rtn'},
    {'sc': 'leo2', 'epoch_s': 240.0, 'dv_m_s': [0.001, 0.0, 0.002]},
    {'sc': 'leo2', 'epoch_s': 300.0, 'dv_m_s': [100.0, 0.0, 0.0]},      # above the limit
    {'sc': 'leo3', 'epoch_s': 600.0, 'dv_m_s': [0.0, 0.0, -0.004], 'frame': 'leo3/rtn'},
]


def _scenario(controller='scheduled'):
    doc = yaml.safe_load(SCENARIO_FILE.read_text())
    if controller == 'scheduled':
        doc['controller'] = {'name': 'scheduled',
                             'params': {'burns': copy.deepcopy(BURNS), 'lookahead_s': 120.0}}
    else:
        doc['controller'] = {'name': controller}
    return parse_scenario(doc, source=str(SCENARIO_FILE))


def _states(bag):
    """{sc: (times_ns, states (K, 6), raw bytes list)} from the bag's state topics."""
    out = {}
    raw = {}
    for _schema, channel, message in read_messages(bag):
        if channel.topic.endswith('/state'):
            raw.setdefault(channel.topic.split('/')[2], []).append(message.data)
    for topic, _t, msg in read_ros_messages(bag):
        if topic.endswith('/state'):
            p, v = msg.pose.pose.position, msg.twist.twist.linear
            entry = out.setdefault(topic.split('/')[2], ([], []))
            entry[0].append(msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec)
            entry[1].append([p.x, p.y, p.z, v.x, v.y, v.z])
    return {sc: (np.array(t), np.array(s), raw[sc]) for sc, (t, s) in out.items()}


def _rtn_to_eci(dv_rtn, state):
    # Written here independently of leo_dynamics.frames (Vallado 4th ed. Sec. 3.3).
    r, v = state[:3], state[3:]
    r_hat = r / np.linalg.norm(r)
    n_hat = np.cross(r, v) / np.linalg.norm(np.cross(r, v))
    return np.column_stack([r_hat, np.cross(n_hat, r_hat), n_hat]) @ np.asarray(dv_rtn)


@pytest.fixture(scope='module')
def burn_run(tmp_path_factory):
    scenario = _scenario()
    out = tmp_path_factory.mktemp('burn_run')
    result = run(scenario, days=0.02, out_dir=out, science=False)
    return scenario, result


@pytest.mark.slow
def test_bag_states_equal_the_library_with_burns_at_their_epochs(burn_run):
    scenario, result = burn_run
    states = _states(result.bag_path)
    times = (states['ref'][0] - EPOCH_NS) / 1e9
    assert times[0] == 0.0 and times[-1] == pytest.approx(0.02 * 86400.0)
    # The accepted burns, converted to eci from the library's own trajectory at each epoch.
    names = list(scenario.names)
    impulses = []
    for burn in BURNS[:2] + BURNS[3:]:
        index = names.index(burn['sc'])
        before = propagate(scenario.states0, [burn['epoch_s']], scenario.force_model.config(),
                           impulses=impulses)[0, index]
        dv = burn['dv_m_s']
        dv_eci = _rtn_to_eci(dv, before) if burn.get('frame', 'eci') != 'eci' else np.array(dv)
        impulses.append((burn['epoch_s'], index, dv_eci))
    expected = propagate(scenario.states0, times, scenario.force_model.config(),
                         impulses=impulses)
    for k, sc in enumerate(names):
        t_ns, got, _raw = states[sc]
        assert np.array_equal(t_ns, states['ref'][0])
        # The node makes the same integrator calls as propagate(): bit-identical (the issue
        # allows up to 1 mm; no slack is needed).
        assert np.array_equal(got, expected[:, k]), sc
    # The applied burns in the bag: stamp = epoch, eci vector equal to the independent
    # conversion to 1e-15 m/s (round-off of the two RTN constructions).
    applied = [(topic, t, msg) for topic, t, msg in read_ros_messages(result.bag_path)
               if topic.endswith('maneuver_applied')]
    assert [(topic.split('/')[2], t) for topic, t, _ in applied] == [
        ('leo1', EPOCH_NS + 90 * 10 ** 9), ('leo2', EPOCH_NS + 240 * 10 ** 9),
        ('leo3', EPOCH_NS + 600 * 10 ** 9)]
    for (_topic, _t, msg), (_e, _i, dv_eci) in zip(applied, impulses):
        got = np.array([msg.vector.x, msg.vector.y, msg.vector.z])
        assert np.allclose(got, dv_eci, rtol=0, atol=1e-15)
    # The velocity jumps at the burn: the sample after it differs from a burn-free run by
    # the burn itself, propagated for 30 s (agreement to 1 % of |dv|).
    free = propagate(scenario.states0, [120.0], scenario.force_model.config())[0, 1]
    with_burn = expected[list(times).index(120.0), 1]
    assert np.linalg.norm(with_burn[3:] - free[3:]) == pytest.approx(0.01, rel=0.01)


@pytest.mark.slow
def test_bag_reads_back_with_rosbags_byte_for_byte(burn_run):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    scenario, result = burn_run
    store = get_typestore(Stores.ROS2_JAZZY)
    info = bag_info(result.bag_path)
    assert info.complete and info.profile == 'ros2'
    last = {}
    with Reader(result.bag_path) as reader:
        assert reader.message_count == info.message_count == result.summary['messages']
        for connection, log_time, raw in reader.messages():
            msg = store.deserialize_cdr(raw, connection.msgtype)
            assert bytes(store.serialize_cdr(msg, connection.msgtype)) == bytes(raw), \
                connection.topic
            assert log_time >= EPOCH_NS                   # never at time 0
            assert log_time >= last.get(connection.topic, 0)
            last[connection.topic] = log_time
            if connection.topic.endswith('/state') or connection.topic == '/clock':
                stamp = msg.clock if connection.topic == '/clock' else msg.header.stamp
                assert stamp.sec * 10 ** 9 + stamp.nanosec == log_time   # log time = sim
    summary = result.summary
    assert summary['status'] == 'finished' and summary['controller'] == 'scheduled'
    assert summary['spacecraft']['leo1']['dv_total_m_s'] == pytest.approx(0.01, rel=1e-12)
    assert summary['spacecraft']['leo2']['burns'] == 1
    assert [r['reason'] for r in summary['rejections']] == [
        '|dv| = 100 m/s above the limit 50 m/s']
    rejected = [m for t, _l, m in read_ros_messages(result.bag_path)
                if t == '/formation/leo2/maneuver_rejected']
    assert len(rejected) == 1 and 'above the limit' in rejected[0].status[0].message


def _leo(*args, **popen):
    return subprocess.Popen([sys.executable, '-m', 'leo_bringup.cli', *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, **popen)


def _long_run_under_way(tmp_path, min_bytes):
    """A 30-day ``leo sim`` in a child process, once its bag has ``min_bytes`` on disk
    (polled, at most 30 s)."""
    out = tmp_path / 'run'
    proc = _leo('sim', '--scenario', str(SCENARIO_FILE), '--days', '30', '--out', str(out),
                '--no-progress')
    tmp_bag = out / 'run.mcap.tmp'
    deadline = time.monotonic() + 30
    while not (tmp_bag.exists() and tmp_bag.stat().st_size > min_bytes):
        assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
        time.sleep(0.05)
    return proc, out, tmp_bag


@pytest.mark.slow
def test_concurrent_runs_are_isolated_and_deterministic(tmp_path, burn_run):
    scenario, reference = burn_run
    spec_a = tmp_path / 'a.yaml'
    doc = yaml.safe_load(SCENARIO_FILE.read_text())
    doc['controller'] = {'name': 'scheduled',
                         'params': {'burns': copy.deepcopy(BURNS), 'lookahead_s': 120.0}}
    spec_a.write_text(yaml.safe_dump(doc, sort_keys=False))   # keep the spacecraft order
    # A: the same scheduled run as the reference; B: another scenario length at the same
    # time, loading the machine. Each leases its own domain.
    a = _leo('sim', '--scenario', str(spec_a), '--days', '0.02', '--out', str(tmp_path / 'a'),
             '--no-progress')
    b = _leo('sim', '--scenario', str(SCENARIO_FILE), '--days', '0.03', '--out',
             str(tmp_path / 'b'), '--no-progress')
    for proc in (a, b):
        _out, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, err.decode()
    ours = _states(tmp_path / 'a' / 'run.mcap')
    theirs = _states(reference.bag_path)
    for sc in scenario.names:
        assert ours[sc][2] == theirs[sc][2], sc        # bit-identical state messages
    counts_a = {t.name: t.message_count for t in bag_info(tmp_path / 'a' / 'run.mcap').topics}
    counts_b = {t.name: t.message_count for t in bag_info(tmp_path / 'b' / 'run.mcap').topics}
    samples_a, samples_b = 1 + math.ceil(0.02 * 1440), 1 + math.ceil(0.03 * 1440)
    assert counts_a['/formation/ref/state'] == samples_a
    assert counts_b['/formation/ref/state'] == samples_b
    # Nothing of A's controller reached B's bag, and B's controller is not in A's.
    assert '/guidance/scheduled/horizon' not in counts_b
    assert '/guidance/none/horizon' not in counts_a


#: Where the signal lands: bytes of bag on disk, drawn once from a fixed seed so that every
#: run of the suite stops at the same, arbitrary points (between 60 KB and 1.5 MB: from the
#: first chunk to a few simulated days in).
SIGNAL_POINTS = dict(zip((signal.SIGINT, signal.SIGTERM),
                         random.Random(20251215).sample(range(60_000, 1_500_000), 2)))


def _state_stamps(bag, recover=False):
    """sc -> the sorted log times of its /formation/<sc>/state messages."""
    stamps = {}
    for _schema, channel, message in read_messages(bag, recover=recover):
        parts = channel.topic.split('/')
        if len(parts) == 4 and parts[1] == 'formation' and parts[3] == 'state':
            stamps.setdefault(parts[2], []).append(message.log_time)
    return {sc: sorted(t) for sc, t in stamps.items()}


def _assert_every_step_from_the_start(stamps, step_s=60.0, cut=False):
    """Every spacecraft's states at every output step from the epoch, none missing. With
    ``cut`` (the finished chunks of a killed run) the last step may be cut short: a chunk
    closes at a size, possibly between two spacecraft of one step (the file's order is log
    time, then topic), so the counts may differ by one."""
    counts = {len(t) for t in stamps.values()}
    assert set(stamps) == {'ref', 'leo1', 'leo2', 'leo3'}
    assert (max(counts) - min(counts) <= 1) if cut else len(counts) == 1, \
        {sc: len(t) for sc, t in stamps.items()}
    n = max(counts)
    expected = [EPOCH_NS + k * int(step_s * 1e9) for k in range(n)]
    for sc, t in stamps.items():
        assert t == expected[:len(t)], sc
    return min(counts)


@pytest.mark.slow
@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM])
def test_signal_mid_run_leaves_a_valid_bag(tmp_path, signum):
    """SIGINT / SIGTERM at a seeded random point: exit 128 + signal, summary `interrupted`,
    a complete bag that rosbags reads, holding every state of every spacecraft from the
    epoch to where the run stopped."""
    from rosbags.rosbag2 import Reader
    proc, out, tmp_bag = _long_run_under_way(tmp_path, SIGNAL_POINTS[signum])
    proc.send_signal(signum)
    _out, err = proc.communicate(timeout=30)
    assert proc.returncode == 128 + signum, err.decode()
    last = err.decode().strip().splitlines()[-1]
    assert last.startswith('leo sim: interrupted by ' + signal.Signals(signum).name), last
    bag = out / 'run.mcap'
    info = bag_info(bag)
    assert info.complete and info.message_count > 1000
    with Reader(bag) as reader:
        assert reader.message_count == info.message_count
    summary = yaml.safe_load((out / 'summary.json').read_text())
    assert summary['status'] == 'interrupted' and 0 < summary['sim_s'] < 30 * 86400
    n = _assert_every_step_from_the_start(_state_stamps(bag))
    # Up to the stop: the last state is the last output step the propagator reached.
    assert (n - 1) * 60.0 <= summary['sim_s'] < n * 60.0 + 60.0, (n, summary['sim_s'])
    assert summary['message_counts']['/formation/ref/state'] == n


class StuckController(ControllerBase):
    """Test double: answers the first samples, then never returns from plan().

    Passed as an object, not registered: the registry is global, and every registered
    controller is exercised by leo_guidance's contract test (which this one would hang).
    """

    name = 'test-stuck'

    def plan(self, t_s, states, next_t_s):
        if t_s >= 180.0:
            time.sleep(120.0)
        return Plan((), next_t_s)


@pytest.mark.slow
def test_stuck_controller_ends_the_run_with_a_clear_error(tmp_path):
    began = time.monotonic()
    with pytest.raises(RunFailure, match='controller timeout') as err:
        run(_scenario('none'), days=0.02, out_dir=tmp_path, science=False,
            controller_timeout_s=1.0,
            controller_object=StuckController({}, _scenario_context()))
    elapsed = time.monotonic() - began
    assert elapsed < 10.0          # 1 s timeout + start-up and finalising, never a hang
    assert 't = 180.000 s' in str(err.value)
    info = bag_info(tmp_path / 'run.mcap')
    assert info.complete and info.message_count > 0
    summary = yaml.safe_load((tmp_path / 'summary.json').read_text())
    assert summary['status'] == 'failed' and 'controller timeout' in summary['error']


def _messages_in_finished_chunks(path) -> int:
    """Messages inside the complete Chunk records of an MCAP file, counted by walking the
    records by hand (opcode, length, body; MCAP spec) and decompressing each chunk: an
    independent count of what a reader of a killed run's file must give back."""
    import zstandard
    data = Path(path).read_bytes()
    offset, total = 8, 0
    while offset + 9 <= len(data):
        opcode, length = struct.unpack_from('<BQ', data, offset)
        body_start, body_end = offset + 9, offset + 9 + length
        if body_end > len(data):
            break                                      # the record being written when killed
        if opcode == 0x06:                             # Chunk
            p = body_start + 8 + 8
            uncompressed_size, = struct.unpack_from('<Q', data, p)
            p += 8 + 4
            n, = struct.unpack_from('<I', data, p)
            compression = data[p + 4:p + 4 + n].decode()
            p += 4 + n
            records_length, = struct.unpack_from('<Q', data, p)
            records = data[p + 8:p + 8 + records_length]
            if compression == 'zstd':
                records = zstandard.ZstdDecompressor().decompress(
                    records, max_output_size=uncompressed_size)
            q = 0
            while q + 9 <= len(records):
                inner, inner_length = struct.unpack_from('<BQ', records, q)
                total += inner == 0x05                 # Message
                q += 9 + inner_length
        offset = body_end
    return total


@pytest.mark.slow
def test_hard_kill_leaves_recoverable_chunks(tmp_path):
    """SIGKILL: the readers give back every message of every finished chunk (counted
    independently), every state from the epoch on, and each one decodes."""
    from rosbags.typesys import Stores, get_typestore
    proc, out, tmp_bag = _long_run_under_way(tmp_path, 600_000)
    proc.kill()
    proc.wait(timeout=10)
    info = bag_info(tmp_bag)
    assert not info.complete and info.message_count > 1000
    assert info.message_count == _messages_in_finished_chunks(tmp_bag)
    _assert_every_step_from_the_start(_state_stamps(tmp_bag, recover=True), cut=True)
    store = get_typestore(Stores.ROS2_JAZZY)
    for schema, _channel, message in read_messages(tmp_bag, recover=True):
        store.deserialize_cdr(message.data, schema.name)
    cli = subprocess.run([sys.executable, '-m', 'leo_bringup.cli', 'bag', 'info',
                          str(tmp_bag)], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert cli.returncode == 0 and 'INCOMPLETE' in cli.stdout


@pytest.mark.slow
def test_processes_mode_gives_the_same_states(tmp_path, burn_run):
    scenario, reference = burn_run
    result = run(scenario, days=0.02, out_dir=tmp_path, processes=True, science=False)
    ours, theirs = _states(result.bag_path), _states(reference.bag_path)
    for sc in scenario.names:
        assert ours[sc][2] == theirs[sc][2], sc
    assert result.summary['processes'] is True
    # Every /clock reached the bag (the recorder process waits for the run's last one).
    assert result.summary['message_counts']['/clock'] == \
        reference.summary['message_counts']['/clock']
    assert result.summary['spacecraft'] == reference.summary['spacecraft']
    assert result.summary['rejections'] == reference.summary['rejections']


def test_bad_input_exits_2_before_anything_starts(tmp_path):
    out = tmp_path / 'never'
    cli = subprocess.run([sys.executable, '-m', 'leo_bringup.cli', 'sim', '--scenario',
                          str(SCENARIO_FILE), '--controller', 'bogus', '--out', str(out)],
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert cli.returncode == 2
    assert cli.stderr.count('\n') == 1 and 'available: ' in cli.stderr
    assert not out.exists()


def test_runs_in_threads_side_by_side(tmp_path):
    # The Python API is meant for sweeps: two graphs at once in one process, each on its own
    # leased domain, each recording only its own run.
    import threading
    results = {}

    def one(name, days):
        results[name] = run(SCENARIO_FILE, days=days, out_dir=tmp_path / name, science=False)

    threads = [threading.Thread(target=one, args=('a', 0.01)),
               threading.Thread(target=one, args=('b', 0.02))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    assert set(results) == {'a', 'b'}
    assert results['a'].summary['ros_domain_id'] != results['b'].summary['ros_domain_id']
    for name, days in (('a', 0.01), ('b', 0.02)):
        counts = results[name].summary['message_counts']
        assert counts['/formation/ref/state'] == counts['/clock'] == 1 + math.ceil(days * 1440)


@pytest.mark.slow
def test_stopped_controller_process_ends_the_run_within_the_timeout(tmp_path):
    # --processes: freeze the guidance process (SIGSTOP) while its controller still has a
    # burn to command, so its horizon stays finite; the propagator must give up after the
    # controller timeout with a clear message, and the bag must still be complete.
    import dataclasses
    import threading
    scenario = dataclasses.replace(_scenario(), controller_params={
        'burns': [{'sc': 'leo1', 'epoch_s': 9.0 * 86400, 'dv_m_s': [0.0, 0.001, 0.0]}],
        'lookahead_s': 120.0})
    progress_file = tmp_path / '.graph' / 'progress'
    frozen = []

    def freeze():
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if float(progress_file.read_text()) > 3600.0:
                    break
            except (OSError, ValueError):
                pass
            time.sleep(0.05)
        # Only this run's guidance child: its command line names this test's spec file.
        found = subprocess.run(['pgrep', '-f', '--', f'--child guidance --spec {tmp_path}/'],
                               capture_output=True, text=True).stdout.split()
        for pid in found:
            os.kill(int(pid), signal.SIGSTOP)
            frozen.append(int(pid))

    thread = threading.Thread(target=freeze, daemon=True)
    thread.start()
    try:
        with pytest.raises(RunFailure, match="controller timeout: waited 2.* 'scheduled' "
                                             "planned only to t = "):
            run(scenario, days=10, out_dir=tmp_path, processes=True, science=False,
                controller_timeout_s=2.0)
    finally:
        for pid in frozen:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGCONT)
    assert len(frozen) == 1
    info = bag_info(tmp_path / 'run.mcap')
    assert info.complete and info.message_count > 100
    summary = yaml.safe_load((tmp_path / 'summary.json').read_text())
    assert summary['status'] == 'failed' and summary['sim_s'] < 10 * 86400


@pytest.mark.slow
def test_relative_states_are_the_hill_frame_view_of_the_states(burn_run):
    # Recomputed here from the recorded eci states with the textbook definition (Schaub &
    # Junkins Sec. 14.4): rho = C (r - r_ref), rho_dot = C (v - v_ref) - omega x rho.
    # 1e-6 m and 1e-9 m/s: round-off of differencing 7,600 km positions and 7 km/s speeds.
    _scenario_, result = burn_run
    states = _states(result.bag_path)
    relative = {}
    for topic, _t, msg in read_ros_messages(result.bag_path):
        if topic.endswith('/relative'):
            assert msg.header.frame_id == 'ref/rtn'
            p, v = msg.pose.pose.position, msg.twist.twist.linear
            relative.setdefault(topic.split('/')[2], []).append([p.x, p.y, p.z, v.x, v.y, v.z])
    assert set(relative) == {'leo1', 'leo2', 'leo3'}
    ref = states['ref'][1]
    for sc, rows in relative.items():
        rows = np.array(rows)
        assert len(rows) == len(ref)
        for k in range(len(ref)):
            r, v = ref[k, :3], ref[k, 3:]
            r_hat = r / np.linalg.norm(r)
            n_hat = np.cross(r, v) / np.linalg.norm(np.cross(r, v))
            c = np.array([r_hat, np.cross(n_hat, r_hat), n_hat])
            rho = c @ (states[sc][1][k, :3] - r)
            omega = np.array([0.0, 0.0, np.linalg.norm(np.cross(r, v)) / r.dot(r)])
            rho_dot = c @ (states[sc][1][k, 3:] - v) - np.cross(omega, rho)
            assert np.allclose(rows[k, :3], rho, rtol=0, atol=1e-6)
            assert np.allclose(rows[k, 3:], rho_dot, rtol=0, atol=1e-9)


def test_an_injected_controller_object_drives_the_run(tmp_path):
    # run(controller_object=...) hosts a ready-made controller (a notebook's, a test's) in
    # the guidance node; the propagator waits on that controller's own horizon topic.
    class Once(ControllerBase):
        name = 'once-only'

        def plan(self, t_s, states, next_t_s):
            from leo_dynamics.maneuvers import Maneuver
            burns = (Maneuver('leo2', 150.0, (0.0, 0.0, 0.002)),) if t_s == 0.0 else ()
            return Plan(burns, next_t_s)

    result = run(SCENARIO_FILE, days=0.01, out_dir=tmp_path, science=False,
                 controller_object=Once({}, _scenario_context()))
    assert result.summary['spacecraft']['leo2']['burns'] == 1
    counts = result.summary['message_counts']
    # The initial declaration, then one per sample whose horizon changed: each sample's
    # horizon is the next sample, up to the end (864 s), which the last two samples share.
    assert counts['/guidance/once_only/horizon'] == 1 + math.ceil(0.01 * 1440)


def _scenario_context():
    from leo_bringup.scenario import controller_context, load_scenario
    return controller_context(load_scenario(str(SCENARIO_FILE)))


@pytest.mark.slow
def test_processes_30_days_finish_and_lose_nothing(tmp_path):
    # Issue 11: a reliable keep-all writer whose reader in another process lagged ran out of
    # room between day 16 and 18 and failed the run. Flow control now holds the writer back:
    # the run finishes. Issue 10: the recorder leaves only once every producer's final
    # progress report and all the messages it counts have arrived (it used to leave after a
    # quiet spell and missed 2-6 % of the science messages), so every topic is complete:
    # the same counts as in one process.
    from leo_bringup.runner import run
    many = run('sun-synchronous', days=30, controller='none', out_dir=tmp_path / 'processes',
               processes=True)
    one = run('sun-synchronous', days=30, controller='none', out_dir=tmp_path / 'one')
    assert many.summary['status'] == 'finished'
    assert many.summary['message_counts'] == one.summary['message_counts']
    # Flow control bounds the recorder's reorder buffer: it holds the messages of at most
    # max_lead_steps samples beyond the slowest follower, one propagator batch and one
    # science batch (at the run's average messages per sample, +10 % for the samples that
    # carry more: markers, flux). Without the lead a 30-day run buffered 197,427 messages.
    from leo_dynamics.nodes.propagator import DEFAULT_BATCH_STEPS, DEFAULT_MAX_LEAD_STEPS
    from leo_science.nodes.science import PARAMETERS as SCIENCE_PARAMETERS
    stats = json.loads((tmp_path / 'processes' / '.graph' / 'recorder.json').read_text())
    per_sample = many.summary['messages'] / (30 * 1440 + 1)
    held = DEFAULT_MAX_LEAD_STEPS + DEFAULT_BATCH_STEPS + \
        SCIENCE_PARAMETERS.defaults()['batch_steps']
    assert stats['complete'] and stats['late'] == 0
    assert stats['buffer_peak'] <= 1.1 * per_sample * held < 0.05 * many.summary['messages']
