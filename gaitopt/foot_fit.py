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

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from .keel import Keel, Kinematics, element_forces, keel_functions, section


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
    """Parts whose Young's modulus is fitted."""
    vary_thickness: tuple[str, ...] = ()
    """Parts whose element thicknesses are fitted."""
    modulus_bounds: tuple[float, float] = (1e6, 300e9)
    thickness_bounds: tuple[float, float] = (1e-3, 0.03)
    smoothness: float = 1.0
    """Weight of the thickness profile's second differences (per mm^2, against mm^2 of mismatch)."""
    kinematics: Kinematics = Kinematics.LINEAR
    allowable: dict = field(default_factory=dict)
    """Allowable stress per part (Pa); a part not listed is not stress-constrained."""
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


def sole_weights(keel: Keel, x: float) -> tuple[int, int, float]:
    """The sole element under shank-frame x: its nodes a, b and the weight w of b
    (x = (1 - w) X_a + w X_b), clamped to the sole's ends."""
    sole = keel.sole_nodes()
    xs = keel.nodes[sole, 0]
    k = int(np.clip(np.searchsorted(xs, x) - 1, 0, len(sole) - 2))
    w = float(np.clip((x - xs[k]) / (xs[k + 1] - xs[k]), 0.0, 1.0))
    return int(sole[k]), int(sole[k + 1]), w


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
                  thickness=None) -> FitResult:
    """The NLP of the module docstring, from `moduli` (per part) and `thickness` (per
    element, default the parts' own) as the start and the fixed values."""
    functions = keel_functions(keel, settings.kinematics)
    free = functions.free
    names = [part.name for part in keel.parts]
    moduli0 = np.asarray(moduli, dtype=float)
    thickness0 = np.asarray(keel.thickness if thickness is None else thickness, dtype=float)
    modulus_parts = [names.index(n) for n in settings.vary_modulus]
    thickness_elements = np.concatenate([keel.part_elements[names.index(n)] for n in settings.vary_thickness]
                                        ) if settings.vary_thickness else np.array([], dtype=int)
    e_ref, s = 1e9, settings.scale
    v_e = ca.MX.sym("E_GPa", len(modulus_parts))
    v_h = ca.MX.sym("h_mm", len(thickness_elements))
    moduli_expr = ca.MX(ca.DM(moduli0))
    for k, p in enumerate(modulus_parts):
        moduli_expr[p] = v_e[k] * e_ref
    thickness_expr = ca.MX(ca.DM(thickness0))
    for k, e in enumerate(thickness_elements):
        thickness_expr[int(e)] = v_h[k] * s
    n_free = len(free)
    u_all = ca.MX.sym("u_mm", n_free * len(cases))
    constraints, lower, upper = [], [], []
    mismatch = 0
    force_scale = max(np.hypot(*c.force) for c in cases)
    allowable = {names.index(n): v for n, v in settings.allowable.items()}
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
    x0 = np.concatenate([moduli0[modulus_parts] / e_ref, thickness0[thickness_elements] / s,
                         np.zeros(len(cases) * n_free)])
    lbx = np.concatenate([np.full(len(modulus_parts), lo_e), np.full(len(thickness_elements), lo_h),
                          np.full(len(cases) * n_free, -np.inf)])
    ubx = np.concatenate([np.full(len(modulus_parts), hi_e), np.full(len(thickness_elements), hi_h),
                          np.full(len(cases) * n_free, np.inf)])
    result = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=np.concatenate(lower), ubg=np.concatenate(upper))
    stats = solver.stats()
    values = np.array(result["x"], dtype=float).ravel()
    evaluate = ca.Function("values", [x], [moduli_expr, thickness_expr])
    moduli_fit, thickness_fit = (np.array(v, dtype=float).ravel() for v in evaluate(values))
    u_values = values[len(modulus_parts) + len(thickness_elements):].reshape(len(cases), n_free) * s
    displacements = np.zeros((len(cases), keel.dofs))
    displacements[:, free] = u_values
    deformed = np.array([np.array(load_point(keel, case, ca.DM(d)), dtype=float).ravel()
                         for case, d in zip(cases, displacements)])
    targets = np.array([c.target for c in cases])
    stress_ratio = (float(np.max(np.abs(np.array(ca.Function("s", [x], [ca.vertcat(*stresses)])(values)))))
                    if stresses else float("nan"))
    # Only a full solve counts: "Solved To Acceptable Level" has looser tolerances.
    return FitResult(stats["return_status"] == "Solve_Succeeded", stats["return_status"], moduli_fit, thickness_fit,
                     float(np.sqrt(np.mean(np.sum((deformed - targets) ** 2, axis=1)))), stress_ratio,
                     displacements, deformed, int(stats["iter_count"]))
