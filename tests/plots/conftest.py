"""Small synthetic inputs for every figure the library draws (branches, sweep rows,
study rows, measured shapes), so that the figure tests run in seconds; the gaits are
real solves (goswami in about a second, the mid amputee's stride in a few)."""

from types import SimpleNamespace as NS

import numpy as np
import pytest

from gaitopt.continuation.branch import SpecialKind
from gaitopt.model.problem import load
from gaitopt.periodic.orbit import solve

LEGS = ("physiological", "prosthetic")


class FakeBranch(NS):
    """What the branch plots read of a Branch: its parameter, points, special points
    (tagged as `Branch.tags` tags them), children."""

    def all_branches(self):
        yield self
        for child in self.children:
            yield from child.all_branches()

    def tags(self):
        counts = {}
        for branch in self.all_branches():
            for special in branch.special:
                prefix = special.kind.tag_prefix
                counts[prefix] = counts.get(prefix, 0) + 1
                special.tag = f"{prefix}{counts[prefix]}"


def _gait(stable, values):
    steps = [NS(step_period=v, interleg_angle=v / 2, velocity=1.0, energy=10.0, stance_leg=LEGS[k % 2])
             for k, v in enumerate(values)]
    return NS(stable=stable, steps=steps, problem=NS(name="synthetic walker"), period=len(values))


def _branch(name, period, xs, values_of, stable_of, special=()):
    points = [NS(parameter=x, gait=_gait(stable_of(x), values_of(x))) for x in xs]
    specials = []
    for kind, x in special:
        nearest = min(points, key=lambda p: abs(p.parameter - x))
        specials.append(NS(kind=kind, parameter=x, point=nearest, label=kind.value, tag=""))
    return FakeBranch(name=name, parameter="slope_deg", period=period, points=points, special=specials, children=[])


@pytest.fixture(scope="session")
def cascade():
    """A period-doubling cascade in slope_deg: period 1 (PD at 4.4), period 2 (PD at 4.9,
    a fold at 5.0 for the marker), period 4."""
    root = _branch("1", 1, np.linspace(3.0, 5.0, 21), lambda x: [0.7 + 0.01 * x], lambda x: x < 4.4,
                   [(SpecialKind.PERIOD_DOUBLING, 4.4), (SpecialKind.RANGE_END, 5.0)])
    child = _branch("1.1", 2, np.linspace(4.4, 5.0, 13), lambda x: [0.75 + (x - 4.4), 0.75 - (x - 4.4)],
                    lambda x: x < 4.9, [(SpecialKind.PERIOD_DOUBLING, 4.9), (SpecialKind.FOLD, 5.0)])
    grandchild = _branch("1.1.1", 4, np.linspace(4.9, 5.0, 5),
                         lambda x: [1.2 + x - 4.9, 1.2 - (x - 4.9), 0.3 + x - 4.9, 0.3 - (x - 4.9)],
                         lambda x: True)
    child.children.append(grandchild)
    root.children.append(child)
    return root


@pytest.fixture(scope="session")
def sweep_rows():
    """A population sweep: body mass x leg length x three prosthesis masses; the
    inter-leg difference at symmetry with 1e-15 rounding, the spectral radius crossing 1;
    two failed points."""
    rng = np.random.default_rng(3)
    rows = []
    for i, (mass, length, prosthesis) in enumerate(
            (m, l, p) for p in (1.0, 1.4, 2.0) for m in np.linspace(60, 100, 6) for l in np.linspace(0.85, 1.0, 5)):
        rows.append({"key": f"k{i}", "param.person": i, "param.person.mass": float(mass),
                     "param.person.leg_length": float(length), "param.legs.prosthetic.prosthesis_mass": prosthesis,
                     "status": "converged", "optimal.legs.prosthetic.foot.gain": 4.0 / prosthesis + 0.01 * mass,
                     "stable": bool(prosthesis > 1.2), "spectral_radius": 0.4 + (mass - 60) / 40 * (2.4 - prosthesis),
                     "interleg_difference": float(rng.choice([-1, 1]) * 2e-16 * rng.integers(0, 6)),
                     "period_difference": -0.1 + 0.05 * prosthesis + 0.001 * (mass - 80), "step_period": 0.6})
    for row in rows[:2]:
        row.update(status="failed", spectral_radius=None, interleg_difference=None, period_difference=None)
    return rows


@pytest.fixture(scope="session")
def goswami_gait_plots():
    gait = solve(load("goswami"))
    assert gait.converged, gait.reason
    return gait


@pytest.fixture(scope="session")
def stride():
    """The mid amputee's stride: period 2, legs physiological and prosthetic."""
    gait = solve(load("amputee_mid"))
    assert gait.converged and gait.period == 2, gait.reason
    return gait


@pytest.fixture(scope="session")
def measured():
    """A roll-over measurement of two stances with no fits."""
    x = np.linspace(-0.03, 0.2, 30)
    stance = NS(x=x, y=x**2 - 0.1, shape_x=x, shape_y=x**2 - 0.1, stance_time=np.linspace(0, 1, 30),
                force=np.column_stack([np.sin(np.linspace(0, 3, 30)) * 0.1, np.sin(np.linspace(0, 3, 30))]) * 700,
                body_weight=700.0)
    return NS(stances=[stance, stance], fits=[], effective_radius=0.3)
