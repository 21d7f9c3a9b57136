"""The headless graph runner: ``run(scenario) -> RunResult``; ``leo sim`` is a shell over it.

One run = one scenario on its own DDS domain (:mod:`leo_bringup.domains`, localhost-only
discovery unless asked otherwise): the propagator (leo_dynamics), the guidance node hosting
the run's controller (leo_guidance), the science node (leo_science) and the recorder, which
writes ``<out_dir>/run.mcap``; then ``<out_dir>/summary.json``.

By default all nodes share one process and one ``EventsExecutor`` (measured several times
the message rate of the ``SingleThreadedExecutor`` here; see ``benchmarks/graph.py``):
:mod:`leo_bringup.inprocess`. With ``processes=True`` each node runs in its own process on
the same domain: :mod:`leo_bringup.processes`. This module holds :func:`run` and what both
share (node parameters, the executor, spinning in slices, waiting for an external
controller, signals).

With ``controller='external:NAME'`` no guidance node is started: the run waits (at most the
controller timeout) for a ROS 2 node outside the graph that speaks the horizon protocol on
the run's domain (``docs/graph.md``, ``examples/external_controller.py``), tells the user
where to start it, and fails with one line naming the controller if it never appears.

The bag is written as ``run.mcap.tmp`` and renamed when complete. On a normal end, a failure,
SIGINT or SIGTERM it is finalised (summary, indexes); a hard kill leaves the ``.tmp`` with
every completed chunk readable (``leo bag info`` scans it).
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import math
import os
import signal
import sys
import threading
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping

from .cli import RunFailure
from .domains import allocate_domain, ros_environment
from .scenario import Scenario, external_controller, load_scenario

#: Where ``leo sim`` writes when no ``--out`` is given.
DEFAULT_OUT_DIR = 'runs/latest'
#: Longest wait for the graph's publishers and subscribers to match [s] (several processes
#: importing on two busy cores take a few seconds).
STARTUP_TIMEOUT_S = 30.0
#: Wall-clock slice of executor spinning between checks of the run's flags [s].
SLICE_S = 0.1


@dataclass
class RunResult:
    """What a finished run left behind."""

    bag_path: Path
    summary_path: Path
    summary: dict


class RunInterrupted(RunFailure):
    """The run was stopped by a signal; the bag and summary were finalised."""

    def __init__(self, signum: int, result: RunResult):
        self.signum = signum
        self.result = result
        super().__init__(f'interrupted by {signal.Signals(signum).name}; bag and summary '
                         f'written to {result.bag_path.parent}')


def as_scenario(scenario) -> Scenario:
    """A :class:`Scenario`, a shipped name or a path -> :class:`Scenario`."""
    return scenario if isinstance(scenario, Scenario) else load_scenario(str(scenario))


@contextlib.contextmanager
def _environment(values: Mapping[str, str]):
    old = {k: os.environ.get(k) for k in values}
    os.environ.update(values)
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class _Signals:
    """SIGINT/SIGTERM -> a flag the run loop polls (only in the main thread); ``on_signal``
    runs in the handler too (the run loop sets it to end the current spin slice at once)."""

    def __init__(self, on_signal: Callable[[], None] = lambda: None):
        self.signum: int | None = None
        self.on_signal = on_signal
        self._old = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        self.signum = signum
        self.on_signal()

    def __exit__(self, *exc):
        for sig, handler in self._old.items():
            signal.signal(sig, handler)


def _parameters(values: Mapping) -> list:
    from rclpy.parameter import Parameter
    return [Parameter(k, value=v) for k, v in values.items()]


def propagator_parameters(scenario: Scenario, *, controller_timeout_s: float,
                          max_dv_m_s: float | None) -> dict:
    """The propagator node's parameters for a scenario."""
    force = scenario.force_model
    params = {
        'spacecraft': list(scenario.names),
        'maneuverable': list(scenario.maneuverable) or [''],
        'epoch': scenario.epoch,
        'output_step_s': scenario.output_step_s,
        'duration_s': scenario.duration_s,
        'controllers': [horizon_name(scenario)],
        'controller_timeout_s': float(controller_timeout_s),
        'initial_states': [float(x) for x in scenario.states0.reshape(-1)],
        'earth': force.earth.name,
        'zonal_degree': force.zonal_degree,
        'drag_model': force.drag_model or '',
        'rtol': float(force.rtol or 0.0),
        'ballistic_coefficients': [b if math.isfinite(b) else 0.0
                                   for b in scenario.ballistic_coefficients],
    }
    if max_dv_m_s is None:
        max_dv_m_s = scenario.max_dv_m_s
    if max_dv_m_s is not None:
        params['max_dv_m_s'] = float(max_dv_m_s)
    return params


def horizon_name(scenario: Scenario) -> str:
    """The name the run's controller declares its horizon under (NAME for ``external:NAME``)."""
    return external_controller(scenario.controller) or scenario.controller


def external_instructions(scenario: Scenario, domain_id: int, localhost_only: bool,
                          timeout_s: float, namespace: str = '') -> str:
    """What to tell the user who must start an ``external:NAME`` controller's node (in the
    run's ``namespace``, if it has one)."""
    from leo_dynamics.nodes import absolute, clock_remap, horizon_topic
    name = external_controller(scenario.controller)
    env = ros_environment(domain_id, localhost_only)
    prefix = ' '.join(f'{k}={v}' for k, v in env.items())
    where = ''
    if namespace:
        where = (f'  in the run\'s namespace: a node using relative names, started with '
                 f'--ros-args -r __ns:={namespace} {" ".join(clock_remap(namespace)[1:])}\n')
    return (
        f'external controller {name!r}: waiting up to {timeout_s:g} s for its node on '
        f'{prefix}.\n'
        f'  it subscribes {absolute("formation/<sc>/state", namespace)} (nav_msgs/Odometry; '
        f'<sc>: {", ".join(scenario.names)}),\n'
        f'  publishes burns on {absolute("formation/<sc>/maneuver", namespace)} '
        f'(geometry_msgs/Vector3Stamped, stamp = epoch, frame eci or <sc>/rtn; <sc>: '
        f'{", ".join(scenario.maneuverable)})\n'
        f'  and its horizon on {absolute(horizon_topic(name), namespace)} '
        f'(diagnostic_msgs/DiagnosticArray, reliable transient-local: horizon_s, sample_s, '
        f'sent_<sc>); see docs/graph.md.\n{where}'
        f'  e.g.: source scripts/_env.sh && {prefix} python examples/external_controller.py '
        f'--name {name}')


def guidance_parameters(scenario: Scenario) -> dict:
    """The guidance node's parameters for a scenario."""
    return {
        'use_sim_time': True,
        'controller': scenario.controller,
        'controller_params': json.dumps(dict(scenario.controller_params)),
        'spacecraft': list(scenario.names),
        'maneuverable': list(scenario.maneuverable) or [''],
        'epoch': scenario.epoch,
        'output_step_s': scenario.output_step_s,
        'duration_s': scenario.duration_s,
        'earth': scenario.force_model.earth.name,
        'zonal_degree': scenario.force_model.zonal_degree,
        'drag_model': scenario.force_model.drag_model or '',
        'rtol': float(scenario.force_model.rtol or 0.0),
        'initial_states': [float(x) for x in scenario.states0.reshape(-1)],
        'designed_states': [float(x) for x in scenario.designed_states0.reshape(-1)],
    }


def bag_metadata(scenario: Scenario, namespace: str = '') -> dict[str, str]:
    """The bag's ``leo`` metadata record (``BagWriter.set_metadata``, also rosbag2's
    ``custom_data``): what the states are (:func:`leo_bringup.export.run_metadata`: scenario,
    frame, epoch, time scale, force model, software version) and how the run was made
    (``scenario_file``, ``days``, ``controller``: ``leo sim --replay`` rebuilds the scenario
    from them; ``namespace``, the run's ROS namespace, ``/`` for none: the readers find the
    topics under it, :func:`leo_bringup.bag.bag_namespace`)."""
    from leo_dynamics.nodes import normalize_namespace
    from .export import run_metadata
    return {**run_metadata(scenario), 'scenario_file': str(scenario.source),
            'days': repr(float(scenario.duration_days)), 'controller': scenario.controller,
            'namespace': normalize_namespace(namespace) or '/'}


def node_options(namespace: str) -> dict:
    """The node keyword arguments that put a node of a run in ``namespace``: the namespace,
    and ``/clock`` remapped into it (``leo_dynamics.nodes.clock_remap``: the propagator's
    clock and every node's time source, so formations sharing a domain keep their own sim
    time); nothing without a namespace."""
    from leo_dynamics.nodes import clock_remap, normalize_namespace
    ns = normalize_namespace(namespace)
    return {'namespace': ns, 'cli_args': clock_remap(ns)} if ns else {}


def science_available() -> bool:
    """Whether leo_science's node can be started."""
    try:
        return importlib.util.find_spec('leo_science.nodes.science') is not None
    except ModuleNotFoundError:  # leo_science.nodes itself is missing
        return False


#: Environment variable that keeps a run in its own process(es) (``0``; see :func:`use_helpers`).
HELPERS_VARIABLE = 'LEO_HELPERS'
#: Shortest run [days] that starts the helper processes by default. Starting them costs
#: about 0.8-1.6 s (their imports; the graph waits for the science worker's first answer);
#: they save about 0.11 s a simulated day (benchmarks/results/helpers.json, two hosts: 1 day
#: 1.16 s with them against 0.45 s, 10 days 2.94 s against 3.28 s, 30 days 7.56 s against
#: 10.02 s; on a slower one 2.10 / 0.64 s, 3.99 / 4.74 s, 12.06 / 13.79 s): at 10 days they
#: were ahead on both.
HELPERS_MIN_DAYS = 10.0


def use_helpers(requested: bool | None = None, days: float = math.inf) -> bool:
    """Whether a run of ``days`` starts its helper processes beside the graph: the summary's
    bag analysis while the bag is written (:mod:`leo_bringup.bag_follower`) and, in one
    process, the science node's computation (:mod:`leo_science.worker`). ``requested``
    decides where given; else yes for a run of :data:`HELPERS_MIN_DAYS` or more, unless
    :data:`HELPERS_VARIABLE` is ``0`` or the machine has one core (where they could only
    compete with the graph). The bag and the summary are the same either way."""
    if requested is not None:
        return bool(requested)
    return (days >= HELPERS_MIN_DAYS and os.environ.get(HELPERS_VARIABLE, '1') != '0'
            and (os.cpu_count() or 1) >= 2)


def _build_science(scenario: Scenario, context, common: dict, offload: bool = False):
    """The graph's science node (``offload``: its science in a worker process, so that a
    one-process graph's executor keeps its core; leo_science.worker)."""
    from leo_science.nodes.science import ScienceNode
    kwargs = dict(common)
    kwargs['parameter_overrides'] = _parameters({'use_sim_time': True, 'offload': offload,
                                                 **science_parameters(scenario)})
    return ScienceNode(**kwargs)


def science_parameters(scenario: Scenario) -> dict:
    """The science node's parameters from the scenario's ``science`` block and epoch."""
    params = {'epoch': scenario.epoch, 'spacecraft': list(scenario.names)}
    params.update(scenario.science)
    return params


def events_executor(context):
    """An EventsExecutor, also where ``sys.stderr`` is not a real file (pytest's capture).

    Its factory calls ``faulthandler.enable()``, which needs ``sys.stderr.fileno()``; the
    process's original stderr serves when the current one has no file descriptor.
    """
    from rclpy.experimental.events_executor import EventsExecutor
    try:
        sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        saved, sys.stderr = sys.stderr, sys.__stderr__
        try:
            return EventsExecutor(context=context)
        finally:
            sys.stderr = saved
    return EventsExecutor(context=context)


def _type_name(msg_type) -> str:
    return f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'


#: Longest wait, at the end of a run, for every producer's last messages and final progress
#: report to reach the recorder [s] (in one process they are there at once).
FINAL_COUNTS_TIMEOUT_S = 30.0
#: Topics of every node that are never recorded.
_NODE_TOPICS = ('/rosout', '/parameter_events')


def node_topics(node) -> list[tuple[str, str]]:
    """The recorded topics a node publishes, as (topic, ``pkg/msg/Type``)."""
    from .recorder import is_hidden_topic
    return [(pub.topic_name, _type_name(pub.msg_type)) for pub in node.publishers
            if pub.topic_name not in _NODE_TOPICS and not is_hidden_topic(pub.topic_name)]


def followers(scenario: Scenario, science: bool) -> list[str]:
    """The nodes the propagator may not run far ahead of (flow control: what they have not
    reported, or the recorder not yet written, is what the recorder buffers): the guidance
    node (unless external), the science node when it runs, and the recorder. Only for
    ``--processes``: in one process the pacing echo already keeps every node within a batch
    or two, and waiting on reports would only add idle time."""
    out = [] if external_controller(scenario.controller) else ['guidance']
    if science:
        out.append('science')
    return out + ['recorder']


def recording_plan(scenario: Scenario, topics_by_producer: Mapping[str, list],
                   namespace: str = '') -> dict:
    """The recorder's keyword arguments for a graph whose producing nodes (``propagator``,
    ``guidance``, ``science``: the names they report progress under) publish the given
    topics (fully qualified, as :func:`node_topics` gives them): whose progress proves which
    topics, which topics are commanded burns (logged at the commanding sample) and which are
    the horizon declarations that tell it; ``namespace``: the run's."""
    from leo_dynamics.nodes import absolute, maneuver_topic
    producers = {name: [t[0] if isinstance(t, (list, tuple)) else t for t in topics]
                 for name, topics in topics_by_producer.items()}
    guidance = set(producers.get('guidance', ()))
    burns = {absolute(maneuver_topic(sc), namespace): sc for sc in scenario.maneuverable}
    commanded = {topic: sc for topic, sc in burns.items() if topic in guidance}
    horizons = {t: t for t in guidance if t not in commanded}
    return {'producers': producers, 'commanded': commanded, 'horizons': horizons,
            'formation': namespace}


def wait_for_final_counts(spin_once, recorder, timeout_s: float) -> bool:
    """Spin until the recorder has every producer's final report and all the messages it
    counts (or ``timeout_s`` has passed); returns whether it has."""
    deadline = time.monotonic() + timeout_s
    while not recorder.complete:
        if time.monotonic() > deadline:
            return False
        spin_once()
    return True


def _graph_ready(nodes, recorder) -> bool:
    """Every publisher of every node has matched every subscription on its topic."""
    wanted = Counter(sub.topic_name for node in nodes + [recorder] for sub in node.subscriptions)
    for node in nodes:
        for pub in node.publishers:
            if pub.topic_name in ('/rosout', '/parameter_events'):
                continue
            if pub.get_subscription_count() < wanted[pub.topic_name]:
                return False
    return True


def wait_for_graph(executor, nodes, recorder, signals, what: str = 'the graph') -> None:
    """Spin until :func:`_graph_ready` (or a signal); :class:`RunFailure` after
    :data:`STARTUP_TIMEOUT_S`."""
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while not _graph_ready(nodes, recorder):
        executor.spin_once(timeout_sec=0.01)
        if signals.signum is not None:
            return
        if time.monotonic() > deadline:
            raise RunFailure(f'{what} did not connect within {STARTUP_TIMEOUT_S:g} s')


def close_bag(recorder, writer, tmp_path: Path, bag_path: Path) -> str | None:
    """Finish a run's bag (the recorder writes what it still buffers, in order) and rename
    ``tmp_path`` to ``bag_path``; returns the error of a failed write (a full disk: the bag
    keeps every finished chunk), else ``None``."""
    error = None
    try:
        if recorder is not None:
            recorder.close()
        else:
            writer.close()
    except OSError as err:
        error = f'the bag could not be written: {err}'
    os.replace(tmp_path, bag_path)
    return error


def outcome(result: RunResult, status: str, error: str | None, signum) -> RunResult:
    """``result`` of a finished run; :class:`RunInterrupted` or :class:`RunFailure` else."""
    if status == 'interrupted':
        raise RunInterrupted(signum or signal.SIGINT, result)
    if status == 'failed':
        raise RunFailure(error)
    return result


def run(scenario, *, days: float | None = None, controller: str | None = None,
        out_dir=DEFAULT_OUT_DIR, processes: bool = False, domain_id: int | None = None,
        progress: Callable[[float, float, float], None] | None = None,
        controller_timeout_s: float = 30.0, max_dv_m_s: float | None = None,
        localhost_only: bool = True, science: bool | None = None,
        controller_object=None, notify: Callable[[str], None] | None = None,
        namespace: str = '', helpers: bool | None = None) -> RunResult:
    """Run a scenario's graph headless and record it.

    Parameters
    ----------
    scenario : Scenario, str or path
        A validated scenario, a shipped scenario name or a YAML path.
    days : float, optional
        Run length (overrides the scenario's ``duration_days``).
    controller : str, optional
        Registered controller name, or ``external:NAME`` for a node outside the graph
        (overrides the scenario's).
    out_dir : path
        Directory for ``run.mcap`` and ``summary.json`` (created).
    processes : bool
        One process per node instead of one process for all.
    domain_id : int, optional
        DDS domain to use; by default a free one is leased for the run.
    progress : callable, optional
        ``progress(sim_s, total_s, wall_s)``, called a few times a second.
    controller_timeout_s : float
        Longest wall-clock wait for a controller before the run fails [s].
    max_dv_m_s : float, optional
        Largest burn the propagator accepts [m/s] (its default otherwise).
    localhost_only : bool
        Restrict DDS discovery to this host.
    science : bool, optional
        Start the science node (default: whenever leo_science provides it).
    controller_object : Controller, optional
        In-process runs only: use this controller object in the guidance node (tests).
    notify : callable, optional
        ``notify(text)`` receives what the user must be told before the run starts (where
        to start an external controller); default: written to stderr.
    namespace : str
        ROS namespace of every node of the run (``''``: none): the topics resolve under it
        (``/<namespace>/formation/leo1/state``) and ``/clock`` is remapped to
        ``/<namespace>/clock``, so several formations can share one DDS domain (each run
        with the same ``domain_id`` and its own namespace); the bag records the namespaced
        names and names the namespace in its ``leo`` metadata record.
    helpers : bool, optional
        Start the helper processes beside the graph (:func:`use_helpers`: the bag analysed
        while it is written; in one process, the science computed in a worker); default:
        where the machine has a core to spare and ``LEO_HELPERS`` is not ``0``, and in one
        process for runs of 10 days or more (``HELPERS_MIN_DAYS``). The bag and the summary
        are the same either way.

    Returns
    -------
    RunResult

    Raises
    ------
    InputError
        Bad scenario or options (nothing is started or written).
    RunFailure
        The run started but failed (bag and summary are still finalised).
    RunInterrupted
        SIGINT or SIGTERM (bag and summary finalised).
    """
    from leo_dynamics.validation import in_range
    scenario = as_scenario(scenario).with_overrides(days=days, controller=controller)
    in_range('controller_timeout_s', controller_timeout_s, 0.0, 3600.0, low_open=True, unit='s')
    if max_dv_m_s is not None:
        in_range('max_dv_m_s', max_dv_m_s, 0.0, None, low_open=True, unit='m/s')
    from leo_dynamics.nodes import normalize_namespace
    try:
        namespace = normalize_namespace(namespace)
    except ValueError as err:
        from leo_dynamics.validation import InputError
        raise InputError('namespace', str(err).split(': ', 1)[-1]) from None
    if science is None:
        science = science_available()
    external = external_controller(scenario.controller)
    if external is not None and controller_object is not None:
        from leo_dynamics.validation import InputError
        raise InputError('controller_object', f'cannot be hosted with the external controller '
                                              f'{scenario.controller!r} (no guidance node runs)')
    lease = allocate_domain(domain_id, namespace)
    try:
        from .outputs import prepare_out_dir
        out = prepare_out_dir('out_dir', out_dir)
        env = ros_environment(lease.domain_id, localhost_only)
        if external is not None:
            text = external_instructions(scenario, lease.domain_id, localhost_only,
                                         controller_timeout_s, namespace)
            if notify is None:
                sys.stderr.write(text + '\n')
                sys.stderr.flush()
            else:
                notify(text)
        if processes:
            # The children get the domain in their own environment; this process's stays
            # as it is (runs in several threads must not race on os.environ).
            from .processes import run_processes
            return run_processes(scenario, out, lease.domain_id, progress=progress,
                                 controller_timeout_s=controller_timeout_s,
                                 max_dv_m_s=max_dv_m_s, science=science,
                                 env={**os.environ, **env}, namespace=namespace,
                                 # (a thread here, which costs nothing to start)
                                 helpers=use_helpers(helpers))
        # rcl reads the discovery range from the environment at init; the domain id is
        # passed to rclpy.init directly.
        with _environment({'ROS_AUTOMATIC_DISCOVERY_RANGE':
                           env['ROS_AUTOMATIC_DISCOVERY_RANGE']}):
            from .inprocess import run_in_process
            return run_in_process(scenario, out, lease.domain_id, progress=progress,
                                  controller_timeout_s=controller_timeout_s,
                                  max_dv_m_s=max_dv_m_s, science=science,
                                  controller_object=controller_object, namespace=namespace,
                                  helpers=use_helpers(helpers, scenario.duration_days))
    finally:
        lease.release()


class _Slicer:
    """Futures that a steady timer completes every :data:`SLICE_S` (or a signal at once)."""

    def __init__(self, node):
        from rclpy.clock import Clock, ClockType
        self._future = None
        self._timer = node.create_timer(SLICE_S, self.end_slice,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))

    def next_slice(self):
        from rclpy.task import Future
        self._future = Future()
        return self._future

    def end_slice(self) -> None:
        if self._future is not None and not self._future.done():
            self._future.set_result(True)


class _ExternalWait:
    """Whether an external controller's node has joined the run's graph (bounded wait).

    Ready once, for :data:`SETTLE_S` in a row: some node publishes the controller's horizon
    topic; the propagator (``node``) is matched to every publisher of the topics it reads
    (the burns, the horizon) and to every reader of the topics it writes (the states); and
    the recorder has subscribed every published topic (the controller's burns and horizon
    among them). Discovery announces a node's endpoints one by one, so the settling time
    lets the rest of a newly seen node arrive. The wait starts at the first call of
    :meth:`ready` (once the graph's own nodes are connected).
    """

    SETTLE_S = 0.5

    def __init__(self, node, name: str, timeout_s: float, domain_id: int):
        self.node, self.name, self.timeout_s, self.domain_id = node, name, timeout_s, domain_id
        self._began = None
        self._since = None
        self.missing = 'not looked for yet'

    def ready(self) -> bool:
        now = time.monotonic()
        if self._began is None:
            self._began = now
        self.missing = _external_missing(self.node, self.name)
        if self.missing is not None:
            self._since = None
            return False
        if self._since is None:
            self._since = now
        return now - self._since >= self.SETTLE_S

    def timed_out(self) -> bool:
        return self._began is not None and time.monotonic() - self._began > self.timeout_s

    def failure(self) -> str:
        return (f'external controller {self.name!r} did not appear within {self.timeout_s:g} s '
                f'on ROS_DOMAIN_ID={self.domain_id}: {self.missing} (start it on that domain; '
                f'examples/external_controller.py)')


def _external_missing(node, name: str) -> str | None:
    """What an external controller's node still lacks in the graph (see _ExternalWait)."""
    from leo_dynamics.nodes import horizon_topic
    from .recorder import is_hidden_topic
    horizon = node.resolve_topic_name(horizon_topic(name))
    if node.count_publishers(horizon) == 0:
        return f'no node publishes {horizon}'
    # Only this run's topics (other formations may share the domain under their namespaces).
    namespace = node.get_namespace().rstrip('/')
    for sub in node.subscriptions:
        if not is_hidden_topic(sub.topic_name) and \
                sub.get_publisher_count() < node.count_publishers(sub.topic_name):
            return f'the propagator is not matched to every publisher of {sub.topic_name} yet'
    for pub in node.publishers:
        if pub.topic_name not in ('/rosout', '/parameter_events') and \
                not is_hidden_topic(pub.topic_name) and \
                pub.get_subscription_count() < node.count_subscribers(pub.topic_name):
            return f'the propagator is not matched to every reader of {pub.topic_name} yet'
    for topic, _types in node.get_topic_names_and_types():
        if topic in ('/rosout', '/parameter_events') or is_hidden_topic(topic) or \
                not node.count_publishers(topic) or \
                (namespace and topic != '/diagnostics' and not topic.startswith(namespace + '/')):
            continue
        if not any(info.node_name == 'recorder' and info.node_namespace == node.get_namespace()
                   for info in node.get_subscriptions_info_by_topic(topic)):
            return f'the recorder has not subscribed {topic} yet'
    return None
