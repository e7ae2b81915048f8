"""Which branch points the walker walks: the walk from each judged point's default
start (docs/theory/attractor.md)."""

from __future__ import annotations

from dataclasses import replace
from typing import Callable

import numpy as np

from gaitopt.continuation.branch import Branch
from gaitopt.periodic.orbit import judge
from gaitopt.periodic.settings import OrbitSettings


def judge_branches(root: Branch, per_stretch: int | None = 3, orbit: OrbitSettings | None = None,
                   progress: Callable[[int, int], None] | None = None) -> int:
    """Judge which branch points the walker walks from its default start (`orbit.judge`).

    An unstable gait is never walked (no simulation needed).  Stable points are
    judged by simulation: every one with `per_stretch` None, else that many per
    stretch of consecutive stable points (its two ends and evenly spaced ones
    between); the others keep `walked` None (not judged).  Returns the number of
    points judged by simulation; `progress(done, total)` after each.
    """
    orbit = orbit or OrbitSettings()
    chosen = []
    for branch in root.all_branches():
        stretch = []
        for i, point in enumerate(branch.points + [None]):
            if point is not None and point.gait.stable:
                stretch.append(point)
                continue
            if point is not None and point.gait.converged:
                point.gait = replace(point.gait, walked=False)
            if stretch:
                chosen += stretch if per_stretch is None else _spread(stretch, per_stretch)
            stretch = []
    for done, point in enumerate(chosen, 1):
        point.gait = judge(point.gait, settings=orbit)
        if progress is not None:
            progress(done, len(chosen))
    return len(chosen)


def _spread(items: list, count: int) -> list:
    """`count` items of a list: its ends and evenly spaced ones between."""
    if count <= 0:
        return []
    if len(items) <= count:
        return list(items)
    if count == 1:
        return [items[len(items) // 2]]
    picks = np.linspace(0, len(items) - 1, count).round().astype(int)
    return [items[i] for i in sorted(set(picks))]
