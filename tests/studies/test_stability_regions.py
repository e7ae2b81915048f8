"""The stability-region study (gaitopt.studies.stability_regions) on a small region: its
curve agrees with the branches' own period doublings, its figure and report are written."""

from gaitopt.base.tables import read_csv
from gaitopt.continuation.bordered import Condition
from gaitopt.plots.curves import stable_spans
from gaitopt.studies import stability_regions as study


def test_a_small_region_checks_its_curve_against_its_branches(tmp_path, monkeypatch):
    region = study.Region("small", "Goswami walker", "goswami", (), ("slope_deg", "mass_ratio"), 1,
                          (study.CurvePart(Condition.PERIOD_DOUBLING, 4.3, 2.0, 1.8),), (1.8, 2.0), (4.0, 3.5, 4.8))
    paths = study.run_region(region, tmp_path, workers=1)
    assert {p.name for p in paths} >= {"small_curves.csv", "small_branches.csv", "small_checks.csv", "small.png"}
    checks = read_csv(tmp_path / "small_checks.csv")
    assert [c["mass_ratio"] for c in checks] == [1.8, 2.0]
    assert all(c["difference"] < 1e-6 for c in checks)
    branches = read_csv(tmp_path / "small_branches.csv")
    assert {b["special"] for b in branches} >= {"period doubling"}
    monkeypatch.setattr(study, "REGIONS", (region,))
    report = study.write_report(tmp_path).read_text()
    assert "| 0 | 1.8 |" in report and "Largest difference" in report


def test_stable_spans_are_the_stretches_of_stable_points():
    assert stable_spans([1, 2, 3, 4, 5], [True, True, False, True, True]) == [(1.0, 2.0), (4.0, 5.0)]
    assert stable_spans([3, 2, 1], [False, False, False]) == []
    assert stable_spans([3, 2, 1], [True, True, True]) == [(1.0, 3.0)]


def test_the_command_refuses_bad_input_before_any_work(tmp_path, monkeypatch, capsys):
    from gaitopt.cli.app import main

    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert main(["stability-regions", "--out", str(blocker / "regions")]) == 2
    assert main(["stability-regions", "--quick", "--out", str(tmp_path / "r"), "--workers", "0"]) == 2
    monkeypatch.setenv("GAITOPT_WORKERS", "two")
    assert main(["stability-regions", "--quick", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 3, err
    assert not (tmp_path / "r").exists() or list((tmp_path / "r").iterdir()) == []


def test_a_curve_point_the_branch_stops_before_is_said_so():
    """At forefoot arc 0.17 m the branch in the gain covers the second fold's gain (2.55)
    on its first sheet but stops at a premature swing-foot contact (2.633) on the way back,
    before it: the check names where its parts stop instead of "not located"."""
    region = study.REGIONS[-1]
    key1, key2 = region.params
    end = "stopped at a special point: premature swing-foot contact at 2.63294"
    branches = [{key2: 0.17, key1: g, "special": "fold" if g == 3.39 else "", "end": end} for g in (1.19, 3.39, 2.63)]
    check = study.branch_check(region, {"curve": 1, key2: 0.17, "curve_" + key1: 2.55}, branches)
    assert check["note"] == ("no fold located there by the branch (its parts stop at: premature swing-foot contact "
                             "at 2.63294)")
