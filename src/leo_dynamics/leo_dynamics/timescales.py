"""Epochs and time scales.

Scenario epochs are UTC (ISO 8601, ``2000-01-01T00:00:00Z``). The dynamics run in uniform
seconds since the scenario epoch. :class:`EpochClock` maps them to UTC and TT with the
TAI - UTC of the epoch, as ROS time does: a leap second inside a run is not inserted, so
after one the UTC labels would run 1 s ahead (there has been none since 2017-01-01, and none
falls in the paper's scenarios). :func:`utc_to_tt_jd` converts any single UTC instant with
its own TAI - UTC.

- TAI - UTC from the IERS leap-second table (Bulletin C; 37 s since 2017-01-01, no leap second
  announced through Bulletin C 70).
- TT = TAI + 32.184 s (IAU 1991).
- UT1 is taken equal to UTC (|UT1 - UTC| < 0.9 s by definition); the Sun's direction and the
  Earth's rotation angle move by < 0.004 deg in that time, far below the models' accuracy.
- Greenwich mean sidereal time: IAU 1982 (Vallado 4th ed. Eq. 3-47).
"""

from __future__ import annotations

import datetime as _dt

import numpy as np

from .constants import DAYS_PER_JULIAN_CENTURY, JD_J2000, SECONDS_PER_DAY
from .validation import InputError

#: (first UTC day of validity, TAI - UTC [s]) from IERS Bulletin C, 1972 onwards.
_LEAP_SECONDS = (
    ((1972, 1, 1), 10), ((1972, 7, 1), 11), ((1973, 1, 1), 12), ((1974, 1, 1), 13),
    ((1975, 1, 1), 14), ((1976, 1, 1), 15), ((1977, 1, 1), 16), ((1978, 1, 1), 17),
    ((1979, 1, 1), 18), ((1980, 1, 1), 19), ((1981, 7, 1), 20), ((1982, 7, 1), 21),
    ((1983, 7, 1), 22), ((1985, 7, 1), 23), ((1988, 1, 1), 24), ((1990, 1, 1), 25),
    ((1991, 1, 1), 26), ((1992, 7, 1), 27), ((1993, 7, 1), 28), ((1994, 7, 1), 29),
    ((1996, 1, 1), 30), ((1997, 7, 1), 31), ((1999, 1, 1), 32), ((2006, 1, 1), 33),
    ((2009, 1, 1), 34), ((2012, 7, 1), 35), ((2015, 7, 1), 36), ((2017, 1, 1), 37),
)
_LEAP_TABLE = tuple((_dt.datetime(*ymd, tzinfo=_dt.timezone.utc), s) for ymd, s in _LEAP_SECONDS)

#: TT - TAI [s].
TT_MINUS_TAI = 32.184

_UNIX_EPOCH = _dt.datetime(1970, 1, 1, tzinfo=_dt.timezone.utc)
#: Julian date of the Unix epoch 1970-01-01T00:00:00 UTC.
JD_UNIX_EPOCH = 2440587.5


def parse_utc(text, field: str = 'epoch') -> _dt.datetime:
    """Parse an ISO 8601 UTC epoch (``Z`` or ``+00:00`` or no zone) to an aware datetime."""
    if isinstance(text, _dt.datetime):
        value = text
    else:
        s = str(text).strip()
        if s.endswith('Z') or s.endswith('z'):
            s = s[:-1] + '+00:00'
        try:
            value = _dt.datetime.fromisoformat(s)
        except ValueError:
            raise InputError(field, f'got {text!r}; expected an ISO 8601 UTC time such as '
                                    f'2000-01-01T00:00:00Z') from None
    if value.tzinfo is None:
        value = value.replace(tzinfo=_dt.timezone.utc)
    if value.utcoffset() != _dt.timedelta(0):
        raise InputError(field, f'got {text!r}; the time zone must be UTC (Z)')
    if not 1960 <= value.year <= 2100:
        raise InputError(field, f'got year {value.year}; allowed range [1960, 2100]')
    return value


def format_utc(value: _dt.datetime) -> str:
    """ISO 8601 with a ``Z`` suffix and microseconds only when present."""
    value = value.astimezone(_dt.timezone.utc)
    text = value.strftime('%Y-%m-%dT%H:%M:%S')
    if value.microsecond:
        text += f'.{value.microsecond:06d}'
    return text + 'Z'


def tai_minus_utc(epoch: _dt.datetime) -> float:
    """TAI - UTC [s] at a UTC epoch (10 s before 1972: the model starts there)."""
    offset = 10
    for start, seconds in _LEAP_TABLE:
        if epoch >= start:
            offset = seconds
        else:
            break
    return float(offset)


def unix_seconds(epoch: _dt.datetime) -> float:
    """POSIX seconds of a UTC epoch (leap seconds not counted, as ROS time does)."""
    return (epoch - _UNIX_EPOCH).total_seconds()


def unix_nanoseconds(epoch: _dt.datetime) -> int:
    """POSIX nanoseconds of a UTC epoch, exact to the microsecond."""
    delta = epoch - _UNIX_EPOCH
    return (delta.days * 86400 + delta.seconds) * 1_000_000_000 + delta.microseconds * 1000


def julian_date_utc(epoch: _dt.datetime) -> float:
    """Julian date of a UTC epoch (UTC days, as the Almanac's low-precision formulae use)."""
    return JD_UNIX_EPOCH + unix_seconds(epoch) / SECONDS_PER_DAY


def utc_to_tt_jd(epoch: _dt.datetime) -> float:
    """Terrestrial Time Julian date of a UTC epoch."""
    return julian_date_utc(epoch) + (tai_minus_utc(epoch) + TT_MINUS_TAI) / SECONDS_PER_DAY


def julian_centuries_tt(epoch: _dt.datetime) -> float:
    """Julian centuries of TT since J2000.0."""
    return (utc_to_tt_jd(epoch) - JD_J2000) / DAYS_PER_JULIAN_CENTURY


def gmst(jd_ut1):
    """Greenwich mean sidereal time [rad] at UT1 Julian date(s), IAU 1982 (Vallado Eq. 3-47)."""
    t = (np.asarray(jd_ut1, dtype=float) - JD_J2000) / DAYS_PER_JULIAN_CENTURY
    seconds = (67310.54841 + (876600.0 * 3600.0 + 8640184.812866) * t
               + 0.093104 * t * t - 6.2e-6 * t ** 3)
    return np.mod(np.deg2rad(seconds / 240.0), 2.0 * np.pi)


def _leap_unix_ns() -> tuple[np.ndarray, np.ndarray]:
    starts = np.array([unix_nanoseconds(start) for start, _ in _LEAP_TABLE], dtype=np.int64)
    return starts, np.array([s for _, s in _LEAP_TABLE], dtype=float)


_LEAP_STARTS_NS, _LEAP_OFFSETS_S = _leap_unix_ns()
_NS_PER_DAY = 86_400 * 1_000_000_000


def tai_minus_utc_unix_ns(ns) -> np.ndarray:
    """TAI - UTC [s] at ROS time stamps [ns since the Unix epoch, UTC] (vectorised
    :func:`tai_minus_utc`; 10 s before 1972)."""
    index = np.searchsorted(_LEAP_STARTS_NS, np.asarray(ns, dtype=np.int64), side='right') - 1
    return np.where(index >= 0, _LEAP_OFFSETS_S[np.clip(index, 0, None)], 10.0)


def jd_tt_from_unix_ns(ns) -> tuple[np.ndarray, np.ndarray]:
    """Two-part TT Julian dates (jd1, jd2) of ROS time stamps [ns since the Unix epoch, UTC].

    jd1 is the UTC day's 0h (exact in a float), jd2 the fraction of the day plus
    (TAI - UTC + 32.184 s) / 86400, each stamp with its own TAI - UTC. The split keeps the
    date to ~1e-11 days, as ERFA's two-part dates expect.
    """
    ns = np.asarray(ns, dtype=np.int64)
    days, rest = np.divmod(ns, _NS_PER_DAY)
    jd1 = JD_UNIX_EPOCH + days.astype(float)
    jd2 = rest / float(_NS_PER_DAY) + (tai_minus_utc_unix_ns(ns) + TT_MINUS_TAI) / SECONDS_PER_DAY
    return jd1, jd2


def format_utc_ns(ns, suffix: str = 'Z') -> list[str]:
    """ISO 8601 UTC strings of ROS time stamps [ns since the Unix epoch]:
    ``2000-01-01T00:00:00.000000`` + ``suffix``, microseconds, or nanoseconds where a stamp
    has them (no leap second is ever written: ROS time does not count them)."""
    ns = np.atleast_1d(np.asarray(ns, dtype=np.int64))
    unit = 'us' if not np.any(ns % 1000) else 'ns'
    text = np.datetime_as_string(ns.astype('datetime64[ns]'), unit=unit)
    return [t + suffix for t in text.tolist()]


class EpochClock:
    """Seconds since a scenario epoch <-> UTC datetimes and Julian dates.

    Parameters
    ----------
    epoch : datetime or str
        Scenario epoch, UTC.
    """

    def __init__(self, epoch):
        self.epoch = parse_utc(epoch)
        self.epoch_jd_utc = julian_date_utc(self.epoch)
        self.epoch_unix_ns = unix_nanoseconds(self.epoch)

    def utc(self, t_s: float) -> _dt.datetime:
        """UTC datetime at ``t_s`` seconds after the epoch (ignoring leap seconds inside)."""
        return self.epoch + _dt.timedelta(seconds=float(t_s))

    def jd_utc(self, t_s):
        """UTC Julian date(s) at ``t_s`` seconds after the epoch."""
        return self.epoch_jd_utc + np.asarray(t_s, dtype=float) / SECONDS_PER_DAY

    def jd_tt(self, t_s):
        """TT Julian date(s) at ``t_s`` seconds after the epoch."""
        return self.jd_utc(t_s) + (tai_minus_utc(self.epoch) + TT_MINUS_TAI) / SECONDS_PER_DAY

    def t_from_unix_ns(self, ns: int) -> float:
        """Seconds after the epoch of a ROS time stamp [ns since the Unix epoch]: the inverse
        of :meth:`unix_ns` (exact integer difference, then one correctly rounded division)."""
        return (int(ns) - self.epoch_unix_ns) / 1e9

    def t_from_unix_ns_many(self, ns) -> np.ndarray:
        """:meth:`t_from_unix_ns` of an array of stamps [ns], element by element the same
        floats (int64 difference, then the same conversion and division: exact below 2^53 ns,
        about 104 days, and rounded as Python rounds an int to float beyond)."""
        return (np.asarray(ns, dtype=np.int64) - self.epoch_unix_ns) / 1e9

    def unix_ns(self, t_s: float) -> int:
        """ROS time stamp [ns since the Unix epoch] at ``t_s`` seconds after the epoch."""
        return self.epoch_unix_ns + int(round(float(t_s) * 1e9))
