"""The guidance node: hosts one controller, chosen by the ``controller`` parameter.

Subscribes ``/formation/<sc>/state`` for every spacecraft (only if the controller needs
states); once it holds every spacecraft's state for one stamp it calls
``controller.plan(t, states, next_t)`` and publishes each burn on ``/formation/<sc>/maneuver``
(geometry_msgs/Vector3Stamped: stamp = burn epoch, frame ``eci`` or ``<sc>/rtn``), then its
horizon on ``/guidance/<controller>/horizon`` (diagnostic_msgs/DiagnosticArray, latched):
``horizon_s`` (no further burn at or before it), ``sample_s`` (the state time answered) and
``sent_<sc>`` (burns sent so far per spacecraft, so the propagator knows when they have all
arrived, and the recorder which sample commanded each):
:class:`leo_dynamics.protocol.HorizonDeclaration`, written only through
:mod:`leo_dynamics.nodes.protocol`. A controller that raises, or that declares a horizon short
of the next sample, is reported with level ERROR, which ends the run with that message.

It also reports on the hidden ``/guidance/_progress`` (:class:`leo_dynamics.protocol.Progress`)
how many burns and declarations it has published and that nothing it publishes later belongs
to a sample at or before the last one it answered (a steady 20 Hz timer, and after each
declaration), for the recorder's reorder buffer; :meth:`GuidanceNode.finish` reports it done.

Parameters: :data:`PARAMETERS` (config/guidance.yaml), all read-only: the controller is built
from them once, at the start.
"""

from __future__ import annotations

import json
import math

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry

from leo_dynamics.constants import EARTH_MODELS
from leo_dynamics.forces import DRAG_MODELS, ZONAL_DEGREES
from leo_dynamics.nodes import (GRAPH_QOS, LATCHED_QOS, PROGRESS_QOS, horizon_topic,
                                maneuver_topic, set_stamp, spin_main, stamp_ns,
                                state_topic)
from leo_dynamics.nodes.cdr import publish_canonical
from leo_dynamics.nodes.parameters import Param, ParameterTable, declare
from leo_dynamics.nodes.protocol import (HorizonDeclaration, Progress, horizon_to_message,
                                         progress_to_message, progress_topic)
from leo_dynamics.protocol import DONE_NS
from leo_dynamics.timescales import EpochClock
from leo_dynamics.validation import InputError

from ..controllers import ControllerContext, make_controller

#: The node's parameters, its one definition (descriptors, start checks, yaml file:
#: config/guidance.yaml). All read-only: the controller is built from them once, at the start.
PARAMETERS = ParameterTable(
    Param('controller', 'none', 'registered controller name, or a sequence a,b (leo '
                                'controllers lists them)'),
    Param('controller_params', '{}', 'controller parameters as a JSON object'),
    Param('spacecraft', ['ref', 'leo1', 'leo2', 'leo3'], 'published spacecraft'),
    Param('maneuverable', ['leo1', 'leo2', 'leo3'], "spacecraft the controller may command "
                                                    "('': none)"),
    Param('epoch', '2000-01-01T00:00:00Z', 'scenario epoch, UTC'),
    Param('output_step_s', 60.0, 'state publication step', 's', '(0, inf)'),
    Param('duration_s', 86400.0, 'length of the run', 's', '(0, inf)'),
    Param('earth', 'jgm2', 'Earth model of the run', choices=tuple(EARTH_MODELS)),
    Param('zonal_degree', 2, 'zonal harmonics of the run: 0 = two-body, 2..6 = J2..Jn',
          choices=ZONAL_DEGREES),
    Param('drag_model', '', "atmosphere model of the run ('': no drag)",
          choices=('', *DRAG_MODELS)),
    Param('rtol', 0.0, 'integrator tolerance of the run, 0 for the library default', '',
          '[0, 1)'),
    Param('initial_states', [0.0], 'N x 6 initial states in eci, row-major, in spacecraft '
                                   'order (one number: not given)', 'm, m/s', '(-inf, inf)'),
    Param('designed_states', [0.0], 'N x 6 designed states at the epoch in eci, row-major, in '
                                    'spacecraft order (one number: not given)', 'm, m/s',
          '(-inf, inf)'),
)


def _states_by_name(names, flat) -> dict:
    values = [float(x) for x in flat]
    if len(values) != 6 * len(names):
        return {}
    return {sc: tuple(values[6 * k:6 * k + 6]) for k, sc in enumerate(names)}


class GuidanceNode(Node):
    """Runs one controller on the formation's states.

    Parameters
    ----------
    controller : Controller, optional
        The controller object (tests inject fakes); built from the ``controller`` and
        ``controller_params`` parameters when omitted.
    **node_kwargs
        Passed to :class:`rclpy.node.Node`.
    """

    def __init__(self, controller=None, *, node_name: str = 'guidance', **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        p = declare(self, PARAMETERS)
        self.spacecraft = tuple(p['spacecraft'])
        self.maneuverable = tuple(sc for sc in p['maneuverable'] if sc)
        self.output_step_s = float(p['output_step_s'])
        self.end_s = float(p['duration_s'])
        self._epoch = EpochClock(p['epoch'])
        if controller is None:
            context = ControllerContext(
                spacecraft=self.maneuverable, all_spacecraft=self.spacecraft,
                epoch_utc=p['epoch'], output_step_s=self.output_step_s, end_s=self.end_s,
                earth=EARTH_MODELS[p['earth']], zonal_degree=int(p['zonal_degree']),
                drag_model=p['drag_model'] or None, rtol=float(p['rtol']) or None,
                initial_states=_states_by_name(self.spacecraft, p['initial_states']),
                designed_states=_states_by_name(self.spacecraft, p['designed_states']))
            try:
                params = json.loads(p['controller_params'])
            except ValueError as err:
                raise InputError('controller_params', f'got {p["controller_params"]!r}: not '
                                                      f'JSON ({err})') from None
            controller = make_controller(p['controller'], params, context)
        self.controller = controller
        self.controller_name = getattr(controller, 'name', p['controller'])
        # Planning that needs no state (a deployment search from the scenario's initial
        # states) happens here, before the clock starts, not inside a timed plan() call.
        prepare = getattr(controller, 'prepare', None)
        if callable(prepare):
            prepare()
        self._maneuver_pubs = {sc: self.create_publisher(Vector3Stamped, maneuver_topic(sc),
                                                         GRAPH_QOS) for sc in self.maneuverable}
        self._horizon_pub = self.create_publisher(DiagnosticArray,
                                                  horizon_topic(self.controller_name),
                                                  LATCHED_QOS)
        self.sent = {sc: 0 for sc in self.maneuverable}
        self._declared: tuple | None = None
        self.failed = False
        self._declarations = 0
        #: The last sample time answered [s] (-inf before the first).
        self.answered_s = -math.inf
        # Every later message belongs to a sample at or after this time [ns] (a burn is
        # logged at the sample that commanded it, a declaration at its sample).
        self._low_ns = self._epoch.epoch_unix_ns
        self._done = False
        self._reported: Progress | None = None
        self._progress_pub = self.create_publisher(DiagnosticArray, progress_topic(node_name),
                                                   PROGRESS_QOS)
        self._samples: dict[int, dict[str, np.ndarray]] = {}
        self._state_subs = []
        initial = float(controller.initial_horizon())
        if getattr(controller, 'needs_states', True) and initial < math.inf:
            self._state_subs = [
                self.create_subscription(Odometry, state_topic(sc),
                                         lambda msg, sc=sc: self._on_state(sc, msg), GRAPH_QOS)
                for sc in self.spacecraft]
        self._publish_horizon(initial, -math.inf)
        if not self._state_subs:
            self.finish()      # never asked: nothing more will come
        self._progress_timer = self.create_timer(
            0.05, self._publish_progress, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_state(self, sc: str, msg: Odometry) -> None:
        if self.failed or self._done:   # done: it promised the recorder nothing more
            return
        ns = stamp_ns(msg.header.stamp)
        p, v = msg.pose.pose.position, msg.twist.twist.linear
        sample = self._samples.setdefault(ns, {})
        sample[sc] = np.array([p.x, p.y, p.z, v.x, v.y, v.z])
        if len(sample) < len(self.spacecraft):
            return
        del self._samples[ns]
        # Older incomplete samples can never complete (states arrive in time order).
        for old in [k for k in self._samples if k < ns]:
            del self._samples[old]
        t_s = self._epoch.t_from_unix_ns(ns)
        self.answered_s = t_s
        next_t = min(t_s + self.output_step_s, self.end_s)
        try:
            plan = self.controller.plan(t_s, sample, next_t)
        except Exception as err:  # a controller bug ends the run with its message
            self._report_error(t_s, f'plan() raised {type(err).__name__}: {err}')
            return
        # The plan is checked and converted whole before any burn goes out: a bad plan is
        # never half sent.
        outgoing = []
        for maneuver in plan.maneuvers:
            if maneuver.sc not in self._maneuver_pubs:
                self._report_error(t_s, f'burn for {maneuver.sc!r}, which the controller may '
                                        f'not command')
                return
            out = Vector3Stamped()
            try:
                if not math.isfinite(maneuver.epoch_s):
                    raise ValueError('not a finite time')
                set_stamp(out.header.stamp, self._epoch.unix_ns(maneuver.epoch_s))
                out.header.frame_id = maneuver.frame
                out.vector.x, out.vector.y, out.vector.z = maneuver.dv
            except (AssertionError, TypeError, ValueError, OverflowError) as err:
                self._report_error(t_s, f'burn for {maneuver.sc!r} at epoch '
                                        f'{maneuver.epoch_s!r} s cannot be sent ({err}); a '
                                        f'burn epoch is a finite time within ROS time '
                                        f'(1970-2038)')
                return
            outgoing.append((maneuver.sc, out))
        for sc, out in outgoing:
            publish_canonical(self._maneuver_pubs[sc], out)
            self.sent[sc] += 1
        if t_s < self.end_s and plan.horizon_s < next_t:
            self._report_error(t_s, f'declared horizon t = {plan.horizon_s:.3f} s short of '
                                    f'the next sample t = {next_t:.3f} s: the run cannot '
                                    f'advance')
            return
        self._publish_horizon(plan.horizon_s, t_s)
        self._low_ns = max(self._low_ns, ns + 1)
        if plan.horizon_s == math.inf:
            # Planned to the end: no further sample can change anything, so stop listening
            # (and stop holding the propagator's reliable writers back).
            for sub in self._state_subs:
                self.destroy_subscription(sub)
            self._state_subs = []
            self.finish()

    def report(self) -> dict:
        """The controller's own account of its plan for ``summary.json`` ({} if it has none)."""
        report = getattr(self.controller, 'report', None)
        return dict(report()) if callable(report) else {}

    def _status(self, horizon_s: float, sample_s: float, error: str | None = None) -> None:
        declaration = HorizonDeclaration(self.controller_name, horizon_s, sample_s,
                                         dict(self.sent), error)
        publish_canonical(self._horizon_pub,
                          horizon_to_message(declaration, self._epoch, self.get_name()))
        self._declarations += 1
        self._publish_progress()

    def progress(self) -> Progress:
        """What this node has published so far (:class:`leo_dynamics.protocol.Progress`)."""
        counts = {self._maneuver_pubs[sc].topic_name: n for sc, n in self.sent.items()}
        counts[self._horizon_pub.topic_name] = self._declarations
        return Progress(self.get_name(), counts, DONE_NS if self._done else self._low_ns)

    def _publish_progress(self) -> None:
        progress = self.progress()
        if progress != self._reported:
            self._reported = progress
            self._progress_pub.publish(progress_to_message(progress))

    @property
    def listening(self) -> bool:
        """Whether it still answers state samples (not planned to the end, not failed)."""
        return bool(self._state_subs) and not self.failed and not self._done

    def finish(self) -> None:
        """Nothing more will be published (planned to the end, failed, or the run is over);
        later samples are ignored."""
        self._done = True
        self._publish_progress()

    def _publish_horizon(self, horizon_s: float, sample_s: float) -> None:
        # Only a change tells the propagator anything (it keeps the largest horizon and the
        # burn counts): a keeping controller that plans a day ahead would otherwise publish
        # (and the bag record) an identical horizon at every one of the day's 1440 samples.
        declared = (horizon_s, tuple(self.sent.values()))
        if declared == self._declared:
            return
        self._declared = declared
        self._status(horizon_s, sample_s)

    def _report_error(self, t_s: float, message: str) -> None:
        self.failed = True
        text = f'at t = {t_s:.3f} s: {message}'
        self.get_logger().error(f'controller {self.controller_name!r} {text}')
        self._status(-math.inf, t_s, error=text)
        self.finish()


def main(args=None) -> None:
    """Entry point: ``guidance --ros-args -p controller:=none``."""
    spin_main(GuidanceNode, args)
