"""The prosthetic parameters a symmetry solve varies (`--vary`): their bounds, their
values in a problem, and the walker's parameter vector as a symbolic function of
them (docs/theory/symmetry.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from gaitopt.model.anthropometry import PROSTHESIS_COM_FRACTION
from gaitopt.model.key_paths import KeyPath, suggest
from gaitopt.model.keys import ProblemError
from gaitopt.model.problem import Problem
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
}


@dataclass(frozen=True)
class DesignParameter:
    """A varied parameter: its problem key, value in the problem, bounds and scale (SI)."""

    name: str          # as in --vary, e.g. "prosthetic.foot.gain"
    problem_key: str   # dotted problem-file key, e.g. "legs.prosthetic.foot.gain"
    nominal: float
    lower: float
    upper: float

    @property
    def scale(self) -> float:
        return max(abs(self.nominal), 0.01)


def design_parameters(problem: Problem, names, bounds: dict | None = None) -> tuple[DesignParameter, ...]:
    """Validate the --vary names against a problem: a prosthetic-side foot key, or
    the prosthesis' mass / centre-of-mass height of a [person] problem."""
    bounds = bounds or {}
    legs = {leg.name: leg for leg in problem.legs}
    out = []
    for raw_name in names:
        try:
            parts = KeyPath.leg_relative(raw_name)
        except ValueError:
            parts = ()
        name = ".".join(parts)
        leg = legs.get(parts[0]) if parts else None
        if parts and leg is None and len(parts) in (2, 3):
            raise ProblemError(problem.source, f"--vary '{raw_name}': no leg '{parts[0]}'; legs are "
                               f"{', '.join(legs)}")
        if leg is None or len(parts) not in (2, 3) or (len(parts) == 3 and parts[1] != "foot"):
            raise ProblemError(problem.source, f"--vary '{raw_name}': name a leg's foot key "
                               f"(<leg>.foot.<key>) or <leg>.prosthesis_mass / prosthesis_com_height; "
                               f"legs are {', '.join(legs)}")
        key = parts[-1]
        if len(parts) == 3:
            if key not in leg.foot.PARAMETERS:
                keys = (f"has keys {', '.join(leg.foot.PARAMETERS)}" if leg.foot.PARAMETERS else
                        "has no parameters to vary")
                raise ProblemError(problem.source, f"--vary '{raw_name}': the {leg.name} foot "
                                   f"({leg.foot.kind.value}) {keys}")
            nominal = float(getattr(leg.foot, key))
        else:
            table = problem.raw.get("legs", {}).get(leg.name, {})
            if key not in ("prosthesis_mass", "prosthesis_com_height") and "prosthesis_mass" in table:
                raise ProblemError(problem.source, f"--vary '{raw_name}': '{key}' cannot be varied; a leg's "
                                   f"varied keys are its foot's and prosthesis_mass, prosthesis_com_height"
                                   + suggest(f"{leg.name}.{key}", [f"{leg.name}.prosthesis_mass",
                                                                  f"{leg.name}.prosthesis_com_height"]))
            if key not in ("prosthesis_mass", "prosthesis_com_height") or "prosthesis_mass" not in table:
                raise ProblemError(problem.source, f"--vary '{raw_name}': only a prosthetic leg of a "
                                   "[person] problem has prosthesis_mass and prosthesis_com_height")
            nominal = _prosthesis(problem, leg.name)[key]
        lower, upper = bounds.get(raw_name, bounds.get(name, DEFAULT_BOUNDS.get(key, (-math.inf, math.inf))))
        if not lower < upper:
            raise ProblemError(problem.source, f"bounds of '{raw_name}': {lower} .. {upper} is empty")
        out.append(DesignParameter(name, problem_key(problem, name), nominal, float(lower), float(upper)))
    if len({p.name for p in out}) != len(out):
        raise ProblemError(problem.source, "--vary names a parameter twice")
    return tuple(out)


def _prosthesis(problem: Problem, leg: str) -> dict:
    """The prosthesis' mass and centre-of-mass height, and the thigh's mass and moment."""
    table = problem.raw["legs"][leg]
    person = problem.raw["person"]
    mass = float(table["prosthesis_mass"])
    height = table.get("prosthesis_com_height")
    if height is None:
        if "calf_com_height" not in person:
            raise ProblemError(problem.source, "varying the prosthesis needs segment data in [person]")
        height = PROSTHESIS_COM_FRACTION * float(person["calf_com_height"])
    lumped = next(l for l in problem.legs if l.name == leg)
    return {"prosthesis_mass": mass, "prosthesis_com_height": float(height),
            "thigh_mass": lumped.mass - mass, "thigh_moment": lumped.mass * lumped.com_from_ankle - mass * height}


def parameter_expression(problem: Problem, design: tuple[DesignParameter, ...], v):
    """p(v): the parameter vector with the design parameters set to v (CasADi or numbers)."""
    names = parameter_names(problem)
    base = parameter_vector(problem)
    entries = [base[i] for i in range(len(base))]
    prosthesis = {}
    for i, d in enumerate(design):
        if d.name.split(".")[1] == "foot":
            entries[names.index(d.name)] = v[i]
        else:
            prosthesis.setdefault(d.name.split(".")[0], {})[d.name.split(".")[1]] = v[i]
    for leg, values in prosthesis.items():
        known = _prosthesis(problem, leg)
        m_p = values.get("prosthesis_mass", known["prosthesis_mass"])
        h_p = values.get("prosthesis_com_height", known["prosthesis_com_height"])
        mass = known["thigh_mass"] + m_p
        entries[names.index(f"{leg}.mass")] = mass
        entries[names.index(f"{leg}.com_from_ankle")] = (known["thigh_moment"] + m_p * h_p) / mass
    return ca.vertcat(*entries)


def problem_at(problem: Problem, design: tuple[DesignParameter, ...], values) -> Problem:
    """The problem with the design parameters set to `values` (validated)."""
    return problem.with_values({d.problem_key: float(x) for d, x in zip(design, values)})


def getattr_dotted(problem: Problem, name: str) -> float:
    """A leg's foot or prosthesis value by its --vary name, e.g. "prosthetic.foot.gain"."""
    parts = KeyPath.leg_relative(name)
    leg = next(l for l in problem.legs if l.name == parts[0])
    if parts[1] == "foot":
        return float(getattr(leg.foot, parts[2]))
    return _prosthesis(problem, leg.name)[parts[1]]


def problem_key(problem: Problem, name: str) -> str:
    """The problem-file key of a --vary name: `legs.<leg>...` for a problem with [legs],
    `leg....` for one with identical legs."""
    return str(KeyPath.of_leg(problem.raw, name))
