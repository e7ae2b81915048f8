"""One figure style for every plot (gaitopt.plots.style): every axis of every figure the
library draws names its quantity with a unit (or is a dimensionless quantity of the
table), every drawn line is explained by a legend, bars start at zero, `ax=` / `axes=` /
`fig=` draw into what is given and return its figure, the suffix picks the format, heel
strikes are never part of a continuous line, sweep maps are faceted and centred."""

import inspect
import re
from types import SimpleNamespace as NS

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from matplotlib.container import BarContainer
from matplotlib.figure import Figure

from gaitopt.amputee.asymmetry import Asymmetry
from gaitopt.continuation.branch import SpecialKind
from gaitopt.model.keys import (
    FOOT_KEYS,
    LEG_KEYS,
    PERSON_KEYS,
    PROSTHESIS_KEYS,
    TOP_KEYS,
)
from gaitopt.periodic.basins import Basin
from gaitopt.plots import asymmetry, branches, gaits, prosthesis, style, sweeps, walker
from gaitopt.plots.style import (
    PNG_DPI,
    QUANTITIES,
    axis_label,
    quantity,
    save_figure,
    snap,
)
from gaitopt.studies import chapter3, figures

DIMENSIONLESS = {q.label for q in QUANTITIES.values() if q.dimensionless}
UNIT = re.compile(r"\([^()]+\)$")
SYMBOL = re.compile(r"\b[A-Za-z]_[A-Za-z]+\b")
"""A symbol with a subscript in a name ('forefoot gain r_f'): the thesis' notation, not a raw key."""


def raw(name: str) -> bool:
    """Whether a name still looks like a key (underscores or dots outside symbols)."""
    bare = SYMBOL.sub("", name)
    return "_" in bare or "." in bare


def documented(label: str) -> bool:
    """'name (unit)', or a dimensionless quantity of the table."""
    return bool(UNIT.search(label.strip())) or label in DIMENSIONLESS


def legend_texts(fig) -> set:
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    return {t.get_text() for legend in legends for t in legend.get_texts()}


def _has_data(line) -> bool:
    x, y = (np.asarray(v, dtype=float) for v in line.get_data())
    return bool(np.any(np.isfinite(x) & np.isfinite(y)))


def check_style(fig) -> None:
    """The style guide's "Figures" line, on one figure."""
    texts = legend_texts(fig)
    for ax in fig.axes:
        if not ax.get_visible():
            continue
        if getattr(ax, "_colorbar", None) is not None:      # a colourbar: its label has the unit
            label = ax.get_ylabel() or ax.get_xlabel()
            assert documented(label), f"colourbar label {label!r}"
            continue
        bars = any(isinstance(c, BarContainer) for c in ax.containers)
        for axis, shared in (("x", ax.get_shared_x_axes()), ("y", ax.get_shared_y_axes())):
            if axis == "x" and bars:      # categories named by their tick labels
                assert [t.get_text() for t in ax.get_xticklabels()]
                continue
            labels = [getattr(a, f"get_{axis}label")() for a in shared.get_siblings(ax)]
            assert any(labels), f"no {axis} label on {ax.get_title()!r}"
            assert all(documented(label) for label in labels if label), labels
        for line in ax.get_lines():
            if not _has_data(line):
                continue
            explained = line.get_label() in texts or line.get_gid() in texts or line.get_gid() == "proxy"
            assert explained, f"line {line.get_label()!r} (gid {line.get_gid()!r}) on {ax.get_title()!r}"
        for container in ax.containers:
            if isinstance(container, BarContainer):
                assert ax.get_ylim()[0] <= 0 <= ax.get_ylim()[1]
                assert all(bar.get_y() == 0 for bar in container)


# ---------------------------------------------------------------------------
# The table of quantities
# ---------------------------------------------------------------------------

PROBLEM_KEYS = ([(k.name, k) for k in TOP_KEYS] + [(f"person.{k.name}", k) for k in PERSON_KEYS]
                + [(f"leg.{k.name}", k) for k in LEG_KEYS]
                + [(f"leg.foot.{k.name}", k) for keys in FOOT_KEYS.values() for k in keys])
NUMERIC_KEYS = [(path, key) for path, key in PROBLEM_KEYS if key.type is not str]


@pytest.mark.parametrize("key", ["step_period", "interleg_angle", "velocity", "energy", "spectral_radius",
                                 "cost_of_transport", "interleg_difference", "period_difference", "basin_area",
                                 "slope_deg", "person.mass", "person.leg_length", "legs.prosthetic.foot.gain",
                                 "legs.prosthetic.foot.forefoot_arc", "legs.prosthetic.prosthesis_mass",
                                 "mass_ratio", "length_ratio"])
def test_every_drawn_quantity_has_a_readable_label(key):
    """No raw key reaches an axis: no underscores or dots, a unit or a documented
    dimensionless quantity."""
    label = axis_label(key)
    assert not raw(label.split(" (")[0]), label
    assert documented(label), label


@pytest.mark.parametrize("path, key", NUMERIC_KEYS, ids=[p for p, _ in NUMERIC_KEYS])
def test_any_problem_key_takes_the_key_tables_unit(path, key):
    """Any numeric problem-file key can be an axis (a continuation's or sweep's parameter):
    its label is readable and its unit that of gaitopt.model.keys."""
    q = quantity(path)
    assert q.unit == key.unit
    assert not raw(q.name), q.name


@given(st.sampled_from(["physiological", "prosthetic", "left", "right"]),
       st.sampled_from([k for k in LEG_KEYS + PROSTHESIS_KEYS] + [k for keys in FOOT_KEYS.values() for k in keys]),
       st.sampled_from(["", "param.", "optimal."]))
def test_leg_keys_take_the_key_tables_unit_and_the_legs_name(leg, key, prefix):
    foot = any(key in keys for keys in FOOT_KEYS.values())
    full = f"{prefix}legs.{leg}.{'foot.' if foot else ''}{key.name}"
    q = quantity(full)
    assert q.unit == key.unit
    assert not raw(q.name) and (leg in q.name or q.name.startswith("prosthesis"))


def test_named_quantities_of_the_brief():
    assert axis_label("step_period") == "step period (s)"
    assert axis_label("param.slope_deg") == "slope (deg)"
    assert axis_label("param.person.mass") == "body mass (kg)"
    assert axis_label("optimal.legs.prosthetic.foot.gain") == "prosthetic foot gain (m)"
    assert quantity("spectral_radius").dimensionless


@given(st.lists(st.floats(-1e-9, 1e-9, allow_nan=False), min_size=1, max_size=20), st.sampled_from([0.0, 1.0]))
def test_snap_moves_only_rounding_to_the_symmetric_value(values, centre):
    values = np.asarray(values) + centre
    shown = snap(values, centre, 1e-12)
    near = np.abs(values - centre) <= 1e-12
    assert np.all(shown[near] == centre) and np.all(shown[~near] == values[~near])


# ---------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------

@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG"), (".pdf", b"%PDF"), (".svg", b"<?xml")])
def test_the_suffix_picks_the_format(tmp_path, suffix, magic):
    fig = Figure(figsize=(2, 1.5))
    fig.add_subplot().plot([0, 1], [0, 1])
    path = save_figure(fig, tmp_path / f"figure{suffix}")
    data = path.read_bytes()
    assert data.startswith(magic)
    if suffix == ".svg":
        assert b"<svg" in data[:2000]
    if suffix == ".pdf":        # vector: no raster image of the plot
        assert b"/Subtype /Image" not in data


def test_png_is_300_dpi(tmp_path):
    from PIL import Image

    fig = Figure(figsize=(2, 1.5))
    fig.add_subplot().plot([0, 1], [0, 1])
    with Image.open(save_figure(fig, tmp_path / "figure.png")) as image:
        assert image.size == (2 * PNG_DPI, int(1.5 * PNG_DPI))
        assert image.info["dpi"] == pytest.approx((PNG_DPI, PNG_DPI), abs=0.5)


# ---------------------------------------------------------------------------
# Gaits: phase planes and basins
# ---------------------------------------------------------------------------

def test_phase_plane_draws_into_the_axes_given(goswami_gait_plots):
    fig = Figure()
    ax = fig.add_subplot()
    assert gaits.phase_plane(goswami_gait_plots, ax=ax) is fig
    assert ax.get_lines()
    check_style(fig)


@pytest.mark.parametrize("which", ["goswami_gait_plots", "stride"])
def test_a_heel_strike_is_never_joined_to_a_continuous_segment(request, which):
    """The jump of the rates at heel strike is its own two-point dotted segment (angle
    kept, rate changed); no continuous line contains a step as large as the smallest jump."""
    gait = request.getfixturevalue(which)
    fig = gaits.phase_plane(gait)
    check_style(fig)
    lines = fig.axes[0].get_lines()
    jumps = [line for line in lines if line.get_gid() == "heel strike"]
    assert len(jumps) == 2 * gait.period
    smallest = min(abs(np.diff(line.get_ydata())[0]) for line in jumps)
    for line in jumps:
        x, y = line.get_data()
        assert len(x) == 2 and x[0] == pytest.approx(x[1], abs=1e-9) and y[0] != y[1]
    for line in lines:
        if line.get_gid() != "heel strike" and _has_data(line):
            assert np.max(np.abs(np.diff(line.get_ydata()))) < smallest / 2


def test_period_2_phase_plane_names_the_legs(stride):
    texts = legend_texts(gaits.phase_plane(stride))
    assert {"physiological leg, stance", "prosthetic leg, stance", "heel strike"} <= texts


def test_phase_plane_panels_grid_and_jumps(goswami_gait_plots, stride):
    panels = [(f"panel {k}", [("goswami", goswami_gait_plots)]) for k in range(3)] + [("stride", [("s", stride)])]
    fig = Figure()
    assert gaits.phase_plane_panels(panels, fig=fig) is fig
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(visible) == 4 and len(fig.axes) == 6       # 2 x 3, not a 1 x 4 strip
    check_style(fig)
    assert {"physiological leg stance", "prosthetic leg stance"} <= legend_texts(fig)


def test_basin_figure():
    axis = np.linspace(-0.2, 0.2, 5)
    basin = Basin("synthetic", ("stance_angle", "stance_rate"), axis, axis, np.zeros((5, 5), int),
                  np.zeros((5, 5), int), np.zeros((5, 5), int), (0.0, 0.0))
    fig = Figure()
    ax = fig.add_subplot()
    assert gaits.basin_figure(basin, ax=ax) is fig
    check_style(fig)


# ---------------------------------------------------------------------------
# Branches
# ---------------------------------------------------------------------------

def test_branch_figure_legends_and_annotations(cascade):
    fig = Figure()
    ax = fig.add_subplot()
    assert branches.branch_figure(cascade, "slope_deg", ax=ax) is fig
    check_style(fig)
    texts = legend_texts(fig)
    assert {"stable", "unstable", "period doubling", "fold", "period 1"} <= texts
    assert {"period 2, physiological stance", "period 2, prosthetic stance"} <= texts
    assert {f"period 4, step {k}" for k in range(1, 5)} <= {t.split(" (")[0] for t in texts}
    notes = {t.get_text() for t in ax.texts}
    assert {"PD1 4.4 deg", "PD2 4.9 deg", "F1 5 deg"} <= notes       # the tags --restart --point takes


def test_each_special_point_annotation_is_attached_to_its_marker():
    """Close special points (a cascade, PD at 3.08 and 3.23 deg): each label points at its
    own marker (annotate's xy is the marker's position), sits beside it (up and to the
    right), and the staggered ones have an arrow to it."""
    fig = Figure()
    ax = fig.add_subplot()
    points = [(3.08, 0.71), (3.23, 0.72), (3.27, 0.70), (3.30, 0.69)]
    for k, (x, y) in enumerate(points, 1):
        style.special_marker(ax, SpecialKind.PERIOD_DOUBLING, x, y, "slope_deg", tag=f"PD{k}")
    markers = [line for line in ax.get_lines() if line.get_gid() == "period doubling"]
    notes = [t for t in ax.texts if t.get_gid() == "special"]
    assert len(markers) == len(notes) == len(points)
    for k, (marker, note) in enumerate(zip(markers, notes)):
        x, y = points[k]
        assert tuple(np.ravel(marker.get_data())) == (x, y)
        assert note.xy == (x, y) and note.get_text() == f"PD{k + 1} {x:.3g} deg"
        dx, dy = note.xyann
        assert note.get_anncoords() == "offset points" and 0 < dx < 12 and dy > 0
        assert note.get_ha() == "left"
        assert (note.arrow_patch is not None) == (dy > 8)        # raised: an arrow to its marker


def test_branch_figure_takes_the_branchs_parameter(cascade):
    fig = branches.branch_figure(cascade)
    assert fig.axes[0].get_xlabel() == "slope (deg)"
    with pytest.raises(ValueError, match="continued in slope_deg, not in person.mass") as refused:
        branches.branch_figure(cascade, "person.mass")
    assert len(str(refused.value).splitlines()) == 1


def _orbit_rows(fell=()):
    """Rows of 15 walks in slope, 8 recorded steps each, a period-2 gait of two legs; the
    walks at `fell` one row of step -1."""
    rows = []
    for s in np.linspace(3, 5, 15):
        if any(abs(s - f) < 1e-9 for f in fell):
            rows.append({"slope_deg": s, "step": -1, "outcome": "fell"})
            continue
        rows += [{"slope_deg": s, "step": k, "outcome": "walked", "stance_leg": ("physiological", "prosthetic")[k % 2],
                  "step_period": 0.7 + 0.01 * s + 0.02 * (k % 2)} for k in range(8)]
    return rows


def test_orbit_diagram_figure():
    rows = _orbit_rows(fell=[5.0])
    fig = Figure()
    ax = fig.add_subplot()
    assert branches.orbit_diagram_figure(rows, "slope_deg", ax=ax, name="Amputee, mid person") is fig
    check_style(fig)
    assert ax.get_title().startswith("Amputee, mid person: orbit diagram")
    assert ax.get_legend().get_title().get_text() == "14 of 15 walks walked"      # walks, not steps
    texts = legend_texts(fig)
    assert {"settled steps, physiological stance", "settled steps, prosthetic stance"} <= texts
    colours = {line.get_label(): line.get_color() for line in ax.get_lines()}
    assert colours["settled steps, physiological stance"] == style.leg_colour("physiological")
    assert colours["settled steps, prosthetic stance"] == style.leg_colour("prosthetic")
    # rows without their step (an older table): a walk per parameter value
    plain = [{"slope_deg": s, "step_period": 0.7 + 0.01 * s, "outcome": "walked"} for s in np.linspace(3, 5, 5)]
    fig = branches.orbit_diagram_figure(plain + plain, "slope_deg")
    check_style(fig)
    assert fig.axes[0].get_legend().get_title().get_text() == "5 of 5 walks walked"


# ---------------------------------------------------------------------------
# One calling convention: f(..., path=None, *, ax= / axes= / fig=)
# ---------------------------------------------------------------------------

PLOT_MODULES = [asymmetry, branches, gaits, prosthesis, sweeps, walker, figures]
DRAWN_INTO = ("ax", "axes", "fig")


def _plot_functions():
    found = []
    for module in PLOT_MODULES:
        for name, function in inspect.getmembers(module, inspect.isfunction):
            if function.__module__ != module.__name__ or name.startswith("_"):
                continue
            returns = inspect.signature(function).return_annotation
            if "Figure" in str(returns):
                found.append(pytest.param(function, id=f"{module.__name__.split('.')[-1]}.{name}"))
    return found


@pytest.mark.parametrize("function", _plot_functions())
def test_every_plot_function_takes_path_positionally_and_its_axes_by_keyword(function):
    """Every public function drawing a figure: `path=None` positional-or-keyword (so
    `f(x, "figure.png")` saves), what it draws into (`ax=`, `axes=` or `fig=`) keyword-only."""
    parameters = inspect.signature(function).parameters
    path = parameters.get("path")
    assert path is not None and path.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD and path.default is None
    into = [parameters[name] for name in DRAWN_INTO if name in parameters]
    assert len(into) == 1, list(parameters)
    assert into[0].kind is inspect.Parameter.KEYWORD_ONLY and into[0].default is None


def test_the_convention_is_checked_on_every_figure_function():
    names = {p.id for p in _plot_functions()}
    assert {"walker.snapshot", "gaits.phase_plane", "branches.branch_figure", "figures.chapter3_figure"} <= names
    assert len(names) >= 20


def test_snapshot_saves_to_a_path_given_positionally(goswami_gait_plots, tmp_path):
    fig = walker.snapshot(goswami_gait_plots, tmp_path / "snap.png")
    assert isinstance(fig, Figure) and (tmp_path / "snap.png").read_bytes().startswith(b"\x89PNG")


# ---------------------------------------------------------------------------
# Sweeps
# ---------------------------------------------------------------------------

PARAMS = ["param.person.mass", "param.person.leg_length", "param.legs.prosthetic.prosthesis_mass"]


def _scatter(ax):
    return next(c for c in ax.collections if c.get_array() is not None)


def test_maps_are_faceted_snapped_and_centred(sweep_rows):
    fig = Figure()
    assert sweeps.map_figure(sweep_rows, "interleg_difference", PARAMS, fig=fig) is fig
    check_style(fig)
    panels = [ax for ax in fig.axes if ax.get_visible() and getattr(ax, "_colorbar", None) is None]
    assert [ax.get_title() for ax in panels] == [f"prosthesis mass {m:g} kg" for m in (1.0, 1.4, 2.0)]
    for ax in panels:
        values = _scatter(ax).get_array()
        assert np.all(values == 0.0)              # 1e-16 rounding shown as the symmetric 0
        assert _scatter(ax).norm(0.0) == pytest.approx(0.5)


def test_spectral_radius_map_marks_one(sweep_rows):
    fig = sweeps.map_figure(sweep_rows, "spectral_radius", PARAMS)
    check_style(fig)
    panels = [ax for ax in fig.axes if ax.get_visible() and getattr(ax, "_colorbar", None) is None]
    assert _scatter(panels[0]).norm(1.0) == pytest.approx(0.5)
    contours = [c for ax in panels for c in ax.collections if c.get_gid() == "proxy"]
    assert contours and all(list(c.levels) == [1.0] for c in contours)
    assert "spectral radius 1 (stability boundary)" in legend_texts(fig)


def test_sweep_report_writes_its_figures(sweep_rows, tmp_path):
    written = sweeps.sweep_figures(sweep_rows, tmp_path)
    assert {p.name for p in written} >= {"optimal_gain_population.png", "map_spectral_radius.png",
                                         "map_interleg_difference.png"}
    assert all(p.read_bytes().startswith(b"\x89PNG") for p in written)


def test_optimal_gain_and_descriptor_figures(sweep_rows):
    fig = Figure()
    axes = fig.subplots(1, 2)
    assert sweeps.optimal_gain_figure(sweep_rows, axes=axes) is fig
    check_style(fig)
    one = [dict(r, **{"param.legs.prosthetic.prosthesis_mass": None}) for r in sweep_rows[:10]]
    for row in one:
        del row["param.person.leg_length"], row["param.legs.prosthetic.prosthesis_mass"]
    fig = sweeps.descriptor_figure(one, "param.person.mass")
    check_style(fig)


# ---------------------------------------------------------------------------
# Amputee, prosthesis and study figures
# ---------------------------------------------------------------------------

def test_symmetry_bars_start_at_zero():
    def a(phys, pros):
        return Asymmetry(("physiological", "prosthetic"), {"physiological": phys, "prosthetic": pros},
                         {"physiological": phys - 0.1, "prosthetic": pros - 0.1}, {}, 0.5)

    fig = Figure()
    axes = fig.subplots(1, 2)
    assert asymmetry.asymmetry_figure([("nominal", a(0.74, 0.61)), ("symmetric", a(0.68, 0.68))], axes=axes) is fig
    check_style(fig)
    assert all(ax.containers for ax in axes)


def test_prosthesis_figures(measured):
    fig = Figure()
    assert prosthesis.rollover_figure(measured, axes=fig.subplots(1, 2)) is fig
    check_style(fig)
    rows = [{"source": source, "stance_time": t, "vertical": np.sin(3 * t), "horizontal": 0.1 * np.cos(3 * t)}
            for source in ("measured (trial 1)", "measured (trial 2)", "passive model") for t in np.linspace(0, 1, 9)]
    check_style(prosthesis.grf_figure(rows))
    targets = np.column_stack([np.linspace(0, 0.2, 8), np.linspace(0, 0.2, 8) ** 2])
    designs = {name: NS(name=name, targets=targets, stages=[NS(name="initial", deflection=targets * 1.1, rms=1e-3),
                                                            NS(name="fitted thickness", deflection=targets, rms=1e-4)])
               for name in ("a", "b", "c", "d")}
    fig = prosthesis.deflection_figure(designs)
    assert sum(ax.get_visible() for ax in fig.axes) == 4 and len(fig.axes) == 6
    check_style(fig)


def _ch3_rows():
    rows = []
    for legend in chapter3.RATIO_LEGENDS:
        for direction, xs in ((0.5, np.linspace(2, 0.5, 6)), (5.0, np.linspace(2, 5, 8))):
            for x in xs:
                special = "period doubling: a multiplier through -1" if x == 5.0 else ""
                rows.append({"legend": legend.label, "direction": direction, "branch": "1", "period": 1,
                             "stable": x < 4, "parameter": x, "step_period_1": 0.7 + 0.01 * x,
                             "velocity_1": 0.9, "special": special})
            rows += [{"legend": legend.label, "direction": direction, "branch": "1.1", "period": 2, "stable": True,
                      "parameter": x, "step_period_1": 0.8, "step_period_2": 0.6, "velocity_1": 0.8, "special": ""}
                     for x in (4.5, 5.0)] if direction == 5.0 else []
    return rows


def test_chapter3_figure_is_a_grid(tmp_path):
    diagrams = [d for d in chapter3.DIAGRAMS if d.legends == chapter3.RATIO_LEGENDS]
    diagrams = diagrams + [chapter3.Diagram(f"p{k}", f"parameter {k} (m)", 1, 0, 2, chapter3.RATIO_LEGENDS)
                           for k in range(3)]
    tables = {d.parameter: _ch3_rows() for d in diagrams}
    overlay = {"slope_deg": [{"slope_deg": 3.0, "step_period": 0.73, "velocity": 0.9, "outcome": "walked",
                              "legend": "x"}]}
    fig = Figure()
    panels = [("step_period", "step period (s)"), ("velocity", "average velocity (m/s)")]
    assert figures.chapter3_figure(diagrams, tables, overlay, panels, "Fig", fig=fig) is fig
    check_style(fig)
    assert len([ax for ax in fig.axes if ax.get_visible()]) == 12
    assert fig.axes[0].get_gridspec().ncols == 3
    assert {"stable", "unstable", "period doubling"} <= legend_texts(fig)


def test_chapter4_figures():
    rows = [{"case": case, "branch": b, "gamma": g, "special": "fold" if g == 0.8 else "", "stable": g < 0.8,
             **{f"{name}_{leg}": 0.6 + 0.1 * g + 0.01 * k for k, leg in enumerate(("physiological", "prosthetic"))
                for name in ("interleg_angle", "step_period")}}
            for case in ("a", "b") for b in ("up", "down") for g in np.linspace(0.6, 1.0, 5)]
    fig = Figure()
    assert figures.gamma_figure(rows, 0.73, fig=fig) is fig
    check_style(fig)
    loci = [{"person": "mid", "physiological_gain": 1.5, "target": target, "stable": arc < 0.2,
             "legs.prosthetic.foot.forefoot_arc": arc, "legs.prosthetic.foot.gain": 1 / arc}
            for target in ("interleg", "period") for arc in np.linspace(0.15, 0.3, 6)]
    check_style(figures.loci_figure(loci, ["mid"], [1.5]))
    x = np.linspace(-0.1, 0.1, 9)
    study = {"rolling": {"hip_x": x, "hip_y": 1 - x**2}, "rolling_fit": {"centre_x": 0, "centre_y": 0, "radius": 1,
                                                                         "rms": 1e-5},
             "step": [{f"{k}_{c}": v for k in ("swing_com", "stance_com", "hip", "com") for c, v in (("x", t), ("y", 1))}
                      for t in x]}
    fig = Figure()
    assert figures.trajectory_figure(study, axes=fig.subplots(1, 2)) is fig
    check_style(fig)


def test_pivot_figures():
    disk = [{"pivots": n, "error_m": (-1) ** n / n} for n in (10, 11, 100, 101)]
    fig = Figure()
    assert figures.pivot_disk_figure(disk, asymptote=0.5, ax=fig.add_subplot()) is fig
    check_style(fig)
    walker = [{"case": case, "pivot_impact": impact, "pivots": e, "converged": True, "rolling_step_period_s": 0.74,
               "rolling_interleg_angle_rad": 0.79, "step_period_s": 0.74 + 1 / e, "interleg_angle_rad": 0.79 - 1 / e,
               "period_error_s": 1 / e, "angle_error_rad": -1 / e, "solve_seconds": 0.01 * e}
              for case in ("a", "b") for impact in ("rigid", "thesis") for e in (10, 100, 1000)]
    check_style(figures.pivot_walker_figure(walker))
    fig = Figure()
    assert figures.pivot_cost_figure(walker, axes=fig.subplots(1, 2)) is fig
    check_style(fig)


@pytest.mark.parametrize("fault", ["raw key", "no unit", "unexplained line", "bars from 0.6"])
def test_the_style_check_catches_what_the_issue_found(fault):
    """The checks above can fail: each fault of issue 18's figures is caught."""
    fig = Figure()
    ax = fig.add_subplot()
    ax.set_xlabel("slope_deg" if fault == "raw key" else "slope (deg)")
    ax.set_ylabel("step period" if fault == "no unit" else "step period (s)")
    if fault == "bars from 0.6":
        ax.bar([0, 1], [0.7, 0.65])
        ax.set_ylim(0.6, None)
    else:
        ax.plot([1, 2], [0.7, 0.8], label="curve")
        if fault == "unexplained line":
            ax.plot([1, 2], [0.6, 0.7])
        ax.legend()
    with pytest.raises(AssertionError):
        check_style(fig)
