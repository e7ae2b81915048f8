"""Legs with rotational inertia, checked against uniform rods built from point masses.

A uniform rod of mass m and length L (centre of mass L/2, I = m L^2 / 12 about it)
has the same mass, centre of mass and moment of inertia as two point masses m/2 at
L/2 +- L/(2 sqrt 3) from its end: 2 (m/2) (L / (2 sqrt 3))^2 = m L^2 / 12.  For a rigid
planar body those three numbers fix the kinetic energy and every impulse response,
so the five-point-mass walker written below (hip mass plus two masses per leg, no
inertia anywhere) is dynamically the rod-legged walker, derived without gaitopt:
* single support by Lagrange's equations of the five positions (CasADi only
  differentiates the expressions written here), point feet and an arc foot rolling
  without slip (centre at (X0 + R theta, R), ankle = centre - R e_y(theta)) or
  pivoting on an end of its arc;
* heel strike by the bordered impulse-momentum system in extended coordinates.
Then: the pivot model's rigid transition conserves the angular momenta (spin
-I dtheta/dt included), and the leg inertia reaches the periodic-gait solver.
"""

import math

import casadi as ca
import numpy as np
import pytest

from gaitopt.hybrid.pivots import transition_function
from gaitopt.hybrid.simulation import simulate
from gaitopt.model.keys import PivotImpact
from gaitopt.model.problem import load, loads
from gaitopt.model.shapes import SegmentKind
from gaitopt.model.walker import WalkerModel, equations_of_motion
from gaitopt.periodic.orbit import solve

D = 1 / (2 * math.sqrt(3))           # the rod's point masses sit at L (1/2 +- D) from the ankle
HIP_MASS, GRAVITY, SLOPE_DEG = 10.0, 9.81, 3.0
ARC = (0.3, 0.05, 0.12)              # radius, hindfoot arc, forefoot arc (m)
FEET = {"point": 'kind = "point"',
        "arc": 'kind = "arc"\nradius = {}\nhindfoot_arc = {}\nforefoot_arc = {}'.format(*ARC)}
EQUAL = {"a": (5.0, 1.0), "b": (5.0, 1.0)}     # (mass, length) of each rod leg
UNEQUAL = {"a": (5.0, 1.0), "b": (3.5, 0.98)}  # different legs: a stance/swing mix-up shows


def rod_walker(foot: str, rods: dict):
    """A compass-gait walker with uniform-rod legs: com L/2, inertia m L^2 / 12."""
    text = f"slope_deg = {SLOPE_DEG}\nhip_mass = {HIP_MASS}\ngravity = {GRAVITY}\n"
    for name, (m, length) in rods.items():
        text += (f"[legs.{name}]\nmass = {m!r}\nlength = {length!r}\ncom_from_ankle = {length / 2!r}\n"
                 f"inertia = {m * length**2 / 12!r}\n[legs.{name}.foot]\n{FEET[foot]}\n")
    return loads(text)


def ey(t):
    return ca.vertcat(ca.sin(t), ca.cos(t))


def arc_point(ankle, t, alpha):
    """The arc foot's material point that is lowest when the leg stands at angle alpha
    (its centre is R above the ankle on the leg axis; the foot turns with the leg)."""
    radius = ARC[0]
    return ankle + radius * ey(t) - radius * ey(t - alpha)


def contact_angle(theta):
    """Material angle of the arc point touching the slope at leg angle theta: the point
    R cos(theta) - R cos(theta - alpha) above the ankle is lowest for alpha nearest
    theta within the arc, which spans -hindfoot / R .. forefoot / R."""
    radius, hind, fore = ARC
    return float(np.clip(theta, -hind / radius, fore / radius))


def stance_ankle(t, foot, theta):
    """Stance ankle (slope frame) as a function of the symbol t, for the contact at the
    numeric angle theta: fixed (point foot), rolling on the arc, or pivoting on an end."""
    if foot == "point":
        return ca.DM.zeros(2)
    radius, alpha = ARC[0], contact_angle(theta)
    if alpha == theta:   # rolling without slip: the centre advances R per radian
        return ca.vertcat(radius * t, radius) - radius * ey(t)
    return -radius * ey(t) + radius * ey(t - alpha)   # the arc's end held at the origin


def point_masses(q, foot, rods, stance, theta):
    """(mass, position) of the five point masses, stance leg `stance` (0: a, 1: b)."""
    (m_st, l_st), (m_sw, l_sw) = (rods[n] for n in (("a", "b") if stance == 0 else ("b", "a")))
    ankle = stance_ankle(q[0], foot, theta)
    hip = ankle + l_st * ey(q[0])
    masses = [(HIP_MASS, hip)]
    for s in (1, -1):
        masses.append((m_st / 2, ankle + l_st * (0.5 + s * D) * ey(q[0])))
        masses.append((m_sw / 2, hip - l_sw * (0.5 - s * D) * ey(q[1])))
    return masses, hip


def lagrange_reference(x, foot, rods, stance):
    """M, h, Q of d/dt dL/ddq - dL/dq = 0, L = T - V of the five point masses."""
    q, dq = ca.SX.sym("q", 2), ca.SX.sym("dq", 2)
    masses, _ = point_masses(q, foot, rods, stance, x[0])
    slope = math.radians(SLOPE_DEG)
    grav = GRAVITY * ca.vertcat(math.sin(slope), -math.cos(slope))
    kinetic = sum(0.5 * m * ca.sumsqr(ca.jtimes(p, q, dq)) for m, p in masses)
    potential = -sum(m * ca.dot(grav, p) for m, p in masses)
    momentum = ca.gradient(kinetic, dq)
    out = [ca.jacobian(momentum, dq), ca.jacobian(momentum, q) @ dq - ca.gradient(kinetic, q),
           -ca.gradient(potential, q)]
    return [np.array(v, dtype=float) for v in ca.Function("ref", [q, dq], out)(x[:2], x[2:])]


def assert_close(got, want, rel):
    got, want = np.asarray(got, dtype=float).ravel(), np.asarray(want, dtype=float).ravel()
    assert np.max(np.abs(got - want)) <= rel * np.max(np.abs(want)), (got, want)


@pytest.mark.parametrize("foot", ["point", "arc"])
@pytest.mark.parametrize("stance", [0, 1])
def test_single_support_equals_five_point_masses(foot, stance):
    """gaitopt's M, h, Q and dx/dt for rod legs against the five-point-mass Lagrangian.

    States are drawn over the arc foot's heel pivot, arc and toe pivot (the arc spans
    -0.167 .. 0.4 rad).  Measured: M, Q, dx/dt within ~1e-15 relative, h within 4e-14
    (its Coriolis terms cancel partly); 1e-12 leaves room for other platforms."""
    model = WalkerModel(rod_walker(foot, UNEQUAL))
    f, body, phases = model.functions(stance), model.body(stance), model.phases(stance)
    x_sym, b_sym, s_sym = ca.SX.sym("x", 4), ca.SX.sym("body", 11), ca.SX.sym("seg", 5)
    compact = {kind: ca.Function("eom", [x_sym, b_sym, s_sym],
                                 list(equations_of_motion(x_sym[:2], x_sym[2:], b_sym, s_sym, kind)))
               for kind in set(phases.kinds)}
    rng = np.random.default_rng(11 + stance)
    seen = set()
    for _ in range(30):
        x = rng.uniform(-1, 1, 4) * [0.55, 0.6, 3, 3]
        k = phases.index(x[0])
        seen.add(k)
        want = lagrange_reference(x, foot, UNEQUAL, stance)
        for got, expected in zip(compact[phases.kinds[k]](x, body, phases.segments[k]), want):
            assert_close(got, expected, 1e-12)
        # The right-hand side M^-1 (Q - h), for the phase's own kind and for the general one.
        accel = np.linalg.solve(want[0], want[2] - want[1])
        for kind in (phases.kinds[k], SegmentKind.GENERAL):
            dx = np.array(f.ode[kind](x, body, phases.segments[k]), dtype=float).ravel()
            assert_close(dx[:2], x[2:], 1e-15)
            assert_close(dx[2:], accel, 1e-12)
    assert seen == set(range(phases.count))   # every phase of the foot was tested


def bordered_heel_strike(x, foot, rods, stance):
    """Post-impact (omega_new_stance, omega_new_swing) of the five point masses.

    q_e = (X_H, Y_H, theta_A, theta_B), A the old stance leg, B striking at its lowest
    material point c; [[M_e, -J_c^T], [J_c, 0]] [dq_e+; P] = [M_e dq_e-; 0], the old
    stance foot free.  Also returns the height of c above the slope."""
    (m_a, l_a), (m_b, l_b) = (rods[n] for n in (("a", "b") if stance == 0 else ("b", "a")))
    qe = ca.SX.sym("qe", 4)
    hip, th_a, th_b = qe[:2], qe[2], qe[3]
    points = [(HIP_MASS, hip)]
    for s in (1, -1):
        points.append((m_a / 2, hip - l_a * (0.5 - s * D) * ey(th_a)))
        points.append((m_b / 2, hip - l_b * (0.5 - s * D) * ey(th_b)))
    ankle_b = hip - l_b * ey(th_b)
    contact = ankle_b if foot == "point" else arc_point(ankle_b, th_b, contact_angle(x[1]))
    m_e = sum(m * ca.jacobian(p, qe).T @ ca.jacobian(p, qe) for m, p in points)
    # Pre-impact hip velocity and position from the single-support kinematics of leg A.
    t = ca.SX.sym("t")
    hip_ss = stance_ankle(t, foot, x[0]) + l_a * ey(t)
    hip_pos, hip_rate = (np.array(v, dtype=float).ravel() for v in
                         ca.Function("hip", [t], [hip_ss, ca.jacobian(hip_ss, t)])(x[0]))
    at = np.r_[hip_pos, x[0], x[1]]
    m_e, j_c, c = (np.array(v, dtype=float) for v in
                   ca.Function("e", [qe], [m_e, ca.jacobian(contact, qe), contact])(at))
    dq_minus = np.r_[hip_rate * x[2], x[2], x[3]]
    system = np.block([[m_e, -j_c.T], [j_c, np.zeros((2, 2))]])
    dq_plus = np.linalg.solve(system, np.r_[m_e @ dq_minus, 0, 0])[:4]
    return dq_plus[3], dq_plus[2], float(c[1, 0])


def constructed_heel_strike(foot, rods, theta_st):
    """A pre-impact state with the swing foot on the slope (bisection on the reference's
    own height of the lowest point), rates chosen freely."""
    lo, hi = -0.6, -0.01   # the foot is above the slope at lo, below it at hi
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        height = bordered_heel_strike([theta_st, mid, 1.3, 0.9], foot, rods, 0)[2]
        lo, hi = (mid, hi) if height > 0 else (lo, mid)
    return np.array([theta_st, 0.5 * (lo + hi), 1.3, 0.9]), 0


@pytest.mark.parametrize("foot", ["point", "arc"])
@pytest.mark.parametrize("source", ["simulated", "constructed"])
def test_heel_strike_equals_bordered_impulse_system(foot, source):
    """The impact map against the five-point-mass impulse balance (measured <= 1e-15).

    simulated: equal rods, the first heel strike of a walk from the default start (for
    the arc foot the stance foot is then on its toe, the swing foot strikes its heel);
    constructed: unequal rods, stance on the arc at 0.27 rad, striking on the arc."""
    rods = EQUAL if source == "simulated" else UNEQUAL
    p = rod_walker(foot, rods)
    model = WalkerModel(p)
    if source == "simulated":
        run = simulate(p, None, 2)
        assert run.steps, run.outcome
        x = np.array(run.steps[0].state_end)
        stance = [leg.name for leg in p.legs].index(run.steps[0].stance_leg)
    else:
        x, stance = constructed_heel_strike(foot, rods, 0.27 if foot == "arc" else 0.25)
    w_stance, w_swing, height = bordered_heel_strike(x, foot, rods, stance)
    assert abs(height) < 1e-11   # a heel strike in the reference's own kinematics too
    f, phases = model.functions(stance), model.phases(stance)
    seg = phases.segments[phases.index(x[0])]
    x_plus, _ = f.impact(x, model.body(stance), seg, model.foot(1 - stance))
    x_plus = np.array(x_plus, dtype=float).ravel()
    assert x_plus[:2] == pytest.approx([x[1], x[0]], abs=0)
    assert_close(x_plus[2:], [w_stance, w_swing], 1e-12)


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


@pytest.mark.parametrize("impact", [PivotImpact.RIGID, PivotImpact.THESIS])
def test_pivot_transition_conserves_angular_momenta(impact):
    """RIGID: both momenta below are conserved.  THESIS (assumption A4): the swing rate is
    kept and the whole walker's momentum about b alone is conserved.  Rod legs on the arc foot's pivots a (0.05 rad) -> b (0.15 rad along the arc).

    Independent rigid-body kinematics: before, the stance leg turns about a; after,
    about b; the swing leg turns about the hip.  Angular momentum, orbital plus spin
    -I dtheta/dt (clockwise-positive angles): the whole walker's about b and the swing
    leg's about the hip are conserved (the impulses pass through b and the hip)."""
    p = rod_walker("arc", UNEQUAL)
    model = WalkerModel(p)
    body = model.body(0)
    (m_st, l_st), (m_sw, l_sw) = UNEQUAL["a"], UNEQUAL["b"]
    i_st, i_sw = m_st * l_st**2 / 12, m_sw * l_sw**2 / 12
    radius = ARC[0]

    def shank(alpha):   # the arc's material point alpha in the shank frame
        return np.array([radius * math.sin(alpha), radius * (1 - math.cos(alpha))])

    alpha_a, alpha_b = 0.05, 0.15
    chord = shank(alpha_b) - shank(alpha_a)
    theta = math.atan2(chord[1], chord[0])     # b touches when the chord lies on the slope
    seg_a = np.r_[shank(alpha_a), 0, 0, 0.0]
    seg_b = np.r_[shank(alpha_b), 0, 0, np.hypot(*chord)]
    x = np.array([theta, -0.25, 1.4, 0.6])
    x_plus = np.array(transition_function(impact)(x, body, seg_a, seg_b), dtype=float).ravel()
    assert x_plus[:2] == pytest.approx(x[:2], abs=0)

    def num(v):
        return np.array(ca.evalf(v), dtype=float).ravel()

    ankle = num(-radius * ey(theta) + radius * ey(theta - alpha_a))   # a at the origin
    hip = ankle + l_st * num(ey(theta))
    com_st, com_sw = ankle + l_st / 2 * num(ey(theta)), hip - l_sw / 2 * num(ey(x[1]))
    at_a, at_b = num(arc_point(ankle, theta, alpha_a)), num(arc_point(ankle, theta, alpha_b))
    assert abs(at_b[1]) < 1e-15 and np.abs(at_a).max() < 1e-15   # both pivots on the slope

    def turn(rate, r):  # velocity of a point at r from the centre of a clockwise turn
        return rate * np.array([r[1], -r[0]])

    def momenta(rates, pivot):
        v_hip = turn(rates[0], hip - pivot)
        orbital = [(HIP_MASS, hip, v_hip), (m_st, com_st, turn(rates[0], com_st - pivot)),
                   (m_sw, com_sw, v_hip + turn(rates[1], com_sw - hip))]
        whole = sum(m * cross(r - at_b, v) for m, r, v in orbital) - i_st * rates[0] - i_sw * rates[1]
        swing = m_sw * cross(com_sw - hip, orbital[2][2]) - i_sw * rates[1]
        return np.array([whole, swing])

    before, after = momenta(x[2:], at_a), momenta(x_plus[2:], at_b)
    if impact is PivotImpact.RIGID:
        assert_close(after, before, 1e-13)
        # Not trivially so: the transition changes the rates.
        assert np.all(np.abs(x_plus[2:] - x[2:]) > 1e-3 * np.abs(x[2:]))
    else:
        assert_close(after[:1], before[:1], 1e-13)
        assert x_plus[3] == x[3] and abs(x_plus[2] - x[2]) > 1e-3 * abs(x[2])


def test_inertia_reaches_the_periodic_gait():
    """goswami with leg.inertia 1e-14 kg m^2 gives the inertia-0 gait to 1e-10 (the
    difference is O(1e-14); measured ~5e-15); 0.1 kg m^2 (2 % of m L^2) moves the step
    period by ~6 % (the 1e-4 bound is far below that).  (At 10 % of m L^2 the solver
    lands on another, unstable period-1 branch, so the same-branch 2 % is used.)
    attractor=None: only the periodic gait is needed, not the judgement of the walk."""
    base = load("goswami")
    gaits = {i: solve(base.with_values({"leg.inertia": i}), attractor=None) for i in (0.0, 1e-14, 0.1)}
    assert all(g.converged for g in gaits.values()), [g.reason for g in gaits.values()]
    zero, tiny, moderate = gaits[0.0], gaits[1e-14], gaits[0.1]
    assert tiny.step_period == pytest.approx(zero.step_period, rel=1e-10)
    assert np.max(np.abs(tiny.state0 - zero.state0)) < 1e-10
    assert abs(moderate.step_period / zero.step_period - 1) > 1e-4
