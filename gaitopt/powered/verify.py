"""An independent simulation of optimised controls (docs/theory/powered-walking.md).

The controls are applied as the open-loop schedule they are: each interval's torques
for its duration from the start of its phase, the last interval's until the phase
ends at its event (the phase's boundary angle, or heel strike with the swing foot
ahead of the stance contact), then the push-off and the collision.  scipy's DOP853
with its own step-size control and event location integrates the actuated equations
and, along with them, every torque's work and positive work, so that nothing of the
shooting system's fixed-step maps or its interval-wise work is used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from gaitopt.base import interrupts
from gaitopt.hybrid.ground_contact import swing_foot_rise
from gaitopt.hybrid.steps import SimulationSettings
from gaitopt.model.shapes import SEGMENT_SIZE
from gaitopt.model.walker import BODY_SIZE, WalkerModel, step_functions, swap_roles
from gaitopt.powered.actuators import Actuator
from gaitopt.powered.dynamics import (
    actuated_ground_reaction,
    actuated_normal_reaction,
    actuated_ode,
    powered_heel_strike,
)

RTOL = 1e-12
ATOL = 1e-12
SAMPLES = 6
"""Recorded samples per interval (`record`)."""
OVERRUN = 0.5
"""How much longer than planned (a fraction of the phase) the last interval may run
before its event; no event by then fails the check."""


@dataclass(frozen=True)
class Replay:
    """What the simulation of the schedule gave."""

    ok: bool
    reason: str
    closure_error: float             # |x after K steps - x0|, max-norm
    work: dict                       # Actuator -> net work per step (J), mean over the period
    positive_work: dict              # Actuator -> positive work per step (J), from the power
    step_periods: np.ndarray
    final_state: np.ndarray | None = None  # after the K steps
    fell: bool = False
    """The walker did not reach a phase's end or heel strike (it stalled, fell back, or
    the swing foot never came down ahead): a physical outcome, not a numerical failure."""
    lifted: bool = False
    """The stance foot's normal force reached zero (the torques pull it off the ground)."""
    rising: bool = False
    """No heel strike: the swing foot rises onto the slope at the step's end, out of its dip
    through it, where the model's heel strike is the foot coming down onto it."""
    pulled: bool = False
    """A heel strike would need the ground to pull the leading foot down (the normal
    component of its impulse is not positive)."""
    samples: dict | None = None
    """With `record`: time (s, from the start), state, stance leg, phase and step of the
    samples (the `WalkGeometry` inputs, gaitopt.plots.walker)."""
    step_positive_work: tuple = ()
    """Per step of the plan: Actuator -> its positive work in that step (J), from the power."""
    friction_needed: float = math.nan
    """The least coefficient of static friction that holds the feet: the largest |F_t / F_n|
    of the ground's force on the stance foot over the stance phases (`least_on` of its
    negative on the dense output) and of the heel strikes' impulses (`impact_friction_needed`)."""
    impact_friction_needed: float = math.nan
    """The largest |P_t / P_n| of the ground's impulses at the heel strikes: on the leading
    foot (the momentum's change less the push) and on the trailing foot (the push-off, along
    the trailing leg)."""


GAP_TOL = 1e-9
"""m: a heel strike this close below the least gap counts.  The NLP holds its strikes at the
least gap to its constraint tolerance: an optimum there (0.01999999999 m) failed its check as
"no heel strike".  (Holding the NLP's strikes 1e-8 m beyond the gap instead sent one of
results/powered's optima from a verified gait to Ipopt's iteration limit.)"""

DIP_SAMPLES = 8
"""Samples of the dense output within each of DOP853's steps where `least_on` looks for the
least normal force (an outside check found a dip to -0.12 N within one step 3.4 ms long
whose ends were both above zero)."""


def least_on(sol, t_end: float, value) -> tuple[float, float]:
    """(time, value) of the least of `value(t, y)` over [0, t_end] of a dense solve_ivp
    solution: sampled `DIP_SAMPLES` times within each of its steps, then refined by Brent's
    method between the samples either side of the least."""
    steps = np.concatenate([sol.t[sol.t < t_end], [t_end]])
    times = np.unique(np.concatenate([np.linspace(a, b, DIP_SAMPLES + 1) for a, b in zip(steps[:-1], steps[1:])]
                                     or [np.array([0.0, t_end])]))
    values = np.array([value(t, sol.sol(t)) for t in times])
    k = int(np.argmin(values))
    lo, hi = times[max(k - 1, 0)], times[min(k + 1, len(times) - 1)]
    if hi > lo:
        found = minimize_scalar(lambda t: value(t, sol.sol(t)), bounds=(lo, hi), method="bounded",
                                options={"xatol": 1e-12 * max(1.0, t_end)})
        if found.fun < values[k]:
            return float(found.x), float(found.fun)
    return float(times[k]), float(values[k])


def zero_crossings(sol, event, span, direction: int) -> list[float]:
    """The times in `span` where `event` of the dense solution `sol` crosses zero upwards
    (`direction` 1) or downwards (-1), on 64 samples a step of the solution, each refined by
    Brent's method: a crossing and its return between two of DOP853's steps have no sign
    change at them, which is all solve_ivp's events look at."""
    times = np.linspace(span[0], min(span[1], sol.t[-1]), 64 * max(len(sol.t), 1))
    values = np.array([direction * event(t, sol.sol(t)) for t in times])
    return [float(brentq(lambda t: event(t, sol.sol(t)), a, b, xtol=1e-14))
            for a, b, fa, fb in zip(times[:-1], times[1:], values[:-1], values[1:]) if fa < 0 <= fb]


def first_zero_of_dip(sol, t_end: float, value) -> list[float]:
    """[the time where `value` first reaches zero] if its least over [0, t_end] (`least_on`)
    is below zero while it is above at the start, else []."""
    t_least, least = least_on(sol, t_end, value)
    if not least < 0 or not value(0.0, sol.sol(0.0)) > 0:
        return [t_least] if least < 0 else []
    return [float(brentq(lambda t: value(t, sol.sol(t)), 0.0, t_least, xtol=1e-14))]


def replay(system, problem, w, p, min_gap: float, x0=None, scuffing: bool = False,
           record: bool = False, strict: bool = True) -> Replay:
    """Simulate the gait's schedule for its K steps from its first node (or from `x0`);
    with `scuffing`, the swing foot may pass through the ground before the last interval.
    `strict`: a phase end or heel strike before the phase's last interval fails the
    check (the verification); otherwise it ends the phase there and the rest of the
    phase's controls are not applied (the open-loop walk from a perturbed start, `walk`)."""
    refusal = schedule_refusal(system, problem, w)
    if refusal:
        return Replay(False, refusal, np.inf, {}, {}, np.zeros(0))
    start = np.array(w[system.columns[0][0][0].node], dtype=float)
    x = start.copy() if x0 is None else np.array(x0, dtype=float)
    x0 = start

    model = WalkerModel(problem)
    body0 = np.asarray(p[:BODY_SIZE], dtype=float)
    sizes = system.foot_sizes
    feet = (np.asarray(p[BODY_SIZE:BODY_SIZE + sizes[0]]), np.asarray(p[BODY_SIZE + sizes[0]:]))
    work = {a: 0.0 for a in system.working}
    positive = {a: 0.0 for a in system.working}
    periods, per_step = [], []
    samples = {"time": [], "state": [], "stance": [], "phase": [], "step": []} if record else None
    clock, friction, impact_friction = 0.0, 0.0, 0.0
    for k, step in enumerate(system.plan):
        before = dict(positive)
        s = step.stance
        f = step_functions(system.structures[s], system.structures[1 - s])
        body = body0 if s == 0 else np.array(swap_roles(body0.tolist()), dtype=float).ravel()
        bounds, segs = f.stance_phases(feet[s])
        bounds = np.array(bounds, dtype=float).ravel()
        segs = np.array(segs, dtype=float).reshape(-1, SEGMENT_SIZE)
        elapsed = 0.0
        for j, phase in enumerate(step.phases):
            seg = segs[phase.phase]
            last_phase = j + 1 == len(step.phases)
            ode = actuated_ode(phase.kind)
            intervals = system.columns[k][j]
            for i, cols in enumerate(intervals):
                interrupts.check()
                u_named = {a: float(w[c]) for a, c in zip(system.torques, cols.controls)}
                u = np.array(system.control_vector(np.asarray(w, dtype=float), cols), dtype=float).ravel()
                h = float(w[cols.duration])
                final = i + 1 == len(intervals)
                span = h * (1 + OVERRUN * len(intervals)) if final else h

                def rhs(t, y, u=u, u_named=u_named, seg=seg, ode=ode, body=body):
                    interrupts.check()     # Ctrl-C within scipy's integration
                    dx = np.array(ode(y[:4], body, seg, u), dtype=float).ravel()
                    power = [_power(a, tau, y) for a, tau in u_named.items()]
                    return np.concatenate([dx, power, np.maximum(power, 0)])

                # The phase's end may come only in its last interval.  A heel strike is, as in
                # the passive simulation, the swing foot coming down through the ground ahead of
                # the stance contact (a foot already under it and coming up scuffs: assumption A1).
                if last_phase:
                    def event(t, y, seg=seg, f=f, body=body, swing=feet[1 - s]):
                        return float(np.array(f.guard(y[:4], body, seg, swing), dtype=float).ravel()[0])
                    event.direction, event.terminal = -1, False

                    def ahead(y, seg=seg, f=f, body=body, swing=feet[1 - s]):
                        gap = float(np.array(f.guard(y[:4], body, seg, swing), dtype=float).ravel()[1])
                        return gap > min_gap - GAP_TOL
                else:
                    def event(t, y, bound=float(bounds[phase.phase])):
                        return y[0] - bound
                    event.direction, event.terminal = 1, True

                    def ahead(y):
                        return True
                def lift_off(t, y, u=u, seg=seg, reaction=actuated_normal_reaction(phase.kind), body=body):
                    return float(reaction(y[:4], body, seg, u))
                lift_off.direction, lift_off.terminal = -1, False

                n = len(u_named)
                y0 = np.concatenate([x, np.zeros(2 * n)])
                if lift_off(0.0, y0) < 0:
                    return Replay(False, f"the stance foot lifts off at the start of interval {i + 1} of step {k + 1} "
                                  f"(the ground would pull on it with {-lift_off(0.0, y0):.4g} N)", np.inf, work,
                                  positive, np.array(periods), fell=True, lifted=True)
                sol = solve_ivp(rhs, (0, span), y0, method="DOP853", rtol=RTOL, atol=ATOL,
                                events=[event, lift_off], dense_output=True)
                if not sol.success:
                    return Replay(False, f"the simulation stopped: {sol.message}", np.inf, work, positive,
                                  np.array(periods))

                ends = [(t, y) for t, y in zip(sol.t_events[0], sol.y_events[0]) if t > 0 and ahead(y)]
                if last_phase and final:   # and the strikes between DOP853's steps (a bump above the slope)
                    hidden = [(t, sol.sol(t)) for t in zero_crossings(sol, event, (0.0, span), -1)
                              if t > 0 and ahead(sol.sol(t)) and not any(abs(t - e) < 1e-9 for e, _ in ends)]
                    ends = sorted(ends + hidden, key=lambda end: end[0])
                early = bool(ends) and not final and not (scuffing and last_phase)
                if early and strict:
                    what = "heel strike" if last_phase else "the phase's end"
                    return Replay(False, f"{what} in step {k + 1} comes early, in interval {i + 1} of "
                                  f"{len(intervals)}", np.inf, work, positive, np.array(periods))
                if final or early:
                    if not ends:
                        what = "heel strike" if last_phase else "the phase's end"
                        # The NLP asks for the swing foot on the slope at the step's end, not for
                        # its coming down onto it: say so where it rises onto the slope instead.
                        rising = last_phase and any(ahead(sol.sol(t)) and -0.5 * h < t - h < OVERRUN * h
                                                    for t in zero_crossings(sol, event, (0.0, span), 1))
                        why = (": the swing foot rises onto the slope there, out of its dip through it, which is "
                               "no heel strike of the model" if rising else "")
                        return Replay(False, f"no {what} in step {k + 1} within {OVERRUN:.0%} of its planned "
                                      f"phase{why}", np.inf, work, positive, np.array(periods), fell=True,
                                      rising=rising)
                    t_end, y_end = ends[0]
                else:
                    y_end, t_end = sol.y[:, -1], sol.t[-1]
                lifts = [t for t in sol.t_events[1] if t < t_end]
                if not lifts:   # a dip through zero between two of DOP853's steps has no sign change at them
                    lifts = first_zero_of_dip(sol, t_end, lift_off)
                if lifts:
                    return Replay(False, f"the stance foot lifts off in interval {i + 1} of step {k + 1}, "
                                  f"{lifts[0]:.4g} s after its start (the normal force of the ground reaches "
                                  "zero)", np.inf, work, positive, np.array(periods), fell=True, lifted=True)

                def slip(t, y, u=u, seg=seg, force=actuated_ground_reaction(phase.kind), body=body):
                    tangential, normal = np.array(force(y[:4], body, seg, u), dtype=float).ravel()
                    return -abs(tangential / normal)
                friction = max(friction, -least_on(sol, t_end, slip)[1])   # the friction the foot needs
                if record:
                    # Each step's last sample is its heel strike (drawn before the swap).
                    times = np.linspace(0, t_end, SAMPLES + 1)
                    times = times if (final or early) and last_phase else times[:-1]
                    states = sol.sol(times)[:4].T if len(times) else np.zeros((0, 4))
                    for t, y in zip(times, states):
                        for key, value in zip(samples, (clock + t, y, s, phase.phase, k)):
                            samples[key].append(value)
                clock += t_end
                elapsed += t_end
                for m, a in enumerate(u_named):
                    work[a] += y_end[4 + m]
                    positive[a] += y_end[4 + n + m]
                x = y_end[:4]
                if early:
                    break
        impulse = float(w[system.impulse_columns[k]]) if system.push_off else 0.0
        x_plus, push_work, _, seg_plus, grounds = powered_heel_strike(
            system.structures[s], system.structures[1 - s])(x, body, seg, feet[1 - s], impulse)
        leading, push = np.array(grounds, dtype=float).T
        if not leading[1] > 0:
            return Replay(False, f"the heel strike of step {k + 1} would need the ground to pull the leading foot "
                          f"down (the normal component of its impulse is {leading[1]:.4g} N s): the walker "
                          "would leave the ground", np.inf, work, positive, np.array(periods), fell=True,
                          pulled=True)
        rise = swing_foot_rise(model, 1 - s, np.array(x_plus, dtype=float).ravel(), np.array(seg_plus).ravel())
        if not rise > 0:   # assumption A2, as the passive gait's `least_trailing_lift_off`
            return Replay(False, f"just after the heel strike of step {k + 1} the trailing foot moves into the "
                          f"slope at {-rise:.4g} m/s instead of leaving it: the impact would take both feet, "
                          "which the model's heel strike does not", np.inf, work, positive, np.array(periods),
                          fell=True)
        # The friction the impulses need: the leading foot's, and the trailing foot's push.
        impact_friction = max(impact_friction, abs(leading[0] / leading[1]),
                              abs(push[0] / push[1]) if impulse > 0 else 0.0)
        if system.push_off:
            work[Actuator.PUSH_OFF] += float(push_work)
            positive[Actuator.PUSH_OFF] += max(float(push_work), 0.0)
        x = np.array(x_plus, dtype=float).ravel()
        periods.append(elapsed)
        per_step.append({a: positive[a] - before[a] for a in positive})
    steps = len(system.plan)
    error = float(np.max(np.abs(x - x0)))
    return Replay(True, "", error, {a: v / steps for a, v in work.items()},
                  {a: v / steps for a, v in positive.items()}, np.array(periods), x, samples=samples,
                  step_positive_work=tuple(per_step), friction_needed=max(friction, impact_friction),
                  impact_friction_needed=impact_friction)


def schedule_refusal(system, problem, w) -> str:
    """Why the unknowns w are no schedule to simulate ("" if they are one): a number that is
    not finite, a duration that is not positive, a step planned longer than the simulation's
    `max_step_time`, a negative push-off or spring."""
    w = np.asarray(w, dtype=float)
    if w.shape != (system.n_w,):
        return f"{w.size} unknowns where the plan and actuators have {system.n_w}"
    if not np.all(np.isfinite(w)):
        return "an unknown is not a finite number"
    limit = SimulationSettings().max_step_time * WalkerModel(problem).time_scale
    for k, step in enumerate(system.columns):
        durations = np.array([w[cols.duration] for phase in step for cols in phase])
        if np.any(durations <= 0):
            return f"an interval of step {k + 1} has a duration <= 0"
        if durations.sum() > limit:
            return f"step {k + 1} is planned to last {durations.sum():.3g} s, beyond the simulation's {limit:.3g} s"
    impulses = [w[c] for c in system.impulse_columns if c is not None]
    if np.any(np.array(impulses) < 0):
        return "a push-off impulse is negative (the trailing leg cannot pull on the ground)"
    if system.spring_column is not None and w[system.spring_column] < 0:
        return "the hip spring's stiffness is negative"
    return ""


def _power(actuator: Actuator, torque: float, y) -> float:
    """The power of a torque at state y (W)."""
    if actuator is Actuator.HIP:
        return torque * (y[3] - y[2])
    return torque * y[2]
