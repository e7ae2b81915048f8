"""Continuation of any curve F(z, lambda) = 0 given by plain functions: the core's
predictor-corrector without a walker (analytic cases in the tests, examples;
docs/theory/continuation.md)."""

from __future__ import annotations

import numpy as np

from gaitopt.continuation.branch import Branch, ContinuationSettings
from gaitopt.continuation.core import ArclengthContinuation, scaled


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


def continue_curve(curve, z0, lambda0: float, target: float,
                   settings: ContinuationSettings = ContinuationSettings()) -> Branch:
    """Continue a solution (z0, lambda0) of any `AlgebraicCurve`-like curve towards `target`."""
    runner = ArclengthContinuation(settings, curve.scale, target)
    branch = Branch("lambda", 1)
    w0 = np.concatenate([np.asarray(z0, dtype=float), [scaled(lambda0, curve.scale)]])
    runner.follow(branch, curve, w0, np.sign(target - lambda0))
    return branch
