"""Actuators, objectives and settings of powered walking (docs/theory/powered-walking.md).

Every actuator is optional and acts on both legs alike (each step's stance and swing
leg, whichever leg of the problem that is); bounds are in SI units (N m, N s) or
the problem's own units when its gravity and masses are not SI (the simplest
walking model's g = 1, M = 1).
"""

from __future__ import annotations

import enum
import math
import numbers
from dataclasses import dataclass, field

from gaitopt.model.key_paths import plain_number
from gaitopt.periodic.settings import GaitError


class Actuator(enum.Enum):
    """The actuators, by their command-line names."""

    HIP = "hip"
    """A torque between the legs at the hip, piecewise constant on the shooting grid
    (positive: swings the swing leg forwards, with the reaction on the stance leg)."""
    PUSH_OFF = "push_off"
    """An impulse along the trailing leg (from its ground contact to the hip)
    immediately before heel strike (Kuo 2002), one per step, >= 0."""
    PUSH_OFF_TORQUE = "push_off_torque"
    """A finite push-off: an ankle-like torque from the ground on the stance leg over
    the end of the step's last stance phase (`PoweredSettings.push_off_fraction`), >= 0
    (positive: rotates the stance leg forwards)."""
    HIP_SPRING = "hip_spring"
    """A torsional spring between the legs whose stiffness (N m/rad, >= 0) is optimised:
    Kuo's (2002) tuning of the swing frequency; conservative, so it does no work on
    average and none is counted."""
    STANCE_TORQUE = "stance_torque"
    """A torque on the stance leg over the whole stance, either sign: Kuo's alternative
    to push-off (his hip torque on the stance leg, reacting against an upright torso;
    for the leg's motion the same as a torque from the ground)."""


TORQUES = (Actuator.HIP, Actuator.PUSH_OFF_TORQUE, Actuator.STANCE_TORQUE)
LEG_ACTUATORS = (Actuator.PUSH_OFF, Actuator.PUSH_OFF_TORQUE, Actuator.STANCE_TORQUE)
"""The actuators of one leg (its push-off and its stance torque), which `unpowered_legs`
switches off; the hip torque and spring act between the legs."""


class Symmetry(enum.Enum):
    """A symmetry the stride of two different legs is held to (`PoweredSettings.symmetry`)."""

    STEP_PERIOD = "step_period"
    INTER_LEG_ANGLE = "inter_leg_angle"
    """The inter-leg angle at the two heel strikes."""
"""The actuators that are controls on the shooting intervals."""


class WorkObjective(enum.Enum):
    """What `optimize` minimises."""

    POSITIVE_WORK = "positive_work"
    """The positive work of all actuators per step (J): negative work is free, as it is
    for the collision."""
    TORQUE_SQUARED = "torque_squared"
    """The integral of the squared torques over the period per step (N^2 m^2 s), plus
    the squared push-off impulses per step times the step period's reciprocal (so both
    have the units of torque squared times time)."""
    COST_OF_TRANSPORT = "cost_of_transport"
    """Positive work per weight and distance walked (dimensionless)."""


@dataclass(frozen=True)
class OpenLoopSettings:
    """How the open-loop walk of an optimised gait is started and judged (`powered.walk`;
    units rad, rad/s)."""

    perturbation: float = 1e-4
    """rad/s added to the stance rate and taken from the swing rate of the first state."""
    max_periods: int = 12
    """Periods walked at most."""
    window: int = 3
    """Periods over which the walk must follow the linearised return map."""
    tracking_tol: float = 0.25
    """Allowed mismatch with the linearised map over the window, relative to |d_0|."""
    departure: float = 1e-2
    """A deviation (max norm) this large has left the gait."""
    on_gait_tol: float = 1e-9
    """A walk this close to the gait (max norm) is on it."""

    def __post_init__(self):
        for name in ("max_periods", "window"):
            value = getattr(self, name)
            if isinstance(value, bool) or not (isinstance(value, int) and value >= 1):
                raise GaitError(f"open_loop.{name} must be an integer >= 1, got {value!r}")
        for name in ("perturbation", "tracking_tol", "departure", "on_gait_tol"):
            value = getattr(self, name)
            if isinstance(value, bool) or not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise GaitError(f"open_loop.{name} must be a number > 0, got {value!r}")
        if self.window > self.max_periods:
            raise GaitError(f"open_loop.window ({self.window}) must not exceed max_periods ({self.max_periods}): "
                            "the walk is judged over that many periods")
        if not self.on_gait_tol < self.perturbation < self.departure:
            raise GaitError(f"open_loop: the perturbation ({self.perturbation:g}) must lie between on_gait_tol "
                            f"({self.on_gait_tol:g}, on the gait) and departure ({self.departure:g}, off it)")


@dataclass(frozen=True)
class PoweredSettings:
    """Options of `optimize`.  Times in seconds, lengths in metres, torques in N m,
    impulses in N s (or the problem's units)."""

    actuators: tuple[Actuator, ...] = (Actuator.PUSH_OFF, Actuator.HIP)
    objective: WorkObjective = WorkObjective.POSITIVE_WORK
    speed: float | None = None
    """Mean walking speed over the period (m/s); None: free."""
    step_length: float | None = None
    """Mean step length over the period (m); None: free."""
    step_period: float | None = None
    """Mean step period (s); None: free."""
    period: int | None = None
    """Steps K in the period; default 1 for identical legs, 2 otherwise."""
    unpowered_legs: tuple[str, ...] = ()
    """Legs (by name, e.g. 'prosthetic') whose push-off and stance torques are off: a passive
    prosthesis."""
    symmetry: Symmetry | None = None
    """Hold the stride symmetric in this (equal in every step); None: free."""
    intervals: int = 20
    """Shooting (and control) intervals per stance phase."""
    rk_steps: int = 4
    """8th-order Runge-Kutta steps per interval."""
    max_hip_torque: float = math.inf
    max_stance_torque: float = math.inf
    max_push_off: float = math.inf
    """Largest push-off impulse (N s)."""
    max_push_off_torque: float = math.inf
    push_off_fraction: float = 0.25
    """The push-off torque acts over this last fraction of the last stance phase."""
    swing_clearance: float = 0.0
    """Height (m) the swing foot keeps above the ground at the shooting nodes where it is
    ahead of the stance contact (reached smoothly over 5 cm ahead of the heel-strike gap).
    0: above the ground, the passive model's assumption A1 (a straight leg cannot clear
    the ground with the feet together).  Between the nodes the independent simulation
    checks that the foot does not touch down early."""
    ignore_scuffing: bool = False
    """Let the swing foot pass through the ground before the step's end, as the simplest
    walking model does (Garcia et al. 1998, Kuo 2002): no clearance, and only the end of
    the step is a heel strike in the independent simulation."""
    guess_slope_deg: float = 1.0
    """The start: the passive gait of the same walker on this slope (deg); its phase
    sequence is the optimised gait's."""
    starts: int = 1
    """Starts of the NLP (`optimize`): with more than one and the step length free, the
    extra starts hold the step length at values spread around the start's first."""
    tol: float = 1e-9
    """Ipopt's tolerance; the gait equations hold to the constraint tolerance tol / 100."""
    max_iter: int = 500
    verify_tol: float = 1e-6
    """The independent simulation of the optimised controls must return to the first
    state within this, and give every actuator's work per step to this (relative)."""
    regularisation: float = 1e-6
    """Weight of the squared controls added to the work objectives (their non-smooth
    optimum is otherwise flat in the controls that do no work; relative to the work)."""
    open_loop: OpenLoopSettings | None = OpenLoopSettings()
    """The open-loop walk that judges a verified optimum (`powered.walk`); None: not walked."""
    options: dict = field(default_factory=dict, compare=False, hash=False)
    """Extra Ipopt options (`ipopt.*`), passed as they are."""

    def __post_init__(self):
        # Names as the command line spells them are accepted from Python too, one name or several
        # ("push_off" is one actuator, not eight letters; "push_off,hip" as on the command line).
        actuators = parse_actuators(self.actuators) if isinstance(self.actuators, str) else self.actuators
        object.__setattr__(self, "actuators", tuple(_member(Actuator, a, "actuator") for a in actuators))
        for name in ("speed", "step_length", "step_period", "max_hip_torque", "max_stance_torque", "max_push_off",
                     "max_push_off_torque", "push_off_fraction", "swing_clearance", "guess_slope_deg", "intervals",
                     "starts", "rk_steps", "period"):
            value = plain_number(getattr(self, name))   # a NumPy scalar or 0-d array as its number
            if value is not None and (isinstance(value, bool) or not isinstance(value, numbers.Real)):
                raise GaitError(f"{name} = {value!r}: must be a number")
            object.__setattr__(self, name, value)
        object.__setattr__(self, "objective", _member(WorkObjective, self.objective, "objective"))
        if self.symmetry is not None:
            object.__setattr__(self, "symmetry", _member(Symmetry, self.symmetry, "symmetry"))
        object.__setattr__(self, "unpowered_legs", tuple(self.unpowered_legs))
        if len(set(self.unpowered_legs)) != len(self.unpowered_legs):
            raise GaitError("unpowered_legs: each leg may be named once")
        if self.ignore_scuffing and self.swing_clearance:
            raise GaitError(f"swing_clearance {self.swing_clearance:g} m with ignore_scuffing: the swing foot then "
                            "keeps no clearance (leave one of them out)")
        if len(set(self.actuators)) != len(self.actuators):
            raise GaitError("actuators: each may be named once")
        for name in ("speed", "step_length", "step_period"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                raise GaitError(f"{name} = {value!r}: must be a positive number")
        if self.speed and self.step_length and self.step_period:
            raise GaitError("speed, step_length and step_period: at most two may be set (speed = step "
                            "length / step period)")
        if not (isinstance(self.intervals, int) and 2 <= self.intervals <= 200):
            raise GaitError(f"intervals = {self.intervals!r}: must be an integer in 2..200")
        if not (isinstance(self.starts, int) and 1 <= self.starts <= 8):
            raise GaitError(f"starts = {self.starts!r}: must be an integer in 1..8")
        if not (isinstance(self.rk_steps, int) and 1 <= self.rk_steps <= 20):
            raise GaitError(f"rk_steps = {self.rk_steps!r}: must be an integer in 1..20")
        for name in ("max_hip_torque", "max_stance_torque", "max_push_off", "max_push_off_torque"):
            value = getattr(self, name)
            if not value > 0:
                raise GaitError(f"{name} = {value!r}: must be positive (inf: unbounded)")
        if not 0 < self.push_off_fraction <= 1:
            raise GaitError(f"push_off_fraction = {self.push_off_fraction!r}: must be in (0, 1]")
        if not (math.isfinite(self.swing_clearance) and self.swing_clearance >= 0):
            raise GaitError(f"swing_clearance = {self.swing_clearance!r}: must be a length >= 0 (m)")
        if not 0 < self.guess_slope_deg <= 10:
            raise GaitError(f"guess_slope_deg = {self.guess_slope_deg!r}: must be a downhill slope in (0, 10] deg")
        if self.period is not None and (not isinstance(self.period, int) or self.period < 1):
            raise GaitError(f"period = {self.period!r}: must be an integer >= 1")
        if self.symmetry is not None and self.period == 1:
            raise GaitError("symmetry: a period of 1 step is symmetric already; it needs a stride of 2 or more")
        if self.open_loop is not None and not isinstance(self.open_loop, OpenLoopSettings):
            raise GaitError(f"open_loop = {self.open_loop!r}: an OpenLoopSettings, or None (no open-loop walk)")
        if not (self.tol > 0 and self.verify_tol > 0 and self.regularisation >= 0):
            raise GaitError("tol and verify_tol must be positive, regularisation >= 0")


def _member(kind, value, what: str):
    """`value` as a member of the enum `kind` (a member, or its value); GaitError naming the
    choices otherwise."""
    if isinstance(value, kind):
        return value
    try:
        return kind(value)
    except ValueError:
        choices = ", ".join(m.value for m in kind)
        raise GaitError(f"{what} {value!r}: not one of {choices}") from None


def parse_actuators(text: str) -> tuple[Actuator, ...]:
    """'push_off,hip' -> (Actuator.PUSH_OFF, Actuator.HIP); GaitError naming the choices."""
    if text.strip().lower() == "none":
        return ()
    names = [part.strip() for part in text.split(",")]
    if "" in names:
        raise GaitError(f"actuators {text!r}: an empty name (write them comma-separated, e.g. push_off,hip)")
    choices = ", ".join(a.value for a in Actuator)
    out = []
    for name in names:
        try:
            out.append(Actuator(name))
        except ValueError:
            raise GaitError(f"actuator {name!r}: not one of {choices} (or 'none')") from None
    if not out:
        raise GaitError(f"no actuator named: give some of {choices}, or 'none'")
    return tuple(out)
