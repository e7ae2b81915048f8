"""Phases appearing and vanishing: the margins of a shooting system's phase plan at a
point (z, p), and the plan and unknowns with a phase dropped or added there
(docs/theory/continuation.md#special-points, docs/theory/symmetry.md#the-nlp).

A step's plan fixes the contact phases it visits (heel, parabola, toe, ...).  Where a
gait moves so that its last phase shrinks to nothing (the heel strike on the parabola,
before the toe), or its contact reaches the next phase (the toe) at heel strike, the
same gait is a root of another plan's equations.  Continuation crosses such points
(`continuation.gaits`), and the symmetry NLP restarts on the new plan from where it
stopped (`amputee.symmetrize`).
"""

from __future__ import annotations

import numpy as np

from gaitopt.model.problem import Problem
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.orbit import system_for
from gaitopt.periodic.shooting import PhasePlan, ShootingSystem, StepPlan

CHANGES = ("first_vanishes", "last_vanishes", "previous_appears", "next_appears")
"""The changes of a step's phases, as the margins name them (`'1:last_vanishes'`)."""


def phase_margins(problem: Problem, system: ShootingSystem, z, p) -> dict:
    """Margins that vanish when a phase of a step vanishes or a new one appears, named
    `'k:change'` (step k, a change of `CHANGES`): the first and last phase's durations
    (s), and the leg angles (rad) by which the step's start and heel strike lie within
    its first and last phase."""
    model = WalkerModel(problem)
    ends = system.step_end_states(z, p)
    margins = {}
    for k, step in enumerate(system.plan):
        phases = model.phases(step.stance)
        bounds, count = phases.boundaries, phases.count
        first, last = step.phases[0].phase, step.phases[-1].phase
        if len(step.phases) > 1:
            margins[f"{k}:first_vanishes"] = z[system.duration_index[k][0]]
            margins[f"{k}:last_vanishes"] = z[system.duration_index[k][-1]]
        if first > 0:
            margins[f"{k}:previous_appears"] = z[system.node_index[k][0][0]] - bounds[first - 1]
        if last < count - 1:
            margins[f"{k}:next_appears"] = bounds[last] - ends[0, k]
    return margins


def changed_phases(problem: Problem, system: ShootingSystem, z, p, name: str) -> tuple[tuple, np.ndarray]:
    """(plan, z) with the change `name` (`'k:change'`, a key of `phase_margins`) made: a
    vanishing phase's nodes and duration dropped, an appearing phase added with no
    duration, its one node at the step's start (before) or heel strike (after)."""
    step_index, what = name.split(":")
    k = int(step_index)
    plan = list(system.plan)
    step = plan[k]
    phases = list(step.phases)
    kinds = WalkerModel(problem).phases(step.stance).kinds
    blocks = []  # per step, per phase: (interval nodes, duration)
    for kk, st in enumerate(system.plan):
        blocks.append([([z[i:i + 4] for i in system.node_index[kk][j]], z[system.duration_index[kk][j]])
                       for j in range(len(st.phases))])
    if what == "first_vanishes":
        phases.pop(0)
        blocks[k].pop(0)
    elif what == "last_vanishes":
        phases.pop()
        blocks[k].pop()
    elif what == "previous_appears":
        new = phases[0].phase - 1
        phases.insert(0, PhasePlan(new, kinds[new], 1, 1))
        blocks[k].insert(0, ([blocks[k][0][0][0]], 0.0))
    elif what == "next_appears":
        new = phases[-1].phase + 1
        phases.append(PhasePlan(new, kinds[new], 1, 1))
        blocks[k].append(([system.step_end_states(z, p)[:, k]], 0.0))
    else:
        raise ValueError(f"changed_phases: {name!r} names no change of {', '.join(CHANGES)}")
    plan[k] = StepPlan(step.stance, tuple(phases))
    z_new = []
    for per in blocks:
        for nodes, duration in per:
            for node in nodes:
                z_new.extend(node)
            z_new.append(duration)
    return tuple(plan), np.array(z_new, dtype=float)


PHASE_TOL = 1e-9
"""s, rad: a margin of `phase_margins` this close to zero (or past it) is on its edge."""


def replanned(problem: Problem, system: ShootingSystem, z, p, settings, tol: float = PHASE_TOL):
    """(system, z) of the plan whose edge (z, p) lies on: every margin of `phase_margins`
    within `tol` of zero or past it changed, one after another (symmetric feet lose heel
    and toe phases together); None where none is.  `settings`: the `OrbitSettings`.

    A change is not undone: a phase dropped at no duration leaves the step's heel strike
    on its boundary (the margin of the phase appearing again is 0), and one added has none."""
    changed, done = None, set()
    for _ in range(4):
        edges = [name for name, value in phase_margins(problem, system, z, p).items()
                 if value <= tol and name not in done]
        if not edges:
            break
        step, what = edges[0].split(":")
        done |= {edges[0], f"{step}:{UNDONE_BY[what]}"}
        plan, z = changed_phases(problem, system, z, p, edges[0])
        system = changed = system_for(problem, plan, settings)
    return None if changed is None else (changed, z)


UNDONE_BY = {"first_vanishes": "previous_appears", "last_vanishes": "next_appears",
             "previous_appears": "first_vanishes", "next_appears": "last_vanishes"}
"""The change that would undo each one."""
