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
    total_mass = {distribution = "normal", mean = 80.0, std = 12.0, low = 55.0, high = 110.0}
    leg_length = {distribution = "uniform", low = 0.85, high = 1.0}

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
`simulate.integrators`), so every later batch on that worker reuses them, and a
batch that moves to another worker builds the model there once.  The shooting
systems derived from it are cached per structure and mesh plan (the phases a gait
visits and power-of-two Runge-Kutta step counts, `orbit.shooting_system`), so a
population reuses a few dozen of them rather than building one per point.
"""

from __future__ import annotations

import contextlib
import copy
import enum
import hashlib
import itertools
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gaitopt.base import interrupts
from gaitopt.base.files import atomic_path
from gaitopt.base.tables import versions
from gaitopt.model.problem import (
    Problem,
    ProblemError,
    from_dict,
    load,
    read_toml,
    set_dotted,
)


class Task(enum.Enum):
    SOLVE = "solve"
    SYMMETRIZE = "symmetrize"
    CONTINUE = "continue"
    BASIN = "basin"


TASK_OPTIONS = {
    Task.SOLVE: {"period": "force the gait of this many steps (default: the gait the walker settles into)",
                 "max_steps": "steps simulated at most from the default start to find that gait (default 1000)"},
    Task.SYMMETRIZE: {"target": "interleg or period (default interleg)",
                      "vary": "prosthetic parameters (default [\"prosthetic.foot.gain\"])",
                      "max_steps": "steps simulated at most to judge whether the answer is walked (default 1000)"},
    Task.CONTINUE: {"parameter": "the continuation parameter", "start": "its first value", "stop": "its last value",
                    "period": "steps in the period (default 1)"},
    Task.BASIN: {"grid": "points per axis (default 21)", "steps": "steps per state (default 30)",
                 "plane": "two coordinates (default [\"stance_angle\", \"stance_rate\"])",
                 "span": "half-widths (default [0.1, 0.5])"},
}
SWEEP_KEYS = {"name", "base", "task", "seed", "batch_size", "set", "population", "vary", "task_options"}


def _count(minimum):
    return lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= minimum


def _strings(v):
    return isinstance(v, list) and v and all(isinstance(x, str) for x in v)


# What each task option must be: (test, in words).
OPTION_RULES = {
    "period": (_count(1), "an integer >= 1"),
    "max_steps": (_count(1), "an integer >= 1"),
    "target": (lambda v: v in ("interleg", "period"), '"interleg" or "period"'),
    "vary": (_strings, "a non-empty list of names"),
    "parameter": (lambda v: isinstance(v, str) and v, "a parameter name"),
    "start": (lambda v: _is_number(v), "a number"),
    "stop": (lambda v: _is_number(v), "a number"),
    "grid": (_count(2), "an integer >= 2"),
    "steps": (_count(1), "an integer >= 1"),
    "plane": (lambda v: _strings(v) and len(v) == 2 and len(set(v)) == 2, "two different coordinate names"),
    "span": (lambda v: isinstance(v, list) and len(v) == 2 and all(_is_number(x) and x > 0 for x in v),
             "two half-widths > 0"),
}
DISTRIBUTIONS = ("normal", "uniform")


@dataclass(frozen=True)
class Point:
    """One point of a sweep: its varied values (for the table) and the resolved problem."""

    key: str
    values: dict
    raw: dict


@dataclass(frozen=True)
class Sweep:
    source: str
    name: str
    task: Task
    options: dict
    batch_size: int
    points: tuple[Point, ...]
    base_source: str

    def batches(self, todo) -> list[list[Point]]:
        todo = list(todo)
        return [todo[i:i + self.batch_size] for i in range(0, len(todo), self.batch_size)]


# ---------------------------------------------------------------------------
# Sweep files
# ---------------------------------------------------------------------------

def _error(source, key, message):
    return ProblemError(source, f"key '{key}': {message}", key)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def sample_values(source, key, spec, count, rng) -> np.ndarray:
    """`count` samples of a distribution table: uniform on [low, high], or normal of mean
    and std truncated to [low, high] (each bound optional: scipy.stats.truncnorm), so that
    no sample piles up at a bound."""
    from scipy.special import ndtr
    from scipy.stats import truncnorm

    if not isinstance(spec, dict) or spec.get("distribution") not in DISTRIBUTIONS:
        raise _error(source, key, f"{spec!r}: a table with distribution = one of {', '.join(DISTRIBUTIONS)}")
    allowed = {"distribution", "low", "high", "count"}
    if spec["distribution"] == "normal":
        allowed |= {"mean", "std"}
    unknown = sorted(set(spec) - allowed - {"key"})
    if unknown:
        raise _error(source, f"{key}.{unknown[0]}", f"not a key of a {spec['distribution']} distribution; "
                     f"allowed: {', '.join(sorted(allowed))}")
    low, high = spec.get("low", -math.inf), spec.get("high", math.inf)
    for name, bound in (("low", low), ("high", high)):
        if name in spec and not _is_number(bound):
            raise _error(source, f"{key}.{name}", f"{bound!r}: a finite number")
    if not low < high:
        raise _error(source, key, f"low = {low!r} must be below high = {high!r}")
    if spec["distribution"] == "uniform":
        if not (math.isfinite(low) and math.isfinite(high)):
            raise _error(source, key, "a uniform distribution needs both low and high")
        return rng.uniform(low, high, count)
    mean, std = spec.get("mean"), spec.get("std")
    if not _is_number(mean):
        raise _error(source, f"{key}.mean", f"{mean!r}: a normal distribution needs a finite mean")
    if not (_is_number(std) and std > 0):
        raise _error(source, f"{key}.std", f"{std!r}: a normal distribution needs std > 0")
    a, b = (low - mean) / std, (high - mean) / std
    if not ndtr(b) - ndtr(a) > 1e-9:
        raise _error(source, key, f"[{low:g}, {high:g}] lies more than 6 standard deviations from the mean "
                     f"{mean:g}: almost no person of that distribution falls inside")
    return truncnorm(a, b, loc=mean, scale=std).rvs(count, random_state=rng)


def _values(source, where, table, rng) -> list:
    if "values" in table:
        if not isinstance(table["values"], list) or not table["values"]:
            raise _error(source, f"{where}.values", "a non-empty list")
        return list(table["values"])
    if "grid" in table:
        grid = table["grid"]
        if not (isinstance(grid, list) and len(grid) == 3 and _is_number(grid[0]) and _is_number(grid[1])
                and isinstance(grid[2], int) and not isinstance(grid[2], bool) and grid[2] >= 1):
            raise _error(source, f"{where}.grid", f"{grid!r}: [start, stop, count], count an integer >= 1")
        return [float(v) for v in np.linspace(grid[0], grid[1], grid[2])]
    if "distribution" in table:
        count = table.get("count")
        if not (isinstance(count, int) and count >= 1):
            raise _error(source, f"{where}.count", "a sampled parameter needs count, an integer >= 1")
        return [float(v) for v in sample_values(source, where, table, count, rng)]
    raise _error(source, where, "needs values, grid or distribution")


def _person_sample(base_raw: dict, total_mass: float, leg_length: float) -> dict:
    """The base person scaled: masses with the total mass, heights with the leg length."""
    person = dict(base_raw["person"])
    mass_scale = total_mass / person["total_mass"]
    length_scale = leg_length / person["leg_length"]
    for key in list(person):
        if key.endswith("_mass"):
            person[key] = person[key] * mass_scale
        elif key.endswith("_height") or key == "leg_length":
            person[key] = person[key] * length_scale
    return person


def point_key(raw: dict, task: Task, options: dict) -> str:
    """sha256 of the resolved problem, the task and its options (canonical JSON)."""
    text = json.dumps({"problem": raw, "task": task.value, "options": options}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def load_sweep(path) -> Sweep:
    """Read and validate a sweep file (module docstring); every point's problem is
    resolved and validated here, so a bad point is refused before anything runs.  A
    shipped sweep is found by name ("sweeps/population")."""
    from gaitopt.model.shipped import resolve

    path = resolve(path)
    source = str(path)
    raw = read_toml(path, "sweep file", SWEEP_KEYS)
    for key in ("base", "task"):
        if key not in raw:
            raise _error(source, key, "missing")
    try:
        task = Task(raw["task"])
    except ValueError:
        raise _error(source, "task", f"{raw['task']!r}: one of {', '.join(t.value for t in Task)}") from None
    options = raw.get("task_options", {})
    if not isinstance(options, dict):
        raise _error(source, "task_options", "a table")
    allowed = TASK_OPTIONS[task]
    for key, value in options.items():
        if key not in allowed:
            raise _error(source, f"task_options.{key}", f"not an option of task {task.value}; allowed: "
                         f"{', '.join(allowed)}")
        test, words = OPTION_RULES[key]
        if not test(value):
            raise _error(source, f"task_options.{key}", f"{value!r}: must be {words}")
    if task is Task.CONTINUE:
        for key in ("parameter", "start", "stop"):
            if key not in options:
                raise _error(source, f"task_options.{key}", f"missing: {allowed[key]}")
    batch_size = raw.get("batch_size", 10)
    if not _count(1)(batch_size):
        raise _error(source, "batch_size", f"{batch_size!r}: an integer >= 1")
    seed = raw.get("seed", 0)
    if not _count(0)(seed):
        raise _error(source, "seed", f"{seed!r}: an integer >= 0")
    for key, kind, words in (("base", str, "a problem file's path"), ("set", dict, "a table of dotted keys"),
                             ("population", dict, "a table"), ("vary", list, "an array of tables ([[vary]])"),
                             ("name", str, "a string")):
        if key in raw and not isinstance(raw[key], kind):
            raise _error(source, key, f"{raw[key]!r}: must be {words}")
    if not all(isinstance(table, dict) for table in raw.get("vary", [])):
        raise _error(source, "vary", "each [[vary]] entry must be a table")
    rng = np.random.default_rng(seed)
    base_path = (path.parent / raw["base"]).resolve()
    base = load(base_path, raw.get("set", {}))
    base_raw = base.raw
    columns: list[tuple[str, list]] = []
    population = raw.get("population")
    if population is not None:
        if base.person is None or "person" not in base_raw or base_raw["person"].get("interpolate"):
            raise _error(source, "population", "needs a base problem with segment data in [person]")
        unknown = sorted(set(population) - {"count", "total_mass", "leg_length"})
        if unknown:
            raise _error(source, f"population.{unknown[0]}", "unknown; allowed: count, total_mass, leg_length")
        count = population.get("count")
        if not (isinstance(count, int) and count >= 1):
            raise _error(source, "population.count", f"{count!r}: an integer >= 1")
        masses = sample_values(source, "population.total_mass", population.get("total_mass"), count, rng)
        lengths = sample_values(source, "population.leg_length", population.get("leg_length"), count, rng)
        people = [(float(m), float(l)) for m, l in zip(masses, lengths)]
    else:
        people = [None]
    for i, table in enumerate(raw.get("vary", [])):
        if "key" not in table:
            raise _error(source, f"vary[{i}].key", "missing: the dotted problem key to vary")
        columns.append((table["key"], _values(source, f"vary[{i}]", table, rng)))
    points = []
    for index, (person, combo) in enumerate(itertools.product(people, itertools.product(*[v for _, v in columns]))):
        point_raw = copy.deepcopy(base_raw)
        values = {}
        if person is not None:
            point_raw["person"] = _person_sample(base_raw, *person)
            values.update({"person": index // max(1, math.prod(len(v) for _, v in columns)),
                           "person.total_mass": person[0], "person.leg_length": person[1]})
        for (key, _), value in zip(columns, combo):
            set_dotted(point_raw, key, value, source)
            values[key] = value
        try:
            from_dict(copy.deepcopy(point_raw), source=f"{source} point {index}")
        except ProblemError as error:
            raise ProblemError(source, f"point {index} ({values}): {error.reason}", error.key) from None
        points.append(Point(point_key(point_raw, task, options), values, point_raw))
    return Sweep(source, raw.get("name", path.stem), task, options, batch_size, tuple(points), str(base_path))


# ---------------------------------------------------------------------------
# One batch (runs on a worker)
# ---------------------------------------------------------------------------

def _solve_row(problem: Problem, options: dict) -> dict:
    from gaitopt.periodic.attractor import AttractorSettings
    from gaitopt.periodic.orbit import OrbitSettings, solve

    settings = OrbitSettings(period=options.get("period"),
                             attractor=AttractorSettings(max_steps=options.get("max_steps", 1000)))
    gait = solve(problem, settings)
    row = {"status": "converged" if gait.converged else "failed", "reason": gait.reason,
           "residual": float(gait.residual)}
    if gait.converged:
        row.update(_gait_columns(gait))
    return row


def _gait_columns(gait) -> dict:
    row = {"stable": bool(gait.stable), "spectral_radius": float(gait.spectral_radius),
           "step_period": float(gait.step_period), "period": int(gait.period),
           "multipliers_re": json.dumps([float(v.real) for v in gait.floquet_multipliers]),
           "multipliers_im": json.dumps([float(v.imag) for v in gait.floquet_multipliers]),
           "interleg_angle": float(np.mean([s.interleg_angle for s in gait.steps])),
           "velocity": float(np.mean([s.velocity for s in gait.steps])),
           "cost_of_transport": float(gait.cost_of_transport),
           # What the walker does from its default start, and whether this gait is it.
           "walked": gait.walked,
           "attractor": gait.attractor.kind.value if gait.attractor else None,
           "attractor_period": gait.attractor.period if gait.attractor else None}
    if len(gait.steps) % 2 == 0 and len({s.stance_leg for s in gait.steps}) == 2:
        from gaitopt.amputee.symmetry import asymmetry

        a = asymmetry(gait)
        row.update(interleg_difference=float(a.interleg_difference), period_difference=float(a.period_difference))
    return row


def _symmetrize_row(problem: Problem, options: dict) -> dict:
    from gaitopt.amputee.symmetry import SymmetrySettings, SymmetryTarget, symmetrize
    from gaitopt.periodic.attractor import AttractorSettings

    vary = tuple(options.get("vary", ("prosthetic.foot.gain",)))
    settings = SymmetrySettings(attractor=AttractorSettings(max_steps=options.get("max_steps", 1000)))
    result = symmetrize(problem, SymmetryTarget(options.get("target", "interleg")), vary, settings)
    row = {"status": "converged" if result.converged else "failed", "reason": result.reason,
           "residual": float(abs(result.constraint)) if result.constraint is not None else math.nan}
    for key, value in result.parameters.items():
        row[f"optimal.{key}"] = float(value)
    if result.gait is not None and result.gait.converged:
        row.update(_gait_columns(result.gait))
    return row


def _continue_row(problem: Problem, options: dict) -> dict:
    from gaitopt.continuation.gaits import PALC, continue_gait
    from gaitopt.periodic.orbit import OrbitSettings

    branch = continue_gait(problem, options["parameter"], float(options["start"]), float(options["stop"]),
                           PALC(switch_branches=False), OrbitSettings(period=options.get("period", 1)))
    values = [p.parameter for p in branch.points]
    return {"status": "failed" if branch.end is None or branch.end.failed else "converged",
            "reason": branch.end_reason, "residual": 0.0, "branch_points": len(values),
            "branch_from": float(values[0]), "branch_to": float(values[-1]),
            "special": json.dumps([{"kind": s.kind.value, "parameter": s.parameter} for s in branch.special])}


def _basin_row(problem: Problem, options: dict) -> dict:
    """The gait and its basin area (the fraction of the slice that converges to it)."""
    from gaitopt.periodic.basins import BasinSettings, basin
    from gaitopt.periodic.orbit import solve

    gait = solve(problem)
    row = {"status": "converged" if gait.converged else "failed", "reason": gait.reason,
           "residual": float(gait.residual)}
    if gait.converged:
        settings = BasinSettings(grid=options.get("grid", 21), steps=options.get("steps", 30),
                                 plane=tuple(options.get("plane", ("stance_angle", "stance_rate"))),
                                 span=tuple(options.get("span", (0.1, 0.5))))
        result = basin(gait, settings)
        row.update(_gait_columns(gait), basin_area=result.area, basin_counts=json.dumps(result.counts()))
    return row


RUNNERS = {Task.SOLVE: _solve_row, Task.SYMMETRIZE: _symmetrize_row, Task.CONTINUE: _continue_row,
           Task.BASIN: _basin_row}


def run_point(point: Point, task: Task, options: dict) -> dict:
    """One point's row: its key and values, the task's result, or the reason it failed."""
    start = time.perf_counter()
    row = {"key": point.key, **{f"param.{k}": v for k, v in point.values.items()}}
    try:
        problem = from_dict(copy.deepcopy(point.raw), source=f"point {point.key}")
        row.update(RUNNERS[task](problem, options))
    except Exception as error:  # a failed point is a row with its reason, never a gap
        row.update(status="error", reason=f"{type(error).__name__}: {error}", residual=math.nan)
    row["seconds"] = time.perf_counter() - start
    row.update({f"{name}_version": value for name, value in versions().items()})
    return row


def run_batch(points: list[Point], task: Task, options: dict) -> list[dict]:
    """The rows of a batch of points (the unit of work a Dask worker runs)."""
    return [run_point(point, task, options) for point in points]


# ---------------------------------------------------------------------------
# The dataset
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Dataset:
    """The finished batches of a sweep's output folder: their rows (one per point key:
    a converged row wins over a failed one, else the newest file's) and the batch files
    that could not be read (truncated or not Parquet)."""

    rows: tuple[dict, ...]
    corrupt: tuple[Path, ...]

    def keys(self, failed: bool = True) -> set[str]:
        """The keys of the rows (without the failed ones, with `failed` False)."""
        return {r["key"] for r in self.rows if failed or r.get("status") == "converged"}


def _batch_files(out: Path) -> list[Path]:
    return sorted(Path(out).glob("batch-*.parquet"), key=lambda p: (p.stat().st_mtime_ns, p.name))


def read_dataset_files(out: Path, columns=None) -> Dataset:
    """Read every finished batch file of `out` (module docstring); see `Dataset`."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    by_key: dict[str, dict] = {}
    corrupt = []
    for path in _batch_files(out):
        try:
            rows = pq.read_table(path, columns=columns).to_pylist()
        except (OSError, pa.ArrowException, ValueError):
            corrupt.append(path)
            continue
        for row in rows:
            old = by_key.get(row["key"])
            if old is None or row.get("status") == "converged" or old.get("status") != "converged":
                by_key[row["key"]] = row
    return Dataset(tuple(by_key.values()), tuple(corrupt))


def done_keys(out: Path) -> set[str]:
    """Keys of the rows already in the dataset (readable finished batch files only)."""
    return read_dataset_files(out, columns=["key"]).keys()


def write_batch(out: Path, rows: list[dict]) -> Path:
    """One finished batch as a Parquet file, written under a temporary name and renamed."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = hashlib.sha256("".join(sorted(r["key"] for r in rows)).encode()).hexdigest()[:16]
    path = out / f"batch-{name}.parquet"
    columns = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    table = pa.table({c: [row.get(c) for row in rows] for c in columns})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return path


def read_dataset(out: Path) -> list[dict]:
    """Every row of the dataset (readable finished batches; one row per point)."""
    return list(read_dataset_files(out).rows)


def set_aside(paths) -> list[Path]:
    """Rename unreadable batch files out of the dataset (`.corrupt-<name>`): their
    points are then computed again.  Returns the new paths."""
    moved = []
    for path in paths:
        target = path.with_name(f".corrupt-{path.name}")
        os.replace(path, target)
        moved.append(target)
    return moved


# ---------------------------------------------------------------------------
# Running a sweep
# ---------------------------------------------------------------------------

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

    def to_dict(self) -> dict:
        return {"total": self.total, "skipped": self.skipped, "computed": self.computed, "failed": self.failed,
                "seconds": self.seconds, "batch_files": len(self.files), "set_aside": self.set_aside}


def local_cluster(workers: int):
    """A LocalCluster of `workers` single-threaded worker processes, every socket on
    127.0.0.1 (scheduler, workers, and the scheduler's small HTTP server on a free port;
    the Bokeh dashboard is not installed, so there is none)."""
    import logging
    import signal
    import threading

    from distributed import LocalCluster

    # Ctrl-C is the client's to handle (it shuts the cluster down and keeps the finished
    # batches): worker processes started while SIGINT is ignored inherit that.  The
    # cluster's own warnings (tasks cancelled by the shutdown, say) are silenced too.
    main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                            dashboard_address="127.0.0.1:0", worker_dashboard_address="127.0.0.1:0",
                            silence_logs=logging.ERROR)
    finally:
        if main:
            signal.signal(signal.SIGINT, previous)


class SchedulerError(RuntimeError):
    """A Dask scheduler that cannot be reached, or has no workers, within the timeout."""


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int = 2, connect_timeout: float = 10.0):
    """A Dask client: of the scheduler at `scheduler` (Dask's configuration applies), or
    of a `local_cluster` of `workers` processes, closed on exit.  A scheduler that does
    not answer, or has no worker, within `connect_timeout` seconds is a SchedulerError
    (a bad address, a ValueError)."""
    from distributed import Client

    if scheduler:
        try:
            client = Client(scheduler, timeout=connect_timeout)
        except OSError as error:
            raise SchedulerError(f"the Dask scheduler at {scheduler} does not answer ({error})") from None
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
    points whose rows failed.  `client`: an existing Dask client; else `scheduler` (an
    address) or a local cluster of `workers` processes.  Unreadable batch files are set
    aside (`set_aside`, listed in the report) and their points computed again.
    `progress(done, failed, total)` is called after each batch."""
    from distributed import as_completed

    out = Path(out)
    dataset = read_dataset_files(out, columns=["key", "status"]) if out.exists() else Dataset((), ())
    done = dataset.keys(failed=not retry_failed)
    todo = [p for p in sweep.points if p.key not in done]
    report = SweepReport(len(sweep.points), len(sweep.points) - len(todo))
    report.set_aside = [str(p) for p in set_aside(dataset.corrupt)]
    start = time.perf_counter()
    if progress:
        progress(report.skipped, 0, report.total)
    if not todo:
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
                written.append(write_batch(out, rows))
                report.files.append(str(written[-1]))
                report.computed += len(rows)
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
    for path in _batch_files(out):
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
