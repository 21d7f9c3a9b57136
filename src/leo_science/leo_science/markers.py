"""The formation as 3-D markers in the reference's RTN frame, for Foxglove's 3-D panel.

Everything is drawn in ``ref/rtn`` (the frame of ``/formation/<sc>/relative``: R radial, T
along-track, N orbit normal, origin at the reference; Vallado Sec. 3.3), so the panel shows
the formation without a TF tree: follow the frame ``ref/rtn``. Per spacecraft a sphere at its
relative position, its trail (a line strip through its last ``trail_s`` of relative
positions, one orbit of the reference by default), its name; the science target (the point of
the top of the atmosphere below the reference, Hughes & Mailhe Sec. 2, as
:func:`leo_science.geometry.view_geometry` places it) and each companion's line of sight to
it. Lengths in m.

Pure functions and a small trail store, no ROS: :mod:`leo_science.nodes.markers` turns the
:class:`MarkerSpec` list into a ``visualization_msgs/MarkerArray`` (the science node publishes
it in a run; ``leo_bringup.markers_node`` beside a replay).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

#: The marker namespaces (Foxglove lists them under the topic, each can be hidden).
NAMESPACES = ('spacecraft', 'trail', 'label', 'target', 'line_of_sight')

#: RGBA per spacecraft (Foxglove's default palette order) and for the target.
COLORS = {'ref': (0.85, 0.85, 0.85, 1.0), 'leo1': (0.96, 0.26, 0.21, 1.0),
          'leo2': (0.30, 0.69, 0.31, 1.0), 'leo3': (0.13, 0.59, 0.95, 1.0)}
TARGET_COLOR = (1.0, 0.76, 0.03, 1.0)
_OTHER = (0.61, 0.15, 0.69, 1.0)


@dataclass(frozen=True)
class MarkerSpec:
    """One marker: ``kind`` ``sphere`` (at ``points[0]``, diameter ``size``), ``line_strip``
    (through ``points``, width ``size``) or ``text`` (at ``points[0]``, height ``size``).
    ``points`` (K, 3) [m] in ``ref/rtn``; ``color`` RGBA in [0, 1]."""

    ns: str
    id: int
    kind: str
    points: np.ndarray
    size: float
    color: tuple[float, float, float, float]
    text: str = ''


def orbit_period_s(r_m, v_m_s, mu: float) -> float:
    """Osculating two-body period [s] of a state (vis-viva: 1/a = 2/r - v^2/mu; Vallado
    Eq. 1-31): the trail's default length. ``inf`` for an orbit that is not elliptic."""
    r = float(np.linalg.norm(r_m))
    v2 = float(np.dot(v_m_s, v_m_s))
    inverse_a = 2.0 / r - v2 / mu
    return 2.0 * math.pi * math.sqrt(inverse_a ** -3 / mu) if inverse_a > 0.0 else math.inf


def positions_rtn(r_ref_m, v_ref_m_s, r_m) -> np.ndarray:
    """Positions (K, 3) [m] relative to the reference in its RTN frame: rho = C^T (r - r_ref)
    with C = :func:`leo_dynamics.frames.rtn_basis` (the positions of
    :func:`leo_dynamics.frames.relative_state_rtn`). Written out element by element so that
    a step gives the same bits whatever batch it is in (einsum's and matmul's summation
    paths depend on the batch shape, which differs between one process and --processes)."""
    from leo_dynamics.frames import rtn_basis
    basis = rtn_basis(r_ref_m, v_ref_m_s)                       # (K, 3, 3): columns R, T, N
    d = np.asarray(r_m, dtype=float) - np.asarray(r_ref_m, dtype=float)
    return (basis[:, 0, :] * d[:, 0:1] + basis[:, 1, :] * d[:, 1:2]
            + basis[:, 2, :] * d[:, 2:3])


def target_rtn(r_ref_m, radius_m: float, toa_altitude_m: float) -> np.ndarray:
    """The science target in ``ref/rtn`` [m]: on the reference's radial at radius_m +
    toa_altitude_m from the Earth's centre (a spherical Earth, as in
    :func:`leo_science.geometry.view_geometry`), i.e. (radius + altitude - |r_ref|, 0, 0)."""
    return np.array([radius_m + toa_altitude_m - float(np.linalg.norm(r_ref_m)), 0.0, 0.0])


class Trails:
    """The last ``trail_s`` of each spacecraft's relative positions (a sliding window on the
    stamps: a sample older than the newest one by more than ``trail_s`` is dropped).

    Samples come in stamp order, one at a time (:meth:`add`) or a batch at once
    (:meth:`extend`, then :meth:`at` for the window as it was at any stamp of the batch: the
    science node draws a batch's markers without a Python call per sample and spacecraft).
    Either way a window holds exactly the samples ``j`` up to the newest ``k`` with
    ``t_k - t_j <= trail_s``, the same bits.
    """

    def __init__(self, trail_s: float = math.inf):
        self.trail_s = float(trail_s)
        # Per spacecraft: stamps [s] and positions [m] in buffers with room to grow (an
        # add is amortised O(1)); the samples held are [lo, hi).
        self._buffers: dict[str, list] = {}         # sc -> [t (cap,), p (cap, 3), lo, hi]

    def add(self, sc: str, t_s: float, position_m) -> None:
        """One sample (newer than every sample of ``sc`` so far)."""
        self.extend(sc, [float(t_s)], np.asarray(position_m, dtype=float).reshape(1, 3))

    def extend(self, sc: str, t_s, positions_m) -> None:
        """Samples in stamp order: ``t_s`` (n,) [s], ``positions_m`` (n, 3) [m]. What no
        window from the first new stamp on can hold is dropped."""
        t_s = np.asarray(t_s, dtype=float)
        positions_m = np.asarray(positions_m, dtype=float).reshape(-1, 3)
        n = t_s.size
        if not n:
            return
        buffer = self._buffers.get(sc)
        if buffer is None:
            buffer = self._buffers[sc] = [np.empty(max(64, 2 * n)),
                                          np.empty((max(64, 2 * n), 3)), 0, 0]
        t, p, lo, hi = buffer
        lo += self._first_kept(t[lo:hi], hi - lo, float(t_s[0]))
        if hi + n > len(t):                         # move the window to the front, grow
            held = hi - lo
            size = max(len(t), 2 * (held + n))
            t_new, p_new = np.empty(size), np.empty((size, 3))
            t_new[:held], p_new[:held] = t[lo:hi], p[lo:hi]
            t, p, lo, hi = t_new, p_new, 0, held
        t[hi:hi + n], p[hi:hi + n] = t_s, positions_m
        self._buffers[sc] = [t, p, lo, hi + n]

    def _first_kept(self, t: np.ndarray, end: int, newest_s: float) -> int:
        """The oldest of ``t[:end]`` within ``trail_s`` of ``newest_s`` (the comparison a
        sample-by-sample window makes: ``newest - t_j > trail_s`` drops ``j``)."""
        if self.trail_s == math.inf:
            return 0
        j = int(np.searchsorted(t[:end], newest_s - self.trail_s, side='left'))
        while j > 0 and not newest_s - t[j - 1] > self.trail_s:
            j -= 1
        while j < end and newest_s - t[j] > self.trail_s:
            j += 1
        return j

    def points(self, sc: str) -> np.ndarray:
        """(K, 3) positions [m] within ``trail_s`` of the newest sample, oldest first (empty
        (0, 3) for an unknown spacecraft)."""
        buffer = self._buffers.get(sc)
        return np.zeros((0, 3)) if buffer is None else self._window(buffer, buffer[3])

    def at(self, t_s: float) -> '_TrailsAt':
        """The trails as they were when the sample at stamp ``t_s`` was the newest (a stamp
        added with :meth:`extend`)."""
        return _TrailsAt(self, float(t_s))

    def _window(self, buffer, end: int) -> np.ndarray:
        """The window whose newest sample is the one before buffer index ``end``."""
        t, p, lo, _hi = buffer
        if end <= lo:
            return np.zeros((0, 3))
        held = t[lo:end]
        return p[lo + self._first_kept(held, end - lo, float(held[-1])):end].copy()


class _TrailsAt:
    """:meth:`Trails.at`: ``points(sc)`` as :meth:`Trails.points` gave it at stamp ``t_s``."""

    def __init__(self, trails: Trails, t_s: float):
        self.trails, self.t_s = trails, t_s

    def points(self, sc: str) -> np.ndarray:
        buffer = self.trails._buffers.get(sc)
        if buffer is None:
            return np.zeros((0, 3))
        t, _p, lo, hi = buffer
        return self.trails._window(buffer, lo + int(np.searchsorted(t[lo:hi], self.t_s,
                                                                   side='right')))


class DecimatedTrails:
    """A view of :class:`Trails` (or of :meth:`Trails.at`) giving at most ``limit`` points
    per trail: every n-th point counted back from the newest (which is always kept), n the
    smallest that fits."""

    def __init__(self, trails, limit: int):
        self.trails, self.limit = trails, int(limit)

    def points(self, sc: str) -> np.ndarray:
        all_points = self.trails.points(sc)
        step = -(-len(all_points) // self.limit) if len(all_points) > self.limit else 1
        return all_points[::-1][::step][::-1]


def formation_markers(positions: Mapping[str, np.ndarray], trails: Trails | None = None,
                      target_m=None, *, sphere_m: float = 200.0, line_m: float = 20.0,
                      label_m: float = 400.0, reference: str = 'ref') -> list[MarkerSpec]:
    """The markers of one sample.

    Parameters
    ----------
    positions : mapping sc -> (3,)
        Relative positions [m] in ``ref/rtn`` (the reference, at the origin, may be left out:
        it is drawn there).
    trails : Trails, optional
        Drawn as one line strip per spacecraft with at least two points.
    target_m : (3,), optional
        The target in ``ref/rtn`` [m] (:func:`target_rtn`); with it, a sphere there and a line
        from every companion to it.
    sphere_m, line_m, label_m : float
        Sphere diameter, line width and text height [m] (the formation spans ~10 km).

    Returns
    -------
    list of MarkerSpec, ids fixed per spacecraft (sorted names) so that each sample replaces
    the previous one's markers.
    """
    points = {reference: np.zeros(3), **{sc: np.asarray(p, dtype=float)
                                         for sc, p in positions.items()}}
    out: list[MarkerSpec] = []
    for k, sc in enumerate(sorted(points)):
        color = COLORS.get(sc, _OTHER)
        p = points[sc]
        out.append(MarkerSpec('spacecraft', k, 'sphere', p[None, :], sphere_m, color))
        out.append(MarkerSpec('label', k, 'text', (p + [0.0, 0.0, sphere_m])[None, :],
                              label_m, color, text=sc))
        trail = trails.points(sc) if trails is not None else np.zeros((0, 3))
        if len(trail) >= 2:
            out.append(MarkerSpec('trail', k, 'line_strip', trail, line_m, color))
        if target_m is not None and sc != reference:
            out.append(MarkerSpec('line_of_sight', k, 'line_strip',
                                  np.stack([p, np.asarray(target_m, dtype=float)]),
                                  line_m, color[:3] + (0.6,)))
    if target_m is not None:
        out.append(MarkerSpec('target', 0, 'sphere', np.asarray(target_m, float)[None, :],
                              sphere_m, TARGET_COLOR))
    return out
