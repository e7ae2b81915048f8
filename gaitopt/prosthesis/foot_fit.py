"""The stiffness-profile fit of a prosthetic keel to a roll-over shape (thesis Section 5.3).

Load cases (guideline 1): at each sampled instant k of stance the ground reaction
F_k, in the shank frame, acts at the sole point under that instant's roll-over
point x_k, the keel clamped at the top of its pylon.  Each case is quasi-static:
a foot's first bending frequency (hundreds of Hz for a carbon keel of 0.1-0.2 kg)
is far above the 1-2 Hz content of the stance loads, so inertia is negligible.

The fit is one Ipopt NLP (simultaneous: the displacements of every case are
unknowns beside the design, tied by the equilibrium equations):

    min   sum_k |p_k(u_k) - t_k|^2 / n / s^2  +  w sum (second differences of h)^2 / s^2
    s.t.  dU/du (u_k; E, h) = F_k                  equilibrium, every case
          -sigma_allow <= N / A +- M (h / 2) / I <= sigma_allow   extreme fibres, both element ends
          E, h within bounds; optional stiffness bands

with p_k the deformed sole point under case k's load and t_k the target: the
roll-over point of that instant, (x_k, f(x_k)) on the target shape.  The design
is Young's modulus per part and/or the thickness of every element of chosen parts.

Stiffness bands (`StiffnessBand`): where the undeformed sole already lies close
to the target, the mismatch alone is smallest for a rigid foot, which no
energy-storing foot is.  A band asks the foot to deflect: at the case nearest
x_ref the load point moves along the load by |F| / k with k in [k_low, k_high]
(N/m), the heel or forefoot stiffness a designer specifies (e.g. from ISO 10328
test loads or a manufacturer's category).  It is linear in the displacements, so
it costs the NLP nothing in smoothness.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from gaitopt.prosthesis.bounds import BoundHit, DesignVariable, bound_hits
from gaitopt.prosthesis.keel import (
    BeamKinematics,
    Keel,
    element_forces,
    keel_functions,
    mass,
    section,
    snap_to_catalogue,
)
from gaitopt.prosthesis.keel_statics import KeelEquilibriumError, solve_static
from gaitopt.prosthesis.sole import sole_polyline, sole_weights, zero_slope_point


@dataclass(frozen=True)
class LoadCase:
    """One instant of stance: the roll-over point x (shank frame, m), the ground reaction
    on the foot in the shank frame (N), and the target point (shank frame, m)."""

    x: float
    force: tuple[float, float]
    target: tuple[float, float]


@dataclass(frozen=True)
class StiffnessBand:
    """|F| / (displacement of the load point along F) in [low, high] (N/m) at the case nearest x."""

    x: float
    low: float
    high: float


@dataclass(frozen=True)
class FitSettings:
    vary_modulus: tuple[str, ...] = ()
    """Components (or part names) whose Young's modulus is fitted, one value each."""
    vary_thickness: tuple[str, ...] = ()
    """Parts whose element thicknesses are fitted."""
    modulus_bounds: tuple[float, float] = (1e6, 1e12)
    thickness_bounds: tuple[float, float] = (2e-3, 0.03)
    smoothness: float = 1.0
    """Weight of the thickness profile's second differences (per mm^2, against mm^2 of mismatch)."""
    kinematics: BeamKinematics = BeamKinematics.LINEAR
    allowable: dict = field(default_factory=dict)
    """Allowable stress per component (Pa); one not listed is not stress-constrained."""
    bands: tuple[StiffnessBand, ...] = ()
    tol: float = 1e-8
    """Ipopt's tolerance on the scaled optimality conditions (mm^2 of mismatch)."""
    max_iter: int = 500
    scale: float = 1e-3
    """Length scale of the mismatch and the profile (m): residuals enter in mm."""


@dataclass(frozen=True)
class FitResult:
    converged: bool
    status: str
    moduli: np.ndarray           # per part (Pa)
    thickness: np.ndarray        # per element (m)
    rms: float                   # RMS distance of the deformed sole points from their targets (m)
    max_stress_ratio: float      # largest |sigma| / allowable over cases and elements (nan if none)
    displacements: np.ndarray    # (cases, dofs)
    deformed: np.ndarray         # (cases, 2) the deformed load points
    iterations: int
    at_bounds: tuple[BoundHit, ...] = ()   # the fitted values that ended at a bound


def case_load(keel: Keel, case: LoadCase) -> np.ndarray:
    """The case's force shared between the two sole nodes by the linear shape functions."""
    a, b, w = sole_weights(keel, case.x)
    load = np.zeros(keel.dofs)
    load[3 * a:3 * a + 2] += (1 - w) * np.asarray(case.force)
    load[3 * b:3 * b + 2] += w * np.asarray(case.force)
    return load


def load_point(keel: Keel, case: LoadCase, u):
    """The deformed position of the case's load point (u the full dof vector)."""
    a, b, w = sole_weights(keel, case.x)
    xa, xb = keel.nodes[a], keel.nodes[b]
    return ca.vertcat((1 - w) * (xa[0] + u[3 * a]) + w * (xb[0] + u[3 * b]),
                      (1 - w) * (xa[1] + u[3 * a + 1]) + w * (xb[1] + u[3 * b + 1]))


def _full(keel: Keel, free, u_free):
    u = ca.MX.zeros(keel.dofs) if isinstance(u_free, ca.MX) else ca.SX.zeros(keel.dofs)
    for k, d in enumerate(free):
        u[int(d)] = u_free[k]
    return u


def fit_stiffness(keel: Keel, cases: list[LoadCase], moduli, settings: FitSettings,
                  thickness=None, functions=None) -> FitResult:
    """The NLP of the module docstring, from `moduli` (per part) and `thickness` (per
    element, default the parts' own) as the start and the fixed values; `functions`:
    the keel's compiled functions for `settings.kinematics`, if already built."""
    # Long by design: one NLP (equilibrium per load case, stresses, bands, objective) built in the
    # order of the module docstring; its parts share the symbols.
    if settings.kinematics is BeamKinematics.COROTATIONAL and settings.vary_modulus + settings.vary_thickness:
        # From the linear fit's answer (esar_1: 7 iterations; from the start design, Ipopt's
        # limit at the moduli's lower bound and 300 mm deflections).
        linear = fit_stiffness(keel, cases, moduli, replace(settings, kinematics=BeamKinematics.LINEAR), thickness)
        if linear.converged:
            moduli, thickness = linear.moduli, linear.thickness
    functions = functions or keel_functions(keel, settings.kinematics)
    free = functions.free
    names = [part.name for part in keel.parts]
    moduli0 = np.asarray(moduli, dtype=float)
    thickness0 = np.asarray(keel.thickness if thickness is None else thickness, dtype=float)
    groups = [part.group for part in keel.parts]
    unknown = [n for n in settings.vary_modulus if n not in groups] + [n for n in settings.vary_thickness
                                                                      if n not in names]
    if unknown:
        raise ValueError(f"not a part or component of the keel: {', '.join(unknown)}; parts: {', '.join(names)}")
    modulus_groups = list(settings.vary_modulus)
    thickness_elements = np.concatenate([keel.part_elements[names.index(n)] for n in settings.vary_thickness]
                                        ) if settings.vary_thickness else np.array([], dtype=int)
    e_ref, s = 1e9, settings.scale
    v_e = ca.MX.sym("E_GPa", len(modulus_groups))
    v_h = ca.MX.sym("h_mm", len(thickness_elements))
    moduli_expr = ca.MX(ca.DM(moduli0))
    for p, group in enumerate(groups):
        if group in modulus_groups:
            moduli_expr[p] = v_e[modulus_groups.index(group)] * e_ref
    thickness_expr = ca.MX(ca.DM(thickness0))
    for k, e in enumerate(thickness_elements):
        thickness_expr[int(e)] = v_h[k] * s
    n_free = len(free)
    u_all = ca.MX.sym("u_mm", n_free * len(cases))
    constraints, lower, upper = [], [], []
    mismatch = 0
    force_scale = max(np.hypot(*c.force) for c in cases)
    allowable = {p: settings.allowable[part.group] for p, part in enumerate(keel.parts)
                 if part.group in settings.allowable}
    stresses = []
    for k, case in enumerate(cases):
        u_free = u_all[k * n_free:(k + 1) * n_free] * s
        load = case_load(keel, case)[free]
        constraints.append((functions.gradient(u_free, moduli_expr, thickness_expr) - load) / force_scale)
        lower.append(np.zeros(n_free))
        upper.append(np.zeros(n_free))
        u = _full(keel, free, u_free)
        point = load_point(keel, case, u)
        mismatch += ca.sumsqr((point - ca.DM(case.target)) / s)
        for e, (i, j) in enumerate(keel.elements):
            part = keel.element_part[e]
            if part not in allowable:
                continue
            area, inertia = section(thickness_expr[e], keel.parts[part].width)
            n, m1, m2 = element_forces(keel.nodes[i], keel.nodes[j], u[3 * i:3 * i + 3], u[3 * j:3 * j + 3],
                                       moduli_expr[part], area, inertia, settings.kinematics)
            for m in (m1, m2):
                for sign in (1, -1):
                    stress = (n / area + sign * m * thickness_expr[e] / (2 * inertia)) / allowable[part]
                    constraints.append(stress)
                    stresses.append(stress)
                    lower.append([-1.0])
                    upper.append([1.0])
    for band in settings.bands:
        k = int(np.argmin([abs(c.x - band.x) for c in cases]))
        case = cases[k]
        u = _full(keel, free, u_all[k * n_free:(k + 1) * n_free] * s)
        direction = np.asarray(case.force) / np.hypot(*case.force)
        a, b, w = sole_weights(keel, case.x)
        moved = ((1 - w) * (u[3 * a] * direction[0] + u[3 * a + 1] * direction[1])
                 + w * (u[3 * b] * direction[0] + u[3 * b + 1] * direction[1]))
        magnitude = float(np.hypot(*case.force))
        constraints.append(moved / s)
        lower.append([magnitude / band.high / s])
        upper.append([magnitude / band.low / s])
    objective = mismatch / len(cases)
    for part_name in settings.vary_thickness:
        elements = keel.part_elements[names.index(part_name)]
        h = thickness_expr[[int(e) for e in elements]] / s
        if len(elements) > 2:
            objective += settings.smoothness * ca.sumsqr(h[2:] - 2 * h[1:-1] + h[:-2])
    x = ca.vertcat(v_e, v_h, u_all)
    g = ca.vertcat(*constraints)
    solver = ca.nlpsol("keel_fit", "ipopt", {"x": x, "f": objective, "g": g},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": settings.tol,
                        "ipopt.max_iter": settings.max_iter, "ipopt.sb": "yes"})
    lo_e, hi_e = (b / e_ref for b in settings.modulus_bounds)
    lo_h, hi_h = (b / s for b in settings.thickness_bounds)
    first_part = [groups.index(group) for group in modulus_groups]
    x0 = np.concatenate([moduli0[first_part] / e_ref, thickness0[thickness_elements] / s,
                         start_displacements(keel, cases, moduli0, thickness0, settings.kinematics, functions) / s])
    lbx = np.concatenate([np.full(len(modulus_groups), lo_e), np.full(len(thickness_elements), lo_h),
                          np.full(len(cases) * n_free, -np.inf)])
    ubx = np.concatenate([np.full(len(modulus_groups), hi_e), np.full(len(thickness_elements), hi_h),
                          np.full(len(cases) * n_free, np.inf)])
    result = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=np.concatenate(lower), ubg=np.concatenate(upper))
    stats = solver.stats()
    values = np.array(result["x"], dtype=float).ravel()
    evaluate = ca.Function("values", [x], [moduli_expr, thickness_expr])
    moduli_fit, thickness_fit = (np.array(v, dtype=float).ravel() for v in evaluate(values))
    u_values = values[len(modulus_groups) + len(thickness_elements):].reshape(len(cases), n_free) * s
    displacements = np.zeros((len(cases), keel.dofs))
    displacements[:, free] = u_values
    deformed = np.array([np.array(load_point(keel, case, ca.DM(d)), dtype=float).ravel()
                         for case, d in zip(cases, displacements)])
    targets = np.array([c.target for c in cases])
    stress_ratio = (float(np.max(np.abs(np.array(ca.Function("s", [x], [ca.vertcat(*stresses)])(values)))))
                    if stresses else float("nan"))
    element_names = [names[keel.element_part[int(e)]] for e in thickness_elements]
    element_index = [int(e) - int(keel.part_elements[keel.element_part[int(e)]][0]) for e in thickness_elements]
    at_bounds = (bound_hits(DesignVariable.MODULUS, modulus_groups, [None] * len(modulus_groups),
                            values[:len(modulus_groups)] * e_ref, settings.modulus_bounds)
                 + bound_hits(DesignVariable.THICKNESS, element_names, element_index,
                              thickness_fit[thickness_elements], settings.thickness_bounds))
    # Only a full solve counts: "Solved To Acceptable Level" has looser tolerances.
    return FitResult(stats["return_status"] == "Solve_Succeeded", stats["return_status"], moduli_fit, thickness_fit,
                     float(np.sqrt(np.mean(np.sum((deformed - targets) ** 2, axis=1)))), stress_ratio,
                     displacements, deformed, int(stats["iter_count"]), at_bounds)


def start_displacements(keel: Keel, cases: list[LoadCase], moduli, thickness, kinematics: BeamKinematics,
                        functions) -> np.ndarray:
    """The fit's start for every case's displacements (free dofs, stacked): zero (linear
    kinematics), or the start design's own equilibrium (corotational)."""
    if kinematics is BeamKinematics.LINEAR:
        return np.zeros(len(cases) * len(functions.free))
    return np.concatenate([solve_static(keel, moduli, thickness, case_load(keel, case), kinematics, functions,
                                        load_steps=5)[functions.free] for case in cases])


# ---------------------------------------------------------------------------
# Load cases, placement guidelines, catalogue materials
# ---------------------------------------------------------------------------

def cases_from_measurement(stance, sample_time: float = 0.01) -> list[LoadCase]:
    """One measured stance's roll-over samples (`gait_data.RolloverData`): at each instant
    (every `sample_time` s, the thesis' Section 5.3.3) the ground reaction in the shank
    frame at the roll-over point, whose measured position is the target."""
    cases, last = [], -np.inf
    for t, x, y, force, inside in zip(stance.time, stance.x, stance.y, stance.force_shank, stance.in_shape):
        if inside and t - last >= sample_time - 1e-9:
            cases.append(LoadCase(float(x), (float(force[0]), float(force[1])), (float(x), float(y))))
            last = t
    return cases


def cases_from_gait(reaction, keel: Keel) -> list[LoadCase]:
    """A solved walker's step (`reactions.StepReactions`): the ground reaction in the shank
    frame at the walker's roll-over point at each sampled instant (pivot phases included:
    the load stays at the heel or toe).  The walker's roll-over shape passes through its
    own origin; it is placed so that its zero-slope point lies on the undeformed sole,
    where the pylon stands and deflection is least (guideline 2)."""
    x, y = reaction.rollover_x, reaction.rollover_y
    zero_x, zero_y = zero_slope_point(x, y)
    a, b, w = sole_weights(keel, zero_x)
    offset = (1 - w) * keel.nodes[a, 1] + w * keel.nodes[b, 1] - zero_y
    forces = reaction.shank_force * reaction.body_weight
    return [LoadCase(float(xi), (float(f[0]), float(f[1])), (float(xi), float(yi + offset)))
            for xi, yi, f in zip(x, y, forces)]


@dataclass(frozen=True)
class Guidelines:
    """The thesis' placement guidelines 2 and 3 (Section 5.3.1), as checks."""

    pylon_offset: float        # clamp x minus the target's zero-slope x (m)
    sole_length: float         # arc length of the undeformed sole (m)
    rollover_length: float     # arc length of the target roll-over shape (m)

    def problems(self, pylon_tol: float = 0.01, length_tol: float = 0.15) -> list[str]:
        """The guidelines broken, each as a sentence.  A value is compared as it is printed
        (0.1 mm, 0.1 %): the zero-slope point comes from a least-squares quadratic, whose
        rounding error (1e-16 m) must not refuse a foot placed exactly at the allowance."""
        out = []
        offset_mm = round(self.pylon_offset * 1e3, 1)
        if abs(offset_mm) > pylon_tol * 1e3:
            out.append(f"guideline 2: the pylon (clamp) stands {offset_mm:+.1f} mm from the roll-over shape's "
                       f"zero-slope point; allowed within {pylon_tol * 1e3:g} mm")
        excess = round((self.sole_length / self.rollover_length - 1) * 100, 1)
        if abs(excess) > length_tol * 100:
            out.append(f"guideline 3: the sole is {self.sole_length * 100:.1f} cm long, the roll-over shape "
                       f"{self.rollover_length * 100:.1f} cm ({excess:+.1f} %); allowed within {length_tol:.0%}")
        return out


MIN_ROLLOVER_SPAN = 1e-3
"""m: the least length along the shank's x axis of a roll-over shape that a keel is fitted to."""


def guidelines(keel: Keel, cases: list[LoadCase]) -> Guidelines:
    """Guideline 2: the zero-slope point of the targets (`zero_slope_point`);
    guideline 3: the sole's arc length against the targets' (sorted by x).  A ValueError
    for load cases whose roll-over points span less than `MIN_ROLLOVER_SPAN` (a point foot)."""
    span = float(np.ptp([c.target[0] for c in cases])) if cases else 0.0
    if span < MIN_ROLLOVER_SPAN:
        raise ValueError(f"its roll-over shape spans {span * 1e3:.3g} mm along the shank (a point foot's is a "
                         f"point; at least {MIN_ROLLOVER_SPAN * 1e3:g} mm): no shape to fit a keel to")
    targets = np.array(sorted(c.target for c in cases))
    zero_slope = zero_slope_point(targets[:, 0], targets[:, 1])[0]
    sole = sole_polyline(keel)
    length = float(np.sum(np.hypot(*np.diff(sole, axis=0).T)))
    target_length = float(np.sum(np.hypot(*np.diff(targets, axis=0).T)))
    return Guidelines(float(keel.nodes[keel.clamped[0], 0] - zero_slope), length, target_length)


def deflection_curve(keel: Keel, cases: list[LoadCase], moduli, thickness,
                     kinematics: BeamKinematics = BeamKinematics.LINEAR,
                     functions=None) -> tuple[np.ndarray, dict[str, float]]:
    """The deformed load point of every case for a given design (the thesis' 'deflection
    curve', Figs 5.17-5.21), by a forward solve per case, and the largest extreme-fibre
    stress |N / A| + |M| (h / 2) / I of each part over all cases (Pa)."""
    functions = functions or keel_functions(keel, kinematics)
    points, stress = [], {part.name: 0.0 for part in keel.parts}
    for case in cases:
        u = solve_static(keel, moduli, thickness, case_load(keel, case), kinematics, functions,
                         load_steps=1 if kinematics is BeamKinematics.LINEAR else 5)
        points.append(np.array(load_point(keel, case, ca.DM(u)), dtype=float).ravel())
        for e, (i, j) in enumerate(keel.elements):
            part = keel.parts[keel.element_part[e]]
            area, inertia = section(thickness[e], part.width)
            n, m1, m2 = (float(v) for v in element_forces(
                keel.nodes[i], keel.nodes[j], ca.DM(u[3 * i:3 * i + 3]), ca.DM(u[3 * j:3 * j + 3]),
                moduli[keel.element_part[e]], area, inertia, kinematics))
            peak = abs(n) / area + max(abs(m1), abs(m2)) * thickness[e] / (2 * inertia)
            stress[part.name] = max(stress[part.name], peak)
    return np.array(points), stress


# ---------------------------------------------------------------------------
# The design procedure of a foot problem
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class DesignStage:
    """One design of the procedure: its materials, thicknesses, deflection curve and fit."""

    name: str
    materials: dict[str, str]      # part -> catalogue material ("fitted modulus" where continuous)
    moduli: np.ndarray
    thickness: np.ndarray
    deflection: np.ndarray         # (cases, 2) deformed load points
    rms: float
    mass: float
    status: str = "forward solve"
    max_stress: dict = field(default_factory=dict)   # part -> largest extreme-fibre stress (Pa)
    at_bounds: tuple[BoundHit, ...] = ()             # fitted values that ended at a bound


@dataclass(frozen=True)
class FootDesign:
    source: str
    name: str
    targets: np.ndarray
    guidelines: Guidelines
    stages: list[DesignStage]

    def stage(self, name: str) -> DesignStage:
        return next(s for s in self.stages if s.name == name)

    def to_dict(self) -> dict:
        return {"foot": self.source, "name": self.name,
                "guidelines": {"pylon_offset": self.guidelines.pylon_offset,
                               "sole_length": self.guidelines.sole_length,
                               "rollover_length": self.guidelines.rollover_length},
                "stages": [{"name": s.name, "status": s.status, "rms": s.rms, "mass": s.mass,
                            "max_stress": s.max_stress,
                            "materials": s.materials, "moduli": dict(zip(s.materials, s.moduli.tolist())),
                            "thickness_range": [float(s.thickness.min()), float(s.thickness.max())],
                            "thickness": s.thickness.tolist(), "at_bounds": [h.to_dict() for h in s.at_bounds]}
                           for s in self.stages]}


def design_stage_count(problem) -> int:
    """How many stages `design_foot` makes of a foot problem (for a progress bar)."""
    return 1 + 2 * bool(problem.fit.get("vary_modulus")) + bool(problem.fit.get("vary_thickness"))


def design_foot(problem, cases: list[LoadCase], check: bool = True, progress=None) -> FootDesign:
    """The thesis' design loop as optimisation (Section 5.4): the initial design; the
    fitted moduli of `fit.vary_modulus`; those snapped to the nearest catalogue
    materials; then the thicknesses of `fit.vary_thickness` fitted with the snapped
    materials.  Stress limits wherever the catalogue knows the allowable stress.
    `check`: refuse a foot that breaks placement guidelines 2 or 3.  `progress(stage name)`
    is called as each stage is done."""
    from gaitopt.model.keys import ProblemError

    keel, materials, spec = problem.keel, problem.materials, problem.fit
    found = guidelines(keel, cases)
    if check and found.problems():
        raise ProblemError(problem.source, "; ".join(found.problems()), "clamp")
    kinematics = BeamKinematics(spec.get("kinematics", "linear"))
    allowable = {}
    for part in keel.parts:
        limit = materials[part.material].allowable_stress
        if limit is not None:
            allowable[part.group] = min(limit, allowable.get(part.group, limit))
    base = dict(kinematics=kinematics, allowable=allowable, smoothness=spec.get("smoothness", 1.0),
                thickness_bounds=tuple(spec.get("thickness_bounds", (2e-3, 0.03))), max_iter=1000,
                modulus_bounds=tuple(spec.get("modulus_bounds", (1e6, 1e12))))
    targets = np.array([c.target for c in cases])
    part_materials = {p.name: p.material for p in keel.parts}
    functions = keel_functions(keel, kinematics)  # built once for every stage and fit below

    def stage(name, moduli, thickness, names, status="forward solve", at_bounds=()):
        try:
            curve, stress = deflection_curve(keel, cases, moduli, thickness, kinematics, functions)
        except KeelEquilibriumError as error:
            raise KeelEquilibriumError(f"the {name} design ({kinematics.value} kinematics): {error}") from None
        rms = float(np.sqrt(np.mean(np.sum((curve - targets) ** 2, axis=1))))
        if progress is not None:
            progress(name)
        return DesignStage(name, dict(names), np.asarray(moduli, dtype=float), np.asarray(thickness, dtype=float),
                           curve, rms, mass(keel, materials, thickness, names), status, stress, at_bounds)

    stages = [stage("initial", problem.moduli, keel.thickness, part_materials)]
    vary = tuple(spec.get("vary_modulus", ()))
    moduli, names = problem.moduli, dict(part_materials)
    if vary:
        fit = fit_stiffness(keel, cases, moduli, FitSettings(vary_modulus=vary, **base), functions=functions)
        fitted = {p.name: (f"fitted modulus {fit.moduli[k] / 1e9:.3g} GPa" if p.group in vary else p.material)
                  for k, p in enumerate(keel.parts)}
        stages.append(stage("fitted moduli", fit.moduli, keel.thickness, fitted, fit.status, fit.at_bounds))
        chosen = snap_to_catalogue(keel, fit.moduli, materials, vary)
        names = {p.name: chosen.get(p.group, p.material) for p in keel.parts}
        moduli = np.array([materials[names[p.name]].youngs_modulus for p in keel.parts])
        stages.append(stage("catalogue materials", moduli, keel.thickness, names))
    thick = tuple(spec.get("vary_thickness", ()))
    if thick:
        fit = fit_stiffness(keel, cases, moduli, FitSettings(vary_thickness=thick, **base), functions=functions)
        stages.append(stage("fitted thickness", moduli, fit.thickness, names, fit.status, fit.at_bounds))
    return FootDesign(problem.source, problem.name, targets, found, stages)
