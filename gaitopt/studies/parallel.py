"""Independent parts of a figure set on several cores (docs/performance.md).

A figure set is many independent computations (one continuation per diagram, legend
and direction; one symmetry locus per person, gain and target).  `parallel_map` runs
them in worker processes, one per core by default (`workers`), and returns their
results in the order of the inputs, so the tables and figures are those of a serial
run.  Each worker builds the CasADi functions it needs once and keeps them for its
next parts, and runs BLAS on one thread (`gaitopt.base.threads`).  With one worker (or
one part) nothing is started: the parts run here.  Parts of several kinds share one
stage as `StagePart`s (`parallel_parts`).

Ctrl-C belongs to the main process: the workers ignore it, and the main process
cancels what has not started, stops the workers and raises KeyboardInterrupt, so a
command keeps the files it had written and says where.  With a `PartialTable`, the
rows of the parts that had finished are written too, so that minutes of finished
continuations are not lost with the stage (the complete stage removes that file).
"""

from __future__ import annotations

import os
import signal
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Callable, Iterable, TypeVar

from gaitopt.base import interrupts
from gaitopt.base.tables import write_csv
from gaitopt.base.threads import one_blas_thread

Item = TypeVar("Item")
Result = TypeVar("Result")

WORKERS_VARIABLE = "GAITOPT_WORKERS"
"""The environment variable that sets the default number of workers (default: the cores)."""


def default_workers() -> int:
    """`GAITOPT_WORKERS` if set (>= 1), else the number of cores this process may use."""
    value = os.environ.get(WORKERS_VARIABLE)
    if value:
        try:
            workers = int(value)
        except ValueError:
            raise ValueError(f"{WORKERS_VARIABLE}={value!r}: must be a whole number >= 1") from None
        if workers < 1:
            raise ValueError(f"{WORKERS_VARIABLE}={value!r}: must be a whole number >= 1")
        return workers
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:   # not on Linux
        return max(1, os.cpu_count() or 1)


def part_rows(result) -> list[dict]:
    """A part's rows: one row (a dict), or the rows in a list or tuple of results (a list
    of rows; a summary row beside its table); none in anything else (the path of a figure
    the part drew, whose file the part wrote)."""
    if isinstance(result, dict):
        return [result]
    if isinstance(result, (list, tuple)):
        return [row for item in result for row in part_rows(item)]
    return []


@dataclass(frozen=True)
class PartialTable:
    """Where the finished parts go when Ctrl-C stops a stage: a CSV of their rows (`rows`
    of each result), in the order of the parts, each row with its part's name (`part`)."""

    path: Path
    rows: Callable[[object], list[dict]] = part_rows

    def write(self, finished: list[tuple[str, object]]) -> None:
        """The finished parts' rows (nothing when they have none; a folder that cannot be
        written loses them rather than hiding the interrupt behind another error)."""
        rows = [{"part": name, **row} for name, result in finished for row in self.rows(result)]
        if rows:   # parts that only drew figures have none; their files are their own
            try:
                write_csv(self.path, rows)
            except OSError:
                pass

    def remove(self) -> None:
        """The stage completed: an earlier interrupted run's partial table is superseded."""
        Path(self.path).unlink(missing_ok=True)


@dataclass(frozen=True)
class StagePart:
    """One independent computation of a figure set, `function(*args)`, named `name` in
    the progress and the partial table; a stage of parts of several kinds (continuations
    beside brute-force diagrams, say) shares the workers (`parallel_parts`)."""

    name: str
    function: Callable
    args: tuple = ()


def run_part(part: StagePart):
    """The part's result, `part.function(*part.args)`."""
    return part.function(*part.args)


def parallel_parts(*groups: list[StagePart], workers: int | None = None,
                   progress: Callable[[str], None] | None = None, partial: PartialTable | None = None) -> list[list]:
    """The results of each group of parts, in order: all the parts are one stage spread
    over `workers` processes (`parallel_map`), taken in order, so put the longest first."""
    parts = [part for group in groups for part in group]
    results = parallel_map(run_part, parts, workers, progress, lambda part: part.name, partial)
    by_group, start = [], 0
    for group in groups:
        by_group.append(results[start:start + len(group)])
        start += len(group)
    return by_group


ORPHAN_CHECK = 1.0
"""Seconds between a worker's checks that the process that started it is still there."""


def _start_worker() -> None:
    """A worker ignores Ctrl-C (the main process handles it), keeps BLAS to one thread
    (a worker per core: `one_blas_thread`) and ends when the main process is gone (killed,
    say: a worker waiting for its next part would otherwise wait for ever, holding its
    memory, gigabytes after a figure set's continuations)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    one_blas_thread()
    parent = os.getppid()

    def watch():
        while os.getppid() == parent:
            time.sleep(ORPHAN_CHECK)
        os._exit(1)

    threading.Thread(target=watch, name="gaitopt-orphan-watch", daemon=True).start()


def parallel_map(function: Callable[[Item], Result], items: Iterable[Item], workers: int | None = None,
                 progress: Callable[[str], None] | None = None,
                 describe: Callable[[Item], str] | None = None,
                 partial: PartialTable | None = None) -> list[Result]:
    """[function(item) for item in items], the items spread over `workers` processes.

    `function` must be a module-level function and the items and results picklable.
    `progress(text)` is called in this process as each part finishes, with
    `describe(item)` as its text.  An exception in a part is raised here, after the
    other running parts are cancelled.  On Ctrl-C the finished parts are written to
    `partial` (if given) before KeyboardInterrupt is raised.
    """
    items = list(items)
    workers = default_workers() if workers is None else workers
    if workers < 1:
        raise ValueError(f"workers = {workers!r}: must be >= 1")
    results: list = [None] * len(items)
    finished = [False] * len(items)
    name = describe or (lambda item: "part")
    try:
        _run_parts(function, items, workers, results, finished, progress, name)
    except KeyboardInterrupt:
        if partial is not None:
            partial.write([(name(item), result) for item, result, done in zip(items, results, finished) if done])
        raise
    if partial is not None:
        partial.remove()
    return results


def _run_parts(function, items, workers, results, finished, progress, name) -> None:
    """Fill `results` (and `finished`) as the parts finish, serially or on `workers` processes."""
    if workers == 1 or len(items) <= 1:
        for index, item in enumerate(items):
            results[index], finished[index] = function(item), True
            if progress is not None:
                progress(name(item))
        return
    # spawn, not fork: a forked CasADi (its threads, its memory pools) is not safe to use.
    executor = ProcessPoolExecutor(max_workers=min(workers, len(items)), mp_context=get_context("spawn"),
                                   initializer=_start_worker)
    try:
        with interrupts.ignored_by_new_processes():   # the workers start as the parts are submitted
            futures = {executor.submit(function, item): index for index, item in enumerate(items)}
        pending = set(futures)
        while pending:
            # In short waits, so that a Ctrl-C (a flag under `interrupts.deferred`) is seen.
            done, pending = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
            for future in done:
                index = futures[future]
                results[index], finished[index] = future.result(), True
                if progress is not None:
                    progress(name(items[index]))
            interrupts.check()
        executor.shutdown()
    except BaseException as error:
        # The running parts are stopped too (the executor has no public way to do it).
        processes = list((getattr(executor, "_processes", None) or {}).values())
        executor.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        # Then wait for the executor's own thread to see them end and close its pipes: left
        # running, it races Python's exit (a "Bad file descriptor" traceback at exit).
        executor.shutdown(wait=True)
        if isinstance(error, BrokenProcessPool):
            interrupts.check()   # a Ctrl-C that reached a worker before it could ignore it
        raise
