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
from dataclasses import dataclass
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
    _namespace_fd: int | None = None

    def release(self) -> None:
        for name in ('_namespace_fd', '_fd'):
            fd = getattr(self, name)
            if fd is not None:
                fcntl.flock(fd, fcntl.LOCK_UN)
                os.close(fd)
                setattr(self, name, None)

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


def allocate_domain(preferred: int | None = None, namespace: str = '') -> DomainLease:
    """Lease a free domain id (``preferred`` if given: it must then be free).

    With a ``namespace`` (``/formation_a``) a ``preferred`` domain may be shared by runs in
    other namespaces (formations in one domain, their topics apart): a shared lock on the
    domain and an exclusive one on the domain and namespace; a run without a namespace
    (which records every topic of its domain) still needs the domain to itself.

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
            ns_fd = None if fd is None else _try_lock(preferred,
                                                      suffix=namespace.replace('/', '-'))
            if fd is not None and ns_fd is None:
                os.close(fd)
                raise InputError('domain_id', f'domain {preferred} is in use by another run '
                                              f'in namespace {namespace} on this host')
            if fd is not None:
                return DomainLease(preferred, fd, ns_fd)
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
    host only (``LOCALHOST``) or on the local subnet (``SUBNET``, ROS 2's default)."""
    return {'ROS_DOMAIN_ID': str(domain_id),
            'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST' if localhost_only else 'SUBNET'}
