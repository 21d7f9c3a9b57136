"""The replay source node: a recorded bag's ``/clock`` and ``/formation/<sc>/state`` messages,
republished as recorded (the raw CDR bytes) in log-time order, in place of the propagator
(``leo sim --replay``, :func:`leo_bringup.replay.replay`).

Like the propagator it reports on the hidden ``/replay/_progress``
(:class:`leo_dynamics.protocol.Progress`) how many messages it has published per topic and
that every later one has a log time at or after the last one published, so the recorder's
reorder buffer writes the new bag in order; and it follows the progress reports of the nodes
it feeds and of the recorder (flow control, :class:`leo_bringup.replay.Pacer`): it publishes
at most ``lead_ns`` of sim time beyond the slowest of them, so nothing is dropped (the
publishers are reliable keep-all) and no buffer grows with the bag's length.
"""

from __future__ import annotations

import time
from typing import Iterator

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from diagnostic_msgs.msg import DiagnosticArray
from leo_dynamics.nodes import CLOCK_TOPIC, GRAPH_QOS, PROGRESS_QOS, publish_held_back
from leo_dynamics.nodes.protocol import (Progress, ProtocolError, progress_from_message,
                                         progress_to_message, progress_topic)
from leo_dynamics.protocol import DONE_NS

from .replay import Pacer

#: Messages published per timer tick at most (the executor gets the followers' reports and
#: the recorder its messages in between).
BURST = 512
#: Wall-clock period of the publishing timer [s].
PERIOD_S = 0.001


class ReplaySource(Node):
    """Publishes ``messages`` ((topic, log time [ns], CDR bytes), in log-time order).

    Parameters
    ----------
    messages : iterator
        The bag's messages to republish (only ``/clock`` and state topics).
    state_topics : sequence of str
        The state topics, in spacecraft order (a sample is complete once each has one).
    followers : sequence of str
        Nodes whose ``/<name>/_progress`` reports pace it.
    pacer : Pacer
        The flow-control bookkeeping.
    clock : EpochClock
        The scenario's epoch (``t`` in seconds since it).
    """

    def __init__(self, messages: Iterator, *, state_topics, followers, pacer: Pacer, clock,
                 node_name: str = 'replay', **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        self._messages = messages
        self._clock = clock
        self.pacer = pacer
        # /clock, or the namespace's remapped clock (the bag's name for it).
        clock_pub = self.create_publisher(ClockMsg, CLOCK_TOPIC, GRAPH_QOS)
        self._clock_topic = clock_pub.topic_name
        self._pubs = {self._clock_topic: clock_pub}
        for topic in state_topics:
            self._pubs[topic] = self.create_publisher(Odometry, topic, GRAPH_QOS)
        self._state_topics = tuple(state_topics)
        self.counts = {topic: 0 for topic in self._pubs}
        self._last_ns = None
        self._last_state_ns = None
        self.finished = False
        #: Wall-clock time of the last message published (a stalled follower shows as age).
        self.last_publish = time.monotonic()
        self._progress_pub = self.create_publisher(DiagnosticArray, progress_topic(node_name),
                                                   PROGRESS_QOS)
        for name in followers:
            self.create_subscription(DiagnosticArray, progress_topic(name), self._on_follower,
                                     PROGRESS_QOS)
        self._next = None
        self._timer = None

    def start(self) -> None:
        """Begin publishing (once the graph is connected)."""
        self._next = next(self._messages, None)
        self._timer = self.create_timer(PERIOD_S, self._pump,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._pump()

    @property
    def samples_published(self) -> int:
        """Complete state samples published (each state topic's count, the least)."""
        return min(self.counts[t] for t in self._state_topics)

    @property
    def t(self) -> float:
        """Sim time of the last state published [s since the epoch] (0 before any)."""
        if self._last_state_ns is None:
            return 0.0
        return self._clock.t_from_unix_ns(self._last_state_ns)

    def _on_follower(self, msg) -> None:
        try:
            report = progress_from_message(msg)
        except ProtocolError as err:
            self.get_logger().warning(f'unreadable progress report: {err}')
            return
        self.pacer.report(report.node, report.low_ns)

    def _pump(self) -> None:
        if self.finished:
            return
        sent = 0
        while self._next is not None and sent < BURST and self.pacer.allows(self._next[1]):
            topic, ns, data = self._next
            publisher = self._pubs[topic]
            try:
                publisher.publish(data)
            except _rclpy.RCLError:     # a reader in another process lags: wait for it
                publish_held_back(publisher, data)
            self.counts[topic] += 1
            self._last_ns = ns
            if topic != self._clock_topic:
                self._last_state_ns = ns
            sent += 1
            self._next = next(self._messages, None)
        if sent:
            self.last_publish = time.monotonic()
        if self._next is None:
            self.finished = True
        if sent or self.finished:
            self._publish_progress()

    def progress(self) -> Progress:
        """What it has published (every later message is logged at or after the last)."""
        low = DONE_NS if self.finished else (self._last_ns or 0)
        return Progress(self.get_name(), dict(self.counts), low)

    def _publish_progress(self) -> None:
        self._progress_pub.publish(progress_to_message(self.progress()))
