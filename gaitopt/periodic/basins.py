"""Basins of attraction of a gait (thesis Fig 3.9, `gaitopt basin`).

A grid of initial post-impact states in a 2-D slice around the gait: two named
coordinates of the state (`COORDINATES`) vary over `span` either side of the
gait's first post-impact state, a rate not in the plane stays on the gait (default:
stance angle against stance angular rate, as Schwab and Wisse 2001 and the thesis draw
it).  A post-impact state has the trailing (swing) foot on the slope, so the leg
angle not in the plane is solved from that (for point feet and equal legs the swing
angle is minus the stance angle): a slice in both angles would hold states no impact
leaves, and is refused.  A grid state with no such pose near it is NO_POSE, outside
the walks (`Basin.area` counts the poses only).  Every state is simulated for up to
`steps` steps and classified:

* CONVERGED: a post-impact state within `tol` (max norm) of the gait's (for a stable
  gait only: an unstable one attracts no open set, its basin has no area, and the walks
  from around it are followed to where they end);
* OTHER: not the gait, but the last post-impact states repeat with period P <= 8
  to `tol` (another attractor; its period is recorded);
* FELL_BACKWARDS / FELL_HIP / NO_HEEL_STRIKE: how the walker fell;
* UNDECIDED: none of these within `steps` steps.

The simulation is batched (`hybrid.batch_walk`): all states of a chunk advance
together, RK4 with h = `dt` (5 ms), whose local error is far below `tol`.  Large
grids are split into chunks run on Dask (the sweep's local cluster, or a
scheduler).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitopt.base import interrupts
from gaitopt.hybrid.batch_walk import BasinOutcome, simulate_batch
from gaitopt.hybrid.ground_contact import trailing_foot_on_slope
from gaitopt.periodic.gait import Gait

COORDINATES = ("stance_angle", "swing_angle", "stance_rate", "swing_rate")


MAX_GRID = 1001
"""The most points along an axis of a slice: a million walks (a 1001-point grid of the
Goswami walker takes hours on two cores; 100 000 asked for 300 GB)."""


@dataclass(frozen=True)
class BasinSettings:
    grid: int = 41
    """Points along each axis of the slice (2 to `MAX_GRID`)."""
    steps: int = 40
    """Steps simulated at most per state."""
    plane: tuple[str, str] = ("stance_angle", "stance_rate")
    span: tuple[float, float] = (0.1, 0.5)
    """Half-width of the slice along each axis (rad, rad/s)."""
    dt: float = 0.005
    """RK4 step (s)."""
    tol: float = 1e-4
    """Max-norm distance that counts as the same post-impact state."""
    max_step_time: float = 5.0
    """A step without heel strike after this long (s) is a fall."""
    chunk: int = 400
    """States per Dask task."""

    def __post_init__(self):
        for name in self.plane:
            if name not in COORDINATES:
                raise ValueError(f"BasinSettings.plane: {name!r} is not one of {', '.join(COORDINATES)}")
        if len(set(self.plane)) != 2:
            raise ValueError("BasinSettings.plane needs two different coordinates")
        if not 2 <= self.grid <= MAX_GRID or self.steps < 1 or not self.dt > 0 or not self.tol > 0:
            raise ValueError(f"BasinSettings: grid from 2 to {MAX_GRID}, steps >= 1, dt > 0 and tol > 0")


@dataclass(frozen=True)
class Basin:
    problem_name: str
    plane: tuple[str, str]
    axis_x: np.ndarray
    axis_y: np.ndarray
    outcome: np.ndarray        # (grid_y, grid_x) BasinOutcome values
    period: np.ndarray         # attractor period where OTHER, else 0
    steps_taken: np.ndarray
    gait_point: tuple[float, float]

    @property
    def area(self) -> float:
        """The fraction of the slice's post-impact states (its poses: not NO_POSE) that
        converges to the gait: a robustness descriptor."""
        posed = self.outcome != BasinOutcome.NO_POSE
        return float(np.mean(self.outcome[posed] == BasinOutcome.CONVERGED)) if posed.any() else 0.0

    def counts(self) -> dict[str, int]:
        return {o.name.lower(): int(np.sum(self.outcome == o)) for o in BasinOutcome}

    def to_dict(self) -> dict:
        """The slice as plain data (`gaitopt basin --json`): its axes (rad for an angle,
        rad/s for a rate), the gait's point, and every state's outcome and steps by row
        (one row per value of `axis_y`, one column per value of `axis_x`)."""
        return {"plane": list(self.plane), "axis_x": self.axis_x.tolist(), "axis_y": self.axis_y.tolist(),
                "gait_point": [float(v) for v in self.gait_point], "area": self.area, "counts": self.counts(),
                "outcome": [[BasinOutcome(int(v)).name.lower() for v in row] for row in self.outcome],
                "attractor_period": self.period.astype(int).tolist(),
                "steps_taken": self.steps_taken.astype(int).tolist()}


def gait_points(gait: Gait) -> list[tuple[int, np.ndarray]]:
    """The gait's post-impact states with their stance leg; with identical legs a state
    is the gait whichever leg stands."""
    names = [leg.name for leg in gait.problem.legs]
    legs = (0, 1) if gait.problem.identical_legs else None
    return [(leg, np.array(step.state_start)) for step in gait.steps
            for leg in (legs or (names.index(step.stance_leg),))]


def post_impact_states(gait: Gait, states: np.ndarray, plane: tuple[str, str]) -> tuple[np.ndarray, np.ndarray]:
    """(the states with a pose, which of `states` have one): each state's leg angle not in
    `plane` solved so that its trailing foot is on the slope (`trailing_foot_on_slope`)."""
    free = [COORDINATES.index(name) for name in ("stance_angle", "swing_angle") if name not in plane]
    if len(free) != 1:   # the angles stay the gait's: its pose
        return states, np.ones(len(states), dtype=bool)
    solved = [trailing_foot_on_slope(gait.problem, x, gait.stance0, free[0]) for x in states]
    posed = np.array([x is not None for x in solved], dtype=bool)
    return np.array([x for x in solved if x is not None]).reshape(-1, states.shape[1]), posed


def basin(gait: Gait, settings: BasinSettings = BasinSettings(), client=None, progress=None) -> Basin:
    """The basin of attraction of a converged gait in a 2-D slice (module docstring);
    chunks of the grid run on `client` (a Dask client) if given, else here.
    `progress(done, total)` is called as each chunk of the grid is done."""
    if not gait.converged:
        raise ValueError(f"no basin of an unconverged gait: {gait.reason}")
    if {"stance_angle", "swing_angle"} <= set(settings.plane):
        raise ValueError("a basin slice in both leg angles holds poses no heel strike leaves (a post-impact state "
                         "has the trailing foot on the slope): vary one angle and a rate")
    centre = np.array(gait.state0, dtype=float)
    i, j = (COORDINATES.index(name) for name in settings.plane)
    axis_x = centre[i] + np.linspace(-settings.span[0], settings.span[0], settings.grid)
    axis_y = centre[j] + np.linspace(-settings.span[1], settings.span[1], settings.grid)
    states = np.tile(centre, (settings.grid * settings.grid, 1))
    gx, gy = np.meshgrid(axis_x, axis_y)
    states[:, i], states[:, j] = gx.ravel(), gy.ravel()
    states, posed = post_impact_states(gait, states, settings.plane)
    gait_states = gait_points(gait)   # converged onto only if the gait is stable (module docstring)
    chunks = [states[k:k + settings.chunk] for k in range(0, len(states), settings.chunk)]
    if client is None:
        results = []
        for chunk in chunks:
            results.append(simulate_batch(gait.problem, chunk, gait.stance0, gait_states, settings, gait.stable))
            if progress is not None:
                progress(len(results), len(chunks))
    else:
        # An unstable gait attracts no open set: a walk that passes within `tol` of it leaves again.
        futures = [client.submit(simulate_batch, gait.problem, c, gait.stance0, gait_states, settings, gait.stable,
                                 pure=False, retries=3) for c in chunks]
        from distributed import as_completed

        finished = {}
        # The wait never reaches a check; each result is taken as its chunk finishes (a
        # Ctrl-C inside `client.gather` leaves Dask's own tasks to print tracebacks).
        with interrupts.immediate():
            for done, future in enumerate(as_completed(futures), 1):
                finished[future.key] = future.result()
                if progress is not None:
                    progress(done, len(chunks))
        results = [finished[future.key] for future in futures]
    outcome = np.full(len(posed), int(BasinOutcome.NO_POSE))
    period, steps = np.zeros(len(posed), dtype=int), np.zeros(len(posed), dtype=int)
    if results:   # a slice may hold no post-impact state at all: every point no_pose
        outcome[posed] = np.concatenate([r[0] for r in results])
        period[posed] = np.concatenate([r[1] for r in results])
        steps[posed] = np.concatenate([r[2] for r in results])
    outcome, period, steps = (a.reshape(settings.grid, settings.grid) for a in (outcome, period, steps))
    return Basin(gait.problem.name, settings.plane, axis_x, axis_y, outcome, period, steps,
                 (float(centre[i]), float(centre[j])))
