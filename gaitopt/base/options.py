"""Keyword options on top of a settings dataclass: what lets a user write
`gaitopt.solve(problem, period=4)` instead of building the settings object
(docs/architecture.md)."""

from __future__ import annotations

import dataclasses


def with_options(settings, options: dict, function: str):
    """`settings` with the fields named in `options` replaced (the dataclass validates
    them as it does any settings).  An unknown name is a TypeError that lists the
    known ones, as Python's own for a wrong keyword argument."""
    if not options:
        return settings
    known = [f.name for f in dataclasses.fields(settings)]
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise TypeError(f"{function}() got unexpected keyword argument(s) {', '.join(map(repr, unknown))}; "
                        f"the options of {type(settings).__name__} are {', '.join(known)}")
    return dataclasses.replace(settings, **options)
