"""Figures of a sweep's results: optimal gains over the population and maps of
asymmetry and stability over the varied keys (docs/theory/sweeps.md)."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

from gaitopt.plots.style import axis_label, new_figure, save_figure


def sweep_figures(rows: list[dict], out) -> list[Path]:
    """`gaitopt sweep-report`: for a symmetrize sweep over a population, the optimal
    prosthetic gain against body mass and leg length, one colour per prosthesis mass
    (filled: stable stride; hollow: unstable; crosses: no symmetric gait); for any
    sweep, each result column against each varied parameter is in the CSV beside."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    if any(GAIN in r for r in rows) and any("param.person.mass" in r for r in rows):
        written.append(optimal_gain_figure(rows, out / "optimal_gain_population.png"))
    # Maps: each descriptor over the first two varied parameters, one point per row.
    params = [k for k in rows[0] if k.startswith("param.") and isinstance(rows[0][k], (int, float))
              and k != "param.person"]
    if len(params) == 1:   # one varied parameter: the descriptors against it
        written += descriptor_figure(rows, params[0], out)
    if len(params) >= 2:
        written += map_figures(rows, params[:2], out)
    return written


GAIN = "optimal.legs.prosthetic.foot.gain"


def optimal_gain_figure(rows: list[dict], path) -> Path:
    """The optimal prosthetic gain against body mass and leg length, one colour per
    prosthesis mass (filled: stable stride; hollow: unstable; crosses: none)."""
    fig, axes = new_figure(1, 2, figsize=(11, 4.2), constrained_layout=True)
    masses = sorted({r.get("param.legs.prosthetic.prosthesis_mass") for r in rows}, key=lambda v: (v is None, v))
    colours = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, x_key, x_label, scale in ((axes[0], "param.person.mass", "body mass (kg)", 1.0),
                                      (axes[1], "param.person.leg_length", "leg length (cm)", 100.0)):
        for colour, mass in zip(colours, masses):
            part = [r for r in rows if r.get("param.legs.prosthetic.prosthesis_mass") == mass]
            ok = [r for r in part if r["status"] == "converged" and r.get(GAIN) is not None]
            stable = [r for r in ok if r.get("stable")]
            unstable = [r for r in ok if not r.get("stable")]
            failed = [r for r in part if r["status"] != "converged"]
            label = f"prosthesis {mass:g} kg" if mass is not None else "all"
            ax.plot([r[x_key] * scale for r in stable], [r[GAIN] for r in stable], "o", color=colour, ms=4,
                    label=f"{label} ({len(ok)} of {len(part)})")
            ax.plot([r[x_key] * scale for r in unstable], [r[GAIN] for r in unstable], "o", mfc="none",
                    color=colour, ms=4)
            if failed:  # along the bottom: no symmetric gait within the bounds
                ax.plot([r[x_key] * scale for r in failed], [0.0] * len(failed), "x", color=colour, ms=4)
        ax.set_xlabel(x_label)
        ax.set_ylabel("prosthetic gain for inter-leg symmetry (m)\n(crosses at 0: none in the bounds)")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7)
    return save_figure(fig, path)


def descriptor_figure(rows: list[dict], param: str, out: Path) -> list[Path]:
    """Each descriptor against the one varied parameter."""
    written = []
    descriptors = [d for d in ("step_period", "spectral_radius", "interleg_difference", "period_difference",
                               "basin_area") if any(r.get(d) is not None for r in rows)]
    if descriptors:
        fig, axes = new_figure(len(descriptors), 1, figsize=(6.4, 2.2 * len(descriptors) + 0.6),
                               sharex=True, constrained_layout=True, squeeze=False)
        ok = sorted((r for r in rows if r.get("status") == "converged"), key=lambda r: r[param])
        failed = [r for r in rows if r.get("status") != "converged"]
        for ax, descriptor in zip(axes[:, 0], descriptors):
            points = [r for r in ok if r.get(descriptor) is not None]
            ax.plot([r[param] for r in points], [r[descriptor] for r in points], "o-", ms=3,
                    label=descriptor.replace("_", " "))
            if failed:
                ax.plot([r[param] for r in failed], [np.nan] * len(failed), "x", color="k",
                        label=f"no result ({len(failed)})")
            ax.set_ylabel(axis_label(descriptor))
            ax.grid(True, lw=0.3)
            ax.legend(fontsize=7)
        axes[-1, 0].set_xlabel(axis_label(param[6:]))
        written.append(save_figure(fig, out / f"descriptors_vs_{param[6:]}.png"))
    return written


def map_figures(rows: list[dict], params: list[str], out: Path) -> list[Path]:
    """Each descriptor as colour over the first two varied parameters."""
    written = []
    for descriptor in ("interleg_difference", "period_difference", "basin_area", "spectral_radius"):
        ok = [r for r in rows if r.get("status") == "converged" and r.get(descriptor) is not None]
        if not ok:
            continue
        fig, ax = new_figure(figsize=(6, 4.6), constrained_layout=True)
        points = ax.scatter([r[params[0]] for r in ok], [r[params[1]] for r in ok],
                            c=[r[descriptor] for r in ok], s=14, cmap="viridis")
        failed = [r for r in rows if r.get("status") != "converged"]
        ax.plot([r[params[0]] for r in failed], [r[params[1]] for r in failed], "x", color="k", ms=4,
                label=f"no result ({len(failed)})")
        fig.colorbar(points, ax=ax, label=axis_label(descriptor))
        ax.set_xlabel(axis_label(params[0][6:]))
        ax.set_ylabel(axis_label(params[1][6:]))
        ax.legend(fontsize=7)
        ax.grid(True, lw=0.3)
        written.append(save_figure(fig, out / f"map_{descriptor}.png"))
    return written
