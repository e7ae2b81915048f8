"""The prosthetic foot: rollover (roll-over shapes from measured gait) and fit-foot
(the keel) (docs/reference/commands.md)."""

from __future__ import annotations

import sys
from pathlib import Path

from gaitopt.cli.common import (
    POSITIVE,
    Failure,
    Interrupted,
    UsageError,
    figure_file,
    integer,
    number,
    output_file,
    print_json,
)
from gaitopt.model.problem import load
from gaitopt.prosthesis.gait_data import ShapeEnd


def register(sub) -> None:
    p = sub.add_parser("rollover", help="the roll-over shape of a measured walking trial and its fits "
                       "(thesis Section 5.2)")
    p.add_argument("trial", help="trial file: named columns of markers and force plate "
                                 "(gaitopt.prosthesis.gait_data docstring)")
    p.add_argument("--mass", type=POSITIVE, required=True, metavar="KG", help="body mass (kg)")
    p.add_argument("--filter", type=POSITIVE, default=None, metavar="HZ",
                   help="low-pass cutoff of a zero-lag 4th-order Butterworth filter (default: none)")
    p.add_argument("--min-load", type=number(0, 1, high_open=True), default=0.2, metavar="F",
                   help="roll-over samples need a vertical force of F body weights (default 0.2)")
    p.add_argument("--shape-end", choices=[e.value for e in ShapeEnd],
                   default="second_force_peak", help="where the roll-over shape ends (default: the second "
                   "peak of the vertical force, about opposite heel contact)")
    p.add_argument("--plate-height", type=number(), default=0.0, metavar="M",
                   help="height of the force plate's surface in the marker frame (m, default 0)")
    p.add_argument("--plot", metavar="FILE", help="write the shape, the fits and the forces to FILE (PNG, PDF "
                   "or SVG)")
    p.add_argument("--foot-table", metavar="FILE", help="write the --kind fit as a problem file's foot table "
                   "(.toml)")
    p.add_argument("--kind", choices=["arc", "parabola", "rollover"], default="parabola",
                   help="the fit written by --foot-table (default parabola)")
    p.add_argument("--table", default="leg.foot", help="the table name written (default leg.foot)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(run=cmd_rollover)

    p = sub.add_parser("fit-foot", help="fit a prosthetic keel's stiffness profile to a roll-over shape under "
                       "its ground reactions (thesis Section 5.3)")
    p.add_argument("problem", help="a keel problem file (problems/feet/*.toml)")
    p.add_argument("--rollover", required=True, metavar="TRIAL|GAIT",
                   help="a measured trial (roll-over points and forces) or a walker problem file (.toml: its "
                        "gait's roll-over points and ground reactions)")
    p.add_argument("--mass", type=POSITIVE, default=None, metavar="KG", help="body mass, with a measured trial")
    p.add_argument("--stance", type=integer(0), default=0, help="which complete stance of the trial (default 0)")
    p.add_argument("--no-guidelines", action="store_true",
                   help="fit even if the pylon or the sole length break guidelines 2 and 3")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(run=cmd_fit_foot)


def cmd_rollover(args) -> int:
    from gaitopt.base.files import write_text
    from gaitopt.prosthesis.gait_data import TrialSettings
    from gaitopt.prosthesis.rollover_fit import FitKind, measure_rollover

    plot = figure_file(args.plot)
    foot_table = output_file(args.foot_table, "--foot-table", (".toml",))
    settings = TrialSettings(filter_cutoff=args.filter, min_load=args.min_load,
                             shape_end=ShapeEnd(args.shape_end), plate_height=args.plate_height)
    try:
        measured = measure_rollover(args.trial, args.mass, settings)
    except KeyboardInterrupt:
        raise Interrupted("nothing was written") from None
    if not measured.stances:
        raise Failure(f"{args.trial}: no complete stance phase with a roll-over shape")
    if plot:
        from gaitopt.plots.prosthesis import rollover_figure

        rollover_figure(measured, plot)
    if foot_table:
        write_text(foot_table, measured.fit(FitKind(args.kind)).toml(args.table))
    if args.json:
        print_json(measured.to_dict())
        return 0
    print(f"{measured.source}: {len(measured.stances)} complete stance phases, body mass {args.mass:g} kg")
    for r in measured.stances:
        print(f"  stance {r.stance.time_start:.3f}-{r.stance.time_stop:.3f} s: {len(r.x)} samples "
              f"({r.missing} missing), roll-over shape from {int(r.in_shape.sum())}, x "
              f"{r.shape_x.min() * 100:.1f} to {r.shape_x.max() * 100:.1f} cm, peak vertical force "
              f"{r.force[:, 1].max() / r.body_weight:.2f} body weights")
    print(f"effective radius (best circle, centre free): {measured.effective_radius * 100:.2f} cm, "
          f"RMS {measured.circle['rms'] * 1000:.2f} mm")
    for fit in measured.fits:
        values = ", ".join(f"{k} = {v:.4g}" for k, v in fit.foot.items() if k != "kind")
        state = "" if fit.success else f" (NOT converged: {fit.message})"
        print(f"  {fit.kind.value}: {values}; depth {fit.depth * 100:.2f} cm, RMS {fit.rms * 1000:.2f} mm, "
              f"effective radius {fit.effective_radius * 100:.1f} cm{state}")
    for path, what in ((plot, "figure"), (foot_table, "foot table")):
        if path:
            print(f"{what} written to {path}")
    return 0


def cmd_fit_foot(args) -> int:
    """Fit a keel's stiffness profile to a roll-over shape under its ground reactions."""
    from gaitopt.periodic.orbit import solve
    from gaitopt.prosthesis.foot_fit import (
        cases_from_gait,
        cases_from_measurement,
        design_foot,
    )
    from gaitopt.prosthesis.keel import load_keel
    from gaitopt.prosthesis.reactions import step_reactions
    from gaitopt.prosthesis.rollover_fit import measure_rollover

    foot = load_keel(args.problem)
    source = Path(args.rollover)
    try:
        if source.suffix == ".toml":   # a walker: its gait's roll-over points and ground reactions
            gait = solve(load(source))
            if not gait.converged:
                raise Failure(f"no gait of {source} to take the loads from: {gait.reason}")
            cases = cases_from_gait(step_reactions(gait), foot.keel)
        else:                          # a measured trial
            if args.mass is None:
                raise UsageError("--mass KG is needed with a measured trial")
            measured = measure_rollover(source, args.mass)
            if args.stance >= len(measured.stances):
                raise UsageError(f"--stance {args.stance}: the trial has {len(measured.stances)} complete "
                                 f"stance phases (0 to {len(measured.stances) - 1})")
            cases = cases_from_measurement(measured.stances[args.stance])
        design = design_foot(foot, cases, check=not args.no_guidelines)
    except KeyboardInterrupt:
        raise Interrupted("nothing was written") from None
    if args.json:
        print_json(design.to_dict())
    else:
        g = design.guidelines
        print(f"{design.name}: {len(cases)} load cases; pylon {g.pylon_offset * 100:+.1f} cm from the zero-slope "
              f"point, sole {g.sole_length * 100:.1f} cm, roll-over shape {g.rollover_length * 100:.1f} cm")
        for stage in design.stages:
            print(f"  {stage.name}: RMS {stage.rms * 1000:.2f} mm, mass {stage.mass:.3f} kg ({stage.status}); "
                  + ", ".join(f"{k}: {v}" for k, v in stage.materials.items()))
    failed = [s for s in design.stages if s.status not in ("forward solve", "Solve_Succeeded")]
    for stage in failed[1:]:
        print(f"gaitopt: the {stage.name} fit did not converge ({stage.status}): its design is not an answer",
              file=sys.stderr)
    if failed:
        raise Failure(f"the {failed[0].name} fit did not converge ({failed[0].status}): its design is not an answer")
    return 0
