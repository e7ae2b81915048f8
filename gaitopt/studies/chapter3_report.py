"""The Chapter 3 figure set's report (results/ch3/REPORT.md): the critical values, the
stability losses and the trends read from the diagrams' tables, beside the thesis'
(docs/reproducing-the-thesis.md).  The figure set itself is `chapter3`; `make
figures-ch3` runs `run_all` (re-exported here) and then `write_report`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gaitopt.base.files import write_text
from gaitopt.base.tables import finite, markdown_table, read_csv
from gaitopt.studies.chapter3 import (
    DIAGRAMS,
    RATIO_LEGENDS,
    closest_approach,
    crossings,
    curve,
    run_all,
)
from gaitopt.studies.critical_values_report import cause_table, effective_words

__all__ = ["run_all", "write_report", "crossings", "closest_approach", "stability_losses", "smallest_spread"]


def stability_losses(rows) -> list[dict]:
    out = []
    for r in rows:
        if "period doubling" in str(r.get("special", "")) or "fold" in str(r.get("special", "")):
            out.append({"legend": r["legend"], "period": r["period"], "parameter": r["parameter"],
                        "event": r["special"].split(":")[0]})
    return out


def _value(tables, parameter, legend, at, descriptor):
    points = curve(tables.get(parameter, []), legend, descriptor)
    if len(points) < 2 or not (points[0, 0] <= at <= points[-1, 0]):
        return math.nan
    return float(np.interp(at, points[:, 0], points[:, 1]))


def smallest_spread(tables, parameter, descriptor) -> str:
    """Where the legends' period-1 curves of a descriptor come closest together, in words."""
    if parameter not in tables:
        return "not computed"
    diagram = next(d for d in DIAGRAMS if d.parameter == parameter)
    closest = closest_approach(tables[parameter], [legend.label for legend in diagram.legends], descriptor)
    if closest is None:
        return "not computed"
    at, spread, largest = closest
    return f"smallest spread {spread:.4f} at {at:.3f} (against {largest:.4f} at most over the range)"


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
        causes=cause_table(out / "critical") or "Not computed: run `make critical-values`.",
        effective_a4=effective_words(out / "critical"),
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

Generated by `make figures-ch3` (`gaitopt/studies/chapter3.py`); figures and the CSV behind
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
end, see the table), so there is no single critical forefoot gain here.

### What moves them: each cause changed alone

Three differences could move them: the thesis' pivot model with A4 is a
different continuous model (above); its foot lengths for these diagrams are not
printed (we use 16 cm, 8 cm hindfoot in the gain diagrams); and our reading of
delta.  `make critical-values` changes one at a time
([critical/REPORT.md](critical/REPORT.md), `fig_critical_values.png` there): the
contact model (exact rolling, the A4 limit, and the thesis' own 3000 pivots at the
A4 limit's crossings), the foot length, and the reading (delta at the contacts,
alpha, the inter-leg length L_i).  Values are crossings of two legends' curves.

{causes}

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
a factor near the median for most gains. The A4 limit of the thesis' pivot model
walks a longer, slower step (../pivots/REPORT.md) but does not account for the
factor: {effective_a4} (critical/REPORT.md, the same gaits with only the contact
model changed). The largest forefoot gain is the exception: there the thesis' 42.6
cm is well beyond the trend of its own table, ours 31 cm.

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
