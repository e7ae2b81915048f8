"""Figures of an amputee's asymmetry: each leg's inter-leg angle and step period for
several prosthetic feet, bars from zero (docs/theory/amputee.md)."""

from __future__ import annotations

from matplotlib.figure import Figure

from gaitopt.amputee.asymmetry import Asymmetry
from gaitopt.plots.style import (
    TITLE_SIZE,
    axis_label,
    finish,
    leg_colour,
    new_figure,
    saved,
)


def asymmetry_figure(cases, path=None, *, axes=None) -> Figure:
    """Bars of each leg's inter-leg angle (left) and step period (right), one group per
    (name, Asymmetry) of `cases`, one bar per leg in the legs' colours, from zero.  Draws
    into `axes` (two axes) if given; returns the figure, written to `path` if given."""
    cases = list(cases)
    for case in cases:
        if not (isinstance(case, tuple) and len(case) == 2 and isinstance(case[1], Asymmetry)):
            raise TypeError("asymmetry_figure: each case is a (name, Asymmetry) pair, e.g. "
                            f"('own foot', gaitopt.asymmetry(stride)), not {case!r:.80}")
    if axes is None:
        fig, axes = new_figure(1, 2, figsize=(9, 3.6), constrained_layout=True)
    fig = axes[0].figure
    legs = cases[0][1].legs if cases else ()
    width = 0.8 / max(1, len(legs))
    for ax, quantity in zip(axes, ("interleg_angle", "step_period")):
        for k, leg in enumerate(legs):
            ax.bar([i + width * k for i in range(len(cases))], [getattr(a, quantity)[leg] for _, a in cases],
                   width, label=f"{leg} leg", color=leg_colour(leg, k))
        ax.set_xticks([i + width * (len(legs) - 1) / 2 for i in range(len(cases))], [name for name, _ in cases],
                      fontsize=TITLE_SIZE - 1)
        ax.set_ylabel(axis_label(quantity))
        # bars from zero (their heights compare), head room for the legend above them
        ax.set_ylim(0, 1.2 * max((getattr(a, quantity)[leg] for _, a in cases for leg in legs), default=1.0))
        finish(ax, loc="upper center", ncol=max(1, len(legs)))
        ax.grid(False, axis="x")
    return saved(fig, path)
