"""A person instead of lumped legs: thesis Tables 4.1 and 5.3 to their printed digits.

The expected numbers are the derived rows of Table 4.1 (physiological lower and
upper leg lengths, mass ratio, length ratio, prosthetic lower and upper leg
lengths, leg's mass ratio, leg's length ratio) and Table 5.3 (mass ratio,
length ratio and leg length of the 72 kg subject), copied from the thesis text.
"""

import json
from pathlib import Path

import pytest

from gaitopt.cli import main
from gaitopt.model.keys import ProblemError
from gaitopt.model.problem import load, loads

ROOT = Path(__file__).resolve().parents[2]

# Table 4.1: person -> printed derived values (lengths in cm as printed)
TABLE_4_1 = {
    "small": dict(lower=54.9819, upper=33.4181, mu=3.4569, beta=0.6078, p_lower=62.89, p_upper=25.51,
                  nu=0.7845, gamma=0.7634),
    "mid": dict(lower=59.1233, upper=35.4767, mu=3.5822, beta=0.6000, p_lower=68.67, p_upper=25.93,
                nu=0.7671, gamma=0.7309),
    "large": dict(lower=63.4362, upper=37.3638, mu=3.6149, beta=0.5890, p_lower=74.10, p_upper=26.70,
                  nu=0.7586, gamma=0.7146),
}


def printed(value, digits):
    return round(value, digits)


@pytest.mark.parametrize("person", list(TABLE_4_1))
def test_table_4_1_derived_values(person):
    problem = load(ROOT / "problems" / f"amputee_{person}.toml")
    row = TABLE_4_1[person]
    physiological, prosthetic = problem.legs
    assert physiological.name == "physiological" and prosthetic.name == "prosthetic"
    walker = problem.person
    assert printed(physiological.com_from_ankle * 100, 4) == row["lower"]
    assert printed((physiological.length - physiological.com_from_ankle) * 100, 4) == row["upper"]
    assert printed(walker.mass_ratio, 4) == row["mu"]
    assert printed(walker.length_ratio, 4) == row["beta"]
    assert printed(prosthetic.com_from_ankle * 100, 2) == row["p_lower"]
    assert printed((prosthetic.length - prosthetic.com_from_ankle) * 100, 2) == row["p_upper"]
    assert printed(walker.leg_mass_ratio, 4) == row["nu"]
    assert printed(walker.leg_length_ratio, 4) == row["gamma"]
    # the lumped walker itself: m_H = total - 2 (thigh + calf + foot), prosthetic = thigh + 1.4 kg
    raw = problem.raw["person"]
    leg = raw["thigh_mass"] + raw["calf_mass"] + raw["foot_mass"]
    assert problem.hip_mass == pytest.approx(raw["mass"] - 2 * leg)
    assert physiological.mass == pytest.approx(leg)
    assert prosthetic.mass == pytest.approx(raw["thigh_mass"] + 1.4)
    assert physiological.length == prosthetic.length == raw["leg_length"]


def test_table_5_3_is_interpolated_not_typed_in():
    problem = load(ROOT / "problems" / "able_72kg.toml")
    walker = problem.person
    assert "mass_ratio" not in problem.raw["person"] and problem.raw["person"]["mass"] == 72.0
    assert printed(walker.mass_ratio, 4) == 3.5168
    assert printed(walker.length_ratio, 4) == 0.6041
    assert printed(problem.legs[0].length, 4) == 0.9136
    assert problem.identical_legs
    assert problem.hip_mass + 2 * problem.legs[0].mass == pytest.approx(72.0)


PERSON = """
slope_deg = 2.0
[person]
mass = 81.5
leg_length = 0.946
thigh_mass = 9.8
thigh_com_height = 0.750
calf_mass = 3.8
calf_com_height = 0.330
foot_mass = 1.0
foot_com_height = 0.028
[legs.physiological]
[legs.prosthetic]
prosthesis_mass = 1.4
"""


@pytest.mark.parametrize("edit, fragment", [
    (("mass = 81.5", "mass = 25.0"), "the hip (upper body) mass would be zero or negative"),
    (("thigh_com_height = 0.750", "thigh_com_height = 1.2"), "person.thigh_com_height = 1.2 m lies at or above the hip"),
    (("prosthesis_mass = 1.4", "prosthesis_mass = 1.4\nprosthesis_com_height = 2.0"), "lies at or above the hip"),
    (("slope_deg = 2.0", "slope_deg = 2.0\nhip_mass = 50"), "key 'hip_mass': derived from [person]"),
    (("[legs.prosthetic]", "[legs.prosthetic]\nmass = 3"), "key 'legs.prosthetic.mass': derived from [person]"),
    (("foot_mass = 1.0\n", ""), "missing key 'person.foot_mass'"),
    (("prosthesis_mass = 1.4", "prosthesis_mass = -1.4"), "'legs.prosthetic.prosthesis_mass' = -1.4"),
    (("calf_mass = 3.8", "calf_mass = 3.8\nshoe_size = 9"), "unknown key 'person.shoe_size'"),
])
def test_bad_anthropometry(edit, fragment):
    old, new = edit
    with pytest.raises(ProblemError) as info:
        loads(PERSON.replace(old, new), source="person.toml")
    assert fragment in str(info.value) and str(info.value).startswith("person.toml: ")


@pytest.mark.parametrize("key", ["legs.physiological.prosthesis_mass", "legs.physiological.prosthesis_com_height"])
def test_a_prosthesis_key_set_on_the_other_leg_names_the_prosthetic_one(key):
    """--set of a prosthesis key on the physiological leg said "unknown key (did you mean
    legs.prosthetic...)", where the same line in the file says only one leg can be prosthetic."""
    with pytest.raises(ProblemError) as info:
        loads(PERSON, {key: 1.0}, source="person.toml")
    assert f"key '{key}': only one leg can be prosthetic, and the file's is 'prosthetic' (set " \
           f"'legs.prosthetic.{key.rsplit('.', 1)[1]}')" in str(info.value)
    in_file = "only one leg can be prosthetic" if key.endswith("mass") else "needs 'legs.physiological.prosthesis_mass'"
    with pytest.raises(ProblemError, match=in_file):
        loads(PERSON.replace("[legs.physiological]", f"[legs.physiological]\n{key.rsplit('.', 1)[1]} = 1.0"))


def test_interpolation_outside_the_table_is_refused():
    text = "slope_deg = 2.0\n[person]\ninterpolate = \"table_4_1\"\nmass = 120.0\n[leg]\n"
    with pytest.raises(ProblemError, match="outside the tabulated persons of Table 4.1"):
        loads(text)


def test_interpolated_amputee_takes_only_table_4_1s_prosthesis():
    """Table 4.1's persons are interpolated with their 1.4 kg prosthesis (its ratios nu
    and gamma): a new user's trial gave 0.5, 3 and 6 kg and got the same 9.3 kg prosthetic
    leg each time, silently.  Another mass, or the prosthesis' centre of mass or radius of
    gyration, is refused; 1.4 kg is the interpolation itself."""
    text = ("slope_deg = 2.0\nfirst_stance = \"physiological\"\n[person]\ninterpolate = \"table_4_1\"\n"
            "mass = 80.0\n[legs.physiological]\n[legs.prosthetic]\nprosthesis_mass = 1.4\n")
    tabulated = loads(text)
    assert tabulated.legs[1].mass < tabulated.legs[0].mass
    for key, value, fragment in (("prosthesis_mass", 3.0, "Table 4.1's, with its 1.4 kg prosthesis"),
                                 ("prosthesis_com_height", 0.2, "not with person.interpolate"),
                                 ("prosthesis_radius_of_gyration", 0.05, "not with person.interpolate")):
        with pytest.raises(ProblemError, match=fragment) as error:
            loads(text, {f"legs.prosthetic.{key}": value})
        assert f"'legs.prosthetic.{key}'" in str(error.value)


def test_describe_command(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["describe", "problems/amputee_mid.toml", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("hip_mass", "mass_ratio", "length_ratio", "leg_mass_ratio", "leg_length_ratio"):
        assert key in out
    for leg in ("physiological", "prosthetic"):
        assert {"mass", "com_from_ankle", "length"} <= set(out["legs"][leg])
    assert round(out["mass_ratio"], 4) == 3.5822 and round(out["leg_length_ratio"], 4) == 0.7309
    assert main(["describe", "problems/amputee_mid.toml", "--set", "person.mass=20"]) == 2
    assert "would be zero or negative" in capsys.readouterr().err
    assert main(["describe", "problems/amputee_mid.toml", "--set", "legs.prosthetic.foot.gain=1.2"]) == 0


def test_describe_says_what_each_total_mass_is(capsys):
    assert main(["describe", "amputee_mid", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    problem = load(ROOT / "problems" / "amputee_mid.toml")
    # the person's mass is the intact body; the walker carries the lighter prosthetic leg instead
    assert out["person_mass"] == 81.5
    legs = [leg.mass for leg in problem.legs]
    assert out["walker_total_mass"] == pytest.approx(problem.hip_mass + sum(legs))
    assert out["person_mass"] - out["walker_total_mass"] == pytest.approx(legs[0] - legs[1])
    assert "intact person" in out["total_mass_meaning"] and out["warnings"] == []


@pytest.mark.parametrize("edit, finding", [
    (("leg_length = 0.946", "leg_length = 1.45"), "leg length 1.45 m (human: 0.5-1.3 m)"),
    (("prosthesis_mass = 1.4", "prosthesis_mass = 6.0"), "heavier than the intact shank and foot it replaces (4.8 kg)"),
    (("mass = 81.5", "mass = 300.0"), "body mass 300 kg (human: 20-250 kg)"),
    (("thigh_mass = 9.8", "thigh_mass = 30.0"), "one leg's share of the body mass 0.427 (human: 0.1-0.25)"),
    (("leg_length = 0.946", "leg_length = 94.6"), "leg length 94.6 m (human: 0.5-1.3 m); lengths are in metres, "
                                                  "not centimetres"),
    # a new user's trial: a prosthesis' centre of mass above the thigh's went unremarked
    (("prosthesis_mass = 1.4", "prosthesis_mass = 1.4\nprosthesis_com_height = 0.8"),
     "a prosthesis whose centre of mass (0.8 m) is not below the thigh's (0.75 m)"),
])
def test_an_implausible_person_still_solves_with_one_warning_line(edit, finding, tmp_path, capsys):
    text = PERSON.replace(*edit) + '[legs.physiological.foot]\nkind = "point"\n[legs.prosthetic.foot]\nkind = "point"\n'
    path = tmp_path / "person.toml"
    path.write_text(text)
    for argv in (["check", str(path)], ["describe", str(path)], ["solve", str(path), "--max-steps", "40"]):
        code = main(argv)
        err = capsys.readouterr().err
        warnings = [line for line in err.splitlines() if line.startswith("gaitopt: warning:")]
        assert len(warnings) == 1 and finding in warnings[0] and "outside human ranges" in warnings[0], argv
        assert code in (0, 1) and "Traceback" not in err
    assert load(path).warnings() and not load(ROOT / "problems" / "amputee_mid.toml").warnings()


def test_describe_speaks_of_a_prosthetic_leg_only_for_an_amputee(capsys, tmp_path):
    """An outside trial: a person with two intact legs was told the walker carries less
    when its prosthetic leg is lighter."""
    path = tmp_path / "tall.toml"
    path.write_text('slope_deg = 2.0\n[person]\nheight = 2.05\nmass = 130.0\n[leg.foot]\nkind = "arc"\nradius = 0.3\n'
                    'hindfoot_arc = 0.03\nforefoot_arc = 0.1\n')
    assert main(["describe", str(path)]) == 0
    line = next(line for line in capsys.readouterr().out.splitlines() if "person mass" in line)
    assert "prosthetic" not in line and "hip = person.mass - 2 x leg" in line
    assert main(["describe", "amputee_mid"]) == 0
    assert "the walker carries less when its prosthetic leg is lighter" in capsys.readouterr().out
