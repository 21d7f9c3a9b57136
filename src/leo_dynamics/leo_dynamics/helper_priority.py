"""The CPU priority of a run's helper processes.

A one-process run (``leo sim``) has its graph in one process: the executor and every node's
callbacks share one core, and that process's speed is the run's. Its helpers, the science
node's worker (:mod:`leo_science.worker`) and the summary's bag follower
(:mod:`leo_bringup.bag_follower`), work beside it on the other cores. On a 2-core machine they
and the system's own threads asked for more than the second core, and the graph's thread
waited on the run queue for about 12 % of a 10-day run (its ``schedstat``). Each helper
therefore lowers its own priority by :data:`HELPER_NICENESS` as it starts (as ``nice -n``
would): when a core is contended the graph goes first and a helper catches up when the graph
waits. With ``--processes`` the bag follower is a thread of the parent
(:class:`leo_bringup.bag_follower.ThreadFollower`) beside the node processes, which then use
both cores; it lowers its own thread's priority the same way (:func:`lower_thread_priority`).
The helpers' work is unchanged (the bag is the same bytes), and the run waits for it at the
end. What it buys is measured by ``scripts/bench graph`` and ``scripts/bench processes``
(``benchmarks/README.md``).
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


def lower_thread_priority(increment: int = HELPER_NICENESS) -> None:
    """Raise the calling thread's niceness by ``increment`` (as far as 19 goes), and so that
    of the threads it starts. Linux keeps a niceness per thread (setpriority(2) on the
    thread's id); elsewhere, or where it is refused, the priority stays as it is."""
    import threading
    tid = threading.get_native_id()
    try:
        os.setpriority(os.PRIO_PROCESS, tid,
                       min(19, os.getpriority(os.PRIO_PROCESS, tid) + increment))
    except (OSError, AttributeError):
        pass
