"""The multiple-shooting system of a periodic gait: unknowns, equations, Newton and
Ipopt solves, Floquet multipliers (docs/theory/periodic-gaits.md, docs/theory/floquet.md).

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

import functools
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from gaitopt.base import interrupts
from gaitopt.base.evaluation import NumericFunction
from gaitopt.base.ipopt_watch import IpoptWatch
from gaitopt.model.keys import ContactModel
from gaitopt.model.problem import Problem
from gaitopt.model.shapes import SegmentKind
from gaitopt.model.walker import BODY_SIZE, WalkerModel, step_functions, swap_roles
from gaitopt.periodic.interval_maps import (
    ChainedDerivatives,
    IntervalCall,
    cached_interval_map,
)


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
    names += [f"{leg.name}.inertia" for leg in legs]
    for leg in legs:
        names += [f"{leg.name}.foot.{key}" for key in leg.foot.PARAMETERS]
    return tuple(names)


def unknown_layout(plan: tuple[StepPlan, ...]) -> tuple[list[list[list[int]]], list[list[int]], int]:
    """The columns of the unknowns z: per step, per phase, the start column of each
    shooting interval's node and the column of the phase duration; and their count."""
    node_index, duration_index, n_z = [], [], 0
    for step in plan:
        nodes, durations = [], []
        for phase in step.phases:
            nodes.append([n_z + 4 * i for i in range(phase.intervals)])
            n_z += 4 * phase.intervals
            durations.append(n_z)
            n_z += 1
        node_index.append(nodes)
        duration_index.append(durations)
    return node_index, duration_index, n_z


@dataclass
class ShootingTerms:
    """The expressions a shooting system collects step by step."""

    equations: list = field(default_factory=list)
    gaps: list = field(default_factory=list)
    step_ends: list = field(default_factory=list)
    descriptors: list = field(default_factory=list)
    margins: list = field(default_factory=list)
    clearances: list = field(default_factory=list)


BOUND_ROUNDING = 1e-15
"""Newton clips a step that passes a duration's lower bound 0 by at most this (s)."""


class ShootingSystem:
    """The multiple-shooting equations of one gait structure, compiled once.

    Unknowns z, in order: for every step, every phase: the interval start
    states (4 each), then the phase duration.  Parameters p: `parameter_vector`.
    Built for the foot structures of both legs, a plan per step and the contact
    model's single-support equations (`ContactModel.continuous` ones); solving
    again with other parameter values or another start reuses everything.
    """

    def __init__(self, structures: tuple[tuple, tuple], foot_sizes: tuple[int, int],
                 plan: tuple[StepPlan, ...], contact: ContactModel = ContactModel.ROLLING):
        if not contact.continuous:
            raise ValueError(f"the shooting system needs a continuous contact model, not {contact.value}")
        self.plan, self.structures, self.contact = plan, structures, contact
        n_p = BODY_SIZE + foot_sizes[0] + foot_sizes[1]
        p = ca.MX.sym("p", n_p)
        self.n_params = n_p
        feet = (p[BODY_SIZE:BODY_SIZE + foot_sizes[0]], p[BODY_SIZE + foot_sizes[0]:])
        self.node_index, self.duration_index, self.n_z = unknown_layout(plan)
        z = ca.MX.sym("z", self.n_z)
        terms = ShootingTerms()
        for k, step in enumerate(plan):
            self._add_step(terms, k, step, z, feet, p[:BODY_SIZE])
        residual = ca.vertcat(*terms.equations)
        if residual.size1() != self.n_z:
            raise RuntimeError(f"shooting system is not square: {residual.size1()} equations, {self.n_z} unknowns")
        self._compile(z, p, feet, residual, terms)

    def _node(self, z, k, j, i):
        """The state at the start of interval i of phase j of step k."""
        start = self.node_index[k][j][i]
        return z[start:start + 4]

    def _add_step(self, terms: "ShootingTerms", k: int, step: StepPlan, z, feet, body0, flow=None) -> None:
        """The equations of step k (continuity, phase ends, heel strike, impact onto the
        next step's first node) and its gaps, margins, clearances and descriptors.

        `flow(k, j, i, x, body, seg, tau, phase, structure)`, if given, stands for the
        interval maps (see `_chained`)."""
        node = functools.partial(self._node, z)
        s = step.stance
        f = step_functions(self.structures[s], self.structures[1 - s], self.contact)
        body = body0 if s == 0 else swap_roles(body0)
        swing_foot = feet[1 - s]
        bounds, segs = f.stance_phases(feet[s])
        # The step's contact stays in its planned phases: it starts after the
        # previous phase's end and strikes before the next phase would begin.
        first_phase, last_phase = step.phases[0].phase, step.phases[-1].phase
        if first_phase > 0:
            terms.margins.append(node(k, 0, 0)[0] - bounds[first_phase - 1])
        for j, phase in enumerate(step.phases):
            seg = segs[phase.phase, :].T
            phi = cached_interval_map(self.structures[s], phase.kind, phase.rk_steps, self.contact)
            tau = z[self.duration_index[k][j]] / phase.intervals
            for i in range(phase.intervals):
                if i > 0 or j > 0:  # swing-foot height and gap at the interior nodes
                    terms.clearances.append(f.guard(node(k, j, i), body, seg, swing_foot)[:2])
                x_end = (phi(node(k, j, i), body, seg, tau) if flow is None
                         else flow(k, j, i, node(k, j, i), body, seg, tau, phase, self.structures[s]))
                if i + 1 < phase.intervals:
                    terms.equations.append(node(k, j, i + 1) - x_end)
                elif j + 1 < len(step.phases):
                    terms.equations.append(node(k, j + 1, 0) - x_end)
                    terms.equations.append(x_end[0] - bounds[phase.phase])
                else:
                    guard = f.guard(x_end, body, seg, swing_foot)
                    terms.equations.append(guard[0])
                    terms.gaps.append(guard[1])
                    x_plus = f.impact(x_end, body, seg, swing_foot)[0]
                    terms.equations.append(x_plus - node((k + 1) % len(self.plan), 0, 0))
                    terms.step_ends.append(x_end)
                    if last_phase < segs.size1() - 1:
                        terms.margins.append(bounds[last_phase] - x_end[0])
                    # Step period, inter-leg angle at the heel strike ending the step,
                    # step length (contact advance plus the gap between the feet).
                    first = segs[step.phases[0].phase, :].T
                    advance = f.contact(x_end, body, seg)[0] - f.contact(node(k, 0, 0), body, first)[0]
                    durations = [z[d] for d in self.duration_index[k]]
                    terms.descriptors.append(ca.vertcat(sum(durations), x_end[0] - x_end[1], advance + guard[1]))

    def _chained(self, z, p, feet) -> "ChainedDerivatives":
        """The equations written a second time with every interval map's end state a free
        symbol (`ChainedDerivatives`)."""
        n_w = 4 * sum(phase.intervals for step in self.plan for phase in step.phases)
        w = ca.MX.sym("w", n_w)
        calls = []

        def flow(k, j, i, x, body, seg, tau, phase, structure):
            calls.append(IntervalCall(self.node_index[k][j][i], self.duration_index[k][j], x, body, seg, tau,
                                      phase.kind, phase.intervals, phase.rk_steps, structure))
            return w[4 * len(calls) - 4:4 * len(calls)]

        terms = ShootingTerms()
        for k, step in enumerate(self.plan):
            self._add_step(terms, k, step, z, feet, p[:BODY_SIZE], flow)
        return ChainedDerivatives(z, p, w, ca.vertcat(*terms.equations), calls, self.n_z, self.contact)

    def _compile(self, z, p, feet, residual, terms: "ShootingTerms") -> None:
        """The CasADi functions of the system, from its symbols and terms."""
        self.residual = ca.Function("shooting", [z, p], [residual], ["z", "p"], ["G"])
        self._derivatives = self._chained(z, p, feet)
        self.residual_jacobian = self._derivatives.newton
        self.integration_error = self._derivatives.integration_error
        self.step_ends = ca.Function("step_ends", [z, p], [ca.horzcat(*terms.step_ends)], ["z", "p"], ["x_end"])
        self.gaps = ca.vertcat(*terms.gaps)
        # Admissibility of the phase plan (>= 0): see `structure_tests` in continuation.
        self.phase_margins = ca.vertcat(*terms.margins)
        # Swing-foot height above the slope and gap ahead of the stance contact at the
        # interior shooting nodes (rows); scuffing with the feet together is ignored
        # (assumption A1), a contact ahead of the stance foot is a premature heel strike.
        self.node_clearances = ca.horzcat(*terms.clearances)
        self.clearance_function = ca.Function("clearances", [z, p], [self.node_clearances])
        # Rows: step period, inter-leg angle, step length; one column per step.
        self.descriptor_expressions = ca.horzcat(*terms.descriptors)
        self.descriptors = ca.Function("descriptors", [z, p], [self.descriptor_expressions], ["z", "p"],
                                       ["D"])
        # The symbols and equations, for NLPs built on this system (the symmetry solve).
        self.z_symbol, self.p_symbol, self.equations = z, p, residual
        # The same functions evaluated on arrays, for the numeric loops.
        self._numeric = {"residual": NumericFunction(self.residual),
                         "residual_jacobian": NumericFunction(self.residual_jacobian),
                         "step_ends": NumericFunction(self.step_ends),
                         "clearances": NumericFunction(self.clearance_function),
                         "integration_error": NumericFunction(self.integration_error)}
        # The closure (impact of the last step onto the first node) is the last 4 rows.
        self.closure_rows = np.arange(self.n_z - 4, self.n_z)
        self.start_columns = np.arange(4)

    @functools.cached_property
    def continuation_terms(self) -> ca.Function:
        """(z, p, dp) -> (G, dG/dz, dG/dp dp): the residual, its Jacobian and its derivative
        along a direction dp of the parameters, for continuation (built when first used)."""
        return self._derivatives.continuation()

    @functools.cached_property
    def _continuation(self) -> NumericFunction:
        return NumericFunction(self.continuation_terms)

    @functools.cached_property
    def _ipopt(self):
        g = ca.vertcat(self.equations, self.gaps)
        nlp = {"x": self.z_symbol, "p": self.p_symbol, "f": 0, "g": g}
        # NaN trial points are rejected by Ipopt's line search; CasADi's warnings about
        # them would only flood the user's terminal.
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "show_eval_warnings": False, "calc_lam_p": False, "calc_lam_x": False,
                "ipopt.tol": 1e-12, "ipopt.constr_viol_tol": 1e-12,
                "ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": 200,
                "iteration_callback": self._stall_watch}
        return ca.nlpsol("gait", "ipopt", nlp, opts)

    @functools.cached_property
    def _stall_watch(self) -> IpoptWatch:
        return IpoptWatch("gait_watch", self.n_z, self.n_z + self.gaps.size1(), self.n_params, stall=True)

    def __getstate__(self):
        # The Ipopt solver and its Python callback do not pickle; they are built again
        # where they are first used.
        return {k: v for k, v in self.__dict__.items() if k not in ("_ipopt", "_stall_watch")}

    def lower_bounds(self) -> np.ndarray:
        lbz = np.full(self.n_z, -np.inf)
        for durations in self.duration_index:
            lbz[durations] = 0.0
        return lbz

    def evaluate(self, z, p) -> tuple[np.ndarray, np.ndarray]:
        """The residual G(z, p) and its Jacobian dG/dz, as arrays."""
        return self._numeric["residual_jacobian"](z, p)

    def residual_values(self, z, p) -> np.ndarray:
        """The residual G(z, p) as a 1-D array."""
        return self._numeric["residual"](z, p)[0]

    def continuation_values(self, z, p, dp) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """G, dG/dz and the derivative of G along the parameter direction dp, as arrays."""
        return self._continuation(z, p, dp)

    def step_end_states(self, z, p) -> np.ndarray:
        """The state before each heel strike: 4 rows, one column per step."""
        return self._numeric["step_ends"](z, p)[0].reshape(4, -1, order="F")

    def integration_error_value(self, z, p) -> float:
        """The largest error estimate of the interval maps at (z, p) (step doubling)."""
        return float(self._numeric["integration_error"](z, p)[0][0])

    def clearance_values(self, z, p) -> np.ndarray:
        """`node_clearances` at (z, p): swing-foot height and gap (rows) at the interior nodes."""
        return self._numeric["clearances"](z, p)[0].reshape(2, -1, order="F")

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
            if r < tol:   # the Jacobian at the root is kept: the multipliers need it too
                return SolverReport(z, True, "converged", r, iteration, "newton", jac)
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
                # A duration of an empty phase (zero-length segment) sits at its bound 0 to
                # rounding: a step past it by no more than rounding is clipped, not halved.
                trial = z + alpha * dz
                trial = np.where((trial < lbz) & (trial >= lbz - BOUND_ROUNDING), lbz, trial)
                if np.all(trial >= lbz):
                    g_trial = self.residual_values(trial, p)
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
        return SolverReport(z, ok, "converged" if ok else "maximum iterations reached", r, max_iter, "newton",
                            jac)

    def ipopt(self, z0, p, tol: float, min_gap: float) -> "SolverReport":
        """Ipopt on G = 0 with every heel strike at least `min_gap` (m) ahead of the stance
        contact (`min_heel_strike_gap`)."""
        n_eq = self.n_z
        n_gap = self.gaps.size1()
        lbg = np.concatenate([np.zeros(n_eq), np.full(n_gap, min_gap)])
        ubg = np.concatenate([np.zeros(n_eq), np.full(n_gap, np.inf)])
        solver, watch = self._ipopt, self._stall_watch
        watch.start(lbg, ubg, tol)
        sol = solver(x0=z0, p=p, lbx=self.lower_bounds(), ubx=np.inf, lbg=lbg, ubg=ubg)
        stats = solver.stats()
        z = np.array(sol["x"], dtype=float).ravel()
        r = float(np.max(np.abs(self.residual_values(z, p))))
        status = str(stats["return_status"])
        if watch.stalled_at is not None:
            status = f"stopped by gaitopt: {watch.stalled_at} (Ipopt's User_Requested_Stop)"
        return SolverReport(z, bool(stats["success"]) and r < tol, status, r, int(stats["iter_count"]), "ipopt")

    def monodromy(self, z, p, jacobian: np.ndarray | None = None) -> np.ndarray:
        """The exact Jacobian of the K-step return map at the first node (4 x 4), from the
        shooting Jacobian at (z, p) (`jacobian`, when the solver already evaluated it)."""
        jac = self.evaluate(z, p)[1] if jacobian is None else jacobian
        return return_map_jacobian(jac, self.closure_rows, self.start_columns)


def return_map_jacobian(jac: np.ndarray, closure_rows, start_columns) -> np.ndarray:
    """The return map's Jacobian at the first node from a square shooting Jacobian: every
    unknown but the first node's eliminated from the open equations (implicit function
    theorem), then the closure rows (the last step's impact minus the first node)."""
    rows, columns = np.arange(jac.shape[0]), np.arange(jac.shape[1])
    open_rows = np.setdiff1d(rows, closure_rows)
    rest = np.setdiff1d(columns, start_columns)
    dz_dy = -np.linalg.solve(jac[np.ix_(open_rows, rest)], jac[np.ix_(open_rows, start_columns)])
    close = jac[closure_rows]
    return close[:, start_columns] + np.eye(len(start_columns)) + close[:, rest] @ dz_dy


@dataclass
class SolverReport:
    z: np.ndarray
    success: bool
    status: str
    residual: float
    iterations: int
    method: str
    jacobian: np.ndarray | None = field(default=None, repr=False)
    """The shooting Jacobian at `z`, when the solver evaluated it there (Newton)."""


@functools.lru_cache(maxsize=64)
def shooting_system(structures, foot_sizes, plan, contact: ContactModel = ContactModel.ROLLING) -> ShootingSystem:
    """The (cached) shooting system of a gait structure: keyed by structure, plan and
    contact model only, every number (body, feet, leg lengths) is a parameter, so one
    system serves every walker of that structure (a population sweep builds it once per
    worker)."""
    return ShootingSystem(structures, foot_sizes, plan, contact)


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
