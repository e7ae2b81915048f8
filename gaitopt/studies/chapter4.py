"""The thesis' Chapter 4 studies, by direct solves and continuation (`make figures-ch4`).

Each study is a function returning a table (a list of row dicts) or a branch;
`chapter4_report.run_all` writes them to CSV with their figures, `write_report` puts our numbers
beside the thesis' in REPORT.md.

* `trajectory_study` (Fig 4.3): the hip's path rolling on a symmetric foot
  (Gard and Childress' circle, `rolling_path`, `vertex_path_radius`) and the
  paths of the three masses and the centre of mass over a realistic step.
* `gamma_sweep` (Fig 4.6): inter-leg angle and step period per stance leg
  against the leg length ratio gamma, the prosthetic leg's centre of mass moved
  with its mass fixed (nu fixed), as the thesis does; by continuation, branch by
  branch, with folds and gaps shown.
* `loci` (Fig 4.7): the inter-leg-angle and step-period symmetry loci (gain
  against forefoot arc) for the three persons and physiological gains 1.5, 2.5.
* `limit_cycle_gaits` (Fig 4.8): the stride with identical shapes and with the
  prosthetic shape optimised for step period and for inter-leg angle (gain 1.2).
* `period_doubling_study` (Section 4.4.2's 4-step walking): the identical-shapes
  stride continued in slope through its period doubling onto the K = 4 branch.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from gaitopt.amputee.asymmetry import SymmetryTarget, asymmetry
from gaitopt.amputee.loci import symmetry_locus
from gaitopt.amputee.symmetrize import symmetrize
from gaitopt.continuation.branch import ContinuationSettings, SpecialKind
from gaitopt.continuation.gaits import continue_gait
from gaitopt.hybrid.simulation import simulate
from gaitopt.model import shipped
from gaitopt.model.problem import Problem, from_dict, load
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.settings import GaitError, NoGaitError, OrbitSettings
from gaitopt.prosthesis.rollover_fit import fit_circle
from gaitopt.studies.parallel import StagePart

PERSONS = ("small", "mid", "large")


PHYSIOLOGICAL_GAINS = (1.5, 2.5)


STRIDE = OrbitSettings(period=2, attractor=None)


GAMMA_KEY = "legs.prosthetic.com_from_ankle"


PROBLEMS = shipped.PROBLEMS


def person_problem(person: str, physiological_gain: float = 1.5) -> Problem:
    problem = load(PROBLEMS / f"amputee_{person}.toml")
    return problem.with_values({"legs.physiological.foot.gain": physiological_gain})


def lumped(problem: Problem) -> Problem:
    """The same walker as a lumped problem (hip mass and leg masses, centres of mass and
    lengths as keys), so that a leg's centre of mass can be set directly."""
    return problem.lumped()


def length_ratio(problem: Problem) -> float:
    """gamma = b_prosthetic / b_physiological, b = length - com_from_ankle (Table 4.1)."""
    legs = {leg.name: leg for leg in problem.legs}
    b = {n: leg.length - leg.com_from_ankle for n, leg in legs.items()}
    return b["prosthetic"] / b["physiological"]


def prosthetic_com(problem: Problem, gamma: float) -> float:
    """The prosthetic leg's com_from_ankle giving length ratio gamma (inverting `length_ratio`)."""
    legs = {leg.name: leg for leg in problem.legs}
    phys, pros = legs["physiological"], legs["prosthetic"]
    return pros.length - gamma * (phys.length - phys.com_from_ankle)


def _at_gamma(problem: Problem, gamma: float) -> Problem:
    return problem.with_values({GAMMA_KEY: prosthetic_com(problem, gamma)})


def gait_row(gait, **extra) -> dict:
    a = asymmetry(gait)
    row = dict(extra)
    for leg in a.legs:
        row[f"interleg_angle_{leg}"] = a.interleg_angle[leg]
        row[f"step_period_{leg}"] = a.step_period[leg]
        row[f"step_length_{leg}"] = a.step_length[leg]
    row.update(interleg_difference=a.interleg_difference, period_difference=a.period_difference,
               spectral_radius=gait.spectral_radius, stable=gait.stable)
    return row


def gamma_sweep(problem: Problem, label: str, low: float = 0.55, high: float = 1.0,
                seed_step: float = 0.02) -> list[dict]:
    """Fig 4.6: the stride against gamma, by continuation in the prosthetic leg's centre of
    mass (mass fixed, so nu is fixed, as in the thesis; gamma is linear in it).

    The branch through the problem's gamma is continued both ways.  Where a branch ends
    (the swing foot grazing the slope ahead of the stance foot, no gait) or folds back
    before an end of [low, high], the stride is solved directly at gamma `seed_step`
    further on (and further, until one is found) and continued both ways from there, so
    coexisting strides and gaps show as separate branches (column `branch`, points in
    arclength order) instead of a warm-started sweep jumping between them.  Folds and
    period doublings are in `special`, each branch's end in `end`.
    """
    base = lumped(problem)
    com_at_one, com_at_zero = prosthetic_com(base, 1.0), prosthetic_com(base, 0.0)  # linear in gamma
    settings = ContinuationSettings(switch_branches=False)
    rows: list[dict] = []

    def follow(name, start, stop) -> list[float]:
        try:
            branch = continue_gait(base, GAMMA_KEY, prosthetic_com(base, start),
                                   prosthetic_com(base, stop), settings, STRIDE)
        except (GaitError, NoGaitError):   # no stride to start from here: the next seed is tried
            return []
        if len(branch.points) < 2:  # inadmissible where it starts
            return []
        gammas = []
        for point in branch.points:
            gammas.append((com_at_zero - point.parameter) / (com_at_zero - com_at_one))
            rows.append(gait_row(point.gait, case=label, branch=name, gamma=gammas[-1],
                                 special="; ".join(point.labels), end=branch.ending))
        return gammas

    gamma0 = length_ratio(base)
    reach = 0.5 * seed_step
    for end, name in ((high, "upwards"), (low, "downwards")):
        direction = 1.0 if end > gamma0 else -1.0

        def furthest(*values):
            return max(values, key=lambda g: direction * g)

        seen = follow(f"through the person's gamma, {name}", gamma0, end)
        seed = frontier = gamma0  # the last start tried; the furthest gamma covered
        while True:
            frontier = furthest(frontier, *seen)
            seed = furthest(seed, frontier)
            if direction * (end - seed) <= reach:
                break
            seed = seed + direction * min(seed_step, direction * (end - seed))
            seen = follow(f"from gamma {seed:.2f}, {name}", seed, end)
            if seen:
                follow(f"from gamma {seed:.2f}, back", seed, frontier)
    return rows


def crossing(rows: list[dict], column: str, x: str = "gamma", max_gap: float = 0.03) -> float | None:
    """Where `column` changes sign along `x` (linear interpolation between neighbours less
    than `max_gap` apart, so never across a gap in the branches), if it does."""
    for a, b in zip(rows, rows[1:]):
        if a[column] * b[column] < 0 and abs(b[x] - a[x]) < max_gap:
            return a[x] - a[column] * (b[x] - a[x]) / (b[column] - a[column])
    return None


def optimal_gains(problem: Problem, start=None, targets=tuple(SymmetryTarget)) -> dict:
    """The prosthetic gains giving each symmetry of `targets` (thesis: 2.27 and 1.1 at
    forefoot arc 17 cm)."""
    start = start or solve(problem, STRIDE)
    return {target: symmetrize(problem, target, ("legs.prosthetic.foot.gain",), start=start)
            for target in targets}


def locus_rows(part: tuple[str, float, SymmetryTarget]) -> list[dict]:
    """The rows of one Fig 4.7 locus (person, physiological gain, target); a locus that
    cannot be traced is a row with its reason (the figure shows the gap)."""
    person, gain, target = part
    problem = person_problem(person, gain).with_values({"legs.prosthetic.foot.forefoot_arc": 0.17})
    try:
        locus = symmetry_locus(problem, target)
    except Exception as error:  # recorded, not hidden: the figure shows the gap
        return [{"person": person, "physiological_gain": gain, "target": target.value,
                 "note": f"no locus: {error}"}]
    ends, rows = locus.ends, []
    for row in locus.rows():
        row.update(person=person, physiological_gain=gain, end=ends[row["side"]] if row["side"] < len(ends) else "")
        rows.append(row)
    return rows


def locus_stage() -> list[StagePart]:
    """Fig 4.7's loci as parts of a parallel stage: both symmetry loci for every person
    and physiological gain, in the order of the table."""
    return [StagePart(f"{person} person, gain {gain}, {target.value} locus", locus_rows, ((person, gain, target),))
            for person in PERSONS for gain in PHYSIOLOGICAL_GAINS for target in SymmetryTarget]


def locus_value(rows, person, gain, target, column, at_column, at) -> float | None:
    """Interpolate `column` along a locus at `at_column` = at (first crossing)."""
    part = [r for r in rows if r.get("person") == person and r.get("physiological_gain") == gain
            and r.get("target") == target and at_column in r]
    part.sort(key=lambda r: r["legs.prosthetic.foot.forefoot_arc"])
    for a, b in zip(part, part[1:]):
        if (a[at_column] - at) * (b[at_column] - at) <= 0 and a[at_column] != b[at_column]:
            t = (at - a[at_column]) / (b[at_column] - a[at_column])
            return a[column] + t * (b[column] - a[column])
    return None


def limit_cycle_gaits(problem: Problem, gain: float = 1.2) -> dict:
    """Fig 4.8: the stride with identical shapes, and with gain `gain` and the forefoot
    arc optimised for step period and for inter-leg angle."""
    at = problem.with_values({"legs.prosthetic.foot.gain": gain})
    gaits = {"identical shapes": solve(problem, STRIDE)}
    start = solve(at, STRIDE)
    for target in (SymmetryTarget.PERIOD, SymmetryTarget.INTERLEG):
        result = symmetrize(at, target, ("legs.prosthetic.foot.forefoot_arc",), start=start)
        gaits[f"optimised for {'step period' if target is SymmetryTarget.PERIOD else 'inter-leg angle'} "
              f"(forefoot arc {result.parameters['legs.prosthetic.foot.forefoot_arc'] * 100:.1f} cm)"] = result.gait
    return gaits


def gard_childress_problem() -> Problem:
    """Fig 4.3a's walker (Section 4.4.1): hip mass 52.3 kg on feet of gain 0.77 with equal
    11 cm hindfoot and forefoot arcs; the mid person's legs otherwise.  The hip's path over
    the roll is kinematic (it depends on the shape and the leg length, not the masses)."""
    foot = {"kind": "parabola", "gain": 0.77, "vertex_offset": 0.0, "hindfoot_arc": 0.11, "forefoot_arc": 0.11}
    raw = copy.deepcopy(person_problem("mid").lumped().raw)
    raw = dict(raw, hip_mass=52.3)
    for leg in raw["legs"].values():
        leg["foot"] = dict(foot)
    return from_dict(raw, source="Fig 4.3a (Gard and Childress)")


def rolling_path(problem: Problem, leg: int = 0, samples: int = 201,
                 half_range: float | None = None) -> dict[str, np.ndarray]:
    """The hip's path while leg `leg`'s foot rolls over its roll-over shape (Fig 4.3a).

    Purely kinematic: hip = ankle + L e_y(theta) with the ankle placed by rolling without
    slip (`walker.kinematics`), for theta over the shape's rolling phase (between the
    heel and toe pivots), or over [-half_range, half_range] if given.  Slope frame, the
    contact at theta = 0 at the origin."""
    model = WalkerModel(problem)
    functions, body, phases = model.functions(leg), model.body(leg), model.phases(leg)
    rolling = [k for k, kind in enumerate(phases.kinds) if kind.rolling]
    if not rolling:
        raise GaitError("rolling_path needs a foot with a rolling phase (not a point foot)")
    k = rolling[0]
    low = phases.boundaries[k - 1] if k > 0 else -0.5
    high = phases.boundaries[k] if k < len(phases.boundaries) else 0.5
    if half_range is not None:
        low, high = -half_range, half_range
    theta = np.linspace(low, high, samples)
    hip = np.array([np.array(functions.points([t, -t, 0, 0], body, phases.segments[k]))[:, 1] for t in theta])
    return {"theta": theta, "hip_x": hip[:, 0], "hip_y": hip[:, 1]}


def vertex_path_radius(length: float, gain: float) -> float:
    """Radius of curvature of the hip's path at the vertex of a parabola of gain r.

    The foot osculates a circle of radius R = r / 2 centred R above the ankle, so the hip
    (L above the contact) moves like a point at L - R from the centre of a rolling disk:
    x = R theta + (L - R) sin theta, y = R + (L - R) cos theta, of curvature
    (L - R) / L^2 at theta = 0: the radius is L^2 / (L - R), longer than the leg (Gard
    and Childress' virtual leg reaching below the floor)."""
    r = gain / 2
    return length**2 / (length - r)


def step_paths(gait) -> list[dict]:
    """Fig 4.3b: hip, stance-leg and swing-leg centres of mass and the walker's centre of
    mass over the first step of a gait, by event-resolved simulation (slope frame, the
    stance contact at the step's start at the origin)."""
    run = simulate(gait.problem, gait.state0, 1, stance=gait.stance0, record=True)
    model = WalkerModel(gait.problem)
    rows = []
    for t, x, stance, phase, step in zip(run.trajectory.time, run.trajectory.state, run.trajectory.stance,
                                         run.trajectory.phase, run.trajectory.step):
        if step != 0:
            continue
        functions, body = model.functions(stance), model.body(stance)
        seg = model.phases(stance).segments[phase]
        points = np.array(functions.points(x, body, seg))
        com = np.array(functions.centre_of_mass(x, body, seg)).ravel()
        rows.append({"time": t, "hip_x": points[0, 1], "hip_y": points[1, 1],
                     "stance_com_x": points[0, 2], "stance_com_y": points[1, 2],
                     "swing_com_x": points[0, 3], "swing_com_y": points[1, 3],
                     "com_x": com[0], "com_y": com[1]})
    return rows


def trajectory_study() -> dict:
    """Fig 4.3: (a) the hip's path rolling on the symmetric 11 cm / 11 cm foot and its
    circle fit; (b) the mid person's step on the realistic 3 cm / 14 cm foot."""
    gard = gard_childress_problem()
    path = rolling_path(gard)
    length = gard.legs[0].length
    stride = solve(person_problem("mid"), STRIDE)
    rows = step_paths(stride) if stride.converged else []
    return {"rolling": path, "rolling_fit": fit_circle(path["hip_x"], path["hip_y"]),
            "rolling_vertex_radius": vertex_path_radius(length, 0.77), "leg_length": length,
            "step": rows, "step_hip_fit": fit_circle([r["hip_x"] for r in rows], [r["hip_y"] for r in rows])
            if rows else None, "step_com_fit": fit_circle([r["com_x"] for r in rows], [r["com_y"] for r in rows])
            if rows else None}


def period_doubling_study(person: str = "large", low: float = 1.5, high: float = 2.2):
    """The stride with identical shapes continued in slope (Section 4.4.2's 4-step walking):
    the period doubling where a multiplier passes -1, and the K = 4 branch switched onto
    there.  Returns the continued branch (the K = 4 branch is its child)."""
    return continue_gait(person_problem(person), "slope_deg", low, high, ContinuationSettings(max_period=4), STRIDE)


def period_doubling_rows(person: str, branch, slope: float = 2.0) -> list[dict]:
    """Summary rows of `period_doubling_study`: where the stride period-doubles, and the
    K = 4 gait at `slope` (its spectral radius), if the branch reaches it."""
    doublings = [s for s in branch.special if s.kind is SpecialKind.PERIOD_DOUBLING]
    rows = [{"quantity": f"identical shapes, {person} person: slope of the stride's period doubling (deg)",
             "value": doublings[0].parameter if doublings else math.nan}]
    for child in branch.children:
        near = min(child.points, key=lambda point: abs(point.parameter - slope), default=None)
        if child.period == 4 and near is not None and abs(near.parameter - slope) < 0.05:
            rows.append({"quantity": f"identical shapes, {person} person: K = 4 gait nearest {slope:g} deg, "
                                     "spectral radius", "value": near.gait.spectral_radius,
                         "stable": near.gait.stable, "slope_deg": near.parameter})
    walked = settled_period(person_problem(person).with_values({"slope_deg": slope}))
    rows.append({"quantity": f"identical shapes, {person} person at {slope:g} deg: period the simulated walker "
                             "settles into (steps)", "value": walked if walked is not None else math.nan})
    return rows


def settled_period(problem: Problem, steps: int = 3000, tol: float = 1e-8, max_period: int = 8) -> int | None:
    """The period (in steps) of what an event-resolved simulation from the default start
    settles into: the least lag over which the post-impact state repeats to `tol`."""
    run = simulate(problem, None, steps, until_change=tol, lag=math.lcm(*range(1, max_period + 1)))
    if run.fell:
        return None
    return next((lag for lag in range(1, max_period + 1) if run.step_change(lag) < tol), None)
