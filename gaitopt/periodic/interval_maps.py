"""The shooting intervals' maps (fixed steps of the 8th-order Runge-Kutta formula, `rk`)
and the shooting residual's derivatives by the chain rule over them
(docs/theory/periodic-gaits.md#equations)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca

from gaitopt.base.evaluation import NumericFunction
from gaitopt.hybrid.rk import interval_map
from gaitopt.model.keys import ContactModel
from gaitopt.model.shapes import SegmentKind
from gaitopt.model.walker import step_functions


@functools.lru_cache(maxsize=None)
def cached_interval_map(structure: tuple, kind: SegmentKind, steps: int,
                        contact: ContactModel = ContactModel.ROLLING) -> ca.Function:
    """The (cached) interval map of a stance foot structure's segment kind."""
    functions = step_functions(structure, structure, contact)
    return interval_map(functions.ode[kind], steps, f"phi_{kind.value}_{steps}")


@functools.lru_cache(maxsize=None)
def interval_derivatives(structure: tuple, kind: SegmentKind, steps: int, contact: ContactModel,
                         along: bool) -> ca.Function:
    """(x, [body; seg], T) -> the interval map's end state and its exact Jacobians in x
    and T; with `along`, a fourth input d[body; seg] and output the end state's derivative
    along it (`ChainedDerivatives`)."""
    phi = cached_interval_map(structure, kind, steps, contact)
    x, duration = ca.SX.sym("x", 4), ca.SX.sym("T")
    n_body = phi.size1_in(1)
    params = ca.SX.sym("params", n_body + phi.size1_in(2))
    x_end = phi(x, params[:n_body], params[n_body:], duration)
    inputs, outputs = [x, params, duration], [x_end, ca.jacobian(x_end, x), ca.jacobian(x_end, duration)]
    if along:
        direction = ca.SX.sym("d_params", params.size1())
        inputs.append(direction)
        outputs.append(ca.jtimes(x_end, params, direction))
    return ca.Function(f"{phi.name()}_derivatives{'_along' if along else ''}", inputs, outputs)


@functools.lru_cache(maxsize=None)
def numeric_interval_map(structure: tuple, kind: SegmentKind, steps: int,
                         contact: ContactModel = ContactModel.ROLLING) -> NumericFunction:
    """`cached_interval_map` evaluated on arrays (`NumericFunction`)."""
    return NumericFunction(cached_interval_map(structure, kind, steps, contact))


@dataclass(frozen=True)
class IntervalCall:
    """One interval map of the shooting equations: where its node and its phase duration
    are among the unknowns, its arguments (MX expressions of z and p), and its phase's
    segment kind, interval count and Runge-Kutta steps per interval."""

    node: int
    duration: int
    x: ca.MX
    body: ca.MX
    seg: ca.MX
    tau: ca.MX
    kind: SegmentKind
    intervals: int
    rk_steps: int
    structure: tuple


class ChainedDerivatives:
    """The shooting residual's derivatives by the chain rule over its interval maps
    (docs/theory/periodic-gaits.md#equations).

    `g` is the residual G(z, w, p) with every interval map's end state a free symbol w:
    its derivatives are those of the impacts, guards and phase ends only, cheap to
    expand.  Each interval map is called with its own exact derivatives
    (`interval_derivatives`, built once per foot structure, segment kind and step count,
    whatever the plan), and dG/dz = G_z + G_w dw/dz, dG/dp dp = G_p dp + G_w (dw/dp dp).
    A system of a new plan so needs no expansion of its whole graph (0.1-0.3 s a
    function); the derivatives agree with CasADi's AD of the whole graph to rounding
    (tests/periodic/test_shooting.py).
    """

    def __init__(self, z, p, w, g, calls: list[IntervalCall], n_z: int, contact: ContactModel):
        self.z, self.p, self.w, self.g, self.calls, self.n_z, self.contact = z, p, w, g, calls, n_z, contact
        self.g_z, self.g_w = ca.jacobian(g, z), ca.jacobian(g, w)
        outer = ca.Function("shooting_outer", [z, w, p], [g, self.g_z, self.g_w]).expand()
        ends, w_z, _ = self._intervals(with_dp=False)
        g_value, g_z, g_w = outer(z, ends, p)
        self.newton = ca.Function("shooting_jacobian", [z, p], [g_value, g_z + ca.mtimes(g_w, w_z)],
                                  ["z", "p"], ["G", "J"])
        # For an 8th-order method |Phi_m - Phi_2m| 256 / 255 estimates the error of Phi_m.
        differences = [cached_interval_map(c.structure, c.kind, c.rk_steps, contact)(c.x, c.body, c.seg, c.tau)
                       - cached_interval_map(c.structure, c.kind, 2 * c.rk_steps, contact)(
                           c.x, c.body, c.seg, c.tau) for c in calls]
        self.integration_error = ca.Function("integration_error", [z, p],
                                             [ca.mmax(ca.fabs(ca.vertcat(*differences))) * 256 / 255])

    def continuation(self) -> ca.Function:
        """(z, p, dp) -> (G, dG/dz, dG/dp dp)."""
        dp = ca.MX.sym("dp", self.p.size1())
        outer = ca.Function("shooting_outer_dp", [self.z, self.w, self.p, dp],
                            [self.g, self.g_z, self.g_w, ca.jtimes(self.g, self.p, dp)]).expand()
        ends, w_z, w_dp = self._intervals(with_dp=True, dp=dp)
        g, g_z, g_w, g_p = outer(self.z, ends, self.p, dp)
        return ca.Function("shooting_continuation", [self.z, self.p, dp],
                           [g, g_z + ca.mtimes(g_w, w_z), g_p + ca.mtimes(g_w, w_dp)],
                           ["z", "p", "dp"], ["G", "J", "G_p_dp"])

    def _intervals(self, with_dp: bool, dp=None):
        """The interval maps' end states w, dw/dz and (with `with_dp`) dw/dp dp, as MX."""
        ends, blocks, along = [], [], []
        for c in self.calls:
            derivatives = interval_derivatives(c.structure, c.kind, c.rk_steps, self.contact, with_dp)
            params = ca.vertcat(c.body, c.seg)
            out = derivatives(c.x, params, c.tau, *([ca.jtimes(params, self.p, dp)] if with_dp else []))
            node_columns = ca.DM(ca.Sparsity.triplet(4, self.n_z, [0, 1, 2, 3], list(range(c.node, c.node + 4))), 1.0)
            duration_column = ca.DM(ca.Sparsity.triplet(1, self.n_z, [0], [c.duration]), 1.0 / c.intervals)
            ends.append(out[0])
            blocks.append(ca.mtimes(out[1], node_columns) + ca.mtimes(out[2], duration_column))
            along.extend(out[3:])
        return ca.vertcat(*ends), ca.vertcat(*blocks), (ca.vertcat(*along) if with_dp else None)
