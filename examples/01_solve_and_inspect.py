"""Tutorial 1: solve a gait and inspect it (docs/tutorials/01-solve-and-inspect.md).

The compass gait of Goswami et al. (1998) on a 3 degree slope: load the shipped
problem, solve the gait the walker falls into directly, read the named fields of the
result, check it against a simulation, and draw its phase plane (thesis Fig 3.10).

    python examples/01_solve_and_inspect.py [--out DIR] [--quick]

--quick changes nothing here (the whole tutorial takes well under a second).
"""

import argparse
import tempfile
from pathlib import Path

import numpy as np

import gaitopt
from gaitopt.plots.gaits import phase_plane


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(tempfile.gettempdir()) / "gaitopt-tutorial"),
                        help="folder for the figure (default: gaitopt-tutorial in the temporary folder; "
                        "`make examples` writes results/examples)")
    parser.add_argument("--quick", action="store_true", help="the CI mode (the same run here)")
    args = parser.parse_args(argv)

    # 1. load a problem: a shipped name, or the path of any problem file
    problem = gaitopt.load("goswami")
    # 2-3. pick a method (the default: Newton's method on the shooting equations) and solve
    gait = gaitopt.solve(problem)
    if not gait.converged:
        raise SystemExit(f"no gait: {gait.status}, residual {gait.residual:.1e}: {gait.reason}")

    step = gait.steps[0]
    print(f"attractor: {gait.attractor.sentence()} ({gait.attractor.steps_simulated} steps simulated)")
    print(f"walked = {gait.walked}")
    print(f"converged = {gait.converged} ({gait.method}, {gait.iterations} iterations, "
          f"residual {gait.residual:.1e})")
    print(f"step_period_s = {gait.step_period:.6f}")
    print(f"interleg_angle_rad = {step.interleg_angle:.6f}")
    print(f"velocity_m_per_s = {step.velocity:.6f}")
    print("floquet_multipliers = " + ", ".join(f"{m:.6f}" for m in gait.floquet_multipliers))
    print(f"spectral_radius = {gait.spectral_radius:.6f}  (stable: {gait.stable})")
    print(f"cost_of_transport = {gait.cost_of_transport:.8f}  (sin(slope) = {np.sin(problem.slope):.8f})")

    # The same gait walked by the independent simulator: it returns to its start.
    run = gaitopt.simulate(problem, gait.state0, steps=1)
    print(f"simulated_return_error = {np.max(np.abs(run.final_state - gait.state0)):.1e}")

    figure = Path(args.out) / "01_phase_plane.png"
    phase_plane(gait, figure)
    print(f"figure: {figure}")


if __name__ == "__main__":
    main()
