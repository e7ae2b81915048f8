"""What a eighth new user's trial found at the boundary (a fresh clone, their own inputs):
each message or verdict as it now reads, with the reason it changed."""

import json

import pytest

import gaitopt
from gaitopt.cli import main
from gaitopt.hybrid.ground_contact import swing_foot_height
from gaitopt.model.shipped import TRIAL, TRIAL_MASS

GOSWAMI = gaitopt.load("goswami")


def one_line(err: str) -> str:
    (line,) = err.splitlines()
    return line


def test_a_start_with_the_swing_foot_below_the_slope_is_refused(tmp_path, capsys):
    """`simulate --state -0.27,0.1,1.09,0.3` starts the trailing foot 31 mm below the slope
    (exit 0, "1 step, fell"), and `animate --simulate` drew a leg through the ground."""
    state = "-0.27,0.1,1.09,0.3"
    assert swing_foot_height(GOSWAMI, [-0.27, 0.1, 1.09, 0.3]) == pytest.approx(-0.0312, abs=1e-4)
    for argv in (["simulate", "goswami", "--state", state],
                 ["animate", "goswami", "--simulate", "--state", state, "--out", str(tmp_path / "a.gif")],
                 ["simulate", "goswami", "--set", "model=pivots", "--state", state]):
        assert main(argv) == 2
        assert "the swing foot starts 31.2 mm below the slope" in one_line(capsys.readouterr().err)
    assert not (tmp_path / "a.gif").exists()


def test_a_gaits_own_post_impact_state_has_its_trailing_foot_on_the_slope(goswami_gait, rollover_gait):
    for gait in (goswami_gait, rollover_gait):
        assert swing_foot_height(gait.problem, gait.state0, gait.stance0) == pytest.approx(0.0, abs=1e-12)


def test_a_saved_gait_whose_walk_verdict_was_edited_is_refused(tmp_path, goswami_gait):
    data = goswami_gait.to_dict()
    for walked, attractor_kind, why in (("maybe", "periodic", "walked: expected true, false or null"),
                                        (True, "falls", "walked: true, but the saved attractor")):
        edited = json.loads(json.dumps(data))
        edited["walked"], edited["attractor"]["kind"] = walked, attractor_kind
        path = tmp_path / "edited.json"
        path.write_text(json.dumps(edited))
        with pytest.raises(gaitopt.SavedResultError, match=why):
            gaitopt.load_result(path)


def test_animate_says_a_gait_is_no_walk_of_the_model(tmp_path, capsys):
    """With friction_coefficient = 0.1 the Goswami gait's feet slip (`solve` exits 1 saying
    so); `animate` drew it as "the walker walks it" and said nothing of the slip."""
    assert main(["animate", "goswami", "--set", "friction_coefficient=0.1", "--steps", "1", "--fps", "5",
                 "--out", str(tmp_path / "slip.gif")]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert "the walker walks it; it is no walk of the model: the feet need a friction coefficient of 0.2742" in first


def test_a_curve_search_near_the_end_of_a_keys_range_stays_within_it(capsys):
    """From slope_deg = 30 the special point's search reached +-50 %, to 45 deg, and blamed
    the start: "stop = 45: key 'slope_deg' = 45.0: must be ... < 45" (exit 2)."""
    assert main(["continue2", "goswami", "--kind", "period-doubling", "--params", "slope_deg,mass_ratio",
                 "--start", "slope_deg=30", "--to", "mass_ratio=1.5", "--period", "1"]) == 1
    line = one_line(capsys.readouterr().err)
    assert "followed in slope_deg from 15 to 45 (the end of its range): it reaches 30 (lift-off) both ways" in line


@pytest.mark.parametrize("problem, start", [("goswami", "3"), ("rollover_gain08", "2")])
def test_a_continuation_to_level_ground_names_the_heel_strike_gap(capsys, problem, start):
    """Towards slope 0 the walker's steps shrink below the 2 cm the simulator needs between
    the feet for a heel strike; the branch's failure said only "no heel strike".  (The gap is
    the swing foot's distance ahead of the stance contact: for roll-over feet the step
    length, which adds the rolled arc, stays above it; a second trial found no hint there.)"""
    assert main(["continue", problem, "--param", "slope_deg", "--from", start, "--to", "0", "--no-switch",
                 "--judge", "0"]) == 1
    line = one_line(capsys.readouterr().err)
    assert "no heel strike within 1.5 times the solved step period" in line
    assert "below the minimum heel-strike gap of 0.02 m (min_heel_strike_gap" in line


def test_a_force_plate_above_the_ankle_is_refused(tmp_path, capsys):
    """`--plate-height 2` (centimetres meant) gave a roll-over shape 1.9 m deep, a gain of
    12.8 and a walker file that falls at its first step, with exit 0."""
    walker = tmp_path / "walker.toml"
    assert main(["rollover", str(TRIAL), "--mass", str(TRIAL_MASS), "--plate-height", "2",
                 "--problem", str(walker)]) == 2
    assert "plate_height 2 m is not below the ankle marker" in one_line(capsys.readouterr().err)
    assert not walker.exists()
    # Below the ankle but above the heel marker (6.4 cm; a second trial's find).
    assert main(["rollover", str(TRIAL), "--mass", str(TRIAL_MASS), "--plate-height", "0.09"]) == 2
    assert "plate_height 0.09 m is not below the heel marker" in one_line(capsys.readouterr().err)
    assert main(["rollover", str(TRIAL), "--mass", str(TRIAL_MASS), "--plate-height", "0.02"]) == 0


def test_a_walk_of_one_step_tells_no_gait_in_words(capsys):
    assert main(["solve", "goswami", "--max-steps", "1"]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert "a walk of 1 step tells no gait (a gait of one step needs two steps to show it repeats)" in last


# A second trial of these fixes (helper, own clone):

def test_a_walk_verdict_that_contradicts_the_gait_or_its_attractor_is_refused(tmp_path, goswami_gait):
    """`walked: true` on an unstable gait (animate printed "UNSTABLE ...: the walker walks
    it"), `walked: null` beside a judged attractor, and an attractor of period 2 for a
    walked period-1 gait all loaded."""
    unstable = gaitopt.solve(GOSWAMI.with_values({"slope_deg": 8.0}))
    assert not unstable.stable
    edits = [(unstable, {"walked": True, "attractor": goswami_gait.to_dict()["attractor"]}, "the gait is unstable"),
             (goswami_gait, {"walked": None}, "walked: null, not judged, but its attractor was judged"),
             (goswami_gait, {"attractor": {**goswami_gait.to_dict()["attractor"], "period": 2}},
              "no multiple of the attractor's, 2")]
    for gait, edit, why in edits:
        path = tmp_path / "edited.json"
        path.write_text(json.dumps({**json.loads(gait.to_json()), **edit}))
        with pytest.raises(gaitopt.SavedResultError, match=why):
            gaitopt.load_result(path)


def test_a_curve_search_stays_within_a_keys_range_at_either_end(capsys):
    """From leg.com_from_ankle = 0.9 Newton on the augmented system reached 0.998 (beyond
    0.99) and from 0.02 reached -0.28: both exit 2 blaming values nobody typed."""
    for start, words in (("0.9", "from 0.4 to 0.99 (the end of its range)"),
                         ("0.02", "from 0 (the end of its range) to 0.52")):
        assert main(["continue2", "goswami", "--kind", "period-doubling", "--params", "leg.com_from_ankle,slope_deg",
                     "--start", f"leg.com_from_ankle={start},slope_deg={4 if start == '0.9' else 4.5}",
                     "--to", "slope_deg=5"]) == 1
        assert words in one_line(capsys.readouterr().err)
