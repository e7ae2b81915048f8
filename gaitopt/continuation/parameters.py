"""Continuation parameters: any numeric key of a problem, a derived quantity
(mass and length ratios, the prosthetic foot's values), or a multiple of
several keys, as one typed object that reads and sets it (docs/theory/continuation.md)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from gaitopt.model.key_paths import KeyPath, known_paths, suggest_key
from gaitopt.model.keys import PERSON_KEYS, RENAMED, ProblemError
from gaitopt.model.problem import Problem
from gaitopt.periodic.shooting import parameter_names, parameter_vector

DERIVED = {
    "mass_ratio": "mu = m_H / m: the hip mass changes, the leg masses stay",
    "length_ratio": "beta = b / a of the first leg: its centre of mass moves along it, the leg length stays "
                    "(a = L / (1 + beta)); the second leg's distance b from the hip keeps the legs' ratio gamma",
    "rollover_length": "the horizontal hindfoot and forefoot lengths of three-parabola feet, together",
}


@dataclass(frozen=True)
class Direct:
    """p[index] = value (a key in SI units)."""

    index: int

    def entry(self, p, value: float) -> tuple[float, float]:
        """(p[index], d p[index] / d value) at `value`, given the base vector p."""
        return value, 1.0

    def value_of(self, p) -> float:
        return float(p[self.index])


@dataclass(frozen=True)
class Degrees:
    """p[index] = value in radians (the slope, given in degrees)."""

    index: int

    def entry(self, p, value: float) -> tuple[float, float]:
        return math.radians(value), math.pi / 180

    def value_of(self, p) -> float:
        return math.degrees(p[self.index])


@dataclass(frozen=True)
class Multiple:
    """p[index] = value * p[of]: a mass ratio (the hip mass in leg masses)."""

    index: int
    of: int

    def entry(self, p, value: float) -> tuple[float, float]:
        return value * p[self.of], p[self.of]

    def value_of(self, p) -> float:
        return float(p[self.index] / p[self.of])


@dataclass(frozen=True)
class LengthRatio:
    """p[index] = p[length] / (1 + value): the centre of mass at a = L / (1 + beta),
    beta = b / a the length ratio."""

    index: int
    length: int

    def entry(self, p, value: float) -> tuple[float, float]:
        return p[self.length] / (1 + value), -p[self.length] / (1 + value) ** 2

    def value_of(self, p) -> float:
        return float(p[self.length] / p[self.index] - 1)


@dataclass(frozen=True, eq=False)
class Rederived:
    """Any other numeric key (a person's mass or height, segment data, a prosthesis'
    mass, a radius of gyration): the walker re-derived from the problem file at each
    value, every entry of p it moves set, dp/dvalue by central differences (exact up to
    rounding for the linear and quadratic maps of masses, lengths and inertias)."""

    key: str
    base: Problem

    def problem_at(self, value: float) -> Problem:
        return self.base.with_values({self.key: float(value)})

    @functools.cached_property
    def base_vector(self) -> np.ndarray:
        return parameter_vector(self.base)

    def vector(self, p, value: float) -> tuple[np.ndarray, np.ndarray]:
        change, dp = self._change(float(value))
        return np.asarray(p, dtype=float) + change, dp.copy()

    @functools.lru_cache(maxsize=4)  # noqa: B019  (one parameter per continuation; the corrector asks again)
    def _change(self, value: float) -> tuple[np.ndarray, np.ndarray]:
        """(p(value) - p(base), dp/dvalue): three validated re-derivations, once per value."""
        step = 1e-4 * max(abs(value), 1e-2)
        at = parameter_vector(self.problem_at(value))
        try:
            up = parameter_vector(self.problem_at(value + step))
        except ProblemError:   # the value is the upper edge of the valid ones: one-sided below
            return at - self.base_vector, (at - parameter_vector(self.problem_at(value - step))) / step
        try:
            down = parameter_vector(self.problem_at(value - step))
        except ProblemError:   # the lower edge (a radius of gyration of 0): one-sided above
            return at - self.base_vector, (up - at) / step
        return at - self.base_vector, (up - down) / (2 * step)

    def value_of(self, problem: Problem) -> float:
        return key_value(problem, self.key)


@dataclass(frozen=True)
class UpperFollows:
    """The second leg's centre of mass as the first leg's length ratio beta changes: its
    distance from the hip b2 = gamma b1 keeps the legs' ratio gamma (Table 4.1's), so
    p[index] = p[length] - gamma p[lead_length] beta / (1 + beta)."""

    index: int
    length: int
    lead_length: int
    gamma: float

    def entry(self, p, value: float) -> tuple[float, float]:
        b1 = p[self.lead_length] * value / (1 + value)
        return p[self.length] - self.gamma * b1, -self.gamma * p[self.lead_length] / (1 + value) ** 2


Entry = Direct | Degrees | Multiple | LengthRatio | UpperFollows | Rederived
"""How a continuation parameter sets one entry of the parameter vector."""


def key_value(problem: Problem, key: str) -> float:
    """A numeric key's value in a problem: as the file gives it, or the default it
    derives (a prosthesis' centre-of-mass height or radius of gyration)."""
    path = KeyPath.parse(key)
    node = problem.raw
    for part in path.parts:
        node = node.get(part) if isinstance(node, dict) else None
    if isinstance(node, (int, float)) and not isinstance(node, bool):
        return float(node)
    leg = next((leg for leg in problem.legs if path.leg in (leg.name, "leg")), None)
    if leg is not None and path.in_leg in ("inertia", "radius_of_gyration") and problem.person is None:
        return leg.inertia if path.in_leg == "inertia" else (leg.inertia / leg.mass) ** 0.5
    prosthesis = problem.person.prosthesis if problem.person is not None else None
    if prosthesis is not None and path.in_leg in prosthesis.keys():
        return prosthesis.keys()[path.in_leg]
    if path.parts[0] == "person" and "height" in problem.raw.get("person", {}):
        raise ProblemError(problem.source, f"'{key}': derived from person.height and person.table; vary "
                           "person.height or person.mass")
    known = str(key) in known_paths(problem.raw)   # a key of this layout that the file leaves out
    raise ProblemError(problem.source, f"'{key}': this problem has no numeric value of it"
                       f"{'' if known else suggest_key(str(key), problem.raw, numeric=True)}")


@dataclass(frozen=True)
class ContinuationParameter:
    """A scalar parameter: how its value sets the problem and the parameter vector.

    `entries` are the entries of `parameter_vector` it sets (`Direct`, `Degrees`,
    `Multiple`, `LengthRatio`), one per problem key in `keys`.
    """

    name: str
    description: str
    keys: tuple[str, ...]
    entries: tuple[Entry, ...]
    lumped: bool = False
    """Set on the lumped equivalent of a [person] problem (the ratios: hip mass and centre
    of mass as keys)."""

    def overrides(self, base: Problem, value: float) -> dict:
        p = parameter_vector(base)
        out = {}
        for key, entry in zip(self.keys, self.entries):
            # Problem keys are SI except the slope, which the file gives in degrees.
            out[key] = float(value) if isinstance(entry, Degrees) else float(entry.entry(p, value)[0])
        return out

    def problem_at(self, base: Problem, value: float) -> Problem:
        if isinstance(self.entries[0], Rederived):
            return base.with_values({self.name: float(value)})
        return (base.lumped() if self.lumped else base).with_values(self.overrides(base, value))

    def vector(self, base_p: np.ndarray, value: float) -> tuple[np.ndarray, np.ndarray]:
        """(p(value), dp/dvalue)."""
        if isinstance(self.entries[0], Rederived):
            return self.entries[0].vector(base_p, value)
        p, dp = base_p.copy(), np.zeros_like(base_p)
        for entry in self.entries:
            p[entry.index], dp[entry.index] = entry.entry(base_p, value)
        return p, dp

    def value(self, problem: Problem) -> float:
        """The parameter's value in a problem."""
        if isinstance(self.entries[0], Rederived):
            return self.entries[0].value_of(problem)
        return self.entries[0].value_of(parameter_vector(problem))


REDERIVED_IN_LEG = ("prosthesis_mass", "prosthesis_com_height", "prosthesis_radius_of_gyration",
                    "radius_of_gyration")


def _rederived(problem: Problem, name: str) -> ContinuationParameter | None:
    """A parameter through which the walker is re-derived (`Rederived`), checked at its
    value in the problem; None for a key of the parameter vector itself."""
    try:
        key = KeyPath.parse(name)
    except ValueError:
        return None
    if name in RENAMED:
        raise ProblemError(problem.source, f"--param '{name}': renamed; write '{RENAMED[name]}'")
    in_leg = key.in_leg
    if key.leg not in (None, "leg") and key.leg not in [leg.name for leg in problem.legs]:
        return None  # no such leg: named by the general route below
    person_key = next((k for k in PERSON_KEYS if key.parts[0] == "person" and key.parts[1:] == (k.name,)), None)
    if key.parts[0] == "person" and person_key is None:
        table = problem.raw.get("person") or {}
        given = [f"person.{k.name}" for k in PERSON_KEYS if k.type is float and k.name in table]
        raise ProblemError(problem.source, f"--param '{name}': not a person key"
                           f"{suggest_key(name, problem.raw, numeric=True)}; "
                           + (f"this file's: {', '.join(given)}" if given else "this problem has no [person]"))
    if person_key is not None and person_key.type is not float:
        raise ProblemError(problem.source, f"--param '{name}': not a number ({person_key.allowed()})")
    if problem.person is not None and (in_leg in ("mass", "length", "com_from_ankle", "inertia")
                                       or name == "hip_mass"):
        raise ProblemError(problem.source, f"--param '{name}': derived from [person]; continue a person.* "
                           "key, the prosthesis' keys or mass_ratio / length_ratio")
    if key.parts[0] != "person" and in_leg not in REDERIVED_IN_LEG:
        return None
    entry = Rederived(name, problem)
    try:
        entry.problem_at(entry.value_of(problem))
    except ProblemError as error:
        reason = error.reason if error.reason.startswith(f"'{name}'") else f"'{name}': {error.reason}"
        raise ProblemError(problem.source, f"--param {reason}") from None
    return ContinuationParameter(name, name, (name,), (entry,))


def continuation_parameter(problem: Problem, name: str) -> ContinuationParameter:
    """The parameter `name`: a problem key (dotted) or one of `DERIVED`."""
    if not isinstance(name, str):
        raise TypeError(f"the continued parameter is a key, e.g. 'slope_deg' or 'legs.prosthetic.foot.gain', "
                        f"not {name!r}")
    names = parameter_names(problem)
    legs = problem.legs
    identical = "leg" in problem.raw
    person = problem.person is not None

    if name == "mass_ratio":
        return ContinuationParameter(name, DERIVED[name], ("hip_mass",),
                                     (Multiple(names.index("hip_mass"), names.index(legs[0].name + ".mass")),),
                                     lumped=person)
    if name == "length_ratio" and person:
        return replace(continuation_parameter(problem.lumped(), name), lumped=True)
    rederived = _rederived(problem, name)
    if rederived is not None:
        return rederived
    if name == "length_ratio":
        first, second = legs
        entries = [LengthRatio(names.index(f"{first.name}.com_from_ankle"), names.index(f"{first.name}.length"))]
        if identical:
            entries.append(LengthRatio(names.index(f"{second.name}.com_from_ankle"),
                                       names.index(f"{second.name}.length")))
        else:
            gamma = (second.length - second.com_from_ankle) / (first.length - first.com_from_ankle)
            entries.append(UpperFollows(names.index(f"{second.name}.com_from_ankle"),
                                        names.index(f"{second.name}.length"), names.index(f"{first.name}.length"),
                                        gamma))
        keys = (("leg.com_from_ankle",) * 2 if identical
                else tuple(f"legs.{leg.name}.com_from_ankle" for leg in legs))
        return ContinuationParameter(name, DERIVED[name], keys, tuple(entries))
    if name == "rollover_length":
        keys, entries = [], []
        for leg in legs:
            prefix = "leg" if identical else f"legs.{leg.name}"
            for part in ("hindfoot_length", "forefoot_length"):
                column = f"{leg.name}.foot.{part}"
                if column not in names:
                    raise ProblemError(problem.source, "rollover_length needs three-parabola (rollover) feet")
                keys.append(f"{prefix}.foot.{part}")
                entries.append(Direct(names.index(column)))
        return ContinuationParameter(name, DERIVED[name], tuple(keys), tuple(entries))
    if name == "slope_deg":
        return ContinuationParameter(name, "slope (deg)", ("slope_deg",), (Degrees(names.index("slope")),))
    if name in ("gravity", "hip_mass"):
        return ContinuationParameter(name, name, (name,), (Direct(names.index(name)),))
    try:
        key = KeyPath.parse(name)
    except ValueError:
        key = None
    if key is None or key.leg is None:
        if name in known_paths(problem.raw):   # a key of the file all the same: say why it is not one
            raise ProblemError(problem.source, f"--param '{name}': a problem key, but not one a continuation "
                               "varies (a real number of the walker); use slope_deg, hip_mass, gravity, a leg or "
                               "foot key, or " + ", ".join(DERIVED))
        raise ProblemError(problem.source, f"--param '{name}': not a continuation parameter"
                           f"{suggest_key(name, problem.raw, DERIVED, numeric=True)}; use a numeric "
                           "problem key (slope_deg, hip_mass, gravity, a leg or foot key) or "
                           + ", ".join(DERIVED))
    leg_names = [leg.name for leg in legs]

    def numeric_keys(leg_name: str) -> str:
        # A person's legs are derived: their keys a continuation varies are the foot's and the
        # prosthesis' (re-derived), not the lumped mass, length, centre of mass or inertia.
        keys = [n.split(".", 1)[1] for n in names if n.startswith(leg_name + ".")
                and not (person and n.split(".", 1)[1] in ("mass", "length", "com_from_ankle", "inertia"))]
        prefix = "leg." if identical else f"legs.{leg_name}."
        keys += [k[len(prefix):] for k in known_paths(problem.raw, numeric=True)
                 if k.startswith(prefix) and k[len(prefix):] in REDERIVED_IN_LEG]
        return ", ".join(keys)

    if key.leg != "leg" and identical:
        if f"{leg_names[0]}.{key.in_leg}" not in names:   # no such key under [leg] either: no suggestion
            raise ProblemError(problem.source, f"--param '{name}': this problem's legs are identical ([leg]), "
                               f"and '{key.in_leg}' is not a numeric key of its legs (numeric keys: "
                               f"{numeric_keys(leg_names[0])})")
        raise ProblemError(problem.source, f"--param '{name}': this problem's legs are identical ([leg]): "
                           f"name the key 'leg.{key.in_leg}'")
    if key.leg != "leg" and key.leg not in leg_names:
        raise ProblemError(problem.source, f"--param '{name}': no leg '{key.leg}'; legs are {', '.join(leg_names)}")
    if key.leg == "leg" and not identical:
        raise ProblemError(problem.source, f"--param '{name}': this problem's legs differ: name the leg, "
                           + " or ".join(f"'legs.{n}.{key.in_leg}'" for n in leg_names))
    entries = []
    rest = key.in_leg
    for leg_name in (leg_names if key.leg == "leg" else [key.leg]):
        column = f"{leg_name}.{rest}"
        leg = legs[leg_names.index(leg_name)]
        if column not in names and rest.startswith("foot.") and not leg.foot.PARAMETERS:
            raise ProblemError(problem.source, f"--param '{name}': the {leg_name} foot is a "
                               f"{leg.foot.kind.value} foot, which has no parameters to continue")
        if column not in names:
            raise ProblemError(problem.source, f"--param '{name}': '{rest}' is not a numeric key of this "
                               f"problem's legs{suggest_key(name, problem.raw, numeric=True)} (numeric keys: "
                               f"{numeric_keys(leg_name)})")
        entries.append(Direct(names.index(column)))
    return ContinuationParameter(name, name, (name,) * len(entries), tuple(entries))


def refused_value(parameter: ContinuationParameter, problem: Problem, value: float) -> str | None:
    """Why `parameter` cannot take `value` in `problem` (the key's own rule; a ratio or a
    re-derived key names the key it sets), or None if it can."""
    try:
        parameter.problem_at(problem, value)
    except ProblemError as error:
        name = parameter.name
        through = f"{name} = {value:g} sets " if error.key and error.key != name else ""
        return f"{through}{error.reason}"
    return None
