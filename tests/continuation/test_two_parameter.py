"""Curves of special points in two parameters (gaitopt.continuation.two_parameter).

The curves are checked against special points located independently: one-parameter
continuations at fixed values of the second parameter, whose period doublings and
folds are located by their own test functions (regula falsi on the arclength, to
1e-8), must lie on the curve to 1e-6.  The bordered test function and its derivative
are checked on matrices where the answer is known (Hypothesis)."""

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitopt.cli.app import main
from gaitopt.continuation.bordered import (
    Borders,
    Condition,
    bordered_solve,
    closure_shift,
)
from gaitopt.continuation.branch import ContinuationSettings, SpecialAction, SpecialKind
from gaitopt.continuation.curve_result import SpecialCurve
from gaitopt.continuation.gaits import continue_gait
from gaitopt.continuation.parameter_pair import ParameterPair
from gaitopt.continuation.saved import load_result
from gaitopt.continuation.two_parameter import (
    codim2_tests,
    continue_special_point,
    special_point_at,
)
from gaitopt.model.keys import ProblemError
from gaitopt.model.problem import load
from gaitopt.periodic.settings import GaitError, OrbitSettings
from gaitopt.periodic.shooting import parameter_vector

PERIOD_1 = OrbitSettings(period=1, attractor=None)


@pytest.fixture(scope="module")
def pd_curve(goswami):
    """The Goswami walker's period doubling, located in the slope at mass ratio 2 and
    followed to mass ratio 1.5."""
    return continue_special_point(goswami, "period-doubling", ("slope_deg", "mass_ratio"), 4.3, 1.5,
                                  orbit=PERIOD_1)


def located_in(problem, key: str, value: float, kind: SpecialKind, half_width: float) -> float:
    """The special point of `kind` that a one-parameter continuation in `key` finds
    between value - half_width and value + half_width."""
    low, high = value - half_width, value + half_width
    branch = continue_gait(problem, key, low, high, ContinuationSettings(switch_branches=False), PERIOD_1)
    found = [s.parameter for s in branch.special if s.kind is kind]
    assert len(found) == 1, [s.label for s in branch.special]
    return found[0]


def test_the_period_doubling_curve_passes_through_independently_located_points(goswami, pd_curve):
    assert pd_curve.end.value == "range covered"
    assert pd_curve.points[0].parameter == 2.0 and pd_curve.points[-1].parameter == pytest.approx(1.5, abs=1e-8)
    pair = ParameterPair.of(goswami, "slope_deg", "mass_ratio")
    for point in (pd_curve.points[0], pd_curve.points[len(pd_curve.points) // 2], pd_curve.points[-1]):
        problem = pair.problem_at(point.first, point.parameter)
        slope = located_in(problem, "slope_deg", point.first, SpecialKind.PERIOD_DOUBLING, 0.05)
        assert abs(slope - point.first) < 1e-6


def test_every_point_of_the_curve_has_its_multiplier_at_minus_one_and_a_verified_gait(pd_curve):
    for point in pd_curve.points:
        mu = point.gait.floquet_multipliers
        assert point.gait.converged, point.gait.reason
        assert np.min(np.abs(mu + 1)) < 1e-7
        assert point.angle == pytest.approx(np.pi)
    # The slope of the period doubling rises as the hip grows lighter (Goswami et al. 1998, Fig. 9).
    slopes = [p.first for p in pd_curve.points]
    assert np.all(np.diff(slopes) > 0)
    # Its gait is stable but for the multiplier at -1 (the others about -0.3 and 0.1, as an
    # outside check's own model found), though `stable` reads that one's rounding: an
    # outside check found it False at 15 of 60 rows of results/regions.
    assert all(p.stable_beside_critical for p in pd_curve.points)
    rows = pd_curve.to_rows()
    assert all(row["stable_beside_critical"] for row in rows) and "stable" not in rows[0]


def test_stable_beside_critical_leaves_out_the_critical_multipliers_only():
    """A point whose critical multipliers (at +-angle on the unit circle) are left out of its
    stability, and no other: a pair at +-1 rad, a real -1 and a multiplier 1.02 outside."""
    from types import SimpleNamespace

    from gaitopt.continuation.curve_result import CurvePoint

    def point(multipliers, angle):
        gait = SimpleNamespace(floquet_multipliers=np.array(multipliers, dtype=complex), converged=True)
        return CurvePoint(1.0, gait, 0.0, {}, [], first=2.0, angle=angle)

    pair = [np.exp(1j * (1 + 1e-13)), np.exp(-1j)]
    assert point(pair + [0.5], 1.0).stable_beside_critical
    assert not point(pair + [1.02], 1.0).stable_beside_critical
    assert point([-1 - 1e-13, 0.3, 0.1], np.pi).stable_beside_critical
    assert not point([-1 + 1e-13, -1.02, 0.1], np.pi).stable_beside_critical
    assert not point([1 + 1e-13, 0.9999999, 1.5], 0.0).stable_beside_critical


def test_the_curve_reloads_and_its_json_has_the_documented_keys(pd_curve, tmp_path):
    path = pd_curve.save(tmp_path / "pd.json")
    data = json.loads(path.read_text())
    assert data["kind"] == "period-doubling" and data["params"] == ["slope_deg", "mass_ratio"]
    first = data["points"][0]
    assert {"slope_deg", "mass_ratio", "multipliers", "state0"} <= set(first)
    again = load_result(path)
    assert isinstance(again, SpecialCurve) and again.condition is Condition.PERIOD_DOUBLING
    assert np.array_equal(again.values(), pd_curve.values())
    assert [s.tag for s in again.special] == [s.tag for s in pd_curve.special]
    assert again.points[3].gait.problem.raw["hip_mass"] == pytest.approx(pd_curve.points[3].parameter * 5.0)
    # A point between the saved ones, from the reloaded curve (its gaits rebuilt) as from the computed one.
    here, there = special_point_at(pd_curve, 1.9, PERIOD_1), special_point_at(again, 1.9, PERIOD_1)
    assert there.first == pytest.approx(here.first, abs=1e-9) and there.gait.converged


def test_the_python_function_refuses_what_the_command_refuses(goswami):
    with pytest.raises(GaitError, match="not one of fold, period-doubling, neimark-sacker"):
        continue_special_point(goswami, "hopf", ("slope_deg", "mass_ratio"), 4.3, 1.5)
    with pytest.raises(GaitError, match="two keys"):
        continue_special_point(goswami, "fold", ("slope_deg", "mass_ratio", "gravity"), 4.3, 1.5)
    with pytest.raises(GaitError, match="empty"):
        continue_special_point(goswami, "fold", ("slope_deg", "mass_ratio"), 4.3, 2.0)
    with pytest.raises(ProblemError):
        continue_special_point(goswami, "fold", ("slope_deg", "mass_ratio"), 4.3, -1.0)


@pytest.mark.long
def test_a_fold_curve_passes_through_folds_located_in_one_parameter(tmp_path):
    """Roll-over feet r_f = r_h = 0.5 with a midfoot (the hindfoot-gain diagram of Chapter 3):
    the branch folds at r_h = 0.7886 on 2 deg; followed in the slope."""
    problem = load("rollover_gain08").with_foot({"kind": "rollover", "forefoot_gain": 0.5, "hindfoot_gain": 0.78,
                                                 "hindfoot_length": 0.08, "forefoot_length": 0.16,
                                                 "midfoot_length": 0.02, "midfoot_gain": 1.0})
    curve = continue_special_point(problem, Condition.FOLD, ("leg.foot.hindfoot_gain", "slope_deg"), 0.78, 2.3,
                                   orbit=PERIOD_1, max_step=0.1)
    assert curve.end.value == "range covered"
    pair = ParameterPair.of(problem, "leg.foot.hindfoot_gain", "slope_deg")
    for point in (curve.points[0], curve.points[-1]):
        # The fold in one parameter: the branch in r_h turns back there.
        at = pair.problem_at(point.first - 0.01, point.parameter)
        gain = located_in(at, "leg.foot.hindfoot_gain", point.first - 0.01, SpecialKind.FOLD, 0.01)
        assert abs(gain - point.first) < 1e-6
        assert np.min(np.abs(point.gait.floquet_multipliers - 1)) < 1e-6


def test_the_shifted_jacobian_is_singular_exactly_at_the_multipliers(goswami_gait):
    """A(mu) = J + (1 - mu) E: its null vector's first node is the eigenvector of the return map."""
    system, z = goswami_gait.system, goswami_gait.z
    jac = system.evaluate(z, parameter_vector(goswami_gait.problem))[1]
    monodromy = system.monodromy(z, parameter_vector(goswami_gait.problem))
    shift = closure_shift(system)
    for mu in goswami_gait.floquet_multipliers:
        matrix = jac + (1 - mu) * shift
        test = bordered_solve(matrix, Borders.of(matrix))
        assert abs(test.g) < 1e-9
        y = test.v[:4]
        assert np.allclose(monodromy @ y, mu * y, atol=1e-8 * np.linalg.norm(y))
    away = jac + 2.0 * shift    # mu = -1: not a multiplier of the stable Goswami gait
    assert abs(bordered_solve(away, Borders.of(away)).g) > 1e-3


@settings(max_examples=40, deadline=None)
@given(st.integers(2, 7), st.integers(0, 2**31 - 1), st.booleans())
def test_the_derivative_of_the_bordered_test_function_is_minus_w_dA_v(n, seed, complex_case):
    """g(t) of A0 + t A1 against central differences, A0 made singular, borders off the null vectors."""
    rng = np.random.default_rng(seed)
    a0 = rng.normal(size=(n, n)) + (1j * rng.normal(size=(n, n)) if complex_case else 0)
    u, s, vh = np.linalg.svd(a0)
    s[-1] = 0.0
    a0 = (u * s) @ vh
    a1 = rng.normal(size=(n, n))
    borders = Borders.of(a0 + 0.05 * rng.normal(size=(n, n)))
    test = bordered_solve(a0, borders)
    assert abs(test.g) < 1e-9 * max(1.0, np.linalg.norm(a0))
    h = 1e-6
    numeric = (bordered_solve(a0 + h * a1, borders).g - bordered_solve(a0 - h * a1, borders).g) / (2 * h)
    assert abs(-(test.w @ a1 @ test.v) - numeric) < 1e-5 * max(1.0, abs(numeric))


def test_codimension_two_tests_vanish_where_their_points_are():
    # A period doubling with another multiplier at +1 (fold-flip) and with a second at -1 (1:2).
    assert codim2_tests(Condition.PERIOD_DOUBLING, [-1.0, 1.0, 0.2], np.pi)["fold_flip"] == 0
    assert codim2_tests(Condition.PERIOD_DOUBLING, [-1.0, -1.0, 0.2], np.pi)["resonance_1_2"] == 0
    # A Neimark-Sacker pair at the 1:4 resonance, the third multiplier at -1 (flip-NS).
    tests = codim2_tests(Condition.NEIMARK_SACKER, [1j, -1j, -1.0], np.pi / 2)
    assert tests["resonance_1_4"] == 0 and tests["flip_neimark_sacker"] == 0
    # Generic points: none vanishes.
    tests = codim2_tests(Condition.FOLD, [1.0, 0.5, 0.1 + 0.2j], 0.0)
    assert all(abs(v) > 1e-3 for v in tests.values())


def test_the_parameter_pair_sets_both_values_as_the_problem_file_does(goswami):
    pair = ParameterPair.of(goswami, "slope_deg", "mass_ratio")
    p, dp1, dp2 = pair.vector(4.0, 1.5)
    assert np.array_equal(p, parameter_vector(pair.problem_at(4.0, 1.5)))
    h = 1e-6
    for dp, (a, b) in ((dp1, ((4.0 + h, 1.5), (4.0 - h, 1.5))), (dp2, ((4.0, 1.5 + h), (4.0, 1.5 - h)))):
        numeric = (pair.vector(*a)[0] - pair.vector(*b)[0]) / (2 * h)
        assert np.allclose(dp, numeric, atol=1e-8)


# ---------------------------------------------------------------------------
# The command

def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, err


@pytest.mark.parametrize("argv, words", [
    (["--params", "slope_deg,slope_deg", "--start", "slope_deg=4.3", "--to", "slope_deg=5"], "two different keys"),
    (["--params", "hip_mass,mass_ratio", "--start", "hip_mass=10", "--to", "mass_ratio=3"], "both set hip_mass"),
    (["--params", "slope_deg,mass_ratio", "--start", "mass_ratio=2", "--to", "mass_ratio=3"], "give slope_deg=V1"),
    (["--params", "slope_deg,mass_ratio", "--start", "slope_deg=4.3", "--to", "slope_deg=3"], "give mass_ratio=B"),
    (["--params", "slope_deg,mass_ratio", "--start", "slope_deg=4.3", "--to", "mass_ratio=2"], "range is empty"),
    (["--params", "slope_deg,mass_ratio", "--start", "slope_deg=4.3", "--to", "mass_ratio=-1"], "--to"),
    (["--params", "slope_deg,wobble", "--start", "slope_deg=4.3", "--to", "wobble=1"], "wobble"),
    (["--params", "slope_deg", "--start", "slope_deg=4.3", "--to", "mass_ratio=1"], "two keys"),
    (["--params", "slope_deg,mass_ratio", "--start", "slope_deg=abc", "--to", "mass_ratio=1"], "slope_deg"),
    (["--params", "slope_deg,mass_ratio", "--start", "slope_deg=4.3", "--to", "mass_ratio=1",
      "--csv", "/nonexistent/folder/c.csv"], "--csv"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, argv, words):
    code, _, err = run(capsys, "continue2", "goswami", "--kind", "period-doubling", *argv)
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1, err


def test_no_special_point_to_start_from_is_exit_1_naming_where_it_was_searched(capsys):
    """The Goswami walker's period-1 branch has no Neimark-Sacker point near 3 deg."""
    code, _, err = run(capsys, "continue2", "goswami", "--kind", "neimark-sacker", "--params",
                       "slope_deg,mass_ratio", "--start", "slope_deg=3", "--to", "mass_ratio=1.9", "--period", "1")
    assert code == 1 and len(err.strip().splitlines()) == 1, err
    assert "no Neimark-Sacker on the period-1 branch through slope_deg = 3 at mass_ratio = 2, followed in slope_deg from 1.5 " \
           "to 4.5: it reaches 1.5 (range covered) and 4.5 (range covered)" in err


def test_a_doubled_branch_ending_where_it_is_born_names_the_gait_it_doubles(capsys):
    """The period-2 gait at 4.45 deg, followed down in the mass ratio, meets the period-1 gait
    it doubles at 1.837 (that gait's period doubling: at mass_ratio 2 it lies at 4.3909 deg,
    results/regions) and up to 3 has no doubling of its own; the message said only 'period
    doubling' of where it ended (a new user's trial)."""
    code, _, err = run(capsys, "continue2", "goswami", "--kind", "period-doubling", "--params", "mass_ratio,slope_deg",
                       "--start", "mass_ratio=2,slope_deg=4.45", "--to", "slope_deg=4.6", "--period", "2")
    assert code == 1 and len(err.strip().splitlines()) == 1, err
    assert "it reaches 1.83728 (where it meets the period-1 gait it doubles: that gait's period doubling, followed " \
           "with period 1, --period 1) and 3 (range covered)" in err


def test_the_command_writes_the_curve(capsys, tmp_path):
    code, out, _ = run(capsys, "continue2", "goswami", "--kind", "period-doubling", "--params", "slope_deg,mass_ratio",
                       "--start", "slope_deg=4.35,mass_ratio=2", "--to", "mass_ratio=1.9", "--period", "1",
                       "--csv", str(tmp_path / "c.csv"), "--plot", str(tmp_path / "c.png"))
    assert code == 0 and "period-doubling curve of the period-1 gait" in out
    assert (tmp_path / "c.png").stat().st_size > 0
    header = (tmp_path / "c.csv").read_text().splitlines()[0].split(",")
    assert {"slope_deg", "mass_ratio", "angle", "multiplier_1_re"} <= set(header)
    code, out, _ = run(capsys, "continue2", "goswami", "--kind", "period-doubling", "--params", "slope_deg,mass_ratio",
                       "--start", "slope_deg=4.35", "--to", "mass_ratio=1.95", "--period", "1", "--json")
    data = json.loads(out)
    assert code == 0 and data["kind"] == "period-doubling" and data["end"] == "range covered"
    assert data["points"][0]["slope_deg"] == pytest.approx(4.3908982, abs=1e-6)


@pytest.mark.parametrize("condition", list(Condition))
def test_the_augmented_jacobian_is_the_derivative_of_the_augmented_residual(goswami_gait, condition):
    """Exact second derivatives of the shooting residual (and, for a Neimark-Sacker curve,
    of the angle): the Jacobian at any point against central differences."""
    from gaitopt.continuation.two_parameter import starting_curve

    pair = ParameterPair.of(goswami_gait.problem, "slope_deg", "mass_ratio")
    curve, w = starting_curve(pair, condition, goswami_gait, (3.0, 2.0), PERIOD_1)
    _, jac = curve.terms(w)
    h = 1e-6
    numeric = np.column_stack([(curve.terms(w + h * e)[0] - curve.terms(w - h * e)[0]) / (2 * h)
                               for e in np.eye(len(w))])
    assert np.max(np.abs(jac - numeric)) < 1e-6 * max(1.0, np.max(np.abs(jac)))


# A Neimark-Sacker point in the model family (found by the search of docs/theory/two-parameter.md):
# identical legs on circular-arc feet with a light hip, 2 deg; mass ratio 0.1132.
NS_WALKER = {"name": "arc feet, light hip", "gravity": 9.81, "slope_deg": 2.0, "hip_mass": 0.55,
             "leg": {"mass": 5.0, "length": 1.0, "com_from_ankle": 0.572,
                     "foot": {"kind": "arc", "radius": 0.37, "hindfoot_arc": 0.0384, "forefoot_arc": 0.0287}}}


@pytest.fixture(scope="module")
def ns_walker():
    from gaitopt.model.problem import from_dict

    return from_dict(NS_WALKER, source="<test>")


@pytest.mark.long
def test_a_neimark_sacker_point_is_detected_and_followed_in_the_slope(ns_walker):
    branch = continue_gait(ns_walker, "mass_ratio", 0.3, 0.05, ContinuationSettings(switch_branches=False), PERIOD_1)
    found = [s for s in branch.special if s.kind is SpecialKind.NEIMARK_SACKER]
    assert len(found) == 1 and found[0].parameter == pytest.approx(0.113176, abs=1e-6)
    mu = found[0].point.gait.floquet_multipliers
    assert np.min(np.abs(np.abs(mu[np.abs(mu.imag) > 1e-6]) - 1)) < 1e-7
    curve = continue_special_point(ns_walker, "neimark-sacker", ("mass_ratio", "slope_deg"), 0.12, 1.8,
                                   orbit=PERIOD_1)
    assert curve.end.value == "range covered"
    assert curve.points[0].first == pytest.approx(found[0].parameter, abs=1e-7)
    pair = ParameterPair.of(ns_walker, "mass_ratio", "slope_deg")
    for point in (curve.points[len(curve.points) // 2], curve.points[-1]):
        critical = point.gait.floquet_multipliers[np.argmin(np.abs(point.gait.floquet_multipliers
                                                                   - np.exp(1j * point.angle)))]
        assert abs(critical - np.exp(1j * point.angle)) < 1e-7
        at = pair.problem_at(point.first, point.parameter)
        ratio = located_in(at, "mass_ratio", point.first, SpecialKind.NEIMARK_SACKER, 0.02)
        assert abs(ratio - point.first) < 1e-6


@pytest.mark.long
def test_a_neimark_sacker_curve_ends_in_a_one_to_one_resonance():
    """Unequal point-foot legs with a light hip (the second point of the search): the 2-step
    gait's Neimark-Sacker point followed in the hip mass ends where its pair meets at +1,
    located on the fold curve (docs/theory/two-parameter.md): a double multiplier +1."""
    from gaitopt.model.problem import from_dict

    legs = {"left": {"mass": 5.0, "length": 1.0, "com_from_ankle": 0.6713, "foot": {"kind": "point"}},
            "right": {"mass": 7.0, "length": 1.0, "com_from_ankle": 0.5786, "foot": {"kind": "point"}}}
    problem = from_dict({"name": "unequal legs, light hip", "slope_deg": 0.512, "hip_mass": 1.804, "legs": legs},
                        source="<test>")
    curve = continue_special_point(problem, "neimark-sacker", ("legs.right.mass", "hip_mass"), 7.58, 4.5,
                                   orbit=OrbitSettings(period=2, attractor=None))
    assert curve.points[0].first == pytest.approx(7.587855, abs=1e-5)
    end = curve.special[-1]
    assert end.kind is SpecialKind.RESONANCE_1_1 and curve.end.value == "stopped at a special point"
    mu = np.sort(np.abs(end.point.gait.floquet_multipliers - 1))
    assert mu[1] < 1e-5 and end.point.angle == 0.0


# A walker on arc feet (found by a new user's trial): where its toe phase appears, its
# period-1 gait's multiplier jumps across -1 (-0.776 to -1.293 at 5.2831 deg, radius 0.33 m).
ARC_WALKER = {"slope_deg": 3.0, "hip_mass": 10.0,
              "leg": {"mass": 5.0, "length": 1.0, "com_from_ankle": 0.5,
                      "foot": {"kind": "arc", "radius": 0.3, "hindfoot_arc": 0.05, "forefoot_arc": 0.15}}}


def test_a_multiplier_that_jumps_across_minus_one_at_a_phase_change_is_a_border_collision():
    """The return map is piecewise smooth: at the phase change its Jacobian jumps, and the
    gait loses stability without a multiplier passing through -1.  The branch reports it
    (no period-doubling test sees it), and direct solves on either side agree."""
    from gaitopt.model.problem import from_dict
    from gaitopt.periodic.orbit import solve

    problem = from_dict(ARC_WALKER, source="<arc walker>").with_values({"leg.foot.radius": 0.33})
    branch = continue_gait(problem, "slope_deg", 5.0, 5.6, ContinuationSettings(switch_branches=False), PERIOD_1)
    kinds = [s.kind for s in branch.special]
    assert SpecialKind.PERIOD_DOUBLING not in kinds
    (collision,) = [s for s in branch.special if s.kind is SpecialKind.BORDER_COLLISION]
    (change,) = [s for s in branch.special if s.kind is SpecialKind.PHASE_CHANGE]
    assert collision.parameter == change.parameter == pytest.approx(5.2831379, abs=1e-6)
    assert "a multiplier crosses -1" in collision.label and "loses stability" in collision.label
    for slope, stable in ((collision.parameter - 0.01, True), (collision.parameter + 0.01, False)):
        gait = solve(problem.with_values({"slope_deg": slope}), PERIOD_1)
        mu = gait.floquet_multipliers[np.argmax(np.abs(gait.floquet_multipliers))]
        assert gait.stable is stable and abs(mu.imag) < 1e-12 and mu.real < 0
        assert (mu.real > -0.9) if stable else (mu.real < -1.1)   # a jump, not a passage through -1


def test_a_period_doubling_curve_ends_at_a_border_collision():
    """Followed in the foot radius, the same walker's period-doubling point reaches the
    phase change; on the new phase sequence no multiplier is at -1, so the curve ends there
    (it was corrected onto the other sequence's points and back, PC1 to PC30 until its
    points ran out)."""
    from gaitopt.model.problem import from_dict

    problem = from_dict(ARC_WALKER, source="<arc walker>")
    curve = continue_special_point(problem, "period-doubling", ("slope_deg", "leg.foot.radius"), 5.5, 0.6,
                                   orbit=PERIOD_1)
    kinds = [s.kind for s in curve.special]
    assert kinds.count(SpecialKind.PHASE_CHANGE) == 1 and kinds[-1] is SpecialKind.BORDER_COLLISION
    end = curve.special[-1]
    assert "ends at the phase change" in end.label and curve.end.value == "stopped at a special point"
    (change,) = [s for s in curve.special if s.kind is SpecialKind.PHASE_CHANGE]
    assert change.action is end.action is SpecialAction.STOPS    # it said "continues" before
    assert len(curve.points) < 20
    last = curve.points[-1]
    assert np.min(np.abs(last.gait.floquet_multipliers + 1)) < 1e-6   # the last point still a period doubling


def test_a_period_doubling_just_before_a_phase_change_is_not_lost():
    """At radius 0.3257 m the multiplier passes smoothly through -1 at 5.5573 deg, 4e-4 deg
    before the toe phase appears (where it jumps on to -1.49): both in one continuation step.
    The phase change used to be handled first and the period doubling was never located (a
    second new user's trial); both are reported, in their order along the branch."""
    from gaitopt.model.problem import from_dict

    problem = from_dict(ARC_WALKER, source="<arc walker>").with_values({"leg.foot.radius": 0.3257})
    branch = continue_gait(problem, "slope_deg", 5.3, 5.8, ContinuationSettings(switch_branches=False), PERIOD_1)
    kinds = [s.kind for s in branch.special]
    assert kinds[:2] == [SpecialKind.PERIOD_DOUBLING, SpecialKind.PHASE_CHANGE], kinds
    pd, pc = branch.special[:2]
    assert pd.parameter < pc.parameter < pd.parameter + 1e-3
    assert np.min(np.abs(pd.point.gait.floquet_multipliers + 1)) < 1e-6


def test_the_point_located_is_the_start_gaits_own_nearest(goswami):
    """A new user's trial: started 0.39 deg below its gait's period doubling, Newton on the
    augmented system went 1.3 deg on, to another gait's.  It is trusted within one of its
    steps now; farther, the start gait's branch is continued to its nearest point of the
    kind, and where a 2K-step branch meets the K-step gait it doubles (the Goswami walker's
    period-2 gait at 4.39 deg, started from 4.5 deg) that is the K-step gait's doubling, not
    its own: its own is at 4.9141 deg, where the one-parameter branch switched onto period 4."""
    from gaitopt.continuation.two_parameter import locate_special_point

    pair = ParameterPair.of(goswami, "slope_deg", "mass_ratio")
    _, w, _, _, gait = locate_special_point(pair, Condition.PERIOD_DOUBLING, 4.5, 2.0, ContinuationSettings(),
                                            OrbitSettings(), (1.0, 1.0))
    branch = continue_gait(goswami, "slope_deg", 4.5, 5.0, max_period=2)
    (own,) = [s for s in branch.special if s.kind is SpecialKind.PERIOD_DOUBLING]
    assert gait.period == 2 and pair.first.value(gait.problem) == pytest.approx(own.parameter, abs=1e-7)


def test_a_restart_from_a_curve_point_keeps_that_points_first_parameter(pd_curve, tmp_path):
    """An outside trial: `continue --restart pd.json --point EP1` continued the Goswami walker in
    the mass ratio on the slope of the curve's first point (4.3909 deg), not EP1's (here the
    end at mass ratio 1.5): the branch's first point was EP1's gait, the rest
    another walker's, and the period doubling it reported was 4.3909 deg's, at mass ratio 2.
    Restarted from a curve point, the branch keeps that point's slope, and starts on the
    doubling the point is."""
    from gaitopt.continuation.restart import restart

    again = load_result(pd_curve.save(tmp_path / "pd.json"))
    end = again.tags()["EP1"].point
    assert abs(end.first - again.points[0].first) > 0.1   # the curve's slope moves along it
    branch = restart(again, "EP1", 1.55, settings=ContinuationSettings(switch_branches=False, max_points=12))
    slopes = [p.gait.problem.slope_deg for p in branch.points]
    assert len(slopes) > 3 and np.allclose(slopes, end.first, rtol=0, atol=1e-12)
    # on the doubling and next to it: a multiplier at -1, then close to it (it was -0.964 at once)
    nearest = [float(np.min(np.abs(np.asarray(p.gait.floquet_multipliers) + 1))) for p in branch.points[:2]]
    assert nearest[0] < 1e-6 and nearest[1] < 5e-3
