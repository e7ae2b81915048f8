"""symmetrize: the prosthetic parameters that make an amputee's stride symmetric, by one
NLP on the shooting system (docs/theory/symmetry.md).

Thesis Chapter 4.  A walker with a physiological and a prosthetic leg walks a
stride (K = 2 steps, one per stance leg).  Its asymmetry is measured per
stance leg:

* step period T(leg): the duration of the step on which `leg` is the stance leg;
* inter-leg angle alpha(leg): the angle between the legs at the heel strike that
  *starts* that leg's stance (the leg has just landed, leading): the thesis'
  Fig 4.6 convention, alpha = theta_s^1 - theta_ns^1 from the initial angles of
  the step (Section 4.4.3).  gaitopt's `Step.interleg_angle` is taken at the
  heel strike that *ends* the step, so alpha(leg of step k + 1) is
  `steps[k].interleg_angle`;
* step length s(leg): the step on which `leg` is the stance leg.

Differences are first leg minus second leg of the problem (physiological minus
prosthetic in the shipped amputee problems), ratios second over first.

`symmetrize` solves one Ipopt NLP whose unknowns are the stride's shooting
unknowns z and the varied prosthetic parameters v:

    min f(z, v)  s.t.  G(z, p(v)) = 0             (the periodic stride, `orbit`)
                       c(z, p(v)) = 0             (the chosen symmetry)
                       gaps >= min_gap, T_kj >= 0 (admissible heel strikes)
                       v_lo <= v <= v_hi
                       Jury(M(z, p(v)); 1 - margin) >= 0   (optional stability)

where M is the exact monodromy matrix (`ShootingSystem.monodromy`, built
symbolically).  Its eigenvalues are 0 (the flow direction) and the three
Floquet multipliers, so the multipliers are the roots of
lambda^3 - c1 lambda^2 + c2 lambda - c3 with c_i the sums of principal minors
of M (from traces by Newton's identities), and "all |lambda| <= r" is the Jury
criterion of the cubic scaled by r: four smooth inequalities, no eigenvalues
in the NLP.  The stability objective maximises the margin m with r = 1 - m.

`both_symmetries` solves the two symmetries at once in two parameters; the loci
of symmetric gaits are in `loci` (docs/theory/symmetry.md).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from gaitopt.amputee.asymmetry import (
    Asymmetry,
    Objective,
    SymmetryTarget,
    asymmetry,
    symmetry_function,
)
from gaitopt.amputee.bracketing import bracketing_start
from gaitopt.amputee.design import (
    design_parameters,
    problem_at,
)
from gaitopt.amputee.symmetry_nlp import nodes_ahead, symmetry_nlp
from gaitopt.base.options import with_options
from gaitopt.model.keys import ProblemError
from gaitopt.model.problem import Problem, require_problem
from gaitopt.periodic.attractor import AttractorSettings
from gaitopt.periodic.gait import Gait, describe, integration_error
from gaitopt.periodic.guesses import guess_from_steps
from gaitopt.periodic.orbit import judge, solve, system_for
from gaitopt.periodic.phase_changes import replanned
from gaitopt.periodic.settings import (
    GaitError,
    NoGaitError,
    OrbitSettings,
    check_continuous,
)
from gaitopt.periodic.shooting import (
    SolverReport,
    parameter_vector,
)


@dataclass(frozen=True)
class SymmetrySettings:
    """Options of `symmetrize`."""

    objective: Objective = Objective.NOMINAL
    stability_margin: float | None = None
    """If set: require spectral radius <= 1 - margin (a constraint)."""
    tol: float = 1e-10
    """Equations and the symmetry must hold to this at the answer."""
    max_iter: int = 300
    orbit: OrbitSettings = field(default_factory=lambda: OrbitSettings(period=2, attractor=None))
    """The stride solves (the start gait and the re-described answers; not judged)."""
    attractor: AttractorSettings | None = field(default_factory=AttractorSettings)
    """How the answer is judged against the walk from the default start (is the
    symmetric stride walked, `SymmetryResult.walked`?); None: not judged."""

    def __post_init__(self):
        if self.stability_margin is not None and not 0 <= self.stability_margin < 1:
            raise GaitError(f"stability_margin = {self.stability_margin}: must be in [0, 1)")


@dataclass(frozen=True)
class SymmetryResult:
    """The answer of `symmetrize`.

    `converged`: a verified gait at `parameters` meets the symmetry (to `tol`)
    and every constraint.  Otherwise `closest` says whether `gait` and
    `parameters` are the least-asymmetric gait found within the bounds (the
    symmetric gait does not exist there, or was not found), and `reason` why.
    """

    problem: Problem
    target: SymmetryTarget
    objective: Objective
    converged: bool
    status: str
    reason: str
    parameters: dict
    gait: Gait | None
    asymmetry: Asymmetry | None
    constraint: float
    closest: bool = False
    iterations: int = 0
    solve_time: float = math.nan
    at_bounds: tuple[str, ...] = ()
    both: bool = False
    """Both symmetries at once (`both_symmetries`); `target` is then the inter-leg one."""
    optimal: bool = True
    """Whether the objective's optimum is certified: False for an answer that meets every
    constraint but with parameters left free that Ipopt did not optimise to the end, and
    for no answer."""

    @property
    def walked(self) -> bool | None:
        """Is the answer's stride the gait the walker settles into from the default start?
        (`Gait.walked` of its gait; `GroundContact.walkable` is whether its feet hold.)"""
        return self.gait.walked if self.gait is not None else None

    def to_dict(self) -> dict:
        gait = self.gait
        return {
            "problem": self.problem.name, "source": self.problem.source,
            "target": "both" if self.both else self.target.value, "objective": self.objective.value,
            "converged": self.converged, "optimal": self.optimal, "closest": self.closest,
            "status": self.status, "walked": self.walked,
            "attractor": gait.attractor.to_dict() if gait is not None and gait.attractor else None,
            "reason": self.reason, "parameters": self.parameters, "at_bounds": list(self.at_bounds),
            "constraint": self.constraint, "iterations": self.iterations, "solve_time_s": self.solve_time,
            "stable": bool(gait.stable) if gait else False,
            "spectral_radius": gait.spectral_radius if gait and gait.converged else None,
            "floquet_multipliers": ([[float(v.real), float(v.imag)] for v in gait.floquet_multipliers]
                                    if gait else []),
            "steps": [step.as_dict() for step in gait.steps] if gait else [],
            "interleg_asymmetry": self.asymmetry.interleg_difference if self.asymmetry else None,
            "period_asymmetry": self.asymmetry.period_difference if self.asymmetry else None,
            "asymmetry": self.asymmetry.to_dict() if self.asymmetry else None,
            "gait": gait.to_dict() if gait else None,
        }


def _start_gait(problem: Problem, settings: SymmetrySettings) -> Gait:
    gait = solve(problem, settings.orbit)
    if not gait.converged:
        raise NoGaitError(f"'{problem.name}': no stride gait to start the symmetry solve from: {gait.reason}")
    return gait


def symmetrize(problem: Problem, target: SymmetryTarget, vary=("legs.prosthetic.foot.gain",),
               settings: SymmetrySettings | None = None, bounds: dict | None = None,
               start: Gait | None = None, progress=None, **options) -> SymmetryResult:
    """The prosthetic parameters `vary` that make the stride symmetric in `target` (module doc).
    Keyword `options` set fields of `settings` (`symmetrize(problem, target, tol=1e-10)`).

    Starts from the stride gait of `problem` (or `start`); the answer is re-described
    and verified at the returned parameters (independent simulation, multipliers).
    If no symmetric gait is found, the result (converged False) is the least
    asymmetric gait found within the bounds.  `progress(what)` is called after each
    solve (the start stride, each NLP, the judgement of the walk).
    """
    settings = with_options(settings or SymmetrySettings(), options, "symmetrize")
    return _symmetrize(problem, target, vary, settings, bounds, start, both=False, progress=progress)


BOTH_VARIED = ("legs.prosthetic.foot.gain", "legs.prosthetic.foot.forefoot_arc")
"""What `both_symmetries` varies by default: two parameters for its two equations."""


def both_symmetries(problem: Problem, vary=BOTH_VARIED,
                    settings: SymmetrySettings | None = None, bounds: dict | None = None,
                    start: Gait | None = None, progress=None) -> SymmetryResult:
    """Inter-leg-angle and step-period symmetry at once (two equality constraints).

    With two varied parameters the system is square (the objective has no freedom to
    use); with more, `settings.objective` chooses among the solutions.  If it has no
    solution in the bounds, the result (converged False) is the inter-leg-symmetric
    gait of least step-period asymmetry: how close the two symmetries come.  `progress`:
    as `symmetrize`'s.
    """
    return _symmetrize(problem, SymmetryTarget.INTERLEG, vary, settings, bounds, start, both=True,
                       progress=progress)


def _checked_arguments(problem, target, vary, start):
    """(target as a SymmetryTarget, vary as a tuple of keys), or a GaitError saying what is wrong:
    a target by its value ("period"), one key or several, a start gait of this problem."""
    if not isinstance(target, SymmetryTarget):
        try:
            target = SymmetryTarget(target)
        except ValueError:
            raise GaitError(f"symmetrize: target {target!r} is not one of "
                            f"{', '.join(repr(t.value) for t in SymmetryTarget)} (both at once: "
                            "both_symmetries)") from None
    vary = (vary,) if isinstance(vary, str) else tuple(vary)
    if not vary:
        raise GaitError("symmetrize: vary names no parameter (give at least one key, e.g. "
                        "'legs.prosthetic.foot.gain')")
    def structure(walker):
        return tuple((leg.name, leg.foot.structure) for leg in walker.legs), walker.model

    if start is not None and (start.problem is None or structure(start.problem) != structure(problem)):
        raise GaitError("symmetrize: start is a gait of another walker (its legs or feet differ from the "
                        "problem's); give a stride of this problem")
    return target, vary


def _symmetrize(problem, target, vary, settings, bounds, start, both: bool, progress=None) -> SymmetryResult:
    require_problem(problem, "both_symmetries(problem)" if both else "symmetrize(problem)")
    settings = settings or SymmetrySettings()
    started = time.perf_counter()
    check_continuous(problem, "the symmetry NLP")
    if problem.identical_legs:
        raise ProblemError(problem.source, "the two legs are identical; symmetrize needs an amputee problem "
                           "(two different legs)")
    target, vary = _checked_arguments(problem, target, vary, start)
    design = design_parameters(problem, vary, bounds)
    clipped = start is None and not all(within(d) for d in design)
    if clipped:   # bounds that leave out the problem's own foot: the search starts within them
        problem = problem_at(problem, design, [min(max(d.nominal, d.lower), d.upper) for d in design])
        design = design_parameters(problem, vary, bounds)
    if both and len(design) < 2:   # two equality constraints: one parameter leaves them overdetermined
        raise GaitError(f"both symmetries at once need at least two varied parameters; {len(design)} "
                        f"{'is' if len(design) == 1 else 'are'} varied ({', '.join(d.name for d in design)})")
    gait0 = start or _start_gait(problem, settings)
    tell = progress or (lambda what: None)
    tell("the start stride")
    v0 = np.array([d.nominal for d in design])
    margin0 = max(1 - gait0.spectral_radius, -0.5)
    own = _start_result(problem, gait0, design, target, settings, started, both, clipped)
    if not clipped and _meets(own, settings, both) and (settings.objective is Objective.NOMINAL
                                                         or not has_freedom(design, both)):
        # The problem's own foot is already the answer (legs alike but for a last bit, say): the
        # NLP, started there, can stop as "infeasible" on a constraint Jacobian that vanishes there.
        return _judged(_accepted(own, design, both, "the problem's own foot", optimal=True), settings, tell)
    result = _solve_remeshed(problem, gait0.system, gait0.z, v0, margin0, design, target, settings, started,
                             both=both, progress=tell)
    if result.converged:
        return _judged(replace(result, both=both), settings, tell)
    if _meets(result, settings, both):
        return _judged(_accepted(result, design, both, f"Ipopt: {result.status}"), settings, tell)
    bracket = None if both or len(design) != 1 else bracketing_start(problem, design[0], target, settings.orbit,
                                                                          gait0)
    retry = None
    if bracket is not None:
        # A second start where the asymmetry is known to change sign nearby: the NLP from
        # the nominal design can stall on admissibility constraints chosen from a gait far
        # from the answer (swing-foot clearance at the nodes where that gait's foot is ahead).
        value, gait1 = bracket
        retry = _solve_remeshed(problem, gait1.system, gait1.z, np.array([value]),
                                max(1 - gait1.spectral_radius, -0.5), design, target, settings, started, progress=tell)
        if retry.converged:
            return _judged(retry, settings, tell)
        if _meets(retry, settings, both):
            return _judged(_accepted(retry, design, both, f"Ipopt: {result.status}, restarted: {retry.status}"),
                           settings, tell)
    # No solution found: the least asymmetric gait within the bounds (for both
    # symmetries: the inter-leg one held, the step-period one least).
    fallback = replace(settings, objective=Objective.OTHER) if both else settings
    closest = _solve_remeshed(problem, gait0.system, gait0.z, v0, margin0, design, target, fallback, started,
                              least_squares=not both, closest=True, progress=tell)
    closest = replace(closest, objective=settings.objective, both=both)
    if _meets(closest, settings, both):
        how = f"Ipopt: {result.status}, least-squares fallback: {closest.status}"
        return _judged(_accepted(closest, design, both, how), settings, tell)
    if _meets(own, settings, both):
        return _judged(_accepted(own, design, both, f"Ipopt: {result.status}; the problem's own foot"),
                       settings, tell)
    closest, how = _least_asymmetric([(closest, f"the least-asymmetry NLP: {closest.status}"),
                                      (retry, f"the restart from the bracketing gait: {retry and retry.status}"),
                                      (result, f"where the symmetry NLP stopped: {result.status}")],
                                     own, target, both, settings.tol, all(within(d) for d in design))
    at = ", ".join(f"{name.rsplit('.', 1)[-1]} {value:.4g}" for name, value in closest.parameters.items())
    what = ("both symmetries (equal inter-leg angles and equal step periods)" if both
            else f"{target.value} symmetry")
    origin = "the problem's foot clipped into the bounds" if clipped else "the problem's foot"
    why = (f"no gait with {what} found from {origin} (Ipopt: {result.status}: "
           f"{IPOPT_MEANING.get(result.status, 'it stopped without an answer')}); the closest verified gait found "
           f"({how}): {_asymmetry_words(closest, target, both)}, at {at}")
    return _judged(replace(closest, converged=False, optimal=False, reason=why, status=result.status), settings, tell)


def _start_result(problem, gait0: Gait, design, target, settings, started, both, clipped=False) -> SymmetryResult:
    """The start gait, at the problem's own foot (`clipped` into the bounds), as a result that is not symmetric."""
    constraint = symmetry_residual(gait0.system, target, gait0.z, parameter_vector(gait0.problem), both)
    outside = [f"{d.name} {d.nominal:g} not in [{d.lower:g}, {d.upper:g}]" for d in design if not within(d)]
    status = ("the problem's foot clipped into the bounds" if clipped else "the problem's own foot") + (
        f", outside the bounds ({'; '.join(outside)})" if outside else "")
    return SymmetryResult(problem=problem, target=target, objective=settings.objective, converged=False,
                          at_bounds=tuple(d.name for d in design if d.nominal in (d.lower, d.upper)),
                          status=status, reason="", parameters={d.name: float(d.nominal) for d in design},
                          gait=gait0, asymmetry=asymmetry(gait0), constraint=constraint, closest=True,
                          solve_time=time.perf_counter() - started, both=both)


def within(parameter) -> bool:
    """Whether a varied parameter's value in the problem lies within its bounds."""
    return parameter.lower <= parameter.nominal <= parameter.upper


def _least_asymmetric(tried, start: SymmetryResult, target: SymmetryTarget, both: bool, tol: float,
                      start_within: bool = True):
    """(result, how it was found) of least asymmetry among the gaits the solves ended at that
    the independent simulation verified, and the start gait (for both symmetries: equal
    inter-leg angles first, then the least step-period difference); of those within `tol` of
    the least, the first in the order given.  An NLP that stopped
    without an answer ends at unknowns that solve no shooting equations, and its symmetry
    residual there is no gait's asymmetry (a new user's trial: "closest" -0.105 s where the
    problem's own foot walked at -0.057 s, and the gait at the reported gain at -0.373 s)."""
    def size(result):
        a = result.asymmetry
        if both:
            return (abs(a.interleg_difference) > tol, abs(a.period_difference))
        return (False, abs(a.difference(target)))

    verified = [(r, how) for r, how in tried if r is not None and r.gait is not None and r.gait.converged
                and r.asymmetry is not None]
    if not verified or start_within:   # the problem's own foot, if outside --bounds, only for want of another
        verified.append((start, start.status))
    least = min(size(r) for r, _ in verified)
    result, how = next((r, how) for r, how in verified if size(r)[0] == least[0] and size(r)[1] <= least[1] + tol)
    return replace(result, closest=True), how


def _asymmetry_words(result: SymmetryResult, target: SymmetryTarget, both: bool) -> str:
    """'step-period asymmetry -5.657e-02 s' of a verified gait."""
    a = result.asymmetry
    interleg, period = (f"inter-leg asymmetry {a.interleg_difference:+.3e} rad",
                        f"step-period asymmetry {a.period_difference:+.3e} s")
    if both:
        return f"{interleg}, {period}"
    return interleg if target is SymmetryTarget.INTERLEG else period


IPOPT_MEANING = {
    "Infeasible_Problem_Detected": "it converged to a point of locally least constraint violation, so no "
                                   "such gait lies near its path; a local verdict, not a proof that none exists",
    "Maximum_Iterations_Exceeded": "it reached its iteration limit",
    "Restoration_Failed": "its restoration phase found no feasible point near the start",
    "Converged_To_Local_Infeasibility": "it converged to a point of locally least constraint violation",
}
"""What an Ipopt status that ends without an answer says, for the user's message."""


def _accepted(result: SymmetryResult, design, both: bool, how: str, optimal: bool = False) -> SymmetryResult:
    """A result that meets every constraint though Ipopt did not say so (its status is
    kept): the verified gait is the arbiter of admissibility (its heel strikes, phases
    and durations are those an independent simulation reproduces).  It is optimal only
    if the symmetries left no parameter free (or `optimal`: the problem's own foot, the
    nominal objective's least)."""
    return replace(result, converged=True, closest=False, reason="", optimal=optimal or not has_freedom(design, both),
                   both=both,
                   status=f"{how}; the answer meets every constraint on verification")


def has_freedom(design, both: bool) -> bool:
    """Whether the varied parameters leave freedom beyond the symmetry constraints (one, or
    two for both symmetries), which the objective then chooses."""
    return len(design) > (2 if both else 1)


def _meets(result: SymmetryResult, settings: SymmetrySettings, both: bool) -> bool:
    """Does a result's verified gait meet the symmetry (both, with `both`) and the
    stability margin, independently of how the NLP ended?"""
    gait, asym = result.gait, result.asymmetry
    if gait is None or not gait.converged or asym is None:
        return False
    targets = (result.target, result.target.other) if both else (result.target,)
    if any(abs(asym.difference(t)) > settings.tol for t in targets):
        return False
    margin = settings.stability_margin
    return margin is None or gait.spectral_radius <= 1 - margin + 1e-8


def _judged(result: SymmetryResult, settings: SymmetrySettings, progress=None) -> SymmetryResult:
    """The result with its stride judged against the walk from the default start."""
    if settings.attractor is None or result.gait is None or not result.gait.converged:
        return result
    if progress is not None:
        progress("judging the walk")
    orbit = replace(settings.orbit, attractor=settings.attractor)
    return replace(result, gait=judge(result.gait, settings=orbit))


# A gait whose shooting intervals integrate less accurately than this is re-meshed.
REMESH_ERROR = 1e-10


def _solve_remeshed(problem, system, z0, v0, margin0, design, target, settings, started,
                    both: bool = False, least_squares: bool = False, closest: bool = False,
                    progress=None) -> SymmetryResult:
    """Solve the NLP; where the answer's durations outgrow the shooting mesh of the
    start, re-mesh from the answer, and where Ipopt stops on the edge of the start's
    phase plan (a phase of no duration), re-plan there; and solve again (three times
    at most)."""
    for _ in range(3):
        nlp = symmetry_nlp(problem, system, design, target, settings, least_squares, both,
                           nodes_ahead(problem, system, design, settings, z0, v0))
        z, v, stats = nlp.solve(z0, v0, margin0)
        if progress is not None:
            progress(f"{'closest gait' if closest else 'symmetry'} NLP: {stats['return_status']}")
        result = _result(problem, system, design, target, settings, z, v, stats, started, closest, both)
        gait = result.gait
        moved = None if result.converged or gait is None else replanned(
            gait.problem, system, z, parameter_vector(gait.problem), settings.orbit)
        if moved is not None:   # stopped on the edge of its phase plan: the gait may lie on the next plan's
            (system, z0), v0 = moved, v
            continue
        if gait is None or not gait.steps:
            return result
        error = gait.integration_error
        if not math.isfinite(error):
            error = integration_error(gait.problem, system, z)
        if error <= REMESH_ERROR:
            return result
        guess = guess_from_steps(gait.problem, list(gait.steps), settings.orbit)
        if guess.plan == system.plan:
            return result
        system = system_for(gait.problem, guess.plan, settings.orbit)
        z0, v0 = guess.z, v
    return result


def symmetry_residual(system, target: SymmetryTarget, z, p, both: bool = False) -> float:
    """The symmetry equation's residual at (z, p): the target's difference (signed), or for
    both symmetries the larger of the two in magnitude."""
    value = float(symmetry_function(system, target)(z, p))
    if both:
        value = max(abs(value), abs(float(symmetry_function(system, target.other)(z, p))))
    return value


def _result(problem, system, design, target, settings, z, v, stats, started, closest: bool,
            both: bool = False) -> SymmetryResult:
    values = {d.name: float(x) for d, x in zip(design, v)}
    at_bounds = tuple(d.name for d, x in zip(design, v)
                      if min(abs(x - d.lower), abs(x - d.upper)) <= 1e-7 * max(1.0, abs(x)))
    base = dict(problem=problem, target=target, objective=settings.objective, parameters=values,
                iterations=int(stats["iter_count"]), status=str(stats["return_status"]), at_bounds=at_bounds)
    try:
        solved_problem = problem_at(problem, design, v)
    except ProblemError as error:
        return SymmetryResult(converged=False, reason=f"the answer is not a valid problem: {error.reason}",
                              gait=None, asymmetry=None, constraint=math.nan, closest=closest,
                              solve_time=time.perf_counter() - started, **base)
    p = parameter_vector(solved_problem)
    residual = float(np.max(np.abs(system.residual_values(z, p))))
    report = SolverReport(z, residual < settings.orbit.tol * 10, str(stats["return_status"]), residual,
                           int(stats["iter_count"]), "ipopt (symmetry)")
    gait = describe(solved_problem, system, report, settings.orbit, time.perf_counter() - started)
    asym = asymmetry(gait) if gait.converged else None
    constraint = symmetry_residual(system, target, z, p, both)
    reason = ""
    ok = bool(stats["success"]) and gait.converged and abs(constraint) <= settings.tol
    if settings.stability_margin is not None and gait.converged:
        ok = ok and gait.spectral_radius <= 1 - settings.stability_margin + 1e-8
    if not ok:
        reason = (gait.reason if not gait.converged else
                  f"Ipopt: {stats['return_status']}; symmetry residual {constraint:.2e}")
    # Ipopt's acceptable level is no certified optimum where parameters are left free (an outside
    # trial: Solved_To_Acceptable_Level was reported optimal, the same status with a stability
    # margin not, by `_accepted`).
    optimal = stats["return_status"] == "Solve_Succeeded" or not has_freedom(design, both)
    return SymmetryResult(converged=ok, reason=reason, gait=gait, asymmetry=asym, constraint=constraint,
                          closest=closest, solve_time=time.perf_counter() - started, optimal=optimal, **base)
