"""Controllers by name: ``make_controller('none', params, context)``.

Every module of this package (other than ``base``) defines controller classes and
registers them with :func:`register`; adding a controller is adding a module. Which one runs
is one parameter of the run (``controller.name`` in the scenario, ``--controller`` on the
command line).

Other distributions add controllers without touching this package through the entry-point
group :data:`ENTRY_POINT_GROUP` (``leo_guidance.controllers``): each entry point names a
class, registered under the entry point's name, e.g. in the distribution's ``pyproject.toml``

.. code-block:: toml

    [project.entry-points."leo_guidance.controllers"]
    my-law = "my_package.controllers:MyLaw"

The class's ``name`` must be that name (it is set when the class has none). An entry point
that cannot be loaded, does not give a controller class, or takes a name already registered
is left out with a :class:`ControllerEntryPointWarning` naming it, and asking for its name
gives an :class:`~leo_dynamics.validation.InputError` with the reason (never a traceback).
"""

from __future__ import annotations

import importlib
import pkgutil
import re
import warnings
from typing import Mapping

from leo_dynamics.validation import InputError

from .base import Controller, ControllerBase, ControllerContext, Plan, UNBOUNDED

__all__ = ['Controller', 'ControllerBase', 'ControllerContext', 'Plan', 'UNBOUNDED',
           'register', 'controller_names', 'controller_class', 'make_controller',
           'ENTRY_POINT_GROUP', 'ControllerEntryPointWarning']

#: Entry-point group through which other distributions register controller classes.
ENTRY_POINT_GROUP = 'leo_guidance.controllers'

#: What a controller name may be: it becomes part of a topic name (``-`` written ``_``).
NAME_PATTERN = re.compile(r'^[a-z][a-z0-9_-]*$')

_REGISTRY: dict[str, type] = {}
#: Entry points that could not be registered: name -> why (for the error asking for it).
_BROKEN: dict[str, str] = {}
_loaded = False
_modules: frozenset[str] | None = None


class ControllerEntryPointWarning(UserWarning):
    """An entry point of :data:`ENTRY_POINT_GROUP` was left out (the message says why)."""


def register(cls: type) -> type:
    """Class decorator: make ``cls`` available under ``cls.name``."""
    name = cls.name
    if name in _REGISTRY and _REGISTRY[name] is not cls:
        raise ValueError(f'controller name {name!r} registered twice')
    _REGISTRY[name] = cls
    return cls


def _load_all() -> None:
    global _loaded
    if _loaded:
        return
    for module in sorted(_builtin_modules()):
        importlib.import_module(f'{__name__}.{module}')
    _loaded = True
    _load_entry_points()


def _load_entry_points() -> None:
    """Register the classes of :data:`ENTRY_POINT_GROUP`; a broken one is warned about and
    remembered in ``_BROKEN``, never raised."""
    from importlib.metadata import entry_points
    try:
        found = entry_points(group=ENTRY_POINT_GROUP)
    except Exception as err:  # unreadable metadata of some installed distribution
        warnings.warn(f'controller entry points ({ENTRY_POINT_GROUP}) could not be read: '
                      f'{type(err).__name__}: {err}', ControllerEntryPointWarning, stacklevel=3)
        return
    for point in sorted(found, key=lambda p: p.name):
        reason = _register_entry_point(point)
        if reason is not None:
            dist = getattr(point, 'dist', None)
            where = f' of {dist.name} {dist.version}' if dist is not None else ''
            _BROKEN[point.name] = (f'controller entry point {point.name!r} ({point.value}{where}, '
                                   f'group {ENTRY_POINT_GROUP}) left out: {reason}')
            warnings.warn(_BROKEN[point.name], ControllerEntryPointWarning, stacklevel=3)


def _register_entry_point(point) -> str | None:
    """Load and register one entry point; the reason it cannot be, or ``None``."""
    if not NAME_PATTERN.match(point.name):
        return f'the name must match {NAME_PATTERN.pattern} (it becomes a topic name)'
    if point.name in _REGISTRY:
        existing = _REGISTRY[point.name]
        return f'the name is already registered by {existing.__module__}.{existing.__qualname__}'
    try:
        cls = point.load()
    except (Exception, SystemExit) as err:  # third-party imports may raise anything
        return f'loading it raised {type(err).__name__}: {err}'
    if not isinstance(cls, type) or not callable(getattr(cls, 'plan', None)) \
            or not callable(getattr(cls, 'initial_horizon', None)):
        return (f'it gives {cls!r}, not a controller class (one with plan() and '
                f'initial_horizon(), see leo_guidance.controllers.base)')
    name = getattr(cls, 'name', None)
    if name is None:
        cls.name = point.name
    elif name != point.name:
        return (f'its class {cls.__qualname__} is named {name!r}; the entry point and the '
                f'class name must agree (the horizon topic carries the name)')
    _REGISTRY[point.name] = cls
    return None


def controller_names() -> list[str]:
    """Registered controller names, sorted."""
    _load_all()
    return sorted(_REGISTRY)


def _builtin_class(name) -> type | None:
    """The class this package's module named after ``name`` (``-`` read ``_``) registers as
    ``name``, importing that module only; None where there is none (then every module and the
    entry points are loaded). A run asks for one controller: importing all of them (scipy's
    optimisers, the numba kernels) cost every run's start, and each process of a
    ``--processes`` run's, ~0.7 s. An entry point cannot take a built-in name (it is left out
    with a warning once all are loaded), so this finds what the full registry would."""
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        return None
    module = name.replace('-', '_')
    if module == 'base' or module not in _builtin_modules():
        return None
    importlib.import_module(f'{__name__}.{module}')
    return _REGISTRY.get(name)


def _builtin_modules() -> frozenset[str]:
    """The controller modules of this package (not ``base``, not private)."""
    global _modules
    if _modules is None:
        _modules = frozenset(info.name for info in pkgutil.iter_modules(__path__)
                             if info.name != 'base' and not info.name.startswith('_'))
    return _modules


def controller_class(name: str, field: str = 'controller') -> type:
    """The class registered as ``name``; :class:`InputError` lists the available ones.

    A comma-separated ``name`` (``deploy,chao``) is a sequence of controllers handing over
    from one to the next (:mod:`._sequence`).
    """
    from ._sequence import is_sequence, sequence_class
    if is_sequence(name):
        return sequence_class(name, field)
    builtin = _builtin_class(name)
    if builtin is not None:
        return builtin
    _load_all()
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        if isinstance(name, str) and name in _BROKEN:
            raise InputError(field, _BROKEN[name]) from None
        raise InputError(field, f'unknown controller {name!r}; available: '
                                f'{", ".join(controller_names())}') from None


def make_controller(name: str, params: Mapping | None = None,
                    context: ControllerContext | None = None) -> Controller:
    """Build the controller registered as ``name`` with its parameters (validated)."""
    cls = controller_class(name)
    return cls(dict(params or {}), context or ControllerContext())
