"""The pivot model's multipliers come from central differences of its simulated return
map, which is only piecewise smooth (a jump wherever the number of pivots crossed
changes, docs/theory/pivots.md): a difference step that straddles a jump or a kink is
taken again, smaller.  Expected values: the exact Jacobians of piecewise-linear maps."""

import numpy as np
import pytest

from gaitopt.periodic.pivot_gaits import central_jacobian

A = np.array([[0.3, -0.2, 0.1, 0.0],
              [0.1, 0.4, 0.0, 0.2],
              [-0.5, 0.1, 0.2, 0.1],
              [0.0, 0.3, -0.1, 0.6]])
B = np.array([2.0, -1.0, 4.0, 0.5])   # the jump of the first column's derivative at the kink


def kinked(distance):
    """A map with a kink in the first coordinate `distance` from the point 0, where it is
    evaluated: its derivative there is A (kink ahead) or A + B e_1 (kink behind)."""
    def return_map(y):
        return A @ y + B * max(0.0, y[0] - distance)
    return return_map


@pytest.mark.parametrize("distance", [3e-6, -3e-6, 4e-7, -9e-6, 5e-8, -3e-8])
def test_a_difference_step_across_a_kink_is_taken_again_smaller(distance):
    """From 1e-5 the central difference of the first column would be A + (a share of) B,
    the derivative of neither side.  Within 1e-7 (the smallest step), the one-sided
    difference of the side without the kink."""
    y, return_map = np.zeros(4), kinked(distance)
    jac = central_jacobian(return_map, y, return_map(y))
    expected = A + (np.outer(B, [1, 0, 0, 0]) if distance < 0 else 0)
    np.testing.assert_allclose(jac, expected, atol=1e-9)


def jumping(distance, size=1.1e-3):
    """A map that jumps by `size` (the pivot model's at e = 300, docs/theory/pivots.md) in
    the first coordinate `distance` from 0; its derivative on either side is A."""
    def return_map(y):
        return A @ y + size * B * (y[0] > distance)
    return return_map


@pytest.mark.parametrize("distance", [3e-6, -3e-6, 4e-7, -9e-6, 5e-8, -3e-8])
def test_a_difference_step_across_a_jump_is_taken_again_smaller(distance):
    y, return_map = np.zeros(4), jumping(distance)
    np.testing.assert_allclose(central_jacobian(return_map, y, return_map(y)), A, atol=1e-9)


def test_a_smooth_map_keeps_its_first_central_difference():
    """No kink: the columns are the central differences of step 1e-5, bit for bit."""
    y = np.array([0.1, -0.2, 0.3, 0.05])

    def return_map(z):
        return A @ z + 0.5 * np.sin(z) ** 2 + y - A @ y - 0.5 * np.sin(y) ** 2   # P(y) = y

    expected = np.column_stack([(return_map(y + h) - return_map(y - h)) / 2e-5
                                for h in np.eye(4) * 1e-5])
    np.testing.assert_array_equal(central_jacobian(return_map, y, return_map(y)), expected)


def test_a_fall_from_a_perturbed_state_gives_no_jacobian():
    assert central_jacobian(lambda z: None, np.zeros(4), np.zeros(4)) is None
