"""One definition of a node's parameters, and what rclpy makes of it.

Each node keeps a :class:`ParameterTable` of :class:`Param` rows beside it: name, default (its
type is the parameter's type), description, unit, allowed range or choices, and whether it
is read-only (changing it mid-run would mean nothing: the epoch, the spacecraft, the force
model, the step...). From that one table:

- :meth:`Param.descriptor` builds the rclpy ``ParameterDescriptor`` (``type``,
  ``description`` with unit and range, ``floating_point_range`` / ``integer_range``,
  ``read_only``, ``additional_constraints`` naming the range or the choices), what
  ``ros2 param describe`` and the ``describe_parameters`` service show;
- :func:`declare` declares them on a node and checks the start values: a value of the wrong
  type or out of range is an :class:`~leo_dynamics.validation.InputError`, one line naming
  the parameter and the allowed range (``spin_main`` prints it and exits 2);
- at run time (the ``set_parameters`` service, as ``ros2 param set`` calls it) rclpy refuses
  a read-only parameter and a wrong type with its reason, the on-set callback registered here
  refuses a value out of range with the range as reason (open bounds and array items
  included, which rclpy's closed ranges cannot say), and a writable parameter, once set, is
  handed to the node's ``on_change`` so that it really takes effect.

The checks (:meth:`Param.check`) need no node and no ROS context; only the descriptor and
:func:`declare` touch rclpy.
"""

from __future__ import annotations

import array
import math
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field

from ..validation import InputError

#: ROS 2 type names (rcl_interfaces/ParameterType) of the Python types a default may have.
_SCALAR_TYPES = {bool: 'bool', int: 'integer', float: 'double', str: 'string'}
_INT64_MAX = 2 ** 63 - 1
_RANGE = re.compile(r'^\s*([\[(])\s*(-?inf|[-+0-9.e]+)\s*,\s*(-?inf|[-+0-9.e]+)\s*([\])])\s*$')


def _kind(value) -> str:
    """What a value is, in the message's words (the ROS type names where they apply)."""
    if isinstance(value, bool):
        return 'a bool'
    if isinstance(value, int):
        return 'an integer'
    if isinstance(value, float):
        return 'a double'
    if isinstance(value, str):
        return 'a string'
    if isinstance(value, (list, tuple, array.array)):
        return 'an array'
    return type(value).__name__


def _show(value) -> str:
    if isinstance(value, float):
        text = f'{value:.10g}'
        return text if any(c in text for c in '.ein') else text + '.0'   # a double reads so
    if isinstance(value, (list, tuple, array.array)):
        return '[' + ', '.join(_show(v) for v in value) + ']'
    return repr(value) if isinstance(value, str) else str(value)


@dataclass(frozen=True)
class Param:
    """One parameter of a node.

    Parameters
    ----------
    name : str
        The ROS parameter name.
    default
        Its default; its Python type is the parameter's ROS type (bool, integer, double,
        string, or a non-empty list of one of them: an array; ROS cannot type an empty array,
        so an empty list is written ``['']``).
    description : str
        What it is, without unit or range (both are added).
    unit : str
        Unit of a number (``s``, ``m/s``, ``km``, ``deg``, ``s, wall clock``), empty if none.
    range : str
        Allowed interval of a number, or of each item of an array of numbers, as
        ``'[a, b]'`` / ``'(a, b)'`` / mixed, with ``inf``; ``')'`` at ``inf`` means finite.
        Empty: any value of the type (NaN and infinities included).
    choices : tuple
        Allowed values (of each item of an array): strings (``''`` where an empty value means
        none) or integers. Empty: any value in the range.
    read_only : bool
        True when changing it mid-run would mean nothing; False for the parameters the node
        applies when they are set (its ``on_change``).
    """

    name: str
    default: object
    description: str
    unit: str = ''
    range: str = ''
    choices: tuple = ()
    read_only: bool = True
    _bounds: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if isinstance(self.default, list) and not self.default:
            raise ValueError(f'{self.name}: an array default needs an item (ROS types arrays by '
                             f'their items; write [\'\'] for none)')
        item = self.default[0] if isinstance(self.default, list) else self.default
        if type(item) not in _SCALAR_TYPES:
            raise ValueError(f'{self.name}: default {self.default!r} is not a ROS parameter type')
        bounds = None
        if self.range:
            match = _RANGE.match(self.range)
            if match is None or type(item) not in (int, float):
                raise ValueError(f'{self.name}: bad range {self.range!r} for a {self.item_type}')
            left, low, high, right = match.groups()
            bounds = (float(low), left == '(', float(high), right == ')')
        object.__setattr__(self, 'choices', tuple(self.choices))
        object.__setattr__(self, '_bounds', bounds)
        self.check(self.default)        # a table whose default it refuses is a bug

    # --- what it is --------------------------------------------------------------------
    @property
    def is_array(self) -> bool:
        return isinstance(self.default, list)

    @property
    def item_type(self) -> str:
        """The ROS name of the (item) type: bool, integer, double or string."""
        item = self.default[0] if self.is_array else self.default
        return _SCALAR_TYPES[type(item)]

    @property
    def type_name(self) -> str:
        """The ROS type name: ``double``, ``string_array``..."""
        return self.item_type + ('_array' if self.is_array else '')

    def allowed(self) -> str:
        """The allowed values in words: ``range (0, inf) s``, ``one of: a, b``, or ''."""
        if self.choices:
            return 'one of: ' + ', '.join("''" if c == '' else c if isinstance(c, str)
                                          else _show(c) for c in self.choices)
        if self._bounds is not None:
            return f'range {self.range}' + (f' {self.unit}' if self.unit else '')
        return ''

    def text(self) -> str:
        """The descriptor's description: what it is, unit, range, whether it can be set."""
        parts = [self.description + (f' [{self.unit}]' if self.unit else '')]
        if self.choices:
            parts.append(('each item ' if self.is_array else '') + self.allowed())
        elif self._bounds is not None:
            parts.append(('each item in' if self.is_array else 'allowed') + f' range {self.range}')
        parts.append('read-only' if self.read_only else 'writable while the node runs')
        return '; '.join(parts)

    # --- checks ------------------------------------------------------------------------
    def check(self, value):
        """``value`` if it is of this parameter's type and allowed (an array as a list), else
        :class:`InputError` naming the parameter (an array's item by index) and what is
        allowed, e.g. ``output_step_s: got -1.0; allowed range (0, inf) s``."""
        if self.is_array:
            if not isinstance(value, (list, tuple, array.array)):
                raise InputError(self.name, f'got {_kind(value)} {_show(value)}; expected '
                                            f'{self._expected()}')
            items = list(value)
            for index, item in enumerate(items):
                self._check_item(f'{self.name}[{index}]', item)
            return items
        self._check_item(self.name, value)
        return value

    def _expected(self) -> str:
        article = 'an' if self.item_type == 'integer' else 'a'
        what = f'an array of {self.item_type}' if self.is_array else f'{article} {self.item_type}'
        return what + (f' (each item in {self.allowed()})' if self.is_array and self.allowed()
                       else f' in {self.allowed()}' if self.allowed() else '')

    def _check_item(self, where: str, value) -> None:
        wanted = _SCALAR_TYPES[type(self.default[0] if self.is_array else self.default)]
        if _SCALAR_TYPES.get(type(value)) != wanted:
            hint = f' (write {value}.0)' if wanted == 'double' and type(value) is int else ''
            expected = (f'{"an" if wanted == "integer" else "a"} {wanted}' if self.is_array
                        else self._expected())
            raise InputError(where, f'got {_kind(value)} {_show(value)}; expected '
                                    f'{expected}{hint}')
        if self._bounds is not None and not self._inside(value):
            raise InputError(where, f'got {_show(value)}; allowed {self.allowed()}')
        if self.choices and value not in self.choices:
            raise InputError(where, f'got {_show(value)}; allowed: '
                                    f'{self.allowed().removeprefix("one of: ")}')

    def _inside(self, value) -> bool:
        low, low_open, high, high_open = self._bounds
        if math.isnan(value):
            return False
        above = value > low if low_open else value >= low
        below = value < high if high_open else value <= high
        return above and below

    # --- rclpy ---------------------------------------------------------------------------
    def descriptor(self):
        """The rclpy ``ParameterDescriptor``. Its ``floating_point_range`` /
        ``integer_range`` is the closed range rclpy can state (an open bound is given as the
        bound itself, an integer one as the next integer, ``inf`` as the largest int64);
        :meth:`check` (the on-set callback) refuses what is outside the exact range."""
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
        from rclpy.parameter import Parameter
        descriptor = ParameterDescriptor(
            name=self.name, type=Parameter.Type.from_parameter_value(self.default).value,
            description=self.text(), read_only=self.read_only,
            additional_constraints=self.allowed())
        if self._bounds is not None and not self.is_array:
            low, low_open, high, high_open = self._bounds
            if self.item_type == 'double':
                descriptor.floating_point_range = [FloatingPointRange(
                    from_value=low, to_value=high, step=0.0)]
            else:
                descriptor.integer_range = [IntegerRange(
                    from_value=_int_bound(low, low_open, +1),
                    to_value=_int_bound(high, high_open, -1), step=0)]
        return descriptor


def _int_bound(value: float, is_open: bool, inward: int) -> int:
    if math.isinf(value):
        return _INT64_MAX if value > 0 else -_INT64_MAX - 1
    return int(value) + (inward if is_open else 0)


class ParameterTable(Mapping):
    """A node's parameters, name -> :class:`Param`, in declaration order."""

    def __init__(self, *params: Param):
        self._params = {p.name: p for p in params}
        if len(self._params) != len(params):
            raise ValueError('a parameter is defined twice')

    def __getitem__(self, name: str) -> Param:
        return self._params[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._params)

    def __len__(self) -> int:
        return len(self._params)

    def defaults(self) -> dict:
        """name -> default."""
        return {name: p.default for name, p in self._params.items()}

    @property
    def writable(self) -> tuple[str, ...]:
        """The names of the parameters that can be set while the node runs."""
        return tuple(name for name, p in self._params.items() if not p.read_only)

    def check(self, values: Mapping) -> SetParametersOutcome:
        """Check ``values`` (name -> value; names not in the table are rclpy's or another
        table's and pass): the first refusal, or success."""
        for name, value in values.items():
            param = self._params.get(name)
            if param is None:
                continue
            if param.read_only:
                return SetParametersOutcome(False, f'{name}: read-only, fixed for the run')
            try:
                param.check(value)
            except InputError as err:
                return SetParametersOutcome(False, str(err))
        return SetParametersOutcome(True, '')


@dataclass(frozen=True)
class SetParametersOutcome:
    """Whether a set of parameter values is accepted, and why not."""

    successful: bool
    reason: str


def _overrides(node) -> dict:
    """The values rclpy will give the node's parameters when they are declared (its
    ``parameter_overrides`` and the command line's ``-p`` / ``--params-file``), read before
    declaring so that a bad one is our one-line error, not rclpy's exception. rclpy keeps them
    in ``Node._parameter_overrides`` (rclpy 3 to 7) and offers no public accessor."""
    return {name: p.value for name, p in getattr(node, '_parameter_overrides', {}).items()}


def declare(node, table: ParameterTable,
            on_change: Callable[[dict], None] | None = None) -> dict:
    """Declare ``table`` on ``node`` and return name -> start value (arrays as lists).

    A start value of the wrong type or out of range raises :class:`InputError` naming the
    parameter and the allowed range. Then registers the run-time checks: the on-set callback
    refuses a read-only parameter (rclpy does too, first) and a value outside the allowed
    range with the range as reason; ``on_change(values)`` is called after a successful set
    with the writable ones set (name -> value), and must make them take effect. A table
    with writable parameters needs an ``on_change``.
    """
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    if table.writable and on_change is None:
        raise ValueError(f'writable parameters {", ".join(table.writable)} need an on_change')
    overrides = _overrides(node)
    for name, param in table.items():
        if name in overrides:
            param.check(overrides[name])
    values = {}
    for name, param in table.items():
        try:
            node.declare_parameter(name, param.default, param.descriptor())
        except (InvalidParameterTypeException, InvalidParameterValueException) as err:
            # Not read above (overrides rclpy holds elsewhere): its own words, on one line.
            raise InputError(name, f'{" ".join(str(err).split())}; expected '
                                   f'{param._expected()}') from None
        values[name] = param.check(node.get_parameter(name).value)

    def on_set(parameters) -> SetParametersResult:
        outcome = table.check({p.name: p.value for p in parameters})
        return SetParametersResult(successful=outcome.successful, reason=outcome.reason)

    def after_set(parameters) -> None:
        changed = {p.name: table[p.name].check(p.value) for p in parameters
                   if p.name in table and not table[p.name].read_only}
        if changed:
            on_change(changed)

    node.add_on_set_parameters_callback(on_set)
    if on_change is not None:
        node.add_post_set_parameters_callback(after_set)
    return values
