"""The workspace installs the ROS way and every node starts on its own, as ``ros2 run`` would.

The installed executables run in a clean environment holding only what the README says a user
sources: the project's virtualenv (``source .venv/bin/activate``) and then
``source ros_ws/install/setup.bash`` (nothing of scripts/_env.sh's PYTHONPATH or
AMENT_PREFIX_PATH), each on its own leased ROS domain with localhost-only discovery.
"""

from __future__ import annotations

import ast
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from leo_bringup import foxglove_bridge, markers_node
from leo_bringup.domains import allocate_domain
from leo_bringup.runner import guidance_parameters, propagator_parameters, science_parameters
from leo_bringup.scenario import DEFAULT_SCENARIO, load_scenario, scenarios_dir

ROOT = Path(__file__).resolve().parents[1]
INSTALL = ROOT / 'ros_ws' / 'install'
VENV = Path(os.environ.get('LEO_VENV', ROOT / '.venv'))
#: (package, executable): every console script of the node packages.
NODES = [('leo_dynamics', 'propagator'), ('leo_guidance', 'guidance'),
         ('leo_science', 'science'), ('leo_bringup', 'markers'),
         ('leo_bringup', 'foxglove_bridge')]
#: Bounded waits [s, wall clock]: a node's start (imports, DDS discovery) takes 1-3 s here, the
#: propagator's first numba compile about 6 s more; ten times that is a hang, not a slow host.
START_S = 60.0


def _params(package: str, node: str) -> dict:
    document = yaml.safe_load((ROOT / 'src' / package / 'config' / f'{node}.yaml').read_text())
    return document['/**']['ros__parameters']


def _defaults(module) -> dict:
    """A node module's declared parameter defaults (its ``PARAMETERS`` table)."""
    return module.PARAMETERS.defaults()


def _clean_command(argv: list[str]) -> list[str]:
    """``argv`` run by bash after sourcing only the virtualenv and the workspace."""
    script = (f'source {VENV}/bin/activate && source {INSTALL}/setup.bash && exec "$@"')
    return ['bash', '-c', script, 'leo-install-test', *argv]


def _clean_env(domain_id: int) -> dict:
    env = {'HOME': os.environ.get('HOME', '/tmp'), 'PATH': '/usr/bin:/bin',
           'ROS_DOMAIN_ID': str(domain_id), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    if 'NUMBA_CACHE_DIR' in os.environ:  # only the compile cache: the first compile is slow
        env['NUMBA_CACHE_DIR'] = os.environ['NUMBA_CACHE_DIR']
    # A node that does not end is sent SIGABRT (_communicate): Python then prints every
    # thread's stack, which the failure shows.
    env['PYTHONFAULTHANDLER'] = '1'
    return env


def _communicate(proc: subprocess.Popen, what: str) -> tuple[str, str]:
    """``proc.communicate`` within :data:`START_S`; a process still running then is a hang:
    SIGABRT for its threads' stacks (PYTHONFAULTHANDLER), and the test fails with them."""
    try:
        return proc.communicate(timeout=START_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGABRT)
        _out, err = proc.communicate(timeout=START_S)
        pytest.fail(f'{what} did not end within {START_S:g} s; its threads:\n{err[-6000:]}')


def _start(package: str, node: str, domain_id: int, *ros_args: str) -> subprocess.Popen:
    exe = INSTALL / 'lib' / package / node
    return subprocess.Popen(_clean_command([str(exe), '--ros-args', *ros_args]),
                            env=_clean_env(domain_id), cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _config(package: str, node: str) -> str:
    return str(INSTALL / 'share' / package / 'config' / f'{node}.yaml')


# --- the installed tree ---------------------------------------------------------------

def test_setup_py_entry_points_are_the_nodes_leo_node_starts():
    """Each node package's setup.py installs lib/<pkg>/<exe> for the module ``leo node EXE``
    runs, and the install holds it."""
    from leo_bringup.commands.node import NODES as LEO_NODES
    for package, node in NODES:
        tree = ast.parse((ROOT / 'src' / package / 'setup.py').read_text())
        scripts = next(ast.literal_eval(kw.value)
                       for call in ast.walk(tree) if isinstance(call, ast.Call)
                       for kw in call.keywords if kw.arg == 'entry_points')['console_scripts']
        assert f'{node} = {LEO_NODES[node][1]}:main' in scripts
        assert LEO_NODES[node][0] == package
        assert os.access(INSTALL / 'lib' / package / node, os.X_OK)


def test_parameter_files_are_installed_and_agree_with_the_runner():
    """share/<pkg>/config/<node>.yaml is installed, and holds exactly what ``leo sim`` gives
    the node for the default scenario (so the file cannot go stale), plus the propagator's
    stand-alone start-up settings, and every other declared parameter at its default."""
    from leo_dynamics.nodes import propagator
    from leo_guidance.nodes import guidance
    from leo_science.nodes import science
    scenario = load_scenario(DEFAULT_SCENARIO)
    expected = {
        'propagator': {**_defaults(propagator),
                       **propagator_parameters(scenario, controller_timeout_s=30.0,
                                               max_dv_m_s=None),
                       'autostart': True, 'expected_subscribers': 2, 'expected_recorders': 0},
        'guidance': {**_defaults(guidance), **guidance_parameters(scenario)},
        'science': {**_defaults(science), 'use_sim_time': True,
                    **science_parameters(scenario)},
        'markers': {'use_sim_time': True, **_defaults(markers_node)},
        'foxglove_bridge': _defaults(foxglove_bridge),
    }
    for package, node in NODES:
        assert Path(_config(package, node)).resolve() == (
            ROOT / 'src' / package / 'config' / f'{node}.yaml').resolve()
        assert _params(package, node) == expected[node], node


def test_scenarios_are_installed_and_found_through_the_ament_index(monkeypatch):
    share = INSTALL / 'share' / 'leo_bringup' / 'scenarios'
    source = ROOT / 'ros_ws' / 'scenarios'
    shipped = sorted(p.relative_to(source) for p in source.rglob('*.yaml'))
    assert shipped and sorted(p.relative_to(share) for p in share.rglob('*.yaml')) == shipped
    for name in shipped:
        assert (share / name).read_bytes() == (source / name).read_bytes()
    monkeypatch.setenv('AMENT_PREFIX_PATH', f'{INSTALL}{os.pathsep}{VENV}')
    assert scenarios_dir() == share
    assert load_scenario('critical').source == str(share / 'critical.yaml')
    # Without the install on the path: the source tree's copy.
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(VENV))
    monkeypatch.delenv('LEO_ROOT', raising=False)
    assert scenarios_dir().resolve() == source.resolve()
    monkeypatch.delenv('AMENT_PREFIX_PATH')
    assert scenarios_dir().resolve() == source.resolve()


def test_workspace_setup_alone_puts_the_virtualenv_on_the_ament_prefix_path():
    """The virtualenv is chained as the workspace's underlay: the wheels' message definitions
    (``rosgraph_msgs/msg/Clock.msg``, what the recorder embeds) are found after
    ``source ros_ws/install/setup.bash`` with nothing else sourced."""
    done = subprocess.run(['bash', '-c', f'source {INSTALL}/setup.bash && '
                           'echo "$AMENT_PREFIX_PATH"'], env=_clean_env(0), capture_output=True,
                          text=True, timeout=60, check=True)
    prefixes = [Path(p).resolve() for p in done.stdout.strip().split(os.pathsep)]
    assert prefixes[:2] == [INSTALL.resolve(), VENV.resolve()]
    assert (VENV / 'share' / 'rosgraph_msgs' / 'msg' / 'Clock.msg').is_file()


# --- starting the executables ---------------------------------------------------------

@pytest.mark.parametrize('package,node,bad,field', [
    ('leo_dynamics', 'propagator', 'initial_states:=[1.0]', 'initial_states'),
    ('leo_dynamics', 'propagator', 'duration_s:=abc', 'duration_s'),
    ('leo_guidance', 'guidance', 'controller:=no-such-law', 'controller'),
    ('leo_science', 'science', 'quadrature:=simpson', 'quadrature'),
    ('leo_bringup', 'markers', 'trail_s:=-1.0', 'trail_s'),
    ('leo_bringup', 'foxglove_bridge', 'port:=70000', 'port'),
])
def test_a_bad_parameter_is_one_line_and_exit_2(package, node, bad, field):
    with allocate_domain() as lease:
        proc = _start(package, node, lease.domain_id, '-p', bad)
        out, err = proc.communicate(timeout=START_S)
    assert proc.returncode == 2, err
    assert 'Traceback' not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith(f'{node}: ') and field in last, err


def test_an_unreadable_parameter_file_is_one_line_and_exit_2(tmp_path):
    with allocate_domain() as lease:
        proc = _start('leo_science', 'science', lease.domain_id,
                      '--params-file', str(tmp_path / 'missing.yaml'))
        _out, err = proc.communicate(timeout=START_S)
    assert proc.returncode == 2 and 'Traceback' not in err
    assert err.strip().splitlines()[-1].startswith("science: failed to initialize rcl: Couldn't "
                                                   'parse params file'), err


def test_the_propagator_runs_alone_from_its_parameter_file():
    """The propagator from the shipped file, told to wait for no reader and no controller,
    steps its 10 minutes and exits 0 (exit 1 would be a failed run, 2 a bad parameter)."""
    with allocate_domain() as lease:
        proc = _start('leo_dynamics', 'propagator', lease.domain_id,
                      '--params-file', _config('leo_dynamics', 'propagator'),
                      '-p', 'expected_subscribers:=0', '-p', "controllers:=['']",
                      '-p', 'duration_s:=600.0')
        _out, err = proc.communicate(timeout=START_S)
    assert proc.returncode == 0, err
    assert 'Traceback' not in err


def test_a_node_comes_up_and_ends_on_sigint():
    """The science node from its file advertises its topics on its domain (seen from this
    process's own rclpy graph view) and exits 0 on Ctrl-C."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions
    with allocate_domain() as lease:
        proc = _start('leo_science', 'science', lease.domain_id,
                      '--params-file', _config('leo_science', 'science'))
        context = Context()
        rclpy.init(context=context, domain_id=lease.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        try:
            probe = rclpy.create_node('install_probe', context=context)
            deadline = time.monotonic() + START_S
            topics: set[str] = set()
            while time.monotonic() < deadline and proc.poll() is None:
                topics = {name for name, _types in probe.get_topic_names_and_types()}
                if '/science/flux' in topics or '/science/angles' in topics:
                    break
                time.sleep(0.2)
            probe.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
        assert proc.poll() is None, proc.communicate()[1]
        assert any(t.startswith('/science/') for t in topics), sorted(topics)
        os.killpg(proc.pid, signal.SIGINT)
        _out, err = proc.communicate(timeout=START_S)
    assert proc.returncode in (0, 130), err
    assert 'Traceback' not in err


@pytest.mark.slow
def test_the_graph_from_the_installed_executables_and_their_parameter_files():
    """propagator, guidance and science started as three ``ros2 run``s from their shipped
    files (half an hour of the default scenario): the propagator starts once both others
    subscribe, steps through chao's horizons and exits 0 (a controller timeout would be 1);
    the others end on Ctrl-C with 0."""
    with allocate_domain() as lease:
        d = lease.domain_id
        others = [_start('leo_guidance', 'guidance', d, '--params-file',
                         _config('leo_guidance', 'guidance'), '-p', 'duration_s:=1800.0'),
                  _start('leo_science', 'science', d, '--params-file',
                         _config('leo_science', 'science'))]
        try:
            prop = _start('leo_dynamics', 'propagator', d, '--params-file',
                          _config('leo_dynamics', 'propagator'), '-p', 'duration_s:=1800.0')
            _out, err = prop.communicate(timeout=3 * START_S)
            assert prop.returncode == 0, err
            assert all(p.poll() is None for p in others)
        finally:
            # One after the other, as `leo sim --processes` stops its children: two
            # participants torn down at the same moment can hang Fast DDS 2.14 (the guidance
            # process once spun for half an hour; leo_dynamics.nodes.bounded_teardown).
            ends = []
            for p, name in zip(others, ('guidance', 'science'), strict=True):
                if p.poll() is None:
                    os.killpg(p.pid, signal.SIGINT)
                ends.append(_communicate(p, f'{name} after SIGINT'))
    for p, (_out, err) in zip(others, ends, strict=True):
        assert p.returncode in (0, 130), err
        assert 'Traceback' not in err


def test_leo_node_starts_a_node_from_the_project_environment():
    """``scripts/leo node`` (the project's environment, no sourced workspace) runs the same
    propagator; an unknown NAME is one line listing the nodes."""
    with allocate_domain() as lease:
        env = _clean_env(lease.domain_id)
        done = subprocess.run(
            [str(ROOT / 'scripts' / 'leo'), 'node', 'propagator', '--ros-args', '--params-file',
             str(ROOT / 'src' / 'leo_dynamics' / 'config' / 'propagator.yaml'),
             '-p', 'expected_subscribers:=0', '-p', "controllers:=['']",
             '-p', 'duration_s:=300.0'], env=env, capture_output=True, text=True,
            timeout=START_S, check=False)
    assert done.returncode == 0, done.stderr
    bad = subprocess.run([str(ROOT / 'scripts' / 'leo'), 'node', 'planner'], env=env,
                         capture_output=True, text=True, timeout=START_S, check=False)
    assert bad.returncode == 2
    assert bad.stderr.count('\n') == 1 and 'propagator' in bad.stderr and 'science' in bad.stderr


@pytest.mark.slow
def test_the_installed_leo_records_with_the_wheels_definitions(tmp_path):
    """``lib/leo_bringup/leo sim`` with only the workspace sourced (the issue's original
    failure: rosgraph_msgs/msg/Clock.msg not found under AMENT_PREFIX_PATH): the run leases
    its own domain and its bag's schemas hold the full definitions from the virtualenv's
    share/."""
    from leo_bringup.bag import message_definition, read_messages
    env = _clean_env(0)
    del env['ROS_DOMAIN_ID']
    script = f'source {INSTALL}/setup.bash && exec "$@"'
    leo = str(INSTALL / 'lib' / 'leo_bringup' / 'leo')
    done = subprocess.run(['bash', '-c', script, 'leo', leo, 'sim', '--days', '0.01',
                           '--out', str(tmp_path / 'run'), '--no-progress'],
                          env=env, cwd=tmp_path, capture_output=True, text=True,
                          timeout=6 * START_S, check=False)
    assert done.returncode == 0, done.stderr
    schemas = {schema.name: schema.data.decode()
               for schema, _channel, _message in read_messages(tmp_path / 'run' / 'run.mcap')}
    assert schemas['rosgraph_msgs/msg/Clock'] == message_definition('rosgraph_msgs/msg/Clock')
