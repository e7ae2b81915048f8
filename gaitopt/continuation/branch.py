"""Branches and their points: the continuation's settings, the special points
found on a branch (kind, location, what the continuation did, its tag PD1, F1, ...)
and why a branch ended, as enums with their data; the branch's tables (one row per
point and step) and saved form (docs/theory/continuation.md, docs/problem-files.md)."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gaitopt.base.plain import to_plain
from gaitopt.periodic.gait import SAVED_FORMAT, Gait, problem_definition
from gaitopt.periodic.settings import MAX_PERIOD, GaitError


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
        if self.max_points < 1 or not 1 <= self.max_period <= MAX_PERIOD:
            raise GaitError(f"continuation max_points must be >= 1 and max_period from 1 to {MAX_PERIOD}, got "
                            f"{self.max_points} and {self.max_period}")


class SpecialKind(enum.Enum):
    FOLD = "fold"
    PERIOD_DOUBLING = "period doubling"
    NEIMARK_SACKER = "Neimark-Sacker"
    PHASE_CHANGE = "phase structure change"
    BORDER_COLLISION = "border collision"
    """The multipliers jump across the unit circle where the phase sequence changes: the
    return map is only piecewise smooth there (docs/theory/continuation.md)."""
    LIFT_OFF = "lift-off"
    FRICTION = "friction limit"
    SWING_CONTACT = "premature swing-foot contact"
    TRAILING_CONTACT = "trailing-foot contact"
    """The trailing foot no longer leaves the slope at heel strike (assumption A2)."""
    STANCE_STOPS = "stance leg stops"
    """The stance leg's angular rate reaches zero within a step: it would fall backwards."""
    STRIKE_GRAZES = "grazing heel strike"
    """The swing foot meets the slope at its heel strike without descending onto it: beyond,
    it rises to the slope out of its dip through it, which is no heel strike."""
    RANGE_END = "end of range"
    STEP_FLOOR = "step-size floor"
    FAILURE = "failure"
    PERIOD_LIMIT = "period limit"
    INVALID = "invalid parameters"
    # On a curve of special points in two parameters (MatCont's names for maps):
    CURVE_TURN = "turning point of the curve"
    FOLD_FLIP = "fold-flip"
    RESONANCE_1_1 = "1:1 resonance"
    RESONANCE_1_2 = "1:2 resonance"
    RESONANCE_1_3 = "1:3 resonance"
    RESONANCE_1_4 = "1:4 resonance"
    FOLD_NEIMARK_SACKER = "fold-Neimark-Sacker"
    FLIP_NEIMARK_SACKER = "flip-Neimark-Sacker"

    @property
    def tag_prefix(self) -> str:
        """The letters of a special point's tag (PD1, F1, NS1, ...; AUTO's EP for the end)."""
        return TAG_PREFIXES[self]


TAG_PREFIXES = {SpecialKind.FOLD: "F", SpecialKind.PERIOD_DOUBLING: "PD", SpecialKind.NEIMARK_SACKER: "NS",
                SpecialKind.PHASE_CHANGE: "PC", SpecialKind.BORDER_COLLISION: "BC", SpecialKind.LIFT_OFF: "LO", SpecialKind.FRICTION: "FR",
                SpecialKind.SWING_CONTACT: "SC",
                SpecialKind.TRAILING_CONTACT: "TC", SpecialKind.STANCE_STOPS: "ST", SpecialKind.STRIKE_GRAZES: "GZ",
                SpecialKind.RANGE_END: "EP", SpecialKind.STEP_FLOOR: "SF",
                SpecialKind.FAILURE: "MX", SpecialKind.PERIOD_LIMIT: "PL", SpecialKind.INVALID: "IV",
                SpecialKind.CURVE_TURN: "TP", SpecialKind.FOLD_FLIP: "LPPD", SpecialKind.RESONANCE_1_1: "R1",
                SpecialKind.RESONANCE_1_2: "R2", SpecialKind.RESONANCE_1_3: "R3", SpecialKind.RESONANCE_1_4: "R4",
                SpecialKind.FOLD_NEIMARK_SACKER: "LPNS", SpecialKind.FLIP_NEIMARK_SACKER: "PDNS"}


class BranchEnd(enum.Enum):
    """Why a branch ends (`Branch.end`; None while it is being followed or if interrupted)."""

    RANGE_COVERED = "range covered"
    MAX_POINTS = "maximum number of points"
    STOPPED = "stopped at a special point"
    """A special point beyond which the orbit is not a walk of the model (lift-off,
    friction, premature swing-foot contact, a trailing foot that stays) or a locus' free
    parameter at its bound."""
    INVALID = "invalid parameters"
    PHASE_CHANGE = "phase change not set up"
    STEP_FLOOR = "step-size floor"
    FAILURE = "failure"
    CLOSED = "closed loop"
    """Back at its first point: the branch is a closed curve, followed once round."""

    @property
    def failed(self) -> bool:
        """The branch ended for a numerical reason, not for one of the model's."""
        return self in (BranchEnd.PHASE_CHANGE, BranchEnd.STEP_FLOOR, BranchEnd.FAILURE)


STOPPING = {SpecialKind.LIFT_OFF, SpecialKind.FRICTION, SpecialKind.SWING_CONTACT, SpecialKind.TRAILING_CONTACT,
            SpecialKind.STANCE_STOPS, SpecialKind.STRIKE_GRAZES}


MARGINS = STOPPING | {SpecialKind.PHASE_CHANGE}

STOP_LABELS = {
    "impact_lift_off": "the normal component of the heel strike's impulse reaches zero: the ground would have to "
                       "pull the landing foot down",
    SpecialKind.LIFT_OFF: "the stance foot's normal ground reaction reaches zero: the foot would lift off",
    SpecialKind.TRAILING_CONTACT: "the trailing foot no longer leaves the slope at heel strike: the impact would take "
                                  "both feet, which the model's heel strike does not",
    SpecialKind.STANCE_STOPS: "the stance leg's angular rate reaches zero within a step: it stops and would fall "
                              "backwards",
    SpecialKind.STRIKE_GRAZES: "the swing foot meets the slope at its heel strike without descending onto it: "
                               "beyond, it would rise to the slope out of its dip through it, which is no heel strike",
    SpecialKind.SWING_CONTACT: "the swing foot reaches the slope ahead of the stance foot before its heel strike",
}
"""Why a branch stops at a physical limit, by its kind (the heel strike's lift-off by its
test's name; the friction limit names its coefficient where it is met)."""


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
    tag: str = ""
    """PD1, F1, NS1, ...: the kind's letters and its count over the branches, in the
    order of `Branch.all_branches` (set by `Branch.tags` of the first branch)."""

    @property
    def point_label(self) -> str:
        """The special point as its branch point's label: 'fold: ... (continues)'."""
        return f"{self.kind.value}: {self.label} ({self.action.value})"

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
    settings: ContinuationSettings | None = None
    """The settings it was continued with (None: not recorded)."""
    start: float | None = None
    """The value the continuation started from (`continue --from`; None: not recorded)."""
    target: float | None = None
    """The value it continued towards (`continue --to`)."""
    interrupted: bool = False
    """Ctrl-C cut the continuation short: the branches hold the points computed so far."""
    tag_start: dict = field(default_factory=dict)
    """The tags' counts already used per kind (`{"PD": 3, "EP": 3}`) by the saved
    branch this one restarts from: its tags number on after them (PD4, EP4, ...)."""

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

    def tags(self) -> dict[str, SpecialPoint]:
        """The special points of this branch and those switched onto, by tag: PD1,
        F1, NS1, ... counted per kind in the order of `all_branches` (each point's
        `tag` is set here)."""
        found, counts = {}, dict(self.tag_start)
        for branch in self.all_branches():
            for special in branch.special:
                prefix = special.kind.tag_prefix
                counts[prefix] = counts.get(prefix, 0) + 1
                special.tag = f"{prefix}{counts[prefix]}"
                found[special.tag] = special
        return found

    def tag_counts(self) -> dict[str, int]:
        """The highest count of each tag's kind (`{"PD": 3, "EP": 3}`): where a restart's
        tags go on from (`tag_start`)."""
        counts = dict(self.tag_start)
        for tag in self.tags():
            prefix = tag.rstrip("0123456789")
            counts[prefix] = max(counts.get(prefix, 0), int(tag[len(prefix):]))
        return counts

    def point_at(self, spec: str) -> tuple["Branch", BranchPoint, SpecialPoint | None]:
        """The point named `spec`: a special point's tag (PD1, F1; any case), or
        BRANCH:INDEX (`1.1:12`, the index from 0 as the tables' `point` column), or an
        INDEX on this branch.  GaitError lists the tags there are."""
        tags = self.tags()
        points = [tag for tag, special in tags.items() if self._owner(special) is not None]
        special = tags.get(spec.strip().upper())
        if special is not None:
            branch = self._owner(special)
            if branch is not None:
                return branch, special.point, special
            raise GaitError(f"--point {spec}: {special.tag} has no branch point to start from (a saved file "
                            f"of an older gaitopt); the points to start from are {', '.join(points) or 'none'}")
        name, _, index = spec.strip().rpartition(":")
        branches = {b.name: b for b in self.all_branches()}
        branch = branches.get(name or self.name)
        if branch is not None and index.isdigit():
            if int(index) < len(branch.points):
                return branch, branch.points[int(index)], None
            raise GaitError(f"--point {spec}: branch {branch.name} has points 0 to {len(branch.points) - 1}")
        listed = ", ".join(points) if points else "none"
        raise GaitError(f"--point {spec}: no such point; the special points are {listed}, and any "
                        f"point is BRANCH:INDEX (branches {', '.join(branches)}; index from 0)")

    def _owner(self, special: SpecialPoint) -> "Branch | None":
        """The branch whose point the special point is at (None: it has none)."""
        if special.point is None:
            return None
        for branch in self.all_branches():
            if special in branch.special and any(p is special.point for p in branch.points):
                return branch
        return None

    def to_rows(self) -> list[dict]:
        """One row per point, every step's descriptors in columns (the studies' wide
        tables; `long_rows` is the table for users)."""
        rows = []
        for branch in self.all_branches():
            rows += [point_row(branch, point) for point in branch.points]
        return rows

    def to_csv(self, path) -> Path:
        """The wide table of `to_rows` (one row per point, the studies' form); the table
        `continue --csv` writes, of the data dictionary, is `to_long_csv`."""
        from gaitopt.base.tables import write_csv

        return write_csv(path, self.to_rows())

    def long_rows(self) -> list[dict]:
        """One row per point and step (`LONG_COLUMNS`, units in docs/problem-files.md)."""
        self.tags()
        rows = []
        for branch in self.all_branches():
            for index, point in enumerate(branch.points):
                rows += long_rows(branch, index, point)
        return rows

    def to_long_csv(self, path) -> Path:
        from gaitopt.base.tables import write_csv

        return write_csv(path, self.long_rows(), LONG_COLUMNS + multiplier_columns(self))

    def to_dict(self) -> dict:
        """The branches as plain data: their saved form (docs/problem-files.md, "Saved
        results"): the problem at the first point, the continued key, the settings, and
        per branch its points (parameter value, arclength, the gait with its state0,
        phase plan and shooting unknowns z, stability and multipliers), special points
        with their tags and the branches switched onto (`tree`); `branches` and `points`
        summarise them as before."""
        from gaitopt.base.tables import versions

        first = self.points[0].gait if self.points else None
        return {"kind": "branch", "format": SAVED_FORMAT, "versions": versions(), "parameter": self.parameter,
                "problem": first.problem.name if first else None,
                "source": first.problem.source if first else None,
                "branches": self.summary(), "points": self.to_rows(),
                "problem_definition": problem_definition(first.problem) if first else None,
                "settings": to_plain(self.settings) if self.settings is not None else None,
                "orbit_settings": to_plain(first.settings) if first and first.settings else None,
                "tree": self._tree(), "tag_start": dict(self.tag_start),
                "from": self.start, "to": self.target, "interrupted": self.interrupted}

    def _tree(self) -> dict:
        index = {id(p): i for i, p in enumerate(self.points)}
        return {"name": self.name, "period": self.period, "end": self.end.value if self.end else None,
                "end_reason": self.end_reason,
                "points": [{"parameter": p.parameter, "arclength": p.arclength, "labels": list(p.labels),
                            "tests": dict(p.tests), "gait": p.gait.to_dict(standalone=False)}
                           for p in self.points],
                "special": [{"tag": s.tag, "kind": s.kind.value, "parameter": s.parameter, "label": s.label,
                             "action": s.action.value,
                             "point": index.get(id(s.point)) if s.point is not None else None,
                             "eigenvector": s.eigenvector.tolist() if s.eigenvector is not None else None,
                             "child": s.child.name if s.child is not None else None}
                            for s in self.special],
                "children": [child._tree() for child in self.children]}

    def to_json(self) -> str:
        """The saved form as JSON text: what `continue --json` prints and `save` writes."""
        from gaitopt.base.tables import json_text

        return json_text(self.to_dict())

    def save(self, path) -> Path:
        """Write the saved form (`to_json`) to `path`, atomically."""
        from gaitopt.base.tables import write_text

        return write_text(path, self.to_json())

    def summary(self) -> list[dict]:
        self.tags()
        return [{"branch": b.name, "period": b.period, "points": len(b.points),
                 "from": b.points[0].parameter if b.points else None,
                 "to": b.points[-1].parameter if b.points else None,
                 "end": b.end.value if b.end else "interrupted", "end_reason": b.end_reason,
                 "special": [{"tag": s.tag, "kind": s.kind.value, "parameter": s.parameter, "label": s.label,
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


def specials_at(branch: Branch, point: BranchPoint) -> list[SpecialPoint]:
    """The special points of `branch` at `point`, in the order found."""
    return [s for s in branch.special if s.point is point]


def special_description(branch: Branch, point: BranchPoint) -> str:
    """Every special point at `point` in words, ' | ' between them: tag, kind, what
    it is and what the continuation did ('PD3 period doubling: a multiplier through -1:
    period doubling [continues; switched onto the period-16 branch 1.1.1.1]')."""
    return " | ".join(f"{s.tag} {s.kind.value}: {s.label} [{s.action_text}]".lstrip()
                      for s in specials_at(branch, point))


STATE_COLUMNS = ("state0_theta_stance", "state0_theta_swing", "state0_omega_stance", "state0_omega_swing")
"""The point's first post-impact state (rad, rad/s), as `Gait.state0`."""


LONG_COLUMNS = ["branch", "period", "point", "parameter", "parameter_value", "arclength", "step",
                *STEP_FIELDS, "stable", "spectral_radius", "cost_of_transport", "gait_sensitivity_norm", "walked",
                "attractor",
                "special", "special_description", *STATE_COLUMNS]
"""The columns of `Branch.long_rows` before the multipliers' (docs/problem-files.md
lists each with its unit)."""


def multiplier_columns(branch: Branch) -> list[str]:
    """multiplier_1_re, multiplier_1_im, ... for the most multipliers a point has."""
    count = max((len(p.gait.floquet_multipliers) for b in branch.all_branches() for p in b.points), default=0)
    return [f"multiplier_{i}_{part}" for i in range(1, count + 1) for part in ("re", "im")]


def long_rows(branch: Branch, index: int, point: BranchPoint) -> list[dict]:
    """The rows of one point: one per step, the point's values repeated on each."""
    gait = point.gait
    here = specials_at(branch, point)
    shared = {"branch": branch.name, "period": gait.period, "point": index, "parameter": branch.parameter,
              "parameter_value": point.parameter, "arclength": point.arclength, "stable": gait.stable,
              "spectral_radius": gait.spectral_radius, "cost_of_transport": gait.cost_of_transport,
              "gait_sensitivity_norm": gait.gait_sensitivity_norm,
              "walked": gait.walked, "attractor": _attractor_cell(gait),
              "special": ";".join(s.tag for s in here), "special_description": special_description(branch, point),
              **dict(zip(STATE_COLUMNS, (float(v) for v in gait.state0)))}
    for i, value in enumerate(gait.floquet_multipliers, 1):
        shared[f"multiplier_{i}_re"] = float(value.real)
        shared[f"multiplier_{i}_im"] = float(value.imag)
    return [{**shared, "step": k, **{name: getattr(step, name) for name in STEP_FIELDS}}
            for k, step in enumerate(gait.steps)]


def _attractor_cell(gait: Gait) -> str | None:
    """'periodic 4', 'aperiodic', 'falls' or None (not judged)."""
    a = gait.attractor
    if a is None:
        return None
    return f"{a.kind.value} {a.period}" if a.period else a.kind.value


TEST_KINDS = {"fold": SpecialKind.FOLD, "turning": SpecialKind.FOLD, "period_doubling": SpecialKind.PERIOD_DOUBLING,
              "neimark_sacker": SpecialKind.NEIMARK_SACKER, "lift_off": SpecialKind.LIFT_OFF,
              "impact_lift_off": SpecialKind.LIFT_OFF, "trailing_lift_off": SpecialKind.TRAILING_CONTACT,
              "friction": SpecialKind.FRICTION, "swing_contact": SpecialKind.SWING_CONTACT,
              "stance_stops": SpecialKind.STANCE_STOPS, "strike_grazes": SpecialKind.STRIKE_GRAZES,
              "fold_flip": SpecialKind.FOLD_FLIP, "resonance_1_1": SpecialKind.RESONANCE_1_1,
              "resonance_1_2": SpecialKind.RESONANCE_1_2, "resonance_1_3": SpecialKind.RESONANCE_1_3,
              "resonance_1_4": SpecialKind.RESONANCE_1_4, "fold_neimark_sacker": SpecialKind.FOLD_NEIMARK_SACKER,
              "flip_neimark_sacker": SpecialKind.FLIP_NEIMARK_SACKER}


def test_kind(name: str) -> SpecialKind:
    """The special point that a sign change of test function `name` reports."""
    return TEST_KINDS.get(name, SpecialKind.PHASE_CHANGE)
