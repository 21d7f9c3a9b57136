"""``leo sim --replay BAG --nodes science[,guidance]`` (leo_bringup.replay; issue 10).

One real quarter-day run of the default scenario without burns (module fixture) is replayed
four times: science with the same settings (its /science/* messages must come back bit for
bit: same topic, log time and bytes, in the same order), science with another quadrature,
guidance with ``chao`` (open loop; the commanded burns are checked against the controller
library fed the bag's states directly, not through any node), and science on a truncated copy.
"""

import json
import math
import shutil
from collections import defaultdict

import numpy as np
import pytest

from leo_bringup.bag import BagWriter, iter_bag, read_ros_messages
from leo_bringup.cli import main
from leo_bringup.replay import Pacer, parse_nodes, parse_settings
from leo_dynamics.protocol import DONE_NS
from leo_dynamics.validation import InputError

DAYS = 0.25
CHAO = {'period_s': 3600.0}


def _rows(path, prefix):
    return [(c.topic, m.log_time, bytes(m.data)) for _s, c, m in iter_bag(path)
            if c.topic.startswith(prefix)]


def _flat(value, prefix=''):
    """A nested summary block as {dotted path: leaf}."""
    if isinstance(value, (dict, list)):
        items = value.items() if isinstance(value, dict) else enumerate(value)
        return {k: v for key, item in items for k, v in _flat(item, f'{prefix}{key}.').items()}
    return {prefix: value}


@pytest.fixture(scope='module')
def original(tmp_path_factory):
    from leo_bringup.runner import run
    out = tmp_path_factory.mktemp('replay') / 'orig'
    return run('sun-synchronous', days=DAYS, controller='none', out_dir=out)


@pytest.fixture(scope='module')
def science_replay(original):
    from leo_bringup.replay import replay
    return replay(original.bag_path, nodes=['science'],
                  out_dir=original.bag_path.parent.parent / 'science')


@pytest.fixture(scope='module')
def guidance_replay(original):
    from leo_bringup.replay import replay
    return replay(original.bag_path, nodes=['guidance'], controller='chao',
                  settings={f'controller.params.{k}': v for k, v in CHAO.items()},
                  out_dir=original.bag_path.parent.parent / 'guidance')


@pytest.mark.slow
def test_science_replay_reproduces_the_recorded_science_bit_for_bit(original, science_replay):
    before = _rows(original.bag_path, '/science/')
    after = _rows(science_replay.bag_path, '/science/')
    # Every science topic of the run, with messages on each.
    assert {t for t, _, _ in before} >= {'/science/angles', '/science/target',
                                         '/science/in_band', '/science/flux'}
    assert len(before) > 500
    assert after == before
    # The states and /clock are republished as recorded (same bytes, same log times); the
    # propagator's other topics are not.
    for prefix in ('/clock', '/formation/ref/state', '/formation/leo3/state'):
        assert _rows(science_replay.bag_path, prefix) == _rows(original.bag_path, prefix)
    assert not _rows(science_replay.bag_path, '/formation/leo1/relative')
    # The science block of the summary, recomputed from the same states, is the run's, to
    # rounding: its statistics are summed batch by batch, and the batches' bounds depend on
    # wall-clock timing (1e-12 relative is a few ulps of each sum over 361 steps).
    got, want = _flat(science_replay.summary['science']), _flat(original.summary['science'])
    assert got.keys() == want.keys()
    for key, value in want.items():
        if isinstance(value, float):
            assert got[key] == pytest.approx(value, rel=1e-12, abs=1e-15), key
        else:
            assert got[key] == value, key
    assert science_replay.summary['replay']['nodes'] == ['science']
    # The new bag says what it is, as a run's does (so it can be replayed in turn).
    from leo_bringup.replay import read_bag_metadata
    leo = read_bag_metadata(science_replay.bag_path)
    assert (leo['scenario'], float(leo['days']), leo['controller']) == \
        ('sun-synchronous', DAYS, 'none')
    assert science_replay.summary['status'] == 'finished'


@pytest.mark.slow
def test_replay_with_another_quadrature_changes_only_the_ideal_array(original, tmp_path,
                                                                     capsys):
    out = tmp_path / 'cheb'
    status = main(['sim', '--replay', str(original.bag_path.parent), '--nodes', 'science',
                   '--set', 'science.quadrature=chebyshev', '--out', str(out),
                   '--no-progress'])
    assert status == 0, capsys.readouterr().err
    # The view geometry does not depend on the quadrature: identical.
    assert _rows(out / 'run.mcap', '/science/angles') == \
        _rows(original.bag_path, '/science/angles')
    # The flux records: the reference and the formation's estimates as before, the ideal
    # array's not.
    a, b = ([dict(zip(msg.name, msg.position)) for _t, _ns, msg in
             read_ros_messages(bag, ['/science/flux'])]
            for bag in (original.bag_path, out / 'run.mcap'))
    assert len(a) == len(b) > 0
    same = ('ocean/reference_w_m2', 'ocean/formation_w_m2', 'ocean/formation_error',
            'ocean/placement_error')
    assert [[r[k] for k in same] for r in a] == [[r[k] for k in same] for r in b]
    assert any(x['ocean/ideal_w_m2'] != y['ocean/ideal_w_m2'] for x, y in zip(a, b))
    assert any(x['ocean/ideal_error'] != y['ocean/ideal_error'] for x, y in zip(a, b))
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['replay']['settings'] == {'science.quadrature': 'chebyshev'}
    # Replayed in turn, the replay keeps its settings (from its bag's metadata record).
    status = main(['sim', '--replay', str(out / 'run.mcap'), '--out', str(tmp_path / 'again'),
                   '--no-progress'])
    assert status == 0, capsys.readouterr().err
    assert _rows(tmp_path / 'again' / 'run.mcap', '/science/') == _rows(out / 'run.mcap',
                                                                       '/science/')


def _controller_burns(bag_path, scenario):
    """The burns ``chao`` plans when fed the bag's states directly (no node)."""
    from leo_bringup.scenario import controller_context
    from leo_dynamics.timescales import EpochClock
    from leo_guidance.controllers import make_controller
    clock = EpochClock(scenario.epoch)
    controller = make_controller('chao', CHAO, controller_context(scenario))
    if callable(getattr(controller, 'prepare', None)):
        controller.prepare()
    samples = defaultdict(dict)
    for topic, ns, msg in read_ros_messages(bag_path, [f'/formation/{sc}/state'
                                                       for sc in scenario.names]):
        p, v = msg.pose.pose.position, msg.twist.twist.linear
        samples[ns][topic.split('/')[2]] = np.array([p.x, p.y, p.z, v.x, v.y, v.z])
    burns = []
    for ns in sorted(samples):
        t = clock.t_from_unix_ns(ns)
        plan = controller.plan(t, samples[ns], min(t + scenario.output_step_s,
                                                   scenario.duration_s))
        burns += [(m.sc, m.epoch_s, m.frame, tuple(m.dv), t) for m in plan.maneuvers]
        if plan.horizon_s == math.inf:
            break
    return burns


@pytest.mark.slow
def test_guidance_replay_commands_what_the_controller_plans_on_the_states(original,
                                                                          guidance_replay):
    from leo_bringup.runner import as_scenario
    scenario = as_scenario('sun-synchronous').with_overrides(days=DAYS, controller='chao')
    expected = _controller_burns(original.bag_path, scenario)
    assert len(expected) >= 3          # each companion at least once in a quarter day
    got = [(b['sc'], b['epoch_s'], b['frame'], tuple(b['dv_m_s']), b['commanded_at_s'])
           for b in guidance_replay.summary['replay']['commanded']]
    assert len(got) == len(expected)
    for g, e in zip(sorted(got), sorted(expected)):
        assert g[0] == e[0] and g[2] == e[2]
        # Epochs travel as integer nanoseconds of ROS time: within 1 ns.
        assert g[1] == pytest.approx(e[1], abs=1e-9)
        assert g[3] == e[3]               # float64 through CDR: exact
        assert g[4] == pytest.approx(e[4], abs=1e-9)   # logged at the commanding sample
    # Open loop: nothing flown, the recorded states are what was replayed.
    assert _rows(guidance_replay.bag_path, '/formation/leo1/state') == \
        _rows(original.bag_path, '/formation/leo1/state')
    assert not _rows(guidance_replay.bag_path, '/formation/leo1/maneuver_applied')
    assert guidance_replay.summary['controller'] == 'chao'
    assert all(entry['burns'] == 0 for entry in guidance_replay.summary['spacecraft'].values())


@pytest.mark.slow
def test_a_kept_run_replayed_through_its_own_controller_commands_the_same_burns(
        tmp_path_factory):
    # Closed loop the controller saw these very states, so open loop on the bag it must
    # command the same burns, logged at the same samples, with the same declarations; and
    # the science of a run with burns (extra /clock messages at the burn epochs) is the
    # same too.
    from leo_bringup.replay import replay
    from leo_bringup.runner import run
    base = tmp_path_factory.mktemp('kept')
    kept = run('sun-synchronous', days=DAYS, controller='chao', out_dir=base / 'orig')
    again = replay(kept.bag_path, nodes=['science', 'guidance'], out_dir=base / 'again')
    assert kept.summary['spacecraft']['leo1']['burns'] > 0
    topics = [f'/formation/{sc}/maneuver' for sc in ('leo1', 'leo2', 'leo3')] + \
        ['/guidance/chao/horizon']
    for topic in topics:
        want = [r for r in _rows(kept.bag_path, topic) if r[0] == topic]
        assert want and [r for r in _rows(again.bag_path, topic) if r[0] == topic] == want
    assert _rows(again.bag_path, '/science/') == _rows(kept.bag_path, '/science/')
    # Its spacecraft block is the flown burns of the source run (less each burn's RTN
    # components: the state at the burn epoch that gives them is not in the bag).
    def flown(summary):
        return {sc: {**entry, 'maneuvers': [{k: v for k, v in m.items() if k != 'dv_rtn_m_s'}
                                            for m in entry['maneuvers']]}
                for sc, entry in summary['spacecraft'].items()}
    assert flown(again.summary) == flown(kept.summary)
    assert len(again.summary['replay']['commanded']) == \
        sum(e['burns'] for e in kept.summary['spacecraft'].values())


@pytest.mark.slow
def test_damaged_bag_replays_up_to_the_damage(original, tmp_path, capsys):
    src = tmp_path / 'damaged'
    src.mkdir()
    data = original.bag_path.read_bytes()
    (src / 'run.mcap').write_bytes(data[:len(data) * 4 // 10])
    shutil.copy(original.summary_path, src / 'summary.json')
    out = tmp_path / 'out'
    status = main(['sim', '--replay', str(src / 'run.mcap'), '--out', str(out),
                   '--no-progress'])
    err = capsys.readouterr().err
    assert status == 0, err
    assert 'warning' in err and 'damage' in err
    got = _rows(out / 'run.mcap', '/science/')
    full = _rows(original.bag_path, '/science/')
    assert 0 < len(got) < len(full)
    # What it could replay is the run's science up to there, bit for bit.
    assert got == [r for r in full if r[1] <= got[-1][1]]


# --- errors, no graph -----------------------------------------------------------------------

def _one_line_exit_2(capsys, argv, fragment):
    status = main(['sim', *argv, '--no-progress'])
    err = capsys.readouterr().err
    assert status == 2, err
    assert err.count('\n') == 1 and fragment in err, err


def test_missing_and_non_mcap_bags(tmp_path, capsys):
    _one_line_exit_2(capsys, ['--replay', str(tmp_path / 'none.mcap')], 'no such file')
    junk = tmp_path / 'junk.mcap'
    junk.write_text('not a bag')
    _one_line_exit_2(capsys, ['--replay', str(junk)], 'is not an MCAP file')


def test_bag_without_states(tmp_path, capsys):
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    bag = tmp_path / 'clock_only.mcap'
    writer = BagWriter(bag)
    writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    writer.write('/clock', serialize_message(Clock()), 0)
    writer.close()
    _one_line_exit_2(capsys, ['--replay', str(bag), '--scenario', 'sun-synchronous'],
                     'has no states on /formation/ref/state')


@pytest.mark.parametrize('argv, fragment', [
    (['--nodes', 'science'], '--nodes: applies only with --replay'),
    (['--set', 'science.quadrature=chebyshev'], '--set: applies only with --replay'),
    (['--replay', 'x.mcap', '--processes'], '--processes: not supported with --replay'),
    (['--replay', 'x.mcap', '--nodes', 'propagator'], "--nodes: unknown node 'propagator'"),
    (['--replay', 'x.mcap', '--set', 'force_model.earth=wgs84'], '--set: got'),
    (['--replay', 'x.mcap', '--days', '1'], '--days: not used with --replay'),
])
def test_options_that_do_not_go_with_a_replay(capsys, argv, fragment):
    _one_line_exit_2(capsys, argv, fragment)


def test_parse_nodes_and_settings():
    assert parse_nodes('science, guidance,science') == ('science', 'guidance')
    for bad in ('', 'recorder'):
        with pytest.raises(InputError):
            parse_nodes(bad)
    assert parse_settings(['science.latitude_band_deg=30', 'science.quadrature=chebyshev']) == \
        {'science.latitude_band_deg': 30, 'science.quadrature': 'chebyshev'}
    for bad in ('science.quadrature', '=1', 'science.=1', 'output.dir=x'):
        with pytest.raises(InputError):
            parse_settings([bad])


def test_pacer_follows_the_slowest_follower():
    pacer = Pacer(['science', 'recorder'], start_ns=1000, lead_ns=100)
    assert pacer.allows(1100) and not pacer.allows(1101)     # nobody has reported yet
    pacer.report('science', 5000)
    assert not pacer.allows(1101) and pacer.slowest() == 'recorder'
    pacer.report('recorder', 2000)
    assert pacer.allows(2100) and not pacer.allows(2101)
    pacer.report('recorder', 1500)                           # reports never go back
    assert pacer.allows(2100)
    pacer.report('recorder', DONE_NS)
    assert pacer.allows(5100) and not pacer.allows(5101)
    pacer.report('stranger', 0)                              # not a follower: ignored
    assert pacer.allows(5100)


def test_the_bags_scenario_from_its_metadata_then_its_summary_then_the_fallback(tmp_path):
    from leo_bringup.replay import bag_scenario

    def bag(path, metadata=None):
        path.parent.mkdir(parents=True, exist_ok=True)
        writer = BagWriter(path)
        if metadata:
            writer.set_metadata('leo', metadata)
        writer.close()
        return path

    tagged = bag(tmp_path / 'a' / 'run.mcap', {'scenario': 'critical', 'days': '0.5',
                                               'controller': 'none'})
    (tmp_path / 'a' / 'summary.json').write_text(json.dumps({'scenario': 'sun-synchronous'}))
    s = bag_scenario(tagged, None)
    assert (s.name, s.duration_days, s.controller) == ('critical', 0.5, 'none')
    plain = bag(tmp_path / 'b' / 'run.mcap')
    (tmp_path / 'b' / 'summary.json').write_text(json.dumps(
        {'scenario': 'critical', 'days': 2, 'controller': 'chao'}))
    s = bag_scenario(plain, 'sun-synchronous')
    assert (s.name, s.duration_days, s.controller) == ('critical', 2.0, 'chao')
    alone = bag(tmp_path / 'c' / 'run.mcap')
    assert bag_scenario(alone, 'critical').name == 'critical'
    with pytest.raises(InputError, match='give --scenario'):
        bag_scenario(alone, None)
