"""The recorder's reorder buffer, ROS-free: messages in, the same messages out in the bag's
order (log time, then topic name, then arrival order per topic), each written only once no
earlier one can still come.

DDS orders the messages of one writer, never those of different writers, so the buffer does
not trust arrival order across topics. It is proven complete by counts instead: every
producing node reports (:class:`leo_dynamics.protocol.Progress`) how many messages it has
published per topic and that everything it publishes later has a log time of at least
``low_ns``. A report is *proven* once that many messages of each of its topics have arrived;
the watermark is the smallest ``low_ns`` of the producers' latest proven reports, and every
buffered message below it can be written: nothing that arrives later sorts before it.

One exception keeps the propagator's promise honest: a refused burn is logged at the sample
that commanded it, which may lie behind the propagator's time. So the watermark also stays at
or below the commanded time of every burn the propagator has not settled yet (its report's
``settled`` counts; the commanded times come from the controller's horizon declarations,
:meth:`ReorderBuffer.command`).

Messages of topics no producer claims (an external controller's) get the recorder's clock as
log time and never hold the watermark back. A message that arrives below the watermark
anyway (only possible from such a topic) is written at once: the bag stays valid, only its
order is no longer strict there (``late`` counts them).

Two ways in, one order out. :meth:`ReorderBuffer.add` takes one message with its log time
(the recorder's topics that need a look at each message: burns, declarations, the clock).
:meth:`ReorderBuffer.queue` hands out a list whose ``append`` is a stamped topic's whole
subscription callback (no Python frame per message): its stamps are read in bulk, with numpy,
whenever the buffer is looked at. :meth:`ReorderBuffer.release_batch` gives what can be
written as one :class:`Released` batch, ordered by one ``numpy.lexsort``, for
:meth:`leo_bringup.bag.BagWriter.write_batch`.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Iterable, Iterator, Mapping

import numpy as np

from leo_dynamics.nodes.cdr import HEADER_STAMP_OFFSET, cdr_stamps_ns
from leo_dynamics.protocol import DONE_NS, Progress

#: Log time of a producer that has proven nothing yet.
NOTHING_NS = -(2 ** 63)

@dataclass
class Released:
    """Messages in the bag's order: ``data[i]`` of topic ``topics[topic_index[i]]`` at log
    time ``log_ns[i]`` [ns]. ``topics`` is sorted."""
    topics: list[str]
    topic_index: np.ndarray
    log_ns: np.ndarray
    data: list

    def __len__(self) -> int:
        return len(self.data)

    def __iter__(self) -> Iterator[tuple[str, bytes, int]]:
        topics = self.topics
        return ((topics[k], data, ns) for k, data, ns in
                zip(self.topic_index.tolist(), self.data, self.log_ns.tolist()))


def _nothing() -> Released:
    return Released([], np.empty(0, dtype=np.intp), np.empty(0, dtype=np.int64), [])


class _Producer:
    def __init__(self):
        self.pending: deque[Progress] = deque()
        self.proven: Progress | None = None


class _Held:
    """One topic's messages: ``queue`` (arrived, stamps not yet read), then ``data`` (held,
    in arrival order) with their log times, ``log_parts`` (arrays) followed by ``pushed``
    (ints); ``arrived`` counts those no longer queued."""
    __slots__ = ('queue', 'stamp_offset', 'arrived', 'log_parts', 'pushed', 'data', 'first_ns',
                 'latest_ns')

    def __init__(self):
        #: The first log time that came [ns], and the latest (the largest) so far.
        self.first_ns: int | None = None
        self.latest_ns: int | None = None
        self.queue: list | None = None
        self.stamp_offset = HEADER_STAMP_OFFSET
        self.arrived = [0]
        self.log_parts: list[np.ndarray] = []
        self.pushed: list[int] = []
        self.data: list = []

    def seen(self, first: int, latest: int) -> None:
        if self.first_ns is None:
            self.first_ns = first
        if self.latest_ns is None or latest > self.latest_ns:
            self.latest_ns = latest

    def log_ns(self) -> np.ndarray:
        """The held messages' log times [ns], as one array (kept as the only part)."""
        if self.pushed:
            self.log_parts.append(np.array(self.pushed, dtype=np.int64))
            self.pushed = []
        if len(self.log_parts) != 1:
            self.log_parts = [np.concatenate(self.log_parts) if self.log_parts
                              else np.empty(0, dtype=np.int64)]
        return self.log_parts[0]


class ReorderBuffer:
    """Buffers messages and releases them in the bag's order once proven complete.

    Parameters
    ----------
    producers : iterable of str
        The nodes whose progress reports the watermark waits for (names as in their
        reports). With none, everything is written at once.
    settling : str, optional
        The producer whose ``settled`` counts bound the watermark by the commanded times
        of the burns it has not decided yet (the propagator).
    """

    def __init__(self, producers: Iterable[str] = (), settling: str | None = None):
        self._producers = {name: _Producer() for name in producers}
        self._settling = settling
        self._topics: dict[str, _Held] = {}
        self._queued: list[tuple[str, _Held]] = []
        self._commanded: dict[str, list[int]] = {}
        #: Everything below this log time has been released [ns].
        self.released_ns = NOTHING_NS
        #: Messages that arrived below the watermark (written out of order).
        self.late = 0
        #: Most messages held at a release (and so at most a check's worth below the most
        #: held at once).
        self.peak = 0

    def __len__(self) -> int:
        return sum(len(h.data) + (len(h.queue) if h.queue is not None else 0)
                   for h in self._topics.values())

    def _held(self, topic: str) -> _Held:
        held = self._topics.get(topic)
        if held is None:
            held = self._topics[topic] = _Held()
        return held

    def _arrived(self, held: _Held) -> int:
        return held.arrived[0] + (len(held.queue) if held.queue is not None else 0)

    @property
    def arrived(self) -> dict[str, int]:
        """Messages arrived per topic."""
        return {topic: self._arrived(held) for topic, held in self._topics.items()}

    @property
    def arrived_total(self) -> int:
        """Messages arrived, all topics together."""
        return sum(self._arrived(held) for held in self._topics.values())

    # --- input --------------------------------------------------------------------------
    def queue(self, topic: str, stamp_offset: int = HEADER_STAMP_OFFSET) -> list:
        """The list to append each arriving message of ``topic`` to (its CDR bytes, in
        arrival order; nothing else to call): its log time is the stamp at byte
        ``stamp_offset`` (:func:`cdr_stamps_ns`), read when the buffer is next looked at. A
        message that turns out to lie below what has been released is counted ``late`` and
        written with the next release."""
        held = self._held(topic)
        if held.queue is None:
            held.queue = []
            held.stamp_offset = int(stamp_offset)
            self._queued.append((topic, held))
        return held.queue

    def _absorb(self, only: _Held | None = None) -> None:
        """Read the stamps of the queued messages (of ``only``: one topic's); hold them."""
        for _topic, held in self._queued:
            queue = held.queue
            if not queue or (only is not None and held is not only):
                continue
            items = queue[:]
            del queue[:len(items)]
            stamps = cdr_stamps_ns(items, held.stamp_offset)
            self.late += int(np.count_nonzero(stamps < self.released_ns))
            held.arrived[0] += len(items)
            if held.pushed:
                held.log_ns()
            held.log_parts.append(stamps)
            held.data.extend(items)
            held.seen(int(stamps[0]), int(stamps.max()))

    def arrive(self, topic: str) -> None:
        """Count a message of ``topic`` as arrived (call once per message, in arrival
        order; :meth:`add` does it too)."""
        self._held(topic).arrived[0] += 1

    def push(self, topic: str, data: bytes, log_ns: int) -> bool:
        """Buffer a message already counted by :meth:`arrive`; returns False (and buffers
        nothing) when it is late, below what has been released: write it at once."""
        if log_ns < self.released_ns:
            self.late += 1
            return False
        held = self._held(topic)
        if held.queue:           # (a queued topic pushed to: keep the arrival order)
            self._absorb()
        held.pushed.append(log_ns)
        held.data.append(data)
        held.seen(log_ns, log_ns)
        return True

    def _read(self, topic: str) -> _Held:
        """``topic``'s messages with its queue read (an empty one for a topic never seen)."""
        held = self._topics.get(topic)
        if held is None:
            return _Held()
        self._absorb(held)
        return held

    def first_ns(self, topic: str) -> int | None:
        """The log time [ns] of the first message of ``topic`` that came (None: none yet)."""
        return self._read(topic).first_ns

    def latest_ns(self, topic: str) -> int | None:
        """The latest (largest) log time [ns] of ``topic`` so far (None: none yet)."""
        return self._read(topic).latest_ns

    def add(self, topic: str, data: bytes, log_ns: int) -> bool:
        """:meth:`arrive` and :meth:`push`."""
        self.arrive(topic)
        return self.push(topic, data, log_ns)

    def report(self, progress: Progress) -> None:
        """A producer's progress report (reports of one producer arrive in order; unknown
        producers are ignored)."""
        producer = self._producers.get(progress.node)
        if producer is not None:
            producer.pending.append(progress)

    def command(self, sc: str, commanded_ns: int) -> None:
        """The sample time [ns] that commanded the next burn of ``sc`` (in arrival order)."""
        self._commanded.setdefault(sc, []).append(commanded_ns)

    # --- proof ----------------------------------------------------------------------------
    def _prove(self) -> None:
        topics = self._topics
        for producer in self._producers.values():
            pending = producer.pending
            while pending and all(topic in topics and self._arrived(topics[topic]) >= n
                                  for topic, n in pending[0].counts.items() if n > 0):
                producer.proven = pending.popleft()

    def watermark_ns(self) -> int:
        """Every message that can still arrive has a log time at or above this [ns]."""
        self._prove()
        low = DONE_NS
        for producer in self._producers.values():
            if producer.proven is None:
                return NOTHING_NS
            low = min(low, producer.proven.low_ns)
        settling = self._producers.get(self._settling)
        if settling is not None and settling.proven is not None:
            for sc, times in self._commanded.items():
                settled = settling.proven.settled.get(sc, 0)
                if settled < len(times):
                    low = min(low, times[settled])
        return low

    @property
    def complete(self) -> bool:
        """Every producer has proven its final report: nothing more will come."""
        self._prove()
        return all(p.proven is not None and p.proven.done for p in self._producers.values())

    # --- output ---------------------------------------------------------------------------
    def _take(self, limit: int | None) -> Released:
        """Every held message below ``limit`` [ns] (None: all), in the bag's order."""
        self._absorb()
        taken = []
        for topic, held in self._topics.items():
            if not held.data:
                continue
            log_ns = held.log_ns()
            if limit is None:
                k = len(log_ns)
            else:
                below = log_ns < limit
                k = int(np.count_nonzero(below))
                if k == 0:
                    continue
                if not below[:k].all():      # not a prefix (stamps out of arrival order)
                    keep = np.flatnonzero(~below).tolist()
                    chosen = np.flatnonzero(below).tolist()
                    data = held.data
                    taken.append((topic, log_ns[below], [data[i] for i in chosen]))
                    held.data = [data[i] for i in keep]
                    held.log_parts = [log_ns[~below]]
                    continue
            taken.append((topic, log_ns[:k], held.data[:k]))
            del held.data[:k]
            held.log_parts = [log_ns[k:]]
        if not taken:
            return _nothing()
        taken.sort(key=lambda part: part[0])
        log_ns = np.concatenate([part[1] for part in taken])
        rank = np.concatenate([np.full(len(part[1]), k, dtype=np.intp)
                               for k, part in enumerate(taken)])
        arrival = np.concatenate([np.arange(len(part[1])) for part in taken])
        data = [message for part in taken for message in part[2]]
        # The bag's order: log time, then topic name, then arrival order within the topic.
        order = np.lexsort((arrival, rank, log_ns))
        return Released([part[0] for part in taken], rank[order], log_ns[order],
                        [data[i] for i in order.tolist()])

    def release_batch(self) -> Released:
        """Every buffered message below the watermark, in order (nothing while the watermark
        has not moved: a queued late message waits for the next move, or the drain)."""
        limit = self.watermark_ns()
        if self._producers and limit <= self.released_ns:
            return _nothing()
        self._absorb()
        self.peak = max(self.peak, len(self))     # (the most held at a release)
        out = self._take(limit)
        if self._producers:    # without any, nothing is ever late
            self.released_ns = max(self.released_ns, limit)
        return out

    def release(self) -> Iterator[tuple[str, bytes, int]]:
        """``(topic, data, log_ns)`` of every buffered message below the watermark, in order."""
        return iter(self.release_batch())

    def drain_batch(self) -> Released:
        """Everything buffered, in order (the run is over)."""
        return self._take(None)

    def drain(self) -> Iterator[tuple[str, bytes, int]]:
        """Everything buffered, in order (the run is over)."""
        return iter(self.drain_batch())

    def missing(self) -> Mapping[str, dict[str, int]]:
        """Per producer, the topics its latest report counts more messages on than have
        arrived (for the error when a run ends with messages lost)."""
        out = {}
        arrived = self.arrived
        for name, producer in self._producers.items():
            last = producer.pending[-1] if producer.pending else producer.proven
            if last is None:
                out[name] = {'(no progress report)': 1}
                continue
            short = {t: n - arrived.get(t, 0) for t, n in last.counts.items()
                     if arrived.get(t, 0) < n}
            if short or not last.done:
                out[name] = short or {'(not done)': 0}
        return out
