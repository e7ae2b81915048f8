"""The keel stiffness fit (gaitopt.prosthesis.foot_fit): identifiability on synthetic deformed shapes,
keel problem files, the materials catalogue and the thesis' design case studies."""

import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitopt import cli
from gaitopt.model.keys import ProblemError
from gaitopt.prosthesis.foot_fit import (
    FitSettings,
    LoadCase,
    StiffnessBand,
    case_load,
    cases_from_measurement,
    fit_stiffness,
    guidelines,
    load_point,
)
from gaitopt.prosthesis.keel import (
    BeamKinematics,
    Part,
    assemble,
    load_keel,
    load_materials,
)
from gaitopt.prosthesis.keel_statics import solve_static
from gaitopt.prosthesis.sole import sole_weights, zero_slope_point
from gaitopt.studies import chapter5


def test_keel(sole_thickness=None):
    """A sole spring from heel (-5 cm) to toe (20 cm), y = -0.09 + 0.5 x^2, on a pylon from
    the clamp at the ankle (0, 0) down to the sole at x = 0."""
    x = np.linspace(-0.05, 0.20, 11)
    sole = Part("sole", np.column_stack([x, -0.09 + 0.5 * x**2]),
                np.linspace(0.008, 0.005, 10) if sole_thickness is None else sole_thickness, 0.05, "carbon", sole=True)
    pylon = Part("pylon", np.column_stack([np.zeros(4), np.linspace(0, -0.09, 4)]), np.full(3, 0.02), 0.03, "titanium")
    return assemble([pylon, sole], clamp=(0.0, 0.0))


test_keel.__test__ = False  # a fixture builder, not a test


def synthetic_cases(keel, moduli, noise=0.0, seed=1):
    """Loads along the sole (the stance's roll-over progression: 700 N up, a braking then
    propulsive tangential part); targets = the deformed load points of the true design."""
    rng = np.random.default_rng(seed)
    cases = []
    for x, fx in zip(np.linspace(-0.05, 0.20, 21), np.linspace(-100, 120, 21)):
        case = LoadCase(float(x), (float(fx), 700.0), (0.0, 0.0))
        u = solve_static(keel, moduli, keel.thickness, case_load(keel, case))
        point = np.array(load_point(keel, case, ca.DM(u)), dtype=float).ravel()
        cases.append(LoadCase(case.x, case.force, tuple(point + noise * rng.standard_normal(2))))
    return cases


MODULI = np.array([110e9, 40e9])  # pylon, sole


def test_fit_recovers_the_thickness_profile():
    """Targets from a tapered sole (8 mm to 5 mm); the fit from a uniform 6.5 mm start
    recovers every element's thickness to 1e-6 relative (no noise, smoothness off:
    the taper is linear, so its second differences vanish anyway)."""
    truth = test_keel()
    cases = synthetic_cases(truth, MODULI)
    start = test_keel(np.full(10, 0.0065))
    fit = fit_stiffness(start, cases, MODULI, FitSettings(vary_thickness=("sole",), smoothness=0.0, tol=1e-12))
    assert fit.converged, fit.status
    np.testing.assert_allclose(fit.thickness[truth.part_elements[1]], truth.thickness[truth.part_elements[1]],
                               rtol=1e-6)
    assert fit.rms < 1e-9


def test_fit_recovers_a_modulus_within_its_noise_bound():
    """The sole's modulus from targets with 0.1 mm noise: the error is within four standard
    deviations of the Gauss-Newton estimate sigma^2 (J^T J)^-1, J the sensitivity of the
    deformed points to E (by finite differences of the forward solve)."""
    keel = test_keel()
    noise = 1e-4
    cases = synthetic_cases(keel, MODULI, noise=noise)
    fit = fit_stiffness(keel, cases, [MODULI[0], 25e9], FitSettings(vary_modulus=("sole",), tol=1e-12))
    assert fit.converged, fit.status
    exact = synthetic_cases(keel, MODULI)
    shifted = synthetic_cases(keel, [MODULI[0], MODULI[1] * (1 + 1e-6)])
    jac = np.concatenate([(np.array(b.target) - np.array(a.target)) / (MODULI[1] * 1e-6)
                          for a, b in zip(exact, shifted)])
    std = noise / np.sqrt(jac @ jac)
    assert abs(fit.moduli[1] - MODULI[1]) < 4 * std, (fit.moduli[1], std)
    assert std < 0.05 * MODULI[1]  # the bound is informative: the data pin E to a few per cent


def test_stress_limit_and_stiffness_band_are_enforced():
    """With an allowable stress below what the true design reaches, the fitted sole is
    thicker and the largest stress sits at the limit; a forefoot stiffness band that
    excludes the true design moves the answer into the band."""
    truth = test_keel()
    cases = synthetic_cases(truth, MODULI)
    free = fit_stiffness(truth, cases, MODULI, FitSettings(vary_thickness=("sole",), smoothness=0.0,
                                                           allowable={"sole": 1e12}))
    limit = 0.8 * free.max_stress_ratio * 1e12
    limited = fit_stiffness(truth, cases, MODULI, FitSettings(vary_thickness=("sole",), allowable={"sole": limit}))
    assert limited.converged and limited.max_stress_ratio == pytest.approx(1.0, abs=1e-6)
    assert limited.rms > free.rms
    k = int(np.argmin([abs(c.x - 0.15) for c in cases]))
    case = cases[k]
    a, b, w = sole_weights(truth, case.x)
    direction = np.array(case.force) / np.hypot(*case.force)

    def stiffness(fit):
        u = fit.displacements[k]
        return np.hypot(*case.force) / (((1 - w) * u[3 * a:3 * a + 2] + w * u[3 * b:3 * b + 2]) @ direction)

    assert stiffness(free) > 25e3  # the true design is stiffer than the band
    band_fit = fit_stiffness(truth, cases, MODULI, FitSettings(
        vary_thickness=("sole",), bands=(StiffnessBand(0.15, 15e3, 25e3),)))
    assert band_fit.converged, band_fit.status
    assert 15e3 * (1 - 1e-6) <= stiffness(band_fit) <= 25e3 * (1 + 1e-6)


# ---------------------------------------------------------------------------
# Keel problem files, the catalogue and the design procedure
# ---------------------------------------------------------------------------


FEET = Path("problems/feet")


@pytest.fixture(scope="module")
def csu_cases():
    return cases_from_measurement(chapter5.measured_trial().stances[0])


def test_shipped_feet_load_and_meet_the_placement_guidelines(csu_cases):
    for name in ("esar_1", "esar_2", "sach"):
        foot = load_keel(FEET / f"{name}.toml")
        assert foot.keel.clamped and len(foot.keel.sole_nodes()) > 5
        assert guidelines(foot.keel, csu_cases).problems() == []


def test_mass_of_a_part_is_density_width_thickness_length(tmp_path):
    path = tmp_path / "bar.toml"
    path.write_text('clamp = [0.0, 0.0]\n[[parts]]\nname = "bar"\nmaterial = "structural_steel"\n'
                    'centreline = [[0.0, 0.0], [0.3, 0.0]]\nthickness = 0.01\nwidth = 0.04\nsole = true\n')
    foot = load_keel(path)
    assert foot.mass == pytest.approx(7850.0 * 0.04 * 0.01 * 0.3, rel=1e-12)


def test_catalogue_holds_the_thesis_tables():
    materials = load_materials()
    assert materials["ultra_high_modulus_carbon_fibre"].youngs_modulus == 830e9     # Table 5.5, as printed
    assert materials["high_strength_carbon_fibre_epoxy"].density == 1580.0           # Table 5.5
    assert materials["syndiotactic_polystyrene_10cf"].youngs_modulus == 7.41e9       # Table 5.6
    assert materials["polypropylene_10caco3"].poisson_ratio == 0.3944                # Table 5.7
    assert materials["structural_steel"].allowable_stress == 250e6
    assert materials["willow_wood"].allowable_stress is None                         # not given: unknown


@pytest.mark.parametrize("edit, fragment", [
    (lambda t: t.replace("clamp = [0.01, 0.12]\n", ""), "missing key 'clamp'"),
    (lambda t: t.replace('name = "ESAR_1', 'colour = "red"\nname = "ESAR_1'), "key 'colour': unknown"),
    (lambda t: t.replace('material = "structural_steel"', 'material = "unobtainium"'),
     "key 'parts[2].material' = \"unobtainium\""),
    (lambda t: t.replace("thickness = 0.006", "thickness = -0.006"), "key 'parts[3].thickness'"),
    (lambda t: t.replace("centreline = [[0.01, 0.0], [-0.005, -0.03]]", "centreline = [[0.5, 0.5], [0.6, 0.6]]"),
     "not joined to the clamped part"),
    (lambda t: t.replace('vary_thickness = ["front_spring_forefoot"]', 'vary_thickness = ["front_spring"]'),
     "key 'fit.vary_thickness' names \"front_spring\""),
    # An outside trial: NaN and inf ran the whole fit (CasADi's NaN warnings, RMS nan), a
    # string or a ragged list was an internal error, and sole = "false" counted as true.
    (lambda t: t.replace("thickness = 0.006", "thickness = nan"), "key 'parts[3].thickness' = nan"),
    (lambda t: t.replace("thickness = 0.006", 'thickness = "thick"'), "key 'parts[3].thickness' = \"thick\""),
    (lambda t: t.replace("width = 0.05", "width = inf", 1), "key 'parts[0].width' = inf"),
    (lambda t: t.replace("clamp = [0.01, 0.12]", "clamp = [nan, 0.12]"), "key 'clamp' = [nan, 0.12]"),
    (lambda t: t.replace("clamp = [0.01, 0.12]", 'clamp = "top"'), "key 'clamp' = \"top\""),
    (lambda t: t.replace("centreline = [[0.01, 0.0], [-0.005, -0.03]]", "centreline = [[0.01, 0.0], [nan, -0.03]]"),
     "centreline' = [[0.01, 0.0], [nan, -0.03]]"),
    (lambda t: t.replace("centreline = [[0.01, 0.0], [-0.005, -0.03]]", "centreline = [[0.01, 0.0], [-0.005]]"),
     "centreline' = [[0.01, 0.0], [-0.005]]"),
    (lambda t: t.replace("sole = true", 'sole = "false"'), "sole' = \"false\": true if the part's underside"),
    # An outside trial: two parts of one name made one part of the fit (the connector fitted,
    # and reported, as the rear spring; a mass of 0.465 kg for 0.541)
    (lambda t: t.replace('name = "connector"', 'name = "rear_spring"'),
     "key 'parts[3].name' = \"rear_spring\": another part has this name"),
])
def test_bad_foot_files_are_refused_by_name(tmp_path, capsys, edit, fragment):
    path = tmp_path / "foot.toml"
    path.write_text(edit((FEET / "esar_1.toml").read_text()))
    with pytest.raises(ProblemError, match=fragment.replace("[", r"\[").replace("]", r"\]")) as caught:
        load_keel(path)
    assert str(path) in str(caught.value)
    code = cli.main(["fit-foot", str(path), "--rollover", str(chapter5.TRIAL), "--mass", "67.2"])
    err = capsys.readouterr().err
    assert code == 2 and fragment in err and "Traceback" not in err


def test_design_procedure_reproduces_the_thesis_conclusions():
    """The three case studies (Section 5.4) with the CSU trial: ESAR_1 by material alone
    (its front spring snaps to High Strength Carbon Fiber, the thesis' first iteration),
    ESAR_2 needs a thinner front spring, SACH cannot be made pliable enough; every fit
    converged and improves on its start."""
    designs = chapter5.foot_designs()
    for design in designs.values():
        assert all(s.status in ("forward solve", "Solve_Succeeded") for s in design.stages)
        assert design.stage("fitted thickness").rms < design.stage("initial").rms
    assert designs["esar_1"].stage("catalogue materials").materials["front_spring_forefoot"] == \
        "high_strength_carbon_fibre"
    assert all(row["holds"] for row in chapter5.conclusions(designs)), chapter5.conclusions(designs)


def test_fit_foot_command_json(capsys):
    code = cli.main(["fit-foot", str(FEET / "sach.toml"), "--rollover", str(chapter5.TRIAL), "--mass", "67.2",
                     "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and [s["name"] for s in out["stages"]][0] == "initial" and "versions" in out
    assert out["stages"][-1]["rms"] < out["stages"][0]["rms"]


def test_corotational_fit_recovers_the_thickness_profile():
    """The large-deflection option in the fit: targets from corotational equilibrium,
    fitted with the same kinematics, give back the taper (1e-6 relative)."""
    truth = test_keel()
    cases = []
    for x, fx in zip(np.linspace(-0.05, 0.20, 21), np.linspace(-100, 120, 21)):
        case = LoadCase(float(x), (float(fx), 700.0), (0.0, 0.0))
        u = solve_static(truth, MODULI, truth.thickness, case_load(truth, case), BeamKinematics.COROTATIONAL,
                         load_steps=5)
        cases.append(LoadCase(case.x, case.force, tuple(np.array(load_point(truth, case, ca.DM(u))).ravel())))
    start = test_keel(np.full(10, 0.0065))
    fit = fit_stiffness(start, cases, MODULI, FitSettings(vary_thickness=("sole",), smoothness=0.0, tol=1e-12,
                                                          kinematics=BeamKinematics.COROTATIONAL))
    assert fit.converged, fit.status
    np.testing.assert_allclose(fit.thickness[truth.part_elements[1]], truth.thickness[truth.part_elements[1]],
                               rtol=1e-6)


def test_corotational_moduli_fit_of_a_shipped_foot(csu_cases):
    """esar_1 under the measured trial's loads with large-deflection kinematics: the
    equilibrium's Newton test once asked for residuals below the rounding of its stiff
    parts' forces (8e-8 N, 'did not converge'), and the fit from the start design ran to
    Ipopt's iteration limit at 300 mm deflections.  Its answer is no worse than the linear
    fit's moduli under the same kinematics (an outside reviewer's corotational solve gave
    4.672 mm there)."""
    from gaitopt.prosthesis.foot_fit import deflection_curve

    foot = load_keel(FEET / "esar_1.toml")
    corotational = BeamKinematics.COROTATIONAL
    settings = FitSettings(vary_modulus=("front_spring", "rear_spring"), max_iter=1000)
    linear = fit_stiffness(foot.keel, csu_cases, foot.moduli, settings)
    curve, _ = deflection_curve(foot.keel, csu_cases, linear.moduli, foot.keel.thickness, corotational)
    at_linear = float(np.sqrt(np.mean(np.sum((curve - [c.target for c in csu_cases]) ** 2, axis=1))))
    assert at_linear == pytest.approx(4.672e-3, abs=2e-6)
    fit = fit_stiffness(foot.keel, csu_cases, foot.moduli, FitSettings(vary_modulus=settings.vary_modulus,
                                                                       max_iter=1000, kinematics=corotational))
    assert fit.converged, fit.status
    assert fit.rms <= at_linear + 1e-9
    np.testing.assert_allclose(fit.moduli, linear.moduli, rtol=0.05)   # 3 mm of deflection apart


def test_solve_static_halves_an_increment_that_does_not_converge():
    """A tip load of 3 EI / L^2 on a cantilever in one increment of at most 8 Newton
    iterations: Newton from the straight beam does not converge in them, halved
    increments do and reach the 10-increment answer; a moment that turns the tip past
    half a turn (beyond the corotational elements' chord angle) is one clear error."""
    from gaitopt.prosthesis.keel_statics import KeelEquilibriumError

    length, n = 0.2, 16
    part = Part("sole", np.column_stack([np.linspace(0, length, n + 1), np.zeros(n + 1)]), np.full(n, 0.006), 0.05,
                "carbon", sole=True)
    keel = assemble([part], clamp=(0.0, 0.0))
    stiffness = 50e9 * 0.05 * 0.006**3 / 12
    load = np.zeros(keel.dofs)
    load[3 * n + 1] = -3.0 * stiffness / length**2
    corotational = BeamKinematics.COROTATIONAL
    with pytest.raises(KeelEquilibriumError):   # no halving below the whole load
        solve_static(keel, [50e9], keel.thickness, load, corotational, load_steps=1, max_iter=8,
                     min_increment=1.0)
    one = solve_static(keel, [50e9], keel.thickness, load, corotational, load_steps=1, max_iter=8)
    ten = solve_static(keel, [50e9], keel.thickness, load, corotational, load_steps=10)
    np.testing.assert_allclose(one, ten, atol=1e-12)
    moment = np.zeros(keel.dofs)
    moment[3 * n + 2] = 1.5 * np.pi * stiffness / length
    with pytest.raises(KeelEquilibriumError, match="half a turn"):
        solve_static(keel, [50e9], keel.thickness, moment, corotational)


def test_deflection_curve_stress_is_the_beam_formula():
    """A cantilever sole loaded at its tip: the largest extreme-fibre stress is at the clamp,
    sigma = M c / I = 6 P L / (b h^2) (element end moments are exact for end loads)."""
    from gaitopt.prosthesis.foot_fit import deflection_curve

    length, force, b, h = 0.2, 300.0, 0.05, 0.006
    part = Part("sole", np.column_stack([np.linspace(0, length, 9), np.zeros(9)]), np.full(8, h), b, "carbon",
                sole=True)
    keel = assemble([part], clamp=(0.0, 0.0))
    curve, stress = deflection_curve(keel, [LoadCase(length, (0.0, force), (length, 0.0))], [50e9], keel.thickness)
    assert stress["sole"] == pytest.approx(6 * force * length / (b * h**2), rel=1e-10)
    assert curve[0, 1] == pytest.approx(force * length**3 / (3 * 50e9 * b * h**3 / 12), rel=1e-10)


@given(radius=st.floats(0.2, 0.6), centre=st.floats(-0.02, 0.03), heel=st.floats(0.03, 0.08),
       toe=st.floats(0.1, 0.3), samples=st.integers(20, 120))
@settings(max_examples=100, deadline=None)
def test_the_zero_slope_point_of_a_circle_is_under_its_centre(radius, centre, heel, toe, samples):
    """An outside check: a circle of radius 0.35 m under x = 0, from the heel 5 cm behind
    to the toe 20-30 cm ahead, had its zero-slope point at 3.7-17 mm from a quadratic
    through the whole shape.  On any such sampled circle it is under the centre, to the
    local quadratic's error (the circle's quartic term over the 2 cm window, (2 cm)^3 / R^2
    at most, 0.2 mm at R = 0.2 m), and its height the circle's lowest."""
    x = np.linspace(centre - heel, centre + min(toe, 0.8 * radius), samples)
    y = 0.2 - np.sqrt(radius ** 2 - (x - centre) ** 2)
    zero_x, zero_y = zero_slope_point(x, y)
    assert abs(zero_x - centre) <= 0.02 ** 3 / radius ** 2
    assert zero_y == pytest.approx(0.2 - radius, abs=1e-5)


def test_another_kind_of_file_given_as_a_foot_file_is_named(capsys):
    """An outside trial: the materials catalogue given to fit-foot was refused for its first
    material's name ("key 'aluminium_thesis': unknown"); it is said what the file is, as
    solve says it of the same file."""
    assert cli.main(["fit-foot", "feet/materials", "--rollover", "amputee_mid"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.endswith("materials.toml: not a foot file: a materials catalogue (the keel files' materials)")
    assert cli.main(["fit-foot", "sweeps/population", "--rollover", "amputee_mid"]) == 2
    assert "not a foot file: a sweep file, which `gaitopt sweep` reads" in capsys.readouterr().err
