"""Persons of our own from a published segment table, as problem files (test helper).

Winter, Biomechanics and Motor Control of Human Movement, 4th ed. (2009), Table 4.1
and Fig 4.1: segment masses as fractions of the body mass (thigh 0.100, leg 0.0465,
foot 0.0145), centres of mass as fractions of the segment length from the proximal
joint (thigh 0.433, leg 0.433), joint heights as fractions of the body height
(greater trochanter 0.530, knee 0.285, ankle 0.039).  The foot's centre of mass is
put at half the ankle height.  The feet are the physiological roll-over shape of
thesis Section 4.3 (a parabola of gain 1.5 m, 3 cm of arc behind and 14 cm ahead of
the ankle), the prosthetic foot identical to it.
"""

from gaitopt.model.problem import Problem, loads

THIGH, SHANK, FOOT = 0.100, 0.0465, 0.0145          # segment mass / body mass
THIGH_COM, SHANK_COM = 0.433, 0.433                  # from the proximal joint / segment length
HIP, KNEE, ANKLE = 0.530, 0.285, 0.039               # joint height / body height

FOOT_TABLE = """kind = "parabola"
gain = 1.5
vertex_offset = 0.0
hindfoot_arc = 0.03
forefoot_arc = 0.14
"""


def winter_person(mass: float, height: float, slope_deg: float, prosthesis_mass: float | None = None) -> str:
    """The problem file of a person of `mass` (kg) and `height` (m) on `slope_deg`; with
    `prosthesis_mass` (kg), a transtibial amputee."""
    hip, knee, ankle = HIP * height, KNEE * height, ANKLE * height
    person = f"""name = "Winter person, {mass:g} kg, {height:g} m"
slope_deg = {slope_deg}
{'first_stance = "physiological"' if prosthesis_mass else ''}

[person]
mass = {mass}
leg_length = {hip:.6f}
thigh_mass = {THIGH * mass:.6f}
thigh_com_height = {hip - THIGH_COM * (hip - knee):.6f}
calf_mass = {SHANK * mass:.6f}
calf_com_height = {knee - SHANK_COM * (knee - ankle):.6f}
foot_mass = {FOOT * mass:.6f}
foot_com_height = {ankle / 2:.6f}
"""
    if prosthesis_mass is None:
        return person + "\n[leg.foot]\n" + FOOT_TABLE
    return (person + "\n[legs.physiological.foot]\n" + FOOT_TABLE
            + f"\n[legs.prosthetic]\nprosthesis_mass = {prosthesis_mass}\n\n[legs.prosthetic.foot]\n" + FOOT_TABLE)


def winter_problem(mass: float, height: float, slope_deg: float, prosthesis_mass: float | None = None) -> Problem:
    return loads(winter_person(mass, height, slope_deg, prosthesis_mass),
                 source=f"winter_{mass:g}kg_{height:g}m.toml")


def person_text(lines: str, prosthesis: str = "") -> str:
    """A problem file of a [person] given by `lines` on a 2 deg slope with the feet above:
    identical legs, or (with `prosthesis`, the prosthetic leg table's lines) an amputee."""
    text = f"slope_deg = 2.0\n[person]\n{lines}\n"
    if not prosthesis:
        return text + "[leg.foot]\n" + FOOT_TABLE
    return (text + "[legs.physiological.foot]\n" + FOOT_TABLE + f"[legs.prosthetic]\n{prosthesis}\n"
            "[legs.prosthetic.foot]\n" + FOOT_TABLE)


def arc_amputee(model: str = "rolling") -> Problem:
    """A tall, heavy transtibial amputee from height and mass on an arc prosthetic foot
    (radius 40 cm, arcs 2 and 12 cm) on 2.5 deg: with the A4 limit the walk from the
    default start falls in its third step, and its period-2 gait is unstable."""
    return loads(f"""name = "tall amputee, arc prosthetic foot"
slope_deg = 2.5
first_stance = "physiological"
model = "{model}"
[person]
height = 1.93
mass = 102.0
[legs.physiological.foot]
kind = "parabola"
gain = 1.5
vertex_offset = 0.0
hindfoot_arc = 0.03
forefoot_arc = 0.15
[legs.prosthetic]
prosthesis_mass = 1.9
[legs.prosthetic.foot]
kind = "arc"
radius = 0.4
hindfoot_arc = 0.02
forefoot_arc = 0.12
""", source="arc_amputee.toml")


TRIAL_AMPUTEE = ('name = "amputee from height"\nslope_deg = 2.0\nfirst_stance = "physiological"\n'
                 "[person]\nheight = {height}\nmass = 82.0\n[legs.physiological.foot]\n" + FOOT_TABLE
                 + "[legs.prosthetic]\nprosthesis_mass = 1.6\nprosthesis_com_height = 0.22\n[legs.prosthetic.foot]\n"
                 + FOOT_TABLE.replace("forefoot_arc = 0.14", "forefoot_arc = 0.16"))
"""A new user's amputee from height and mass (the [person] table's segment data), its
physiological foot the thesis' and its prosthetic forefoot 2 cm longer."""


def trial_amputee(height: float = 1.78) -> Problem:
    """`TRIAL_AMPUTEE` of `height` (m)."""
    return loads(TRIAL_AMPUTEE.format(height=height), source="<trial amputee>")
