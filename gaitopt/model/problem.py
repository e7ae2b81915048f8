"""Problem files: TOML in, validated frozen dataclasses out.

A problem file describes one walker on one slope.  Every key, with its unit,
default and allowed range, is declared once in the tables below (`TOP_KEYS`,
`LEG_KEYS`, `FOOT_KEYS`); validation, `--set` overrides and the key reference
all read these tables.  Values are SI inside gaitopt; the only exception at the
file boundary is the slope, given in degrees as `slope_deg`.

Two layouts are accepted:

* `[leg]` with a `[leg.foot]` table: both legs identical (named "left" and
  "right" in outputs);
* `[legs.<name>]` for each of exactly two legs, each with its own
  `[legs.<name>.foot]`: different legs, named as the file names them.

Bad input raises `ProblemError`, whose message names the file, the key, the
value and what is allowed.
"""

from __future__ import annotations

import copy
import difflib
import enum
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from gaitopt.model.anthropometry import (
    COM_LIMIT,
    AnthropometryError,
    Segments,
    Walker,
    from_segments,
    interpolated,
    plausibility,
)
from gaitopt.model.feet import (
    FOOT_CLASSES,
    QUARTER_TURN,
    ArcFoot,
    Foot,
    FootKind,
    PointFoot,
    RolloverFoot,
    end_heights,
    steepest_tangent,
)

# The key that sets each end's extent, for messages about a shape that is too long.
_EXTENT_KEYS = {
    FootKind.ROLLOVER: {"heel": "hindfoot_length", "toe": "forefoot_length"},
    FootKind.PARABOLA: {"heel": "hindfoot_arc", "toe": "forefoot_arc"},
    FootKind.ARC: {"heel": "hindfoot_arc", "toe": "forefoot_arc"},
}


class ProblemError(ValueError):
    """A problem file, or an override of one, that cannot be accepted."""

    def __init__(self, source: str, message: str, key: str | None = None):
        self.source, self.key, self.reason = source, key, message
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{message}")


_REQUIRED = object()


class ContactModel(enum.Enum):
    """How the stance foot meets the slope (problem key `model`)."""

    ROLLING = "rolling"
    PIVOTS = "pivots"


class PivotImpact(enum.Enum):
    """The impact at a new pivot of the pivot model (problem key `pivot_impact`)."""

    RIGID = "rigid"    # impulse-momentum balance of the rigid walker
    THESIS = "thesis"  # assumption A4: the swing leg keeps its angular velocity


@dataclass(frozen=True)
class Key:
    """One problem-file key: its type, unit, default and allowed range."""

    name: str
    unit: str
    doc: str
    default: Any = _REQUIRED
    type: type = float
    low: float | None = None
    low_open: bool = False
    high: float | None = None
    high_open: bool = False
    choices: tuple[str, ...] | None = None

    @property
    def required(self) -> bool:
        return self.default is _REQUIRED

    def allowed(self) -> str:
        """What is allowed, in words (for messages and the key reference)."""
        if self.choices:
            return "one of " + ", ".join(f'"{c}"' for c in self.choices)
        if self.type is str:
            return "a string"
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {self.high:g}")
        what = "a number" if self.type is float else "an integer"
        return what + (" " + " and ".join(parts) if parts else "")

    def check(self, source: str, path: str, value: Any) -> Any:
        """The value converted to this key's type, or a ProblemError."""
        def fail():
            raise ProblemError(source, f"key '{path}' = {value!r}: must be {self.allowed()}"
                               + (f" ({self.unit})" if self.unit else ""), path)

        if self.type is str:
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                fail()
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail()
        if self.type is int and not isinstance(value, int):
            fail()
        number = self.type(value)
        if not math.isfinite(number):
            fail()
        if self.low is not None and (number < self.low or (self.low_open and number == self.low)):
            fail()
        if self.high is not None and (number > self.high or (self.high_open and number == self.high)):
            fail()
        return number


# ---------------------------------------------------------------------------
# The one table of keys
# ---------------------------------------------------------------------------

TOP_KEYS: tuple[Key, ...] = (
    Key("name", "", "Name shown in outputs.", default=None, type=str),
    Key("gravity", "m/s^2", "Gravitational acceleration.", default=9.81, low=0, low_open=True),
    Key("slope_deg", "deg", "Downhill slope of the walking surface.", low=0, high=45, high_open=True),
    Key("hip_mass", "kg", "Point mass at the hip (upper body); derived instead when the file has a "
        "[person] table.", default=None, low=0, low_open=True),
    Key("first_stance", "", "Name of the leg that is stance in the first step "
        "(default: the first leg in the file; 'left' for [leg]).", default=None, type=str),
    Key("friction_coefficient", "", "Coefficient of static friction between foot and slope; when "
        "given, continuation reports where the friction the gait needs exceeds it (default: not "
        "checked).", default=None, low=0, low_open=True),
    Key("model", "", "The contact model: exact rolling of the roll-over shapes, or the thesis' "
        "discrete pivot points (Sections 3.2.2-3.3.5).", default="rolling", type=str,
        choices=("rolling", "pivots")),
    Key("pivots", "", "With model = \"pivots\": the number e of pivot points on each roll-over "
        "shape, equally spaced in arc length from heel S1 to toe S4.", default=3000, type=int,
        low=2, high=200000),
    Key("pivot_impact", "", "With model = \"pivots\": the impact at each new pivot; \"rigid\": "
        "the rigid-body impulse balance, \"thesis\": assumption A4, the swing leg keeps its "
        "angular velocity.", default="rigid", type=str, choices=("rigid", "thesis")),
)

LEG_KEYS: tuple[Key, ...] = (
    Key("mass", "kg", "Mass of the leg, a point mass at its centre of mass.", low=0, low_open=True),
    Key("length", "m", "Leg length, ankle to hip.", low=0, low_open=True),
    Key("com_from_ankle", "m", "Distance a from the ankle to the leg's centre of mass "
        f"(0 <= a <= {COM_LIMIT:g} length: a leg with its mass at the hip has no inertia to swing with, "
        "and one with its mass within 1 % of the hip swings too fast for the model's time scales).", low=0),
)

PERSON_KEYS: tuple[Key, ...] = (
    Key("interpolate", "", "Instead of segment data: interpolate the tabulated persons of thesis "
        "Table 4.1 at total_mass (in the derived ratios, as the thesis does for Table 5.3).",
        default=None, type=str, choices=("table_4_1",)),
    Key("total_mass", "kg", "The person's total mass.", low=0, low_open=True),
    Key("leg_length", "m", "Leg length, floor (ankle) to hip.", default=None, low=0, low_open=True),
    Key("thigh_mass", "kg", "Thigh mass.", default=None, low=0, low_open=True),
    Key("thigh_com_height", "m", "Height of the thigh's centre of mass above the floor.", default=None, low=0),
    Key("calf_mass", "kg", "Calf (shank) mass.", default=None, low=0, low_open=True),
    Key("calf_com_height", "m", "Height of the calf's centre of mass above the floor.", default=None, low=0),
    Key("foot_mass", "kg", "Foot mass.", default=None, low=0, low_open=True),
    Key("foot_com_height", "m", "Height of the foot's centre of mass above the floor.", default=None, low=0),
)
SEGMENT_KEYS = ("leg_length", "thigh_mass", "thigh_com_height", "calf_mass", "calf_com_height",
                "foot_mass", "foot_com_height")

PROSTHESIS_KEYS: tuple[Key, ...] = (
    Key("prosthesis_mass", "kg", "With [person]: this leg is the thigh plus a prosthetic lower leg of "
        "this mass.", default=None, low=0, low_open=True),
    Key("prosthesis_com_height", "m", "Height of the prosthetic lower leg's centre of mass (default: "
        "0.7385 x the calf's, the rule behind thesis Table 4.1).", default=None, low=0),
)

FOOT_KIND_KEY = Key("kind", "", "Roll-over shape family.", default="point", type=str,
                    choices=tuple(k.value for k in FootKind))

FOOT_KEYS: dict[FootKind, tuple[Key, ...]] = {
    FootKind.POINT: (),
    FootKind.ROLLOVER: (
        Key("hindfoot_gain", "m", "Gain r_h of the hindfoot parabola (vertex radius r_h/2).",
            low=0, low_open=True),
        Key("midfoot_gain", "m", "Gain r_m of the midfoot parabola; 0 exactly when "
            "midfoot_length = 0.", default=0.0, low=0),
        Key("forefoot_gain", "m", "Gain r_f of the forefoot parabola.", low=0, low_open=True),
        Key("hindfoot_length", "m", "Horizontal extent L_h of the hindfoot, S1 to S2.", low=0),
        Key("midfoot_length", "m", "Horizontal extent L_m of the midfoot, S2 to S3.",
            default=0.0, low=0),
        Key("forefoot_length", "m", "Horizontal extent L_f of the forefoot, S3 to S4.", low=0),
        Key("midfoot_vertex_offset", "m", "Horizontal position h of the midfoot parabola's "
            "vertex (eq 3.2); 0 when there is no midfoot.", default=0.0),
        Key("midfoot_centre", "m", "Horizontal position of the midfoot's centre relative to "
            "the ankle, so S2 = c - L_m/2 and S3 = c + L_m/2; |c| <= L_m/2 keeps the ankle "
            "on the midfoot as eq 3.2 requires.", default=0.0),
    ),
    FootKind.PARABOLA: (
        Key("gain", "m", "Gain r of the parabola (x - h)^2/r - h^2/r (eq 4.20).",
            low=0, low_open=True),
        Key("vertex_offset", "m", "Horizontal position h of the vertex relative to the "
            "ankle (eq 4.20).", default=0.0),
        Key("hindfoot_arc", "m", "Arc length Arc_h of the shape behind the ankle.", low=0),
        Key("forefoot_arc", "m", "Arc length Arc_f of the shape ahead of the ankle.", low=0),
    ),
    FootKind.ARC: (
        Key("radius", "m", "Radius R of the arc; its centre is on the leg axis at height R "
            "above the ankle.", low=0, low_open=True),
        Key("hindfoot_arc", "m", "Arc length behind the ankle (< pi R / 2).", low=0),
        Key("forefoot_arc", "m", "Arc length ahead of the ankle (< pi R / 2).", low=0),
    ),
}


def key_reference() -> list[tuple[str, Key]]:
    """Every key with its full dotted path pattern, in documentation order."""
    rows = [(k.name, k) for k in TOP_KEYS]
    rows += [(f"person.{k.name}", k) for k in PERSON_KEYS]
    rows += [(f"leg.{k.name}", k) for k in LEG_KEYS]
    rows += [(f"legs.<name>.{k.name}  (with [person])", k) for k in PROSTHESIS_KEYS]
    rows.append(("leg.foot.kind", FOOT_KIND_KEY))
    for kind, keys in FOOT_KEYS.items():
        rows += [(f"leg.foot.{k.name}  (kind = \"{kind.value}\")", k) for k in keys]
    return rows


# ---------------------------------------------------------------------------
# The validated problem
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Leg:
    """One leg: a rigid link from ankle to hip with a point mass on it."""

    name: str
    mass: float
    length: float
    com_from_ankle: float
    foot: Foot

    def same_body(self, other: "Leg") -> bool:
        """Equal in everything but the name."""
        return (self.mass, self.length, self.com_from_ankle, self.foot) == (
            other.mass, other.length, other.com_from_ankle, other.foot)


@dataclass(frozen=True)
class Problem:
    """One walker on one slope, validated.  Angles in rad, everything SI."""

    name: str
    gravity: float
    slope: float
    hip_mass: float
    legs: tuple[Leg, Leg]
    first_stance: int
    model: ContactModel = ContactModel.ROLLING
    friction_coefficient: float | None = None
    pivots: int = 3000
    pivot_impact: PivotImpact = PivotImpact.RIGID
    person: Walker | None = field(default=None, compare=False)
    source: str = ""
    raw: dict = field(default_factory=dict, compare=False, repr=False)
    implausible: tuple[str, ...] = field(default=(), compare=False, repr=False)
    """What about the [person] lies outside human ranges (`anthropometry.plausibility`)."""

    def warnings(self) -> list[str]:
        """One line for the user if the person is implausible (it still solves), else none."""
        if not self.implausible:
            return []
        return [f"'{self.name}': outside human ranges: " + "; ".join(self.implausible)]

    @property
    def slope_deg(self) -> float:
        return math.degrees(self.slope)

    @property
    def identical_legs(self) -> bool:
        return self.legs[0].same_body(self.legs[1])

    @property
    def total_mass(self) -> float:
        return self.hip_mass + self.legs[0].mass + self.legs[1].mass

    def with_foot(self, table: dict[str, Any], leg: str | None = None) -> "Problem":
        """A new problem with a leg's whole `foot` table replaced (both legs of a
        [leg] file, or the named leg of a [legs.<name>] file), validated."""
        raw = copy.deepcopy(self.raw)
        if "leg" in raw:
            if leg is not None:
                raise ProblemError(self.source, f"with_foot: '{self.name}' has identical legs; "
                                   "give no leg name")
            raw["leg"]["foot"] = dict(table)
        else:
            if leg not in raw["legs"]:
                raise ProblemError(self.source, f"with_foot: no leg {leg!r}; legs are "
                                   + ", ".join(raw["legs"]))
            raw["legs"][leg]["foot"] = dict(table)
        return from_dict(raw, source=self.source)

    def lumped(self) -> "Problem":
        """The same walker as a lumped problem: hip mass and each leg's mass, centre of
        mass and length as keys (a [person] problem resolved; others unchanged)."""
        if "person" not in self.raw:
            return self
        raw, _, _ = _lumped_from_person(self.source, self.raw)
        return from_dict(raw, source=self.source)

    def with_values(self, overrides: dict[str, Any]) -> "Problem":
        """A new problem with dotted keys set (validated like a file)."""
        raw = copy.deepcopy(self.raw)
        for path, value in overrides.items():
            set_dotted(raw, path, value, self.source)
        return from_dict(raw, source=self.source)


# ---------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------

def read_toml(path: str | Path, what: str = "problem file", allowed=None) -> dict:
    """A TOML file's tables, or a ProblemError naming the file: missing, unreadable,
    malformed, or (with `allowed`) a top-level key not in `allowed`."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ProblemError(source, f"no such {what}") from None
    except OSError as error:
        raise ProblemError(source, f"cannot read the {what} ({error.strerror or error})") from None
    except UnicodeDecodeError as error:
        raise ProblemError(source, f"the {what} is not UTF-8 text (byte {error.object[error.start]:#04x} at "
                           f"offset {error.start}); TOML files are UTF-8") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ProblemError(source, f"malformed TOML: {error}") from None
    unknown = sorted(set(raw) - set(allowed)) if allowed is not None else []
    if unknown:
        raise ProblemError(source, f"key '{unknown[0]}': unknown; allowed: {', '.join(sorted(allowed))}", unknown[0])
    return raw


def load(path: str | Path, overrides: dict[str, Any] | None = None) -> Problem:
    """Read and validate a problem file, applying `overrides` (dotted keys).  A name that
    is not a file, such as "goswami" or "feet/esar_1", is looked up among the shipped
    problems (`gaitopt.model.shipped`)."""
    from gaitopt.model.shipped import resolve

    path = resolve(path)
    source = str(path)
    raw = read_toml(path)
    raw.setdefault("name", path.stem)
    for key, value in (overrides or {}).items():
        set_dotted(raw, key, value, source)
    return from_dict(raw, source=source)


def loads(text: str, overrides: dict[str, Any] | None = None, source: str = "<string>") -> Problem:
    """Validate a problem given as TOML text."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ProblemError(source, f"malformed TOML: {error}") from None
    for key, value in (overrides or {}).items():
        set_dotted(raw, key, value, source)
    return from_dict(raw, source=source)


def parse_override(text: str, source: str = "--set") -> tuple[str, Any]:
    """Split 'KEY=VALUE'; VALUE is read as a TOML value, else as a bare string."""
    if "=" not in text:
        raise ProblemError(source, f"'{text}': expected KEY=VALUE, e.g. slope_deg=4")
    key, _, value = text.partition("=")
    key, value = key.strip(), value.strip()
    if not key:
        raise ProblemError(source, f"'{text}': the key is empty")
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value
    return key, parsed


def _suggest(name: str, candidates) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _known_paths(raw: dict) -> list[str]:
    """All dotted keys that this file's layout allows, for suggestions."""
    paths = [k.name for k in TOP_KEYS]
    prefixes = []
    if isinstance(raw.get("legs"), dict):
        prefixes = [f"legs.{name}" for name in raw["legs"]]
    else:
        prefixes = ["leg"]
    if isinstance(raw.get("person"), dict):
        paths += [f"person.{k.name}" for k in PERSON_KEYS]
    for prefix in prefixes:
        if isinstance(raw.get("person"), dict):
            paths += [f"{prefix}.{k.name}" for k in PROSTHESIS_KEYS]
        else:
            paths += [f"{prefix}.{k.name}" for k in LEG_KEYS]
        paths.append(f"{prefix}.foot.kind")
        for keys in FOOT_KEYS.values():
            paths += [f"{prefix}.foot.{k.name}" for k in keys]
    return sorted(set(paths))


def set_dotted(raw: dict, path: str, value: Any, source: str) -> None:
    known = _known_paths(raw)
    if path not in known:
        raise ProblemError(source, f"unknown key '{path}'{_suggest(path, known)}", path)
    parts = path.split(".")
    node = raw
    for part in parts[:-1]:
        child = node.get(part)
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ProblemError(source, f"key '{path}': '{part}' is not a table", path)
        node = child
    node[parts[-1]] = value


def _check_table(source: str, prefix: str, table: Any, keys: tuple[Key, ...],
                 subtables: tuple[str, ...] = ()) -> dict[str, Any]:
    """Validate one table against its keys; returns the converted values."""
    if not isinstance(table, dict):
        raise ProblemError(source, f"'{prefix}' must be a table", prefix)
    names = {k.name for k in keys}
    for name in table:
        if name not in names and name not in subtables:
            where = f"{prefix}.{name}" if prefix else name
            allowed = sorted(names | set(subtables))
            raise ProblemError(source, f"unknown key '{where}'{_suggest(name, allowed)}; "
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


def _check_foot(source: str, prefix: str, table: Any, leg_length: float) -> Foot:
    if table is None:
        return PointFoot()
    if not isinstance(table, dict):
        raise ProblemError(source, f"'{prefix}' must be a table", prefix)
    kind_value = FOOT_KIND_KEY.check(source, f"{prefix}.kind", table.get("kind", "point"))
    kind = FootKind(kind_value)
    keys = (FOOT_KIND_KEY,) + FOOT_KEYS[kind]
    values = _check_table(source, prefix, table, keys)
    values.pop("kind")
    foot = FOOT_CLASSES[kind](**values)
    _check_foot_shape(source, prefix, foot, leg_length)
    return foot


def _check_foot_shape(source: str, prefix: str, foot: Foot, leg_length: float) -> None:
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
            key = _EXTENT_KEYS[foot.kind][end]
            where = f"{prefix}.{key}"
            raise ProblemError(
                source, f"key '{where}' = {getattr(foot, key)!r}: the roll-over shape's {end} end "
                f"rises {height:.4g} m above the ankle, past the hip (leg length {leg_length:g} m); "
                f"allowed: a {key} that keeps the shape below the hip", where)
    if steepest_tangent(foot) >= QUARTER_TURN - 1e-6:
        raise ProblemError(source, f"the roll-over shape of '{prefix}' turns vertical at its end; "
                           "allowed: tangent angles below 90 deg", prefix)


def _check_leg(source: str, prefix: str, name: str, table: Any) -> Leg:
    values = _check_table(source, prefix, table, LEG_KEYS, subtables=("foot",))
    limit = COM_LIMIT * values["length"]
    if values["com_from_ankle"] > limit:
        raise ProblemError(
            source, f"key '{prefix}.com_from_ankle' = {values['com_from_ankle']!r}: must lie in [0, {COM_LIMIT:g} "
            f"length] = [0, {limit:g}] (m): with the leg's mass at (or within 1 % of) the hip the swing leg has "
            "(almost) no inertia about the hip and its motion is undetermined (or too fast to integrate)",
            f"{prefix}.com_from_ankle")
    foot = _check_foot(source, f"{prefix}.foot", table.get("foot"), values["length"])
    return Leg(name=name, foot=foot, **values)


def _lumped_from_person(source: str, raw: dict) -> tuple[dict, Walker, tuple[str, ...]]:
    """The lumped problem dict of a file with a [person] table (see `anthropometry`), the
    lumped walker, and what about the person is implausible."""
    values = _check_table(source, "person", raw["person"], PERSON_KEYS)
    if raw.get("hip_mass") is not None:
        raise ProblemError(source, "key 'hip_mass': derived from [person] (total mass minus both "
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
        for key in ("mass", "length", "com_from_ankle"):
            if key in table:
                raise ProblemError(source, f"key '{prefix}.{key}': derived from [person]; remove it",
                                   f"{prefix}.{key}")
        extra = _check_table(source, prefix, table, PROSTHESIS_KEYS, subtables=("foot",))
        if extra["prosthesis_mass"] is not None:
            prosthesis[name] = extra
        elif extra["prosthesis_com_height"] is not None:
            raise ProblemError(source, f"key '{prefix}.prosthesis_com_height' needs "
                               f"'{prefix}.prosthesis_mass'", f"{prefix}.prosthesis_com_height")
    if len(prosthesis) > 1:
        raise ProblemError(source, "only one leg can be prosthetic (has prosthesis_mass)", "legs")
    given = [k for k in SEGMENT_KEYS if values[k] is not None]
    try:
        if values["interpolate"]:
            if given:
                raise ProblemError(source, f"key 'person.{given[0]}': not with person.interpolate (the "
                                   "tabulated persons give the segments)", f"person.{given[0]}")
            walker = interpolated(values["total_mass"], bool(prosthesis))
            implausible = []
        else:
            missing = [k for k in SEGMENT_KEYS if values[k] is None]
            if missing:
                raise ProblemError(source, f"missing key 'person.{missing[0]}': segment data (or "
                                   "person.interpolate = \"table_4_1\") is needed", f"person.{missing[0]}")
            segments = Segments(**{k: values[k] for k in ("total_mass",) + SEGMENT_KEYS})
            extra = next(iter(prosthesis.values()), {})
            walker = from_segments(segments, extra.get("prosthesis_mass"), extra.get("prosthesis_com_height"))
            implausible = plausibility(segments, extra.get("prosthesis_mass"))
    except AnthropometryError as error:
        raise ProblemError(source, str(error), error.key) from None
    lumped = copy.deepcopy({k: v for k, v in raw.items() if k != "person"})
    lumped["hip_mass"] = walker.hip_mass
    for name, table in tables.items():
        mass, com, length = walker.prosthetic if name in prosthesis else walker.physiological
        leg = {k: v for k, v in table.items() if k not in ("prosthesis_mass", "prosthesis_com_height")}
        leg.update(mass=mass, com_from_ankle=com, length=length)
        if layout == "leg":
            lumped["leg"] = leg
        else:
            lumped["legs"][name] = leg
    return lumped, walker, tuple(implausible)


def from_dict(raw: dict, source: str = "") -> Problem:
    """Validate a problem given as a plain dict (the parsed TOML)."""
    raw = copy.deepcopy(raw)
    if "person" in raw:
        lumped, walker, implausible = _lumped_from_person(source, raw)
        problem = from_dict(lumped, source)
        return replace(problem, raw=raw, person=walker, implausible=implausible)
    top = {k: v for k, v in raw.items() if k not in ("leg", "legs")}
    values = _check_table(source, "", top, TOP_KEYS)
    if values["hip_mass"] is None:
        raise ProblemError(source, "missing key 'hip_mass': Point mass at the hip (upper body). Must be "
                           "a number > 0 (kg), or give a [person] table", "hip_mass")
    has_leg, has_legs = "leg" in raw, "legs" in raw
    if has_leg and has_legs:
        raise ProblemError(source, "give either [leg] (identical legs) or two [legs.<name>] "
                           "tables, not both", "legs")
    if not (has_leg or has_legs):
        raise ProblemError(source, "missing key 'leg': a [leg] table (identical legs) or two "
                           "[legs.<name>] tables", "leg")
    if has_leg:
        leg = _check_leg(source, "leg", "left", raw["leg"])
        legs = (leg, Leg("right", leg.mass, leg.length, leg.com_from_ankle, leg.foot))
    else:
        tables = raw["legs"]
        if not isinstance(tables, dict) or len(tables) != 2:
            count = len(tables) if isinstance(tables, dict) else 0
            raise ProblemError(source, f"'legs' has {count} leg tables: exactly two "
                               "[legs.<name>] tables are needed", "legs")
        legs = tuple(_check_leg(source, f"legs.{name}", name, table) for name, table in tables.items())
    names = [leg.name for leg in legs]
    first = values["first_stance"]
    if first is None:
        first_index = 0
    elif first in names:
        first_index = names.index(first)
    else:
        raise ProblemError(source, f"key 'first_stance' = {first!r}: must be one of "
                           + ", ".join(f'"{n}"' for n in names), "first_stance")
    return Problem(
        name=values["name"] or (Path(source).stem if source else "problem"),
        gravity=values["gravity"],
        slope=math.radians(values["slope_deg"]),
        hip_mass=values["hip_mass"],
        legs=legs,
        first_stance=first_index,
        model=ContactModel(values["model"]),
        friction_coefficient=values["friction_coefficient"],
        pivots=values["pivots"],
        pivot_impact=PivotImpact(values["pivot_impact"]),
        source=source,
        raw=raw,
    )
