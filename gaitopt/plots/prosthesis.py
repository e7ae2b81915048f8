"""Figures of the prosthetic foot: a measured roll-over shape with its fits, a
gait's ground reaction forces, and keel deflections against their targets
(thesis Chapter 5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gaitopt.plots.style import new_figure, save_figure


def rollover_figure(measured, path) -> Path:
    """A measured roll-over shape in the shank frame with the fitted shapes (left) and
    the ground reaction force per body weight against normalised stance time (right)."""
    from gaitopt.prosthesis.rollover_fit import rollover_profile

    fig, (left, right) = new_figure(1, 2, figsize=(10.5, 4.2), constrained_layout=True)
    for k, r in enumerate(measured.stances):
        left.plot(r.x * 100, r.y * 100, ".", color="0.7", ms=3, label="stance samples" if k == 0 else None)
        left.plot(r.shape_x * 100, r.shape_y * 100, ".", color="k", ms=4, label="roll-over shape" if k == 0 else None)
        right.plot(r.stance_time, r.force[:, 1] / r.body_weight, "-", color="k", lw=1.2,
                   label="vertical" if k == 0 else None)
        right.plot(r.stance_time, r.force[:, 0] / r.body_weight, "--", color="k", lw=1.2,
                   label="horizontal" if k == 0 else None)
    x_all = np.concatenate([r.shape_x for r in measured.stances])
    x = np.linspace(x_all.min(), x_all.max(), 200)
    for fit, style in zip(measured.fits, ("-", "--", ":")):
        if not fit.success:
            continue
        left.plot(x * 100, (rollover_profile(fit.kind, fit.foot, x) + fit.depth) * 100, style, lw=1.5,
                  label=f"{fit.kind.value} fit (RMS {fit.rms * 1000:.1f} mm)")
    left.set_xlabel("x, shank frame (cm)")
    left.set_ylabel("y, shank frame (cm)")
    left.set_title(f"roll-over shape; effective radius {measured.effective_radius * 100:.1f} cm", fontsize=9)
    left.set_aspect("equal", adjustable="datalim")
    right.set_xlabel("normalised stance time")
    right.set_ylabel("ground reaction force (body weights)")
    right.set_title("measured ground reaction force", fontsize=9)
    for ax in (left, right):
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
    return save_figure(fig, path)


def grf_figure(rows: list[dict], path) -> Path:
    """Thesis Fig 5.7: vertical (top) and horizontal (bottom) ground reaction per body weight
    against normalised stance time, measured (grey) and from the passive model."""
    fig, (top, bottom) = new_figure(2, 1, figsize=(6.5, 7), sharex=True, constrained_layout=True)
    sources = list(dict.fromkeys(r["source"] for r in rows))
    styles = iter(("-", "--", ":", "-."))
    for source in sources:
        part = [r for r in rows if r["source"] == source]
        t = np.array([float(r["stance_time"]) for r in part])
        measured = str(source).startswith("measured")
        kwargs = {"color": "0.6", "lw": 1.2} if measured else {"color": "k", "lw": 1.8, "ls": next(styles)}
        label = source if not measured or source == sources[0] else None
        if measured:
            label = "measured (CSU trial)" if source == sources[0] else None
        top.plot(t, [float(r["vertical"]) for r in part], label=label, **kwargs)
        bottom.plot(t, [float(r["horizontal"]) for r in part], label=label, **kwargs)
    top.set_ylabel("vertical force (body weights)")
    bottom.set_ylabel("horizontal force (body weights)")
    bottom.set_xlabel("normalised stance time")
    for ax in (top, bottom):
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
    return save_figure(fig, path)


def deflection_figure(designs: dict, path) -> Path:
    """Thesis Figs 5.17, 5.19, 5.21: each foot's deflection curve (deformed load points)
    for its design stages against the measured roll-over shape (circles), shank frame."""
    fig, axes = new_figure(1, len(designs), figsize=(5 * len(designs), 4), constrained_layout=True, squeeze=False)
    styles = {"initial": ":", "fitted moduli": "--", "catalogue materials": "-.", "fitted thickness": "-"}
    for ax, (name, design) in zip(axes[0], designs.items()):
        targets = design.targets
        ax.plot(targets[:, 0] * 100, targets[:, 1] * 100, "o", mfc="none", color="k", ms=4, label="roll-over shape")
        for stage in design.stages:
            ax.plot(stage.deflection[:, 0] * 100, stage.deflection[:, 1] * 100, styles.get(stage.name, "-"), lw=1.5,
                    label=f"{stage.name} ({stage.rms * 1000:.1f} mm)")
        ax.set_title(design.name, fontsize=9)
        ax.set_xlabel("x, shank frame (cm)")
        ax.set_ylabel("y, shank frame (cm)")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
    return save_figure(fig, path)
