"""Continuation in keys through which the walker is re-derived (a person's mass and height,
a prosthesis' mass, a radius of gyration) and in the ratios of a [person] problem: each
point is a gait of the problem re-derived at that value (an independent simulation of two
steps returns to it, to 1e-8), and
the parameter derivative dp/dvalue, by central differences, is exact for these maps."""

import numpy as np
import pytest
from persons import person_text

from gaitopt.continuation.branch import ContinuationSettings
from gaitopt.continuation.gaits import continue_gait
from gaitopt.continuation.parameters import continuation_parameter
from gaitopt.hybrid.simulation import simulate
from gaitopt.model.keys import ProblemError
from gaitopt.model.problem import load, loads
from gaitopt.periodic.settings import OrbitSettings
from gaitopt.periodic.shooting import parameter_names, parameter_vector

STRIDE = OrbitSettings(period=2, attractor=None)
TALL = loads(person_text("height = 1.8\nmass = 80.0", "prosthesis_mass = 1.4"), source="tall.toml")
MID = load("amputee_mid")


@pytest.mark.parametrize("problem, parameter, start, stop", [
    (MID, "person.mass", 81.5, 79.5),
    (MID, "legs.prosthetic.prosthesis_mass", 1.4, 1.6),
    (MID, "length_ratio", 0.6, 0.59),
    (TALL, "person.height", 1.8, 1.75),
    (TALL, "legs.prosthetic.prosthesis_radius_of_gyration", 0.14, 0.10),
])
def test_rederived_continuation_matches_point_solves(problem, parameter, start, stop):
    branch = continue_gait(problem, parameter, start, stop, ContinuationSettings(switch_branches=False), STRIDE)
    assert len(branch.points) >= 3, branch.end_reason
    param = continuation_parameter(problem, parameter)
    for point in branch.points[1::max(1, len(branch.points) // 3)]:
        at = param.problem_at(problem, point.parameter)
        assert param.value(at) == pytest.approx(point.parameter, rel=1e-12)
        # an independent event-resolved simulation of the re-derived problem returns to the point's state
        run = simulate(at, point.gait.state0, 2, stance=point.gait.stance0)
        assert len(run.steps) == 2, run.ending()
        assert np.max(np.abs(np.array(run.steps[-1].state_after) - point.gait.state0)) < 1e-8
        assert sum(s.step_period for s in run.steps) == pytest.approx(point.gait.stride_period, abs=1e-8)


def test_person_mass_moves_the_hip_alone():
    """Segment data fixed, person.mass sets only the hip mass (m_H = M - 2 m): dp/dM = 1 there, 0 elsewhere."""
    param = continuation_parameter(MID, "person.mass")
    p, dp = param.vector(parameter_vector(MID), 85.0)
    expected = np.zeros_like(dp)
    expected[parameter_names(MID).index("hip_mass")] = 1.0
    np.testing.assert_allclose(dp, expected, atol=1e-9)
    assert p[parameter_names(MID).index("hip_mass")] == pytest.approx(MID.hip_mass + 3.5, rel=1e-14)


def test_person_height_scales_lengths_linearly_and_inertia_quadratically():
    param = continuation_parameter(TALL, "person.height")
    names = parameter_names(TALL)
    base = parameter_vector(TALL)
    p, dp = param.vector(base, 2.0)
    for name in ("physiological.length", "prosthetic.com_from_ankle"):
        i = names.index(name)
        assert p[i] == pytest.approx(base[i] * 2.0 / 1.8, rel=1e-13) and dp[i] == pytest.approx(base[i] / 1.8, rel=1e-8)
    i = names.index("physiological.inertia")
    assert p[i] == pytest.approx(base[i] * (2.0 / 1.8) ** 2, rel=1e-13)
    assert dp[i] == pytest.approx(2 * base[i] * 2.0 / 1.8**2, rel=1e-8)


@pytest.mark.parametrize("problem, parameter, fragment", [
    (MID, "legs.prosthetic.mass", "derived from [person]"),
    (TALL, "person.thigh_mass", "derived from person.height and person.table"),
    (MID, "mass", "did you mean 'person.mass'?"),
    (MID, "prosthesis_mass", "did you mean 'legs.prosthetic.prosthesis_mass'?"),
    # Suggestions are keys a continuation can vary: never a string key such as 'model'.
    (MID, "modell", "not a continuation parameter; use a numeric problem key"),
    (MID, "person.mas", "not a person key (did you mean 'person.mass'?); this file's: person.mass"),
    (MID, "gain", "did you mean 'legs.physiological.foot.gain' or 'legs.prosthetic.foot.gain'?"),
    # ... of the foot the file has: a point foot has no gain to suggest (a new user's trial)
    (load("goswami"), "gain", "not a continuation parameter; use a numeric problem key"),
    # A named leg of identical legs: 'leg.<key>' is suggested only where it is one (a new user's trial).
    (load("goswami"), "legs.prosthetic.mass", "name the key 'leg.mass'"),
    (load("goswami"), "legs.prosthetic.prosthesis_mass", "'prosthesis_mass' is not a numeric key of its legs "
                                                         "(numeric keys: mass, length, com_from_ankle, inertia, radius_of_gyration)"),
])
def test_derived_and_short_keys_are_refused_by_name(problem, parameter, fragment):
    with pytest.raises(ProblemError) as error:
        continuation_parameter(problem, parameter)
    assert fragment in str(error.value)


@pytest.mark.parametrize("problem, parameter", [(MID, "length_ratio"), (MID, "mass_ratio"), (TALL, "length_ratio"),
                                                (MID, "person.mass"), (TALL, "person.height")])
def test_at_its_own_value_a_parameter_leaves_the_walker_as_the_file_has_it(problem, parameter):
    """Different legs: length_ratio moves the first leg's centre of mass and keeps the
    second leg's distance from the hip in the ratio gamma the file has (not both legs at one beta)."""
    param = continuation_parameter(problem, parameter)
    value = param.value(problem)
    np.testing.assert_array_equal(parameter_vector(param.problem_at(problem, value)), parameter_vector(problem))
    p, _ = param.vector(parameter_vector(problem), value)
    np.testing.assert_allclose(p, parameter_vector(problem), rtol=1e-15, atol=0)


def test_a_branch_leaving_human_ranges_is_said_where():
    """An outside trial continued a person to a height of 2.6 m and was told nothing: the
    leg (0.53 of the height, Winter 2009) passes 1.3 m, HUMAN_RANGES' tallest, at 2.4528 m."""
    from gaitopt.cli.branches import human_range_left
    from gaitopt.continuation.branch import Branch, BranchPoint

    def branch(heights):
        return Branch("person.height", 2, points=[BranchPoint(h, None, 0.0, {}) for h in heights])

    assert TALL.implausible == ()
    assert human_range_left(TALL, "person.height", branch([1.8, 2.0, 2.4])) is None
    words = human_range_left(TALL, "person.height", branch([1.8, 2.2, 2.45, 2.46, 2.6]))
    assert words.startswith("the branch leaves human ranges from its point at person.height = 2.46: leg length 1.3")
    assert "(human: 0.5-1.3 m)" in words
    assert human_range_left(load("goswami"), "slope_deg", branch([3.0, 9.0])) is None   # no [person]
