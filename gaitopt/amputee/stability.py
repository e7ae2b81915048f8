"""Stability as smooth constraints: the exact monodromy matrix as a symbolic
expression, and the Jury criterion on its characteristic cubic, so that "all
multipliers within radius r" is four inequalities with no eigenvalues in the NLP
(docs/theory/symmetry.md)."""

from __future__ import annotations

import casadi as ca

from gaitopt.periodic.shooting import (
    ShootingSystem,
)


def monodromy_expression(system: ShootingSystem):
    """The monodromy matrix M(z, p) (symbolic), as `ShootingSystem.monodromy`."""
    z = system.z_symbol
    jac = ca.jacobian(system.equations, z)
    open_rows = [i for i in range(system.n_z) if i not in set(system.closure_rows)]
    rest = [i for i in range(system.n_z) if i not in set(system.start_columns)]
    start = list(system.start_columns)
    closure = list(system.closure_rows)
    dz_dy = -ca.solve(jac[open_rows, rest], jac[open_rows, start])
    return jac[closure, start] + ca.DM.eye(4) + ca.mtimes(jac[closure, rest], dz_dy)


def jury_margins(monodromy, radius):
    """Four expressions, all >= 0 exactly when the three nonzero eigenvalues of the
    monodromy lie in |lambda| <= radius (Jury's criterion for a cubic)."""
    m2 = ca.mtimes(monodromy, monodromy)
    t1, t2, t3 = ca.trace(monodromy), ca.trace(m2), ca.trace(ca.mtimes(m2, monodromy))
    c1 = t1
    c2 = (t1 ** 2 - t2) / 2
    c3 = (t1 ** 3 - 3 * t1 * t2 + 2 * t3) / 6
    # lambda^3 - c1 lambda^2 + c2 lambda - c3, scaled lambda = radius mu: mu^3 + a2 mu^2 + a1 mu + a0.
    a2, a1, a0 = -c1 / radius, c2 / radius ** 2, -c3 / radius ** 3
    return ca.vertcat(1 + a2 + a1 + a0, 1 - a2 + a1 - a0, 1 - a0 ** 2 - (a0 * a2 - a1),
                      1 - a0 ** 2 + (a0 * a2 - a1))
