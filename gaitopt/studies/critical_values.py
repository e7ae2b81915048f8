"""Chapter 3's critical values explained, each cause changed alone (`make critical-values`).

results/ch3/REPORT.md finds the thesis' critical values (Sections 3.4.3.3-3.4.3.4)
elsewhere.  Three causes could move them, and this study changes one at a time:

* the contact model: exact rolling against the continuous limit of the thesis'
  pivot model with assumption A4 (model = "a4_limit", `walker.a4_limit_dynamics`,
  docs/theory/pivots.md), and, at the A4 crossings, the 3000-pivot model itself;
* the foot lengths, which the thesis does not print for these diagrams: the ratio
  diagrams' hindfoot = forefoot length over Table 3.3's 10-20 cm
  (`RATIO_LENGTHS`), the gain diagrams' forefoot length over 12-20 cm
  (`GAIN_FOREFOOT_LENGTHS`, hindfoot 8 cm as in `chapter3`);
* the reading of delta (Fig 3.14 is not in the text): the angle at the hip between
  the lines to the two contact points (ours), the angle alpha between the leg axes,
  and the inter-leg length L_i, which the thesis says shows the same critical values
  (Section 3.4.3.6).

Every diagram is a period-1 branch continued from the thesis' base point to both
ends of its range for every legend (`chapter3.part_rows`); a critical value is where
two legends' curves cross (`chapter3.crossings`), and where all of them come
closest (`chapter3.closest_approach`).  The same is done for Tables 3.1-3.2
and for Chapter 4's Fig 4.6 gamma crossings and symmetric feet with the A4 limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from gaitopt.base.tables import read_csv, write_csv
from gaitopt.continuation.branch import ContinuationSettings
from gaitopt.continuation.parameters import continuation_parameter
from gaitopt.model.keys import ContactModel
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.settings import OrbitSettings
from gaitopt.studies import chapter3
from gaitopt.studies.parallel import PartialTable, parallel_map

MODELS = (ContactModel.ROLLING, ContactModel.A4_LIMIT)
RATIO_LENGTHS = (0.10, 0.13, 0.16, 0.20)
"""Hindfoot = forefoot length (m) of the ratio diagrams' feet: Table 3.3's 10 and 20 cm
around Section 3.3.5.2's 16 cm."""
GAIN_FOREFOOT_LENGTHS = (0.12, 0.16, 0.20)
"""Forefoot length (m) of the gain diagrams' feet (their hindfoot stays 8 cm, which keeps
the flattest hindfoot, gain 0.01, below the hip: `chapter3.GAIN_HINDFOOT`)."""
BASE_LENGTH = chapter3.LENGTH
PIVOTS = 3000
"""The thesis' pivot count (Section 3.3.5.2), checked at the A4 limit's crossings."""
SECANT_HALF_WIDTH = 0.03
"""Half the bracket (parameter units) of the secant that locates a crossing by direct solves."""
SETTINGS = ContinuationSettings(max_period=1)
"""Period 1 only: the critical values are read from the period-1 curves."""

DELTA_READINGS = ("contact_angle", "interleg_angle", "interleg_length")
READING_WORDS = {"contact_angle": "delta at the contacts (ours)", "interleg_angle": "alpha (leg axes)",
                 "interleg_length": "inter-leg length L_i", "step_period": "step period"}


@dataclass(frozen=True)
class Critical:
    """A critical value the thesis states: where `readings` of all legends meet in a diagram."""

    name: str
    parameter: str
    thesis: float
    about: float        # how near counts as the thesis' "about": half its last printed digit
    section: str
    readings: tuple[str, ...]
    lengths: tuple[float, ...]


CRITICALS = (
    Critical("critical mass ratio", "mass_ratio", 1.8, 0.05, "3.4.3.4", DELTA_READINGS, RATIO_LENGTHS),
    Critical("critical length ratio", "length_ratio", 1.1, 0.05, "3.4.3.4", DELTA_READINGS, RATIO_LENGTHS),
    Critical("critical forefoot gain", "leg.foot.forefoot_gain", 0.8, 0.05, "3.4.3.3", ("step_period",),
             GAIN_FOREFOOT_LENGTHS),
    # The thesis says only that the step period's curve "changes behaviour" near r_h = 0.8:
    # crossings and folds are looked for.
    Critical("hindfoot gain where the step period changes behaviour", "leg.foot.hindfoot_gain", 0.8, 0.05,
             "3.4.3.3", ("step_period",), GAIN_FOREFOOT_LENGTHS),
)
SLOPE = next(d for d in chapter3.DIAGRAMS if d.parameter == "slope_deg")
"""The slope diagram has no critical value; it is continued with both models at 16 cm."""


def diagram_of(parameter: str) -> chapter3.Diagram:
    return next(d for d in chapter3.DIAGRAMS if d.parameter == parameter)


def resized(diagram: chapter3.Diagram, length: float) -> chapter3.Diagram:
    """The diagram with its roll-over legends' lengths set: both lengths in the ratio
    diagrams, the forefoot in the gain diagrams."""
    keys = ("forefoot_length",) if diagram.parameter.startswith("leg.foot.") else ("hindfoot_length",
                                                                                   "forefoot_length")
    legends = tuple(legend if legend.foot["kind"] != "rollover" else
                    chapter3.Legend(legend.label, {**legend.foot, **dict.fromkeys(keys, length)})
                    for legend in diagram.legends)
    return replace(diagram, legends=legends)


@dataclass(frozen=True)
class DiagramPart:
    """One continuation: a legend of a diagram at a foot length and contact model, to one end."""

    parameter: str
    model: ContactModel
    length: float
    legend: str
    end: float

    @property
    def name(self) -> str:
        return f"{self.parameter}, {self.model.value}, {self.length * 100:g} cm, {self.legend}, to {self.end:g}"


def parts() -> list[DiagramPart]:
    """Every continuation of the study.  Point feet have no length, and on a point foot
    the A4 limit is exact rolling (tests/periodic/test_a4_limit.py), but they are
    continued once per model all the same, as a check."""
    found = []
    for critical in CRITICALS:
        diagram = diagram_of(critical.parameter)
        for model in MODELS:
            for length in critical.lengths:
                for legend in diagram.legends:
                    if legend.foot["kind"] != "rollover" and length != BASE_LENGTH:
                        continue
                    found += [DiagramPart(critical.parameter, model, length, legend.label, end)
                              for end in (diagram.low, diagram.high)]
    found += [DiagramPart(SLOPE.parameter, model, BASE_LENGTH, legend.label, end) for model in MODELS
              for legend in SLOPE.legends for end in (SLOPE.low, SLOPE.high)]
    return found


COLUMNS = ("diagram", "model", "foot_length_m", "legend", "direction", "period", "stable", "parameter",
           "step_period_1", "interleg_angle_1", "contact_angle_1", "interleg_length_1", "velocity_1", "error")


def part_rows(part: DiagramPart) -> list[dict]:
    diagram = resized(diagram_of(part.parameter), part.length)
    legend = next(legend for legend in diagram.legends if legend.label == part.legend)
    rows = chapter3.part_rows((diagram, legend, part.end), SETTINGS, part.model)
    return [{**{k: row.get(k) for k in COLUMNS}, "model": part.model.value, "foot_length_m": part.length}
            for row in rows]


def rows_of(rows, parameter: str, model: str, length: float) -> list[dict]:
    """The branch rows of one diagram at one model and foot length (point feet from 16 cm)."""
    return [r for r in rows if r["diagram"] == parameter and r["model"] == model
            and (r["foot_length_m"] == length or (r["legend"] == "point feet" and r["foot_length_m"] == BASE_LENGTH))]


def folds(rows, legends) -> list[tuple[str, float]]:
    """(legend, parameter) where a legend's continued period-1 branch turns back: a fold,
    beyond which the walker has no gait of that branch (the thesis' simulations see the
    curve end there)."""
    found = []
    for legend in legends:
        for direction in dict.fromkeys(r["direction"] for r in rows):
            run = [r["parameter"] for r in rows if r["legend"] == legend and r["direction"] == direction
                   and r.get("period") == 1]
            steps = np.sign(np.diff(run))
            turns = np.nonzero(steps[1:] * steps[:-1] < 0)[0]
            if len(turns):
                found.append((legend, float(run[turns[0] + 1])))
    return found


def critical_rows(rows) -> list[dict]:
    """Per critical value, reading, model and foot length: every pairwise crossing and the
    closest approach of all legends."""
    out = []
    for critical in CRITICALS:
        labels = [legend.label for legend in diagram_of(critical.parameter).legends]
        for reading in critical.readings:
            for model in MODELS:
                for length in critical.lengths:
                    table = rows_of(rows, critical.parameter, model.value, length)
                    base = {"critical": critical.name, "parameter": critical.parameter, "thesis": critical.thesis,
                            "reading": reading, "model": model.value, "foot_length_cm": round(length * 100, 3)}
                    for a, b, x in chapter3.crossings(table, labels, reading):
                        at = float(np.interp(x, *chapter3.curve(table, a, reading).T))
                        out.append({**base, "kind": "crossing", "legends": f"{a} / {b}", "value": x, "at": at,
                                    "reached": abs(x - critical.thesis) <= critical.about})
                    if reading == critical.readings[0]:
                        for label, fold in folds(table, labels):
                            out.append({**base, "kind": "fold", "legends": label, "value": fold,
                                        "reached": abs(fold - critical.thesis) <= critical.about})
                    closest = chapter3.closest_approach(table, labels, reading)
                    if closest is not None:
                        at, spread, largest = closest
                        out.append({**base, "kind": "closest approach of all legends", "legends": "all",
                                    "value": at, "spread": spread, "largest_spread": largest,
                                    "reached": abs(at - critical.thesis) <= critical.about})
    return out


def reading_at(problem, parameter: str, value: float, reading: str) -> float:
    """A reading of the period-1 gait at `parameter` = value, stable or not, as on the
    branches (the walker may walk a period-2 gait there)."""
    gait = solve(continuation_parameter(problem, parameter).problem_at(problem, value), OrbitSettings(period=1))
    if not gait.converged:
        return math.nan
    return float(getattr(gait.steps[0], reading))


def secant_crossing(legends, model: ContactModel, parameter: str, near: float, reading: str) -> tuple[float, float]:
    """(where the two legends' readings are equal, the slope of their difference there), by
    the secant through direct solves at near -/+ `SECANT_HALF_WIDTH` (the pivot model's
    gaits cannot be continued)."""
    diagram = diagram_of(parameter)
    problems = []
    for label in legends:
        legend = next(legend for legend in diagram.legends if legend.label == label)
        problem = chapter3.legend_problem(legend)
        # A point foot is one pivot: its pivot model is exact rolling.
        if legend.foot["kind"] == "rollover" and model is ContactModel.PIVOTS:
            problem = problem.with_values({"model": "pivots", "pivots": PIVOTS, "pivot_impact": "thesis"})
        elif legend.foot["kind"] == "rollover" and model is ContactModel.A4_LIMIT:
            problem = problem.with_values({"model": model.value})
        problems.append(problem)
    xs = (near - SECANT_HALF_WIDTH, near + SECANT_HALF_WIDTH)
    d = [reading_at(problems[0], parameter, x, reading) - reading_at(problems[1], parameter, x, reading) for x in xs]
    if not all(math.isfinite(v) for v in d) or d[0] == d[1]:
        return math.nan, math.nan
    slope = (d[1] - d[0]) / (xs[1] - xs[0])
    return xs[0] - d[0] / slope, slope


def pivot_check(task: tuple[str, str, float, str]) -> dict:
    """One A4 crossing located again by direct solves: the A4 limit and 3000 pivots."""
    parameter, legends, near, reading = task
    pair = legends.split(" / ")
    limit, slope = secant_crossing(pair, ContactModel.A4_LIMIT, parameter, near, reading)
    pivots, _ = secant_crossing(pair, ContactModel.PIVOTS, parameter, near, reading)
    return {"parameter": parameter, "legends": legends, "reading": reading, "a4_limit_from_branches": near,
            "a4_limit_by_secant": limit, "difference_slope": slope, "pivots_3000_by_secant": pivots}


def pivot_tasks(critical_table) -> list[tuple[str, str, float, str]]:
    """Every crossing of the A4 limit at 16 cm in the thesis' own quantity (delta at the
    contacts, or the step period)."""
    first = {critical.name: critical.readings[0] for critical in CRITICALS}
    return [(r["parameter"], r["legends"], r["value"], r["reading"]) for r in critical_table
            if r["kind"] == "crossing" and r["model"] == ContactModel.A4_LIMIT.value
            and r["reading"] == first[r["critical"]] and r["foot_length_cm"] == BASE_LENGTH * 100]


def effective_lengths() -> list[dict]:
    """Tables 3.1-3.2 with the A4 limit, beside exact rolling."""
    rows = []
    for model in MODELS:
        for row in chapter3.effective_shape_tables(model):
            rows.append({"model": model.value, **row})
    return rows


def gamma_crossings() -> list[dict]:
    """Fig 4.6's gamma crossings (identical shapes, mid person) with both contact models."""
    from gaitopt.studies.chapter4 import (
        crossing,
        gamma_sweep,
        length_ratio,
        lumped,
        person_problem,
    )

    mid = person_problem("mid")
    gamma_mid = length_ratio(lumped(mid))
    rows = []
    for model in MODELS:
        sweep = gamma_sweep(mid.with_values({"model": model.value}), "identical shapes (gain 1.5, arc 14 cm)")
        ordered = sorted(sweep, key=lambda r: r["gamma"])
        periods = [crossing([r for r in ordered if r["gamma"] > gamma_mid], "period_difference"),
                   crossing([r for r in ordered if r["gamma"] <= gamma_mid], "period_difference")]
        rows.append({"model": model.value, "interleg_angles_cross": crossing(ordered, "interleg_difference"),
                     "thesis_interleg": 0.87, "step_periods_cross": "; ".join(f"{p:.4f}" for p in periods if p),
                     "thesis_periods": 0.82})
    return rows


SYMMETRIC_FEET = (  # (what, the thesis' value, varied key, the other key's value)
    ("gain for inter-leg symmetry at forefoot arc 17 cm (m)", 2.27, "legs.prosthetic.foot.gain",
     ("legs.prosthetic.foot.forefoot_arc", 0.17)),
    ("gain for step-period symmetry at forefoot arc 17 cm (m)", 1.1, "legs.prosthetic.foot.gain",
     ("legs.prosthetic.foot.forefoot_arc", 0.17)),
    ("forefoot arc for inter-leg symmetry at gain 1.2 (m)", 0.215, "legs.prosthetic.foot.forefoot_arc",
     ("legs.prosthetic.foot.gain", 1.2)),
    ("forefoot arc for step-period symmetry at gain 1.2 (m)", 0.16, "legs.prosthetic.foot.forefoot_arc",
     ("legs.prosthetic.foot.gain", 1.2)),
)
"""Section 4.4's symmetric prosthetic feet for the mid person (results/ch4/REPORT.md)."""


def symmetric_feet() -> list[dict]:
    """Section 4.4's symmetric prosthetic feet with both contact models: the symmetry NLP
    (`symmetrize`) and the stability of the stride it gives."""
    from gaitopt.amputee.asymmetry import SymmetryTarget
    from gaitopt.amputee.symmetrize import symmetrize
    from gaitopt.studies.chapter4 import STRIDE, person_problem

    rows = []
    for model in MODELS:
        for (what, thesis, key, (other, value)), target in zip(SYMMETRIC_FEET, [SymmetryTarget.INTERLEG,
                                                                               SymmetryTarget.PERIOD] * 2):
            problem = person_problem("mid").with_values({"model": model.value, other: value})
            result = symmetrize(problem, target, (key,), start=solve(problem, STRIDE))
            rows.append({"model": model.value, "quantity": what, "thesis": thesis, "converged": result.converged,
                         "value": result.parameters[key] if result.converged else math.nan,
                         "spectral_radius": result.gait.spectral_radius if result.gait else math.nan,
                         "reason": "" if result.converged else result.reason})
    return rows


def run_all(out: Path, quick: bool = False, progress=None, workers: int | None = None) -> list[Path]:
    """The study into `out` (results/ch3/critical); the continuations on `workers` processes.
    `quick`: the critical mass ratio at 16 cm only."""
    out = Path(out)
    todo = parts()
    if quick:
        todo = [p for p in todo if p.parameter == "mass_ratio" and p.length == BASE_LENGTH]
    results = parallel_map(part_rows, todo, workers, progress, lambda p: p.name,
                           PartialTable(out / "branches.partial.csv"))
    rows = [row for part in results for row in part]
    written = [write_csv(out / "branches.csv", rows)]
    table = critical_rows(rows)
    written.append(write_csv(out / "critical_values.csv", table))
    checks = parallel_map(pivot_check, pivot_tasks(table), workers, progress,
                          lambda t: f"{t[0]}, {t[1]}, {t[3]}: 3000 pivots",
                          PartialTable(out / "pivot_checks.partial.csv"))
    written.append(write_csv(out / "pivot_checks.csv", checks))
    if not quick:
        written.append(write_csv(out / "effective_lengths.csv", effective_lengths()))
        written.append(write_csv(out / "gamma_crossings.csv", gamma_crossings()))
        written.append(write_csv(out / "symmetric_feet.csv", symmetric_feet()))
    from gaitopt.studies.figures import critical_values_figure

    critical_values_figure(rows, table, out / "fig_critical_values.png")
    return [*written, out / "fig_critical_values.png"]


def read_tables(out: Path) -> dict[str, list[dict]]:
    """The study's CSV tables by name (missing ones empty)."""
    names = ("critical_values", "pivot_checks", "effective_lengths", "gamma_crossings", "symmetric_feet")
    return {name: read_csv(out / f"{name}.csv") if (out / f"{name}.csv").exists() else [] for name in names}


