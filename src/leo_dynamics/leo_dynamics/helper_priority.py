"""The CPU priority of a run's helper processes.

A one-process run (``leo sim``) has its graph in one process: the executor and every node's
callbacks share one core, and that process's speed is the run's. Its helpers, the science
node's worker (:mod:`leo_science.worker`) and the summary's bag follower
(:mod:`leo_bringup.bag_follower`), work beside it on the other cores. On a 2-core machine they
and the system's own threads asked for more than the second core, and the graph's thread
waited on the run queue for about 12 % of a 10-day run (its ``schedstat``). Each helper
therefore lowers its own priority by :data:`HELPER_NICENESS` as it starts (as ``nice -n``
would): when a core is contended the graph goes first and a helper catches up when the graph
waits. The helpers' work is unchanged (the bag is the same bytes), and the run waits for it at
the end. What it buys is measured by ``scripts/bench graph`` (``benchmarks/README.md``).
"""

from __future__ import annotations

import os

#: How much less CPU priority (a niceness increment, 0..19) a helper process takes.
HELPER_NICENESS = 10


def lower_priority(increment: int = HELPER_NICENESS) -> None:
    """Raise this process's niceness by ``increment`` (as far as 19 goes); a system that
    refuses it leaves the priority as it is."""
    try:
        os.nice(increment)
    except OSError:
        pass
