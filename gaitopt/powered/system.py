"""The multiple-shooting system of a powered gait: states, interval durations, controls
and push-off impulses as unknowns (docs/theory/powered-walking.md).

As the passive system (`periodic.shooting`), for every step k and stance phase j the
unknowns are the states at the starts of the phase's shooting intervals; unlike it,
every interval has its own duration h and its own controls u (held constant), and
every step a push-off impulse P.  Equations (`equations`, in this order, the closure
last): continuity through the actuated interval maps; the phase ends fixed by the
geometry; heel strike (the swing foot's height zero at the end of the last phase);
the impact with the push-off onto the next step's first node.

`spacing` (h_i = h_0 within each phase) completes them to the NLP's grid.  With the
controls, impulses and all durations but each phase's last held fixed, `equations`
alone are square: that is the open-loop gait (torques as functions of the time since
the phase began, the last one held until the phase ends), whose return map gives the
Floquet multipliers of the optimised gait (`monodromy`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from gaitopt.model.walker import BODY_SIZE, step_functions, swap_roles
from gaitopt.periodic.shooting import PhasePlan, StepPlan, return_map_jacobian
from gaitopt.powered.actuators import TORQUES, Actuator
from gaitopt.powered.dynamics import (
    actuated_ground_reaction,
    actuated_substeps,
    powered_heel_strike,
    strike_rate,
)


class Layout:
    """Columns of the unknown vector w, allocated block by block."""

    def __init__(self):
        self.size = 0

    def take(self, n: int) -> list[int]:
        columns = list(range(self.size, self.size + n))
        self.size += n
        return columns


@dataclass(frozen=True)
class IntervalColumns:
    node: list[int]        # 4 columns of the start state
    duration: int          # column of h
    controls: list[int]    # one column per torque actuator (`PoweredSystem.torques` order)


@dataclass(frozen=True)
class StepTerms:
    """Per-step expressions of w and p."""

    work: dict             # Actuator -> list of interval (or impulse) works
    torque_squared: object  # integral of the squared torques over the step
    push_off_work: object
    collision_loss: object
    descriptors: object    # step period, inter-leg angle at heel strike, step length
    heel_strike_state: object  # the state before the push-off and the collision


class PoweredSystem:
    """The powered multiple-shooting system of one gait structure (module docstring).

    `plan`: the phase plan (from the passive start gait); the actuators decide the
    controls of every interval and whether each step has a push-off impulse.
    """

    def __init__(self, structures: tuple[tuple, tuple], foot_sizes: tuple[int, int],
                 plan: tuple[StepPlan, ...], actuators: tuple[Actuator, ...]):
        self.plan, self.structures, self.actuators, self.foot_sizes = plan, structures, actuators, foot_sizes
        self.torques = tuple(a for a in TORQUES if a in actuators)
        self.working = tuple(a for a in actuators if a is not Actuator.HIP_SPRING)
        """The actuators whose work is counted (all but the conservative spring)."""
        self.push_off = Actuator.PUSH_OFF in actuators
        self.n_params = BODY_SIZE + foot_sizes[0] + foot_sizes[1]
        layout = Layout()
        self.columns = [[[IntervalColumns(layout.take(4), layout.take(1)[0], layout.take(len(self.torques)))
                          for _ in range(phase.intervals)] for phase in step.phases] for step in plan]
        self.impulse_columns = [layout.take(1)[0] if self.push_off else None for _ in plan]
        self.spring_column = layout.take(1)[0] if Actuator.HIP_SPRING in actuators else None
        self.n_w = layout.size
        w = ca.MX.sym("w", self.n_w)
        p = ca.MX.sym("p", self.n_params)
        feet = (p[BODY_SIZE:BODY_SIZE + foot_sizes[0]], p[BODY_SIZE + foot_sizes[0]:])
        self.w_symbol, self.p_symbol = w, p
        self._functions = {}
        equations, spacing, gaps, margins, clearances, self.steps = [], [], [], [], [], []
        self._reactions, self._strike_rates, self._impact_normals = [], [], []
        self._tangentials, self._impact_tangentials, self._pushes = [], [], []
        for k, step in enumerate(plan):
            self.steps.append(self._add_step(k, step, w, feet, p[:BODY_SIZE], equations, spacing, gaps,
                                             margins, clearances))
        # The ground's normal force on the stance foot at every Runge-Kutta substep (N):
        # the torques must not pull the foot off the ground.
        self.normal_reactions = ca.vertcat(*self._reactions)
        # The rate of the swing foot's height at each step's heel strike (m/s): it must come
        # down onto the slope there (out of a dip through the slope it would rise onto it).
        self.strike_rates = ca.vertcat(*self._strike_rates)
        # The normal component of the ground's impulse on the leading foot at each heel strike
        # (N s): the collision must press it on the ground (a push-off can launch the walker).
        self.impact_normals = ca.vertcat(*self._impact_normals)
        # Along the slope, beside them (N, N s), and the push-off's impulse on the trailing
        # foot (a row of tangential and a row of normal components): what friction must hold.
        self.tangential_reactions = ca.vertcat(*self._tangentials)
        self.impact_tangentials = ca.vertcat(*self._impact_tangentials)
        self.pushes = ca.horzcat(*self._pushes)
        self.equations = ca.vertcat(*equations)
        self.spacing = ca.vertcat(*spacing) if spacing else ca.MX(0, 1)
        self.gaps = ca.vertcat(*gaps)
        self.phase_margins = ca.vertcat(*margins) if margins else ca.MX(0, 1)
        # Swing-foot height and gap (rows) at the clearance points: every interval's start but
        # each step's first, and the Runge-Kutta substeps, but in each step's last interval.
        self.node_clearances = ca.horzcat(*clearances) if clearances else ca.MX(2, 0)
        self.descriptors = ca.horzcat(*[s.descriptors for s in self.steps])
        self.closure_rows = np.arange(self.equations.size1() - 4, self.equations.size1())
        self.start_columns = np.array(self.columns[0][0][0].node)
        self.equation_jacobian = ca.Function("powered_jacobian", [w, p],
                                             [ca.jacobian(self.equations, w)]).expand()

    def _add_step(self, k, step, w, feet, body0, equations, spacing, gaps, margins, clearances) -> StepTerms:
        s = step.stance
        f = step_functions(self.structures[s], self.structures[1 - s])
        strike = powered_heel_strike(self.structures[s], self.structures[1 - s])
        body = body0 if s == 0 else swap_roles(body0)
        swing_foot = feet[1 - s]
        bounds, segs = f.stance_phases(feet[s])
        work = {a: [] for a in self.working}
        torque_squared = 0
        first_phase, last_phase = step.phases[0].phase, step.phases[-1].phase
        first_node = w[self.columns[k][0][0].node]
        if first_phase > 0:
            margins.append(first_node[0] - bounds[first_phase - 1])
        for j, phase in enumerate(step.phases):
            seg = segs[phase.phase, :].T
            substeps = actuated_substeps(phase.kind, phase.rk_steps)
            intervals = self.columns[k][j]
            for i, cols in enumerate(intervals):
                x = w[cols.node]
                h = w[cols.duration]
                if i > 0:
                    spacing.append(h - w[intervals[0].duration])
                u = self.control_vector(w, cols)
                states = ca.horzcat(x, substeps(x, body, seg, u, h))
                x_end = states[:, -1]
                ground = actuated_ground_reaction(phase.kind)   # [tangential, normal] (N)
                forces = [ground(states[:, m], body, seg, u) for m in range(phase.rk_steps + 1)]
                self._reactions += [force[1] for force in forces]
                self._tangentials += [force[0] for force in forces]
                # The swing foot's height and gap at the interval's start (but the step's first)
                # and at its Runge-Kutta substeps: where the NLP may keep it above the ground.
                # Not in the step's last interval, where it comes down to strike.
                striking = j + 1 == len(step.phases) and i + 1 == len(intervals)
                for m in range(0 if (i > 0 or j > 0) else 1, 0 if striking else phase.rk_steps):
                    clearances.append(f.guard(states[:, m], body, seg, swing_foot)[:2])
                # A torque held over a substep does the work tau * (change of its angle): one
                # work term per substep, so that positive and negative work within an
                # interval are told apart at the Runge-Kutta steps.
                hip_angle = states[1, :] - states[0, :]
                for a, col in zip(self.torques, cols.controls):
                    angle = hip_angle if a is Actuator.HIP else states[0, :]
                    work[a] += ca.vertsplit(w[col] * (angle[:, 1:] - angle[:, :-1]).T)
                    torque_squared += w[col] ** 2 * h
                if i + 1 < len(intervals):
                    equations.append(w[intervals[i + 1].node] - x_end)
                elif j + 1 < len(step.phases):
                    equations.append(w[self.columns[k][j + 1][0].node] - x_end)
                    equations.append(x_end[0] - bounds[phase.phase])
                else:
                    guard = f.guard(x_end, body, seg, swing_foot)
                    impulse = w[self.impulse_columns[k]] if self.push_off else 0
                    x_plus, push_work, loss, _, grounds = strike(x_end, body, seg, swing_foot, impulse)
                    if self.push_off:
                        work[Actuator.PUSH_OFF].append(push_work)
                    equations.append(guard[0])
                    self._impact_normals.append(grounds[1, 0])
                    self._impact_tangentials.append(grounds[0, 0])
                    self._pushes.append(grounds[:, 1])
                    self._strike_rates.append(strike_rate(phase.kind, f.guard)(x_end, body, seg, swing_foot, u))
                    equations.append(x_plus - w[self.columns[(k + 1) % len(self.plan)][0][0].node])
                    gaps.append(guard[1])
                    if last_phase < segs.size1() - 1:
                        margins.append(bounds[last_phase] - x_end[0])
                    first = segs[step.phases[0].phase, :].T
                    advance = f.contact(x_end, body, seg)[0] - f.contact(first_node, body, first)[0]
                    period = sum(w[c.duration] for phase_cols in self.columns[k] for c in phase_cols)
                    descriptors = ca.vertcat(period, x_end[0] - x_end[1], advance + guard[1])
        return StepTerms(work, torque_squared, push_work, loss, descriptors, x_end)

    def values(self, name: str, w, p) -> np.ndarray:
        """One of the system's expressions (`descriptors`, `node_clearances`, `equations`, ...)
        at (w, p), as an array; its function compiled once."""
        if name not in self._functions:
            self._functions[name] = ca.Function(name, [self.w_symbol, self.p_symbol], [getattr(self, name)])
        return np.array(self._functions[name](w, p), dtype=float)

    def control_vector(self, w, cols: IntervalColumns):
        """The ODE's (hip torque, stance torque, hip spring stiffness) of an interval."""
        hip, stance = 0, 0
        spring = w[self.spring_column] if self.spring_column is not None else 0
        for a, col in zip(self.torques, cols.controls):
            if a is Actuator.HIP:
                hip = w[col]
            else:
                stance = stance + w[col]
        return ca.vertcat(hip, stance, spring)

    def interval_columns(self):
        """(step, phase, interval, IntervalColumns), in the order of w."""
        for k, step in enumerate(self.columns):
            for j, phase in enumerate(step):
                for i, cols in enumerate(phase):
                    yield k, j, i, cols

    def free_columns(self) -> np.ndarray:
        """The unknowns of the open-loop gait: every node, and each phase's last duration."""
        cols = []
        for *_, c in self.interval_columns():
            cols += c.node
        for step in self.columns:
            cols += [phase[-1].duration for phase in step]
        return np.sort(np.array(cols))

    def monodromy(self, w, p) -> np.ndarray:
        """The Jacobian of the open-loop return map at the first node (4 x 4)."""
        free = self.free_columns()
        jac = np.array(self.equation_jacobian(w, p))[:, free]
        return return_map_jacobian(jac, self.closure_rows, np.searchsorted(free, self.start_columns))

    @functools.cached_property
    def section_normal(self) -> ca.Function:
        """(x, p) -> d(swing-foot height)/dx at a post-impact state of step 0: the normal of
        the section on which every heel strike lands."""
        step = self.plan[0]
        s = step.stance
        f = step_functions(self.structures[s], self.structures[1 - s])
        x = ca.MX.sym("x", 4)
        p = self.p_symbol
        body = p[:BODY_SIZE] if s == 0 else swap_roles(p[:BODY_SIZE])
        feet = (p[BODY_SIZE:BODY_SIZE + self.foot_sizes[0]], p[BODY_SIZE + self.foot_sizes[0]:])
        _, segs = f.stance_phases(feet[s])
        height = f.guard(x, body, segs[step.phases[0].phase, :].T, feet[1 - s])[0]
        return ca.Function("section_normal", [x, p], [ca.jacobian(height, x)])


def powered_plan(plan: tuple[StepPlan, ...], intervals: int | None, rk_steps: int) -> tuple[StepPlan, ...]:
    """A phase sequence on the powered grid (`intervals` None: the plan's own)."""
    return tuple(StepPlan(step.stance, tuple(PhasePlan(ph.phase, ph.kind, intervals or ph.intervals, rk_steps)
                                            for ph in step.phases)) for step in plan)


@functools.lru_cache(maxsize=16)
def powered_system(structures, foot_sizes, plan, actuators) -> PoweredSystem:
    """The (cached) powered system of a structure, plan and actuator set."""
    return PoweredSystem(structures, foot_sizes, plan, actuators)


def structure_of(problem) -> tuple[tuple, tuple]:
    """(foot structures, foot parameter counts) of the legs: the powered system's key."""
    return (tuple(leg.foot.structure for leg in problem.legs),
            tuple(len(leg.foot.values()) for leg in problem.legs))


def system_of(gait):
    """The powered system of a gait (cached by structure, plan and actuators)."""
    return powered_system(*structure_of(gait.problem), gait.plan, gait.actuators)
