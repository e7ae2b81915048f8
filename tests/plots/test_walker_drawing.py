"""The walker drawn (gaitopt.plots.walker) and animated (gaitopt.plots.animation,
`gaitopt animate`): the geometry is the model's, in the world frame, rolling without
slip and chained step to step; the GIF has its frames; the command's failures are one
line each, checked before any work."""

import math
from types import SimpleNamespace as NS

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitopt.cli import animate as animate_command
from gaitopt.cli import main
from gaitopt.hybrid.simulation import simulate
from gaitopt.model.problem import loads
from gaitopt.model.shapes import segment_contact
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.gait import Gait
from gaitopt.plots import animation
from gaitopt.plots.style import new_figure
from gaitopt.plots.walker import POSES, WalkGeometry, slope_rotation, snapshot

# Two different legs on two different rolling feet (an arc and an offset parabola), so
# that a leg's length, foot or frame taken from the other leg shows.
UNEQUAL = """
name = "unequal legs"
slope_deg = 3.0
hip_mass = 10.0
[legs.long]
mass = 5.0
length = 1.0
com_from_ankle = 0.5
[legs.long.foot]
kind = "arc"
radius = 0.3
hindfoot_arc = 0.05
forefoot_arc = 0.12
[legs.short]
mass = 4.0
length = 0.99
com_from_ankle = 0.48
[legs.short.foot]
kind = "parabola"
gain = 0.8
vertex_offset = 0.01
hindfoot_arc = 0.04
forefoot_arc = 0.1
"""

DRAW = settings(max_examples=40, derandomize=True, database=None, deadline=None)
EXACT = 1e-9      # positions from the same model evaluated twice: rounding only


@pytest.fixture(scope="module")
def unequal_walk():
    """Four simulated steps of the unequal walker (heel, arc or parabola, toe phases)."""
    run = simulate(loads(UNEQUAL), None, 4, record=True)
    assert len(run.steps) == 4, run.ending()
    return WalkGeometry.from_simulation(run)


@pytest.fixture(scope="module")
def amputee_gait(stride):
    """The mid amputee's stride (tests/plots/conftest.py)."""
    return stride


@pytest.fixture(scope="module")
def amputee_walk(amputee_gait):
    return WalkGeometry.from_gait(amputee_gait, 4)


@pytest.fixture(params=["unequal", "amputee"])
def walk(request, unequal_walk, amputee_walk):
    return {"unequal": unequal_walk, "amputee": amputee_walk}[request.param]


def slope_normal(problem) -> np.ndarray:
    """The slope's unit normal in the world frame."""
    return slope_rotation(problem.slope) @ np.array([0.0, 1.0])


def slope_tangent(problem) -> np.ndarray:
    return slope_rotation(problem.slope) @ np.array([1.0, 0.0])


def poses(walk):
    return [walk.pose(i) for i in range(len(walk))]


def distance_to_polyline(point, line) -> float:
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", point - a, ab) / np.einsum("ij,ij->i", ab, ab), 0, 1)
    return float(np.min(np.linalg.norm(a + t[:, None] * ab - point, axis=1)))


# ---------------------------------------------------------------------------
# Geometry
# ---------------------------------------------------------------------------

def test_the_world_frame_is_the_slope_frame_turned_by_the_slope(goswami):
    """Gravity, g (sin phi, -cos phi) in the slope frame, points straight down."""
    down = slope_rotation(goswami.slope) @ np.array([math.sin(goswami.slope), -math.cos(goswami.slope)])
    assert down == pytest.approx([0.0, -1.0], abs=1e-15)
    assert slope_tangent(goswami)[1] < 0          # walking downhill


def test_the_stance_contact_lies_on_the_slope_and_on_the_stance_foot(walk):
    normal = slope_normal(walk.problem)
    # chord of the drawn shape against the curve: h^2 kappa / 8 with 60 chords of a 20 cm foot
    drawn = 1e-5
    for pose in poses(walk):
        assert abs(pose.contact @ normal) < EXACT
        foot = pose.feet[pose.stance]
        assert distance_to_polyline(pose.contact, foot) < drawn
        # a convex shape touching the slope lies on or above it
        assert np.min(foot @ normal) > -EXACT


@DRAW
@given(fraction=st.floats(0, 1))
def test_interpolated_poses_keep_the_contact_on_the_slope_and_the_legs_length(unequal_walk, fraction):
    walk = unequal_walk
    pose = walk.at(walk.time[0] + fraction * walk.duration)
    assert abs(pose.contact @ slope_normal(walk.problem)) < EXACT
    for leg in range(2):
        assert np.linalg.norm(pose.hip - pose.ankles[leg]) == pytest.approx(walk.problem.legs[leg].length,
                                                                            abs=EXACT)


def test_legs_have_the_problems_lengths(walk):
    lengths = [leg.length for leg in walk.problem.legs]
    for pose in poses(walk):
        for leg in range(2):
            assert np.linalg.norm(pose.hip - pose.ankles[leg]) == pytest.approx(lengths[leg], abs=EXACT)


def test_hip_positions_are_the_models_points(walk):
    """The hip relative to the stance contact, turned back into the slope frame, is the
    model's `points` relative to the contact (S, 0); in the first step, absolutely."""
    model = WalkerModel(walk.problem)
    rotation = slope_rotation(walk.problem.slope)
    for i in range(0, len(walk), 7):
        pose, x, stance = walk.pose(i), walk.state[i], int(walk.stance[i])
        functions, body = model.functions(stance), model.body(stance)
        seg = model.phases(stance).segments[walk.phase[i]]
        hip = np.array(functions.points(x, body, seg), dtype=float)[:, 1]
        arc = float(np.array(functions.contact(x, body, seg), dtype=float).ravel()[0])
        assert rotation.T @ (pose.hip - pose.contact) == pytest.approx(hip - [arc, 0.0], abs=EXACT)
        if walk.step[i] == walk.step[0]:
            assert pose.hip == pytest.approx(rotation @ hip, abs=EXACT)


def shape_arc(foot, x0: float, x1: float) -> float:
    """Arc length of a roll-over shape between shank-frame x0 and x1, by quadrature of
    its profile (not the model's closed-form arc coordinate)."""
    x = np.linspace(x0, x1, 4001)
    y = foot.geometry().profile_values(foot.values(), x)
    return float(np.sum(np.hypot(np.diff(x), np.diff(y))))


def test_the_rolling_contact_advances_by_the_arc_it_rolls_off_the_shape(walk):
    """No slip: between two instants of one phase, the contact moves along the slope by
    the shape's arc length between the two shank-frame contact points (a pivot phase:
    not at all)."""
    model = WalkerModel(walk.problem)
    tangent = slope_tangent(walk.problem)
    checked = 0
    for step in np.unique(walk.step):
        for phase in np.unique(walk.phase[walk.step == step]):
            index = np.flatnonzero((walk.step == step) & (walk.phase == phase))
            if len(index) < 3:
                continue
            a, b = index[0], index[-1]
            stance = int(walk.stance[a])
            functions, body = model.functions(stance), model.body(stance)
            seg = model.phases(stance).segments[phase]
            cx = [float(np.array(functions.contact(walk.state[i], body, seg), dtype=float).ravel()[1])
                  for i in (a, b)]
            moved = (walk.pose(b).contact - walk.pose(a).contact) @ tangent
            rolled = shape_arc(walk.problem.legs[stance].foot, *cx)
            assert moved == pytest.approx(rolled, abs=1e-7)
            assert walk.pose(b).contact_arc - walk.pose(a).contact_arc == pytest.approx(moved, abs=EXACT)
            checked += model.phases(stance).kinds[phase].rolling
    assert checked >= 2          # rolling phases were among them


def test_consecutive_steps_chain_at_the_swing_foots_touchdown(walk):
    """Across a heel strike the pose is continuous (the hip and both ankles stay put), and
    the new stance contact is the point where the old swing foot touched the slope."""
    normal = slope_normal(walk.problem)
    model = WalkerModel(walk.problem)
    boundaries = np.flatnonzero(np.diff(walk.step) != 0)
    assert len(boundaries) == walk.steps - 1 >= 3
    for i in boundaries:
        before, after = walk.pose(i), walk.pose(i + 1)
        assert after.stance == 1 - before.stance
        assert after.hip == pytest.approx(before.hip, abs=EXACT)
        assert after.ankles == pytest.approx(before.ankles, abs=EXACT)
        # the old swing foot's contact point at its touchdown, from its ankle and shape
        leg, theta = after.stance, walk.state[i + 1][0]
        seg = model.phases(leg).segments[walk.phase[i + 1]]
        cx, cy, _ = (float(v) for v in segment_contact(seg, theta))
        ex, ey = np.array([math.cos(theta), -math.sin(theta)]), np.array([math.sin(theta), math.cos(theta)])
        touchdown = before.ankles[leg] + slope_rotation(walk.problem.slope) @ (cx * ex + cy * ey)
        assert after.contact == pytest.approx(touchdown, abs=EXACT)
        assert abs(touchdown @ normal) < EXACT
        # the swing foot as drawn touches the slope there, and lies above it elsewhere
        swing_foot = before.feet[leg]
        assert distance_to_polyline(touchdown, swing_foot) < 1e-5
        assert np.min(swing_foot @ normal) > -EXACT


def test_each_step_advances_the_contact_by_its_step_length(amputee_gait, amputee_walk):
    """From one heel strike to the next the stance contact moves by the step's length
    (`Step.step_length`: the arc rolled plus the inter-leg length); the two legs of the
    amputee's stride take different steps."""
    walk = amputee_walk
    starts = [int(np.flatnonzero(walk.step == k)[0]) for k in range(walk.steps)]
    advance = np.diff([walk.pose(i).contact_arc for i in starts])
    lengths = [amputee_gait.steps[k % amputee_gait.period].step_length for k in range(walk.steps - 1)]
    assert advance == pytest.approx(lengths, abs=1e-9)
    assert abs(lengths[0] - lengths[1]) > 0.05


def test_a_gait_is_drawn_as_its_period_repeated(amputee_gait, amputee_walk):
    """Four steps of the stride: the second stride is the first moved along the slope by
    the stride's length, a stride period later."""
    walk = amputee_walk
    first = np.flatnonzero(walk.step < 2)
    second = np.flatnonzero(walk.step >= 2)
    assert len(first) == len(second)
    stride = sum(step.step_length for step in amputee_gait.steps) * slope_tangent(walk.problem)
    for i, j in zip(first[::5], second[::5]):
        assert walk.time[j] - walk.time[i] == pytest.approx(amputee_gait.stride_period, abs=1e-12)
        assert walk.pose(j).hip - walk.pose(i).hip == pytest.approx(stride, abs=1e-9)


def test_interpolation_reproduces_the_recorded_samples(unequal_walk):
    walk = unequal_walk
    for i in range(1, len(walk) - 1, 11):
        if walk.step[i + 1] == walk.step[i] and walk.time[i + 1] > walk.time[i]:
            assert walk.at(walk.time[i]).hip == pytest.approx(walk.pose(i).hip, abs=EXACT)


def test_a_walk_of_the_pivot_model_is_refused(goswami):
    run = simulate(goswami.with_values({"model": "pivots"}), [-0.27, 0.27, 1.09, 0.38], 1, record=True)
    with pytest.raises(ValueError, match="pivots"):
        WalkGeometry.from_simulation(run)


def test_an_unconverged_gait_is_refused(goswami):
    with pytest.raises(ValueError, match="no gait"):
        WalkGeometry.from_gait(Gait(goswami, False, "no gait found", "a reason", math.nan, "newton", 0, 1))


# ---------------------------------------------------------------------------
# The snapshot
# ---------------------------------------------------------------------------

def test_snapshot_draws_three_labelled_poses_in_metres(amputee_gait, tmp_path):
    fig = snapshot(amputee_gait, path=tmp_path / "walker.png")
    assert (tmp_path / "walker.png").stat().st_size > 0
    ax = fig.axes[0]
    texts = [t.get_text() for t in ax.texts]
    assert [any(t.startswith(name) for t in texts) for name in POSES] == [True] * 3
    assert ax.get_xlabel().endswith("(m)") and ax.get_ylabel().endswith("(m)")
    assert ax.get_aspect() == 1.0
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "physiological leg" in legend and "prosthetic leg" in legend
    colours = {line.get_label(): line.get_color() for line in ax.get_legend().get_lines()}
    assert colours["physiological leg"] != colours["prosthetic leg"]
    for line in ax.get_lines():           # every drawn line is explained by the legend
        if len(line.get_xdata()):
            assert line.get_label() in legend or line.get_gid() in legend, line
    legs = ("physiological leg", "prosthetic leg")
    drawn = {line.get_gid(): line.get_color() for line in ax.get_lines() if line.get_gid() in legs}
    assert drawn == {name: colours[name] for name in legs}


def test_snapshot_draws_into_given_axes_at_its_instants(goswami_gait):
    fig, (left, right) = new_figure(1, 2)
    assert snapshot(goswami_gait, ax=right) is fig and right.lines and not left.lines
    walk = WalkGeometry.from_gait(goswami_gait)
    times = walk.events()
    # (the simulation's heel strike against the shooting solution's: within the event tolerance)
    assert times["heel strike"] == 0 and times["toe-off"] == pytest.approx(goswami_gait.step_period, abs=1e-9)
    # mid-stance: the stance leg upright in the world, hip above the ankle (point feet)
    pose = walk.at(times["mid-stance"])
    assert pose.hip[0] == pytest.approx(pose.ankles[pose.stance][0], abs=1e-6)


# ---------------------------------------------------------------------------
# The animation
# ---------------------------------------------------------------------------

def test_the_gif_has_a_frame_every_one_over_fps_seconds(goswami_gait, tmp_path):
    from PIL import Image

    fps, out = 8.0, tmp_path / "walk.gif"
    calls = []
    assert animation.animate(goswami_gait, out, steps=1, fps=fps, dpi=30,
                             progress=lambda done, total: calls.append((done, total))) == out
    # every 1 / fps from the start (a GIF's nearest rate, 100 / 12 fps), and the step's final
    # instant (its heel strike) last
    fps = animation.frame_rate(out, fps)
    assert fps == 100 / 12
    regular = math.floor(goswami_gait.step_period * fps) + 1
    expected = regular + ((regular - 1) / fps < goswami_gait.step_period - 1e-9)
    with Image.open(out) as gif:
        assert gif.n_frames == expected
    assert calls[-1] == (expected, expected)
    assert [p.name for p in tmp_path.iterdir()] == ["walk.gif"]      # no temporary file left


def test_a_gif_plays_in_real_time_at_any_frame_rate_asked(goswami_gait, tmp_path):
    """A new user's trial: a 60 fps GIF was written with 10 ms frames (a GIF's delays are
    whole hundredths of a second), 1.6 times too fast, and browsers show delays under 20 ms
    as 100 ms.  A GIF is written at the nearest 100 / n frames a second, n >= 2: its frames
    last 1 / that each, the walk's time to within the last frame's; an MP4 keeps the rate."""
    from PIL import Image

    assert [animation.frame_rate("w.gif", f) for f in (60, 50, 30, 20, 7)] == \
        pytest.approx([50, 50, 100 / 3, 20, 100 / 14])
    assert animation.frame_rate("w.mp4", 60) == 60
    out = animation.animate(goswami_gait, tmp_path / "fast.gif", steps=1, fps=60, dpi=20)
    with Image.open(out) as gif:
        delays = []
        for k in range(gif.n_frames):
            gif.seek(k)
            delays.append(gif.info["duration"])
    assert set(delays) == {20}
    # frame k is shown at k / 50 s, the last (the heel strike, at most one frame after the one
    # before it) for a frame's time after it
    assert 0 <= sum(delays) / 1000 - goswami_gait.step_period <= 0.04 + 1e-9


def test_frame_times_are_evenly_spaced_and_end_at_the_walks_end(unequal_walk):
    times = animation.frame_times(unequal_walk, 15)
    assert np.diff(times[:-1]) == pytest.approx(1 / 15)
    assert 0 < times[-1] - times[-2] <= 1 / 15 + 1e-12
    assert times[0] == unequal_walk.time[0] and times[-1] == unequal_walk.time[-1]


@pytest.mark.parametrize("end, frames", [(0.58, 13), (0.55, 12), (0.55 + 1e-12, 12)])
def test_the_last_frame_is_the_walks_final_instant(end, frames):
    """A walk that falls at 0.58 s, drawn at 20 fps: the fall (the final instant) is the
    last frame, not the frame at 0.55 s; a final instant on a frame is not drawn twice."""
    walk = NS(time=np.array([0.0, 0.3, end]), duration=end)
    times = animation.frame_times(walk, 20)
    assert len(times) == frames and times[-1] == pytest.approx(end, abs=1e-9)


def test_a_gait_is_animated_in_whole_periods_by_default(amputee_gait, goswami_gait):
    assert animation.gait_steps(amputee_gait) == 4 and animation.gait_steps(goswami_gait) == 4
    assert animation.gait_steps(amputee_gait, 3) == 3


def test_more_than_animate_draws_is_refused_before_drawing(goswami_gait, tmp_path):
    walk = WalkGeometry.from_gait(goswami_gait, 2)
    assert animation.too_large(walk, tmp_path / "w.gif", 20, 80) == ""
    frames = animation.MAX_FRAMES + 1
    assert "more than the" in animation.too_large(walk, tmp_path / "w.mp4", frames / walk.duration, 80)
    # 16 steps at 50 fps and 300 dpi: too many pixels for a GIF (held in memory), not for an MP4
    walk = WalkGeometry.from_gait(goswami_gait, 16)
    assert len(animation.frame_times(walk, 50)) < animation.MAX_FRAMES
    assert "megapixels" in animation.too_large(walk, tmp_path / "w.gif", 50, 300)
    assert animation.too_large(walk, tmp_path / "w.mp4", 50, 300) == ""
    with pytest.raises(ValueError, match="megapixels"):
        animation.animate(walk, tmp_path / "w.gif", fps=50, dpi=300)
    assert not list(tmp_path.iterdir())


def test_the_commands_constants_are_the_libraries():
    assert animate_command.ANIMATION_SUFFIXES == animation.ANIMATION_SUFFIXES
    assert animate_command.DEFAULT_STEPS == animation.DEFAULT_STEPS


# ---------------------------------------------------------------------------
# gaitopt animate
# ---------------------------------------------------------------------------

def one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err and len(lines) == 1, err
    return lines[0]


@pytest.fixture
def no_work(monkeypatch):
    """Fail the test if the command starts solving or simulating."""
    import gaitopt.cli.app  # the commands' modules bound to the real functions first, for later tests
    import gaitopt.hybrid.simulation
    import gaitopt.periodic.orbit

    def refuse(*args, **kwargs):
        raise AssertionError("the computation started before the input was checked")
    monkeypatch.setattr(gaitopt.periodic.orbit, "solve", refuse)
    monkeypatch.setattr(gaitopt.hybrid.simulation, "simulate", refuse)
    monkeypatch.setattr(gaitopt.hybrid.simulation, "default_start", refuse)


@pytest.mark.parametrize("out, fragment", [
    ("{dir}/walk.png", "suffix '.png'"),
    ("{dir}/missing/walk.gif", "there is no folder '{dir}/missing'"),
    ("{file}/walk.gif", "'{file}' is not a folder"),
    ("{dir}", "is a folder, not a file"),
])
def test_an_output_that_cannot_be_written_is_refused_before_any_work(tmp_path, capsys, no_work, out, fragment):
    (tmp_path / "plain").write_text("a file")
    where = {"dir": str(tmp_path), "file": str(tmp_path / "plain")}
    assert main(["animate", "goswami", "--out", out.format(**where)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert line.startswith("gaitopt: error: --out") and fragment.format(**where) in line


def test_mp4_without_ffmpeg_is_refused_before_any_work(tmp_path, capsys, no_work, monkeypatch):
    monkeypatch.setattr(animation, "ffmpeg_binary", lambda: None)
    assert main(["animate", "goswami", "--out", str(tmp_path / "walk.mp4")]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "needs ffmpeg" in line and 'pip install "gaitopt[video]"' in line
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("argv, fragment", [
    (["--state", "-0.27", "0.27", "1.09", "0.38"], "--state is the start of a simulation"),
    (["--simulate", "--period", "2"], "--period chooses the solved gait"),
    (["--simulate", "--state", "1", "2"], "expected four numbers"),
    (["--set", "model=pivots"], "rolling contact model"),
])
def test_options_that_do_not_go_together_are_refused(tmp_path, capsys, no_work, argv, fragment):
    assert main(["animate", "goswami", "--out", str(tmp_path / "walk.gif"), *argv]) == 2
    assert fragment in one_error_line(capsys.readouterr().err)


def test_no_gait_exits_1_with_the_solvers_status(tmp_path, capsys, monkeypatch, goswami):
    import gaitopt.periodic.orbit

    failed = Gait(goswami, False, "verification failed", "the simulation fell", math.nan, "newton", 4, 1)
    monkeypatch.setattr(gaitopt.periodic.orbit, "solve", lambda *args, **kwargs: failed)
    assert main(["animate", "goswami", "--out", str(tmp_path / "walk.gif")]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert "no period-1 gait" in line and "solver status: verification failed" in line
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("state, fall", [("0,0,0,0", "fell: the hip reached the slope"),
                                         ("-0.3,0.3,-0.3,0", "fell: the stance leg stopped and rolled backwards")])
def test_a_start_that_falls_at_once_is_drawn_falling(tmp_path, capsys, state, fall):
    """At rest, the leg normal to a 3 deg slope, the walker falls forwards; rotating backwards
    with its hip behind the foot, it falls backwards.  Both were 'ends at once, nothing to
    animate' while a stance leg not rotating forwards was called a backward fall before
    anything was integrated (a new user's trial); now the fall itself is drawn."""
    out = tmp_path / "w.gif"
    assert main(["animate", "goswami", "--simulate", "--state", state, "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"Goswami compass gait: a simulation from the given state ({fall}")
    assert out.stat().st_size > 0


def test_animate_a_simulation_says_what_it_wrote(tmp_path, capsys):
    from PIL import Image

    out = tmp_path / "walk.gif"
    argv = ["animate", "goswami", "--simulate", "--state", "-0.27,0.27,1.09,0.38", "--steps", "1", "--fps", "4",
            "--dpi", "20", "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    with Image.open(out) as gif:
        frames = gif.n_frames
    assert printed.splitlines()[0].endswith(": a simulation from the given state (walked)")
    assert "1 step drawn, " in printed and f"{frames} frames written to {out}" in printed


def test_animate_says_what_gait_it_drew_as_solve_says_it(tmp_path, capsys):
    """A forced period 2 of the compass gait is its 1-step gait walked twice over: said
    in solve's words (tests/cli/test_cli_contract.py), not "period-2 gait (stable)"."""
    out = tmp_path / "walk.gif"
    assert main(["animate", "goswami", "--period", "2", "--steps", "2", "--fps", "4", "--dpi", "20",
                 "--out", str(out)]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert "period-2 gait, stable (spectral radius" in first and ": the walker walks it" in first
    assert first.endswith("(the 1-step gait it settles into, walked twice over)")


def test_ctrl_c_while_writing_keeps_nothing(tmp_path, capsys, monkeypatch):
    def interrupt():        # Ctrl-C once the animation's temporary file exists: while writing
        if any(tmp_path.iterdir()):
            raise KeyboardInterrupt
    monkeypatch.setattr(animation.interrupts, "check", interrupt)
    argv = ["animate", "goswami", "--simulate", "--state", "-0.27,0.27,1.09,0.38", "--steps", "1", "--fps", "10",
            "--dpi", "20", "--out", str(tmp_path / "walk.gif")]
    assert main(argv) == 130
    assert "nothing was written" in one_error_line(capsys.readouterr().err)
    assert not list(tmp_path.iterdir())


@pytest.mark.skipif(animation.ffmpeg_binary() is None, reason="ffmpeg is not installed")
def test_mp4_with_ffmpeg(goswami_gait, tmp_path):
    out = animation.animate(goswami_gait, tmp_path / "walk.mp4", steps=1, fps=5, dpi=30)
    assert [p.name for p in tmp_path.iterdir()] == ["walk.mp4"]
    with out.open("rb") as video:      # an MP4 (ISO base media file): an 'ftyp' box first
        assert video.read(12)[4:8] == b"ftyp"


def test_mp4_without_system_ffmpeg_uses_imageio_ffmpeg(monkeypatch):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    monkeypatch.setattr(animation.mpl_animation.writers, "is_available", lambda name: False)
    assert animation.ffmpeg_binary() == imageio_ffmpeg.get_ffmpeg_exe()
