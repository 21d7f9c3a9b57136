"""What the science node's named-value records carry: names and SI values (no ROS).

The science node publishes each step's numbers as one sensor_msgs/JointState per topic,
the ROS standard stamped record of named float64 values: ``name[i]`` names the quantity of
``position[i]``; ``velocity`` and ``effort`` stay empty. Angles are in radians (REP 103);
the unit of every other value is in its name (``_w_m2``: W/m^2; ``_error``: a relative
error, dimensionless). This module defines the names, in one place for the node and every
reader, and builds the value rows from a :class:`leo_science.processor.ScienceBatch`.

- ``/science/angles`` (:func:`angle_names`): per companion ``<sc>/view_zenith`` theta in
  [0, pi] and ``<sc>/view_azimuth`` phi in [0, 2 pi) (BRDF frame, Sun at 0; Sec. 2, Fig. 1),
  then ``target/sun_zenith`` kappa in [0, pi] [rad];
- ``/science/target`` (:data:`TARGET_NAMES`): ``latitude`` (geocentric) in [-pi/2, pi/2],
  ``longitude`` east of Greenwich in (-pi, pi], ``sun_zenith`` [rad];
- ``/science/flux`` (:func:`flux_names`): per surface the reference flux (Eq. 2), the
  formation's and the ideal array's estimates [W/m^2] and the relative errors
  (estimate - reference) / reference of the formation, of its abscissae with exact
  azimuthal means (``placement_error``: what the zenith placement alone costs) and of the
  ideal array (:data:`FLUX_QUANTITIES`).
"""

from __future__ import annotations

import numpy as np

#: The per-companion angles of ``/science/angles``, in order (ViewGeometry attribute).
VIEW_QUANTITIES = (('view_zenith', 'theta'), ('view_azimuth', 'phi'))
#: The last name of ``/science/angles``: the Sun zenith at the target [rad].
SUN_ZENITH_NAME = 'target/sun_zenith'
#: The names of ``/science/target``, in order [rad].
TARGET_NAMES = ('latitude', 'longitude', 'sun_zenith')
#: Per surface, in order: (name suffix, kind, estimate of
#: :data:`leo_science.processor.ESTIMATES` or None for the reference); kind ``flux``
#: [W/m^2] or ``error`` (relative, dimensionless).
FLUX_QUANTITIES = (('reference_w_m2', 'flux', None),
                   ('formation_w_m2', 'flux', 'formation'),
                   ('ideal_w_m2', 'flux', 'ideal_array'),
                   ('formation_error', 'error', 'formation'),
                   ('placement_error', 'error', 'formation_exact_azimuth'),
                   ('ideal_error', 'error', 'ideal_array'))


def surface_key(surface: str) -> str:
    """A surface's name as records and topics write it: ``plowed-field`` -> ``plowed_field``
    (ROS names allow [A-Za-z0-9_])."""
    return surface.replace('-', '_')


def angle_names(companions) -> list[str]:
    """``[<sc>/view_zenith, <sc>/view_azimuth, ... per companion, target/sun_zenith]``."""
    return [f'{sc}/{name}' for sc in companions for name, _ in VIEW_QUANTITIES] + \
        [SUN_ZENITH_NAME]


def flux_names(surfaces) -> list[str]:
    """``<surface>/<suffix>`` for each surface and each of :data:`FLUX_QUANTITIES`."""
    return [f'{surface_key(s)}/{suffix}' for s in surfaces for suffix, _, _ in FLUX_QUANTITIES]


def angle_values(batch, companions) -> np.ndarray:
    """(K, 2 N + 1) values of :func:`angle_names` [rad] of a ScienceBatch."""
    columns = [getattr(batch.views[sc], attr) for sc in companions
               for _, attr in VIEW_QUANTITIES]
    return np.column_stack(columns + [batch.sun_zenith])


def target_values(batch) -> np.ndarray:
    """(K, 3) values of :data:`TARGET_NAMES` [rad] of a ScienceBatch."""
    return np.column_stack([batch.target_latitude, batch.target_longitude, batch.sun_zenith])


def flux_values(batch, surfaces) -> np.ndarray:
    """(K, 6 S) values of :func:`flux_names` of a ScienceBatch (NaN where no view counts)."""
    columns = []
    for s in surfaces:
        f = batch.flux[s]
        for _, kind, estimate in FLUX_QUANTITIES:
            columns.append(f.reference if estimate is None else
                           (f.estimate if kind == 'flux' else f.error)[estimate])
    return np.column_stack(columns)


def split_name(name: str) -> tuple[str, str]:
    """``leo1/view_zenith`` -> (``leo1``, ``view_zenith``); a reader's inverse of the names."""
    owner, _, quantity = name.rpartition('/')
    return owner, quantity
