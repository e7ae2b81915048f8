"""The thesis' Chapter 4 studies (gaitopt.studies.chapter4): the lumped walker and gamma, the hip's
path on a roll-over shape (Fig 4.3), the stride against gamma (Fig 4.6) and the 4-step
walking of identical shapes."""

import copy

import numpy as np
import pytest

from gaitopt.continuation.branch import SpecialKind
from gaitopt.model.problem import from_dict
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.shooting import parameter_vector
from gaitopt.prosthesis.rollover_fit import fit_circle
from gaitopt.studies import chapter4


def test_lumped_walker_and_gamma_agree_with_the_person():
    """The lumped copy used to set gamma is the same walker: same parameter vector and the
    gamma that `describe` derives from the anthropometry (Table 4.1)."""
    problem = chapter4.person_problem("mid")
    lumped = chapter4.lumped(problem)
    np.testing.assert_allclose(parameter_vector(lumped), parameter_vector(problem), rtol=0, atol=1e-15)
    assert chapter4.length_ratio(lumped) == pytest.approx(problem.person.leg_length_ratio, abs=1e-12)
    moved = chapter4._at_gamma(lumped, 0.87)
    assert chapter4.length_ratio(moved) == pytest.approx(0.87, abs=1e-12)
    rows = [{"gamma": 0.80, "d": 0.2}, {"gamma": 0.82, "d": -0.2}]
    assert chapter4.crossing(rows, "d") == pytest.approx(0.81)
    # Not across a gap between branches.
    assert chapter4.crossing([rows[0], {"gamma": 0.9, "d": -0.2}], "d") is None


def test_hip_on_an_arc_foot_is_the_rolling_disk_trochoid():
    """A circular foot of radius R centred R above the ankle: the hip, L - R from the
    centre, traces x = R theta + (L - R) sin theta, y = R + (L - R) cos theta relative to
    the contact at theta = 0 (exact kinematics of rolling without slip)."""
    raw = copy.deepcopy(chapter4.gard_childress_problem().raw)
    radius = 0.3
    for leg in raw["legs"].values():
        leg["foot"] = {"kind": "arc", "radius": radius, "hindfoot_arc": 0.1, "forefoot_arc": 0.1}
    problem = from_dict(raw, source="arc feet")
    path = chapter4.rolling_path(problem, samples=41)
    length, theta = problem.legs[0].length, path["theta"]
    assert theta[0] == pytest.approx(-0.1 / radius) and theta[-1] == pytest.approx(0.1 / radius)
    np.testing.assert_allclose(path["hip_x"], radius * theta + (length - radius) * np.sin(theta), atol=1e-13)
    np.testing.assert_allclose(path["hip_y"], radius + (length - radius) * np.cos(theta), atol=1e-13)


def test_hip_path_on_the_parabola_osculates_the_virtual_leg_circle():
    """Fig 4.3a: the circle fitted to the hip's path over +-h of the vertex tends to the
    analytic radius of curvature L^2 / (L - r / 2) (`vertex_path_radius`); the path is
    symmetric about the vertex, so the fit's error is O(h^2): halving h quarters it."""
    problem = chapter4.gard_childress_problem()
    exact = chapter4.vertex_path_radius(problem.legs[0].length, 0.77)
    errors = []
    for h in (0.04, 0.02, 0.01):
        path = chapter4.rolling_path(problem, half_range=h)
        errors.append(abs(fit_circle(path["hip_x"], path["hip_y"])["radius"] - exact))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(rates - 2) < 0.1), rates
    # Over the whole roll (about +-0.28 rad) the path stays within 0.1 mm of one circle,
    # the circular trajectory of Gard and Childress, and the circle's centre is below the floor.
    whole = chapter4.rolling_path(problem)
    fit = fit_circle(whole["hip_x"], whole["hip_y"])
    assert fit["max"] < 1e-4 and fit["centre_y"] < 0
    assert fit["radius"] == pytest.approx(exact, rel=0.02)


def test_step_paths_start_at_the_gait_and_weight_the_masses():
    """Fig 4.3b's paths: the first sample is the gait's post-impact pose, and the centre of
    mass is the mass-weighted mean of hip, stance and swing masses at every sample."""
    problem = chapter4.person_problem("mid")
    gait = solve(problem, chapter4.STRIDE)
    rows = chapter4.step_paths(gait)
    stance = problem.legs[gait.stance0]
    swing = problem.legs[1 - gait.stance0]
    total = problem.hip_mass + stance.mass + swing.mass
    for key in ("x", "y"):
        mean = np.array([(problem.hip_mass * r[f"hip_{key}"] + stance.mass * r[f"stance_com_{key}"]
                          + swing.mass * r[f"swing_com_{key}"]) / total for r in rows])
        np.testing.assert_allclose([r[f"com_{key}"] for r in rows], mean, atol=1e-14)
    theta = gait.state0[0]
    # Contact at the origin at the start: the hip is L along the leg from the ankle.
    assert rows[0]["hip_y"] > 0 and rows[0]["time"] == 0.0
    assert rows[-1]["time"] == pytest.approx(gait.steps[0].step_period, abs=1e-9)
    assert np.sign(rows[0]["hip_x"]) == np.sign(np.sin(theta))


def test_identical_shapes_stride_period_doubles_into_four_step_walking():
    """Section 4.4.2: with identical shapes the large person walks with period 4.  From the
    stride at 1.5 deg, continuation in slope finds a period doubling below 2 deg and the
    K = 4 branch; at 2 deg that gait is stable, its steps 2 apart differ, and an
    independent event-resolved simulation from the default start settles into period 4."""
    branch = chapter4.period_doubling_study("large", 1.5, 2.05)
    doublings = [s for s in branch.special if s.kind is SpecialKind.PERIOD_DOUBLING]
    assert doublings and 1.5 < doublings[0].parameter < 2.0
    four = [child for child in branch.children if child.period == 4]
    assert four, branch.summary()
    near = min(four[0].points, key=lambda point: abs(point.parameter - 2.0))
    assert abs(near.parameter - 2.0) < 0.02 and near.gait.stable
    states = [np.array(step.state_start) for step in near.gait.steps]
    assert np.max(np.abs(states[0] - states[2])) > 1e-3
    stride = [p for p in branch.points if abs(p.parameter - 2.0) < 0.05]
    assert stride and not any(p.gait.stable for p in stride)
    assert chapter4.settled_period(chapter4.person_problem("large")) == 4


def test_gamma_sweep_points_are_the_direct_solves_at_their_gamma():
    """Fig 4.6 by continuation in the prosthetic centre of mass: a point's gamma (mapped
    back from com_from_ankle) and its stride agree with a direct solve at that gamma."""
    problem = chapter4.person_problem("mid")
    rows = chapter4.gamma_sweep(problem, "identical", low=0.70, high=0.74)
    gammas = [row["gamma"] for row in rows]
    # The range ends are located to ContinuationSettings.locate_tol = 1e-8 in com_from_ankle, i.e. about
    # 1e-8 / b_physiological (b about 0.4 m) in gamma.
    assert min(gammas) == pytest.approx(0.70, abs=5e-8) and max(gammas) == pytest.approx(0.74, abs=5e-8)
    row = min(rows, key=lambda r: abs(r["gamma"] - 0.715))
    gait = solve(chapter4._at_gamma(chapter4.lumped(problem), row["gamma"]), chapter4.STRIDE)
    direct = chapter4.gait_row(gait)
    for key in ("interleg_angle_physiological", "interleg_angle_prosthetic", "step_period_prosthetic"):
        assert direct[key] == pytest.approx(row[key], abs=1e-8)
