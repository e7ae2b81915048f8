"""The gait a walker falls into: the judgement of the walk from the default start.

Expected results and where they come from:
* the approach criterion on linear maps x' = y + M (x - y), where the walk follows
  the linearised return map exactly (analytic: it must pass), or runs away from a
  gait whose multipliers say it should come back (it must fail);
* persons of our own from Winter (2009, Table 4.1; tests/persons.py): what the
  walker settles into is checked by a long, independent event-resolved simulation
  from the same default start (CVODES at rtol 1e-12): its post-impact states repeat
  after K steps, and after no smaller K, to the simulator's accuracy, and the
  solved gait lies on that cycle; the aperiodic walk repeats with no period up to
  32 over thousands of steps; the fall happens where the walk falls.
"""

import math

import numpy as np
import pytest
from persons import TRIAL_AMPUTEE, person_text, trial_amputee, winter_problem

from gaitopt.hybrid.simulation import default_state, simulate
from gaitopt.hybrid.steps import SimulationSettings, Step
from gaitopt.model.problem import load
from gaitopt.periodic.attractor import AttractorKind, AttractorSettings, Walk, approach
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.settings import OrbitSettings

# ---------------------------------------------------------------------------
# The approach criterion on linear maps
# ---------------------------------------------------------------------------

class LinearGait:
    """A stand-in gait: a fixed point y of period 1 with return-map Jacobian M."""

    def __init__(self, y, monodromy):
        self.period, self.converged = 1, True
        self.monodromy = np.asarray(monodromy, dtype=float)
        self.spectral_radius = float(np.max(np.abs(np.linalg.eigvals(self.monodromy))))
        self.stable = self.spectral_radius < 1
        self.steps = (fake_step(y, "left"),)


def fake_step(state, stance) -> Step:
    return Step(stance, 1.0, 0.5, 0.5, 0.5, 0.5, 1.0, 0, 0, 0, 0, 0, 0, ("ankle",), (1.0,), tuple(state),
                tuple(state))


class FakeWalk(Walk):
    """A walk of given post-impact states (one leg, identical legs)."""

    def __init__(self, problem, states):
        super().__init__(problem, states[0], 0, SimulationSettings())
        self.states = [np.asarray(s, dtype=float) for s in states]
        self.stances = [0] * len(states)


GOSWAMI = load("goswami")
Y = np.array([-0.27, 0.27, 1.09, 0.38])


def linear_walk(monodromy, start, steps):
    states, x = [Y + start], Y + start
    for _ in range(steps):
        x = Y + np.asarray(monodromy) @ (x - Y)
        states.append(x)
    return states


def test_a_walk_that_follows_the_linearised_map_approaches():
    m = np.diag([0.6, -0.3, 0.1, 0.0])
    walk = FakeWalk(GOSWAMI, linear_walk(m, np.array([1e-3, -2e-3, 5e-4, 0]), 3))
    check = approach(LinearGait(Y, m), walk, AttractorSettings(window=3))
    assert check.ok and check.mismatch < 1e-12
    assert check.deviation == pytest.approx(np.max(np.abs(np.linalg.matrix_power(m, 3) @ [1e-3, -2e-3, 5e-4, 0])))


def test_a_walk_that_does_not_shrink_as_predicted_is_not_approaching():
    predicted = np.diag([0.6, -0.3, 0.1, 0.0])
    actual = np.diag([1.02, -0.3, 0.1, 0.0])          # runs away along the first direction
    walk = FakeWalk(GOSWAMI, linear_walk(actual, np.array([1e-3, 0, 0, 0]), 3))
    check = approach(LinearGait(Y, predicted), walk, AttractorSettings(window=3))
    assert not check.ok and check.mismatch > 0.25


def test_a_slow_drift_away_is_not_taken_for_a_slow_approach():
    # multipliers predict a slow approach (0.999); the walk drifts away as slowly: the
    # mismatch is small, but the deviation grows, so it is not approaching
    walk = FakeWalk(GOSWAMI, linear_walk(np.diag([1.001, 0, 0, 0]), np.array([1e-2, 0, 0, 0]), 3))
    check = approach(LinearGait(Y, np.diag([0.999, 0, 0, 0])), walk, AttractorSettings(window=3))
    assert check.mismatch < 0.25 and not check.ok


def test_an_unstable_gait_is_never_approached_unless_the_walk_is_on_it():
    m = np.diag([1.5, 0.2, 0.1, 0.0])
    gait = LinearGait(Y, m)
    off = FakeWalk(GOSWAMI, linear_walk(np.diag([0.5, 0.2, 0.1, 0]), np.array([1e-3, 0, 0, 0]), 3))
    assert not approach(gait, off, AttractorSettings()).ok
    on = FakeWalk(GOSWAMI, [Y] * 4)
    assert approach(gait, on, AttractorSettings()).ok


def test_too_short_a_walk_is_undecided():
    walk = FakeWalk(GOSWAMI, linear_walk(np.eye(4) * 0.5, np.full(4, 1e-3), 2))
    assert approach(LinearGait(Y, np.eye(4) * 0.5), walk, AttractorSettings(window=3)) is None


def test_recurrence_measures_the_change_over_a_period():
    # a two-point cycle: repeats after 2 steps, not after 1
    a, b = Y, Y + np.array([0.01, -0.01, 0.02, 0.0])
    walk = FakeWalk(GOSWAMI, [a, b] * 4)
    assert walk.recurrence(2) == 0.0
    assert walk.recurrence(1) == pytest.approx(0.02)
    assert math.isinf(FakeWalk(GOSWAMI, [a, b]).recurrence(2))   # too short


def test_attractor_settings_are_validated():
    for bad in (dict(max_steps=0), dict(window=0), dict(tracking_tol=0), dict(max_period=1.5)):
        with pytest.raises(ValueError):
            AttractorSettings(**bad)


# ---------------------------------------------------------------------------
# Persons from Winter's table, each checked by an independent long simulation
# ---------------------------------------------------------------------------

def recurrences(problem, steps):
    """Post-impact states of an independent simulation from the default start, and
    their largest change over each lag K (over the last 2K steps), K = 1..32."""
    run = simulate(problem, default_state(problem), steps)
    assert run.outcome.name == "WALKED" and len(run.steps) == steps
    states = np.array([s.state_after for s in run.steps])
    change = {k: float(np.max(np.abs(states[-2 * k:] - states[-3 * k:-k]))) for k in range(1, 33)}
    return states, change


PERSONS = {
    # (mass kg, height m, slope deg, prosthesis kg): the period it settles into
    "able, 70 kg, 1.75 m, 2 deg": ((70, 1.75, 2.0, None), 1),
    "able, 50 kg, 1.55 m, 2 deg: its step period-doubles": ((50, 1.55, 2.0, None), 2),
    "transtibial, 45 kg, 1.50 m, 1.5 deg: a stride": ((45, 1.50, 1.5, 1.4), 2),
    "transtibial, 85 kg, 1.85 m, 2 deg: its stride period-doubles": ((85, 1.85, 2.0, 1.4), 4),
}


@pytest.mark.parametrize("case", list(PERSONS))
def test_persons_settle_into_the_period_a_long_simulation_shows(case):
    (mass, height, slope, prosthesis), period = PERSONS[case]
    problem = winter_problem(mass, height, slope, prosthesis)
    gait = solve(problem)
    attractor = gait.attractor
    assert attractor.kind is AttractorKind.PERIODIC and attractor.period == period
    assert gait.converged and gait.stable and gait.walked and gait.period == period
    assert gait.verification_error < 1e-8
    # the independent check: the walk repeats after `period` steps and after no smaller one
    states, change = recurrences(problem, 400)
    assert change[period] < 1e-8
    allowed = [k for k in range(1, period) if period % k == 0 and (problem.identical_legs or k % 2 == 0)]
    assert all(change[k] > 1e-4 for k in allowed)
    # and the solved gait is that cycle
    cycle = np.array([s.state_start for s in gait.steps])
    distance = max(float(np.min(np.max(np.abs(states[-period:] - point), axis=1))) for point in cycle)
    assert distance < 1e-7
    if period != (1 if problem.identical_legs else 2):
        natural = gait.natural_gait
        assert natural is not None and natural.converged and not natural.stable and natural.walked is False


def test_a_light_amputee_does_not_settle():
    problem = winter_problem(50, 1.55, 2.5, 1.4)
    gait = solve(problem, OrbitSettings(attractor=AttractorSettings(max_steps=600)))
    assert gait.attractor.kind is AttractorKind.APERIODIC and gait.attractor.period is None
    assert gait.attractor.steps_simulated == 600
    # the natural-period stride exists, is unstable, and the walker does not walk it
    assert gait.converged and gait.period == 2 and not gait.stable and gait.walked is False
    # independently: over 2000 steps no period up to 32 repeats
    _, change = recurrences(problem, 2000)
    assert min(change[k] for k in range(2, 33, 2)) > 1e-4


def test_a_walk_too_short_to_tell_is_undetermined_not_aperiodic():
    """A K-step recurrence needs 2K steps of walk: `--max-steps 2` called the Goswami walker
    aperiodic ("no gait of up to 32 steps attracts its walk of 2 steps") and said it does
    not walk its gait, which it settles into by its third step (a new user's trial).  The
    light amputee, which does not settle (above), is undetermined after 63 steps and
    aperiodic after 64."""
    short = solve(GOSWAMI, OrbitSettings(attractor=AttractorSettings(max_steps=2)))
    assert short.attractor.kind is AttractorKind.UNDETERMINED and short.walked is None
    assert short.converged and short.period == 1 and short.attractor.steps_simulated == 2
    assert "a walk of 2 steps tells gaits of up to 1 step only" in short.attractor.reason
    assert "more steps may settle it, and 64 or more rule out every period" in short.attractor.reason
    settled = solve(GOSWAMI, OrbitSettings(attractor=AttractorSettings(max_steps=3)))
    assert settled.attractor.kind is AttractorKind.PERIODIC and settled.walked is True
    light = winter_problem(50, 1.55, 2.5, 1.4)
    for max_steps, kind in ((63, AttractorKind.UNDETERMINED), (64, AttractorKind.APERIODIC)):
        gait = solve(light, OrbitSettings(attractor=AttractorSettings(max_steps=max_steps)))
        assert gait.attractor.kind is kind and gait.attractor.steps_simulated == max_steps
        # Its stride is unstable: never walked, whatever the walk's length.
        assert not gait.stable and gait.walked is False


def test_an_amputee_who_falls_is_told_so():
    problem = winter_problem(70, 1.75, 3.0, 1.4)
    gait = solve(problem)
    attractor = gait.attractor
    assert attractor.kind is AttractorKind.FALLS
    run = simulate(problem, default_state(problem), 20)
    assert run.fell and attractor.fell_at_step == len(run.steps) + 1
    assert f"in step {attractor.fell_at_step}" in attractor.sentence()
    assert gait.walked is False


def test_a_coexisting_gait_is_reported_beside_the_attractor():
    # Goswami at 3.9 deg: the period-1 gait is stable, but the default start lies in the
    # basin of a stable 3-step gait (the simulation repeats every 3 steps)
    problem = load("goswami", {"slope_deg": 3.9})
    gait = solve(problem)
    assert gait.period == 3 and gait.walked and gait.stable
    assert gait.natural_gait.period == 1 and gait.natural_gait.stable and gait.natural_gait.walked is False
    _, change = recurrences(problem, 200)
    assert change[3] < 1e-10 and change[1] > 1e-2


def test_a_forced_period_is_judged_against_the_walk():
    problem = winter_problem(85, 1.85, 2.0, 1.4)
    stride = solve(problem, OrbitSettings(period=2))
    assert stride.converged and not stride.stable
    assert stride.walked is False and stride.attractor.period == 4
    eight = solve(problem, OrbitSettings(period=8))     # the 4-step gait walked twice
    assert eight.stable and eight.walked is True


def test_the_common_case_is_decided_after_a_few_steps(goswami_gait):
    # the natural gait is stable and the default start approaches it: no long walk
    gait = goswami_gait
    assert gait.attractor.period == 1 and gait.walked and gait.attractor.steps_simulated <= 8


def test_a_gait_is_judged_by_its_orbit_not_by_where_its_cycle_starts():
    # just past the third doubling of Goswami's walker the period-8 gait is walked; the
    # same gait started at each point of its cycle is the same orbit, and walked
    problem = load("goswami", {"slope_deg": 5.0134})
    gait = solve(problem, OrbitSettings(period=8, attractor=None))
    assert gait.stable
    from gaitopt.periodic.orbit import judge, solve_from_steps

    settings = OrbitSettings(attractor=None)
    for shift in (0, 3, 5):
        steps = list(gait.steps[shift:]) + list(gait.steps[:shift])
        shifted = solve_from_steps(problem, steps, settings)
        assert judge(shifted).walked is True


def test_a_fall_after_the_steps_shrank_to_the_minimum_gap_says_so():
    """On level ground the Goswami walker runs down: after 837 steps its step is 0.02001 m,
    the minimum heel-strike gap (2 % of the leg), and the next touchdown is no heel strike,
    so the walk 'falls' (a new user's trial found only 'the hip reached the slope').  Here
    a real walk's last step is shortened to that length; a walk of ordinary steps keeps the
    plain words."""
    from dataclasses import replace

    from gaitopt.hybrid.steps import Outcome

    walk = Walk(GOSWAMI, default_state(GOSWAMI), 0, SimulationSettings())
    walk.extend(3)
    walk.outcome, walk.ending = Outcome.FELL_HIP, Outcome.FELL_HIP.value
    assert walk.fall_words() == "in step 4 (the hip reached the slope)"
    walk.steps[-1] = replace(walk.steps[-1], interleg_length=0.02001)
    words = walk.fall_words()
    assert words.startswith("in step 4 (the hip reached the slope), after its steps had shrunk to 0.02001 m between the feet")
    assert "minimum heel-strike gap of 0.02 m" in words


def test_the_stable_gait_asked_for_is_found_where_the_default_start_misses_its_basin(tmp_path, capsys):
    """A new user's amputee from height and mass (1.785 m, 82 kg): the walk from the default
    start falls in step 5, and the stride from its first steps is unstable (spectral radius
    2.57), while continuation in height passes a stable stride there (0.978), which a walk
    from its own state keeps.  `--period 2 --gait stable` returns that one (not walked), and
    so does the plain solve, of the natural period 2 (another trial: the two answered
    different gaits)."""
    person = trial_amputee(1.785)
    natural = solve(person)
    assert natural.attractor.kind is AttractorKind.FALLS and natural.stable and natural.walked is False
    stable = solve(person, period=2)
    assert np.max(np.abs(stable.state0 - natural.state0)) < 1e-9
    assert stable.converged and stable.stable and stable.walked is False
    assert stable.spectral_radius == pytest.approx(0.978, abs=1e-3)
    run = simulate(person, stable.state0, 20, stance=stable.stance0)
    assert len(run.steps) == 20 and not run.outcome.ended_early
    strides = np.array([step.state_start for step in run.steps[::2]], dtype=float)   # every stride's start
    assert np.max(np.abs(strides - stable.state0)) < 1e-6
    # the command says where to look
    from gaitopt.cli import main

    path = tmp_path / "amputee.toml"
    path.write_text(TRIAL_AMPUTEE.format(height=1.785))
    assert main(["solve", str(path), "--gait", "short"]) == 0
    out = capsys.readouterr().out
    assert "the walker does NOT walk it" in out and "candidate starts" not in out
    assert main(["solve", str(path)]) == 0
    assert "period-2 gait, stable (spectral radius 0.97" in capsys.readouterr().out


def test_an_unstable_answer_where_the_walk_falls_says_no_candidate_start_leads_to_a_stable_gait(tmp_path, capsys):
    """An outside checker's amputee (Winter, 1.75 m, 75 kg, a 1.6 kg prosthesis): the walk from
    the default start falls in step 1 and the only period-2 stride found is strongly unstable
    (spectral radius 436, which the checker's own finite-difference model reproduced).  The
    plain solve searched the candidate starts for a stable one, so the command says that none
    was found rather than pointing to a search it already made."""
    from gaitopt.cli import main

    path = tmp_path / "amputee.toml"
    path.write_text(person_text("height = 1.75\nmass = 75.0", "prosthesis_mass = 1.6"))
    assert main(["solve", str(path)]) == 0
    out = capsys.readouterr().out
    assert "period-2 gait, UNSTABLE (spectral radius 436.1" in out
    assert "(none of the default state's candidate starts leads to a stable period-2 gait)" in out
