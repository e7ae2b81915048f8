"""Result tables carry the versions that made them (gaitopt.tables)."""

import csv

import casadi

import gaitopt
from gaitopt import cli
from gaitopt.tables import read_csv, write_csv


def test_every_csv_row_carries_the_versions(tmp_path):
    path = write_csv(tmp_path / "t.csv", [{"a": 1, "b": 2.5}, {"a": 2, "c": True}])
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    assert rows[0]["gaitopt_version"] == gaitopt.__version__ and rows[1]["casadi_version"] == casadi.__version__
    assert read_csv(path) == [{"a": 1, "b": 2.5, "c": ""}, {"a": 2, "b": "", "c": True}]
    assert not (tmp_path / "t.csv.tmp").exists()


def test_the_simulate_command_csv_carries_them(tmp_path):
    out = tmp_path / "steps.csv"
    assert cli.main(["simulate", "problems/goswami.toml", "--steps", "2", "--csv", str(out)]) == 0
    header = out.read_text().splitlines()[0].split(",")
    assert "gaitopt_version" in header and "casadi_version" in header and "step_period" in header


def test_shipped_problems_are_found_by_name():
    """`gaitopt solve goswami` works from any folder: names resolve to the shipped files
    (the repository's folders here, package data after `pip install .`)."""
    from gaitopt import shipped
    from gaitopt.problem import load

    assert shipped.problem("goswami").is_file() and shipped.problem("feet/esar_1").is_file()
    assert (shipped.TRIAL_DIR / "rawdata.txt").is_file() and (shipped.TRIAL_DIR / "LICENSE.txt").is_file()
    assert load("goswami").name == load(shipped.problem("goswami")).name
