"""Batch work: sweep (a sweep file's points on Dask, resumable), sweep-report and
sweep-export (docs/reference/commands.md)."""

from __future__ import annotations

import sys
from pathlib import Path

from gaitopt.base.tables import write_csv
from gaitopt.batch.dataset import done_keys, export_rows, read_dataset_files
from gaitopt.batch.sweep_files import load_sweep
from gaitopt.batch.sweeps import SchedulerError, SweepFolderError, run_sweep
from gaitopt.cli.common import (
    POSITIVE,
    Failure,
    Interrupted,
    UsageError,
    integer,
    output_file,
    output_folder,
    print_json,
    progress_bar,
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
        report = run_sweep(sweep, out, scheduler=args.scheduler, workers=args.workers, progress=progress,
                           retry_failed=args.retry_failed, connect_timeout=args.connect_timeout)
    except SchedulerError as error:
        raise Failure(str(error)) from None
    except SweepFolderError as error:
        raise UsageError(f"--out {args.out}: {error}") from None
    except ValueError as error:   # an address Dask cannot parse
        if args.scheduler:
            raise UsageError(f"--scheduler {args.scheduler}: {error}") from None
        raise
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
        print(f"{sweep.name}: {report.total} points, {report.skipped} already in {out}, {report.computed} "
              f"computed ({report.failed} failed) in {report.seconds:.1f} s"
              + (f", peak memory of a worker {report.peak_worker_memory_mb:.0f} MB"
                 if report.peak_worker_memory_mb == report.peak_worker_memory_mb else ""))
    if report.computed and report.failed == report.computed and report.skipped == 0:
        raise Failure(f"{sweep.name}: every point failed (their reasons are in the 'reason' column of {out})")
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
    print(f"{len(rows)} points ({failed} failed) written to {target}")
    return 0
