"""Validation of a problem file's tables against the key tables: each value's
type and range, the feet's shapes against the leg, and the lumped legs derived
from a [person] table (docs/problem-files.md)."""

from __future__ import annotations

import copy
from typing import Any

from gaitopt.model.anthropometry import (
    TABLE_4_1_PROSTHESIS_MASS,
    AnthropometryError,
    Segments,
    Walker,
    from_segments,
    interpolated,
    plausibility,
)
from gaitopt.model.feet import (
    FOOT_CLASSES,
    ArcFoot,
    Foot,
    PointFoot,
    RolloverFoot,
    end_heights,
    steepest_tangent,
)
from gaitopt.model.key_paths import suggest
from gaitopt.model.keys import (
    EXTENT_KEYS,
    FOOT_KEYS,
    FOOT_KIND_KEY,
    PERSON_KEYS,
    PROSTHESIS_KEYS,
    RADIUS_KEYS,
    RENAMED,
    SEGMENT_KEYS,
    Key,
    ProblemError,
    toml_value,
)
from gaitopt.model.segment_tables import Sex, segment_table, segments_from_height
from gaitopt.model.shapes import QUARTER_TURN, FootKind


def check_table(source: str, prefix: str, table: Any, keys: tuple[Key, ...],
                 subtables: tuple[str, ...] = ()) -> dict[str, Any]:
    """Validate one table against its keys; returns the converted values."""
    if not isinstance(table, dict):
        raise ProblemError(source, f"'{prefix}' must be a table", prefix)
    names = {k.name for k in keys}
    for name in table:
        if name not in names and name not in subtables:
            where = f"{prefix}.{name}" if prefix else name
            allowed = sorted(names | set(subtables))
            full = [f"{prefix}.{a}" if prefix else a for a in allowed]
            raise ProblemError(source, f"unknown key '{where}'{suggest(where, full)}; "
                               f"allowed here: {', '.join(allowed)}", where)
    values = {}
    for key in keys:
        where = f"{prefix}.{key.name}" if prefix else key.name
        if key.name in table:
            values[key.name] = key.check(source, where, table[key.name])
        elif key.required:
            raise ProblemError(source, f"missing key '{where}': {key.doc} "
                               f"Must be {key.allowed()}" + (f" ({key.unit})" if key.unit else ""),
                               where)
        else:
            values[key.name] = key.default
    return values


def check_foot(source: str, prefix: str, table: Any, leg_length: float) -> Foot:
    """A foot table validated against its kind's keys (none: a point foot), its shape checked against the leg."""
    if table is None:
        return PointFoot()
    if not isinstance(table, dict):
        raise ProblemError(source, f"'{prefix}' must be a table", prefix)
    kind_value = FOOT_KIND_KEY.check(source, f"{prefix}.kind", table.get("kind", "point"))
    kind = FootKind(kind_value)
    keys = (FOOT_KIND_KEY,) + FOOT_KEYS[kind]
    names = {key.name for key in keys}
    for name in table:   # a key of another kind of foot (in a file): say so
        kinds = [other.value for other in FootKind if any(key.name == name for key in FOOT_KEYS[other])]
        if name not in names and kinds:
            allowed = f"its keys: {', '.join(sorted(names))}" if len(names) > 1 else "its only key is kind"
            article = "an" if kinds[0][0] in "aeiou" else "a"
            raise ProblemError(source, f"key '{prefix}.{name}' belongs to {article} {' or '.join(kinds)} foot, and "
                               f"this foot is {toml_value(kind_value)} ({allowed}); remove the key or give another kind",
                               f"{prefix}.{name}")
    values = check_table(source, prefix, table, keys)
    values.pop("kind")
    foot = FOOT_CLASSES[kind](**values)
    check_foot_shape(source, prefix, foot, leg_length)
    return foot


def check_foot_shape(source: str, prefix: str, foot: Foot, leg_length: float) -> None:
    """Cross-key checks: a shape that the walker's geometry can carry."""
    if isinstance(foot, RolloverFoot):
        if foot.midfoot_length == 0:
            for name in ("midfoot_gain", "midfoot_vertex_offset", "midfoot_centre"):
                if getattr(foot, name) != 0:
                    raise ProblemError(
                        source, f"key '{prefix}.{name}' = {getattr(foot, name)!r}: must be 0 when "
                        f"{prefix}.midfoot_length = 0 (without a midfoot the hindfoot and forefoot "
                        "meet with zero slope under the ankle)", f"{prefix}.{name}")
        else:
            if foot.midfoot_gain <= 0:
                raise ProblemError(source, f"key '{prefix}.midfoot_gain' = {foot.midfoot_gain!r}: "
                                   f"must be > 0 when {prefix}.midfoot_length > 0 (m)",
                                   f"{prefix}.midfoot_gain")
            if abs(foot.midfoot_centre) > foot.midfoot_length / 2:
                raise ProblemError(
                    source, f"key '{prefix}.midfoot_centre' = {foot.midfoot_centre!r}: must lie "
                    f"within +-midfoot_length/2 = +-{foot.midfoot_length / 2:g} m, so that the "
                    "ankle is on the midfoot (eq 3.2)", f"{prefix}.midfoot_centre")
    if isinstance(foot, ArcFoot):
        for name in ("hindfoot_arc", "forefoot_arc"):
            arc = getattr(foot, name)
            if arc >= QUARTER_TURN * foot.radius:
                raise ProblemError(
                    source, f"key '{prefix}.{name}' = {arc!r}: the arc must be shorter than a "
                    f"quarter circle, pi R / 2 = {QUARTER_TURN * foot.radius:.6g} m", f"{prefix}.{name}")
    for end, height in end_heights(foot).items():
        if height >= leg_length:
            key = EXTENT_KEYS[foot.kind][end]
            where = f"{prefix}.{key}"
            raise ProblemError(
                source, f"key '{where}' = {getattr(foot, key)!r}: the roll-over shape's {end} end "
                f"rises {height:.4g} m above the ankle, past the hip (leg length {leg_length:g} m); "
                f"allowed: a {key} that keeps the shape below the hip", where)
    if steepest_tangent(foot) >= QUARTER_TURN - 1e-6:
        raise ProblemError(source, f"the roll-over shape of '{prefix}' turns vertical at its end; "
                           "allowed: tangent angles below 90 deg", prefix)


def check_table_4_1_prosthesis(source: str, prosthesis: dict, prefix: str) -> None:
    """Table 4.1's interpolated persons wear its 1.4 kg prosthesis (the thesis interpolates
    their ratios nu and gamma): another prosthesis mass, or its centre of mass or radius of
    gyration, would be ignored, so it is refused."""
    mass = prosthesis.get("prosthesis_mass")
    if mass is not None and mass != TABLE_4_1_PROSTHESIS_MASS:
        raise ProblemError(source, f"key '{prefix}prosthesis_mass' = {mass!r}: with person.interpolate the prosthetic "
                           f"leg is Table 4.1's, with its {TABLE_4_1_PROSTHESIS_MASS:g} kg prosthesis (interpolated "
                           "in nu and gamma); give that mass, or the person's segments or height for another "
                           "prosthesis", f"{prefix}prosthesis_mass")
    for key in ("prosthesis_com_height", "prosthesis_radius_of_gyration"):
        if prosthesis.get(key) is not None:
            raise ProblemError(source, f"key '{prefix}{key}': not with person.interpolate (Table 4.1's "
                               "prosthetic leg is interpolated as a whole); remove it", f"{prefix}{key}")


def person_walker(source: str, values: dict, prosthesis: dict | None, written=(),
                  prosthesis_leg: str = "") -> tuple[Walker, list[str]]:
    """The lumped walker of a validated [person] table (`written`: the keys the file gives;
    `prosthesis_leg`: the prosthetic leg's key prefix) by its route (height and a table,
    thesis Table 4.1 interpolated, or segment data) and what about it is implausible."""
    given = [k for k in SEGMENT_KEYS + RADIUS_KEYS if values[k] is not None]
    route = "height" if values["height"] is not None else "interpolate" if values["interpolate"] else "segments"
    if route != "height":
        for key in ("table", "sex"):
            if key in written:
                raise ProblemError(source, f"key 'person.{key}': only with person.height (the segment table "
                                   "route)", f"person.{key}")
    if route != "segments" and given:
        why = ("derived from person.height and person.table" if route == "height"
               else "not with person.interpolate (the tabulated persons give the segments)")
        raise ProblemError(source, f"key 'person.{given[0]}': {why}; remove it", f"person.{given[0]}")
    if route == "height" and values["interpolate"]:
        raise ProblemError(source, "key 'person.interpolate': not with person.height", "person.interpolate")
    extra = prosthesis or {}
    try:
        if route == "interpolate":
            check_table_4_1_prosthesis(source, extra, prosthesis_leg)
            return interpolated(values["mass"], prosthesis is not None), []
        derived: tuple = ()
        if route == "height":
            try:
                sex = Sex(values["sex"]) if values["sex"] else None
                table = segment_table(values["table"], sex)
            except ValueError as error:
                raise ProblemError(source, str(error), "person.sex") from None
            found = segments_from_height(values["height"], values["mass"], table)
            values = dict(values, **{k: d.value for k, d in found.items()})
            derived = tuple(found.values())
        missing = [k for k in SEGMENT_KEYS if values[k] is None]
        if missing:
            raise ProblemError(source, f"missing key 'person.{missing[0]}': segment data, person.height (with "
                               "a segment table) or person.interpolate = \"table_4_1\" is needed",
                               f"person.{missing[0]}")
        radii = [values[k] is not None for k in RADIUS_KEYS]
        if any(radii) and not all(radii):
            key = RADIUS_KEYS[radii.index(False)]
            raise ProblemError(source, f"missing key 'person.{key}': give all three radii of gyration or none "
                               "(none: point-mass legs)", f"person.{key}")
        segments = Segments(**{k: values[k] for k in ("mass",) + SEGMENT_KEYS + RADIUS_KEYS})
        walker = from_segments(segments, extra.get("prosthesis_mass"), extra.get("prosthesis_com_height"),
                               extra.get("prosthesis_radius_of_gyration"), derived, prosthesis_leg)
        return walker, plausibility(segments, extra.get("prosthesis_mass"), extra.get("prosthesis_com_height"))
    except AnthropometryError as error:
        raise ProblemError(source, str(error), error.key) from None
    except ArithmeticError:
        raise ProblemError(source, "the [person] values are too large to compute with (overflow); allowed: "
                           "values of a physical person", "person") from None


def lumped_from_person(source: str, raw: dict) -> tuple[dict, Walker, tuple[str, ...]]:
    """The lumped problem dict of a file with a [person] table (see `anthropometry`), the
    lumped walker, and what about the person is implausible."""
    person = raw["person"]
    for old, new in RENAMED.items():
        if isinstance(person, dict) and old.split(".")[1] in person:
            raise ProblemError(source, f"key '{old}': renamed; write '{new}'", old)
    values = check_table(source, "person", person, PERSON_KEYS)
    if raw.get("hip_mass") is not None:
        raise ProblemError(source, "key 'hip_mass': derived from [person] (body mass minus both "
                           "physiological legs); remove it", "hip_mass")
    layout = "leg" if "leg" in raw else "legs"
    tables = {"leg": raw["leg"]} if layout == "leg" else raw.get("legs", {})
    if not isinstance(tables, dict):
        raise ProblemError(source, f"'{layout}' must be a table", layout)
    prosthesis = {}
    for name, table in tables.items():
        prefix = "leg" if layout == "leg" else f"legs.{name}"
        if not isinstance(table, dict):
            raise ProblemError(source, f"'{prefix}' must be a table", prefix)
        for key in ("mass", "length", "com_from_ankle", "inertia", "radius_of_gyration"):
            if key in table:
                raise ProblemError(source, f"key '{prefix}.{key}': derived from [person]; remove it",
                                   f"{prefix}.{key}")
        extra = check_table(source, prefix, table, PROSTHESIS_KEYS, subtables=("foot",))
        if extra["prosthesis_mass"] is not None:
            prosthesis[name] = extra
        else:
            for key in ("prosthesis_com_height", "prosthesis_radius_of_gyration"):
                if extra[key] is not None:
                    raise ProblemError(source, f"key '{prefix}.{key}' needs '{prefix}.prosthesis_mass'",
                                       f"{prefix}.{key}")
    if prosthesis and layout == "leg":
        raise ProblemError(source, "key 'leg.prosthesis_mass': [leg] is both legs; an amputee has two leg tables, "
                           "[legs.physiological] and [legs.prosthetic] (with prosthesis_mass)", "leg.prosthesis_mass")
    if len(prosthesis) > 1:
        raise ProblemError(source, "only one leg can be prosthetic (has prosthesis_mass)", "legs")
    walker, implausible = person_walker(source, values, next(iter(prosthesis.values()), None), set(person),
                                        "".join(f"legs.{name}." for name in prosthesis))
    lumped = copy.deepcopy({k: v for k, v in raw.items() if k != "person"})
    lumped["hip_mass"] = walker.hip_mass
    for name, table in tables.items():
        leg = {k: v for k, v in table.items() if k not in [key.name for key in PROSTHESIS_KEYS]}
        leg.update((walker.prosthetic if name in prosthesis else walker.physiological).keys())
        if layout == "leg":
            lumped["leg"] = leg
        else:
            lumped["legs"][name] = leg
    return lumped, walker, tuple(implausible)
