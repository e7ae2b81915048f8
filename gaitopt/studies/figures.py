"""The thesis studies' own figures (Chapters 3 and 4, the pivot study), built on
the library's plotting (`gaitopt.plots`).  Each takes `ax=`, `axes=` or `fig=` to draw
into and returns the matplotlib Figure, written to `path` if one is given."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from gaitopt.plots.branches import draw_stability
from gaitopt.plots.style import (
    CYCLE,
    LEG_COLOURS,
    LEGEND_SIZE,
    TITLE_SIZE,
    axis_label,
    explained_by,
    figure_and_axes,
    finish,
    grid_shape,
    new_figure,
    one_entry_per_label,
    proxy,
    saved,
    special_kind,
    special_marker,
    stability_handles,
)


def pivot_disk_figure(rows: list[dict], path=None, asymptote: float | None = None, *, ax=None) -> Figure:
    """Rolling disk with NP pivots (thesis Fig 3.5): |error| at 4 s against NP."""
    counts = np.array([r["pivots"] for r in rows], dtype=float)
    errors = np.array([r["error_m"] for r in rows], dtype=float)
    fig, ax = figure_and_axes(ax, figsize=(6.4, 4.6))
    ax.loglog(counts[errors > 0], errors[errors > 0], "o", label="pivot model ahead of the analytic disk")
    ax.loglog(counts[errors < 0], -errors[errors < 0], "s", mfc="none", label="pivot model behind it")
    if asymptote is not None:
        ax.loglog(counts, asymptote / (counts - 1), "k--", lw=1,
                  label=f"impact dissipation alone: {asymptote:.3f} m / (NP - 1)")
    ax.set_xlabel(axis_label("disk_pivots"))
    ax.set_ylabel(axis_label("distance_error"))
    ax.set_title("Rolling disk, 4 deg, 4 s: pivot model against g sin(phi) t^2 / 2", fontsize=TITLE_SIZE)
    finish(ax)
    ax.grid(True, which="both", lw=0.3)
    return saved(fig, path)


def pivot_walker_figure(rows: list[dict], path=None, *, fig=None) -> Figure:
    """Step period, inter-leg angle and their relative errors against e (thesis Fig 3.6),
    one row of panels per case."""
    cases = list(dict.fromkeys(r["case"] for r in rows))
    if fig is None:
        fig = Figure(figsize=(13, 3.9 * len(cases)), constrained_layout=True)
    axes = fig.subplots(len(cases), 3, squeeze=False)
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
            for key, exact, style in (("period_error_s", "rolling_step_period_s", "-"),
                                      ("angle_error_rad", "rolling_interleg_angle_rad", ":")):
                err = np.abs([r[key] / r[exact] for r in part])
                name = "step period" if key == "period_error_s" else "inter-leg angle"
                row_axes[2].loglog(e, err, marker + style, ms=4, label=f"{name}, {impact}")
        row_axes[0].axhline(reference["rolling_step_period_s"], color="k", lw=1, label="exact rolling")
        row_axes[1].axhline(reference["rolling_interleg_angle_rad"], color="k", lw=1, label="exact rolling")
        e_all = np.array(sorted({r["pivots"] for r in subset}), dtype=float)
        row_axes[2].loglog(e_all, 1e-2 * e_all[0] / e_all, "k--", lw=0.8, label="slope -1")
        row_axes[0].set_ylabel(axis_label("step_period"))
        row_axes[1].set_ylabel(axis_label("interleg_angle"))
        row_axes[2].set_ylabel(axis_label("relative_error"))
        for ax in row_axes:
            ax.set_xlabel(axis_label("pivots"))
            finish(ax)
            ax.grid(True, which="both", lw=0.3)
        row_axes[0].set_title(case, fontsize=TITLE_SIZE)
    return saved(fig, path)


def pivot_cost_figure(walker_rows: list[dict], path=None, *, axes=None) -> Figure:
    """Accuracy and solve time of the pivot model against e (rigid transition)."""
    if axes is None:
        fig, axes = new_figure(1, 2, figsize=(11, 4.2), constrained_layout=True)
    left, right = axes
    fig = left.figure
    for case in dict.fromkeys(r["case"] for r in walker_rows):
        part = [r for r in walker_rows if r["case"] == case and r["pivot_impact"] == "rigid" and r["converged"]]
        e = np.array([r["pivots"] for r in part], dtype=float)
        rel = np.abs([r["period_error_s"] / r["rolling_step_period_s"] for r in part])
        left.loglog(e, rel, "o-", ms=4, label=case)
        right.loglog(e, [r["solve_seconds"] for r in part], "o-", ms=4, label=case)
    for ax in (left, right):
        ax.axvline(3000, color="grey", lw=0.8, ls="--", label="the thesis' e = 3000")
        ax.set_xlabel(axis_label("pivots"))
        finish(ax, loc="best")
        ax.grid(True, which="both", lw=0.3)
    left.set_ylabel(axis_label("relative_error"))
    right.set_ylabel(axis_label("solve_time"))
    left.set_title("accuracy: step period", fontsize=TITLE_SIZE)
    right.set_title("cost (Newton on the simulated return map)", fontsize=TITLE_SIZE)
    return saved(fig, path)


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


def _truthy(value) -> bool:
    """A CSV cell's boolean ('True', '1', True)."""
    return str(value) in ("True", "1", "1.0")


def chapter3_figure(diagrams, tables, overlays, panels, title, path=None, *, fig=None, columns: int = 3) -> Figure:
    """For each descriptor of `panels`, a grid of panels (at most `columns` wide), one per
    diagram (parameter): every legend's branches, stable solid and unstable dashed, period
    doubling and fold points marked with their parameter value, the orbit diagram grey."""
    n_rows, n_cols = grid_shape(len(diagrams), columns)
    if fig is None:
        fig = Figure(figsize=(4.3 * n_cols, 3.3 * n_rows * len(panels) + 0.4), constrained_layout=True)
    grid = fig.subplots(n_rows * len(panels), n_cols, squeeze=False)
    for ax in grid.ravel():
        ax.set_visible(False)
    all_kinds = set()
    for col, diagram in enumerate(diagrams):
        rows = tables[diagram.parameter]
        legend_colour = {legend.label: CYCLE[i % len(CYCLE)] for i, legend in enumerate(diagram.legends)}
        for r, (descriptor, label) in enumerate(panels):
            ax = grid[r * n_rows + col // n_cols][col % n_cols]
            ax.set_visible(True)
            kinds = set()
            for run in _row_runs(rows):
                legend = run[0]["legend"]
                x = np.array([row["parameter"] for row in run], dtype=float)
                stable = np.array([_truthy(row["stable"]) for row in run])
                for k in range(1, int(run[0]["period"]) + 1):
                    y = np.array([row.get(f"{descriptor}_{k}", np.nan) for row in run], dtype=float)
                    draw_stability(ax, x, y, stable, legend_colour[legend], legend)
                for row in run:
                    kind = special_kind(row.get("special", ""))
                    if kind is not None:
                        special_marker(ax, kind, row["parameter"], row.get(f"{descriptor}_1", np.nan),
                                       diagram.parameter)
                        kinds.add(kind)
            overlay = overlays.get(diagram.parameter)
            all_kinds |= kinds
            if overlay and descriptor in ("velocity", "energy", "step_period", "interleg_angle"):
                pts = [(o[diagram.parameter], o[descriptor]) for o in overlay if o.get("outcome") == "walked"]
                if pts:
                    ax.plot(*zip(*pts), ".", color="0.55", ms=2.5, zorder=0,
                            label=f"orbit diagram ({overlay[0].get('legend', 'simulated walks')})")
            one_entry_per_label(ax)
            ax.set_xlabel(diagram.title)
            ax.set_ylabel(label)
            # above the panel: inside, "best" still covered a curve (Fig 3.16's mass ratio)
            finish(ax, loc="lower left", bbox_to_anchor=(0.0, 1.01), ncol=3, frameon=False,
                   borderaxespad=0.0, handlelength=1.6, columnspacing=1.0)
    # what solid, dashed and the markers mean, once for the figure
    fig.legend(handles=[proxy(h) for h in stability_handles(all_kinds)], loc="outside lower center",
               ncol=5, fontsize=LEGEND_SIZE + 1, frameon=False)
    fig.suptitle(title, fontsize=TITLE_SIZE + 1)
    return saved(fig, path)


def chapter3_figures(diagrams, tables, overlays, descriptors: dict, out, workers: int = 1) -> list:
    """Figs 3.11-3.17 (`chapter3_figure` for each of `descriptors`, figure -> (thesis
    figure, panels)) written to `out`, on `workers` processes; returns their paths."""
    from gaitopt.studies.parallel import parallel_map

    parts = [(diagrams, tables, overlays, panels, f"{thesis}: " + figure.replace("_", " "),
              Path(out) / f"{thesis.lower().replace(' ', '_').replace('.', '_')}_{figure}.png")
             for figure, (thesis, panels) in descriptors.items()]
    return parallel_map(chapter3_figure_part, parts, workers, describe=lambda part: part[-1].name)


def chapter3_figure_part(part) -> Path:
    """One of `chapter3_figures`, drawn: a part for `parallel_map`."""
    *arguments, path = part
    chapter3_figure(*arguments, path)
    return path



def _stability_pieces(run):
    """(stable, rows) pieces of a branch run, each piece sharing its first row with the
    previous piece's last, so that the line is unbroken."""
    pieces = []
    for a, b in zip(run, run[1:]):
        stable = _truthy(a["stable"]) and _truthy(b["stable"])
        if pieces and pieces[-1][0] == stable:
            pieces[-1][1].append(b)
        else:
            pieces.append((stable, [a, b]))
    return pieces


def critical_values_figure(rows: list[dict], critical: list[dict], path=None, *, fig=None) -> Figure:
    """The Chapter 3 diagrams behind the critical values at 16 cm feet, exact rolling
    (solid) against the A4 limit (dashed), one colour per legend, unstable parts faint;
    the pairwise crossings of each model marked, the thesis' critical value a dotted
    vertical line."""
    panels = (("mass_ratio", "contact_angle", "mass ratio m_H / m", 1.8),
              ("length_ratio", "contact_angle", "length ratio b / a", 1.1),
              ("leg.foot.forefoot_gain", "step_period", "forefoot gain r_f (m)", 0.8),
              ("leg.foot.hindfoot_gain", "step_period", "hindfoot gain r_h (m)", 0.8),
              ("slope_deg", "velocity", "slope (deg)", None))
    if fig is None:
        fig = Figure(figsize=(15, 8.4), constrained_layout=True)
    axes = fig.subplots(2, 3).ravel()
    axes[-1].set_visible(False)
    styles = {"rolling": ("-", "o", "exact rolling"), "a4_limit": ("--", "s", "A4 limit")}
    for ax, (parameter, reading, title, thesis) in zip(axes, panels):
        subset = [r for r in rows if r["diagram"] == parameter and r.get("period") == 1
                  and r.get("foot_length_m") == 0.16 and isinstance(r.get(f"{reading}_1"), float)]
        legends = list(dict.fromkeys(r["legend"] for r in subset))
        for i, legend in enumerate(legends):
            for model, (line, _, words) in styles.items():
                for direction in dict.fromkeys(r["direction"] for r in subset):
                    run = [r for r in subset if r["legend"] == legend and r["model"] == model
                           and r["direction"] == direction]   # in branch order: folds drawn as they are
                    for stable, piece in _stability_pieces(run):
                        ax.plot([r["parameter"] for r in piece], [r[f"{reading}_1"] for r in piece], line,
                                color=CYCLE[i % len(CYCLE)], lw=1.3, alpha=1.0 if stable else 0.3,
                                label=f"{legend}, {words}" if stable else None)
        if any(not _truthy(r["stable"]) for r in subset):
            ax.plot([], [], "-", color="0.3", alpha=0.3, lw=1.3, label="unstable (faint)")
        for model, (_, marker, words) in styles.items():
            found = [r for r in critical if r["parameter"] == parameter and r["reading"] == reading
                     and r["model"] == model and r["kind"] == "crossing" and r["foot_length_cm"] == 16]
            for r in found:
                ax.plot(r["value"], r["at"], marker, color="k", mfc="none", ms=8, label=f"crossing, {words}")
        if thesis is not None:
            ax.axvline(thesis, color="0.4", ls=":", lw=1.2, label=f"thesis' critical value ({thesis:g})")
        one_entry_per_label(ax)
        ax.set_xlabel(title)
        ax.set_ylabel(axis_label(reading))
        finish(ax, loc="best")
    fig.suptitle("Chapter 3's critical values: exact rolling against the A4 limit of the thesis' pivot model "
                 "(period-1 branches, feet 16 cm)", fontsize=TITLE_SIZE + 1)
    return saved(fig, path)


def gamma_figure(rows: list[dict], gamma_person: float, path=None, *, fig=None) -> Figure:
    """Thesis Fig 4.6: inter-leg angle (top) and step period (bottom) per stance leg against
    gamma, one column per prosthetic shape; physiological stance blue solid, prosthetic
    stance orange dotted, one line per continued branch (in arclength order), folds ringed,
    unstable strides crossed."""
    cases = list(dict.fromkeys(r["case"] for r in rows))
    if fig is None:
        fig = Figure(figsize=(4.6 * max(1, len(cases)), 7), constrained_layout=True)
    axes = fig.subplots(2, max(1, len(cases)), squeeze=False)
    for j, case in enumerate(cases):
        part = [r for r in rows if r["case"] == case]
        branches = list(dict.fromkeys(r.get("branch", "") for r in part))
        for i, name in enumerate(("interleg_angle", "step_period")):
            ax = axes[i, j]
            for branch in branches:
                run = [r for r in part if r.get("branch", "") == branch]
                gamma = np.array([float(r["gamma"]) for r in run])
                unstable = np.array([str(r["stable"]) in ("False", "0", "0.0") for r in run])
                fold = np.array(["fold" in str(r.get("special", "")) for r in run])
                for leg, style in (("physiological", "-"), ("prosthetic", ":")):
                    values = np.array([float(r[f"{name}_{leg}"]) for r in run])
                    ax.plot(gamma, values, style, color=LEG_COLOURS[leg], lw=2, label=f"{leg} stance")
                    if unstable.any():
                        ax.plot(gamma[unstable], values[unstable], "x", color="grey", ms=3, label="stride unstable")
                    if fold.any():
                        ax.plot(gamma[fold], values[fold], "o", mfc="none", color="k", ms=6, label="fold")
            ax.axvline(gamma_person, color="k", ls="--", lw=0.8, label="the person's gamma")
            one_entry_per_label(ax)
            ax.set_xlabel(axis_label("gamma"))
            ax.set_ylabel(axis_label(name))
            ax.set_title(case, fontsize=TITLE_SIZE)
            finish(ax, legend=False)
    # One legend for the figure, below it: inside the panels every placement covered a curve.
    entries = {}
    for ax in axes.ravel():
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    fig.legend(list(entries.values()), list(entries), loc="outside lower center", ncol=len(entries),
               fontsize=LEGEND_SIZE + 1, frameon=False)
    return saved(fig, path)


def loci_figure(rows: list[dict], persons, gains, path=None, *, fig=None) -> Figure:
    """Thesis Fig 4.7: prosthetic gain against forefoot arc giving inter-leg-angle symmetry
    (solid) and step-period symmetry (dashed); rows persons, columns physiological gains;
    dots: stride stable (blue) or unstable (red)."""
    if fig is None:
        fig = Figure(figsize=(5 * len(gains), 3.6 * len(persons)), constrained_layout=True)
    axes = fig.subplots(len(persons), len(gains), squeeze=False)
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
                stable = np.array([_truthy(r["stable"]) for r in part])
                name = "inter-leg angle" if target == "interleg" else "step period"
                ax.plot(arc, g, style, color="k", lw=1.2, label=f"{name} symmetry")
                explained_by(ax.plot(arc[stable], g[stable], ".", color="tab:blue", ms=3)[0], "stride stable")
                explained_by(ax.plot(arc[~stable], g[~stable], ".", color="tab:red", ms=3)[0], "stride unstable")
            ax.set_title(f"{person} person, physiological foot gain {gain} m", fontsize=TITLE_SIZE)
            ax.set_xlabel("prosthetic forefoot arc length (cm)")
            ax.set_ylabel(axis_label("legs.prosthetic.foot.gain"))
            ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]) if ax.get_lines() else None)
            finish(ax, extra=[proxy(Line2D([], [], ls="none", marker=".", color="tab:blue", label="stride stable")),
                              proxy(Line2D([], [], ls="none", marker=".", color="tab:red", label="stride unstable"))])
    return saved(fig, path)


def trajectory_figure(study: dict, path=None, *, axes=None) -> Figure:
    """Thesis Fig 4.3: (a) the hip's path rolling on a symmetric foot with its fitted circle;
    (b) a step of the mid person: swing-leg (dotted), stance-leg (dashed) and hip (solid)
    masses, the walker's centre of mass bold (slope frame, cm)."""
    if axes is None:
        fig, axes = new_figure(1, 2, figsize=(10.5, 4.2), constrained_layout=True)
    left, right = axes
    fig = left.figure
    rolling, fit = study["rolling"], study["rolling_fit"]
    left.plot(rolling["hip_x"] * 100, rolling["hip_y"] * 100, "-", color="k", lw=2, label="hip")
    seen = np.arctan2(rolling["hip_y"] - fit["centre_y"], rolling["hip_x"] - fit["centre_x"])
    angle = np.linspace(seen.min() - 0.02, seen.max() + 0.02, 200)
    left.plot((fit["centre_x"] + fit["radius"] * np.cos(angle)) * 100,
              (fit["centre_y"] + fit["radius"] * np.sin(angle)) * 100, "--", color="tab:red", lw=1,
              label=f"fitted circle, R = {fit['radius']:.3f} m (RMS {fit['rms'] * 1e6:.0f} um)")
    left.set_title("(a) gain 0.77, arcs 11 cm / 11 cm: the hip rolls on a circle", fontsize=TITLE_SIZE)
    rows = study["step"]
    for key, style, lw, label in (("swing_com", ":", 1.2, "swing leg"), ("stance_com", "--", 1.2, "stance leg"),
                                  ("hip", "-", 1.2, "hip"), ("com", "-", 2.8, "centre of mass")):
        right.plot([r[f"{key}_x"] * 100 for r in rows], [r[f"{key}_y"] * 100 for r in rows], style,
                   color="k", lw=lw, label=label)
    right.set_title("(b) mid person, gain 1.5, arcs 3 cm / 14 cm: one step", fontsize=TITLE_SIZE)
    for ax in (left, right):
        ax.set_xlabel(axis_label("along_slope"))
        ax.set_ylabel(axis_label("normal_to_slope"))
        finish(ax)
    return saved(fig, path)
