"""Problem files: loading, overrides and every kind of bad input."""

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import pytest

import gaitopt
from gaitopt.cli import main
from gaitopt.model.feet import ArcFoot, PointFoot, RolloverFoot
from gaitopt.model.key_paths import parse_override
from gaitopt.model.keys import ProblemError
from gaitopt.model.problem import load, loads

ROOT = Path(__file__).resolve().parents[2]
PROBLEMS = sorted((ROOT / "problems").glob("*.toml"))

GOSWAMI = """
name = "test walker"
slope_deg = 3.0
hip_mass = 10.0
[leg]
mass = 5.0
length = 1.0
com_from_ankle = 0.5
[leg.foot]
kind = "point"
"""

ROLLOVER = """
slope_deg = 2.0
hip_mass = 10.0
[leg]
mass = 5.0
length = 1.0
com_from_ankle = 0.5
[leg.foot]
kind = "rollover"
hindfoot_gain = 0.8
forefoot_gain = 0.8
hindfoot_length = 0.16
forefoot_length = 0.16
"""

TWO_LEGS = """
slope_deg = 2.0
hip_mass = 50.0
first_stance = "prosthetic"
[legs.physiological]
mass = 11.6
length = 0.884
com_from_ankle = 0.55
[legs.physiological.foot]
kind = "parabola"
gain = 1.5
hindfoot_arc = 0.03
forefoot_arc = 0.14
[legs.prosthetic]
mass = 9.1
length = 0.884
com_from_ankle = 0.63
[legs.prosthetic.foot]
kind = "arc"
radius = 0.4
hindfoot_arc = 0.03
forefoot_arc = 0.14
"""


@pytest.mark.parametrize("path", PROBLEMS, ids=lambda p: p.name)
def test_shipped_problems_load(path):
    problem = load(path)
    assert problem.hip_mass > 0 and len(problem.legs) == 2


def test_a_users_own_file_named_without_toml_comes_before_a_shipped_one(tmp_path, monkeypatch):
    """Found by a new user's trial: `gaitopt check ./goswami` in a folder with its own
    goswami.toml checked the shipped file, and "my walker" (a local my walker.toml) was
    not found."""
    from gaitopt.model.shipped import PROBLEMS, resolve

    monkeypatch.chdir(tmp_path)
    own = (PROBLEMS / "goswami.toml").read_text().replace("slope_deg = 3.0", "slope_deg = 2.5")
    Path("goswami.toml").write_text(own)
    Path("my walker.toml").write_text(own)
    for name in ("./goswami", "goswami", "goswami.toml", "my walker"):
        assert resolve(name).resolve().parent == tmp_path.resolve(), name
        assert load(name).raw["slope_deg"] == 2.5
    Path("goswami.toml").unlink()
    assert resolve("goswami") == PROBLEMS / "goswami.toml"      # the shipped one by name
    assert not resolve("./goswami").exists()                     # ./ means here only
    # A second trial: a folder of the name is not the user's file; a broken link is the
    # user's, and says so; an empty name says so.
    Path("goswami").mkdir()
    assert resolve("goswami") == PROBLEMS / "goswami.toml"
    Path("rollover_gain08.toml").symlink_to(tmp_path / "nowhere.toml")
    with pytest.raises(ProblemError, match="a broken link"):
        load("rollover_gain08")
    with pytest.raises(ProblemError, match="the name is empty"):
        load("")


@pytest.mark.parametrize("path", PROBLEMS, ids=lambda p: p.name)
def test_every_shipped_problem_is_described(path, capsys):
    """Text and JSON; the simplest walker's legs have their mass at the foot (com_from_ankle
    0), so its length ratio beta is infinite: 'inf' in words, null in JSON."""
    import json

    assert main(["describe", str(path)]) == 0
    text = capsys.readouterr().out
    assert main(["describe", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["slope_deg"] == load(path).raw["slope_deg"]
    if path.stem == "simplest_walker":
        assert "length ratio beta = inf" in text and data["length_ratio"] is None


def test_identical_legs_layout():
    problem = loads(GOSWAMI)
    assert problem.identical_legs
    assert [leg.name for leg in problem.legs] == ["left", "right"]
    assert problem.slope == pytest.approx(math.radians(3.0))
    assert isinstance(problem.legs[0].foot, PointFoot)
    assert problem.gravity == 9.81  # the documented default


def test_two_legs_layout():
    problem = loads(TWO_LEGS)
    assert not problem.identical_legs
    assert [leg.name for leg in problem.legs] == ["physiological", "prosthetic"]
    assert problem.first_stance == 1
    assert isinstance(problem.legs[1].foot, ArcFoot)


def test_rollover_defaults():
    foot = loads(ROLLOVER).legs[0].foot
    assert isinstance(foot, RolloverFoot)
    assert (foot.midfoot_length, foot.midfoot_gain, foot.midfoot_vertex_offset) == (0, 0, 0)


def test_overrides_are_applied_and_validated():
    problem = loads(ROLLOVER, {"slope_deg": 4, "leg.foot.forefoot_gain": 0.9})
    assert problem.slope_deg == pytest.approx(4.0)
    assert problem.legs[1].foot.forefoot_gain == 0.9
    assert problem.with_values({"hip_mass": 12.0}).hip_mass == 12.0
    with pytest.raises(ProblemError, match="hip_mass.*must be a number > 0"):
        problem.with_values({"hip_mass": -1})
    # inf is > 0: what it is not is finite (an outside trial read "must be a number > 0")
    with pytest.raises(ProblemError, match=r"'friction_coefficient' = inf: must be a number > 0; a finite one"):
        problem.with_values({"friction_coefficient": float("inf")})


def test_parse_override():
    assert parse_override("slope_deg=4") == ("slope_deg", 4)
    assert parse_override("leg.foot.kind=arc") == ("leg.foot.kind", "arc")
    assert parse_override('leg.foot.kind="arc"') == ("leg.foot.kind", "arc")
    with pytest.raises(ProblemError, match="expected KEY=VALUE"):
        parse_override("slope_deg")


def error_of(text, overrides=None):
    with pytest.raises(ProblemError) as info:
        loads(text, overrides, source="walker.toml")
    message = str(info.value)
    assert message.startswith("walker.toml: ")
    return message


@pytest.mark.parametrize("edit, key, fragment", [
    (("hip_mass = 10.0", ""), "hip_mass", "missing key 'hip_mass'"),
    (("mass = 5.0", "mas = 5.0"), "leg.mas", "did you mean 'leg.mass'"),
    (("slope_deg = 3.0", "slope_deg = \"steep\""), "slope_deg", "must be a number >= 0 and < 45"),
    (("slope_deg = 3.0", "slope_deg = 45.0"), "slope_deg", "< 45"),
    (("slope_deg = 3.0", "slope_deg = -1.0"), "slope_deg", ">= 0"),
    (("mass = 5.0", "mass = 0.0"), "leg.mass", "> 0"),
    (("mass = 5.0", "mass = -5.0"), "leg.mass", "= -5.0"),
    (("mass = 5.0", "mass = true"), "leg.mass", "must be a number"),
    (("com_from_ankle = 0.5", "com_from_ankle = 1.5"), "leg.com_from_ankle", "[0, 0.99 length] = [0, 0.99]"),
    (("com_from_ankle = 0.5", "com_from_ankle = -0.1"), "leg.com_from_ankle", ">= 0"),
    (("length = 1.0", "length = -1.0"), "leg.length", "> 0"),
    (("kind = \"point\"", "kind = \"wheel\""), "leg.foot.kind", '"point", "rollover"'),
    # A key of another kind of foot says whose it is.
    (("kind = \"point\"", "kind = \"point\"\ngain = 1.0"), "leg.foot.gain",
     'belongs to a parabola foot, and this foot is "point" (its only key is kind)'),
    (("kind = \"point\"", "kind = \"point\"\ngainn = 1.0"), "leg.foot.gainn", "unknown key"),
    (("name = \"test walker\"", "name = \"x\"\nslop_deg = 2"), "slop_deg", "did you mean 'slope_deg'"),
])
def test_bad_keys(edit, key, fragment):
    old, new = edit
    message = error_of(GOSWAMI.replace(old, new))
    assert f"'{key}'" in message or key in message
    assert fragment in message


def test_setting_a_foot_kind_drops_the_old_kinds_keys():
    """--set leg.foot.kind=point on a roll-over foot gives a point foot (its shape's keys
    go with the old kind); a key given with the new kind must be one of its own."""
    problem = loads(ROLLOVER, {"leg.foot.kind": "point"})
    assert problem.raw["leg"]["foot"] == {"kind": "point"}
    arc = {"leg.foot.kind": "arc", "leg.foot.radius": 0.3, "leg.foot.hindfoot_arc": 0.05, "leg.foot.forefoot_arc": 0.1}
    assert loads(ROLLOVER, arc).raw["leg"]["foot"] == {"kind": "arc", "radius": 0.3, "hindfoot_arc": 0.05,
                                                       "forefoot_arc": 0.1}
    assert loads(ROLLOVER, dict(reversed(list(arc.items())))).raw["leg"]["foot"]["radius"] == 0.3
    for given in ({"leg.foot.hindfoot_gain": 1.0, "leg.foot.kind": "point"},
                  {"leg.foot.kind": "point", "leg.foot.hindfoot_gain": 1.0}):
        assert "'leg.foot.hindfoot_gain'" in error_of(ROLLOVER, given)
    assert "'leg.foot.kind' = \"wheel\"" in error_of(ROLLOVER, {"leg.foot.kind": "wheel"})


@pytest.mark.parametrize("edit, fragment", [
    (("hindfoot_gain = 0.8", "hindfoot_gain = 0.0"), "'leg.foot.hindfoot_gain' = 0.0: must be a number > 0"),
    (("forefoot_gain = 0.8", "forefoot_gain = -0.8"), "'leg.foot.forefoot_gain' = -0.8"),
    (("hindfoot_length = 0.16", "hindfoot_length = -0.16"), "'leg.foot.hindfoot_length' = -0.16"),
    (("forefoot_length = 0.16", "forefoot_length = 2.0"), "'leg.foot.forefoot_length' = 2.0: the roll-over shape's toe end rises 5 m above the ankle, past the hip"),
    (("forefoot_gain = 0.8", "forefoot_gain = 0.8\nmidfoot_gain = 1.0"), "must be 0 when"),
    (("forefoot_gain = 0.8", "forefoot_gain = 0.8\nmidfoot_length = 0.02"), "midfoot_gain' = 0.0: must be > 0"),
    (("forefoot_gain = 0.8", "forefoot_gain = 0.8\nmidfoot_length = 0.02\nmidfoot_gain = 1\n"
      "midfoot_centre = 0.05"), "so that the ankle is on the midfoot"),
    (("hindfoot_gain = 0.8", ""), "missing key 'leg.foot.hindfoot_gain'"),
])
def test_bad_rollover_shapes(edit, fragment):
    old, new = edit
    assert fragment in error_of(ROLLOVER.replace(old, new))


def test_bad_arc_and_parabola():
    message = error_of(TWO_LEGS.replace("radius = 0.4", "radius = 0.05"))
    assert "legs.prosthetic.foot.hindfoot_arc" in message or "quarter circle" in message
    assert "quarter circle" in message
    message = error_of(TWO_LEGS.replace("gain = 1.5", "gain = 0"))
    assert "'legs.physiological.foot.gain' = 0" in message


@pytest.mark.parametrize("edit, fragment", [
    (("first_stance = \"prosthetic\"", "first_stance = \"left\""), "'first_stance' = \"left\""),
    (("[legs.prosthetic]", "[legs.prosthetic]\nfoo = 1"), "unknown key 'legs.prosthetic.foo'"),
])
def test_bad_two_leg_files(edit, fragment):
    old, new = edit
    assert fragment in error_of(TWO_LEGS.replace(old, new))


def test_layout_errors():
    assert "not both" in error_of(GOSWAMI + "\n[legs.a]\nmass = 1\n")
    assert "missing key 'leg'" in error_of("slope_deg = 1\nhip_mass = 1\n")
    three = TWO_LEGS + "\n[legs.third]\nmass = 1.0\nlength = 1.0\ncom_from_ankle = 0.5\n"
    assert "has 3 leg tables: exactly two" in error_of(three)
    assert "'legs' has 1 leg table: exactly two" in error_of("slope_deg = 1\nhip_mass = 1\n[legs.a]\nmass = 1.0\n")


def test_bad_overrides():
    # A name with a newline split the one-line messages (an outside trial): on one line.
    assert "key 'name' = \"a\\nb\": must be a string; on one line, without control characters" in \
        error_of(GOSWAMI, {"name": "a\nb"})
    assert loads(GOSWAMI, {"name": "Gait é☃"}, source="walker.toml").name == "Gait é☃"   # any printable text
    assert "unknown key 'leg.foot.forefoot_gian'" in error_of(ROLLOVER, {"leg.foot.forefoot_gian": 1})
    assert "did you mean 'leg.foot.forefoot_gain'" in error_of(ROLLOVER, {"leg.foot.forefoot_gian": 1})
    assert "'leg.foot.forefoot_gain' = -1" in error_of(ROLLOVER, {"leg.foot.forefoot_gain": -1})
    assert "unknown key 'leg.mass'" in error_of(TWO_LEGS, {"leg.mass": 1.0})
    # A name of digits is read as a number (a new user's trial): the message says how to quote it.
    assert """must be a string; write it quoted, name = "5" (on the command line: --set 'name="5"')""" in \
        error_of(ROLLOVER, {"name": 5})


def test_file_errors(tmp_path):
    with pytest.raises(ProblemError, match="no such problem file"):
        load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("slope_deg = = 3\n")
    with pytest.raises(ProblemError, match="bad.toml: malformed TOML"):
        load(bad)


def test_a_dot_slash_name_is_this_folders_file_and_says_so(tmp_path, monkeypatch):
    """'./amputee_mid' in a folder without it: the hint suggested 'amputee_mid', the very
    name refused (Path drops the './'); it now says what './' means (a new user's trial)."""
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ProblemError) as info:
        load("./amputee_mid")
    assert str(info.value) == ("./amputee_mid: no such problem file in this folder ('./' names this folder's "
                               "file); the shipped problem is 'amputee_mid', written without './'")
    (tmp_path / "amputee_mid.toml").write_text((ROOT / "problems" / "goswami.toml").read_text())
    assert load("./amputee_mid").name == load("goswami").name   # the user's own file comes first
    assert load("amputee_mid").name == load("goswami").name


@pytest.mark.parametrize("argv, fragment", [
    (["simulate", "nowhere.toml"], "nowhere.toml: no such problem file"),
    (["simulate", "problems/goswami.toml", "--set", "leg.mas=3"], "did you mean 'leg.mass'"),
    (["simulate", "problems/goswami.toml", "--set", "slope_deg=50"], "'slope_deg' = 50"),
    (["simulate", "problems/goswami.toml", "--state", "1,2"], "expected four numbers"),
    (["simulate", "problems/goswami.toml", "--steps", "0"], "argument --steps: 0 must be >= 1"),
    (["check", "problems/goswami.toml", "--set", "leg.com_from_ankle=2"], "[0, 0.99 length] = [0, 0.99]"),
    # A misspelt shipped name: the close ones, and the shipped problems by name.
    (["solve", "goswam"], "goswam: no such problem file (did you mean 'goswami'? The shipped problems: "
                          "able_72kg, amputee_large"),
    (["solve", "feet/sach_1"], "did you mean 'feet/sach'"),
    # Another kind of shipped file named where a problem is expected.
    (["solve", "feet/sach"], "not a problem file: a keel file"),
    (["solve", "sweeps/tutorial"], "not a problem file: a sweep file, which `gaitopt sweep` reads"),
    (["check", "feet/materials"], "not a problem file: a materials catalogue"),
    # A table where a value is set.
    (["check", "goswami", "--set", "leg=1"], "key 'leg' is a table, not a value: set a key in it "
                                              "('leg.com_from_ankle'; its keys: com_from_ankle, foot, inertia"),
    # A continuation parameter that no key holds: the keys that set it (a new user re-solving
    # a curve point printed in mass_ratio got "unknown key").
    (["solve", "goswami", "--set", "mass_ratio=0.05"], "key 'mass_ratio': a continuation parameter, not a "
                                                       "problem key; set hip_mass instead"),
])
def test_cli_bad_input_exits_2_without_traceback(argv, fragment, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err
    assert "Traceback" not in err
    assert err.count("\n") == 1


def test_console_command_reports_bad_file(tmp_path):
    """The installed command: exit status 2 and one line on stderr."""
    bad = tmp_path / "walker.toml"
    bad.write_text(GOSWAMI.replace("mass = 5.0", "mass = -5.0"))
    command = Path(sys.executable).parent / "gaitopt"
    argv = [str(command)] if command.exists() else [sys.executable, "-m", "gaitopt"]
    done = subprocess.run(argv + ["simulate", str(bad)], capture_output=True, text=True)
    assert done.returncode == 2
    assert "leg.mass' = -5.0: must be a number > 0 (kg)" in done.stderr
    assert "Traceback" not in done.stderr


def test_version():
    assert gaitopt.__version__.count(".") == 2


def test_two_overrides_that_say_the_same_thing_two_ways_are_refused():
    """--set leg.radius_of_gyration=0.3 --set leg.inertia=0.2 used the last one given (a new
    user's trial); a file with both is refused, and so are both at once.  One alone
    replaces the other's value from the file."""
    both = {"leg.radius_of_gyration": 0.3, "leg.inertia": 0.2}
    with pytest.raises(ProblemError, match="both given") as refused:
        load("goswami", both)
    assert refused.value.key == "leg.inertia"
    with pytest.raises(ProblemError, match="both given"):
        load("goswami", {"leg.inertia": 0.2}).with_values({"leg.inertia": 0.1, "leg.radius_of_gyration": 0.3})
    assert load("goswami", {"leg.inertia": 0.2}).with_values({"leg.radius_of_gyration": 0.3}).legs[0].inertia == \
        pytest.approx(5.0 * 0.3 ** 2)


def test_differing_keys_are_the_files_own_a_default_written_out_is_no_difference():
    from gaitopt.model.key_paths import differing_keys

    a = {"name": "a", "slope_deg": 3.0, "gravity": 9.81, "leg": {"mass": 5, "foot": {"kind": "point"}}}
    b = {"name": "b", "slope_deg": 3.1, "leg": {"mass": 5.0, "foot": {"kind": "arc", "radius": 0.3}}}
    assert differing_keys(a, b) == ['leg.foot.kind = "point" against "arc"', "slope_deg = 3.0 against 3.1",
                                    "leg.foot.radius = absent against 0.3"]
    assert differing_keys(a, dict(a, gravity=1.0)) == ["gravity = 9.81 against 1.0"]
    assert differing_keys({"gravity": 1.0}, {}) == ["gravity = 1.0 against absent"]
    # A leg without a foot table has a point foot (an outside trial: a file that left it out
    # was said to differ from one that wrote kind = "point")
    assert differing_keys({"leg": {"mass": 5}}, {"leg": {"mass": 5, "foot": {"kind": "point"}}}) == []
    assert differing_keys({"leg": {"mass": 5}}, {"leg": {"mass": 5, "foot": {"kind": "arc", "radius": 0.3}}}) == \
        ['leg.foot.kind = absent against "arc"', "leg.foot.radius = absent against 0.3"]


def test_messages_quote_values_as_the_file_writes_them(tmp_path):
    """true, not Python's True; "abc", not 'abc' (an outside trial)."""
    from gaitopt.model.keys import toml_value

    assert [toml_value(v) for v in (True, False, "a\"b", [1, 2.5, "x"], {"a": 1}, 0.1, float("nan"))] == \
        ["true", "false", '"a\\"b"', '[1, 2.5, "x"]', "{a = 1}", "0.1", "nan"]
    path = tmp_path / "p.toml"
    path.write_text('slope_deg = 3.0\nhip_mass = true\n[leg]\nmass = 5.0\nlength = 1.0\ncom_from_ankle = 0.5\n')
    with pytest.raises(ProblemError, match="key 'hip_mass' = true: must be a number > 0"):
        load(path)


def test_a_problem_file_with_a_byte_order_mark_is_read(tmp_path):
    """Windows editors start a UTF-8 file with a byte-order mark, which TOML itself refuses
    (an outside trial: 'Invalid statement (at line 1, column 1)')."""
    text = 'slope_deg = 2.5\nhip_mass = 10.0\n[leg]\nmass = 5.0\nlength = 1.0\ncom_from_ankle = 0.5\n'
    plain, marked = tmp_path / "plain.toml", tmp_path / "marked.toml"
    plain.write_text(text, encoding="utf-8")
    marked.write_text(text, encoding="utf-8-sig")
    assert marked.read_bytes().startswith(b"\xef\xbb\xbf")
    assert dataclasses.replace(load(marked), name="", source="") == dataclasses.replace(load(plain), name="", source="")
