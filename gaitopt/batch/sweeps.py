"""Studies at scale: a sweep file's points solved on Dask, resumable (`gaitopt sweep`).

A sweep file (TOML) names a base problem and what varies:

    name = "population"
    base = "../amputee_mid.toml"        # relative to the sweep file
    task = "symmetrize"                 # solve | symmetrize | continue
    seed = 1                            # for sampled values
    batch_size = 10                     # points per Dask task

    [set]                               # dotted keys applied to the base first
    "legs.prosthetic.foot.forefoot_arc" = 0.17

    [population]                        # optional: sampled persons
    count = 200
    "person.mass" = {distribution = "normal", mean = 80.0, std = 12.0, low = 55.0, high = 110.0}
    "person.leg_length" = {distribution = "uniform", low = 0.85, high = 1.0}

    [[vary]]                            # each: values, grid [start, stop, count], or a distribution
    key = "legs.prosthetic.prosthesis_mass"
    values = [1.0, 1.4, 2.0]

    [task_options]                      # per task (see `TASK_OPTIONS`)
    target = "interleg"

Points are the product of the population samples (or one base person) and the
`vary` values.  A sampled person keeps the base person's segment proportions:
segment masses scale with the total mass and centre-of-mass heights with the leg
length (the way Table 4.1's three persons relate to Armstrong's proportions).

Each point's problem is resolved in full (`Problem.raw` after every override) and
hashed with the task: the key of its row.  Results go to DIR as a Parquet dataset,
one file per finished batch, written to a temporary name and renamed (atomic on
POSIX), so the dataset is readable at any moment.  A re-run skips every key
already in DIR, so an interrupted sweep resumes, and changing the base problem
recomputes only the points whose resolved problem changed.

Dask: without a scheduler address a `LocalCluster` of worker processes on this
machine, listening on 127.0.0.1 only, dashboard off; with one, `Client(address)`
and Dask's own configuration (its TLS settings included).  gaitopt opens no port
of its own.  A batch is a pure function of its points: if a worker dies, Dask
runs the batch again elsewhere and only the client writes results, once per
batch, so no point is lost or written twice.  The CasADi model is built once per
foot structure per worker process: gaitopt's model caches are module-level and
keyed by structure, never by numbers (`walker.step_functions`,
`integrator.integrators`), so every later batch on that worker reuses them, and a
batch that moves to another worker builds the model there once.  The shooting
systems derived from it are cached per structure and mesh plan (the phases a gait
visits and power-of-two Runge-Kutta step counts, `shooting.shooting_system`), so a
population reuses a few dozen of them rather than building one per point.
"""

from __future__ import annotations

import contextlib
import gc
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from gaitopt.base import interrupts
from gaitopt.base.files import atomic_path
from gaitopt.batch.dataset import (
    Dataset,
    batch_files,
    read_dataset_files,
    set_aside,
    write_batch,
    write_point_order,
)
from gaitopt.batch.sweep_files import Sweep
from gaitopt.batch.tasks import run_batch


@dataclass
class SweepReport:
    total: int
    skipped: int
    computed: int = 0
    failed: int = 0
    seconds: float = 0.0
    files: list[str] = field(default_factory=list)
    set_aside: list[str] = field(default_factory=list)
    """Unreadable batch files renamed out of the dataset; their points were recomputed."""
    peak_worker_memory_mb: float = math.nan
    """The largest peak resident memory of a worker process over the points computed (MB)."""

    def to_dict(self) -> dict:
        return {"total": self.total, "skipped": self.skipped, "computed": self.computed, "failed": self.failed,
                "seconds": self.seconds, "batch_files": len(self.files), "set_aside": self.set_aside,
                "peak_worker_memory_mb": self.peak_worker_memory_mb}


def local_cluster(workers: int):
    """A LocalCluster of `workers` single-threaded worker processes, every socket on
    127.0.0.1 (scheduler, workers, and the scheduler's small HTTP server on a free port;
    the Bokeh dashboard is not installed, so there is none)."""
    import logging

    from distributed import LocalCluster

    # Ctrl-C is the client's to handle (it shuts the cluster down and keeps the finished
    # batches): the worker processes ignore it (`ignored_by_new_processes`).  The
    # cluster's own logs are silenced too: tasks cancelled by the shutdown, and a worker's
    # heartbeat meeting the closed scheduler as the cluster shuts down (a new user's trial
    # saw its CommClosedError traceback, logged at ERROR, after a sweep that succeeded).  A
    # failure that matters reaches the client: a point's error is its row, a lost worker
    # Dask's KilledWorker.
    try:
        with interrupts.ignored_by_new_processes():
            return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                dashboard_address="127.0.0.1:0", worker_dashboard_address="127.0.0.1:0",
                                silence_logs=logging.CRITICAL)
    except Exception:
        # A SIGTERM to the process group (`timeout`'s) stops the starting workers too: the
        # cluster's failure is the interruption, not an error of its own.
        if interrupts.pending():
            raise KeyboardInterrupt from None
        raise


class SchedulerError(RuntimeError):
    """A Dask scheduler that cannot be reached, or has no workers, within the timeout."""


class SchedulerAddressError(ValueError):
    """A scheduler address Dask cannot parse (bad input, where `SchedulerError` is none)."""


class SweepFolderError(RuntimeError):
    """An output folder that holds rows of points that are not this sweep's."""


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int = 2, connect_timeout: float = 10.0):
    """A Dask client: of the scheduler at `scheduler` (Dask's configuration applies), or
    of a `local_cluster` of `workers` processes, closed on exit.  A scheduler that does
    not answer, or has no worker, within `connect_timeout` seconds is a SchedulerError
    (a bad address, a SchedulerAddressError)."""
    from distributed import Client

    if scheduler:
        try:
            client = Client(scheduler, timeout=connect_timeout)
        except OSError as error:
            failure = SchedulerError(f"the Dask scheduler at {scheduler} does not answer ({error})")
        except ValueError as error:   # an address Dask cannot parse
            failure = SchedulerAddressError(str(error))
        else:
            failure = None
        if failure is not None:
            # The half-made Client closes its event loop when it is collected: here, not within a
            # later LocalCluster's start, where its __del__ took Dask's loop lock again and a
            # test run hung.  (The new exceptions hold no traceback into its frames.)
            gc.collect()
            raise failure
        with client:
            try:
                client.wait_for_workers(1, timeout=connect_timeout)
            except TimeoutError:
                raise SchedulerError(f"the Dask scheduler at {scheduler} has no workers (waited "
                                     f"{connect_timeout:g} s)") from None
            yield client
        return
    with local_cluster(workers) as cluster, Client(cluster) as client:
        yield client


def run_sweep(sweep: Sweep, out, client=None, scheduler: str | None = None, workers: int = 2,
              progress=None, retry_failed: bool = False, connect_timeout: float = 10.0) -> SweepReport:
    """Run every point not yet in `out` (module docstring); with `retry_failed` also the
    points whose rows failed.  A folder holding rows of points not in `sweep` is refused
    (`SweepFolderError`) before any work.  `client`: an existing Dask client; else `scheduler` (an
    address) or a local cluster of `workers` processes.  Unreadable batch files are set
    aside (`set_aside`, listed in the report) and their points computed again.
    `progress(done, failed, total)` is called after each batch."""
    from distributed import as_completed

    out = Path(out)
    dataset = read_dataset_files(out, columns=["key", "status"]) if out.exists() else Dataset((), ())
    # A folder of other files (`--out /`, a project's folder) is no dataset: its batches
    # would be mixed into it (a new user's trial wrote three into /).
    others = sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) if out.is_dir() else []
    if others and not batch_files(out) and not dataset.corrupt:
        raise SweepFolderError(f"{out} holds {len(others)} files and folders ({', '.join(others[:3])}"
                               f"{', ...' if len(others) > 3 else ''}) and no sweep's batches: give a new or empty "
                               "folder, or a sweep's dataset to resume")
    # Rows of other points (another sweep, or this one before its file changed) would be
    # mixed into this sweep's dataset unnoticed.
    foreign = dataset.keys() - {p.key for p in sweep.points}
    if foreign:
        raise SweepFolderError(f"{out} holds {len(foreign)} rows of points that are not in {sweep.name} "
                               "(another sweep, or this one before its file changed): give another --out, "
                               "or remove that folder's batch files")
    done = dataset.keys(failed=not retry_failed)
    todo = [p for p in sweep.points if p.key not in done]
    report = SweepReport(len(sweep.points), len(sweep.points) - len(todo))
    report.set_aside = [str(p) for p in set_aside(dataset.corrupt)]
    start = time.perf_counter()
    if progress:
        progress(report.skipped, 0, report.total)
    order = [p.key for p in sweep.points]   # the rows' places, as of this run (`write_point_order`)
    if not todo:
        if out.is_dir():
            write_point_order(out, order)
        return report
    written = []
    with contextlib.ExitStack() as stack:
        if client is None:
            client = stack.enter_context(dask_client(scheduler, workers, connect_timeout))
        try:
            futures = [client.submit(run_batch, batch, sweep.task, sweep.options, pure=False, retries=3)
                       for batch in sweep.batches(todo)]
            stack.enter_context(interrupts.immediate())   # the wait below never reaches a check
            for future in as_completed(futures):
                rows = future.result()
                if not written:
                    write_point_order(out, order)
                written.append(write_batch(out, rows))
                report.files.append(str(written[-1]))
                report.computed += len(rows)
                peaks = [report.peak_worker_memory_mb, *(r["peak_memory_mb"] for r in rows)]
                report.peak_worker_memory_mb = max(filter(math.isfinite, peaks), default=math.nan)
                report.failed += sum(1 for r in rows if r["status"] != "converged")
                if progress:
                    progress(report.computed + report.skipped, report.failed, report.total)
        finally:
            report.seconds = time.perf_counter() - start
            if retry_failed:
                _drop_superseded(out, written)
    return report


def _drop_superseded(out: Path, written: list[Path]) -> None:
    """Rewrite the older batch files without the rows that the batches `written` now
    replace (retried points), so that the dataset keeps one row per point."""
    import pyarrow.parquet as pq

    fresh = set()
    for path in written:
        fresh.update(pq.read_table(path, columns=["key"]).column("key").to_pylist())
    for path in batch_files(out):
        if path in written:
            continue
        table = pq.read_table(path)
        keep = [k not in fresh for k in table.column("key").to_pylist()]
        if all(keep):
            continue
        if not any(keep):
            path.unlink()
            continue
        with atomic_path(path) as tmp:
            pq.write_table(table.filter(keep), tmp)
