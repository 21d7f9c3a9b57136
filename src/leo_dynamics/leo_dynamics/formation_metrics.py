"""How well a formation holds its designed geometry, from time series of inertial states.

Pure library (numpy, no ROS): the ``geometry`` block of ``summary.json`` and ``leo compare``
are built on it. Inputs are SI (s, m, m/s, ``eci``); the summary speaks degrees and km.

For each companion, against the virtual reference (Hughes & Mailhe Sec. 3; PAPER_NOTES):

``alpha_y`` (along-track size)
    ``2 e`` with ``e`` the companion's **mean** eccentricity (Eq. 12 read as e_c = alpha_y / 2,
    alpha_y in radians).
``alpha_z`` (cross-track size)
    The angle between the companion's and the reference's **mean** orbit normals (the angle
    Eq. 39 sets through the node offset).
design values
    The same two quantities computed the same way from the designed states at the epoch (the
    scenario's ``designed_states0``), so a formation flying exactly its design shows zero
    error whatever the mean-element theory leaves over.
ellipse centre
    The companion's along-track position in the reference's rotating RTN frame
    (:func:`leo_dynamics.frames.relative_state_rtn`, y component), averaged over one
    anomalistic period of the companion (a sliding window, the exact period through a
    cumulative trapezoid integral): the centre of the relative ellipse. Its drift [km/day] is
    the least-squares slope of the averaged centre; ``total`` is its last value minus its
    first.
mean argument of periapsis error
    Mean omega minus the designed mean omega **at the epoch** (wrapped to (-180, 180] deg).
    The design leaves the secular omega drift (Eq. 6) to the controller, and the keeping
    controllers restore the designed omega, so a kept formation shows a bounded error and an
    uncontrolled one grows at the differential J2 rate; comparing with the designed value
    advanced by :mod:`leo_dynamics.secular` would instead show zero for the uncontrolled
    formation and hide exactly what keeping is for.

Mean elements are Brouwer's (:func:`leo_dynamics.mean_elements.osculating_to_mean_state`,
first order in J2, short- and long-period terms removed) for every sample, so the sizes and
omega have the O(J2^2) jitter of first-order theory (~1e-4 deg in alpha_y) and no
windowing; the reference's osculating states are used only for the RTN frame and its mean
normal.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .constants import DEFAULT_EARTH, EarthModel
from .elements import wrap_pi
from .frames import relative_state_rtn
from .mean_elements import osculating_to_mean_state
from .secular import secular_rates
from .validation import InputError

__all__ = ['MeanGeometry', 'CompanionGeometry', 'mean_geometry', 'mean_geometries',
           'orbit_normals', 'orbit_average', 'formation_geometry_series', 'geometry_summary',
           'formation_geometry']

SECONDS_PER_DAY = 86400.0


@dataclass(frozen=True)
class MeanGeometry:
    """Mean elements of states that the geometry needs [m, rad], each shape (...)."""

    a: np.ndarray
    e: np.ndarray
    inc: np.ndarray
    raan: np.ndarray
    argp: np.ndarray

    @property
    def normal(self) -> np.ndarray:
        """Unit mean orbit normal, shape (..., 3)."""
        return orbit_normals(self.inc, self.raan)


def orbit_normals(inc, raan) -> np.ndarray:
    """Unit orbit normals of inclinations and nodes [rad]: (sin i sin O, -sin i cos O, cos i)."""
    inc = np.asarray(inc, dtype=float)
    raan = np.asarray(raan, dtype=float)
    return np.stack([np.sin(inc) * np.sin(raan), -np.sin(inc) * np.cos(raan), np.cos(inc)],
                    axis=-1)


def mean_geometry(states, earth: EarthModel = DEFAULT_EARTH) -> MeanGeometry:
    """Brouwer mean elements of osculating inertial states ``(..., 6)`` [m, m/s]."""
    states = np.asarray(states, dtype=float)
    mean = osculating_to_mean_state(states[..., :3], states[..., 3:], earth)
    return MeanGeometry(*(np.asarray(x, dtype=float) for x in
                          (mean.a, mean.e, mean.inc, mean.raan, mean.argp)))


def mean_geometries(series, earth: EarthModel = DEFAULT_EARTH) -> list[MeanGeometry]:
    """:func:`mean_geometry` of each state series, two at a time in threads on a machine
    with two cores or more: numpy's element-wise loops release the GIL, and a month of
    minute samples of four spacecraft took 0.56 s so against 0.95 s one after the other.
    The results are those of the serial calls, bit for bit."""
    if len(series) < 2 or (os.cpu_count() or 1) < 2:
        return [mean_geometry(states, earth) for states in series]
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(max_workers=2, thread_name_prefix='mean-geometry') as pool:
        return list(pool.map(lambda states: mean_geometry(states, earth), series))


def _angle_between(n1, n2) -> np.ndarray:
    """Angle [rad] between unit vectors (atan2 form: accurate for small angles too)."""
    return np.arctan2(np.linalg.norm(np.cross(n1, n2), axis=-1),
                      np.einsum('...i,...i->...', n1, n2))


def orbit_average(t_s, values, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Sliding averages of ``values`` over windows ``[t_k, t_k + period_s]``.

    One window starts at every sample whose window ends within the series; the integral
    is the trapezoid rule on the samples, its end inside a sample interval interpolated
    linearly. Returns the window mid-times and the averages (both empty when the series is
    shorter than one period).
    """
    t = np.asarray(t_s, dtype=float)
    y = np.asarray(values, dtype=float)
    if not (math.isfinite(period_s) and period_s > 0.0):
        raise InputError('period_s', f'got {period_s!r}; allowed range (0, inf) s')
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(t))])
    starts = t[t + period_s <= t[-1] + 1e-9 * period_s] if t.size else t
    if starts.size == 0:
        return np.empty(0), np.empty(0)
    ends = np.minimum(starts + period_s, t[-1])
    start_integral = integral[:starts.size]
    # Within a sample interval the integral grows by the trapezoid of the linearly
    # interpolated values; np.interp of the cumulative integral is that to O(dt^2 y'').
    average = (np.interp(ends, t, integral) - start_integral) / period_s
    return starts + 0.5 * period_s, average


@dataclass(frozen=True)
class CompanionGeometry:
    """One companion's geometry over a run (SI: s, rad, m)."""

    t_s: np.ndarray
    alpha_y: np.ndarray
    alpha_z: np.ndarray
    argp_error: np.ndarray
    along_track_m: np.ndarray
    centre_t_s: np.ndarray
    centre_m: np.ndarray
    period_s: float
    alpha_y_design: float
    alpha_z_design: float
    argp_design: float


def _check_series(name: str, states, k: int) -> np.ndarray:
    states = np.asarray(states, dtype=float)
    if states.shape != (k, 6):
        raise InputError(name, f'got shape {list(states.shape)}; expected ({k}, 6) matching t_s')
    if not np.all(np.isfinite(states)):
        raise InputError(name, 'expected finite states')
    return states


def formation_geometry_series(t_s, reference_states, companion_states: Mapping,
                              designed_reference_state, designed_states: Mapping,
                              earth: EarthModel = DEFAULT_EARTH, *,
                              reference_mean: MeanGeometry | None = None,
                              companion_means: Mapping[str, MeanGeometry] | None = None,
                              ) -> dict[str, CompanionGeometry]:
    """Per companion, the time series of the module's quantities.

    Parameters
    ----------
    t_s : array_like, shape (K,)
        Strictly increasing sample times [s].
    reference_states : array_like, shape (K, 6)
        The reference's osculating states [m, m/s] ``eci`` at ``t_s``.
    companion_states : mapping of str to array_like (K, 6)
        Each companion's osculating states at ``t_s``.
    designed_reference_state : array_like, shape (6,)
        The reference's designed state at the epoch.
    designed_states : mapping of str to array_like (6,)
        Each companion's designed state at the epoch (every companion of
        ``companion_states`` must have one).
    earth : EarthModel
    reference_mean, companion_means : MeanGeometry, mapping of str to MeanGeometry, optional
        :func:`mean_geometry` of ``reference_states`` and of each companion's states, where
        the caller has them already (the summary's bag analysis computes them as the bag is
        read); the others are computed here.
    """
    t = np.asarray(t_s, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError('t_s', 'expected at least 2 finite, strictly increasing times')
    k = t.size
    ref = _check_series('reference_states', reference_states, k)
    series = {}
    for name, states in companion_states.items():
        series[name] = _check_series(f'companion_states.{name}', states, k)
        if name not in designed_states:
            raise InputError(f'designed_states.{name}', 'missing: every companion needs its '
                                                        'designed state at the epoch')
    given = {**(companion_means or {})}
    if reference_mean is not None:
        given[None] = reference_mean
    for key, mean in given.items():
        if np.shape(mean.a) != (k,):
            raise InputError(f'companion_means.{key}' if key else 'reference_mean',
                             f'expected mean elements of the {k} samples, got shape '
                             f'{np.shape(mean.a)}')
    keys = [None, *series]
    missing = [key for key in keys if key not in given]
    states_of = {None: ref, **series}
    given.update(zip(missing, mean_geometries([states_of[key] for key in missing], earth)))
    ref_mean, means = given[None], [given[name] for name in series]
    design_ref = mean_geometry(np.asarray(designed_reference_state, dtype=float), earth)
    out = {}
    for (name, states), mean in zip(series.items(), means):
        design = mean_geometry(np.asarray(designed_states[name], dtype=float), earth)
        along = relative_state_rtn(ref, states)[:, 1]
        rates = secular_rates(np.median(mean.a), np.median(mean.e), np.median(mean.inc), earth)
        period = float(2.0 * math.pi / rates.mean_anomaly_dot)
        centre_t, centre = orbit_average(t, along, period)
        out[name] = CompanionGeometry(
            t_s=t, alpha_y=2.0 * mean.e, alpha_z=_angle_between(mean.normal, ref_mean.normal),
            argp_error=np.asarray(wrap_pi(mean.argp - design.argp), dtype=float),
            along_track_m=along, centre_t_s=centre_t, centre_m=centre, period_s=period,
            alpha_y_design=float(2.0 * design.e),
            alpha_z_design=float(_angle_between(design.normal, design_ref.normal)),
            argp_design=float(design.argp))
    return out


def _error_stats(values, design: float) -> dict:
    err = np.degrees(np.asarray(values) - design)
    worst = int(np.argmax(np.abs(err)))
    return {'error_max_deg': float(err[worst]), 'error_rms_deg': float(np.sqrt(np.mean(err ** 2))),
            'error_final_deg': float(err[-1])}


def geometry_summary(series: Mapping[str, CompanionGeometry]) -> dict:
    """The ``geometry`` block: per companion, degrees and km (``None`` where undefined).

    Keys per companion: ``alpha_y`` and ``alpha_z`` (``design_deg``, ``initial_deg``,
    ``final_deg``, ``error_max_deg`` (the signed error of largest magnitude),
    ``error_rms_deg``, ``error_final_deg``); ``centre`` (``period_s`` of the averaging,
    ``initial_km``, ``final_km``, ``drift_km_per_day``, ``drift_total_km``; null values for a
    series shorter than one period); ``argp`` (``design_deg``, and the mean omega error's
    ``error_max_deg``, ``error_rms_deg``, ``error_final_deg``, ``rate_deg_per_day`` (least
    squares)); ``samples``, ``span_s``.
    """
    out = {}
    for name, g in series.items():
        centre: dict = {'period_s': g.period_s, 'initial_km': None, 'final_km': None,
                        'drift_km_per_day': None, 'drift_total_km': None}
        if g.centre_m.size >= 2:
            slope = np.polyfit(g.centre_t_s, g.centre_m, 1)[0]
            centre.update(initial_km=float(g.centre_m[0]) / 1e3,
                          final_km=float(g.centre_m[-1]) / 1e3,
                          drift_km_per_day=float(slope) * SECONDS_PER_DAY / 1e3,
                          drift_total_km=float(g.centre_m[-1] - g.centre_m[0]) / 1e3)
        elif g.centre_m.size == 1:
            centre.update(initial_km=float(g.centre_m[0]) / 1e3,
                          final_km=float(g.centre_m[0]) / 1e3)
        argp_rate = np.polyfit(g.t_s, np.unwrap(g.argp_error), 1)[0]
        out[name] = {
            'alpha_y': {'design_deg': math.degrees(g.alpha_y_design),
                        'initial_deg': math.degrees(g.alpha_y[0]),
                        'final_deg': math.degrees(g.alpha_y[-1]),
                        **_error_stats(g.alpha_y, g.alpha_y_design)},
            'alpha_z': {'design_deg': math.degrees(g.alpha_z_design),
                        'initial_deg': math.degrees(g.alpha_z[0]),
                        'final_deg': math.degrees(g.alpha_z[-1]),
                        **_error_stats(g.alpha_z, g.alpha_z_design)},
            'centre': centre,
            'argp': {'design_deg': math.degrees(g.argp_design) % 360.0,
                     **_error_stats(g.argp_error, 0.0),
                     'rate_deg_per_day': math.degrees(float(argp_rate)) * SECONDS_PER_DAY},
            'samples': int(g.t_s.size),
            'span_s': float(g.t_s[-1] - g.t_s[0]),
        }
    return out


def formation_geometry(t_s, reference_states, companion_states: Mapping,
                       designed_reference_state, designed_states: Mapping,
                       earth: EarthModel = DEFAULT_EARTH, **means) -> dict:
    """:func:`geometry_summary` of :func:`formation_geometry_series` (same arguments)."""
    return geometry_summary(formation_geometry_series(
        t_s, reference_states, companion_states, designed_reference_state, designed_states,
        earth, **means))
