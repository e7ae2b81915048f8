"""Problem files: TOML in, validated frozen dataclasses out (docs/problem-files.md).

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
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from gaitopt.model.anthropometry import (
    COM_LIMIT,
    Walker,
)
from gaitopt.model.feet import Foot
from gaitopt.model.key_paths import set_all
from gaitopt.model.keys import (
    LEG_KEYS,
    TOP_KEYS,
    ContactModel,
    PivotImpact,
    ProblemError,
    toml_value,
)
from gaitopt.model.validation import check_foot, check_table, lumped_from_person

MASS_RANGE = (1e-100, 1e100)
"""The walker's total mass (kg) for which its mass matrix (products of two masses) stays
in floating-point range; the equations are the same at any scale inside it."""

CENTIMETRE_LIKE_LENGTH = 10.0
"""m: a lumped leg longer than this is most likely written in centimetres (a warning)."""


@dataclass(frozen=True)
class Leg:
    """One leg: a rigid link from ankle to hip, its mass at its centre of mass with a
    moment of inertia about it (0: the thesis' point-mass leg)."""

    name: str
    mass: float
    length: float
    com_from_ankle: float
    foot: Foot
    inertia: float = 0.0
    """Moment of inertia about the leg's centre of mass, kg m^2."""

    def same_body(self, other: "Leg") -> bool:
        """Equal in everything but the name."""
        return replace(self, name=other.name) == other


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
        """Lines for the user about what still solves: an implausible person, keys that
        this problem's contact model does not read."""
        lines = []
        if self.implausible:
            lines.append(f"'{self.name}': outside human ranges: " + "; ".join(self.implausible))
        if self.person is None:   # a [person]'s lengths are judged in `implausible`
            long = [leg for leg in self.legs if leg.length > CENTIMETRE_LIKE_LENGTH]
            if long:
                lines.append(f"'{self.name}': a leg {long[0].length:g} m long; lengths are in metres (a human leg "
                             f"is about 0.9 m): centimetres?")
        unread = [key for key in ("pivots", "pivot_impact") if key in self.raw]
        if unread and self.model is not ContactModel.PIVOTS:
            lines.append(f"'{self.name}': " + " and ".join(f"'{key}'" for key in unread) + " are read by "
                         f"model = \"pivots\" only; with model = \"{self.model.value}\" they change nothing")
        return lines

    @property
    def slope_deg(self) -> float:
        """The slope in degrees as the file gives it (3.0, where degrees(radians(3)) is
        3.0000000000000004)."""
        given = self.raw.get("slope_deg")
        if isinstance(given, (int, float)) and math.radians(given) == self.slope:
            return float(given)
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
        if not isinstance(table, dict):
            raise TypeError(f"with_foot: the foot is a table of keys, e.g. {{'kind': 'arc', 'radius': 0.3}}, "
                            f"not {table!r}")
        raw = copy.deepcopy(self.raw)
        if "leg" in raw:
            if leg is not None:
                raise ProblemError(self.source, f"with_foot: '{self.name}' has identical legs; "
                                   "give no leg name")
            raw["leg"]["foot"] = dict(table)
        else:
            if leg not in raw["legs"]:
                what = "name the leg, leg=" if leg is None else f"no leg {leg!r}; legs are "
                raise ProblemError(self.source, f"with_foot: {what}" + " or ".join(repr(n) for n in raw["legs"]))
            raw["legs"][leg]["foot"] = dict(table)
        return from_dict(raw, source=self.source)

    def lumped(self) -> "Problem":
        """The same walker as a lumped problem: hip mass and each leg's mass, centre of
        mass and length as keys (a [person] problem resolved; others unchanged)."""
        if "person" not in self.raw:
            return self
        raw, _, _ = lumped_from_person(self.source, self.raw)
        return from_dict(raw, source=self.source)

    def rolling_limit(self) -> "Problem":
        """The same walker on exactly rolling feet (model = "rolling"), without the pivot
        model's keys: the pivot model's limit as e grows, where its walks start.  Equal to
        the problem without those keys whatever e was, so that it shares its caches."""
        raw = copy.deepcopy(self.raw)
        for key in ("pivots", "pivot_impact"):
            raw.pop(key, None)
        raw["model"] = ContactModel.ROLLING.value
        return from_dict(raw, source=self.source)

    def with_values(self, overrides: dict[str, Any]) -> "Problem":
        """A new problem with dotted keys set (validated like a file)."""
        raw = copy.deepcopy(self.raw)
        set_all(raw, overrides, self.source)
        return from_dict(raw, source=self.source)


NOT_A_PROBLEM_FILE = {
    "sweep file": "a problem file, not a sweep file: a sweep file names its problem as `base` and what it varies "
                  "(docs/reference/keys.md, sweep-file keys)",
    "foot file": "a walker's problem file, not a keel's foot file (problems/feet/*.toml: parts and a clamp); a "
                 "walker is fit-foot's --rollover",
}
"""What `read_toml` says where a walker's problem file is given as another kind of file."""


def read_toml(path: str | Path, what: str = "problem file", allowed=None) -> dict:
    """A TOML file's tables, or a ProblemError naming the file: missing, unreadable,
    malformed, or (with `allowed`) a top-level key not in `allowed`."""
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")   # a byte-order mark (Windows editors write one) is no statement
    except FileNotFoundError:
        from gaitopt.model.shipped import missing_file_hint

        if path.is_symlink():
            raise ProblemError(source, f"a broken link (to {path.readlink()}), not a {what}") from None
        raise ProblemError(source, f"no such {what}{missing_file_hint(path, what)}") from None
    except OSError as error:
        raise ProblemError(source, f"cannot read the {what} ({error.strerror or error})") from None
    except UnicodeDecodeError as error:
        raise ProblemError(source, f"the {what} is not UTF-8 text (byte {error.object[error.start]:#04x} at "
                           f"offset {error.start}); TOML files are UTF-8") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        if text.lstrip().startswith(("{", "[{")) or path.suffix == ".json":
            raise ProblemError(source, f"a JSON file (a saved result?), not a {what} (TOML); a saved gait or "
                               "branch is read by the options that take one (continue --start, animate, "
                               "gaitopt.load_result)") from None
        raise ProblemError(source, f"malformed TOML: {error}") from None
    unknown = sorted(set(raw) - set(allowed)) if allowed is not None else []
    if unknown:
        if what in NOT_A_PROBLEM_FILE and any(key in raw for key in ("leg", "legs", "person", "slope_deg")):
            raise ProblemError(source, NOT_A_PROBLEM_FILE[what], unknown[0])
        if other := other_kind_of_file(raw, what):   # the materials catalogue given as a foot file, say
            raise ProblemError(source, f"not a {what}: {other}", unknown[0])
        raise ProblemError(source, f"key '{unknown[0]}': unknown; allowed: {', '.join(sorted(allowed))}", unknown[0])
    return raw


def require_problem(value: Any, function: str) -> None:
    """A TypeError unless `value` is a `Problem`: the API's functions take a loaded problem,
    not its name or path (a str had the user read "'str' object has no attribute ...")."""
    if not isinstance(value, Problem):
        hint = f": load it first, gaitopt.load({str(value)!r})" if isinstance(value, (str, Path)) else ""
        raise TypeError(f"{function}: the problem must be a gaitopt Problem, not {type(value).__name__} "
                        f"{value!r}{hint}")


def load(path: str | Path, overrides: dict[str, Any] | None = None) -> Problem:
    """Read and validate a problem file, applying `overrides` (dotted keys).  A name that
    is not a file, such as "goswami" or "feet/esar_1", is looked up among the shipped
    problems (`gaitopt.model.shipped`)."""
    from gaitopt.model.shipped import resolve

    if not isinstance(path, (str, Path)):
        raise TypeError(f"load(path): a problem file's path or a shipped problem's name, not "
                        f"{type(path).__name__} {path!r}")
    if not str(path).strip():
        raise ProblemError(str(path), "no problem file named: the name is empty")
    written, path = str(path), resolve(path)
    if written.startswith(("./", ".\\")) and not path.exists():
        from gaitopt.model.shipped import PROBLEMS

        name = written[2:].removesuffix(".toml")
        if (PROBLEMS / f"{name}.toml").is_file():
            raise ProblemError(written, f"no such problem file in this folder ('./' names this folder's file); "
                               f"the shipped problem is '{name}', written without './'")
    source = str(path)
    raw = read_toml(path)
    raw.setdefault("name", path.stem)
    set_all(raw, overrides or {}, source)
    return from_dict(raw, source=source)


def loads(text: str, overrides: dict[str, Any] | None = None, source: str = "<string>") -> Problem:
    """Validate a problem given as TOML text."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ProblemError(source, f"malformed TOML: {error}") from None
    set_all(raw, overrides or {}, source)
    return from_dict(raw, source=source)


def check_leg(source: str, prefix: str, name: str, table: Any) -> Leg:
    """A leg's table validated against `LEG_KEYS`, its centre of mass below the limit and its foot checked."""
    values = check_table(source, prefix, table, LEG_KEYS, subtables=("foot",))
    limit = COM_LIMIT * values["length"]
    if values["com_from_ankle"] > limit:
        raise ProblemError(
            source, f"key '{prefix}.com_from_ankle' = {values['com_from_ankle']!r}: must lie in [0, {COM_LIMIT:g} "
            f"length] = [0, {limit:g}] (m): with the leg's mass at (or within 1 % of) the hip the swing leg has "
            "(almost) no inertia about the hip and its motion is undetermined (or too fast to integrate)",
            f"{prefix}.com_from_ankle")
    radius = values.pop("radius_of_gyration")
    if radius is not None:
        if "inertia" in table:
            raise ProblemError(source, f"key '{prefix}.radius_of_gyration': give either it or "
                               f"'{prefix}.inertia', not both", f"{prefix}.radius_of_gyration")
        values["inertia"] = values["mass"] * radius**2
    foot = check_foot(source, f"{prefix}.foot", table.get("foot"), values["length"])
    return Leg(name=name, foot=foot, **values)


OTHER_FILES = (
    (("parts",), "a keel file (its [[parts]] are a prosthetic foot's beams), which `gaitopt fit-foot KEEL "
     "--rollover ...` reads", "foot file"),
    (("base", "task"), "a sweep file, which `gaitopt sweep` reads", "sweep file"),
)
"""The other kinds of TOML file gaitopt ships: the keys that mark them, the words for them, and
what `read_toml` calls them when it reads one."""


def other_kind_of_file(raw: dict, reading: str = "problem file") -> str:
    """What other kind of shipped file `raw` is than the `reading` kind (`read_toml`'s
    `what`), if it is one ('' if it may be the kind read)."""
    if reading == "problem file" and any(key in raw for key in ("leg", "legs", "person", "slope_deg")):
        return ""
    for keys, words, kind in OTHER_FILES:
        if kind != reading and all(key in raw for key in keys):
            return words
    tables = [table for key, table in raw.items() if key != "name"]   # `load` names every file
    if reading != "materials catalogue" and tables and all(isinstance(table, dict) and "youngs_modulus" in table
                                                           for table in tables):
        return "a materials catalogue (the keel files' materials)"
    return ""


def from_dict(raw: dict, source: str = "") -> Problem:
    """Validate a problem given as a plain dict (the parsed TOML)."""
    raw = copy.deepcopy(raw)
    other = other_kind_of_file(raw)
    if other:
        raise ProblemError(source, f"not a problem file: {other}")
    if "person" in raw:
        lumped, walker, implausible = lumped_from_person(source, raw)
        problem = from_dict(lumped, source)
        return replace(problem, raw=raw, person=walker, implausible=implausible)
    top = {k: v for k, v in raw.items() if k not in ("leg", "legs")}
    values = check_table(source, "", top, TOP_KEYS, subtables=("leg", "legs", "person"))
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
        leg = check_leg(source, "leg", "left", raw["leg"])
        legs = (leg, replace(leg, name="right"))
    else:
        tables = raw["legs"]
        if not isinstance(tables, dict) or len(tables) != 2:
            count = len(tables) if isinstance(tables, dict) else 0
            raise ProblemError(source, f"'legs' has {count} leg table{'' if count == 1 else 's'}: exactly two "
                               "[legs.<name>] tables are needed", "legs")
        legs = tuple(check_leg(source, f"legs.{name}", name, table) for name, table in tables.items())
    total = values["hip_mass"] + legs[0].mass + legs[1].mass
    if not MASS_RANGE[0] <= total <= MASS_RANGE[1]:
        raise ProblemError(source, f"the walker's total mass {total:g} kg lies outside {MASS_RANGE[0]:g} to "
                           f"{MASS_RANGE[1]:g} kg: its equations of motion (products of masses) would under- or "
                           "overflow in floating point", "hip_mass")
    names = [leg.name for leg in legs]
    first = values["first_stance"]
    if first is None:
        first_index = 0
    elif first in names:
        first_index = names.index(first)
    else:
        raise ProblemError(source, f"key 'first_stance' = {toml_value(first)}: must be one of "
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
