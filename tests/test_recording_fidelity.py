"""Issue 10: every recorded message is logged at the sim time its content refers to, in a
fixed order, so that two runs of one scenario give the same bag, in one process or with
``--processes``.

The sim time of each message is worked out here from its decoded content
(``tests/_bag_times.py``: the header stamp, /clock's value, a commanded burn's declaring
sample read from the horizon key/values), not from the recorder's own byte parsing. One run
of each kind (0.25 day of the default scenario, controller chao: burns, declarations,
science) serves every test of the module.
"""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from _bag_times import expected_times, file_order  # noqa: E402

from leo_bringup.runner import run  # noqa: E402

DAYS = 0.25
pytestmark = pytest.mark.slow


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('fidelity')
    out = {}
    # 'again' with the helper processes (the bag follower, the science worker), which a run
    # this short does not start by default: the same bag bytes with or without them.
    for name, processes, helpers in (('one', False, False), ('again', False, True),
                                     ('processes', True, None)):
        result = run('sun-synchronous', days=DAYS, out_dir=root / name, processes=processes,
                     helpers=helpers)
        assert result.summary['status'] == 'finished'
        out[name] = result.bag_path
    return out


@pytest.mark.parametrize('name', ['one', 'processes'])
def test_every_message_is_logged_at_its_sim_time(bags, name):
    messages = file_order(bags[name])
    topics = {m[0] for m in messages}
    # The run has every kind of topic whose rule differs: clock, stamped data, commanded
    # burns, declarations, statuses, science.
    assert {'/clock', '/formation/leo1/state', '/formation/leo1/maneuver',
            '/guidance/chao/horizon', '/propagator/status', '/science/angles'} <= topics
    wrong = [(m[0], m[1], want) for m, want in zip(messages, expected_times(messages))
             if m[1] != want]
    assert wrong == []
    assert all(m[2] == m[1] for m in messages)          # publish time = log time


@pytest.mark.parametrize('name', ['one', 'processes'])
def test_the_file_order_is_log_time_then_topic(bags, name):
    messages = file_order(bags[name])
    keys = [(m[1], m[0]) for m in messages]
    assert keys == sorted(keys)
    # Within a topic, publish order: the state stamps never go back.
    stamps = [m[1] for m in messages if m[0] == '/formation/leo1/state']
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    assert len(stamps) == int(DAYS * 1440) + 1


def _sequence(path):
    return [(topic, log, data) for topic, log, _pub, data, _schema in file_order(path)]


def test_two_runs_in_one_process_give_the_same_bag_bytes(bags):
    # (the second with its helper processes: the science computed in a worker process)
    assert _sequence(bags['one']) == _sequence(bags['again'])
    assert bags['one'].read_bytes() == bags['again'].read_bytes()


def test_the_reorder_buffer_stays_within_the_propagators_lead(bags):
    # With --processes the propagator may run max_lead_steps samples ahead of its slowest
    # follower (flow control), plus one batch of its own and one of the science node: the
    # recorder buffers at most that many samples' messages (21 a sample here). This run is
    # shorter than that (the 30-day bound is tests/test_graph.py's); here: nothing late,
    # nothing missing. Without the lead a 30-day run buffered 197,427 of 608,709 messages.
    import json
    from leo_dynamics.nodes.propagator import DEFAULT_BATCH_STEPS, DEFAULT_MAX_LEAD_STEPS
    from leo_science.nodes.science import PARAMETERS as SCIENCE_PARAMETERS
    stats = json.loads((bags['processes'].parent / '.graph' / 'recorder.json').read_text())
    per_sample = 21
    assert stats['complete'] and stats['late'] == 0 and stats['missing'] == {}
    assert stats['buffer_peak'] <= per_sample * (
        DEFAULT_MAX_LEAD_STEPS + DEFAULT_BATCH_STEPS
        + SCIENCE_PARAMETERS.defaults()['batch_steps'])


def test_a_processes_run_gives_the_same_messages_as_one_process(bags):
    # Same inputs, so the same (topic, log time, bytes) sequence: nothing lost, nothing
    # reordered, though every message crossed processes. (The files are the same bytes too
    # today; the README says what may differ.)
    assert _sequence(bags['processes']) == _sequence(bags['one'])


def test_a_rejected_burn_is_logged_at_the_sample_that_commanded_it(tmp_path):
    # The controller plans at every sample and commits 600 s ahead, so the propagator runs
    # ahead of it; at t = 120 s it commands a burn above the limit for t = 900 s (after
    # every horizon declared before). The propagator refuses it; the refusal is logged at
    # 120 s, like the commanded burn itself, whatever the propagator's own time was then.
    from leo_dynamics.maneuvers import Maneuver
    from leo_guidance.controllers import ControllerBase, Plan
    from leo_bringup.scenario import controller_context, load_scenario

    class Greedy(ControllerBase):
        name = 'greedy'

        def plan(self, t_s, states, next_t_s):
            burns = (Maneuver('leo1', 900.0, (0.0, 80.0, 0.0), 'leo1/rtn'),) \
                if t_s == 120.0 else ()
            return Plan(burns, next_t_s + 600.0)

    scenario = load_scenario('sun-synchronous')
    result = run(scenario, days=0.02, out_dir=tmp_path, science=False,
                 controller_object=Greedy({}, controller_context(scenario)))
    (rejection,) = result.summary['rejections']
    assert 'above the limit' in rejection['reason']
    messages = file_order(result.bag_path)
    epoch_ns = 946684800 * 10 ** 9
    logged = {m[0]: m[1] for m in messages if m[0].startswith('/formation/leo1/maneuver')}
    assert logged == {'/formation/leo1/maneuver': epoch_ns + 120 * 10 ** 9,
                      '/formation/leo1/maneuver_rejected': epoch_ns + 120 * 10 ** 9}
    assert [m[1] for m in messages] == sorted(m[1] for m in messages)
