"""A saved gait's descriptors against the gait it solves to: a hand-edited number (a step
period, a multiplier, `stable`, an energy) was loaded and silently replaced by the gait's
own; `gaitopt.load_result` refuses it instead (docs/problem-files.md, saved results)."""

from __future__ import annotations

import numpy as np

from gaitopt.base.tables import json_ready
from gaitopt.periodic.gait import Gait

SAVED_AGREE = {"step_period": 1e-8, "multipliers": 1e-6, "relative": 1e-6}
"""How closely a saved gait's step periods (s), Floquet multipliers and other numbers
(relative) must agree with the gait solved again from its unknowns (which agrees with it to
about 1e-10)."""

NOT_DESCRIPTORS = frozenset({"problem", "source", "status", "reason", "residual", "method", "iterations",
                             "solve_time_s", "verification_error", "integration_error", "attractor", "walked",
                             "natural_gait", "plan", "z", "kind", "format", "versions",
                             "problem_definition", "settings", "state_convention"})
"""A saved gait's keys that are not its descriptors: how it was solved (its residual, method,
iterations and solve time; its verification and integration errors are measured again), the judgement of the walk (kept as saved: it is not
simulated again), the natural gait (checked on its own) and the data it is rebuilt from."""


def descriptor_mismatch(saved: Gait, again: Gait) -> str | None:
    """What of a saved gait's period, first stance leg, step periods and multipliers is not
    the gait's it solves to (None: they agree)."""
    names = [leg.name for leg in saved.problem.legs]
    if saved.period != again.period or saved.stance0 != again.stance0:
        return (f"its period {saved.period} and first stance leg {names[saved.stance0]!r} are not those of the "
                f"gait it solves to ({again.period}, {names[again.stance0]!r})")
    periods = [s.step_period for s in saved.steps]
    if len(periods) != again.period or not np.allclose(periods, [s.step_period for s in again.steps], rtol=0,
                                                        atol=SAVED_AGREE["step_period"]):
        return (f"its saved step periods {periods} are not those of the gait it solves to "
                f"({[round(s.step_period, 9) for s in again.steps]} s)")
    ours, theirs = np.sort_complex(saved.floquet_multipliers), np.sort_complex(again.floquet_multipliers)
    if ours.shape != theirs.shape or not np.allclose(ours, theirs, rtol=0, atol=SAVED_AGREE["multipliers"]):
        return (f"its saved Floquet multipliers are not those of the gait it solves to (spectral radius "
                f"{again.spectral_radius:.6g})")
    return None


def saved_mismatch(saved: dict, again: dict) -> str | None:
    """The first descriptor of a saved gait's data (`Gait.to_dict`) that is not, to
    `SAVED_AGREE`'s relative tolerance, the gait's it solves to (`again`, its own data)."""
    again = json_ready(again)   # as saved: an unstable gait's sensitivity norm (inf) is null
    found = _first_difference({k: v for k, v in saved.items() if k not in NOT_DESCRIPTORS}, again, "")
    return f"its saved {found} in the gait it solves to: edited by hand?" if found else None


def _first_difference(saved, again, where: str) -> str | None:
    if isinstance(saved, dict) and isinstance(again, dict):
        for key in sorted(saved.keys() & again.keys()):
            found = _first_difference(saved[key], again[key], f"{where}.{key}" if where else key)
            if found:
                return found
        return None
    if isinstance(saved, list) and isinstance(again, list):
        if len(saved) != len(again):
            return f"{where} has {len(saved)} entries, against {len(again)}"
        for i, (a, b) in enumerate(zip(saved, again)):
            found = _first_difference(a, b, f"{where}[{i}]")
            if found:
                return found
        return None
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (saved, again))
    if numbers and abs(saved - again) <= SAVED_AGREE["relative"] * max(1.0, abs(again)):
        return None
    return None if saved == again else f"{where} = {saved!r} is {again!r}"
