"""The shooting intervals' fixed-step integrator: its observed order of convergence."""

import casadi as ca
import numpy as np

from gaitopt.hybrid.rk import ORDER, interval_map


def test_observed_order_is_eight():
    """Harmonic oscillator x'' = -k x, exact solution cos(sqrt(k) t): the error at
    t = 2 falls like h^8; the least-squares slope of log(error) against log(h)
    over h = 2/2 ... 2/16 is asserted within 0.5 of 8."""
    x, body, seg = ca.SX.sym("x", 2), ca.SX.sym("body", 1), ca.SX.sym("seg", 1)
    ode = ca.Function("oscillator", [x, body, seg], [ca.vertcat(x[1], -body[0] * x[0])])
    k, t = 2.0, 2.0
    exact = np.array([np.cos(np.sqrt(k) * t), -np.sqrt(k) * np.sin(np.sqrt(k) * t)])
    steps = np.array([2, 3, 4, 6, 8])
    errors = []
    for n in steps:
        phi = interval_map(ode, int(n))
        errors.append(np.max(np.abs(np.array(phi([1.0, 0.0], k, 0.0, t), dtype=float).ravel() - exact)))
    order = -np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert abs(order - ORDER) < 0.5, (order, errors)
    assert errors[-1] < 1e-9


def test_coefficients_are_scipys_dop853():
    """The vendored coefficients are, to the last bit, those of scipy's DOP853 solver
    (its private module, read here only to check ours)."""
    from scipy.integrate._ivp import dop853_coefficients as scipy_dop853

    from gaitopt.hybrid import rk

    stages = scipy_dop853.N_STAGES
    assert rk.STAGES == stages
    assert np.array_equal(rk.A, scipy_dop853.A[:stages, :stages])
    assert np.array_equal(rk.B, scipy_dop853.B[:stages]) and np.array_equal(rk.C, scipy_dop853.C[:stages])
    # Consistency of the tableau: row sums are the nodes, the weights sum to one.
    assert np.allclose(rk.A.sum(axis=1), rk.C, atol=1e-15) and abs(rk.B.sum() - 1) < 1e-15
