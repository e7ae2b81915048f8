"""The gait a walker falls into: the attractor of its walk from the default start.

Theory and the criteria in full: docs/theory/attractor.md.

A periodic gait can be stable and yet not be what the walker does (another gait
attracts the default start, or the walker falls), and the gait of the natural
period (1 step for identical legs, a 2-step stride for different legs) can be
unstable while the walker settles into a period-doubled gait.  So the answer to
"what does the body walk" is found by walking: the walk from the default start
(`hybrid.simulation.default_state`) is simulated, extended on demand, and judged.

* **periodic, period K**: a stable K-step gait, solved by multiple shooting, that
  the walk *approaches at the rate its multipliers predict*.  Over a window of W
  periods the deviations d_m of the walk from the gait's first post-impact state
  (the walk's states at the same point of the cycle) must follow the linearised
  return map, |d_W - M^W d_0| <= tracking_tol |d_0| with M the exact Jacobian of
  the K-step return map (`orbit.ShootingSystem.monodromy`), and shrink,
  |d_W| < |d_0|; or the walk must already be on the gait (|d_W| <= on_gait_tol).
  K is the smallest period that passes.
* **falls**: the walk ends in a fall (the step and the reason are kept).
* **aperiodic**: `max_steps` steps without either: no period up to `max_period`
  repeats (period-doubled beyond it, quasi-periodic or chaotic).

The K-step gaits tried are the candidates the caller gives (the natural-period
gait when it is stable: the common case, decided after a few simulated periods)
and, on the walk, the smallest K whose post-impact states repeat to
`recurrence_tol` after K steps, solved by shooting from the walk's last K steps
(`solve_period`, supplied by the periodic-gait layer).  This module knows gaits
only by their fields (period, steps, stable, monodromy).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from gaitopt.hybrid.events import min_heel_strike_gap
from gaitopt.hybrid.simulation import simulate
from gaitopt.hybrid.steps import Outcome, SimulationSettings, Step
from gaitopt.model.problem import Problem


class AttractorKind(enum.Enum):
    """What the walk from the default start settles into."""

    PERIODIC = "periodic"
    APERIODIC = "aperiodic"
    FALLS = "falls"
    UNDETERMINED = "undetermined"
    """The simulation of the walk failed (a numerical failure, not a physical outcome), or
    it ended at `max_steps` before it could tell gaits of up to `max_period` steps."""


@dataclass(frozen=True)
class AttractorSettings:
    """How far and how closely the walk from the default start is followed."""

    max_steps: int = 1000
    """Steps simulated at most before the walk is called aperiodic."""
    max_period: int = 32
    """The longest period (steps) looked for."""
    window: int = 3
    """Periods over which the approach to a gait is checked against its multipliers."""
    tracking_tol: float = 0.25
    """Allowed mismatch between the walk and the linearised return map over the window,
    relative to the walk's deviation at the window's start."""
    recurrence_tol: float = 1e-3
    """A period K is tried by shooting once the post-impact state repeats to this after
    K steps (max norm: rad, rad/s)."""
    on_gait_tol: float = 1e-7
    """A walk this close to a gait (max norm) is on it."""
    check_every: int = 16
    """Steps between recurrence checks once the first few periods are simulated."""

    def __post_init__(self):
        for name in ("max_steps", "max_period", "window", "check_every"):
            value = getattr(self, name)
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"AttractorSettings.{name} = {value!r}: must be an integer >= 1")
        for name in ("tracking_tol", "recurrence_tol", "on_gait_tol"):
            if not getattr(self, name) > 0:
                raise ValueError(f"AttractorSettings.{name} = {getattr(self, name)!r}: must be > 0")


@dataclass(frozen=True)
class Attractor:
    """The judgement of the walk from the default start (module docstring).

    `period` is the attractor's period in steps (periodic only), `fell_at_step` the
    step that ends in a fall (falls only), `deviation` the last simulated state's
    distance from the attracting gait (max norm; periodic only), `rate` the gait's
    spectral radius (the factor by which that distance shrinks per period).
    """

    kind: AttractorKind
    period: int | None
    steps_simulated: int
    reason: str
    natural_period: int
    max_period: int = 32
    fell_at_step: int | None = None
    deviation: float = math.nan
    rate: float = math.nan

    def sentence(self, other_than=None) -> str:
        """One sentence for the user: what the walker does from the default start; with
        `other_than` (a gait it does not walk) a periodic attractor of the same period
        is called another one."""
        if other_than is not None and self.kind is AttractorKind.PERIODIC and self.period == other_than.period:
            what = {1: "period-1 gait"}.get(self.period, f"{self.period}-step gait")
            if self.period == 2 and self.natural_period == 2:
                what = "stride"
            return f"the walker settles into another {what}"
        if self.kind is AttractorKind.FALLS:
            return f"the walker falls from the default start: {self.reason}"
        if self.kind is AttractorKind.APERIODIC:
            return (f"the walker does not settle from the default start: no gait of up to {self.max_period} "
                    f"steps attracts its walk of {self.steps_simulated} steps (aperiodic)")
        if self.kind is AttractorKind.UNDETERMINED:
            return f"what the walker does from the default start is not known: {self.reason}"
        k, natural = self.period, self.natural_period
        if k == natural:
            what = "a period-1 gait, every step alike" if k == 1 else "a 2-step stride, one step on each leg"
            return f"the walker settles into {what}"
        doublings = math.log2(k / natural) if k % natural == 0 else math.nan
        base = "step" if natural == 1 else "stride"
        article = "an" if str(k).startswith("8") or k in (11, 18) else "a"
        if doublings.is_integer():
            times = "" if doublings == 1 else f" {int(doublings)} times"
            return f"the walker settles into {article} {k}-step gait: its {base} has period-doubled{times}"
        return f"the walker settles into {article} {k}-step gait"

    def to_dict(self) -> dict:
        return {"kind": self.kind.value, "period": self.period, "steps_simulated": self.steps_simulated,
                "reason": self.reason, "natural_period": self.natural_period, "max_period": self.max_period,
                "fell_at_step": self.fell_at_step,
                "deviation": self.deviation if math.isfinite(self.deviation) else None,
                "rate": self.rate if math.isfinite(self.rate) else None}


SHRUNK = 1.5
"""A last step shorter than this many minimum heel-strike gaps is named as the cause of
a fall (`Walk.fall_words`)."""


class Walk:
    """The walk from a post-impact state, extended on demand.

    `states[n]` is the post-impact state before step n (so `states[0]` is the start
    and `states[-1]` the state after the last step), `stances[n]` the index of its
    stance leg; `steps` the simulated steps; `outcome` how the last extension ended.
    """

    def __init__(self, problem: Problem, state, stance: int, settings: SimulationSettings, note: str = ""):
        self.problem, self.settings, self.note = problem, settings, note
        self.states = [np.array(state, dtype=float)]
        self.stances = [stance]
        self.steps: list[Step] = []
        self.outcome = Outcome.WALKED
        self.ending = Outcome.WALKED.value
        self._names = [leg.name for leg in problem.legs]
        # Identical legs are interchangeable: which of them is stance does not matter.
        self._same = problem.identical_legs

    @property
    def fell(self) -> bool:
        return self.outcome.fell

    @property
    def ended(self) -> bool:
        """The walk cannot be extended: it fell, or its simulation failed."""
        return self.outcome.ended_early

    def extend(self, steps: int) -> None:
        """Simulate up to `steps` more steps (fewer if the walker falls)."""
        if self.ended or steps < 1:
            return
        run = simulate(self.problem, self.states[-1], steps, stance=self.stances[-1], settings=self.settings)
        for step in run.steps:
            self.steps.append(step)
            self.stances.append(1 - self._names.index(step.stance_leg))
            self.states.append(np.array(step.state_after, dtype=float))
        self.outcome, self.ending = run.outcome, run.ending()

    def fall_words(self) -> str:
        """'in step 838 (the hip reached the slope)', and why when the steps had shrunk to
        the minimum heel-strike gap (a walker running down on level ground): a touchdown
        closer to the stance foot is no heel strike (assumption A1), so the walk falls."""
        words = f"in step {len(self.steps) + 1} ({self.ending.removeprefix('fell: ')})"
        gap = min_heel_strike_gap(self.problem, self.settings)
        if self.steps and self.steps[-1].interleg_length < SHRUNK * gap:   # the guard's gap, not the step length
            words += (f", after its steps had shrunk to {self.steps[-1].interleg_length:.4g} m between the feet, "
                      "near the minimum "
                      f"heel-strike gap of {gap:.4g} m (min_heel_strike_gap: a touchdown closer to the stance "
                      "foot is no heel strike)")
        return words

    def last_steps(self, count: int, first_stance: int | None = None) -> list[Step]:
        """The last `count` steps, ending one step earlier when that makes the first of
        them start on `first_stance`."""
        steps = self.steps[-count:]
        names = self._names
        if first_stance is not None and names.index(steps[0].stance_leg) != first_stance \
                and len(self.steps) > count:
            steps = self.steps[-count - 1:-1]
        return list(steps)

    def same_stance(self, index: int, stance: int) -> bool:
        """Is the stance leg of post-impact state `index` the leg `stance` (or its twin)?"""
        return self._same or self.stances[index] == stance

    def recurrence(self, period: int) -> float:
        """Largest change of the post-impact state over `period` steps, over the last
        `period` steps of the walk (inf if it is too short or the stances differ)."""
        n = len(self.states) - 1
        if n < 2 * period:
            return math.inf
        changes = []
        for i in range(n - period + 1, n + 1):
            if not self.same_stance(i, self.stances[i - period]):
                return math.inf
            changes.append(float(np.max(np.abs(self.states[i] - self.states[i - period]))))
        return max(changes)


@dataclass(frozen=True)
class Approach:
    """How the walk meets a gait over the last window (see the module docstring)."""

    ok: bool
    deviation: float   # |d_W|: the walk's last distance from the gait
    mismatch: float    # |d_W - M^W d_0| / |d_0|


def approach(gait, walk: Walk, settings: AttractorSettings) -> Approach | None:
    """Does the walk approach `gait` at the rate its multipliers predict?  None while the
    walk is too short to tell."""
    period = gait.period
    names = [leg.name for leg in walk.problem.legs]
    cycle = [(names.index(step.stance_leg), np.array(step.state_start, dtype=float)) for step in gait.steps]
    n = len(walk.states) - 1
    span = settings.window * period
    if n - span - period + 1 < 0:
        return None

    def offset_error(j):
        """How far the walk's last span + 1 states are from the cycle read from point j back."""
        errors = [float(np.max(np.abs(walk.states[n - i] - cycle[(j - i) % period][1]))) for i in range(span + 1)]
        return max(errors) if all(walk.same_stance(n - i, cycle[(j - i) % period][0]) for i in range(span + 1)) \
            else math.inf

    # Which point of the cycle the walk's last state is at: the one that fits the whole
    # window (near a period doubling the cycle's points come in close pairs).
    j = min(range(period), key=offset_error)
    if not math.isfinite(offset_error(j)):
        return Approach(False, math.inf, math.inf)
    last = n - j   # the walk's last state at the gait's first point
    first = last - span
    indices = range(first, last + 1, period)
    if not all(walk.same_stance(i, cycle[0][0]) for i in indices):
        return Approach(False, math.inf, math.inf)
    start = cycle[0][1]
    d_first, d_last = walk.states[first] - start, walk.states[last] - start
    size_first, deviation = float(np.max(np.abs(d_first))), float(np.max(np.abs(d_last)))
    if deviation <= settings.on_gait_tol:
        return Approach(True, deviation, 0.0)
    if not gait.stable or size_first == 0:
        return Approach(False, deviation, math.inf)
    predicted = np.linalg.matrix_power(np.asarray(gait.monodromy, dtype=float), settings.window) @ d_first
    mismatch = float(np.max(np.abs(d_last - predicted))) / size_first
    return Approach(mismatch <= settings.tracking_tol and deviation < size_first, deviation, mismatch)


def same_orbit(a, b, problem: Problem, tol: float = 1e-7) -> bool:
    """Do two gaits trace the same cycle of post-impact states (whatever point each
    starts at, and a gait walked several times over counting as itself)?"""
    names = [leg.name for leg in problem.legs]

    def points(gait):
        return [(names.index(s.stance_leg), np.array(s.state_start, dtype=float)) for s in gait.steps]

    def covered(these, those):
        return all(any((problem.identical_legs or s == t) and np.max(np.abs(x - y)) <= tol for t, y in those)
                   for s, x in these)

    pa, pb = points(a), points(b)
    return covered(pa, pb) and covered(pb, pa)


def allowed_periods(problem: Problem, settings: AttractorSettings) -> list[int]:
    """The periods a walk of this walker can have: every K for identical legs, even K
    for different ones (they alternate as stance leg)."""
    step = 1 if problem.identical_legs else 2
    return list(range(step, settings.max_period + 1, step))


def find_attractor(walk: Walk, candidates, solve_period: Callable[[list[Step]], object],
                   settings: AttractorSettings, progress: Callable[[int], None] | None = None):
    """Follow the walk until it settles onto a stable gait, falls, or runs `max_steps`.

    `candidates`: gaits tried first (the unstable and unconverged ones are ignored);
    `solve_period(steps)`: the gait of period len(steps) solved from those steps of
    the walk.  Returns (Attractor, the attracting gait or None).  `progress(steps)` is
    called as the walk grows.
    """
    problem = walk.problem
    natural = 1 if problem.identical_legs else 2
    periods = allowed_periods(problem, settings)
    gaits = [g for g in candidates if g is not None and g.converged and g.stable]
    tried: dict[int, float] = {}
    next_check = 0
    while True:
        for gait in sorted(gaits, key=lambda g: g.period):
            check = approach(gait, walk, settings)
            if check is not None and check.ok:
                gait = shortest_period(gait, walk, solve_period)
                return Attractor(AttractorKind.PERIODIC, gait.period, len(walk.steps),
                                 _approach_reason(gait, check, settings), natural,
                                 deviation=check.deviation, rate=gait.spectral_radius), gait
        done = len(walk.steps)
        if walk.fell:
            reason = walk.fall_words() + (f"; {walk.note}" if walk.note else "")
            return Attractor(AttractorKind.FALLS, None, done, reason,
                             natural, fell_at_step=done + 1), None
        if walk.ended:
            return Attractor(AttractorKind.UNDETERMINED, None, done, f"the simulation of step {done + 1} "
                             f"{walk.ending}", natural), None
        if done >= settings.max_steps:
            if periods and done < 2 * periods[-1]:
                # A K-step recurrence needs 2K steps: a shorter walk cannot rule out the longer periods.
                return Attractor(AttractorKind.UNDETERMINED, None, done, _short_walk_reason(walk, periods, settings),
                                 natural, settings.max_period), None
            return Attractor(AttractorKind.APERIODIC, None, done, _aperiodic_reason(walk, periods, settings),
                             natural, settings.max_period), None
        if done >= next_check:
            next_check = done + settings.check_every
            gait = _recurring_gait(walk, periods, tried, solve_period, settings)
            if gait is not None:
                gaits.append(gait)
                continue
        # A few periods at a time while the common case may settle it, then in chunks.
        chunk = natural if done < 8 * natural else settings.check_every
        walk.extend(min(chunk, settings.max_steps - done))
        if progress is not None:
            progress(len(walk.steps))


def _recurring_gait(walk: Walk, periods, tried: dict, solve_period, settings: AttractorSettings):
    """A stable gait of the smallest period whose states repeat on the walk, or None.

    The smallest K with a recurrence below `recurrence_tol` is found; its divisors are
    tried first (a negative multiplier makes the walk repeat better after 2K steps
    than after K).  A period is tried again only once its recurrence has improved
    tenfold since its last try.
    """
    changes = {k: walk.recurrence(k) for k in periods}
    recurring = [k for k in periods if changes[k] <= settings.recurrence_tol]
    if not recurring:
        return None
    first_stance = walk.problem.first_stance
    for period in [k for k in periods if recurring[0] % k == 0]:
        change = min(changes[period], changes[recurring[0]])
        if change > tried.get(period, math.inf) / 10 or len(walk.steps) < period:
            continue
        tried[period] = change
        gait = solve_period(walk.last_steps(period, first_stance))
        if gait.converged and gait.stable:
            return gait
    return None


def shortest_period(gait, walk: Walk, solve_period):
    """The gait itself, or the gait of the shortest period d dividing its K that it
    repeats (a K-step solution can be a d-step gait walked K / d times: `least_period`)."""
    least = gait.least_period
    for d in range(least, gait.period, least):   # the repeats: multiples of the least that divide K
        if gait.period % d:
            continue
        shorter = solve_period(list(gait.steps[:d]))
        if shorter.converged and shorter.stable:
            return shorter
    return gait


def _approach_reason(gait, check: Approach, settings: AttractorSettings) -> str:
    if check.mismatch == 0.0:
        return f"the walk is on the gait (to {check.deviation:.1e})"
    return (f"the walk approaches it as its multipliers predict (deviation {check.deviation:.1e}, shrinking "
            f"by {gait.spectral_radius:.3g} per period; mismatch {check.mismatch:.2f} of the deviation over "
            f"{settings.window} periods)")


def _short_walk_reason(walk: Walk, periods, settings: AttractorSettings) -> str:
    done = len(walk.steps)
    longest = done // 2
    steps = f"{done} step{'' if done == 1 else 's'}"
    tells = (f"tells gaits of up to {longest} step{'' if longest == 1 else 's'} only" if longest
             else "tells no gait (a gait of one step needs two steps to show it repeats)")
    return (f"its walk ended at max_steps (--max-steps), {steps}, before it settled onto a stable gait; "
            f"a walk of {steps} {tells}, not of up to {periods[-1]} (max_period): more steps may settle it, and "
            f"{2 * periods[-1]} or more rule out every period")


def _aperiodic_reason(walk: Walk, periods, settings: AttractorSettings) -> str:
    changes = {k: walk.recurrence(k) for k in periods}
    best = min(changes, key=lambda k: changes[k]) if changes else None
    closest = (f"; the closest, period {best}, repeats to {changes[best]:.1e}"
               if best is not None and math.isfinite(changes[best]) else "")
    return (f"{len(walk.steps)} steps without settling onto a stable gait of period up to "
            f"{settings.max_period}{closest} (period-doubled beyond {settings.max_period} steps, "
            "quasi-periodic or chaotic)")
