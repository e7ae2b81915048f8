"""What every figure shares: one table of the quantities drawn (name, unit, LaTeX
label), one look (font sizes, line widths, leg colours, stable solid / unstable
dashed, markers of special points), new figures outside pyplot (no backend forced
on the user) and atomic saving in the format the suffix names (docs/architecture.md).

Dimensionless quantities have an empty unit and are labelled by name alone; every
other axis label is "name (unit)"."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from gaitopt.base.files import atomic_path
from gaitopt.continuation.branch import SpecialKind
from gaitopt.model.keys import (
    FOOT_KEYS,
    LEG_KEYS,
    PERSON_KEYS,
    PROSTHESIS_KEYS,
    TOP_KEYS,
)


@dataclass(frozen=True)
class Quantity:
    """A quantity drawn on an axis or a colourbar: its key, name in words, SI unit
    ("" when dimensionless) and LaTeX symbol."""

    key: str
    name: str
    unit: str = ""
    latex: str = ""

    @property
    def label(self) -> str:
        """'step period (s)'; a dimensionless quantity by its name alone."""
        return f"{self.name} ({self.unit})" if self.unit else self.name

    @property
    def dimensionless(self) -> bool:
        return not self.unit


_TABLE = (
    # descriptors of a step or gait
    Quantity("step_period", "step period", "s", r"$T$"),
    Quantity("stride_period", "stride period", "s", r"$T_s$"),
    Quantity("interleg_angle", "inter-leg angle", "rad", r"$\alpha$"),
    Quantity("contact_angle", "contact angle", "rad", r"$\delta$"),
    Quantity("step_length", "step length", "m", r"$\ell$"),
    Quantity("velocity", "average velocity", "m/s", r"$\bar v$"),
    Quantity("energy", "mechanical energy", "J", r"$E$"),
    Quantity("spectral_radius", "spectral radius", "", r"$\rho$"),
    Quantity("cost_of_transport", "cost of transport", "", r"$c_t$"),
    Quantity("interleg_difference", "inter-leg angle difference", "rad", r"$\Delta\alpha$"),
    Quantity("period_difference", "step period difference", "s", r"$\Delta T$"),
    Quantity("basin_area", "basin area (fraction of the slice)", "", r"$A_b$"),
    Quantity("hindfoot_length_used", "hindfoot length used", "m", r"$L_h$"),
    Quantity("forefoot_length_used", "forefoot length used", "m", r"$L_f$"),
    Quantity("rollover_arc_used", "roll-over arc length used", "m", r"$L_e$"),
    Quantity("interleg_length", "inter-leg length", "m", r"$L_i$"),
    # parameters continued or swept
    Quantity("slope_deg", "slope", "deg", r"$\phi$"),
    Quantity("mass_ratio", "mass ratio m_H / m", "", r"$\mu$"),
    Quantity("length_ratio", "length ratio b / a", "", r"$\beta$"),
    Quantity("leg_mass_ratio", "leg mass ratio", "", r"$\nu$"),
    Quantity("leg_length_ratio", "leg length ratio", "", r"$\gamma$"),
    Quantity("gamma", "leg length ratio gamma", "", r"$\gamma$"),
    Quantity("rollover_length", "horizontal roll-over length L_h = L_f", "m", r"$L_h = L_f$"),
    Quantity("forefoot_gain", "forefoot gain r_f", "m", r"$r_f$"),
    Quantity("hindfoot_gain", "hindfoot gain r_h", "m", r"$r_h$"),
    Quantity("forefoot_arc", "forefoot arc length", "m", r"$Arc_f$"),
    Quantity("hindfoot_arc", "hindfoot arc length", "m", r"$Arc_h$"),
    Quantity("person.mass", "body mass", "kg", r"$M$"),
    Quantity("person.leg_length", "leg length", "m", r"$L$"),
    Quantity("person.height", "body height", "m", r"$H$"),
    Quantity("prosthesis_mass", "prosthesis mass", "kg", r"$m_p$"),
    Quantity("legs.prosthetic.prosthesis_mass", "prosthesis mass", "kg", r"$m_p$"),
    # states (basin slices, phase planes)
    Quantity("stance_angle", "stance leg angle", "rad", r"$\theta_1$"),
    Quantity("swing_angle", "swing leg angle", "rad", r"$\theta_2$"),
    Quantity("stance_rate", "stance leg angular velocity", "rad/s", r"$\dot\theta_1$"),
    Quantity("swing_rate", "swing leg angular velocity", "rad/s", r"$\dot\theta_2$"),
    Quantity("leg_angle", "leg angle from the slope normal", "rad", r"$\theta$"),
    Quantity("leg_rate", "leg angular velocity", "rad/s", r"$\dot\theta$"),
    # prosthesis and study figures
    Quantity("stance_time", "normalised stance time", "", r"$t / t_s$"),
    Quantity("force_per_weight", "ground reaction force", "body weights", r"$F / (M g)$"),
    Quantity("shank_x", "x, shank frame", "cm", r"$x$"),
    Quantity("shank_y", "y, shank frame", "cm", r"$y$"),
    Quantity("along_slope", "along the slope", "cm", r"$x$"),
    Quantity("normal_to_slope", "normal to the slope", "cm", r"$y$"),
    Quantity("pivots", "pivots e on each roll-over shape", "", r"$e$"),
    Quantity("disk_pivots", "pivots NP on the disk's arc", "", r"$N_P$"),
    Quantity("relative_error", "relative error against exact rolling", "", r"$|\epsilon|$"),
    Quantity("distance_error", "|distance error| after 4 s", "m", r"$|\Delta x|$"),
    Quantity("solve_time", "time to the gait", "s", r"$t$"),
)

QUANTITIES: dict[str, Quantity] = {q.key: q for q in _TABLE}
"""The quantities drawn by the library, by key; any other problem-file key is found in
the key tables of `gaitopt.model.keys` (`quantity`)."""

_KEY_TABLES = (TOP_KEYS, LEG_KEYS, PERSON_KEYS, PROSTHESIS_KEYS, *FOOT_KEYS.values())
_PREFIXES = ("param.", "optimal.")


def _problem_key(name: str):
    """The problem-file key of this last component, from the key tables (or None)."""
    for table in _KEY_TABLES:
        for key in table:
            if key.name == name:
                return key
    return None


def quantity(key: str) -> Quantity:
    """The quantity of a descriptor, parameter or problem-file key (dotted keys such as
    'legs.prosthetic.foot.gain' included; 'param.' and 'optimal.' columns of sweeps too),
    so that no raw key reaches an axis."""
    bare = key
    for prefix in _PREFIXES:
        bare = bare.removeprefix(prefix)
    if bare in QUANTITIES:
        return replace(QUANTITIES[bare], key=key)
    parts = bare.split(".")
    last = parts[-1]
    if parts[0] == "legs" and len(parts) >= 3:        # legs.<leg>.[foot.]<key>
        leg, rest = parts[1], parts[2:]
        base = quantity(rest[-1] if rest[0] == "foot" else ".".join(rest))
        if rest[0] == "foot":    # 'prosthetic foot gain', 'prosthetic forefoot arc length'
            name = f"{leg} {base.name}" if "foot" in base.name else f"{leg} foot {base.name}"
        else:                    # 'prosthetic leg mass'; the prosthesis' keys name it already
            name = base.name if base.name.startswith("prosthesis") else f"{leg} leg {base.name}"
        return Quantity(key, name, base.unit, base.latex)
    if len(parts) > 1 and last in QUANTITIES:          # leg.foot.forefoot_gain, person.<x> not tabled
        return replace(QUANTITIES[last], key=key)
    found = _problem_key(last)
    name = last.removesuffix("_deg").replace("_", " ")
    name = " ".join("centre of mass" if word == "com" else word for word in name.split())
    if parts[0] == "person" and len(parts) == 2:
        name = f"body {name}" if last in ("mass", "height") else name
    if parts[0] == "leg" and len(parts) >= 2:          # leg.inertia, leg.foot.gain
        what = "foot" if parts[1] == "foot" else "leg"
        name = name if what in name else f"{what} {name}"
    if found is not None:
        return Quantity(key, name, found.unit)
    return Quantity(key, name, "deg" if last.endswith("_deg") else "")


def axis_label(key: str) -> str:
    """'step period (s)' for a descriptor or parameter key."""
    return quantity(key).label


def latex_label(key: str) -> str:
    """The LaTeX form, e.g. '$T$ (s)', for papers typeset with usetex or mathtext."""
    q = quantity(key)
    symbol = q.latex or q.name
    return f"{symbol} ({q.unit})" if q.unit else symbol


# ---------------------------------------------------------------------------
# The shared look
# ---------------------------------------------------------------------------

FONT_SIZE = 9          # axis labels
TICK_SIZE = 8
TITLE_SIZE = 9
LEGEND_SIZE = 7
LINE_WIDTH = 1.6       # stable or continuous parts
THIN_WIDTH = 1.0       # unstable parts, swing legs
JUMP_WIDTH = 0.8       # heel-strike jumps
GRID = {"lw": 0.3}

STABLE = {"ls": "-", "lw": LINE_WIDTH}
UNSTABLE = {"ls": "--", "lw": THIN_WIDTH}
HEEL_STRIKE = {"ls": ":", "lw": JUMP_WIDTH, "color": "0.45", "marker": ".", "ms": 3}
"""A heel strike's jump of the angular velocities: its own thin dotted segment."""

LEG_COLOURS = {"physiological": "tab:blue", "prosthetic": "tab:orange"}
CYCLE = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink",
         "tab:olive", "tab:cyan", "tab:grey")


def leg_colour(name: str, index: int = 0) -> str:
    """The colour of a leg: physiological blue, prosthetic orange, others by position."""
    return LEG_COLOURS.get(name, CYCLE[index % len(CYCLE)])


@dataclass(frozen=True)
class Marker:
    """How a special point is marked and named."""

    marker: str
    name: str
    short: str


SPECIAL_MARKERS = {
    SpecialKind.PERIOD_DOUBLING: Marker("o", "period doubling", "PD"),
    SpecialKind.FOLD: Marker("s", "fold", "F"),
    SpecialKind.NEIMARK_SACKER: Marker("D", "Neimark-Sacker", "NS"),
    SpecialKind.BORDER_COLLISION: Marker("X", "border collision", "BC"),
}
"""Markers of the bifurcations drawn on branches; other special points are not drawn."""


def special_kind(text: str) -> SpecialKind | None:
    """The bifurcation a CSV 'special' cell names (its SpecialKind values in words), if any."""
    for kind in SPECIAL_MARKERS:
        if kind.value in str(text):
            return kind
    return None


SPECIAL_STAGGER = 3
"""Heights at which the annotations of successive special points are placed, so that the
labels of a cascade of close points stay apart (each attached to its own marker)."""


def special_marker(ax, kind: SpecialKind, x: float, y: float, parameter: str | None = None,
                   annotate: bool = True, tag: str | None = None) -> None:
    """Mark a special point, annotated with its tag (the name `continue --restart --point`
    takes, e.g. 'PD1'; else the kind's letters) and its parameter value: 'PD1 3.08 deg'.

    The annotation is attached to its own marker (its `xy` is the marker's position),
    just above and to the right of it; successive annotations are staggered upwards,
    the raised ones with a thin arrow to their marker."""
    m = SPECIAL_MARKERS[kind]
    line, = ax.plot([x], [y], m.marker, color="k", mfc="none", ms=6, zorder=5)
    explained_by(line, m.name)
    if annotate:
        unit = quantity(parameter).unit if parameter else ""
        level = sum(1 for t in ax.texts if t.get_gid() == "special") % SPECIAL_STAGGER
        arrow = {"arrowprops": {"arrowstyle": "-", "lw": 0.5, "color": "0.3", "shrinkA": 0, "shrinkB": 3}} \
            if level else {}
        text = ax.annotate(f"{tag or m.short} {x:.3g}" + (f" {unit}" if unit else ""), (x, y),
                           xytext=(4 + 2 * level, 4 + 11 * level), textcoords="offset points",
                           fontsize=LEGEND_SIZE - 1, ha="left", va="bottom", **arrow)
        text.set_gid("special")


def special_labels_inside(ax) -> None:
    """Special-point labels of markers in the right quarter of the panel written to the
    marker's left, so that they stay inside it (to the right they ran into the next panel)."""
    low, high = ax.get_xlim()
    for text in ax.texts:
        if text.get_gid() != "special" or high == low:
            continue
        if (text.xy[0] - low) / (high - low) > 0.75 and text.get_ha() == "left":
            dx, dy = text.xyann
            text.set_ha("right")
            text.xyann = (-dx, dy)


def stability_handles(kinds=()) -> list[Line2D]:
    """Legend proxies: 'stable' solid, 'unstable' dashed and one per special-point kind drawn."""
    handles = [Line2D([], [], color="k", label="stable", **STABLE),
               Line2D([], [], color="k", label="unstable", **UNSTABLE)]
    for kind in SPECIAL_MARKERS:
        if kind in kinds:
            m = SPECIAL_MARKERS[kind]
            handles.append(Line2D([], [], ls="none", marker=m.marker, color="k", mfc="none", label=m.name))
    return handles


def heel_strike_handle() -> Line2D:
    """Legend proxy of the heel-strike jumps."""
    return Line2D([], [], label="heel strike", **HEEL_STRIKE)


def explained_by(line: Line2D, entry: str) -> Line2D:
    """Mark a drawn line as explained by the legend entry `entry` (e.g. a proxy 'unstable'):
    one entry for many lines (tests/plots check that every drawn line is explained)."""
    line.set_gid(entry)
    return line


def one_entry_per_label(ax) -> None:
    """One legend entry per label: a line whose label was met before is explained by the
    first (e.g. a curve label met again on a later branch)."""
    seen = set()
    for line in ax.get_lines():
        text = line.get_label()
        if text.startswith("_"):
            continue
        if text in seen:
            explained_by(line, text)
            line.set_label("_" + text)
        seen.add(text)


def proxy(line: Line2D) -> Line2D:
    """Mark a handle as a legend proxy (no data; tests/plots check every drawn line is in a legend)."""
    line.set_gid("proxy")
    return line


def finish(ax, legend: bool = True, **legend_options) -> None:
    """Grid, tick sizes and a legend of every labelled line."""
    ax.grid(True, **GRID)
    ax.tick_params(labelsize=TICK_SIZE)
    special_labels_inside(ax)
    ax.xaxis.label.set_fontsize(FONT_SIZE)
    ax.yaxis.label.set_fontsize(FONT_SIZE)
    if legend:
        handles, _ = ax.get_legend_handles_labels()
        # the heel-strike and reference entries after the curves they explain
        handles.sort(key=lambda h: h.get_label() == "heel strike")
        extra = legend_options.pop("extra", [])
        if handles or extra:
            ax.legend(handles=handles + list(extra), fontsize=LEGEND_SIZE, **legend_options)


def snap(values, centre: float, tol: float = 1e-12) -> np.ndarray:
    """Values within `tol` of the symmetric value shown as that value: differences of
    1e-15 are the solver's rounding, not asymmetry."""
    values = np.asarray(values, dtype=float)
    return np.where(np.abs(values - centre) <= tol, centre, values)


# ---------------------------------------------------------------------------
# Figures and files
# ---------------------------------------------------------------------------

FIGURE_KEYWORDS = ("figsize", "dpi", "constrained_layout", "layout")
PNG_DPI = 300


def new_figure(nrows: int = 1, ncols: int = 1, **options):
    """A figure and its axes, as `plt.subplots` returns them, but not registered with
    pyplot: no backend is chosen for the user (a notebook keeps its own) and no
    window opens (matplotlib.figure.Figure)."""
    fig = Figure(**{k: options.pop(k) for k in FIGURE_KEYWORDS if k in options})
    return fig, fig.subplots(nrows, ncols, **options)


def figure_and_axes(ax=None, **options):
    """The given axes and their figure, or a new figure with one axes."""
    if ax is not None:
        return ax.figure, ax
    options.setdefault("constrained_layout", True)
    return new_figure(**options)


def grid_shape(count: int, columns: int = 3) -> tuple[int, int]:
    """Rows and columns of a readable grid of `count` panels (at most `columns` wide)."""
    cols = max(1, min(columns, count))
    return -(-max(count, 1) // cols), cols


def panel_grid(count: int, panel_size: tuple[float, float], fig=None, columns: int = 3,
               extra_width: float = 0.0, **subplot_options):
    """(figure, the first `count` axes) of a `grid_shape` grid of panels of `panel_size`
    inches (plus `extra_width` for a colourbar), drawn into `fig` if given; the panels
    beyond `count` are hidden."""
    rows, cols = grid_shape(count, columns)
    if fig is None:
        fig = Figure(figsize=(panel_size[0] * cols + extra_width, panel_size[1] * rows), constrained_layout=True)
    axes = fig.subplots(rows, cols, squeeze=False, **subplot_options).ravel()
    for ax in axes[count:]:
        ax.set_visible(False)
    return fig, axes[:count]


def save_figure(fig, path) -> Path:
    """Write a figure atomically in the format its suffix names: PNG at 300 dpi, PDF or
    SVG as vector graphics."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=PNG_DPI, format=path.suffix.lstrip(".").lower() or "png")
    return path


def saved(fig, path=None):
    """The figure, written to `path` first if one is given (every plot function's ending)."""
    if path is not None:
        save_figure(fig, path)
    return fig
