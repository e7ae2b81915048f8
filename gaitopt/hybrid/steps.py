"""Steps and simulations as results: the simulation settings, how a run ended
(`Outcome`), each step's descriptors (`Step`), the recorded trajectory, and the
heel-strike record of a step (docs/theory/walker.md, docs/theory/impact.md)."""

from __future__ import annotations

import enum
import math
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from gaitopt.hybrid.events import LEG_FLAT
from gaitopt.model.problem import Problem
from gaitopt.model.walker import (
    WalkerModel,
)

STATE_CONVENTION = ("post-impact state (theta_stance, theta_swing, omega_stance, omega_swing): "
                    "leg angles in rad from the slope normal, positive in the walking direction; "
                    "rates in rad/s")
"""What a state (`state0`, a step's `state_start`, ...) holds, in words; saved and
printed with every gait and simulation."""


@dataclass(frozen=True)
class SimulationSettings:
    """Accuracy and limits of the hybrid simulation.

    Times are in units of the walker's pendulum time sqrt(L / g).
    """

    rtol: float = 1e-12
    """Relative tolerance of CVODES."""
    atol: float = 1e-12
    """Absolute tolerance of CVODES (angles in rad, rates in rad/s)."""
    scan_interval: float = 1 / 64
    """Spacing of the event-scan grid, in pendulum times."""
    scan_points: int = 32
    """Grid points per integrator call while scanning."""
    max_step_time: float = 20.0
    """A step with no heel strike after this long is a fall, in pendulum times."""
    min_heel_strike_gap: float = 0.02
    """How far (in leg lengths) the swing foot must be ahead of the stance contact
    point for a guard zero to count as heel strike (assumption A1)."""
    event_time_tol: float = 1e-14
    """Newton iteration on an event time stops when the update is below this (s)."""

    def __post_init__(self):
        for name in ("rtol", "atol", "scan_interval", "max_step_time", "event_time_tol"):
            value = getattr(self, name)
            if not value > 0:
                raise ValueError(f"SimulationSettings.{name} = {value!r}: must be > 0")
        if self.scan_points < 1:
            raise ValueError(f"SimulationSettings.scan_points = {self.scan_points!r}: must be >= 1")
        if self.min_heel_strike_gap < 0:
            raise ValueError("SimulationSettings.min_heel_strike_gap must be >= 0")


class Outcome(enum.Enum):
    """How a simulation ended."""

    WALKED = "walked"
    FELL_HIP = "fell: the hip reached the slope"
    FELL_BACKWARDS = "fell: the stance leg stopped and rolled backwards"
    NO_HEEL_STRIKE = "fell: no heel strike within the time limit"
    STOPPED = "stopped at the requested time"
    INTEGRATION_FAILED = "failed: the integrator could not continue"

    @property
    def fell(self) -> bool:
        return self.name.startswith("FELL") or self is Outcome.NO_HEEL_STRIKE

    @property
    def failed(self) -> bool:
        """A numerical failure, not a physical outcome: the run could not be continued."""
        return self is Outcome.INTEGRATION_FAILED

    @property
    def ended_early(self) -> bool:
        return self.fell or self.failed


@dataclass(frozen=True)
class Step:
    """One simulated step, from post-impact state to heel strike.

    Angles in rad, lengths in m, times in s, energies in J.  Shank-frame x of
    the stance contact: `contact_start_x` at the start, `contact_end_x` at heel
    strike.  `interleg_angle` is the angle between the leg axes at heel strike
    (thesis Fig 3.14's alpha); `contact_angle` the angle at the hip between the
    lines to the two contact points (our reading of its delta; the two agree for
    point feet).  `energy` is the mechanical energy at the start, `energy_end` just
    before heel strike (the same for exact rolling; lower for the pivot model,
    whose pivot transitions dissipate), `heel_strike_loss` the kinetic energy the
    heel strike dissipates.
    """

    stance_leg: str
    step_period: float
    interleg_angle: float
    contact_angle: float
    step_length: float
    velocity: float
    energy: float
    hindfoot_length_used: float
    forefoot_length_used: float
    rollover_arc_used: float
    interleg_length: float
    contact_start_x: float
    contact_end_x: float
    phases: tuple[str, ...]
    phase_durations: tuple[float, ...]
    state_start: tuple[float, ...]
    state_end: tuple[float, ...]
    energy_end: float = math.nan
    heel_strike_loss: float = math.nan
    state_after: tuple[float, ...] = ()
    """The post-impact state after the heel strike that ends the step (the next step's start)."""
    phase_indices: tuple[int, ...] = field(default=(), repr=False)
    phase_states: tuple[tuple[float, ...], ...] = field(default=(), repr=False)

    def as_dict(self) -> dict:
        row = asdict(self)
        for name in ("phase_indices", "phase_states"):
            row.pop(name)
        for name in ("phases", "phase_durations", "state_start", "state_end", "state_after"):
            row[name] = list(row[name])
        return row


STEP_DESCRIPTORS = tuple(f.name for f in fields(Step) if f.type == "float")
"""The per-step numbers a branch figure can draw (step_period, interleg_angle, ...)."""

# Step fields that are plain numbers (the columns of the step table).
STEP_COLUMNS = ("stance_leg", "step_period", "interleg_angle", "contact_angle", "step_length", "velocity",
                "energy",
                "hindfoot_length_used", "forefoot_length_used", "rollover_arc_used",
                "interleg_length", "contact_start_x", "contact_end_x")


def wrap_angle(theta):
    """Angles in (-pi, pi]: a leg turned once round the hip is in the same pose (angles
    already there are returned untouched, to the last bit)."""
    theta = np.asarray(theta, dtype=float)
    wrapped = np.pi - np.mod(np.pi - theta, 2 * np.pi)
    return np.where((theta > -np.pi) & (theta <= np.pi), theta, wrapped)


def check_state(state) -> np.ndarray:
    """A state the walker model can start from, as an array, or a ValueError saying why
    not: four finite numbers, the stance leg within 90 deg of the slope normal (at 90
    deg the hip is down on the slope) and the swing leg within 180 deg (any pose about
    the hip, once)."""
    try:
        x = np.asarray(state, dtype=float)
    except (TypeError, ValueError):
        gait = " (a gait's post-impact state is its state0)" if hasattr(state, "state0") else ""
        shown = f" {state!r:.40}" if isinstance(state, str) else ""
        raise ValueError(f"a state is 4 numbers (theta_stance, theta_swing, omega_stance, omega_swing), not "
                         f"{type(state).__name__}{shown}{gait}") from None
    if x.shape != (4,):
        raise ValueError(f"a state has 4 entries (theta_stance, theta_swing, omega_stance, omega_swing), "
                         f"got {x.size}" + (f" in an array of shape {x.shape}" if x.ndim != 1 else ""))
    if not np.all(np.isfinite(x)):
        raise ValueError(f"the state {[float(v) for v in x]} is not finite")
    if abs(x[0]) >= LEG_FLAT:
        raise ValueError(f"the stance leg angle {x[0]:g} rad: at 90 deg or more from the slope normal the hip "
                         "is down on the slope (allowed: |theta_stance| < pi/2)")
    if abs(x[1]) > math.pi:
        raise ValueError(f"the swing leg angle {x[1]:g} rad: allowed |theta_swing| <= pi")
    return x


@dataclass
class Trajectory:
    """Sampled states of a simulation (for plots): time, state, stance leg, phase."""

    time: list[float] = field(default_factory=list)
    state: list[np.ndarray] = field(default_factory=list)
    stance: list[int] = field(default_factory=list)
    phase: list[int] = field(default_factory=list)
    step: list[int] = field(default_factory=list)

    def append(self, t, x, stance, phase, step):
        self.time.append(float(t))
        self.state.append(np.array(x, dtype=float))
        self.stance.append(stance)
        self.phase.append(phase)
        self.step.append(step)


@dataclass(frozen=True)
class Simulation:
    """The result of `simulate`: the steps taken and how the run ended."""

    problem: Problem
    steps: tuple[Step, ...]
    outcome: Outcome
    final_state: np.ndarray
    final_stance: int
    trajectory: Trajectory | None = None
    message: str = ""
    """The integrator's reason when `outcome` is INTEGRATION_FAILED."""

    @property
    def fell(self) -> bool:
        return self.outcome.fell

    def ending(self) -> str:
        """How the run ended, in words ('fell: the hip reached the slope', ...)."""
        return self.outcome.value + (f" ({self.message})" if self.message else "")

    def step_change(self, lag: int = 1) -> float:
        """Max-norm change of the post-impact state between the last steps `lag` apart."""
        if len(self.steps) < lag + 1:
            return math.inf
        a = np.array(self.steps[-1].state_end)
        b = np.array(self.steps[-1 - lag].state_end)
        return float(np.max(np.abs(a - b)))


def heel_strike_loss(model: WalkerModel, stance: int, x_end, last_segment) -> tuple[float, np.ndarray]:
    """(kinetic energy lost at the heel strike that ends a step, post-impact state)."""
    f, body = model.numeric(stance), model.body(stance)
    x_plus, seg_plus = f["impact"](x_end, body, last_segment, model.foot(1 - stance))
    after = model.numeric(1 - stance)

    def kinetic(fn, x, b, s):
        x = np.asarray(x, dtype=float).ravel()
        return float(fn["energy"](x, b, s)[0][0]) - float(fn["energy"](np.r_[x[:2], 0.0, 0.0], b, s)[0][0])

    loss = kinetic(f, x_end, body, last_segment) - kinetic(after, x_plus, model.body(1 - stance), seg_plus)
    return loss, x_plus


def step_record(model: WalkerModel, stance: int, x_start, x_end, phase_durations, first_segment,
                last_segment, phase_names, phase_indices=(), phase_states=(),
                impact_loss: float = math.nan, x_after=()) -> Step:
    """The descriptors of one step (see `Step`).

    `first_segment` and `last_segment` are the stance segments in contact at the
    start and at heel strike; their arc coordinates S measure the contact's
    advance along the slope.
    """
    f = model.numeric(stance)
    body = model.body(stance)
    swing_foot = model.foot(1 - stance)
    leg = model.legs[stance]
    split = leg.foot.geometry().end_values(leg.foot.values())
    x_start = np.asarray(x_start, dtype=float)
    x_end = np.asarray(x_end, dtype=float)
    seg_first, seg_last = np.asarray(first_segment, dtype=float), np.asarray(last_segment, dtype=float)
    arc_start, x_start_c = f["contact"](x_start, body, seg_first)[0]
    arc_end, x_end_c = f["contact"](x_end, body, seg_last)[0]
    guard = f["guard"](x_end, body, seg_last, swing_foot)[0]
    hip = f["points"](x_end, body, seg_last)[0][:, 1]
    to_stance, to_swing = np.array([arc_end, 0.0]) - hip, np.array([guard[2], guard[0]]) - hip
    contact_angle = math.atan2(abs(to_stance[0] * to_swing[1] - to_stance[1] * to_swing[0]),
                               float(np.dot(to_stance, to_swing)))
    duration = float(sum(phase_durations))
    arc_used = arc_end - arc_start
    interleg_length = guard[1]
    step_length = arc_used + interleg_length
    return Step(
        stance_leg=leg.name,
        step_period=duration,
        interleg_angle=float(wrap_angle(x_end[0] - x_end[1])),
        contact_angle=float(contact_angle),
        step_length=float(step_length),
        velocity=float(step_length / duration) if duration > 0 else math.nan,   # a degenerate root's step
        energy=float(f["energy"](x_start, body, seg_first)[0][0]),
        energy_end=float(f["energy"](x_end, body, seg_last)[0][0]),
        heel_strike_loss=float(impact_loss),
        state_after=tuple(float(v) for v in np.ravel(x_after)),
        hindfoot_length_used=float(max(0.0, split["hindfoot_end"] - x_start_c)),
        forefoot_length_used=float(max(0.0, x_end_c - split["forefoot_start"])),
        rollover_arc_used=float(arc_used),
        interleg_length=float(interleg_length),
        contact_start_x=float(x_start_c),
        contact_end_x=float(x_end_c),
        phases=tuple(phase_names),
        phase_durations=tuple(float(t) for t in phase_durations),
        state_start=tuple(float(v) for v in x_start),
        state_end=tuple(float(v) for v in x_end),
        phase_indices=tuple(int(k) for k in phase_indices),
        phase_states=tuple(tuple(float(v) for v in state) for state in phase_states),
    )


def settled(records: list[Step], until_change: float | None, lag: int) -> bool:
    """Has the heel-strike state repeated to `until_change` over the last `lag` steps?"""
    if until_change is None or len(records) <= lag:
        return False
    change = np.max(np.abs(np.array(records[-1].state_end) - np.array(records[-1 - lag].state_end)))
    return bool(change < until_change)
