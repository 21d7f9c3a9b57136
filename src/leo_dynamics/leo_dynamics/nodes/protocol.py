"""The protocol payloads of :mod:`leo_dynamics.protocol` as ROS messages, both ways: the one
place every node and the runner turn them into messages and read them back.

=========================  =======================================  =======================
payload                    message                                  header stamp
=========================  =======================================  =======================
HorizonDeclaration         diagnostic_msgs/DiagnosticArray          ``sample_s`` (epoch
                           (one status named after the controller)  before the first)
PropagatorStatus           diagnostic_msgs/DiagnosticArray          ``t_s``
AppliedBurn                geometry_msgs/Vector3Stamped (``eci``)   ``epoch_s``
RejectedBurn               diagnostic_msgs/DiagnosticArray (ERROR)  ``commanded_s``
Progress                   diagnostic_msgs/DiagnosticArray          none (zero)
=========================  =======================================  =======================
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped

from ..frames import ECI_FRAME
from ..protocol import (
    AppliedBurn,
    HorizonDeclaration,
    Progress,
    PropagatorStatus,
    ProtocolError,
    RejectedBurn,
)
from . import absolute, maneuver_topic, set_stamp, stamp_ns

__all__ = [
    'AppliedBurn',
    'HorizonDeclaration',
    'Progress',
    'PropagatorStatus',
    'ProtocolError',
    'RejectedBurn',
    'applied_from_message',
    'applied_to_message',
    'horizon_from_message',
    'horizon_to_message',
    'progress_from_message',
    'progress_to_message',
    'progress_topic',
    'rejected_from_message',
    'rejected_to_message',
    'status_from_message',
    'status_to_message',
]


def progress_topic(node: str) -> str:
    """A producing node's hidden progress topic, relative (in the producers' namespace; a
    name part starts with ``_``: not recorded, as rosbag2 leaves hidden topics out)."""
    return f'{node}/_progress'


def _array(ns: int, level, name: str, message: str, hardware_id: str, values,
           frame_id: str = '') -> DiagnosticArray:
    out = DiagnosticArray()
    set_stamp(out.header.stamp, ns)
    out.header.frame_id = frame_id
    status = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id)
    status.values = [KeyValue(key=k, value=v) for k, v in values]
    out.status = [status]
    return out


def _values(msg: DiagnosticArray) -> tuple[DiagnosticStatus, dict]:
    if not msg.status:
        raise ProtocolError('status: empty DiagnosticArray')
    status = msg.status[0]
    return status, {kv.key: kv.value for kv in status.values}


def _ns(clock, t_s: float) -> int:
    return clock.unix_ns(t_s if math.isfinite(t_s) else 0.0)


def horizon_to_message(declaration: HorizonDeclaration, clock,
                       hardware_id: str = '') -> DiagnosticArray:
    """``clock``: the run's :class:`~leo_dynamics.timescales.EpochClock`."""
    level = DiagnosticStatus.OK if declaration.error is None else DiagnosticStatus.ERROR
    return _array(_ns(clock, declaration.sample_s), level, declaration.controller,
                  declaration.error or 'planned', hardware_id, declaration.values())


def horizon_from_message(controller: str, msg: DiagnosticArray) -> HorizonDeclaration:
    status, values = _values(msg)
    error = status.message if status.level == DiagnosticStatus.ERROR else None
    return HorizonDeclaration.from_values(controller, values, error)


def status_to_message(status: PropagatorStatus, clock, hardware_id: str = '',
                      error: bool = False, name: str = 'propagator') -> DiagnosticArray:
    """``name``: the status's name (``propagator`` on ``propagator/status``; on
    ``/diagnostics`` the node's fully qualified name, ``/<namespace>/propagator``, so that
    the formations sharing the aggregator's topic are told apart)."""
    level = DiagnosticStatus.ERROR if error else DiagnosticStatus.OK
    return _array(_ns(clock, status.t_s), level, name, status.message, hardware_id,
                  status.values())


def status_from_message(msg: DiagnosticArray) -> PropagatorStatus:
    status, values = _values(msg)
    return PropagatorStatus.from_values(values, status.message)


def applied_to_message(burn: AppliedBurn, clock) -> Vector3Stamped:
    msg = Vector3Stamped()
    set_stamp(msg.header.stamp, clock.unix_ns(burn.epoch_s))
    msg.header.frame_id = ECI_FRAME
    msg.vector.x, msg.vector.y, msg.vector.z = (float(x) for x in burn.dv_eci)
    return msg


def applied_from_message(sc: str, msg: Vector3Stamped, clock) -> AppliedBurn:
    return AppliedBurn(sc, clock.t_from_unix_ns(stamp_ns(msg.header.stamp)),
                       (msg.vector.x, msg.vector.y, msg.vector.z), ECI_FRAME)


def rejected_to_message(burn: RejectedBurn, clock, namespace: str = '') -> DiagnosticArray:
    """Named after the burn's (fully qualified) maneuver topic in ``namespace``."""
    return _array(_ns(clock, burn.commanded_s), DiagnosticStatus.ERROR,
                  absolute(maneuver_topic(burn.sc), namespace),
                  burn.reason, burn.sc, burn.values(), frame_id=burn.frame)


def rejected_from_message(msg: DiagnosticArray) -> RejectedBurn:
    status, values = _values(msg)
    return RejectedBurn.from_values(status.hardware_id, values, status.message)


def progress_to_message(progress: Progress) -> DiagnosticArray:
    return _array(0, DiagnosticStatus.OK, progress.node, 'done' if progress.done else '',
                  progress.node, progress.values())


def progress_from_message(msg: DiagnosticArray) -> Progress:
    status, values = _values(msg)
    return Progress.from_values(status.name, values)
