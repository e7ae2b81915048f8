"""Stride gaits of two different legs, their asymmetry, the symmetry solve and its loci (thesis Ch. 4)."""

import json

import casadi as ca
import numpy as np
import pytest
from persons import trial_amputee

from gaitopt import cli
from gaitopt.amputee.asymmetry import Objective, SymmetryTarget, asymmetry
from gaitopt.amputee.loci import symmetry_locus
from gaitopt.amputee.stability import jury_margins
from gaitopt.amputee.symmetrize import SymmetrySettings, both_symmetries, symmetrize
from gaitopt.continuation.branch import ContinuationSettings
from gaitopt.hybrid.simulation import simulate
from gaitopt.model.problem import from_dict, load
from gaitopt.periodic.guesses import guess_from_steps
from gaitopt.periodic.orbit import solve, solve_from_guess
from gaitopt.periodic.settings import OrbitSettings

MID = "problems/amputee_mid.toml"


@pytest.fixture(scope="module")
def mid():
    return load(MID, {"legs.prosthetic.foot.forefoot_arc": 0.17})


@pytest.fixture(scope="module")
def mid_stride(mid):
    gait = solve(mid, OrbitSettings(period=2))
    assert gait.converged, gait.reason
    return gait


def _identical(first_stance):
    foot = {"kind": "parabola", "gain": 1.5, "hindfoot_arc": 0.03, "forefoot_arc": 0.14}
    # Slope 1 deg: the period-one gait is stable there (at 2 deg it has period-doubled).
    leg = {"mass": 10.0, "length": 0.9, "com_from_ankle": 0.55, "foot": foot}
    return from_dict({"name": "identical", "slope_deg": 1.0, "hip_mass": 60.0, "first_stance": first_stance,
                      "legs": {"physiological": leg, "prosthetic": dict(leg)}})


def test_stride_of_identical_legs_is_the_period_one_gait_twice():
    problem = _identical("physiological")
    one = solve(problem)
    two = solve(problem, OrbitSettings(period=2))
    assert one.converged and two.converged and one.period == 1 and two.period == 2
    for step in two.steps:
        assert step.step_period == pytest.approx(one.steps[0].step_period, abs=1e-9)
        assert step.interleg_angle == pytest.approx(one.steps[0].interleg_angle, abs=1e-9)
    np.testing.assert_allclose(two.state0, one.state0, atol=1e-9)
    # The two-step return map is the one-step map applied twice: multipliers square.
    np.testing.assert_allclose(np.sort_complex(two.floquet_multipliers),
                               np.sort_complex(one.floquet_multipliers ** 2), atol=1e-7)
    swapped = solve(_identical("prosthetic"), OrbitSettings(period=2))
    np.testing.assert_allclose(swapped.state0, two.state0, atol=1e-9)


def test_swapping_the_first_stance_leg_gives_the_same_stride(mid, mid_stride):
    other = solve(mid.with_values({"first_stance": "prosthetic"}), OrbitSettings(period=2))
    assert other.converged
    a, b = asymmetry(mid_stride), asymmetry(other)
    for leg in a.legs:
        assert b.interleg_angle[leg] == pytest.approx(a.interleg_angle[leg], abs=1e-9)
        assert b.step_period[leg] == pytest.approx(a.step_period[leg], abs=1e-9)
        assert b.step_length[leg] == pytest.approx(a.step_length[leg], abs=1e-9)
    np.testing.assert_allclose(np.sort_complex(other.floquet_multipliers),
                               np.sort_complex(mid_stride.floquet_multipliers), atol=1e-7)


def test_interleg_angle_convention_is_the_strike_that_starts_the_stance(mid_stride):
    """Fig 4.6: alpha(leg) = theta_s - theta_ns at the start of that leg's step.  Angles are
    continuous through the impact, so it is read from the post-impact state independently."""
    a = asymmetry(mid_stride)
    for step in mid_stride.steps:
        start = step.state_start
        assert a.interleg_angle[step.stance_leg] == pytest.approx(abs(start[0] - start[1]), abs=1e-10)
    assert a.interleg_difference == pytest.approx(a.interleg_angle["physiological"]
                                                  - a.interleg_angle["prosthetic"])
    assert a.period_ratio == pytest.approx(a.step_period["prosthetic"] / a.step_period["physiological"])


@pytest.mark.parametrize("target", list(SymmetryTarget))
def test_symmetry_solve_holds_and_the_plain_solve_agrees(mid, mid_stride, target):
    result = symmetrize(mid, target, ("legs.prosthetic.foot.gain",), start=mid_stride)
    assert result.converged, result.reason
    assert abs(result.constraint) < 1e-9
    assert abs(result.asymmetry.difference(target)) < 1e-9
    gain = result.parameters["legs.prosthetic.foot.gain"]
    problem = mid.with_values({"legs.prosthetic.foot.gain": gain})
    settings = OrbitSettings(period=2)
    if result.gait.stable:
        plain = solve(problem, settings)  # the gait the walker falls into
    else:
        # Unstable (the inter-leg-symmetric gait here): the plain solve from a guess
        # simulated from the answer's first state, on a fresh shooting mesh.
        run = simulate(problem, result.gait.state0, 2, stance=result.gait.stance0)
        plain = solve_from_guess(problem, guess_from_steps(problem, run.steps, settings), settings)
    assert plain.converged
    # The same periodic orbit: start states agree to the solves' accuracy.
    np.testing.assert_allclose(plain.state0, result.gait.state0, atol=1e-8)
    np.testing.assert_allclose(np.sort_complex(plain.floquet_multipliers),
                               np.sort_complex(result.gait.floquet_multipliers), atol=1e-6)
    assert abs(asymmetry(plain).difference(target)) < 1e-8
    # Walkable: the answer's stride is the gait the walk from the default start settles
    # onto, as the plain solve at that gain judges it; an unstable stride never is.
    if result.gait.stable:
        assert result.walked is plain.walked is not None
    else:
        assert result.walked is False and result.gait.attractor is not None


def test_stability_margin_constraint_is_met_and_active(mid, mid_stride):
    vary = ("legs.prosthetic.foot.gain", "legs.prosthetic.foot.forefoot_arc")
    free = symmetrize(mid, SymmetryTarget.INTERLEG, vary, start=mid_stride)
    assert free.converged and free.gait.spectral_radius > 0.5  # so the constraint below binds
    bound = symmetrize(mid, SymmetryTarget.INTERLEG, vary, SymmetrySettings(stability_margin=0.5),
                       start=mid_stride)
    assert bound.converged, bound.reason
    assert bound.gait.spectral_radius == pytest.approx(0.5, abs=1e-6)


def test_jury_margins_agree_with_eigenvalues():
    """Random 4 x 4 matrices with an eigenvalue 0 (like a monodromy): all margins >= 0
    exactly when the other three eigenvalues lie in |lambda| <= r."""
    rng = np.random.default_rng(3)
    m = ca.SX.sym("m", 4, 4)
    r = ca.SX.sym("r")
    margins = ca.Function("j", [m, r], [jury_margins(m, r)])
    agree = 0
    for _ in range(300):
        v = rng.normal(size=(4, 4))
        d = np.diag(np.concatenate([[0.0], rng.uniform(-1.6, 1.6, 3)]))
        matrix = v @ d @ np.linalg.inv(v)
        radius = 1.0
        inside = np.max(np.abs(np.linalg.eigvals(matrix))) <= radius
        ok = bool(np.all(np.array(margins(matrix, radius)) >= -1e-12))
        agree += ok == inside
    assert agree == 300


def test_both_symmetries_cannot_hold_with_gain_and_forefoot_arc(mid, mid_stride):
    """The thesis' finding (Section 4.4.2): no (gain, forefoot arc) gives both symmetries;
    with the prosthesis' mass as the second parameter they can hold together."""
    shape = both_symmetries(mid, start=mid_stride)
    assert not shape.converged and shape.closest
    assert abs(shape.asymmetry.interleg_difference) < 1e-9
    assert abs(shape.asymmetry.period_difference) > 0.01
    mass = both_symmetries(mid, ("legs.prosthetic.foot.gain", "legs.prosthetic.prosthesis_mass"), start=mid_stride)
    assert mass.converged, mass.reason
    assert abs(mass.asymmetry.interleg_difference) < 1e-9 and abs(mass.asymmetry.period_difference) < 1e-9


def test_a_stalled_nlp_is_restarted_next_to_the_sign_change():
    """The large person with physiological gain 2.5 (thesis Fig 4.7): from the nominal
    prosthetic gain 1.5 Ipopt stalls on admissibility constraints chosen from a gait far
    from the answer, and reports infeasibility. Plain stride solves at gains 2.0 and 2.5
    bracket the period symmetry (the asymmetry changes sign); the restart from the scan
    finds the symmetric gait inside that bracket, verified by simulation."""
    from gaitopt.studies.chapter4 import person_problem

    problem = person_problem("large", 2.5).with_values({"legs.prosthetic.foot.forefoot_arc": 0.17})
    signs = [np.sign(asymmetry(solve(problem.with_values({"legs.prosthetic.foot.gain": g}),
                                     OrbitSettings(period=2))).period_difference) for g in (2.0, 2.5)]
    assert signs[0] != signs[1]
    result = symmetrize(problem, SymmetryTarget.PERIOD)
    assert result.converged, result.reason
    assert 2.0 < result.parameters["legs.prosthetic.foot.gain"] < 2.5
    assert abs(result.asymmetry.period_difference) < 1e-10 and result.gait.verification_error < 1e-8


@pytest.mark.parametrize("arc", [0.198, 0.20, 0.21])
def test_a_symmetric_gait_on_another_phase_plan_is_found(arc):
    """An outside check's case: the mid person's period-symmetric stride at forefoot arcs
    of 0.196-0.215 m has its prosthetic step strike on the parabola, 0.1958 m ahead, before
    the toe phase (its own model: gain 0.88927, periodic to 2.4e-11).  The start stride has
    the toe phase, and Ipopt squeezed it to no duration and stopped infeasible; the NLP is
    solved again on the plan without it.  Past the toe's start (arc 0.22 and more) it is
    the same stride, which gaitopt found before."""
    problem = load(MID).with_values({"legs.prosthetic.foot.forefoot_arc": arc})
    result = symmetrize(problem, SymmetryTarget.PERIOD)
    assert result.converged, result.reason
    assert result.parameters["legs.prosthetic.foot.gain"] == pytest.approx(0.88927, abs=1e-5)
    assert abs(result.asymmetry.period_difference) < 1e-10 and result.gait.verification_error < 1e-8
    prosthetic = [step for step in result.gait.plan if step.stance == 1][0]
    assert [phase.kind.value for phase in prosthetic.phases] == ["pivot", "parabola"]
    wider = symmetrize(load(MID).with_values({"legs.prosthetic.foot.forefoot_arc": 0.25}), SymmetryTarget.PERIOD)
    assert wider.parameters["legs.prosthetic.foot.gain"] == pytest.approx(
        result.parameters["legs.prosthetic.foot.gain"], abs=1e-8)


def test_locus_point_matches_a_one_parameter_solve(mid, mid_stride):
    first = symmetrize(mid, SymmetryTarget.PERIOD, ("legs.prosthetic.foot.gain",), start=mid_stride)
    locus = symmetry_locus(mid, SymmetryTarget.PERIOD, stop=0.2, both_ways=False, start_result=first,
                           settings=ContinuationSettings(step=0.05, max_step=0.1, max_points=4, switch_branches=False))
    point = locus.branches[0].points[-1]
    arc = point.parameter
    assert arc > 0.171
    gain = point.gait.problem.legs[1].foot.gain
    again = symmetrize(mid.with_values({"legs.prosthetic.foot.forefoot_arc": arc}), SymmetryTarget.PERIOD)
    assert again.converged
    assert again.parameters["legs.prosthetic.foot.gain"] == pytest.approx(gain, abs=1e-8)


def test_symmetrize_command(capsys):
    code = cli.main(["symmetrize", MID, "--target", "period", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["converged"]
    for key in ("parameters", "steps", "stable", "floquet_multipliers", "interleg_asymmetry",
                "period_asymmetry"):
        assert key in out
    assert set(out["parameters"]) == {"legs.prosthetic.foot.gain"}
    assert [s["stance_leg"] for s in out["steps"]] == ["physiological", "prosthetic"]
    assert abs(out["period_asymmetry"]) < 1e-9


@pytest.mark.parametrize("args, fragment", [
    (["--vary", "legs.prosthetic.foot.toe"], "has keys gain"),
    (["--vary", "legs.physiological.prosthesis_mass"], "for the prosthetic leg of a [person] problem"),
    (["--vary", "legs.prosthetic.mass"], "did you mean 'legs.prosthetic.prosthesis_mass'?"),
    # one key namespace: the short form is refused, naming the full key
    (["--vary", "prosthetic.foot.gain"], "not a full problem key (did you mean 'legs.prosthetic.foot.gain'?)"),
    (["--vary", "left.foot.gain"], "name a leg's key as the problem file does, 'legs.physiological.<key>'"),
    (["--vary", "legs.left.foot.gain"], "no leg 'left'; legs are physiological, prosthetic"),
    (["--bounds", "legs.prosthetic.foot.gain=3"], "LOW:HIGH"),
    # new users' trials: NaN was "LOW must be below HIGH", a key bounded twice kept the last
    (["--bounds", "legs.prosthetic.foot.gain=1:nan"], "LOW and HIGH must be numbers"),
    (["--bounds", "legs.prosthetic.foot.gain=1_0:20"], "LOW:HIGH (SI units)"),
    (["--bounds", "legs.prosthetic.foot.gain=0.5:4", "--bounds", "legs.prosthetic.foot.gain=1:2"],
     "legs.prosthetic.foot.gain is bounded twice"),
    (["--stability-margin", "1.5"], "argument --stability-margin: 1.5 must be < 1"),
])
def test_symmetrize_bad_input(capsys, args, fragment):
    code = cli.main(["symmetrize", MID, "--target", "interleg"] + args)
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and "Traceback" not in err


def test_an_answer_ipopt_calls_infeasible_but_verification_accepts_is_an_answer():
    """A person of the tutorial's population: Ipopt reports the symmetry NLP infeasible
    (its swing-clearance constraints come from the start gait), yet its answer is
    symmetric and passes the independent verification, which decides admissibility.
    The plain solve at that gain agrees."""
    from gaitopt.batch.sweep_files import load_sweep
    from gaitopt.model.shipped import problem as shipped

    point = load_sweep(shipped("sweeps/tutorial")).points[7]
    person = from_dict(point.raw, source="tutorial point 7")
    result = symmetrize(person, SymmetryTarget.INTERLEG)
    assert result.converged and result.optimal
    assert "Infeasible_Problem_Detected" in result.status and "meets every constraint on verification" in result.status
    gain = result.parameters["legs.prosthetic.foot.gain"]
    plain = solve(person.with_values({"legs.prosthetic.foot.gain": gain}), OrbitSettings(period=2, attractor=None))
    assert abs(asymmetry(plain).interleg_difference) < 1e-9
    np.testing.assert_allclose(plain.state0, result.gait.state0, atol=1e-9)


def test_an_acceptable_level_with_parameters_free_is_not_called_optimal():
    """A new user's amputee from height and mass, period symmetry with the gain and the
    forefoot arc free and the stability margin as the objective: Ipopt stops at its
    acceptable level on a stride of spectral radius 1.46 (stable period-symmetric strides
    exist: with the gain alone, 0.27).  It was reported optimal; the same status with a
    stability margin was not.  Not certified optimal, and the command says so."""
    person = trial_amputee()
    result = symmetrize(person, SymmetryTarget.PERIOD, vary=("legs.prosthetic.foot.gain",
                                                             "legs.prosthetic.foot.forefoot_arc"),
                        settings=SymmetrySettings(objective=Objective.STABILITY, attractor=None))
    assert result.converged and result.status == "Solved_To_Acceptable_Level"
    assert not result.optimal and abs(result.asymmetry.period_difference) < 1e-9


@pytest.mark.parametrize("arguments, fragment", [
    ({"target": "periodd"}, "target 'periodd' is not one of 'interleg', 'period'"),
    ({"target": "period", "vary": ()}, "vary names no parameter"),
    ({"target": "period", "start": "goswami"}, "start is a gait of another walker"),
])
def test_symmetrize_arguments_are_checked_before_any_work(arguments, fragment, goswami_gait):
    from gaitopt.periodic.settings import GaitError

    if arguments.get("start") == "goswami":
        arguments = {**arguments, "start": goswami_gait}
    target = arguments.pop("target")
    with pytest.raises(GaitError, match=fragment):
        symmetrize(load("amputee_mid"), target, **arguments)


def test_a_target_and_one_key_may_be_given_as_words():
    """symmetrize(problem, "period", "legs.prosthetic.foot.gain") is the call with the enum and a tuple."""
    mid = load("amputee_mid")
    words = symmetrize(mid, "period", "legs.prosthetic.foot.gain")
    typed = symmetrize(mid, SymmetryTarget.PERIOD, ("legs.prosthetic.foot.gain",))
    assert words.converged and words.parameters == typed.parameters


def test_the_closest_gait_of_a_failed_symmetry_solve_is_a_verified_gait():
    """A new user's trial (a 1.80 m, 90 kg person with a 2 kg prosthesis): the symmetry NLP
    ends infeasible, and the "closest found" was the least-squares NLP's last iterate, whose
    shooting equations were not solved (the simulation missed it by 0.98): asymmetry
    -0.105 s at gain 3.375, where the problem's own foot walks at -0.057 s and the gait at
    gain 3.375 at -0.373 s.  The closest reported is a verified gait, no more asymmetric
    than the start.  (Without bounds, the symmetric stride at gain 0.8476 is found since the
    NLP is solved again on the plan without the prosthetic toe phase that Ipopt squeezed to
    nothing: it strikes before the toe; strongly unstable, spectral radius 295.  The bounds
    1-4 leave it out.)"""
    foot = {"kind": "parabola", "gain": 1.5, "hindfoot_arc": 0.03}
    problem = from_dict({"name": "amputee 1.80 m 90 kg", "slope_deg": 2.0, "first_stance": "physiological",
                         "person": {"height": 1.8, "mass": 90.0},
                         "legs": {"physiological": {"foot": {**foot, "forefoot_arc": 0.14}},
                                  "prosthetic": {"prosthesis_mass": 2.0, "foot": {**foot, "forefoot_arc": 0.17}}}})
    found = symmetrize(problem, SymmetryTarget.PERIOD)
    assert found.converged and found.parameters["legs.prosthetic.foot.gain"] == pytest.approx(0.84756, abs=1e-4)
    assert abs(found.asymmetry.period_difference) < 1e-10 and found.gait.verification_error < 1e-8
    result = symmetrize(problem, SymmetryTarget.PERIOD, bounds={"legs.prosthetic.foot.gain": (1.0, 4.0)})
    assert not result.converged and result.closest
    assert result.gait.converged and result.gait.verification_error < 1e-8
    start = solve(problem, OrbitSettings(period=2))
    assert abs(result.asymmetry.period_difference) <= abs(asymmetry(start).period_difference) + 1e-12
    assert f"step-period asymmetry {result.asymmetry.period_difference:+.3e} s" in result.reason
    assert result.constraint == pytest.approx(result.asymmetry.period_difference, abs=1e-9)


def test_bounds_that_leave_out_the_problems_foot_are_searched_from_within(mid):
    """New users' trials: `--bounds` that leave out the problem's own foot reported that foot
    (gain 1.5, outside 3.0-3.2) as the closest gait, and found no inter-leg-symmetric gait in
    0.3-0.48 where one lies at gain 0.397 (found from gain 0.45 without bounds): the search
    starts at the problem's foot clipped into the bounds."""
    key = "legs.prosthetic.foot.gain"
    inside = symmetrize(mid, SymmetryTarget.INTERLEG, bounds={key: (0.3, 0.48)})
    free = symmetrize(mid.with_values({key: 0.45}), SymmetryTarget.INTERLEG)
    assert inside.converged and free.converged
    assert 0.3 <= inside.parameters[key] <= 0.48
    assert inside.parameters[key] == pytest.approx(free.parameters[key], abs=1e-8)
    closest = symmetrize(mid, SymmetryTarget.PERIOD, bounds={key: (3.0, 3.2)})
    assert not closest.converged and closest.closest and closest.gait.converged
    assert 3.0 - 1e-9 <= closest.parameters[key] <= 3.2 + 1e-9   # (Ipopt relaxes its bounds by 1e-8 relative)
    assert "found from the problem's foot clipped into the bounds (Ipopt:" in closest.reason
    # With Ipopt stopped at once, the closest is the clipped foot, named so and at its bound.
    start = symmetrize(mid, SymmetryTarget.PERIOD, bounds={key: (3.0, 3.2)}, settings=SymmetrySettings(max_iter=0))
    assert start.parameters[key] == 3.0 and start.at_bounds == (key,)
    assert "(the problem's foot clipped into the bounds)" in start.reason


def test_a_foot_that_is_already_symmetric_is_the_answer():
    """A new user's amputee whose prosthesis is the calf and foot it replaces (4.27 kg at their
    common centre of mass): the legs differ only in the last bit of their inertia, the stride
    is period-symmetric to 4e-13 s, and Ipopt, started there, stopped as
    Infeasible_Problem_Detected; symmetrize said no period-symmetric gait was found and gave
    its own start as the closest.  The problem's own foot meets the target: it is the answer,
    optimal for the nominal objective (no change), for either symmetry."""
    raw = {"name": "prosthesis = calf + foot", "slope_deg": 2.0,
           "person": {"height": 1.75, "mass": 70.0},
           "legs": {"physiological": {"foot": {"kind": "parabola", "gain": 1.5, "hindfoot_arc": 0.03,
                                               "forefoot_arc": 0.14}},
                    "prosthetic": {"prosthesis_mass": 4.27, "prosthesis_com_height": 0.24620959426229505,
                                   "foot": {"kind": "parabola", "gain": 1.5, "hindfoot_arc": 0.03,
                                            "forefoot_arc": 0.14}}}}
    problem = from_dict(raw)
    assert not problem.identical_legs   # the two routes to the inertia differ in their last bit
    for target in (SymmetryTarget.PERIOD, SymmetryTarget.INTERLEG):
        result = symmetrize(problem, target, settings=SymmetrySettings(attractor=None))
        assert result.converged and result.optimal and not result.closest, result.reason
        assert result.parameters == {"legs.prosthetic.foot.gain": 1.5}
        assert abs(result.asymmetry.difference(target)) < 1e-10
        assert "the problem's own foot" in result.status
