"""The one table of problem-file keys: each key's unit, default, range and
meaning, declared once (`Key`); validation, `--set` overrides and the key
reference (docs/reference/keys.md) all read these tables (docs/problem-files.md)."""

from __future__ import annotations

import enum
import json
import math
import numbers
import unicodedata
from dataclasses import dataclass
from typing import Any

from gaitopt.model.anthropometry import (
    COM_LIMIT,
)
from gaitopt.model.shapes import FootKind

# The key that sets each end's extent, for messages about a shape that is too long.
EXTENT_KEYS = {
    FootKind.ROLLOVER: {"heel": "hindfoot_length", "toe": "forefoot_length"},
    FootKind.PARABOLA: {"heel": "hindfoot_arc", "toe": "forefoot_arc"},
    FootKind.ARC: {"heel": "hindfoot_arc", "toe": "forefoot_arc"},
}


class ProblemError(ValueError):
    """A problem file, or an override of one, that cannot be accepted."""

    def __init__(self, source: str, message: str, key: str | None = None):
        self.source, self.key, self.reason = source, key, message
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{message}")


def toml_value(value: Any) -> str:
    """A value as a TOML file writes it, for messages: true, "abc", [1, 2], {a = 1}
    (Python's repr would say True and 'abc', which the file does not)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):   # JSON's escapes are TOML's: a newline stays \n, on one line
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + "}"
    return repr(value)


REQUIRED = object()


class ContactModel(enum.Enum):
    """How the stance foot meets the slope (problem key `model`)."""

    ROLLING = "rolling"    # exact rolling of the roll-over shapes without slip
    PIVOTS = "pivots"      # the thesis' e discrete pivot points on each shape
    A4_LIMIT = "a4_limit"  # the continuous limit e -> infinity of PIVOTS with pivot_impact "thesis"

    @property
    def continuous(self) -> bool:
        """Whether single support is an ODE on each foot segment (what the shooting
        system, continuation and the NLPs take); the pivot model is stepped pivot by pivot."""
        return self is not ContactModel.PIVOTS


class PivotImpact(enum.Enum):
    """The impact at a new pivot of the pivot model (problem key `pivot_impact`)."""

    RIGID = "rigid"    # impulse-momentum balance of the rigid walker
    THESIS = "thesis"  # assumption A4: the swing leg keeps its angular velocity


@dataclass(frozen=True)
class Key:
    """One problem-file key: its type, unit, default and allowed range."""

    name: str
    unit: str
    doc: str
    default: Any = REQUIRED
    type: type = float
    low: float | None = None
    low_open: bool = False
    high: float | None = None
    high_open: bool = False
    choices: tuple[str, ...] | None = None
    free_text: bool = True
    """A string key of any text (a name), whose digits a file must quote; False for one that
    names something of the file (first_stance: a leg)."""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED

    def allowed(self) -> str:
        """What is allowed, in words (for messages and the key reference)."""
        if self.choices:
            return "one of " + ", ".join(f'"{c}"' for c in self.choices)
        if self.type is str:
            return "a string"
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {self.low:g}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {self.high:g}")
        what = "a number" if self.type is float else "an integer"
        return what + (" " + " and ".join(parts) if parts else "")

    def admits(self, value: float) -> bool:
        """Whether a number lies in this key's range."""
        if self.low is not None and (value < self.low or (self.low_open and value == self.low)):
            return False
        return not (self.high is not None and (value > self.high or (self.high_open and value == self.high)))

    def check(self, source: str, path: str, value: Any) -> Any:
        """The value converted to this key's type, or a ProblemError."""
        def fail(hint=""):
            raise ProblemError(source, f"key '{path}' = {toml_value(value)}: must be {self.allowed()}"
                               + (f" ({self.unit})" if self.unit else "") + hint, path)

        if self.type is str:
            if not isinstance(value, str) and not self.choices and self.free_text and isinstance(value, (int, float)):
                # TOML (and --set, which reads TOML) takes 5 for a number: a name of digits is quoted.
                fail(f"; write it quoted, {path.rsplit('.', 1)[-1]} = \"{value}\" (on the command line: "
                     f"--set '{path}=\"{value}\"')")
            if not isinstance(value, str) and not self.free_text:
                fail("; the quoted name of one of the file's legs")
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                fail()
            if any(unicodedata.category(c) == "Cc" for c in value):   # a newline would split the one-line messages
                fail("; on one line, without control characters")
            return value
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            fail()
        if self.type is int and not isinstance(value, numbers.Integral):
            fail()
        number = self.type(value)
        if not math.isfinite(number):
            fail("; a finite one")
        if not self.admits(number):
            fail()
        return number


TOP_KEYS: tuple[Key, ...] = (
    Key("name", "", "Name shown in outputs.", default=None, type=str),
    Key("gravity", "m/s^2", "Gravitational acceleration.", default=9.81, low=0, low_open=True),
    Key("slope_deg", "deg", "Downhill slope of the walking surface.", low=0, high=45, high_open=True),
    Key("hip_mass", "kg", "Point mass at the hip (upper body); derived instead when the file has a "
        "[person] table.", default=None, low=0, low_open=True),
    Key("first_stance", "", "Name of the leg that is stance in the first step "
        "(default: the first leg in the file; 'left' for [leg]).", default=None, type=str, free_text=False),
    Key("friction_coefficient", "", "Coefficient of static friction between foot and slope; when "
        "given, continuation reports where the friction the gait needs exceeds it (default: not "
        "checked).", default=None, low=0, low_open=True),
    Key("model", "", "The contact model: \"rolling\", exact rolling of the roll-over shapes; "
        "\"pivots\", the thesis' discrete pivot points (Sections 3.2.2-3.3.5); \"a4_limit\", the "
        "continuous limit of the thesis' pivot model (assumption A4) as its pivots get dense, a "
        "different walker from exact rolling (docs/theory/pivots.md).", default="rolling", type=str,
        choices=tuple(model.value for model in ContactModel)),
    Key("pivots", "", "With model = \"pivots\": the number e of pivot points on each roll-over "
        "shape, equally spaced in arc length from heel S1 to toe S4.", default=3000, type=int,
        low=2, high=200000),
    Key("pivot_impact", "", "With model = \"pivots\": the impact at each new pivot; \"rigid\": "
        "the rigid-body impulse balance, \"thesis\": assumption A4, the swing leg keeps its "
        "angular velocity.", default="rigid", type=str, choices=("rigid", "thesis")),
)


LEG_KEYS: tuple[Key, ...] = (
    Key("mass", "kg", "Mass of the leg, a point mass at its centre of mass.", low=0, low_open=True),
    Key("length", "m", "Leg length, ankle to hip.", low=0, low_open=True),
    Key("com_from_ankle", "m", "Distance a from the ankle to the leg's centre of mass "
        f"(0 <= a <= {COM_LIMIT:g} length: a leg with its mass at the hip has no inertia to swing with, "
        "and one with its mass within 1 % of the hip swings too fast for the model's time scales).", low=0),
    Key("inertia", "kg m^2", "Moment of inertia of the leg (foot included) about its centre of mass, "
        "for rotation in the plane of walking; 0 is the thesis' point-mass leg.", default=0.0, low=0),
    Key("radius_of_gyration", "m", "Instead of inertia: the radius of gyration k about the leg's "
        "centre of mass (inertia = mass k^2).", default=None, low=0),
)


PERSON_KEYS: tuple[Key, ...] = (
    Key("mass", "kg", "The person's body mass (the whole intact person; the hip mass is it less both "
        "physiological legs).", low=0, low_open=True),
    Key("height", "m", "Body height: with it, every segment value comes from the published table "
        "person.table (docs/theory/anthropometry.md); no segment keys then.", default=None, low=0, low_open=True),
    Key("table", "", "With person.height: the segment table, Winter (2009) Table 4.1 or de Leva (1996) "
        "Table 4.", default="winter2009", type=str, choices=("winter2009", "deleva1996")),
    Key("sex", "", "With table = \"deleva1996\": the sample, \"female\" or \"male\" (Winter's table has "
        "one).", default=None, type=str, choices=("female", "male")),
    Key("interpolate", "", "Instead of segment data: interpolate the tabulated persons of thesis "
        "Table 4.1 at person.mass (in the derived ratios, as the thesis does for Table 5.3).",
        default=None, type=str, choices=("table_4_1",)),
    Key("leg_length", "m", "Leg length, floor (ankle) to hip.", default=None, low=0, low_open=True),
    Key("thigh_mass", "kg", "Thigh mass.", default=None, low=0, low_open=True),
    Key("thigh_com_height", "m", "Height of the thigh's centre of mass above the floor.", default=None, low=0),
    Key("calf_mass", "kg", "Calf (shank) mass.", default=None, low=0, low_open=True),
    Key("calf_com_height", "m", "Height of the calf's centre of mass above the floor.", default=None, low=0),
    Key("foot_mass", "kg", "Foot mass.", default=None, low=0, low_open=True),
    Key("foot_com_height", "m", "Height of the foot's centre of mass above the floor.", default=None, low=0),
    Key("thigh_radius_of_gyration", "m", "Radius of gyration of the thigh about its centre of mass "
        "(rotation in the plane of walking).  With all three radii each leg's moment of inertia follows by "
        "the parallel-axis theorem (all three 0: point-mass segments at their heights, whose spread still "
        "gives the leg inertia); without them the legs are the thesis' point masses.", default=None, low=0),
    Key("calf_radius_of_gyration", "m", "Radius of gyration of the calf about its centre of mass.",
        default=None, low=0),
    Key("foot_radius_of_gyration", "m", "Radius of gyration of the foot about its centre of mass.",
        default=None, low=0),
)


SEGMENT_KEYS = ("leg_length", "thigh_mass", "thigh_com_height", "calf_mass", "calf_com_height",
                "foot_mass", "foot_com_height")
RADIUS_KEYS = ("thigh_radius_of_gyration", "calf_radius_of_gyration", "foot_radius_of_gyration")

RENAMED = {"person.total_mass": "person.mass"}
"""Keys of earlier versions, refused with their new name."""


PROSTHESIS_KEYS: tuple[Key, ...] = (
    Key("prosthesis_mass", "kg", "With [person]: this leg is the thigh plus a prosthetic lower leg of "
        "this mass (with person.interpolate only Table 4.1's 1.4 kg, whose ratios are interpolated).",
        default=None, low=0, low_open=True),
    Key("prosthesis_com_height", "m", "Height of the prosthetic lower leg's centre of mass (default: "
        "0.7385 x the calf's, the rule behind thesis Table 4.1).", default=None, low=0),
    Key("prosthesis_radius_of_gyration", "m", "Radius of gyration of the prosthetic lower leg about its "
        "centre of mass (default: the intact calf and foot's about theirs; needs the person's radii).",
        default=None, low=0),
)


FOOT_KIND_KEY = Key("kind", "", "Roll-over shape family.", default="point", type=str,
                    choices=tuple(k.value for k in FootKind))


FOOT_KEYS: dict[FootKind, tuple[Key, ...]] = {
    FootKind.POINT: (),
    FootKind.ROLLOVER: (
        Key("hindfoot_gain", "m", "Gain r_h of the hindfoot parabola (vertex radius r_h/2).",
            low=0, low_open=True),
        Key("midfoot_gain", "m", "Gain r_m of the midfoot parabola; 0 exactly when "
            "midfoot_length = 0.", default=0.0, low=0),
        Key("forefoot_gain", "m", "Gain r_f of the forefoot parabola.", low=0, low_open=True),
        Key("hindfoot_length", "m", "Horizontal extent L_h of the hindfoot, S1 to S2.", low=0),
        Key("midfoot_length", "m", "Horizontal extent L_m of the midfoot, S2 to S3.",
            default=0.0, low=0),
        Key("forefoot_length", "m", "Horizontal extent L_f of the forefoot, S3 to S4.", low=0),
        Key("midfoot_vertex_offset", "m", "Horizontal position h of the midfoot parabola's "
            "vertex (eq 3.2); 0 when there is no midfoot.", default=0.0),
        Key("midfoot_centre", "m", "Horizontal position of the midfoot's centre relative to "
            "the ankle, so S2 = c - L_m/2 and S3 = c + L_m/2; |c| <= L_m/2 keeps the ankle "
            "on the midfoot as eq 3.2 requires.", default=0.0),
    ),
    FootKind.PARABOLA: (
        Key("gain", "m", "Gain r of the parabola (x - h)^2/r - h^2/r (eq 4.20).",
            low=0, low_open=True),
        Key("vertex_offset", "m", "Horizontal position h of the vertex relative to the "
            "ankle (eq 4.20).", default=0.0),
        Key("hindfoot_arc", "m", "Arc length Arc_h of the shape behind the ankle.", low=0),
        Key("forefoot_arc", "m", "Arc length Arc_f of the shape ahead of the ankle.", low=0),
    ),
    FootKind.ARC: (
        Key("radius", "m", "Radius R of the arc; its centre is on the leg axis at height R "
            "above the ankle.", low=0, low_open=True),
        Key("hindfoot_arc", "m", "Arc length behind the ankle (< pi R / 2).", low=0),
        Key("forefoot_arc", "m", "Arc length ahead of the ankle (< pi R / 2).", low=0),
    ),
}


def key_reference() -> list[tuple[str, Key]]:
    """Every key with its full dotted path pattern, in documentation order."""
    rows = [(k.name, k) for k in TOP_KEYS]
    rows += [(f"person.{k.name}", k) for k in PERSON_KEYS]
    rows += [(f"leg.{k.name}", k) for k in LEG_KEYS]
    rows += [(f"legs.<name>.{k.name}  (with [person])", k) for k in PROSTHESIS_KEYS]
    rows.append(("leg.foot.kind", FOOT_KIND_KEY))
    for kind, keys in FOOT_KEYS.items():
        rows += [(f"leg.foot.{k.name}  (kind = \"{kind.value}\")", k) for k in keys]
    return rows
