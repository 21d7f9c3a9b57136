"""One way of running the graph: each node in its own process on the run's domain
(:func:`leo_bringup.runner.run` with ``processes=True``, ``leo sim --processes``).

The parent starts the recorder, guidance, science and propagator processes
(``python -m leo_bringup.processes --child ROLE --spec FILE``), shows the propagator's
progress, and at the end waits for the science process and the recorder to work off what
they have not yet taken before stopping them, then writes the summary. Across processes a
writer whose reader lags is held back (:func:`leo_dynamics.nodes.publish_held_back`), not
failed.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Mapping

from .cli import RunFailure
from .runner import (SLICE_S, STARTUP_TIMEOUT_S, RunInterrupted, RunResult, _ExternalWait,
                     _Signals, _Slicer, _build_science, _parameters, bag_metadata,
                     events_executor, followers, guidance_parameters, node_options, node_topics,
                     propagator_parameters, recording_plan)
from .scenario import Scenario, external_controller


#: Roles of the child processes, in start order (the propagator last: it starts the run).
ROLES = ('recorder', 'guidance', 'science', 'propagator')
#: Longest wait, at the end of a multi-process run, for the recorder to work off its backlog
#: (the propagator's and the science process's acknowledgement waits, then the recorder
#: leaving by itself) [s]. The recorder, the busiest process, trails the others by seconds
#: at the end of a long run on busy cores: 2 s, then 8 s lost the last 187 and 416 science
#: steps of 30-day runs.
DRAIN_TIMEOUT_S = 30.0
#: Longest wait of the science process, when stopped, for its last messages to be taken [s]
#: (returns as soon as the recorder has acknowledged them).
ACK_WAIT_S = DRAIN_TIMEOUT_S
#: File the recorder process writes once it has subscribed every node's topics.
RECORDER_READY = 'recorder.ready'
#: How often the propagator child reports its sim time to the parent [s].
PROGRESS_INTERVAL_S = 0.2


def _roles(scenario: Scenario, science: bool) -> list[str]:
    """The node processes of a run: no science node without science, no guidance node for
    an external controller."""
    external = external_controller(scenario.controller) is not None
    return [r for r in ROLES if (science or r != 'science') and not (external and r == 'guidance')]


def _child_command(role: str, spec: Path) -> list[str]:
    return [sys.executable, '-m', 'leo_bringup.processes', '--child', role, '--spec', str(spec)]


def run_processes(scenario: Scenario, out: Path, domain_id: int, *, progress,
                  controller_timeout_s: float, max_dv_m_s, science: bool,
                  env: Mapping[str, str], namespace: str = '',
                  helpers: bool = False) -> RunResult:
    """Each node in its own process on ``domain_id``; the parent supervises and summarises."""
    import pickle
    from leo_dynamics.protocol import AppliedBurn, RejectedBurn
    from .bag import bag_info
    from .bag_follower import ThreadFollower, add_followed_analysis
    from .summary import build_summary, write_summary
    bag_path, tmp_path = out / 'run.mcap', out / 'run.mcap.tmp'
    summary_path = out / 'summary.json'
    for stale in (bag_path, summary_path, tmp_path):
        stale.unlink(missing_ok=True)
    work = out / '.graph'
    work.mkdir(exist_ok=True)
    for stale in work.iterdir():
        stale.unlink()
    from leo_guidance.controllers import controller_class
    external = external_controller(scenario.controller)
    # An external controller's readers are waited for by the propagator (_ExternalWait).
    needs_states = external is None and getattr(controller_class(scenario.controller),
                                                'needs_states', True)
    spec = work / 'spec.pickle'
    spec.write_bytes(pickle.dumps({
        'scenario': scenario, 'controller_timeout_s': controller_timeout_s,
        'max_dv_m_s': max_dv_m_s, 'work': str(work), 'bag_tmp': str(tmp_path),
        'expected_subscribers': 1 + int(science) + int(needs_states), 'science': science,
        'domain_id': domain_id, 'namespace': namespace}))
    wall0 = time.monotonic()
    # The summary's bag analysis as the recorder process writes the bag, in a thread: this
    # process only waits meanwhile.
    follower = ThreadFollower.start(tmp_path, scenario, namespace, helpers)
    roles = _roles(scenario, science)
    children: dict[str, subprocess.Popen] = {}
    logs = {}
    status, error = 'failed', None
    signals = _Signals()
    try:
        with signals:
            for role in roles:
                logs[role] = open(work / f'{role}.log', 'wb')
                children[role] = subprocess.Popen(_child_command(role, spec), stdout=logs[role],
                                                  stderr=subprocess.STDOUT, env=dict(env))
            prop = children['propagator']
            last_report = -math.inf
            while signals.signum is None:
                code = prop.poll()
                # The recorder leaves by itself (status 0) once the run has ended.
                crashed = [r for r, c in children.items()
                           if r != 'propagator' and c.poll() is not None and c.returncode != 0]
                if code is not None or crashed:
                    break
                if progress is not None and time.monotonic() - last_report > PROGRESS_INTERVAL_S:
                    last_report = time.monotonic()
                    progress(_read_progress(work), scenario.duration_s, last_report - wall0)
                time.sleep(0.05)
            result = _read_json(work / 'propagator.json')
            if signals.signum is not None:
                status = 'interrupted'
                error = f'interrupted by {signal.Signals(signals.signum).name}'
            elif prop.poll() is None:
                role = crashed[0]
                status = 'failed'
                error = (f'the {role} process exited with status {children[role].returncode}: '
                         f'{_log_tail(work / f"{role}.log")}')
            elif result.get('failure'):
                status, error = 'failed', result['failure']
            elif prop.returncode != 0:
                status = 'failed'
                error = (f'the propagator process exited with status {prop.returncode}: '
                         f'{_log_tail(work / "propagator.log")}')
            else:
                status = 'finished'
    finally:
        # A second Ctrl-C must not cut the (bounded) teardown short: it is what finalises
        # the bag and the summary.
        with _Signals():
            if status == 'finished' and 'science' in children:
                # The science process may still be working off the last states: stopping
                # it now would lose its last hours of steps.
                _wait_for_science(work, int(_read_json(work / 'propagator.json')
                                            .get('samples', 0)), DRAIN_TIMEOUT_S)
            _stop_children(children)
        for log in logs.values():
            log.close()
    if tmp_path.exists():
        os.replace(tmp_path, bag_path)
    result = _read_json(work / 'propagator.json')
    science_summary = _read_json(work / 'science.json')
    counts = {}
    if bag_path.exists():
        counts = {t.name: t.message_count for t in bag_info(bag_path).topics}
    summary = build_summary(
        scenario=scenario, days=scenario.duration_days, status=status, error=error,
        bag_path=bag_path,
        applied=[AppliedBurn.from_json(a).as_record() for a in result.get('applied', [])],
        controller_report=_read_json(work / 'guidance.json'),
        rejected=[RejectedBurn.from_json(r).as_record() for r in result.get('rejected', [])],
        science=science_summary,
        wall_s=time.monotonic() - wall0, sim_s=float(result.get('t', _read_progress(work))),
        message_counts=counts, domain_id=domain_id, processes=True)
    if bag_path.exists():
        add_followed_analysis(summary, scenario, bag_path, follower)
    elif follower is not None:
        follower.close()
    write_summary(summary_path, summary)
    if progress is not None:
        progress(summary['sim_s'], scenario.duration_s, summary['wall_s'])
    run_result = RunResult(bag_path, summary_path, summary)
    if status == 'interrupted':
        raise RunInterrupted(signals.signum, run_result)
    if status == 'failed':
        raise RunFailure(error)
    return run_result


def _wait_for_science(work: Path, samples: int, limit_s: float) -> None:
    """Until the science process has taken ``samples`` steps (its ``science.progress``), its
    count has not moved for 2 s (it has nothing left), or ``limit_s`` has passed."""
    deadline = time.monotonic() + limit_s
    last, since = -1, time.monotonic()
    while time.monotonic() < deadline:
        try:
            taken = int((work / 'science.progress').read_text() or 0)
        except (OSError, ValueError):
            taken = 0
        if taken >= samples:
            return
        if taken != last:
            last, since = taken, time.monotonic()
        elif time.monotonic() - since > 2.0:
            return
        time.sleep(0.05)


def _stop_children(children: dict) -> None:
    """The propagator first, then the others; the recorder finalises its bag on SIGTERM."""
    order = ['propagator', 'guidance', 'science', 'recorder']
    for role in order:
        child = children.get(role)
        if child is None or child.poll() is not None:
            continue
        if role == 'recorder':
            # It ends by itself once the propagator's final status, the last /clock and a
            # quiet spell have passed (it may still be working off a backlog); give it that
            # chance before asking.
            with contextlib.suppress(subprocess.TimeoutExpired):
                child.wait(timeout=DRAIN_TIMEOUT_S)
            if child.poll() is not None:
                continue
        child.send_signal(signal.SIGTERM)
        try:
            # The recorder may need a moment to write its summary; a node that does not
            # react to SIGTERM in 3 s (the guidance node: 6 s, it may still answer its last
            # sample) is stuck (or stopped) and is killed.
            child.wait(timeout=ACK_WAIT_S + 5.0 if role == 'science' else
                       10.0 if role == 'recorder' else 6.0 if role == 'guidance' else 3.0)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


def _wait_for_acks(node, limit_s: float) -> None:
    """Wait until every reliable reader has acknowledged ``node``'s messages (``limit_s`` in
    all: a stopped reader never acknowledges)."""
    from rclpy.duration import Duration
    deadline = time.monotonic() + limit_s
    for pub in node.publishers:
        left = max(0.0, deadline - time.monotonic())
        pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def _read_progress(work: Path) -> float:
    try:
        return float((work / 'progress').read_text() or 0.0)
    except (OSError, ValueError):
        return 0.0


def _log_tail(path: Path, lines: int = 3) -> str:
    try:
        text = path.read_text(errors='replace').strip().splitlines()
    except OSError:
        return '(no log)'
    return ' | '.join(text[-lines:]) or '(no output)'


def _child_main(role: str, spec_path: str) -> int:
    """Body of one node process (``python -m leo_bringup.processes --child ROLE --spec F``)."""
    import pickle
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    spec = pickle.loads(Path(spec_path).read_bytes())
    scenario: Scenario = spec['scenario']
    work = Path(spec['work'])
    stop = {'flag': False}

    def handle(signum, frame):
        stop['flag'] = True

    signal.signal(signal.SIGTERM, handle)
    signal.signal(signal.SIGINT, handle)
    context = Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']),
               signal_handler_options=SignalHandlerOptions.NO)
    common = {'context': context, 'start_parameter_services': False,
              **node_options(spec.get('namespace', ''))}
    executor = events_executor(context)
    node = None
    code = 0
    try:
        if role == 'propagator':
            from leo_dynamics.nodes.propagator import PropagatorNode
            params = propagator_parameters(scenario,
                                           controller_timeout_s=spec['controller_timeout_s'],
                                           max_dv_m_s=spec['max_dv_m_s'])
            params.update(expected_subscribers=spec['expected_subscribers'],
                          expected_recorders=1,
                          followers=followers(scenario, spec['science']))
            node = PropagatorNode(parameter_overrides=_parameters(params), **common)
            _announce_topics(work, role, node)
            executor.add_node(node)
            last = -math.inf
            # A steady timer ends each slice: the executor checks its own timeout only when
            # idle, and a propagator that paces itself never is (the progress file would not
            # be written until the end).
            slicer = _Slicer(node)
            began = time.monotonic()
            startup_failure = None
            external = external_controller(scenario.controller)
            wait = None if external is None else _ExternalWait(
                node, external, spec['controller_timeout_s'], spec['domain_id'])
            while not node.finished and not stop['flag']:
                executor.spin_until_future_complete(slicer.next_slice(), timeout_sec=SLICE_S)
                if not node.started:
                    # Start once the recorder has every node's topics (so that it hears
                    # each from its first message) and the state readers are matched (and an
                    # external controller's node has joined).
                    local = (work / RECORDER_READY).exists() and node.ready_to_start()
                    if local and (wait is None or wait.ready()):
                        node.start()
                    elif wait is not None and wait.timed_out():
                        startup_failure = wait.failure()
                        node.stop(startup_failure)     # the recorder leaves on this status
                        break
                    elif not local and time.monotonic() - began > STARTUP_TIMEOUT_S:
                        startup_failure = (
                            f'start-up timeout: after {STARTUP_TIMEOUT_S:g} s the recorder '
                            f'is {"" if (work / RECORDER_READY).exists() else "not "}ready '
                            f'and the propagator\'s readers are '
                            f'{"" if node.ready_to_start() else "not "}all matched '
                            f'(a node did not start?)')
                        break
                if time.monotonic() - last > PROGRESS_INTERVAL_S:
                    last = time.monotonic()
                    (work / 'progress').write_text(repr(node.t))
            if stop['flag']:
                node.stop('interrupted by a signal')
            # Let the last messages reach every reliable subscriber before leaving: the
            # recorder process trails the propagator by a few seconds at the end of a run
            # (measured 2-3 s for 2 days), and what it has not acknowledged is lost with this
            # process. DRAIN_TIMEOUT_S after a normal end, 5 s after an interrupt, 1 s after
            # a failure (a stopped subscriber never acknowledges).
            budget = 1.0 if node.failure else 5.0 if stop['flag'] else DRAIN_TIMEOUT_S
            _wait_for_acks(node, budget)
            (work / 'progress').write_text(repr(node.t))
            failure = node.failure or startup_failure
            (work / 'propagator.json').write_text(json.dumps({
                't': node.t, 'failure': failure, 'samples': node.samples_published,
                'applied': [a.to_json() for a in node.applied],
                'rejected': [r.to_json() for r in node.rejected]}))
            code = 1 if failure else 0
        elif role == 'guidance':
            from leo_guidance.nodes.guidance import GuidanceNode
            node = GuidanceNode(parameter_overrides=_parameters(guidance_parameters(scenario)),
                                **common)
            from .summary import to_jsonable
            (work / 'guidance.json').write_text(json.dumps(to_jsonable(node.report())))
            _announce_topics(work, role, node)
            executor.add_node(node)
            slicer = _Slicer(node)     # in C++ between checks, not a spin_once per event
            while not stop['flag']:
                executor.spin_until_future_complete(slicer.next_slice(), timeout_sec=SLICE_S)
            # The run is over: answer the last sample if it is still queued (1 s at most),
            # report done (the recorder waits for this), and let it arrive.
            deadline = time.monotonic() + 1.0
            while node.listening and node.answered_s < node.end_s and \
                    time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.01)
            node.finish()
            _wait_for_acks(node, 2.0)
        elif role == 'science':
            node = _build_science(scenario, context, common)
            _announce_topics(work, role, node)
            executor.add_node(node)
            slicer = _Slicer(node)     # in C++ between checks, not a spin_once per event
            taken = None
            while not stop['flag']:
                executor.spin_until_future_complete(slicer.next_slice(), timeout_sec=SLICE_S)
                # Steps taken (processed or waiting for the next batch), for the parent to
                # wait on at the end of the run.
                now = node.taken
                if now != taken:
                    taken = now
                    (work / 'science.progress').write_text(str(taken))
            # Publish the steps taken but not yet processed and report done, and let the
            # recorder have them before this process (and its writers) go away: ACK_WAIT_S.
            node.finish()
            _wait_for_acks(node, ACK_WAIT_S)
            if hasattr(node, 'processor'):
                (work / 'science.json').write_text(json.dumps(node.summary(),
                                                              default=float))
        elif role == 'recorder':
            code = _recorder_child(scenario, spec, common, executor, stop)
        else:
            raise ValueError(f'unknown role {role!r}')
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    return code


def _announce_topics(work: Path, role: str, node) -> None:
    """Write the topics ``node`` publishes, for the recorder process to subscribe at once."""
    topics = [list(topic) for topic in node_topics(node)]
    tmp = work / f'{role}.topics.tmp'
    tmp.write_text(json.dumps(topics))
    os.replace(tmp, work / f'{role}.topics')


def _recorder_ready(work: Path, roles, recorder, wanted: dict) -> bool:
    """Subscribe the topics each node process announced, once their publishers are known;
    True when every announced topic is subscribed and matched to a publisher."""
    from .recorder import is_hidden_topic
    for role in roles:
        path = work / f'{role}.topics'
        if not path.exists():
            return False
        for topic, type_name in json.loads(path.read_text()):
            if not is_hidden_topic(topic) and topic not in recorder.exclude:
                wanted[topic] = type_name
    for topic, type_name in wanted.items():
        # Subscribing before the publisher is known would miss its QoS (a latched topic
        # needs a transient-local reader); discovery usually has it within a few 0.1 s.
        if topic not in recorder.subscriptions_by_topic:
            if not recorder.get_publishers_info_by_topic(topic):
                return False
            recorder.subscribe(topic, type_name)
    return all(recorder.subscriptions_by_topic[t].get_publisher_count() > 0 for t in wanted)


def _recorder_child(scenario: Scenario, spec: dict, common: dict, executor, stop) -> int:
    from leo_dynamics.timescales import EpochClock
    from .bag import LEO_METADATA, BagWriter
    from .recorder import RecorderNode
    work = Path(spec['work'])
    writer = BagWriter(spec['bag_tmp'])
    writer.set_metadata(LEO_METADATA, bag_metadata(scenario, spec.get('namespace', '')))
    others = [r for r in _roles(scenario, spec['science']) if r != 'recorder']
    # The recorder needs to know each producer's topics before it subscribes (whose
    # progress proves which topic): wait for every node process to announce them.
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    announced = {}
    while not stop['flag'] and time.monotonic() < deadline and len(announced) < len(others):
        for role in others:
            path = work / f'{role}.topics'
            if role not in announced and path.exists():
                announced[role] = json.loads(path.read_text())
        time.sleep(0.02)
    plan = recording_plan(scenario, announced, spec.get('namespace', ''))
    # Every progress report releases (release_messages=0): the propagator paces itself on
    # this process's reports of what it has written (its followers), and releasing only
    # every 4096 arrivals, as one process does, made 30-day runs 15.9 / 13.7 s -> 18.1 / 20.0 s.
    recorder = RecorderNode(writer, discover=True,
                            initial_time_ns=EpochClock(scenario.epoch).epoch_unix_ns,
                            release_messages=0, **plan, **common)
    executor.add_node(recorder)
    slicer = _Slicer(recorder)     # slices end while a backlog keeps the executor busy
    wanted: dict[str, str] = {}
    ready = False
    try:
        while not stop['flag']:
            if not ready:
                ready = _recorder_ready(work, others, recorder, wanted)
                if ready:
                    (work / RECORDER_READY).write_text('\n'.join(sorted(wanted)))
            executor.spin_until_future_complete(slicer.next_slice(), timeout_sec=SLICE_S)
            # Leave once every producer has reported its last message and all of them are
            # here (counts, not a quiet spell: a lagging process is waited for); the parent
            # ends a run whose producers never finish with SIGTERM.
            if ready and recorder.complete:
                break
    finally:
        recorder.close()
        # How the reorder buffer fared (the most messages it held, those written late, the
        # topics still short of their counts when it closed), for a look after the run.
        (work / 'recorder.json').write_text(json.dumps({
            'buffer_peak': recorder.buffer.peak, 'late': recorder.buffer.late,
            'complete': recorder.complete, 'missing': recorder.missing()}))
        recorder.destroy_node()
    return 0


if __name__ == '__main__':
    import argparse
    parser = argparse.ArgumentParser(description='one node of a multi-process run')
    parser.add_argument('--child', required=True, choices=ROLES)
    parser.add_argument('--spec', required=True)
    arguments = parser.parse_args()
    sys.exit(_child_main(arguments.child, arguments.spec))
