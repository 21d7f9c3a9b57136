"""Helper-process benchmark: what the one-process graph's helper processes (the bag
follower and the science worker, ``leo_bringup.runner.use_helpers``) cost and save, by run
length, in the same run.

For each of ``DAYS`` (1, 10 and 30 simulated days of ``sun-synchronous``, controller
``none``, science and recording on): :func:`leo_bringup.runner.run` in one process with
``helpers=True`` and with ``helpers=False``, alternating ``REPEATS`` times after a 0.5-day
warm-up; the best wall time of each side (every run's is in the file). Both sides do the same
work (the same bag and summary, tested); ``saving_s`` is the without-helpers wall minus the
with-helpers wall. From the 1-day and 30-day savings, a straight line gives the fixed cost
of starting the helpers, their saving per simulated day and the break-even run length that
``HELPERS_MIN_DAYS`` stands for.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

DAYS = (1.0, 10.0, 30.0)
REPEATS = 2


def _wall(days: float, helpers: bool) -> float:
    from leo_bringup.runner import run
    out = Path(tempfile.mkdtemp(prefix='leo-bench-helpers-'))
    try:
        began = time.perf_counter()
        run('sun-synchronous', days=days, controller='none', out_dir=out, helpers=helpers)
        return time.perf_counter() - began
    finally:
        shutil.rmtree(out, ignore_errors=True)


def run() -> dict:
    from leo_bringup.runner import HELPERS_MIN_DAYS
    load_before = os.getloadavg()
    _wall(0.5, False)                       # imports, numba's cache, the science tables
    by_days = {}
    for days in DAYS:
        walls = {True: [], False: []}
        for _ in range(REPEATS):
            for helpers in (True, False):
                walls[helpers].append(_wall(days, helpers))
        with_, without = min(walls[True]), min(walls[False])
        by_days[f'{days:g}'] = {'with_helpers_walls_s': walls[True],
                                'without_helpers_walls_s': walls[False],
                                'with_helpers_wall_s': with_,
                                'without_helpers_wall_s': without,
                                'saving_s': without - with_}
    short, long = by_days[f'{DAYS[0]:g}'], by_days[f'{DAYS[-1]:g}']
    per_day = (long['saving_s'] - short['saving_s']) / (DAYS[-1] - DAYS[0])
    fixed = per_day * DAYS[0] - short['saving_s']
    return {
        'scenario': 'sun-synchronous', 'controller': 'none', 'repeats': REPEATS,
        'work': ('each side: leo_bringup.runner.run in one process, science and recording on; '
                 'helpers=True adds the bag follower and the science worker processes'),
        'by_days': by_days,
        'saving_per_day_s': per_day, 'start_cost_s': fixed,
        'break_even_days': fixed / per_day if per_day > 0 else None,
        'helpers_min_days': HELPERS_MIN_DAYS,
        'load_average_before_after': [list(load_before), list(os.getloadavg())],
    }
