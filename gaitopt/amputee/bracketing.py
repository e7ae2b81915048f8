"""A second start for the symmetry NLP of one design parameter: the gait next to the
sign change of the asymmetry nearest the problem's own value (docs/theory/symmetry.md).

The NLP from the nominal design can stall on admissibility constraints chosen from a
gait far from the answer; the thesis' sweep over the parameter finds where the
asymmetry changes sign, and `symmetrize` starts the NLP again from there.
"""

from __future__ import annotations

import numpy as np

from gaitopt.amputee.asymmetry import SymmetryTarget, asymmetry
from gaitopt.amputee.design import DesignParameter, problem_at
from gaitopt.model.keys import ProblemError
from gaitopt.model.problem import Problem
from gaitopt.periodic.gait import Gait
from gaitopt.periodic.orbit import same_structure, solve, solve_near
from gaitopt.periodic.settings import GaitError, OrbitSettings


def bracketing_start(problem: Problem, design: DesignParameter, target: SymmetryTarget,
                     orbit: OrbitSettings, gait0: Gait, factor: float = 1.25, steps: int = 8):
    """(value, gait) next to the sign change of the asymmetry nearest the nominal value of
    one design parameter, or None: gaits at nominal x factor^k, k = 1 ... steps, in both
    directions within the bounds (each warm-started from its neighbour), the thesis'
    sweep used only to find a start for the NLP."""
    try:
        difference0 = asymmetry(gait0).difference(target)
    except GaitError:   # a start gait without an even number of steps
        return None
    sign0 = np.sign(difference0)
    nominal = design.nominal if design.nominal != 0 else design.scale
    walks = []
    for direction in (1, -1):
        values = [nominal * factor ** (direction * k) for k in range(1, steps + 1)]
        walks.append([v for v in values if design.lower <= v <= design.upper])
    found = []   # (distance of the sign change from the nominal, value, gait)
    for values in walks:
        previous, previous_value = gait0, design.nominal
        previous_difference = difference0
        for value in values:
            if found and abs(value - design.nominal) > found[0][0]:
                break   # any sign change further on is further from the nominal than the one found
            try:
                candidate = problem_at(problem, (design,), [value])
            except ProblemError:   # beyond the key's valid range (an arc longer than a quarter circle)
                break
            gait = solve_near(previous, candidate, orbit) if same_structure(previous, candidate) else None
            if gait is None or not gait.converged:
                gait = solve(candidate, orbit)
            if not gait.converged:
                break
            difference = asymmetry(gait).difference(target)
            if np.sign(difference) != sign0:
                # the end of the bracket whose gait is closer to symmetric
                closer = (value, gait) if abs(difference) <= abs(previous_difference) else (previous_value, previous)
                found.append((abs(value - design.nominal), *closer))
                break
            previous, previous_value, previous_difference = gait, value, difference
    if not found:
        return None
    _, value, gait = min(found, key=lambda item: item[0])
    return value, gait
