"""Commands over a parameter: continue (pseudo-arclength continuation) and orbit-
diagram (docs/reference/commands.md)."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from gaitopt.base.tables import write_csv
from gaitopt.cli.common import (
    MAX_PERIOD,
    Failure,
    Interrupted,
    UsageError,
    add_problem,
    figure_file,
    integer,
    load_problem,
    number,
    output_file,
    print_json,
    progress_bar,
)
from gaitopt.continuation.branch import Branch, ContinuationSettings
from gaitopt.continuation.gaits import continue_gait
from gaitopt.continuation.judging import judge_branches
from gaitopt.continuation.orbit_diagram import orbit_diagram_rows
from gaitopt.continuation.parameters import continuation_parameter
from gaitopt.model.keys import ProblemError
from gaitopt.periodic.settings import OrbitSettings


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
    add_problem(p)
    p.add_argument("--param", required=True, metavar="KEY",
                   help="any numeric problem key, named as the file names it (slope_deg, leg.inertia, "
                   "legs.prosthetic.foot.gain, legs.prosthetic.prosthesis_mass, person.mass, person.height, ...; "
                   "the walker is re-derived at each point) or mass_ratio, length_ratio, rollover_length")
    p.add_argument("--from", dest="start", type=number(), required=True,
                   help="start value (the gait the walker walks there, or --period's)")
    p.add_argument("--to", dest="stop", type=number(), required=True, help="end value")
    p.add_argument("--period", type=integer(1, MAX_PERIOD), default=None,
                   help="start on the gait of K steps (default: the gait the walker walks at --from)")
    p.add_argument("--no-switch", action="store_true", help="do not switch onto period-doubled branches")
    p.add_argument("--max-period", type=integer(1, MAX_PERIOD), default=8,
                   help=f"stop switching beyond this period, up to {MAX_PERIOD} (default 8)")
    p.add_argument("--max-points", type=integer(1), default=500, help="points per branch (default 500)")
    p.add_argument("--step", type=number(1e-6, 1.0), default=0.01,
                   help="initial arclength step as a fraction of the range, 1e-6 to 1 (default 0.01)")
    p.add_argument("--judge", type=judge_count, default=3, metavar="N|all",
                   help="stable points per stretch of stable points judged against the walk from their "
                   "default start (its ends and evenly spaced ones; 0: none; default 3)")
    output = p.add_mutually_exclusive_group()
    output.add_argument("--json", action="store_true", help="print the branches as JSON")
    output.add_argument("--csv", metavar="FILE", help="write every point to FILE (.csv)")
    p.add_argument("--plot", metavar="FILE", help="write the bifurcation diagram (step period; PNG, PDF or SVG)")
    p.set_defaults(run=cmd_continue)

    p = sub.add_parser("orbit-diagram", help="brute-force bifurcation diagram by simulation")
    add_problem(p)
    p.add_argument("--param", required=True, metavar="KEY")
    p.add_argument("--from", dest="start", type=number(), required=True)
    p.add_argument("--to", dest="stop", type=number(), required=True)
    p.add_argument("--points", type=integer(2), default=50, help="parameter values (default 50)")
    p.add_argument("--transient", type=integer(0), default=200, help="steps discarded at each value (default 200)")
    p.add_argument("--record", type=integer(1), default=16, help="steps recorded at each value (default 16)")
    p.add_argument("--csv", metavar="FILE", help="write the rows to FILE (.csv)")
    p.add_argument("--plot", metavar="FILE", help="write the diagram (PNG, PDF or SVG)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(run=cmd_orbit_diagram)


# ---------------------------------------------------------------------------

def _walked_summary(branch: Branch, parameter: str) -> str | None:
    """'walked at 3 of 3 judged stable points; not at ...' for a branch, or None."""
    judged = [p for p in branch.points if p.gait.stable and p.gait.walked is not None]
    stable = sum(p.gait.stable for p in branch.points)
    if not judged:
        return f"{stable} stable points, none judged against the walk" if stable else None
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
    parameter = continuation_parameter(problem, name)
    for option, value in ends.items():
        try:
            parameter.problem_at(problem, value)
        except ProblemError as error:
            raise UsageError(f"{option} {value:g}: {error.reason}") from None


def cmd_continue(args) -> int:
    csv_path = output_file(args.csv, "--csv", (".csv",))
    plot = figure_file(args.plot)
    if args.start == args.stop:
        raise UsageError(f"--from {args.start:g} --to {args.stop:g}: the range is empty")
    problem = load_problem(args)
    check_range(problem, args.param, {"--from": args.start, "--to": args.stop})
    root, interrupted = _follow_branches(problem, args)
    if csv_path:
        write_csv(csv_path, root.to_rows())
    if args.json:
        print_json({"parameter": args.param, "from": args.start, "to": args.stop, "interrupted": interrupted,
                    "branches": root.summary(), "points": root.to_rows()})
    else:
        _print_branches(root, args.param)
        if csv_path:
            print(f"points written to {csv_path}")
    if plot and root.points:
        from gaitopt.plots.branches import branch_figure

        branch_figure(root, args.param, plot)
        if not args.json:
            print(f"diagram written to {plot}")
    if interrupted:
        where = [str(p) for p in (csv_path, plot) if p] + (["the JSON above"] if args.json else [])
        raise Interrupted("the points computed so far are in " + " and ".join(where) if where else
                          "the branches computed so far are summarised above; their points were not saved "
                          "(give --csv FILE or --json to keep them)")
    for child in root.all_branches()[1:]:
        if child.end is not None and child.end.failed:
            print(f"gaitopt: warning: branch {child.name} (period {child.period}) ended in a {child.end.value}: "
                  f"{child.end_reason}; the branches before it stand", file=sys.stderr)
    if root.end is not None and root.end.failed:
        raise Failure(f"{problem.name}: the main branch ended in a {root.end.value} at {args.param} = "
                      f"{root.points[-1].parameter:.8g}: {root.end_reason}")
    return 0


def _follow_branches(problem, args):
    """The branches from the command's options, with a progress bar, and whether Ctrl-C
    cut them short (the branches so far are kept)."""
    settings = ContinuationSettings(switch_branches=not args.no_switch, max_period=args.max_period,
                                    max_points=args.max_points, step=min(args.step, 0.05),
                                    max_step=max(args.step, 0.05))
    bar = progress_bar(not args.json, unit=" points")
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
        root = continue_gait(problem, args.param, args.start, args.stop, settings, OrbitSettings(period=args.period),
                             on_point)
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
    for b in root.all_branches():
        ending = b.end.value if b.end else "interrupted"
        if not b.points:    # switched onto, then interrupted before its first point
            print(f"branch {b.name}: period {b.period}, no points; ended: {ending}")
            continue
        print(f"branch {b.name}: period {b.period}, {len(b.points)} points, {parameter} from "
              f"{b.points[0].parameter:.8g} to {b.points[-1].parameter:.8g}; ended: {ending}"
              + (f" ({b.end_reason})" if b.end and b.end.failed else ""))
        for s in b.special:
            print(f"    {s.kind.value} at {parameter} = {s.parameter:.10g}: {s.label} [{s.action_text}]")
        walked = _walked_summary(b, parameter)
        if walked:
            print(f"    {walked}")


def cmd_orbit_diagram(args) -> int:
    csv_path = output_file(args.csv, "--csv", (".csv",))
    plot = figure_file(args.plot)
    problem = load_problem(args)
    values = np.linspace(args.start, args.stop, args.points)
    rows, interrupted = [], False
    bar = progress_bar(not args.json, total=len(values), unit=" values")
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

        orbit_diagram_figure(rows, args.param, plot)
    if args.json:
        print_json({"parameter": args.param, "interrupted": interrupted, "rows": rows})
    elif not csv_path:
        for row in rows:
            print(", ".join(f"{k} = {v}" for k, v in row.items()))
    if interrupted:
        done = len({row[args.param] for row in rows})
        where = " and ".join(str(p) for p in (csv_path, plot) if p) or "the output above"
        raise Interrupted(f"the first {done} of {len(values)} values are in {where}")
    return 0
