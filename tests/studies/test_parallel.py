"""`parallel_map`: the results of a serial run, in order, on worker processes; a part's
error raised in the caller; the number of workers from GAITOPT_WORKERS; on Ctrl-C the
finished parts kept in their partial table."""

import math
import operator
import os
import signal
import time

import pytest

from gaitopt.base import interrupts
from gaitopt.base.tables import read_csv, write_csv
from gaitopt.base.threads import BLAS_VARIABLES
from gaitopt.studies.parallel import PartialTable, default_workers, parallel_map


def slow_rows(seconds: float) -> list[dict]:
    """A part of `seconds` that looks for Ctrl-C as gaitopt's own loops do."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        time.sleep(0.01)
        interrupts.check()
    return [{"seconds": seconds, "half": seconds / 2}]


def blas_threads(_) -> list[int]:
    """The thread counts of this process's BLAS libraries (NumPy's and SciPy's OpenBLAS)."""
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    from threadpoolctl import threadpool_info

    return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]


def test_a_worker_runs_blas_on_one_thread(monkeypatch):
    """A worker per core whose BLAS ran a thread per core would oversubscribe the cores
    (gaitopt.base.threads: a four-step continuation took 2-3 times as long).  The workers
    start without the variables this process has set, so the limit is their own."""
    for name in BLAS_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    for threads in parallel_map(blas_threads, [0, 1], workers=2):
        assert threads and all(count == 1 for count in threads), threads


@pytest.mark.parametrize("workers", [1, 2])
def test_results_in_the_order_of_the_items(workers):
    seen = []
    results = parallel_map(operator.neg, list(range(7)), workers=workers, progress=seen.append, describe=str)
    assert results == [-k for k in range(7)]
    assert sorted(seen) == sorted(str(k) for k in range(7))


def test_an_error_in_a_part_is_raised_here():
    with pytest.raises(ValueError, match="math domain error"):
        parallel_map(math.sqrt, [4.0, -1.0, 9.0], workers=2)


def test_workers_from_the_environment(monkeypatch):
    monkeypatch.setenv("GAITOPT_WORKERS", "3")
    assert default_workers() == 3
    for bad in ("0", "two"):
        monkeypatch.setenv("GAITOPT_WORKERS", bad)
        with pytest.raises(ValueError, match="GAITOPT_WORKERS"):
            default_workers()
    monkeypatch.delenv("GAITOPT_WORKERS")
    assert default_workers() >= 1
    with pytest.raises(ValueError, match="workers"):
        parallel_map(abs, [1, 2], workers=0)


def test_ctrl_c_stops_the_workers_at_once():
    """Under `deferred` (the gaitopt command) a Ctrl-C only sets a flag: the wait on the
    workers must look at it, not sit until parts of a minute each have finished."""
    import os
    import signal
    import threading
    import time

    from gaitopt.base import interrupts

    timer = threading.Timer(1.0, os.kill, (os.getpid(), signal.SIGINT))
    with pytest.raises(KeyboardInterrupt) as raised:
        with interrupts.deferred():
            timer.start()
            parallel_map(time.sleep, [60.0] * 3, workers=2)
    # Not the late interrupt `deferred` raises when the work ran to its end.
    assert not isinstance(raised.value, interrupts.LateInterrupt)


@pytest.mark.parametrize("workers", [1, 2])
def test_ctrl_c_keeps_the_finished_parts_in_the_partial_table(tmp_path, workers):
    partial = PartialTable(tmp_path / "parts.partial.csv")
    finished = []

    def progress(text):   # Ctrl-C once two parts have finished, while the long ones run
        finished.append(text)
        if len(finished) == 2:
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt):
        with interrupts.deferred():
            parallel_map(slow_rows, [0.02, 0.01, 60.0, 60.0], workers=workers, progress=progress,
                         describe=lambda seconds: f"{seconds} s", partial=partial)
    rows = read_csv(partial.path)
    assert [(row["part"], row["seconds"], row["half"]) for row in rows] == [("0.02 s", 0.02, 0.01),
                                                                             ("0.01 s", 0.01, 0.005)]


def test_a_completed_stage_removes_an_earlier_partial_table(tmp_path):
    partial = PartialTable(tmp_path / "parts.partial.csv")
    write_csv(partial.path, [{"part": "stale", "seconds": 1.0}])
    assert parallel_map(slow_rows, [0.0, 0.01], workers=1, partial=partial) == [slow_rows(0.0), slow_rows(0.01)]
    assert not partial.path.exists()


def test_the_partial_table_takes_the_rows_of_every_kind_of_part_result(tmp_path):
    """A table (rows), one row, a summary row beside its table, and a drawn figure's path
    (its file is the part's own output: no rows)."""
    partial = PartialTable(tmp_path / "parts.partial.csv")
    partial.write([("table", [{"x": 1.0}, {"x": 2.0}]), ("row", {"x": 3.0}),
                   ("summary and table", ({"x": 4.0}, [{"x": 5.0}])), ("figure", tmp_path / "figure.png"),
                   ("paths", [tmp_path / "a.csv", tmp_path / "a.png"])])
    rows = read_csv(partial.path)
    assert [(row["part"], row["x"]) for row in rows] == [("table", 1.0), ("table", 2.0), ("row", 3.0),
                                                         ("summary and table", 4.0), ("summary and table", 5.0)]


CTRL_C_AT_START = """
import os, signal, sys, threading, time
from gaitopt.base import interrupts
from gaitopt.studies.parallel import parallel_map
if __name__ == "__main__":
    delay = float(sys.argv[1])
    threading.Timer(delay, lambda: os.killpg(os.getpgid(0), signal.SIGINT)).start()
    try:
        with interrupts.deferred():
            parallel_map(time.sleep, [30.0, 30.0], workers=2)
    except KeyboardInterrupt:
        interrupts.quiet_exit()   # as the gaitopt command does after a Ctrl-C
        sys.exit(130)
"""


@pytest.mark.parametrize("delay", [0.05, 0.3, 1.0])
def test_a_ctrl_c_to_the_whole_group_while_the_workers_start_is_an_interrupt(tmp_path, delay):
    """A terminal's Ctrl-C reaches every process of the group: a worker still importing
    (before its initializer could ignore it) must not die of it and break the pool
    (BrokenProcessPool, reported as an internal error with the workers' tracebacks)."""
    import subprocess
    import sys

    script = tmp_path / "ctrl_c_at_start.py"
    script.write_text(CTRL_C_AT_START)
    done = subprocess.run([sys.executable, str(script), str(delay)], capture_output=True, text=True,
                          timeout=120, start_new_session=True)
    assert done.returncode == 130, done.stderr
    assert "Traceback" not in done.stderr


KILLED_MAIN = """
import time
from gaitopt.studies.parallel import parallel_map
if __name__ == "__main__":
    parallel_map(time.sleep, [30.0] * 4, workers=2)
"""


def test_the_workers_end_when_the_main_process_is_killed(tmp_path):
    """A figure set killed (SIGKILL, or SIGTERM, which Python does not clean up after) left
    its two workers waiting for their next part for ever, 2 GB each: a worker now ends
    within about `ORPHAN_CHECK` seconds of the main process."""
    import subprocess
    import sys

    import psutil

    script = tmp_path / "killed_main.py"
    script.write_text(KILLED_MAIN)
    main = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    workers = []
    while time.monotonic() < deadline and len(workers) < 2:
        time.sleep(0.2)
        workers = [p for p in psutil.Process(main.pid).children(recursive=True)
                   if "spawn_main" in " ".join(p.cmdline())]
    assert len(workers) == 2
    time.sleep(2.0)   # (their initializers have run: they sleep in their parts)
    main.kill()
    main.wait()
    gone, alive = psutil.wait_procs(workers, timeout=15)
    for process in alive:   # not to leave them behind if the test fails
        process.kill()
    assert not alive
