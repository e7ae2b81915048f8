"""Branches and their points: the continuation's settings, the special points
found on a branch (kind, location, what the continuation did) and why a branch
ended, as enums with their data (docs/theory/continuation.md)."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gaitopt.periodic.gait import Gait
from gaitopt.periodic.settings import GaitError


@dataclass(frozen=True)
class ContinuationSettings:
    """Settings of the pseudo-arclength continuation (arclength in units of the range)."""

    step: float = 0.01
    """Initial arclength step."""
    min_step: float = 1e-6
    """Step-size floor: below it the branch ends."""
    max_step: float = 0.05
    grow: float = 1.5
    shrink: float = 0.5
    easy_iterations: int = 3
    """A corrector converging in at most this many iterations grows the step."""
    max_iterations: int = 8
    tol: float = 1e-11
    max_points: int = 500
    locate_tol: float = 1e-8
    """Special points are located to this in the parameter."""
    switch_branches: bool = True
    max_period: int = 8
    """Branch switching at period doublings stops at this period."""

    def __post_init__(self):
        if not 0 < self.min_step <= self.step <= self.max_step:
            raise GaitError(f"continuation steps must satisfy 0 < min_step <= step <= max_step, got "
                            f"{self.min_step}, {self.step}, {self.max_step}")
        if self.max_points < 1 or self.max_period < 1:
            raise GaitError("continuation max_points and max_period must be >= 1")


class SpecialKind(enum.Enum):
    FOLD = "fold"
    PERIOD_DOUBLING = "period doubling"
    NEIMARK_SACKER = "Neimark-Sacker"
    PHASE_CHANGE = "phase structure change"
    LIFT_OFF = "lift-off"
    FRICTION = "friction limit"
    SWING_CONTACT = "premature swing-foot contact"
    RANGE_END = "end of range"
    STEP_FLOOR = "step-size floor"
    FAILURE = "failure"
    PERIOD_LIMIT = "period limit"
    INVALID = "invalid parameters"


class BranchEnd(enum.Enum):
    """Why a branch ends (`Branch.end`; None while it is being followed or if interrupted)."""

    RANGE_COVERED = "range covered"
    MAX_POINTS = "maximum number of points"
    STOPPED = "stopped at a special point"
    """A special point beyond which the orbit is not a walk of the model (lift-off,
    friction, premature swing-foot contact) or a locus' free parameter at its bound."""
    INVALID = "invalid parameters"
    PHASE_CHANGE = "phase change not set up"
    STEP_FLOOR = "step-size floor"
    FAILURE = "failure"

    @property
    def failed(self) -> bool:
        """The branch ended for a numerical reason, not for one of the model's."""
        return self in (BranchEnd.PHASE_CHANGE, BranchEnd.STEP_FLOOR, BranchEnd.FAILURE)


STOPPING = {SpecialKind.LIFT_OFF, SpecialKind.FRICTION, SpecialKind.SWING_CONTACT}


MARGINS = STOPPING | {SpecialKind.PHASE_CHANGE}


@dataclass
class BranchPoint:
    parameter: float
    gait: Gait
    arclength: float
    tests: dict
    labels: list[str] = field(default_factory=list)


class SpecialAction(enum.Enum):
    """What the continuation did at a special point."""

    CONTINUES = "continues"
    STOPS = "stops"
    NEW_PHASES = "continues with the new phase sequence"
    SWITCHED = "continues; switched onto the period-doubled branch"
    SWITCH_FAILED = "continues; switching onto the period-doubled branch failed"


@dataclass
class SpecialPoint:
    kind: SpecialKind
    parameter: float
    label: str
    action: SpecialAction
    point: BranchPoint | None = None
    eigenvector: np.ndarray | None = None
    child: Branch | None = None
    """SWITCHED: the period-doubled branch switched onto."""

    @property
    def action_text(self) -> str:
        """The action in words, naming the branch switched onto."""
        if self.action is SpecialAction.SWITCHED and self.child is not None:
            return f"continues; switched onto the period-{self.child.period} branch {self.child.name}"
        return self.action.value


@dataclass
class Branch:
    """A continued branch: its points, special points and the branches switched onto."""

    parameter: str
    period: int
    points: list[BranchPoint] = field(default_factory=list)
    special: list[SpecialPoint] = field(default_factory=list)
    children: list["Branch"] = field(default_factory=list)
    end: BranchEnd | None = None
    end_reason: str = ""
    """In words, why the branch ended (the label of the special point that ended it)."""
    name: str = "1"

    def __iter__(self):
        return iter(self.points)

    def __len__(self):
        return len(self.points)

    @property
    def ending(self) -> str:
        """Why the branch ended, in a word or two: the special point that stopped it
        ('premature swing-foot contact', ...), or the end itself ('range covered')."""
        if self.end is BranchEnd.STOPPED and self.special:
            return self.special[-1].kind.value
        return self.end.value if self.end else "interrupted"

    def all_branches(self) -> list["Branch"]:
        out = [self]
        for child in self.children:
            out += child.all_branches()
        return out

    def to_rows(self) -> list[dict]:
        rows = []
        for branch in self.all_branches():
            rows += [point_row(branch, point) for point in branch.points]
        return rows

    def to_csv(self, path) -> Path:
        from gaitopt.base.tables import write_csv

        return write_csv(path, self.to_rows())

    def summary(self) -> list[dict]:
        return [{"branch": b.name, "period": b.period, "points": len(b.points),
                 "from": b.points[0].parameter if b.points else None,
                 "to": b.points[-1].parameter if b.points else None,
                 "end": b.end.value if b.end else "interrupted", "end_reason": b.end_reason,
                 "special": [{"kind": s.kind.value, "parameter": s.parameter, "label": s.label,
                              "action": s.action_text} for s in b.special]}
                for b in self.all_branches()]


STEP_FIELDS = ("stance_leg", "step_period", "interleg_angle", "contact_angle", "step_length", "velocity",
               "energy",
               "hindfoot_length_used", "forefoot_length_used", "rollover_arc_used", "interleg_length")


def point_row(branch: Branch, point: BranchPoint) -> dict:
    """One CSV row of a branch point: parameter, stability, multipliers, every step's descriptors."""
    gait = point.gait
    row = {"branch": branch.name, "period": gait.period, branch.parameter: point.parameter,
           "stable": gait.stable, "spectral_radius": gait.spectral_radius,
           "cost_of_transport": gait.cost_of_transport, "walked": gait.walked,
           "attractor": _attractor_cell(gait)}
    for i, value in enumerate(gait.floquet_multipliers, 1):
        row[f"multiplier_{i}_re"] = float(value.real)
        row[f"multiplier_{i}_im"] = float(value.imag)
    for k, step in enumerate(gait.steps, 1):
        for name in STEP_FIELDS:
            row[f"{name}_{k}"] = getattr(step, name)
    row["special"] = "; ".join(point.labels)
    return row


def _attractor_cell(gait: Gait) -> str | None:
    """'periodic 4', 'aperiodic', 'falls' or None (not judged)."""
    a = gait.attractor
    if a is None:
        return None
    return f"{a.kind.value} {a.period}" if a.period else a.kind.value


TEST_KINDS = {"fold": SpecialKind.FOLD, "turning": SpecialKind.FOLD, "period_doubling": SpecialKind.PERIOD_DOUBLING,
              "neimark_sacker": SpecialKind.NEIMARK_SACKER, "lift_off": SpecialKind.LIFT_OFF,
              "friction": SpecialKind.FRICTION, "swing_contact": SpecialKind.SWING_CONTACT}


def test_kind(name: str) -> SpecialKind:
    """The special point that a sign change of test function `name` reports."""
    return TEST_KINDS.get(name, SpecialKind.PHASE_CHANGE)
