"""The thesis' Chapter 5 studies (`make figures-ch5`): the roll-over shape and ground
reaction forces of a measured trial against the passive walker's.

* `measured_trial`: the CSU trial shipped with the tests (67.2 kg), its roll-over
  shapes and their fits (`rollover_fit.measure_rollover`).
* `foot_designs` (Figs 5.17, 5.19, 5.21): the three case-study keels of
  `problems/feet/` fitted to the CSU trial's roll-over shape under its ground
  reactions (`foot_fit.design_foot`), and the thesis' conclusions tested.
* `grf_comparison` (Fig 5.7): the vertical and horizontal ground reaction per body
  weight against normalised stance time, measured and from the model of the 72 kg
  able subject (Table 5.3) walking on the thesis' measured foot (Table 5.2: a
  parabola of gain 0.572 m, 3 cm behind and 14 cm ahead of the ankle) and on the
  parabola fitted to the CSU trial; the double hump of each (`reactions.double_hump`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gaitopt.base.files import write_text
from gaitopt.base.tables import read_csv, write_csv
from gaitopt.model import shipped
from gaitopt.model.problem import Problem, load
from gaitopt.periodic.orbit import solve
from gaitopt.prosthesis.foot_fit import cases_from_measurement, design_foot
from gaitopt.prosthesis.keel import load_keel
from gaitopt.prosthesis.reactions import double_hump, step_reactions
from gaitopt.prosthesis.rollover_fit import FitKind, measure_rollover
from gaitopt.studies.parallel import parallel_map

TRIAL, TRIAL_MASS = shipped.TRIAL, shipped.TRIAL_MASS
THESIS_FOOT = {"kind": "parabola", "gain": 0.572, "vertex_offset": 0.0, "hindfoot_arc": 0.03, "forefoot_arc": 0.14}
"""Table 5.2, read as Chapter 4's parabola (its L_h, L_f as arc lengths, h = 0)."""


def able_problem(foot: dict) -> Problem:
    """The 72 kg able subject of Table 5.3 on `foot` (both legs)."""
    return load(shipped.PROBLEMS / "able_72kg.toml").with_foot(foot)


def measured_trial():
    return measure_rollover(TRIAL, TRIAL_MASS)


def grf_comparison(measured=None) -> tuple[list[dict], list[dict]]:
    """Fig 5.7: rows (source, stance_time, horizontal, vertical per body weight) and the
    double-hump summary of each source."""
    measured = measured or measured_trial()
    rows, humps = [], []
    for k, stance in enumerate(measured.stances):
        label = f"measured, CSU trial stance {k + 1}"
        rows += [{"source": label, "stance_time": s, "horizontal": h / stance.body_weight,
                  "vertical": v / stance.body_weight}
                 for s, (h, v) in zip(stance.stance_time, stance.force)]
        humps.append({"source": label, **double_hump(stance.stance_time, stance.force[:, 1] / stance.body_weight)})
    feet = {"model, thesis' measured foot (Table 5.2)": THESIS_FOOT,
            "model, foot fitted to the CSU trial": measured.fit(FitKind.PARABOLA).foot}
    for label, foot in feet.items():
        gait = solve(able_problem(foot))
        if not gait.converged:
            humps.append({"source": label, "note": f"no gait: {gait.reason}"})
            continue
        reaction = step_reactions(gait)
        rows += [{"source": label, "stance_time": s, "horizontal": h, "vertical": v, "phase": int(p)}
                 for s, h, v, p in zip(reaction.stance_time, reaction.horizontal, reaction.vertical, reaction.phase)]
        humps.append({"source": label, **double_hump(reaction.stance_time, reaction.vertical),
                      "step_period": reaction.step_period, "spectral_radius": gait.spectral_radius})
    return rows, humps


FEET = ("esar_1", "esar_2", "sach")
MATCH_MARGIN = 0.2
"""A design change is needed when the fit without it stays more than 20 % above the fit with it."""


def foot_designs(measured=None, progress=None, workers: int | None = None) -> dict:
    """Each case-study foot designed against the first complete stance of the trial, the
    feet on `workers` processes (each design is the serial computation)."""
    measured = measured or measured_trial()
    cases = cases_from_measurement(measured.stances[0])
    designed = parallel_map(design_part, [(name, cases) for name in FEET], workers, progress,
                            lambda part: f"foot {part[0]}")
    return dict(zip(FEET, designed))


def design_part(part):
    """One case-study foot (name, load cases) designed: a part for `parallel_map`."""
    name, cases = part
    return design_foot(load_keel(shipped.PROBLEMS / "feet" / f"{name}.toml"), cases)


def conclusions(designs: dict) -> list[dict]:
    """The thesis' three conclusions (Section 5.4) against our fits (rms in m)."""
    def rms(name, stage):
        return designs[name].stage(stage).rms

    best_esar = min(rms("esar_1", "fitted thickness"), rms("esar_2", "fitted thickness"))
    return [
        {"foot": "ESAR_1", "thesis": "fits by material alone",
         "test": f"modulus-only fit within {MATCH_MARGIN:.0%} of the thickness fit",
         "holds": rms("esar_1", "fitted moduli") <= (1 + MATCH_MARGIN) * rms("esar_1", "fitted thickness")},
        {"foot": "ESAR_2", "thesis": "needs a thinner front spring",
         "test": f"modulus-only fit more than {MATCH_MARGIN:.0%} above the thickness fit, and the fitted front "
                 "spring thinner than the initial where it leaves the connector",
         "holds": bool(rms("esar_2", "fitted moduli") > (1 + MATCH_MARGIN) * rms("esar_2", "fitted thickness")
                       and _root_thinner(designs["esar_2"], "front_spring"))},
        {"foot": "SACH", "thesis": "cannot be made pliable enough",
         "test": "its best fit more than twice the best ESAR fit",
         "holds": rms("sach", "fitted thickness") > 2 * best_esar},
    ]


def _root_thinner(design, part_name) -> bool:
    problem = load_keel(design.source)
    elements = problem.keel.part_elements[[p.name for p in problem.keel.parts].index(part_name)]
    first = int(elements[0])
    return bool(design.stage("fitted thickness").thickness[first] < design.stage("initial").thickness[first])


def run_all(out: Path, quick: bool = False, progress=None, workers: int | None = None) -> list[Path]:
    """The figure set into `out`, the three case-study feet designed on `workers` processes."""
    from gaitopt.plots.prosthesis import deflection_figure, grf_figure, rollover_figure

    out = Path(out)
    measured = measured_trial()
    rollover_figure(measured, out / "rollover_csu_trial.png")
    written = [out / "rollover_csu_trial.png"]
    fits = [{"kind": fit.kind.value, "rms": fit.rms, "max_residual": fit.max_residual, "depth": fit.depth,
             "effective_radius": fit.effective_radius, "success": fit.success,
             **{f"foot.{k}": v for k, v in fit.foot.items()}} for fit in measured.fits]
    fits.append({"kind": "circle (centre free)", "rms": measured.circle["rms"], "max_residual": measured.circle["max"],
                 "effective_radius": measured.effective_radius})
    written.append(write_csv(out / "rollover_fits.csv", fits))
    rows, humps = grf_comparison(measured)
    written.append(write_csv(out / "fig5_7_grf.csv", rows))
    written.append(write_csv(out / "fig5_7_double_hump.csv", humps))
    grf_figure(rows, out / "fig5_7_grf.png")
    written.append(out / "fig5_7_grf.png")
    designs = foot_designs(measured, progress, workers)
    stage_rows, curve_rows = [], []
    for name, design in designs.items():
        for stage in design.stages:
            stage_rows.append({"foot": name, "stage": stage.name, "status": stage.status, "rms": stage.rms,
                               "mass": stage.mass, "thickness_min": float(stage.thickness.min()),
                               "thickness_max": float(stage.thickness.max()),
                               "materials": "; ".join(f"{k}: {v}" for k, v in stage.materials.items()),
                               "max_stress_mpa": "; ".join(f"{k}: {v / 1e6:.0f}" for k, v in stage.max_stress.items()),
                               "pylon_offset": design.guidelines.pylon_offset,
                               "sole_length": design.guidelines.sole_length,
                               "rollover_length": design.guidelines.rollover_length})
            curve_rows += [{"foot": name, "stage": stage.name, "target_x": t[0], "target_y": t[1],
                            "deflected_x": d[0], "deflected_y": d[1]}
                           for t, d in zip(design.targets, stage.deflection)]
    written.append(write_csv(out / "foot_designs.csv", stage_rows))
    written.append(write_csv(out / "fig5_17_21_deflection.csv", curve_rows))
    written.append(write_csv(out / "conclusions.csv", conclusions(designs)))
    deflection_figure(designs, out / "fig5_17_21_deflection.png")
    written.append(out / "fig5_17_21_deflection.png")
    return written


def _f(value, digits=3) -> str:
    return f"{value:.{digits}f}" if isinstance(value, (int, float)) and np.isfinite(value) else "n/a"


def write_report(out: Path) -> Path:
    """REPORT.md from the CSV tables of `run_all`."""
    out = Path(out)
    fits = read_csv(out / "rollover_fits.csv")
    humps = read_csv(out / "fig5_7_double_hump.csv")
    lines = ["# Chapter 5 reproduced: roll-over shapes and ground reaction forces", "",
             "Generated by `make figures-ch5` (`gaitopt figures-ch5`); every number is read from the CSV files "
             "beside this report.  The measured trial is subject 7 of the CSU human gait data set (treadmill, "
             f"{TRIAL_MASS:g} kg; `tests/data/csu-hmc-gait2d`), not the thesis' own subject.", "",
             "## The roll-over shape of the measured trial (`rollover_csu_trial.png`)", "",
             "Eq 5.1: the centre of pressure in the shank frame (origin at the lateral malleolus, y to the knee), "
             "both complete stances pooled, from a vertical load of 0.2 body weights to the second peak of the "
             "vertical force (about opposite heel contact; after it the foot pivots on the toe).", "",
             "| fit | RMS (mm) | largest (mm) | depth below the ankle (cm) | effective radius (cm) | parameters |",
             "|---|---|---|---|---|---|"]
    for fit in fits:
        params = ", ".join(f"{k[5:]} = {_f(v, 4)}" for k, v in fit.items()
                           if k.startswith("foot.") and k != "foot.kind" and v != "")
        lines.append(f"| {fit['kind']} | {_f(fit['rms'] * 1000, 2)} | {_f(fit['max_residual'] * 1000, 2)} | "
                     f"{_f(-fit['depth'] * 100, 2) if fit.get('depth') not in ('', None) else '-'} | "
                     f"{_f(fit['effective_radius'] * 100, 1)} | {params or '-'} |")
    lines += ["", "The thesis' subject (Table 5.2) gave a forefoot gain of 0.572 m, a vertex radius of 28.6 cm; "
              "the CSU subject's parabola has the gain above (vertex radius half of it).  The effective radius, "
              "about a third of the leg length, is of the size found for able-bodied roll-over shapes.", "",
              "## Ground reaction forces (Fig 5.7, `fig5_7_grf.png`)", "",
              "| source | first peak (BW) | trough (BW) | second peak (BW) | dip 1 - trough / mean peak |",
              "|---|---|---|---|---|"]
    for hump in humps:
        if "dip" not in hump or hump["dip"] == "":
            lines.append(f"| {hump['source']} | {hump.get('note', 'n/a')} | | | |")
            continue
        lines.append(f"| {hump['source']} | {_f(hump['first_peak'])} (at {_f(hump['first_peak_time'], 2)}) | "
                     f"{_f(hump['trough'])} | {_f(hump['second_peak'])} (at {_f(hump['second_peak_time'], 2)}) | "
                     f"{_f(hump['dip'])} |")
    measured_dips = [h["dip"] for h in humps if str(h["source"]).startswith("measured") and h.get("dip") != ""]
    model_dips = [h["dip"] for h in humps if str(h["source"]).startswith("model") and h.get("dip") not in ("", None)]
    verdict = ("holds" if measured_dips and model_dips and max(model_dips) < min(measured_dips)
               else "does not hold")
    lines += ["", f"The thesis observes that the passive model's double hump is shallower than the measured one: "
              f"on the CSU trial this **{verdict}** (measured dips "
              + ", ".join(_f(d) for d in measured_dips) + "; model " + ", ".join(_f(d) for d in model_dips)
              + ").  The passive walker has no push-off and an instantaneous double support: its single-support "
              "force rises on the heel pivot, jumps where rolling starts and falls on the toe pivot, with at most "
              "a shallow trough; the measured stance includes both double-support phases, in which the load "
              "passes to and from the other leg.", ""]
    lines += _design_report(out)
    path = out / "REPORT.md"
    write_text(path, "\n".join(lines) + "\n")
    return path


def _design_report(out: Path) -> list[str]:
    stages = read_csv(out / "foot_designs.csv")
    found = read_csv(out / "conclusions.csv")
    lines = ["## Keel stiffness fits (Figs 5.17, 5.19, 5.21: `fig5_17_21_deflection.png`)", "",
             "Three feet in the spirit of the thesis' (`problems/feet/`: our geometries, the thesis' initial "
             "materials of Tables 5.5-5.7), loaded at every 0.01 s of the CSU trial's first stance by its ground "
             "reaction in the shank frame at the roll-over point of that instant; the deformed load points (the "
             "deflection curve) fitted to the measured roll-over points by one Ipopt NLP per stage "
             "(`foot_fit.design_foot`): the springs' moduli, those snapped to the nearest catalogue material of "
             "their family, then the thicknesses.  Euler-Bernoulli frames, linear kinematics (the largest "
             "deflections are about 2 cm on a 20 cm forefoot).", "",
             "| foot | stage | RMS to the roll-over shape (mm) | mass of the modelled parts (kg) | materials | "
             "largest stress per part (MPa) | solver |",
             "|---|---|---|---|---|---|---|"]
    for row in stages:
        lines.append(f"| {row['foot']} | {row['stage']} | {_f(row['rms'] * 1000, 2)} | {_f(row['mass'], 3)} | "
                     f"{row['materials']} | {row['max_stress_mpa']} | {row['status']} |")
    lines += ["", "| foot | thesis | our test | holds? |", "|---|---|---|---|"]
    for row in found:
        lines.append(f"| {row['foot']} | {row['thesis']} | {row['test']} | "
                     f"{'yes' if str(row['holds']) == 'True' else 'no'} |")
    lines += ["", "The ESAR_1 front spring's fitted modulus snaps to High Strength Carbon Fiber, the material of the "
              "thesis' first iteration.  The geometries are ours (the thesis prints only pictures), so the numbers "
              "say what the method finds for feet of these kinds, not for the thesis' own CAD models; the "
              "conclusions are tested as stated in the table.  Doubtful catalogue values (aluminium at 323 GPa, "
              "carbon fibre at 830 GPa) are used as printed: the pylons are near-rigid either way.  Stresses are "
              "limited only where the catalogue states an allowable (the steel connector, 250 MPa); the others "
              "are listed for a designer to check against the laminate's own data.", ""]
    return lines
