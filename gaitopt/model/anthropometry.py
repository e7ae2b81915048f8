"""A person instead of lumped legs: segment data to the two-link walker (thesis Section 4.3;
docs/theory/anthropometry.md).

A problem's `[person]` table gives the body mass, the leg length and each
segment's mass and centre-of-mass height above the floor (thigh, calf, foot;
Armstrong 1988 as in thesis Table 4.1), or height and mass from which
`segment_tables` derives them.  gaitopt lumps them as the thesis does:

* the physiological leg is thigh + calf + foot, its mass m at the height of
  their common centre of mass, a = sum(m_i h_i) / m above the floor (the
  "physiological lower leg length" of Table 4.1), b = L - a;
* the hip (upper body) mass is m_H = M - 2 m, M the body mass;
* a prosthetic leg (a leg table with `prosthesis_mass`) is the thigh plus the
  prosthetic lower leg: mass thigh + m_p, centre of mass at
  (m_thigh h_thigh + m_p h_p) / (m_thigh + m_p).  Unless given,
  h_p = `PROSTHESIS_COM_FRACTION` x the calf's centre-of-mass height: the rule
  the printed prosthetic lower leg lengths of Table 4.1 imply (all three to the
  printed digits);
* both legs have the person's leg length;
* with radii of gyration (all three segments, as the published tables give them)
  each leg has a moment of inertia about its centre of mass, by the parallel-axis
  theorem (`lump`); without them the legs are the thesis' point masses.

Ratios as the thesis names them: mu = m_H / m, beta = b / a, nu = m_prosthetic /
m, gamma = b_prosthetic / b.

With `interpolate = "table_4_1"` instead of segment data, the person is
interpolated linearly in total mass between the two tabulated persons of Table
4.1 that bracket it, in the derived quantities mu, beta, L (and nu, gamma for
a prosthetic leg), which is how the thesis obtains Table 5.3's 72 kg subject.
"""

from __future__ import annotations

from dataclasses import dataclass

COM_LIMIT = 0.99
"""A leg's centre of mass may lie at most this fraction of its length from the ankle:
beyond it the swing leg's inertia about the hip, m (L - a)^2, is below 1e-4 m L^2 and its
swing is too fast for the model's time scales (a simulation that would not finish).  The
same rule for lumped legs (`problem`) and for persons' segments."""

PROSTHESIS_COM_FRACTION = 0.7385
"""Prosthetic lower leg's centre-of-mass height over the calf's.  Table 4.1 prints
the prosthetic lower and upper leg lengths and gamma of three persons; every
printed digit is reproduced by a fraction between 0.7383 and 0.7386 (0.738 itself
misses the small person's gamma by one in the last digit), so 0.7385."""


@dataclass(frozen=True)
class Segments:
    """A person's segment data (SI: kg, m; heights above the floor with the leg straight).
    The radii of gyration are about each segment's own centre of mass; None for the
    thesis' point-mass segments."""

    mass: float
    leg_length: float
    thigh_mass: float
    thigh_com_height: float
    calf_mass: float
    calf_com_height: float
    foot_mass: float
    foot_com_height: float
    thigh_radius_of_gyration: float | None = None
    calf_radius_of_gyration: float | None = None
    foot_radius_of_gyration: float | None = None

    def parts(self, names=("thigh", "calf", "foot")) -> list[tuple]:
        """(mass, height, inertia about its own centre of mass) of the named segments."""
        out = []
        for name in names:
            mass, radius = getattr(self, f"{name}_mass"), getattr(self, f"{name}_radius_of_gyration")
            out.append((mass, getattr(self, f"{name}_com_height"), 0.0 if radius is None else mass * radius**2))
        return out

    @property
    def has_inertia(self) -> bool:
        return self.thigh_radius_of_gyration is not None

    @property
    def leg_mass(self) -> float:
        return self.thigh_mass + self.calf_mass + self.foot_mass

    @property
    def leg_com_height(self) -> float:
        return lump(self.parts())[1]


def lump(parts, spin: bool = True) -> tuple:
    """(mass, centre-of-mass height, moment of inertia about it) of rigidly joined parts
    (mass, height, own inertia) on one axis: the parallel-axis theorem.  `spin` False
    lumps point masses (the thesis' legs: inertia 0).  Plain arithmetic, so that the
    symmetry solve can pass CasADi symbols."""
    mass = sum(m for m, _, _ in parts)
    height = sum(m * h for m, h, _ in parts) / mass
    inertia = sum(i + m * (h - height) ** 2 for m, h, i in parts) if spin else 0.0
    return mass, height, inertia


# Thesis Table 4.1 (Armstrong 1988): total mass, foot (= leg) length, segment COM heights and masses.
TABLE_4_1 = {
    "small": Segments(63.3, 0.884, 7.7, 0.702, 3.1, 0.307, 0.8, 0.026),
    "mid": Segments(81.5, 0.946, 9.8, 0.750, 3.8, 0.330, 1.0, 0.028),
    "large": Segments(97.7, 1.008, 11.8, 0.798, 4.5, 0.353, 1.1, 0.030),
}
TABLE_4_1_PROSTHESIS_MASS = 1.4


@dataclass(frozen=True)
class LumpedLeg:
    """One leg of the lumped walker (SI)."""

    mass: float
    com_from_ankle: float
    length: float
    inertia: float = 0.0

    def keys(self) -> dict:
        """The leg's problem-file keys."""
        return dict(mass=self.mass, com_from_ankle=self.com_from_ankle, length=self.length, inertia=self.inertia)


@dataclass(frozen=True)
class Prosthesis:
    """The prosthetic lower leg as lumped: given or defaulted (SI)."""

    mass: float
    com_height: float
    radius_of_gyration: float   # 0 for a point-mass person

    def keys(self) -> dict:
        """By the problem keys' names (prosthesis_mass, ...)."""
        return {"prosthesis_mass": self.mass, "prosthesis_com_height": self.com_height,
                "prosthesis_radius_of_gyration": self.radius_of_gyration}


@dataclass(frozen=True)
class Walker:
    """The lumped walker of a person: hip mass and each kind of leg, and every number
    derived on the way with its source (`segment_tables.Derived`)."""

    hip_mass: float
    physiological: LumpedLeg
    prosthetic: LumpedLeg | None
    derived: tuple = ()
    segments: Segments | None = None
    """The segment data lumped (None for thesis Table 4.1 interpolated)."""
    prosthesis: Prosthesis | None = None
    """The prosthetic lower leg's values, defaults filled in (None without one, or interpolated)."""

    @property
    def mass_ratio(self) -> float:
        return self.hip_mass / self.physiological.mass

    @property
    def length_ratio(self) -> float:
        leg = self.physiological
        return (leg.length - leg.com_from_ankle) / leg.com_from_ankle

    @property
    def leg_mass_ratio(self) -> float:
        return self.prosthetic.mass / self.physiological.mass if self.prosthetic else 1.0

    @property
    def leg_length_ratio(self) -> float:
        if not self.prosthetic:
            return 1.0
        p, leg = self.prosthetic, self.physiological
        return (p.length - p.com_from_ankle) / (leg.length - leg.com_from_ankle)


HUMAN_RANGES = {
    "mass": (20.0, 250.0, "kg"),
    "leg_length": (0.5, 1.3, "m"),
    "leg_mass_fraction": (0.10, 0.25, ""),
    "mass_for_leg_length": (39.0, 250.0, "kg/m^2"),
}
"""Ranges outside which a person is implausible (a warning, not an error): total mass
from a young child to severe obesity; leg length (floor to hip) from a child to the
tallest adults; one leg's share of the body mass (Winter 2009, Table 4.1: 0.161; de
Leva 1996: 0.199 male, 0.209 female); the mass over the leg length squared, a body mass
index of 11-70 with the hip at 0.530 of the height (Winter 2009, Fig 4.1): 1 m and 240
kg, or 2.3 m and 25 kg, pass the first two each."""


def plausibility(person: Segments, prosthesis_mass: float | None = None,
                 prosthesis_com_height: float | None = None) -> list[str]:
    """What about a person lies outside human ranges (`HUMAN_RANGES`), in words; empty
    for a plausible person.  Such a person still makes a walker."""
    found = []
    values = {"mass": person.mass, "leg_length": person.leg_length,
              "leg_mass_fraction": person.leg_mass / person.mass,
              "mass_for_leg_length": person.mass / person.leg_length**2}
    words = {"mass": "body mass", "leg_length": "leg length",
             "leg_mass_fraction": "one leg's share of the body mass",
             "mass_for_leg_length": f"a body mass of {person.mass:.3g} kg for a leg {person.leg_length:.3g} m long: "
                                    "mass over leg length squared"}
    for name, value in values.items():
        low, high, unit = HUMAN_RANGES[name]
        if not low <= value <= high:
            unit = f" {unit}" if unit else ""
            found.append(f"{words[name]} {value:.3g}{unit} (human: {low:g}-{high:g}{unit})"
                         + ("; lengths are in metres, not centimetres" if name == "leg_length" and value > 30 * high
                            else ""))
    if not person.thigh_com_height > person.calf_com_height > person.foot_com_height:
        found.append("the segments' centres of mass are not in the order thigh above calf above foot")
    intact = person.calf_mass + person.foot_mass
    if prosthesis_mass is not None and prosthesis_mass > intact:
        found.append(f"a prosthesis of {prosthesis_mass:g} kg, heavier than the intact shank and foot it "
                     f"replaces ({intact:.3g} kg)")
    if prosthesis_com_height is not None and not prosthesis_com_height < person.thigh_com_height:
        # The prosthetic lower leg ends at the knee, which lies below the thigh's centre of mass.
        found.append(f"a prosthesis whose centre of mass ({prosthesis_com_height:g} m) is not below the thigh's "
                     f"({person.thigh_com_height:.3g} m): a lower leg's lies below the knee")
    return found


class AnthropometryError(ValueError):
    """Segment data that cannot make a walker; `key` names the offending key."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


def lower_leg_radius_of_gyration(person: Segments) -> float | None:
    """The radius of gyration of the intact calf and foot about their common centre of
    mass: the default of a prosthetic lower leg's (None for point-mass segments)."""
    if not person.has_inertia:
        return None
    mass, _, inertia = lump(person.parts(("calf", "foot")))
    return (inertia / mass) ** 0.5


def prosthetic_leg(person: Segments, prosthesis_mass, prosthesis_com_height, prosthesis_radius_of_gyration=None):
    """(mass, centre-of-mass height, inertia) of the thigh with a prosthetic lower leg.
    Plain arithmetic on the prosthesis' values (CasADi symbols allowed)."""
    radius = prosthesis_radius_of_gyration
    own = 0.0 if radius is None else prosthesis_mass * radius**2
    return lump(person.parts(("thigh",)) + [(prosthesis_mass, prosthesis_com_height, own)], person.has_inertia)


def from_segments(person: Segments, prosthesis_mass: float | None = None,
                  prosthesis_com_height: float | None = None,
                  prosthesis_radius_of_gyration: float | None = None, derived: tuple = (),
                  prosthesis_leg: str = "") -> Walker:
    """The thesis' lumping (module docstring), with each leg's moment of inertia about its
    centre of mass by the parallel-axis theorem when the segments have radii of gyration.
    `prosthesis_leg` ("legs.prosthetic.") is the prosthesis keys' prefix in messages."""
    com_key, radius_key = f"{prosthesis_leg}prosthesis_com_height", f"{prosthesis_leg}prosthesis_radius_of_gyration"
    for name in ("thigh", "calf", "foot"):
        height = getattr(person, f"{name}_com_height")
        if height >= person.leg_length:
            raise AnthropometryError(f"person.{name}_com_height",
                                     f"person.{name}_com_height = {height!r} m lies at or above the hip "
                                     f"(leg length {person.leg_length:g} m); allowed: below it")
    if 2 * person.leg_mass >= person.mass:
        raise AnthropometryError("person.mass",
                                 f"the two legs' segments weigh {2 * person.leg_mass:g} kg, not less than "
                                 f"person.mass = {person.mass!r} kg: the hip (upper body) mass "
                                 "would be zero or negative")
    hip = person.mass - 2 * person.leg_mass
    mass, com, inertia = lump(person.parts(), person.has_inertia)
    physiological = LumpedLeg(mass, com, person.leg_length, inertia)
    prosthetic = prosthesis = None
    if prosthesis_mass is not None:
        height = (PROSTHESIS_COM_FRACTION * person.calf_com_height if prosthesis_com_height is None
                  else prosthesis_com_height)
        if height >= person.leg_length:
            raise AnthropometryError(com_key, f"{com_key} = {height!r} m lies "
                                     f"at or above the hip (leg length {person.leg_length:g} m); allowed: below it")
        if prosthesis_radius_of_gyration is not None and not person.has_inertia:
            raise AnthropometryError(radius_key, f"{radius_key} needs the "
                                     "person's radii of gyration (the legs are point masses without them)")
        radius = (lower_leg_radius_of_gyration(person) if prosthesis_radius_of_gyration is None
                  else prosthesis_radius_of_gyration)
        mass, com, inertia = prosthetic_leg(person, prosthesis_mass, height, radius)
        prosthetic = LumpedLeg(mass, com, person.leg_length, inertia)
        prosthesis = Prosthesis(prosthesis_mass, height, 0.0 if radius is None else radius)
    for name, leg, key in (("physiological", physiological, "person.thigh_com_height"),
                           ("prosthetic", prosthetic, com_key)):
        if leg is not None and leg.com_from_ankle > COM_LIMIT * person.leg_length:
            raise AnthropometryError(key, f"the {name} leg's centre of mass, {leg.com_from_ankle:.4g} m, lies "
                                     f"within 1 % of the leg length ({person.leg_length:g} m) from the hip: the "
                                     f"swing leg would have almost no inertia about the hip (at most {COM_LIMIT:g} "
                                     "of the length)")
    return Walker(hip, physiological, prosthetic, derived, person, prosthesis)


def interpolated(mass: float, prosthetic: bool) -> Walker:
    """Table 4.1 interpolated in mu, beta, L (and nu, gamma) at body mass `mass` (module docstring)."""
    persons = sorted(TABLE_4_1.values(), key=lambda p: p.mass)
    lowest, highest = persons[0].mass, persons[-1].mass
    if not lowest <= mass <= highest:
        raise AnthropometryError("person.mass", f"person.mass = {mass!r} kg lies outside "
                                 f"the tabulated persons of Table 4.1 ({lowest:g} to {highest:g} kg)")
    below = max((p for p in persons if p.mass <= mass), key=lambda p: p.mass)
    above = min((p for p in persons if p.mass >= mass), key=lambda p: p.mass)
    walkers = [from_segments(p, TABLE_4_1_PROSTHESIS_MASS) for p in (below, above)]
    weight = 0.0 if above is below else (mass - below.mass) / (above.mass - below.mass)

    def blend(values):
        return values[0] + weight * (values[1] - values[0])

    mu = blend([w.mass_ratio for w in walkers])
    beta = blend([w.length_ratio for w in walkers])
    length = blend([below.leg_length, above.leg_length])
    leg = mass / (mu + 2)
    a = length / (1 + beta)
    physiological = LumpedLeg(leg, a, length)
    lumped_prosthetic = None
    if prosthetic:
        nu = blend([w.leg_mass_ratio for w in walkers])
        gamma = blend([w.leg_length_ratio for w in walkers])
        b = gamma * (length - a)
        lumped_prosthetic = LumpedLeg(nu * leg, length - b, length)
    return Walker(mu * leg, physiological, lumped_prosthetic)
