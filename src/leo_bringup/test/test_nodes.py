"""The nodes one at a time, on a private rclpy Context and DDS domain, with fakes injected.

Every wait is bounded (``_spin_until``), so a broken node fails the test instead of hanging.
"""

import math
import time

import numpy as np
import pytest
from rclpy.experimental.events_executor import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from leo_dynamics.nodes import (GRAPH_QOS, LATCHED_QOS, horizon_topic, maneuver_topic,
                                rejected_topic, applied_topic, set_stamp, stamp_ns, state_topic)
from leo_dynamics.nodes.propagator import PropagatorNode
from leo_guidance.controllers import ControllerBase, Plan
from leo_guidance.nodes.guidance import GuidanceNode
from leo_bringup.bag import BagWriter, read_messages
from leo_bringup.recorder import RecorderNode

EPOCH_NS = 946684800 * 10 ** 9
SPACECRAFT = ['ref', 'leo1']


@pytest.fixture
def ros(ros_context):
    executor = EventsExecutor(context=ros_context)
    nodes = []
    yield ros_context, executor, nodes
    executor.shutdown()
    for node in nodes:
        node.destroy_node()


def _spin_until(executor, condition, timeout=5.0):
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f'condition not met within {timeout} s')
        executor.spin_once(timeout_sec=0.01)


class FakePropagator:
    """Straight-line motion, x = x0 + t, recording every call (no physics needed here)."""

    def __init__(self, n=2):
        self.t = 0.0
        self.base = np.tile([7.0e6, 0.0, 0.0, 0.0, 7.5e3, 0.0], (n, 1))
        self.kicks = np.zeros((n, 3))
        self.calls = []

    def _at(self, t):
        s = self.base.copy()
        s[:, 0] += t
        s[:, 3:] += self.kicks
        return s

    @property
    def states(self):
        return self._at(self.t)

    def advance(self, t_end, t_out=()):
        self.calls.append(('advance', t_end, list(t_out)))
        self.t = float(t_end)
        return np.array([self._at(t) for t in t_out]).reshape(len(t_out), -1, 6)

    def apply_impulse(self, index, dv):
        self.calls.append(('impulse', self.t, index, list(dv)))
        self.kicks[index] += dv


def _propagator(context, fake, **params):
    values = {'spacecraft': SPACECRAFT, 'maneuverable': ['leo1'], 'output_step_s': 60.0,
              'duration_s': 600.0, 'controllers': ['test'], 'controller_timeout_s': 5.0}
    values.update(params)
    return PropagatorNode(fake, context=context,
                          parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])


class Probe(Node):
    """Plays the controller's side and records what the propagator publishes."""

    def __init__(self, context):
        super().__init__('probe', context=context)
        self.states, self.applied, self.rejected, self.clock = [], [], [], []
        self.create_subscription(Odometry, state_topic('leo1'),
                                 lambda m: self.states.append(m), GRAPH_QOS)
        self.create_subscription(Clock, '/clock', lambda m: self.clock.append(m), GRAPH_QOS)
        self.create_subscription(Vector3Stamped, applied_topic('leo1'),
                                 lambda m: self.applied.append(m), GRAPH_QOS)
        self.create_subscription(DiagnosticArray, rejected_topic('leo1'),
                                 lambda m: self.rejected.append(m), GRAPH_QOS)
        self.burns = self.create_publisher(Vector3Stamped, maneuver_topic('leo1'), GRAPH_QOS)
        self.horizon = self.create_publisher(DiagnosticArray, horizon_topic('test'),
                                             LATCHED_QOS)
        self.sent = 0

    def burn(self, epoch_s, dv, frame='eci'):
        msg = Vector3Stamped()
        set_stamp(msg.header.stamp, EPOCH_NS + int(round(epoch_s * 1e9)))
        msg.header.frame_id = frame
        msg.vector.x, msg.vector.y, msg.vector.z = dv
        self.burns.publish(msg)
        self.sent += 1

    def declare(self, horizon_s):
        status = DiagnosticStatus(name='test', values=[
            KeyValue(key='horizon_s', value=repr(float(horizon_s))),
            KeyValue(key='sent_leo1', value=str(self.sent))])
        self.horizon.publish(DiagnosticArray(status=[status]))


def _connected(node, probe):
    heard = {'/clock', state_topic('leo1'), applied_topic('leo1'), rejected_topic('leo1')}
    return all(p.get_subscription_count() > 0 for p in node.publishers
               if p.topic_name in heard) and \
        probe.burns.get_subscription_count() > 0 and probe.horizon.get_subscription_count() > 0


def _started(ros):
    """A propagator on a fake integrator and a probe, connected; the propagator started."""
    context, executor, nodes = ros
    fake = FakePropagator()
    node = _propagator(context, fake)
    probe = Probe(context)
    nodes += [node, probe]
    executor.add_node(node)
    executor.add_node(probe)
    _spin_until(executor, lambda: _connected(node, probe))
    node.start()
    return fake, node, probe


def test_propagator_steps_only_to_the_declared_horizon_and_applies_burns(ros):
    executor = ros[1]
    fake, node, probe = _started(ros)
    _spin_until(executor, lambda: len(probe.states) == 1)
    # Without a horizon nothing moves: the propagator waits for the controller.
    deadline = time.monotonic() + 0.3
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
    assert len(probe.states) == 1 and fake.t == 0.0
    probe.burn(90.0, (0.0, 0.25, 0.0))
    probe.declare(150.0)
    _spin_until(executor, lambda: len(probe.states) == 3)
    executor.spin_once(timeout_sec=0.2)
    assert fake.t == 120.0 and len(probe.states) == 3     # never past the horizon
    assert ('impulse', 90.0, 1, [0.0, 0.25, 0.0]) in fake.calls
    assert [stamp_ns(m.header.stamp) for m in probe.applied] == [EPOCH_NS + 90 * 10 ** 9]
    # The state after the burn epoch carries the kick; the one before does not.
    assert probe.states[1].twist.twist.linear.y == 7.5e3
    assert probe.states[2].twist.twist.linear.y == 7.5e3 + 0.25
    # /clock went 0, 60, 90 (the burn), 120: sim time shows the burn at its epoch.
    clock_s = [(stamp_ns(m.clock) - EPOCH_NS) / 1e9 for m in probe.clock]
    assert clock_s == [0.0, 60.0, 90.0, 120.0]
    probe.declare(math.inf)
    _spin_until(executor, lambda: node.finished and len(probe.states) == 11)
    assert node.failure is None and fake.t == 600.0


@pytest.mark.parametrize('epoch_s, dv, frame, fragment', [
    (200.0, (math.nan, 0.0, 0.0), 'eci', 'not finite'),
    (200.0, (80.0, 0.0, 0.0), 'eci', 'above the limit'),
    (30.0, (0.1, 0.0, 0.0), 'eci', 'already past'),
    (200.0, (0.1, 0.0, 0.0), 'ref/rtn', 'unknown frame'),
    (9000.0, (0.1, 0.0, 0.0), 'eci', 'after the end'),
])
def test_propagator_rejects_bad_burns_and_goes_on(ros, epoch_s, dv, frame, fragment):
    executor = ros[1]
    fake, node, probe = _started(ros)
    probe.declare(60.0)
    _spin_until(executor, lambda: fake.t == 60.0)
    probe.burn(epoch_s, dv, frame)
    probe.declare(math.inf)
    _spin_until(executor, lambda: node.finished and len(probe.rejected) == 1)
    assert node.failure is None
    assert not any(c[0] == 'impulse' for c in fake.calls)
    status = probe.rejected[0].status[0]
    assert status.level == DiagnosticStatus.ERROR and fragment in status.message
    assert node.rejected[0].reason == status.message
    # The message reads back into the payload the node kept (one definition, both ways).
    from leo_dynamics.nodes.protocol import rejected_from_message
    assert repr(rejected_from_message(probe.rejected[0])) == repr(node.rejected[0])


def test_propagator_times_out_on_a_silent_controller(ros):
    context, executor, nodes = ros
    node = _propagator(context, FakePropagator(), controllers=['ghost'],
                       controller_timeout_s=0.5)
    nodes.append(node)
    executor.add_node(node)
    node.start()
    began = time.monotonic()
    _spin_until(executor, lambda: node.finished, timeout=5.0)
    waited = time.monotonic() - began
    # The watchdog looks every 0.1 s: the run ends between 0.5 s and about 0.7 s.
    assert 0.5 <= waited < 2.0
    assert 'controller timeout' in node.failure and "'ghost' declared no horizon" in node.failure


def test_autostart_waits_for_a_recorder_on_every_other_topic(ros):
    # --processes: the states' readers are not enough; /clock, the burn reports and the
    # status must have the recorder too, or their first messages never reach the bag.
    context, executor, nodes = ros
    node = _propagator(context, FakePropagator(), expected_subscribers=1,
                       expected_recorders=1)
    readers = Node('readers', context=context)
    nodes += [node, readers]
    executor.add_node(node)
    executor.add_node(readers)
    for sc in SPACECRAFT:
        readers.create_subscription(Odometry, state_topic(sc), lambda m: None, GRAPH_QOS)
    _spin_until(executor, lambda: all(p.get_subscription_count() for p in node._state_pubs))
    assert not node.ready_to_start()
    for pub in node._other_pubs():
        readers.create_subscription(pub.msg_type, pub.topic_name, lambda m: None, GRAPH_QOS,
                                    raw=True)
    _spin_until(executor, node.ready_to_start)
    assert {'/clock', '/propagator/status', '/diagnostics', '/' + rejected_topic('leo1')} <= {
        p.topic_name for p in node._other_pubs()}


class Exploding(ControllerBase):
    name = 'exploding'

    def plan(self, t_s, states, next_t_s):
        raise ZeroDivisionError('gain schedule empty')


class ShortSighted(ControllerBase):
    name = 'short-sighted'

    def plan(self, t_s, states, next_t_s):
        return Plan((), t_s)


@pytest.mark.parametrize('controller, fragment', [
    (Exploding(), 'plan() raised ZeroDivisionError: gain schedule empty'),
    (ShortSighted(), 'short of the next sample'),
])
def test_guidance_reports_a_failing_controller(ros, controller, fragment):
    context, executor, nodes = ros
    guidance = GuidanceNode(controller, context=context, parameter_overrides=[
        Parameter('spacecraft', value=SPACECRAFT), Parameter('maneuverable', value=['leo1'])])
    states = Node('states', context=context)
    heard = []
    states.create_subscription(DiagnosticArray, horizon_topic(controller.name),
                               lambda m: heard.append(m.status[0]), LATCHED_QOS)
    pubs = {sc: states.create_publisher(Odometry, state_topic(sc), GRAPH_QOS)
            for sc in SPACECRAFT}
    nodes += [guidance, states]
    executor.add_node(guidance)
    executor.add_node(states)
    _spin_until(executor, lambda: all(p.get_subscription_count() for p in pubs.values())
                and heard)
    assert heard[0].level == DiagnosticStatus.OK   # the initial declaration
    for pub in pubs.values():
        msg = Odometry()
        msg.header.stamp = Time(sec=946684800, nanosec=0)
        msg.pose.pose.position.x = 7.0e6
        msg.twist.twist.linear.y = 7.5e3
        pub.publish(msg)
    _spin_until(executor, lambda: len(heard) == 2)
    assert heard[1].level == DiagnosticStatus.ERROR and fragment in heard[1].message


def test_recorder_never_logs_at_time_zero(ros, tmp_path):
    context, executor, nodes = ros
    writer = BagWriter(tmp_path / 'r.mcap')
    recorder = RecorderNode(writer, topics=[('/clock', 'rosgraph_msgs/msg/Clock'),
                                            ('/x', 'geometry_msgs/msg/Vector3Stamped')],
                            discover=False, context=context)
    source = Node('source', context=context)
    clock_pub = source.create_publisher(Clock, '/clock', GRAPH_QOS)
    x_pub = source.create_publisher(Vector3Stamped, '/x', GRAPH_QOS)
    nodes += [recorder, source]
    executor.add_node(recorder)
    executor.add_node(source)
    _spin_until(executor, lambda: clock_pub.get_subscription_count() and
                x_pub.get_subscription_count())
    x_pub.publish(Vector3Stamped())                     # before any /clock
    _spin_until(executor, lambda: recorder.received == 1)
    clock_pub.publish(Clock(clock=Time(sec=946684800 + 5, nanosec=0)))
    # Two topics are two DDS streams with no order between them: let the clock land first.
    _spin_until(executor, lambda: recorder.received == 2)
    x_pub.publish(Vector3Stamped())
    _spin_until(executor, lambda: recorder.received == 3)
    recorder.close()
    logged = [(ch.topic, m.log_time) for _s, ch, m in read_messages(tmp_path / 'r.mcap')]
    first_clock = EPOCH_NS + 5 * 10 ** 9
    assert logged == [('/x', first_clock), ('/clock', first_clock), ('/x', first_clock)]


def test_pre_serialized_odometry_is_the_canonical_cdr():
    # The propagator publishes hand-packed CDR; rclpy must decode it to the intended fields
    # and rosbags (an independent CDR implementation) must produce the very same bytes.
    from rclpy.serialization import deserialize_message
    from rosbags.typesys import Stores, get_typestore
    from leo_dynamics.nodes import clock_cdr
    from leo_dynamics.nodes.propagator import _OdometryCdr
    store = get_typestore(Stores.ROS2_JAZZY)
    for child in ('ref', 'leo1', 'a_long_spacecraft_name'):
        row = [7.0e6 + 0.125, -1.5e6, 3.25e5, -1.0e3, 7.5e3 + 1e-9, 0.5]
        data = _OdometryCdr('eci', child).fill(946684800 + 60, 5, row)
        msg = deserialize_message(data, Odometry)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (946684860, 5)
        assert msg.header.frame_id == 'eci' and msg.child_frame_id == child
        p, q, v = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist.linear
        assert [p.x, p.y, p.z, v.x, v.y, v.z] == row
        assert (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.0, 1.0)
        assert not any(msg.pose.covariance) and not any(msg.twist.covariance)
        decoded = store.deserialize_cdr(data, 'nav_msgs/msg/Odometry')
        assert bytes(store.serialize_cdr(decoded, 'nav_msgs/msg/Odometry')) == data
    clock = deserialize_message(clock_cdr(946684800 * 10 ** 9 + 42), Clock)
    assert (clock.clock.sec, clock.clock.nanosec) == (946684800, 42)


def test_batched_odometry_and_clocks_are_the_one_at_a_time_bytes():
    # The propagator builds a batch's messages in one numpy array (fill_many, clock_messages):
    # they must be, byte for byte, what fill and clock_cdr give one sample at a time.
    import numpy as np
    from leo_dynamics.nodes import clock_cdr
    from leo_dynamics.nodes.propagator import _OdometryCdr, cdr_stamps, clock_messages
    rng = np.random.default_rng(3)
    ns = [946684800 * 10 ** 9 + k * 60_000_000_123 for k in range(37)] + [0, 2 ** 31 * 10 ** 9 - 1]
    rows = rng.normal(0.0, 7.0e6, size=(len(ns), 6))
    stamps = cdr_stamps(ns)
    template = _OdometryCdr('eci', 'a_long_spacecraft_name')
    assert template.fill_many(stamps, rows) == [
        template.fill(t // 10 ** 9, t % 10 ** 9, row) for t, row in zip(ns, rows.tolist())]
    assert clock_messages(stamps) == [clock_cdr(t) for t in ns]
