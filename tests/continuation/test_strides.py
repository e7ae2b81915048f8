"""Continuation from identical legs into different ones: the one-step gait of identical
legs is followed as the two-step stride it also is (no one-step gait exists once the
legs differ); its multipliers are the one-step gait's squared; an odd period asked for
is refused; a [leg] key, which moves both legs, keeps the one-step gait."""

import numpy as np
import pytest

from gaitopt.continuation.branch import ContinuationSettings
from gaitopt.continuation.gaits import continue_gait
from gaitopt.continuation.parameters import continuation_parameter
from gaitopt.hybrid.simulation import simulate
from gaitopt.model.problem import load, loads
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.settings import GaitError, OrbitSettings

NAMED_LEGS = loads("""
name = "identical named legs"
slope_deg = 3.0
hip_mass = 10.0
first_stance = "long"
[legs.long]
mass = 5.0
length = 1.0
com_from_ankle = 0.5
[legs.long.foot]
kind = "point"
[legs.short]
mass = 5.0
length = 1.0
com_from_ankle = 0.5
[legs.short.foot]
kind = "point"
""", source="named.toml")

ONCE = ContinuationSettings(switch_branches=False)


@pytest.mark.parametrize("parameter, stop", [("legs.short.length", 0.995), ("legs.short.mass", 4.0)])
def test_a_key_of_one_leg_continues_the_one_step_gait_as_a_stride(parameter, stop):
    one_step = solve(NAMED_LEGS)
    assert one_step.period == 1
    start = continuation_parameter(NAMED_LEGS, parameter).value(NAMED_LEGS)
    branch = continue_gait(NAMED_LEGS, parameter, start, stop, ONCE, OrbitSettings())
    assert branch.period == 2 and len(branch.points) >= 3
    first = branch.points[0].gait
    # The same orbit: two equal steps, the one-step gait's multipliers squared.
    np.testing.assert_allclose(first.state0, one_step.state0, atol=1e-9)
    assert first.steps[0].step_period == pytest.approx(first.steps[1].step_period, abs=1e-10)
    squared = np.sort_complex(np.asarray(one_step.floquet_multipliers) ** 2)
    np.testing.assert_allclose(np.sort_complex(first.floquet_multipliers), squared, atol=1e-8)
    # Away from the start the legs differ, the two steps differ, and an independent
    # simulation of the problem there returns to the stride after two steps, not one.
    last = branch.points[-1]
    at = last.gait.problem
    assert not at.identical_legs
    run = simulate(at, last.gait.state0, 2, stance=last.gait.stance0)
    assert len(run.steps) == 2
    np.testing.assert_allclose(run.final_state, last.gait.state0, atol=1e-8)
    assert abs(run.steps[0].step_period - run.steps[1].step_period) > 1e-6


def test_an_odd_period_is_refused_where_the_legs_come_to_differ():
    with pytest.raises(GaitError, match="makes the two legs differ.*--period 2"):
        continue_gait(NAMED_LEGS, "legs.short.length", 1.0, 0.99, ONCE, OrbitSettings(period=1))


def test_a_key_of_both_legs_keeps_the_one_step_gait():
    goswami = load("goswami")
    branch = continue_gait(goswami, "leg.length", 1.0, 0.99, ONCE, OrbitSettings())
    assert branch.period == 1 and branch.points[-1].gait.problem.identical_legs
