"""What a seventh new user's trial found at the boundary (a fresh clone, their own inputs):
each message or verdict as it now reads, with the reason it changed."""

import numpy as np
import pytest

import gaitopt
from gaitopt.cli import main
from gaitopt.model.shipped import TRIAL, TRIAL_MASS
from gaitopt.powered.actuators import Actuator, PoweredSettings

GOSWAMI = gaitopt.load("goswami")


def test_a_gait_of_k_steps_that_repeats_a_shorter_one_says_so(capsys):
    """At 3.93 deg the Goswami walker settles into a 3-step gait (multiplier -0.817), but
    `--period 3 --gait long` picks the period-1 gait walked three times (its stride is the
    longest); it was shown as a distinct 3-step gait with three identical steps."""
    assert main(["solve", "goswami", "--set", "slope_deg=3.93", "--period", "3", "--gait", "long"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "Goswami compass gait: the walker settles into another 3-step gait."
    assert "the walker does NOT walk it (a 1-step gait walked 3 times over: its steps repeat)" in out[1]
    repeated = gaitopt.solve(GOSWAMI.with_values({"slope_deg": 3.93}), period=3, gait="long")
    assert repeated.least_period == 1 and repeated.period == 3
    walked = gaitopt.solve(GOSWAMI.with_values({"slope_deg": 3.93}))
    assert walked.period == 3 and walked.least_period == 3 and walked.walked
    steps = [s.step_period for s in walked.steps]
    assert max(steps) - min(steps) > 0.1   # s: three different steps


def test_the_range_of_a_continuation_is_checked_in_python_as_on_the_command_line():
    """`continue_gait(p, "slope_deg", 3.0, 50)` ran to a lift-off at 16.9 deg and one to -1
    ended in a failed verification at 6e-5 deg; the command refused both before any work."""
    with pytest.raises(gaitopt.ProblemError, match=r"continue_gait: stop = 50: key 'slope_deg' = 50.0: must be"):
        gaitopt.continue_gait(GOSWAMI, "slope_deg", 3.0, 50)
    with pytest.raises(gaitopt.ProblemError, match=r"stop = -1: mass_ratio = -1 sets key 'hip_mass'"):
        gaitopt.continue_gait(GOSWAMI, "mass_ratio", 2.0, -1)
    with pytest.raises(gaitopt.ProblemError, match=r"stop = 1.2: key 'leg.com_from_ankle' = 1.2"):
        gaitopt.continue_gait(GOSWAMI, "leg.com_from_ankle", 0.5, 1.2)


def test_numpy_zero_d_values_and_a_single_actuator_name_are_taken_as_meant():
    assert gaitopt.solve(GOSWAMI, period=np.array(1), attractor=None).settings.period == 1
    assert type(gaitopt.OrbitSettings(period=np.array(2)).period) is int
    settings = PoweredSettings(actuators="push_off", speed=np.array(0.6))
    assert settings.actuators == (Actuator.PUSH_OFF,) and type(settings.speed) is float
    assert PoweredSettings(actuators="push_off,hip").actuators == (Actuator.PUSH_OFF, Actuator.HIP)
    with pytest.raises(gaitopt.GaitError, match="actuator 'pushoff': not one of"):
        PoweredSettings(actuators="pushoff")


@pytest.mark.parametrize("argv, fragment", [
    # An unknown --param is named before a missing --from.
    (["continue", "goswami", "--param", "slope", "--to", "4"], "--param 'slope': not a continuation parameter "
                                                               "(did you mean 'slope_deg'?)"),
    # A comma list that starts with a minus sign reaches the option's own check.
    (["basin", "goswami", "--span", "-1,0.5"], "--span '-1,0.5': the half-widths must be finite and > 0"),
    (["symmetrize", "goswami", "--target", "period"], "the two legs are identical; symmetrize needs an amputee"),
    # A body mass 10 000 times too high: no sample is loaded enough to be a stance.
    (["rollover", str(TRIAL), "--mass", "67200"], "(the largest vertical force is 0.00107 body weights for a "
                                                  "body mass of 67200 kg: is the mass the subject's, in kg?)"),
])
def test_bad_input_is_named_as_the_user_meant_it(argv, fragment, capsys):
    assert main(argv) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert fragment in line


def test_a_body_mass_ten_times_too_low_is_warned_about(capsys):
    """--mass 6.72 for the 67.2 kg subject reported peak forces of 10.7 body weights, silently."""
    assert main(["rollover", str(TRIAL), "--mass", str(TRIAL_MASS / 10)]) == 0
    (warning,) = capsys.readouterr().err.splitlines()
    assert warning == ("gaitopt: warning: the peak vertical ground reaction is 10.7 body weights for a body mass of "
                       "6.72 kg; walking gives about 1-1.5: is the mass the subject's, in kg?")
    assert main(["rollover", str(TRIAL), "--mass", str(TRIAL_MASS)]) == 0
    assert capsys.readouterr().err == ""


def test_a_leg_in_centimetres_is_warned_about(tmp_path, capsys):
    walker = tmp_path / "cm.toml"
    walker.write_text("slope_deg = 3.0\nhip_mass = 10.0\n[leg]\nmass = 5.0\nlength = 100\ncom_from_ankle = 50\n")
    assert main(["check", str(walker)]) == 0
    assert "a leg 100 m long; lengths are in metres (a human leg is about 0.9 m): centimetres?" in \
        capsys.readouterr().err
    assert gaitopt.load("goswami").warnings() == []


def test_every_file_written_is_announced(tmp_path, capsys):
    figure = tmp_path / "basin.png"
    assert main(["basin", "goswami", "--grid", "3", "--plot", str(figure)]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == f"basin figure written to {figure}"
    assert figure.stat().st_size > 0


# A second trial of these fixes (helper, fresh clone):

def test_a_roll_over_fit_that_is_no_foot_is_not_written(tmp_path, capsys):
    """With --min-load 0.7 the arc fit's hindfoot arc is -0.029 m: `--foot-table` wrote it
    (exit 0) and `--problem` blamed the file it was about to write."""
    table, walker = tmp_path / "foot.toml", tmp_path / "walker.toml"
    for option, path in (("--foot-table", table), ("--problem", walker)):
        argv = ["rollover", str(TRIAL), "--mass", str(TRIAL_MASS), "--min-load", "0.7", "--kind", "arc",
                option, str(path)]
        assert main(argv) == 1
        (line,) = capsys.readouterr().err.splitlines()
        assert "the arc fit to the roll-over shape of" in line and "is no foot gaitopt can walk on: key " \
            "'leg.foot.hindfoot_arc' = -0.029" in line and "nothing was written" in line
        assert not path.exists()


def test_rollover_warns_in_json_too_and_of_a_walker_in_centimetres(tmp_path, capsys):
    import json

    assert main(["rollover", str(TRIAL), "--mass", str(TRIAL_MASS / 10), "--json"]) == 0
    captured = capsys.readouterr()
    assert "10.7 body weights" in captured.err and "10.7 body weights" in json.loads(captured.out)["warnings"][0]
    assert main(["rollover", str(TRIAL), "--mass", "30"]) == 0   # 2.39 body weights: not walking either
    assert "2.39 body weights" in capsys.readouterr().err
    walker = tmp_path / "cm.toml"
    walker.write_text("slope_deg = 3.0\nhip_mass = 10.0\n[leg]\nmass = 5.0\nlength = 95\ncom_from_ankle = 50\n")
    assert main(["rollover", str(TRIAL), "--mass", str(TRIAL_MASS), "--walker", str(walker), "--problem",
                 str(tmp_path / "out.toml")]) == 0
    assert "a leg 95 m long" in capsys.readouterr().err


def test_a_trailing_foot_that_stays_names_its_own_assumption(monkeypatch):
    from gaitopt.cli.common import unwalkable

    contact = gaitopt.solve(GOSWAMI).ground_contact
    import dataclasses

    staying = dataclasses.replace(contact, least_trailing_lift_off=-0.01)
    words = str(unwalkable(staying, "the gait", "converged"))
    assert "the trailing foot moves into the slope at 0.01 m/s" in words
    assert words.endswith("(solver status: converged; the model's heel strike lets the trailing foot leave the "
                          "slope without an impulse)")
    assert "stance foot on the slope without slip" not in words


def test_a_symmetric_gait_whose_walk_is_too_short_to_judge_is_not_called_unwalkable(capsys):
    assert main(["symmetrize", "amputee_mid", "--target", "period", "--max-steps", "2"]) == 0
    out = capsys.readouterr().out
    assert "not known whether walked: what the walker does from the default start is not known" in out
    assert "NOT walked" not in out


def test_numpy_arrays_elsewhere_in_the_api():
    branch = gaitopt.continue_gait(GOSWAMI, "slope_deg", np.array(3.0), np.array(3.05), max_points=3)
    assert branch.points and isinstance(branch.points[0].parameter, float)
    with pytest.raises(gaitopt.GaitError, match=r"max_push_off = array\(\[5., 1.\]\): must be a number"):
        PoweredSettings(max_push_off=np.array([5.0, 1.0]))
    assert type(PoweredSettings(max_push_off=np.array(5.0)).max_push_off) is float
    assert gaitopt.load("goswami", {"leg.foot.kind": np.array("point")}).raw["leg"]["foot"]["kind"] == "point"
