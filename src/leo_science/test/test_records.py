"""The science records (leo_science.records): names, SI values, ranges."""

import numpy as np
import pytest

from leo_dynamics.sun import sun_unit_eci_and_distance_au
from leo_dynamics.timescales import gmst
from leo_science.geometry import view_geometry
from leo_science.processor import ESTIMATES, ScienceConfig, ScienceProcessor
from leo_science.records import (FLUX_QUANTITIES, TARGET_NAMES, angle_names, angle_values,
                                 flux_names, flux_values, split_name, target_values)

COMPANIONS = ('leo1', 'leo2', 'leo3')


@pytest.fixture(scope='module')
def day(table4):
    """One day of the Table 4 formation every 60 s through the processor."""
    t = np.arange(0.0, 86400.0, 60.0)
    states = table4.states(t)
    processor = ScienceProcessor(ScienceConfig(surfaces=('ocean', 'lambertian')))
    return t, states, processor, processor.process(t, states)


def test_names():
    assert angle_names(['leo1', 'leo2']) == ['leo1/view_zenith', 'leo1/view_azimuth',
                                             'leo2/view_zenith', 'leo2/view_azimuth',
                                             'target/sun_zenith']
    assert TARGET_NAMES == ('latitude', 'longitude', 'sun_zenith')
    names = flux_names(['plowed-field', 'ocean'])
    assert names[:6] == ['plowed_field/reference_w_m2', 'plowed_field/formation_w_m2',
                         'plowed_field/ideal_w_m2', 'plowed_field/formation_error',
                         'plowed_field/placement_error', 'plowed_field/ideal_error']
    assert len(set(names)) == 12 and split_name(names[7]) == ('ocean', 'formation_w_m2')


def test_flux_names_match_the_estimators(day):
    # Every relative error the processor computes (leo_science.flux's three estimators) has
    # exactly one name, and each named value is that array of the batch.
    _, _, processor, batch = day
    errors = [estimate for _, kind, estimate in FLUX_QUANTITIES if kind == 'error']
    assert sorted(errors) == sorted(ESTIMATES)
    fluxes = [estimate for _, kind, estimate in FLUX_QUANTITIES if kind == 'flux']
    assert fluxes[0] is None and set(fluxes[1:]) <= set(ESTIMATES)
    values = flux_values(batch, processor.config.surfaces)
    named = dict(zip(flux_names(processor.config.surfaces), values.T))
    f = batch.flux['ocean']
    np.testing.assert_array_equal(named['ocean/reference_w_m2'], f.reference)
    np.testing.assert_array_equal(named['ocean/formation_w_m2'], f.estimate['formation'])
    np.testing.assert_array_equal(named['ocean/ideal_w_m2'], f.estimate['ideal_array'])
    np.testing.assert_array_equal(named['ocean/formation_error'], f.error['formation'])
    np.testing.assert_array_equal(named['ocean/placement_error'],
                                  f.error['formation_exact_azimuth'])
    np.testing.assert_array_equal(named['ocean/ideal_error'], f.error['ideal_array'])
    scored = batch.scored
    assert scored.any() and np.isfinite(values[scored]).all()


def test_angles_are_the_geometrys_in_radians(day, table4):
    # The record's angles against leo_science.geometry called directly on the same states,
    # Sun and sidereal time (1e-12 rad: the same float64 operations, rounding only); the
    # summary's degrees (summary.json) converted with numpy.radians give the record's
    # extremes of the in-band zenith.
    t, states, processor, batch = day
    values = angle_values(batch, COMPANIONS)
    clock = processor.clock
    sun, _ = sun_unit_eci_and_distance_au(clock.jd_tt(t))
    sidereal = gmst(clock.jd_utc(t))
    for k, sc in enumerate(COMPANIONS):
        g = view_geometry(states['ref'][:, :3], states[sc][:, :3], sun, gmst=sidereal)
        np.testing.assert_allclose(values[:, 2 * k], g.theta, rtol=0, atol=1e-12)
        np.testing.assert_allclose(values[:, 2 * k + 1], g.phi, rtol=0, atol=1e-12)
        np.testing.assert_allclose(values[:, -1], g.kappa, rtol=0, atol=1e-12)
        low, high = processor.summary()[sc]['theta_in_band_deg']
        band = g.in_band
        np.testing.assert_allclose(np.radians([low, high]),
                                   [values[band, 2 * k].min(), values[band, 2 * k].max()],
                                   rtol=0, atol=1e-12)
    target = target_values(batch)
    g = view_geometry(states['ref'][:, :3], states['leo1'][:, :3], sun, gmst=sidereal)
    np.testing.assert_allclose(target, np.column_stack([g.latitude, g.longitude, g.kappa]),
                               rtol=0, atol=1e-12)


def test_no_value_in_degrees(day):
    # Over a day every angle lies in its SI range: zenith angles in [0, pi], azimuths in
    # [0, 2 pi), latitude in [-pi/2, pi/2], longitude in (-pi, pi]. The same angles in
    # degrees would leave those ranges (checked: the test can fail).
    _, _, _, batch = day
    values = angle_values(batch, COMPANIONS)
    zenith, azimuth = values[:, 0:-1:2], values[:, 1:-1:2]
    target = target_values(batch)
    for angle, low, high, closed in [(zenith, 0.0, np.pi, True), (values[:, -1], 0.0, np.pi, True),
                                     (azimuth, 0.0, 2 * np.pi, False),
                                     (target[:, 0], -np.pi / 2, np.pi / 2, True),
                                     (target[:, 2], 0.0, np.pi, True)]:
        assert angle.min() >= low and (angle.max() <= high if closed else angle.max() < high)
        assert np.degrees(angle).max() > high or np.degrees(angle).min() < low
    longitude = target[:, 1]
    assert longitude.min() > -np.pi and longitude.max() <= np.pi
    assert np.degrees(longitude).max() > np.pi


def test_longitude_is_in_minus_pi_to_pi():
    # The antimeridian is +pi, never -pi (geometry's convention for the record).
    r = np.array([[-7.0e6, 0.0, 0.0], [7.0e6, 0.0, 0.0]])
    sun = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    g = view_geometry(r, r * 1.01, sun, gmst=np.zeros(2))
    assert g.longitude.tolist() == [np.pi, 0.0]
