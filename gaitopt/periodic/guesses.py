"""Initial guesses for the shooting system from simulated steps: the phase
sequence each step visits, the nodes and durations, settled or from several
candidate starts (docs/theory/periodic-gaits.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from gaitopt.hybrid.integrator import StepIntegrator
from gaitopt.hybrid.simulation import candidate_poses, default_state, simulate
from gaitopt.hybrid.steps import Step
from gaitopt.model.problem import Problem
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.settings import OrbitSettings
from gaitopt.periodic.shooting import PhasePlan, StepPlan


@dataclass(frozen=True)
class Guess:
    plan: tuple[StepPlan, ...]
    z: np.ndarray
    source: str


def guess_from_steps(problem: Problem, steps: list[Step], settings: OrbitSettings,
                     plan: tuple[StepPlan, ...] | None = None) -> Guess:
    """Shooting unknowns from simulated steps: their phases, durations and nodes.

    With `plan` (of the same phase sequences), its intervals and Runge-Kutta
    steps are used, so that the guess lives in that plan's unknowns.
    """
    model = WalkerModel(problem)
    tau = model.time_scale
    names = [leg.name for leg in problem.legs]
    plans, z = [], []
    for k, step in enumerate(steps):
        stance = names.index(step.stance_leg)
        integ = StepIntegrator(model, stance, settings.simulation)
        phases = model.phases(stance)
        phase_plans = []
        for j, (phase, duration, start) in enumerate(zip(step.phase_indices, step.phase_durations,
                                                          step.phase_states)):
            if plan is not None:
                given = plan[k].phases[j]
                intervals, rk_steps = given.intervals, given.rk_steps
            else:
                intervals = max(1, math.ceil(duration / (settings.interval * tau)))
                needed = max(1, math.ceil(duration / intervals / (settings.rk_step * tau)))
                # A power of two, so that walkers of one structure share few plans and
                # with them their cached shooting systems (at most twice the steps needed).
                rk_steps = 1 << (needed - 1).bit_length()
            phase_plans.append(PhasePlan(phase, phases.kinds[phase], intervals, rk_steps))
            for i in range(intervals):
                z.extend(integ.flow(np.array(start), phase, duration * i / intervals))
            z.append(duration)
        plans.append(StepPlan(stance, tuple(phase_plans)))
    return Guess(tuple(plans), np.array(z, dtype=float), "simulation")


def phase_sequence(plan: tuple[StepPlan, ...]) -> tuple:
    """(stance leg, phase indices) per step: what a plan visits, without its mesh."""
    return tuple((step.stance, tuple(phase.phase for phase in step.phases)) for step in plan)


MAX_REMESH_RK_STEPS = 64
"""The most Runge-Kutta steps per shooting interval a remesh refines to (`finer_plan`)."""


def finer_plan(new: tuple, old: tuple):
    """`new` (a plan for the current phase durations) with at least `old`'s Runge-Kutta
    steps in every phase (a remesh once made a phase coarser: 3 x 4 steps to 4 x 2, and
    the branch ended in a false verification failure), or `old` with its steps doubled
    where `new` asks for no more than it has; None when there is nothing finer to give."""
    def at_least(ours, theirs):
        rk = ours.rk_steps
        while ours.intervals * rk < theirs.intervals * theirs.rk_steps:
            rk *= 2
        return replace(ours, rk_steps=rk)

    plan = tuple(replace(step, phases=tuple(at_least(a, b) for a, b in zip(step.phases, before.phases)))
                 for step, before in zip(new, old))
    if plan == old:
        plan = tuple(replace(step, phases=tuple(replace(ph, rk_steps=min(2 * ph.rk_steps, MAX_REMESH_RK_STEPS))
                                                for ph in step.phases)) for step in old)
    return None if plan == old else plan


def settled_guess(problem: Problem, period: int, settle_tol: float,
                  settings: OrbitSettings) -> tuple[Guess | None, str]:
    """Simulate from the default start until the walk repeats to `settle_tol`
    (or `settle_steps`); the guess is made of its last `period` steps.  None when the walk
    falls first: the last steps before a fall are no settled walk (with `settle_tol` inf,
    only its first `period` steps are asked for)."""
    until = None if math.isinf(settle_tol) else settle_tol
    steps = period if until is None else settings.settle_steps
    run = simulate(problem, default_state(problem, settings.simulation), steps,
                   settings=settings.simulation, until_change=until, lag=period)
    if len(run.steps) < period or (until is not None and run.outcome.fell):
        return None, (f"no initial guess: the walk from the default start falls in step {len(run.steps) + 1} "
                      f"({run.outcome.value.removeprefix('fell: ')})")
    last = list(run.steps[-period:])
    first_name = problem.legs[problem.first_stance].name
    if not problem.identical_legs and last[0].stance_leg != first_name and len(run.steps) > period:
        last = list(run.steps[-period - 1:-1])
    return guess_from_steps(problem, last, settings), ""


def candidate_runs(problem: Problem, period: int, settings: OrbitSettings) -> list[list[Step]]:
    """One simulated period from each candidate pose of `default_state` that completes it."""
    runs = []
    for _, post in candidate_poses(problem):
        run = simulate(problem, post, period, settings=settings.simulation)
        if len(run.steps) == period:
            runs.append(list(run.steps))
    return runs
