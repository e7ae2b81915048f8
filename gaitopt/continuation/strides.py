"""Continuation from identical legs into different ones (docs/theory/continuation.md).

A walker whose two legs are identical can walk a gait of one step: each heel strike
exchanges the legs' roles, and the next step repeats the first.  A parameter of one
named leg (`legs.short.length`, say) makes the legs differ as soon as it moves, and
then no gait of an odd number of steps exists: the legs alternate as stance leg.  A
continuation in such a parameter therefore follows the K-step gait as the 2K-step
stride it also is (the same orbit, two identical steps per stride at the start);
its multipliers are those of the K-step gait squared.  An odd period asked for
explicitly is refused before any work.
"""

from __future__ import annotations

from dataclasses import replace

from gaitopt.hybrid.simulation import simulate
from gaitopt.model.keys import ProblemError
from gaitopt.model.problem import Problem
from gaitopt.periodic.gait import Gait
from gaitopt.periodic.guesses import guess_from_steps
from gaitopt.periodic.orbit import solve_from_guess
from gaitopt.periodic.settings import GaitError, NoGaitError, OrbitSettings

PROBE = 1e-3
"""How far into its range (as a fraction) a parameter is moved to see whether it makes the legs differ."""


def leg_changing(base: Problem, changes) -> list[str]:
    """The names of the parameters among `changes` ((parameter, start, towards) triples,
    `ContinuationParameter`s of `base`) that make the legs, identical at the start, differ."""
    names = []
    for parameter, start, towards in changes:
        try:
            at = parameter.problem_at(base, start)
            moved = parameter.problem_at(base, start + PROBE * (towards - start))
        except ProblemError:   # a value the file cannot take: said where the continuation starts
            continue
        if at.identical_legs and not moved.identical_legs:
            names.append(parameter.name)
    return names


def check_stride_period(orbit: OrbitSettings, changing: list[str]) -> None:
    """Refuse an odd period asked for where a parameter makes the legs differ."""
    if changing and orbit.period is not None and orbit.period % 2:
        raise GaitError(f"period {orbit.period}: varying {' and '.join(changing)} makes the two legs differ, "
                        "and then they alternate as stance leg, so a periodic gait has an even number of steps "
                        f"(give --period {2 * orbit.period})")


def as_stride(gait: Gait, orbit: OrbitSettings, changing: list[str]) -> Gait:
    """`gait` as a stride of an even number of steps if `changing` parameters make the
    legs differ and its period is odd: the same orbit, solved again as 2K steps from
    its own simulated steps; its judgement against the walk is the K-step gait's."""
    if not changing or gait.period % 2 == 0:
        return gait
    steps = 2 * gait.period
    run = simulate(gait.problem, gait.state0, steps, stance=gait.stance0, settings=orbit.simulation)
    if len(run.steps) == steps:
        guess = guess_from_steps(gait.problem, list(run.steps), orbit)
        stride = solve_from_guess(gait.problem, guess, replace(orbit, period=steps, attractor=None))
        if stride.converged:
            return replace(stride, attractor=gait.attractor, walked=gait.walked)
    raise NoGaitError(f"the {gait.period}-step gait does not solve as a stride of {steps} steps, which "
                      f"varying {' and '.join(changing)} needs (the legs then differ)")

