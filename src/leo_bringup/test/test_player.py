"""``leo bag play``: order, pacing, filters, /clock, pause / step, remap and waiting, against
bags written here and read back by mcap's own reader (the independent order)."""

import threading
import time

import pytest
from mcap.reader import make_reader
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rosbags.typesys import Stores, get_typestore

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3Stamped
from rosgraph_msgs.msg import Clock

from leo_dynamics.nodes import GRAPH_QOS
from leo_dynamics.validation import InputError
from leo_bringup.bag import BagWriter
from leo_bringup.player import (Progress, Timeline, _Keys, format_progress, parse_remaps,
                                play, select_topics)

EPOCH_NS = 946684800 * 10 ** 9
STORE = get_typestore(Stores.ROS2_JAZZY)
TOPICS = ('/a', '/b')


def _vector(k: int) -> bytes:
    msg = Vector3Stamped()
    msg.header.frame_id = 'eci'
    msg.vector.x = float(k)
    raw = serialize_message(msg)
    decoded = STORE.deserialize_cdr(raw, 'geometry_msgs/msg/Vector3Stamped')
    return bytes(STORE.serialize_cdr(decoded, 'geometry_msgs/msg/Vector3Stamped'))


def _clock(ns: int) -> bytes:
    return serialize_message(Clock(clock=Time(sec=ns // 10 ** 9, nanosec=ns % 10 ** 9)))


def _bag(path, with_clock=True, n=100, shuffled_chunks=False):
    """/a and /b every 10 ms of bag time; at each tie /a was written first. With
    ``shuffled_chunks`` the second half is written before the first (chunks out of time
    order: the reader must merge them)."""
    writer = BagWriter(path, chunk_size=2048)
    if with_clock:
        writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    for topic in TOPICS:
        writer.add_topic(topic, 'geometry_msgs/msg/Vector3Stamped')
    ks = list(range(n))
    if shuffled_chunks:
        ks = ks[n // 2:] + ks[:n // 2]
    for k in ks:
        ns = EPOCH_NS + k * 10_000_000
        if with_clock:
            writer.write('/clock', _clock(ns), ns)
        writer.write('/a', _vector(2 * k), ns)
        writer.write('/b', _vector(2 * k + 1), ns)
    writer.close()


def _recorded(path):
    """(topic, log time, bytes) in log-time order, ties in file order: mcap's reader."""
    with open(path, 'rb') as f:
        return [(ch.topic, m.log_time, m.data)
                for _s, ch, m in make_reader(f).iter_messages(log_time_order=True)]


@pytest.fixture
def sink(ros_context):
    """A subscriber of /a, /b, /c and /clock (reliable keep-all), spun in a thread;
    ``slow[0]`` seconds of sleep in each callback make it a slow reader."""
    context = ros_context
    node = Node('sink', context=context)
    heard = []
    lock = threading.Lock()
    slow = [0.0]

    def keep(topic):
        def callback(data):
            if slow[0]:
                time.sleep(slow[0])
            with lock:
                heard.append((topic, data, time.monotonic()))
        return callback

    for topic in TOPICS + ('/c',):
        node.create_subscription(Vector3Stamped, topic, keep(topic), GRAPH_QOS, raw=True)
    node.create_subscription(Clock, '/clock', keep('/clock'), GRAPH_QOS, raw=True)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.02)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    yield context, heard, node, slow
    stop.set()
    thread.join(timeout=5)
    executor.shutdown()
    node.destroy_node()


def _wait(heard, n, timeout=20.0):
    deadline = time.monotonic() + timeout
    while len(heard) < n and time.monotonic() < deadline:
        time.sleep(0.01)
    return list(heard)


def _clock_ns(data: bytes) -> int:
    c = STORE.deserialize_cdr(data, 'rosgraph_msgs/msg/Clock').clock
    return c.sec * 10 ** 9 + c.nanosec


def test_max_rate_with_a_slow_subscriber_drops_and_reorders_nothing(tmp_path, sink):
    context, heard, _node, slow = sink
    slow[0] = 0.002      # 2 ms a message: far slower than the player publishes at 1e9
    path = tmp_path / 'b.mcap'
    _bag(path, shuffled_chunks=True)
    sent = []
    played = play(path, rate=1e9, context=context,
                  on_publish=lambda topic, ns, from_bag: sent.append((topic, ns, from_bag)))
    recorded = _recorded(path)
    assert played == len(recorded) == 300
    # The player published exactly the bag, in log-time order, ties in file order (mcap's
    # own reader is the reference), and no /clock of its own (the bag's covers every time).
    assert [(t, ns) for t, ns, _ in sent] == [
        (t, _clock_ns(d) if t == '/clock' else ns) for t, ns, d in recorded]
    assert all(from_bag for _t, _ns, from_bag in sent)
    # /clock is never behind a message just published.
    clock = None
    for topic, ns, _ in sent:
        if topic == '/clock':
            clock = ns
        else:
            assert clock is not None and clock >= ns
    got = _wait(heard, 300)
    # Every message arrives, each topic in order, bytes untouched (topics are separate DDS
    # streams, so only the per-topic order is the middleware's to keep).
    for topic in ('/clock',) + TOPICS:
        assert [d for t, d, _ in got if t == topic] == [d for t, _n, d in recorded
                                                        if t == topic]


def test_rate_paces_the_replay_and_clock_comes_whatever_the_selection(tmp_path, sink):
    context, heard, _node, _slow = sink
    _bag(tmp_path / 'b.mcap', n=50)          # 0.49 s of bag time
    began = time.monotonic()
    play(tmp_path / 'b.mcap', rate=2.0, topics=['/a'], context=context)
    elapsed = time.monotonic() - began
    got = _wait(heard, 100)
    # At rate 2 the 0.49 s take 0.245 s (plus discovery, at most ~1 s here).
    assert 0.24 <= elapsed < 4.0
    # /clock is played although --topics does not list it; /b is not.
    assert {t for t, _d, _w in got} == {'/a', '/clock'}
    a = [w for t, _d, w in got if t == '/a']
    # First to last arrival: 0.245 s of pacing; 0.1 s covers the player's sleep granularity
    # and the delivery delay of the first and last messages on a busy 2-core machine, and
    # still tells rate 2 from rate 1 (0.49 s) or unpaced (~0 s).
    assert a[-1] - a[0] == pytest.approx(0.245, abs=0.1)


def test_start_offset_and_a_clock_per_message(tmp_path, sink):
    context, heard, _node, _slow = sink
    _bag(tmp_path / 'noclock.mcap', with_clock=False)
    spans = []
    played = play(tmp_path / 'noclock.mcap', rate=1e6, start_offset_s=0.5, topics=['/b'],
                  context=context, on_start=spans.append)
    assert played == 50                       # k = 50..99
    # Announced before playing: 0.99 s of bag minus the 0.5 s skipped (1e-12: the float
    # subtraction).
    assert spans == [pytest.approx(0.49, abs=1e-12)]
    got = _wait(heard, 100)
    clocks = [_clock_ns(d) for t, d, _ in got if t == '/clock']
    # A bag without /clock gets one at each message's log time, before the message.
    assert clocks == [EPOCH_NS + k * 10_000_000 for k in range(50, 100)]


def test_clock_at_a_wall_frequency_shows_the_playback_time(tmp_path, sink):
    context, _heard, _node, _slow = sink
    path = tmp_path / 'sparse.mcap'
    writer = BagWriter(path)
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    writer.add_topic('/a', 'geometry_msgs/msg/Vector3Stamped')
    for k in range(2):                       # two messages 1 s of bag time apart
        ns = EPOCH_NS + k * 10 ** 9
        writer.write('/clock', _clock(ns), ns)
        writer.write('/a', _vector(k), ns)
    writer.close()
    sent = []
    play(path, rate=1.0, clock_hz=20.0, topics=['/a'], context=context,
         wait_for_subscribers_s=0,
         on_publish=lambda topic, ns, from_bag: sent.append((topic, ns, from_bag)))
    clocks = [ns for t, ns, _ in sent if t == '/clock']
    # The bag's own /clock is replaced: every /clock is generated.
    assert all(not b for t, _ns, b in sent if t == '/clock')
    assert [ns for t, ns, _ in sent if t == '/a'] == [EPOCH_NS, EPOCH_NS + 10 ** 9]
    # 20 Hz over the 1 s between the messages: 20 ticks; 10..30 allows a loaded machine to
    # miss half of them or the player to add the one before each message.
    between = [c for c in clocks if EPOCH_NS < c < EPOCH_NS + 10 ** 9]
    assert 10 <= len(between) <= 30
    # Playback time: increasing, never past the next message, never behind one published.
    assert clocks == sorted(set(clocks)) and clocks[-1] == EPOCH_NS + 10 ** 9
    last = None
    for topic, ns, _ in sent:
        if topic == '/clock':
            last = ns
        else:
            assert last >= ns


def test_loop_plays_again(tmp_path, sink):
    context, heard, _node, _slow = sink
    _bag(tmp_path / 'b.mcap', n=10)
    played = play(tmp_path / 'b.mcap', rate=1e6, loop=True, max_loops=3, topics=['/a'],
                  context=context)
    assert played == 60                       # 10 /a and 10 /clock, three times
    assert len([t for t, _d, _w in _wait(heard, 60) if t == '/a']) == 30


def test_remap_and_delay(tmp_path, sink):
    context, heard, _node, _slow = sink
    _bag(tmp_path / 'b.mcap', n=10)
    began = time.monotonic()
    play(tmp_path / 'b.mcap', rate=1e6, topics=['/a'], remap=['/a:=/c'], delay_s=0.3,
         context=context)
    assert time.monotonic() - began >= 0.3
    got = _wait(heard, 20)
    assert len([1 for t, _d, _w in got if t == '/c']) == 10
    assert not [1 for t, _d, _w in got if t == '/a']


def test_waits_for_a_subscriber_that_comes_late(tmp_path, ros_context):
    """The issue's case: a node started just before the player must get the first message."""
    context = ros_context
    _bag(tmp_path / 'b.mcap', n=20)
    heard = []
    holder = {}

    def late_subscriber():
        time.sleep(0.5)
        node = Node('late', context=context)
        node.create_subscription(Vector3Stamped, '/a', lambda d: heard.append(d), GRAPH_QOS,
                                 raw=True)
        holder['node'] = node
        executor = EventsExecutor(context=context)
        executor.add_node(node)
        holder['executor'] = executor
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and len(heard) < 20:
            executor.spin_once(timeout_sec=0.02)

    thread = threading.Thread(target=late_subscriber, daemon=True)
    thread.start()
    play(tmp_path / 'b.mcap', rate=1e6, topics=['/a'], context=context,
         wait_for_subscribers_s=5.0)
    thread.join(timeout=15)
    holder['executor'].shutdown()
    holder['node'].destroy_node()
    assert len(heard) == 20 and heard[0] == _vector(0)


def test_pause_and_step_through_the_services(tmp_path, sink):
    from std_srvs.srv import Trigger
    context, heard, node, _slow = sink
    _bag(tmp_path / 'b.mcap', n=20)
    clients = {name: node.create_client(Trigger, f'/rosbag2_player/{name}')
               for name in ('is_paused', 'play_next', 'resume')}
    answers = {}

    def call(name):
        future = clients[name].call_async(Trigger.Request())
        deadline = time.monotonic() + 10
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        return future.result()

    def drive(timeline):
        def run():
            for client in clients.values():
                client.wait_for_service(timeout_sec=10)
            answers['paused'] = call('is_paused').success
            answers['steps'] = [call('play_next').success for _ in range(3)]
            time.sleep(0.3)                   # paused: nothing more may come
            answers['after_steps'] = len([1 for t, _d, _w in heard if t == '/a'])
            answers['resume'] = call('resume').success
        threading.Thread(target=run, daemon=True).start()

    played = play(tmp_path / 'b.mcap', rate=1e6, topics=['/a'], exclude_topics=['/clock'],
                  start_paused=True, context=context, timeline_ready=drive)
    assert answers['paused'] is True and answers['steps'] == [True, True, True]
    assert answers['after_steps'] == 3 and answers['resume'] is True
    assert played == 20
    got = [d for t, d, _w in _wait(heard, 20) if t == '/a']
    assert got == [_vector(2 * k) for k in range(20)]
    assert not [1 for t, _d, _w in heard if t == '/clock']     # excluded explicitly


# --- the parts without ROS ------------------------------------------------------------------

class _FakeTime:
    def __init__(self):
        self.t = 100.0

    def now(self):
        return self.t

    def sleep(self, dt):
        self.t += dt


def test_timeline_rate_pause_and_step():
    clock = _FakeTime()
    timeline = Timeline(EPOCH_NS, 4.0, now=clock.now, sleep=clock.sleep)
    clock.t += 0.5                           # 0.5 s wall at rate 4: 2 s of bag
    assert timeline.playback_ns() == EPOCH_NS + 2 * 10 ** 9
    timeline.pause()
    clock.t += 10.0                          # paused: bag time stands still
    assert timeline.playback_ns() == EPOCH_NS + 2 * 10 ** 9
    assert timeline.toggle() is False        # resumed
    clock.t += 0.25
    assert timeline.playback_ns() == EPOCH_NS + 3 * 10 ** 9
    # wait() sleeps until the message is due: 1 s of bag = 0.25 s of wall at rate 4.
    before = clock.t
    assert timeline.wait(EPOCH_NS + 4 * 10 ** 9) is True
    assert clock.t - before == pytest.approx(0.25, abs=1e-9)
    # A step while paused lets exactly one message through and moves bag time to it.
    timeline.pause()
    assert timeline.request_step() is not None
    step = timeline.wait(EPOCH_NS + 60 * 10 ** 9)
    assert step is not True and step is not False
    assert timeline.playback_ns() == EPOCH_NS + 60 * 10 ** 9
    calls = []
    assert timeline.wait(EPOCH_NS + 61 * 10 ** 9,
                         stop=lambda: len(calls) > 5, tick=lambda: calls.append(1)) is False
    timeline.resume()
    assert timeline.request_step() is None   # nothing to step while running


def test_keys_toggle_and_step():
    timeline = Timeline(EPOCH_NS, 1.0)
    keys = _Keys(timeline)
    keys.handle(b' ')
    assert timeline.paused
    keys.handle(b'\x1b[C')                   # the right arrow
    keys.handle(b's')
    assert len(timeline._steps) == 2
    keys.handle(b' ')
    assert not timeline.paused


def test_keys_on_a_terminal():
    """A pseudo-terminal as stdin: the key thread reads space and s, and the terminal's
    settings come back at the end."""
    import os
    import termios
    master, slave = os.openpty()
    stream = os.fdopen(slave, 'r')
    try:
        before = termios.tcgetattr(slave)
        timeline = Timeline(EPOCH_NS, 1.0)
        keys = _Keys(timeline, stream=stream)
        assert keys.start()
        os.write(master, b' ')
        deadline = time.monotonic() + 5
        while not timeline.paused and time.monotonic() < deadline:
            time.sleep(0.01)
        assert timeline.paused
        os.write(master, b's')
        while not timeline._steps and time.monotonic() < deadline:
            time.sleep(0.01)
        assert len(timeline._steps) == 1
        keys.stop()
        assert termios.tcgetattr(slave) == before
    finally:
        stream.close()
        os.close(master)
    # Not a terminal: no key thread at all.
    import io
    assert not _Keys(Timeline(EPOCH_NS, 1.0), stream=io.StringIO()).start()


def test_selection_remap_and_progress_line():
    names = ['/clock', '/formation/leo1/state', '/formation/leo2/state', '/science/angles']
    assert select_topics(names) == names
    assert select_topics(names, regex='/formation/.*') == names[1:3]
    assert select_topics(names, topics=['/clock'], regex='/science/.*') == ['/clock', names[3]]
    assert select_topics(names, exclude_regex='.*leo2.*') == [names[0], names[1], names[3]]
    assert select_topics(names, regex='leo1') == []   # a regex matches the whole name
    with pytest.raises(InputError, match='^regex: '):
        select_topics(names, regex='(')
    with pytest.raises(InputError, match="^exclude_topics: '/nope' is not in the bag"):
        select_topics(names, exclude_topics=['/nope'])
    assert parse_remaps(['/a:=/b', 'c:=/d']) == {'/a': '/b', '/c': '/d'}
    for bad in ('/a', ':=/b', '/a:=', '/a:=b c'):
        with pytest.raises(InputError, match='^remap: '):
            parse_remaps([bad])
    line = format_progress(Progress(False, EPOCH_NS + 500_000_000, 0.5, 10.0, 7))
    assert line == ('[RUNNING]  Bag Time: 946684800.500000000  Duration: 0.500/10.000  '
                    'Messages: 7')
    assert format_progress(Progress(True, EPOCH_NS, 0, 1, 0)).startswith('[PAUSED ]')


def test_bad_options_name_the_field(tmp_path):
    _bag(tmp_path / 'b.mcap', n=10)
    for kwargs, field in (({'rate': 0.0}, 'rate'), ({'topics': ['/nope']}, 'topics'),
                          ({'start_offset_s': 5.0}, 'start_offset_s'),
                          ({'delay_s': -1.0}, 'delay_s'), ({'clock_hz': -1.0}, 'clock_hz'),
                          ({'remap': ['/nope:=/x']}, 'remap'),
                          ({'wait_for_subscribers_s': -1.0}, 'wait_for_subscribers_s'),
                          ({'exclude_regex': '.*'}, 'topics')):
        with pytest.raises(InputError, match=f'^{field}: '):
            play(tmp_path / 'b.mcap', **kwargs)


def test_cli_names_the_option_a_user_typed(tmp_path, run_cli):
    _bag(tmp_path / 'b.mcap', n=10)
    bag = str(tmp_path / 'b.mcap')
    for argv, text in (
            (['--rate', '0'], '--rate: got 0; allowed range (0, 1000000000]'),
            (['--start-offset', '5'], '--start-offset: got 5 s; allowed range [0, 0.09] s'),
            (['--delay', '-1'], '--delay: '), (['--clock', '-2'], '--clock: '),
            (['--regex', '('], '--regex: '), (['--remap', 'nope'], '--remap: '),
            (['--wait-for-subscribers', '-1'], '--wait-for-subscribers: '),
            (['--domain-id', '300'], '--domain-id: ')):
        status, out, err = run_cli(['bag', 'play', bag] + argv)
        assert status == 2 and out == '', argv
        assert err.count('\n') == 1 and err.startswith('leo bag play: ') and text in err, err


def test_a_namespaced_bag_plays_its_own_clock(tmp_path, ros_context):
    """A run recorded with ``leo sim --namespace /fa`` has its sim time on /fa/clock (its
    nodes' /clock remapped there): that is the clock the player plays (never behind a
    message), and nothing on /clock, where another formation's nodes may listen."""
    from leo_bringup.bag import LEO_METADATA
    path = tmp_path / 'ns.mcap'
    writer = BagWriter(path, chunk_size=2048)
    writer.set_metadata(LEO_METADATA, {'namespace': '/fa'})
    writer.add_topic('/fa/clock', 'rosgraph_msgs/msg/Clock')
    writer.add_topic('/fa/a', 'geometry_msgs/msg/Vector3Stamped')
    for k in range(20):
        ns = EPOCH_NS + k * 10_000_000
        writer.write('/fa/clock', _clock(ns), ns)
        writer.write('/fa/a', _vector(k), ns)
    writer.close()
    node = Node('ns_sink', context=ros_context)
    heard = {'/clock': [], '/fa/clock': []}
    for topic in heard:
        node.create_subscription(Clock, topic, lambda d, t=topic: heard[t].append(d),
                                 GRAPH_QOS, raw=True)
    executor = EventsExecutor(context=ros_context)
    executor.add_node(node)
    sent = []
    try:
        thread = threading.Thread(target=play, args=(path,), kwargs=dict(
            rate=1e6, context=ros_context,
            on_publish=lambda topic, ns, from_bag: sent.append((topic, from_bag))))
        thread.start()
        deadline = time.monotonic() + 20
        while (thread.is_alive() or len(heard['/fa/clock']) < 20) and \
                time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.02)
        thread.join(timeout=5)
        for _ in range(10):                  # anything late on /clock would show now
            executor.spin_once(timeout_sec=0.02)
    finally:
        executor.shutdown()
        node.destroy_node()
    assert [_clock_ns(d) for d in heard['/fa/clock']] == [EPOCH_NS + k * 10_000_000
                                                          for k in range(20)]
    assert heard['/clock'] == []
    assert sent.count(('/fa/clock', True)) == 20 and ('/clock', False) not in sent
