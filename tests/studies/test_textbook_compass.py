"""The textbook compass gait (`gaitopt.studies.textbook_compass`, written from Goswami et
al. 1998 with scipy only) against gaitopt's solve: two independent derivations and
solvers of the same gait, for the Goswami walker and for a walker made up here."""

import numpy as np
import pytest

import gaitopt
from gaitopt.studies.textbook_compass import Compass, heel_strike, solve_textbook, step

MADE_UP = """
name = "made-up compass"
gravity = 9.81
slope_deg = 2.5
hip_mass = 7.0
[leg]
mass = 3.2
length = 0.9
com_from_ankle = 0.35
[leg.foot]
kind = "point"
"""


@pytest.mark.parametrize("problem", [gaitopt.load("goswami"), gaitopt.loads(MADE_UP)], ids=["goswami", "made-up"])
def test_the_textbook_route_finds_gaitopts_gait(problem):
    gait = gaitopt.solve(problem)
    assert gait.converged and gait.period == 1
    textbook = solve_textbook(Compass.of(problem))
    # DOP853 at rtol 1e-10 bounds the agreement of the states and the step period
    assert np.max(np.abs(textbook.state0 - gait.state0)) < 1e-8
    assert textbook.step_period == pytest.approx(gait.step_period, abs=1e-8)
    # central differences with step 1e-6 of a map integrated to 1e-10: about 1e-4 at worst
    np.testing.assert_allclose(np.sort_complex(textbook.multipliers), np.sort_complex(gait.floquet_multipliers),
                               atol=1e-4)


def test_the_textbook_heel_strike_conserves_both_angular_momenta_and_swaps_the_legs():
    """Plastic impact at the new contact, frictionless hip: the legs swap angles, and the
    post-impact rates are those gaitopt's step record gives."""
    problem = gaitopt.load("goswami")
    gait = gaitopt.solve(problem)
    end = np.array(gait.steps[0].state_end)
    after = heel_strike(Compass.of(problem), end)
    assert after[:2] == pytest.approx([end[1], end[0]])
    np.testing.assert_allclose(after, gait.steps[0].state_after, atol=1e-12)
    x, period = step(Compass.of(problem), gait.state0)
    assert period == pytest.approx(gait.step_period, abs=1e-8)
