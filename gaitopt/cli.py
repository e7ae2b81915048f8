"""The `gaitopt` command.

Exit status: 0 on success, 1 on a numerical failure that is explained, 2 on bad
input (a problem file or an option), which is reported in one line without a
traceback.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

from . import __version__
import numpy as np

from .gait_data import ShapeEnd, TrialError
from .orbit import GaitError, solve
from .problem import ProblemError, key_reference, load, parse_override
from .simulate import STEP_COLUMNS, SimulationSettings, simulate
from .tables import versions, write_csv

STATE_CONVENTION = ("post-impact state (theta_stance, theta_swing, omega_stance, omega_swing): "
                    "leg angles in rad from the slope normal, positive in the walking direction; "
                    "rates in rad/s")


class UsageError(Exception):
    """A command-line option that cannot be accepted."""


def _overrides(pairs: list[str]) -> dict:
    overrides = {}
    for text in pairs or []:
        key, value = parse_override(text)
        overrides[key] = value
    return overrides


def _load(args) -> "object":
    return load(args.problem, _overrides(args.set))


def _parse_state(text: str | None):
    if text is None:
        return None
    try:
        values = [float(v) for v in text.replace(" ", "").split(",")]
    except ValueError:
        raise UsageError(f"--state '{text}': expected four numbers separated by commas "
                         "(theta_stance,theta_swing,omega_stance,omega_swing)") from None
    if len(values) != 4:
        raise UsageError(f"--state '{text}': expected four numbers, got {len(values)}")
    return values


def cmd_simulate(args) -> int:
    problem = _load(args)
    if args.steps < 1:
        raise UsageError(f"--steps {args.steps}: must be >= 1")
    run = simulate(problem, _parse_state(args.state), args.steps, settings=SimulationSettings())
    rows = [step.as_dict() for step in run.steps]
    if args.csv:
        write_csv(args.csv, rows, STEP_COLUMNS)
    if args.json:
        print(json.dumps({
            "problem": problem.name,
            "source": problem.source,
            "outcome": run.outcome.name.lower(),
            "outcome_message": run.outcome.value,
            "steps_taken": len(run.steps),
            "steps": rows,
            "final_state": [float(v) for v in run.final_state],
            "final_stance_leg": problem.legs[run.final_stance].name,
            "state_convention": STATE_CONVENTION,
            "versions": versions(),
        }, indent=1))
        return 0
    print(f"{problem.name}: {len(run.steps)} steps, {run.outcome.value}")
    header = f"{'step':>4} {'stance':>10} {'period s':>10} {'angle rad':>10} {'length m':>9} " \
             f"{'speed m/s':>9} {'energy J':>11} {'L_h m':>7} {'L_f m':>7}"
    print(header)
    for i, step in enumerate(run.steps, 1):
        print(f"{i:4d} {step.stance_leg:>10} {step.step_period:10.6f} {step.interleg_angle:10.6f} "
              f"{step.step_length:9.5f} {step.velocity:9.5f} {step.energy:11.5f} "
              f"{step.hindfoot_length_used:7.4f} {step.forefoot_length_used:7.4f}")
    if len(run.steps) >= 2:
        print(f"step-to-step change of the heel-strike state: {run.step_change():.3e}")
    return 0


def _orbit_settings(args):
    from .orbit import GaitChoice, OrbitSettings, SolveMethod

    return OrbitSettings(period=args.period, method=SolveMethod(args.method), gait=GaitChoice(args.gait))


def cmd_solve(args) -> int:
    from .orbit import solve

    problem = _load(args)
    gait = solve(problem, _orbit_settings(args))
    if args.plot and gait.converged:
        from .plots import phase_plane

        phase_plane(gait, args.plot)
    if args.json:
        out = gait.to_dict()
        out["state_convention"] = STATE_CONVENTION
        out["versions"] = versions()
        print(json.dumps(out, indent=1))
        return 0 if gait.converged else 1
    if not gait.converged:
        print(f"{problem.name}: no gait. converged: false, status: {gait.status}, "
              f"residual: {gait.residual:.3e}", file=sys.stderr)
        print(f"reason: {gait.reason}", file=sys.stderr)
        return 1
    stability = "stable" if gait.stable else "UNSTABLE"
    print(f"{problem.name}: period-{gait.period} gait, {stability} (spectral radius "
          f"{gait.spectral_radius:.6f}); solved by {gait.method} in {gait.iterations} iterations, "
          f"residual {gait.residual:.1e}, verified by simulation to {gait.verification_error:.1e}")
    print(f"{'step':>4} {'stance':>13} {'period s':>10} {'angle rad':>10} {'length m':>9} "
          f"{'speed m/s':>9} {'energy J':>11} {'L_h m':>7} {'L_f m':>7} {'arc m':>7}")
    for i, step in enumerate(gait.steps, 1):
        print(f"{i:4d} {step.stance_leg:>13} {step.step_period:10.6f} {step.interleg_angle:10.6f} "
              f"{step.step_length:9.5f} {step.velocity:9.5f} {step.energy:11.5f} "
              f"{step.hindfoot_length_used:7.4f} {step.forefoot_length_used:7.4f} "
              f"{step.rollover_arc_used:7.4f}")
    multipliers = ", ".join(f"{v.real:.6f}{v.imag:+.6f}i" if v.imag else f"{v.real:.6f}"
                            for v in gait.floquet_multipliers)
    print(f"Floquet multipliers: {multipliers}")
    print(f"cost of transport: {gait.cost_of_transport:.6f} (sin(slope) = {np.sin(problem.slope):.6f})")
    print("state0: " + ", ".join(f"{v:.9f}" for v in gait.state0)
          + f"  (post-impact, {problem.legs[gait.stance0].name} stance)")
    return 0


class _RowWriter:
    """Appends branch points to a CSV as they come, so an interrupted run keeps them."""

    def __init__(self, path: str | None, parameter: str, max_period: int):
        self.handle = None
        if path:
            from .continuation import STEP_FIELDS

            columns = ["branch", "period", parameter, "stable", "spectral_radius", "cost_of_transport"]
            columns += [f"multiplier_{i}_{part}" for i in (1, 2, 3) for part in ("re", "im")]
            columns += [f"{name}_{k}" for k in range(1, max_period + 1) for name in STEP_FIELDS]
            columns.append("special")
            target = Path(path)
            target.parent.mkdir(parents=True, exist_ok=True)
            self.handle = target.open("w", newline="")
            self.writer = csv.DictWriter(self.handle, fieldnames=columns, extrasaction="ignore")
            self.writer.writeheader()
            self.pending = None

    def __call__(self, branch, point):
        from .continuation import point_row

        if self.handle is None:
            return
        # A point's labels can be added just after it is accepted: write it one point late.
        if self.pending is not None:
            self.writer.writerow(point_row(*self.pending))
            self.handle.flush()
        self.pending = (branch, point)

    def close(self):
        if self.handle is not None:
            if self.pending is not None:
                from .continuation import point_row

                self.writer.writerow(point_row(*self.pending))
            self.handle.close()


def _progress(enabled: bool):
    """A progress bar on a terminal (points done, current parameter); None otherwise."""
    if not (enabled and sys.stderr.isatty()):
        return None
    from tqdm import tqdm

    return tqdm(unit=" points", file=sys.stderr, dynamic_ncols=True)


def cmd_continue(args) -> int:
    from .continuation import PALC, continue_gait

    problem = _load(args)
    settings = PALC(switch_branches=not args.no_switch, max_period=args.max_period,
                    max_points=args.max_points, step=min(args.step, 0.05), max_step=max(args.step, 0.05))
    writer = _RowWriter(args.csv, args.param, args.max_period)
    bar = _progress(not args.json)

    def on_point(branch, point):
        writer(branch, point)
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"branch {branch.name}, period {branch.period}, "
                                f"{args.param} = {point.parameter:.6g}")

    from .orbit import OrbitSettings

    orbit = OrbitSettings(period=args.period)
    interrupted, branch = False, None
    holder = {}

    def keep(branch_, point):
        holder.setdefault("root", branch_)
        on_point(branch_, point)

    try:
        branch = continue_gait(problem, args.param, args.start, args.stop, settings, orbit, keep)
    except KeyboardInterrupt:
        interrupted = True
        branch = holder.get("root")
    finally:
        writer.close()
        if bar is not None:
            bar.close()
    if branch is None:
        print("gaitopt: interrupted before the first point", file=sys.stderr)
        return 130
    failed = any(b.end in ("failure", "step-size floor") for b in branch.all_branches())
    if args.json:
        print(json.dumps({"parameter": args.param, "from": args.start, "to": args.stop,
                          "interrupted": interrupted, "branches": branch.summary(),
                          "points": branch.to_rows(), "versions": versions()}, indent=1, default=float))
    else:
        for b in branch.all_branches():
            print(f"branch {b.name}: period {b.period}, {len(b.points)} points, {args.param} from "
                  f"{b.points[0].parameter:.8g} to {b.points[-1].parameter:.8g}; ended: "
                  f"{b.end or 'interrupted'}")
            for s in b.special:
                print(f"    {s.kind.value} at {args.param} = {s.parameter:.10g}: {s.label} [{s.action}]")
        if args.csv:
            print(f"points written to {args.csv}")
    if args.plot:
        from .plots import branch_figure

        branch_figure(branch, args.param, args.plot)
        if not args.json:
            print(f"diagram written to {args.plot}")
    if interrupted:
        print("interrupted: the points computed so far are kept", file=sys.stderr)
        return 130
    return 1 if failed else 0


def cmd_orbit_diagram(args) -> int:
    from .continuation import orbit_diagram

    problem = _load(args)
    if args.points < 2:
        raise UsageError(f"--points {args.points}: must be >= 2")
    values = np.linspace(args.start, args.stop, args.points)
    rows = orbit_diagram(problem, args.param, values, args.transient, args.record)
    if args.csv:
        write_csv(args.csv, rows)
    if args.plot:
        from .plots import orbit_diagram_figure

        orbit_diagram_figure(rows, args.param, args.plot)
    if args.json:
        print(json.dumps({"parameter": args.param, "rows": rows, "versions": versions()}, indent=1))
    elif not args.csv:
        for row in rows:
            print(", ".join(f"{k} = {v}" for k, v in row.items()))
    return 0


def _figure_set(study, args) -> int:
    """Run a study module's `run_all` with a progress bar, then its `write_report`."""
    out = Path(args.out)
    bar = _progress(True)
    for path in study.run_all(out, quick=args.quick, progress=(bar.set_postfix_str if bar else None)):
        print(f"wrote {path}")
    if bar is not None:
        bar.close()
    print(f"wrote {study.write_report(out)}")
    return 0


def cmd_figures_ch3(args) -> int:
    from . import chapter3

    return _figure_set(chapter3, args)


def cmd_figures_ch4(args) -> int:
    from . import chapter4

    return _figure_set(chapter4, args)


def cmd_figures_ch5(args) -> int:
    from . import chapter5

    return _figure_set(chapter5, args)


def cmd_describe(args) -> int:
    problem = _load(args)
    legs = {leg.name: {"mass": leg.mass, "com_from_ankle": leg.com_from_ankle, "length": leg.length,
                       "foot": leg.foot.as_table()} for leg in problem.legs}
    first = problem.legs[0]
    if problem.person is not None:
        walker = problem.person
        ratios = {"mass_ratio": walker.mass_ratio, "length_ratio": walker.length_ratio,
                  "leg_mass_ratio": walker.leg_mass_ratio, "leg_length_ratio": walker.leg_length_ratio}
    else:
        second = problem.legs[1]
        ratios = {"mass_ratio": problem.hip_mass / first.mass,
                  "length_ratio": (first.length - first.com_from_ankle) / first.com_from_ankle,
                  "leg_mass_ratio": second.mass / first.mass,
                  "leg_length_ratio": (second.length - second.com_from_ankle)
                  / (first.length - first.com_from_ankle)}
    out = {"problem": problem.name, "source": problem.source, "slope_deg": problem.slope_deg,
           "gravity": problem.gravity, "hip_mass": problem.hip_mass, "total_mass": problem.total_mass,
           **ratios, "legs": legs, "derived_from_person": problem.person is not None}
    if args.json:
        print(json.dumps({**out, "versions": versions()}, indent=1))
        return 0
    print(f"{problem.name} ({problem.source})")
    print(f"  hip mass {problem.hip_mass:.4f} kg, walker total {problem.total_mass:.4f} kg, "
          f"slope {problem.slope_deg:g} deg" + (", derived from [person]" if problem.person else ""))
    print(f"  mass ratio mu = {ratios['mass_ratio']:.4f}, length ratio beta = {ratios['length_ratio']:.4f}, "
          f"leg mass ratio nu = {ratios['leg_mass_ratio']:.4f}, leg length ratio gamma = "
          f"{ratios['leg_length_ratio']:.4f}")
    for leg in problem.legs:
        print(f"  {leg.name}: mass {leg.mass:.4f} kg, centre of mass {leg.com_from_ankle:.6f} m from the "
              f"ankle, length {leg.length:.4f} m, {leg.foot.kind.value} foot")
    return 0


def cmd_check(args) -> int:
    problem = _load(args)
    legs = ", ".join(f"{leg.name} ({leg.foot.kind.value} foot)" for leg in problem.legs)
    print(f"{problem.source}: valid. {problem.name}: slope {problem.slope_deg:g} deg, "
          f"hip mass {problem.hip_mass:g} kg, legs {legs}")
    return 0


def cmd_keys(args) -> int:
    for path, key in key_reference():
        default = "required" if key.required else f"default {key.default!r}"
        unit = f" [{key.unit}]" if key.unit else ""
        print(f"{path}{unit}: {key.doc} ({default}; {key.allowed()})")
    return 0


def cmd_bench(args) -> int:
    from .bench import run_benchmarks

    report = run_benchmarks(quick=args.quick)
    if args.json:
        print(json.dumps({**report, "versions": versions()}, indent=1))
        return 0
    for case in report["timings"] + report["cases"]:
        print(f"{case['name']}:")
        print("    " + ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                                  for k, v in case.items() if k != "name"))
    return 0


def _parse_bounds(texts) -> dict:
    bounds = {}
    for text in texts or []:
        key, sep, rest = text.partition("=")
        low, sep2, high = rest.partition(":")
        try:
            bounds[key.strip()] = (float(low), float(high))
        except ValueError:
            raise UsageError(f"--bounds '{text}': expected KEY=LOW:HIGH (SI units), e.g. "
                             "prosthetic.foot.gain=0.5:4") from None
        if not (sep and sep2):
            raise UsageError(f"--bounds '{text}': expected KEY=LOW:HIGH")
    return bounds


def cmd_symmetrize(args) -> int:
    from .symmetry import Objective, SymmetrySettings, SymmetryTarget, both_symmetries, symmetrize

    problem = _load(args)
    if problem.identical_legs:
        raise UsageError(f"{problem.source}: the two legs are identical; symmetrize needs an amputee "
                         "problem (two different legs)")
    vary = [v.strip() for v in args.vary.split(",") if v.strip()]
    if args.margin is not None and not 0 <= args.margin < 1:
        raise UsageError(f"--stability-margin {args.margin}: must be in [0, 1)")
    settings = SymmetrySettings(objective=Objective(args.objective), stability_margin=args.margin)
    bounds = _parse_bounds(args.bounds)
    if args.target == "both":
        result = both_symmetries(problem, vary, settings, bounds)
    else:
        result = symmetrize(problem, SymmetryTarget(args.target), vary, settings, bounds)
    if args.json:
        out = result.to_dict()
        out["versions"] = versions()
        print(json.dumps(out, indent=1))
        return 0 if result.converged else 1
    stream = sys.stdout if result.converged else sys.stderr
    head = "symmetric gait found" if result.converged else "NO symmetric gait: " + result.reason
    objective = "other (fixed for both)" if args.target == "both" else args.objective
    print(f"{problem.name}: {args.target} symmetry, objective {objective}: {head}", file=stream)
    print("parameters: " + ", ".join(f"{k} = {v:.6g}" for k, v in result.parameters.items())
          + (f" (at bounds: {', '.join(result.at_bounds)})" if result.at_bounds else ""), file=stream)
    gait, asym = result.gait, result.asymmetry
    if asym is not None:
        legs = asym.legs
        print("inter-leg angle at the strike starting each stance (rad): "
              + ", ".join(f"{leg} {asym.interleg_angle[leg]:.6f}" for leg in legs)
              + f"; difference {asym.interleg_difference:+.3e}", file=stream)
        print("step period (s): " + ", ".join(f"{leg} {asym.step_period[leg]:.6f}" for leg in legs)
              + f"; difference {asym.period_difference:+.3e}", file=stream)
        print("step length (m): " + ", ".join(f"{leg} {asym.step_length[leg]:.6f}" for leg in legs)
              + f"; difference {asym.length_difference:+.3e}", file=stream)
        stability = "stable" if gait.stable else "UNSTABLE"
        multipliers = ", ".join(f"{v.real:.6f}{v.imag:+.6f}i" if v.imag else f"{v.real:.6f}"
                                for v in gait.floquet_multipliers)
        print(f"stride {stability}: spectral radius {gait.spectral_radius:.6f}; multipliers {multipliers}",
              file=stream)
    return 0 if result.converged else 1


def cmd_rollover(args) -> int:
    from .gait_data import TrialSettings
    from .rollover_fit import FitKind, measure_rollover

    if not args.mass > 0:
        raise UsageError(f"--mass {args.mass:g}: the body mass must be > 0 kg")
    try:
        settings = TrialSettings(filter_cutoff=args.filter, min_load=args.min_load,
                                 shape_end=ShapeEnd(args.shape_end), plate_height=args.plate_height)
    except ValueError as error:
        raise UsageError(str(error)) from None
    measured = measure_rollover(args.trial, args.mass, settings)
    if args.plot:
        from .plots import rollover_figure

        rollover_figure(measured, args.plot)
    if args.foot_table:
        Path(args.foot_table).write_text(measured.fit(FitKind(args.kind)).toml(args.table))
    if args.json:
        out = measured.to_dict()
        out["versions"] = versions()
        print(json.dumps(out, indent=1))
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
    return 0


def cmd_fit_foot(args) -> int:
    """Fit a keel's stiffness profile to a roll-over shape under its ground reactions."""
    from .foot_fit import cases_from_gait, cases_from_measurement, design_foot
    from .keel import load_keel
    from .reactions import step_reactions
    from .rollover_fit import measure_rollover

    foot = load_keel(args.problem)
    source = Path(args.rollover)
    if source.suffix == ".toml":   # a walker: its gait's roll-over points and ground reactions
        gait = solve(load(source))
        if not gait.converged:
            print(f"gaitopt: no gait of {source} to take the loads from: {gait.reason}", file=sys.stderr)
            return 1
        cases = cases_from_gait(step_reactions(gait), foot.keel)
    else:                          # a measured trial
        if args.mass is None:
            raise UsageError("--mass KG is needed with a measured trial")
        measured = measure_rollover(source, args.mass)
        cases = cases_from_measurement(measured.stances[args.stance])
    design = design_foot(foot, cases, check=not args.no_guidelines)
    if args.json:
        out = design.to_dict()
        out["versions"] = versions()
        print(json.dumps(out, indent=1))
    else:
        g = design.guidelines
        print(f"{design.name}: {len(cases)} load cases; pylon {g.pylon_offset * 100:+.1f} cm from the zero-slope "
              f"point, sole {g.sole_length * 100:.1f} cm, roll-over shape {g.rollover_length * 100:.1f} cm")
        for stage in design.stages:
            print(f"  {stage.name}: RMS {stage.rms * 1000:.2f} mm, mass {stage.mass:.3f} kg ({stage.status}); "
                  + ", ".join(f"{k}: {v}" for k, v in stage.materials.items()))
    failed = [s for s in design.stages if s.status not in ("forward solve", "Solve_Succeeded")]
    for stage in failed:
        print(f"gaitopt: the {stage.name} fit did not converge ({stage.status}): its design is not an answer",
              file=sys.stderr)
    return 1 if failed else 0


def cmd_sweep(args) -> int:
    from .sweep import done_keys, load_sweep, run_sweep

    sweep = load_sweep(args.sweep)
    if args.workers < 1:
        raise UsageError(f"--workers {args.workers}: at least 1")
    out = Path(args.out)
    already = len(done_keys(out) & {p.key for p in sweep.points}) if out.exists() else 0
    bar = _progress(not args.json)
    started = time.perf_counter()

    def progress(done, failed, total):
        if bar is not None:
            rate = (done - already) / max(time.perf_counter() - started, 1e-9)
            bar.total, bar.n = total, done
            bar.set_postfix_str(f"failed {failed}, {rate:.2f} points/s, "
                                f"{(total - done) / rate if rate > 0 else float('nan'):.0f} s left")
            bar.refresh()

    try:
        report = run_sweep(sweep, args.out, scheduler=args.scheduler, workers=args.workers, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    summary = {"sweep": sweep.source, "out": args.out, **report.to_dict(), "versions": versions()}
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(f"{sweep.name}: {report.total} points, {report.skipped} already in {args.out}, {report.computed} "
              f"computed ({report.failed} failed) in {report.seconds:.1f} s")
    return 0


def cmd_sweep_report(args) -> int:
    from .plots import sweep_figures
    from .sweep import read_dataset

    rows = read_dataset(Path(args.dir))
    if not rows:
        raise UsageError(f"{args.dir}: no finished batches (batch-*.parquet) to report on")
    for path in sweep_figures(rows, Path(args.out or args.dir)):
        print(f"wrote {path}")
    return 0


def cmd_basin(args) -> int:
    from .basin import COORDINATES, BasinSettings, basin

    plane = tuple(v.strip() for v in args.plane.split(","))
    try:
        span = tuple(float(v) for v in args.span.split(","))
    except ValueError:
        raise UsageError(f"--span {args.span!r}: two numbers, the half-widths along the plane's axes") from None
    if len(plane) != 2 or any(p not in COORDINATES for p in plane) or len(span) != 2:
        raise UsageError(f"--plane {args.plane!r} --span {args.span!r}: two of {', '.join(COORDINATES)} and two "
                         "half-widths")
    try:
        settings = BasinSettings(grid=args.grid, steps=args.steps, plane=plane, span=span)
    except ValueError as error:
        raise UsageError(str(error)) from None
    problem = _load(args)
    gait = solve(problem)
    if not gait.converged:
        print(f"gaitopt: no gait to draw the basin of: {gait.reason}", file=sys.stderr)
        return 1
    if args.scheduler or args.workers:
        from .sweep import dask_client

        with dask_client(args.scheduler, args.workers or 2) as client:
            result = basin(gait, settings, client)
    else:
        result = basin(gait, settings)
    if args.plot:
        from .plots import basin_figure

        basin_figure(result, args.plot)
    summary = {"problem": problem.name, "plane": list(plane), "grid": args.grid, "steps": args.steps,
               "area": result.area, "counts": result.counts(), "versions": versions()}
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print(f"{problem.name}: basin area {result.area:.4f} of the {plane[0]}-{plane[1]} slice; "
              + ", ".join(f"{k} {v}" for k, v in result.counts().items()))
    return 0


def cmd_reference(args) -> int:
    from .reference import DOCS, stale_pages, write_pages

    if args.check:
        stale = stale_pages(DOCS)
        if stale:
            print(f"gaitopt: docs/reference is out of date: {', '.join(stale)} (run `gaitopt reference`)",
                  file=sys.stderr)
            return 1
        return 0
    for path in write_pages(DOCS):
        print(f"wrote {path}")
    return 0


def cmd_pivot_study(args) -> int:
    from . import pivot_study

    out = Path(args.out)
    runs = {"disk": pivot_study.run_disk, "walker": pivot_study.run_walker, "cost": pivot_study.run_cost}
    selected = list(runs) if args.study == "all" else [args.study] if args.study != "report" else []
    for name in selected:
        for path in runs[name](out, quick=args.quick):
            print(f"wrote {path}")
    if args.study in ("all", "report"):
        print(f"wrote {pivot_study.write_report(out)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gaitopt",
        description="Passive bipedal walking with rolling feet and unequal legs.")
    parser.add_argument("--version", action="version", version=f"gaitopt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def with_problem(p):
        p.add_argument("problem", help="problem file (TOML)")
        p.add_argument("--set", action="append", metavar="KEY=VALUE",
                       help="override a problem key, e.g. slope_deg=4 or leg.foot.gain=1.2 (repeatable)")

    p = sub.add_parser("simulate", help="simulate steps from a post-impact state")
    with_problem(p)
    p.add_argument("--steps", type=int, default=10, help="number of steps (default 10)")
    p.add_argument("--state", help="post-impact state theta_st,theta_sw,omega_st,omega_sw "
                   "(rad, rad/s); default: the documented default start")
    p.add_argument("--json", action="store_true", help="print the step table as JSON")
    p.add_argument("--csv", metavar="FILE", help="also write the step table to FILE")
    p.set_defaults(run=cmd_simulate)

    p = sub.add_parser("solve", help="solve for the periodic gait directly (multiple shooting)")
    with_problem(p)
    p.add_argument("--period", type=int, default=None,
                   help="steps K in the period (default 1 for identical legs, 2 otherwise)")
    p.add_argument("--method", choices=["auto", "newton", "ipopt"], default="auto",
                   help="auto: Newton's method, Ipopt if it fails (default)")
    p.add_argument("--gait", choices=["stable", "long", "short"], default="stable",
                   help="which gait when there are several: the one the walker falls into "
                   "(default), or the longest or shortest step period found")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.add_argument("--plot", metavar="FILE", help="write the phase-plane figure (PNG)")
    p.set_defaults(run=cmd_solve)

    p = sub.add_parser("continue", help="follow a gait in a parameter (pseudo-arclength continuation)")
    with_problem(p)
    p.add_argument("--param", required=True, metavar="KEY",
                   help="a numeric problem key (slope_deg, hip_mass, leg.foot.forefoot_gain, ...) or "
                   "mass_ratio, length_ratio, rollover_length")
    p.add_argument("--from", dest="start", type=float, required=True, help="start value (the gait is solved there)")
    p.add_argument("--to", dest="stop", type=float, required=True, help="end value")
    p.add_argument("--period", type=int, default=None, help="steps K of the starting gait")
    p.add_argument("--no-switch", action="store_true", help="do not switch onto period-doubled branches")
    p.add_argument("--max-period", type=int, default=8, help="stop switching beyond this period (default 8)")
    p.add_argument("--max-points", type=int, default=500, help="points per branch (default 500)")
    p.add_argument("--step", type=float, default=0.01,
                   help="initial arclength step as a fraction of the range (default 0.01)")
    output = p.add_mutually_exclusive_group()
    output.add_argument("--json", action="store_true", help="print the branches as JSON")
    output.add_argument("--csv", metavar="FILE", help="write every point to FILE as it is computed")
    p.add_argument("--plot", metavar="FILE", help="write the bifurcation diagram (step period) to FILE (PNG)")
    p.set_defaults(run=cmd_continue)

    p = sub.add_parser("orbit-diagram", help="brute-force bifurcation diagram by simulation")
    with_problem(p)
    p.add_argument("--param", required=True, metavar="KEY")
    p.add_argument("--from", dest="start", type=float, required=True)
    p.add_argument("--to", dest="stop", type=float, required=True)
    p.add_argument("--points", type=int, default=50, help="parameter values (default 50)")
    p.add_argument("--transient", type=int, default=200, help="steps discarded at each value (default 200)")
    p.add_argument("--record", type=int, default=16, help="steps recorded at each value (default 16)")
    p.add_argument("--csv", metavar="FILE")
    p.add_argument("--plot", metavar="FILE", help="write the diagram (PNG)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(run=cmd_orbit_diagram)

    p = sub.add_parser("figures-ch3", help="the thesis' Chapter 3 figure set by continuation")
    p.add_argument("--out", default="results/ch3")
    p.add_argument("--quick", action="store_true", help="the mass-ratio diagram only")
    p.set_defaults(run=cmd_figures_ch3)

    p = sub.add_parser("figures-ch4", help="the thesis' Chapter 4 figure set (amputee symmetry)")
    p.add_argument("--out", default="results/ch4")
    p.add_argument("--quick", action="store_true", help="without the Fig 4.7 loci")
    p.set_defaults(run=cmd_figures_ch4)

    p = sub.add_parser("figures-ch5", help="the thesis' Chapter 5 figure set (roll-over shape and ground "
                       "reaction forces from measured gait)")
    p.add_argument("--out", default="results/ch5")
    p.add_argument("--quick", action="store_true", help="the same (every part is quick)")
    p.set_defaults(run=cmd_figures_ch5)

    p = sub.add_parser("describe", help="the derived walker and the thesis' ratios mu, beta, nu, gamma")
    with_problem(p)
    p.add_argument("--json", action="store_true")
    p.set_defaults(run=cmd_describe)

    p = sub.add_parser("check", help="validate a problem file")
    with_problem(p)
    p.set_defaults(run=cmd_check)

    p = sub.add_parser("keys", help="list every problem-file key with unit, default and range")
    p.set_defaults(run=cmd_keys)

    p = sub.add_parser("pivot-study", help="the pivot model's convergence studies (results/pivots)")
    p.add_argument("study", choices=["disk", "walker", "cost", "report", "all"])
    p.add_argument("--out", default="results/pivots", help="output folder (default results/pivots)")
    p.add_argument("--quick", action="store_true", help="six pivot counts from 10 to 320 only")
    p.set_defaults(run=cmd_pivot_study)

    p = sub.add_parser("symmetrize", help="the prosthetic foot that makes an amputee's walk symmetric "
                       "(one Ipopt NLP over the stride gait and the foot)")
    with_problem(p)
    p.add_argument("--target", choices=["interleg", "period", "both"], required=True,
                   help="equal inter-leg angles, equal step periods, or both at once")
    p.add_argument("--vary", default="prosthetic.foot.gain", metavar="KEYS",
                   help="comma-separated prosthetic parameters: <leg>.foot.<key> (gain, forefoot_arc, "
                        "hindfoot_arc, vertex_offset, ...) or <leg>.prosthesis_mass / "
                        "prosthesis_com_height (default prosthetic.foot.gain)")
    p.add_argument("--objective", choices=["nominal", "stability", "speed", "other"], default="nominal",
                   help="with more parameters than constraints: closest to the problem's foot "
                        "(nominal), largest stability margin, fastest, or least asymmetry of the "
                        "other kind (default nominal)")
    p.add_argument("--stability-margin", dest="margin", type=float, default=None, metavar="M",
                   help="require spectral radius <= 1 - M")
    p.add_argument("--bounds", action="append", metavar="KEY=LOW:HIGH",
                   help="bounds of a varied parameter in SI units (repeatable; defaults in "
                        "gaitopt.symmetry.DEFAULT_BOUNDS)")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(run=cmd_symmetrize)

    p = sub.add_parser("rollover", help="the roll-over shape of a measured walking trial and its fits "
                       "(thesis Section 5.2)")
    p.add_argument("trial", help="trial file: named columns of markers and force plate "
                                 "(gaitopt.gait_data docstring)")
    p.add_argument("--mass", type=float, required=True, metavar="KG", help="body mass (kg)")
    p.add_argument("--filter", type=float, default=None, metavar="HZ",
                   help="low-pass cutoff of a zero-lag 4th-order Butterworth filter (default: none)")
    p.add_argument("--min-load", type=float, default=0.2, metavar="F",
                   help="roll-over samples need a vertical force of F body weights (default 0.2)")
    p.add_argument("--shape-end", choices=[e.value for e in ShapeEnd],
                   default="second_force_peak", help="where the roll-over shape ends (default: the second "
                   "peak of the vertical force, about opposite heel contact)")
    p.add_argument("--plate-height", type=float, default=0.0, metavar="M",
                   help="height of the force plate's surface in the marker frame (m, default 0)")
    p.add_argument("--plot", metavar="FILE", help="write the shape, the fits and the forces to FILE (PNG)")
    p.add_argument("--foot-table", metavar="FILE", help="write the --kind fit as a problem file's foot table")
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
    p.add_argument("--mass", type=float, default=None, metavar="KG", help="body mass, with a measured trial")
    p.add_argument("--stance", type=int, default=0, help="which complete stance of the trial (default 0)")
    p.add_argument("--no-guidelines", action="store_true",
                   help="fit even if the pylon or the sole length break guidelines 2 and 3")
    p.add_argument("--json", action="store_true", help="print the result as one JSON object")
    p.set_defaults(run=cmd_fit_foot)

    p = sub.add_parser("sweep", help="solve every point of a sweep file on Dask (resumable)")
    p.add_argument("sweep", help="a sweep file (gaitopt.sweep docstring)")
    p.add_argument("--out", required=True, metavar="DIR", help="the Parquet dataset (one file per batch)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler (Dask's configuration applies, TLS included); default: a "
                        "local cluster on 127.0.0.1")
    p.add_argument("--workers", type=int, default=2, help="worker processes of the local cluster (default 2)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON, no progress bar")
    p.set_defaults(run=cmd_sweep)

    p = sub.add_parser("sweep-report", help="the standard figures of a sweep's dataset")
    p.add_argument("dir", help="the sweep's output directory")
    p.add_argument("--out", default=None, help="where to write the figures (default: DIR)")
    p.set_defaults(run=cmd_sweep_report)

    p = sub.add_parser("basin", help="the basin of attraction of a gait in a 2-D slice (thesis Fig 3.9)")
    with_problem(p)
    p.add_argument("--grid", type=int, default=41, help="points along each axis (default 41)")
    p.add_argument("--steps", type=int, default=40, help="steps simulated at most per state (default 40)")
    p.add_argument("--plane", default="stance_angle,stance_rate",
                   help="the two varied coordinates of the post-impact state, the rest on the gait "
                        "(default stance_angle,stance_rate)")
    p.add_argument("--span", default="0.1,0.5", help="half-widths along the two axes (rad, rad/s; default 0.1,0.5)")
    p.add_argument("--plot", metavar="FILE", help="write the basin figure (PNG)")
    p.add_argument("--workers", type=int, default=0, help="run the chunks on a local Dask cluster of N workers")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run the chunks on this Dask scheduler")
    p.add_argument("--json", action="store_true")
    p.set_defaults(run=cmd_basin)

    p = sub.add_parser("reference", help="write docs/reference (keys and commands) from the code")
    p.add_argument("--check", action="store_true", help="only check that the committed pages are current")
    p.set_defaults(run=cmd_reference)

    p = sub.add_parser("bench", help="time gaitopt's methods against the obvious alternatives")
    p.add_argument("--json", action="store_true")
    p.add_argument("--quick", action="store_true", help="fewer repetitions")
    p.set_defaults(run=cmd_bench)
    return parser


def _join_negative_values(argv: list[str]) -> list[str]:
    """Let '--state -0.27,0.27,1.09,0.38' through: argparse would take the value for an option."""
    joined, i = [], 0
    while i < len(argv):
        if argv[i] == "--state" and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            joined.append(f"--state={argv[i + 1]}")
            i += 2
        else:
            joined.append(argv[i])
            i += 1
    return joined


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_join_negative_values(sys.argv[1:] if argv is None else argv))
    try:
        return args.run(args)
    except (ProblemError, UsageError, GaitError, TrialError) as error:
        print(f"gaitopt: error: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
