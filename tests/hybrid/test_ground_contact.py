"""The swing foot's clearance of a gait (hybrid/ground_contact.py) is the continuous
motion's, not its scan grid's: the independent check of an outside reviewer found it read
on the 32-point grid of each stance phase, 3.47 mm for the Goswami walker at 3 deg where
the motion's is 1.50 mm, jumping between 1.1 and 6.5 mm as the slope changed smoothly,
and +3.0 mm for an unequal-leg walker whose swing foot dips 0.49 mm below the slope."""

import dataclasses
import json
import math

import numpy as np
import pytest

import gaitopt
import gaitopt.hybrid.ground_contact as ground_contact_module
from gaitopt.hybrid.ground_contact import ground_contact, stance_phases

UNEQUAL_ARC_FEET = """
slope_deg = 3.0
hip_mass = 10.0
first_stance = "long"
[legs.long]
mass = 5.0
length = 1.0
com_from_ankle = 0.5
inertia = 0.04
[legs.long.foot]
kind = "arc"
radius = 0.3
hindfoot_arc = 0.1
forefoot_arc = 0.12
[legs.short]
mass = 4.5
length = 0.998
com_from_ankle = 0.48
[legs.short.foot]
kind = "arc"
radius = 0.25
hindfoot_arc = 0.08
forefoot_arc = 0.1
"""


def clearance(gait, scan_points=None):
    """The gait's swing clearance, on another scan grid if asked."""
    steps = stance_phases(gait.problem, gait.steps)
    settings = gait.settings.simulation
    if scan_points is not None:
        settings = dataclasses.replace(settings, scan_points=scan_points)
    return ground_contact(gait.problem, steps, settings).swing_clearance


@pytest.mark.parametrize("problem, expected", [
    # The unequal-leg walker's swing foot passes 0.49 mm below the slope ahead of the stance foot.
    (gaitopt.loads(UNEQUAL_ARC_FEET), -4.9116e-4),
    # able_72kg at 2 deg is lowest where a phase ends (heel to parabola): a second trial's
    # bisection on a 4000-point grid gave 3.2090e-4 m, where a refinement that integrated
    # the heel phase's dynamics past its end read 2.5035e-4.
    (gaitopt.load("able_72kg", {"slope_deg": 2.0}), 3.2090e-4)])
def test_the_clearance_does_not_depend_on_the_scan_grid(monkeypatch, problem, expected):
    """Refined three times on a 16 times finer grid (a 2^22 times finer sampling than the
    default one, where the interpolation's error is below 1e-15 m), the clearance moves
    by less than the default's stated accuracy (a few nm)."""
    gait = gaitopt.solve(problem)
    default = gait.ground_contact.swing_clearance
    monkeypatch.setattr(ground_contact_module, "ZOOMS", 3)
    fine = clearance(gait, scan_points=512)
    assert default == pytest.approx(fine, abs=5e-9)
    assert fine == pytest.approx(expected, abs=1e-8)
    assert gait.ground_contact.swing_foot_touches == (expected < 0)


def test_the_clearance_varies_smoothly_with_the_slope():
    """The Goswami walker's clearance over 1.5-3.5 deg lies on a smooth curve (its second
    differences are a small part of its first); read on the scan grid it jumped by 2 mm."""
    problem = gaitopt.load("goswami")
    values = [gaitopt.solve(dataclasses.replace(problem, slope=math.radians(deg))).ground_contact.swing_clearance
              for deg in (1.5, 2.0, 2.5, 3.0, 3.5)]
    first = [b - a for a, b in zip(values, values[1:])]
    second = [b - a for a, b in zip(first, first[1:])]
    assert all(d > 0 for d in first)
    assert max(abs(d) for d in second) < 0.05 * min(first)


def test_an_extremum_inside_a_step_is_read_on_a_refined_grid(goswami_gait):
    """The least normal reaction and the largest friction ratio are taken on the scan grid
    and, where they lie inside the step, on the grid refined once around them: a quantity
    that peaks midway between two scan samples is read to (dt / 32)^2, not dt^2."""
    from gaitopt.hybrid.ground_contact import StepSamples, extremum, step_samples
    from gaitopt.hybrid.integrator import StepIntegrator
    from gaitopt.model.walker import WalkerModel

    step = goswami_gait.steps[0]
    integ = StepIntegrator(WalkerModel(goswami_gait.problem), goswami_gait.stance0, goswami_gait.settings.simulation)
    (phase, start, duration), = zip(step.phase_indices, step.phase_states, step.phase_durations)
    samples = step_samples(integ, phase, integ.scan(start, phase, duration), duration)
    assert isinstance(samples, StepSamples) and len(samples.t) == 33
    dt = samples.t[1] - samples.t[0]
    peak = samples.t[7] + 0.5 * dt + dt / 64   # s: off both grids

    def bump(s):
        return -((s.t - peak) / dt) ** 2

    assert float(np.max(bump(samples))) < -0.2
    assert -(1 / 32) ** 2 <= extremum(integ, samples, bump, max) <= 0
    # At the step's ends a sample is exact: nothing is refined there.
    assert extremum(integ, samples, lambda s: s.t, max) == samples.t[-1]


@pytest.mark.parametrize("name", ["goswami", "rollover_gain08"])
def test_a_walk_on_its_gait_has_the_gaits_margins(name):
    """`walk_contact` over three simulated steps from a gait's own start: the same stance
    phases and heel strikes as the gait's period (its `ground_contact`), to the simulation's
    tolerance; one step alone has the gait's heel strike too, onto its own post-impact
    state (an outside trial: a walk's last strike was not judged)."""
    from gaitopt.hybrid.ground_contact import walk_contact
    from gaitopt.hybrid.simulation import simulate
    from gaitopt.hybrid.steps import SimulationSettings

    problem = gaitopt.load(name)
    gait = gaitopt.solve(problem)
    run = simulate(problem, gait.state0, 3 * gait.period, stance=gait.stance0)
    walk, period = walk_contact(problem, run.steps, SimulationSettings()), gait.ground_contact
    for field in ("least_normal_reaction", "friction_needed", "least_impact_normal", "least_trailing_lift_off",
                  "swing_clearance", "least_stance_rate", "least_strike_speed"):
        assert getattr(walk, field) == pytest.approx(getattr(period, field), rel=1e-7, abs=1e-9), field
    assert walk.walkable
    one = walk_contact(problem, run.steps[:1], SimulationSettings())
    for field in ("least_impact_normal", "impact_friction_needed", "least_trailing_lift_off"):
        assert getattr(one, field) == pytest.approx(getattr(period, field), rel=1e-7, abs=1e-9), field
    assert walk_contact(problem, (), SimulationSettings()) is None


def test_a_simulated_walk_whose_foot_would_lift_off_exits_1(capsys, tmp_path):
    """A new user's simulation from the Goswami walker's 20 deg gait printed "walked" while its
    stance foot needs the ground to pull it down (-27.16 N, as the gait's own check says):
    the step table is printed, then one line saying it is no walk of the model, exit 1."""
    from gaitopt.cli.app import main

    steep = gaitopt.load("goswami", {"slope_deg": 20.0})
    gait = gaitopt.solve(steep, period=1)
    state = ",".join(repr(float(v)) for v in gait.state0)
    assert main(["simulate", "goswami", "--set", "slope_deg=20", "--state", state, "--steps", "2"]) == 1
    captured = capsys.readouterr()
    assert "2 steps, walked" in captured.out
    (line,) = captured.err.splitlines()
    assert "the walk of 2 steps above is no walk of the model" in line and "-27.16 N" in line
    # animate draws it all the same, saying so (it said "walked")
    assert main(["animate", "goswami", "--set", "slope_deg=20", "--simulate", "--steps", "1", "--state", state,
                 "--fps", "5", "--dpi", "30", "--out", str(tmp_path / "walk.gif")]) == 0
    assert "(walked; it is no walk of the model: the stance foot's normal" in capsys.readouterr().out
    assert main(["simulate", "goswami", "--steps", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["ground_contact"]["walkable"]


def test_the_last_heel_strike_of_a_walk_is_judged(capsys):
    """An outside trial: one step on 8 deg whose heel strike needs friction 0.502 (its own
    model; the step itself 0.36) passed a friction_coefficient of 0.45: the walk's last
    strike was not judged.  It is, onto the step's post-impact state."""
    from gaitopt.cli.app import main

    state = "-0.35003955663295533,0.35003955663304426,1.5343662857174052,0.2838650916226478"
    args = ["simulate", "goswami", "--set", "slope_deg=8", "--set", "friction_coefficient=0.45", "--steps", "1",
            "--state", state]
    assert main(args) == 1
    (line,) = capsys.readouterr().err.splitlines()
    assert "friction coefficient of 0.5023 (at heel strike)" in line


def test_a_fall_whose_stance_foot_would_leave_the_ground_says_so(capsys):
    """An outside trial: from (-0.27, 0.27, 5, 0) the stance leg swings so fast that the
    ground would have to pull the foot down at once (-210.5 N at t = 0 in its own model),
    and simulate said only "fell: the hip reached the slope".  The fall is still the
    simulation's answer (exit 0); the line says where the foot would leave the ground."""
    from gaitopt.cli.app import main

    args = ["simulate", "goswami", "--steps", "2", "--state", "-0.27,0.27,5,0"]
    assert main(args) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert "0 steps, fell: the hip reached the slope; in that step the stance foot's normal ground reaction " \
        "reaches zero 0 s in" in first
    assert main(args + ["--json"]) == 0
    fall = json.loads(capsys.readouterr().out)["falling_step_lift_off"]
    assert fall["time"] == 0 and fall["least_normal_reaction"] < -210.5
    # a second trial: from (-0.3, 0.3, 3, 0) the reaction starts at +30.5 N and crosses zero
    # about 0.234 s in (its own sampling), least (-84 N) at 0.39 s: the crossing is said
    assert main(["simulate", "goswami", "--steps", "5", "--state", "-0.3,0.3,3.0,0.0", "--json"]) == 0
    fall = json.loads(capsys.readouterr().out)["falling_step_lift_off"]
    assert fall["time"] == pytest.approx(0.234, abs=0.01) and fall["least_normal_reaction"] < -83


def test_simulate_says_when_the_default_start_is_the_fallback(capsys):
    """A third trial: on 5.5 deg no candidate pose of the default start walks, and simulate
    fell from the fallback start without a word (solve and animate say so)."""
    from gaitopt.cli.app import main

    assert main(["simulate", "goswami", "--set", "slope_deg=5.5", "--steps", "2"]) == 0
    assert "warning: no candidate pose of the default start walks 12 steps" in capsys.readouterr().err
    assert main(["simulate", "goswami", "--steps", "2"]) == 0
    assert capsys.readouterr().err == ""
