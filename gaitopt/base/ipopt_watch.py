"""Ipopt's iteration callback: stopping a solve on Ctrl-C, and stopping a feasibility
solve whose constraint violation has stopped moving (docs/performance.md#ipopt-stalls).

The shooting equations are solved by Ipopt where Newton's method fails.  From a start
in the basin of an infeasible point Ipopt's violation either settles onto a plateau,
flat to every printed digit, or wanders without getting lower, until its iteration
limit: in the test suite 135 of 420 Ipopt solves ran their 200 iterations and took 60 %
of its Ipopt time (the search over the candidate starts of a walker with no gait ran 76
of them).  Of the 82 solves that converged none had been flat (changes below
`STALL_CHANGE`) for more than 9 iterations in a row, and none had gone more than 82
iterations without lowering its least violation by `PROGRESS` (one converged after 103
iterations, 82 of them without it).  A solve flat for `FLAT_ITERATIONS`
or without that progress for `PROGRESS_ITERATIONS` is stopped.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from gaitopt.base import interrupts

FLAT_ITERATIONS = 25
"""Iterations in a row of a flat constraint violation after which a solve is stopped."""
STALL_CHANGE = 1e-4
"""Relative change of the violation below which an iteration counts as flat."""
PROGRESS_ITERATIONS = 100
"""Iterations without `PROGRESS` after which a solve is stopped."""
PROGRESS = 0.9
"""The factor by which the least violation so far must fall to count as progress."""


class IpoptWatch(ca.Callback):
    """Ipopt's `iteration_callback` (CasADi nlpsol option): asks Ipopt to stop (its status
    is then User_Requested_Stop) when a Ctrl-C is pending, the caller's
    `interrupts.check` raising next; with `stall`, also once the largest violation of
    lbg <= g <= ubg has changed by less than `STALL_CHANGE` (relative) at each of
    `FLAT_ITERATIONS` iterations in a row, or its least value has not fallen by the factor
    `PROGRESS` in `PROGRESS_ITERATIONS`, above the `floor` of `start`, which arms it
    before each solve.  `stalled_at` then says how it stalled (else None)."""

    def __init__(self, name: str, n_x: int, n_g: int, n_p: int, stall: bool = False):
        ca.Callback.__init__(self)
        self._sizes = {"x": n_x, "lam_x": n_x, "g": n_g, "lam_g": n_g, "lam_p": n_p, "f": 1}
        self._g, self._stall = ca.nlpsol_out().index("g"), stall
        self.start(np.zeros(n_g), np.zeros(n_g), 0.0)
        self.construct(name, {})

    def start(self, lbg, ubg, floor: float) -> None:
        """Arm the stall test for a solve with these bounds; a violation below `floor` is
        never a stall (the solve is converging)."""
        self._lbg, self._ubg, self._floor = np.asarray(lbg, float), np.asarray(ubg, float), floor
        self._last, self._flat, self.stalled_at = None, 0, None
        self._least, self._since = np.inf, 0

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self._sizes[ca.nlpsol_out(i)], 1)

    def eval(self, arg):
        if interrupts.pending():
            return [1]
        if self._stall and self._stalled(np.asarray(arg[self._g], dtype=float).ravel()):
            return [1]
        return [0]

    def _stalled(self, g: np.ndarray) -> bool:
        violation = float(np.max(np.maximum(self._lbg - g, g - self._ubg), initial=0.0))
        flat = (self._last is not None and violation > self._floor
                and abs(violation - self._last) <= STALL_CHANGE * self._last)
        self._flat = self._flat + 1 if flat else 0
        self._last = violation
        if violation < PROGRESS * self._least:
            self._least, self._since = violation, 0
        else:
            self._least, self._since = min(self._least, violation), self._since + 1
        if self._flat >= FLAT_ITERATIONS:
            self.stalled_at = f"the constraint violation stayed at {violation:.3g} for {FLAT_ITERATIONS} iterations"
        elif self._since >= PROGRESS_ITERATIONS and self._least > self._floor:
            self.stalled_at = (f"the least constraint violation, {self._least:.3g}, fell by less than "
                               f"{1 - PROGRESS:.0%} in {PROGRESS_ITERATIONS} iterations")
        return self.stalled_at is not None
