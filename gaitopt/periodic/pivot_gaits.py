"""Periodic gaits of the thesis' pivot model (`model = "pivots"`): a fixed point
of the step map found by Newton on simulated steps, its multipliers from a
finite-difference Jacobian (docs/theory/pivots.md)."""

from __future__ import annotations

import math
import time

import numpy as np

from gaitopt.hybrid.simulation import simulate
from gaitopt.model.problem import Problem
from gaitopt.model.shapes import SegmentKind
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.gait import Gait, cost_of_transport
from gaitopt.periodic.settings import OrbitSettings
from gaitopt.periodic.shooting import reduced_multipliers


def solve_pivot_gait(problem: Problem, period: int, settings: OrbitSettings, start) -> Gait:
    """The periodic gait of the pivot model: Newton's method on its simulated return map.

    With pivots fixed on the shapes (`pivots`), the pivot model is an autonomous
    hybrid system and its gaits are exact periodic orbits; but a step crosses
    thousands of pivots, so instead of multiple shooting over every pivot
    segment, the fixed point of the K-step return map P is found by Newton's
    method with a forward-difference Jacobian of P (each column one simulated
    period), started from the rolling model's gait (its e -> infinity limit for
    the rigid transition).  The map is only piecewise smooth: where the number of
    pivots crossed changes (heel strike comes just as the stance foot reaches its next
    pivot) it jumps by O(1/e), the pivot transition's impulse coming or not; a solve
    that stalls on such a jump is reported as not converged.
    Floquet multipliers come from a central-difference Jacobian at the solution.
    `start`: the rolling model's gait, or (post-impact state, stance leg index) to
    start Newton there instead.
    """
    # Long by design: Newton's method on the simulated return map with its stall tests, as one
    # algorithm (scipy.optimize.root has no forward-difference Newton with this stopping rule).
    started = time.perf_counter()
    base = dict(problem=problem, method="newton (simulated return map)", period=period)
    if isinstance(start, Gait):
        if not start.converged:
            return Gait(converged=False, status="no initial guess", residual=math.inf, iterations=0,
                        reason="the rolling model, whose gait starts the pivot solve, has no gait: "
                        + start.reason, **base)
        start = (start.state0, start.stance0)
    y, stance0 = np.array(start[0], dtype=float), int(start[1])
    sim = settings.simulation

    walked = {}   # the period simulated from the last state Newton tried: the gait's steps at the end

    def return_map(state):
        run = simulate(problem, state, period, stance=stance0, settings=sim)
        walked["run"] = run
        return run.final_state if len(run.steps) == period else None

    h = 1e-7
    tol = max(settings.tol, 1e-10)  # the simulated map is accurate to about 1e-11
    residual, iteration, status = math.inf, 0, "maximum iterations reached"
    jac, previous = None, math.inf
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
        # The last Jacobian is kept while a step with it shrinks the residual tenfold (near the
        # fixed point the map's Jacobian hardly changes, and each one costs four simulated
        # periods); else it is computed afresh where Newton is.
        if jac is None or residual > 0.1 * previous:
            jac = forward_jacobian(return_map, y, p_y, h)
            if jac is None:
                status = "the walker fell during the iteration"
                break
        previous = residual
        try:
            y = y - np.linalg.solve(jac - np.eye(4), r)
        except np.linalg.LinAlgError:
            status = "singular Jacobian"
            break
    base.update(status=status, residual=residual, iterations=iteration, stance0=stance0, state0=y)
    if status != "converged":
        return Gait(converged=False, reason=f"Newton on the return map did not converge ({status}; "
                    f"residual {residual:.2e})", solve_time=time.perf_counter() - started, **base)
    run = walked["run"]   # from y itself: the residual was tested on it
    jac = central_jacobian(return_map, y, run.final_state)
    if jac is None:
        return Gait(converged=False, reason="the walker falls from a state 1e-5 from the solved one: no "
                    "multipliers", solve_time=time.perf_counter() - started, **base)
    model = WalkerModel(problem)
    first_seg = _first_pivot_segment(problem, y, stance0, sim)
    flow = np.array(model.functions(stance0).ode[SegmentKind.PIVOT](y, model.body(stance0), first_seg),
                    dtype=float).ravel()
    multipliers = reduced_multipliers(jac, flow)
    return Gait(converged=True, reason="", steps=run.steps, floquet_multipliers=multipliers, monodromy=jac,
                verification_error=residual, cost_of_transport=cost_of_transport(problem, run.steps),
                solve_time=time.perf_counter() - started, **base)


KINK = 0.05
"""Largest relative disagreement of two differences of a column taken as smooth (no jump
or kink between them); at a smooth point they differ by about h times the map's second
derivative."""


def central_jacobian(return_map, y, p_y, steps=(1e-5, 1e-6, 1e-7)) -> np.ndarray | None:
    """The return map's Jacobian at its fixed point y (P(y) = p_y) by central differences,
    column by column (None if the walker falls from a perturbed state).

    The map is only piecewise smooth: where the number of pivots crossed changes it
    jumps (by O(1/e); docs/theory/pivots.md).  A column whose forward and backward
    differences disagree by more than KINK straddles such a jump or kink, and its central
    difference is neither side's derivative (a stable gait was once reported with
    spectral radius 1.47 this way); it is taken again with the next smaller step, which
    a jump at a random distance rarely reaches too.  If even the smallest step straddles
    one, the column is the one-sided difference of the side without it (the side whose
    differences of h and h/2 agree).  At 1e-7 the map's own accuracy (about 1e-11) still
    gives the derivatives to 1e-4.
    """
    jac = np.zeros((4, 4))
    for i in range(4):
        for h in steps:
            e = np.zeros(4)
            e[i] = h
            ahead, behind = return_map(y + e), return_map(y - e)
            if ahead is None or behind is None:
                return None
            jac[:, i] = (ahead - behind) / (2 * h)
            if _agree((ahead - p_y) / h, (p_y - behind) / h):
                break
        else:
            column = _one_sided(return_map, y, p_y, e, ahead, behind)
            if column is False:
                return None
            if column is not None:
                jac[:, i] = column
    return jac


def _agree(a: np.ndarray, b: np.ndarray) -> bool:
    """Two difference quotients of one column agree to KINK (relative, at least absolute)."""
    return float(np.max(np.abs(a - b))) <= KINK * max(1.0, float(np.max(np.abs(a))), float(np.max(np.abs(b))))


def _one_sided(return_map, y, p_y, e, ahead, behind):
    """The forward or backward difference of step |e| whose half step agrees with it (the
    side without the jump); None if neither does, False if the walker falls."""
    for sign, far in ((1, ahead), (-1, behind)):
        near = return_map(y + sign * e / 2)
        if near is None:
            return False
        h = float(np.max(np.abs(e)))
        if _agree(sign * (far - p_y) / h, sign * (near - p_y) / (h / 2)):
            return sign * (far - p_y) / h
    return None


def forward_jacobian(return_map, y, p_y, h: float) -> np.ndarray | None:
    """The return map's Jacobian at y by forward differences of step h (None if the walker
    falls from one of the perturbed states)."""
    jac = np.zeros((4, 4))
    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        p_e = return_map(y + e)
        if p_e is None:
            return None
        jac[:, i] = (p_e - p_y) / h
    return jac


def _first_pivot_segment(problem: Problem, state, stance: int, settings) -> np.ndarray:
    from gaitopt.hybrid.pivots import PivotStance

    walker = PivotStance(WalkerModel(problem), stance, settings)
    return walker.first_pivot(np.asarray(state, dtype=float))[0]
