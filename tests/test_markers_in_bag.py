"""A run's bag holds /formation/markers (visualization_msgs/MarkerArray in ref/rtn, issue 10),
published by the science node every ``markers_every`` steps: the spacecraft spheres sit on the
relative states the propagator publishes at the same stamp, each logged at its stamp."""

import math

import numpy as np
import pytest

from leo_bringup.bag import read_messages, read_ros_messages
from leo_bringup.runner import run
from leo_science.batch_outputs import TRAIL_POINTS
from leo_science.nodes.science import MARKERS_EVERY_STEPS


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    out = tmp_path_factory.mktemp('markers') / 'run'
    return run('sun-synchronous', days=0.1, controller='none', out_dir=out).bag_path


def _ns(stamp):
    return stamp.sec * 10 ** 9 + stamp.nanosec


@pytest.mark.slow
def test_markers_sit_on_the_relative_states(bag):
    relative = {}
    for topic, _log_ns, msg in read_ros_messages(bag, [f'/formation/{sc}/relative'
                                                   for sc in ('leo1', 'leo2', 'leo3')]):
        p = msg.pose.pose.position
        relative[(topic.split('/')[2], _ns(msg.header.stamp))] = np.array([p.x, p.y, p.z])
    arrays = list(read_ros_messages(bag, ['/formation/markers']))
    steps = round(0.1 * 86400 / 60) + 1
    assert len(arrays) == math.ceil(steps / MARKERS_EVERY_STEPS)
    for n, (_topic, log_ns, msg) in enumerate(arrays):
        stamp = _ns(msg.markers[0].header.stamp)
        assert log_ns == stamp                            # logged at the sim time it shows
        spheres = {m.id: m for m in msg.markers if m.ns == 'spacecraft'}
        labels = {m.id: m.text for m in msg.markers if m.ns == 'label'}
        for k, marker in spheres.items():
            sc = labels[k]
            assert marker.header.frame_id == 'ref/rtn'
            p = marker.pose.position
            got = np.array([p.x, p.y, p.z])
            if sc == 'ref':
                assert np.all(got == 0.0)
                continue
            # The same rotation of the same eci states as the propagator's relative topic;
            # 1 mm allows a different order of floating-point operations on 10 km.
            assert np.linalg.norm(got - relative[(sc, stamp)]) < 1e-3, sc
        trails = [m for m in msg.markers if m.ns == 'trail']
        if n:       # from the second array on, every spacecraft has a trail behind it
            assert len(trails) == 4 and all(2 <= len(m.points) <= TRAIL_POINTS
                                            for m in trails)


@pytest.mark.slow
def test_markers_are_in_log_time_order_with_the_rest(bag):
    times = [m.log_time for _s, _c, m in read_messages(bag)]
    assert times == sorted(times)
