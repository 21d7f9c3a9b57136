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
