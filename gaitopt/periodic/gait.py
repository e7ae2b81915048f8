"""The result of a gait solve (`Gait`): the steps with their descriptors, the
Floquet multipliers, the verification by an independent simulation, and the
judgement of the walk (docs/theory/periodic-gaits.md, docs/theory/floquet.md); its
saved form (`Gait.to_dict`, `Gait.save`; read back by `gaitopt.load_result`)."""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from gaitopt.base.plain import to_plain
from gaitopt.hybrid.events import min_heel_strike_gap
from gaitopt.hybrid.ground_contact import GroundContact, ground_contact, stance_phases
from gaitopt.hybrid.simulation import simulate
from gaitopt.hybrid.steps import (
    STATE_CONVENTION,
    Outcome,
    Step,
    heel_strike_loss,
    step_record,
)
from gaitopt.model.keys import ContactModel
from gaitopt.model.problem import Problem
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.attractor import (
    SHRUNK,
    Attractor,
)
from gaitopt.periodic.settings import OrbitSettings
from gaitopt.periodic.shooting import (
    ShootingSystem,
    SolverReport,
    StepPlan,
    parameter_vector,
    reduced_multipliers,
)

BORDERLINE = 100.0
"""A verification that misses by at most this many times `verify_tol` (the same phases)
is called a miss of the tolerance, not an unphysical solution (`describe`)."""

SAVED_FORMAT = 1
"""The version of the saved form of gaits and branches (`Gait.to_dict`, `Branch.to_dict`);
`load_result` refuses any other."""


class MultiplierStability:
    """The stability a periodic result reads off its `floquet_multipliers` (and its
    `converged` flag): for `Gait` and the powered gaits."""

    @property
    def spectral_radius(self) -> float:
        m = self.floquet_multipliers
        return float(np.max(np.abs(m))) if len(m) else math.nan

    @property
    def stable(self) -> bool:
        """Every multiplier inside the unit circle (of a converged gait)."""
        return bool(self.converged and self.spectral_radius < 1)


REPEAT_TOL = 1e-8
"""rad, rad/s: post-impact states this close are the same point of a gait's cycle
(`Gait.least_period`; a solve converges to about 1e-11)."""


def repeat_period(steps, identical_legs: bool, states=None, tol: float = REPEAT_TOL) -> int:
    """The fewest steps d (dividing len(steps)) after which the steps' post-impact states
    repeat to `tol`, with the same stance leg when the legs differ.  `states`: the vectors
    compared instead (a powered step's heel-strike state with its controls, say)."""
    k = len(steps)
    states = [np.array(step.state_start if states is None else states[j], dtype=float).ravel()
              for j, step in enumerate(steps)]
    legs = [step.stance_leg for step in steps]
    for d in range(1, k):
        if k % d or (not identical_legs and d % 2):
            continue
        if all(states[j].shape == states[(j + d) % k].shape and
               np.max(np.abs(states[j] - states[(j + d) % k]), initial=0.0) < tol and
               (identical_legs or legs[j] == legs[(j + d) % k]) for j in range(k)):
            return d
    return k


@dataclass(frozen=True)
class Gait(MultiplierStability):
    """A periodic gait, or the report of a solve that did not find one.

    `converged` is true only for a gait that solved the shooting equations to
    `residual` < tol and passed the independent simulation check.  Never use
    the other fields of an unconverged result as a gait.
    """

    problem: Problem
    converged: bool
    status: str
    reason: str
    residual: float
    method: str
    iterations: int
    period: int
    steps: tuple[Step, ...] = ()
    floquet_multipliers: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    state0: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    stance0: int = 0
    verification_error: float = math.nan
    integration_error: float = math.nan
    cost_of_transport: float = math.nan
    solve_time: float = math.nan
    monodromy: np.ndarray | None = field(default=None, repr=False)
    """The exact Jacobian of the K-step return map at `state0` (4 x 4)."""
    attractor: Attractor | None = None
    """What the walker does from the default start (None: not judged)."""
    walked: bool | None = None
    """Whether this gait is the attractor: the walk from the default start settles onto
    it (None: not judged, or not known: the walk failed or ended before it could tell)."""
    natural_gait: "Gait | None" = field(default=None, repr=False)
    """When the walker settles into a gait of another period: the gait of the natural
    period (1 step, or a 2-step stride), if it exists; stable or not, it is not walked
    from the default start (a coexisting gait, or the one that period-doubled)."""
    z: np.ndarray | None = field(default=None, repr=False)
    system: ShootingSystem | None = field(default=None, repr=False)
    plan: tuple[StepPlan, ...] | None = field(default=None, repr=False)
    """The phase plan of the shooting unknowns `z` (kept also when `system` is not: a
    branch point loaded as data)."""
    settings: OrbitSettings | None = field(default=None, repr=False)
    """The settings of the solve (grid, tolerances, simulation) that described the gait."""
    saved_sensitivity_norm: float | None = field(default=None, repr=False)
    """`gait_sensitivity_norm` as saved (a gait loaded without its shooting system)."""

    @functools.cached_property
    def gait_sensitivity_norm(self) -> float:
        """The gait sensitivity norm (Hobbelen and Wisse 2007) for one step on a slope
        steeper by 1 deg, from the exact linearisation (`sensitivity.gait_sensitivity`;
        computed when first asked); inf for an unstable gait, NaN without a gait."""
        if self.saved_sensitivity_norm is not None:
            return self.saved_sensitivity_norm
        from gaitopt.periodic.sensitivity import gait_sensitivity

        return gait_sensitivity(self).norm

    @functools.cached_property
    def ground_contact(self) -> GroundContact | None:
        """Whether the gait is a walk of the model: the least normal ground reaction, the
        friction needed and the swing foot's clearance over the period (computed when first
        asked; `ground_contact.walkable`).  None without a gait, for the pivot model, and
        for a gait loaded without its phases' states."""
        if not self.converged or self.problem.model is ContactModel.PIVOTS or \
                any(not step.phase_states for step in self.steps):
            return None
        return ground_contact(self.problem, stance_phases(self.problem, self.steps),
                              (self.settings or OrbitSettings()).simulation)

    @property
    def stride_period(self) -> float:
        """Duration of the whole period (s)."""
        return float(sum(step.step_period for step in self.steps))

    @property
    def least_period(self) -> int:
        """The fewest steps d (dividing `period`) after which the gait's post-impact states
        repeat, with the same stance leg when the legs differ: d < period for a d-step gait
        walked period / d times over (a K-step solution can be one); `period` otherwise."""
        return repeat_period(self.steps, self.problem is not None and self.problem.identical_legs)

    @property
    def step_period(self) -> float:
        """Mean step period over the period (s); per step in `steps`."""
        return self.stride_period / len(self.steps) if self.steps else math.nan

    def to_dict(self, standalone: bool = True) -> dict:
        """The gait as plain data: its saved form (docs/problem-files.md, "Saved results").

        Besides the descriptors: the problem file's table (`problem_definition`), the
        solve's `settings`, the phase `plan` and the shooting unknowns `z` (every
        interval's start state and every phase's duration), enough for
        `gaitopt.load_result` to rebuild and verify it.  Without `standalone` (a branch's
        point) the kind, versions, problem and settings are left to the branch.
        """
        data = {
            "problem": self.problem.name,
            "source": self.problem.source,
            "converged": self.converged,
            "status": self.status,
            "reason": self.reason,
            "residual": self.residual,
            "method": self.method,
            "iterations": self.iterations,
            "period": self.period,
            "steps": [step.as_dict() for step in self.steps],
            "step_period": self.step_period if self.steps else None,
            "stride_period": self.stride_period if self.steps else None,
            "floquet_multipliers": [[float(v.real), float(v.imag)] for v in self.floquet_multipliers],
            "spectral_radius": self.spectral_radius if self.converged else None,
            "stable": self.stable,
            "state0": [float(v) for v in self.state0],
            "stance0": self.problem.legs[self.stance0].name,
            "cost_of_transport": self.cost_of_transport,
            "gait_sensitivity_norm": self.gait_sensitivity_norm if self.converged else None,
            "verification_error": self.verification_error,
            "integration_error": self.integration_error,
            "solve_time_s": self.solve_time,
            "walked": self.walked,
            "attractor": self.attractor.to_dict() if self.attractor is not None else None,
            "natural_gait": self.natural_gait.to_dict(standalone=False) if self.natural_gait is not None else None,
            "monodromy": self.monodromy.tolist() if self.monodromy is not None else None,
            "plan": to_plain(self.plan) if self.plan is not None else None,
            "z": [float(v) for v in self.z] if self.z is not None else None,
        }
        if not standalone:
            return data
        from gaitopt.base.tables import versions

        contact = self.ground_contact
        return {"kind": "gait", "format": SAVED_FORMAT, "versions": versions(), **data,
                "ground_contact": contact.to_dict() if contact is not None else None,
                "problem_definition": problem_definition(self.problem),
                "settings": to_plain(self.settings) if self.settings is not None else None,
                "state_convention": STATE_CONVENTION}

    def to_json(self) -> str:
        """The saved form as JSON text: what `solve --json` prints and `save` writes."""
        from gaitopt.base.tables import json_text

        return json_text(self.to_dict())

    def save(self, path) -> Path:
        """Write the saved form (`to_json`) to `path`, atomically."""
        from gaitopt.base.tables import write_text

        return write_text(path, self.to_json())

    def summary(self) -> dict:
        """The gait in a few numbers: period, convergence, stability, step period."""
        return {"period": self.period, "converged": self.converged, "stable": self.stable,
                "spectral_radius": self.spectral_radius if self.converged else None,
                "step_period": self.step_period if self.converged else None, "walked": self.walked}


def require_gait(value, function: str) -> None:
    """A TypeError unless `value` is a solved `Gait` (an API function given None or a
    problem said "'NoneType' object has no attribute 'converged'")."""
    if not isinstance(value, Gait):
        hint = ": solve it first, gaitopt.solve(problem)" if isinstance(value, Problem) else ""
        raise TypeError(f"{function}: the gait must be a gaitopt Gait, not {type(value).__name__}{hint}")


def problem_definition(problem: Problem) -> dict:
    """What rebuilds `problem` without its file: its name, where it came from, and the
    problem file's table as validated (overrides applied)."""
    return {"name": problem.name, "source": problem.source, "raw": problem.raw}


FINER = {"tol": 1e-14, "scan": 4}
"""A second verification where the first missed on the same phases (by at most BORDERLINE**2
times verify_tol): CVODES' tolerances, and
its scan grid this many times finer (near a grazing heel strike, at 0.5 mm/s of descent,
the first missed by 7.5e-7, at 1e-14 alone by 1.6e-8, with both by 1.5e-9)."""

VERIFY_STEP_TIME = 1.5
"""The verification's simulated steps may last this many times the solved step period."""


VERIFICATION_FAILED = "verification failed"
"""The status of a gait whose shooting equations are solved but which the independent
simulation does not reproduce."""


def describe(problem: Problem, system: ShootingSystem, report: "SolverReport",
             settings: OrbitSettings, solve_time: float) -> Gait:
    """Gait descriptors, multipliers and the verification of a solver's answer."""
    period = len(system.plan)
    stance0 = system.plan[0].stance
    base = dict(problem=problem, status=report.status, residual=report.residual, method=report.method,
                iterations=report.iterations, period=period, stance0=stance0, solve_time=solve_time,
                settings=settings)
    if not report.success:
        return Gait(converged=False, reason=f"the shooting equations did not converge ({report.status}; "
                    f"residual {report.residual:.2e})", **base)
    model = WalkerModel(problem)
    z, p = report.z, parameter_vector(problem)
    x_ends = system.step_end_states(z, p)
    steps = []
    for k, step in enumerate(system.plan):
        starts = [z[system.node_index[k][j][0]:system.node_index[k][j][0] + 4] for j in range(len(step.phases))]
        durations = [z[system.duration_index[k][j]] for j in range(len(step.phases))]
        visited = [phase.phase for phase in step.phases]
        phases = model.phases(step.stance)
        loss, x_after = heel_strike_loss(model, step.stance, x_ends[:, k], phases.segments[visited[-1]])
        steps.append(step_record(model, step.stance, starts[0], x_ends[:, k], durations,
                                 phases.segments[visited[0]], phases.segments[visited[-1]],
                                 [phases.names[i] for i in visited], visited, starts, loss, x_after))
    state0 = z[:4].copy()
    base.update(steps=tuple(steps), state0=state0, z=z, system=system, plan=system.plan)
    # The shooting equations are solved; what fails from here is the gait, not the solver.
    solved = f"the shooting equations are solved ({report.method}, residual {report.residual:.1e}), but "
    base["status"] = VERIFICATION_FAILED
    # A true gait's heel strikes come at its solved step periods (to ~1e-10); a root that
    # is no gait can send the simulation on a long fall, which need not be followed to the end.
    limit = VERIFY_STEP_TIME * max(s.step_period for s in steps)
    # Each step is simulated from its own solved start and must end at the next one's: a
    # K-step simulation from state0 alone would carry an unstable gait's error, growing like
    # rho per step, past verify_tol.  A d-step gait walked K / d times over is checked over
    # its d steps (the orbit is theirs).
    repeat = repeat_period(steps, problem.identical_legs)

    def run_steps(simulation):
        """(the largest miss of a step at its successor, the simulated steps), or the
        failed Gait of a step that is not a walker's or does not complete."""
        error, simulated = 0.0, []
        for k in range(repeat):
            start = np.array(steps[k].state_start, dtype=float)
            try:
                check = simulate(problem, start, 1, stance=system.plan[k].stance, settings=simulation,
                                 step_time_limit=limit)
            except ValueError as failure:   # a root outside the walker's states (e.g. the hip below the ankle)
                return Gait(converged=False, verification_error=math.inf,
                            reason=solved + f"its state at the start of step {k + 1} is not a walker's: {failure}",
                            **base)
            if not check.steps:
                ending = (f"no heel strike within {VERIFY_STEP_TIME:g} times the solved step period, {limit:.3g} s"
                          if check.outcome is Outcome.NO_HEEL_STRIKE and limit < settings.simulation.max_step_time
                          * model.time_scale else check.ending())
                # The gap is the swing foot's distance ahead of the stance contact (the guard's), not
                # the step length, which adds the roll-over arc.
                gap, shortest = min_heel_strike_gap(problem, settings.simulation), min(s.interleg_length for s in steps)
                if shortest < SHRUNK * gap:   # (a continuation towards level ground, say)
                    ending += (f"; at its heel strike the swing foot is {shortest:.4g} m ahead of the stance foot, "
                               f"{'below' if shortest < gap else 'near'} the minimum heel-strike gap of {gap:.4g} m "
                               "(min_heel_strike_gap: a touchdown closer to the stance foot is no heel strike)")
                where = f" of step {k + 1}" if len(steps) > 1 else ""
                return Gait(converged=False, verification_error=math.inf,
                            reason=solved + f"the independent simulation from the solved state{where} did not complete "
                            f"the step ({ending}): the solution is not a gait", **base)
            simulated.append(check.steps[0])
            following = np.array(steps[k + 1].state_start, dtype=float) if k + 1 < repeat else state0
            error = max(error, float(np.max(np.abs(check.final_state - following))))
        return error, simulated

    outcome = run_steps(settings.simulation)
    if isinstance(outcome, Gait):
        return outcome
    error, simulated = outcome
    phases_gait = [s.phases for s in steps[:repeat]]
    if settings.verify_tol < error <= BORDERLINE**2 * settings.verify_tol and \
            [s.phases for s in simulated] == phases_gait:
        # A miss on the same phases can be the verifier's own error (a heel strike near grazing,
        # whose time amplifies it): simulated once more, finer (`FINER`; a gross miss is not).
        simulation = settings.simulation
        finer = run_steps(replace(simulation, rtol=FINER["tol"], atol=FINER["tol"],
                                  scan_interval=simulation.scan_interval / FINER["scan"]))
        if not isinstance(finer, Gait) and finer[0] < error:
            error, simulated = finer
    base["verification_error"] = error
    phases_sim = [s.phases for s in simulated]
    if error > settings.verify_tol:
        why = (f"its phase sequence differs: {phases_sim} against {phases_gait}"
               if phases_sim != phases_gait else "it returns elsewhere")
        if error <= BORDERLINE * settings.verify_tol and phases_sim == phases_gait:
            verdict = (f"beyond the verification tolerance verify_tol {settings.verify_tol:g} (a borderline "
                       "miss: not verified, though not shown unphysical)")
        else:
            verdict = f"more than verify_tol {settings.verify_tol:g}: the solution is not a physical gait"
        shown = f"{error:.6e}" if error < 1.01 * settings.verify_tol else f"{error:.2e}"   # not "1.00e-08 beyond 1e-08"
        over = f"over its {repeat} steps, each from its solved start" if repeat > 1 else "after its step"
        return Gait(converged=False, reason=solved + f"the independent simulation from the solved state misses "
                    f"it by {shown} {over} ({why}), {verdict}", **base)
    # Multipliers: exact Jacobian, with the flow direction at the start removed.
    f0 = model.functions(stance0)
    first = system.plan[0].phases[0]
    seg0 = model.phases(stance0).segments[first.phase]
    flow = np.array(f0.ode[first.kind](state0, model.body(stance0), seg0), dtype=float).ravel()
    try:
        monodromy = system.monodromy(z, p, report.jacobian)
        multipliers = reduced_multipliers(monodromy, flow)
    except np.linalg.LinAlgError:
        base["status"] = "singular Jacobian at the solution"
        return Gait(converged=False, reason="the shooting Jacobian is singular at the solution (a "
                    "multiplier at +1, e.g. a fold, or a degenerate root)", **base)
    base.update(floquet_multipliers=multipliers, monodromy=monodromy, status=report.status,
                cost_of_transport=cost_of_transport(problem, steps),
                integration_error=integration_error(problem, system, z))
    return Gait(converged=True, reason="", **base)


def cost_of_transport(problem: Problem, steps) -> float:
    """Mechanical energy lost over the steps (heel strikes, and pivot transitions in the
    pivot model; less what the stance phases gain in the a4_limit model, which is not
    conservative) per unit weight and distance travelled along the slope."""
    dissipated = sum(s.energy - s.energy_end + s.heel_strike_loss for s in steps)
    distance = sum(s.step_length for s in steps)
    return dissipated / (problem.total_mass * problem.gravity * distance)


def integration_error(problem: Problem, system: ShootingSystem, z) -> float:
    """Error estimate of the shooting intervals' Runge-Kutta maps (step doubling).

    For an 8th-order method |Phi_m - Phi_2m| (256 / 255) estimates the error of
    Phi_m; the largest over all intervals of the solved gait is returned.
    """
    return system.integration_error_value(z, parameter_vector(problem))
