"""Sweeps on Dask (gaitopt.batch.sweeps): sweep files, keys, resuming, serial equality, fault tolerance."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gaitopt import cli
from gaitopt.batch.dataset import read_dataset
from gaitopt.batch.sweep_files import Task, load_sweep
from gaitopt.batch.sweeps import local_cluster, run_sweep
from gaitopt.batch.tasks import run_batch
from gaitopt.model.keys import ProblemError

ROOT = Path(__file__).resolve().parents[2]


def slope_sweep(tmp_path, count=6, batch_size=2, name="slopes.toml", base="goswami.toml", extra=""):
    path = tmp_path / name
    path.write_text(f'base = "{ROOT / "problems" / base}"\ntask = "solve"\nbatch_size = {batch_size}\n{extra}\n'
                    f'[[vary]]\nkey = "slope_deg"\ngrid = [2.0, 4.0, {count}]\n')
    return path


def _without_timing(rows):
    return sorted(({k: v for k, v in r.items() if k not in ("seconds", "peak_memory_mb")} for r in rows), key=lambda r: r["key"])


@pytest.mark.parametrize("text, fragment", [
    ('base = "x.toml"\ntask = "solve"\ncolour = 1\n', "key 'colour': unknown"),
    ('task = "solve"\n', "key 'base': missing"),
    ('base = "{goswami}"\ntask = "dance"\n', "key 'task': \"dance\""),
    # An outside trial: the sweep file's own mistakes, in [set], a sampled count, a continue
    # task's end, were blamed on the base file or found only by every point failing.
    ('base = "{goswami}"\ntask = "solve"\n[set]\n"leg.mass" = -1\n',
     "bad.toml: [set]: key 'leg.mass' = -1: must be a number > 0"),
    ('base = "{goswami}"\ntask = "solve"\n[[vary]]\nkey = "slope_deg"\ndistribution = "uniform"\nlow = 2.0\n'
     'high = 3.0\ncount = true\n', "key 'vary[0].count': a sampled parameter needs count"),
    ('base = "{goswami}"\ntask = "continue"\n[task_options]\nparameter = "slope_deg"\nstart = 3.0\nstop = 50.0\n',
     "key 'task_options.stop': 50.0: key 'slope_deg' = 50.0: must be a number >= 0 and < 45"),
    ('base = "{goswami}"\ntask = "solve"\n[task_options]\ntarget = "interleg"\n',
     "key 'task_options.target': not an option of task solve"),
    ('base = "{goswami}"\ntask = "solve"\n[[vary]]\nkey = "slope_deg"\ndistribution = "cauchy"\ncount = 3\n',
     "key 'vary[0]'"),
    ('base = "{goswami}"\ntask = "solve"\n[[vary]]\nkey = "slope_deg"\nvalues = [2.0, -99.0]\n', "point 1"),
    # one key namespace: short forms are refused with the full key, before any point runs
    ('base = "{goswami}"\ntask = "solve"\n[[vary]]\nkey = "mass"\nvalues = [2.0]\n', "did you mean 'leg.mass'?"),
    ('base = "{mid}"\ntask = "symmetrize"\n[task_options]\nvary = ["prosthetic.foot.gain"]\n',
     "did you mean 'legs.prosthetic.foot.gain'?"),
    ('base = "{goswami}"\ntask = "continue"\n[task_options]\nparameter = "inertia"\nstart = 0\nstop = 1\n',
     "did you mean 'leg.inertia'?"),
    ('base = "{mid}"\ntask = "solve"\n[population]\ncount = 2\n'
     'mass = {{distribution = "uniform", low = 60.0, high = 90.0}}\n', "did you mean 'person.mass'?"),
    # A basin of both leg angles holds no post-impact states (refused by `basin` too).
    ('base = "{goswami}"\ntask = "basin"\n[task_options]\nplane = ["stance_angle", "swing_angle"]\n',
     "not both angles"),
    # Found by a new user's trial: each of these ran, and lost points or the typo silently.
    ('base = "{goswami}"\ntask = "solve"\n[[vary]]\nkey = "slope_deg"\nvalues = [3.0]\nvaluse = [1]\n',
     "key 'vary[0].valuse': not a key of a [[vary]] table with values"),
    ('base = "{goswami}"\ntask = "solve"\n[[vary]]\nkey = "slope_deg"\nvalues = [3.0]\ngrid = [2.0, 4.0, 3]\n',
     "give one of values, grid or distribution, not values and grid"),
    ('base = "{goswami}"\ntask = "solve"\n[[vary]]\nkey = "slope_deg"\nvalues = [3.0]\n'
     '[[vary]]\nkey = "slope_deg"\nvalues = [4.0]\n', "key 'vary[1].key': \"slope_deg\" is varied already by vary[0]"),
    ('base = "{goswami}"\ntask = "solve"\n[[vary]]\nkey = "slope_deg"\nvalues = [3.0, 3.0]\n',
     "is the same problem as point 0: a value repeats"),
    ('base = "{goswami}"\ntask = "continue"\n[task_options]\nparameter = "slope_deg"\nstart = 3.0\nstop = 3.0\n',
     "key 'task_options.stop': 3.0: the same as start"),
    # 3 and 3.0 are one number, one point (they were two rows of the same problem).
    ('base = "{goswami}"\ntask = "solve"\n[[vary]]\nkey = "slope_deg"\nvalues = [3, 3.0]\n',
     "is the same problem as point 0: a value repeats"),
    ('base = "{mid}"\ntask = "solve"\n[population]\ncount = 2\n'
     '"person.mass" = {{distribution = "normal", mean = 80.0, std = 5.0}}\n[[vary]]\nkey = "person.mass"\n'
     'values = [70.0]\n', "key 'vary[0].key': \"person.mass\" is sampled by [population] already"),
])
def test_bad_sweep_files_are_refused_by_name(tmp_path, capsys, text, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(text.replace("{goswami}", str(ROOT / "problems" / "goswami.toml"))
                    .replace("{mid}", str(ROOT / "problems" / "amputee_mid.toml")).replace("{{", "{").replace("}}", "}"))
    with pytest.raises(ProblemError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        load_sweep(path)
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "Traceback" not in err


def test_keys_follow_the_resolved_problem(tmp_path):
    """A point's key hashes its resolved problem and task: the same point in another
    sweep file has the same key; a base change that the sweep overrides changes no key;
    one it does not override changes every key."""
    a = load_sweep(slope_sweep(tmp_path, name="a.toml"))
    b = load_sweep(slope_sweep(tmp_path, name="b.toml", extra='[set]\nslope_deg = 9.0\n'))
    c = load_sweep(slope_sweep(tmp_path, name="c.toml", extra='[set]\nhip_mass = 11.0\n'))
    assert [p.key for p in a.points] == [p.key for p in b.points]
    assert not {p.key for p in a.points} & {p.key for p in c.points}
    assert len({p.key for p in a.points}) == len(a.points)


def test_population_samples_keep_the_base_proportions():
    sweep = load_sweep(ROOT / "problems" / "sweeps" / "population.toml")
    assert len(sweep.points) == 600 and sweep.task is Task.SYMMETRIZE
    base = load_sweep(ROOT / "problems" / "sweeps" / "population.toml")
    assert [p.key for p in sweep.points] == [p.key for p in base.points]   # seeded: reproducible
    mid = sweep.points[0].raw["person"]
    from gaitopt.model.problem import load

    person = load(ROOT / "problems" / "amputee_mid.toml").raw["person"]
    for point in sweep.points[::50]:
        sample = point.raw["person"]
        assert 60.0 <= sample["mass"] <= 105.0 and 0.84 <= sample["leg_length"] <= 1.02
        assert sample["thigh_mass"] / sample["mass"] == pytest.approx(person["thigh_mass"] / person["mass"])
        assert sample["calf_com_height"] / sample["leg_length"] == pytest.approx(
            person["calf_com_height"] / person["leg_length"])
    assert mid["mass"] != person["mass"]


def test_local_cluster_gives_the_serial_numbers_bit_for_bit(tmp_path):
    sweep = load_sweep(slope_sweep(tmp_path))
    report = run_sweep(sweep, tmp_path / "out", workers=2)
    assert report.computed == 6 and report.failed == 0
    serial = run_batch(list(sweep.points), sweep.task, sweep.options)
    assert _without_timing(read_dataset(tmp_path / "out")) == _without_timing(serial)
    again = run_sweep(sweep, tmp_path / "out", workers=2)     # everything is there: nothing runs
    assert again.skipped == 6 and again.computed == 0


def test_a_killed_worker_loses_and_duplicates_nothing(tmp_path):
    """Two workers on loopback; after the first finished batch one worker process is
    killed (SIGKILL): its batches run again elsewhere; every point is in the dataset once."""
    from distributed import Client

    sweep = load_sweep(slope_sweep(tmp_path, count=16, batch_size=1))
    cluster = local_cluster(2)
    client = Client(cluster)
    try:
        pids = list(client.run(os.getpid).values())
        killed = []

        def progress(done, failed, total):
            if not killed:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(pids[0])

        report = run_sweep(sweep, tmp_path / "out", client=client, progress=progress)
    finally:
        client.close()
        cluster.close()
    assert killed
    rows = read_dataset(tmp_path / "out")
    keys = [r["key"] for r in rows]
    assert report.computed == 16 and len(keys) == 16 and set(keys) == {p.key for p in sweep.points}
    assert all(r["status"] == "converged" for r in rows)


def test_an_interrupted_sweep_resumes_without_recomputing(tmp_path):
    """The command killed (its whole process group) after some batches are written: the
    dataset is readable at every look, and a second run computes only the missing points."""
    path = slope_sweep(tmp_path, count=24, batch_size=1)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "gaitopt", "sweep", str(path), "--out", str(out), "--json", "--workers", "2"]
    process = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               start_new_session=True)
    deadline = time.time() + 120
    seen = 0
    try:
        while time.time() < deadline and process.poll() is None:
            rows = read_dataset(out) if out.exists() else []   # readable at every moment
            seen = len(rows)
            if seen >= 3:
                break
            time.sleep(0.05)
    finally:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    first = {r["key"] for r in read_dataset(out)}
    assert 3 <= len(first) < 24, "the run was not interrupted part way"
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    summary = json.loads(result.stdout)
    rows = read_dataset(out)
    keys = [r["key"] for r in rows]
    assert summary["skipped"] == len(first) and summary["computed"] == 24 - len(first)
    assert len(keys) == len(set(keys)) == 24


def test_the_local_cluster_listens_on_loopback_only():
    import psutil
    from distributed import Client

    cluster = local_cluster(2)
    client = Client(cluster)
    try:
        pids = [os.getpid()] + list(client.run(os.getpid).values())
        listening = [conn.laddr for pid in pids for conn in psutil.Process(pid).net_connections(kind="inet")
                     if conn.status == psutil.CONN_LISTEN]
    finally:
        client.close()
        cluster.close()
    assert listening and all(addr.ip == "127.0.0.1" for addr in listening), listening


def test_sweep_report_draws_the_population_figures(tmp_path):
    from gaitopt.batch.dataset import write_batch

    rows = [{"key": f"k{i}", "param.person": i, "param.person.mass": 60.0 + i, "param.person.leg_length": 0.9,
             "param.legs.prosthetic.prosthesis_mass": [1.0, 2.0][i % 2], "status": "converged" if i % 5 else "failed",
             "reason": "", "residual": 0.0, "optimal.legs.prosthetic.foot.gain": 1.0 + 0.01 * i, "stable": i % 3 == 0,
             "spectral_radius": 0.9, "interleg_difference": 0.0} for i in range(20)]
    write_batch(tmp_path / "data", rows)
    assert cli.main(["sweep-report", str(tmp_path / "data"), "--out", str(tmp_path / "figures")]) == 0
    names = {p.name for p in (tmp_path / "figures").glob("*.png")}
    assert {"optimal_gain_population.png", "map_spectral_radius.png"} <= names
    assert cli.main(["sweep-report", str(tmp_path / "empty")]) == 2


def test_sweep_command_shows_progress_and_is_quiet_in_json(tmp_path, monkeypatch, capsys):
    """On a terminal the bar shows points done, failed, rate and time left (a stand-in
    bar records it); with --json no bar is made and stdout is one JSON object."""
    class Bar:
        made = []

        def __init__(self, total, initial):
            self.total, self.n = total, initial
            self.postfix = []
            Bar.made.append(self)

        def update(self, count):
            self.n += count

        def set_postfix_str(self, text):
            self.postfix.append(text)

        def close(self):
            pass

    from gaitopt.cli import batch

    monkeypatch.setattr(batch, "progress_bar", lambda enabled, total, initial, unit: Bar(total, initial)
                        if enabled else None)
    path = slope_sweep(tmp_path, count=4, batch_size=2)
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "a")]) == 0
    bar = Bar.made[-1]
    # points done of the total (tqdm adds the rate and the time left) and the failures so far
    assert bar.n == bar.total == 4 and bar.postfix[-1] == "failed 0"
    capsys.readouterr()
    count = len(Bar.made)
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "b"), "--json"]) == 0
    assert len(Bar.made) == count and json.loads(capsys.readouterr().out)["computed"] == 4


def test_an_output_folder_of_another_sweep_is_refused_before_any_work(tmp_path, capsys):
    """A second sweep into a folder holding another sweep's rows would mix the two
    datasets unnoticed (a new user's `sweep-export` wrote both, 612 rows): refused in one
    line, exit 2, the folder unchanged; the same sweep again resumes as before."""
    from gaitopt.batch.dataset import batch_files, write_batch

    first = load_sweep(slope_sweep(tmp_path, count=2, batch_size=2, name="first.toml"))
    out = tmp_path / "out"
    out.mkdir()
    write_batch(out, run_batch(first.points, first.task, first.options))
    before = batch_files(out)
    other = slope_sweep(tmp_path, count=3, batch_size=3, name="other.toml", base="rollover_gain08.toml")
    code = cli.main(["sweep", str(other), "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 2 and captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "rows of points that are not in" in lines[0] and str(out) in lines[0]
    assert batch_files(out) == before
    report = run_sweep(first, out, workers=1)   # the same sweep: nothing to do, nothing refused
    assert report.skipped == 2 and report.computed == 0


def test_a_folder_of_other_files_is_no_dataset(tmp_path, capsys):
    """A new user's trial: `sweep ... --out /` wrote its batches into /: a folder of other
    files and no batches is refused in one line before any work, nothing written; an empty
    folder, or a dataset with a report's figures beside its batches, is taken."""
    sweep = slope_sweep(tmp_path, count=2, batch_size=2)
    busy = tmp_path / "project"
    busy.mkdir()
    for name in ("notes.txt", "data.csv", "figures", "paper.tex"):
        (busy / name).write_text("") if "." in name else (busy / name).mkdir()
    assert cli.main(["sweep", str(sweep), "--out", str(busy)]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert "holds 4 files and folders (data.csv, figures, notes.txt, ...) and no sweep's batches" in line
    assert sorted(p.name for p in busy.iterdir()) == ["data.csv", "figures", "notes.txt", "paper.tex"]
    out = tmp_path / "out"
    out.mkdir()
    assert run_sweep(load_sweep(sweep), out, workers=1).computed == 2
    (out / "map.png").write_text("")
    assert run_sweep(load_sweep(sweep), out, workers=1).skipped == 2


@pytest.mark.parametrize("args, shipped_name", [(["sweep", "tutorial"], "sweeps/tutorial"),
                                                (["check", "esar_1"], "feet/esar_1")])
def test_a_shipped_file_named_without_its_folder_is_suggested(tmp_path, capsys, args, shipped_name):
    """`gaitopt sweep tutorial` said only "no such sweep file" (a new user's trial): the
    shipped file of that name in a folder is named in the same one line."""
    code = cli.main(args + (["--out", str(tmp_path / "out")] if args[0] == "sweep" else []))
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and f"a shipped one is named '{shipped_name}'" in err[0]


def test_a_gait_that_is_no_walk_of_the_model_is_a_failed_row(tmp_path):
    """A new user's sweep in slope reported the Goswami walker's 40 deg gait converged, whose
    stance foot needs the ground to pull it down (-134.7 N; `gaitopt solve` exits 1 for it):
    its row is failed, saying why, with the gait's columns and its ground contact."""
    path = tmp_path / "steep.toml"
    path.write_text(f'base = "{ROOT / "problems" / "goswami.toml"}"\ntask = "solve"\n'
                    '[[vary]]\nkey = "slope_deg"\nvalues = [3.0, 40.0]\n')
    sweep = load_sweep(path)
    rows = {r["param.slope_deg"]: r for r in run_batch(list(sweep.points), sweep.task, sweep.options)}
    assert rows[3.0]["status"] == "converged" and rows[3.0]["walkable"] is True
    assert rows[3.0]["least_normal_reaction"] == pytest.approx(135.656, abs=1e-3)   # solve's ground contact line
    steep = rows[40.0]
    assert steep["status"] == "failed" and steep["walkable"] is False
    assert steep["reason"].startswith("the gait is no walk of the model: the stance foot's normal ground reaction "
                                      "falls to -134.7 N")
    assert steep["spectral_radius"] > 1 and steep["least_normal_reaction"] < 0


def test_a_point_outside_human_ranges_is_warned_of_as_solve_warns(tmp_path, capsys):
    """A new user's trial: a sweep of person.height over [1.7, 170] ran without the warning
    that `solve` and `describe` print for a 170 m person (centimetres given as metres):
    each warned point is named, the first three, then how many more."""
    base = tmp_path / "person.toml"
    base.write_text('name = "tall"\nslope_deg = 2.0\n[person]\nheight = 1.8\nmass = 80.0\n[leg.foot]\n'
                    'kind = "parabola"\ngain = 1.5\nhindfoot_arc = 0.03\nforefoot_arc = 0.14\n')
    path = tmp_path / "heights.toml"
    path.write_text(f'base = "{base}"\ntask = "solve"\n[[vary]]\nkey = "person.height"\n'
                    'values = [1.7, 170.0, 171.0, 172.0, 173.0]\n')
    sweep = load_sweep(path)
    assert [p.warnings != () for p in sweep.points] == [False, True, True, True, True]
    lines = sweep.warnings()
    assert lines[0].startswith("point 1 ({'person.height': 170.0}): 'tall': outside human ranges: leg length")
    assert len(lines) == 4 and lines[-1] == "and 1 more points with warnings like these"
    path.write_text(f'base = "{base}"\ntask = "solve"\n[[vary]]\nkey = "person.height"\nvalues = [1.7, 170.0]\n')
    assert cli.main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1"]) == 0
    (line,) = [line for line in capsys.readouterr().err.splitlines() if line.startswith("gaitopt: warning")]
    assert "point 1 ({'person.height': 170.0}): 'tall': outside human ranges" in line


def test_the_reports_table_is_the_exported_one_and_identical_legs_have_no_asymmetry(tmp_path, capsys):
    """A new user's trial: `sweep-report`'s points.csv was in batch order with the multipliers
    as JSON lists (sweep-export writes them in point order, a column each), and a period-1
    gait of identical legs had no asymmetry columns, so it vanished from the asymmetry maps:
    its step is each leg's, the differences 0."""
    import csv

    from gaitopt.batch.dataset import write_batch

    sweep = load_sweep(slope_sweep(tmp_path, count=3, batch_size=1))
    out = tmp_path / "out"
    out.mkdir()
    rows = run_batch(sweep.points, sweep.task, sweep.options)
    for row in reversed(rows):   # the batches of a sweep finish in any order
        write_batch(out, [row])
    assert all(r["interleg_difference"] == 0.0 and r["period_difference"] == 0.0 for r in rows)
    assert cli.main(["sweep-report", str(out), "--out", str(tmp_path / "report")]) == 0
    assert cli.main(["sweep-export", str(out), "--csv", str(tmp_path / "export.csv")]) == 0
    capsys.readouterr()
    table = list(csv.DictReader(open(tmp_path / "report" / "points.csv")))
    assert [int(r["point"]) for r in table] == [0, 1, 2] and "multiplier_1_re" in table[0]
    assert table == list(csv.DictReader(open(tmp_path / "export.csv")))


def test_a_shipped_problem_is_a_base_by_name(tmp_path):
    """A new user's trial: `base = "amputee_mid"` was looked for beside the sweep file only.
    A file there comes first; a name that is neither is reported beside the sweep file."""
    path = tmp_path / "named.toml"
    path.write_text('base = "amputee_mid"\ntask = "solve"\n[[vary]]\nkey = "slope_deg"\nvalues = [2.0]\n')
    assert Path(load_sweep(path).base_source) == (ROOT / "problems" / "amputee_mid.toml").resolve()
    (tmp_path / "amputee_mid.toml").write_text((ROOT / "problems" / "goswami.toml").read_text())
    assert Path(load_sweep(path).base_source) == (tmp_path / "amputee_mid.toml").resolve()
    path.write_text('base = "no_such_walker"\ntask = "solve"\n')
    with pytest.raises(ProblemError, match=str(tmp_path / "no_such_walker")):
        load_sweep(path)


def test_a_file_given_as_a_sweep_folder_is_said_so(tmp_path, capsys):
    """An outside trial: an ordinary file was 'no such sweep folder'."""
    path = tmp_path / "afile"
    path.write_text("x")
    for command in (["sweep-export", str(path), "--csv", str(tmp_path / "x.csv")], ["sweep-report", str(path)]):
        assert cli.main(command) == 2
        assert "a file, not a sweep folder" in capsys.readouterr().err


def test_a_grown_sweep_numbers_its_earlier_rows_anew(tmp_path):
    """An outside trial added a value to a [[vary]] list and resumed: the rows of the first
    run kept their old places (two rows of point 2, none of 6).  The places are the sweep's
    as of its last run (`POINT_ORDER`)."""
    from gaitopt.batch.dataset import write_batch

    out = tmp_path / "out"
    first = load_sweep(slope_sweep(tmp_path, count=2, batch_size=2, name="s.toml"))   # 2 and 4 deg
    write_batch(out, run_batch(first.points, first.task, first.options))
    grown = load_sweep(slope_sweep(tmp_path, count=3, batch_size=2, name="s.toml"))   # 2, 3 and 4 deg
    assert run_sweep(grown, out, workers=1).computed == 1
    places = {row["param.slope_deg"]: row["point"] for row in read_dataset(out)}
    assert places == {2.0: 0, 3.0: 1, 4.0: 2} == {p.values["slope_deg"]: p.index for p in grown.points}
