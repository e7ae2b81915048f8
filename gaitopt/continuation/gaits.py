"""Pseudo-arclength continuation of periodic gaits, special points and branch switching.

A branch is followed in (z, lambda): z the shooting unknowns of `orbit`,
lambda one scalar parameter (`ContinuationParameter`).  Each step predicts
along the unit tangent of the curve G(z, lambda) = 0 by an arclength ds and
corrects by Newton's method on G = 0 together with the pseudo-arclength
condition t . (w - w_predicted) = 0 (Keller 1977), so folds, where lambda turns
back, are passed.  ds grows after easy corrections and shrinks after failed
ones; lambda enters the arclength scaled by the continuation range.

At every accepted point the gait is described (descriptors, Floquet multipliers,
the independent verification) and a set of test functions is evaluated; a sign
change between two points is located by regula falsi on the arclength, each
trial point corrected onto the branch, to 1e-8 in the parameter:

* fold: a multiplier through +1, test prod(mu_i - 1), with the tangent's
  lambda component changing sign (the branch turns back);
* period doubling: a multiplier through -1, test prod(mu_i + 1);
* Neimark-Sacker: a complex pair through the unit circle, test
  prod_{i<j}(mu_i mu_j - 1) (a real reciprocal pair also zeroes it, and is
  discarded after location);
* the phase structure changing: the first phase of a step vanishing (the heel
  strike lands on a phase boundary) or the phase before it appearing, and the
  same at the end of the step, including the contact reaching an end of the
  roll-over shape (the heel or toe pivot appearing).  The branch continues: the
  shooting system is rebuilt for the new phase sequence at the located point;
* lift-off: the least normal ground reaction over the period through zero;
* friction: the largest |F_t / F_n| through `friction_coefficient`, if given;
* the swing foot reaching the slope ahead of the stance foot before its heel
  strike (with the guard armed), i.e. a premature heel strike.
  The last three end the branch: beyond them the orbit is not a walk of the
  model.

At a period doubling the branch can be switched onto the period-2K branch: the
period-2K shooting system is solved slightly past the bifurcation, on its
unstable side, from the K-step gait pushed along the critical eigenvector, with
Newton deflated by the doubled K-step gait; the new branch is continued, and so
on until `max_period` or a step-size floor.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from gaitopt.base import interrupts
from gaitopt.base.options import with_options
from gaitopt.hybrid.simulation import StepIntegrator, simulate
from gaitopt.model.problem import Problem, ProblemError
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.orbit import (
    Gait,
    GaitError,
    NoGaitError,
    OrbitSettings,
    PhasePlan,
    ShootingSystem,
    SolverReport,
    StepPlan,
    describe,
    guess_from_steps,
    judge,
    parameter_names,
    parameter_vector,
    solve,
    solve_from_guess,
    system_for,
)

# ---------------------------------------------------------------------------
# Continuation parameters
# ---------------------------------------------------------------------------

DERIVED = {
    "mass_ratio": "mu = m_H / m: the hip mass changes, the leg masses stay",
    "length_ratio": "beta = b / a: the centre of mass moves along the leg, the leg length stays "
                    "(a = L / (1 + beta))",
    "rollover_length": "the horizontal hindfoot and forefoot lengths of three-parabola feet, together",
}


@dataclass(frozen=True)
class ContinuationParameter:
    """A scalar parameter: how its value sets the problem and the parameter vector.

    `entries` lists (index into `parameter_vector`, kind) pairs; `kind` is
    "value" (p_i = value), "degrees" (p_i = value in rad), "times:<i>"
    (p_i = value * p_i of the base problem's entry <i>) or "ratio:<i>"
    (p_i = p_<i> / (1 + value), with p_<i> a leg length).
    """

    name: str
    description: str
    keys: tuple[str, ...]
    entries: tuple[tuple[int, str], ...]

    def overrides(self, base: Problem, value: float) -> dict:
        p = parameter_vector(base)
        out = {}
        for key, (index, kind) in zip(self.keys, self.entries):
            # Problem keys are SI except the slope, which the file gives in degrees.
            out[key] = float(value) if kind == "degrees" else float(self._entry(p, index, kind, value)[0])
        return out

    def problem_at(self, base: Problem, value: float) -> Problem:
        return base.with_values(self.overrides(base, value))

    def vector(self, base_p: np.ndarray, value: float) -> tuple[np.ndarray, np.ndarray]:
        """(p(value), dp/dvalue)."""
        p, dp = base_p.copy(), np.zeros_like(base_p)
        for index, kind in self.entries:
            p[index], dp[index] = self._entry(base_p, index, kind, value)
        return p, dp

    @staticmethod
    def _entry(p, index, kind, value):
        if kind == "value":
            return value, 1.0
        if kind == "degrees":
            return math.radians(value), math.pi / 180
        name, _, ref = kind.partition(":")
        ref = int(ref)
        if name == "times":
            return value * p[ref], p[ref]
        if name == "ratio":
            return p[ref] / (1 + value), -p[ref] / (1 + value) ** 2
        raise ValueError(kind)

    def value(self, problem: Problem) -> float:
        """The parameter's value in a problem."""
        p = parameter_vector(problem)
        index, kind = self.entries[0]
        if kind == "value":
            return float(p[index])
        if kind == "degrees":
            return math.degrees(p[index])
        name, _, ref = kind.partition(":")
        if name == "times":
            return float(p[index] / p[int(ref)])
        return float(p[int(ref)] / p[index] - 1)


def continuation_parameter(problem: Problem, name: str) -> ContinuationParameter:
    """The parameter `name`: a problem key (dotted) or one of `DERIVED`."""
    names = parameter_names(problem)
    legs = problem.legs
    identical = "leg" in problem.raw

    def leg_prefixes(key_prefix):
        if key_prefix == "leg":
            return [leg.name for leg in legs]
        return [key_prefix.split(".", 1)[1]]

    if name == "mass_ratio":
        return ContinuationParameter(name, DERIVED[name], ("hip_mass",),
                                     ((names.index("hip_mass"), f"times:{names.index(legs[0].name + '.mass')}"),))
    if name == "length_ratio":
        keys, entries = [], []
        for leg_key, leg in ((("leg" if identical else f"legs.{leg.name}"), leg) for leg in legs):
            if leg_key in keys and identical:
                continue
            keys.append(f"{leg_key}.com_from_ankle" if identical else f"legs.{leg.name}.com_from_ankle")
            entries.append((names.index(f"{leg.name}.com_from_ankle"), f"ratio:{names.index(leg.name + '.length')}"))
        if identical:
            entries.append((names.index(f"{legs[1].name}.com_from_ankle"),
                            f"ratio:{names.index(legs[1].name + '.length')}"))
            keys = keys[:1] * 2
        return ContinuationParameter(name, DERIVED[name], tuple(keys), tuple(entries))
    if name == "rollover_length":
        keys, entries = [], []
        for leg in legs:
            prefix = "leg" if identical else f"legs.{leg.name}"
            for part in ("hindfoot_length", "forefoot_length"):
                column = f"{leg.name}.foot.{part}"
                if column not in names:
                    raise ProblemError(problem.source, "rollover_length needs three-parabola (rollover) feet")
                keys.append(f"{prefix}.foot.{part}")
                entries.append((names.index(column), "value"))
        return ContinuationParameter(name, DERIVED[name], tuple(keys), tuple(entries))
    if name == "slope_deg":
        return ContinuationParameter(name, "slope (deg)", ("slope_deg",), ((names.index("slope"), "degrees"),))
    if name in ("gravity", "hip_mass"):
        return ContinuationParameter(name, name, (name,), ((names.index(name), "value"),))
    parts = name.split(".")
    if parts[0] == "leg" and len(parts) >= 2:
        prefix, rest = "leg", ".".join(parts[1:])
    elif parts[0] == "legs" and len(parts) >= 3:
        prefix, rest = ".".join(parts[:2]), ".".join(parts[2:])
    else:
        raise ProblemError(problem.source, f"--param '{name}': not a continuation parameter; use a numeric "
                           "problem key (slope_deg, hip_mass, gravity, a leg or foot key) or "
                           + ", ".join(DERIVED))
    entries = []
    for leg_name in leg_prefixes(prefix):
        column = f"{leg_name}.{rest}"
        if column not in names:
            raise ProblemError(problem.source, f"--param '{name}': '{rest}' is not a numeric key of this "
                               f"problem's legs (numeric keys: {', '.join(n.split('.', 1)[1] for n in names if n.startswith(leg_name + '.'))})")
        entries.append((names.index(column), "value"))
    return ContinuationParameter(name, name, (name,) * len(entries), tuple(entries))


# ---------------------------------------------------------------------------
# Settings and results
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class PALC:
    """Pseudo-arclength continuation settings (arclength in units of the range)."""

    step: float = 0.01
    """Initial arclength step."""
    min_step: float = 1e-6
    """Step-size floor: below it the branch ends."""
    max_step: float = 0.05
    grow: float = 1.5
    shrink: float = 0.5
    easy_iterations: int = 3
    """A corrector converging in at most this many iterations grows the step."""
    max_iterations: int = 8
    tol: float = 1e-11
    max_points: int = 500
    locate_tol: float = 1e-8
    """Special points are located to this in the parameter."""
    switch_branches: bool = True
    max_period: int = 8
    """Branch switching at period doublings stops at this period."""

    def __post_init__(self):
        if not 0 < self.min_step <= self.step <= self.max_step:
            raise GaitError(f"PALC steps must satisfy 0 < min_step <= step <= max_step, got "
                            f"{self.min_step}, {self.step}, {self.max_step}")
        if self.max_points < 1 or self.max_period < 1:
            raise GaitError("PALC.max_points and max_period must be >= 1")


class SpecialKind(enum.Enum):
    FOLD = "fold"
    PERIOD_DOUBLING = "period doubling"
    NEIMARK_SACKER = "Neimark-Sacker"
    PHASE_CHANGE = "phase structure change"
    LIFT_OFF = "lift-off"
    FRICTION = "friction limit"
    SWING_CONTACT = "premature swing-foot contact"
    RANGE_END = "end of range"
    STEP_FLOOR = "step-size floor"
    FAILURE = "failure"
    PERIOD_LIMIT = "period limit"
    INVALID = "invalid parameters"


class BranchEnd(enum.Enum):
    """Why a branch ends (`Branch.end`; None while it is being followed or if interrupted)."""

    RANGE_COVERED = "range covered"
    MAX_POINTS = "maximum number of points"
    STOPPED = "stopped at a special point"
    """A special point beyond which the orbit is not a walk of the model (lift-off,
    friction, premature swing-foot contact) or a locus' free parameter at its bound."""
    INVALID = "invalid parameters"
    PHASE_CHANGE = "phase change not set up"
    STEP_FLOOR = "step-size floor"
    FAILURE = "failure"

    @property
    def failed(self) -> bool:
        """The branch ended for a numerical reason, not for one of the model's."""
        return self in (BranchEnd.PHASE_CHANGE, BranchEnd.STEP_FLOOR, BranchEnd.FAILURE)


STOPPING = {SpecialKind.LIFT_OFF, SpecialKind.FRICTION, SpecialKind.SWING_CONTACT}
MARGINS = STOPPING | {SpecialKind.PHASE_CHANGE}


@dataclass
class BranchPoint:
    parameter: float
    gait: Gait
    arclength: float
    tests: dict
    labels: list[str] = field(default_factory=list)


@dataclass
class SpecialPoint:
    kind: SpecialKind
    parameter: float
    label: str
    action: str
    point: BranchPoint | None = None
    eigenvector: np.ndarray | None = None


@dataclass
class Branch:
    """A continued branch: its points, special points and the branches switched onto."""

    parameter: str
    period: int
    points: list[BranchPoint] = field(default_factory=list)
    special: list[SpecialPoint] = field(default_factory=list)
    children: list["Branch"] = field(default_factory=list)
    end: BranchEnd | None = None
    end_reason: str = ""
    """In words, why the branch ended (the label of the special point that ended it)."""
    name: str = "1"

    def __iter__(self):
        return iter(self.points)

    def __len__(self):
        return len(self.points)

    @property
    def ending(self) -> str:
        """Why the branch ended, in a word or two: the special point that stopped it
        ('premature swing-foot contact', ...), or the end itself ('range covered')."""
        if self.end is BranchEnd.STOPPED and self.special:
            return self.special[-1].kind.value
        return self.end.value if self.end else "interrupted"

    def all_branches(self) -> list["Branch"]:
        out = [self]
        for child in self.children:
            out += child.all_branches()
        return out

    def to_rows(self) -> list[dict]:
        rows = []
        for branch in self.all_branches():
            rows += [point_row(branch, point) for point in branch.points]
        return rows

    def to_csv(self, path) -> Path:
        from gaitopt.base.tables import write_csv

        return write_csv(path, self.to_rows())

    def summary(self) -> list[dict]:
        return [{"branch": b.name, "period": b.period, "points": len(b.points),
                 "from": b.points[0].parameter if b.points else None,
                 "to": b.points[-1].parameter if b.points else None,
                 "end": b.end.value if b.end else "interrupted", "end_reason": b.end_reason,
                 "special": [{"kind": s.kind.value, "parameter": s.parameter, "label": s.label,
                              "action": s.action} for s in b.special]}
                for b in self.all_branches()]


STEP_FIELDS = ("stance_leg", "step_period", "interleg_angle", "contact_angle", "step_length", "velocity",
               "energy",
               "hindfoot_length_used", "forefoot_length_used", "rollover_arc_used", "interleg_length")


def point_row(branch: Branch, point: BranchPoint) -> dict:
    """One CSV row of a branch point: parameter, stability, multipliers, every step's descriptors."""
    gait = point.gait
    row = {"branch": branch.name, "period": gait.period, branch.parameter: point.parameter,
           "stable": gait.stable, "spectral_radius": gait.spectral_radius,
           "cost_of_transport": gait.cost_of_transport, "walked": gait.walked,
           "attractor": _attractor_cell(gait)}
    for i, value in enumerate(gait.floquet_multipliers, 1):
        row[f"multiplier_{i}_re"] = float(value.real)
        row[f"multiplier_{i}_im"] = float(value.imag)
    for k, step in enumerate(gait.steps, 1):
        for name in STEP_FIELDS:
            row[f"{name}_{k}"] = getattr(step, name)
    row["special"] = "; ".join(point.labels)
    return row


def _attractor_cell(gait: Gait) -> str | None:
    """'periodic 4', 'aperiodic', 'falls' or None (not judged)."""
    a = gait.attractor
    if a is None:
        return None
    return f"{a.kind.value} {a.period}" if a.period else a.kind.value


def judge_branches(root: Branch, per_stretch: int | None = 3, orbit: OrbitSettings | None = None,
                   progress: Callable[[int, int], None] | None = None) -> int:
    """Judge which branch points the walker walks from its default start (`orbit.judge`).

    An unstable gait is never walked (no simulation needed).  Stable points are
    judged by simulation: every one with `per_stretch` None, else that many per
    stretch of consecutive stable points (its two ends and evenly spaced ones
    between); the others keep `walked` None (not judged).  Returns the number of
    points judged by simulation; `progress(done, total)` after each.
    """
    orbit = orbit or OrbitSettings()
    chosen = []
    for branch in root.all_branches():
        stretch = []
        for i, point in enumerate(branch.points + [None]):
            if point is not None and point.gait.stable:
                stretch.append(point)
                continue
            if point is not None and point.gait.converged:
                point.gait = replace(point.gait, walked=False)
            if stretch:
                chosen += stretch if per_stretch is None else _spread(stretch, per_stretch)
            stretch = []
    for done, point in enumerate(chosen, 1):
        point.gait = judge(point.gait, settings=orbit)
        if progress is not None:
            progress(done, len(chosen))
    return len(chosen)


def _spread(items: list, count: int) -> list:
    """`count` items of a list: its ends and evenly spaced ones between."""
    if count <= 0:
        return []
    if len(items) <= count:
        return list(items)
    if count == 1:
        return [items[len(items) // 2]]
    picks = np.linspace(0, len(items) - 1, count).round().astype(int)
    return [items[i] for i in sorted(set(picks))]


# ---------------------------------------------------------------------------
# The curve of one shooting system in one parameter
# ---------------------------------------------------------------------------

class GaitCurve:
    """G(z, lambda) = 0 of one shooting system; lambda scaled by `scale` in w."""

    def __init__(self, base: Problem, parameter: ContinuationParameter, system: ShootingSystem,
                 scale: float, settings: OrbitSettings):
        self.base, self.parameter, self.system = base, parameter, system
        self.scale, self.settings = scale, settings
        self.base_p = parameter_vector(base)
        self.n = system.n_z

    def value(self, w) -> float:
        return float(w[-1] * self.scale)

    def z(self, w) -> np.ndarray:
        """The shooting unknowns of a point of the curve."""
        return w[:-1]

    def p(self, w) -> np.ndarray:
        """The parameter vector of a point of the curve."""
        return self.parameter.vector(self.base_p, self.value(w))[0]

    def with_system(self, system: ShootingSystem, z, w):
        """The same curve on another shooting system (re-planned or re-meshed), and the
        point w with the shooting unknowns z of that system."""
        return (GaitCurve(self.base, self.parameter, system, self.scale, self.settings),
                np.concatenate([np.asarray(z, dtype=float), [w[-1]]]))

    def terms(self, w):
        p, dp = self.parameter.vector(self.base_p, self.value(w))
        g, jac, g_lambda = self.system.continuation_terms(w[:-1], p, dp)
        jac = np.array(jac, dtype=float)
        return (np.array(g, dtype=float).ravel(),
                np.column_stack([jac, np.array(g_lambda, dtype=float).ravel() * self.scale]))

    def problem(self, w) -> Problem:
        return self.parameter.problem_at(self.base, self.value(w))

    def feasible(self, w) -> bool:
        """Any point of the smooth system is admitted, negative phase durations
        included: the structure tests see such points and locate where the
        duration reached zero (a phase vanishing)."""
        return bool(np.all(np.isfinite(w)))

    def gait(self, w, residual) -> Gait:
        report = SolverReport(np.array(w[:-1]), True, "converged", residual, 0, "continuation")
        return describe(self.problem(w), self.system, report, self.settings, 0.0)


def tangent(jac: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """Unit tangent of the curve with Jacobian `jac` (n x (n + 1)), oriented along `previous`."""
    n = jac.shape[0]
    if previous is None:
        previous = np.zeros(n + 1)
        previous[-1] = 1.0
    system = np.vstack([jac, previous])
    rhs = np.zeros(n + 1)
    rhs[-1] = 1.0
    t = np.linalg.solve(system, rhs)
    t /= np.linalg.norm(t)
    return t if np.dot(t, previous) >= 0 else -t


def correct(curve: GaitCurve, predicted: np.ndarray, direction: np.ndarray, tol: float,
            max_iterations: int) -> tuple[np.ndarray | None, int, float]:
    """Newton on [G(w); direction . (w - predicted)] = 0; (w or None, iterations, residual)."""
    w = predicted.copy()
    for iteration in range(1, max_iterations + 1):
        interrupts.check()
        g, jac = curve.terms(w)
        residual = float(np.max(np.abs(g)))
        if not np.isfinite(residual):
            return None, iteration, residual
        h = np.concatenate([g, [np.dot(direction, w - predicted)]])
        try:
            dw = np.linalg.solve(np.vstack([jac, direction]), -h)
        except np.linalg.LinAlgError:
            return None, iteration, residual
        w = w + dw
        if not curve.feasible(w):
            return None, iteration, residual
        if np.max(np.abs(dw)) < tol * 10 or residual < tol:
            g, _ = curve.terms(w)
            residual = float(np.max(np.abs(g)))
            if residual < tol:
                return w, iteration, residual
    return None, max_iterations, residual


# ---------------------------------------------------------------------------
# Test functions
# ---------------------------------------------------------------------------

def floquet_tests(gait: Gait) -> dict:
    """The test functions of the multipliers mu_i: fold prod(mu_i - 1), period doubling
    prod(mu_i + 1), Neimark-Sacker prod_{i<j}(mu_i mu_j - 1) (docs/theory/continuation.md)."""
    mu = np.asarray(gait.floquet_multipliers)
    pairs = [mu[i] * mu[j] - 1 for i in range(len(mu)) for j in range(i + 1, len(mu))]
    return {"fold": float(np.prod(mu - 1).real), "period_doubling": float(np.prod(mu + 1).real),
            "neimark_sacker": float(np.prod(pairs).real) if pairs else 1.0}


def structure_tests(curve: GaitCurve, w) -> dict:
    """Margins that vanish when a phase of a step vanishes or a new one appears."""
    system, z = curve.system, curve.z(w)
    problem = curve.problem(w)
    model = WalkerModel(problem)
    ends = np.array(system.step_ends(z, curve.p(w)), dtype=float)
    tests = {}
    for k, step in enumerate(system.plan):
        phases = model.phases(step.stance)
        bounds, count = phases.boundaries, phases.count
        first, last = step.phases[0].phase, step.phases[-1].phase
        theta_start = z[system.node_index[k][0][0]]
        theta_end = ends[0, k]
        if len(step.phases) > 1:
            tests[f"{k}:first_vanishes"] = z[system.duration_index[k][0]]
            tests[f"{k}:last_vanishes"] = z[system.duration_index[k][-1]]
        if first > 0:
            tests[f"{k}:previous_appears"] = theta_start - bounds[first - 1]
        if last < count - 1:
            tests[f"{k}:next_appears"] = bounds[last] - theta_end
    return tests


def physical_tests(curve: GaitCurve, w) -> dict:
    """Least normal reaction, friction margin and swing-foot clearance over the period."""
    system, z = curve.system, curve.z(w)
    problem = curve.problem(w)
    model = WalkerModel(problem)
    sim = curve.settings.simulation
    min_gap = sim.min_heel_strike_gap * min(leg.length for leg in problem.legs)
    normal, ratio, clearance = np.inf, 0.0, np.inf
    for k, step in enumerate(system.plan):
        integ = StepIntegrator(model, step.stance, sim)
        f, body, swing = integ.functions, integ.body, integ.swing_foot
        heights, gaps = [], []
        for j, phase in enumerate(step.phases):
            start = z[system.node_index[k][j][0]:system.node_index[k][j][0] + 4]
            duration = z[system.duration_index[k][j]]
            seg = integ.phases.segments[phase.phase]
            states = integ.scan(start, phase.phase, duration) if duration > 0 else start[:, None]
            grf = np.array(f.ground_reaction.map(states.shape[1])(states, body, seg), dtype=float)
            normal = min(normal, float(grf[1].min()))
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = max(ratio, float(np.nanmax(np.abs(grf[0] / grf[1]))))
            guard = np.array(f.guard.map(states.shape[1])(states, body, seg, swing), dtype=float)
            heights += list(guard[0]) if not heights else list(guard[0][1:])
            gaps += list(guard[1]) if not gaps else list(guard[1][1:])
        heights, gaps = np.array(heights), np.array(gaps)
        # The final descent onto the heel strike is expected; a dip before it is not.
        i = len(heights) - 1
        while i > 0 and heights[i - 1] >= heights[i]:
            i -= 1
        earlier = (gaps[:i] > min_gap)
        if np.any(earlier):
            clearance = min(clearance, float(heights[:i][earlier].min()))
    tests = {"lift_off": normal / (problem.total_mass * problem.gravity),
             "swing_contact": clearance if np.isfinite(clearance) else 1.0}
    if problem.friction_coefficient is not None:
        tests["friction"] = problem.friction_coefficient - ratio
    return tests


TEST_KINDS = {"fold": SpecialKind.FOLD, "turning": SpecialKind.FOLD, "period_doubling": SpecialKind.PERIOD_DOUBLING,
              "neimark_sacker": SpecialKind.NEIMARK_SACKER, "lift_off": SpecialKind.LIFT_OFF,
              "friction": SpecialKind.FRICTION, "swing_contact": SpecialKind.SWING_CONTACT}


def test_kind(name: str) -> SpecialKind:
    """The special point that a sign change of test function `name` reports."""
    return TEST_KINDS.get(name, SpecialKind.PHASE_CHANGE)


# ---------------------------------------------------------------------------
# The continuation core: any curve F(w) = 0, w = (z, scaled lambda)
# ---------------------------------------------------------------------------

class _LeftValidRange(Exception):
    def __init__(self, value, reason):
        super().__init__(reason)
        self.value, self.reason = value, reason


@dataclass
class _State:
    w: np.ndarray
    t: np.ndarray
    point: BranchPoint


class ArclengthContinuation:
    """The predictor-corrector loop, step control and event location, for any curve.

    A curve has `n`, `terms(w)` -> (F, dF/dw), `value(w)` (the parameter),
    `feasible(w)`.  Subclasses give `evaluate` (a point with its test functions)
    and `handle` (what an event does).  The test "turning", the parameter
    component of the unit tangent, is added to every point: its sign change is a
    turning point (fold) of the curve.
    """

    def __init__(self, settings: PALC, scale: float, target: float,
                 on_point: Callable[[Branch, BranchPoint], None] | None = None):
        self.settings, self.scale, self.target = settings, scale, target
        self.on_point = on_point or (lambda branch, point: None)

    # hooks
    def evaluate(self, curve, w, residual, arclength) -> BranchPoint:
        return BranchPoint(curve.value(w), None, arclength, {})

    def handle(self, branch, curve, name, w, point, state, t_new):
        kind = SpecialKind.FOLD if name == "turning" else test_kind(name)
        self._accept(branch, point)
        self._special(branch, kind, point.parameter, "the branch turns back (fold)" if name == "turning"
                      else name, "continues", point)
        return "continue"

    def after_step(self, curve, w, point):
        """A chance to rebuild the curve (e.g. remesh); returns (curve, w) or None."""
        return None

    # machinery
    def _point(self, curve, w, residual, arclength, t):
        try:
            point = self.evaluate(curve, w, residual, arclength)
        except ProblemError as error:
            raise _LeftValidRange(curve.value(w), error.reason) from None
        point.tests["turning"] = float(t[-1])
        return point

    def _correct_at(self, curve, state: _State, s):
        w, iterations, residual = correct(curve, state.w + s * state.t, state.t, self.settings.tol,
                                          self.settings.max_iterations)
        if w is None:
            return None
        _, jac = curve.terms(w)
        t = tangent(jac, state.t)
        return w, t, self._point(curve, w, residual, state.point.arclength + s, t), iterations

    def _locate(self, curve, state: _State, ds, name, a_value, b_value, target=None):
        """Regula falsi (Illinois) on the arclength for test `name` (or the parameter
        reaching `target`) between the state and +ds; returns (w, t, point)."""
        lo, hi, f_lo, f_hi = 0.0, ds, a_value, b_value
        # The answer is the trial closest to the zero on the far side of it, so that
        # continuing from it does not meet the same sign change again.
        best, after, side = None, None, 0
        far = np.sign(b_value)
        for _ in range(80):
            s = hi - f_hi * (hi - lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
            if not (min(lo, hi) < s < max(lo, hi)):
                s = 0.5 * (lo + hi)
            trial = self._correct_at(curve, state, s)
            if trial is None:
                trial = self._correct_at(curve, state, 0.5 * (lo + hi))
                if trial is None:
                    return best
            w, t, point, _ = trial
            value = point.parameter - target if target is not None else point.tests.get(name, np.nan)
            best = (w, t, point)
            if np.sign(value) == far or value == 0:
                after = best
            if not np.isfinite(value) or value == 0:
                return after or best
            if np.sign(value) == np.sign(f_lo):
                lo, f_lo = s, value
                if side == -1:
                    f_hi /= 2
                side = -1
            else:
                hi, f_hi = s, value
                if side == 1:
                    f_lo /= 2
                side = 1
            bracket = abs((state.w + hi * state.t)[-1] - (state.w + lo * state.t)[-1]) * self.scale
            if (target is not None and abs(value) < self.settings.locate_tol) or \
                    (target is None and bracket < self.settings.locate_tol):
                return after or best
        return after or best

    def follow(self, branch: Branch, curve, w, direction: float, residual: float = 0.0):
        try:
            self._follow(branch, curve, w, direction, residual)
        except _LeftValidRange as stop:
            self._special(branch, SpecialKind.INVALID, stop.value, "the parameters leave the range "
                          f"the problem allows: {stop.reason}", "stops",
                          branch.points[-1] if branch.points else None)
            branch.end, branch.end_reason = BranchEnd.INVALID, stop.reason

    def _follow(self, branch: Branch, curve, w, direction: float, residual: float = 0.0):
        settings = self.settings
        _, jac = curve.terms(w)
        hint = np.zeros(curve.n + 1)
        hint[-1] = direction or 1.0
        t = tangent(jac, hint)
        state = _State(w, t, self._point(curve, w, residual, 0.0, t))
        self._accept(branch, state.point)
        ds = settings.step
        rounds = 0
        while len(branch.points) < settings.max_points:
            rounds += 1
            if rounds > 20 * settings.max_points:  # a safety net: never loop without progress
                self._special(branch, SpecialKind.FAILURE, state.point.parameter, "the continuation "
                              "made no progress", "stops", state.point)
                branch.end, branch.end_reason = BranchEnd.FAILURE, "the continuation made no progress"
                return
            trial = self._correct_at(curve, state, ds)
            if trial is None:
                ds *= settings.shrink
                if ds < settings.min_step:
                    reason = (f"the step size fell below {settings.min_step:g}: the corrector does not "
                              "converge beyond this point")
                    self._special(branch, SpecialKind.STEP_FLOOR, state.point.parameter, reason, "stops",
                                  state.point)
                    branch.end, branch.end_reason = BranchEnd.STEP_FLOOR, reason
                    return
                continue
            w_new, t_new, point, iterations = trial
            events = self._sign_changes(state.point, point)
            lam_old, lam_new = state.point.parameter, point.parameter
            end = None
            if (lam_new - self.target) * (lam_old - self.target) < 0 or lam_new == self.target:
                end = self._locate(curve, state, ds, None, lam_old - self.target, lam_new - self.target,
                                   target=self.target)
                # Events in the same interval count only if they come before the end.
                if end is not None:
                    events = self._sign_changes(state.point, end[2])
            if end is not None and not events:
                self._accept(branch, end[2])
                self._special(branch, SpecialKind.RANGE_END, self.target, f"the end of the range, "
                              f"{branch.parameter} = {self.target:g}", "stops", branch.points[-1])
                branch.end, branch.end_reason = BranchEnd.RANGE_COVERED, branch.special[-1].label
                return
            if events:
                name, a_value, b_value = events[0]
                located = self._locate(curve, state, ds, name, a_value, b_value)
                if located is None:
                    self._special(branch, SpecialKind.FAILURE, lam_new, f"could not locate the {name} "
                                  "event", "stops", point)
                    branch.end, branch.end_reason = BranchEnd.FAILURE, f"could not locate the {name} event"
                    return
                w_event, t_event, event_point = located
                action = self.handle(branch, curve, name, w_event, event_point, state, t_event)
                if action == "stop":
                    return
                if isinstance(action, tuple):  # a new curve (e.g. a new phase sequence)
                    curve, w_event, t_event = action
                    ds = min(ds, settings.step)
                    # Compare the next point with this one on the new curve: the test
                    # functions are the new phase sequence's.
                    fresh = self._point(curve, w_event, 0.0, event_point.arclength, t_event)
                    state = _State(w_event, t_event, fresh)
                    continue
                # Continue from the located point, past the sign change (also when the
                # event was discarded, e.g. a real reciprocal pair of multipliers).
                state = _State(w_event, t_event, event_point)
                continue
            if not self.valid(branch, point):
                return
            rebuilt = self.after_step(curve, w_new, point)
            if rebuilt is not None:  # new unknowns (remeshed): a fresh tangent, same direction
                curve, w_new = rebuilt
                _, jac = curve.terms(w_new)
                hint = np.zeros(curve.n + 1)
                hint[-1] = np.sign(t_new[-1]) or 1.0
                t_new = tangent(jac, hint)
            self._accept(branch, point)
            state = _State(w_new, t_new, point)
            if iterations <= settings.easy_iterations:
                ds = min(ds * settings.grow, settings.max_step)
            elif iterations >= settings.max_iterations - 1:
                ds = max(ds * settings.shrink, settings.min_step)
        branch.end, branch.end_reason = BranchEnd.MAX_POINTS, f"{settings.max_points} points"

    def valid(self, branch, point) -> bool:
        return True

    def _sign_changes(self, previous: BranchPoint, point: BranchPoint) -> list:
        """Tests whose sign changed.  Margins (structure and physical tests: valid
        while positive) count only when they turn negative, also from a value
        within rounding of zero, i.e. from the boundary itself."""
        changes = []
        for name, b in point.tests.items():
            a = previous.tests.get(name)
            if a is None or not np.isfinite(a) or not np.isfinite(b):
                continue
            if test_kind(name) in MARGINS:
                if b < 0 and (a >= 0 or (a > -1e-8 and b < a)):
                    changes.append((name, max(a, 1e-300) if a >= 0 else a, b))
                continue
            if a * b < 0 or (b == 0 and a != 0):
                changes.append((name, a, b))
        names = [c[0] for c in changes]
        if "turning" in names and "fold" in names:
            changes = [c for c in changes if c[0] != "fold"]  # one fold, located by the turn
        order = {SpecialKind.SWING_CONTACT: 0, SpecialKind.LIFT_OFF: 0, SpecialKind.FRICTION: 0,
                 SpecialKind.PHASE_CHANGE: 1}
        changes.sort(key=lambda c: order.get(test_kind(c[0]), 2))
        return changes

    def _accept(self, branch: Branch, point: BranchPoint):
        branch.points.append(point)
        self.on_point(branch, point)

    def _special(self, branch, kind, value, label, action, point, eigenvector=None):
        special = SpecialPoint(kind, value, label, action, point, eigenvector)
        branch.special.append(special)
        if point is not None:
            point.labels.append(f"{kind.value}: {label} ({action})")
        return special


class AlgebraicCurve:
    """F(z, lambda) = 0 given as a CasADi-free pair of functions (tests, examples)."""

    def __init__(self, residual, jacobian, n: int, scale: float = 1.0):
        self.residual, self.jacobian, self.n, self.scale = residual, jacobian, n, scale

    def value(self, w) -> float:
        return float(w[-1] * self.scale)

    def terms(self, w):
        jac = np.array(self.jacobian(w[:-1], self.value(w)), dtype=float)
        jac[:, -1] *= self.scale
        return np.asarray(self.residual(w[:-1], self.value(w)), dtype=float), jac

    def feasible(self, w) -> bool:
        return True


def continue_curve(curve, z0, lambda0: float, target: float, settings: PALC = PALC()) -> Branch:
    """Continue a solution (z0, lambda0) of any `AlgebraicCurve`-like curve towards `target`."""
    runner = ArclengthContinuation(settings, curve.scale, target)
    branch = Branch("lambda", 1)
    w0 = np.concatenate([np.asarray(z0, dtype=float), [lambda0 / curve.scale]])
    runner.follow(branch, curve, w0, np.sign(target - lambda0))
    return branch


# ---------------------------------------------------------------------------
# Gaits
# ---------------------------------------------------------------------------

class Continuation(ArclengthContinuation):
    """Follows one gait branch (and, with switching, the branches it doubles into)."""

    def __init__(self, base: Problem, parameter: ContinuationParameter, start: Gait,
                 target: float, settings: PALC = PALC(), orbit: OrbitSettings = OrbitSettings(),
                 on_point: Callable[[Branch, BranchPoint], None] | None = None):
        self.base, self.parameter, self.start, self.orbit = base, parameter, start, orbit
        self.start_value = parameter.value(start.problem)
        super().__init__(settings, max(abs(target - self.start_value), 1e-6), target, on_point)

    def run(self) -> Branch:
        branch = Branch(self.parameter.name, self.start.period)
        self._follow_gait(branch, self.start, np.sign(self.target - self.start_value))
        return branch

    def _follow_gait(self, branch, gait: Gait, direction: float):
        curve = GaitCurve(self.base, self.parameter, gait.system, self.scale, self.orbit)
        w = np.concatenate([gait.z, [self.parameter.value(gait.problem) / self.scale]])
        self.follow(branch, curve, w, direction, gait.residual)

    def evaluate(self, curve, w, residual, arclength) -> BranchPoint:
        gait = curve.gait(w, residual)
        tests = {}
        if len(gait.floquet_multipliers):
            tests.update(floquet_tests(gait))
        tests.update(structure_tests(curve, w))
        tests.update(physical_tests(curve, w))
        return BranchPoint(curve.value(w), gait, arclength, tests)

    def valid(self, branch, point) -> bool:
        if point.gait.converged:
            return True
        reason = f"the gait failed its verification without a detected event: {point.gait.reason}"
        self._special(branch, SpecialKind.FAILURE, point.parameter, reason, "stops", point)
        branch.end, branch.end_reason = BranchEnd.FAILURE, reason
        return False

    def after_step(self, curve, w, point):
        if point.gait.integration_error > 1e-10:
            return self._remesh(curve, w, point)
        return None

    def handle(self, branch, curve, name, w_event, point, state, t_new):
        kind = SpecialKind.FOLD if name == "turning" else test_kind(name)
        value = curve.value(w_event)
        gait = point.gait
        if kind in STOPPING:
            if kind is SpecialKind.FRICTION:
                label = ("the friction the stance foot needs reaches the friction coefficient "
                         f"{curve.problem(w_event).friction_coefficient:g}")
            elif kind is SpecialKind.LIFT_OFF:
                label = "the stance foot's normal ground reaction reaches zero: the foot would lift off"
            else:
                label = "the swing foot reaches the slope ahead of the stance foot before its heel strike"
            self._accept(branch, point)
            self._special(branch, kind, value, label, "stops", point)
            branch.end, branch.end_reason = BranchEnd.STOPPED, label
            return "stop"
        if kind is SpecialKind.PHASE_CHANGE:
            self._accept(branch, point)
            step_index, what = name.split(":")
            label = self._phase_label(curve, step_index, what, w_event)
            rebuilt = self._replan(curve, w_event, name, t_new)
            if rebuilt is None:
                self._special(branch, kind, value, label + "; the new phase sequence could not be set up",
                              "stops", point)
                branch.end, branch.end_reason = BranchEnd.PHASE_CHANGE, label
                return "stop"
            self._special(branch, kind, value, label, "continues with the new phase sequence", point)
            # Events at the same point (symmetric feet lose heel and toe phases together):
            # any structure margin already negative on the new curve is applied here too.
            for _ in range(4):
                new_curve, w_new, t_new2 = rebuilt
                # Margins within rounding of zero count when the branch is taking them
                # negative (seen a small step ahead along the tangent).
                now = structure_tests(new_curve, w_new)
                ahead = structure_tests(new_curve, w_new + 1e-6 * t_new2)
                violated = [k for k, v in now.items()
                            if v < -1e-8 or (abs(v) <= 1e-8 and ahead.get(k, v) < min(v, 0))]
                if not violated:
                    break
                label = self._phase_label(new_curve, *violated[0].split(":"), w_new)
                again = self._replan(new_curve, w_new, violated[0], t_new2)
                if again is None:
                    break
                self._special(branch, kind, value, label + " (at the same point)",
                              "continues with the new phase sequence", point)
                rebuilt = again
            return rebuilt
        mu = gait.floquet_multipliers
        if kind is SpecialKind.NEIMARK_SACKER:
            critical = [m for m in mu if abs(m.imag) > 1e-6 and abs(abs(m) - 1) < 1e-3]
            if not critical:
                return "continue"  # a real reciprocal pair: not a bifurcation
            label = ("a complex pair of multipliers crosses the unit circle (|mu| = 1, arg = "
                     f"{abs(np.angle(critical[0])):.4f} rad)")
        elif kind is SpecialKind.FOLD and name == "turning":
            label = "the branch turns back: a fold of periodic gaits (a multiplier at +1)"
        elif kind is SpecialKind.FOLD:
            label = "a multiplier through +1 without a turn of the branch (a branch point)"
        else:
            label = "a multiplier through -1: period doubling"
        self._accept(branch, point)
        eigenvector = critical_eigenvector(gait, -1.0) if kind is SpecialKind.PERIOD_DOUBLING else None
        special = self._special(branch, kind, value, label, "continues", point, eigenvector)
        if kind is SpecialKind.PERIOD_DOUBLING and self.settings.switch_branches:
            self._switch(branch, special, np.sign(t_new[-1]))
        return "continue"

    def _phase_label(self, curve, step_index, what, w) -> str:
        k = int(step_index)
        plan = curve.system.plan[k]
        model = WalkerModel(curve.problem(w))
        names = model.phases(plan.stance).names
        leg = model.legs[plan.stance].name
        first, last = plan.phases[0].phase, plan.phases[-1].phase
        text = {
            "first_vanishes": f"the {names[first]} phase at the start of the step vanishes (the heel strike "
                              f"contact reaches the {names[first]}/{names[min(first + 1, len(names) - 1)]} boundary)",
            "last_vanishes": f"the {names[last]} phase at the end of the step vanishes (heel strike on the "
                             f"{names[max(last - 1, 0)]}/{names[last]} boundary)",
            "previous_appears": f"the {names[max(first - 1, 0)]} phase appears at the start of the step"
                                + (" (the heel strike contact leaves the roll-over shape for its heel end "
                                   "S1, eq 3.8)" if first - 1 == 0 else ""),
            "next_appears": f"the {names[min(last + 1, len(names) - 1)]} phase appears at the end of the step"
                            + (" (the contact leaves the roll-over shape at its toe end S4)"
                               if last + 1 == len(names) - 1 else ""),
        }[what]
        return f"{text}, {leg} stance"

    def _replan(self, curve: GaitCurve, w, name, direction):
        step_index, what = name.split(":")
        k = int(step_index)
        system = curve.system
        plan = list(system.plan)
        step = plan[k]
        phases = list(step.phases)
        z = curve.z(w)
        model = WalkerModel(curve.problem(w))
        kinds = model.phases(step.stance).kinds
        blocks = []  # per step, per phase: (interval nodes, duration)
        for kk, st in enumerate(system.plan):
            blocks.append([([z[i:i + 4] for i in system.node_index[kk][j]], z[system.duration_index[kk][j]])
                           for j in range(len(st.phases))])
        ends = np.array(system.step_ends(z, curve.p(w)), dtype=float)
        if what == "first_vanishes":
            phases.pop(0)
            blocks[k].pop(0)
        elif what == "last_vanishes":
            phases.pop()
            blocks[k].pop()
        elif what == "previous_appears":
            new = phases[0].phase - 1
            phases.insert(0, PhasePlan(new, kinds[new], 1, 1))
            blocks[k].insert(0, ([blocks[k][0][0][0]], 0.0))
        else:
            new = phases[-1].phase + 1
            phases.append(PhasePlan(new, kinds[new], 1, 1))
            blocks[k].append(([ends[:, k]], 0.0))
        plan[k] = StepPlan(step.stance, tuple(phases))
        z_new = []
        for per in blocks:
            for nodes, duration in per:
                for node in nodes:
                    z_new.extend(node)
                z_new.append(duration)
        try:
            new_system = system_for(curve.problem(w), tuple(plan), self.orbit)
        except RuntimeError:
            return None
        new_curve, w_new = curve.with_system(new_system, np.array(z_new), w)
        _, jac = new_curve.terms(w_new)
        hint = np.zeros(new_curve.n + 1)
        hint[-1] = direction[-1]
        return new_curve, w_new, tangent(jac, hint)

    def _remesh(self, curve: GaitCurve, w, point: BranchPoint):
        """Rebuild the shooting intervals for the current phase durations (accuracy)."""
        gait = point.gait
        problem = curve.problem(w)
        guess = guess_from_steps(problem, list(gait.steps), self.orbit)
        if [tuple(p.phase for p in s.phases) for s in guess.plan] != \
                [tuple(p.phase for p in s.phases) for s in curve.system.plan]:
            return None
        system = system_for(problem, guess.plan, self.orbit)
        result = system.newton(guess.z, parameter_vector(problem), self.orbit.tol, 10)
        if not result.success:
            return None
        return curve.with_system(system, result.z, w)

    def _switch(self, branch: Branch, special: SpecialPoint, direction: float):
        period = branch.period * 2
        if period > self.settings.max_period:
            self._special(branch, SpecialKind.PERIOD_LIMIT, special.parameter,
                          f"period {period} exceeds the limit {self.settings.max_period}: not switched",
                          "continues", None)
            return
        doubled = switch_period_doubling(special.point.gait, self.parameter, self.base, direction,
                                         self.scale, self.orbit)
        if doubled is None:
            special.action = "continues; switching onto the period-doubled branch failed"
            return
        child = Branch(self.parameter.name, period, name=f"{branch.name}.{len(branch.children) + 1}")
        branch.children.append(child)
        special.action = f"continues; switched onto the period-{period} branch {child.name}"
        self._follow_gait(child, doubled, direction)


def critical_eigenvector(gait: Gait, value: float) -> np.ndarray:
    """The eigenvector of the return map (4 x 4) for the multiplier nearest `value`."""
    system, z = gait.system, gait.z
    jac = system.monodromy(z, parameter_vector(gait.problem))
    values, vectors = np.linalg.eig(jac)
    i = int(np.argmin(np.abs(values - value)))
    v = np.real(vectors[:, i])
    return v / np.linalg.norm(v)


def switch_period_doubling(gait: Gait, parameter: ContinuationParameter, base: Problem,
                           direction: float, scale: float, orbit: OrbitSettings) -> Gait | None:
    """The period-2K gait next to a period doubling of the K-step `gait`.

    Past the bifurcation (one small step in the continuation direction, on the
    side where the K-step gait is unstable), the 2K-step shooting system is
    solved from the K-step gait pushed along the critical eigenvector and
    simulated for 2K steps, with Newton deflated by the doubled K-step gait.
    """
    value = parameter.value(gait.problem)
    eigenvector = critical_eigenvector(gait, -1.0)
    for offset in (1e-3, 3e-3, 1e-2):
        beyond = value + direction * offset * scale
        problem = parameter.problem_at(base, beyond)
        from gaitopt.periodic.orbit import solve_near

        single = solve_near(gait, problem, orbit)
        if not single.converged or single.stable:
            continue
        v = critical_eigenvector(single, -1.0)
        if np.dot(v, eigenvector) < 0:
            v = -v
        for amplitude in (1e-2, 3e-2, 3e-3):
            run = simulate(problem, single.state0 + amplitude * v, 2 * gait.period, stance=single.stance0,
                           settings=orbit.simulation)
            if len(run.steps) < 2 * gait.period:
                continue
            guess = guess_from_steps(problem, list(run.steps), orbit)
            doubled_single = guess_from_steps(
                problem, list(simulate(problem, single.state0, 2 * gait.period, stance=single.stance0,
                                       settings=orbit.simulation).steps), orbit, plan=guess.plan)
            candidate = solve_from_guess(problem, guess, replace(orbit, period=2 * gait.period),
                                         deflate=[doubled_single.z])
            if candidate.converged and np.max(np.abs(candidate.steps[0].state_start
                                                     - np.array(candidate.steps[gait.period].state_start))) > 1e-7:
                return candidate
    return None


def continue_gait(problem: Problem, parameter: str, start: float, stop: float,
                  settings: PALC = PALC(), orbit: OrbitSettings = OrbitSettings(),
                  on_point=None, **options) -> Branch:
    """Solve the gait at `parameter` = start and continue it to `stop` (see module docstring).

    The first gait is the one the walker walks at `start` (`orbit.solve`), or with
    `orbit.period` the gait of that period; the branch points are judged against the
    walk only by `judge_branches`.  Keyword `options` set fields of `settings`
    (`continue_gait(problem, "slope_deg", 0.5, 3.0, max_step=0.02)`).
    """
    settings = with_options(settings, options, "continue_gait")
    param = continuation_parameter(problem, parameter)
    first = param.problem_at(problem, start)
    gait = solve(first, orbit if orbit.period is None else replace(orbit, attractor=None))
    if not gait.converged:
        raise NoGaitError(f"no gait at {parameter} = {start:g} to start the continuation from: {gait.reason}")
    return Continuation(problem, param, gait, stop, settings, orbit, on_point).run()


def orbit_diagram(problem: Problem, parameter: str, values, transient: int = 200, record: int = 16,
                  settings=None) -> list[dict]:
    """Brute-force bifurcation diagram: at each value, simulate from the previous
    attractor, discard `transient` steps and record `record` steps."""
    return [row for rows in orbit_diagram_rows(problem, parameter, values, transient, record, settings)
            for row in rows]


def orbit_diagram_rows(problem: Problem, parameter: str, values, transient: int = 200, record: int = 16,
                       settings=None):
    """`orbit_diagram` value by value: yields the rows of each value as it is done."""
    param = continuation_parameter(problem, parameter)
    state, stance = None, problem.first_stance
    for value in values:
        p = param.problem_at(problem, float(value))
        run = simulate(p, state, transient + record, stance=stance, settings=settings)
        if len(run.steps) < transient + record:
            yield [{parameter: float(value), "step": -1, "outcome": run.outcome.name.lower()}]
            state = None
            continue
        yield [{parameter: float(value), "step": k, "outcome": "walked", "stance_leg": step.stance_leg,
                "step_period": step.step_period, "interleg_angle": step.interleg_angle,
                "velocity": step.velocity, "energy": step.energy}
               for k, step in enumerate(run.steps[transient:])]
        state, stance = run.final_state, run.final_stance
