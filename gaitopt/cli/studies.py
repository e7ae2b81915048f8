"""The thesis' studies and the benchmarks: figures-ch3/4/5, stability-regions, powered-study,
pivot-study, bench; and the generated reference pages (reference)."""

from __future__ import annotations

import importlib
import sys

from gaitopt.cli.common import (
    Failure,
    Interrupted,
    UsageError,
    add_quiet,
    folder_snapshot,
    integer,
    output_folder,
    print_json,
    task_progress,
    written_since,
)

FIGURE_SETS = {"3": "gaitopt.studies.chapter3_report", "4": "gaitopt.studies.chapter4_report",
               "5": "gaitopt.studies.chapter5"}
"""The module of each chapter's figure set: its `run_all` and `write_report`."""


def register(sub) -> None:
    # (command, what it does, `make` target, results folder, what --quick leaves out, study module)
    studies = [(f"figures-ch{chapter}", what, f"figures-ch{chapter}", f"results/ch{chapter}", quick,
                FIGURE_SETS[chapter]) for chapter, what, quick in (
        ("3", "the thesis' Chapter 3 figure set by continuation", "the mass-ratio diagram only"),
        ("4", "the thesis' Chapter 4 figure set (amputee symmetry)", "without the Fig 4.7 loci"),
        ("5", "the thesis' Chapter 5 figure set (roll-over shape and ground reaction forces from measured "
         "gait)", "the same (every part is quick)"))]
    studies += [
        ("critical-values", "Chapter 3's critical values with exact rolling and the A4 limit of the thesis' pivot "
         "model, for every foot length and reading of delta (results/ch3/critical; refreshes results/ch3/REPORT.md "
         "if it is there)", "critical-values", "results/ch3/critical", "the critical mass ratio at 16 cm only",
         "gaitopt.studies.critical_values_report"),
        ("stability-regions", "stability regions in two parameters: curves of period doublings and the "
         "branches across them (results/regions)", "regions", "results/regions",
         "the (slope, mass ratio) region only", "gaitopt.studies.stability_regions"),
        ("powered-study", "powered walking against Kuo (2002): push-off against a torque on the stance leg, "
         "the collision's fourth power of step length, and the amputee on level ground (results/powered)",
         "powered", "results/powered", "four speeds and step lengths, the mid amputee at one speed",
         "gaitopt.studies.powered_walking")]
    for command, what, target, folder, quick, module in studies:
        p = sub.add_parser(command, help=what)
        p.add_argument("--out", required=True, metavar="FOLDER", help=f"output folder (`make {target}` writes "
                       f"{folder})")
        p.add_argument("--quick", action="store_true", help=quick)
        p.add_argument("--report-only", action="store_true", help="only write REPORT.md again from the tables "
                       "already in FOLDER (seconds, no solves)")
        add_workers(p)
        add_quiet(p)
        p.set_defaults(run=cmd_figure_set, study=module)

    p = sub.add_parser("pivot-study", help="the pivot model's convergence studies (results/pivots)")
    p.add_argument("study", choices=["disk", "walker", "cost", "report", "all"])
    p.add_argument("--out", required=True, metavar="FOLDER", help="output folder (`make pivots` writes "
                   "results/pivots)")
    p.add_argument("--quick", action="store_true", help="six pivot counts from 10 to 320 only")
    add_workers(p)
    add_quiet(p)
    p.set_defaults(run=cmd_pivot_study)

    p = sub.add_parser("reference", help="write docs/reference (keys, commands, Python API) from the code")
    p.add_argument("--check", action="store_true", help="only check that the committed pages are current")
    p.set_defaults(run=cmd_reference)

    p = sub.add_parser("bench", help="time gaitopt's methods against the obvious alternatives")
    p.add_argument("--json", action="store_true",
                   help="print every case as JSON: its times (s), the ratio and its checks, keyed by the case")
    p.add_argument("--quick", action="store_true",
                   help="fewer repetitions, and smaller continuation and locus cases")
    p.set_defaults(run=cmd_bench)


def add_workers(p) -> None:
    p.add_argument("--workers", type=integer(1), default=None, metavar="N",
                   help="processes for the independent parts (default: GAITOPT_WORKERS, else every core)")


def workers_of(args) -> int:
    """--workers, else GAITOPT_WORKERS, else every core; a bad GAITOPT_WORKERS is bad input."""
    from gaitopt.studies.parallel import default_workers

    try:
        return args.workers or default_workers()
    except ValueError as error:
        raise UsageError(str(error)) from None


def cmd_figure_set(args) -> int:
    """Run a study module's `run_all` with a progress bar, then its `write_report`."""
    out = output_folder(args.out)
    study = importlib.import_module(args.study)
    if args.report_only:
        if not any(out.glob("*.csv")):   # a report of nothing: every table "not computed"
            raise UsageError(f"{out}: no tables of {args.command} to report from; run it without --report-only "
                             "first")
        try:
            print(f"wrote {study.write_report(out)}")
        except (FileNotFoundError, KeyError) as error:
            raise UsageError(f"{out}: no tables of {args.command} to report from ({error}); run it without "
                             "--report-only first") from None
        return 0
    progress, close = task_progress(not args.quiet, unit="parts", desc=args.command)
    before = folder_snapshot(out)
    try:
        paths = study.run_all(out, quick=args.quick, progress=progress, workers=workers_of(args))
        close()   # the bar ends before the list of files, not in the middle of its first line
        for path in paths:
            print(f"wrote {path}")
        report = study.write_report(out)
    except KeyboardInterrupt:
        raise written_since(out, before) from None
    finally:
        close()
    print(f"wrote {report}")
    return 0


def cmd_pivot_study(args) -> int:
    from gaitopt.studies import pivot_report, pivot_study

    out = output_folder(args.out)
    workers = workers_of(args)
    runs = {"disk": lambda: pivot_study.run_disk(out, quick=args.quick),
            "walker": lambda: pivot_study.run_walker(out, quick=args.quick, progress=progress, workers=workers),
            "cost": lambda: pivot_study.run_cost(out, quick=args.quick, workers=workers)}
    selected = list(runs) if args.study == "all" else [args.study] if args.study != "report" else []
    progress, close = task_progress(not args.quiet, unit="parts", desc="pivot-study")
    before = folder_snapshot(out)
    written = []
    try:
        for name in selected:
            # the walker study reports its cases; the disk and cost studies are one part each
            written += runs[name]()
            if progress and name != "walker":
                progress(name)
        if args.study in ("all", "report"):
            written.append(pivot_report.write_report(out))
    except KeyboardInterrupt:
        raise written_since(out, before) from None
    finally:
        close()   # the bar ends before the list of files, not in the middle of its line
    for path in written:
        print(f"wrote {path}")
    return 0


def cmd_reference(args) -> int:
    from gaitopt.cli.reference import DOCS, stale_pages, write_pages

    if args.check:
        stale = stale_pages(args.parser, DOCS)
        if stale:
            raise Failure(f"docs/reference is out of date: {', '.join(stale)} (run `gaitopt reference`)")
        return 0
    for path in write_pages(args.parser, DOCS):
        print(f"wrote {path}")
    return 0


def cmd_bench(args) -> int:
    from gaitopt.studies.bench import run_benchmarks

    try:
        report = run_benchmarks(quick=args.quick)
    except KeyboardInterrupt:
        raise Interrupted("nothing was written (bench prints its timings when all are done)") from None
    if args.json:
        print_json(report)
        return 0
    for case in report["timings"] + report["cases"]:
        print(f"{case['name']}:")
        print("    " + ", ".join(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}"
                                  for k, v in case.items() if k != "name"))
    sys.stdout.flush()
    return 0
