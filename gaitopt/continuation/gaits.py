"""Pseudo-arclength continuation of periodic gaits, special points and branch switching
(docs/theory/continuation.md).

A branch is followed in (z, lambda): z the shooting unknowns of `orbit`,
lambda one scalar parameter (`ContinuationParameter`).  Each step predicts
along the unit tangent of the curve G(z, lambda) = 0 by an arclength ds and
corrects by Newton's method on G = 0 together with the pseudo-arclength
condition t . (w - w_predicted) = 0 (Keller 1977), so folds, where lambda turns
back, are passed.  ds grows after easy corrections and shrinks after failed
ones; lambda enters the arclength scaled by the continuation range.

At every accepted point the gait is described (descriptors, Floquet multipliers,
the independent verification) and a set of test functions is evaluated; a sign
change between two points is located by regula falsi on the arclength, each
trial point corrected onto the branch, to 1e-8 in the parameter:

* fold: a multiplier through +1, test prod(mu_i - 1), with the tangent's
  lambda component changing sign (the branch turns back);
* period doubling: a multiplier through -1, test prod(mu_i + 1);
* Neimark-Sacker: a complex pair through the unit circle, test
  prod_{i<j}(mu_i mu_j - 1) (a real reciprocal pair also zeroes it, and is
  discarded after location);
* the phase structure changing: the first phase of a step vanishing (the heel
  strike lands on a phase boundary) or the phase before it appearing, and the
  same at the end of the step, including the contact reaching an end of the
  roll-over shape (the heel or toe pivot appearing).  The branch continues: the
  shooting system is rebuilt for the new phase sequence at the located point;
* the physical limits, which end the branch (beyond them the orbit is not a walk
  of the model): lift-off, friction, a premature swing-foot contact, the trailing
  foot staying, the stance leg stopping (`hybrid.ground_contact`).

At a period doubling the branch can be switched onto the period-2K branch: the
period-2K system is solved slightly past it, on its unstable side, from the K-step
gait pushed along the critical eigenvector, with Newton deflated by the doubled
K-step gait; the new branch is continued, up to `max_period` or a step-size floor.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import replace
from typing import Callable

import numpy as np

from gaitopt.base.options import with_options
from gaitopt.continuation.branch import (
    STOP_LABELS,
    STOPPING,
    Branch,
    BranchEnd,
    BranchPoint,
    ContinuationSettings,
    SpecialAction,
    SpecialKind,
    SpecialPoint,
    test_kind,
)
from gaitopt.continuation.core import (
    CONTINUE,
    STOP,
    ArclengthContinuation,
    NextStep,
    StepAction,
    scaled,
)
from gaitopt.continuation.corrector import correct, tangent
from gaitopt.continuation.gait_curve import (
    GaitCurve,
    floquet_tests,
    physical_tests,
    structure_tests,
)
from gaitopt.continuation.multiplier_events import (
    critical_eigenvector,
    crossing_words,
    doubles_its_half,
    multipliers_text,
)
from gaitopt.continuation.parameters import (
    ContinuationParameter,
    continuation_parameter,
    refused_value,
)
from gaitopt.continuation.period_doubling import switch_period_doubling
from gaitopt.continuation.strides import as_stride, check_stride_period, leg_changing
from gaitopt.model.key_paths import plain_number
from gaitopt.model.keys import ProblemError
from gaitopt.model.problem import Problem, require_problem
from gaitopt.model.walker import WalkerModel
from gaitopt.periodic.gait import Gait
from gaitopt.periodic.guesses import finer_plan, guess_from_steps, phase_sequence
from gaitopt.periodic.orbit import solve, system_for
from gaitopt.periodic.phase_changes import changed_phases
from gaitopt.periodic.settings import (
    GaitError,
    NoGaitError,
    OrbitSettings,
    check_continuous,
)
from gaitopt.periodic.shooting import parameter_vector

START_MARGIN_TOL = 1e-8
"""A start gait's physical margins (`physical_tests`) may lie this far below zero and still
count as a walk: the rounding of a located limit's point, from which a branch is restarted."""

GENUINE_TOL = 1e-3
"""How near -1 (+1) a multiplier must lie where a period doubling (fold) is located; a located
event lies within about 1e-8 of it, and a jump of the multipliers at a phase change far from it."""


class Continuation(ArclengthContinuation):
    """Follows one gait branch (and, with switching, the branches it doubles into)."""

    def __init__(self, base: Problem, parameter: ContinuationParameter, start: Gait,
                 target: float, settings: ContinuationSettings = ContinuationSettings(),
                 orbit: OrbitSettings = OrbitSettings(),
                 on_point: Callable[[Branch, BranchPoint], None] | None = None):
        self.base, self.parameter, self.start, self.orbit = base, parameter, start, orbit
        self.start_value = parameter.value(start.problem)
        self.range_end = target
        super().__init__(settings, max(abs(target - self.start_value), 1e-6), target, on_point)

    def run(self, name: str = "1") -> Branch:
        """The branch from the start gait (named `name`) and those switched onto."""
        branch = Branch(self.parameter.name, self.start.period, name=name, start=self.start_value,
                        target=self.target)
        self._follow_gait(branch, self.start, np.sign(self.target - self.start_value))
        branch.tags()   # PD1, F1, ...: the names the tables, plots and --point use, set as the branch ends
        return branch

    def _follow_gait(self, branch, gait: Gait, direction: float):
        curve = GaitCurve(self.base, self.parameter, gait.system, self.scale, self.orbit)
        # The first branch from --from itself (the gait's slope in radians read back in degrees is
        # 3.0000000000000004 for 3); a switched branch from where it is born.
        value = self.start_value if gait is self.start else self.parameter.value(gait.problem)
        w = np.concatenate([gait.z, [scaled(value, self.scale)]])
        self.follow(branch, curve, w, direction, gait.residual)

    def evaluate(self, curve, w, residual, arclength, jacobian=None) -> BranchPoint:
        gait = curve.gait(w, residual, jacobian)
        tests = {}
        if len(gait.floquet_multipliers):
            tests.update(floquet_tests(gait))
        tests.update(structure_tests(curve, w))
        tests.update(physical_tests(curve, w))
        return BranchPoint(curve.value(w), gait, arclength, tests)

    def valid(self, branch, point) -> bool:
        if point.gait.converged:
            return True
        # The failed gait is not a point of the branch: the failure is recorded at its last point.
        last = branch.points[-1]
        reason = (f"the next gait, at {branch.parameter} = {point.parameter:.8g}, failed its verification "
                  f"without a detected event: {point.gait.reason}")
        self._special(branch, SpecialKind.FAILURE, last.parameter, reason, SpecialAction.STOPS, last)
        branch.end, branch.end_reason = BranchEnd.FAILURE, reason
        return False

    def stops_at_start(self, branch, point) -> bool:
        """A start gait past a physical limit is no walk of the model: the branch stops at it."""
        lift_off, friction = point.tests.get("lift_off", 1.0), point.tests.get("friction", 1.0)
        impact, trailing = point.tests.get("impact_lift_off", 1.0), point.tests.get("trailing_lift_off", 1.0)
        stops = point.tests.get("stance_stops", 1.0)
        # A restart from a located limit (LO, TC, ST, ...) lies within rounding of its zero, on
        # either side of it: -6.5e-11 m/s at TC1 of the Goswami walker.
        tol = START_MARGIN_TOL
        if lift_off >= -tol and friction >= -tol and impact >= -tol and trailing >= -tol and stops >= -tol:
            return False
        problem = point.gait.problem
        if lift_off < -tol:
            kind = SpecialKind.LIFT_OFF
            label = (f"the start gait is no walk of the model: its stance foot's normal ground reaction "
                     f"falls to {lift_off:.3g} of the body weight (the foot would lift off); start where "
                     "it stays positive")
        elif impact < -tol:
            kind = SpecialKind.LIFT_OFF
            label = (f"the start gait is no walk of the model: the normal component of its heel strike's "
                     f"impulse is {impact * problem.total_mass * problem.gravity:.4g} N s (the ground would "
                     "have to pull the landing foot down); start where it is positive")
        elif trailing < -tol:
            kind = SpecialKind.TRAILING_CONTACT
            label = (f"the start gait is no walk of the model: just after its heel strike the trailing foot "
                     f"moves into the slope at {-trailing:.4g} m/s instead of leaving it; start where it leaves")
        elif stops < -tol:
            kind, label = SpecialKind.STANCE_STOPS, (f"the start gait is no walk of the model: its stance leg's "
                                                     f"rate falls to {stops:.3g} rad/s (it stops); start where "
                                                     "it stays positive")
        else:
            kind = SpecialKind.FRICTION
            label = (f"the start gait is no walk of the model: it needs a friction coefficient of "
                     f"{problem.friction_coefficient - friction:.4g}, more than the problem's "
                     f"{problem.friction_coefficient:g} (the foot would slip); start where it needs less")
        self._special(branch, kind, point.parameter, label, SpecialAction.STOPS, point)
        branch.end, branch.end_reason = BranchEnd.STOPPED, label
        return True

    def genuine(self, name, point) -> bool:
        """A period doubling or a fold of the multipliers' tests has a multiplier at -1 or +1
        (to `GENUINE_TOL`) where it is located; a test that changed sign across a jump of the
        multipliers (at a phase change) has none."""
        kind = test_kind(name)
        mu = point.gait.floquet_multipliers if point.gait.converged else np.array([])
        if kind is SpecialKind.PERIOD_DOUBLING:
            return bool(np.any(np.abs(mu + 1) < GENUINE_TOL))
        if kind is SpecialKind.FOLD and name != "turning":
            return bool(np.any(np.abs(mu - 1) < GENUINE_TOL))
        return True

    def regular(self, point) -> bool:
        return point.gait.converged

    def loop_coordinates(self, curve, w, point):
        """The gait's first state and the scaled parameter: the same whatever the mesh or
        phase plan of the shooting unknowns (None for a gait that did not converge)."""
        if not point.gait.converged:
            return None
        return np.concatenate([point.gait.state0, [point.parameter / self.scale]])

    def across_new_curve(self, branch, curve, w, before, after) -> bool:
        """A border collision: where the phase sequence changes the return map is only
        piecewise smooth, its Jacobian jumps, and a multiplier may jump across the unit
        circle without passing through it, so that no fold, period-doubling or Neimark-
        Sacker test sees the gait's stability change.  Reported; the branch goes on."""
        old, new = before.gait, after.gait
        if not (old.converged and new.converged and len(old.floquet_multipliers) and len(new.floquet_multipliers)):
            return False
        outside_old, outside_new = (int(np.sum(np.abs(g.floquet_multipliers) > 1)) for g in (old, new))
        if outside_old == outside_new:
            return False
        loses = outside_new > outside_old
        label = (f"at the phase change the multipliers jump from {multipliers_text(old)} to {multipliers_text(new)} "
                 f"(spectral radius {old.spectral_radius:.4g} to {new.spectral_radius:.4g}): "
                 f"{crossing_words(new if loses else old)} without passing through it, and the gait "
                 f"{'loses' if loses else 'gains'} stability (a border collision of the "
                 "piecewise-smooth return map; no branch is switched to)")
        self._special(branch, SpecialKind.BORDER_COLLISION, after.parameter, label, SpecialAction.CONTINUES,
                      branch.points[-1])
        return False

    def after_step(self, curve, w, point):
        if point.gait.integration_error > 1e-10:
            return self._remesh(curve, w, point)
        return None

    def handle(self, branch, curve, name, w_event, point, state, t_new) -> NextStep:
        kind = SpecialKind.FOLD if name == "turning" else test_kind(name)
        if kind in STOPPING:
            return self._stop_at(branch, curve, kind, name, w_event, point)
        if kind is SpecialKind.PHASE_CHANGE:
            return self._change_phases(branch, curve, name, w_event, point, t_new)
        return self._multiplier_event(branch, curve, kind, name, w_event, point, t_new)

    def _stop_at(self, branch, curve, kind, name, w_event, point) -> NextStep:
        """Lift-off (in stance or of the heel strike's impulse), the friction limit, a
        premature swing-foot contact, a trailing foot that stays on the slope: beyond them the
        orbit is not a walk of the model."""
        if kind is SpecialKind.FRICTION:
            label = ("the friction the stance foot needs reaches the friction coefficient "
                     f"{curve.problem(w_event).friction_coefficient:g}")
        else:
            label = STOP_LABELS["impact_lift_off" if name == "impact_lift_off" else kind]
        self._accept(branch, point)
        self._special(branch, kind, curve.value(w_event), label, SpecialAction.STOPS, point)
        branch.end, branch.end_reason = BranchEnd.STOPPED, label
        return STOP

    def _change_phases(self, branch, curve, name, w_event, point, t_new) -> NextStep:
        """A phase appears or vanishes: rebuild the shooting system for the new phase
        sequence at the located point and go on along it."""
        kind, value = SpecialKind.PHASE_CHANGE, curve.value(w_event)
        step_index, what = name.split(":")
        label = self._phase_label(curve, step_index, what, w_event)
        rebuilt = self._replan(curve, w_event, name, t_new)
        if rebuilt is not None and not point.gait.converged:
            # The located point lies just past the boundary (a phase of a few nanoseconds'
            # negative duration, which the independent simulation cannot follow): the
            # same gait on the new phase sequence is the one that is checked and recorded.
            new_curve, w_new, t_on_new = rebuilt
            w_solved, _, residual, jac = correct(new_curve, w_new, t_on_new, self.settings.tol,
                                                 self.settings.max_iterations)
            if w_solved is not None:
                on_new = self._point(new_curve, w_solved, residual, point.arclength, t_on_new, jac)
                if on_new.gait.converged:   # recorded at that point, with its own coordinates
                    point, rebuilt, value = on_new, (new_curve, w_solved, t_on_new), on_new.parameter
        self._accept(branch, point)
        if rebuilt is None:
            self._special(branch, kind, value, label + "; the new phase sequence could not be set up",
                          SpecialAction.STOPS, point)
            branch.end, branch.end_reason = BranchEnd.PHASE_CHANGE, label
            return STOP
        self._special(branch, kind, value, label, SpecialAction.NEW_PHASES, point)
        # Events at the same point (symmetric feet lose heel and toe phases together):
        # any structure margin already negative on the new curve is applied here too.
        for _ in range(4):
            new_curve, w_new, t_new2 = rebuilt
            # Margins within rounding of zero count when the branch is taking them
            # negative (seen a small step ahead along the tangent).
            now = structure_tests(new_curve, w_new)
            ahead = structure_tests(new_curve, w_new + 1e-6 * t_new2)
            violated = [k for k, v in now.items()
                        if v < -1e-8 or (abs(v) <= 1e-8 and ahead.get(k, v) < min(v, 0))]
            if not violated:
                break
            label = self._phase_label(new_curve, *violated[0].split(":"), w_new)
            again = self._replan(new_curve, w_new, violated[0], t_new2)
            if again is None:
                break
            self._special(branch, kind, value, label + " (at the same point)", SpecialAction.NEW_PHASES, point)
            rebuilt = again
        return NextStep(StepAction.NEW_CURVE, *rebuilt)

    def _multiplier_event(self, branch, curve, kind, name, w_event, point, t_new) -> NextStep:
        """A fold, a period doubling (switched onto the doubled branch if asked) or a
        Neimark-Sacker point; a real reciprocal pair of multipliers is passed by."""
        gait, value = point.gait, curve.value(w_event)
        if kind is SpecialKind.NEIMARK_SACKER:
            critical = [m for m in gait.floquet_multipliers if abs(m.imag) > 1e-6 and abs(abs(m) - 1) < 1e-3]
            if not critical:
                return CONTINUE  # a real reciprocal pair: not a bifurcation
            label = ("a complex pair of multipliers crosses the unit circle (|mu| = 1, arg = "
                     f"{abs(np.angle(critical[0])):.4f} rad)")
        elif kind is SpecialKind.FOLD and doubles_its_half(gait, self.orbit):
            # Not a fold: the 2K-step branch meets the K-step gait at a period doubling of that
            # gait (the one it was born at, or the other end of a bubble between two), and
            # would go on as its own copy, the halves swapped.
            half = gait.period // 2
            label = (f"the period-{gait.period} branch meets the period-{half} gait it doubles (its two "
                     f"halves of {half} step{'s' if half > 1 else ''} agree): a period doubling of that gait; "
                     f"continue it with period {half}")
            self._accept(branch, point)
            self._special(branch, SpecialKind.PERIOD_DOUBLING, value, label, SpecialAction.STOPS, point)
            branch.end, branch.end_reason = BranchEnd.STOPPED, label
            return STOP
        elif kind is SpecialKind.FOLD and name == "turning":
            label = "the branch turns back: a fold of periodic gaits (a multiplier at +1)"
        elif kind is SpecialKind.FOLD:
            if any(sp.kind is SpecialKind.FOLD and abs(sp.parameter - value) <= self.settings.locate_tol * max(
                    1.0, abs(value)) for sp in branch.special):
                return CONTINUE  # the fold already located by the turn: its multiplier's test, not a second point
            label = "a multiplier through +1 without a turn of the branch (a branch point)"
        else:
            label = "a multiplier through -1: period doubling"
        if not self.genuine(name, point):
            return CONTINUE   # the test changed sign across a jump of the multipliers, not through +-1
        self._accept(branch, point)
        eigenvector = critical_eigenvector(gait, -1.0) if kind is SpecialKind.PERIOD_DOUBLING else None
        special = self._special(branch, kind, value, label, SpecialAction.CONTINUES, point, eigenvector)
        if kind is SpecialKind.PERIOD_DOUBLING and self.settings.switch_branches:
            self._switch(branch, special, np.sign(t_new[-1]))
        return CONTINUE

    def _phase_label(self, curve, step_index, what, w) -> str:
        k = int(step_index)
        plan = curve.system.plan[k]
        model = WalkerModel(curve.problem(w))
        names = model.phases(plan.stance).names
        leg = model.legs[plan.stance].name
        first, last = plan.phases[0].phase, plan.phases[-1].phase
        text = {
            "first_vanishes": f"the {names[first]} phase at the start of the step vanishes (the heel strike "
                              f"contact reaches the {names[first]}/{names[min(first + 1, len(names) - 1)]} boundary)",
            "last_vanishes": f"the {names[last]} phase at the end of the step vanishes (heel strike on the "
                             f"{names[max(last - 1, 0)]}/{names[last]} boundary)",
            "previous_appears": f"the {names[max(first - 1, 0)]} phase appears at the start of the step"
                                + (" (the heel strike contact leaves the roll-over shape for its heel end "
                                   "S1, eq 3.8)" if first - 1 == 0 else ""),
            "next_appears": f"the {names[min(last + 1, len(names) - 1)]} phase appears at the end of the step"
                            + (" (the contact leaves the roll-over shape at its toe end S4)"
                               if last + 1 == len(names) - 1 else ""),
        }[what]
        return f"{text}, {leg} stance"

    def _replan(self, curve: GaitCurve, w, name, direction):
        plan, z_new = changed_phases(curve.problem(w), curve.system, curve.z(w), curve.p(w), name)
        try:
            new_system = system_for(curve.problem(w), plan, self.orbit)
        except RuntimeError:
            return None
        new_curve, w_new = curve.with_system(new_system, z_new, w)
        _, jac = new_curve.terms(w_new)
        hint = np.zeros(new_curve.n + 1)
        hint[-1] = direction[-1]
        return new_curve, w_new, tangent(jac, hint)

    def _remesh(self, curve: GaitCurve, w, point: BranchPoint):
        """Rebuild the shooting intervals for the current phase durations (accuracy): never
        fewer Runge-Kutta steps in a phase than before, twice as many where the new durations
        ask for no more, and kept only if the error estimate falls."""
        gait = point.gait
        problem = curve.problem(w)
        guess = guess_from_steps(problem, list(gait.steps), self.orbit)
        if phase_sequence(guess.plan) != phase_sequence(curve.system.plan):
            return None
        plan = finer_plan(guess.plan, curve.system.plan)
        if plan is None:
            return None
        guess = guess_from_steps(problem, list(gait.steps), self.orbit, plan=plan)
        system = system_for(problem, plan, self.orbit)
        p = parameter_vector(problem)
        result = system.newton(guess.z, p, self.orbit.tol, 10)
        if not result.success or not system.integration_error_value(result.z, p) < gait.integration_error:
            return None
        return curve.with_system(system, result.z, w)

    def _switch(self, branch: Branch, special: SpecialPoint, direction: float):
        period = branch.period * 2
        if period > self.settings.max_period:
            self._special(branch, SpecialKind.PERIOD_LIMIT, special.parameter,
                          f"period {period} exceeds the limit {self.settings.max_period}: not switched",
                          SpecialAction.CONTINUES, special.point)   # at the period doubling's point
            return
        doubled = switch_period_doubling(special.point.gait, self.parameter, self.base, direction,
                                         self.scale, self.orbit)
        if doubled is None:
            special.action = SpecialAction.SWITCH_FAILED
            return
        child = Branch(self.parameter.name, period, name=f"{branch.name}.{len(branch.children) + 1}")
        branch.children.append(child)
        special.action, special.child = SpecialAction.SWITCHED, child
        # The doubled gait may lie behind (a branch that came from the doubling's unstable side):
        # it is followed over the range the other way then, to the range's end on that side.
        side = float(np.sign(self.parameter.value(doubled.problem) - special.parameter))
        ends = (self.start_value, self.range_end)
        target, self.target = self.target, (max(ends) if side > 0 else min(ends))
        try:
            self._follow_gait(child, doubled, side)
        finally:
            self.target = target


def continue_gait(problem: Problem, parameter: str, start: float, stop: float,
                  settings: ContinuationSettings = ContinuationSettings(), orbit: OrbitSettings = OrbitSettings(),
                  on_point=None, **options) -> Branch:
    """Solve the gait at `parameter` = start and continue it to `stop` (see module docstring).

    The first gait is the one the walker walks at `start` (`orbit.solve`), or with
    `orbit.period` the gait of that period; the branch points are judged against the
    walk only by `judge_branches`.  Keyword `options` set fields of `settings`
    (`continue_gait(problem, "slope_deg", 0.5, 3.0, max_step=0.02)`).
    """
    if not isinstance(settings, ContinuationSettings):
        raise TypeError(f"continue_gait: settings must be a ContinuationSettings, not {settings!r}; options "
                        "are keywords, e.g. continue_gait(problem, 'slope_deg', 3.0, 4.0, max_period=2)")
    require_problem(problem, "continue_gait(problem)")
    settings = with_options(settings, options, "continue_gait")
    param = continuation_parameter(problem, parameter)
    start, stop = plain_number(start), plain_number(stop)
    for name, value in (("start", start), ("stop", stop)):
        if not isinstance(value, numbers.Real) or isinstance(value, bool):
            raise TypeError(f"continue_gait: {name} = {value!r}: must be a number (the value of {parameter})")
        refused = refused_value(param, problem, value) if math.isfinite(value) else None
        if refused:   # both ends before any work
            raise ProblemError(problem.source, f"continue_gait: {name} = {value:g}: {refused}", parameter)
    if not (math.isfinite(start) and math.isfinite(stop)) or start == stop:
        raise GaitError(f"continue_gait: the range {parameter} = {start!r} to {stop!r} must be two different "
                        "finite values")
    check_continuous(problem, "continuation")
    changing = leg_changing(problem, [(param, start, stop)])
    check_stride_period(orbit, changing)
    first = param.problem_at(problem, start)
    gait = solve(first, orbit if orbit.period is None else replace(orbit, attractor=None))
    if not gait.converged:
        raise NoGaitError(f"no gait at {parameter} = {start:g} to start the continuation from: {gait.reason}")
    gait = as_stride(gait, orbit, changing)
    runner = Continuation(problem, param, gait, stop, settings, orbit, on_point)
    runner.start_value = float(start)   # as asked (the key read back may differ in its last bit)
    return runner.run()
