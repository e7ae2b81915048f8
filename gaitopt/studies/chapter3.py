"""The thesis' Chapter 3 figure set by continuation (`make figures-ch3`).

Phase-plane limit cycles for Table 3.3 (Fig 3.10), and bifurcation diagrams
against mass ratio, length ratio, slope, forefoot gain, hindfoot gain and
horizontal roll-over length for Table 3.4's legends (Figs 3.11-3.18), each
branch followed from the thesis' base point (mass ratio 2, length ratio 1,
2 deg) towards both ends of its range, stable and unstable parts, with
period-doubled branches switched onto.

Settings the thesis leaves open, and our choices:
* hindfoot and forefoot lengths 16 cm (the value of its Section 3.3.5.2)
  wherever a diagram does not vary them;
* the gain diagrams keep the other gain at its legend value and start from the
  varied gain at 0.8 (forefoot) and 0.5 (hindfoot), the values of Table 3.3;
  their hindfoot is 8 cm (`GAIN_HINDFOOT`), so that gains down to 0.01 give
  shapes that stay below the hip;
* "horizontal roll-over shape length" varies the hindfoot and forefoot lengths
  together (`rollover_length`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitopt.base.tables import read_csv, write_csv
from gaitopt.continuation.branch import ContinuationSettings, point_row
from gaitopt.continuation.gaits import continue_gait
from gaitopt.continuation.orbit_diagram import orbit_diagram
from gaitopt.model import shipped
from gaitopt.model.keys import ContactModel
from gaitopt.model.problem import Problem, load
from gaitopt.periodic.orbit import solve
from gaitopt.studies.parallel import PartialTable, StagePart, parallel_parts

PROBLEMS = shipped.PROBLEMS
LENGTH = 0.16
GAIN_HINDFOOT = 0.08
"""Hindfoot length of the gain diagrams: a 16 cm hindfoot with gain 0.01 would rise
2.6 m above the ankle; 8 cm keeps every legend's shape below the hip."""


def rollover(r_f: float, r_h: float, length: float = LENGTH, midfoot: bool = False,
             hindfoot: float | None = None) -> dict:
    foot = {"kind": "rollover", "forefoot_gain": r_f, "hindfoot_gain": r_h,
            "hindfoot_length": length if hindfoot is None else hindfoot, "forefoot_length": length}
    if midfoot:
        foot.update(midfoot_length=0.02, midfoot_gain=1.0)
    return foot


POINT = {"kind": "point"}


@dataclass(frozen=True)
class Legend:
    label: str
    foot: dict


@dataclass(frozen=True)
class Diagram:
    parameter: str
    title: str
    start: float
    low: float
    high: float
    legends: tuple[Legend, ...]


RATIO_LEGENDS = (Legend("r_f = r_h = 0.8", rollover(0.8, 0.8)), Legend("r_f = r_h = 0.5", rollover(0.5, 0.5)),
                 Legend("point feet", POINT))
DIAGRAMS = (
    Diagram("mass_ratio", "mass ratio m_H / m", 2.0, 0.5, 5.0, RATIO_LEGENDS),
    Diagram("length_ratio", "length ratio b / a", 1.0, 0.4, 2.0, RATIO_LEGENDS),
    Diagram("slope_deg", "slope (deg)", 2.0, 0.5, 5.0, RATIO_LEGENDS),
    Diagram("leg.foot.forefoot_gain", "forefoot gain r_f (m)", 0.8, 0.3, 1.2,
            tuple(Legend(f"r_h = {r}", rollover(0.8, r, midfoot=True, hindfoot=GAIN_HINDFOOT))
                  for r in (0.5, 0.2, 0.01))),
    Diagram("leg.foot.hindfoot_gain", "hindfoot gain r_h (m)", 0.5, 0.01, 0.9,
            tuple(Legend(f"r_f = {r}", rollover(r, 0.5, midfoot=True, hindfoot=GAIN_HINDFOOT))
                  for r in (1.0, 0.8, 0.5))),
    Diagram("rollover_length", "horizontal roll-over length L_h = L_f (m)", LENGTH, 0.04, 0.30,
            tuple(Legend(f"r_f = r_h = {r}", rollover(r, r)) for r in (1.0, 0.8, 0.5))),
)
QUICK_DIAGRAMS = DIAGRAMS[:1]

DESCRIPTORS = {  # figure -> (descriptor, axis label) panels, thesis figure
    "velocity": ("Fig 3.11", [("velocity", "average velocity (m/s)")]),
    "energy": ("Fig 3.12", [("energy", "mechanical energy (J)")]),
    "step_period": ("Fig 3.13", [("step_period", "step period (s)")]),
    "interleg_angles": ("Fig 3.15", [("interleg_angle", "inter-leg angle alpha (rad)"),
                                     ("contact_angle", "inter-leg angle delta (rad)")]),
    "foot_lengths": ("Fig 3.16", [("forefoot_length_used", "forefoot length used L_f (m)"),
                                  ("hindfoot_length_used", "hindfoot length used L_h (m)")]),
    "arc_lengths": ("Fig 3.17", [("rollover_arc_used", "roll-over arc length used L_e (m)"),
                                 ("interleg_length", "inter-leg length L_i (m)")]),
}

TABLE_33 = (  # Fig 3.10 panels: (title, [(label, foot)])
    ("horizontal roll-over shape length (r_f = r_h = 0.8)",
     [("point feet", POINT), ("10 cm", rollover(0.8, 0.8, 0.10)), ("20 cm", rollover(0.8, 0.8, 0.20))]),
    ("hindfoot gain (r_f = 0.8)", [(f"r_h = {r}", rollover(0.8, r)) for r in (0.5, 0.7, 0.9)]),
    ("forefoot gain (r_h = 0.5)", [(f"r_f = {r}", rollover(r, 0.5)) for r in (0.4, 0.8, 1.0)]),
)


def base_problem() -> Problem:
    return load(PROBLEMS / "rollover_gain08.toml")


def legend_problem(legend: Legend, model: ContactModel = ContactModel.ROLLING) -> Problem:
    """The base walker on the legend's feet, with the contact model `model`."""
    problem = base_problem().with_foot(legend.foot)
    return problem if model is ContactModel.ROLLING else problem.with_values({"model": model.value})


def diagram_parts(diagram: Diagram) -> list[tuple[Diagram, Legend, float]]:
    """The independent continuations of a diagram: each legend, from the base point to each end."""
    return [(diagram, legend, end) for legend in diagram.legends for end in (diagram.low, diagram.high)]


def part_rows(part: tuple[Diagram, Legend, float],
              settings: ContinuationSettings = ContinuationSettings(max_period=4),
              model: ContactModel = ContactModel.ROLLING) -> list[dict]:
    """The rows of every branch point of one continuation of `diagram_parts` (a failure is a
    row with its error: the table and the report show the gap)."""
    diagram, legend, end = part
    problem = legend_problem(legend, model)
    try:
        root = continue_gait(problem, diagram.parameter, diagram.start, end, settings)
    except Exception as error:  # noqa: BLE001 - recorded in the table and the report
        return [{"diagram": diagram.parameter, "legend": legend.label, "direction": end, "branch": "-",
                 "error": str(error)}]
    rows = []
    for branch in root.all_branches():
        for point in branch.points:
            row = {"diagram": diagram.parameter, "legend": legend.label, "direction": end}
            row.update(point_row(branch, point))
            row["parameter"] = row.pop(diagram.parameter)
            rows.append(row)
    return rows


def diagram_stage(diagrams, settings: ContinuationSettings = ContinuationSettings(max_period=4),
                  model: ContactModel = ContactModel.ROLLING) -> list[StagePart]:
    """The continuations of every diagram (`diagram_parts`) as parts of a parallel stage."""
    return [StagePart(f"{diagram.parameter}, {legend.label}, to {end:g}", part_rows,
                      ((diagram, legend, end), settings, model))
            for diagram in diagrams for _, legend, end in diagram_parts(diagram)]


def diagram_tables(diagrams, results: list) -> dict[str, list[dict]]:
    """Every diagram's rows by parameter, from the results of its `diagram_stage` parts
    (in that order)."""
    tables, remaining = {diagram.parameter: [] for diagram in diagrams}, iter(results)
    for diagram in diagrams:
        for _ in diagram_parts(diagram):
            tables[diagram.parameter].extend(next(remaining))
    return tables


def run_diagrams(diagrams, settings: ContinuationSettings = ContinuationSettings(max_period=4), progress=None,
                 workers: int | None = None, model: ContactModel = ContactModel.ROLLING,
                 partial: PartialTable | None = None) -> dict[str, list[dict]]:
    """Every diagram's rows (both directions from the base point, for every legend), by
    parameter; the continuations run on `workers` processes (`parallel_parts`; on Ctrl-C
    the finished ones go to `partial`)."""
    (results,) = parallel_parts(diagram_stage(diagrams, settings, model), workers=workers, progress=progress,
                                partial=partial)
    return diagram_tables(diagrams, results)


# Reading the tables: the period-1 curves of a descriptor, and where legends meet.

def curve(rows, legend, descriptor, period=1):
    """(parameter, value) of the period-1 stable and unstable points of a legend, sorted by
    the parameter: each continued branch up to its first fold, so that the curve is a
    function of the parameter (beyond a fold the branch comes back as another gait)."""
    runs: dict = {}
    for r in rows:
        if (r.get("legend") == legend and r.get("period") == period
                and isinstance(r.get(f"{descriptor}_1"), float)):
            runs.setdefault((r.get("direction"), r.get("branch")), []).append((r["parameter"], r[f"{descriptor}_1"]))
    pts = []
    for run in runs.values():
        kept = run[:2]
        for point in run[2:]:
            if (point[0] - kept[-1][0]) * (kept[1][0] - kept[0][0]) <= 0:
                break
            kept.append(point)
        pts += kept
    pts.sort()
    return np.array(pts) if pts else np.zeros((0, 2))


def crossings(rows, legends, descriptor) -> list[tuple[str, str, float]]:
    """Parameter values where the period-1 curves of two legends cross."""
    found = []
    for i, a in enumerate(legends):
        for b in legends[i + 1:]:
            ca, cb = curve(rows, a, descriptor), curve(rows, b, descriptor)
            if len(ca) < 2 or len(cb) < 2:
                continue
            lo, hi = max(ca[0, 0], cb[0, 0]), min(ca[-1, 0], cb[-1, 0])
            grid = np.linspace(lo, hi, 2001)
            diff = np.interp(grid, ca[:, 0], ca[:, 1]) - np.interp(grid, cb[:, 0], cb[:, 1])
            # strictly between two grid points, or on one (counted once, not as two sign changes)
            between = np.nonzero(diff[:-1] * diff[1:] < 0)[0]
            at = [(k, float(grid[k])) for k in np.nonzero(diff == 0)[0]]
            at += [(k, float(grid[k] - diff[k] * (grid[k + 1] - grid[k]) / (diff[k + 1] - diff[k]))) for k in between]
            found += [(a, b, x) for _, x in sorted(at)]
    return found


def closest_approach(rows, legends, descriptor) -> tuple[float, float, float] | None:
    """(parameter, spread, largest spread): where the legends' period-1 curves of a
    descriptor come closest together (spread: largest minus smallest value there)."""
    curves = [curve(rows, legend, descriptor) for legend in legends]
    if any(len(c) < 2 for c in curves):
        return None
    lo, hi = max(c[0, 0] for c in curves), min(c[-1, 0] for c in curves)
    grid = np.linspace(lo, hi, 2001)
    values = np.array([np.interp(grid, c[:, 0], c[:, 1]) for c in curves])
    spread = values.max(axis=0) - values.min(axis=0)
    k = int(np.argmin(spread))
    return float(grid[k]), float(spread[k]), float(spread.max())


def phase_planes(out: Path) -> list[Path]:
    """Fig 3.10: the gaits of Table 3.3's feet, their table and their phase planes (drawn
    where they are solved: a part of the figure set's stage)."""
    from gaitopt.plots.gaits import phase_plane_panels

    panels, rows = [], []
    for title, cases in TABLE_33:
        gaits = []
        for label, foot in cases:
            gait = solve(base_problem().with_foot(foot))
            gaits.append((label, gait))
            rows.append({"panel": title, "case": label, "converged": gait.converged,
                         "step_period_s": gait.step_period if gait.converged else None,
                         "stable": gait.stable})
        panels.append((title, gaits))
    write_csv(out / "phase_planes.csv", rows)
    phase_plane_panels(panels, out / "fig_3_10_phase_planes.png")
    return [out / "phase_planes.csv", out / "fig_3_10_phase_planes.png"]


# Thesis Tables 3.1 and 3.2 (results, Section 3.4.1): per (r_h, r_f), the horizontal
# forefoot and hindfoot lengths L_f, L_h (cm) of the effective roll-over shape, the part
# of a long shape the walker uses (mass ratio 2, length ratio 1, 2 deg, midfoot 2 cm of
# gain 1).
TABLE_31 = tuple(zip([0.5] * 11, (0.33, 0.41, 0.49, 0.57, 0.65, 0.73, 0.81, 0.89, 0.97, 1.05, 1.13),
                     (5.13, 6.67, 8.37, 10.22, 12.3, 14.7, 17.47, 20.51, 24.68, 30.12, 42.55),
                     (8.27, 8.41, 8.57, 8.7, 8.9, 9.07, 9.29, 9.58, 9.92, 10.46, 11.93)))
TABLE_32 = tuple(zip((0.01, 0.09, 0.17, 0.25, 0.33, 0.41, 0.49, 0.57, 0.65), [0.5] * 9,
                     (7.86, 7.98, 8.08, 8.18, 8.33, 8.39, 8.57, 8.67, 8.78),
                     (0.13, 1.25, 2.45, 3.75, 5.15, 6.69, 8.34, 10.16, 12.15)))
LONG_SHAPE_RISE = 0.25
"""The extents of the long shapes: each parabola runs until it rises this far (m) above
its start, L = sqrt(0.25 r), well past what any of these gaits uses and below the hip."""


def effective_shape_tables(model: ContactModel = ContactModel.ROLLING) -> list[dict]:
    """Tables 3.1 and 3.2 recomputed: the gait on a long three-parabola shape for every
    (r_h, r_f) of the tables, and the horizontal hindfoot and forefoot lengths it uses
    (`Step.hindfoot_length_used`, `forefoot_length_used`) beside the thesis' L_h, L_f."""
    rows = []
    for table, entries in (("3.1", TABLE_31), ("3.2", TABLE_32)):
        for number, (r_h, r_f, thesis_fore, thesis_hind) in enumerate(entries, 1):
            foot = rollover(r_f, r_h, midfoot=True)
            foot.update(hindfoot_length=math.sqrt(LONG_SHAPE_RISE * r_h),
                        forefoot_length=math.sqrt(LONG_SHAPE_RISE * r_f))
            gait = solve(legend_problem(Legend("", foot), model))
            step = gait.steps[0] if gait.converged else None
            used_ends = step is not None and any(p in ("heel", "toe") for p in step.phases)
            rows.append({"table": table, "no": number, "r_h": r_h, "r_f": r_f, "converged": gait.converged,
                         "thesis_L_f_cm": thesis_fore, "L_f_cm": step.forefoot_length_used * 100 if step else None,
                         "thesis_L_h_cm": thesis_hind, "L_h_cm": step.hindfoot_length_used * 100 if step else None,
                         "shape_end_reached": used_ends, "step_period_s": gait.step_period if step else None,
                         "stable": gait.stable})
    return rows


def overlay_rows(diagram: Diagram, samples: int) -> list[dict]:
    """The brute-force orbit diagram drawn over a diagram: its first legend's walk at
    `samples` values across the range, each from the previous value's attractor."""
    legend = diagram.legends[0]
    values = np.linspace(diagram.low, diagram.high, samples)
    rows = orbit_diagram(legend_problem(legend), diagram.parameter, values, transient=150, record=8)
    for row in rows:
        row["legend"] = legend.label
    return rows


def run_all(out: Path, quick: bool = False, progress=None, workers: int | None = None) -> list[Path]:
    """The figure set into `out`.  The diagrams' continuations, the brute-force orbit
    diagrams, Tables 3.1-3.2 and Fig 3.10 are the parts of one stage on `workers`
    processes, the longest (the orbit diagrams, each a walk of 30 values one after
    another) first; Figs 3.11-3.17 are drawn on the workers after it."""
    diagrams = QUICK_DIAGRAMS if quick else DIAGRAMS
    overlaid = [d for d in (diagrams if quick else diagrams[:3]) if d.parameter in ("mass_ratio", "slope_deg")]
    overlays = [StagePart(f"orbit diagram of {d.parameter}", overlay_rows, (d, 12 if quick else 30)) for d in overlaid]
    shape_tables = [] if quick else [StagePart("Tables 3.1-3.2", effective_shape_tables)]
    overlay_results, table_results, (written,), continuation_results = parallel_parts(
        overlays, shape_tables, [StagePart("Fig 3.10 phase planes", phase_planes, (out,))], diagram_stage(diagrams),
        workers=workers, progress=progress, partial=PartialTable(out / "diagrams.partial.csv"))
    written = list(written)
    for rows in table_results:
        written.append(write_csv(out / "tables_3_1_3_2.csv", rows))
    tables = diagram_tables(diagrams, continuation_results)
    for diagram in diagrams:
        name = diagram.parameter.replace("leg.foot.", "")
        written.append(write_csv(out / f"{name}.csv", tables[diagram.parameter]))
    overlay_tables = {}
    for diagram, rows in zip(overlaid, overlay_results):
        written.append(write_csv(out / f"orbit_diagram_{diagram.parameter}.csv", rows))
        overlay_tables[diagram.parameter] = rows
    from gaitopt.studies.figures import chapter3_figures

    return written + chapter3_figures(diagrams, tables, overlay_tables, DESCRIPTORS, out, workers)


def replot(out: Path) -> list[Path]:
    """Figs 3.11-3.17 redrawn from the CSV files in `out` (seconds, no solves; Fig 3.10
    needs its gaits and is drawn by `run_all` only)."""
    from gaitopt.studies.figures import chapter3_figures

    out = Path(out)
    diagrams = [d for d in DIAGRAMS if (out / f"{d.parameter.replace('leg.foot.', '')}.csv").exists()]
    tables = {d.parameter: read_csv(out / f"{d.parameter.replace('leg.foot.', '')}.csv") for d in diagrams}
    overlays = {d.parameter: read_csv(out / f"orbit_diagram_{d.parameter}.csv") for d in diagrams
                if (out / f"orbit_diagram_{d.parameter}.csv").exists()}
    return chapter3_figures(diagrams, tables, overlays, DESCRIPTORS, out)
