"""Whether a periodic motion is a walk of the model at all: the stance foot's normal
ground reaction stays positive (no lift-off), the friction it needs stays within the
problem's `friction_coefficient`, and the swing foot stays above the slope ahead of the
stance foot until its heel strike, and the stance leg keeps rotating forwards
(docs/theory/continuation.md#physical-limits).

The model holds the stance foot on the ground and lets it roll without slip
(assumptions A1-A2 of docs/theory/walker.md); these margins say where that holds.  The
same numbers are continuation's stopping tests and a solved gait's `ground_contact`."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from gaitopt.base.evaluation import mapped
from gaitopt.hybrid.events import min_heel_strike_gap
from gaitopt.hybrid.integrator import StepIntegrator
from gaitopt.hybrid.simulation import simulate
from gaitopt.hybrid.steps import SimulationSettings
from gaitopt.model.problem import Problem
from gaitopt.model.walker import HIP_MASS, STANCE_MASS, SWING_MASS, WalkerModel


@dataclass(frozen=True)
class GroundContact:
    """The physical margins of a periodic motion over its period."""

    least_normal_reaction: float
    """N: the least normal ground reaction on the stance foot (negative: it would lift off)."""
    body_weight: float
    """N: the walker's whole weight, m g, the scale of the reactions."""
    friction_needed: float
    """The least coefficient of static friction that holds the feet without slip: the
    largest |F_t / F_n| over the stance phases and of the heel-strike impulses (inf where
    the normal reaction is not positive)."""
    impact_friction_needed: float
    """The largest |P_t / P_n| of the heel-strike impulses alone (part of `friction_needed`)."""
    least_impact_normal: float
    """N s: the least normal component of a heel-strike impulse (negative: the ground would
    have to pull the landing foot)."""
    least_trailing_lift_off: float
    """m/s: the least speed at which the trailing foot leaves the slope just after a heel
    strike (assumption A2: it leaves without an impulse; negative: it would be driven into the
    slope, an impact on both feet that the model does not have)."""
    friction_coefficient: float | None
    """The problem's coefficient of static friction (None: not checked)."""
    swing_clearance: float
    """m: the least height of the swing foot above the slope while ahead of the stance
    foot, before its final descent onto the heel strike (inf: never ahead); the continuous
    motion's, located by `least_swing_clearance`."""
    least_stance_rate: float = math.inf
    """rad/s: the least angular rate of the stance leg within a step (zero: it stops, and
    the simulator's walk falls backwards there); the continuous motion's near zero, the scan
    grid's least (within about 1e-3 of the largest rate) further from it (`least_stance_rate`)."""
    least_strike_speed: float = math.inf
    """m/s: the least speed at which the swing foot's lowest point descends onto the slope
    at a heel strike (zero: the strike grazes the slope; negative: the foot reaches it from
    below, rising out of its dip through the slope, which is no heel strike of the model)."""

    @property
    def lifts_off(self) -> bool:
        return self.least_normal_reaction < 0 or self.least_impact_normal < 0

    @property
    def slips(self) -> bool:
        return self.friction_coefficient is not None and self.friction_needed > self.friction_coefficient

    @property
    def swing_foot_touches(self) -> bool:
        return self.swing_clearance < 0

    @property
    def trailing_foot_stays(self) -> bool:
        """The trailing foot does not leave the slope at some heel strike (assumption A2 fails)."""
        return self.least_trailing_lift_off < 0

    @property
    def stance_stops(self) -> bool:
        """The stance leg's rate falls to zero within a step: the model's backward fall (the
        simulator's grid can miss a dip of micro-radians per second between its samples)."""
        return self.least_stance_rate <= 0

    @property
    def strike_grazes(self) -> bool:
        """A heel strike at which the swing foot does not descend onto the slope: it rises to
        it out of its dip through the slope (the simulator sees no heel strike there)."""
        return self.least_strike_speed <= 0

    @property
    def walkable(self) -> bool:
        """The stance foot holds: no lift-off and no slip, and the stance leg never stops.  (A swing foot that dips through
        the slope is not judged here: like the thesis' walkers, the model lets a knee-less
        swing leg pass the ground near mid-stance; continuation reports where such a dip
        begins ahead of the stance foot, `swing_foot_touches`.)"""
        return not (self.lifts_off or self.slips or self.trailing_foot_stays or self.stance_stops
                    or self.strike_grazes)

    def violations(self) -> list[str]:
        """Why the stance foot does not hold, in words (empty when walkable)."""
        words = []
        if self.least_normal_reaction < 0:
            words.append(f"the stance foot's normal ground reaction falls to {self.least_normal_reaction:.4g} N "
                         f"({self.least_normal_reaction / self.body_weight:.3g} of the body weight): the ground "
                         "would have to pull the foot down, which would lift off")
        if self.least_impact_normal < 0:
            words.append(f"the heel strike's impulse has a normal component of {self.least_impact_normal:.4g} N s: "
                         "the ground would have to pull the landing foot down")
        if self.trailing_foot_stays:
            words.append(f"just after a heel strike the trailing foot moves into the slope at "
                         f"{-self.least_trailing_lift_off:.4g} m/s instead of leaving it: the impact would "
                         "take both feet, which the model's heel strike does not")
        if self.stance_stops:
            words.append(f"the stance leg's angular rate falls to {self.least_stance_rate:.3g} rad/s within a step: "
                         "it stops, where the model's walk falls backwards")
        if self.strike_grazes:
            words.append(f"at a heel strike the swing foot rises onto the slope at {-self.least_strike_speed:.3g} m/s "
                         "out of its dip through it instead of descending onto it: no heel strike of the model")
        if self.slips and not self.lifts_off:
            where = friction_place(self.friction_needed, self.impact_friction_needed)
            words.append(f"the feet need a friction coefficient of {self.friction_needed:.4g} ({where}), more "
                         f"than the problem's friction_coefficient {self.friction_coefficient:g}: they would slip")
        return words

    def to_dict(self) -> dict:
        """The margins and the verdict as plain data (a saved gait's `ground_contact`;
        an unbounded friction is null in JSON)."""
        return {**dataclasses.asdict(self), "lifts_off": self.lifts_off, "slips": self.slips,
                "trailing_foot_stays": self.trailing_foot_stays, "stance_stops": self.stance_stops,
                "strike_grazes": self.strike_grazes, "walkable": self.walkable}

    def tests(self) -> dict:
        """Continuation's test functions (docs/theory/continuation.md): each changes sign
        at its limit."""
        tests = {"lift_off": self.least_normal_reaction / self.body_weight,
                 # N s over N: the impulse's normal component in seconds of the body's weight
                 "impact_lift_off": self.least_impact_normal / self.body_weight,
                 "trailing_lift_off": self.least_trailing_lift_off,
                 "swing_contact": self.swing_clearance if np.isfinite(self.swing_clearance) else 1.0,
                 "stance_stops": self.least_stance_rate, "strike_grazes": self.least_strike_speed}
        if self.friction_coefficient is not None:
            tests["friction"] = self.friction_coefficient - self.friction_needed
        return tests


def friction_place(needed: float, impact_needed: float) -> str:
    """Where feet that need friction `needed` in all need it: "at heel strike" where the heel
    strikes' impulses need `impact_needed` >= it, else "in stance" (an impact part not known,
    NaN: in stance)."""
    return "at heel strike" if impact_needed >= needed else "in stance"


def ground_contact(problem: Problem, steps, settings: SimulationSettings, after=None) -> GroundContact:
    """The margins over a period given as `steps`: for each step, (stance leg index,
    [(phase index, state at the phase's start, duration), ...]); each phase is scanned
    on the simulator's grid and each margin's extremum refined around its grid value
    (`extremum`, `least_swing_clearance`), and each heel strike's impulse is taken between
    the scanned end of its step and the start of the next: the last step's onto the first
    of a period, or, for a walk's steps, onto `after` (the stance leg index and the
    post-impact state after the last step)."""
    model = WalkerModel(problem)
    min_gap = min_heel_strike_gap(problem, settings)
    integrators = {stance: StepIntegrator(model, stance, settings) for stance in {stance for stance, _ in steps}}
    normal, ratio, clearance, rate = np.inf, 0.0, np.inf, np.inf
    step_ends = []   # (stance, state before the heel strike, its segment) per step
    for stance, phases in steps:
        integ = integrators[stance]
        pieces, elapsed = [], 0.0
        for phase, start, duration in phases:
            start = np.asarray(start, dtype=float)
            states = integ.scan(start, phase, duration) if duration > 0 else start[:, None]
            piece = step_samples(integ, phase, states, duration).later(elapsed)
            pieces.append(piece if not pieces else piece.without_first())
            elapsed += duration
        step_ends.append((stance, states[:, -1], integ.phases.segments[phase]))
        step = StepSamples.joined(pieces)
        normal = min(normal, extremum(integ, step, lambda s: s.normal, min))
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = max(ratio, extremum(integ, step, lambda s: np.abs(s.tangential / s.normal), max))
        clearance = min(clearance, least_swing_clearance(integ, step, min_gap))
        rate = min(rate, least_stance_rate(integ, step))
    # The impulse of each heel strike: the walker's momentum change onto the next step's start.
    impulses, lift_off = [], math.inf
    strike = min(-swing_foot_rise(model, stance, before, seg) for stance, before, seg in step_ends)
    starts = [(next_stance, *next_phases[0][:2]) for next_stance, next_phases in steps[1:]]
    if after is None:
        starts.append((steps[0][0], *steps[0][1][0][:2]))
    else:
        phases = model.phases(after[0])
        starts.append((after[0], min(phases.index(float(after[1][0])), phases.count - 1), after[1]))
    for (stance, before, seg), (next_stance, phase, post) in zip(step_ends, starts):
        after_segment = model.phases(next_stance).segments[phase]
        impulses.append(momentum(model, next_stance, np.asarray(post, dtype=float), after_segment)
                        - momentum(model, stance, before, seg))
        lift_off = min(lift_off, swing_foot_rise(model, next_stance, np.asarray(post, dtype=float), after_segment))
    impact_normal = min(float(p[1]) for p in impulses)
    impact_ratio = max(abs(float(p[0] / p[1])) if p[1] > 0 else math.inf for p in impulses)
    # Where the normal reaction is not positive, |F_t / F_n| has no bound: no friction holds the foot.
    needed = math.inf if normal <= 0 or impact_normal <= 0 else max(ratio, impact_ratio)
    return GroundContact(least_normal_reaction=normal, body_weight=problem.total_mass * problem.gravity,
                         friction_needed=needed, impact_friction_needed=impact_ratio,
                         least_impact_normal=impact_normal, least_trailing_lift_off=lift_off,
                         friction_coefficient=problem.friction_coefficient,
                         swing_clearance=clearance if math.isfinite(clearance) else math.inf,
                         least_stance_rate=rate, least_strike_speed=strike)


def stance_phases(problem: Problem, steps) -> list:
    """`ground_contact`'s steps of `Step` records: (stance leg index, [(phase index, state at
    its start, duration), ...]) each."""
    names = [leg.name for leg in problem.legs]
    return [(names.index(step.stance_leg), list(zip(step.phase_indices, step.phase_states, step.phase_durations)))
            for step in steps]


def walk_contact(problem: Problem, steps, settings: SimulationSettings) -> GroundContact | None:
    """`ground_contact` over a simulated walk's `steps` (`Step` records, in order; the heel
    strikes that end them, the last onto its `state_after`), or None without a step or its
    phases' states (the pivot model)."""
    if not steps or any(not step.phase_states for step in steps):
        return None
    phases = stance_phases(problem, steps)
    return ground_contact(problem, phases, settings, after=(1 - phases[-1][0], steps[-1].state_after))


def falling_lift_off(problem: Problem, start, stance: int) -> tuple[float, float] | None:
    """(s, N): when the stance foot's normal ground reaction first reaches zero (0 if it
    starts below it; between two samples, interpolated) and how low it gets, over the
    recorded samples of the step a walk falls in, simulated again from its start; None for
    the pivot model or a reaction that stays positive."""
    if not problem.model.continuous:
        return None
    run = simulate(problem, start, 1, stance=stance, record=True)
    model = WalkerModel(problem)
    reaction, body, segments = model.functions(stance).ground_reaction, model.body(stance), model.phases(stance).segments
    times = np.array(run.trajectory.time)
    normal = np.array([float(reaction(x, body, segments[phase])[1])
                       for x, phase in zip(run.trajectory.state, run.trajectory.phase)])
    below = np.flatnonzero(normal < 0)
    if not len(below):
        return None
    k = int(below[0])
    t = times[k] if k == 0 else times[k - 1] + (times[k] - times[k - 1]) * normal[k - 1] / (normal[k - 1] - normal[k])
    return float(t - times[0]), float(normal.min())


ZOOMS = 2
"""Times the scan grid around the least swing-foot height is refined, each by the scan's
`scan_points`: 32 x 32 finer than the scan (CVODES at the simulator's tolerances), so the
clearance is the continuous motion's (to a few nm), not the coarse grid's."""


@dataclass(frozen=True)
class StepSamples:
    """A stretch of one step sampled at times `t` (s from the step's start): the states,
    the phase of each sample (that of the interval it starts), the stance foot's ground
    reaction (slope frame, N) and the swing foot's height above the slope and gap ahead of
    the stance foot (the guard's two components, m)."""

    t: np.ndarray
    states: np.ndarray
    phases: np.ndarray
    tangential: np.ndarray
    normal: np.ndarray
    heights: np.ndarray
    gaps: np.ndarray

    def without_first(self) -> StepSamples:
        return StepSamples(*(getattr(self, f.name)[..., 1:] for f in dataclasses.fields(self)))

    def later(self, offset: float) -> StepSamples:
        return dataclasses.replace(self, t=self.t + offset)

    @staticmethod
    def joined(pieces: list[StepSamples]) -> StepSamples:
        """Consecutive pieces (each in the step's times, without a repeated sample) as one.
        The last sample of a piece starts the next piece's first interval, so it takes that
        piece's phase: a refinement from it integrates the next phase's dynamics."""
        pieces = [p for p in pieces if len(p.t)]
        joined = StepSamples(*(np.concatenate([getattr(p, f.name) for p in pieces], axis=-1)
                               for f in dataclasses.fields(StepSamples)))
        ends = np.cumsum([len(p.t) for p in pieces])
        joined.phases[ends[:-1] - 1] = [p.phases[0] for p in pieces[1:]]
        return joined


def step_samples(integ: StepIntegrator, phase: int, states: np.ndarray, duration: float) -> StepSamples:
    """The scan's states of `phase`, spaced evenly over `duration`, and what is read at them."""
    n = states.shape[1]
    segment = integ.phases.segments[phase]
    grf = mapped(integ.functions.ground_reaction, n)(states, integ.body, segment)[0].reshape(-1, n)
    guard = mapped(integ.functions.guard, n)(states, integ.body, segment, integ.swing_foot)[0].reshape(-1, n)
    t = np.linspace(0.0, duration, n) if n > 1 else np.zeros(1)
    return StepSamples(t, states, np.full(n, phase), grf[0], grf[1], guard[0], guard[1])


def zoomed(integ: StepIntegrator, samples: StepSamples, k: int) -> StepSamples | None:
    """The two sampling intervals either side of sample k, scanned again on a grid
    `scan_points` times finer (None: no interval of positive length there)."""
    pieces = []
    for j in (k - 1, k):
        if 0 <= j < len(samples.t) - 1 and samples.t[j + 1] > samples.t[j]:
            dt = samples.t[j + 1] - samples.t[j]
            states = integ.scan(samples.states[:, j], int(samples.phases[j]), dt)
            piece = step_samples(integ, int(samples.phases[j]), states, dt).later(samples.t[j])
            pieces.append(piece if not pieces else piece.without_first())
    return StepSamples.joined(pieces) if pieces else None


def extremum(integ: StepIntegrator, step: StepSamples, value, pick, zooms: int = 1) -> float:
    """The least or largest (`pick` = min or max) of `value(samples)` over the step, NaN
    ignored: on the scan grid, and where that lies inside the step (not at its start or
    end, where the sample is exact), on the grid refined `zooms` times around it (a smooth
    extremum between two samples is then within (dt / 32^zooms)^2 of the motion's)."""
    def best_of(values: np.ndarray) -> tuple[int, float]:
        k = int(np.nanargmin(values) if pick is min else np.nanargmax(values))
        return k, float(values[k])

    values = value(step)
    if np.all(np.isnan(values)):
        return math.nan
    k, best = best_of(values)
    samples = step
    for _ in range(zooms):
        fine = zoomed(integ, samples, k) if 0 < k < len(values) - 1 and math.isfinite(best) else None
        if fine is None or np.all(np.isnan(values := value(fine))):
            break
        samples = fine
        k, found = best_of(values)
        best = pick(best, found)
    return best


NEAR_STOP = 0.01
"""Below this share of a step's largest stance rate its least is refined (`least_stance_rate`)."""


def least_stance_rate(integ: StepIntegrator, step: StepSamples) -> float:
    """rad/s: the least stance rate of a step.  Near zero, a limit continuation locates, it
    is refined twice (once left it 5e-7 rad/s off); further from it the scan grid's least
    (32 intervals a phase) is kept: within about 1e-3 of the step's largest rate (an outside
    check: 0.41747 for the motion's 0.41702 rad/s, the Goswami gait at 3 deg), it does not
    change sign and saves a continuation point a tenth of its time."""
    rates = step.states[2]
    least = float(np.nanmin(rates))
    if least >= NEAR_STOP * float(np.nanmax(np.abs(rates))):
        return least
    return extremum(integ, step, lambda s: s.states[2], min, zooms=2)


def least_swing_clearance(integ: StepIntegrator, step: StepSamples, min_gap: float) -> float:
    """m: the least height of the swing foot above the slope while it is more than `min_gap`
    ahead of the stance foot, before its final descent onto the heel strike (inf: never
    ahead).  The least such height is found on the scan grid, then the grid around it is
    refined `ZOOMS` times by scanning its two intervals again; where it lies where the foot
    passes `min_gap` (as it usually does: the knee-less swing foot is lowest beside the
    stance foot), that crossing is interpolated on the finest grid."""
    # The final descent onto the heel strike is expected; a dip before it is not.
    i = len(step.heights) - 1
    while i > 0 and step.heights[i - 1] >= step.heights[i]:
        i -= 1
    descent = step.t[i]
    ahead = (step.gaps > min_gap) & (np.arange(len(step.t)) < i)
    if not np.any(ahead):
        return math.inf
    samples = step
    for _ in range(ZOOMS):
        finer = zoomed(integ, samples, int(np.flatnonzero(ahead)[np.argmin(samples.heights[ahead])]))
        if finer is None:
            break
        samples = finer
        ahead = (samples.gaps > min_gap) & (samples.t < descent)
    k = int(np.flatnonzero(ahead)[np.argmin(samples.heights[ahead])])
    least = float(samples.heights[k])
    if k > 0 and samples.gaps[k - 1] <= min_gap:
        s = (min_gap - samples.gaps[k - 1]) / (samples.gaps[k] - samples.gaps[k - 1])
        least = min(least, float(samples.heights[k - 1] + s * (samples.heights[k] - samples.heights[k - 1])))
    return least


def along_motion(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """States a small time h ahead of and behind x along its angular velocities, and h: for
    central differences of positions along the motion."""
    h = 1e-6 / max(1.0, float(np.max(np.abs(x[2:]))))
    ahead, behind = x.copy(), x.copy()
    ahead[:2] += h * x[2:]
    behind[:2] -= h * x[2:]
    return ahead, behind, h


def swing_foot_rise(model: WalkerModel, stance: int, x: np.ndarray, segment) -> float:
    """m/s: the rate at which the swing foot's lowest point rises from the slope at state x
    (the guard's height along the motion).  Just after a heel strike the swing foot is the
    trailing foot, on the slope: it must rise (assumption A2); just before one it must fall."""
    guard, body, swing = model.numeric(stance)["guard"], model.body(stance), model.foot(1 - stance)
    ahead, behind, h = along_motion(x)
    return float((guard(ahead, body, segment, swing)[0][0] - guard(behind, body, segment, swing)[0][0]) / (2 * h))


def momentum(model: WalkerModel, stance: int, x: np.ndarray, segment) -> np.ndarray:
    """The walker's linear momentum (slope frame, kg m/s) at state x on the stance segment:
    its three point masses' velocities by a central difference of their positions along
    the motion (the rolling contact moves with the stance angle).  The ground's heel-strike
    impulse is its change across the impact, the trailing foot leaving without one
    (assumption A2)."""
    points, body = model.numeric(stance)["points"], model.body(stance)
    ahead, behind, h = along_motion(x)
    velocity = (points(ahead, body, segment)[0] - points(behind, body, segment)[0]) / (2 * h)
    masses = body[[HIP_MASS, STANCE_MASS, SWING_MASS]]
    return velocity[:, 1:4] @ masses


def swing_foot_height(problem: Problem, x, stance: int | None = None) -> float:
    """m: the height above the slope of the swing foot's lowest point at state x (stance
    leg `stance`, default the problem's `first_stance`): at a post-impact state the
    trailing foot is on the slope, 0."""
    return swing_foot_place(problem, x, stance)[0]


def swing_foot_place(problem: Problem, x, stance: int | None = None) -> tuple[float, float]:
    """m: (height above the slope, distance ahead of the stance contact along it) of the
    swing foot's lowest point at state x: the heel-strike guard's two parts."""
    model = WalkerModel(problem)
    stance = problem.first_stance if stance is None else stance
    x = np.asarray(x, dtype=float)
    phases = model.phases(stance)
    segment = phases.segments[min(phases.index(float(x[0])), phases.count - 1)]
    guard = model.numeric(stance)["guard"]
    height, ahead = np.ravel(guard(x, model.body(stance), segment, model.foot(1 - stance))[0])[:2]
    return float(height), float(ahead)


def trailing_foot_on_slope(problem: Problem, x, stance: int, angle: int, tol: float = 1e-13) -> np.ndarray | None:
    """The state x with its leg angle `angle` (0 stance, 1 swing) solved so that the swing
    foot's lowest point is on the slope (height 0) behind the stance contact by at least
    the heel-strike gap, the trailing foot of a post-impact state; by the secant method
    from minus the other leg's angle (the answer for point feet and equal legs).  None where
    it does not converge within 40 iterations, leaves +-pi/2, or puts the foot ahead or on
    the stance foot (the legs together): no post-impact pose."""
    x = np.array(x, dtype=float)

    def height(value):
        y = x.copy()
        y[angle] = value
        return swing_foot_place(problem, y, stance)[0]

    a = -x[1 - angle]
    b = a + 1e-4
    fa, fb = height(a), height(b)
    for _ in range(40):
        if abs(fb) <= tol:
            x[angle] = b
            behind = -swing_foot_place(problem, x, stance)[1]
            return x if behind >= min_heel_strike_gap(problem, SimulationSettings()) else None
        if fb == fa or not abs(b) < np.pi / 2:
            return None
        a, b, fa = b, b - fb * (b - a) / (fb - fa), fb
        fb = height(b)
    return None
