"""ROS_DOMAIN_ID allocation: one DDS domain per run, never shared by two runs on a host.

Each run (and each test that starts nodes) takes a domain with :func:`allocate_domain`, which
holds an exclusive ``flock`` on ``<lock dir>/domain-<id>.lock`` for as long as the lease lives;
another process asking for a domain skips the locked ones. The search starts at an offset
derived from the process id so that parallel pytest-xdist workers rarely even contend. With
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (set by :func:`ros_environment`) nothing off the
host joins the run.

Domain ids 1..101 are used: on Linux, Fast DDS's default port mapping (7400 + 250 * id)
stays below the ephemeral port range (32768+) up to id 101, and 0 is left to whatever else
runs on the host with the default domain.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from leo_dynamics.validation import InputError

#: Domain ids handed out [first, last].
DOMAIN_RANGE = (1, 101)
#: Largest ROS_DOMAIN_ID Fast DDS accepts: its port formula (7400 + 250 * id + offsets)
#: passes 65535 above 232 ("Calculated port number is too high").
MAX_DOMAIN_ID = 232


def check_domain_id(field: str, value) -> int:
    """``value`` as a ROS domain id in [0, 232], or :class:`InputError` naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= MAX_DOMAIN_ID:
        raise InputError(field, f'got {value!r}; allowed range [0, {MAX_DOMAIN_ID}] (an '
                                f'integer; Fast DDS computes its ports from it)')
    return value


def lock_dir() -> Path:
    """Where the domain lock files live (``$LEO_DOMAIN_LOCK_DIR`` or the temp directory)."""
    path = Path(os.environ.get('LEO_DOMAIN_LOCK_DIR',
                               Path(tempfile.gettempdir()) / 'leo-ros-domains'))
    path.mkdir(parents=True, exist_ok=True)
    return path


@dataclass
class DomainLease:
    """A DDS domain id held for one run; :meth:`release` (or ``with``) gives it back."""

    domain_id: int
    _fd: int | None = None
    #: The namespace's locks (its own, exclusive, then its ancestors', shared).
    _namespace_fds: list = field(default_factory=list)

    def release(self) -> None:
        _unlock([*self._namespace_fds, self._fd])
        self._namespace_fds, self._fd = [], None

    def __enter__(self) -> 'DomainLease':
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    def __del__(self):
        self.release()


def _try_lock(domain_id: int, shared: bool = False, suffix: str = '') -> int | None:
    fd = os.open(lock_dir() / f'domain-{domain_id}{suffix}.lock', os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, (fcntl.LOCK_SH if shared else fcntl.LOCK_EX) | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    if not shared:
        os.ftruncate(fd, 0)
        os.write(fd, f'{os.getpid()}\n'.encode())
    return fd


def _unlock(fds) -> None:
    """Release and close the lock files ``fds`` (``None`` entries skipped)."""
    for fd in fds:
        if fd is not None:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)


def _namespace_locks(domain_id: int, namespace: str) -> list | None:
    """An exclusive lock on ``namespace`` and shared ones on each namespace above it
    (``/a/b``: ``/a/b`` exclusive, ``/a`` shared), or None when another run holds a
    conflicting one: one run per namespace, and none in a namespace nested in another's
    (a recorder for ``/a`` would also record ``/a/b``'s topics)."""
    parts = [p for p in namespace.split('/') if p]
    held = []
    wanted = [('/' + '/'.join(parts), False)] + [('/' + '/'.join(parts[:k]), True)
                                                for k in range(len(parts) - 1, 0, -1)]
    for name, shared in wanted:
        fd = _try_lock(domain_id, shared=shared, suffix=name.replace('/', '-'))
        if fd is None:
            _unlock(held)
            return None
        held.append(fd)
    return held


def allocate_domain(preferred: int | None = None, namespace: str = '') -> DomainLease:
    """Lease a free domain id (``preferred`` if given: it must then be free).

    With a ``namespace`` (``/formation_a``) a ``preferred`` domain may be shared by runs in
    other namespaces (formations in one domain, their topics apart): a shared lock on the
    domain and an exclusive one on the domain and namespace (shared ones on the namespaces
    above it, so that no run flies in a namespace nested in another's: ``/a`` and ``/a/b``
    cannot share a domain, ``/a/b`` and ``/a/c`` can); a run without a namespace (which
    records every topic of its domain) still needs the domain to itself.

    Raises
    ------
    InputError
        ``domain_id`` outside the allowed range or already in use by another run.
    RuntimeError
        Every domain of :data:`DOMAIN_RANGE` is in use on this host.
    """
    first, last = DOMAIN_RANGE
    if preferred is not None:
        check_domain_id('domain_id', preferred)
        if namespace:
            fd = _try_lock(preferred, shared=True)
            if fd is not None:
                lease = DomainLease(preferred, fd)
                fds = _namespace_locks(preferred, namespace)
                if fds is None:
                    lease.release()
                    raise InputError('domain_id', f'domain {preferred} is in use by another '
                                                  f'run in namespace {namespace}, or in one '
                                                  f'above or below it, on this host')
                lease._namespace_fds = fds
                return lease
        else:
            fd = _try_lock(preferred)
        if fd is None:
            raise InputError('domain_id', f'domain {preferred} is in use by another run on '
                                          f'this host')
        return DomainLease(preferred, fd)
    count = last - first + 1
    start = (os.getpid() * 7) % count
    for k in range(count):
        domain_id = first + (start + k) % count
        fd = _try_lock(domain_id)
        if fd is not None:
            return DomainLease(domain_id, fd)
    raise RuntimeError(f'every ROS domain {first}..{last} is in use on this host')


def ros_environment(domain_id: int, localhost_only: bool = True) -> dict[str, str]:
    """Environment variables that put a process on ``domain_id``, discovering peers on this
    host only (``LOCALHOST``) or on the local subnet (``SUBNET``, ROS 2's default), with the
    graph's Fast DDS profiles (:func:`leo_dynamics.nodes.fastdds_profiles_file`)."""
    from leo_dynamics.nodes import FASTDDS_PROFILES_VARIABLE, fastdds_profiles_file
    return {'ROS_DOMAIN_ID': str(domain_id),
            'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST' if localhost_only else 'SUBNET',
            FASTDDS_PROFILES_VARIABLE: fastdds_profiles_file()}
