"""Periodic gaits solved directly: multiple shooting, Newton or Ipopt, Floquet multipliers.

A gait of K steps is the root of the multiple-shooting equations
(`ShootingSystem`).  Unknowns, for every step k and every phase j of its
stance (heel pivot, rolling segments, toe pivot; `feet`): the states at the
starts of the phase's shooting intervals and the phase duration T_kj.
Equations:

* continuity: the interval map (8th-order fixed-step Runge-Kutta, `rk`) carries
  each node onto the next;
* phase ends fixed by the geometry: at the end of every phase but the last of a
  step the stance angle equals the phase's boundary angle atan(f'(S_i));
* heel strike: the swing foot's height above the slope (the guard) is zero at
  the end of the step's last phase;
* impact and swap: the impact map of the end state of step k is the first node
  of step k + 1, and that of the last step is the first node of step 0.

These are as many equations as unknowns.  They are solved by Newton's method
(the fast path) or by Ipopt, which also takes the inequalities that keep the
gait physical (durations >= 0, the swing foot ahead of the stance contact at
heel strike) and, in later studies, objectives.  The phase sequence of every
step is fixed by the initial guess, which comes from simulation
(`initial_guess`); a solution is accepted only after an independent
event-resolved simulation from its first state returns to it after K steps.

Floquet multipliers are those of the K-step return map on the post-impact
section, from the exact Jacobian of the shooting equations (`monodromy`):
eliminating all unknowns but the first state y by the implicit function theorem
includes the sensitivities of the phase durations, i.e. the corrections for
the event times.  The map of R^4 has one structural multiplier 0, whose
eigenvector is the flow direction at y (a start moved along its own trajectory
reaches the same heel strike); it is left out, and the three multipliers of the
map on the quotient R^4 / span(f(y)) are reported.
"""

from __future__ import annotations

import enum
import functools
import math
import time
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from gaitopt.base import interrupts
from gaitopt.base.options import with_options
from gaitopt.hybrid.rk import interval_map
from gaitopt.hybrid.simulation import (
    SimulationSettings,
    Step,
    StepIntegrator,
    default_start,
    default_state,
    heel_strike_loss,
    simulate,
    step_record,
)
from gaitopt.model.feet import SegmentKind
from gaitopt.model.problem import ContactModel, Problem
from gaitopt.model.walker import BODY_SIZE, WalkerModel, step_functions, swap_roles
from gaitopt.periodic.attractor import (
    Attractor,
    AttractorSettings,
    Walk,
    find_attractor,
    same_orbit,
)


class GaitError(ValueError):
    """A request that cannot be solved as asked (e.g. an odd period for different legs)."""


class NoGaitError(RuntimeError):
    """No gait where one is needed to go on (to start a continuation or a symmetry
    solve): a failure of the solution, not of the request."""


class SolveMethod(enum.Enum):
    """How the shooting equations are solved."""

    AUTO = "auto"      # Newton's method; Ipopt when Newton does not converge
    NEWTON = "newton"  # Newton's method with a backtracking line search
    IPOPT = "ipopt"    # Ipopt (interior point), with the physical inequalities


class GaitChoice(enum.Enum):
    """Which gait to return when a problem has several."""

    STABLE = "stable"  # the gait the walker falls into from the default start
    LONG = "long"      # the longest step period among the gaits found
    SHORT = "short"    # the shortest step period among the gaits found


@dataclass(frozen=True)
class OrbitSettings:
    """Options of the periodic-gait solve.  Times in pendulum times sqrt(L / g)."""

    period: int | None = None
    """Steps K in the period; default 1 for identical legs, 2 otherwise."""
    method: SolveMethod = SolveMethod.AUTO
    gait: GaitChoice = GaitChoice.STABLE
    rk_step: float = 0.2
    """Largest Runge-Kutta step inside a shooting interval (8th order; the step-doubling
    estimate of the resulting error is reported as `integration_error`, ~1e-11)."""
    interval: float = 0.5
    """Largest shooting interval."""
    tol: float = 1e-11
    """Converged when every shooting equation holds to this (rad, rad/s, s)."""
    max_iter: int = 50
    verify_tol: float = 1e-8
    """The independent simulation must return to the first state within this."""
    settle_tols: tuple[float, ...] = (math.inf, 1e-3, 1e-9)
    """Initial guesses, tried in turn until one solves: the period simulated from
    the default start after settling until the heel-strike state repeats to
    each tolerance in turn (inf: no settling, the first K steps)."""
    settle_steps: int = 300
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    attractor: AttractorSettings | None = field(default_factory=AttractorSettings)
    """How the gait the walker falls into is found and judged (`attractor`); None: not
    judged, and `solve` returns the gait of the period asked for (studies that only
    need that gait)."""

    def __post_init__(self):
        if self.period is not None and (not isinstance(self.period, int) or self.period < 1):
            raise GaitError(f"period = {self.period!r}: must be an integer >= 1")
        for name in ("rk_step", "interval", "tol", "verify_tol"):
            if not getattr(self, name) > 0:
                raise GaitError(f"OrbitSettings.{name} = {getattr(self, name)!r}: must be > 0")


# ---------------------------------------------------------------------------
# Structure of a gait: which phases each step visits, and their discretisation
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class PhasePlan:
    phase: int       # index into the stance foot's phases
    kind: SegmentKind
    intervals: int   # shooting intervals in the phase
    rk_steps: int    # Runge-Kutta steps per interval


@dataclass(frozen=True)
class StepPlan:
    stance: int
    phases: tuple[PhasePlan, ...]


def parameter_vector(problem: Problem) -> np.ndarray:
    """The physical parameters, in the order of `parameter_names`."""
    model = WalkerModel(problem)
    return np.concatenate([model.body(0), model.foot(0), model.foot(1)])


def parameter_names(problem: Problem) -> tuple[str, ...]:
    """Names of the entries of `parameter_vector` (problem keys; slope in rad)."""
    legs = problem.legs
    names = ["gravity", "slope", "hip_mass"]
    for leg in legs:
        names += [f"{leg.name}.mass", f"{leg.name}.length", f"{leg.name}.com_from_ankle"]
    for leg in legs:
        names += [f"{leg.name}.foot.{key}" for key in leg.foot.PARAMETERS]
    return tuple(names)


class ShootingSystem:
    """The multiple-shooting equations of one gait structure, compiled once.

    Unknowns z, in order: for every step, every phase: the interval start
    states (4 each), then the phase duration.  Parameters p: `parameter_vector`.
    Built for the foot structures of both legs and a plan per step; solving
    again with other parameter values or another start reuses everything.
    """

    def __init__(self, structures: tuple[tuple, tuple], foot_sizes: tuple[int, int],
                 plan: tuple[StepPlan, ...]):
        self.plan, self.structures = plan, structures
        n_p = BODY_SIZE + foot_sizes[0] + foot_sizes[1]
        p = ca.MX.sym("p", n_p)
        self.n_params = n_p
        feet = (p[BODY_SIZE:BODY_SIZE + foot_sizes[0]], p[BODY_SIZE + foot_sizes[0]:])
        body0 = p[:BODY_SIZE]

        # Layout of z.
        self.node_index: list[list[list[int]]] = []    # [step][phase][interval] -> start column
        self.duration_index: list[list[int]] = []      # [step][phase] -> column
        n_z = 0
        for step in plan:
            nodes, durations = [], []
            for phase in step.phases:
                nodes.append([n_z + 4 * i for i in range(phase.intervals)])
                n_z += 4 * phase.intervals
                durations.append(n_z)
                n_z += 1
            self.node_index.append(nodes)
            self.duration_index.append(durations)
        self.n_z = n_z
        z = ca.MX.sym("z", n_z)

        def node(k, j, i):
            start = self.node_index[k][j][i]
            return z[start:start + 4]

        equations, gaps, step_ends, descriptors, margins, clearances = [], [], [], [], [], []
        for k, step in enumerate(plan):
            s = step.stance
            f = step_functions(structures[s], structures[1 - s])
            body = body0 if s == 0 else swap_roles(body0)
            stance_foot, swing_foot = feet[s], feet[1 - s]
            bounds, segs = f.stance_phases(stance_foot)
            # The step's contact stays in its planned phases: it starts after the
            # previous phase's end and strikes before the next phase would begin.
            first_phase, last_phase = step.phases[0].phase, step.phases[-1].phase
            if first_phase > 0:
                margins.append(node(k, 0, 0)[0] - bounds[first_phase - 1])
            for j, phase in enumerate(step.phases):
                seg = segs[phase.phase, :].T
                phi = _interval_map(structures[s], phase.kind, phase.rk_steps)
                tau = z[self.duration_index[k][j]] / phase.intervals
                for i in range(phase.intervals):
                    if i > 0 or j > 0:  # swing-foot height and gap at the interior nodes
                        clearances.append(f.guard(node(k, j, i), body, seg, swing_foot)[:2])
                    x_end = phi(node(k, j, i), body, seg, tau)
                    if i + 1 < phase.intervals:
                        equations.append(node(k, j, i + 1) - x_end)
                    elif j + 1 < len(step.phases):
                        equations.append(node(k, j + 1, 0) - x_end)
                        equations.append(x_end[0] - bounds[phase.phase])
                    else:
                        guard = f.guard(x_end, body, seg, swing_foot)
                        equations.append(guard[0])
                        gaps.append(guard[1])
                        x_plus = f.impact(x_end, body, seg, swing_foot)[0]
                        k_next = (k + 1) % len(plan)
                        equations.append(x_plus - node(k_next, 0, 0))
                        step_ends.append(x_end)
                        if last_phase < segs.size1() - 1:
                            margins.append(bounds[last_phase] - x_end[0])
                        # Step period, inter-leg angle at the heel strike ending the step,
                        # step length (contact advance plus the gap between the feet).
                        first = segs[step.phases[0].phase, :].T
                        advance = (f.contact(x_end, body, seg)[0]
                                   - f.contact(node(k, 0, 0), body, first)[0])
                        durations = [z[d] for d in self.duration_index[k]]
                        descriptors.append(ca.vertcat(sum(durations), x_end[0] - x_end[1],
                                                      advance + guard[1]))
        residual = ca.vertcat(*equations)
        if residual.size1() != n_z:
            raise RuntimeError(f"shooting system is not square: {residual.size1()} equations, {n_z} unknowns")
        # Expanded to SX: evaluated by CasADi's virtual machine without MX overhead.
        self.residual = ca.Function("shooting", [z, p], [residual], ["z", "p"], ["G"]).expand()
        self.residual_jacobian = ca.Function("shooting_jacobian", [z, p],
                                             [residual, ca.jacobian(residual, z)], ["z", "p"],
                                             ["G", "J"]).expand()
        self.step_ends = ca.Function("step_ends", [z, p], [ca.horzcat(*step_ends)], ["z", "p"], ["x_end"])
        # For continuation: the residual, its Jacobian and its derivative along a
        # direction dp of the parameters, in one call.
        dp = ca.MX.sym("dp", n_p)
        self.continuation_terms = ca.Function(
            "shooting_continuation", [z, p, dp],
            [residual, ca.jacobian(residual, z), ca.jtimes(residual, p, dp)],
            ["z", "p", "dp"], ["G", "J", "G_p_dp"]).expand()
        self.gaps = ca.vertcat(*gaps)
        # Admissibility of the phase plan (>= 0): see `structure_tests` in continuation.
        self.phase_margins = ca.vertcat(*margins)
        # Swing-foot height above the slope and gap ahead of the stance contact at the
        # interior shooting nodes (rows); scuffing with the feet together is ignored
        # (assumption A1), a contact ahead of the stance foot is a premature heel strike.
        self.node_clearances = ca.horzcat(*clearances)
        self.clearance_function = ca.Function("clearances", [z, p], [self.node_clearances])
        # Rows: step period, inter-leg angle, step length; one column per step.
        self.descriptor_expressions = ca.horzcat(*descriptors)
        self.descriptors = ca.Function("descriptors", [z, p], [self.descriptor_expressions], ["z", "p"],
                                       ["D"])
        # The symbols and equations, for NLPs built on this system (the symmetry solve).
        self.z_symbol, self.p_symbol, self.equations = z, p, residual
        # The closure (impact of the last step onto the first node) is the last 4 rows.
        self.closure_rows = np.arange(n_z - 4, n_z)
        self.start_columns = np.arange(4)

    @functools.cached_property
    def _ipopt(self):
        nlp = {"x": self.z_symbol, "p": self.p_symbol, "f": 0, "g": ca.vertcat(self.equations, self.gaps)}
        # NaN trial points are rejected by Ipopt's line search; CasADi's warnings about
        # them would only flood the user's terminal.
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "show_eval_warnings": False, "calc_lam_p": False, "calc_lam_x": False,
                "ipopt.tol": 1e-12, "ipopt.constr_viol_tol": 1e-12,
                "ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": 200}
        return ca.nlpsol("gait", "ipopt", nlp, opts)

    def lower_bounds(self) -> np.ndarray:
        lbz = np.full(self.n_z, -np.inf)
        for durations in self.duration_index:
            lbz[durations] = 0.0
        return lbz

    def evaluate(self, z, p) -> tuple[np.ndarray, np.ndarray]:
        g, jac = self.residual_jacobian(z, p)
        return np.array(g, dtype=float).ravel(), np.array(jac, dtype=float)

    def newton(self, z0, p, tol: float, max_iter: int, deflate=()) -> "SolverReport":
        """Newton's method with backtracking on the max-norm of the residual.

        With `deflate` (known roots of this system), Newton is applied to the
        deflated residual m(z) G(z), m(z) = prod_i (1 / |z - z_i|^2 + 1)
        (Farrell, Birkisson and Funke 2015), which keeps it from converging to
        those roots again; convergence is still judged on G itself.
        """
        z = np.array(z0, dtype=float)
        lbz = self.lower_bounds()
        known = [np.asarray(root, dtype=float) for root in deflate]

        def deflated(z, g, jac=None):
            factor, grad = 1.0, np.zeros_like(z)
            for root in known:
                d2 = float(np.dot(z - root, z - root))
                if d2 == 0:
                    return np.full_like(g, np.inf), None
                term = 1 / d2 + 1
                factor *= term
                grad += (-2 * (z - root) / d2**2) / term
            if jac is None:
                return factor * g, None
            return factor * g, factor * (jac + np.outer(g, grad))

        g, jac = self.evaluate(z, p)
        r = np.max(np.abs(g))
        for iteration in range(max_iter):
            interrupts.check()
            if r < tol:
                return SolverReport(z, True, "converged", r, iteration, "newton")
            h, jac_h = deflated(z, g, jac)
            if jac_h is None or not np.all(np.isfinite(h)):
                return SolverReport(z, False, "started on a deflated root", r, iteration, "newton")
            try:
                dz = np.linalg.solve(jac_h, -h)
            except np.linalg.LinAlgError:
                return SolverReport(z, False, "singular Jacobian", r, iteration, "newton")
            merit = np.max(np.abs(h))
            alpha = 1.0
            while True:
                trial = z + alpha * dz
                if np.all(trial >= lbz):
                    g_trial = np.array(self.residual(trial, p), dtype=float).ravel()
                    h_trial, _ = deflated(trial, g_trial)
                    merit_trial = np.max(np.abs(h_trial))
                    if np.isfinite(merit_trial) and (merit_trial < (1 - 1e-4 * alpha) * merit
                                                     or np.max(np.abs(g_trial)) < tol):
                        break
                alpha /= 2
                if alpha < 1e-6:
                    return SolverReport(z, False, "line search failed (no decrease of the residual)",
                                         r, iteration, "newton")
            z = trial
            g, jac = self.evaluate(z, p)
            r = np.max(np.abs(g))
        ok = r < tol
        return SolverReport(z, ok, "converged" if ok else "maximum iterations reached", r, max_iter, "newton")

    def ipopt(self, z0, p, tol: float, min_gap: float) -> "SolverReport":
        """Ipopt on G = 0 with every heel strike at least `min_gap` (m) ahead of the stance
        contact (`min_heel_strike_gap`)."""
        n_eq = self.n_z
        n_gap = self.gaps.size1()
        lbg = np.concatenate([np.zeros(n_eq), np.full(n_gap, min_gap)])
        ubg = np.concatenate([np.zeros(n_eq), np.full(n_gap, np.inf)])
        solver = self._ipopt
        sol = solver(x0=z0, p=p, lbx=self.lower_bounds(), ubx=np.inf, lbg=lbg, ubg=ubg)
        stats = solver.stats()
        z = np.array(sol["x"], dtype=float).ravel()
        r = float(np.max(np.abs(np.array(self.residual(z, p), dtype=float))))
        return SolverReport(z, bool(stats["success"]) and r < tol, str(stats["return_status"]), r,
                             int(stats["iter_count"]), "ipopt")

    def monodromy(self, z, p) -> np.ndarray:
        """The exact Jacobian of the K-step return map at the first node (4 x 4)."""
        _, jac = self.evaluate(z, p)
        open_rows = np.setdiff1d(np.arange(self.n_z), self.closure_rows)
        rest = np.setdiff1d(np.arange(self.n_z), self.start_columns)
        dz_dy = -np.linalg.solve(jac[np.ix_(open_rows, rest)], jac[np.ix_(open_rows, self.start_columns)])
        close = jac[self.closure_rows]
        return close[:, self.start_columns] + np.eye(4) + close[:, rest] @ dz_dy


@dataclass
class SolverReport:
    z: np.ndarray
    success: bool
    status: str
    residual: float
    iterations: int
    method: str


@functools.lru_cache(maxsize=None)
def _interval_map(structure: tuple, kind: SegmentKind, steps: int) -> ca.Function:
    """The (cached) interval map of a stance foot structure's segment kind."""
    functions = step_functions(structure, structure)
    return interval_map(functions.ode[kind], steps, f"phi_{kind.value}_{steps}")


@functools.lru_cache(maxsize=64)
def shooting_system(structures, foot_sizes, plan) -> ShootingSystem:
    """The (cached) shooting system of a gait structure: keyed by structure and plan
    only, every number (body, feet, leg lengths) is a parameter, so one system serves
    every walker of that structure (a population sweep builds it once per worker)."""
    return ShootingSystem(structures, foot_sizes, plan)


def min_heel_strike_gap(problem: Problem, settings: "OrbitSettings") -> float:
    """How far (m) a heel strike must land ahead of the stance contact (assumption A1)."""
    return settings.simulation.min_heel_strike_gap * min(leg.length for leg in problem.legs)


def reduced_multipliers(monodromy: np.ndarray, flow: np.ndarray) -> np.ndarray:
    """Eigenvalues of the return map on R^4 / span(flow): the structural 0 removed.

    In a basis (flow, E) with E completing it, the map is block triangular with
    a zero first column (the flow direction maps to 0); the multipliers are the
    eigenvalues of the trailing 3 x 3 block.  Sorted by decreasing modulus.
    """
    basis, _ = np.linalg.qr(np.column_stack([flow, np.eye(4)]))
    change = np.column_stack([flow / np.linalg.norm(flow), basis[:, 1:4]])
    block = np.linalg.solve(change, monodromy @ change)[1:, 1:]
    values = np.linalg.eigvals(block)
    return values[np.argsort(-np.abs(values), kind="stable")]


# ---------------------------------------------------------------------------
# The result
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Gait:
    """A periodic gait, or the report of a solve that did not find one.

    `converged` is true only for a gait that solved the shooting equations to
    `residual` < tol and passed the independent simulation check.  Never use
    the other fields of an unconverged result as a gait.
    """

    problem: Problem
    converged: bool
    status: str
    reason: str
    residual: float
    method: str
    iterations: int
    period: int
    steps: tuple[Step, ...] = ()
    floquet_multipliers: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    state0: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    stance0: int = 0
    verification_error: float = math.nan
    integration_error: float = math.nan
    cost_of_transport: float = math.nan
    solve_time: float = math.nan
    monodromy: np.ndarray | None = field(default=None, repr=False)
    """The exact Jacobian of the K-step return map at `state0` (4 x 4)."""
    attractor: Attractor | None = None
    """What the walker does from the default start (None: not judged)."""
    walked: bool | None = None
    """Whether this gait is the attractor: the walk from the default start settles onto
    it (None: not judged)."""
    natural_gait: "Gait | None" = field(default=None, repr=False)
    """When the walker settles into a gait of another period: the gait of the natural
    period (1 step, or a 2-step stride), if it exists; stable or not, it is not walked
    from the default start (a coexisting gait, or the one that period-doubled)."""
    z: np.ndarray | None = field(default=None, repr=False)
    system: ShootingSystem | None = field(default=None, repr=False)

    @property
    def spectral_radius(self) -> float:
        m = self.floquet_multipliers
        return float(np.max(np.abs(m))) if len(m) else math.nan

    @property
    def stable(self) -> bool:
        return bool(self.converged and self.spectral_radius < 1)

    @property
    def stride_period(self) -> float:
        """Duration of the whole period (s)."""
        return float(sum(step.step_period for step in self.steps))

    @property
    def step_period(self) -> float:
        """Mean step period over the period (s); per step in `steps`."""
        return self.stride_period / len(self.steps) if self.steps else math.nan

    def to_dict(self) -> dict:
        return {
            "problem": self.problem.name,
            "source": self.problem.source,
            "converged": self.converged,
            "status": self.status,
            "reason": self.reason,
            "residual": self.residual,
            "method": self.method,
            "iterations": self.iterations,
            "period": self.period,
            "steps": [step.as_dict() for step in self.steps],
            "floquet_multipliers": [[float(v.real), float(v.imag)] for v in self.floquet_multipliers],
            "spectral_radius": self.spectral_radius if self.converged else None,
            "stable": self.stable,
            "state0": [float(v) for v in self.state0],
            "stance0": self.problem.legs[self.stance0].name,
            "cost_of_transport": self.cost_of_transport,
            "verification_error": self.verification_error,
            "integration_error": self.integration_error,
            "solve_time_s": self.solve_time,
            "walked": self.walked,
            "attractor": self.attractor.to_dict() if self.attractor is not None else None,
            "natural_gait": self.natural_gait.summary() if self.natural_gait is not None else None,
        }

    def summary(self) -> dict:
        """The gait in a few numbers: period, convergence, stability, step period."""
        return {"period": self.period, "converged": self.converged, "stable": self.stable,
                "spectral_radius": self.spectral_radius if self.converged else None,
                "step_period": self.step_period if self.converged else None, "walked": self.walked}


# ---------------------------------------------------------------------------
# Initial guesses
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Guess:
    plan: tuple[StepPlan, ...]
    z: np.ndarray
    source: str


def guess_from_steps(problem: Problem, steps: list[Step], settings: OrbitSettings,
                     plan: tuple[StepPlan, ...] | None = None) -> Guess:
    """Shooting unknowns from simulated steps: their phases, durations and nodes.

    With `plan` (of the same phase sequences), its intervals and Runge-Kutta
    steps are used, so that the guess lives in that plan's unknowns.
    """
    model = WalkerModel(problem)
    tau = model.time_scale
    names = [leg.name for leg in problem.legs]
    plans, z = [], []
    for k, step in enumerate(steps):
        stance = names.index(step.stance_leg)
        integ = StepIntegrator(model, stance, settings.simulation)
        phases = model.phases(stance)
        phase_plans = []
        for j, (phase, duration, start) in enumerate(zip(step.phase_indices, step.phase_durations,
                                                          step.phase_states)):
            if plan is not None:
                given = plan[k].phases[j]
                intervals, rk_steps = given.intervals, given.rk_steps
            else:
                intervals = max(1, math.ceil(duration / (settings.interval * tau)))
                needed = max(1, math.ceil(duration / intervals / (settings.rk_step * tau)))
                # A power of two, so that walkers of one structure share few plans and
                # with them their cached shooting systems (at most twice the steps needed).
                rk_steps = 1 << (needed - 1).bit_length()
            phase_plans.append(PhasePlan(phase, phases.kinds[phase], intervals, rk_steps))
            for i in range(intervals):
                z.extend(integ.flow(np.array(start), phase, duration * i / intervals))
            z.append(duration)
        plans.append(StepPlan(stance, tuple(phase_plans)))
    return Guess(tuple(plans), np.array(z, dtype=float), "simulation")


def phase_sequence(plan: tuple[StepPlan, ...]) -> tuple:
    """(stance leg, phase indices) per step: what a plan visits, without its mesh."""
    return tuple((step.stance, tuple(phase.phase for phase in step.phases)) for step in plan)


def settled_guess(problem: Problem, period: int, settle_tol: float,
                  settings: OrbitSettings) -> tuple[Guess | None, str]:
    """Simulate from the default start until the walk repeats to `settle_tol`
    (or `settle_steps`); the guess is made of its last `period` steps."""
    until = None if math.isinf(settle_tol) else settle_tol
    steps = period if until is None else settings.settle_steps
    run = simulate(problem, default_state(problem, settings.simulation), steps,
                   settings=settings.simulation, until_change=until, lag=period)
    if len(run.steps) < period:
        return None, (f"no initial guess: the walk from the default start falls in step {len(run.steps) + 1} "
                      f"({run.outcome.value.removeprefix('fell: ')})")
    last = list(run.steps[-period:])
    first_name = problem.legs[problem.first_stance].name
    if not problem.identical_legs and last[0].stance_leg != first_name and len(run.steps) > period:
        last = list(run.steps[-period - 1:-1])
    return guess_from_steps(problem, last, settings), ""


def candidate_runs(problem: Problem, period: int, settings: OrbitSettings) -> list[list[Step]]:
    """One simulated period from each candidate pose of `default_state` that completes it."""
    from gaitopt.hybrid.simulation import DEFAULT_HALF_ANGLES, DEFAULT_RATES
    model = WalkerModel(problem)
    before = 1 - problem.first_stance
    functions = model.functions(before)
    body, phases, swing = model.body(before), model.phases(before), model.foot(problem.first_stance)
    runs = []
    for alpha in DEFAULT_HALF_ANGLES:
        for rate in DEFAULT_RATES:
            pre = np.array([alpha, -alpha, rate / model.time_scale, rate / model.time_scale])
            seg = phases.segments[phases.index(alpha)]
            post = np.array(functions.impact(pre, body, seg, swing)[0], dtype=float).ravel()
            run = simulate(problem, post, period, settings=settings.simulation)
            if len(run.steps) == period:
                runs.append(list(run.steps))
    return runs


# ---------------------------------------------------------------------------
# Solving
# ---------------------------------------------------------------------------

def default_period(problem: Problem) -> int:
    """Steps K of a gait by default: 1 for identical legs, 2 (a stride) for different ones."""
    return 1 if problem.identical_legs else 2


def check_period(problem: Problem, period: int) -> None:
    """Refuse K < 1, and an odd K for different legs (they alternate in stance)."""
    if period < 1:
        raise GaitError(f"period {period}: must be >= 1")
    if not problem.identical_legs and period % 2:
        raise GaitError(f"period {period} for '{problem.name}': its two legs differ and alternate "
                        "as stance leg, so a periodic gait has an even number of steps (try 2)")


def solve_from_guess(problem: Problem, guess: Guess, settings: OrbitSettings, deflate=()) -> Gait:
    """Solve the shooting equations from a guess, then describe and verify the gait.

    `deflate`: solutions z of the same structure that Newton must not return.
    """
    started = time.perf_counter()
    system = system_for(problem, guess.plan, settings)
    p = parameter_vector(problem)
    report = None
    if settings.method in (SolveMethod.AUTO, SolveMethod.NEWTON):
        report = system.newton(guess.z, p, settings.tol, settings.max_iter, deflate)
    if settings.method is SolveMethod.IPOPT or (settings.method is SolveMethod.AUTO and not report.success
                                                and not deflate):
        report = system.ipopt(guess.z, p, settings.tol, min_heel_strike_gap(problem, settings))
    return describe(problem, system, report, settings, time.perf_counter() - started)


def system_for(problem: Problem, plan: tuple[StepPlan, ...], settings: OrbitSettings) -> ShootingSystem:
    """The cached shooting system of a problem's structure and a plan."""
    model = WalkerModel(problem)
    structures = (problem.legs[0].foot.structure, problem.legs[1].foot.structure)
    foot_sizes = (len(model.foot(0)), len(model.foot(1)))
    return shooting_system(structures, foot_sizes, plan)


def describe(problem: Problem, system: ShootingSystem, report: "SolverReport",
             settings: OrbitSettings, solve_time: float) -> Gait:
    """Gait descriptors, multipliers and the verification of a solver's answer."""
    period = len(system.plan)
    stance0 = system.plan[0].stance
    base = dict(problem=problem, status=report.status, residual=report.residual, method=report.method,
                iterations=report.iterations, period=period, stance0=stance0, solve_time=solve_time)
    if not report.success:
        return Gait(converged=False, reason=f"the shooting equations did not converge ({report.status}; "
                    f"residual {report.residual:.2e})", **base)
    model = WalkerModel(problem)
    z, p = report.z, parameter_vector(problem)
    x_ends = np.array(system.step_ends(z, p), dtype=float)
    steps = []
    for k, step in enumerate(system.plan):
        starts = [z[system.node_index[k][j][0]:system.node_index[k][j][0] + 4] for j in range(len(step.phases))]
        durations = [z[system.duration_index[k][j]] for j in range(len(step.phases))]
        visited = [phase.phase for phase in step.phases]
        phases = model.phases(step.stance)
        loss, x_after = heel_strike_loss(model, step.stance, x_ends[:, k], phases.segments[visited[-1]])
        steps.append(step_record(model, step.stance, starts[0], x_ends[:, k], durations,
                                 phases.segments[visited[0]], phases.segments[visited[-1]],
                                 [phases.names[i] for i in visited], visited, starts, loss, x_after))
    state0 = z[:4].copy()
    base.update(steps=tuple(steps), state0=state0, z=z, system=system)
    # The shooting equations are solved; what fails from here is the gait, not the solver.
    solved = f"the shooting equations are solved ({report.method}, residual {report.residual:.1e}), but "
    base["status"] = "verification failed"
    try:
        check = simulate(problem, state0, period, stance=stance0, settings=settings.simulation)
    except ValueError as error:   # a root outside the walker's states (e.g. the hip below the ankle)
        return Gait(converged=False, verification_error=math.inf,
                    reason=solved + f"its first state is not a walker's: {error}", **base)
    if len(check.steps) < period:
        return Gait(converged=False, verification_error=math.inf,
                    reason=solved + f"the independent simulation from the solved state did not complete the "
                    f"period ({check.ending()}): the solution is not a gait", **base)
    error = float(np.max(np.abs(check.final_state - state0)))
    base["verification_error"] = error
    if error > settings.verify_tol:
        phases_sim = [s.phases for s in check.steps]
        phases_gait = [s.phases for s in steps]
        why = (f"its phase sequence differs: {phases_sim} against {phases_gait}"
               if phases_sim != phases_gait else "it returns elsewhere")
        return Gait(converged=False, reason=solved + f"the independent simulation from the solved state misses "
                    f"it by {error:.2e} after {period} steps ({why}): the solution is not a physical gait",
                    **base)
    # Multipliers: exact Jacobian, with the flow direction at the start removed.
    f0 = model.functions(stance0)
    first = system.plan[0].phases[0]
    seg0 = model.phases(stance0).segments[first.phase]
    flow = np.array(f0.ode[first.kind](state0, model.body(stance0), seg0), dtype=float).ravel()
    try:
        monodromy = system.monodromy(z, p)
        multipliers = reduced_multipliers(monodromy, flow)
    except np.linalg.LinAlgError:
        base["status"] = "singular Jacobian at the solution"
        return Gait(converged=False, reason="the shooting Jacobian is singular at the solution (a "
                    "multiplier at +1, e.g. a fold, or a degenerate root)", **base)
    base.update(floquet_multipliers=multipliers, monodromy=monodromy, status=report.status,
                cost_of_transport=cost_of_transport(problem, steps),
                integration_error=integration_error(problem, system, z))
    return Gait(converged=True, reason="", **base)


def cost_of_transport(problem: Problem, steps) -> float:
    """Energy dissipated over the steps (heel strikes, and pivot transitions in the
    pivot model) per unit weight and distance travelled along the slope."""
    dissipated = sum(s.energy - s.energy_end + s.heel_strike_loss for s in steps)
    distance = sum(s.step_length for s in steps)
    return dissipated / (problem.total_mass * problem.gravity * distance)


def integration_error(problem: Problem, system: ShootingSystem, z) -> float:
    """Error estimate of the shooting intervals' Runge-Kutta maps (step doubling).

    For an 8th-order method |Phi_m - Phi_2m| (256 / 255) estimates the error of
    Phi_m; the largest over all intervals of the solved gait is returned.
    """
    model = WalkerModel(problem)
    worst = 0.0
    for k, step in enumerate(system.plan):
        body = model.body(step.stance)
        for j, phase in enumerate(step.phases):
            tau = z[system.duration_index[k][j]] / phase.intervals
            seg = model.phases(step.stance).segments[phase.phase]
            coarse = _interval_map(system.structures[step.stance], phase.kind, phase.rk_steps)
            fine = _interval_map(system.structures[step.stance], phase.kind, 2 * phase.rk_steps)
            for start in system.node_index[k][j]:
                x = z[start:start + 4]
                difference = np.array(coarse(x, body, seg, tau) - fine(x, body, seg, tau), dtype=float)
                worst = max(worst, float(np.max(np.abs(difference))) * 256 / 255)
    return worst


def solve(problem: Problem, settings: OrbitSettings | None = None, progress=None, **options) -> Gait:
    """The gait the walker walks, or the gait asked for, with the judgement of the walk.

    By default the answer is the attractor of the walk from the default start
    (`attractor`): the smallest-period stable gait the walk settles onto, solved by
    shooting and verified; when the walk does not settle (aperiodic) or falls, the
    gait of the natural period (1 step for identical legs, a 2-step stride for
    different legs) if it exists, with `walked` False.  `settings.period` or a
    `settings.gait` other than STABLE force a gait (`solve_period`); it is judged
    against the walk all the same.  With `settings.attractor` None nothing is judged
    and the gait of the period asked for (default: the natural one) is returned.
    `progress(steps)` is called while the walk is simulated.  Keyword `options` set
    fields of `settings` (`solve(problem, period=4)`, `method=SolveMethod.NEWTON`).
    """
    settings = with_options(settings or OrbitSettings(), options, "solve")
    period = settings.period or default_period(problem)
    check_period(problem, period)
    forced = settings.period is not None or settings.gait is not GaitChoice.STABLE
    if settings.attractor is None:
        return solve_period(problem, period, settings)
    if forced:
        return judge(solve_period(problem, period, settings), problem, settings, progress)
    # The common case: the natural-period gait from the walk's first steps, which the
    # walk then approaches at the rate its multipliers predict.
    walk = start_walk(problem, settings)
    walk.extend(period)
    first = solve_from_steps(problem, walk.steps, settings) if len(walk.steps) == period else None
    attractor, found = find_attractor(walk, [first], lambda steps: solve_from_steps(problem, steps, settings),
                                      settings.attractor, progress)
    if found is not None:
        natural = first if first is not None and first.converged and first.period != found.period else None
        return replace(found, attractor=attractor, walked=True,
                       natural_gait=None if natural is None else replace(natural, walked=False))
    if first is None or not first.converged:
        first = _natural_gait(problem, period, walk, settings)
    if not first.converged and not walk.fell:   # say what the walk did, too
        first = replace(first, reason=f"{first.reason}; {attractor.sentence()}")
    return replace(first, attractor=attractor, walked=False)


def start_walk(problem: Problem, settings: OrbitSettings) -> Walk:
    """The walk from the documented default start (`default_state`), not yet simulated."""
    start = default_start(problem, settings.simulation)
    return Walk(problem, start.state, problem.first_stance, settings.simulation, start.note)


def judge(gait: Gait, problem: Problem | None = None, settings: OrbitSettings | None = None,
          progress=None) -> Gait:
    """`gait` with the judgement of the walk from the default start of `problem` (the
    gait's own by default): the attractor, and whether `gait` is it (`walked`)."""
    settings = settings or OrbitSettings()
    problem = problem or gait.problem
    attractor_settings = settings.attractor or AttractorSettings()
    walk = start_walk(problem, settings)
    attractor, found = find_attractor(walk, [gait], lambda steps: solve_from_steps(problem, steps, settings),
                                      attractor_settings, progress)
    # The attractor may be this gait solved again, from another point of its cycle, or
    # this gait walked K / d times over: the same orbit either way.
    walked = found is not None and gait.converged and (found is gait or same_orbit(found, gait, problem))
    return replace(gait, attractor=attractor, walked=walked)


def solve_from_steps(problem: Problem, steps, settings: OrbitSettings) -> Gait:
    """The gait of period len(steps) solved from those simulated steps (the guess)."""
    steps = list(steps)
    if problem.model is ContactModel.PIVOTS:
        stance = [leg.name for leg in problem.legs].index(steps[0].stance_leg)
        return solve_pivot_gait(problem, len(steps), settings, start=(np.array(steps[0].state_start), stance))
    return solve_from_guess(problem, guess_from_steps(problem, steps, settings), settings)


def _natural_gait(problem: Problem, period: int, walk: Walk, settings: OrbitSettings) -> Gait:
    """The natural-period gait when the walk's first steps did not give it: from the
    walk's last steps, else from the candidate starts of `default_state`."""
    if len(walk.steps) >= period:
        gait = solve_from_steps(problem, walk.last_steps(period, problem.first_stance), settings)
        if gait.converged:
            return gait
    if problem.model is ContactModel.ROLLING:
        found = distinct_gaits(problem, period, settings, first_only=True)
        if found:
            return found[0]
    why = (f"the walk from the default start {_fall_words(walk)}" if walk.fell
           else "neither the walk's steps nor the candidate starts of the default state lead to a converged, "
                "verified gait")
    return Gait(problem=problem, converged=False, status="no gait found", reason=why,
                residual=math.inf, method=settings.method.value, iterations=0, period=period)


def _fall_words(walk: Walk) -> str:
    """'falls in step 3 (the hip reached the slope)'."""
    return f"falls in step {len(walk.steps) + 1} ({walk.outcome.value.removeprefix('fell: ')})"


def solve_period(problem: Problem, period: int, settings: OrbitSettings) -> Gait:
    """The gait of `period` steps, not judged against the walk (`settings.gait` chooses
    among several: STABLE, the one simulation settles to; LONG or SHORT step period)."""
    check_period(problem, period)
    if problem.model is ContactModel.PIVOTS:
        return solve_pivot_gait(problem, period, settings)
    if settings.gait is GaitChoice.STABLE:
        # A guess from an unsettled walk may lead to another (unstable) gait:
        # that answer is kept only if the settled walk does not give a stable one.
        gait, fallback = None, None
        for tol in settings.settle_tols:
            guess, why = settled_guess(problem, period, tol, settings)
            if guess is None:
                # The walk from the default start falls: the candidate starts may still reach
                # the gait (as `solve` does for its natural period).
                found = distinct_gaits(problem, period, settings, first_only=True) if problem.model is \
                    ContactModel.ROLLING else []
                if found:
                    return found[0]
                return Gait(problem=problem, converged=False, status="no initial guess", reason=why,
                            residual=math.inf, method=settings.method.value, iterations=0, period=period)
            gait = solve_from_guess(problem, guess, settings)
            if gait.stable:
                return gait
            if gait.converged and fallback is None:
                fallback = gait
        return gait if gait.converged or fallback is None else fallback
    found = distinct_gaits(problem, period, settings)
    if not found:
        return Gait(problem=problem, converged=False, status="no gait found",
                    reason="no candidate start led to a converged, verified gait", residual=math.inf,
                    method=settings.method.value, iterations=0, period=period)
    key = (lambda g: g.stride_period)
    return max(found, key=key) if settings.gait is GaitChoice.LONG else min(found, key=key)


def distinct_gaits(problem: Problem, period: int, settings: OrbitSettings,
                   first_only: bool = False) -> list[Gait]:
    """Distinct converged gaits reached from the candidate starts (the first only, with
    `first_only`).

    From each candidate guess Newton is run on the shooting equations deflated
    by the gaits of the same structure found so far, so a second gait is found
    even where the first attracts Newton's method from everywhere.
    """
    found: list[Gait] = []
    for steps in candidate_runs(problem, period, settings):
        guess = guess_from_steps(problem, steps, settings)
        same = [g for g in found if phase_sequence(g.system.plan) == phase_sequence(guess.plan)]
        if same:
            guess = guess_from_steps(problem, steps, settings, plan=same[0].system.plan)
        deflate = [g.z for g in same if g.system.plan == guess.plan]
        gait = solve_from_guess(problem, guess, settings, deflate=deflate)
        if gait.converged and all(np.max(np.abs(gait.state0 - other.state0)) > 1e-6 for other in found):
            found.append(gait)
            if first_only:
                break
    return found


def solve_near(gait: Gait, problem: Problem, settings: OrbitSettings | None = None) -> Gait:
    """Re-solve warm: the same shooting system (no rebuild), new parameter values,
    started from a converged gait's unknowns.  The route for scripted studies and
    continuation; `problem` must have the same structure as the gait's."""
    settings = settings or OrbitSettings()
    if gait.z is None or gait.system is None:
        raise GaitError("solve_near needs a solved gait (with its shooting unknowns) to start from")
    guess = Guess(gait.system.plan, gait.z, "previous gait")
    return solve_from_guess(problem, guess, settings)


def solve_pivot_gait(problem: Problem, period: int, settings: OrbitSettings, start=None) -> Gait:
    """The periodic gait of the pivot model: Newton's method on its simulated return map.

    With pivots fixed on the shapes (`pivots`), the pivot model is an autonomous
    hybrid system and its gaits are exact periodic orbits; but a step crosses
    thousands of pivots, so instead of multiple shooting over every pivot
    segment, the fixed point of the K-step return map P is found by Newton's
    method with a forward-difference Jacobian of P (each column one simulated
    period), started from the rolling model's gait (its e -> infinity limit for
    the rigid transition).  The map is continuous but only piecewise smooth (the
    number of pivots crossed changes where a heel-strike contact passes a
    pivot); a solve that stalls on such a kink is reported as not converged.
    Floquet multipliers come from a central-difference Jacobian at the solution.
    `start` = (post-impact state, stance leg index) starts Newton there instead.
    """
    started = time.perf_counter()
    base = dict(problem=problem, method="newton (simulated return map)", period=period)
    if start is None:
        rolling = solve_period(problem.with_values({"model": "rolling"}), period,
                               replace(settings, gait=GaitChoice.STABLE))
        if not rolling.converged:
            return Gait(converged=False, status="no initial guess", residual=math.inf, iterations=0,
                        reason="the rolling model, whose gait starts the pivot solve, has no gait: "
                        + rolling.reason, **base)
        start = (rolling.state0, rolling.stance0)
    y, stance0 = np.array(start[0], dtype=float), int(start[1])
    sim = settings.simulation

    def return_map(state):
        run = simulate(problem, state, period, stance=stance0, settings=sim)
        return run.final_state if len(run.steps) == period else None

    h = 1e-7
    tol = max(settings.tol, 1e-10)  # the simulated map is accurate to about 1e-11
    residual, iteration, status = math.inf, 0, "maximum iterations reached"
    for iteration in range(settings.max_iter):
        p_y = return_map(y)
        if p_y is None:
            status = "the walker fell during the iteration"
            break
        r = p_y - y
        residual = float(np.max(np.abs(r)))
        if residual < tol:
            status = "converged"
            break
        jac = np.zeros((4, 4))
        for i in range(4):
            e = np.zeros(4)
            e[i] = h
            p_e = return_map(y + e)
            if p_e is None:
                break
            jac[:, i] = (p_e - p_y) / h
        try:
            y = y - np.linalg.solve(jac - np.eye(4), r)
        except np.linalg.LinAlgError:
            status = "singular Jacobian"
            break
    base.update(status=status, residual=residual, iterations=iteration, stance0=stance0, state0=y)
    if status != "converged":
        return Gait(converged=False, reason=f"Newton on the return map did not converge ({status}; "
                    f"residual {residual:.2e})", solve_time=time.perf_counter() - started, **base)
    run = simulate(problem, y, period, stance=stance0, settings=sim)
    jac = np.zeros((4, 4))
    hc = 1e-5
    for i in range(4):
        e = np.zeros(4)
        e[i] = hc
        ahead, behind = return_map(y + e), return_map(y - e)
        if ahead is None or behind is None:
            return Gait(converged=False, reason="the walker falls from a state 1e-5 from the solved one: no "
                        "multipliers", solve_time=time.perf_counter() - started, **base)
        jac[:, i] = (ahead - behind) / (2 * hc)
    model = WalkerModel(problem)
    first_seg = _first_pivot_segment(problem, y, stance0, sim)
    flow = np.array(model.functions(stance0).ode[SegmentKind.PIVOT](y, model.body(stance0), first_seg),
                    dtype=float).ravel()
    multipliers = reduced_multipliers(jac, flow)
    return Gait(converged=True, reason="", steps=run.steps, floquet_multipliers=multipliers, monodromy=jac,
                verification_error=residual, cost_of_transport=cost_of_transport(problem, run.steps),
                solve_time=time.perf_counter() - started, **base)


def _first_pivot_segment(problem: Problem, state, stance: int, settings) -> np.ndarray:
    from gaitopt.hybrid.pivots import PivotStance

    walker = PivotStance(WalkerModel(problem), stance, settings)
    return walker.first_pivot(np.asarray(state, dtype=float))[0]
