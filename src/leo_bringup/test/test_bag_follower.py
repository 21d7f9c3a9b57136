"""The bag followers (leo_bringup.bag_follower): a child process, or a thread, that analyses a
bag while it is written must give exactly the analysis of the finished bag, read after the fact
(leo_bringup.summary.series_analysis of read_run_series), and no analysis at all when the
bag ends without its data end.

The bag holds the library's propagation of the shipped scenario (3.5 days a minute apart: the
kept samples of each spacecraft fill one mean-element block of 4096 and part of a second), in
small chunks, and is copied into the followed file in pieces that cut records apart, as a
reader of a file being written sees it.
"""

import threading
import time

import numpy as np
import pytest

from leo_bringup.bag import BagWriter, QosSpec
from leo_bringup.bag_follower import BagFollower, ThreadFollower
from leo_bringup.scenario import load_scenario
from leo_bringup.summary import MEAN_BLOCK_SAMPLES, read_run_series, series_analysis
from leo_dynamics.nodes.propagator import _OdometryCdr
from leo_dynamics.propagation import propagate
from leo_dynamics.timescales import EpochClock

DAYS = 3.5
#: Bytes per write into the followed file: not a multiple of any record's size.
PIECE = 7919


@pytest.fixture(scope='module')
def run_bag(tmp_path_factory):
    """(scenario, path of a finished bag of its states)."""
    scenario = load_scenario('sun-synchronous').with_overrides(days=DAYS, controller='none')
    t = np.arange(0.0, DAYS * 86400.0 + 1.0, scenario.output_step_s)
    assert t.size > MEAN_BLOCK_SAMPLES          # two blocks of mean elements
    states = propagate(scenario.states0, t, scenario.force_model.config())
    epoch_ns = EpochClock(scenario.epoch).epoch_unix_ns
    path = tmp_path_factory.mktemp('follower') / 'run.mcap'
    writer = BagWriter(path, chunk_size=64 * 1024)
    cdr = {}
    for sc in scenario.names:
        writer.add_topic(f'/formation/{sc}/state', 'nav_msgs/msg/Odometry', [QosSpec()])
        cdr[sc] = _OdometryCdr('eci', sc)
    for k, t_s in enumerate(t):
        ns = epoch_ns + int(round(t_s * 1e9))
        for j, sc in enumerate(scenario.names):
            writer.write(f'/formation/{sc}/state',
                         bytes(cdr[sc].fill(ns // 1_000_000_000, ns % 1_000_000_000,
                                            tuple(states[k, j]))), ns)
    writer.close()
    return scenario, path


def _copy_slowly(source, target, upto: int | None = None) -> threading.Thread:
    """Copy ``source`` into ``target`` :data:`PIECE` bytes at a time (``upto`` bytes)."""
    data = source.read_bytes()[:upto]

    def write():
        with open(target, 'ab', buffering=0) as f:
            for start in range(0, len(data), PIECE):
                f.write(data[start:start + PIECE])
                time.sleep(0.001)

    thread = threading.Thread(target=write)
    thread.start()
    return thread


FOLLOWERS = pytest.mark.parametrize('follower_class', [BagFollower, ThreadFollower],
                                    ids=['child process', 'thread'])


@FOLLOWERS
def test_a_followed_bag_gives_the_finished_bags_analysis_bit_for_bit(run_bag, tmp_path,
                                                                    follower_class):
    scenario, path = run_bag
    followed = tmp_path / 'run.mcap.tmp'
    # (Not there yet: another process's writer may start after the follower.)
    follower = follower_class(followed, scenario)
    _copy_slowly(path, followed).join()
    try:
        got = follower.analysis(followed, timeout_s=60)
    finally:
        follower.close()
    assert follower.error is None and got is not None
    expected = series_analysis(lambda: read_run_series(path, scenario), scenario)
    assert 'error' not in expected['geometry']
    assert got == expected
    block = got['geometry']['spacecraft']['leo1']
    assert got['geometry']['samples'] == int(DAYS * 1440) + 1
    assert 0.0 < abs(block['alpha_y']['error_max_deg']) < 1e-3


@FOLLOWERS
def test_a_bag_without_its_data_end_gives_no_analysis(run_bag, tmp_path, follower_class):
    scenario, path = run_bag
    followed = tmp_path / 'run.mcap.tmp'
    followed.touch()
    follower = follower_class(followed, scenario)
    # The file stops short, as after a failed write: the run then analyses the bag itself.
    _copy_slowly(path, followed, upto=path.stat().st_size * 3 // 5).join()
    try:
        assert follower.analysis(followed, timeout_s=60) is None
    finally:
        follower.close()
    assert 'without its data end' in follower.error


@FOLLOWERS
def test_a_bag_renamed_before_the_follower_opened_it_is_read_under_its_new_name(
        run_bag, tmp_path, follower_class):
    # A short run can end, and rename run.mcap.tmp to run.mcap, before a child that is
    # still importing has opened the file: 'done' names the new path.
    scenario, path = run_bag
    final = tmp_path / 'run.mcap'
    final.write_bytes(path.read_bytes())
    follower = follower_class(tmp_path / 'run.mcap.tmp', scenario)
    try:
        got = follower.analysis(final, timeout_s=60)
    finally:
        follower.close()
    assert got == series_analysis(lambda: read_run_series(path, scenario), scenario), \
        follower.error


def test_the_child_leaves_when_its_parent_has_gone(run_bag, tmp_path):
    scenario, _path = run_bag
    followed = tmp_path / 'run.mcap.tmp'
    followed.touch()
    follower = BagFollower(followed, scenario)
    # The end of its stdin without 'done' (the parent killed): it exits by itself.
    follower._proc.stdin.close()
    assert follower._proc.wait(timeout=30) == 0
    follower.close()


def _lowered_niceness(follower_class, run_bag, tmp_path) -> tuple[int, int, int]:
    """(the caller's niceness, the follower's once lowered or after 30 s, the caller's then):
    the child process's (BagFollower) or the thread's (ThreadFollower)."""
    import os
    import time
    scenario, _path = run_bag
    followed = tmp_path / 'run.mcap.tmp'
    followed.touch()
    mine = os.getpriority(os.PRIO_PROCESS, 0)
    follower = follower_class(followed, scenario)
    try:
        who = (follower._proc.pid if follower_class is BagFollower
               else follower._thread.native_id)
        deadline = time.monotonic() + 30
        while os.getpriority(os.PRIO_PROCESS, who) == mine and time.monotonic() < deadline:
            time.sleep(0.02)
        return mine, os.getpriority(os.PRIO_PROCESS, who), os.getpriority(os.PRIO_PROCESS, 0)
    finally:
        follower.close()


@FOLLOWERS
def test_the_follower_runs_at_a_lower_cpu_priority_than_the_run(run_bag, tmp_path,
                                                                 follower_class):
    """The follower lowers its own priority (the child process's, or with --processes its
    thread's) by HELPER_NICENESS, capped at 19, as it starts, so that the graph goes first on
    a contended core; the run's own thread keeps its priority."""
    from leo_dynamics.helper_priority import HELPER_NICENESS
    mine, follower, mine_after = _lowered_niceness(follower_class, run_bag, tmp_path)
    assert follower == min(19, mine + HELPER_NICENESS)
    assert mine_after == mine


def test_helpers_are_on_for_long_runs_unless_turned_off_or_on_one_core(monkeypatch, tmp_path):
    from leo_bringup import runner
    monkeypatch.setattr(runner.os, 'cpu_count', lambda: 2)
    monkeypatch.delenv(runner.HELPERS_VARIABLE, raising=False)
    assert runner.use_helpers() and not runner.use_helpers(False)
    # Short runs in one process: starting them would cost more than they save.
    assert runner.use_helpers(None, runner.HELPERS_MIN_DAYS)
    assert not runner.use_helpers(None, 1.0) and runner.use_helpers(True, 1.0)
    monkeypatch.setenv(runner.HELPERS_VARIABLE, '0')
    assert not runner.use_helpers() and runner.use_helpers(True)
    monkeypatch.delenv(runner.HELPERS_VARIABLE)
    monkeypatch.setattr(runner.os, 'cpu_count', lambda: 1)
    assert not runner.use_helpers()
    for follower_class in (BagFollower, ThreadFollower):
        assert follower_class.start(tmp_path / 'run.mcap.tmp', object(), follow=False) is None
