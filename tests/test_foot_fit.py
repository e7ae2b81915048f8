"""The keel stiffness fit (gaitopt.foot_fit): identifiability on synthetic deformed shapes."""

import numpy as np
import pytest

from gaitopt.foot_fit import (
    FitSettings,
    LoadCase,
    StiffnessBand,
    case_load,
    fit_stiffness,
    load_point,
    sole_weights,
)
from gaitopt.keel import Part, assemble, solve_static

import casadi as ca


def test_keel(sole_thickness=None):
    """A sole spring from heel (-5 cm) to toe (20 cm), y = -0.09 + 0.5 x^2, on a pylon from
    the clamp at the ankle (0, 0) down to the sole at x = 0."""
    x = np.linspace(-0.05, 0.20, 11)
    sole = Part("sole", np.column_stack([x, -0.09 + 0.5 * x**2]),
                np.linspace(0.008, 0.005, 10) if sole_thickness is None else sole_thickness, 0.05, "carbon", sole=True)
    pylon = Part("pylon", np.column_stack([np.zeros(4), np.linspace(0, -0.09, 4)]), np.full(3, 0.02), 0.03, "titanium")
    return assemble([pylon, sole], clamp=(0.0, 0.0))


test_keel.__test__ = False  # a fixture builder, not a test


def synthetic_cases(keel, moduli, noise=0.0, seed=1):
    """Loads along the sole (the stance's roll-over progression: 700 N up, a braking then
    propulsive tangential part); targets = the deformed load points of the true design."""
    rng = np.random.default_rng(seed)
    cases = []
    for x, fx in zip(np.linspace(-0.05, 0.20, 21), np.linspace(-100, 120, 21)):
        case = LoadCase(float(x), (float(fx), 700.0), (0.0, 0.0))
        u = solve_static(keel, moduli, keel.thickness, case_load(keel, case))
        point = np.array(load_point(keel, case, ca.DM(u)), dtype=float).ravel()
        cases.append(LoadCase(case.x, case.force, tuple(point + noise * rng.standard_normal(2))))
    return cases


MODULI = np.array([110e9, 40e9])  # pylon, sole


def test_fit_recovers_the_thickness_profile():
    """Targets from a tapered sole (8 mm to 5 mm); the fit from a uniform 6.5 mm start
    recovers every element's thickness to 1e-6 relative (no noise, smoothness off:
    the taper is linear, so its second differences vanish anyway)."""
    truth = test_keel()
    cases = synthetic_cases(truth, MODULI)
    start = test_keel(np.full(10, 0.0065))
    fit = fit_stiffness(start, cases, MODULI, FitSettings(vary_thickness=("sole",), smoothness=0.0, tol=1e-12))
    assert fit.converged, fit.status
    np.testing.assert_allclose(fit.thickness[truth.part_elements[1]], truth.thickness[truth.part_elements[1]],
                               rtol=1e-6)
    assert fit.rms < 1e-9


def test_fit_recovers_a_modulus_within_its_noise_bound():
    """The sole's modulus from targets with 0.1 mm noise: the error is within four standard
    deviations of the Gauss-Newton estimate sigma^2 (J^T J)^-1, J the sensitivity of the
    deformed points to E (by finite differences of the forward solve)."""
    keel = test_keel()
    noise = 1e-4
    cases = synthetic_cases(keel, MODULI, noise=noise)
    fit = fit_stiffness(keel, cases, [MODULI[0], 25e9], FitSettings(vary_modulus=("sole",), tol=1e-12))
    assert fit.converged, fit.status
    exact = synthetic_cases(keel, MODULI)
    shifted = synthetic_cases(keel, [MODULI[0], MODULI[1] * (1 + 1e-6)])
    jac = np.concatenate([(np.array(b.target) - np.array(a.target)) / (MODULI[1] * 1e-6)
                          for a, b in zip(exact, shifted)])
    std = noise / np.sqrt(jac @ jac)
    assert abs(fit.moduli[1] - MODULI[1]) < 4 * std, (fit.moduli[1], std)
    assert std < 0.05 * MODULI[1]  # the bound is informative: the data pin E to a few per cent


def test_stress_limit_and_stiffness_band_are_enforced():
    """With an allowable stress below what the true design reaches, the fitted sole is
    thicker and the largest stress sits at the limit; a forefoot stiffness band that
    excludes the true design moves the answer into the band."""
    truth = test_keel()
    cases = synthetic_cases(truth, MODULI)
    free = fit_stiffness(truth, cases, MODULI, FitSettings(vary_thickness=("sole",), smoothness=0.0,
                                                           allowable={"sole": 1e12}))
    limit = 0.8 * free.max_stress_ratio * 1e12
    limited = fit_stiffness(truth, cases, MODULI, FitSettings(vary_thickness=("sole",), allowable={"sole": limit}))
    assert limited.converged and limited.max_stress_ratio == pytest.approx(1.0, abs=1e-6)
    assert limited.rms > free.rms
    k = int(np.argmin([abs(c.x - 0.15) for c in cases]))
    case = cases[k]
    a, b, w = sole_weights(truth, case.x)
    direction = np.array(case.force) / np.hypot(*case.force)

    def stiffness(fit):
        u = fit.displacements[k]
        return np.hypot(*case.force) / (((1 - w) * u[3 * a:3 * a + 2] + w * u[3 * b:3 * b + 2]) @ direction)

    assert stiffness(free) > 25e3  # the true design is stiffer than the band
    band_fit = fit_stiffness(truth, cases, MODULI, FitSettings(
        vary_thickness=("sole",), bands=(StiffnessBand(0.15, 15e3, 25e3),)))
    assert band_fit.converged, band_fit.status
    assert 15e3 * (1 - 1e-6) <= stiffness(band_fit) <= 25e3 * (1 + 1e-6)
