"""Periodic gaits by multiple shooting: agreement with simulation, exact Floquet
multipliers, the simplest walking model, unequal legs, invariants, failure reports.

Expected numbers and where they come from:
* the gait a long simulation settles to (gaitopt's independent event-resolved
  simulator, CVODES at rtol 1e-12);
* Floquet multipliers: central differences (h = 1e-4) of the return map computed
  by that simulator: truncation O(h^2) ~ 1e-7, rounding 1e-11 / h = 1e-7;
* the simplest walking model at slope 0.009 (Garcia, Chatterjee, Ruina and
  Coleman 1998, J. Biomech. Eng. 120:281): long-period gait theta* = 0.2003109,
  stable, multipliers -0.190 +- 0.557i and ~0; short-period gait theta* = 0.1939374,
  unstable (published for massless legs; ours are 1e-5 of the hip mass, which
  shifts them by O(1e-5));
* the cost of transport of any passive periodic gait is sin(slope): the energy
  the impacts dissipate is the potential energy released by descending.
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from gaitopt.cli import main
from gaitopt.hybrid.simulation import simulate
from gaitopt.model.problem import from_dict, load
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.guesses import Guess
from gaitopt.periodic.orbit import solve, solve_from_guess, solve_near
from gaitopt.periodic.settings import GaitChoice, GaitError, OrbitSettings, SolveMethod
from gaitopt.periodic.shooting import reduced_multipliers

ROOT = Path(__file__).resolve().parents[2]
GOSWAMI = load(ROOT / "problems" / "goswami.toml")
ROLLOVER = load(ROOT / "problems" / "rollover_gain08.toml")
SIMPLEST = load(ROOT / "problems" / "simplest_walker.toml")


def unequal(problem):
    """One leg 25 % lighter with its centre of mass moved 10 cm up the leg."""
    raw = dict(problem.raw)
    leg = raw.pop("leg")
    raw["legs"] = {"physiological": leg,
                   "prosthetic": dict(leg, mass=0.75 * leg["mass"], com_from_ankle=leg["com_from_ankle"] + 0.1)}
    return from_dict(raw, source="<unequal>")


def test_goswami_gait_equals_the_settled_simulation(goswami_gait):
    gait = goswami_gait
    assert gait.converged and gait.period == 1
    run = simulate(GOSWAMI, steps=200)
    assert run.step_change() < 1e-10
    assert np.max(np.abs(run.final_state - gait.state0)) < 1e-9
    assert gait.steps[0].step_period == pytest.approx(run.steps[-1].step_period, abs=1e-9)
    assert gait.verification_error < 1e-8
    assert gait.integration_error < 1e-10


def finite_difference_multipliers(gait, h=1e-4):
    """Multipliers of the return map differenced through the independent simulator."""
    def return_map(y):
        run = simulate(gait.problem, y, gait.period, stance=gait.stance0)
        assert len(run.steps) == gait.period
        return run.final_state

    jac = np.zeros((4, 4))
    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        jac[:, i] = (return_map(gait.state0 + e) - return_map(gait.state0 - e)) / (2 * h)
    model = WalkerModel(gait.problem)
    stance = gait.stance0
    first = gait.system.plan[0].phases[0]
    flow = np.array(model.functions(stance).ode[first.kind](
        gait.state0, model.body(stance), model.phases(stance).segments[first.phase]), dtype=float).ravel()
    # the flow direction is the structural null vector of the return map
    assert np.linalg.norm(jac @ flow) < 1e-5 * np.linalg.norm(jac) * np.linalg.norm(flow)
    return reduced_multipliers(jac, flow)


def sorted_multipliers(values):
    return sorted(values, key=lambda v: (round(abs(v), 6), v.imag))


@pytest.mark.parametrize("problem, slope, stable", [
    (GOSWAMI, 3.0, True),
    (GOSWAMI, 4.5, False),   # beyond the first period doubling (between 4.0 and 4.5 deg)
    (ROLLOVER, 2.0, True),
])
def test_floquet_multipliers_match_finite_differences(problem, slope, stable):
    gait = solve(problem.with_values({"slope_deg": slope}), OrbitSettings(period=1))
    assert gait.converged
    assert gait.stable is stable
    exact = sorted_multipliers(gait.floquet_multipliers)
    numeric = sorted_multipliers(finite_difference_multipliers(gait))
    assert len(exact) == 3
    for a, b in zip(exact, numeric):
        assert abs(a - b) < 1e-5
    if not stable:
        assert min(v.real for v in exact if abs(v.imag) < 1e-12) < -1  # period doubling: through -1


def test_unstable_gait_is_returned_past_the_period_doubling_when_asked_for():
    problem = GOSWAMI.with_values({"slope_deg": 5.0})
    gait = solve(problem, OrbitSettings(period=1))
    assert gait.converged and not gait.stable
    assert gait.spectral_radius > 1
    # the walker itself does not keep this gait, and the judgement says so
    run = simulate(problem, steps=300)
    assert run.step_change(lag=1) > 1e-3
    assert gait.walked is False and gait.attractor.period == 4


def test_the_text_of_an_unstable_gait_says_it_has_no_sensitivity_norm(capsys):
    """The norm of an unstable gait is inf in Python and null in JSON; the text says why
    there is none (it printed 'inf', found by a new user's trial)."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:   # a degenerate candidate root's zero-time step warned
        warnings.simplefilter("always")
        code = main(["solve", "goswami", "--set", "slope_deg=5", "--gait", "short"])
    out = capsys.readouterr().out
    assert code == 0 and "UNSTABLE" in out and not [w for w in caught if issubclass(w.category, RuntimeWarning)]
    assert "gait sensitivity norm: none, the gait is unstable" in out and "norm: inf" not in out


def test_simplest_walking_model_gaits():
    long = solve(SIMPLEST)
    assert long.converged and long.stable
    theta = -long.state0[0]
    assert theta == pytest.approx(0.2003109, abs=1e-4)
    pair = [v for v in long.floquet_multipliers if abs(v.imag) > 1e-6]
    assert len(pair) == 2
    assert pair[0].real == pytest.approx(-0.190, abs=2e-3)
    assert abs(pair[0].imag) == pytest.approx(0.557, abs=2e-3)
    short = solve(SIMPLEST, OrbitSettings(gait=GaitChoice.SHORT))
    assert short.converged and not short.stable
    assert -short.state0[0] == pytest.approx(0.1939374, abs=1e-4)
    assert short.step_period < long.step_period
    assert solve(SIMPLEST, OrbitSettings(gait=GaitChoice.LONG)).state0 == pytest.approx(long.state0, abs=1e-10)


def test_a_forced_period_chooses_among_shorter_gaits_walked_over_too():
    """The short 1-step gait walked twice is a 2-step gait, the shortest one: two simulated
    steps from a candidate start diverge from it (multiplier 4), so it came only from its
    own period (the long gait was returned twice)."""
    short, long = (solve(SIMPLEST, OrbitSettings(gait=choice)) for choice in (GaitChoice.SHORT, GaitChoice.LONG))
    for choice, one_step in ((GaitChoice.SHORT, short), (GaitChoice.LONG, long)):
        gait = solve(SIMPLEST, OrbitSettings(period=2, gait=choice))
        assert gait.converged and gait.period == 2 and gait.least_period == 1
        assert [s.stance_leg for s in gait.steps] == ["left", "right"]
        assert [s.step_period for s in gait.steps] == pytest.approx([one_step.step_period] * 2, rel=1e-9)
        assert max(abs(gait.floquet_multipliers)) == pytest.approx(one_step.spectral_radius ** 2, rel=1e-6)


@pytest.mark.parametrize("period", [5, 8])
def test_a_gait_walked_over_is_verified_over_its_own_steps(period):
    """A second trial: `--period 8 --gait short` still gave the long gait: the short gait's
    8-step copy missed the verification by rho^8 times its rounding (rho = 4 a step)
    against the absolute verify_tol.  A d-step gait walked K / d times over is verified
    over its d steps, and its K-step copy is the short gait with the multipliers' powers."""
    short = solve(SIMPLEST, OrbitSettings(gait=GaitChoice.SHORT))
    gait = solve(SIMPLEST, OrbitSettings(period=period, gait=GaitChoice.SHORT))
    assert gait.converged and gait.least_period == 1 and gait.verification_error < 1e-10
    assert [s.step_period for s in gait.steps] == pytest.approx([short.step_period] * period, rel=1e-9)
    assert gait.spectral_radius == pytest.approx(short.spectral_radius ** period, rel=1e-6)


def test_a_forced_period_of_a_stride_walked_twice_is_that_stride():
    """A new user's trial: `solve amputee_mid --period 4 --gait short` said the stride had
    period-doubled: the 4-step solution from four simulated steps (a mesh for each) repeats
    only to 4e-8 beside its multiplier near 1, above the repeat tolerance.  The 2-step
    stride solved on one repeated mesh is that gait, and it repeats."""
    gait = solve(load(ROOT / "problems" / "amputee_mid.toml"), OrbitSettings(period=4, gait=GaitChoice.SHORT))
    assert gait.converged and gait.period == 4 and gait.least_period == 2
    assert gait.walked and gait.attractor.period == 2


def test_unequal_legs_walk_a_period_two_gait():
    problem = unequal(GOSWAMI)
    gait = solve(problem, OrbitSettings(period=2))
    assert gait.converged and gait.period == 2
    a, b = gait.steps
    assert [a.stance_leg, b.stance_leg] == ["physiological", "prosthetic"]
    assert abs(a.step_period - b.step_period) > 1e-3
    assert abs(a.interleg_angle - b.interleg_angle) > 1e-3
    assert gait.cost_of_transport == pytest.approx(math.sin(problem.slope), rel=1e-9)
    with pytest.raises(GaitError, match="period must|even number of steps"):
        solve(problem, OrbitSettings(period=1))


@pytest.mark.parametrize("problem", [GOSWAMI, ROLLOVER, SIMPLEST], ids=["point", "rollover", "simplest"])
def test_cost_of_transport_is_sin_slope(problem):
    gait = solve(problem)
    assert gait.converged
    # holds to the accuracy of the shooting integration (about 1e-11)
    assert gait.cost_of_transport == pytest.approx(math.sin(problem.slope), rel=1e-9)


def test_same_problem_twice_gives_the_same_numbers_bit_for_bit():
    first, second = solve(ROLLOVER).to_dict(), solve(ROLLOVER).to_dict()
    first.pop("solve_time_s")
    second.pop("solve_time_s")
    assert json.dumps(first) == json.dumps(second)


def test_both_methods_find_the_same_gait():
    newton = solve(ROLLOVER, OrbitSettings(method=SolveMethod.NEWTON))
    ipopt = solve(ROLLOVER, OrbitSettings(method=SolveMethod.IPOPT))
    assert newton.method == "newton" and ipopt.method == "ipopt"
    assert np.max(np.abs(newton.state0 - ipopt.state0)) < 1e-10


def test_warm_resolve_reuses_the_shooting_system(goswami_gait):
    gait = goswami_gait
    steeper = GOSWAMI.with_values({"slope_deg": 3.2})
    warm = solve_near(gait, steeper)
    cold = solve(steeper)
    assert warm.converged and warm.system is gait.system
    assert np.max(np.abs(warm.state0 - cold.state0)) < 1e-9


def test_a_root_that_is_not_a_gait_is_not_reported_as_one(goswami_gait):
    """Standing still (legs vertical) solves the shooting equations but is no walk."""
    gait = goswami_gait
    standing = gait.z.copy()
    standing[:4] = [-GOSWAMI.slope, -GOSWAMI.slope, 0.0, 0.0]
    standing[4:-1] = np.tile([-GOSWAMI.slope, -GOSWAMI.slope, 0.0, 0.0], (len(standing[4:-1]) // 4))
    result = solve_from_guess(GOSWAMI, Guess(gait.system.plan, standing, "test"),
                              OrbitSettings(method=SolveMethod.NEWTON))
    assert result.residual < 1e-11  # the equations hold ...
    assert not result.converged     # ... but the simulation check rejects it
    assert "simulation" in result.reason


def test_no_gait_is_reported_not_raised():
    level = GOSWAMI.with_values({"slope_deg": 0.0})
    gait = solve(level)
    assert not gait.converged
    assert gait.reason and gait.status


def test_solve_command_json(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["solve", "problems/rollover_gain08.toml", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("converged", "status", "residual", "period", "steps", "floquet_multipliers",
                "stable", "state0"):
        assert key in out
    assert out["converged"] is True and out["period"] == 1
    step = out["steps"][0]
    for key in ("step_period", "interleg_angle", "step_length", "velocity", "energy", "stance_leg",
                "hindfoot_length_used", "forefoot_length_used", "rollover_arc_used", "interleg_length"):
        assert key in step
    assert all(len(pair) == 2 for pair in out["floquet_multipliers"])
    assert len(out["state0"]) == 4


def test_solve_command_failure_exits_1(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["solve", "problems/goswami.toml", "--set", "slope_deg=0", "--json"]) == 1
    captured = capsys.readouterr()
    out = json.loads(captured.out)      # strict JSON: no NaN or Infinity
    assert out["converged"] is False and out["reason"] and out["status"] and out["residual"] is None
    assert captured.err.count("\n") == 1 and captured.err.startswith("gaitopt: error:")
    assert main(["solve", "problems/goswami.toml", "--set", "slope_deg=0"]) == 1
    err = capsys.readouterr().err
    # one line: what was asked, what the walk did, and the solver's real status
    assert err.count("\n") == 1 and "no period-1 gait" in err and "the walk from the default start falls" in err
    assert "(solver status: no gait found)" in err


def test_solve_command_refuses_odd_period_for_different_legs(capsys, tmp_path):
    problem = tmp_path / "amputee.toml"
    problem.write_text("""
slope_deg = 3.0
hip_mass = 10.0
[legs.physiological]
mass = 5.0
length = 1.0
com_from_ankle = 0.5
[legs.prosthetic]
mass = 3.75
length = 1.0
com_from_ankle = 0.6
""")
    assert main(["solve", str(problem), "--period", "1"]) == 2
    err = capsys.readouterr().err
    assert "even number of steps" in err and "Traceback" not in err


@pytest.mark.long
def test_bench_reports_comparisons(monkeypatch):
    """The benchmark's JSON shape (timings themselves are not asserted)."""
    import gaitopt.studies.bench as bench

    monkeypatch.setattr(bench, "_timed", lambda fn, repeats: (1.0, fn()))   # one run each
    report = bench.run_benchmarks(quick=True)
    for case in report["cases"]:
        assert {"name", "direct_s", "baseline_s", "ratio"} <= set(case)
    solves = [c for c in report["cases"] if c["name"].startswith("periodic gait")]
    assert solves and all(c["converged"] and c["same_gait_to"] < 1e-8 for c in solves)
    (native,) = [c for c in report["cases"] if c["name"].startswith("two pivot-model steps")]
    assert native["same_state_bit_for_bit"]


def test_a_borderline_verification_miss_is_not_called_unphysical(goswami_gait):
    """A miss within 100 x verify_tol (same phases) missed the tolerance; a gross miss is
    not a physical gait (a period-8 branch stopped at 1.04e-08 against 1e-8).  A miss up to
    BORDERLINE**2 x verify_tol is simulated again, finer (FINER), and that miss is the one
    reported; a grosser one is not."""
    from dataclasses import replace

    from gaitopt.periodic.gait import BORDERLINE, describe
    from gaitopt.periodic.shooting import SolverReport

    gait = goswami_gait
    coarse = gait.verification_error
    assert 0 < coarse < 1e-9
    report = SolverReport(gait.z, True, "converged", gait.residual, 1, "test")
    finer = describe(gait.problem, gait.system, report, replace(gait.settings, verify_tol=coarse / 10),
                     0.0).verification_error
    assert 0 < finer < coarse
    for tol, error, words, not_words in [
            (finer / 2, finer, "beyond the verification tolerance verify_tol", "not a physical"),
            (coarse / (10 * BORDERLINE**2), coarse, "the solution is not a physical gait", "borderline")]:
        again = describe(gait.problem, gait.system, report, replace(gait.settings, verify_tol=tol), 0.0)
        assert not again.converged and again.status == "verification failed"
        assert f"misses it by {error:.2e}" in again.reason and words in again.reason
        assert not_words not in again.reason and f"{tol:g}" in again.reason
    # A miss within 1 % of the tolerance is printed with the digits that show it beyond it.
    close = describe(gait.problem, gait.system, report, replace(gait.settings, verify_tol=finer / 1.001), 0.0)
    assert f"misses it by {finer:.6e}" in close.reason


def test_a_strongly_unstable_gait_is_verified_step_by_step(rollover):
    """Each step of the verification starts from its own solved state: the roll-over
    walker's 8-step gait at 7.2 deg (spectral radius about 7500, found on the slope branch's
    period-8 part) is verified, though one simulation of all 8 steps from its first state
    carries the integration error, growing like rho, to about 3e-7 (beyond the borderline
    1e-6 at 7.5 deg: continuation branches ended there in false verification failures)."""
    from dataclasses import replace

    problem = replace(rollover, slope=math.radians(7.2))
    gait = solve(problem, period=8)
    assert gait.converged, gait.reason
    assert gait.period == 8 and gait.spectral_radius > 1e3
    settings = gait.settings
    # The verification's number is the largest miss of a simulated step at its solved successor.
    misses = []
    for k, step in enumerate(gait.steps):
        run = simulate(problem, step.state_start, 1, stance=gait.plan[k].stance, settings=settings.simulation)
        following = gait.steps[(k + 1) % gait.period].state_start
        misses.append(float(np.max(np.abs(run.final_state - np.array(following)))))
    assert max(misses) == gait.verification_error < settings.verify_tol
    whole = simulate(problem, gait.state0, 8, stance=gait.stance0, settings=settings.simulation)
    assert [s.phases for s in whole.steps] == [s.phases for s in gait.steps]
    assert np.max(np.abs(whole.final_state - gait.state0)) > 10 * settings.verify_tol


@pytest.mark.parametrize("foot", [{"kind": "arc", "radius": 0.4, "hindfoot_arc": 0.0, "forefoot_arc": 0.0},
                                  {"kind": "rollover", "hindfoot_gain": 1.0, "forefoot_gain": 1.0,
                                   "hindfoot_length": 0.0, "forefoot_length": 0.0}], ids=["arc", "rollover"])
def test_feet_of_zero_length_solve_as_fast_as_point_feet(foot):
    """A foot whose segments all have zero length is a point foot: its gait is the point
    foot's, and Newton reaches it as quickly.  Its empty phases' durations sit at their
    bound 0 to rounding; a full Newton step past it by ~1e-19 used to halve every step
    from there on (9 iterations instead of 5, found by a new user's trial)."""
    leg = {"mass": 5.0, "length": 1.0, "com_from_ankle": 0.5}
    base = {"slope_deg": 3.0, "hip_mass": 10.0}
    point = solve(from_dict({**base, "leg": leg}, source="<point>"))
    zero = solve(from_dict({**base, "leg": {**leg, "foot": foot}}, source="<zero-length foot>"))
    assert point.converged and zero.converged
    assert abs(zero.steps[0].step_period - point.steps[0].step_period) < 1e-12
    assert np.max(np.abs(zero.state0 - point.state0)) < 1e-12
    assert zero.iterations <= point.iterations + 1


def test_the_verification_stops_a_step_that_outlasts_the_solved_step_period(goswami_gait):
    """A root whose heel strike the independent simulation does not reach within
    VERIFY_STEP_TIME times the solved step period is no gait, and its simulation stops
    there (it used to follow such a root's fall for up to max_step_time, 8.8 s of one
    drawn walker's failed solve).  Here: the Goswami gait with its durations halved, so
    the true heel strike comes after 2 / 1.5 of the limit."""
    from gaitopt.periodic.gait import VERIFY_STEP_TIME, describe
    from gaitopt.periodic.shooting import SolverReport

    gait = goswami_gait
    z = gait.z.copy()
    for durations in gait.system.duration_index:
        z[durations] *= 0.5
    report = SolverReport(z, True, "converged", 0.0, 1, "test")
    halved = describe(gait.problem, gait.system, report, gait.settings, 0.0)
    limit = VERIFY_STEP_TIME * 0.5 * gait.steps[0].step_period
    assert not halved.converged and halved.status == "verification failed"
    assert f"no heel strike within {VERIFY_STEP_TIME:g} times the solved step period, {limit:.3g} s" in halved.reason
    # The gait itself is verified as before: its heel strike comes at its own step period.
    again = describe(gait.problem, gait.system, SolverReport(gait.z, True, "converged", gait.residual, 1, "test"),
                     gait.settings, 0.0)
    assert again.converged and again.verification_error == gait.verification_error


@pytest.mark.long
def test_a_forced_period_finds_the_gait_the_natural_one_does():
    """A walker that falls from the default start in its third step, whose first two steps
    lead Newton and Ipopt nowhere (a tall amputee on an arc prosthetic foot, A4 limit):
    `solve` reaches its period-2 gait from the candidate starts, and so must the period-2
    solve asked for (`--period 2`, the symmetry solve's start), which used to stop at the
    failed guess.  Both are the same verified gait."""
    from persons import arc_amputee

    problem = arc_amputee(model="a4_limit")
    natural = solve(problem)
    assert natural.converged and natural.period == 2 and not natural.walked
    forced = solve(problem, OrbitSettings(period=2, attractor=None))
    assert forced.converged, forced.reason
    assert np.max(np.abs(forced.state0 - natural.state0)) < 1e-9


def test_a_choice_may_be_given_by_its_value(goswami):
    """solve(problem, method="newton") is solve(problem, method=SolveMethod.NEWTON); a value
    that is no choice is refused naming the choices."""
    assert OrbitSettings(method="newton", gait="long") == OrbitSettings(method=SolveMethod.NEWTON, gait=GaitChoice.LONG)
    assert solve(goswami, method="newton").method == "newton"
    with pytest.raises(GaitError, match="OrbitSettings.method = 'fast': one of 'auto', 'newton', 'ipopt'"):
        OrbitSettings(method="fast")


def test_the_candidate_search_reports_its_progress():
    """A solve that finds no gait spends up to a minute on its candidate starts; the
    command shows which one it is trying (`candidate_search_progress`)."""
    from gaitopt.periodic.orbit import candidate_search_progress, distinct_gaits

    said = []
    with candidate_search_progress(said.append):
        found = distinct_gaits(GOSWAMI, 1, OrbitSettings(), first_only=True)
    assert found and found[0].converged
    assert said[0] == "simulating the candidate starts"
    assert said[1].startswith("trying candidate start 1 of ") and int(said[1].rsplit(" ", 1)[1]) > 1
    before = len(said)
    distinct_gaits(GOSWAMI, 1, OrbitSettings(), first_only=True)   # outside it: nothing said
    assert len(said) == before


def test_a_gait_whose_steps_are_shorter_than_the_heel_strike_gap_is_said_to_be(goswami):
    """A new user's trial at 0.0001 deg: the walk's steps shrink towards the period-1 gait,
    whose swing foot lands 17 mm ahead of the stance foot, short of the 20 mm minimum
    heel-strike gap; `solve` said only that the walk did not settle (aperiodic).  The
    solution from the walk's last steps and why it is no gait are now said too."""
    from dataclasses import replace

    gait = solve(replace(goswami, slope=math.radians(1e-4)))
    assert not gait.converged
    assert "from the walk's last steps the shooting equations are solved" in gait.reason
    assert "below the minimum heel-strike gap of 0.02 m" in gait.reason


def test_a_leg_swinging_faster_than_the_pendulum_time_gets_a_finer_mesh(tmp_path, capsys):
    """An outside trial: legs whose centre of mass is at 0.99 of their length (the documented
    edge) swing at 20 rad/s, and the walk from the default start repeats a period-1 step of
    0.123 s to 4e-12; `solve` called it aperiodic.  The mesh, chosen in the pendulum time
    sqrt(L / g), gave that step one interval of two Runge-Kutta steps: the root missed the
    walk by 3e-3 and failed verification.  Where the interval maps' own error estimate can
    explain a miss, their steps are doubled until it cannot; the gait is then the walk's (its
    step period to 1e-9), and the command says, as `simulate` does, that its trailing foot
    would be driven into the slope at heel strike (exit 1)."""
    path = tmp_path / "hip_heavy_legs.toml"
    path.write_text("slope_deg = 3\nhip_mass = 10.0\n[leg]\nmass = 5.0\nlength = 1.0\ncom_from_ankle = 0.99\n")
    problem = load(path)
    gait = solve(problem)
    assert gait.converged and gait.walked and gait.period == 1 and gait.stable
    assert gait.integration_error < 1e-9 and gait.verification_error < 1e-8
    assert all(ph.rk_steps >= 16 for step in gait.plan for ph in step.phases)
    settled = simulate(problem, gait.state0, 30).steps[-1]
    assert settled.step_period == pytest.approx(gait.steps[0].step_period, abs=1e-9)
    assert not gait.ground_contact.walkable
    assert main(["solve", str(path)]) == 1
    captured = capsys.readouterr()
    assert "the walker settles into a period-1 gait" in captured.out
    assert "no walk of the model: just after a heel strike the trailing foot moves into the slope" in captured.err


def test_a_verified_gait_on_maps_less_accurate_than_verify_tol_is_solved_on_a_finer_mesh():
    """An outside trial: unequal legs, one with its centre of mass at 0.98 of its length (it
    swings fast): the stride passed the step-by-step verification (3.3e-9) on interval maps
    whose error estimate was 1.1e-8, and its state0 lay 4e-7 from the walk the simulation
    settles to from it (the steps' error amplified by the return map's conditioning).  Such a
    gait is solved again on finer meshes while that makes the estimate smaller; the walk from
    state0 now stays within verify_tol of it."""
    problem = from_dict({"name": "one leg's centre of mass near the hip", "slope_deg": 3.0, "hip_mass": 10.0,
                         "legs": {"a": {"mass": 5.0, "length": 1.0, "com_from_ankle": 0.5},
                                  "b": {"mass": 5.0, "length": 1.0, "com_from_ankle": 0.98}}})
    gait = solve(problem)
    assert gait.converged and gait.period == 2 and gait.stable
    assert gait.integration_error < 1e-8
    run = simulate(problem, gait.state0, 2 * 100, stance=gait.stance0)
    assert len(run.steps) == 200
    settled = np.array(run.steps[-1].state_after)
    assert np.max(np.abs(settled - gait.state0)) < 1e-8
