"""summary.json's ``geometry`` block and view-zenith spread, read back from the bag.

The design's sizes are checked against ``leo design``'s own inputs; a real run's block
against :mod:`leo_dynamics.formation_metrics` applied to the library's propagation of the same
scenario (the bag's states are bit-identical to it, so the numbers must be equal), and the
bag-based in-band samples against the science node's own statistics. The run's block is the
bag follower's (leo_bringup.bag_follower), so this also checks it against the library.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from leo_dynamics.formation_metrics import formation_geometry
from leo_dynamics.propagation import propagate
from leo_bringup.bag import read_ros_messages
from leo_bringup.bag_follower import BagFollower
from leo_bringup.runner import run
from leo_bringup.scenario import load_scenario
from leo_bringup.summary import RunSeries, geometry_block, read_run_series

ROOT = Path(__file__).resolve().parents[1]


def test_design_sizes_of_the_shipped_scenario_are_leo_designs_inputs():
    cli = subprocess.run([sys.executable, '-m', 'leo_bringup.cli', 'design', '--scenario',
                          'sun-synchronous', '--paper', '--json'], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert cli.returncode == 0, cli.stderr
    design = json.loads(cli.stdout)['spacecraft']
    scenario = load_scenario('sun-synchronous')
    designed = scenario.designed_states0
    # Two samples of the designed states themselves: the formation exactly as designed.
    series = RunSeries(names=scenario.names, t_s=np.array([0.0, 60.0]),
                       states=np.stack([designed, designed]), angles={})
    block = geometry_block(series, scenario)
    assert block['reference'] == 'ref' and set(block['spacecraft']) == set(design)
    for sc, inputs in design.items():
        got = block['spacecraft'][sc]
        # 0.002 deg: the scenario's osculating states come from orbit-averaged mean elements,
        # Brouwer's differ from those by O(J2 e).
        assert got['alpha_y']['design_deg'] == pytest.approx(inputs['alpha_y_deg'], abs=2e-3)
        assert got['alpha_z']['design_deg'] == pytest.approx(inputs['alpha_z_deg'], abs=2e-3)
        assert got['alpha_y']['error_max_deg'] == 0.0 and got['argp']['error_max_deg'] == 0.0
        assert got['centre']['drift_km_per_day'] is None      # shorter than an orbit


@pytest.mark.slow
def test_a_runs_geometry_block_is_the_library_on_the_same_states(tmp_path, monkeypatch):
    scenario = load_scenario('sun-synchronous')
    answers, errors = [], []
    analysis = BagFollower.analysis

    def spy(self, *args, **kwargs):
        answers.append(analysis(self, *args, **kwargs))
        errors.append(self.error)
        return answers[-1]

    monkeypatch.setattr(BagFollower, 'analysis', spy)
    # (helpers=True: a run this short does not start them by default)
    result = run(scenario, days=0.25, out_dir=tmp_path, controller='none', helpers=True)
    # The block below is the bag follower's, computed while the run wrote the bag.
    assert len(answers) == 1 and answers[0] is not None, errors
    summary = json.loads(result.summary_path.read_text())
    block = summary['geometry']
    t = np.arange(0.0, 0.25 * 86400.0 + 1, 60.0)
    traj = propagate(scenario.states0, t, scenario.force_model.config())
    designed = scenario.designed_states0
    expected = formation_geometry(t, traj[:, 0], {sc: traj[:, k] for k, sc in
                                                  enumerate(scenario.names) if k},
                                  designed[0], {sc: designed[k] for k, sc in
                                                enumerate(scenario.names) if k})
    assert block['samples'] == t.size and block['sample_step_s'] == 60.0
    assert json.loads(json.dumps(expected)) == block['spacecraft']
    # The in-place CDR reader gives what a full decode gives.
    series = read_run_series(result.bag_path, scenario)
    decoded = {sc: [] for sc in scenario.names}
    for topic, _t, msg in read_ros_messages(result.bag_path,
                                            [f'/formation/{sc}/state' for sc in scenario.names]):
        p, v = msg.pose.pose.position, msg.twist.twist.linear
        decoded[topic.split('/')[2]].append([p.x, p.y, p.z, v.x, v.y, v.z])
    for k, sc in enumerate(scenario.names):
        assert np.array_equal(series.states[:, k], np.array(decoded[sc])), sc
    # The in-band view zeniths rebuilt from the bag (flags carried forward) are the samples
    # the science node counted: same count, same mean; the spread is theirs.
    for sc in scenario.maneuverable:
        science = summary['science'][sc]
        _t, theta, in_band = series.angles[sc]
        assert science['theta_in_band_samples_in_bag'] == science['samples_in_band'] > 0
        assert np.mean(theta[in_band]) == pytest.approx(science['theta_in_band_mean_deg'],
                                                        rel=1e-12)
        assert science['theta_in_band_std_deg'] == pytest.approx(np.std(theta[in_band]))
        assert 0.0 < science['theta_in_band_std_deg'] < 5.0
