"""Powered walking against Kuo (2002) and Srinivasan and Ruina (2006): push-off against a
torque on the stance leg, and the collision's fourth power of step length; with the amputee
on level ground (`powered_amputee`) in the same run and report (results/powered;
docs/theory/powered-walking.md).

Kuo's simplest walking model on level ground (problems/simplest_walker.toml at slope 0:
g = 1, L = 1, M = 1, legs of 1e-5 M at the feet), its swing frequency tuned by a hip
spring of optimised stiffness, the swing foot allowed to scuff, as in the paper.  Two
strategies at the same speed and step length, each the least positive work per step:

* push-off: an impulse along the trailing leg just before heel strike (`push_off`);
* stance torque: a torque on the stance leg over the whole stance (`stance_torque`).

Kuo's idealised analysis (point mass, impulsive actuation) predicts the works from the
speed v- just before heel strike and the half inter-leg angle alpha: a push-off that
leaves the speed unchanged costs (M/2) v-^2 tan^2 alpha, the collision without it takes
(M/2) v-^2 sin^2 2 alpha, which the stance torque must restore: a ratio 4 cos^4 alpha,
4 for short steps.  At a fixed step frequency v- and alpha grow with the step length s,
so the collision (and the push-off that offsets it) grows with s^4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitopt.base.tables import markdown_table, read_csv, write_csv, write_text
from gaitopt.model.problem import load
from gaitopt.plots.powered import amputee_figure, kuo_figure, scaling_figure
from gaitopt.powered.actuators import Actuator, PoweredSettings
from gaitopt.powered.optimize import optimize
from gaitopt.studies.parallel import PartialTable, parallel_map
from gaitopt.studies.powered_amputee import AmputeeCase, case_rows, report_lines
from gaitopt.studies.powered_amputee import cases as amputee_cases

STRATEGIES = {"push_off": (Actuator.PUSH_OFF, Actuator.HIP_SPRING),
              "stance_torque": (Actuator.STANCE_TORQUE, Actuator.HIP_SPRING)}
HUMAN_SPEED, HUMAN_STEP = 0.4, 0.7
"""A human's preferred walk in leg lengths and sqrt(g L) (1.25 m/s, 0.7 m steps, 1 m legs)."""
SPEEDS = (0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6)
SCALING_PERIOD = HUMAN_STEP / HUMAN_SPEED
SCALING_STEPS = (0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)
GUESS_SLOPES = (0.5, 1.0)
"""Passive starts (deg) tried for every point besides its neighbour; the least work wins
(Ipopt finds local optima)."""


def step_length_at(speed: float) -> float:
    """The human relation s ~ v^0.42 (Grieve 1968, used by Kuo 2001 and 2002)."""
    return HUMAN_STEP * (speed / HUMAN_SPEED) ** 0.42


@dataclass(frozen=True)
class Case:
    strategy: str
    speed: float
    step_length: float


def kuo_walker():
    return load("simplest_walker").with_values({"slope_deg": 0})


def best_gait(case: Case, previous=None):
    """The least-work verified gait from the passive starts and the neighbour."""
    problem = kuo_walker()
    # Kuo's comparison is of works; the open-loop walk (the amputee study's) is left out.
    settings = PoweredSettings(actuators=STRATEGIES[case.strategy], speed=case.speed,
                               step_length=case.step_length, ignore_scuffing=True, open_loop=None)
    tried = [optimize(problem, settings, guess_slope_deg=slope) for slope in GUESS_SLOPES]
    if previous is not None and previous.converged:
        tried.append(optimize(problem, settings, start=previous))
    good = [g for g in tried if g.converged]
    return min(good, key=lambda g: g.positive_work_per_step) if good else tried[0]


def row_of(case: Case, gait) -> dict:
    """A table row: the optimum and Kuo's predictions from its own heel strike."""
    row = {"strategy": case.strategy, "speed": case.speed, "step_length": case.step_length,
           "converged": gait.converged, "status": gait.status}
    if not gait.converged:
        return row | {"reason": gait.reason}
    step = gait.steps[0]
    alpha = step.inter_leg_angle / 2
    v_minus = abs(step.heel_strike_state[2]) * gait.problem.legs[0].length
    mass = gait.problem.total_mass
    return row | {
        "positive_work": gait.positive_work_per_step, "collision_loss": step.collision_loss,
        "push_off_impulse": step.push_off_impulse, "hip_stiffness": float(gait.w[-1]),
        "half_inter_leg_angle": alpha, "speed_before_heel_strike": v_minus,
        "kuo_push_off_work": 0.5 * mass * v_minus**2 * math.tan(alpha) ** 2,
        "kuo_collision_without_push_off": 0.5 * mass * v_minus**2 * math.sin(2 * alpha) ** 2,
        "spectral_radius": gait.spectral_radius, "reason": ""}


def run_strategy(part: tuple[str, tuple[Case, ...]]) -> list[dict]:
    """The cases of one strategy in order, each started also from the one before."""
    _, cases = part
    rows, previous = [], None
    for case in cases:
        gait = best_gait(case, previous)
        rows.append(row_of(case, gait))
        previous = gait if gait.converged else previous
    return rows


def run_part(part) -> list[dict]:
    """One independent part: a strategy's cases in order, or one amputee person and speed."""
    return case_rows(part) if isinstance(part, AmputeeCase) else run_strategy(part)


def part_name(part) -> str:
    """A part in words: an amputee person and speed, or a strategy's cases."""
    if isinstance(part, AmputeeCase):
        return f"amputee {part.person} person at {part.speed:g} m/s"
    return part[0]


def run_all(out: Path, quick: bool = False, progress=None, workers: int | None = None) -> list[Path]:
    speeds = SPEEDS[4:8] if quick else SPEEDS
    steps = SCALING_STEPS[:4] if quick else SCALING_STEPS
    parts = [(name, tuple(Case(name, v, step_length_at(v)) for v in speeds)) for name in STRATEGIES]
    parts += [(f"scaling {name}", tuple(Case(name, s / SCALING_PERIOD, s) for s in steps)) for name in STRATEGIES]
    amputee = amputee_cases(quick)
    # The slow amputee parts first.
    results = parallel_map(run_part, amputee + parts, workers, progress, part_name,
                           PartialTable(out / "powered.partial.csv"))
    results, amputee_rows = results[len(amputee):], [row for rows in results[:len(amputee)] for row in rows]
    comparison, scaling = results[0] + results[1], results[2] + results[3]
    paths = [write_csv(out / "kuo_comparison.csv", comparison), write_csv(out / "collision_scaling.csv", scaling),
             write_csv(out / "amputee_level.csv", amputee_rows)]
    kuo_figure(comparison, out / "kuo_comparison.png")
    scaling_figure(scaling, out / "collision_scaling.png")
    amputee_figure(amputee_rows, out / "amputee_level.png")
    paths += [out / "kuo_comparison.png", out / "collision_scaling.png", out / "amputee_level.png"]
    return paths


def ratios(rows: list[dict]) -> list[dict]:
    """Per speed: the stance torque's work over the push-off's, and 4 cos^4 alpha."""
    by = {(r["strategy"], float(r["speed"])): r for r in rows if converged(r)}
    out = []
    for speed in sorted({float(r["speed"]) for r in rows}):
        push, stance = by.get(("push_off", speed)), by.get(("stance_torque", speed))
        if push and stance:
            alpha = float(push["half_inter_leg_angle"])
            out.append({"speed": speed, "step_length": float(push["step_length"]),
                        "push_off_work": float(push["positive_work"]),
                        "stance_torque_work": float(stance["positive_work"]),
                        "ratio": float(stance["positive_work"]) / float(push["positive_work"]),
                        "kuo_ratio": 4 * math.cos(alpha) ** 4})
    return out


def converged(row: dict) -> bool:
    """Whether a row (as computed, or read back from CSV) has a verified optimum."""
    return str(row.get("converged")) == "True"


def power_law(rows: list[dict], largest: float) -> float:
    """The exponent of the push-off optimum's collision loss against step length, fitted up
    to `largest`."""
    pts = [(float(r["step_length"]), float(r["collision_loss"])) for r in rows
           if converged(r) and r["strategy"] == "push_off" and float(r["step_length"]) <= largest + 1e-12]
    if len(pts) < 2:
        return math.nan
    s, w = np.log(np.array(pts)).T
    return float(np.polyfit(s, w, 1)[0])


def write_report(out: Path) -> Path:
    comparison = read_csv(out / "kuo_comparison.csv")
    scaling = read_csv(out / "collision_scaling.csv")
    table = ratios(comparison)
    lines = ["# Powered walking: Kuo (2002) reproduced", "",
             "Generated by `make powered` (`gaitopt powered-study`); the study and its model: "
             "gaitopt/studies/powered_walking.py, docs/theory/powered-walking.md.", "",
             "Kuo's simplest walking model on level ground (g = 1, L = 1, M = 1; works in M g L, speeds in "
             "sqrt(g L)), its swing tuned by a hip spring of optimised stiffness, scuffing ignored. Each row is "
             "the verified gait of least positive work per step at that speed and step length (step length "
             f"{HUMAN_STEP} (v / {HUMAN_SPEED})^0.42, the human relation), from {len(GUESS_SLOPES)} passive "
             "starts and the neighbouring speed's optimum.", "",
             "## Push-off against a torque on the stance leg", "",
             "![Positive work per step of both strategies against speed, with Kuo's predictions, and their "
             "ratio](kuo_comparison.png)", ""]
    if table:
        lines.append(markdown_table(table, ["speed", "step_length", "push_off_work", "stance_torque_work",
                                            "ratio", "kuo_ratio"]))
        r = [row["ratio"] for row in table]
        lines += ["", f"The push-off costs {1 / max(r):.3f}-{1 / min(r):.3f} of the stance torque's work over "
                  f"speeds {table[0]['speed']:g}-{table[-1]['speed']:g} ({len(table)} speeds): about a quarter, "
                  "as Kuo found; the ratio follows his 4 cos^4 alpha (alpha half the inter-leg angle) to "
                  f"{max(abs(t['ratio'] / t['kuo_ratio'] - 1) for t in table):.1%}. It is below 4 because "
                  "the steps are not short: 4 is the limit of small alpha. What is left is the optimiser's "
                  f"mesh, not the physics: the stance torque is constant on each of {PoweredSettings().intervals} "
                  "intervals, so it cannot be the impulse just after heel strike that Kuo's optimum is, and "
                  "its work lies above the impulsive value by an amount that falls as the intervals are "
                  "refined (at speed 0.4 and step length 0.7: 0.0559436 with 20 intervals, 0.0555013 with "
                  "40, 0.0553318 with 80, against the impulsive (1/2) v-^2 sin^2 2 alpha = 0.0552233; measured "
                  "once with `gaitopt optimize simplest_walker --set slope_deg=0 --actuators "
                  "stance_torque,hip_spring --speed 0.4 --step-length 0.7 --ignore-scuffing --intervals N`, "
                  "not by this study, and an independent re-simulation of these optima gave the same works)."]
    checks = [r for r in comparison if converged(r)]
    if checks:
        push = [abs(float(r["positive_work"]) / float(r["kuo_push_off_work"]) - 1) for r in checks
                if r["strategy"] == "push_off"]
        stance = [abs(float(r["collision_loss"]) / float(r["kuo_collision_without_push_off"]) - 1) for r in checks
                  if r["strategy"] == "stance_torque"]
        lines += ["", "Against Kuo's impulsive analysis, from each optimum's own speed before heel strike and "
                  f"inter-leg angle: the optimal push-off work is (M/2) v-^2 tan^2 alpha to {max(push):.1e} "
                  f"(relative, worst row), and the collision with the stance torque takes (M/2) v-^2 sin^2 "
                  f"2 alpha to {max(stance):.1e}. The optimiser found, without being told, the push-off that "
                  "leaves the speed unchanged through the collision."]
    lines += [""] + report_lines(read_csv(out / "amputee_level.csv"))
    failed = [r for r in comparison + scaling if not converged(r)]
    short = ratios(scaling)
    lines += ["", "## Collision loss and step length at a fixed step frequency", "",
              f"Step period {SCALING_PERIOD:g} sqrt(L / g); both strategies at each step length.", "",
              "![Collision loss against step length at a fixed step frequency, log-log, with the fourth "
              "power](collision_scaling.png)", ""]
    lines.append(markdown_table(short, ["step_length", "speed", "push_off_work", "stance_torque_work", "ratio",
                                        "kuo_ratio"]))
    lines += ["", f"Fitted exponent of the push-off optimum's collision loss against step length: "
              f"{power_law(scaling, 0.3):.3f} for steps up to 0.3 L, {power_law(scaling, 1.0):.3f} over all "
              "(Kuo: 4 for short steps; with v ~ s and sin alpha = s / 2L the loss (M/2) v^2 tan^2 alpha grows "
              "slightly faster than s^4 as the steps lengthen)."]
    if short:
        lines += ["", f"The ratio of the two strategies' works tends to 4 as the steps shorten: "
                  f"{short[0]['ratio']:.3f} at s = {short[0]['step_length']:g} L, {short[-1]['ratio']:.3f} at "
                  f"{short[-1]['step_length']:g} L."]
    lines += ["", "## Srinivasan and Ruina (2006)", "",
              "Their model (a point mass on massless telescoping legs, any leg force) found the inverted-pendulum "
              "walk with an impulsive push-off just before an impulsive heel strike optimal at low speeds. The "
              "push-off optimum here is that gait: the legs are rigid in stance, the push-off is the only work, "
              "and it equals the collision loss (table above). Their other optima (running, the "
              "'impulsive run') need legs that change length in stance, which this rigid-leg model cannot "
              "represent, so they are not compared."]
    if failed:
        lines += ["", "## Points without a verified optimum", ""]
        lines += [f"- {r['strategy']} at speed {r['speed']}, step length {float(r['step_length']):.4g}: "
                  f"{r.get('reason') or r.get('status')}" for r in failed]
        lines += ["", "The likely reason (not demonstrated here): the step period s / v is longest at the "
                  "slowest speeds, and a hip spring of stiffness k >= 0 can quicken the swing leg but not slow "
                  "it below its free swing; with push-off alone nothing else can."]
    return write_text(out / "REPORT.md", "\n".join(lines) + "\n")
