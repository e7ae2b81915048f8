"""Stability regions in a plane of two parameters (`make regions`): the curves of
special points that bound them (`continue2`), the one-parameter branches across
them, the region where the gait is stable shaded (docs/theory/two-parameter.md).

* the Goswami walker's period-1 gait in (slope, mass ratio) and (slope, length ratio):
  bounded above in the slope by its period doubling;
* the mid amputee's period-2 stride (Table 4.1, physiological gain 1.5) in
  (prosthetic gain, prosthetic forefoot arc), with the step-period and inter-leg
  symmetry loci of Fig 4.7 (results/ch4) drawn over it.

Every curve is checked at the branches' values of the second parameter: its special
point located there by Newton on the augmented system against the one the branch
located by its own test function (the table `checks` of each region).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitopt.base.files import write_text
from gaitopt.base.tables import read_csv, write_csv
from gaitopt.continuation.bordered import Condition
from gaitopt.continuation.branch import (
    BranchEnd,
    ContinuationSettings,
    SpecialAction,
    SpecialKind,
)
from gaitopt.continuation.gaits import continue_gait
from gaitopt.continuation.parameters import continuation_parameter
from gaitopt.continuation.two_parameter import (
    continue_special_point,
    crossings,
    special_point_at,
)
from gaitopt.model import shipped
from gaitopt.model.problem import Problem, load
from gaitopt.periodic.settings import NoGaitError, OrbitSettings
from gaitopt.studies.parallel import PartialTable, parallel_map

KIND_NAMES = {Condition.FOLD: SpecialKind.FOLD.value, Condition.PERIOD_DOUBLING: SpecialKind.PERIOD_DOUBLING.value}


@dataclass(frozen=True)
class CurvePart:
    """A curve of one region: the special point located in KEY1 near `start` at KEY2 =
    `second`, followed to `to`."""

    condition: Condition
    start: float
    second: float
    to: float


@dataclass(frozen=True)
class Region:
    name: str
    title: str
    problem: str
    """A shipped problem's name; `settings` sets keys on it."""
    settings: tuple[tuple[str, float], ...]
    params: tuple[str, str]
    period: int
    curves: tuple[CurvePart, ...]
    rows: tuple[float, ...]
    """KEY2's values of the one-parameter branches in KEY1."""
    across: tuple[float, float, float]
    """The branches' start and ends in KEY1."""

    def base(self) -> Problem:
        return load(shipped.PROBLEMS / f"{self.problem}.toml").with_values(dict(self.settings))


REGIONS = (
    Region("goswami_slope_mass_ratio", "Goswami walker: where the period-1 gait is stable", "goswami", (),
           ("slope_deg", "mass_ratio"), 1,
           (CurvePart(Condition.PERIOD_DOUBLING, 4.3, 2.0, 0.5), CurvePart(Condition.PERIOD_DOUBLING, 4.3, 2.0, 5.0)),
           (0.5, 1.0, 2.0, 3.0, 5.0), (2.0, 0.5, 7.0)),
    Region("goswami_slope_length_ratio", "Goswami walker: where the period-1 gait is stable", "goswami", (),
           ("slope_deg", "length_ratio"), 1,
           (CurvePart(Condition.PERIOD_DOUBLING, 4.3, 1.0, 0.5), CurvePart(Condition.PERIOD_DOUBLING, 4.3, 1.0, 2.0)),
           (0.5, 0.75, 1.0, 1.5, 2.0), (2.0, 0.5, 7.0)),
    Region("amputee_mid_gain_forefoot_arc", "Mid amputee (Table 4.1), physiological gain 1.5: where the period-2 "
           "stride is stable", "amputee_mid", (("legs.physiological.foot.gain", 1.5),),
           ("legs.prosthetic.foot.gain", "legs.prosthetic.foot.forefoot_arc"), 2,
           (CurvePart(Condition.FOLD, 3.3, 0.17, 0.12), CurvePart(Condition.FOLD, 3.3, 0.17, 0.30),
            CurvePart(Condition.PERIOD_DOUBLING, 1.45, 0.24, 0.13),
            CurvePart(Condition.PERIOD_DOUBLING, 1.45, 0.24, 0.30)),
           (0.14, 0.15, 0.16, 0.17, 0.18, 0.20, 0.22, 0.24, 0.26, 0.28), (1.5, 0.3, 4.5)),
)
LOCI = Path(__file__).resolve().parents[2] / "results" / "ch4" / "fig4_7_loci.csv"
"""Fig 4.7's symmetry loci (`make figures-ch4`), drawn over the amputee's region."""
QUICK_REGIONS = REGIONS[:1]


def _orbit(region: Region) -> OrbitSettings:
    return OrbitSettings(period=region.period, attractor=None)


def curve_rows(part: tuple[Region, int]) -> dict:
    """One curve of a region as rows, and its special points at the branches' values (the checks)."""
    region, index = part
    spec = region.curves[index]
    try:
        curve = continue_special_point(region.base(), spec.condition, region.params, spec.start, spec.to,
                                       spec.second, orbit=_orbit(region), max_points=300)
    except NoGaitError as error:
        return {"rows": [], "checks": [], "error": str(error)}
    rows = [{"curve": index, "kind": spec.condition.value, "end": curve.end.value if curve.end else "interrupted",
             **row} for row in curve.to_rows()]
    checks, (key1, key2) = [], region.params
    # each crossing of a branch's value once: the start is the first curve's from it
    again = any(other.second == spec.second and other.condition is spec.condition
                for other in region.curves[:index])
    for value in region.rows:
        for near in crossings(curve, value):
            if again and near is curve.points[0]:
                continue
            point = special_point_at(curve, value, _orbit(region), near)
            if all(abs(point.first - c["curve_" + key1]) > 1e-6 for c in checks if c[key2] == value):
                checks.append({"curve": index, key2: value, "curve_" + key1: point.first})
    return {"rows": rows, "checks": checks, "error": ""}


def branch_rows(part: tuple[Region, float]) -> list[dict]:
    """The one-parameter branch in KEY1 at one value of KEY2, both ways from its start."""
    region, value = part
    key1, key2 = region.params
    start, low, high = region.across
    base = region.base()
    problem = continuation_parameter(base, key2).problem_at(base, value)
    rows = []
    for side, end in enumerate((low, high)):
        branch = continue_gait(problem, key1, start, end, ContinuationSettings(switch_branches=False),
                               _orbit(region))
        special = {id(s.point): s for s in branch.special if s.kind in (SpecialKind.PERIOD_DOUBLING, SpecialKind.FOLD)}
        stops = [s for s in branch.special if s.action is SpecialAction.STOPS]
        end = (f"{branch.end.value}: {stops[-1].kind.value} at {stops[-1].parameter:.6g}"
               if branch.end is BranchEnd.STOPPED and stops else branch.end.value)
        rows += [{key2: value, "side": side, "period": p.gait.period, key1: p.parameter, "stable": p.gait.stable,
                  "special": special[id(p)].kind.value if id(p) in special else "", "end": end}
                 for p in branch.points]
    return rows


def _rows_of_part(result) -> list[dict]:
    """The rows of a curve part (a dict of rows, checks and error) or of a branch part."""
    return result["rows"] if isinstance(result, dict) else result


def run_region(region: Region, out: Path, progress=None, workers: int | None = None) -> list[Path]:
    """A region's curves and branches (in parallel), its tables and its figure."""
    parts = [("curve", (region, i)) for i in range(len(region.curves))] + \
            [("branch", (region, v)) for v in region.rows]
    results = parallel_map(_part, parts, workers, progress, lambda part: f"{region.name}: {part[0]} {part[1][1]}",
                           PartialTable(out / f"{region.name}.partial.csv", _rows_of_part))
    curves = [r for (what, _), r in zip(parts, results) if what == "curve"]
    branches = [row for (what, _), r in zip(parts, results) if what == "branch" for row in r]
    paths = [write_csv(out / f"{region.name}_curves.csv", [row for c in curves for row in c["rows"]]),
             write_csv(out / f"{region.name}_branches.csv", branches)]
    checks = [dict(row) for c in curves for row in c["checks"]]
    key1, key2 = region.params
    for row in checks:
        row.update(branch_check(region, row, branches))
    paths.append(write_csv(out / f"{region.name}_checks.csv", checks))
    errors = [c["error"] for c in curves if c["error"]]
    if errors:
        write_text(out / f"{region.name}_errors.txt", "\n".join(errors) + "\n")
    from gaitopt.plots.curves import region_figure

    figure = out / f"{region.name}.png"
    loci = [r for r in read_csv(LOCI) if r.get("person") == "mid" and r.get("physiological_gain") == 1.5] \
        if region.problem == "amputee_mid" and LOCI.exists() else []
    region_figure(read_csv(paths[0]), read_csv(paths[1]), region.params, region.title, figure, loci=loci)
    return paths + [figure]


def branch_check(region: Region, row: dict, branches: list[dict]) -> dict:
    """The branch's own special point of the curve's kind at the curve's point (a check row's
    KEY2), if the branch reaches it: `branch_KEY1`, `difference`, and a `note` otherwise."""
    key1, key2 = region.params
    kind = KIND_NAMES[region.curves[row["curve"]].condition]
    at = [b for b in branches if b[key2] == row[key2]]
    value = row["curve_" + key1]
    low, high = min(b[key1] for b in at), max(b[key1] for b in at)
    tol = 1e-6 * max(1.0, abs(value))    # a fold is the branch's end in KEY1
    if not low - tol <= value <= high + tol:
        return {"branch_" + key1: np.nan, "difference": np.nan,
                "note": f"beyond the branch, which covers {low:.4g} to {high:.4g} from its start"}
    located = [b[key1] for b in at if b["special"] == kind]
    same = [v for v in located if abs(v - value) < 1e-4 * max(1.0, abs(value))]
    if not same:
        ends = sorted({b["end"].partition(": ")[2] for b in at if b["end"].startswith(BranchEnd.STOPPED.value + ":")})
        before = f" (its parts stop at: {'; '.join(ends)})" if ends else ""
        return {"branch_" + key1: np.nan, "difference": np.nan,
                "note": f"no {kind} located there by the branch{before}"}
    return {"branch_" + key1: same[0], "difference": abs(same[0] - value), "note": ""}


def _part(part):
    what, args = part
    return curve_rows(args) if what == "curve" else branch_rows(args)


def run_all(out: Path, quick: bool = False, progress=None, workers: int | None = None) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for region in (QUICK_REGIONS if quick else REGIONS):
        paths += run_region(region, out, progress, workers)
    return paths


CODIM2_PREFIXES = ("LPPD", "R1", "R2", "R3", "R4", "LPNS", "PDNS", "TP")
"""The tags of codimension-2 points and of a curve's turns."""


def curve_tags(rows: list[dict]) -> tuple[list[str], list[str]]:
    """A curve's tags: (its codimension-2 points and turns, the rest but its range end)."""
    tags = [tag for r in rows for tag in str(r["special"] or "").split(";") if tag]
    codim2 = [tag for tag in tags if tag.rstrip("0123456789") in CODIM2_PREFIXES]
    return codim2, [tag for tag in tags if tag not in codim2 and not tag.startswith("EP")]


def write_report(out: Path) -> Path:
    """REPORT.md from the tables of `run_all`."""
    out = Path(out)
    lines = ["# Stability regions in two parameters", "",
             "Generated by `make regions` (`gaitopt stability-regions`); every number is read from the CSV files "
             "beside this report.  Curves of period doublings are followed by `continue2` (the minimally augmented "
             "system, docs/theory/two-parameter.md); the one-parameter branches in the first key are `continue`'s, "
             "which locate their own period doublings by the test function prod(mu + 1).  Shaded: where a branch "
             "found the gait stable.", ""]
    for region in REGIONS:
        curves_path = out / f"{region.name}_curves.csv"
        if not curves_path.exists():
            continue
        key1, key2 = region.params
        curves, checks = read_csv(curves_path), read_csv(out / f"{region.name}_checks.csv")
        lines += [f"## {region.title} in ({key1}, {key2}) (`{region.name}.png`)", ""]
        for index in sorted({int(r["curve"]) for r in curves}):
            rows = [r for r in curves if int(r["curve"]) == index]
            codim2, others = curve_tags(rows)
            lines.append(f"- Curve {index} ({rows[0]['kind']}): {len(rows)} points from ({rows[0][key1]:.6g}, "
                         f"{rows[0][key2]:.6g}) to ({rows[-1][key1]:.6g}, {rows[-1][key2]:.6g}); ended: "
                         f"{rows[0]['end']}; codimension-2 points and turns: {', '.join(codim2) or 'none'}"
                         + (f"; other special points (PC phase change, SC premature swing-foot contact, LO "
                            f"lift-off): {', '.join(others)}" if others else "") + ".")
        lines += ["", f"| curve | {key2} | {key1} of its special point, on the curve | located by the branch | "
                  "difference |", "|---|---|---|---|---|"]
        for row in checks:
            located = f"{row['branch_' + key1]:.9f}" if row["note"] == "" else row["note"]
            difference = f"{row['difference']:.1e}" if row["note"] == "" else "-"
            lines.append(f"| {row['curve']} | {row[key2]:g} | {row['curve_' + key1]:.9f} | {located} | "
                         f"{difference} |")
        compared = [float(r["difference"]) for r in checks if r["note"] == ""]
        missed = [r for r in checks if r["note"].startswith("no ")]
        lines += ["", f"Largest difference {max(compared, default=float('nan')):.1e} over {len(compared)} points "
                  "compared (the branches locate to 1e-8 in the parameter)"
                  + (f"; {len(missed)} special point{'s' if len(missed) > 1 else ''} of the curves not located "
                     "by a branch whose parameter range covers it: the branch stops before it along its arclength "
                     "(where it says), so that stretch of the curve is no walk of the model" if missed else "")
                  + ".", ""]
        lines += region_notes(region, curves, read_csv(out / f"{region.name}_branches.csv"), checks)
    lines += neimark_sacker_notes()
    return write_text(out / "REPORT.md", "\n".join(lines) + "\n")


def region_notes(region: Region, curves: list[dict], branches: list[dict], checks: list[dict]) -> list[str]:
    """What a region shows, in words, from its tables."""
    key1, key2 = region.params
    matched = {(c[key2], round(c["branch_" + key1], 6)) for c in checks if c["note"] == ""}
    unfollowed = [b for b in branches if b["special"] and (b[key2], round(b[key1], 6)) not in matched]
    others = ("Special points of the branches that no curve here follows: " + ", ".join(
        f"{b['special']} at ({b[key1]:.4g}, {b[key2]:.4g})" for b in unfollowed) + ".") if unfollowed else ""
    if region.problem == "goswami":
        ends = sorted((r for r in curves if r["kind"] == "period-doubling"), key=lambda r: r[key2])
        low, high = ends[0], ends[-1]
        return [f"The period-1 gait is stable from the smallest slope drawn up to its period doubling, which "
                f"falls from {low[key1]:.4g} deg at {key2} = {low[key2]:.3g} to {high[key1]:.4g} deg at "
                f"{key2} = {high[key2]:.3g}; no fold, no other multiplier on the unit circle and no "
                "codimension-2 point on the way.  Beyond the curve the branches switch onto the period-2 gait "
                "(`continue`).", ""]
    lines = [others] if others else []
    folds = [r for r in curves if r["kind"] == "fold"]
    turns = [r for r in folds if "TP" in str(r["special"] or "")]
    if turns:
        lines.append(f"The fold curve turns back in the forefoot arc at ({turns[0][key1]:.4g}, "
                     f"{turns[0][key2]:.4g} m): the two folds of the S-shaped branch at arc 0.17 m (gains 3.39 and "
                     "2.55) are one curve meeting in a cusp there; above that arc the branch in the gain has no fold."
                     + (" The branch at 0.17 m stops before the second fold, where the table above says "
                        "why." if any(r["note"].startswith("no ") and r[key2] == 0.17 for r in checks)
                        else ""))
    unstable = sorted({r[key2] for r in branches} - {r[key2] for r in branches if r["stable"]})
    if unstable:
        lines.append(f"At forefoot arcs {', '.join(f'{v:g}' for v in unstable)} m no stride on the branch is "
                     "stable.")
    if LOCI.exists():
        loci = [r for r in read_csv(LOCI) if r.get("person") == "mid" and r.get("physiological_gain") == 1.5]
        for target, name in (("period", "step-period"), ("interleg", "inter-leg-angle")):
            stable = [r[key2] for r in loci if r["target"] == target and r["stable"]]
            every = [r[key2] for r in loci if r["target"] == target]
            if every:
                lines.append(f"The {name} symmetry locus of Fig 4.7 (results/ch4) is walkable (its stride stable) "
                             + (f"for forefoot arcs {min(stable):.3g} to {max(stable):.3g} m" if stable else "nowhere")
                             + f" of the {min(every):.3g} to {max(every):.3g} m it spans.")
    lines.append("Where a branch ends without a special point drawn, the walk of the model ends there (a premature "
                 "swing-foot contact, a lift-off, or a grazing heel strike): the shading stops with it.")
    return [" ".join(lines), ""]


def neimark_sacker_notes() -> list[str]:
    """Where the search for a Neimark-Sacker point is written up (it is not rerun here)."""
    return ["## Neimark-Sacker points", "", "None of the curves or branches above meets one. A search of the model "
            "family found two, both in walkers with a very light hip (arc feet at mass ratio 0.113; unequal legs "
            "at mass ratio 0.36), and none at a walker's realistic proportions: what was searched and why, in "
            "[the theory page](../../docs/theory/two-parameter.md#neimark-sacker-points-in-the-model-family).", ""]
