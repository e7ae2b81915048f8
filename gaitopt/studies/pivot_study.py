"""Verification studies of the pivot model: its convergence to exact rolling.

1. The rolling disk (thesis Section 3.3.5.1, Fig 3.5): a point mass at the
   centre of a disk of radius 10 m rolls from rest down 4 deg for 4 s; with NP
   pivots on the disk's arc, the distance travelled against the analytic
   g sin(phi) t^2 / 2.
2. The walker (Section 3.3.5.2, Fig 3.6): the periodic gait of the pivot model
   against e, for the thesis' case (mass ratio 2, length ratio 1, 2 deg,
   hindfoot and forefoot 16 cm, gain 0.8) and an arc foot, with both pivot
   transitions, beside the rolling model's gait.
3. The cost: how large e must be for a given accuracy, and what e = 3000
   costs in accuracy and time.

Errors are not smooth in e (where the pivots fall relative to the heel-strike
contact changes discontinuously with e, and first-order terms of opposite sign
compete), so instead of Richardson extrapolation the studies measure the error
over a wide range of e, its upper envelope (the largest error at or beyond each
e) and the order of that envelope, fitted by least squares in log-log.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from gaitopt.base.tables import read_csv, write_csv
from gaitopt.hybrid.pivots import integrate_stance_pivots
from gaitopt.hybrid.reference import reference_step
from gaitopt.hybrid.simulation import default_state, simulate
from gaitopt.model import shipped
from gaitopt.model.keys import ContactModel
from gaitopt.model.problem import Problem, from_dict, load, loads
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.settings import OrbitSettings
from gaitopt.studies.parallel import PartialTable, parallel_map

# The study compares models on one gait each; which gait the walker falls into is not its question.
GAIT = OrbitSettings(attractor=None)


PROBLEMS = shipped.PROBLEMS


# 19 pivot counts, about log-spaced from 10 to 5000 (disk: to 5120).
WALKER_COUNTS = (10, 14, 20, 28, 40, 56, 80, 113, 160, 226, 320, 452, 640, 905, 1280, 1810, 2560,
                 3620, 5000)


DISK_COUNTS = (10, 14, 20, 28, 40, 56, 80, 113, 160, 226, 320, 452, 640, 905, 1280, 1810, 2560,
               3620, 5120, 7240, 10240, 14480, 20480)


QUICK_COUNTS = (10, 20, 40, 80, 160, 320)


THESIS_PIVOTS = 3000


DISK = """
name = "rolling disk (thesis Section 3.3.5.1)"
slope_deg = 4.0
hip_mass = 1.0
model = "pivots"
pivots = 10
[leg]
mass = 1e-12          # negligible legs: the point mass is at the centre of the disk
length = 10.0         # the hip is the disk's centre
com_from_ankle = 5.0
[leg.foot]
kind = "arc"
radius = 10.0         # centre at the hip
hindfoot_arc = 0.0    # the disk starts on its first pivot
forefoot_arc = 6.0    # more than the 5.47 m rolled in 4 s
"""


DISK_TIME = 4.0


def disk_problem(pivots: int) -> Problem:
    return loads(DISK, {"pivots": pivots}, source="<rolling disk>")


def disk_exact_distance(problem: Problem, duration: float = DISK_TIME) -> float:
    """s(T) = g sin(phi) T^2 / 2 of a point mass at the centre of a rolling disk."""
    return problem.gravity * math.sin(problem.slope) * duration**2 / 2


def disk_study(counts=DISK_COUNTS) -> list[dict]:
    rows = []
    for count in counts:
        problem = disk_problem(count)
        model = WalkerModel(problem)
        f, body = model.functions(0), model.body(0)
        start = np.zeros(4)
        started = time.perf_counter()
        x, seg, outcome = integrate_stance_pivots(problem, start, DISK_TIME)
        seconds = time.perf_counter() - started
        hip_end = np.array(f.points(x, body, seg), dtype=float)[:, 1]
        hip_start = np.array(f.points(start, body, model.phases(0).segments[1]), dtype=float)[:, 1]
        distance = float(hip_end[0] - hip_start[0])
        exact = disk_exact_distance(problem)
        rows.append({"pivots": count, "distance_m": distance, "exact_m": exact,
                     "error_m": distance - exact, "outcome": outcome.name.lower(), "seconds": seconds})
    b = disk_asymptote(rows)
    for row in rows:
        row["error_over_dissipation_estimate"] = row["error_m"] / (-b / (row["pivots"] - 1))
    return rows


def envelope(counts, errors) -> np.ndarray:
    """Indices of the upper envelope: points whose |error| is the largest at or beyond their e."""
    errors = np.abs(np.asarray(errors, dtype=float))
    keep, worst = [], -np.inf
    for i in range(len(errors) - 1, -1, -1):
        if errors[i] > worst:
            keep.append(i)
            worst = errors[i]
    return np.array(sorted(keep))


def fitted_order(counts, errors) -> float:
    """Least-squares slope of -log|error| against log e."""
    counts, errors = np.asarray(counts, dtype=float), np.abs(np.asarray(errors, dtype=float))
    if len(counts) < 2:
        return math.nan
    return float(-np.polyfit(np.log(counts), np.log(errors), 1)[0])


def envelope_constant(counts, errors) -> float:
    """The smallest C with |error| <= C / e at every e of the study."""
    return float(np.max(np.abs(np.asarray(errors)) * np.asarray(counts, dtype=float)))


@dataclass(frozen=True)
class WalkerCase:
    name: str
    problem: Problem   # the rolling model


def walker_cases() -> tuple[WalkerCase, ...]:
    """The thesis' Section 3.3.5.2 walker, and the same walker on arc feet."""
    rollover = load(PROBLEMS / "rollover_gain08.toml")
    arc = rollover.with_foot({"kind": "arc", "radius": 0.4, "hindfoot_arc": 0.15, "forefoot_arc": 0.15})
    return (WalkerCase("rollover (r_f = r_h = 0.8, 16 cm)", rollover),
            WalkerCase("arc (R = 0.4 m, 15 cm each way)", arc),
            WalkerCase("unequal legs, rollover feet (period 2)", unequal_legs(rollover)))


def unequal_legs(problem: Problem) -> Problem:
    """The walker with one leg 25 % lighter and its centre of mass 10 cm higher
    (in the spirit of thesis Fig 4.4: two different legs, a period-2 gait)."""
    raw = dict(problem.raw)
    leg = raw.pop("leg")
    raw["legs"] = {"physiological": leg,
                   "prosthetic": dict(leg, mass=0.75 * leg["mass"], com_from_ankle=leg["com_from_ankle"] + 0.1)}
    return from_dict(raw, source="<unequal legs>")


def a4_limit_gait(problem: Problem, start, tol: float = 1e-11, max_steps: int = 500):
    """The gait of the problem with model = "a4_limit" (the A4 pivot model's e -> infinity
    limit, `walker.a4_limit_dynamics`) near the post-impact state `start`.

    Solved by shooting from a walk of gaitopt's simulator from `start`, and accepted when
    one period by an independent route (scipy's DOP853, `reference_step`) returns to it
    to 1e-9; else settled by that route from `start`, to `tol`, as the thesis would.
    Returns (step period, inter-leg angle).
    """
    problem = problem.with_values({"model": ContactModel.A4_LIMIT.value})
    steps = 1 if problem.identical_legs else 2
    gait = a4_limit_by_shooting(problem, start, steps)
    if gait is not None:
        y, first = np.array(gait.state0, dtype=float), None
        for k in range(steps):
            result = reference_step(problem, y, stance=(gait.stance0 + k) % 2)
            if result is None:
                break
            x_end, period, y = result
            first = first or (period, float(x_end[0] - x_end[1]))
        else:
            if float(np.max(np.abs(y - gait.state0))) < 1e-9:
                return first
    return a4_limit_settled(problem, start, steps, tol, max_steps)


def a4_limit_by_shooting(problem: Problem, start, steps: int):
    """The a4_limit gait by shooting from `steps` simulated steps after a short walk from
    `start` (None if the walk falls or Newton fails)."""
    from gaitopt.periodic.guesses import guess_from_steps
    from gaitopt.periodic.orbit import solve_from_guess

    walk = simulate(problem, start, 4 * steps)
    if len(walk.steps) < 4 * steps:
        return None
    guess = guess_from_steps(problem, list(walk.steps[-steps:]), GAIT)
    gait = solve_from_guess(problem, guess, replace(GAIT, period=steps))
    return gait if gait.converged else None


def a4_limit_settled(problem: Problem, start, steps: int, tol: float, max_steps: int):
    """(step period, inter-leg angle) of the walk by `reference_step` from `start`, settled to `tol`."""
    y = np.array(start, dtype=float)
    for _ in range(max_steps):
        y_start, first = y, None
        for k in range(steps):
            stance = (problem.first_stance + k) % 2
            result = reference_step(problem, y, stance=stance)
            if result is None:
                raise RuntimeError("the A4 limit model fell")
            x_end, period, y = result
            first = first or (period, float(x_end[0] - x_end[1]))
        if float(np.max(np.abs(y - y_start))) < tol:
            return first
    raise RuntimeError("the A4 limit model did not settle")


def a4_limit_against_leg_mass(ratios=(0.5, 0.1, 1e-2, 1e-3, 1e-4)) -> list[dict]:
    """The A4 limit against exact rolling as the legs get lighter (thesis walker's feet)."""
    base = load(PROBLEMS / "rollover_gain08.toml")
    rows = []
    for ratio in ratios:
        problem = base.with_values({"leg.mass": ratio * base.hip_mass})
        rolling = solve(problem, GAIT)
        period, angle = a4_limit_gait(problem, rolling.state0)
        rows.append({"leg_to_hip_mass": ratio, "rolling_step_period_s": rolling.steps[0].step_period,
                     "a4_limit_step_period_s": period,
                     "relative_difference": period / rolling.steps[0].step_period - 1})
    return rows


def walker_study(case: WalkerCase, impact: str, counts=WALKER_COUNTS) -> list[dict]:
    """Pivot-model gaits against e, beside the rolling gait of the same walker (and,
    for the thesis transition, beside its own e -> infinity limit)."""
    rolling = solve(case.problem, GAIT)
    reference = rolling.steps[0]
    limit = a4_limit_gait(case.problem, rolling.state0) if impact == "thesis" else None
    rows = []
    for count in counts:
        problem = case.problem.with_values({"model": "pivots", "pivots": count, "pivot_impact": impact})
        started = time.perf_counter()
        gait = solve(problem, GAIT)
        seconds = time.perf_counter() - started
        row = {"case": case.name, "pivot_impact": impact, "pivots": count, "converged": gait.converged,
               "rolling_step_period_s": reference.step_period,
               "rolling_interleg_angle_rad": reference.interleg_angle, "solve_seconds": seconds}
        if gait.converged:
            step = gait.steps[0]
            for k in range(1, gait.period):
                other, ref = gait.steps[k], rolling.steps[k]
                row.update({f"step_period_{k + 1}_s": other.step_period,
                            f"period_error_{k + 1}_s": other.step_period - ref.step_period,
                            f"interleg_angle_{k + 1}_rad": other.interleg_angle,
                            f"angle_error_{k + 1}_rad": other.interleg_angle - ref.interleg_angle})
            # Scatter of the settled walk: 10 more periods simulated from the gait,
            # each step against the step one period (K steps) later.
            k = gait.period
            run = simulate(problem, gait.state0, 10 * k, stance=gait.stance0)
            periods = np.array([s.step_period for s in run.steps])
            angles = np.array([s.interleg_angle for s in run.steps])
            periods, angles = periods[k:] - periods[:-k], angles[k:] - angles[:-k]
            row.update(step_period_s=step.step_period, interleg_angle_rad=step.interleg_angle,
                       period_error_s=step.step_period - reference.step_period,
                       angle_error_rad=step.interleg_angle - reference.interleg_angle,
                       period_scatter_s=float(np.max(np.abs(periods))),
                       angle_scatter_rad=float(np.max(np.abs(angles))),
                       spectral_radius=gait.spectral_radius,
                       cost_of_transport=gait.cost_of_transport)
            if limit is not None:
                row.update(limit_step_period_s=limit[0], limit_interleg_angle_rad=limit[1],
                           limit_period_error_s=step.step_period - limit[0],
                           limit_angle_error_rad=step.interleg_angle - limit[1])
        rows.append(row)
    return rows


def cost_study(walker_rows: list[dict], targets=(1e-2, 1e-3, 1e-4, 1e-5)) -> list[dict]:
    """The e each relative accuracy needs (from the envelope constants), and e = 3000 timed."""
    rows = []
    case = walker_cases()[0]
    rigid = [r for r in walker_rows if r["case"] == case.name and r["pivot_impact"] == "rigid"
             and r["converged"]]
    counts = [r["pivots"] for r in rigid]
    c_period = envelope_constant(counts, [r["period_error_s"] for r in rigid])
    c_angle = envelope_constant(counts, [r["angle_error_rad"] for r in rigid])
    period, angle = rigid[0]["rolling_step_period_s"], rigid[0]["rolling_interleg_angle_rad"]
    for target in targets:
        rows.append({"quantity": f"relative accuracy {target:g}",
                     "pivots_for_step_period": math.ceil(c_period / (target * period)),
                     "pivots_for_interleg_angle": math.ceil(c_angle / (target * angle))})
    # e = 3000 against the rolling model: accuracy and time.
    problem = case.problem.with_values({"model": "pivots", "pivots": THESIS_PIVOTS})
    start = default_state(case.problem)
    started = time.perf_counter()
    run = simulate(problem, start, 2000, until_change=1e-9)
    settle = time.perf_counter() - started
    solve(case.problem, GAIT)
    started = time.perf_counter()
    rolling = solve(case.problem, GAIT)
    direct = time.perf_counter() - started
    started = time.perf_counter()
    simulate(case.problem, start, 1)
    rolling_step = time.perf_counter() - started
    started = time.perf_counter()
    simulate(problem, start, 1)
    pivot_step = time.perf_counter() - started
    step = run.steps[-1]
    rows.append({"quantity": "e = 3000, rigid transition",
                 "step_period_error_s": step.step_period - rolling.steps[0].step_period,
                 "interleg_angle_error_rad": step.interleg_angle - rolling.steps[0].interleg_angle,
                 "predicted_period_error_bound_s": c_period / THESIS_PIVOTS,
                 "predicted_angle_error_bound_rad": c_angle / THESIS_PIVOTS,
                 "settle_by_simulation_s": settle, "settle_steps": len(run.steps),
                 "rolling_direct_solve_s": direct, "ratio": settle / direct,
                 "pivot_step_s": pivot_step, "rolling_step_s": rolling_step})
    return rows


IMPACTS = ("rigid", "thesis")


def disk_asymptote(rows: list[dict]) -> float:
    """The dissipation-only error constant b of error ~ -b / (NP - 1) (see REPORT.md).

    Each pivot impact keeps cos(da) of the hub's speed (da = spacing / R); over a
    distance S this slows the disk so that, at fixed time, the distance falls
    short by S^2 spacing / (6 R^2), spacing = (arc of the foot) / (NP - 1).
    """
    problem = disk_problem(rows[0]["pivots"])
    foot = problem.legs[0].foot
    arc = foot.hindfoot_arc + foot.forefoot_arc
    distance = disk_exact_distance(problem)
    return distance**2 * arc / (6 * foot.radius**2)


def run_disk(out: Path, quick: bool = False) -> list[Path]:
    from gaitopt.studies.figures import pivot_disk_figure

    rows = disk_study(QUICK_COUNTS if quick else DISK_COUNTS)
    write_csv(out / "disk.csv", rows)
    pivot_disk_figure(rows, out / "disk.png", disk_asymptote(rows))
    return [out / "disk.csv", out / "disk.png"]


def walker_part(part) -> list[dict]:
    """`walker_study` of one (case, impact, counts): a part for `parallel_map`."""
    case, impact, counts = part
    return walker_study(case, impact, counts)


def run_walker(out: Path, quick: bool = False, progress=None, workers: int | None = None) -> list[Path]:
    """The walker study into `out`, its (case, impact) parts on `workers` processes."""
    from gaitopt.studies.figures import pivot_walker_figure

    counts = QUICK_COUNTS if quick else WALKER_COUNTS
    # A solve's cost grows with e: the two largest counts are a part of their own (about half
    # the work of a case), so that the parts share the workers evenly; rows stay in order.
    chunks = (counts[:-2], counts[-2:]) if len(counts) > 2 else (counts,)
    parts = [(case, impact, chunk) for case in walker_cases() for impact in IMPACTS for chunk in chunks]
    results = parallel_map(walker_part, parts, workers, progress, lambda part: f"{part[0].name}, {part[1]}, e = {part[2][0]}-{part[2][-1]}",
                           PartialTable(out / "walker.partial.csv"))
    rows = [row for part_rows in results for row in part_rows]
    write_csv(out / "walker.csv", rows)
    write_csv(out / "a4_leg_mass.csv", a4_limit_against_leg_mass())
    pivot_walker_figure(rows, out / "walker.png")
    return [out / "walker.csv", out / "a4_leg_mass.csv", out / "walker.png"]


def run_cost(out: Path, quick: bool = False, workers: int | None = None) -> list[Path]:
    from gaitopt.studies.figures import pivot_cost_figure

    if not (out / "walker.csv").exists():
        run_walker(out, quick, workers=workers)
    walker_rows = read_csv(out / "walker.csv")
    rows = cost_study(walker_rows)
    write_csv(out / "cost.csv", rows)
    pivot_cost_figure(walker_rows, out / "cost.png")
    return [out / "cost.csv", out / "cost.png"]


def replot(out: Path) -> list[Path]:
    """The figures redrawn from the CSV files in `out` (seconds, no solves)."""
    from gaitopt.studies.figures import (
        pivot_cost_figure,
        pivot_disk_figure,
        pivot_walker_figure,
    )

    out = Path(out)
    disk, walker = read_csv(out / "disk.csv"), read_csv(out / "walker.csv")
    pivot_disk_figure(disk, out / "disk.png", disk_asymptote(disk))
    pivot_walker_figure(walker, out / "walker.png")
    pivot_cost_figure(walker, out / "cost.png")
    return [out / "disk.png", out / "walker.png", out / "cost.png"]
