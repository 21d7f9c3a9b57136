"""A disk cache for the science tables that are costly to build and never change.

The reference flux tables (:class:`leo_science.flux.ReferenceFluxTable`) integrate each
surface's radiance over 160 x 160 hemisphere nodes at ~220 Sun zeniths: about 1 s per surface,
the same numbers for every run. :func:`cached_values` keeps such arrays as ``.npy`` files,
keyed by a SHA-256 of everything they depend on: the caller's key (the surface model's
parameters, the node spacing, the rule) and the source of the modules that compute them
(:data:`SOURCES`), so an edit of the physics invalidates the cache by itself. A file that
cannot be read is rebuilt; a cache directory that cannot be written is skipped (the values
are then computed every time), never an error.

Where: ``$LEO_CACHE_DIR`` (``scripts/_env.sh`` sets it to ``.venv/leo-cache``, beside the
numba cache); ``LEO_CACHE_DIR=`` (empty) turns caching off; unset, ``$XDG_CACHE_HOME/leo`` or
``~/.cache/leo``.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
from pathlib import Path
from typing import Callable

import numpy as np

#: Modules whose source is part of every key (what the cached numbers are computed by).
SOURCES = ('brdf.py', 'flux.py', 'quadrature.py', 'table_cache.py')


def cache_dir() -> Path | None:
    """The cache directory, or None when caching is off (``LEO_CACHE_DIR`` set empty)."""
    value = os.environ.get('LEO_CACHE_DIR')
    if value is not None:
        return Path(value) if value else None
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return Path(base) / 'leo'


@functools.lru_cache(maxsize=1)
def _source_digest() -> str:
    here = Path(__file__).parent
    digest = hashlib.sha256(np.__version__.encode())
    for name in SOURCES:
        digest.update(name.encode())
        digest.update((here / name).read_bytes())
    return digest.hexdigest()


def cache_key(*parts) -> str:
    """The file stem for ``parts`` (their ``repr``s: give values whose repr is exact, such
    as frozen dataclasses of floats, floats and strings) and the sources' digest."""
    digest = hashlib.sha256(_source_digest().encode())
    digest.update(repr(parts).encode())
    return digest.hexdigest()[:32]


def cached_values(kind: str, parts: tuple, compute: Callable[[], np.ndarray],
                  shape: tuple | None = None) -> np.ndarray:
    """``compute()`` (a float64 array), from the cache when an identical one was kept.

    ``kind`` names the file (``<kind>-<key>.npy``); ``parts`` is what the values depend on
    besides the sources; ``shape``, when given, is the shape a kept array must have (another
    is rebuilt). The returned array is read-only.
    """
    directory = cache_dir()
    path = None
    if directory is not None:
        try:
            path = directory / f'{kind}-{cache_key(kind, *parts)}.npy'
        except OSError:
            path = None  # the sources cannot be read (an install without them): no caching
    if path is not None:
        try:
            values = np.load(path, allow_pickle=False)
            if values.dtype == np.float64 and (shape is None or values.shape == shape):
                values.flags.writeable = False
                return values
        except (OSError, ValueError, EOFError):
            pass       # missing or damaged: rebuild
    values = np.ascontiguousarray(compute(), dtype=np.float64)
    if path is not None:
        _store(path, values)
    values.flags.writeable = False
    return values


def _store(path: Path, values: np.ndarray) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix='.tmp')
        try:
            with os.fdopen(fd, 'wb') as handle:
                np.save(handle, values, allow_pickle=False)
            os.replace(tmp, path)      # atomic: a reader sees the whole file or none
        except BaseException:
            os.unlink(tmp)
            raise
    except OSError:
        pass                           # read-only or full: compute every time instead
