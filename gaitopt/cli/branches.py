"""Commands over a parameter: continue (pseudo-arclength continuation, also from a
saved gait or a labelled point of a saved branch) and orbit-diagram
(docs/reference/commands.md)."""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from gaitopt.base.tables import write_csv
from gaitopt.cli.common import (
    Failure,
    Interrupted,
    UsageError,
    add_problem,
    add_quiet,
    counted,
    figure_file,
    integer,
    load_problem,
    number,
    output_file,
    points_kept,
    print_json,
    progress_bar,
)
from gaitopt.continuation.branch import Branch, BranchEnd, ContinuationSettings
from gaitopt.continuation.gaits import continue_gait
from gaitopt.continuation.judging import judge_branches
from gaitopt.continuation.orbit_diagram import orbit_diagram_rows
from gaitopt.continuation.parameters import continuation_parameter, refused_value
from gaitopt.continuation.restart import continue_from, restart
from gaitopt.continuation.saved import (
    load_result,
    problem_difference,
    saved_words,
)
from gaitopt.model.key_paths import differing_keys
from gaitopt.periodic.gait import Gait
from gaitopt.periodic.settings import MAX_PERIOD, OrbitSettings


def judge_count(text: str) -> int | None:
    """--judge: a count >= 0, or 'all' (None)."""
    if text == "all":
        return None
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}': a number of points, or 'all'") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} must be >= 0 (or 'all')")
    return value


def register(sub) -> None:
    p = sub.add_parser("continue", help="follow a gait in a parameter (pseudo-arclength continuation)")
    p.add_argument("problem", nargs="?", default=None,
                   help="problem file (TOML), or a shipped problem's name (e.g. goswami); with --restart, "
                   "taken from the saved branch")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a problem key, e.g. slope_deg=4 or leg.foot.gain=1.2 (repeatable)")
    p.add_argument("--param", metavar="KEY",
                   help="any numeric problem key, named as the file names it (slope_deg, leg.inertia, "
                   "legs.prosthetic.foot.gain, legs.prosthetic.prosthesis_mass, person.mass, person.height, ...; "
                   "the walker is re-derived at each point) or mass_ratio, length_ratio, rollover_length "
                   "(with --restart: the saved branch's by default)")
    p.add_argument("--from", dest="start", type=number(), default=None,
                   help="start value (the gait the walker walks there, or --period's; with --start GAIT.json: the "
                   "saved gait's value, which it must equal if given; with a saved powered gait: the first "
                   "target value, the saved one by default)")
    p.add_argument("--to", dest="stop", type=number(), required=True, help="end value")
    saved = p.add_mutually_exclusive_group()
    saved.add_argument("--start", dest="start_gait", metavar="GAIT.json",
                       help="start from this saved gait (solve --json, Gait.save) instead of solving; it must be "
                       "a gait of PROBLEM at --from; or from a saved powered gait (optimize --save), followed "
                       "in a target (see --points)")
    saved.add_argument("--restart", metavar="BRANCH.json",
                       help="restart from a point of this saved branch (continue --json, Branch.save), named by "
                       "--point")
    p.add_argument("--point", metavar="LABEL",
                   help="with --restart: a special point's tag (PD1, F1, NS1, EP1, ...: at a period doubling, or "
                   "the period limit PL met at one, the period-doubled branch is followed) or BRANCH:INDEX (1:12, "
                   "the index from 0); the restarted branch keeps the saved file's name (1.1 from PD1 on branch "
                   "1) and its tags number on after the file's (PD2 after PD1)")
    p.add_argument("--period", type=integer(1, MAX_PERIOD), default=None,
                   help="start on the gait of K steps (default: the gait the walker walks at --from)")
    p.add_argument("--points", type=integer(2, 200), default=None, metavar="N",
                   help="with --start POWERED.json (a saved optimize result): the optimised points, both ends "
                   "included (default 11); the optimum is followed in a target (--param speed, step_length or "
                   "step_period) from its saved value (or --from) to --to")
    p.add_argument("--no-switch", action="store_true", help="do not switch onto period-doubled branches")
    p.add_argument("--max-period", type=integer(1, MAX_PERIOD), default=8,
                   help=f"stop switching beyond this period, up to {MAX_PERIOD} (default 8)")
    p.add_argument("--max-points", type=integer(1), default=500, help="points per branch (default 500)")
    p.add_argument("--step", type=number(1e-6, 1.0), default=0.01,
                   help="initial arclength step as a fraction of the range, 1e-6 to 1 (default 0.01)")
    p.add_argument("--judge", type=judge_count, default=3, metavar="N|all",
                   help="stable points per stretch of stable points judged against the walk from their "
                   "default start (its ends and evenly spaced ones; 0: none; default 3)")
    p.add_argument("--json", action="store_true",
                   help="print the branches as JSON: the saved form that --restart reads (with --csv too)")
    p.add_argument("--csv", metavar="FILE", help="write FILE (.csv): one row per point and step, with state0 "
                   "and the versions (columns and units: docs/problem-files.md); with --json as well")
    p.add_argument("--plot", metavar="FILE", help="write the bifurcation diagram (step period; PNG (300 dpi), PDF or SVG by the file's suffix)")
    add_quiet(p)
    p.set_defaults(run=cmd_continue)

    p = sub.add_parser("orbit-diagram", help="brute-force bifurcation diagram by simulation")
    add_problem(p)
    p.add_argument("--param", required=True, metavar="KEY",
                   help="the problem key varied (e.g. slope_deg; `gaitopt keys` lists them)")
    p.add_argument("--from", dest="start", type=number(), required=True, help="the first value of KEY")
    p.add_argument("--to", dest="stop", type=number(), required=True, help="the last value of KEY")
    p.add_argument("--points", type=integer(2), default=50, help="parameter values (default 50)")
    p.add_argument("--transient", type=integer(0), default=200, help="steps discarded at each value (default 200)")
    p.add_argument("--record", type=integer(1), default=16, help="steps recorded at each value (default 16)")
    p.add_argument("--csv", metavar="FILE", help="write the rows to FILE (.csv)")
    p.add_argument("--plot", metavar="FILE", help="write the diagram (PNG (300 dpi), PDF or SVG by the file's "
                   "suffix); the rows are then not printed (--csv or --json keeps them)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    add_quiet(p)
    p.set_defaults(run=cmd_orbit_diagram)


# ---------------------------------------------------------------------------

def _walked_summary(branch: Branch, parameter: str) -> str | None:
    """'walked at 3 of 3 judged stable points; not at ...' for a branch, or None."""
    judged = [p for p in branch.points if p.gait.stable and p.gait.walked is not None]
    stable = sum(p.gait.stable for p in branch.points)
    if not judged:
        # (a branch without a stable point said nothing of stability: an outside trial)
        return f"{counted(stable, 'stable point')}, none judged against the walk" if stable else "no stable point"
    walked = [p for p in judged if p.gait.walked]
    text = f"the walker walks it at {len(walked)} of {len(judged)} judged stable points"
    if len(judged) < stable:
        text += f" (of {stable} stable; --judge all judges every one)"
    missed = [p for p in judged if not p.gait.walked]
    if missed:
        text += "; not at " + ", ".join(f"{parameter} = {p.parameter:.6g} ({p.gait.attractor.sentence()})"
                                        for p in missed[:3]) + (" ..." if len(missed) > 3 else "")
    return text


def check_range(problem, name: str, ends: dict) -> None:
    """Both ends of the range are values the problem file can take (checked before any work)."""
    parameter = continuation_parameter(problem, name)   # an unknown parameter first
    for option, value in ends.items():
        refused = refused_value(parameter, problem, value)
        if refused:
            raise UsageError(f"{option} {value:g}: {refused}")


def human_range_left(problem, name: str, root: Branch) -> str | None:
    """Where a branch in a [person]'s key leaves human ranges that its start is within
    (`Problem.implausible`), in words; None if it does not.  Walkers past it still solve,
    but a person there is not a person (an outside trial: a branch to a height of 2.6 m
    said nothing)."""
    if problem.person is None:
        return None
    parameter = continuation_parameter(problem, name)
    for branch in root.all_branches():
        for point in branch.points:
            new = [what for what in parameter.problem_at(problem, point.parameter).implausible
                   if what not in problem.implausible]
            if new:
                where = "" if branch is root else f" (branch {branch.name})"
                return (f"the branch leaves human ranges from its point at {name} = {point.parameter:.6g}{where}: "
                        + "; ".join(new) + " (the walkers beyond solve all the same)")
    return None


def cmd_continue(args) -> int:
    csv_path = output_file(args.csv, "--csv", (".csv",))
    plot = figure_file(args.plot)
    saved = None
    if args.start_gait is not None:
        import gaitopt.powered.saved  # noqa: F401  (registers the saved powered gait with load_result)
        from gaitopt.powered.result import PoweredGait

        saved = load_result(args.start_gait)
        if isinstance(saved, PoweredGait):
            from gaitopt.cli.powered import continue_saved

            return continue_saved(saved, args, csv_path)
    if args.points is not None:
        raise UsageError("--points: the optimised points of a saved powered gait's continuation (--start "
                         "POWERED.json); pseudo-arclength continuation chooses its own (--step, --max-points)")
    problem, start = _continue_inputs(args, saved)
    # A saved gait's value may come back from radians in its last bit (3.0000000000000004 deg).
    if math.isclose(args.start, args.stop, rel_tol=1e-12, abs_tol=1e-12):
        where = (f"the restart's point {args.point} is at {args.param} = {args.start:g}" if args.restart
                 else f"--from {args.start:g}")
        raise UsageError(f"{where}, --to {args.stop:g}: the range is empty")
    check_range(problem, args.param, {"--from": args.start, "--to": args.stop})
    root, interrupted = _follow_branches(problem, args, start)
    if csv_path:
        root.to_long_csv(csv_path)
    if args.json:   # the saved form, byte for byte what Branch.save writes
        root.interrupted = interrupted
        sys.stdout.write(root.to_json())
    else:
        _print_branches(root, args.param)
        if csv_path:
            print(f"points written to {csv_path}")
    if plot and root.points:
        from gaitopt.plots.branches import branch_figure

        branch_figure(root, args.param, plot)
        if not args.json:
            print(f"diagram written to {plot}")
    if (leaving := human_range_left(problem, args.param, root)) is not None:
        print(f"gaitopt: warning: {leaving}", file=sys.stderr)
    if interrupted:
        raise points_kept((csv_path, plot), args.json, "the branches computed so far are summarised above; their "
                          "points were not saved")
    for child in root.all_branches()[1:]:
        if child.end is not None and child.end.failed:
            print(f"gaitopt: warning: branch {child.name} (period {child.period}) ended in a {child.end.value}: "
                  f"{child.end_reason}; the branches before it stand", file=sys.stderr)
    if root.end is not None and root.end.failed:
        raise Failure(f"{problem.name}: the main branch ended in a {root.end.value} at {args.param} = "
                      f"{root.points[-1].parameter:.8g}: {root.end_reason}")
    if len(root.points) == 1 and root.end is BranchEnd.STOPPED:   # stopped at its start (lift-off, friction)
        raise Failure(f"{problem.name}: no branch from {args.param} = {root.points[0].parameter:.8g}: "
                      f"{root.end_reason}")
    return 0


def _continue_inputs(args, saved_start=None):
    """The problem and the start of `continue` (None: solve at --from; a Gait; or
    (saved branch, point)), with --param and --from filled in from a saved file."""
    if args.point is not None and args.restart is None:
        raise UsageError("--point names a point of a saved branch: give --restart BRANCH.json too")
    if args.restart is not None:
        if args.point is None:
            raise UsageError("--restart: name the point to restart from with --point (PD1, F1, ... or BRANCH:INDEX)")
        if args.set and args.problem is None:
            raise UsageError("--set changes PROBLEM: with --restart alone the problem is the saved branch's")
        if args.period is not None:
            raise UsageError("--period: a restart goes on with the period of its point (doubled at a PD)")
        saved = load_result(args.restart)
        if not isinstance(saved, Branch):
            start = " (start from it with --start)" if isinstance(saved, Gait) else ""
            raise UsageError(f"--restart {args.restart}: {saved_words(saved)}, not a branch{start}")
        if not saved.points:
            raise UsageError(f"--restart {args.restart}: the saved branch has no points")
        _, point, _ = saved.point_at(args.point)
        base = saved.points[0].gait.problem
        if args.param is None:
            args.param = saved.parameter
        fixed = [text for text in args.set or [] if text.partition("=")[0].strip() in (saved.parameter, args.param)]
        if fixed:   # it would be ignored: the point's own value is the start
            raise UsageError(f"--set {fixed[0]}: a restart starts at its point's {saved.parameter}; leave it out")
        if args.problem is not None:
            _same_problem(load_problem(args), base, saved.parameter, args.restart)
        if args.start is not None:
            raise UsageError("--restart starts at its --point: leave out --from")
        problem = base if args.param == saved.parameter else point.gait.problem
        args.start = continuation_parameter(problem, args.param).value(point.gait.problem)
        return problem, (saved, args.point)
    if saved_start is not None and not isinstance(saved_start, Gait):
        _saved_start(args, None, saved_start)   # refused: not a gait
    if args.problem is None and saved_start is None:
        raise UsageError("the problem is missing: give PROBLEM (or --start GAIT.json, or --restart BRANCH.json)")
    if args.param is None:
        raise UsageError("--param KEY is required")
    if args.problem is None:   # the saved gait's own problem
        if args.set:
            raise UsageError("--set changes PROBLEM: with --start alone the problem is the saved gait's")
        problem = saved_start.problem
        return problem, _saved_start(args, problem, saved_start)
    problem = load_problem(args)
    if args.start_gait is None:
        continuation_parameter(problem, args.param)   # an unknown --param before a missing --from
        if args.start is None:
            raise UsageError("--from is required (or --start GAIT.json, or --restart BRANCH.json --point LABEL)")
        return problem, None
    return problem, _saved_start(args, problem, saved_start)


def _saved_start(args, problem, gait) -> Gait:
    """The saved gait of --start (loaded), checked to be a gait of PROBLEM at --from."""
    if not isinstance(gait, Gait):
        restart = (" (restart from one of its points with --restart and --point)" if isinstance(gait, Branch)
                   else "")
        raise UsageError(f"--start {args.start_gait}: {saved_words(gait)}, not a gait{restart}")
    parameter = continuation_parameter(problem, args.param)
    value = parameter.value(gait.problem)
    fixed = [text for text in args.set or [] if text.partition("=")[0].strip() == args.param]
    if fixed:   # it would be ignored: the saved gait's own value is the start
        raise UsageError(f"--set {fixed[0]}: a continuation from --start starts at its gait's {args.param} "
                         f"({value:.10g}); leave it out")
    if args.start is not None and not math.isclose(value, args.start, rel_tol=1e-9, abs_tol=1e-12):
        raise UsageError(f"--start {args.start_gait}: the gait is at {args.param} = {value:.10g}, not --from "
                         f"{args.start:g}")
    _same_problem(problem, gait.problem, args.param, args.start_gait)
    if args.period is not None and args.period != gait.period:
        raise UsageError(f"--start {args.start_gait}: a period-{gait.period} gait, not --period {args.period}")
    args.start = value
    return gait


def _same_problem(given, saved, key: str, path: str) -> None:
    """Refuse a saved result of another problem than PROBLEM (the continued key aside)."""
    parameter = continuation_parameter(given, key)
    value = parameter.value(saved)
    at_value = parameter.problem_at(given, value)
    difference = problem_difference(saved, at_value)
    if difference:
        # In the file's keys where the tables show it (slope_deg, person.height), else the walker's field.
        keys = [k for k in differing_keys(saved.raw, at_value.raw) if not k.startswith(f"{key} =")]
        shown = "; ".join(keys[:3]) + ("; ..." if len(keys) > 3 else "") if keys else difference
        raise UsageError(f"{path}: saved for another problem than {given.source or given.name}, beyond {key} "
                         f"({shown}, saved against given)")


def _follow_branches(problem, args, start=None):
    """The branches from the command's options, with a progress bar, and whether Ctrl-C
    cut them short (the branches so far are kept)."""
    settings = ContinuationSettings(switch_branches=not args.no_switch, max_period=args.max_period,
                                    max_points=args.max_points, step=min(args.step, 0.05),
                                    max_step=max(args.step, 0.05))
    bar = progress_bar(not (args.json or args.quiet), unit=" points")
    holder: dict = {}

    def on_point(branch, point):
        holder.setdefault("root", branch)
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"branch {branch.name}, period {branch.period}, {args.param} = {point.parameter:.6g}")

    def judged(done, total):
        if bar is not None:
            bar.set_postfix_str(f"judging stable points against the walk: {done}/{total}")

    interrupted, root = False, None
    try:
        if isinstance(start, Gait):
            root = continue_from(start, args.param, args.stop, settings, on_point=on_point, base=problem)
        elif start is not None:
            root = restart(start[0], start[1], args.stop, args.param, settings, on_point=on_point)
        else:
            root = continue_gait(problem, args.param, args.start, args.stop, settings,
                                 OrbitSettings(period=args.period), on_point)
            root.settings = settings
        if args.judge != 0:
            if bar is not None:
                bar.set_postfix_str("judging stable points against the walk")
            judge_branches(root, args.judge, OrbitSettings(), judged)
    except KeyboardInterrupt:
        interrupted = True
        root = root or holder.get("root")
    finally:
        if bar is not None:
            bar.close()
    if root is None:
        raise Interrupted("before the first point: nothing was computed or written")
    return root, interrupted


def _print_branches(root, parameter: str) -> None:
    root.tags()   # PD1, F1, ...: the names --restart --point takes
    for b in root.all_branches():
        ending = b.end.value if b.end else "interrupted"
        if not b.points:    # switched onto, then interrupted before its first point
            print(f"branch {b.name}: period {b.period}, no points; ended: {ending}")
            continue
        values = [p.parameter for p in b.points]
        span = (f"{parameter} from {values[0]:.8g} round {min(values):.8g} to {max(values):.8g} and back"
                if b.end is BranchEnd.CLOSED else f"{parameter} from {values[0]:.8g} to {values[-1]:.8g}")
        print(f"branch {b.name}: period {b.period}, {counted(len(b.points), 'point')}, {span}; ended: {ending}"
              + (f" ({b.end_reason})" if b.end and b.end.failed else ""))
        for s in b.special:
            print(f"    {s.tag} {s.kind.value} at {parameter} = {s.parameter:.10g}: {s.label} [{s.action_text}]")
        walked = _walked_summary(b, parameter)
        if walked:
            print(f"    {walked}")


def cmd_orbit_diagram(args) -> int:
    csv_path = output_file(args.csv, "--csv", (".csv",))
    plot = figure_file(args.plot)
    problem = load_problem(args)
    if args.start == args.stop:
        raise UsageError(f"--from {args.start:g} --to {args.stop:g}: the range is empty")
    check_range(problem, args.param, {"--from": args.start, "--to": args.stop})
    values = np.linspace(args.start, args.stop, args.points)
    rows, interrupted = [], False
    bar = progress_bar(not (args.json or args.quiet), total=len(values), unit=" values")
    try:
        for value_rows in orbit_diagram_rows(problem, args.param, values, args.transient, args.record):
            rows += value_rows
            if bar is not None:
                bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
    if interrupted and not rows:
        raise Interrupted("before the first value: nothing was written")
    if csv_path:
        write_csv(csv_path, rows)
    if plot:
        from gaitopt.plots.branches import orbit_diagram_figure

        orbit_diagram_figure(rows, args.param, plot, name=problem.name)
    if args.json:
        print_json({"parameter": args.param, "interrupted": interrupted, "rows": rows})
    elif not (csv_path or plot):
        for row in rows:
            print(", ".join(f"{k} = {v}" for k, v in row.items()))
    else:   # the rows went into the files: say only what was written
        for path, what in ((csv_path, f"{len(rows)} rows"), (plot, "the orbit diagram")):
            if path:
                print(f"wrote {path}: {what}")
    if interrupted:
        done = len({row[args.param] for row in rows})
        where = " and ".join(str(p) for p in (csv_path, plot) if p) or "the output above"
        raise Interrupted(f"the first {done} of {len(values)} values are in {where}")
    return 0
