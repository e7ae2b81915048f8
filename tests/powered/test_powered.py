"""Powered walking (gaitopt.powered): the passive special case, Kuo's (2002) impulsive
analysis of the simplest walking model, energy balance, the open-loop multipliers
against the independent simulation, and the push-off's work."""

import math

import casadi as ca
import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitopt.hybrid.events import min_heel_strike_gap
from gaitopt.model.problem import load
from gaitopt.model.walker import GRAVITY, HIP_MASS, STANCE_MASS, SWING_MASS
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.settings import GaitError, OrbitSettings
from gaitopt.periodic.shooting import parameter_vector
from gaitopt.powered.actuators import (
    Actuator,
    OpenLoopSettings,
    PoweredSettings,
    parse_actuators,
)
from gaitopt.powered.dynamics import push_off_work
from gaitopt.powered.optimize import judge_open_loop, optimize
from gaitopt.powered.system import powered_system, system_of
from gaitopt.powered.verify import replay
from gaitopt.powered.walk import OpenLoopWalk, WalkKind

PUSH = (Actuator.PUSH_OFF, Actuator.HIP_SPRING)
STANCE = (Actuator.STANCE_TORQUE, Actuator.HIP_SPRING)


@pytest.fixture(scope="module")
def simplest():
    """Kuo's walker: the simplest walking model on level ground."""
    return load("simplest_walker").with_values({"slope_deg": 0})


@pytest.fixture(scope="module")
def kuo_gaits(simplest):
    """The least-work push-off and stance-torque gaits at speed 0.3, step length 0.4 (10
    intervals: the stance torque's impulse-like optimum converges slowly on finer grids)."""
    out = {}
    for name, actuators in (("push", PUSH), ("stance", STANCE)):
        gait = optimize(simplest, actuators=actuators, speed=0.3, step_length=0.4, ignore_scuffing=True,
                        guess_slope_deg=0.5, intervals=10)
        assert gait.converged, gait.reason
        out[name] = gait
    return out


def kuo_terms(gait):
    """(speed before heel strike, half inter-leg angle) of a simplest-walker gait."""
    step = gait.steps[0]
    return abs(step.heel_strike_state[2]) * gait.problem.legs[0].length, step.inter_leg_angle / 2


def test_targets_and_verification(kuo_gaits):
    """Both optima meet the targets, and the independent simulation reproduces them."""
    for gait in kuo_gaits.values():
        assert gait.speed == pytest.approx(0.3, abs=1e-9)
        assert gait.step_length == pytest.approx(0.4, abs=1e-9)
        assert gait.verification_error < 1e-8
        # No power changes sign within an interval here: the NLP's work is the simulated one.
        assert gait.positive_work_per_step == pytest.approx(gait.positive_work_per_step_nlp, rel=1e-6)


def test_push_off_is_kuos_impulse(kuo_gaits):
    """Kuo's idealised push-off (point mass, the leg massless): it leaves the speed
    unchanged through the collision and costs (M/2) v-^2 tan^2 alpha; the legs' mass of
    1e-5 M bounds the difference."""
    gait = kuo_gaits["push"]
    v, alpha = kuo_terms(gait)
    expected = 0.5 * gait.problem.total_mass * v**2 * math.tan(alpha) ** 2
    assert gait.positive_work_per_step == pytest.approx(expected, rel=1e-4)
    assert gait.steps[0].collision_loss == pytest.approx(expected, rel=1e-4)


def test_stance_torque_restores_the_full_collision(kuo_gaits):
    """Without push-off the collision takes (M/2) v-^2 sin^2 2 alpha (Kuo 2002)."""
    gait = kuo_gaits["stance"]
    v, alpha = kuo_terms(gait)
    expected = 0.5 * gait.problem.total_mass * v**2 * math.sin(2 * alpha) ** 2
    assert gait.steps[0].collision_loss == pytest.approx(expected, rel=1e-4)


def test_push_off_costs_about_a_quarter(kuo_gaits):
    """The ratio of the two optima follows 4 cos^4 alpha (4 for short steps) to 1 %: the
    stance torque also spreads its work over a first interval rather than an impulse."""
    ratio = kuo_gaits["stance"].positive_work_per_step / kuo_gaits["push"].positive_work_per_step
    _, alpha = kuo_terms(kuo_gaits["push"])
    assert ratio == pytest.approx(4 * math.cos(alpha) ** 4, rel=0.01)
    assert 3.5 < ratio < 4


def test_energy_balance_on_level_ground(kuo_gaits):
    """On level ground every joule the actuators give, the collision takes (a period)."""
    for gait in kuo_gaits.values():
        net = sum(gait.work_per_step.values())
        assert net == pytest.approx(gait.collision_loss_per_step, rel=1e-9, abs=1e-12)


def test_open_loop_multipliers_against_the_simulation(kuo_gaits, simplest):
    """The multipliers from the shooting Jacobian equal those of the simulated return map
    (central differences of `replay` on the heel-strike section, step 1e-6)."""
    gait = kuo_gaits["push"]
    system = powered_system(tuple(leg.foot.structure for leg in simplest.legs),
                            tuple(len(leg.foot.values()) for leg in simplest.legs), gait.plan, gait.actuators)
    p = parameter_vector(simplest)
    gap = min_heel_strike_gap(simplest, OrbitSettings().simulation)
    normal = np.array(system.section_normal(gait.state0, p)).ravel()
    tangent = scipy.linalg.null_space(normal[None, :])
    eps = 1e-6
    columns = []
    for d in tangent.T:
        ends = [replay(system, simplest, gait.w, p, gap, gait.state0 + s * eps * d, scuffing=True) for s in (1, -1)]
        assert all(end.ok for end in ends), [end.reason for end in ends]
        columns.append((ends[0].final_state - ends[1].final_state) / (2 * eps))
    simulated = np.linalg.eigvals(tangent.T @ np.column_stack(columns))
    assert np.sort(np.abs(simulated)) == pytest.approx(np.sort(np.abs(gait.floquet_multipliers)), abs=1e-6)


@pytest.mark.parametrize("name", ["goswami", "rollover_gain08"])
def test_no_actuators_is_the_passive_gait(name):
    """With no actuators on the problem's own slope the NLP's answer is the passive gait
    that `solve` finds, with the same multipliers (no swing clearance asked beyond the
    passive solve's: the swing foot above the ground where it is ahead)."""
    problem = load(name)
    gait = optimize(problem, actuators=(), guess_slope_deg=problem.slope_deg, swing_clearance=0.0)
    passive = solve(problem, attractor=None)
    assert gait.converged, gait.reason
    assert np.max(np.abs(gait.state0 - passive.state0)) < 1e-8
    assert np.sort(np.abs(gait.floquet_multipliers)) == pytest.approx(
        np.sort(np.abs(passive.floquet_multipliers)), abs=1e-7)
    assert gait.positive_work_per_step == 0
    # The friction the feet need is the passive gait's, in stance and at the heel strike: the
    # powered heel strike's impulse (symbolic momentum) against the passive gait's (central
    # differences of the scanned motion's positions).
    contact = passive.ground_contact
    assert gait.friction_needed == pytest.approx(contact.friction_needed, rel=1e-6)
    assert gait.impact_friction_needed == pytest.approx(contact.impact_friction_needed, rel=1e-6)
    # The passive gaits are stable: the open-loop walk (the passive walk here) comes back
    # at the rate of their multipliers.
    assert passive.stable and gait.open_loop_walk.kind is WalkKind.RETURNS, gait.open_loop_walk.sentence()


def test_no_actuators_with_the_default_guess_slope_is_the_passive_gait():
    """A new user's trial: `optimize rollover_gain08 --actuators none` was infeasible; the
    default guess slope's (1 deg) gait rolls on the parabola alone, the 2 deg gait on the
    heel and toe too, and the phase sequence is held.  The problem's own slope's passive
    gait is the start then."""
    problem = load("rollover_gain08")
    gait = optimize(problem, actuators=())
    assert gait.converged, gait.reason
    assert np.max(np.abs(gait.state0 - solve(problem, attractor=None).state0)) < 1e-8


def test_open_loop_walk_follows_the_multipliers(kuo_gaits):
    """The open-loop walk from a perturbed start goes as the exact multipliers say: it
    departs when the spectral radius exceeds 1 (else returns), and its mismatch with the linearised return
    map over 3 periods, relative to the perturbation, is of the perturbation's order (it
    falls about tenfold when the perturbation does: the walk is the map's first-order
    expansion plus a second-order remainder)."""
    for gait in kuo_gaits.values():
        walk = gait.open_loop_walk
        assert walk.kind is (WalkKind.DEPARTS if gait.spectral_radius > 1 else WalkKind.RETURNS), walk.sentence()
        assert walk.tracking_error < 0.05
        smaller = judge_open_loop(gait, OpenLoopSettings(perturbation=1e-5, max_periods=3))
        assert smaller.tracking_error == pytest.approx(walk.tracking_error / 10, rel=0.3)


def test_level_walking_with_real_legs(goswami):
    """The compass walker (legs of 5 kg) on level ground with push-off and hip torque:
    verified, the swing foot kept above the ground, and the energy balance holds."""
    problem = goswami.with_values({"slope_deg": 0})
    gait = optimize(problem, actuators=(Actuator.PUSH_OFF, Actuator.HIP), speed=0.6, intervals=16)
    assert gait.converged, gait.reason
    assert gait.speed == pytest.approx(0.6, abs=1e-8)
    assert sum(gait.work_per_step.values()) == pytest.approx(gait.collision_loss_per_step, rel=1e-8)
    assert gait.work_per_step["push_off"] > 0
    assert gait.cost_of_transport == pytest.approx(
        gait.positive_work_per_step / (problem.total_mass * problem.gravity * gait.step_length))
    # Assumption A2 at the powered heel strike: the trailing foot leaves the slope.  Walked from
    # the gait's start with the swing leg turning back at 3 rad/s, the collision would drive it
    # into the slope instead, and the simulation says so.
    system, p = system_of(gait), parameter_vector(problem)
    backwards = np.array(gait.state0, dtype=float)
    backwards[3] = -3.0
    run = replay(system, problem, gait.w, p, min_heel_strike_gap(problem, OrbitSettings().simulation),
                 x0=backwards, strict=False)
    assert not run.ok and run.fell and not run.pulled
    assert "just after the heel strike of step 1 the trailing foot moves into the slope at" in run.reason


def numpy_push_off_work(x, body, impulse, direction):
    """The work of an impulse at the hip of the free walker, from the point masses' velocities
    (numpy, written from the definition): KE after minus KE before."""
    th_st, th_sw, w_st, w_sw = x
    m_h, m_st, l_st, a_st, m_sw, l_sw, a_sw, i_st, i_sw = (body[k] for k in (2, 3, 4, 5, 6, 7, 8, 9, 10))
    def de(t):   # d e_y / d theta: the shank x-axis
        return np.array([np.cos(t), -np.sin(t)])

    v_hip = l_st * w_st * de(th_st)                     # point foot: the stance leg turns about its tip

    def kinetic(v):
        vh, ws, ww = v[:2], v[2], v[3]
        v_st = vh - (l_st - a_st) * ws * de(th_st)
        v_sw = vh - (l_sw - a_sw) * ww * de(th_sw)
        return 0.5 * (m_h * vh @ vh + m_st * v_st @ v_st + m_sw * v_sw @ v_sw + i_st * ws**2 + i_sw * ww**2)

    v = np.array([*v_hip, w_st, w_sw])
    # The free walker's mass matrix from its kinetic energy (a quadratic form).
    mass = np.array([[kinetic(a + b) - kinetic(a) - kinetic(b) for b in np.eye(4)] for a in np.eye(4)])
    after = v + np.linalg.solve(mass, np.array([*(impulse * direction), 0, 0]))
    return kinetic(after) - kinetic(v)


@settings(max_examples=30, deadline=None)
@given(st.floats(-0.4, 0.1), st.floats(0.1, 0.5), st.floats(0.2, 2.0), st.floats(-2.0, 2.0),
       st.floats(0.0, 30.0), st.floats(0.05, 0.5), st.floats(0.0, 0.3))
def test_push_off_work_is_the_kinetic_energy_added(th_st, th_sw, w_st, w_sw, impulse, leg_mass, inertia):
    """`push_off_work` (CasADi, the extended mass matrix) against the kinetic energy of the
    point masses before and after the impulse, for point feet and any body."""
    problem = load("goswami")
    body = parameter_vector(problem)[:11].copy()
    body[STANCE_MASS] = body[SWING_MASS] = leg_mass * body[HIP_MASS]
    body[9] = body[10] = inertia
    x = np.array([th_st, th_sw, w_st, w_sw])
    seg = problem.legs[0].foot.phases().segments[0]
    symbols = [ca.SX.sym(name, n) for name, n in (("x", 4), ("body", 11), ("seg", len(seg)), ("P", 1))]
    work, vector = ca.Function("push", symbols, list(push_off_work(*symbols)))(x, body, seg, impulse)
    direction = np.array([np.sin(th_st), np.cos(th_st)])
    assert np.array(vector).ravel() == pytest.approx(impulse * direction, abs=1e-12)
    expected = numpy_push_off_work(x, body, impulse, direction)
    assert float(work) == pytest.approx(expected, rel=1e-10, abs=1e-12 * max(1.0, body[GRAVITY]))


@settings(max_examples=30, deadline=None)
@given(st.floats(-0.45, -0.02), st.floats(0.02, 0.45), st.floats(0.2, 2.0), st.floats(-2.0, 2.0),
       st.floats(0.0, 30.0), st.floats(0.05, 0.5), st.floats(0.0, 0.3))
def test_the_heel_strike_impulses_balance_the_momentum(th_st, th_sw, w_st, w_sw, impulse, leg_mass, inertia):
    """The ground's impulses at a powered heel strike (`powered_heel_strike`, CasADi) against
    the change of the point masses' momentum written in numpy from the definition, for point
    feet and any body: the push P along the trailing leg (contact to hip) and the leading
    foot's impulse, the rest of the change, P_lead = sum m (v+ - v-) - P e."""
    from gaitopt.powered.dynamics import powered_heel_strike

    problem = load("goswami")
    body = parameter_vector(problem)[:11].copy()
    body[STANCE_MASS] = body[SWING_MASS] = leg_mass * body[HIP_MASS]
    body[9] = body[10] = inertia
    m_h, m_st, l_st, a_st, m_sw, l_sw, a_sw = (body[k] for k in (2, 3, 4, 5, 6, 7, 8))
    x = np.array([th_st, th_sw, w_st, w_sw])
    seg = problem.legs[0].foot.phases().segments[0]
    structure = problem.legs[0].foot.structure
    x_plus, _, _, _, grounds = powered_heel_strike(structure, structure)(x, body, seg, [], impulse)
    x_plus, (leading, push) = np.array(x_plus).ravel(), np.array(grounds).T

    def de(t):   # d e_y / d theta, e_y = (sin, cos) in the slope frame
        return np.array([np.cos(t), -np.sin(t)])

    def momentum(th_a, th_b, w_a, w_b, m_a, l_a, c_a, m_b, l_b, c_b):
        """Leg a in stance about its point foot, leg b swinging from the hip."""
        v_hip = l_a * w_a * de(th_a)
        return m_h * v_hip + m_a * c_a * w_a * de(th_a) + m_b * (v_hip - (l_b - c_b) * w_b * de(th_b))

    before = momentum(th_st, th_sw, w_st, w_sw, m_st, l_st, a_st, m_sw, l_sw, a_sw)
    after = momentum(*x_plus, m_sw, l_sw, a_sw, m_st, l_st, a_st)   # the legs' roles swapped
    direction = np.array([np.sin(th_st), np.cos(th_st)])
    scale = 1e-12 * max(1.0, impulse, np.max(np.abs(before)))
    assert push == pytest.approx(impulse * direction, abs=scale)
    assert leading == pytest.approx(after - before - impulse * direction, abs=scale)


def test_a_push_that_would_lift_the_walker_off_the_ground_is_no_gait(kuo_gaits):
    """The optimal push of Kuo's walker, ten times over: the collision would need the ground to
    pull the leading foot down (the walker would leave the ground), and the verification says
    so; the optimum itself is held at both feet by impulses along the legs."""
    gait = kuo_gaits["push"]
    system, p = system_of(gait), parameter_vector(gait.problem)
    w = np.array(gait.w, dtype=float)
    column = system.impulse_columns[0]
    assert w[column] > 0
    w[column] *= 10
    check = replay(system, gait.problem, w, p, 0.0, scuffing=True)
    assert not check.ok and "would need the ground to pull the leading foot down" in check.reason
    assert check.fell and not check.lifted
    assert gait.impact_friction_needed == pytest.approx(math.tan(gait.steps[0].inter_leg_angle / 2), rel=1e-3)


def test_settings_refuse_bad_values():
    for bad in ({"speed": -1.0}, {"intervals": 1}, {"push_off_fraction": 0.0}, {"max_hip_torque": 0.0},
                {"swing_clearance": -0.1}, {"speed": 1.0, "step_length": 1.0, "step_period": 1.0},
                {"actuators": (Actuator.HIP, Actuator.HIP)}):
        with pytest.raises(GaitError):
            PoweredSettings(**bad)
    with pytest.raises(GaitError, match="not one of"):
        parse_actuators("push_off,ankle")
    assert parse_actuators("none") == ()
    named = PoweredSettings(actuators=("push_off", "hip"), objective="cost_of_transport")
    assert named.actuators == (Actuator.PUSH_OFF, Actuator.HIP) and named.objective.value == "cost_of_transport"
    with pytest.raises(GaitError, match="not one of"):
        PoweredSettings(actuators=("foo",))
    with pytest.raises(GaitError, match="needs a slope"):
        optimize(load("goswami").with_values({"slope_deg": 0}), actuators=(Actuator.HIP_SPRING,))
    # 1 m legs on point feet: two legs laid flat reach 2 m, so 2 m is no step (refused before Ipopt).
    with pytest.raises(GaitError, match="reach 2 m"):
        optimize(load("goswami").with_values({"slope_deg": 0}), actuators=(Actuator.PUSH_OFF,), step_length=2.0)


@pytest.fixture(scope="module")
def unequal():
    """Point-foot legs of 5 and 6 kg under a 10 kg hip, on level ground."""
    from gaitopt.model.problem import from_dict

    legs = {"left": {"mass": 5.0, "length": 1.0, "com_from_ankle": 0.5, "foot": {"kind": "point"}},
            "right": {"mass": 6.0, "length": 1.0, "com_from_ankle": 0.5, "foot": {"kind": "point"}}}
    return from_dict({"name": "unequal legs", "slope_deg": 0.0, "hip_mass": 10.0, "legs": legs}, source="<test>")


@pytest.mark.long
def test_an_unpowered_leg_gives_no_push_off_and_symmetry_holds(unequal):
    """A passive leg (a passive prosthesis) pushes off nothing, and the stride it leaves
    is asymmetric; held symmetric in step period, both legs push off and the periods agree."""
    passive = optimize(unequal, actuators=(Actuator.PUSH_OFF, Actuator.HIP), speed=0.6, intervals=10,
                       unpowered_legs=("right",))
    assert passive.converged, passive.reason
    by_leg = {step.stance_leg: step for step in passive.steps}
    assert by_leg["right"].push_off_impulse == 0 and by_leg["left"].push_off_impulse > 0
    assert abs(by_leg["right"].step_period - by_leg["left"].step_period) > 1e-4
    from gaitopt.powered.actuators import Symmetry

    symmetric = optimize(unequal, actuators=(Actuator.PUSH_OFF, Actuator.HIP), speed=0.6, intervals=10,
                         symmetry=Symmetry.STEP_PERIOD)
    assert symmetric.converged, symmetric.reason
    periods = [step.step_period for step in symmetric.steps]
    assert periods[0] == pytest.approx(periods[1], abs=1e-9)
    assert all(step.push_off_impulse > 0 for step in symmetric.steps)
    with pytest.raises(GaitError, match="not a leg"):
        optimize(unequal, unpowered_legs=("prosthetic",))


def test_a_return_after_transient_growth_says_so():
    """A stable gait's deviation may first grow (a non-normal return map) and then shrink
    at the rate of its largest multiplier: the sentence must not read as a contradiction
    (deviations of a level-ground Goswami optimum with its multiplier 0.9966)."""
    walk = OpenLoopWalk(WalkKind.RETURNS, 4, (1.0e-4, 2.43e-4, 2.087e-4, 2.078e-4, 2.071e-4), 0.038)
    sentence = walk.sentence()
    assert "after growing to 2.4e-04" in sentence and "shrinking x0.9966 a period" in sentence
    plain = OpenLoopWalk(WalkKind.RETURNS, 3, (1.0e-4, 5e-5, 2e-5, 1e-5), 0.01).sentence()
    assert plain == "returns to the gait (deviation 1.0e-04 -> 1.0e-05 in 3 periods)"


def test_the_stance_foot_stays_on_the_ground():
    """A new user's trial: the hip alone on 5 deg, a 0.3 m step in 0.6 s: the least-work
    torques pulled the stance foot off the ground (the normal force reached -2.5 body
    weights), and the gait was reported verified.  The independent simulation now watches
    the normal force; the optimum that pulls is solved again with the foot kept pressed, and
    along every interval (sampled on its own DOP853 integration) the force stays positive.
    The force at zero torque is the passive model's ground reaction."""
    from scipy.integrate import solve_ivp

    from gaitopt.model.walker import BODY_SIZE, WalkerModel, step_functions
    from gaitopt.powered.dynamics import actuated_normal_reaction, actuated_ode
    from gaitopt.powered.optimize import solve_nlp
    from gaitopt.powered.system import system_of

    problem = load("goswami", {"slope_deg": 5.0})
    passive = solve(problem)
    model = WalkerModel(problem)
    x, body, phases = passive.state0, model.body(0), model.phases(0)
    zero_torque = actuated_normal_reaction(phases.kinds[0])(x, body, phases.segments[0], [0, 0, 0])
    assert float(zero_torque) == pytest.approx(float(model.functions(0).ground_reaction(x, body, phases.segments[0])[1]),
                                               rel=1e-12)
    gait = optimize(problem, actuators=(Actuator.HIP,), step_length=0.3, step_period=0.6, intervals=10)
    assert gait.converged, gait.reason
    system, p = system_of(gait), parameter_vector(problem)
    pulled, _, _ = solve_nlp(system, problem, gait.settings, p, gait.w, min_heel_strike_gap(problem, OrbitSettings().simulation))
    assert replay(system, problem, pulled, p, 0.0).lifted
    w = np.asarray(gait.w)
    f = step_functions(*system.structures)
    _, segs = f.stance_phases(p[BODY_SIZE:BODY_SIZE + system.foot_sizes[0]])
    least = np.inf
    for k, j, _, cols in system.interval_columns():
        phase = system.plan[k].phases[j]
        seg = np.array(segs)[phase.phase]
        u = np.array(system.control_vector(w, cols), dtype=float).ravel()
        ode, reaction = actuated_ode(phase.kind), actuated_normal_reaction(phase.kind)
        run = solve_ivp(lambda t, y: np.array(ode(y, p[:BODY_SIZE], seg, u), dtype=float).ravel(),
                        (0, w[cols.duration]), w[cols.node], method="DOP853", rtol=1e-11, atol=1e-11,
                        dense_output=True)
        least = min(least, min(float(reaction(run.sol(t), p[:BODY_SIZE], seg, u))
                               for t in np.linspace(0, w[cols.duration], 41)))
    assert 0 < least < 0.05 * problem.total_mass * problem.gravity   # pressed, and the limit is active


def test_a_normal_force_dipping_through_zero_between_integration_steps_is_a_lift_off():
    """A new user's powered amputee gait (level ground, 1 m/s, passive prosthesis, equal step
    periods) was reported verified, yet in the first interval of its second step the stance
    foot's normal force falls from +0.42 N to -0.12 N 0.6 ms in and is back at 20 N by the
    interval's end: DOP853 took three steps there, positive at each, and its event saw no
    sign change.  The dense output, sampled within each step and refined around its least
    value, finds the dip (the trial's own 2001-point sampling: -0.12 N at 0.6 ms).

    The same gait's first heel strike needs the ground to pull the leading foot down (its
    push-off of 17 N s launches the walker), which the verification now finds first: the dip
    is looked for on the interval's own integration, from the NLP's node."""
    from pathlib import Path

    from scipy.integrate import solve_ivp

    from gaitopt.model.walker import BODY_SIZE, step_functions, swap_roles
    from gaitopt.powered.dynamics import actuated_normal_reaction, actuated_ode
    from gaitopt.powered.saved import load_powered, system_of
    from gaitopt.powered.verify import ATOL, RTOL, first_zero_of_dip

    saved = load_powered(Path(__file__).parent.parent / "data" / "powered_dip.json", verify=False)
    problem, system, w = saved.problem, system_of(saved), np.asarray(saved.w, dtype=float)
    p = parameter_vector(problem)
    check = replay(system, problem, w, p, min_heel_strike_gap(problem, OrbitSettings().simulation))
    assert not check.ok and check.pulled and "heel strike of step 1 would need the ground to pull" in check.reason
    # The NLP's own value of that impulse (its Runge-Kutta states; what `landing` constrains)
    # is the verification's -2.358 N s, and the second strike's is positive.
    first, second = system.values("impact_normals", w, p).ravel()
    assert f"is {first:.4g} N s" in check.reason and second > 0
    step, cols = system.plan[1], system.columns[1][0][0]
    body = p[:BODY_SIZE] if step.stance == 0 else np.array(swap_roles(list(p[:BODY_SIZE])), dtype=float).ravel()
    sizes = system.foot_sizes
    foot = p[BODY_SIZE:BODY_SIZE + sizes[0]] if step.stance == 0 else p[BODY_SIZE + sizes[0]:]
    _, segs = step_functions(system.structures[step.stance], system.structures[1 - step.stance]).stance_phases(foot)
    seg = np.array(segs)[step.phases[0].phase]
    u = np.array(system.control_vector(w, cols), dtype=float).ravel()
    ode, reaction = actuated_ode(step.phases[0].kind), actuated_normal_reaction(step.phases[0].kind)
    h = float(w[cols.duration])
    sol = solve_ivp(lambda t, y: np.array(ode(y, body, seg, u), dtype=float).ravel(), (0, h), w[cols.node],
                    method="DOP853", rtol=RTOL, atol=ATOL, dense_output=True)
    assert all(float(reaction(y, body, seg, u)) > 0 for y in sol.y.T)   # positive at every step of DOP853
    # its zero, before the least of -0.12 N
    (zero,) = first_zero_of_dip(sol, h, lambda t, y: float(reaction(y, body, seg, u)))
    assert zero == pytest.approx(0.0003226, abs=1e-7)


def test_the_strike_rate_is_the_height_change_along_the_motion():
    """`strike_rate` (the NLP's heel-strike condition) against the swing foot's height along
    a DOP853 integration of the actuated ODE, by a central difference (h = 1e-5 s: the
    difference's error, h^2 times the third derivative, is about 1e-10 m/s), at a state of
    the Goswami walker and of the roll-over walker, under torques."""
    from scipy.integrate import solve_ivp

    from gaitopt.model.walker import WalkerModel
    from gaitopt.powered.dynamics import actuated_ode, strike_rate

    for name in ("goswami", "rollover_gain08"):
        problem = load(name)
        gait = solve(problem)
        model = WalkerModel(problem)
        body, phases = model.body(0), model.phases(0)
        f, swing = model.functions(0), model.foot(1)
        kind, seg = phases.kinds[0], phases.segments[0]
        u = np.array([0.3, -0.2, 1.5])
        ode = actuated_ode(kind)
        x0 = np.asarray(gait.state0, dtype=float) + np.array([0.0, 0.0, 0.05, -0.1])
        run = solve_ivp(lambda t, y: np.array(ode(y, body, seg, u), dtype=float).ravel(), (0, 0.1), x0,
                        method="DOP853", rtol=1e-13, atol=1e-13, dense_output=True)
        height = lambda t: float(f.guard(run.sol(t), body, seg, swing)[0])
        t, h = 0.05, 1e-5
        expected = (height(t + h) - height(t - h)) / (2 * h)
        rate = float(strike_rate(kind, f.guard)(run.sol(t), body, seg, swing, u))
        assert rate == pytest.approx(expected, abs=1e-8)
        assert abs(rate) > 1e-3


def test_a_crossing_between_integration_steps_is_found():
    """`zero_crossings` on a dense solution whose two steps straddle a bump above zero (no
    sign change at 0, 0.3, 0.6 or 1): the bump 0.0025 - (t - 0.45)^2 rises through zero at
    0.40 and comes down at 0.50, to Brent's tolerance."""
    from types import SimpleNamespace

    from gaitopt.powered.verify import zero_crossings

    sol = SimpleNamespace(t=np.array([0.0, 0.3, 0.6, 1.0]), sol=lambda t: np.array([0.0025 - (t - 0.45) ** 2]))
    event = lambda t, y: float(y[0])
    assert all(event(t, sol.sol(t)) < 0 for t in sol.t)
    assert zero_crossings(sol, event, (0.0, 1.0), 1) == pytest.approx([0.40], abs=1e-12)
    assert zero_crossings(sol, event, (0.0, 1.0), -1) == pytest.approx([0.50], abs=1e-12)
    assert zero_crossings(sol, event, (0.6, 1.0), -1) == []


def test_the_friction_cone_holds_an_optimum_where_it_binds():
    """Tutorial 8's optimum (the Goswami walker on level ground, push-off and hip, 0.6 m/s,
    16 intervals) needs friction 0.328 at its heel strikes and 0.40677 J of positive work a
    step (the page's checked number).  With friction_coefficient 0.25 the NLP's friction cone
    binds: the optimum the independent simulation verifies needs 0.25 less FRICTION_MARGIN of
    it, at heel strike, holds there, and costs more work than the unbounded optimum."""
    from gaitopt.powered.nlp import FRICTION_MARGIN

    level = load("goswami").with_values({"slope_deg": 0, "friction_coefficient": 0.25})
    gait = optimize(level, PoweredSettings(actuators=(Actuator.PUSH_OFF, Actuator.HIP), speed=0.6, intervals=16))
    assert gait.converged and not gait.slips and gait.friction_place == "at heel strike"
    assert gait.friction_needed == pytest.approx(0.25 * (1 - FRICTION_MARGIN), rel=1e-6)
    assert gait.positive_work_per_step > 0.40677
