"""Ground reaction forces of a solved gait (eq 5.2-5.7) and the Fig 5.7 comparison."""

import numpy as np
import pytest

from gaitopt.model.problem import load
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.orbit import solve
from gaitopt.prosthesis.reactions import double_hump, step_reactions
from gaitopt.studies import chapter5


@pytest.fixture(scope="module")
def able_gait():
    gait = solve(load("problems/able_72kg.toml"))
    assert gait.converged, gait.reason
    return gait


def _impulse(reaction):
    """Trapezoidal integral of the slope-frame force (N s), phase by phase: the samples
    include both sides of every boundary, so the rule is second order across the jumps."""
    force = np.column_stack([reaction.tangential, reaction.normal]) * reaction.body_weight
    total = np.zeros(2)
    for phase in np.unique(reaction.phase):
        rows = reaction.phase == phase
        total += np.trapezoid(force[rows], reaction.time[rows], axis=0)
    return total


def test_impulse_of_the_ground_reaction_is_the_momentum_change(able_gait):
    """Over single support, integral F dt = m_tot (v_G(end) - v_G(start)) - m_tot g T:
    the sampled force is the walker's centre-of-mass acceleration.  The trapezoidal error
    falls with the square of the sampling interval (measured)."""
    problem = able_gait.problem
    model = WalkerModel(problem)
    stance = next(i for i, leg in enumerate(problem.legs) if leg.name == able_gait.steps[0].stance_leg)
    f, body, phases = model.functions(stance), model.body(stance), model.phases(stance)
    errors = []
    for dt in (4e-3, 2e-3, 1e-3):
        reaction = step_reactions(able_gait, sample_time=dt)
        start = np.array(f.centre_of_mass(reaction.states[0], body, phases.segments[reaction.phase[0]])).ravel()
        end = np.array(f.centre_of_mass(reaction.states[-1], body, phases.segments[reaction.phase[-1]])).ravel()
        gravity = problem.gravity * np.array([np.sin(problem.slope), -np.cos(problem.slope)])
        expected = problem.total_mass * (end[2:] - start[2:] - gravity * reaction.step_period)
        errors.append(np.max(np.abs(_impulse(reaction) - expected)))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(rates - 2) < 0.2), (errors, rates)
    # at 1 ms, below 1e-5 of the impulse of the weight over the step
    assert errors[-1] < 1e-5 * problem.total_mass * problem.gravity * able_gait.steps[0].step_period


def test_centre_of_pressure_stays_put_on_pivots_and_rolls_on_the_shape(able_gait):
    """On the heel and toe pivots the contact point does not move; while rolling it moves
    by the arc length rolled (no slip), and the loaded roll-over point is on the foot."""
    reaction = step_reactions(able_gait)
    phases = WalkerModel(able_gait.problem).phases(0)
    for phase in np.unique(reaction.phase):
        rows = reaction.phase == phase
        if phases.kinds[phase].rolling:
            assert np.ptp(reaction.cop[rows]) > 0.01 and np.all(np.diff(reaction.cop[rows]) > 0)
        else:
            assert np.ptp(reaction.cop[rows]) < 1e-12 and np.ptp(reaction.rollover_x[rows]) < 1e-12
    foot = able_gait.problem.legs[0].foot
    np.testing.assert_allclose(reaction.rollover_y, foot.geometry().profile_values(foot.values(), reaction.rollover_x))
    # per body weight: the mean vertical force over the step is near 1 (the walker does not fall)
    assert 0.8 < np.trapezoid(reaction.vertical, reaction.stance_time) < 1.2


def test_double_hump_of_a_known_signal():
    t = np.linspace(0, 1, 201)
    signal = 0.6 + 0.5 * np.exp(-((t - 0.25) / 0.1) ** 2) + 0.45 * np.exp(-((t - 0.75) / 0.1) ** 2)
    hump = double_hump(t, signal)
    assert hump["first_peak_time"] == pytest.approx(0.25, abs=0.01)
    assert hump["second_peak_time"] == pytest.approx(0.75, abs=0.01)
    assert hump["trough"] == pytest.approx(signal[(t > 0.3) & (t < 0.7)].min())


def test_passive_double_hump_is_shallower_than_measured():
    """The thesis' Fig 5.7 observation, on the CSU trial: every measured stance dips more
    between its two peaks than the passive model's single support does."""
    _, humps = chapter5.grf_comparison()
    measured = [h["dip"] for h in humps if h["source"].startswith("measured")]
    model = [h["dip"] for h in humps if h["source"].startswith("model")]
    assert len(measured) == 2 and len(model) == 2
    assert min(measured) > 0.1 and max(model) < min(measured)
