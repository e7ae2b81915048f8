"""Figures.  The only module that imports matplotlib (with the Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from gaitopt.base.files import atomic_path  # noqa: E402
from gaitopt.hybrid.simulation import simulate  # noqa: E402
from gaitopt.periodic.orbit import Gait  # noqa: E402


def phase_plane(gait: Gait, path: str | Path) -> Path:
    """Stance and swing leg angle against angular velocity over one period (thesis Fig 3.10).

    The curves are the independent simulation from the gait's first state; the
    thin dotted segments are the jumps of the angular velocities at heel strike.
    """
    run = simulate(gait.problem, gait.state0, gait.period, stance=gait.stance0, record=True)
    traj = run.trajectory
    states = np.array(traj.state)
    steps = np.array(traj.step)
    fig, ax = plt.subplots(figsize=(6.4, 4.8), constrained_layout=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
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
    return _save(fig, path)


def _save(fig, path) -> Path:
    """Write a figure atomically in the format its suffix names (PNG, PDF, SVG)."""
    path = Path(path)
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=120, format=path.suffix.lstrip(".").lower() or "png")
    finally:
        plt.close(fig)
    return path


def pivot_disk_figure(rows: list[dict], path, asymptote: float | None = None) -> Path:
    """Rolling disk with NP pivots (thesis Fig 3.5): |error| at 4 s against NP."""
    counts = np.array([r["pivots"] for r in rows], dtype=float)
    errors = np.array([r["error_m"] for r in rows], dtype=float)
    fig, ax = plt.subplots(figsize=(6.4, 4.6), constrained_layout=True)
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
    return _save(fig, path)


def pivot_walker_figure(rows: list[dict], path) -> Path:
    """Step period, inter-leg angle and their errors against e (thesis Fig 3.6)."""
    cases = list(dict.fromkeys(r["case"] for r in rows))
    fig, axes = plt.subplots(len(cases), 3, figsize=(13, 4.2 * len(cases)), constrained_layout=True,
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
    return _save(fig, path)


def pivot_cost_figure(walker_rows: list[dict], path) -> Path:
    """Accuracy and solve time of the pivot model against e (rigid transition)."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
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
    return _save(fig, path)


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


UNITS = {"step_period": "s", "interleg_angle": "rad", "contact_angle": "rad", "step_length": "m",
         "velocity": "m/s", "energy": "J", "spectral_radius": "", "basin_area": ""}
"""Units of the descriptors drawn on axes (labels: the name and the unit)."""


def axis_label(name: str) -> str:
    """'step period (s)' for a descriptor or parameter key."""
    unit = UNITS.get(name, "deg" if name.endswith("_deg") else "")
    text = name.removesuffix("_deg").replace("_", " ")
    return f"{text} ({unit})" if unit else text


def branch_figure(root, parameter: str, path, descriptor: str = "step_period") -> Path:
    """A continuation's bifurcation diagram: every branch switched onto, stable parts
    solid, unstable dashed, special points marked (o period doubling, s fold)."""
    fig, ax = plt.subplots(figsize=(6.4, 4.6), constrained_layout=True)
    draw_branches(ax, root, descriptor, colour="k")
    ax.set_xlabel(axis_label(parameter))
    ax.set_ylabel(axis_label(descriptor))
    ax.set_title("continuation: stable solid, unstable dashed, o period doubling", fontsize=10)
    return _save(fig, path)


def orbit_diagram_figure(rows: list[dict], parameter: str, path, descriptor: str = "step_period") -> Path:
    """Brute-force orbit diagram: the settled steps at each parameter value."""
    fig, ax = plt.subplots(figsize=(6.4, 4.6), constrained_layout=True)
    walked = [r for r in rows if r.get("outcome") == "walked"]
    ax.plot([r[parameter] for r in walked], [r[descriptor] for r in walked], ".", ms=2, color="k")
    ax.set_xlabel(axis_label(parameter))
    ax.set_ylabel(axis_label(descriptor))
    ax.set_title("orbit diagram (settled steps of simulated walks)", fontsize=10)
    return _save(fig, path)


def phase_plane_panels(panels, path) -> Path:
    """Thesis Fig 3.10: stance-leg limit cycles for the cases of Table 3.3, one panel per row."""
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.4), constrained_layout=True,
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
    return _save(fig, path)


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
    fig, axes = plt.subplots(len(panels), len(diagrams), figsize=(4.2 * len(diagrams), 3.4 * len(panels)),
                             constrained_layout=True, squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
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
    return _save(fig, path)


def gamma_figure(rows: list[dict], gamma_person: float, path) -> Path:
    """Thesis Fig 4.6: inter-leg angle (top) and step period (bottom) per stance leg against
    gamma, one column per prosthetic shape; solid physiological, dotted prosthetic stance,
    one line per continued branch (in arclength order), folds ringed, unstable strides crossed."""
    cases = list(dict.fromkeys(r["case"] for r in rows))
    fig, axes = plt.subplots(2, max(1, len(cases)), figsize=(4.6 * max(1, len(cases)), 7), squeeze=False,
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
    return _save(fig, path)


def loci_figure(rows: list[dict], persons, gains, path) -> Path:
    """Thesis Fig 4.7: prosthetic gain against forefoot arc giving inter-leg-angle symmetry
    (solid) and step-period symmetry (dashed); rows persons, columns physiological gains."""
    fig, axes = plt.subplots(len(persons), len(gains), figsize=(5 * len(gains), 3.6 * len(persons)),
                             squeeze=False, constrained_layout=True)
    for i, person in enumerate(persons):
        for j, gain in enumerate(gains):
            ax = axes[i, j]
            for target, style in (("interleg", "-"), ("period", "--")):
                part = [r for r in rows if r.get("person") == person and float(r.get("physiological_gain", -1)) == gain
                        and r.get("target") == target and "prosthetic.foot.forefoot_arc" in r
                        and r.get("prosthetic.foot.forefoot_arc") not in ("", None)]
                part.sort(key=lambda r: float(r["prosthetic.foot.forefoot_arc"]))
                if not part:
                    continue
                arc = np.array([float(r["prosthetic.foot.forefoot_arc"]) * 100 for r in part])
                g = np.array([float(r["prosthetic.foot.gain"]) for r in part])
                stable = np.array([str(r["stable"]) in ("True", "1", "1.0") for r in part])
                ax.plot(arc, g, style, color="k", lw=1.2, label=f"{target} symmetry")
                ax.plot(arc[stable], g[stable], ".", color="tab:blue", ms=3)
                ax.plot(arc[~stable], g[~stable], ".", color="tab:red", ms=3)
            ax.set_title(f"{person} person, physiological gain {gain}", fontsize=9)
            ax.set_xlabel("prosthetic forefoot arc (cm)")
            ax.set_ylabel("prosthetic gain (m)")
            ax.grid(True, lw=0.3)
            ax.legend(fontsize=7, title="blue: stable stride, red: unstable", title_fontsize=7)
    return _save(fig, path)


def trajectory_figure(study: dict, path) -> Path:
    """Thesis Fig 4.3: (a) the hip's path rolling on a symmetric foot with its fitted circle;
    (b) a step of the mid person: swing-leg (dotted), stance-leg (dashed) and hip (solid)
    masses, the walker's centre of mass bold (slope frame, cm)."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(10.5, 4.2), constrained_layout=True)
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
    return _save(fig, path)


def rollover_figure(measured, path) -> Path:
    """A measured roll-over shape in the shank frame with the fitted shapes (left) and
    the ground reaction force per body weight against normalised stance time (right)."""
    from gaitopt.prosthesis.rollover_fit import rollover_profile

    fig, (left, right) = plt.subplots(1, 2, figsize=(10.5, 4.2), constrained_layout=True)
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
    return _save(fig, path)


def grf_figure(rows: list[dict], path) -> Path:
    """Thesis Fig 5.7: vertical (top) and horizontal (bottom) ground reaction per body weight
    against normalised stance time, measured (grey) and from the passive model."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.5, 7), sharex=True, constrained_layout=True)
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
    return _save(fig, path)


def deflection_figure(designs: dict, path) -> Path:
    """Thesis Figs 5.17, 5.19, 5.21: each foot's deflection curve (deformed load points)
    for its design stages against the measured roll-over shape (circles), shank frame."""
    fig, axes = plt.subplots(1, len(designs), figsize=(5 * len(designs), 4), constrained_layout=True, squeeze=False)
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
    return _save(fig, path)


def sweep_figures(rows: list[dict], out) -> list[Path]:
    """`gaitopt sweep-report`: for a symmetrize sweep over a population, the optimal
    prosthetic gain against body mass and leg length, one colour per prosthesis mass
    (filled: stable stride; hollow: unstable; crosses: no symmetric gait); for any
    sweep, each result column against each varied parameter is in the CSV beside."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    gain = "optimal.prosthetic.foot.gain"
    if any(gain in r for r in rows) and any("param.person.total_mass" in r for r in rows):
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
        masses = sorted({r.get("param.legs.prosthetic.prosthesis_mass") for r in rows}, key=lambda v: (v is None, v))
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for ax, x_key, x_label, scale in ((axes[0], "param.person.total_mass", "body mass (kg)", 1.0),
                                          (axes[1], "param.person.leg_length", "leg length (cm)", 100.0)):
            for colour, mass in zip(colours, masses):
                part = [r for r in rows if r.get("param.legs.prosthetic.prosthesis_mass") == mass]
                ok = [r for r in part if r["status"] == "converged" and r.get(gain) is not None]
                stable = [r for r in ok if r.get("stable")]
                unstable = [r for r in ok if not r.get("stable")]
                failed = [r for r in part if r["status"] != "converged"]
                label = f"prosthesis {mass:g} kg" if mass is not None else "all"
                ax.plot([r[x_key] * scale for r in stable], [r[gain] for r in stable], "o", color=colour, ms=4,
                        label=f"{label} ({len(ok)} of {len(part)})")
                ax.plot([r[x_key] * scale for r in unstable], [r[gain] for r in unstable], "o", mfc="none",
                        color=colour, ms=4)
                if failed:  # along the bottom: no symmetric gait within the bounds
                    ax.plot([r[x_key] * scale for r in failed], [0.0] * len(failed), "x", color=colour, ms=4)
            ax.set_xlabel(x_label)
            ax.set_ylabel("prosthetic gain for inter-leg symmetry (m)\n(crosses at 0: none in the bounds)")
            ax.grid(True, lw=0.3)
            ax.legend(fontsize=7)
        written.append(_save(fig, out / "optimal_gain_population.png"))
    # Maps: each descriptor over the first two varied parameters, one point per row.
    params = [k for k in rows[0] if k.startswith("param.") and isinstance(rows[0][k], (int, float))
              and k != "param.person"]
    if len(params) == 1:   # one varied parameter: the descriptors against it
        descriptors = [d for d in ("step_period", "spectral_radius", "interleg_difference", "period_difference",
                                   "basin_area") if any(r.get(d) is not None for r in rows)]
        if descriptors:
            fig, axes = plt.subplots(len(descriptors), 1, figsize=(6.4, 2.2 * len(descriptors) + 0.6),
                                     sharex=True, constrained_layout=True, squeeze=False)
            ok = sorted((r for r in rows if r.get("status") == "converged"), key=lambda r: r[params[0]])
            failed = [r for r in rows if r.get("status") != "converged"]
            for ax, descriptor in zip(axes[:, 0], descriptors):
                points = [r for r in ok if r.get(descriptor) is not None]
                ax.plot([r[params[0]] for r in points], [r[descriptor] for r in points], "o-", ms=3,
                        label=descriptor.replace("_", " "))
                if failed:
                    ax.plot([r[params[0]] for r in failed], [np.nan] * len(failed), "x", color="k",
                            label=f"no result ({len(failed)})")
                ax.set_ylabel(axis_label(descriptor))
                ax.grid(True, lw=0.3)
                ax.legend(fontsize=7)
            axes[-1, 0].set_xlabel(axis_label(params[0][6:]))
            written.append(_save(fig, out / f"descriptors_vs_{params[0][6:]}.png"))
    if len(params) >= 2:
        for descriptor in ("interleg_difference", "period_difference", "basin_area", "spectral_radius"):
            ok = [r for r in rows if r.get("status") == "converged" and r.get(descriptor) is not None]
            if not ok:
                continue
            fig, ax = plt.subplots(figsize=(6, 4.6), constrained_layout=True)
            points = ax.scatter([r[params[0]] for r in ok], [r[params[1]] for r in ok],
                                c=[r[descriptor] for r in ok], s=14, cmap="viridis")
            failed = [r for r in rows if r.get("status") != "converged"]
            ax.plot([r[params[0]] for r in failed], [r[params[1]] for r in failed], "x", color="k", ms=4,
                    label=f"no result ({len(failed)})")
            fig.colorbar(points, ax=ax, label=descriptor.replace("_", " "))
            ax.set_xlabel(params[0][6:])
            ax.set_ylabel(params[1][6:])
            ax.legend(fontsize=7)
            ax.grid(True, lw=0.3)
            written.append(_save(fig, out / f"map_{descriptor}.png"))
    return written


def basin_figure(result, path) -> Path:
    """Thesis Fig 3.9: the basin of attraction in its slice, coloured by outcome, the gait
    marked."""
    from matplotlib.colors import ListedColormap

    from gaitopt.periodic.basins import BasinOutcome

    colours = ["tab:green", "tab:blue", "0.85", "0.65", "0.45", "tab:orange"]
    fig, ax = plt.subplots(figsize=(6.2, 5), constrained_layout=True)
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
    return _save(fig, path)
