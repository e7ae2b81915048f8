"""Figures of the prosthetic foot: a measured roll-over shape with its fits, a
gait's ground reaction forces, and keel deflections against their targets
(thesis Chapter 5)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from gaitopt.plots.style import (
    TITLE_SIZE,
    axis_label,
    explained_by,
    finish,
    new_figure,
    panel_grid,
    saved,
)


def rollover_figure(measured, path=None, *, axes=None) -> Figure:
    """A measured roll-over shape in the shank frame with the fitted shapes (left) and
    the ground reaction force per body weight against normalised stance time (right).
    Draws into `axes` (two axes) if given; returns the figure, written to `path` if given."""
    from gaitopt.prosthesis.rollover_fit import rollover_profile

    if axes is None:
        fig, (left, right) = new_figure(1, 2, figsize=(10.5, 4.2), constrained_layout=True)
    else:
        (left, right), fig = axes, axes[0].figure
    for k, r in enumerate(measured.stances):   # every stance, one legend entry per kind
        for ax, x, y, style, label in (
                (left, r.x * 100, r.y * 100, {"ls": "none", "marker": ".", "color": "0.7", "ms": 3}, "stance samples"),
                (left, r.shape_x * 100, r.shape_y * 100, {"ls": "none", "marker": ".", "color": "k", "ms": 4},
                 "roll-over shape"),
                (right, r.stance_time, r.force[:, 1] / r.body_weight, {"ls": "-", "color": "k", "lw": 1.2}, "vertical"),
                (right, r.stance_time, r.force[:, 0] / r.body_weight, {"ls": "--", "color": "k", "lw": 1.2},
                 "horizontal")):
            explained_by(ax.plot(x, y, label=label if k == 0 else None, **style)[0], label)
    x_all = np.concatenate([r.shape_x for r in measured.stances])
    x = np.linspace(x_all.min(), x_all.max(), 200)
    for fit, style in zip(measured.fits, ("-", "--", ":")):
        if not fit.success:
            continue
        left.plot(x * 100, (rollover_profile(fit.kind, fit.foot, x) + fit.depth) * 100, style, lw=1.5,
                  label=f"{fit.kind.value} fit (RMS {fit.rms * 1000:.1f} mm)")
    left.set_xlabel(axis_label("shank_x"))
    left.set_ylabel(axis_label("shank_y"))
    left.set_title(f"roll-over shape; effective radius {measured.effective_radius * 100:.1f} cm", fontsize=TITLE_SIZE)
    left.set_aspect("equal", adjustable="datalim")
    right.set_xlabel(axis_label("stance_time"))
    right.set_ylabel(axis_label("force_per_weight"))
    right.set_title("measured ground reaction force", fontsize=TITLE_SIZE)
    for ax in (left, right):
        finish(ax)
    return saved(fig, path)


def grf_figure(rows: list[dict], path=None, *, axes=None) -> Figure:
    """Thesis Fig 5.7: vertical (top) and horizontal (bottom) ground reaction per body weight
    against normalised stance time, measured (grey) and from the passive model.  Draws into
    `axes` (two axes) if given; returns the figure, written to `path` if given."""
    if axes is None:
        fig, (top, bottom) = new_figure(2, 1, figsize=(6.5, 7), sharex=True, constrained_layout=True)
    else:
        (top, bottom), fig = axes, axes[0].figure
    sources = list(dict.fromkeys(r["source"] for r in rows))
    styles = iter(("-", "--", ":", "-."))
    for source in sources:
        part = [r for r in rows if r["source"] == source]
        t = np.array([float(r["stance_time"]) for r in part])
        measured = str(source).startswith("measured")
        kwargs = {"color": "0.6", "lw": 1.2} if measured else {"color": "k", "lw": 1.8, "ls": next(styles)}
        first_measured = next((s for s in sources if str(s).startswith("measured")), None)
        label = source if not measured else ("measured (CSU trial)" if source == first_measured else None)
        for ax, key in ((top, "vertical"), (bottom, "horizontal")):
            explained_by(ax.plot(t, [float(r[key]) for r in part], label=label, **kwargs)[0],
                         "measured (CSU trial)" if measured else source)
    top.set_ylabel("vertical force (body weights)")
    bottom.set_ylabel("horizontal force (body weights)")
    bottom.set_xlabel(axis_label("stance_time"))
    for ax in (top, bottom):
        finish(ax)
    return saved(fig, path)


def deflection_figure(designs: dict, path=None, *, fig=None, columns: int = 3) -> Figure:
    """Thesis Figs 5.17, 5.19, 5.21: each foot's deflection curve (deformed load points)
    for its design stages against the measured roll-over shape (circles), shank frame, one
    panel per design in a grid at most `columns` wide.  Draws into `fig` if given; returns
    the figure, written to `path` if given."""
    fig, axes = panel_grid(len(designs), (5, 4), fig, columns)
    styles = {"initial": ":", "fitted moduli": "--", "catalogue materials": "-.", "fitted thickness": "-"}
    for ax, (name, design) in zip(axes, designs.items()):
        targets = design.targets
        ax.plot(targets[:, 0] * 100, targets[:, 1] * 100, "o", mfc="none", color="k", ms=4, label="roll-over shape")
        for stage in design.stages:
            ax.plot(stage.deflection[:, 0] * 100, stage.deflection[:, 1] * 100, styles.get(stage.name, "-"), lw=1.5,
                    label=f"{stage.name} ({stage.rms * 1000:.1f} mm)")
        ax.set_title(design.name, fontsize=TITLE_SIZE)
        ax.set_xlabel(axis_label("shank_x"))
        ax.set_ylabel(axis_label("shank_y"))
        finish(ax)
    return saved(fig, path)
