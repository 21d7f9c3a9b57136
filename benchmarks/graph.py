"""Graph benchmark: 30 simulated days of the default scenario (controller ``none``),
recording on, against the rclpy cost of moving the same messages the way the graph moves them.

- ``graph``: :func:`leo_bringup.runner.run` on ``sun-synchronous`` with ``controller='none'``
  (4 spacecraft, J2, 60 s output, science node on, MCAP recorder on), in one process with
  the EventsExecutor. Wall time from start to finalised bag and summary. As ``leo sim``
  runs it, with its helper processes (leo_bringup.runner.use_helpers: the summary's bag
  analysis and the science node's computation on the other core), so the CPU time
  (``graph_cpu_s``, this process and its children) is reported beside the floor's, and the
  same run without them (``graph_without_helpers_wall_s``, one core like the floor).
- ``floor``: exactly the graph's transport work and no more (``floor.work`` lists it): for
  every topic of the graph's bag, a publisher sending as many messages of the same type and
  size (the bag's own serialized bytes; through ``raw_publish``, as the nodes send theirs),
  in the graph's per-step interleaving, the propagator's ``batch_steps`` (DEFAULT_BATCH_STEPS)
  steps per batch; batches paced as the propagator paces them (an ``Empty`` echo on the pace topic
  through a raw subscription, the next batch when it comes back); the graph's subscriptions:
  a raw one per recorded topic (the recorder), a raw one per state topic (the science node),
  two deserializing ``/clock`` ones (the guidance and science nodes' sim-time clocks; the
  ``none`` controller subscribes to nothing else); callbacks that only keep the message
  (a list's ``append``, as most of the recorder's and the science node's raw subscriptions
  are; the few of the graph's with a Python callback, the recorder's declarations, statuses
  and markers and the science node's last spacecraft, are appends here too, so the floor is if
  anything low; the lists are counted and emptied between slices) or, for ``/clock``, count
  it. One process,
  one EventsExecutor spun in 0.1 s slices (``spin_until_future_complete`` on a future a
  steady timer completes), as ``runner.py`` spins it. The ratio ``graph / floor`` is the
  cost of everything the graph does beyond moving messages (integration, science, writing
  MCAP, Python in the callbacks). Both share the 2 cores with whatever else runs: compare
  them within one result only. Graph and floor alternate ``REPEATS`` times; each figure is
  the best of its runs (all are in the file).
- ``executors``: the floor's rate for one simulated day under the EventsExecutor and under
  the SingleThreadedExecutor (the reason the runner uses the former).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

DAYS = 30.0
EXECUTOR_DAYS = 1.0


def _floor(bag: Path, days_fraction: float, executor_kind: str) -> dict:
    """Move the bag's traffic the way the graph moves it, with trivial callbacks."""
    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions
    from rclpy.task import Future
    from std_msgs.msg import Empty
    from leo_dynamics.nodes import CLOCK_TOPIC, GRAPH_QOS, PACE_TOPIC, raw_publish
    from leo_dynamics.nodes.propagator import DEFAULT_BATCH_STEPS
    from leo_bringup.bag import bag_info, read_messages
    from leo_bringup.domains import allocate_domain
    from leo_bringup.recorder import message_class
    from leo_bringup.runner import SLICE_S, events_executor

    info = bag_info(bag)
    steps = max(t.message_count for t in info.topics)
    # Every topic that carried messages, each sent as often as in the graph, spread evenly
    # over the steps (a topic with c messages in n steps goes out at step k when
    # floor((k + 1) c / n) > floor(k c / n)).
    topics = [t for t in info.topics if t.message_count > 0]
    sample = {}
    for _schema, channel, message in read_messages(bag):
        if channel.topic not in sample:
            sample[channel.topic] = message.data
        if len(sample) == len(topics):
            break
    n_steps = max(1, int(round(steps * days_fraction)))
    plans = [(t, int(t.message_count * days_fraction)) for t in topics]
    lease = allocate_domain()
    context = Context()
    rclpy.init(context=context, domain_id=lease.domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    work = {'recorder_raw_subscriptions': 0, 'science_raw_state_subscriptions': 0,
            'clock_deserializing_subscriptions': 0, 'pace_raw_subscriptions': 1,
            'steps_per_batch': DEFAULT_BATCH_STEPS,
            'publish': "the publisher handle's publish_raw (raw_publish), as the graph's nodes",
            'callbacks': "a list's append for every raw subscription (most of the graph's "
                         "are; its few Python ones are appends here too), emptied between "
                         "slices; a counting function for /clock",
            'spin': f'spin_until_future_complete in '
            f'{SLICE_S:g} s slices (a steady timer ends each)', 'executor': executor_kind}
    try:
        pub_node = Node('floor_pub', context=context, start_parameter_services=False)
        sub_node = Node('floor_sub', context=context, start_parameter_services=False)
        received = [0]
        kept: list[list] = []    # the raw subscriptions' lists (their append is the callback)

        def count(_msg):
            received[0] += 1

        def keeper():
            kept.append([])
            return kept[-1].append

        publishers = []
        total = published = 0
        for topic, n_messages in plans:
            cls = message_class(topic.type)
            sub_node.create_subscription(cls, topic.name, keeper(), GRAPH_QOS, raw=True)
            work['recorder_raw_subscriptions'] += 1
            subscribers = 1
            if topic.name.endswith('/state'):        # the science node: raw
                sub_node.create_subscription(cls, topic.name, keeper(), GRAPH_QOS, raw=True)
                work['science_raw_state_subscriptions'] += 1
                subscribers += 1
            elif topic.name == CLOCK_TOPIC:          # guidance's and science's sim time
                for _ in range(2):
                    sub_node.create_subscription(cls, topic.name, count, GRAPH_QOS)
                work['clock_deserializing_subscriptions'] += 2
                subscribers += 2
            publishers.append((pub_node.create_publisher(cls, topic.name, GRAPH_QOS),
                               sample[topic.name], n_messages))
            total += n_messages * subscribers
            published += n_messages
        # As the graph's nodes publish serialized messages (leo_dynamics.nodes.raw_publish).
        sends_raw = [(raw_publish(pub), data, sends) for pub, data, sends in publishers]
        pace_pub = pub_node.create_publisher(Empty, PACE_TOPIC, GRAPH_QOS)
        executor = (events_executor(context) if executor_kind == 'events'
                    else SingleThreadedExecutor(context=context))
        executor.add_node(pub_node)
        executor.add_node(sub_node)
        done = [0]
        paces = [0]

        def on_pace(_data):
            # The propagator's batch: up to 32 steps' messages, then the echo that paces
            # the next batch (by then every subscriber has taken this one).
            k0 = done[0]
            for k in range(k0, min(k0 + DEFAULT_BATCH_STEPS, n_steps)):
                for send, data, sends in sends_raw:
                    # Integer arithmetic: exactly `sends` messages over the n steps.
                    for _ in range((k + 1) * sends // n_steps - k * sends // n_steps):
                        send(data)
                done[0] = k + 1
            if done[0] < n_steps:
                paces[0] += 1
                pace_pub.publish(Empty())

        pub_node.create_subscription(Empty, PACE_TOPIC, on_pace, GRAPH_QOS, raw=True)
        deadline = time.monotonic() + 20
        while (any(p.get_subscription_count() == 0 for p, _d, _r in publishers)
               or pace_pub.get_subscription_count() == 0):
            executor.spin_once(timeout_sec=0.01)
            if time.monotonic() > deadline:
                raise RuntimeError('floor: publishers and subscribers did not match')
        future = [None]

        def end_slice():
            if future[0] is not None and not future[0].done():
                future[0].set_result(True)

        pub_node.create_timer(SLICE_S, end_slice, clock=Clock(clock_type=ClockType.STEADY_TIME))
        wall0 = time.perf_counter()
        pace_pub.publish(Empty())
        while received[0] < total:
            future[0] = Future()
            executor.spin_until_future_complete(future[0], timeout_sec=SLICE_S)
            for messages in kept:
                received[0] += len(messages)
                messages.clear()
            if time.perf_counter() - wall0 > 300:
                raise RuntimeError(f'floor: {received[0]} of {total} deliveries after 300 s')
        wall = time.perf_counter() - wall0
        executor.shutdown()
        pub_node.destroy_node()
        sub_node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
        lease.release()
    work['pace_messages'] = paces[0] + 1
    return {'executor': executor_kind, 'steps': n_steps, 'published': published,
            'received': total, 'wall_s': wall, 'published_per_s': published / wall,
            'deliveries_per_s': total / wall, 'work': work}


def _cpu_s() -> float:
    """CPU seconds of this process and its waited-for children so far."""
    import resource
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


#: Graph and floor are timed alternately this many times each; the best of each is kept
#: (the shared machine's noise only ever adds time).
REPEATS = 3


def run() -> dict:
    from leo_bringup.bag import bag_info
    from leo_bringup.runner import run as run_graph
    load_before = os.getloadavg()
    graph_walls, run_walls, floors, graph_cpus, alone_walls = [], [], [], [], []
    for _ in range(REPEATS):
        out = Path(tempfile.mkdtemp(prefix='leo-bench-graph-'))
        cpu0 = _cpu_s()
        wall0 = time.perf_counter()
        result = run_graph('sun-synchronous', days=DAYS, controller='none', out_dir=out)
        graph_walls.append(time.perf_counter() - wall0)
        graph_cpus.append(_cpu_s() - cpu0)
        run_walls.append(result.summary['wall_s'])
        info = bag_info(result.bag_path)
        cpu0 = _cpu_s()
        floors.append(_floor(result.bag_path, 1.0, 'events'))
        floors[-1]['cpu_s'] = _cpu_s() - cpu0
        alone = Path(tempfile.mkdtemp(prefix='leo-bench-graph-alone-'))
        wall0 = time.perf_counter()
        run_graph('sun-synchronous', days=DAYS, controller='none', out_dir=alone,
                  helpers=False)
        alone_walls.append(time.perf_counter() - wall0)
        for path in alone.iterdir():
            path.unlink()
        os.rmdir(alone)
        size = result.bag_path.stat().st_size
        if len(floors) == REPEATS:
            events = _floor(result.bag_path, EXECUTOR_DAYS / DAYS, 'events')
            single = _floor(result.bag_path, EXECUTOR_DAYS / DAYS, 'single')
        for path in out.iterdir():
            path.unlink()
        os.rmdir(out)
    graph_wall, run_wall = min(graph_walls), min(run_walls)
    floor = min(floors, key=lambda f: f['wall_s'])
    ratio = graph_wall / floor['wall_s']
    return {
        'scenario': 'sun-synchronous', 'days': DAYS, 'spacecraft': 4, 'output_step_s': 60.0,
        'controller': result.summary['controller'], 'science': bool(result.summary['science']),
        'repeats': REPEATS,
        'repeat_note': ('the runs share this process: a later graph run finds the modules the '
                        'first one imported (the science processor, the controllers, scipy, '
                        "numba's cache: about 0.65 s of a first run), so the best run is "
                        'usually not the first'),
        'graph_wall_s': graph_wall, 'graph_run_wall_s': run_wall,
        'graph_walls_s': graph_walls, 'graph_run_walls_s': run_walls,
        # CPU of this process and its children (the bag follower) during each graph run,
        # against the floor's (floor.cpu_s): the graph uses the second core for the
        # summary's bag analysis while it runs.
        'graph_cpus_s': graph_cpus,
        'graph_cpu_s': graph_cpus[graph_walls.index(graph_wall)],
        # The same run without the helper processes (helpers=False: one core, as the floor).
        'graph_without_helpers_walls_s': alone_walls,
        'graph_without_helpers_wall_s': min(alone_walls),
        'ratio_without_helpers_to_floor': min(alone_walls) / floor['wall_s'],
        'floor_walls_s': [f['wall_s'] for f in floors],
        # Each graph run against the floor run right after it (the host's speed drifts
        # within minutes: neighbours in time are the fairest pairs).
        'pair_ratios': [g / f['wall_s'] for g, f in zip(graph_walls, floors)],
        'messages': info.message_count, 'bag_bytes': size,
        'real_time_factor': DAYS * 86400.0 / graph_wall,
        'floor': floor, 'ratio_to_floor': ratio,
        # The summary's wall_s: from the nodes' creation to the drained graph (no imports,
        # no summary post-processing), closer to what the floor times.
        'ratio_run_to_floor': run_wall / floor['wall_s'],
        'load_average_before_after': [list(load_before), list(os.getloadavg())],
        'load_note': (f'{os.cpu_count()}-core machine, 1-minute load {load_before[0]:.2f} '
                      f'before and {os.getloadavg()[0]:.2f} after (this benchmark itself keeps '
                      f'one core busy); graph and floor ran alternately, {REPEATS} times '
                      f'each, in this run'),
        'goal_ratio_to_floor': 1.5, 'meets_ratio_goal': ratio <= 1.5,
        'goal_wall_s': 60.0, 'meets_wall_goal': graph_wall < 60.0,
        'executors': {'days': EXECUTOR_DAYS, 'events': events, 'single_threaded': single,
                      'events_speedup': single['wall_s'] / events['wall_s']},
    }
