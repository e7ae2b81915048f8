"""gaitopt: bipedal walking with rolling feet and unequal legs.

The path of a user is three steps: load a problem, solve, read the answer's fields.

>>> import gaitopt
>>> problem = gaitopt.load("goswami")                  # a shipped name or a file's path
>>> gait = gaitopt.solve(problem, method=gaitopt.SolveMethod.NEWTON)
>>> round(gait.step_period, 4), gait.stable
(0.7343, True)
>>> run = gaitopt.simulate(problem, gait.state0, steps=1)  # the same gait, simulated

The names below are the public API; each is loaded on first use (so that `import
gaitopt` is quick and the command can answer Ctrl-C at once).  The layers they come
from: docs/architecture.md.  Tutorials and theory: docs/README.md.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_PUBLIC = {
    "gaitopt.model.problem": ("Problem", "ProblemError", "load", "loads"),
    "gaitopt.hybrid.simulation": ("Simulation", "SimulationSettings", "Outcome", "default_state", "simulate"),
    "gaitopt.periodic.attractor": ("Attractor", "AttractorKind", "AttractorSettings"),
    "gaitopt.periodic.orbit": ("Gait", "GaitChoice", "NoGaitError", "OrbitSettings", "SolveMethod", "solve",
                               "solve_near"),
    "gaitopt.periodic.basins": ("Basin", "BasinSettings", "basin"),
    "gaitopt.continuation.gaits": ("Branch", "ContinuationSettings", "continue_gait"),
    "gaitopt.amputee.symmetry": ("SymmetryResult", "SymmetrySettings", "SymmetryTarget", "symmetrize"),
    "gaitopt.prosthesis.rollover_fit": ("fit_rollover",),
    "gaitopt.prosthesis.foot_fit": ("FootDesign", "design_foot", "fit_stiffness"),
    "gaitopt.batch.sweeps": ("Sweep", "SweepReport", "load_sweep", "run_sweep"),
}
_WHERE = {name: module for module, names in _PUBLIC.items() for name in names}

__all__ = sorted(_WHERE) + ["__version__"]


def __getattr__(name: str):
    """Import a public name's module when the name is first used (PEP 562)."""
    if name not in _WHERE:
        raise AttributeError(f"module 'gaitopt' has no attribute '{name}'")
    value = getattr(importlib.import_module(_WHERE[name]), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
