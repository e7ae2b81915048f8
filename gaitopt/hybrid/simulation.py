"""Event-resolved hybrid simulation of the rolling-foot walker.

Each step is a sequence of single-support phases (heel pivot, rolling on each
segment, toe pivot; see `feet`) that ends at heel strike.  Within a phase the
equations of motion are smooth and are integrated by CVODES (Adams, relative
and absolute tolerance 1e-12 by default).  Phase boundaries (the stance angle
reaching a control point's tangent angle) and heel strike are events: the
trajectory is scanned on a fine time grid for a sign change of each event
function, and the crossing is located by safeguarded Newton iteration in time,
each iterate integrated afresh from the last grid point (two 8th-order Runge-Kutta
steps with an error estimate, CVODES when it exceeds the tolerance:
`StepIntegrator.near`), so an event is found to the integrator's accuracy and no
integration step ever straddles a curvature jump of the roll-over shape.

Heel strike (assumption A1, scuffing ignored): the first downward zero of the
swing foot's height above the slope (the guard), the foot reaching the slope
from above, at which the swing foot's lowest point lies ahead of the stance
contact point by more than `min_heel_strike_gap` leg lengths.  The straight
swing leg passes through the slope near mid-stance: its foot dips below the
surface where the feet are side by side, and when the legs cross after
mid-stance it comes back up ahead of the stance foot.  Neither the dip nor the
emergence is a heel strike; with this rule both gaits of the simplest walking
model (Garcia et al. 1998) are found, the short-period one included, whose
swing foot emerges at a small inter-leg angle before striking at the large one.
An emergence and a strike within one scan interval leave the guard below the slope
at both scan points: where its rate rises at one and falls at the next, its peak is
located and, if above the slope, the strike is found from it.

A fall ends the run and is reported, never raised: the hip reaches the slope,
the stance leg stops and rolls backwards, or no heel strike happens within
`max_step_time`.  A step that starts with its stance leg rotating backwards (a state
given by hand, or an impact that reverses it) is followed on its phase until gravity
turns it forwards (`roll_back`), or it falls backwards.

(docs/theory/walker.md)"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

from gaitopt.base.user_cache import JsonCache
from gaitopt.hybrid.events import EVENT_FAILED, LEG_FLAT, PhaseEnd
from gaitopt.hybrid.integrator import StepIntegrator, run_phase
from gaitopt.hybrid.pivots import simulate_pivots
from gaitopt.hybrid.steps import (
    Outcome,
    Simulation,
    SimulationSettings,
    Step,
    Trajectory,
    check_state,
    heel_strike_loss,
    settled,
    step_record,
    wrap_angle,
)
from gaitopt.model.keys import ContactModel
from gaitopt.model.problem import Problem, require_problem
from gaitopt.model.walker import (
    EVENT_BACKWARDS,
    EVENT_BOUNDARY,
    EVENT_GUARD,
    EVENT_HIP,
    WalkerModel,
)


def simulate(problem: Problem, state=None, steps: int = 10, stance: int | None = None,
             settings: SimulationSettings | None = None, record: bool = False,
             until_change: float | None = None, lag: int = 1,
             step_time_limit: float | None = None) -> Simulation:
    """Simulate `steps` steps from a post-impact `state` (default: `default_state`).

    `stance` is the index of the leg that is stance in the first step (default:
    the problem's `first_stance`).  With `until_change`, stop early once the
    heel-strike state changes by less than that (max norm) over `lag` steps.
    `step_time_limit` (s), if shorter than `settings.max_step_time` x sqrt(L / g),
    is the longest a step may last before the run ends as NO_HEEL_STRIKE (the pivot
    model keeps the settings' limit).  Returns a `Simulation`; a fall ends it early
    with its `outcome`.
    """
    require_problem(problem, "simulate(problem)")
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 0:
        raise ValueError(f"simulate: steps = {steps!r}: must be a whole number >= 0")
    if stance not in (None, 0, 1):
        raise ValueError(f"simulate: stance = {stance!r}: the index of a leg, 0 or 1")
    settings = settings or SimulationSettings()
    model = WalkerModel(problem)
    stance = problem.first_stance if stance is None else stance
    x = check_state(default_state(problem) if state is None else state).copy()
    if problem.model is ContactModel.PIVOTS:
        return simulate_pivots(problem, x, steps, stance, settings, record, until_change, lag)
    trajectory = Trajectory() if record else None
    records: list[Step] = []
    t_total = 0.0

    def result(outcome, message=""):
        return Simulation(problem, tuple(records), outcome, x, stance, trajectory, message)

    for index in range(steps):
        integ = StepIntegrator(model, stance, settings)
        phase = integ.phases.index(x[0])
        visited, starts, durations, t_step = [phase], [x.copy()], [], 0.0
        t_limit = settings.max_step_time * integ.tau
        if step_time_limit is not None:
            t_limit = min(t_limit, step_time_limit)
        if trajectory is not None:
            trajectory.append(t_total, x, stance, phase, index)
        if rolls_backwards(integ, x, phase):
            # Followed until gravity turns it forwards again, within its phase; else a backward fall.
            back = roll_back(integ, x, phase, t_limit, trajectory, t_total, index)
            if back.kind is not None:
                return result(Outcome.FELL_BACKWARDS, back.message)
            t_step, x = back.time, back.state
        while True:
            end = run_phase(integ, x, phase, t_limit - t_step, True, trajectory, t_total + t_step, index)
            durations.append(end.time + (t_step if not durations else 0.0))   # the first, with any roll back
            t_step += end.time
            x = end.state
            if end.kind != EVENT_BOUNDARY:
                break
            phase = integ.next_phase(phase, x[0])
            visited.append(phase)
            starts.append(x.copy())
        if end.kind != EVENT_GUARD:
            return result({EVENT_HIP: Outcome.FELL_HIP, EVENT_BACKWARDS: Outcome.FELL_BACKWARDS,
                           None: Outcome.NO_HEEL_STRIKE, EVENT_FAILED: Outcome.INTEGRATION_FAILED}[end.kind],
                          end.message)
        segs = integ.phases.segments
        loss, x_plus = heel_strike_loss(model, stance, x, segs[phase])
        x_plus[:2] = wrap_angle(x_plus[:2])   # a swing leg that went round the hip is the same pose
        records.append(step_record(model, stance, starts[0], x, durations, segs[visited[0]],
                                   segs[visited[-1]], [integ.phases.names[k] for k in visited],
                                   visited, starts, loss, x_plus))
        t_total += t_step
        x = x_plus
        stance = 1 - stance
        if abs(x[0]) >= LEG_FLAT:   # the heel strike landed on a leg that lies on the slope: the hip is down
            return result(Outcome.FELL_HIP)
        if settled(records, until_change, lag):
            break
    return result(Outcome.WALKED)


def rolls_backwards(integ: StepIntegrator, x: np.ndarray, phase: int) -> bool:
    """Whether the stance leg rolls backwards from state x: it rotates backwards, or it is at
    rest and gravity starts it backwards (a walker at rest with its hip ahead of the foot
    falls forwards: a new user's trial found it reported as rolling backwards).  During a
    step the same fall is the stance rate's downward zero (EVENT_BACKWARDS)."""
    if x[2] != 0:
        return x[2] < 0
    kind = integ.phases.kinds[phase]
    rates = integ.functions.ode[kind](x, integ.body, integ.phases.segments[phase])
    return float(rates[2]) <= 0


def roll_back(integ: StepIntegrator, x: np.ndarray, phase: int, t_limit: float, trajectory, t_offset: float,
              index: int) -> PhaseEnd:
    """A stance leg that starts a step rotating backwards (`rolls_backwards`), followed on its
    phase until its rate turns forwards (kind None: the step goes on from `state` after
    `time`), or a backward fall (kind EVENT_BACKWARDS, with `message`): the hip reaches the
    slope behind, the contact rolls back past the start of its phase (the simulation follows
    a step's phases forwards only), or the step's time runs out."""
    h, n = integ.settings.scan_interval * integ.tau, integ.settings.scan_points
    start = integ.phases.boundaries[phase - 1] if phase > 0 else -LEG_FLAT
    t = 0.0

    def record(states, dt, upto, last=None):   # the scanned samples 1..upto, then `last` (time, state)
        if trajectory is None:
            return
        for j in range(1, upto + 1):
            trajectory.append(t_offset + t + j * dt, states[:, j], integ.stance, phase, index)
        if last is not None:
            trajectory.append(t_offset + t + last[0], last[1], integ.stance, phase, index)

    while t < t_limit:
        chunk = min(n * h, t_limit - t)
        states = integ.scan(x, phase, chunk)
        table = integ.event_table(states, phase)
        rate, hip = table[EVENT_BACKWARDS, 0], table[EVENT_HIP, 0]
        dt = chunk / n
        for k in range(n):
            if rate[k] < 0 <= rate[k + 1] or (rate[k] == 0 and k == 0 and rate[1] > 0):
                tk, xk = integ.locate(states[:, k], phase, EVENT_BACKWARDS, dt, rate[k], rate[k + 1])
                record(states, dt, k, (k * dt + tk, xk))
                return PhaseEnd(None, t + k * dt + tk, xk)
            if hip[k + 1] <= 0 or states[0, k + 1] <= start:
                record(states, dt, k + 1)
                where = ("its hip reached the slope behind the foot" if hip[k + 1] <= 0 else
                         "it rolled back past the start of its stance phase, which the simulation does not follow")
                return PhaseEnd(EVENT_BACKWARDS, t + (k + 1) * dt, states[:, k + 1],
                                f"it rotated backwards from the start of the step and {where}")
        record(states, dt, n)
        t += chunk
        x = states[:, -1]
    return PhaseEnd(EVENT_BACKWARDS, t, x, "it rotated backwards from the start of the step for the whole of "
                                           "its time")


def integrate_stance(problem: Problem, state, duration: float, stance: int | None = None,
                     settings: SimulationSettings | None = None) -> tuple[Trajectory, Outcome]:
    """Single support only, for `duration` seconds, phases resolved, no heel strike.

    For checks such as the rolling disk, where the swing foot is irrelevant.
    """
    settings = settings or SimulationSettings()
    model = WalkerModel(problem)
    stance = problem.first_stance if stance is None else stance
    integ = StepIntegrator(model, stance, settings)
    x = np.array(state, dtype=float)
    trajectory = Trajectory()
    phase = integ.phases.index(x[0])
    trajectory.append(0.0, x, stance, phase, 0)
    t = 0.0
    while True:
        end = run_phase(integ, x, phase, duration - t, False, trajectory, t, 0)
        t += end.time
        x = end.state
        if end.kind == EVENT_BOUNDARY:
            phase = integ.next_phase(phase, x[0])
            continue
        if end.kind is None:
            return trajectory, Outcome.STOPPED
        if end.kind == EVENT_FAILED:
            return trajectory, Outcome.INTEGRATION_FAILED
        outcome = Outcome.FELL_HIP if end.kind == EVENT_HIP else Outcome.FELL_BACKWARDS
        return trajectory, outcome


# The default start: candidate heel-strike poses, tried in this order.
DEFAULT_HALF_ANGLES = tuple(np.round(np.arange(0.10, 0.501, 0.025), 3))
"""Half inter-leg angles alpha (rad) of the candidate heel-strike poses."""


DEFAULT_RATES = tuple(np.round(np.arange(0.25, 0.851, 0.05), 3))
"""Leg angular rates of the candidate poses, in units of sqrt(g / L)."""


DEFAULT_TRIAL_STEPS = 12


@dataclass(frozen=True)
class DefaultStart:
    """The default start (`default_state`) and whether a candidate pose walked to it
    (False: no candidate walks `DEFAULT_TRIAL_STEPS` steps, and the state is the first
    candidate at half-angle 0.3 rad, from which the walker falls)."""

    state: np.ndarray
    walked: bool

    @property
    def note(self) -> str:
        """What to tell a user about the start, if anything."""
        return "" if self.walked else (f"no candidate pose of the default start walks {DEFAULT_TRIAL_STEPS} steps; "
                                       "the start is the first candidate at half-angle 0.3 rad")


def default_state(problem: Problem, settings: SimulationSettings | None = None) -> np.ndarray:
    """The documented default post-impact state: a deterministic search.

    Candidates are symmetric heel-strike poses (leading leg at -alpha, trailing
    leg at +alpha, both rotating forwards together at omega) pushed through the
    impact map, for alpha in `DEFAULT_HALF_ANGLES` (outer loop, increasing) and
    omega in `DEFAULT_RATES` x sqrt(g / L) (inner loop, increasing).  The first
    candidate from which the walker completes `DEFAULT_TRIAL_STEPS` steps is
    kept, and the default is the post-impact state after those steps, which lies
    close to the gait the walker falls into.  If no candidate walks, the first
    candidate at alpha = 0.3 rad is returned (and a simulation from it reports its
    fall; `default_start` says which case it is).
    """
    require_problem(problem, "default_state(problem)")
    return default_start(problem, settings).state


START_CACHE = JsonCache("starts", "GAITOPT_START_CACHE")
"""Default starts found by earlier processes (docs/performance.md#start-cache)."""


@functools.lru_cache(maxsize=256)
def default_start(problem: Problem, settings: SimulationSettings | None = None) -> DefaultStart:
    """`default_state` with whether a candidate walked (see `DefaultStart`).

    The search is deterministic, so its answer is kept in a per-user cache
    (`START_CACHE`) and read back bit for bit by later processes."""
    settings = settings or SimulationSettings()
    if not problem.model.continuous:
        # The pivot model starts where its rolling limit does.
        return default_start(problem.rolling_limit(), settings)
    # The physics, not the labels: a problem renamed or moved has the same start.
    inputs = repr((dataclasses.replace(problem, name="", source="", person=None), settings))
    stored = START_CACHE.get(inputs)
    if isinstance(stored, dict) and isinstance(stored.get("walked"), bool):
        state = np.array(stored.get("state"), dtype=float) if isinstance(stored.get("state"), list) else None
        if state is not None and state.shape == (4,) and np.all(np.isfinite(state)):
            return DefaultStart(state, stored["walked"])
    start = search_default_start(problem, settings)
    START_CACHE.put(inputs, {"state": start.state.tolist(), "walked": start.walked})
    return start


def search_default_start(problem: Problem, settings: SimulationSettings) -> DefaultStart:
    """The search of `default_state` itself, for a rolling-contact `problem` (no cache)."""
    fallback = None
    for alpha, post in candidate_poses(problem):
        if not np.all(np.isfinite(post)):   # a pose the impact map cannot take (degenerate masses)
            continue
        if fallback is None and alpha >= 0.3:
            fallback = post
        run = simulate(problem, post, DEFAULT_TRIAL_STEPS, settings=settings)
        if run.outcome is Outcome.WALKED and run.final_stance == problem.first_stance:
            return DefaultStart(run.final_state, True)
        if run.outcome is Outcome.WALKED:
            return DefaultStart(simulate(problem, post, DEFAULT_TRIAL_STEPS + 1, settings=settings).final_state,
                                True)
    if fallback is None:   # no candidate survived the impact map: a symmetric pose itself
        rate_unit = 1 / WalkerModel(problem).time_scale
        fallback = np.array([-0.3, 0.3, 0.5 * rate_unit, 0.5 * rate_unit])
    return DefaultStart(fallback, False)


def candidate_poses(problem: Problem):
    """The candidate heel-strike poses of the default start, in their order: (alpha,
    post-impact state) for alpha in `DEFAULT_HALF_ANGLES` (outer loop) and each rate of
    `DEFAULT_RATES` (inner loop).  A pose is the end of a step on which the *other*
    leg was stance, so that the walk begins on the problem's first stance leg."""
    model = WalkerModel(problem)
    before = 1 - problem.first_stance
    functions = model.functions(before)
    body, phases, swing = model.body(before), model.phases(before), model.foot(problem.first_stance)
    rate_unit = 1 / model.time_scale
    for alpha in DEFAULT_HALF_ANGLES:
        for rate in DEFAULT_RATES:
            pre = np.array([alpha, -alpha, rate * rate_unit, rate * rate_unit])
            seg = phases.segments[phases.index(alpha)]
            yield alpha, np.array(functions.impact(pre, body, seg, swing)[0], dtype=float).ravel()
