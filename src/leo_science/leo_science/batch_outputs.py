"""What the science node publishes for a batch of state steps, computed without ROS.

:class:`BatchComputer` holds a :class:`~leo_science.processor.ScienceProcessor` and the
marker trails; :meth:`BatchComputer.compute` processes a batch (the statistics accumulate)
and returns a :class:`BatchOutputs`: the value rows of the science records
(:mod:`leo_science.records`), each companion's in-band reason, the lines of sight when asked
for, the serialized ``/formation/markers`` arrays of the batch's marker steps, and every
message the node publishes for the batch, serialized (:class:`RecordMessages`), so that the
node only sends bytes. It runs in the node's process or in a worker process beside it
(:mod:`leo_science.worker`): the same code, so the same bytes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .markers import (DecimatedTrails, Trails, formation_markers, orbit_period_s,
                      positions_rtn, target_rtn)
from .geometry import IN_BAND_REASON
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
    #: [(topic key, CDR bytes)] in publish order (:class:`RecordMessages`, then the markers)
    messages: list = field(default_factory=list)


def published_steps(first_step: int, n: int, publish_every: int) -> np.ndarray:
    """Indices in a batch of ``n`` steps (the run's steps ``first_step`` on) of the steps
    whose records are published: every ``publish_every``-th of the run."""
    return np.flatnonzero((np.arange(first_step, first_step + n) % publish_every) == 0)


class RecordMessages:
    """The science records of a batch's steps, serialized (``leo_science.nodes._cdr``), in
    the order the node publishes them (topic by topic in stamp order: the bag orders by log
    time, then topic, so the file is the same as step by step): per companion its lines of
    sight (when asked for), the angles, the in-band flags where they change (every step with
    ``in_band_every_step``), the target, the fluxes of the steps that count. Topic keys:
    ``line_of_sight/<sc>``, ``angles``, ``in_band``, ``target``, ``flux`` (TOPICS.md). The
    last flags published carry over from batch to batch."""

    def __init__(self, config):
        from diagnostic_msgs.msg import DiagnosticStatus
        from .nodes import BRDF_FRAME, GEOCENTRIC_FRAME
        from .nodes._cdr import JointStateWriter, StampedTripleWriter
        from .records import TARGET_NAMES, angle_names, flux_names
        self._ok = int.from_bytes(DiagnosticStatus.OK, 'little')
        self._warn = int.from_bytes(DiagnosticStatus.WARN, 'little')
        self._los = StampedTripleWriter(BRDF_FRAME)
        self._angles = JointStateWriter(BRDF_FRAME, angle_names(config.companions))
        self._target = JointStateWriter(GEOCENTRIC_FRAME, TARGET_NAMES)
        self._flux = JointStateWriter('', flux_names(config.surfaces))
        self.last_flags = None

    def messages(self, outputs: BatchOutputs, chosen, in_band_every_step: bool = False) -> list:
        """``(topic key, bytes)`` of the steps ``chosen`` (indices) of ``outputs``."""
        from .nodes._cdr import diagnostic_array
        out = []
        stamps = outputs.stamps[chosen]
        if outputs.line_of_sight is not None:
            for sc, los_all in outputs.line_of_sight.items():
                key = f'line_of_sight/{sc}'
                out += [(key, self._los.serialize(stamp, *los))
                        for stamp, los in zip(stamps.tolist(), los_all[chosen].tolist())]
        out += [('angles', data)
                for data in self._angles.serialize_many(stamps, outputs.angles[chosen])]
        # A step's flags: per companion in band or the reason why not (in band iff 'in band').
        reasons = [(sc, r[chosen]) for sc, r in outputs.reasons]
        changed = np.ones(stamps.size, dtype=bool)
        if not in_band_every_step and reasons:
            changed[1:] = np.any([r[1:] != r[:-1] for _sc, r in reasons], axis=0)
        for k in np.flatnonzero(changed).tolist():
            statuses = [(self._ok if r[k] == IN_BAND_REASON else self._warn, f'science/{sc}',
                         str(r[k]), sc) for sc, r in reasons]
            if k == 0 and statuses == self.last_flags and not in_band_every_step:
                continue
            out.append(('in_band', diagnostic_array(int(stamps[k]), statuses)))
            self.last_flags = statuses
        out += [('target', data)
                for data in self._target.serialize_many(stamps, outputs.target[chosen])]
        scored = outputs.scored[chosen]
        out += [('flux', data) for data in self._flux.serialize_many(
            stamps[scored], outputs.flux[chosen][scored])]
        return out


class BatchComputer:
    """The science of a run's batches, in order (the processor's statistics and the trails
    carry over from batch to batch)."""

    def __init__(self, processor: ScienceProcessor):
        self.processor = processor
        self.trails = Trails()
        self.records = RecordMessages(processor.config)

    def compute(self, stamps, t, states, *, v_ref=None, first_step: int = 0,
                markers_every: int = 0, line_of_sight: bool = False,
                publish: bool = True, publish_every: int = 1,
                in_band_every_step: bool = False) -> BatchOutputs | None:
        """Process one batch: ``stamps`` (n,) [ns], ``t`` (n,) [s since the epoch],
        ``states`` {name: (n, 3) positions [m] eci}; ``v_ref`` (n, 3) the reference's
        velocities [m/s] (markers need them; None: no markers this batch), ``first_step``
        the run's index of the batch's first published step, ``publish_every`` and
        ``in_band_every_step`` the node's settings for the batch (:class:`RecordMessages`).
        ``publish`` False: only into the statistics (returns None)."""
        batch = self.processor.process(t, states)
        if not publish:
            return None
        cfg = self.processor.config
        markers = []
        if markers_every and v_ref is not None:
            markers = self._markers(first_step, stamps, t, states, v_ref, markers_every)
        outputs = BatchOutputs(
            stamps=np.asarray(stamps, dtype=np.int64),
            angles=angle_values(batch, cfg.companions), target=target_values(batch),
            flux=flux_values(batch, cfg.surfaces),
            scored=np.asarray(batch.scored, dtype=bool),
            reasons=[(sc, view.reasons()) for sc, view in batch.views.items()],
            line_of_sight=({sc: view.line_of_sight_brdf for sc, view in batch.views.items()}
                           if line_of_sight else None),
            markers=markers)
        chosen = published_steps(first_step, len(outputs.stamps), publish_every)
        if chosen.size:
            outputs.messages = self.records.messages(outputs, chosen, in_band_every_step)
        outputs.messages += [('markers', data) for _k, data in markers]
        return outputs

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
        t = np.asarray(t, dtype=float)
        for sc in cfg.companions:
            self.trails.extend(sc, t, relative[sc])
        self.trails.extend(cfg.reference, t, np.zeros((len(t), 3)))
        out = []
        for k in range((-first_step) % every, len(stamps), every):
            specs = formation_markers({sc: relative[sc][k] for sc in cfg.companions},
                                      DecimatedTrails(self.trails.at(t[k]), TRAIL_POINTS),
                                      target_rtn(r_ref[k], cfg.earth.radius, cfg.toa_altitude),
                                      reference=cfg.reference)
            out.append((k, serialized_marker_array(specs, int(stamps[k]))))
        return out
