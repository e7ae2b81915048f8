"""The equilibrium of a keel under a load (thesis Section 5.3): one linear solve for the
small-deflection kinematics, Newton's method in load increments for the corotational ones
(`keel` has the frame, its energy and the kinematics)."""

from __future__ import annotations

import numpy as np

from gaitopt.prosthesis.keel import BeamKinematics, Keel, KeelFunctions, keel_functions


class KeelEquilibriumError(RuntimeError):
    """No equilibrium of the keel found under a load (corotational kinematics: Newton's
    method failed even with the load applied in small increments)."""


MIN_LOAD_INCREMENT = 1 / 1024
"""The smallest share of the load that one corotational increment may apply, when larger
increments fail to converge."""


def solve_static(keel: Keel, moduli, thickness, load, kinematics: BeamKinematics = BeamKinematics.LINEAR,
                 functions: KeelFunctions | None = None, load_steps: int = 1, tol: float = 1e-10,
                 max_iter: int = 50, min_increment: float = MIN_LOAD_INCREMENT) -> np.ndarray:
    """Equilibrium dU/du = load (free dofs): one linear solve, or Newton's method with
    `load_steps` increments for the corotational kinematics, each halved (down to
    `min_increment` of the load) where Newton does not converge from the last
    equilibrium in `max_iter` iterations.  Returns the full dof vector."""
    functions = functions or keel_functions(keel, kinematics)
    free = functions.free
    f_ext = np.asarray(load, dtype=float)[free]
    u = np.zeros(len(free))
    if kinematics is BeamKinematics.LINEAR:
        u = newton_equilibrium(functions, u, moduli, thickness, f_ext, tol, 1)
    else:
        done, increment = 0.0, 1 / load_steps
        while done < 1:
            increment = min(increment, 1 - done)
            found = newton_equilibrium(functions, u, moduli, thickness, f_ext * (done + increment), tol, max_iter)
            if found is not None:
                u, done = found, done + increment
            elif increment / 2 >= min_increment:
                increment /= 2
            else:
                raise KeelEquilibriumError(f"keel equilibrium: Newton did not converge beyond {done:.4g} of the "
                                           f"load, even in increments of {min_increment:g} of it (a keel that "
                                           "buckles or snaps through under it, or an element turned past half a "
                                           "turn, where the corotational chord angle ends?)")
    full = np.zeros(keel.dofs)
    full[free] = u
    return full


def newton_equilibrium(functions: KeelFunctions, u, moduli, thickness, target, tol: float, max_iter: int):
    """Newton's method on dU/du = target from `u`: the displacements, or None when it does
    not converge in `max_iter` iterations (one step: the linear kinematics' exact solve)."""
    u = np.array(u, dtype=float)
    scale = max(np.max(np.abs(target)), 1e-300)
    for _ in range(max_iter):
        residual = np.array(functions.gradient(u, moduli, thickness), dtype=float).ravel() - target
        if not np.all(np.isfinite(residual)):
            return None
        if np.max(np.abs(residual)) < tol * scale:
            return u
        k = np.array(functions.stiffness(u, moduli, thickness), dtype=float)
        try:
            update = np.linalg.solve(k, residual)
        except np.linalg.LinAlgError:
            return None
        u -= update
        # The internal forces of stiff parts (EA/L ~ 5e9 N/m) round to ~1e-8 N, above a
        # residual test of light loads: a Newton update of 1e-10 of the displacements
        # leaves them exact to rounding (quadratic convergence), so it is convergence too.
        if max_iter == 1 or np.max(np.abs(update)) <= 1e-10 * np.max(np.abs(u)):
            return u
    return None
