"""Side-by-side timings (`gaitopt bench`): our method against the obvious alternative.

Each case is measured in this process after a warm-up run, as the best of
several repetitions, and reported with the ratio of the two.
"""

from __future__ import annotations

import time

import numpy as np
from pathlib import Path

from . import problem as problems
from .simulate import SimulationSettings, _integrators, default_state, reference_step, simulate
from .walker import step_functions

PROBLEMS = Path(__file__).resolve().parent.parent / "problems"


def _best(fn, repeats: int) -> float:
    fn()  # warm-up
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best


def bench_model_build(problem, repeats: int) -> dict:
    structure = problem.legs[0].foot.structure

    def build():
        # Symbolic derivation, function creation and the CVODES integrators.
        step_functions.cache_clear()
        _integrators.__wrapped__((structure, structure), SimulationSettings())

    return {"name": f"model construction ({problem.legs[0].foot.kind.value} feet)",
            "seconds": _best(build, repeats)}


def bench_step(problem, repeats: int) -> dict:
    """One simulated step: CVODES with scanned events against scipy DOP853."""
    settings = SimulationSettings()
    state = default_state(problem, settings)
    ours = _best(lambda: simulate(problem, state, 1, settings=settings), repeats)
    theirs = _best(lambda: reference_step(problem, state, settings=settings), repeats)
    return {"name": f"one simulated step ({problem.name}): CVODES with scanned events "
                    "against scipy DOP853", "direct_s": ours, "baseline_s": theirs, "ratio": theirs / ours}


def bench_direct_solve(problem, repeats: int) -> dict:
    """The warm direct solve against simulating until the step-to-step change is below 1e-9."""
    from .orbit import OrbitSettings, solve

    settings = OrbitSettings()
    start = default_state(problem, settings.simulation)
    gait = solve(problem, settings)
    direct = _best(lambda: solve(problem, settings), repeats)
    run = simulate(problem, start, 5000, settings=settings.simulation, until_change=1e-9)
    baseline = _best(lambda: simulate(problem, start, 5000, settings=settings.simulation,
                                      until_change=1e-9), max(1, repeats // 3))
    return {"name": f"periodic gait ({problem.name}, {problem.slope_deg:g} deg)",
            "direct_s": direct, "baseline_s": baseline, "ratio": baseline / direct,
            "baseline_steps": len(run.steps),
            "same_gait_to": float(np.max(np.abs(run.final_state - gait.state0))),
            "converged": gait.converged}


def run_benchmarks(quick: bool = False) -> dict:
    """{"cases": comparisons (name, direct_s, baseline_s, ratio, ...), "timings": plain timings}."""
    repeats = 3 if quick else 10
    cases, timings = [], []
    goswami = problems.load(PROBLEMS / "goswami.toml")
    rollover = problems.load(PROBLEMS / "rollover_gain08.toml")
    for problem in (goswami, rollover):
        timings.append(bench_model_build(problem, repeats))
        cases.append(bench_step(problem, repeats))
    for problem in (goswami, rollover, goswami.with_values({"slope_deg": 4.2})):
        cases.append(bench_direct_solve(problem, repeats))
    cases.append(bench_pivot_model(rollover, repeats))
    cases.append(bench_continuation(goswami, 1 if quick else 3))
    return {"cases": cases, "timings": timings}


def bench_continuation(problem, repeats: int, low: float = 3.0, high: float = 4.35, points: int = 200) -> dict:
    """A 200-point continuation in slope with multipliers against a brute-force sweep.

    The sweep walks from the previous value's settled state until the step-to-step
    change is below 1e-9 at each of the 200 slopes; it gives neither unstable
    branches nor located bifurcations.  Up to 4.35 deg, just short of the period
    doubling at 4.39 deg, where the sweep's settling time grows without bound.
    """
    from .continuation import PALC, continuation_parameter, continue_gait

    step = (high - low) / (points - 1) / (high - low)
    settings = PALC(step=step, max_step=step, min_step=step / 64, switch_branches=False, max_points=points)

    def run_continuation():
        return continue_gait(problem, "slope_deg", low, high, settings)

    branch = run_continuation()
    direct = _best(run_continuation, repeats)
    parameter = continuation_parameter(problem, "slope_deg")

    values = [point.parameter for point in branch.points]  # the same slopes as the branch

    def sweep():
        state = None
        for value in values:
            run = simulate(parameter.problem_at(problem, float(value)), state, 5000, until_change=1e-9)
            state = run.final_state
        return state

    baseline = _best(sweep, 1)
    return {"name": f"continuation in slope, {len(branch.points)} points with multipliers, against a "
                    f"brute-force sweep over the same slopes ({problem.name}, {values[0]:g}-{values[-1]:g} deg)",
            "direct_s": direct, "baseline_s": baseline, "ratio": baseline / direct,
            "points": len(branch.points)}


def bench_pivot_model(problem, repeats: int, pivots: int = 3000) -> dict:
    """The thesis' route (e = 3000 pivots, simulated until it settles) against the
    rolling model's direct solve."""
    from .orbit import OrbitSettings, solve

    pivot_problem = problem.with_values({"model": "pivots", "pivots": pivots})
    settings = OrbitSettings()
    start = default_state(problem, settings.simulation)
    gait = solve(problem, settings)
    direct = _best(lambda: solve(problem, settings), repeats)
    run = simulate(pivot_problem, start, 5000, until_change=1e-9)
    baseline = _best(lambda: simulate(pivot_problem, start, 5000, until_change=1e-9), 1)
    return {"name": f"pivot model e = {pivots}, settled by simulation, against the rolling model's "
                    f"direct solve ({problem.name})",
            "direct_s": direct, "baseline_s": baseline, "ratio": baseline / direct,
            "baseline_steps": len(run.steps),
            "step_period_difference_s": run.steps[-1].step_period - gait.steps[0].step_period}
