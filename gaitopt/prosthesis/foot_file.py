"""Fitted feet written as files gaitopt reads back: a keel problem file (`fit-foot --out`,
read by `load_keel` and `fit-foot`: the input's geometry, the design stage's catalogue
materials and its thickness of every element, `element_thickness`), and a walker
problem on a fitted roll-over shape (`rollover --problem`, read by `gaitopt.load`).
Floats are written as repr, so that they read back exactly."""

from __future__ import annotations

import json
import math

import numpy as np

from gaitopt.prosthesis.foot_fit import DesignStage, FootDesign
from gaitopt.prosthesis.keel import MATERIALS, PART_KEYS, KeelProblem


def toml_value(value) -> str:
    """One TOML value: a string, boolean, number or (nested) list of them."""
    if isinstance(value, str):
        return json.dumps(value)       # a JSON string is a TOML basic string
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        if not math.isfinite(value):
            raise ValueError(f"{value} has no place in a foot file")
        return repr(float(value))       # repr round-trips a float exactly
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {type(value).__name__}")


def fitted_foot_toml(problem: KeelProblem, design: FootDesign, stage: DesignStage | None = None) -> str:
    """The foot of `stage` (default: the design's last) as a keel problem file."""
    stage = stage or design.stages[-1]
    keel = problem.keel
    unknown = [m for m in stage.materials.values() if m not in problem.materials]
    if unknown:
        raise ValueError(f"stage '{stage.name}' has no catalogue material for every part ({unknown[0]}): "
                         "write a stage after 'catalogue materials'")
    lines = [f"# {problem.name}: the '{stage.name}' design of gaitopt fit-foot, from {problem.source}.",
             f"# Deflection curve RMS {stage.rms * 1e3:.2f} mm from the {len(design.targets)} targets; "
             f"mass {stage.mass:.3f} kg.",
             f"name = {toml_value(problem.name + ' (fitted)')}",
             f"clamp = {toml_value([float(v) for v in problem.tables['clamp']])}"]
    if problem.materials_path != MATERIALS.resolve():
        lines.append(f"materials = {toml_value(str(problem.materials_path))}")
    for k, table in enumerate(problem.tables["parts"]):
        part = keel.parts[k]
        written = {key: table[key] for key in PART_KEYS if key in table and key not in ("thickness",
                                                                                    "element_thickness")}
        written["material"] = stage.materials[part.name]
        written["element_thickness"] = stage.thickness[keel.part_elements[k]]
        lines += ["", "[[parts]]"] + [f"{key} = {toml_value(written[key])}" for key in PART_KEYS if key in written]
    if problem.fit:
        lines += ["", "[fit]"] + [f"{key} = {toml_value(value)}" for key, value in problem.fit.items()]
    return "\n".join(lines) + "\n"


def toml_document(raw: dict, prefix: str = "") -> str:
    """A problem's tables (nested dicts of values) as TOML: each table's values, then its subtables."""
    values = {k: v for k, v in raw.items() if not isinstance(v, dict)}
    lines = [f"[{prefix}]"] if prefix and values else []
    lines += [f"{key} = {toml_value(value)}" for key, value in values.items()]
    for key, table in raw.items():
        if isinstance(table, dict):
            lines += ["", toml_document(table, f"{prefix}.{key}" if prefix else key).rstrip("\n")]
    return "\n".join(lines).lstrip("\n") + "\n"


def walker_toml(raw: dict, foot: dict, leg: str | None, header: str) -> str:
    """A walker problem (`raw`, a problem's tables) with the foot of `leg` (both feet of a
    [leg] walker when None) replaced by `foot`, with a comment `header` on top."""
    import copy

    raw = copy.deepcopy(raw)
    if leg is None:
        raw["leg"]["foot"] = dict(foot)
    else:
        raw["legs"][leg]["foot"] = dict(foot)
    comment = "".join(f"# {line}\n" for line in header.splitlines())
    return comment + toml_document(raw)
