"""Relative topic names (issue 13): a node's namespace moves every topic it creates.

Every node of the graph is built in a namespace (no spinning: names are fixed when the
publishers, subscriptions and services are created) and each of its endpoints is checked to
lie under the namespace, except the absolute names ROS itself fixes: ``/clock`` (the time
source's), ``/diagnostics`` (the aggregator's), ``/parameter_events`` and ``/rosout`` (every
node's). The name functions, the namespace normalisation, the clock remap and the domain
leases that let formations share a domain are tested directly.
"""

import pytest

from leo_bringup.domains import allocate_domain
from leo_bringup.namespaces import in_namespace, namespace_of_topics, without_namespace
from leo_bringup.runner import (as_scenario, guidance_parameters, propagator_parameters,
                                science_parameters, _parameters)
from leo_dynamics.nodes import (CLOCK_TOPIC, DIAGNOSTICS_TOPIC, absolute, clock_remap,
                                clock_topic, normalize_namespace, state_topic)
from leo_dynamics.validation import InputError

#: The absolute names a node may use whatever its namespace.
ROS_ABSOLUTE = {CLOCK_TOPIC, DIAGNOSTICS_TOPIC, '/parameter_events', '/rosout'}
NS = '/formation_t'


def _endpoints(node) -> list[str]:
    names = [pub.topic_name for pub in node.publishers]
    names += [sub.topic_name for sub in node.subscriptions]
    names += [srv.service_name for srv in node.services]
    return names


def _graph_nodes(context, tmp_path):
    """Every node kind of a run (propagator, guidance, science, recorder, markers, replay
    source), built in :data:`NS` with its parameter services on."""
    from leo_bringup.bag import BagWriter
    from leo_bringup.markers_node import MarkersNode
    from leo_bringup.recorder import RecorderNode
    from leo_bringup.replay import Pacer
    from leo_bringup.replay_source import ReplaySource
    from leo_dynamics.nodes.propagator import PropagatorNode
    from leo_dynamics.timescales import EpochClock
    from leo_guidance.nodes.guidance import GuidanceNode
    from leo_science.nodes.science import ScienceNode
    scenario = as_scenario('sun-synchronous').with_overrides(days=0.01)
    common = {'context': context, 'namespace': NS}
    nodes = [
        PropagatorNode(parameter_overrides=_parameters(propagator_parameters(
            scenario, controller_timeout_s=30.0, max_dv_m_s=None)), **common),
        GuidanceNode(parameter_overrides=_parameters(guidance_parameters(scenario)),
                     **common),
        ScienceNode(parameter_overrides=_parameters({'use_sim_time': True,
                                                     **science_parameters(scenario)}),
                    **common),
        MarkersNode(**common),
        ReplaySource(iter(()), state_topics=[absolute(state_topic('ref'), NS)],
                     followers=['science'], pacer=Pacer(['science'], 0, 1),
                     clock=EpochClock(scenario.epoch), **common),
    ]
    writer = BagWriter(tmp_path / 'names.mcap')
    nodes.append(RecorderNode(writer, producers={'propagator': []}, discover=False,
                              formation=NS, **common))
    return nodes, writer


def test_no_node_creates_an_absolute_name_but_those_ros_fixes(ros_context, tmp_path):
    nodes, writer = _graph_nodes(ros_context, tmp_path)
    try:
        for node in nodes:
            names = _endpoints(node)
            assert names, node.get_name()
            outside = sorted(n for n in names
                             if not n.startswith(NS + '/') and n not in ROS_ABSOLUTE)
            assert outside == [], f'{node.get_name()}: {outside}'
        # The graph's own topics did move (not only rclpy's private services).
        propagator = nodes[0]
        assert absolute(state_topic('leo1'), NS) in {p.topic_name for p in propagator.publishers}
        assert f'{NS}/propagator/status' in {p.topic_name for p in propagator.publishers}
        assert DIAGNOSTICS_TOPIC in {p.topic_name for p in propagator.publishers}
    finally:
        for node in nodes:
            node.destroy_node()
        writer.close()


def test_clock_remap_moves_the_clock_of_publishers_and_time_sources(ros_context):
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    node = Node('probe', context=ros_context, namespace=NS, cli_args=clock_remap(NS),
                parameter_overrides=[Parameter('use_sim_time', value=True)])
    try:
        pub = node.create_publisher(Clock, CLOCK_TOPIC, 10)
        assert pub.topic_name == f'{NS}/clock' == clock_topic(NS)
        # The time source's subscription (use_sim_time) follows the same rule.
        assert f'{NS}/clock' in {s.topic_name for s in node.subscriptions}
        assert CLOCK_TOPIC not in {s.topic_name for s in node.subscriptions}
    finally:
        node.destroy_node()


def test_names_resolve_as_rcl_expands_them(ros_context):
    from rclpy.node import Node
    for namespace in ('', '/a', '/a/b'):
        node = Node('probe', context=ros_context, namespace=namespace)
        try:
            for topic in (state_topic('leo1'), 'propagator/status', CLOCK_TOPIC):
                assert absolute(topic, namespace) == node.resolve_topic_name(topic)
        finally:
            node.destroy_node()


def test_namespace_normalisation_and_bad_names():
    assert normalize_namespace(None) == normalize_namespace('/') == normalize_namespace('') == ''
    assert normalize_namespace('formation_a/') == '/formation_a'
    assert clock_remap('') == []
    with pytest.raises(ValueError, match='namespace'):
        normalize_namespace('bad-name')
    with pytest.raises(ValueError, match='namespace'):
        normalize_namespace('/1st')


def test_bag_topic_names_with_and_without_a_namespace():
    assert in_namespace('/formation/leo1/state', '') == '/formation/leo1/state'
    assert in_namespace('/formation/leo1/state', '/fa') == '/fa/formation/leo1/state'
    assert in_namespace(DIAGNOSTICS_TOPIC, '/fa') == DIAGNOSTICS_TOPIC
    assert without_namespace('/fa/formation/leo1/state', '/fa') == '/formation/leo1/state'
    assert namespace_of_topics(['/fa/clock', '/fa/formation/leo1/state',
                                '/fa/formation/ref/state', '/diagnostics']) == '/fa'
    assert namespace_of_topics(['/clock', '/formation/leo1/state']) == ''


def test_runs_in_different_namespaces_share_a_domain(tmp_path, monkeypatch):
    monkeypatch.setenv('LEO_DOMAIN_LOCK_DIR', str(tmp_path))
    with allocate_domain(150, '/fa'), allocate_domain(150, '/fb'):
        with pytest.raises(InputError, match='namespace /fa'):
            allocate_domain(150, '/fa')
        with pytest.raises(InputError, match='in use'):
            allocate_domain(150)       # a run without a namespace records every topic
    with allocate_domain(150):
        with pytest.raises(InputError, match='in use'):
            allocate_domain(150, '/fa')


def test_nested_namespaces_do_not_share_a_domain(tmp_path, monkeypatch):
    # A run's recorder takes every topic under its namespace: /a's would take /a/b's too.
    monkeypatch.setenv('LEO_DOMAIN_LOCK_DIR', str(tmp_path))
    with allocate_domain(151, '/a/b'):
        with pytest.raises(InputError, match='above or below'):
            allocate_domain(151, '/a')
        with pytest.raises(InputError, match='above or below'):
            allocate_domain(151, '/a/b/c')
        with allocate_domain(151, '/a/c'), allocate_domain(151, '/b'):
            pass                                  # siblings and strangers fly together
    with allocate_domain(151, '/a'):
        with pytest.raises(InputError, match='above or below'):
            allocate_domain(151, '/a/b')
    with allocate_domain(151, '/a/b'):            # everything was given back
        pass


def test_run_refuses_a_bad_namespace_before_starting(tmp_path):
    from leo_bringup.runner import run
    with pytest.raises(InputError) as err:
        run('sun-synchronous', days=0.01, out_dir=tmp_path / 'out', namespace='a-b')
    assert err.value.field == 'namespace'
    assert not (tmp_path / 'out').exists()
