"""The summary's bag readers (leo_bringup.summary._raw_messages, chunk_odometry) against
independent decoding: the mcap package's own reader and rclpy's deserializer."""

import numpy as np
import pytest
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message, serialize_message

from builtin_interfaces.msg import Time
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from leo_bringup import summary
from leo_dynamics.nodes.propagator import _OdometryCdr
from leo_bringup.bag import BagWriter, QosSpec, bag_info

EPOCH_S = 946684800
STATE = '/formation/leo1/state'
OTHER = '/formation/leo2/state'


def _odometry(k: int, child: str) -> bytes:
    # As the propagator writes them (its CDR template, padding zeroed).
    row = (7.0e6 + k, -3.0e5 * k, 1.0 / (k + 1), 7.5e3 - k * 1e-3, 0.0, np.pi * k)
    return bytes(_OdometryCdr('eci', child).fill(EPOCH_S + 60 * k, 123 * k, row))


def _bag(path, n=700, close=True, odd_child_every=0, odd_child='leo1-spare'):
    writer = BagWriter(path, chunk_size=8192)
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock', [QosSpec(history='keep_all')])
    writer.add_topic(STATE, 'nav_msgs/msg/Odometry', [QosSpec()])
    writer.add_topic(OTHER, 'nav_msgs/msg/Odometry', [QosSpec()])
    for k in range(n):
        ns = (EPOCH_S + 60 * k) * 1_000_000_000 + 123 * k
        clock = Clock()
        clock.clock = Time(sec=EPOCH_S + 60 * k, nanosec=123 * k)
        writer.write('/clock', bytes(serialize_message(clock)), ns)
        # Another child frame name changes the layout inside one topic (another length, or
        # the same length and other bytes before the pose).
        child = odd_child if odd_child_every and k % odd_child_every == 0 else 'leo1'
        writer.write(STATE, _odometry(k, child), ns)
        if k % 3 == 0:
            writer.write(OTHER, _odometry(k, 'leo2'), ns)
    if close:
        writer.close()
    return writer


def _expected(path, topic):
    with open(path, 'rb') as f:
        rows = []
        for _schema, _channel, message in make_reader(f).iter_messages(topics=[topic],
                                                                       log_time_order=False):
            msg = deserialize_message(message.data, Odometry)
            p, v = msg.pose.pose.position, msg.twist.twist.linear
            rows.append((msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec,
                         (p.x, p.y, p.z, v.x, v.y, v.z)))
    return rows


@pytest.mark.parametrize('odd_child_every, odd_child', [(0, ''), (5, 'leo1-spare'), (5, 'leo9')])
def test_odometry_blocks_equal_the_decoded_messages(tmp_path, monkeypatch, odd_child_every,
                                                    odd_child):
    # Exact equality: the columns are the messages' own float64 bytes.
    path = tmp_path / 'run.mcap'
    _bag(path, odd_child_every=odd_child_every, odd_child=odd_child)
    info = bag_info(path)
    # Read as columns (each record's own frame-id lengths), never message by message.
    monkeypatch.setattr(summary, '_odometry_rows', lambda _m: 1 / 0)
    got = {STATE: ([], []), OTHER: ([], [])}
    for records, by_topic in summary._indexed_chunks(info, [STATE, OTHER]):
        for topic, offsets in by_topic.items():
            stamps, rows = summary.chunk_odometry(records, offsets)
            got[topic][0].extend(stamps.tolist())
            got[topic][1].extend(map(tuple, rows.tolist()))
    for topic in (STATE, OTHER):
        expected = _expected(path, topic)
        assert got[topic][0] == [ns for ns, _row in expected]
        assert got[topic][1] == [row for _ns, row in expected]


def test_raw_messages_are_the_files_messages_in_file_order(tmp_path):
    path = tmp_path / 'run.mcap'
    _bag(path, odd_child_every=7)
    info = bag_info(path)
    with open(path, 'rb') as f:
        expected = [(channel.topic, message.data) for _s, channel, message in
                    make_reader(f).iter_messages(topics=['/clock', OTHER],
                                                 log_time_order=False)]
    got = [(topic, data) for _s, topic, data in summary._raw_messages(info, ['/clock', OTHER])]
    assert got == expected
    assert list(summary._raw_messages(info, ['/nothing'])) == []


def test_a_killed_runs_bag_is_read_without_indexes(tmp_path):
    path = tmp_path / 'run.mcap.tmp'
    writer = _bag(path, close=False)
    info = bag_info(path)
    assert not info.complete
    messages = [data for _s, topic, data in summary._raw_messages(info, [STATE])]
    stamps = summary._odometry_rows(messages)[0].tolist()
    # Every finished chunk's messages (the open chunk's are not in the file yet).
    assert 0 < len(stamps) <= writer.counts[STATE]
    expected = [EPOCH_S * 1_000_000_000 + k * (60 * 1_000_000_000 + 123)
                for k in range(len(stamps))]
    assert stamps == expected


def test_a_chunks_angles_and_states_read_together_equal_each_message_read_alone(
        tmp_path, monkeypatch):
    """RunSeriesBuilder.add_chunk (the states of every spacecraft decoded at once, the view
    zenith angles as columns) against the same builder fed one message at a time
    (add_states of one row, add_message), on a bag whose angles are rclpy-serialized
    JointStates with a stretch of another layout (another frame id, the names in another
    order) that the column reader must leave to the one-by-one path: the same series, bit
    for bit."""
    from sensor_msgs.msg import JointState
    from leo_bringup.bag import read_messages
    from leo_bringup.scenario import load_scenario
    scenario = load_scenario('sun-synchronous').with_overrides(days=0.25, controller='none')
    companions = list(scenario.maneuverable)
    names = [f'{sc}/{q}' for sc in companions for q in ('view_zenith', 'view_azimuth')]
    path = tmp_path / 'run.mcap'
    writer = BagWriter(path, chunk_size=4096)
    writer.add_topic('/science/angles', 'sensor_msgs/msg/JointState', [QosSpec()])
    for sc in scenario.names:
        writer.add_topic(f'/formation/{sc}/state', 'nav_msgs/msg/Odometry', [QosSpec()])
    rng = np.random.default_rng(7)
    for k in range(360):
        sec, nanosec = EPOCH_S + 60 * k, 0
        ns = sec * 1_000_000_000
        for sc in scenario.names:
            row = tuple(rng.normal(size=6) * 1e6)
            writer.write(f'/formation/{sc}/state',
                         bytes(_OdometryCdr('eci', sc).fill(sec, nanosec, row)), ns)
        odd = 150 <= k < 170
        msg = JointState(name=names[::-1] if odd else names,
                         position=rng.uniform(0.0, 1.5, len(names)).tolist())
        msg.header.stamp = Time(sec=sec, nanosec=nanosec)
        msg.header.frame_id = 'odd' if odd else ''
        writer.write('/science/angles', bytes(serialize_message(msg)), ns)
    writer.close()

    columns = []
    real = summary.RunSeriesBuilder._add_angle_columns

    def counted(self, records, offsets):
        columns.append(real(self, records, offsets))
        return columns[-1]
    monkeypatch.setattr(summary.RunSeriesBuilder, '_add_angle_columns', counted)
    chunked = summary.read_run_series(path, scenario, means=False)
    assert True in columns and False in columns      # both paths taken

    alone = summary.RunSeriesBuilder(scenario, means=False)
    for schema, channel, message in read_messages(path):
        if channel.topic in alone.state_topics:
            stamp, row = summary.odometry_state(message.data)
            alone.add_states(channel.topic, np.array([stamp]), np.array([row]))
        else:
            alone.add_message(schema, channel.topic, message.data)
    expected = alone.finish()
    assert chunked.t_s.tobytes() == expected.t_s.tobytes()
    assert chunked.states.tobytes() == expected.states.tobytes()
    assert chunked.angles.keys() == expected.angles.keys() and chunked.angles
    for sc, (t, theta, in_band) in chunked.angles.items():
        assert t.size == 360
        for got, want in zip((t, theta, in_band), expected.angles[sc]):
            assert got.tobytes() == want.tobytes(), sc
