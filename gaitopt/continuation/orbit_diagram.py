"""Brute-force bifurcation diagrams: the steps the walker takes, value by value,
after a transient (thesis Figs 3.7-3.8; docs/theory/continuation.md)."""

from __future__ import annotations

from gaitopt.continuation.parameters import continuation_parameter
from gaitopt.hybrid.simulation import simulate
from gaitopt.model.problem import Problem


def orbit_diagram(problem: Problem, parameter: str, values, transient: int = 200, record: int = 16,
                  settings=None) -> list[dict]:
    """Brute-force bifurcation diagram: at each value, simulate from the previous
    attractor, discard `transient` steps and record `record` steps."""
    return [row for rows in orbit_diagram_rows(problem, parameter, values, transient, record, settings)
            for row in rows]


def orbit_diagram_rows(problem: Problem, parameter: str, values, transient: int = 200, record: int = 16,
                       settings=None):
    """`orbit_diagram` value by value: yields the rows of each value as it is done."""
    param = continuation_parameter(problem, parameter)
    state, stance = None, problem.first_stance
    for value in values:
        p = param.problem_at(problem, float(value))
        run = simulate(p, state, transient + record, stance=stance, settings=settings)
        if len(run.steps) < transient + record:
            yield [{parameter: float(value), "step": -1, "outcome": run.outcome.name.lower()}]
            state = None
            continue
        yield [{parameter: float(value), "step": k, "outcome": "walked", "stance_leg": step.stance_leg,
                "step_period": step.step_period, "interleg_angle": step.interleg_angle,
                "velocity": step.velocity, "energy": step.energy}
               for k, step in enumerate(run.steps[transient:])]
        state, stance = run.final_state, run.final_stance
