"""Figures of a sweep's results: optimal gains over the population and maps of
asymmetry and stability over the varied keys, one panel per value of a third varied
key (docs/theory/sweeps.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.colors import Normalize, TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from gaitopt.plots.style import (
    CYCLE,
    TITLE_SIZE,
    axis_label,
    explained_by,
    finish,
    new_figure,
    panel_grid,
    proxy,
    quantity,
    save_figure,
    saved,
    snap,
)

GAIN = "optimal.legs.prosthetic.foot.gain"
PROSTHESIS_MASS = "param.legs.prosthetic.prosthesis_mass"

SYMMETRIC = {"interleg_difference": 0.0, "period_difference": 0.0, "spectral_radius": 1.0}
"""The value each map is centred on: no asymmetry, and the stability boundary."""
MAP_DESCRIPTORS = ("interleg_difference", "period_difference", "basin_area", "spectral_radius")
SNAP_TOLERANCE = 1e-12
"""Values this close to the symmetric value are drawn as it (solver rounding, not asymmetry)."""
MAX_FACETS = 8
"""A third varied key with more values than this is faceted by ranges of it (terciles)."""


def varied_keys(rows: list[dict]) -> list[str]:
    """The numeric 'param.' columns of a sweep's rows (its varied keys, the index left out)."""
    return [k for k in rows[0] if k.startswith("param.") and k != "param.person"
            and isinstance(rows[0][k], (int, float)) and not isinstance(rows[0][k], bool)]


def sweep_figures(rows: list[dict], out) -> list[Path]:
    """`gaitopt sweep-report`: for a symmetrize sweep over a population, the optimal
    prosthetic gain against body mass and leg length, one colour per prosthesis mass;
    for one varied key, each descriptor against it; for two or more, each descriptor as
    a map over two of them, one panel per value of a third.  Returns the files written."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    if any(GAIN in r for r in rows) and any("param.person.mass" in r for r in rows):
        written.append(save_figure(optimal_gain_figure(rows), out / "optimal_gain_population.png"))
    params = varied_keys(rows)
    if len(params) == 1:
        fig = descriptor_figure(rows, params[0])
        if fig is not None:
            written.append(save_figure(fig, out / f"descriptors_vs_{params[0][6:]}.png"))
    if len(params) >= 2:
        written += map_figures(rows, params, out)
    return written


def optimal_gain_figure(rows: list[dict], path=None, *, axes=None) -> Figure:
    """The optimal prosthetic gain against body mass and leg length, one colour per
    prosthesis mass (filled: stable stride; hollow: unstable; crosses along 0: no symmetric
    gait within the bounds).  Draws into `axes` (two axes) if given; returns the figure."""
    if axes is None:
        fig, axes = new_figure(1, 2, figsize=(11, 4.2), constrained_layout=True)
    fig = axes[0].figure
    masses = sorted({r.get(PROSTHESIS_MASS) for r in rows}, key=lambda v: (v is None, v))
    for ax, x_key in zip(axes, ("param.person.mass", "param.person.leg_length")):
        any_failed = False
        for colour, mass in zip(CYCLE, masses):
            part = [r for r in rows if r.get(PROSTHESIS_MASS) == mass]
            ok = [r for r in part if r["status"] == "converged" and r.get(GAIN) is not None]
            stable = [r for r in ok if r.get("stable")]
            unstable = [r for r in ok if not r.get("stable")]
            failed = [r for r in part if r["status"] != "converged"]
            label = f"prosthesis {mass:g} kg" if mass is not None else "all"
            ax.plot([r[x_key] for r in stable], [r[GAIN] for r in stable], "o", color=colour, ms=4,
                    label=f"{label} ({len(ok)} of {len(part)} found)")
            explained_by(ax.plot([r[x_key] for r in unstable], [r[GAIN] for r in unstable], "o", mfc="none",
                                 color=colour, ms=4)[0], "unstable stride (hollow)")
            if failed:  # along the bottom: no symmetric gait within the bounds
                any_failed = True
                explained_by(ax.plot([r[x_key] for r in failed], [0.0] * len(failed), "x", color=colour,
                                     ms=4)[0], "no symmetric gait (at 0)")
        extra = [proxy(Line2D([], [], ls="none", marker="o", color="k", ms=4, label="stable stride (filled)")),
                 proxy(Line2D([], [], ls="none", marker="o", mfc="none", color="k", ms=4,
                              label="unstable stride (hollow)"))]
        if any_failed:
            extra.append(proxy(Line2D([], [], ls="none", marker="x", color="k", ms=4,
                                      label="no symmetric gait (at 0)")))
        ax.set_xlabel(axis_label(x_key))
        ax.set_ylabel(f"{axis_label(GAIN)[:-4]} for inter-leg symmetry (m)")
        ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
        finish(ax, extra=extra)
    return saved(fig, path)


def descriptor_figure(rows: list[dict], param: str, path=None, *, fig=None) -> Figure | None:
    """Each descriptor against the one varied key, one panel each (None: no descriptor in
    the rows).  Draws into `fig` if given; returns the figure, written to `path` if given."""
    descriptors = [d for d in ("step_period", "spectral_radius", "interleg_difference", "period_difference",
                               "basin_area") if any(r.get(d) is not None for r in rows)]
    if not descriptors:
        return None
    if fig is None:
        fig = Figure(figsize=(6.4, 2.2 * len(descriptors) + 0.6), constrained_layout=True)
    axes = fig.subplots(len(descriptors), 1, sharex=True, squeeze=False)
    ok = sorted((r for r in rows if r.get("status") == "converged"), key=lambda r: r[param])
    failed = [r for r in rows if r.get("status") != "converged"]
    for ax, descriptor in zip(axes[:, 0], descriptors):
        points = [r for r in ok if r.get(descriptor) is not None]
        values = [r[descriptor] for r in points]
        if descriptor in SYMMETRIC:
            values = snap(values, SYMMETRIC[descriptor])
        ax.plot([r[param] for r in points], values, "o-", ms=3, label=quantity(descriptor).name)
        if failed:    # no value to draw: ticks along the axis
            ax.plot([r[param] for r in failed], [ax.get_ylim()[0]] * len(failed), "x", color="k",
                    label=f"no result ({len(failed)})")
        ax.set_ylabel(axis_label(descriptor))
        finish(ax)
    axes[-1, 0].set_xlabel(axis_label(param))
    return saved(fig, path)


def _facets(rows: list[dict], key: str | None) -> list[tuple[str, list[dict]]]:
    """(title, rows) per value of the facet key, or per tercile when it has many values."""
    if key is None:
        return [("", rows)]
    q = quantity(key)
    unit = f" {q.unit}" if q.unit else ""
    values = sorted({r[key] for r in rows if r.get(key) is not None})
    if len(values) <= MAX_FACETS:
        return [(f"{q.name} {v:g}{unit}", [r for r in rows if r.get(key) == v]) for v in values]
    edges = np.quantile(values, [0, 1 / 3, 2 / 3, 1])
    out = []
    for i, (low, high) in enumerate(zip(edges, edges[1:])):
        part = [r for r in rows if r.get(key) is not None and (low <= r[key] < high or (i == 2 and r[key] == high))]
        out.append((f"{q.name} {low:.3g}-{high:.3g}{unit}", part))
    return out


def _norm(values, descriptor: str):
    """Diverging about the symmetric value (white there), sequential otherwise."""
    values = np.asarray(values, float)
    if descriptor not in SYMMETRIC:
        return Normalize(np.nanmin(values), np.nanmax(values)), "viridis"
    centre = SYMMETRIC[descriptor]
    spread = np.nanmax(np.abs(values - centre))
    if spread == 0:      # every point symmetric: one colour, the centre's, on any range about it
        return Normalize(centre - 1, centre + 1), "RdBu_r"
    low, high = min(np.nanmin(values), centre - 1e-3 * spread), max(np.nanmax(values), centre + 1e-3 * spread)
    return TwoSlopeNorm(centre, low, high), "RdBu_r"


def map_figure(rows: list[dict], descriptor: str, params: list[str], path=None, *, fig=None,
               columns: int = 3) -> Figure:
    """One descriptor as colour over two varied keys (`params[0]`, `params[1]`), one panel
    per value of a third (`params[2]`, if given); values within 1e-12 of the symmetric value
    shown as it, a diverging colormap centred on it, the spectral radius' contour at 1
    (the stability boundary).  Draws into `fig` if given; returns the figure."""
    x_key, y_key = params[0], params[1]
    facets = _facets(rows, params[2] if len(params) > 2 else None)
    fig, axes = panel_grid(len(facets), (4.4, 3.8), fig, columns, extra_width=1.2, sharex=True, sharey=True)
    ok_all = [r for r in rows if r.get("status") == "converged" and r.get(descriptor) is not None]
    centre = SYMMETRIC.get(descriptor)
    shown_all = snap([r[descriptor] for r in ok_all], centre, SNAP_TOLERANCE) if centre is not None else [r[descriptor] for r in ok_all]
    norm, cmap = _norm(shown_all, descriptor)
    points = None
    for ax, (title, part) in zip(axes, facets):
        ok = [r for r in part if r.get("status") == "converged" and r.get(descriptor) is not None]
        values = [r[descriptor] for r in ok]
        values = snap(values, centre, SNAP_TOLERANCE) if centre is not None else np.asarray(values, float)
        x, y = np.array([r[x_key] for r in ok], float), np.array([r[y_key] for r in ok], float)
        points = ax.scatter(x, y, c=values, s=14, cmap=cmap, norm=norm, edgecolors="0.4", linewidths=0.2)
        extra = []
        if descriptor == "spectral_radius" and _contour(ax, x, y, values, 1.0):
            extra.append(proxy(Line2D([], [], color="k", lw=1.2, label="spectral radius 1 (stability boundary)")))
        failed = [r for r in part if r.get("status") != "converged"]
        if failed:
            ax.plot([r[x_key] for r in failed], [r[y_key] for r in failed], "x", color="k", ms=4,
                    label=f"no result ({len(failed)})")
        ax.set_title(title, fontsize=TITLE_SIZE)
        ax.set_xlabel(axis_label(x_key))
        ax.set_ylabel(axis_label(y_key))
        finish(ax, extra=extra, loc="best")
    if points is not None:
        bar = fig.colorbar(points, ax=list(axes[:len(facets)]), label=axis_label(descriptor))
        if centre is not None and len(shown_all) and np.all(np.asarray(shown_all) == centre):
            bar.set_ticks([centre])
            unit = quantity(descriptor).unit
            fig.suptitle(f"every point at the symmetric value {centre:g}{' ' + unit if unit else ''} "
                         f"(within {SNAP_TOLERANCE:g})", fontsize=TITLE_SIZE)
    if len(params) > 3:
        fig.suptitle("other varied keys (" + ", ".join(quantity(k).name for k in params[3:]) + ") overplotted",
                     fontsize=TITLE_SIZE)
    return saved(fig, path)


def _contour(ax, x, y, values, level: float) -> bool:
    """A contour of scattered values at `level` (tricontour), if the values cross it."""
    finite = np.isfinite(values)
    x, y, values = x[finite], y[finite], values[finite]
    if len(values) < 3 or not (values.min() < level < values.max()):
        return False
    try:
        contour = ax.tricontour(x, y, values, levels=[level], colors="k", linewidths=1.2)
    except (ValueError, RuntimeError):   # collinear or too few distinct points: no triangulation
        return False
    contour.set_gid("proxy")
    return True


def map_figures(rows: list[dict], params: list[str], out: Path) -> list[Path]:
    """Each descriptor's map (`map_figure`) written to out/map_<descriptor>.png; the facet key
    is the varied key with the fewest values, the maps are over the first two others."""
    if len(params) > 2:
        facet = min(params, key=lambda k: len({r.get(k) for r in rows}))
        params = [k for k in params if k != facet][:2] + [facet] + [k for k in params if k != facet][2:]
    written = []
    for descriptor in MAP_DESCRIPTORS:
        if not any(r.get("status") == "converged" and r.get(descriptor) is not None for r in rows):
            continue
        written.append(save_figure(map_figure(rows, descriptor, params), Path(out) / f"map_{descriptor}.png"))
    return written
