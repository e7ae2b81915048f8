"""Figures.  The only module that imports matplotlib (with the Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .orbit import Gait  # noqa: E402
from .simulate import simulate  # noqa: E402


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
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
