"""Solving for the gait a walker walks: the attractor of the walk from the
default start, or a gait of a given period, by multiple shooting with Newton or
Ipopt, verified by an independent simulation (docs/theory/periodic-gaits.md,
docs/theory/attractor.md)."""

from __future__ import annotations

import contextlib
import contextvars
import math
import time
from dataclasses import replace

import numpy as np

from gaitopt.base.options import with_options
from gaitopt.hybrid.events import min_heel_strike_gap
from gaitopt.hybrid.simulation import default_start
from gaitopt.model.keys import ContactModel
from gaitopt.model.problem import Problem, require_problem
from gaitopt.model.walker import WalkerModel, compiled_model
from gaitopt.periodic.attractor import (
    AttractorKind,
    AttractorSettings,
    Walk,
    find_attractor,
    same_orbit,
)
from gaitopt.periodic.gait import VERIFICATION_FAILED, Gait, describe, require_gait
from gaitopt.periodic.guesses import (
    Guess,
    candidate_runs,
    finer_plan,
    guess_from_steps,
    phase_sequence,
    settled_guess,
)
from gaitopt.periodic.pivot_gaits import solve_pivot_gait
from gaitopt.periodic.settings import (
    GaitChoice,
    GaitError,
    OrbitSettings,
    SolveMethod,
    check_period,
    default_period,
)
from gaitopt.periodic.shooting import (
    ShootingSystem,
    StepPlan,
    parameter_vector,
    shooting_system,
)


def solve_from_guess(problem: Problem, guess: Guess, settings: OrbitSettings, deflate=()) -> Gait:
    """Solve the shooting equations from a guess, then describe and verify the gait.

    `deflate`: solutions z of the same structure that Newton must not return.
    """
    started = time.perf_counter()
    system = system_for(problem, guess.plan, settings)
    p = parameter_vector(problem)
    report = None
    if settings.method in (SolveMethod.AUTO, SolveMethod.NEWTON):
        report = system.newton(guess.z, p, settings.tol, settings.max_iter, deflate)
    if settings.method is SolveMethod.IPOPT or (settings.method is SolveMethod.AUTO and not report.success
                                                and not deflate):
        report = system.ipopt(guess.z, p, settings.tol, min_heel_strike_gap(problem, settings.simulation))
    gait = describe(problem, system, report, settings, time.perf_counter() - started)
    return on_a_fine_enough_mesh(problem, system, report, gait, settings, deflate, started)


def on_a_fine_enough_mesh(problem: Problem, system: ShootingSystem, report, gait: Gait, settings: OrbitSettings,
                          deflate=(), started: float | None = None) -> Gait:
    """`gait` (solved on `system` by `report`), or the same root solved again on meshes with the
    Runge-Kutta steps doubled (the unknowns do not change; docs/theory/periodic-gaits.md):

    * where the simulation misses the root and the interval maps' error estimate shows the mesh
      too coarse for the motion (`coarse_mesh`): the mesh is chosen in the pendulum time
      sqrt(L / g), and a leg whose centre of mass is near the hip swings far faster (an outside
      trial: 20 rad/s, a step of 0.12 s on one interval of two Runge-Kutta steps, its root 3e-3
      from the walk the simulation repeats to 4e-12);
    * where the gait is verified step by step on maps less accurate than verify_tol, while a
      finer mesh lowers the estimate: the fixed point's own error is the steps' amplified by
      the return map's conditioning (unequal legs swinging fast: estimate 1.1e-8, state0 4e-7
      from the walk the simulation settles to)."""
    p = parameter_vector(problem)
    started = time.perf_counter() if started is None else started

    def finer(system, report):
        """(system, report, gait) of the root solved again with its steps doubled, or None."""
        plan = finer_plan(system.plan, system.plan)
        if plan is None:
            return None
        system = system_for(problem, plan, settings)
        report = system.newton(report.z, p, settings.tol, settings.max_iter, deflate)
        return system, report, describe(problem, system, report, settings, time.perf_counter() - started)

    refining = False
    while gait.status == VERIFICATION_FAILED and coarse_mesh(system.integration_error_value(report.z, p),
                                                           gait.verification_error, settings, refining):
        again = finer(system, report)
        if again is None:
            break
        (system, report, gait), refining = again, True
    while gait.converged and gait.integration_error > settings.verify_tol:
        again = finer(system, report)
        if again is None or not (again[2].converged and again[2].integration_error < gait.integration_error):
            break
        system, report, gait = again
    return gait


COARSE_MESH_START = 100.0
"""A root the simulation misses is solved again on a finer mesh when the interval maps'
error estimate exceeds this many verify_tol (a mesh far too coarse for the motion) ..."""
COARSE_MESH_EXPLAINS = 0.1
"""... and again while the estimate exceeds this fraction of verify_tol and of the miss."""


def coarse_mesh(estimate: float, miss: float, settings: OrbitSettings, refining: bool = False) -> bool:
    """Whether the interval maps' error estimate shows a mesh too coarse for the root the
    simulation missed: far beyond verify_tol to start refining (an ordinary mesh's estimate is
    1e-11 to 1e-8, and its roots keep it: the search tries other guesses), then while it can
    explain the miss, beyond a tenth of verify_tol and of the miss itself (a root that is no
    gait misses by far more than its mesh's error)."""
    if not math.isfinite(miss) or (not refining and estimate <= COARSE_MESH_START * settings.verify_tol):
        return False
    return estimate > COARSE_MESH_EXPLAINS * max(settings.verify_tol, miss)


def system_for(problem: Problem, plan: tuple[StepPlan, ...], settings: OrbitSettings) -> ShootingSystem:
    """The cached shooting system of a problem's structure and a plan."""
    model = WalkerModel(problem)
    structures = (problem.legs[0].foot.structure, problem.legs[1].foot.structure)
    foot_sizes = (len(model.foot(0)), len(model.foot(1)))
    return shooting_system(structures, foot_sizes, plan, compiled_model(problem.model))


def solve(problem: Problem, settings: OrbitSettings | None = None, progress=None, **options) -> Gait:
    """The gait the walker walks, or the gait asked for, with the judgement of the walk.

    By default the answer is the attractor of the walk from the default start
    (`attractor`): the smallest-period stable gait the walk settles onto, solved by
    shooting and verified; when the walk does not settle (aperiodic) or falls, the
    gait of the natural period (1 step for identical legs, a 2-step stride for
    different legs) if it exists, with `walked` False (where the walk falls, a stable
    one if the candidate starts lead to one: `stable_where_the_walk_falls`).  `settings.period` or a
    `settings.gait` other than STABLE force a gait (`solve_period`); it is judged
    against the walk all the same.  With `settings.attractor` None nothing is judged
    and the gait of the period asked for (default: the natural one) is returned.
    `progress(steps)` is called while the walk is simulated.  Keyword `options` set
    fields of `settings` (`solve(problem, period=4)`, `method=SolveMethod.NEWTON`).
    """
    require_problem(problem, "solve(problem)")
    if settings is not None and not isinstance(settings, OrbitSettings):
        raise TypeError(f"solve(problem, settings): settings must be an OrbitSettings, not {settings!r}; "
                        "options are keywords, e.g. solve(problem, period=2)")
    settings = with_options(settings or OrbitSettings(), options, "solve")
    period = settings.period or default_period(problem)
    check_period(problem, period)
    forced = settings.period is not None or settings.gait is not GaitChoice.STABLE
    if settings.attractor is None:
        return solve_period(problem, period, settings)
    if forced:
        return judge(solve_period(problem, period, settings), problem, settings, progress)
    # The common case: the natural-period gait from the walk's first steps, which the
    # walk then approaches at the rate its multipliers predict.
    walk = start_walk(problem, settings)
    walk.extend(period)
    first = solve_from_steps(problem, walk.steps, settings) if len(walk.steps) == period else None
    attractor, found = find_attractor(walk, [first], lambda steps: solve_from_steps(problem, steps, settings),
                                      settings.attractor, progress)
    if found is not None:
        natural = first if first is not None and first.converged and first.period != found.period else None
        return replace(found, attractor=attractor, walked=True,
                       natural_gait=None if natural is None else replace(natural, walked=False))
    if first is None or not first.converged:
        first = _natural_gait(problem, period, walk, settings)
    if walk.fell:
        first = stable_where_the_walk_falls(first, problem, period, settings)
    if not first.converged and not walk.fell:   # say what the walk did, too
        first = replace(first, reason=f"{first.reason}; {attractor.sentence()}")
    return replace(first, attractor=attractor, walked=None if unknown_walk(attractor, first) else False)


def start_walk(problem: Problem, settings: OrbitSettings) -> Walk:
    """The walk from the documented default start (`default_state`), not yet simulated."""
    start = default_start(problem, settings.simulation)
    return Walk(problem, start.state, problem.first_stance, settings.simulation, start.note)


def judge(gait: Gait, problem: Problem | None = None, settings: OrbitSettings | None = None,
          progress=None) -> Gait:
    """`gait` with the judgement of the walk from the default start of `problem` (the
    gait's own by default): the attractor, and whether `gait` is it (`walked`)."""
    settings = settings or OrbitSettings()
    problem = problem or gait.problem
    attractor_settings = settings.attractor or AttractorSettings()
    walk = start_walk(problem, settings)
    attractor, found = find_attractor(walk, [gait], lambda steps: solve_from_steps(problem, steps, settings),
                                      attractor_settings, progress)
    # The attractor may be this gait solved again, from another point of its cycle, or
    # this gait walked K / d times over: the same orbit either way.
    walked = found is not None and gait.converged and (found is gait or same_orbit(found, gait, problem))
    return replace(gait, attractor=attractor, walked=None if unknown_walk(attractor, gait) else walked)


def unknown_walk(attractor, gait: Gait) -> bool:
    """Whether the walk cannot say if it settles onto `gait`: it failed or ended too soon to
    tell (UNDETERMINED), and the gait is stable (an unstable gait is never walked)."""
    return attractor.kind is AttractorKind.UNDETERMINED and gait.converged and gait.stable


def solve_from_steps(problem: Problem, steps, settings: OrbitSettings) -> Gait:
    """The gait of period len(steps) solved from those simulated steps (the guess)."""
    steps = list(steps)
    if problem.model is ContactModel.PIVOTS:
        stance = [leg.name for leg in problem.legs].index(steps[0].stance_leg)
        return solve_pivot_gait(problem, len(steps), settings, start=(np.array(steps[0].state_start), stance))
    return solve_from_guess(problem, guess_from_steps(problem, steps, settings), settings)


def _natural_gait(problem: Problem, period: int, walk: Walk, settings: OrbitSettings) -> Gait:
    """The natural-period gait when the walk's first steps did not give it: from the
    walk's last steps, else from the candidate starts of `default_state`."""
    last = None
    if len(walk.steps) >= period:
        last = solve_from_steps(problem, walk.last_steps(period, problem.first_stance), settings)
        if last.converged:
            return last
    if problem.model.continuous:
        found = distinct_gaits(problem, period, settings, first_only=True)
        if found:
            return found[0]
    why = (f"the walk from the default start {_fall_words(walk)}" if walk.fell
           else "neither the walk's steps nor the candidate starts of the default state lead to a converged, "
                "verified gait")
    if last is not None and last.residual < settings.tol:   # solved, but no gait: say why (a gap too short, say)
        why += f"; from the walk's last steps {last.reason}"
    return Gait(problem=problem, converged=False, status="no gait found", reason=why,
                residual=math.inf, method=settings.method.value, iterations=0, period=period)


def _falling_walk_gait(problem: Problem, period: int, settings: OrbitSettings) -> Gait:
    """The gait of `period` steps that `solve` reports when the walk from the default start
    falls: from the walk's first steps, else as `_natural_gait`."""
    walk = start_walk(problem, settings)
    walk.extend(settings.settle_steps)
    if len(walk.steps) >= period:
        gait = solve_from_steps(problem, walk.steps[:period], settings)
        if gait.converged:
            return gait
    return _natural_gait(problem, period, walk, settings)


def _fall_words(walk: Walk) -> str:
    """'falls in step 3 (the hip reached the slope)'."""
    return f"falls {walk.fall_words()}"


def solve_period(problem: Problem, period: int, settings: OrbitSettings) -> Gait:
    """The gait of `period` steps, not judged against the walk (`settings.gait` chooses
    among several: STABLE, the one simulation settles to; LONG or SHORT step period)."""
    check_period(problem, period)
    if problem.model is ContactModel.PIVOTS:
        rolling = solve_period(problem.rolling_limit(), period,
                               replace(settings, gait=GaitChoice.STABLE))
        return solve_pivot_gait(problem, period, settings, start=rolling)
    if settings.gait is GaitChoice.STABLE:
        # A guess from an unsettled walk may lead to another (unstable) gait:
        # that answer is kept only if the settled walk does not give a stable one.
        gait, fallback = None, None
        for tol in settings.settle_tols:
            guess, why = settled_guess(problem, period, tol, settings)
            if guess is None:
                # The walk from the default start falls: the gait `solve` gives then (from the
                # walk's first steps, its last, or the candidate starts), so that a forced period
                # and the natural one agree.
                gait = stable_where_the_walk_falls(_falling_walk_gait(problem, period, settings),
                                                   problem, period, settings)
                if gait.converged:
                    return gait
                return Gait(problem=problem, converged=False, status="no initial guess", reason=why,
                            residual=math.inf, method=settings.method.value, iterations=0, period=period)
            gait = solve_from_guess(problem, guess, settings)
            if gait.stable:
                return gait
            if gait.converged and fallback is None:
                fallback = gait
        if gait.converged or fallback is not None:
            return gait if gait.converged else fallback
        # The walk's steps lead nowhere (it falls soon after them): the candidate starts may
        # still reach the gait, as `solve` does for its natural period.
        found = distinct_gaits(problem, period, settings, first_only=True) if problem.model.continuous else []
        return found[0] if found else gait
    found = distinct_gaits(problem, period, settings)
    for shorter in proper_divisor_periods(problem, period):
        # A gait of d steps walked K / d times over is a K-step gait too, and an unstable
        # one is rarely reached from K simulated steps of a candidate start.
        for gait in distinct_gaits(problem, shorter, settings):
            lifted = solve_from_steps(problem, repeated_steps(problem, gait.steps, period), settings)
            if not lifted.converged:
                continue
            same = [i for i, other in enumerate(found) if same_start(lifted, other)]
            if not same:
                found.append(lifted)
            elif lifted.least_period < found[same[0]].least_period:
                # The same gait, its repeated steps on one mesh: it repeats to rounding, where a
                # K-step solution from K simulated steps (a mesh of its own for each) differed by
                # 4e-8 beside a multiplier near 1 and was taken for a period-doubled gait.
                found[same[0]] = lifted
    if not found:
        return Gait(problem=problem, converged=False, status="no gait found",
                    reason="no candidate start led to a converged, verified gait", residual=math.inf,
                    method=settings.method.value, iterations=0, period=period)
    key = (lambda g: g.stride_period)
    return max(found, key=key) if settings.gait is GaitChoice.LONG else min(found, key=key)


def stable_where_the_walk_falls(gait: Gait, problem: Problem, period: int, settings: OrbitSettings) -> Gait:
    """The gait of `period` steps given where the walk from the default start falls: `gait`
    (from the walk's steps or the first candidate start that leads to one) if it is stable or
    no gait, else the stable gait of least spectral radius among the candidate starts', if any
    (`stable_candidate`).  The natural period and a forced one answer alike (an outside trial:
    `solve` gave an unstable stride of spectral radius 3.45 where `period=2` gave a stable one)."""
    if not gait.converged or gait.stable:
        return gait
    return stable_candidate(problem, period, settings) or gait


def stable_candidate(problem: Problem, period: int, settings: OrbitSettings) -> Gait | None:
    """The stable gait of `period` steps of least spectral radius that the candidate starts
    of `default_state` lead to (None if none does): the stable gait asked for where the walk
    from the default start falls and the gait its steps gave is unstable (an outside trial: a
    stable stride 0.2 mm of body height from one whose start walks it).  Not searched where
    the walk settles: onto a gait of another period, say, past a period doubling."""
    if not problem.model.continuous:
        return None
    stable = [gait for gait in distinct_gaits(problem, period, settings) if gait.stable]
    return min(stable, key=lambda gait: gait.spectral_radius, default=None)


def same_start(gait: Gait, other: Gait) -> bool:
    """Whether two solved gaits start from the same post-impact state (to 1e-6): one gait."""
    return bool(np.max(np.abs(gait.state0 - other.state0)) <= 1e-6)


def proper_divisor_periods(problem: Problem, period: int) -> list[int]:
    """The shorter periods d of gaits that repeat K / d times in a K-step gait."""
    even = not problem.identical_legs
    return [d for d in range(1, period) if period % d == 0 and not (even and d % 2)]


def repeated_steps(problem: Problem, steps, period: int) -> list:
    """`steps` repeated to `period` steps, the stance alternating as the walk does (the one
    step of an identical-leg gait is taken by either leg in turn)."""
    names = [leg.name for leg in problem.legs]
    first = names.index(steps[0].stance_leg)
    return [replace(steps[k % len(steps)], stance_leg=names[(first + k) % 2]) for k in range(period)]


_SEARCH_PROGRESS: contextvars.ContextVar = contextvars.ContextVar("candidate_search", default=None)


@contextlib.contextmanager
def candidate_search_progress(report):
    """Within it, the search over the candidate starts (`distinct_gaits`, the long part of
    a solve that finds no gait: a minute for some walkers) calls `report(text)` as it goes,
    e.g. 'trying candidate start 37 of 123'."""
    token = _SEARCH_PROGRESS.set(report)
    try:
        yield
    finally:
        _SEARCH_PROGRESS.reset(token)


def distinct_gaits(problem: Problem, period: int, settings: OrbitSettings,
                   first_only: bool = False) -> list[Gait]:
    """Distinct converged gaits reached from the candidate starts (the first only, with
    `first_only`).

    From each candidate guess Newton is run on the shooting equations deflated
    by the gaits of the same structure found so far, so a second gait is found
    even where the first attracts Newton's method from everywhere.
    """
    report = _SEARCH_PROGRESS.get() or (lambda text: None)
    report("simulating the candidate starts")
    found: list[Gait] = []
    runs = candidate_runs(problem, period, settings)
    for index, steps in enumerate(runs, 1):
        report(f"trying candidate start {index} of {len(runs)}")
        guess = guess_from_steps(problem, steps, settings)
        same = [g for g in found if phase_sequence(g.system.plan) == phase_sequence(guess.plan)]
        if same:
            guess = guess_from_steps(problem, steps, settings, plan=same[0].system.plan)
        deflate = [g.z for g in same if g.system.plan == guess.plan]
        gait = solve_from_guess(problem, guess, settings, deflate=deflate)
        if gait.converged and not any(same_start(gait, other) for other in found):
            found.append(gait)
            if first_only:
                break
    return found


def same_structure(gait: Gait, problem: Problem) -> bool:
    """Whether `problem` has the structure of the solved gait's shooting system (feet, contact
    model, legs that allow its period), so that its unknowns can start `problem`'s solve: the
    plan's phases are the gait's feet's (a point foot has no heel or toe phase), and another
    structure's equations from them are no gait's."""
    if gait.system is None or not problem.model.continuous or (not problem.identical_legs and gait.period % 2):
        return False
    system = system_for(problem, gait.system.plan, OrbitSettings())
    return (system.structures, system.contact, system.n_params) == (gait.system.structures, gait.system.contact,
                                                                    gait.system.n_params)


def solve_near(gait: Gait, problem: Problem, settings: OrbitSettings | None = None) -> Gait:
    """Re-solve warm: the same shooting system (no rebuild), new parameter values,
    started from a converged gait's unknowns.  The route for scripted studies and
    continuation; `problem` must have the same structure as the gait's."""
    require_gait(gait, "solve_near(gait, problem)")
    require_problem(problem, "solve_near(gait, problem)")
    settings = settings or OrbitSettings()
    if gait.z is None or gait.system is None:
        raise GaitError("solve_near needs a solved gait (with its shooting unknowns) to start from")
    if not same_structure(gait, problem):
        raise GaitError(f"solve_near: '{problem.name}' has another structure (feet or contact model) than the "
                        f"gait's problem '{gait.problem.name}'; solve it with solve(problem)")
    guess = Guess(gait.system.plan, gait.z, "previous gait")
    return solve_from_guess(problem, guess, settings)
