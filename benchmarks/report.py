"""``leo report`` on long bags: wall time and peak memory of the report process for a 30-day
and a 365-day run of the default scenario (issue 10: "a 365-day bag in under 60 s and under
1 GB peak memory"), and the report as it was before the streaming pass on the 30-day bag, in
one benchmark run.

The bags are ``scripts/leo sim --days D --out DIR`` of the default scenario
(``sun-synchronous``, its controller ``chao``, science and recording on). They are made on
the first run, when missing, and cached in ``runs/bench-cache/report/days<D>/`` (or under
``$LEO_BENCH_REPORT_CACHE``): the 365-day one takes several minutes (~8 min on a 2-core
machine). A bag whose summary.json does not say ``finished``, or that has no
``/science/angles`` (recorded before the science records), is made again.

Each measurement (best of :data:`REPEATS`) is one fresh interpreter (``python -c``) that
imports the report module, calls ``write_report(bag, out)`` (the whole of ``leo report BAG
--out DIR``: the pass, the figures, the page) and prints its wall time and its own peak RSS
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``), so nothing of the benchmark's process
counts. ``before``: the same with ``src/leo_bringup/leo_bringup/report.py`` as it was at
commit :data:`BEFORE_COMMIT` (read with ``git show``, loaded as a module of the package; it
decodes every message with mcap_ros2 and keeps all of them), on the 30-day bag only (on the
365-day one it took 200 s and 9.3 GB).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LEO = ROOT / 'scripts' / 'leo'
DAYS = (30, 365)
#: The last commit with the report that read everything into memory.
BEFORE_COMMIT = 'b183dd5'
GOAL_365 = {'wall_s': 60.0, 'peak_rss_mib': 1024.0}
#: Fresh interpreters per case of the new report (the best wall time and the largest peak
#: are kept: the machine is shared); the old one runs once (it takes minutes of CPU).
REPEATS = 2

_CHILD = r'''
import importlib.util, json, resource, sys, time
bag, out, module_path = sys.argv[1], sys.argv[2], sys.argv[3]
if module_path:
    spec = importlib.util.spec_from_file_location('leo_bringup._report_before', module_path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
else:
    from leo_bringup import report as module
began = time.perf_counter()
numbers = module.write_report(bag, out)
wall = time.perf_counter() - began
print(json.dumps({'wall_s': wall, 'messages': numbers['messages'],
                  'peak_rss_mib': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
'''


def cache_dir() -> Path:
    return Path(os.environ.get('LEO_BENCH_REPORT_CACHE', ROOT / 'runs' / 'bench-cache' / 'report'))


def bag_for(days: int) -> Path:
    """The cached bag of a ``days``-long run, made with ``leo sim`` when missing."""
    run_dir = cache_dir() / f'days{days}'
    bag, summary = run_dir / 'run.mcap', run_dir / 'summary.json'
    try:
        document = json.loads(summary.read_text())
        # A bag from before the science records (/science/angles, JointState) is stale.
        finished = document.get('status') == 'finished' \
            and '/science/angles' in document.get('message_counts', {})
    except (OSError, ValueError):
        finished = False
    if not (bag.is_file() and finished):
        subprocess.run([str(LEO), 'sim', '--days', str(days), '--out', str(run_dir),
                        '--no-progress'], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
    return bag


def _measure(bag: Path, module_path: str = '') -> dict:
    with tempfile.TemporaryDirectory(prefix='leo-bench-report-') as tmp:
        load = os.getloadavg()
        done = subprocess.run([sys.executable, '-c', _CHILD, str(bag), tmp, module_path],
                              check=True, capture_output=True, text=True)
        result = json.loads(done.stdout.strip().splitlines()[-1])
        result['figures'] = sorted(p.name for p in Path(tmp).glob('*.png'))
    result['load_average_before_1_5_15'] = [round(x, 2) for x in load]
    return result


def _best(results: list) -> dict:
    best = dict(min(results, key=lambda r: r['wall_s']))
    best['wall_s_all'] = [r['wall_s'] for r in results]
    best['peak_rss_mib'] = max(r['peak_rss_mib'] for r in results)
    return best


def _before_module(tmp: str) -> str:
    source = subprocess.run(['git', 'show', f'{BEFORE_COMMIT}:src/leo_bringup/leo_bringup/'
                             f'report.py'], cwd=ROOT, check=True, capture_output=True,
                            text=True).stdout
    path = Path(tmp) / 'report_before.py'
    path.write_text(source)
    return str(path)


def run() -> dict:
    bags = {days: bag_for(days) for days in DAYS}
    cases = {}
    for days, bag in bags.items():
        summary = json.loads((bag.parent / 'summary.json').read_text())
        cases[f'{days}d'] = {
            'bag': {'days': days, 'path': str(bag), 'size_bytes': bag.stat().st_size,
                    'size_mib': round(bag.stat().st_size / 2 ** 20, 1),
                    'messages': summary['messages'], 'scenario': summary['scenario'],
                    'controller': summary['controller']},
            'after': _best([_measure(bag) for _ in range(REPEATS)]),
        }
    with tempfile.TemporaryDirectory(prefix='leo-bench-report-before-') as tmp:
        cases['30d']['before'] = _measure(bags[30], _before_module(tmp))
    thirty = cases['30d']
    year = cases['365d']['after']
    return {
        'work': 'write_report(bag, out) (leo report BAG --out DIR: one pass over the bag, '
                'five figures, HTML/Markdown/JSON) in a fresh interpreter per case, on '
                f'leo sim bags of the default scenario for {" and ".join(map(str, DAYS))} days; '
                f'"before" is report.py at {BEFORE_COMMIT} on the 30-day bag; it looks for '
                f'the science topics of its day (/science/<sc>/angles), which bags with the SI '
                f'science records (/science/angles) lack, so it draws no science figure from '
                f'them and does less work than "after": speedup_30d is a lower bound',
        'cases': cases,
        'speedup_30d': thirty['before']['wall_s'] / thirty['after']['wall_s'],
        'memory_ratio_30d': thirty['before']['peak_rss_mib'] / thirty['after']['peak_rss_mib'],
        'goal_365d': GOAL_365,
        'goal_365d_met': year['wall_s'] < GOAL_365['wall_s']
        and year['peak_rss_mib'] < GOAL_365['peak_rss_mib'],
    }
