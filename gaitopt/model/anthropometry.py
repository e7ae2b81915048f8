"""A person instead of lumped legs: segment data to the two-link walker (thesis Section 4.3).

A problem's `[person]` table gives the total mass, the leg length and each
segment's mass and centre-of-mass height above the floor (thigh, calf, foot;
Armstrong 1988 as in thesis Table 4.1).  gaitopt lumps them as the thesis does:

* the physiological leg is thigh + calf + foot, its mass m at the height of
  their common centre of mass, a = sum(m_i h_i) / m above the floor (the
  "physiological lower leg length" of Table 4.1), b = L - a;
* the hip (upper body) mass is m_H = total - 2 m;
* a prosthetic leg (a leg table with `prosthesis_mass`) is the thigh plus the
  prosthetic lower leg: mass thigh + m_p, centre of mass at
  (m_thigh h_thigh + m_p h_p) / (m_thigh + m_p).  Unless given,
  h_p = `PROSTHESIS_COM_FRACTION` x the calf's centre-of-mass height: the rule
  the printed prosthetic lower leg lengths of Table 4.1 imply (all three to the
  printed digits);
* both legs have the person's leg length.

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
    """A person's segment data (SI: kg, m; heights above the floor)."""

    total_mass: float
    leg_length: float
    thigh_mass: float
    thigh_com_height: float
    calf_mass: float
    calf_com_height: float
    foot_mass: float
    foot_com_height: float

    @property
    def leg_mass(self) -> float:
        return self.thigh_mass + self.calf_mass + self.foot_mass

    @property
    def leg_com_height(self) -> float:
        return (self.thigh_mass * self.thigh_com_height + self.calf_mass * self.calf_com_height
                + self.foot_mass * self.foot_com_height) / self.leg_mass


# Thesis Table 4.1 (Armstrong 1988): total mass, foot (= leg) length, segment COM heights and masses.
TABLE_4_1 = {
    "small": Segments(63.3, 0.884, 7.7, 0.702, 3.1, 0.307, 0.8, 0.026),
    "mid": Segments(81.5, 0.946, 9.8, 0.750, 3.8, 0.330, 1.0, 0.028),
    "large": Segments(97.7, 1.008, 11.8, 0.798, 4.5, 0.353, 1.1, 0.030),
}
TABLE_4_1_PROSTHESIS_MASS = 1.4


@dataclass(frozen=True)
class Walker:
    """The lumped walker of a person: hip mass and per-leg (mass, com_from_ankle, length)."""

    hip_mass: float
    physiological: tuple[float, float, float]
    prosthetic: tuple[float, float, float] | None

    @property
    def mass_ratio(self) -> float:
        return self.hip_mass / self.physiological[0]

    @property
    def length_ratio(self) -> float:
        mass, a, length = self.physiological
        return (length - a) / a

    @property
    def leg_mass_ratio(self) -> float:
        return self.prosthetic[0] / self.physiological[0] if self.prosthetic else 1.0

    @property
    def leg_length_ratio(self) -> float:
        if not self.prosthetic:
            return 1.0
        return (self.prosthetic[2] - self.prosthetic[1]) / (self.physiological[2] - self.physiological[1])


HUMAN_RANGES = {
    "total_mass": (20.0, 250.0, "kg"),
    "leg_length": (0.5, 1.3, "m"),
    "leg_mass_fraction": (0.10, 0.25, ""),
}
"""Ranges outside which a person is implausible (a warning, not an error): total mass
from a young child to severe obesity; leg length (floor to hip) from a child to the
tallest adults; one leg's share of the body mass (Winter 2009, Table 4.1: 0.161; de
Leva 1996: 0.199 male, 0.209 female)."""


def plausibility(person: Segments, prosthesis_mass: float | None = None) -> list[str]:
    """What about a person lies outside human ranges (`HUMAN_RANGES`), in words; empty
    for a plausible person.  Such a person still makes a walker."""
    found = []
    values = {"total_mass": person.total_mass, "leg_length": person.leg_length,
              "leg_mass_fraction": person.leg_mass / person.total_mass}
    words = {"total_mass": "total mass", "leg_length": "leg length",
             "leg_mass_fraction": "one leg's share of the body mass"}
    for name, value in values.items():
        low, high, unit = HUMAN_RANGES[name]
        if not low <= value <= high:
            unit = f" {unit}" if unit else ""
            found.append(f"{words[name]} {value:.3g}{unit} (human: {low:g}-{high:g}{unit})")
    if not person.thigh_com_height > person.calf_com_height > person.foot_com_height:
        found.append("the segments' centres of mass are not in the order thigh above calf above foot")
    intact = person.calf_mass + person.foot_mass
    if prosthesis_mass is not None and prosthesis_mass > intact:
        found.append(f"a prosthesis of {prosthesis_mass:g} kg, heavier than the intact shank and foot it "
                     f"replaces ({intact:.3g} kg)")
    return found


class AnthropometryError(ValueError):
    """Segment data that cannot make a walker; `key` names the offending key."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


def from_segments(person: Segments, prosthesis_mass: float | None = None,
                  prosthesis_com_height: float | None = None) -> Walker:
    """The thesis' lumping (module docstring)."""
    for name in ("thigh", "calf", "foot"):
        height = getattr(person, f"{name}_com_height")
        if height >= person.leg_length:
            raise AnthropometryError(f"person.{name}_com_height",
                                     f"person.{name}_com_height = {height!r} m lies at or above the hip "
                                     f"(leg length {person.leg_length:g} m); allowed: below it")
    if 2 * person.leg_mass >= person.total_mass:
        raise AnthropometryError("person.total_mass",
                                 f"the two legs' segments weigh {2 * person.leg_mass:g} kg, not less than "
                                 f"person.total_mass = {person.total_mass!r} kg: the hip (upper body) mass "
                                 "would be zero or negative")
    hip = person.total_mass - 2 * person.leg_mass
    physiological = (person.leg_mass, person.leg_com_height, person.leg_length)
    prosthetic = None
    if prosthesis_mass is not None:
        height = (PROSTHESIS_COM_FRACTION * person.calf_com_height if prosthesis_com_height is None
                  else prosthesis_com_height)
        if height >= person.leg_length:
            raise AnthropometryError("prosthesis_com_height", f"prosthesis_com_height = {height!r} m lies "
                                     f"at or above the hip (leg length {person.leg_length:g} m); allowed: below it")
        mass = person.thigh_mass + prosthesis_mass
        com = (person.thigh_mass * person.thigh_com_height + prosthesis_mass * height) / mass
        prosthetic = (mass, com, person.leg_length)
    for name, leg, key in (("physiological", physiological, "person.thigh_com_height"),
                           ("prosthetic", prosthetic, "prosthesis_com_height")):
        if leg is not None and leg[1] > COM_LIMIT * person.leg_length:
            raise AnthropometryError(key, f"the {name} leg's centre of mass, {leg[1]:.4g} m, lies within 1 % of "
                                     f"the leg length ({person.leg_length:g} m) from the hip: the swing leg would "
                                     f"have almost no inertia about the hip (at most {COM_LIMIT:g} of the length)")
    return Walker(hip, physiological, prosthetic)


def interpolated(total_mass: float, prosthetic: bool) -> Walker:
    """Table 4.1 interpolated in mu, beta, L (and nu, gamma) at `total_mass` (module docstring)."""
    persons = sorted(TABLE_4_1.values(), key=lambda p: p.total_mass)
    lowest, highest = persons[0].total_mass, persons[-1].total_mass
    if not lowest <= total_mass <= highest:
        raise AnthropometryError("person.total_mass", f"person.total_mass = {total_mass!r} kg lies outside "
                                 f"the tabulated persons of Table 4.1 ({lowest:g} to {highest:g} kg)")
    below = max((p for p in persons if p.total_mass <= total_mass), key=lambda p: p.total_mass)
    above = min((p for p in persons if p.total_mass >= total_mass), key=lambda p: p.total_mass)
    walkers = [from_segments(p, TABLE_4_1_PROSTHESIS_MASS) for p in (below, above)]
    weight = 0.0 if above is below else (total_mass - below.total_mass) / (above.total_mass - below.total_mass)

    def blend(values):
        return values[0] + weight * (values[1] - values[0])

    mu = blend([w.mass_ratio for w in walkers])
    beta = blend([w.length_ratio for w in walkers])
    length = blend([below.leg_length, above.leg_length])
    leg = total_mass / (mu + 2)
    a = length / (1 + beta)
    physiological = (leg, a, length)
    prosthetic_leg = None
    if prosthetic:
        nu = blend([w.leg_mass_ratio for w in walkers])
        gamma = blend([w.leg_length_ratio for w in walkers])
        b = gamma * (length - a)
        prosthetic_leg = (nu * leg, length - b, length)
    return Walker(mu * leg, physiological, prosthetic_leg)
