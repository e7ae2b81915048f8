"""The NLP of `symmetrize` on one shooting system: unknowns, constraints, objectives
(docs/theory/symmetry.md); built once per problem, design and start structure.

`settings` is a `SymmetrySettings` (gaitopt.amputee.symmetrize): its tolerance,
iteration limit, objective, stability margin and orbit settings.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from gaitopt.amputee.asymmetry import (
    Objective,
    SymmetryTarget,
    speed_expression,
    symmetry_expression,
)
from gaitopt.amputee.design import parameter_expression
from gaitopt.amputee.stability import jury_margins, monodromy_expression
from gaitopt.hybrid.events import min_heel_strike_gap
from gaitopt.model.problem import Problem
from gaitopt.periodic.shooting import ShootingSystem


class SymmetryNLP:
    """The NLP of `symmetrize` on one shooting system (built once, solved from any start)."""

    def __init__(self, problem: Problem, system: ShootingSystem, design, target: SymmetryTarget,
                 settings, least_squares: bool, both: bool, ahead: tuple[int, ...]):
        # Long by design: one NLP (unknowns, constraints, objective) built in the order of the module
        # docstring; its parts share the symbols.
        self.system, self.design = system, design
        n_v = len(design)
        z = system.z_symbol
        v_scaled = ca.MX.sym("v", n_v)
        scales = np.array([d.scale for d in design])
        v = v_scaled * scales
        p = parameter_expression(problem, design, v)

        def of_v(expression):  # a system expression with p = p(v)
            return ca.substitute([expression], [system.p_symbol], [p])[0]

        equations = of_v(system.equations)
        # Admissibility: heel strikes ahead, the planned phases, and the swing foot above
        # the slope at the nodes where it is ahead of the stance foot in the start gait.
        min_gap = min_heel_strike_gap(problem, settings.orbit.simulation)
        ahead = list(ahead)
        heights = system.node_clearances[0, ahead].T if ahead else ca.MX(0, 1)
        gaps = of_v(ca.vertcat(system.gaps, system.phase_margins, heights))
        asym = of_v(symmetry_expression(system, target))
        other = of_v(symmetry_expression(system, target.other))
        nominal = np.array([d.nominal for d in design]) / scales
        x = [z, v_scaled]
        g = [equations, gaps]
        n_gaps = system.gaps.size1()
        n_margins = system.phase_margins.size1() + len(ahead)
        lbg = [np.zeros(system.n_z), np.concatenate([np.full(n_gaps, min_gap), np.zeros(n_margins)])]
        ubg = [np.zeros(system.n_z), np.full(n_gaps + n_margins, np.inf)]
        margin_var = None
        objective = settings.objective
        if least_squares:
            f = 1e2 * asym ** 2
        else:
            g.append(asym)
            lbg.append([0.0])
            ubg.append([0.0])
            if both:
                g.append(other)
                lbg.append([0.0])
                ubg.append([0.0])
            if objective is Objective.NOMINAL:
                f = ca.sumsqr(v_scaled - nominal)
            elif objective is Objective.SPEED:
                f = -of_v(speed_expression(system))
            elif objective is Objective.OTHER:
                f = 1e2 * other ** 2
            else:
                margin_var = ca.MX.sym("margin")
                x.append(margin_var)
                f = -margin_var
        if margin_var is not None or settings.stability_margin is not None:
            monodromy = of_v(monodromy_expression(system))
            radius = 1 - (margin_var if margin_var is not None else settings.stability_margin)
            g.append(jury_margins(monodromy, radius))
            lbg.append(np.zeros(4))
            ubg.append(np.full(4, np.inf))
        self.has_margin = margin_var is not None
        lb_v = np.array([d.lower for d in design]) / scales
        ub_v = np.array([d.upper for d in design]) / scales
        self.lbx = np.concatenate([system.lower_bounds(), lb_v] + ([[-1.0]] if self.has_margin else []))
        self.ubx = np.concatenate([np.full(system.n_z, np.inf), ub_v] + ([[0.999]] if self.has_margin else []))
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)
        self.scales = scales
        nlp = {"x": ca.vertcat(*x), "f": f, "g": ca.vertcat(*g)}
        # NaN trial points in Ipopt's line search are rejected and backtracked; CasADi's
        # warning about them is noise in a sweep's log.
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "show_eval_warnings": False, "calc_lam_p": False, "calc_lam_x": False,
                "ipopt.tol": settings.tol * 1e-1, "ipopt.constr_viol_tol": settings.tol * 1e-2,
                "ipopt.max_iter": settings.max_iter, "ipopt.hessian_approximation": "limited-memory"}
        self.solver = ca.nlpsol("symmetry", "ipopt", nlp, opts)
        self.asym = ca.Function("asym", [z, v_scaled], [asym])

    def solve(self, z0, v0, margin0: float = 0.0):
        x0 = np.concatenate([z0, np.asarray(v0) / self.scales] + ([[margin0]] if self.has_margin else []))
        sol = self.solver(x0=x0, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        stats = self.solver.stats()
        x = np.array(sol["x"], dtype=float).ravel()
        n_z = self.system.n_z
        z, v = x[:n_z], x[n_z:n_z + len(self.design)] * self.scales
        return z, v, stats


def nodes_ahead(problem: Problem, system: ShootingSystem, design, settings, z0,
                v0) -> tuple[int, ...]:
    """The interior shooting nodes where the swing foot is ahead of the stance foot in the
    start (z0, v0): the nodes where the NLP keeps it above the slope."""
    p0 = np.array(ca.DM(parameter_expression(problem, design, list(v0))), dtype=float).ravel()
    clear = system.clearance_values(z0, p0)
    min_gap = min_heel_strike_gap(problem, settings.orbit.simulation)
    return tuple(i for i in range(clear.shape[1]) if clear[1, i] > 2 * min_gap)


@functools.lru_cache(maxsize=16)
def symmetry_nlp(problem: Problem, system: ShootingSystem, design, target: SymmetryTarget,
                 settings, least_squares: bool, both: bool,
                 ahead: tuple[int, ...]) -> SymmetryNLP:
    """The (cached) symmetry NLP: building it (its derivatives, Ipopt's structures) costs
    more than solving it from a near start, and a warm `symmetrize` meets the same one."""
    return SymmetryNLP(problem, system, design, target, settings, least_squares, both, ahead)
