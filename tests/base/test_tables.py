"""Result tables carry the versions that made them (gaitopt.base.tables)."""

import csv
import re
from pathlib import Path

import casadi

import gaitopt
from gaitopt import cli
from gaitopt.base.tables import ipopt_version, read_csv, write_csv


def test_every_csv_row_carries_the_versions(tmp_path):
    path = write_csv(tmp_path / "t.csv", [{"a": 1, "b": 2.5}, {"a": 2, "c": True}])
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    assert rows[0]["gaitopt_version"] == gaitopt.__version__ and rows[1]["casadi_version"] == casadi.__version__
    assert rows[0]["ipopt_version"] == ipopt_version()
    assert read_csv(path) == [{"a": 1, "b": 2.5, "c": ""}, {"a": 2, "b": "", "c": True}]
    assert not (tmp_path / "t.csv.tmp").exists()


def test_the_ipopt_version_is_the_loaded_library():
    """The banner probe against the version in the name of the shared library that
    CasADi ships (libipopt.so.3.14.19 or libipopt.3.14.19.dylib): two sources."""
    names = [p.name for p in Path(casadi.__file__).parent.iterdir() if "libipopt" in p.name]
    shipped = {m.group(1) for n in names if (m := re.search(r"ipopt\D*(\d+\.\d+\.\d+)", n))}
    assert re.fullmatch(r"\d+\.\d+\.\d+", ipopt_version())
    if shipped:  # a CasADi built against a system Ipopt has no copy of its own
        assert shipped == {ipopt_version()}


def test_the_simulate_command_csv_carries_them(tmp_path):
    out = tmp_path / "steps.csv"
    assert cli.main(["simulate", "problems/goswami.toml", "--steps", "2", "--csv", str(out)]) == 0
    header = out.read_text().splitlines()[0].split(",")
    assert {"gaitopt_version", "casadi_version", "ipopt_version"} <= set(header) and "step_period" in header


def test_shipped_problems_are_found_by_name():
    """`gaitopt solve goswami` works from any folder: names resolve to the shipped files
    (the repository's folders here, package data after `pip install .`)."""
    from gaitopt.model import shipped
    from gaitopt.model.problem import load

    assert shipped.problem("goswami").is_file() and shipped.problem("feet/esar_1").is_file()
    assert (shipped.TRIAL_DIR / "rawdata.txt").is_file() and (shipped.TRIAL_DIR / "LICENSE.txt").is_file()
    assert load("goswami").name == load(shipped.problem("goswami")).name
    from gaitopt.batch.sweep_files import load_sweep
    from gaitopt.prosthesis.keel import load_keel

    assert load_keel("feet/esar_1").name == load_keel(shipped.problem("feet/esar_1")).name
    assert load_sweep("sweeps/tutorial").name == "tutorial"
