"""Two formations in one DDS domain under two namespaces at the same time (issue 13).

One module-scoped fixture starts two ``leo sim`` runs of the same scenario together, on the
same ``--domain-id``: ``/formation_a`` in one process and ``/formation_b`` with
``--processes``, then the same scenario without a namespace on a domain of its own. Each
namespaced bag must hold only its own formation's topics (and of the shared ``/diagnostics``
only its own propagator's statuses), every message of the run (counts equal to the plain
run's), and the same bytes on every topic as the plain run (states, relative states,
science, burns, declarations): the other formation, publishing the same topic names in
another namespace on the same domain, changed nothing. The readers (summary.json, export,
``--replay``) find the topics under the namespace.
"""

import json
import subprocess
import time
from collections import defaultdict
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message

from leo_bringup.bag import bag_info, iter_bag
from leo_bringup.domains import allocate_domain
from leo_bringup.namespaces import without_namespace
from leo_bringup.replay import read_bag_metadata
from leo_dynamics.nodes import DIAGNOSTICS_TOPIC

ROOT = Path(__file__).resolve().parents[1]
LEO = str(ROOT / 'scripts' / 'leo')
DAYS = '0.15'
NAMESPACES = {'a': '/formation_a', 'b': '/formation_b'}
#: Longest wall-clock time of one 0.15-day run here (start-up of four processes included) [s].
RUN_TIMEOUT_S = 240


def _sim(out: Path, *extra: str) -> subprocess.Popen:
    # Output to a file, not a pipe nobody reads while the test waits (a full pipe would block
    # the run).
    out.mkdir(parents=True, exist_ok=True)
    log = open(out.parent / f'{out.name}.log', 'wb')
    proc = subprocess.Popen([LEO, 'sim', '--scenario', 'sun-synchronous', '--days', DAYS,
                             '--out', str(out), '--no-progress', *extra],
                            stdout=log, stderr=subprocess.STDOUT)
    log.close()
    return proc


def _log(out: Path) -> str:
    return (out.parent / f'{out.name}.log').read_text(errors='replace')


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp('formations')
    with allocate_domain() as lease:       # a domain free now; the two runs share it
        domain = lease.domain_id
    # /formation_b (--processes, the slower start) first; /formation_a once b's recorder is
    # writing, so that the two formations fly together whatever the machine's load.
    procs = {'b': _sim(root / 'b', '--namespace', NAMESPACES['b'], '--domain-id', str(domain),
                       '--processes')}
    began = time.monotonic()
    running_together = False
    try:
        while not (root / 'b' / 'run.mcap.tmp').exists() and procs['b'].poll() is None:
            assert time.monotonic() - began < RUN_TIMEOUT_S, 'the --processes run never started'
            time.sleep(0.02)
        procs['a'] = _sim(root / 'a', '--namespace', NAMESPACES['a'], '--domain-id',
                          str(domain))
        while any(p.poll() is None for p in procs.values()):
            # Both bags under way at once: the formations shared the domain at the same time.
            if all((root / k / 'run.mcap.tmp').exists() for k in procs):
                running_together = True
            assert time.monotonic() - began < RUN_TIMEOUT_S, 'the namespaced runs hung'
            time.sleep(0.02)
        for key, proc in procs.items():
            assert proc.returncode == 0, _log(root / key)
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    plain = _sim(root / 'plain')
    plain.wait(timeout=RUN_TIMEOUT_S)
    assert plain.returncode == 0, _log(root / 'plain')
    return {'root': root, 'bags': {k: root / k / 'run.mcap' for k in ('a', 'b', 'plain')},
            'together': running_together}


def _messages(bag: Path) -> dict[str, list[tuple[int, bytes]]]:
    out = defaultdict(list)
    for _schema, channel, message in iter_bag(bag):
        out[channel.topic].append((message.log_time, bytes(message.data)))
    return out


def _counts(bag: Path, namespace: str = '') -> dict[str, int]:
    return {without_namespace(t.name, namespace): t.message_count for t in bag_info(bag).topics}


@pytest.mark.slow
def test_the_two_formations_ran_at_the_same_time_on_one_domain(runs):
    assert runs['together']
    a, b = (json.loads((runs['root'] / k / 'summary.json').read_text()) for k in 'ab')
    assert a['ros_domain_id'] == b['ros_domain_id']
    assert a['status'] == b['status'] == 'finished'


@pytest.mark.slow
@pytest.mark.parametrize('key', ['a', 'b'])
def test_each_bag_holds_only_its_own_formation(runs, key):
    ns = NAMESPACES[key]
    bag = runs['bags'][key]
    names = [t.name for t in bag_info(bag).topics]
    assert f'{ns}/clock' in names and f'{ns}/formation/leo1/state' in names
    assert [n for n in names if not n.startswith(ns + '/') and n != DIAGNOSTICS_TOPIC] == []
    statuses = [status.name for _log, data in _messages(bag)[DIAGNOSTICS_TOPIC]
                for status in deserialize_message(data, DiagnosticArray).status]
    # waiting, running, finished: this formation's propagator only.
    assert statuses == [f'{ns}/propagator'] * 3
    assert read_bag_metadata(bag)['namespace'] == ns
    assert read_bag_metadata(runs['bags']['plain'])['namespace'] == '/'


@pytest.mark.slow
@pytest.mark.parametrize('key', ['a', 'b'])
def test_each_bag_is_the_plain_run_under_its_namespace(runs, key):
    """Every topic's messages, byte for byte and at the same log times, as the run without a
    namespace recorded them: the Odometry states and relative states, /clock, the science,
    the burns and declarations. /diagnostics differs only in the status name."""
    ns = NAMESPACES[key]
    plain = _messages(runs['bags']['plain'])
    ours = {without_namespace(t, ns): v for t, v in _messages(runs['bags'][key]).items()}
    assert _counts(runs['bags'][key], ns) == _counts(runs['bags']['plain'])
    assert set(ours) == set(plain)
    assert len(plain['/formation/leo1/state']) > 200        # 0.15 d at 60 s
    for topic in sorted(set(plain) - {DIAGNOSTICS_TOPIC}):
        assert ours[topic] == plain[topic], topic
    names = [s.name for _log, data in plain[DIAGNOSTICS_TOPIC]
             for s in deserialize_message(data, DiagnosticArray).status]
    assert names == ['/propagator'] * 3


@pytest.mark.slow
def test_relative_states_name_their_own_child_frame(runs):
    """formation/<sc>/relative: parent ref/rtn, child <sc>/relative (not <sc>, whose parent
    is eci in the inertial state: a frame has one parent)."""
    messages = _messages(runs['bags']['a'])
    for sc in ('leo1', 'leo2', 'leo3'):
        rel = deserialize_message(messages[f'/formation_a/formation/{sc}/relative'][0][1],
                                  Odometry)
        state = deserialize_message(messages[f'/formation_a/formation/{sc}/state'][0][1],
                                    Odometry)
        assert (rel.header.frame_id, rel.child_frame_id) == ('ref/rtn', f'{sc}/relative')
        assert (state.header.frame_id, state.child_frame_id) == ('eci', sc)


@pytest.mark.slow
def test_summary_of_a_namespaced_run_reads_its_topics(runs):
    a = json.loads((runs['root'] / 'a' / 'summary.json').read_text())
    plain = json.loads((runs['root'] / 'plain' / 'summary.json').read_text())
    assert 'error' not in a['geometry'], a['geometry']
    assert a['geometry']['samples'] > 2
    # The same states give the same geometry block and burns.
    assert a['geometry'] == plain['geometry']
    assert a['spacecraft'] == plain['spacecraft']
    assert a['messages'] == plain['messages']


@pytest.mark.slow
def test_export_of_a_namespaced_bag_is_the_plain_runs(runs, tmp_path):
    out = {}
    for key in ('a', 'plain'):
        out[key] = tmp_path / f'{key}.csv'
        done = subprocess.run([LEO, 'export', str(runs['bags'][key]), '--format', 'csv',
                               '--out', str(out[key])], capture_output=True, timeout=120)
        assert done.returncode == 0, done.stderr.decode()
    text = out['a'].read_text()
    assert text == out['plain'].read_text()
    assert {line.split(',')[1] for line in text.splitlines()[1:] if line and
            not line.startswith('#')} >= {'leo1', 'leo2', 'leo3', 'ref'}


@pytest.mark.slow
def test_replay_of_a_namespaced_bag_runs_in_its_namespace(runs, tmp_path):
    done = subprocess.run([LEO, 'sim', '--replay', str(runs['bags']['b']), '--out',
                           str(tmp_path / 'replay'), '--no-progress'],
                          capture_output=True, timeout=RUN_TIMEOUT_S)
    assert done.returncode == 0, done.stderr.decode()
    replayed = _messages(tmp_path / 'replay' / 'run.mcap')
    source = _messages(runs['bags']['b'])
    assert read_bag_metadata(tmp_path / 'replay' / 'run.mcap')['namespace'] == '/formation_b'
    # The states as recorded, and the science node's answers to them as the run's.
    for topic in ('/formation_b/formation/leo1/state', '/formation_b/science/angles'):
        assert replayed[topic] == source[topic], topic


@pytest.mark.slow
def test_report_of_a_namespaced_bag_is_the_plain_runs(runs, tmp_path):
    reports = {}
    for key in ('a', 'plain'):
        done = subprocess.run([LEO, 'report', str(runs['bags'][key]), '--out',
                               str(tmp_path / key), '--json'], capture_output=True, timeout=300)
        assert done.returncode == 0, done.stderr.decode()
        reports[key] = json.loads(done.stdout)
    a, plain = reports['a'], reports['plain']
    assert a['spacecraft']['leo1']['relative_samples'] > 200
    for key in ('controller', 'duration_s', 'messages', 'dv_total_m_s', 'spacecraft', 'flux'):
        assert a[key] == plain[key], key
