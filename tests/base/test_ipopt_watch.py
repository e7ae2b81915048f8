"""Ipopt's iteration callback (gaitopt.base.ipopt_watch): the stall tests on sequences
of constraint violations, and a real Ipopt solve stopped by it."""

import os
import signal

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitopt.base import interrupts
from gaitopt.base.ipopt_watch import (
    FLAT_ITERATIONS,
    PROGRESS,
    PROGRESS_ITERATIONS,
    STALL_CHANGE,
    IpoptWatch,
)


def stopped_after(violations, floor=1e-12):
    """The 1-based iteration at which the watch stops a solve whose equality constraint
    g = 0 has these violations (None if it never does)."""
    watch = IpoptWatch("watch", 1, 1, 0, stall=True)
    watch.start([0.0], [0.0], floor)
    for k, v in enumerate(violations, 1):
        if watch.eval([np.zeros(1), np.zeros(1), np.array([v]), np.zeros(1), np.zeros(1), np.zeros(0)])[0]:
            return k
    return None


def test_a_flat_violation_is_stopped_after_its_flat_iterations():
    # the first value has no predecessor; each later one is flat
    assert stopped_after([0.0281] * 200) == FLAT_ITERATIONS + 1
    assert stopped_after([0.0281 * (1 + 0.5 * STALL_CHANGE) ** k for k in range(200)]) == FLAT_ITERATIONS + 1


def test_a_violation_without_progress_is_stopped_after_its_progress_iterations():
    # alternating 5 and 6: never flat, never below 0.9 x the least (5)
    assert stopped_after([5.0, 6.0] * 200) == PROGRESS_ITERATIONS + 1


def test_below_the_floor_or_converging_is_never_stopped():
    assert stopped_after([1e-13] * 300) is None
    assert stopped_after([10 * 0.8**k for k in range(300)], floor=1e-300) is None


@settings(max_examples=50)
@given(st.lists(st.floats(1.01, 50.0), min_size=1, max_size=40), st.integers(1, PROGRESS_ITERATIONS - 1))
def test_progress_within_the_window_is_never_stopped(bumps, every):
    """A violation that wanders (never flat: each change beyond STALL_CHANGE) but falls
    below PROGRESS x its least value at least every `every` < PROGRESS_ITERATIONS
    iterations runs on."""
    violations, least = [], 1.0
    for bump in bumps:
        wander = [least * (bump + 0.01 * (k % 2)) for k in range(every - 1)]
        least *= PROGRESS * 0.99
        violations += wander + [least]
    assert stopped_after(violations, floor=0.0) is None


# The drawn walker of tests/test_properties.py on a 43 deg slope, which has no gait: from
# the walk's first step Newton fails (residual 1.25) and Ipopt's violation stays at 0.233
# (it ran its 200 iterations there before the watch).
STEEP = {"slope_deg": 43.41330546560539, "gravity": 2.575213403906137, "hip_mass": 90.87796187477863,
         "leg": {"mass": 17.12320268307321, "length": 0.9911778186579734, "com_from_ankle": 0.9344441838910957,
                 "foot": {"kind": "rollover", "hindfoot_gain": 1.5, "forefoot_gain": 1.933674647746552,
                          "hindfoot_length": 0.17868315627260967, "forefoot_length": 0.0,
                          "midfoot_length": 0.04208465926228839, "midfoot_gain": 3.0, "midfoot_centre": 0.0,
                          "midfoot_vertex_offset": 0.0}}}


def test_a_shooting_solve_on_a_plateau_is_stopped_and_says_why():
    from gaitopt.model.problem import from_dict
    from gaitopt.periodic.orbit import solve_from_steps, start_walk
    from gaitopt.periodic.settings import OrbitSettings

    problem, settings = from_dict(STEEP, source="<steep>"), OrbitSettings()
    walk = start_walk(problem, settings)
    walk.extend(1)
    gait = solve_from_steps(problem, walk.steps, settings)
    assert not gait.converged and gait.method == "ipopt"
    assert FLAT_ITERATIONS < gait.iterations < 200 and gait.residual > 0.1
    assert gait.status.startswith("stopped by gaitopt: the constraint violation stayed at 0.233 for 25 iterations")
    assert gait.status in gait.reason


def test_ipopt_is_stopped_at_once_on_a_pending_ctrl_c():
    """A real Ipopt solve (x^2 + 1 = 0, no solution): under `deferred` a Ctrl-C only sets
    the flag, and the watch stops Ipopt at its first iteration (User_Requested_Stop)."""
    x = ca.MX.sym("x")
    watch = IpoptWatch("watch", 1, 1, 0, stall=True)
    solver = ca.nlpsol("s", "ipopt", {"x": x, "f": 0, "g": x**2 + 1},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "iteration_callback": watch,
                        "ipopt.hessian_approximation": "limited-memory"})
    watch.start([0.0], [0.0], 1e-12)
    solver(x0=3.0, lbg=0, ubg=0)
    assert solver.stats()["return_status"] == "Infeasible_Problem_Detected" and solver.stats()["iter_count"] > 1
    with pytest.raises(interrupts.LateInterrupt), interrupts.deferred():
        os.kill(os.getpid(), signal.SIGINT)   # under `deferred`: only the flag is set
        assert interrupts.pending()
        watch.start([0.0], [0.0], 1e-12)
        solver(x0=3.0, lbg=0, ubg=0)
        assert solver.stats()["return_status"] == "User_Requested_Stop" and solver.stats()["iter_count"] == 0
        assert watch.stalled_at is None
