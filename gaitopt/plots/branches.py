"""Figures of continuation branches and brute-force orbit diagrams: a descriptor
against the parameter, stable solid and unstable dashed
(docs/theory/continuation.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gaitopt.plots.style import axis_label, new_figure, save_figure


def _branch_curves(branch, descriptor: str, step: int):
    """(parameter, value, stable) arrays of one branch for a per-step descriptor."""
    xs = np.array([p.parameter for p in branch.points])
    ys = np.array([getattr(p.gait.steps[step], descriptor) if p.gait.steps else np.nan for p in branch.points])
    stable = np.array([p.gait.stable for p in branch.points])
    return xs, ys, stable


def draw_branches(ax, root, descriptor: str, colour=None, label: str | None = None):
    """Stable parts solid, unstable dashed; special points marked; every step of a
    period-K branch drawn (K curves)."""
    first = True
    for branch in root.all_branches():
        if not branch.points:
            continue
        for step in range(branch.period):
            xs, ys, stable = _branch_curves(branch, descriptor, step)
            for mask, style in ((stable, "-"), (~stable, "--")):
                if not mask.any():
                    continue
                # widen each part by one point so that solid and dashed parts meet
                shown = mask | np.r_[mask[1:], False] | np.r_[False, mask[:-1]]
                line, = ax.plot(xs, np.where(shown, ys, np.nan), style, color=colour,
                                lw=1.6 if style == "-" else 1.0,
                                label=label if first and style == "-" else None)
                colour = line.get_color()
                first = False
        for special in branch.special:
            if special.point is None or special.kind.name in ("RANGE_END", "PERIOD_LIMIT"):
                continue
            point = special.point
            if point.gait is None or not point.gait.steps:
                continue
            value = getattr(point.gait.steps[0], descriptor)
            marker = {"PERIOD_DOUBLING": "o", "FOLD": "s", "NEIMARK_SACKER": "D"}.get(special.kind.name, "x")
            ax.plot([special.parameter], [value], marker, color="k", mfc="none", ms=6)
    return colour


def branch_figure(root, parameter: str, path, descriptor: str = "step_period") -> Path:
    """A continuation's bifurcation diagram: every branch switched onto, stable parts
    solid, unstable dashed, special points marked (o period doubling, s fold)."""
    fig, ax = new_figure(figsize=(6.4, 4.6), constrained_layout=True)
    draw_branches(ax, root, descriptor, colour="k")
    ax.set_xlabel(axis_label(parameter))
    ax.set_ylabel(axis_label(descriptor))
    ax.set_title("continuation: stable solid, unstable dashed, o period doubling", fontsize=10)
    return save_figure(fig, path)


def orbit_diagram_figure(rows: list[dict], parameter: str, path, descriptor: str = "step_period") -> Path:
    """Brute-force orbit diagram: the settled steps at each parameter value."""
    fig, ax = new_figure(figsize=(6.4, 4.6), constrained_layout=True)
    walked = [r for r in rows if r.get("outcome") == "walked"]
    ax.plot([r[parameter] for r in walked], [r[descriptor] for r in walked], ".", ms=2, color="k")
    ax.set_xlabel(axis_label(parameter))
    ax.set_ylabel(axis_label(descriptor))
    ax.set_title("orbit diagram (settled steps of simulated walks)", fontsize=10)
    return save_figure(fig, path)
