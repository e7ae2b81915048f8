"""Ground reaction forces of a solved gait (thesis Section 5.2.3, eq 5.2-5.7).

The ground reaction on the stance foot is F = m_tot (a_G - g): the whole walker's
mass times its centre of mass' acceleration less gravity (eq 5.6-5.7 written in
the model's symbols; `walker.build_step_functions` derives a_G exactly from the
equations of motion).  Over single support it is sampled every `sample_time`
seconds (0.01 s, the thesis' Section 5.3.3 load instants) and at both sides of
every phase boundary, where the contact changes kind (heel pivot, rolling, toe
pivot) and the force jumps.  Forces are given per unit body weight (m_tot g):

* horizontal, vertical: level-ground frame (the thesis' Fig 5.7);
* tangential, normal: along and normal to the slope;
* shank_force: in the stance leg's shank frame (x forward, y to the hip), the
  load a prosthetic foot carries;
* the centre of pressure: the contact point, along the slope from where the step
  started, and in the shank frame (the roll-over point loaded at that instant).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitopt.hybrid.integrator import StepIntegrator
from gaitopt.hybrid.steps import SimulationSettings
from gaitopt.model.walker import WalkerModel


@dataclass(frozen=True)
class StepReactions:
    """Ground reaction over one step of a gait, sample by sample (module docstring)."""

    stance_leg: str
    step_period: float
    body_weight: float          # N
    time: np.ndarray            # s from the step's start
    stance_time: np.ndarray     # time / step period
    phase: np.ndarray           # the stance foot's phase index of each sample
    horizontal: np.ndarray      # per body weight
    vertical: np.ndarray
    tangential: np.ndarray
    normal: np.ndarray
    shank_force: np.ndarray     # (n, 2) per body weight
    shank_angle: np.ndarray     # stance leg angle from the slope normal (rad)
    cop: np.ndarray             # m along the slope from the contact at the step's start
    rollover_x: np.ndarray      # shank-frame contact point (m)
    rollover_y: np.ndarray
    states: np.ndarray          # (n, 4)

    def rows(self) -> list[dict]:
        return [{"time": t, "stance_time": s, "phase": int(p), "horizontal": h, "vertical": v,
                 "tangential": ft, "normal": fn, "shank_force_x": fs[0], "shank_force_y": fs[1],
                 "shank_angle": a, "cop": c, "rollover_x": rx, "rollover_y": ry}
                for t, s, p, h, v, ft, fn, fs, a, c, rx, ry in zip(
                    self.time, self.stance_time, self.phase, self.horizontal, self.vertical, self.tangential,
                    self.normal, self.shank_force, self.shank_angle, self.cop, self.rollover_x, self.rollover_y)]


def step_reactions(gait, step: int = 0, sample_time: float = 0.01,
                   settings: SimulationSettings | None = None) -> StepReactions:
    """The ground reaction over step `step` of a converged gait (module docstring)."""
    if not gait.converged:
        raise ValueError(f"no ground reaction of an unconverged gait: {gait.reason}")
    if not sample_time > 0:
        raise ValueError(f"sample_time = {sample_time!r}: must be > 0 s")
    problem = gait.problem
    record = gait.steps[step]
    stance = next(i for i, leg in enumerate(problem.legs) if leg.name == record.stance_leg)
    model = WalkerModel(problem)
    integ = StepIntegrator(model, stance, settings or SimulationSettings())
    f, body = integ.functions, integ.body
    phases = model.phases(stance)
    foot = model.foot(stance)
    first = phases.index(record.state_start[0])
    times, states, phase_of = [], [], []
    x, t0 = np.array(record.state_start, dtype=float), 0.0
    for k, duration in enumerate(record.phase_durations):
        phase = first + k
        local = np.arange(0.0, duration, sample_time)
        local = np.concatenate([local[local < duration - 1e-12 * max(1.0, duration)], [duration]])
        for dt in local:
            states.append(integ.flow(x, phase, dt))
            times.append(t0 + dt)
            phase_of.append(phase)
        x, t0 = states[-1], t0 + duration
    states = np.array(states)
    n = len(times)
    seg = np.array([phases.segments[p] for p in phase_of]).T
    grf = np.array(f.ground_reaction.map(n)(states.T, body, seg), dtype=float)
    contact = np.array(f.contact.map(n)(states.T, body, seg), dtype=float)
    weight = problem.total_mass * problem.gravity
    theta = states[:, 0]
    e_x = np.column_stack([np.cos(theta), -np.sin(theta)])
    e_y = np.column_stack([np.sin(theta), np.cos(theta)])
    slope_force = grf[:2].T / weight
    geometry = problem.legs[stance].foot.geometry()
    rollover_x = contact[1]
    times = np.array(times)
    return StepReactions(
        stance_leg=record.stance_leg, step_period=record.step_period, body_weight=weight,
        time=times, stance_time=times / record.step_period, phase=np.array(phase_of),
        horizontal=grf[2] / weight, vertical=grf[3] / weight, tangential=grf[0] / weight,
        normal=grf[1] / weight,
        shank_force=np.column_stack([np.sum(slope_force * e_x, axis=1), np.sum(slope_force * e_y, axis=1)]),
        shank_angle=theta, cop=contact[0] - contact[0][0], rollover_x=rollover_x,
        rollover_y=geometry.profile_values(foot, rollover_x), states=states)


def double_hump(stance_time: np.ndarray, vertical: np.ndarray) -> dict[str, float]:
    """The vertical force's two peaks (before and after mid-stance) and the trough
    between them, and the dip: 1 - trough / mean peak (0 for a single hump)."""
    stance_time, vertical = np.asarray(stance_time), np.asarray(vertical)
    early, late = stance_time < 0.5, stance_time >= 0.5
    i1 = np.flatnonzero(early)[np.argmax(vertical[early])]
    i2 = np.flatnonzero(late)[np.argmax(vertical[late])]
    trough = float(vertical[i1:i2 + 1].min())
    peaks = (float(vertical[i1]), float(vertical[i2]))
    return {"first_peak": peaks[0], "second_peak": peaks[1], "trough": trough,
            "first_peak_time": float(stance_time[i1]), "second_peak_time": float(stance_time[i2]),
            "dip": 1 - trough / (0.5 * (peaks[0] + peaks[1]))}
