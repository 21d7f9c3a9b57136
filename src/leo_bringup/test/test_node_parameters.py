"""Every node's parameters behave as a ROS node's: over the real parameter services (what
``ros2 param describe / set`` call) each node describes typed, ranged, read-only parameters
from its one definition (``PARAMETERS`` beside the node), refuses a read-only parameter and
an out-of-range value with a reason, and a writable one changes what the node does; a bad
start value is one line and exit 2; each package's config/*.yaml lists exactly the declared
parameters.

Each test starts one node (two for the science node's behaviour: a fake propagator and a
sink in the same executor) on its own leased DDS domain (``ros_context``), with bounded waits.
"""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from nav_msgs.msg import Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from sensor_msgs.msg import JointState
from geometry_msgs.msg import Vector3Stamped

from leo_bringup import foxglove_bridge, markers_node
from leo_bringup.domains import allocate_domain
from leo_dynamics.nodes import GRAPH_QOS, set_stamp, state_topic
from leo_dynamics.nodes import propagator
from leo_guidance.nodes import guidance
from leo_science.nodes import ANGLES_TOPIC, line_of_sight_topic
from leo_science.nodes import science

ROOT = Path(__file__).resolve().parents[3]
#: Bounded wait for discovery, a service answer or a message [s, wall clock]: they take
#: milliseconds; on the shared 2-core machine under load, a few seconds.
WAIT_S = 20.0
EPOCH_NS = 946684800 * 10 ** 9
#: node -> (module with its PARAMETERS, package, config file name)
NODES = {'propagator': (propagator, 'leo_dynamics'), 'guidance': (guidance, 'leo_guidance'),
         'science': (science, 'leo_science'), 'markers': (markers_node, 'leo_bringup'),
         'foxglove_bridge': (foxglove_bridge, 'leo_bringup')}


class _StillPropagator:
    """An integrator that stays put (the node's parameters, not its physics, are tested)."""

    def __init__(self, n: int):
        self.t = 0.0
        self.states = np.tile([7.0e6, 0.0, 0.0, 0.0, 7.5e3, 0.0], (n, 1))

    def advance(self, t_end, t_out=()):
        self.t = float(t_end)
        return np.array([self.states for _ in t_out]).reshape(len(t_out), len(self.states), 6)

    def apply_impulse(self, index, dv):
        self.states[index, 3:] += dv


def _make(name: str, context, **values):
    """The node ``name`` on ``context`` with parameter ``values`` (and what it needs to start
    without a scenario)."""
    overrides = [Parameter(k, value=v) for k, v in values.items()]
    if name == 'propagator':
        base = [Parameter('spacecraft', value=['ref', 'leo1']),
                Parameter('maneuverable', value=['leo1']), Parameter('duration_s', value=600.0)]
        return propagator.PropagatorNode(_StillPropagator(2), context=context,
                                         parameter_overrides=base + overrides)
    if name == 'guidance':
        return guidance.GuidanceNode(context=context, parameter_overrides=overrides)
    if name == 'science':
        return science.ScienceNode(context=context, parameter_overrides=overrides)
    if name == 'markers':
        return markers_node.MarkersNode(context=context, parameter_overrides=overrides)
    return foxglove_bridge.FoxgloveBridgeNode(
        context=context, parameter_overrides=[Parameter('port', value=0), *overrides])


class _Remote:
    """A parameter client of a node over its services, and the executor that spins both."""

    def __init__(self, context, node):
        import rclpy
        self.node = node
        self.client_node = rclpy.create_node('param_client', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(node)
        self.executor.add_node(self.client_node)
        self.client = AsyncParameterClient(self.client_node, node.get_fully_qualified_name())
        assert self.client.wait_for_services(timeout_sec=WAIT_S), 'no parameter services'

    def call(self, future):
        self.spin_until(future.done)
        return future.result()

    def spin_until(self, condition, timeout=WAIT_S):
        deadline = time.monotonic() + timeout
        while not condition():
            assert time.monotonic() < deadline, 'timed out'
            self.executor.spin_once(timeout_sec=0.02)

    def describe(self, names):
        return self.call(self.client.describe_parameters(names)).descriptors

    def set(self, name, value):
        return self.call(self.client.set_parameters([Parameter(name, value=value)])).results[0]

    def close(self):
        self.executor.shutdown()
        self.client_node.destroy_node()
        self.node.destroy_node()


@pytest.fixture
def remote(ros_context):
    made = []

    def start(name, **values):
        made.append(_Remote(ros_context, _make(name, ros_context, **values)))
        return made[-1]
    yield start
    for r in made:
        r.close()


def _out_of_range(param):
    """A value of the right type just outside ``param``'s range (None if it has none below
    and above, or only choices)."""
    low, low_open, high, high_open = param._bounds
    if np.isfinite(low):
        value = low if low_open else low - 1
    elif np.isfinite(high):
        value = high if high_open else high + 1
    else:
        return None
    return float(value) if param.item_type == 'double' else int(value)


@pytest.mark.parametrize('name', list(NODES))
def test_describe_set_and_refuse_over_the_parameter_services(remote, name):
    module, _package = NODES[name]
    table = module.PARAMETERS
    r = remote(name)
    names = list(table)
    # describe_parameters: exactly the descriptors built from the one definition.
    for param, got in zip(table.values(), r.describe(names)):
        want = param.descriptor()
        assert (got.name, got.type, got.read_only) == (want.name, want.type, want.read_only)
        assert got.description == want.description
        assert ('read-only' in got.description) == param.read_only
        assert got.additional_constraints == want.additional_constraints
        assert list(got.floating_point_range) == list(want.floating_point_range), param.name
        assert list(got.integer_range) == list(want.integer_range), param.name
    # A read-only parameter is refused, with the reason, and keeps its value.
    fixed = next(p for p in table.values() if p.read_only)
    before = r.node.get_parameter(fixed.name).value
    result = r.set(fixed.name, fixed.default)
    assert not result.successful and 'read-only' in result.reason, result.reason
    assert r.node.get_parameter(fixed.name).value == before
    # A wrong type is refused (rclpy's check of the descriptor's type).
    result = r.set(fixed.name, 'text' if not isinstance(fixed.default, str) else 1.5)
    assert not result.successful and result.reason
    # Out of range: refused with the range in the reason; the value stays.
    for param in table.values():
        if param.read_only or param._bounds is None or param.is_array:
            continue
        bad = _out_of_range(param)
        if bad is None:
            continue
        before = r.node.get_parameter(param.name).value
        result = r.set(param.name, bad)
        assert not result.successful, (param.name, bad)
        # Ours states the exact range; rclpy's check of the descriptor, which comes first,
        # its closed range ("Min: 1, Max: ...").
        assert param.range in result.reason or (
            'out of range' in result.reason and 'Min:' in result.reason), result.reason
        assert r.node.get_parameter(param.name).value == before
    # A writable one is accepted and holds the new value (its effect: the tests below).
    for param in table.values():
        if param.read_only:
            continue
        value = _another_allowed(param)
        result = r.set(param.name, value)
        assert result.successful, (param.name, result.reason)
        assert r.node.get_parameter(param.name).value == value


def _another_allowed(param):
    """A value other than the default that the definition allows."""
    if isinstance(param.default, bool):
        return not param.default
    if isinstance(param.default, int):
        return param.default + 1
    return param.default * 2.0 if param.default else 1.0


def test_a_writable_science_parameter_changes_what_is_published(remote, ros_context):
    """publish_every = 3 set while it runs: of the next 6 steps, steps 7 and 10 are published
    (every third, counted from the run's first); line_of_sight switched on: its topic starts."""
    import rclpy
    r = remote('science', batch_steps=1)
    source = rclpy.create_node('fake_propagator', context=ros_context)
    sink = rclpy.create_node('sink', context=ros_context)
    r.executor.add_node(source)
    r.executor.add_node(sink)
    try:
        from leo_bringup.scenario import DEFAULT_SCENARIO, load_scenario
        scenario = load_scenario(DEFAULT_SCENARIO)
        names, states = list(scenario.names), scenario.states0
        pubs = {sc: source.create_publisher(Odometry, state_topic(sc), GRAPH_QOS) for sc in names}
        angles, los = [], []
        sink.create_subscription(JointState, ANGLES_TOPIC, angles.append, GRAPH_QOS)
        sink.create_subscription(Vector3Stamped, line_of_sight_topic('leo1'), los.append,
                                 GRAPH_QOS)
        r.spin_until(lambda: all(p.get_subscription_count() == 1 for p in pubs.values())
                     and r.node.count_publishers(ANGLES_TOPIC) and
                     sink.count_publishers(ANGLES_TOPIC))

        def steps(first, n):
            for k in range(first, first + n):
                for sc, row in zip(names, states):
                    msg = Odometry()
                    set_stamp(msg.header.stamp, EPOCH_NS + 60 * k * 10 ** 9)
                    # Straight-line motion: geometry to process, not an orbit to check.
                    p, v = msg.pose.pose.position, msg.twist.twist.linear
                    p.x, p.y, p.z = (float(x) for x in row[:3] + row[3:] * 60.0 * k)
                    v.x, v.y, v.z = (float(x) for x in row[3:])
                    pubs[sc].publish(msg)
            r.spin_until(lambda: r.node.processed == first + n)

        steps(0, 6)
        r.spin_until(lambda: len(angles) == 6)
        assert not los and r.node.count_publishers(line_of_sight_topic('leo1')) == 0
        assert r.set('publish_every', 3).successful
        assert r.set('line_of_sight', True).successful
        # Its publisher is new: wait until the sink is matched, or the first samples are lost.
        r.spin_until(lambda: any(pub.topic_name.endswith(line_of_sight_topic('leo1'))
                                 and pub.get_subscription_count() == 1
                                 for pub in r.node.publishers))
        steps(6, 6)
        r.spin_until(lambda: len(angles) == 8 and len(los) == 2)
        stamps = [(m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec - EPOCH_NS) // 60e9
                  for m in angles[6:]]
        assert stamps == [6, 9]          # the 7th and the 10th step
        time.sleep(0.2)                  # nothing more is on its way
        r.executor.spin_once(timeout_sec=0.05)
        assert len(angles) == 8 and len(los) == 2
    finally:
        source.destroy_node()
        sink.destroy_node()


def test_a_writable_propagator_parameter_changes_when_it_starts(remote):
    """Waiting for 5 subscribers that will never come, the propagator starts once
    ``expected_subscribers`` is set to 0, and runs its 10 minutes to the end."""
    r = remote('propagator', autostart=True, expected_subscribers=5, controllers=[''])
    t_end = time.monotonic() + 0.5
    r.spin_until(lambda: time.monotonic() > t_end)
    assert not r.node.started
    assert r.set('expected_subscribers', 0).successful
    r.spin_until(lambda: r.node.finished)
    assert r.node.samples_published == 11 and r.node.failure is None


def test_the_burn_limit_set_while_waiting_refuses_a_larger_burn(remote, ros_context):
    """max_dv_m_s = 0.5 m/s set before the start: of a scheduled controller's two burns
    (1 m/s at 2 min, 0.2 m/s at 5 min, from a guidance node in the same executor) the first
    is rejected with the limit as its reason, the second flown."""
    import json
    burns = [{'sc': 'leo1', 'epoch_s': 120.0, 'dv_m_s': [1.0, 0.0, 0.0]},
             {'sc': 'leo1', 'epoch_s': 300.0, 'dv_m_s': [0.2, 0.0, 0.0]}]
    r = remote('propagator', autostart=False, controllers=['scheduled'])
    assert r.set('max_dv_m_s', 0.5).successful
    controller = guidance.GuidanceNode(context=ros_context, parameter_overrides=[
        Parameter('controller', value='scheduled'),
        Parameter('controller_params', value=json.dumps({'burns': burns})),
        Parameter('spacecraft', value=['ref', 'leo1']), Parameter('maneuverable', value=['leo1']),
        Parameter('duration_s', value=600.0)])
    r.executor.add_node(controller)
    try:
        r.spin_until(r.node.ready_to_start)
        r.node.start()
        r.spin_until(lambda: r.node.finished)
        assert r.node.failure is None
        assert [b.epoch_s for b in r.node.applied] == [300.0]
        assert [b.epoch_s for b in r.node.rejected] == [120.0]
        assert '0.5' in r.node.rejected[0].reason, r.node.rejected[0].reason
    finally:
        controller.destroy_node()


def test_a_writable_markers_parameter_changes_what_is_published(remote, ros_context):
    """The markers node, publish_every = 2 set after 3 samples (t = 0, 1, 2 min): of the next
    four, t = 4 and 6 min (the 5th and 7th: every other one, counted from the first) are
    drawn, with the spheres' diameter sphere_m set with it."""
    import rclpy
    from visualization_msgs.msg import MarkerArray

    from leo_dynamics.nodes import relative_topic
    from leo_science.nodes.markers import MARKERS_TOPIC
    r = remote('markers')
    source = rclpy.create_node('fake_propagator', context=ros_context)
    sink = rclpy.create_node('sink', context=ros_context)
    r.executor.add_node(source)
    r.executor.add_node(sink)
    try:
        companions = ['leo1', 'leo2', 'leo3']
        pubs = {sc: source.create_publisher(Odometry, relative_topic(sc), GRAPH_QOS)
                for sc in companions}
        drawn = []
        sink.create_subscription(MarkerArray, MARKERS_TOPIC, drawn.append, GRAPH_QOS)
        r.spin_until(lambda: all(p.get_subscription_count() == 1 for p in pubs.values())
                     and sink.count_publishers(MARKERS_TOPIC) == 1)

        def samples(first, n):
            for k in range(first, first + n):
                for j, sc in enumerate(companions):
                    msg = Odometry()
                    set_stamp(msg.header.stamp, EPOCH_NS + 60 * k * 10 ** 9)
                    msg.pose.pose.position.x = 1000.0 * (j + 1) + k
                    pubs[sc].publish(msg)
            r.spin_until(lambda: r.node.samples == first + n)

        samples(0, 3)
        r.spin_until(lambda: len(drawn) == 3)
        assert r.set('publish_every', 2).successful
        assert r.set('sphere_m', 500.0).successful
        samples(3, 4)
        r.spin_until(lambda: len(drawn) == 5)
        assert [m.markers[0].header.stamp.sec - EPOCH_NS // 10 ** 9 for m in drawn[3:]] == \
            [60 * 4, 60 * 6]
        spheres = [mk.scale.x for m in drawn for mk in m.markers if mk.type == mk.SPHERE]
        assert 200.0 in spheres and spheres[-1] == 500.0
    finally:
        source.destroy_node()
        sink.destroy_node()


@pytest.mark.parametrize('name, setting, words', [
    ('propagator', 'output_step_s:=-1.0', 'output_step_s: got -1.0; allowed range (0, inf) s'),
    ('propagator', 'output_step_s:=60', 'output_step_s: got an integer 60; expected a double'),
    ('propagator', 'zonal_degree:=1', 'zonal_degree: got 1; allowed: 0, 2, 3, 4, 5, 6'),
    ('guidance', 'rtol:=1.5', 'rtol: got 1.5; allowed range [0, 1)'),
    ('science', 'publish_every:=0', 'publish_every: got 0; allowed range [1, inf)'),
    ('science', 'surfaces:=[ocean,mud]', "surfaces[1]: got 'mud'; allowed:"),
    ('markers', 'sphere_m:=0.0', 'sphere_m: got 0.0; allowed range (0, inf) m'),
    ('foxglove_bridge', 'port:=-1', 'port: got -1; allowed range [0, 65535]'),
])
def test_a_bad_start_value_is_one_line_and_exit_2(name, setting, words):
    with allocate_domain() as lease:
        done = subprocess.run([str(ROOT / 'scripts' / 'leo'), 'node', name, '--ros-args', '-p',
                               setting], capture_output=True, text=True, timeout=120,
                              env={**_env(), 'ROS_DOMAIN_ID': str(lease.domain_id)},
                              stdin=subprocess.DEVNULL, check=False)
    assert done.returncode == 2, done.stderr
    assert 'Traceback' not in done.stderr
    assert done.stderr.count('\n') == 1, done.stderr
    assert done.stderr.startswith(f'{name}: {words}'), done.stderr


def _env() -> dict:
    import os
    return {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


@pytest.mark.parametrize('name', list(NODES))
def test_the_parameter_file_lists_exactly_the_declared_parameters(name):
    """config/<node>.yaml: every key a declared parameter (or rclpy's own use_sim_time), every
    declared parameter a key, each under a comment that is its descriptor's description."""
    module, package = NODES[name]
    path = ROOT / 'src' / package / 'config' / f'{name}.yaml'
    text = path.read_text()
    table = module.PARAMETERS
    document = yaml.safe_load(text)
    assert list(document) == ['/**']              # whatever the node's name or namespace
    assert set(document['/**']['ros__parameters']) - {'use_sim_time'} == set(table)
    comment: list[str] = []
    seen = set()
    for line in text.split('ros__parameters:', 1)[1].splitlines():
        stripped = line.strip()
        if stripped.startswith('#'):
            comment.append(stripped.lstrip('# '))
        elif line.startswith('    ') and not line.startswith('     ') and ':' in stripped:
            key = stripped.split(':', 1)[0]
            if key in table:
                assert ' '.join(comment) == table[key].text(), key
                seen.add(key)
            comment = []
    assert seen == set(table)


def test_declare_checks_start_values_and_hands_writable_ones_to_on_change(ros_context):
    """leo_dynamics.nodes.parameters.declare on a bare node, through rclpy's own
    set_parameters (what the service calls): the start check, the on-set refusals, on_change."""
    import rclpy

    from leo_dynamics.nodes.parameters import Param, ParameterTable, declare
    from leo_dynamics.validation import InputError
    table = ParameterTable(Param('step_s', 1.0, 'step', 's', '(0, inf)', read_only=False),
                           Param('name', 'a', 'a name', choices=('a', 'b')))
    made = []

    def node(**values):
        made.append(rclpy.create_node(f'n{len(made)}', context=ros_context,
                                      start_parameter_services=False,
                                      parameter_overrides=[Parameter(k, value=v)
                                                           for k, v in values.items()]))
        return made[-1]
    try:
        with pytest.raises(InputError, match=r'^step_s: got 0.0; allowed range \(0, inf\) s$'):
            declare(node(step_s=0.0), table, print)
        with pytest.raises(InputError, match=r"^name: got 'c'; allowed: a, b$"):
            declare(node(name='c'), table, print)
        with pytest.raises(ValueError, match='need an on_change'):
            declare(node(), table)
        seen = []
        n = node(step_s=2.0)
        assert declare(n, table, seen.append) == {'step_s': 2.0, 'name': 'a'}
        assert n.set_parameters([Parameter('step_s', value=3.0)])[0].successful
        assert seen == [{'step_s': 3.0}]
        refused = n.set_parameters([Parameter('step_s', value=0.0)])[0]
        assert not refused.successful and refused.reason == ('step_s: got 0.0; allowed range '
                                                             '(0, inf) s')
        refused = n.set_parameters([Parameter('name', value='b')])[0]
        assert not refused.successful and 'read-only' in refused.reason
        assert seen == [{'step_s': 3.0}] and n.get_parameter('step_s').value == 3.0
        assert n.get_parameter('name').value == 'a'
    finally:
        for m in made:
            m.destroy_node()
