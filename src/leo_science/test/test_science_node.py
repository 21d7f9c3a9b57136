"""The science node on a private context and DDS domain: states in, stamped science out."""

import os
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from leo_bringup.domains import allocate_domain
from leo_dynamics.nodes import GRAPH_QOS, set_stamp, stamp_ns, state_topic
from leo_dynamics.validation import InputError
from leo_science.nodes import (ANGLES_TOPIC, FLUX_TOPIC, IN_BAND_TOPIC, TARGET_TOPIC,
                               line_of_sight_topic)
from leo_science.nodes.science import NodeSettings, ScienceNode
from leo_science.processor import ESTIMATES, ScienceConfig, ScienceProcessor
from leo_science.records import flux_names

NAMES = ('ref', 'leo1', 'leo2', 'leo3')
WAIT_S = 20.0  # bounded wait for discovery and delivery on a loaded 2-core machine


@pytest.fixture()
def ros_context():
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    # A DDS domain of our own for the test's lifetime: the graph runner's allocator locks a
    # free id in 1..101 (searching from the pid), so parallel tests and runs never meet.
    with allocate_domain() as lease:
        context = Context()
        rclpy.init(context=context, domain_id=lease.domain_id)
        yield context
        rclpy.try_shutdown(context=context)


def _spin_until(executor, predicate, timeout=WAIT_S):
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, 'timed out waiting for the science node'
        executor.spin_once(timeout_sec=0.02)


@pytest.mark.parametrize('every_step', [True, False])
def test_node_publishes_stamped_geometry_and_flux(ros_context, table4, every_step):
    # every_step: line of sight and in-band flags at every step; else the defaults (no line
    # of sight, flags when they change).
    t = np.arange(0.0, 86400.0, 60.0)
    states = table4.states(t)
    oracle = ScienceProcessor(ScienceConfig(surfaces=('lambertian', 'grass')))
    expected = oracle.process(t, states, accumulate=False)
    # Steps around the first in-band pass, plus night steps before it.
    first = int(np.flatnonzero(expected.scored)[0])
    steps = list(range(first - 3, first + 5))

    node = ScienceNode(ScienceProcessor(ScienceConfig(surfaces=('lambertian', 'grass'))),
                       context=ros_context, start_parameter_services=False,
                       parameter_overrides=[Parameter('batch_steps', value=3),
                                            Parameter('line_of_sight', value=every_step),
                                            Parameter('in_band_every_step', value=every_step)])
    assert node.get_parameter('use_sim_time').value is True
    source = rclpy.create_node('fake_propagator', context=ros_context,
                               start_parameter_services=False)
    pubs = {sc: source.create_publisher(Odometry, state_topic(sc), GRAPH_QOS) for sc in NAMES}
    received = {'angles': [], 'los': [], 'target': [], 'flags': [], 'flux': []}
    sink = rclpy.create_node('sink', context=ros_context, start_parameter_services=False)
    sink.create_subscription(JointState, ANGLES_TOPIC, received['angles'].append, GRAPH_QOS)
    sink.create_subscription(Vector3Stamped, line_of_sight_topic('leo2'), received['los'].append,
                             GRAPH_QOS)
    sink.create_subscription(JointState, TARGET_TOPIC, received['target'].append, GRAPH_QOS)
    sink.create_subscription(DiagnosticArray, IN_BAND_TOPIC, received['flags'].append,
                             GRAPH_QOS)
    sink.create_subscription(JointState, FLUX_TOPIC, received['flux'].append, GRAPH_QOS)
    executor = SingleThreadedExecutor(context=ros_context)
    for n in (node, source, sink):
        executor.add_node(n)
    try:
        _spin_until(executor, lambda: all(p.get_subscription_count() >= 1 for p in pubs.values())
                    and sink.count_publishers(IN_BAND_TOPIC) >= 1)
        clock = oracle.clock
        for k in steps:
            for sc in reversed(NAMES):  # any arrival order completes a step
                msg = Odometry()
                set_stamp(msg.header.stamp, clock.unix_ns(t[k]))
                msg.header.frame_id = 'eci'
                msg.child_frame_id = sc
                x, y, z = states[sc][k, :3]
                msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
                msg.pose.pose.position.z = float(z)
                pubs[sc].publish(msg)
        scored = int(expected.scored[steps].sum())
        flags = np.stack([expected.views[sc].in_band[steps] for sc in NAMES[1:]], axis=1)
        changes = [0] + [i for i in range(1, len(steps))
                         if not np.array_equal(flags[i], flags[i - 1])]
        n_flags = len(steps) if every_step else len(changes)
        _spin_until(executor, lambda: len(received['flags']) == n_flags
                    and len(received['angles']) == len(steps)
                    and len(received['los']) == (len(steps) if every_step else 0)
                    and len(received['target']) == len(steps)
                    and len(received['flux']) == scored)
        los_publishers = sink.count_publishers(line_of_sight_topic('leo2'))
    finally:
        executor.shutdown()
        for n in (node, source, sink):
            n.destroy_node()

    stamps = [clock.unix_ns(t[k]) for k in steps]
    assert [stamp_ns(m.header.stamp) for m in received['angles']] == stamps
    assert {m.header.frame_id for m in received['angles'] + received['los']} == {'brdf'}
    view = expected.views['leo2']
    # One record per step naming each value, in radians (REP 103): the node forwards the
    # processor's float64 numbers, so 1e-12 rad is rounding only.
    names = ['leo1/view_zenith', 'leo1/view_azimuth', 'leo2/view_zenith', 'leo2/view_azimuth',
             'leo3/view_zenith', 'leo3/view_azimuth', 'target/sun_zenith']
    assert all(list(m.name) == names and len(m.velocity) == len(m.effort) == 0
               for m in received['angles'])
    angles = np.array([m.position for m in received['angles']])
    np.testing.assert_allclose(angles[:, 2], view.theta[steps], rtol=0, atol=1e-12)
    np.testing.assert_allclose(angles[:, 3], view.phi[steps], rtol=0, atol=1e-12)
    np.testing.assert_allclose(angles[:, 6], view.kappa[steps], rtol=0, atol=1e-12)
    target = np.array([m.position for m in received['target']])
    assert all(list(m.name) == ['latitude', 'longitude', 'sun_zenith']
               and m.header.frame_id == 'geocentric' for m in received['target'])
    np.testing.assert_allclose(target, np.column_stack([
        expected.target_latitude, expected.target_longitude, expected.sun_zenith])[steps],
        rtol=0, atol=1e-12)
    if every_step:
        np.testing.assert_allclose([[m.vector.x, m.vector.y, m.vector.z]
                                    for m in received['los']],
                                   view.line_of_sight_brdf[steps], atol=1e-12)
    else:
        assert received['los'] == [] and los_publishers == 0
    got = [[s.level == DiagnosticStatus.OK for s in m.status] for m in received['flags']]
    shown = range(len(steps)) if every_step else changes
    np.testing.assert_array_equal(got, flags[list(shown)])
    assert [stamp_ns(m.header.stamp) for m in received['flags']] == [stamps[i] for i in shown]
    # The window straddles the start of an in-band pass: the flags do change in it.
    assert 1 < len(changes) < len(steps)
    # Flux records only on scored steps, every estimate of leo_science.flux by name; the
    # Lambertian control is exact (the formation's error is rounding, < 1e-10).
    assert 0 < scored < len(steps)
    assert all(list(m.name) == flux_names(['lambertian', 'grass']) for m in received['flux'])
    flux = [dict(zip(m.name, m.position)) for m in received['flux']]
    rows = np.flatnonzero(expected.scored[steps])
    for k, record in zip(rows, flux):
        f = expected.flux['grass']
        for estimate, suffix in zip(ESTIMATES, ('formation_error', 'placement_error',
                                                'ideal_error')):
            assert record[f'grass/{suffix}'] == f.error[estimate][steps[k]]
        assert record['grass/reference_w_m2'] == f.reference[steps[k]]
        assert record['grass/ideal_w_m2'] == f.estimate['ideal_array'][steps[k]]
    assert max(abs(r['lambertian/formation_error']) for r in flux) < 1e-10
    summary = node.summary()
    assert summary['steps'] == len(steps)
    assert summary['leo2']['samples_in_band'] == int(view.in_band[steps].sum())


def test_pending_steps_enter_the_summary_even_after_shutdown(ros_context, table4):
    from rclpy.serialization import serialize_message

    t = np.array([0.0, 60.0, 120.0])
    states = table4.states(t)
    node = ScienceNode(context=ros_context, start_parameter_services=False,
                       parameter_overrides=[Parameter('batch_steps', value=100),
                                            Parameter('surfaces', value=['lambertian'])])
    clock = node.processor.clock
    # As the executor delivers them: each state topic's subscription callback.
    deliver = {sub.topic_name: sub.callback for sub in node.subscriptions}
    for k in range(t.size):
        for sc in NAMES if k < 2 else NAMES[:3]:  # the last step stays incomplete
            msg = Odometry()
            set_stamp(msg.header.stamp, clock.unix_ns(t[k]))
            msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = \
                (float(v) for v in states[sc][k, :3])
            deliver[f'/formation/{sc}/state'](serialize_message(msg))
    assert node.processed == 0  # buffered: batch not full, timer not spun
    rclpy.try_shutdown(context=ros_context)
    assert node.summary()['steps'] == 2 and node.processed == 2 and node.published == 0
    node.destroy_node()


@pytest.mark.parametrize('settings, field', [((0, 0.02, 1), 'batch_steps'),
                                             ((30, 0.0, 1), 'flush_period_s'),
                                             ((30, 0.02, 0), 'publish_every')])
def test_bad_node_settings_name_the_parameter(settings, field):
    with pytest.raises(InputError) as err:
        NodeSettings(*settings, line_of_sight=False, in_band_every_step=False)
    assert err.value.field == field and 'allowed range' in str(err.value)


@pytest.mark.parametrize('cli_args, expected', [
    (None, True),                                               # sim time by default
    (['--ros-args', '-p', 'use_sim_time:=false'], False),       # the user's choice wins
    (['--ros-args', '-p', 'use_sim_time:=true'], True),
])
def test_the_users_use_sim_time_wins(ros_context, cli_args, expected):
    node = ScienceNode(ScienceProcessor(ScienceConfig()), context=ros_context,
                       start_parameter_services=False, cli_args=cli_args)
    try:
        assert node.get_parameter('use_sim_time').value is expected
    finally:
        node.destroy_node()
