"""What a periodic gait solve is asked: the period, the method (Newton or
Ipopt), which gait, the shooting grid and tolerances; and its errors
(docs/theory/periodic-gaits.md)."""

from __future__ import annotations

import enum
import math
import numbers
from dataclasses import dataclass, field

from gaitopt.hybrid.steps import SimulationSettings
from gaitopt.model.key_paths import plain_number
from gaitopt.model.problem import Problem
from gaitopt.periodic.attractor import (
    AttractorSettings,
)


class GaitError(ValueError):
    """A request that cannot be solved as asked (e.g. an odd period for different legs)."""


class NoGaitError(RuntimeError):
    """No gait where one is needed to go on (to start a continuation or a symmetry
    solve): a failure of the solution, not of the request."""


class SolveMethod(enum.Enum):
    """How the shooting equations are solved."""

    AUTO = "auto"      # Newton's method; Ipopt when Newton does not converge
    NEWTON = "newton"  # Newton's method with a backtracking line search
    IPOPT = "ipopt"    # Ipopt (interior point), with the physical inequalities


class GaitChoice(enum.Enum):
    """Which gait to return when a problem has several."""

    STABLE = "stable"  # the gait the walker falls into from the default start (where the walk
    # falls: the stable gait of least spectral radius the candidate starts lead to, `stable_candidate`)
    LONG = "long"      # the longest step period among the gaits found
    SHORT = "short"    # the shortest step period among the gaits found


MAX_PERIOD = 64
"""The longest gait solved, in steps (a K-step shooting system grows with K; the
attractor search looks up to 32)."""


@dataclass(frozen=True)
class OrbitSettings:
    """Options of the periodic-gait solve.  Times in pendulum times sqrt(L / g)."""

    period: int | None = None
    """Steps K in the period; default 1 for identical legs, 2 otherwise."""
    method: SolveMethod = SolveMethod.AUTO
    gait: GaitChoice = GaitChoice.STABLE
    rk_step: float = 0.2
    """Largest Runge-Kutta step inside a shooting interval (8th order; the step-doubling
    estimate of the resulting error is reported as `integration_error`, ~1e-11)."""
    interval: float = 0.5
    """Largest shooting interval."""
    tol: float = 1e-11
    """Converged when every shooting equation holds to this (rad, rad/s, s)."""
    max_iter: int = 50
    verify_tol: float = 1e-8
    """The independent simulation of each step from its solved first state must end within
    this of the next step's (of the first state, after the last step)."""
    settle_tols: tuple[float, ...] = (math.inf, 1e-3, 1e-9)
    """Initial guesses, tried in turn until one solves: the period simulated from
    the default start after settling until the heel-strike state repeats to
    each tolerance in turn (inf: no settling, the first K steps)."""
    settle_steps: int = 300
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    attractor: AttractorSettings | None = field(default_factory=AttractorSettings)
    """How the gait the walker falls into is found and judged (`attractor`); None: not
    judged, and `solve` returns the gait of the period asked for (studies that only
    need that gait)."""

    def __post_init__(self):
        for name, kind in (("method", SolveMethod), ("gait", GaitChoice)):
            # A choice may be given by its value ("newton"), as on the command line.
            value = getattr(self, name)
            if not isinstance(value, kind):
                try:
                    object.__setattr__(self, name, kind(value))
                except ValueError:
                    raise GaitError(f"OrbitSettings.{name} = {value!r}: one of "
                                    f"{', '.join(repr(choice.value) for choice in kind)}") from None
        for name in ("period", "max_iter", "settle_steps", "rk_step", "interval", "tol", "verify_tol"):
            # A NumPy scalar or 0-d array as the Python number it is (kept as plain data).
            object.__setattr__(self, name, plain_number(getattr(self, name)))
        if self.period is not None and (not _whole(self.period) or not 1 <= self.period <= MAX_PERIOD):
            raise GaitError(f"period = {self.period!r}: must be an integer from 1 to {MAX_PERIOD}")
        for name in ("max_iter", "settle_steps"):
            if not _whole(getattr(self, name)) or getattr(self, name) < 1:
                raise GaitError(f"OrbitSettings.{name} = {getattr(self, name)!r}: must be an integer >= 1")
        for name in ("rk_step", "interval", "tol", "verify_tol"):
            value = getattr(self, name)
            if not (_real(value) and math.isfinite(value) and value > 0):
                raise GaitError(f"OrbitSettings.{name} = {value!r}: must be a finite number > 0")
        for name in ("simulation", "attractor"):
            kind = {"simulation": SimulationSettings, "attractor": AttractorSettings}[name]
            value = getattr(self, name)
            if not (isinstance(value, kind) or (name == "attractor" and value is None)):
                raise GaitError(f"OrbitSettings.{name} = {value!r}: must be a {kind.__name__}"
                                + (" or None" if name == "attractor" else ""))


def _whole(value) -> bool:
    """An integer, not a bool (True is 1 to Python, not a period)."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _real(value) -> bool:
    """A real number, not a bool or a string."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def default_period(problem: Problem) -> int:
    """Steps K of a gait by default: 1 for identical legs, 2 (a stride) for different ones."""
    return 1 if problem.identical_legs else 2


def check_continuous(problem: Problem, what: str) -> None:
    """Refuse the pivot model where a shooting system is needed (continuation, the
    symmetry and powered NLPs): its pivots are stepped one by one."""
    if not problem.model.continuous:
        raise GaitError(f"{what} needs a continuous contact model, and model = \"pivots\" steps its pivots one "
                        "by one (no shooting system); set model = \"a4_limit\" for the thesis' pivot model as "
                        "its pivots get dense, or \"rolling\"")


def check_period(problem: Problem, period: int) -> None:
    """Refuse K < 1, and an odd K for different legs (they alternate in stance)."""
    if not 1 <= period <= MAX_PERIOD:
        raise GaitError(f"period {period}: must be from 1 to {MAX_PERIOD}")
    if not problem.identical_legs and period % 2:
        raise GaitError(f"period {period} for '{problem.name}': its two legs differ and alternate "
                        "as stance leg, so a periodic gait has an even number of steps (try 2)")
