"""The markers node: ``/formation/markers`` (visualization_msgs/MarkerArray, frame ``ref/rtn``).

Subscribes ``/formation/<sc>/relative`` (nav_msgs/Odometry in ``ref/rtn``) of every companion
and ``/formation/<reference>/state`` (eci; for the target's place and the orbit period), and
once every companion's relative state of a stamp is in, publishes that sample's markers
(:func:`leo_science.markers.formation_markers`), stamped with it. Foxglove's 3-D panel shows
them with the display frame ``ref/rtn`` (``foxglove/README.md``).

Started by itself: ``leo node markers`` or ``ros_ws/install/lib/leo_bringup/markers``
(parameters in ``share/leo_bringup/config/markers.yaml``); in a run:
``MarkersNode(parameter_overrides=[...], context=...)`` beside the other nodes.

Parameters: :data:`PARAMETERS`. Writable while it runs (``ros2 param set``): ``publish_every``,
``trail_s``, ``sphere_m``, ``line_m``, ``toa_altitude_km``; the rest is read-only.
"""

from __future__ import annotations

import math

from nav_msgs.msg import Odometry
from rclpy.node import Node
from visualization_msgs.msg import MarkerArray

from leo_dynamics.constants import EARTH_MODELS
from leo_dynamics.nodes import GRAPH_QOS, relative_topic, spin_main, stamp_ns, state_topic
from leo_dynamics.nodes.parameters import Param, ParameterTable, declare

from leo_science.markers import Trails, formation_markers, orbit_period_s, target_rtn
from leo_science.nodes.markers import MARKERS_TOPIC, to_marker_array

#: The node's parameters, its one definition (descriptors, start checks, yaml file:
#: config/markers.yaml). Writable while it runs (from the next sample): publish_every,
#: trail_s, sphere_m, line_m, toa_altitude_km; what is drawn (spacecraft, reference, earth)
#: is read-only.
PARAMETERS = ParameterTable(
    Param('spacecraft', ['ref', 'leo1', 'leo2', 'leo3'], 'spacecraft drawn, the reference '
                                                         'included'),
    Param('reference', 'ref', 'the reference, whose RTN frame everything is drawn in'),
    Param('earth', 'jgm2', 'Earth model: radius of the target, mu',
          choices=tuple(EARTH_MODELS)),
    Param('toa_altitude_km', 30.0, 'altitude of the target (top of the atmosphere)', 'km',
          '[0, 1000]', read_only=False),
    Param('trail_s', 0.0, 'trail length; 0: one orbit of the reference', 's', '[0, inf)',
          read_only=False),
    Param('sphere_m', 200.0, 'spacecraft sphere diameter', 'm', '(0, inf)', read_only=False),
    Param('line_m', 20.0, 'trail and line-of-sight width', 'm', '(0, inf)', read_only=False),
    Param('publish_every', 1, 'publish every n-th complete sample', '', '[1, inf)',
          read_only=False),
)


class MarkersNode(Node):
    """Publishes the formation's markers on :data:`MARKERS_TOPIC` (see the module)."""

    def __init__(self, *, node_name: str = 'markers', **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        p = declare(self, PARAMETERS, self._on_parameters)
        self._reference = str(p['reference'])
        self._companions = [sc for sc in p['spacecraft'] if sc != self._reference]
        if not self._companions:
            raise ValueError(f'spacecraft: {list(p["spacecraft"])} has no companion of '
                             f'{self._reference!r} to draw')
        self._earth = EARTH_MODELS[p['earth']]
        self.trails = Trails(math.inf)
        self._period_s = None           # the reference's orbit period, from its first state
        self._sizes: dict[str, float] = {}
        self._on_parameters(p)
        self._pending: dict[int, dict] = {}       # stamp [ns] -> {sc: position (3,)}
        self._ref_r = None
        self.samples = 0
        self.published = 0
        self._pub = self.create_publisher(MarkerArray, MARKERS_TOPIC, GRAPH_QOS)
        self.create_subscription(Odometry, state_topic(self._reference), self._on_reference,
                                 GRAPH_QOS)
        for sc in self._companions:
            self.create_subscription(Odometry, relative_topic(sc),
                                     lambda msg, sc=sc: self._on_relative(sc, msg), GRAPH_QOS)

    def _on_parameters(self, values: dict) -> None:
        """The writable parameters, at the start and when set (``ros2 param set``): they
        apply from the next sample."""
        if 'toa_altitude_km' in values:
            self._toa_m = values['toa_altitude_km'] * 1e3
        if 'trail_s' in values:
            self._trail_s = values['trail_s']
            self.trails.trail_s = self._trail_s or self._period_s or math.inf
        if 'publish_every' in values:
            self._every = values['publish_every']
        self._sizes.update({k: values[k] for k in ('sphere_m', 'line_m') if k in values})

    def _on_reference(self, msg: Odometry) -> None:
        q = msg.pose.pose.position
        self._ref_r = (q.x, q.y, q.z)
        if self._period_s is None:   # one orbit of the reference, from its first state
            v = msg.twist.twist.linear
            self._period_s = orbit_period_s(self._ref_r, (v.x, v.y, v.z), self._earth.mu)
            if not self._trail_s:
                self.trails.trail_s = self._period_s

    def _on_relative(self, sc: str, msg: Odometry) -> None:
        t_ns = stamp_ns(msg.header.stamp)
        q = msg.pose.pose.position
        sample = self._pending.setdefault(t_ns, {})
        sample[sc] = (q.x, q.y, q.z)
        self.trails.add(sc, t_ns * 1e-9, sample[sc])
        if len(sample) < len(self._companions):
            return
        for stale in [t for t in self._pending if t <= t_ns]:
            del self._pending[stale]
        self.trails.add(self._reference, t_ns * 1e-9, (0.0, 0.0, 0.0))
        self.samples += 1
        if (self.samples - 1) % self._every:
            return
        target = (None if self._ref_r is None
                  else target_rtn(self._ref_r, self._earth.radius, self._toa_m))
        specs = formation_markers(sample, self.trails, target, reference=self._reference,
                                  **self._sizes)
        self._pub.publish(to_marker_array(specs, msg.header.stamp))
        self.published += 1


def main(args=None) -> None:
    """``ros2 run``-style entry point: ``markers --ros-args -p trail_s:=5800.0``."""
    spin_main(MarkersNode, args)
