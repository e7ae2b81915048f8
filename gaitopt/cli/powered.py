"""Powered walking: optimize (an optimal actuated gait by trajectory optimisation)
(docs/reference/commands.md)."""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys

import numpy as np

from gaitopt.base.tables import write_csv
from gaitopt.cli.common import (
    POSITIVE,
    Failure,
    Interrupted,
    UsageError,
    add_problem,
    add_quiet,
    integer,
    load_problem,
    number,
    output_file,
    print_json,
    task_progress,
)
from gaitopt.powered.actuators import (
    PoweredSettings,
    Symmetry,
    WorkObjective,
    parse_actuators,
)
from gaitopt.powered.optimize import continue_optimum, optimize


def register(sub) -> None:
    p = sub.add_parser("optimize", help="an optimal powered gait: actuators, objective and targets, by "
                       "trajectory optimisation (Ipopt on the shooting system); on the problem's slope "
                       "(level ground: --set slope_deg=0)")
    add_problem(p)
    p.add_argument("--actuators", default="push_off,hip", metavar="NAMES",
                   help="comma-separated: hip (torque between the legs), push_off (impulse along the trailing "
                        "leg before heel strike), push_off_torque (ankle-like torque over the end of stance), "
                        "stance_torque (torque on the stance leg), hip_spring (a spring between the legs of "
                        "optimised stiffness, conservative); 'none' for a passive gait (default push_off,hip)")
    p.add_argument("--objective", choices=[o.value for o in WorkObjective], default="positive_work",
                   help="positive work per step (J), integral of squared torques, or cost of transport "
                        "(default positive_work)")
    p.add_argument("--speed", type=POSITIVE, metavar="V", help="mean walking speed (m/s)")
    p.add_argument("--step-length", dest="step_length", type=POSITIVE, metavar="S", help="mean step length (m)")
    p.add_argument("--step-period", dest="step_period", type=POSITIVE, metavar="T", help="mean step period (s)")
    p.add_argument("--period", type=integer(1, 8), metavar="K",
                   help="steps in the period (default 1 for identical legs, 2 otherwise)")
    p.add_argument("--unpowered", action="append", default=[], metavar="LEG",
                   help="a leg (by name, e.g. prosthetic) with no push-off or stance torque: a passive "
                        "prosthesis (repeatable)")
    p.add_argument("--symmetric", choices=[s.value for s in Symmetry],
                   help="hold the stride symmetric in step period or inter-leg angle")
    p.add_argument("--intervals", type=integer(2, 200), default=20, metavar="N",
                   help="shooting and control intervals per stance phase (default 20)")
    for name, what in (("hip-torque", "hip torque (N m)"), ("stance-torque", "stance-leg torque (N m)"),
                       ("push-off", "push-off impulse (N s)"), ("push-off-torque", "push-off torque (N m)")):
        p.add_argument(f"--max-{name}", dest=f"max_{name.replace('-', '_')}", type=POSITIVE, metavar="B",
                       default=float("inf"), help=f"largest {what} (default unbounded)")
    p.add_argument("--push-off-fraction", dest="push_off_fraction", type=number(0, 1, low_open=True),
                   default=0.25, metavar="F",
                   help="the push-off torque acts over this last fraction of the last stance phase (default 0.25)")
    p.add_argument("--swing-clearance", dest="swing_clearance", type=number(0), metavar="H", default=0.0,
                   help="height (m) the swing foot keeps above the ground where it is ahead of the stance "
                        "foot (default 0: above the ground, as the passive model asks)")
    p.add_argument("--starts", type=integer(1, 8), default=1, metavar="N",
                   help="starts of the NLP (Ipopt finds local optima): with the step length free, the extra "
                        "starts hold it at values spread around the passive start's first (default 1)")
    p.add_argument("--ignore-scuffing", dest="ignore_scuffing", action="store_true",
                   help="let the swing foot pass through the ground before the step's end, as the simplest "
                        "walking model does (Kuo 2002): no clearance, and only the step's end is a heel strike")
    p.add_argument("--guess-slope-deg", dest="guess_slope_deg", type=number(0, 10, low_open=True), default=1.0,
                   metavar="DEG",
                   help="start from the passive gait on this slope (deg; default 1)")
    p.add_argument("--continue-to", dest="continue_to", metavar="TARGET=VALUE",
                   help="then follow the optimum to this target value (speed, step_length or step_period; the "
                        "start value is the option's own), each point started from the one before")
    p.add_argument("--points", type=integer(2, 200), default=11, metavar="N",
                   help="points of --continue-to, both ends included (default 11)")
    p.add_argument("--csv", metavar="FILE", help="with --continue-to: the table of the points (written as "
                   "each point is found)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--save", metavar="FILE", help="write the result as JSON to FILE (checked before the work)")
    add_quiet(p)
    p.set_defaults(run=cmd_optimize)


def cmd_optimize(args) -> int:
    problem = load_problem(args)
    save = output_file(args.save, "--save", (".json",))
    table = output_file(args.csv, "--csv", (".csv",))
    if table is not None and not args.continue_to:
        raise UsageError("--csv: the table of a continuation; give --continue-to TARGET=VALUE")
    if save is not None and args.continue_to:
        raise UsageError("--save: one optimum's file; a continuation writes its table with --csv")
    settings = PoweredSettings(
        actuators=parse_actuators(args.actuators), objective=WorkObjective(args.objective), speed=args.speed,
        step_length=args.step_length, step_period=args.step_period, period=args.period,
        unpowered_legs=tuple(args.unpowered), symmetry=Symmetry(args.symmetric) if args.symmetric else None,
        intervals=args.intervals, max_hip_torque=args.max_hip_torque, max_stance_torque=args.max_stance_torque,
        max_push_off=args.max_push_off, max_push_off_torque=args.max_push_off_torque,
        push_off_fraction=args.push_off_fraction, swing_clearance=args.swing_clearance,
        ignore_scuffing=args.ignore_scuffing, guess_slope_deg=args.guess_slope_deg, starts=args.starts)
    if args.continue_to:
        return continue_targets(problem, settings, args, table)
    try:
        gait = optimize(problem, settings)
    except KeyboardInterrupt:
        raise Interrupted("nothing was written (optimize writes its result only when it has it)") from None
    if save is not None:
        gait.save(save)
    if args.json:
        print_json(gait.to_dict())
    else:
        report(gait)
    if not gait.converged:
        raise Failure(f"{problem.name}: no optimal powered gait: {gait.reason}")
    if gait.slips:   # as solve exits 1 for a passive gait that slips
        raise Failure(f"{problem.name}: the optimal powered gait is no walk of the model: its feet need a "
                      f"friction coefficient of {gait.friction_needed:.4g} ({gait.friction_place}), more than the "
                      f"problem's friction_coefficient {problem.friction_coefficient:g}: they would slip")
    return 0


def continue_targets(problem, settings, args, table) -> int:
    """--continue-to: the optimum followed in a target, a row per point (stdout, --csv)."""
    name, sep, text = args.continue_to.partition("=")
    name = name.strip()
    if not sep or name not in ("speed", "step_length", "step_period"):
        raise UsageError(f"--continue-to {args.continue_to}: expected TARGET=VALUE, TARGET one of speed, "
                         "step_length, step_period")
    start = getattr(settings, name)
    if start is None:
        raise UsageError(f"--continue-to {name}: give its start value too (--{name.replace('_', '-')})")
    try:
        end = number(0, low_open=True)(text)
    except argparse.ArgumentTypeError as error:
        raise UsageError(f"--continue-to {args.continue_to}: {error}") from None
    if end == start:   # it would solve the one point args.points times
        raise UsageError(f"--continue-to {args.continue_to}: the range is empty (--{name.replace('_', '-')} "
                         f"is {start:g})")
    return follow_targets(problem, settings, name, np.linspace(start, end, args.points), table, args.json,
                          args.quiet)


def continue_saved(gait, args, table) -> int:
    """`continue --start POWERED.json --param TARGET --to V`: the saved optimum followed in a
    target from its value there (the target's, or the gait's own when it was free)."""
    name = args.param
    if name is None:
        raise UsageError("--param TARGET is required: speed, step_length or step_period")
    if name not in ("speed", "step_length", "step_period"):
        raise UsageError(f"--param {name}: a saved powered gait is continued in a target: speed, step_length "
                         "or step_period (a problem key: optimize with --set at each value)")
    for option, given in (("--set", args.set), ("--period", args.period), ("--no-switch", args.no_switch),
                          ("--plot", args.plot), ("--point", args.point)):
        if given:
            raise UsageError(f"{option}: does not apply to a saved powered gait's continuation (its options: "
                             "--from, --to, --points, --csv, --json)")
    for option, value, default in (("--step", args.step, 0.01), ("--max-points", args.max_points, 500),
                                   ("--judge", args.judge, 3)):
        if value != default:
            raise UsageError(f"{option}: pseudo-arclength continuation's; a powered optimum is followed at "
                             "evenly spaced target values (--points)")
    if args.problem is not None:
        raise UsageError(f"{args.problem}: the problem of a saved powered gait is the one saved in "
                         f"{args.start_gait}; leave out PROBLEM")
    value = getattr(gait.settings, name)
    start = args.start if args.start is not None else (value if value is not None else getattr(gait, name))
    end = args.stop
    for option, v in (("--from", start), ("--to", end)):
        if not v > 0:
            raise UsageError(f"{option} {v:g}: {name} must be positive")
    if start == end:
        raise UsageError(f"--from {start:g} --to {end:g}: the range is empty")
    settings = dataclasses.replace(gait.settings, period=gait.period)
    return follow_targets(gait.problem, settings, name, np.linspace(start, end, args.points or 11), table,
                          args.json, quiet=args.quiet, start=gait)


def follow_targets(problem, settings, name: str, values, table, json_out: bool, quiet: bool, start=None) -> int:
    """The optimum followed through the target values, a row per point (stdout, CSV), the
    JSON object at the end with --json; Ctrl-C keeps the rows written."""
    rows = []
    progress, close = task_progress(not quiet, total=len(values), unit="optima", desc="optimize")
    try:
        for gait in continue_optimum(problem, settings, name, values, progress, start=start):
            rows.append(continuation_row(name, getattr(gait.settings, name), gait))
            if not json_out:
                print(", ".join(f"{k} {v:.6g}" if isinstance(v, float) else f"{k} {v}"
                                for k, v in rows[-1].items() if v != ""))
            if table is not None:
                write_csv(table, rows, list(dict.fromkeys(k for row in rows for k in row)))
    except KeyboardInterrupt:
        found = "the point found is" if len(rows) == 1 else f"the {len(rows)} points found are"
        where = f"; {found} in {table}" if table is not None and rows else ""
        raise Interrupted(f"stopped after {len(rows)} of {len(values)} points{where}") from None
    finally:
        close()
    if json_out:
        print_json({"kind": "powered_continuation", "target": name, "points": rows})
    elif table is not None and rows:
        print(f"points written to {table}")
    failed = [r for r in rows if not r["converged"]]
    if failed:
        raise Failure(f"{problem.name}: no verified optimum at {len(failed)} of {len(rows)} points (first at "
                      f"{name} = {failed[0][f'target_{name}']:g}: {failed[0]['reason']})")
    return 0


def continuation_row(name: str, value: float, gait) -> dict:
    row = {f"target_{name}": value, "converged": gait.converged, "positive_work_per_step": gait.positive_work_per_step,
           "cost_of_transport": gait.cost_of_transport, "speed": gait.speed, "step_length": gait.step_length,
           "step_period": gait.step_period, "spectral_radius": gait.spectral_radius,
           "open_loop_walk": "" if gait.open_loop_walk is None else gait.open_loop_walk.kind.value}
    row.update({f"work_{actuator}": work for actuator, work in gait.work_per_step.items()})
    return row | {"reason": gait.reason}


def report(gait) -> None:
    """The optimised gait on stdout."""
    out = sys.stdout
    problem = gait.problem
    ground = "level ground" if problem.slope == 0 else f"a {problem.slope_deg:g} deg slope"
    actuators = ", ".join(a.value for a in gait.actuators) or "none (passive)"
    head = "locally optimal powered gait" if gait.converged else "NO verified optimal gait"
    print(f"{problem.name} on {ground}, actuators {actuators}, objective {gait.settings.objective.value}: "
          f"{head} (Ipopt: {gait.status}, {gait.iterations} iterations)", file=out)
    if not gait.steps:
        return
    print(f"speed {gait.speed:.6f} m/s, step length {gait.step_length:.6f} m, step period {gait.step_period:.6f} s",
          file=out)
    least = gait.least_period
    if least < gait.period:
        times = "twice" if gait.period == 2 * least else f"{gait.period // least} times"
        hint = (f"; --guess-slope-deg {problem.slope_deg:g} starts from the passive {gait.period}-step gait of "
                "the problem's slope, where it has one" if not gait.actuators and problem.slope_deg > 0 else "")
        print(f"note: its {gait.period} steps repeat: a {least}-step gait walked {times} over{hint}", file=out)
    for k, step in enumerate(gait.steps):
        works = ", ".join(f"{name} {value:.6g} J" for name, value in step.work.items()) or "none"
        push = f", push-off impulse {step.push_off_impulse:.6g} N s" if "push_off" in step.work else ""
        print(f"step {k + 1} ({step.stance_leg} stance): work {works}{push}; collision loss "
              f"{step.collision_loss:.6g} J", file=out)
    if gait.mean_power:
        print("mean power: " + ", ".join(f"{name} {value:.6g} W" for name, value in gait.mean_power.items()),
              file=out)
    if gait.hip_stiffness is not None:
        print(f"hip spring stiffness {gait.hip_stiffness:.6g} N m/rad", file=out)
    for limit in gait.active_limits:
        print(f"note: at a limit: {limit}", file=out)
    simulated = math.isfinite(gait.positive_work_per_step)   # not when the simulation failed
    if simulated:
        print(f"positive work per step {gait.positive_work_per_step:.6g} J (simulated; NLP "
              f"{gait.positive_work_per_step_nlp:.6g} J), cost of transport {gait.cost_of_transport:.6g}", file=out)
    else:
        print(f"positive work per step (NLP) {gait.positive_work_per_step_nlp:.6g} J: not simulated", file=out)
    stability = "stable" if gait.stable else "UNSTABLE"
    multipliers = ", ".join(f"{v.real:.6f}{v.imag:+.6f}i" if v.imag else f"{v.real:.6f}"
                            for v in gait.floquet_multipliers)
    print(f"open loop {stability}: spectral radius {gait.spectral_radius:.6f}; multipliers {multipliers}", file=out)
    if gait.open_loop_walk is not None:
        size = gait.settings.open_loop.perturbation
        print(f"open-loop walk from the gait with its rates perturbed by {size:g} rad/s: "
              f"{gait.open_loop_walk.sentence()}", file=out)
    if simulated:
        print(f"independent simulation of the controls: back to the first state within "
              f"{gait.verification_error:.1e}", file=out)
    if math.isfinite(gait.friction_needed):
        mu = gait.problem.friction_coefficient
        bound = (f"the optimisation keeps it within friction_coefficient {mu:g}" if mu is not None
                 else "unbounded: the problem has no friction_coefficient")
        print(f"friction needed {gait.friction_needed:.4g} ({gait.friction_place}; {bound})", file=out)
