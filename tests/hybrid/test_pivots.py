"""The thesis' discrete pivot-point model and its convergence to exact rolling.

Expected values:
* pivot placement: arc lengths between pivots by quadrature of the smooth shape;
* transitions: physical invariants (angular momentum about the new pivot; of the
  swing leg about the hip for the rigid transition; the swing rate for A4),
  energy not increased by a rigid impact, and the thesis' eq 3.20 written out;
* the rolling disk against g sin(phi) t^2 / 2, the walker against gaitopt's exact
  rolling gait, the A4 variant against its derived continuous limit; the bound
  constants C (|error| <= C / e) come from `make pivots`, results/pivots/REPORT.md
  (largest |error| x e over e = 10 ... 5000).
"""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

import gaitopt.hybrid.pivots as pivots
from gaitopt.cli import main
from gaitopt.hybrid.simulation import simulate
from gaitopt.hybrid.steps import SimulationSettings
from gaitopt.model.keys import PivotImpact
from gaitopt.model.problem import load
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.orbit import solve
from gaitopt.studies.pivot_study import (
    a4_limit_gait,
    a4_limit_settled,
    disk_problem,
    disk_study,
    envelope,
    fitted_order,
)

ROOT = Path(__file__).resolve().parents[2]
ROLLOVER = load(ROOT / "problems" / "rollover_gain08.toml")

# From results/pivots (walker study, thesis walker, rigid transition): the
# smallest C with |step period error| <= C / e, and the same for the inter-leg angle.
C_PERIOD_RIGID = 0.0193   # s   (study: 0.0192, at e = 10)
C_ANGLE_RIGID = 0.0484    # rad (study: 0.0483, at e = 10)
C_PERIOD_A4_LIMIT = 0.013  # s against the A4 limit
C_DISK = 1.44              # m   (disk study: 1.431, at NP = 10)


def pivoted(problem, count, impact="rigid"):
    return problem.with_values({"model": "pivots", "pivots": count, "pivot_impact": impact})


def test_pivots_are_equally_spaced_in_arc_length_on_the_shape():
    foot = ROLLOVER.legs[0].foot
    points, sigmas = pivots.pivot_points(foot, 25)
    geometry = foot.geometry()
    ends = geometry.end_values(foot.values())
    assert points[0, 0] == pytest.approx(ends["heel"]) and points[-1, 0] == pytest.approx(ends["toe"])
    assert np.allclose(geometry.profile_values(foot.values(), points[:, 0]), points[:, 1], atol=1e-14)

    def slope(x, h=1e-7):
        y = geometry.profile_values(foot.values(), [x - h, x + h])
        return (y[1] - y[0]) / (2 * h)

    arcs = [quad(lambda x: math.sqrt(1 + slope(x) ** 2), a, b, epsabs=1e-13, epsrel=1e-12)[0]
            for a, b in zip(points[:-1, 0], points[1:, 0])]
    assert np.allclose(arcs, arcs[0], rtol=1e-9)
    assert np.allclose(np.diff(sigmas), arcs[0], rtol=1e-9)


def transition_case(impact):
    """A walker state rotating about pivot a just as pivot b (ahead) touches."""
    problem = pivoted(ROLLOVER, 40, impact)
    model = WalkerModel(problem)
    f, body = model.functions(0), model.body(0)
    points, sigmas = pivots.pivot_points(problem.legs[0].foot, 40)
    a, b = points[15], points[16]
    seg_a = pivots.pivot_segment(a, sigmas[15])
    seg_b = pivots.pivot_segment(b, sigmas[15] + np.linalg.norm(b - a))
    theta = math.atan2(b[1] - a[1], b[0] - a[0])
    x = np.array([theta, -0.3, 1.4, -1.1])
    x_plus = np.array(pivots.transition_function(PivotImpact(impact))(x, body, seg_a, seg_b), dtype=float).ravel()
    return problem, model, f, body, seg_a, seg_b, x, x_plus


def momenta(f, body, seg, x, about):
    """Whole walker about point `about`, and the swing leg about the hip."""
    points = np.array(f.points(x, body, seg), dtype=float)
    v = np.array(f.velocities(x, body, seg), dtype=float)
    masses = (body[2], body[3], body[6])
    positions = (points[:, 1], points[:, 2], points[:, 3])

    def cross(p, q):
        return p[0] * q[1] - p[1] * q[0]

    whole = sum(m * cross(p - about, v[:, i]) for i, (m, p) in enumerate(zip(masses, positions)))
    swing = masses[2] * cross(positions[2] - positions[0], v[:, 2])
    return whole, swing


@pytest.mark.parametrize("impact", ["rigid", "thesis"])
def test_pivot_transition_invariants(impact):
    problem, model, f, body, seg_a, seg_b, x, x_plus = transition_case(impact)
    assert x_plus[:2] == pytest.approx(x[:2], abs=0)  # configuration unchanged
    # the new pivot's position, in the frame of the post-transition kinematics
    points_b = np.array(f.points(x, body, seg_b), dtype=float)
    th = x[0]
    contact = points_b[:, 0] + seg_b[0] * np.array([math.cos(th), -math.sin(th)]) + \
        seg_b[1] * np.array([math.sin(th), math.cos(th)])
    assert abs(contact[1]) < 1e-14  # pivot b is on the slope
    whole_before, swing_before = momenta(f, body, seg_a, x, contact - (points_b[:, 0] - np.array(
        f.points(x, body, seg_a), dtype=float)[:, 0]))
    whole_after, swing_after = momenta(f, body, seg_b, x_plus, contact)
    assert whole_after == pytest.approx(whole_before, rel=1e-13)
    if impact == "rigid":
        assert swing_after == pytest.approx(swing_before, rel=1e-12)
        energy_before = float(f.energy(x, body, seg_a))
        energy_after = float(f.energy(x_plus, body, seg_b))
        assert energy_after <= energy_before + 1e-12 * abs(energy_before)
    else:
        assert x_plus[3] == x[3]  # A4: the swing leg keeps its angular velocity


def test_thesis_transition_equals_eq_3_20():
    """Eq 3.19-3.21 written out (equal legs m, hip m_H, c = b = l - a): theta_vs'+ = H11 theta_vs'-.

    Virtual legs from pivot i-1 (a) and pivot i (b) to the hip and to the stance
    leg's mass; angles are those of the vectors, so only their differences enter.
    """
    problem, model, f, body, seg_a, seg_b, x, x_plus = transition_case("thesis")
    m_h, m, l_leg, a_com = body[2], body[3], body[4], body[5]
    c = l_leg - a_com
    th_s, th_ns, w_s = x[0], x[1], x[2]
    ey = np.array([math.sin(th_s), math.cos(th_s)])
    ex = np.array([math.cos(th_s), -math.sin(th_s)])

    def world(point):  # shank-frame point, relative to the ankle, in the slope frame
        return point[0] * ex + point[1] * ey

    hip, com = l_leg * ey, a_com * ey
    pa, pb = world(seg_a[:2]), world(seg_b[:2])
    l_prev, l_new = hip - pa, hip - pb
    a_prev, a_new = com - pa, com - pb

    def angle(v):
        return math.atan2(v[0], v[1])

    swing_dir = np.array([math.sin(th_ns), math.cos(th_ns)])
    h11 = ((m * np.linalg.norm(a_new) * np.linalg.norm(a_prev) * math.cos(angle(a_new) - angle(a_prev))
            + (m_h + m) * np.linalg.norm(l_new) * np.linalg.norm(l_prev) * math.cos(angle(l_new) - angle(l_prev))
            - m * c * np.linalg.norm(l_prev) * math.cos(angle(l_prev) - angle(swing_dir)))
           / (m_h * np.linalg.norm(l_new) ** 2 + m * np.linalg.norm(a_new) ** 2 + m * np.linalg.norm(l_new) ** 2
              - m * c * np.linalg.norm(l_new) * math.cos(angle(l_new) - angle(swing_dir))))
    # H12 = 0 (eq 3.21): the swing rate's own terms before and after are equal and cancel.
    assert x_plus[2] == pytest.approx(h11 * w_s, rel=1e-12)


def test_chunked_segments_equal_event_resolved_integration(monkeypatch, rollover_gait):
    """The compiled chunk map against CVODES with event location, segment by segment."""
    problem = pivoted(ROLLOVER, 40)
    start = rollover_gait.state0
    fast = simulate(problem, start, 2)

    class Refusing:
        """Stands in for the chunk map: every segment goes to the event-resolved path."""

        def __init__(self, real):
            self.real = real

        def __call__(self, *args):
            x_plus, info = self.real(*args)
            info = np.array(info, dtype=float).reshape(8, -1, order="F")
            info[1, :] = 1.0  # residual too large: refuse
            return x_plus, info

    original = pivots.PivotStance.__init__

    def init(self, *args, **kw):
        original(self, *args, **kw)
        self.chunk, self.segment = Refusing(self.chunk), Refusing(self.segment)

    monkeypatch.setattr(pivots.PivotStance, "__init__", init)
    slow = simulate(problem, start, 2)
    # Both locate the segment ends and the heel strike to ~1e-11 s (CVODES at
    # rtol 1e-12, restarted at each of the 40 pivots); at heel strike the swing
    # leg accelerates at ~50 rad/s^2, so its rate differs by ~50 x 1e-11.
    for a, b in zip(fast.steps, slow.steps):
        assert a.step_period == pytest.approx(b.step_period, abs=2e-10)
        difference = np.abs(np.array(a.state_end) - np.array(b.state_end))
        assert np.max(difference[:3]) < 1e-10 and difference[3] < 2e-9


@pytest.mark.parametrize("impact", ["rigid", "thesis"])
def test_compiled_segment_maps_walk_the_virtual_machines_steps_bit_for_bit(monkeypatch, rollover_gait, impact):
    """From NATIVE_FROM_PIVOTS pivots on, the segment maps run as compiled C; the walk,
    with its trajectory, is the virtual machine's to the last bit."""
    problem = pivoted(ROLLOVER, pivots.NATIVE_FROM_PIVOTS + 37, impact)
    stance = pivots.PivotStance(WalkerModel(problem), 0, SimulationSettings())
    if not stance.native.compiled:
        pytest.skip(f"no compiled code on this machine: {stance.native.reason}")
    assert stance.chunk.function.class_name() == "External"
    compiled = simulate(problem, rollover_gait.state0, 2, record=True)
    monkeypatch.setenv("GAITOPT_NATIVE", "0")
    interpreted = simulate(problem, rollover_gait.state0, 2, record=True)
    np.testing.assert_array_equal(compiled.final_state, interpreted.final_state)
    assert [s.step_period for s in compiled.steps] == [s.step_period for s in interpreted.steps]
    np.testing.assert_array_equal(np.array(compiled.trajectory.state), np.array(interpreted.trajectory.state))
    assert compiled.trajectory.time == interpreted.trajectory.time
    assert len(compiled.trajectory.time) > 2 * 100   # the chunk map took most segments


def test_rolling_disk_converges_at_first_order():
    """NP pivots over 6 m of the disk.  The error obeys |error| <= C / NP with the
    study's C; beyond the sign change it is negative (impact dissipation) and
    tends to the dissipation estimate -0.2997 m / (NP - 1) from above (a positive
    correction that decays like NP^(-3/2)), so the local order tends to 1."""
    counts = np.array([10, 40, 160, 2560, 5120, 10240])
    rows = disk_study(tuple(int(n) for n in counts))
    errors = np.array([r["error_m"] for r in rows])
    assert np.all(np.abs(errors) <= C_DISK / counts)
    large = counts >= 2560
    ratio = errors[large] / (-0.2997 / (counts[large] - 1))
    assert np.all(np.diff(ratio) > 0) and np.all((0.5 < ratio) & (ratio < 1))
    assert 0.7 <= fitted_order(counts[-2:], errors[-2:]) <= 1.3
    assert disk_problem(10).legs[0].foot.radius == 10.0


def test_walker_rigid_transition_tends_to_exact_rolling(rollover_gait):
    rolling = rollover_gait.steps[0]
    counts = np.array([10, 20, 40, 80, 160])
    period_errors, angle_errors = [], []
    for count in counts:
        gait = solve(pivoted(ROLLOVER, int(count)))
        assert gait.converged
        period_errors.append(gait.steps[0].step_period - rolling.step_period)
        angle_errors.append(gait.steps[0].interleg_angle - rolling.interleg_angle)
        assert gait.cost_of_transport == pytest.approx(math.sin(ROLLOVER.slope), rel=1e-9)
    for errors, bound in ((period_errors, C_PERIOD_RIGID), (angle_errors, C_ANGLE_RIGID)):
        errors = np.array(errors)
        assert np.all(np.abs(errors) <= bound / counts)
        idx = envelope(counts, errors)
        assert 0.7 <= fitted_order(counts[idx], errors[idx]) <= 1.3


def test_thesis_value_of_e_against_exact_rolling(rollover_gait):
    """e = 3000 (the thesis' choice) agrees with exact rolling to the predicted C / e."""
    rolling = rollover_gait.steps[0]
    gait = solve(pivoted(ROLLOVER, 3000))
    assert gait.converged
    assert abs(gait.steps[0].step_period - rolling.step_period) <= C_PERIOD_RIGID / 3000
    assert abs(gait.steps[0].interleg_angle - rolling.interleg_angle) <= C_ANGLE_RIGID / 3000


def test_thesis_transition_tends_to_its_own_limit_not_to_rolling(rollover_gait):
    rolling = rollover_gait
    limit_period, _ = a4_limit_gait(ROLLOVER, rolling.state0)
    errors = []
    for count in (40, 160):
        gait = solve(pivoted(ROLLOVER, count, "thesis"))
        assert gait.converged
        errors.append(gait.steps[0].step_period - limit_period)
        assert abs(errors[-1]) <= C_PERIOD_A4_LIMIT / count
    # ... and that limit is not exact rolling: about 3.6 % longer steps
    assert limit_period / rolling.steps[0].step_period - 1 == pytest.approx(0.0364, abs=2e-3)


def test_the_a4_limit_gait_by_shooting_is_the_one_its_independent_walk_settles_to(rollover_gait):
    """The shooting route of `a4_limit_gait` (checked by one period of scipy's DOP853) and
    the walk of scipy's DOP853 alone, settled from the rolling gait, give the same gait."""
    from gaitopt.model.keys import ContactModel

    period, angle = a4_limit_gait(ROLLOVER, rollover_gait.state0)
    a4 = ROLLOVER.with_values({"model": ContactModel.A4_LIMIT.value})
    settled_period, settled_angle = a4_limit_settled(a4, rollover_gait.state0, 1, 1e-9, 500)
    assert period == pytest.approx(settled_period, abs=1e-8)
    assert angle == pytest.approx(settled_angle, abs=1e-8)


def test_pivot_multipliers_are_those_of_the_foot_ending_at_the_heel_strike_contact(rollover_gait):
    """The pivot model's multipliers tend to rolling's only where rolling's contact has
    reached the toe at heel strike (docs/theory/pivots.md#multipliers).  Within one smooth
    piece of the pivot model's return map the last pivot reached is fixed on the foot, so
    the model responds to a small perturbation as the rolling walker whose forefoot ends
    at its heel-strike contact (the contact pinned at that toe), not as rolling, whose
    contact moves with the state.  Expected values: gaitopt's rolling gaits of those feet;
    the tolerances are first order in 1/e (agreement measured: 5e-4 at e = 300, 3e-4 at
    e = 1000; the difference from unpinned rolling 0.08)."""
    def multipliers(gait):
        assert gait.converged
        return np.sort_complex(gait.floquet_multipliers)

    # Thesis foot (forefoot 16 cm): rolling's contact reaches the toe before heel strike.
    assert rollover_gait.steps[0].phases[-1] == "toe"
    assert np.max(np.abs(multipliers(solve(pivoted(ROLLOVER, 300))) - multipliers(rollover_gait))) < 3e-3
    # Forefoot 40 cm: heel strike comes with the contact on the forefoot parabola, 17 cm out.
    long = ROLLOVER.with_values({"leg.foot.forefoot_length": 0.40})
    rolling = solve(long)
    contact = rolling.steps[0].forefoot_length_used
    assert rolling.steps[0].phases[-1] == "forefoot" and 0.16 < contact < 0.18
    pinned = solve(long.with_values({"leg.foot.forefoot_length": contact - 3e-4}))
    assert pinned.steps[0].phases[-1] == "toe"
    pivot = multipliers(solve(pivoted(long, 1000)))
    assert np.max(np.abs(pivot - multipliers(pinned))) < 2e-3
    assert np.max(np.abs(pivot - multipliers(rolling))) > 0.05


def test_commands_accept_the_pivot_model(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["solve", "problems/rollover_gain08.toml", "--set", "model=pivots", "--set", "pivots=30",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["converged"] and out["steps"][0]["phases"] == ["30 pivots"]
    assert main(["simulate", "problems/rollover_gain08.toml", "--set", "model=pivots", "--set", "pivots=30",
                 "--set", "pivot_impact=thesis", "--steps", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["outcome"] == "walked" and len(out["steps"]) == 2 and out["ground_contact"] is None
    # Its stance foot is not judged, and the text says so rather than leaving the line out.
    for command in ("solve", "simulate"):
        assert main([command, "problems/rollover_gain08.toml", "--set", "model=pivots", "--set", "pivots=30"]) == 0
        assert "ground contact: not judged for the pivot model" in capsys.readouterr().out
    assert main(["check", "problems/goswami.toml", "--set", "pivots=1"]) == 2
    assert "'pivots' = 1" in capsys.readouterr().err
    assert SimulationSettings().rtol == 1e-12
