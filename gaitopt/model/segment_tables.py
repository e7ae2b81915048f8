"""Published segment tables: a person's leg segments from body height and mass
(docs/theory/anthropometry.md).

A `[person]` table with `height` and `mass` takes each leg segment's mass, length,
centre of mass and radius of gyration as fractions from one of two tables:

* Winter, Biomechanics and Motor Control of Human Movement, 4th ed. (2009), Table
  4.1 (masses, centres of mass, radii of gyration about the centre of mass) with
  the segment lengths of its Fig 4.1 (hip, knee and ankle heights 0.530, 0.285,
  0.039 of the height; foot length 0.152);
* de Leva, Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters, J.
  Biomech. 29(9) 1223-1230 (1996), Table 4, male or female: lengths of the
  sample's mean segments over its mean stature (1741 mm male, 1735 mm female);
  radii of gyration for rotation in the plane of walking, i.e. about the
  mediolateral axis (the table's "transverse" column).

The walker is the leg standing straight, so every centre of mass lies on the leg
axis at a height above the floor.  Two numbers neither table gives are
assumptions, stated where they are used: the ankle height of de Leva's person
(Winter's 0.039 of the height) and the foot's centre-of-mass height (half the
ankle height: the foot's mass lies between the ankle and the sole).  Every derived
number carries its source (`Derived`), which `gaitopt describe --json` lists.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

LEG_SEGMENTS = ("thigh", "calf", "foot")
"""The segments of one leg, hip downwards (gaitopt's name `calf` is the tables' shank or leg)."""


class Sex(enum.Enum):
    """The table's sample (problem key `person.sex`, for tables that distinguish it)."""

    FEMALE = "female"
    MALE = "male"


@dataclass(frozen=True)
class SegmentRow:
    """One segment of a table, every value a fraction: mass of the body mass, length of the
    body height, centre of mass and radius of gyration (about the centre of mass) of the
    segment's length; the centre of mass measured from the proximal end (the foot's: from
    its own reference, see `SegmentTable`)."""

    row: str               # the row's name in the publication
    endpoints: str         # the segment's definition
    mass: float
    length: float
    com_from_proximal: float
    radius_of_gyration: float


@dataclass(frozen=True)
class SegmentTable:
    """A published table of the leg's segments, with its citation."""

    name: str
    citation: str
    rows: dict[str, SegmentRow]        # thigh, calf, foot
    ankle_height: float                # of the body height
    ankle_source: str

    @property
    def hip_height(self) -> float:
        """Hip height over body height: ankle, shank and thigh stacked straight."""
        return self.ankle_height + self.rows["calf"].length + self.rows["thigh"].length


WINTER_2009 = SegmentTable(
    name="winter2009",
    citation="Winter (2009), Biomechanics and Motor Control of Human Movement, 4th ed., Table 4.1 and Fig 4.1",
    rows={
        "thigh": SegmentRow("Thigh", "greater trochanter to femoral condyles", 0.100, 0.245, 0.433, 0.323),
        "calf": SegmentRow("Leg", "femoral condyles to medial malleolus", 0.0465, 0.246, 0.433, 0.302),
        # Fig 4.1 gives the foot's heel-to-toe length, not the ankle-to-metatarsal length of the
        # Table 4.1 row, so the radius of gyration is taken of the heel-to-toe length.
        "foot": SegmentRow("Foot", "lateral malleolus to head metatarsal II (length: heel to toe, Fig 4.1)",
                           0.0145, 0.152, 0.50, 0.475),
    },
    ankle_height=0.039,
    ankle_source="Winter (2009) Fig 4.1: ankle height 0.039 H",
)

_DE_LEVA_CITATION = ("de Leva (1996), Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters, "
                     "J. Biomech. 29(9), Table 4")
_ANKLE_ASSUMED = "not in de Leva (1996): Winter (2009) Fig 4.1's ankle height 0.039 H"


def _de_leva(sex: str, stature: float, thigh, shank, foot) -> SegmentTable:
    """A de Leva table from (mean length in m, mass, COM, transverse radius) per segment."""
    def row(name, endpoints, values):
        length, mass, com, radius = values
        return SegmentRow(f"{name} ({sex})", endpoints, mass, length / stature, com, radius)

    return SegmentTable(
        name=f"deleva1996 {sex}",
        citation=_DE_LEVA_CITATION,
        rows={"thigh": row("Thigh", "hip joint centre to knee joint centre", thigh),
              "calf": row("Shank", "knee joint centre to lateral malleolus", shank),
              "foot": row("Foot", "heel to toe tip", foot)},
        ankle_height=0.039,
        ankle_source=_ANKLE_ASSUMED,
    )


DE_LEVA_1996 = {
    Sex.MALE: _de_leva("male", 1.741, thigh=(0.4222, 0.1416, 0.4095, 0.329), shank=(0.4340, 0.0433, 0.4459, 0.249),
                       foot=(0.2581, 0.0137, 0.4415, 0.245)),
    Sex.FEMALE: _de_leva("female", 1.735, thigh=(0.3685, 0.1478, 0.3612, 0.364),
                         shank=(0.4323, 0.0481, 0.4416, 0.267), foot=(0.2283, 0.0129, 0.4014, 0.279)),
}

TABLES = ("winter2009", "deleva1996")


def segment_table(name: str, sex: Sex | None) -> SegmentTable:
    """The table `name` (`TABLES`); de Leva's needs the sex, Winter's has one sample."""
    if name == "winter2009":
        if sex is not None:
            raise ValueError("person.sex: Winter (2009) Table 4.1 has one sample for both sexes; "
                             "remove person.sex or use table = \"deleva1996\"")
        return WINTER_2009
    if sex is None:
        raise ValueError("missing key 'person.sex': table = \"deleva1996\" is per sex; "
                         "give sex = \"female\" or \"male\"")
    return DE_LEVA_1996[sex]


@dataclass(frozen=True)
class Derived:
    """One derived number: its key, value (SI), unit and where it comes from."""

    key: str
    value: float
    unit: str
    source: str


def segments_from_height(height: float, mass: float, table: SegmentTable) -> dict[str, Derived]:
    """The person's segment data (keys of `[person]`'s segment route) from height and mass.

    Heights above the floor with the leg straight: the thigh hangs from the hip, the
    calf from the knee; each centre of mass at its fraction of the segment's length
    from the proximal end; the foot's at half the ankle height.
    """
    out: dict[str, Derived] = {}

    def put(key, value, unit, source):
        out[key] = Derived(f"person.{key}", value, unit, source)

    hip = table.hip_height * height
    put("leg_length", hip, "m", f"hip height = ankle + shank + thigh lengths = {table.hip_height:.4f} H "
        f"({table.citation}; ankle: {table.ankle_source})")
    top = hip
    for segment in LEG_SEGMENTS:
        row = table.rows[segment]
        length = row.length * height
        cite = f"{table.citation}, row {row.row}"
        put(f"{segment}_mass", row.mass * mass, "kg", f"{row.mass:g} of the body mass ({cite})")
        if segment == "foot":
            put("foot_com_height", table.ankle_height * height / 2, "m",
                f"half the ankle height (assumed: the foot's mass lies between ankle and sole; {table.ankle_source})")
        else:
            put(f"{segment}_com_height", top - row.com_from_proximal * length, "m",
                f"{row.com_from_proximal:g} of the {row.endpoints} length {row.length:.4f} H below its "
                f"proximal end ({cite})")
            top -= length
        put(f"{segment}_radius_of_gyration", row.radius_of_gyration * length, "m",
            f"{row.radius_of_gyration:g} of the segment length {row.length:.4f} H, about the centre of mass ({cite})")
    return out
