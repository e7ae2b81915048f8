"""Fitting gaitopt's roll-over shapes to measured roll-over points (thesis Section 5.2.2).

The points (x_i, y_i) are in the shank frame (origin at the ankle marker, y to the
knee).  Every gaitopt foot passes through its leg's shank-frame origin (the
model's "ankle" is the top of the roll-over shape's zero, `feet` docstring), so each
fit has a vertical offset d: the measured shape is y = d + f(x; p), f the foot's
profile.  The model's leg then ends d below the ankle marker: its `length` and
`com_from_ankle` are measured from there (`RolloverFit.depth`).

Kinds, by least squares in y (scipy's trust-region reflective method, bounds on
the parameters):

* `arc`: a circle of radius R centred on the leg axis, f = R - sqrt(R^2 - x^2);
* `parabola` (eq 4.20): f = (x - h)^2 / r - h^2 / r;
* `rollover` (eq 3.1-3.6): three C1-joined parabolas, gains r_h, r_m, r_f, midfoot
  length L_m centred at c with vertex offset h; the hindfoot and forefoot extents
  reach the measured ends (S1 = x_min, S4 = x_max).

Besides, the effective radius: the radius of the circle closest to the points with
its centre free (Hansen et al. 2004), `fit_circle`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from gaitopt.model.shapes import FootKind, foot_geometry, parabola_arc


def fit_circle(x, y) -> dict[str, float]:
    """Least-squares circle through the points (geometric distance), from the algebraic
    (Kasa) fit; radius, centre and the RMS and largest distance of the points from it."""
    from scipy.optimize import least_squares

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    a = np.column_stack([x, y, np.ones_like(x)])
    c = np.linalg.lstsq(a, x**2 + y**2, rcond=None)[0]
    xc, yc = c[0] / 2, c[1] / 2
    start = [xc, yc, math.sqrt(c[2] + xc**2 + yc**2)]
    fit = least_squares(lambda v: np.hypot(x - v[0], y - v[1]) - v[2], start, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    xc, yc, radius = fit.x
    distance = np.hypot(x - xc, y - yc) - radius
    return {"radius": float(radius), "centre_x": float(xc), "centre_y": float(yc),
            "rms": float(np.sqrt(np.mean(distance**2))), "max": float(np.max(np.abs(distance)))}


class FitKind(enum.Enum):
    ARC = "arc"
    PARABOLA = "parabola"
    ROLLOVER = "rollover"


@dataclass(frozen=True)
class RolloverFit:
    """One foot kind fitted to roll-over points."""

    kind: FitKind
    foot: dict                 # the problem file's foot table (SI, the `feet` keys)
    depth: float               # d: the foot's origin relative to the ankle marker, along the shank (m)
    rms: float                 # RMS residual in y (m)
    max_residual: float        # largest |residual| (m)
    effective_radius: float    # radius of the circle closest to the fitted shape over the data (m)
    points: int
    success: bool
    message: str
    at_bound: tuple[str, ...] = ()
    """The fit's unknowns that end on a bound that only limits its search (`SEARCH_LIMITS`), in
    words with their value ("forefoot_gain = 200 m (its upper bound)"): the shape does not
    determine them."""

    def to_dict(self) -> dict:
        return {"kind": self.kind.value, "foot": self.foot, "depth": self.depth, "rms": self.rms,
                "max_residual": self.max_residual, "effective_radius": self.effective_radius,
                "points": self.points, "success": self.success, "message": self.message,
                "at_bound": list(self.at_bound)}

    def toml(self, table: str = "leg.foot") -> str:
        """The foot as a problem file's table, with a comment on where the leg ends."""
        lines = [f"# Fitted to a measured roll-over shape ({self.points} points, RMS {self.rms * 1000:.2f} mm).",
                 f"# The foot's origin is {-self.depth * 100:.2f} cm below the ankle marker along the shank:",
                 "# measure the leg's length and com_from_ankle from there.", f"[{table}]"]
        for key, value in self.foot.items():
            lines.append(f'{key} = "{value}"' if isinstance(value, str) else f"{key} = {value:.6g}")
        return "\n".join(lines) + "\n"


def rollover_profile(kind: FitKind, foot: dict, x: np.ndarray) -> np.ndarray:
    """The profile y(x) of a fitted foot of `kind` with values `foot` at the points `x` (m)."""
    geometry = foot_geometry(_structure(kind, foot))
    values = [foot[name] for name in _parameter_names(kind)]
    return np.asarray(geometry.profile_values(values, x), dtype=float).ravel()


def _parameter_names(kind: FitKind) -> tuple[str, ...]:
    from gaitopt.model.feet import FOOT_CLASSES

    return FOOT_CLASSES[FootKind(kind.value)].PARAMETERS


def _structure(kind: FitKind, foot: dict) -> tuple:
    if kind is FitKind.ROLLOVER:
        return (FootKind.ROLLOVER.value, foot["midfoot_length"] > 0)
    return (FootKind(kind.value).value,)


SEARCH_LIMITS = {FitKind.ARC: (("radius", False, True),),
                 FitKind.PARABOLA: (("gain", True, True), ("vertex_offset", True, True)),
                 FitKind.ROLLOVER: (("hindfoot_gain", True, True), ("midfoot_gain", True, True),
                                    ("forefoot_gain", True, True), (None, False, False), (None, False, False),
                                    ("midfoot_vertex_offset", True, True))}
"""The unknowns of each kind's least squares (all in m, in the order of its vector) and
whether each of their lower and upper bounds only limits the search (`RolloverFit.at_bound`).
The others are the foot's own: an arc reaching the farthest point, the midfoot's ends
(S2 and S3, unnamed) holding the ankle and at least 1 mm from either end of the shape."""


def _arc_foot(v, x_min, x_max) -> dict:
    radius = v[0]
    return {"kind": "arc", "radius": radius,
            "hindfoot_arc": radius * math.asin(min(1.0, -x_min / radius)),
            "forefoot_arc": radius * math.asin(min(1.0, x_max / radius))}


def _parabola_foot(v, x_min, x_max) -> dict:
    gain, offset = v

    def arc(x):  # signed arc length from the vertex to x, at slope f'(x) = 2 (x - h) / r
        return float(parabola_arc(gain, 2 * (x - offset) / gain))

    return {"kind": "parabola", "gain": gain, "vertex_offset": offset,
            "hindfoot_arc": arc(0.0) - arc(x_min), "forefoot_arc": arc(x_max) - arc(0.0)}


def _rollover_foot(v, x_min, x_max) -> dict:
    # Unknowns: the three gains, the midfoot's ends S2 <= 0 <= S3 (so that the ankle is
    # on the midfoot, eq 3.2) and its vertex offset; box bounds keep every extent positive.
    r_h, r_m, r_f, s2, s3, offset = v
    return {"kind": "rollover", "hindfoot_gain": r_h, "midfoot_gain": r_m, "forefoot_gain": r_f,
            "hindfoot_length": s2 - x_min, "midfoot_length": s3 - s2,
            "forefoot_length": x_max - s3, "midfoot_vertex_offset": offset,
            "midfoot_centre": (s2 + s3) / 2}


def fit_rollover(x, y, kind: FitKind) -> RolloverFit:
    """Least-squares fit of one foot kind (module docstring) to the points."""
    from scipy.optimize import least_squares

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    order = np.argsort(x)
    x, y = x[order], y[order]
    x_min, x_max = float(x[0]), float(x[-1])
    span = x_max - x_min
    quadratic = np.polyfit(x, y, 2)  # y = a x^2 + b x + c: vertex radius 1 / 2a
    curvature = max(quadratic[0], 1e-3)
    if kind is FitKind.ARC:
        build = _arc_foot
        start = [1 / (2 * curvature)]
        lower, upper = [1.01 * max(-x_min, x_max)], [100.0]
        start[0] = min(max(start[0], lower[0] * 1.01), upper[0])
    elif kind is FitKind.PARABOLA:
        build = _parabola_foot
        gain = 1 / curvature
        start = [gain, -quadratic[1] * gain / 2]
        lower, upper = [1e-3, x_min - span], [200.0, x_max + span]
    else:
        if not x_min < 0 < x_max:
            raise ValueError(f"a three-parabola fit needs points on both sides of the ankle; x spans "
                             f"{x_min:.4f} to {x_max:.4f} m")
        build = _rollover_foot
        gain = 1 / curvature
        vertex = -quadratic[1] * gain / 2
        edge = 1e-3  # m: the smallest hindfoot, forefoot and half midfoot extent
        lower = [1e-3, 1e-3, 1e-3, x_min + edge, edge, x_min - span]
        upper = [200.0, 200.0, 200.0, -edge, x_max - edge, x_max + span]
        # The kinks at S2, S3 make the problem non-convex: start from a grid of them.
        starts = [[gain, gain, gain, a * x_min, b * x_max, vertex]
                  for a in (0.25, 0.5, 0.75) for b in (0.25, 0.5, 0.75)]
    if kind is not FitKind.ROLLOVER:
        starts = [start]

    def residual(v):
        shape = rollover_profile(kind, build(v, x_min, x_max), x)
        depth = np.mean(y - shape)  # the offset d is linear: eliminated exactly
        return shape + depth - y

    fit = min((least_squares(residual, np.clip(start, lower, upper), bounds=(lower, upper), x_scale="jac",
                             xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=2000) for start in starts),
              key=lambda result: result.cost)
    foot = build(fit.x, x_min, x_max)
    shape = rollover_profile(kind, foot, x)
    depth = float(np.mean(y - shape))
    r = shape + depth - y
    at_bound = tuple(f"{name} = {value:.4g} m (its {'lower' if side < 0 else 'upper'} bound)"
                     for (name, *limits), value, side in zip(SEARCH_LIMITS[kind], fit.x, fit.active_mask)
                     if side and limits[int(side > 0)])
    return RolloverFit(kind, {k: (float(v) if not isinstance(v, str) else v) for k, v in foot.items()},
                       depth, float(np.sqrt(np.mean(r**2))), float(np.max(np.abs(r))),
                       _effective_radius(kind, foot, x_min, x_max), len(x), bool(fit.success), fit.message,
                       at_bound)


def _effective_radius(kind: FitKind, foot: dict, x_min: float, x_max: float) -> float:
    """The radius of the circle closest to the fitted shape over the measured range
    (`fit_circle` of 201 points of it): comparable across kinds and with the data's."""
    x = np.linspace(x_min, x_max, 201)
    return fit_circle(x, rollover_profile(kind, foot, x))["radius"]


MIN_POINTS = 6
"""Roll-over points a measured trial must give: the three-parabola fit has six unknowns."""


def fit_all(x, y) -> dict:
    """Every kind's fit and the effective radius of the points (`fit_circle`)."""
    fits = []
    for kind in FitKind:
        try:
            fits.append(fit_rollover(x, y, kind))
        except ValueError as error:  # a kind that does not apply to these points
            fits.append(RolloverFit(kind, {}, math.nan, math.nan, math.nan, math.nan, len(x), False, str(error)))
    return {"circle": fit_circle(x, y), "fits": fits}


PLAUSIBLE_STANCE = (0.2, 5.0)
"""s: the stance durations `RolloverMeasurement.warnings` lets pass (walking's are 0.4-1.5 s)."""

MID_STANCE_END = 0.55
"""A roll-over shape ending before this fraction of its stance ends at its second force
peak only where the force has none (`RolloverMeasurement.warnings`)."""

PLAUSIBLE_PEAK_FORCE = (0.7, 2.0)
"""Body weights: the peak vertical ground reaction of a walking stance lies well inside
(about 1.1-1.3 at comfortable speed, up to 1.5 fast; 2-3 is running)."""


@dataclass(frozen=True)
class RolloverMeasurement:
    """A trial's roll-over shapes (one per complete stance), pooled and fitted."""

    source: str
    mass: float
    stances: list            # gait_data.RolloverData, one per complete stance
    circle: dict             # `fit_circle` of the pooled shape: the effective radius
    fits: list[RolloverFit]

    @property
    def effective_radius(self) -> float:
        return self.circle["radius"]

    def fit(self, kind: FitKind) -> RolloverFit:
        return next(f for f in self.fits if f.kind is kind)

    def warnings(self) -> list[str]:
        """Plausibility warnings: a peak vertical force far from walking's 1-1.5 body
        weights says the body mass is not the subject's, in kg (ten times too low, say); a
        stance far from walking's 0.4-1.5 s, a time not in seconds; a shape that ends at
        mid-stance, a vertical force with no second peak; a stance read mirrored; a fit that
        ends on a bound of its search (`RolloverFit.at_bound`)."""
        peak = max(float(r.force[:, 1].max() / r.body_weight) for r in self.stances)
        out = []
        for r in self.stances:
            when = f"stance {r.stance.time_start:.3f}-{r.stance.time_stop:.3f} s"
            if r.mirrored:
                out.append(f"{when} walks towards -X (its centre of pressure runs from the toe to the heel in the "
                           "shank frame): read in its mirror image")
            if not PLAUSIBLE_STANCE[0] <= r.stance.duration <= PLAUSIBLE_STANCE[1]:
                out.append(f"{when} lasts {r.stance.duration:.4g} s; a walking stance lasts about 0.4-1.5 s: is the "
                           "time in seconds?")
            late = r.stance_time[r.in_shape]
            if len(late) and late.max() < MID_STANCE_END:
                out.append(f"{when}: the roll-over shape ends at {late.max():.0%} of the stance, where the vertical "
                           "force's peak in its second half is its first sample there (a force with one hump); "
                           "--shape-end stance_end takes the shape to the stance's end")
        for fit in self.fits:
            if fit.at_bound:
                out.append(f"the {fit.kind.value} fit ends on a bound of its search: {', '.join(fit.at_bound)}; the "
                           "shape does not determine "
                           + ("it" if len(fit.at_bound) == 1 else "them") + " (a segment too straight to fit)")
        if PLAUSIBLE_PEAK_FORCE[0] <= peak <= PLAUSIBLE_PEAK_FORCE[1]:
            return out
        return out + [f"the peak vertical ground reaction is {peak:.3g} body weights for a body mass of "
                      f"{self.mass:g} kg; walking gives about 1-1.5: is the mass the subject's, in kg?"]

    def to_dict(self) -> dict:
        return {"trial": self.source, "mass": self.mass, "effective_radius": self.effective_radius,
                "circle": self.circle, "fits": [f.to_dict() for f in self.fits],
                "stances": [{"time_start": r.stance.time_start, "time_stop": r.stance.time_stop,
                             "duration": r.stance.duration, "samples": len(r.x), "missing": r.missing,
                             "mirrored": r.mirrored,
                             "shape_samples": int(np.count_nonzero(r.in_shape)),
                             "shape_x_range": [float(r.shape_x.min()), float(r.shape_x.max())],
                             "peak_vertical_force_bw": float(r.force[:, 1].max() / r.body_weight)}
                            for r in self.stances]}


def measure_rollover(path, mass: float, settings=None) -> RolloverMeasurement:
    """Read a trial, extract the roll-over shape of each complete stance (eq 5.1), pool
    them and fit every foot kind (`gaitopt rollover`)."""
    from gaitopt.prosthesis.gait_data import (
        STANDARD_GRAVITY,
        TrialError,
        TrialSettings,
        read_trial,
        trial_rollovers,
    )

    settings = settings or TrialSettings()
    trial = read_trial(path, settings)
    stances = trial_rollovers(trial, mass, settings)
    x = np.concatenate([r.shape_x for r in stances])
    y = np.concatenate([r.shape_y for r in stances])
    if len(x) < MIN_POINTS:   # e.g. a force column of NaN: no sample gives a centre of pressure
        forces = trial.force[:, 1][np.isfinite(trial.force[:, 1])]
        peak = float(forces.max()) / (mass * STANDARD_GRAVITY) if len(forces) else math.nan
        unit = (f" (the largest vertical force is {peak:.3g} body weights for a body mass of {mass:g} kg: is the "
                "mass the subject's, in kg?)" if peak < PLAUSIBLE_PEAK_FORCE[0] else "")
        # The shape is the centre of pressure in the shank frame: it needs both markers too
        # (an outside trial's ankle column of NaN was blamed on the force).
        lost = [name for name, marker in (("knee", trial.knee), ("ankle", trial.ankle))
                if not np.any(np.all(np.isfinite(marker), axis=1))]
        why = (f"the {' and '.join(lost)} marker{'s are' if len(lost) > 1 else ' is'} missing in every sample" if lost
               else f"the force samples that give the centre of pressure are missing or below the contact "
                    f"threshold{unit}")
        raise TrialError(trial.source, f"{len(x)} roll-over points in {len(stances)} stances, fewer than the "
                         f"{MIN_POINTS} a fit needs: {why}")
    everything = fit_all(x, y)
    return RolloverMeasurement(trial.source, mass, stances, everything["circle"], everything["fits"])
