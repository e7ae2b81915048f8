"""The walker walking: an animation of a gait or a simulation, written as a GIF
(Pillow) or an MP4 (ffmpeg), frame by frame at a fixed time step from the
event-resolved trajectory (`gaitopt.plots.walker.WalkGeometry`)."""

from __future__ import annotations

import contextlib
import math
import numbers
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib import animation as mpl_animation

from gaitopt.base import interrupts
from gaitopt.base.files import OutputError, atomic_path
from gaitopt.periodic.gait import Gait
from gaitopt.plots.style import LEGEND_SIZE, new_figure
from gaitopt.plots.walker import (
    HIP_PATH,
    WalkerArtists,
    WalkGeometry,
    draw_scene,
    legend_handles,
    walk_of,
)

ANIMATION_SUFFIXES = (".gif", ".mp4")
"""The formats `animate` writes, chosen by the file's suffix."""

DEFAULT_STEPS = 4
"""Steps drawn of a gait when none are asked for (rounded up to whole periods)."""

MAX_FRAMES = 1000
"""The most frames `animate` renders (50 s of walking at 20 fps)."""

MAX_GIF_MEGAPIXELS = 400.0
"""The most pixels of all a GIF's frames together: Pillow holds them in memory (4 bytes a
pixel), about 1000 frames at 80 dpi."""

FOLLOW_WIDTH = 5.0
"""A walk wider than this many leg lengths is followed by a moving window of `WINDOW_WIDTH`."""

WINDOW_WIDTH = 3.5


def check_animation_path(path) -> Path:
    """`path` if its suffix names a format that can be written here (GIF always; MP4
    when ffmpeg is installed), else an OutputError saying why."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in ANIMATION_SUFFIXES:
        raise OutputError(f"{path}: the suffix '{path.suffix}' is not an animation format gaitopt writes; "
                          "allowed: " + ", ".join(ANIMATION_SUFFIXES))
    if suffix == ".mp4" and ffmpeg_binary() is None:
        raise OutputError(f"{path}: writing MP4 needs ffmpeg, which is not installed (neither on the PATH nor "
                          "as the imageio-ffmpeg package); install gaitopt's video extra "
                          "(pip install \"gaitopt[video]\", or pip install imageio-ffmpeg), or write a .gif")
    return path


def ffmpeg_binary() -> str | None:
    """The ffmpeg that writes MP4: matplotlib's (on the PATH, or `animation.ffmpeg_path`),
    else the static binary the imageio-ffmpeg package ships (a pip install, no system
    package needed); None when there is neither."""
    if mpl_animation.writers.is_available("ffmpeg"):
        return str(mpl_animation.FFMpegWriter.bin_path())
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:     # the package is there but its binary is not (an unsupported platform)
        return None


def gait_steps(gait: Gait, steps: int | None = None) -> int:
    """The steps drawn of a gait: `steps`, or `DEFAULT_STEPS` rounded up to whole periods."""
    if steps is not None:
        return steps
    return gait.period * -(-DEFAULT_STEPS // gait.period)


FINAL_FRAME_TOL = 1e-9
"""s: a walk's final instant closer than this to the last regular frame is that frame."""


GIF_MIN_DELAY = 2
"""Hundredths of a second: the shortest frame delay a GIF plays as written (a GIF's delays
are whole hundredths, and browsers show shorter ones as 10)."""


def frame_rate(path, fps: float) -> float:
    """The frame rate an animation at `fps` is written with: a GIF's is 100 / n frames a
    second for a whole n >= `GIF_MIN_DELAY` (the nearest; 60 fps is written at 50, 30 at
    33.3), so that it plays in real time; a video's is `fps`."""
    if Path(path).suffix.lower() != ".gif":
        return float(fps)
    return 100.0 / max(GIF_MIN_DELAY, round(100.0 / fps))


def frame_times(walk: WalkGeometry, fps: float) -> np.ndarray:
    """Frame instants: every 1 / fps seconds from the walk's start, and the walk's final
    instant as the last frame (a fall, or the last heel strike, is always drawn; the last
    interval is then shorter than 1 / fps)."""
    count = math.floor(walk.duration * fps + 1e-9) + 1
    times = walk.time[0] + np.arange(count) / fps
    end = float(walk.time[-1])
    if end - times[-1] > FINAL_FRAME_TOL:
        times = np.append(times, end)
    return times


def too_large(walk: WalkGeometry, path, fps: float, dpi: float) -> str:
    """Why the animation of `walk` at `fps` and `dpi` is more than `animate` draws ("" if
    it is not): more than `MAX_FRAMES` frames, or a GIF of more than `MAX_GIF_MEGAPIXELS`."""
    fps = frame_rate(path, fps)
    frames = len(frame_times(walk, fps))
    what = f"{walk.steps} steps of {walk.duration:.1f} s at {fps:.3g} fps are {frames} frames"
    if frames > MAX_FRAMES:
        return f"{what}, more than the {MAX_FRAMES} animate draws: draw fewer steps or lower the frame rate"
    if Path(path).suffix.lower() == ".gif":
        width, height = _figure_size(walk)
        megapixels = frames * width * height * dpi**2 / 1e6
        if megapixels > MAX_GIF_MEGAPIXELS:
            return (f"{what} of {width * dpi:.0f} x {height * dpi:.0f} pixels, more than a GIF's "
                    f"{MAX_GIF_MEGAPIXELS:g} megapixels (held in memory): lower the dpi, the frame rate or the steps")
    return ""


def animate(subject, path, steps: int | None = None, fps: float = 20.0, dpi: float = 80.0,
            progress=None) -> Path:
    """Write the walker walking to `path` (.gif with Pillow; .mp4 with ffmpeg, checked
    before any work) and return the path.

    `subject` is a converged `Gait` (`steps` steps of it, default `DEFAULT_STEPS`
    rounded up to whole periods, one period simulated and repeated) or a `Simulation`
    run with `record=True` (its first `steps` steps, default all).  Frames are `fps`
    per second of walking time (a GIF's the nearest `frame_rate` it can play), so the
    animation plays in real time; each is the pose
    at its instant, the state interpolated within a step of the event-resolved
    trajectory.  `progress(done, total)` is called after each frame.  The file is
    written atomically: a failure or Ctrl-C leaves nothing behind.
    """
    path = check_animation_path(path)
    for name, value in (("fps", fps), ("dpi", dpi)):
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (value > 0 and math.isfinite(value)):
            raise ValueError(f"{name} = {value!r}: must be a finite number > 0")
    fps = frame_rate(path, fps)
    if steps is not None and (isinstance(steps, bool) or not isinstance(steps, numbers.Integral) or steps < 1):
        raise ValueError(f"steps = {steps!r}: must be a whole number >= 1")
    walk = walk_of(subject, gait_steps(subject, steps) if isinstance(subject, Gait) else steps)
    times = frame_times(walk, fps)
    refusal = too_large(walk, path, fps, dpi)
    if refusal:
        raise ValueError(refusal)
    fig, update = _figure(walk)
    gif = path.suffix.lower() == ".gif"
    writer = (mpl_animation.PillowWriter(fps=fps) if gif
              else mpl_animation.FFMpegWriter(fps=fps, extra_args=["-pix_fmt", "yuv420p"]))
    ffmpeg = {} if gif else {"animation.ffmpeg_path": ffmpeg_binary()}

    with atomic_path(path) as tmp, matplotlib.rc_context(ffmpeg):
        writer.setup(fig, tmp, dpi=dpi)
        try:
            for done, time in enumerate(times, 1):
                interrupts.check()       # Ctrl-C between frames, under the command's deferred interrupts
                update(time)
                writer.grab_frame()
                if progress is not None:
                    progress(done, len(times))
        except BaseException:
            # Close the writer (ffmpeg's process) without masking the error; the file is discarded.
            with contextlib.suppress(Exception):
                writer.finish()
            raise
        writer.finish()
    return path


def _window(walk: WalkGeometry) -> tuple[bool, float, float]:
    """(whether the window follows the walker, its width, its height), m."""
    length = max(leg.length for leg in walk.problem.legs)
    x_min, x_max, y_min, y_max = walk.extent()
    follow = x_max - x_min > FOLLOW_WIDTH * length
    width = WINDOW_WIDTH * length if follow else x_max - x_min
    # Followed, the window keeps the walker's own height over the slope (not the walk's whole drop).
    height = 1.6 * length if follow else y_max - y_min + 0.1 * length
    return follow, width, height


def _figure_size(walk: WalkGeometry) -> tuple[float, float]:
    """The animation's figure size (in)."""
    _, width, height = _window(walk)
    return 7.2, max(2.4, 6.4 * height / width + 1.0)


def _figure(walk: WalkGeometry):
    """The animation's figure and its update(time) -> artists."""
    length = max(leg.length for leg in walk.problem.legs)
    x_min, x_max, y_min, y_max = walk.extent()
    follow, width, height = _window(walk)
    fig, ax = new_figure(figsize=_figure_size(walk), constrained_layout=True)
    draw_scene(ax, walk, (x_min, x_max, y_min, y_max + 0.1 * length))
    hip_line = ax.plot([], [], ":", color="0.35", lw=1.0, zorder=2, label="_hip path", gid=HIP_PATH)[0]
    walker = WalkerArtists(ax, walk.problem)
    clock = ax.text(0.01, 0.98, "", transform=ax.transAxes, ha="left", va="top", fontsize=LEGEND_SIZE + 1)
    ax.set_title(walk.title, fontsize=9)
    handles, _ = ax.get_legend_handles_labels()
    # Below the axes, in a row: the walk keeps the figure's width.
    fig.legend(handles=handles + legend_handles(walk.problem), fontsize=LEGEND_SIZE, loc="outside lower center",
               ncol=5, frameon=False)
    ax.tick_params(labelsize=LEGEND_SIZE + 1)
    slope = walk.problem.slope

    def update(time: float) -> list:
        pose = walk.at(time)
        path = np.vstack([walk.hip_path(time), pose.hip[None]])
        hip_line.set_data(path[:, 0], path[:, 1])
        clock.set_text(f"t = {time - walk.time[0]:.2f} s, step {pose.step - walk.step[0] + 1} of {walk.steps}")
        if follow:    # a window along the slope, centred on the hip
            centre = pose.hip[0]
            ground = -math.tan(slope) * centre
            ax.set_xlim(centre - width / 2, centre + width / 2)
            ax.set_ylim(ground - 0.25 * length, ground - 0.25 * length + height)
        return walker.show(pose) + [hip_line, clock]

    update(walk.time[0])
    return fig, update
