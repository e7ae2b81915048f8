"""What every figure shares: new figures outside pyplot (no backend forced on
the user), atomic saving in the format the suffix names, and axis labels with
units (docs/architecture.md)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from gaitopt.base.files import atomic_path

FIGURE_KEYWORDS = ("figsize", "dpi", "constrained_layout", "layout")


def new_figure(nrows: int = 1, ncols: int = 1, **options):
    """A figure and its axes, as `plt.subplots` returns them, but not registered with
    pyplot: no backend is chosen for the user (a notebook keeps its own) and no
    window opens (matplotlib.figure.Figure)."""
    fig = Figure(**{k: options.pop(k) for k in FIGURE_KEYWORDS if k in options})
    return fig, fig.subplots(nrows, ncols, **options)


def save_figure(fig, path) -> Path:
    """Write a figure atomically in the format its suffix names (PNG, PDF, SVG)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format=path.suffix.lstrip(".").lower() or "png")
    return path


UNITS = {"step_period": "s", "interleg_angle": "rad", "contact_angle": "rad", "step_length": "m",
         "velocity": "m/s", "energy": "J", "spectral_radius": "", "basin_area": "",
         "interleg_difference": "rad", "period_difference": "s", "person.mass": "kg",
         "person.leg_length": "m", "legs.prosthetic.prosthesis_mass": "kg"}
"""Units of the descriptors drawn on axes (labels: the name and the unit)."""


def axis_label(name: str) -> str:
    """'step period (s)' for a descriptor or parameter key."""
    unit = UNITS.get(name, "deg" if name.endswith("_deg") else "")
    text = name.removesuffix("_deg").replace("_", " ")
    return f"{text} ({unit})" if unit else text
