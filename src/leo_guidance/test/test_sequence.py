"""Controller sequences (``deploy,chao``): the hand-over protocol, with stand-in stages."""

import math
from typing import ClassVar

import numpy as np
import pytest

from leo_dynamics.maneuvers import Maneuver
from leo_dynamics.validation import InputError
import leo_guidance.controllers as registry
from leo_guidance.controllers import (ControllerBase, ControllerContext, Plan, controller_class,
                                      make_controller)
from leo_dynamics.nodes import horizon_topic

STATES = {sc: np.zeros(6) for sc in ('ref', 'leo1', 'leo2', 'leo3')}


class _First(ControllerBase):
    """Sends one burn at t = 100 s when first asked and is done at 250 s."""

    name: ClassVar[str] = 'test-first'
    allowed_params: ClassVar[tuple[str, ...]] = ('done_at',)
    done_s = None

    def plan(self, t_s, states, next_t_s):
        if self.done_s is None:
            self.done_s = float(self.params.get('done_at', 250.0))
            return Plan((Maneuver('leo1', 100.0, (0.0, 0.1, 0.0)),), math.inf)
        return Plan((), math.inf)


class _Second(ControllerBase):
    """Burns 10 s after every sample once handed over; records the hand-over time."""

    name: ClassVar[str] = 'test-second'
    handed_over_at = None

    def handover(self, t_s):
        self.handed_over_at = t_s

    def plan(self, t_s, states, next_t_s):
        assert self.handed_over_at is not None and t_s >= self.handed_over_at
        return Plan((Maneuver('leo2', t_s + 10.0, (0.0, 0.0, 0.01)),), next_t_s)


@pytest.fixture(autouse=True)
def stand_ins(monkeypatch):
    # Registered for these tests only (the registry is shared by the whole session).
    registry.controller_names()
    monkeypatch.setitem(registry._REGISTRY, _First.name, _First)
    monkeypatch.setitem(registry._REGISTRY, _Second.name, _Second)


def test_the_next_stage_takes_over_at_the_first_sample_after_the_first_is_done():
    seq = make_controller('test-first,test-second', {}, ControllerContext())
    assert seq.name == 'test-first,test-second' and seq.initial_horizon() == -math.inf
    first = seq.plan(0.0, STATES, 60.0)
    # The first stage's burn, and a horizon up to its hand-over time.
    assert [m.epoch_s for m in first.maneuvers] == [100.0] and first.horizon_s == 250.0
    for t in (60.0, 120.0, 180.0, 240.0):
        plan = seq.plan(t, STATES, t + 60.0)
        assert plan.maneuvers == () and plan.horizon_s == max(250.0, t + 60.0)
    assert seq.controllers[1].handed_over_at is None
    # 300 s is the first sample at or after 250 s: the second stage starts there.
    plan = seq.plan(300.0, STATES, 360.0)
    assert seq.controllers[1].handed_over_at == 300.0
    assert [(m.sc, m.epoch_s) for m in plan.maneuvers] == [('leo2', 310.0)]
    assert plan.horizon_s == 360.0


def test_a_sequence_routes_parameters_by_stage_and_names_bad_ones():
    seq = make_controller('test-first,test-second', {'test-first': {'done_at': 500.0}},
                          ControllerContext())
    assert seq.plan(0.0, STATES, 60.0).horizon_s == 500.0
    with pytest.raises(InputError) as err:
        make_controller('test-first,test-second', {'test-first': {'speed': 1}},
                        ControllerContext())
    assert err.value.field == 'controller.params.test-first.speed'
    with pytest.raises(InputError) as err:
        make_controller('test-first,test-second', {'bogus': {}}, ControllerContext())
    assert err.value.field == 'controller.params.bogus'


@pytest.mark.parametrize('name, words', [
    ('test-first,', 'two or more controller names'),
    ('test-first,test-first', 'appears once'),
    ('test-first,bogus', "unknown controller 'bogus'"),
    ('test-second,test-first', 'cannot take over'),
])
def test_bad_sequences_are_one_line_errors(name, words):
    with pytest.raises(InputError) as err:
        make_controller(name, {}, ControllerContext())
    assert words in str(err.value) and '\n' not in str(err.value)


def test_deploy_then_chao_is_a_valid_sequence_with_a_valid_horizon_topic():
    cls = controller_class('deploy,chao')
    assert cls.stages == ('deploy', 'chao') and cls.needs_states
    topic = horizon_topic('deploy,chao')
    assert topic == 'guidance/deploy__chao/horizon'     # relative: a namespace moves it
    from rclpy.validate_topic_name import validate_topic_name
    validate_topic_name(topic)
