"""A curve of special points in two parameters as a result: its points (both values,
the critical pair's angle, the gait with its multipliers), the codimension-2 points
found on it, why it ended; its table and saved form (read back by `saved.load_result`;
docs/theory/two-parameter.md, docs/problem-files.md "Saved results")."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitopt.base.plain import to_plain
from gaitopt.continuation.bordered import Condition
from gaitopt.continuation.branch import Branch, BranchPoint
from gaitopt.continuation.parameter_pair import ParameterPair
from gaitopt.periodic.gait import SAVED_FORMAT, problem_definition

CURVE_KINDS = tuple(condition.value for condition in Condition)
"""The saved form's "kind" of a curve: the special point it follows."""


@dataclass
class CurvePoint(BranchPoint):
    """A point of the curve: `parameter` is KEY2's value, `first` KEY1's."""

    first: float = math.nan
    angle: float = math.nan
    """The critical pair's angle (rad): 0 on a fold curve, pi on a period-doubling curve."""

    @property
    def stable_beside_critical(self) -> bool:
        """Every multiplier but the critical one (the two at +-angle on a Neimark-Sacker
        curve) inside the unit circle: the gait is stable on one side of the curve.  The
        gait's own `stable` on the curve is decided by rounding (its critical multiplier is
        on the unit circle to 1e-13)."""
        m = np.asarray(self.gait.floquet_multipliers)
        if not self.gait.converged or not len(m):
            return False
        critical = {int(np.argmin(np.abs(m - np.exp(1j * sign * self.angle)))) for sign in (1, -1)}
        return bool(all(abs(value) < 1 for i, value in enumerate(m) if i not in critical))


@dataclass
class SpecialCurve(Branch):
    """A curve of folds, period doublings or Neimark-Sacker points, followed in KEY2
    (`parameter`) with KEY1 (`first_parameter`) free; a `Branch` with both values at
    every point."""

    condition: Condition = Condition.PERIOD_DOUBLING
    first_parameter: str = ""
    pair: ParameterPair | None = None

    @property
    def params(self) -> tuple[str, str]:
        return self.first_parameter, self.parameter

    def values(self) -> np.ndarray:
        """(v1, v2) of every point, one row each."""
        return np.array([[p.first, p.parameter] for p in self.points]).reshape(-1, 2)

    def to_rows(self) -> list[dict]:
        """One row per point: both values, the angle, the gait's descriptors and multipliers."""
        self.tags()
        rows = []
        for index, point in enumerate(self.points):
            gait = point.gait
            row = {"point": index, self.first_parameter: point.first, self.parameter: point.parameter,
                   "angle": point.angle, "period": gait.period, "stable_beside_critical": point.stable_beside_critical,
                   "spectral_radius": gait.spectral_radius}
            for i, value in enumerate(gait.floquet_multipliers, 1):
                row[f"multiplier_{i}_re"], row[f"multiplier_{i}_im"] = float(value.real), float(value.imag)
            for k, step in enumerate(gait.steps, 1):
                row[f"step_period_{k}"], row[f"interleg_angle_{k}"] = step.step_period, step.interleg_angle
            row["special"] = ";".join(s.tag for s in self.special if s.point is point)
            rows.append(row)
        return rows

    def to_long_csv(self, path):
        """The table of `to_rows` (the curve has one row per point)."""
        from gaitopt.base.tables import write_csv

        return write_csv(path, self.to_rows())

    def to_dict(self) -> dict:
        """The saved form: the problem, both keys, the settings, every point (both values,
        multipliers, state0 and the gait's saved form), the special points and the end."""
        from gaitopt.base.tables import versions

        self.tags()
        index = {id(p): i for i, p in enumerate(self.points)}
        first = self.points[0].gait if self.points else None
        base = self.pair.base if self.pair is not None else (first.problem if first else None)
        k1, k2 = self.params
        return {
            "kind": self.condition.value, "format": SAVED_FORMAT, "versions": versions(), "params": [k1, k2],
            "problem": base.name if base else None, "source": base.source if base else None,
            "problem_definition": problem_definition(base) if base else None,
            "settings": to_plain(self.settings) if self.settings is not None else None,
            "orbit_settings": to_plain(first.settings) if first and first.settings else None,
            "from": self.start, "to": self.target,
            "points": [{k1: p.first, k2: p.parameter, "angle": p.angle,
                        "multipliers": [[float(m.real), float(m.imag)] for m in p.gait.floquet_multipliers],
                        "state0": [float(v) for v in p.gait.state0], "period": p.gait.period,
                        "stable_beside_critical": p.stable_beside_critical, "arclength": p.arclength, "tests": dict(p.tests),
                        "labels": list(p.labels), "gait": p.gait.to_dict(standalone=False)}
                       for p in self.points],
            "special_points": [{"tag": s.tag, "kind": s.kind.value, k1: s.point.first if s.point else None,
                                k2: s.parameter, "label": s.label, "action": s.action.value,
                                "point": index.get(id(s.point)) if s.point is not None else None}
                               for s in self.special],
            "end": self.end.value if self.end else None, "end_reason": self.end_reason,
            "interrupted": self.interrupted}
