"""The commands that save, reload and restart results and write tables users read:
`solve --json` and `continue --json` as saved results, `continue --start` and
`continue --restart --point`, the long `continue --csv` table and `sweep-export`,
with every column in the data dictionary of docs/problem-files.md."""

import contextlib
import csv
import io
import json
import re
from pathlib import Path

import pytest

from gaitopt.base.tables import versions
from gaitopt.batch.dataset import write_batch
from gaitopt.batch.sweep_files import load_sweep
from gaitopt.batch.tasks import run_batch
from gaitopt.cli import main

ROOT = Path(__file__).resolve().parents[2]
QUICK = ["--no-switch", "--judge", "0"]


def run(capsys, *argv):
    """(exit status, stdout, stderr lines) of one command."""
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, [line for line in err.splitlines() if line.strip()]


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A saved gait (goswami, 3 deg) and a saved branch (4.0 -> 4.6 deg with its period
    doubling PD1 and the period-2 branch), written by the commands themselves."""
    folder = tmp_path_factory.mktemp("results")
    paths = {}
    for name, argv in [("gait", ["solve", "goswami", "--json"]),
                       ("branch", ["continue", "goswami", "--param", "slope_deg", "--from", "4.0", "--to", "4.6",
                                   "--max-period", "2", "--judge", "0", "--json"])]:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):   # a module fixture cannot take capsys
            assert main(argv) == 0
        paths[name] = folder / f"{name}.json"
        paths[name].write_text(out.getvalue())
    return paths


def dictionary() -> dict[str, str]:
    """The data dictionary: column name (a pattern for <i>, <KEY>) -> unit, from every
    table of docs/problem-files.md whose first cells are `names`."""
    units = {}
    for line in (ROOT / "docs" / "problem-files.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 3 and cells[0].startswith("`"):
            for name in re.findall(r"`([^`]+)`", cells[0]):
                units[name] = cells[1]
    return units


def documented(column: str, units: dict[str, str]) -> str | None:
    for name, unit in units.items():
        pattern = re.escape(name).replace(re.escape("<i>"), r"\d+").replace(re.escape("<KEY>"), r".+")
        if re.fullmatch(pattern, column):
            return unit
    return None


def assert_documented(columns):
    units = dictionary()
    missing = [c for c in columns if documented(c, units) is None]
    assert not missing, f"columns not in the data dictionary of docs/problem-files.md: {missing}"
    assert all(documented(c, units) for c in columns), "a column without its unit (- for none)"


def test_solve_json_is_a_saved_gait_that_continue_starts_from(saved, capsys):
    data = json.loads(saved["gait"].read_text())
    assert data["kind"] == "gait" and data["state_convention"]
    status, out, err = run(capsys, "continue", "goswami", "--param", "slope_deg", "--to", "3.4", "--start",
                           str(saved["gait"]), "--json", *QUICK)
    assert status == 0 and not err
    started = json.loads(out)
    status, out, _ = run(capsys, "continue", "goswami", "--param", "slope_deg", "--from", "3", "--to", "3.4",
                         "--json", *QUICK)
    solved = json.loads(out)
    assert started["from"] == pytest.approx(3.0, abs=1e-12)
    a, b = started["tree"]["points"], solved["tree"]["points"]
    assert len(a) == len(b) > 3
    for x, y in zip(a, b):
        assert x["parameter"] == pytest.approx(y["parameter"], abs=1e-9)
        assert max(abs(u - v) for u, v in zip(x["gait"]["state0"], y["gait"]["state0"])) < 1e-9


def test_restart_at_PD1_follows_the_period_2_branch_into_a_long_table(saved, capsys, tmp_path):
    table = tmp_path / "restart.csv"
    status, out, err = run(capsys, "continue", "--restart", str(saved["branch"]), "--point", "PD1", "--to", "4.6",
                           "--judge", "0", "--csv", str(table))
    assert status == 0 and not err
    # named as in the saved file, where PD1 switched onto branch 1.1; tags after its EP1, EP2
    assert "branch 1.1: period 2" in out and f"points written to {table}" in out
    rows = list(csv.DictReader(table.open()))
    points = {(r["branch"], r["point"]) for r in rows}
    assert len(rows) == 2 * len(points) > 10                    # one row per point and step
    assert {r["step"] for r in rows} == {"0", "1"} and {r["period"] for r in rows} == {"2"}
    assert {r["parameter"] for r in rows} == {"slope_deg"}
    stamp = versions()
    assert all(r[f"{k}_version"] == v for r in rows for k, v in stamp.items())
    assert rows[-1]["special"] == "EP3" and "EP3 end of range: the end of the range" in rows[-1]["special_description"]
    assert_documented(rows[0])


def test_the_long_table_of_a_switched_continuation(saved, capsys, tmp_path):
    table = tmp_path / "branch.csv"
    assert main(["continue", "goswami", "--param", "slope_deg", "--from", "4.3", "--to", "4.45", "--max-period",
                 "2", "--judge", "0", "--csv", str(table)]) == 0
    out = capsys.readouterr().out
    assert "PD1 period doubling at slope_deg = 4.39" in out
    rows = list(csv.DictReader(table.open()))
    per_point = {}
    for r in rows:
        per_point.setdefault((r["branch"], r["point"]), []).append(r)
    assert {b for b, _ in per_point} == {"1", "1.1"}
    for (branch, _), steps in per_point.items():
        assert [r["step"] for r in steps] == [str(k) for k in range(int(steps[0]["period"]))]
        assert len({r["state0_theta_stance"] for r in steps}) == 1     # the point's values repeat
    assert [r["special"] for r in rows if r["special"]] == ["PD1", "EP1", "EP2", "EP2"]
    doubling = next(r for r in rows if r["special"] == "PD1")
    assert doubling["special_description"].startswith("PD1 period doubling: a multiplier through -1")
    assert doubling["special_description"].endswith("[continues; switched onto the period-2 branch 1.1]")
    assert_documented(rows[0])


def test_every_tag_of_a_point_is_in_the_long_table(capsys, tmp_path):
    """A period doubling not switched (the period limit) is two tags at one point."""
    table = tmp_path / "branch.csv"
    status, out, _ = run(capsys, "continue", "goswami", "--param", "slope_deg", "--from", "4.3", "--to", "4.45",
                         "--max-period", "1", "--judge", "0", "--csv", str(table))
    assert status == 0
    rows = list(csv.DictReader(table.open()))
    assert [r["special"] for r in rows if r["special"]] == ["PD1;PL1", "EP1"]
    description = next(r for r in rows if r["special"])["special_description"]
    assert description.startswith("PD1 period doubling: ") and " | PL1 period limit: period 2 exceeds the limit 1" \
        in description


def test_solve_json_is_byte_for_byte_what_gait_save_writes(capsys, monkeypatch, tmp_path):
    import gaitopt.cli.gait as gait_command

    solved = []

    def solve(*args, **kwargs):
        solved.append(gait_command.solve.__wrapped__(*args, **kwargs))
        return solved[-1]

    solve.__wrapped__ = gait_command.solve
    monkeypatch.setattr(gait_command, "solve", solve)
    status, out, _ = run(capsys, "solve", "goswami", "--json")
    assert status == 0 and len(solved) == 1
    saved = solved[0].save(tmp_path / "gait.json")
    assert saved.read_bytes() == out.encode()
    assert json.loads(out)["state_convention"].startswith("post-impact state")


def test_continue_json_is_byte_for_byte_what_branch_save_writes(capsys, monkeypatch, tmp_path):
    import gaitopt.cli.branches as branch_command

    followed = []

    def continue_gait(*args, **kwargs):
        followed.append(branch_command.continue_gait.__wrapped__(*args, **kwargs))
        return followed[-1]

    continue_gait.__wrapped__ = branch_command.continue_gait
    monkeypatch.setattr(branch_command, "continue_gait", continue_gait)
    table = tmp_path / "branch.csv"
    status, out, err = run(capsys, "continue", "goswami", "--param", "slope_deg", "--from", "3", "--to", "3.2",
                           "--json", "--csv", str(table), *QUICK)
    assert status == 0 and not err and len(followed) == 1
    saved = followed[0].save(tmp_path / "branch.json")
    assert saved.read_bytes() == out.encode()
    data = json.loads(out)
    assert (data["from"], data["to"], data["interrupted"]) == (3.0, 3.2, False)
    # --json and --csv together: the JSON on stdout, the table in the file
    rows = list(csv.DictReader(table.open()))
    assert len(rows) == len(data["tree"]["points"]) and rows[-1]["special"] == "EP1"


def test_a_gait_solved_from_another_folder_starts_a_continuation(capsys, monkeypatch, tmp_path):
    """The trial: `solve ../point.toml --json` in a subfolder, then `continue point.toml
    --start` beside it: the same walker, whatever the path (a different one is refused)."""
    (tmp_path / "sub").mkdir()
    (tmp_path / "point.toml").write_text((ROOT / "problems" / "goswami.toml").read_text())
    monkeypatch.chdir(tmp_path / "sub")
    status, out, _ = run(capsys, "solve", "../point.toml", "--json")
    assert status == 0
    (tmp_path / "p.json").write_text(out)
    monkeypatch.chdir(tmp_path)
    status, out, err = run(capsys, "continue", "point.toml", "--param", "slope_deg", "--to", "3.05", "--start",
                           "p.json", *QUICK)
    assert status == 0 and not err and "range covered" in out
    status, _, err = run(capsys, "continue", "point.toml", "--set", "hip_mass=12", "--param", "slope_deg", "--to",
                         "3.05", "--start", "p.json", *QUICK)
    assert status == 2 and len(err) == 1 and "hip_mass = 10.0 against 12," in err[0]


@pytest.mark.parametrize("argv, fragment", [
    (["continue", "--restart", "{corrupt}", "--point", "PD1", "--to", "4"], "not a saved gaitopt result (not JSON"),
    (["continue", "--restart", "{gait}", "--point", "PD1", "--to", "4"], "a saved gait, not a branch"),
    (["continue", "goswami", "--param", "slope_deg", "--to", "4", "--start", "{branch}"], "a saved branch, not a gait"),
    (["continue", "goswami", "--param", "slope_deg", "--to", "4", "--start", "{toml}"], "not a saved gaitopt result"),
    (["continue", "--restart", "{branch}", "--point", "XY9", "--to", "4.6"],
     "--point XY9: no such point; the special points are PD1, EP1, EP2"),
    (["continue", "rollover_gain08", "--param", "slope_deg", "--to", "4", "--start", "{gait}"],
     "saved for another problem than"),
    (["continue", "goswami", "--set", "hip_mass=12", "--param", "slope_deg", "--to", "4", "--start", "{gait}"],
     "hip_mass = 10.0 against 12,"),
    # In the file's keys, as written (a new user's trial: 'slope = 0.0523... against 0.0541...' in radians).
    (["continue", "goswami", "--set", "slope_deg=3.1", "--param", "leg.mass", "--to", "6", "--start", "{gait}"],
     "(slope_deg = 3.0 against 3.1, saved against given)"),
    (["continue", "rollover_gain08", "--param", "slope_deg", "--to", "4", "--start", "{gait}"],
     "leg.foot.kind = \"point\" against \"rollover\""),
    (["continue", "goswami", "--param", "slope_deg", "--from", "4", "--to", "5", "--start", "{gait}"],
     "the gait is at slope_deg = 3, not --from 4"),
    (["continue", "goswami", "--param", "slope_deg", "--to", "5", "--start", "{gait}", "--period", "2"],
     "a period-1 gait, not --period 2"),
    (["continue", "goswami", "--param", "slope_deg", "--from", "3", "--to", "4", "--point", "PD1"],
     "give --restart BRANCH.json too"),
    (["continue", "--restart", "{branch}", "--to", "4"], "name the point to restart from with --point"),
    (["continue", "--restart", "{branch}", "--point", "PD1", "--from", "4", "--to", "4.6"], "leave out --from"),
    (["continue", "--param", "slope_deg", "--from", "3", "--to", "4"], "the problem is missing"),
    (["continue", "--restart", "{branch}", "--point", "PD1", "--to", "4.6", "--set", "hip_mass=9"],
     "--set changes PROBLEM"),
    (["continue", "--restart", "{branch}", "--point", "PD1", "--to", "4.6", "--period", "2"], "--period: a restart"),
    # A new user's trial: the continued key set beside a restart was ignored.
    (["continue", "goswami", "--restart", "{branch}", "--point", "PD1", "--to", "4.6", "--set", "slope_deg=4"],
     "--set slope_deg=4: a restart starts at its point's slope_deg"),
    (["continue", "goswami", "--param", "slope_deg", "--to", "4"], "--from is required"),
    (["continue", "--restart", "{branch}", "--point", "PD1", "--to", "4", "--csv", "{missing_folder}/x.csv"],
     "there is no folder"),
])
def test_bad_saved_inputs_are_one_line_and_exit_2(saved, capsys, tmp_path, argv, fragment):
    (tmp_path / "corrupt.json").write_text(saved["branch"].read_text()[:500])
    (tmp_path / "problem.toml").write_text((ROOT / "problems" / "goswami.toml").read_text())
    names = {"corrupt": tmp_path / "corrupt.json", "gait": saved["gait"], "branch": saved["branch"],
             "toml": tmp_path / "problem.toml", "missing_folder": tmp_path / "nowhere"}
    status, out, err = run(capsys, *[a.format(**names) for a in argv])
    assert status == 2 and len(err) == 1 and fragment in err[0], err
    assert "Traceback" not in out


def test_restart_towards_the_stable_side_of_a_period_doubling_says_why(saved, capsys):
    status, _, err = run(capsys, "continue", "--restart", str(saved["branch"]), "--point", "PD1", "--to", "4.0",
                         "--judge", "0")
    assert status == 1 and len(err) == 1 and "no period-2 gait next to PD1" in err[0]


def test_sweep_export_writes_one_row_per_point_with_its_versions(tmp_path, capsys):
    path = tmp_path / "slopes.toml"
    path.write_text(f'base = "{ROOT / "problems" / "goswami.toml"}"\ntask = "solve"\nbatch_size = 2\n'
                    '[[vary]]\nkey = "slope_deg"\ngrid = [2.0, 4.0, 3]\n')
    sweep = load_sweep(path)
    rows = run_batch(list(sweep.points), sweep.task, sweep.options)
    rows[0] = {**rows[0], "gaitopt_version": "0.0.9"}            # computed by an earlier gaitopt
    write_batch(tmp_path / "data", rows[:2])
    write_batch(tmp_path / "data", rows[2:])
    (tmp_path / "data" / "batch-truncated.parquet").write_bytes(b"PAR1 not really")
    table = tmp_path / "points.csv"
    status, out, err = run(capsys, "sweep-export", str(tmp_path / "data"), "--csv", str(table))
    assert status == 0 and f"3 points (0 failed) written to {table}" in out
    assert len(err) == 1 and "batch-truncated.parquet is not a readable batch file" in err[0]
    written = list(csv.DictReader(table.open()))
    assert [r["point"] for r in written] == ["0", "1", "2"]          # the sweep's order, not the keys'
    assert [float(r["param.slope_deg"]) for r in written] == [2.0, 3.0, 4.0]
    assert all(r["reason"] == "" for r in written)
    by_key = {r["key"]: r for r in rows}
    for r in written:
        source = by_key[r["key"]]
        assert float(r["param.slope_deg"]) == source["param.slope_deg"]
        assert [float(r[f"multiplier_{i}_re"]) for i in (1, 2, 3)] == json.loads(source["multipliers_re"])
        assert r["gaitopt_version"] == source["gaitopt_version"] and r["ipopt_version"]
    assert "multipliers_re" not in written[0] and list(written[0])[-3:] == [
        "gaitopt_version", "casadi_version", "ipopt_version"]
    assert_documented(written[0])
    for argv, fragment in [(["sweep-export", str(tmp_path / "none"), "--csv", str(table)], "no such sweep folder"),
                           (["sweep-export", str(tmp_path), "--csv", str(table)], "no finished batches"),
                           (["sweep-export", str(tmp_path / "data"), "--csv", str(tmp_path / "p.txt")],
                            "the suffix '.txt'")]:
        status, _, err = run(capsys, *argv)
        assert status == 2 and len(err) == 1 and fragment in err[0]


def test_every_column_of_every_table_is_in_the_data_dictionary(tmp_path, capsys):
    """continue --csv, orbit-diagram --csv, sweep-export (solve, continue and population
    sweeps) and simulate --csv: each column documented with its unit."""
    tables = {}
    for name, argv in [
            ("continue", ["continue", "goswami", "--param", "slope_deg", "--from", "3", "--to", "3.1", *QUICK]),
            ("orbit", ["orbit-diagram", "goswami", "--param", "slope_deg", "--from", "3", "--to", "3.1",
                       "--points", "2", "--transient", "3", "--record", "2"]),
            ("simulate", ["simulate", "goswami", "--steps", "2"])]:
        tables[name] = tmp_path / f"{name}.csv"
        status, _, err = run(capsys, *argv, "--csv", str(tables[name]))
        assert status == 0 and not err, err
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(f'base = "{ROOT / "problems" / "goswami.toml"}"\ntask = "continue"\n'
                     '[task_options]\nparameter = "slope_deg"\nstart = 3.0\nstop = 3.05\n'
                     '[[vary]]\nkey = "hip_mass"\nvalues = [10.0]\n')
    loaded = load_sweep(sweep)
    rows = run_batch(list(loaded.points), loaded.task, loaded.options)
    assert rows[0]["status"] == "converged" and rows[0]["reason"] == "" and "end of the range" in rows[0][
        "branch_end"]
    write_batch(tmp_path / "data", rows)
    tables["export"] = tmp_path / "export.csv"
    assert run(capsys, "sweep-export", str(tmp_path / "data"), "--csv", str(tables["export"]))[0] == 0
    population = tmp_path / "population.toml"
    population.write_text(f'base = "{ROOT / "problems" / "amputee_mid.toml"}"\ntask = "solve"\n'
                          '[population]\ncount = 2\n"person.mass" = {distribution = "normal", mean = 80.0, std = 5.0}\n')
    people = load_sweep(population)
    assert [p.values["person"] for p in people.points] == [0, 1]
    for point in people.points:       # the table of a population sweep, its rows not computed
        row = {"key": point.key, "point": point.index, **{f"param.{k}": v for k, v in point.values.items()}}
        assert_documented(row)
    for name, path in tables.items():
        columns = next(csv.reader(path.open()))
        assert_documented([c for c in columns if not (name == "orbit" and c == "slope_deg")])
    assert next(csv.reader(tables["orbit"].open()))[0] == "slope_deg"       # <PARAM>, documented
    assert documented("<PARAM>", dictionary()) == "the key's"


def test_the_saved_gait_has_the_step_and_stride_periods_the_docs_list(capsys):
    """docs/problem-files.md lists `step_period` (mean over the period) and `stride_period`
    among the saved gait's fields; a new user's trial found neither."""
    status, out, _ = run(capsys, "solve", "amputee_mid", "--json")
    data = json.loads(out)
    periods = [step["step_period"] for step in data["steps"]]
    assert status == 0 and data["stride_period"] == pytest.approx(sum(periods), rel=1e-15)
    assert data["step_period"] == pytest.approx(sum(periods) / len(periods), rel=1e-15)
