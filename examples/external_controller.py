#!/usr/bin/env python3
"""A controller outside the simulator's graph: one small burn, then an infinite horizon.

Stand-alone on purpose: plain rclpy and the standard message packages (nav_msgs,
geometry_msgs, diagnostic_msgs), nothing of this repository, so it is a template for a
controller written in any ROS 2 stack. It speaks the graph's horizon protocol
(docs/graph.md, "Deterministic stepping" and "Swapping controllers"):

* subscribes ``/formation/<sc>/state`` (nav_msgs/Odometry; position m, twist = inertial
  velocity m/s, frame ``eci``; reliable, keep-all) for every spacecraft;
* before it has seen anything, publishes its horizon on ``/guidance/<name>/horizon``
  (diagnostic_msgs/DiagnosticArray, reliable, transient-local, keep-last 100; ``-`` in the
  name is written ``_``): one status named ``<name>``, level OK, values ``horizon_s`` =
  ``-inf`` ("wait for me"), ``sample_s`` = ``-inf``, ``sent_<sc>`` = ``0``;
* at the first complete sample (every spacecraft's state with one stamp, time ``t`` s after
  the run's epoch) publishes ONE burn on ``/formation/<target>/maneuver``
  (geometry_msgs/Vector3Stamped: stamp = burn epoch = sample stamp + ``--delay-s``,
  ``frame_id`` ``<target>/rtn`` (or ``eci``), vector = dv [m/s]), then its horizon
  ``horizon_s`` = ``inf`` (nothing more, ever), ``sample_s`` = ``t`` and
  ``sent_<target>`` = ``1``: the propagator applies the burn at its epoch and runs to the
  end without asking again;
* leaves when ``/propagator/status`` (latched) says the run has ended, or after
  ``--timeout`` s.

A controller that keeps station instead answers every sample with its burns (epochs after
the sample) and a horizon of at least the next sample time, counting its burns per
spacecraft in ``sent_<sc>``; a level ERROR status ends the run with its message.

Run it against ``leo sim --controller external:kick`` on the same ROS_DOMAIN_ID (the sim
prints the command), e.g.::

    scripts/leo sim --controller external:kick --domain-id 42 &
    source scripts/_env.sh && ROS_DOMAIN_ID=42 python examples/external_controller.py

Against a run in a namespace (``leo sim --namespace /formation_a``) give it the run's
namespace and clock: ``... external_controller.py --ros-args -r __ns:=/formation_a
-r /clock:=/formation_a/clock`` (its topic names are relative).

Options: ``--name`` (default ``kick``), ``--target`` (``leo1``), ``--dv`` R,T,N [m/s]
(``0,0.01,0``), ``--frame`` (``rtn`` or ``eci``), ``--delay-s`` (30), ``--spacecraft``
(``ref,leo1,leo2,leo3``), ``--timeout`` (600 s).
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: The graph's data topics: reliable, keep-all, volatile.
DATA_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
#: Declarations (horizons, the propagator's status): reliable, transient-local, keep-last 100.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
ENDED = ('finished', 'failed', 'stopped')


def seconds(value: float) -> str:
    """A horizon value as the protocol writes it: repr of the float, 'inf' or '-inf'."""
    if math.isinf(value):
        return 'inf' if value > 0 else '-inf'
    return repr(float(value))


class KickController(Node):
    """Sends one burn at the first sample, then declares an infinite horizon."""

    def __init__(self, args):
        super().__init__(f'external_{args.name.replace("-", "_")}')
        self.args = args
        self.spacecraft = args.spacecraft.split(',')
        self.sent = {args.target: 0}
        self.samples: dict[int, set] = {}
        self.first_ns = None           # stamp of the first sample: t = 0 of the run
        self.done = False
        self.ended = False
        # Relative names: a namespace (--ros-args -r __ns:=/formation_a) moves them all.
        self.burn_pub = self.create_publisher(Vector3Stamped,
                                              f'formation/{args.target}/maneuver', DATA_QOS)
        self.horizon_pub = self.create_publisher(
            DiagnosticArray, f'guidance/{args.name.replace("-", "_")}/horizon', LATCHED_QOS)
        self.state_subs = [
            self.create_subscription(Odometry, f'formation/{sc}/state',
                                     lambda msg, sc=sc: self.on_state(sc, msg), DATA_QOS)
            for sc in self.spacecraft]
        self.create_subscription(DiagnosticArray, 'propagator/status', self.on_status,
                                 LATCHED_QOS)
        # Everything is created; now say "wait for me".
        self.publish_horizon(-math.inf, -math.inf, stamp=None)

    def publish_horizon(self, horizon_s: float, sample_s: float, stamp) -> None:
        out = DiagnosticArray()
        if stamp is not None:
            out.header.stamp = stamp
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name=self.args.name,
                                  message='planned', hardware_id=self.get_name())
        status.values = [KeyValue(key='horizon_s', value=seconds(horizon_s)),
                         KeyValue(key='sample_s', value=seconds(sample_s))] + [
            KeyValue(key=f'sent_{sc}', value=str(n)) for sc, n in self.sent.items()]
        out.status = [status]
        self.horizon_pub.publish(out)

    def on_state(self, sc: str, msg: Odometry) -> None:
        if self.done:
            return
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        seen = self.samples.setdefault(ns, set())
        seen.add(sc)
        if len(seen) < len(self.spacecraft):
            return
        # The first complete sample is t = 0 of the run (states come in time order).
        self.first_ns = ns
        epoch_ns = ns + int(round(self.args.delay_s * 1e9))
        burn = Vector3Stamped()
        burn.header.stamp.sec, burn.header.stamp.nanosec = divmod(epoch_ns, 1_000_000_000)
        burn.header.frame_id = (f'{self.args.target}/rtn' if self.args.frame == 'rtn'
                                else 'eci')
        burn.vector.x, burn.vector.y, burn.vector.z = self.args.dv
        self.burn_pub.publish(burn)
        self.sent[self.args.target] += 1
        # Burns first, then the horizon that counts them (the propagator waits until the
        # announced number of burns has arrived: topics are not ordered among themselves).
        self.publish_horizon(math.inf, 0.0, msg.header.stamp)
        self.get_logger().info(
            f'sent {list(self.args.dv)} m/s ({burn.header.frame_id}) to {self.args.target} '
            f'at t = {self.args.delay_s:g} s; horizon inf')
        self.done = True
        # Planned to the end: stop reading states (a reader that lags would hold the
        # propagator's reliable writers back).
        for sub in self.state_subs:
            self.destroy_subscription(sub)
        self.state_subs = []

    def on_status(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if values.get('state') in ENDED:
                self.get_logger().info(f'run {values["state"]}: {status.message}')
                self.ended = True


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--name', default='kick',
                        help='controller name: leo sim --controller external:NAME')
    parser.add_argument('--target', default='leo1', help='spacecraft to burn (default leo1)')
    parser.add_argument('--dv', default='0,0.01,0',
                        help='dv components [m/s], R,T,N (or x,y,z with --frame eci)')
    parser.add_argument('--frame', choices=('rtn', 'eci'), default='rtn')
    parser.add_argument('--delay-s', type=float, default=30.0,
                        help='burn epoch after the first sample [s] (> 0)')
    parser.add_argument('--spacecraft', default='ref,leo1,leo2,leo3',
                        help='every published spacecraft (the states of one sample)')
    parser.add_argument('--timeout', type=float, default=600.0,
                        help='leave after this many wall-clock seconds whatever happens')
    from rclpy.utilities import remove_ros_args
    args = parser.parse_args(remove_ros_args(sys.argv if argv is None else ['prog', *argv])[1:])
    try:
        args.dv = tuple(float(x) for x in args.dv.split(','))
    except ValueError:
        parser.error(f'--dv: got {args.dv!r}; expected three numbers R,T,N')
    if len(args.dv) != 3:
        parser.error(f'--dv: got {len(args.dv)} numbers; expected three')
    if not args.delay_s > 0:
        parser.error('--delay-s: must be > 0 (a burn at the sample time is already past)')
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    rclpy.init(args=sys.argv if argv is None else ['prog', *argv])   # --ros-args too
    node = KickController(args)
    deadline = time.monotonic() + args.timeout
    try:
        while rclpy.ok() and not node.ended and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        # Let the reliable readers take the last declarations before the writers go.
        node.horizon_pub.wait_for_all_acked(Duration(seconds=2.0))
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0 if node.done else 1


if __name__ == '__main__':
    sys.exit(main())
