"""Figures of one gait: the phase plane of its steps, panels of several, and the
basin of attraction around it (thesis Figs 3.9-3.10)."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

from gaitopt.hybrid.simulation import simulate
from gaitopt.periodic.gait import Gait
from gaitopt.plots.style import new_figure, save_figure


def phase_plane(gait: Gait, path: str | Path) -> Path:
    """Stance and swing leg angle against angular velocity over one period (thesis Fig 3.10).

    The curves are the independent simulation from the gait's first state; the
    thin dotted segments are the jumps of the angular velocities at heel strike.
    """
    run = simulate(gait.problem, gait.state0, gait.period, stance=gait.stance0, record=True)
    traj = run.trajectory
    states = np.array(traj.state)
    steps = np.array(traj.step)
    fig, ax = new_figure(figsize=(6.4, 4.8), constrained_layout=True)
    colours = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for k in range(gait.period):
        part = states[steps == k]
        leg = gait.steps[k].stance_leg
        colour = colours[k % len(colours)]
        ax.plot(part[:, 0], part[:, 2], "-", color=colour, lw=2, label=f"stance ({leg})" if gait.period > 1 else "stance leg")
        ax.plot(part[:, 1], part[:, 3], "--", color=colour, lw=1.5,
                label="swing" + (f" (step {k + 1})" if gait.period > 1 else " leg"))
        end = np.array(gait.steps[k].state_end)
        start = np.array(gait.steps[(k + 1) % gait.period].state_start)
        # heel strike: the stance leg becomes the swing leg and vice versa
        ax.plot([end[0], start[1]], [end[2], start[3]], ":", color="grey", lw=1)
        ax.plot([end[1], start[0]], [end[3], start[2]], ":", color="grey", lw=1)
    ax.set_xlabel("leg angle from the slope normal (rad)")
    ax.set_ylabel("angular velocity (rad/s)")
    stability = "stable" if gait.stable else "unstable"
    ax.set_title(f"{gait.problem.name}\nperiod {gait.period}, {stability}, "
                 f"step period {gait.step_period:.4f} s", fontsize=10)
    ax.axhline(0, color="k", lw=0.5)
    ax.legend(fontsize=8)
    return save_figure(fig, path)


def phase_plane_panels(panels, path) -> Path:
    """Thesis Fig 3.10: stance-leg limit cycles for the cases of Table 3.3, one panel per row."""
    fig, axes = new_figure(1, len(panels), figsize=(5.2 * len(panels), 4.4), constrained_layout=True,
                             squeeze=False)
    for ax, (title, gaits) in zip(axes[0], panels):
        for (label, gait), style in zip(gaits, ("-", "--", "-")):
            if not gait.converged:
                continue
            run = simulate(gait.problem, gait.state0, gait.period, stance=gait.stance0, record=True)
            states = np.array(run.trajectory.state)
            lw = 2.4 if label == gaits[-1][0] else 1.2
            ax.plot(states[:, 0], states[:, 2], style, lw=lw, label=label)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("stance leg angle (rad)")
        ax.set_ylabel("stance leg angular velocity (rad/s)")
        ax.legend(fontsize=8)
        ax.grid(True, lw=0.3)
    return save_figure(fig, path)


def basin_figure(result, path) -> Path:
    """Thesis Fig 3.9: the basin of attraction in its slice, coloured by outcome, the gait
    marked."""
    from matplotlib.colors import ListedColormap

    from gaitopt.hybrid.batch_walk import BasinOutcome

    colours = ["tab:green", "tab:blue", "0.85", "0.65", "0.45", "tab:orange"]
    fig, ax = new_figure(figsize=(6.2, 5), constrained_layout=True)
    ax.pcolormesh(result.axis_x, result.axis_y, result.outcome, cmap=ListedColormap(colours), vmin=-0.5,
                  vmax=len(BasinOutcome) - 0.5, shading="nearest")
    ax.plot(*result.gait_point, "k*", ms=12, label="the gait")
    for outcome, colour in zip(BasinOutcome, colours):
        ax.plot([], [], "s", color=colour, label=f"{outcome.name.lower().replace('_', ' ')} "
                                                 f"({np.sum(result.outcome == outcome)})")
    names = {"stance_angle": "stance angle (rad)", "swing_angle": "swing angle (rad)",
             "stance_rate": "stance angular rate (rad/s)", "swing_rate": "swing angular rate (rad/s)"}
    ax.set_xlabel(names[result.plane[0]])
    ax.set_ylabel(names[result.plane[1]])
    ax.set_title(f"{result.problem_name}: basin area {result.area:.3f}", fontsize=9)
    ax.legend(fontsize=7, loc="best")
    return save_figure(fig, path)
