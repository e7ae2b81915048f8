"""Persons from height and mass (docs/theory/anthropometry.md).

Expected numbers: Winter (2009) Table 4.1's own "total leg" row (mass 0.161 of the
body, centre of mass 0.447 and radius of gyration 0.326 of the greater-trochanter-
to-malleolus length 0.491 H) checks the lumping of its three segment rows; the
de Leva (1996) Table 4 sums are the table's own fractions; the parallel-axis
lumping is checked against a direct integration of a rod cut in slices.
"""

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from persons import person_text

from gaitopt.cli import main
from gaitopt.model.anthropometry import lump
from gaitopt.model.keys import ProblemError
from gaitopt.model.problem import loads
from gaitopt.model.segment_tables import DE_LEVA_1996, WINTER_2009, Sex


def test_winter_lumping_matches_its_own_total_leg_row():
    """Our lumping of thigh + leg + foot against Winter's tabulated total leg: the same
    mass fraction; centre of mass 0.435 vs 0.447 and radius 0.332 vs 0.326 of the
    0.491 H length (Winter's row stops at the malleolus; ours includes the foot)."""
    height, mass = 1.0, 1.0
    p = loads(person_text(f"height = {height}\nmass = {mass}"))
    leg = p.legs[0]
    assert leg.mass == pytest.approx(0.161 * mass, rel=1e-12)
    length = (0.530 - 0.039) * height
    com_from_hip = (leg.length - leg.com_from_ankle) / length
    radius = math.sqrt(leg.inertia / leg.mass) / length
    assert com_from_hip == pytest.approx(0.447, abs=0.015)
    assert radius == pytest.approx(0.326, abs=0.01)
    assert leg.length == pytest.approx(0.530 * height, rel=1e-12)


@pytest.mark.parametrize("sex", list(Sex))
def test_de_leva_person(sex):
    table = DE_LEVA_1996[sex]
    p = loads(person_text(f'height = 1.7\nmass = 70.0\ntable = "deleva1996"\nsex = "{sex.value}"'))
    fractions = sum(row.mass for row in table.rows.values())
    assert p.legs[0].mass == pytest.approx(fractions * 70.0, rel=1e-12)
    assert p.hip_mass == pytest.approx(70.0 * (1 - 2 * fractions), rel=1e-12)
    assert p.legs[0].length == pytest.approx(table.hip_height * 1.7, rel=1e-12)
    assert 0.49 < table.hip_height < 0.54 and p.legs[0].inertia > 0


@given(st.lists(st.tuples(st.floats(0.1, 10), st.floats(0.0, 1.0), st.floats(0.0, 0.3)), min_size=1, max_size=4))
@settings(max_examples=60, deadline=None)
def test_lump_is_the_parallel_axis_theorem(parts):
    """Against the definition: I = sum m_i (k_i^2 + (h_i - a)^2), with each part's own
    inertia as two half masses at h_i +- k_i (a dumbbell with radius of gyration k_i)."""
    mass, height, inertia = lump([(m, h, m * k**2) for m, h, k in parts])
    points = [(m / 2, h + s * k) for m, h, k in parts for s in (-1, 1)]
    total = sum(m for m, _ in points)
    centre = sum(m * y for m, y in points) / total
    assert mass == pytest.approx(total, rel=1e-12)
    assert height == pytest.approx(centre, rel=1e-12, abs=1e-12)
    assert inertia == pytest.approx(sum(m * (y - centre) ** 2 for m, y in points), rel=1e-9, abs=1e-12)


def test_prosthesis_keys_and_defaults():
    """The prosthetic leg: thigh + prosthesis; its radius defaults to the intact calf
    and foot's, so a prosthesis of the intact mass and height is the intact leg."""
    base = loads(person_text("height = 1.8\nmass = 80.0"))
    calf, foot = 0.0465 * 80.0, 0.0145 * 80.0
    heights = [r for r in (0.285 - 0.433 * 0.246, 0.039 / 2)]
    com = (calf * heights[0] + foot * heights[1]) / (calf + foot) * 1.8
    same = loads(person_text("height = 1.8\nmass = 80.0", f"prosthesis_mass = {calf + foot}\n"
                        f"prosthesis_com_height = {com}"))
    intact, prosthetic = same.legs
    assert prosthetic.mass == pytest.approx(base.legs[0].mass, rel=1e-12)
    assert prosthetic.com_from_ankle == pytest.approx(base.legs[0].com_from_ankle, rel=1e-12)
    assert prosthetic.inertia == pytest.approx(base.legs[0].inertia, rel=1e-12)
    point = loads(person_text("height = 1.8\nmass = 80.0", "prosthesis_mass = 1.4\nprosthesis_radius_of_gyration = 0"))
    assert point.legs[1].inertia < same.legs[1].inertia


@pytest.mark.parametrize("lines, prosthesis, fragment", [
    ('height = 1.8\nmass = 80.0\ntable = "deleva1996"', "", "missing key 'person.sex'"),
    ('height = 1.8\nmass = 80.0\nsex = "male"', "", "Winter (2009) Table 4.1 has one sample"),
    ("height = 1.8\nmass = 80.0\nleg_length = 0.9", "", "key 'person.leg_length': derived from person.height"),
    ("total_mass = 80.0\nheight = 1.8", "", "key 'person.total_mass': renamed; write 'person.mass'"),
    ('mass = 80.0\ntable = "winter2009"', "", "only with person.height"),
    ("height = 1.8\nmass = 80.0", "prosthesis_radius_of_gyration = -0.1", "must be a number >= 0"),
])
def test_bad_person(lines, prosthesis, fragment):
    with pytest.raises(ProblemError, match=None) as error:
        loads(person_text(lines, prosthesis))
    assert fragment in str(error.value)


def test_segment_route_radii_all_or_none():
    segments = ("mass = 81.5\nleg_length = 0.946\nthigh_mass = 9.8\nthigh_com_height = 0.750\ncalf_mass = 3.8\n"
                "calf_com_height = 0.330\nfoot_mass = 1.0\nfoot_com_height = 0.028\n")
    assert loads(person_text(segments)).legs[0].inertia == 0.0          # the thesis' point-mass legs
    with pytest.raises(ProblemError, match="give all three radii"):
        loads(person_text(segments + "thigh_radius_of_gyration = 0.08\n"))
    spun = loads(person_text(segments + "thigh_radius_of_gyration = 0.08\ncalf_radius_of_gyration = 0.07\n"
                                   "foot_radius_of_gyration = 0.06\n"))
    expected = lump([(9.8, 0.750, 9.8 * 0.08**2), (3.8, 0.330, 3.8 * 0.07**2), (1.0, 0.028, 1.0 * 0.06**2)])[2]
    assert spun.legs[0].inertia == pytest.approx(expected, rel=1e-14)


def test_describe_json_lists_every_derived_number_with_unit_and_source(tmp_path, capsys):
    path = tmp_path / "p.toml"
    path.write_text(person_text("height = 1.85\nmass = 85.0", "prosthesis_mass = 1.4"))
    assert main(["describe", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    derived = {row["key"]: row for row in out["derived"]}
    for segment in ("thigh", "calf", "foot"):
        for quantity, unit in (("mass", "kg"), ("com_height", "m"), ("radius_of_gyration", "m")):
            row = derived[f"person.{segment}_{quantity}"]
            assert row["unit"] == unit and "Winter (2009)" in row["source"]
            # the foot's centre-of-mass height is our stated assumption, every other number a table row
            assert ("assumed" in row["source"]) if (segment, quantity) == ("foot", "com_height") else (
                "row" in row["source"])
    assert derived["person.leg_length"]["value"] == pytest.approx(0.530 * 1.85)
    for leg in ("physiological", "prosthetic"):
        assert derived[f"legs.{leg}.inertia"]["unit"] == "kg m^2"
        assert derived[f"legs.{leg}.inertia"]["value"] == out["legs"][leg]["inertia"] > 0
    assert "parallel-axis" in derived["legs.prosthetic.inertia"]["source"]


def test_a_winter_person_by_height_equals_the_same_person_by_segments():
    """The height route is the segment route with the table's values (tests/persons.py
    writes them by hand from Winter's fractions, without radii): same masses and centres."""
    from persons import winter_problem

    by_height = loads(person_text("height = 1.75\nmass = 72.0"))
    by_segments = winter_problem(72.0, 1.75, 2.0)
    for a, b in zip(by_height.legs, by_segments.legs):
        assert (a.mass, a.com_from_ankle, a.length) == pytest.approx((b.mass, b.com_from_ankle, b.length), rel=1e-6)
    assert by_height.hip_mass == pytest.approx(by_segments.hip_mass, rel=1e-6)
    assert by_segments.legs[0].inertia == 0 and by_height.legs[0].inertia > 0
    assert WINTER_2009.hip_height == pytest.approx(0.530, abs=1e-12)


@pytest.mark.parametrize("text", [
    person_text("height = 1.8\nmass = 1e-300"),
    "slope_deg = 3\nhip_mass = 1e-300\n[leg]\nmass = 1e-300\nlength = 1\ncom_from_ankle = 0.5\n",
    "slope_deg = 3\nhip_mass = 1e200\n[leg]\nmass = 1\nlength = 1\ncom_from_ankle = 0.5\n",
])
def test_masses_the_floating_point_equations_cannot_carry_are_one_line(text):
    """Products of masses in the mass matrix under- or overflow outside 1e-100 .. 1e100 kg."""
    with pytest.raises(ProblemError, match="would under- or overflow"):
        loads(text)


@pytest.mark.parametrize("height, mass, warned", [(1.0, 240.0, True), (2.3, 25.0, True), (1.8, 80.0, False),
                                                  (1.5, 45.0, False), (2.2, 150.0, False), (1.2, 25.0, False)])
def test_a_mass_no_person_of_that_height_has_is_warned_of(height, mass, warned):
    """An outside trial: a 1.0 m, 240 kg person and a 2.3 m, 25 kg one passed without a word,
    each mass and height human on its own; mass over leg length squared (a body mass index
    of 11-70) is judged too.  Plausible people of either extreme are not warned of."""
    from gaitopt.model.problem import loads

    problem = loads(f'slope_deg = 2.0\n[person]\nheight = {height}\nmass = {mass}\n[leg.foot]\nkind = "parabola"\n'
                    'gain = 1.5\nhindfoot_arc = 0.03\nforefoot_arc = 0.14\n')
    assert any("mass over leg length squared" in line for line in problem.warnings()) is warned
