"""CVODES integrators of a stance phase, one per segment kind of the stance foot,
and the event-located integration of one phase: a fine time grid scanned for
sign changes, each crossing located by safeguarded Newton in time
(docs/theory/walker.md)."""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitopt.base import interrupts
from gaitopt.base.evaluation import NumericFunction
from gaitopt.hybrid.events import (
    EVENT_FAILED,
    LEG_FLAT,
    NO_BOUNDARY,
    PhaseEnd,
    crossed,
    integrator_message,
    min_heel_strike_gap,
)
from gaitopt.hybrid.rk import rk_step
from gaitopt.hybrid.steps import SimulationSettings, Trajectory
from gaitopt.model.shapes import SEGMENT_SIZE, foot_geometry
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


@dataclass(frozen=True)
class Integrators:
    """CVODES integrators and mapped event functions of one segment kind, evaluated on
    arrays (`NumericFunction`: the same numbers as a CasADi call, without its overhead)."""

    scan: NumericFunction    # (x0, p=[body, seg, T]) -> states at T*k/n, k = 1..n
    shot: NumericFunction    # (x0, p) -> state at T
    events: NumericFunction  # events mapped over n + 1 states
    single_events: NumericFunction
    short: NumericFunction   # (x, body, seg, t) -> (state t after x by two RK8 steps, minus one step's)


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
        tools[kind] = Integrators(
            scan=NumericFunction(ca.integrator(f"scan_{kind.value}", "cvodes", dae, 0.0, grid, opts), ("x0", "p")),
            shot=NumericFunction(ca.integrator(f"shot_{kind.value}", "cvodes", dae, 0.0, 1.0, opts), ("x0", "p")),
            # Mapped over the states only: the body, segment, swing foot and next boundary
            # are shared by the n + 1 states (not repeated for each).
            events=NumericFunction(functions.events[kind].map(f"events_{kind.value}_map", "serial", n + 1,
                                                              [1, 2, 3, 4], [])),
            single_events=NumericFunction(functions.events[kind]),
            short=NumericFunction(short_flow(functions.ode[kind])))
    return tools


def short_flow(ode: ca.Function) -> ca.Function:
    """(x, body, seg, t) -> (the state t seconds after x by two 8th-order Runge-Kutta steps,
    its difference to one step): the flow over a fraction of one scan interval, where the
    events are located.  The difference estimates the error of the one-step answer; the
    two-step one is 2^8 times more accurate still."""
    x = ca.SX.sym("x", 4)
    body, seg = ca.SX.sym("body", ode.size1_in(1)), ca.SX.sym("seg", ode.size1_in(2))
    t = ca.SX.sym("t")

    def rhs(state):
        return ode(state, body, seg)

    one = rk_step(rhs, x, t)
    two = rk_step(rhs, rk_step(rhs, x, t / 2), t / 2)
    return ca.Function(f"short_{ode.name()}", [x, body, seg, t], [two, two - one])


class StepIntegrator:
    """Integrates one step's phases and locates its events."""

    def __init__(self, model: WalkerModel, stance: int, settings: SimulationSettings):
        self.model, self.stance, self.settings = model, stance, settings
        self.functions = model.functions(stance)
        self.tools = integrators(model.structures(stance), settings)
        self.body = model.body(stance)
        self.swing_foot = model.foot(1 - stance)
        self.phases = model.phases(stance)
        self.min_gap = min_heel_strike_gap(model, settings)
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
        return shot(x0, self._p(phase, duration))[0]

    def near(self, x0, phase, duration):
        """The state `duration` seconds after x0 for a duration within one scan interval,
        where an event is located: by two 8th-order Runge-Kutta steps when their error
        estimate is below the integration tolerance (always, for the walkers of this
        project: 1e-16 against CVODES' 1e-12), else by CVODES (`flow`)."""
        interrupts.check()
        if duration <= 0:
            return np.array(x0, dtype=float)
        tools = self.tools[self.phases.kinds[phase]]
        x, difference = tools.short(x0, self.body, self.phases.segments[phase], duration)
        if np.all(np.abs(difference) <= self.settings.atol + self.settings.rtol * np.abs(x)):
            return x
        return self.flow(x0, phase, duration)

    def scan(self, x0, phase, duration):
        interrupts.check()
        scan = self.tools[self.phases.kinds[phase]].scan
        xs = scan(x0, self._p(phase, duration))[0]
        return np.column_stack([x0, xs])

    def theta_next(self, phase):
        bounds = self.phases.boundaries
        return bounds[phase] if phase < len(bounds) else NO_BOUNDARY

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
                             self.theta_next(phase))[0]
        return table.reshape(EVENT_COUNT, 2, -1, order="F")

    def event_value(self, x, phase, which):
        tools = self.tools[self.phases.kinds[phase]]
        table = tools.single_events(x, self.body, self.phases.segments[phase], self.swing_foot,
                                    self.theta_next(phase))[0]
        return table[which, 0], table[which, 1]

    def armed(self, x, phase):
        guard = self.model.numeric(self.stance)["guard"]
        gap = float(guard(x, self.body, self.phases.segments[phase], self.swing_foot)[0][1])
        return gap > self.min_gap

    def hidden_extremum(self, x_left, phase, which, h, rate_left, rate_right):
        """(time, state, value) of the peak or trough of event `which` in [0, h] after x_left,
        where its rate changes sign between the ends (its zero, by the Illinois method): a
        function of one sign at both scan points can still cross zero twice between them (a
        swing foot emerging from its dip through the slope and striking within one scan
        interval; one dipping through the slope and out again, a strike at the first crossing)."""
        lo, hi, r_lo, r_hi = 0.0, h, rate_left, rate_right
        kept = 0   # which end the last two steps kept (Illinois: halve its rate the second time)
        for _ in range(100):
            t = (lo * r_hi - hi * r_lo) / (r_hi - r_lo)
            if not lo < t < hi:
                t = 0.5 * (lo + hi)
            x = self.near(x_left, phase, t)
            value, rate = self.event_value(x, phase, which)
            if rate == 0 or hi - lo < self.settings.event_time_tol:
                break
            if np.sign(rate) == np.sign(r_lo):
                lo, r_lo = t, rate
                r_hi = r_hi / 2 if kept == 1 else r_hi
                kept = 1
            else:
                hi, r_hi = t, rate
                r_lo = r_lo / 2 if kept == -1 else r_lo
                kept = -1
        return t, x, value

    def locate(self, x_left, phase, which, h, v_left, v_right):
        """Time in [0, h] after x_left where event `which` is zero (Newton + bisection)."""
        lo, hi = 0.0, h
        f_lo, f_hi = v_left, v_right
        t = h * f_lo / (f_lo - f_hi) if f_lo != f_hi else h / 2
        for _ in range(60):
            x = self.near(x_left, phase, t)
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
                return t_new, self.near(x_left, phase, t_new)
            t = t_new
        return t, self.near(x_left, phase, t)


def run_phase(integ: StepIntegrator, x0, phase: int, t_left: float, stop_on_guard: bool,
               trajectory: Trajectory | None, t_offset: float, step_index: int) -> PhaseEnd:
    """Integrate one phase until its first event or until `t_left` has passed; an
    integrator failure ends it with EVENT_FAILED."""
    try:
        return _integrate_phase(integ, x0, phase, t_left, stop_on_guard, trajectory, t_offset, step_index)
    except RuntimeError as error:  # CVODES could not continue (e.g. a state far outside the model's range)
        if interrupts.is_interrupt(error):
            raise KeyboardInterrupt from None
        return PhaseEnd(EVENT_FAILED, 0.0, np.array(x0, dtype=float), integrator_message(error))


def _integrate_phase(integ: StepIntegrator, x0, phase: int, t_left: float, stop_on_guard: bool,
                     trajectory: Trajectory | None, t_offset: float, step_index: int) -> PhaseEnd:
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
            return PhaseEnd(None, t, x)
        states = integ.scan(x, phase, chunk)
        table = integ.event_table(states, phase)
        dt = chunk / n
        found: PhaseEnd | None = None
        # A stance leg at 90 deg lies on the slope: the hip is down, even where a fast motion
        # took the hip-height event through the slope and back between two samples.
        flat = np.flatnonzero(np.abs(states[0, 1:]) >= LEG_FLAT)
        k_flat = int(flat[0]) if len(flat) else n
        # Only the intervals where something happens are looked at, in time order.
        candidates = np.zeros(n, dtype=bool)
        for which in watched:
            candidates |= crossed(which, table[which, 0, :-1], table[which, 0, 1:])
        # The guard below the slope at two scan points, rising then falling between them: its
        # peak may lie above (an emergence and a heel strike within one interval); above at
        # both, falling then rising: its trough may lie below (a strike, and out again).
        guard, guard_rate = table[EVENT_GUARD, 0], table[EVENT_GUARD, 1]
        peaks = (guard[:-1] <= 0) & (guard[1:] <= 0) & (guard_rate[:-1] > 0) & (guard_rate[1:] < 0)
        troughs = (guard[:-1] > 0) & (guard[1:] > 0) & (guard_rate[:-1] < 0) & (guard_rate[1:] > 0)
        hidden = (peaks | troughs) if stop_on_guard else np.zeros(n, dtype=bool)
        candidates |= hidden
        candidates[k_flat:k_flat + 1] = True
        for k in map(int, np.flatnonzero(candidates)):
            if k == k_flat:   # when the leg reached 90 deg, by interpolation: earlier events still count
                a, b = abs(states[0, k]), abs(states[0, k + 1])
                found = PhaseEnd(EVENT_HIP, (k + (LEG_FLAT - a) / (b - a)) * dt, states[:, k + 1])
            for which in watched:
                v0, v1 = table[which, 0, k], table[which, 0, k + 1]
                if which == EVENT_GUARD and hidden[k]:
                    t_turn, x_turn, v_turn = integ.hidden_extremum(states[:, k], phase, which, dt, guard_rate[k],
                                                                   guard_rate[k + 1])
                    if peaks[k] and v_turn > 0:   # the strike after the peak
                        tk, xk = integ.locate(x_turn, phase, which, dt - t_turn, v_turn, v1)
                        tk += t_turn
                    elif troughs[k] and v_turn <= 0:   # the strike before the trough
                        tk, xk = integ.locate(states[:, k], phase, which, t_turn, v0, v_turn)
                    else:
                        continue
                elif not crossed(which, v0, v1):
                    continue
                else:
                    tk, xk = integ.locate(states[:, k], phase, which, dt, v0, v1)
                if which == EVENT_GUARD and not integ.armed(xk, phase):
                    continue
                if found is None or k * dt + tk < found.time:
                    found = PhaseEnd(which, k * dt + tk, xk)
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
            return PhaseEnd(found.kind, t + found.time, found.state)
        t += chunk
        x = states[:, -1]
