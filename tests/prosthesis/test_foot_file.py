"""fit-foot's finished answer: the fitted foot written as a foot file and read back, fitted
values at a bound flagged, the placement guidelines compared as printed; rollover's
walker problem on the fitted shape."""

import json
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_foot_fit import MODULI, synthetic_cases, test_keel

import gaitopt
from gaitopt import cli
from gaitopt.model import shipped
from gaitopt.model.shipped import TRIAL, TRIAL_MASS
from gaitopt.prosthesis.bounds import AT_BOUND, Bound, DesignVariable
from gaitopt.prosthesis.foot_fit import FitSettings, Guidelines, fit_stiffness
from gaitopt.prosthesis.keel import load_keel


def test_fit_foot_out_reads_back_as_the_final_design(tmp_path, capsys):
    """The written foot is the final stage's: the same keel, its materials and every element's
    thickness exactly; refitting it starts where the first fit ended (same RMS and mass)."""
    out = tmp_path / "foot.toml"
    assert cli.main(["fit-foot", "feet/sach", "--rollover", str(TRIAL), "--mass", str(TRIAL_MASS), "--json",
                     "--out", str(out)]) == 0
    first = json.loads(capsys.readouterr().out)
    final = first["stages"][-1]
    foot, original = load_keel(out), load_keel("feet/sach")
    np.testing.assert_array_equal(foot.keel.nodes, original.keel.nodes)
    np.testing.assert_array_equal(foot.keel.elements, original.keel.elements)
    np.testing.assert_array_equal(foot.keel.thickness, final["thickness"])
    assert {p.name: p.material for p in foot.keel.parts} == final["materials"]
    assert foot.fit == original.fit
    assert cli.main(["fit-foot", str(out), "--rollover", str(TRIAL), "--mass", str(TRIAL_MASS), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)["stages"][0]
    assert again["rms"] == pytest.approx(final["rms"], rel=1e-9)
    assert again["mass"] == pytest.approx(final["mass"], rel=1e-12)


def test_fit_foot_text_names_units_and_what_it_wrote(tmp_path, capsys):
    out = tmp_path / "foot.toml"
    assert cli.main(["fit-foot", "feet/sach", "--rollover", str(TRIAL), "--mass", str(TRIAL_MASS),
                     "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert " GPa " in text and re.search(r"thickness fitted( \d+\.\d\d)+ mm", text)
    assert text.rstrip().endswith(f"foot written to {out}")


def test_a_fit_forced_to_its_bounds_flags_each_value_and_the_bound():
    """Targets from an 8-to-5 mm taper, thickness bounded to 6.8-7.0 mm: the exact fit lies
    outside the band, so the fit ends against a bound somewhere; each value flagged is at
    the bound it names, each other one inside the band.  The free fit flags nothing."""
    truth = test_keel()
    cases = synthetic_cases(truth, MODULI)
    start = test_keel(np.full(10, 0.0069))
    sole = truth.part_elements[1]
    low, high = 6.8e-3, 7.0e-3
    fit = fit_stiffness(start, cases, MODULI, FitSettings(vary_thickness=("sole",), smoothness=0.0,
                                                          thickness_bounds=(low, high)))
    assert fit.converged, fit.status
    assert fit.at_bounds
    flagged = {hit.element: hit for hit in fit.at_bounds}
    for k, h in enumerate(fit.thickness[sole]):
        assert low * (1 - 1e-8) <= h <= high * (1 + 1e-8)
        if k in flagged:
            hit = flagged[k]
            assert hit.variable is DesignVariable.THICKNESS and hit.name == "sole"
            assert hit.limit == {Bound.LOWER: low, Bound.UPPER: high}[hit.bound]
            assert hit.value == pytest.approx(hit.limit, rel=AT_BOUND)
            assert f"at the {hit.bound.value} bound {hit.limit * 1e3:g} mm" in hit.describe()
        else:
            assert min(h - low, high - h) > AT_BOUND * low
    free = fit_stiffness(start, cases, MODULI, FitSettings(vary_thickness=("sole",), smoothness=0.0))
    assert free.converged and free.at_bounds == ()


def test_fit_foot_prints_a_bound_hit(tmp_path, capsys):
    """A foot file whose thickness bounds are tight: the command flags the values at a bound."""
    text = (shipped.problem("feet/sach").read_text()
            + "thickness_bounds = [0.004, 0.0045]\n")
    path = tmp_path / "tight.toml"
    path.write_text(text)
    assert cli.main(["fit-foot", str(path), "--rollover", str(TRIAL), "--mass", str(TRIAL_MASS)]) == 0
    hits = [line for line in capsys.readouterr().out.splitlines() if "AT A BOUND" in line]
    assert hits and all(re.search(r"at the (lower|upper) bound (4|4\.5) mm$", line) for line in hits)


@given(offset=st.floats(-0.03, 0.03), sole=st.floats(0.1, 0.4))
@settings(max_examples=300, deadline=None)
def test_a_guideline_refuses_only_what_it_prints_beyond_the_allowance(offset, sole):
    """Whatever the offset and lengths, a refusal's printed value lies beyond the printed
    allowance, and a value printed at or within it is not refused."""
    problems = Guidelines(offset, sole, 0.2).problems()
    pylon = [p for p in problems if p.startswith("guideline 2")]
    if pylon:
        value, allowed = re.search(r"stands ([+-]\d+\.\d) mm.*within (\d+) mm", pylon[0]).groups()
        assert abs(float(value)) > float(allowed)
    else:
        assert abs(float(f"{offset * 1e3:.1f}")) <= 10
    length = [p for p in problems if p.startswith("guideline 3")]
    if length:
        value, allowed = re.search(r"\(([+-]\d+\.\d) %\); allowed within (\d+)%", length[0]).groups()
        assert abs(float(value)) > float(allowed)
    else:
        assert abs(float(f"{(sole / 0.2 - 1) * 100:.1f}")) <= 15


def test_a_pylon_at_the_allowance_is_not_refused(capsys):
    """The issue's case: the walker's roll-over shape puts esar_1's pylon 10 mm (plus 2e-16 m
    of rounding) from its zero-slope point, which is allowed; the refusal is guideline 3's alone,
    in one line, with the way past it."""
    assert Guidelines(0.010000000000000198, 0.2, 0.2).problems() == []
    code = cli.main(["fit-foot", "feet/esar_1", "--rollover", "problems/amputee_mid.toml"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1
    assert "guideline 2" not in err and "guideline 3" in err and "--no-guidelines" in err


def test_rollover_problem_is_a_walker_that_solves(tmp_path, capsys):
    walker = tmp_path / "walker.toml"
    figure = tmp_path / "shape.png"
    assert cli.main(["rollover", str(TRIAL), "--mass", str(TRIAL_MASS), "--problem", str(walker),
                     "--plot", str(figure)]) == 0
    wrote = [line for line in capsys.readouterr().out.splitlines() if line.startswith("wrote ")]
    assert [line.split(":")[0] for line in wrote] == [f"wrote {figure}", f"wrote {walker}"]
    problem = gaitopt.load(walker)
    assert problem.identical_legs and problem.legs[0].foot.kind.value == "parabola"
    gait = gaitopt.solve(problem)
    assert gait.converged, gait.reason
    assert cli.main(["solve", str(walker)]) == 0


def test_rollover_problem_on_a_two_legged_walker_needs_the_leg(tmp_path, capsys):
    walker = tmp_path / "walker.toml"
    code = cli.main(["rollover", str(TRIAL), "--mass", str(TRIAL_MASS), "--problem", str(walker),
                     "--walker", "amputee_mid"])
    assert code == 2 and "name the one whose foot is the fit" in capsys.readouterr().err and not walker.exists()
    code = cli.main(["rollover", str(TRIAL), "--mass", str(TRIAL_MASS), "--problem", str(walker),
                     "--walker", "amputee_mid", "--leg", "nosuch"])
    assert code == 2 and "--leg nosuch: not a leg of amputee_mid" in capsys.readouterr().err
    assert cli.main(["rollover", str(TRIAL), "--mass", str(TRIAL_MASS), "--problem", str(walker),
                     "--walker", "amputee_mid", "--leg", "prosthetic"]) == 0
    problem = gaitopt.load(walker)
    assert problem.legs[1].foot != problem.legs[0].foot
    assert problem.legs[0] == gaitopt.load("amputee_mid").legs[0]


def test_a_point_foot_walker_has_no_rollover_shape_to_fit(capsys):
    """The Goswami walker's roll-over points all lie at its point foot: a keel cannot be fitted
    to them (it was an internal error, "SVD did not converge", from the guideline's quadratic)."""
    walker = str(shipped.PROBLEMS / "goswami.toml")
    assert cli.main(["fit-foot", "feet/esar_1", "--rollover", walker, "--quiet"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert "spans 0 mm along the shank" in line and "no shape to fit a keel to" in line
    assert cli.main(["fit-foot", "feet/esar_1", "--rollover", "gait.json", "--quiet"]) == 2
    assert "a saved result; give a measured trial or a walker's problem file" in capsys.readouterr().err


def test_shipped_walkers_are_found_by_name_and_a_walker_is_no_keel(capsys):
    """A new user's trial: `fit-foot ... --rollover amputee_mid` took the name for a trial
    file ("--mass KG is needed"), and `fit-foot goswami` said "key 'gravity': unknown"."""
    code = cli.main(["fit-foot", "feet/esar_1", "--rollover", "amputee_mid", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "guideline 3" in err and "--mass" not in err   # the walker's gait was solved
    assert cli.main(["fit-foot", "goswami", "--rollover", "amputee_mid"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert "a walker's problem file, not a keel's foot file" in line
