"""The formation's markers as ROS messages: ``/formation/markers``
(visualization_msgs/MarkerArray in ``ref/rtn``), from :mod:`leo_science.markers`' specs.

Published by the science node (every ``markers_every`` steps, so that a run's bag holds them)
and by ``leo_bringup.markers_node`` (a node of its own, for a live view beside a replay).
"""

from __future__ import annotations

from geometry_msgs.msg import Point
from visualization_msgs.msg import Marker, MarkerArray

from ..markers import MarkerSpec

#: The topic of the formation's markers (relative: ``/formation/markers`` without a namespace).
MARKERS_TOPIC = 'formation/markers'
#: The frame they are drawn in: the reference's RTN frame (that of the relative states).
MARKERS_FRAME = 'ref/rtn'

_KINDS = {'sphere': Marker.SPHERE, 'line_strip': Marker.LINE_STRIP,
          'text': Marker.TEXT_VIEW_FACING}


def serialized_marker_array(specs: list[MarkerSpec], stamp_ns: int,
                            frame: str = MARKERS_FRAME) -> bytes:
    """:func:`to_marker_array` already serialized (CDR, padding zeroed: the same bytes for
    the same specs, which rclpy's serializer does not promise; ``nodes._cdr``)."""
    from ._cdr import marker_array
    rows = []
    for spec in specs:
        if spec.kind == 'line_strip':
            position, scale, points = (0.0, 0.0, 0.0), (spec.size, 0.0, 0.0), spec.points
        else:
            position, scale, points = spec.points[0], (spec.size,) * 3, ()
        rows.append((spec.ns, spec.id, _KINDS[spec.kind], position, scale, spec.color,
                     points, spec.text))
    return marker_array(rows, stamp_ns, frame)


def to_marker_array(specs: list[MarkerSpec], stamp, frame: str = MARKERS_FRAME) -> MarkerArray:
    """The visualization_msgs/MarkerArray of ``specs`` (lifetime 0: each stays until the next
    sample's marker of the same namespace and id replaces it)."""
    out = MarkerArray()
    for spec in specs:
        m = Marker()
        m.header.stamp = stamp
        m.header.frame_id = frame
        m.ns, m.id, m.type, m.action = spec.ns, spec.id, _KINDS[spec.kind], Marker.ADD
        m.pose.orientation.w = 1.0
        m.color.r, m.color.g, m.color.b, m.color.a = (float(c) for c in spec.color)
        if spec.kind == 'line_strip':
            m.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in spec.points]
            m.scale.x = float(spec.size)
        else:
            x, y, z = (float(c) for c in spec.points[0])
            m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, z
            m.scale.x = m.scale.y = m.scale.z = float(spec.size)
            m.text = spec.text
        out.markers.append(m)
    return out
