"""leo_dynamics.nodes.cdr: the canonical CDR of the messages the nodes publish from Python
objects. rclpy must read it back as the same message; rosbags (an independent CDR
implementation that zeroes its padding) must read it and write the very same bytes; and the
bytes depend on the content only, whatever rclpy's own serializer leaves in its padding."""

import math

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message

from leo_dynamics.nodes.cdr import canonical_cdr
from leo_dynamics.nodes.protocol import (applied_to_message, horizon_to_message,
                                         rejected_to_message, status_to_message)
from leo_dynamics.protocol import (AppliedBurn, HorizonDeclaration, PropagatorStatus,
                                   RejectedBurn)
from leo_dynamics.timescales import EpochClock

CLOCK = EpochClock('2000-01-01T00:00:00Z')


def _messages():
    odometry = Odometry()
    odometry.header.frame_id = 'eci'
    odometry.child_frame_id = 'leo1'
    odometry.pose.pose.position.x = 7.0e6
    odometry.pose.covariance = np.arange(36.0)
    odometry.twist.twist.linear.y = -7.5e3
    return [
        status_to_message(PropagatorStatus('running', 120.0, 86400.0, 17, 'ok'), CLOCK,
                          'propagator'),
        status_to_message(PropagatorStatus('failed', 60.0, 600.0, 3, 'a failure: é'), CLOCK,
                          name='/formation_a/propagator', error=True),
        horizon_to_message(HorizonDeclaration('chao', 5400.0, 60.0, {'leo1': 2, 'leo2': 0}),
                           CLOCK, 'guidance'),
        horizon_to_message(HorizonDeclaration('deploy', math.inf, -math.inf, {}), CLOCK),
        applied_to_message(AppliedBurn('leo1', 3600.5, (0.01, -0.02, 0.003), 'rtn',
                                       (0.0, 0.02, 0.0), tuple(range(6))), CLOCK),
        rejected_to_message(RejectedBurn('leo3', 7200.0, (1.0, 2.0, 3.0), 'eci', 'too large',
                                         60.0), CLOCK, '/formation_b'),
        odometry,
    ]


@pytest.mark.parametrize('index', range(7))
def test_canonical_cdr_is_the_message_with_zero_padding(index):
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    message = _messages()[index]
    data = canonical_cdr(message)
    assert deserialize_message(data, type(message)) == message
    type_name = f'{type(message).__module__.split(".")[0]}/msg/{type(message).__name__}'
    assert bytes(store.serialize_cdr(store.deserialize_cdr(data, type_name), type_name)) == data
    assert canonical_cdr(message) == data


def test_an_unknown_field_kind_is_refused():
    from rosidl_parser.definition import BoundedWString
    from leo_dynamics.nodes import cdr
    with pytest.raises(TypeError, match='no CDR layout'):
        cdr._write_value(bytearray(cdr._HEADER), BoundedWString(3), 'abc')
