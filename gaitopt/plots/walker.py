"""The walker as a picture: its geometry at each instant of an event-resolved walk, in
the world frame, and the still "snapshot" of a step (heel strike, mid-stance, toe-off).

World frame: x horizontal in the walking direction, y vertically up, metres; the
origin is the ground origin of the walk's first step (docs/theory/walker.md).  The
model's slope frame (X down the slope, Y along its normal) is the world frame turned
by the slope angle phi: world = R slope, R = [[cos phi, sin phi], [-sin phi, cos phi]].

Steps chain: each step's slope frame has its origin where that step's stance
roll-over shape has (or would have) its ankle point, so a step's origin lies, along
the slope, at the previous step's swing-foot touchdown point less the new stance
contact's arc coordinate.  Every position is the model's own (`StepFunctions.points`,
`contact`, `guard`); each foot is its roll-over shape (`FootGeometry.profile_values`)
drawn in its leg's shank frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

from gaitopt.hybrid.simulation import simulate
from gaitopt.hybrid.steps import Simulation
from gaitopt.model.keys import ContactModel
from gaitopt.model.problem import Problem
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.gait import Gait
from gaitopt.plots.style import (
    LEGEND_SIZE,
    figure_and_axes,
    finish,
    leg_colour,
    proxy,
    saved,
)
from gaitopt.powered.optimize import recorded_period
from gaitopt.powered.result import PoweredGait

FOOT_POINTS = 61
"""Points along each drawn roll-over shape."""

DISC_RADIUS = 0.05
"""Radius of the heaviest mass' disc, in leg lengths (the others: area in proportion to mass)."""


@dataclass(frozen=True)
class Pose:
    """The walker at one instant, in the world frame (m).  Per-leg arrays are indexed
    as `problem.legs` (row 0 the first leg)."""

    time: float
    """Time since the walk's start (s)."""
    step: int
    """The step (0 first)."""
    stance: int
    """Index of the stance leg."""
    hip: np.ndarray
    ankles: np.ndarray
    """(2, 2): each leg's ankle."""
    centres: np.ndarray
    """(2, 2): each leg's centre of mass."""
    feet: tuple[np.ndarray, np.ndarray]
    """Each leg's roll-over shape, (FOOT_POINTS, 2) from heel to toe (one point for a point foot)."""
    contact: np.ndarray
    """The stance foot's rolling contact point, on the slope."""
    contact_arc: float
    """The contact's distance along the slope from the walk's origin (m)."""


def slope_rotation(slope: float) -> np.ndarray:
    """R taking slope-frame vectors (X down the slope, Y along its normal) to the world frame."""
    c, s = math.cos(slope), math.sin(slope)
    return np.array([[c, s], [-s, c]])


def _numbers(value) -> np.ndarray:
    """A CasADi result as a flat array of floats."""
    return np.array(value, dtype=float).ravel()


def _leg_axes(theta: float) -> tuple[np.ndarray, np.ndarray]:
    """(e_x, e_y) of a leg at angle theta, in the slope frame (`gaitopt.model.walker`)."""
    return np.array([math.cos(theta), -math.sin(theta)]), np.array([math.sin(theta), math.cos(theta)])


class WalkGeometry:
    """An event-resolved walk as world-frame geometry: a `Pose` at every recorded sample
    (`pose`) or any instant (`at`, linear in the state between samples of one step).

    Built from a recorded simulation (`from_simulation`) or a converged gait
    (`from_gait`: one period simulated and repeated, so an unstable gait is drawn as
    the periodic motion it is).  The rolling contact model only: a `model = "pivots"`
    problem is refused (its contacts are pivot points, not the shapes' rolling points).
    """

    def __init__(self, problem: Problem, time, state, stance, phase, step, title: str = ""):
        if problem.model is ContactModel.PIVOTS:
            raise ValueError(f"{problem.name}: the walker is drawn for the rolling contact model; "
                             "this problem uses model = \"pivots\"")
        self.problem = problem
        self.title = title or problem.name
        """What is drawn, for the figure's title."""
        self.model = WalkerModel(problem)
        self.time = np.asarray(time, dtype=float)
        self.state = np.asarray(state, dtype=float).reshape(-1, 4)
        self.stance = np.asarray(stance, dtype=int)
        self.phase = np.asarray(phase, dtype=int)
        self.step = np.asarray(step, dtype=int)
        if not len(self.time):
            raise ValueError("a walk needs at least one recorded state")
        self.rotation = slope_rotation(problem.slope)
        self._shapes = tuple(self._shape(leg) for leg in range(2))
        self.offsets = self._chain()
        self._poses = [self._pose(self.time[i], self.state[i], int(self.stance[i]), int(self.phase[i]),
                                  int(self.step[i])) for i in range(len(self.time))]

    @classmethod
    def from_simulation(cls, simulation: Simulation, steps: int | None = None) -> WalkGeometry:
        """The walk of a simulation run with `record=True` (its first `steps` steps)."""
        traj = simulation.trajectory
        if traj is None:
            raise ValueError("the simulation has no trajectory: run simulate(..., record=True)")
        keep = [i for i, k in enumerate(traj.step) if steps is None or k < steps]
        return cls(simulation.problem, [traj.time[i] for i in keep], [traj.state[i] for i in keep],
                   [traj.stance[i] for i in keep], [traj.phase[i] for i in keep], [traj.step[i] for i in keep],
                   title=f"{simulation.problem.name}: simulated, {simulation.ending()}")

    @classmethod
    def from_gait(cls, gait: Gait, steps: int | None = None) -> WalkGeometry:
        """`steps` steps (default: one period) of a converged gait."""
        if not gait.converged:
            raise ValueError(f"{gait.problem.name}: no gait to draw ({gait.reason})")
        run = simulate(gait.problem, gait.state0, gait.period, stance=gait.stance0, record=True)
        if len(run.steps) < gait.period:
            raise ValueError(f"{gait.problem.name}: the gait's simulation ended early: {run.ending()}")
        traj = run.trajectory
        samples = {"time": traj.time, "state": traj.state, "stance": traj.stance, "phase": traj.phase,
                   "step": traj.step}
        return cls(gait.problem, *repeated(samples, gait.period, gait.stride_period, steps),
                   title=f"{gait.problem.name}: period-{gait.period} gait, {'stable' if gait.stable else 'unstable'}")

    @classmethod
    def from_powered(cls, gait: PoweredGait, steps: int | None = None) -> WalkGeometry:
        """`steps` steps (default: one period) of an optimised powered gait, from the
        independent simulation of its controls."""
        if not gait.converged:
            raise ValueError(f"{gait.problem.name}: no powered gait to draw ({gait.reason})")
        samples = recorded_period(gait)
        stride = float(sum(step.step_period for step in gait.steps))
        actuators = ", ".join(a.value for a in gait.actuators)
        return cls(gait.problem, *repeated(samples, gait.period, stride, steps),
                   title=f"{gait.problem.name}: powered ({actuators}), {gait.speed:.3g} m/s")

    # -- geometry ------------------------------------------------------------

    def _shape(self, leg: int) -> np.ndarray:
        """Leg `leg`'s roll-over shape in its shank frame: (x, f(x)) from heel to toe."""
        foot = self.problem.legs[leg].foot
        geometry = foot.geometry()
        ends = geometry.end_values(foot.values())
        if ends["toe"] <= ends["heel"]:          # a point foot: the ankle alone
            return np.zeros((1, 2))
        x = np.linspace(ends["heel"], ends["toe"], FOOT_POINTS)
        return np.column_stack([x, geometry.profile_values(foot.values(), x)])

    def _segment(self, stance: int, phase: int) -> np.ndarray:
        return self.model.phases(stance).segments[phase]

    def _chain(self) -> dict[int, float]:
        """Each step's origin along the slope (m from the first step's origin): where the
        previous swing foot touched down, less the new stance contact's arc coordinate."""
        offsets = {int(self.step[0]): 0.0}
        for i in np.flatnonzero(np.diff(self.step) != 0):
            before, after = int(self.step[i]), int(self.step[i + 1])
            s_old, s_new = int(self.stance[i]), int(self.stance[i + 1])
            f_old, f_new = self.model.functions(s_old), self.model.functions(s_new)
            touchdown = _numbers(f_old.guard(self.state[i], self.model.body(s_old),
                                             self._segment(s_old, int(self.phase[i])),
                                             self.model.foot(1 - s_old)))[2]
            arc = _numbers(f_new.contact(self.state[i + 1], self.model.body(s_new),
                                         self._segment(s_new, int(self.phase[i + 1]))))[0]
            offsets[after] = offsets[before] + touchdown - arc
        return offsets

    def _pose(self, time: float, x, stance: int, phase: int, step: int) -> Pose:
        functions, body, seg = self.model.functions(stance), self.model.body(stance), self._segment(stance, phase)
        points = np.array(functions.points(x, body, seg), dtype=float)     # ankle_st hip com_st com_sw ankle_sw
        arc = _numbers(functions.contact(x, body, seg))[0]
        shift = np.array([self.offsets[step], 0.0])
        swing = 1 - stance
        ankles, centres, angles = np.zeros((2, 2)), np.zeros((2, 2)), np.zeros(2)
        ankles[stance], ankles[swing] = points[:, 0], points[:, 4]
        centres[stance], centres[swing] = points[:, 2], points[:, 3]
        angles[stance], angles[swing] = x[0], x[1]
        feet = []
        for leg in range(2):
            ex, ey = _leg_axes(angles[leg])
            shape = self._shapes[leg]
            feet.append(self._world(ankles[leg] + np.outer(shape[:, 0], ex) + np.outer(shape[:, 1], ey) + shift))
        return Pose(time=float(time), step=step, stance=stance, hip=self._world(points[:, 1] + shift),
                    ankles=self._world(ankles + shift), centres=self._world(centres + shift), feet=tuple(feet),
                    contact=self._world(np.array([arc, 0.0]) + shift), contact_arc=arc + shift[0])

    def _world(self, p) -> np.ndarray:
        """Slope-frame points (rows) in the world frame."""
        return np.asarray(p, dtype=float) @ self.rotation.T

    # -- queries -------------------------------------------------------------

    @property
    def duration(self) -> float:
        """Time from the first to the last recorded state (s)."""
        return float(self.time[-1] - self.time[0])

    @property
    def steps(self) -> int:
        """Steps drawn (the last possibly unfinished, for a walk that fell)."""
        return int(self.step[-1] - self.step[0] + 1)

    def pose(self, i: int) -> Pose:
        """The pose at recorded sample `i` (the model's exact state)."""
        return self._poses[i]

    def __len__(self) -> int:
        return len(self._poses)

    def at(self, time: float) -> Pose:
        """The pose at `time` (s from the start): the state interpolated linearly between the
        recorded samples of one step around it (never across a heel strike, which is a jump),
        on the phase that its stance angle is in."""
        i = int(np.searchsorted(self.time, time, side="right")) - 1
        if i < 0:
            return self._poses[0]
        if i >= len(self.time) - 1 or self.step[i + 1] != self.step[i] or self.time[i + 1] <= self.time[i]:
            return self._poses[i]
        w = (time - self.time[i]) / (self.time[i + 1] - self.time[i])
        x = (1 - w) * self.state[i] + w * self.state[i + 1]
        stance = int(self.stance[i])
        return self._pose(time, x, stance, self.model.phases(stance).index(x[0]), int(self.step[i]))

    def hip_path(self, time: float | None = None) -> np.ndarray:
        """The hip's path (rows x, y) at the recorded samples up to `time` (default: all)."""
        n = len(self.time) if time is None else int(np.searchsorted(self.time, time, side="right"))
        return np.array([pose.hip for pose in self._poses[:max(n, 1)]])

    def events(self, step: int = 0) -> dict[str, float]:
        """Times (s) of a step's heel strike (its start), mid-stance (the stance leg at the
        world vertical, hip above ankle; halfway in time if it never gets there) and toe-off
        (the instant before the next heel strike: this walker's double support is instantaneous)."""
        index = np.flatnonzero(self.step == step)
        if not len(index):
            raise ValueError(f"the walk has no step {step}")
        times, stance_angle = self.time[index], self.state[index, 0]
        upright = -self.problem.slope     # e_y(-phi) is the world's up
        if stance_angle[0] <= upright <= stance_angle[-1] and np.all(np.diff(stance_angle) > 0):
            middle = float(np.interp(upright, stance_angle, times))
        else:
            middle = float(0.5 * (times[0] + times[-1]))
        return {"heel strike": float(times[0]), "mid-stance": middle, "toe-off": float(times[-1])}

    def extent(self, margin: float = 0.15) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) holding every pose, `margin` leg lengths round it."""
        pts = np.vstack([np.vstack([p.hip[None], p.ankles, *p.feet]) for p in self._poses])
        pad = margin * max(leg.length for leg in self.problem.legs)
        return (pts[:, 0].min() - pad, pts[:, 0].max() + pad, pts[:, 1].min() - pad, pts[:, 1].max() + pad)

    def slope_points(self, x_min: float, x_max: float) -> np.ndarray:
        """The slope line between two horizontal positions (world frame)."""
        c, s = math.cos(self.problem.slope), math.sin(self.problem.slope)
        along = np.array([x_min, x_max]) / c
        return np.column_stack([along * c, -along * s])


# ---------------------------------------------------------------------------
# Drawing
# ---------------------------------------------------------------------------

def leg_label(problem: Problem, leg: int) -> str:
    """'physiological leg', 'left leg'."""
    return f"{problem.legs[leg].name} leg"


class WalkerArtists:
    """The artists of one drawn walker (legs, feet, mass discs), updated in place by `show`."""

    def __init__(self, ax, problem: Problem, alpha: float = 1.0, zorder: float = 3):
        self.problem = problem
        length = max(leg.length for leg in problem.legs)
        masses = [problem.hip_mass] + [leg.mass for leg in problem.legs]
        heaviest = max(masses) or 1.0
        self.radii = [DISC_RADIUS * length * math.sqrt(m / heaviest) for m in masses]
        self.legs, self.feet, self.discs = [], [], []
        for leg in range(2):
            colour = leg_colour(problem.legs[leg].name, leg)
            # gid: the legend entry that explains the line (the leg's proxy)
            self.legs.append(ax.plot([], [], "-", color=colour, lw=2.2, alpha=alpha, zorder=zorder,
                                     solid_capstyle="round", label="_leg", gid=leg_label(problem, leg))[0])
            self.feet.append(ax.plot([], [], "-", color=colour, lw=2.2, alpha=alpha, zorder=zorder,
                                     solid_capstyle="round", label="_foot", gid=leg_label(problem, leg))[0])
        for k, colour in enumerate(["0.15"] + [leg_colour(problem.legs[j].name, j) for j in range(2)]):
            disc = Circle((0, 0), self.radii[k], facecolor=colour, edgecolor="k", lw=0.6, alpha=alpha,
                          zorder=zorder + 1, visible=self.radii[k] > 0)
            ax.add_patch(disc)
            self.discs.append(disc)

    def show(self, pose: Pose) -> list:
        """Move the artists to `pose`; the artists changed (for blitting)."""
        order = (1 - pose.stance, pose.stance)      # the stance leg over the swing leg
        for rank, leg in enumerate(order):
            self.legs[leg].set_data([pose.hip[0], pose.ankles[leg, 0]], [pose.hip[1], pose.ankles[leg, 1]])
            self.feet[leg].set_data(pose.feet[leg][:, 0], pose.feet[leg][:, 1])
            self.legs[leg].set_zorder(3 + 0.1 * rank)
            self.feet[leg].set_zorder(3 + 0.1 * rank)
        self.discs[0].center = tuple(pose.hip)
        for leg in range(2):
            self.discs[1 + leg].center = tuple(pose.centres[leg])
        return self.legs + self.feet + self.discs


def draw_scene(ax, walk: WalkGeometry, window: tuple[float, float, float, float]) -> None:
    """The slope (the ground shaded below it), equal aspect, axes in metres, within `window`."""
    x_min, x_max, y_min, y_max = window
    line = walk.slope_points(x_min - 1, x_max + 1)
    ax.fill_between(line[:, 0], line[:, 1], min(y_min, line[:, 1].min()) - 10, color="0.9", zorder=1,
                    label="_ground")
    slope_deg = math.degrees(walk.problem.slope)
    ax.plot(line[:, 0], line[:, 1], "-", color="0.3", lw=1.0, zorder=2, label=f"slope ({slope_deg:.3g} deg)")
    ax.set_xlim(x_min, x_max)
    ax.set_ylim(y_min, y_max)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("horizontal distance (m)")
    ax.set_ylabel("height (m)")


HIP_PATH = "hip path"


def legend_handles(problem: Problem) -> list[Line2D]:
    """Proxies: each leg by its colour and name, the masses, the hip's path."""
    handles = [proxy(Line2D([], [], color=leg_colour(problem.legs[j].name, j), lw=2.2,
                            label=leg_label(problem, j))) for j in range(2)]
    handles.append(proxy(Line2D([], [], ls="none", marker="o", mfc="0.15", mec="k",
                                label="masses (disc area ~ mass)")))
    handles.append(proxy(Line2D([], [], ls=":", color="0.35", lw=1.0, label=HIP_PATH)))
    return handles


def repeated(samples: dict, period: int, stride: float, steps: int | None) -> tuple[list, ...]:
    """(time, state, stance, phase, step) of `steps` steps (default: one period) from the
    samples of one period (keys of those names), the period repeated every `stride` s."""
    steps = period if steps is None else steps
    out = ([], [], [], [], [])
    for repeat in range(-(-steps // period)):
        for t, x, s, ph, k in zip(samples["time"], samples["state"], samples["stance"], samples["phase"],
                                  samples["step"]):
            index = k + repeat * period
            if index < steps:
                for column, value in zip(out, (t + repeat * stride, x, s, ph, index)):
                    column.append(value)
    return out


def walk_of(subject, steps: int | None = None) -> WalkGeometry:
    """A `WalkGeometry` of a gait, a powered gait, a recorded simulation, or a walk itself."""
    if isinstance(subject, WalkGeometry):
        return subject
    if isinstance(subject, PoweredGait):
        return WalkGeometry.from_powered(subject, steps)
    if isinstance(subject, Gait):
        return WalkGeometry.from_gait(subject, steps)
    if isinstance(subject, Simulation):
        return WalkGeometry.from_simulation(subject, steps)
    raise TypeError(f"expected a Gait, a PoweredGait, a Simulation or a WalkGeometry, got {type(subject).__name__}")


POSES = ("heel strike", "mid-stance", "toe-off")
SHADES = (0.3, 0.6, 1.0)


def snapshot(gait: Gait | Simulation, path=None, *, ax=None) -> Figure:
    """The walker at heel strike, mid-stance and toe-off of the first step, in one picture
    of the world frame (earlier poses paler, each labelled with its time), with the slope,
    the roll-over shapes, the masses as discs (area in proportion to mass) and the hip's
    path.  Takes a converged gait or a simulation run with `record=True`; written to
    `path` (PNG, PDF, SVG by suffix) if given; draws into `ax` if given.  Returns the figure."""
    walk = walk_of(gait, 1)
    fig, ax = figure_and_axes(ax, figsize=(6.4, 3.6))
    times = walk.events(int(walk.step[0]))
    poses = [walk.at(times[name]) for name in POSES]
    x_min, x_max, y_min, y_max = walk.extent()
    draw_scene(ax, walk, (x_min, x_max, y_min, y_max + 0.12 * (y_max - y_min)))
    path_points = walk.hip_path()
    ax.plot(path_points[:, 0], path_points[:, 1], ":", color="0.35", lw=1.0, zorder=2, label="_hip path",
            gid=HIP_PATH)
    for name, pose, shade in zip(POSES, poses, SHADES):
        WalkerArtists(ax, walk.problem, alpha=shade, zorder=3 + shade).show(pose)
        ax.annotate(f"{name}\n{pose.time:.2f} s", pose.hip, xytext=(0, 9), textcoords="offset points",
                    ha="center", va="bottom", fontsize=LEGEND_SIZE, alpha=max(shade, 0.6))
    ax.set_title(walk.title, fontsize=9)
    finish(ax, extra=legend_handles(walk.problem), loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return saved(fig, path)
