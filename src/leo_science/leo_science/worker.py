"""The science node's computation in a worker process beside it.

In a one-process run every node shares one core (the executor and the GIL); the science
(BRDF view geometry, the flux quadratures, the markers: about 1.4 s of a 30-day run) is the
largest part that does not need the node. :class:`ScienceWorker` runs a
:class:`~leo_science.batch_outputs.BatchComputer` in a spawned process: the node sends each
batch of states (:meth:`~ScienceWorker.submit`, never blocking: the pipe holds many batches)
and takes the outputs back in order (:meth:`~ScienceWorker.take`) when it looks, at its
next batch or flush tick. The same code computes either way, so a run's bag is the same
bytes with or without the worker (tested against ``--processes``, whose science node
computes in its own process).

Protocol (length-prefixed pickles on the worker's stdin and stdout): ``('config',
ScienceConfig)`` first; ``('batch', kwargs)`` -> ``('outputs', n, BatchOutputs or
None)``; ``('summary',)`` -> ``('summary', dict)``; ``('stop',)``; a failure ->
``('error', text)``, after which the worker has ended.
"""

from __future__ import annotations

import os
import pickle
import struct

#: Bytes each pipe between the node and the worker is asked to hold (a batch of 480 steps is
#: about 60 kB, its outputs a few hundred): fewer waits; fs.pipe-max-size may allow less.
PIPE_BYTES = 4 * 1024 * 1024
#: Longest wait for the worker's answers at the end of a run [s].
ANSWER_TIMEOUT_S = 120.0

_LENGTH = struct.Struct('<Q')


class WorkerError(RuntimeError):
    """The worker failed or ended; the message says why."""


class ScienceWorker:
    """A worker process computing a :class:`ScienceConfig`'s batches (see the module)."""

    def __init__(self, config):
        import subprocess
        import sys
        # A process of its own (python -m, not multiprocessing: nothing of the caller's main
        # module is imported again, and this process's DDS threads are not forked).
        self._proc = subprocess.Popen([sys.executable, '-m', 'leo_science.worker'],
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE)
        _grow_pipe(self._proc.stdin.fileno())
        self._out = self._proc.stdin.fileno()
        os.set_blocking(self._out, False)
        self._in = self._proc.stdout.fileno()
        self._buffer = b''
        self._answers: list = []    # read while sending, not yet taken
        self.in_flight = 0          #: steps sent and not taken back yet
        self._send(('config', config))

    def submit(self, n_steps: int, **job) -> None:
        """Send a batch (the keyword arguments of BatchComputer.compute) of ``n_steps``."""
        self._send(('batch', job))
        self.in_flight += n_steps

    def _send(self, message) -> None:
        """Write a message; while the pipe is full, read the worker's answers (it may be
        waiting for its own pipe to empty: neither side ever waits for the other)."""
        import select
        payload = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        data = memoryview(_LENGTH.pack(len(payload)) + payload)
        while data:
            try:
                data = data[os.write(self._out, data):]
                continue
            except BlockingIOError:
                pass
            except OSError as err:
                raise WorkerError(f'the science worker has ended ({err})') from None
            readable, _, _ = select.select([self._in], [self._out], [])
            if readable:
                self._answers.extend(self._read())

    def take(self, timeout_s: float | None = 0.0) -> list:
        """The answers that have arrived, in order: ``('outputs', n, BatchOutputs)`` and
        ``('summary', dict)``; waits up to ``timeout_s`` for one if none has (None: as long
        as it takes). Raises :class:`WorkerError` for a failed or ended worker."""
        import select
        answers, self._answers = self._answers, []
        wait = 0.0 if answers else timeout_s
        while select.select([self._in], [], [], wait)[0]:
            answers.extend(self._read())
            wait = 0.0                      # take what else is there, without waiting
        return answers

    def _read(self) -> list:
        """The whole answers in what the pipe holds now (one read)."""
        chunk = os.read(self._in, 1 << 20)
        if not chunk:
            raise WorkerError(f'the science worker ended (exit code '
                              f'{self._proc.poll()}) without answering')
        self._buffer += chunk
        answers = []
        while len(self._buffer) >= _LENGTH.size:
            (size,) = _LENGTH.unpack_from(self._buffer)
            if len(self._buffer) < _LENGTH.size + size:
                break
            message = pickle.loads(self._buffer[_LENGTH.size:_LENGTH.size + size])
            self._buffer = self._buffer[_LENGTH.size + size:]
            if message[0] == 'error':
                raise WorkerError(f'the science worker failed: {message[1]}')
            if message[0] == 'outputs':
                self.in_flight -= message[1]
            answers.append(message)
        return answers

    def summary(self, timeout_s: float = ANSWER_TIMEOUT_S) -> tuple[list, dict]:
        """(the outputs still in flight, in order; the processor's summary)."""
        self._send(('summary',))
        outputs = []
        while True:
            answers = self.take(timeout_s)
            if not answers:
                raise WorkerError(f'the science worker gave no summary within {timeout_s:g} s')
            for answer in answers:
                if answer[0] == 'summary':
                    return outputs, answer[1]
                outputs.append(answer)

    def close(self) -> None:
        """Stop the worker (idempotent)."""
        if self._proc is None:
            return
        import subprocess
        try:
            self._send(('stop',))
        except WorkerError:
            pass
        try:
            self._proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        for stream in (self._proc.stdin, self._proc.stdout):
            try:
                stream.close()
            except OSError:
                pass
        self._proc = None


def _grow_pipe(fd: int) -> None:
    """Let the pipe at ``fd`` hold :data:`PIPE_BYTES` (or as much as fs.pipe-max-size
    allows): fewer waits for the other side."""
    import fcntl
    try:
        with open('/proc/sys/fs/pipe-max-size') as f:
            size = min(PIPE_BYTES, int(f.read()))
        fcntl.fcntl(fd, getattr(fcntl, 'F_SETPIPE_SZ', 1031), size)
    except (OSError, ValueError):
        pass


def _serve() -> None:
    """The worker's loop (``python -m leo_science.worker``): the config, then batches in and
    outputs out on stdin and stdout, until ``stop`` or the end of stdin."""
    import signal
    import sys
    import traceback
    from leo_dynamics.helper_priority import lower_priority
    # A terminal's Ctrl-C goes to the whole process group: the node decides when to stop.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    lower_priority()        # the node's process goes first where a core is contended
    source = os.fdopen(os.dup(0), 'rb', buffering=0)
    sink = os.fdopen(os.dup(1), 'wb', buffering=0)
    os.dup2(2, 1)          # anything a library prints goes to stderr, not into the answers
    sys.stdout = sys.stderr
    _grow_pipe(sink.fileno())

    def read_exactly(n: int) -> bytes:
        data = b''
        while len(data) < n:
            more = source.read(n - len(data))
            if not more:
                raise EOFError
            data += more
        return data

    def send(message) -> None:
        data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
        sink.write(_LENGTH.pack(len(data)) + data)

    try:
        from .batch_outputs import BatchComputer
        from .processor import ScienceProcessor
        (size,) = _LENGTH.unpack(read_exactly(_LENGTH.size))
        _kind, config = pickle.loads(read_exactly(size))
        computer = BatchComputer(ScienceProcessor(config))
        while True:
            (size,) = _LENGTH.unpack(read_exactly(_LENGTH.size))
            message = pickle.loads(read_exactly(size))
            if message[0] == 'batch':
                job = message[1]
                send(('outputs', len(job['t']), computer.compute(**job)))
            elif message[0] == 'summary':
                send(('summary', computer.processor.summary()))
            else:
                return
    except EOFError:                    # the node has gone
        return
    except Exception as err:  # noqa: BLE001 - told to the node, which fails the run
        try:
            send(('error', f'{type(err).__name__}: {err}\n{traceback.format_exc()}'))
        except OSError:
            pass


if __name__ == '__main__':
    _serve()
