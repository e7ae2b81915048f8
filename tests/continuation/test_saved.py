"""Saved results: gaits and branches written, read back, rebuilt and verified, and
continuations restarted from their labelled points.

Expected values:
* a gait read back is the gait saved: state0, multipliers and steps to 1e-12 (the
  saved unknowns z are exact in JSON; Newton's method finds them solved);
* a branch read back has the points, tags, special points and children saved, and
  gives the same tables;
* a restart from the period doubling PD1 lands on the period-2 branch that the
  continuation switched onto itself, and a restart from a plain point on the branch
  through it (both compared where they overlap, to the continuation's accuracy);
* a continuation from a saved gait is the continuation from the solved gait.
"""

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gaitopt
from gaitopt.base.plain import PlainDataError, from_plain, to_plain
from gaitopt.continuation.branch import (
    BranchEnd,
    ContinuationSettings,
    SpecialAction,
    SpecialKind,
)
from gaitopt.continuation.gaits import continue_gait
from gaitopt.continuation.restart import continue_from, restart
from gaitopt.continuation.saved import (
    SavedResultError,
    load_result,
    problem_difference,
    rebuild,
    result_from_dict,
)
from gaitopt.hybrid.steps import SimulationSettings
from gaitopt.model.problem import from_dict
from gaitopt.periodic.orbit import solve, solve_near
from gaitopt.periodic.settings import GaitChoice, GaitError, OrbitSettings, SolveMethod


@pytest.fixture(scope="module")
def pd_branch():
    """Goswami's walker, slope 4.0 -> 4.6 deg, switched once onto the period-2 branch
    (the period doubling is near 4.39 deg; tests/continuation/test_continuation.py)."""
    settings = ContinuationSettings(max_period=2)
    branch = continue_gait(gaitopt.load("goswami"), "slope_deg", 4.0, 4.6, settings)
    branch.settings = settings
    return branch


@pytest.fixture(scope="module")
def saved_branch(pd_branch, tmp_path_factory):
    return pd_branch.save(tmp_path_factory.mktemp("saved") / "branch.json")


def assert_same_gait(got, want, tol=1e-12):
    assert got.converged and got.period == want.period and got.stance0 == want.stance0
    assert np.max(np.abs(got.state0 - want.state0)) <= tol
    assert np.max(np.abs(got.floquet_multipliers - want.floquet_multipliers)) <= tol
    assert len(got.steps) == len(want.steps)
    for a, b in zip(got.steps, want.steps):
        assert a.stance_leg == b.stance_leg and a.phases == b.phases
        for name in ("step_period", "interleg_angle", "step_length", "velocity", "energy", "rollover_arc_used"):
            assert abs(getattr(a, name) - getattr(b, name)) <= tol, name


@pytest.mark.parametrize("fixture", ["goswami_gait", "rollover_gait"])
def test_a_saved_gait_loads_as_the_gait(fixture, request, tmp_path):
    gait = request.getfixturevalue(fixture)
    path = gait.save(tmp_path / "gait.json")
    data = json.loads(path.read_text())
    assert data["kind"] == "gait" and data["format"] == 1 and set(data["versions"]) == {"gaitopt", "casadi", "ipopt"}
    assert data["problem_definition"]["raw"] == gait.problem.raw
    loaded = load_result(path)
    assert_same_gait(loaded, gait)
    assert loaded.problem == gait.problem and loaded.settings == gait.settings
    assert loaded.walked == gait.walked and loaded.attractor == gait.attractor
    assert loaded.system is not None and loaded.verification_error <= loaded.settings.verify_tol
    # the saved form is also what `solve --json` prints: every earlier key is still there
    assert {"problem", "steps", "floquet_multipliers", "spectral_radius", "stable", "state0", "stance0",
            "walked", "attractor"} <= set(data)


def test_a_stride_of_unequal_legs_loads(tmp_path):
    """Two legs, two steps, a phase plan per step (the amputee walker's stride)."""
    gait = solve(gaitopt.load("amputee_mid"), attractor=None)
    assert gait.converged and gait.period == 2
    assert_same_gait(load_result(gait.save(tmp_path / "stride.json")), gait)


def test_a_gait_beside_the_natural_one_loads_with_it(tmp_path):
    """A new user's trial: `solve` of a walker that settles into a gait of another period
    reports the natural-period gait beside it, and `load_result` lost it (None, and saved
    again as null).  Goswami at 3.9 deg settles into a stable 3-step gait beside its stable
    1-step one."""
    gait = solve(gaitopt.load("goswami", {"slope_deg": 3.9}))
    assert gait.period == 3 and gait.natural_gait is not None
    path = gait.save(tmp_path / "gait.json")
    loaded = load_result(path)
    assert_same_gait(loaded.natural_gait, gait.natural_gait)
    assert loaded.natural_gait.walked is False and loaded.natural_gait.system is not None
    assert json.loads(loaded.save(tmp_path / "again.json").read_text()) == json.loads(path.read_text())
    data = json.loads(path.read_text())
    data["natural_gait"]["z"] = [v + 1e-3 for v in data["natural_gait"]["z"]]
    data["natural_gait"]["state0"] = [v + 1e-3 for v in data["natural_gait"]["state0"]]
    (tmp_path / "changed.json").write_text(json.dumps(data))
    with pytest.raises(SavedResultError, match=r"\(its natural_gait\).*not the saved gait"):
        load_result(tmp_path / "changed.json")


def _saved(gait, tmp_path, change):
    data = json.loads(gait.save(tmp_path / "gait.json").read_text())
    change(data)
    path = tmp_path / "changed.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize("change, fragment", [
    (lambda d: d.update(kind="basin"), "not a saved gaitopt result"),
    (lambda d: d.update(format=2), "format 2; this gaitopt reads format 1"),
    (lambda d: d.pop("z"), "without its phase plan and shooting unknowns z"),
    (lambda d: d.pop("steps"), "a damaged saved gait (missing 'steps')"),
    (lambda d: d.update(converged=False), "found no gait"),
    (lambda d: d["problem_definition"]["raw"].update(hip_mass=-1.0),
     "its saved problem (problem_definition.raw, saved from "),
    (lambda d: d["problem_definition"]["raw"].update(hip_mass=12.0), "not the saved gait"),
    (lambda d: d.update(z=[v + 1e-3 for v in d["z"]], state0=[v + 1e-3 for v in d["state0"]]),
     "not the saved gait"),
    (lambda d: d["settings"].update(rk_step="fast"), "settings.rk_step: expected a number"),
    (lambda d: d.update(z=["a", *d["z"][1:]]), "a damaged saved gait (could not convert string to float: 'a')"),
    (lambda d: d.update(plan="garbage"), "plan: expected a list of the steps' phase plans, got 'garbage'"),
    # hand-edited descriptors were loaded and silently replaced by the gait's own (a new user's trial)
    (lambda d: d.update(stable=not d["stable"]), "its saved stable = False is True in the gait it solves to"),
    (lambda d: d.update(cost_of_transport=0.9), "its saved cost_of_transport = 0.9 is "),
    (lambda d: d["steps"][0].update(step_length=1.0), "its saved steps[0].step_length = 1.0 is "),
    (lambda d: d["floquet_multipliers"][0].__setitem__(0, 0.5), "its saved Floquet multipliers are not those"),
    (lambda d: d["steps"][0].update(step_period=d["steps"][0]["step_period"] + 1e-6), "its saved step periods"),
    (lambda d: d.update(stance0="right"), "first stance leg 'right' are not those of the gait it solves to"),
    (lambda d: d.update(stance0="middle"), "stance0 'middle' is not one of its problem's legs, left or right"),
    (lambda d: d.update(state0=None), "state0: expected four finite numbers, got None"),
    # ... and the monodromy matrix, a junk natural gait, a NaN among the unknowns (a tenth trial)
    (lambda d: d["monodromy"][0].__setitem__(0, 100.0), "its saved monodromy[0][0] = 100.0 is "),
    (lambda d: d.update(natural_gait={"foo": 1}), "natural_gait is neither a saved gait nor null"),
    (lambda d: d.update(z=[math.nan, *d["z"][1:]]), "z: the shooting unknowns hold a number that is not finite"),
    (lambda d: d.update(converged=False, reason=""), "the report of a solve that found no gait, not a gait"),
])
def test_a_file_that_is_not_the_saved_gait_is_refused(goswami_gait, tmp_path, change, fragment):
    path = _saved(goswami_gait, tmp_path, change)
    with pytest.raises(SavedResultError) as error:
        load_result(path)
    assert fragment in str(error.value) and "\n" not in str(error.value)
    assert str(error.value).startswith(str(path))


def test_files_that_are_no_results_are_refused(tmp_path):
    for name, text, fragment in [("a.json", "{", "not JSON"), ("b.json", "[1, 2]", "not a saved gaitopt result"),
                                 ("c.json", "", "not JSON"), ("d.toml", 'name = "x"\n', "not JSON")]:
        (tmp_path / name).write_text(text)
        with pytest.raises(SavedResultError, match=fragment):
            load_result(tmp_path / name)
    with pytest.raises(SavedResultError, match="no such file"):
        load_result(tmp_path / "missing.json")
    assert issubclass(SavedResultError, GaitError) and gaitopt.load_result is load_result


def test_a_saved_branch_loads_with_its_points_tags_and_children(pd_branch, saved_branch):
    loaded = load_result(saved_branch)
    assert [(b.name, b.period, b.end, len(b.points)) for b in loaded.all_branches()] == \
        [(b.name, b.period, b.end, len(b.points)) for b in pd_branch.all_branches()]
    assert list(loaded.tags()) == list(pd_branch.tags()) == ["PD1", "EP1", "EP2"]
    assert loaded.settings == pd_branch.settings
    for a, b in zip(loaded.all_branches(), pd_branch.all_branches()):
        assert [p.parameter for p in a.points] == [p.parameter for p in b.points]
        assert [p.arclength for p in a.points] == [p.arclength for p in b.points]
        assert [p.labels for p in a.points] == [p.labels for p in b.points]
        for x, y in zip(a.points, b.points):
            assert np.array_equal(x.gait.state0, y.gait.state0) and np.array_equal(x.gait.z, y.gait.z)
            assert x.gait.plan == y.gait.plan and x.gait.steps == tuple(
                replace(s, phase_indices=(), phase_states=()) for s in y.gait.steps)
        assert [(s.kind, s.parameter, s.label, s.action, s.tag) for s in a.special] == \
            [(s.kind, s.parameter, s.label, s.action, s.tag) for s in b.special]
        assert [a.points.index(s.point) for s in a.special] == [b.points.index(s.point) for s in b.special]
    doubling = loaded.tags()["PD1"]
    assert doubling.kind is SpecialKind.PERIOD_DOUBLING and doubling.child is loaded.children[0]
    assert np.allclose(doubling.eigenvector, pd_branch.tags()["PD1"].eigenvector, rtol=0, atol=0)
    assert loaded.long_rows() == pd_branch.long_rows() and loaded.summary() == pd_branch.summary()


def test_a_branch_point_rebuilds_into_the_verified_gait(pd_branch, saved_branch):
    loaded = load_result(saved_branch)
    for index in (0, len(loaded.points) // 2):
        point = loaded.points[index]
        assert point.gait.system is None                   # kept as data
        assert_same_gait(rebuild(point.gait), pd_branch.points[index].gait, tol=1e-9)


def test_restart_at_a_period_doubling_lands_on_the_period_2_branch(pd_branch, saved_branch):
    loaded = load_result(saved_branch)
    restarted = restart(loaded, "pd1", 4.6)
    assert restarted.period == 2 and restarted.end is BranchEnd.RANGE_COVERED
    # named as in the saved file (PD1 switched onto 1.1), its tags after the file's (EP1, EP2)
    assert restarted.name == "1.1" and list(restarted.tags()) == ["EP3"]
    assert restarted.tag_start == {"PD": 1, "EP": 2}
    again = result_from_dict(json.loads(restarted.to_json()))
    assert again.name == "1.1" and list(again.tags()) == ["EP3"] and again.tag_counts() == {"PD": 1, "EP": 3}
    doubling = loaded.tags()["PD1"].parameter
    assert 0 < restarted.points[0].parameter - doubling < 0.01
    # Both end near 4.6 deg on one gait: the switched-onto branch's last gait solved again
    # at the restarted branch's last value has the same two steps (in either order).
    ours, theirs = restarted.points[-1], pd_branch.children[0].points[-1]
    assert ours.parameter == pytest.approx(4.6, abs=1e-7) and theirs.parameter == pytest.approx(4.6, abs=1e-6)
    there = solve_near(theirs.gait, ours.gait.problem)
    assert there.converged and there.period == 2
    starts = sorted(tuple(s.state_start) for s in ours.gait.steps)
    expected = sorted(tuple(s.state_start) for s in there.steps)
    assert np.max(np.abs(np.array(starts) - np.array(expected))) < 1e-9
    assert abs(ours.gait.steps[0].step_period - ours.gait.steps[1].step_period) > 1e-4   # period 2 indeed


def test_restart_at_a_plain_point_continues_the_branch_through_it(pd_branch, saved_branch):
    loaded = load_result(saved_branch)
    restarted = restart(loaded, "1:5", 4.0, settings=ContinuationSettings(switch_branches=False))
    assert restarted.period == 1 and restarted.points[0].parameter == loaded.points[5].parameter
    assert restarted.name == "1" and list(restarted.tags()) == ["EP3"]
    assert restarted.points[-1].parameter == pytest.approx(4.0, abs=1e-7)
    assert np.max(np.abs(restarted.points[-1].gait.state0 - pd_branch.points[0].gait.state0)) < 1e-6


def test_an_unknown_point_is_refused_with_the_labels_there_are(saved_branch):
    loaded = load_result(saved_branch)
    for spec in ("PD2", "NS1", "2:0", "x"):
        with pytest.raises(GaitError, match=r"the special points are PD1, EP1, EP2.*branches 1, 1\.1"):
            loaded.point_at(spec)
    last = len(loaded.points) - 1
    with pytest.raises(GaitError, match=rf"--point 1:999: branch 1 has points 0 to {last}$"):
        loaded.point_at("1:999")
    with pytest.raises(GaitError, match=rf"--point 1\.1:999: branch 1\.1 has points 0 to "
                       rf"{len(loaded.children[0].points) - 1}$"):
        loaded.point_at("1.1:999")


def test_only_tags_with_a_point_are_offered(saved_branch):
    """A tag without a branch point (a file of an older gaitopt: PL1 and MX1 had none) is
    not listed among the points to start from, and asked for says so."""
    loaded = load_result(saved_branch)
    loaded.tags()["PD1"].point = None
    with pytest.raises(GaitError, match="PD1 has no branch point to start from .*start from are EP1, EP2$"):
        loaded.point_at("PD1")
    with pytest.raises(GaitError, match="the special points are EP1, EP2, and any point"):
        loaded.point_at("XY1")


def test_the_period_limit_and_failures_are_at_points_of_the_branch(goswami):
    """PL1 is at the point of the period doubling it stopped; a restart from it with a
    higher maximum period follows the period-doubled branch."""
    branch = continue_gait(goswami, "slope_deg", 4.3, 4.45, ContinuationSettings(max_period=1))
    tags = branch.tags()
    assert list(tags) == ["PD1", "PL1", "EP1"] and tags["PL1"].point is tags["PD1"].point
    assert branch.point_at("PL1")[1] is tags["PD1"].point
    doubled = restart(branch, "PL1", 4.45, settings=ContinuationSettings(max_period=2))
    assert doubled.period == 2 and doubled.name == "1.1" and list(doubled.tags()) == ["EP2"]
    with pytest.raises(GaitError, match="period-doubled branch has period 2, beyond the maximum period 1"):
        restart(branch, "PL1", 4.45, settings=ContinuationSettings(max_period=1))


def test_a_continuation_from_a_saved_gait_is_the_continuation_from_the_solve(goswami, tmp_path):
    settings = ContinuationSettings(switch_branches=False)
    solved = continue_gait(goswami, "slope_deg", 3.0, 3.5, settings)
    start = solve(gaitopt.load("goswami"))
    loaded = load_result(start.save(tmp_path / "gait.json"))
    again = continue_from(loaded, "slope_deg", 3.5, settings, base=goswami)
    assert len(again.points) == len(solved.points) and again.end is solved.end
    for a, b in zip(again.points, solved.points):
        assert a.parameter == pytest.approx(b.parameter, abs=1e-9)
        assert np.max(np.abs(a.gait.state0 - b.gait.state0)) < 1e-9


def test_a_copy_of_the_problem_elsewhere_is_the_same_problem(goswami, tmp_path):
    """Where the file is and what it is called are no part of the walker (the trial's
    `solve ../point.toml`, then `continue point.toml --start`)."""
    text = Path(goswami.source).read_text()
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "other.toml").write_text(text)
    copy = gaitopt.load(tmp_path / "sub" / "other.toml")
    assert copy.source != goswami.source
    assert problem_difference(goswami, copy) is None
    assert problem_difference(goswami, copy.with_values({"hip_mass": 11.0})) == "hip_mass = 10.0 against 11.0"
    # An option reads as the problem file spells it.
    assert problem_difference(goswami, copy.with_values({"model": "a4_limit"})) == \
        "model = 'rolling' against 'a4_limit'"


def test_a_tampered_saved_problem_is_named_by_the_saved_file(goswami_gait, tmp_path):
    path = _saved(goswami_gait, tmp_path, lambda d: d["problem_definition"]["raw"].update(hip_mass=-1.0))
    with pytest.raises(SavedResultError) as error:
        load_result(path)
    message = str(error.value)
    assert message.startswith(f"{path}: its saved problem") and "does not validate: key 'hip_mass'" in message
    assert f"{goswami_gait.problem.source}:" not in message     # the bad value is not in the problem file


def test_problems_differ_by_their_first_differing_field(goswami):
    assert problem_difference(goswami, gaitopt.load("goswami")) is None
    # a value through degrees and back differs in its last bit only: the same problem
    assert problem_difference(goswami, goswami.with_values({"slope_deg": math.degrees(goswami.slope)})) is None
    assert problem_difference(goswami, goswami.with_values({"hip_mass": 11.0})) == "hip_mass = 10.0 against 11.0"


finite = st.floats(1e-6, 10, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(period=st.none() | st.integers(1, 64), method=st.sampled_from(SolveMethod),
       choice=st.sampled_from(GaitChoice), rk_step=finite, tol=finite,
       settle=st.lists(st.floats(1e-12, 1.0) | st.just(math.inf), max_size=4),
       rtol=finite, judge=st.booleans())
def test_settings_survive_json_as_plain_data(period, method, choice, rk_step, tol, settle, rtol, judge):
    orbit = OrbitSettings(period=period, method=method, gait=choice, rk_step=rk_step, tol=tol,
                          settle_tols=tuple(settle), simulation=SimulationSettings(rtol=rtol),
                          **({} if judge else {"attractor": None}))
    assert from_plain(OrbitSettings, json.loads(json.dumps(to_plain(orbit), allow_nan=False))) == orbit


def test_plain_data_of_the_wrong_shape_is_refused():
    with pytest.raises(PlainDataError, match="OrbitSettings.colour: not a field"):
        from_plain(OrbitSettings, {"colour": 1})
    with pytest.raises(PlainDataError, match="OrbitSettings.period: expected an integer"):
        from_plain(OrbitSettings, {"period": 1.5})
    with pytest.raises(PlainDataError, match="OrbitSettings.method: 'fast' is not one of"):
        from_plain(OrbitSettings, {"method": "fast"})
    with pytest.raises(PlainDataError, match="period = 0: must be an integer from 1 to 64"):
        from_plain(OrbitSettings, {"period": 0})


def test_a_saved_gait_is_continued_without_its_problem_file(goswami_gait, tmp_path, capsys):
    """The saved gait carries its problem: `continue --start GAIT.json` needs no PROBLEM (it
    said "the problem is missing", a new user's trial); --set has nothing to change then, and
    a saved branch or curve given as --start is named as what it is."""
    from gaitopt.cli import main

    path = tmp_path / "gait.json"
    path.write_text(goswami_gait.to_json())
    assert main(["continue", "--start", str(path), "--param", "slope_deg", "--to", "3.2", "--no-switch",
                 "--judge", "0", "--json"]) == 0
    out = capsys.readouterr().out
    branch = json.loads(out)
    assert branch["from"] == pytest.approx(3.0) and branch["branches"][0]["end"] == "range covered"
    assert main(["continue", "--start", str(path), "--param", "slope_deg", "--to", "3.2", "--set", "hip_mass=3"]) == 2
    assert "with --start alone the problem is the saved gait's" in capsys.readouterr().err
    # The saved slope comes back from radians as 3.0000000000000004 deg: still an empty range.
    assert main(["continue", "--start", str(path), "--param", "slope_deg", "--to", "3"]) == 2
    assert "the range is empty" in capsys.readouterr().err
    saved = tmp_path / "branch.json"
    saved.write_text(out)
    assert main(["continue", "--start", str(saved), "--param", "slope_deg", "--to", "3.2"]) == 2
    assert "a saved branch, not a gait (restart from one of its points" in capsys.readouterr().err


def test_a_restart_from_a_physical_limit_goes_back_only():
    """A new user's trial: a restart from TC1 (the Goswami walker's trailing foot no longer
    leaving the slope, 12.300968 deg) on towards 20 deg took one step and reported a TC2
    where nothing is zero.  Beyond the limit the orbit is no walk of the model: that way is
    refused; back from it the branch goes on."""
    branch = continue_gait(gaitopt.load("goswami"), "slope_deg", 3.0, 20.0, switch_branches=False)
    (stop,) = [s for s in branch.special if s.kind is SpecialKind.TRAILING_CONTACT]
    with pytest.raises(GaitError, match=r"beyond TC1 \(trailing-foot contact at slope_deg = 12.30"):
        restart(branch, "TC1", 20.0)
    back = restart(branch, "TC1", 12.1)
    assert back.end is BranchEnd.RANGE_COVERED and back.points[0].parameter == pytest.approx(stop.parameter)
    assert not [s for s in back.special if s.kind is SpecialKind.TRAILING_CONTACT]


def test_a_restart_from_the_doubling_that_ends_a_doubled_branch_follows_the_gait_it_doubles(tmp_path):
    """An outside trial: big arc feet (radius 0.9 m), continued down in the radius, walk a
    period-2 gait whose branch ends at PD1 (radius 0.7693), where it meets the period-1 gait it
    doubles, and the branch's end says to continue that gait with period 1.  A restart from
    PD1 tried to double the period-2 gait ("no period-4 gait next to PD1") and `--period 1` is
    refused with --restart; it follows the period-1 gait through PD1 now, the gait a direct
    solve gives there."""
    problem = from_dict({"name": "big arc", "slope_deg": 2.0, "hip_mass": 10.0,
                         "leg": {"mass": 5.0, "length": 1.0, "com_from_ankle": 0.5,
                                 "foot": {"kind": "arc", "radius": 0.9, "hindfoot_arc": 0.1, "forefoot_arc": 0.2}}})
    branch = load_result(continue_gait(problem, "leg.foot.radius", 0.9, 0.6).save(tmp_path / "arc.json"))
    end = branch.tags()["PD1"]
    assert branch.period == 2 and end.action is SpecialAction.STOPS and "continue it with period 1" in end.label
    single = restart(branch, "PD1", 0.6)
    assert single.period == 1 and single.points[0].parameter == pytest.approx(end.parameter, abs=1e-12)
    assert np.min(np.abs(np.asarray(single.points[0].gait.floquet_multipliers) + 1)) < 1e-6
    far = single.points[-1]
    direct = solve(far.gait.problem, OrbitSettings(period=1, attractor=None))
    assert np.max(np.abs(direct.state0 - far.gait.state0)) < 1e-9
