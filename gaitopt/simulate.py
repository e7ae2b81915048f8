"""Event-resolved hybrid simulation of the rolling-foot walker.

Each step is a sequence of single-support phases (heel pivot, rolling on each
segment, toe pivot; see `feet`) that ends at heel strike.  Within a phase the
equations of motion are smooth and are integrated by CVODES (Adams, relative
and absolute tolerance 1e-12 by default).  Phase boundaries (the stance angle
reaching a control point's tangent angle) and heel strike are events: the
trajectory is scanned on a fine time grid for a sign change of each event
function, and the crossing is located by safeguarded Newton iteration in time,
each iterate integrated afresh from the last grid point, so an event is found to
the integrator's accuracy and no integration step ever straddles a curvature
jump of the roll-over shape.

Heel strike (assumption A1, scuffing ignored): the first zero of the swing
foot's height above the slope (the guard) at which the swing foot's lowest point
lies ahead of the stance contact point by more than `min_heel_strike_gap` leg
lengths.  The straight swing leg passes through the slope near mid-stance, where
the two feet are side by side (gap near 0, or the swing foot behind); those
zeros are not heel strikes.  A zero is accepted in either direction: a swing foot
that is below the slope when it moves ahead (allowed by A1) strikes when it
reaches the surface, as in Goswami et al. (1998).

A fall ends the run and is reported, never raised: the hip reaches the slope,
the stance leg stops and rolls backwards, or no heel strike happens within
`max_step_time`.
"""

from __future__ import annotations

import enum
import functools
import math
from dataclasses import asdict, dataclass, field

import casadi as ca
import numpy as np

from .feet import SEGMENT_SIZE
from .problem import Problem
from .walker import (
    BODY_SIZE,
    EVENT_BACKWARDS,
    EVENT_BOUNDARY,
    EVENT_COUNT,
    EVENT_GUARD,
    EVENT_HIP,
    WalkerModel,
    step_functions,
)

_NO_BOUNDARY = 10.0  # stands for "no further phase boundary" (|theta| < pi/2 always)


@dataclass(frozen=True)
class SimulationSettings:
    """Accuracy and limits of the hybrid simulation.

    Times are in units of the walker's pendulum time sqrt(L / g).
    """

    rtol: float = 1e-12
    """Relative tolerance of CVODES."""
    atol: float = 1e-12
    """Absolute tolerance of CVODES (angles in rad, rates in rad/s)."""
    scan_interval: float = 1 / 64
    """Spacing of the event-scan grid, in pendulum times."""
    scan_points: int = 32
    """Grid points per integrator call while scanning."""
    max_step_time: float = 20.0
    """A step with no heel strike after this long is a fall, in pendulum times."""
    min_heel_strike_gap: float = 0.02
    """How far (in leg lengths) the swing foot must be ahead of the stance contact
    point for a guard zero to count as heel strike (assumption A1)."""
    event_time_tol: float = 1e-14
    """Newton iteration on an event time stops when the update is below this (s)."""

    def __post_init__(self):
        for name in ("rtol", "atol", "scan_interval", "max_step_time", "event_time_tol"):
            value = getattr(self, name)
            if not value > 0:
                raise ValueError(f"SimulationSettings.{name} = {value!r}: must be > 0")
        if self.scan_points < 1:
            raise ValueError(f"SimulationSettings.scan_points = {self.scan_points!r}: must be >= 1")
        if self.min_heel_strike_gap < 0:
            raise ValueError("SimulationSettings.min_heel_strike_gap must be >= 0")


class Outcome(enum.Enum):
    """How a simulation ended."""

    WALKED = "walked"
    FELL_HIP = "fell: the hip reached the slope"
    FELL_BACKWARDS = "fell: the stance leg stopped and rolled backwards"
    NO_HEEL_STRIKE = "fell: no heel strike within the time limit"
    STOPPED = "stopped at the requested time"

    @property
    def fell(self) -> bool:
        return self.name.startswith("FELL") or self is Outcome.NO_HEEL_STRIKE


@dataclass(frozen=True)
class Step:
    """One simulated step, from post-impact state to heel strike.

    Angles in rad, lengths in m, times in s, energies in J.  Shank-frame x of
    the stance contact: `contact_start_x` at the start, `contact_end_x` at heel
    strike.
    """

    stance_leg: str
    step_period: float
    interleg_angle: float
    step_length: float
    velocity: float
    energy: float
    hindfoot_length_used: float
    forefoot_length_used: float
    rollover_arc_used: float
    interleg_length: float
    contact_start_x: float
    contact_end_x: float
    phases: tuple[str, ...]
    state_start: tuple[float, ...]
    state_end: tuple[float, ...]

    def as_dict(self) -> dict:
        row = asdict(self)
        row["phases"] = list(self.phases)
        row["state_start"] = list(self.state_start)
        row["state_end"] = list(self.state_end)
        return row


# Step fields that are plain numbers (the columns of the step table).
STEP_COLUMNS = ("stance_leg", "step_period", "interleg_angle", "step_length", "velocity", "energy",
                "hindfoot_length_used", "forefoot_length_used", "rollover_arc_used",
                "interleg_length", "contact_start_x", "contact_end_x")


@dataclass
class Trajectory:
    """Sampled states of a simulation (for plots): time, state, stance leg, phase."""

    time: list[float] = field(default_factory=list)
    state: list[np.ndarray] = field(default_factory=list)
    stance: list[int] = field(default_factory=list)
    phase: list[int] = field(default_factory=list)
    step: list[int] = field(default_factory=list)

    def append(self, t, x, stance, phase, step):
        self.time.append(float(t))
        self.state.append(np.array(x, dtype=float))
        self.stance.append(stance)
        self.phase.append(phase)
        self.step.append(step)


@dataclass(frozen=True)
class Simulation:
    """The result of `simulate`: the steps taken and how the run ended."""

    problem: Problem
    steps: tuple[Step, ...]
    outcome: Outcome
    final_state: np.ndarray
    final_stance: int
    trajectory: Trajectory | None = None

    @property
    def fell(self) -> bool:
        return self.outcome.fell

    def step_change(self, lag: int = 1) -> float:
        """Max-norm change of the post-impact state between the last steps `lag` apart."""
        if len(self.steps) < lag + 1:
            return math.inf
        a = np.array(self.steps[-1].state_end)
        b = np.array(self.steps[-1 - lag].state_end)
        return float(np.max(np.abs(a - b)))


@dataclass(frozen=True)
class _Integrators:
    scan: ca.Function   # (x0, p=[body, seg, T]) -> states at T*k/n, k = 1..n
    shot: ca.Function   # (x0, p) -> state at T
    events: ca.Function  # mapped over n + 1 states
    ode: ca.Function


@functools.lru_cache(maxsize=None)
def _integrators(structures: tuple, settings: SimulationSettings) -> _Integrators:
    functions = step_functions(*structures)
    x = ca.SX.sym("x", 4)
    body = ca.SX.sym("body", BODY_SIZE)
    seg = ca.SX.sym("seg", SEGMENT_SIZE)
    duration = ca.SX.sym("T")
    dae = {"x": x, "p": ca.vertcat(body, seg, duration),
           "ode": duration * functions.ode(x, body, seg)}
    opts = {"abstol": settings.atol, "reltol": settings.rtol, "max_num_steps": 100000,
            "linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional"}
    n = settings.scan_points
    grid = [k / n for k in range(1, n + 1)]
    scan = ca.integrator("scan", "cvodes", dae, 0.0, grid, opts)
    shot = ca.integrator("shot", "cvodes", dae, 0.0, 1.0, opts)
    return _Integrators(scan=scan, shot=shot, events=functions.events.map(n + 1), ode=functions.ode)


class _StepIntegrator:
    """Integrates one step's phases and locates its events."""

    def __init__(self, model: WalkerModel, stance: int, settings: SimulationSettings):
        self.model, self.stance, self.settings = model, stance, settings
        self.functions = model.functions(stance)
        self.tools = _integrators(model.structures(stance), settings)
        self.body = model.body(stance)
        self.swing_foot = model.foot(1 - stance)
        self.phases = model.phases(stance)
        self.leg_length = min(leg.length for leg in model.legs)
        self.tau = model.time_scale

    def flow(self, x0, seg, duration):
        if duration <= 0:
            return np.array(x0, dtype=float)
        p = np.concatenate([self.body, seg, [duration]])
        return np.array(self.tools.shot(x0=x0, p=p)["xf"], dtype=float).ravel()

    def scan(self, x0, seg, duration):
        p = np.concatenate([self.body, seg, [duration]])
        xs = np.array(self.tools.scan(x0=x0, p=p)["xf"], dtype=float)
        return np.column_stack([x0, xs])

    def event_table(self, states, seg, theta_next):
        table = self.tools.events(states, self.body, seg, self.swing_foot, theta_next)
        return np.array(table, dtype=float).reshape(EVENT_COUNT, 2, -1, order="F")

    def event_value(self, x, seg, theta_next, which):
        table = np.array(self.functions.events(x, self.body, seg, self.swing_foot, theta_next),
                         dtype=float)
        return table[which, 0], table[which, 1]

    def armed(self, x, seg):
        gap = float(self.functions.guard(x, self.body, seg, self.swing_foot)[1])
        return gap > self.settings.min_heel_strike_gap * self.leg_length

    def locate(self, x_left, seg, theta_next, which, h, v_left, v_right):
        """Time in [0, h] after x_left where event `which` is zero (Newton + bisection)."""
        lo, hi = 0.0, h
        f_lo, f_hi = v_left, v_right
        t = h * f_lo / (f_lo - f_hi) if f_lo != f_hi else h / 2
        for _ in range(60):
            x = self.flow(x_left, seg, t)
            value, rate = self.event_value(x, seg, theta_next, which)
            if value == 0:
                return t, x
            if np.sign(value) == np.sign(f_lo):
                lo, f_lo = t, value
            else:
                hi, f_hi = t, value
            step = value / rate if rate != 0 else math.inf
            t_new = t - step
            if not (lo < t_new < hi):
                t_new = 0.5 * (lo + hi)
            if abs(t_new - t) < self.settings.event_time_tol or hi - lo < self.settings.event_time_tol:
                return t_new, self.flow(x_left, seg, t_new)
            t = t_new
        return t, self.flow(x_left, seg, t)


def _crossed(which: int, v0: float, v1: float) -> bool:
    """Did event `which` occur between two scan points?"""
    if which == EVENT_BOUNDARY:
        return v0 < 0 <= v1
    if which in (EVENT_BACKWARDS, EVENT_HIP):
        return v0 > 0 >= v1
    return (v0 < 0 <= v1) or (v0 > 0 >= v1)


@dataclass
class _PhaseEnd:
    kind: int | None   # an EVENT_* index, or None when the time ran out
    time: float
    state: np.ndarray


def _run_phase(integ: _StepIntegrator, x0, phase: int, t_left: float, stop_on_guard: bool,
               trajectory: Trajectory | None, t_offset: float, step_index: int) -> _PhaseEnd:
    """Integrate one phase until its first event or until `t_left` has passed."""
    settings = integ.settings
    seg = integ.phases.segments[phase]
    bounds = integ.phases.boundaries
    theta_next = bounds[phase] if phase < len(bounds) else _NO_BOUNDARY
    h = settings.scan_interval * integ.tau
    n = settings.scan_points
    x = np.array(x0, dtype=float)
    t = 0.0
    watched = [EVENT_BOUNDARY, EVENT_BACKWARDS, EVENT_HIP] + ([EVENT_GUARD] if stop_on_guard else [])
    while True:
        chunk = min(n * h, t_left - t)
        if chunk <= 0:
            return _PhaseEnd(None, t, x)
        states = integ.scan(x, seg, chunk)
        table = integ.event_table(states, seg, theta_next)
        dt = chunk / n
        found: _PhaseEnd | None = None
        for k in range(n):
            for which in watched:
                v0, v1 = table[which, 0, k], table[which, 0, k + 1]
                if not _crossed(which, v0, v1):
                    continue
                tk, xk = integ.locate(states[:, k], seg, theta_next, which, dt, v0, v1)
                if which == EVENT_GUARD and not integ.armed(xk, seg):
                    continue
                if found is None or k * dt + tk < found.time:
                    found = _PhaseEnd(which, k * dt + tk, xk)
            if found is not None:
                break
        if trajectory is not None:
            for k in range(1, n + 1):
                if found is not None and k * dt >= found.time:
                    break
                trajectory.append(t_offset + t + k * dt, states[:, k], integ.stance, phase, step_index)
        if found is not None:
            if trajectory is not None:
                trajectory.append(t_offset + t + found.time, found.state, integ.stance, phase, step_index)
            return _PhaseEnd(found.kind, t + found.time, found.state)
        t += chunk
        x = states[:, -1]


def _record(integ: _StepIntegrator, x_start, x_end, duration, visited) -> Step:
    f, model = integ.functions, integ.model
    leg = model.legs[integ.stance]
    geometry = leg.foot.geometry()
    split = geometry.end_values(leg.foot.values())
    first, last = visited[0], visited[-1]
    seg_first, seg_last = integ.phases.segments[first], integ.phases.segments[last]
    arc_start, x_start_c = np.array(f.contact(x_start, integ.body, seg_first), dtype=float).ravel()
    arc_end, x_end_c = np.array(f.contact(x_end, integ.body, seg_last), dtype=float).ravel()
    guard = np.array(f.guard(x_end, integ.body, seg_last, integ.swing_foot), dtype=float).ravel()
    arc_used = arc_end - arc_start
    interleg_length = guard[1]
    step_length = arc_used + interleg_length
    return Step(
        stance_leg=leg.name,
        step_period=float(duration),
        interleg_angle=float(x_end[0] - x_end[1]),
        step_length=float(step_length),
        velocity=float(step_length / duration),
        energy=float(f.energy(x_start, integ.body, seg_first)),
        hindfoot_length_used=float(max(0.0, split["hindfoot_end"] - x_start_c)),
        forefoot_length_used=float(max(0.0, x_end_c - split["forefoot_start"])),
        rollover_arc_used=float(arc_used),
        interleg_length=float(interleg_length),
        contact_start_x=float(x_start_c),
        contact_end_x=float(x_end_c),
        phases=tuple(integ.phases.names[k] for k in visited),
        state_start=tuple(float(v) for v in x_start),
        state_end=tuple(float(v) for v in x_end),
    )


def simulate(problem: Problem, state=None, steps: int = 10, stance: int | None = None,
             settings: SimulationSettings | None = None, record: bool = False) -> Simulation:
    """Simulate `steps` steps from a post-impact `state` (default: `default_state`).

    `stance` is the index of the leg that is stance in the first step (default:
    the problem's `first_stance`).  Returns a `Simulation`; a fall ends it early
    with its `outcome`.
    """
    settings = settings or SimulationSettings()
    model = WalkerModel(problem)
    stance = problem.first_stance if stance is None else stance
    x = np.array(default_state(problem) if state is None else state, dtype=float)
    if x.shape != (4,):
        raise ValueError(f"state must have 4 entries (theta_st, theta_sw, omega_st, omega_sw), got {x.shape}")
    trajectory = Trajectory() if record else None
    records: list[Step] = []
    t_total = 0.0
    for index in range(steps):
        integ = _StepIntegrator(model, stance, settings)
        if x[2] <= 0:
            return Simulation(problem, tuple(records), Outcome.FELL_BACKWARDS, x, stance, trajectory)
        phase = integ.phases.index(x[0])
        x_start, visited, t_step = x.copy(), [phase], 0.0
        t_limit = settings.max_step_time * integ.tau
        if trajectory is not None:
            trajectory.append(t_total, x, stance, phase, index)
        while True:
            end = _run_phase(integ, x, phase, t_limit - t_step, True, trajectory, t_total + t_step, index)
            t_step += end.time
            x = end.state
            if end.kind == EVENT_BOUNDARY:
                phase += 1
                visited.append(phase)
                continue
            break
        if end.kind != EVENT_GUARD:
            outcome = {EVENT_HIP: Outcome.FELL_HIP, EVENT_BACKWARDS: Outcome.FELL_BACKWARDS,
                       None: Outcome.NO_HEEL_STRIKE}[end.kind]
            return Simulation(problem, tuple(records), outcome, x, stance, trajectory)
        records.append(_record(integ, x_start, x, t_step, visited))
        t_total += t_step
        x_plus, _ = integ.functions.impact(x, integ.body, integ.phases.segments[phase], integ.swing_foot)
        x = np.array(x_plus, dtype=float).ravel()
        stance = 1 - stance
    return Simulation(problem, tuple(records), Outcome.WALKED, x, stance, trajectory)


def integrate_stance(problem: Problem, state, duration: float, stance: int | None = None,
                     settings: SimulationSettings | None = None) -> tuple[Trajectory, Outcome]:
    """Single support only, for `duration` seconds, phases resolved, no heel strike.

    For checks such as the rolling disk, where the swing foot is irrelevant.
    """
    settings = settings or SimulationSettings()
    model = WalkerModel(problem)
    stance = problem.first_stance if stance is None else stance
    integ = _StepIntegrator(model, stance, settings)
    x = np.array(state, dtype=float)
    trajectory = Trajectory()
    phase = integ.phases.index(x[0])
    trajectory.append(0.0, x, stance, phase, 0)
    t = 0.0
    while True:
        end = _run_phase(integ, x, phase, duration - t, False, trajectory, t, 0)
        t += end.time
        x = end.state
        if end.kind == EVENT_BOUNDARY:
            phase += 1
            continue
        if end.kind is None:
            return trajectory, Outcome.STOPPED
        outcome = Outcome.FELL_HIP if end.kind == EVENT_HIP else Outcome.FELL_BACKWARDS
        return trajectory, outcome


# The default start: candidate heel-strike poses, tried in this order.
DEFAULT_HALF_ANGLES = tuple(np.round(np.arange(0.10, 0.501, 0.025), 3))
"""Half inter-leg angles alpha (rad) of the candidate heel-strike poses."""
DEFAULT_RATES = tuple(np.round(np.arange(0.25, 0.851, 0.05), 3))
"""Leg angular rates of the candidate poses, in units of sqrt(g / L)."""
DEFAULT_TRIAL_STEPS = 12


@functools.lru_cache(maxsize=256)
def default_state(problem: Problem, settings: SimulationSettings | None = None) -> np.ndarray:
    """The documented default post-impact state: a deterministic search.

    Candidates are symmetric heel-strike poses (leading leg at -alpha, trailing
    leg at +alpha, both rotating forwards together at omega) pushed through the
    impact map, for alpha in `DEFAULT_HALF_ANGLES` (outer loop, increasing) and
    omega in `DEFAULT_RATES` x sqrt(g / L) (inner loop, increasing).  The first
    candidate from which the walker completes `DEFAULT_TRIAL_STEPS` steps is
    kept, and the default is the post-impact state after those steps, which lies
    close to the gait the walker falls into.  If no candidate walks, the
    middle candidate is returned (and a simulation from it reports its fall).
    """
    settings = settings or SimulationSettings()
    model = WalkerModel(problem)
    # The candidate pose is the end of a step on which the *other* leg was
    # stance, so that the walk begins on the problem's first stance leg.
    before = 1 - problem.first_stance
    functions = model.functions(before)
    body, phases, swing = model.body(before), model.phases(before), model.foot(problem.first_stance)
    rate_unit = 1 / model.time_scale
    fallback = None
    for alpha in DEFAULT_HALF_ANGLES:
        for rate in DEFAULT_RATES:
            pre = np.array([alpha, -alpha, rate * rate_unit, rate * rate_unit])
            seg = phases.segments[phases.index(alpha)]
            post = np.array(functions.impact(pre, body, seg, swing)[0], dtype=float).ravel()
            if fallback is None and alpha >= 0.3:
                fallback = post
            run = simulate(problem, post, DEFAULT_TRIAL_STEPS, settings=settings)
            if run.outcome is Outcome.WALKED and run.final_stance == problem.first_stance:
                return run.final_state
            if run.outcome is Outcome.WALKED:
                return simulate(problem, post, DEFAULT_TRIAL_STEPS + 1, settings=settings).final_state
    return fallback


def reference_step(problem: Problem, state, stance: int | None = None, rtol: float = 1e-12,
                   settings: SimulationSettings | None = None):
    """One step by an independent route: scipy's DOP853 with its own event location.

    The same equations of motion, integrated by an explicit Runge-Kutta method
    of order 8 with dense output, events found by scipy's root bracketing on the
    dense output instead of gaitopt's CVODES scan and Newton iteration.  Used to
    cross-check `simulate` and as the baseline of `gaitopt bench`.  Returns
    (pre-impact state, step period, post-impact state), or None after a fall.
    """
    from scipy.integrate import solve_ivp

    settings = settings or SimulationSettings()
    model = WalkerModel(problem)
    stance = problem.first_stance if stance is None else stance
    integ = _StepIntegrator(model, stance, settings)
    f = integ.functions
    x = np.array(state, dtype=float)
    phase = integ.phases.index(x[0])
    t_total, t_limit = 0.0, settings.max_step_time * integ.tau
    min_gap = settings.min_heel_strike_gap * integ.leg_length
    while True:
        seg = integ.phases.segments[phase]
        bounds = integ.phases.boundaries
        theta_next = bounds[phase] if phase < len(bounds) else _NO_BOUNDARY

        def rhs(_, y):
            return np.array(f.ode(y, integ.body, seg), dtype=float).ravel()

        def boundary(_, y):
            return y[0] - theta_next

        def backwards(_, y):
            return y[2]

        def guard(_, y):
            return float(f.guard(y, integ.body, seg, integ.swing_foot)[0])

        for event, terminal, direction in ((boundary, True, 1), (backwards, True, -1), (guard, False, 0)):
            event.terminal, event.direction = terminal, direction
        sol = solve_ivp(rhs, (0.0, t_limit - t_total), x, method="DOP853", rtol=rtol, atol=rtol,
                        events=(boundary, backwards, guard))
        strikes = [(t, y) for t, y in zip(sol.t_events[2], sol.y_events[2])
                   if float(f.guard(y, integ.body, seg, integ.swing_foot)[1]) > min_gap]
        if strikes:
            t_hit, x_hit = strikes[0]
            x_plus, _ = f.impact(x_hit, integ.body, seg, integ.swing_foot)
            return np.array(x_hit), t_total + t_hit, np.array(x_plus, dtype=float).ravel()
        if len(sol.t_events[0]):
            t_total += sol.t_events[0][0]
            x = sol.y_events[0][0]
            phase += 1
            continue
        return None
