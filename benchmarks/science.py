"""Science benchmark: can the science node keep up with the propagator over a 30-day run?

Three measurements on the paper's Table 4 formation (two-body states: the science cost does
not depend on how the states were made):

- ``processor``: :class:`leo_science.processor.ScienceProcessor` over 30 days of 60 s steps
  (43 200 steps, 3 companions, the shipped scenarios' surfaces ocean, vegetation, snow), in
  batches of the node's default ``batch_steps`` (and of 30 and 120, its earlier defaults),
  and one step at a time.
- ``node``: the science node alone on one in-process EventsExecutor, fed one day of
  Odometry states by a publisher node; wall time until every step is processed and published,
  against the same publisher feeding a raw subscriber that does nothing (the rclpy floor of
  receiving those states).
- ``graph``: ``leo_bringup.runner.run`` of the sun-synchronous scenario for ``GRAPH_DAYS``
  days with and without the science node (recording on), best of two each.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
GRAPH_DAYS = 3.0
#: Batch sizes whose cost per step is also measured beside the node's default (its earlier
#: defaults).
OTHER_BATCHES = (30, 120)
SURFACES = ('ocean', 'vegetation', 'snow')


def _table4_states(t_s):
    sys.path.insert(0, str(REPO / 'src' / 'leo_science' / 'test'))
    try:
        from conftest import kepler_states
    finally:
        sys.path.pop(0)
    return kepler_states(t_s)


def _processor_rates() -> dict:
    from leo_science.processor import ScienceConfig, ScienceProcessor

    from leo_science import flux
    t = np.arange(0.0, 30 * 86400.0, 60.0)
    states = _table4_states(t)
    # The tables' set-up in an empty cache directory (computed and stored), then again from
    # the files that run stored: the same tables both times.
    setup = {}
    saved = os.environ.get('LEO_CACHE_DIR')
    with tempfile.TemporaryDirectory(prefix='leo-bench-tables-') as cache:
        os.environ['LEO_CACHE_DIR'] = cache
        try:
            for label in ('computed', 'from_cache'):
                flux.reference_table.cache_clear()
                flux.ideal_array_table.cache_clear()
                started = time.perf_counter()
                ScienceProcessor(ScienceConfig(surfaces=SURFACES))
                setup[label] = round(time.perf_counter() - started, 3)
        finally:
            if saved is None:
                os.environ.pop('LEO_CACHE_DIR', None)
            else:
                os.environ['LEO_CACHE_DIR'] = saved
            flux.reference_table.cache_clear()
            flux.ideal_array_table.cache_clear()
    from leo_science.nodes.science import PARAMETERS as SCIENCE_PARAMETERS
    default_batch = SCIENCE_PARAMETERS.defaults()['batch_steps']      # the node's default
    per_step_by_batch = {}
    for batch in (default_batch, *OTHER_BATCHES):      # best of 2 each, interleaved
        per_step_by_batch[batch] = np.inf
    for _ in range(2):
        for batch in per_step_by_batch:
            processor = ScienceProcessor(ScienceConfig(surfaces=SURFACES))
            started = time.perf_counter()
            for start in range(0, t.size, batch):
                processor.process(t[start:start + batch],
                                  {k: v[start:start + batch] for k, v in states.items()})
            per_step_by_batch[batch] = min(per_step_by_batch[batch],
                                           (time.perf_counter() - started) / t.size)
            if batch == default_batch:
                kept = processor
    processor = kept
    best = per_step_by_batch[default_batch] * t.size
    single = ScienceProcessor(ScienceConfig(surfaces=SURFACES))
    count = 300
    started = time.perf_counter()
    for k in range(count):
        single.process(t[k:k + 1], {name: v[k:k + 1] for name, v in states.items()})
    per_step_single = (time.perf_counter() - started) / count
    return {'steps': int(t.size), 'batch_steps': default_batch, 'wall_s': round(best, 3),
            'steps_per_s': round(t.size / best), 'setup_s_reference_tables': setup,
            'single_step_s': round(per_step_single, 6),
            'per_step_s_by_batch_steps': {str(k): round(v, 7)
                                          for k, v in sorted(per_step_by_batch.items())},
            'single_step_steps_per_s': round(1.0 / per_step_single),
            'summary_theta_in_band_deg': {sc: processor.summary()[sc]['theta_in_band_deg']
                                          for sc in ('leo1', 'leo2', 'leo3')}}


def _feed(publisher_node, pubs, t, states, clock, executor, done, timeout_s=120.0):
    from nav_msgs.msg import Odometry

    from leo_dynamics.nodes import set_stamp

    msg = Odometry()
    msg.header.frame_id = 'eci'
    msg.pose.pose.orientation.w = 1.0
    started = time.perf_counter()
    for k in range(t.size):
        for sc, pub in pubs.items():
            set_stamp(msg.header.stamp, clock.unix_ns(t[k]))
            msg.child_frame_id = sc
            x, y, z = states[sc][k, :3]
            msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
            msg.pose.pose.position.z = float(z)
            pub.publish(msg)
        executor.spin_once(timeout_sec=0.0)
    deadline = time.perf_counter() + timeout_s
    while not done() and time.perf_counter() < deadline:
        executor.spin_once(timeout_sec=0.01)
    return time.perf_counter() - started


def _node_rates() -> dict:
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.experimental.events_executor import EventsExecutor
    from rclpy.parameter import Parameter

    from leo_bringup.domains import allocate_domain
    from leo_dynamics.nodes import GRAPH_QOS, state_topic
    from leo_dynamics.timescales import EpochClock
    from leo_science.nodes.science import ScienceNode

    t = np.arange(0.0, 86400.0, 60.0)
    states = _table4_states(t)
    clock = EpochClock('2000-01-01T00:00:00Z')
    names = ('ref', 'leo1', 'leo2', 'leo3')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    results = {}
    with allocate_domain() as lease:
        for case in ('floor', 'science'):
            context = Context()
            rclpy.init(context=context, domain_id=lease.domain_id)
            try:
                executor = EventsExecutor(context=context)
                source = rclpy.create_node('bench_source', context=context,
                                           start_parameter_services=False)
                pubs = {sc: source.create_publisher(Odometry, state_topic(sc), GRAPH_QOS)
                        for sc in names}
                if case == 'floor':
                    received = []
                    sink = rclpy.create_node('bench_sink', context=context,
                                             start_parameter_services=False)
                    for sc in names:
                        sink.create_subscription(Odometry, state_topic(sc), received.append,
                                                 GRAPH_QOS, raw=True)
                    def done(received=received):
                        return len(received) == t.size * len(names)
                else:
                    sink = ScienceNode(context=context, start_parameter_services=False,
                                       parameter_overrides=[
                                           Parameter('surfaces', value=list(SURFACES))])
                    def done(sink=sink):
                        return sink.processed == t.size
                executor.add_node(source)
                executor.add_node(sink)
                deadline = time.perf_counter() + 20.0
                while (min(p.get_subscription_count() for p in pubs.values()) < 1
                       and time.perf_counter() < deadline):
                    executor.spin_once(timeout_sec=0.01)
                wall = _feed(source, pubs, t, states, clock, executor, done)
                results[case] = {'wall_s': round(wall, 3), 'complete': bool(done())}
                if case == 'science':
                    results[case]['messages_published'] = sink.published
                executor.shutdown()
                source.destroy_node()
                sink.destroy_node()
            finally:
                rclpy.try_shutdown(context=context)
    results['steps'] = int(t.size)
    results['ratio_to_floor'] = round(results['science']['wall_s'] / results['floor']['wall_s'],
                                      2)
    results['science_steps_per_s'] = round(t.size / results['science']['wall_s'])
    return results


def _graph_rates() -> dict:
    from leo_bringup.runner import run as run_graph

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for science in (False, True, False, True):
            key = 'with_science' if science else 'without_science'
            result = run_graph('sun-synchronous', days=GRAPH_DAYS, out_dir=Path(tmp) / key,
                               science=science)
            wall = result.summary['wall_s']
            best = out.get(key, {}).get('wall_s', np.inf)
            if wall < best:
                out[key] = {'wall_s': round(wall, 3), 'messages': result.summary['messages']}
    out['days'] = GRAPH_DAYS
    out['science_cost_ratio'] = round(out['with_science']['wall_s']
                                      / out['without_science']['wall_s'], 2)
    out['projected_30_day_with_science_s'] = round(out['with_science']['wall_s']
                                                   * 30.0 / GRAPH_DAYS, 1)
    return out


def run() -> dict:
    return {'surfaces': list(SURFACES), 'processor': _processor_rates(), 'node': _node_rates(),
            'graph': _graph_rates()}
