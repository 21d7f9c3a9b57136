"""Isolation (issue 11; docs/security.md): two runs at once never hear each other (tests/
test_graph.py), and a burn from a node that is not a registered controller is rejected and
recorded, never flown."""

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import Vector3Stamped
from rclpy.context import Context

from leo_bringup.bag import read_ros_messages
from leo_bringup.domains import allocate_domain, ros_environment
from leo_dynamics.maneuvers import Maneuver
from leo_dynamics.nodes import GRAPH_QOS, maneuver_topic, set_stamp
from leo_dynamics.stepping import Stepper, output_grid

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_FILE = ROOT / 'tests' / 'data' / 'graph_small.yaml'
EPOCH_NS = 946684800 * 10 ** 9


def test_an_unattributed_burn_is_refused_at_once_and_not_counted():
    stepper = Stepper(output_grid(600.0, 60.0), spacecraft=('ref', 'leo1'),
                      maneuverable=('leo1',), controllers=('c',), max_dv_m_s=50.0)
    burn = Maneuver('leo1', 300.0, (0.0, 0.01, 0.0), 'eci')
    stepper.refuse_unattributed(burn, 'unregistered publisher(s) /rogue', at_s=120.0)
    (rejection,) = stepper.take_rejections()
    assert (rejection.sc, rejection.epoch_s, rejection.commanded_s) == ('leo1', 300.0, 120.0)
    assert rejection.reason.startswith('unregistered publisher')
    # The controllers' count of arrivals is untouched: the registered writer's n-th burn
    # is still the n-th arrival.
    assert stepper.received == {'leo1': 0} and stepper.settled == {'leo1': 0}


@pytest.mark.slow
def test_a_burn_from_an_unregistered_node_is_rejected_and_recorded(tmp_path, monkeypatch):
    # Ten days (about five seconds of run; two days took 1.1 s, which once ended before the
    # rogue had matched): time for the rogue to match the run's subscribers and its burn to
    # arrive while the run goes on.
    days = 10.0
    epoch_s = days * 86400.0 - 60.0          # a valid burn, far enough ahead to arrive in time
    out = tmp_path / 'run'
    # A free domain for the run (it leases its own: released here just before it starts).
    with allocate_domain() as lease:
        domain_id = lease.domain_id
    context = Context()
    for key, value in ros_environment(domain_id, True).items():
        monkeypatch.setenv(key, value)     # the rogue on the run's domain, this host only
    rogue = proc = None
    try:
        # The rogue is on the domain before the run starts, so that it is discovered while
        # the graph sets itself up and its burn arrives early in the run however fast it is.
        rclpy.init(context=context, domain_id=domain_id)
        rogue = rclpy.create_node('rogue', context=context)
        pub = rogue.create_publisher(Vector3Stamped, maneuver_topic('leo1'), GRAPH_QOS)
        proc = subprocess.Popen(
            [sys.executable, '-m', 'leo_bringup.cli', 'sim', '--scenario', str(SCENARIO_FILE),
             '--days', str(days), '--controller', 'none', '--domain-id',
             str(domain_id), '--out', str(out), '--no-progress'],
            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        # The propagator and the recorder both subscribe to the burns.
        while pub.get_subscription_count() < 2:
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read()
            time.sleep(0.02)
        msg = Vector3Stamped()
        set_stamp(msg.header.stamp, EPOCH_NS + int(epoch_s * 1e9))
        msg.header.frame_id = 'eci'
        msg.vector.y = 0.5
        pub.publish(msg)
        _out, err = proc.communicate(timeout=300)
    finally:
        # Destroyed here, not left to the garbage collector: a failed test's traceback keeps
        # the node alive, and its publisher on the maneuver topic would make every later run
        # that leases this domain in this process refuse its controller's burns.
        if rogue is not None:
            rogue.destroy_node()
        rclpy.shutdown(context=context)
        if proc is not None and proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    summary = json.loads((out / 'summary.json').read_text())
    (rejection,) = summary['rejections']
    assert rejection['sc'] == 'leo1' and rejection['epoch_s'] == pytest.approx(epoch_s)
    assert rejection['reason'].startswith('unregistered publisher(s) /rogue on '
                                          '/formation/leo1/maneuver')
    assert summary['spacecraft']['leo1']['burns'] == 0
    assert summary['spacecraft']['leo1']['dv_total_m_s'] == 0.0
    bag = out / 'run.mcap'
    recorded = [m for _t, _ns, m in read_ros_messages(bag, ['/formation/leo1/maneuver_rejected'])]
    assert len(recorded) == 1 and 'unregistered publisher' in recorded[0].status[0].message
    assert not list(read_ros_messages(bag, ['/formation/leo1/maneuver_applied']))
    # Nothing was flown: the last state is the one without the burn (a 0.5 m/s burn a minute
    # before the end would move Leo1 by 30 m).
    first, last = None, None
    for _t, _ns, m in read_ros_messages(bag, ['/formation/leo1/state']):
        first = first or m
        last = m
    from leo_dynamics.propagation import propagate
    p0, v0 = first.pose.pose.position, first.twist.twist.linear
    end = propagate([[p0.x, p0.y, p0.z, v0.x, v0.y, v0.z]], [days * 86400.0])[-1, 0]
    p = last.pose.pose.position
    # The library's own step sequence over the same span: agreement far below the 30 m a
    # flown burn would cause (1 m).
    assert np.linalg.norm(np.array([p.x, p.y, p.z]) - end[:3]) < 1.0
