"""Dotted key paths (`legs.prosthetic.foot.gain`): parsing `--set KEY=VALUE`,
the paths a problem file has, setting one with the key's own validation, and
suggestions for a misspelt one (docs/problem-files.md)."""

from __future__ import annotations

import difflib
import tomllib
from typing import Any

from gaitopt.model.keys import (
    FOOT_KEYS,
    LEG_KEYS,
    PERSON_KEYS,
    PROSTHESIS_KEYS,
    TOP_KEYS,
    ProblemError,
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


def known_paths(raw: dict) -> list[str]:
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
    """Set the dotted key `path` of a problem file's `raw` tables to `value`, validated by its key (a `ProblemError` naming `source` for an unknown key or a bad value)."""
    known = known_paths(raw)
    if path not in known:
        raise ProblemError(source, f"unknown key '{path}'{suggest(path, known)}", path)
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
