"""Events of a stance phase: the crossing tests of the event functions (phase
boundary, rolling backwards, the hip reaching the slope, the heel-strike
guard), what a phase's end carries, and the integrator's failure as one line
(docs/theory/walker.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitopt.model.walker import (
    EVENT_BOUNDARY,
)

NO_BOUNDARY = 10.0  # stands for "no further phase boundary" (|theta| < pi/2 always)


LEG_FLAT = math.pi / 2  # a stance leg at this angle from the slope normal lies on the slope


def crossed(which: int, v0, v1):
    """Did event `which` occur between two scan points (elementwise for arrays: the
    batched walks of `batch_walk` use the same test)?  The phase boundary is crossed
    upwards; the stance rate, the hip height and the guard downwards."""
    if which == EVENT_BOUNDARY:
        return (v0 < 0) & (v1 >= 0)
    return (v0 > 0) & (v1 <= 0)


def min_heel_strike_gap(walker, settings) -> float:
    """How far (m) a heel strike must land ahead of the stance contact (assumption A1):
    `settings.min_heel_strike_gap` (a `SimulationSettings`) lengths of the shorter leg
    of `walker` (a problem or its model)."""
    return settings.min_heel_strike_gap * min(leg.length for leg in walker.legs)


@dataclass
class PhaseEnd:
    kind: int | None   # an EVENT_* index, EVENT_FAILED, or None when the time ran out
    time: float
    state: np.ndarray
    message: str = ""


EVENT_FAILED = -1  # the integrator stopped (CVODES' error in `PhaseEnd.message`)


def integrator_message(error: Exception) -> str:
    """The integrator's own reason from a CasADi error, in one line ('CVODES returned
    CV_TOO_MUCH_WORK')."""
    import re

    text = str(error)
    found = re.search(r"returned \"?(CV_[A-Z_]+)", text)
    if found:
        return f"CVODES returned {found.group(1)}"
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[-1] if lines else type(error).__name__
