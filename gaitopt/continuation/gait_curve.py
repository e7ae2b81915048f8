"""The gait as a curve for the continuation core: the shooting system's residual
and Jacobian in (z, lambda), and the test functions evaluated at every point:
Floquet (fold, period doubling, Neimark-Sacker), the phase structure, and the
physical margins (lift-off, friction, swing-foot clearance)
(docs/theory/continuation.md)."""

from __future__ import annotations

import numpy as np

from gaitopt.continuation.parameters import ContinuationParameter
from gaitopt.hybrid.ground_contact import ground_contact
from gaitopt.model.problem import Problem
from gaitopt.periodic.gait import Gait, describe
from gaitopt.periodic.phase_changes import phase_margins
from gaitopt.periodic.settings import OrbitSettings
from gaitopt.periodic.shooting import ShootingSystem, SolverReport, parameter_vector


class GaitCurve:
    """G(z, lambda) = 0 of one shooting system; lambda scaled by `scale` in w."""

    def __init__(self, base: Problem, parameter: ContinuationParameter, system: ShootingSystem,
                 scale: float, settings: OrbitSettings):
        self.base, self.parameter, self.system = base, parameter, system
        self.scale, self.settings = scale, settings
        self.base_p = parameter_vector(base)
        self.n = system.n_z
        self._last_problem = None   # (value, problem): a point asks for its problem three times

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
        g, jac, g_lambda = self.system.continuation_values(w[:-1], p, dp)
        return g, np.column_stack([jac, g_lambda * self.scale])

    def problem(self, w) -> Problem:
        value = self.value(w)
        if self._last_problem is None or self._last_problem[0] != value:
            self._last_problem = (value, self.parameter.problem_at(self.base, value))
        return self._last_problem[1]

    def feasible(self, w) -> bool:
        """Any point of the smooth system is admitted, negative phase durations
        included: the structure tests see such points and locate where the
        duration reached zero (a phase vanishing)."""
        return bool(np.all(np.isfinite(w)))

    def gait(self, w, residual, jacobian=None) -> Gait:
        """The gait at w, described and verified (`jacobian`: `terms`' Jacobian at w, whose
        first columns are the shooting Jacobian the multipliers need)."""
        report = SolverReport(np.array(w[:-1]), True, "converged", residual, 0, "continuation",
                              None if jacobian is None else jacobian[:, :-1])
        return describe(self.problem(w), self.system, report, self.settings, 0.0)


def floquet_tests(gait: Gait) -> dict:
    """The test functions of the multipliers mu_i: fold prod(mu_i - 1), period doubling
    prod(mu_i + 1), Neimark-Sacker prod_{i<j}(mu_i mu_j - 1) (docs/theory/continuation.md)."""
    mu = np.asarray(gait.floquet_multipliers)
    pairs = [mu[i] * mu[j] - 1 for i in range(len(mu)) for j in range(i + 1, len(mu))]
    return {"fold": float(np.prod(mu - 1).real), "period_doubling": float(np.prod(mu + 1).real),
            "neimark_sacker": float(np.prod(pairs).real) if pairs else 1.0}


def structure_tests(curve: GaitCurve, w) -> dict:
    """Margins that vanish when a phase of a step vanishes or a new one appears
    (`periodic.phase_changes.phase_margins`)."""
    return phase_margins(curve.problem(w), curve.system, curve.z(w), curve.p(w))


def physical_tests(curve: GaitCurve, w) -> dict:
    """Least normal reaction, friction margin and swing-foot clearance over the period
    (`ground_contact`), as test functions."""
    system, z = curve.system, curve.z(w)
    steps = [(step.stance, [(phase.phase, z[system.node_index[k][j][0]:system.node_index[k][j][0] + 4],
                             z[system.duration_index[k][j]]) for j, phase in enumerate(step.phases)])
             for k, step in enumerate(system.plan)]
    return ground_contact(curve.problem(w), steps, curve.settings.simulation).tests()
