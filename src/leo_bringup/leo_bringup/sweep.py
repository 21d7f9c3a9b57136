"""``leo sweep``: a grid and/or Monte Carlo over scenario keys, one headless run per case.

A sweep spec (YAML; format in ``ros_ws/scenarios/README.md``, "Sweeps") names a base
scenario, ``days``, a ``grid`` of dotted scenario keys to lists of values and optionally a
``monte_carlo`` block (``samples``, ``seed``, ``dispersions`` of dotted keys). Every case is
the base scenario's document with the case's values set at their dotted keys, validated by
:func:`leo_bringup.scenario.parse_scenario` before anything runs. Its id is the first 12 hex
digits of the SHA-256 of that full document (canonical JSON), so a re-run finds the cases it
has already finished (``DIR/cases/<id>/summary.json`` with status ``finished`` and the same
hash in ``case.json``) and skips them.

Each case is an ordinary :func:`leo_bringup.runner.run` on its own leased DDS domain, in a
worker of a spawned process pool (as :mod:`leo_bringup.compare`), or as a Ray task with
``ray=True`` (``ray.init()`` locally, or a cluster address; domains are leased per host by
the same lock files). A case that fails is run once more; if it fails again its row carries
the error. Outputs:

- ``DIR/cases/<id>/``: ``run.mcap``, ``summary.json``, ``run.log``, ``case.json`` (its inputs,
  hash and full scenario document);
- ``DIR/sweep.parquet`` and ``DIR/sweep.csv``: one row per case (inputs, status, attempts,
  and per companion the figures of :data:`leo_bringup.compare.COLUMNS`), in case order;
- ``DIR/sweep.md``: the spec, the counts and the table of the main figures;
- ``DIR/plots/*.png``: Delta-V per day against the alpha_z error, and the in-band view zenith
  and Delta-V against each numeric input.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import yaml

from leo_dynamics.validation import InputError, in_range, keys

#: Keys of a sweep spec.
SPEC_KEYS = ('name', 'scenario', 'days', 'grid', 'monte_carlo', 'controller_timeout_s')
#: Most cases one spec may expand to.
MAX_CASES = 10000
#: The per-companion figures of a case's row (from summary.json, as leo compare reads them).
FIGURES = ('dv_per_day_m_s', 'dv_total_m_s', 'burns', 'alpha_y_error_rms_deg',
           'alpha_z_error_rms_deg', 'alpha_z_error_max_deg', 'centre_drift_km_per_day',
           'argp_error_max_deg', 'theta_in_band_mean_deg', 'theta_in_band_std_deg')
#: Columns of the table that depend on the machine, not on the spec.
MACHINE_COLUMNS = ('wall_s', 'attempts', 'resumed')


@dataclass(frozen=True)
class Dispersion:
    """One Monte Carlo dispersion of a dotted key."""

    key: str
    distribution: str           # 'normal' or 'uniform'
    sigma: float = 0.0          # normal
    mean: float | None = None   # normal; None: the case's value
    low: float = 0.0            # uniform
    high: float = 0.0           # uniform


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep spec."""

    name: str
    scenario: str               # the base scenario as resolved (a path)
    days: float | None
    grid: tuple                 # ((key, (values, ..)), ..) in the spec's order
    samples: int                # Monte Carlo samples per grid point (1: no Monte Carlo)
    seed: int
    dispersions: tuple          # (Dispersion, ..)
    controller_timeout_s: float = 30.0
    source: str = '<memory>'


@dataclass
class Case:
    """One run of a sweep."""

    index: int
    grid_index: int
    sample: int | None
    inputs: dict                # dotted key -> value (grid values, then drawn values)
    document: dict              # the full scenario document
    hash: str

    @property
    def id(self) -> str:
        return self.hash[:12]


@dataclass
class CaseOutcome:
    """What one case left behind."""

    case_id: str
    status: str
    error: str | None
    wall_s: float
    attempts: int
    resumed: bool = False
    summary: dict = field(default_factory=dict)


# --- the spec ---------------------------------------------------------------------------
def _number(field_name: str, value) -> float:
    return in_range(field_name, value)


def _dispersion(key: str, block) -> Dispersion:
    where = f'monte_carlo.dispersions.{key}'
    if not isinstance(block, Mapping):
        raise InputError(where, 'expected a mapping: {distribution: normal, sigma: S} or '
                                '{distribution: uniform, low: L, high: H}')
    kind = block.get('distribution')
    if kind == 'normal':
        keys(where, block, required=('distribution', 'sigma'), optional=('mean',))
        sigma = in_range(f'{where}.sigma', block['sigma'], 0.0, None)
        mean = None if block.get('mean') is None else _number(f'{where}.mean', block['mean'])
        return Dispersion(key, 'normal', sigma=sigma, mean=mean)
    if kind == 'uniform':
        keys(where, block, required=('distribution', 'low', 'high'))
        low = _number(f'{where}.low', block['low'])
        high = _number(f'{where}.high', block['high'])
        if not low <= high:
            raise InputError(f'{where}.high', f'got {high:g} below low {low:g}; allowed '
                                              f'range [{low:g}, inf)')
        return Dispersion(key, 'uniform', low=low, high=high)
    raise InputError(f'{where}.distribution', f'got {kind!r}; allowed: normal, uniform')


def _dotted(field_name: str, key) -> str:
    if not isinstance(key, str) or not key or any(not part for part in key.split('.')):
        raise InputError(field_name, f'got {key!r}; expected a dotted scenario key such as '
                                     f'controller.name or spacecraft.leo1.elements.a_km')
    return key


def parse_spec(document: Any, source: str = '<memory>', base_dir: Path | None = None) -> SweepSpec:
    """Validate a sweep spec document (the parsed YAML mapping)."""
    from .scenario import resolve_scenario_path
    if not isinstance(document, Mapping):
        raise InputError('spec', f'expected a mapping of {", ".join(SPEC_KEYS)}')
    keys('', document, required=('scenario',), optional=SPEC_KEYS)
    scenario = document['scenario']
    if not isinstance(scenario, str) or not scenario:
        raise InputError('scenario', f'got {scenario!r}; expected a shipped scenario name or '
                                     f'a path to a YAML file')
    if base_dir is not None and (scenario.endswith(('.yaml', '.yml')) or '/' in scenario) \
            and not Path(scenario).is_absolute():
        scenario = str(base_dir / scenario)
    path = resolve_scenario_path(scenario)
    days = None
    if document.get('days') is not None:
        days = in_range('days', document['days'], 0.0, 366.0, low_open=True, unit='days')
    grid_block = document.get('grid') or {}
    if not isinstance(grid_block, Mapping):
        raise InputError('grid', 'expected a mapping of dotted scenario keys to lists of values')
    grid = []
    for key, values in grid_block.items():
        key = _dotted('grid', key)
        if not isinstance(values, list) or not values:
            raise InputError(f'grid.{key}', f'got {values!r}; expected a non-empty list of '
                                            f'values')
        grid.append((key, tuple(values)))
    samples, seed, dispersions = 1, 0, ()
    mc = document.get('monte_carlo')
    if mc is not None:
        if not isinstance(mc, Mapping):
            raise InputError('monte_carlo', 'expected a mapping: samples, seed, dispersions')
        keys('monte_carlo', mc, required=('samples', 'dispersions'), optional=('seed',))
        if isinstance(mc['samples'], bool) or not isinstance(mc['samples'], int) \
                or mc['samples'] < 1:
            raise InputError('monte_carlo.samples', f'got {mc["samples"]!r}; expected an '
                                                    f'integer >= 1')
        samples = mc['samples']
        seed = mc.get('seed', 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise InputError('monte_carlo.seed', f'got {seed!r}; expected an integer >= 0')
        block = mc['dispersions']
        if not isinstance(block, Mapping) or not block:
            raise InputError('monte_carlo.dispersions', 'expected a non-empty mapping of '
                                                        'dotted keys to distributions')
        dispersions = tuple(_dispersion(_dotted('monte_carlo.dispersions', k), v)
                            for k, v in block.items())
        clash = {d.key for d in dispersions} & {k for k, _v in grid}
        if clash:
            raise InputError(f'monte_carlo.dispersions.{sorted(clash)[0]}',
                             'is also a grid key; a key is either swept or dispersed')
    n_cases = samples * math.prod(len(v) for _k, v in grid)
    if n_cases > MAX_CASES:
        raise InputError('grid', f'the spec expands to {n_cases} cases; allowed at most '
                                 f'{MAX_CASES}')
    timeout = in_range('controller_timeout_s', document.get('controller_timeout_s', 30.0),
                       0.0, 3600.0, low_open=True, unit='s')
    name = str(document.get('name') or Path(source).stem)
    return SweepSpec(name=name, scenario=str(path), days=days, grid=tuple(grid),
                     samples=samples, seed=seed, dispersions=dispersions,
                     controller_timeout_s=timeout, source=source)


def load_spec(path) -> SweepSpec:
    """Read and validate a sweep spec file."""
    from .scenario import read_yaml_file
    path = Path(path)
    document = read_yaml_file(path, 'spec')
    if document is None:
        raise InputError('spec', f'{path} is empty; expected at least scenario and grid or '
                                 f'monte_carlo (format: ros_ws/scenarios/README.md, "Sweeps")')
    return parse_spec(document, source=str(path), base_dir=path.resolve().parent)


# --- expansion ----------------------------------------------------------------------------
def set_dotted(document: dict, key: str, value, field_name: str) -> None:
    """Set ``document[a][b][c] = value`` for ``key = 'a.b.c'``, creating missing mappings."""
    parts = key.split('.')
    node = document
    for depth, part in enumerate(parts[:-1]):
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise InputError(field_name, f'{".".join(parts[:depth + 1])} is not a mapping in '
                                         f'the base scenario; cannot set {key}')
        node = child
    node[parts[-1]] = value


def get_dotted(document: Mapping, key: str):
    """``document[a][b][c]`` for ``'a.b.c'``, or ``None`` where a part is missing."""
    node = document
    for part in key.split('.'):
        if not isinstance(node, Mapping) or part not in node:
            return None
        node = node[part]
    return node


def case_hash(document: Mapping) -> str:
    """SHA-256 of the canonical JSON of a full scenario document (sorted keys)."""
    import orjson
    return hashlib.sha256(orjson.dumps(document, option=orjson.OPT_SORT_KEYS)).hexdigest()


def _draw(rng, dispersion: Dispersion, current) -> float:
    if dispersion.distribution == 'uniform':
        return float(rng.uniform(dispersion.low, dispersion.high))
    mean = dispersion.mean
    if mean is None:
        if isinstance(current, bool) or not isinstance(current, (int, float)):
            raise InputError(f'monte_carlo.dispersions.{dispersion.key}',
                             f'the case has {current!r} there; a normal dispersion without '
                             f'mean needs a number to disperse around')
        mean = float(current)
    return float(mean + dispersion.sigma * rng.standard_normal())


def base_document(spec: SweepSpec) -> dict:
    """The base scenario's YAML document, with the spec's ``days`` and the base's name."""
    document = yaml.safe_load(Path(spec.scenario).read_text())
    if not isinstance(document, dict):
        raise InputError('scenario', f'{spec.scenario}: expected a mapping')
    document.setdefault('name', Path(spec.scenario).stem)
    if spec.days is not None:
        document['duration_days'] = spec.days
    # Each case writes where the sweep says: the base's own output directory does not apply.
    document.pop('output', None)
    return document


def expand(spec: SweepSpec, validate: bool = True) -> list[Case]:
    """Every case of the spec, in order: grid points (the last key fastest), each with its
    Monte Carlo samples. Sample ``s`` of grid point ``g`` draws from
    ``numpy.random.default_rng([seed, g, s])``: the same spec gives the same cases whatever
    runs them and in whatever order. Each case's scenario is validated (``validate``)."""
    from .scenario import parse_scenario
    base = base_document(spec)
    keys_ = [k for k, _v in spec.grid]
    cases = []
    seen = {}
    for g, values in enumerate(itertools.product(*(v for _k, v in spec.grid))):
        point = base
        inputs = {}
        if keys_:
            point = copy.deepcopy(base)
            for key, value in zip(keys_, values):
                set_dotted(point, key, value, f'grid.{key}')
                inputs[key] = value
        for s in range(spec.samples):
            document = point
            drawn = dict(inputs)
            if spec.dispersions:
                document = copy.deepcopy(point)
                rng = np.random.default_rng([spec.seed, g, s])
                for dispersion in spec.dispersions:
                    where = f'monte_carlo.dispersions.{dispersion.key}'
                    value = _draw(rng, dispersion, get_dotted(document, dispersion.key))
                    set_dotted(document, dispersion.key, value, where)
                    drawn[dispersion.key] = value
            digest = case_hash(document)
            case = Case(index=len(cases), grid_index=g,
                        sample=s if spec.dispersions else None, inputs=drawn,
                        document=document, hash=digest)
            if digest in seen:
                raise InputError('grid', f'cases {seen[digest]} and {case.index} are the same '
                                         f'scenario ({_describe(drawn)}); each case must differ')
            seen[digest] = case.index
            if validate:
                try:
                    parse_scenario(copy.deepcopy(document), source=spec.scenario)
                except InputError as err:
                    raise InputError(err.field, f'{err.message} (case {case.index}: '
                                                f'{_describe(drawn)})') from None
            cases.append(case)
    return cases


def _describe(inputs: Mapping) -> str:
    return ', '.join(f'{k}={v!r}' for k, v in inputs.items()) or 'the base scenario'


# --- running --------------------------------------------------------------------------
def run_case(task: dict) -> CaseOutcome:
    """Worker body (pool process or Ray task): one case, its output in ``run.log``, never
    raising (a failure is an outcome)."""
    import json
    from .cli import RunFailure
    from .compare import _output_to
    from .runner import RunInterrupted, run
    from .scenario import parse_scenario
    from .summary import write_summary
    began = time.monotonic()
    out = Path(task['out_dir'])
    out.mkdir(parents=True, exist_ok=True)
    write_summary(out / 'case.json', {'id': task['hash'][:12], 'hash': task['hash'],
                                      'index': task['index'], 'inputs': task['inputs'],
                                      'scenario': task['document']})
    status, error = 'finished', None
    try:
        with _output_to(out / 'run.log'):
            scenario = parse_scenario(copy.deepcopy(task['document']), source=task['source'])
            # The other workers have the other cores: no helper processes.
            run(scenario, out_dir=out, controller_timeout_s=task['controller_timeout_s'],
                helpers=False)
    except RunInterrupted as err:
        status, error = 'interrupted', str(err)
    except (RunFailure, InputError) as err:
        status, error = 'failed', str(err)
    except Exception as err:  # noqa: BLE001 - one bad case must not lose the others
        status, error = 'failed', f'{type(err).__name__}: {err}'
    summary = {}
    try:
        summary = json.loads((out / 'summary.json').read_text())
    except (OSError, ValueError):
        pass
    return CaseOutcome(task['hash'][:12], status, error, time.monotonic() - began, 1,
                       summary=summary)


def finished_before(out_dir: Path, case: Case) -> dict | None:
    """The summary of a case a previous sweep finished (same hash), else ``None``."""
    import json
    try:
        record = json.loads((out_dir / 'case.json').read_text())
        summary = json.loads((out_dir / 'summary.json').read_text())
    except (OSError, ValueError):
        return None
    if record.get('hash') == case.hash and summary.get('status') == 'finished':
        return summary
    return None


class Progress:
    """One line across cases: done / running / failed, ETA (``\\r``-rewritten on a
    terminal, a line per change elsewhere)."""

    def __init__(self, total: int, stream=None):
        self.total = total
        self.stream = stream if stream is not None else sys.stderr
        self.began = time.monotonic()
        self.last = ''

    def line(self, done: int, failed: int, running: int, resumed: int, ran: int) -> str:
        remaining = self.total - done - failed
        eta = '0 s' if not remaining else '-'
        if ran and remaining:
            per_case = (time.monotonic() - self.began) / ran
            eta = f'{per_case * remaining:.0f} s'
        return (f'sweep: {done + failed}/{self.total} cases: {done} done ({resumed} resumed), '
                f'{running} running, {failed} failed, ETA {eta}')

    def show(self, done: int, failed: int, running: int, resumed: int, ran: int) -> None:
        self.last = self.line(done, failed, running, resumed, ran)
        tty = getattr(self.stream, 'isatty', lambda: False)()
        self.stream.write(('\r' + self.last) if tty else (self.last + '\n'))
        self.stream.flush()

    def close(self) -> None:
        if getattr(self.stream, 'isatty', lambda: False)():
            self.stream.write('\n')
            self.stream.flush()


def _tasks(spec: SweepSpec, cases: Sequence[Case], out_dir: Path) -> list[dict]:
    return [{'index': c.index, 'hash': c.hash, 'inputs': c.inputs, 'document': c.document,
             'source': spec.scenario, 'out_dir': str(out_dir / 'cases' / c.id),
             'controller_timeout_s': spec.controller_timeout_s} for c in cases]


def _pool_map(tasks: list[dict], workers: int, on_start, on_done) -> None:
    """Run the tasks in a spawned process pool; each failed one is submitted once more."""
    import concurrent.futures
    import multiprocessing
    pool = concurrent.futures.ProcessPoolExecutor(
        max_workers=workers, mp_context=multiprocessing.get_context('spawn'))
    try:
        futures = {}
        for task in tasks:
            futures[pool.submit(run_case, task)] = (task, 1)
        on_start(min(workers, len(tasks)))
        pending = set(futures)
        while pending:
            finished, pending = concurrent.futures.wait(
                pending, return_when=concurrent.futures.FIRST_COMPLETED)
            for future in finished:
                task, attempt = futures.pop(future)
                try:
                    outcome = future.result()
                except Exception as err:  # noqa: BLE001 - the worker process itself died
                    outcome = CaseOutcome(task['hash'][:12], 'failed',
                                          f'the worker process failed: '
                                          f'{type(err).__name__}: {err}', math.nan, attempt)
                outcome.attempts = attempt
                if outcome.status != 'finished' and attempt == 1:
                    retry = pool.submit(run_case, task)
                    futures[retry] = (task, 2)
                    pending.add(retry)
                    on_done(outcome, retried=True)
                    continue
                on_done(outcome, retried=False)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _ray_map(tasks: list[dict], address: str | None, workers: int, on_start, on_done) -> None:
    """The same as :func:`_pool_map` with one Ray task per case (``ray.init`` locally when
    ``address`` is None; the cluster's otherwise)."""
    import ray
    started_here = not ray.is_initialized()
    if started_here:
        kwargs = {'address': address} if address else {'num_cpus': workers}
        ray.init(include_dashboard=False, log_to_driver=False,
                 runtime_env={'env_vars': {k: os.environ[k] for k in _RAY_ENV if k in os.environ}},
                 **kwargs)
    remote = ray.remote(num_cpus=1, max_retries=0)(run_case)
    try:
        refs = {remote.remote(task): (task, 1) for task in tasks}
        on_start(min(workers, len(tasks)))
        while refs:
            ready, _rest = ray.wait(list(refs), num_returns=1)
            for ref in ready:
                task, attempt = refs.pop(ref)
                try:
                    outcome = ray.get(ref)
                except Exception as err:  # noqa: BLE001 - the task's worker died
                    outcome = CaseOutcome(task['hash'][:12], 'failed',
                                          f'the Ray task failed: {type(err).__name__}: {err}',
                                          math.nan, attempt)
                outcome.attempts = attempt
                if outcome.status != 'finished' and attempt == 1:
                    refs[remote.remote(task)] = (task, 2)
                    on_done(outcome, retried=True)
                    continue
                on_done(outcome, retried=False)
    finally:
        if started_here:
            ray.shutdown()


#: What a Ray worker needs from the driver's environment (scripts/_env.sh sets them).
_RAY_ENV = ('PYTHONPATH', 'AMENT_PREFIX_PATH', 'RMW_IMPLEMENTATION',
            'ROS_AUTOMATIC_DISCOVERY_RANGE', 'NUMBA_CACHE_DIR', 'LEO_ROOT', 'LD_LIBRARY_PATH')


def sweep(spec: SweepSpec, out_dir, *, workers: int | None = None, ray: bool = False,
          ray_address: str | None = None, progress: Progress | None | bool = True) -> dict:
    """Run every case of ``spec`` into ``out_dir`` and write the table, the summary and the
    plots; returns the sweep document (also ``DIR/sweep.json``)."""
    out_dir = Path(out_dir)
    cases = expand(spec)
    (out_dir / 'cases').mkdir(parents=True, exist_ok=True)
    workers = workers or max(1, min(len(cases), os.cpu_count() or 1))
    bar = Progress(len(cases)) if progress is True else (progress or None)
    outcomes: dict[str, CaseOutcome] = {}
    todo = []
    for case in cases:
        summary = finished_before(out_dir / 'cases' / case.id, case)
        if summary is not None:
            outcomes[case.id] = CaseOutcome(case.id, 'finished', None,
                                            float(summary.get('wall_s') or math.nan), 0,
                                            resumed=True, summary=summary)
        else:
            todo.append(case)
    state = {'outstanding': len(todo), 'ran': 0}

    def show():
        if bar is None:
            return
        done = sum(1 for o in outcomes.values() if o.status == 'finished')
        resumed = sum(1 for o in outcomes.values() if o.resumed)
        bar.show(done, len(outcomes) - done, min(workers, state['outstanding']), resumed,
                 state['ran'])

    def on_start(_n):
        show()

    def on_done(outcome: CaseOutcome, retried: bool):
        if not retried:             # a retried case stays outstanding
            outcomes[outcome.case_id] = outcome
            state['outstanding'] -= 1
            state['ran'] += 1
        show()

    began = time.monotonic()
    if todo:
        tasks = _tasks(spec, todo, out_dir)
        if ray:
            _ray_map(tasks, ray_address, workers, on_start, on_done)
        else:
            _pool_map(tasks, workers, on_start, on_done)
    show()
    if bar is not None:
        bar.close()
    wall = time.monotonic() - began
    document = write_outputs(spec, cases, outcomes, out_dir, wall_s=wall, workers=workers,
                             backend='ray' if ray else 'pool')
    return document


# --- outputs --------------------------------------------------------------------------
def table(cases: Sequence[Case], outcomes: Mapping[str, CaseOutcome],
          companions: Sequence[str]) -> list[dict]:
    """One row per case: ``case``, ``id``, the inputs (dotted keys), ``status``, ``error``,
    the machine columns, then ``<sc>.<figure>`` for each companion."""
    from .compare import spacecraft_numbers
    import json
    rows = []
    input_keys = list(dict.fromkeys(k for c in cases for k in c.inputs))
    for case in cases:
        outcome = outcomes.get(case.id) or CaseOutcome(case.id, 'failed', 'not run', math.nan, 0)
        row = {'case': case.index, 'id': case.id}
        for key in input_keys:
            value = case.inputs.get(key)
            if isinstance(value, (list, dict)):
                # A list value (one number per companion) is its JSON text, and each item
                # a column of its own: key[0], key[1], ...
                row[key] = json.dumps(value)
                if isinstance(value, list):
                    for i, item in enumerate(value):
                        row[f'{key}[{i}]'] = item
            else:
                row[key] = value
        row.update({'status': outcome.status, 'error': outcome.error,
                    'wall_s': outcome.wall_s, 'attempts': outcome.attempts,
                    'resumed': outcome.resumed})
        numbers = spacecraft_numbers(outcome.summary) if outcome.status == 'finished' else {}
        for sc in companions:
            for figure in FIGURES:
                row[f'{sc}.{figure}'] = (numbers.get(sc) or {}).get(figure)
        rows.append(row)
    names = list(dict.fromkeys(name for row in rows for name in row))
    return [{name: row.get(name) for name in names} for row in rows]


def _companions(cases: Sequence[Case]) -> list[str]:
    names = []
    for case in cases:
        for name, block in (case.document.get('spacecraft') or {}).items():
            if name != 'ref' and not (isinstance(block, Mapping) and block.get('virtual')) \
                    and name not in names:
                names.append(name)
    return names


def _columns(rows: Sequence[dict]) -> dict:
    """Column name -> list of values, every input column typed one way (numbers as float
    where any is a float, else as they are; anything mixed as text)."""
    columns = {name: [row.get(name) for row in rows] for name in rows[0]} if rows else {}
    for name, values in columns.items():
        kinds = {type(v) for v in values if v is not None}
        if kinds <= {int, float} and float in kinds:
            columns[name] = [None if v is None else float(v) for v in values]
        elif len(kinds) > 1:
            columns[name] = [None if v is None else str(v) for v in values]
    return columns


def write_outputs(spec: SweepSpec, cases: Sequence[Case], outcomes: Mapping[str, CaseOutcome],
                  out_dir: Path, *, wall_s: float, workers: int, backend: str) -> dict:
    """sweep.parquet, sweep.csv, sweep.md, sweep.json and plots/."""
    import csv
    import pyarrow as pa
    import pyarrow.parquet as pq
    from .summary import write_summary
    companions = _companions(cases)
    rows = table(cases, outcomes, companions)
    columns = _columns(rows)
    pq.write_table(pa.table(columns), out_dir / 'sweep.parquet.tmp')
    os.replace(out_dir / 'sweep.parquet.tmp', out_dir / 'sweep.parquet')
    with open(out_dir / 'sweep.csv.tmp', 'w', newline='') as handle:
        writer = csv.writer(handle)
        writer.writerow(list(columns))
        for i in range(len(rows)):
            writer.writerow(['' if columns[c][i] is None else
                             (repr(columns[c][i]) if isinstance(columns[c][i], float)
                              else columns[c][i]) for c in columns])
    os.replace(out_dir / 'sweep.csv.tmp', out_dir / 'sweep.csv')
    counts = {'cases': len(cases),
              'finished': sum(1 for r in rows if r['status'] == 'finished'),
              'failed': sum(1 for r in rows if r['status'] != 'finished'),
              'resumed': sum(1 for r in rows if r['resumed']),
              'retried': sum(1 for r in rows if r['attempts'] == 2)}
    document = {'name': spec.name, 'spec': spec.source, 'scenario': spec.scenario,
                'days': spec.days, 'backend': backend, 'workers': workers, 'wall_s': wall_s,
                'counts': counts,
                'inputs': list(rows[0])[2:list(rows[0]).index('status')] if rows else [],
                'companions': companions, 'rows': rows}
    write_summary(out_dir / 'sweep.json', document)
    (out_dir / 'sweep.md').write_text(render_markdown(document))
    try:
        write_plots(document, out_dir / 'plots')
    except Exception as err:  # noqa: BLE001 - the table matters more than a figure
        document['plots_error'] = f'{type(err).__name__}: {err}'
    return document


def render_markdown(document: Mapping) -> str:
    """sweep.md: a title, the counts and one row per case (inputs, status, per companion
    Delta-V per day and in-band view zenith mean)."""
    inputs = [k for k in document['inputs'] if not k.endswith(']')]
    companions = document['companions']
    c = document['counts']
    head = ['case', 'id', *inputs, 'status']
    for sc in companions:
        head += [f'{sc} ΔV/day [m/s]', f'{sc} θ in band [deg]', f'{sc} αz err rms [deg]']
    out = [f'# Sweep {document["name"]}: {c["cases"]} cases over {Path(document["scenario"]).stem}'
           f' ({document["days"] if document["days"] is not None else "scenario"} days)', '',
           f'{c["finished"]} finished ({c["resumed"]} from an earlier sweep), {c["failed"]} '
           f'failed, {c["retried"]} retried; {document["backend"]} with {document["workers"]} '
           f'workers, {document["wall_s"]:.1f} s.', '',
           '| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]

    def cell(value, fmt='.4g'):
        if value is None or (isinstance(value, float) and not math.isfinite(value)):
            return '-'
        return format(value, fmt) if isinstance(value, float) else str(value)
    for row in document['rows']:
        status = row['status'] if row['status'] == 'finished' else \
            f'{row["status"]}: {row["error"]}'
        cells = [str(row['case']), row['id'], *(cell(row[k]) for k in inputs), status]
        for sc in companions:
            cells += [cell(row[f'{sc}.dv_per_day_m_s']), cell(row[f'{sc}.theta_in_band_mean_deg']),
                      cell(row[f'{sc}.alpha_z_error_rms_deg'], '.3g')]
        out.append('| ' + ' | '.join(x.replace('|', '\\|').replace('\n', ' ') for x in cells)
                   + ' |')
    return '\n'.join(out) + '\n'


def write_plots(document: Mapping, plots_dir: Path) -> list[Path]:
    """The trade-offs: per companion Delta-V per day against the alpha_z error (RMS), and
    the in-band view zenith mean and Delta-V per day against every numeric input."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    plots_dir.mkdir(parents=True, exist_ok=True)
    rows = [r for r in document['rows'] if r['status'] == 'finished']
    written = []

    def scatter(name, x_of, y_key, xlabel, ylabel):
        fig, ax = plt.subplots(figsize=(6, 4))
        plotted = False
        for sc in document['companions']:
            pts = [(x_of(r, sc), r.get(f'{sc}.{y_key}')) for r in rows]
            pts = [(x, y) for x, y in pts if isinstance(x, (int, float)) and
                   isinstance(y, (int, float)) and not isinstance(x, bool)]
            if pts:
                xs, ys = zip(*sorted(pts))
                ax.plot(xs, ys, 'o-' if len(pts) > 1 else 'o', label=sc)
                plotted = True
        if not plotted:
            plt.close(fig)
            return
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend()
        fig.tight_layout()
        path = plots_dir / f'{name}.png'
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)

    scatter('dv_vs_alpha_z_error', lambda r, sc: r.get(f'{sc}.alpha_z_error_rms_deg'),
            'dv_per_day_m_s', 'alpha_z error RMS [deg]', 'ΔV per day [m/s]')
    for key in document['inputs']:
        values = [r.get(key) for r in rows]
        if not values or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                 for v in values):
            continue
        slug = key.replace('.', '_')
        scatter(f'theta_vs_{slug}', lambda r, sc, k=key: r.get(k), 'theta_in_band_mean_deg',
                key, 'in-band view zenith mean [deg]')
        scatter(f'dv_vs_{slug}', lambda r, sc, k=key: r.get(k), 'dv_per_day_m_s', key,
                'ΔV per day [m/s]')
    return written
