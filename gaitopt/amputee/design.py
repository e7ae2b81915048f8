"""The prosthetic parameters a symmetry solve varies (`--vary`): their bounds, their
values in a problem, and the walker's parameter vector as a symbolic function of
them (docs/theory/symmetry.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from gaitopt.model.anthropometry import prosthetic_leg
from gaitopt.model.key_paths import KeyPath, known_paths, suggest, suggest_key
from gaitopt.model.keys import FOOT_KEYS, PROSTHESIS_KEYS, Key, ProblemError
from gaitopt.model.problem import Problem
from gaitopt.model.shapes import QUARTER_TURN
from gaitopt.periodic.shooting import (
    parameter_names,
    parameter_vector,
)

# Default bounds of varied foot and prosthesis keys (SI): wide physical ranges.
DEFAULT_BOUNDS = {
    "gain": (0.2, 10.0),
    "vertex_offset": (-0.08, 0.08),
    "hindfoot_arc": (0.0, 0.12),
    "forefoot_arc": (0.02, 0.30),
    "radius": (0.05, 2.0),
    "prosthesis_mass": (0.3, 6.0),
    "prosthesis_com_height": (0.05, 0.6),
    "prosthesis_radius_of_gyration": (0.0, 0.3),
}


@dataclass(frozen=True)
class DesignParameter:
    """A varied parameter: its problem key, value in the problem, bounds and scale (SI)."""

    name: str          # the problem-file key, e.g. "legs.prosthetic.foot.gain"
    leg: str           # the leg it belongs to, e.g. "prosthetic"
    in_leg: str        # the key within the leg, e.g. "foot.gain" or "prosthesis_mass"
    nominal: float
    lower: float
    upper: float

    @property
    def scale(self) -> float:
        return max(abs(self.nominal), 0.01)

    @property
    def is_foot(self) -> bool:
        return self.in_leg.startswith("foot.")

    @property
    def key(self) -> str:
        """The key's last part ("gain", "prosthesis_mass")."""
        return self.in_leg.rsplit(".", 1)[-1]


def full_key(problem: Problem, name: str) -> KeyPath:
    """The leg key `name` as a problem file writes it, or a ProblemError naming the full
    key when `name` is a short form (one key namespace: a file's key is the key everywhere)."""
    try:
        key = KeyPath.parse(name)
    except ValueError:
        raise ProblemError(problem.source, f"'{name}': not a dotted problem key") from None
    if key.leg is not None:
        return key
    legs = [leg.name for leg in problem.legs]
    pattern = " or ".join(f"'legs.{n}.<key>'" for n in legs) if "legs" in problem.raw else "'leg.<key>'"
    if name in known_paths(problem.raw):
        raise ProblemError(problem.source, f"'{name}': not a leg's key; the varied keys are a leg's foot keys "
                           f"and the prosthesis' ({pattern})")
    raise ProblemError(problem.source, f"'{name}': not a full problem key{suggest_key(name, problem.raw)}; name a "
                       f"leg's key as the problem file does, {pattern}")


def design_parameters(problem: Problem, names, bounds: dict | None = None) -> tuple[DesignParameter, ...]:
    """Validate the --vary keys against a problem: a leg's foot key, or the prosthesis'
    mass, centre-of-mass height or radius of gyration of a [person] problem."""
    bounds = bounds or {}
    legs = {leg.name: leg for leg in problem.legs}
    out = []
    for raw_name in names:
        key = full_key(problem, raw_name)
        if key.leg == "leg" and not problem.identical_legs:   # it named the first leg, silently
            raise ProblemError(problem.source, f"varied key '{raw_name}': this problem's legs differ: name the "
                               "leg, " + " or ".join(f"'legs.{leg}.{key.in_leg}'" for leg in legs))
        leg_name = key.leg if key.leg != "leg" else problem.legs[0].name
        leg = legs.get(leg_name)
        if leg is None:
            raise ProblemError(problem.source, f"varied key '{raw_name}': no leg '{leg_name}'; legs are "
                               f"{', '.join(legs)}")
        parts = key.in_leg.split(".")
        if len(parts) == 2 and parts[0] == "foot":
            if parts[1] not in leg.foot.PARAMETERS:
                keys = (f"has keys {', '.join(leg.foot.PARAMETERS)}" if leg.foot.PARAMETERS else
                        "has no parameters to vary")
                raise ProblemError(problem.source, f"varied key '{raw_name}': the {leg.name} foot "
                                   f"({leg.foot.kind.value}) {keys}")
            nominal = float(getattr(leg.foot, parts[1]))
        elif len(parts) == 1 and parts[0] in PROSTHESIS_VARIED and _is_prosthetic(problem, leg.name):
            if parts[0] == "prosthesis_radius_of_gyration" and not problem.person.segments.has_inertia:
                raise ProblemError(problem.source, f"varied key '{raw_name}': this person's legs are point masses "
                                   "(no radii of gyration in [person])")
            nominal = _prosthesis(problem, leg.name)[parts[0]]
        else:
            allowed = [f"{key.parts[0]}.{leg.name}.{k}" for k in PROSTHESIS_VARIED] if _is_prosthetic(
                problem, leg.name) else []
            raise ProblemError(problem.source, f"varied key '{raw_name}': cannot be varied; a leg's varied keys "
                               "are its foot's and, for the prosthetic leg of a [person] problem, "
                               + ", ".join(PROSTHESIS_VARIED) + suggest(str(key), allowed))
        lower, upper = bounds.get(raw_name, DEFAULT_BOUNDS.get(parts[-1], (-math.inf, math.inf)))
        if parts == ["foot", "radius"]:
            # An arc foot's arcs must stay shorter than a quarter circle (pi R / 2) as R varies.
            arcs = [float(getattr(leg.foot, k)) for k in ("hindfoot_arc", "forefoot_arc")
                    if raw_name.rsplit(".", 1)[0] + "." + k not in names]   # a varied arc moves with R
            least = max(arcs, default=0.0) / QUARTER_TURN
            if raw_name not in bounds:
                lower = max(lower, least * (1 + 1e-6))
            elif lower <= least:
                raise ProblemError(problem.source, f"bounds of '{raw_name}': a radius of {lower:g} m makes the "
                                   f"{max(arcs):g} m arc longer than a quarter circle (pi R / 2); the radius must "
                                   f"exceed {least:.4g} m")
        if not lower < upper:
            raise ProblemError(problem.source, f"bounds of '{raw_name}': {lower} .. {upper} is empty")
        rule = _key_rule(leg, parts)
        for bound in (lower, upper):
            if math.isfinite(bound) and not rule.admits(bound):
                raise ProblemError(problem.source, f"bounds of '{raw_name}': {bound:g} is outside the key's range; "
                                   f"it must be {rule.allowed()}" + (f" ({rule.unit})" if rule.unit else ""))
        out.append(DesignParameter(str(key), leg.name, key.in_leg, nominal, float(lower), float(upper)))
    if len({p.name for p in out}) != len(out):
        raise ProblemError(problem.source, "the varied keys name a parameter twice")
    for name in bounds:
        if name not in {p.name for p in out}:
            varied = [p.name for p in out]
            close = [v for v in varied if v.endswith("." + name)]
            hint = f" (did you mean '{close[0]}'?)" if close else suggest(name, varied)
            raise ProblemError(problem.source, f"bounds of '{name}': not a varied parameter{hint}; "
                               f"varied: {', '.join(varied)}")
    return tuple(out)


def _key_rule(leg, parts) -> Key:
    """The key table entry of a varied leg key (its unit and range)."""
    keys = FOOT_KEYS[leg.foot.kind] if parts[0] == "foot" else PROSTHESIS_KEYS
    return next(k for k in keys if k.name == parts[-1])


PROSTHESIS_VARIED = ("prosthesis_mass", "prosthesis_com_height", "prosthesis_radius_of_gyration")


def _is_prosthetic(problem: Problem, leg: str) -> bool:
    return "prosthesis_mass" in problem.raw.get("legs", {}).get(leg, {})


def _prosthesis(problem: Problem, leg: str) -> dict:
    """The prosthesis' mass, centre-of-mass height and radius of gyration as the problem has them."""
    if problem.person.prosthesis is None:
        raise ProblemError(problem.source, "varying the prosthesis needs segment data or height in [person]")
    return problem.person.prosthesis.keys()


def parameter_expression(problem: Problem, design: tuple[DesignParameter, ...], v):
    """p(v): the parameter vector with the design parameters set to v (CasADi or numbers)."""
    names = parameter_names(problem)
    base = parameter_vector(problem)
    entries = [base[i] for i in range(len(base))]
    prosthesis = {}
    for i, d in enumerate(design):
        if d.is_foot:
            entries[names.index(f"{d.leg}.{d.in_leg}")] = v[i]
        else:
            prosthesis.setdefault(d.leg, {})[d.key] = v[i]
    for leg, values in prosthesis.items():
        known = {**_prosthesis(problem, leg), **values}
        mass, com, inertia = prosthetic_leg(problem.person.segments, known["prosthesis_mass"],
                                            known["prosthesis_com_height"], known["prosthesis_radius_of_gyration"])
        entries[names.index(f"{leg}.mass")] = mass
        entries[names.index(f"{leg}.com_from_ankle")] = com
        entries[names.index(f"{leg}.inertia")] = inertia
    return ca.vertcat(*entries)


def problem_at(problem: Problem, design: tuple[DesignParameter, ...], values) -> Problem:
    """The problem with the design parameters set to `values` (validated)."""
    return problem.with_values({d.name: float(x) for d, x in zip(design, values)})


def design_value(problem: Problem, name: str) -> float:
    """A leg's foot or prosthesis value by its key, e.g. "legs.prosthetic.foot.gain"."""
    d = design_parameters(problem, (name,))[0]
    return d.nominal
