"""Re-running nodes on a recorded bag: ``replay(bag, nodes=...) -> RunResult``
(``leo sim --replay BAG --nodes science[,guidance]``).

In place of the propagator a source node (:mod:`leo_bringup.replay_source`) republishes the
bag's ``/clock`` and ``/formation/<sc>/state`` messages, byte for byte, in log-time order;
the named nodes run on them as they do in a run (one process, one ``EventsExecutor``) and the
recorder writes a new bag: ``/clock``, the recorded states and what the nodes publish, each
logged at the sim time it refers to (``docs/graph.md``, "Recording"). So replaying a run's own
states through the same science settings gives back its ``/science/*`` messages bit for bit
(same topic, log time, bytes).

- ``science``: the science node, configured from the bag's scenario (the ``scenario_file`` or
  ``scenario`` of ``summary.json`` beside the bag, else the ``scenario`` argument) with the
  ``science`` overrides (dotted keys such as ``science.quadrature``).
- ``guidance``: the guidance node with ``controller`` (default: the scenario's), open loop:
  it sees the recorded states and its burns are recorded on ``/formation/<sc>/maneuver`` (with
  its horizon declarations), not flown.

``summary.json``: as a run's (the science block recomputed; the spacecraft block from the
bag's ``maneuver_applied`` messages, the burns that were flown on the recorded states, less
their RTN components: the state at a burn epoch is not in the bag), plus ``replay``: the
source bag, the nodes, the overrides and the ``commanded`` burns.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import signal
import sys
import time
from pathlib import Path
from typing import Callable, Mapping, Sequence

from leo_dynamics.nodes.propagator import DEFAULT_MAX_LEAD_STEPS
from leo_dynamics.validation import InputError

from .runner import DEFAULT_OUT_DIR, RunResult

#: Nodes ``--nodes`` may name.
REPLAY_NODES = ('science', 'guidance')
#: Samples the source may publish ahead of its slowest follower: the propagator's default
#: lead (with 240 a 30-day science replay took 12.5 s in two runs, with 960 10.9 and 11.5 s).
LEAD_STEPS = DEFAULT_MAX_LEAD_STEPS
#: Longest wall-clock wait for a follower that reports no progress before the replay fails [s].
STALL_S = 60.0
#: What ``--set`` may override.
SETTING_PREFIXES = ('science.', 'controller.params.')


class Pacer:
    """Flow control of the replay source, ROS-free: a message logged at ``ns`` may go out
    while ``ns <= min(follower's low_ns) + lead_ns``; a follower that has reported nothing
    yet counts as being at ``start_ns``, a done one (``low_ns`` = DONE_NS) no longer holds."""

    def __init__(self, followers: Sequence[str], start_ns: int, lead_ns: int):
        self.lead_ns = int(lead_ns)
        self._at = {name: int(start_ns) for name in followers}

    def report(self, name: str, low_ns: int) -> None:
        if name in self._at:
            self._at[name] = max(self._at[name], int(low_ns))

    def limit_ns(self) -> float:
        """The latest log time that may be published now [ns]."""
        return min(self._at.values(), default=math.inf) + self.lead_ns

    def allows(self, ns: int) -> bool:
        return ns <= self.limit_ns()

    def slowest(self) -> str:
        return min(self._at, key=self._at.get) if self._at else ''


def parse_nodes(text: str | Sequence[str]) -> tuple[str, ...]:
    """``science,guidance`` -> the node names, checked against :data:`REPLAY_NODES`."""
    names = text.split(',') if isinstance(text, str) else list(text)
    names = [n.strip() for n in names if n.strip()]
    if not names:
        raise InputError('--nodes', f'no node named; allowed: {", ".join(REPLAY_NODES)}')
    for name in names:
        if name not in REPLAY_NODES:
            raise InputError('--nodes', f'unknown node {name!r}; allowed: '
                                        f'{", ".join(REPLAY_NODES)}')
    return tuple(dict.fromkeys(names))


def parse_settings(items: Sequence[str]) -> dict:
    """``['science.quadrature=chebyshev', ...]`` -> ``{'science.quadrature': 'chebyshev'}``
    (values read as YAML scalars, as a sweep's grid values are)."""
    import yaml
    out = {}
    for item in items or ():
        key, sep, text = item.partition('=')
        key = key.strip()
        if not sep or not key:
            raise InputError('--set', f'got {item!r}; expected KEY=VALUE such as '
                                      f'science.quadrature=chebyshev')
        if not any(key.startswith(p) and key != p for p in SETTING_PREFIXES):
            raise InputError('--set', f'got {key!r}; allowed: science.NAME (the scenario\'s '
                                      f'science block) or controller.params.NAME')
        try:
            out[key] = yaml.safe_load(text)
        except yaml.YAMLError:
            raise InputError('--set', f'{key}: value {text!r} is not a YAML scalar') from None
    return out


def with_settings(scenario, settings: Mapping):
    """The scenario with dotted ``science.*`` and ``controller.params.*`` overrides applied
    and validated (the science package checks its block; building the controller its
    parameters)."""
    if not settings:
        return scenario
    from leo_science.processor import ScienceConfig
    from .scenario import _check_controller
    from .sweep import set_dotted
    document = json.loads(json.dumps({'science': dict(scenario.science), 'controller': {
        'params': dict(scenario.controller_params)}}))
    for key, value in settings.items():
        set_dotted(document, key, value, '--set')
    ScienceConfig.from_scenario(document['science'], epoch=scenario.epoch)
    out = dataclasses.replace(scenario, science=document['science'],
                              controller_params=document['controller']['params'])
    if any(key.startswith('controller.') for key in settings):
        _check_controller(out)
    return out


def read_bag_metadata(bag_path: Path, name: str = 'leo') -> dict:
    """The bag's MCAP Metadata record ``name`` (:meth:`BagWriter.set_metadata`), ``{}``
    where it has none or its summary cannot be read (a damaged bag)."""
    from mcap.reader import make_reader
    try:
        with open(bag_path, 'rb') as f:
            for record in make_reader(f).iter_metadata():
                if record.name == name:
                    return dict(record.metadata)
    except Exception:  # noqa: BLE001 - no readable summary: no metadata
        return {}
    return {}


def bag_scenario(bag_path: Path, fallback):
    """The scenario a bag was recorded with: the bag's ``leo`` metadata record, else the
    ``summary.json`` beside it (its scenario file, else its scenario name; its days and
    controller; a replay's ``--set`` settings), else ``fallback`` (name, path or Scenario)."""
    from .runner import as_scenario
    from .scenario import load_scenario
    summary = read_bag_metadata(bag_path)
    summary_path = bag_path.parent / 'summary.json'
    if 'scenario' not in summary and summary_path.is_file():
        try:
            summary = json.loads(summary_path.read_text())
        except (OSError, ValueError):
            summary = {}
    if not isinstance(summary, dict):
        summary = {}
    with contextlib.suppress(KeyError, TypeError, ValueError):
        summary['days'] = float(summary['days'])    # metadata values are text
    scenario = None
    for key in ('scenario_file', 'scenario'):
        value = summary.get(key)
        if isinstance(value, str) and value and (key == 'scenario' or Path(value).is_file()):
            try:
                scenario = load_scenario(value)
                break
            except InputError:
                continue
    if scenario is None:
        if fallback is None:
            raise InputError('--scenario', f'no summary.json with the scenario beside {bag_path}; '
                                           f'give --scenario')
        scenario = as_scenario(fallback)
    days = summary.get('days')
    if isinstance(days, float) and days > 0:
        scenario = scenario.with_overrides(days=float(days))
    controller = summary.get('controller')
    if isinstance(controller, str) and controller and controller != scenario.controller:
        with contextlib.suppress(InputError):   # one no longer registered: the scenario's
            scenario = scenario.with_overrides(controller=controller)
    # A replayed bag: the settings it was replayed with (metadata: JSON text).
    settings = summary.get('settings', (summary.get('replay') or {}).get('settings'))
    with contextlib.suppress(TypeError, ValueError):
        settings = json.loads(settings) if isinstance(settings, str) else settings
    if isinstance(settings, dict) and settings:
        scenario = with_settings(scenario, settings)
    return scenario


def _coerce_science(params: dict) -> dict:
    """Integers where the science node declares a float parameter (``--set x=30``)."""
    from leo_science.nodes.science import PARAMETERS
    out = dict(params)
    for key, value in params.items():
        default = PARAMETERS[key].default if key in PARAMETERS else None
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            out[key] = float(value)
    return out


def _states_available(info, scenario, namespace: str = '') -> list[str]:
    from leo_dynamics.nodes import absolute, state_topic
    counts = {t.name: t.message_count for t in info.topics}
    topics = [absolute(state_topic(sc), namespace) for sc in scenario.names]
    missing = [t for t in topics if not counts.get(t)]
    if missing:
        raise InputError('--replay', f'{info.path} has no states on {missing[0]} (of the '
                                     f'scenario {scenario.name!r}: {", ".join(topics)}); allowed: '
                                     f'a leo sim bag')
    return topics


def applied_records(bag_path, scenario) -> list[tuple]:
    """The burns flown in a recorded run, from its ``maneuver_applied`` messages (under the
    run's namespace, if it had one)."""
    from leo_dynamics.nodes import absolute, applied_topic
    from leo_dynamics.nodes.protocol import applied_from_message
    from leo_dynamics.timescales import EpochClock
    from .bag import read_ros_messages
    from .namespaces import bag_namespace
    clock = EpochClock(scenario.epoch)
    namespace = bag_namespace(bag_path)
    topics = {absolute(applied_topic(sc), namespace): sc for sc in scenario.maneuverable}
    return [applied_from_message(topics[topic], msg, clock).as_record()
            for topic, _ns, msg in read_ros_messages(bag_path, list(topics))]


def commanded_burns(bag_path, scenario) -> list[dict]:
    """The burns commanded on ``/formation/<sc>/maneuver`` in a bag: spacecraft, epoch [s],
    frame, dv [m/s] as commanded and the sim time it was commanded at (its log time) [s]."""
    from leo_dynamics.nodes import absolute, maneuver_topic, stamp_ns
    from leo_dynamics.timescales import EpochClock
    from .bag import read_ros_messages
    from .namespaces import bag_namespace
    clock = EpochClock(scenario.epoch)
    namespace = bag_namespace(bag_path)
    topics = {absolute(maneuver_topic(sc), namespace): sc for sc in scenario.maneuverable}
    out = []
    for topic, ns, msg in read_ros_messages(bag_path, list(topics)):
        v = msg.vector
        epoch_s = clock.t_from_unix_ns(stamp_ns(msg.header.stamp))
        out.append({'sc': topics[topic], 'epoch_s': epoch_s,
                    'frame': msg.header.frame_id, 'dv_m_s': [v.x, v.y, v.z],
                    'dv_norm_m_s': math.sqrt(v.x ** 2 + v.y ** 2 + v.z ** 2),
                    'commanded_at_s': clock.t_from_unix_ns(ns)})
    return out


def replay(bag, *, nodes: Sequence[str] = ('science',), scenario=None,
           settings: Mapping | None = None, controller: str | None = None,
           out_dir=DEFAULT_OUT_DIR, domain_id: int | None = None,
           progress: Callable[[float, float, float], None] | None = None,
           localhost_only: bool = True,
           warn: Callable[[str], None] | None = None) -> RunResult:
    """Re-run ``nodes`` on a recorded bag's states and record a new bag (module docstring).

    Parameters
    ----------
    bag : path
        A ``leo sim`` bag (or its run directory); a damaged one replays up to the damage.
    nodes : sequence of str
        Some of :data:`REPLAY_NODES`.
    scenario : Scenario, str or path, optional
        Used when the bag has no ``summary.json`` beside it.
    settings : mapping, optional
        Dotted ``science.*`` and ``controller.params.*`` overrides
        (``{'science.quadrature': 'chebyshev'}``).
    controller : str, optional
        The guidance node's controller (default: the scenario's); not ``external:``.
    out_dir, domain_id, progress, localhost_only
        As :func:`leo_bringup.runner.run`.
    warn : callable, optional
        ``warn(text)`` for a damaged bag (default: stderr).

    Raises
    ------
    InputError
        Bad bag or options (nothing started).
    RunFailure
        The replay started but failed (bag and summary still written).
    """
    from .bag import _check_bag_path, bag_info, check_ros2_bag
    from .domains import allocate_domain, ros_environment
    from .outputs import prepare_out_dir
    from .runner import _environment
    from .scenario import external_controller
    nodes = parse_nodes(nodes)
    if warn is None:
        def warn(text):
            sys.stderr.write(f'leo sim: warning: {text}\n')
    try:
        bag_path = _check_bag_path(bag)
    except InputError as err:
        raise InputError('--replay', err.message) from None
    try:
        info = bag_info(bag_path)
        check_ros2_bag(info, bag_path)
    except InputError as err:
        raise InputError('--replay', err.message) from None
    scenario = bag_scenario(bag_path, scenario)
    if 'guidance' in nodes:
        scenario = scenario.with_overrides(controller=controller or scenario.controller)
        if external_controller(scenario.controller):
            raise InputError('--controller', f'{scenario.controller!r}: an external controller '
                                             f'cannot be replayed; allowed: a registered one')
    elif controller is not None:
        raise InputError('--controller', 'applies to --nodes guidance only')
    settings = dict(settings or {})
    for key in settings:
        node = 'science' if key.startswith('science.') else 'guidance'
        if node not in nodes:
            raise InputError('--set', f'{key} applies to --nodes {node} only')
    scenario = with_settings(scenario, settings)
    # A namespaced run is replayed in its namespace (its topics and /clock under it).
    from .namespaces import bag_namespace
    namespace = bag_namespace(bag_path, [t.name for t in info.topics])
    state_topics = _states_available(info, scenario, namespace)
    if not info.complete:
        warn(f'{bag_path} is incomplete (damaged or its writer was killed); replaying it up to '
             f'the damage')
    out = prepare_out_dir('--out', out_dir)
    if out.resolve() == bag_path.parent.resolve():
        raise InputError('--out', f'{out} holds the replayed bag; allowed: another directory')
    lease = allocate_domain(domain_id)
    try:
        env = ros_environment(lease.domain_id, localhost_only)
        with _environment({'ROS_AUTOMATIC_DISCOVERY_RANGE':
                           env['ROS_AUTOMATIC_DISCOVERY_RANGE']}):
            return _replay_in_process(bag_path, info, scenario, nodes, state_topics, out,
                                      lease.domain_id, progress=progress, warn=warn,
                                      settings=settings, namespace=namespace)
    finally:
        lease.release()


def _replay_in_process(bag_path: Path, info, scenario, nodes, state_topics, out: Path,
                       domain_id: int, *, progress, warn, settings,
                       namespace: str = '') -> RunResult:
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    from leo_dynamics.nodes import clock_topic
    from leo_dynamics.timescales import EpochClock
    from .bag import LEO_METADATA, BagWriter, iter_bag
    from .bag_follower import BagFollower, add_followed_analysis
    from .runner import use_helpers
    from .cli import RunFailure
    from .inprocess import _settle
    from .recorder import RecorderNode
    from .replay_source import ReplaySource
    from .runner import (FINAL_COUNTS_TIMEOUT_S, SLICE_S, _parameters, _Signals, _Slicer,
                         bag_metadata, close_bag, events_executor, guidance_parameters,
                         node_options, node_topics, outcome, recording_plan, science_parameters,
                         wait_for_graph)

    bag_out, tmp_path, summary_path = out / 'run.mcap', out / 'run.mcap.tmp', out / 'summary.json'
    for stale in (bag_out, summary_path):
        stale.unlink(missing_ok=True)
    wall0 = time.monotonic()
    clock = EpochClock(scenario.epoch)
    start_ns = info.start_ns if info.start_ns is not None else clock.epoch_unix_ns
    total_s = max(0.0, clock.t_from_unix_ns(info.end_ns)) if info.end_ns else 0.0

    def messages():
        for _schema, channel, message in iter_bag(bag_path,
                                                  [clock_topic(namespace), *state_topics],
                                                  on_warning=warn, warn_incomplete=False):
            yield channel.topic, message.log_time, message.data

    context = Context()
    rclpy.init(context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    common = {'context': context, 'start_parameter_services': False,
              **node_options(namespace)}
    writer = BagWriter(tmp_path)
    # What its states are and how to rebuild the scenario (a replay of the replay).
    writer.set_metadata(LEO_METADATA, {**bag_metadata(scenario, namespace),
                                       **({'settings': json.dumps(settings)} if settings else {})})
    source = recorder = science = guidance = executor = None
    all_nodes = []
    status, error = 'failed', None
    signals = _Signals()
    follower = None
    try:
        # The summary's bag analysis, on the other core as the bag is written.
        follower = BagFollower.start(tmp_path, scenario, namespace,
                                     use_helpers(None, scenario.duration_days))
        followers = [*nodes, 'recorder']
        pacer = Pacer(followers, start_ns, int(LEAD_STEPS * scenario.output_step_s * 1e9))
        source = ReplaySource(messages(), state_topics=state_topics, followers=followers,
                              pacer=pacer, clock=clock, **common)
        all_nodes = [source]
        if 'guidance' in nodes:
            from leo_guidance.nodes.guidance import GuidanceNode
            guidance = GuidanceNode(
                parameter_overrides=_parameters(guidance_parameters(scenario)), **common)
            all_nodes.append(guidance)
        if 'science' in nodes:
            from leo_science.nodes.science import ScienceNode
            params = _coerce_science({'use_sim_time': True, **science_parameters(scenario)})
            science = ScienceNode(parameter_overrides=_parameters(params), **common)
            all_nodes.append(science)
        topics = sorted({t for node in all_nodes for t in node_topics(node)})
        plan = recording_plan(scenario, {n.get_name(): node_topics(n) for n in all_nodes},
                              namespace)
        recorder = RecorderNode(writer, topics=topics, initial_time_ns=start_ns, discover=False,
                                **plan, **common)
        executor = events_executor(context)
        for node in all_nodes + [recorder]:
            executor.add_node(node)
        with signals:
            wait_for_graph(executor, all_nodes, recorder, signals, 'the replay graph')
            if signals.signum is None:
                source.start()
                slicer = _Slicer(recorder)
                signals.on_signal = slicer.end_slice
                last_report = -math.inf
                while not source.finished and signals.signum is None:
                    executor.spin_until_future_complete(slicer.next_slice(),
                                                        timeout_sec=SLICE_S)
                    if time.monotonic() - source.last_publish > STALL_S:
                        raise RunFailure(f'replay: {pacer.slowest()} reported no progress for '
                                         f'{STALL_S:g} s at t = {source.t:.3f} s')
                    if progress is not None and time.monotonic() - last_report > 0.2:
                        last_report = time.monotonic()
                        progress(source.t, total_s, last_report - wall0)
                _settle(executor, source, science, guidance, recorder,
                        FINAL_COUNTS_TIMEOUT_S if signals.signum is None else 2.0)
                if progress is not None:
                    progress(source.t, total_s, time.monotonic() - wall0)
        if signals.signum is not None:
            status, error = 'interrupted', f'interrupted by {signal.Signals(signals.signum).name}'
        elif guidance is not None and guidance.failed:
            status, error = 'failed', (f'controller {scenario.controller!r} failed (the reason is '
                                       f'in its last horizon declaration in the new bag)')
        else:
            status = 'finished'
    except KeyboardInterrupt:
        status, error, signals.signum = 'interrupted', 'interrupted by SIGINT', signal.SIGINT
    except Exception as err:  # a node's callback raised too: finalise, then report it
        status = 'failed'
        error = str(err) if isinstance(err, RunFailure) else f'{type(err).__name__}: {err}'
    finally:
        with _Signals():
            bag_error = close_bag(recorder, writer, tmp_path, bag_out)
            if bag_error is not None:
                status, error = 'failed', bag_error
            summary = _summary(scenario, bag_path, bag_out, nodes, settings, status, error,
                               science, guidance, source, writer, domain_id, wall0)
            add_followed_analysis(summary, scenario, bag_out, follower,
                                  bag_ok=bag_error is None)
            from .summary import write_summary
            write_summary(summary_path, summary)
            if executor is not None:
                executor.shutdown()
            for node in all_nodes + ([recorder] if recorder is not None else []):
                node.destroy_node()
            rclpy.try_shutdown(context=context)
    return outcome(RunResult(bag_out, summary_path, summary), status, error, signals.signum)


def _summary(scenario, bag_path, bag_out, nodes, settings, status, error, science, guidance,
             source, writer, domain_id, wall0) -> dict:
    from .summary import build_summary
    science_block = {}
    if science is not None:
        with contextlib.suppress(Exception):
            science_block = science.summary()
    note = None
    try:
        applied = applied_records(bag_path, scenario)
    except Exception as err:  # noqa: BLE001 - an unreadable burn: leave the block out
        applied, note = [], f'the recorded burns could not be read ({err})'
    summary = build_summary(
        scenario=scenario, days=scenario.duration_days, status=status, error=error,
        bag_path=bag_out, applied=applied, rejected=[], science=science_block,
        wall_s=time.monotonic() - wall0, sim_s=source.t if source is not None else 0.0,
        message_counts=dict(writer.counts), domain_id=domain_id, processes=False,
        controller_report=guidance.report() if guidance is not None else {})
    replay_block = {'source_bag': str(bag_path), 'nodes': list(nodes),
                    'settings': dict(settings),
                    'spacecraft_from': 'the source bag\'s maneuver_applied messages (the burns '
                                       'flown on the replayed states)'}
    if note:
        replay_block['note'] = note
        summary.pop('spacecraft', None)
    if guidance is not None:
        replay_block['controller'] = scenario.controller
        replay_block['commanded'] = commanded_burns(bag_out, scenario)
    summary['replay'] = replay_block
    return summary
