"""What the science node publishes for a batch of state steps, computed without ROS.

:class:`BatchComputer` holds a :class:`~leo_science.processor.ScienceProcessor` and the
marker trails; :meth:`BatchComputer.compute` processes a batch (the statistics accumulate)
and returns a :class:`BatchOutputs`: the value rows of the science records
(:mod:`leo_science.records`), each companion's in-band reason, the lines of sight when asked
for, and the serialized ``/formation/markers`` arrays of the batch's marker steps. The node
turns them into messages, in its own process or with the computation in a worker process
beside it (:mod:`leo_science.worker`): the same code, so the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .markers import (DecimatedTrails, Trails, formation_markers, orbit_period_s,
                      positions_rtn, target_rtn)
from .processor import ScienceProcessor
from .records import angle_values, flux_values, target_values

#: Points per trail at most (an orbit of 60 s steps has ~110: every other one is drawn).
TRAIL_POINTS = 60


@dataclass
class BatchOutputs:
    """One batch's records, per step (n steps; SI: rad, W/m^2)."""

    stamps: np.ndarray                 #: (n,) int64 [ns since the Unix epoch]
    angles: np.ndarray                 #: (n, 2 N + 1) the values of records.angle_names
    target: np.ndarray                 #: (n, 3) records.TARGET_NAMES
    flux: np.ndarray                   #: (n, 6 S) records.flux_names (NaN where none counts)
    scored: np.ndarray                 #: (n,) bool: the step's fluxes count
    reasons: list                      #: [(companion, (n,) str: 'in band' or why not)]
    line_of_sight: dict | None         #: companion -> (n, 3) unit vectors, BRDF frame
    markers: list                      #: [(step index in the batch, MarkerArray CDR bytes)]


class BatchComputer:
    """The science of a run's batches, in order (the processor's statistics and the trails
    carry over from batch to batch)."""

    def __init__(self, processor: ScienceProcessor):
        self.processor = processor
        self.trails = Trails()

    def compute(self, stamps, t, states, *, v_ref=None, first_step: int = 0,
                markers_every: int = 0, line_of_sight: bool = False,
                publish: bool = True) -> BatchOutputs | None:
        """Process one batch: ``stamps`` (n,) [ns], ``t`` (n,) [s since the epoch],
        ``states`` {name: (n, 3) positions [m] eci}; ``v_ref`` (n, 3) the reference's
        velocities [m/s] (markers need them; None: no markers this batch), ``first_step``
        the run's index of the batch's first published step. ``publish`` False: only into
        the statistics (returns None)."""
        batch = self.processor.process(t, states)
        if not publish:
            return None
        cfg = self.processor.config
        markers = []
        if markers_every and v_ref is not None:
            markers = self._markers(first_step, stamps, t, states, v_ref, markers_every)
        return BatchOutputs(
            stamps=np.asarray(stamps, dtype=np.int64),
            angles=angle_values(batch, cfg.companions), target=target_values(batch),
            flux=flux_values(batch, cfg.surfaces),
            scored=np.asarray(batch.scored, dtype=bool),
            reasons=[(sc, view.reasons()) for sc, view in batch.views.items()],
            line_of_sight=({sc: view.line_of_sight_brdf for sc, view in batch.views.items()}
                           if line_of_sight else None),
            markers=markers)

    def _markers(self, first_step, stamps, t, states, v_ref, every) -> list:
        """Every step's relative positions into the trails; every ``every``-th step a
        MarkerArray (leo_science.markers: spheres, trails, the target, lines of sight) in
        ``ref/rtn``, the frame of ``/formation/<sc>/relative`` (leo_dynamics.frames)."""
        from .nodes.markers import serialized_marker_array
        cfg = self.processor.config
        r_ref = states[cfg.reference]
        relative = {sc: positions_rtn(r_ref, v_ref, states[sc]) for sc in cfg.companions}
        if self.trails.trail_s == np.inf:       # one orbit of the reference
            self.trails.trail_s = orbit_period_s(r_ref[0], v_ref[0], cfg.earth.mu)
        out = []
        for k, stamp in enumerate(stamps):
            for sc in cfg.companions:
                self.trails.add(sc, t[k], relative[sc][k])
            self.trails.add(cfg.reference, t[k], (0.0, 0.0, 0.0))
            if (first_step + k) % every:
                continue
            specs = formation_markers({sc: relative[sc][k] for sc in cfg.companions},
                                      DecimatedTrails(self.trails, TRAIL_POINTS),
                                      target_rtn(r_ref[k], cfg.earth.radius, cfg.toa_altitude),
                                      reference=cfg.reference)
            out.append((k, serialized_marker_array(specs, int(stamp))))
        return out
