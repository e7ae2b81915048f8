"""`optimize`: a periodic powered gait that minimises an actuation cost
(docs/theory/powered-walking.md).

The path: the passive gait of the same walker on a small slope (`guess_slope_deg`)
gives the phase sequence and the start; Ipopt solves the NLP (`nlp`) on the
problem's own slope (level ground: slope_deg = 0) with the actuators, bounds and
targets; the open-loop multipliers come from the exact Jacobian of the powered
shooting equations; an independent simulation of the controls (`verify`) must return
to the first state and reproduce every actuator's work, or nothing is reported as a
gait.
"""

from __future__ import annotations

import dataclasses
import functools
import time

import casadi as ca
import numpy as np
import scipy.linalg

from gaitopt.base import interrupts
from gaitopt.base.options import with_options
from gaitopt.hybrid.events import min_heel_strike_gap
from gaitopt.hybrid.steps import SimulationSettings
from gaitopt.model.feet import end_positions
from gaitopt.model.keys import ContactModel
from gaitopt.model.problem import Problem, require_problem
from gaitopt.model.walker import BODY_SIZE, WalkerModel, swap_roles
from gaitopt.periodic.interval_maps import numeric_interval_map
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.settings import GaitError, NoGaitError, OrbitSettings
from gaitopt.periodic.shooting import parameter_vector, unknown_layout
from gaitopt.powered.actuators import (
    LEG_ACTUATORS,
    TORQUES,
    Actuator,
    OpenLoopSettings,
    PoweredSettings,
    WorkObjective,
)
from gaitopt.powered.nlp import powered_nlp
from gaitopt.powered.result import PoweredGait, PoweredStep, Verdict
from gaitopt.powered.system import powered_plan, powered_system, structure_of, system_of
from gaitopt.powered.verify import replay
from gaitopt.powered.walk import OpenLoopWalk, open_loop_walk


def optimize(problem: Problem, settings: PoweredSettings | None = None, start: PoweredGait | None = None,
             **options) -> PoweredGait:
    """The locally optimal powered gait of `problem` (on its own slope) for `settings`;
    keyword `options` set fields of the settings (`optimize(problem, speed=0.4)`).
    `start`: a powered gait of the same structure to start from (a neighbouring target).

    Ipopt finds a local optimum.  With `settings.starts` > 1 and the step length free, the
    NLP is solved first at step lengths spread around the start's and then freed from
    each; the verified gait of least objective is returned."""
    require_problem(problem, "optimize(problem)")
    settings = with_options(settings or PoweredSettings(), options, "optimize")
    began = time.perf_counter()
    period = settings.period or (1 if problem.identical_legs else 2)
    check_problem(problem, settings, period)
    if start is not None and start.w is not None and start.plan is not None and len(start.plan) == period:
        plan, w0 = start.plan, start.w
    else:
        plan, w0 = passive_start(problem, settings, period)
    p = parameter_vector(problem)
    min_gap = min_heel_strike_gap(problem, OrbitSettings().simulation)
    starts = [w0]
    system = powered_system(*structure_of(problem), plan, settings.actuators)
    for length in start_lengths(system, settings, w0, p):
        interrupts.check()
        try:
            held = solve_nlp(system, problem, dataclasses.replace(settings, step_length=length), p, w0, min_gap)
        except GaitError as error:   # an outside trial: the targets named were not the user's
            powered_nlp(system, problem, target_free(settings), ())   # the targets alone: its own error
            raise GaitError(f"starts = {settings.starts}: each extra start holds the step length first, for which "
                            "these actuators and targets leave no freedom (one equation more than they have "
                            "unknowns); give one start, or an actuator more") from error
        if held[1]["success"]:
            starts.append(held[0])
    gaits = [solve_from(problem, settings, plan, w, p, min_gap, began) for w in starts]
    own = problem.slope_deg
    if not any(g.converged for g in gaits) and start is None and 0 < own <= 10 and own != settings.guess_slope_deg:
        # The phase sequence is the guess slope's: on the problem's own slope the gait may visit
        # others (rollover_gain08 on 2 deg: heel and toe phases its 1 deg gait has not).
        own_plan, own_start = passive_start(problem, dataclasses.replace(settings, guess_slope_deg=own), period)
        if own_plan != plan:
            gaits.append(solve_from(problem, settings, own_plan, own_start, p, min_gap, began))
    good = [g for g in gaits if g.converged]
    best = min(good, key=lambda g: g.objective) if good else gaits[0]
    if best.converged and settings.open_loop is not None:
        best = dataclasses.replace(best, open_loop_walk=judge_open_loop(best, settings.open_loop))
    return dataclasses.replace(best, solve_time=time.perf_counter() - began)


def judge_open_loop(gait: PoweredGait, settings: OpenLoopSettings | None = None) -> OpenLoopWalk:
    """The open-loop walk of a gait's schedule from a perturbed start, judged (`powered.walk`)."""
    problem = gait.problem
    return open_loop_walk(system_of(gait), problem, gait.w, parameter_vector(problem),
                          min_heel_strike_gap(problem, OrbitSettings().simulation),
                          scuffing=gait.settings.ignore_scuffing, settings=settings)


def solve_from(problem: Problem, settings: PoweredSettings, plan, w0, p, min_gap: float, began: float):
    """The gait from the start w0, verified.  Where the optimum's torques pull the stance foot
    off the ground, the NLP is solved again from it with the foot kept pressed.  Where a
    power changes sign within a substep (the NLP's positive work is not the simulated one),
    or the stance foot's normal force dips to zero between substeps, the substeps are
    halved and the NLP solved again from its answer, up to `MAX_RK_STEPS` a shooting
    interval.  Where the swing foot rises onto the slope at a step's end (no heel strike of
    the model), it is solved again with the foot coming down there; where a heel strike would
    need the ground to pull the leading foot down (a push-off that launches the walker), with
    the leading foot pressed on it by the collision."""
    w, asked = w0, set()   # the constraints of RESOLVED_BY added so far
    while True:
        system = powered_system(*structure_of(problem), plan, settings.actuators)
        w, stats, objective = solve_nlp(system, problem, settings, p, w, min_gap,
                                        **{flag: flag in asked for flag in RESOLVED_BY.values()})
        status = str(stats["return_status"])
        base = dict(problem=problem, settings=settings, status=status, iterations=int(stats["iter_count"]),
                    objective=objective, period=len(plan), w=w, plan=plan)
        if not stats["success"]:
            return PoweredGait(converged=False, verdict=Verdict.NLP_FAILED,
                               reason=f"Ipopt did not solve the NLP ({status})" + (
                                   "; it was solved again with the stance foot kept pressed on the ground, as the "
                                   "optimum without that pulls the foot off it" if "pressed" in asked else "") + (
                                   f"; the feet's friction is bounded by friction_coefficient = "
                                   f"{problem.friction_coefficient:g}, which the targets may need more than"
                                   if problem.friction_coefficient is not None else ""),
                               solve_time=time.perf_counter() - began, **base)
        gait = describe(system, w, p, min_gap, began, base)
        flag = RESOLVED_BY.get(gait.verdict)
        if flag is not None and flag not in asked:
            asked.add(flag)   # the same grid again, from the answer, with that constraint
            continue
        if gait.verdict not in REFINED or 2 * settings.rk_steps > MAX_RK_STEPS:
            return gait
        settings = dataclasses.replace(settings, rk_steps=2 * settings.rk_steps)
        plan = powered_plan(plan, None, settings.rk_steps)


RESOLVED_BY = {Verdict.LIFTS_OFF: "pressed", Verdict.STRIKE_RISES: "descending", Verdict.IMPACT_PULLS: "landing"}
"""What a constraint of the NLP mends, by its `solve_nlp` flag: the stance foot kept pressed,
the swing foot coming down at heel strike, each collision pressing the leading foot down."""

MAX_RK_STEPS = 16
"""The finest substeps `solve_from` refines to, per shooting interval."""

REFINED = (Verdict.WORK_UNRESOLVED, Verdict.LIFTS_OFF)
"""What finer substeps can mend: a power changing sign within one, the stance foot's normal
force dipping to zero between them."""


def solve_nlp(system, problem: Problem, settings: PoweredSettings, p, w0, min_gap: float, pressed: bool = False,
              descending: bool = False, landing: bool = False):
    """(w, Ipopt's stats, objective) from w0.  The swing foot is kept above the ground at
    the nodes where it is ahead of the stance contact; which nodes those are depends on the
    answer, so the NLP is solved again from the answer until they no longer change.
    `pressed`: the stance foot's normal force kept positive too; `descending`: the swing
    foot coming down at heel strike; `landing`: each collision's impulse pressing the leading
    foot on the ground (`PoweredNLP`)."""
    targets = {name: getattr(settings, name) for name in ("speed", "step_length", "step_period")}

    def ahead_of(w):
        return () if settings.ignore_scuffing else nodes_ahead(system, w, p, min_gap)

    ahead, w = ahead_of(w0), w0
    for _ in range(ROUNDS):
        interrupts.check()
        nlp = powered_nlp(system, problem, target_free(settings), ahead, pressed, descending, landing)
        w, stats, objective = nlp.solve(w, p, targets)
        interrupts.check()
        now = ahead_of(w)
        if not stats["success"] or now == ahead:
            break
        ahead = now
    return w, stats, objective


def start_lengths(system, settings: PoweredSettings, w0, p) -> list[float]:
    """The step lengths the extra starts are held at first: the start's mean step length
    times 0.8, 1.25, 0.65, 1.5, ... (none when the step length is a target or follows
    from the targets)."""
    fixed = settings.step_length is not None or (settings.speed is not None and settings.step_period is not None)
    if settings.starts < 2 or fixed:
        return []
    length = float(np.mean(system.values("descriptors", w0, p)[2]))
    factors = [0.8, 1.25, 0.65, 1.5, 0.5, 1.8, 0.4]
    return [length * f for f in factors[:settings.starts - 1]]


POSITIVE_WORK_TOL = 1e-2
"""The NLP's positive work (each substep's work, its positive part) equals the simulated
one (the positive part of the power) when no power changes sign within a substep; they
must agree to this, relative."""

ROUNDS = 4
"""Solves at most, for the nodes where the swing foot is ahead (`optimize`)."""


def target_free(settings: PoweredSettings) -> PoweredSettings:
    """The settings with the target values replaced by 1 where set: the NLP takes the
    values as parameters, so one NLP serves every value."""
    return dataclasses.replace(settings, **{name: (None if getattr(settings, name) is None else 1.0)
                                            for name in ("speed", "step_length", "step_period")})


def passive_start(problem: Problem, settings: PoweredSettings, period: int):
    """(plan, w0): the passive gait on `guess_slope_deg` resampled on the powered grid."""
    slope = problem.with_values({"slope_deg": settings.guess_slope_deg})
    gait = solve(slope, OrbitSettings(period=period, attractor=None))
    if not gait.converged:
        raise NoGaitError(f"no passive {period}-step gait on a {settings.guess_slope_deg:g} deg slope to start "
                          f"from ({gait.reason}); set guess_slope_deg (--guess-slope-deg) to a slope the "
                          "walker walks down")
    plan = powered_plan(gait.plan, settings.intervals, settings.rk_steps)
    if problem.identical_legs and plan[0].stance != problem.first_stance:
        # Either leg may take the settled walk's first step; the problem's first stance leg
        # takes the powered gait's (the same equations for identical legs).
        plan = tuple(dataclasses.replace(step, stance=(problem.first_stance + k) % 2) for k, step in enumerate(plan))
    nodes, durations, _ = unknown_layout(gait.plan)
    p = parameter_vector(slope)
    w = []
    n_torques = sum(a in settings.actuators for a in TORQUES)
    for k, step in enumerate(plan):
        s = step.stance
        body = p[:BODY_SIZE] if s == 0 else np.array(swap_roles(list(p[:BODY_SIZE])), dtype=float).ravel()
        phases = slope.legs[s].foot.phases()
        for j, phase in enumerate(step.phases):
            x = np.array(gait.z[nodes[k][j][0]:nodes[k][j][0] + 4])
            h = gait.z[durations[k][j]] / phase.intervals
            phi = numeric_interval_map(slope.legs[s].foot.structure, phase.kind, phase.rk_steps)
            for _ in range(phase.intervals):
                w += list(x) + [h] + [0.0] * n_torques
                x = phi(x, body, phases.segments[phase.phase], h)[0]
    # The impulses and the spring, after every interval (the layout of `PoweredSystem`).
    w += [0.0] * (len(plan) if Actuator.PUSH_OFF in settings.actuators else 0)
    w += [0.0] * (Actuator.HIP_SPRING in settings.actuators)
    return plan, np.array(w)


def nodes_ahead(system, w, p, min_gap: float) -> tuple[int, ...]:
    """The clearance points (interior nodes and Runge-Kutta substeps, `node_clearances`)
    where the swing foot is ahead of the stance contact and above the ground in w: where the
    NLP keeps it above the ground (a foot under the ground ahead and coming up scuffs, as in
    the passive model; it must not come down through it there, which the simulation checks)."""
    clear = system.values("node_clearances", w, p)
    return tuple(i for i in range(clear.shape[1]) if clear[1, i] > min_gap and clear[0, i] > 0)


def describe(system, w, p, min_gap: float, began: float, base: dict) -> PoweredGait:
    """The optimised gait's steps, works, multipliers and verification."""
    problem, settings = base["problem"], base["settings"]
    terms = step_terms(system)
    descriptors = np.array(terms["descriptors"](w, p))
    steps = []
    for k, step in enumerate(system.plan):
        push, loss, *strike = np.array(terms["impact"][k](w, p)).ravel()
        intervals = [cols for kk, _, _, cols in system.interval_columns() if kk == k]
        works = {a: np.array(terms["work"][k][a](w, p), dtype=float).ravel() for a in system.working}
        # (replaced by the simulated power's once the simulation has run, below)
        nlp_positive = {a.value: float(np.sum(np.maximum(works[a], 0))) for a in system.working}
        steps.append(PoweredStep(
            stance_leg=problem.legs[step.stance].name, step_period=float(descriptors[0, k]),
            step_length=float(descriptors[2, k]), inter_leg_angle=float(descriptors[1, k]),
            push_off_impulse=float(w[system.impulse_columns[k]]) if system.push_off else 0.0,
            push_off_work=float(push) if system.push_off else 0.0, collision_loss=float(loss),
            heel_strike_state=[float(v) for v in strike],
            work={a.value: float(np.sum(works[a])) for a in system.working},
            positive_work=nlp_positive, positive_work_nlp=nlp_positive,
            controls={a.value: [float(w[cols.controls[m]]) for cols in intervals]
                      for m, a in enumerate(system.torques)},
            interval_durations=[[float(w[c.duration]) for c in phase] for phase in system.columns[k]]))
    x0 = np.array(w[system.columns[0][0][0].node])
    multipliers = open_loop_multipliers(system, w, p, x0)
    spring = None if system.spring_column is None else float(w[system.spring_column])
    base = dict(base, hip_stiffness=spring, active_limits=active_limits(system, settings, w, p, min_gap))
    check = replay(system, problem, w, p, min_gap, scuffing=settings.ignore_scuffing)
    nlp_work = {a: float(np.mean([s.work[a.value] for s in steps])) for a in system.working}
    base = dict(base, steps=tuple(steps), state0=x0, floquet_multipliers=multipliers,
                work_per_step={a.value: v for a, v in nlp_work.items()},
                positive_work_per_step_nlp=float(np.mean([sum(s.positive_work.values()) for s in steps])),
                solve_time=time.perf_counter() - began)
    if check.lifted:
        return PoweredGait(converged=False, verdict=Verdict.LIFTS_OFF,
                           reason=f"the independent simulation of the controls: {check.reason}, between the "
                           f"NLP's substeps ({settings.rk_steps} an interval), where it keeps the foot pressed; "
                           "use more intervals", **base)
    if check.pulled:
        return PoweredGait(converged=False, verdict=Verdict.IMPACT_PULLS,
                           reason=f"the independent simulation of the controls: {check.reason}", **base)
    if not check.ok:
        return PoweredGait(converged=False, verdict=Verdict.STRIKE_RISES if check.rising else Verdict.SIMULATION_FAILED,
                           reason=f"the independent simulation of the controls failed: "
                           f"{check.reason}", **base)
    # Each step's positive work is the simulated power's (the NLP's count stays beside it).
    steps = tuple(dataclasses.replace(step, positive_work={a.value: float(v) for a, v in simulated.items()})
                  for step, simulated in zip(steps, check.step_positive_work))
    base = dict(base, steps=steps)
    work_error = max([abs(check.work[a] - v) / max(1.0, abs(v)) for a, v in nlp_work.items()] or [0.0])
    positive = float(sum(check.positive_work.values()))
    length = float(np.mean(descriptors[2]))
    base = dict(base, verification_error=check.closure_error, friction_needed=check.friction_needed,
                impact_friction_needed=check.impact_friction_needed,
                positive_work_per_step=positive,
                cost_of_transport=positive / (problem.total_mass * problem.gravity * length))
    positive_nlp = base["positive_work_per_step_nlp"]
    if abs(positive - positive_nlp) > POSITIVE_WORK_TOL * max(abs(positive), abs(positive_nlp)):
        return PoweredGait(converged=False, verdict=Verdict.WORK_UNRESOLVED,
                           reason=f"the NLP's positive work per step ({positive_nlp:.6g} J, "
                           f"interval by interval) is not the simulated one ({positive:.6g} J): a power changes "
                           f"sign within a substep even at {settings.rk_steps} substeps an interval; use more "
                           "intervals", **base)
    if check.closure_error > settings.verify_tol or work_error > settings.verify_tol:
        return PoweredGait(converged=False, verdict=Verdict.NOT_REPRODUCED,
                           reason=f"the independent simulation of the controls does not "
                           f"reproduce the gait (state after the period off by {check.closure_error:.1e}, "
                           f"work by {work_error:.1e}; tolerance {settings.verify_tol:g})", **base)
    return PoweredGait(converged=True, verdict=Verdict.VERIFIED, reason="", **base)


def active_limits(system, settings: PoweredSettings, w, p, min_gap: float) -> tuple[str, ...]:
    """The limits the optimum sits on, in words: the least heel-strike gap (the shortest
    step the model allows) and the actuators' bounds."""
    out = []
    if np.any(system.values("gaps", w, p) <= min_gap * (1 + 1e-6) + 1e-12):
        # What could move it, of what the settings do not already ask (an outside check: the
        # cost of transport as the objective was still named as the way out).
        ways = [way for way, asked in (("a step-length target", settings.step_length is not None),
                                       ("the cost of transport as the objective",
                                        settings.objective is WorkObjective.COST_OF_TRANSPORT)) if not asked]
        out.append(f"a heel strike lands at the least gap ahead of the stance contact ({min_gap:g} m, "
                   "min_heel_strike_gap): the shortest step the model allows"
                   + (f"; {' or '.join(ways)} may move it" if ways else ""))
    bounds = {Actuator.HIP: settings.max_hip_torque, Actuator.STANCE_TORQUE: settings.max_stance_torque,
              Actuator.PUSH_OFF_TORQUE: settings.max_push_off_torque}
    for m, a in enumerate(system.torques):
        torques = np.array([w[cols.controls[m]] for *_, cols in system.interval_columns()])
        if np.isfinite(bounds[a]) and np.any(np.abs(torques) >= bounds[a] * (1 - 1e-6)):
            out.append(f"the {a.value} torque reaches its bound ({bounds[a]:g} N m)")
    impulses = np.array([w[c] for c in system.impulse_columns if c is not None])
    if len(impulses) and np.isfinite(settings.max_push_off) and np.any(impulses >= settings.max_push_off * (1 - 1e-6)):
        out.append(f"the push-off reaches its bound ({settings.max_push_off:g} N s)")
    return tuple(out)


@functools.lru_cache(maxsize=16)
def step_terms(system) -> dict:
    """Functions of (w, p) for the description: descriptors; per step (push-off work,
    collision loss) and each actuator's work terms."""
    def function(expression):
        return ca.Function("term", [system.w_symbol, system.p_symbol], [expression])

    return {"descriptors": function(system.descriptors),
            "impact": [function(ca.vertcat(s.push_off_work, s.collision_loss, s.heel_strike_state))
                       for s in system.steps],
            "work": [{a: function(ca.vertcat(*s.work[a])) for a in system.working} for s in system.steps]}


def open_loop_multipliers(system, w, p, x0) -> np.ndarray:
    """The multipliers of the open-loop return map on the heel-strike section (the map of
    R^4 has rank 3: every heel strike lands on it), sorted by decreasing modulus."""
    monodromy = system.monodromy(w, p)
    normal = np.array(system.section_normal(x0, p), dtype=float).ravel()
    tangent = scipy.linalg.null_space(normal[None, :])
    values = np.linalg.eigvals(tangent.T @ monodromy @ tangent)
    return values[np.argsort(-np.abs(values), kind="stable")]


def recorded_period(gait: PoweredGait) -> dict:
    """Samples of one period of the gait, from the independent simulation of its controls
    (`verify.replay` with `record`): time, state, stance, phase, step."""
    problem = gait.problem
    min_gap = min_heel_strike_gap(problem, OrbitSettings().simulation)
    run = replay(system_of(gait), problem, gait.w, parameter_vector(problem), min_gap,
                 scuffing=gait.settings.ignore_scuffing, record=True)
    if not run.ok:
        raise ValueError(f"{problem.name}: the powered gait's simulation failed: {run.reason}")
    return run.samples


def check_problem(problem: Problem, settings: PoweredSettings, period: int) -> None:
    """GaitError for what no optimisation can do."""
    if problem.model is not ContactModel.ROLLING:
        raise GaitError(f"model = \"{problem.model.value}\": powered walking is built on exact rolling of the "
                        "roll-over shapes (set model = \"rolling\")")
    if settings.symmetry is not None and period < 2:
        raise GaitError(f"symmetry {settings.symmetry.value}: a 1-step gait is symmetric already (set a period "
                        "of 2 for a stride)")
    names = [leg.name for leg in problem.legs]
    unknown = [leg for leg in settings.unpowered_legs if leg not in names]
    if unknown:
        raise GaitError(f"unpowered_legs: {', '.join(unknown)} is not a leg of {problem.name} (legs: "
                        f"{', '.join(dict.fromkeys(names))})")
    if settings.unpowered_legs and period < 2:
        raise GaitError(f"unpowered_legs {', '.join(settings.unpowered_legs)}: a 1-step gait has one stance leg, "
                        "so every step would lose its push-off; set a period of 2 (a stride)")
    legs = set(dict.fromkeys(names))
    dead = [a.value for a in settings.actuators if a in LEG_ACTUATORS and legs <= set(settings.unpowered_legs)]
    if dead:
        raise GaitError(f"unpowered_legs: every leg is unpowered, so {', '.join(dead)} acts on no step (leave "
                        f"{'it' if len(dead) == 1 else 'them'} out of the actuators)")
    # A bound or setting of an actuator that is not there changes nothing: said, not ignored.
    for name, actuator in (("max_hip_torque", Actuator.HIP), ("max_stance_torque", Actuator.STANCE_TORQUE),
                           ("max_push_off", Actuator.PUSH_OFF), ("max_push_off_torque", Actuator.PUSH_OFF_TORQUE),
                           ("push_off_fraction", Actuator.PUSH_OFF_TORQUE)):
        given = getattr(settings, name) != getattr(PoweredSettings, name)   # not the default
        if given and actuator not in settings.actuators:
            raise GaitError(f"{name}: there is no {actuator.value} actuator (actuators: "
                            f"{', '.join(a.value for a in settings.actuators) or 'none'})")
    limit = SimulationSettings().max_step_time * WalkerModel(problem).time_scale
    if settings.step_period is not None and settings.step_period > limit:   # the mean: some step is longer
        raise GaitError(f"step_period {settings.step_period:g} s: longer than the simulation that verifies the "
                        f"gait follows a step ({limit:.3g} s, max_step_time = {SimulationSettings().max_step_time:g} "
                        "pendulum times)")
    targets = [name for name in ("speed", "step_length", "step_period") if getattr(settings, name) is not None]
    if not settings.actuators and targets:
        raise GaitError(f"{', '.join(targets)}: a passive gait is fixed by its problem; targets need actuators")
    if settings.step_length is not None:
        # Two straight legs on the ground with their whole feet ahead and behind: no step is longer.
        reach = sum(leg.length + sum(abs(x) for x in end_positions(leg.foot).values()) for leg in problem.legs)
        if settings.step_length >= reach:
            raise GaitError(f"step_length {settings.step_length:g} m: no step of these legs is that long (both legs "
                            f"and feet laid flat reach {reach:.3g} m)")
    if problem.slope <= 0 and not any(a is not Actuator.HIP_SPRING for a in settings.actuators):
        raise GaitError("no actuator that does work, on level ground: a passive walker needs a slope (name "
                        "some actuators, e.g. push_off,hip)")


def continue_optimum(problem: Problem, settings: PoweredSettings, target: str, values, progress=None,
                     start: PoweredGait | None = None):
    """The optimal gaits along a target (`speed`, `step_length` or `step_period`) through
    `values` in turn, each optimisation started from the one before (natural-parameter
    continuation of the optimum; the first from `start` if given, e.g. a saved gait);
    yields each `PoweredGait` as it is found.  An unconverged point is yielded too and the
    next starts from the last converged one."""
    if target not in ("speed", "step_length", "step_period"):
        raise GaitError(f"continue in {target!r}: the targets are speed, step_length and step_period")
    previous = start
    for value in values:
        interrupts.check()
        gait = optimize(problem, dataclasses.replace(settings, **{target: float(value)}), start=previous)
        if gait.converged:
            previous = gait
        if progress is not None:
            progress(1)
        yield gait
