"""Side-by-side timings (`gaitopt bench`): our method against the obvious alternative.

Each case is measured in this process after a warm-up run, as the best of
several repetitions, and reported with the ratio of the two.
"""

from __future__ import annotations

import time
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
            "build_s": _best(build, repeats)}


def bench_step(problem, repeats: int) -> dict:
    """One simulated step: CVODES with scanned events against scipy DOP853."""
    settings = SimulationSettings()
    state = default_state(problem, settings)
    ours = _best(lambda: simulate(problem, state, 1, settings=settings), repeats)
    theirs = _best(lambda: reference_step(problem, state, settings=settings), repeats)
    return {"name": f"one simulated step ({problem.name})", "gaitopt_s": ours,
            "scipy_dop853_s": theirs, "ratio": theirs / ours}


def run_benchmarks(quick: bool = False) -> list[dict]:
    repeats = 3 if quick else 10
    cases = []
    for name in ("goswami.toml", "rollover_gain08.toml"):
        problem = problems.load(PROBLEMS / name)
        cases.append(bench_model_build(problem, repeats))
        cases.append(bench_step(problem, repeats))
    return cases
