"""Tutorial 5: fit a prosthetic keel's stiffness to a roll-over shape
(docs/tutorials/05-fit-a-keel.md).

The ESAR_1 keel shipped in problems/feet/esar_1.toml (a C-shaped forefoot spring
and a heel spring on a pylon, in the spirit of the thesis' Section 5.4 case
study), loaded by the measured ground reactions of the CSU trial's first stance
at its roll-over points: the thesis' design loop as optimisation (fit the
springs' moduli, snap them to the catalogue, fit the thicknesses), then the
deflection curves drawn against the target.

    python examples/05_fit_a_keel.py [--out DIR] [--quick]

--quick changes nothing here (the fits take seconds).
"""

import argparse
import tempfile
from pathlib import Path

import gaitopt
from gaitopt.model.shipped import TRIAL, TRIAL_MASS, problem
from gaitopt.plots.prosthesis import deflection_figure
from gaitopt.prosthesis.foot_fit import cases_from_measurement
from gaitopt.prosthesis.keel import load_keel
from gaitopt.prosthesis.rollover_fit import measure_rollover


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(tempfile.gettempdir()) / "gaitopt-tutorial"),
                        help="folder for the figure (default: gaitopt-tutorial in the temporary folder; "
                        "`make examples` writes results/examples)")
    parser.add_argument("--quick", action="store_true", help="the CI mode (the same run here)")
    args = parser.parse_args(argv)

    foot = load_keel(problem("feet/esar_1"))
    measured = measure_rollover(TRIAL, TRIAL_MASS)
    cases = cases_from_measurement(measured.stances[0])
    print(f"{foot.name}: {len(foot.keel.elements)} elements, {len(cases)} load cases (every 0.01 s of stance)")

    design = gaitopt.design_foot(foot, cases)
    for stage in design.stages:
        print(f"  {stage.name}: RMS {stage.rms * 1000:.2f} mm, mass {stage.mass:.3f} kg ({stage.status}); "
              + ", ".join(f"{part} {material}" for part, material in stage.materials.items()))
    final = design.stages[-1]
    if final.status not in ("forward solve", "Solve_Succeeded"):
        raise SystemExit(f"the {final.name} fit did not converge: {final.status}")
    print(f"final_rms_mm = {final.rms * 1000:.2f}")
    g = design.guidelines
    print(f"guidelines: pylon {g.pylon_offset * 100:+.1f} cm from the zero-slope point, sole "
          f"{g.sole_length * 100:.1f} cm for a {g.rollover_length * 100:.1f} cm roll-over shape")

    figure = Path(args.out) / "05_deflection.png"
    deflection_figure({design.name: design}, figure)
    print(f"figure: {figure}")


if __name__ == "__main__":
    main()
