"""Lambert deployment flown in the graph: the shipped deploy scenarios end to end.

Each run leases its own DDS domain (the runner) with localhost-only discovery and bounded
waits. Four graph runs: critical-deploy handing over to chao (Table 9, then keeping: one run
from the parking orbit to a kept formation), sun-synchronous-deploy in one process and with
--processes (determinism), and the undeployed sun-synchronous formation (what the deployed
companions must look like once they have joined).
"""

import math

import numpy as np
import pytest

from leo_bringup.bag import bag_info, read_ros_messages
from leo_bringup.runner import run
from leo_bringup.scenario import controller_context, load_scenario
from leo_dynamics.paper_tables import INITIALIZATION_TABLES
from leo_guidance.controllers import make_controller

pytestmark = pytest.mark.slow

#: The deployed spacecraft must sit on their designed orbits after the second burn: 10 m is
#: the requirement; the graph flies the planned arc (same integrator, same restart at the
#: burn), so the measured error is micrometres.
JOIN_TOLERANCE_M = 10.0


def _deploy_controller(name):
    scenario = load_scenario(name)
    controller = make_controller('deploy', scenario.controller_params,
                                 controller_context(scenario))
    controller.prepare()
    return scenario, controller


@pytest.fixture(scope='module')
def critical(tmp_path_factory):
    return run('critical-deploy', controller='deploy,chao', days=3.0,
               out_dir=tmp_path_factory.mktemp('critical_deploy'))


@pytest.fixture(scope='module')
def sun_sync(tmp_path_factory):
    scenario, controller = _deploy_controller('sun-synchronous-deploy')
    one = run(scenario, out_dir=tmp_path_factory.mktemp('ss_deploy'),
              controller_object=controller)
    many = run(scenario, out_dir=tmp_path_factory.mktemp('ss_deploy_proc'), processes=True)
    plain = run('sun-synchronous', controller='none', days=0.5,
                out_dir=tmp_path_factory.mktemp('ss_plain'))
    return controller, one, many, plain


def _joined(summary):
    deployment = summary['deployment']
    joins = [e['join_s'] for e in deployment['spacecraft'].values()]
    initialized = summary['formation_initialized_s']
    assert initialized == max(joins)
    for sc, entry in deployment['spacecraft'].items():
        epochs = [m['epoch_s'] for m in summary['spacecraft'][sc]['maneuvers']]
        # The two deployment burns come first; a keeping stage only after initialization.
        assert epochs[1] == entry['join_s'] and all(t > initialized for t in epochs[2:])
        assert entry['join_error_m'] < JOIN_TOLERANCE_M, sc
        # Regression bound, far inside the requirement: the graph flies the planned arc with
        # the same integrator from the same states (measured 1-5 micrometres).
        assert entry['join_error_m'] < 1e-3, sc
        # The two-body Lambert arc alone, flown under J2, misses by tens of kilometres:
        # the shooting correction is what makes the join.
        assert entry['plan']['two_body_join_error_m'] > 1e4, sc
    assert all(m['epoch_s'] > initialized
               for m in summary['spacecraft']['leo2']['maneuvers'])
    return deployment


def _deploy_dv(summary, sc):
    return sum(m['dv_m_s'] for m in summary['spacecraft'][sc]['maneuvers'][:2])


def test_critical_deployment_is_no_worse_than_table_9_and_joins(critical):
    summary = critical.summary
    assert summary['status'] == 'finished'
    table = INITIALIZATION_TABLES['critical']
    _joined(summary)
    assert summary['controller'] == 'deploy,chao'
    for sc in ('leo1', 'leo3'):
        total = _deploy_dv(summary, sc)
        # The paper's search is not described: more than 10 % above a Table 9 entry would
        # mean ours missed the optimum; lower is better, not wrong (measured 482.7 / 513.7
        # against 489.46 / 521.47 m/s).
        assert total <= 1.10 * table.dv_m_s[sc], (sc, total)
        # The plane change between the parking and the target plane is the yardstick
        # (455.6 / 487.3 m/s): a two-impulse transfer that also fixes e, omega and the
        # timing costs more than that single turn, but not twice as much.
        plan = summary['deployment']['spacecraft'][sc]['plan']
        assert plan['plane_change_m_s'] < total < 2.0 * plan['plane_change_m_s']
        assert math.isclose(plan['dv_total_m_s'], total, rel_tol=1e-9)
        burns = summary['spacecraft'][sc]['maneuvers']
        assert all(len(b['dv_rtn_m_s']) == 3 for b in burns)
        # After the hand-over chao keeps the formation: small burns, far below the
        # deployment's (Table 10 is 0.085-0.483 m/s/day).
        keeping = [b['dv_m_s'] for b in burns[2:]]
        assert keeping and max(keeping) < 1.0
    info = bag_info(critical.bag_path)
    assert info.complete and info.message_count == summary["messages"]
    assert {t.name for t in info.topics} >= {'/formation/leo1/maneuver_applied',
                                              '/formation/leo3/maneuver_applied'}


def test_sun_synchronous_deployment_is_deterministic_across_run_modes(sun_sync):
    _, one, many, _ = sun_sync
    for summary in (one.summary, many.summary):
        assert summary['status'] == 'finished'
        _joined(summary)
    for sc in ('leo1', 'leo3'):
        a = one.summary['spacecraft'][sc]['maneuvers']
        b = many.summary['spacecraft'][sc]['maneuvers']
        assert [m['epoch_s'] for m in a] == [m['epoch_s'] for m in b]
        assert [m['dv_eci_m_s'] for m in a] == [m['dv_eci_m_s'] for m in b]   # to the bit


def test_the_flown_sun_synchronous_optimum_is_a_local_minimum(sun_sync):
    # Perturbing the chosen first-burn epoch or time of flight by 1, 10 or 60 s, in either
    # coordinate or both, never lowers the force-model-corrected total (1e-6 m/s: the
    # refinement's stopping tolerance).
    controller = sun_sync[0]
    for sc, transfer in controller.transfers.items():
        search = controller.searches[sc]
        best = search.corrected_cost(transfer.first_burn_s, transfer.tof_s, transfer.family)
        for step in (1.0, 10.0, 60.0):
            for d1, d2 in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (-1, -1), (1, -1),
                           (-1, 1)):
                cost = search.corrected_cost(transfer.first_burn_s + d1 * step,
                                             transfer.tof_s + d2 * step, transfer.family)
                assert cost >= best - 1e-6, (sc, step, d1, d2)


def _angles(bag, spacecraft, after_ns):
    # /science/angles: one sensor_msgs/JointState a step naming each angle [rad] -> deg.
    out = {sc: {} for sc in spacecraft}
    for _topic, _t_ns, msg in read_ros_messages(bag, ['/science/angles']):
        stamp = msg.header.stamp.sec * 10 ** 9 + msg.header.stamp.nanosec
        if stamp > after_ns:
            named = dict(zip(msg.name, msg.position))
            for sc in out:
                out[sc][stamp] = (math.degrees(named[f'{sc}/view_zenith']),
                                  math.degrees(named[f'{sc}/view_azimuth']))
    return out


def test_after_joining_the_view_geometry_is_the_designed_formations(sun_sync):
    # Once joined, Leo1 and Leo3 fly their designed orbits: their view zenith and azimuth
    # are those of the undeployed scenario at the same instants. The join is within
    # micrometres, so 1e-6 deg (0.1 m of position at the 6000 km range) is ample.
    _, one, _, plain = sun_sync
    joined_ns = (946684800 + math.ceil(one.summary['formation_initialized_s'])) * 10 ** 9
    deployed = _angles(one.bag_path, ('leo1', 'leo3'), joined_ns)
    designed = _angles(plain.bag_path, ('leo1', 'leo3'), joined_ns)
    for sc in ('leo1', 'leo3'):
        common = sorted(set(deployed[sc]) & set(designed[sc]))
        assert len(common) > 100, sc
        got = np.array([deployed[sc][t] for t in common])
        want = np.array([designed[sc][t] for t in common])
        assert np.max(np.abs(got[:, 0] - want[:, 0])) < 1e-6, sc
        # The azimuth is measured where it is meaningful: its arc on the sky, sin(theta)
        # d(phi) (near the zenith a micrometre moves phi by far more than a microdegree).
        azimuth = (got[:, 1] - want[:, 1] + 180.0) % 360.0 - 180.0
        assert np.max(np.abs(azimuth * np.sin(np.radians(want[:, 0])))) < 1e-6, sc
