"""Fixed-step explicit Runge-Kutta of order 8 as CasADi functions (shooting intervals)
(docs/theory/periodic-gaits.md).

The multiple-shooting equations of `orbit` integrate each interval with a fixed
number of steps of the 12-stage, 8th-order Dormand-Prince method (the
propagating formula of DOP853, Hairer, Norsett and Wanner, "Solving Ordinary
Differential Equations I", 1993; the coefficients in `dop853`).  A fixed step keeps the
interval map a smooth function of its start state, duration and parameters, so
CasADi differentiates it exactly: the sensitivities used by Newton's method,
Ipopt and the Floquet multipliers are the exact derivatives of the discrete
map, which approximates the flow to O(h^8).

Time is scaled: an interval of duration T is integrated as dx/ds = T f(x) over
s in [0, 1], so T is an ordinary input and changing it needs no rebuild.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from gaitopt.hybrid import dop853

STAGES = dop853.STAGES
A = np.zeros((STAGES, STAGES))
A[tuple(np.array(list(dop853.A)).T)] = list(dop853.A.values())
B = np.array(dop853.B)
C = np.array(dop853.C)
ORDER = 8


def rk_step(rhs, x, h):
    """One step of size h of dx/dt = rhs(x) (8th-order Dormand-Prince)."""
    stages = []
    for i in range(STAGES):
        xi = x
        for j in range(i):
            if A[i, j] != 0:
                xi = xi + (h * A[i, j]) * stages[j]
        stages.append(rhs(xi))
    increment = 0
    for i in range(STAGES):
        if B[i] != 0:
            increment = increment + B[i] * stages[i]
    return x + h * increment


def interval_map(ode: ca.Function, steps: int, name: str = "interval") -> ca.Function:
    """Phi(x, body, seg, T): the state T seconds after x, by `steps` fixed steps.

    `ode` is a function (x, body, seg) -> dx/dt.  Returns an SX function, so
    its derivatives are evaluated as compiled expression graphs.
    """
    n = ode.size1_in(0)
    x = ca.SX.sym("x", n)
    body = ca.SX.sym("body", ode.size1_in(1))
    seg = ca.SX.sym("seg", ode.size1_in(2))
    duration = ca.SX.sym("T")
    h = duration / steps
    y = x
    for _ in range(steps):
        y = rk_step(lambda z: ode(z, body, seg), y, h)
    return ca.Function(name, [x, body, seg, duration], [y], ["x", "body", "seg", "T"], ["xf"])
