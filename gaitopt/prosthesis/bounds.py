"""Fitted design values that ended at a bound of the keel fit (`foot_fit.fit_stiffness`):
a fit that wants to go beyond its bounds has not found the foot it was asked for."""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Bound(enum.Enum):
    LOWER = "lower"
    UPPER = "upper"


class DesignVariable(enum.Enum):
    """What a fit varies: a part's (or component's) Young's modulus, an element's thickness."""

    MODULUS = "modulus"
    THICKNESS = "thickness"


AT_BOUND = 1e-4
"""A fitted value within this fraction of a bound's value (0.01 %: microns of thickness) ended
at it.  Ipopt leaves a variable at an active bound within mu / z of it, its barrier parameter
over its multiplier, which for a weakly active bound is up to about 1e-6 relative; a
value off its bound ends where the fit's gradient vanishes, far from it."""


@dataclass(frozen=True)
class BoundHit:
    """A fitted design value that ended at one of its bounds: the fit wanted to go further."""

    variable: DesignVariable
    name: str                    # the component (modulus) or the part (thickness)
    element: int | None          # the element's index within its part, heel end first (thickness)
    value: float                 # Pa or m
    bound: Bound
    limit: float                 # the bound's value (Pa or m)

    def describe(self) -> str:
        """'rear_spring modulus 0.001 GPa: at the lower bound 0.001 GPa'."""
        if self.variable is DesignVariable.MODULUS:
            return (f"{self.name} modulus {self.value / 1e9:.4g} GPa: at the {self.bound.value} bound "
                    f"{self.limit / 1e9:g} GPa")
        return (f"{self.name} element {self.element} thickness {self.value * 1e3:.4g} mm: at the "
                f"{self.bound.value} bound {self.limit * 1e3:g} mm")

    def to_dict(self) -> dict:
        return {"variable": self.variable.value, "name": self.name, "element": self.element, "value": self.value,
                "bound": self.bound.value, "limit": self.limit}


def bound_hits(variable: DesignVariable, names, elements, values, bounds) -> tuple[BoundHit, ...]:
    """The `values` (SI) that ended at `bounds` (SI, both > 0 as a foot file requires)."""
    hits = []
    for name, element, value in zip(names, elements, values):
        for bound, limit in zip(Bound, bounds):
            if abs(value - limit) <= AT_BOUND * abs(limit):
                hits.append(BoundHit(variable, name, element, float(value), bound, float(limit)))
    return tuple(hits)
