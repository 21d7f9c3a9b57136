"""``leo compare``: one scenario under several controllers, side by side.

Each controller's run is an ordinary :func:`leo_bringup.runner.run` in a worker process of a
pool (``spawn``: no DDS state is forked), on its own leased DDS domain, writing
``DIR/<controller>/{run.mcap, summary.json, run.log}`` (the log: the nodes' ROS logging;
``leo compare`` itself prints one line per finished run). Then one comparison of every run:

- ``DIR/compare.json``: per controller its status, error and wall time, and per spacecraft
  the numbers of :data:`COLUMNS` (from ``summary.json``: the ``spacecraft`` burns, the
  ``geometry`` block, the ``science`` block's in-band view zenith mean and spread);
- ``DIR/compare.md``: those numbers as a Markdown table (a failed run is one row with its
  error);
- ``DIR/compare.html``: the table and the plots (self-contained, PNGs inline) overlaying the
  controllers: cumulative Delta-V against time, the view zenith in band against time, the
  relative motion in the reference's RTN y-z plane.

The runs longest-first: controllers that answer every sample (``needs_states``) before those
that plan the whole run at once, so a pool of fewer workers than runs ends sooner.
"""

from __future__ import annotations

import base64
import contextlib
import html
import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from leo_dynamics.validation import InputError

#: Per spacecraft: (key in compare.json, Markdown/HTML column heading, format).
COLUMNS = (
    ('dv_per_day_m_s', 'ΔV/day [m/s]', '.4g'),
    ('dv_total_m_s', 'ΔV total [m/s]', '.4g'),
    ('burns', 'burns', 'd'),
    ('alpha_y_error_max_deg', 'αy err max [deg]', '.3g'),
    ('alpha_y_error_rms_deg', 'αy err rms [deg]', '.3g'),
    ('alpha_z_error_max_deg', 'αz err max [deg]', '.3g'),
    ('alpha_z_error_rms_deg', 'αz err rms [deg]', '.3g'),
    ('centre_drift_km_per_day', 'centre drift [km/day]', '.3g'),
    ('centre_drift_total_km', 'centre drift total [km]', '.3g'),
    ('argp_error_max_deg', 'ω err max [deg]', '.3g'),
    ('argp_error_rms_deg', 'ω err rms [deg]', '.3g'),
    ('theta_in_band_mean_deg', 'θ in band mean [deg]', '.4g'),
    ('theta_in_band_std_deg', 'θ in band std [deg]', '.3g'),
)
#: The figures of compare.html, in page order.
FIGURES = ('delta_v', 'view_zenith', 'relative_yz')
#: Most points per plotted line (longer series are thinned evenly).
PLOT_POINTS = 4000


def parse_controllers(text, field: str = 'controllers') -> list[str]:
    """``a,b,c`` (or a list) -> names; empty entries, an empty list and duplicates are
    :class:`InputError` naming ``field``."""
    names = [n.strip() for n in text.split(',')] if isinstance(text, str) else list(text)
    if not names or names == ['']:
        raise InputError(field, 'expected a comma-separated list of controllers, got none')
    if any(not isinstance(n, str) or not n for n in names):
        raise InputError(field, f'got {text!r}; an entry is empty')
    seen = set()
    for name in names:
        if name in seen:
            raise InputError(field, f'{name!r} is listed twice; each controller runs once')
        seen.add(name)
    return names


def validate(scenario, controllers: Sequence[str], *, days: float | None = None,
             field: str = 'controllers') -> list:
    """The scenario with each controller applied (and ``days``), every one validated before
    anything runs; an external controller is refused (it would need its own node)."""
    from .scenario import external_controller
    out = []
    for name in controllers:
        if external_controller(name) is not None:
            raise InputError(field, f'{name!r}: external controllers cannot be compared (each '
                                    f'would need its node started by hand); run them with '
                                    f'leo sim')
        try:
            out.append(scenario.with_overrides(days=days, controller=name))
        except InputError as err:
            if err.field == 'controller':       # name the option the user typed
                raise InputError(field, err.message) from None
            raise
    return out


@dataclass
class RunOutcome:
    """What one worker sends back."""

    controller: str
    status: str
    error: str | None
    wall_s: float
    out_dir: str
    series: dict


def _thin(n: int, points: int = PLOT_POINTS) -> slice:
    return slice(None, None, max(1, math.ceil(n / points)))


def plot_series(bag_path, scenario) -> dict:
    """What the plots need from one run's bag, thinned to :data:`PLOT_POINTS` per line:
    per companion the in-band view zenith ``(t_days, theta_deg)`` and the RTN y-z relative
    positions ``(y_km, z_km)``."""
    from leo_dynamics.frames import relative_state_rtn
    from .summary import read_run_series
    series = read_run_series(bag_path, scenario, means=False)    # (plots need no means)
    names = list(series.names)
    out: dict = {'zenith': {}, 'yz': {}}
    reference = 'ref' if 'ref' in names else None
    for sc in scenario.maneuverable:
        if sc in series.angles:
            t, theta, in_band = series.angles[sc]
            t, theta = t[in_band], theta[in_band]
            step = _thin(t.size)
            out['zenith'][sc] = (t[step] / 86400.0, theta[step])
        if reference is not None and series.t_s.size:
            rel = relative_state_rtn(series.states[:, names.index(reference)],
                                     series.states[:, names.index(sc)])
            step = _thin(rel.shape[0])
            out['yz'][sc] = (rel[step, 1] / 1e3, rel[step, 2] / 1e3)
    return out


@contextlib.contextmanager
def _output_to(path: Path):
    """This process's stdout and stderr (file descriptors 1 and 2: the ROS loggers' too) into
    ``path`` for the duration (the runs of a pool would interleave their logs otherwise)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with open(path, 'ab') as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        try:
            yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)


def _run_one(task: dict) -> RunOutcome:
    """Worker body: one run, its output in ``<out_dir>/run.log``, never raising (a failure is
    an outcome)."""
    from .cli import RunFailure
    from .runner import RunInterrupted, run
    began = time.monotonic()
    scenario = task['scenario']
    out = Path(task['out_dir'])
    out.mkdir(parents=True, exist_ok=True)
    (out / 'run.log').unlink(missing_ok=True)
    status, error = 'finished', None
    try:
        with _output_to(out / 'run.log'):
            run(scenario, out_dir=out, controller_timeout_s=task['controller_timeout_s'])
    except RunInterrupted as err:
        status, error = 'interrupted', str(err)
    except RunFailure as err:
        status, error = 'failed', str(err)
    except Exception as err:  # noqa: BLE001 - one bad run must not lose the others
        status, error = 'failed', f'{type(err).__name__}: {err}'
    series: dict = {'zenith': {}, 'yz': {}}
    if (out / 'run.mcap').exists():
        try:
            series = plot_series(out / 'run.mcap', scenario)
        except Exception:  # noqa: BLE001 - a run without plottable data still compares
            pass
    return RunOutcome(scenario.controller, status, error, time.monotonic() - began,
                      str(out), series)


def _cost_order(scenarios) -> list:
    """Longest first: controllers that are asked at every sample before those that are not."""
    from leo_guidance.controllers import controller_class
    return sorted(scenarios, key=lambda s: not getattr(controller_class(s.controller),
                                                       'needs_states', True))


def run_all(scenarios, out_dir, *, workers: int | None = None,
            controller_timeout_s: float = 30.0,
            progress: Callable[[RunOutcome, int, int], None] | None = None) -> list[RunOutcome]:
    """Run each scenario (one per controller) in a pool of ``workers`` processes (default
    min(runs, CPU count)); outcomes in the order of ``scenarios``."""
    import concurrent.futures
    import multiprocessing
    out_dir = Path(out_dir)
    workers = workers or min(len(scenarios), os.cpu_count() or 1)
    tasks = [{'scenario': s, 'out_dir': str(out_dir / s.controller),
              'controller_timeout_s': controller_timeout_s} for s in _cost_order(scenarios)]
    outcomes: dict[str, RunOutcome] = {}
    pool = concurrent.futures.ProcessPoolExecutor(
        max_workers=workers, mp_context=multiprocessing.get_context('spawn'))
    try:
        futures = {pool.submit(_run_one, task): task for task in tasks}
        for future in concurrent.futures.as_completed(futures):
            task = futures[future]
            try:
                outcome = future.result()
            except Exception as err:  # noqa: BLE001 - the worker process itself died
                outcome = RunOutcome(task['scenario'].controller, 'failed',
                                     f'the worker process failed: {type(err).__name__}: {err}',
                                     math.nan, task['out_dir'], {'zenith': {}, 'yz': {}})
            outcomes[outcome.controller] = outcome
            if progress is not None:
                progress(outcome, len(outcomes), len(tasks))
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    return [outcomes[s.controller] for s in scenarios]


def _read_summary(out_dir) -> dict:
    try:
        return json.loads((Path(out_dir) / 'summary.json').read_text())
    except (OSError, ValueError):
        return {}


def spacecraft_numbers(summary: dict) -> dict:
    """Per spacecraft, the :data:`COLUMNS` numbers of one run's summary (``None`` where the
    summary has none)."""
    geometry = (summary.get('geometry') or {}).get('spacecraft') or {}
    science = summary.get('science') or {}
    out = {}
    for sc, burns in (summary.get('spacecraft') or {}).items():
        g = geometry.get(sc) or {}
        z = science.get(sc) if isinstance(science.get(sc), dict) else {}
        out[sc] = {
            'dv_per_day_m_s': burns.get('dv_per_day_m_s'),
            'dv_total_m_s': burns.get('dv_total_m_s'),
            'burns': burns.get('burns'),
            'alpha_y_error_max_deg': (g.get('alpha_y') or {}).get('error_max_deg'),
            'alpha_y_error_rms_deg': (g.get('alpha_y') or {}).get('error_rms_deg'),
            'alpha_z_error_max_deg': (g.get('alpha_z') or {}).get('error_max_deg'),
            'alpha_z_error_rms_deg': (g.get('alpha_z') or {}).get('error_rms_deg'),
            'centre_drift_km_per_day': (g.get('centre') or {}).get('drift_km_per_day'),
            'centre_drift_total_km': (g.get('centre') or {}).get('drift_total_km'),
            'argp_error_max_deg': (g.get('argp') or {}).get('error_max_deg'),
            'argp_error_rms_deg': (g.get('argp') or {}).get('error_rms_deg'),
            'theta_in_band_mean_deg': z.get('theta_in_band_mean_deg'),
            'theta_in_band_std_deg': z.get('theta_in_band_std_deg'),
        }
    return out


def comparison(scenario_name: str, days: float, outcomes: Sequence[RunOutcome],
               summaries: dict, *, workers: int, wall_s: float) -> dict:
    """The compare.json document from the outcomes and each run's summary.json."""
    runs = {}
    for outcome in outcomes:
        summary = summaries.get(outcome.controller) or {}
        runs[outcome.controller] = {
            'status': outcome.status,
            'error': outcome.error,
            'wall_s': outcome.wall_s,
            'run_wall_s': summary.get('wall_s'),
            'sim_s': summary.get('sim_s'),
            'dir': outcome.out_dir,
            'spacecraft': spacecraft_numbers(summary),
            'maneuvers': {sc: [[m['epoch_s'], m['dv_m_s']] for m in b.get('maneuvers', [])]
                          for sc, b in (summary.get('spacecraft') or {}).items()},
        }
    return {'scenario': scenario_name, 'days': days, 'controllers': list(runs),
            'workers': workers, 'wall_s': wall_s, 'columns': [c[0] for c in COLUMNS],
            'runs': runs}


def _cell(value, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return '-'
    return format(value, fmt)


def table_rows(document: dict) -> list[list[str]]:
    """The table: a header row, then per controller and spacecraft a row; a run that did not
    finish is one row whose status carries its error."""
    rows = [['controller', 'spacecraft', 'status'] + [c[1] for c in COLUMNS]]
    for name, entry in document['runs'].items():
        status = entry['status']
        if entry['status'] != 'finished':
            status = f'{status}: {entry.get("error") or "no reason given"}'
            rows.append([name, '-', status] + ['-'] * len(COLUMNS))
            continue
        for sc, numbers in entry['spacecraft'].items():
            rows.append([name, sc, status] + [_cell(numbers.get(key), fmt)
                                              for key, _h, fmt in COLUMNS])
    return rows


def render_markdown(document: dict) -> str:
    """compare.md: a title line and the table (``|`` in an error escaped)."""
    rows = table_rows(document)

    def line(cells):
        return '| ' + ' | '.join(c.replace('|', '\\|').replace('\n', ' ') for c in cells) + ' |'
    out = [f'# {document["scenario"]}: {", ".join(document["controllers"])} '
           f'({document["days"]:g} days)', '',
           line(rows[0]), '|' + '---|' * len(rows[0])]
    out += [line(r) for r in rows[1:]]
    return '\n'.join(out) + '\n'


def _cumulative_dv(maneuvers, days: float):
    """(t_days, cumulative |dv| m/s) as a step line from 0 to the end of the run."""
    points = sorted(maneuvers)
    t = [0.0]
    dv = [0.0]
    total = 0.0
    for epoch_s, magnitude in points:
        t += [epoch_s / 86400.0, epoch_s / 86400.0]
        dv += [total, total + magnitude]
        total += magnitude
    t.append(days)
    dv.append(total)
    return np.array(t), np.array(dv)


def render_figures(document: dict, series: dict) -> dict[str, bytes]:
    """The three figures as PNG bytes (keys :data:`FIGURES`); ``series``: controller ->
    :func:`plot_series`."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from .report import _colours, _png
    controllers = document['controllers']
    colours = _colours(controllers)
    companions = sorted({sc for entry in document['runs'].values()
                         for sc in entry['spacecraft']}
                        | {sc for s in series.values() for sc in s.get('yz', {})})
    n = max(1, len(companions))
    figures = {}

    def panels(title, xlabel, ylabel):
        fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.8), squeeze=False,
                                 layout='constrained')
        fig.suptitle(title)
        for ax, sc in zip(axes[0], companions or ['(no spacecraft)']):
            ax.set_title(sc)
            ax.set_xlabel(xlabel)
            ax.set_ylabel(ylabel)
            ax.grid(alpha=0.3)
        return fig, axes[0]

    fig, axes = panels('cumulative ΔV', 'time [days]', 'ΔV [m/s]')
    for name in controllers:
        maneuvers = document['runs'][name].get('maneuvers', {})
        for ax, sc in zip(axes, companions):
            t, dv = _cumulative_dv(maneuvers.get(sc, []), document['days'])
            ax.plot(t, dv, color=colours[name], label=name)
    axes[0].legend(fontsize='small')
    figures['delta_v'] = _png(fig)

    fig, axes = panels('view zenith in band', 'time [days]', 'θ [deg]')
    for name in controllers:
        for ax, sc in zip(axes, companions):
            t, theta = series.get(name, {}).get('zenith', {}).get(sc, ((), ()))
            ax.plot(t, theta, '.', ms=1.5, color=colours[name], label=name)
    axes[0].legend(fontsize='small', markerscale=6)
    figures['view_zenith'] = _png(fig)

    fig, axes = panels('relative motion, reference RTN frame', 'along-track y [km]',
                       'cross-track z [km]')
    for name in controllers:
        for ax, sc in zip(axes, companions):
            y, z = series.get(name, {}).get('yz', {}).get(sc, ((), ()))
            ax.plot(y, z, lw=0.6, color=colours[name], label=name)
    for ax in axes:
        ax.set_aspect('equal', adjustable='datalim')
    axes[0].legend(fontsize='small')
    figures['relative_yz'] = _png(fig)
    return figures


def render_html(document: dict, figures: dict[str, bytes]) -> str:
    """compare.html: self-contained (the figures as data URIs)."""
    esc = html.escape
    rows = table_rows(document)
    head = '<tr>' + ''.join(f'<th>{esc(c)}</th>' for c in rows[0]) + '</tr>'
    body = ''.join('<tr>' + ''.join(f'<td>{esc(c)}</td>' for c in r) + '</tr>'
                   for r in rows[1:])
    title = (f'{document["scenario"]}: {", ".join(document["controllers"])} '
             f'({document["days"]:g} days)')
    images = ''.join(
        f'<h2>{esc(name.replace("_", " "))}</h2><img alt="{esc(name)}" '
        f'src="data:image/png;base64,{base64.b64encode(figures[name]).decode()}">'
        for name in FIGURES if name in figures)
    return ('<!DOCTYPE html>\n<html><head><meta charset="utf-8">'
            f'<title>{esc(title)}</title>'
            '<style>body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}'
            'th,td{border:1px solid #999;padding:0.2em 0.5em;text-align:right}'
            'td:nth-child(-n+3),th{text-align:left}img{max-width:100%}</style></head><body>\n'
            f'<h1>{esc(title)}</h1>\n<p>{len(document["runs"])} runs, {document["workers"]} '
            f'worker(s), {document["wall_s"]:.1f} s</p>\n'
            f'<table>{head}{body}</table>\n{images}\n</body></html>\n')


def write_comparison(out_dir, document: dict, series: dict) -> list[str]:
    """Render everything, then write compare.json, compare.md and (last) compare.html, each
    through a temporary name and a rename; returns the paths."""
    from .report import _write_atomically
    from .summary import to_jsonable
    out_dir = Path(out_dir)
    figures = render_figures(document, series)
    page = render_html(document, figures)
    files = []
    for name, data in (('compare.json', json.dumps(to_jsonable(document), indent=1) + '\n'),
                       ('compare.md', render_markdown(document)), ('compare.html', page)):
        _write_atomically(out_dir / name, data.encode())
        files.append(str(out_dir / name))
    return files


def compare(scenario, controllers, *, days: float | None = None, out_dir,
            workers: int | None = None, controller_timeout_s: float = 30.0,
            progress: Callable[[RunOutcome, int, int], None] | None = None) -> dict:
    """Run ``scenario`` under each of ``controllers`` and write the comparison into
    ``out_dir``; returns compare.json's document with ``files`` added.

    Raises
    ------
    InputError
        Bad input (``controllers``, ``workers``, ``days``, the scenario): nothing runs.
    """
    from leo_dynamics.validation import in_range
    from .runner import as_scenario
    names = parse_controllers(controllers)
    scenario = as_scenario(scenario)
    scenarios = validate(scenario, names, days=days)
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, int):
            raise InputError('workers', f'got {workers!r}; expected a whole number >= 1')
        in_range('workers', workers, 1, 256)
    in_range('controller_timeout_s', controller_timeout_s, 0.0, 3600.0, low_open=True, unit='s')
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError('out', f'{str(out_dir)!r} is a file; allowed: a directory')
    out_dir.mkdir(parents=True, exist_ok=True)
    workers = workers or min(len(scenarios), os.cpu_count() or 1)
    began = time.monotonic()
    outcomes = run_all(scenarios, out_dir, workers=workers,
                       controller_timeout_s=controller_timeout_s, progress=progress)
    wall_s = time.monotonic() - began
    summaries = {o.controller: _read_summary(o.out_dir) for o in outcomes}
    document = comparison(scenario.name, scenarios[0].duration_days, outcomes, summaries,
                          workers=workers, wall_s=wall_s)
    files = write_comparison(out_dir, document, {o.controller: o.series for o in outcomes})
    return dict(document, files=files)


def print_progress(outcome: RunOutcome, done: int, total: int) -> None:
    """A line on stderr per finished run."""
    what = outcome.status if outcome.error is None else f'{outcome.status}: {outcome.error}'
    sys.stderr.write(f'leo compare: [{done}/{total}] {outcome.controller} {what} '
                     f'({outcome.wall_s:.1f} s)\n')
    sys.stderr.flush()
