"""Saved results read back: `load_result` rebuilds a `Gait` or a `Branch` from the
JSON that `solve --json`, `continue --json`, `Gait.save` and `Branch.save` write
(docs/problem-files.md, "Saved results"); `continuation.restart` continues from a
labelled point of a saved branch.

A file is not trusted: a gait is rebuilt from the problem file's table saved in it,
the shooting system of its saved phase plan and its saved unknowns z, polished by
Newton's method and described again, which verifies it by an independent
simulation; it must come back within the solve's `verify_tol` of the saved state.
A branch's points are kept as the data saved (rebuilding 200 gaits would take
minutes); `rebuild` turns any of them into a verified gait, and `restart` does so
for the point it starts from.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from gaitopt.base.plain import PlainDataError, from_plain
from gaitopt.continuation.bordered import Condition
from gaitopt.continuation.branch import (
    Branch,
    BranchEnd,
    BranchPoint,
    ContinuationSettings,
    SpecialAction,
    SpecialKind,
    SpecialPoint,
)
from gaitopt.continuation.curve_result import CURVE_KINDS, CurvePoint, SpecialCurve
from gaitopt.continuation.parameter_pair import ParameterPair
from gaitopt.continuation.parameters import continuation_parameter
from gaitopt.continuation.saved_descriptors import descriptor_mismatch, saved_mismatch
from gaitopt.hybrid.steps import Step
from gaitopt.model.keys import ContactModel, ProblemError
from gaitopt.model.problem import Problem, from_dict
from gaitopt.periodic.attractor import Attractor, AttractorKind
from gaitopt.periodic.gait import SAVED_FORMAT, Gait, describe
from gaitopt.periodic.orbit import system_for
from gaitopt.periodic.pivot_gaits import solve_pivot_gait
from gaitopt.periodic.settings import (
    GaitError,
    OrbitSettings,
)
from gaitopt.periodic.shooting import StepPlan, parameter_vector

KINDS = ("gait", "branch", *CURVE_KINDS)

LOADERS: dict = {}
"""Saved kinds of the layers above (`register_kind`): kind -> loader(data, source)."""


def register_kind(kind: str, loader) -> None:
    """Let `load_result` read the saved `kind` of a layer above this one (the powered
    gaits of gaitopt.powered register theirs when imported; `gaitopt.load_result` imports
    them first).  `loader(data, source)` checks the data's own format and raises
    SavedResultError."""
    LOADERS[kind] = loader


class SavedResultError(GaitError):
    """A file that is not a saved gait or branch this gaitopt reads, or whose gait no
    longer solves (one line naming the file and why)."""


def load_result(path) -> Gait | Branch | SpecialCurve:
    """The `Gait`, `Branch` or `SpecialCurve` (`continue2`) saved in `path` (module docstring), or a
    kind registered from above (`register_kind`: a `PoweredGait`); SavedResultError
    when the file is not a saved result, is of another format version, or its gait no
    longer solves."""
    if not isinstance(path, (str, Path)):
        raise TypeError(f"load_result(path): the path of a saved result, not {type(path).__name__} {path!r}")
    source = str(path)
    try:
        text = Path(path).read_text()
    except FileNotFoundError:
        raise SavedResultError(f"{source}: no such file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise SavedResultError(f"{source}: cannot read it ({getattr(error, 'strerror', None) or error})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise SavedResultError(f"{source}: not a saved gaitopt result (not JSON: {error.msg} at line "
                               f"{error.lineno})") from None
    return result_from_dict(data, source)


SAVED_WORDS = {"Gait": "a saved gait", "Branch": "a saved branch", "SpecialCurve": "a saved curve of special "
               "points (gaitopt continue2)", "PoweredGait": "a saved powered gait"}
"""What a loaded result is, in words, by its class (a kind registered above this layer too)."""


def saved_words(result) -> str:
    """'a saved branch', 'a saved curve of special points (gaitopt continue2)', ... for messages."""
    name = type(result).__name__
    return SAVED_WORDS.get(name, f"a saved {name}")


def result_from_dict(data, source: str = "<data>") -> Gait | Branch | SpecialCurve:
    """`load_result` of data already read (the dict of `Gait.to_dict`, `Branch.to_dict` or
    `SpecialCurve.to_dict`)."""
    kind = data.get("kind") if isinstance(data, dict) else None
    if kind in LOADERS:
        return LOADERS[kind](data, source)
    if kind not in KINDS:
        readable = ", ".join([*KINDS, *LOADERS])
        if isinstance(kind, str):
            raise SavedResultError(f"{source}: not a saved gaitopt result (an output of kind {kind!r}; "
                                   f"load_result reads the kinds {readable})")
        raise SavedResultError(f"{source}: not a saved gaitopt result (it has no \"kind\": one of {readable}; "
                               "`solve --json`, `continue --json`, `continue2 --json`, `optimize --save`, "
                               "Gait.save and Branch.save write one)")
    what = f"{kind} curve" if kind in CURVE_KINDS else kind     # 'a saved fold curve'
    if data.get("format") != SAVED_FORMAT:
        raise SavedResultError(f"{source}: a saved {what} of format {data.get('format')!r}; this gaitopt reads "
                               f"format {SAVED_FORMAT}")
    try:
        if kind == "gait":
            return load_gait(data, source)
        if kind in CURVE_KINDS:
            return load_special_curve(data, source)
        return load_branch(data, source)
    except SavedResultError:
        raise
    except (KeyError, TypeError, IndexError, AttributeError, PlainDataError, ValueError) as error:
        # ValueError: a number that is not one ("could not convert string to float").
        damage = f"missing {error}" if isinstance(error, KeyError) else str(error)
        raise SavedResultError(f"{source}: a damaged saved {what} ({damage})") from None


def saved_problem(data: dict, source: str) -> Problem:
    """The problem rebuilt from a saved result's problem file table."""
    definition = data["problem_definition"]
    if not isinstance(definition, dict) or not isinstance(definition.get("raw"), dict):
        raise SavedResultError(f"{source}: it has no problem (a result of an empty branch?)")
    try:
        return from_dict(definition["raw"], source=definition.get("source") or source)
    except ProblemError as error:   # the bad value is in this file, not in the problem file it came from
        came = f", saved from {definition['source']}" if definition.get("source") else ""
        raise SavedResultError(f"{source}: its saved problem (problem_definition.raw{came}) does not validate: "
                               f"{error.reason}") from None


def saved_plan(plan) -> tuple:
    """The saved phase plan: a list of the steps' plans (a string is no list of them)."""
    if not isinstance(plan, list):
        raise PlainDataError(f"plan: expected a list of the steps' phase plans, got {plan!r}")
    return tuple(from_plain(StepPlan, step, "plan") for step in plan)


OLD_SUMMARY = frozenset({"period", "converged", "stable", "spectral_radius", "step_period", "walked"})
"""The natural gait as a gaitopt before 2026-12-24 saved it (a summary, loaded as none)."""


def load_gait(data: dict, source: str) -> Gait:
    """A saved gait, rebuilt and verified (module docstring)."""
    problem = saved_problem(data, source)
    settings = from_plain(OrbitSettings, data["settings"], "settings") if data.get("settings") else OrbitSettings()
    if not data["converged"]:
        why = f" ({data['reason']})" if data.get("reason") else ""
        raise SavedResultError(f"{source}: the report of a solve that found no gait{why}, not a gait to load")
    natural = data.get("natural_gait")
    if natural is not None and not (isinstance(natural, dict) and ("z" in natural or OLD_SUMMARY <= natural.keys())):
        raise SavedResultError(f"{source}: natural_gait is neither a saved gait nor null: edited by hand?")
    gait = rebuild(gait_from_data(problem, data, settings), source)
    if isinstance(natural, dict) and "z" in natural:   # (a gaitopt before 2026-12-24 saved a summary only)
        gait = replace(gait, natural_gait=rebuild(gait_from_data(problem, natural, settings),
                                                  f"{source} (its natural_gait)"))
        _refuse_edits(saved_mismatch(natural, gait.natural_gait.to_dict(standalone=False)),
                      f"{source} (its natural_gait)")
    _refuse_edits(saved_mismatch(data, gait.to_dict()), source)
    _refuse_edits(walk_verdict_mismatch(gait), source)
    return gait


def walk_verdict_mismatch(gait: Gait) -> str | None:
    """Why a loaded gait's `walked` cannot be what gaitopt judged (None: it can be): a walked
    gait is stable and repeats the periodic attractor; "not judged" (null) goes with no
    attractor or one the walk could not determine."""
    attractor = gait.attractor
    if gait.walked and not gait.stable:
        return f"a damaged saved gait (walked: true, but the gait is unstable, spectral radius " \
               f"{gait.spectral_radius:.6g}: an unstable gait is never walked)"
    if gait.walked and attractor is not None and attractor.period and gait.period % attractor.period:
        return f"a damaged saved gait (walked: true, but its period of {gait.period} steps is no multiple of " \
               f"the attractor's, {attractor.period})"
    if gait.walked is None and attractor is not None and attractor.kind is not AttractorKind.UNDETERMINED:
        return f"a damaged saved gait (walked: null, not judged, but its attractor was judged: " \
               f"{attractor.kind.value})"
    return None


def _refuse_edits(mismatch: str | None, source: str) -> None:
    if mismatch:
        raise SavedResultError(f"{source}: {mismatch}")


def gait_from_data(problem: Problem, data: dict, settings: OrbitSettings | None) -> Gait:
    """The gait as saved, not verified: descriptors, multipliers, state0, plan and z
    (the shooting system is built by `rebuild`)."""
    def number(value):
        return math.nan if value is None else float(value)

    sequences = ("phases", "phase_durations", "state_start", "state_end", "state_after")
    steps = tuple(Step(**{k: tuple(v) if k in sequences else (math.nan if v is None else v)
                          for k, v in row.items()}) for row in data["steps"])
    attractor = data.get("attractor")
    names = [leg.name for leg in problem.legs]
    if data["stance0"] not in names:
        raise ValueError(f"stance0 {data['stance0']!r} is not one of its problem's legs, {' or '.join(names)}")
    state0 = np.array(data["state0"], dtype=float)
    if state0.shape != (4,) or not np.all(np.isfinite(state0)):
        raise ValueError(f"state0: expected four finite numbers, got {data['state0']!r}")
    z = np.array(data["z"], dtype=float) if data.get("z") is not None else None
    if z is not None and not np.all(np.isfinite(z)):
        raise ValueError("z: the shooting unknowns hold a number that is not finite")
    walked = data["walked"]
    if walked is not None and not isinstance(walked, bool):
        raise ValueError(f"walked: expected true, false or null (not judged), got {walked!r}")
    if walked and not (attractor and attractor.get("kind") == AttractorKind.PERIODIC.value):
        raise ValueError("walked: true, but the saved attractor (what the walk from the default start does) "
                         "is no periodic gait for it to be")
    return Gait(problem=problem, converged=bool(data["converged"]), status=data["status"], reason=data["reason"],
                residual=number(data["residual"]), method=data["method"], iterations=int(data["iterations"]),
                period=int(data["period"]), steps=steps,
                floquet_multipliers=np.array([complex(re, im) for re, im in data["floquet_multipliers"]]),
                state0=state0, stance0=names.index(data["stance0"]),
                verification_error=number(data["verification_error"]),
                integration_error=number(data["integration_error"]),
                cost_of_transport=number(data["cost_of_transport"]), solve_time=number(data["solve_time_s"]),
                saved_sensitivity_norm=_sensitivity(data),
                monodromy=np.array(data["monodromy"], dtype=float) if data.get("monodromy") else None,
                attractor=_attractor(attractor) if attractor else None, walked=walked,
                z=z,
                plan=saved_plan(data["plan"]) if data.get("plan") else None,
                settings=settings)


def _sensitivity(data: dict) -> float | None:
    """The saved gait sensitivity norm: null is an unstable gait's (inf) or no gait's (NaN);
    None when the file has none (an older gaitopt's)."""
    if "gait_sensitivity_norm" not in data:
        return None
    value = data["gait_sensitivity_norm"]
    return float(value) if value is not None else (math.inf if data["converged"] else math.nan)


def _attractor(data: dict) -> Attractor:
    return from_plain(Attractor, {k: (math.nan if v is None and k in ("deviation", "rate") else v)
                                  for k, v in data.items()}, "attractor")


def rebuild(gait: Gait, source: str = "the saved gait") -> Gait:
    """`gait` (loaded as data) solved again and verified: its shooting system rebuilt
    for its phase plan, Newton's method from its unknowns z, described anew.  Keeps how
    it was solved (method, iterations, time) and the judgement of the walk; refuses
    (SavedResultError) a gait that no longer solves or comes back elsewhere."""
    settings = gait.settings or OrbitSettings()
    problem = gait.problem
    if problem.model is ContactModel.PIVOTS:   # Newton on the simulated return map, no shooting unknowns
        again = solve_pivot_gait(problem, gait.period, settings, start=(gait.state0, gait.stance0))
    elif gait.plan is None or gait.z is None:
        raise SavedResultError(f"{source}: a damaged saved gait (without its phase plan and shooting unknowns z)")
    else:
        try:
            system = system_for(problem, gait.plan, settings)
        except RuntimeError as error:
            raise SavedResultError(f"{source}: its phase plan does not fit the problem ({error})") from None
        if len(gait.z) != system.n_z:
            raise SavedResultError(f"{source}: {len(gait.z)} shooting unknowns z for a plan of {system.n_z}")
        report = system.newton(gait.z, parameter_vector(problem), settings.tol, settings.max_iter)
        again = describe(problem, system, report, settings, 0.0)
    if not again.converged:
        raise SavedResultError(f"{source}: the saved gait no longer solves: {again.reason}")
    moved = float(np.max(np.abs(again.state0 - gait.state0)))
    if not moved <= settings.verify_tol:
        raise SavedResultError(f"{source}: the gait solved again lies {moved:.2e} from the saved state0 "
                               f"(more than verify_tol {settings.verify_tol:g}): not the saved gait")
    _refuse_edits(descriptor_mismatch(gait, again), source)
    return replace(again, method=gait.method, iterations=gait.iterations, solve_time=gait.solve_time,
                   attractor=gait.attractor, walked=gait.walked)


def load_branch(data: dict, source: str) -> Branch:
    """A saved branch, its points as data (module docstring)."""
    problem = saved_problem(data, source)
    try:
        parameter = continuation_parameter(problem, data["parameter"])
    except ProblemError as error:
        raise SavedResultError(f"{source}: its parameter does not fit its problem: {error}") from None
    settings = from_plain(ContinuationSettings, data["settings"], "settings") if data.get("settings") else None
    orbit = from_plain(OrbitSettings, data["orbit_settings"], "orbit_settings") \
        if data.get("orbit_settings") else None
    problems: dict[float, Problem] = {}

    def problem_at(value: float) -> Problem:
        if value not in problems:
            problems[value] = parameter.problem_at(problem, value)
        return problems[value]

    def build(tree: dict) -> Branch:
        branch = Branch(data["parameter"], int(tree["period"]), name=tree["name"], settings=settings,
                        end=BranchEnd(tree["end"]) if tree["end"] else None, end_reason=tree["end_reason"])
        for p in tree["points"]:
            gait = gait_from_data(problem_at(float(p["parameter"])), p["gait"], orbit)
            branch.points.append(BranchPoint(float(p["parameter"]), gait, float(p["arclength"]),
                                             {k: math.nan if v is None else v for k, v in p["tests"].items()},
                                             list(p["labels"])))
        branch.children = [build(child) for child in tree["children"]]
        children = {child.name: child for child in branch.children}
        for s in tree["special"]:
            branch.special.append(SpecialPoint(
                SpecialKind(s["kind"]), float(s["parameter"]), s["label"], SpecialAction(s["action"]),
                branch.points[s["point"]] if s["point"] is not None else None,
                np.array(s["eigenvector"], dtype=float) if s["eigenvector"] is not None else None,
                children.get(s["child"]) if s["child"] is not None else None, s.get("tag", "")))
        return branch

    root = build(data["tree"])
    root.tag_start = {str(k): int(v) for k, v in (data.get("tag_start") or {}).items()}
    root.start, root.target = data.get("from"), data.get("to")
    root.interrupted = bool(data.get("interrupted"))
    root.tags()
    return root


def load_special_curve(data: dict, source: str) -> SpecialCurve:
    """A saved curve of special points (`continue2`), its points as data like a branch's."""
    base = saved_problem(data, source)
    k1, k2 = data["params"]
    try:
        pair = ParameterPair.of(base, k1, k2)
    except ProblemError as error:
        raise SavedResultError(f"{source}: its parameters do not fit its problem: {error}") from None
    settings = from_plain(ContinuationSettings, data["settings"], "settings") if data.get("settings") else None
    orbit = from_plain(OrbitSettings, data["orbit_settings"], "orbit_settings") \
        if data.get("orbit_settings") else None
    curve = SpecialCurve(k2, int(data["points"][0]["period"]) if data["points"] else 1, settings=settings,
                         end=BranchEnd(data["end"]) if data["end"] else None, end_reason=data["end_reason"],
                         condition=Condition(data["kind"]), first_parameter=k1, pair=pair,
                         start=data.get("from"), target=data.get("to"), interrupted=bool(data.get("interrupted")))
    for p in data["points"]:
        v1, v2 = float(p[k1]), float(p[k2])
        gait = gait_from_data(pair.problem_at(v1, v2), p["gait"], orbit)
        curve.points.append(CurvePoint(v2, gait, float(p["arclength"]),
                                       {k: math.nan if v is None else v for k, v in p["tests"].items()},
                                       list(p["labels"]), first=v1, angle=float(p["angle"])))
    for s in data["special_points"]:
        curve.special.append(SpecialPoint(SpecialKind(s["kind"]), float(s[k2]), s["label"],
                                          SpecialAction(s["action"]),
                                          curve.points[s["point"]] if s["point"] is not None else None,
                                          tag=s.get("tag", "")))
    curve.tags()
    return curve


LABELS = ("name", "source")
"""A problem's fields that label it without being part of the walker or its slope: a
copy of the file elsewhere, or under another name, is the same problem."""


def problem_difference(a, b, rel: float = 1e-12, where: str = "") -> str | None:
    """None when two problems (or any of their fields) are the same walker on the same
    slope, numbers equal to `rel` (a value that went through degrees and back differs
    in its last bit); else the first field that differs and its two values, in words.
    Where the problem file was and its name (`LABELS`) are not compared."""
    def differs():
        def shown(value):   # an option as the problem file spells it, not its Python repr
            return repr(value.value) if isinstance(value, enum.Enum) else repr(value)
        return f"{where or 'the problem'} = {shown(a)} against {shown(b)}"
    if isinstance(a, float) or isinstance(b, float):
        same = isinstance(a, (int, float)) and isinstance(b, (int, float)) and \
            math.isclose(a, b, rel_tol=rel, abs_tol=rel)
        return None if same else differs()
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        if type(a) is not type(b):
            return f"{where or 'the problem'} = {type(a).__name__} against {type(b).__name__}"
        for f in dataclasses.fields(a):
            if f.compare and not (isinstance(a, Problem) and f.name in LABELS):
                found = problem_difference(getattr(a, f.name), getattr(b, f.name), rel,
                                           f"{where}.{f.name}" if where else f.name)
                if found:
                    return found
        return None
    if isinstance(a, (tuple, list)):
        if not isinstance(b, (tuple, list)) or len(a) != len(b):
            return differs()
        for i, (x, y) in enumerate(zip(a, b)):
            found = problem_difference(x, y, rel, f"{where}[{i}]")
            if found:
                return found
        return None
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        same = np.shape(a) == np.shape(b) and bool(np.allclose(a, b, rtol=rel, atol=rel))
        return None if same else f"{where} = {a!r} against {b!r}"
    return None if a == b else differs()
