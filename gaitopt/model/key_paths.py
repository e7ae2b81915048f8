"""Dotted key paths (`legs.prosthetic.foot.gain`): parsing `--set KEY=VALUE`,
the paths a problem file has, setting one with the key's own validation, and
suggestions for a misspelt one (docs/problem-files.md)."""

from __future__ import annotations

import difflib
import math
import numbers
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from gaitopt.model.keys import (
    FOOT_KEYS,
    FOOT_KIND_KEY,
    LEG_KEYS,
    PERSON_KEYS,
    PROSTHESIS_KEYS,
    RENAMED,
    TOP_KEYS,
    FootKind,
    ProblemError,
    toml_value,
)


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


def suggest(name: str, candidates) -> str:
    """' (did you mean ...?)' for the closest of `candidates` to a misspelt `name`, or ''."""
    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


ALTERNATIVES = {"inertia": ("radius_of_gyration",), "radius_of_gyration": ("inertia",)}
"""A leg's keys that exclude each other (a lumped leg's inertia, or its radius of gyration)."""


NOT_KEYS = {
    "mass_ratio": "set hip_mass instead (mass_ratio = hip_mass / leg mass)",
    "length_ratio": "set the leg's com_from_ankle instead (length_ratio = (length - com_from_ankle) / "
                    "com_from_ankle)",
    "rollover_length": "set the feet's hindfoot_length and forefoot_length instead",
}
"""Continuation parameters that are no problem keys (gaitopt.continuation.parameters), with
the keys that set them: a point of a branch in them is re-solved through those keys."""


def suggest_key(name: str, raw: dict, extra=(), numeric: bool = False) -> str:
    """' (did you mean ...?)' for a key of this file: the full key that a short form
    ends with ("prosthesis_mass" -> "legs.prosthetic.prosthesis_mass"), else the closest.
    `numeric`: among the keys that hold real numbers only (what a continuation varies)."""
    known = known_paths(raw, numeric) + list(extra)
    endings = [path for path in known if path.endswith("." + name)]
    if len(endings) == 1:
        return f" (did you mean '{endings[0]}'?)"
    if endings:
        return " (did you mean " + " or ".join(f"'{path}'" for path in endings) + "?)"
    return suggest(name, known)


def known_paths(raw: dict, numeric: bool = False) -> list[str]:
    """All dotted keys that this file's layout allows, for suggestions (`numeric`: only
    those that hold real numbers)."""
    def names(keys):
        return [k.name for k in keys if not numeric or k.type is float]

    paths = names(TOP_KEYS)
    prefixes = []
    if isinstance(raw.get("legs"), dict):
        prefixes = [f"legs.{name}" for name in raw["legs"]]
    else:
        prefixes = ["leg"]
    if isinstance(raw.get("person"), dict):
        paths += [f"person.{name}" for name in names(PERSON_KEYS)]
    tables = raw["legs"] if isinstance(raw.get("legs"), dict) else {}
    prosthetic = [f"legs.{n}" for n, t in tables.items() if isinstance(t, dict) and "prosthesis_mass" in t]
    for prefix in prefixes:
        if isinstance(raw.get("person"), dict):
            # a prosthesis is one of two named legs (the one that has it, if one has), never [leg]
            if prefix != "leg" and (not prosthetic or prefix in prosthetic):
                paths += [f"{prefix}.{name}" for name in names(PROSTHESIS_KEYS)]
        else:
            paths += [f"{prefix}.{name}" for name in names(LEG_KEYS)]
        if not numeric:
            paths.append(f"{prefix}.foot.kind")
        # A continuation varies the keys of the foot the file has (a --set may change its kind).
        kind = _foot_kind(raw, prefix) if numeric else None
        kinds = [kind] if kind is not None else FOOT_KEYS
        for kind in kinds:
            paths += [f"{prefix}.foot.{name}" for name in names(FOOT_KEYS[kind])]
    return sorted(set(paths))


def _foot_kind(raw: dict, prefix: str):
    """The FootKind of the foot table under `prefix` ("leg", "legs.NAME"; a point foot when
    the leg has none), or None when the file does not say it clearly."""
    table = raw
    for part in prefix.split("."):
        table = table.get(part) if isinstance(table, dict) else None
    if not isinstance(table, dict):
        return None
    foot = table.get("foot", {"kind": FootKind.POINT.value})
    try:
        return FootKind(foot.get("kind")) if isinstance(foot, dict) else None
    except ValueError:
        return None


@dataclass(frozen=True)
class KeyPath:
    """A dotted problem-file key, parsed once: "slope_deg", "person.mass",
    "leg.foot.gain" (identical legs) or "legs.prosthetic.foot.gain": the one spelling of
    a key in files, --set, --vary, --param, sweeps, results and messages."""

    parts: tuple[str, ...]

    @classmethod
    def parse(cls, text: str) -> KeyPath:
        parts = tuple(str(text).strip().split("."))
        if not all(parts):
            raise ValueError(f"'{text}': not a dotted key (names joined by dots)")
        return cls(parts)

    def __str__(self) -> str:
        return ".".join(self.parts)

    @property
    def leg(self) -> str | None:
        """The leg the key belongs to: its name under [legs], "leg" under [leg], None for
        a top-level or [person] key."""
        if self.parts[0] == "legs" and len(self.parts) >= 3:
            return self.parts[1]
        if self.parts[0] == "leg" and len(self.parts) >= 2:
            return "leg"
        return None

    @property
    def in_leg(self) -> str | None:
        """The key within its leg ("foot.gain", "prosthesis_mass"), None outside a leg."""
        if self.leg is None:
            return None
        return ".".join(self.parts[2:] if self.parts[0] == "legs" else self.parts[1:])

    def set(self, raw: dict, value: Any, source: str) -> None:
        """Set this key of a problem file's `raw` tables to `value` (the problem's
        validation then checks the value; an unknown key is a `ProblemError` naming
        `source`, with the closest known key)."""
        path = str(self)
        if path in RENAMED:
            raise ProblemError(source, f"key '{path}': renamed; write '{RENAMED[path]}'", path)
        if path not in known_paths(raw):
            legs = raw["legs"] if isinstance(raw.get("legs"), dict) else {"leg": None}
            if (isinstance(raw.get("person"), dict) and self.in_leg in {k.name for k in LEG_KEYS}
                    and self.leg in legs):
                raise ProblemError(source, f"key '{path}': derived from [person]; set person.* keys or the "
                                   "prosthesis' keys instead", path)
            holder = [name for name, table in legs.items() if isinstance(table, dict) and "prosthesis_mass" in table]
            if (isinstance(raw.get("person"), dict) and self.in_leg in {k.name for k in PROSTHESIS_KEYS}
                    and self.leg in legs and holder and self.leg not in holder):
                raise ProblemError(source, f"key '{path}': only one leg can be prosthetic, and the file's is "
                                   f"'{holder[0]}' (set 'legs.{holder[0]}.{self.in_leg}')", path)
            tables = [known for known in known_paths(raw) if known.startswith(path + ".")]
            if tables:   # a table itself: --set takes one value, a key inside it
                inside = sorted({known[len(path) + 1:].split(".")[0] for known in tables})
                shown = ", ".join(inside[:8]) + (", ..." if len(inside) > 8 else "")
                raise ProblemError(source, f"key '{path}' is a table, not a value: set a key in it "
                                   f"('{path}.{inside[0]}'; its keys: {shown})", path)
            if path in NOT_KEYS:
                raise ProblemError(source, f"key '{path}': a continuation parameter, not a problem key; "
                                   f"{NOT_KEYS[path]}", path)
            raise ProblemError(source, f"unknown key '{path}'{suggest_key(path, raw)}", path)
        node = raw
        for part in self.parts[:-1]:
            child = node.get(part)
            if child is None:
                child = node[part] = {}
            if not isinstance(child, dict):
                raise ProblemError(source, f"key '{path}': '{part}' is not a table", path)
            node = child
        previous = node.get(self.parts[-1])
        node[self.parts[-1]] = value
        if self.parts[-2:] == ("foot", "kind") and value != previous:
            drop_other_kinds_keys(node, value)
        # Keys that say the same thing two ways: setting one replaces the other.
        for alternative in ALTERNATIVES.get(self.parts[-1], ()):
            node.pop(alternative, None)


def drop_other_kinds_keys(foot: dict, kind: Any) -> None:
    """A foot table whose kind was set to `kind` without the keys only its old kind has
    (--set leg.foot.kind=point on a parabola foot), so that a kind can be changed from
    the command line; an unknown kind is left for the validation to name."""
    try:
        kept = {key.name for key in FOOT_KEYS[FootKind(kind)]}
    except (ValueError, TypeError):
        return
    others = {key.name for keys in FOOT_KEYS.values() for key in keys} - kept
    for name in [name for name in foot if name in others]:
        del foot[name]


def set_all(raw: dict, overrides: dict[str, Any], source: str) -> None:
    """Set several dotted keys (`set_dotted`, in order, a foot's kind first).  Setting one of two keys that say
    the same thing two ways replaces the other (--set leg.inertia on a file that gives
    leg.radius_of_gyration); setting both at once is refused, as in a file."""
    if not isinstance(overrides, Mapping):
        raise TypeError(f"overrides must be a dict of dotted keys and their values, e.g. {{'slope_deg': 4.0}}, "
                        f"not {type(overrides).__name__} {overrides!r}")
    given = {}
    for path in overrides:
        try:
            key = KeyPath.parse(path)
        except ValueError:
            continue      # set_dotted names it
        for alternative in ALTERNATIVES.get(key.parts[-1], ()):
            other = ".".join(key.parts[:-1] + (alternative,))
            if other in given:
                raise ProblemError(source, f"keys '{given[other]}' and '{path}' both given: they say the same "
                                   "thing two ways; give one", path)
        given[str(key)] = path
    # A foot's kind first: setting it drops its old kind's keys, and the keys given with it
    # are then set on the new kind (one that is not its own is named by the validation).
    kinds_first = sorted(overrides.items(), key=lambda item: not str(item[0]).endswith("foot.kind"))
    for path, value in kinds_first:
        set_dotted(raw, path, plain_number(value), source)


def plain_number(value: Any) -> Any:
    """A NumPy scalar or 0-d array as the Python number it is (np.int64(3) -> 3,
    np.array(3.2) -> 3.2), so that the problem's tables stay plain data (JSON and TOML);
    anything else as it is."""
    if isinstance(value, numbers.Number) and not isinstance(value, (bool, int, float)) and hasattr(value, "item"):
        return value.item()
    if getattr(value, "shape", None) == () and hasattr(value, "item") and isinstance(value.item(),
                                                                                     (numbers.Number, str)):
        return value.item()
    return value


def set_dotted(raw: dict, path: str, value: Any, source: str) -> None:
    """Set the dotted key `path` of a problem file's `raw` tables to `value` (`KeyPath.set`)."""
    try:
        key = KeyPath.parse(path)
    except ValueError:
        raise ProblemError(source, f"unknown key '{path}'", path) from None
    key.set(raw, value, source)


MISSING = object()
"""A key one of two tables lacks (`differing_keys`)."""


def differing_keys(a: dict, b: dict, rel: float = 1e-12) -> list[str]:
    """The dotted keys whose values differ between two problem-file tables, in words as
    the file writes them ('slope_deg = 3 against 3.1'; 'absent' for a key one lacks);
    the problem's name is not compared, numbers are equal to `rel`."""
    def flat(table: dict, prefix: str = "") -> dict:
        out = {}
        for key, value in table.items():
            path = f"{prefix}{key}"
            out.update(flat(value, path + ".") if isinstance(value, dict) else {path: value})
        return out

    def same(x, y) -> bool:
        both_numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (x, y))
        return math.isclose(x, y, rel_tol=rel, abs_tol=rel) if both_numbers else x == y

    def default(path: str):   # a top-level or leg key's default, which an absent key takes
        *table, name = path.split(".")
        keys = (TOP_KEYS if not table else LEG_KEYS if table[0] in ("leg", "legs") and table[-1] != "foot"
                else (FOOT_KIND_KEY,) if table[0] in ("leg", "legs") else ())   # no foot table: a point foot
        return next((k.default for k in keys if k.name == name), MISSING)

    left, right = flat(a), flat(b)
    both, one = [], []
    for path in sorted(set(left) | set(right)):
        x, y = left.get(path, MISSING), right.get(path, MISSING)
        if path == "name" or (x is not MISSING and y is not MISSING and same(x, y)):
            continue
        if MISSING in (x, y) and same(default(path), y if x is MISSING else x):
            continue   # written in one file as its default, left out in the other: the same walker
        (one if MISSING in (x, y) else both).append(
            f"{path} = {'absent' if x is MISSING else toml_value(x)} against {'absent' if y is MISSING else toml_value(y)}")
    return both + one

