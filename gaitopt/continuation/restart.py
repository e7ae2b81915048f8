"""Continuing from a saved result: `restart` from a labelled point of a saved branch or
curve of special points (`continue --restart BRANCH.json --point PD1`), and
`continue_from` a saved gait (`continue --start GAIT.json`); docs/problem-files.md,
"Saved results", and docs/theory/continuation.md.
"""

from __future__ import annotations

import numpy as np

from gaitopt.continuation.branch import (
    STOPPING,
    Branch,
    ContinuationSettings,
    SpecialAction,
    SpecialKind,
    SpecialPoint,
)
from gaitopt.continuation.curve_result import SpecialCurve
from gaitopt.continuation.gaits import Continuation
from gaitopt.continuation.multiplier_events import the_half_it_doubles
from gaitopt.continuation.parameters import continuation_parameter
from gaitopt.continuation.period_doubling import switch_period_doubling
from gaitopt.continuation.saved import SavedResultError, rebuild
from gaitopt.model.problem import Problem
from gaitopt.periodic.gait import Gait
from gaitopt.periodic.settings import (
    GaitError,
    NoGaitError,
    OrbitSettings,
    check_continuous,
)


def restart(branch: Branch, point: str, target: float, parameter: str | None = None,
            settings: ContinuationSettings | None = None, orbit: OrbitSettings | None = None,
            on_point=None) -> Branch:
    """Continue from the point `point` of a (saved) branch towards `parameter` = target
    (`Branch.point_at` names points: PD1, F1, 1.1:12).  The point's gait is rebuilt and
    verified first.  At a period doubling (or the period limit met there) the new
    branch is the period-doubled one (switched onto on the side of `target`); anywhere
    else the branch through the point.  `parameter` defaults to the branch's; the
    settings to those saved with it.

    The restarted branch is named as in the saved file (`restart_name`), and its tags
    number on after the saved file's (PD4 after PD1-PD3), so the two never share one."""
    owner, start, special = branch.point_at(point)
    limit = special is not None and special.kind in STOPPING
    index = next((i for i, p in enumerate(owner.points) if p is start), 0)
    # Beyond a physical limit the orbit is no walk of the model: a restart goes back only.
    if limit and (parameter or branch.parameter) == branch.parameter and index > 0 and \
            np.sign(target - start.parameter) == np.sign(start.parameter - owner.points[index - 1].parameter):
        raise GaitError(f"--to {target:g}: beyond {point} ({special.kind.value} at {branch.parameter} = "
                        f"{start.parameter:.8g}) the orbit is no walk of the model; restart the other way")
    try:
        gait = rebuild(start.gait, f"point {point}")
    except SavedResultError as error:
        if not limit:
            raise
        raise SavedResultError(f"{error}; {point} lies on its limit ({special.kind.value}), where the simulation "
                               f"need not verify it: restart from the point before it, {owner.name}:"
                               f"{max(index - 1, 0)}") from None
    key = parameter or branch.parameter
    if key != branch.parameter:
        base = gait.problem
    elif isinstance(branch, SpecialCurve) and branch.pair is not None:
        # KEY1 moves along a curve of special points: the branch in KEY2 keeps the point's KEY1 (an
        # outside trial: from EP1 at 4.4264 deg the branch went on at the curve's first, 4.3909 deg)
        base = branch.pair.first.problem_at(branch.pair.base, start.first)
    else:
        base = branch.points[0].gait.problem   # the branch's own base (a ratio's legs as they started)
    param = continuation_parameter(base, key)
    value = param.value(gait.problem)
    if target == value:
        raise GaitError(f"--to {target:g}: the point {point} is at {key} = {value:g} already")
    settings = settings or branch.settings or ContinuationSettings()
    orbit = orbit or gait.settings or OrbitSettings()
    name = restart_name(owner, special)
    halved = ends_where_born(special, gait, orbit)
    if halved is not None:
        # The 2K-step branch ended where it is born, at a period doubling of the K-step gait: the
        # restart follows that gait through it, as the branch's end advises (an outside trial: it
        # tried to double the 2K-step gait and found no period-4K gait).
        gait, name = halved, owner.name.rpartition(".")[0] or owner.name
    elif doubles(special):
        if 2 * gait.period > settings.max_period:
            raise GaitError(f"{point}: the period-doubled branch has period {2 * gait.period}, beyond the "
                            f"maximum period {settings.max_period} (raise it: --max-period)")
        scale = max(abs(target - value), 1e-6)   # the continuation's own scale of the range
        doubled = switch_period_doubling(gait, param, base, float(np.sign(target - value)), scale, orbit)
        if doubled is None:
            raise NoGaitError(f"no period-{2 * gait.period} gait next to {point} ({key} = {value:.8g}) towards "
                              f"{key} = {target:g}: the period-{gait.period} gait does not lose its stability "
                              "that way, or the switch did not converge")
        if np.sign(param.value(doubled.problem) - value) != np.sign(target - value):
            raise NoGaitError(f"no period-{2 * gait.period} gait next to {point} ({key} = {value:.8g}) towards "
                              f"{key} = {target:g}: the one born there lies the other way (give --to "
                              f"{'above' if target < value else 'below'} {value:.8g})")
        gait = doubled
    counts = branch.tag_counts()
    restarted = Continuation(base, param, gait, target, settings, orbit, on_point).run(name)
    restarted.settings, restarted.tag_start = settings, counts
    restarted.tags()
    return restarted


def ends_where_born(special: SpecialPoint | None, gait: Gait, orbit: OrbitSettings) -> Gait | None:
    """The K-step gait that `gait` (2K steps, at the period doubling that ended its branch)
    doubles; None elsewhere (`the_half_it_doubles`)."""
    if not (doubles(special) and special.action is SpecialAction.STOPS):
        return None
    return the_half_it_doubles(gait, orbit)


def doubles(special: SpecialPoint | None) -> bool:
    """A restart from `special` follows the period-doubled branch: a period doubling,
    or the period limit that stopped the switch at one."""
    return special is not None and special.kind in (SpecialKind.PERIOD_DOUBLING, SpecialKind.PERIOD_LIMIT)


def restart_name(owner: Branch, special: SpecialPoint | None) -> str:
    """The name of a branch restarted from a point of `owner`: the saved file's name of
    the branch it follows.  Through the point: `owner`'s own (1, 1.1); at a period
    doubling: the branch switched onto there (1.1 for PD1 on branch 1), or the next
    child's name if none was (1.2 when 1.1 exists; 1.1.1 for PL1 on branch 1.1)."""
    if not doubles(special):
        return owner.name
    same = [s for s in owner.special if s.point is special.point and s.child is not None]
    if same:
        return same[0].child.name
    return f"{owner.name}.{len(owner.children) + 1}"


def continue_from(gait: Gait, parameter: str, target: float, settings: ContinuationSettings | None = None,
                  orbit: OrbitSettings | None = None, on_point=None, base: Problem | None = None) -> Branch:
    """Continue a (saved) gait in `parameter` towards `target`, as `continue_gait` does
    from the gait it solves; `base` is the problem whose `parameter` is moved (the
    gait's own by default)."""
    base = base or gait.problem
    check_continuous(base, "continuation")
    settings = settings or ContinuationSettings()
    branch = Continuation(base, continuation_parameter(base, parameter), gait, target, settings,
                          orbit or gait.settings or OrbitSettings(), on_point).run()
    branch.settings = settings
    return branch
