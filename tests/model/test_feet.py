"""Roll-over shape geometry (thesis Section 3.2.1, eq 3.1-3.6, and eq 4.20).

Expected values come from the shape's definition itself, evaluated by an
independent route: slopes by central differences of the profile f(x), arc
lengths by adaptive quadrature of sqrt(1 + f'(x)^2).
"""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import quad

from gaitopt.model.feet import ArcFoot, ParabolaFoot, RolloverFoot
from gaitopt.model.shapes import parabola_arc, parabola_tangent_at_arc, segment_contact

ROLLOVER_MID = RolloverFoot(hindfoot_gain=0.5, midfoot_gain=1.0, forefoot_gain=0.81,
                            hindfoot_length=0.09, midfoot_length=0.02, forefoot_length=0.17,
                            midfoot_vertex_offset=0.004, midfoot_centre=0.003)
ROLLOVER_NOMID = RolloverFoot(hindfoot_gain=0.8, midfoot_gain=0.0, forefoot_gain=0.5,
                              hindfoot_length=0.16, midfoot_length=0.0, forefoot_length=0.12)
PARABOLA = ParabolaFoot(gain=1.5, vertex_offset=0.02, hindfoot_arc=0.03, forefoot_arc=0.14)
ARC = ArcFoot(radius=0.3, hindfoot_arc=0.05, forefoot_arc=0.12)
SHAPES = [ROLLOVER_MID, ROLLOVER_NOMID, PARABOLA, ARC]


def profile(foot, x):
    return foot.geometry().profile_values(foot.values(), x)


def slope(foot, x, h=1e-7):
    return (profile(foot, x + h) - profile(foot, x - h)) / (2 * h)


def arc_length(foot, x0, x1):
    """Signed arc length of the profile between x0 and x1 by quadrature."""
    value, _ = quad(lambda x: math.sqrt(1 + slope(foot, x)[0] ** 2), x0, x1,
                    epsabs=1e-13, epsrel=1e-12, limit=200)
    return value


def contact(seg, theta):
    c = segment_contact(ca.DM(seg), theta)
    return tuple(float(v) for v in c)


@pytest.mark.parametrize("foot", [ROLLOVER_MID, ROLLOVER_NOMID])
def test_rollover_is_c1_at_s2_and_s3(foot):
    """At each joint the two adjacent parabolas (eq 3.1) agree in value and slope."""
    ends = foot.geometry().end_values(foot.values())
    rolling = [seg for kind, seg in zip(foot.phases().kinds, foot.phases().segments)
               if kind.rolling]
    joints = [ends["hindfoot_end"], ends["forefoot_start"]][: len(rolling) - 1]
    if len(rolling) == 2:  # no midfoot: one joint, at the ankle
        joints = [0.0]
    for joint, left, right in zip(joints, rolling[:-1], rolling[1:]):
        def value(seg):
            return seg[1] + (joint - seg[0]) ** 2 / seg[2]

        def derivative(seg):
            return 2 * (joint - seg[0]) / seg[2]

        assert value(left) == pytest.approx(value(right), abs=1e-16)
        assert derivative(left) == pytest.approx(derivative(right), abs=1e-15)
        # and the profile itself is continuous across the joint
        eps = 1e-9
        below, above = profile(foot, [joint - eps, joint + eps])
        assert abs(above - below) <= 2 * eps * abs(derivative(left)) + 1e-15


def test_rollover_curvature_jumps_at_joints():
    """The joints are C1 but not C2: the gains differ (that is why they are phase boundaries)."""
    foot = ROLLOVER_MID
    ends = foot.geometry().end_values(foot.values())
    joint, h = ends["hindfoot_end"], 1e-4
    second_left = (profile(foot, joint - 3 * h) - 2 * profile(foot, joint - 2 * h) + profile(foot, joint - h))[0] / h**2
    second_right = (profile(foot, joint + h) - 2 * profile(foot, joint + 2 * h) + profile(foot, joint + 3 * h))[0] / h**2
    assert second_left == pytest.approx(2 / foot.hindfoot_gain, rel=1e-4)
    assert second_right == pytest.approx(2 / foot.midfoot_gain, rel=1e-4)


@pytest.mark.parametrize("foot", SHAPES)
def test_shape_passes_through_the_ankle(foot):
    assert abs(profile(foot, [0.0])[0]) < 1e-15


def test_midfoot_vertex_at_h():
    """Eq 3.2: the midfoot's zero-slope point is at x = h, y = -h^2 / r_m."""
    foot = ROLLOVER_MID
    h = foot.midfoot_vertex_offset
    assert abs(slope(foot, np.array([h]))[0]) < 1e-8
    assert profile(foot, [h])[0] == pytest.approx(-h**2 / foot.midfoot_gain, abs=1e-15)


@pytest.mark.parametrize("foot", SHAPES)
def test_segments_follow_the_shape(foot):
    """Every rolling segment's contact point lies on the profile, with slope tan(theta),
    and its arc coordinate matches quadrature from the ankle."""
    phases = foot.phases()
    bounds = np.concatenate([[-1.2], phases.boundaries, [1.2]])
    for k, (kind, seg) in enumerate(zip(phases.kinds, phases.segments)):
        if not kind.rolling:
            continue
        for theta in np.linspace(bounds[k], bounds[k + 1], 7)[1:-1]:
            cx, cy, sigma = contact(seg, theta)
            assert cy == pytest.approx(profile(foot, [cx])[0], abs=1e-14)
            assert slope(foot, np.array([cx]))[0] == pytest.approx(math.tan(theta), abs=1e-7)
            assert sigma == pytest.approx(arc_length(foot, 0.0, cx), abs=1e-11)


@pytest.mark.parametrize("foot", SHAPES)
def test_heel_and_toe_pivots_are_the_shape_ends(foot):
    phases = foot.phases()
    ends = foot.geometry().end_values(foot.values())
    heel, toe = phases.segments[0], phases.segments[-1]
    assert heel[0] == pytest.approx(ends["heel"], abs=1e-15)
    assert toe[0] == pytest.approx(ends["toe"], abs=1e-15)
    assert heel[1] == pytest.approx(profile(foot, [ends["heel"]])[0], abs=1e-14)
    assert heel[4] == pytest.approx(arc_length(foot, 0.0, ends["heel"]), abs=1e-11)
    assert toe[4] == pytest.approx(arc_length(foot, 0.0, ends["toe"]), abs=1e-11)
    # The boundary angles are the tangent angles at the ends: the contact is
    # continuous where pivoting hands over to rolling.
    first_rolling, last_rolling = phases.segments[1], phases.segments[-2]
    for theta, seg, pivot in ((phases.boundaries[0], first_rolling, heel),
                              (phases.boundaries[-1], last_rolling, toe)):
        cx, cy, sigma = contact(seg, theta)
        assert (cx, cy, sigma) == pytest.approx((pivot[0], pivot[1], pivot[4]), abs=1e-14)


def test_rollover_horizontal_extents():
    foot = ROLLOVER_MID
    ends = foot.geometry().end_values(foot.values())
    c, lm = foot.midfoot_centre, foot.midfoot_length
    assert ends["hindfoot_end"] == pytest.approx(c - lm / 2)
    assert ends["forefoot_start"] == pytest.approx(c + lm / 2)
    assert ends["hindfoot_end"] - ends["heel"] == pytest.approx(foot.hindfoot_length)
    assert ends["toe"] - ends["forefoot_start"] == pytest.approx(foot.forefoot_length)


@pytest.mark.parametrize("foot", [PARABOLA, ARC])
def test_chapter4_arc_lengths_round_trip(foot):
    """Ends placed by arc length from the ankle: quadrature gives the arcs back."""
    ends = foot.geometry().end_values(foot.values())
    assert arc_length(foot, ends["heel"], 0.0) == pytest.approx(foot.hindfoot_arc, abs=1e-11)
    assert arc_length(foot, 0.0, ends["toe"]) == pytest.approx(foot.forefoot_arc, abs=1e-11)


@pytest.mark.parametrize("gain", [1e-3, 0.1, 1.0, 2.5, 100.0])
def test_parabola_arc_inverse(gain):
    for arc in (-3.0, -0.14, -1e-6, 0.0, 1e-9, 0.03, 0.5, 7.0):
        t = float(parabola_tangent_at_arc(gain, arc))
        assert float(parabola_arc(gain, t)) == pytest.approx(arc, rel=1e-14, abs=1e-16)


def test_small_gain_tends_to_point_foot():
    """Gain -> 0: at any leg angle the contact point and the rolled arc vanish like the gain."""
    thetas = np.linspace(-0.5, 0.5, 11)
    previous = None
    for gain in (1e-2, 1e-3, 1e-4):
        foot = ParabolaFoot(gain=gain, vertex_offset=0.0, hindfoot_arc=0.05, forefoot_arc=0.05)
        phases = foot.phases()
        worst = 0.0
        for theta in thetas:
            seg = phases.segments[phases.index(theta)]
            cx, cy, sigma = contact(seg, theta)
            worst = max(worst, abs(cx), abs(cy), abs(sigma))
        assert worst < gain
        if previous is not None:
            assert worst == pytest.approx(previous / 10, rel=1e-6)  # linear in the gain
        previous = worst


@pytest.mark.parametrize("gain", [1e-3, 1.5, 100.0])
def test_parabola_arc_inverse_is_smooth_at_zero_arc(gain):
    """dt/darc = 2 / r at arc 0 (finite: a foot of zero arc is differentiated by the
    continuation, whose Jacobian multiplies it by the parameter's derivative)."""
    import casadi as ca

    arc = ca.SX.sym("arc")
    slope = ca.Function("d", [arc], [ca.jacobian(parabola_tangent_at_arc(gain, arc), arc)])
    for at in (0.0, 1e-12, -1e-12):
        assert float(slope(at)) == pytest.approx(2 / gain, rel=1e-9)
