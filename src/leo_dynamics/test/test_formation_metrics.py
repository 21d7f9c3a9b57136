"""leo_dynamics.formation_metrics: the designed geometry and how well a formation holds it.

Independent checks: sizes from mean elements built directly (spherical law of cosines for
the angle between orbit normals), the sliding orbit average on signals with a known average,
and a J2 propagation of the paper's Table 4 formation (uncontrolled: the centre drift the
design leaves to the controller, and the mean omega drifting at the Eq. (6) rate difference).
"""

import math

import numpy as np
import pytest

from leo_dynamics.constants import JGM2
from leo_dynamics.elements import ClassicalElements
from leo_dynamics.formation import CircularReference, design_formation, osculating_states
from leo_dynamics.formation_metrics import (formation_geometry, formation_geometry_series,
                                            mean_geometry, orbit_average)
from leo_dynamics.mean_elements import mean_to_osculating_state
from leo_dynamics.paper_tables import TABLE_4
from leo_dynamics.propagation import propagate
from leo_dynamics.secular import secular_rates
from leo_dynamics.validation import InputError

DEG = math.pi / 180.0


def _state(a, e, inc_deg, raan_deg, argp_deg, nu_deg):
    mean = ClassicalElements(a, e, inc_deg * DEG, raan_deg * DEG, argp_deg * DEG, nu_deg * DEG)
    r, v = mean_to_osculating_state(mean, JGM2)
    return np.concatenate([r, v])


def test_sizes_of_mean_elements_built_directly():
    # alpha_y = 2 e (mean), alpha_z = the angle between the mean normals, by the spherical
    # law of cosines: cos alpha_z = cos i1 cos i2 + sin i1 sin i2 cos(Omega2 - Omega1).
    ref = _state(7600e3, 0.0, 100.5, 278.0, 0.0, 90.0)
    comp = _state(7600e3, 0.06, 100.3, 285.0, 181.0, 260.0)
    t = np.array([0.0, 60.0])
    series = formation_geometry_series(t, np.array([ref, ref]), {'c': np.array([comp, comp])},
                                       ref, {'c': comp})['c']
    expected_z = math.acos(math.cos(100.5 * DEG) * math.cos(100.3 * DEG)
                           + math.sin(100.5 * DEG) * math.sin(100.3 * DEG) * math.cos(7 * DEG))
    # The round trip mean -> osculating -> mean inverts to 1e-12 (its tolerance).
    assert series.alpha_y_design == pytest.approx(0.12, abs=1e-10)
    assert series.alpha_z_design == pytest.approx(expected_z, abs=1e-10)
    assert np.allclose(series.alpha_y, 0.12, atol=1e-10)
    assert series.argp_design == pytest.approx(181.0 * DEG, abs=1e-9)
    assert np.allclose(series.argp_error, 0.0, atol=1e-9)


def test_orbit_average_of_a_drifting_oscillation():
    # y = c0 + c1 t + A sin(2 pi t / T + p): the average over [t, t + T] is c0 + c1 (t + T/2).
    # 60 s samples, T not a multiple of them: the linear interpolation of the integral at the
    # window end costs at most ~ A (2 pi dt / T)^2 / 8 ~ 4e-3 A.
    period = 6597.1
    t = np.arange(0.0, 3 * 86400.0 + 1, 60.0)
    y = 100.0 - 2e-2 * t + 5e5 * np.sin(2 * math.pi * t / period + 0.3)
    mid, average = orbit_average(t, y, period)
    assert mid[0] == pytest.approx(period / 2) and mid[-1] <= t[-1] - period / 2 + 1e-6
    assert np.allclose(average, 100.0 - 2e-2 * mid, rtol=0, atol=2e-3 * 5e5)
    assert np.polyfit(mid, average, 1)[0] == pytest.approx(-2e-2, rel=1e-4)
    shorter = orbit_average(t[:50], y[:50], period)
    assert shorter[0].size == 0 and shorter[1].size == 0


SUN_SYNC_REF = CircularReference(7600e3, 100.51 * DEG, 278.85 * DEG)
SIZES = {name: (sc.alpha_y_deg * DEG, sc.alpha_z_deg * DEG)
         for name, sc in TABLE_4.spacecraft.items()}


@pytest.fixture(scope='module')
def uncontrolled():
    """The Table 4 design (as `leo design --paper` makes the shipped scenario: solution C,
    nu_t = 270 deg, closed-form matching, mean elements converted), two days under J2."""
    design = design_formation(SUN_SYNC_REF, SIZES, 'C', 'exact-270', 'closed-form')
    states = osculating_states(design)
    names = list(states)
    t = np.arange(0.0, 2 * 86400.0 + 1, 60.0)
    traj = propagate(np.array([states[n] for n in names]), t)
    geometry = formation_geometry(t, traj[:, 0], {n: traj[:, k] for k, n in enumerate(names) if k},
                                  states[names[0]], {n: states[n] for n in names[1:]})
    return design, geometry


def test_design_sizes_are_the_design_inputs(uncontrolled):
    # The designed states give back the sizes they were designed for: to 0.002 deg
    # (the converted states' mean elements are orbit averages; Brouwer's differ by O(J2 e)).
    _design, geometry = uncontrolled
    for name, (alpha_y, alpha_z) in SIZES.items():
        assert geometry[name]['alpha_y']['design_deg'] == pytest.approx(alpha_y / DEG, abs=2e-3)
        assert geometry[name]['alpha_z']['design_deg'] == pytest.approx(alpha_z / DEG, abs=2e-3)


def test_uncontrolled_formation_keeps_its_sizes_and_drifts_as_the_design_says(uncontrolled):
    design, geometry = uncontrolled
    ref_rates = secular_rates(SUN_SYNC_REF.a, 0.0, SUN_SYNC_REF.inc)
    for name, expected_drift in zip(('leo1', 'leo2', 'leo3'), (-1.7, -4.4, -8.6)):
        g = geometry[name]
        # J2 leaves the sizes alone (matched rates): within 0.001 deg over two days.
        assert abs(g['alpha_y']['error_max_deg']) < 1e-3, name
        assert abs(g['alpha_z']['error_max_deg']) < 1e-3, name
        assert g['alpha_y']['error_rms_deg'] <= abs(g['alpha_y']['error_max_deg'])
        # The centre drifts along-track as README states (-1.7, -4.4, -8.6 km/day, from the
        # mean argument-of-latitude rates times a); the orbit-averaged RTN y is the
        # projection of that arc on the along-track axis, shorter by up to 1.1 % for the
        # 11.5 deg Leo3 (measured -1.68, -4.38, -8.51).
        c = g['centre']
        assert c['drift_km_per_day'] == pytest.approx(expected_drift, abs=0.15), name
        span_days = (2 * 86400.0 - c['period_s']) / 86400.0
        assert c['drift_total_km'] == pytest.approx(c['drift_km_per_day'] * span_days,
                                                    rel=0.05), name
        # Mean omega runs away from its designed value at the Eq. (6) rate (-2.3 deg/day):
        # the drift keeping controllers take out. To 0.5 %.
        comp = design.companions[name].elements
        rate = float(secular_rates(comp.a, comp.e, comp.inc).argp_dot) * 86400.0 / DEG
        assert g['argp']['rate_deg_per_day'] == pytest.approx(rate, rel=5e-3), name
        assert g['argp']['error_final_deg'] == pytest.approx(2 * rate, rel=0.01), name
        assert g['argp']['design_deg'] == pytest.approx(comp.argp / DEG, abs=0.05), name
    assert ref_rates.argp_dot < 0          # below the critical inclination: sign check


def test_threaded_mean_geometries_equal_the_serial_ones_bit_for_bit(monkeypatch):
    """The geometry's mean elements are worked out two series at a time in threads
    (formation_metrics.mean_geometries); one core gives the serial calls. Same bits."""
    from leo_dynamics import formation_metrics
    design = design_formation(SUN_SYNC_REF, SIZES, 'C', 'exact-270', 'closed-form')
    states = osculating_states(design)
    t = np.arange(0.0, 86400.0 + 1, 60.0)
    traj = propagate(np.array(list(states.values())), t)
    series = [traj[:, k] for k in range(traj.shape[1])]
    threaded = formation_metrics.mean_geometries(series, JGM2)
    monkeypatch.setattr(formation_metrics.os, 'cpu_count', lambda: 1)
    serial = formation_metrics.mean_geometries(series, JGM2)
    for a, b, states_k in zip(threaded, serial, series):
        for field in ('a', 'e', 'inc', 'raan', 'argp', 'normal'):
            assert np.array_equal(getattr(a, field), getattr(b, field)), field
        assert np.array_equal(a.e, mean_geometry(states_k, JGM2).e)


def test_mean_geometry_broadcasts():
    states = np.array([_state(7600e3, 0.05, 100.0, 10.0, 90.0, nu) for nu in (0.0, 90.0)])
    mean = mean_geometry(states)
    assert mean.e.shape == (2,) and np.allclose(mean.e, 0.05, atol=1e-10)
    assert mean.normal.shape == (2, 3)


@pytest.mark.parametrize('kwargs, field', [
    ({'t_s': [0.0, 0.0]}, 't_s'),
    ({'reference_states': np.zeros((3, 6))}, 'reference_states'),
    ({'designed_states': {}}, 'designed_states.c'),
])
def test_bad_input_names_the_field(kwargs, field):
    state = _state(7600e3, 0.05, 100.0, 10.0, 90.0, 0.0)
    args = dict(t_s=[0.0, 60.0], reference_states=np.array([state, state]),
                companion_states={'c': np.array([state, state])},
                designed_reference_state=state, designed_states={'c': state})
    args.update(kwargs)
    with pytest.raises(InputError) as err:
        formation_geometry(**args)
    assert err.value.field == field
