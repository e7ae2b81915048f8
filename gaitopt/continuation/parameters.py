"""Continuation parameters: any numeric key of a problem, a derived quantity
(mass and length ratios, the prosthetic foot's values), or a multiple of
several keys, as one typed object that reads and sets it (docs/theory/continuation.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitopt.model.keys import ProblemError
from gaitopt.model.problem import Problem
from gaitopt.periodic.shooting import parameter_names, parameter_vector

DERIVED = {
    "mass_ratio": "mu = m_H / m: the hip mass changes, the leg masses stay",
    "length_ratio": "beta = b / a: the centre of mass moves along the leg, the leg length stays "
                    "(a = L / (1 + beta))",
    "rollover_length": "the horizontal hindfoot and forefoot lengths of three-parabola feet, together",
}


@dataclass(frozen=True)
class ContinuationParameter:
    """A scalar parameter: how its value sets the problem and the parameter vector.

    `entries` lists (index into `parameter_vector`, kind) pairs; `kind` is
    "value" (p_i = value), "degrees" (p_i = value in rad), "times:<i>"
    (p_i = value * p_i of the base problem's entry <i>) or "ratio:<i>"
    (p_i = p_<i> / (1 + value), with p_<i> a leg length).
    """

    name: str
    description: str
    keys: tuple[str, ...]
    entries: tuple[tuple[int, str], ...]

    def overrides(self, base: Problem, value: float) -> dict:
        p = parameter_vector(base)
        out = {}
        for key, (index, kind) in zip(self.keys, self.entries):
            # Problem keys are SI except the slope, which the file gives in degrees.
            out[key] = float(value) if kind == "degrees" else float(self._entry(p, index, kind, value)[0])
        return out

    def problem_at(self, base: Problem, value: float) -> Problem:
        return base.with_values(self.overrides(base, value))

    def vector(self, base_p: np.ndarray, value: float) -> tuple[np.ndarray, np.ndarray]:
        """(p(value), dp/dvalue)."""
        p, dp = base_p.copy(), np.zeros_like(base_p)
        for index, kind in self.entries:
            p[index], dp[index] = self._entry(base_p, index, kind, value)
        return p, dp

    @staticmethod
    def _entry(p, index, kind, value):
        if kind == "value":
            return value, 1.0
        if kind == "degrees":
            return math.radians(value), math.pi / 180
        name, _, ref = kind.partition(":")
        ref = int(ref)
        if name == "times":
            return value * p[ref], p[ref]
        if name == "ratio":
            return p[ref] / (1 + value), -p[ref] / (1 + value) ** 2
        raise ValueError(kind)

    def value(self, problem: Problem) -> float:
        """The parameter's value in a problem."""
        p = parameter_vector(problem)
        index, kind = self.entries[0]
        if kind == "value":
            return float(p[index])
        if kind == "degrees":
            return math.degrees(p[index])
        name, _, ref = kind.partition(":")
        if name == "times":
            return float(p[index] / p[int(ref)])
        return float(p[int(ref)] / p[index] - 1)


def continuation_parameter(problem: Problem, name: str) -> ContinuationParameter:
    """The parameter `name`: a problem key (dotted) or one of `DERIVED`."""
    names = parameter_names(problem)
    legs = problem.legs
    identical = "leg" in problem.raw

    def leg_prefixes(key_prefix):
        if key_prefix == "leg":
            return [leg.name for leg in legs]
        return [key_prefix.split(".", 1)[1]]

    if name == "mass_ratio":
        return ContinuationParameter(name, DERIVED[name], ("hip_mass",),
                                     ((names.index("hip_mass"), f"times:{names.index(legs[0].name + '.mass')}"),))
    if name == "length_ratio":
        keys, entries = [], []
        for leg_key, leg in ((("leg" if identical else f"legs.{leg.name}"), leg) for leg in legs):
            if leg_key in keys and identical:
                continue
            keys.append(f"{leg_key}.com_from_ankle" if identical else f"legs.{leg.name}.com_from_ankle")
            entries.append((names.index(f"{leg.name}.com_from_ankle"), f"ratio:{names.index(leg.name + '.length')}"))
        if identical:
            entries.append((names.index(f"{legs[1].name}.com_from_ankle"),
                            f"ratio:{names.index(legs[1].name + '.length')}"))
            keys = keys[:1] * 2
        return ContinuationParameter(name, DERIVED[name], tuple(keys), tuple(entries))
    if name == "rollover_length":
        keys, entries = [], []
        for leg in legs:
            prefix = "leg" if identical else f"legs.{leg.name}"
            for part in ("hindfoot_length", "forefoot_length"):
                column = f"{leg.name}.foot.{part}"
                if column not in names:
                    raise ProblemError(problem.source, "rollover_length needs three-parabola (rollover) feet")
                keys.append(f"{prefix}.foot.{part}")
                entries.append((names.index(column), "value"))
        return ContinuationParameter(name, DERIVED[name], tuple(keys), tuple(entries))
    if name == "slope_deg":
        return ContinuationParameter(name, "slope (deg)", ("slope_deg",), ((names.index("slope"), "degrees"),))
    if name in ("gravity", "hip_mass"):
        return ContinuationParameter(name, name, (name,), ((names.index(name), "value"),))
    parts = name.split(".")
    if parts[0] == "leg" and len(parts) >= 2:
        prefix, rest = "leg", ".".join(parts[1:])
    elif parts[0] == "legs" and len(parts) >= 3:
        prefix, rest = ".".join(parts[:2]), ".".join(parts[2:])
    else:
        raise ProblemError(problem.source, f"--param '{name}': not a continuation parameter; use a numeric "
                           "problem key (slope_deg, hip_mass, gravity, a leg or foot key) or "
                           + ", ".join(DERIVED))
    entries = []
    for leg_name in leg_prefixes(prefix):
        column = f"{leg_name}.{rest}"
        if column not in names:
            raise ProblemError(problem.source, f"--param '{name}': '{rest}' is not a numeric key of this "
                               f"problem's legs (numeric keys: {', '.join(n.split('.', 1)[1] for n in names if n.startswith(leg_name + '.'))})")
        entries.append((names.index(column), "value"))
    return ContinuationParameter(name, name, (name,) * len(entries), tuple(entries))
