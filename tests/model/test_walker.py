"""The symbolic walker: equations of motion, energy, impact, ground reaction.

Each test checks a physical fact that the derivation did not use, or compares
with an independently written formula:
* point feet against the compass-gait equations of Goswami et al. (1998),
  written out by hand below (thesis eq 3.32-3.34 with a_vs = a, l_vs = l);
* energy constant in single support (a conservative system);
* through heel strike, angular momentum about the new contact point (whole
  walker) and of the old stance leg about the hip (the impulses pass through
  those points);
* the impact map against a 50-digit solve of the full bordered impulse system
  in extended coordinates (mpmath), down to leg masses 1e-9 of the hip mass,
  and against its analytic limit for the simplest walking model
  (Garcia et al. 1998: dtheta_st+ = cos(d) dtheta_st-, dtheta_sw+ = cos(d)^2 dtheta_st-);
* the rolling disk's ground reaction: exactly m g cos(phi) normal, no friction.
"""

import math

import casadi as ca
import mpmath
import numpy as np
import pytest

from gaitopt.hybrid.simulation import integrate_stance, simulate
from gaitopt.model.problem import loads
from gaitopt.model.shapes import SegmentKind, segment_contact
from gaitopt.model.walker import WalkerModel

WALKER = """
slope_deg = {slope}
hip_mass = {hip_mass}
gravity = {gravity}
[legs.a]
mass = {m_a}
length = {l_a}
com_from_ankle = {a_a}
inertia = {i_a}
[legs.a.foot]
{foot_a}
[legs.b]
mass = {m_b}
length = {l_b}
com_from_ankle = {a_b}
inertia = {i_b}
[legs.b.foot]
{foot_b}
"""

POINT = 'kind = "point"'
ROLLOVER = ('kind = "rollover"\nhindfoot_gain = 0.5\nforefoot_gain = 0.9\nhindfoot_length = 0.08\n'
            'forefoot_length = 0.14\nmidfoot_length = 0.02\nmidfoot_gain = 1.0\nmidfoot_vertex_offset = 0.003')
PARABOLA = 'kind = "parabola"\ngain = 1.5\nvertex_offset = 0.01\nhindfoot_arc = 0.03\nforefoot_arc = 0.14'
ARC = 'kind = "arc"\nradius = 0.3\nhindfoot_arc = 0.05\nforefoot_arc = 0.12'
FEET = {"point": POINT, "rollover": ROLLOVER, "parabola": PARABOLA, "arc": ARC}


def walker(foot_a=POINT, foot_b=None, **kw):
    values = dict(slope=3.0, hip_mass=10.0, gravity=9.81, m_a=5.0, l_a=1.0, a_a=0.5,
                  m_b=5.0, l_b=1.0, a_b=0.5, i_a=0.0, i_b=0.0, foot_a=foot_a, foot_b=foot_b or foot_a)
    values.update(kw)
    return loads(WALKER.format(**values))


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def test_point_feet_match_goswami_equations():
    """M q'' + C(q, q') q' + K(q) = 0 in the thesis' form, here in the slope frame.

    With psi = theta + phi the angle from the vertical, Goswami's compass gait is
    M = [[m_H l^2 + m a^2 + m l^2, -m l b cos(t1 - t2)], [., m b^2]],
    C q' = [-m l b sin(t1 - t2) t2'^2, m l b sin(t1 - t2) t1'^2],
    K = [-(m_H l + m a + m l) g sin(psi1), m b g sin(psi2)].
    """
    p = walker(POINT, hip_mass=10.0, m_a=5.0, m_b=5.0, a_a=0.3, a_b=0.3, l_a=0.8, l_b=0.8)
    model = WalkerModel(p)
    f, body, seg = model.functions(0), model.body(0), model.phases(0).segments[0]
    m_h, m, l, a = 10.0, 5.0, 0.8, 0.3
    b, g, phi = l - a, 9.81, p.slope
    rng = np.random.default_rng(1)
    for _ in range(20):
        t1, t2, w1, w2 = rng.uniform(-0.6, 0.6, 4) * [1, 1, 3, 3]
        mass = np.array([[m_h * l**2 + m * a**2 + m * l**2, -m * l * b * math.cos(t1 - t2)],
                         [-m * l * b * math.cos(t1 - t2), m * b**2]])
        coriolis = np.array([-m * l * b * math.sin(t1 - t2) * w2**2, m * l * b * math.sin(t1 - t2) * w1**2])
        gravity = np.array([-(m_h * l + m * a + m * l) * g * math.sin(t1 + phi), m * b * g * math.sin(t2 + phi)])
        expected = np.linalg.solve(mass, -coriolis - gravity)
        got = np.array(f.ode[SegmentKind.PIVOT]([t1, t2, w1, w2], body, seg), dtype=float).ravel()
        assert got[:2] == pytest.approx([w1, w2], abs=1e-15)
        assert got[2:] == pytest.approx(expected, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("kind", list(FEET))
@pytest.mark.parametrize("legs", ["equal", "unequal", "with inertia"])
def test_energy_is_constant_in_single_support(kind, legs):
    """Over a whole stance rolled from heel pivot to toe pivot, all phases crossed."""
    unequal = {"equal": {}, "unequal": dict(m_b=3.0, a_b=0.62, l_b=0.95),
               "with inertia": dict(m_b=3.0, a_b=0.62, l_b=0.95, i_a=0.35, i_b=0.12)}[legs]
    p = walker(FEET[kind], **unequal)
    model = WalkerModel(p)
    f, body, phases = model.functions(0), model.body(0), model.phases(0)
    start = [-0.45, 0.3, 2.2, -0.8]
    trajectory, _ = integrate_stance(p, start, 0.6, stance=0)
    phases_seen = set(trajectory.phase)
    assert len(phases_seen) == phases.count  # heel pivot ... toe pivot all visited
    energies = np.array([float(f.energy(x, body, phases.segments[k]))
                         for x, k in zip(trajectory.state, trajectory.phase)])
    kinetic_scale = float(f.energy(start, body, phases.segments[0])) - float(
        f.energy([start[0], start[1], 0, 0], body, phases.segments[0]))
    # CVODES at rtol = atol = 1e-12: drift of a few 1e-11 of the kinetic energy.
    assert np.ptp(energies) < 1e-10 * kinetic_scale


def heel_strike_cases():
    for kind in FEET:
        yield kind, "equal", {}
        yield kind, "unequal", dict(m_b=3.5, a_b=0.65)
        yield kind, "with inertia", dict(m_b=3.5, a_b=0.65, i_a=0.3, i_b=0.1)


@pytest.mark.parametrize("kind, legs, unequal", list(heel_strike_cases()))
def test_impact_conserves_angular_momenta(kind, legs, unequal):
    """At a real heel strike of a simulated step: the whole walker's about the new contact
    and the old stance leg's about the hip, each leg's spin about its centre of mass
    included (-I dtheta/dt: the leg angles grow clockwise)."""
    p = walker(FEET[kind], slope=2.0, **unequal)
    model = WalkerModel(p)
    run = simulate(p, None, 2)
    assert len(run.steps) >= 1, run.outcome
    step = run.steps[0]
    stance = [leg.name for leg in p.legs].index(step.stance_leg)
    f, body = model.functions(stance), model.body(stance)
    phases, swing_foot = model.phases(stance), model.foot(1 - stance)
    x_minus = np.array(step.state_end)
    seg_minus = phases.segments[phases.index(x_minus[0])]
    x_plus, seg_plus = f.impact(x_minus, body, seg_minus, swing_foot)
    post = model.functions(1 - stance)
    body_plus = model.body(1 - stance)

    points = np.array(f.points(x_minus, body, seg_minus), dtype=float)
    v_minus = np.array(f.velocities(x_minus, body, seg_minus), dtype=float)
    v_plus_post = np.array(post.velocities(x_plus, body_plus, seg_plus), dtype=float)
    # After the swap: columns are hip, new stance (leg B), new swing (leg A).
    v_plus = v_plus_post[:, [0, 2, 1]]
    guard = np.array(f.guard(x_minus, body, seg_minus, swing_foot), dtype=float).ravel()
    contact = np.array([guard[2], guard[0]])
    assert abs(guard[0]) < 1e-11  # the swing foot is on the slope
    hip, com_a, com_b = points[:, 1], points[:, 2], points[:, 3]
    masses = [body[2], body[3], body[6]]
    positions = [hip, com_a, com_b]
    inertia_a, inertia_b = body[9], body[10]
    rates_minus = (x_minus[2], x_minus[3])                       # legs A, B before
    rates_plus = (float(x_plus[3]), float(x_plus[2]))            # leg A swings, leg B stands after

    def about_contact(v, rates):
        return (sum(m * cross(r - contact, v[:, i]) for i, (m, r) in enumerate(zip(masses, positions)))
                - inertia_a * rates[0] - inertia_b * rates[1])

    scale = sum(m * np.linalg.norm(r - contact) * np.linalg.norm(v_minus[:, i])
                for i, (m, r) in enumerate(zip(masses, positions)))
    scale += (inertia_a + inertia_b) * np.max(np.abs(rates_minus))
    assert about_contact(v_plus, rates_plus) == pytest.approx(about_contact(v_minus, rates_minus), abs=1e-13 * scale)
    leg_a = masses[1] * cross(com_a - hip, v_minus[:, 1]) - inertia_a * rates_minus[0]
    leg_a_plus = masses[1] * cross(com_a - hip, v_plus[:, 1]) - inertia_a * rates_plus[0]
    scale_a = (masses[1] * np.linalg.norm(com_a - hip) * (np.linalg.norm(v_minus[:, 1]) + np.linalg.norm(v_minus[:, 0]))
               + inertia_a * abs(rates_minus[0]))
    assert leg_a_plus == pytest.approx(leg_a, abs=1e-13 * scale_a)
    # The new stance foot's material contact point is at rest after impact.
    c_star = np.array(segment_contact(ca.DM(np.array(seg_plus).ravel()), float(x_plus[0]))[:2], dtype=float).ravel()
    th = float(x_plus[0])
    ex, ey = np.array([math.cos(th), -math.sin(th)]), np.array([math.sin(th), math.cos(th)])
    # Velocity of that foot point: hip velocity plus the leg's rotation about the
    # hip (angle theta increases clockwise, so omega x r = omega (r_y, -r_x)).
    omega = float(x_plus[2])
    r_point = -body_plus[4] * ey + c_star[0] * ex + c_star[1] * ey
    point_velocity = v_plus_post[:, 0] + omega * np.array([r_point[1], -r_point[0]])
    assert np.linalg.norm(point_velocity) < 1e-13 * np.linalg.norm(v_minus[:, 0])


def bordered_impact(theta_a, theta_b, w_a, w_b, v_hip, masses, lengths, coms, c_star, digits=50):
    """Reference: the bordered impulse system in extended coordinates, in mpmath.

    q_e = (X_H, Y_H, theta_A, theta_B); leg A is the old stance leg, leg B
    strikes at its material point c_star (shank frame).  Solves
    [[M_e, -J_c^T], [J_c, 0]] [dq_e+; impulse] = [M_e dq_e-; 0].
    """
    mp = mpmath.mp
    mp.dps = digits
    m_h, m_a, m_b = (mpmath.mpf(v) for v in masses)
    l_a, l_b = (mpmath.mpf(v) for v in lengths)
    a_a, a_b = (mpmath.mpf(v) for v in coms)
    ta, tb = mpmath.mpf(theta_a), mpmath.mpf(theta_b)
    cx, cy = (mpmath.mpf(v) for v in c_star)

    def ey(t):
        return mpmath.matrix([mpmath.sin(t), mpmath.cos(t)])

    def dey(t):
        return mpmath.matrix([mpmath.cos(t), -mpmath.sin(t)])

    def dex(t):
        return mpmath.matrix([-mpmath.sin(t), -mpmath.cos(t)])

    def jac(column_a, column_b):
        j = mpmath.zeros(2, 4)
        j[0, 0] = j[1, 1] = 1
        for r in range(2):
            j[r, 2], j[r, 3] = column_a[r], column_b[r]
        return j

    zero = mpmath.matrix([0, 0])
    j_hip = jac(zero, zero)
    j_a = jac(-(l_a - a_a) * dey(ta), zero)
    j_b = jac(zero, -(l_b - a_b) * dey(tb))
    j_c = jac(zero, -l_b * dey(tb) + cx * dex(tb) + cy * dey(tb))
    m_e = m_h * j_hip.T * j_hip + m_a * j_a.T * j_a + m_b * j_b.T * j_b
    system = mpmath.zeros(6, 6)
    for r in range(4):
        for c in range(4):
            system[r, c] = m_e[r, c]
        for c in range(2):
            system[r, 4 + c] = -j_c[c, r]
            system[4 + c, r] = j_c[c, r]
    dq_minus = mpmath.matrix([mpmath.mpf(v_hip[0]), mpmath.mpf(v_hip[1]), mpmath.mpf(w_a), mpmath.mpf(w_b)])
    rhs = mpmath.zeros(6, 1)
    momentum = m_e * dq_minus
    for r in range(4):
        rhs[r] = momentum[r]
    solution = mpmath.lu_solve(system, rhs)
    return float(solution[3]), float(solution[2])  # new stance (B), new swing (A)


@pytest.mark.parametrize("kind", ["point", "parabola"])
@pytest.mark.parametrize("leg_ratio", [1e-2, 1e-4, 1e-6, 1e-9])
def test_impact_matches_bordered_system_for_light_legs(kind, leg_ratio):
    """Full relative accuracy in both post-impact rates, also for 1e-9 leg masses."""
    hip_mass = 10.0
    p = walker(FEET[kind], hip_mass=hip_mass, m_a=leg_ratio * hip_mass, m_b=0.7 * leg_ratio * hip_mass,
               a_a=0.0, a_b=0.2, slope=1.0)
    model = WalkerModel(p)
    f, body = model.functions(0), model.body(0)
    phases, swing_foot = model.phases(0), model.foot(1)
    # A heel-strike configuration: choose theta_st, find theta_sw with the swing foot on the slope.
    theta_st = 0.21
    seg = phases.segments[phases.index(theta_st)]
    lo, hi = -0.6, -0.05
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        height = float(f.guard([theta_st, mid, 0, 0], body, seg, swing_foot)[0])
        lo, hi = (mid, hi) if height < 0 else (lo, mid)
    x_minus = np.array([theta_st, 0.5 * (lo + hi), 1.3, 0.9])
    x_plus, seg_plus = f.impact(x_minus, body, seg, swing_foot)
    x_plus = np.array(x_plus, dtype=float).ravel()
    c_star = np.array(segment_contact(ca.DM(np.array(seg_plus).ravel()), x_minus[1])[:2], dtype=float).ravel()
    v_hip = np.array(f.velocities(x_minus, body, seg), dtype=float)[:, 0]
    w_stance, w_swing = bordered_impact(x_minus[0], x_minus[1], x_minus[2], x_minus[3], v_hip,
                                        (body[2], body[3], body[6]), (body[4], body[7]), (body[5], body[8]),
                                        c_star)
    assert x_plus[2] == pytest.approx(w_stance, rel=1e-13)
    assert x_plus[3] == pytest.approx(w_swing, rel=1e-12)
    if kind == "point":
        # Simplest-walking-model limit (Garcia et al. 1998), here to O(leg mass ratio).
        d = x_minus[0] - x_minus[1]
        assert x_plus[2] == pytest.approx(math.cos(d) * x_minus[2], rel=10 * leg_ratio)


def test_rolling_disk_ground_reaction_is_weight_normal():
    """Point mass at the centre of a rolling disk: F_n = m g cos(phi), F_t = 0 (no friction needed)."""
    p = walker(ARC.replace("radius = 0.3", "radius = 10.0").replace("0.05", "7.0").replace("0.12", "7.0"),
               l_a=10.0, l_b=10.0, a_a=5.0, a_b=5.0, hip_mass=1.0, m_a=1e-12, m_b=1e-12, slope=4.0)
    model = WalkerModel(p)
    f, body, phases = model.functions(0), model.body(0), model.phases(0)
    for theta, rate in ((0.0, 0.0), (0.2, 0.1), (-0.1, 0.3)):
        x = [theta, 0.0, rate, 0.0]
        grf = np.array(f.ground_reaction(x, body, phases.segments[phases.index(theta)]), dtype=float).ravel()
        assert grf[0] == pytest.approx(0.0, abs=1e-10)
        assert grf[1] == pytest.approx(9.81 * math.cos(p.slope), rel=1e-10)
        # world frame: the normal force m g cos(phi) tilted by the slope
        assert grf[2] == pytest.approx(9.81 * math.cos(p.slope) * math.sin(p.slope), rel=1e-10)
        assert grf[3] == pytest.approx(9.81 * math.cos(p.slope) ** 2, rel=1e-10)


@pytest.mark.parametrize("kind", ["point", "rollover"])
@pytest.mark.parametrize("inertia", [0.0, 0.2])
def test_ground_reaction_is_total_mass_times_com_acceleration(kind, inertia):
    """F = m_tot (a_com - g), with a_com checked by differencing the COM velocity along the
    flow (legs' spin changes the flow, not the linear momentum)."""
    p = walker(FEET[kind], i_a=inertia, i_b=inertia / 2)
    model = WalkerModel(p)
    f, body, phases = model.functions(0), model.body(0), model.phases(0)
    x = np.array([0.05, -0.1, 1.2, -0.7])
    seg = phases.segments[phases.index(x[0])]
    dx = np.array(f.ode[SegmentKind.GENERAL](x, body, seg), dtype=float).ravel()
    h = 1e-6
    com_plus = np.array(f.centre_of_mass(x + h * dx, body, seg), dtype=float).ravel()
    com_minus = np.array(f.centre_of_mass(x - h * dx, body, seg), dtype=float).ravel()
    acc = (com_plus[2:] - com_minus[2:]) / (2 * h)
    total = p.total_mass
    gravity = 9.81 * np.array([math.sin(p.slope), -math.cos(p.slope)])
    grf = np.array(f.ground_reaction(x, body, seg), dtype=float).ravel()
    assert grf[:2] == pytest.approx(total * (acc - gravity), rel=1e-7)
    # world components are the same vector rotated by the slope
    assert math.hypot(grf[2], grf[3]) == pytest.approx(math.hypot(grf[0], grf[1]), rel=1e-14)


def test_derivatives_with_respect_to_parameters():
    """Foot and body parameters are symbolic inputs: exact derivatives against differences."""
    p = walker(ROLLOVER)
    model = WalkerModel(p)
    f = model.functions(0)
    n_body = len(model.body(0))
    params = ca.MX.sym("params", n_body + len(model.foot(0)))
    body, foot = params[:n_body], params[n_body:]
    x = np.array([0.1, -0.2, 1.1, -0.4])
    _, segs = f.stance_phases(foot)
    k = model.phases(0).index(x[0])
    outputs = ca.vertcat(f.ode[SegmentKind.GENERAL](x, body, segs[k, :].T)[2:], f.energy(x, body, segs[k, :].T),
                         f.guard(x, body, segs[k, :].T, foot)[0])
    jac = ca.Function("parameter_jacobian", [params], [ca.jacobian(outputs, params)])
    value = ca.Function("value", [params], [outputs])
    p0 = np.concatenate([model.body(0), model.foot(0)])
    exact = np.array(jac(p0), dtype=float)
    for i in range(len(p0)):
        h = 1e-6 * max(1.0, abs(p0[i]))
        e = np.zeros_like(p0)
        e[i] = h
        numeric = (np.array(value(p0 + e), dtype=float) - np.array(value(p0 - e), dtype=float)).ravel() / (2 * h)
        # central differences: O(h^2) truncation plus O(eps / h) rounding
        assert exact[:, i] == pytest.approx(numeric, rel=1e-6, abs=1e-6)
    # the foot parameters do reach the outputs (a gain and a length at least)
    assert np.abs(exact[:, len(model.body(0)):]).max() > 1e-3


def lagrangian_of_positions(q, dq, body, seg):
    """Reference: M, h, Q by differentiating the point-mass positions as they stand.

    M = sum m_i J_i^T J_i with J_i = d p_i / d q of the positions in
    `walker.kinematics` (which contain S(theta) and c(theta) of the rolling
    contact), Q = sum m_i J_i^T g; no use of the rolling-velocity identity.  Each leg's
    spin about its centre of mass adds I_k (d angle_k / dt)^2 / 2 to the kinetic energy.
    """
    from gaitopt.model.walker import gravity_vector, kinematics

    kin = kinematics(q, body, seg)
    grav = gravity_vector(body)
    mass_matrix, force = ca.SX.zeros(2, 2), ca.SX.zeros(2, 1)
    for mass, point in ((body[2], kin.hip), (body[3], kin.stance_com), (body[6], kin.swing_com)):
        jac = ca.jacobian(point, q)
        mass_matrix += mass * jac.T @ jac
        force += mass * jac.T @ grav
    mass_matrix += ca.diag(ca.vertcat(body[9], body[10]))
    momentum = mass_matrix @ dq
    bias = ca.jacobian(momentum, q) @ dq - 0.5 * ca.gradient(ca.dot(dq, momentum), q)
    return mass_matrix, bias, force


@pytest.mark.parametrize("kind", list(FEET))
def test_compact_equations_equal_the_lagrangian_of_positions(kind):
    from gaitopt.model.walker import equations_of_motion

    p = walker(FEET[kind], m_b=3.0, a_b=0.62, l_b=0.95, i_a=0.21, i_b=0.08)
    model = WalkerModel(p)
    x, body, seg = ca.SX.sym("x", 4), ca.SX.sym("body", 11), ca.SX.sym("seg", 5)
    compact = ca.Function("compact", [x, body, seg], list(equations_of_motion(x[:2], x[2:], body, seg)))
    reference = ca.Function("reference", [x, body, seg], list(lagrangian_of_positions(x[:2], x[2:], body, seg)))
    phases = model.phases(0)
    rng = np.random.default_rng(7)
    for _ in range(10):
        state = rng.uniform(-0.6, 0.6, 4) * [1, 1, 3, 3]
        seg_value = phases.segments[phases.index(state[0])]
        for got, expected in zip(compact(state, model.body(0), seg_value),
                                 reference(state, model.body(0), seg_value)):
            np.testing.assert_allclose(np.array(got, dtype=float), np.array(expected, dtype=float),
                                       rtol=1e-12, atol=1e-12)
