"""Degenerate but valid inputs give their limit, or are refused by `check` naming the key.

Expected numbers: a foot whose segments all have zero length is a point foot, so
its gait is the point-foot (Goswami) gait to the accuracy of the two shooting
solves (1e-9); a segment of zero length is the limit of short ones (the gait
changes by O(length), checked against 1e-6 m); a leg with its centre of mass at the
hip has no swing inertia, so its equations of motion are singular: refused.
"""

from pathlib import Path

import numpy as np
import pytest

from gaitopt.cli import main
from gaitopt.model.keys import ProblemError
from gaitopt.model.problem import load
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.settings import OrbitSettings

ROOT = Path(__file__).resolve().parent.parent
POINT = load("goswami")
NO_JUDGE = OrbitSettings(attractor=None)

ZERO_FEET = {
    "rollover": {"kind": "rollover", "hindfoot_gain": 0.8, "forefoot_gain": 0.8, "hindfoot_length": 0.0,
                 "forefoot_length": 0.0},
    "arc": {"kind": "arc", "radius": 0.3, "hindfoot_arc": 0.0, "forefoot_arc": 0.0},
    "parabola": {"kind": "parabola", "gain": 0.8, "vertex_offset": 0.0, "hindfoot_arc": 0.0, "forefoot_arc": 0.0},
}


def multipliers(gait):
    return np.sort_complex(np.asarray(gait.floquet_multipliers))


@pytest.mark.parametrize("kind", list(ZERO_FEET))
def test_a_foot_of_zero_length_is_a_point_foot(kind, capsys):
    reference = solve(POINT, NO_JUDGE)
    gait = solve(POINT.with_foot(ZERO_FEET[kind]), NO_JUDGE)
    assert gait.converged
    assert np.max(np.abs(gait.state0 - reference.state0)) < 1e-9
    assert gait.step_period == pytest.approx(reference.step_period, abs=1e-9)
    assert np.max(np.abs(multipliers(gait) - multipliers(reference))) < 1e-8
    step = gait.steps[0]
    assert step.rollover_arc_used == pytest.approx(0.0, abs=1e-12)   # nothing to roll on
    assert "NaN" not in capsys.readouterr().err                       # no warnings either


def test_a_rollover_segment_of_zero_length_is_the_limit_of_short_ones():
    # (without a forefoot the walker cannot roll forwards at all: it falls back, with
    # any length below a few centimetres; the hindfoot is the segment to shrink)
    feet = load("rollover_gain08")
    base = dict(feet.raw["leg"]["foot"])
    zero = solve(feet.with_foot({**base, "hindfoot_length": 0.0}), NO_JUDGE)
    short = solve(feet.with_foot({**base, "hindfoot_length": 1e-7}), NO_JUDGE)
    assert zero.converged and short.converged
    assert np.max(np.abs(zero.state0 - short.state0)) < 1e-6
    assert zero.step_period == pytest.approx(short.step_period, abs=1e-6)


def test_an_arc_of_zero_length_on_one_side_is_the_limit_of_short_ones():
    base = {"kind": "arc", "radius": 0.3, "hindfoot_arc": 0.0, "forefoot_arc": 0.1}
    zero = solve(POINT.with_foot(base), NO_JUDGE)
    short = solve(POINT.with_foot({**base, "hindfoot_arc": 1e-7}), NO_JUDGE)
    assert zero.converged and short.converged
    assert np.max(np.abs(zero.state0 - short.state0)) < 1e-6


def test_a_centre_of_mass_at_the_hip_is_refused_naming_the_key(capsys):
    with pytest.raises(ProblemError, match="leg.com_from_ankle") as info:
        load("goswami", {"leg.com_from_ankle": 1.0})
    assert info.value.key == "leg.com_from_ankle"
    assert main(["check", "goswami", "--set", "leg.com_from_ankle=1.0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no inertia" in err and "leg.com_from_ankle" in err


def test_a_person_whose_segment_sits_at_the_hip_is_refused_naming_that_key():
    with pytest.raises(ProblemError, match="person.thigh_com_height") as info:
        load("amputee_mid", {"person.thigh_com_height": 0.946})
    assert info.value.key == "person.thigh_com_height"


def test_a_centre_of_mass_within_one_percent_of_the_hip_is_refused_and_at_one_percent_solves():
    with pytest.raises(ProblemError, match="within 1 %"):
        load("goswami", {"leg.com_from_ankle": 0.995})
    gait = solve(load("goswami", {"leg.com_from_ankle": 0.99}), OrbitSettings(attractor=None))
    # the model still integrates: a gait (violently unstable, spectral radius about 70), or the
    # reason its verification failed, in a few seconds
    assert gait.converged or "verification" in gait.status


def test_a_swing_leg_sent_round_the_hip_is_the_same_pose():
    from gaitopt.hybrid.simulation import simulate

    run = simulate(POINT, [-0.27, 0.27, 100.0, 100.0], 3)   # 100 rad/s: the swing leg spins
    for step in run.steps:
        assert abs(step.interleg_angle) <= np.pi and all(abs(v) <= np.pi for v in step.state_after[:2])
    assert run.outcome.name != "INTEGRATION_FAILED"
