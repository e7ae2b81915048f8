"""The result of `optimize`: an optimised powered gait, its controls, works and stability,
as an object with named fields and as saved data (docs/problem-files.md)."""

from __future__ import annotations

import dataclasses
import enum
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gaitopt.base.files import write_text
from gaitopt.continuation.saved import SavedResultError, saved_problem
from gaitopt.hybrid.ground_contact import friction_place
from gaitopt.model.problem import Problem
from gaitopt.model.shapes import SegmentKind
from gaitopt.periodic.gait import MultiplierStability, problem_definition, repeat_period
from gaitopt.periodic.shooting import PhasePlan, StepPlan
from gaitopt.powered.actuators import (
    Actuator,
    OpenLoopSettings,
    PoweredSettings,
    Symmetry,
    WorkObjective,
)
from gaitopt.powered.walk import OpenLoopWalk


class Verdict(enum.Enum):
    """How an optimisation ended (`PoweredGait.verdict`)."""

    VERIFIED = "verified"
    NLP_FAILED = "nlp_failed"
    """Ipopt did not solve the NLP (its status in `status`)."""
    SIMULATION_FAILED = "simulation_failed"
    """The independent simulation of the controls could not follow them (an early heel
    strike, no phase end)."""
    NOT_REPRODUCED = "not_reproduced"
    """It followed them but did not come back to the first state, or gave other works."""
    WORK_UNRESOLVED = "work_unresolved"
    """A power changes sign within a substep: the NLP's positive work is not the true one."""
    STRIKE_RISES = "strike_rises"
    """The simulation found no heel strike: the swing foot rises onto the slope at a step's
    end, out of its dip through it (the model's heel strike is the foot coming down)."""
    LIFTS_OFF = "lifts_off"
    """The ground's normal force on the stance foot reaches zero between the NLP's substeps
    (where the NLP keeps it above 1 % of the weight): the torques would pull the foot up."""
    IMPACT_PULLS = "impact_pulls"
    """A heel strike would need the ground to pull the leading foot down (the normal
    component of its impulse is not positive): the push-off launches the walker."""


KIND = "powered_gait"
FORMAT = 1


@dataclass(frozen=True)
class PoweredStep:
    """One step of a powered gait."""

    stance_leg: str
    step_period: float       # s
    step_length: float       # m
    inter_leg_angle: float   # rad, at heel strike
    push_off_impulse: float  # N s (0 without push-off)
    push_off_work: float     # J
    collision_loss: float    # J, kinetic energy the collision takes after the push
    heel_strike_state: list  # the state before the push-off and the collision (rad, rad/s)
    work: dict               # actuator name -> net work in this step (J)
    positive_work: dict      # actuator name -> positive work in this step (J): the simulated power's
    controls: dict           # torque actuator name -> the interval torques (N m)
    interval_durations: list  # s, per stance phase
    positive_work_nlp: dict = field(default_factory=dict)
    """The NLP's count of `positive_work`, interval by interval (the simulation's differs where a
    power changes sign within a substep; a gait whose totals differ by 1 % is not verified)."""


@dataclass(frozen=True)
class PoweredGait(MultiplierStability):
    """An optimised powered gait, or the report of an optimisation that found none.

    `stable` (from `MultiplierStability`) is the open-loop schedule's stability.
    `converged` is true only when Ipopt solved the NLP and the independent simulation
    of the controls (`verify.replay`) returned to the first state and gave every
    actuator's work.  `positive_work_per_step` is the simulation's (from the power);
    the NLP's interval-wise value is `positive_work_per_step_nlp`.
    """

    problem: Problem
    settings: PoweredSettings
    converged: bool
    verdict: Verdict
    status: str
    reason: str
    iterations: int
    objective: float
    period: int
    steps: tuple[PoweredStep, ...] = ()
    state0: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))
    floquet_multipliers: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    work_per_step: dict = field(default_factory=dict)
    positive_work_per_step: float = math.nan
    positive_work_per_step_nlp: float = math.nan
    cost_of_transport: float = math.nan
    verification_error: float = math.nan
    friction_needed: float = math.nan
    """The least coefficient of static friction that holds the feet, in stance and at the
    heel strikes' impulses, from the verifying simulation (`verify.Replay.friction_needed`;
    the NLP keeps it within the problem's friction_coefficient when it has one,
    `nlp.friction_cone`)."""
    impact_friction_needed: float = math.nan
    """Its part at the heel strikes: the largest |P_t / P_n| of the ground's impulses on the
    leading foot and, with a push-off, on the trailing foot (`verify.Replay`)."""
    solve_time: float = math.nan
    hip_stiffness: float | None = None
    """The optimised hip spring's stiffness (N m/rad; None without `hip_spring`)."""
    active_limits: tuple[str, ...] = ()
    """The limits the optimum sits on, in words (the least heel-strike gap, a bound)."""
    open_loop_walk: OpenLoopWalk | None = None
    """The open-loop schedule walked from a perturbed start and judged (`powered.walk`):
    the attractor judgement of a powered gait; None when not walked."""
    w: np.ndarray | None = field(default=None, repr=False)
    plan: tuple | None = field(default=None, repr=False)

    @property
    def actuators(self) -> tuple[Actuator, ...]:
        return self.settings.actuators

    @property
    def slips(self) -> bool:
        """The feet need more friction than the problem's `friction_coefficient`
        (False without one): no walk of the model, as for a passive gait."""
        mu = self.problem.friction_coefficient
        return mu is not None and self.friction_needed > mu

    @property
    def friction_place(self) -> str:
        """Where the feet need `friction_needed`: "at heel strike" or "in stance" (the words
        of the passive gait's `GroundContact`)."""
        return friction_place(self.friction_needed, self.impact_friction_needed)

    @property
    def step_period(self) -> float:
        return float(np.mean([s.step_period for s in self.steps])) if self.steps else math.nan

    @property
    def step_length(self) -> float:
        return float(np.mean([s.step_length for s in self.steps])) if self.steps else math.nan

    @property
    def speed(self) -> float:
        return self.step_length / self.step_period if self.steps else math.nan

    @property
    def mean_power(self) -> dict:
        """Each actuator's mean power over the gait (W): its net work per step over the mean
        step period (the interval-wise torques are in each step's `controls`)."""
        return {name: work / self.step_period for name, work in self.work_per_step.items()} if self.steps else {}

    @property
    def least_period(self) -> int:
        """The fewest steps d (dividing `period`) after which the steps repeat (their states
        before heel strike, push-off impulses and torques, to `REPEAT_TOL`): d < period for
        a d-step gait walked period / d times over, `period` otherwise."""
        return repeat_period(self.steps, self.problem.identical_legs, [_repeating(step) for step in self.steps],
                             REPEAT_TOL)

    @property
    def collision_loss_per_step(self) -> float:
        return float(np.mean([s.collision_loss for s in self.steps])) if self.steps else math.nan

    def to_dict(self) -> dict:
        """The plain data of `gaitopt optimize --json` and of `save`."""
        s = self.settings
        return {
            "kind": KIND, "format": FORMAT,
            "converged": self.converged, "verdict": self.verdict.value, "status": self.status,
            "reason": self.reason,
            "iterations": self.iterations, "objective": s.objective.value, "objective_value": _num(self.objective),
            "actuators": [a.value for a in s.actuators], "period": self.period,
            "least_period": self.least_period if self.steps else None,
            "targets": {"speed": s.speed, "step_length": s.step_length, "step_period": s.step_period},
            "settings": {"intervals": s.intervals, "rk_steps": s.rk_steps, "max_hip_torque": _num(s.max_hip_torque),
                         "max_stance_torque": _num(s.max_stance_torque), "max_push_off": _num(s.max_push_off),
                         "max_push_off_torque": _num(s.max_push_off_torque),
                         "push_off_fraction": s.push_off_fraction, "guess_slope_deg": s.guess_slope_deg,
                         "swing_clearance": s.swing_clearance, "ignore_scuffing": s.ignore_scuffing,
                         "unpowered_legs": list(s.unpowered_legs),
                         "symmetry": None if s.symmetry is None else s.symmetry.value, "starts": s.starts,
                         "regularisation": s.regularisation,
                         "open_loop": None if s.open_loop is None else dataclasses.asdict(s.open_loop)},
            "speed": _num(self.speed), "step_period": _num(self.step_period), "step_length": _num(self.step_length),
            "positive_work_per_step": _num(self.positive_work_per_step),
            "positive_work_per_step_nlp": _num(self.positive_work_per_step_nlp),
            "work_per_step": {k: _num(v) for k, v in self.work_per_step.items()},
            "mean_power": {k: _num(v) for k, v in self.mean_power.items()},
            "collision_loss_per_step": _num(self.collision_loss_per_step),
            "cost_of_transport": _num(self.cost_of_transport),
            "floquet_multipliers": [[_num(m.real), _num(m.imag)] for m in self.floquet_multipliers],
            "spectral_radius": _num(self.spectral_radius), "stable": self.stable,
            "verification_error": _num(self.verification_error), "friction_needed": _num(self.friction_needed),
            "impact_friction_needed": _num(self.impact_friction_needed),
            "friction_coefficient": self.problem.friction_coefficient, "slips": self.slips,
            "solve_time": _num(self.solve_time),
            "hip_stiffness": self.hip_stiffness, "active_limits": list(self.active_limits),
            "open_loop_walk": None if self.open_loop_walk is None else self.open_loop_walk.to_dict(),
            # A failed solve's state may be NaN: null in JSON, NaN again when read.
            "state0": [_num(v) for v in self.state0],
            "steps": [{**{k: (_num(v) if isinstance(v, float) else v) for k, v in vars(step).items()}}
                      for step in self.steps],
            "w": None if self.w is None else [_num(v) for v in self.w],
            "plan": None if self.plan is None else [
                {"stance": step.stance, "phases": [[ph.phase, ph.kind.value, ph.intervals, ph.rk_steps]
                                                   for ph in step.phases]} for step in self.plan],
            "problem_definition": problem_definition(self.problem),
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=1, allow_nan=False)

    def save(self, path) -> Path:
        """Write `to_json` to `path` (checked like every output)."""
        return write_text(path, self.to_json() + "\n")


REPEAT_TOL = 1e-7
"""rad, rad/s, N s, N m: powered steps this close are the same step of the gait's cycle
(`PoweredGait.least_period`; Ipopt's tolerance is 1e-9 on the NLP's scaled unknowns)."""


def _repeating(step: PoweredStep) -> np.ndarray:
    """What must repeat for two powered steps to be the same: the state before heel strike,
    the push-off impulse and the torques."""
    torques = [np.ravel(step.controls[name]) for name in sorted(step.controls)]
    return np.concatenate([np.ravel(step.heel_strike_state), [step.push_off_impulse], *torques])


def _num(value):
    """A float for JSON: None for NaN, a string for infinities."""
    if value is None:
        return None
    value = float(value)
    if math.isnan(value):
        return None
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return value


def _float(value) -> float:
    if value is None:
        return math.nan
    return float(value)


def powered_from_dict(data, source: str = "<data>") -> PoweredGait:
    """The `PoweredGait` of the dict of `PoweredGait.to_dict`, as saved (not verified:
    `powered.saved.load_powered` verifies); SavedResultError for data that is not one."""
    if not isinstance(data, dict) or data.get("kind") != KIND:
        raise SavedResultError(f"{source}: not a saved powered gait (no \"kind\": \"{KIND}\"; "
                                "`gaitopt optimize --json` writes one)")
    if data.get("format") != FORMAT:
        raise SavedResultError(f"{source}: a saved powered gait of format {data.get('format')!r}; this "
                                f"gaitopt reads format {FORMAT}")
    if not isinstance(data.get("converged"), bool):
        raise SavedResultError(f"{source}: a damaged saved powered gait (\"converged\" must be true or false)")
    try:
        problem = saved_problem(data, source)
        t, st = data["targets"], data["settings"]
        settings = PoweredSettings(
            actuators=tuple(Actuator(a) for a in data["actuators"]), objective=WorkObjective(data["objective"]),
            speed=t["speed"], step_length=t["step_length"], step_period=t["step_period"], period=data["period"],
            intervals=st["intervals"], rk_steps=st["rk_steps"],
            max_hip_torque=_float(st["max_hip_torque"]), max_stance_torque=_float(st["max_stance_torque"]),
            max_push_off=_float(st["max_push_off"]), max_push_off_torque=_float(st["max_push_off_torque"]),
            push_off_fraction=st["push_off_fraction"], guess_slope_deg=st["guess_slope_deg"],
            swing_clearance=st["swing_clearance"], ignore_scuffing=st["ignore_scuffing"],
            unpowered_legs=tuple(st["unpowered_legs"]), starts=st["starts"],
            symmetry=None if st["symmetry"] is None else Symmetry(st["symmetry"]),
            regularisation=st["regularisation"],
            open_loop=None if st.get("open_loop", {}) is None else OpenLoopSettings(**st.get("open_loop", {})))
        walk = data.get("open_loop_walk")
        steps = tuple(PoweredStep(**{k: (_float(v) if k in _FLOATS else v) for k, v in step.items()})
                      for step in data["steps"])
        gait = PoweredGait(
            problem=problem, settings=settings, converged=data["converged"], verdict=Verdict(data["verdict"]),
            status=data["status"],
            reason=data["reason"], iterations=data["iterations"], objective=_float(data["objective_value"]),
            period=data["period"], steps=steps, state0=np.array(data["state0"], dtype=float),
            floquet_multipliers=np.array([complex(_float(re), _float(im)) for re, im in data["floquet_multipliers"]]),
            work_per_step={k: _float(v) for k, v in data["work_per_step"].items()},
            positive_work_per_step=_float(data["positive_work_per_step"]),
            positive_work_per_step_nlp=_float(data["positive_work_per_step_nlp"]),
            cost_of_transport=_float(data["cost_of_transport"]),
            verification_error=_float(data["verification_error"]), solve_time=_float(data["solve_time"]),
            friction_needed=_float(data.get("friction_needed")),   # a file written before it came: NaN
            impact_friction_needed=_float(data.get("impact_friction_needed")),
            hip_stiffness=data["hip_stiffness"], active_limits=tuple(data["active_limits"]),
            open_loop_walk=None if walk is None else OpenLoopWalk.from_dict(walk),
            w=None if data["w"] is None else np.array(data["w"], dtype=float),
            plan=None if data.get("plan") is None else tuple(
                StepPlan(step["stance"], tuple(PhasePlan(ph[0], SegmentKind(ph[1]), ph[2], ph[3])
                                               for ph in step["phases"])) for step in data["plan"]))
    except SavedResultError:
        raise
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as error:
        raise SavedResultError(f"{source}: a damaged saved powered gait ({type(error).__name__}: {error})") from None
    return gait


_FLOATS = ("step_period", "step_length", "inter_leg_angle", "push_off_impulse", "push_off_work", "collision_loss")
