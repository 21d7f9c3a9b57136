"""leo_dynamics.nodes.parameters: one parameter definition -> checks, descriptors, callbacks.

The checks are compared with rclpy's own descriptor enforcement (``Node._apply_descriptor``,
what its ``set_parameters`` service runs) on a node without a ROS graph: where the exact
range and rclpy's closed range agree, both must give the same verdict; where they differ
(an open bound), ours must be the stricter.
"""

from __future__ import annotations

import array
import math

import pytest
from rcl_interfaces.msg import ParameterType

from leo_dynamics.nodes.parameters import Param, ParameterTable
from leo_dynamics.validation import InputError

STEP = Param('output_step_s', 60.0, 'state publication step', 's', '(0, inf)')
COUNT = Param('batch_steps', 32, 'steps per call', '', '[1, inf)', read_only=False)
BAND = Param('latitude_band_deg', 60.0, 'scored |latitude|', 'deg', '[0, 90]')
EARTH = Param('earth', 'jgm2', 'Earth model', choices=('jgm2', 'egm2008'))
STATES = Param('initial_states', [0.0], 'states', 'm, m/s', '(-inf, inf)')
NAMES = Param('surfaces', ['ocean'], 'surfaces', choices=('ocean', 'snow'))


def _error(param, value) -> InputError:
    with pytest.raises(InputError) as err:
        param.check(value)
    message = str(err.value)
    assert '\n' not in message and 'Traceback' not in message
    return err.value


@pytest.mark.parametrize('param, value, where, words', [
    (STEP, 0.0, 'output_step_s', 'got 0.0; allowed range (0, inf) s'),      # open bound
    (STEP, -1.0, 'output_step_s', 'allowed range (0, inf) s'),
    (STEP, math.inf, 'output_step_s', 'got inf; allowed range (0, inf) s'),  # ')' at inf: finite
    (STEP, math.nan, 'output_step_s', 'got nan'),
    (STEP, 60, 'output_step_s', 'got an integer 60; expected a double in range (0, inf) s '
                                '(write 60.0)'),                              # ROS types 60 so
    (STEP, 'abc', 'output_step_s', "got a string 'abc'"),
    (STEP, True, 'output_step_s', 'got a bool True'),
    (COUNT, 0, 'batch_steps', 'got 0; allowed range [1, inf)'),
    (COUNT, 2.0, 'batch_steps', 'got a double 2.0; expected an integer'),
    (BAND, 90.5, 'latitude_band_deg', 'allowed range [0, 90] deg'),
    (EARTH, 'mars', 'earth', "got 'mars'; allowed: jgm2, egm2008"),
    (STATES, [1.0, math.nan], 'initial_states[1]', 'got nan; allowed range (-inf, inf) m, m/s'),
    (STATES, 1.0, 'initial_states', 'got a double 1.0; expected an array of double'),
    (STATES, [1.0, 2], 'initial_states[1]', 'got an integer 2; expected a double'),
    (NAMES, ['ocean', 'mud'], 'surfaces[1]', "got 'mud'; allowed: ocean, snow"),
])
def test_a_bad_value_is_one_line_naming_the_parameter_and_what_is_allowed(param, value, where,
                                                                          words):
    err = _error(param, value)
    assert err.field == where
    assert words in err.message, str(err)


@pytest.mark.parametrize('param, value', [
    (STEP, 1e-9), (STEP, 1e300), (COUNT, 1), (COUNT, 2 ** 62), (BAND, 0.0), (BAND, 90.0),
    (EARTH, 'egm2008'), (STATES, [-1e7, 0.0, 7.5e3]), (NAMES, ['snow', 'ocean']),
])
def test_an_allowed_value_passes_unchanged(param, value):
    assert param.check(value) == value


def test_an_array_from_a_message_is_a_list():
    # rclpy hands a double array from the set_parameters service over as array.array('d').
    assert STATES.check(array.array('d', [1.0, 2.0])) == [1.0, 2.0]


def test_descriptor_carries_type_range_read_only_and_the_words():
    d = STEP.descriptor()
    assert (d.name, d.type, d.read_only) == ('output_step_s', ParameterType.PARAMETER_DOUBLE,
                                             True)
    assert not d.integer_range and len(d.floating_point_range) == 1
    r = d.floating_point_range[0]
    assert (r.from_value, r.to_value, r.step) == (0.0, math.inf, 0.0)
    assert d.description == ('state publication step [s]; allowed range (0, inf); read-only')
    assert d.additional_constraints == 'range (0, inf) s'

    d = COUNT.descriptor()
    assert (d.type, d.read_only) == (ParameterType.PARAMETER_INTEGER, False)
    r = d.integer_range[0]
    assert (r.from_value, r.to_value) == (1, 2 ** 63 - 1)       # int64's largest for inf
    assert d.description.endswith('writable while the node runs')

    # Open integer bounds become the next integers inward.
    d = Param('k', 1, 'k', range='(0, 5)').descriptor()
    assert (d.integer_range[0].from_value, d.integer_range[0].to_value) == (1, 4)

    d = EARTH.descriptor()
    assert d.type == ParameterType.PARAMETER_STRING and not d.floating_point_range
    assert d.additional_constraints == 'one of: jgm2, egm2008'
    assert NAMES.descriptor().type == ParameterType.PARAMETER_STRING_ARRAY
    # rclpy applies ranges to scalars only: an array's item range is ours alone.
    d = STATES.descriptor()
    assert d.type == ParameterType.PARAMETER_DOUBLE_ARRAY and not d.floating_point_range


def _rclpy_verdict(param, value) -> bool:
    """rclpy's own check of ``value`` against the descriptor: ``Node._apply_descriptor``, what
    its set_parameters service runs before any callback. It reads nothing of the node but the
    class's tolerance and its (here empty) parameters, so an uninitialised instance serves (no
    context, no DDS participant)."""
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    bare = object.__new__(Node)
    bare._parameters = {}
    result = Node._apply_descriptor(bare, Parameter(param.name, value=value), param.descriptor(),
                                    check_read_only=False)
    return result.successful


@pytest.mark.parametrize('param, value', [
    (STEP, -1.0), (STEP, 0.0), (STEP, 1.0), (STEP, 60), (COUNT, 0), (COUNT, 1), (COUNT, 7),
    (BAND, 90.0), (BAND, 90.1), (BAND, -0.1),
])
def test_rclpy_enforces_the_descriptor_at_least_as_loosely_as_our_check(param, value):
    """Independent enforcement: rclpy's descriptor check. Whatever ours accepts rclpy accepts
    (the descriptor is never stricter than the definition); whatever rclpy refuses ours
    refuses; they differ only at an open bound (0.0 for (0, inf)), which only ours sees."""
    try:
        param.check(value)
        ours = True
    except InputError:
        ours = False
    theirs = _rclpy_verdict(param, value)
    assert theirs or not ours
    if (param, value) != (STEP, 0.0):
        assert ours == theirs


def test_table_check_refuses_read_only_and_out_of_range_and_passes_unknown_names():
    table = ParameterTable(STEP, COUNT)
    assert table.writable == ('batch_steps',)
    assert table.defaults() == {'output_step_s': 60.0, 'batch_steps': 32}
    refused = table.check({'output_step_s': 30.0})
    assert not refused.successful and 'read-only' in refused.reason
    refused = table.check({'batch_steps': 0})
    assert not refused.successful
    assert refused.reason == 'batch_steps: got 0; allowed range [1, inf)'
    assert table.check({'batch_steps': 5, 'use_sim_time': True}).successful


@pytest.mark.parametrize('kwargs, words', [
    (dict(name='x', default=[], description='x'), 'needs an item'),
    (dict(name='x', default='a', description='x', range='[0, 1]'), 'bad range'),
    (dict(name='x', default=1.0, description='x', range='0..1'), 'bad range'),
    (dict(name='x', default=None, description='x'), 'not a ROS parameter type'),
])
def test_a_bad_definition_is_refused_when_the_table_is_built(kwargs, words):
    with pytest.raises(ValueError, match=words):
        Param(**kwargs)
    with pytest.raises(InputError):
        Param('x', 5.0, 'x', range='[0, 1]')          # its own default out of range
    with pytest.raises(ValueError, match='twice'):
        ParameterTable(STEP, STEP)


def test_every_node_table_is_well_formed():
    """The five nodes' tables: each default passes its own check (Param does that when built),
    every number with a unit or a range has one stated, and the descriptor's type is the
    default's."""
    from rclpy.parameter import Parameter

    from leo_dynamics.nodes import propagator
    tables = [propagator.PARAMETERS]
    for module in ('leo_guidance.nodes.guidance', 'leo_science.nodes.science',
                   'leo_bringup.markers_node', 'leo_bringup.foxglove_bridge'):
        try:
            tables.append(__import__(module, fromlist=['PARAMETERS']).PARAMETERS)
        except ImportError:      # a package not on the path in this environment
            continue
    for table in tables:
        for name, param in table.items():
            d = param.descriptor()
            assert d.type == Parameter.Type.from_parameter_value(param.default).value, name
            if name.endswith('_s') or name.endswith('_m_s') or name.endswith('_deg'):
                assert param.unit and param.range, name
