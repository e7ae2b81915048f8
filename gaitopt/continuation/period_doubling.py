"""Switching at a period doubling: the 2K-step gait born where a K-step gait's multiplier
passes -1, found just past the bifurcation and kept only if it is the one born there
(docs/theory/continuation.md#switching-at-a-period-doubling)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gaitopt.continuation.multiplier_events import critical_eigenvector
from gaitopt.continuation.parameters import ContinuationParameter
from gaitopt.hybrid.simulation import simulate
from gaitopt.model.problem import Problem
from gaitopt.periodic.gait import Gait
from gaitopt.periodic.guesses import guess_from_steps, phase_sequence
from gaitopt.periodic.orbit import same_structure, solve_from_guess, solve_near
from gaitopt.periodic.settings import OrbitSettings


def switch_period_doubling(gait: Gait, parameter: ContinuationParameter, base: Problem,
                           direction: float, scale: float, orbit: OrbitSettings) -> Gait | None:
    """The period-2K gait next to a period doubling of the K-step `gait`.

    Past the bifurcation, on the side where the K-step gait is unstable (one small step
    in the continuation `direction`, else one the other way: a branch continued from its
    unstable side into its stable one passes the doubling with the new gait behind it),
    the 2K-step shooting system is solved from the K-step gait pushed along the critical
    eigenvector and simulated for 2K steps, with Newton deflated by the doubled K-step
    gait.  A 2K-step gait found so is kept only if it is the one born at this period
    doubling (`born_here`): a push too large for the new gait's size can reach another
    2K-step gait of the walker.  The side it lies on is the sign of its parameter value
    less the doubling's.
    """
    value = parameter.value(gait.problem)
    eigenvector = critical_eigenvector(gait, -1.0)
    for side in (direction, -direction):
        # Smaller offsets last: in a cascade the next doubling can lie within 1e-3 of the range.
        for offset in (1e-3, 3e-3, 1e-2, 3e-4, 1e-4):
            found = _doubled_gait(gait, parameter, base, value, side * offset * scale, eigenvector, orbit)
            if found is not None:
                return found
    return None


def _doubled_gait(gait: Gait, parameter: ContinuationParameter, base: Problem, value: float, shift: float,
                  eigenvector, orbit: OrbitSettings) -> Gait | None:
    """The 2K-step gait born at the doubling at `value`, solved at value + shift (None if the
    K-step gait is stable there or no push reaches the born gait)."""
    problem = parameter.problem_at(base, value + shift)
    if not same_structure(gait, problem):   # a foot's phase appearing there: not this doubling's gait
        return None
    single = solve_near(gait, problem, orbit)
    if not single.converged or single.stable:
        return None
    v = critical_eigenvector(single, -1.0)
    if np.dot(v, eigenvector) < 0:
        v = -v
    for amplitude in (1e-2, 3e-2, 3e-3, 1e-3, 3e-4):   # the smaller last: a new gait of small size
        run = simulate(problem, single.state0 + amplitude * v, 2 * gait.period, stance=single.stance0,
                       settings=orbit.simulation)
        if len(run.steps) < 2 * gait.period:
            continue
        guess = guess_from_steps(problem, list(run.steps), orbit)
        doubled_steps = list(simulate(problem, single.state0, 2 * gait.period, stance=single.stance0,
                                      settings=orbit.simulation).steps)
        if phase_sequence(guess_from_steps(problem, doubled_steps, orbit).plan) != phase_sequence(guess.plan):
            continue   # the push crossed a phase change: a guess of other phases than the gait's
        doubled_single = guess_from_steps(problem, doubled_steps, orbit, plan=guess.plan)
        candidate = solve_from_guess(problem, guess, replace(orbit, period=2 * gait.period),
                                     deflate=[doubled_single.z])
        if (candidate.converged and half_separation(candidate) > 1e-7
                and born_here(candidate, parameter, base, value + shift / 4, orbit)):
            return candidate
    return None


BORN_SHRINK = 0.8
"""At a quarter of the distance to the period doubling, the born gait's halves are about
half as far apart (the square-root law); one that shrinks by less than this factor is
another gait."""


def half_separation(gait: Gait) -> float:
    """The largest difference between the first states of a 2K-step gait's two halves
    (0 for a K-step gait walked twice)."""
    half = gait.period // 2
    return float(np.max(np.abs(np.array(gait.steps[0].state_start) - np.array(gait.steps[half].state_start))))


def born_here(candidate: Gait, parameter: ContinuationParameter, base: Problem, closer: float,
              orbit: OrbitSettings) -> bool:
    """Whether a 2K-step gait found just past a period doubling is the one born there: at
    a period doubling the new gait's two halves leave the K-step gait as +-a v, with a
    growing like the square root of the distance to the bifurcation, so the gait solved
    again at `closer` (a quarter of that distance) has its halves about half as far
    apart.  Another 2K-step gait of the walker, which a push too large for the new
    gait's size can reach, keeps its separation there (docs/theory/continuation.md)."""
    problem = parameter.problem_at(base, closer)
    if not same_structure(candidate, problem):
        return False
    again = solve_near(candidate, problem, orbit)
    return again.converged and half_separation(again) < BORN_SHRINK * half_separation(candidate)
