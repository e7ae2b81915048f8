"""The multipliers at a branch's special points: the eigenvector of a period doubling's
multiplier (branch switching), whether a 2K-step gait is the K-step gait at its period
doubling, and the words of a border collision (docs/theory/continuation.md)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gaitopt.periodic.gait import Gait
from gaitopt.periodic.guesses import guess_from_steps
from gaitopt.periodic.orbit import solve_from_guess
from gaitopt.periodic.settings import OrbitSettings
from gaitopt.periodic.shooting import parameter_vector


def critical_eigenvector(gait: Gait, value: float) -> np.ndarray:
    """The eigenvector of the return map (4 x 4) for the multiplier nearest `value`."""
    system, z = gait.system, gait.z
    jac = system.monodromy(z, parameter_vector(gait.problem))
    values, vectors = np.linalg.eig(jac)
    i = int(np.argmin(np.abs(values - value)))
    v = np.real(vectors[:, i])
    return v / np.linalg.norm(v)


HALVES_NEAR = 1e-3
"""How close (max norm of the post-impact states, rad and rad/s) a 2K-step gait's two
halves must be for `doubles_its_half` to look further: near the period doubling they
differ as the square root of the parameter's distance from it."""


def multiplier_text(mu: complex, digits: int = 4) -> str:
    """One multiplier as printed: '-0.7764', or '(0.1+0.2j)' when complex."""
    return f"{mu.real:.{digits}g}" if abs(mu.imag) < 1e-12 else f"{mu:.{digits}g}"


def multipliers_text(gait: Gait) -> str:
    """The multipliers as printed: '-0.7764, -0.3337, 0.1083'."""
    return ", ".join(multiplier_text(m) for m in gait.floquet_multipliers)


def crossing_words(unstable: Gait) -> str:
    """Where a multiplier of the gait on the unstable side crossed the unit circle, in words."""
    mu = unstable.floquet_multipliers[np.argmax(np.abs(unstable.floquet_multipliers))]
    return ("a complex pair crosses the unit circle" if abs(mu.imag) > 1e-9
            else f"a multiplier crosses {'-1' if mu.real < 0 else '+1'}")


def doubles_its_half(gait: Gait, orbit: OrbitSettings) -> bool:
    """Is this gait of an even period 2K, at a turn of its branch, the K-step gait at its
    period doubling (where the 2K-step branch is born, and turns back as its own copy)?"""
    return the_half_it_doubles(gait, orbit) is not None


def the_half_it_doubles(gait: Gait, orbit: OrbitSettings) -> Gait | None:
    """The K-step gait that this 2K-step gait is at its period doubling, or None: its halves
    nearly agree, and the K-step gait solved from its first half is there and has a
    multiplier at -1."""
    half = gait.period // 2
    # A K-step gait of different legs has K even (its legs alternate); identical legs any K.
    if gait.period % 2 or not gait.steps or (half % 2 and not gait.problem.identical_legs):
        return None
    first, second = gait.steps[:half], gait.steps[half:]
    if any(np.max(np.abs(np.array(a.state_start) - np.array(b.state_start))) > HALVES_NEAR
           for a, b in zip(first, second)):
        return None
    guess = guess_from_steps(gait.problem, list(first), orbit)
    single = solve_from_guess(gait.problem, guess, replace(orbit, period=half, attractor=None))
    there = (single.converged and np.max(np.abs(np.asarray(single.state0) - gait.state0)) < HALVES_NEAR
             and min(abs(m + 1) for m in single.floquet_multipliers) < 1e-4)
    return single if there else None
