"""The pseudo-arclength core, for any curve F(w) = 0 with w = (z, scaled lambda):
tangent predictor, Newton corrector on the curve and the arclength condition
(Keller 1977), step control, and location of the test functions' sign changes by
regula falsi on the arclength (docs/theory/continuation.md).  Nothing here knows
about gaits: `gaits.Continuation` adds them."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from gaitopt.continuation.branch import (
    MARGINS,
    Branch,
    BranchEnd,
    BranchPoint,
    ContinuationSettings,
    SpecialAction,
    SpecialKind,
    SpecialPoint,
    test_kind,
)
from gaitopt.continuation.corrector import (
    TangentError,
    correct,
    parameter_tangent,
    tangent,
)
from gaitopt.model.keys import ProblemError


class StepAction(enum.Enum):
    """What the continuation does after an event (the answer of `handle`)."""

    CONTINUE = "continue past the event"
    STOP = "end the branch"
    NEW_CURVE = "continue on a rebuilt curve"


@dataclass(frozen=True)
class NextStep:
    """`handle`'s answer: the action, and for NEW_CURVE the rebuilt curve with the
    located point on it (`w`) and the tangent there (`t`)."""

    action: StepAction
    curve: object | None = None
    w: np.ndarray | None = None
    t: np.ndarray | None = None


CONTINUE = NextStep(StepAction.CONTINUE)


STOP = NextStep(StepAction.STOP)


class _LeftValidRange(Exception):
    def __init__(self, value, reason):
        super().__init__(reason)
        self.value, self.reason = value, reason


@dataclass
class _State:
    w: np.ndarray
    t: np.ndarray
    point: BranchPoint


def closes(w0, w_prev, w_new) -> bool:
    """Whether the step from w_prev to w_new passes the branch's start w0 again, within a
    quarter of its length (points as `ArclengthContinuation.loop_coordinates`)."""
    if w0 is None or w_prev is None or w_new is None or len(w_new) != len(w0):
        return False
    chord = w_new - w_prev
    length = float(np.linalg.norm(chord))
    if length == 0:
        return False
    u = float(np.clip(np.dot(w0 - w_prev, chord) / length**2, 0.0, 1.0))
    return float(np.linalg.norm(w_prev + u * chord - w0)) < 0.25 * length


class ArclengthContinuation:
    """The predictor-corrector loop, step control and event location, for any curve.

    A curve has `n`, `terms(w)` -> (F, dF/dw), `value(w)` (the parameter),
    `feasible(w)`.  Subclasses give `evaluate` (a point with its test functions)
    and `handle` (what an event does).  The test "turning", the parameter
    component of the unit tangent, is added to every point: its sign change is a
    turning point (fold) of the curve.
    """

    def __init__(self, settings: ContinuationSettings, scale: float, target: float,
                 on_point: Callable[[Branch, BranchPoint], None] | None = None):
        self.settings, self.scale, self.target = settings, scale, target
        self.on_point = on_point or (lambda branch, point: None)
        self._refused = None  # why the last trial's parameters were refused, if they were
        self.origin = None    # where the range starts: the first branch's start

    # hooks
    def evaluate(self, curve, w, residual, arclength, jacobian=None) -> BranchPoint:
        """The branch point at w (`jacobian`: the curve's Jacobian there, when known)."""
        return BranchPoint(curve.value(w), None, arclength, {})

    def handle(self, branch, curve, name, w, point, state, t_new):
        kind = SpecialKind.FOLD if name == "turning" else test_kind(name)
        self._accept(branch, point)
        self._special(branch, kind, point.parameter, "the branch turns back (fold)" if name == "turning"
                      else name, SpecialAction.CONTINUES, point)
        return CONTINUE

    def after_step(self, curve, w, point):
        """A chance to rebuild the curve (e.g. remesh); returns (curve, w) or None."""
        return None

    # machinery
    def _point(self, curve, w, residual, arclength, t, jacobian=None):
        try:
            point = self.evaluate(curve, w, residual, arclength, jacobian)
        except ProblemError as error:
            raise _LeftValidRange(curve.value(w), error.reason) from None
        point.tests["turning"] = float(t[-1])
        return point

    def _correct_at(self, curve, state: _State, s):
        # A re-derived walker refuses values its problem file cannot take (a mass below 0): such a
        # trial fails like a corrector that does not converge, and the step shrinks towards the edge.
        try:
            w, iterations, residual, jac = correct(curve, state.w + s * state.t, state.t, self.settings.tol,
                                                   self.settings.max_iterations)
            if w is None:
                return None
        except ProblemError as error:
            self._refused = error.reason
            return None
        self._refused = None
        try:
            t = tangent(jac, state.t)
        except TangentError:   # a trial without a tangent fails like one that does not converge
            return None
        try:
            point = self._point(curve, w, residual, state.point.arclength + s, t, jac)
        except _LeftValidRange as stop:   # the corrector converged onto values the problem cannot take
            self._refused = stop.reason
            return None
        return w, t, point, iterations

    def _at_target(self, curve, state: _State):
        """The point at the end of the range itself, by Newton with the parameter fixed there
        from where the predictor reaches it: for a trial past the end that was refused (the
        end of the range a valid value, the values beyond it not).  None if it fails."""
        rate = state.t[-1] * self.scale
        s = (self.target - state.point.parameter) / rate if rate else -1.0
        if not s > 0:
            return None
        return self._solve_at_target(curve, state.w + s * state.t, state.t, state.point.arclength + s)

    def _solve_at_target(self, curve, guess, direction, arclength):
        """Newton from `guess` with the parameter fixed at the end of the range; (w, t, point)
        or None.  The located end (regula falsi on the arclength) is within locate_tol of
        --to on either side; the branch's last point is the end itself."""
        predicted = guess.copy()
        predicted[-1] = scaled(self.target, self.scale)
        fixed = np.zeros(curve.n + 1)
        fixed[-1] = 1.0
        try:
            w, _, residual, jac = correct(curve, predicted, fixed, self.settings.tol, self.settings.max_iterations)
            if w is None:
                return None
            t = tangent(jac, direction)
            return w, t, self._point(curve, w, residual, arclength, t, jac)
        except (ProblemError, TangentError, _LeftValidRange):
            return None

    def _passes_target(self, curve, state: _State, ds) -> bool:
        """Does the predictor's step of ds reach the end of the range?"""
        reached = curve.value(state.w + ds * state.t)
        return (reached - self.target) * (state.point.parameter - self.target) <= 0

    def _range_end(self, branch: Branch, point: BranchPoint) -> None:
        self._accept(branch, point)
        self._ends_at(branch, point)

    def _at_or_past_end(self, value: float) -> bool:
        """On the end of the range (within locate_tol) or past it, seen from its start: a
        doubled branch born past --to, or an event located on --to, goes no further (a trial's
        doubled branch ran from 4.3923 to 12.3 deg for --to 4.392)."""
        return self.origin is not None and ((value - self.target) * (self.origin - self.target) < 0
                                            or self._on_end(value))

    def _on_end(self, value: float) -> bool:
        """Within locate_tol (relative beyond 1) of the end of the range."""
        return abs(value - self.target) <= self.settings.locate_tol * max(1.0, abs(self.target))

    def _ends_at(self, branch: Branch, point: BranchPoint) -> None:
        """The branch ends at its last point, accepted already, on or past the range's end."""
        past = "" if self._on_end(point.parameter) else f" (this branch's point at {point.parameter:.8g} lies past it)"
        self._special(branch, SpecialKind.RANGE_END, self.target, f"the end of the range, "
                      f"{branch.parameter} = {self.target:g}{past}", SpecialAction.STOPS, point)
        branch.end, branch.end_reason = BranchEnd.RANGE_COVERED, branch.special[-1].label

    def _locate(self, curve, state: _State, ds, name, a_value, b_value, target=None):
        """Regula falsi (Illinois) on the arclength for test `name` (or the parameter
        reaching `target`) between the state and +ds; returns (w, t, point)."""
        lo, hi, f_lo, f_hi = 0.0, ds, a_value, b_value
        # The answer is the trial closest to the zero on the far side of it, so that
        # continuing from it does not meet the same sign change again.
        best, after, side = None, None, 0
        far = np.sign(b_value)
        for _ in range(80):
            s = hi - f_hi * (hi - lo) / (f_hi - f_lo) if f_hi != f_lo else 0.5 * (lo + hi)
            if not (min(lo, hi) < s < max(lo, hi)):
                s = 0.5 * (lo + hi)
            trial = self._correct_at(curve, state, s)
            if trial is None:
                trial = self._correct_at(curve, state, 0.5 * (lo + hi))
                if trial is None:
                    return best
            w, t, point, _ = trial
            value = point.parameter - target if target is not None else point.tests.get(name, np.nan)
            best = (w, t, point)
            if np.sign(value) == far or value == 0:
                after = best
            if not np.isfinite(value) or value == 0:
                return after or best
            if np.sign(value) == np.sign(f_lo):
                lo, f_lo = s, value
                if side == -1:
                    f_hi /= 2
                side = -1
            else:
                hi, f_hi = s, value
                if side == 1:
                    f_lo /= 2
                side = 1
            bracket = abs((state.w + hi * state.t)[-1] - (state.w + lo * state.t)[-1]) * self.scale
            if (target is not None and abs(value) < self.settings.locate_tol) or \
                    (target is None and bracket < self.settings.locate_tol):
                return after or best
        return after or best

    def follow(self, branch: Branch, curve, w, direction: float, residual: float = 0.0):
        if self.origin is None:
            self.origin = curve.value(w)
        try:
            self._follow(branch, curve, w, direction, residual)
        except TangentError as error:   # a numerical failure, at the last point accepted
            last = branch.points[-1] if branch.points else None
            value = last.parameter if last is not None else curve.value(w)
            self._special(branch, SpecialKind.FAILURE, value, str(error), SpecialAction.STOPS, last)
            branch.end, branch.end_reason = BranchEnd.FAILURE, str(error)
        except _LeftValidRange as stop:
            self._special(branch, SpecialKind.INVALID, stop.value, "the parameters leave the range "
                          f"the problem allows: {stop.reason}", SpecialAction.STOPS,
                          branch.points[-1] if branch.points else None)
            branch.end, branch.end_reason = BranchEnd.INVALID, stop.reason

    def _follow(self, branch: Branch, curve, w, direction: float, residual: float = 0.0):
        # Long by design: the predictor-corrector loop of the module docstring on one page, so that
        # step control, range end and events read in order.
        settings = self.settings
        try:
            t = parameter_tangent(curve, w, direction)
        except TangentError:   # the start is a point of the branch, the only one
            self._accept(branch, self._point(curve, w, residual, 0.0, np.full(curve.n + 1, np.nan)))
            raise
        state = _State(w, t, self._point(curve, w, residual, 0.0, t))
        self._accept(branch, state.point)
        if self.stops_at_start(branch, state.point):
            return
        if self._at_or_past_end(state.point.parameter):   # a branch switched onto on or past --to
            self._ends_at(branch, state.point)
            return
        start = self.loop_coordinates(curve, w, state.point)
        ds = settings.step
        rounds = 0
        while len(branch.points) < settings.max_points:
            rounds += 1
            if rounds > 20 * settings.max_points:  # a safety net: never loop without progress
                self._special(branch, SpecialKind.FAILURE, state.point.parameter, "the continuation "
                              "made no progress", SpecialAction.STOPS, state.point)
                branch.end, branch.end_reason = BranchEnd.FAILURE, "the continuation made no progress"
                return
            trial = self._correct_at(curve, state, ds)
            if trial is None and self._refused and self._passes_target(curve, state, ds):
                end = self._at_target(curve, state)   # the values past the end are refused, the end is not
                if end is not None and not self._sign_changes(state.point, end[2]):
                    self._range_end(branch, end[2])
                    return
            if trial is None:
                ds *= settings.shrink
                if ds < settings.min_step and self._refused:
                    raise _LeftValidRange(state.point.parameter, self._refused)
                if ds < settings.min_step:
                    reason = (f"the step size fell below {settings.min_step:g}: the corrector does not "
                              "converge beyond this point")
                    self._special(branch, SpecialKind.STEP_FLOOR, state.point.parameter, reason, SpecialAction.STOPS,
                                  state.point)
                    branch.end, branch.end_reason = BranchEnd.STEP_FLOOR, reason
                    return
                continue
            w_new, t_new, point, iterations = trial
            events = self._sign_changes(state.point, point)
            lam_old, lam_new = state.point.parameter, point.parameter
            end = None
            if (lam_new - self.target) * (lam_old - self.target) < 0 or lam_new == self.target:
                end = self._locate(curve, state, ds, None, lam_old - self.target, lam_new - self.target,
                                   target=self.target)
                if end is not None:
                    end = self._solve_at_target(curve, end[0], end[1], end[2].arclength) or end
                # Events in the same interval count only if they come before the end.
                if end is not None:
                    events = self._sign_changes(state.point, end[2])
            if end is not None and not events:
                self._range_end(branch, end[2])
                return
            if events:
                name, a_value, b_value = events[0]
                located = self._locate(curve, state, ds, name, a_value, b_value)
                if located is not None and test_kind(name) in MARGINS:
                    located, name = self._earlier_event(curve, state, ds, located, name)
                if located is None:   # the failure is recorded at the last point of the branch
                    reason = (f"could not locate the {name} event between {branch.parameter} = "
                              f"{lam_old:.8g} and {lam_new:.8g}")
                    self._special(branch, SpecialKind.FAILURE, lam_old, reason, SpecialAction.STOPS, state.point)
                    branch.end, branch.end_reason = BranchEnd.FAILURE, reason
                    return
                w_event, t_event, event_point = located
                answer = self.handle(branch, curve, name, w_event, event_point, state, t_event)
                if answer.action is StepAction.STOP:
                    return
                if answer.action is StepAction.NEW_CURVE:  # e.g. a new phase sequence
                    curve, w_event, t_event = answer.curve, answer.w, answer.t
                    ds = min(ds, settings.step)
                    # Compare the next point with this one on the new curve: the test
                    # functions are the new phase sequence's.
                    fresh = self._point(curve, w_event, 0.0, event_point.arclength, t_event)
                    # The last point on the old curve's side: the located point lies just past the
                    # margin, where the old phase sequence no longer holds and its multipliers can
                    # have jumped with the contact geometry.
                    before = state.point
                    if self.across_new_curve(branch, curve, w_event, before, fresh):
                        return
                    state = _State(w_event, t_event, fresh)
                    continue
                # Continue from the located point, past the sign change (also when the
                # event was discarded, e.g. a real reciprocal pair of multipliers).
                if self._closed(branch, start, curve, state, w_event, event_point):
                    return
                if self._at_or_past_end(event_point.parameter):
                    if not branch.points or branch.points[-1] is not event_point:   # an event passed by
                        self._accept(branch, event_point)
                    self._ends_at(branch, event_point)
                    return
                state = _State(w_event, t_event, event_point)
                continue
            if not self.valid(branch, point):
                return
            rebuilt = self.after_step(curve, w_new, point)
            if rebuilt is not None:  # new unknowns (remeshed): a fresh tangent, same direction
                curve, w_new = rebuilt
                t_new = parameter_tangent(curve, w_new, np.sign(t_new[-1]))
            self._accept(branch, point)
            if self._closed(branch, start, curve, state, w_new, point):
                return
            state = _State(w_new, t_new, point)
            if iterations <= settings.easy_iterations:
                ds = min(ds * settings.grow, settings.max_step)
            elif iterations >= settings.max_iterations - 1:
                ds = max(ds * settings.shrink, settings.min_step)
        branch.end, branch.end_reason = BranchEnd.MAX_POINTS, f"{settings.max_points} points"

    def valid(self, branch, point) -> bool:
        return True

    def stops_at_start(self, branch, point) -> bool:
        """Whether the branch ends at its first point (recorded by the subclass): margins
        only fire when they turn negative, so a start already past one would go unnoticed."""
        return False

    def _closed(self, branch, start, curve, state, w_new, point) -> bool:
        """A closed branch (an isola, or the loop of an unequal-leg walker's period-2 gaits)
        ends where a step passes its start again, at least four points on: it would
        otherwise be walked round until its points ran out, its special points re-tagged."""
        if len(branch.points) < 5 or not closes(start, self.loop_coordinates(curve, state.w, state.point),
                                                self.loop_coordinates(curve, w_new, point)):
            return False
        branch.end, branch.end_reason = BranchEnd.CLOSED, (
            f"back at its start after {len(branch.points)} points: a closed loop, each of whose points and special "
            "points is recorded once")
        return True

    def loop_coordinates(self, curve, w, point):
        """The coordinates in which a branch is seen to come back to its start (`closes`):
        w itself here; a subclass whose unknowns change along the branch (remeshed, another
        phase sequence) gives coordinates that do not (None: not comparable)."""
        return np.array(w, dtype=float)

    def genuine(self, name, point) -> bool:
        """Whether a located sign change of test `name` at `point` is the event the test is
        for (a subclass may check, e.g., that a multiplier lies at -1 at a period doubling)."""
        return True

    def regular(self, point) -> bool:
        """Whether a located point is a regular point of the curve (a subclass may say it
        is not, e.g. a gait that failed its verification)."""
        return True

    def across_new_curve(self, branch, curve, w, before, after) -> bool:
        """Called where the curve is rebuilt at a located point (a new phase sequence):
        `before`, the last regular point on the old curve, against `after`, the same point
        on the new one, whose test functions are compared from here on.  A sign change
        between them is not located by the tests; a subclass reports it (recorded by it)
        and says whether the branch ends there."""
        return False

    def _sign_changes(self, previous: BranchPoint, point: BranchPoint) -> list:
        """Tests whose sign changed.  Margins (structure and physical tests: valid
        while positive) count only when they turn negative, also from a value
        within rounding of zero, i.e. from the boundary itself."""
        changes = []
        for name, b in point.tests.items():
            a = previous.tests.get(name)
            if a is None or not np.isfinite(a) or not np.isfinite(b):
                continue
            if test_kind(name) in MARGINS:
                if b < 0 and (a >= 0 or (a > -1e-8 and b < a)):
                    changes.append((name, max(a, 1e-300) if a >= 0 else a, b))
                continue
            if a * b < 0 or (b == 0 and a != 0):
                changes.append((name, a, b))
        names = [c[0] for c in changes]
        if "turning" in names and "fold" in names:
            changes = [c for c in changes if c[0] != "fold"]  # one fold, located by the turn
        order = {SpecialKind.SWING_CONTACT: 0, SpecialKind.LIFT_OFF: 0, SpecialKind.FRICTION: 0,
                 SpecialKind.TRAILING_CONTACT: 0, SpecialKind.STANCE_STOPS: 0, SpecialKind.STRIKE_GRAZES: 0,
                 SpecialKind.PHASE_CHANGE: 1}
        changes.sort(key=lambda c: order.get(test_kind(c[0]), 2))
        return changes

    def _earlier_event(self, curve, state, ds, located, name):
        """A margin (a phase change, lift-off) is handled before the other events of its step;
        but a multiplier event of the same step that lies before it along the branch (a
        period doubling 3e-4 deg before a phase change, found by a new user's trial) comes
        first: it is located between the start of the step and the margin's point, and the
        margin is met again in the next step.  If it cannot be located, or what is located is
        no such event (`genuine`), the margin stands: at a phase change the multipliers can
        jump, and their tests change sign at the margin's own zero (a border collision, where
        28 "period doublings" were put within 3e-9 of it, a new user's trial)."""
        earlier = [c for c in self._sign_changes(state.point, located[2]) if test_kind(c[0]) not in MARGINS]
        if not earlier:
            return located, name
        other, a_value, b_value = earlier[0]
        reach = located[2].arclength - state.point.arclength   # b_value is the test at the margin's point
        found = self._locate(curve, state, reach, other, a_value, b_value) if 0 < reach <= ds else None
        if found is None or found[2].arclength > located[2].arclength or not self.genuine(other, found[2]):
            return located, name
        return found, other

    def _accept(self, branch: Branch, point: BranchPoint):
        branch.points.append(point)
        self.on_point(branch, point)

    def _special(self, branch, kind, value, label, action, point, eigenvector=None):
        special = SpecialPoint(kind, value, label, action, point, eigenvector)
        branch.special.append(special)
        if point is not None:
            point.labels.append(special.point_label)
        return special


def scaled(value: float, scale: float) -> float:
    """The scaled parameter x with x * scale == value where a float near value / scale has it
    (value / scale alone can miss by an ulp: a branch from 3 to 3.3 ended at 3.3000000000000003)."""
    x = value / scale
    for _ in range(4):
        if x * scale == value:
            break
        x = np.nextafter(x, math.inf if (value - x * scale) / scale > 0 else -math.inf)
    return float(x if x * scale == value else value / scale)
