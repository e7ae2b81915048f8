"""`gaitopt optimize`: the result's JSON keys, a saved result reloaded, and the command's
contract (exit 2 bad input, 1 no gait with the solver's status, one line on stderr)."""

import json

import pytest

from gaitopt.cli import main
from gaitopt.continuation.saved import SavedResultError
from gaitopt.powered.actuators import Actuator
from gaitopt.powered.result import load_powered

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
    (["goswami", "--actuators", "push_off,,hip"], "empty name"),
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
