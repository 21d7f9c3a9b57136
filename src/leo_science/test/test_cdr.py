"""The science node's CDR shortcuts against rclpy's own (de)serialization."""

import math
import struct

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from leo_science.nodes._cdr import (JointStateWriter, StampedTripleWriter, diagnostic_array,
                                    odometry_stamp_and_position,
                                    odometry_stamp_position_velocity,
                                    odometry_stamps_positions_velocities)
from leo_science.records import TARGET_NAMES, angle_names, flux_names


@pytest.mark.parametrize('frame, child', [('eci', 'leo1'), ('', ''), ('eci', 'ref'),
                                          ('a' * 7, 'b' * 8), ('frame_of_nine', 'x')])
def test_odometry_stamp_and_position(frame, child):
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 946684800, 123456789
    msg.header.frame_id, msg.child_frame_id = frame, child
    msg.pose.pose.position.x = -6.123456789012345e6
    msg.pose.pose.position.y = 1.0e-300
    msg.pose.pose.position.z = math.pi * 1e6
    msg.twist.twist.linear.x = 7.5e3
    stamp, x, y, z = odometry_stamp_and_position(serialize_message(msg))
    assert stamp == 946684800 * 1_000_000_000 + 123456789
    assert (x, y, z) == (msg.pose.pose.position.x, msg.pose.pose.position.y,
                         msg.pose.pose.position.z)  # bit for bit


@pytest.mark.parametrize('frame, child', [('eci', 'leo1'), ('', ''), ('a' * 7, 'b' * 8)])
def test_odometry_stamp_position_velocity(frame, child):
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 946684860, 5
    msg.header.frame_id, msg.child_frame_id = frame, child
    msg.pose.pose.position.x, msg.pose.pose.position.z = 7.0e6, -1.5e5
    msg.pose.pose.orientation.w = 1.0
    msg.pose.covariance[35] = 99.0                        # a covariance must not be read
    v = msg.twist.twist.linear
    v.x, v.y, v.z = -1.25e3, 7.5e3, math.e
    msg.twist.twist.angular.x = 42.0
    stamp, position, velocity = odometry_stamp_position_velocity(serialize_message(msg))
    assert stamp == 946684860 * 1_000_000_000 + 5
    assert position == (7.0e6, 0.0, -1.5e5) and velocity == (v.x, v.y, v.z)  # bit for bit


@pytest.mark.parametrize('msg_type', [Vector3Stamped, PointStamped])
@pytest.mark.parametrize('frame', ['brdf', 'geocentric', '', 'abc'])
def test_stamped_triple_round_trip(msg_type, frame):
    data = StampedTripleWriter(frame).serialize(946728000_500000000, 1.25, -2.5e-9, float('nan'))
    msg = deserialize_message(data, msg_type)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (946728000, 500000000)
    assert msg.header.frame_id == frame
    values = (msg.vector.x, msg.vector.y, msg.vector.z) if msg_type is Vector3Stamped else \
        (msg.point.x, msg.point.y, msg.point.z)
    assert values[:2] == (1.25, -2.5e-9) and math.isnan(values[2])
    # Same bytes as rclpy's serializer apart from padding (which rclpy leaves uninitialised).
    assert len(data) == len(serialize_message(msg))


def test_diagnostic_array_round_trip():
    statuses = [(0, 'science/leo1', 'in band', 'leo1'), (1, 'science/leo2', 'target in darkness',
                                                         'leo2'), (2, '', '', '')]
    msg = deserialize_message(diagnostic_array(946728000_000000001, statuses), DiagnosticArray)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (946728000, 1)
    assert [(s.level, s.name, s.message, s.hardware_id) for s in msg.status] == \
        [(bytes((level,)), name, text, hw) for level, name, text, hw in statuses]
    assert all(len(s.values) == 0 for s in msg.status)
    assert deserialize_message(diagnostic_array(0, []), DiagnosticArray).status == []


def test_marker_array_matches_rclpys_message_and_is_deterministic():
    # The hand serializer against rclpy's own deserializer of the same specs (every field
    # the message has), zero padding (two calls give the same bytes), and a length rclpy
    # accepts with the middleware's trailing padding.
    import numpy as np
    from visualization_msgs.msg import MarkerArray
    from leo_science.markers import Trails, formation_markers
    from leo_science.nodes.markers import serialized_marker_array, to_marker_array
    from builtin_interfaces.msg import Time
    trails = Trails()
    for k in range(5):
        trails.add('leo1', 60.0 * k, (100.0 * k, -3.5e5 + k, 2.0))
        trails.add('ref', 60.0 * k, (0.0, 0.0, 0.0))
    specs = formation_markers({'leo1': np.array([400.0, -3.5e5 + 4, 2.0])}, trails,
                              np.array([-6.6e5, 0.0, 0.0]))
    data = serialized_marker_array(specs, 946684800 * 10 ** 9 + 7)
    assert data == serialized_marker_array(specs, 946684800 * 10 ** 9 + 7)
    assert len(data) % 4 == 0
    got = deserialize_message(data, MarkerArray)
    want = to_marker_array(specs, Time(sec=946684800, nanosec=7))
    assert len(got.markers) == len(want.markers) > 5
    for g, w in zip(got.markers, want.markers):
        for field in ('ns', 'id', 'type', 'action', 'frame_locked', 'text', 'texture_resource',
                      'mesh_resource', 'mesh_use_embedded_materials'):
            assert getattr(g, field) == getattr(w, field), field
        assert (g.header.stamp.sec, g.header.stamp.nanosec, g.header.frame_id) == (
            w.header.stamp.sec, w.header.stamp.nanosec, w.header.frame_id)
        for part in ('position', 'orientation'):
            a, b = getattr(g.pose, part), getattr(w.pose, part)
            assert [a.x, a.y, a.z] == [b.x, b.y, b.z]
        assert [g.scale.x, g.scale.y, g.scale.z] == [w.scale.x, w.scale.y, w.scale.z]
        assert [g.color.r, g.color.g, g.color.b, g.color.a] == [   # float32 on the wire
            float(np.float32(c)) for c in (w.color.r, w.color.g, w.color.b, w.color.a)]
        assert [(p.x, p.y, p.z) for p in g.points] == [(p.x, p.y, p.z) for p in w.points]
    # rclpy's own serialization of the message is the same length up to the padding.
    assert len(serialize_message(want)) <= len(data) < len(serialize_message(want)) + 4


@pytest.mark.parametrize('frame, names', [
    ('brdf', angle_names(['leo1', 'leo2', 'leo3'])), ('geocentric', list(TARGET_NAMES)),
    ('', flux_names(['ocean', 'plowed-field'])), ('brdf', angle_names(['leo1'])),
    ('', []), ('abc', ['a', 'bc', 'def', 'ghij'])])
def test_joint_state_writer_matches_the_message(frame, names):
    # Against rclpy's deserializer (round trip); byte for byte against rosbags, an
    # independent CDR implementation that zeroes its padding, serializing the same
    # JointState; and against rclpy's own serialize_message, whose padding bytes are
    # uninitialised (so only the bytes that are not padding can be equal) and which reports
    # 8 bytes of slack past the message (rmw_fastrtps_cpp; rosbags refuses them).
    import numpy as np
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    values = [math.pi * (k + 1) / 7 for k in range(len(names))]
    if values:
        values[-1] = float('nan') if len(values) > 3 else -0.0
    data = JointStateWriter(frame, names).serialize(946728000_250000001, values)
    assert data == JointStateWriter(frame, names).serialize(946728000_250000001, values)
    msg = deserialize_message(data, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (946728000, 250000001)
    assert msg.header.frame_id == frame and list(msg.name) == list(names)
    assert [struct_bits(v) for v in msg.position] == [struct_bits(v) for v in values]
    assert len(msg.velocity) == len(msg.effort) == 0
    want = JointState()
    want.header.stamp.sec, want.header.stamp.nanosec = 946728000, 250000001
    want.header.frame_id, want.name, want.position = frame, list(names), values
    types = store.types
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=946728000, nanosec=250000001),
        frame_id=frame)
    independent = types['sensor_msgs/msg/JointState'](
        header=header, name=list(names), position=np.array(values, dtype=float),
        velocity=np.zeros(0), effort=np.zeros(0))
    assert data == bytes(store.serialize_cdr(independent, 'sensor_msgs/msg/JointState'))
    assert len(data) % 4 == 0
    ours = serialize_message(want)
    assert len(data) <= len(ours) <= len(data) + 8
    differ = [i for i in range(len(data)) if data[i] != ours[i]]
    assert all(data[i] == 0 for i in differ)      # padding: at most 7 bytes per alignment
    assert len(differ) <= 7 * (len(names) + 2)    # frame, names, then the float64 values


def struct_bits(value: float) -> bytes:
    import struct
    return struct.pack('<d', value)


@pytest.mark.parametrize('frame, names', [
    ('brdf', angle_names(['leo1', 'leo2', 'leo3'])), ('', flux_names(['ocean'])),
    ('abc', ['a', 'bc', 'def'])])
def test_joint_state_writer_batches_are_its_single_records_byte_for_byte(frame, names):
    # serialize_many builds a batch of steps as one array: each record must be exactly the
    # one serialize packs (the previous test checks that against two CDR implementations).
    import numpy as np
    rng = np.random.default_rng(7)
    stamps = 946728000_000000000 + np.cumsum(rng.integers(1, 120_000_000_000, 50))
    values = rng.normal(size=(50, len(names))) * 1e3
    values[3, 0] = float('nan')
    values[4, -1] = -0.0
    writer = JointStateWriter(frame, names)
    assert writer.serialize_many(stamps, values) == [
        writer.serialize(int(s), v) for s, v in zip(stamps, values.tolist())]
    assert writer.serialize_many(stamps[:0], values[:0]) == []
    with pytest.raises(struct.error):
        writer.serialize_many([2 ** 31 * 1_000_000_000], values[:1])


def _odometry(k: int, frame: str, child: str) -> bytes:
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 946684800 + 60 * k, 7 * k
    msg.header.frame_id, msg.child_frame_id = frame, child
    p, v = msg.pose.pose.position, msg.twist.twist.linear
    p.x, p.y, p.z = 7.0e6 + k / 3, -1.5e6 * k, math.pi * k
    v.x, v.y, v.z = -1.0e3 / (k + 1), 7.5e3, math.e * k
    msg.pose.covariance[35] = 99.0
    return serialize_message(msg)


@pytest.mark.parametrize('names', [[('eci', 'leo1')] * 5,                 # one layout: numpy
                                   [('eci', 'leo1'), ('eci', 'leo2')] * 3,  # same size
                                   [('eci', 'leo1'), ('a' * 7, 'b' * 8)] * 2])
def test_many_odometries_read_as_one_at_a_time(names):
    # The science node reads a batch of state messages at once; it must read the same
    # values, bit for bit, as the one-message readers, whatever the frame names.
    raws = [_odometry(k, *pair) for k, pair in enumerate(names)]
    stamps, positions, velocities = odometry_stamps_positions_velocities(raws, velocities=True)
    one = [odometry_stamp_position_velocity(raw) for raw in raws]
    assert stamps.tolist() == [o[0] for o in one]
    assert positions.tolist() == [list(o[1]) for o in one]
    assert velocities.tolist() == [list(o[2]) for o in one]
    assert odometry_stamps_positions_velocities(raws)[2] is None
    empty = odometry_stamps_positions_velocities([], velocities=True)
    assert [a.shape for a in empty] == [(0,), (0, 3), (0, 3)]
