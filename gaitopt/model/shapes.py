"""Roll-over shapes: the geometry of the feet (thesis Sections 3.2.1 and 4.3).

A roll-over shape is a convex curve y = f(x) fixed in the shank frame of its
leg: origin at the ankle, y-axis along the leg towards the hip, x-axis forward
(toes at x > 0).  Gains are lengths: the parabola (x - x_v)^2 / r has vertex
radius of curvature r / 2.

Everything the walker needs of a shape is expressed through *segments*.  A
segment is the part of the shape that touches the slope while the leg's tangent
angle theta (the angle of the leg axis from the slope normal, positive
forwards) lies in one interval.  Each segment is the Minkowski sum of a
parabola of gain r and a circle of radius rho placed at (x0, y0), so one
formula serves every case:

    t = tan(theta)
    contact point  c(theta) = (x0 + r t / 2 + rho sin(theta),
                               y0 + r t^2 / 4 - rho cos(theta))
    arc length     S(theta) = sigma0 + (r / 4) (t sec(theta) + asinh t) + rho theta

c(theta) is the point of the shape whose tangent makes the angle theta with the
shank x-axis, i.e. the point in contact with the slope when the leg is at
theta; S(theta) is its arc-length coordinate along the shape, measured from the
ankle (x = 0), positive forwards.  r = rho = 0 is a fixed point: the heel or toe
pivot of eq 3.8, or the point foot.  Phases are ordered by theta and separated
by the boundary angles atan(f'(S_k)) at the shape's control points, which is
what makes a phase's end "fixed by the geometry".

All geometry is written with generic CasADi operations, so the same code builds
symbolic expressions (SX/MX, for the model and its derivatives with respect to
the foot parameters) and numbers (through the compiled functions below).
"""

from __future__ import annotations

import enum
import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

# Layout of one segment's parameter vector.
SEG_X0, SEG_Y0, SEG_GAIN, SEG_RADIUS, SEG_SIGMA0 = range(5)


SEGMENT_SIZE = 5


# Newton iterations for inverting the parabola's arc length; from the start
# point chosen in `parabola_tangent_at_arc` the iteration is monotone and
# quadratically convergent, and eight steps reach machine precision for
# 2 |s| / r up to 3e8 (tests/model/test_feet.py).
_ARC_NEWTON_STEPS = 8


class FootKind(enum.Enum):
    """The roll-over shape families of the problem files (`leg.foot.kind`)."""

    POINT = "point"
    ROLLOVER = "rollover"
    PARABOLA = "parabola"
    ARC = "arc"


class SegmentKind(enum.Enum):
    """The shape of the segment in contact during a phase of single support.

    The kind fixes which terms of the general segment formula are structurally
    zero, so the model is compiled once per kind with only the terms it needs.
    """

    PIVOT = "pivot"        # a fixed point: heel S1, toe S4, or the point foot (r = rho = 0)
    PARABOLA = "parabola"  # a parabola of gain r rolls without slip (rho = 0)
    CIRCLE = "circle"      # a circular arc of radius rho rolls without slip (r = 0)
    GENERAL = "general"    # both terms: any segment

    @property
    def rolling(self) -> bool:
        return self is not SegmentKind.PIVOT


def parabola_arc(gain, t):
    """Signed arc length of y = x^2 / r from its vertex to the point of slope t.

    s(t) = (r / 4) (t sqrt(1 + t^2) + asinh t), the integral of
    sqrt(1 + f'^2) dx with x = r t / 2.
    """
    return gain / 4 * (t * ca.sqrt(1 + t**2) + ca.asinh(t))


def parabola_tangent_at_arc(gain, arc):
    """The slope t at which the parabola of gain r has signed arc length `arc`.

    Solves s(t) = arc (see `parabola_arc`) by Newton's method on
    F(t) = t sqrt(1 + t^2) + asinh t - 4 |arc| / r, started at
    min(u / 2, sqrt(u)) with u = 4 |arc| / r, where F >= 0; F is convex for
    t >= 0, so the iterates decrease monotonically to the root.  Unrolled, so the
    result is an ordinary differentiable expression of (gain, arc).

    That expression goes through |arc| and sqrt(|arc|): its derivative at arc = 0
    exactly (a foot of zero arc) is NaN, and a NaN in the shooting Jacobian's
    parameter column would stop a continuation.  There the smooth odd form
    (`_smooth_tangent_at_arc`, dt/darc = 2 / r at 0) is used instead; `if_else`
    adds an exact zero for the branch not taken, so for every other arc the values
    and derivatives are bit for bit those of the first expression (the committed
    results do not move).
    """
    u = 4 * ca.fabs(arc) / gain
    t = ca.fmin(u / 2, ca.sqrt(u))
    for _ in range(_ARC_NEWTON_STEPS):
        root = ca.sqrt(1 + t**2)
        t = t - (t * root + ca.asinh(t) - u) / (2 * root)
    return ca.if_else(arc == 0, _smooth_tangent_at_arc(gain, arc), ca.sign(arc) * t)


def _smooth_tangent_at_arc(gain, arc):
    """`parabola_tangent_at_arc` as a smooth expression of arc, also at 0: Newton's
    method on the odd, increasing F(t) = t sqrt(1 + t^2) + asinh t - 2 v with
    v = 2 arc / r, started at t0 = v / (1 + v^2 / 4)^(1/4) (v near 0, sqrt(2 v) for
    large v), free of |arc| and sqrt(|arc|)."""
    v = 2 * arc / gain
    t = v / (1 + v**2 / 4) ** 0.25
    for _ in range(_ARC_NEWTON_STEPS):
        root = ca.sqrt(1 + t**2)
        t = t - (t * root + ca.asinh(t) - 2 * v) / (2 * root)
    return t


def segment_contact(seg, theta, kind: "SegmentKind" = None):
    """Contact point (cx, cy) in the shank frame and its arc coordinate S.

    The Minkowski parabola-plus-circle segment of the module docstring, at leg
    angle `theta`; `kind` drops the terms that are structurally zero (default:
    keep all).  Returns casadi expressions (cx, cy, S).
    """
    kind = kind or SegmentKind.GENERAL
    cx, cy, arc = seg[SEG_X0], seg[SEG_Y0], seg[SEG_SIGMA0]
    if kind in (SegmentKind.PARABOLA, SegmentKind.GENERAL):
        r, t = seg[SEG_GAIN], ca.tan(theta)
        cx = cx + r * t / 2
        cy = cy + r * t**2 / 4
        arc = arc + r / 4 * (t * ca.sqrt(1 + t**2) + ca.asinh(t))
    if kind in (SegmentKind.CIRCLE, SegmentKind.GENERAL):
        rho = seg[SEG_RADIUS]
        cx = cx + rho * ca.sin(theta)
        cy = cy - rho * ca.cos(theta)
        arc = arc + rho * theta
    return cx, cy, arc


def _segment(x0, y0, gain, radius, sigma0):
    return ca.vertcat(x0, y0, gain, radius, sigma0)


def _pivot(x, y, sigma):
    return _segment(x, y, 0, 0, sigma)


@dataclass(frozen=True)
class FootPhases:
    """A foot's phases in numbers.

    `boundaries[k]` is the leg angle (rad) at which phase k ends and phase k + 1
    begins; `segments[k]` is phase k's segment vector (SEG_* layout).
    """

    boundaries: np.ndarray
    segments: np.ndarray
    kinds: tuple[SegmentKind, ...]
    names: tuple[str, ...]

    def index(self, theta: float) -> int:
        """The phase that is in contact at leg angle `theta`."""
        return int(np.searchsorted(self.boundaries, theta, side="right"))

    @property
    def count(self) -> int:
        return len(self.segments)


class FootGeometry:
    """The symbolic geometry of one shape structure.

    Subclasses implement `_phases(p)`, returning (boundaries, segments) as lists
    of casadi expressions of the parameter vector p, and `_profile(p, x)`, the
    shape's height f(x) (extended beyond its ends), and `_ends(p)`, the
    horizontal positions (x_S1, x_S4) of heel and toe.
    """

    phase_kinds: tuple[SegmentKind, ...]
    phase_names: tuple[str, ...]
    n_params: int

    def phases(self, p):
        """(boundaries, segments) as lists of expressions of p."""
        return self._phases(p)

    def profile(self, p, x):
        return self._profile(p, x)

    def ends(self, p):
        return self._ends(p)

    def hind_fore_split(self, p):
        """(x where the hindfoot ends, x where the forefoot begins).

        The hindfoot is the part of the shape behind the first, the forefoot the
        part ahead of the second: S2 and S3 for the three-parabola shape, the
        ankle (x = 0) for the others.
        """
        return 0, 0

    @functools.cached_property
    def _functions(self):
        p = ca.SX.sym("p", self.n_params)
        x = ca.SX.sym("x")
        bounds, segs = self.phases(p)
        seg_matrix = ca.horzcat(*segs).T if segs else ca.SX(0, SEGMENT_SIZE)
        bound_vec = ca.vertcat(*bounds) if bounds else ca.SX(0, 1)
        x_heel, x_toe = self.ends(p)
        x_hind, x_fore = self.hind_fore_split(p)
        phases = ca.Function("foot_phases", [p], [bound_vec, seg_matrix])
        profile = ca.Function("foot_profile", [p, x], [self.profile(p, x)])
        ends = ca.Function("foot_ends", [p], [ca.vertcat(x_heel, x_toe, x_hind, x_fore)])
        return phases, profile, ends

    def evaluate(self, values) -> FootPhases:
        phases, _, _ = self._functions
        bounds, segs = phases(np.asarray(values, dtype=float))
        return FootPhases(
            boundaries=np.array(bounds, dtype=float).ravel(),
            segments=np.array(segs, dtype=float).reshape(-1, SEGMENT_SIZE),
            kinds=self.phase_kinds,
            names=self.phase_names,
        )

    def profile_values(self, values, x) -> np.ndarray:
        """f(x) at the points x (numbers), for plots and tests."""
        _, profile, _ = self._functions
        fn = profile.map(len(np.atleast_1d(x)))
        return np.array(fn(np.asarray(values, dtype=float), np.atleast_1d(x)), dtype=float).ravel()

    def end_values(self, values) -> dict[str, float]:
        """Heel and toe x, and the hindfoot/forefoot split points, in numbers."""
        return dict(self._end_values(tuple(float(v) for v in np.ravel(values))))

    @functools.lru_cache(maxsize=1024)
    def _end_values(self, values: tuple) -> tuple:
        _, _, ends = self._functions
        heel, toe, hind, fore = np.array(ends(np.asarray(values, dtype=float)), dtype=float).ravel()
        return (("heel", heel), ("toe", toe), ("hindfoot_end", hind), ("forefoot_start", fore))


class PointGeometry(FootGeometry):
    phase_kinds = (SegmentKind.PIVOT,)
    phase_names = ("ankle",)
    n_params = 0

    def _phases(self, p):
        return [], [_pivot(0, 0, 0)]

    def _profile(self, p, x):
        # A point foot has no extent; report the ankle height.
        return 0 * x

    def _ends(self, p):
        return 0, 0


class RolloverGeometry(FootGeometry):
    """Three C1-joined parabolas, eq 3.1-3.6 (see `RolloverFoot`)."""

    PARAMETERS = ("hindfoot_gain", "midfoot_gain", "forefoot_gain", "hindfoot_length", "midfoot_length",
                  "forefoot_length", "midfoot_vertex_offset", "midfoot_centre")
    """The order of the parameter vector (`RolloverFoot`'s values)."""
    n_params = len(PARAMETERS)

    def __init__(self, has_midfoot: bool):
        self.has_midfoot = has_midfoot
        if has_midfoot:
            self.phase_kinds = (SegmentKind.PIVOT,) + (SegmentKind.PARABOLA,) * 3 + (SegmentKind.PIVOT,)
            self.phase_names = ("heel", "hindfoot", "midfoot", "forefoot", "toe")
        else:
            self.phase_kinds = (SegmentKind.PIVOT,) + (SegmentKind.PARABOLA,) * 2 + (SegmentKind.PIVOT,)
            self.phase_names = ("heel", "hindfoot", "forefoot", "toe")

    def _unpack(self, p):
        r_h, r_m, r_f, l_h, l_m, l_f, h, c = (p[i] for i in range(self.n_params))
        if self.has_midfoot:
            s2, s3 = c - l_m / 2, c + l_m / 2
            # Midfoot through the ankle with its vertex at x = h (eq 3.2).
            mid = (h, -h**2 / r_m, r_m)
            t2, t3 = 2 * (s2 - h) / r_m, 2 * (s3 - h) / r_m
            sigma_mid = -parabola_arc(r_m, -2 * h / r_m)
            sigma2 = sigma_mid + parabola_arc(r_m, t2)
            sigma3 = sigma_mid + parabola_arc(r_m, t3)
            y2 = mid[1] + (s2 - h) ** 2 / r_m
            y3 = mid[1] + (s3 - h) ** 2 / r_m
        else:
            s2 = s3 = 0
            t2 = t3 = 0
            sigma2 = sigma3 = 0
            y2 = y3 = 0
            mid = None
        # Vertices of hindfoot and forefoot from slope continuity (eq 3.3-3.6).
        hind = (s2 - r_h * t2 / 2, y2 - r_h * t2**2 / 4, r_h)
        fore = (s3 - r_f * t3 / 2, y3 - r_f * t3**2 / 4, r_f)
        sigma_hind = sigma2 - parabola_arc(r_h, t2)
        sigma_fore = sigma3 - parabola_arc(r_f, t3)
        s1, s4 = s2 - l_h, s3 + l_f
        return dict(s1=s1, s2=s2, s3=s3, s4=s4, t2=t2, t3=t3, mid=mid, hind=hind, fore=fore,
                    sigma_mid=None if mid is None else sigma_mid,
                    sigma_hind=sigma_hind, sigma_fore=sigma_fore)

    def _phases(self, p):
        g = self._unpack(p)
        xh, yh, r_h = g["hind"]
        xf, yf, r_f = g["fore"]
        t1 = 2 * (g["s1"] - xh) / r_h
        t4 = 2 * (g["s4"] - xf) / r_f
        heel = _pivot(g["s1"], yh + (g["s1"] - xh) ** 2 / r_h, g["sigma_hind"] + parabola_arc(r_h, t1))
        toe = _pivot(g["s4"], yf + (g["s4"] - xf) ** 2 / r_f, g["sigma_fore"] + parabola_arc(r_f, t4))
        hind = _segment(xh, yh, r_h, 0, g["sigma_hind"])
        fore = _segment(xf, yf, r_f, 0, g["sigma_fore"])
        if self.has_midfoot:
            xm, ym, r_m = g["mid"]
            mid = _segment(xm, ym, r_m, 0, g["sigma_mid"])
            bounds = [ca.atan(t1), ca.atan(g["t2"]), ca.atan(g["t3"]), ca.atan(t4)]
            return bounds, [heel, hind, mid, fore, toe]
        return [ca.atan(t1), 0 * t1, ca.atan(t4)], [heel, hind, fore, toe]

    def _profile(self, p, x):
        g = self._unpack(p)
        xh, yh, r_h = g["hind"]
        xf, yf, r_f = g["fore"]
        y_hind = yh + (x - xh) ** 2 / r_h
        y_fore = yf + (x - xf) ** 2 / r_f
        if self.has_midfoot:
            xm, ym, r_m = g["mid"]
            y_mid = ym + (x - xm) ** 2 / r_m
            return ca.if_else(x < g["s2"], y_hind, ca.if_else(x <= g["s3"], y_mid, y_fore))
        return ca.if_else(x < 0, y_hind, y_fore)

    def _ends(self, p):
        g = self._unpack(p)
        return g["s1"], g["s4"]

    def hind_fore_split(self, p):
        g = self._unpack(p)
        return g["s2"], g["s3"]


class ParabolaGeometry(FootGeometry):
    """Eq 4.20 with arc-length ends (see `ParabolaFoot`)."""

    phase_kinds = (SegmentKind.PIVOT, SegmentKind.PARABOLA, SegmentKind.PIVOT)
    phase_names = ("heel", "parabola", "toe")
    PARAMETERS = ("gain", "vertex_offset", "hindfoot_arc", "forefoot_arc")
    n_params = len(PARAMETERS)

    def _unpack(self, p):
        r, h, arc_h, arc_f = (p[i] for i in range(self.n_params))
        sigma_vertex = -parabola_arc(r, -2 * h / r)  # arc coordinate of the vertex
        t1 = parabola_tangent_at_arc(r, -arc_h - sigma_vertex)
        t4 = parabola_tangent_at_arc(r, arc_f - sigma_vertex)
        return r, h, sigma_vertex, t1, t4

    def _phases(self, p):
        r, h, sigma_vertex, t1, t4 = self._unpack(p)
        y_vertex = -h**2 / r
        heel = _pivot(h + r * t1 / 2, y_vertex + r * t1**2 / 4, -p[2])
        toe = _pivot(h + r * t4 / 2, y_vertex + r * t4**2 / 4, p[3])
        body = _segment(h, y_vertex, r, 0, sigma_vertex)
        return [ca.atan(t1), ca.atan(t4)], [heel, body, toe]

    def _profile(self, p, x):
        r, h = p[0], p[1]
        return (x - h) ** 2 / r - h**2 / r

    def _ends(self, p):
        r, h, _, t1, t4 = self._unpack(p)
        return h + r * t1 / 2, h + r * t4 / 2


class ArcGeometry(FootGeometry):
    """A circle of radius R centred on the leg axis at (0, R)."""

    phase_kinds = (SegmentKind.PIVOT, SegmentKind.CIRCLE, SegmentKind.PIVOT)
    phase_names = ("heel", "arc", "toe")
    PARAMETERS = ("radius", "hindfoot_arc", "forefoot_arc")
    n_params = len(PARAMETERS)

    def _phases(self, p):
        radius, arc_h, arc_f = p[0], p[1], p[2]
        th1, th4 = -arc_h / radius, arc_f / radius
        heel = _pivot(radius * ca.sin(th1), radius - radius * ca.cos(th1), -arc_h)
        toe = _pivot(radius * ca.sin(th4), radius - radius * ca.cos(th4), arc_f)
        body = _segment(0, radius, 0, radius, 0)
        return [th1, th4], [heel, body, toe]

    def _profile(self, p, x):
        radius = p[0]
        # Beyond the quarter circle the profile is continued flat at the centre height.
        return radius - ca.sqrt(ca.fmax(radius**2 - x**2, 0))

    def _ends(self, p):
        radius, arc_h, arc_f = p[0], p[1], p[2]
        return -radius * ca.sin(arc_h / radius), radius * ca.sin(arc_f / radius)


@functools.lru_cache(maxsize=None)
def foot_geometry(structure: tuple) -> FootGeometry:
    """The (cached) geometry object of a foot structure (see `_Foot.structure`)."""
    kind = FootKind(structure[0])
    if kind is FootKind.POINT:
        return PointGeometry()
    if kind is FootKind.ROLLOVER:
        return RolloverGeometry(has_midfoot=bool(structure[1]))
    if kind is FootKind.PARABOLA:
        return ParabolaGeometry()
    return ArcGeometry()


QUARTER_TURN = math.pi / 2
