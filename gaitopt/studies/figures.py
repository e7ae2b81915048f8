"""The thesis studies' own figures (Chapters 3 and 4, the pivot study), built on
the library's plotting (`gaitopt.plots`)."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

from gaitopt.plots.style import new_figure, save_figure


def pivot_disk_figure(rows: list[dict], path, asymptote: float | None = None) -> Path:
    """Rolling disk with NP pivots (thesis Fig 3.5): |error| at 4 s against NP."""
    counts = np.array([r["pivots"] for r in rows], dtype=float)
    errors = np.array([r["error_m"] for r in rows], dtype=float)
    fig, ax = new_figure(figsize=(6.4, 4.6), constrained_layout=True)
    ax.loglog(counts[errors > 0], errors[errors > 0], "o", label="pivot model ahead of the analytic disk")
    ax.loglog(counts[errors < 0], -errors[errors < 0], "s", mfc="none", label="pivot model behind it")
    if asymptote is not None:
        ax.loglog(counts, asymptote / (counts - 1), "k--", lw=1,
                  label=f"impact dissipation alone: {asymptote:.3f} m / (NP - 1)")
    ax.set_xlabel("pivots NP on the disk's arc")
    ax.set_ylabel("|distance error| after 4 s (m)")
    ax.set_title("Rolling disk, 4 deg, 4 s: pivot model against g sin(phi) t^2 / 2", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(True, which="both", lw=0.3)
    return save_figure(fig, path)


def pivot_walker_figure(rows: list[dict], path) -> Path:
    """Step period, inter-leg angle and their errors against e (thesis Fig 3.6)."""
    cases = list(dict.fromkeys(r["case"] for r in rows))
    fig, axes = new_figure(len(cases), 3, figsize=(13, 4.2 * len(cases)), constrained_layout=True,
                             squeeze=False)
    for row_axes, case in zip(axes, cases):
        subset = [r for r in rows if r["case"] == case and r["converged"]]
        reference = subset[0]
        for impact, marker in (("rigid", "o"), ("thesis", "^")):
            part = [r for r in subset if r["pivot_impact"] == impact]
            if not part:
                continue
            e = np.array([r["pivots"] for r in part], dtype=float)
            label = "rigid-body transition" if impact == "rigid" else "thesis A4 (swing rate kept)"
            row_axes[0].semilogx(e, [r["step_period_s"] for r in part], marker + "-", ms=4, label=label)
            row_axes[1].semilogx(e, [r["interleg_angle_rad"] for r in part], marker + "-", ms=4, label=label)
            for key, style in (("period_error_s", "-"), ("angle_error_rad", ":")):
                err = np.abs([r[key] for r in part])
                name = "step period" if key == "period_error_s" else "inter-leg angle"
                row_axes[2].loglog(e, err, marker + style, ms=4, label=f"{name}, {impact}")
        row_axes[0].axhline(reference["rolling_step_period_s"], color="k", lw=1, label="exact rolling")
        row_axes[1].axhline(reference["rolling_interleg_angle_rad"], color="k", lw=1, label="exact rolling")
        e_all = np.array(sorted({r["pivots"] for r in subset}), dtype=float)
        row_axes[2].loglog(e_all, 1e-2 * e_all[0] / e_all, "k--", lw=0.8, label="slope -1")
        row_axes[0].set_ylabel("step period (s)")
        row_axes[1].set_ylabel("inter-leg angle (rad)")
        row_axes[2].set_ylabel("|pivot model - exact rolling|")
        for ax in row_axes:
            ax.set_xlabel("pivots e on each roll-over shape")
            ax.grid(True, which="both", lw=0.3)
            ax.legend(fontsize=7)
        row_axes[0].set_title(case, fontsize=10)
    return save_figure(fig, path)


def pivot_cost_figure(walker_rows: list[dict], path) -> Path:
    """Accuracy and solve time of the pivot model against e (rigid transition)."""
    fig, (left, right) = new_figure(1, 2, figsize=(11, 4.2), constrained_layout=True)
    for case in dict.fromkeys(r["case"] for r in walker_rows):
        part = [r for r in walker_rows if r["case"] == case and r["pivot_impact"] == "rigid" and r["converged"]]
        e = np.array([r["pivots"] for r in part], dtype=float)
        rel = np.abs([r["period_error_s"] / r["rolling_step_period_s"] for r in part])
        left.loglog(e, rel, "o-", ms=4, label=case)
        right.loglog(e, [r["solve_seconds"] for r in part], "o-", ms=4, label=case)
    for ax in (left, right):
        ax.axvline(3000, color="grey", lw=0.8, ls="--")
        ax.set_xlabel("pivots e")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
    left.set_ylabel("relative step-period error against exact rolling")
    right.set_ylabel("time to the pivot model's gait (s)")
    left.set_title("accuracy (dashed: the thesis' e = 3000)", fontsize=10)
    right.set_title("cost (Newton on the simulated return map)", fontsize=10)
    return save_figure(fig, path)


def _row_runs(rows):
    """Consecutive rows of one branch: (legend, period, parameters, stable, row list)."""
    runs, current, key = [], [], None
    for row in rows:
        if row.get("branch") in (None, "-"):
            continue
        k = (row["legend"], row["direction"], row["branch"])
        if k != key and current:
            runs.append(current)
            current = []
        key = k
        current.append(row)
    if current:
        runs.append(current)
    return runs


def chapter3_figure(diagrams, tables, overlays, panels, title, path) -> Path:
    """One descriptor per row of panels, one diagram (parameter) per column."""
    fig, axes = new_figure(len(panels), len(diagrams), figsize=(4.2 * len(diagrams), 3.4 * len(panels)),
                             constrained_layout=True, squeeze=False)
    colours = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for col, diagram in enumerate(diagrams):
        rows = tables[diagram.parameter]
        legend_colour = {legend.label: colours[i] for i, legend in enumerate(diagram.legends)}
        for r, (descriptor, label) in enumerate(panels):
            ax = axes[r][col]
            labelled = set()
            for run in _row_runs(rows):
                legend = run[0]["legend"]
                period = int(run[0]["period"])
                x = np.array([row["parameter"] for row in run], dtype=float)
                stable = np.array([row["stable"] in (True, "True") for row in run])
                for k in range(1, period + 1):
                    y = np.array([row.get(f"{descriptor}_{k}", np.nan) for row in run], dtype=float)
                    for mask, style in ((stable, "-"), (~stable, "--")):
                        if not mask.any():
                            continue
                        shown = mask | np.r_[mask[1:], False] | np.r_[False, mask[:-1]]
                        ax.plot(x, np.where(shown, y, np.nan), style, color=legend_colour[legend],
                                lw=1.5 if style == "-" else 0.9,
                                label=legend if legend not in labelled and style == "-" else None)
                        if style == "-":
                            labelled.add(legend)
                for row in run:
                    special = str(row.get("special", ""))
                    if "period doubling" in special or "fold" in special:
                        ax.plot([row["parameter"]], [row.get(f"{descriptor}_1", np.nan)],
                                "o" if "period doubling" in special else "s", color="k", mfc="none", ms=5)
            overlay = overlays.get(diagram.parameter)
            if overlay and descriptor in ("velocity", "energy", "step_period", "interleg_angle"):
                pts = [(o[diagram.parameter], o[descriptor]) for o in overlay if o.get("outcome") == "walked"]
                if pts:
                    ax.plot(*zip(*pts), ".", color="0.55", ms=2.5, zorder=0)
            ax.set_xlabel(diagram.title, fontsize=8)
            ax.set_ylabel(label, fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(True, lw=0.3)
            if r == 0:
                ax.legend(fontsize=7)
    fig.suptitle(title + " (solid: stable, dashed: unstable; o period doubling, [] fold; "
                 "grey: orbit diagram)", fontsize=10)
    return save_figure(fig, path)


def gamma_figure(rows: list[dict], gamma_person: float, path) -> Path:
    """Thesis Fig 4.6: inter-leg angle (top) and step period (bottom) per stance leg against
    gamma, one column per prosthetic shape; solid physiological, dotted prosthetic stance,
    one line per continued branch (in arclength order), folds ringed, unstable strides crossed."""
    cases = list(dict.fromkeys(r["case"] for r in rows))
    fig, axes = new_figure(2, max(1, len(cases)), figsize=(4.6 * max(1, len(cases)), 7), squeeze=False,
                             constrained_layout=True)
    for j, case in enumerate(cases):
        part = [r for r in rows if r["case"] == case]
        branches = list(dict.fromkeys(r.get("branch", "") for r in part))
        for i, (name, unit) in enumerate((("interleg_angle", "rad"), ("step_period", "s"))):
            ax = axes[i, j]
            labelled = set()

            def once(text):  # one legend entry per kind of line
                if text in labelled:
                    return None
                labelled.add(text)
                return text

            for branch in branches:
                run = [r for r in part if r.get("branch", "") == branch]
                gamma = np.array([float(r["gamma"]) for r in run])
                for leg, style, colour in (("physiological", "-", "tab:blue"), ("prosthetic", ":", "tab:orange")):
                    values = np.array([float(r[f"{name}_{leg}"]) for r in run])
                    ax.plot(gamma, values, style, color=colour, lw=2, label=once(f"{leg} stance"))
                    unstable = np.array([str(r["stable"]) in ("False", "0", "0.0") for r in run])
                    ax.plot(gamma[unstable], values[unstable], "x", color="grey", ms=3,
                            label=once("stride unstable") if unstable.any() else None)
                    fold = np.array(["fold" in str(r.get("special", "")) for r in run])
                    ax.plot(gamma[fold], values[fold], "o", mfc="none", color="k", ms=6,
                            label=once("fold") if fold.any() else None)
            ax.axvline(gamma_person, color="k", ls="--", lw=0.8)
            ax.set_xlabel("leg length ratio gamma")
            ax.set_ylabel(f"{name.replace('_', ' ')} ({unit})")
            ax.set_title(case, fontsize=9)
            ax.grid(True, lw=0.3)
            ax.legend(fontsize=7)
    return save_figure(fig, path)


def loci_figure(rows: list[dict], persons, gains, path) -> Path:
    """Thesis Fig 4.7: prosthetic gain against forefoot arc giving inter-leg-angle symmetry
    (solid) and step-period symmetry (dashed); rows persons, columns physiological gains."""
    fig, axes = new_figure(len(persons), len(gains), figsize=(5 * len(gains), 3.6 * len(persons)),
                             squeeze=False, constrained_layout=True)
    for i, person in enumerate(persons):
        for j, gain in enumerate(gains):
            ax = axes[i, j]
            for target, style in (("interleg", "-"), ("period", "--")):
                part = [r for r in rows if r.get("person") == person and float(r.get("physiological_gain", -1)) == gain
                        and r.get("target") == target and "legs.prosthetic.foot.forefoot_arc" in r
                        and r.get("legs.prosthetic.foot.forefoot_arc") not in ("", None)]
                part.sort(key=lambda r: float(r["legs.prosthetic.foot.forefoot_arc"]))
                if not part:
                    continue
                arc = np.array([float(r["legs.prosthetic.foot.forefoot_arc"]) * 100 for r in part])
                g = np.array([float(r["legs.prosthetic.foot.gain"]) for r in part])
                stable = np.array([str(r["stable"]) in ("True", "1", "1.0") for r in part])
                ax.plot(arc, g, style, color="k", lw=1.2, label=f"{target} symmetry")
                ax.plot(arc[stable], g[stable], ".", color="tab:blue", ms=3)
                ax.plot(arc[~stable], g[~stable], ".", color="tab:red", ms=3)
            ax.set_title(f"{person} person, physiological gain {gain}", fontsize=9)
            ax.set_xlabel("prosthetic forefoot arc (cm)")
            ax.set_ylabel("prosthetic gain (m)")
            ax.grid(True, lw=0.3)
            ax.legend(fontsize=7, title="blue: stable stride, red: unstable", title_fontsize=7)
    return save_figure(fig, path)


def trajectory_figure(study: dict, path) -> Path:
    """Thesis Fig 4.3: (a) the hip's path rolling on a symmetric foot with its fitted circle;
    (b) a step of the mid person: swing-leg (dotted), stance-leg (dashed) and hip (solid)
    masses, the walker's centre of mass bold (slope frame, cm)."""
    fig, (left, right) = new_figure(1, 2, figsize=(10.5, 4.2), constrained_layout=True)
    rolling, fit = study["rolling"], study["rolling_fit"]
    left.plot(rolling["hip_x"] * 100, rolling["hip_y"] * 100, "-", color="k", lw=2, label="hip")
    seen = np.arctan2(rolling["hip_y"] - fit["centre_y"], rolling["hip_x"] - fit["centre_x"])
    angle = np.linspace(seen.min() - 0.02, seen.max() + 0.02, 200)
    left.plot((fit["centre_x"] + fit["radius"] * np.cos(angle)) * 100,
              (fit["centre_y"] + fit["radius"] * np.sin(angle)) * 100, "--", color="tab:red", lw=1,
              label=f"fitted circle, R = {fit['radius']:.3f} m (RMS {fit['rms'] * 1e6:.0f} um)")
    left.set_title("(a) gain 0.77, arcs 11 cm / 11 cm: the hip rolls on a circle", fontsize=9)
    rows = study["step"]
    for key, style, lw, label in (("swing_com", ":", 1.2, "swing leg"), ("stance_com", "--", 1.2, "stance leg"),
                                  ("hip", "-", 1.2, "hip"), ("com", "-", 2.8, "centre of mass")):
        right.plot([r[f"{key}_x"] * 100 for r in rows], [r[f"{key}_y"] * 100 for r in rows], style,
                   color="k", lw=lw, label=label)
    right.set_title("(b) mid person, gain 1.5, arcs 3 cm / 14 cm: one step", fontsize=9)
    for ax in (left, right):
        ax.set_xlabel("along the slope (cm)")
        ax.set_ylabel("normal to the slope (cm)")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
    return save_figure(fig, path)
