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

A fall ends the run and is reported, never raised: the hip reaches the slope,
the stance leg stops and rolls backwards, or no heel strike happens within
`max_step_time`.
"""

from __future__ import annotations

import copy
import enum
import functools
import math
from dataclasses import asdict, dataclass, field

import casadi as ca
import numpy as np

from gaitopt.base import interrupts
from gaitopt.model.feet import SEGMENT_SIZE, foot_geometry
from gaitopt.model.problem import ContactModel, Problem
from gaitopt.model.walker import (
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
_LEG_FLAT = math.pi / 2  # a stance leg at this angle from the slope normal lies on the slope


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
    INTEGRATION_FAILED = "failed: the integrator could not continue"

    @property
    def fell(self) -> bool:
        return self.name.startswith("FELL") or self is Outcome.NO_HEEL_STRIKE

    @property
    def failed(self) -> bool:
        """A numerical failure, not a physical outcome: the run could not be continued."""
        return self is Outcome.INTEGRATION_FAILED

    @property
    def ended_early(self) -> bool:
        return self.fell or self.failed


@dataclass(frozen=True)
class Step:
    """One simulated step, from post-impact state to heel strike.

    Angles in rad, lengths in m, times in s, energies in J.  Shank-frame x of
    the stance contact: `contact_start_x` at the start, `contact_end_x` at heel
    strike.  `interleg_angle` is the angle between the leg axes at heel strike
    (thesis Fig 3.14's alpha); `contact_angle` the angle at the hip between the
    lines to the two contact points (our reading of its delta; the two agree for
    point feet).  `energy` is the mechanical energy at the start, `energy_end` just
    before heel strike (the same for exact rolling; lower for the pivot model,
    whose pivot transitions dissipate), `heel_strike_loss` the kinetic energy the
    heel strike dissipates.
    """

    stance_leg: str
    step_period: float
    interleg_angle: float
    contact_angle: float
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
    phase_durations: tuple[float, ...]
    state_start: tuple[float, ...]
    state_end: tuple[float, ...]
    energy_end: float = math.nan
    heel_strike_loss: float = math.nan
    state_after: tuple[float, ...] = ()
    """The post-impact state after the heel strike that ends the step (the next step's start)."""
    phase_indices: tuple[int, ...] = field(default=(), repr=False)
    phase_states: tuple[tuple[float, ...], ...] = field(default=(), repr=False)

    def as_dict(self) -> dict:
        row = asdict(self)
        for name in ("phase_indices", "phase_states"):
            row.pop(name)
        for name in ("phases", "phase_durations", "state_start", "state_end", "state_after"):
            row[name] = list(row[name])
        return row


# Step fields that are plain numbers (the columns of the step table).
STEP_COLUMNS = ("stance_leg", "step_period", "interleg_angle", "contact_angle", "step_length", "velocity",
                "energy",
                "hindfoot_length_used", "forefoot_length_used", "rollover_arc_used",
                "interleg_length", "contact_start_x", "contact_end_x")


def wrap_angle(theta):
    """Angles in (-pi, pi]: a leg turned once round the hip is in the same pose (angles
    already there are returned untouched, to the last bit)."""
    theta = np.asarray(theta, dtype=float)
    wrapped = np.pi - np.mod(np.pi - theta, 2 * np.pi)
    return np.where((theta > -np.pi) & (theta <= np.pi), theta, wrapped)


def check_state(state) -> np.ndarray:
    """A state the walker model can start from, as an array, or a ValueError saying why
    not: four finite numbers, the stance leg within 90 deg of the slope normal (at 90
    deg the hip is down on the slope) and the swing leg within 180 deg (any pose about
    the hip, once)."""
    x = np.asarray(state, dtype=float)
    if x.shape != (4,):
        raise ValueError(f"a state has 4 entries (theta_stance, theta_swing, omega_stance, omega_swing), "
                         f"got {x.size}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"the state {list(x)} is not finite")
    if abs(x[0]) >= _LEG_FLAT:
        raise ValueError(f"the stance leg angle {x[0]:g} rad: at 90 deg or more from the slope normal the hip "
                         "is down on the slope (allowed: |theta_stance| < pi/2)")
    if abs(x[1]) > math.pi:
        raise ValueError(f"the swing leg angle {x[1]:g} rad: allowed |theta_swing| <= pi")
    return x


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
    message: str = ""
    """The integrator's reason when `outcome` is INTEGRATION_FAILED."""

    @property
    def fell(self) -> bool:
        return self.outcome.fell

    def ending(self) -> str:
        """How the run ended, in words ('fell: the hip reached the slope', ...)."""
        return self.outcome.value + (f" ({self.message})" if self.message else "")

    def step_change(self, lag: int = 1) -> float:
        """Max-norm change of the post-impact state between the last steps `lag` apart."""
        if len(self.steps) < lag + 1:
            return math.inf
        a = np.array(self.steps[-1].state_end)
        b = np.array(self.steps[-1 - lag].state_end)
        return float(np.max(np.abs(a - b)))


@dataclass(frozen=True)
class _Integrators:
    """CVODES integrators and mapped event functions of one segment kind."""

    scan: ca.Function    # (x0, p=[body, seg, T]) -> states at T*k/n, k = 1..n
    shot: ca.Function    # (x0, p) -> state at T
    events: ca.Function  # events mapped over n + 1 states
    single_events: ca.Function


@functools.lru_cache(maxsize=None)
def integrators(structures: tuple, settings: SimulationSettings) -> dict:
    """Per segment kind of the stance foot: its integrators (cached per structure)."""
    functions = step_functions(*structures)
    x = ca.SX.sym("x", 4)
    body = ca.SX.sym("body", BODY_SIZE)
    seg = ca.SX.sym("seg", SEGMENT_SIZE)
    duration = ca.SX.sym("T")
    # CVODES' own warnings go to the terminal; a failure is reported as an outcome instead.
    opts = {"abstol": settings.atol, "reltol": settings.rtol, "max_num_steps": 100000,
            "linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional",
            "disable_internal_warnings": True}
    n = settings.scan_points
    grid = [k / n for k in range(1, n + 1)]
    tools = {}
    for kind in set(foot_geometry(structures[0]).phase_kinds):
        dae = {"x": x, "p": ca.vertcat(body, seg, duration),
               "ode": duration * functions.ode[kind](x, body, seg)}
        tools[kind] = _Integrators(
            scan=ca.integrator(f"scan_{kind.value}", "cvodes", dae, 0.0, grid, opts),
            shot=ca.integrator(f"shot_{kind.value}", "cvodes", dae, 0.0, 1.0, opts),
            events=functions.events[kind].map(n + 1),
            single_events=functions.events[kind])
    return tools


class StepIntegrator:
    """Integrates one step's phases and locates its events."""

    def __init__(self, model: WalkerModel, stance: int, settings: SimulationSettings):
        self.model, self.stance, self.settings = model, stance, settings
        self.functions = model.functions(stance)
        self.tools = integrators(model.structures(stance), settings)
        self.body = model.body(stance)
        self.swing_foot = model.foot(1 - stance)
        self.phases = model.phases(stance)
        self.leg_length = min(leg.length for leg in model.legs)
        self.tau = model.time_scale

    def with_phases(self, phases) -> "StepIntegrator":
        """The same integrator over other phases (e.g. one pivot of the pivot model)."""
        clone = copy.copy(self)
        clone.phases = phases
        return clone

    def _p(self, phase, duration):
        return np.concatenate([self.body, self.phases.segments[phase], [duration]])

    def flow(self, x0, phase, duration):
        """The state `duration` seconds after x0, within stance phase `phase`."""
        interrupts.check()
        if duration <= 0:
            return np.array(x0, dtype=float)
        shot = self.tools[self.phases.kinds[phase]].shot
        return np.array(shot(x0=x0, p=self._p(phase, duration))["xf"], dtype=float).ravel()

    def scan(self, x0, phase, duration):
        interrupts.check()
        scan = self.tools[self.phases.kinds[phase]].scan
        xs = np.array(scan(x0=x0, p=self._p(phase, duration))["xf"], dtype=float)
        return np.column_stack([x0, xs])

    def theta_next(self, phase):
        bounds = self.phases.boundaries
        return bounds[phase] if phase < len(bounds) else _NO_BOUNDARY

    def next_phase(self, phase, theta) -> int:
        """The phase after `phase` at leg angle `theta`, past any empty one (a segment
        of zero length ends where it begins: a foot with no hindfoot, say)."""
        phase += 1
        bounds = self.phases.boundaries
        while phase < len(bounds) and bounds[phase] <= theta:
            phase += 1
        return phase

    def event_table(self, states, phase):
        tools = self.tools[self.phases.kinds[phase]]
        table = tools.events(states, self.body, self.phases.segments[phase], self.swing_foot,
                             self.theta_next(phase))
        return np.array(table, dtype=float).reshape(EVENT_COUNT, 2, -1, order="F")

    def event_value(self, x, phase, which):
        tools = self.tools[self.phases.kinds[phase]]
        table = np.array(tools.single_events(x, self.body, self.phases.segments[phase], self.swing_foot,
                                             self.theta_next(phase)), dtype=float)
        return table[which, 0], table[which, 1]

    def armed(self, x, phase):
        gap = float(self.functions.guard(x, self.body, self.phases.segments[phase], self.swing_foot)[1])
        return gap > self.settings.min_heel_strike_gap * self.leg_length

    def locate(self, x_left, phase, which, h, v_left, v_right):
        """Time in [0, h] after x_left where event `which` is zero (Newton + bisection)."""
        lo, hi = 0.0, h
        f_lo, f_hi = v_left, v_right
        t = h * f_lo / (f_lo - f_hi) if f_lo != f_hi else h / 2
        for _ in range(60):
            x = self.flow(x_left, phase, t)
            value, rate = self.event_value(x, phase, which)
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
                return t_new, self.flow(x_left, phase, t_new)
            t = t_new
        return t, self.flow(x_left, phase, t)


def _crossed(which: int, v0: float, v1: float) -> bool:
    """Did event `which` occur between two scan points?"""
    if which == EVENT_BOUNDARY:
        return v0 < 0 <= v1
    # the stance rate, the hip height and the guard: crossings downwards
    return v0 > 0 >= v1


@dataclass
class _PhaseEnd:
    kind: int | None   # an EVENT_* index, EVENT_FAILED, or None when the time ran out
    time: float
    state: np.ndarray
    message: str = ""


EVENT_FAILED = -1  # the integrator stopped (CVODES' error in `_PhaseEnd.message`)


def integrator_message(error: Exception) -> str:
    """The integrator's own reason from a CasADi error, in one line ('CVODES returned
    CV_TOO_MUCH_WORK')."""
    import re

    text = str(error)
    found = re.search(r"returned \"?(CV_[A-Z_]+)", text)
    if found:
        return f"CVODES returned {found.group(1)}"
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[-1] if lines else type(error).__name__


def run_phase(integ: StepIntegrator, x0, phase: int, t_left: float, stop_on_guard: bool,
               trajectory: Trajectory | None, t_offset: float, step_index: int) -> _PhaseEnd:
    """Integrate one phase until its first event or until `t_left` has passed; an
    integrator failure ends it with EVENT_FAILED."""
    try:
        return _integrate_phase(integ, x0, phase, t_left, stop_on_guard, trajectory, t_offset, step_index)
    except RuntimeError as error:  # CVODES could not continue (e.g. a state far outside the model's range)
        if interrupts.is_interrupt(error):
            raise KeyboardInterrupt from None
        return _PhaseEnd(EVENT_FAILED, 0.0, np.array(x0, dtype=float), integrator_message(error))


def _integrate_phase(integ: StepIntegrator, x0, phase: int, t_left: float, stop_on_guard: bool,
                     trajectory: Trajectory | None, t_offset: float, step_index: int) -> _PhaseEnd:
    settings = integ.settings
    h = settings.scan_interval * integ.tau
    n = settings.scan_points
    x = np.array(x0, dtype=float)
    t = 0.0
    watched = [EVENT_BACKWARDS, EVENT_HIP] + ([EVENT_GUARD] if stop_on_guard else [])
    if phase < len(integ.phases.boundaries):   # no boundary ahead of the last phase
        watched.insert(0, EVENT_BOUNDARY)
    while True:
        chunk = min(n * h, t_left - t)
        if chunk <= 0:
            return _PhaseEnd(None, t, x)
        states = integ.scan(x, phase, chunk)
        table = integ.event_table(states, phase)
        dt = chunk / n
        found: _PhaseEnd | None = None
        # A stance leg at 90 deg lies on the slope: the hip is down, even where a fast motion
        # took the hip-height event through the slope and back between two samples.
        flat = np.flatnonzero(np.abs(states[0, 1:]) >= _LEG_FLAT)
        k_flat = int(flat[0]) if len(flat) else n
        for k in range(n):
            if k == k_flat:   # when the leg reached 90 deg, by interpolation: earlier events still count
                a, b = abs(states[0, k]), abs(states[0, k + 1])
                found = _PhaseEnd(EVENT_HIP, (k + (_LEG_FLAT - a) / (b - a)) * dt, states[:, k + 1])
            for which in watched:
                v0, v1 = table[which, 0, k], table[which, 0, k + 1]
                if not _crossed(which, v0, v1):
                    continue
                tk, xk = integ.locate(states[:, k], phase, which, dt, v0, v1)
                if which == EVENT_GUARD and not integ.armed(xk, phase):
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


def heel_strike_loss(model: WalkerModel, stance: int, x_end, last_segment) -> tuple[float, np.ndarray]:
    """(kinetic energy lost at the heel strike that ends a step, post-impact state)."""
    f, body = model.functions(stance), model.body(stance)
    x_plus, seg_plus = f.impact(x_end, body, last_segment, model.foot(1 - stance))
    x_plus = np.array(x_plus, dtype=float).ravel()
    after = model.functions(1 - stance)

    def kinetic(fn, x, b, s):
        x = np.asarray(x, dtype=float).ravel()
        return float(fn.energy(x, b, s)) - float(fn.energy(np.r_[x[:2], 0.0, 0.0], b, s))

    loss = kinetic(f, x_end, body, last_segment) - kinetic(after, x_plus, model.body(1 - stance),
                                                          np.array(seg_plus, dtype=float).ravel())
    return loss, x_plus


def step_record(model: WalkerModel, stance: int, x_start, x_end, phase_durations, first_segment,
                last_segment, phase_names, phase_indices=(), phase_states=(),
                impact_loss: float = math.nan, x_after=()) -> Step:
    """The descriptors of one step (see `Step`).

    `first_segment` and `last_segment` are the stance segments in contact at the
    start and at heel strike; their arc coordinates S measure the contact's
    advance along the slope.
    """
    f = model.functions(stance)
    body = model.body(stance)
    swing_foot = model.foot(1 - stance)
    leg = model.legs[stance]
    split = leg.foot.geometry().end_values(leg.foot.values())
    x_start = np.asarray(x_start, dtype=float)
    x_end = np.asarray(x_end, dtype=float)
    seg_first, seg_last = np.asarray(first_segment, dtype=float), np.asarray(last_segment, dtype=float)
    arc_start, x_start_c = np.array(f.contact(x_start, body, seg_first), dtype=float).ravel()
    arc_end, x_end_c = np.array(f.contact(x_end, body, seg_last), dtype=float).ravel()
    guard = np.array(f.guard(x_end, body, seg_last, swing_foot), dtype=float).ravel()
    hip = np.array(f.points(x_end, body, seg_last), dtype=float)[:, 1]
    to_stance, to_swing = np.array([arc_end, 0.0]) - hip, np.array([guard[2], guard[0]]) - hip
    contact_angle = math.atan2(abs(to_stance[0] * to_swing[1] - to_stance[1] * to_swing[0]),
                               float(np.dot(to_stance, to_swing)))
    duration = float(sum(phase_durations))
    arc_used = arc_end - arc_start
    interleg_length = guard[1]
    step_length = arc_used + interleg_length
    return Step(
        stance_leg=leg.name,
        step_period=duration,
        interleg_angle=float(wrap_angle(x_end[0] - x_end[1])),
        contact_angle=float(contact_angle),
        step_length=float(step_length),
        velocity=float(step_length / duration),
        energy=float(f.energy(x_start, body, seg_first)),
        energy_end=float(f.energy(x_end, body, seg_last)),
        heel_strike_loss=float(impact_loss),
        state_after=tuple(float(v) for v in np.ravel(x_after)),
        hindfoot_length_used=float(max(0.0, split["hindfoot_end"] - x_start_c)),
        forefoot_length_used=float(max(0.0, x_end_c - split["forefoot_start"])),
        rollover_arc_used=float(arc_used),
        interleg_length=float(interleg_length),
        contact_start_x=float(x_start_c),
        contact_end_x=float(x_end_c),
        phases=tuple(phase_names),
        phase_durations=tuple(float(t) for t in phase_durations),
        state_start=tuple(float(v) for v in x_start),
        state_end=tuple(float(v) for v in x_end),
        phase_indices=tuple(int(k) for k in phase_indices),
        phase_states=tuple(tuple(float(v) for v in state) for state in phase_states),
    )


def simulate(problem: Problem, state=None, steps: int = 10, stance: int | None = None,
             settings: SimulationSettings | None = None, record: bool = False,
             until_change: float | None = None, lag: int = 1) -> Simulation:
    """Simulate `steps` steps from a post-impact `state` (default: `default_state`).

    `stance` is the index of the leg that is stance in the first step (default:
    the problem's `first_stance`).  With `until_change`, stop early once the
    heel-strike state changes by less than that (max norm) over `lag` steps.
    Returns a `Simulation`; a fall ends it early with its `outcome`.
    """
    settings = settings or SimulationSettings()
    model = WalkerModel(problem)
    stance = problem.first_stance if stance is None else stance
    x = np.array(default_state(problem) if state is None else state, dtype=float)
    check_state(x)
    if problem.model is ContactModel.PIVOTS:
        from gaitopt.hybrid.pivots import simulate_pivots

        return simulate_pivots(problem, x, steps, stance, settings, record, until_change, lag)
    trajectory = Trajectory() if record else None
    records: list[Step] = []
    t_total = 0.0

    def result(outcome, message=""):
        return Simulation(problem, tuple(records), outcome, x, stance, trajectory, message)

    for index in range(steps):
        integ = StepIntegrator(model, stance, settings)
        if x[2] <= 0:
            return result(Outcome.FELL_BACKWARDS)
        phase = integ.phases.index(x[0])
        visited, starts, durations, t_step = [phase], [x.copy()], [], 0.0
        t_limit = settings.max_step_time * integ.tau
        if trajectory is not None:
            trajectory.append(t_total, x, stance, phase, index)
        while True:
            end = run_phase(integ, x, phase, t_limit - t_step, True, trajectory, t_total + t_step, index)
            t_step += end.time
            durations.append(end.time)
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
        if abs(x[0]) >= _LEG_FLAT:   # the heel strike landed on a leg that lies on the slope: the hip is down
            return result(Outcome.FELL_HIP)
        if settled(records, until_change, lag):
            break
    return result(Outcome.WALKED)


def settled(records: list[Step], until_change: float | None, lag: int) -> bool:
    """Has the heel-strike state repeated to `until_change` over the last `lag` steps?"""
    if until_change is None or len(records) <= lag:
        return False
    change = np.max(np.abs(np.array(records[-1].state_end) - np.array(records[-1 - lag].state_end)))
    return bool(change < until_change)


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
    return default_start(problem, settings).state


@functools.lru_cache(maxsize=256)
def default_start(problem: Problem, settings: SimulationSettings | None = None) -> DefaultStart:
    """`default_state` with whether a candidate walked (see `DefaultStart`)."""
    settings = settings or SimulationSettings()
    if problem.model is not ContactModel.ROLLING:
        # The pivot model starts where its rolling limit does.
        return default_start(problem.with_values({"model": "rolling"}), settings)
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
        fallback = np.array([-0.3, 0.3, 0.5 * rate_unit, 0.5 * rate_unit])
    return DefaultStart(fallback, False)


def reference_step(problem: Problem, state, stance: int | None = None, rtol: float = 1e-12,
                   settings: SimulationSettings | None = None, odes: dict | None = None):
    """One step by an independent route: scipy's DOP853 with its own event location.

    The same equations of motion, integrated by an explicit Runge-Kutta method
    of order 8 with dense output, events found by scipy's root bracketing on the
    dense output instead of gaitopt's CVODES scan and Newton iteration.  Used to
    cross-check `simulate` and as the baseline of `gaitopt bench`.  Returns
    (pre-impact state, step period, post-impact state), or None after a fall.
    `odes` (segment kind -> function (x, body, seg) -> dx/dt) replaces the
    equations of motion, e.g. by another model's single-support dynamics.
    """
    from scipy.integrate import solve_ivp

    settings = settings or SimulationSettings()
    model = WalkerModel(problem)
    stance = problem.first_stance if stance is None else stance
    integ = StepIntegrator(model, stance, settings)
    f = integ.functions
    x = np.array(state, dtype=float)
    phase = integ.phases.index(x[0])
    t_total, t_limit = 0.0, settings.max_step_time * integ.tau
    min_gap = settings.min_heel_strike_gap * integ.leg_length
    while True:
        seg = integ.phases.segments[phase]
        bounds = integ.phases.boundaries
        theta_next = bounds[phase] if phase < len(bounds) else _NO_BOUNDARY

        ode = (odes or f.ode)[integ.phases.kinds[phase]]

        def rhs(_, y):
            return np.array(ode(y, integ.body, seg), dtype=float).ravel()

        def boundary(_, y):
            return y[0] - theta_next

        def backwards(_, y):
            return y[2]

        def guard(_, y):
            return float(f.guard(y, integ.body, seg, integ.swing_foot)[0])

        for event, terminal, direction in ((boundary, True, 1), (backwards, True, -1), (guard, False, -1)):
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
            phase = integ.next_phase(phase, x[0])
            continue
        return None
