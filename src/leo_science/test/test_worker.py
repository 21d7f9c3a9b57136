"""The science worker (leo_science.worker) computes exactly what the node computes in its
own process (leo_science.batch_outputs.BatchComputer): the same arrays bit for bit, the same
marker bytes, the same summary, over batches that carry the trails and statistics from one
to the next; and a worker that fails says so instead of hanging the node."""

import numpy as np
import pytest

from leo_science.batch_outputs import BatchComputer
from leo_science.processor import ScienceConfig, ScienceProcessor
from leo_science.worker import ScienceWorker, WorkerError

EPOCH = '2000-01-01T00:00:00Z'
EPOCH_NS = 946684800 * 10 ** 9


def _jobs(table4, steps=1500, batch=480):
    """Batches of a day of the Table 4 formation, one a minute (the last one partial), with
    markers every 30 steps, as the node sends them."""
    t = np.arange(steps) * 60.0
    states = table4.states(t)
    jobs = []
    for start in range(0, steps, batch):
        part = slice(start, min(steps, start + batch))
        jobs.append(dict(stamps=EPOCH_NS + np.rint(t[part] * 1e9).astype(np.int64),
                         t=t[part], states={sc: s[part, :3] for sc, s in states.items()},
                         v_ref=states['ref'][part, 3:], first_step=start, markers_every=30,
                         line_of_sight=True, publish=True))
    return jobs


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def test_the_worker_computes_what_the_node_computes_bit_for_bit(table4):
    config = ScienceConfig(epoch=EPOCH)
    here = BatchComputer(ScienceProcessor(config))
    worker = ScienceWorker(config)
    try:
        jobs = _jobs(table4)
        for job in jobs:
            worker.submit(len(job['t']), **job)
        assert worker.in_flight == 1500
        answers = []
        while len(answers) < len(jobs):
            answers += worker.take(timeout_s=60)
        assert worker.in_flight == 0
        in_worker, summary = worker.summary()
        assert in_worker == []
    finally:
        worker.close()
    markers = 0
    for job, (kind, steps, outputs) in zip(jobs, answers):
        assert kind == 'outputs' and steps == len(job['t'])
        expected = here.compute(**job)
        for field in ('stamps', 'angles', 'target', 'flux', 'scored', 'reasons',
                      'line_of_sight', 'markers'):
            assert _same(getattr(outputs, field), getattr(expected, field)), field
        markers += len(outputs.markers)
    assert markers == 50                    # steps 0, 30, ... 1470
    assert summary == here.processor.summary()


def test_a_failing_worker_is_an_error_not_a_hang(table4):
    worker = ScienceWorker(ScienceConfig(epoch=EPOCH))
    try:
        job = _jobs(table4, steps=10)[0]
        job['states'] = {'ref': job['states']['ref']}      # the companions missing
        worker.submit(10, **job)
        with pytest.raises(WorkerError, match='the science worker failed'):
            while True:
                assert worker.take(timeout_s=60), 'no answer in 60 s'
    finally:
        worker.close()


def test_the_worker_runs_at_a_lower_cpu_priority_than_the_node(table4):
    """The worker lowers its own priority by HELPER_NICENESS (capped at 19) as it starts
    (before it answers anything), so that the node's process goes first on a contended
    core."""
    import os
    from leo_dynamics.helper_priority import HELPER_NICENESS
    mine = os.getpriority(os.PRIO_PROCESS, 0)
    worker = ScienceWorker(ScienceConfig(epoch=EPOCH))
    try:
        job = _jobs(table4, steps=10)[0]
        worker.submit(10, **job)
        assert worker.take(timeout_s=60)
        assert os.getpriority(os.PRIO_PROCESS, worker._proc.pid) == \
            min(19, mine + HELPER_NICENESS)
    finally:
        worker.close()
