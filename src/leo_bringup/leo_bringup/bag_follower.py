"""The summary's bag analysis on the other core, while the run is still writing the bag.

:func:`leo_bringup.summary.add_bag_analysis` reads a finished bag: for 30 days of the default
scenario that is about 1.3 s after the graph has stopped (decoding the states, then their
Brouwer mean elements). :class:`BagFollower` starts a child process
(``python -m leo_bringup.bag_follower``) as the run starts. The child reads each chunk as soon
as the bag writer has put it on disk (:class:`leo_bringup.bag.BagWriter` writes a chunk and
its message indexes in one write) into the same :class:`~leo_bringup.summary.RunSeriesBuilder`
the post-run analysis uses, converting the states to mean elements block by block. When the
run ends, only the last chunk and the geometry itself are left.

With ``--processes`` the parent only waits while the node processes run, so the same reading
runs in a thread of it instead (:class:`ThreadFollower`).

The child reads nothing but the file, so the summary still comes from the bag, and its
analysis equals :func:`~leo_bringup.summary.add_bag_analysis` of the finished bag bit for bit
(tested). Wherever it cannot give one (it died, the bag ended without its data end, it did not
answer in time) the run analyses the bag itself, as before.

Protocol: the parent writes a pickled ``{'path', 'scenario', 'namespace'}`` (after its
length, u64) to the child's stdin, and the line ``done PATH`` once the bag is closed and
renamed PATH (a child slower to start than a short run finds it there); the child answers
on stdout with one pickled ``('ok', analysis)`` or ``('error', text)``. The end of stdin
without ``done`` (the parent has gone) ends the child quietly; it ignores SIGINT, which a
terminal sends the whole process group, so that a Ctrl-C stops the run, not its analysis.
"""

from __future__ import annotations

import os
import pickle
import select
import struct
import subprocess
import sys


#: How long the run waits for the child's answer after the bag is closed [s]; the child
#: then has at most the whole analysis left, which a 30-day run does in ~1.3 s.
ANSWER_TIMEOUT_S = 120.0
#: How often the child looks for new records in the bag [s].
POLL_S = 0.02

_MAGIC = b'\x89MCAP0\r\n'


class BagFollower:
    """The parent's handle on the child that follows ``path`` (a bag being written)."""

    def __init__(self, path, scenario, namespace: str = ''):
        self.error: str | None = None
        self._proc = subprocess.Popen(
            [sys.executable, '-m', 'leo_bringup.bag_follower'], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        spec = pickle.dumps({'path': str(path), 'scenario': scenario, 'namespace': namespace})
        try:
            self._proc.stdin.write(struct.pack('<Q', len(spec)) + spec)
            self._proc.stdin.flush()
        except OSError as err:           # the child died at once
            self.error = f'could not start: {err}'

    @classmethod
    def start(cls, path, scenario, namespace: str = '',
              follow: bool = True) -> 'BagFollower | None':
        """A follower of ``path``, or None where it cannot start or is not wanted
        (``follow`` False: leo_bringup.runner.use_helpers decides)."""
        if not follow:
            return None
        try:
            return cls(path, scenario, namespace)
        except OSError:
            return None

    def analysis(self, bag_path, timeout_s: float = ANSWER_TIMEOUT_S) -> dict | None:
        """The bag is closed (and renamed ``bag_path``): the child's
        :func:`leo_bringup.summary.series_analysis` of it, or None (then :attr:`error` says
        why) when it has none to give."""
        if self.error is not None:
            self.close()
            return None
        try:
            # (A child that has died meanwhile: communicate ignores the broken pipe.)
            out, _ = self._proc.communicate(b'done ' + os.fsencode(bag_path) + b'\n',
                                            timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.error = f'no answer within {timeout_s:g} s'
            self.close()
            return None
        try:
            kind, value = pickle.loads(out)
        except Exception:   # noqa: BLE001 - died without a (whole) answer
            self.error = f'the child exited with status {self._proc.returncode} and no answer'
            return None
        if kind != 'ok':
            self.error = value
            return None
        return value

    def __del__(self):
        # A run that failed before asking for the analysis leaves no child behind.
        if getattr(self, '_proc', None) is not None:
            try:
                self.close()
            except Exception:   # noqa: BLE001 - at interpreter exit, say nothing
                pass

    def close(self) -> None:
        """Stop the child if it is still running (idempotent)."""
        if self._proc.poll() is None:
            self._proc.kill()
        self._proc.wait()
        for stream in (self._proc.stdin, self._proc.stdout):
            if stream is not None and not stream.closed:
                try:
                    stream.close()
                except OSError:
                    pass


class ThreadFollower:
    """A follower in a thread of this process, for a parent that only waits while other
    processes run the graph (``--processes``): no second interpreter to start, and no GIL
    to share with a busy executor. The thread lowers its own priority as the child process
    does (:func:`leo_dynamics.helper_priority.lower_thread_priority`). Same interface as
    :class:`BagFollower`."""

    def __init__(self, path, scenario, namespace: str = ''):
        import threading
        self.error: str | None = None
        self._closed = threading.Event()
        self._final_path = None
        self._abandoned = False
        self._answer = None
        self._thread = threading.Thread(target=self._follow, args=(path, scenario, namespace),
                                        name='leo-bag-follower', daemon=True)
        self._thread.start()

    @classmethod
    def start(cls, path, scenario, namespace: str = '',
              follow: bool = True) -> 'ThreadFollower | None':
        """As :meth:`BagFollower.start`."""
        if not follow:
            return None
        return cls(path, scenario, namespace)

    def _follow(self, path, scenario, namespace) -> None:
        from .summary import RunSeriesBuilder, series_analysis
        from leo_dynamics.helper_priority import lower_thread_priority
        lower_thread_priority()     # the node processes go first where a core is contended
        builder = RunSeriesBuilder(scenario, namespace, convert_as_read=True)

        def wait():
            if self._closed.wait(POLL_S):
                if self._abandoned:
                    raise _Incomplete('abandoned')
                return self._final_path
            return None

        try:
            follow(path, builder, wait)
            self._answer = ('ok', series_analysis(builder.finish, scenario))
        except _Incomplete as err:
            self._answer = ('error', str(err))
        except Exception as err:  # noqa: BLE001 - the run analyses the bag itself
            self._answer = ('error', f'{type(err).__name__}: {err}')

    def analysis(self, bag_path, timeout_s: float = ANSWER_TIMEOUT_S) -> dict | None:
        """As :meth:`BagFollower.analysis`."""
        self._final_path = os.fspath(bag_path)
        self._closed.set()
        self._thread.join(timeout_s)
        if self._thread.is_alive() or self._answer is None:
            self.error = f'no answer within {timeout_s:g} s'
            self.close()
            return None
        kind, value = self._answer
        if kind != 'ok':
            self.error = value
            return None
        return value

    def close(self) -> None:
        """Stop following (idempotent; the thread leaves at its next look at the file)."""
        if not self._closed.is_set():
            self._abandoned = True
            self._closed.set()


def add_followed_analysis(summary: dict, scenario, bag_path,
                          follower: BagFollower | ThreadFollower | None, *,
                          bag_ok: bool = True) -> dict:
    """The bag analysis into ``summary`` (:func:`leo_bringup.summary.apply_analysis`): the
    follower's where it has one (``bag_ok``: the bag was closed without a write error),
    else :func:`leo_bringup.summary.add_bag_analysis` of the bag now; the follower is closed
    either way."""
    from .summary import add_bag_analysis, apply_analysis
    analysis = None
    if follower is not None:
        analysis = follower.analysis(bag_path) if bag_ok else None
        follower.close()
    if analysis is not None:
        return apply_analysis(summary, analysis)
    return add_bag_analysis(summary, scenario, bag_path)


class _Incomplete(Exception):
    """The bag ended without its data end (a failed write): no analysis from the child."""


def follow(path, builder, wait) -> None:
    """Read the bag at ``path`` into ``builder`` (a RunSeriesBuilder) chunk by chunk until
    its DataEnd record. ``wait()`` is called whenever the next record is not (wholly) on
    disk yet; it returns None until the writer has closed the file, then the path the file
    was renamed to (read from there if it was renamed before it could be opened here);
    running out of records after that means the bag is incomplete (:class:`_Incomplete`)."""
    import zstandard
    from mcap.opcode import Opcode
    from mcap.records import Channel, Schema
    from .bag import _read_record_body
    from .summary import chunk_body_records, merged_offsets, message_index_offsets
    decompress = zstandard.ZstdDecompressor()
    wanted = set(builder.topics)
    schemas: dict[int, object] = {}
    channels: dict[int, str] = {}          # channel id -> topic, of the wanted topics
    topic_schemas: dict[str, object] = {}
    closed = None
    chunk, offsets = None, {}
    while not os.path.exists(path):         # another process's writer may not have begun
        if closed is not None:
            if not os.path.exists(closed):
                raise _Incomplete(f'{path}: no bag was written')
            path = closed                   # closed and renamed meanwhile
            break
        closed = wait()
    with open(path, 'rb') as f:
        while True:
            if f.read(len(_MAGIC)) == _MAGIC:
                break
            if closed is not None:
                raise _Incomplete(f'{path}: not an MCAP file')
            f.seek(0)
            closed = wait()
        pos = len(_MAGIC)
        while True:
            f.seek(pos)
            head = f.read(9)
            body = None
            if len(head) == 9:
                opcode, length = struct.unpack('<BQ', head)
                body = f.read(length)
            if body is None or len(body) < length:
                if closed is not None:
                    raise _Incomplete(f'{path}: the bag ends at byte {pos} without its '
                                      f'data end')
                closed = wait()
                continue
            pos += 9 + length
            if chunk is not None and opcode != Opcode.MESSAGE_INDEX:
                # Its message indexes all follow it: the chunk is whole.
                builder.add_chunk(chunk_body_records(chunk, decompress, path),
                                  merged_offsets(offsets), topic_schemas)
                chunk, offsets = None, {}
            if opcode == Opcode.SCHEMA:
                schema = _read_record_body(Schema, body)
                schemas[schema.id] = schema
            elif opcode == Opcode.CHANNEL:
                channel = _read_record_body(Channel, body)
                if channel.topic in wanted:
                    channels[channel.id] = channel.topic
                    topic_schemas[channel.topic] = schemas.get(channel.schema_id)
            elif opcode == Opcode.CHUNK:
                chunk = body
            elif opcode == Opcode.MESSAGE_INDEX:
                channel_id, found = message_index_offsets(body)
                topic = channels.get(channel_id)
                if topic is not None and found.size:
                    offsets.setdefault(topic, []).append(found)
            elif opcode == Opcode.DATA_END:
                return


def _child() -> int:
    import signal
    from leo_dynamics.helper_priority import lower_priority
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    lower_priority()        # the run's process goes first where a core is contended
    stdin = sys.stdin.fileno()          # unbuffered: select sees every byte not yet read

    def read_exactly(n: int) -> bytes:
        data = b''
        while len(data) < n:
            more = os.read(stdin, n - len(data))
            if not more:
                raise SystemExit(0)         # the parent has gone
            data += more
        return data

    spec = pickle.loads(read_exactly(struct.unpack('<Q', read_exactly(8))[0]))
    from .summary import RunSeriesBuilder, series_analysis
    scenario = spec['scenario']
    builder = RunSeriesBuilder(scenario, spec['namespace'], convert_as_read=True)

    def wait():
        ready, _, _ = select.select([stdin], [], [], POLL_S)
        if not ready:
            return None
        line = b''
        while not line.endswith(b'\n'):
            more = os.read(stdin, 4096)
            if not more:                    # the parent has gone
                raise SystemExit(0)
            line += more
        # 'done PATH': the bag is closed, and renamed PATH.
        return os.fsdecode(line[len(b'done '):-1])

    try:
        follow(spec['path'], builder, wait)
        answer = ('ok', series_analysis(builder.finish, scenario))
    except _Incomplete as err:
        answer = ('error', str(err))
    except Exception as err:  # noqa: BLE001 - the parent analyses the bag itself
        answer = ('error', f'{type(err).__name__}: {err}')
    out = sys.stdout.buffer
    pickle.dump(answer, out)
    out.flush()
    return 0


if __name__ == '__main__':
    sys.exit(_child())
