"""Batch work: sweep (a sweep file's points on Dask, resumable), sweep-report and
sweep-export, and basin (a basin of attraction's grid of walks, on Dask if asked)
(docs/reference/commands.md)."""

from __future__ import annotations

import contextlib
import math
import sys
from pathlib import Path

import numpy as np

from gaitopt.base.tables import write_csv
from gaitopt.batch.dataset import done_keys, export_rows, read_dataset_files
from gaitopt.batch.sweep_files import load_sweep
from gaitopt.batch.sweeps import (
    SchedulerAddressError,
    SchedulerError,
    SweepFolderError,
    run_sweep,
)
from gaitopt.cli.common import (
    POSITIVE,
    Failure,
    Interrupted,
    UsageError,
    add_problem,
    add_quiet,
    counted,
    figure_file,
    integer,
    load_problem,
    output_file,
    output_folder,
    print_json,
    progress_bar,
    unwalkable,
)


def register(sub) -> None:
    p = sub.add_parser("sweep", help="solve every point of a sweep file on Dask (resumable)")
    p.add_argument("sweep", help="a sweep file (gaitopt.batch.sweeps docstring), or a shipped one's name")
    p.add_argument("--out", required=True, metavar="DIR", help="the Parquet dataset (one file per batch)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="a running Dask scheduler (Dask's configuration applies, TLS included); default: a "
                        "local cluster on 127.0.0.1")
    p.add_argument("--workers", type=integer(1), default=2, help="worker processes of the local cluster (default 2)")
    p.add_argument("--connect-timeout", type=POSITIVE, default=10.0, metavar="S",
                   help="give up on a scheduler that does not answer, or has no workers, within S seconds "
                   "(default 10)")
    p.add_argument("--retry-failed", action="store_true",
                   help="also recompute the points whose rows failed in an earlier run")
    p.add_argument("--json", action="store_true", help="print the summary as JSON, no progress bar")
    p.set_defaults(run=cmd_sweep)

    p = sub.add_parser("sweep-report", help="the standard figures of a sweep's dataset")
    p.add_argument("dir", help="the sweep's output directory")
    p.add_argument("--out", default=None, help="where to write the figures (default: DIR)")
    p.set_defaults(run=cmd_sweep_report)

    p = sub.add_parser("sweep-export", help="a sweep's dataset as one CSV table, one row per point")
    p.add_argument("dataset", help="the sweep's output directory (its batch-*.parquet files)")
    p.add_argument("--csv", required=True, metavar="FILE",
                   help="the table to write (.csv; columns and units: docs/problem-files.md)")
    p.set_defaults(run=cmd_sweep_export)

    from gaitopt.periodic.basins import MAX_GRID

    p = sub.add_parser("basin", help="the basin of attraction of a gait in a 2-D slice (thesis Fig 3.9)")
    add_problem(p)
    p.add_argument("--grid", type=integer(2, MAX_GRID), default=41,
                   help=f"points along each axis (default 41, at most {MAX_GRID})")
    p.add_argument("--steps", type=integer(1), default=40, help="steps simulated at most per state (default 40)")
    p.add_argument("--plane", default="stance_angle,stance_rate",
                   help="the two varied coordinates of the post-impact state (default stance_angle,stance_rate); "
                        "a rate not varied stays on the gait, the leg angle not varied is solved so that the "
                        "trailing foot is on the slope, as after every heel strike")
    p.add_argument("--span", default="0.1,0.5", help="half-widths along the two axes (rad, rad/s; default 0.1,0.5)")
    p.add_argument("--plot", metavar="FILE", help="write the basin figure (PNG (300 dpi), PDF or SVG by the file's suffix)")
    p.add_argument("--workers", type=integer(0), default=0,
                   help="run the chunks on a local Dask cluster of N workers (default 0: in this process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run the chunks on this Dask scheduler")
    p.add_argument("--connect-timeout", type=POSITIVE, default=10.0, metavar="S",
                   help="give up on a scheduler that does not answer, or has no workers, within S seconds")
    p.add_argument("--json", action="store_true",
                   help="print the slice as one JSON object: its axes (rad, rad/s), the gait's point, the area and "
                        "counts, and every state's outcome, attractor period and steps, one row per value of axis_y")
    add_quiet(p)
    p.set_defaults(run=cmd_basin)


@contextlib.contextmanager
def scheduler_failures(scheduler: str | None):
    """A scheduler that does not answer, or has no workers, as exit 1; an address Dask cannot
    parse as bad input (sweep and basin)."""
    try:
        yield
    except SchedulerAddressError as error:
        raise UsageError(f"--scheduler {scheduler}: {error}") from None
    except SchedulerError as error:
        raise Failure(str(error)) from None


def cmd_sweep(args) -> int:
    out = output_folder(args.out)
    sweep = load_sweep(args.sweep)
    for line in sweep.warnings():
        print(f"gaitopt: warning: {line}", file=sys.stderr)
    bars = []

    def progress(done, failed, total):
        if not bars:   # the first call: the points already done, before any batch
            bars.append(progress_bar(not args.json, total=total, initial=done, unit="points"))
        elif bars[0] is not None:
            bars[0].update(done - bars[0].n)
            bars[0].set_postfix_str(f"failed {failed}")

    try:
        with scheduler_failures(args.scheduler):
            report = run_sweep(sweep, out, scheduler=args.scheduler, workers=args.workers, progress=progress,
                               retry_failed=args.retry_failed, connect_timeout=args.connect_timeout)
    except SweepFolderError as error:
        raise UsageError(f"--out {args.out}: {error}") from None
    except KeyboardInterrupt:
        # Counted in the folder: a batch can be written just before the Ctrl-C is seen.
        kept = len(done_keys(out))
        if not kept:
            raise Interrupted(f"no batch had finished: nothing was written to {out}") from None
        raise Interrupted(f"the finished batches ({kept} of {len(sweep.points)} points) are in {out}; run the same "
                          "command again to compute the rest") from None
    finally:
        if bars and bars[0] is not None:
            bars[0].close()
    for path in report.set_aside:
        print(f"gaitopt: warning: an unreadable batch file was set aside as {path}; its points were "
              "computed again", file=sys.stderr)
    summary = {"sweep": sweep.source, "out": str(out), **report.to_dict()}
    if args.json:
        print_json(summary)
    else:
        print(f"{sweep.name}: {counted(report.total, 'point')}, {report.skipped} already in {out}, {report.computed} "
              f"computed ({report.failed} failed) in {report.seconds:.1f} s"
              + (f", peak memory of a worker {report.peak_worker_memory_mb:.0f} MB"
                 if report.peak_worker_memory_mb == report.peak_worker_memory_mb else ""))
    if report.computed and report.failed == report.computed and report.skipped == 0:
        raise Failure(f"{sweep.name}: every point failed (their reasons are in the 'reason' column of {out})")
    if report.computed == 0 and report.total and not read_dataset_files(out, columns=["key", "status"]).keys(False):
        # A run again over a dataset of failed rows only: still no solution (--retry-failed computes them again).
        raise Failure(f"{sweep.name}: every point failed in an earlier run (their reasons are in the 'reason' "
                      f"column of {out}; --retry-failed computes them again)")
    return 0


def cmd_sweep_report(args) -> int:
    from gaitopt.plots.sweeps import sweep_figures

    rows = _read_sweep(args.dir)
    target = output_folder(args.dir if args.out is None else args.out)
    rows = sorted(rows, key=lambda r: r["key"])
    print(f"wrote {export_table(target / 'points.csv', rows)}")   # the table sweep-export writes
    for path in sweep_figures(rows, target):
        print(f"wrote {path}")
    return 0


def _read_sweep(folder: str):
    """The readable rows of a sweep folder, the unreadable batch files warned about."""
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{folder}: a file, not a sweep folder (the --out folder of `gaitopt sweep`)")
    if not path.is_dir():
        raise UsageError(f"{folder}: no such sweep folder")
    dataset = read_dataset_files(path)
    for bad in dataset.corrupt:
        print(f"gaitopt: warning: {bad} is not a readable batch file (truncated or not Parquet): left out; "
              "`gaitopt sweep` on the same folder recomputes its points", file=sys.stderr)
    if not dataset.rows:
        raise UsageError(f"{folder}: no finished batches (batch-*.parquet) in it")
    return dataset.rows


def export_table(target, rows):
    """Write a sweep's rows as its table (`export_rows`: in point order, a column per
    multiplier); returns the path."""
    rows = export_rows(rows)
    columns = list(dict.fromkeys(k for row in rows for k in row))
    return write_csv(target, rows, [c for c in columns if not c.endswith("_version")])


def cmd_sweep_export(args) -> int:
    target = output_file(args.csv, "--csv", (".csv",))
    rows = _read_sweep(args.dataset)
    export_table(target, rows)
    failed = sum(r.get("status") != "converged" for r in rows)
    print(f"{counted(len(rows), 'point')} ({failed} failed) written to {target}")
    return 0


def cmd_basin(args) -> int:
    from gaitopt.cli.gait import gait_headline
    from gaitopt.periodic.basins import COORDINATES, BasinSettings, basin
    from gaitopt.periodic.orbit import solve

    plot = figure_file(args.plot)
    plane = tuple(v.strip() for v in args.plane.split(","))
    try:
        span = tuple(float(v) for v in args.span.split(","))
    except ValueError:
        raise UsageError(f"--span {args.span!r}: two numbers, the half-widths along the plane's axes") from None
    if len(plane) != 2 or any(p not in COORDINATES for p in plane) or len(span) != 2:
        raise UsageError(f"--plane {args.plane!r} --span {args.span!r}: two of {', '.join(COORDINATES)} and two "
                         "half-widths")
    if not all(np.isfinite(span)) or min(span) <= 0:
        raise UsageError(f"--span {args.span!r}: the half-widths must be finite and > 0")
    if len(set(plane)) != 2:
        raise UsageError(f"--plane {args.plane!r}: two different coordinates")
    if any(name.endswith("_angle") and width >= math.pi / 2 for name, width in zip(plane, span)):
        raise UsageError(f"--span {args.span!r}: a leg angle's half-width must be below pi/2 rad (a leg within "
                         "+-pi/2 of the slope normal)")
    if {"stance_angle", "swing_angle"} == set(plane):
        raise UsageError(f"--plane {args.plane!r}: a post-impact state has the trailing foot on the slope, which "
                         "ties the two leg angles together; vary one angle and a rate")
    settings = BasinSettings(grid=args.grid, steps=args.steps, plane=plane, span=span)
    problem = load_problem(args)
    bar = progress_bar(not (args.json or args.quiet), total=args.grid * args.grid, unit="states",
                       desc="basin")

    def progress(done: int, total: int) -> None:   # chunks done -> states simulated
        bar.update(min(done * settings.chunk, bar.total) - bar.n)
    try:
        gait = solve(problem)
        if not gait.converged:
            raise Failure(f"{problem.name}: no gait to draw the basin of: {gait.reason}")
        if (no_walk := unwalkable(gait.ground_contact, f"{problem.name}: the period-{gait.period} gait, whose "
                                  "basin this would be,")) is not None:
            raise no_walk   # as solve exits 1 for it, and a sweep's basin row fails
        if args.scheduler or args.workers:
            from gaitopt.batch.sweeps import dask_client

            # as sweep says it (an outside trial: an internal error)
            with scheduler_failures(args.scheduler), \
                    dask_client(args.scheduler, args.workers or 2, args.connect_timeout) as client:
                result = basin(gait, settings, client, progress if bar else None)
        else:
            result = basin(gait, settings, progress=progress if bar else None)
    except KeyboardInterrupt:
        raise Interrupted("nothing was written (the basin is written when it is complete)") from None
    finally:
        if bar is not None:
            bar.close()
    if plot:
        from gaitopt.plots.gaits import basin_figure

        basin_figure(result, plot)
    summary = {"problem": problem.name, "grid": args.grid, "steps": args.steps,
               "gait_period": gait.period, "gait_walked": gait.walked, **result.to_dict()}
    if args.json:
        print_json(summary)
    else:
        print(f"{problem.name}: basin of the {gait_headline(gait)}: area {result.area:.4f} of the "
              f"{plane[0]}-{plane[1]} slice; " + ", ".join(f"{k} {v}" for k, v in result.counts().items()))
        if not gait.stable:
            print("(an unstable gait attracts no open set of states, so its basin has no area; the counts say "
                  "where the walks from around it end)")
        if plot:
            print(f"basin figure written to {plot}")
    return 0
