"""Basins of attraction of a gait (thesis Fig 3.9, `gaitopt basin`).

A grid of initial post-impact states in a 2-D slice around the gait: two named
coordinates of the state (`COORDINATES`) vary over `span` either side of the
gait's first post-impact state, the other two stay on the gait (default: stance
angle against stance angular rate, as Schwab and Wisse 2001 and the thesis draw
it).  Every state is simulated for up to `steps` steps and classified:

* CONVERGED: a post-impact state within `tol` (max norm) of the gait's;
* OTHER: not the gait, but the last post-impact states repeat with period P <= 8
  to `tol` (another attractor; its period is recorded);
* FELL_BACKWARDS / FELL_HIP / NO_HEEL_STRIKE: how the walker fell;
* UNDECIDED: none of these within `steps` steps.

The simulation is batched: all states of a chunk advance together through one
CasADi function mapped over the chunk (a classical RK4 step of size h of the
single-support equations, h per state), events are detected by sign changes over
each step and located by secant iterations on the step size, then applied
(phase boundary: the next contact segment; heel strike: the impact map, mapped;
falls: marked).  No Python loop runs over states.  RK4 with h = `dt` (5 ms) has
a local error far below `tol`; the result is checked against the event-resolved
CVODES simulation in the tests.  Large grids are split into chunks run on Dask
(the sweep's local cluster, or a scheduler).
"""

from __future__ import annotations

import enum
import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitopt.hybrid.steps import SimulationSettings
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.gait import Gait

COORDINATES = ("stance_angle", "swing_angle", "stance_rate", "swing_rate")


class BasinOutcome(enum.IntEnum):
    CONVERGED = 0
    OTHER = 1
    FELL_BACKWARDS = 2
    FELL_HIP = 3
    NO_HEEL_STRIKE = 4
    UNDECIDED = 5


@dataclass(frozen=True)
class BasinSettings:
    grid: int = 41
    """Points along each axis of the slice."""
    steps: int = 40
    """Steps simulated at most per state."""
    plane: tuple[str, str] = ("stance_angle", "stance_rate")
    span: tuple[float, float] = (0.1, 0.5)
    """Half-width of the slice along each axis (rad, rad/s)."""
    dt: float = 0.005
    """RK4 step (s)."""
    tol: float = 1e-4
    """Max-norm distance that counts as the same post-impact state."""
    max_step_time: float = 5.0
    """A step without heel strike after this long (s) is a fall."""
    chunk: int = 400
    """States per Dask task."""

    def __post_init__(self):
        for name in self.plane:
            if name not in COORDINATES:
                raise ValueError(f"BasinSettings.plane: {name!r} is not one of {', '.join(COORDINATES)}")
        if len(set(self.plane)) != 2:
            raise ValueError("BasinSettings.plane needs two different coordinates")
        if self.grid < 2 or self.steps < 1 or not self.dt > 0 or not self.tol > 0:
            raise ValueError("BasinSettings: grid >= 2, steps >= 1, dt > 0 and tol > 0")


@dataclass(frozen=True)
class Basin:
    problem_name: str
    plane: tuple[str, str]
    axis_x: np.ndarray
    axis_y: np.ndarray
    outcome: np.ndarray        # (grid_y, grid_x) BasinOutcome values
    period: np.ndarray         # attractor period where OTHER, else 0
    steps_taken: np.ndarray
    gait_point: tuple[float, float]

    @property
    def area(self) -> float:
        """The fraction of the slice that converges to the gait: a robustness descriptor."""
        return float(np.mean(self.outcome == BasinOutcome.CONVERGED))

    def counts(self) -> dict[str, int]:
        return {o.name.lower(): int(np.sum(self.outcome == o)) for o in BasinOutcome}


def _rk4(ode, x, body, seg, h):
    k1 = ode(x, body, seg)
    k2 = ode(x + h / 2 * k1, body, seg)
    k3 = ode(x + h / 2 * k2, body, seg)
    k4 = ode(x + h * k3, body, seg)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


@functools.lru_cache(maxsize=16)
def _batch_functions(structures: tuple, n: int):
    """(step, events, impact) mapped over n states for one stance's foot structures."""
    from gaitopt.model.shapes import SegmentKind
    from gaitopt.model.walker import step_functions

    f = step_functions(*structures)
    x = ca.SX.sym("x", 4)
    body = ca.SX.sym("body", f.ode[SegmentKind.GENERAL].size1_in(1))
    seg = ca.SX.sym("seg", f.ode[SegmentKind.GENERAL].size1_in(2))
    h = ca.SX.sym("h")
    ode = f.ode[SegmentKind.GENERAL]
    step = ca.Function("rk4", [x, body, seg, h], [_rk4(ode, x, body, seg, h)])
    swing = ca.SX.sym("swing", f.guard.size1_in(3))
    theta_next = ca.SX.sym("theta_next")
    table = f.events[SegmentKind.GENERAL](x, body, seg, swing, theta_next)
    gap = f.guard(x, body, seg, swing)[1]
    events = ca.Function("events", [x, body, seg, swing, theta_next], [ca.vertcat(table[:, 0], gap)])
    return (step.map(n), events.map(n), f.impact.map(n))


def simulate_batch(problem, states: np.ndarray, stance: int, gait_states: list[tuple[int, np.ndarray]],
                   settings: BasinSettings) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Simulate `states` (n x 4, all starting in single support on leg `stance`) and
    classify them (module docstring).  Returns outcome, period, steps taken and the
    last post-impact state (n x 4, NaN before the first heel strike)."""
    model = WalkerModel(problem)
    n = len(states)
    x = np.array(states, dtype=float).T.copy()           # 4 x n
    stance_of = np.full(n, stance)
    phases = [model.phases(s) for s in (0, 1)]
    # Per stance: the segments and the boundaries (padded), indexed by phase, vectorised.
    width = max(len(p.segments) for p in phases)
    seg_table = np.stack([np.vstack([p.segments] + [p.segments[-1:]] * (width - len(p.segments))) for p in phases])
    next_table = np.stack([np.concatenate([p.boundaries, np.full(width - len(p.boundaries), 1e9)]) for p in phases])

    def phase_at(theta, legs):
        return np.where(legs == 0, np.searchsorted(phases[0].boundaries, theta, side="right"),
                        np.searchsorted(phases[1].boundaries, theta, side="right"))

    phase = phase_at(x[0], stance_of)
    clock = np.zeros(n)
    steps = np.zeros(n, dtype=int)
    outcome = np.full(n, -1)
    period = np.zeros(n, dtype=int)
    history = np.full((n, 9, 4), np.nan)                 # the last nine post-impact states
    min_gap = SimulationSettings().min_heel_strike_gap * min(leg.length for leg in problem.legs)
    tools = [_batch_functions(model.structures(s), n) for s in (0, 1)]
    bodies = [model.body(s) for s in (0, 1)]
    swings = [model.foot(1 - s) for s in (0, 1)]

    def segments():
        return seg_table[stance_of, phase].T

    def theta_next():
        return next_table[stance_of, phase]

    def evaluate_step(xx, h):
        out = np.empty_like(xx)
        seg = segments()
        for s in (0, 1):
            mask = stance_of == s
            if mask.any():
                out[:, mask] = np.array(tools[s][0](xx, bodies[s], seg, h), dtype=float)[:, mask]
        return out

    def evaluate_events(xx):
        out = np.empty((5, n))
        seg, nxt = segments(), theta_next()
        for s in (0, 1):
            mask = stance_of == s
            if mask.any():
                out[:, mask] = np.array(tools[s][1](xx, bodies[s], seg, swings[s], nxt), dtype=float)[:, mask]
        return out

    active = np.ones(n, dtype=bool)
    ev0 = evaluate_events(x)
    while active.any():
        h = np.where(active, settings.dt, 0.0)
        x1 = evaluate_step(x, h)
        ev1 = evaluate_events(x1)
        # crossings: boundary upwards (value theta - next), the others downwards
        crossed = np.zeros((4, n), dtype=bool)
        crossed[0] = (ev0[0] < 0) & (ev1[0] >= 0)
        crossed[1] = (ev0[1] > 0) & (ev1[1] <= 0)
        crossed[2] = (ev0[2] > 0) & (ev1[2] <= 0)
        crossed[3] = (ev0[3] > 0) & (ev1[3] <= 0) & (ev1[4] > min_gap)
        crossed &= active
        # the earliest crossing per state, by linear interpolation, refined by secant steps
        with np.errstate(divide="ignore", invalid="ignore"):
            fraction = np.where(crossed, ev0[:4] / (ev0[:4] - ev1[:4]), np.inf)
        which = np.argmin(fraction, axis=0)
        hit = crossed.any(axis=0)
        tau = np.where(hit, np.clip(fraction[which, np.arange(n)], 0, 1) * settings.dt, h)
        if hit.any():
            lo, hi = np.zeros(n), np.full(n, settings.dt)
            v_lo, v_hi = ev0[which, np.arange(n)], ev1[which, np.arange(n)]
            for _ in range(4):
                xt = evaluate_step(x, np.where(hit, tau, 0.0))
                vt = evaluate_events(xt)[which, np.arange(n)]
                left = np.sign(vt) == np.sign(v_lo)
                lo, v_lo = np.where(left, tau, lo), np.where(left, vt, v_lo)
                hi, v_hi = np.where(left, hi, tau), np.where(left, v_hi, vt)
                with np.errstate(divide="ignore", invalid="ignore"):
                    tau = np.where(hit & (v_lo != v_hi), lo + (hi - lo) * v_lo / (v_lo - v_hi), tau)
            x1 = np.where(hit, evaluate_step(x, np.where(hit, tau, 0.0)), x1)
        x = np.where(active, x1, x)
        clock += np.where(active, tau, 0.0)
        # apply the events
        boundary = hit & (which == 0)
        # past any empty phase (a segment of zero length ends where it begins)
        phase = np.where(boundary, np.maximum(phase + 1, phase_at(x[0], stance_of)), phase)
        outcome[hit & (which == 1)] = BasinOutcome.FELL_BACKWARDS
        outcome[hit & (which == 2)] = BasinOutcome.FELL_HIP
        strike = hit & (which == 3)
        late = active & ~hit & (clock > settings.max_step_time)
        outcome[late] = BasinOutcome.NO_HEEL_STRIKE
        if strike.any():
            seg = segments()
            for s in (0, 1):
                mask = strike & (stance_of == s)
                if mask.any():
                    x_plus, seg_plus = tools[s][2](x, bodies[s], seg, swings[s])
                    x[:, mask] = np.array(x_plus, dtype=float)[:, mask]
            stance_of = np.where(strike, 1 - stance_of, stance_of)
            phase = np.where(strike, phase_at(x[0], stance_of), phase)
            clock[strike] = 0.0
            steps[strike] += 1
            history[strike] = np.roll(history[strike], 1, axis=1)
            history[strike, 0] = x.T[strike]
            on_gait = np.zeros(n, dtype=bool)
            for leg, g in gait_states:
                on_gait |= (stance_of == leg) & (np.max(np.abs(x.T - g), axis=1) < settings.tol)
            outcome[strike & on_gait] = BasinOutcome.CONVERGED
            done = strike & ~on_gait & (steps >= settings.steps)
            if done.any():
                repeats = np.array([np.max(np.abs(history[:, 0] - history[:, p]), axis=1) < settings.tol
                                    for p in range(1, 9)])          # (8, n); NaN compares False
                found = np.where(repeats.any(axis=0), np.argmax(repeats, axis=0) + 1, 0)
                outcome[done] = np.where(found[done] > 0, BasinOutcome.OTHER, BasinOutcome.UNDECIDED)
                period[done] = found[done]
        active = outcome < 0
        ev0 = evaluate_events(x)
    return outcome, period, steps, history[:, 0]


def gait_points(gait: Gait) -> list[tuple[int, np.ndarray]]:
    """The gait's post-impact states with their stance leg; with identical legs a state
    is the gait whichever leg stands."""
    names = [leg.name for leg in gait.problem.legs]
    legs = (0, 1) if gait.problem.identical_legs else None
    return [(leg, np.array(step.state_start)) for step in gait.steps
            for leg in (legs or (names.index(step.stance_leg),))]


def basin(gait: Gait, settings: BasinSettings = BasinSettings(), client=None) -> Basin:
    """The basin of attraction of a converged gait in a 2-D slice (module docstring);
    chunks of the grid run on `client` (a Dask client) if given, else here."""
    if not gait.converged:
        raise ValueError(f"no basin of an unconverged gait: {gait.reason}")
    centre = np.array(gait.state0, dtype=float)
    i, j = (COORDINATES.index(name) for name in settings.plane)
    axis_x = centre[i] + np.linspace(-settings.span[0], settings.span[0], settings.grid)
    axis_y = centre[j] + np.linspace(-settings.span[1], settings.span[1], settings.grid)
    states = np.tile(centre, (settings.grid * settings.grid, 1))
    gx, gy = np.meshgrid(axis_x, axis_y)
    states[:, i], states[:, j] = gx.ravel(), gy.ravel()
    gait_states = gait_points(gait)
    chunks = [states[k:k + settings.chunk] for k in range(0, len(states), settings.chunk)]
    if client is None:
        results = [simulate_batch(gait.problem, c, gait.stance0, gait_states, settings) for c in chunks]
    else:
        futures = [client.submit(simulate_batch, gait.problem, c, gait.stance0, gait_states, settings, pure=False,
                                 retries=3) for c in chunks]
        results = client.gather(futures)
    outcome = np.concatenate([r[0] for r in results]).reshape(settings.grid, settings.grid)
    period = np.concatenate([r[1] for r in results]).reshape(settings.grid, settings.grid)
    steps = np.concatenate([r[2] for r in results]).reshape(settings.grid, settings.grid)
    return Basin(gait.problem.name, settings.plane, axis_x, axis_y, outcome, period, steps,
                 (float(centre[i]), float(centre[j])))
