"""Figures of one gait: the phase plane of its steps, panels of several, and the
basin of attraction around it (thesis Figs 3.9-3.10)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from gaitopt.hybrid.simulation import simulate
from gaitopt.periodic.gait import Gait, require_gait
from gaitopt.plots.style import (
    CYCLE,
    HEEL_STRIKE,
    LINE_WIDTH,
    THIN_WIDTH,
    TITLE_SIZE,
    axis_label,
    figure_and_axes,
    finish,
    leg_colour,
    panel_grid,
    proxy,
    saved,
)


def _leg_runs(gait: Gait, run) -> list[tuple[int, np.ndarray]]:
    """(step, states) of each step of a recorded simulation: the continuous parts."""
    states = np.array(run.trajectory.state)
    steps = np.array(run.trajectory.step)
    return [(k, states[steps == k]) for k in range(gait.period) if np.any(steps == k)]


def _jump(ax, before, after, labelled: set) -> None:
    """A heel strike's jump as its own thin dotted segment (the angle is kept, the rate jumps)."""
    label = None if "heel strike" in labelled else "heel strike"
    labelled.add("heel strike")
    line, = ax.plot([before[0], after[0]], [before[1], after[1]], label=label, **HEEL_STRIKE)
    line.set_gid("heel strike")


def phase_plane(gait: Gait, path: str | Path | None = None, *, ax=None) -> Figure:
    """Stance and swing leg angle against angular velocity over one period (thesis Fig 3.10).

    The curves are the independent simulation from the gait's first state, one
    continuous segment per leg and step; each heel strike's jump of the angular
    velocities is its own thin dotted segment ("heel strike" in the legend).  Period 2:
    the legs by name (physiological / prosthetic colours); period 3 or more: one colour
    per step.  Draws into `ax` if given; returns the figure, written to `path` if given.
    """
    require_gait(gait, "phase_plane(gait)")
    fig, ax = figure_and_axes(ax, figsize=(6.4, 4.8))
    run = simulate(gait.problem, gait.state0, gait.period, stance=gait.stance0, record=True)
    parts = _leg_runs(gait, run)
    names = [leg.name for leg in gait.problem.legs]
    labelled: set = set()
    for i, (k, part) in enumerate(parts):
        stance = gait.steps[k].stance_leg
        swing = next((n for n in names if n != stance), stance)
        if gait.period == 1:
            colours = ("k", "k")
            labels = ("stance leg", "swing leg")
        elif gait.period == 2:
            colours = (leg_colour(stance, names.index(stance)), leg_colour(swing, names.index(swing)))
            labels = (f"{stance} leg, stance", f"{swing} leg, swing")
        else:
            colours = (CYCLE[k % len(CYCLE)],) * 2
            labels = (f"step {k + 1}: stance ({stance})", f"step {k + 1}: swing ({swing})")
        for (angle, rate), colour, label, style in zip(((0, 2), (1, 3)), colours, labels,
                                                       ({"ls": "-", "lw": LINE_WIDTH}, {"ls": "--", "lw": THIN_WIDTH})):
            ax.plot(part[:, angle], part[:, rate], color=colour, label=label if label not in labelled else None,
                    **style)
            labelled.add(label)
        # heel strike: the stance leg becomes the swing leg and vice versa
        after = parts[(i + 1) % len(parts)][1][0]
        end = part[-1]
        _jump(ax, (end[0], end[2]), (after[1], after[3]), labelled)
        _jump(ax, (end[1], end[3]), (after[0], after[2]), labelled)
    ax.set_xlabel(axis_label("leg_angle"))
    ax.set_ylabel(axis_label("leg_rate"))
    stability = "stable" if gait.stable else "unstable"
    ax.set_title(f"{gait.problem.name}, slope {gait.problem.slope_deg:g} deg\nperiod {gait.period}, {stability}, "
                 f"step period {gait.step_period:.4f} s", fontsize=TITLE_SIZE)
    finish(ax)
    return saved(fig, path)


def phase_plane_panels(panels, path=None, *, fig=None, columns: int = 3) -> Figure:
    """Thesis Figs 3.10 and 4.8: stance-leg limit cycles, one panel per (title, [(label,
    gait)]), in a grid at most `columns` wide.  Each step's stance phase is a continuous
    segment (coloured by gait, or by leg when a panel has one gait), each heel strike's
    jump its own thin dotted segment.  Draws into `fig` if given; returns the figure."""
    fig, axes = panel_grid(len(panels), (4.6, 3.9), fig, columns)
    for ax, (title, gaits) in zip(axes, panels):
        labelled: set = set()
        several = len(gaits) > 1
        for j, (label, gait) in enumerate(gaits):
            if not gait.converged:
                continue
            run = simulate(gait.problem, gait.state0, gait.period, stance=gait.stance0, record=True)
            parts = _leg_runs(gait, run)
            names = [leg.name for leg in gait.problem.legs]
            for i, (k, part) in enumerate(parts):
                leg = gait.steps[k].stance_leg
                colour = CYCLE[j % len(CYCLE)] if several else leg_colour(leg, names.index(leg))
                ls = "-" if gait.period == 1 or not several or names.index(leg) == 0 else "-."
                text = (f"{label}, " if several else "") + (f"{leg} leg stance" if gait.period > 1 else "")
                text = text.rstrip(", ") or label
                ax.plot(part[:, 0], part[:, 2], ls=ls, lw=LINE_WIDTH, color=colour,
                        label=text if text not in labelled else None)
                labelled.add(text)
                after = parts[(i + 1) % len(parts)][1][0]
                _jump(ax, (part[-1, 0], part[-1, 2]), (after[0], after[2]), labelled)
        ax.set_title(title, fontsize=TITLE_SIZE)
        ax.set_xlabel(axis_label("stance_angle"))
        ax.set_ylabel(axis_label("stance_rate"))
        finish(ax)
    return saved(fig, path)


def basin_figure(result, path=None, *, ax=None) -> Figure:
    """Thesis Fig 3.9: the basin of attraction in its slice, coloured by outcome, the gait
    marked.  Draws into `ax` if given; returns the figure, written to `path` if given."""
    from matplotlib.colors import ListedColormap

    from gaitopt.hybrid.batch_walk import BasinOutcome

    colours = ["tab:green", "tab:blue", "0.85", "0.65", "0.45", "tab:orange", "white"]
    fig, ax = figure_and_axes(ax, figsize=(6.2, 5))
    ax.pcolormesh(result.axis_x, result.axis_y, result.outcome, cmap=ListedColormap(colours), vmin=-0.5,
                  vmax=len(BasinOutcome) - 0.5, shading="nearest")
    ax.plot(*result.gait_point, "k*", ms=12, label="the gait")
    handles = [proxy(Line2D([], [], ls="none", marker="s", color=colour, markeredgecolor="0.3",
                            label=f"{outcome.name.lower().replace('_', ' ')} ({np.sum(result.outcome == outcome)})"))
               for outcome, colour in zip(BasinOutcome, colours)
               if outcome is not BasinOutcome.NO_POSE or np.any(result.outcome == outcome)]
    ax.set_xlabel(axis_label(result.plane[0]))
    ax.set_ylabel(axis_label(result.plane[1]))
    solved = [name for name in ("stance_angle", "swing_angle") if name not in result.plane]
    pose = f"\n({axis_label(solved[0]).split(' (')[0]} solved: the trailing foot on the slope)" if len(solved) == 1 else ""
    ax.set_title(f"{result.problem_name}: basin area {result.area:.3f} of the slice{pose}", fontsize=TITLE_SIZE)
    finish(ax, extra=handles, loc="best")
    return saved(fig, path)
