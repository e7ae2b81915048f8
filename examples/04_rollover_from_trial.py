"""Tutorial 4: extract a roll-over shape from a measured trial and walk on it
(docs/tutorials/04-rollover-from-trial.md).

The CSU human gait trial shipped with gaitopt (Moore et al. 2015; a 67.2 kg
subject): its stance phases, the centre of pressure in the shank frame (thesis
eq 5.1), the foot kinds fitted to it, and the 72 kg able walker of thesis Table
5.3 walking on the measured parabola foot.

    python examples/04_rollover_from_trial.py [--out DIR] [--quick]

--quick changes nothing here (a few seconds).
"""

import argparse
import tempfile
from pathlib import Path

import gaitopt
from gaitopt.model.shipped import TRIAL, TRIAL_MASS
from gaitopt.plots.prosthesis import rollover_figure
from gaitopt.prosthesis.rollover_fit import FitKind, measure_rollover


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(tempfile.gettempdir()) / "gaitopt-tutorial"),
                        help="folder for the figure (default: gaitopt-tutorial in the temporary folder; "
                        "`make examples` writes results/examples)")
    parser.add_argument("--quick", action="store_true", help="the CI mode (the same run here)")
    args = parser.parse_args(argv)

    measured = measure_rollover(TRIAL, TRIAL_MASS)   # the trial file and the subject's mass (kg)
    for stance in measured.stances:
        print(f"stance {stance.stance.time_start:.2f}-{stance.stance.time_stop:.2f} s: {len(stance.x)} samples, "
              f"{int(stance.in_shape.sum())} in the roll-over shape, {stance.missing} missing")
    print(f"effective_radius_cm = {measured.effective_radius * 100:.2f}")
    for fit in measured.fits:
        print(f"  {fit.kind.value:9s} fit: RMS {fit.rms * 1000:.2f} mm, effective radius "
              f"{fit.effective_radius * 100:.2f} cm, " + ", ".join(
                  f"{k} {v:.4g}" for k, v in fit.foot.items() if k != "kind"))

    parabola = measured.fit(FitKind.PARABOLA)
    walker = gaitopt.load("able_72kg").with_foot(parabola.foot)
    gait = gaitopt.solve(walker)
    if not gait.converged:
        raise SystemExit(f"the measured foot does not walk: {gait.reason}")
    print(f"on the measured foot: step period {gait.step_period:.4f} s, inter-leg angle "
          f"{gait.steps[0].interleg_angle:.4f} rad, spectral radius {gait.spectral_radius:.3f}")
    print("as a problem file's foot table:\n" + parabola.toml("leg.foot"))

    figure = Path(args.out) / "04_rollover.png"
    rollover_figure(measured, figure)
    print(f"figure: {figure}")


if __name__ == "__main__":
    main()
