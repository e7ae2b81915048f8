"""Pseudo-arclength continuation, special points, branch switching, orbit diagrams.

Expected values:
* the period doubling of the Goswami walker located independently, by the secant
  method on prod(mu_i + 1) of gaits solved point by point;
* at a period doubling the doubled system's multipliers are the squares of the
  single system's (so -1 becomes +1);
* the fold of mu + 2 r^2 - r^4 = 0 at mu = -1, r = 1 (the cycle-amplitude normal
  form of a fold of limit cycles, r' = r (mu + 2 r^2 - r^4));
* the simplest walking model's long-period gait period-doubles near slope
  0.0151 rad (Garcia et al. 1998);
* point solves (`orbit.solve`) at sampled parameter values;
* the settled steps of brute-force simulation (the orbit diagram).
"""

import csv
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitopt.cli import main
from gaitopt.continuation.algebraic import AlgebraicCurve, continue_curve
from gaitopt.continuation.branch import (
    Branch,
    BranchEnd,
    ContinuationSettings,
    SpecialAction,
    SpecialKind,
)
from gaitopt.continuation.core import (
    CONTINUE,
    ArclengthContinuation,
)
from gaitopt.continuation.gait_curve import GaitCurve, physical_tests
from gaitopt.continuation.gaits import continue_gait
from gaitopt.continuation.judging import judge_branches
from gaitopt.continuation.orbit_diagram import orbit_diagram
from gaitopt.continuation.parameters import continuation_parameter
from gaitopt.continuation.period_doubling import half_separation
from gaitopt.model.problem import load
from gaitopt.periodic.orbit import solve, solve_near
from gaitopt.periodic.settings import OrbitSettings

ROOT = Path(__file__).resolve().parents[2]
GOSWAMI = load(ROOT / "problems" / "goswami.toml")
ROLLOVER = load(ROOT / "problems" / "rollover_gain08.toml")
SIMPLEST = load(ROOT / "problems" / "simplest_walker.toml")


@pytest.fixture(scope="module")
def goswami_branch():
    """Goswami's walker in slope 4.0 -> 4.6 deg, switched once onto the period-2 branch."""
    return continue_gait(GOSWAMI, "slope_deg", 4.0, 4.6, ContinuationSettings(max_period=2))


def test_judged_points_are_those_the_walk_settles_onto(goswami_branch):
    """Unstable points are never walked; the judged stable ones (two per stretch of
    stable points) are, on both sides of the doubling: the period-1 gait before it and
    the period-2 gait after it are the attractors of Goswami's walker there."""
    judged = judge_branches(goswami_branch, per_stretch=2)
    points = [p for b in goswami_branch.all_branches() for p in b.points]
    assert all(p.gait.walked is False for p in points if not p.gait.stable)
    walked = [p for p in points if p.gait.walked is not None and p.gait.stable]
    assert len(walked) == judged == 4 and all(p.gait.walked for p in walked)
    assert {p.gait.period for p in walked} == {1, 2}
    assert all(p.gait.walked is None for p in points if p.gait.stable and p not in walked)


def test_period_doubling_is_located_and_switched(goswami_branch):
    doublings = [s for s in goswami_branch.special if s.kind is SpecialKind.PERIOD_DOUBLING]
    assert len(doublings) == 1
    located = doublings[0].parameter
    # Independent location: secant on prod(mu + 1) of point solves.
    parameter = continuation_parameter(GOSWAMI, "slope_deg")
    gait = solve(parameter.problem_at(GOSWAMI, 4.3))

    def test_value(slope):
        g = solve_near(gait, parameter.problem_at(GOSWAMI, slope))
        assert g.converged
        return float(np.prod(g.floquet_multipliers + 1).real)

    a, b = 4.3, 4.5
    fa, fb = test_value(a), test_value(b)
    for _ in range(40):
        c = b - fb * (b - a) / (fb - fa)
        a, fa, b, fb = b, fb, c, test_value(c)
        if abs(b - a) < 1e-11:
            break
    assert abs(located - b) < 1e-6
    # The period-2 branch: the doubled system's multipliers are the squares of the
    # single one's at the bifurcation, so one is near +1 where the branch starts.
    child = goswami_branch.children[0]
    assert child.period == 2 and len(child.points) > 3
    single = doublings[0].point.gait.floquet_multipliers
    first = child.points[0].gait
    assert 0 < child.points[0].parameter - located < 0.01  # started just past the doubling
    doubled = sorted(first.floquet_multipliers, key=lambda m: -abs(m))
    expected = sorted(single**2, key=lambda m: -abs(m))
    assert abs(doubled[0] - 1) < 0.02
    for got, want in zip(doubled[1:], expected[1:]):
        assert abs(got - want) < 0.02
    # the period-2 branch's steps differ; its gait is stable just past the doubling
    steps = child.points[1].gait.steps
    assert abs(steps[0].step_period - steps[1].step_period) > 1e-4
    assert child.points[1].gait.stable
    assert goswami_branch.end is BranchEnd.RANGE_COVERED and child.end is BranchEnd.RANGE_COVERED


def test_fold_of_the_cycle_amplitude_normal_form():
    """mu + 2 r^2 - r^4 = 0: from the large cycle at mu = -0.5 towards smaller mu the
    branch turns at mu = -1, r = 1 and comes back on the small cycle."""
    curve = AlgebraicCurve(lambda z, mu: np.array([mu + 2 * z[0] ** 2 - z[0] ** 4]),
                           lambda z, mu: np.array([[4 * z[0] - 4 * z[0] ** 3, 1.0]]), 1)
    r0 = math.sqrt(1 + math.sqrt(1 - 0.5))
    branch = continue_curve(curve, [r0], -0.5, -2.0, ContinuationSettings(step=0.05, max_step=0.1, max_points=12))
    folds = [s for s in branch.special if s.kind is SpecialKind.FOLD]
    assert folds, branch.special
    fold = folds[0]
    assert abs(fold.parameter + 1) < 1e-8
    assert branch.points[-1].parameter > -1  # passed the turn: back towards larger mu
    assert branch.points[-1].tests["turning"] > 0


def test_simplest_walker_loses_stability_where_garcia_found():
    """Garcia et al. (1998): the long-period gait is stable up to a slope of about
    0.0151 rad, where it period-doubles."""
    branch = continue_gait(SIMPLEST, "slope_deg", math.degrees(0.009), math.degrees(0.02),
                           ContinuationSettings(switch_branches=False))
    doubling = [math.radians(s.parameter) for s in branch.special if s.kind is SpecialKind.PERIOD_DOUBLING]
    assert len(doubling) == 1 and doubling[0] == pytest.approx(0.0151, abs=2e-4)
    before = [p for p in branch.points if math.radians(p.parameter) < doubling[0]]
    after = [p for p in branch.points if math.radians(p.parameter) > doubling[0]]
    assert all(p.gait.stable for p in before) and not any(p.gait.stable for p in after)


@pytest.mark.parametrize("parameter, start, stop", [
    ("leg.foot.forefoot_gain", 0.8, 0.9),
    ("mass_ratio", 2.0, 2.4),
])
def test_continuation_matches_point_solves(parameter, start, stop):
    branch = continue_gait(ROLLOVER, parameter, start, stop, ContinuationSettings(switch_branches=False))
    assert branch.end is BranchEnd.RANGE_COVERED
    param = continuation_parameter(ROLLOVER, parameter)
    for point in branch.points[1::max(1, len(branch.points) // 3)]:
        cold = solve(param.problem_at(ROLLOVER, point.parameter))
        assert cold.converged
        assert np.max(np.abs(cold.state0 - point.gait.state0)) < 1e-9
        assert cold.steps[0].step_period == pytest.approx(point.gait.steps[0].step_period, abs=1e-9)


def test_derived_parameters_hold_the_documented_quantities():
    mass = continuation_parameter(GOSWAMI, "mass_ratio").problem_at(GOSWAMI, 3.0)
    assert mass.hip_mass == pytest.approx(15.0) and mass.legs[0].mass == 5.0
    length = continuation_parameter(GOSWAMI, "length_ratio").problem_at(GOSWAMI, 1.5)
    leg = length.legs[0]
    assert leg.length == 1.0 and (leg.length - leg.com_from_ankle) / leg.com_from_ankle == pytest.approx(1.5)
    assert length.legs[1].com_from_ankle == leg.com_from_ankle
    both = continuation_parameter(ROLLOVER, "rollover_length").problem_at(ROLLOVER, 0.12)
    assert both.legs[0].foot.hindfoot_length == both.legs[0].foot.forefoot_length == 0.12


def test_orbit_diagram_lies_on_the_stable_branches(goswami_branch):
    """Settled simulated steps against the branch gaits at the same slopes, away from the
    doubling itself (where settling takes thousands of steps)."""
    slopes = [4.1, 4.25, 4.55]
    rows = orbit_diagram(GOSWAMI, "slope_deg", slopes, transient=300, record=4)
    located = goswami_branch.special[0].parameter
    parameter = continuation_parameter(GOSWAMI, "slope_deg")
    for slope in slopes:
        settled = sorted(r["step_period"] for r in rows if r["slope_deg"] == slope)
        branch = goswami_branch if slope < located else goswami_branch.children[0]
        nearest = min(branch.points, key=lambda p: abs(p.parameter - slope)).gait
        gait = solve_near(nearest, parameter.problem_at(GOSWAMI, slope))
        assert gait.stable
        expected = sorted(s.step_period for s in gait.steps)
        for value in settled:
            assert min(abs(value - e) for e in expected) < 1e-7


def test_continue_command_writes_points_and_special_points(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    out = tmp_path / "branch.csv"
    assert main(["continue", "problems/goswami.toml", "--param", "slope_deg", "--from", "4.2", "--to",
                 "4.5", "--csv", str(out), "--no-switch", "--plot", str(tmp_path / "diagram.png")]) == 0
    text = capsys.readouterr().out
    assert (tmp_path / "diagram.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "period doubling at slope_deg = 4.39" in text
    rows = list(csv.DictReader(out.open()))
    # one row per point and step (period 1: one per point), the parameter by name and value
    assert len(rows) > 5 and float(rows[-1]["parameter_value"]) == pytest.approx(4.5)
    assert rows[-1]["parameter"] == "slope_deg"
    assert any(r["special"] == "PD1" and "period doubling" in r["special_description"] for r in rows)
    assert {"stable", "multiplier_1_re", "step", "step_period", "interleg_angle"} <= set(rows[0])
    assert main(["continue", "problems/goswami.toml", "--param", "slope_deg", "--from", "4.2", "--to",
                 "4.3", "--json", "--no-switch"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["branches"][0]["end"] == "range covered" and data["points"]


def test_interrupted_continuation_keeps_its_points(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    seen = {"n": 0}
    original = ArclengthContinuation._accept

    def accept(self, branch, point):
        original(self, branch, point)
        seen["n"] += 1
        if seen["n"] == 6:
            raise KeyboardInterrupt

    monkeypatch.setattr(ArclengthContinuation, "_accept", accept)
    out = tmp_path / "partial.csv"
    assert main(["continue", "problems/goswami.toml", "--param", "slope_deg", "--from", "3", "--to", "4",
                 "--csv", str(out)]) == 130
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 6
    assert "interrupted" in capsys.readouterr().err


def test_bad_continuation_parameter_exits_2(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["continue", "problems/goswami.toml", "--param", "leg.foot.gain", "--from", "1",
                 "--to", "2"]) == 2
    assert "is a point foot, which has no parameters to continue" in capsys.readouterr().err
    assert main(["continue", "problems/goswami.toml", "--param", "leg.mas", "--from", "1", "--to", "2"]) == 2
    assert "not a numeric key" in capsys.readouterr().err
    assert main(["continue", "amputee_mid", "--param", "legs.x.mass", "--from", "1", "--to", "2"]) == 2
    assert "no leg 'x'; legs are physiological, prosthetic" in capsys.readouterr().err
    assert main(["continue", "problems/goswami.toml", "--param", "shoe_size", "--from", "1",
                 "--to", "2"]) == 2
    assert "mass_ratio" in capsys.readouterr().err
    assert OrbitSettings().period is None


def test_phase_changes_are_located_and_crossed():
    """Lengthening the thesis' feet: at one length the heel strike no longer lands
    beyond the heel and the stance no longer reaches the toe, both at once
    (the feet are symmetric); past it the walker does not use the extra length,
    so its gait no longer changes (thesis Section 3.4.3.7, the effective
    roll-over shape)."""
    branch = continue_gait(ROLLOVER, "rollover_length", 0.16, 0.22, ContinuationSettings(switch_branches=False))
    assert branch.end is BranchEnd.RANGE_COVERED
    changes = [s for s in branch.special if s.kind is SpecialKind.PHASE_CHANGE]
    assert len(changes) == 2 and "heel phase" in changes[0].label and "toe phase" in changes[1].label
    assert changes[0].parameter == changes[1].parameter
    length = changes[0].parameter
    after = [p for p in branch.points if p.parameter > length + 1e-3]
    assert after and all(p.gait.steps[0].phases == ("hindfoot", "forefoot") for p in after)
    periods = [p.gait.steps[0].step_period for p in after]
    assert max(periods) - min(periods) < 1e-9
    assert after[-1].gait.steps[0].forefoot_length_used == pytest.approx(length, abs=1e-7)
    # a point solve past the change finds the same gait
    cold = solve(ROLLOVER.with_values({"leg.foot.hindfoot_length": 0.2, "leg.foot.forefoot_length": 0.2}))
    assert cold.steps[0].phases == ("hindfoot", "forefoot")
    assert cold.steps[0].step_period == pytest.approx(periods[-1], abs=1e-9)


def test_friction_limit_stops_the_branch(goswami_gait):
    """With a friction coefficient just above what the gait needs at 3 deg, a
    steeper slope needs more friction: the branch stops where the largest
    |F_t / F_n| over the period reaches the coefficient."""
    base = physical_tests
    gait = goswami_gait
    curve = GaitCurve(GOSWAMI, continuation_parameter(GOSWAMI, "slope_deg"), gait.system, 1.0,
                                   OrbitSettings())
    w = np.concatenate([gait.z, [3.0]])
    needed = 1.0 - base(curve.__class__(GOSWAMI.with_values({"friction_coefficient": 1.0}),
                                        curve.parameter, gait.system, 1.0, OrbitSettings()), w)["friction"]
    problem = GOSWAMI.with_values({"friction_coefficient": needed * 1.02})
    branch = continue_gait(problem, "slope_deg", 3.0, 4.0, ContinuationSettings(switch_branches=False))
    assert branch.end is BranchEnd.STOPPED and branch.special[-1].kind is SpecialKind.FRICTION
    stop = branch.special[-1]
    assert stop.kind is SpecialKind.FRICTION and "friction" in stop.label and stop.action is SpecialAction.STOPS
    assert 3.0 < stop.parameter < 4.0
    assert abs(stop.point.tests["friction"]) < 1e-6  # located where the margin is zero


def test_a_branch_that_starts_past_the_friction_limit_stops_at_its_start(goswami_gait):
    """A margin fires only when it turns negative: a branch started past the limit, towards
    slopes that need less friction, once ran through its whole range (found by a new
    user's trial).  It stops at its start instead; the friction named is the gait's own
    `ground_contact.friction_needed`, the same scan as the test function."""
    needed = goswami_gait.ground_contact.friction_needed
    problem = GOSWAMI.with_values({"friction_coefficient": 0.9 * needed})
    branch = continue_gait(problem, "slope_deg", 3.0, 2.5, ContinuationSettings(switch_branches=False))
    assert branch.end is BranchEnd.STOPPED and len(branch.points) == 1
    (stop,) = branch.special
    assert stop.kind is SpecialKind.FRICTION and stop.parameter == pytest.approx(3.0, abs=1e-12)
    assert f"{needed:.4g}" in stop.label
    assert stop.point.tests["friction"] == pytest.approx(-0.1 * needed, rel=1e-9)
    assert continue_gait(GOSWAMI.with_values({"friction_coefficient": 1.1 * needed}), "slope_deg", 3.0, 2.9,
                         ContinuationSettings(switch_branches=False)).end is BranchEnd.RANGE_COVERED


def test_a_gait_whose_foot_would_lift_off_is_no_walk(capsys):
    """At 20 deg the Goswami walker's period-1 gait needs the ground to pull its stance foot
    down (least normal reaction -27.2 N; a new user's own scipy integration gave -27.2 N):
    `solve` prints it and exits 1 saying so, and a branch from it stops at its start, where
    continuing up from 12 deg stops at the lift-off between."""
    assert main(["solve", "goswami", "--set", "slope_deg=20", "--period", "1"]) == 1
    captured = capsys.readouterr()
    assert "Floquet multipliers" in captured.out
    (line,) = captured.err.splitlines()
    assert "no walk of the model" in line and "lift off" in line and "-27.16 N" in line
    steep = GOSWAMI.with_values({"slope_deg": 20.0})
    gait = solve(steep, period=1)
    contact = gait.ground_contact
    assert contact.lifts_off and not contact.walkable
    assert contact.body_weight == pytest.approx(steep.total_mass * steep.gravity)
    branch = continue_gait(steep, "slope_deg", 20.0, 12.0, ContinuationSettings(switch_branches=False),
                           OrbitSettings(period=1))
    assert branch.end is BranchEnd.STOPPED and len(branch.points) == 1
    assert branch.special[0].kind is SpecialKind.LIFT_OFF
    assert branch.points[0].tests["lift_off"] == pytest.approx(contact.least_normal_reaction / contact.body_weight,
                                                                rel=1e-9)
    assert main(["continue", "goswami", "--param", "slope_deg", "--from", "20", "--to", "12",
                 "--period", "1", "--no-switch", "--judge", "0"]) == 1
    assert "no branch from slope_deg = 20" in capsys.readouterr().err


def test_a_branch_stops_where_the_heel_strike_impulse_would_pull_the_foot(monkeypatch):
    """The ground can only push the landing foot: a branch stops where the least normal
    component of its heel-strike impulses reaches zero, as at lift-off in stance.  No
    shipped walker reaches it (the Goswami walker's is +13.6 N s at 3 deg, +40.3 at 20), so
    the margin is moved by the value it takes at 3.5 deg, found by a direct solve (it grows
    with the slope): the branch from 4 deg down must stop there, located to the
    continuation's accuracy, and a branch from 3 deg stops at its start."""
    from gaitopt.hybrid.ground_contact import GroundContact
    at = solve(GOSWAMI.with_values({"slope_deg": 3.5})).ground_contact
    threshold = at.least_impact_normal / at.body_weight
    assert threshold > 0.05   # s: the real margin is far from zero
    original = GroundContact.tests

    def moved(self):
        tests = original(self)
        assert tests["impact_lift_off"] == self.least_impact_normal / self.body_weight
        return {**tests, "impact_lift_off": tests["impact_lift_off"] - threshold}

    monkeypatch.setattr(GroundContact, "tests", moved)
    branch = continue_gait(GOSWAMI, "slope_deg", 4.0, 3.0, ContinuationSettings(switch_branches=False))
    assert branch.end is BranchEnd.STOPPED
    (stop,) = [s for s in branch.special if s.kind is SpecialKind.LIFT_OFF]
    assert stop.parameter == pytest.approx(3.5, abs=1e-6)
    assert "heel strike's impulse reaches zero" in stop.label
    assert min(point.parameter for point in branch.points) >= 3.5 - 1e-6
    start = continue_gait(GOSWAMI, "slope_deg", 3.0, 4.0, ContinuationSettings(switch_branches=False))
    assert start.end is BranchEnd.STOPPED and len(start.points) == 1
    assert "the normal component of its heel strike's impulse is" in start.special[0].label


def test_the_trailing_foot_leaves_the_slope_as_the_compass_kinematics_say():
    """Assumption A2: the trailing foot leaves the slope without an impulse as the heel
    strikes.  For point feet its height above the slope is L cos(theta_st) - L cos(theta_sw)
    (both angles from the slope's normal), so it rises at L (sin(theta_sw) omega_sw -
    sin(theta_st) omega_st) just after the impact, +0.393 m/s for the Goswami walker; an
    independent model (a helper's, rolling kinematics) gave 0.22-0.49 m/s on roll-over feet
    and the mid amputee, as here."""
    gait = solve(GOSWAMI)
    (theta_st, theta_sw, omega_st, omega_sw), length = gait.state0, GOSWAMI.legs[0].length
    rise = length * (math.sin(theta_sw) * omega_sw - math.sin(theta_st) * omega_st)
    contact = gait.ground_contact
    assert contact.least_trailing_lift_off == pytest.approx(rise, rel=1e-8) and rise > 0.3
    assert not contact.trailing_foot_stays and contact.walkable
    for name, low, high in (("rollover_gain08", 0.48, 0.50), ("amputee_mid", 0.22, 0.23)):
        assert low < solve(load(name)).ground_contact.least_trailing_lift_off < high
    staying = dataclasses.replace(contact, least_trailing_lift_off=-0.01)
    assert staying.trailing_foot_stays and not staying.walkable and not staying.lifts_off
    (words,) = staying.violations()
    assert "the trailing foot moves into the slope at 0.01 m/s" in words
    assert staying.to_dict()["trailing_foot_stays"] is True


def test_a_branch_stops_where_the_trailing_foot_would_stay_on_the_slope(monkeypatch):
    """The margin moved to its value at 3.5 deg (it grows with the slope, as the impulse's):
    the branch from 4 deg down stops there (TC), located to the continuation's accuracy."""
    from gaitopt.hybrid.ground_contact import GroundContact
    threshold = solve(GOSWAMI.with_values({"slope_deg": 3.5})).ground_contact.least_trailing_lift_off
    original = GroundContact.tests
    monkeypatch.setattr(GroundContact, "tests", lambda self: {
        **original(self), "trailing_lift_off": original(self)["trailing_lift_off"] - threshold})
    branch = continue_gait(GOSWAMI, "slope_deg", 4.0, 3.0, ContinuationSettings(switch_branches=False))
    assert branch.end is BranchEnd.STOPPED
    (stop,) = [s for s in branch.special if s.kind is SpecialKind.TRAILING_CONTACT]
    assert stop.parameter == pytest.approx(3.5, abs=1e-6) and "TC1" in branch.tags()
    assert "the trailing foot no longer leaves the slope at heel strike" in stop.label


@pytest.mark.parametrize("name, slope, impact_friction", [("goswami", 3.0, 0.246), ("goswami", 8.0, 0.502),
                                                         ("rollover_gain08", 2.0, 0.249)])
def test_the_heel_strike_impulse_needs_friction_too(name, slope, impact_friction):
    """The heel strike's impulse must lie in the friction cone as the stance reaction does
    (a second new user's trial found solve passing gaits that slip at impact).  Expected
    values: that user's own model (sympy Lagrangian, plastic-impact map reproducing
    gaitopt's post-impact states to 1e-9, scipy DOP853), to its three digits."""
    gait = solve(load(name).with_values({"slope_deg": slope}))
    contact = gait.ground_contact
    assert contact.impact_friction_needed == pytest.approx(impact_friction, abs=1.5e-3)
    assert contact.friction_needed >= contact.impact_friction_needed and contact.least_impact_normal > 0


def test_a_gait_that_slips_at_heel_strike_is_no_walk(capsys):
    """Goswami at 8 deg needs 0.36 in stance but 0.50 at heel strike: with 0.4 it slips."""
    assert main(["solve", "goswami", "--set", "slope_deg=8", "--set", "friction_coefficient=0.4"]) == 1
    (line,) = capsys.readouterr().err.splitlines()
    assert "0.5023 (at heel strike)" in line and "would slip" in line
    assert main(["solve", "goswami", "--set", "slope_deg=8", "--set", "friction_coefficient=0.51"]) == 0


def test_no_friction_holds_a_foot_whose_normal_reaction_changes_sign():
    """At 20 deg the normal reaction crosses zero: |F_t / F_n| has no bound there."""
    contact = solve(GOSWAMI.with_values({"slope_deg": 20.0}), period=1).ground_contact
    assert contact.lifts_off and contact.friction_needed == math.inf


def test_a_discarded_event_is_not_found_again():
    """A test zero that the handler dismisses (as a real reciprocal pair of
    multipliers is dismissed as a Neimark-Sacker candidate) must not be met again
    at the next step: the branch goes on to the end of its range."""
    curve = AlgebraicCurve(lambda z, lam: np.array([z[0] - lam]), lambda z, lam: np.array([[1.0, -1.0]]), 1)

    class Dismissing(ArclengthContinuation):
        seen = 0

        def evaluate(self, curve, w, residual, arclength, jacobian=None):
            point = super().evaluate(curve, w, residual, arclength)
            point.tests["neimark_sacker"] = point.parameter - 0.37
            return point

        def handle(self, branch, curve, name, w, point, state, t_new):
            Dismissing.seen += 1
            return CONTINUE

    runner = Dismissing(ContinuationSettings(step=0.05, max_step=0.05, max_points=100), 1.0, 1.0)
    branch = Branch("lambda", 1)
    runner.follow(branch, curve, np.array([0.0, 0.0]), 1.0)
    assert Dismissing.seen == 1
    assert branch.end is BranchEnd.RANGE_COVERED and branch.points[-1].parameter == pytest.approx(1.0)


def test_fold_on_a_walker_branch():
    """Thesis feet with a 2 cm midfoot (gain 1), forefoot gain 0.5, 8 cm hindfoot: in
    the hindfoot gain the branch turns back near 0.789, where a Floquet multiplier
    passes +1, and on its way back the swing foot starts to reach the slope early."""
    from gaitopt.studies.chapter3 import DIAGRAMS, legend_problem

    diagram = DIAGRAMS[4]
    assert diagram.parameter == "leg.foot.hindfoot_gain"
    problem = legend_problem(diagram.legends[2])
    branch = continue_gait(problem, diagram.parameter, 0.5, 0.9, ContinuationSettings(switch_branches=False))
    folds = [s for s in branch.special if s.kind is SpecialKind.FOLD]
    assert len(folds) == 1
    fold = folds[0]
    assert fold.parameter == pytest.approx(0.7886, abs=1e-3)
    assert min(abs(m - 1) for m in fold.point.gait.floquet_multipliers) < 1e-3
    assert branch.points[-1].parameter < fold.parameter  # it came back
    assert branch.end is BranchEnd.STOPPED and branch.special[-1].kind is SpecialKind.SWING_CONTACT


# ---------------------------------------------------------------------------
# Degenerate feet and a curve without a tangent
# ---------------------------------------------------------------------------

TRIAL_PERSON = """name = "{name}"
slope_deg = 2.0
first_stance = "physiological"

[person]
height = 1.62
mass = 55

[legs.physiological.foot]
{foot}
[legs.prosthetic]
prosthesis_mass = 1.4

[legs.prosthetic.foot]
{foot}"""
POINT_FOOT = 'kind = "point"\n'
ZERO_PARABOLA = 'kind = "parabola"\ngain = 1.5\nvertex_offset = 0.0\nhindfoot_arc = 0.0\nforefoot_arc = 0.0\n'


def trial_person(foot: str):
    """The trial's person (1.62 m, 55 kg, a 1.4 kg prosthesis) on `foot`, both legs."""
    from gaitopt.model.problem import loads

    return loads(TRIAL_PERSON.format(name="trial", foot=foot), source="trial.toml")


@pytest.mark.parametrize("parameter, start, stop", [("slope_deg", 2.0, 2.1), ("person.mass", 55.0, 55.5)])
def test_zero_arc_parabola_feet_continue_like_point_feet(parameter, start, stop):
    """Zero-arc parabolas are point feet (tests/test_degenerate.py): their branch is the
    point-foot branch.  (The inverse of the parabola's arc length had a NaN derivative at
    arc 0, which made the tangent NaN: a step-size floor at the first point, or NaN as a
    re-derived key's value.)"""
    settings = ContinuationSettings(switch_branches=False)
    zero = continue_gait(trial_person(ZERO_PARABOLA), parameter, start, stop, settings)
    point = continue_gait(trial_person(POINT_FOOT), parameter, start, stop, settings)
    for branch in (zero, point):
        assert branch.end is BranchEnd.RANGE_COVERED and len(branch.points) > 5
        assert all(math.isfinite(p.parameter) for p in branch.points)
    assert zero.points[-1].parameter == pytest.approx(point.points[-1].parameter, abs=1e-8)
    assert np.max(np.abs(zero.points[-1].gait.state0 - point.points[-1].gait.state0)) < 1e-8
    middle = zero.points[len(zero.points) // 2]
    there = solve_near(point.points[0].gait, middle.gait.problem.with_foot(
        {"kind": "point"}, "physiological").with_foot({"kind": "point"}, "prosthetic"))
    assert np.max(np.abs(middle.gait.state0 - there.state0)) < 1e-8


def test_identical_legs_on_zero_arc_parabolas_continue(goswami):
    feet = goswami.with_foot({"kind": "parabola", "gain": 0.8, "vertex_offset": 0.0, "hindfoot_arc": 0.0,
                              "forefoot_arc": 0.0})
    settings = ContinuationSettings(switch_branches=False)
    zero = continue_gait(feet, "slope_deg", 3.0, 3.1, settings)
    point = continue_gait(goswami, "slope_deg", 3.0, 3.1, settings)
    assert zero.end is BranchEnd.RANGE_COVERED
    assert np.max(np.abs(zero.points[-1].gait.state0 - point.points[-1].gait.state0)) < 1e-8


def test_a_curve_without_a_finite_tangent_fails_at_its_first_point():
    """A Jacobian with NaN in the parameter's column: no tangent, so a failure (MX1) at
    the first point, never NaN as the parameter's value nor a step-size floor."""
    curve = AlgebraicCurve(lambda z, lam: [z[0] - lam], lambda z, lam: [[1.0, math.nan]], 1)
    branch = continue_curve(curve, [0.0], 0.0, 1.0)
    assert branch.end is BranchEnd.FAILURE and branch.end.failed and len(branch.points) == 1
    assert [s.kind for s in branch.special] == [SpecialKind.FAILURE]
    assert branch.special[0].point is branch.points[0] and "non-finite" in branch.end_reason
    assert all(math.isfinite(p.parameter) for p in branch.points)


def test_a_nan_tangent_of_a_rederived_key_exits_1(capsys, monkeypatch, tmp_path):
    """The trial's `--param person.mass` with the Jacobian's parameter column NaN (as the
    zero-arc parabola gave): one point, a failure, exit 1 (it was exit 0, "IV1 ... nan")."""
    terms = GaitCurve.terms

    def poisoned(self, w):
        g, jac = terms(self, w)
        jac[:, -1] = math.nan
        return g, jac

    monkeypatch.setattr(GaitCurve, "terms", poisoned)
    path = tmp_path / "point.toml"
    path.write_text(TRIAL_PERSON.format(name="point", foot=POINT_FOOT))
    status = main(["continue", str(path), "--param", "person.mass", "--from", "55", "--to", "60", "--judge", "0"])
    captured = capsys.readouterr()
    err = [line for line in captured.err.splitlines() if line.strip()]
    assert status == 1 and len(err) == 1 and "non-finite" in err[0] and "nan" not in captured.out.lower(), err
    assert "MX1 failure" in captured.out


def test_a_gait_failing_its_verification_is_a_failure_at_the_last_point(goswami, monkeypatch):
    """MX1 is recorded at the branch's last point (the failed gait is not a point of it),
    so the long table has it."""
    from dataclasses import replace

    from gaitopt.continuation.gaits import Continuation

    evaluate, calls = Continuation.evaluate, []

    def failing(self, curve, w, residual, arclength, jacobian=None):
        point = evaluate(self, curve, w, residual, arclength, jacobian)
        calls.append(1)
        if len(calls) == 4:
            point.gait = replace(point.gait, converged=False, reason="a test's failure")
        return point

    monkeypatch.setattr(Continuation, "evaluate", failing)
    branch = continue_gait(goswami, "slope_deg", 3.0, 3.2, ContinuationSettings(switch_branches=False))
    assert branch.end is BranchEnd.FAILURE and len(branch.points) == 3
    failure = branch.special[-1]
    assert failure.kind is SpecialKind.FAILURE and failure.point is branch.points[-1]
    assert failure.parameter == branch.points[-1].parameter and "a test's failure" in failure.label
    last = branch.long_rows()[-1]
    assert last["special"] == "MX1" and "MX1 failure: the next gait, at slope_deg = " in last["special_description"]


@pytest.mark.parametrize("problem, parameter, start, stop", [
    ("goswami", "leg.inertia", 0.1, 0.0),           # 0 valid, any value below it refused
    ("rollover_gain08", "rollover_length", 0.16, 0.0),
    ("goswami", "leg.radius_of_gyration", 0.2, 0.0),   # re-derived: dp/dvalue one-sided at the edge
])
def test_a_range_that_ends_on_the_edge_of_the_valid_values_is_covered(problem, parameter, start, stop):
    """A predictor step past the end of the range lands where the problem refuses the values
    (a negative inertia): the branch still ends on the end of the range, a valid value,
    with the gait solved there directly (not 'invalid parameters' short of it)."""
    base = load(problem)
    branch = continue_gait(base, parameter, start, stop, ContinuationSettings(switch_branches=False),
                           OrbitSettings(attractor=None))
    assert branch.end is BranchEnd.RANGE_COVERED, branch.end_reason
    last = branch.points[-1]
    assert last.parameter == stop
    direct = solve(continuation_parameter(base, parameter).problem_at(base, stop), OrbitSettings(attractor=None))
    np.testing.assert_allclose(last.gait.state0, direct.state0, atol=1e-9)


def test_a_range_may_start_on_the_edge_of_the_valid_values():
    """A re-derived key's derivative at 0 is taken on the valid side (not at -1e-6)."""
    branch = continue_gait(load("goswami"), "leg.radius_of_gyration", 0.0, 0.05,
                           ContinuationSettings(switch_branches=False), OrbitSettings(attractor=None))
    assert branch.end is BranchEnd.RANGE_COVERED and branch.points[0].parameter == 0.0


@pytest.mark.parametrize("start, stop", [(3.0, 3.0), (3.0, math.inf), (math.nan, 4.0)])
def test_an_empty_or_infinite_range_is_refused(start, stop):
    from gaitopt.periodic.settings import GaitError

    with pytest.raises(GaitError, match="must be two different finite values"):
        continue_gait(load("goswami"), "slope_deg", start, stop)


def test_a_doubled_branch_that_comes_back_to_its_period_doubling_stops_there():
    """Followed towards the period doubling it was born at, the 2-step branch of the Goswami
    walker meets the 1-step gait walked twice: a turn of the branch in the slope, but not a
    fold (beyond it the branch is its own copy, the steps swapped). It ends there, at the
    period doubling the 1-step branch finds."""
    goswami = load("goswami")
    once = ContinuationSettings(switch_branches=False)
    doubled = continue_gait(goswami, "slope_deg", 4.6, 4.0, once, OrbitSettings(period=2, attractor=None))
    assert doubled.end is BranchEnd.STOPPED
    end = doubled.special[-1]
    assert end.kind is SpecialKind.PERIOD_DOUBLING and "meets the period-1 gait it doubles" in end.label
    assert not any(s.kind is SpecialKind.FOLD for s in doubled.special)
    single = continue_gait(goswami, "slope_deg", 4.0, 4.6, once, OrbitSettings(period=1, attractor=None))
    pd = [s for s in single.special if s.kind is SpecialKind.PERIOD_DOUBLING][0]
    assert end.parameter == pytest.approx(pd.parameter, abs=1e-6)


def test_the_switch_at_a_period_doubling_lands_on_the_gait_born_there():
    """An independent check (its own scipy model of the simplest walker): at the period-2
    gait's doubling (1.0122939 deg) the switch took a push of 0.01 along the critical
    eigenvector, and Newton reached another period-4 gait of the walker (spectral radius
    139, step periods 4.25, 3.26, 3.20, 3.42 s); the branch born there starts stable, its
    steps close to the period-2 gait's (4.0518 and 3.7226 s).  The born gait's halves
    separate like the square root of the distance past the doubling: half as far apart at
    a quarter of it (measured 0.50002, against 1.0000 for the other gait)."""
    walker = load("simplest_walker")
    branch = continue_gait(walker, "slope_deg", 1.0, 1.02, ContinuationSettings(),
                           OrbitSettings(period=2, attractor=None))
    pd = [s for s in branch.special if s.kind is SpecialKind.PERIOD_DOUBLING]
    assert len(pd) == 1 and pd[0].parameter == pytest.approx(1.0122939, abs=1e-6)
    assert pd[0].action is SpecialAction.SWITCHED
    born = pd[0].child.points[0].gait
    assert born.period == 4 and born.stable
    parent = pd[0].point.gait
    assert np.max(np.abs(born.state0 - parent.state0)) < 1e-3 and 0 < half_separation(born) < 1e-3
    for k, step in enumerate(born.steps):
        assert step.step_period == pytest.approx(parent.steps[k % 2].step_period, abs=5e-3)


def test_a_period_doubling_passed_from_its_unstable_side_switches_onto_the_gait_behind():
    """A new user's trial: the Goswami walker's period-1 gait continued from 4.6 down to 4.0
    deg passed its period doubling (4.3909 deg) and "switching failed": the switch looked only
    ahead, on the stable side, while the period-2 gait the walker walks lies behind, above the
    doubling.  It is found there and followed back to the range's end at 4.6 deg."""
    branch = continue_gait(load("goswami"), "slope_deg", 4.6, 4.0, ContinuationSettings(),
                           OrbitSettings(period=1, attractor=None))
    pd = [s for s in branch.special if s.kind is SpecialKind.PERIOD_DOUBLING]
    assert len(pd) == 1 and pd[0].parameter == pytest.approx(4.3908983, abs=1e-6)
    assert pd[0].action is SpecialAction.SWITCHED
    child = pd[0].child
    assert child.period == 2 and child.points[0].parameter > pd[0].parameter and child.points[0].gait.stable
    assert child.end is BranchEnd.RANGE_COVERED and child.points[-1].parameter == pytest.approx(4.6)
    assert 0 < half_separation(child.points[0].gait) < 1e-2


def test_a_jump_of_the_multipliers_at_a_phase_change_is_a_border_collision_not_period_doublings():
    """A new user's trial: an arc-foot walker continued in the foot's radius put PD1 to PD28
    within 3e-9 of the phase change where its heel phase appears, each with a multiplier at
    -0.808, and the phase change 4e-4 past it when run upwards.  There the multipliers jump
    (-0.816 to -1.146): the period-doubling test changes sign at the margin's own zero.  It
    is one phase change and one border collision, at the same radius."""
    from gaitopt.model.problem import from_dict

    walker = from_dict({"name": "arc walker", "slope_deg": 5.6, "hip_mass": 10.0,
                        "leg": {"mass": 5.0, "length": 1.0, "com_from_ankle": 0.5,
                                "foot": {"kind": "arc", "radius": 0.2, "hindfoot_arc": 0.1, "forefoot_arc": 0.15}}})
    branch = continue_gait(walker, "leg.foot.radius", 0.2, 0.24)
    kinds = [s.kind for s in branch.special]
    assert SpecialKind.PERIOD_DOUBLING not in kinds
    pc = [s for s in branch.special if s.kind is SpecialKind.PHASE_CHANGE]
    bc = [s for s in branch.special if s.kind is SpecialKind.BORDER_COLLISION]
    assert len(pc) == 1 and len(bc) == 1 and "the heel phase appears" in pc[0].label
    assert bc[0].parameter == pc[0].parameter == pytest.approx(0.2280443841, abs=1e-9)
    assert "gait loses stability" in bc[0].label


def test_a_closed_curve_is_followed_once_round():
    """The unit circle z^2 + lambda^2 = 1 in lambda from 0 towards 2: the curve turns at
    lambda = 1 and -1 and comes back to its start, where it ends (it was followed round and
    round until its points ran out), with each fold once."""
    curve = AlgebraicCurve(lambda z, lam: np.array([z[0] ** 2 + lam ** 2 - 1]),
                           lambda z, lam: np.array([[2 * z[0], 2 * lam]]), 1)
    branch = continue_curve(curve, [1.0], 0.0, 2.0, ContinuationSettings(step=0.05, max_step=0.1, max_points=500))
    assert branch.end is BranchEnd.CLOSED and not branch.end.failed
    assert 2 * math.pi / 0.1 <= len(branch.points) < 2 * math.pi / 0.05 + 5
    assert branch.points[-1].arclength == pytest.approx(2 * math.pi, abs=0.1)
    assert all(abs(p.parameter) <= 1 + 1e-9 for p in branch.points)


def test_a_closed_branch_of_an_unequal_leg_walker_ends_back_at_its_start():
    """A new user's trial: this walker's period-2 branch in the right leg's mass is a closed
    loop (a Neimark-Sacker point and two folds); it was walked round seven times, its special
    points re-tagged up to F13, until max_points.  Once round, each special point once."""
    from gaitopt.model.problem import from_dict

    legs = {"left": {"mass": 5.0, "length": 1.0, "com_from_ankle": 0.6713, "foot": {"kind": "point"}},
            "right": {"mass": 7.0, "length": 1.0, "com_from_ankle": 0.5786, "foot": {"kind": "point"}}}
    problem = from_dict({"slope_deg": 0.6, "hip_mass": 1.804, "legs": legs}, source="<unequal legs>")
    # From 7 kg; from 6 kg, where the gait is remeshed on the way; from 4.8 kg, next to a
    # fold, where the step that passes the start is the one that locates the fold.
    for start in (7.0, 6.0, 4.8):
        branch = continue_gait(problem, "legs.right.mass", start, 20.0, ContinuationSettings(switch_branches=False),
                               OrbitSettings(period=2, attractor=None))
        assert branch.end is BranchEnd.CLOSED, (start, branch.end)
        kinds = sorted(s.kind.value for s in branch.special)
        assert kinds == ["Neimark-Sacker", "fold", "fold"], (start, kinds)
        assert branch.points[-1].parameter == pytest.approx(start, abs=0.2)
        assert np.max(np.abs(branch.points[-1].gait.state0 - branch.points[0].gait.state0)) < 0.05


LIGHT_HIP_ARC_FEET = """
name = "light hip on arc feet (an outside reviewer's walker)"
slope_deg = 3.0
hip_mass = 1.5
[leg]
mass = 5.0
length = 1.0
com_from_ankle = 0.572
[leg.foot]
kind = "arc"
radius = 0.2
hindfoot_arc = 0.3
forefoot_arc = 0.3
"""


def test_a_remesh_never_makes_the_mesh_coarser():
    """An outside reviewer's walker continued in its hip mass from 0.4 to 0.1 kg: a remesh
    (integration error 1.1e-9 > 1e-10) once went from 3 intervals of 4 Runge-Kutta steps to
    4 of 2, and the branch ended in a verification 'failure' at 0.397 kg where `solve`
    verifies the stable gait to 1e-9; the reviewer's own model follows it to 0.1 kg and
    below.  A remeshed phase keeps at least its steps, and the branch covers the range."""
    from gaitopt.model.problem import loads
    from gaitopt.periodic.guesses import finer_plan
    from gaitopt.periodic.shooting import PhasePlan, StepPlan

    problem = loads(LIGHT_HIP_ARC_FEET)
    branch = continue_gait(problem, "hip_mass", 0.4, 0.1, ContinuationSettings(switch_branches=False))
    assert branch.points[-1].parameter == pytest.approx(0.1, abs=1e-12), branch.end_reason
    totals = [sum(ph.intervals * ph.rk_steps for step in p.gait.system.plan for ph in step.phases)
              for p in branch.points]
    assert totals == sorted(totals) and totals[-1] > totals[0]   # 12 steps, then 16, then 32
    assert branch.points[-1].gait.integration_error < 1e-11 and branch.points[-1].gait.verification_error < 1e-9
    kind = branch.points[0].gait.system.plan[0].phases[0].kind
    old = (StepPlan(0, (PhasePlan(0, kind, 3, 4),)),)
    assert finer_plan((StepPlan(0, (PhasePlan(0, kind, 4, 2),)),), old)[0].phases[0] == PhasePlan(0, kind, 4, 4)
    assert finer_plan(old, old)[0].phases[0] == PhasePlan(0, kind, 3, 8)
    top = (StepPlan(0, (PhasePlan(0, kind, 3, 64),)),)
    assert finer_plan(top, top) is None


STOPPING_WALKER = """
name = "a light hip (an outside reviewer's walker)"
slope_deg = 3.0
hip_mass = 12.0
[leg]
mass = 4.0
length = 0.9
com_from_ankle = 0.4
[leg.foot]
kind = "point"
"""


def test_the_stance_leg_stopping_is_a_located_limit():
    """An outside reviewer's walker continued in its hip mass from 12 kg down: the stance
    leg's least rate within a step falls to zero (below it the model's walk falls
    backwards) and the branch ended in a verification 'failure' at 0.974 kg.  It now stops
    at a located ST point, where an independent DOP853 integration of the step (1e-13,
    200 001 samples) finds the least rate zero to 1e-8 rad/s (the rate changes by
    1.7e-1 rad/s per kg there); just past it the gait is no walk of the model."""
    from scipy.integrate import solve_ivp

    from gaitopt.continuation.branch import SpecialKind
    from gaitopt.model.problem import loads
    from gaitopt.model.walker import WalkerModel

    problem = loads(STOPPING_WALKER)
    branch = continue_gait(problem, "hip_mass", 12.0, 0.3, ContinuationSettings(switch_branches=False))
    stop = branch.special[-1]
    assert stop.kind is SpecialKind.STANCE_STOPS and stop.kind.tag_prefix == "ST"
    at = problem.with_values({"hip_mass": stop.parameter})
    gait = solve(at, period=1, attractor=None)
    model = WalkerModel(at)
    functions, body, phases = model.functions(0), model.body(0), model.phases(0)
    run = solve_ivp(lambda t, y: np.array(functions.ode[phases.kinds[0]](y, body, phases.segments[0])).ravel(),
                    (0, gait.steps[0].step_period), gait.state0, method="DOP853", rtol=1e-13, atol=1e-13,
                    dense_output=True)
    least = run.sol(np.linspace(0, gait.steps[0].step_period, 200001))[2].min()
    assert abs(least) < 1e-8
    past = solve(problem.with_values({"hip_mass": stop.parameter - 1e-4}), period=1, attractor=None)
    assert past.converged and not past.ground_contact.walkable and past.ground_contact.stance_stops
    beyond = continue_gait(problem.with_values({"hip_mass": stop.parameter - 1e-4}), "hip_mass",
                           stop.parameter - 1e-4, 0.5, ContinuationSettings(switch_branches=False))
    assert len(beyond.points) == 1 and beyond.special[-1].kind is SpecialKind.STANCE_STOPS
    assert "the start gait is no walk of the model" in beyond.end_reason


def test_a_grazing_heel_strike_is_a_located_limit():
    """The mid amputee's period-2 stride with a 28 cm prosthetic forefoot arc, continued up
    in the prosthetic gain: the swing foot emerges from its dip through the slope ever later,
    until its emergence and its heel strike meet (GZ, the swing foot's descent speed at the
    strike through zero; an outside reviewer's DOP853 model put it at 3.8154533).  Beyond,
    the shooting equations still solve, with the foot rising onto the slope, which is no
    heel strike: an independent simulation (a scan 64 times finer) sees the solved strike
    just before GZ and not just after.  Near GZ the strike time is ill-conditioned (a
    millimetre per second of descent turns 1e-12 m of height into 1e-9 s): the branch
    ended in borderline verification failures at gain 3.67 until a borderline miss was
    simulated again at tolerances a hundred times finer."""
    from gaitopt.continuation.branch import SpecialKind
    from gaitopt.hybrid.simulation import simulate
    from gaitopt.hybrid.steps import SimulationSettings

    key = "legs.prosthetic.foot.gain"
    problem = load("amputee_mid").with_values({"legs.prosthetic.foot.forefoot_arc": 0.28, key: 1.84})
    branch = continue_gait(problem, key, 1.84, 4.0, ContinuationSettings(switch_branches=False))
    stop = branch.special[-1]
    assert stop.kind is SpecialKind.STRIKE_GRAZES and stop.kind.tag_prefix == "GZ"
    assert stop.parameter == pytest.approx(3.8154533, abs=1e-6)
    assert abs(branch.points[-1].tests["strike_grazes"]) < 1e-6
    fine = SimulationSettings(scan_interval=1 / 4096)
    last = branch.points[-2].gait
    for offset, same in ((-2e-3, True), (2e-3, False)):
        near = solve_near(last, problem.with_values({key: stop.parameter + offset}))
        assert near.residual < 1e-10 and near.converged is same   # the shooting equations solve on both sides
        runs = [simulate(near.problem, step.state_start, 1, stance=near.plan[j].stance, settings=fine)
                for j, step in enumerate(near.steps)]
        ends = [abs(run.steps[0].step_period - step.step_period) if run.steps else math.inf
                for run, step in zip(runs, near.steps)]
        # Before GZ every simulated step strikes at its solved time; beyond it one does not.
        assert (max(ends) < 1e-6) is same, (offset, ends)


def test_a_doubling_whose_new_gait_is_small_is_switched_onto():
    """A new user's trial: the Goswami walker continued in its leg inertia from 0 met its
    third period doubling at 0.37698 kg m^2 and failed to switch (pushes of 3e-3 and more
    along the eigenvector are larger than the period-8 gait born there), though started at
    0.3 it switched.  Smaller pushes come last now; the period-8 gait it finds is the one
    the walker walks at 0.38 (solved independently from the default start)."""
    from gaitopt.continuation.branch import SpecialAction

    branch = continue_gait(load("goswami"), "leg.inertia", 0.0, 0.5)
    doublings = [s for b in branch.all_branches() for s in b.special if s.kind.tag_prefix == "PD"]
    assert all(s.action is SpecialAction.SWITCHED for s in doublings[:3])
    (eight,) = [b for b in branch.all_branches() if b.period == 8]
    walked = solve(load("goswami").with_values({"leg.inertia": 0.38}))
    assert walked.converged and walked.period == 8 and walked.walked
    nearest = min(eight.points, key=lambda p: abs(p.parameter - 0.38)).gait
    again = solve_near(nearest, walked.problem)
    assert sorted(s.step_period for s in again.steps) == pytest.approx(sorted(s.step_period for s in walked.steps),
                                                                      abs=1e-8)


@settings(max_examples=25, deadline=None)
@given(stop=st.floats(0.3, 3.0), step=st.floats(0.02, 0.3))
def test_the_branch_ends_on_the_end_of_its_range(stop, step):
    """z^3 + z = lambda from lambda = 0: the last point lies on --to itself, not only within the
    locating tolerance of it (regula falsi stops within 1e-8 of it, on either side; a run of the
    trial's ended 3e-5 past it)."""
    curve = AlgebraicCurve(lambda z, lam: np.array([z[0] ** 3 + z[0] - lam]),
                           lambda z, lam: np.array([[3 * z[0] ** 2 + 1, -1.0]]), 1)
    branch = continue_curve(curve, [0.0], 0.0, stop, ContinuationSettings(step=step, max_step=2 * step))
    assert branch.end is BranchEnd.RANGE_COVERED
    last = branch.points[-1]
    assert last.parameter == stop and branch.points[0].parameter == 0.0   # exactly: a trial's was 1 ulp off


@pytest.mark.parametrize("stop", [4.392, "PD"])
def test_no_branch_goes_past_the_end_of_the_range(stop, goswami_branch):
    """New users' trials: with --to 4.392, just past the Goswami walker's period doubling
    (4.3909), the period-2 branch born there starts past --to (4.3923) and was followed to
    12.3 deg with its own doublings; with --to on the doubling itself, located 5e-15 past it,
    the period-1 branch went on to 12.3 without its end.  Every branch now ends on or at
    its first point past --to, and the first branch's last point is --to itself."""
    pd = next(s.parameter for s in goswami_branch.special if s.kind is SpecialKind.PERIOD_DOUBLING)
    stop = pd if stop == "PD" else stop
    root = continue_gait(load("goswami"), "slope_deg", 3.0, stop, ContinuationSettings(max_points=80))
    assert root.end is BranchEnd.RANGE_COVERED and root.points[0].parameter == 3.0
    # (on the doubling, the branch ends at it: located within 1e-8 of --to)
    assert root.points[-1].parameter == (stop if stop != pd else pytest.approx(stop, abs=1e-8))
    for branch in root.all_branches():
        beyond = [p.parameter for p in branch.points if p.parameter > stop + 1e-8]
        assert len(beyond) <= (1 if branch is not root else 0), (branch.name, beyond)
        assert branch.end is BranchEnd.RANGE_COVERED, (branch.name, branch.end_reason)


def test_a_returned_branch_has_its_special_points_tagged():
    """A new user's trial: the branch continue_gait returned had tag '' on every special point
    until it was saved or drawn (Branch.tags() set them as a side effect), though the docs
    and --point name them PD1, EP1, ...  They are set as the branch ends."""
    branch = continue_gait(load("problems/goswami.toml"), "slope_deg", 3.0, 3.2)
    fresh = [(s.tag, s.kind) for b in branch.all_branches() for s in b.special]
    assert fresh and all(tag for tag, _ in fresh)
    assert fresh == [(tag, s.kind) for tag, s in branch.tags().items()]
