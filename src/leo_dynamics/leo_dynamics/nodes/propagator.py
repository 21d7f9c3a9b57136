"""The propagator node: owns ``/clock``, publishes every spacecraft's state, applies burns.

A thin wrapper around :class:`leo_dynamics.propagation.Propagator`:

- publishes ``/clock`` and ``/formation/<sc>/state`` (nav_msgs/Odometry, SI, frame ``eci``,
  identity orientation so the twist is the inertial velocity) at every output step;
- takes burns from ``/formation/<sc>/maneuver`` (geometry_msgs/Vector3Stamped, stamp = burn
  epoch, frame ``eci`` or ``<sc>/rtn``), applies each exactly at its epoch (integrate to the
  epoch, add the impulse, restart) and reports it on ``/formation/<sc>/maneuver_applied``
  (``eci``) with ``/clock`` set to the burn epoch; a malformed burn (NaN, above
  ``max_dv_m_s``, epoch already integrated past or after the end, unknown frame) is logged and
  reported on ``/formation/<sc>/maneuver_rejected`` (stamped with the sample that commanded
  it), and the run goes on;
- publishes ``/formation/<sc>/relative`` (nav_msgs/Odometry, frame ``ref/rtn``): each
  spacecraft's position and velocity relative to the reference in its rotating RTN (Hill)
  frame, the formation-centred view plotting tools need (7,600 km coordinates hide 10 km
  of formation);
- steps deterministically (:class:`leo_dynamics.stepping.Stepper` keeps the books): it never
  integrates past the horizon every registered controller has declared on
  ``/guidance/<controller>/horizon`` (``docs/graph.md``), and ends the run with an error when
  a controller keeps it waiting for ``controller_timeout_s``;
- reports on the hidden ``/propagator/_progress`` what it has published per topic and the
  sim time below which it publishes nothing more (:class:`leo_dynamics.protocol.Progress`),
  which the recorder's reorder buffer needs to write the bag in order.

Payloads (horizons, status, applied and rejected burns, progress) are read and written only
through :mod:`leo_dynamics.nodes.protocol`.

The state published at a burn epoch is the state after the burn (as
:func:`leo_dynamics.propagation.propagate` returns it), so the bag equals the library's
trajectory for the same burns.

Parameters: :data:`PARAMETERS` (config/propagator.yaml). Writable while it runs
(``ros2 param set``): ``max_dv_m_s``, ``controller_timeout_s``, ``startup_timeout_s``,
``batch_steps``, ``max_lead_steps``, and before the start ``autostart``,
``expected_subscribers``, ``expected_recorders``; the rest is read-only.
"""

from __future__ import annotations

import dataclasses
import math
import struct
import time
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Empty

from ..constants import EARTH_MODELS
from ..forces import DRAG_MODELS, ZONAL_DEGREES
from ..frames import ECI_FRAME, relative_state_rtn
from ..maneuvers import Maneuver
from ..protocol import (DONE_NS, AppliedBurn, Progress, PropagatorStatus, ProtocolError,
                        RejectedBurn)
from ..stepping import Stepper, output_grid
from ..timescales import EpochClock
from . import (CLOCK_TOPIC, DIAGNOSTICS_TOPIC, GRAPH_QOS, HOLD_BACK_LIMIT_S, LATCHED_QOS,
               PACE_TOPIC, PROGRESS_QOS, STATUS_TOPIC, applied_topic, clock_cdr,
               horizon_topic, maneuver_topic, publish_held_back, raw_publish,
               rejected_topic, relative_child_frame, relative_topic, spin_main, stamp_ns,
               state_topic)
from .protocol import (applied_to_message, horizon_from_message, progress_from_message,
                       progress_to_message, progress_topic, rejected_to_message,
                       status_to_message)
from .cdr import publish_canonical
from .parameters import Param, ParameterTable, declare

#: Default largest accepted |dv| of one burn [m/s]: far above the paper's cm/s keeping burns
#: and its m/s-class deployment burns, far below anything a small spacecraft could do.
DEFAULT_MAX_DV_M_S = 50.0
#: Default time a controller may keep the propagator waiting [s, wall clock].
DEFAULT_CONTROLLER_TIMEOUT_S = 30.0
#: Default number of output steps integrated per call when no controller holds it back. A
#: batch's messages are built with numpy (fill_many), so its fixed cost (~40 numpy calls, the
#: relative states, the integrator call) is shared by all its steps: 10 simulated days took
#: 3.66 s against 4.18 s with 32 (best of 3 alternated runs each; 64 gave the same as 128).
#: The middleware pays a little for the bigger bursts: the transport floor alone took
#: 2.2-2.6 s against 1.9-2.0 s (benchmarks/README.md, graph).
DEFAULT_BATCH_STEPS = 128
#: Default lead over the slowest follower [samples]: 16 h at 60 s, about ten thousand
#: messages (7 MB) for the recorder to buffer (without a bound a --processes science node fell
#: days behind, and the recorder buffered a third of a 30-day run; with 240 the propagator
#: waited on the followers' reports: 30 days took 12.6 s of stepping against 8.8 s).
DEFAULT_MAX_LEAD_STEPS = 960
#: Samples between two progress reports (each costs a message; the recorder's buffer holds
#: about this many samples' messages more).
PROGRESS_EVERY_SAMPLES = 64
#: Longest wait [s, wall clock] for the ROS graph to name the node of a publisher on a
#: maneuver topic when a burn arrives: DDS discovers a publisher before the node information
#: that names it (ros_discovery_info), and the burn is judged by its publishers' node names.
NODE_NAME_WAIT_S = 2.0
#: What rmw reports as the node of a publisher whose node information has not arrived.
_UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'

#: The node's parameters, its one definition (descriptors, start checks, yaml file:
#: config/propagator.yaml). Writable while it runs: max_dv_m_s (the next burn received),
#: controller_timeout_s, startup_timeout_s, batch_steps, max_lead_steps (the next step),
#: autostart, expected_subscribers, expected_recorders (before the start).
PARAMETERS = ParameterTable(
    Param('spacecraft', ['ref', 'leo1', 'leo2', 'leo3'], 'published spacecraft, in state order'),
    Param('maneuverable', ['leo1', 'leo2', 'leo3'], "spacecraft that accept burns ('': none)"),
    Param('epoch', '2000-01-01T00:00:00Z', 'scenario epoch, UTC (ROS time at t = 0)'),
    Param('output_step_s', 60.0, 'state publication step', 's', '(0, inf)'),
    Param('duration_s', 86400.0, 'length of the run', 's', '(0, inf)'),
    Param('controllers', [''], "controllers whose planning horizon the propagator waits for "
                               "('': none)"),
    Param('controller_timeout_s', DEFAULT_CONTROLLER_TIMEOUT_S,
          'longest wait for a controller', 's, wall clock', '(0, inf)', read_only=False),
    Param('max_dv_m_s', DEFAULT_MAX_DV_M_S, 'largest accepted |dv| of one burn', 'm/s',
          '(0, inf)', read_only=False),
    Param('batch_steps', DEFAULT_BATCH_STEPS, 'output steps integrated per call when '
                                              'unconstrained', '', '[1, inf)', read_only=False),
    Param('initial_states', [0.0], 'N x 6 initial states in eci, row-major (used when no '
                                   'propagator is injected)', 'm, m/s', '(-inf, inf)'),
    Param('earth', 'jgm2', 'Earth model', choices=tuple(EARTH_MODELS)),
    Param('zonal_degree', 2, 'zonal harmonics: 0 = two-body, 2..6 = J2..Jn',
          choices=ZONAL_DEGREES),
    Param('drag_model', '', "atmosphere model ('': no drag)", choices=('', *DRAG_MODELS)),
    Param('rtol', 0.0, 'integrator tolerance, 0 for the library default', '', '[0, 1)'),
    Param('ballistic_coefficients', [0.0], 'm / (Cd A) per spacecraft, <= 0 for no drag',
          'kg/m^2', '[-inf, inf]'),
    Param('relative_to', 'ref', "spacecraft whose RTN frame the relative states are given in "
                                "('': no relative states)"),
    Param('autostart', False, 'start by itself once every state topic has '
                              'expected_subscribers matched subscribers (multi-process runs)',
          read_only=False),
    Param('expected_subscribers', 1, 'matched subscribers each state topic needs before '
                                     'autostart', '', '[0, inf)', read_only=False),
    Param('expected_recorders', 0, 'matched subscribers every other published topic (/clock, '
                                   'burns, status) needs before autostart: 1 when a recorder '
                                   'runs, so that it hears the run from its first message',
          '', '[0, inf)', read_only=False),
    Param('followers', [''], "nodes (their progress reports) the propagator may not run more "
                             "than max_lead_steps samples ahead of (flow control; '': none)"),
    Param('max_lead_steps', DEFAULT_MAX_LEAD_STEPS, 'samples the propagator may run ahead of '
                                                    'its slowest follower', '', '[1, inf)',
          read_only=False),
    Param('startup_timeout_s', 60.0, 'longest wait for those subscribers before the run fails',
          's, wall clock', '(0, inf)', read_only=False),
)


#: Own topics no recorder is waited for: rclpy's per-node topics (and the pacing echo,
#: hidden, whose name depends on the namespace).
_UNRECORDED = ('/rosout', '/parameter_events')


@dataclass(frozen=True)
class PropagatorSettings:
    """The node's parameters, read once and checked."""

    spacecraft: tuple[str, ...]
    maneuverable: tuple[str, ...]
    epoch: str
    output_step_s: float
    duration_s: float
    controllers: tuple[str, ...]
    controller_timeout_s: float
    max_dv_m_s: float
    batch_steps: int
    initial_states: tuple[float, ...]
    earth: str
    zonal_degree: int
    drag_model: str
    rtol: float
    ballistic_coefficients: tuple[float, ...]
    autostart: bool
    expected_subscribers: int
    startup_timeout_s: float = 60.0
    expected_recorders: int = 0
    relative_to: str = 'ref'
    followers: tuple[str, ...] = ()
    max_lead_steps: int = DEFAULT_MAX_LEAD_STEPS

    def __post_init__(self):
        if not self.spacecraft:
            raise ValueError('spacecraft: at least one spacecraft is needed')
        if not set(self.maneuverable) <= set(self.spacecraft):
            raise ValueError('maneuverable: every maneuverable spacecraft must be published')
        for field in dataclasses.fields(self):     # the table's types and ranges (InputError)
            PARAMETERS[field.name].check(getattr(self, field.name))


class _OdometryCdr:
    """A serialized nav_msgs/Odometry of one spacecraft, refilled in place per sample.

    Publishing pre-serialized CDR (XCDR1, little endian) skips building and serializing a
    Python message with two 36-element covariances for every state. The layout follows the
    type's field order with CDR alignment (each primitive aligned to its size, relative to
    the start of the data after the 4-byte encapsulation header); padding is zero.
    """

    def __init__(self, frame_id: str, child_frame_id: str):
        data = bytearray(b'\x00\x01\x00\x00')
        body = bytearray()

        def align(n):
            body.extend(b'\x00' * (-len(body) % n))

        def string(text):
            align(4)
            raw = text.encode() + b'\x00'
            body.extend(struct.pack('<I', len(raw)) + raw)

        body.extend(b'\x00' * 8)                     # header.stamp (sec, nanosec)
        string(frame_id)
        string(child_frame_id)
        align(8)
        self.position_offset = 4 + len(body)
        body.extend(struct.pack('<7d', 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0))  # identity
        body.extend(b'\x00' * 8 * 36)               # pose covariance
        self.velocity_offset = 4 + len(body)
        body.extend(b'\x00' * 8 * 6)                # twist linear, angular
        body.extend(b'\x00' * 8 * 36)               # twist covariance
        data.extend(body)
        self.buffer = data

    def fill(self, sec: int, nanosec: int, row) -> bytes:
        buf = self.buffer
        struct.pack_into('<iI', buf, 4, sec, nanosec)
        struct.pack_into('<3d', buf, self.position_offset, row[0], row[1], row[2])
        struct.pack_into('<3d', buf, self.velocity_offset, row[3], row[4], row[5])
        return bytes(buf)

    def fill_many(self, stamps: np.ndarray, rows) -> list[bytes]:
        """:meth:`fill` for n samples at once (the same bytes), built in one numpy array.

        ``stamps``: shape (n, 8) uint8, each sample's stamp as CDR writes it (int32 sec,
        uint32 nanosec, little endian; :func:`cdr_stamps`); ``rows``: shape (n, 6),
        position [m] and velocity [m/s].
        """
        rows = np.asarray(rows, dtype='<f8')
        n, size = len(rows), len(self.buffer)
        out = np.empty((n, size), dtype=np.uint8)
        out[:] = np.frombuffer(self.buffer, dtype=np.uint8)
        out[:, 4:12] = stamps
        p, v = self.position_offset, self.velocity_offset
        out[:, p:p + 24] = np.ascontiguousarray(rows[:, :3]).view(np.uint8)
        out[:, v:v + 24] = np.ascontiguousarray(rows[:, 3:]).view(np.uint8)
        blob = out.tobytes()
        return [blob[i:i + size] for i in range(0, n * size, size)]


def cdr_stamps(ns) -> np.ndarray:
    """Stamps [ns since the Unix epoch] as CDR writes a ``builtin_interfaces/Time``: shape
    (n, 8) uint8, int32 sec then uint32 nanosec, little endian (``divmod`` by 1e9, as
    :func:`leo_dynamics.nodes.clock_cdr`)."""
    ns = np.asarray(ns, dtype=np.int64)
    fields = np.empty((len(ns), 2), dtype='<u4')
    fields[:, 0] = (ns // 1_000_000_000).astype('<i4').view('<u4')
    fields[:, 1] = ns % 1_000_000_000
    return fields.view(np.uint8).reshape(len(ns), 8)


def clock_messages(stamps: np.ndarray) -> list[bytes]:
    """Serialized rosgraph_msgs/Clock messages (:func:`leo_dynamics.nodes.clock_cdr`'s bytes)
    of :func:`cdr_stamps` rows."""
    n = len(stamps)
    out = np.empty((n, 12), dtype=np.uint8)
    out[:, :4] = np.frombuffer(b'\x00\x01\x00\x00', dtype=np.uint8)
    out[:, 4:] = stamps
    blob = out.tobytes()
    return [blob[i:i + 12] for i in range(0, 12 * n, 12)]




class PropagatorNode(Node):
    """Publishes the formation's states on sim time and applies burns at their epochs.

    The stepping decisions (how far, which burns, which are refused) are
    :class:`leo_dynamics.stepping.Stepper`'s; this node translates messages to its calls,
    integrates and publishes.

    Parameters
    ----------
    propagator : leo_dynamics.propagation.Propagator, optional
        The integrator to step (tests pass a fake with ``t``, ``states``, ``advance`` and
        ``apply_impulse``). Built from the parameters when omitted.
    **node_kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides`` ...).
    """

    def __init__(self, propagator=None, *, node_name: str = 'propagator', **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        self.settings = self._read_parameters()
        s = self.settings
        self._epoch = EpochClock(s.epoch)
        self._propagator = propagator if propagator is not None else self._build_propagator()
        self._index = {sc: k for k, sc in enumerate(s.spacecraft)}
        self._stepper = Stepper(output_grid(s.duration_s, s.output_step_s),
                                spacecraft=s.spacecraft, maneuverable=s.maneuverable,
                                controllers=s.controllers, max_dv_m_s=s.max_dv_m_s,
                                followers=s.followers,
                                lead_s=s.max_lead_steps * s.output_step_s)
        self.t = float(self._propagator.t)
        self.end_s = self._stepper.end_s

        self._clock_pub = self.create_publisher(ClockMsg, CLOCK_TOPIC, GRAPH_QOS)
        self._state_pubs = [self.create_publisher(Odometry, state_topic(sc), GRAPH_QOS)
                            for sc in s.spacecraft]
        self._applied_pubs = {sc: self.create_publisher(Vector3Stamped, applied_topic(sc),
                                                        GRAPH_QOS) for sc in s.maneuverable}
        self._rejected_pubs = {sc: self.create_publisher(DiagnosticArray, rejected_topic(sc),
                                                         GRAPH_QOS) for sc in s.maneuverable}
        self._status_pub = self.create_publisher(DiagnosticArray, STATUS_TOPIC, LATCHED_QOS)
        # The same status for the ROS diagnostics aggregator (absolute topic, named after
        # this node's fully qualified name).
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                                      LATCHED_QOS)
        self._progress_pub = self.create_publisher(DiagnosticArray, progress_topic(node_name),
                                                   PROGRESS_QOS)
        self._relative_index = self._index.get(s.relative_to) if s.relative_to else None
        self._relative = []                    # (index in states, publisher, CDR template)
        if self._relative_index is not None:
            frame = f'{s.relative_to}/rtn'
            self._relative = [
                (k, self.create_publisher(Odometry, relative_topic(sc), GRAPH_QOS),
                 _OdometryCdr(frame, relative_child_frame(sc)))
                for k, sc in enumerate(s.spacecraft) if sc != s.relative_to]
            self._relative_others = [k for k, _pub, _template in self._relative]
        for sc in s.maneuverable:
            self.create_subscription(Vector3Stamped, maneuver_topic(sc),
                                     lambda msg, sc=sc: self._on_maneuver(sc, msg), GRAPH_QOS)
        for name in s.controllers:
            self.create_subscription(DiagnosticArray, horizon_topic(name),
                                     lambda msg, name=name: self._on_horizon(name, msg),
                                     LATCHED_QOS)
        for name in s.followers:
            self.create_subscription(DiagnosticArray, progress_topic(name),
                                     self._on_follower, PROGRESS_QOS)

        self._odom = [_OdometryCdr(ECI_FRAME, sc) for sc in s.spacecraft]
        # The per-sample publishes, without rclpy's per-call wrapper (raw_publish).
        self._clock_send = raw_publish(self._clock_pub)
        self._state_sends = [raw_publish(pub) for pub in self._state_pubs]
        self._relative_sends = [raw_publish(pub) for _k, pub, _template in self._relative]

        #: Burns applied (:class:`~leo_dynamics.protocol.AppliedBurn`, with the commanded
        #: frame and dv and the state just after the burn).
        self.applied: list[AppliedBurn] = []
        #: Burns rejected (:class:`~leo_dynamics.protocol.RejectedBurn`).
        self.rejected: list[RejectedBurn] = []
        self.published = 0
        # Messages per topic for the progress reports: samples (one per state topic, relative
        # topic and /clock), burns (one /clock and one applied each), statuses.
        self._samples = 0
        self._reported_samples = 0
        self._clocks = 0
        self._status_count = 0
        self._applied_count = {sc: 0 for sc in s.maneuverable}
        self._rejected_count = {sc: 0 for sc in s.maneuverable}
        #: Wall time spent waiting for readers in other processes to catch up [s].
        self.held_back_s = 0.0
        self.started = False
        self.finished = False
        self.failure: str | None = None
        self._waiting_since: float | None = None
        self._created = time.monotonic()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        # Stepping is paced by an echo: after each batch the node sends itself a message
        # and takes the next step when it comes back. Subscription events are served in
        # arrival order, so by then every subscriber in this executor has taken the batch:
        # the propagator never runs ahead of the nodes it feeds (a timer would: the
        # executor serves timers before queued messages).
        self._pace_pending = False
        self._pace_pub = self.create_publisher(Empty, PACE_TOPIC, GRAPH_QOS)
        self.create_subscription(Empty, PACE_TOPIC, self._on_pace, GRAPH_QOS, raw=True)
        self._watchdog = self.create_timer(0.1, self._watch, clock=self._steady)
        self._publish_status('waiting', 'waiting for start')
        self._publish_progress()

    # --- set-up -----------------------------------------------------------------------
    def _read_parameters(self) -> PropagatorSettings:
        p = declare(self, PARAMETERS, self._on_parameters)
        return PropagatorSettings(
            spacecraft=tuple(p['spacecraft']),
            maneuverable=tuple(sc for sc in p['maneuverable'] if sc),
            epoch=str(p['epoch']), output_step_s=float(p['output_step_s']),
            duration_s=float(p['duration_s']),
            controllers=tuple(c for c in p['controllers'] if c),
            controller_timeout_s=float(p['controller_timeout_s']),
            max_dv_m_s=float(p['max_dv_m_s']), batch_steps=int(p['batch_steps']),
            initial_states=tuple(float(x) for x in p['initial_states']),
            earth=str(p['earth']), zonal_degree=int(p['zonal_degree']),
            drag_model=str(p['drag_model']), rtol=float(p['rtol']),
            ballistic_coefficients=tuple(float(x) for x in p['ballistic_coefficients']),
            autostart=bool(p['autostart']), expected_subscribers=int(p['expected_subscribers']),
            startup_timeout_s=float(p['startup_timeout_s']),
            expected_recorders=int(p['expected_recorders']),
            relative_to=str(p['relative_to']),
            followers=tuple(f for f in p['followers'] if f),
            max_lead_steps=int(p['max_lead_steps']))

    def _on_parameters(self, changed: dict) -> None:
        """A writable parameter was set (``ros2 param set``): it takes effect from the next
        burn received (``max_dv_m_s``), step (``batch_steps``, ``max_lead_steps``) or
        watchdog tick (the timeouts; ``autostart`` and the expected counts before the
        start)."""
        self.settings = dataclasses.replace(self.settings, **changed)
        self._stepper.max_dv_m_s = self.settings.max_dv_m_s
        self._stepper.lead_s = self.settings.max_lead_steps * self.settings.output_step_s
        self.get_logger().info('set ' + ', '.join(f'{k} = {v!r}' for k, v in changed.items()))
        self._resume()      # a larger lead may let a held-back step go

    def _build_propagator(self):
        from ..forces import DragConfig, ForceModelConfig
        from ..propagation import DEFAULT_RTOL, Propagator
        s = self.settings
        n = len(s.spacecraft)
        if len(s.initial_states) != 6 * n:
            raise ValueError(f'initial_states: got {len(s.initial_states)} numbers; expected '
                             f'6 per spacecraft ({6 * n})')
        force = ForceModelConfig(earth=EARTH_MODELS[s.earth], zonal_degree=s.zonal_degree,
                                 drag=DragConfig(s.drag_model) if s.drag_model else None)
        bc = None
        if s.drag_model:
            if len(s.ballistic_coefficients) != n:
                raise ValueError(f'ballistic_coefficients: got {len(s.ballistic_coefficients)} '
                                 f'numbers; expected one per spacecraft ({n}) with drag')
            bc = np.array([b if b > 0.0 else math.inf for b in s.ballistic_coefficients])
        return Propagator(force, np.array(s.initial_states).reshape(n, 6), 0.0,
                          rtol=s.rtol if s.rtol > 0.0 else DEFAULT_RTOL,
                          ballistic_coefficients=bc)


    # --- running ----------------------------------------------------------------------
    def start(self) -> None:
        """Publish the initial sample and begin stepping (idempotent)."""
        if self.started or self.finished:
            return
        self.started = True
        self._publish_status('running', 'running')
        self._publish_samples([self._stepper.t], [self._propagator.states])
        if self._stepper.done:
            self._finish()
            return
        self._publish_progress()
        self._kick()

    def _kick(self) -> None:
        if self.started and not self.finished and not self._pace_pending:
            self._pace_pending = True
            self._pace_pub.publish(Empty())

    def _on_pace(self, _data) -> None:
        self._pace_pending = False
        self._step()

    def ready_to_start(self) -> bool:
        """Every state topic has ``expected_subscribers`` matched subscribers, every other
        published topic ``expected_recorders``."""
        s = self.settings
        return (all(pub.get_subscription_count() >= s.expected_subscribers
                    for pub in self._state_pubs)
                and all(pub.get_subscription_count() >= s.expected_recorders
                        for pub in self._other_pubs()))

    def _other_pubs(self) -> list:
        states = {pub.topic_name for pub in self._state_pubs}
        return [pub for pub in self.publishers
                if pub.topic_name not in states and pub.topic_name not in _UNRECORDED
                and pub is not self._pace_pub]

    def allowed_until(self) -> float:
        """The latest time [s] every registered controller has committed its burns for."""
        return self._stepper.allowed_until()

    def _step(self) -> None:
        if self.finished:
            return
        span = self._stepper.next_span(self.settings.batch_steps)
        if span is None:
            if self._waiting_since is None:
                self._waiting_since = time.monotonic()
                if self._samples > self._reported_samples:
                    # Held back: report where it is, so that those it waits for can catch up.
                    self._publish_progress()
            return
        self._waiting_since = None
        try:
            self._integrate(span)
        except _rclpy.RCLError as err:
            # A reliable keep-all writer whose reader stopped taking samples fills up and
            # refuses further samples.
            self._fail(f'could not publish at t = {self.t:.3f} s: a subscriber has stopped '
                       f'reading (a stuck or stopped node?): {err}')
            return
        except Exception as err:  # the integrator failed: end the run with its reason
            self._fail(f'propagation failed near t = {self.t:.3f} s: {err}')
            return
        if self._stepper.done:
            self._finish()
        else:
            if self._samples - self._reported_samples >= PROGRESS_EVERY_SAMPLES:
                self._publish_progress()
            self._kick()

    def _integrate(self, span) -> None:
        """Advance over ``span``, applying its burns on the way."""
        prop = self._propagator
        for times, burn in zip(span.pieces, span.burns):
            self._publish_samples(times, prop.advance(burn.epoch_s, times))
            self._apply(burn)
        times = span.pieces[-1]
        self._publish_samples(times, prop.advance(span.t_stop, times))
        self._stepper.commit(span)

    def _publish_samples(self, times, samples) -> None:
        """Publish output samples (``samples[j]``: every spacecraft's state at ``times[j]``):
        per sample the clock, the states, the relative states. The batch's messages are
        built at once (:meth:`_OdometryCdr.fill_many`), the relative states in one call."""
        n = len(times)
        if n == 0:
            return
        times = [float(t_s) for t_s in times]
        unix_ns = self._epoch.unix_ns
        stamps = cdr_stamps([unix_ns(t_s) for t_s in times])
        samples = np.asarray(samples, dtype=float)
        streams = [(self._clock_pub, self._clock_send, clock_messages(stamps))]
        for k, (pub, send, template) in enumerate(zip(self._state_pubs, self._state_sends,
                                                      self._odom)):
            streams.append((pub, send, template.fill_many(stamps, samples[:, k])))
        if self._relative:
            relative = relative_state_rtn(samples[:, self._relative_index],
                                          samples[:, self._relative_others])
            for r, ((_k, pub, template), send) in enumerate(zip(self._relative,
                                                                 self._relative_sends)):
                streams.append((pub, send, template.fill_many(stamps, relative[:, r])))
        for j in range(n):
            for pub, send, messages in streams:
                data = messages[j]
                try:
                    send(data)
                except _rclpy.RCLError:     # a reader in another process lags: wait for it
                    self.held_back_s += publish_held_back(pub, data)
        self.published += n * len(streams)
        self._clocks += n
        self._samples += n
        self.t = times[-1]

    def _apply(self, burn) -> None:
        prop = self._propagator
        maneuver = burn.maneuver
        state = prop.states[burn.index]
        dv_eci = maneuver.dv_eci(state[:3], state[3:])
        prop.apply_impulse(burn.index, dv_eci)
        self._publish_clock(self._epoch.unix_ns(burn.epoch_s))
        applied = AppliedBurn(maneuver.sc, maneuver.epoch_s, tuple(float(x) for x in dv_eci),
                              maneuver.frame, tuple(maneuver.dv),
                              tuple(float(x) for x in prop.states[burn.index]))
        publish_canonical(self._applied_pubs[maneuver.sc],
                          applied_to_message(applied, self._epoch))
        self._applied_count[maneuver.sc] += 1
        self.published += 1
        self.applied.append(applied)
        self.get_logger().info(f'applied burn {maneuver.sc} at t = {burn.epoch_s:.3f} s: '
                               f'|dv| = {float(np.linalg.norm(dv_eci)):.6g} m/s')

    def _publish_clock(self, ns: int) -> None:
        data = clock_cdr(ns)
        try:
            self._clock_send(data)
        except _rclpy.RCLError:
            self.held_back_s += publish_held_back(self._clock_pub, data)
        self.published += 1
        self._clocks += 1

    @property
    def samples_published(self) -> int:
        """Output samples published so far (0 before the start)."""
        return self._samples

    def progress(self) -> Progress:
        """What this node has published so far, for the recorder (``Progress``): every later
        message is logged at the current sample time or after, except the rejections of
        burns not yet settled (logged at the sample that commanded them)."""
        counts = {self._clock_pub.topic_name: self._clocks,
                  self._status_pub.topic_name: self._status_count,
                  self._diagnostics_pub.topic_name: self._status_count}
        for pub in self._state_pubs:
            counts[pub.topic_name] = self._samples
        for _k, pub, _template in self._relative:
            counts[pub.topic_name] = self._samples
        for sc in self.settings.maneuverable:
            counts[self._applied_pubs[sc].topic_name] = self._applied_count[sc]
            counts[self._rejected_pubs[sc].topic_name] = self._rejected_count[sc]
        low = DONE_NS if self.finished else self._epoch.unix_ns(self.t)
        return Progress(self.get_name(), counts, low, dict(self._stepper.settled))

    def _publish_progress(self) -> None:
        self._reported_samples = self._samples
        self._progress_pub.publish(progress_to_message(self.progress()))

    def _end(self, state: str, message: str, error: bool = False) -> None:
        self.finished = True
        # Refusals no declaration ever counted are published now, at the end.
        self._publish_rejections(final=True)
        self._publish_status(state, message, error=error)
        self._publish_progress()

    def _finish(self) -> None:
        self._end('finished', f'finished at t = {self.t:.3f} s')

    def stop(self, reason: str) -> None:
        """End the run early (a user's interrupt): no further step, status ``stopped``."""
        if self.finished:
            return
        self._end('stopped', reason)

    def _fail(self, reason: str) -> None:
        if self.finished:
            return
        self.failure = reason
        self.get_logger().error(reason)
        self._end('failed', reason, error=True)

    def _resume(self) -> None:
        if self._waiting_since is not None:
            self._kick()

    def _watch(self) -> None:
        s = self.settings
        if not self.started:
            if s.autostart and self.ready_to_start():
                self.start()
            elif s.autostart and time.monotonic() - self._created > s.startup_timeout_s:
                counts = [pub.get_subscription_count() for pub in self._state_pubs]
                unheard = [pub.topic_name for pub in self._other_pubs()
                           if pub.get_subscription_count() < s.expected_recorders]
                self._fail(f'start-up timeout: after {s.startup_timeout_s:g} s the state topics '
                           f'have {counts} matched subscribers, {s.expected_subscribers} '
                           f'expected; {len(unheard)} other topic(s) short of '
                           f'{s.expected_recorders} (a node did not start?)')
            return
        if self.finished or self._waiting_since is None:
            return
        waited = time.monotonic() - self._waiting_since
        if self._stepper.held_by_followers():
            if waited > HOLD_BACK_LIMIT_S:
                self._fail(f'could not step at t = {self.t:.3f} s: '
                           f'{self._stepper.slowest_follower()!r} has taken nothing for '
                           f'{waited:.0f} s (a stuck or stopped node?)')
            return
        if waited > s.controller_timeout_s:
            self._fail(f'controller timeout: waited {waited:.1f} s (limit '
                       f'{s.controller_timeout_s:g} s) at t = {self.t:.3f} s for the step to '
                       f't = {self._stepper.next_t:.3f} s: {self._stepper.timeout_reason()}')

    # --- inputs -----------------------------------------------------------------------
    def _on_maneuver(self, sc: str, msg: Vector3Stamped) -> None:
        epoch_s = self._epoch.t_from_unix_ns(stamp_ns(msg.header.stamp))
        maneuver = Maneuver(sc, epoch_s, (msg.vector.x, msg.vector.y, msg.vector.z),
                            msg.header.frame_id)
        topic = self.resolve_topic_name(maneuver_topic(sc))
        foreign = self._unregistered_publishers(topic)
        if foreign:
            self._stepper.refuse_unattributed(
                maneuver, f'unregistered publisher(s) {", ".join(foreign)} on '
                          f'{topic}: only the registered controllers\' nodes may '
                          f'command burns (docs/security.md)', at_s=self.t)
        else:
            self._stepper.receive(maneuver, now_s=float(self._propagator.t))
        self._publish_rejections()
        self._resume()

    def _unregistered_publishers(self, topic: str) -> list[str]:
        """Nodes publishing on ``topic`` that are not a registered controller's: those that
        publish no registered controller's horizon topic (docs/security.md, layer 2). Which
        publisher sent a message is not visible in rclpy, so while such a node is on the
        topic no burn there can be attributed to a controller."""
        topics = [topic, *(horizon_topic(name) for name in self.settings.controllers)]
        deadline = time.monotonic() + NODE_NAME_WAIT_S
        while True:
            infos = [self.get_publishers_info_by_topic(t) for t in topics]
            # rmw updates its graph from its own thread: a short wait, only while a node is
            # unnamed (a rare moment, just after a publisher appeared), lets the name come.
            if all(i.node_name != _UNKNOWN_NODE for group in infos for i in group) \
                    or time.monotonic() > deadline:
                break
            time.sleep(0.01)

        def names(group):
            return {f'{i.node_namespace.rstrip("/")}/{i.node_name}' for i in group}
        registered = set().union(*(names(group) for group in infos[1:]))
        return sorted(names(infos[0]) - registered)

    def _publish_rejections(self, final: bool = False) -> None:
        for burn in self._stepper.take_rejections(self.t if final else None):
            self.rejected.append(burn)
            self.get_logger().warning(f'rejected burn for {burn.sc} at t = '
                                      f'{burn.epoch_s:.9g} s: {burn.reason}')
            publish_canonical(self._rejected_pubs[burn.sc],
                              rejected_to_message(burn, self._epoch, self.get_namespace()))
            self._rejected_count[burn.sc] += 1
            self.published += 1

    def _on_horizon(self, name: str, msg: DiagnosticArray) -> None:
        if not msg.status:
            return
        try:
            declaration = horizon_from_message(name, msg)
        except ProtocolError as err:
            self._fail(f'controller {name!r} sent an unreadable horizon: {err}')
            return
        if declaration.error is not None:
            self._fail(f'controller {name!r} failed: {declaration.error}')
            return
        self._stepper.declare(declaration)
        self._publish_rejections()
        self._resume()

    def _on_follower(self, msg: DiagnosticArray) -> None:
        try:
            progress = progress_from_message(msg)
        except ProtocolError:
            return
        t_s = math.inf if progress.done else self._epoch.t_from_unix_ns(progress.low_ns)
        self._stepper.follower_at(progress.node, t_s)
        self._resume()

    def _publish_status(self, state: str, message: str, error: bool = False) -> None:
        status = PropagatorStatus(state, self.t, self.end_s, self.published, message)
        publish_canonical(self._status_pub, status_to_message(status, self._epoch,
                                                              self.get_name(), error=error))
        publish_canonical(self._diagnostics_pub, status_to_message(
            status, self._epoch, self.get_name(), error=error,
            name=self.get_fully_qualified_name()))
        self._status_count += 1


def main(args=None) -> None:
    """``ros2 run``-style entry point: parameters from the command line."""
    spin_main(PropagatorNode, args, done=lambda node: node.finished)
