"""`gaitopt optimize`: the result's JSON keys, a saved result reloaded (`load_powered`,
`load_result`, verified), continued (`continue --start`) and animated, and the commands'
contract (exit 2 bad input, 1 no gait with the solver's status, one line on stderr)."""

import contextlib
import io
import json
import math

import pytest

from gaitopt.cli import main
from gaitopt.continuation.saved import SavedResultError, load_result
from gaitopt.periodic.settings import GaitError
from gaitopt.powered.actuators import Actuator, OpenLoopSettings
from gaitopt.powered.result import PoweredGait
from gaitopt.powered.saved import load_powered
from gaitopt.powered.walk import WalkKind

KUO = ["simplest_walker", "--set", "slope_deg=0", "--actuators", "push_off,hip_spring", "--ignore-scuffing",
       "--speed", "0.3", "--step-length", "0.4", "--guess-slope-deg", "0.5"]


def one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err and len(lines) == 1, err
    return lines[0]


def test_json_save_and_reload(tmp_path, capsys):
    path = tmp_path / "kuo.json"
    assert main(["optimize", *KUO, "--json", "--save", str(path)]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("converged", "status", "positive_work_per_step", "cost_of_transport", "actuators",
                "floquet_multipliers", "work_per_step", "steps", "stable"):
        assert key in data
    assert data["converged"] and data["status"] == "Solve_Succeeded"
    assert data["actuators"] == ["push_off", "hip_spring"]
    assert data["steps"][0]["push_off_impulse"] > 0
    assert data["mean_power"]["push_off"] == pytest.approx(data["work_per_step"]["push_off"] / data["step_period"])
    gait = load_powered(path)
    assert json.loads(path.read_text()) == {k: v for k, v in data.items() if k != "versions"}
    assert data["hip_stiffness"] > 0 and data["active_limits"] == []
    assert gait.converged and gait.settings.actuators == (Actuator.PUSH_OFF, Actuator.HIP_SPRING)
    assert gait.positive_work_per_step == data["positive_work_per_step"]
    assert gait.speed == pytest.approx(0.3, abs=1e-9)


def test_text_report(capsys):
    assert main(["optimize", *KUO]) == 0
    out = capsys.readouterr().out
    assert "locally optimal powered gait" in out and "level ground" in out
    assert "push-off impulse" in out and "independent simulation" in out


@pytest.mark.parametrize("args, words", [
    (["goswami", "--actuators", "ankle"], "not one of"),
    (["goswami", "--set", "slope_deg=0", "--actuators", "none"], "needs a slope"),
    (["goswami", "--speed", "-1"], "must be >"),
    (["goswami", "--speed", "1", "--step-length", "0.5", "--step-period", "0.5"], "at most two"),
    (["goswami", "--save", "/no/such/folder/x.json"], "no folder"),
    (["goswami", "--save", "out.txt"], ".json"),
    (["goswami", "--intervals", "1"], "intervals"),
    (["goswami", "--actuators", "none", "--speed", "1"], "targets need actuators"),
    (["no_such_problem"], "no_such_problem"),
    (["goswami", "--csv", "x.csv"], "--continue-to"),
    (["goswami", "--speed", "0.5", "--continue-to", "mass=2"], "TARGET=VALUE"),
    (["goswami", "--continue-to", "speed=2"], "start value"),
    (["goswami", "--speed", "0.6", "--continue-to", "speed=nan"], "finite"),
    (["goswami", "--speed", "0.6", "--continue-to", "speed=0.7", "--save", "x.json"], "--csv"),
    (["goswami", "--set", "slope_deg=0", "--unpowered", "left"], "period of 2"),
    (["goswami", "--unpowered", "nobody"], "nobody is not a leg of Goswami compass gait (legs: left, right)"),
    (["goswami", "--actuators", "push_off,,hip"], "empty name"),
    # a new user's trial: options of actuators that are not there ran as if not given; a step
    # period beyond what the verification simulates was solved first, then refused
    (["goswami", "--actuators", "push_off", "--max-hip-torque", "5"], "max_hip_torque: there is no hip actuator"),
    (["goswami", "--push-off-fraction", "0.5"], "push_off_fraction: there is no push_off_torque actuator"),
    (["amputee_mid", "--set", "slope_deg=0", "--unpowered", "prosthetic", "--unpowered", "physiological"],
     "every leg is unpowered, so push_off acts on no step"),
    (["goswami", "--set", "slope_deg=0", "--step-period", "10"], "step_period 10 s: longer than the simulation"),
    (["amputee_mid", "--unpowered", "prosthetic", "--unpowered", "prosthetic"], "each leg may be named once"),
    (["goswami", "--ignore-scuffing", "--swing-clearance", "0.01"], "with ignore_scuffing: the swing foot"),
    (["goswami", "--speed", "0.6", "--continue-to", "speed=0.6"], "the range is empty (--speed is 0.6)"),
])
def test_bad_input_is_one_line_exit_2(args, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["optimize", *args]) == 2
    assert words in one_error_line(capsys.readouterr().err)


def test_unreachable_target_is_exit_1_with_the_status(capsys):
    """A push-off too weak for the speed asked: no gait, Ipopt's status named."""
    code = main(["optimize", "goswami", "--set", "slope_deg=0", "--actuators", "push_off", "--max-push-off",
                 "0.001", "--speed", "1", "--intervals", "8"])
    assert code == 1
    line = one_error_line(capsys.readouterr().err)
    assert "no optimal powered gait" in line and "Ipopt" in line


def test_load_refuses_what_is_not_a_powered_gait(tmp_path):
    other = tmp_path / "gait.json"
    other.write_text(json.dumps({"kind": "gait", "format": 1}))
    with pytest.raises(SavedResultError, match="not a saved powered gait"):
        load_powered(other)
    with pytest.raises(SavedResultError, match="no such file"):
        load_powered(tmp_path / "missing.json")


def test_continue_to_a_target(tmp_path, capsys):
    """The optimum followed in speed: one verified point per value, each meeting its target,
    the work growing with the speed; the table written."""
    table = tmp_path / "speeds.csv"
    assert main(["optimize", *KUO, "--continue-to", "speed=0.4", "--points", "3", "--csv", str(table),
                 "--quiet", "--json"]) == 0
    points = json.loads(capsys.readouterr().out)["points"]
    assert [p["target_speed"] for p in points] == pytest.approx([0.3, 0.35, 0.4])
    assert all(p["converged"] for p in points)
    assert [p["speed"] for p in points] == pytest.approx([0.3, 0.35, 0.4], abs=1e-9)
    works = [p["positive_work_per_step"] for p in points]
    assert works == sorted(works)
    assert table.read_text().startswith("target_speed,converged")


@pytest.fixture(scope="module")
def saved_kuo(tmp_path_factory):
    """Kuo's push-off gait (as KUO, 10 intervals), saved by `optimize --save`."""
    path = tmp_path_factory.mktemp("powered") / "kuo.json"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["optimize", *KUO, "--intervals", "10", "--save", str(path), "--quiet"]) == 0
    return path


def test_load_result_reads_and_verifies_a_powered_gait(saved_kuo, tmp_path):
    """`load_result` reads a saved powered gait and describes it again from its controls:
    a changed control, a number that is not finite, a derived number or multiplier that is
    not the gait's, a broken bound, a truncated schedule or the report of a failed
    optimisation is refused in one line; a number the file lacks is filled in."""
    gait = load_result(saved_kuo)
    assert isinstance(gait, PoweredGait) and gait.converged
    assert gait.open_loop_walk is not None and gait.open_loop_walk.kind in set(WalkKind)
    data = json.loads(saved_kuo.read_text())

    def edited(change):
        copy = json.loads(saved_kuo.read_text())
        change(copy)
        return copy

    cases = [
        ("spring", edited(lambda d: d["w"].__setitem__(-1, d["w"][-1] * 1.01)), "not what its controls do"),
        ("nan", edited(lambda d: d["w"].__setitem__(-2, float("nan"))), "not a finite number"),
        ("long", edited(lambda d: d["w"].__setitem__(4, 1e6)), "beyond the simulation"),
        ("work", edited(lambda d: d.__setitem__("positive_work_per_step", 2 * d["positive_work_per_step"])),
         "saved positive_work_per_step"),
        ("multipliers", edited(lambda d: d.__setitem__("floquet_multipliers", [[0.5, 0], [0.4, 0], [0.1, 0]])),
         "saved floquet_multipliers"),
        ("walk", edited(lambda d: d["open_loop_walk"].__setitem__("kind", "undetermined")), "open_loop_walk.kind"),
        ("bound", edited(lambda d: d["settings"].__setitem__("max_push_off", d["w"][-2] / 2)), "exceeds its bound"),
        ("converged", edited(lambda d: d.__setitem__("converged", "true")), "true or false"),
        ("short", {**data, "w": data["w"][:-1]}, "unknowns"),
        ("failed", {**data, "converged": False, "reason": "x"}, "found no gait"),
        # A target the gait does not walk at (a new user's trial: accepted as verified).
        ("target", edited(lambda d: d["targets"].__setitem__("speed", 0.45)),
         "the saved targets.speed 0.45 m/s is not the gait's speed, 0.3 m/s"),
    ]
    for name, edit, words in cases:
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(edit))
        with pytest.raises(SavedResultError, match=words):
            load_result(path)
    assert not load_powered(tmp_path / "failed.json").converged     # read as data
    older = tmp_path / "older.json"        # a file without the numbers added since it was written
    older.write_text(json.dumps({k: v for k, v in data.items() if k not in ("mean_power", "open_loop_walk")}))
    assert load_result(older).mean_power == gait.mean_power


def test_open_loop_settings_refuse_what_cannot_judge():
    for options, words in (({"perturbation": 1e-10}, "between on_gait_tol"), ({"perturbation": 0.1}, "between"),
                           ({"max_periods": 2}, "window"), ({"max_periods": True}, "integer"),
                           ({"perturbation": float("nan")}, "number > 0")):
        with pytest.raises(GaitError, match=words):
            OpenLoopSettings(**options)


def test_continue_a_saved_powered_gait(saved_kuo, tmp_path, capsys):
    """`continue --start POWERED.json` follows the optimum in a target from its saved value."""
    table = tmp_path / "speeds.csv"
    assert main(["continue", "--start", str(saved_kuo), "--param", "speed", "--to", "0.35", "--points", "2",
                 "--csv", str(table), "--json"]) == 0
    points = json.loads(capsys.readouterr().out)["points"]
    assert [p["speed"] for p in points] == pytest.approx([0.3, 0.35], abs=1e-9)
    assert all(p["converged"] for p in points) and table.exists()


@pytest.mark.parametrize("args, words", [
    (["--param", "slope_deg", "--to", "1"], "continued in a target"),
    (["--param", "speed", "--to", "0.4", "--period", "2"], "--period"),
    (["--param", "speed", "--to", "0.4", "--step", "0.1"], "--points"),
    (["--param", "speed", "--to", "0.3"], "range is empty"),
    (["--param", "speed", "--to", "-1"], "positive"),
    (["simplest_walker", "--param", "speed", "--to", "0.4"], "leave out PROBLEM"),
])
def test_continue_a_saved_powered_gait_refuses(saved_kuo, args, words, capsys):
    assert main(["continue", "--start", str(saved_kuo), *args]) == 2
    assert words in one_error_line(capsys.readouterr().err)


def test_continue_points_needs_a_powered_gait(capsys):
    assert main(["continue", "goswami", "--param", "slope_deg", "--from", "3", "--to", "4", "--points", "3"]) == 2
    assert "--points" in one_error_line(capsys.readouterr().err)


def test_animate_a_saved_powered_gait(saved_kuo, tmp_path, capsys):
    out = tmp_path / "walk.gif"
    assert main(["animate", str(saved_kuo), "--out", str(out), "--steps", "1", "--dpi", "20", "--quiet"]) == 0
    assert "saved powered gait" in capsys.readouterr().out and out.stat().st_size > 0
    assert main(["animate", str(saved_kuo), "--out", str(out), "--simulate"]) == 2
    assert "saved result" in one_error_line(capsys.readouterr().err)


def test_a_failed_optimisation_is_saved_and_read_back(tmp_path, capsys):
    """An infeasible NLP (a hip torque of 1 mN m cannot walk level ground at 0.6 m/s) has
    no state: its report is still saved with `--save` (nulls for the NaN state, found by a
    new user's trial: it was an internal error and nothing was written), exits 1 with
    Ipopt's status, and `load_powered` reads it back as the failed report it is."""
    path = tmp_path / "failed.json"
    assert main(["optimize", "goswami", "--set", "slope_deg=0", "--actuators", "hip", "--max-hip-torque", "0.001",
                 "--speed", "0.6", "--intervals", "8", "--save", str(path)]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert "Infeasible_Problem_Detected" in line
    data = json.loads(path.read_text())
    assert data["converged"] is False and data["state0"] == [None] * 4
    report = load_powered(path)
    assert not report.converged and report.status == "Infeasible_Problem_Detected"
    assert report.state0.shape == (4,) and all(v != v for v in report.state0)   # NaN
    with pytest.raises(SavedResultError, match="found no gait"):
        load_result(path)


def test_a_period_2_gait_that_is_one_step_twice_says_so(capsys, tmp_path):
    """Past the Goswami walker's period doubling (4.39 deg) the passive walker has the
    1-step gait (unstable, multiplier -1.54) and the 2-step gait born there; from the 1 deg
    guess, whose only 2-step gait is its 1-step gait twice, the passive optimum is the
    1-step gait twice over (equal collision losses), and the report says so; from the
    problem's own slope it is the 2-step gait (its two steps lose 9.7 and 11.8 J).  The
    text and the saved JSON of one run each (the saved form is --json's)."""
    args = ["optimize", "goswami", "--set", "slope_deg=5", "--actuators", "none", "--period", "2",
            "--save", str(tmp_path / "twice.json")]
    assert main(args) == 0
    assert "its 2 steps repeat: a 1-step gait walked twice over; --guess-slope-deg 5" in capsys.readouterr().out
    twice = json.loads((tmp_path / "twice.json").read_text())
    losses = [step["collision_loss"] for step in twice["steps"]]
    assert losses[0] == pytest.approx(losses[1], rel=1e-9)
    assert twice["least_period"] == 1
    args[-1] = str(tmp_path / "doubled.json")
    assert main(args + ["--guess-slope-deg", "5"]) == 0
    assert "repeat" not in capsys.readouterr().out
    doubled = json.loads((tmp_path / "doubled.json").read_text())
    assert doubled["least_period"] == 2
    losses = sorted(step["collision_loss"] for step in doubled["steps"])
    assert losses[1] - losses[0] > 1.0


def test_an_optimum_at_the_least_step_comes_down_onto_the_slope(capsys):
    """A new user's trial: on level ground with a 50 ms step period the optimum takes the
    least step (the heel-strike gap).  Its swing foot came up onto the slope out of its dip
    through it at the step's end, which the simulation rightly took for no heel strike; the
    NLP now asks for the foot coming down at the strike (`STRIKE_RATE_MARGIN`), and the
    optimum is a verified gait at the least gap, said so.  Kuo's walker at 0.3 m/s (the
    least-work step is the least step): its foot, under the slope through the swing, rises
    8e-8 m above it and comes down within one of DOP853's steps, a heel strike that the
    simulation's events alone did not see (Ipopt stops at its acceptable level there, the
    objective 6e-6 J flat, 4e-6 m short of the gap)."""
    assert main(["optimize", "goswami", "--set", "slope_deg=0", "--step-period", "0.05", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "locally optimal powered gait" in out and "at a limit: a heel strike lands at the least gap" in out
    # An outside trial's own replay of the controls: its stance foot needs friction 2.05; the
    # heel strike of so short a step (legs nearly upright, the collision taking mostly the
    # horizontal momentum) needs more, 9.88.
    assert "friction needed 9.884 (at heel strike; unbounded: the problem has no friction_coefficient)" in out
    # With friction_coefficient 1 the NLP keeps the feet in the friction cone (by its 1 % margin):
    # another optimum, whose feet hold.
    assert main(["optimize", "goswami", "--set", "slope_deg=0", "--step-period", "0.05", "--quiet",
                 "--set", "friction_coefficient=1.0"]) == 0
    assert "friction needed 0.99 (in stance; the optimisation keeps it within friction_coefficient 1)" in \
        capsys.readouterr().out
    kuo = ["optimize", "simplest_walker", "--set", "slope_deg=0", "--speed", "0.3", "--ignore-scuffing", "--json"]
    assert main(kuo) == 0
    gait = json.loads(capsys.readouterr().out)
    assert gait["converged"] and gait["steps"][0]["step_length"] == pytest.approx(0.02, abs=1e-5)


def test_a_friction_coefficient_bounds_the_optimum(capsys):
    """A new user's trial: `optimize` ran with friction_coefficient = 0.05 (the Goswami
    walker's passive gait needs 0.274) and said nothing about it; an outside trial found
    optima needing friction 2-9.  The NLP keeps the feet in the friction cone
    (`friction_cone`), and the optimum's friction, in stance and at the heel strikes, from
    its verifying simulation, is reported.  Kuo's walker pushes on its nearly massless stance
    leg along it: |F_t / F_n| is largest at the step's end, tan of half the inter-leg angle
    there, and the push-off and the collision act along the legs, with the same ratio (to the
    legs' mass, 1e-3): at the fixed step length 0.4 m that is 0.204 whatever the actuators do,
    so below it the NLP is infeasible, which the failure says."""
    assert main(["optimize", *KUO, "--set", "friction_coefficient=0.1", "--quiet", "--json"]) == 1
    failed = json.loads(capsys.readouterr().out)   # the JSON says why it exits 1 (a third trial)
    assert not failed["converged"] and failed["friction_coefficient"] == 0.1
    assert "Infeasible_Problem_Detected" in failed["reason"]
    assert "the feet's friction is bounded by friction_coefficient = 0.1" in failed["reason"]
    assert main(["optimize", *KUO, "--set", "friction_coefficient=0.3", "--quiet", "--json"]) == 0
    gait = json.loads(capsys.readouterr().out)
    assert gait["slips"] is False
    assert gait["friction_needed"] == pytest.approx(math.tan(gait["steps"][0]["inter_leg_angle"] / 2), rel=1e-3)
    assert gait["impact_friction_needed"] == pytest.approx(gait["friction_needed"], rel=1e-3)


def test_extra_starts_without_a_spare_freedom_say_so(capsys):
    """An outside trial: push-off alone at a target speed with --starts 4 was refused for
    'targets speed, step_length', a step length it had not asked for (the extra starts hold
    it first)."""
    args = ["optimize", "simplest_walker", "--set", "slope_deg=0", "--actuators", "push_off", "--speed", "0.3",
            "--ignore-scuffing", "--starts", "4"]
    assert main(args) == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith("gaitopt: error: starts = 4: each extra start holds the step length first")
    assert "step_length" not in line


def test_an_optimum_a_rounding_beyond_a_bound_is_a_gait(capsys):
    """An outside trial: the least-torque optimum at 0.8 m/s ended with a push-off impulse
    of -2.6e-10 N s, inside Ipopt's relaxation of its bound 0 (bound_relax_factor 1e-8), and
    was refused as a push that pulls on the ground.  The unknowns are clipped to their
    bounds: a verified gait, no impulse below 0."""
    assert main(["optimize", "goswami", "--actuators", "hip,push_off", "--objective", "torque_squared",
                 "--speed", "0.8", "--json"]) == 0
    gait = json.loads(capsys.readouterr().out)
    assert gait["converged"] and all(step["push_off_impulse"] >= 0 for step in gait["steps"])
