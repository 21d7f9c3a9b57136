"""Time scales: published offsets and sidereal time."""

import datetime as dt

import numpy as np
import pytest

from leo_dynamics.timescales import (
    EpochClock, format_utc, gmst, julian_date_utc, parse_utc, tai_minus_utc, utc_to_tt_jd)
from leo_dynamics.validation import InputError


def test_j2000_epochs():
    """2000-01-01T12:00:00 UTC is JD 2451545.0 (UTC); TT - UTC was 64.184 s then (IERS)."""
    noon = parse_utc('2000-01-01T12:00:00Z')
    assert julian_date_utc(noon) == 2451545.0
    assert tai_minus_utc(noon) == 32.0
    assert (utc_to_tt_jd(noon) - 2451545.0) * 86400 == pytest.approx(64.184, abs=1e-5)


def test_leap_second_boundaries():
    assert tai_minus_utc(parse_utc('2016-12-31T23:59:59Z')) == 36.0
    assert tai_minus_utc(parse_utc('2017-01-01T00:00:00Z')) == 37.0


def test_gmst_vallado_example_3_5():
    """Vallado Example 3-5: 1992-08-20 12:14:00 UT1 gives GMST = 152.578787886 deg."""
    jd = julian_date_utc(dt.datetime(1992, 8, 20, 12, 14, tzinfo=dt.timezone.utc))
    assert np.rad2deg(gmst(jd)) == pytest.approx(152.578787886, abs=1e-6)


def test_epoch_clock_stamps():
    clock = EpochClock('2000-01-01T00:00:00Z')
    assert clock.unix_ns(0.0) == 946684800 * 10**9
    assert clock.unix_ns(60.5) == 946684860_500_000_000
    assert format_utc(clock.utc(90.0)) == '2000-01-01T00:01:30Z'
    # The inverse, exact for stamps on whole nanoseconds.
    for t_s in (0.0, 60.5, 86400.0 * 30 + 0.123456789):
        assert clock.t_from_unix_ns(clock.unix_ns(t_s)) == pytest.approx(t_s, abs=5e-10)
    assert clock.t_from_unix_ns(946684860_500_000_000) == 60.5
    # The array form gives the scalar one's floats, bit for bit, short runs and long ones
    # (beyond 2^53 ns, about 104 days, the difference is rounded to a float either way).
    stamps = [clock.unix_ns(t_s) for t_s in (0.0, 60.5, 86400.0 * 30 + 0.123456789)]
    stamps += [946684800 * 10**9 + 2**53 + 12345, 946684800 * 10**9 - 7]
    assert clock.t_from_unix_ns_many(stamps).tolist() == [clock.t_from_unix_ns(n)
                                                           for n in stamps]


@pytest.mark.parametrize('text', ['not a date', '2000-01-01T00:00:00+02:00', '2150-01-01'])
def test_bad_epochs_name_the_field(text):
    with pytest.raises(InputError, match='^epoch: '):
        parse_utc(text)
