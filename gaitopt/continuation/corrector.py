"""Keller's pseudo-arclength predictor and corrector for any curve G(w) = 0 with
w = (z, scaled lambda): the unit tangent, oriented along the previous one, and Newton on G
with the arclength condition (docs/theory/continuation.md#predictor-and-corrector-keller-1977)."""

from __future__ import annotations

import numpy as np

from gaitopt.base import interrupts


class TangentError(ArithmeticError):
    """The curve has no tangent here: its Jacobian has non-finite entries or is
    singular together with the previous tangent (the branch ends in a failure)."""


def tangent(jac: np.ndarray, previous: np.ndarray | None) -> np.ndarray:
    """Unit tangent of the curve with Jacobian `jac` (n x (n + 1)), oriented along
    `previous`; TangentError when there is none (never a NaN tangent, whose predictor
    would make NaN a parameter value)."""
    n = jac.shape[0]
    if previous is None:
        previous = np.zeros(n + 1)
        previous[-1] = 1.0
    system = np.vstack([jac, previous])
    if not np.all(np.isfinite(system)):
        columns = sorted({int(c) for c in np.nonzero(~np.isfinite(system))[1]})
        where = "the parameter's column" if columns == [n] else f"columns {columns[:6]} of {n + 1}"
        raise TangentError(f"the Jacobian of the curve has non-finite entries ({where}): no tangent")
    rhs = np.zeros(n + 1)
    rhs[-1] = 1.0
    try:
        t = np.linalg.solve(system, rhs)
    except np.linalg.LinAlgError:
        raise TangentError("the Jacobian of the curve is singular: no tangent") from None
    norm = np.linalg.norm(t)
    if not (np.isfinite(norm) and norm > 0):
        raise TangentError("the Jacobian of the curve is singular: no tangent")
    t /= norm
    return t if np.dot(t, previous) >= 0 else -t


def parameter_tangent(curve, w, direction: float) -> np.ndarray:
    """The unit tangent of `curve` at w whose parameter component has the sign of
    `direction` (forwards when it is 0)."""
    _, jac = curve.terms(w)
    hint = np.zeros(curve.n + 1)
    hint[-1] = direction or 1.0
    return tangent(jac, hint)


def correct(curve, predicted: np.ndarray, direction: np.ndarray, tol: float,
            max_iterations: int) -> tuple[np.ndarray | None, int, float, np.ndarray | None]:
    """Newton on [G(w); direction . (w - predicted)] = 0; (w or None, iterations, residual,
    the Jacobian of G at w, which the tangent there needs)."""
    w = predicted.copy()
    for iteration in range(1, max_iterations + 1):
        interrupts.check()
        g, jac = curve.terms(w)
        residual = float(np.max(np.abs(g)))
        if not np.isfinite(residual):
            return None, iteration, residual, None
        h = np.concatenate([g, [np.dot(direction, w - predicted)]])
        try:
            dw = np.linalg.solve(np.vstack([jac, direction]), -h)
        except np.linalg.LinAlgError:
            return None, iteration, residual, None
        w = w + dw
        if not curve.feasible(w):
            return None, iteration, residual, None
        if np.max(np.abs(dw)) < tol * 10 or residual < tol:
            g, jac = curve.terms(w)
            residual = float(np.max(np.abs(g)))
            if residual < tol:
                return w, iteration, residual, jac
    return None, max_iterations, residual, None
