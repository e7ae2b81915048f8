"""The Chapter 4 figure set (results/ch4): every study of `chapter4` run and
written to CSV with its figures (`run_all`), and REPORT.md with our numbers
beside the thesis' (`write_report`)."""

from __future__ import annotations

import math
from pathlib import Path

from gaitopt.amputee.asymmetry import SymmetryTarget
from gaitopt.amputee.symmetrize import both_symmetries
from gaitopt.base.files import write_text
from gaitopt.base.tables import finite, read_csv, write_csv
from gaitopt.periodic.orbit import solve
from gaitopt.studies.chapter4 import (
    PERSONS,
    PHYSIOLOGICAL_GAINS,
    STRIDE,
    crossing,
    gamma_sweep,
    length_ratio,
    limit_cycle_gaits,
    locus_stage,
    locus_value,
    lumped,
    optimal_gains,
    period_doubling_rows,
    period_doubling_study,
    person_problem,
    trajectory_study,
)
from gaitopt.studies.inertia import inertia_rows
from gaitopt.studies.parallel import PartialTable, StagePart, parallel_parts


def period_doubling_part(person: str, path: Path) -> list[dict]:
    """The identical shapes' stride continued in slope into 4-step walking for one person:
    the branch written to `path`, and its summary rows."""
    branch = period_doubling_study(person, 1.5, 2.2 if person == "large" else 2.4)
    rows = period_doubling_rows(person, branch)
    branch.to_csv(path)   # last: a part stopped by Ctrl-C leaves no file
    return rows


def stride_rows() -> list[dict]:
    """The identical shapes' stride of every person: its spectral radius."""
    rows = []
    for person in PERSONS:
        stride = solve(person_problem(person), STRIDE)
        rows.append({"quantity": f"identical shapes, {person} person: stride spectral radius",
                     "value": stride.spectral_radius, "converged": stride.converged,
                     "spectral_radius": stride.spectral_radius})
    return rows


def gain_rows(gains) -> list[dict]:
    """The optimal gains at forefoot arc 17 cm (`optimal_gains`) as summary rows."""
    return [{"quantity": f"optimal gain at forefoot arc 17 cm, {t.value} symmetry",
             "value": r.parameters["legs.prosthetic.foot.gain"] if r.converged else math.nan,
             "converged": r.converged, "spectral_radius": r.gait.spectral_radius if r.gait else math.nan}
            for t, r in gains.items()]


def both_symmetry_rows(mid17) -> list[dict]:
    """Both symmetries at once, with (gain, forefoot arc) and with (gain, prosthesis mass),
    from the stride at forefoot arc 17 cm, as summary rows."""
    stride17 = solve(mid17, STRIDE)
    both = both_symmetries(mid17, start=stride17)
    rows = [{"quantity": "both symmetries with (gain, forefoot arc): least step-period asymmetry "
                         "with inter-leg symmetry (s)",
             "value": both.asymmetry.period_difference if both.asymmetry else math.nan,
             "converged": both.converged, "spectral_radius": both.gait.spectral_radius if both.gait else math.nan}]
    mass = both_symmetries(mid17, ("legs.prosthetic.foot.gain", "legs.prosthetic.prosthesis_mass"), start=stride17)
    rows.append({"quantity": "both symmetries with (gain, prosthesis mass): prosthesis mass (kg)",
                 "value": mass.parameters["legs.prosthetic.prosthesis_mass"] if mass.converged else math.nan,
                 "converged": mass.converged,
                 "spectral_radius": mass.gait.spectral_radius if mass.gait else math.nan})
    rows.append({"quantity": "both symmetries with (gain, prosthesis mass): gain (m)",
                 "value": mass.parameters["legs.prosthetic.foot.gain"] if mass.converged else math.nan,
                 "converged": mass.converged, "spectral_radius": math.nan})
    return rows


def shaped_sweep_part(target: SymmetryTarget) -> tuple[dict, list[dict]]:
    """The optimal prosthetic gain at forefoot arc 17 cm for `target` (`optimal_gains`) and
    the gamma sweep of the foot so shaped (none if the gain was not found): (its summary
    row, the sweep's rows).  The worker solves the stride at arc 17 cm itself (1 s)
    rather than receive a gait."""
    mid = person_problem("mid")
    mid17 = mid.with_values({"legs.prosthetic.foot.forefoot_arc": 0.17})
    result = optimal_gains(mid17, solve(mid17, STRIDE), (target,))[target]
    (row,) = gain_rows({target: result})
    if not result.converged:
        return row, []
    gain = result.parameters["legs.prosthetic.foot.gain"]
    shaped = mid.with_values({"legs.prosthetic.foot.forefoot_arc": 0.17, "legs.prosthetic.foot.gain": gain})
    return row, gamma_sweep(shaped, f"optimised for {target.value} (gain {gain:.3f}, arc 17 cm)")


def limit_cycles_part(path: Path) -> Path:
    """Fig 4.8 drawn from the mid person's limit cycles (in the worker: gaits stay there)."""
    from gaitopt.plots.gaits import phase_plane_panels

    gaits = limit_cycle_gaits(person_problem("mid"))
    phase_plane_panels([(label, [(label, gait)]) for label, gait in gaits.items()], path)
    return path


def trajectory_part(out: Path) -> list[dict]:
    """Fig 4.3 (`trajectory_study`): its tables and figure written to `out`, and its summary rows."""
    from gaitopt.studies.figures import trajectory_figure

    study = trajectory_study()
    write_csv(out / "fig4_3_rolling_hip.csv",
              [dict(zip(study["rolling"], values)) for values in zip(*study["rolling"].values())])
    write_csv(out / "fig4_3_step_paths.csv", study["step"])
    trajectory_figure(study, out / "fig4_3_trajectories.png")
    return [
        {"quantity": "Fig 4.3a hip path: fitted circle radius (m)", "value": study["rolling_fit"]["radius"]},
        {"quantity": "Fig 4.3a hip path: RMS distance from the circle (m)", "value": study["rolling_fit"]["rms"]},
        {"quantity": "Fig 4.3a hip path: radius of curvature at the vertex, L^2 / (L - r / 2) (m)",
         "value": study["rolling_vertex_radius"]},
        {"quantity": "Fig 4.3a hip path: centre of the circle below the floor (m)",
         "value": -study["rolling_fit"]["centre_y"]},
        {"quantity": "Fig 4.3b hip path: RMS distance from its best circle (m)", "value": study["step_hip_fit"]["rms"]},
        {"quantity": "Fig 4.3b centre of mass path: RMS distance from its best circle (m)",
         "value": study["step_com_fit"]["rms"]},
    ]


def run_all(out: Path, quick: bool = False, progress=None, workers: int | None = None) -> list[Path]:
    """The figure set into `out`.  Its studies are the parts of one stage on `workers`
    processes, the longest first: the period doublings, the gamma sweeps (the shaped feet's
    after their optimal gains), the Fig 4.7 loci (not with `quick`), the symmetries, the
    strides, the legs' inertia, the limit cycles and the trajectories."""
    # Long by design: runs the figure set study by study, in the order of the report.
    from gaitopt.studies.figures import gamma_figure, loci_figure

    out = Path(out)
    written = []
    mid = person_problem("mid")
    mid17 = mid.with_values({"legs.prosthetic.foot.forefoot_arc": 0.17})
    doublings = [StagePart(f"period doubling, {person} person", period_doubling_part,
                           (person, out / f"period_doubling_{person}.csv")) for person in ("mid", "large")]
    sweep_parts = [StagePart("gamma sweep, identical shapes", gamma_sweep, (mid, "identical shapes (gain 1.5, arc 14 cm)")),
                   *(StagePart(f"gamma sweep, optimised for {target.value}", shaped_sweep_part, (target,))
                     for target in SymmetryTarget)]
    # The worker solves the stride at arc 17 cm again (1 s) rather than receive a gait.
    other_parts = [StagePart("both symmetries", both_symmetry_rows, (mid17,)), StagePart("strides", stride_rows),
                   StagePart("legs with inertia", inertia_rows),
                   StagePart("Fig 4.8 limit cycles", limit_cycles_part, (out / "fig4_8_limit_cycles.png",)),
                   StagePart("Fig 4.3 trajectories", trajectory_part, (out,))]
    pd_rows, sweep_results, locus_results, others = parallel_parts(
        doublings, sweep_parts, [] if quick else locus_stage(), other_parts, workers=workers, progress=progress,
        partial=PartialTable(out / "figure_set.partial.csv"))
    identical_rows, shaped_results = sweep_results[0], sweep_results[1:]
    symmetry, strides, inertia, limit_cycles, trajectory = others
    sweeps = identical_rows + [row for _, rows in shaped_results for row in rows]
    written.append(write_csv(out / "fig4_6_gamma.csv", sweeps))
    gamma_figure(sweeps, length_ratio(lumped(mid)), out / "fig4_6_gamma.png")
    written.append(out / "fig4_6_gamma.png")
    summary = [row for row, _ in shaped_results] + symmetry + strides + trajectory
    written += [out / "fig4_3_rolling_hip.csv", out / "fig4_3_step_paths.csv", out / "fig4_3_trajectories.png"]
    written += [out / f"period_doubling_{person}.csv" for person in ("mid", "large")]
    summary += [row for rows in pd_rows for row in rows]
    written.append(write_csv(out / "summary.csv", summary))
    written.append(limit_cycles)
    written.append(write_csv(out / "inertia.csv", inertia))
    if not quick:
        rows = [row for rows in locus_results for row in rows]
        written.append(write_csv(out / "fig4_7_loci.csv", rows))
        loci_figure(rows, PERSONS, PHYSIOLOGICAL_GAINS, out / "fig4_7_loci.png")
        written.append(out / "fig4_7_loci.png")
    return written


def replot(out: Path) -> list[Path]:
    """Figs 4.6 and 4.7 redrawn from the CSV files in `out` (seconds, no solves; Figs 4.3
    and 4.8 need their gaits and are drawn by `run_all` only)."""
    from gaitopt.studies.figures import gamma_figure, loci_figure

    out = Path(out)
    gamma_figure(read_csv(out / "fig4_6_gamma.csv"), length_ratio(lumped(person_problem("mid"))),
                 out / "fig4_6_gamma.png")
    written = [out / "fig4_6_gamma.png"]
    if (out / "fig4_7_loci.csv").exists():
        loci_figure(read_csv(out / "fig4_7_loci.csv"), PERSONS, PHYSIOLOGICAL_GAINS, out / "fig4_7_loci.png")
        written.append(out / "fig4_7_loci.png")
    return written


def inertia_lines(rows: list[dict]) -> list[str]:
    """The report's statement of how much the legs' rotational inertia moves the mid person."""
    point, spun = rows
    return [f"* Legs with rotational inertia (`inertia.csv`, docs/theory/anthropometry.md): the thesis' legs are "
            f"point masses.  Giving the mid person's segments Winter's (2009) radii of gyration (legs of "
            f"{_fmt(spun['inertia_physiological'])} and {_fmt(spun['inertia_prosthetic'])} kg m^2 about their "
            f"centres of mass) moves the stride at 2 deg with the 17 cm forefoot arc from spectral radius "
            f"{_fmt(point['spectral_radius'])} to {_fmt(spun['spectral_radius'])} (stable: {point['stable']} -> "
            f"{spun['stable']}; the stable gait the walk from the default start settles onto: "
            f"{_walked(point)} -> {_walked(spun)}), the inter-leg angle difference from {_fmt(point['interleg_difference'])} to "
            f"{_fmt(spun['interleg_difference'])} rad, the step-period difference from "
            f"{_fmt(point['period_difference'])} to {_fmt(spun['period_difference'])} s, and the symmetric "
            f"prosthetic gains from {_fmt(point['interleg_symmetric_gain'])} (inter-leg) and "
            f"{_fmt(point['period_symmetric_gain'])} m (period) to {_fmt(spun['interleg_symmetric_gain'])} and "
            f"{_fmt(spun['period_symmetric_gain'])} m.  The thesis' conclusions are those of its point-mass model."]


def _walked(row: dict) -> str:
    """'period 2' or 'none' (the walk falls, or settles onto no stable gait)."""
    return f"period {int(row['walked_period'])}" if finite(row.get("walked_period")) else "none"


def _fmt(value, digits=3) -> str:
    if not finite(value):
        return "n/a"
    return f"{value:.{digits}f}"


def impact_limits(sweeps: list[dict]) -> str:
    """' ...' naming the Fig 4.6 branches that stop where the trailing foot no longer leaves
    the slope at heel strike (its last gamma), or ''."""
    stops = [(r["case"], r["branch"], r["gamma"]) for r in sweeps if str(r["special"]).startswith("trailing-foot")]
    if not stops:
        return ""
    where = "; ".join(f"{case}, {branch}, at gamma = {gamma:.4f}" for case, branch, gamma in stops)
    return ("  A branch also stops where the trailing foot no longer leaves the slope at heel strike "
            "(trailing-foot contact: beyond it the impact would take both feet, which the model's heel strike "
            f"does not): {where}.")


def write_report(out: Path) -> Path:
    """REPORT.md from the CSV tables of `run_all`: our numbers beside the thesis'."""
    # Long by design: fills one report template from the figure set's tables, in the report's order.
    out = Path(out)
    summary = {r["quantity"]: r for r in read_csv(out / "summary.csv")}
    sweeps = read_csv(out / "fig4_6_gamma.csv")
    identical = sorted((r for r in sweeps if str(r["case"]).startswith("identical")), key=lambda r: r["gamma"])
    gamma_mid = length_ratio(lumped(person_problem("mid")))
    cross_angle = crossing(identical, "interleg_difference")
    period_crossings = [r for r in (crossing([x for x in identical if x["gamma"] > gamma_mid], "period_difference"),
                                    crossing([x for x in identical if x["gamma"] <= gamma_mid], "period_difference"))
                        if r is not None]
    gain_i = summary["optimal gain at forefoot arc 17 cm, interleg symmetry"]
    gain_t = summary["optimal gain at forefoot arc 17 cm, period symmetry"]
    loci_path = out / "fig4_7_loci.csv"
    loci_rows = read_csv(loci_path) if loci_path.exists() else []

    def arc_at_gain(target, person="mid", gain=1.5, at=1.2):
        value = locus_value(loci_rows, person, gain, target, "legs.prosthetic.foot.forefoot_arc",
                            "legs.prosthetic.foot.gain", at)
        return None if value is None else value * 100

    def gain_at_arc(target, arc, person="mid", gain=1.5):
        return locus_value(loci_rows, person, gain, target, "legs.prosthetic.foot.gain",
                           "legs.prosthetic.foot.forefoot_arc", arc)

    lines = ["# Chapter 4 reproduced: amputee walking and the symmetric prosthetic roll-over shape", "",
             "Generated by `make figures-ch4` (`gaitopt figures-ch4`); every number below is read from the CSV "
             "files beside this report.  Exact rolling of the roll-over shapes (not 3000 pivots), vertex "
             "offset h = 0 (eq 4.20 gives no value), stride gaits (K = 2) solved directly with exact Floquet "
             "multipliers.  Mid person of Table 4.1 unless stated, physiological foot Arc_h = 3 cm, "
             "Arc_f = 14 cm, gain 1.5, slope 2 deg.", "",
             "Convention (Fig 4.6): the inter-leg angle of a stance leg is the angle between the legs at the "
             "heel strike that starts its stance (that leg leading); step period and step length are those of "
             "the step on that leg.  Differences are physiological minus prosthetic.", "",
             "| quantity | thesis | gaitopt |", "|---|---|---|",
             f"| gamma of the mid person | 0.73 | {gamma_mid:.3f} |",
             f"| gamma where the inter-leg angles cross, identical shapes (Fig 4.6a) | 0.87 | {_fmt(cross_angle)} |",
             "| gamma where the step periods cross, identical shapes (Fig 4.6d) | 0.82 | "
             + (", ".join(_fmt(c) for c in sorted(period_crossings)) or "none") + " |",
             f"| optimal gain for inter-leg symmetry at Arc_f = 17 cm | 2.27 | {_fmt(gain_i['value'])} "
             f"(stride spectral radius {_fmt(gain_i['spectral_radius'])}) |",
             f"| optimal gain for step-period symmetry at Arc_f = 17 cm | 1.1 | {_fmt(gain_t['value'])} "
             f"(spectral radius {_fmt(gain_t['spectral_radius'])}) |",
             f"| optimal forefoot arc for inter-leg symmetry at gain 1.2 (cm) | 21.5 | {_fmt(arc_at_gain('interleg'), 1)} |",
             f"| optimal forefoot arc for step-period symmetry at gain 1.2 (cm) | 16 | {_fmt(arc_at_gain('period'), 1)} |",
             f"| gain for inter-leg symmetry at Arc_f = 18 cm (Fig 4.4's point: 1.725) | 1.725 | "
             f"{_fmt(gain_at_arc('interleg', 0.18))} |",
             ]
    for person in PERSONS:
        row = summary.get(f"identical shapes, {person} person: stride spectral radius")
        if row:
            lines.append(f"| identical shapes, {person} person: stride stable? (thesis: 4-step walking) | "
                         f"4-step | spectral radius {_fmt(row['value'], 4)} |")
    for person in ("mid", "large"):
        doubling = summary.get(f"identical shapes, {person} person: slope of the stride's period doubling (deg)")
        four = next((r for q, r in summary.items() if q.startswith(f"identical shapes, {person} person: K = 4")), None)
        walked = summary.get(f"identical shapes, {person} person at 2 deg: period the simulated walker settles "
                             "into (steps)")
        if doubling:
            lines.append(f"| identical shapes, {person} person: continuation of the stride in slope | 4-step "
                         f"walking at 2 deg | period doubling at {_fmt(doubling['value'], 3)} deg"
                         + (f"; K = 4 gait at {_fmt(four['slope_deg'], 3)} deg, spectral radius "
                            f"{_fmt(four['value'], 3)}" if four else "")
                         + "; simulation from the default start: "
                         + (f"settles into period {int(walked['value'])}" if walked and finite(walked["value"])
                            else "not settled in 3000 steps") + " |")
    for gain in PHYSIOLOGICAL_GAINS:
        for target in ("period", "interleg"):
            values = [gain_at_arc(target, 0.17, person, gain) for person in PERSONS]
            found = [v for v in values if v is not None]
            lines.append(f"| gain on the {target} locus at Arc_f = 17 cm, small / mid / large, physiological "
                         f"gain {gain:g} | " + ("independent of body size" if target == "period" else "-") + " | "
                         + " / ".join(_fmt(v) for v in values)
                         + (f" (largest / smallest {max(found) / min(found):.2f})" if len(found) > 1 else "") + " |")
    fig43 = {q: r["value"] for q, r in summary.items() if q.startswith("Fig 4.3")}
    if fig43:
        lines += [f"| Fig 4.3a: hip path of a mass rolling on the symmetric foot (gain 0.77, 11 cm / 11 cm) | "
                  f"circular | circle of radius {_fmt(fig43['Fig 4.3a hip path: fitted circle radius (m)'])} m, "
                  f"RMS distance {fig43['Fig 4.3a hip path: RMS distance from the circle (m)'] * 1e6:.0f} um, centre "
                  f"{_fmt(fig43['Fig 4.3a hip path: centre of the circle below the floor (m)'])} m below the floor "
                  f"(vertex curvature radius L^2 / (L - r / 2) = "
                  f"{_fmt(fig43['Fig 4.3a hip path: radius of curvature at the vertex, L^2 / (L - r / 2) (m)'])} m) |",
                  f"| Fig 4.3b: hip path of the mid person's step (3 cm / 14 cm, gain 1.5) | not circular | "
                  f"RMS distance from its best circle "
                  f"{fig43['Fig 4.3b hip path: RMS distance from its best circle (m)'] * 1e3:.1f} mm (centre of mass "
                  f"{fig43['Fig 4.3b centre of mass path: RMS distance from its best circle (m)'] * 1e3:.1f} mm) |"]
    both = summary["both symmetries with (gain, forefoot arc): least step-period asymmetry with inter-leg symmetry (s)"]
    mass = summary["both symmetries with (gain, prosthesis mass): prosthesis mass (kg)"]
    mass_gain = summary["both symmetries with (gain, prosthesis mass): gain (m)"]
    lines += [f"| both symmetries at once with (gain, Arc_f) | impossible | "
              f"{'found' if str(both['converged']) == 'True' else 'infeasible'}; closest: step-period "
              f"difference {_fmt(both['value'], 4)} s with equal inter-leg angles |",
              "| both symmetries at once with (gain, prosthesis mass) | not studied | "
              + (f"prosthesis mass {_fmt(mass['value'], 3)} kg, gain {_fmt(mass_gain['value'], 3)} m |"
                 if str(mass['converged']) == 'True' else "not found |"), ""]
    lines += ["## Reading the numbers", "",
              "* Fig 4.6 (`fig4_6_gamma.png`): the physiological and prosthetic curves of the inter-leg angle "
              "cross at the gamma above, as in the thesis; the step-period curves are close over a wide range "
              "of gamma and cross where listed.  Grey crosses mark unstable strides, rings folds.  Each curve "
              "is a branch continued in the prosthetic leg's centre of mass (mass fixed); where a branch ends "
              "because the swing foot grazes the slope ahead of the stance foot (it passes within micrometres "
              "of it, so the model's walker would strike there), the stride is solved again 0.02 further in "
              "gamma and continued both ways, so the short gaps are real: no admissible stride there.  In the "
              "inter-leg-optimised column the branch through the person's gamma folds twice near "
              "gamma = 0.73-0.74 and ends where the swing foot touches; the stride found beyond it is "
              "another branch, on which the larger inter-leg angle belongs to the other stance leg.  A "
              "warm-started sweep (an earlier version of this figure) jumped from one to the other without "
              "showing either end." + impact_limits(sweeps),
              "* The optimal gains at 17 cm have the thesis' order (inter-leg symmetry needs a larger gain than "
              "step-period symmetry) and its magnitudes to within 15 % and 10 %.  The inter-leg-symmetric "
              "gait at 17 cm is unstable here: a walker cannot settle onto it, which the thesis' simulation "
              "method could not have seen; it reports an inter-leg-symmetric walk, which we find on the "
              "stable part of the locus (larger forefoot arcs).",
              "* Fig 4.7 (`fig4_7_loci.png`): the gain falls as the forefoot arc grows on both loci (the "
              "thesis' inverse relation).  Each locus is traced by pseudo-arclength continuation of the "
              "constrained system [G; c] = 0 and ends where the CSV's `end` column says (the free gain at its "
              "bound, the swing foot touching the slope ahead of the stance foot, the end of the range).",
              "* Both symmetries at once: with gain and forefoot arc the two-constraint solve is infeasible, "
              "as the thesis found; the closest inter-leg-symmetric gait still has the step-period difference "
              "listed.  With the prosthesis' mass as the second parameter both hold together: a heavier "
              "prosthesis (closer to the intact calf and foot) restores both.",
              "* Identical shapes, 4-step walking: continuing the stride in slope (`period_doubling_*.csv`) "
              "finds a multiplier through -1 just below 2 deg for the large person and just above it for "
              "the mid person; the branch is switched onto the K = 4 gait there.  At 2 deg the large person's "
              "K = 4 gait is stable and an independent simulation settles into it, the thesis' 4-step "
              "walking; the mid person's stride is still (barely) stable at 2 deg, with a multiplier so close "
              "to -1 that a simulation alternates for thousands of steps, which a step-counting study would "
              "read as 4-step walking too.",
              "* Body size: along the step-period locus the gain at a given forefoot arc hardly depends on the "
              "person at physiological gain 1.5 (the ratio in the table), while the inter-leg locus moves "
              "strongly with size; at physiological gain 2.5 the step-period locus does depend on size.  The "
              "thesis' independence holds for its main case only.",
              "* Fig 4.3 (`fig4_3_trajectories.png`): rolling on the symmetric foot the hip stays on one "
              "circle to micrometres, longer than the leg with its centre below the floor (Gard and "
              "Childress' virtual leg); its radius is close to the vertex formula L^2 / (L - r / 2) "
              "(`vertex_path_radius`, tested).  The realistic step, with heel and toe pivots and three "
              "masses, departs from a circle by millimetres.",
              *inertia_lines(read_csv(out / "inertia.csv")),
              "* Differences from the thesis have candidate causes we cannot separate from the text: its A4 "
              "pivot transition (a different continuous limit, results/pivots), the vertex offset h it does not "
              "print, and how its inter-leg angles were paired with stance legs.", ""]
    path = out / "REPORT.md"
    write_text(path, "\n".join(lines) + "\n")
    return path
