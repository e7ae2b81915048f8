"""Amputee studies: stride asymmetry and the prosthetic roll-over shape that makes walking symmetric.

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

`symmetry_locus` traces a one-parameter family of symmetric gaits (Fig 4.7) by
pseudo-arclength continuation of the square system [G; c] = 0 in (z, free
parameter) against the locus parameter, `both_symmetries` solves the two
symmetries at once in two parameters.
"""

from __future__ import annotations

import enum
import functools
import math
import time
from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from gaitopt.base.options import with_options
from gaitopt.continuation.gaits import (
    PALC,
    Branch,
    BranchEnd,
    BranchPoint,
    Continuation,
    SpecialKind,
)
from gaitopt.model.anthropometry import PROSTHESIS_COM_FRACTION
from gaitopt.model.problem import Problem, ProblemError
from gaitopt.periodic.attractor import AttractorSettings
from gaitopt.periodic.orbit import (
    Gait,
    GaitError,
    NoGaitError,
    OrbitSettings,
    ShootingSystem,
    SolverReport,
    describe,
    guess_from_steps,
    integration_error,
    judge,
    min_heel_strike_gap,
    parameter_names,
    parameter_vector,
    solve,
    solve_near,
    system_for,
)


class SymmetryTarget(enum.Enum):
    """Which symmetry the prosthetic foot must restore."""

    INTERLEG = "interleg"
    """Equal inter-leg angles at the two heel strikes of the stride."""
    PERIOD = "period"
    """Equal step periods of the two steps."""

    @property
    def other(self) -> "SymmetryTarget":
        return SymmetryTarget.PERIOD if self is SymmetryTarget.INTERLEG else SymmetryTarget.INTERLEG


class Objective(enum.Enum):
    """What the symmetry solve optimises when it has freedom left."""

    NOMINAL = "nominal"
    """Closest to the problem's prosthetic foot: sum of squared relative changes (default)."""
    STABILITY = "stability"
    """Largest stability margin 1 - spectral radius of the stride."""
    SPEED = "speed"
    """Fastest walking: largest mean speed (stride length over stride period)."""
    OTHER = "other"
    """Smallest asymmetry of the other kind (squared difference)."""


# ---------------------------------------------------------------------------
# Asymmetry of a stride
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Asymmetry:
    """Per-leg descriptors of a stride and their differences and ratios (see module doc).

    Dicts are keyed by leg name.  `*_difference` = first leg - second leg,
    `*_ratio` = second leg / first leg, of the problem's legs.
    """

    legs: tuple[str, str]
    interleg_angle: dict
    step_period: dict
    step_length: dict
    spectral_radius: float

    def _pair(self, values: dict) -> tuple[float, float]:
        return values[self.legs[0]], values[self.legs[1]]

    @property
    def interleg_difference(self) -> float:
        a, b = self._pair(self.interleg_angle)
        return a - b

    @property
    def interleg_ratio(self) -> float:
        a, b = self._pair(self.interleg_angle)
        return b / a

    @property
    def period_difference(self) -> float:
        a, b = self._pair(self.step_period)
        return a - b

    @property
    def period_ratio(self) -> float:
        a, b = self._pair(self.step_period)
        return b / a

    @property
    def length_difference(self) -> float:
        a, b = self._pair(self.step_length)
        return a - b

    @property
    def length_ratio(self) -> float:
        a, b = self._pair(self.step_length)
        return b / a

    def difference(self, target: SymmetryTarget) -> float:
        return self.interleg_difference if target is SymmetryTarget.INTERLEG else self.period_difference

    def to_dict(self) -> dict:
        return {"legs": list(self.legs), "interleg_angle": self.interleg_angle, "step_period": self.step_period,
                "step_length": self.step_length, "interleg_difference": self.interleg_difference,
                "interleg_ratio": self.interleg_ratio, "period_difference": self.period_difference,
                "period_ratio": self.period_ratio, "length_difference": self.length_difference,
                "length_ratio": self.length_ratio, "spectral_radius": self.spectral_radius}


def asymmetry(gait: Gait) -> Asymmetry:
    """The asymmetry of a converged gait with an even number of steps (means per stance leg)."""
    if not gait.converged:
        raise GaitError(f"asymmetry of an unconverged gait: {gait.reason}")
    names = tuple(leg.name for leg in gait.problem.legs)
    steps = gait.steps
    if len(steps) % 2:
        raise GaitError(f"asymmetry needs an even number of steps, the gait has {len(steps)}")
    per_leg = {name: {"interleg_angle": [], "step_period": [], "step_length": []} for name in names}
    for k, step in enumerate(steps):
        row = per_leg[step.stance_leg]
        row["interleg_angle"].append(steps[k - 1].interleg_angle)  # the strike that starts this stance
        row["step_period"].append(step.step_period)
        row["step_length"].append(step.step_length)
    mean = {name: {key: float(np.mean(values)) for key, values in row.items()} for name, row in per_leg.items()}
    return Asymmetry(names, {n: mean[n]["interleg_angle"] for n in names},
                     {n: mean[n]["step_period"] for n in names},
                     {n: mean[n]["step_length"] for n in names}, gait.spectral_radius)


def symmetry_expression(system: ShootingSystem, target: SymmetryTarget):
    """c(z, p) of `target` on a shooting system (symbolic): first leg minus second leg."""
    d = system.descriptor_expressions
    plan = system.plan
    values = {0: [], 1: []}
    for k, step in enumerate(plan):
        if target is SymmetryTarget.PERIOD:
            values[step.stance].append(d[0, k])
        else:
            values[step.stance].append(d[1, k - 1])
    if not values[0] or not values[1]:
        raise GaitError("a symmetry needs both legs as stance leg in the period")
    return sum(values[0]) / len(values[0]) - sum(values[1]) / len(values[1])


@functools.lru_cache(maxsize=128)
def symmetry_function(system: ShootingSystem, target: SymmetryTarget) -> ca.Function:
    """c(z, p) of a symmetry as a function (its derivatives: `_symmetry_terms`)."""
    c = symmetry_expression(system, target)
    return ca.Function(f"symmetry_{target.value}", [system.z_symbol, system.p_symbol], [c],
                       ["z", "p"], ["c"])


def speed_expression(system: ShootingSystem):
    """Mean walking speed of the period: total step length over total duration (m/s)."""
    d = system.descriptor_expressions
    return ca.sum2(d[2, :]) / ca.sum2(d[0, :])


# ---------------------------------------------------------------------------
# The varied parameters
# ---------------------------------------------------------------------------

# Default bounds of varied foot and prosthesis keys (SI): wide physical ranges.
DEFAULT_BOUNDS = {
    "gain": (0.2, 10.0),
    "vertex_offset": (-0.08, 0.08),
    "hindfoot_arc": (0.0, 0.12),
    "forefoot_arc": (0.02, 0.30),
    "radius": (0.05, 2.0),
    "prosthesis_mass": (0.3, 6.0),
    "prosthesis_com_height": (0.05, 0.6),
}


@dataclass(frozen=True)
class DesignParameter:
    """A varied parameter: its problem key, value in the problem, bounds and scale (SI)."""

    name: str          # as in --vary, e.g. "prosthetic.foot.gain"
    problem_key: str   # dotted problem-file key, e.g. "legs.prosthetic.foot.gain"
    nominal: float
    lower: float
    upper: float

    @property
    def scale(self) -> float:
        return max(abs(self.nominal), 0.01)


def design_parameters(problem: Problem, names, bounds: dict | None = None) -> tuple[DesignParameter, ...]:
    """Validate the --vary names against a problem: a prosthetic-side foot key, or
    the prosthesis' mass / centre-of-mass height of a [person] problem."""
    bounds = bounds or {}
    legs = {leg.name: leg for leg in problem.legs}
    out = []
    for raw_name in names:
        name = raw_name[5:] if raw_name.startswith("legs.") else raw_name
        parts = name.split(".")
        leg = legs.get(parts[0])
        if leg is None or len(parts) not in (2, 3) or (len(parts) == 3 and parts[1] != "foot"):
            raise ProblemError(problem.source, f"--vary '{raw_name}': name a leg's foot key "
                               f"(<leg>.foot.<key>) or <leg>.prosthesis_mass / prosthesis_com_height; "
                               f"legs are {', '.join(legs)}")
        key = parts[-1]
        if len(parts) == 3:
            if key not in leg.foot.PARAMETERS:
                keys = (f"has keys {', '.join(leg.foot.PARAMETERS)}" if leg.foot.PARAMETERS else
                        "has no parameters to vary")
                raise ProblemError(problem.source, f"--vary '{raw_name}': the {leg.name} foot "
                                   f"({leg.foot.kind.value}) {keys}")
            nominal = float(getattr(leg.foot, key))
        else:
            table = problem.raw.get("legs", {}).get(leg.name, {})
            if key not in ("prosthesis_mass", "prosthesis_com_height") or "prosthesis_mass" not in table:
                raise ProblemError(problem.source, f"--vary '{raw_name}': only a prosthetic leg of a "
                                   "[person] problem has prosthesis_mass and prosthesis_com_height")
            nominal = _prosthesis(problem, leg.name)[key]
        lower, upper = bounds.get(raw_name, bounds.get(name, DEFAULT_BOUNDS.get(key, (-math.inf, math.inf))))
        if not lower < upper:
            raise ProblemError(problem.source, f"bounds of '{raw_name}': {lower} .. {upper} is empty")
        out.append(DesignParameter(name, _problem_key(problem, name), nominal, float(lower), float(upper)))
    if len({p.name for p in out}) != len(out):
        raise ProblemError(problem.source, "--vary names a parameter twice")
    return tuple(out)


def _prosthesis(problem: Problem, leg: str) -> dict:
    """The prosthesis' mass and centre-of-mass height, and the thigh's mass and moment."""
    table = problem.raw["legs"][leg]
    person = problem.raw["person"]
    mass = float(table["prosthesis_mass"])
    height = table.get("prosthesis_com_height")
    if height is None:
        if "calf_com_height" not in person:
            raise ProblemError(problem.source, "varying the prosthesis needs segment data in [person]")
        height = PROSTHESIS_COM_FRACTION * float(person["calf_com_height"])
    lumped = next(l for l in problem.legs if l.name == leg)
    return {"prosthesis_mass": mass, "prosthesis_com_height": float(height),
            "thigh_mass": lumped.mass - mass, "thigh_moment": lumped.mass * lumped.com_from_ankle - mass * height}


def parameter_expression(problem: Problem, design: tuple[DesignParameter, ...], v):
    """p(v): the parameter vector with the design parameters set to v (CasADi or numbers)."""
    names = parameter_names(problem)
    base = parameter_vector(problem)
    entries = [base[i] for i in range(len(base))]
    prosthesis = {}
    for i, d in enumerate(design):
        if d.name.split(".")[1] == "foot":
            entries[names.index(d.name)] = v[i]
        else:
            prosthesis.setdefault(d.name.split(".")[0], {})[d.name.split(".")[1]] = v[i]
    for leg, values in prosthesis.items():
        known = _prosthesis(problem, leg)
        m_p = values.get("prosthesis_mass", known["prosthesis_mass"])
        h_p = values.get("prosthesis_com_height", known["prosthesis_com_height"])
        mass = known["thigh_mass"] + m_p
        entries[names.index(f"{leg}.mass")] = mass
        entries[names.index(f"{leg}.com_from_ankle")] = (known["thigh_moment"] + m_p * h_p) / mass
    return ca.vertcat(*entries)


def problem_at(problem: Problem, design: tuple[DesignParameter, ...], values) -> Problem:
    """The problem with the design parameters set to `values` (validated)."""
    return problem.with_values({d.problem_key: float(x) for d, x in zip(design, values)})


# ---------------------------------------------------------------------------
# Stability as smooth constraints
# ---------------------------------------------------------------------------

def monodromy_expression(system: ShootingSystem):
    """The monodromy matrix M(z, p) (symbolic), as `ShootingSystem.monodromy`."""
    z = system.z_symbol
    jac = ca.jacobian(system.equations, z)
    open_rows = [i for i in range(system.n_z) if i not in set(system.closure_rows)]
    rest = [i for i in range(system.n_z) if i not in set(system.start_columns)]
    start = list(system.start_columns)
    closure = list(system.closure_rows)
    dz_dy = -ca.solve(jac[open_rows, rest], jac[open_rows, start])
    return jac[closure, start] + ca.DM.eye(4) + ca.mtimes(jac[closure, rest], dz_dy)


def jury_margins(monodromy, radius):
    """Four expressions, all >= 0 exactly when the three nonzero eigenvalues of the
    monodromy lie in |lambda| <= radius (Jury's criterion for a cubic)."""
    m2 = ca.mtimes(monodromy, monodromy)
    t1, t2, t3 = ca.trace(monodromy), ca.trace(m2), ca.trace(ca.mtimes(m2, monodromy))
    c1 = t1
    c2 = (t1 ** 2 - t2) / 2
    c3 = (t1 ** 3 - 3 * t1 * t2 + 2 * t3) / 6
    # lambda^3 - c1 lambda^2 + c2 lambda - c3, scaled lambda = radius mu: mu^3 + a2 mu^2 + a1 mu + a0.
    a2, a1, a0 = -c1 / radius, c2 / radius ** 2, -c3 / radius ** 3
    return ca.vertcat(1 + a2 + a1 + a0, 1 - a2 + a1 - a0, 1 - a0 ** 2 - (a0 * a2 - a1),
                      1 - a0 ** 2 + (a0 * a2 - a1))


# ---------------------------------------------------------------------------
# The symmetry solve
# ---------------------------------------------------------------------------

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
    symmetric stride walkable?); None: not judged."""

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
    def walkable(self) -> bool | None:
        """Is the answer's stride the gait the walker settles into from the default start?"""
        return self.gait.walked if self.gait is not None else None

    def to_dict(self) -> dict:
        gait = self.gait
        return {
            "problem": self.problem.name, "source": self.problem.source,
            "target": "both" if self.both else self.target.value, "objective": self.objective.value,
            "converged": self.converged, "optimal": self.optimal, "closest": self.closest,
            "status": self.status, "walkable": self.walkable,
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


class _SymmetryNLP:
    """The NLP of `symmetrize` on one shooting system (built once, solved from any start)."""

    def __init__(self, problem: Problem, system: ShootingSystem, design, target: SymmetryTarget,
                 settings: SymmetrySettings, least_squares: bool, both: bool, z0, v0):
        self.system, self.design = system, design
        n_v = len(design)
        z = system.z_symbol
        v_scaled = ca.MX.sym("v", n_v)
        scales = np.array([d.scale for d in design])
        v = v_scaled * scales
        p = parameter_expression(problem, design, v)

        def of_v(expression):  # a system expression with p = p(v)
            return ca.substitute([expression], [system.p_symbol], [p])[0]

        equations = of_v(system.equations)
        # Admissibility: heel strikes ahead, the planned phases, and the swing foot above
        # the slope at the nodes where it is ahead of the stance foot in the start gait.
        p0 = np.array(ca.DM(parameter_expression(problem, design, list(v0))), dtype=float).ravel()
        clear = np.array(system.clearance_function(z0, p0), dtype=float)
        min_gap = min_heel_strike_gap(problem, settings.orbit)
        ahead = [i for i in range(clear.shape[1]) if clear[1, i] > 2 * min_gap]
        heights = system.node_clearances[0, ahead].T if ahead else ca.MX(0, 1)
        gaps = of_v(ca.vertcat(system.gaps, system.phase_margins, heights))
        asym = of_v(symmetry_expression(system, target))
        other = of_v(symmetry_expression(system, target.other))
        nominal = np.array([d.nominal for d in design]) / scales
        x = [z, v_scaled]
        g = [equations, gaps]
        n_gaps = system.gaps.size1()
        n_margins = system.phase_margins.size1() + len(ahead)
        lbg = [np.zeros(system.n_z), np.concatenate([np.full(n_gaps, min_gap), np.zeros(n_margins)])]
        ubg = [np.zeros(system.n_z), np.full(n_gaps + n_margins, np.inf)]
        margin_var = None
        objective = settings.objective
        if least_squares:
            f = 1e2 * asym ** 2
        else:
            g.append(asym)
            lbg.append([0.0])
            ubg.append([0.0])
            if both:
                g.append(other)
                lbg.append([0.0])
                ubg.append([0.0])
            if objective is Objective.NOMINAL:
                f = ca.sumsqr(v_scaled - nominal)
            elif objective is Objective.SPEED:
                f = -of_v(speed_expression(system))
            elif objective is Objective.OTHER:
                f = 1e2 * other ** 2
            else:
                margin_var = ca.MX.sym("margin")
                x.append(margin_var)
                f = -margin_var
        if margin_var is not None or settings.stability_margin is not None:
            monodromy = of_v(monodromy_expression(system))
            radius = 1 - (margin_var if margin_var is not None else settings.stability_margin)
            g.append(jury_margins(monodromy, radius))
            lbg.append(np.zeros(4))
            ubg.append(np.full(4, np.inf))
        self.has_margin = margin_var is not None
        lb_v = np.array([d.lower for d in design]) / scales
        ub_v = np.array([d.upper for d in design]) / scales
        self.lbx = np.concatenate([system.lower_bounds(), lb_v] + ([[-1.0]] if self.has_margin else []))
        self.ubx = np.concatenate([np.full(system.n_z, np.inf), ub_v] + ([[0.999]] if self.has_margin else []))
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)
        self.scales = scales
        nlp = {"x": ca.vertcat(*x), "f": f, "g": ca.vertcat(*g)}
        # NaN trial points in Ipopt's line search are rejected and backtracked; CasADi's
        # warning about them is noise in a sweep's log.
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "show_eval_warnings": False, "calc_lam_p": False, "calc_lam_x": False,
                "ipopt.tol": settings.tol * 1e-1, "ipopt.constr_viol_tol": settings.tol * 1e-2,
                "ipopt.max_iter": settings.max_iter, "ipopt.hessian_approximation": "limited-memory"}
        self.solver = ca.nlpsol("symmetry", "ipopt", nlp, opts)
        self.asym = ca.Function("asym", [z, v_scaled], [asym])

    def solve(self, z0, v0, margin0: float = 0.0):
        x0 = np.concatenate([z0, np.asarray(v0) / self.scales] + ([[margin0]] if self.has_margin else []))
        sol = self.solver(x0=x0, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        stats = self.solver.stats()
        x = np.array(sol["x"], dtype=float).ravel()
        n_z = self.system.n_z
        z, v = x[:n_z], x[n_z:n_z + len(self.design)] * self.scales
        return z, v, stats


def _start_gait(problem: Problem, settings: SymmetrySettings) -> Gait:
    gait = solve(problem, settings.orbit)
    if not gait.converged:
        raise NoGaitError(f"'{problem.name}': no stride gait to start the symmetry solve from: {gait.reason}")
    return gait


def symmetrize(problem: Problem, target: SymmetryTarget, vary=("prosthetic.foot.gain",),
               settings: SymmetrySettings | None = None, bounds: dict | None = None,
               start: Gait | None = None, **options) -> SymmetryResult:
    """The prosthetic parameters `vary` that make the stride symmetric in `target` (module doc).
    Keyword `options` set fields of `settings` (`symmetrize(problem, target, tol=1e-10)`).

    Starts from the stride gait of `problem` (or `start`); the answer is re-described
    and verified at the returned parameters (independent simulation, multipliers).
    If no symmetric gait is found, the result (converged False) is the least
    asymmetric gait found within the bounds.
    """
    settings = with_options(settings or SymmetrySettings(), options, "symmetrize")
    return _symmetrize(problem, target, vary, settings, bounds, start, both=False)


def both_symmetries(problem: Problem, vary=("prosthetic.foot.gain", "prosthetic.foot.forefoot_arc"),
                    settings: SymmetrySettings | None = None, bounds: dict | None = None,
                    start: Gait | None = None) -> SymmetryResult:
    """Inter-leg-angle and step-period symmetry at once (two equality constraints).

    With two varied parameters the system is square (the objective has no freedom to
    use); with more, `settings.objective` chooses among the solutions.  If it has no
    solution in the bounds, the result (converged False) is the inter-leg-symmetric
    gait of least step-period asymmetry: how close the two symmetries come.
    """
    return _symmetrize(problem, SymmetryTarget.INTERLEG, vary, settings, bounds, start, both=True)


def _symmetrize(problem, target, vary, settings, bounds, start, both: bool) -> SymmetryResult:
    settings = settings or SymmetrySettings()
    started = time.perf_counter()
    design = design_parameters(problem, vary, bounds)
    gait0 = start or _start_gait(problem, settings)
    v0 = np.array([d.nominal for d in design])
    margin0 = max(1 - gait0.spectral_radius, -0.5)
    result = _solve_remeshed(problem, gait0.system, gait0.z, v0, margin0, design, target, settings, started,
                             both=both)
    if result.converged:
        return _judged(replace(result, both=both), settings)
    if _meets(result, settings, both):
        return _judged(_accepted(result, design, both, f"Ipopt: {result.status}"), settings)
    bracket = None if both or len(design) != 1 else _bracketing_start(problem, design[0], target, settings, gait0)
    if bracket is not None:
        # A second start where the asymmetry is known to change sign nearby: the NLP from
        # the nominal design can stall on admissibility constraints chosen from a gait far
        # from the answer (swing-foot clearance at the nodes where that gait's foot is ahead).
        value, gait1 = bracket
        retry = _solve_remeshed(problem, gait1.system, gait1.z, np.array([value]),
                                max(1 - gait1.spectral_radius, -0.5), design, target, settings, started)
        if retry.converged:
            return _judged(retry, settings)
        if _meets(retry, settings, both):
            return _judged(_accepted(retry, design, both, f"Ipopt: {result.status}, restarted: {retry.status}"),
                           settings)
    # No solution found: the least asymmetric gait within the bounds (for both
    # symmetries: the inter-leg one held, the step-period one least).
    fallback = replace(settings, objective=Objective.OTHER) if both else settings
    closest = _solve_remeshed(problem, gait0.system, gait0.z, v0, margin0, design, target, fallback, started,
                              least_squares=not both, closest=True)
    closest = replace(closest, objective=settings.objective, both=both)
    if _meets(closest, settings, both):
        how = f"Ipopt: {result.status}, least-squares fallback: {closest.status}"
        return _judged(_accepted(closest, design, both, how), settings)
    asym = closest.asymmetry
    what = (f"inter-leg and step-period symmetry together (closest: period asymmetry "
            f"{asym.period_difference:+.3e} s with inter-leg symmetry)" if both and asym else
            f"{target.value} symmetry (closest: asymmetry {closest.constraint:+.3e})")
    why = f"no gait with {what} found within the bounds (Ipopt: {result.status})"
    return _judged(replace(closest, converged=False, optimal=False, reason=why, status=result.status), settings)


def _accepted(result: SymmetryResult, design, both: bool, how: str) -> SymmetryResult:
    """A result that meets every constraint though Ipopt did not say so (its status is
    kept): the verified gait is the arbiter of admissibility (its heel strikes, phases
    and durations are those an independent simulation reproduces).  It is optimal only
    if the symmetries left no parameter free."""
    free = len(design) > (2 if both else 1)
    return replace(result, converged=True, closest=False, reason="", optimal=not free, both=both,
                   status=f"{how}; the answer meets every constraint on verification")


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


def _judged(result: SymmetryResult, settings: SymmetrySettings) -> SymmetryResult:
    """The result with its stride judged against the walk from the default start."""
    if settings.attractor is None or result.gait is None or not result.gait.converged:
        return result
    orbit = replace(settings.orbit, attractor=settings.attractor)
    return replace(result, gait=judge(result.gait, settings=orbit))


def _bracketing_start(problem: Problem, design: "DesignParameter", target: SymmetryTarget,
                      settings: SymmetrySettings, gait0: Gait, factor: float = 1.25, steps: int = 8):
    """(value, gait) next to the sign change of the asymmetry nearest the nominal value of
    one design parameter, or None: gaits at nominal x factor^k, k = 1 ... steps, in both
    directions within the bounds (each warm-started from its neighbour), the thesis'
    sweep used only to find a start for the NLP."""
    try:
        difference0 = asymmetry(gait0).difference(target)
    except GaitError:   # a start gait without an even number of steps
        return None
    sign0 = np.sign(difference0)
    nominal = design.nominal if design.nominal != 0 else design.scale
    walks = []
    for direction in (1, -1):
        values = [nominal * factor ** (direction * k) for k in range(1, steps + 1)]
        walks.append([v for v in values if design.lower <= v <= design.upper])
    found = []   # (distance of the sign change from the nominal, value, gait)
    for values in walks:
        previous, previous_value = gait0, design.nominal
        previous_difference = difference0
        for value in values:
            if found and abs(value - design.nominal) > found[0][0]:
                break   # any sign change further on is further from the nominal than the one found
            candidate = problem_at(problem, (design,), [value])
            gait = solve_near(previous, candidate, settings.orbit)
            if not gait.converged:
                gait = solve(candidate, settings.orbit)
            if not gait.converged:
                break
            difference = asymmetry(gait).difference(target)
            if np.sign(difference) != sign0:
                # the end of the bracket whose gait is closer to symmetric
                closer = (value, gait) if abs(difference) <= abs(previous_difference) else (previous_value, previous)
                found.append((abs(value - design.nominal), *closer))
                break
            previous, previous_value, previous_difference = gait, value, difference
    if not found:
        return None
    _, value, gait = min(found, key=lambda item: item[0])
    return value, gait


# A gait whose shooting intervals integrate less accurately than this is re-meshed.
REMESH_ERROR = 1e-10


def _solve_remeshed(problem, system, z0, v0, margin0, design, target, settings, started,
                    both: bool = False, least_squares: bool = False, closest: bool = False) -> SymmetryResult:
    """Solve the NLP; where the answer's durations outgrow the shooting mesh of the
    start, re-mesh from the answer and solve again (at most three times)."""
    for _ in range(3):
        nlp = _SymmetryNLP(problem, system, design, target, settings, least_squares, both, z0, v0)
        z, v, stats = nlp.solve(z0, v0, margin0)
        result = _result(problem, system, design, target, settings, z, v, stats, started, closest, both)
        gait = result.gait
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
    residual = float(np.max(np.abs(np.array(system.residual(z, p), dtype=float))))
    report = SolverReport(z, residual < settings.orbit.tol * 10, str(stats["return_status"]), residual,
                           int(stats["iter_count"]), "ipopt (symmetry)")
    gait = describe(solved_problem, system, report, settings.orbit, time.perf_counter() - started)
    asym = asymmetry(gait) if gait.converged else None
    constraint = float(symmetry_function(system, target)(z, p))
    reason = ""
    ok = bool(stats["success"]) and gait.converged and abs(constraint) <= settings.tol
    if both:
        constraint = max(abs(constraint), abs(float(symmetry_function(system, target.other)(z, p))))
        ok = ok and constraint <= settings.tol
    if settings.stability_margin is not None and gait.converged:
        ok = ok and gait.spectral_radius <= 1 - settings.stability_margin + 1e-8
    if not ok:
        reason = (gait.reason if not gait.converged else
                  f"Ipopt: {stats['return_status']}; symmetry residual {constraint:.2e}")
    return SymmetryResult(converged=ok, reason=reason, gait=gait, asymmetry=asym, constraint=constraint,
                          closest=closest, solve_time=time.perf_counter() - started, **base)


# ---------------------------------------------------------------------------
# Symmetry loci: continuation of the constrained system (Fig 4.7)
# ---------------------------------------------------------------------------

@functools.lru_cache(maxsize=128)
def _symmetry_terms(system: ShootingSystem, target: SymmetryTarget) -> ca.Function:
    """(c, dc/dz, dc/dp . dp1, dc/dp . dp2) of a symmetry on a shooting system."""
    c = symmetry_expression(system, target)
    z, p = system.z_symbol, system.p_symbol
    dp1, dp2 = ca.MX.sym("dp1", system.n_params), ca.MX.sym("dp2", system.n_params)
    return ca.Function("symmetry_terms", [z, p, dp1, dp2],
                       [c, ca.jacobian(c, z), ca.jtimes(c, p, dp1), ca.jtimes(c, p, dp2)])


class LocusCurve:
    """[G(z, p(u, a)); c(z, p(u, a))] = 0 in w = (z, u / u_scale, a / a_scale).

    u is the free prosthetic parameter solved for (e.g. the gain), a the locus
    parameter (e.g. the forefoot arc), the continuation parameter.
    """

    def __init__(self, base: Problem, system: ShootingSystem, target: SymmetryTarget, free, along,
                 free_scale: float, scale: float, orbit: OrbitSettings):
        self.base, self.system, self.target = base, system, target
        self.free, self.along = free, along
        self.free_scale, self.scale, self.settings = free_scale, scale, orbit
        self.base_p = parameter_vector(base)
        self.n = system.n_z + 1
        self._terms = _symmetry_terms(system, target)

    def value(self, w) -> float:
        return float(w[-1] * self.scale)

    def free_value(self, w) -> float:
        return float(w[-2] * self.free_scale)

    def parameters(self, w):
        p, dp_u = self.free.vector(self.base_p, self.free_value(w))
        p, dp_a = self.along.vector(p, self.value(w))
        return p, dp_u, dp_a

    def terms(self, w):
        z = w[:-2]
        p, dp_u, dp_a = self.parameters(w)
        g, jac, g_u = self.system.continuation_terms(z, p, dp_u)
        _, _, g_a = self.system.continuation_terms(z, p, dp_a)
        c, c_z, c_u, c_a = self._terms(z, p, dp_u, dp_a)
        top = np.column_stack([np.array(jac, dtype=float), np.array(g_u, dtype=float).ravel() * self.free_scale,
                               np.array(g_a, dtype=float).ravel() * self.scale])
        bottom = np.concatenate([np.array(c_z, dtype=float).ravel(), [float(c_u) * self.free_scale,
                                                                        float(c_a) * self.scale]])
        return (np.concatenate([np.array(g, dtype=float).ravel(), [float(c)]]), np.vstack([top, bottom]))

    def z(self, w) -> np.ndarray:
        return w[:-2]

    def p(self, w) -> np.ndarray:
        return self.parameters(w)[0]

    def with_system(self, system: ShootingSystem, z, w):
        curve = LocusCurve(self.base, system, self.target, self.free, self.along, self.free_scale, self.scale,
                           self.settings)
        return curve, np.concatenate([np.asarray(z, dtype=float), w[-2:]])

    def problem(self, w) -> Problem:
        overrides = self.free.overrides(self.base, self.free_value(w))
        overrides.update(self.along.overrides(self.base, self.value(w)))
        return self.base.with_values(overrides)

    def feasible(self, w) -> bool:
        return bool(np.all(np.isfinite(w)))

    def gait(self, w, residual) -> Gait:
        report = SolverReport(np.array(w[:-2]), True, "converged", residual, 0, "continuation")
        return describe(self.problem(w), self.system, report, self.settings, 0.0)


@dataclass
class Locus:
    """A symmetry locus: (along, free) pairs with their gaits, and why it ends at each side."""

    target: SymmetryTarget
    free: str
    along: str
    branches: list[Branch]

    def rows(self) -> list[dict]:
        rows = []
        for side, branch in enumerate(self.branches):
            for point in branch.points:
                gait = point.gait
                asym = asymmetry(gait) if gait.converged else None
                rows.append({"target": self.target.value, "side": side, self.along: point.parameter,
                             self.free: float(getattr_dotted(gait.problem, self.free)),
                             "stable": gait.stable, "spectral_radius": gait.spectral_radius,
                             "interleg_difference": asym.interleg_difference if asym else math.nan,
                             "period_difference": asym.period_difference if asym else math.nan,
                             "length_difference": asym.length_difference if asym else math.nan,
                             "special": "; ".join(point.labels)})
        rows.sort(key=lambda r: r[self.along])
        return rows

    @property
    def ends(self) -> list[str]:
        return [b.special[-1].label if b.special else (b.end.value if b.end else "interrupted")
                for b in self.branches]


class LocusContinuation(Continuation):
    """Follows a locus with the gait machinery of `continuation.Continuation` (phase
    re-planning, re-meshing, Floquet and physical tests); stops where the free
    parameter reaches its bounds."""

    def __init__(self, base: Problem, along, start: Gait, target: float, lower: float, upper: float,
                 settings: PALC, orbit: OrbitSettings, scale: float):
        super().__init__(base, along, start, target, settings, orbit)
        self.scale = scale
        self.lower, self.upper = lower, upper

    def evaluate(self, curve, w, residual, arclength) -> BranchPoint:
        point = super().evaluate(curve, w, residual, arclength)
        u = curve.free_value(w)
        point.tests["free_low"] = u - self.lower
        point.tests["free_high"] = self.upper - u
        return point

    def handle(self, branch, curve, name, w_event, point, state, t_new):
        if name.startswith("free_"):
            label = (f"the free parameter {curve.free.name} reaches its "
                     f"{'lower' if name == 'free_low' else 'upper'} bound")
            self._accept(branch, point)
            self._special(branch, SpecialKind.INVALID, point.parameter, label, "stops", point)
            branch.end, branch.end_reason = BranchEnd.STOPPED, label
            return "stop"
        return super().handle(branch, curve, name, w_event, point, state, t_new)


def symmetry_locus(problem: Problem, target: SymmetryTarget, free: str = "prosthetic.foot.gain",
                   along: str = "prosthetic.foot.forefoot_arc", start: float | None = None,
                   stop: float = 0.30, both_ways: bool = True, bounds: tuple[float, float] | None = None,
                   settings: PALC | None = None, orbit: OrbitSettings | None = None,
                   start_result: SymmetryResult | None = None) -> Locus:
    """The locus of symmetric gaits: `free` solved for as `along` varies (Fig 4.7).

    Starts from the one-parameter symmetry solve at `along` = `start` (the
    problem's value by default) and continues towards `stop` (and, with
    `both_ways`, back to the other end of the free parameter's bounds)."""
    from gaitopt.continuation.gaits import continuation_parameter

    orbit = orbit or OrbitSettings(period=2, attractor=None)
    settings = settings or PALC(step=0.02, max_step=0.08, max_points=200, switch_branches=False)
    free_parameter = continuation_parameter(problem, _problem_key(problem, free))
    along_parameter = continuation_parameter(problem, _problem_key(problem, along))
    if start is not None:
        problem = problem.with_values(along_parameter.overrides(problem, start))
    a0 = along_parameter.value(problem)
    key = free.split(".")[-1]
    lower, upper = bounds or DEFAULT_BOUNDS.get(key, (-math.inf, math.inf))
    first = start_result or symmetrize(problem, target, (free,), SymmetrySettings(orbit=orbit),
                                       bounds={free: (lower, upper)})
    if not first.converged:
        raise NoGaitError(f"no {target.value}-symmetric gait at {along} = {a0:g} to start the locus from: "
                        f"{first.reason}")
    gait = first.gait
    u0 = first.parameters[design_parameters(problem, (free,))[0].name]
    scale = max(abs(stop - a0), 1e-3)
    free_scale = max(abs(u0), 1e-2)
    base = gait.problem
    curve = LocusCurve(base, gait.system, target, free_parameter, along_parameter, free_scale, scale, orbit)
    w0 = np.concatenate([gait.z, [u0 / free_scale, a0 / scale]])
    branches = []
    ends = [stop] + ([a0 - (stop - a0) * 10] if both_ways else [])
    for target_value in ends:
        runner = LocusContinuation(base, along_parameter, gait, target_value, lower, upper, settings, orbit, scale)
        branch = Branch(along, 2, name=f"{target.value}:{'up' if target_value > a0 else 'down'}")
        runner.follow(branch, curve, w0.copy(), np.sign(target_value - a0))
        branches.append(branch)
    return Locus(target, free, along, branches)


def getattr_dotted(problem: Problem, name: str) -> float:
    """A leg's foot or prosthesis value by its --vary name, e.g. "prosthetic.foot.gain"."""
    parts = (name[5:] if name.startswith("legs.") else name).split(".")
    leg = next(l for l in problem.legs if l.name == parts[0])
    if parts[1] == "foot":
        return float(getattr(leg.foot, parts[2]))
    return _prosthesis(problem, leg.name)[parts[1]]


def _problem_key(problem: Problem, name: str) -> str:
    name = name[5:] if name.startswith("legs.") else name
    return f"legs.{name}" if "legs" in problem.raw else f"leg.{name.split('.', 1)[1]}"
