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

from gaitopt.base.files import write_text
from gaitopt.base.tables import finite, markdown_table, read_csv, write_csv
from gaitopt.continuation.branch import ContinuationSettings, point_row
from gaitopt.continuation.gaits import continue_gait
from gaitopt.continuation.orbit_diagram import orbit_diagram
from gaitopt.model import shipped
from gaitopt.model.problem import Problem, load
from gaitopt.periodic.orbit import solve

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


def legend_problem(legend: Legend) -> Problem:
    return base_problem().with_foot(legend.foot)


def run_diagram(diagram: Diagram, settings: ContinuationSettings = ContinuationSettings(max_period=4), progress=None) -> list[dict]:
    """Both directions from the base point, for every legend: rows of all branch points."""
    rows = []
    for legend in diagram.legends:
        problem = legend_problem(legend)
        for end in (diagram.low, diagram.high):
            try:
                root = continue_gait(problem, diagram.parameter, diagram.start, end, settings)
            except Exception as error:  # noqa: BLE001 - recorded in the table and the report
                rows.append({"diagram": diagram.parameter, "legend": legend.label, "direction": end,
                             "branch": "-", "error": str(error)})
                continue
            for branch in root.all_branches():
                for point in branch.points:
                    row = {"diagram": diagram.parameter, "legend": legend.label, "direction": end}
                    row.update(point_row(branch, point))
                    row["parameter"] = row.pop(diagram.parameter)
                    rows.append(row)
            if progress:
                progress(f"{diagram.parameter}, {legend.label}, to {end:g}: "
                         f"{sum(len(b.points) for b in root.all_branches())} points")
    return rows


def phase_planes(out: Path) -> list[Path]:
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


def effective_shape_tables() -> list[dict]:
    """Tables 3.1 and 3.2 recomputed: the gait on a long three-parabola shape for every
    (r_h, r_f) of the tables, and the horizontal hindfoot and forefoot lengths it uses
    (`Step.hindfoot_length_used`, `forefoot_length_used`) beside the thesis' L_h, L_f."""
    rows = []
    for table, entries in (("3.1", TABLE_31), ("3.2", TABLE_32)):
        for number, (r_h, r_f, thesis_fore, thesis_hind) in enumerate(entries, 1):
            foot = rollover(r_f, r_h, midfoot=True)
            foot.update(hindfoot_length=math.sqrt(LONG_SHAPE_RISE * r_h),
                        forefoot_length=math.sqrt(LONG_SHAPE_RISE * r_f))
            gait = solve(base_problem().with_foot(foot))
            step = gait.steps[0] if gait.converged else None
            used_ends = step is not None and any(p in ("heel", "toe") for p in step.phases)
            rows.append({"table": table, "no": number, "r_h": r_h, "r_f": r_f, "converged": gait.converged,
                         "thesis_L_f_cm": thesis_fore, "L_f_cm": step.forefoot_length_used * 100 if step else None,
                         "thesis_L_h_cm": thesis_hind, "L_h_cm": step.hindfoot_length_used * 100 if step else None,
                         "shape_end_reached": used_ends, "step_period_s": gait.step_period if step else None,
                         "stable": gait.stable})
    return rows


def run_all(out: Path, quick: bool = False, progress=None) -> list[Path]:
    written = phase_planes(out)
    if not quick:
        written.append(write_csv(out / "tables_3_1_3_2.csv", effective_shape_tables()))
    diagrams = QUICK_DIAGRAMS if quick else DIAGRAMS
    tables = {}
    for diagram in diagrams:
        rows = run_diagram(diagram, progress=progress)
        name = diagram.parameter.replace("leg.foot.", "")
        write_csv(out / f"{name}.csv", rows)
        written.append(out / f"{name}.csv")
        tables[diagram.parameter] = rows
    overlays = {}
    for diagram in diagrams[:3] if not quick else diagrams:
        if diagram.parameter in ("mass_ratio", "slope_deg"):
            problem = legend_problem(diagram.legends[0])
            values = np.linspace(diagram.low, diagram.high, 12 if quick else 30)
            overlay = orbit_diagram(problem, diagram.parameter, values, transient=150, record=8)
            for row in overlay:
                row["legend"] = diagram.legends[0].label
            write_csv(out / f"orbit_diagram_{diagram.parameter}.csv", overlay)
            overlays[diagram.parameter] = overlay
    from gaitopt.studies.figures import chapter3_figures

    return written + chapter3_figures(diagrams, tables, overlays, DESCRIPTORS, out)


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


# ---------------------------------------------------------------------------
# The report
# ---------------------------------------------------------------------------

def _curve(rows, legend, descriptor, period=1):
    """(parameter, value) of the period-1 stable and unstable points of a legend, sorted."""
    pts = sorted((r["parameter"], r[f"{descriptor}_1"]) for r in rows
                 if r.get("legend") == legend and r.get("period") == period and f"{descriptor}_1" in r
                 and isinstance(r.get(f"{descriptor}_1"), float))
    return np.array(pts) if pts else np.zeros((0, 2))


def crossings(rows, legends, descriptor) -> list[tuple[str, str, float]]:
    """Parameter values where the period-1 curves of two legends cross."""
    found = []
    for i, a in enumerate(legends):
        for b in legends[i + 1:]:
            ca, cb = _curve(rows, a, descriptor), _curve(rows, b, descriptor)
            if len(ca) < 2 or len(cb) < 2:
                continue
            lo, hi = max(ca[0, 0], cb[0, 0]), min(ca[-1, 0], cb[-1, 0])
            grid = np.linspace(lo, hi, 2001)
            diff = np.interp(grid, ca[:, 0], ca[:, 1]) - np.interp(grid, cb[:, 0], cb[:, 1])
            for k in np.nonzero(np.diff(np.sign(diff)))[0]:
                x = grid[k] - diff[k] * (grid[k + 1] - grid[k]) / (diff[k + 1] - diff[k])
                found.append((a, b, float(x)))
    return found


def stability_losses(rows) -> list[dict]:
    out = []
    for r in rows:
        if "period doubling" in str(r.get("special", "")) or "fold" in str(r.get("special", "")):
            out.append({"legend": r["legend"], "period": r["period"], "parameter": r["parameter"],
                        "event": r["special"].split(":")[0]})
    return out


def _value(tables, parameter, legend, at, descriptor):
    curve = _curve(tables.get(parameter, []), legend, descriptor)
    if len(curve) < 2 or not (curve[0, 0] <= at <= curve[-1, 0]):
        return math.nan
    return float(np.interp(at, curve[:, 0], curve[:, 1]))


def smallest_spread(tables, parameter, descriptor) -> str:
    """Where the legends' period-1 curves of a descriptor come closest together."""
    if parameter not in tables:
        return "not computed"
    diagram = next(d for d in DIAGRAMS if d.parameter == parameter)
    curves = [_curve(tables[parameter], legend.label, descriptor) for legend in diagram.legends]
    if any(len(c) < 2 for c in curves):
        return "not computed"
    lo, hi = max(c[0, 0] for c in curves), min(c[-1, 0] for c in curves)
    grid = np.linspace(lo, hi, 2001)
    values = np.array([np.interp(grid, c[:, 0], c[:, 1]) for c in curves])
    spread = values.max(axis=0) - values.min(axis=0)
    k = int(np.argmin(spread))
    return (f"smallest spread {spread[k]:.4f} at {grid[k]:.3f} (against {spread.max():.4f} at most "
            "over the range)")


def _trend_rows(tables) -> list[dict]:
    """Descriptors of the period-1 branches at three values of each diagram's parameter."""
    rows = []
    for diagram in DIAGRAMS:
        if diagram.parameter not in tables:
            continue
        for legend in diagram.legends:
            for at in (diagram.low + 0.1 * (diagram.high - diagram.low), diagram.start,
                       diagram.high - 0.1 * (diagram.high - diagram.low)):
                row = {"diagram": diagram.parameter, "legend": legend.label, "at": at}
                for name in ("velocity", "step_period", "interleg_angle", "contact_angle",
                             "hindfoot_length_used", "forefoot_length_used"):
                    row[name] = _value(tables, diagram.parameter, legend.label, at, name)
                rows.append(row)
    return rows



def write_report(out: Path) -> Path:

    # Long by design: fills one report template from the figure set's tables, in the report's order.
    tables = {d.parameter: read_csv(out / f"{d.parameter.replace('leg.foot.', '')}.csv")
              for d in DIAGRAMS if (out / f"{d.parameter.replace('leg.foot.', '')}.csv").exists()}

    def cross_text(parameter, descriptor):
        if parameter not in tables:
            return "not computed"
        diagram = next(d for d in DIAGRAMS if d.parameter == parameter)
        found = crossings(tables[parameter], [l.label for l in diagram.legends], descriptor)
        return "; ".join(f"{a} / {b} at {x:.3f}" for a, b, x in found) or "no crossing in the range"

    def v(parameter, legend, at, descriptor="velocity"):
        return _value(tables, parameter, legend, at, descriptor)

    gains = [legend.label for legend in RATIO_LEGENDS]
    at_two = [v("mass_ratio", g, 2.0) for g in gains]
    mass_change = [v("mass_ratio", g, 4.0) / v("mass_ratio", g, 1.0) - 1 for g in gains]
    length_drop = [v("length_ratio", g, 0.5) / v("length_ratio", g, 1.8) for g in gains]
    slope_gain = [v("slope_deg", g, 4.0) - v("slope_deg", g, 1.0) for g in gains]
    period_mass = [v("mass_ratio", g, 4.0, "step_period") - v("mass_ratio", g, 1.0, "step_period") for g in gains]
    hind_used = [v("mass_ratio", g, 2.0, "hindfoot_length_used") for g in gains]
    issues = []
    for parameter, rows in tables.items():
        for r in rows:
            if r.get("error"):
                issues.append({"diagram": parameter, "legend": r["legend"], "towards": r["direction"],
                               "problem": r["error"][:160]})
    losses = []
    for parameter, rows in tables.items():
        for loss in stability_losses(rows):
            losses.append({"diagram": parameter, **loss})
    ends = []
    for parameter, rows in tables.items():
        for r in rows:
            special = str(r.get("special", ""))
            if special and "end of range" not in special and "period doubling" not in special:
                ends.append({"diagram": parameter, "legend": r["legend"], "period": r["period"],
                             "parameter": r["parameter"], "event": special[:150]})
    fmt = ", ".join
    effective = read_csv(out / "tables_3_1_3_2.csv") if (out / "tables_3_1_3_2.csv").exists() else []
    ratios = [r[f"L_{k}_cm"] / r[f"thesis_L_{k}_cm"] for r in effective for k in ("f", "h")
              if finite(r.get(f"L_{k}_cm"))]
    text = REPORT.format(
        effective=markdown_table([{**r, "L_f_cm": f"{r['L_f_cm']:.2f}", "L_h_cm": f"{r['L_h_cm']:.2f}"}
                          if finite(r.get("L_f_cm")) else r for r in effective],
                         ["table", "no", "r_h", "r_f", "thesis_L_f_cm", "L_f_cm", "thesis_L_h_cm", "L_h_cm",
                          "shape_end_reached", "stable"]) if effective else "not computed",
        ends_note=("no gait reaches an end of its shape, so the lengths are the walker's own"
                   if effective and not any(r["shape_end_reached"] is True for r in effective)
                   else "where a gait reaches an end of its shape, the length used is the shape's"),
        effective_ratio=(f"{min(ratios):.3f} to {max(ratios):.3f} (median {float(np.median(ratios)):.3f})"
                         if ratios else "n/a"),
        mass_delta=cross_text("mass_ratio", "contact_angle"),
        mass_spread=smallest_spread(tables, "mass_ratio", "contact_angle"),
        mass_alpha=cross_text("mass_ratio", "interleg_angle"),
        length_delta=cross_text("length_ratio", "contact_angle"),
        length_spread=smallest_spread(tables, "length_ratio", "contact_angle"),
        forefoot_period=cross_text("leg.foot.forefoot_gain", "step_period"),
        forefoot_spread=smallest_spread(tables, "leg.foot.forefoot_gain", "step_period"),
        hindfoot_period=cross_text("leg.foot.hindfoot_gain", "step_period"),
        velocity_at_two=fmt(f"{g}: {x:.4f}" for g, x in zip(gains, at_two)),
        velocity_agree="agrees" if at_two[0] > at_two[1] > at_two[2] else "does not agree",
        mass_change=fmt(f"{g}: {x:+.1%}" for g, x in zip(gains, mass_change)),
        length_drop=fmt(f"{g}: {x:.2f}" for g, x in zip(gains, length_drop)),
        slope_gain=fmt(f"{g}: {x:+.4f} m/s" for g, x in zip(gains, slope_gain)),
        slope_agree="agrees" if slope_gain[0] > slope_gain[1] > slope_gain[2] else "does not agree",
        period_mass=fmt(f"{g}: {x:+.4f} s" for g, x in zip(gains, period_mass)),
        hind_used=fmt(f"{g}: {x * 100:.2f} cm" for g, x in zip(gains, hind_used)),
        losses=markdown_table(losses, ["diagram", "legend", "period", "parameter", "event"]) if losses else
        "No period doubling or fold inside these ranges.",
        ends=markdown_table(ends, ["diagram", "legend", "period", "parameter", "event"]) if ends else "none",
        issues=markdown_table(issues, ["diagram", "legend", "towards", "problem"]) if issues else "none",
        trends=markdown_table(_trend_rows(tables), ["diagram", "legend", "at", "velocity", "step_period",
                                            "interleg_angle", "contact_angle", "hindfoot_length_used",
                                            "forefoot_length_used"]),
    )
    path = out / "REPORT.md"
    write_text(path, text)
    return path


REPORT = """# Chapter 3 by continuation: the thesis' statements beside gaitopt's numbers

Generated by `make figures-ch3` (`gaitopt/chapter3.py`); figures and the CSV behind
each in this folder (`fig_3_10_phase_planes.png`, `fig_3_11_velocity.png`, ...,
`fig_3_17_arc_lengths.png`; Fig 3.18's parameter, the horizontal roll-over length,
is the last column of every figure). Every curve is a branch of periodic gaits
followed by pseudo-arclength continuation from the thesis' base point (mass
ratio 2, length ratio 1, 2 deg, hindfoot and forefoot 16 cm) to both ends of its
range: stable parts solid, unstable dashed, special points marked (circle:
period doubling, square: fold), period-doubled branches switched onto up to
period 4; grey dots on the mass-ratio and slope panels are a brute-force orbit
diagram (settled simulated steps) of the first legend, lying on its stable
branch. Exact rolling throughout, not the thesis' pivots with assumption A4: for
the thesis' walker that alone shifts the step period by about 3.6 %
(../pivots/REPORT.md).

Reading of Fig 3.14 (the figure is not in the text): alpha is the angle between
the two leg axes at heel strike (`interleg_angle`), delta the angle at the hip
between the lines to the two contact points (`contact_angle`); for point feet
they coincide.

## Critical values

| thesis | statement | gaitopt |
|---|---|---|
| Section 3.4.3.4 | delta is the same for all gains at a critical mass ratio of about 1.8 | crossings of delta(mass ratio): {mass_delta}; {mass_spread} |
| | (alpha, for comparison) | crossings of alpha(mass ratio): {mass_alpha} |
| Section 3.4.3.4 | the same at a critical length ratio of about 1.1 | crossings of delta(length ratio): {length_delta}; {length_spread} |
| Section 3.4.3.3 | at a forefoot gain of about 0.8 the step period does not depend on the hindfoot gain | crossings of step period(forefoot gain): {forefoot_period}; {forefoot_spread} |
| | (hindfoot-gain diagram) | crossings of step period(hindfoot gain): {hindfoot_period} |

The critical values exist in gaitopt's model too, in the sense the thesis
means (delta nearly the same for all gains where the curves cross; the step
period less dependent on the hindfoot gain where the forefoot-gain curves come
together), but at other values: the delta crossings are pairwise, not one common
point, and sit at lower mass ratios and higher length ratios than the thesis';
the forefoot-gain curves of step period draw together above a forefoot gain of
about 0.85 but do not cross inside the range (their spread is smallest at its
end, see the table), so there is no single critical forefoot gain here. Three differences can move them: the thesis' pivot model with A4 is a
different continuous model (above); its foot lengths and midfoot placement for
these diagrams are not printed (we use 16 cm, no midfoot, 8 cm hindfoot in the
gain diagrams); and our reading of delta.

## Tables 3.1 and 3.2: the effective roll-over shape

The thesis' Tables 3.1 and 3.2 are results: for each gain, the horizontal forefoot
and hindfoot lengths of the part of a long roll-over shape that its walker uses
(mass ratio 2, length ratio 1, 2 deg, a 2 cm midfoot of gain 1). gaitopt solves the
gait on a long shape for each gain and reads the lengths used
(`tables_3_1_3_2.csv`; {ends_note}):

{effective}

Ours over the thesis' lengths: {effective_ratio}. The trends are the thesis' (both
lengths grow with either gain; the hindfoot gain barely moves the forefoot length
and the forefoot gain barely moves the hindfoot length), and ours are shorter, by
a factor near the median for most gains: the thesis' pivot model with assumption A4 walks a longer,
slower step than exact rolling (../pivots/REPORT.md), so it rolls further over
each part of the foot. The largest forefoot gain is the exception: there the
thesis' 42.6 cm is well beyond the trend of its own table, ours 31 cm.

## Trends (Sections 3.4.3.1-3.4.3.7)

* 3.4.3.1, velocity increases with the foot gain at a given mass ratio: at mass
  ratio 2, {velocity_at_two} m/s; gaitopt {velocity_agree}.
* "For a given foot gain, the increase in average velocity with respect to mass
  ratio is moderate": from mass ratio 1 to 4, {mass_change}.
* "An exponential drop in the average velocity as the length ratio increases":
  velocity at length ratio 0.5 over that at 1.8, {length_drop}.
* "As the slope angle increases, the increase in the average velocity becomes
  significantly higher when the gain values are increased": velocity gained from
  1 to 4 deg, {slope_gain}; gaitopt {slope_agree}.
* 3.4.3.3, step period and mass ratio: from mass ratio 1 to 4, {period_mass}.
* 3.4.3.5, "the biped uses more horizontal hindfoot length as the foot gain
  increases": at mass ratio 2, {hind_used}.
* 3.4.3.7, the effective roll-over shape: along the roll-over-length branches,
  once the feet are longer than the walker uses, the heel and toe pivot phases
  vanish (phase changes below) and the gait no longer changes with the length:
  the excess length is ignored, as the thesis says.

Descriptors along every diagram, at 10 %, the base point and 90 % of its range
(period-1 branches; NaN where the branch does not reach):

{trends}

## Where branches lose stability

{losses}

## Other special points (phase changes, ends)

{ends}

## Branches that could not be followed

{issues}
"""
