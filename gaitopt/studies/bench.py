"""Side-by-side timings (`gaitopt bench`): our method against the obvious alternative
(docs/verification.md).

Each case is measured in this process after a warm-up run, as the best of
several repetitions, and reported with the ratio of the two.
"""

from __future__ import annotations

import time

import numpy as np

from gaitopt.hybrid.integrator import integrators
from gaitopt.hybrid.reference import reference_step
from gaitopt.hybrid.simulation import default_state, simulate
from gaitopt.hybrid.steps import SimulationSettings, settled
from gaitopt.model import problem as problems
from gaitopt.model import shipped
from gaitopt.model.keys import ContactModel
from gaitopt.model.walker import compiled_step_functions

PROBLEMS = shipped.PROBLEMS


def _timed(fn, repeats: int) -> tuple[float, object]:
    """(best wall time of `repeats` calls of fn, after a warm-up call; the warm-up's result)."""
    result = fn()  # warm-up
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best, result


def _best(fn, repeats: int) -> float:
    return _timed(fn, repeats)[0]


def bench_model_build(problem, repeats: int) -> dict:
    structure = problem.legs[0].foot.structure

    def build():
        # Symbolic derivation, function creation and the CVODES integrators.
        compiled_step_functions.cache_clear()
        integrators.__wrapped__((structure, structure, ContactModel.ROLLING), SimulationSettings())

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
    from gaitopt.periodic.orbit import solve
    from gaitopt.periodic.settings import OrbitSettings

    settings = OrbitSettings()
    start = default_state(problem, settings.simulation)
    direct, gait = _timed(lambda: solve(problem, settings), repeats)
    baseline, run = _timed(lambda: simulate(problem, start, 5000, settings=settings.simulation,
                                            until_change=1e-9), max(1, repeats // 3))
    return {"name": f"periodic gait ({problem.name}, {problem.slope_deg:g} deg)",
            "direct_s": direct, "baseline_s": baseline, "ratio": baseline / direct,
            "baseline_steps": len(run.steps),
            "same_gait_to": float(np.max(np.abs(run.final_state - gait.state0))),
            "converged": gait.converged}


def bench_textbook_route(problem, repeats: int) -> dict:
    """gaitopt's whole warm solve (guess, Newton, multipliers, verification) against the
    route a Python user writes from a textbook (`textbook_compass`: scipy DOP853 with a
    heel-strike event, fsolve on the section, central-difference multipliers)."""
    from gaitopt.periodic.orbit import solve
    from gaitopt.periodic.settings import OrbitSettings
    from gaitopt.studies.textbook_compass import Compass, solve_textbook

    settings = OrbitSettings()
    direct, gait = _timed(lambda: solve(problem, settings), repeats)
    compass = Compass.of(problem)
    baseline, textbook = _timed(lambda: solve_textbook(compass), max(1, repeats // 3))
    ours = np.sort_complex(gait.floquet_multipliers)
    theirs = np.sort_complex(textbook.multipliers)
    return {"name": f"periodic gait ({problem.name}, {problem.slope_deg:g} deg): gaitopt's whole solve against "
                    "the textbook route (scipy DOP853 + fsolve + finite-difference multipliers)",
            "direct_s": direct, "baseline_s": baseline, "ratio": baseline / direct,
            "same_gait_to": float(np.max(np.abs(textbook.state0 - gait.state0))),
            "same_multipliers_to": float(np.max(np.abs(ours - theirs))) if len(ours) == len(theirs) else None,
            "converged": gait.converged}


def bench_cold_solve(problem_file, repeats: int) -> dict:
    """A cold `gaitopt solve PROBLEM`, a new process (imports, model derivation, shooting
    system, default start, solve, verification), wall time, best of `repeats`: with the
    default start an earlier process left in the per-user cache, against a first process
    with an empty cache (docs/performance.md#start-cache)."""
    import os
    import subprocess
    import sys
    import tempfile

    command = [sys.executable, "-m", "gaitopt", "solve", str(problem_file)]

    def run(cache: str):
        subprocess.run(command, check=True, capture_output=True, env={**os.environ, "GAITOPT_CACHE_DIR": cache})

    with tempfile.TemporaryDirectory() as kept:
        run(kept)   # the earlier process that leaves the start
        cached = _best(lambda: run(kept), repeats)

        def first():
            with tempfile.TemporaryDirectory() as empty:
                run(empty)
        empty = _best(first, repeats)
    return {"name": f"cold `gaitopt solve {problem_file.stem}` (a new process, wall): start from an "
                    "earlier process, against a first process (empty cache)",
            "direct_s": cached, "baseline_s": empty, "ratio": empty / cached}


def run_benchmarks(quick: bool = False) -> dict:
    """{"cases": comparisons (name, direct_s, baseline_s, ratio, ...), "timings": plain timings}."""
    repeats = 3 if quick else 10
    cases, timings = [], []
    goswami = problems.load(PROBLEMS / "goswami.toml")
    rollover = problems.load(PROBLEMS / "rollover_gain08.toml")
    for problem in (goswami, rollover):
        timings.append(bench_model_build(problem, repeats))
        cases.append(bench_step(problem, repeats))
    for name in ("goswami", "rollover_gain08"):
        cases.append(bench_cold_solve(PROBLEMS / f"{name}.toml", 1 if quick else 3))
    for problem in (goswami, rollover, goswami.with_values({"slope_deg": 4.2})):
        cases.append(bench_direct_solve(problem, repeats))
    cases.append(bench_textbook_route(goswami, repeats))
    cases.append(bench_pivot_model(rollover, repeats))
    cases.append(bench_pivot_native(rollover, repeats))
    # --quick: a smoke run of every case, the continuation on 40 points (the README's
    # table is the full run).
    cases.append(bench_continuation(goswami, 1, points=40) if quick else bench_continuation(goswami, 3))
    cases.append(bench_symmetry(1 if quick else 3, tol=1e-3 if quick else 1e-6, top=1.1 if quick else 1.5))
    cases.append(bench_locus(1, stop=0.18, both_ways=False) if quick else bench_locus(3))
    return {"cases": cases, "timings": timings}


def bench_continuation(problem, repeats: int, low: float = 3.0, high: float = 4.35, points: int = 200) -> dict:
    """A 200-point continuation in slope with multipliers against a brute-force sweep.

    The sweep walks from the previous value's settled state until the step-to-step
    change is below 1e-9 at each of the 200 slopes; it gives neither unstable
    branches nor located bifurcations.  Up to 4.35 deg, just short of the period
    doubling at 4.39 deg, where the sweep's settling time grows without bound.
    """
    from gaitopt.continuation.branch import ContinuationSettings
    from gaitopt.continuation.gaits import continue_gait
    from gaitopt.continuation.parameters import continuation_parameter

    step = (high - low) / (points - 1) / (high - low)
    settings = ContinuationSettings(step=step, max_step=step, min_step=step / 64, switch_branches=False, max_points=points)

    def run_continuation():
        return continue_gait(problem, "slope_deg", low, high, settings)

    direct, branch = _timed(run_continuation, repeats)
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
    from gaitopt.periodic.orbit import solve
    from gaitopt.periodic.settings import OrbitSettings

    pivot_problem = problem.with_values({"model": "pivots", "pivots": pivots})
    settings = OrbitSettings()
    start = default_state(problem, settings.simulation)
    direct, gait = _timed(lambda: solve(problem, settings), repeats)
    baseline, run = _timed(lambda: simulate(pivot_problem, start, 5000, until_change=1e-9), 1)
    return {"name": f"pivot model e = {pivots}, settled by simulation, against the rolling model's "
                    f"direct solve ({problem.name})",
            "direct_s": direct, "baseline_s": baseline, "ratio": baseline / direct,
            "baseline_steps": len(run.steps),
            "step_period_difference_s": run.steps[-1].step_period - gait.steps[0].step_period}


def bench_pivot_native(problem, repeats: int, pivots: int = 3000) -> dict:
    """Two steps of the pivot model (e = 3000) with its segment maps compiled to C
    (`base.native`) against the same steps in CasADi's virtual machine."""
    import os

    from gaitopt.hybrid.pivots import PivotStance
    from gaitopt.model.walker import WalkerModel

    pivot_problem = problem.with_values({"model": "pivots", "pivots": pivots})
    start = default_state(problem)
    stance = PivotStance(WalkerModel(pivot_problem), pivot_problem.first_stance, SimulationSettings())
    code = stance.native.source.value + (f" ({stance.native.reason})" if stance.native.reason else "")
    ours, compiled = _timed(lambda: simulate(pivot_problem, start, 2).final_state, repeats)
    previous = os.environ.get("GAITOPT_NATIVE")
    os.environ["GAITOPT_NATIVE"] = "0"
    try:
        theirs, interpreted = _timed(lambda: simulate(pivot_problem, start, 2).final_state,
                                     max(1, repeats // 3))
    finally:
        if previous is None:
            del os.environ["GAITOPT_NATIVE"]
        else:
            os.environ["GAITOPT_NATIVE"] = previous
    ours_are = "compiled to C" if stance.native.compiled else "in CasADi's virtual machine too (not compiled)"
    return {"name": f"two pivot-model steps (e = {pivots}, {problem.name}): segment maps {ours_are} "
                    "against CasADi's virtual machine",
            "direct_s": ours, "baseline_s": theirs, "ratio": theirs / ours, "native_code": code,
            "same_state_bit_for_bit": bool(np.array_equal(compiled, interpreted))}


def bench_symmetry(repeats: int, tol: float = 1e-6, top: float = 1.5) -> dict:
    """One symmetry solve (mid person, forefoot arc 17 cm, gain free) against the thesis'
    route: settle the stride by simulation at trial gains and bisect the sign change of
    the asymmetry until the gain is known to `tol`.

    Step-period symmetry: that gait is stable, so the thesis' route can reach it.  The
    inter-leg-angle symmetric gait of this case is unstable (spectral radius 1.16):
    no simulation settles onto it, so only the direct solve is timed for it.
    """
    from gaitopt.amputee.asymmetry import SymmetryTarget
    from gaitopt.amputee.symmetrize import symmetrize
    from gaitopt.periodic.settings import OrbitSettings

    problem = problems.load(PROBLEMS / "amputee_mid.toml", {"legs.prosthetic.foot.forefoot_arc": 0.17})
    settings = OrbitSettings(period=2)
    direct, result = _timed(lambda: symmetrize(problem, SymmetryTarget.PERIOD), repeats)
    direct_interleg, interleg = _timed(lambda: symmetrize(problem, SymmetryTarget.INTERLEG), repeats)
    state = {"start": default_state(problem, settings.simulation), "stance": None}

    def period_asymmetry(gain):
        trial = problem.with_values({"legs.prosthetic.foot.gain": gain})
        run = simulate(trial, state["start"], 5000, stance=state["stance"], settings=settings.simulation,
                       until_change=1e-9, lag=2)
        if not settled(run.steps, 1e-9, 2):
            return float("nan")
        state.update(start=run.final_state, stance=run.final_stance)
        last = run.steps[-2:]
        by_leg = {s.stance_leg: s.step_period for s in last}
        return by_leg["physiological"] - by_leg["prosthetic"]

    def bisect():
        # The thesis' sweep: gains `top` down to 0.5 by 0.02, each walk started from the
        # previous settled state, until the asymmetry changes sign between two settled
        # walks; then bisection there.
        previous = None
        for gain_value in np.round(np.arange(top, 0.49, -0.02), 10):
            value = period_asymmetry(gain_value)
            if previous is not None and np.isfinite(value) and value * previous[1] < 0:
                break
            if np.isfinite(value):
                previous = (gain_value, value)
        low, f_low, high = gain_value, value, previous[0]
        while high - low > tol:
            mid = 0.5 * (low + high)
            f_mid = period_asymmetry(mid)
            if f_mid * f_low > 0:
                low, f_low = mid, f_mid
            else:
                high = mid
        return 0.5 * (low + high)

    start_time = time.perf_counter()
    gain = bisect()
    baseline = time.perf_counter() - start_time
    return {"name": "step-period symmetry of the mid amputee (gain free, forefoot arc 17 cm): one NLP "
                    f"against bisection on simulated strides to {tol:g} in the gain",
            "direct_s": direct, "baseline_s": baseline, "ratio": baseline / direct,
            "gain_direct": result.parameters["legs.prosthetic.foot.gain"], "gain_baseline": gain,
            "inter_leg_symmetry_direct_s": direct_interleg,
            "inter_leg_symmetric_gait_spectral_radius": interleg.gait.spectral_radius}


def bench_locus(repeats: int, stop: float = 0.30, both_ways: bool = True) -> dict:
    """One Fig 4.7 locus as `make figures-ch4` traces it (mid person, physiological gain
    1.5, inter-leg symmetry, the prosthetic gain against the forefoot arc from 17 cm both
    ways) by continuation of the constrained system, against the obvious alternative: a
    one-parameter symmetry solve at each of the same forefoot arcs, each started from
    the previous answer's gait (outwards from 17 cm on each side)."""
    from gaitopt.amputee.asymmetry import SymmetryTarget
    from gaitopt.amputee.loci import symmetry_locus
    from gaitopt.amputee.symmetrize import symmetrize

    problem = problems.load(PROBLEMS / "amputee_mid.toml", {"legs.prosthetic.foot.forefoot_arc": 0.17})
    target = SymmetryTarget.INTERLEG
    first = symmetrize(problem, target)
    direct, locus = _timed(lambda: symmetry_locus(problem, target, stop=stop, both_ways=both_ways,
                                                  start_result=first), repeats)
    rows = locus.rows()
    sides = [sorted((r for r in rows if r["side"] == side), key=lambda r: abs(r["legs.prosthetic.foot.forefoot_arc"] - 0.17))
             for side in sorted({r["side"] for r in rows})]

    def one_by_one():
        differences = []
        for side in sides:
            start = first.gait
            for row in side:
                arc = row["legs.prosthetic.foot.forefoot_arc"]
                result = symmetrize(problem.with_values({"legs.prosthetic.foot.forefoot_arc": arc}), target,
                                    start=start)
                if result.converged:
                    start = result.gait
                    differences.append(abs(result.parameters["legs.prosthetic.foot.gain"] - row["legs.prosthetic.foot.gain"]))
        return differences

    baseline, differences = _timed(one_by_one, max(1, repeats // 3))
    arcs = [r["legs.prosthetic.foot.forefoot_arc"] * 100 for r in rows]
    return {"name": f"a Fig 4.7 locus ({len(rows)} points, mid person, inter-leg symmetry, forefoot arc "
                    f"{min(arcs):.1f}-{max(arcs):.1f} cm) by continuation against one symmetry solve per point",
            "direct_s": direct, "baseline_s": baseline, "ratio": baseline / direct, "points": len(rows),
            "baseline_converged": len(differences),
            "largest_gain_difference": float(max(differences)) if differences else float("nan")}
