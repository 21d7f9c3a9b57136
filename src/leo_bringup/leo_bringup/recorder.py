"""The recorder node: every topic, serialized as received, into one rosbag2-style MCAP file,
each message logged at the sim time its content refers to, in a fixed order.

Subscriptions are raw (the CDR bytes are written untouched). Log time (DESIGN.md,
"Recording"; ``docs/graph.md``):

- a MarkerArray (``/formation/markers``): the stamp of its first marker;
- a stamped message (every other type the graph publishes starts with a ``std_msgs/Header``, and
  ``rosgraph_msgs/Clock`` with its time, both read straight from the CDR bytes): its stamp;
  so ``/clock`` at its value, a status (``propagator/status``, ``/diagnostics``) at the sim
  time it reports;
- a commanded burn (``/formation/<sc>/maneuver``, stamped with its future epoch): the sample
  that commanded it, the ``sample_s`` of the first horizon declaration whose ``sent_<sc>``
  counts it;
- a topic no producer claims (an external controller's): the latest ``/clock`` heard
  (``initial_time_ns`` before the first).

Publish time = log time (the EventsExecutor does not hand the middleware's source timestamp
to Python, and a wall-clock time would make the bag depend on the machine's load).

Order: log time, then topic name, then arrival order per topic. Messages pass through a
:class:`~leo_bringup.reorder.ReorderBuffer` that writes them once the producers' hidden
progress reports (``/<node>/_progress``, :class:`leo_dynamics.protocol.Progress`) prove that
nothing earlier can still arrive; :meth:`RecorderNode.close` writes the rest, in order.
Channels are registered when their first message is written (and the silent ones, by name,
at the end), so channel ids do not depend on discovery order. The same scenario thus gives
the same bag bytes, in one process or in several.

Topics come from an explicit list (the runner knows its graph) and from graph discovery
(``discover=True``: a wall-clock timer looks for new topics every 0.1 s). Hidden topics (a
name part starting with ``_``, such as the propagator's pacing echo) are not recorded, as
``ros2 bag record`` leaves them out; nor is ``/rosout`` by default (its messages carry
wall-clock stamps, so no two bags would be the same). A run in a namespace (``formation``)
records only its own: the discovered topics under the namespace, its sim time on
``/<namespace>/clock``, and of ``/diagnostics`` (which every formation on the domain shares)
the statuses named after its own nodes. The subscription QoS follows the
publishers, as rosbag2 does: reliable unless a publisher is best effort, transient-local
only if every publisher is. The bytes are written as received, except on transient-local
topics (the declarations and statuses), which are re-serialized
(:func:`leo_dynamics.nodes.cdr.canonical_cdr`): across processes Fast DDS delivers their
samples with trailing padding that the same samples lack in one process.
"""

from __future__ import annotations

import bisect
import importlib
import struct
import time
from typing import Iterable, Mapping, Sequence

from leo_dynamics.nodes import DIAGNOSTICS_TOPIC, clock_topic, normalize_namespace
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .bag import BagWriter, QosSpec
from .reorder import ReorderBuffer

#: Topics no run needs in its bag: parameter changes of every node, and the log messages
#: (wall-clock stamps: they would make every bag differ; the burns and failures they tell of
#: have topics of their own).
DEFAULT_EXCLUDE = ('/parameter_events', '/rosout')

_HISTORY = {HistoryPolicy.KEEP_LAST: 'keep_last', HistoryPolicy.KEEP_ALL: 'keep_all',
            HistoryPolicy.SYSTEM_DEFAULT: 'system_default'}
_RELIABILITY = {ReliabilityPolicy.RELIABLE: 'reliable',
                ReliabilityPolicy.BEST_EFFORT: 'best_effort'}
_DURABILITY = {DurabilityPolicy.VOLATILE: 'volatile',
               DurabilityPolicy.TRANSIENT_LOCAL: 'transient_local'}
_INFINITE_NS = 2 ** 63 - 1


def is_hidden_topic(topic: str) -> bool:
    """ROS's hidden topics: a name component starting with ``_`` (rosbag2 skips them)."""
    return any(part.startswith('_') for part in topic.split('/'))


def message_class(type_name: str):
    """The Python class of ``pkg/msg/Type``."""
    package, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


def _duration_ns(duration) -> int | None:
    ns = duration.nanoseconds
    return None if ns == 0 or ns >= _INFINITE_NS // 2 else int(ns)


def qos_spec(profile) -> QosSpec:
    """rosbag2's description of an rclpy QoS profile (as discovery reports it)."""
    return QosSpec(
        history=_HISTORY.get(profile.history, 'unknown'), depth=int(profile.depth),
        reliability=_RELIABILITY.get(profile.reliability, 'reliable'),
        durability=_DURABILITY.get(profile.durability, 'volatile'),
        deadline_ns=_duration_ns(profile.deadline), lifespan_ns=_duration_ns(profile.lifespan),
        liveliness='automatic' if int(profile.liveliness) in (0, 1) else 'manual_by_topic',
        liveliness_lease_duration_ns=_duration_ns(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


_LITTLE = struct.Struct('<iI').unpack_from
_BIG = struct.Struct('>iI').unpack_from


def clock_ns_from_cdr(data: bytes) -> int:
    """Nanoseconds of a serialized rosgraph_msgs/Clock (4-byte CDR header, int32, uint32);
    equally the header stamp of any message that starts with a ``std_msgs/Header``."""
    sec, nanosec = (_LITTLE if data[1] == 1 else _BIG)(data, 4)
    return sec * 1_000_000_000 + nanosec


stamp_ns_from_cdr = clock_ns_from_cdr

#: Types that are a sequence of stamped messages: logged at the first element's stamp.
_ARRAY_OF_STAMPED = ('visualization_msgs/msg/MarkerArray', 'visualization_msgs/MarkerArray')


class RecorderNode(Node):
    """Writes every message it hears to a :class:`~leo_bringup.bag.BagWriter`, in order.

    Parameters
    ----------
    writer : BagWriter
        The open bag; :meth:`close` finishes it.
    topics : iterable of (topic, type name), optional
        Topics to subscribe at once (the type as ``pkg/msg/Type``).
    discover : bool
        Also subscribe to every topic that appears in the graph.
    exclude : sequence of str
        Topics never recorded.
    initial_time_ns : int, optional
        Log time of unclaimed messages before any ``/clock``.
    producers : mapping of node name -> its topics, optional
        The nodes that report their progress (:class:`leo_dynamics.protocol.Progress`) and
        the topics each publishes; their messages are logged at their stamps. Without any,
        every message is written at once (nothing proves an order).
    commanded : mapping of topic -> spacecraft, optional
        Commanded-burn topics, logged at the sample that commanded each burn.
    horizons : mapping of topic -> controller, optional
        Horizon topics whose declarations tell which sample commanded each burn.
    settling : str, optional
        The producer whose ``settled`` counts hold the watermark at unsettled burns (the
        propagator, whose rejections are logged at the commanding sample).
    formation : str
        The run's namespace (``''``: none). With one, discovery records only the topics under
        it (other formations may share the domain), its sim time is ``/<namespace>/clock``,
        and of ``/diagnostics`` (shared by every formation) only the statuses of its own
        nodes (named ``/<namespace>/<node>``). The recorder node itself is put in a
        namespace with ``namespace=`` as any node.
    **node_kwargs
        Passed to :class:`rclpy.node.Node`.
    """

    #: Messages between two looks at the watermark (it is also looked at on every progress
    #: report and declaration).
    CHECK_EVERY = 512
    #: Messages arrived since the last release before a progress report releases again (the
    #: check timer releases the rest every RELEASE_PERIOD_S): a release costs ~0.5 ms of
    #: numpy calls however few it writes, and every producer reports every batch.
    RELEASE_MESSAGES = 4096
    #: Wall-clock time [s] after a release when the check timer releases again regardless.
    RELEASE_PERIOD_S = 0.25

    def __init__(self, writer: BagWriter, *, topics: Iterable[tuple[str, str]] = (),
                 discover: bool = True, exclude: Sequence[str] = DEFAULT_EXCLUDE,
                 initial_time_ns: int | None = None, node_name: str = 'recorder',
                 producers: Mapping[str, Iterable[str]] | None = None,
                 commanded: Mapping[str, str] | None = None,
                 horizons: Mapping[str, str] | None = None, settling: str | None = 'propagator',
                 formation: str = '', release_messages: int | None = None, **node_kwargs):
        super().__init__(node_name, **node_kwargs)
        #: Arrivals since the last release before a progress report releases again (default
        #: RELEASE_MESSAGES; 0: every report releases, for a graph whose producers pace
        #: themselves on this recorder's reports of what it has written).
        self.release_messages = (self.RELEASE_MESSAGES if release_messages is None
                                 else int(release_messages))
        self.formation = normalize_namespace(formation)
        #: The run's sim-time topic (``/clock``, or ``/<namespace>/clock``).
        self.clock_topic = clock_topic(self.formation)
        from diagnostic_msgs.msg import DiagnosticArray
        from leo_dynamics.nodes import PROGRESS_QOS
        from leo_dynamics.nodes.protocol import progress_topic
        self.writer = writer
        self.exclude = set(exclude)
        self.initial_time_ns = initial_time_ns
        self._clock_ns: int | None = None     # the latest /clock heard by _on_stamped
        producers = dict(producers or {})
        self._claimed = {topic for claimed in producers.values() for topic in claimed}
        self._commanded = dict(commanded or {})
        self._horizons = dict(horizons or {})
        self.buffer = ReorderBuffer(producers, settling if settling in producers else None)
        self._ordered = bool(producers)
        # Burns of each commanded topic waiting for the declaration that counts them, and
        # the declarations' running counts and sample times per spacecraft.
        self._held_burns: dict[str, list[bytes]] = {t: [] for t in self._commanded}
        self._burns_seen: dict[str, int] = {t: 0 for t in self._commanded}
        self._declared: dict[str, tuple[list[int], list[int]]] = {}
        self._since_check = 0
        self._released_at = time.monotonic()
        self._held_after_release = 0
        self._before_clock: list[tuple[str, bytes]] = []
        self._pending_topics: dict[str, tuple[str, list]] = {}
        self._subscribed: dict[str, object] = {}
        for topic, type_name in topics:
            self.subscribe(topic, type_name)
        for name in producers:
            self.create_subscription(DiagnosticArray, progress_topic(name), self._on_progress,
                                     PROGRESS_QOS)
        # What it has written, for the propagator's flow control (it publishes nothing
        # recorded, so its counts are empty).
        self._progress_pub = self.create_publisher(DiagnosticArray, progress_topic(node_name),
                                                   PROGRESS_QOS)
        self._reported_ns = -(2 ** 63)
        # A look at the watermark every 50 ms too (once the graph is quiet, a propagator
        # held back by flow control, the last messages a report counts may arrive after
        # it), and a report of what has been written when that has moved: the propagator
        # follows it (flow control), so the buffer cannot grow past its lead.
        self._check_timer = self.create_timer(0.05, self._on_timer,
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._discover_timer = None
        if discover:
            self._discover_timer = self.create_timer(
                0.1, self.discover, clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def subscriptions_by_topic(self) -> dict:
        """Recorded topic -> its (raw) subscription."""
        return self._subscribed

    @property
    def clock_ns(self) -> int | None:
        """The latest ``/clock`` heard [ns] (None: none yet)."""
        queued = self.buffer.latest_ns(self.clock_topic)
        if self._clock_ns is None or (queued is not None and queued > self._clock_ns):
            return queued
        return self._clock_ns

    def _first_clock_ns(self) -> int | None:
        """The first ``/clock`` heard [ns], for the messages held until then."""
        first = self.buffer.first_ns(self.clock_topic)
        return first if first is not None else self._clock_ns

    @property
    def received(self) -> int:
        """Messages received so far (of this formation), all topics together."""
        return self.buffer.arrived_total

    @property
    def complete(self) -> bool:
        """Every producer has reported its last message and all of them have arrived."""
        return self.buffer.complete

    def missing(self) -> dict:
        """Per producer, the topics still short of the messages it reported."""
        return dict(self.buffer.missing())

    def subscribe(self, topic: str, type_name: str, offered=None) -> bool:
        """Start recording ``topic`` (once); returns whether a subscription was created.

        Hidden topics (:func:`is_hidden_topic`) are skipped, as ``ros2 bag record`` does.
        """
        if topic in self._subscribed or topic in self.exclude or is_hidden_topic(topic):
            return False
        if offered is None:
            offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
        reliable = all(q.reliability != ReliabilityPolicy.BEST_EFFORT for q in offered)
        latched = bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                        for q in offered)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_ALL,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                        else DurabilityPolicy.VOLATILE))
        # The channel is registered when its first message is written (see close()).
        self._pending_topics[topic] = (type_name, [qos_spec(q) for q in offered])
        if topic in self._commanded:
            callback = lambda data, topic=topic: self._on_burn(topic, data)
        elif topic in self._horizons:
            callback = lambda data, topic=topic: self._on_horizon(topic, data)
        elif topic in self._claimed and type_name in _ARRAY_OF_STAMPED:
            # A MarkerArray: the stamp of its first element (after the sequence's length).
            callback = lambda data, topic=topic: self._on_first_element(topic, data)
        elif topic in self._claimed and self._ordered:
            # The per-message path: the buffer's queue of the topic, whose append is the whole
            # callback (no Python frame; the stamps are read in bulk at the next release, the
            # clock's when clock_ns is asked for).
            callback = self.buffer.queue(topic).append
        elif topic in self._claimed:
            callback = lambda data, topic=topic: self._on_stamped(topic, data)
        else:
            callback = lambda data, topic=topic: self._on_unclaimed(topic, data)
        cls = message_class(type_name)
        if topic == DIAGNOSTICS_TOPIC and self.formation:
            callback = self._own_diagnostics(callback)
        if latched:
            # Fast DDS hands a transient-local sample that crossed processes over with 2-3
            # bytes of trailing padding that the same sample lacks in one process: the
            # (rare) latched messages are re-serialized, canonically (zero padding: rclpy's
            # serializer leaves whatever its buffer held), so that both give the same bytes.
            from rclpy.serialization import deserialize_message
            from leo_dynamics.nodes.cdr import canonical_cdr
            deliver = callback
            callback = lambda data, cls=cls, deliver=deliver: deliver(
                canonical_cdr(deserialize_message(data, cls)))
        self._subscribed[topic] = self.create_subscription(cls, topic, callback, qos, raw=True)
        return True

    def discover(self) -> None:
        """Subscribe to topics that have appeared in the graph since the last look."""
        for topic, types in self.get_topic_names_and_types():
            if topic not in self._subscribed and topic not in self.exclude and types \
                    and not is_hidden_topic(topic) and self.in_formation(topic):
                offered = [info.qos_profile for info in
                           self.get_publishers_info_by_topic(topic)]
                if offered:  # a topic with only subscribers has nothing to record yet
                    self.subscribe(topic, types[0], offered)

    def in_formation(self, topic: str) -> bool:
        """Whether a discovered ``topic`` belongs to this run: every topic without a
        namespace; with one, those under it and ``/diagnostics``."""
        return (not self.formation or topic == DIAGNOSTICS_TOPIC
                or topic.startswith(self.formation + '/'))

    def _own_diagnostics(self, deliver):
        """``deliver`` for the ``/diagnostics`` messages whose every status names a node of
        this formation (``/<namespace>/<node>``): another formation's are not recorded (their
        producers count them, not this run's)."""
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.serialization import deserialize_message
        prefix = self.formation + '/'

        def own(data: bytes) -> None:
            names = [s.name for s in deserialize_message(data, DiagnosticArray).status]
            if names and all(n.startswith(prefix) and '/' not in n[len(prefix):]
                             for n in names):
                deliver(data)
        return own

    # --- arrivals -------------------------------------------------------------------------
    def _arrived(self) -> None:
        self._since_check += 1
        if self._since_check >= self.CHECK_EVERY:
            self._write_ready()

    def _on_first_element(self, topic: str, data: bytes) -> None:
        sec, nanosec = (_LITTLE if data[1] == 1 else _BIG)(data, 8)
        self._buffer(topic, data, sec * 1_000_000_000 + nanosec)
        self._arrived()

    def _on_stamped(self, topic: str, data: bytes) -> None:
        ns = stamp_ns_from_cdr(data)
        if topic == self.clock_topic and (self._clock_ns is None or ns > self._clock_ns):
            self._clock_ns = ns
            if self._before_clock:
                self._release_before_clock(ns)
        self._buffer(topic, data, ns)
        self._arrived()

    def _buffer(self, topic: str, data: bytes, ns: int) -> None:
        if not self.buffer.add(topic, data, ns):
            self._write(topic, data, ns)       # late (only from an unclaimed topic): at once
        elif not self._ordered:
            self._write_ready()

    def _on_unclaimed(self, topic: str, data: bytes) -> None:
        if topic == self.clock_topic:
            self._on_stamped(topic, data)
            return
        clock = self.clock_ns
        if self._before_clock and clock is not None:      # a queued /clock has come
            self._release_before_clock(self._first_clock_ns())
        ns = clock if clock is not None else self.initial_time_ns
        if ns is None:     # held until the first /clock, never logged at 0
            self.buffer.arrive(topic)
            self._before_clock.append((topic, data))
            self._arrived()
            return
        self._buffer(topic, data, max(ns, self.buffer.released_ns))
        self._arrived()

    def _release_before_clock(self, ns: int) -> None:
        held, self._before_clock = self._before_clock, []
        for topic, data in held:
            if not self.buffer.push(topic, data, ns):
                self._write(topic, data, ns)
        if not self._ordered:
            self._write_ready()

    def _on_burn(self, topic: str, data: bytes) -> None:
        self.buffer.arrive(topic)
        self._burns_seen[topic] += 1
        self._held_burns[topic].append(data)
        self._attribute(topic)
        self._arrived()

    def _attribute(self, topic: str) -> None:
        """Log the held burns of ``topic`` at their commanding samples, once declared."""
        held = self._held_burns[topic]
        if not held:
            return
        sc = self._commanded[topic]
        counts, samples = self._declared.get(sc, ((), ()))
        first = self._burns_seen[topic] - len(held) + 1      # 1-based number of held[0]
        while held:
            j = bisect.bisect_left(counts, first)
            if j >= len(counts):
                return
            data = held.pop(0)
            self.buffer.command(sc, samples[j])
            if not self.buffer.push(topic, data, samples[j]):
                self._write(topic, data, samples[j])
            first += 1

    def _on_horizon(self, topic: str, data: bytes) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from leo_dynamics.nodes.protocol import ProtocolError, horizon_from_message
        from rclpy.serialization import deserialize_message
        ns = stamp_ns_from_cdr(data)
        try:
            declaration = horizon_from_message(self._horizons[topic],
                                               deserialize_message(data, DiagnosticArray))
        except ProtocolError:
            declaration = None
        if declaration is not None:
            for sc, n in declaration.sent.items():
                counts, samples = self._declared.setdefault(sc, ([], []))
                if not counts or n > counts[-1]:
                    counts.append(n)
                    samples.append(ns)
            for burn_topic in self._commanded:
                self._attribute(burn_topic)
        self._buffer(topic, data, ns)
        self._arrived()
        self._write_ready()

    def _on_progress(self, msg) -> None:
        from leo_dynamics.nodes.protocol import ProtocolError, progress_from_message
        try:
            self.buffer.report(progress_from_message(msg))
        except ProtocolError as err:
            self.get_logger().warning(f'unreadable progress report: {err}')
            return
        if len(self.buffer) - self._held_after_release >= self.release_messages:
            self._write_ready()

    # --- writing --------------------------------------------------------------------------
    def _write(self, topic: str, data: bytes, ns: int) -> None:
        if topic in self._pending_topics:
            self.writer.add_topic(topic, *self._pending_topics.pop(topic))
        self.writer.write(topic, data, ns)

    def _write_ready(self) -> None:
        self._since_check = 0
        self._released_at = time.monotonic()
        if self._before_clock and self.clock_ns is not None:   # a queued /clock has come
            self._release_before_clock(self._first_clock_ns())
        self._write_released(self.buffer.release_batch())
        self._held_after_release = len(self.buffer)

    def _write_released(self, batch) -> None:
        """Write a released batch (:class:`~leo_bringup.reorder.Released`), registering each
        new topic's channel just before its first message, as one message at a time would
        (so the file's bytes do not depend on how the messages were batched)."""
        import numpy as np
        if not len(batch):
            return
        pending, writer = self._pending_topics, self.writer
        index, n = batch.topic_index, len(batch)
        new = [k for k, topic in enumerate(batch.topics) if topic in pending]
        bounds = [0, n]
        if new:
            kinds, firsts = np.unique(index, return_index=True)
            first_of = dict(zip(kinds.tolist(), firsts.tolist()))
            bounds = sorted({0, n, *(first_of[k] for k in new)})
        channel = np.zeros(len(batch.topics), dtype=np.uint16)
        for k, topic in enumerate(batch.topics):
            if topic not in pending:
                channel[k] = writer.channel_id(topic)
        for start, stop in zip(bounds, bounds[1:]):
            k = int(index[start])
            topic = batch.topics[k]
            if topic in pending:     # its first message starts this part
                channel[k] = writer.add_topic(topic, *pending.pop(topic))
            writer.write_batch(channel[index[start:stop]], batch.log_ns[start:stop],
                               batch.data[start:stop])

    def _on_timer(self) -> None:
        now = time.monotonic()
        if now - self._released_at >= self.RELEASE_PERIOD_S \
                or len(self.buffer) - self._held_after_release >= self.release_messages:
            self._write_ready()
        if self.buffer.released_ns > self._reported_ns:
            self._report()

    def _report(self) -> None:
        from leo_dynamics.nodes.protocol import Progress, progress_to_message
        self._reported_ns = self.buffer.released_ns
        self._progress_pub.publish(progress_to_message(
            Progress(self.get_name(), {}, self.buffer.released_ns)))

    def close(self) -> None:
        """Write what is buffered, in order, register the silent topics (by name) and finish
        the bag (idempotent)."""
        if self.writer.closed:
            return
        if self._before_clock:
            first = self._first_clock_ns()
            self._release_before_clock(time.time_ns() if first is None else first)
        for topic, held in self._held_burns.items():
            # Burns no declaration counted (a controller that broke the protocol): at the
            # latest clock.
            ns = self.clock_ns if self.clock_ns is not None else (self.initial_time_ns or 0)
            for data in held:
                self.buffer.push(topic, data, max(ns, self.buffer.released_ns))
            held.clear()
        self._write_released(self.buffer.drain_batch())
        for topic in sorted(self._pending_topics):
            self.writer.add_topic(topic, *self._pending_topics[topic])
        self._pending_topics.clear()
        self.writer.close()
