"""The thesis' discrete pivot-point model (Sections 3.2.2-3.3.5 and 4.2).

Each roll-over shape is replaced by e pivot points on it (`pivot_points`),
equally spaced in arc length from the heel S1 to the toe S4, both included.
The thesis generates its pivots during time stepping as the second
intersection of the slope with the shape (eq 3.9-3.10), so their spacing is
the arc rolled in one time step; at a nearly steady rolling speed that is a
nearly equal spacing in arc length, which is what fixed points equally spaced in
arc length reproduce without tying the model to a time grid.  The model is then
an autonomous hybrid system whose periodic gaits are exact.

A step:

* The first pivot after heel strike is the point of the smooth shape in contact
  at that moment (eq 3.7), or the heel S1 if that point would lie behind it
  (eq 3.8), exactly as in the rolling model.
* Between pivot contacts the walker is the double pendulum about the current
  pivot: gaitopt's walker with the contact point held fixed (a pivot segment,
  r = rho = 0), not the virtual-leg construction of eq 3.11-3.17, which it
  equals.
* The next pivot b touches the slope when the chord from the current pivot a to
  b is parallel to the slope: at the leg angle atan2(b_y - a_y, b_x - a_x).
  Then a pivot transition: an inelastic, no-slip impact at b, the old pivot
  leaving the slope, the configuration unchanged (`PivotImpact`):
  - RIGID: the impulse-momentum balance of the rigid walker, M_b q'+ =
    sum_i m_i J_i,b^T v_i-, which conserves the angular momentum of the whole
    walker about b and of the swing leg about the hip;
  - THESIS: assumption A4, the swing leg keeps its angular velocity; the stance
    rate then follows from the angular momentum of the whole walker about b
    alone.  (This is not a rigid-body impact: the hip impulse changes the swing
    leg's momentum about the hip.)  As e grows, RIGID tends to exact rolling
    and THESIS to another continuous model, `walker.a4_limit_dynamics`
    (problem key model = "a4_limit"): each impulse vanishes with the angle
    between successive chords, but their number grows as fast.
* Heel strike as in the rolling model: the smooth swing shape's lowest point
  reaches the slope; the impact map is the rolling model's with the current
  pivot as the old contact.

Speed: a step crosses thousands of pivots for e = 3000.  Each pivot segment is
short, so one compiled CasADi function (`segment_map`) takes a whole segment:
it finds the segment's end time by Newton's method on 8th-order Runge-Kutta
steps, applies the transition and returns the guard; the Python loop calls it
once per pivot (tens of microseconds).  Segments where that does not apply
(the stance stops, a heel strike within the segment, the last pivot) are
integrated by the rolling model's event-resolved CVODES integrator.
"""

from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np

from gaitopt.base.evaluation import NumericFunction, mapped
from gaitopt.base.native import native
from gaitopt.hybrid.events import EVENT_FAILED
from gaitopt.hybrid.integrator import StepIntegrator, run_phase
from gaitopt.hybrid.rk import rk_step
from gaitopt.hybrid.steps import (
    Outcome,
    Simulation,
    SimulationSettings,
    Step,
    Trajectory,
    heel_strike_loss,
    settled,
    step_record,
    wrap_angle,
)
from gaitopt.model.keys import PivotImpact
from gaitopt.model.problem import Problem
from gaitopt.model.shapes import (
    SEG_GAIN,
    SEG_RADIUS,
    SEG_SIGMA0,
    SEGMENT_SIZE,
    FootPhases,
    SegmentKind,
    parabola_tangent_at_arc,
    segment_contact,
)
from gaitopt.model.walker import (
    BODY_SIZE,
    EVENT_BACKWARDS,
    EVENT_BOUNDARY,
    EVENT_GUARD,
    EVENT_HIP,
    HIP_MASS,
    STANCE_INERTIA,
    STANCE_MASS,
    SWING_INERTIA,
    SWING_MASS,
    WalkerModel,
    cross2,
    e_x,
    e_y,
    kinematics,
    solve2,
    step_functions,
)


def segment_newton_iterations(rk_steps: int) -> int:
    """Newton iterations of `segment_map` on the segment's end time.  From the quadratic
    (Taylor) first guess the error of a short segment is already O(dt^3): for segments of
    one Runge-Kutta step (under 0.05 pendulum times: 40 pivots or more) two iterations
    reach machine precision (the states of two simulated steps agree with three
    iterations' to 1e-14), longer ones take three.  A segment whose end misses by more
    than 1e-12 is integrated by CVODES instead (`pivot_step`), so this is a matter of
    speed, not of accuracy."""
    return 2 if rk_steps == 1 else 3



@functools.lru_cache(maxsize=32)
def pivot_points(foot, count: int) -> tuple[np.ndarray, np.ndarray]:
    """`count` points on the shape, equally spaced in arc length from S1 to S4.

    Returns (points, sigma): shank-frame coordinates (count x 2) and their arc
    coordinates along the smooth shape (measured from the ankle).  A point foot
    has one pivot, the ankle.
    """
    phases = foot.phases()
    if phases.count == 1:
        return np.zeros((1, 2)), np.zeros(1)
    heel, toe = phases.segments[0], phases.segments[-1]
    sigmas = np.linspace(heel[SEG_SIGMA0], toe[SEG_SIGMA0], count)
    points = np.zeros((count, 2))
    points[0], points[-1] = heel[:2], toe[:2]
    # Each inner pivot lies on the first rolling segment whose range of leg angles (between
    # the phase boundaries) holds the angle at which that segment reaches its arc coordinate.
    inner = sigmas[1:-1]
    unplaced = np.ones(len(inner), dtype=bool)
    bounds = phases.boundaries
    for k in range(1, phases.count - 1 if len(inner) else 1):
        at_arc = mapped(arc_point_function(phases.kinds[k]), len(inner))(inner, phases.segments[k])
        theta, cx, cy = (np.ravel(values) for values in at_arc)
        on = unplaced & (bounds[k - 1] - 1e-15 <= theta) & (theta <= bounds[k] + 1e-15)
        points[1:-1][on] = np.column_stack([cx, cy])[on]
        unplaced &= ~on
    if np.any(unplaced):
        raise RuntimeError(f"arc coordinate {inner[np.argmax(unplaced)]} not on the shape")
    return points, sigmas


@functools.lru_cache(maxsize=None)
def arc_point_function(kind: SegmentKind) -> ca.Function:
    """(sigma, seg) -> (leg angle, contact x, contact y) where the rolling segment `seg` of
    `kind` reaches the arc coordinate sigma (mapped over a foot's pivots at once)."""
    sigma, seg = ca.SX.sym("sigma"), ca.SX.sym("seg", SEGMENT_SIZE)
    if kind is SegmentKind.CIRCLE:
        theta = (sigma - seg[SEG_SIGMA0]) / seg[SEG_RADIUS]
    else:
        theta = ca.atan(parabola_tangent_at_arc(seg[SEG_GAIN], sigma - seg[SEG_SIGMA0]))
    cx, cy, _ = segment_contact(seg, theta, kind)
    return ca.Function(f"arc_point_{kind.name.lower()}", [sigma, seg], [theta, cx, cy])


def _contact(seg, kind: SegmentKind, theta: float) -> np.ndarray:
    cx, cy, _ = segment_contact(ca.DM(seg), theta, kind)
    return np.array([float(cx), float(cy)])


def pivot_segment(point, sigma) -> np.ndarray:
    """The segment vector of a fixed pivot at `point` with ground coordinate `sigma`."""
    return np.array([point[0], point[1], 0.0, 0.0, sigma])


# ---------------------------------------------------------------------------
# Pivot transitions and the compiled segment map
# ---------------------------------------------------------------------------

def _transition_expressions(x, body, seg_a, seg_b, impact: PivotImpact):
    """Post-transition state at a new pivot b (the walker rotating about a before)."""
    q, dq = x[:2], x[2:]
    kin_a = kinematics(q, body, seg_a)
    kin_b = kinematics(q, body, seg_b)
    masses = (body[HIP_MASS], body[STANCE_MASS], body[SWING_MASS])
    # The legs' moments of inertia about their centres of mass; each leg turns at its angle's rate.
    spins = ca.vertcat(body[STANCE_INERTIA], body[SWING_INERTIA])
    points_a = (kin_a.hip, kin_a.stance_com, kin_a.swing_com)
    points_b = (kin_b.hip, kin_b.stance_com, kin_b.swing_com)
    v_minus = [ca.jacobian(p, q) @ dq for p in points_a]
    jac_b = [ca.jacobian(p, q) for p in points_b]
    if impact is PivotImpact.RIGID:
        m_b = sum((m * j.T @ j for m, j in zip(masses, jac_b)), ca.SX.zeros(2, 2)) + ca.diag(spins)
        momentum = sum((m * j.T @ v for m, j, v in zip(masses, jac_b, v_minus)), ca.SX.zeros(2, 1)) + spins * dq
        dq_plus = solve2(m_b, momentum)
    else:
        # A4: the swing rate is kept; the whole walker's angular momentum about b is conserved.
        contact_b = kin_b.stance_ankle + seg_b[0] * e_x(q[0]) + seg_b[1] * e_y(q[0])

        def about_b(velocities):
            return sum((m * cross2(p - contact_b, v) for m, p, v in zip(masses, points_b, velocities)), 0)

        # about_b is counter-clockwise and the leg angles grow clockwise: a leg's spin is -I dtheta/dt.
        before = about_b(v_minus) - ca.dot(spins, dq)
        per_stance = about_b([j[:, 0] for j in jac_b]) - spins[0]
        per_swing = about_b([j[:, 1] for j in jac_b]) - spins[1]
        dq_plus = ca.vertcat((before - per_swing * dq[1]) / per_stance, dq[1])
    return ca.vertcat(q, dq_plus)


@functools.lru_cache(maxsize=None)
def transition_function(impact: PivotImpact) -> ca.Function:
    """(x, body, seg_a, seg_b) -> x+ at a new pivot."""
    x = ca.SX.sym("x", 4)
    body = ca.SX.sym("body", BODY_SIZE)
    seg_a = ca.SX.sym("seg_a", SEGMENT_SIZE)
    seg_b = ca.SX.sym("seg_b", SEGMENT_SIZE)
    return ca.Function(f"pivot_transition_{impact.value}", [x, body, seg_a, seg_b],
                       [_transition_expressions(x, body, seg_a, seg_b, impact)],
                       ["x", "body", "seg_a", "seg_b"], ["x_plus"])


@functools.lru_cache(maxsize=None)
def segment_map(structures: tuple, impact: PivotImpact, rk_steps: int) -> ca.Function:
    """One pivot segment, compiled: rotate about pivot a until pivot b touches, then transit.

    (x, body, seg_a, seg_b, theta_ab, swing_foot) -> out = [duration, residual,
    x at contact (4), x after the transition (4), guard height and gap at
    contact].  The end time solves theta_st(t) = theta_ab by Newton's method on
    `rk_steps` steps of the 8th-order Runge-Kutta formula, from the root of the
    quadratic Taylor polynomial of theta_st(t).
    """
    f = step_functions(*structures)
    x = ca.SX.sym("x", 4)
    body = ca.SX.sym("body", BODY_SIZE)
    seg_a = ca.SX.sym("seg_a", SEGMENT_SIZE)
    seg_b = ca.SX.sym("seg_b", SEGMENT_SIZE)
    theta_ab = ca.SX.sym("theta_ab")
    swing = ca.SX.sym("swing_foot", f.swing_phases.size1_in(0))
    ode = f.ode[SegmentKind.PIVOT]

    def rhs(z):
        return ode(z, body, seg_a)

    def flow(duration):
        z, h = x, duration / rk_steps
        for _ in range(rk_steps):
            z = rk_step(rhs, z, h)
        return z

    gap, rate, acceleration = theta_ab - x[0], x[2], rhs(x)[2]
    # Root of gap = rate t + acceleration t^2 / 2, in the form that is exact as acceleration -> 0.
    duration = 2 * gap / (rate + ca.sqrt(ca.fmax(rate**2 + 2 * acceleration * gap, 0)))
    for _ in range(segment_newton_iterations(rk_steps)):
        z = flow(duration)
        duration = duration - (z[0] - theta_ab) / z[2]
    x_end = flow(duration)
    x_plus = transition_function(impact)(x_end, body, seg_a, seg_b)
    guard = f.guard(x_end, body, seg_a, swing)
    info = ca.vertcat(duration, x_end[0] - theta_ab, x_end, guard[:2])
    return ca.Function("pivot_segment", [x, body, seg_a, seg_b, theta_ab, swing], [x_plus, info],
                       ["x", "body", "seg_a", "seg_b", "theta_ab", "swing_foot"], ["x_plus", "info"])


# Rows of the `info` output of `segment_map`.
_INFO_TIME, _INFO_RESIDUAL, _INFO_CONTACT, _INFO_GUARD = 0, 1, slice(2, 6), slice(6, 8)
CHUNK = 64
"""Pivot segments advanced by one call of the compiled chunk map."""
NATIVE_FROM_PIVOTS = 200
"""From this many pivots on a foot, its segment and chunk maps run as compiled C
(`base.native`): a step seven times faster than in CasADi's virtual machine, the same
numbers; a first compile takes 1-2 s, which a step over fewer pivots would not earn back."""


@functools.lru_cache(maxsize=None)
def chunk_map(structures: tuple, impact: PivotImpact, rk_steps: int) -> ca.Function:
    """`CHUNK` successive pivot segments in one call (`segment_map` accumulated over the state).

    (x, body, seg_a[5 x n], seg_b[5 x n], theta_ab[1 x n], swing_foot) ->
    (x after each transition [4 x n], info of each segment [8 x n]).
    """
    segment = segment_map(structures, impact, rk_steps)
    accumulated = segment.mapaccum("pivot_chunk_columns", CHUNK)
    inputs = [ca.MX.sym(segment.name_in(i), segment.size1_in(i), CHUNK if 2 <= i <= 4 else 1)
              for i in range(segment.n_in())]
    x, body, seg_a, seg_b, theta_ab, swing = inputs
    outputs = accumulated(x, ca.repmat(body, 1, CHUNK), seg_a, seg_b, theta_ab, ca.repmat(swing, 1, CHUNK))
    return ca.Function("pivot_chunk", inputs, outputs, [segment.name_in(i) for i in range(segment.n_in())],
                       ["x_plus", "info"])


# ---------------------------------------------------------------------------
# Simulation
# ---------------------------------------------------------------------------

class PivotStance:
    """The pivots of one stance leg and the functions to walk over them."""

    def __init__(self, model: WalkerModel, stance: int, settings: SimulationSettings):
        problem = model.problem
        self.integ = StepIntegrator(model, stance, settings)
        self.points, self.sigmas = pivot_points(problem.legs[stance].foot, problem.pivots)
        # Runge-Kutta steps per segment: a segment lasts about (arc between
        # pivots) / (rolling speed); at most 0.05 pendulum times per step.
        spacing = (self.sigmas[-1] - self.sigmas[0]) / max(len(self.sigmas) - 1, 1)
        radius = max(problem.legs[stance].length, 1e-9)
        estimate = spacing / radius / 0.5 * self.integ.tau  # leg rate ~0.5 / pendulum time
        rk_steps = max(1, math.ceil(estimate / (0.05 * self.integ.tau)))
        self.segment = segment_map(model.structures(stance), problem.pivot_impact, rk_steps)
        self.chunk = chunk_map(model.structures(stance), problem.pivot_impact, rk_steps)
        self.native = None   # where the chunk map's code came from, when it was to be compiled
        if len(self.points) >= NATIVE_FROM_PIVOTS:   # not a point foot's one pivot
            self.native = native(self.chunk)
            self.segment, self.chunk = native(self.segment).function, self.native.function
        self.segment, self.chunk = NumericFunction(self.segment), NumericFunction(self.chunk)
        self.transition = transition_function(problem.pivot_impact)
        self.min_gap = self.integ.min_gap

    def first_pivot(self, x) -> tuple[np.ndarray, int]:
        """The smooth shape's contact at heel strike (eq 3.7-3.8) and the next fixed pivot."""
        phases = self.integ.phases
        k = phases.index(x[0])
        seg = phases.segments[k]
        f = self.integ.functions
        sigma, cx = np.array(f.contact(x, self.integ.body, seg), dtype=float).ravel()
        cy = _contact(seg, phases.kinds[k], x[0])[1] if phases.kinds[k].rolling else seg[1]
        nxt = int(np.searchsorted(self.sigmas, sigma + 1e-12, side="left"))
        return pivot_segment((cx, cy), sigma), nxt


def _segment_phase(stance: PivotStance, x, seg_a, theta_next, t_left, trajectory, t_offset, index,
                   heel_strike: bool = True):
    """Integrate about pivot a with CVODES and the simulator's event location,
    until the stance angle reaches `theta_next`, heel strike or a fall."""
    one = FootPhases(boundaries=np.array([theta_next]), segments=np.array([seg_a]),
                     kinds=(SegmentKind.PIVOT,), names=("pivot",))
    return run_phase(stance.integ.with_phases(one), x, 0, t_left, heel_strike, trajectory, t_offset, index)


def pivot_step(stance: PivotStance, x, t_limit, trajectory=None, t_offset=0.0, index=0,
               heel_strike: bool = True):
    """One step of the pivot model from a post-impact state.

    Returns (outcome kind: EVENT_GUARD on heel strike, or the fall's event),
    the state at the end, the step duration, the first and last pivot segments,
    the number of pivots used.

    The pivots of the step are the heel-strike contact followed by the fixed
    pivots ahead of it; segments are advanced `CHUNK` at a time by the compiled
    chunk map, and any segment it cannot take (the stance stopping, a heel
    strike inside the segment) is integrated by CVODES with event location.
    """
    # Long by design: one step across the pivots, phase by phase, as the thesis' Section 3.3 describes
    # it.
    integ = stance.integ
    body, swing = integ.body, integ.swing_foot
    first, nxt = stance.first_pivot(x)
    # The step's pivot sequence: ground coordinates advance by the chord lengths.
    points = np.vstack([first[:2], stance.points[nxt:]])
    chords = np.diff(points, axis=0)
    sigma = first[4] + np.concatenate([[0.0], np.cumsum(np.hypot(chords[:, 0], chords[:, 1]))])
    segs = np.column_stack([points, np.zeros((len(points), 2)), sigma])
    thetas = np.arctan2(chords[:, 1], chords[:, 0])
    n_segments = len(thetas)
    t, i = 0.0, 0
    previous_height = float(integ.functions.guard(x, body, segs[0], swing)[0])
    while i < n_segments:
        if n_segments - i >= CHUNK:
            x_plus, info = stance.chunk(x, body, segs[i:i + CHUNK].T, segs[i + 1:i + CHUNK + 1].T,
                                        thetas[i:i + CHUNK], swing)
        else:
            x_plus, info = stance.segment(x, body, segs[i], segs[i + 1], thetas[i], swing)
        x_plus, info = x_plus.reshape(4, -1, order="F"), info.reshape(8, -1, order="F")
        accepted, times = _accepted_segments(stance, x, x_plus, info, thetas[i:i + info.shape[1]], t,
                                             t_limit, previous_height, heel_strike)
        if trajectory is not None:
            for k in range(accepted):
                trajectory.append(t_offset + times[k], info[_INFO_CONTACT, k], integ.stance, 0, index)
        if accepted:
            t, previous_height = float(times[accepted - 1]), float(info[_INFO_GUARD, accepted - 1][0])
            x = x_plus[:, accepted - 1]
            i += accepted
            if x[2] <= 0:
                return EVENT_BACKWARDS, x, t, first, segs[i], i + 1
        if accepted == info.shape[1]:
            continue
        # The chunk map could not take segment i: integrate it with event location.
        end = _segment_phase(stance, x, segs[i], thetas[i], t_limit - t, trajectory, t_offset + t, index,
                             heel_strike)
        t += end.time
        if end.kind != EVENT_BOUNDARY:
            return end.kind, end.state, t, first, segs[i], i + 1
        previous_height = float(integ.functions.guard(end.state, body, segs[i], swing)[0])
        x = np.array(stance.transition(end.state, body, segs[i], segs[i + 1]), dtype=float).ravel()
        i += 1
        if x[2] <= 0:
            return EVENT_BACKWARDS, x, t, first, segs[i], i + 1
    # The last pivot (the toe, S4): on it until heel strike.
    end = _segment_phase(stance, x, segs[-1], 10.0, t_limit - t, trajectory, t_offset + t, index,
                         heel_strike)
    return end.kind, end.state, t + end.time, first, segs[-1], n_segments + 1


def _accepted_segments(stance: PivotStance, x, x_plus, info, thetas, t: float, t_limit: float,
                       previous_height: float, heel_strike: bool) -> tuple[int, np.ndarray]:
    """How many of the segments the chunk map advanced hold as computed, and the step's
    time at the end of each.

    A segment holds while the walker rolls forward onto a pivot ahead, its end time is
    found (positive, the Newton residual under 1e-12), the step's time limit is not
    reached, and no heel strike falls within it (the swing foot's height crossing zero
    with the foot in front); the first one that does not is integrated by CVODES."""
    starts = np.column_stack([x, x_plus[:, :-1]])
    durations, guard = info[_INFO_TIME], info[_INFO_GUARD]
    heights_before = np.concatenate([[previous_height], guard[0, :-1]])
    strikes = heel_strike & (heights_before > 0) & (guard[0] <= 0) & (guard[1] > stance.min_gap)
    times = np.cumsum(np.concatenate([[t], durations]))[1:]   # summed in order, as the step's clock
    holds = ((starts[2] > 0) & (thetas > starts[0]) & (durations > 0)
             & (np.abs(info[_INFO_RESIDUAL]) < 1e-12) & (info[_INFO_CONTACT][2] > 0) & ~strikes
             & (times < t_limit))
    return (len(holds) if holds.all() else int(np.argmin(holds))), times


def simulate_pivots(problem: Problem, state, steps: int, stance: int | None,
                    settings: SimulationSettings, record: bool, until_change: float | None,
                    lag: int) -> Simulation:
    """`simulate` for `model = "pivots"` (same arguments and result)."""
    model = WalkerModel(problem)
    stance = problem.first_stance if stance is None else stance
    x = np.array(state, dtype=float)
    trajectory = Trajectory() if record else None
    records: list[Step] = []
    t_total = 0.0
    stances = {}

    def result(outcome, message=""):
        return Simulation(problem, tuple(records), outcome, x, stance, trajectory, message)

    for index in range(steps):
        if x[2] <= 0:
            return result(Outcome.FELL_BACKWARDS, "the stance leg starts the step at rest or rotating backwards, "
                          "which the pivot model does not follow (its pivots are crossed forwards only)")
        if stance not in stances:
            stances[stance] = PivotStance(model, stance, settings)
        walker = stances[stance]
        t_limit = settings.max_step_time * walker.integ.tau
        x_start = x.copy()
        if trajectory is not None:
            trajectory.append(t_total, x, stance, 0, index)
        kind, x_end, duration, first, last, used = pivot_step(walker, x, t_limit, trajectory, t_total, index)
        x = x_end
        if kind != EVENT_GUARD:
            outcome = {EVENT_HIP: Outcome.FELL_HIP, None: Outcome.NO_HEEL_STRIKE,
                       EVENT_FAILED: Outcome.INTEGRATION_FAILED}.get(kind, Outcome.FELL_BACKWARDS)
            return result(outcome)
        loss, x = heel_strike_loss(model, stance, x_end, last)
        x[:2] = wrap_angle(x[:2])
        records.append(step_record(model, stance, x_start, x_end, [duration], first, last,
                                   [f"{used} pivots"], impact_loss=loss, x_after=x))
        t_total += duration
        stance = 1 - stance
        if abs(x[0]) >= math.pi / 2:   # the heel strike landed on a leg that lies on the slope
            return result(Outcome.FELL_HIP)
        if settled(records, until_change, lag):
            break
    return result(Outcome.WALKED)


def integrate_stance_pivots(problem: Problem, state, duration: float, stance: int | None = None,
                            settings: SimulationSettings | None = None):
    """Single support of the pivot model for `duration` seconds, no heel strike.

    Returns (state at the end, the pivot segment in contact then, Outcome).
    """
    settings = settings or SimulationSettings()
    model = WalkerModel(problem)
    stance = problem.first_stance if stance is None else stance
    walker = PivotStance(model, stance, settings)
    kind, x, t, _, last, _ = pivot_step(walker, np.array(state, dtype=float), duration, heel_strike=False)
    if kind is None:
        return x, last, Outcome.STOPPED
    return x, last, {EVENT_HIP: Outcome.FELL_HIP}.get(kind, Outcome.FELL_BACKWARDS)
