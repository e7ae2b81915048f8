"""The asymmetry of a stride, per stance leg: step period, inter-leg angle and
step length, as numbers of a gait and as symbolic expressions of the shooting
unknowns for the symmetry NLP (thesis Chapter 4; docs/theory/symmetry.md)."""

from __future__ import annotations

import enum
import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitopt.periodic.gait import Gait, require_gait
from gaitopt.periodic.settings import GaitError
from gaitopt.periodic.shooting import (
    ShootingSystem,
)


class SymmetryTarget(enum.Enum):
    """Which symmetry the prosthetic foot must restore."""

    INTERLEG = "interleg"
    """Equal inter-leg angles at the two heel strikes of the stride."""
    PERIOD = "period"
    """Equal step periods of the two steps."""

    @property
    def other(self) -> "SymmetryTarget":
        return SymmetryTarget.PERIOD if self is SymmetryTarget.INTERLEG else SymmetryTarget.INTERLEG


class Objective(enum.Enum):
    """What the symmetry solve optimises when it has freedom left."""

    NOMINAL = "nominal"
    """Closest to the problem's prosthetic foot: sum of squared relative changes (default)."""
    STABILITY = "stability"
    """Largest stability margin 1 - spectral radius of the stride."""
    SPEED = "speed"
    """Fastest walking: largest mean speed (stride length over stride period)."""
    OTHER = "other"
    """Smallest asymmetry of the other kind (squared difference)."""


@dataclass(frozen=True)
class Asymmetry:
    """Per-leg descriptors of a stride and their differences and ratios (see module doc).

    Dicts are keyed by leg name.  `*_difference` = first leg - second leg,
    `*_ratio` = second leg / first leg, of the problem's legs.
    """

    legs: tuple[str, str]
    interleg_angle: dict
    step_period: dict
    step_length: dict
    spectral_radius: float

    def _pair(self, values: dict) -> tuple[float, float]:
        return values[self.legs[0]], values[self.legs[1]]

    @property
    def interleg_difference(self) -> float:
        a, b = self._pair(self.interleg_angle)
        return a - b

    @property
    def interleg_ratio(self) -> float:
        a, b = self._pair(self.interleg_angle)
        return b / a

    @property
    def period_difference(self) -> float:
        a, b = self._pair(self.step_period)
        return a - b

    @property
    def period_ratio(self) -> float:
        a, b = self._pair(self.step_period)
        return b / a

    @property
    def length_difference(self) -> float:
        a, b = self._pair(self.step_length)
        return a - b

    @property
    def length_ratio(self) -> float:
        a, b = self._pair(self.step_length)
        return b / a

    def difference(self, target: SymmetryTarget) -> float:
        return self.interleg_difference if target is SymmetryTarget.INTERLEG else self.period_difference

    def to_dict(self) -> dict:
        return {"legs": list(self.legs), "interleg_angle": self.interleg_angle, "step_period": self.step_period,
                "step_length": self.step_length, "interleg_difference": self.interleg_difference,
                "interleg_ratio": self.interleg_ratio, "period_difference": self.period_difference,
                "period_ratio": self.period_ratio, "length_difference": self.length_difference,
                "length_ratio": self.length_ratio, "spectral_radius": self.spectral_radius}


def asymmetry(gait: Gait) -> Asymmetry:
    """The asymmetry of a converged gait with an even number of steps (means per stance leg)."""
    require_gait(gait, "asymmetry(gait)")
    if not gait.converged:
        raise GaitError(f"asymmetry of an unconverged gait: {gait.reason}")
    names = tuple(leg.name for leg in gait.problem.legs)
    steps = gait.steps
    if gait.problem.identical_legs and len(steps) % 2:   # an outside trial: it spoke of steps only
        raise GaitError(f"asymmetry compares the two legs' steps: this walker's legs are identical and its gait "
                        f"has {len(steps)} step{'s' if len(steps) > 1 else ''} (solve an even period, e.g. "
                        "period=2, to compare its steps)")
    if len(steps) % 2:
        raise GaitError(f"asymmetry needs an even number of steps, the gait has {len(steps)}")
    per_leg = {name: {"interleg_angle": [], "step_period": [], "step_length": []} for name in names}
    for k, step in enumerate(steps):
        row = per_leg[step.stance_leg]
        row["interleg_angle"].append(steps[k - 1].interleg_angle)  # the strike that starts this stance
        row["step_period"].append(step.step_period)
        row["step_length"].append(step.step_length)
    mean = {name: {key: float(np.mean(values)) for key, values in row.items()} for name, row in per_leg.items()}
    return Asymmetry(names, {n: mean[n]["interleg_angle"] for n in names},
                     {n: mean[n]["step_period"] for n in names},
                     {n: mean[n]["step_length"] for n in names}, gait.spectral_radius)


def symmetry_expression(system: ShootingSystem, target: SymmetryTarget):
    """c(z, p) of `target` on a shooting system (symbolic): first leg minus second leg."""
    d = system.descriptor_expressions
    plan = system.plan
    values = {0: [], 1: []}
    for k, step in enumerate(plan):
        if target is SymmetryTarget.PERIOD:
            values[step.stance].append(d[0, k])
        else:
            values[step.stance].append(d[1, k - 1])
    if not values[0] or not values[1]:
        raise GaitError("a symmetry needs both legs as stance leg in the period")
    return sum(values[0]) / len(values[0]) - sum(values[1]) / len(values[1])


@functools.lru_cache(maxsize=128)
def symmetry_function(system: ShootingSystem, target: SymmetryTarget) -> ca.Function:
    """c(z, p) of a symmetry as a function (its derivatives: `_symmetry_terms`)."""
    c = symmetry_expression(system, target)
    return ca.Function(f"symmetry_{target.value}", [system.z_symbol, system.p_symbol], [c],
                       ["z", "p"], ["c"])


def speed_expression(system: ShootingSystem):
    """Mean walking speed of the period: total step length over total duration (m/s)."""
    d = system.descriptor_expressions
    return ca.sum2(d[2, :]) / ca.sum2(d[0, :])
