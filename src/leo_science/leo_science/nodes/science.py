"""The science node: BRDF view geometry and flux estimates of every state step, on sim time.

A thin wrapper around :class:`leo_science.processor.ScienceProcessor`. It subscribes to
``/formation/<sc>/state`` (nav_msgs/Odometry, eci, m) of the reference and the companions;
once it holds all of them with the same ``header.stamp`` that step is complete. Complete
steps are processed in batches (the processor is vectorised; one step at a time costs
~1 ms, a batch of 30 about 0.05 ms per step, benchmarks/results/science.json): a batch is
flushed when it holds ``batch_steps`` steps or, on a wall-clock timer, every
``flush_period_s``, so the node keeps up with the propagator and still publishes within a
fraction of a second. Every output message carries the stamp of the state step it was
computed from. After batches it reports on the hidden ``/science/_progress``
(:class:`leo_dynamics.protocol.Progress`) how many messages it has published per topic and
that nothing it publishes later is stamped at or before the batch's last step (every
``PROGRESS_EVERY_STEPS`` steps), which the recorder needs to write the bag in order and the
propagator to keep its lead; :meth:`ScienceNode.finish` reports it done.
Topics: TOPICS.md.

Parameters: :data:`PARAMETERS` (config/science.yaml). Writable while it runs (``ros2 param
set``), from the next batch: ``publish_every``, ``line_of_sight``, ``in_band_every_step``,
``markers_every``, ``batch_steps``, ``flush_period_s``; the science itself is read-only.
"""

from __future__ import annotations

import dataclasses
import time
from collections import deque
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from leo_dynamics.constants import TOP_OF_ATMOSPHERE_ALTITUDE
from leo_dynamics.nodes import (GRAPH_QOS, PROGRESS_QOS, publish_held_back, raw_publish,
                                spin_main, state_topic)
from leo_dynamics.nodes.parameters import Param, ParameterTable, declare
from leo_dynamics.nodes.protocol import Progress, progress_to_message, progress_topic
from leo_dynamics.protocol import DONE_NS
from leo_dynamics.reference import PAPER_EPOCH
from leo_dynamics.timescales import EpochClock

from ..brdf import DEFAULT_SURFACES, SURFACES
from ..geometry import DEFAULT_LATITUDE_BAND_DEG
from ..batch_outputs import BatchComputer
from ..processor import ScienceConfig, ScienceProcessor
from ..quadrature import RULES
from ..worker import ANSWER_TIMEOUT_S, ScienceWorker, WorkerError
from ._cdr import odometry_stamps_positions_velocities
from . import ANGLES_TOPIC, FLUX_TOPIC, IN_BAND_TOPIC, TARGET_TOPIC, line_of_sight_topic
from .markers import MARKERS_TOPIC

#: Steps between two /formation/markers (one MarkerArray costs ~1 ms to build: every 30 min of
#: a 60 s run keeps it a few per cent of the run and of the bag).
MARKERS_EVERY_STEPS = 30

#: The node's parameters, its one definition (descriptors, start checks, yaml file:
#: config/science.yaml). Writable while it runs, from the next batch: publish_every,
#: line_of_sight, in_band_every_step, markers_every, batch_steps, flush_period_s (a topic that
#: starts then, /science/<sc>/line_of_sight or /formation/markers, is recorded by a run's
#: recorder only if it was on at the start). The science itself (epoch, spacecraft, band,
#: altitude, quadrature, surfaces) is read-only: its statistics cover the whole run.
PARAMETERS = ParameterTable(
    Param('epoch', PAPER_EPOCH, 'scenario epoch, UTC (ROS time at t = 0)'),
    Param('spacecraft', ['ref', 'leo1', 'leo2', 'leo3'],
          'spacecraft names; the reference (its nadir is the target) and companions'),
    Param('reference', 'ref', 'name of the virtual reference'),
    Param('latitude_band_deg', DEFAULT_LATITUDE_BAND_DEG, 'scored |latitude| of the target',
          'deg', '[0, 90]'),
    Param('toa_altitude_km', TOP_OF_ATMOSPHERE_ALTITUDE / 1e3,
          'top of the atmosphere, where the target sits', 'km', '[0, 1000]'),
    Param('quadrature', 'gauss-legendre', "the ideal array's rule", choices=tuple(RULES)),
    Param('surfaces', list(DEFAULT_SURFACES), 'surfaces scored', choices=tuple(SURFACES)),
    Param('batch_steps', 480, 'complete steps processed together at most', '', '[1, inf)',
          read_only=False),
    Param('flush_period_s', 0.05, 'period of the flush of a partial batch', 's, wall clock',
          '(0, inf)', read_only=False),
    Param('publish_every', 1, 'publish every n-th step (all steps enter the statistics)', '',
          '[1, inf)', read_only=False),
    Param('line_of_sight', False, 'also publish /science/<sc>/line_of_sight every step',
          read_only=False),
    Param('in_band_every_step', False, 'publish /science/in_band every step, not only on '
                                       'change', read_only=False),
    Param('markers_every', MARKERS_EVERY_STEPS, 'publish /formation/markers every n-th step '
                                                '(0: never); the trails hold every step', '',
          '[0, inf)', read_only=False),
    Param('offload', False, 'compute the science in a worker process beside the node '
                            '(leo_science.worker; the same outputs), so that a one-process '
                            "graph's executor keeps its core"),
)


@dataclass(frozen=True)
class _Batch:
    """A batch sent to be processed: its steps, the run's index of its first published
    step, and the publish_every it was sent with."""

    steps: int
    first_step: int
    publish_every: int


@dataclass(frozen=True)
class _States:
    """One spacecraft's states as read from its topic, in stamp order: stamps [ns since the
    Unix epoch], positions [m] (n, 3) and velocities [m/s] (n, 3; NaN where not read)."""

    stamps: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray

    @classmethod
    def empty(cls) -> '_States':
        return cls(np.empty(0, dtype=np.int64), np.empty((0, 3)), np.empty((0, 3)))

    def extend(self, stamps, positions, velocities) -> '_States':
        return _States(np.concatenate([self.stamps, stamps]),
                       np.concatenate([self.positions, positions]),
                       np.concatenate([self.velocities, velocities]))

    def select(self, rows) -> '_States':
        return _States(self.stamps[rows], self.positions[rows], self.velocities[rows])


@dataclass(frozen=True)
class _Steps:
    """Complete steps, in stamp order: stamps [ns], every spacecraft's position [m]
    (``states``: sc -> (n, 3)) and the reference's velocity [m/s] (n, 3; NaN where not
    read)."""

    stamps: np.ndarray
    states: dict
    velocities: np.ndarray

    @classmethod
    def empty(cls, names) -> '_Steps':
        return cls(np.empty(0, dtype=np.int64), {sc: np.empty((0, 3)) for sc in names},
                   np.empty((0, 3)))

    def append(self, stamps, states, velocities) -> '_Steps':
        return _Steps(np.concatenate([self.stamps, stamps]),
                      {sc: np.concatenate([rows, states[sc]]) for sc, rows in self.states.items()},
                      np.concatenate([self.velocities, velocities]))

    def split(self, n: int) -> tuple['_Steps', '_Steps']:
        """The first ``n`` steps and the rest."""
        return (_Steps(self.stamps[:n], {sc: rows[:n] for sc, rows in self.states.items()},
                       self.velocities[:n]),
                _Steps(self.stamps[n:], {sc: rows[n:] for sc, rows in self.states.items()},
                       self.velocities[n:]))


@dataclass(frozen=True)
class NodeSettings:
    """The node's own parameters (the science ones go to :class:`ScienceConfig`)."""

    batch_steps: int
    flush_period_s: float
    publish_every: int
    line_of_sight: bool
    in_band_every_step: bool
    markers_every: int = MARKERS_EVERY_STEPS

    def __post_init__(self):
        for field in dataclasses.fields(self):     # the table's ranges (InputError)
            PARAMETERS[field.name].check(getattr(self, field.name))


#: Steps between two progress reports (each costs a message; the propagator may run
#: max_lead_steps beyond the last one).
PROGRESS_EVERY_STEPS = 120


def _with_sim_time(overrides, cli_args=None):
    """The overrides with ``use_sim_time`` true unless the caller or the user's command line
    (``-p use_sim_time:=false``, a parameter file) sets it: the node runs on ``/clock`` by
    default, and the user's choice wins."""
    overrides = list(overrides or [])
    if any(p.name == 'use_sim_time' for p in overrides):
        return overrides
    args = ' '.join(cli_args or [])
    if 'use_sim_time' in args or '--params-file' in args:
        return overrides          # rclpy applies the command line's value (or the file's)
    overrides.append(Parameter('use_sim_time', value=True))
    return overrides


def _process_args() -> list[str]:
    """The process's command line (what rclpy.init parses when given no arguments)."""
    import sys
    return list(sys.argv)


class ScienceNode(Node):
    """Publishes the view geometry and the flux estimates of each complete state step.

    Parameters
    ----------
    processor : ScienceProcessor, optional
        The processor to feed (tests and the replayer inject one); built from the node's
        parameters when omitted. An injected processor's configuration wins over them.
    **node_kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides`` ...);
        ``use_sim_time`` defaults to true.
    """

    def __init__(self, processor: ScienceProcessor | None = None, *,
                 node_name: str = 'science', **node_kwargs):
        node_kwargs['parameter_overrides'] = _with_sim_time(
            node_kwargs.get('parameter_overrides'),
            node_kwargs.get('cli_args') or _process_args())
        super().__init__(node_name, **node_kwargs)
        p = declare(self, PARAMETERS, self._on_parameters)
        self.settings = NodeSettings(int(p['batch_steps']), float(p['flush_period_s']),
                                     int(p['publish_every']), bool(p['line_of_sight']),
                                     bool(p['in_band_every_step']), int(p['markers_every']))
        if processor is None:
            companions = tuple(sc for sc in p['spacecraft'] if sc != p['reference'])
            config = ScienceConfig.from_scenario(
                {'latitude_band_deg': p['latitude_band_deg'],
                 'toa_altitude_km': p['toa_altitude_km'], 'quadrature': p['quadrature'],
                 'surfaces': list(p['surfaces'])}, epoch=p['epoch'])
            config = dataclasses.replace(config, reference=p['reference'],
                                         companions=companions)
        else:
            config = processor.config
        self._config = cfg = config
        self._epoch_clock = EpochClock(cfg.epoch)
        self._names = (cfg.reference,) + tuple(cfg.companions)
        # The science itself: here (an injected processor always), or in a worker process.
        self._worker = ScienceWorker(cfg) if processor is None and p['offload'] else None
        self._computer = None
        if self._worker is None:
            self._computer = BatchComputer(processor if processor is not None
                                           else ScienceProcessor(cfg))

        self._los_pubs = {sc: self.create_publisher(Vector3Stamped, line_of_sight_topic(sc),
                                                    GRAPH_QOS)
                          for sc in cfg.companions} if self.settings.line_of_sight else {}
        # One named-value record per topic and step, SI (leo_science.records, TOPICS.md).
        self._angles_pub = self.create_publisher(JointState, ANGLES_TOPIC, GRAPH_QOS)
        self._target_pub = self.create_publisher(JointState, TARGET_TOPIC, GRAPH_QOS)
        self._in_band_pub = self.create_publisher(DiagnosticArray, IN_BAND_TOPIC, GRAPH_QOS)
        self._flux_pub = self.create_publisher(JointState, FLUX_TOPIC, GRAPH_QOS)
        self._markers_pub = (self.create_publisher(MarkerArray, MARKERS_TOPIC, GRAPH_QOS)
                             if self.settings.markers_every else None)
        # Raw subscriptions whose callback is a list's append (no Python frame per message):
        # the stamps and positions are read in bulk at the next flush (see _cdr). The last
        # spacecraft's callback also starts a flush once a batch's worth has come.
        self._queues: dict[str, list] = {sc: [] for sc in self._names}
        for sc in self._names:
            callback = (self._on_last_state if sc == self._names[-1]
                        else self._queues[sc].append)
            self.create_subscription(Odometry, state_topic(sc), callback, GRAPH_QOS, raw=True)

        self._in_worker: deque[_Batch] = deque()    # sent to the worker, in order
        # Per spacecraft, the states read but not yet part of a complete step.
        self._partial = {sc: _States.empty() for sc in self._names}
        self._complete = _Steps.empty(self._names)   # complete steps not yet processed
        self._step_count = 0
        #: Steps processed and messages published so far.
        self.processed = 0
        self.published = 0
        # Messages published per topic, and the earliest stamp a later message can have.
        markers = [self._markers_pub] if self._markers_pub is not None else []
        self._sends = {}
        self._counts = {pub: 0 for pub in [*self._los_pubs.values(), self._angles_pub,
                                           self._target_pub, self._in_band_pub, self._flux_pub,
                                           *markers]}
        self._low_ns = 0
        self._reported = 0
        self._idle_at = -1
        self._done = False
        self._progress_pub = self.create_publisher(DiagnosticArray, progress_topic(node_name),
                                                   PROGRESS_QOS)
        self._flush_timer = self.create_timer(self.settings.flush_period_s, self._on_timer,
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_parameters(self, changed: dict) -> None:
        """A writable parameter was set (``ros2 param set``): from the next batch on."""
        self.settings = dataclasses.replace(self.settings, **changed)
        s, cfg = self.settings, self._config
        if s.line_of_sight and not self._los_pubs:
            self._los_pubs = {sc: self.create_publisher(Vector3Stamped, line_of_sight_topic(sc),
                                                        GRAPH_QOS) for sc in cfg.companions}
            self._counts.update({pub: 0 for pub in self._los_pubs.values()})
        if s.markers_every and self._markers_pub is None:
            self._markers_pub = self.create_publisher(MarkerArray, MARKERS_TOPIC, GRAPH_QOS)
            self._counts[self._markers_pub] = 0
        if 'flush_period_s' in changed:
            self.destroy_timer(self._flush_timer)
            self._flush_timer = self.create_timer(s.flush_period_s, self._on_timer,
                                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info('set ' + ', '.join(f'{k} = {v!r}' for k, v in changed.items()))

    @property
    def processor(self) -> ScienceProcessor:
        """The processor (not with ``offload``: it lives in the worker), with every complete
        step received so far processed.

        Pending steps are published too while the node's context is up (after a shutdown
        they still enter the statistics).
        """
        if self._computer is None:
            raise AttributeError('the science node computes in a worker process (offload): '
                                 'use summary()')
        self.flush(publish=self.context.ok())
        return self._computer.processor

    @property
    def taken(self) -> int:
        """Complete steps received so far (processed, in the worker, or waiting for the next
        batch)."""
        self._take_states()
        return (self.processed + sum(batch.steps for batch in self._in_worker)
                + len(self._complete.stamps))

    def summary(self) -> dict:
        """summary.json's ``science`` block, after processing every complete step (and
        publishing the outputs while the node's context is up)."""
        publish = self.context.ok()
        self.flush(publish=publish)
        if self._worker is None:
            return self._computer.processor.summary()
        outputs, summary = self._worker.summary()
        self._take_outputs(outputs, publish)
        return summary

    def destroy_node(self):
        if self._worker is not None:
            self._worker.close()
        return super().destroy_node()

    def _on_last_state(self, raw: bytes) -> None:
        queue = self._queues[self._names[-1]]
        queue.append(raw)
        if len(queue) >= self.settings.batch_steps:
            self.flush()

    def _take_states(self) -> None:
        """Read the queued state messages; move the steps every spacecraft has a state of
        to the complete ones. States come in stamp order: a step older than the newest
        complete one that some spacecraft lacks can no longer complete (dropped, with a
        warning)."""
        reference = self._config.reference
        for sc, queue in self._queues.items():
            if queue:
                raws = queue[:]
                del queue[:len(raws)]
                with_velocity = self._markers_pub is not None and sc == reference
                stamps, positions, velocities = odometry_stamps_positions_velocities(
                    raws, velocities=with_velocity)
                if velocities is None:
                    velocities = np.full((len(stamps), 3), np.nan)
                self._partial[sc] = self._partial[sc].extend(stamps, positions, velocities)
        complete = None
        for held in self._partial.values():
            complete = held.stamps if complete is None else np.intersect1d(complete,
                                                                          held.stamps)
        if complete is None or complete.size == 0:
            return
        newest = complete[-1]
        steps = {}
        for sc, held in self._partial.items():
            taken = np.isin(held.stamps, complete)
            stale = ~taken & (held.stamps < newest)
            for stamp in held.stamps[stale].tolist():
                self.get_logger().warning(f'dropping incomplete state step at {stamp} ns')
            steps[sc] = held.select(taken)
            self._partial[sc] = held.select(held.stamps > newest)
        self._complete = self._complete.append(
            complete, {sc: steps[sc].positions for sc in self._names},
            steps[reference].velocities)

    def flush(self, publish: bool = True) -> None:
        """Process (and publish, unless told not to) every complete step not yet processed;
        with ``offload`` send them to the worker, and publish what it has sent back."""
        self._take_ready()
        self._take_states()
        while len(self._complete.stamps):
            self._process(publish)

    def _process(self, publish: bool) -> None:
        """Send (or compute) the next batch of at most ``batch_steps`` complete steps."""
        s = self.settings
        n = min(len(self._complete.stamps), s.batch_steps)
        steps, self._complete = self._complete.split(n)
        stamps = steps.stamps
        t = self._epoch_clock.t_from_unix_ns_many(stamps)
        # Markers need the reference's velocity at every step (markers off, or switched on
        # within this batch: no trail to draw yet).
        markers = bool(publish and s.markers_every and not np.isnan(steps.velocities).any())
        job = dict(stamps=stamps, t=t, states=steps.states,
                   v_ref=steps.velocities if markers else None,
                   first_step=self._step_count, markers_every=s.markers_every if markers else 0,
                   line_of_sight=bool(s.line_of_sight and self._los_pubs), publish=publish,
                   publish_every=s.publish_every, in_band_every_step=s.in_band_every_step)
        batch = _Batch(n, self._step_count, s.publish_every)
        if publish:
            self._step_count += n
        if self._worker is None:
            self._publish_outputs(batch, self._computer.compute(**job))
        else:
            self._worker.submit(n, **job)
            self._in_worker.append(batch)

    def _take_ready(self, timeout_s: float | None = 0.0) -> None:
        """Publish the worker's outputs that have come back (waiting up to ``timeout_s`` for
        the first)."""
        if self._worker is not None and self._in_worker:
            self._take_outputs(self._worker.take(timeout_s), self.context.ok())

    def _take_outputs(self, answers, publish: bool) -> None:
        for answer in answers:
            if answer[0] == 'outputs':
                self._publish_outputs(self._in_worker.popleft(), answer[2], publish)

    def _publish_outputs(self, batch: '_Batch', outputs, publish: bool = True) -> None:
        """A processed batch: counted, and its records and markers published (outputs None:
        it went into the statistics only)."""
        self.processed += batch.steps
        if outputs is None or not publish:
            return
        # Serialized where they were computed (BatchComputer: RecordMessages, the markers).
        publishers = self._publishers_by_key()
        publish_one = self._publish
        for key, data in outputs.messages:
            # (_publish: held back like every other message when a reader lags)
            publish_one(publishers[key], data)
        # States arrive in stamp order, so every later step is stamped after this batch.
        self._low_ns = max(self._low_ns, int(outputs.stamps[-1]) + 1)
        if self.processed - self._reported >= PROGRESS_EVERY_STEPS:
            self._publish_progress()

    def _publishers_by_key(self) -> dict:
        """RecordMessages' topic keys -> this node's publishers."""
        out = {'angles': self._angles_pub, 'in_band': self._in_band_pub,
               'target': self._target_pub, 'flux': self._flux_pub,
               'markers': self._markers_pub}
        out.update({f'line_of_sight/{sc}': pub for sc, pub in self._los_pubs.items()})
        return out

    def _on_timer(self) -> None:
        before = self.processed
        self.flush()
        if before == self.processed == self._idle_at and self.processed > self._reported \
                and not self._done:
            # Idle for a tick (the propagator may be held back, waiting for this): report
            # the last steps.
            self._publish_progress()
        self._idle_at = self.processed

    def progress(self) -> Progress:
        """What this node has published so far (:class:`leo_dynamics.protocol.Progress`)."""
        return Progress(self.get_name(), {pub.topic_name: n for pub, n in self._counts.items()},
                        DONE_NS if self._done else self._low_ns)

    def _publish_progress(self) -> None:
        self._reported = self.processed
        self._progress_pub.publish(progress_to_message(self.progress()))

    def finish(self) -> None:
        """The run has ended: process and publish what is left, then report done."""
        self.flush()
        deadline = time.monotonic() + ANSWER_TIMEOUT_S
        while self._in_worker:
            left = deadline - time.monotonic()
            if left <= 0:
                raise WorkerError(f'the science worker has not answered for '
                                  f'{ANSWER_TIMEOUT_S:g} s')
            self._take_ready(left)
        self._done = True
        self._publish_progress()

    def _publish(self, publisher, data: bytes) -> None:
        send = self._sends.get(publisher)
        if send is None:     # rclpy's publish without its per-call wrapper (raw_publish)
            send = self._sends[publisher] = raw_publish(publisher)
        try:
            send(data)  # serialized already (see _cdr)
        except _rclpy.RCLError:     # the recorder in another process lags: wait for it
            publish_held_back(publisher, data)
        self.published += 1
        self._counts[publisher] += 1


def main(args=None) -> None:
    """``ros2 run``-style entry point: parameters from the command line."""
    spin_main(ScienceNode, args)
