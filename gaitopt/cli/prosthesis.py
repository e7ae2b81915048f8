"""The prosthetic foot: rollover (roll-over shapes from measured gait) and fit-foot
(the keel) (docs/reference/commands.md)."""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

import numpy as np

from gaitopt.cli.common import (
    POSITIVE,
    Failure,
    Interrupted,
    UsageError,
    add_quiet,
    counted,
    distinct_files,
    figure_file,
    integer,
    number,
    output_file,
    print_json,
    task_progress,
    warn_about,
)
from gaitopt.model.keys import ProblemError
from gaitopt.model.problem import from_dict, load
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
    p.add_argument("--plot", metavar="FILE", help="write the shape, the fits and the forces to FILE "
                   "(PNG (300 dpi), PDF or SVG by the file's suffix)")
    p.add_argument("--foot-table", metavar="FILE", help="write the --kind fit as a problem file's foot table "
                   "(.toml)")
    p.add_argument("--kind", choices=["arc", "parabola", "rollover"], default="parabola",
                   help="the fit written by --foot-table (default parabola)")
    p.add_argument("--table", default="leg.foot", help="the table name written (default leg.foot)")
    p.add_argument("--problem", metavar="FILE", help="write a walker problem file (.toml) whose feet are the "
                   "--kind fit, for `gaitopt solve FILE`")
    p.add_argument("--walker", metavar="PROBLEM", default=None,
                   help="the walker of --problem (a problem file or a shipped name; default: the trial's subject, "
                        "a person of --mass interpolated in thesis Table 4.1 with identical legs on a 2 deg slope)")
    p.add_argument("--leg", metavar="NAME", default=None,
                   help="with a --walker of two different legs, the leg whose foot is the fit")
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
    p.add_argument("--out", metavar="FILE", help="write the final design as a foot file (.toml) that fit-foot "
                   "and load_keel read: the same geometry, its catalogue materials and element thicknesses")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    add_quiet(p)
    p.set_defaults(run=cmd_fit_foot)


SUBJECT_SLOPE_DEG = 2.0
"""The slope of the default --walker: the thesis' Table 5.3 able walker's (problems/able_72kg.toml)."""


def default_walker(args) -> tuple[dict, None, str]:
    """The walker a roll-over fit is put on without --walker: a person of --mass
    interpolated in thesis Table 4.1 (`rollover_walker`'s form)."""
    raw = {"name": f"Walker on the roll-over shape of {Path(args.trial).name}", "slope_deg": SUBJECT_SLOPE_DEG,
           "person": {"interpolate": "table_4_1", "mass": args.mass}, "leg": {}}
    return raw, None, f"a {args.mass:g} kg person of thesis Table 4.1 (interpolated)"


def rollover_walker(args) -> tuple[dict, str | None, str]:
    """The tables of the --problem walker, the leg whose foot is replaced (None: both) and
    what the walker is, from --walker, --leg and --mass; refused before any work."""
    if args.walker is None:
        if args.leg is not None:
            raise UsageError("--leg: the default walker has identical legs; give --walker with two legs")
        raw, leg, who = default_walker(args)
        try:       # the person must be one of the table's: said now, before any file is written
            from_dict(raw, source=f"--problem {args.problem}")
        except ProblemError as error:
            raise UsageError(f"{error}; the walker of --problem is by default a person of --mass interpolated in "
                             "thesis Table 4.1: give --walker PROBLEM (a problem file or a shipped name) to put "
                             "the fit on another person") from None
        return raw, leg, who
    walker = warn_about(load(args.walker))
    raw = walker.raw
    legs = list(raw.get("legs", {}))
    if "leg" in raw and args.leg is not None:
        raise UsageError(f"--leg {args.leg}: {args.walker} has identical legs ([leg]); give no --leg")
    if legs and args.leg not in legs:
        given = "--leg:" if args.leg is None else f"--leg {args.leg}: not a leg of {args.walker};"
        raise UsageError(f"{given} {args.walker} has two legs ({', '.join(legs)}); name the one whose foot is the fit")
    return raw, args.leg, f"{walker.name} ({walker.source})"


TABLE_NAME = re.compile(r"[A-Za-z0-9_-]+(\.[A-Za-z0-9_-]+)*")
"""A TOML table name of bare keys, such as legs.prosthetic.foot."""
FOOT_TABLE = re.compile(r"legs\.[A-Za-z0-9_-]+\.foot")
"""A foot table of a two-leg problem file (`--table`); leg.foot is the other."""


def cmd_rollover(args) -> int:
    from gaitopt.base.files import write_text
    from gaitopt.prosthesis.foot_file import walker_toml
    from gaitopt.prosthesis.gait_data import TrialSettings
    from gaitopt.prosthesis.rollover_fit import FitKind, measure_rollover

    if not (TABLE_NAME.fullmatch(args.table) and (args.table == "leg.foot" or FOOT_TABLE.fullmatch(args.table))):
        raise UsageError(f"--table {args.table!r}: the name of a problem file's foot table, leg.foot or "
                         "legs.NAME.foot (NAME of letters, digits, _ and -), such as legs.prosthetic.foot")
    # Options for files not asked for would change nothing (an outside trial: they were ignored).
    for option, value, default, given, files in (
            ("--walker", args.walker, None, args.problem, "--problem FILE"),
            ("--leg", args.leg, None, args.problem, "--problem FILE"),
            ("--table", args.table, "leg.foot", args.foot_table, "--foot-table FILE"),
            ("--kind", args.kind, "parabola", args.foot_table or args.problem, "--foot-table FILE or --problem FILE")):
        if value != default and not given:
            raise UsageError(f"{option} sets what {files} writes: give {files} too")
    plot = figure_file(args.plot)
    foot_table = output_file(args.foot_table, "--foot-table", (".toml",))
    problem_file = output_file(args.problem, "--problem", (".toml",))
    distinct_files(("the trial", args.trial), ("--foot-table", foot_table), ("--problem", problem_file),
                   ("--plot", plot))
    walker = rollover_walker(args) if problem_file else None
    settings = TrialSettings(filter_cutoff=args.filter, min_load=args.min_load,
                             shape_end=ShapeEnd(args.shape_end), plate_height=args.plate_height)
    try:
        measured = measure_rollover(args.trial, args.mass, settings)
    except KeyboardInterrupt:
        raise Interrupted("nothing was written") from None
    if not measured.stances:
        raise Failure(f"{args.trial}: no complete stance phase with a roll-over shape")
    fit = measured.fit(FitKind(args.kind))
    if (foot_table or problem_file) and not fit.success:
        raise Failure(f"the {args.kind} fit to the roll-over shape of {args.trial} did not converge "
                      f"({fit.message}): nothing was written")
    if foot_table or problem_file:
        # The walker on the fit must load (a negative hindfoot arc, say, does not): refused here, before
        # anything is written, and said of the fit, not of a file the user wrote.
        raw, leg, who = walker or default_walker(args)
        text = walker_toml(raw, fit.foot, leg, f"{who}, on the {args.kind} fit to the roll-over shape of "
                           f"{args.trial}\n(RMS {fit.rms * 1e3:.2f} mm); written by gaitopt rollover.")
        try:
            from_dict(tomllib.loads(text), source=str(problem_file))
        except ProblemError as error:
            raise Failure(f"the {args.kind} fit to the roll-over shape of {args.trial} is no foot gaitopt can "
                          f"walk on: {error.reason}; nothing was written (another --kind, --min-load or "
                          "--shape-end may give one)") from None
    written = []
    if plot:
        from gaitopt.plots.prosthesis import rollover_figure

        rollover_figure(measured, plot)
        written.append((plot, "the roll-over shapes, the fits and the forces"))
    if foot_table:
        write_text(foot_table, fit.toml(args.table))
        written.append((foot_table, f"the {args.kind} fit as a [{args.table}] table"))
    if problem_file:
        write_text(problem_file, text)
        written.append((problem_file, f"a walker on the {args.kind} fit (gaitopt solve {problem_file})"))
    for line in measured.warnings():
        print(f"gaitopt: warning: {line}", file=sys.stderr)
    if args.json:
        print_json({**measured.to_dict(), "warnings": measured.warnings(),
                    "written": [str(path) for path, _ in written]})
        return 0
    print(f"{measured.source}: {counted(len(measured.stances), 'complete stance phase')}, body mass {args.mass:g} kg")
    for r in measured.stances:
        print(f"  stance {r.stance.time_start:.3f}-{r.stance.time_stop:.3f} s: {len(r.x)} samples "
              f"({r.missing} missing), roll-over shape from {int(r.in_shape.sum())}, x "
              f"{r.shape_x.min() * 100:.1f} to {r.shape_x.max() * 100:.1f} cm, peak vertical force "
              f"{r.force[:, 1].max() / r.body_weight:.2f} body weights")
    print(f"effective radius (best circle, centre free): {measured.effective_radius * 100:.2f} cm, "
          f"RMS {measured.circle['rms'] * 1000:.2f} mm")
    for each in measured.fits:
        values = ", ".join(f"{k} = {v:.4g}" for k, v in each.foot.items() if k != "kind")
        state = "" if each.success else f" (NOT converged: {each.message})"
        print(f"  {each.kind.value}: {values}; depth {each.depth * 100:.2f} cm, RMS {each.rms * 1000:.2f} mm, "
              f"effective radius {each.effective_radius * 100:.1f} cm{state}")
    for path, what in written:
        print(f"wrote {path}: {what}")
    return 0


def cmd_fit_foot(args) -> int:
    """Fit a keel's stiffness profile to a roll-over shape under its ground reactions."""
    from gaitopt.base import interrupts
    from gaitopt.base.files import write_text
    from gaitopt.model.shipped import resolve
    from gaitopt.periodic.orbit import solve
    from gaitopt.prosthesis.foot_file import fitted_foot_toml
    from gaitopt.prosthesis.foot_fit import (
        cases_from_gait,
        cases_from_measurement,
        design_foot,
        design_stage_count,
        guidelines,
    )
    from gaitopt.prosthesis.keel import load_keel
    from gaitopt.prosthesis.keel_statics import KeelEquilibriumError
    from gaitopt.prosthesis.reactions import step_reactions
    from gaitopt.prosthesis.rollover_fit import measure_rollover

    out = output_file(args.out, "--out", (".toml",))
    distinct_files(("the keel problem", resolve(args.problem)), ("the roll-over source", resolve(args.rollover)),
                   ("--out", out))
    foot = load_keel(args.problem)
    source = resolve(args.rollover)     # a shipped walker by name too ("amputee_mid")
    walker = source.suffix == ".toml"   # a walker: its gait's roll-over points and ground reactions
    if source.suffix == ".json":
        raise UsageError(f"--rollover {source}: a saved result; give a measured trial or a walker's problem file "
                         "(.toml), whose gait fit-foot solves")
    if not walker and args.mass is None:
        raise UsageError("--mass KG is needed with a measured trial")
    bar, close = task_progress(not args.quiet, design_stage_count(foot) + 1, "stages", "fit-foot")

    def progress(what: str) -> None:   # after each stage: the bar, and a Ctrl-C taken here
        interrupts.check()
        if bar:
            bar(what)
    try:
        if walker:
            gait = solve(load(source))
            if not gait.converged:
                raise Failure(f"no gait of {source} to take the loads from: {gait.reason}")
            cases = cases_from_gait(step_reactions(gait), foot.keel)
        else:                          # a measured trial
            measured = measure_rollover(source, args.mass)
            if args.stance >= len(measured.stances):
                raise UsageError(f"--stance {args.stance}: the trial has {len(measured.stances)} complete "
                                 f"stance phases (0 to {len(measured.stances) - 1})")
            cases = cases_from_measurement(measured.stances[args.stance])
        progress("load cases")
        try:
            broken = guidelines(foot.keel, cases).problems()
        except ValueError as error:
            raise UsageError(f"{source}: {error}") from None
        if broken and not args.no_guidelines:
            raise UsageError(f"{foot.source}: " + "; ".join(broken) + " (--no-guidelines fits it anyway)")
        design = design_foot(foot, cases, check=False, progress=progress)
        interrupts.check()             # the last moment at which nothing is written
    except KeyboardInterrupt:
        raise Interrupted("nothing was written") from None
    except KeelEquilibriumError as error:
        raise Failure(f"{foot.source}: {error}; nothing was written") from None
    finally:
        close()
    failed = [s for s in design.stages if s.status not in ("forward solve", "Solve_Succeeded")]
    if out and not failed:
        write_text(out, fitted_foot_toml(foot, design))
    if args.json:
        print_json(design.to_dict())
    else:
        report_design(foot, design, len(cases), out if not failed else None)
    for stage in failed[1:]:
        print(f"gaitopt: the {stage.name} fit did not converge ({stage.status}): its design is not an answer",
              file=sys.stderr)
    if failed:
        kept = f"; {out} was not written" if out else ""
        raise Failure(f"the {failed[0].name} fit did not converge ({failed[0].status}): its design is not an "
                      f"answer{kept}")
    return 0


def report_design(foot, design, cases: int, out) -> None:
    """Each stage: its fit, and per part its material, Young's modulus (GPa) and thickness
    (mm: every element's where the stage fitted them); fitted values at a bound flagged."""
    g = design.guidelines
    print(f"{design.name}: {cases} load cases; pylon {g.pylon_offset * 1e3:+.1f} mm from the zero-slope "
          f"point, sole {g.sole_length * 100:.1f} cm, roll-over shape {g.rollover_length * 100:.1f} cm")
    keel = foot.keel
    initial = design.stages[0]
    width = max(len(part.name) for part in keel.parts)
    for stage in design.stages:
        print(f"  {stage.name}: RMS {stage.rms * 1e3:.2f} mm, mass {stage.mass:.3f} kg ({stage.status})")
        for k, part in enumerate(keel.parts):
            material = stage.materials[part.name]
            material = "fitted" if material.startswith("fitted") else material
            h = stage.thickness[keel.part_elements[k]] * 1e3
            fitted = not np.allclose(h, initial.thickness[keel.part_elements[k]] * 1e3, rtol=0, atol=1e-9)
            if fitted:
                thickness = "thickness fitted " + " ".join(f"{v:.2f}" for v in h) + " mm"
            elif np.ptp(h) > 1e-9:
                thickness = f"thickness {h[0]:.2f} to {h[-1]:.2f} mm"
            else:
                thickness = f"thickness {h[0]:.2f} mm"
            print(f"    {part.name:<{width}}  {stage.moduli[k] / 1e9:7.3g} GPa  {material}; {thickness}")
        for hit in stage.at_bounds:
            print(f"    AT A BOUND: {hit.describe()}")
    if out:
        print(f"foot written to {out}")
