"""Curves of special points in two parameters: locate a fold, period doubling or
Neimark-Sacker point in KEY1, then follow it in KEY2 by pseudo-arclength continuation
of the minimally augmented system (`special_curve`), with the codimension-2 points on
it located by their test functions (docs/theory/two-parameter.md).

Test functions along a curve, on the multipliers other than the critical one(s)
(MatCont's for maps; Govaerts et al. 2007, Kuznetsov 2004 ch. 9):

* fold curve: fold-flip LPPD, another multiplier through -1, prod(mu + 1); 1:1
  resonance R1, another through +1, prod(mu - 1); fold-Neimark-Sacker LPNS, another
  complex pair through the unit circle, mu_a mu_b - 1;
* period-doubling curve: LPPD prod(mu - 1); 1:2 resonance R2 prod(mu + 1); PDNS
  mu_a mu_b - 1;
* Neimark-Sacker curve (the pair exp(+-i angle)): R1 angle = 0 and R2 angle = pi (to
  `RESONANCE_TOL`), where the curve ends on a fold or period-doubling curve; R3 angle =
  2 pi / 3, R4 angle = pi / 2; LPNS and PDNS the remaining multiplier through +1 or -1.

Degeneracies of the normal form (cusp, generalised flip, Chenciner) need third
derivatives and are not detected.  The curve's own turning points in KEY2 are
reported (TP), and it ends, like a branch, at lift-off, the friction limit, a
premature swing-foot contact or a trailing foot that no longer leaves the slope; where
the phase structure changes it goes on along the new phase sequence.  Every point's gait
is verified by an independent simulation.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from gaitopt.base.options import with_options
from gaitopt.continuation.bordered import Condition
from gaitopt.continuation.branch import (
    STOPPING,
    BranchEnd,
    ContinuationSettings,
    SpecialAction,
    SpecialKind,
    test_kind,
)
from gaitopt.continuation.core import CONTINUE, STOP
from gaitopt.continuation.curve_result import CurvePoint, SpecialCurve
from gaitopt.continuation.gait_curve import physical_tests, structure_tests
from gaitopt.continuation.gaits import Continuation, continue_gait
from gaitopt.continuation.multiplier_events import doubles_its_half, multiplier_text
from gaitopt.continuation.parameter_pair import ParameterPair
from gaitopt.continuation.parameters import refused_value
from gaitopt.continuation.saved import rebuild
from gaitopt.continuation.special_curve import SpecialPointCurve, locate
from gaitopt.continuation.strides import as_stride, check_stride_period, leg_changing
from gaitopt.model.problem import Problem
from gaitopt.periodic.gait import Gait
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.settings import (
    GaitError,
    NoGaitError,
    OrbitSettings,
    check_continuous,
)
from gaitopt.periodic.shooting import parameter_vector

KIND_OF = {Condition.FOLD: SpecialKind.FOLD, Condition.PERIOD_DOUBLING: SpecialKind.PERIOD_DOUBLING,
           Condition.NEIMARK_SACKER: SpecialKind.NEIMARK_SACKER}

ENDS_NEIMARK_SACKER = {SpecialKind.RESONANCE_1_1, SpecialKind.RESONANCE_1_2}
RESONANCE_TOL = 1e-6
"""rad: a Neimark-Sacker curve's pair is at +1 or -1 (and the curve ends) within this angle."""
"""Where a Neimark-Sacker curve ends: its pair meets at +1 or -1."""


def codim2_tests(condition: Condition, multipliers, angle: float) -> dict:
    """The test functions of the module docstring at one point."""
    mu = np.asarray(multipliers, dtype=complex)
    if condition.complex:
        pair = np.exp(1j * angle)
        first = int(np.argmin(np.abs(mu - pair)))
        others = [i for i in range(len(mu)) if i != first]
        second = min(others, key=lambda i: abs(mu[i] - np.conj(pair))) if others else first
        rest = np.delete(mu, sorted({first, second}))
        # Past a 1:1 (1:2) resonance the system is solved by angle = 0 (pi) identically, the
        # fold (period-doubling) curve: the resonance is where the angle reaches that value
        # (to RESONANCE_TOL).  It is a singular point of this system, so it is located
        # roughly (docs/theory/two-parameter.md).
        tests = {"resonance_1_1": abs(angle) - RESONANCE_TOL, "resonance_1_2": math.pi - RESONANCE_TOL - abs(angle),
                 "resonance_1_3": abs(angle) - 2 * math.pi / 3, "resonance_1_4": abs(angle) - math.pi / 2}
        if len(rest):
            tests["fold_neimark_sacker"] = float(np.prod(rest - 1).real)
            tests["flip_neimark_sacker"] = float(np.prod(rest + 1).real)
        return tests
    critical = condition.multiplier()
    rest = np.delete(mu, int(np.argmin(np.abs(mu - critical)))) if len(mu) else mu
    fold = condition is Condition.FOLD
    tests = {"fold_flip": float(np.prod(rest + 1 if fold else rest - 1).real),
             "resonance_1_1" if fold else "resonance_1_2": float(np.prod(rest - critical).real)}
    pairs = [rest[i] * rest[j] - 1 for i in range(len(rest)) for j in range(i + 1, len(rest))]
    if pairs:
        tests["fold_neimark_sacker" if fold else "flip_neimark_sacker"] = float(np.prod(pairs).real)
    return tests


class SpecialCurveContinuation(Continuation):
    """Follows a `SpecialPointCurve` in KEY2; phase changes, remeshing and the physical
    stops as a branch's (`Continuation`)."""

    def __init__(self, pair: ParameterPair, condition: Condition, start: Gait, target: float,
                 settings: ContinuationSettings, orbit: OrbitSettings, on_point=None, stop_at=()):
        super().__init__(pair.base, pair.second, start, target, settings, orbit, on_point)
        self.pair, self.condition, self.stop_at = pair, condition, frozenset(stop_at)

    def evaluate(self, curve, w, residual, arclength, jacobian=None) -> CurvePoint:
        gait = curve.gait(w, residual, jacobian)
        tests = codim2_tests(self.condition, gait.floquet_multipliers, curve.angle(w)) \
            if len(gait.floquet_multipliers) else {}
        tests.update(structure_tests(curve, w))
        tests.update(physical_tests(curve, w))
        return CurvePoint(curve.value(w), gait, arclength, tests, first=curve.first_value(w), angle=curve.angle(w))

    def after_step(self, curve, w, point):
        rebuilt = super().after_step(curve, w, point)   # remeshed when the integration is too coarse
        if rebuilt is None:
            # The borders follow the null vectors; the curve, a set of points, is the same.
            curve.reborder(w)
        return rebuilt

    def handle(self, branch, curve, name, w_event, point, state, t_new):
        kind = SpecialKind.CURVE_TURN if name == "turning" else test_kind(name)
        if kind in STOPPING or kind is SpecialKind.PHASE_CHANGE:
            return super().handle(branch, curve, name, w_event, point, state, t_new)
        self._accept(branch, point)
        if kind is SpecialKind.CURVE_TURN:
            self._special(branch, kind, point.parameter, f"the curve turns back in {branch.parameter}",
                          SpecialAction.CONTINUES, point)
            return CONTINUE
        if kind in (SpecialKind.FOLD_NEIMARK_SACKER, SpecialKind.FLIP_NEIMARK_SACKER) and \
                not self.condition.complex and not _pair_on_circle(point.gait.floquet_multipliers):
            return CONTINUE   # a real reciprocal pair also zeroes mu_a mu_b - 1: not a bifurcation
        ends = (self.condition.complex and kind in ENDS_NEIMARK_SACKER) or kind in self.stop_at
        if self.condition.complex and kind in ENDS_NEIMARK_SACKER:
            refined = self._resonance_on_the_real_curve(curve, kind, w_event, point)
            if refined is not None:
                branch.points[-1] = point = refined
        label = f"{kind.value} at {branch.parameter} = {point.parameter:.8g}, " \
                f"{self.pair.first.name} = {point.first:.8g}"
        self._special(branch, kind, point.parameter, label + ("; the complex pair becomes real: the "
                      "Neimark-Sacker curve ends" if ends else ""),
                      SpecialAction.STOPS if ends else SpecialAction.CONTINUES, point)
        if ends:
            branch.end, branch.end_reason = BranchEnd.STOPPED, branch.special[-1].label
            return STOP
        return CONTINUE


    def across_new_curve(self, branch, curve, w, before, after) -> bool:
        """Where a phase appears or vanishes, the return map's Jacobian jumps (it is only
        piecewise smooth): if the gait on the new phase sequence has no multiplier at the
        curve's critical value, the special point does not go on across the border (a
        border collision) and the curve ends there, rather than being corrected onto some
        other point of the new sequence and back again."""
        if not after.gait.converged or has_critical(curve, w, after.gait):
            return False
        mu = np.asarray(after.gait.floquet_multipliers)
        critical = curve.multiplier(w)
        nearest = mu[np.argmin(np.abs(mu - critical))] if len(mu) else complex("nan")
        shown = multiplier_text(nearest, 6)
        label = (f"the {self.condition.value} curve ends at the phase change: at {branch.parameter} = "
                 f"{after.parameter:.8g}, {self.pair.first.name} = {after.first:.8g} the multipliers jump, and "
                 f"on the new phase sequence the one nearest {critical.real:g} is {shown} (a border collision "
                 "of the piecewise-smooth return map)" if not self.condition.complex else
                 f"the {self.condition.value} curve ends at the phase change: at {branch.parameter} = "
                 f"{after.parameter:.8g}, {self.pair.first.name} = {after.first:.8g} the multipliers jump off "
                 f"the unit circle (nearest {shown}; a border collision of the piecewise-smooth return map)")
        point = branch.points[-1]
        # The phase change here was recorded as continuing on the new sequence: it does not.
        for special in branch.special:
            if special.point is point and special.kind is SpecialKind.PHASE_CHANGE:
                before = special.point_label
                special.action = SpecialAction.STOPS
                point.labels[:] = [special.point_label if text == before else text for text in point.labels]
        self._special(branch, SpecialKind.BORDER_COLLISION, after.parameter, label, SpecialAction.STOPS, point)
        branch.end, branch.end_reason = BranchEnd.STOPPED, label
        return True

    def _resonance_on_the_real_curve(self, curve: SpecialPointCurve, kind: SpecialKind, w,
                                     point: CurvePoint) -> CurvePoint | None:
        """A 1:1 (1:2) resonance located where it is a regular point: on the fold (period-
        doubling) curve that the Neimark-Sacker curve's located end lies on (angle 0 or pi),
        by that curve's own test of the other multipliers, prod(mu - 1) (prod(mu + 1)),
        followed a short way each way from there."""
        real = Condition.FOLD if kind is SpecialKind.RESONANCE_1_1 else Condition.PERIOD_DOUBLING
        other = SpecialPointCurve(self.pair, curve.system, real, None, curve.scales, curve.settings)
        w_real = np.concatenate([w[:curve.n_z + 1], w[-1:]])
        other.border_afresh(w_real)
        settings = replace(self.settings, max_points=12, switch_branches=False)
        for direction in (1.0, -1.0):
            found = SpecialCurve(self.pair.second.name, point.gait.period)
            runner = SpecialCurveContinuation(self.pair, real, point.gait, point.parameter + direction * self.scale,
                                              settings, self.orbit, stop_at={kind})
            runner.follow(found, other, w_real.copy(), direction)
            resonance = [s.point for s in found.special if s.kind is kind and s.point is not None]
            if resonance:
                return resonance[0]
        return None


def has_critical(curve: SpecialPointCurve, w, gait: Gait, tol: float = 1e-6) -> bool:
    """The gait at w has the curve's critical multiplier; on a Neimark-Sacker curve a complex
    one (the augmented system is also solved by a real pair at +1 or -1, angle 0 or pi)."""
    mu, critical = np.asarray(gait.floquet_multipliers), curve.multiplier(w)
    if not len(mu) or np.min(np.abs(mu - critical)) > tol:
        return False
    return not curve.condition.complex or abs(np.sin(curve.angle(w))) > tol


def _pair_on_circle(multipliers) -> bool:
    return any(abs(m.imag) > 1e-6 and abs(abs(m) - 1) < 1e-3 for m in multipliers)


def starting_curve(pair: ParameterPair, condition: Condition, gait: Gait, scales, orbit: OrbitSettings):
    """The curve through `gait`'s system, bordered at its multiplier nearest the condition's,
    and the point w of `gait` on it (the angle from that multiplier)."""
    v1, v2 = pair.values(gait.problem)
    mu = np.asarray(gait.floquet_multipliers, dtype=complex)
    if condition.complex:
        pairs = mu[np.abs(mu.imag) > 1e-9]
        if not len(pairs):
            raise NoGaitError(f"no complex pair among the multipliers at {pair.first.name} = {v1:.8g} "
                              f"({', '.join(f'{m:.4g}' for m in mu)}): no Neimark-Sacker point to start from")
        angle = float(abs(np.angle(pairs[np.argmin(np.abs(np.abs(pairs) - 1))])))
    else:
        angle = None
    curve = SpecialPointCurve(pair, gait.system, condition, None, scales, orbit)
    w = curve.point(gait.z, v1, v2, angle)
    curve.border_afresh(w, gait.system.evaluate(gait.z, parameter_vector(gait.problem))[1])
    return curve, w


def within_range(parameter, problem: Problem, start: float, end: float) -> float:
    """`end`, or the value nearest it towards `start` (a value the key takes) that the key
    takes: a search's reach of +-50 % must not leave the key's range (slope_deg = 30 would
    reach 45, which is refused)."""
    if not refused_value(parameter, problem, end):
        return end
    good, bad = start, end
    for _ in range(60):   # bisection to the range's bound, to a double's resolution
        middle = 0.5 * (good + bad)
        good, bad = (good, middle) if refused_value(parameter, problem, middle) else (middle, bad)
    bound = round(good, 9)   # the bound itself where the range includes it (0, not 2.7e-19)
    return good if refused_value(parameter, problem, bound) else bound


def locate_special_point(pair: ParameterPair, condition: Condition, v1: float, v2: float,
                         settings: ContinuationSettings, orbit: OrbitSettings, scales, changing=()) -> tuple:
    """The special point in KEY1 near v1 at KEY2 = v2: (curve, w, residual, Jacobian, gait).

    Newton on the augmented system from the gait at v1, KEY1's steps at most a tenth of
    the reach (+-50 % of v1, at least +-0.5); if it does not converge within one such step
    of v1 onto a verified gait, a one-parameter continuation from v1 in KEY1 (both ways over
    the reach) finds the nearest special point of the kind, from which Newton starts again.
    `changing`: the parameters that make identical legs differ (the gait is then a stride)."""
    gait = solve(pair.problem_at(v1, v2), orbit if orbit.period is None else replace(orbit, attractor=None))
    k1, kind, reach = pair.first.name, KIND_OF[condition], max(0.5 * abs(v1), 0.5)
    if not gait.converged:
        raise NoGaitError(f"no gait at {k1} = {v1:g}, {pair.second.name} = {v2:g}: {gait.reason}")
    gait = as_stride(gait, orbit, list(changing))

    at_v2 = pair.problem_at(v1, v2)

    def located(start: Gait, near: float, within: float):
        curve, w = starting_curve(pair, condition, start, scales, orbit)
        found = locate(curve, w, settings.tol, 4 * settings.max_iterations, reach / 10)
        # A root of the augmented equations beyond the key's range is no walker's.
        if found is None or abs(curve.first_value(found[0]) - near) > within or \
                refused_value(pair.first, at_v2, curve.first_value(found[0])):
            return None
        at = curve.gait(found[0], found[1], found[2])
        return (curve, *found, at) if at.converged and has_critical(curve, found[0], at) else None

    # Newton from the gait at v1 is trusted within one of its steps only: farther, it can land
    # on another gait's point (a new user's trial: 1.3 deg away, where the gait walked at v1
    # has its own 0.39 deg away); the continuation of that gait finds its nearest.
    found = located(gait, v1, reach / 10)
    if found is not None:
        return found
    candidates, ends = [], []
    bounds = [within_range(pair.first, at_v2, v1, v1 + sign * reach) for sign in (-1, 1)]
    for end in bounds:
        if end == v1:   # v1 is at the end of the key's range
            continue
        branch = continue_gait(at_v2, k1, v1, end, replace(settings, switch_branches=False),
                               replace(orbit, period=gait.period), max_points=200)
        # (a 2K-step branch meeting the K-step gait it doubles marks that gait's doubling, not its own)
        candidates += [s.point for b in branch.all_branches() for s in b.special
                       if s.kind is kind and s.point is not None and s.point.gait.converged
                       and not doubles_its_half(s.point.gait, orbit)]
        ends.append(_reached(branch, gait.period))
    if not candidates:
        reached = [f"{b:g}" + (" (the end of its range)" if b != v1 + sign * reach else "")
                   for b, sign in zip(bounds, (-1, 1))]
        raise NoGaitError(f"no {kind.value} on the period-{gait.period} branch through {k1} = {v1:g} at "
                          f"{pair.second.name} = {v2:g}, followed in {k1} from {reached[0]} to {reached[1]}: it "
                          f"reaches {' and '.join(ends) if len(set(ends)) > 1 else ends[0] + ' both ways'}")
    nearest = min(candidates, key=lambda p: abs(p.parameter - v1))
    found = located(nearest.gait, nearest.parameter, reach / 10)
    if found is None:
        raise NoGaitError(f"the {kind.value} at {k1} = {nearest.parameter:.8g} found by continuation does not "
                          "solve the augmented system onto a verified gait")
    return found


def _reached(branch, period: int) -> str:
    """Where a branch of the K-step gait ended, for the message of a point not found."""
    if not branch.points:
        return "its start"
    last, value = (branch.special[-1] if branch.special else None), branch.points[-1].parameter
    if last is not None and last.kind is SpecialKind.PERIOD_DOUBLING and last.action is SpecialAction.STOPS:
        half = period // 2   # the doubled branch met the gait it doubles: that gait's point, not its own
        return (f"{value:.6g} (where it meets the period-{half} gait it doubles: that gait's period doubling, "
                f"followed with period {half}, --period {half})")
    return f"{value:.6g} ({branch.ending})"


def continue_special_point(problem: Problem, kind: Condition | str, params: tuple[str, str],
                           start: float, stop: float, second_start: float | None = None,
                           settings: ContinuationSettings = ContinuationSettings(),
                           orbit: OrbitSettings = OrbitSettings(), on_point=None, **options) -> SpecialCurve:
    """Locate the `kind` point in params[0] near `start` (at params[1] = `second_start`, or
    its value in `problem`) and follow it in params[1] to `stop` (module docstring).

    `orbit.period` picks the gait (default: the one the walker walks at the start);
    keyword `options` set fields of `settings`, as in `continue_gait`."""
    try:
        condition = Condition(kind)
    except ValueError:
        raise GaitError(f"continue_special_point: kind {kind!r} is not one of "
                        f"{', '.join(c.value for c in Condition)}") from None
    if isinstance(params, str) or len(params) != 2:
        raise GaitError(f"continue_special_point: params must be two keys (KEY1, KEY2), not {params!r}")
    settings = with_options(settings, options, "continue_special_point")
    check_continuous(problem, "two-parameter continuation")
    pair = ParameterPair.of(problem, *params)
    v2 = pair.second.value(problem) if second_start is None else float(second_start)
    if stop == v2:
        raise GaitError(f"continue_special_point: the range of {pair.second.name} is empty (it starts at {v2:g})")
    for a, b in ((start, v2), (start, stop)):   # values the problem file cannot take, before any work
        pair.problem_at(a, b)
    at = pair.problem_at(start, v2)
    changing = leg_changing(at, [(pair.first, start, start + max(0.5 * abs(start), 0.5)), (pair.second, v2, stop)])
    check_stride_period(orbit, changing)
    scale2 = max(abs(stop - v2), 1e-6)
    # Relative changes of both parameters weigh alike in the arclength.
    scales = (scale2 * max(abs(start), 1e-2) / max(abs(v2), 1e-2), scale2)
    curve, w, residual, jac, gait = locate_special_point(pair, condition, float(start), v2, settings, orbit, scales,
                                                         changing)
    result = SpecialCurve(pair.second.name, gait.period, settings=settings, condition=condition,
                          first_parameter=pair.first.name, pair=pair,
                          start={pair.first.name: float(start), pair.second.name: v2}, target=float(stop))
    runner = SpecialCurveContinuation(pair, condition, gait, stop, settings, orbit, on_point)
    curve.reborder(w)
    runner.follow(result, curve, w, np.sign(stop - v2), residual)
    result.tags()
    return result


def special_point_at(curve: SpecialCurve, value: float, orbit: OrbitSettings = OrbitSettings(),
                     near: CurvePoint | None = None) -> CurvePoint:
    """The curve's special point at KEY2 = `value` exactly: Newton on the augmented system
    from the curve's point `near` (default: its nearest in KEY2; a curve that turns back
    crosses `value` more than once, `crossings` lists where); NoGaitError if Newton does
    not converge there."""
    if not curve.points or curve.pair is None:
        raise NoGaitError("special_point_at: the curve has no points (or was not computed here)")
    nearest = near or min(curve.points, key=lambda p: abs(p.parameter - value))
    scales = (max(abs(nearest.first), 1e-2), max(abs(nearest.parameter), 1e-2))
    start = nearest.gait if nearest.gait.system is not None else rebuild(nearest.gait, "the curve's point")
    special, w = starting_curve(curve.pair, curve.condition, start, scales, orbit)
    w[-1] = value / scales[1]
    found = locate(special, w, 1e-11, 20)
    if found is None:
        raise NoGaitError(f"no {curve.condition.value} point at {curve.parameter} = {value:g} near the curve's "
                          f"point at {nearest.parameter:g}")
    w, residual, jac = found
    gait = special.gait(w, residual, jac)
    return CurvePoint(value, gait, math.nan, {}, first=special.first_value(w), angle=special.angle(w))


def crossings(curve: SpecialCurve, value: float) -> list[CurvePoint]:
    """The curve's points nearest each place where it crosses KEY2 = `value` (one per
    crossing, in the curve's order)."""
    points, found = curve.points, []
    for a, b in zip(points, points[1:]):
        if (a.parameter - value) * (b.parameter - value) <= 0:
            nearer = a if abs(a.parameter - value) <= abs(b.parameter - value) else b
            if not found or found[-1] is not nearer:
                found.append(nearer)
    return found
