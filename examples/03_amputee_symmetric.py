"""Tutorial 3: describe an amputee and make the walk symmetric
(docs/tutorials/03-amputee-symmetric.md).

The mid person of thesis Table 4.1 with a 1.4 kg prosthetic lower leg, its
prosthetic foot a parabola of gain 1.5 m with a 17 cm forefoot arc: the stride (two different steps) is solved and its asymmetry measured; then one
NLP finds the prosthetic foot's gain that makes the inter-leg angles equal
(thesis Section 4.4), and another that makes the step periods equal.

    python examples/03_amputee_symmetric.py [--out DIR] [--quick]

--quick changes nothing here (about ten seconds).
"""

import argparse
import tempfile
from pathlib import Path

import gaitopt
from gaitopt.plots.asymmetry import asymmetry_figure

# A person of our own from body height and mass: every segment from Winter (2009) Table 4.1,
# the legs with their moments of inertia (docs/theory/anthropometry.md).
OWN_PERSON = """
name = "1.85 m, 85 kg transtibial amputee"
slope_deg = 2.0
first_stance = "physiological"

[person]
height = 1.85     # m
mass = 85.0       # kg; table = "winter2009" by default, or "deleva1996" with sex = "female" | "male"

[legs.physiological.foot]
kind = "parabola"
gain = 1.5
hindfoot_arc = 0.03
forefoot_arc = 0.14

[legs.prosthetic]
prosthesis_mass = 1.4

[legs.prosthetic.foot]
kind = "parabola"
gain = 1.5
hindfoot_arc = 0.03
forefoot_arc = 0.14
"""


def show(label, a):
    legs = a.legs
    print(f"{label}: inter-leg angle {legs[0]} {a.interleg_angle[legs[0]]:.4f} / {legs[1]} "
          f"{a.interleg_angle[legs[1]]:.4f} rad, step period {a.step_period[legs[0]]:.4f} / "
          f"{a.step_period[legs[1]]:.4f} s, spectral radius {a.spectral_radius:.3f}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(tempfile.gettempdir()) / "gaitopt-tutorial"),
                        help="folder for the figure (default: gaitopt-tutorial in the temporary folder; "
                        "`make examples` writes results/examples)")
    parser.add_argument("--quick", action="store_true", help="the CI mode (the same run here)")
    args = parser.parse_args(argv)

    # the prosthetic foot's forefoot arc of thesis Section 4.4 (the shipped file has 14 cm)
    problem = gaitopt.load("amputee_mid", {"legs.prosthetic.foot.forefoot_arc": 0.17})
    print(f"legs: {', '.join(f'{leg.name} {leg.mass:.2f} kg, COM {leg.com_from_ankle:.4f} m' for leg in problem.legs)}"
          f"; hip {problem.hip_mass:.2f} kg")
    stride = gaitopt.solve(problem)
    if not stride.converged:
        raise SystemExit(f"no stride: {stride.reason}")
    before = gaitopt.asymmetry(stride)
    show("nominal prosthetic foot (gain 1.5 m)", before)

    results = {target: gaitopt.symmetrize(problem, target, vary=("legs.prosthetic.foot.gain",))
               for target in gaitopt.SymmetryTarget}
    for target, result in results.items():
        if not result.converged:
            raise SystemExit(f"no {target.value}-symmetric gait: {result.status}: {result.reason}")
        gain = result.parameters["legs.prosthetic.foot.gain"]
        print(f"{target.value}_symmetric_gain_m = {gain:.5f}")
        show(f"  {target.value}-symmetric foot", result.asymmetry)
        instead = "" if result.walked else f" (at that gain {result.gait.attractor.sentence(result.gait)})"
        print(f"  walked: {result.walked}{instead}")

    own = gaitopt.loads(OWN_PERSON)
    for leg in own.legs:
        print(f"own person, {leg.name} leg: {leg.mass:.3f} kg, COM {leg.com_from_ankle:.4f} m, length "
              f"{leg.length:.4f} m, inertia {leg.inertia:.4f} kg m^2")
    print(f"own_person_physiological_inertia = {own.legs[0].inertia:.5f}")
    own_gait = gaitopt.solve(own)
    if own_gait.converged:
        print(f"own person's gait: period {own_gait.period} steps, spectral radius {own_gait.spectral_radius:.3f}, "
              f"{'stable' if own_gait.stable else 'unstable'}; {own_gait.attractor.sentence(own_gait)}")

    cases = [("nominal", before)] + [(f"{t.value}\nsymmetric", r.asymmetry) for t, r in results.items()]
    path = Path(args.out) / "03_symmetry.png"
    asymmetry_figure(cases, path)
    print(f"figure: {path}")


if __name__ == "__main__":
    main()
