"""One batch of sweep points, run on a worker: each point solved, symmetrized,
continued or its basin computed, as one row of plain values; a failure is a row
with its reason, never an exception (docs/theory/sweeps.md)."""

from __future__ import annotations

import copy
import json
import math
import sys
import time

import numpy as np

from gaitopt.base.tables import versions
from gaitopt.batch.sweep_files import Point, Task
from gaitopt.model.problem import Problem, from_dict


def _solve_row(problem: Problem, options: dict) -> dict:
    from gaitopt.periodic.attractor import AttractorSettings
    from gaitopt.periodic.orbit import solve
    from gaitopt.periodic.settings import OrbitSettings

    settings = OrbitSettings(period=options.get("period"),
                             attractor=AttractorSettings(max_steps=options.get("max_steps", 1000)))
    gait = solve(problem, settings)
    row = {"status": "converged" if gait.converged else "failed", "reason": gait.reason,
           "residual": float(gait.residual)}
    if gait.converged:
        row.update(_gait_columns(gait))
    return row


def no_walk(gait) -> dict:
    """The row's status and reason for a gait whose stance foot would lift off or slip (as
    `gaitopt solve` exits 1 for it: no walk of the model), else {}."""
    contact = gait.ground_contact
    if contact is None or contact.walkable:
        return {}
    return {"status": "failed", "reason": "the gait is no walk of the model: " + "; ".join(contact.violations())}


def _contact_columns(gait) -> dict:
    """Whether the stance foot holds (`Gait.ground_contact`; None for the pivot model)."""
    contact = gait.ground_contact
    if contact is None:
        return {"walkable": None, "least_normal_reaction": math.nan, "friction_needed": math.nan}
    return {"walkable": bool(contact.walkable), "least_normal_reaction": float(contact.least_normal_reaction),
            "friction_needed": float(contact.friction_needed)}


def _gait_columns(gait) -> dict:
    """The gait's descriptors, multipliers, attractor judgement and ground contact; a gait
    that is no walk of the model makes its row failed (`no_walk`)."""
    row = {"stable": bool(gait.stable), "spectral_radius": float(gait.spectral_radius),
           "step_period": float(gait.step_period), "period": int(gait.period),
           "multipliers_re": json.dumps([float(v.real) for v in gait.floquet_multipliers]),
           "multipliers_im": json.dumps([float(v.imag) for v in gait.floquet_multipliers]),
           "interleg_angle": float(np.mean([s.interleg_angle for s in gait.steps])),
           "velocity": float(np.mean([s.velocity for s in gait.steps])),
           "cost_of_transport": float(gait.cost_of_transport),
           "gait_sensitivity_norm": float(gait.gait_sensitivity_norm),
           # What the walker does from its default start, and whether this gait is it.
           "walked": gait.walked,
           "attractor": gait.attractor.kind.value if gait.attractor else None,
           "attractor_period": gait.attractor.period if gait.attractor else None,
           **_contact_columns(gait), **no_walk(gait)}
    if len(gait.steps) % 2 == 0 and len({s.stance_leg for s in gait.steps}) == 2:
        from gaitopt.amputee.asymmetry import asymmetry

        a = asymmetry(gait)
        row.update(interleg_difference=float(a.interleg_difference), period_difference=float(a.period_difference))
    elif gait.problem.identical_legs and gait.period == 1:   # each leg's step is the other's: no asymmetry
        row.update(interleg_difference=0.0, period_difference=0.0)
    return row


def _symmetrize_row(problem: Problem, options: dict) -> dict:
    from gaitopt.amputee.asymmetry import SymmetryTarget
    from gaitopt.amputee.symmetrize import SymmetrySettings, symmetrize
    from gaitopt.periodic.attractor import AttractorSettings

    vary = tuple(options.get("vary", ("legs.prosthetic.foot.gain",)))
    settings = SymmetrySettings(attractor=AttractorSettings(max_steps=options.get("max_steps", 1000)))
    result = symmetrize(problem, SymmetryTarget(options.get("target", "interleg")), vary, settings)
    row = {"status": "converged" if result.converged else "failed", "reason": result.reason,
           "residual": float(abs(result.constraint)) if result.constraint is not None else math.nan}
    for key, value in result.parameters.items():
        row[f"optimal.{key}"] = float(value)
    if result.gait is not None and result.gait.converged:
        row.update(_gait_columns(result.gait))
    return row


def _continue_row(problem: Problem, options: dict) -> dict:
    from gaitopt.continuation.branch import ContinuationSettings
    from gaitopt.continuation.gaits import continue_gait
    from gaitopt.periodic.settings import OrbitSettings

    branch = continue_gait(problem, options["parameter"], float(options["start"]), float(options["stop"]),
                           ContinuationSettings(switch_branches=False), OrbitSettings(period=options.get("period")))
    values = [p.parameter for p in branch.points]
    failed = branch.end is None or branch.end.failed
    return {"status": "failed" if failed else "converged", "reason": branch.end_reason if failed else "",
            "branch_end": branch.end_reason or "interrupted", "residual": math.nan, "branch_points": len(values),
            "branch_from": float(values[0]), "branch_to": float(values[-1]),
            "special": json.dumps([{"kind": s.kind.value, "parameter": s.parameter} for s in branch.special])}


def _basin_row(problem: Problem, options: dict) -> dict:
    """The gait and its basin area (the fraction of the slice that converges to it)."""
    from gaitopt.periodic.basins import BasinSettings, basin
    from gaitopt.periodic.orbit import solve

    gait = solve(problem)
    row = {"status": "converged" if gait.converged else "failed", "reason": gait.reason,
           "residual": float(gait.residual)}
    if gait.converged and no_walk(gait):   # no basin of a motion the model does not have
        row.update(_gait_columns(gait))
    elif gait.converged:
        settings = BasinSettings(grid=options.get("grid", 21), steps=options.get("steps", 30),
                                 plane=tuple(options.get("plane", ("stance_angle", "stance_rate"))),
                                 span=tuple(options.get("span", (0.1, 0.5))))
        result = basin(gait, settings)
        row.update(_gait_columns(gait), basin_area=result.area, basin_counts=json.dumps(result.counts()))
    return row


RUNNERS = {Task.SOLVE: _solve_row, Task.SYMMETRIZE: _symmetrize_row, Task.CONTINUE: _continue_row,
           Task.BASIN: _basin_row}


def run_point(point: Point, task: Task, options: dict) -> dict:
    """One point's row: its key and values, the task's result, or the reason it failed."""
    start = time.perf_counter()
    row = {"key": point.key, "point": point.index, **{f"param.{k}": v for k, v in point.values.items()}}
    try:
        problem = from_dict(copy.deepcopy(point.raw), source=f"point {point.key}")
        row.update(RUNNERS[task](problem, options))
    except Exception as error:  # a failed point is a row with its reason, never a gap
        row.update(status="error", reason=f"{type(error).__name__}: {error}", residual=math.nan)
    row["seconds"] = time.perf_counter() - start
    row["peak_memory_mb"] = peak_memory_mb()
    row.update({f"{name}_version": value for name, value in versions().items()})
    return row


def peak_memory_mb() -> float:
    """The peak resident memory of this process so far (MB; a Dask worker's, in a sweep);
    NaN where the platform does not say (no `resource` module)."""
    try:
        import resource
    except ImportError:
        return math.nan
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 1e6 if sys.platform == "darwin" else peak / 1024   # bytes on macOS, kB on Linux


def run_batch(points: list[Point], task: Task, options: dict) -> list[dict]:
    """The rows of a batch of points (the unit of work a Dask worker runs)."""
    return [run_point(point, task, options) for point in points]
