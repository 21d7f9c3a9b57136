"""Graph speed against another checkout, measured in one run (issue 10: "the 30-day benchmark
must not get slower by more than 10 % ... old and new commit in the same benchmark run").

Both sides do the same work: ``scripts/leo sim --scenario sun-synchronous --days 30
--controller none --out DIR --no-progress`` (propagation, science, recording), each from its
own checkout (``LEO_BENCH_BASELINE_DIR``: a worktree of the baseline commit with its
workspace built, e.g. ``git worktree add /tmp/base <commit>``; this checkout is the other
side). The two alternate ``REPEATS`` times (baseline first) so that a drift in the machine's
load falls on both; ``run_wall_s`` is summary.json's ``wall_s`` (nodes created to bag
finalised), ``total_s`` the whole command with start-up. ``ratio`` = mean new / mean baseline
run wall; ``pair_ratios`` each alternation's. The machine is shared: compare only within one
result file.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DAYS = 30.0
REPEATS = 2
#: Length of each checkout's warm-up run [days].
WARM_UP_DAYS = 0.1


def _commit(tree: Path) -> str:
    return subprocess.run(['git', '-C', str(tree), 'rev-parse', '--short', 'HEAD'],
                          capture_output=True, text=True, check=True).stdout.strip()


def _one(tree: Path, days: float = DAYS) -> dict:
    with tempfile.TemporaryDirectory(prefix='leo-bench-regression-') as tmp:
        out = Path(tmp) / 'run'
        began = time.perf_counter()
        subprocess.run([str(tree / 'scripts' / 'leo'), 'sim', '--scenario', 'sun-synchronous',
                        '--days', f'{days:g}', '--controller', 'none', '--out', str(out),
                        '--no-progress'], cwd=tree, check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        total = time.perf_counter() - began
        summary = json.loads((out / 'summary.json').read_text())
    return {'run_wall_s': summary['wall_s'], 'total_s': total,
            'messages': summary['messages'], 'load_1': os.getloadavg()[0]}


def run() -> dict:
    baseline_dir = os.environ.get('LEO_BENCH_BASELINE_DIR')
    if not baseline_dir:
        return {'skipped': 'set LEO_BENCH_BASELINE_DIR to a built checkout of the baseline'}
    base = Path(baseline_dir).resolve()
    runs = {'baseline': [], 'new': []}
    for tree in (base, ROOT):     # warm-up: compiled kernels and caches as a user's next run
        _one(tree, WARM_UP_DAYS)
    for _ in range(REPEATS):
        runs['baseline'].append(_one(base))
        runs['new'].append(_one(ROOT))

    def mean(side):
        return sum(r['run_wall_s'] for r in runs[side]) / len(runs[side])
    counts = {side: sorted({r['messages'] for r in runs[side]}) for side in runs}
    notes = ['Both sides simulate the same 30 days with the same science and record every '
             'message their nodes publish; each side publishes what its version publishes.']
    if counts['baseline'] != counts['new']:
        notes.append(f"The message counts differ (baseline {counts['baseline']}, new "
                     f"{counts['new']}): the two versions publish their results in different "
                     f"messages; compare the wall times as the cost of the same simulation, "
                     f"not of the same transport work.")
    notes.append(f'Each checkout ran a {WARM_UP_DAYS:g}-day warm-up first (numba and, where the '
                 f'version has it, the science-table cache of leo_science.table_cache are warm, '
                 f'as for a user\'s second run).')
    return {
        'work': f'scripts/leo sim --scenario sun-synchronous --days {DAYS:g} --controller none '
                f'(propagation, science, recording), alternating baseline and new checkout '
                f'{REPEATS} times',
        'baseline_commit': _commit(base), 'new_commit': _commit(ROOT), 'runs': runs,
        'ratio': mean('new') / mean('baseline'),
        'pair_ratios': [n['run_wall_s'] / b['run_wall_s']
                        for b, n in zip(runs['baseline'], runs['new'])],
        'goal_ratio_at_most': 1.10,
        'notes': notes,
    }
