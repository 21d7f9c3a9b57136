"""leo_science.markers.Trails, fed a batch at a time (extend, then the window at each of the
batch's stamps) or a sample at a time, against the sample-by-sample sliding window written out
here (a deque dropping from the front while the newest stamp minus the oldest exceeds
trail_s): the same samples, the same bits, for any batch cuts."""

import math
from collections import deque

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from leo_science.markers import DecimatedTrails, Trails


def _reference_windows(t, p, trail_s):
    """The window after each sample, by the deque definition."""
    window, out = deque(), []
    for t_k, p_k in zip(t, p):
        window.append((float(t_k), p_k))
        while window and window[-1][0] - window[0][0] > trail_s:
            window.popleft()
        out.append(np.array([q for _t, q in window]))
    return out


@settings(max_examples=60, deadline=None)
@given(steps=st.lists(st.one_of(st.floats(0.01, 200.0), st.sampled_from([30.0, 60.0])),
                      min_size=1, max_size=120),
       # multiples of the whole steps too: windows whose oldest sample is exactly trail_s old
       trail_s=st.one_of(st.just(math.inf), st.floats(0.0, 2000.0),
                         st.sampled_from([0.0, 60.0, 300.0, 600.0])),
       cuts=st.lists(st.integers(1, 40), min_size=1, max_size=10),
       seed=st.integers(0, 2 ** 31))
def test_batched_windows_equal_the_sample_by_sample_window(steps, trail_s, cuts, seed):
    t = 1.0e5 + np.cumsum(steps)              # strictly increasing stamps [s]
    p = np.random.default_rng(seed).normal(scale=5e3, size=(len(t), 3))
    expected = _reference_windows(t, p, trail_s)
    batched, one_by_one = Trails(trail_s), Trails(trail_s)
    k, cut = 0, 0
    while k < len(t):
        n = cuts[cut % len(cuts)]
        cut += 1
        batch = slice(k, min(len(t), k + n))
        batched.extend('leo1', t[batch], p[batch])
        for j in range(batch.start, batch.stop):
            got = batched.at(t[j]).points('leo1')
            assert got.tobytes() == expected[j].tobytes(), (j, trail_s)
            one_by_one.add('leo1', t[j], p[j])
            assert one_by_one.points('leo1').tobytes() == expected[j].tobytes()
            decimated = DecimatedTrails(batched.at(t[j]), 7).points('leo1')
            assert decimated.tobytes() == expected[j][::-1][::max(
                1, -(-len(expected[j]) // 7))][::-1].tobytes()
        k = batch.stop
    assert batched.points('leo1').tobytes() == expected[-1].tobytes()
    assert batched.at(t[-1]).points('leo2').shape == (0, 3)


def test_a_long_run_added_one_sample_at_a_time_keeps_only_its_window():
    """A day of minute samples with a 100-minute trail: each window is the last 101 samples
    (t_k - t_j <= 6000 s), and the buffer does not grow with the run."""
    trails = Trails(6000.0)
    for k in range(1440):
        trails.add('leo1', 60.0 * k, (float(k), 0.0, 0.0))
        assert trails.points('leo1')[0, 0] == max(0, k - 100)
    t_buffer = trails._buffers['leo1'][0]
    assert len(t_buffer) <= 512
