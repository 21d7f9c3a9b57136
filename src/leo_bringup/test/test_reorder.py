"""The recorder's reorder buffer without ROS: messages of several producers arrive with the
topics interleaved in any order (DDS orders one writer's samples, never two writers'); what
it writes must be the bag's order, and it must never write a message before an earlier one
that can still come."""

import random
import struct

import pytest

from hypothesis import given, settings
from hypothesis import strategies as st

from leo_bringup.reorder import NOTHING_NS, ReorderBuffer
from leo_dynamics.nodes.cdr import cdr_stamps_ns
from leo_dynamics.protocol import DONE_NS, Progress

TOPICS = {'prop': ('/clock', '/formation/a/state', '/propagator/status'),
          'sci': ('/science/x', '/science/in_band')}


def _publish(rng: random.Random, steps: int):
    """Each producer's streams: per topic its messages (log time, payload) in publish order,
    and its progress reports in publish order. Step k's messages lie in [t_k, t_k + 30]
    (ties across topics and within a topic happen), and the report after step k promises
    t_{k+1} >= t_k + 30: true for everything published later."""
    streams, reports = {}, {}
    for producer, topics in TOPICS.items():
        t, counts, own = 0, {topic: 0 for topic in topics}, []
        for _k in range(steps):
            for topic in topics:
                for _ in range(rng.randint(0, 2)):
                    log = t + rng.choice((0, 0, 10, 30))
                    streams.setdefault(topic, []).append((log, f'{topic}#{counts[topic]}'))
                    counts[topic] += 1
            t += 30 + rng.choice((0, 1, 60))
            own.append(Progress(producer, dict(counts), t))
        own.append(Progress(producer, dict(counts), DONE_NS))
        reports[producer] = own
    return streams, reports


def _arrivals(rng: random.Random, streams, reports):
    """One interleaving: every stream stays in order, the streams are mixed at random."""
    queues = {('msg', t): list(v) for t, v in streams.items()}
    queues.update({('report', p): list(v) for p, v in reports.items()})
    while queues:
        key = rng.choice(sorted(queues))
        item = queues[key].pop(0)
        if not queues[key]:
            del queues[key]
        yield key, item


def _stamped(log_ns: int, payload: str, little: bool = True) -> bytes:
    """A CDR message whose first field is a builtin_interfaces/Time (as a Header's stamp)."""
    sec, nanosec = divmod(log_ns, 1_000_000_000)
    head = b'\x00\x01\x00\x00' if little else b'\x00\x00\x00\x00'
    return head + struct.pack('<iI' if little else '>iI', sec, nanosec) + payload.encode()


def _check_bag_order(seed: int, steps: int, queued_share: float) -> None:
    """Feed one random interleaving to a buffer, about ``queued_share`` of the topics through
    queue() lists (stamps unread, as the recorder's), the rest through add(); what comes out
    must be the bag's order."""
    rng = random.Random(seed)
    streams, reports = _publish(rng, steps)
    buffer = ReorderBuffer(TOPICS)
    queued = {topic: buffer.queue(topic) for topic in streams if rng.random() < queued_share}
    written, arrived = [], []
    for (kind, name), item in _arrivals(rng, streams, reports):
        if kind == 'msg':
            log, payload = item
            arrived.append((log, name, payload))
            data = _stamped(log, payload)
            if name in queued:
                queued[name].append(data)
            else:
                assert buffer.add(name, data, log), 'a message arrived below the watermark'
        else:
            buffer.report(item)
        written += [(log, topic, data[12:].decode()) for topic, data, log in buffer.release()]
    assert buffer.complete and len(buffer) == 0 and buffer.late == 0
    # The bag's order, built independently: log time, topic name, then publish order within
    # the topic (the payload's index).
    expected = sorted(arrived, key=lambda m: (m[0], m[1], int(m[2].split('#')[1])))
    assert written == expected


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), steps=st.integers(1, 12))
def test_output_is_the_bag_order_whatever_the_arrival_order(seed, steps):
    _check_bag_order(seed, steps, queued_share=0.0)


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), steps=st.integers(1, 12))
def test_queued_topics_come_out_in_the_same_order_as_added_ones(seed, steps):
    # The recorder appends most topics' messages to queue() lists; the rest go through add().
    # Whatever the mix and the arrival order, the output is the bag order.
    _check_bag_order(seed, steps, queued_share=0.6)


def test_nothing_is_written_before_every_producer_has_proven_a_report():
    buffer = ReorderBuffer(TOPICS)
    buffer.add('/clock', b'c0', 100)
    buffer.report(Progress('prop', {'/clock': 1}, 200))
    assert list(buffer.release()) == []               # sci has said nothing yet
    assert buffer.watermark_ns() == NOTHING_NS
    buffer.report(Progress('sci', {'/science/x': 1}, 150))
    assert list(buffer.release()) == []               # its /science/x has not arrived
    buffer.add('/science/x', b'x0', 100)
    assert [(t, d) for t, d, _ in buffer.release()] == [('/clock', b'c0'), ('/science/x', b'x0')]
    assert buffer.watermark_ns() == 150 and not buffer.complete


def test_an_unsettled_burn_holds_the_watermark_at_its_commanding_sample():
    # The propagator may refuse a burn after its own time has passed the sample that
    # commanded it; that refusal is logged at the sample, so the watermark must wait.
    buffer = ReorderBuffer({'prop': ('/r',), 'guid': ('/m',)}, settling='prop')
    buffer.add('/m', b'burn1', 60)
    buffer.command('sc', 60)
    buffer.report(Progress('guid', {'/m': 1}, 61))
    buffer.report(Progress('prop', {'/r': 0}, 600, settled={'sc': 0}))
    assert buffer.watermark_ns() == 60
    assert list(buffer.release()) == []
    buffer.add('/r', b'refused1', 60)                  # the refusal, logged at 60
    buffer.report(Progress('prop', {'/r': 1}, 660, settled={'sc': 1}))
    assert [(t, d, ns) for t, d, ns in buffer.release()] == [('/m', b'burn1', 60),
                                                               ('/r', b'refused1', 60)]
    assert buffer.watermark_ns() == 61


def test_a_message_below_the_watermark_is_late_and_not_buffered():
    buffer = ReorderBuffer({'prop': ('/clock',)})
    buffer.report(Progress('prop', {}, 500))
    assert list(buffer.release()) == []
    assert not buffer.add('/ext', b'late', 100) and buffer.late == 1 and len(buffer) == 0
    assert buffer.add('/ext', b'fine', 500)


def test_missing_names_the_topics_short_of_their_counts():
    buffer = ReorderBuffer(TOPICS)
    buffer.report(Progress('prop', {'/clock': 3}, DONE_NS))
    buffer.add('/clock', b'', 0)
    assert buffer.missing() == {'prop': {'/clock': 2}, 'sci': {'(no progress report)': 1}}



def test_cdr_stamps_are_each_messages_own_byte_order_and_size():
    # Against struct per message: mixed sizes, both byte orders, an offset other than 4.
    rng = random.Random(7)
    times = [rng.randrange(0, 2 ** 31 * 10 ** 9) for _ in range(50)]
    messages = [_stamped(t, 'x' * rng.randint(0, 40), little=rng.random() < 0.7) for t in times]
    assert cdr_stamps_ns(messages).tolist() == times
    same_size = [_stamped(t, 'abc') for t in times]
    assert cdr_stamps_ns(same_size).tolist() == times
    shifted = [m[:4] + b'\x07' * 4 + m[4:] for m in same_size]
    assert cdr_stamps_ns(shifted, offset=8).tolist() == times
    assert cdr_stamps_ns([]).tolist() == []
    with pytest.raises(ValueError, match='message of 9 bytes: a stamp at byte 4 needs'):
        cdr_stamps_ns([b'\x00\x01\x00\x00' + b'\x00' * 5])


def test_a_queued_message_below_the_watermark_is_late_and_still_written():
    buffer = ReorderBuffer({'prop': ('/s',)})
    queue = buffer.queue('/s')
    buffer.report(Progress('prop', {}, 500))
    assert list(buffer.release()) == []
    queue.append(_stamped(100, 'late'))
    buffer.report(Progress('prop', {'/s': 1}, 600))
    assert [(t, ns) for t, _d, ns in buffer.release()] == [('/s', 100)]
    assert buffer.late == 1 and len(buffer) == 0 and buffer.arrived == {'/s': 1}


def test_first_and_latest_log_times_of_a_topic_come_from_its_queue_too():
    # The recorder's /clock is a queued topic: clock_ns (the latest) and the first clock
    # (where messages held until it are logged) are read from the queue on demand.
    buffer = ReorderBuffer({'prop': ('/clock',)})
    assert buffer.latest_ns('/clock') is None and buffer.first_ns('/clock') is None
    queue = buffer.queue('/clock')
    queue += [_stamped(300, ''), _stamped(200, ''), _stamped(500, '')]
    assert buffer.first_ns('/clock') == 300 and buffer.latest_ns('/clock') == 500
    assert buffer.arrived == {'/clock': 3} and len(queue) == 0
    buffer.add('/other', b'x', 900)
    assert buffer.latest_ns('/other') == 900
