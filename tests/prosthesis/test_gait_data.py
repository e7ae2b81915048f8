"""Measured trials, the roll-over shape in the shank frame (eq 5.1) and its fits."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from gaitopt import cli
from gaitopt.model.problem import load
from gaitopt.periodic.orbit import solve
from gaitopt.prosthesis.gait_data import (
    ShapeEnd,
    TrialError,
    TrialSettings,
    read_trial,
    stance_phases,
    trial_rollovers,
)
from gaitopt.prosthesis.rollover_fit import (
    FitKind,
    fit_circle,
    fit_rollover,
    measure_rollover,
    rollover_profile,
)

TRIAL = Path(__file__).resolve().parents[1] / "data" / "csu-hmc-gait2d" / "rawdata.txt"
MASS = 67.2  # kg, the data set's README


def rocker_trial(path, radius=0.3, centre=(0.0, 0.2), rate=100.0):
    """A rigid shank with a circular rocker rolling without slip on the plate Y = 0.

    The rocker's centre sits at `centre` in the shank frame; the shank turns from +0.25
    to -0.45 rad (eq 5.1's theta) while the centre moves forward by R per radian, so the
    contact point, the centre of pressure, is directly under the centre.  Columns in
    the generic names; moment M_z = X_cop F_y."""
    time = np.arange(0.0, 1.2 + 0.5 / rate, 1 / rate)
    stance = (time > 0.1) & (time < 1.1)
    s = np.clip((time - 0.1) / 1.0, 0, 1)
    phi = 0.25 - 0.70 * s
    c_lab_x = 0.5 - radius * (phi - 0.25)
    rotate = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])  # (2, 2, n)
    centre_lab = np.vstack([c_lab_x, np.full_like(time, radius)])
    ankle = centre_lab - np.einsum("ijn,j->in", rotate, np.array(centre))
    knee = ankle + np.einsum("ijn,j->in", rotate, np.array([0.0, 0.4]))
    fy = np.where(stance, 800 * np.sin(np.pi * s), 0.0)
    fx = np.zeros_like(time)
    moment = c_lab_x * fy
    header = "time knee_x knee_y ankle_x ankle_y force_x force_y moment_z"
    rows = np.column_stack([time, knee[0], knee[1], ankle[0], ankle[1], fx, fy, moment])
    np.savetxt(path, rows, fmt="%.15g", header=header, comments="% ")
    return phi


def test_rolling_rocker_recovers_its_radius_and_shank_angle(tmp_path):
    """The centre of pressure of a rolled circle, in the shank frame, lies on that circle:
    radius and centre recovered to 1e-6 (the file's 15 digits limit it near 1e-13), the
    shank angle of eq 5.1 is the rotation, and the arc fit finds R and the depth."""
    path = tmp_path / "rocker.txt"
    phi = rocker_trial(path)
    settings = TrialSettings(shape_end=ShapeEnd.STANCE_END, min_load=0.05)
    trial = read_trial(path, settings)
    (shape,) = trial_rollovers(trial, 70.0, settings)
    circle = fit_circle(shape.shape_x, shape.shape_y)
    assert circle["radius"] == pytest.approx(0.3, abs=1e-6)
    assert circle["centre_x"] == pytest.approx(0.0, abs=1e-6) and circle["centre_y"] == pytest.approx(0.2, abs=1e-6)
    rows = np.searchsorted(trial.time, shape.time)
    np.testing.assert_allclose(shape.shank_angle, phi[rows], atol=1e-12)
    arc = fit_rollover(shape.shape_x, shape.shape_y, FitKind.ARC)
    assert arc.foot["radius"] == pytest.approx(0.3, abs=1e-6) and arc.depth == pytest.approx(-0.1, abs=1e-6)
    assert arc.rms < 1e-9


@pytest.mark.parametrize("kind, foot", [
    (FitKind.PARABOLA, {"kind": "parabola", "gain": 0.6, "vertex_offset": 0.012,
                        "hindfoot_arc": 0.03, "forefoot_arc": 0.2}),
    (FitKind.ROLLOVER, {"kind": "rollover", "hindfoot_gain": 0.4, "midfoot_gain": 1.2, "forefoot_gain": 0.3,
                        "hindfoot_length": 0.03, "midfoot_length": 0.06, "forefoot_length": 0.12,
                        "midfoot_vertex_offset": 0.01, "midfoot_centre": 0.01}),
])
def test_fits_reproduce_a_shape_of_their_own_kind(kind, foot):
    """Points of a known shape, 9 cm below the ankle: the fit reproduces them (RMS below
    1e-9 m) and, for the parabola, its parameters (to 1e-7: least squares at 1e-14)."""
    x = np.linspace(-0.03, 0.19, 80)  # the rollover foot's S2 = -0.02, S3 = 0.04 inside
    y = rollover_profile(kind, foot, x) - 0.09
    fit = fit_rollover(x, y, kind)
    assert fit.success and fit.rms < 1e-9 and fit.depth == pytest.approx(-0.09, abs=1e-7)
    if kind is FitKind.PARABOLA:
        assert fit.foot["gain"] == pytest.approx(0.6, rel=1e-7)
        assert fit.foot["vertex_offset"] == pytest.approx(0.012, abs=1e-8)
    assert fit.at_bound == ()


def test_a_fit_that_ends_on_a_bound_of_its_search_is_warned_of():
    """A forefoot that is straight (a line beyond the ankle's parabola) has no gain: the
    three-parabola fit stops at the search's upper bound of 200 m, and says so; the
    midfoot's ends at their least extents are the foot's own constraints, not warned of."""
    x = np.linspace(-0.04, 0.2, 90)
    y = np.where(x < 0.05, x**2 / (2 * 0.4), 0.05**2 / 0.8 + (x - 0.05) * 0.05 / 0.4) - 0.09
    fit = fit_rollover(x, y, FitKind.ROLLOVER)
    assert fit.at_bound == ("forefoot_gain = 200 m (its upper bound)",)
    assert fit.foot["forefoot_gain"] == pytest.approx(200.0, rel=1e-12)
    warned = measure_rollover(TRIAL, MASS, TrialSettings(filter_cutoff=6, shape_end=ShapeEnd.STANCE_END)).warnings()
    assert any("rollover fit ends on a bound of its search: forefoot_gain = 200 m" in w for w in warned)
    assert not any("bound" in w for w in measure_rollover(TRIAL, MASS).warnings())


def test_real_trial_stances_missing_samples_and_shape():
    """The CSU trial (README: two complete right stances, the start of a third, 11 rows
    with NaN): two stances, the incomplete third left out, the missing samples counted
    and never used.  Pinned: the effective radius 30.45 cm and the parabola fit; the
    computation is deterministic, the solvers stop at 1e-14, so 1e-6 m covers platform
    rounding with room."""
    trial = read_trial(TRIAL)
    stances = stance_phases(trial)
    assert [round(s.time_start, 2) for s in stances] == [7.22, 8.42]
    shapes = trial_rollovers(trial, MASS)
    missing_markers = ~np.isfinite(trial.ankle[:, 0]) | ~np.isfinite(trial.knee[:, 0])
    assert shapes[0].missing == int(missing_markers[stances[0].start:stances[0].stop].sum()) > 0
    for shape in shapes:
        assert np.all(np.isfinite(shape.x)) and np.all(np.isfinite(shape.y))
        assert len(shape.x) + shape.missing == shape.stance.stop - shape.stance.start
    measured = measure_rollover(TRIAL, MASS)
    assert measured.effective_radius == pytest.approx(0.304546, abs=1e-6)
    parabola = measured.fit(FitKind.PARABOLA)
    assert parabola.foot["gain"] == pytest.approx(0.510886, abs=1e-6)
    assert parabola.rms < 2e-3  # the shape is smooth to about a millimetre


def test_filter_does_not_fill_gaps():
    raw = read_trial(TRIAL)
    filtered = read_trial(TRIAL, TrialSettings(filter_cutoff=6.0))
    np.testing.assert_array_equal(np.isnan(raw.ankle), np.isnan(filtered.ankle))
    assert not np.allclose(raw.ankle[np.isfinite(raw.ankle)], filtered.ankle[np.isfinite(filtered.ankle)])
    with pytest.raises(TrialError, match="Nyquist"):
        read_trial(TRIAL, TrialSettings(filter_cutoff=80.0))


def test_measured_foot_walks_in_the_model(tmp_path):
    """The fitted foot written as a `[leg.foot]` table gives a problem that loads and walks."""
    measured = measure_rollover(TRIAL, MASS)
    text = Path("problems/able_72kg.toml").read_text()
    for kind in FitKind:
        path = tmp_path / f"measured_{kind.value}.toml"
        path.write_text(text[:text.index("[leg.foot]")] + measured.fit(kind).toml("leg.foot"))
        gait = solve(load(path))
        assert gait.converged, (kind, gait.reason)


def _bad_trial(tmp_path, name, edit):
    lines = TRIAL.read_text().splitlines()
    path = tmp_path / name
    path.write_text("\n".join(edit(lines)) + "\n")
    return path


@pytest.mark.parametrize("name, edit, fragment", [
    ("no_ankle.txt", lambda ls: [" ".join(w for i, w in enumerate(l.replace("%", "").split()) if i not in (7, 8))
                                 for l in ls], "missing columns: ankle_x"),
    ("time_back.txt", lambda ls: ls[:50] + [ls[52]] + ls[51:], "time is not increasing"),
    ("short_row.txt", lambda ls: ls[:40] + [" ".join(ls[40].split()[:-1])] + ls[41:], "line 41 has 15 values"),
    ("no_stance.txt", lambda ls: [ls[0]] + [" ".join(l.split()[:13] + ["0", "0", "0"]) for l in ls[1:]],
     "no complete stance phase"),
])
def test_bad_trials_are_refused_by_name(tmp_path, capsys, name, edit, fragment):
    path = _bad_trial(tmp_path, name, edit)
    with pytest.raises(TrialError, match=fragment) as caught:
        stance_phases(read_trial(path))
    assert str(path) in str(caught.value)
    assert cli.main(["rollover", str(path), "--mass", "67.2"]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err


def test_a_force_column_of_nan_is_refused_in_one_line(tmp_path, capsys):
    """Every horizontal force of the second plate NaN (column 14): the stances are found
    from the vertical force, but no sample gives a centre of pressure, so no roll-over
    point remains to fit (it was an internal IndexError)."""
    def nan_fx(lines):
        return [lines[0]] + ["\t".join(w if i != 13 else "NaN" for i, w in enumerate(l.split())) for l in lines[1:]]

    path = _bad_trial(tmp_path, "nan_fx.txt", nan_fx)
    assert cli.main(["rollover", str(path), "--mass", "67.2"]) == 2
    line = capsys.readouterr().err.strip()
    assert "\n" not in line and "0 roll-over points" in line and "internal error" not in line


def test_rollover_command_json_and_foot_table(tmp_path, capsys):
    table = tmp_path / "foot.toml"
    plot = tmp_path / "rollover.png"
    code = cli.main(["rollover", str(TRIAL), "--mass", str(MASS), "--json", "--foot-table", str(table),
                     "--kind", "arc", "--plot", str(plot)])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and len(out["stances"]) == 2 and {f["kind"] for f in out["fits"]} == {"arc", "parabola", "rollover"}
    assert math.isclose(out["effective_radius"], 0.304546, abs_tol=1e-6)
    assert 'kind = "arc"' in table.read_text() and plot.stat().st_size > 0
    assert cli.main(["rollover", str(TRIAL), "--mass", "-1"]) == 2


def _markers(lines, edit):
    """The trial with its marker columns (1-12) changed by edit(words) on every data line."""
    return [lines[0]] + ["\t".join(edit(line.split())) for line in lines[1:]]


@pytest.mark.parametrize("name, edit, fragment", [
    # The knee marker's columns (5, 6) copied from the ankle's (7, 8): no shank axis (it was
    # an internal error: LAPACK's messages, then "SVD did not converge").
    ("knee_at_ankle.txt", lambda w: w[:5] + w[7:9] + w[7:], "the knee and ankle markers coincide"),
    # Millimetres: a shank 444 m long (it wrote a foot table of NaN with exit 0).
    ("millimetres.txt", lambda w: [w[0]] + [f"{1000 * float(v):.6g}" for v in w[1:13]] + w[13:],
     "marker coordinates must be in metres"),
])
def test_markers_that_give_no_shank_are_refused(tmp_path, capsys, name, edit, fragment):
    """Found by a new user's trial: the roll-over shape needs a shank frame."""
    path = _bad_trial(tmp_path, name, lambda lines: _markers(lines, edit))
    with pytest.raises(TrialError, match=fragment):
        measure_rollover(path, MASS)
    table = tmp_path / "foot.toml"
    assert cli.main(["rollover", str(path), "--mass", "67.2", "--foot-table", str(table)]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert fragment in line and str(path) in line and not table.exists()
    assert cli.main(["fit-foot", "feet/esar_1", "--rollover", str(path), "--mass", "67.2", "--quiet"]) == 2
    assert fragment in capsys.readouterr().err


@pytest.mark.parametrize("table", ["", "a b", "leg.[foot]", "leg..foot", "leg", "legs.prosthetic", "legs.a.b.foot"])
def test_a_table_name_that_is_no_toml_table_is_refused(tmp_path, capsys, table):
    """`--table ""` wrote `[]` and `--table "a b"` wrote `[a b]`, neither of them TOML; an
    outside trial's `--table leg` wrote a foot's keys into [leg], which no problem file takes."""
    out = tmp_path / "foot.toml"
    assert cli.main(["rollover", str(TRIAL), "--mass", str(MASS), "--table", table, "--foot-table", str(out)]) == 2
    assert "--table" in capsys.readouterr().err and not out.exists()


def test_a_fit_that_did_not_converge_is_not_written(tmp_path, capsys, monkeypatch):
    """A foot table of a failed fit (NaN values, or none at all) would load as a point foot."""
    from dataclasses import replace

    from gaitopt.prosthesis.rollover_fit import RolloverMeasurement

    fit = RolloverMeasurement.fit
    monkeypatch.setattr(RolloverMeasurement, "fit",
                        lambda self, kind: replace(fit(self, kind), success=False, message="stopped"))
    out = tmp_path / "foot.toml"
    assert cli.main(["rollover", str(TRIAL), "--mass", str(MASS), "--kind", "arc", "--foot-table", str(out)]) == 1
    (line,) = capsys.readouterr().err.splitlines()
    assert "the arc fit" in line and "did not converge (stopped): nothing was written" in line
    assert not out.exists()


def _edited_rocker(tmp_path, name, edit, header="time knee_x knee_y ankle_x ankle_y force_x force_y moment_z"):
    """The rocker trial with its columns (time, knee, ankle, force, moment) edited."""
    rocker_trial(tmp_path / "rocker.txt")
    columns = edit(np.loadtxt(tmp_path / "rocker.txt", comments="%").T)
    path = tmp_path / name
    np.savetxt(path, np.column_stack(columns), fmt="%.15g", header=header, comments="% ")
    return path


def test_a_trial_walking_towards_minus_x_is_read_in_its_mirror_image(tmp_path, capsys):
    """A new user's trial: the rocker walked towards -X (X, F_x and M_z of every sample
    negated) gave the foot with heel and toe swapped, without a word.  Its centre of
    pressure runs backwards in the shank frame (not in the lab: the CSU trial's, on a
    treadmill, runs backwards along X with the belt); the stance is read in its mirror
    image, the shape the +X trial's to the file's digits, and a warning says so."""
    settings = TrialSettings(shape_end=ShapeEnd.STANCE_END, min_load=0.05)

    def mirror(c):
        t, kx, ky, ax, ay, fx, fy, m = c
        return [t, -kx, ky, -ax, ay, -fx, fy, -m]

    (ahead,) = trial_rollovers(read_trial(_edited_rocker(tmp_path, "ahead.txt", lambda c: list(c)), settings), 70.0,
                               settings)
    (back,) = trial_rollovers(read_trial(_edited_rocker(tmp_path, "back.txt", mirror), settings), 70.0, settings)
    assert back.mirrored and not ahead.mirrored
    np.testing.assert_allclose(back.x, ahead.x, atol=1e-12)
    np.testing.assert_allclose(back.y, ahead.y, atol=1e-12)
    np.testing.assert_allclose(back.shank_angle, ahead.shank_angle, atol=1e-12)
    assert cli.main(["rollover", str(tmp_path / "back.txt"), "--mass", "70", "--shape-end", "stance_end"]) == 0
    assert "walks towards -X (its centre of pressure runs from the toe to the heel in the shank frame): read in " \
        "its mirror image" in capsys.readouterr().err
    assert not any(shape.mirrored for shape in trial_rollovers(read_trial(TRIAL), MASS))


@pytest.mark.parametrize("name, edit", [
    ("newton_mm.txt", lambda c: [*c[:7], 1000 * c[7]]),                        # M_z in N mm
    ("plate_origin.txt", lambda c: [*c[:7], c[7] + 1.0 * c[6]]),      # M_z about a plate corner 1 m back
])
def test_a_centre_of_pressure_no_foot_has_is_refused(tmp_path, capsys, name, edit):
    """A new user's trial: the moment in N mm put the centre of pressure 300 m from the
    ankle, and the command fitted a foot to it (effective radius 90 m, exit 0); so would a
    moment about a plate origin a metre from the markers' origin.  A foot's centre of
    pressure lies within 0.35 m of its ankle marker (`MAX_COP_DISTANCE`)."""
    path = _edited_rocker(tmp_path, name, edit)
    assert cli.main(["rollover", str(path), "--mass", "70"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert "m from the ankle marker" in line and "moment_z must be in N m, the forces in N" in line


def test_a_byte_order_mark_is_no_part_of_the_first_column_name(tmp_path):
    """A spreadsheet's UTF-8 export begins with a byte-order mark: it read as part of the
    name 'time' ("missing columns: time ... the header has \\ufefftime")."""
    path = _edited_rocker(tmp_path, "plain.txt", lambda c: list(c))
    marked = tmp_path / "marked.txt"
    marked.write_bytes(b"\xef\xbb\xbf" + path.read_bytes().lstrip(b"% "))
    np.testing.assert_array_equal(read_trial(marked).cop_x, read_trial(path).cop_x)


def test_a_time_in_milliseconds_and_a_force_of_one_hump_are_warned_of(tmp_path):
    """A new user's trial: a time column in ms (stances of 680 s) and a vertical force of one
    hump (the shape silently ended at mid-stance, its second-half peak at the half's first
    sample) passed without a word.  The rocker's force is one hump, sin(pi s); the CSU
    trial has neither warning."""
    plain = measure_rollover(_edited_rocker(tmp_path, "plain.txt", lambda c: list(c)), 70.0)
    (hump,) = plain.warnings()
    assert "the roll-over shape ends at 51% of the stance" in hump and "--shape-end stance_end" in hump
    slow = measure_rollover(_edited_rocker(tmp_path, "ms.txt", lambda c: [1000 * c[0], *c[1:]]), 70.0,
                            TrialSettings(shape_end=ShapeEnd.STANCE_END))
    (time_unit,) = slow.warnings()
    assert "lasts 960 s; a walking stance lasts about 0.4-1.5 s: is the time in seconds?" in time_unit
    assert measure_rollover(TRIAL, MASS).warnings() == []


@pytest.mark.parametrize("options, fragment", [
    (["--walker", "goswami"], "--walker sets what --problem FILE writes"),
    (["--leg", "prosthetic"], "--leg sets what --problem FILE writes"),
    (["--kind", "rollover"], "--kind sets what --foot-table FILE or --problem FILE writes"),
    (["--table", "legs.prosthetic.foot"], "--table sets what --foot-table FILE writes"),
])
def test_options_for_files_not_asked_for_are_refused(capsys, options, fragment):
    """An outside trial: they changed nothing, without a word."""
    assert cli.main(["rollover", str(TRIAL), "--mass", str(MASS), *options]) == 2
    assert fragment in capsys.readouterr().err


def test_a_marker_missing_in_every_sample_is_named(tmp_path, capsys):
    """An outside trial: an ankle column of NaN was blamed on the force samples."""
    path = _bad_trial(tmp_path, "nan_ankle.txt", lambda lines: _markers(lines, lambda w: w[:7] + ["NaN", "NaN"] + w[9:]))
    assert cli.main(["rollover", str(path), "--mass", "67.2"]) == 2
    line = capsys.readouterr().err.strip()
    assert line.endswith("fewer than the 6 a fit needs: the ankle marker is missing in every sample")


def test_two_columns_of_one_quantity_are_refused(tmp_path):
    """An outside trial: knee_x beside the CSU name of the same marker, the first taken."""
    path = _bad_trial(tmp_path, "two_knees.txt", lambda lines: [lines[0] + "\tknee_x"] + [l + "\t0.5" for l in lines[1:]])
    with pytest.raises(TrialError, match="columns knee_x and RLEK.PosX are both knee_x: keep one"):
        read_trial(path)
