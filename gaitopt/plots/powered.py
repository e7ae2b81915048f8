"""Figures of powered walking: the work of two strategies against speed, and the collision
loss against step length (gaitopt.studies.powered_walking; docs/theory/powered-walking.md).
Rows are the study's table rows (dicts, numbers or their CSV text)."""

from __future__ import annotations

import numpy as np

from gaitopt.plots.style import finish, new_figure, saved

STRATEGY_STYLE = {"push_off": ("C0", "o", "push-off impulse before heel strike"),
                  "stance_torque": ("C3", "s", "torque on the stance leg")}


def _converged(rows, strategy=None):
    return [r for r in rows if str(r.get("converged")) == "True" and (strategy is None or r["strategy"] == strategy)]


def _column(rows, key):
    return np.array([float(r[key]) for r in rows])


def kuo_figure(rows: list[dict], path=None):
    """Positive work per step against speed for both strategies, with Kuo's predictions
    from each optimum's own heel strike; and the ratio against 4 cos^4 alpha."""
    fig, (ax, ax_ratio) = new_figure(1, 2, figsize=(10, 4), constrained_layout=True)
    for strategy, (colour, marker, label) in STRATEGY_STYLE.items():
        sel = _converged(rows, strategy)
        if not sel:
            continue
        speed = _column(sel, "speed")
        ax.plot(speed, _column(sel, "positive_work"), color=colour, marker=marker, linestyle="none",
                label=f"{label} (optimum)")
        kuo = "kuo_push_off_work" if strategy == "push_off" else "kuo_collision_without_push_off"
        ax.plot(speed, _column(sel, kuo), color=colour, linestyle="--",
                label="Kuo: (M/2) v-² tan² α" if strategy == "push_off" else "Kuo: (M/2) v-² sin² 2α")
    ax.set_xlabel("speed v / sqrt(g L)")
    ax.set_ylabel("positive work per step / (M g L)")
    finish(ax)
    push = {float(r["speed"]): r for r in _converged(rows, "push_off")}
    stance = {float(r["speed"]): r for r in _converged(rows, "stance_torque")}
    speeds = sorted(set(push) & set(stance))
    if speeds:
        ratio = [float(stance[v]["positive_work"]) / float(push[v]["positive_work"]) for v in speeds]
        kuo = [4 * np.cos(float(push[v]["half_inter_leg_angle"])) ** 4 for v in speeds]
        ax_ratio.plot(speeds, ratio, color="k", marker="o", label="stance torque / push-off (optima)")
        ax_ratio.plot(speeds, kuo, color="k", linestyle="--", label="Kuo: 4 cos⁴ α")
        ax_ratio.axhline(4, color="0.5", linestyle=":", label="4 (short steps)")
    ax_ratio.set_xlabel("speed v / sqrt(g L)")
    ax_ratio.set_ylabel("work ratio (-)")
    finish(ax_ratio)
    return saved(fig, path)


def scaling_figure(rows: list[dict], path=None):
    """Collision loss against step length at a fixed step frequency (log-log) for both
    strategies, with the fourth-power line through each one's shortest step."""
    fig, ax = new_figure(figsize=(5.5, 4.5), constrained_layout=True)
    for strategy, (colour, marker, label) in STRATEGY_STYLE.items():
        sel = sorted(_converged(rows, strategy), key=lambda r: float(r["step_length"]))
        if not sel:
            continue
        s, loss = _column(sel, "step_length"), _column(sel, "collision_loss")
        ax.loglog(s, loss, color=colour, marker=marker, linestyle="none", label=f"collision loss, {label}")
        ax.loglog(s, loss[0] * (s / s[0]) ** 4, color=colour, linestyle="--", label="∝ s⁴ (Kuo)")
    ax.set_xlabel("step length s / L")
    ax.set_ylabel("collision loss per step / (M g L)")
    finish(ax)
    return saved(fig, path)


def controls_figure(gait, path=None):
    """An optimised gait's torques against the time in the step (one line per actuator and
    step; piecewise constant as optimised) and each step's push-off impulse."""
    fig, ax = new_figure(figsize=(6, 4), constrained_layout=True)
    for k, step in enumerate(gait.steps):
        edges = np.concatenate([[0.0], np.cumsum([h for phase in step.interval_durations for h in phase])])
        for m, (name, torques) in enumerate(step.controls.items()):
            values = np.append(torques, torques[-1])
            ax.step(edges, values, where="post", color=f"C{m}", linestyle=("-", "--")[k % 2],
                    label=f"{name} torque, step {k + 1} ({step.stance_leg} stance)")
        if step.push_off_impulse:
            ax.plot([edges[-1]], [0.0], marker="^", color="k", linestyle="none", markersize=9,
                    label=f"push-off {step.push_off_impulse:.3g} N s, step {k + 1}")
    ax.set_xlabel("time in the step (s)")
    ax.set_ylabel("torque (N m)")
    finish(ax)
    return saved(fig, path)


CASE_STYLE = {"passive prosthesis": ("k", "o"), "powered, free": ("C0", "s"),
              "powered, symmetric step period": ("C2", "^"), "powered, symmetric inter-leg angle": ("C3", "v")}


def amputee_figure(rows: list[dict], path=None):
    """The amputee on level ground against speed, one line per case (the study's first
    person): positive work per step, push-off work per leg, step-period asymmetry and the
    open loop's spectral radius; the other persons as open markers at their speed."""
    fig, axes = new_figure(2, 2, figsize=(11, 8), constrained_layout=True)
    ok = [r for r in rows if str(r.get("converged")) == "True"]
    first = rows[0]["person"] if rows else None
    for case, (colour, marker) in CASE_STYLE.items():
        sel = sorted([r for r in ok if r["case"] == case and r["person"] == first], key=lambda r: float(r["speed"]))
        others = [r for r in ok if r["case"] == case and r["person"] != first]
        if sel:
            v = _column(sel, "speed")
            axes[0, 0].plot(v, _column(sel, "positive_work_per_step"), color=colour, marker=marker, label=case)
            axes[0, 1].plot(v, _column(sel, "push_off_work_physiological"), color=colour, marker=marker,
                            label=f"{case}: physiological leg")
            axes[0, 1].plot(v, _column(sel, "push_off_work_prosthetic"), color=colour, marker=marker,
                            linestyle="--", label=f"{case}: prosthetic leg")
            axes[1, 0].plot(v, 1e3 * _column(sel, "step_period_difference"), color=colour, marker=marker, label=case)
            axes[1, 1].plot(v, _column(sel, "spectral_radius"), color=colour, marker=marker, label=case)
        for r in others:
            axes[0, 0].plot([float(r["speed"])], [float(r["positive_work_per_step"])], color=colour, marker=marker,
                            markerfacecolor="none", linestyle="none", label=f"{case}, {r['person']}")
    if first is not None:
        axes[1, 1].axhline(1, color="0.5", linestyle=":", label="|multiplier| = 1")
    labels = (("positive work per step (J)", f"{first}: positive work; open markers: other persons"),
              ("push-off work per step (J)", "push-off of each leg"),
              ("step period, prosthetic - physiological (ms)", "step-period asymmetry"),
              ("spectral radius (-)", "open-loop stability"))
    for ax, (ylabel, title) in zip(axes.ravel(), labels):
        ax.set_xlabel("speed (m/s)")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=10)
        finish(ax)
    return saved(fig, path)
