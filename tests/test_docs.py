"""The theory pages' equations are the code's equations (docs/theory/*.md).

For each page, at least one test writes the page's formula out once, here, and
evaluates it against the implementation at a sample point. Where a formula has an
independent check (a textbook matrix, finite differences, a separate integrator),
the test uses it. The last tests keep the documentation's links and its list of
pages honest.
"""

import hashlib
import itertools
import json
import re
import types
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from gaitopt.amputee.stability import jury_margins
from gaitopt.batch.sweep_files import Task, load_sweep
from gaitopt.continuation.corrector import tangent
from gaitopt.continuation.gait_curve import floquet_tests
from gaitopt.hybrid.pivots import pivot_points
from gaitopt.hybrid.simulation import integrate_stance, simulate
from gaitopt.model import shapes, walker
from gaitopt.model.problem import load
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.shooting import parameter_vector, reduced_multipliers
from gaitopt.prosthesis import keel
from gaitopt.prosthesis.foot_fit import LoadCase, deflection_curve
from gaitopt.prosthesis.gait_data import (
    Stance,
    Trial,
    TrialSettings,
    read_trial,
    rollover_shape,
)

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
RNG = np.random.default_rng(20261215)


def e_x(theta):
    return np.array([np.cos(theta), -np.sin(theta)])


def e_y(theta):
    return np.array([np.sin(theta), np.cos(theta)])


# ---------------------------------------------------------------------------
# walker.md
# ---------------------------------------------------------------------------

def page_contact(seg, theta):
    """walker.md: c(theta) and S(theta) of a segment (x0, y0, r, rho, sigma0)."""
    x0, y0, r, rho, sigma0 = seg
    t = np.tan(theta)
    c = np.array([x0 + r * t / 2 + rho * np.sin(theta), y0 + r * t**2 / 4 - rho * np.cos(theta)])
    s = sigma0 + r / 4 * (t / np.cos(theta) + np.arcsinh(t)) + rho * theta
    return c, s


def page_mass_matrix(theta_st, theta_sw, body, c):
    """walker.md: M11, M12, M22 of the compact rolling form, each leg's inertia I on its diagonal."""
    m_h, m_st, l_st, a_st, m_sw, b_sw = body[2], body[3], body[4], body[5], body[6], body[7] - body[8]
    i_st, i_sw = body[9], body[10]
    r_h = -c[0] * e_x(theta_st) + (l_st - c[1]) * e_y(theta_st)
    r_s = -c[0] * e_x(theta_st) + (a_st - c[1]) * e_y(theta_st)
    rel = theta_st - theta_sw
    m11 = (m_h + m_sw) * r_h @ r_h + m_st * r_s @ r_s + i_st
    m12 = -m_sw * b_sw * ((l_st - c[1]) * np.cos(rel) + c[0] * np.sin(rel))
    return np.array([[m11, m12], [m12, m_sw * b_sw**2 + i_sw]])


def test_walker_page():
    """Contact formula, the rolling ankle A(theta) (its material contact point at rest)
    and the mass matrix, on a general segment (parabola plus circle)."""
    seg = np.array([0.02, -0.06, 0.9, 0.05, 0.013])
    body = np.array([9.81, 0.04, 10.0, 5.0, 1.0, 0.45, 4.0, 0.95, 0.55, 0.3, 0.12])
    theta_st, theta_sw = 0.21, -0.17
    c_page, s_page = page_contact(seg, theta_st)
    cx, cy, s = (float(v) for v in shapes.segment_contact(ca.DM(seg), theta_st))
    assert np.allclose([cx, cy, s], [*c_page, s_page], rtol=0, atol=1e-15)

    q, dq = ca.SX.sym("q", 2), ca.SX.sym("dq", 2)
    kin = walker.kinematics(q, ca.DM(body), ca.DM(seg))
    ankle = ca.Function("ankle", [q], [kin.stance_ankle])
    mass, _, _ = walker.equations_of_motion(q, dq, ca.DM(body), ca.DM(seg))
    mass = ca.Function("M", [q], [mass])

    def page_ankle(theta):
        c, s = page_contact(seg, theta)
        return np.array([s, 0.0]) - c[0] * e_x(theta) - c[1] * e_y(theta)

    assert np.allclose(np.array(ankle([theta_st, theta_sw])).ravel(), page_ankle(theta_st), atol=1e-15)
    # No slip: the material point at c(theta), carried with the leg, has zero velocity.
    h = 1e-6
    d_ankle = (page_ankle(theta_st + h) - page_ankle(theta_st - h)) / (2 * h)
    d_axes = c_page[0] * (e_x(theta_st + h) - e_x(theta_st - h)) / (2 * h) \
        + c_page[1] * (e_y(theta_st + h) - e_y(theta_st - h)) / (2 * h)
    assert np.linalg.norm(d_ankle + d_axes) < 1e-9
    assert np.allclose(np.array(mass([theta_st, theta_sw])), page_mass_matrix(theta_st, theta_sw, body, c_page),
                       rtol=1e-14, atol=0)


# ---------------------------------------------------------------------------
# impact.md
# ---------------------------------------------------------------------------

def test_impact_page():
    """M+ dq+ = sum_i m_i J_i+^T v_i- plus each leg's spin, with J_i+ differenced from the
    post-impact positions, at the heel strike of a simulated step of the mid amputee
    (unequal legs, parabola feet) whose legs have rotational inertia."""
    problem = load("amputee_mid").lumped().with_values({"legs.physiological.inertia": 0.9,
                                                        "legs.prosthetic.inertia": 0.4})
    run = simulate(problem, None, 1)
    step = run.steps[0]
    model = walker.WalkerModel(problem)
    stance = [leg.name for leg in problem.legs].index(step.stance_leg)
    f, body = model.functions(stance), model.body(stance)
    phases = model.phases(stance)
    x_minus = np.array(step.state_end)
    seg = phases.segments[phases.index(x_minus[0])]
    x_plus, seg_plus = f.impact(x_minus, body, seg, model.foot(1 - stance))
    x_plus, seg_plus = np.array(x_plus).ravel(), np.array(seg_plus).ravel()
    assert np.allclose(x_plus[:2], x_minus[[1, 0]], rtol=0, atol=0)  # q+ = (theta_sw-, theta_st-)

    velocities = np.array(f.velocities(x_minus, body, seg))          # hip, old stance COM, old swing COM
    post, body_plus = model.functions(1 - stance), model.body(1 - stance)

    def positions(q_plus):                                           # hip, new stance COM, new swing COM
        pts = np.array(post.points(np.r_[q_plus, 0, 0], body_plus, seg_plus))
        return [pts[:, 1], pts[:, 2], pts[:, 3]]

    masses = [body[2], body[6], body[3]]                             # new stance = old swing leg
    v_minus = [velocities[:, 0], velocities[:, 2], velocities[:, 1]]
    h = 1e-6
    jac = [np.zeros((2, 2)) for _ in masses]
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = h
        ahead, behind = positions(x_plus[:2] + dq), positions(x_plus[:2] - dq)
        for i in range(3):
            jac[i][:, j] = (ahead[i] - behind[i]) / (2 * h)
    # leg B (old swing, inertia body[10]) turns at dq+[0] after and dq-[1] before; leg A the other way
    m_plus = sum(m * J.T @ J for m, J in zip(masses, jac)) + np.diag([body[10], body[9]])
    momentum = sum(m * J.T @ v for m, J, v in zip(masses, jac, v_minus)) + np.array(
        [body[10] * x_minus[3], body[9] * x_minus[2]])
    assert body[9] > 0 and body[10] > 0
    # central differences: relative error ~ h^2 (1e-12) plus rounding / h (1e-10)
    assert np.allclose(m_plus @ x_plus[2:], momentum, rtol=1e-8, atol=1e-8 * np.abs(momentum).max())


# ---------------------------------------------------------------------------
# anthropometry.md
# ---------------------------------------------------------------------------

def test_anthropometry_page():
    """The page's tables are the code's (segment_tables), row by row, and its lumping
    formulas (m, a, I by the parallel-axis theorem) are what a person's legs get."""
    from gaitopt.model.segment_tables import DE_LEVA_1996, WINTER_2009, Sex

    text = (DOCS / "theory" / "anthropometry.md").read_text()
    rows = [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines()
            if line.startswith("| ") and re.search(r"\| 0\.\d", line)]
    winter = [r for r in rows if len(r) == 6]
    leva = [r for r in rows if len(r) == 7]
    assert len(winter) == 3 and len(leva) == 6
    for row, segment in zip(winter, ("thigh", "calf", "foot")):
        code = WINTER_2009.rows[segment]
        page = [float(row[2]), float(row[3].split()[0]), float(row[4]), float(row[5])]
        assert page == [code.mass, code.length, code.com_from_proximal, code.radius_of_gyration]
    stature = {"female": 1.735, "male": 1.741}
    for row, segment in zip(leva, ("thigh", "calf", "foot") * 2):
        code = DE_LEVA_1996[Sex(row[2])].rows[segment]
        assert float(row[3]) / 1000 / stature[row[2]] == pytest.approx(code.length, rel=1e-12)
        assert [float(row[4]), float(row[5]), float(row[6])] == [code.mass, code.com_from_proximal,
                                                                 code.radius_of_gyration]
    # m = sum m_i, a = sum m_i h_i / m, I = sum (m_i k_i^2 + m_i (h_i - a)^2), for a 1.8 m, 80 kg person
    from gaitopt.model.problem import loads

    person = loads('slope_deg = 2\n[person]\nheight = 1.8\nmass = 80.0\n[leg.foot]\nkind = "point"\n')
    segments = person.person.segments
    parts = [(getattr(segments, f"{n}_mass"), getattr(segments, f"{n}_com_height"),
              getattr(segments, f"{n}_radius_of_gyration")) for n in ("thigh", "calf", "foot")]
    m = sum(p[0] for p in parts)
    a = sum(p[0] * p[1] for p in parts) / m
    inertia = sum(p[0] * p[2] ** 2 + p[0] * (p[1] - a) ** 2 for p in parts)
    leg = person.legs[0]
    assert (leg.mass, leg.com_from_ankle, leg.inertia) == pytest.approx((m, a, inertia), rel=1e-14)
    assert person.hip_mass == pytest.approx(80.0 - 2 * m, rel=1e-14)


# ---------------------------------------------------------------------------
# pivots.md
# ---------------------------------------------------------------------------

def test_pivots_page():
    """Pivots equally spaced in arc length from S1 to S4, each on the smooth shape: the
    arc length of the profile y = f(x) between successive pivots, by quadrature."""
    foot = load("rollover_gain08").legs[0].foot
    count = 41
    points, sigma = pivot_points(foot, count)
    geometry = foot.geometry()
    phases = foot.phases()
    s1, s4 = phases.segments[0][shapes.SEG_SIGMA0], phases.segments[-1][shapes.SEG_SIGMA0]
    assert np.allclose(sigma, s1 + np.arange(count) * (s4 - s1) / (count - 1), rtol=0, atol=1e-15)
    values = foot.values()
    on_shape = np.array(geometry.profile_values(values, points[:, 0])).ravel()
    assert np.allclose(points[:, 1], on_shape, rtol=0, atol=1e-12)
    for k in range(count - 1):
        x = np.linspace(points[k, 0], points[k + 1, 0], 2001)
        slope = np.gradient(np.array(geometry.profile_values(values, x)).ravel(), x)
        y = np.sqrt(1 + slope**2)
        arc = np.sum((y[1:] + y[:-1]) / 2 * np.diff(x))
        assert arc == pytest.approx(sigma[k + 1] - sigma[k], rel=1e-5)


# ---------------------------------------------------------------------------
# periodic-gaits.md and floquet.md
# ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def rollover_gait():
    gait = solve(load("rollover_gain08"))
    assert gait.converged
    return gait


def test_periodic_gait_page(rollover_gait):
    """dim z = sum (4 N_kj + 1), G square; at the solution each node is the CVODES flow of
    the previous one over T_kj / N_kj, phases end on their boundary angles, the guard is
    zero at the step's end and the impact closes the orbit."""
    gait = rollover_gait
    system, z, problem = gait.system, gait.z, gait.problem
    plan = system.plan
    assert system.n_z == sum(4 * ph.intervals + 1 for step in plan for ph in step.phases)
    p = np.array(system.p_symbol.shape)
    assert system.equations.shape == (system.n_z, 1) and p[0] > 0
    model = walker.WalkerModel(problem)
    step, stance = plan[0], plan[0].stance
    phases = model.phases(stance)
    for j, phase in enumerate(step.phases):
        duration = z[system.duration_index[0][j]]
        tau = duration / phase.intervals
        for i in range(phase.intervals):
            node = z[system.node_index[0][j][i]:system.node_index[0][j][i] + 4]
            trajectory, _ = integrate_stance(problem, node, tau, stance)
            end = trajectory.state[-1]
            if i + 1 < phase.intervals:
                following = z[system.node_index[0][j][i + 1]:system.node_index[0][j][i + 1] + 4]
            elif j + 1 < len(step.phases):
                following = z[system.node_index[0][j + 1][0]:system.node_index[0][j + 1][0] + 4]
                assert end[0] == pytest.approx(phases.boundaries[phase.phase], abs=1e-9)
            else:
                f, body = model.functions(stance), model.body(stance)
                seg = phases.segments[phase.phase]
                height = float(f.guard(end, body, seg, model.foot(1 - stance))[0])
                assert abs(height) < 1e-9
                following = np.array(f.impact(end, body, seg, model.foot(1 - stance))[0]).ravel()
                assert np.allclose(following, z[:4], atol=1e-8)
                continue
            # CVODES at rtol = atol = 1e-12 against the shooting nodes
            assert np.allclose(end, following, atol=1e-9)
    assert sum(z[d] for d in system.duration_index[0]) == pytest.approx(gait.steps[0].step_period, abs=1e-14)


def test_floquet_page(rollover_gait):
    """eig(J) = {0} u eig(B), B the trailing block of J in a basis (f, E), for any E: here a
    random one, J both exact (the shooting system) and differenced through the simulator."""
    gait = rollover_gait
    model = walker.WalkerModel(gait.problem)
    first = gait.system.plan[0].phases[0]
    stance = gait.stance0
    flow = np.array(model.functions(stance).ode[first.kind](
        gait.state0, model.body(stance), model.phases(stance).segments[first.phase])).ravel()
    basis = np.column_stack([flow, RNG.normal(size=(4, 3))])

    def page_multipliers(jac):
        block = np.linalg.solve(basis, jac @ basis)
        assert np.max(np.abs(block[:, 0])) < 1e-5 * np.abs(block).max()  # J f = 0
        values = np.linalg.eigvals(block[1:, 1:])
        return values[np.argsort(-np.abs(values))]

    exact = gait.system.monodromy(gait.z, parameter_vector(gait.problem))
    assert np.allclose(page_multipliers(exact), gait.floquet_multipliers, atol=1e-10)
    assert np.allclose(reduced_multipliers(exact, flow), gait.floquet_multipliers, atol=1e-12)

    h = 1e-4
    jac = np.zeros((4, 4))
    for i in range(4):
        e = np.zeros(4)
        e[i] = h
        ahead = simulate(gait.problem, gait.state0 + e, 1, stance=stance).final_state
        behind = simulate(gait.problem, gait.state0 - e, 1, stance=stance).final_state
        jac[:, i] = (ahead - behind) / (2 * h)
    # central differences, h = 1e-4: O(h^2) truncation, 1e-12 / h from the simulator
    assert np.allclose(page_multipliers(jac), gait.floquet_multipliers, atol=1e-5)


# ---------------------------------------------------------------------------
# continuation.md
# ---------------------------------------------------------------------------

def test_continuation_page():
    """The tangent solves [G_z G_lambda] t = 0, |t| = 1, t . t_previous > 0; the test
    functions are the page's products."""
    jac = RNG.normal(size=(6, 7))
    previous = RNG.normal(size=7)
    t = tangent(jac, previous)
    assert np.linalg.norm(jac @ t) < 1e-13 and np.linalg.norm(t) == pytest.approx(1, abs=1e-15)
    assert t @ previous > 0 and tangent(jac, -previous) @ t == pytest.approx(-1, abs=1e-14)
    mu = np.array([-0.93 + 0.1j, -0.93 - 0.1j, 0.41])
    tests = floquet_tests(types.SimpleNamespace(floquet_multipliers=mu))
    assert tests["fold"] == pytest.approx(np.prod(mu - 1).real, rel=1e-14)
    assert tests["period_doubling"] == pytest.approx(np.prod(mu + 1).real, rel=1e-14)
    pairs = np.prod([mu[i] * mu[j] - 1 for i, j in itertools.combinations(range(3), 2)])
    assert tests["neimark_sacker"] == pytest.approx(pairs.real, rel=1e-14)


# ---------------------------------------------------------------------------
# symmetry.md
# ---------------------------------------------------------------------------

def page_jury(monodromy, radius):
    """symmetry.md: c_k as sums of principal minors, then the four Jury inequalities."""
    c = [sum(np.linalg.det(monodromy[np.ix_(rows, rows)]) for rows in itertools.combinations(range(4), k))
         for k in (1, 2, 3)]
    a2, a1, a0 = -c[0] / radius, c[1] / radius**2, -c[2] / radius**3
    return np.array([1 + a2 + a1 + a0, 1 - a2 + a1 - a0, 1 - a0**2 - (a0 * a2 - a1), 1 - a0**2 + (a0 * a2 - a1)])


def test_symmetry_page():
    """The code's Jury margins equal the page's (principal minors, not traces), and they
    are all >= 0 exactly when the three nonzero eigenvalues lie in |lambda| <= r."""
    agree = 0
    rng = np.random.default_rng(20261222)   # its own: the module's RNG state depends on which tests ran
    for _ in range(200):
        pair = rng.uniform(0.2, 1.3) * np.exp(1j * rng.uniform(0, np.pi))
        roots = [pair, np.conj(pair), rng.uniform(-1.3, 1.3)] if rng.uniform() < 0.5 \
            else list(rng.uniform(-1.3, 1.3, 3))
        basis = rng.normal(size=(4, 4))
        while np.linalg.cond(basis) > 1e3:   # the two ways round differ by cond(basis)^2 x eps
            basis = rng.normal(size=(4, 4))
        real = np.zeros((4, 4))
        real[0, 0] = 0.0
        if np.iscomplexobj(roots[0]):
            real[1:3, 1:3] = [[roots[0].real, roots[0].imag], [-roots[0].imag, roots[0].real]]
            real[3, 3] = roots[2]
        else:
            real[1, 1], real[2, 2], real[3, 3] = roots
        monodromy = basis @ real @ np.linalg.inv(basis)
        radius = rng.uniform(0.8, 1.1)
        code = np.array(jury_margins(ca.DM(monodromy), radius)).ravel()
        page = page_jury(monodromy, radius)
        assert np.allclose(code, page, rtol=1e-9, atol=1e-9 * np.abs(page).max())
        largest = max(abs(r) for r in roots)
        if abs(largest - radius) > 1e-6:
            assert bool(np.all(page >= 0)) == (largest < radius)
            agree += 1
    assert agree > 150


# ---------------------------------------------------------------------------
# rollover-from-gait-data.md
# ---------------------------------------------------------------------------

def test_rollover_page(tmp_path):
    """X_cop = (M_z + Y_p F_x) / F_y, and eq 5.1's shank-frame coordinates."""
    n = 40
    time = np.linspace(0, 0.39, n)
    ankle = np.column_stack([0.3 + 0.5 * time, 0.08 + 0.01 * np.sin(3 * time)])
    shank = np.linspace(-0.3, 0.5, n)            # knee behind, then ahead of the ankle
    knee = ankle + 0.42 * np.column_stack([np.sin(shank), np.cos(shank)])
    force = np.column_stack([40 * np.sin(8 * time), 600 + 100 * np.sin(16 * time)])
    force[[0, -1], 1] = 0.0                      # unloaded before and after the stance
    cop = 0.25 + 0.4 * time
    plate = 0.012
    moment = cop * force[:, 1] - plate * force[:, 0]
    lines = ["time knee_x knee_y ankle_x ankle_y force_x force_y moment_z"]
    lines += [" ".join(f"{v:.17g}" for v in row)
              for row in np.column_stack([time, knee, ankle, force, moment])]
    (tmp_path / "trial.txt").write_text("\n".join(lines) + "\n")
    trial = read_trial(tmp_path / "trial.txt", TrialSettings(plate_height=plate))
    loaded = force[:, 1] > 50
    page_cop = (moment[loaded] + plate * force[loaded, 0]) / force[loaded, 1]
    assert np.allclose(trial.cop_x[loaded], page_cop, rtol=0, atol=1e-14)

    stance = Stance(1, n - 1, float(time[1]), float(time[n - 2]))
    data = rollover_shape(Trial("synthetic", time, knee, ankle, force, cop, plate), stance, mass=70.0)
    rows = np.arange(1, n - 1)
    e_y_page = (knee[rows] - ankle[rows]) / np.linalg.norm(knee[rows] - ankle[rows], axis=1)[:, None]
    e_x_page = np.column_stack([e_y_page[:, 1], -e_y_page[:, 0]])
    d = np.column_stack([cop[rows], np.full(len(rows), plate)]) - ankle[rows]
    assert np.allclose(data.x, np.sum(d * e_x_page, axis=1), atol=1e-15)
    assert np.allclose(data.y, np.sum(d * e_y_page, axis=1), atol=1e-15)
    # the thesis' form: e_y = (-sin theta, cos theta)
    assert np.allclose(e_y_page, np.column_stack([-np.sin(data.shank_angle), np.cos(data.shank_angle)]))


# ---------------------------------------------------------------------------
# keel.md
# ---------------------------------------------------------------------------

def textbook_frame_stiffness(modulus, area, inertia, length):
    """The Euler-Bernoulli frame element in local axes (Przemieniecki 1968)."""
    ea, ei, L = modulus * area / length, modulus * inertia, length
    return np.array([
        [ea, 0, 0, -ea, 0, 0],
        [0, 12 * ei / L**3, 6 * ei / L**2, 0, -12 * ei / L**3, 6 * ei / L**2],
        [0, 6 * ei / L**2, 4 * ei / L, 0, -6 * ei / L**2, 2 * ei / L],
        [-ea, 0, 0, ea, 0, 0],
        [0, -12 * ei / L**3, -6 * ei / L**2, 0, 12 * ei / L**3, -6 * ei / L**2],
        [0, 6 * ei / L**2, 2 * ei / L, 0, -6 * ei / L**2, 4 * ei / L]])


def test_keel_page():
    """U's Hessian (linear kinematics) is the textbook matrix rotated to the element's
    direction; U at a sample deformation is the page's formula; stresses N/A +- M h/2 / I."""
    x1, x2 = np.array([0.01, 0.02]), np.array([0.05, -0.01])
    length = float(np.hypot(*(x2 - x1)))
    modulus, (area, inertia) = 70e9, keel.section(0.004, 0.05)
    u = ca.SX.sym("u", 6)
    for kinematics in keel.BeamKinematics:
        energy = keel.element_energy(x1, x2, u[:3], u[3:], modulus, area, inertia, kinematics)
        deformation = keel.element_deformation(x1, x2, u[:3], u[3:], kinematics)
        sample = RNG.normal(scale=1e-3, size=6)
        e, a, b = (float(ca.Function("d", [u], [v])(sample)) for v in deformation[:3])
        page = modulus * area / (2 * length) * e**2 + 2 * modulus * inertia / length * (a**2 + a * b + b**2)
        assert float(ca.Function("U", [u], [energy])(sample)) == pytest.approx(page, rel=1e-14)
    energy = keel.element_energy(x1, x2, u[:3], u[3:], modulus, area, inertia, keel.BeamKinematics.LINEAR)
    hessian = np.array(ca.Function("H", [u], [ca.hessian(energy, u)[0]])(np.zeros(6)))
    c, s = (x2 - x1) / length
    rotation = np.kron(np.eye(2), np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]))
    expected = rotation.T @ textbook_frame_stiffness(modulus, area, inertia, length) @ rotation
    assert np.allclose(hessian, expected, rtol=1e-12, atol=1e-9 * np.abs(expected).max())

    sample = RNG.normal(scale=1e-3, size=6)
    normal, m1, m2 = (float(ca.Function("f", [u], [v])(sample))
                      for v in keel.element_forces(x1, x2, u[:3], u[3:], modulus, area, inertia,
                                                   keel.BeamKinematics.LINEAR))
    e, a, b = (float(ca.Function("d", [u], [v])(sample))
               for v in keel.element_deformation(x1, x2, u[:3], u[3:], keel.BeamKinematics.LINEAR)[:3])
    assert normal == pytest.approx(modulus * area * e / length, rel=1e-14)
    assert m1 == pytest.approx(modulus * inertia * (4 * a + 2 * b) / length, rel=1e-14)
    assert m2 == pytest.approx(modulus * inertia * (2 * a + 4 * b) / length, rel=1e-14)


def test_keel_page_fibre_stress():
    """sigma = N / A + M (h / 2) / I on a cantilever with a tip load P: the root moment is
    P L exactly (the element is exact for end loads), so sigma = 6 P L / (b h^2)."""
    length, thickness, width, force = 0.2, 0.005, 0.04, 300.0
    part = keel.Part("spring", np.column_stack([np.linspace(0, length, 11), np.zeros(11)]),
                     np.full(10, thickness), width, "carbon", sole=True)
    frame = keel.assemble([part], clamp=(0.0, 0.0))
    case = LoadCase(x=length, force=(0.0, -force), target=(length, 0.0))
    points, stress = deflection_curve(frame, [case], [200e9], frame.thickness)
    assert stress["spring"] == pytest.approx(6 * force * length / (width * thickness**2), rel=1e-10)
    # and the tip deflection of Euler-Bernoulli, P L^3 / (3 E I)
    inertia = width * thickness**3 / 12
    assert points[0][1] == pytest.approx(-force * length**3 / (3 * 200e9 * inertia), rel=1e-10)


# ---------------------------------------------------------------------------
# sweeps.md
# ---------------------------------------------------------------------------

def test_sweeps_page(tmp_path):
    """Sampled persons keep the base's proportions, and a point's key is the page's hash."""
    base = ROOT / "problems" / "amputee_mid.toml"
    (tmp_path / "s.toml").write_text(
        f'name = "s"\nbase = "{base.as_posix()}"\ntask = "solve"\nseed = 3\n'
        '[population]\ncount = 4\n'
        '"person.mass" = {distribution = "uniform", low = 60.0, high = 100.0}\n'
        '"person.leg_length" = {distribution = "uniform", low = 0.85, high = 1.0}\n')
    sweep = load_sweep(tmp_path / "s.toml")
    person = load(base).raw["person"]
    assert len(sweep.points) == 4
    for point in sweep.points:
        sampled = point.raw["person"]
        mass_scale = sampled["mass"] / person["mass"]
        length_scale = sampled["leg_length"] / person["leg_length"]
        for key, value in person.items():
            if key.endswith("_mass"):
                assert sampled[key] == pytest.approx(value * mass_scale, rel=1e-15)
            elif key.endswith("_height"):
                assert sampled[key] == pytest.approx(value * length_scale, rel=1e-15)
        text = json.dumps({"problem": point.raw, "task": Task.SOLVE.value, "options": sweep.options},
                          sort_keys=True, default=str)
        assert point.key == hashlib.sha256(text.encode()).hexdigest()[:20]


# ---------------------------------------------------------------------------
# attractor.md
# ---------------------------------------------------------------------------

def test_attractor_page():
    """The approach test |d_W - M^W d_0| <= tau |d_0|, |d_W| < |d_0| and the recurrence
    r_K = max |x_n - x_(n-K)| over the last K steps, written out and evaluated on the
    walk of the Goswami walker from its default start against the code's."""
    from gaitopt.hybrid.simulation import default_state
    from gaitopt.hybrid.steps import SimulationSettings
    from gaitopt.periodic.attractor import AttractorSettings, Walk, approach

    problem = load("goswami")
    gait = solve(problem)
    walk = Walk(problem, default_state(problem), problem.first_stance, SimulationSettings())
    walk.extend(6)
    settings = AttractorSettings()
    states = np.array(walk.states)
    w, y, m = settings.window, gait.state0, gait.monodromy
    d_0, d_w = states[-1 - w] - y, states[-1] - y
    mismatch = np.max(np.abs(d_w - np.linalg.matrix_power(m, w) @ d_0)) / np.max(np.abs(d_0))
    check = approach(gait, walk, settings)
    assert check.mismatch == pytest.approx(mismatch, rel=1e-12)
    assert check.ok is bool(mismatch <= settings.tracking_tol and np.max(np.abs(d_w)) < np.max(np.abs(d_0)))
    assert check.ok and check.deviation == pytest.approx(np.max(np.abs(d_w)), rel=1e-12)
    for k in (1, 2, 3):
        page = max(np.max(np.abs(states[n] - states[n - k])) for n in range(len(states) - k, len(states)))
        assert walk.recurrence(k) == pytest.approx(page, rel=1e-12)


# ---------------------------------------------------------------------------
# two-parameter.md
# ---------------------------------------------------------------------------

def test_two_parameter_page(goswami_gait):
    """det A(mu) = det(J_open) det(M - mu I): A(mu) = J + (1 - mu) E is singular at each
    multiplier, and g of the bordered system vanishes there; dg/dx = -w^T dA/dx v."""
    from gaitopt.continuation.bordered import Borders, bordered_solve, closure_shift
    from gaitopt.periodic.shooting import parameter_vector

    system, z = goswami_gait.system, goswami_gait.z
    p = parameter_vector(goswami_gait.problem)
    jac, monodromy = system.evaluate(z, p)[1], system.monodromy(z, p)
    shift = closure_shift(system)
    open_rows = np.setdiff1d(np.arange(system.n_z), system.closure_rows)
    rest = np.setdiff1d(np.arange(system.n_z), system.start_columns)
    j_open = np.linalg.det(jac[np.ix_(open_rows, rest)])
    for mu in (0.3, -1.0, 0.2 + 0.5j):
        det_a = np.linalg.det(jac + (1 - mu) * shift)
        assert abs(abs(det_a) - abs(j_open * np.linalg.det(monodromy - mu * np.eye(4)))) < 1e-9 * abs(det_a)
    for mu in goswami_gait.floquet_multipliers:
        a = jac + (1 - mu) * shift
        assert abs(bordered_solve(a, Borders.of(a)).g) < 1e-9
    a0, a1 = RNG.normal(size=(5, 5)), RNG.normal(size=(5, 5))
    borders, h = Borders.of(a0), 1e-6
    test = bordered_solve(a0, borders)
    numeric = (bordered_solve(a0 + h * a1, borders).g - bordered_solve(a0 - h * a1, borders).g) / (2 * h)
    assert -(test.w @ a1 @ test.v) == pytest.approx(numeric, rel=1e-6)


# ---------------------------------------------------------------------------
# powered-walking.md
# ---------------------------------------------------------------------------

def test_powered_walking_page():
    """Q = (tau_s - tau_h + k phi, tau_h - k phi) for (theta_st, theta_sw), phi = theta_sw -
    theta_st: the actuated accelerations less the passive ones are M^-1 Q; the push-off's
    work is P e.v_hip + (P^2 / 2) e^T (M_e^-1)_hip e, M_e the free walker's mass matrix."""
    from gaitopt.model.shapes import SegmentKind
    from gaitopt.powered.dynamics import actuated_ode, push_off_work

    problem = load("goswami")
    body = parameter_vector(problem)[:11]
    seg = problem.legs[0].foot.phases().segments[0]
    x = np.array([-0.2, 0.25, 1.1, -0.4])
    tau_h, tau_s, k = 3.0, -2.0, 5.0
    passive = np.array(walker.step_functions(problem.legs[0].foot.structure, problem.legs[0].foot.structure)
                       .ode[SegmentKind.PIVOT](x, body, seg)).ravel()
    actuated = np.array(actuated_ode(SegmentKind.PIVOT)(x, body, seg, [tau_h, tau_s, k])).ravel()
    th_st, th_sw = x[:2]
    m_h, m_st, l_st, a_st, m_sw, l_sw, a_sw = body[2:9]
    b = l_sw - a_sw
    mass = np.array([[(m_h + m_sw) * l_st**2 + m_st * a_st**2, -m_sw * b * l_st * np.cos(th_st - th_sw)],
                     [-m_sw * b * l_st * np.cos(th_st - th_sw), m_sw * b**2]])
    hip = tau_h - k * (th_sw - th_st)
    assert actuated[2:] - passive[2:] == pytest.approx(np.linalg.solve(mass, [tau_s - hip, hip]), rel=1e-10)
    # The push-off: the free walker (hip X, Y and both leg angles).
    impulse = 2.5
    direction = e_y(th_st)
    v_hip = l_st * x[2] * e_x(th_st)

    def jac(dist, theta):    # a point at `dist` below the hip along a leg at theta
        out = np.zeros((2, 4))
        out[:, :2] = np.eye(2)
        out[:, 2 if theta is th_st else 3] = -dist * e_x(theta)
        return out
    m_e = np.zeros((4, 4))
    m_e[:2, :2] = m_h * np.eye(2)
    m_e += m_st * jac(l_st - a_st, th_st).T @ jac(l_st - a_st, th_st)
    m_e += m_sw * jac(b, th_sw).T @ jac(b, th_sw)
    kick = np.concatenate([direction, [0, 0]])
    page = impulse * direction @ v_hip + impulse**2 / 2 * kick @ np.linalg.solve(m_e, kick)
    symbols = [ca.SX.sym(n, m) for n, m in (("x", 4), ("body", 11), ("seg", len(seg)), ("P", 1))]
    work = ca.Function("push", symbols, [push_off_work(*symbols)[0]])(x, body, seg, impulse)
    assert float(work) == pytest.approx(page, rel=1e-12)


# ---------------------------------------------------------------------------
# The pages themselves
# ---------------------------------------------------------------------------

def test_every_theory_page_has_its_formula_test():
    """Each docs/theory page names its test here, and the test exists."""
    source = Path(__file__).read_text()
    for page in sorted((DOCS / "theory").glob("*.md")):
        named = re.search(r"tests/test_docs\.py::(\w+)", page.read_text())
        assert named, f"{page.name} names no formula test"
        assert f"def {named.group(1)}(" in source, f"{page.name}: {named.group(1)} is not in this file"


def markdown_files():
    return [ROOT / "README.md", *sorted(DOCS.rglob("*.md")), *sorted((ROOT / "results").rglob("*.md"))]


@pytest.mark.parametrize("page", markdown_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(page):
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text()):
        if re.match(r"[a-z]+://", target):
            continue
        assert (page.parent / target).exists(), f"{page.relative_to(ROOT)} links to missing {target}"


def test_reproducing_the_thesis_quotes_its_reports():
    """Every number in the gaitopt column of the thesis table appears in the report its
    row links to, so the page cannot drift from the generated results."""
    page = DOCS / "reproducing-the-thesis.md"
    section = page.read_text().split("## The thesis' numbers beside ours")[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| ") and "REPORT.md)" in line]
    assert len(rows) >= 15
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert len(cells) == 6, f"a row needs section, statement, thesis, gaitopt, report, verdict: {row}"
        report = (page.parent / re.search(r"\(([^)]+)\)", cells[4]).group(1)).read_text()
        for number in re.findall(r"\d+\.\d+", cells[3]):
            assert number in report, f"{number} ({cells[1]}) is not in {cells[4]}"
        verdict = cells[5]
        assert re.match(r"(reproduced|explained by .+ \(shown\)|unexplained)", verdict), verdict
        cited = re.search(r"\]\(([^)]+REPORT\.md)\)", verdict)
        assert cited or not verdict.startswith(("explained", "unexplained")), f"{cells[1]}: a verdict cites its report"
        if cited:
            evidence = (page.parent / cited.group(1)).read_text()
            for number in re.findall(r"\d+\.\d+", verdict.split("](")[0]):
                assert number in evidence, f"{number} ({cells[1]}, verdict) is not in {cited.group(1)}"
