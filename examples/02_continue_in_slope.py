"""Tutorial 2: continue a gait in slope and read its bifurcation diagram
(docs/tutorials/02-continue-in-slope.md).

The Goswami walker's gait followed from 3 deg down ever steeper slopes by
pseudo-arclength continuation; at each period doubling the branch switches onto
the doubled gait, and so on: the period-doubling cascade of Goswami et al. (1998)
and of the thesis' Fig 3.13, computed branch by branch, unstable parts included.

    python examples/02_continue_in_slope.py [--out DIR] [--quick]

--quick follows only the period-1 branch over 4.2-4.5 deg (a few seconds):
enough to locate the first period doubling, the number the page quotes.
"""

import argparse
import tempfile
from pathlib import Path

import gaitopt
from gaitopt.plots.branches import branch_figure


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(Path(tempfile.gettempdir()) / "gaitopt-tutorial"),
                        help="folder for the figure (default: gaitopt-tutorial in the temporary folder; "
                        "`make examples` writes results/examples)")
    parser.add_argument("--quick", action="store_true", help="the period-1 branch near the first doubling only")
    args = parser.parse_args(argv)

    problem = gaitopt.load("goswami")
    if args.quick:
        start, stop, settings = 4.2, 4.5, gaitopt.ContinuationSettings(switch_branches=False)
    else:
        start, stop, settings = 3.0, 5.1, gaitopt.ContinuationSettings(max_period=8)
    root = gaitopt.continue_gait(problem, "slope_deg", start, stop, settings)

    for branch in root.all_branches():
        ending = branch.end.value if branch.end else "interrupted"
        print(f"branch {branch.name}: period {branch.period}, {len(branch)} points, slope "
              f"{branch.points[0].parameter:.4f} to {branch.points[-1].parameter:.4f} deg ({ending})")
    doublings = sorted(s.parameter for b in root.all_branches() for s in b.special
                       if s.kind is gaitopt.SpecialKind.PERIOD_DOUBLING)
    for k, slope in enumerate(doublings, 1):
        print(f"period_doubling_{k}_slope_deg = {slope:.5f}")
    if len(doublings) >= 3:
        ratios = [(b - a) / (c - b) for a, b, c in zip(doublings, doublings[1:], doublings[2:])]
        print("interval ratios (Feigenbaum's 4.669 in the limit): " + ", ".join(f"{r:.2f}" for r in ratios))
    last = root.points[-1].gait
    print(f"at {root.points[-1].parameter:.2f} deg the period-1 gait is "
          f"{'stable' if last.stable else 'unstable'} (spectral radius {last.spectral_radius:.4f})")

    figure = Path(args.out) / "02_bifurcation_diagram.png"
    branch_figure(root, "slope_deg", figure)
    print(f"figure: {figure}")


if __name__ == "__main__":
    main()
