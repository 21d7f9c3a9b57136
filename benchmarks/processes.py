"""``--processes`` benchmark: 30 simulated days of the default scenario (controller ``none``,
science and recording on) with one process per node against all nodes in one process, in
the same run.

- ``one_process``: :func:`leo_bringup.runner.run` with ``processes=False`` (its helper
  processes on: the bag follower and the science worker, as ``leo sim`` runs it);
- ``one_process_without_helpers``: the same with ``helpers=False`` (everything on one core);
- ``processes``: the same with ``processes=True`` (propagator, guidance, science and
  recorder each in its own process, talking over Fast DDS on one host).

Each: the wall time of the call, summary.json's ``wall_s``, the bag's message count (the
two must be equal: nothing lost) and the CPU time of this process and its children
(``resource.getrusage``), which says how much work crossing processes adds. ``ratio`` =
processes wall / one-process wall (goal: at most 1.3). The two alternate ``REPEATS`` times;
each side's figures are its fastest run's (every wall time is in the file). The machine is
shared: load averages before and after.
"""

from __future__ import annotations

import os
import resource
import tempfile
import time

DAYS = 30.0


def _cpu_s() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _one(processes: bool, out_dir: str, helpers: bool | None = None) -> dict:
    from leo_bringup.runner import run
    load_before = os.getloadavg()
    cpu0 = _cpu_s()
    began = time.perf_counter()
    result = run('sun-synchronous', days=DAYS, controller='none', out_dir=out_dir,
                 processes=processes, helpers=helpers)
    wall = time.perf_counter() - began
    return {'processes': processes, 'helpers': helpers, 'wall_s': wall,
            'run_wall_s': result.summary['wall_s'],
            'cpu_s': _cpu_s() - cpu0, 'messages': result.summary['messages'],
            'status': result.summary['status'],
            'load_average_before_1_5_15': [round(x, 2) for x in load_before],
            'load_average_after_1_5_15': [round(x, 2) for x in os.getloadavg()]}


#: One process and several are timed alternately this many times each; the best of each
#: is kept (the shared machine's noise only ever adds time).
REPEATS = 3


def run() -> dict:
    ones, manys, alones = [], [], []
    with tempfile.TemporaryDirectory(prefix='leo-bench-processes-') as tmp:
        for k in range(REPEATS):
            ones.append(_one(False, os.path.join(tmp, f'one{k}')))
            manys.append(_one(True, os.path.join(tmp, f'processes{k}')))
            alones.append(_one(False, os.path.join(tmp, f'alone{k}'), helpers=False))
    one = min(ones, key=lambda r: r['wall_s'])
    many = min(manys, key=lambda r: r['wall_s'])
    alone = min(alones, key=lambda r: r['wall_s'])
    return {
        'scenario': 'sun-synchronous', 'controller': 'none', 'days': DAYS,
        'repeats': REPEATS, 'one_process': one, 'processes': many,
        'one_process_walls_s': [r['wall_s'] for r in ones],
        'processes_walls_s': [r['wall_s'] for r in manys],
        'ratio': many['wall_s'] / one['wall_s'], 'goal_ratio': 1.3,
        # Each --processes run against the one-process run just before it (the host's speed
        # drifts within minutes: neighbours in time are the fairest pairs).
        'pair_ratios': [m['wall_s'] / o['wall_s'] for m, o in zip(manys, ones)],
        'start_note': ('every --processes run starts four fresh node processes, whose imports '
                       'are in its time; the one-process runs after the first find their '
                       'modules imported by the run before, so the comparison, if anything, '
                       'favours one process'),
        # The one-process graph without its helper processes (the bag follower, the science
        # worker: leo_bringup.runner.use_helpers), i.e. on one core as --processes' nodes
        # would be without their second one: what the helpers give the default run.
        'one_process_without_helpers': alone,
        'one_process_without_helpers_walls_s': [r['wall_s'] for r in alones],
        'ratio_to_one_process_without_helpers': many['wall_s'] / alone['wall_s'],
        'cpu_ratio': many['cpu_s'] / one['cpu_s'],
        'same_messages': all(r['messages'] == one['messages'] for r in ones + manys + alones),
        'cpu_count': os.cpu_count(),
    }
