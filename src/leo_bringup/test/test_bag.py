"""The MCAP bag layer against independent readers (rosbags, mcap, mcap-ros2-support).

rosbags (an independent implementation of rosbag2 formats) must open a lone ``.mcap``,
decode every message with its own Jazzy type store, and re-serialize it to the same bytes.
"""

import re
import shutil

import pytest
import yaml
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from leo_dynamics.validation import InputError
from leo_bringup.bag import (BagWriter, QosSpec, bag_info, message_definition,
                             qos_profiles_yaml, read_messages, read_ros_messages, type_hash)

EPOCH_NS = 946684800_000000000
STORE = get_typestore(Stores.ROS2_JAZZY)


def _canonical(msg, type_name: str) -> bytes:
    """CDR with zeroed padding: rclpy's serialize_message leaves padding bytes as it finds
    them, so byte-for-byte comparisons use rosbags' serializer on the decoded message."""
    return bytes(STORE.serialize_cdr(STORE.deserialize_cdr(serialize_message(msg), type_name),
                                     type_name))


def _odometry(k: int) -> bytes:
    msg = Odometry()
    msg.header.stamp = Time(sec=946684800 + 60 * k, nanosec=0)
    msg.header.frame_id = 'eci'
    msg.child_frame_id = 'leo1'
    msg.pose.pose.position.x = 7.6e6 + k
    msg.pose.pose.orientation.w = 1.0
    msg.twist.twist.linear.y = 7.2e3 - 1e-3 * k
    return _canonical(msg, 'nav_msgs/msg/Odometry')


def _write_bag(path, n=200, chunk_size=4096):
    writer = BagWriter(path, chunk_size=chunk_size)
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock', [QosSpec(history='keep_all')])
    writer.add_topic('/formation/leo1/state', 'nav_msgs/msg/Odometry', [QosSpec()])
    writer.add_topic('/formation/leo1/maneuver', 'geometry_msgs/Vector3Stamped', [])
    for k in range(n):
        ns = EPOCH_NS + 60 * k * 1_000_000_000
        clock = Clock()
        clock.clock = Time(sec=946684800 + 60 * k, nanosec=0)
        writer.write('/clock', _canonical(clock, 'rosgraph_msgs/msg/Clock'), ns)
        writer.write('/formation/leo1/state', _odometry(k), ns)
    burn = Vector3Stamped()
    burn.header.frame_id = 'leo1/rtn'
    burn.vector.y = 0.01
    writer.write('/formation/leo1/maneuver',
                 _canonical(burn, 'geometry_msgs/msg/Vector3Stamped'), EPOCH_NS)
    return writer


def test_schema_is_the_concatenated_definition_rosbag2_writes():
    text = message_definition('nav_msgs/msg/Odometry')
    # Same layout as rosbag2's local_message_definition_source (ros2msg): the top type's
    # text first, then each dependency once, depth first, after a line of 80 '='.
    sections = re.findall(r'\n={80}\nMSG: (\S+)\n', text)
    assert sections == ['std_msgs/Header', 'builtin_interfaces/Time',
                        'geometry_msgs/PoseWithCovariance', 'geometry_msgs/Pose',
                        'geometry_msgs/Point', 'geometry_msgs/Quaternion',
                        'geometry_msgs/TwistWithCovariance', 'geometry_msgs/Twist',
                        'geometry_msgs/Vector3']
    assert text.startswith('# This represents an estimate of a position and velocity')
    assert type_hash('nav_msgs/msg/Odometry').startswith('RIHS01_')


def test_qos_yaml_is_rosbag2s_format():
    profiles = yaml.safe_load(qos_profiles_yaml([QosSpec(history='keep_all', depth=0),
                                                 QosSpec(durability='transient_local',
                                                         deadline_ns=1_500_000_000)]))
    assert len(profiles) == 2
    first, second = profiles
    assert set(first) == {'history', 'depth', 'reliability', 'durability', 'deadline',
                          'lifespan', 'liveliness', 'liveliness_lease_duration',
                          'avoid_ros_namespace_conventions'}
    assert first['history'] == 'keep_all' and first['reliability'] == 'reliable'
    assert first['lifespan'] == {'sec': 9223372036, 'nsec': 854775807}
    assert second['deadline'] == {'sec': 1, 'nsec': 500000000}
    assert second['durability'] == 'transient_local'


def test_rosbags_reads_and_reserializes_every_message(tmp_path):
    from rosbags.rosbag2 import Reader
    path = tmp_path / 'run.mcap'
    _write_bag(path).close()
    store = STORE
    count = 0
    with Reader(path) as reader:
        assert reader.message_count == 401
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types['/formation/leo1/state'] == 'nav_msgs/msg/Odometry'
        for connection, _t, raw in reader.messages():
            decoded = store.deserialize_cdr(raw, connection.msgtype)
            assert bytes(store.serialize_cdr(decoded, connection.msgtype)) == bytes(raw)
            if connection.topic == '/formation/leo1/state':
                # A second, independent decoder (rclpy's) reads the same values.
                ours = deserialize_message(bytes(raw), Odometry)
                assert ours.pose.pose.position.x == decoded.pose.pose.position.x
                assert ours.child_frame_id == decoded.child_frame_id == 'leo1'
            count += 1
    assert count == 401


def test_summary_statistics_and_metadata(tmp_path):
    from mcap.reader import make_reader
    path = tmp_path / 'run.mcap'
    _write_bag(path).close()
    with open(path, 'rb') as f:
        reader = make_reader(f)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        assert summary.statistics.message_count == 401
        assert summary.statistics.message_start_time == EPOCH_NS
        assert len(summary.chunk_indexes) > 1 and \
            {c.compression for c in summary.chunk_indexes} == {'zstd'}
        for channel in summary.channels.values():
            assert channel.message_encoding == 'cdr'
            assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        for schema in summary.schemas.values():
            assert schema.encoding == 'ros2msg' and '/msg/' in schema.name
        # The QoS metadata, topic by topic, as rosbag2 reads it: one mapping per offering
        # publisher with every key rosbag2 parses, the values each publisher offered, and
        # an empty list for a topic nobody offered.
        profiles = {ch.topic: yaml.safe_load(ch.metadata['offered_qos_profiles'])
                    for ch in summary.channels.values()}
        assert profiles['/formation/leo1/maneuver'] == []
        rosbag2_keys = {'history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
                        'liveliness', 'liveliness_lease_duration',
                        'avoid_ros_namespace_conventions'}
        infinite = {'sec': 9223372036, 'nsec': 854775807}
        for topic, history in (('/clock', 'keep_all'), ('/formation/leo1/state', 'unknown')):
            assert isinstance(profiles[topic], list) and len(profiles[topic]) == 1, topic
            offered = profiles[topic][0]
            assert set(offered) == rosbag2_keys, topic
            assert (offered['history'], offered['depth'], offered['reliability'],
                    offered['durability'], offered['liveliness']) == \
                (history, 0, 'reliable', 'volatile', 'automatic'), topic
            assert offered['deadline'] == offered['lifespan'] == infinite, topic
            assert offered['avoid_ros_namespace_conventions'] is False, topic
    info = bag_info(path)
    assert info.complete and info.message_count == 401
    assert {t.name: t.message_count for t in info.topics} == {
        '/clock': 200, '/formation/leo1/state': 200, '/formation/leo1/maneuver': 1}
    assert info.duration_s == pytest.approx(199 * 60.0)


def test_log_time_order_keeps_file_order_on_ties(tmp_path):
    path = tmp_path / 'run.mcap'
    _write_bag(path, n=5).close()
    topics = [(ch.topic, m.log_time) for _s, ch, m in read_messages(path)]
    # The maneuver was written last, logged at the epoch: ties keep file order, so it comes
    # after the clock and the state written before it at the same time.
    assert topics[:3] == [('/clock', EPOCH_NS), ('/formation/leo1/state', EPOCH_NS),
                          ('/formation/leo1/maneuver', EPOCH_NS)]
    times = [t for _topic, t in topics]
    assert times == sorted(times)


def test_decoded_values_round_trip(tmp_path):
    path = tmp_path / 'run.mcap'
    _write_bag(path, n=3).close()
    states = [msg for topic, _t, msg in read_ros_messages(path, ['/formation/leo1/state'])]
    assert [s.pose.pose.position.x for s in states] == [7.6e6, 7.6e6 + 1, 7.6e6 + 2]
    assert states[2].twist.twist.linear.y == 7.2e3 - 2e-3


def test_killed_writer_leaves_recoverable_chunks(tmp_path):
    path = tmp_path / 'run.mcap.tmp'
    writer = _write_bag(path, n=300, chunk_size=2048)
    # No close(): what a SIGKILL leaves. Every completed chunk is already in the file.
    partial = tmp_path / 'copy.mcap'
    shutil.copy(path, partial)
    recovered = list(read_messages(partial, recover=True))
    # Every finished chunk comes back whole, and nothing of the chunk still open.
    open_chunk = sum(len(flat) // 2 for flat in writer._chunk_index.values())
    assert len(writer._chunk_indexes) > 1
    assert len(recovered) == writer.message_count - open_chunk
    info = bag_info(partial)
    assert not info.complete and info.message_count == len(recovered)
    # Cut in the middle of the file as well: reading stops cleanly at the cut, with every
    # message of the chunks before it (mcap's decoder of each chunk the writer indexed
    # counts them) and no more than the cut chunk holds.
    data = partial.read_bytes()
    cut = len(data) // 2
    (tmp_path / 'cut.mcap').write_bytes(data[:cut])
    per_chunk = [(c.chunk_start_offset, c.chunk_start_offset + c.chunk_length,
                  len(_chunk_of(partial, c))) for c in writer._chunk_indexes]
    before = sum(n for _s, e, n in per_chunk if e <= cut)
    cut_chunk = sum(n for s, e, n in per_chunk if s < cut < e)
    n = len(list(read_messages(tmp_path / 'cut.mcap')))
    assert before > 0 and before <= n <= before + cut_chunk
    # A killed run's directory holds only the .tmp: naming the directory finds it.
    run_dir = tmp_path / 'run'
    run_dir.mkdir()
    shutil.copy(partial, run_dir / 'run.mcap.tmp')
    assert bag_info(run_dir).message_count == len(recovered)
    writer.close()


def test_not_a_bag_is_an_input_error(tmp_path):
    (tmp_path / 'x.mcap').write_text('hello')
    with pytest.raises(InputError, match='^bag: .*not an MCAP file'):
        bag_info(tmp_path / 'x.mcap')
    with pytest.raises(InputError, match='^bag: no such file'):
        bag_info(tmp_path / 'missing.mcap')


def _mcap_order(path):
    from mcap.reader import make_reader
    with open(path, 'rb') as f:
        return [(ch.topic, m.log_time, m.data)
                for _s, ch, m in make_reader(f).iter_messages(log_time_order=True)]


def test_chunks_that_overlap_in_time_are_merged_as_mcaps_reader_does(tmp_path):
    """Messages written up to ~10 chunks' worth out of time order (a recorder that logs at
    the header stamp of late messages): the merge must give mcap's own log-time order, ties
    in file order, reading at most the overlapping chunks at a time."""
    import random
    rng = random.Random(7)
    path = tmp_path / 'late.mcap'
    writer = BagWriter(path, chunk_size=2048)
    writer.add_topic('/formation/leo1/state', 'nav_msgs/msg/Odometry', [QosSpec()])
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock', [QosSpec()])
    for k in range(1500):
        lag = rng.choice((0, 0, 0, 60, 600, 1200))       # whole seconds: many ties
        ns = EPOCH_NS + (60 * (k // 3) - lag) * 1_000_000_000
        writer.write('/formation/leo1/state', _odometry(k), ns)
        clock = Clock()
        clock.clock = Time(sec=946684800 + 60 * (k // 3), nanosec=0)
        writer.write('/clock', _canonical(clock, 'rosgraph_msgs/msg/Clock'), ns)
    writer.close()
    assert len(writer._chunk_indexes) > 20
    ours = [(ch.topic, m.log_time, m.data) for _s, ch, m in read_messages(path)]
    assert ours == _mcap_order(path)
    # A start time skips what is before it and keeps the rest in the same order.
    later = EPOCH_NS + 3000 * 1_000_000_000
    from leo_bringup.bag import iter_bag
    assert [(ch.topic, m.log_time, m.data) for _s, ch, m in iter_bag(path, start_ns=later)] \
        == [m for m in ours if m[1] >= later]


def test_a_damaged_chunk_is_skipped_with_a_warning(tmp_path):
    """A flipped byte inside one chunk of a complete bag: that chunk fails its CRC (or its
    zstd frame) and is skipped with a warning naming it; every other message is read."""
    from mcap.reader import make_reader
    from leo_bringup.bag import iter_bag
    path = tmp_path / 'run.mcap'
    _write_bag(path, n=200, chunk_size=2048).close()
    with open(path, 'rb') as f:
        summary = make_reader(f).get_summary()
    victim = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)[3]
    data = bytearray(path.read_bytes())
    data[victim.chunk_start_offset + victim.chunk_length - 20] ^= 0xFF
    broken = tmp_path / 'flipped.mcap'
    broken.write_bytes(bytes(data))
    warnings = []
    got = [(ch.topic, m.log_time) for _s, ch, m in iter_bag(broken,
                                                           on_warning=warnings.append)]
    lost = [(ch.topic, m.log_time) for _s, ch, m in _chunk_of(path, victim)]
    assert len(warnings) == 1 and f'chunk at byte {victim.chunk_start_offset}' in warnings[0]
    assert lost and len(got) == 401 - len(lost)
    assert got == [(t, ns) for t, ns, _d in _mcap_order(path) if (t, ns) not in set(lost)]


def _chunk_of(path, index):
    from mcap.data_stream import ReadDataStream
    from mcap.reader import make_reader
    from mcap.records import Chunk, Message
    from mcap.stream_reader import breakup_chunk
    with open(path, 'rb') as f:
        try:
            channels = make_reader(f).get_summary().channels
        except Exception:  # noqa: BLE001 - a killed writer's file: mcap reads no summary
            channels = {}
        f.seek(index.chunk_start_offset + 1 + 8)
        chunk = Chunk.read(ReadDataStream(f))
    return [(None, channels.get(r.channel_id), r) for r in breakup_chunk(chunk)
            if isinstance(r, Message)]


def test_bytes_damaged_anywhere_never_give_a_traceback(tmp_path):
    """300 seeded damages of a real bag (bytes overwritten with noise, or the file cut) at
    random places: reading gives an InputError (not MCAP, header cut) or the messages up to
    the damage, with warnings, never another exception; and the messages read are a
    subsequence of the intact bag's (damage loses messages, it never invents or reorders
    them: every chunk of our writer carries a CRC, so a chunk either passes it or is
    skipped; a schema or channel record outside the chunks has none, so messages are
    compared by log time and bytes, not topic name)."""
    import random
    from leo_bringup.bag import iter_bag
    path = tmp_path / 'run.mcap'
    _write_bag(path, n=120, chunk_size=2048).close()
    intact = path.read_bytes()
    reference = [(m.log_time, m.data) for _s, _ch, m in read_messages(path)]
    position = {item: k for k, item in enumerate(reference)}
    rng = random.Random(20261215)
    broken = tmp_path / 'broken.mcap'
    refused = 0
    for _ in range(300):
        data = bytearray(intact)
        if rng.random() < 0.3:
            data = data[:rng.randrange(len(data))]
        else:
            at = rng.randrange(len(data))
            for k in range(at, min(len(data), at + rng.choice((1, 4, 16, 200)))):
                data[k] = rng.randrange(256)
        broken.write_bytes(bytes(data))
        try:
            bag_info(broken)
            got = [(m.log_time, m.data)
                   for _s, _ch, m in iter_bag(broken, on_warning=lambda text: None)]
        except InputError:
            refused += 1
            continue
        known = [position[item] for item in got if item in position]
        assert len(known) == len(got)
        assert known == sorted(known)
    assert refused < 300


def test_message_index_records_are_what_mcap_writes(tmp_path):
    # The writer packs each MessageIndex record whole; mcap's own record writer, fed the same
    # (log time, offset) pairs, must give the same bytes.
    from mcap.data_stream import RecordBuilder
    from mcap.opcode import Opcode
    from mcap.records import MessageIndex
    from leo_bringup.bag import _MESSAGE_INDEX_HEAD, _u64_array
    flat = [EPOCH_NS, 0, EPOCH_NS + 7, 123, 2 ** 64 - 1, 2 ** 40]
    builder = RecordBuilder()
    MessageIndex(channel_id=3, records=list(zip(flat[0::2], flat[1::2]))).write(builder)
    pairs = _u64_array(flat).tobytes()
    assert _MESSAGE_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + len(pairs), 3, len(pairs)) + pairs \
        == builder.end()


@pytest.mark.parametrize('chunk_size', [700, 4096, 1 << 20])
def test_write_batch_gives_the_bytes_of_one_write_per_message(tmp_path, chunk_size):
    # write_batch builds the Message records with numpy and closes chunks where write()
    # would: the same messages, cut into batches at random, must give the same file.
    import random
    rng = random.Random(chunk_size)
    topics = ['/a', '/b', '/clock']
    messages, t = [], EPOCH_NS
    for _ in range(3000):
        t += rng.choice((0, 0, 5, 1000))
        messages.append((rng.choice(topics), rng.randbytes(rng.randint(12, 300)),
                         t - rng.choice((0, 0, 3))))
    paths = []
    for name in ('one', 'batch'):
        (tmp_path / name).mkdir()
        paths.append(tmp_path / name / 'run.mcap')
    one, batch = BagWriter(paths[0], chunk_size=chunk_size), BagWriter(paths[1],
                                                                         chunk_size=chunk_size)
    for writer in (one, batch):
        for topic in topics:
            writer.add_topic(topic, 'std_msgs/msg/String')
    for topic, data, ns in messages:
        one.write(topic, data, ns)
    i = 0
    while i < len(messages):
        part = messages[i:i + rng.randint(1, 400)]
        i += len(part)
        batch.write_batch([batch.channel_id(p[0]) for p in part], [p[2] for p in part],
                          [p[1] for p in part])
    one.close()
    batch.close()
    assert one.counts == batch.counts and batch.message_count == len(messages)
    assert paths[0].read_bytes() == paths[1].read_bytes()


def test_write_batch_names_mismatched_lengths(tmp_path):
    writer = BagWriter(tmp_path / 'run.mcap')
    channel = writer.add_topic('/a', 'std_msgs/msg/String')
    with pytest.raises(ValueError, match='write_batch: 2 messages, 1 channel ids'):
        writer.write_batch([channel], [EPOCH_NS, EPOCH_NS], [b'x' * 12, b'y' * 12])
    writer.close()
