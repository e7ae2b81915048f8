"""Many walks at once: a batch of starting states advanced together, for basins of
attraction (thesis Fig 3.9; docs/theory/sweeps.md).

All states of a batch advance together through one CasADi function mapped over
the batch (a classical RK4 step of size h of the single-support equations, h per
state).  Events are detected by sign changes over each step (`events.crossed`,
the same tests as the event-resolved simulation) and located by secant
iterations on the step size, then applied (phase boundary: the next contact
segment; heel strike: the impact map, mapped; falls: marked).  No Python loop
runs over states.  RK4 with a 5 ms step has a local error far below the
tolerance that classifies the walks; the result is checked against the
event-resolved CVODES simulation in the tests.
"""

from __future__ import annotations

import enum
import functools

import casadi as ca
import numpy as np

from gaitopt.base import interrupts
from gaitopt.hybrid.events import crossed, min_heel_strike_gap
from gaitopt.hybrid.steps import SimulationSettings
from gaitopt.model.shapes import SegmentKind
from gaitopt.model.walker import (
    EVENT_BACKWARDS,
    EVENT_GUARD,
    EVENT_HIP,
    WalkerModel,
    step_functions,
)

HISTORY = 9
"""Post-impact states remembered per walk: periods up to HISTORY - 1 are recognised."""

APPROACH_MARGIN = 1e-3
"""A repeating walk is still closing in on the gait where its distance to it falls by more
than this times `tol` each period (`BatchWalk.approaching`)."""


class BasinOutcome(enum.IntEnum):
    """How one walk of a batch ended."""

    CONVERGED = 0
    OTHER = 1
    FELL_BACKWARDS = 2
    FELL_HIP = 3
    NO_HEEL_STRIKE = 4
    UNDECIDED = 5
    NO_POSE = 6
    """A grid state of a basin's slice where the trailing foot cannot be on the slope: no
    post-impact state, not walked (`periodic.basins`)."""


def rk4(ode, x, body, seg, h):
    """One classical Runge-Kutta step of size h."""
    k1 = ode(x, body, seg)
    k2 = ode(x + h / 2 * k1, body, seg)
    k3 = ode(x + h / 2 * k2, body, seg)
    k4 = ode(x + h * k3, body, seg)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@functools.lru_cache(maxsize=16)
def batch_functions(structures: tuple, n: int):
    """(step, events, impact) mapped over n states for one stance's foot structures."""
    f = step_functions(*structures)
    x = ca.SX.sym("x", 4)
    body = ca.SX.sym("body", f.ode[SegmentKind.GENERAL].size1_in(1))
    seg = ca.SX.sym("seg", f.ode[SegmentKind.GENERAL].size1_in(2))
    h = ca.SX.sym("h")
    ode = f.ode[SegmentKind.GENERAL]
    step = ca.Function("rk4", [x, body, seg, h], [rk4(ode, x, body, seg, h)])
    swing = ca.SX.sym("swing", f.guard.size1_in(3))
    theta_next = ca.SX.sym("theta_next")
    table = f.events[SegmentKind.GENERAL](x, body, seg, swing, theta_next)
    gap = f.guard(x, body, seg, swing)[1]
    events = ca.Function("events", [x, body, seg, swing, theta_next], [ca.vertcat(table[:, 0], gap)])
    return (step.map(n), events.map(n), f.impact.map(n))


class BatchWalk:
    """The state of n walks advancing together (4 x n states, per walk its stance leg,
    phase, time in the step, steps taken, outcome and recent post-impact states)."""

    def __init__(self, problem, states: np.ndarray, stance: int, settings, attracting: bool = True):
        model = WalkerModel(problem)
        self.settings, self.attracting = settings, attracting
        self.n = n = len(states)
        self.x = np.array(states, dtype=float).T.copy()
        self.stance = np.full(n, stance)
        self.phases = [model.phases(s) for s in (0, 1)]
        # Per stance: the segments and the boundaries (padded), indexed by phase.
        width = max(len(p.segments) for p in self.phases)
        self.seg_table = np.stack([np.vstack([p.segments] + [p.segments[-1:]] * (width - len(p.segments)))
                                   for p in self.phases])
        self.next_table = np.stack([np.concatenate([p.boundaries, np.full(width - len(p.boundaries), 1e9)])
                                    for p in self.phases])
        self.phase = self.phase_at(self.x[0])
        self.clock = np.zeros(n)
        self.steps = np.zeros(n, dtype=int)
        self.outcome = np.full(n, -1)
        self.period = np.zeros(n, dtype=int)
        self.history = np.full((n, HISTORY, 4), np.nan)
        self.min_gap = min_heel_strike_gap(problem, SimulationSettings())
        self.tools = [batch_functions(model.structures(s), n) for s in (0, 1)]
        self.bodies = [model.body(s) for s in (0, 1)]
        self.swings = [model.foot(1 - s) for s in (0, 1)]

    @property
    def active(self) -> np.ndarray:
        return self.outcome < 0

    def phase_at(self, theta) -> np.ndarray:
        return np.where(self.stance == 0, np.searchsorted(self.phases[0].boundaries, theta, side="right"),
                        np.searchsorted(self.phases[1].boundaries, theta, side="right"))

    def segments(self) -> np.ndarray:
        return self.seg_table[self.stance, self.phase].T

    def step(self, x, h) -> np.ndarray:
        """Every walk's state one RK4 step of size h (per walk) on from x."""
        out = np.empty_like(x)
        seg = self.segments()
        for s in (0, 1):
            mask = self.stance == s
            if mask.any():
                out[:, mask] = np.array(self.tools[s][0](x, self.bodies[s], seg, h), dtype=float)[:, mask]
        return out

    def events(self, x) -> np.ndarray:
        """The event functions (rows: boundary, backwards, hip, guard; then the gap)."""
        out = np.empty((5, self.n))
        seg, theta_next = self.segments(), self.next_table[self.stance, self.phase]
        for s in (0, 1):
            mask = self.stance == s
            if mask.any():
                out[:, mask] = np.array(self.tools[s][1](x, self.bodies[s], seg, self.swings[s], theta_next),
                                        dtype=float)[:, mask]
        return out

    def advance(self, ev0) -> tuple[np.ndarray, np.ndarray]:
        """One step of `settings.dt` for the active walks, ended early at the first
        event of each; returns which walks met an event and which event."""
        n, dt, active = self.n, self.settings.dt, self.active
        h = np.where(active, dt, 0.0)
        x1 = self.step(self.x, h)
        ev1 = self.events(x1)
        met = np.array([crossed(which, ev0[which], ev1[which]) for which in range(4)])
        met[EVENT_GUARD] &= ev1[4] > self.min_gap
        met &= active
        # the earliest crossing per walk, by linear interpolation, refined by secant steps
        with np.errstate(divide="ignore", invalid="ignore"):
            fraction = np.where(met, ev0[:4] / (ev0[:4] - ev1[:4]), np.inf)
        which = np.argmin(fraction, axis=0)
        hit = met.any(axis=0)
        tau = np.where(hit, np.clip(fraction[which, np.arange(n)], 0, 1) * dt, h)
        if hit.any():
            lo, hi = np.zeros(n), np.full(n, dt)
            v_lo, v_hi = ev0[which, np.arange(n)], ev1[which, np.arange(n)]
            for _ in range(4):
                vt = self.events(self.step(self.x, np.where(hit, tau, 0.0)))[which, np.arange(n)]
                left = np.sign(vt) == np.sign(v_lo)
                lo, v_lo = np.where(left, tau, lo), np.where(left, vt, v_lo)
                hi, v_hi = np.where(left, hi, tau), np.where(left, v_hi, vt)
                with np.errstate(divide="ignore", invalid="ignore"):
                    tau = np.where(hit & (v_lo != v_hi), lo + (hi - lo) * v_lo / (v_lo - v_hi), tau)
            x1 = np.where(hit, self.step(self.x, np.where(hit, tau, 0.0)), x1)
        self.x = np.where(active, x1, self.x)
        self.clock += np.where(active, tau, 0.0)
        return hit, which

    def apply(self, hit, which, gait_states) -> None:
        """The located events: the next phase, falls, heel strikes."""
        active = self.active
        boundary = hit & (which == 0)
        # past any empty phase (a segment of zero length ends where it begins)
        self.phase = np.where(boundary, np.maximum(self.phase + 1, self.phase_at(self.x[0])), self.phase)
        self.outcome[hit & (which == EVENT_BACKWARDS)] = BasinOutcome.FELL_BACKWARDS
        self.outcome[hit & (which == EVENT_HIP)] = BasinOutcome.FELL_HIP
        late = active & ~hit & (self.clock > self.settings.max_step_time)
        self.outcome[late] = BasinOutcome.NO_HEEL_STRIKE
        strike = hit & (which == EVENT_GUARD)
        if strike.any():
            self.heel_strikes(strike, gait_states)

    def heel_strikes(self, strike, gait_states) -> None:
        """The impact map for the walks that struck, and their classification."""
        seg = self.segments()
        for s in (0, 1):
            mask = strike & (self.stance == s)
            if mask.any():
                x_plus, _ = self.tools[s][2](self.x, self.bodies[s], seg, self.swings[s])
                self.x[:, mask] = np.array(x_plus, dtype=float)[:, mask]
        self.stance = np.where(strike, 1 - self.stance, self.stance)
        self.phase = np.where(strike, self.phase_at(self.x[0]), self.phase)
        self.clock[strike] = 0.0
        self.steps[strike] += 1
        self.history[strike] = np.roll(self.history[strike], 1, axis=1)
        self.history[strike, 0] = self.x.T[strike]
        tol = self.settings.tol
        on_gait = gait_distance(self.x.T, self.stance, gait_states) < tol
        if self.attracting:
            self.outcome[strike & on_gait] = BasinOutcome.CONVERGED
            done = strike & ~on_gait & (self.steps >= self.settings.steps)
        else:   # an unstable gait: a walk still on it at the end is undecided, not a repeating walk
            done = strike & (self.steps >= self.settings.steps)
            self.outcome[done & on_gait] = BasinOutcome.UNDECIDED
            done &= ~on_gait
        if done.any():
            repeats = np.array([np.max(np.abs(self.history[:, 0] - self.history[:, p]), axis=1) < tol
                                for p in range(1, HISTORY)])          # (8, n); NaN compares False
            found = np.where(repeats.any(axis=0), np.argmax(repeats, axis=0) + 1, 0)
            # A walk still closing in on the gait, stride after stride, repeats to `tol` too
            # when it converges slowly (a multiplier 0.998: a new user's trial): undecided.
            found[self.approaching(gait_states, found)] = 0
            self.outcome[done] = np.where(found[done] > 0, BasinOutcome.OTHER, BasinOutcome.UNDECIDED)
            self.period[done] = found[done]

    def approaching(self, gait_states, period: np.ndarray) -> np.ndarray:
        """Walks repeating with `period` (0: none) whose distance to the gait (its nearest
        post-impact state of the same stance leg) fell over every `period` strikes
        remembered, by more than `APPROACH_MARGIN` times `tol`: converging slowly onto
        the gait, not repeating on another orbit (whose distance stays, to rounding)."""
        # the k-th last strike: its stance leg alternates back in time
        distance = np.column_stack([gait_distance(self.history[:, k], self.stance if k % 2 == 0 else 1 - self.stance,
                                                  gait_states) for k in range(HISTORY)])
        out = np.zeros(self.n, dtype=bool)
        margin = APPROACH_MARGIN * self.settings.tol
        for p in set(period[period > 0].tolist()):
            walks = period == p
            out[walks] = np.all([distance[walks, k] < distance[walks, k + p] - margin
                                 for k in range(HISTORY - p)], axis=0)
        return out


def gait_distance(states: np.ndarray, stance: np.ndarray, gait_states) -> np.ndarray:
    """Max-norm distance of each post-impact state (n x 4, its stance leg in `stance`) to the
    nearest of `gait_states` ((stance leg, state) pairs) of the same stance leg (inf: none;
    NaN states, not yet struck, are inf too)."""
    distance = np.full(len(states), np.inf)
    for leg, g in gait_states:
        distance = np.where(stance == leg, np.fmin(distance, np.max(np.abs(states - g), axis=1)), distance)
    return distance


def simulate_batch(problem, states: np.ndarray, stance: int, gait_states: list[tuple[int, np.ndarray]],
                   settings, attracting: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Simulate `states` (n x 4, all starting in single support on leg `stance`) and
    classify them: CONVERGED onto one of `gait_states` ((stance leg, post-impact
    state) pairs), OTHER (a repeating walk), a fall, or UNDECIDED after
    `settings.steps` steps (`settings`: dt, tol, steps, max_step_time, as
    `periodic.basins.BasinSettings`).  With `attracting` False (an unstable gait) no
    walk converges: each is followed to its end, and one still on the gait then is
    UNDECIDED.  Returns outcome, period, steps taken and the last post-impact state
    (n x 4, NaN before the first heel strike)."""
    walk = BatchWalk(problem, states, stance, settings, attracting)
    ev0 = walk.events(walk.x)
    while walk.active.any():
        interrupts.check()
        hit, which = walk.advance(ev0)
        walk.apply(hit, which, gait_states)
        ev0 = walk.events(walk.x)
    return walk.outcome, walk.period, walk.steps, walk.history[:, 0]
