"""A prosthetic foot's keel as a planar frame of beam elements (thesis Section 5.3).

Each part (forefoot spring, heel spring, pylon, ...) is a chain of straight
two-node elements along its centreline; parts are joined rigidly where their
nodes coincide; the node at the top of the pylon is clamped (guideline 1: fixed
at the top of the shank).  Nodes carry (u_x, u_y, phi): displacements and the
rotation of the cross-section.

Element: Euler-Bernoulli with axial stretching.  The keel's springs are slender
(thickness / length below 1/10), so shear deformation changes deflections by
order (h / L)^2 ~ 1e-2 at most, below what a roll-over shape is measured to; a
Timoshenko element would add a shear modulus per material that the thesis' tables
do not all give.  The element's strain energy is written in its local deformation
measures, elongation e and the end rotations a, b relative to the chord,

    U = EA / (2 L) e^2 + (2 EI / L) (a^2 + a b + b^2),

which is the standard cubic-Hermite element (exact for end loads).  Two kinematics:

* `BeamKinematics.LINEAR`: e, a, b linear in the displacements (small deflection);
  U is quadratic, its Hessian the usual 6 x 6 stiffness matrix;
* `BeamKinematics.COROTATIONAL`: e = l - L and the rotations measured from the
  current chord (Crisfield 1991, ch. 7): exact rigid-body motions, large
  deflections with small strains; validated against the elastica.

Everything is CasADi expressions of the design (Young's modulus per part,
thickness per element), so stiffness, equilibrium and stresses are
differentiable for the stiffness fit (`foot_fit`).  Units SI.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from gaitopt.model import shipped
from gaitopt.model.keys import ProblemError, toml_value
from gaitopt.model.problem import read_toml

DOF_PER_NODE = 3


class BeamKinematics(enum.Enum):
    LINEAR = "linear"
    COROTATIONAL = "corotational"


@dataclass(frozen=True)
class Part:
    """One part of a keel: a chain of elements through `points` (m), of rectangular
    section `width` x thickness, thickness per element (or one value for all)."""

    name: str
    points: np.ndarray          # (n + 1, 2) node positions along the centreline
    thickness: np.ndarray       # (n,) per element (m)
    width: float
    material: str
    sole: bool = False          # does the sole (the contact with the ground) run along this part?
    component: str = ""         # parts of one component share a fitted modulus (default: the name)

    @property
    def group(self) -> str:
        return self.component or self.name


@dataclass
class Keel:
    """The assembled frame: nodes, elements and which part each element belongs to."""

    parts: tuple[Part, ...]
    nodes: np.ndarray                        # (N, 2)
    elements: np.ndarray                     # (M, 2) node indices
    element_part: np.ndarray                 # (M,) part index
    clamped: tuple[int, ...]                 # clamped nodes (all three dofs)
    part_elements: list[np.ndarray] = field(default_factory=list)

    @property
    def dofs(self) -> int:
        return DOF_PER_NODE * len(self.nodes)

    @property
    def free_dofs(self) -> np.ndarray:
        fixed = {DOF_PER_NODE * n + k for n in self.clamped for k in range(DOF_PER_NODE)}
        return np.array([d for d in range(self.dofs) if d not in fixed], dtype=int)

    @property
    def lengths(self) -> np.ndarray:
        d = self.nodes[self.elements[:, 1]] - self.nodes[self.elements[:, 0]]
        return np.hypot(d[:, 0], d[:, 1])

    @property
    def thickness(self) -> np.ndarray:
        """The parts' element thicknesses, in element order."""
        return np.concatenate([part.thickness for part in self.parts])

    def sole_nodes(self) -> np.ndarray:
        """Nodes of the sole parts, ordered heel to toe (by x)."""
        nodes = sorted({int(n) for e, p in zip(self.elements, self.element_part)
                        if self.parts[p].sole for n in e}, key=lambda n: self.nodes[n, 0])
        return np.array(nodes, dtype=int)


def assemble(parts, clamp, tol: float = 1e-9) -> Keel:
    """Nodes merged where parts meet (within `tol` m); the node nearest `clamp` clamped."""
    nodes: list[np.ndarray] = []

    def node_index(point):
        for i, other in enumerate(nodes):
            if np.hypot(*(other - point)) < tol:
                return i
        nodes.append(np.array(point, dtype=float))
        return len(nodes) - 1

    elements, element_part, part_elements = [], [], []
    for p, part in enumerate(parts):
        ids = [node_index(point) for point in np.asarray(part.points, dtype=float)]
        first = len(elements)
        for a, b in zip(ids, ids[1:]):
            elements.append((a, b))
            element_part.append(p)
        part_elements.append(np.arange(first, len(elements)))
    nodes_array = np.array(nodes)
    clamped = int(np.argmin(np.hypot(*(nodes_array - np.asarray(clamp, dtype=float)).T)))
    return Keel(tuple(parts), nodes_array, np.array(elements, dtype=int), np.array(element_part, dtype=int),
                (clamped,), part_elements)


# ---------------------------------------------------------------------------
# Energy, stiffness, equilibrium
# ---------------------------------------------------------------------------

def section(thickness, width):
    """Area and second moment of a rectangular section b x h: A = b h, I = b h^3 / 12."""
    return width * thickness, width * thickness**3 / 12


def element_deformation(x1, x2, u1, u2, kinematics: BeamKinematics):
    """Local deformation (elongation e, end rotations a, b from the chord) and the
    initial length L of one element: x1, x2 initial node positions (numbers), u1, u2 =
    (u_x, u_y, phi) of its nodes (expressions)."""
    d0 = np.asarray(x2, dtype=float) - np.asarray(x1, dtype=float)
    length = float(np.hypot(*d0))
    t0 = d0 / length                      # initial chord direction
    n0 = np.array([-t0[1], t0[0]])
    du = ca.vertcat(u2[0] - u1[0], u2[1] - u1[1])
    if kinematics is BeamKinematics.LINEAR:
        elongation = ca.dot(ca.DM(t0), du)
        chord_rotation = ca.dot(ca.DM(n0), du) / length
    else:
        d = ca.DM(d0) + du
        elongation = ca.sqrt(ca.dot(d, d)) - length
        # rotation of the chord from its initial direction, without wrapping
        chord_rotation = ca.atan2(t0[0] * d[1] - t0[1] * d[0], t0[0] * d[0] + t0[1] * d[1])
    return elongation, u1[2] - chord_rotation, u2[2] - chord_rotation, length


def element_energy(x1, x2, u1, u2, modulus, area, inertia, kinematics: BeamKinematics):
    """U of one element (module docstring)."""
    e, a, b, length = element_deformation(x1, x2, u1, u2, kinematics)
    return modulus * area / (2 * length) * e**2 + 2 * modulus * inertia / length * (a**2 + a * b + b**2)


def element_forces(x1, x2, u1, u2, modulus, area, inertia, kinematics: BeamKinematics):
    """Axial force N and the bending moments at both ends, M1 = EI (4a + 2b) / L and
    M2 = EI (2a + 4b) / L (the derivatives of U)."""
    e, a, b, length = element_deformation(x1, x2, u1, u2, kinematics)
    return (modulus * area * e / length, modulus * inertia * (4 * a + 2 * b) / length,
            modulus * inertia * (2 * a + 4 * b) / length)


def strain_energy(keel: Keel, u, moduli, thickness, kinematics: BeamKinematics = BeamKinematics.LINEAR):
    """Total strain energy: u the full dof vector, moduli per part, thickness per element."""
    total = 0
    for k, (i, j) in enumerate(keel.elements):
        part = keel.parts[keel.element_part[k]]
        area, inertia = section(thickness[k], part.width)
        total += element_energy(keel.nodes[i], keel.nodes[j], u[3 * i:3 * i + 3], u[3 * j:3 * j + 3],
                                moduli[keel.element_part[k]], area, inertia, kinematics)
    return total


@dataclass(frozen=True)
class KeelFunctions:
    """Compiled functions of a keel, inputs (u_free, moduli, thickness[, load])."""

    energy: ca.Function       # (u_free, moduli, thickness) -> U
    gradient: ca.Function     # -> dU/du_free: internal forces
    stiffness: ca.Function    # -> d2U/du_free2: tangent stiffness
    free: np.ndarray


def keel_functions(keel: Keel, kinematics: BeamKinematics = BeamKinematics.LINEAR) -> KeelFunctions:
    """The keel's compiled functions of (free displacements, moduli, thicknesses): strain
    energy, its gradient (internal forces) and Hessian (tangent stiffness)."""
    free = keel.free_dofs
    u_free = ca.SX.sym("u", len(free))
    u = ca.SX.zeros(keel.dofs)
    for k, d in enumerate(free):
        u[int(d)] = u_free[k]
    moduli = ca.SX.sym("E", len(keel.parts))
    thickness = ca.SX.sym("h", len(keel.elements))
    energy = strain_energy(keel, u, moduli, thickness, kinematics)
    gradient = ca.gradient(energy, u_free)
    hessian = ca.jacobian(gradient, u_free)
    args, names = [u_free, moduli, thickness], ["u", "E", "h"]
    return KeelFunctions(ca.Function("energy", args, [energy], names, ["U"]),
                         ca.Function("internal", args, [gradient], names, ["f"]),
                         ca.Function("stiffness", args, [hessian], names, ["K"]), free)


def full_stiffness(keel: Keel, moduli, thickness) -> np.ndarray:
    """The unconstrained (no clamp) linear stiffness matrix, for checks."""
    u = ca.SX.sym("u", keel.dofs)
    energy = strain_energy(keel, u, moduli, thickness, BeamKinematics.LINEAR)
    hessian = ca.hessian(energy, u)[0]
    return np.array(ca.Function("K", [u], [hessian])(np.zeros(keel.dofs)), dtype=float)


def nodal_load(keel: Keel, node: int, force) -> np.ndarray:
    """A full-length load vector with `force` (F_x, F_y[, M]) at `node`."""
    load = np.zeros(keel.dofs)
    values = np.asarray(force, dtype=float)
    load[3 * node:3 * node + len(values)] = values
    return load


# ---------------------------------------------------------------------------
# Materials and keel problem files
# ---------------------------------------------------------------------------

MATERIALS = shipped.PROBLEMS / "feet" / "materials.toml"


@dataclass(frozen=True)
class Material:
    name: str
    description: str
    density: float                 # kg/m^3
    youngs_modulus: float          # Pa
    poisson_ratio: float
    allowable_stress: float | None  # Pa; None: unknown
    family: str = ""                # composite, metal, polymer, foam, wood: where a fit may snap to


def load_materials(path=MATERIALS) -> dict[str, Material]:
    """The materials catalogue (`problems/feet/materials.toml`, Tables 5.5-5.7)."""
    path = Path(path)
    raw = read_toml(path, "materials catalogue")
    out = {}
    for name, table in raw.items():
        for key in ("density", "youngs_modulus", "poisson_ratio", "allowable_stress"):
            if key not in table:
                raise ProblemError(str(path), f"material '{name}': missing key '{key}'", f"{name}.{key}")
        allowable = table["allowable_stress"]
        if allowable != "unknown" and not (isinstance(allowable, (int, float)) and allowable > 0):
            raise ProblemError(str(path), f"key '{name}.allowable_stress' = {toml_value(allowable)}: a stress > 0 Pa or "
                               "\"unknown\"", f"{name}.allowable_stress")
        for key in ("density", "youngs_modulus"):
            if not (isinstance(table[key], (int, float)) and table[key] > 0):
                raise ProblemError(str(path), f"key '{name}.{key}' = {toml_value(table[key])}: must be a number > 0",
                                   f"{name}.{key}")
        out[name] = Material(name, table.get("description", name), float(table["density"]),
                             float(table["youngs_modulus"]), float(table["poisson_ratio"]),
                             None if allowable == "unknown" else float(allowable), str(table.get("family", "")))
    return out


PART_KEYS = {
    "name": "the part's name (component of the foot)",
    "material": "a key of the materials catalogue",
    "centreline": "[[x, y], ...] control points in the shank frame (m), at least two",
    "thickness": "m: one value, or one per control point (linear between them)",
    "element_thickness": "m, one value per element from the centreline's first point (a fitted profile, as "
                         "`fit-foot --out` writes it); instead of thickness",
    "width": "m, the section's width (> 0)",
    "elements": "elements along the centreline (integer >= 1, default 10)",
    "sole": "true if the part's underside is the sole (default false)",
    "component": "parts of one component share a fitted modulus (default: the name)",
}
KEEL_KEYS = {"name", "clamp", "materials", "parts", "fit"}
FIT_KEYS = {
    "vary_modulus": "components (or parts) whose Young's modulus is fitted, a list of names",
    "vary_thickness": "parts whose element thicknesses are fitted, a list of names",
    "smoothness": "weight of the thickness profile's second differences (>= 0, default 1)",
    "thickness_bounds": "[low, high] in m (default [0.002, 0.03])",
    "modulus_bounds": "[low, high] in Pa (default [1e6, 1e12], above every catalogue material)",
    "kinematics": "\"linear\" (default) or \"corotational\" (large deflection)",
}


@dataclass(frozen=True)
class KeelProblem:
    """A foot from a problem file: its keel, the materials and the [fit] table (the target
    roll-over shape and its loads come from a trial or a walker, `foot_fit`)."""

    source: str
    name: str
    keel: Keel
    materials: dict[str, Material]
    fit: dict = field(default_factory=dict)   # the [fit] table (FIT_KEYS), checked
    tables: dict = field(default_factory=dict, repr=False)   # the file's tables as read (`foot_file`)
    materials_path: Path = MATERIALS           # the catalogue the foot was read with

    @property
    def moduli(self) -> np.ndarray:
        return np.array([self.materials[p.material].youngs_modulus for p in self.keel.parts])

    @property
    def mass(self) -> float:
        """Mass of the modelled parts (kg): density x width x thickness x length."""
        return mass(self.keel, self.materials, self.keel.thickness)


def mass(keel: Keel, materials: dict[str, Material], thickness, chosen: dict | None = None) -> float:
    """Mass of the keel's parts (kg): density x width x thickness x length, element by element;
    `chosen`: part name -> the catalogue material a design gives it (a part not in it, or
    given a fitted modulus that no catalogue material has, keeps its own material's density)."""
    chosen = chosen or {}
    density = [materials[chosen.get(part.name) if chosen.get(part.name) in materials else part.material].density
               for part in keel.parts]
    lengths = keel.lengths
    return float(sum(density[p] * keel.parts[p].width * thickness[e] * lengths[e]
                     for e, p in enumerate(keel.element_part)))


def finite_numbers(source, key: str, value, what: str) -> np.ndarray:
    """A file's `value` as a float array, or a ProblemError naming `key`: numbers only (not
    strings or booleans), each finite, in a regular shape."""
    def numbers(v):
        return all(numbers(x) for x in v) if isinstance(v, list) else (
            isinstance(v, (int, float)) and not isinstance(v, bool))

    array = None
    if numbers(value):
        try:
            array = np.asarray(value, dtype=float)
        except ValueError:   # a ragged list
            array = None
    if array is None or not np.all(np.isfinite(array)):
        raise ProblemError(source, f"key '{key}' = {toml_value(value)}: {what}, finite numbers", key)
    return array


def _part(source, index, table, materials) -> Part:
    where = f"parts[{index}]"
    unknown = set(table) - set(PART_KEYS)
    if unknown:
        key = sorted(unknown)[0]
        raise ProblemError(source, f"unknown key '{where}.{key}'; allowed: {', '.join(PART_KEYS)}", f"{where}.{key}")
    if "thickness" in table and "element_thickness" in table:
        raise ProblemError(source, f"'{where}' has both thickness and element_thickness: give one",
                           f"{where}.element_thickness")
    for key in ("name", "material", "centreline", "width") + (() if "element_thickness" in table else ("thickness",)):
        if key not in table:
            raise ProblemError(source, f"missing key '{where}.{key}': {PART_KEYS[key]}", f"{where}.{key}")
    name = table["name"]
    if table["material"] not in materials:
        raise ProblemError(source, f"key '{where}.material' = {toml_value(table['material'])}: not in the catalogue; "
                           f"known: {', '.join(sorted(materials))}", f"{where}.material")
    points = finite_numbers(source, f"{where}.centreline", table["centreline"], PART_KEYS["centreline"])
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2:
        raise ProblemError(source, f"key '{where}.centreline': {PART_KEYS['centreline']}", f"{where}.centreline")
    elements = table.get("elements", 10)
    if not (isinstance(elements, int) and not isinstance(elements, bool) and elements >= 1):
        raise ProblemError(source, f"key '{where}.elements' = {toml_value(elements)}: {PART_KEYS['elements']}",
                           f"{where}.elements")
    width = table["width"]
    if not (isinstance(width, (int, float)) and not isinstance(width, bool) and 0 < width < math.inf):
        raise ProblemError(source, f"key '{where}.width' = {toml_value(width)}: {PART_KEYS['width']}", f"{where}.width")
    thickness = np.atleast_1d(finite_numbers(source, f"{where}.thickness", table.get("thickness", 1.0),
                                             PART_KEYS["thickness"]))
    if thickness.ndim != 1 or len(thickness) not in (1, len(points)) or np.any(thickness <= 0):
        raise ProblemError(source, f"key '{where}.thickness' = {toml_value(table['thickness'])}: {PART_KEYS['thickness']}, "
                           "all > 0", f"{where}.thickness")
    # Each straight piece of the centreline gets elements in proportion to its length (at
    # least one), so control points, where parts join, are nodes; thickness linear in arc length.
    pieces = np.hypot(*np.diff(points, axis=0).T)
    if np.any(pieces <= 0):
        raise ProblemError(source, f"key '{where}.centreline': repeated control point", f"{where}.centreline")
    arc = np.concatenate([[0.0], np.cumsum(pieces)])
    counts = np.maximum(1, np.round(elements * pieces / arc[-1]).astype(int))
    s = np.concatenate([np.linspace(arc[k], arc[k + 1], n + 1)[:-1] for k, n in enumerate(counts)] + [[arc[-1]]])
    nodes = np.column_stack([np.interp(s, arc, points[:, 0]), np.interp(s, arc, points[:, 1])])
    profile = thickness if len(thickness) > 1 else np.full(len(points), thickness[0])
    values = np.interp((s[1:] + s[:-1]) / 2, arc, profile)
    if "element_thickness" in table:
        given = finite_numbers(source, f"{where}.element_thickness", table["element_thickness"],
                               PART_KEYS["element_thickness"])
        if given.shape != values.shape or np.any(given <= 0):
            raise ProblemError(source, f"key '{where}.element_thickness': {len(values)} values > 0 (m), one per "
                               f"element of this centreline, not {given.size}", f"{where}.element_thickness")
        values = given
    for key, kind in (("name", str), ("component", str), ("sole", bool)):
        if key in table and not isinstance(table[key], kind):   # "false" is no boolean
            raise ProblemError(source, f"key '{where}.{key}' = {toml_value(table[key])}: {PART_KEYS[key]}, "
                               f"{'a string' if kind is str else 'true or false'}", f"{where}.{key}")
    return Part(str(name), nodes, values, float(width), table["material"], table.get("sole", False),
                str(table.get("component", "")))


def load_keel(path, materials_path=None) -> KeelProblem:
    """A keel problem file (`problems/feet/*.toml`; keys in `KEEL_KEYS` and `PART_KEYS`),
    or a shipped one by name ("feet/esar_1")."""
    path = shipped.resolve(path)
    source = str(path)
    raw = read_toml(path, "foot file", KEEL_KEYS)
    for key in ("clamp", "parts"):
        if key not in raw:
            raise ProblemError(source, f"missing key '{key}'", key)
    for key in ("name", "materials"):
        if key in raw and not isinstance(raw[key], str):
            raise ProblemError(source, f"key '{key}' = {toml_value(raw[key])}: a string", key)
    if not (isinstance(raw["parts"], list) and raw["parts"] and all(isinstance(t, dict) for t in raw["parts"])):
        raise ProblemError(source, "key 'parts': one [[parts]] table per part", "parts")
    catalogue = materials_path or (path.parent / raw["materials"] if "materials" in raw else MATERIALS)
    materials = load_materials(catalogue)
    parts = [_part(source, i, table, materials) for i, table in enumerate(raw["parts"])]
    for i, part in enumerate(parts):   # a name is how a fit and its report know a part (an outside trial)
        if part.name in [other.name for other in parts[:i]]:
            raise ProblemError(source, f"key 'parts[{i}].name' = {toml_value(part.name)}: another part has this "
                               "name; each part needs its own", f"parts[{i}].name")
    if not any(part.sole for part in parts):
        raise ProblemError(source, "no part has sole = true: the loads need a sole", "parts")
    clamp = finite_numbers(source, "clamp", raw["clamp"], "[x, y] of the clamped node in the shank frame (m)")
    if clamp.shape != (2,):
        raise ProblemError(source, f"key 'clamp' = {toml_value(raw['clamp'])}: [x, y] of the clamped node in the shank "
                           "frame (m)", "clamp")
    keel = assemble(parts, clamp)
    if np.hypot(*(keel.nodes[keel.clamped[0]] - clamp)) > 1e-9:
        raise ProblemError(source, f"key 'clamp' = {toml_value(raw['clamp'])}: not a node of any part (the clamp is at "
                           "the top of the pylon, guideline 1)", "clamp")
    _check_connected(source, keel)
    fit = raw.get("fit", {})
    unknown = set(fit) - set(FIT_KEYS)
    if unknown:
        key = sorted(unknown)[0]
        raise ProblemError(source, f"unknown key 'fit.{key}'; allowed: {', '.join(FIT_KEYS)}", f"fit.{key}")
    names = {part.name for part in parts} | {part.group for part in parts}
    for key in ("vary_modulus", "vary_thickness"):
        for name in fit.get(key, []):
            if name not in names or (key == "vary_thickness" and name not in {p.name for p in parts}):
                raise ProblemError(source, f"key 'fit.{key}' names {toml_value(name)}: not a "
                                   f"{'part' if key == 'vary_thickness' else 'part or component'} of this foot "
                                   f"({', '.join(sorted(names))})", f"fit.{key}")
    if fit.get("kinematics", "linear") not in ("linear", "corotational"):
        raise ProblemError(source, f"key 'fit.kinematics' = {toml_value(fit['kinematics'])}: {FIT_KEYS['kinematics']}",
                           "fit.kinematics")
    for key in ("thickness_bounds", "modulus_bounds"):
        if key in fit:
            bounds = fit[key]
            if not (isinstance(bounds, list) and len(bounds) == 2
                    and 0 < finite_numbers(source, f"fit.{key}", bounds, FIT_KEYS[key])[0] < bounds[1]):
                raise ProblemError(source, f"key 'fit.{key}' = {toml_value(bounds)}: {FIT_KEYS[key]}, 0 < low < high",
                                   f"fit.{key}")
    smoothness = fit.get("smoothness", 1.0)
    if not (isinstance(smoothness, (int, float)) and not isinstance(smoothness, bool)
            and 0 <= smoothness < math.inf):
        raise ProblemError(source, f"key 'fit.smoothness' = {toml_value(fit['smoothness'])}: {FIT_KEYS['smoothness']}",
                           "fit.smoothness")
    return KeelProblem(source, raw.get("name", path.stem), keel, materials, fit, raw, Path(catalogue).resolve())


def _check_connected(source, keel: Keel) -> None:
    reached, frontier = {keel.clamped[0]}, [keel.clamped[0]]
    while frontier:
        node = frontier.pop()
        for a, b in keel.elements:
            for x, y in ((a, b), (b, a)):
                if x == node and y not in reached:
                    reached.add(int(y))
                    frontier.append(int(y))
    if len(reached) < len(keel.nodes):
        loose = sorted({keel.parts[keel.element_part[e]].name for e, (a, b) in enumerate(keel.elements)
                        if a not in reached})
        raise ProblemError(source, f"parts {', '.join(loose)} are not joined to the clamped part (parts join "
                           "where their centrelines share a control point)", "parts")


def snap_to_catalogue(keel: Keel, moduli, materials: dict, groups) -> dict[str, str]:
    """For each fitted group, the catalogue material of its initial material's family
    nearest in log modulus to the fitted modulus."""
    chosen = {}
    for group in groups:
        part = next(p for p, part in enumerate(keel.parts) if part.group == group)
        family = materials[keel.parts[part].material].family
        names = [n for n, m in materials.items() if m.family == family] or list(materials)
        log_e = np.log([materials[n].youngs_modulus for n in names])
        chosen[group] = names[int(np.argmin(np.abs(log_e - np.log(moduli[part]))))]
    return chosen
