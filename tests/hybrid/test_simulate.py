"""The hybrid simulation: analytic motion, no slip, settling, falls, the command.

Expected numbers:
* rolling disk (thesis Section 3.3.5.1): a point mass at the centre of a disk
  rolling from rest down a slope phi moves as s(t) = g sin(phi) t^2 / 2;
* no slip: the contact advances by the arc length rolled over, measured by
  quadrature of the roll-over shape (scipy.integrate.quad);
* an independent integrator (scipy DOP853 with its own event location) gives the
  same step to the tolerances of both.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

import gaitopt
from gaitopt.cli import main
from gaitopt.hybrid.integrator import StepIntegrator
from gaitopt.hybrid.reference import reference_step
from gaitopt.hybrid.simulation import integrate_stance, simulate
from gaitopt.hybrid.steps import Outcome, SimulationSettings
from gaitopt.model.problem import load, loads
from gaitopt.model.walker import WalkerModel

ROOT = Path(__file__).resolve().parents[2]
GOSWAMI = load(ROOT / "problems" / "goswami.toml")
ROLLOVER = load(ROOT / "problems" / "rollover_gain08.toml")

DISK = """
slope_deg = 4.0
hip_mass = 1.0
[leg]
mass = 1e-12
length = 10.0
com_from_ankle = 5.0
[leg.foot]
kind = "arc"
radius = 10.0
hindfoot_arc = 7.0
forefoot_arc = 7.0
"""

def foot_problem(kind):
    """A walker on 2 deg with the given foot (mass ratio 2, length ratio 1)."""
    feet = {
        "rollover": ROLLOVER.raw["leg"]["foot"],
        "parabola": {"kind": "parabola", "gain": 1.5, "vertex_offset": 0.01,
                     "hindfoot_arc": 0.05, "forefoot_arc": 0.14},
        "arc": {"kind": "arc", "radius": 0.3, "hindfoot_arc": 0.05, "forefoot_arc": 0.12},
    }
    raw = dict(ROLLOVER.raw)
    raw["leg"] = dict(raw["leg"], foot=feet[kind])
    from gaitopt.model.problem import from_dict

    return from_dict(raw, source=f"<{kind}>")


def test_rolling_disk_matches_analytic_motion():
    """Hip mass at the centre of an arc foot of radius R = leg length, legs 1e-12 of the hip.

    The leg masses perturb the motion by O(1e-12); what remains is integration
    error, CVODES at rtol = atol = 1e-12 over 4 s.
    """
    p = loads(DISK)
    model = WalkerModel(p)
    f, body, phases = model.functions(0), model.body(0), model.phases(0)
    trajectory, outcome = integrate_stance(p, [0.0, 0.0, 0.0, 0.0], 4.0)
    assert outcome is Outcome.STOPPED
    assert trajectory.time[-1] == pytest.approx(4.0, abs=1e-12)
    g_sin = 9.81 * math.sin(math.radians(4.0))
    hips = np.array([np.array(f.points(x, body, phases.segments[k]), dtype=float)[:, 1]
                     for x, k in zip(trajectory.state, trajectory.phase)])
    times = np.array(trajectory.time)
    expected = g_sin * times**2 / 2
    travelled = hips[:, 0] - hips[0, 0]
    # Measured: 1.5e-11 of the distance; the bound allows the global error of
    # a 1e-12 local tolerance to grow over the 4 s by an order of magnitude.
    assert np.max(np.abs(travelled - expected)) < 1e-10 * expected[-1]
    assert np.ptp(hips[:, 1]) < 1e-12  # the centre moves parallel to the slope
    assert expected[-1] == pytest.approx(5.474, abs=1e-3)  # 4 s at 4 deg: about 5.47 m


@pytest.mark.parametrize("kind", ["rollover", "parabola", "arc"])
def test_no_slip_and_contact_advances_by_arc_length(kind):
    p = foot_problem(kind)
    model = WalkerModel(p)
    settings = SimulationSettings()
    integ = StepIntegrator(model, 0, settings)
    f, body, phases = integ.functions, integ.body, integ.phases
    geometry = p.legs[0].foot.geometry()
    values = p.legs[0].foot.values()
    trajectory, _ = integrate_stance(p, [-0.45, 0.3, 2.2, -0.8], 0.5, stance=0)
    assert len(set(trajectory.phase)) == phases.count

    def slope(s, d=1e-7):
        return (geometry.profile_values(values, [s + d])[0] - geometry.profile_values(values, [s - d])[0]) / (2 * d)

    def foot_point_world(x, seg, c_star):
        """World position of the stance foot's material point c_star (shank frame)."""
        ankle = np.array(f.points(x, body, seg), dtype=float)[:, 0]
        th = x[0]
        return ankle + c_star[0] * np.array([math.cos(th), -math.sin(th)]) + \
            c_star[1] * np.array([math.sin(th), math.cos(th)])

    h = 1e-4
    first = None
    inside = [(x, k) for x, k in zip(trajectory.state, trajectory.phase)
              if all(abs(x[0] - b) > 1e-2 for b in phases.boundaries)]
    for x, k in inside[3::9]:
        seg = phases.segments[k]
        arc, cx = np.array(f.contact(x, body, seg), dtype=float).ravel()
        cy = geometry.profile_values(values, [cx])[0]
        point = foot_point_world(x, seg, (cx, cy))
        assert abs(point[1]) < 1e-14  # the contact point is on the slope
        assert point[0] == pytest.approx(arc, abs=1e-14)
        # Velocity of the material contact point, one-sided second-order difference:
        # zero for rolling without slip (the difference error is O(h^2)).
        p1 = foot_point_world(integ.flow(x, k, h), seg, (cx, cy))
        p2 = foot_point_world(integ.flow(x, k, 2 * h), seg, (cx, cy))
        velocity = (-3 * point + 4 * p1 - p2) / (2 * h)
        hip_speed = abs(x[2]) * p.legs[0].length
        assert np.linalg.norm(velocity) < 1e-6 * hip_speed
        if first is None:
            first = (arc, cx)
            continue
        rolled, _ = quad(lambda s: math.sqrt(1 + slope(s) ** 2), first[1], cx,
                         epsabs=1e-13, epsrel=1e-12, limit=200)
        assert arc - first[0] == pytest.approx(rolled, abs=1e-10)


def test_foot_never_penetrates_the_slope():
    """The contact is the lowest point of the stance shape (sampled densely)."""
    p = foot_problem("rollover")
    model = WalkerModel(p)
    f, body, phases = model.functions(0), model.body(0), model.phases(0)
    geometry = p.legs[0].foot.geometry()
    values = p.legs[0].foot.values()
    ends = geometry.end_values(values)
    xs = np.linspace(ends["heel"], ends["toe"], 2001)
    ys = geometry.profile_values(values, xs)
    for theta in np.linspace(-0.6, 0.6, 25):
        x = [theta, 0.0, 0.0, 0.0]
        ankle = np.array(f.points(x, body, phases.segments[phases.index(theta)]), dtype=float)[:, 0]
        heights = ankle[1] - xs * math.sin(theta) + ys * math.cos(theta)
        assert heights.min() > -1e-14
        assert heights.min() < 1e-6  # and it touches


def test_goswami_settles_to_period_one():
    run = simulate(GOSWAMI, steps=100)
    assert run.outcome is Outcome.WALKED and len(run.steps) == 100
    assert run.step_change() < 1e-9
    last, before = run.steps[-1], run.steps[-2]
    assert last.step_period == pytest.approx(before.step_period, abs=1e-9)
    # Symmetric gait of the compass walker: theta_st+ = -theta_sw+.
    assert last.state_start[0] == pytest.approx(-last.state_start[1], abs=1e-12)
    # Goswami et al. (1998), 3 deg: step period about 0.73 s, inter-leg angle about 0.54 rad.
    assert last.step_period == pytest.approx(0.734, abs=2e-3)
    assert last.interleg_angle == pytest.approx(0.542, abs=2e-3)


@pytest.mark.parametrize("problem", [GOSWAMI, ROLLOVER], ids=["point", "rollover"])
def test_independent_integrator_gives_the_same_step(problem):
    state = simulate(problem, steps=20).final_state
    run = simulate(problem, state, 1)
    x_end, period, x_plus = reference_step(problem, state, stance=0)
    assert np.max(np.abs(x_end - np.array(run.steps[0].state_end))) < 1e-9
    assert period == pytest.approx(run.steps[0].step_period, abs=1e-9)
    assert np.max(np.abs(x_plus - run.final_state)) < 1e-9


def test_small_gain_walks_like_point_feet():
    tiny = GOSWAMI.with_values({"leg.foot.kind": "parabola", "leg.foot.gain": 1e-7,
                                "leg.foot.hindfoot_arc": 0.01, "leg.foot.forefoot_arc": 0.01})
    state = simulate(GOSWAMI, steps=30).final_state
    a, b = simulate(GOSWAMI, state, 3), simulate(tiny, state, 3)
    for sa, sb in zip(a.steps, b.steps):
        assert sb.step_period == pytest.approx(sa.step_period, abs=1e-5)
        assert np.max(np.abs(np.array(sa.state_end) - np.array(sb.state_end))) < 1e-5


@pytest.mark.parametrize("path", sorted((ROOT / "problems").glob("*.toml")), ids=lambda p: p.name)
def test_default_start_walks(path):
    run = simulate(load(path), steps=20)
    assert run.outcome is Outcome.WALKED


def test_unequal_legs_alternate_stance():
    p = GOSWAMI.with_values({})
    raw = dict(p.raw)
    leg = raw.pop("leg")
    raw["legs"] = {"physiological": leg, "prosthetic": dict(leg, mass=4.0, com_from_ankle=0.6)}
    from gaitopt.model.problem import from_dict

    p = from_dict(raw)
    run = simulate(p, steps=30)
    assert run.outcome is Outcome.WALKED
    names = [s.stance_leg for s in run.steps]
    assert names[:4] == ["physiological", "prosthetic", "physiological", "prosthetic"]
    # The two legs' steps differ (a period-two gait), successive strides agree.
    assert abs(run.steps[-1].step_period - run.steps[-2].step_period) > 1e-4
    assert run.step_change(lag=2) < 1e-6


def test_falls_are_outcomes_not_exceptions():
    backwards = simulate(GOSWAMI, [-0.3, 0.3, 0.3, 0.0], 5)
    assert backwards.outcome is Outcome.FELL_BACKWARDS and not backwards.steps
    # Too fast for the swing leg: the stance leg topples forwards.
    forwards = simulate(GOSWAMI, [-0.2, 0.2, 4.0, 4.0], 5)
    assert forwards.outcome in (Outcome.FELL_HIP, Outcome.NO_HEEL_STRIKE)
    assert forwards.fell
    short = SimulationSettings(max_step_time=0.5)
    state = simulate(GOSWAMI, steps=10).final_state
    timed_out = simulate(GOSWAMI, state, 3, settings=short)
    assert timed_out.outcome is Outcome.NO_HEEL_STRIKE


def test_a_walker_at_rest_falls_the_way_gravity_starts_it():
    """At rest, the stance leg 0.05 rad past the slope's normal on a 3 deg slope (the hip
    5.9 deg ahead of the foot, the swing leg hanging): gravity starts it forwards and it falls
    on its hip; it was reported as rolling backwards, before anything was integrated (a new
    user's trial; `basin`'s batched walk said it falls on its hip).  At rest 0.2 rad behind
    (8.5 deg behind the vertical) it does roll backwards; started slowly backwards from the
    pose ahead, it turns and falls forwards (below)."""
    ahead = simulate(GOSWAMI, [0.05, 0.0, 0.0, 0.0], 2)
    assert ahead.outcome is Outcome.FELL_HIP and not ahead.steps
    assert simulate(GOSWAMI, [-0.2, 0.0, 0.0, 0.0], 2).outcome is Outcome.FELL_BACKWARDS
    assert simulate(GOSWAMI, [0.05, 0.0, -0.1, 0.0], 2).outcome is Outcome.FELL_HIP


def test_a_stance_leg_rotating_backwards_is_followed_until_gravity_turns_it():
    """From (0.2, -0.2, -0.5, 0) on 3 deg the stance leg rotates backwards, but its hip is
    ahead of the foot: gravity turns it forwards at 0.1316 s and it falls on its hip at
    0.946 s (a second new user's own Lagrangian integration: about 0.13 and 0.95 s).  It was
    reported as rolling backwards before anything was integrated.  The reversal time is
    checked here against scipy's DOP853 on the same equations with its own event location."""
    from scipy.integrate import solve_ivp

    run = simulate(GOSWAMI, [0.2, -0.2, -0.5, 0.0], 3, record=True)
    assert run.outcome is Outcome.FELL_HIP and not run.steps
    times, states = np.array(run.trajectory.time), np.array(run.trajectory.state)
    assert np.all(np.diff(times) >= 0)
    turn = int(np.flatnonzero(states[:, 2] >= 0)[0])
    integ = StepIntegrator(WalkerModel(GOSWAMI), 0, SimulationSettings())
    ode, seg = integ.functions.ode[integ.phases.kinds[0]], integ.phases.segments[0]

    def rates(t, x):
        return np.array(ode(x, integ.body, seg), dtype=float).ravel()

    def reverses(t, x):
        return x[2]
    reverses.terminal, reverses.direction = True, 1
    reference = solve_ivp(rates, (0, 1), [0.2, -0.2, -0.5, 0.0], method="DOP853", rtol=1e-12, atol=1e-12,
                          events=reverses)
    assert times[turn] == pytest.approx(reference.t_events[0][0], abs=1e-9)
    assert times[turn] == pytest.approx(0.1316, abs=1e-4) and times[-1] == pytest.approx(0.946, abs=1e-3)
    behind = simulate(GOSWAMI, [-0.3, 0.3, -0.3, 0.0], 3)
    assert behind.outcome is Outcome.FELL_BACKWARDS and "its hip reached the slope behind the foot" in \
        behind.message


def test_simulate_command_json(capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    csv_path = tmp_path / "steps.csv"
    assert main(["simulate", "problems/goswami.toml", "--steps", "3", "--json", "--csv", str(csv_path),
                 "--set", "slope_deg=3.5"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["outcome"] == "walked" and len(out["steps"]) == 3
    step = out["steps"][0]
    for key in ("step_period", "interleg_angle", "step_length", "velocity", "energy",
                "hindfoot_length_used", "forefoot_length_used", "interleg_length", "stance_leg"):
        assert key in step
    assert 0.3 < step["interleg_angle"] < 1.0  # radians, not degrees
    assert csv_path.read_text().splitlines()[0].startswith("stance_leg,step_period,interleg_angle")
    assert "casadi" in out["versions"]


def test_simulate_command_with_state(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["simulate", "problems/goswami.toml", "--steps", "2", "--state",
                 "-0.2710287,0.2710287,1.0923836,0.3773739", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["steps"][0]["state_start"] == pytest.approx([-0.2710287, 0.2710287, 1.0923836, 0.3773739])
    assert out["steps"][0]["step_period"] == pytest.approx(0.7343, abs=1e-3)


@pytest.mark.parametrize("options, fragment", [
    ({"steps": -1}, "steps = -1: must be a whole number >= 0"),
    ({"steps": 2.5}, "steps = 2.5"),
    ({"steps": True}, "steps = True"),
    ({"stance": 2}, "stance = 2: the index of a leg, 0 or 1"),
])
def test_simulate_refuses_a_count_or_leg_it_cannot_take(options, fragment):
    """The library says what the command line says (which refuses --steps 0)."""
    problem = load(ROOT / "problems" / "goswami.toml")
    with pytest.raises(ValueError, match=fragment):
        simulate(problem, **{"steps": 1, **options})
    assert simulate(problem, steps=0).steps == ()


def test_default_start_from_the_cache_is_the_search_bit_for_bit(tmp_path, monkeypatch):
    """A later process reads the search's answer (hybrid.simulation.START_CACHE); a
    renamed problem shares it, another slope does not, and a switched-off cache searches."""
    import dataclasses

    from gaitopt.hybrid import simulation
    from gaitopt.hybrid.steps import SimulationSettings

    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(tmp_path))
    problem = load("rollover_gain08")
    settings = SimulationSettings()
    searched = simulation.search_default_start(problem, settings)
    simulation.default_start.cache_clear()
    first = simulation.default_start(problem)
    assert np.array_equal(first.state, searched.state) and first.walked is searched.walked
    assert len(list((tmp_path / "starts").glob("*.json"))) == 1

    searches = []
    monkeypatch.setattr(simulation, "search_default_start",
                        lambda *args: searches.append(args) or searched)
    simulation.default_start.cache_clear()   # as a new process
    renamed = dataclasses.replace(problem, name="another name", source="/elsewhere/x.toml")
    again = simulation.default_start(renamed)
    assert searches == [] and np.array_equal(again.state, searched.state) and again.walked
    (stored,) = (tmp_path / "starts").glob("*.json")
    stored.write_text(stored.read_text().replace('"state": [', '"state": [1.0, '))   # five numbers
    simulation.default_start.cache_clear()
    simulation.default_start(problem)
    assert len(searches) == 1
    simulation.default_start(dataclasses.replace(problem, slope=problem.slope + 1e-3))
    assert len(searches) == 2
    simulation.default_start.cache_clear()
    monkeypatch.setenv("GAITOPT_START_CACHE", "0")
    simulation.default_start(problem)
    assert len(searches) == 3
    simulation.default_start.cache_clear()


def test_a_heel_strike_just_after_the_swing_foot_emerges_is_found_within_one_scan_interval():
    """The mid amputee with a 28 cm prosthetic forefoot arc at prosthetic gain 1.8665 (an
    8-step gait of its continuation in the gain): the physiological swing foot rises out of
    its dip through the slope and strikes it some 0.5 ms later, both between two scan
    points 4.8 ms apart, where it is below the slope.  The scan missed the strike and the
    walk fell (the hip reached the slope); the guard's rate, rising at one scan point and
    falling at the next, now has its peak located, and above the slope the strike is found
    from it: the step period of a scan 64 times finer, on which both crossings are seen."""
    from gaitopt.hybrid.ground_contact import swing_foot_height

    problem = load("amputee_mid").with_values({"legs.prosthetic.foot.forefoot_arc": 0.28,
                                               "legs.prosthetic.foot.gain": 1.8665418})
    state = [-0.1127957682482926, 0.38278703313352036, 1.1729611857952476, 0.5323351055860029]
    run = simulate(problem, state, 1, stance=0, record=True)
    assert run.outcome is Outcome.WALKED and len(run.steps) == 1
    fine = simulate(problem, state, 1, stance=0, settings=SimulationSettings(scan_interval=1 / 4096))
    # The strike grazes (the foot descends at about 1 mm/s): its time is sensitive to 1e-12 m of height.
    assert run.steps[0].step_period == pytest.approx(fine.steps[0].step_period, abs=1e-7)
    times = np.array(run.trajectory.time)
    strike = run.steps[0].step_period
    before = [x for t, x in zip(times, run.trajectory.state) if strike - 1 / 64 * 0.31 < t < strike - 1e-12]
    # The last scan point before the strike is below the slope, like the one after it.
    assert swing_foot_height(problem, before[-1], 0) < 0


def test_a_swing_foot_dipping_through_the_slope_between_two_scan_points_strikes():
    """The mirror of the emergence above: the Goswami walker from a perturbed post-impact
    state whose swing leg barely reaches the slope ahead (found by comparing coarse and fine
    scans over 400 random states).  On a scan grid of a quarter pendulum time the swing foot
    is above the slope at the scan points on both sides of its dip through it: the scan
    missed the strike and the walk fell.  The guard's trough, falling at one scan point and
    rising at the next, is now located, and below the slope the strike is found before it:
    the step period of a scan 256 times finer."""
    from gaitopt.hybrid.ground_contact import swing_foot_height

    problem = load("goswami")
    state = [-0.3323962832110594, 0.236867347409803, 1.0707704859654716, -0.095001862623045]
    coarse = SimulationSettings(scan_interval=1 / 4)
    run = simulate(problem, state, 1, settings=coarse, record=True)
    assert run.outcome is Outcome.WALKED and len(run.steps) == 1
    fine = simulate(problem, state, 1, settings=SimulationSettings(scan_interval=1 / 1024))
    assert run.steps[0].step_period == pytest.approx(fine.steps[0].step_period, abs=1e-10)
    strike = run.steps[0].step_period
    times = np.array(run.trajectory.time)
    before = [x for t, x in zip(times, run.trajectory.state) if t < strike - 1e-12]
    assert swing_foot_height(problem, before[-1], 0) > 0
    # The scan point after the strike, had the stance gone on through it, is above the slope too.
    h = times[1] - times[0]   # the trajectory holds the scan points
    after = (math.floor(strike / h) + 1) * h
    through, _ = integrate_stance(problem, state, after)
    assert through.time[-1] == pytest.approx(after) and swing_foot_height(problem, through.state[-1], 0) > 0


@pytest.fixture(scope="module")
def goswami_state():
    problem = load("goswami")
    return problem, np.array(gaitopt.solve(problem).state0)


@settings(max_examples=30, deadline=None)
@given(offset=st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4))
def test_the_first_step_does_not_depend_on_the_scan_grid(goswami_state, offset):
    """From post-impact states about the Goswami gait's (offsets up to 0.05 rad in the angles,
    0.3 and 0.5 rad/s in the rates), a scan grid of a quarter pendulum time (64 times the
    default's spacing) and one of 1/1024 give the same first step: its outcome, and its step
    period to CVODES' accuracy over it (the grids restart CVODES at other times: steps of 2 s
    differ by 1.3e-9 s).  Every event between two scan points of the coarse grid must be
    found as on the fine one, hidden crossings included: a missed one changes the outcome or
    moves the step's end by a good part of a scan interval."""
    problem, state0 = goswami_state
    state = state0 + np.array(offset) * [0.05, 0.05, 0.3, 0.5]
    coarse = simulate(problem, state, 1, settings=SimulationSettings(scan_interval=1 / 4))
    fine = simulate(problem, state, 1, settings=SimulationSettings(scan_interval=1 / 1024))
    assert coarse.outcome is fine.outcome
    if fine.steps:
        assert coarse.steps[0].step_period == pytest.approx(fine.steps[0].step_period, abs=1e-8)
