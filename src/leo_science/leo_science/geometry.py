"""BRDF view geometry at the top-of-atmosphere target (Hughes & Mailhe, Sec. 2, Fig. 1).

The target is the point at the top of the atmosphere (``toa_altitude`` above a spherical Earth
of radius ``earth.radius``) on the virtual reference's radial line, i.e. the reference's
nadir point there ("the location of the target is defined as the nadir point of the reference
spacecraft"; TOA at 30 km).

The BRDF frame F_B (Fig. 1) at the target:

- z: the local vertical, the unit radial vector of the reference;
- x: in the principal plane (Sun, target, reference). With the reference at the target's
  zenith this plane contains z and the Sun direction, so x is the normalised projection of
  the Sun direction on the local horizontal, pointing *toward* the Sun's azimuth: the Sun has
  view azimuth phi = 0 and a spacecraft on the Sun's side of the target looks back along the
  illumination (backscatter). When the Sun is at the target's zenith or nadir (projection
  shorter than 1e-12), the principal plane is undefined and x falls back to the projection
  of the eci +z axis (local north); at a pole, to the projection of eci +x.
- y = z cross x completes the right-handed set.

Angles: the view zenith theta is the angle between the line of sight (target to spacecraft)
and z; the view azimuth phi is the angle from x to the line of sight's horizontal projection,
counter-clockwise about z, in [0, 2 pi); the Sun zenith kappa is the angle between the Sun
direction and z. The Sun direction from the target is taken parallel to the geocentric one
(the parallax, R_earth / 1 au, is 0.0025 deg).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from leo_dynamics.constants import DEFAULT_EARTH, TOP_OF_ATMOSPHERE_ALTITUDE, EarthModel
from leo_dynamics.validation import InputError

#: Below this horizontal Sun component (unit vectors) the principal plane is undefined.
PRINCIPAL_PLANE_TOL = 1e-12

#: The paper's latitude band: only |latitude| <= 60 deg is scored (Sec. 4, "Results") [deg]
#: and [rad].
DEFAULT_LATITUDE_BAND_DEG = 60.0
DEFAULT_LATITUDE_BAND = np.deg2rad(DEFAULT_LATITUDE_BAND_DEG)


@dataclass(frozen=True)
class ViewGeometry:
    """View geometry of K samples (arrays of length K; ``line_of_sight_brdf`` is (K, 3)).

    Attributes
    ----------
    theta : view zenith angle [rad], in [0, pi]
    phi : view azimuth in the BRDF frame [rad], in [0, 2 pi); the Sun is at phi = 0
    kappa : Sun zenith angle at the target [rad], in [0, pi]
    latitude : geocentric latitude of the target [rad]
    longitude : longitude of the target east of Greenwich [rad] in (-pi, pi] (NaN without gmst)
    sunlit : the Sun is above the target's horizon (kappa < 90 deg)
    visible : the spacecraft is above the target's horizon (theta < 90 deg)
    in_band : sunlit & |latitude| <= band & visible: the sample counts
    line_of_sight_brdf : unit vector target -> spacecraft in the BRDF frame (x, y, z)
    target_eci : target position [m] in eci
    range : distance target -> spacecraft [m]
    """

    theta: np.ndarray
    phi: np.ndarray
    kappa: np.ndarray
    latitude: np.ndarray
    longitude: np.ndarray
    sunlit: np.ndarray
    visible: np.ndarray
    in_band: np.ndarray
    line_of_sight_brdf: np.ndarray
    target_eci: np.ndarray
    range: np.ndarray

    def reasons(self) -> np.ndarray:
        """Per sample, why it counts or not (str array): ``in band``, else the first failed
        condition of ``target in darkness``, ``spacecraft below the target horizon``,
        ``target outside the latitude band`` (the messages of ``/science/in_band``)."""
        return np.where(self.in_band, IN_BAND_REASON, np.where(
            ~self.sunlit, 'target in darkness', np.where(
                ~self.visible, 'spacecraft below the target horizon',
                'target outside the latitude band')))


#: The reason of a view that counts (:meth:`ViewGeometry.reasons`).
IN_BAND_REASON = 'in band'


def check_latitude_band(latitude_band: float, field: str = 'latitude_band') -> float:
    """The band half-width [rad] if it lies in [0, 90] deg, else :class:`InputError`."""
    try:
        value = float(latitude_band)
    except (TypeError, ValueError):
        raise InputError(field, f'got {latitude_band!r}; expected a number') from None
    if not np.isfinite(value) or value < 0.0 or value > np.pi / 2 + 1e-12:
        raise InputError(field, f'got {np.rad2deg(value):.10g} deg; allowed range [0, 90] deg')
    return value


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def brdf_frame(z_hat, sun_unit):
    """Axes (x, y, z) of the BRDF frame, each (K, 3), for local verticals ``z_hat``.

    See the module docstring for the definition of x and its documented fallback.
    """
    sun_h = sun_unit - np.sum(sun_unit * z_hat, axis=-1, keepdims=True) * z_hat
    norm = np.linalg.norm(sun_h, axis=-1, keepdims=True)
    degenerate = norm[..., 0] < PRINCIPAL_PLANE_TOL
    if np.any(degenerate):
        north = np.broadcast_to(np.array([0.0, 0.0, 1.0]), z_hat.shape)
        north_h = north - z_hat[..., 2:3] * z_hat
        north_norm = np.linalg.norm(north_h, axis=-1, keepdims=True)
        at_pole = north_norm[..., 0] < PRINCIPAL_PLANE_TOL
        east_ref = np.broadcast_to(np.array([1.0, 0.0, 0.0]), z_hat.shape)
        east_h = east_ref - z_hat[..., 0:1] * z_hat
        fallback = np.where(at_pole[..., None], east_h, north_h)
        sun_h = np.where(degenerate[..., None], fallback, sun_h)
        norm = np.linalg.norm(sun_h, axis=-1, keepdims=True)
    x_hat = sun_h / norm
    y_hat = np.cross(z_hat, x_hat)
    return x_hat, y_hat, z_hat


def view_geometry(r_ref_eci, r_sc_eci, sun_unit_eci, earth: EarthModel = DEFAULT_EARTH,
                  toa_altitude: float = TOP_OF_ATMOSPHERE_ALTITUDE,
                  latitude_band: float = DEFAULT_LATITUDE_BAND, gmst=None) -> ViewGeometry:
    """View zenith, view azimuth and Sun zenith of a spacecraft seen from the TOA target.

    Parameters
    ----------
    r_ref_eci : array_like, (K, 3) or (3,)
        Position of the (virtual) reference [m], eci.
    r_sc_eci : array_like, (K, 3) or (3,)
        Position of the observing spacecraft [m], eci.
    sun_unit_eci : array_like, (K, 3) or (3,)
        Unit vector Earth -> Sun, eci (e.g. :func:`leo_dynamics.sun.sun_unit_eci`).
    earth : EarthModel
        Supplies the spherical Earth radius [m].
    toa_altitude : float
        Altitude of the top of the atmosphere [m] (paper: 30 km).
    latitude_band : float
        Half-width of the scored latitude band [rad], in [0, pi/2] (paper: 60 deg).
    gmst : float or array_like, optional
        Greenwich sidereal time [rad] at each sample, for the longitude; NaN longitude without.

    Returns
    -------
    ViewGeometry
    """
    band = check_latitude_band(latitude_band)
    r_ref, r_sc, sun = np.broadcast_arrays(
        np.atleast_2d(np.asarray(r_ref_eci, dtype=float)),
        np.atleast_2d(np.asarray(r_sc_eci, dtype=float)),
        np.atleast_2d(np.asarray(sun_unit_eci, dtype=float)))
    z_hat = _unit(r_ref)
    target = (earth.radius + toa_altitude) * z_hat
    sun_unit = _unit(sun)
    x_hat, y_hat, _ = brdf_frame(z_hat, sun_unit)

    los = r_sc - target
    distance = np.linalg.norm(los, axis=-1)
    los = los / distance[:, None]
    los_brdf = np.stack([np.sum(los * x_hat, axis=-1), np.sum(los * y_hat, axis=-1),
                         np.sum(los * z_hat, axis=-1)], axis=-1)
    horizontal = np.hypot(los_brdf[:, 0], los_brdf[:, 1])
    theta = np.arctan2(horizontal, los_brdf[:, 2])
    phi = np.mod(np.arctan2(los_brdf[:, 1], los_brdf[:, 0]), 2.0 * np.pi)
    phi = np.where(phi >= 2.0 * np.pi, 0.0, phi)

    sun_up = np.sum(sun_unit * z_hat, axis=-1)
    sun_horizontal = np.linalg.norm(sun_unit - sun_up[:, None] * z_hat, axis=-1)
    kappa = np.arctan2(sun_horizontal, sun_up)

    latitude = np.arcsin(np.clip(z_hat[:, 2], -1.0, 1.0))
    if gmst is None:
        longitude = np.full(latitude.shape, np.nan)
    else:
        lon = np.arctan2(z_hat[:, 1], z_hat[:, 0]) - np.asarray(gmst, dtype=float)
        longitude = np.mod(lon + np.pi, 2.0 * np.pi) - np.pi
        # (-pi, pi]: the antimeridian is +pi, never -pi (one value per meridian).
        longitude = np.where(longitude <= -np.pi, np.pi, longitude)

    sunlit = sun_up > 0.0
    visible = los_brdf[:, 2] > 0.0
    in_band = sunlit & visible & (np.abs(latitude) <= band)
    return ViewGeometry(theta=theta, phi=phi, kappa=kappa, latitude=latitude,
                        longitude=longitude, sunlit=sunlit, visible=visible, in_band=in_band,
                        line_of_sight_brdf=los_brdf, target_eci=target, range=distance)
