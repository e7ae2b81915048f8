"""Saved powered gaits read back and verified (docs/problem-files.md, "Saved results").

A file is not trusted.  Its problem, settings, phase plan and unknowns w are read
(`result.powered_from_dict`); the gait is then described again from them as
`optimize` describes an optimum (steps, works, multipliers, the independent
simulation of the schedule, the open-loop walk), and every number the file saved must
be the one found again, to `REL_TOL` (relative) or `ABS_TOL` (a number the file does
not have is filled in).  So a loaded gait is what its controls do, and a file whose
numbers were changed is refused, naming the first that differs; the controls must keep the saved bounds and swing clearance.  The
optimisation's own record (Ipopt's status, its iteration count, the objective and its
value, the solve time, and settings that say how it was found: the start, tolerances,
regularisation) is kept as saved: loading does not optimise again, so it cannot check
that the gait is optimal.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from gaitopt.continuation.saved import SavedResultError, register_kind
from gaitopt.hybrid.events import min_heel_strike_gap
from gaitopt.periodic.settings import OrbitSettings
from gaitopt.periodic.shooting import parameter_vector
from gaitopt.powered.actuators import Actuator
from gaitopt.powered.nlp import required_height
from gaitopt.powered.optimize import describe, judge_open_loop, nodes_ahead
from gaitopt.powered.result import KIND, PoweredGait, powered_from_dict
from gaitopt.powered.system import system_of
from gaitopt.powered.verify import schedule_refusal

REL_TOL = 1e-6
ABS_TOL = 1e-9
RECORD = ("status", "iterations", "objective_value", "solve_time", "reason")
"""Keys of the optimisation's record, kept as saved (not found again by a description)."""


def load_powered(path, verify: bool = True) -> PoweredGait:
    """A saved powered gait, verified (module docstring); SavedResultError for a file that
    is not one or whose numbers are not what its controls do.  The report of an
    optimisation that found no gait is read as saved; `verify=False` reads any file as
    saved.  `gaitopt.load_result` reads the same files and refuses such reports."""
    source = str(path)
    try:
        data = json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise SavedResultError(f"{source}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise SavedResultError(f"{source}: not a saved powered gait ({error})") from None
    gait = powered_from_dict(data, source)
    if not verify or data.get("converged") is False:
        return gait
    return rebuilt(gait, data, source)


def load_saved(data, source: str) -> PoweredGait:
    """The loader `load_result` calls for a saved powered gait: verified, and not the
    report of an optimisation that found none."""
    gait = powered_from_dict(data, source)
    if data.get("converged") is not True:
        raise SavedResultError(f"{source}: the report of an optimisation that found no gait "
                               f"({gait.reason or 'no reason saved'}), not a gait to load (gaitopt.load_powered "
                               "reads it as data)")
    return rebuilt(gait, data, source)


def rebuilt(saved: PoweredGait, data: dict, source: str) -> PoweredGait:
    """The gait described again from the saved problem, settings, plan and unknowns, after
    checking that every saved number is the one found again."""
    problem, settings, plan, w = saved.problem, saved.settings, saved.plan, saved.w
    if w is None or not plan:
        raise SavedResultError(f"{source}: a saved powered gait without its unknowns (w) or phase plan")
    if len(plan) != saved.period:
        raise SavedResultError(f"{source}: a period of {saved.period} steps with a plan of {len(plan)}")
    phases = {(phase.intervals, phase.rk_steps) for step in plan for phase in step.phases}
    if phases != {(settings.intervals, settings.rk_steps)}:
        raise SavedResultError(f"{source}: the plan's intervals and Runge-Kutta steps are not the settings' "
                               f"({settings.intervals} and {settings.rk_steps})")
    system = system_of(saved)
    refusal = schedule_refusal(system, problem, w) or bound_refusal(system, settings, w)
    if refusal:
        raise SavedResultError(f"{source}: not a schedule of the saved gait's walker: {refusal}")
    p = parameter_vector(problem)
    min_gap = min_heel_strike_gap(problem, OrbitSettings().simulation)
    base = dict(problem=problem, settings=settings, status=saved.status, iterations=saved.iterations,
                objective=saved.objective, period=len(plan), w=w, plan=plan)
    try:
        gait = describe(system, w, p, min_gap, time.perf_counter(), base)
        if not gait.converged:
            raise SavedResultError(f"{source}: the saved powered gait is not what its controls do: {gait.reason}")
        low = clearance_refusal(system, problem, settings, w, p, min_gap)
        if low:
            raise SavedResultError(f"{source}: {low}")
        walk = None if settings.open_loop is None else judge_open_loop(gait, settings.open_loop)
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as error:
        if isinstance(error, SavedResultError):
            raise
        raise SavedResultError(f"{source}: the saved controls cannot be simulated ({error})") from None
    gait = dataclasses.replace(gait, open_loop_walk=walk, solve_time=saved.solve_time)
    missed = target_refusal(gait)
    if missed:
        raise SavedResultError(f"{source}: {missed}")
    where = first_difference(data, gait.to_dict())
    if where:
        raise SavedResultError(f"{source}: the saved {where} is not what the gait's controls give (found again "
                               f"to {REL_TOL:g} relative)")
    return gait


def target_refusal(gait: PoweredGait) -> str:
    """Which saved target (speed, step length, step period) the gait does not walk at ("" if
    none): the targets are the NLP's constraints, met to far better than REL_TOL."""
    for name, unit in (("speed", "m/s"), ("step_length", "m"), ("step_period", "s")):
        target, walked = getattr(gait.settings, name), getattr(gait, name)
        if target is not None and not abs(walked - target) <= ABS_TOL + REL_TOL * abs(target):
            return f"the saved targets.{name} {target:g} {unit} is not the gait's {name}, {walked:.6g} {unit}"
    return ""


def bound_refusal(system, settings, w) -> str:
    """Which of the settings' bounds the unknowns break ("" if none)."""
    bounds = {Actuator.HIP: settings.max_hip_torque, Actuator.STANCE_TORQUE: settings.max_stance_torque,
              Actuator.PUSH_OFF_TORQUE: settings.max_push_off_torque}
    for m, actuator in enumerate(system.torques):
        torques = np.array([w[cols.controls[m]] for *_, cols in system.interval_columns()])
        if np.any(np.abs(torques) > bounds[actuator] * (1 + REL_TOL)):
            return f"the {actuator.value} torque exceeds its bound ({bounds[actuator]:g} N m)"
    impulses = np.array([w[c] for c in system.impulse_columns if c is not None])
    if len(impulses) and np.any(impulses > settings.max_push_off * (1 + REL_TOL)):
        return f"a push-off exceeds its bound ({settings.max_push_off:g} N s)"
    return ""


def clearance_refusal(system, problem, settings, w, p, min_gap: float) -> str:
    """Whether the swing foot is lower than the saved `swing_clearance` asks where it is
    ahead ("" if not, or if scuffing was ignored)."""
    if settings.ignore_scuffing:
        return ""
    clear = system.values("node_clearances", w, p)
    ahead = list(nodes_ahead(system, w, p, min_gap))
    shorter = min(leg.length for leg in problem.legs)
    need = required_height(clear[1, ahead], settings.swing_clearance, shorter, min_gap)
    if np.any(clear[0, ahead] < need - REL_TOL * shorter):
        return (f"the swing foot comes within {float(np.min(clear[0, ahead])):.3g} m of the ground ahead of the stance "
                f"foot, lower than the saved swing_clearance ({settings.swing_clearance:g} m) asks")
    return ""


def first_difference(saved, found, where: str = "") -> str:
    """The path of the first value of `saved` that `found` does not have ("" if none):
    numbers to REL_TOL or ABS_TOL, everything else equal (a bool is not a number)."""
    if isinstance(found, dict):
        if not isinstance(saved, dict):
            return where or "file"
        for key, value in found.items():
            if key in RECORD and not where:
                continue
            path = f"{where}.{key}" if where else key
            if key not in saved:     # not saved (an older file): the value found stands
                continue
            difference = first_difference(saved[key], value, path)
            if difference:
                return difference
        return ""
    if isinstance(found, list):
        if not isinstance(saved, list) or len(saved) != len(found):
            return where
        return next((d for i, (a, b) in enumerate(zip(saved, found)) if (d := first_difference(a, b, f"{where}[{i}]"))),
                    "")
    if isinstance(found, (int, float)) and not isinstance(found, bool):
        if isinstance(saved, bool) or not isinstance(saved, (int, float)):
            return where
        if math.isnan(found) or math.isnan(saved):
            return "" if math.isnan(found) and math.isnan(saved) else where
        return "" if abs(saved - found) <= ABS_TOL + REL_TOL * abs(found) else where
    return "" if saved == found and type(saved) is type(found) else where


register_kind(KIND, load_saved)
