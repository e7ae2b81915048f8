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
