"""Commands over two parameters: continue2 (a fold, period doubling or Neimark-Sacker
point located in one parameter and followed in another; docs/theory/two-parameter.md,
docs/reference/commands.md)."""

from __future__ import annotations

import argparse
import sys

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
    progress_bar,
)
from gaitopt.continuation.bordered import Condition
from gaitopt.continuation.branch import ContinuationSettings
from gaitopt.continuation.parameter_pair import ParameterPair
from gaitopt.continuation.two_parameter import continue_special_point
from gaitopt.model.keys import ProblemError
from gaitopt.periodic.settings import MAX_PERIOD, OrbitSettings


def key_pair(text: str) -> tuple[str, str]:
    """--params KEY1,KEY2."""
    keys = [k.strip() for k in text.split(",")]
    if len(keys) != 2 or not all(keys):
        raise argparse.ArgumentTypeError(f"'{text}': two keys, KEY1,KEY2 (e.g. slope_deg,mass_ratio)")
    return keys[0], keys[1]


def key_values(text: str) -> dict[str, float]:
    """KEY=VALUE[,KEY=VALUE]: the values of --start and --to."""
    out = {}
    for part in text.split(","):
        key, sep, value = part.partition("=")
        if not sep or not key.strip():
            raise argparse.ArgumentTypeError(f"'{part}': write KEY=VALUE")
        try:
            out[key.strip()] = number()(value)
        except argparse.ArgumentTypeError as error:
            raise argparse.ArgumentTypeError(f"{key.strip()}: {error}") from None
    return out


def register(sub) -> None:
    p = sub.add_parser("continue2", help="follow a fold, period doubling or Neimark-Sacker point in two parameters")
    add_problem(p)
    p.add_argument("--kind", required=True, choices=[c.value for c in Condition],
                   help="the special point followed: a multiplier at +1 (fold), at -1 (period-doubling) or a "
                   "complex pair on the unit circle (neimark-sacker)")
    p.add_argument("--params", required=True, type=key_pair, metavar="KEY1,KEY2",
                   help="KEY1, in which the point is located, and KEY2, in which it is followed: any key "
                   "`continue --param` takes (slope_deg, mass_ratio, length_ratio, leg.foot.gain, person.mass, ...)")
    p.add_argument("--start", required=True, type=key_values, metavar="KEY1=V1[,KEY2=V2]",
                   help="locate the point in KEY1 near V1, at KEY2 = V2 (default: KEY2's value in PROBLEM)")
    p.add_argument("--to", dest="stop", required=True, type=key_values, metavar="KEY2=B",
                   help="follow the point until KEY2 reaches B (or the curve ends)")
    p.add_argument("--period", type=integer(1, MAX_PERIOD), default=None,
                   help="the gait of K steps whose point is followed (default: the gait the walker walks at the "
                   "start)")
    p.add_argument("--max-points", type=integer(1), default=200, help="points on the curve (default 200)")
    p.add_argument("--step", type=number(1e-6, 1.0), default=0.01,
                   help="initial arclength step as a fraction of KEY2's range, 1e-6 to 1 (default 0.01)")
    p.add_argument("--json", action="store_true", help="print the curve as JSON (its saved form; "
                   "gaitopt.load_result reads it)")
    p.add_argument("--csv", metavar="FILE", help="write FILE (.csv): one row per point, both values, the angle "
                   "of the critical pair, the multipliers and the step descriptors")
    p.add_argument("--plot", metavar="FILE", help="write the curve in the (KEY1, KEY2) plane (PNG (300 dpi), PDF "
                   "or SVG by the file's suffix)")
    add_quiet(p)
    p.set_defaults(run=cmd_continue2)


def _inputs(args):
    """The problem, the pair, (v1, v2) to start from and KEY2's end, checked before any work."""
    key1, key2 = args.params
    problem = load_problem(args)
    try:
        pair = ParameterPair.of(problem, key1, key2)
    except ProblemError as error:
        raise UsageError(error.reason) from None
    unknown = sorted(set(args.start) - {key1, key2})
    if unknown or key1 not in args.start:
        raise UsageError(f"--start: give {key1}=V1 (and optionally {key2}=V2)"
                         + (f"; {unknown[0]} is not one of --params" if unknown else ""))
    if list(args.stop) != [key2]:
        raise UsageError(f"--to: give {key2}=B, the end of the second parameter")
    v1 = args.start[key1]
    v2 = args.start.get(key2, pair.second.value(problem))
    stop = args.stop[key2]
    if stop == v2:
        raise UsageError(f"--to {key2}={stop:g}: the range is empty ({key2} starts at {v2:g})")
    for where, (a, b) in {"--start": (v1, v2), "--to": (v1, stop)}.items():
        try:
            pair.problem_at(a, b)
        except ProblemError as error:
            # A ratio or a re-derived key sets other keys: say which values it came from.
            given = f"{key2} = {b:g}" if where == "--to" else f"{key1} = {a:g}, {key2} = {b:g}"
            through = f"{given} sets " if error.key not in (None, key1, key2) else ""
            raise UsageError(f"{where}: {through}{error.reason}") from None
    return problem, pair, v1, v2, stop


def cmd_continue2(args) -> int:
    csv_path = output_file(args.csv, "--csv", (".csv",))
    plot = figure_file(args.plot)
    problem, pair, v1, v2, stop = _inputs(args)
    settings = ContinuationSettings(switch_branches=False, max_points=args.max_points, step=min(args.step, 0.05),
                                    max_step=max(args.step, 0.05))
    orbit = OrbitSettings(period=args.period)
    bar = progress_bar(not (args.json or args.quiet), unit=" points")
    holder: dict = {}
    key1, key2 = pair.names

    def on_point(curve, point):
        holder.setdefault("curve", curve)
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"{key1} = {point.first:.6g}, {key2} = {point.parameter:.6g}")

    interrupted, curve = False, None
    try:
        curve = continue_special_point(problem, args.kind, (key1, key2), v1, stop, v2, settings, orbit, on_point)
    except KeyboardInterrupt:
        interrupted, curve = True, holder.get("curve")
    finally:
        if bar is not None:
            bar.close()
    if curve is None:
        raise Interrupted("before the special point was located: nothing was computed or written")
    curve.interrupted = interrupted
    if csv_path:
        curve.to_long_csv(csv_path)
    if plot and curve.points:
        from gaitopt.plots.curves import curve_figure

        curve_figure([curve], plot)
    if args.json:
        sys.stdout.write(curve.to_json())
    else:
        _print_curve(curve)
        for path, what in ((csv_path, "points"), (plot, "curve")):
            if path:
                print(f"{what} written to {path}")
    if interrupted:
        raise points_kept((csv_path, plot), args.json, "the curve so far is summarised above; its points were "
                          "not saved")
    if curve.end is not None and curve.end.failed:
        raise Failure(f"{problem.name}: the {curve.condition.value} curve ended in a {curve.end.value} at "
                      f"{key2} = {curve.points[-1].parameter:.8g}: {curve.end_reason}")
    return 0


def _print_curve(curve) -> None:
    curve.tags()
    key1, key2 = curve.params
    first, last = curve.points[0], curve.points[-1]
    print(f"{curve.condition.value} curve of the period-{curve.period} gait: {counted(len(curve.points), 'point')}, from "
          f"({key1}, {key2}) = ({first.first:.8g}, {first.parameter:.8g}) to ({last.first:.8g}, "
          f"{last.parameter:.8g}); ended: {curve.ending}")
    for s in curve.special:
        at = f"{key1} = {s.point.first:.10g}, " if s.point is not None else ""
        print(f"    {s.tag} {s.kind.value} at {at}{key2} = {s.parameter:.10g}: {s.label} [{s.action_text}]")
