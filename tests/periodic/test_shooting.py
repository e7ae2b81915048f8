"""The shooting system's derivatives by the chain rule over its interval maps
(`ChainedDerivatives` in `periodic/interval_maps.py`, issue 19) against CasADi's own AD of the whole graph.

The two differentiate the same function, so they must agree to rounding: the Jacobian
dG/dz (Newton, the multipliers) and the continuation terms (G, dG/dz, dG/dp dp), at the
solved gait and at perturbed unknowns and parameters, for every foot kind, a stride of
different legs and the A4-limit contact model.  Tolerances: 1e-13 relative to the
largest entry (sums of a few dozen products of 8th-order Runge-Kutta stages).
"""

import casadi as ca
import numpy as np
import pytest

from gaitopt.base.evaluation import NumericFunction
from gaitopt.model import problem as problems
from gaitopt.model import shipped
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.settings import OrbitSettings
from gaitopt.periodic.shooting import parameter_vector


def whole_graph_ad(system):
    """(z, p, dp) -> (G, dG/dz, dG/dp dp) by CasADi's AD of the system's MX equations."""
    z, p = system.z_symbol, system.p_symbol
    dp = ca.MX.sym("dp", p.size1())
    g = system.equations
    return NumericFunction(ca.Function("ad", [z, p, dp], [g, ca.jacobian(g, z), ca.jtimes(g, p, dp)]).expand())


def close(a, b):
    return np.max(np.abs(a - b)) <= 1e-13 * max(1.0, np.max(np.abs(b)))


@pytest.mark.parametrize("make", [
    lambda: problems.load(shipped.PROBLEMS / "goswami.toml"),
    lambda: problems.load(shipped.PROBLEMS / "rollover_gain08.toml"),
    lambda: problems.load(shipped.PROBLEMS / "amputee_mid.toml"),
    lambda: problems.load(shipped.PROBLEMS / "amputee_mid.toml", {"model": "a4_limit"}),
], ids=["point feet", "roll-over feet", "amputee stride", "amputee stride, A4 limit"])
def test_chained_derivatives_are_those_of_the_whole_graph(make):
    problem = make()
    gait = solve(problem, OrbitSettings(attractor=None, period=2 if not problem.identical_legs else None))
    assert gait.converged, gait.reason
    system, rng = gait.system, np.random.default_rng(19)
    reference = whole_graph_ad(system)
    p0 = parameter_vector(problem)
    for scale in (0.0, 1e-3, 1e-2):   # at the root and off it: the chain rule holds everywhere
        z = gait.z + scale * rng.normal(size=gait.z.size)
        p = p0 * (1 + scale * rng.normal(size=p0.size))
        dp = rng.normal(size=p0.size)
        g_ad, jac_ad, along_ad = reference(z, p, dp)
        g, jac = system.evaluate(z, p)
        assert close(g, g_ad) and close(jac, jac_ad)
        g_c, jac_c, along = system.continuation_values(z, p, dp)
        assert close(g_c, g_ad) and close(jac_c, jac_ad) and close(along, along_ad)
