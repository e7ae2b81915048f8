"""The keel's sole and the roll-over shape placed against it: the sole element under a
point of the shank frame, the undeformed sole, and the shape's zero-slope point, where the
pylon stands (the thesis' guideline 2; docs/theory/keel.md)."""

from __future__ import annotations

import numpy as np

from gaitopt.prosthesis.keel import Keel


def sole_weights(keel: Keel, x: float) -> tuple[int, int, float]:
    """The sole element under shank-frame x: of the sole parts' elements spanning x, the
    lowest there; its nodes a, b and the weight w of b (x = (1 - w) X_a + w X_b).
    Beyond the sole's ends, its end element (clamped to the end)."""
    best = None
    candidates = [(int(a), int(b)) for e, (a, b) in enumerate(keel.elements)
                  if keel.parts[keel.element_part[e]].sole]
    for a, b in candidates:
        xa, xb = keel.nodes[a, 0], keel.nodes[b, 0]
        if min(xa, xb) - 1e-12 <= x <= max(xa, xb) + 1e-12 and xa != xb:
            w = (x - xa) / (xb - xa)
            y = (1 - w) * keel.nodes[a, 1] + w * keel.nodes[b, 1]
            if best is None or y < best[0]:
                best = (y, a, b, float(w))
    if best is None:  # beyond the sole: its nearest end node
        nodes = sorted({n for pair in candidates for n in pair}, key=lambda n: keel.nodes[n, 0])
        end = nodes[0] if x < keel.nodes[nodes[0], 0] else nodes[-1]
        pair = next(p for p in candidates if end in p)
        return pair[0], pair[1], 0.0 if pair[0] == end else 1.0
    return best[1], best[2], best[3]


def sole_polyline(keel: Keel, samples: int = 200) -> np.ndarray:
    """The undeformed sole (the lower envelope of the sole parts), sampled in x."""
    nodes = keel.sole_nodes()
    xs = np.linspace(keel.nodes[nodes, 0].min(), keel.nodes[nodes, 0].max(), samples)
    points = []
    for x in xs:
        a, b, w = sole_weights(keel, x)
        points.append((1 - w) * keel.nodes[a] + w * keel.nodes[b])
    return np.array(points)


ZERO_SLOPE_WINDOW = 0.02
"""m: half-width along x of the points around a roll-over shape's lowest sample that the
quadratic locating its zero-slope point is fitted to (`zero_slope_point`)."""


def zero_slope_point(x, y) -> tuple[float, float]:
    """(x, y) of the lowest point of a sampled roll-over shape: the vertex of a least-squares
    quadratic through the samples within `ZERO_SLOPE_WINDOW` of the lowest one (at least
    three).  A quadratic through the whole shape misplaced it by 4-17 mm for a circle whose
    forefoot runs further than its heel (an outside check)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    lowest = int(np.argmin(y))
    near = np.argsort(np.abs(x - x[lowest]), kind="stable")
    near = near[:max(3, int(np.count_nonzero(np.abs(x - x[lowest]) <= ZERO_SLOPE_WINDOW)))]
    if len(np.unique(x[near])) < 3:   # a point foot's shape: no curve through it
        return float(x[lowest]), float(y[lowest])
    a, b, c = np.polyfit(x[near], y[near], 2)
    vertex = -b / (2 * a) if a > 0 else x[lowest]
    if not x[near].min() <= vertex <= x[near].max():   # no minimum inside the window: the sample
        return float(x[lowest]), float(y[lowest])
    return float(vertex), float(c - b * b / (4 * a))
