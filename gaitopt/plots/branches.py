"""Figures of continuation branches and brute-force orbit diagrams: a descriptor
against the parameter, stable solid and unstable dashed, special points marked and
annotated with their parameter value (docs/theory/continuation.md)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from gaitopt.hybrid.steps import STEP_DESCRIPTORS
from gaitopt.plots.style import (
    CYCLE,
    LEG_COLOURS,
    LEGEND_SIZE,
    SPECIAL_MARKERS,
    STABLE,
    TITLE_SIZE,
    UNSTABLE,
    axis_label,
    explained_by,
    figure_and_axes,
    finish,
    leg_colour,
    one_entry_per_label,
    proxy,
    saved,
    special_marker,
    stability_handles,
)


def _branch_curves(branch, descriptor: str, step: int):
    """(parameter, value, stable) arrays of one branch for a per-step descriptor."""
    xs = np.array([p.parameter for p in branch.points])
    ys = np.array([getattr(p.gait.steps[step], descriptor) if p.gait.steps else np.nan for p in branch.points])
    stable = np.array([p.gait.stable for p in branch.points])
    return xs, ys, stable


def draw_stability(ax, xs, ys, stable, colour, label: str | None = None) -> None:
    """One curve: its stable parts solid, its unstable parts dashed, in one colour; the
    label on the first part drawn (the legend's proxies explain solid and dashed)."""
    xs, ys, stable = np.asarray(xs, float), np.asarray(ys, float), np.asarray(stable, bool)
    for mask, style in ((stable, STABLE), (~stable, UNSTABLE)):
        if not mask.any():
            continue
        # widen each part by one point so that solid and dashed parts meet
        shown = mask | np.r_[mask[1:], False] | np.r_[False, mask[:-1]]
        line, = ax.plot(xs, np.where(shown, ys, np.nan), color=colour, label=label, **style)
        explained_by(line, "stable" if style is STABLE else "unstable")
        label = None


ALL_STEPS_FROM = 8
"""Branches of this period or longer are one legend entry (their steps in one colour)."""


def _step_curve_label(branch, step: int) -> str:
    """'period 1'; per leg on a period-2 branch ('period 2, prosthetic stance'), per step on
    a period-4 one, one entry for longer ones."""
    if branch.period == 1:
        return "period 1"
    if branch.period >= ALL_STEPS_FROM:
        return f"period {branch.period}, all steps"
    point = next((p for p in branch.points if p.gait.steps), None)
    leg = point.gait.steps[step].stance_leg if point else "?"
    if branch.period == 2:
        return f"period 2, {leg} stance"
    return f"period {branch.period}, step {step + 1} ({leg} stance)"


def _curve_colour(colours: dict, text: str, period: int) -> str:
    """Black for period 1, the leg's colour on period 2 (physiological / prosthetic), grey
    for long periods, otherwise the next colour of the cycle."""
    if text not in colours:
        leg = text.split(", ")[-1].removesuffix(" stance")
        if period == 1:
            colours[text] = "k"
        elif period >= ALL_STEPS_FROM:
            colours[text] = "0.5"
        else:
            colours[text] = LEG_COLOURS.get(leg, CYCLE[sum(c != "k" for c in colours.values()) % len(CYCLE)])
    return colours[text]


def draw_branches(ax, root, descriptor: str, parameter: str | None = None, colour=None,
                  label: str | None = None, annotate: bool = True) -> set:
    """Every branch of `root` into `ax`: stable parts solid, unstable dashed, every step of
    a period-K branch drawn (K curves, labelled per leg or step), period doubling, fold and
    Neimark-Sacker points marked and (with `annotate`) labelled with their tag and parameter
    value ('PD1 3.08 deg', the tag `continue --restart --point` takes).
    `colour` draws every curve in one colour, labelled `label` (to overlay several roots).
    Returns the special-point kinds drawn (for the legend's proxies, `stability_handles`)."""
    root.tags()      # PD1, F1, ...: set on the special points of every branch
    kinds: set = set()
    colours: dict[str, str] = {}
    labelled = False
    for branch in root.all_branches():
        if not branch.points:
            continue
        for step in range(branch.period):
            xs, ys, stable = _branch_curves(branch, descriptor, step)
            text = _step_curve_label(branch, step)
            if colour is not None:
                curve_colour, text = colour, (label if not labelled else None)
                labelled = True
            else:
                curve_colour = _curve_colour(colours, text, branch.period)
            draw_stability(ax, xs, ys, stable, curve_colour, text)
        for special in branch.special:
            if special.kind not in SPECIAL_MARKERS or special.point is None:
                continue
            point = special.point
            if point.gait is None or not point.gait.steps:
                continue
            special_marker(ax, special.kind, special.parameter, getattr(point.gait.steps[0], descriptor),
                           parameter, annotate, tag=special.tag)
            kinds.add(special.kind)
    one_entry_per_label(ax)
    return kinds



def branch_figure(root, parameter: str | None = None, path=None, descriptor: str = "step_period", *,
                  ax=None) -> Figure:
    """A continuation's bifurcation diagram: every branch switched onto, stable parts
    solid, unstable dashed, special points marked and labelled with their tag and
    parameter value (PD period doubling, F fold, NS Neimark-Sacker: 'PD1 3.08 deg').
    `parameter` is the branch's own (`root.parameter`, the default); another is refused
    (ValueError), since the branch's values are of its parameter.  Draws into `ax` if
    given; returns the figure, written to `path` (PNG, PDF or SVG by its suffix) if given."""
    if not callable(getattr(root, "all_branches", None)):
        raise TypeError(f"branch_figure: the branch must be a gaitopt Branch (continue_gait's answer), "
                        f"not {type(root).__name__}")
    if descriptor not in STEP_DESCRIPTORS:
        raise ValueError(f"branch_figure: descriptor {descriptor!r} is not a step's number; one of "
                         + ", ".join(STEP_DESCRIPTORS))
    if parameter is None:
        parameter = root.parameter
    elif parameter != root.parameter:
        raise ValueError(f"branch_figure: the branch was continued in {root.parameter}, not in {parameter}: "
                         f"give parameter={root.parameter!r} or none")
    created = ax is None
    fig, ax = figure_and_axes(ax, figsize=(6.4, 4.6))
    kinds = draw_branches(ax, root, descriptor, parameter)
    ax.set_xlabel(axis_label(parameter))
    ax.set_ylabel(axis_label(descriptor))
    first = next((p.gait for p in root.points if p.gait is not None), None)
    ax.set_title((f"{first.problem.name}: " if first is not None else "") + "continuation", fontsize=TITLE_SIZE)
    extra = [proxy(h) for h in stability_handles(kinds)]
    crowded = len(ax.get_legend_handles_labels()[0]) + len(extra) > 8
    if crowded and created:     # room for the legend beside the axes
        fig.set_figwidth(fig.get_figwidth() + 3.2)
    # a long legend beside the axes, not over the curves
    finish(ax, extra=extra, **({"loc": "upper left", "bbox_to_anchor": (1.02, 1.0)} if crowded else {"loc": "best"}))
    return saved(fig, path)


def _counted(n: int, noun: str) -> str:
    """'1 walk', '15 walks'."""
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _walks(rows: list[dict], parameter: str) -> tuple[int, int]:
    """(walks, walks that walked) of orbit-diagram rows: a walk per parameter value, its
    recorded steps one row each (`step` 0, 1, ...), or one row of step -1 if it did not
    walk.  Rows without `step`: a walk per parameter value."""
    if rows and all("step" in r for r in rows):
        starts = [r for r in rows if int(float(r["step"])) <= 0]
        return len(starts), sum(1 for r in starts if r.get("outcome") == "walked")
    walked = {r[parameter] for r in rows if r.get("outcome") == "walked"}
    return len({r[parameter] for r in rows}), len(walked)


def orbit_diagram_figure(rows: list[dict], parameter: str, path=None, descriptor: str = "step_period", *,
                         ax=None, name: str | None = None) -> Figure:
    """Brute-force orbit diagram: the settled steps of simulated walks at each parameter
    value (`gaitopt.continuation.orbit_diagram` rows), coloured by their stance leg (a
    period-2 gait's two legs told apart), the legend counting the walks that walked.
    `name` (the problem's) heads the title.  Draws into `ax` if given; returns the
    figure, written to `path` if given."""
    fig, ax = figure_and_axes(ax, figsize=(6.4, 4.6))
    walked = [r for r in rows if r.get("outcome") == "walked"]
    legs = list(dict.fromkeys(r.get("stance_leg") for r in walked))
    for index, leg in enumerate(legs):
        mine = [r for r in walked if r.get("stance_leg") == leg]
        ax.plot([r[parameter] for r in mine], [r[descriptor] for r in mine], ".", ms=2,
                color=leg_colour(leg, index) if leg else "k",
                label=f"settled steps, {leg} stance" if leg else "settled steps")
    ax.set_xlabel(axis_label(parameter))
    ax.set_ylabel(axis_label(descriptor))
    ax.set_title((f"{name}: " if name else "") + "orbit diagram (settled steps of simulated walks)",
                 fontsize=TITLE_SIZE)
    walks, walking = _walks(rows, parameter)
    count = f"{walking} of {_counted(walks, 'walk')} walked" if rows else None
    if rows and not walked:      # no legend to hold the count
        ax.set_title(f"{ax.get_title()}: {count}", fontsize=TITLE_SIZE)
    finish(ax, title=count, title_fontsize=LEGEND_SIZE, markerscale=4)
    return saved(fig, path)
