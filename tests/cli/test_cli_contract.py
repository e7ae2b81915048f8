"""The command's contract, one failure class per test: exit 0 success, 1 no solution or a
numerical failure, 2 bad input, 130 interrupted; one line on stderr, never a traceback;
outputs checked before any work and written atomically; interrupted runs keep what
they finished and say where."""

import errno
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from gaitopt.cli import branches as branch_commands
from gaitopt.cli import gait as gait_commands
from gaitopt.cli import main
from gaitopt.continuation.branch import Branch, BranchEnd

ROOT = Path(__file__).resolve().parents[2]


def one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err and len(lines) == 1, err
    return lines[0]


def interrupt_after(seconds: float, signum: int = signal.SIGINT) -> threading.Timer:
    """Ctrl-C (a terminal's SIGINT, or another signal) to this process after `seconds`."""
    timer = threading.Timer(seconds, lambda: os.kill(os.getpid(), signum))
    timer.start()
    return timer


# ---------------------------------------------------------------------------
# Outputs: checked before any work, written atomically
# ---------------------------------------------------------------------------

@pytest.fixture
def no_solve(monkeypatch):
    """Fail the test if a command starts computing."""
    def refuse(*args, **kwargs):
        raise AssertionError("the computation started before the output was checked")
    monkeypatch.setattr(gait_commands, "solve", refuse)
    monkeypatch.setattr(gait_commands, "simulate", refuse)


@pytest.mark.parametrize("argv, fragment", [
    (["solve", "goswami", "--plot", "{file}/x.png"], "--plot {file}/x.png: '{file}' is not a folder"),
    (["solve", "goswami", "--plot", "{dir}/x.jpg"], "suffix '.jpg'"),
    (["simulate", "goswami", "--csv", "{dir}"], "'{dir}' is a folder, not a file"),
    (["simulate", "goswami", "--csv", "{dir}/steps.txt"], "allowed: .csv"),
    (["simulate", "goswami", "--csv", "{file}/steps.csv"], "is not a folder"),
    (["solve", "goswami", "--plot", "{dir}/missing/x.png"], "there is no folder '{dir}/missing' (create it first)"),
])
def test_an_output_that_cannot_be_written_is_refused_before_any_work(argv, fragment, tmp_path, capsys, no_solve):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    fill = {"file": str(blocker), "dir": str(tmp_path)}
    assert main([a.format(**fill) for a in argv]) == 2
    assert fragment.format(**fill) in one_error_line(capsys.readouterr().err)


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs Linux's /dev/full")
def test_a_full_disk_under_the_printed_output_says_so():
    """`gaitopt solve --json > /dev/full`: the printed output cannot be written (exit 1)."""
    import subprocess
    import sys

    with open("/dev/full", "w") as full:
        done = subprocess.run([sys.executable, "-m", "gaitopt", "check", "goswami"], stdout=full,
                              stderr=subprocess.PIPE, text=True, timeout=120)
    assert done.returncode == 1
    assert one_error_line(done.stderr) == "gaitopt: error: writing the output: No space left on device"


@pytest.mark.parametrize("argv", [["check", "goswami"], ["solve", "goswami", "--json"]])
def test_a_closed_standard_output_is_one_line_and_exit_1(argv):
    """`gaitopt ... >&-`: Python gives no stdout at all; print() then drops every line
    silently (exit 0, nothing shown) and a direct write raised an internal error."""
    done = subprocess.run([sys.executable, "-m", "gaitopt", *argv], stderr=subprocess.PIPE, text=True,
                          timeout=120, preexec_fn=lambda: os.close(1))
    assert done.returncode == 1
    assert "standard output is closed" in one_error_line(done.stderr)


def test_a_usage_error_on_a_closed_standard_output_is_still_exit_2():
    done = subprocess.run([sys.executable, "-m", "gaitopt", "solve"], stderr=subprocess.PIPE, text=True,
                          timeout=120, preexec_fn=lambda: os.close(1))
    assert done.returncode == 2 and "required: problem" in one_error_line(done.stderr)


def test_a_ctrl_c_after_the_command_finished_is_ignored_as_the_process_exits():
    """The console script ignores Ctrl-C once the command is done: Python's finalisation
    reset the handled SIGINT to the system default, and a Ctrl-C then killed the process
    with status 130 and nothing said, the output complete (5 times in 24 for a new user's
    trial).  Here the Ctrl-C comes right after `console` returns, deterministically."""
    script = ("import os, signal, sys\n"
              "from gaitopt.cli import console\n"
              "sys.argv = ['gaitopt', 'check', 'goswami']\n"
              "code = console()\n"
              "os.kill(os.getpid(), signal.SIGINT)\n"
              "sys.exit(code)\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stderr == "" and "goswami" in done.stdout


def test_a_figure_that_fails_while_written_leaves_nothing_behind(tmp_path, capsys, monkeypatch):
    import matplotlib.figure

    def broken(self, path, **kwargs):
        Path(path).write_bytes(b"half a figure")
        raise OSError(28, "No space left on device", str(path))
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", broken)
    assert main(["solve", "goswami", "--plot", str(tmp_path / "gait.png")]) == 1
    # The figure asked for is named, not the temporary file it was written to.
    assert one_error_line(capsys.readouterr().err) == f"gaitopt: error: {tmp_path / 'gait.png'}: No space left on device"
    assert list(tmp_path.iterdir()) == []        # no figure, no temporary file


def test_a_table_is_written_whole_or_not_at_all(tmp_path):
    from gaitopt.base.tables import write_csv

    target = tmp_path / "rows.csv"
    write_csv(target, [{"a": 1}])
    with pytest.raises(TypeError):
        write_csv(target, [{"a": 2}, None])      # fails half-way through the rows
    assert target.read_text().splitlines()[1].startswith("1,")          # the old table stands
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rows.csv"]


# ---------------------------------------------------------------------------
# Bad input: one line, exit 2
# ---------------------------------------------------------------------------

def test_a_problem_file_that_is_not_utf8_is_one_line(tmp_path, capsys):
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "caf\xe9"\nslope_deg = 3\n'.encode("latin-1"))
    assert main(["check", str(path)]) == 2
    assert "not UTF-8" in one_error_line(capsys.readouterr().err)


@pytest.mark.parametrize("state, fragment", [
    ("nan,0,1,1", "must be finite"), ("0.1,-0.1,inf,1", "must be finite"),
    ("1e300,0,1,1", "within +-pi/2"), ("0.1,-0.1,1e10,1e10", "pendulum rate"), ("1,2", "four numbers"),
    # the Goswami gait's heel-strike pose (before the impact): the walk fell at once, 0 steps
    ("0.27102868,-0.27102868,1.0,0.5", "the swing foot is on the slope 53.5 cm ahead of the stance foot"),
])
def test_a_state_that_is_not_a_walker_state_is_refused(state, fragment, capsys):
    assert main(["simulate", "goswami", "--state", state]) == 2
    assert fragment in one_error_line(capsys.readouterr().err)


def test_a_simulation_the_integrator_cannot_continue_exits_1_with_its_status(capsys, monkeypatch):
    import importlib

    simulation = importlib.import_module("gaitopt.hybrid.simulation")   # `gaitopt.simulate` is also the function

    def failing(*args, **kwargs):
        raise RuntimeError('Error in Function::call for \'scan_pivot\'\n ... CVode returned "CV_TOO_MUCH_WORK".')
    monkeypatch.setattr(simulation.StepIntegrator, "scan", failing)
    # (an explicit start: the default start is memoised, and must not be found with a broken integrator)
    assert main(["simulate", "goswami", "--steps", "2", "--state", "-0.27,0.27,1.09,0.38"]) == 1
    err = capsys.readouterr().err
    assert err.count("gaitopt: error:") == 1 and "CVODES returned CV_TOO_MUCH_WORK" in err and "Traceback" not in err


@pytest.mark.parametrize("argv, option", [
    (["continue", "goswami", "--param", "slope_deg", "--from", "3", "--to", "4", "--step", "0"], "--step"),
    (["continue", "goswami", "--param", "slope_deg", "--from", "3", "--to", "4", "--max-points", "0"], "--max-points"),
    (["solve", "goswami", "--period", "0"], "--period"),
    (["solve", "goswami", "--max-steps", "-3"], "--max-steps"),
    (["orbit-diagram", "goswami", "--param", "slope_deg", "--from", "3", "--to", "4", "--points", "1"], "--points"),
    (["basin", "goswami", "--grid", "1"], "--grid"),
    (["rollover", "trial.txt", "--mass", "0"], "--mass"),
    (["sweep", "sweeps/tutorial", "--out", "x", "--workers", "0"], "--workers"),
    (["solve", "goswami", "--period", "1000"], "--period"),
])
def test_options_are_named_as_the_user_typed_them(argv, option, capsys):
    assert main(argv) == 2
    line = one_error_line(capsys.readouterr().err)
    assert f"argument {option}" in line and "ContinuationSettings" not in line and "Settings" not in line


# ---------------------------------------------------------------------------
# Ctrl-C: exit 130, one line saying what was kept and where
# ---------------------------------------------------------------------------

def test_ctrl_c_in_solve_says_nothing_was_written(capsys):
    timer = interrupt_after(1.0)
    try:       # an aperiodic walk of up to 5000 steps: far longer than a second
        code = main(["solve", "goswami", "--set", "slope_deg=5.2", "--max-steps", "5000"])
    finally:
        timer.cancel()
    assert code == 130
    assert one_error_line(capsys.readouterr().err) == ("gaitopt: interrupted; nothing was written (solve writes "
                                                       "its results only when it has them)")


def test_ctrl_c_in_a_figure_set_on_two_workers_names_what_it_kept(tmp_path, capsys, monkeypatch):
    """The first Ctrl-C stops a figure set whose parts run on worker processes (they ignore
    it) at once, and the line names the files written before it, not ones never written."""
    from gaitopt.studies import critical_values_report
    from gaitopt.studies.parallel import parallel_map

    def run_all(out, quick=False, progress=None, workers=None):
        out.mkdir(parents=True, exist_ok=True)
        (out / "branches.csv").write_text("written before the Ctrl-C\n")
        parallel_map(time.sleep, [60.0] * 3, workers=2)   # never finishes here
        return []

    monkeypatch.setattr(critical_values_report, "run_all", run_all)
    out = tmp_path / "critical"
    timer = interrupt_after(1.5)
    try:
        code = main(["critical-values", "--out", str(out), "--quiet"])
    finally:
        timer.cancel()
    assert code == 130
    assert one_error_line(capsys.readouterr().err) == (
        f"gaitopt: interrupted; kept in {out}: branches.csv (the parts not finished were not written)")


def test_ctrl_c_as_the_command_finishes_says_its_output_is_complete(capsys, monkeypatch):
    real = gait_commands.cmd_check

    def check_then_ctrl_c(args):      # the work done and printed, then a Ctrl-C before the exit
        code = real(args)
        os.kill(os.getpid(), signal.SIGINT)
        return code

    monkeypatch.setattr(gait_commands, "cmd_check", check_then_ctrl_c)
    assert main(["check", "goswami"]) == 130
    captured = capsys.readouterr()
    assert captured.out.strip()       # check's own report was printed
    assert one_error_line(captured.err) == ("gaitopt: interrupted as the command finished; what it printed and "
                                            "wrote is complete")


def test_ctrl_c_after_the_commands_own_handling_ended_is_answered_too(capsys, monkeypatch):
    """The moment between the command's return and the process' exit: not a traceback."""
    from gaitopt.cli import app

    real = app.main

    def run_then_ctrl_c(argv):
        code = real(argv)
        os.kill(os.getpid(), signal.SIGINT)
        return code

    monkeypatch.setattr(app, "main", run_then_ctrl_c)
    assert main(["check", "goswami"]) == 130
    captured = capsys.readouterr()
    assert captured.out.strip()
    assert one_error_line(captured.err) == ("gaitopt: interrupted as the command finished; what it printed and "
                                            "wrote is complete")


def test_ctrl_c_in_simulate_keeps_the_finished_steps(tmp_path, capsys):
    table = tmp_path / "steps.csv"
    # Build goswami's memoised step functions (about 1 s cold) before the clock starts: under
    # pytest-xdist no earlier test in this worker may have, and none finished in 2 s under load.
    assert main(["simulate", "goswami", "--steps", "1"]) == 0
    capsys.readouterr()
    timer = interrupt_after(2.0)
    try:
        code = main(["simulate", "goswami", "--steps", "100000", "--csv", str(table)])
    finally:
        timer.cancel()
    assert code == 130
    line = one_error_line(capsys.readouterr().err)
    kept = int(line.split("the ")[1].split(" finished")[0])
    assert kept > 0 and f"in {table}" in line
    assert len(table.read_text().splitlines()) == kept + 1
    assert [p.name for p in tmp_path.iterdir()] == ["steps.csv"]


def test_sigterm_keeps_what_was_finished_as_ctrl_c_does(capsys, tmp_path):
    """SIGTERM (what `timeout`, `kill` and a batch scheduler's time limit send) is taken as
    a Ctrl-C: the points so far are kept and said where, exit 143 (an outside trial: the
    command died silently and the computed points were lost)."""
    assert main(["solve", "goswami"]) == 0      # warm the memoised functions, as below
    capsys.readouterr()
    table = tmp_path / "points.csv"
    timer = interrupt_after(3.0, signal.SIGTERM)
    try:
        code = main(["continue", "goswami", "--param", "slope_deg", "--from", "3", "--to", "5.1",
                     "--max-period", "16", "--csv", str(table)])
    finally:
        timer.cancel()
    assert code == 143
    assert one_error_line(capsys.readouterr().err) == \
        f"gaitopt: interrupted by SIGTERM; the points computed so far are in {table}"
    assert len(table.read_text().splitlines()) > 2
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL   # the command's handler is gone


def test_ctrl_c_in_continue_without_an_output_does_not_claim_to_keep_points(capsys):
    assert main(["solve", "goswami"]) == 0      # warm the memoised functions, as for simulate above
    capsys.readouterr()
    timer = interrupt_after(3.0)
    try:
        code = main(["continue", "goswami", "--param", "slope_deg", "--from", "3", "--to", "5.1",
                     "--max-period", "16"])
    finally:
        timer.cancel()
    assert code == 130
    captured = capsys.readouterr()
    assert "branch 1: period 1" in captured.out        # what was computed, summarised
    assert "their points were not saved (give --csv FILE or --json to keep them)" in one_error_line(captured.err)


def test_ctrl_c_in_a_sweep_keeps_the_finished_batches_quietly(tmp_path):
    """A terminal's Ctrl-C reaches the whole process group, Dask's workers included:
    one line from gaitopt, nothing from the workers, the finished batches kept."""
    sweep = tmp_path / "slopes.toml"
    sweep.write_text(f'base = "{ROOT / "problems" / "goswami.toml"}"\ntask = "solve"\nbatch_size = 1\n'
                     '[[vary]]\nkey = "slope_deg"\ngrid = [2.0, 4.0, 400]\n')
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "gaitopt", "sweep", str(sweep), "--out", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.time() + 180
    while time.time() < deadline and len(list(out.glob("batch-*.parquet"))) < 2:
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130
    line = one_error_line(err)
    from gaitopt.batch.dataset import read_dataset

    kept = len(read_dataset(out))
    assert kept >= 2
    assert line == (f"gaitopt: interrupted; the finished batches ({kept} of 400 points) are in {out}; run the same "
                    "command again to compute the rest")


# ---------------------------------------------------------------------------
# Sweeps: schedulers, corrupt batches, failed points
# ---------------------------------------------------------------------------

def small_sweep(tmp_path, grid="[2.0, 3.0, 4]", options=""):
    path = tmp_path / "small.toml"
    path.write_text(f'base = "{ROOT / "problems" / "goswami.toml"}"\ntask = "solve"\nbatch_size = 2\n{options}\n'
                    f'[[vary]]\nkey = "slope_deg"\ngrid = {grid}\n')
    return path


def test_a_branch_without_a_stable_point_says_so(capsys):
    """An outside trial: the summary of stable and walked points was left out when no point
    is stable (past the Goswami walker's period doubling, on its period-1 branch)."""
    assert main(["continue", "goswami", "--param", "slope_deg", "--from", "4.5", "--to", "4.6", "--no-switch",
                 "--period", "1", "--quiet"]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "    no stable point"


def test_a_scheduler_where_nothing_listens_fails_within_the_timeout(tmp_path, capsys):
    with socket.socket() as probe:          # a port nobody listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    started = time.perf_counter()
    code = main(["sweep", str(small_sweep(tmp_path)), "--out", str(tmp_path / "out"),
                 "--scheduler", f"tcp://127.0.0.1:{port}", "--connect-timeout", "1"])
    assert code == 1 and time.perf_counter() - started < 30
    assert f"the Dask scheduler at tcp://127.0.0.1:{port} does not answer" in one_error_line(capsys.readouterr().err)
    # basin says it as sweep does (an outside trial: an internal error), and a bad address is bad input
    assert main(["basin", "goswami", "--grid", "3", "--scheduler", f"tcp://127.0.0.1:{port}",
                 "--connect-timeout", "1"]) == 1
    assert f"the Dask scheduler at tcp://127.0.0.1:{port} does not answer" in one_error_line(capsys.readouterr().err)
    assert main(["basin", "goswami", "--grid", "3", "--scheduler", "garbage"]) == 2
    assert "--scheduler garbage: missing port number" in one_error_line(capsys.readouterr().err)


def test_a_scheduler_that_cannot_be_reached_leaves_no_client_behind():
    """A test run hung: the half-made Client of a scheduler that did not answer was collected
    within the next test's LocalCluster start, and its __del__ took Dask's loop lock again.
    dask_client collects it where it fails, so none is left for later."""
    import gc

    from distributed import Client

    from gaitopt.batch.sweeps import SchedulerError, dask_client

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    gc.collect()
    before = sum(isinstance(o, Client) for o in gc.get_objects())
    for address, error in ((f"tcp://127.0.0.1:{port}", SchedulerError), ("garbage", ValueError)):
        with pytest.raises(error):
            with dask_client(address, connect_timeout=1):
                pass
        assert sum(isinstance(o, Client) for o in gc.get_objects()) == before, address


def test_a_scheduler_without_workers_fails_with_a_message(tmp_path, capsys):
    from distributed import LocalCluster

    with LocalCluster(n_workers=0, host="127.0.0.1", dashboard_address=None) as cluster:
        code = main(["sweep", str(small_sweep(tmp_path)), "--out", str(tmp_path / "out"),
                     "--scheduler", cluster.scheduler_address, "--connect-timeout", "1"])
    assert code == 1
    assert "has no workers (waited 1 s)" in one_error_line(capsys.readouterr().err)


def test_a_truncated_batch_is_named_and_recomputed(tmp_path, capsys):
    from gaitopt.batch.dataset import read_dataset

    sweep, out = small_sweep(tmp_path), tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), "--workers", "1"]) == 0
    broken = sorted(out.glob("batch-*.parquet"))[0]
    broken.write_bytes(broken.read_bytes()[:100])
    capsys.readouterr()
    assert main(["sweep-report", str(out), "--out", str(tmp_path / "report")]) == 0
    assert f"{broken} is not a readable batch file" in capsys.readouterr().err
    assert main(["sweep", str(sweep), "--out", str(out), "--workers", "1"]) == 0
    captured = capsys.readouterr()
    aside = broken.with_name(".corrupt-" + broken.name)
    assert "2 computed" in captured.out and f"set aside as {aside}" in captured.err
    assert len(read_dataset(out)) == 4


def test_a_sweep_in_which_every_point_failed_exits_1(tmp_path, capsys):
    # level ground: no passive gait, and the walk does not settle within 20 steps
    sweep = small_sweep(tmp_path, "[0.0, 0.0001, 2]", "[task_options]\nmax_steps = 20")
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "out"), "--workers", "1"]) == 1
    assert "every point failed" in capsys.readouterr().err
    # Run again, nothing is computed and there is still no gait: exit 1 all the same.
    assert main(["sweep", str(sweep), "--out", str(tmp_path / "out"), "--workers", "1"]) == 1
    assert "every point failed in an earlier run" in capsys.readouterr().err


def test_retry_failed_recomputes_the_failed_points_and_keeps_one_row_each(tmp_path, monkeypatch):
    from distributed import Client

    from gaitopt.batch import tasks
    from gaitopt.batch.dataset import read_dataset
    from gaitopt.batch.sweep_files import load_sweep
    from gaitopt.batch.sweeps import run_sweep

    sweep = load_sweep(small_sweep(tmp_path))
    out = tmp_path / "out"
    real, unlucky = tasks.run_point, {sweep.points[1].key, sweep.points[2].key}

    def flaky(point, task, options):   # two points fail in the first run only
        row = real(point, task, options)
        return {**row, "status": "error", "reason": "worker lost"} if point.key in unlucky else row
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
        monkeypatch.setattr(tasks, "run_point", flaky)
        first = run_sweep(sweep, out, client=client)
        assert first.failed == 2
        assert run_sweep(sweep, out, client=client).computed == 0      # failed rows count as done...
        monkeypatch.setattr(tasks, "run_point", real)
        again = run_sweep(sweep, out, client=client, retry_failed=True)  # ...unless retried
    assert again.computed == 2 and again.failed == 0
    rows = read_dataset(out)
    assert len(rows) == 4 and all(r["status"] == "converged" for r in rows)
    import pyarrow.parquet as pq

    keys = [k for path in out.glob("batch-*.parquet") for k in pq.read_table(path).column("key").to_pylist()]
    assert sorted(keys) == sorted(p.key for p in sweep.points)   # the old failed rows are gone from the files


@pytest.mark.parametrize("table, fragment", [
    ('distribution = "normal"\nmean = 3.0\nstd = 0.5\nlow = 4.0\nhigh = 2.0', "low = 4.0 must be below high = 2.0"),
    ('distribution = "normal"\nmean = 3.0\nstd = 0.0', "std"),
    ('distribution = "uniform"\nlow = 3.0\nhigh = 3.0', "must be below high"),
    ('distribution = "normal"\nmean = 3.0\nstd = 0.1\nlow = 10.0\nhigh = 11.0', "standard deviations"),
])
def test_a_distribution_that_cannot_be_sampled_is_refused(tmp_path, capsys, table, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(f'base = "{ROOT / "problems" / "goswami.toml"}"\ntask = "solve"\n'
                    f'[[vary]]\nkey = "slope_deg"\ncount = 3\n{table}\n')
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    assert fragment in one_error_line(capsys.readouterr().err)


def test_a_truncated_normal_has_no_samples_piled_at_its_bounds():
    from gaitopt.batch.sweep_files import sample_values

    values = sample_values("s", "k", {"distribution": "normal", "mean": 80.0, "std": 12.0, "low": 70.0, "high": 90.0},
                     20000, np.random.default_rng(0))
    assert values.min() >= 70.0 and values.max() <= 90.0
    assert np.mean(values == 70.0) == 0 and np.mean(values == 90.0) == 0
    # the truncated normal's mean is the mean for a window symmetric about it
    assert abs(values.mean() - 80.0) < 0.1


# ---------------------------------------------------------------------------
# Continuation and symmetrize: the whole answer, and what was asked
# ---------------------------------------------------------------------------

def test_a_failed_child_branch_does_not_fail_a_main_branch_that_covered_the_range(monkeypatch, capsys):
    from gaitopt.continuation.branch import BranchPoint
    from gaitopt.model.problem import load
    from gaitopt.periodic.orbit import solve
    from gaitopt.periodic.settings import OrbitSettings

    gait = solve(load("goswami"), OrbitSettings(attractor=None))
    root = Branch("slope_deg", 1, points=[BranchPoint(3.0, gait, 0.0, {}), BranchPoint(4.0, gait, 1.0, {})],
                  end=BranchEnd.RANGE_COVERED, end_reason="the end of the range")
    child = Branch("slope_deg", 2, points=[BranchPoint(3.5, gait, 0.0, {})], end=BranchEnd.FAILURE,
                   end_reason="the gait failed its verification without a detected event", name="1.1")
    root.children.append(child)
    monkeypatch.setattr(branch_commands, "continue_gait", lambda *args, **kwargs: root)
    assert main(["continue", "goswami", "--param", "slope_deg", "--from", "3", "--to", "4", "--judge", "0"]) == 0
    captured = capsys.readouterr()
    assert "branch 1: period 1, 2 points" in captured.out and "branch 1.1: period 2" in captured.out
    assert "warning: branch 1.1 (period 2) ended in a failure" in one_error_line(captured.err)
    root.end = BranchEnd.STEP_FLOOR                  # but a main branch that failed does
    assert main(["continue", "goswami", "--param", "slope_deg", "--from", "3", "--to", "4", "--judge", "0"]) == 1


def test_symmetrize_both_says_what_was_asked_and_fails_in_one_line(capsys):
    # with a 17 cm forefoot no foot of gain and forefoot arc makes both symmetries hold
    argv = ["symmetrize", "amputee_mid", "--set", "legs.prosthetic.foot.forefoot_arc=0.17", "--target", "both",
            "--vary", "legs.prosthetic.foot.gain,legs.prosthetic.foot.forefoot_arc", "--max-steps", "50"]
    assert main(argv + ["--json"]) == 1
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["target"] == "both" and out["objective"] == "nominal"
    assert out["converged"] is False and out["optimal"] is False and out["closest"] is True
    assert "no gait with both symmetries" in one_error_line(captured.err)
    assert main(argv) == 1
    captured = capsys.readouterr()
    assert "NO symmetric gait; the closest found" in captured.out and "walked" in captured.out
    assert "no gait with both symmetries" in one_error_line(captured.err)


def test_a_forced_period_that_repeats_the_attractor_says_so(capsys):
    assert main(["solve", "goswami", "--period", "2"]) == 0
    out = capsys.readouterr().out
    assert "period-2 gait, stable" in out and "(the 1-step gait it settles into, walked twice over)" in out


def test_a_fallback_default_start_is_said_to_be_one(capsys):
    assert main(["solve", "goswami", "--set", "slope_deg=6"]) == 0
    first = capsys.readouterr().out.splitlines()[0]
    assert "falls from the default start" in first and "no candidate pose of the default start walks 12 steps" in first


def test_state_as_four_numbers_or_one_with_commas(capsys, goswami_gait):
    """`--state` takes the four numbers as four arguments (negative ones included) or
    joined by commas; both simulate the same step, and three numbers are refused."""
    numbers = [f"{v:.12g}" for v in goswami_gait.state0]
    assert main(["simulate", "goswami", "--steps", "1", "--json", "--state", *numbers]) == 0
    separate = json.loads(capsys.readouterr().out)
    assert main(["simulate", "goswami", "--steps", "1", "--json", "--state", ",".join(numbers)]) == 0
    assert json.loads(capsys.readouterr().out) == separate
    assert separate["steps"][0]["step_period"] == pytest.approx(goswami_gait.step_period, rel=1e-9)
    assert main(["simulate", "goswami", "--state", *numbers[:3]]) == 2
    assert "expected four numbers, got 3" in capsys.readouterr().err
    # Commas and spaces, as the message allows (a new user's trial), quoted or not.
    for state in (", ".join(numbers), [f"{v}," for v in numbers[:3]] + numbers[3:]):
        given = [state] if isinstance(state, str) else state
        assert main(["simulate", "goswami", "--steps", "1", "--json", "--state", *given]) == 0
        assert json.loads(capsys.readouterr().out) == separate
    for typo in (",,".join(numbers), ",".join([*numbers[:3], "1_0"])):   # float() took '1_0' for 10
        assert main(["simulate", "goswami", "--state", typo]) == 2
        assert "separated by spaces or commas" in capsys.readouterr().err


@pytest.mark.parametrize("delay", [0.15, 0.5, 1.0])
def test_ctrl_c_while_the_command_starts_is_one_line(delay):
    """Ctrl-C at any moment after the command has started (while CasADi and NumPy load,
    or during the work) exits 130 with one line, never a traceback.  The interpreter's
    own start-up (before gaitopt's code runs) is the only moment Python itself answers.
    The command is a walk of minutes (not a solve, which the default start's cache can
    finish within the last delay), so every delay interrupts it."""
    process = subprocess.Popen([sys.executable, "-c", "import gaitopt.cli, sys; sys.exit(gaitopt.cli.main())",
                                "simulate", "goswami", "--steps", "100000"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(delay)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert one_error_line(err).startswith("gaitopt: interrupted")


def test_a_child_branch_without_points_is_reported_as_such(monkeypatch, capsys, goswami_gait):
    """Ctrl-C can land just after a period doubling was switched onto and before the
    new branch's first point: the summary says so instead of failing."""
    from gaitopt.continuation.branch import BranchPoint

    root = Branch("slope_deg", 1, points=[BranchPoint(3.0, goswami_gait, 0.0, {})], end=BranchEnd.RANGE_COVERED,
                  end_reason="the end of the range")
    root.children.append(Branch("slope_deg", 2, name="1.1"))
    monkeypatch.setattr(branch_commands, "continue_gait", lambda *args, **kwargs: root)
    assert main(["continue", "goswami", "--param", "slope_deg", "--from", "3", "--to", "4", "--judge", "0"]) == 0
    assert "branch 1.1: period 2, no points; ended: interrupted" in capsys.readouterr().out


@pytest.mark.parametrize("code, why", [(errno.ENOENT, "not a writable folder"), (errno.EACCES, "permission denied"),
                                       (errno.EROFS, "a read-only file system")])
def test_a_folder_that_takes_no_files_is_refused_with_a_reason_that_reads_right(code, why, tmp_path, capsys,
                                                                                 monkeypatch, no_solve):
    """/proc's 'No such file or directory' read as if the folder were missing."""
    import gaitopt.base.files

    def refuse(*args, **kwargs):
        raise OSError(code, os.strerror(code))
    monkeypatch.setattr(gaitopt.base.files.tempfile, "mkstemp", refuse)
    plot = tmp_path / "d.png"
    assert main(["solve", "goswami", "--plot", str(plot)]) == 2
    assert one_error_line(capsys.readouterr().err) == (f"gaitopt: error: --plot {plot}: cannot create files in "
                                                        f"'{tmp_path}': {why}")


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="no /proc")
def test_plot_into_proc_says_it_is_not_a_writable_folder(capsys, no_solve):
    assert main(["solve", "goswami", "--plot", "/proc/d.png"]) == 2
    assert one_error_line(capsys.readouterr().err).endswith("cannot create files in '/proc': not a writable folder")


def test_rollover_refuses_a_person_outside_table_4_1_before_any_work(tmp_path, capsys, monkeypatch):
    """--problem's default walker is a person of --mass in Table 4.1: a mass outside it is
    refused before the trial is read and before any file is written, pointing to --walker."""
    import gaitopt.prosthesis.rollover_fit

    def refuse(*args, **kwargs):
        raise AssertionError("the trial was measured before the walker was checked")
    monkeypatch.setattr(gaitopt.prosthesis.rollover_fit, "measure_rollover", refuse)
    trial = ROOT / "tests/data/csu-hmc-gait2d/rawdata.txt"
    argv = ["rollover", str(trial), "--mass", "55", "--plot", str(tmp_path / "shape.png"),
            "--foot-table", str(tmp_path / "mfoot.toml"), "--problem", str(tmp_path / "walker2.toml")]
    assert main(argv) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "person.mass = 55.0 kg lies outside the tabulated persons of Table 4.1" in line
    assert "give --walker PROBLEM" in line and line.startswith(f"gaitopt: error: --problem {tmp_path}/walker2.toml")
    assert list(tmp_path.iterdir()) == []


def test_keys_that_are_no_parameter_or_unread_are_said_so(capsys):
    """A key of the file that continuation cannot vary is named as such (not 'did you mean'
    itself); pivot keys under another contact model warn; check names the contact model."""
    assert main(["continue", "goswami", "--param", "model", "--from", "3", "--to", "4"]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "'model': a problem key, but not one a continuation varies" in line and "did you mean" not in line
    assert main(["check", "goswami", "--set", "pivots=50"]) == 0
    captured = capsys.readouterr()
    assert "contact exact rolling" in captured.out
    assert "'pivots' are read by model = \"pivots\" only" in one_error_line(captured.err)


def test_both_symmetries_need_two_parameters(capsys, monkeypatch):
    """Two equations: `--target both` varies the gain and the forefoot arc unless told,
    and one named parameter is refused before any solve (it was an overdetermined NLP
    and CasADi's own warning)."""
    from gaitopt.cli import amputee as amputee_commands

    seen = {}

    def both(problem, vary, *args, **kwargs):
        seen["vary"] = vary
        raise KeyboardInterrupt   # stop here: only what is asked for is checked

    monkeypatch.setattr(amputee_commands, "both_symmetries", both)
    assert main(["symmetrize", "amputee_mid", "--target", "both", "--quiet"]) == 130
    assert seen["vary"] == ["legs.prosthetic.foot.gain", "legs.prosthetic.foot.forefoot_arc"]
    capsys.readouterr()
    monkeypatch.undo()
    assert main(["symmetrize", "amputee_mid", "--target", "both", "--vary", "legs.prosthetic.foot.gain"]) == 2
    assert "at least two varied parameters" in one_error_line(capsys.readouterr().err)


def test_ctrl_c_in_a_sweep_before_any_batch_says_nothing_was_written(tmp_path, capsys, monkeypatch):
    from gaitopt.cli import batch as batch_commands

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(batch_commands, "run_sweep", interrupted)
    out = tmp_path / "s"
    assert main(["sweep", "sweeps/tutorial", "--out", str(out)]) == 130
    assert one_error_line(capsys.readouterr().err) == f"gaitopt: interrupted; no batch had finished: nothing was " \
                                                       f"written to {out}"


def test_an_interrupted_continuation_names_a_figure_as_a_drawing_not_as_kept_points(tmp_path):
    from gaitopt.cli.common import points_kept

    figure, table = tmp_path / "branch.png", tmp_path / "points.csv"
    assert str(points_kept((None, figure), False, "not saved")) == f"not saved (drawn in {figure}) (give --csv " \
                                                                   "FILE or --json to keep them)"
    assert str(points_kept((table, figure), True, "")) == f"the points computed so far are in {table} and the " \
                                                          f"JSON above (drawn in {figure})"


@pytest.mark.parametrize("argv, fragment", [
    (["solve", "{json}"], "a JSON file (a saved result?), not a problem file (TOML)"),
    (["sweep", "goswami", "--out", "{dir}/out"], "a problem file, not a sweep file"),
])
def test_the_wrong_kind_of_file_says_what_it_is(argv, fragment, tmp_path, capsys):
    saved = tmp_path / "gait.json"
    saved.write_text('{"kind": "gait"}\n')
    assert main([a.format(json=saved, dir=tmp_path) for a in argv]) == 2
    assert fragment in one_error_line(capsys.readouterr().err)


def test_a_range_end_a_ratio_cannot_take_names_the_ratio_and_the_key_it_sets(capsys):
    assert main(["continue", "goswami", "--param", "mass_ratio", "--from", "2", "--to", "0"]) == 2
    assert one_error_line(capsys.readouterr().err) == ("gaitopt: error: --to 0: mass_ratio = 0 sets key 'hip_mass' "
                                                       "= 0.0: must be a number > 0 (kg)")
    assert main(["continue2", "goswami", "--params", "slope_deg,mass_ratio", "--start", "slope_deg=4.3",
                 "--to", "mass_ratio=-1", "--kind", "period-doubling"]) == 2
    assert one_error_line(capsys.readouterr().err) == ("gaitopt: error: --to: mass_ratio = -1 sets key 'hip_mass' "
                                                       "= -5.0: must be a number > 0 (kg)")
    # orbit-diagram names the option too, and refuses an empty range as continue2 does (an outside trial:
    # the problem file was blamed, and --from 4 --to 4 ran the same value three times)
    assert main(["orbit-diagram", "goswami", "--param", "slope_deg", "--from", "4", "--to", "50"]) == 2
    assert one_error_line(capsys.readouterr().err).startswith("gaitopt: error: --to 50: key 'slope_deg' = 50.0:")
    assert main(["orbit-diagram", "goswami", "--param", "slope_deg", "--from", "4", "--to", "4", "--points", "3"]) == 2
    assert one_error_line(capsys.readouterr().err) == "gaitopt: error: --from 4 --to 4: the range is empty"


def test_a_set_of_the_continued_key_beside_a_saved_start_is_refused(tmp_path, capsys):
    """An outside trial: `continue goswami --param slope_deg --start gait.json --set slope_deg=3.5`
    ran from the gait's 3 deg and said nothing of the 3.5."""
    saved = tmp_path / "gait.json"
    assert main(["solve", "goswami", "--json"]) == 0
    saved.write_text(capsys.readouterr().out)
    assert main(["continue", "goswami", "--param", "slope_deg", "--start", str(saved), "--set", "slope_deg=3.5",
                 "--to", "4"]) == 2
    assert one_error_line(capsys.readouterr().err) == ("gaitopt: error: --set slope_deg=3.5: a continuation from "
                                                       "--start starts at its gait's slope_deg (3); leave it out")


@pytest.mark.parametrize("argv, words", [
    (["continue", "goswami", "--param", "slope_deg", "--from", "3", "--to", "1_0"], "is not a number"),
    (["optimize", "goswami", "--speed", "0_5"], "is not a number"),
    (["optimize", "goswami", "--step-length", "\uff13"], "is not a number"),   # a full-width 3
    (["simulate", "goswami", "--steps", "1_0"], "'1_0' is not an integer"),
    (["simulate", "goswami", "--steps", "\u0661\u0660"], "is not an integer"),   # Arabic-Indic 10
])
def test_a_number_option_refuses_digit_separators(argv, words, capsys):
    """float() and int() read '1_0' as 10, and other scripts' digits as digits: a number
    option takes the numbers --state takes (new users' trials)."""
    assert main(argv) == 2
    assert words in one_error_line(capsys.readouterr().err)


def test_a_swing_foot_passing_below_the_slope_ahead_is_said(tmp_path, capsys):
    """A new user's unequal-leg walker (legs 1.0 and 0.99 m, point feet, 2.5 deg): its
    period-2 gait's swing foot passes 10 mm below the slope beyond the heel-strike gap, which
    the model follows (scuffing, assumption A1) and `solve` printed nowhere but in its JSON."""
    leg = 'mass = 5.0\ncom_from_ankle = 0.5\n[legs.{0}.foot]\nkind = "point"\n'
    (tmp_path / "unequal.toml").write_text(
        'name = "unequal legs"\nslope_deg = 2.5\nhip_mass = 10.0\n[legs.long]\nlength = 1.0\n' + leg.format("long")
        + '[legs.short]\nlength = 0.99\n' + leg.format("short"))
    assert main(["solve", str(tmp_path / "unequal.toml"), "--json"]) == 0
    clearance = json.loads(capsys.readouterr().out)["ground_contact"]["swing_clearance"]
    assert -0.011 < clearance < -0.009
    assert main(["solve", str(tmp_path / "unequal.toml")]) == 0
    out = capsys.readouterr().out
    assert f"the swing foot passes {-1000 * clearance:.3g} mm below the slope ahead of the stance foot" in out


@pytest.mark.parametrize("argv, hint", [(["solve", "goswami", "--bogus"], "gaitopt solve: error: unrecognized "
                                         "arguments: --bogus (see 'gaitopt solve --help')"),
                                        (["continue", "goswami", "--to", "4", "--from", "3", "--quiet", "x"],
                                         "(see 'gaitopt continue --help')")])
def test_an_unknown_argument_points_to_the_commands_help(argv, hint, capsys):
    """A new user's trial: 'see gaitopt --help' named the command list, not the options."""
    assert main(argv) == 2
    assert hint in one_error_line(capsys.readouterr().err)
