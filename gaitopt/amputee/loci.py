"""Symmetry loci (thesis Fig 4.7): one-parameter families of symmetric strides,
by pseudo-arclength continuation of the square system [G; c] = 0 in (z, free
parameter) against the locus parameter (docs/theory/symmetry.md)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitopt.amputee.asymmetry import SymmetryTarget, asymmetry, symmetry_expression
from gaitopt.amputee.design import (
    DEFAULT_BOUNDS,
    design_parameters,
    design_value,
    full_key,
)
from gaitopt.amputee.symmetrize import SymmetryResult, SymmetrySettings, symmetrize
from gaitopt.continuation.branch import (
    Branch,
    BranchEnd,
    BranchPoint,
    ContinuationSettings,
    SpecialAction,
    SpecialKind,
)
from gaitopt.continuation.core import STOP
from gaitopt.continuation.gaits import Continuation
from gaitopt.model.problem import Problem
from gaitopt.periodic.gait import Gait, describe
from gaitopt.periodic.settings import NoGaitError, OrbitSettings
from gaitopt.periodic.shooting import (
    ShootingSystem,
    SolverReport,
    parameter_vector,
)


@functools.lru_cache(maxsize=128)
def _symmetry_terms(system: ShootingSystem, target: SymmetryTarget) -> ca.Function:
    """(c, dc/dz, dc/dp . dp1, dc/dp . dp2) of a symmetry on a shooting system."""
    c = symmetry_expression(system, target)
    z, p = system.z_symbol, system.p_symbol
    dp1, dp2 = ca.MX.sym("dp1", system.n_params), ca.MX.sym("dp2", system.n_params)
    return ca.Function("symmetry_terms", [z, p, dp1, dp2],
                       [c, ca.jacobian(c, z), ca.jtimes(c, p, dp1), ca.jtimes(c, p, dp2)])


class LocusCurve:
    """[G(z, p(u, a)); c(z, p(u, a))] = 0 in w = (z, u / u_scale, a / a_scale).

    u is the free prosthetic parameter solved for (e.g. the gain), a the locus
    parameter (e.g. the forefoot arc), the continuation parameter.
    """

    def __init__(self, base: Problem, system: ShootingSystem, target: SymmetryTarget, free, along,
                 free_scale: float, scale: float, orbit: OrbitSettings):
        self.base, self.system, self.target = base, system, target
        self.free, self.along = free, along
        self.free_scale, self.scale, self.settings = free_scale, scale, orbit
        self.base_p = parameter_vector(base)
        self.n = system.n_z + 1
        self._terms = _symmetry_terms(system, target)

    def value(self, w) -> float:
        return float(w[-1] * self.scale)

    def free_value(self, w) -> float:
        return float(w[-2] * self.free_scale)

    def parameters(self, w):
        p, dp_u = self.free.vector(self.base_p, self.free_value(w))
        p, dp_a = self.along.vector(p, self.value(w))
        return p, dp_u, dp_a

    def terms(self, w):
        z = w[:-2]
        p, dp_u, dp_a = self.parameters(w)
        g, jac, g_u = self.system.continuation_values(z, p, dp_u)
        _, _, g_a = self.system.continuation_values(z, p, dp_a)
        c, c_z, c_u, c_a = self._terms(z, p, dp_u, dp_a)
        top = np.column_stack([jac, g_u * self.free_scale, g_a * self.scale])
        bottom = np.concatenate([np.array(c_z, dtype=float).ravel(), [float(c_u) * self.free_scale,
                                                                        float(c_a) * self.scale]])
        return np.concatenate([g, [float(c)]]), np.vstack([top, bottom])

    def z(self, w) -> np.ndarray:
        return w[:-2]

    def p(self, w) -> np.ndarray:
        return self.parameters(w)[0]

    def with_system(self, system: ShootingSystem, z, w):
        curve = LocusCurve(self.base, system, self.target, self.free, self.along, self.free_scale, self.scale,
                           self.settings)
        return curve, np.concatenate([np.asarray(z, dtype=float), w[-2:]])

    def problem(self, w) -> Problem:
        overrides = self.free.overrides(self.base, self.free_value(w))
        overrides.update(self.along.overrides(self.base, self.value(w)))
        return self.base.with_values(overrides)

    def feasible(self, w) -> bool:
        return bool(np.all(np.isfinite(w)))

    def gait(self, w, residual, jacobian=None) -> Gait:
        """The gait at w (`jacobian`: `terms`' Jacobian at w; its block without the symmetry
        row and the two parameter columns is the shooting Jacobian)."""
        report = SolverReport(np.array(w[:-2]), True, "converged", residual, 0, "continuation",
                              None if jacobian is None else jacobian[:-1, :-2])
        return describe(self.problem(w), self.system, report, self.settings, 0.0)


@dataclass
class Locus:
    """A symmetry locus: (along, free) pairs with their gaits, and why it ends at each side."""

    target: SymmetryTarget
    free: str
    along: str
    branches: list[Branch]

    def rows(self) -> list[dict]:
        rows = []
        for side, branch in enumerate(self.branches):
            for point in branch.points:
                gait = point.gait
                asym = asymmetry(gait) if gait.converged else None
                rows.append({"target": self.target.value, "side": side, self.along: point.parameter,
                             self.free: float(design_value(gait.problem, self.free)),
                             "stable": gait.stable, "spectral_radius": gait.spectral_radius,
                             "interleg_difference": asym.interleg_difference if asym else math.nan,
                             "period_difference": asym.period_difference if asym else math.nan,
                             "length_difference": asym.length_difference if asym else math.nan,
                             "special": "; ".join(point.labels)})
        rows.sort(key=lambda r: r[self.along])
        return rows

    @property
    def ends(self) -> list[str]:
        return [b.special[-1].label if b.special else (b.end.value if b.end else "interrupted")
                for b in self.branches]


class LocusContinuation(Continuation):
    """Follows a locus with the gait machinery of `continuation.Continuation` (phase
    re-planning, re-meshing, Floquet and physical tests); stops where the free
    parameter reaches its bounds."""

    def __init__(self, base: Problem, along, start: Gait, target: float, lower: float, upper: float,
                 settings: ContinuationSettings, orbit: OrbitSettings, scale: float):
        super().__init__(base, along, start, target, settings, orbit)
        self.scale = scale
        self.lower, self.upper = lower, upper

    def evaluate(self, curve, w, residual, arclength, jacobian=None) -> BranchPoint:
        point = super().evaluate(curve, w, residual, arclength, jacobian)
        u = curve.free_value(w)
        point.tests["free_low"] = u - self.lower
        point.tests["free_high"] = self.upper - u
        return point

    def handle(self, branch, curve, name, w_event, point, state, t_new):
        if name.startswith("free_"):
            label = (f"the free parameter {curve.free.name} reaches its "
                     f"{'lower' if name == 'free_low' else 'upper'} bound")
            self._accept(branch, point)
            self._special(branch, SpecialKind.INVALID, point.parameter, label, SpecialAction.STOPS, point)
            branch.end, branch.end_reason = BranchEnd.STOPPED, label
            return STOP
        return super().handle(branch, curve, name, w_event, point, state, t_new)


def symmetry_locus(problem: Problem, target: SymmetryTarget, free: str = "legs.prosthetic.foot.gain",
                   along: str = "legs.prosthetic.foot.forefoot_arc", start: float | None = None,
                   stop: float = 0.30, both_ways: bool = True, bounds: tuple[float, float] | None = None,
                   settings: ContinuationSettings | None = None, orbit: OrbitSettings | None = None,
                   start_result: SymmetryResult | None = None) -> Locus:
    """The locus of symmetric gaits: `free` solved for as `along` varies (Fig 4.7).

    Starts from the one-parameter symmetry solve at `along` = `start` (the
    problem's value by default) and continues towards `stop` (and, with
    `both_ways`, back to the other end of the free parameter's bounds)."""
    from gaitopt.continuation.parameters import continuation_parameter

    orbit = orbit or OrbitSettings(period=2, attractor=None)
    settings = settings or ContinuationSettings(step=0.02, max_step=0.08, max_points=200, switch_branches=False)
    free_parameter = continuation_parameter(problem, str(full_key(problem, free)))
    along_parameter = continuation_parameter(problem, str(full_key(problem, along)))
    if start is not None:
        problem = problem.with_values(along_parameter.overrides(problem, start))
    a0 = along_parameter.value(problem)
    key = free.split(".")[-1]
    lower, upper = bounds or DEFAULT_BOUNDS.get(key, (-math.inf, math.inf))
    first = start_result or symmetrize(problem, target, (free,), SymmetrySettings(orbit=orbit),
                                       bounds={free: (lower, upper)})
    if not first.converged:
        raise NoGaitError(f"no {target.value}-symmetric gait at {along} = {a0:g} to start the locus from: "
                        f"{first.reason}")
    gait = first.gait
    u0 = first.parameters[design_parameters(problem, (free,))[0].name]
    scale = max(abs(stop - a0), 1e-3)
    free_scale = max(abs(u0), 1e-2)
    base = gait.problem
    curve = LocusCurve(base, gait.system, target, free_parameter, along_parameter, free_scale, scale, orbit)
    w0 = np.concatenate([gait.z, [u0 / free_scale, a0 / scale]])
    branches = []
    ends = [stop] + ([a0 - (stop - a0) * 10] if both_ways else [])
    for target_value in ends:
        runner = LocusContinuation(base, along_parameter, gait, target_value, lower, upper, settings, orbit, scale)
        branch = Branch(along, 2, name=f"{target.value}:{'up' if target_value > a0 else 'down'}")
        runner.follow(branch, curve, w0.copy(), np.sign(target_value - a0))
        branches.append(branch)
    return Locus(target, free, along, branches)
