"""``leo design`` through the CLI: the DESIGN.md contract, the paper's tables beside ours,
the solved (non-paper) mode, HCW, scenario files, and one-line errors with exit 2."""

import json
import math
from pathlib import Path

import pytest
import yaml

from leo_bringup.commands.design import scenario_document, design_answer

REPO = Path(__file__).resolve().parents[3]
SC_KEYS = {'alpha_y_deg', 'alpha_z_deg', 'a_km', 'e', 'i_deg', 'raan_deg', 'argp_deg',
           'true_anomaly_deg', 'arg_latitude_deg'}


# The tolerances for --paper against Tables 4 and 8 ("table rounding"): a 10 m
# (Table 8 prints 7600 km: 0.5 km), e 5e-4, i 0.005 deg, Omega and omega 0.01 deg, nu and u
# 0.1 deg. The library test explains each; here the CLI must carry the same numbers.
TOLERANCE = {'a_km': 0.010, 'e': 5e-4, 'i_deg': 0.005, 'raan_deg': 0.01, 'argp_deg': 0.01,
             'true_anomaly_deg': 0.1, 'arg_latitude_deg': 0.1}


@pytest.mark.parametrize('scenario, table', [('sun-synchronous', 4), ('critical', 8)])
def test_paper_json_contract_and_table_differences(run_cli, scenario, table):
    status, out, err = run_cli(['design', '--scenario', scenario, '--paper', '--json'])
    assert status == 0, err
    answer = json.loads(out)
    assert set(answer['spacecraft']) == {'leo1', 'leo2', 'leo3'}
    assert (answer['frame'], answer['time_scale']) == ('TOD', 'UTC')   # issue 13
    for entry in answer['spacecraft'].values():
        assert SC_KEYS <= set(entry)
    assert answer['reference']['arg_latitude_deg'] == pytest.approx(90.0)
    assert answer['paper']['table'] == table
    for name in ('leo1', 'leo2', 'leo3'):
        for key, tol in TOLERANCE.items():
            if key == 'a_km' and table == 8:
                tol = 0.5
            assert abs(answer['difference'][name][key]) <= tol, (name, key)
    if table == 8:
        assert any('Table 8 prints a = 7600 km' in note for note in answer['notes'])


def test_paper_text_table_shows_paper_values_and_differences(run_cli):
    status, out, _ = run_cli(['design', '--scenario', 'sun-synchronous',
                                                   '--paper'])
    assert status == 0
    assert 'Table 4' in out and 'diff' in out
    assert '180.950' in out and '284.390' in out   # printed omega, Omega of Leo1
    omega_row = next(line for line in out.splitlines() if line.strip().startswith('omega'))
    assert 'undef.' in omega_row


def test_solved_mode_says_how_it_differs_from_the_paper(run_cli):
    status, out, _ = run_cli(['design', '--json'])
    assert status == 0
    answer = json.loads(out)
    assert answer['mode'] == 'solved'
    assert answer['reference']['i_deg'] == pytest.approx(100.526, abs=5e-4)
    # True noon node: the apparent Sun's RA at the epoch (280.73 deg; the paper's 278.85).
    assert answer['reference']['raan_deg'] == pytest.approx(answer['reference']['sun_ra_deg'])
    assert answer['difference']['ref']['raan_deg'] == pytest.approx(1.876, abs=0.002)
    notes = ' '.join(answer['notes'])
    assert '100.5262' in notes and '100.51' in notes and '278.85' in notes
    assert answer['initial_elements'] == 'converted' and 'osculating' in answer
    assert answer['turnaround'] == 'eq30' and answer['matching'] == 'exact'


def test_list_of_requests_and_keys_override_the_command_line(run_cli):
    requests = [{'solution': 'A'}, {'scenario': 'critical', 'alpha_y_deg': [3.0],
                                    'alpha_z_deg': [3.5]}]
    status, out, err = run_cli(['design', '--paper', '--json'],
                               json.dumps(requests))
    assert status == 0, err
    answers = json.loads(out)
    assert [a['solution'] for a in answers] == ['A', 'C']
    assert 'paper' not in answers[0]                 # solution A has no printed table
    assert answers[1]['scenario'] == 'critical' and set(answers[1]['spacecraft']) == {'leo1'}
    assert answers[1]['spacecraft']['leo1']['e'] == pytest.approx(math.radians(3.0) / 2)
    # A turns around near nu = 90 deg, so at the common epoch omega is ~0 deg, not ~180.
    assert abs(((answers[0]['spacecraft']['leo1']['argp_deg'] + 180) % 360) - 180) < 5.0


def test_general_reference_and_solution_from_options(run_cli):
    status, out, err = run_cli([
        'design', '--json', '--a-km', '7000', '--i-deg', '45', '--raan-deg', '10',
        '--solution', 'D', '--alpha-y', '2,4', '--alpha-z', '2.5,4.5', '--matching',
        'closed-form', '--turnaround', 'exact-270'])
    assert status == 0, err
    answer = json.loads(out)
    assert answer['reference']['a_km'] == pytest.approx(7000.0)
    assert answer['reference']['i_deg'] == pytest.approx(45.0)
    assert set(answer['spacecraft']) == {'leo1', 'leo2'}
    leo2 = answer['spacecraft']['leo2']
    assert leo2['alpha_z_deg'] == pytest.approx(4.5)
    assert leo2['turnaround_true_anomaly_deg'] == pytest.approx(270.0)
    assert leo2['delta_raan_deg'] < 0.0          # D: Delta Omega in quadrant IV


def test_hcw_beside_table5(run_cli):
    status, out, err = run_cli(['design', '--method', 'hcw', '--paper',
                                                     '--json'])
    assert status == 0, err
    answer = json.loads(out)
    assert answer['paper']['table'] == 5
    for name in ('leo1', 'leo2', 'leo3'):
        entry = answer['spacecraft'][name]
        assert {'axy_km', 'az_km', 'phase_xy_deg', 'phase_z_deg'} <= set(entry)
        # Loose (Table 5 is not self-consistent): e within 7 %, u within 0.3 deg.
        assert abs(answer['difference'][name]['e']) < 0.07 * answer['paper']['spacecraft'][
            name]['e']
        assert abs(answer['difference'][name]['arg_latitude_deg']) < 0.3
    assert any('not self-consistent' in note for note in answer['notes'])


@pytest.mark.parametrize('argv, stdin_doc, field', [
    (['--alpha-y', '0,5', '--alpha-z', '5,5'], None, 'alpha_y_deg[0]'),
    (['--alpha-y', '31', '--alpha-z', '5'], None, 'alpha_y_deg[0]'),
    (['--alpha-y', '5'], None, 'alpha_y_deg'),
    (['--solution', 'E'], None, 'solution'),
    (['--scenario', 'polar'], None, 'scenario'),
    (['--i-deg', '0'], None, 'reference.i_deg'),
    (['--a-km', '6400', '--alpha-y', '30', '--alpha-z', '30'], None, 'leo1.perigee_km'),
    (['--json'], {'alpha_y_deg': [5.0], 'alpha_z_deg': [5.0], 'colour': 'red'}, 'colour'),
    (['--json'], [{}, {'solution': 'Q'}], '[1].solution'),
    (['--method', 'hcw', '--axy-km', '665', '--az-km', '10'], None, 'leo1.az_km'),
])
def test_bad_input_is_one_line_exit_2_and_prints_nothing(run_cli, argv,
                                                          stdin_doc, field):
    stdin_text = '' if stdin_doc is None else json.dumps(stdin_doc)
    status, out, err = run_cli(['design'] + argv, stdin_text)
    assert status == 2
    assert out == ''
    assert err.count('\n') == 1 and err.startswith(f'leo design: {field}:')


def test_bad_input_writes_no_scenario(run_cli, tmp_path):
    target = tmp_path / 'bad.yaml'
    status, _, _ = run_cli(['design', '--solution', 'E',
                                                 '--write-scenario', str(target)])
    assert status == 2 and not target.exists()


def _assert_same_document(got, want, where='scenario'):
    """Equal structure and text; numbers equal to 1e-12 relative (1e-12 absolute near 0).
    The design is an iterative solve whose last digits differ between CPUs (numpy's SIMD
    paths and libm differ: 7591.607677018722 against ...712 km was seen on an AMD host); a
    real change of the design moves them by far more."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and got.keys() == want.keys(), where
        for key in want:
            _assert_same_document(got[key], want[key], f'{where}.{key}')
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), where
        for k, (a, b) in enumerate(zip(got, want)):
            _assert_same_document(a, b, f'{where}[{k}]')
    elif isinstance(want, float) and not isinstance(want, bool):
        assert got == pytest.approx(want, rel=1e-12, abs=1e-12), where
    else:
        assert got == want, where


@pytest.mark.parametrize('scenario, controller', [('sun-synchronous', 'chao'),
                                                  ('critical', 'none')])
def test_shipped_scenarios_are_the_paper_design(run_cli, tmp_path, scenario, controller):
    # The shipped file must be exactly what `leo design --paper --initial-elements converted
    # --controller C --write-scenario` writes now: the design's elements are mean elements
    # (their secular rates are matched), so the initial osculating states are converted from
    # them. The default scenario runs the paper's periapsis keeping (DESIGN.md).
    target = tmp_path / f'{scenario}.yaml'
    status, _, err = run_cli(['design', '--scenario', scenario, '--paper',
                                                   '--initial-elements', 'converted',
                              '--controller', controller, '--write-scenario', str(target)])
    assert status == 0, err
    shipped = REPO / 'ros_ws' / 'scenarios' / f'{scenario}.yaml'
    _assert_same_document(yaml.safe_load(target.read_text()), yaml.safe_load(shipped.read_text()))
    doc = yaml.safe_load(shipped.read_text())
    assert doc['epoch'] == '2000-01-01T00:00:00Z' and doc['controller']['name'] == controller
    assert doc['output_step_s'] == 60.0 and doc['duration_days'] == 1.0
    assert doc['spacecraft']['ref']['virtual'] is True
    assert 'mean elements converted to osculating' in doc['description']
    assert set(doc['spacecraft']) == {'ref', 'leo1', 'leo2', 'leo3'}


def test_converted_scenario_uses_osculating_elements():
    answer = design_answer({'scenario': 'critical'})
    doc = scenario_document(answer)
    assert doc['spacecraft']['leo1']['elements']['a_km'] == pytest.approx(
        answer['osculating']['leo1']['a_km'])
    # The short-period offset of a is kilometres at 7600 km (mean 7599.98 km).
    assert abs(doc['spacecraft']['leo1']['elements']['a_km']
               - answer['spacecraft']['leo1']['a_km']) > 1.0


def test_target_zenith_helper_through_the_cli(run_cli):
    status, out, err = run_cli(['design', '--paper', '--json',
                                                     '--target-zenith', '37'])
    assert status == 0, err
    answer = json.loads(out)
    z = answer['zenith']['leo1']
    assert z['target_deg'] == pytest.approx(37.0)
    assert abs(0.5 * (z['min_deg'] + z['max_deg']) - 37.0) < 0.01
    assert z['spread_deg'] < 0.6
    assert answer['spacecraft']['leo1']['alpha_y_deg'] / answer['spacecraft']['leo1'][
        'alpha_z_deg'] == pytest.approx(z['aspect_ratio'])
    assert 'paper' not in answer     # solved sizes are not the table's


def test_real_command_with_closed_and_silent_stdin():
    # The user's path: scripts/leo, stdin closed (/dev/null) or an open pipe nobody writes to
    # (must not hang: the command line is a complete request), and a bad value -> exit 2.
    import subprocess
    leo = str(REPO / 'scripts' / 'leo')
    done = subprocess.run([leo, 'design', '--scenario', 'critical', '--paper', '--json'],
                          stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)['paper']['table'] == 8
    with subprocess.Popen([leo, 'design', '--alpha-y', '45', '--alpha-z', '5', '--json'],
                          stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True) as proc:
        proc.wait(timeout=120)          # stdin stays open and silent meanwhile
        out, err = proc.stdout.read(), proc.stderr.read()
        proc.stdin.close()
    assert proc.returncode == 2 and out == ''
    assert err.strip() == 'leo design: alpha_y_deg[0]: got 45; allowed range (0, 30]'


def test_design_controller_option_needs_write_scenario_and_a_known_controller(run_cli,
                                                                              tmp_path):
    status, out, err = run_cli(['design', '--controller', 'chao'])
    assert status == 2 and out == '' and err.startswith('leo design: --controller: ')
    status, _, err = run_cli(['design', '--controller', 'bogus', '--write-scenario',
                              str(tmp_path / 'x.yaml')])
    assert status == 2 and "unknown controller 'bogus'" in err
    assert not (tmp_path / 'x.yaml').exists()
