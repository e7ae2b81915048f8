"""The keel's planar frame elements (gaitopt.prosthesis.keel) against closed-form beam solutions."""

import math

import numpy as np
import pytest

from gaitopt.prosthesis.keel import (
    BeamKinematics,
    Part,
    assemble,
    full_stiffness,
    nodal_load,
    section,
    strain_energy,
)
from gaitopt.prosthesis.keel_statics import solve_static

E, WIDTH, THICK = 50e9, 0.05, 0.006   # carbon-fibre-like spring, SI
AREA, INERTIA = section(THICK, WIDTH)


def straight(length=0.2, n=4):
    points = np.column_stack([np.linspace(0, length, n + 1), np.zeros(n + 1)])
    part = Part("spring", points, np.full(n, THICK), WIDTH, "carbon")
    return assemble([part], clamp=(0.0, 0.0))


def quarter_circle(radius=0.1, n=16):
    angle = np.linspace(0, math.pi / 2, n + 1)
    points = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    part = Part("arc", points, np.full(n, THICK), WIDTH, "carbon")
    return assemble([part], clamp=(radius, 0.0))


def test_cantilever_tip_load_is_exact_at_the_nodes():
    """Cubic Hermite elements are exact for end loads: u_y(x) = -P x^2 (3L - x) / (6EI),
    phi(x) = -P x (2L - x) / (2EI) (tip: PL^3 / 3EI, PL^2 / 2EI), u_x(L) = P L / EA."""
    length, load = 0.2, 100.0
    keel = straight(length, 4)
    tip = len(keel.nodes) - 1
    u = solve_static(keel, [E], keel.thickness, nodal_load(keel, tip, (0.0, -load)))
    x = keel.nodes[:, 0]
    np.testing.assert_allclose(u[1::3], -load * x**2 * (3 * length - x) / (6 * E * INERTIA), rtol=1e-10, atol=1e-16)
    np.testing.assert_allclose(u[2::3], -load * x * (2 * length - x) / (2 * E * INERTIA), rtol=1e-10, atol=1e-16)
    u = solve_static(keel, [E], keel.thickness, nodal_load(keel, tip, (load, 0.0)))
    assert u[3 * tip] == pytest.approx(load * length / (E * AREA), rel=1e-12)


def test_quarter_circle_converges_to_castigliano():
    """Quarter circle of radius R clamped at (R, 0), load P along -y at the free end (0, R):
    bending M = P R cos(t) and axial N = P cos(t) give, by Castigliano,
    delta_y = pi P R^3 / (4 EI) + pi P R / (4 EA).  Straight elements on the arc converge
    to it at second order in the element length (measured)."""
    radius, load = 0.1, 50.0
    exact = math.pi * load * radius**3 / (4 * E * INERTIA) + math.pi * load * radius / (4 * E * AREA)
    deflections = []
    for n in (8, 16, 32, 64):
        keel = quarter_circle(radius, n)
        tip = int(np.argmax(keel.nodes[:, 1]))
        u = solve_static(keel, [E], keel.thickness, nodal_load(keel, tip, (0.0, -load)))
        deflections.append(-u[3 * tip + 1])
    errors = np.abs(np.array(deflections) - exact) / exact
    rates = np.log2(errors[:-1] / errors[1:])
    assert np.all(np.abs(rates - 2) < 0.1), (errors, rates)
    # Richardson: removing the h^2 term leaves the closed form to the next order.
    extrapolated = deflections[-1] + (deflections[-1] - deflections[-2]) / 3
    assert abs(extrapolated - exact) / exact < 1e-6


def test_stiffness_is_symmetric_with_rigid_motions_in_its_null_space():
    keel = quarter_circle(0.1, 6)
    k = full_stiffness(keel, [E], keel.thickness)
    np.testing.assert_allclose(k, k.T, rtol=0, atol=1e-9 * np.abs(k).max())
    x, y = keel.nodes[:, 0], keel.nodes[:, 1]
    ones, zeros = np.ones_like(x), np.zeros_like(x)
    rigid = [np.column_stack(c).ravel() for c in ((ones, zeros, zeros), (zeros, ones, zeros), (-y, x, ones))]
    for motion in rigid:
        assert np.max(np.abs(k @ motion)) < 1e-9 * np.abs(k).max()
    assert np.linalg.matrix_rank(k, tol=1e-9 * np.abs(k).max()) == keel.dofs - 3


def test_corotational_energy_vanishes_under_a_large_rigid_rotation():
    keel = quarter_circle(0.1, 6)
    angle = 1.3
    c, s = math.cos(angle), math.sin(angle)
    x = keel.nodes
    moved = x @ np.array([[c, s], [-s, c]])
    u = np.column_stack([moved - x, np.full(len(x), angle)]).ravel()
    for kinematics, small in ((BeamKinematics.COROTATIONAL, True), (BeamKinematics.LINEAR, False)):
        energy = float(strain_energy(keel, u, [E], keel.thickness, kinematics))
        assert (abs(energy) < 1e-12) == small, (kinematics, energy)


def elastica_tip(load_parameter, slenderness):
    """Tip displacement / L of the extensible elastica (Reissner's beam without shear):
    clamped horizontal cantilever, dead tip load P downwards, alpha = P L^2 / EI,
    s the undeformed arc length / L, theta' = M / EI, axial strain e = N / EA with
    N = -P sin(theta): theta'' = alpha (1 + e) cos(theta), e = -alpha sin(theta) / lambda,
    lambda = EA L^2 / EI; theta(0) = 0, theta'(1) = 0.  Solved by scipy's collocation to
    1e-10: the reference."""
    from scipy.integrate import solve_bvp

    s = np.linspace(0, 1, 201)

    def rhs(_, y):
        strain = -load_parameter * np.sin(y[0]) / slenderness
        return np.vstack([y[1], load_parameter * (1 + strain) * np.cos(y[0]),
                          (1 + strain) * np.cos(y[0]), (1 + strain) * np.sin(y[0])])

    def bc(a, b):
        return np.array([a[0], b[1], a[2], a[3]])

    guess = np.vstack([-load_parameter * s * (1 - s / 2), -load_parameter * (1 - s), s, np.zeros_like(s)])
    solution = solve_bvp(rhs, bc, s, guess, tol=1e-10, max_nodes=100000)
    assert solution.success
    end = solution.sol(1.0)
    return end[2] - 1.0, end[3]


@pytest.mark.parametrize("alpha", [1.0, 3.0])
def test_large_deflection_against_the_elastica(alpha):
    """Corotational elements on a tip-loaded cantilever converge to the elastica at second
    order in the element length (measured); linear elements miss it by the nonlinearity."""
    length = 0.2
    load = alpha * E * INERTIA / length**2
    exact = np.array(elastica_tip(alpha, E * AREA * length**2 / (E * INERTIA)))
    errors, tips = [], []
    for n in (8, 16, 32):
        keel = straight(length, n)
        tip = len(keel.nodes) - 1
        u = solve_static(keel, [E], keel.thickness, nodal_load(keel, tip, (0.0, -load)),
                         BeamKinematics.COROTATIONAL, load_steps=10)
        tips.append(np.array([u[3 * tip], u[3 * tip + 1]]) / length)
        errors.append(np.hypot(*(tips[-1] - exact)))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(rates - 2) < 0.2), (errors, rates)
    assert errors[-1] < 1e-4
    keel = straight(length, 32)
    linear = solve_static(keel, [E], keel.thickness, nodal_load(keel, 32, (0.0, -load)))
    assert np.hypot(linear[3 * 32] / length - exact[0], linear[3 * 32 + 1] / length - exact[1]) > 100 * errors[-1]
