"""Sweep files (TOML): the base problem, the task and its options, sampled
persons and varied keys, validated into a `Sweep` of resolved points, each
keyed by the hash of its resolved problem and task (docs/theory/sweeps.md)."""

from __future__ import annotations

import contextlib
import copy
import enum
import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitopt.model.key_paths import set_dotted, suggest
from gaitopt.model.keys import ProblemError, toml_value
from gaitopt.model.problem import from_dict, load, read_toml
from gaitopt.periodic.basins import COORDINATES


class Task(enum.Enum):
    SOLVE = "solve"
    SYMMETRIZE = "symmetrize"
    CONTINUE = "continue"
    BASIN = "basin"


TASK_OPTIONS = {
    Task.SOLVE: {"period": "force the gait of this many steps (default: the gait the walker settles into)",
                 "max_steps": "steps simulated at most from the default start to find that gait (default 1000)"},
    Task.SYMMETRIZE: {"target": "interleg or period (default interleg)",
                      "vary": "prosthetic parameters (default [\"legs.prosthetic.foot.gain\"])",
                      "max_steps": "steps simulated at most to judge whether the answer is walked (default 1000)"},
    Task.CONTINUE: {"parameter": "the continuation parameter", "start": "its first value", "stop": "its last value",
                    "period": "steps in the period (default: the gait the walker walks at start)"},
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
    "plane": (lambda v: _strings(v) and len(v) == 2 and len(set(v)) == 2 and set(v) <= set(COORDINATES)
              and set(v) != {"stance_angle", "swing_angle"},
              f"two different names of {', '.join(COORDINATES)}, not both angles (a post-impact state's "
              "trailing foot on the slope ties them together)"),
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
    index: int = 0
    """The point's place in the sweep, from 0: persons, then the varied values in the
    order of the file (the tables' column `point`)."""
    warnings: tuple[str, ...] = ()
    """Its problem's plausibility warnings (`Problem.warnings`: a person outside human
    ranges, a leg in centimetres), as the other commands print them."""


@dataclass(frozen=True)
class Sweep:
    source: str
    name: str
    task: Task
    options: dict
    batch_size: int
    points: tuple[Point, ...]
    base_source: str

    def warnings(self, shown: int = 3) -> list[str]:
        """The points' plausibility warnings, each with its point: the first `shown`, then
        how many more points have some."""
        warned = [(p, line) for p in self.points for line in p.warnings]
        lines = [f"point {p.index} ({p.values}): {line}" for p, line in warned[:shown]]
        rest = len({p.index for p, _ in warned[shown:]} - {p.index for p, _ in warned[:shown]})
        return lines + ([f"and {rest} more points with warnings like these"] if rest else [])

    def batches(self, todo) -> list[list[Point]]:
        todo = list(todo)
        return [todo[i:i + self.batch_size] for i in range(0, len(todo), self.batch_size)]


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
        raise _error(source, key, f"{toml_value(spec)}: a table with distribution = one of {', '.join(DISTRIBUTIONS)}")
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
            raise _error(source, f"{key}.{name}", f"{toml_value(bound)}: a finite number")
    if not low < high:
        raise _error(source, key, f"low = {toml_value(low)} must be below high = {toml_value(high)}")
    if spec["distribution"] == "uniform":
        if not (math.isfinite(low) and math.isfinite(high)):
            raise _error(source, key, "a uniform distribution needs both low and high")
        return rng.uniform(low, high, count)
    mean, std = spec.get("mean"), spec.get("std")
    if not _is_number(mean):
        raise _error(source, f"{key}.mean", f"{toml_value(mean)}: a normal distribution needs a finite mean")
    if not (_is_number(std) and std > 0):
        raise _error(source, f"{key}.std", f"{toml_value(std)}: a normal distribution needs std > 0")
    a, b = (low - mean) / std, (high - mean) / std
    if not ndtr(b) - ndtr(a) > 1e-9:
        raise _error(source, key, f"[{low:g}, {high:g}] lies more than 6 standard deviations from the mean "
                     f"{mean:g}: almost no person of that distribution falls inside")
    return truncnorm(a, b, loc=mean, scale=std).rvs(count, random_state=rng)


def _values(source, where, table, rng) -> list:
    given = [k for k in ("values", "grid", "distribution") if k in table]
    if len(given) > 1:
        raise _error(source, where, f"give one of values, grid or distribution, not {' and '.join(given)}")
    if given and given[0] != "distribution":   # a distribution's keys are checked by sample_values
        unknown = sorted(set(table) - {"key", given[0]})
        if unknown:
            raise _error(source, f"{where}.{unknown[0]}", f"not a key of a [[vary]] table with {given[0]}; "
                         f"allowed: key, {given[0]}")
    if "values" in table:
        if not isinstance(table["values"], list) or not table["values"]:
            raise _error(source, f"{where}.values", "a non-empty list")
        return list(table["values"])
    if "grid" in table:
        grid = table["grid"]
        if not (isinstance(grid, list) and len(grid) == 3 and _is_number(grid[0]) and _is_number(grid[1])
                and isinstance(grid[2], int) and not isinstance(grid[2], bool) and grid[2] >= 1):
            raise _error(source, f"{where}.grid", f"{toml_value(grid)}: [start, stop, count], count an integer >= 1")
        return [float(v) for v in np.linspace(grid[0], grid[1], grid[2])]
    if "distribution" in table:
        count = table.get("count")
        if not _count(1)(count):
            raise _error(source, f"{where}.count", "a sampled parameter needs count, an integer >= 1")
        return [float(v) for v in sample_values(source, where, table, count, rng)]
    raise _error(source, where, "needs values, grid or distribution")


POPULATION_KEYS = {"segments": ("person.mass", "person.leg_length"), "height": ("person.mass", "person.height")}
"""The person keys [population] samples, by the base person's route: segment data
(masses scale with person.mass, heights with person.leg_length) or height and a table."""


def _person_sample(base_raw: dict, sample: dict) -> dict:
    """The base person with the sampled keys: set directly for a person from height and
    mass; for segment data, masses scaled with the body mass and heights with the leg length."""
    person = dict(base_raw["person"])
    if "height" in person:
        person.update({key.split(".", 1)[1]: value for key, value in sample.items()})
        return person
    mass_scale = sample.get("person.mass", person["mass"]) / person["mass"]
    length_scale = sample.get("person.leg_length", person["leg_length"]) / person["leg_length"]
    for key in list(person):
        if key.endswith("_mass"):
            person[key] = person[key] * mass_scale
        elif key.endswith(("_height", "_radius_of_gyration")) or key == "leg_length":
            person[key] = person[key] * length_scale
    person["mass"] = sample.get("person.mass", person["mass"])
    return person


def point_key(raw: dict, task: Task, options: dict) -> str:
    """sha256 of the resolved problem, the task and its options (canonical JSON: a whole
    number written 3 or 3.0 is the same number, so the same point)."""
    text = json.dumps({"problem": _as_floats(raw), "task": task.value, "options": _as_floats(options)},
                      sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _as_floats(value):
    """`value` with every int (not bool) a float, in its dicts and lists."""
    if isinstance(value, dict):
        return {k: _as_floats(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_as_floats(v) for v in value]
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def load_sweep(path) -> Sweep:
    """Read and validate a sweep file (module docstring); every point's problem is
    resolved and validated here, so a bad point is refused before anything runs.  A
    shipped sweep is found by name ("sweeps/population")."""
    from gaitopt.model.shipped import problem as shipped_problem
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
        raise _error(source, "task", f"{toml_value(raw['task'])}: one of {', '.join(t.value for t in Task)}") from None
    options = _task_options(source, raw, task)
    batch_size = raw.get("batch_size", 10)
    if not _count(1)(batch_size):
        raise _error(source, "batch_size", f"{toml_value(batch_size)}: an integer >= 1")
    seed = raw.get("seed", 0)
    if not _count(0)(seed):
        raise _error(source, "seed", f"{toml_value(seed)}: an integer >= 0")
    for key, kind, words in (("base", str, "a problem file's path"), ("set", dict, "a table of dotted keys"),
                             ("population", dict, "a table"), ("vary", list, "an array of tables ([[vary]])"),
                             ("name", str, "a string")):
        if key in raw and not isinstance(raw[key], kind):
            raise _error(source, key, f"{toml_value(raw[key])}: must be {words}")
    if not all(isinstance(table, dict) for table in raw.get("vary", [])):
        raise _error(source, "vary", "each [[vary]] entry must be a table")
    rng = np.random.default_rng(seed)
    # Beside the sweep file (".toml" may be left out), else a shipped problem by name ("amputee_mid").
    base_path = resolve(path.parent / raw["base"]).resolve()
    if not base_path.exists() and not Path(raw["base"]).is_absolute() and not raw["base"].startswith((".", "~")):
        with contextlib.suppress(FileNotFoundError, OSError):
            base_path = shipped_problem(raw["base"])
    base = load(base_path)   # its own mistakes are the base file's
    if raw.get("set"):
        try:
            base = load(base_path, raw["set"])
        except ProblemError as error:   # the sweep file's, in its [set] (an outside trial: the base was named)
            raise ProblemError(source, f"[set]: {error.reason}", f"set.{error.key}" if error.key else "set") from None
    _check_task_keys(source, base, task, options)
    people = _people(source, raw.get("population"), base, rng)
    columns = [(table["key"], _values(source, f"vary[{i}]", table, rng)) for i, table in _vary_tables(source, raw)]
    sampled = set(people[0] or ())
    for i, (key, _) in enumerate(columns):
        if key in sampled:
            raise _error(source, f"vary[{i}].key", f"{toml_value(key)} is sampled by [population] already: vary it there or "
                         "here, not both")
    points = _points(source, base.raw, people, columns, task, options)
    return Sweep(source, raw.get("name", path.stem), task, options, batch_size, tuple(points), str(base_path))


def _task_options(source, raw: dict, task: Task) -> dict:
    """The [task_options] table, each option checked against its rule."""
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
            raise _error(source, f"task_options.{key}", f"{toml_value(value)}: must be {words}")
    if task is Task.CONTINUE:
        for key in ("parameter", "start", "stop"):
            if key not in options:
                raise _error(source, f"task_options.{key}", f"missing: {allowed[key]}")
        if options["start"] == options["stop"]:
            raise _error(source, "task_options.stop", f"{toml_value(options['stop'])}: the same as start; a branch needs "
                         "two different values")
    return options


def _check_task_keys(source, base, task: Task, options: dict) -> None:
    """The task's problem keys (symmetrize's `vary`, continue's `parameter`) checked against
    the base problem now, so that a short form or a misspelt key is refused before any point runs."""
    from gaitopt.amputee.design import design_parameters
    from gaitopt.continuation.parameters import continuation_parameter, refused_value

    try:
        if task is Task.SYMMETRIZE:
            design_parameters(base, tuple(options.get("vary", ("legs.prosthetic.foot.gain",))))
        elif task is Task.CONTINUE:
            parameter = continuation_parameter(base, options["parameter"])
    except ProblemError as error:
        key = "task_options.vary" if task is Task.SYMMETRIZE else "task_options.parameter"
        raise _error(source, key, error.reason) from None
    if task is Task.CONTINUE:   # an end the key cannot take failed every point (an outside trial)
        for key in ("start", "stop"):
            if (refused := refused_value(parameter, base, float(options[key]))) is not None:
                raise _error(source, f"task_options.{key}", f"{toml_value(options[key])}: {refused}")


def _people(source, population: dict | None, base, rng) -> list:
    """The sampled persons ({person key: value}) of [population], or [None] for the base
    person alone."""
    if population is None:
        return [None]
    if base.person is None or "person" not in base.raw or base.raw["person"].get("interpolate"):
        raise _error(source, "population", "needs a base problem with segment data or height in [person]")
    allowed = POPULATION_KEYS["height" if "height" in base.raw["person"] else "segments"]
    for key in sorted(set(population) - {"count"}):
        if key not in allowed:
            hint = suggest(key if "." in key else f"person.{key}", allowed)
            raise _error(source, f"population.{key}", f"unknown{hint}; allowed for this base person: count, "
                         + ", ".join(f'"{k}"' for k in allowed))
    count = population.get("count")
    if not _count(1)(count):
        raise _error(source, "population.count", f"{toml_value(count)}: an integer >= 1")
    sampled = {key: sample_values(source, f"population.{key}", population[key], count, rng)
               for key in allowed if key in population}
    return [{key: float(values[i]) for key, values in sampled.items()} for i in range(count)]


def _vary_tables(source, raw: dict):
    first = {}
    for i, table in enumerate(raw.get("vary", [])):
        if "key" not in table:
            raise _error(source, f"vary[{i}].key", "missing: the dotted problem key to vary")
        if table["key"] in first:
            raise _error(source, f"vary[{i}].key", f"{toml_value(table['key'])} is varied already by vary[{first[table['key']]}]: "
                         "give all its values in one table")
        first[table["key"]] = i
        yield i, table


def _points(source, base_raw: dict, people: list, columns: list, task: Task, options: dict) -> list[Point]:
    """Every person with every combination of the varied values, each problem resolved
    and validated."""
    points, first = [], {}
    for index, (person, combo) in enumerate(itertools.product(people, itertools.product(*[v for _, v in columns]))):
        point_raw = copy.deepcopy(base_raw)
        values = {}
        if person is not None:
            point_raw["person"] = _person_sample(base_raw, person)
            values.update({"person": index // max(1, math.prod(len(v) for _, v in columns)), **person})
        for (key, _), value in zip(columns, combo):
            set_dotted(point_raw, key, value, source)
            values[key] = value
        try:
            problem = from_dict(copy.deepcopy(point_raw), source=f"{source} point {index}")
        except ProblemError as error:
            raise ProblemError(source, f"point {index} ({values}): {error.reason}", error.key) from None
        key = point_key(point_raw, task, options)
        if key in first:   # the dataset keeps one row per problem: a repeat would silently vanish
            raise ProblemError(source, f"point {index} ({values}) is the same problem as point {first[key]}: "
                               "a value repeats", "vary")
        first[key] = index
        points.append(Point(key, values, point_raw, index, tuple(problem.warnings())))
    return points
