"""The formation's markers in ref/rtn: the pure builder, checked against the library's own
geometry and frames, and the node on a real (leased, localhost) ROS domain."""

import math
import time

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from visualization_msgs.msg import Marker, MarkerArray

from leo_dynamics.constants import DEFAULT_EARTH
from leo_dynamics.frames import relative_state_rtn
from leo_dynamics.nodes import GRAPH_QOS, relative_topic, set_stamp, state_topic
from leo_science.geometry import TOP_OF_ATMOSPHERE_ALTITUDE, view_geometry

from leo_science.markers import (DecimatedTrails, Trails, formation_markers, orbit_period_s,
                                 target_rtn)
from leo_bringup.markers_node import MarkersNode
from leo_science.nodes.markers import MARKERS_FRAME, MARKERS_TOPIC, to_marker_array

#: A near-circular 700 km reference and a companion a few km away (m, m/s, eci).
REF = np.array([7.078e6, 1.0e3, -2.0e3, 1.0, 7.50e3, 0.6e3])
LEO1 = REF + [1.2e3, -3.5e3, 2.1e3, 0.4, -0.2, 0.1]


def test_target_is_the_view_geometry_target_in_the_reference_rtn_frame():
    """target_rtn against an independent path: leo_science's own target in eci, carried into
    ref/rtn by leo_dynamics' frame transform. 1 mm: both are a few additions of 7e6 m
    numbers (rounding ~1e-9 m), so 1 mm catches any sign, axis or radius mistake."""
    view = view_geometry(REF[:3], LEO1[:3], [1.0, 0.0, 0.0])
    target_eci = np.concatenate([view.target_eci[0], REF[3:]])
    expected = relative_state_rtn(REF, target_eci)[:3]
    got = target_rtn(REF[:3], DEFAULT_EARTH.radius, TOP_OF_ATMOSPHERE_ALTITUDE)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-3)


def test_orbit_period_is_keplers():
    """A circular orbit's period is 2 pi sqrt(r^3 / mu) (Kepler's third law), to 1e-12."""
    mu, r = DEFAULT_EARTH.mu, 7.0e6
    v = math.sqrt(mu / r)
    assert orbit_period_s([r, 0, 0], [0, v, 0], mu) == pytest.approx(
        2 * math.pi * math.sqrt(r ** 3 / mu), rel=1e-12)
    assert orbit_period_s([r, 0, 0], [0, 2 * v, 0], mu) == math.inf   # hyperbolic


def test_trails_keep_exactly_the_last_window():
    trails = Trails(trail_s=300.0)
    for k in range(20):
        trails.add('leo1', 60.0 * k, [k, 0, 0])
    # Stamps 840..1140 s: the six samples within 300 s of the newest, oldest first.
    np.testing.assert_array_equal(trails.points('leo1')[:, 0], np.arange(14, 20))
    assert trails.points('leo2').shape == (0, 3)


def test_decimated_trails_keep_the_newest_point_and_at_most_the_limit():
    trails = Trails()
    for k in range(110):                      # an orbit of 60 s steps
        trails.add('leo1', 60.0 * k, (float(k), 0.0, 0.0))
    drawn = DecimatedTrails(trails, 60).points('leo1')[:, 0]
    # Every 2nd point counted back from the newest: 109, 107, ..., 1 (55 points).
    assert drawn.tolist() == list(range(1, 110, 2))
    assert DecimatedTrails(trails, 200).points('leo1').shape == (110, 3)   # nothing dropped
    assert DecimatedTrails(trails, 60).points('leo2').shape == (0, 3)


def test_formation_markers_place_spheres_trails_and_lines_of_sight():
    trails = Trails()
    for k in range(3):
        trails.add('leo1', 60.0 * k, [100.0 * k, 0, 0])
    target = np.array([-650e3, 0.0, 0.0])
    specs = formation_markers({'leo1': [200.0, 5.0, -3.0], 'leo2': [0.0, -4e3, 0.0]},
                              trails, target, sphere_m=150.0)
    by = {(s.ns, s.id): s for s in specs}
    names = sorted(['ref', 'leo1', 'leo2'])
    for k, sc in enumerate(names):
        assert by[('label', k)].text == sc
    np.testing.assert_array_equal(by[('spacecraft', names.index('ref'))].points, [[0, 0, 0]])
    np.testing.assert_array_equal(by[('spacecraft', names.index('leo1'))].points,
                                  [[200.0, 5.0, -3.0]])
    assert by[('spacecraft', 0)].size == 150.0
    np.testing.assert_array_equal(by[('trail', names.index('leo1'))].points[:, 0], [0, 100, 200])
    assert ('trail', names.index('leo2')) not in by          # one point is no line
    los = by[('line_of_sight', names.index('leo2'))].points
    np.testing.assert_array_equal(los, [[0.0, -4e3, 0.0], target])
    assert ('line_of_sight', names.index('ref')) not in by   # the reference observes nothing
    np.testing.assert_array_equal(by[('target', 0)].points, [target])
    assert {s.ns for s in specs} <= {'spacecraft', 'trail', 'label', 'target', 'line_of_sight'}
    # Without a target: no target marker and no lines of sight.
    assert not {s.ns for s in formation_markers({'leo1': [1, 2, 3]})} & {'target',
                                                                        'line_of_sight'}


def test_marker_array_message_carries_the_specs():
    from builtin_interfaces.msg import Time
    specs = formation_markers({'leo1': [1.0, 2.0, 3.0]}, None, [-5.0, 0.0, 0.0])
    msg = to_marker_array(specs, Time(sec=946684800, nanosec=5))
    assert len(msg.markers) == len(specs)
    for spec, m in zip(specs, msg.markers, strict=True):
        assert m.header.frame_id == MARKERS_FRAME and m.header.stamp.nanosec == 5
        assert (m.ns, m.id, m.action) == (spec.ns, spec.id, Marker.ADD)
        if spec.kind == 'line_strip':
            assert m.type == Marker.LINE_STRIP
            assert [(p.x, p.y, p.z) for p in m.points] == [tuple(p) for p in spec.points]
        else:
            assert (m.pose.position.x, m.pose.position.y, m.pose.position.z) == tuple(
                spec.points[0])


def _odometry(frame, child, xyz, vel, t_s):
    msg = Odometry()
    set_stamp(msg.header.stamp, int((946684800 + t_s) * 1e9))
    msg.header.frame_id, msg.child_frame_id = frame, child
    p, v = msg.pose.pose.position, msg.twist.twist.linear
    p.x, p.y, p.z = (float(c) for c in xyz)
    v.x, v.y, v.z = (float(c) for c in vel)
    msg.pose.pose.orientation.w = 1.0
    return msg


def test_markers_node_publishes_one_array_per_complete_sample(ros_context):
    """Fed the reference's state and two companions' relative states at three stamps, the
    node publishes three arrays (one per complete sample, none for a half one), stamped with
    the sample, with leo1's sphere at its relative position and leo1's trail growing."""
    node = MarkersNode(context=ros_context, parameter_overrides=[
        Parameter('spacecraft', value=['ref', 'leo1', 'leo2'])])
    feeder = Node('markers_test_feeder', context=ros_context)
    ref_pub = feeder.create_publisher(Odometry, state_topic('ref'), GRAPH_QOS)
    rel_pubs = {sc: feeder.create_publisher(Odometry, relative_topic(sc), GRAPH_QOS)
                for sc in ('leo1', 'leo2')}
    received: list[MarkerArray] = []
    feeder.create_subscription(MarkerArray, MARKERS_TOPIC, received.append, GRAPH_QOS)
    executor = SingleThreadedExecutor(context=ros_context)
    for n in (node, feeder):
        executor.add_node(n)

    def spin_until(condition, timeout=10.0):
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, 'timed out'
            executor.spin_once(timeout_sec=0.02)

    try:
        spin_until(lambda: all(p.get_subscription_count() for p in rel_pubs.values())
                   and ref_pub.get_subscription_count() and node._pub.get_subscription_count())
        for k in range(3):
            ref_pub.publish(_odometry('eci', 'ref', REF[:3], REF[3:], 60.0 * k))
            rel_pubs['leo1'].publish(_odometry('ref/rtn', 'leo1', [100.0 * k, 1.0, 2.0],
                                               [0, 0, 0], 60.0 * k))
            rel_pubs['leo2'].publish(_odometry('ref/rtn', 'leo2', [0, -4e3, 0], [0, 0, 0],
                                               60.0 * k))
            spin_until(lambda k=k: len(received) == k + 1)
        rel_pubs['leo1'].publish(_odometry('ref/rtn', 'leo1', [9, 9, 9], [0, 0, 0], 180.0))
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.02)
        assert len(received) == 3
        last = received[-1]
        assert last.markers[0].header.stamp.sec == 946684800 + 120
        by = {(m.ns, m.id): m for m in last.markers}
        leo1 = sorted(['ref', 'leo1', 'leo2']).index('leo1')
        sphere = by[('spacecraft', leo1)].pose.position
        assert (sphere.x, sphere.y, sphere.z) == (200.0, 1.0, 2.0)
        assert [p.x for p in by[('trail', leo1)].points] == [0.0, 100.0, 200.0]
        target = by[('target', 0)].pose.position
        assert target.x == pytest.approx(DEFAULT_EARTH.radius + TOP_OF_ATMOSPHERE_ALTITUDE
                                         - np.linalg.norm(REF[:3]), abs=1e-6)
        # The default trail is one orbit of the reference.
        assert node.trails.trail_s == pytest.approx(
            orbit_period_s(REF[:3], REF[3:], DEFAULT_EARTH.mu))
    finally:
        executor.shutdown()
        feeder.destroy_node()
        node.destroy_node()


def test_markers_node_refuses_bad_parameters(ros_context):
    with pytest.raises(ValueError, match='trail_s'):
        MarkersNode(context=ros_context,
                    parameter_overrides=[Parameter('trail_s', value=-1.0)])
    with pytest.raises(ValueError, match='companion'):
        MarkersNode(context=ros_context,
                    parameter_overrides=[Parameter('spacecraft', value=['ref'])])


def test_positions_rtn_are_the_relative_states_and_batch_independent():
    # Against leo_dynamics.frames.relative_state_rtn (the propagator's relative topic) to
    # 1e-9 m on 10 km offsets (a different order of the same floating-point operations), and
    # bit for bit whatever batch a step is in.
    from leo_dynamics.frames import relative_state_rtn
    from leo_science.markers import positions_rtn
    rng = np.random.default_rng(3)
    r_ref = rng.normal(size=(50, 3)) * 7.0e6
    v_ref = np.cross(r_ref, rng.normal(size=(50, 3)))
    v_ref *= 7.5e3 / np.linalg.norm(v_ref, axis=1, keepdims=True)
    r_sc = r_ref + rng.normal(size=(50, 3)) * 1.0e4
    got = positions_rtn(r_ref, v_ref, r_sc)
    want = relative_state_rtn(np.hstack([r_ref, v_ref]),
                              np.hstack([r_sc, v_ref])[:, None, :])[:, 0, :3]
    assert np.max(np.abs(got - want)) < 1e-9
    for k in (0, 7, 49):
        assert np.array_equal(positions_rtn(r_ref[k:k + 1], v_ref[k:k + 1], r_sc[k:k + 1])[0],
                              got[k])
