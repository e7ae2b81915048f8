"""The actuated walker: single support with torques, heel strike with a push-off impulse,
and the work of each (docs/theory/powered-walking.md).

Torques enter Lagrange's equations as generalised forces.  A hip torque tau_h acts on
the swing leg, its reaction on the stance leg: Q = (-tau_h, tau_h), power
tau_h (omega_sw - omega_st).  A torque tau_s on the stance leg (from the ground, or an
upright torso): Q = (tau_s, 0), power tau_s omega_st.  Held constant over an interval,
a torque's work is exactly tau times the change of its angle, so the work of a
piecewise-constant control needs no quadrature.

The push-off impulse P acts at the hip along the trailing leg (from its ground contact
to the hip) immediately before heel strike.  During it the walker is free (the
trailing leg extends, the leading foot is not yet down), so its work is the kinetic
energy it adds to the free walker (hip position and both leg angles, extended mass
matrix M_e): W = P e.v_hip + (P^2 / 2) e^T (M_e^-1)_hip e.  The collision then maps
the momentum linearly, so push and collision compose to `walker.heel_strike` with
the impulse added.
"""

from __future__ import annotations

import functools

import casadi as ca

from gaitopt.hybrid.rk import rk_step
from gaitopt.model.shapes import SEGMENT_SIZE, SegmentKind, foot_geometry
from gaitopt.model.walker import (
    BODY_SIZE,
    HIP_MASS,
    STANCE_COM,
    STANCE_INERTIA,
    STANCE_LENGTH,
    STANCE_MASS,
    SWING_COM,
    SWING_INERTIA,
    SWING_LENGTH,
    SWING_MASS,
    e_y,
    equations_of_motion,
    gravity_vector,
    heel_strike,
    kinematics,
    mechanical_energy,
    point_velocities,
    solve2,
    swap_roles,
    swing_foot_contact,
)

CONTROL_SIZE = 3
"""The inputs of the ODE: hip torque and torque on the stance leg (N m), hip spring
stiffness (N m/rad; its torque -k (theta_sw - theta_st) on the swing leg)."""


@functools.lru_cache(maxsize=None)
def actuated_ode(kind: SegmentKind) -> ca.Function:
    """(x, body, seg, u) -> dx/dt of single support with u = (tau_h, tau_s, k_spring)."""
    x = ca.SX.sym("x", 4)
    body = ca.SX.sym("body", BODY_SIZE)
    seg = ca.SX.sym("seg", SEGMENT_SIZE)
    u = ca.SX.sym("u", CONTROL_SIZE)
    mass_matrix, bias, force = equations_of_motion(x[:2], x[2:], body, seg, kind)
    hip = u[0] - u[2] * (x[1] - x[0])
    generalised = ca.vertcat(u[1] - hip, hip)
    rhs = ca.vertcat(x[2:], solve2(mass_matrix, force + generalised - bias))
    return ca.Function(f"actuated_{kind.value}", [x, body, seg, u], [rhs], ["x", "body", "seg", "u"], ["dx"])


def _ground_force(kind: SegmentKind):
    """(x, body, seg, u, the ground's force on the stance foot along and normal to the slope)
    under the torques u, as SX: the walker's mass times its centre of mass' acceleration,
    less its weight (a torque from the ground is a couple, which adds no force)."""
    x = ca.SX.sym("x", 4)
    body = ca.SX.sym("body", BODY_SIZE)
    seg = ca.SX.sym("seg", SEGMENT_SIZE)
    u = ca.SX.sym("u", CONTROL_SIZE)
    kin = kinematics(x[:2], body, seg)
    masses = (body[HIP_MASS], body[STANCE_MASS], body[SWING_MASS])
    total = masses[0] + masses[1] + masses[2]
    com = (masses[0] * kin.hip + masses[1] * kin.stance_com + masses[2] * kin.swing_com) / total
    com_velocity = ca.jacobian(com, x[:2]) @ x[2:]
    acceleration = ca.jacobian(com_velocity, x) @ actuated_ode(kind)(x, body, seg, u)
    force = total * (acceleration - gravity_vector(body))
    return x, body, seg, u, force[0], force[1]


@functools.lru_cache(maxsize=None)
def actuated_normal_reaction(kind: SegmentKind) -> ca.Function:
    """(x, body, seg, u) -> the ground's force on the stance foot normal to the slope (N)
    under the torques u (`_ground_force`)."""
    x, body, seg, u, _, normal = _ground_force(kind)
    return ca.Function(f"normal_reaction_{kind.value}", [x, body, seg, u], [normal],
                       ["x", "body", "seg", "u"], ["F_normal"])


@functools.lru_cache(maxsize=None)
def actuated_ground_reaction(kind: SegmentKind) -> ca.Function:
    """(x, body, seg, u) -> the ground's force on the stance foot (N), [along the slope,
    normal to it], under the torques u (`_ground_force`): the friction the foot needs is
    |F_t / F_n|."""
    x, body, seg, u, tangential, normal = _ground_force(kind)
    return ca.Function(f"ground_reaction_{kind.value}", [x, body, seg, u], [ca.vertcat(tangential, normal)],
                       ["x", "body", "seg", "u"], ["F"])


@functools.lru_cache(maxsize=None)
def strike_rate(kind: SegmentKind, guard: ca.Function) -> ca.Function:
    """(x, body, seg, swing_foot, u) -> the rate (m/s) at which the swing foot's height
    above the slope (`guard`'s first output) changes under the torques u: negative where
    the foot comes down, as a heel strike must (the simulation's event falls through 0)."""
    x = ca.SX.sym("x", 4)
    body = ca.SX.sym("body", BODY_SIZE)
    seg = ca.SX.sym("seg", SEGMENT_SIZE)
    swing_params = ca.SX.sym("swing_foot", guard.size1_in(3))
    u = ca.SX.sym("u", CONTROL_SIZE)
    height = guard(x, body, seg, swing_params)[0]
    rate = ca.jtimes(height, x, actuated_ode(kind)(x, body, seg, u))
    return ca.Function(f"strike_rate_{kind.value}", [x, body, seg, swing_params, u], [rate],
                       ["x", "body", "seg", "swing_foot", "u"], ["rate"])


@functools.lru_cache(maxsize=None)
def actuated_substeps(kind: SegmentKind, steps: int) -> ca.Function:
    """(x, body, seg, u, T) -> the states after each of the `steps` 8th-order Runge-Kutta
    steps of an interval of duration T with u held (4 x steps; the last column is the
    interval map).  The work of a torque is counted substep by substep from them."""
    ode = actuated_ode(kind)
    x = ca.SX.sym("x", 4)
    body = ca.SX.sym("body", BODY_SIZE)
    seg = ca.SX.sym("seg", SEGMENT_SIZE)
    u = ca.SX.sym("u", CONTROL_SIZE)
    duration = ca.SX.sym("T")
    states, y = [], x
    for _ in range(steps):
        y = rk_step(lambda z: ode(z, body, seg, u), y, duration / steps)
        states.append(y)
    return ca.Function(f"substeps_actuated_{kind.value}_{steps}", [x, body, seg, u, duration],
                       [ca.horzcat(*states)], ["x", "body", "seg", "u", "T"], ["states"])


def push_off_work(x, body, seg, impulse):
    """The work (J) of a push-off `impulse` (N s) along the trailing leg at x; and the
    impulse vector at the hip (slope frame)."""
    kin = kinematics(x[:2], body, seg)
    along = kin.hip - ca.vertcat(kin.contact_arc, 0)
    direction = along / ca.norm_2(along)
    v_hip = point_velocities(x, body, seg)[0]
    # The free walker: hip position (X, Y) and both leg angles.
    free = ca.SX.sym("free", 4)
    hip = free[:2]
    stance_com = hip - (body[STANCE_LENGTH] - body[STANCE_COM]) * e_y(free[2])
    swing_com = hip - (body[SWING_LENGTH] - body[SWING_COM]) * e_y(free[3])
    mass = ca.diag(ca.vertcat(0, 0, body[STANCE_INERTIA], body[SWING_INERTIA]))
    for m, point in ((body[HIP_MASS], hip), (body[STANCE_MASS], stance_com), (body[SWING_MASS], swing_com)):
        jac = ca.jacobian(point, free)
        mass += m * jac.T @ jac
    mass = ca.substitute(mass, free, ca.vertcat(kin.hip, x[0], x[1]))
    kick = ca.vertcat(direction, 0, 0)
    response = ca.solve(mass, kick)
    work = impulse * ca.dot(direction, v_hip) + 0.5 * impulse**2 * ca.dot(kick, response)
    return work, impulse * direction


@functools.lru_cache(maxsize=None)
def powered_heel_strike(stance_structure: tuple, swing_structure: tuple) -> ca.Function:
    """(x, body, seg, swing_foot, P) -> (x+, push-off work, collision loss, seg+, ground
    impulses): heel strike at x preceded by the push-off impulse P (N s) along the trailing
    leg.  The collision loss is the kinetic energy the collision takes, after the push (J).
    The ground impulses (slope frame, N s: tangential and normal rows; the leading foot's
    column, then the trailing foot's) are those of the linear-momentum balance: the trailing
    foot's is the push, the leading foot's the rest of the momentum's change, the trailing
    foot leaving without one of its own (assumption A2)."""
    swing = foot_geometry(swing_structure)
    x = ca.SX.sym("x", 4)
    body = ca.SX.sym("body", BODY_SIZE)
    seg = ca.SX.sym("seg", SEGMENT_SIZE)
    swing_params = ca.SX.sym("swing_foot", swing.n_params)
    impulse = ca.SX.sym("P")
    _, seg_sw, _, _ = swing_foot_contact(x[:2], body, seg, swing, swing_params)
    work, hip_impulse = push_off_work(x, body, seg, impulse)
    x_plus = heel_strike(x, body, seg, seg_sw, hip_impulse)
    # Kinetic energies (gravity set to 0): the ground origin moves with the new contact.
    weightless = ca.vertcat(0, body[1:])
    before = mechanical_energy(x[:2], x[2:], weightless, seg)
    after = mechanical_energy(x_plus[:2], x_plus[2:], swap_roles(weightless), seg_sw)
    loss = before + work - after
    leading = linear_momentum(x_plus, swap_roles(body), seg_sw) - linear_momentum(x, body, seg) - hip_impulse
    return ca.Function("powered_heel_strike", [x, body, seg, swing_params, impulse],
                       [x_plus, work, loss, seg_sw, ca.horzcat(leading, hip_impulse)],
                       ["x", "body", "seg", "swing_foot", "P"],
                       ["x_plus", "work", "collision_loss", "seg_plus", "ground_impulses"])


def linear_momentum(x, body, seg):
    """The walker's linear momentum (slope frame, kg m/s) at x on the stance segment."""
    v_hip, v_stance, v_swing = point_velocities(x, body, seg)
    return body[HIP_MASS] * v_hip + body[STANCE_MASS] * v_stance + body[SWING_MASS] * v_swing
