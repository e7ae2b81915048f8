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

PUBLIC = {
    "gaitopt.model.problem": ("Problem", "load", "loads"),
    "gaitopt.base.files": ("OutputError",),
    "gaitopt.model.keys": ("ProblemError",),
    "gaitopt.hybrid.steps": ("Outcome", "Simulation", "SimulationSettings", "Step"),
    "gaitopt.hybrid.simulation": ("default_state", "simulate"),
    "gaitopt.periodic.settings": ("GaitChoice", "GaitError", "NoGaitError", "OrbitSettings", "SolveMethod"),
    "gaitopt.periodic.gait": ("Gait",),
    "gaitopt.periodic.orbit": ("solve", "solve_near"),
    "gaitopt.periodic.attractor": ("Attractor", "AttractorKind", "AttractorSettings"),
    "gaitopt.periodic.basins": ("Basin", "BasinSettings", "basin"),
    "gaitopt.periodic.sensitivity": ("Sensitivity", "gait_sensitivity"),
    "gaitopt.continuation.branch": ("Branch", "BranchEnd", "ContinuationSettings", "SpecialAction", "SpecialKind"),
    "gaitopt.continuation.gaits": ("continue_gait",),
    "gaitopt.continuation.bordered": ("Condition",),
    "gaitopt.continuation.curve_result": ("SpecialCurve",),
    "gaitopt.continuation.two_parameter": ("continue_special_point", "special_point_at"),
    "gaitopt.continuation.saved": ("SavedResultError", "load_result"),
    "gaitopt.amputee.asymmetry": ("Asymmetry", "SymmetryTarget", "asymmetry"),
    "gaitopt.amputee.symmetrize": ("SymmetryResult", "SymmetrySettings", "symmetrize"),
    "gaitopt.powered.actuators": ("Actuator", "PoweredSettings", "WorkObjective"),
    "gaitopt.powered.optimize": ("optimize",),
    "gaitopt.powered.result": ("PoweredGait",),
    "gaitopt.powered.saved": ("load_powered",),
    "gaitopt.prosthesis.rollover_fit": ("fit_rollover",),
    "gaitopt.prosthesis.foot_fit": ("FootDesign", "design_foot", "fit_stiffness"),
    "gaitopt.batch.sweep_files": ("Sweep", "load_sweep"),
    "gaitopt.batch.sweeps": ("SweepReport", "run_sweep"),
    "gaitopt.plots.walker": ("WalkGeometry", "snapshot"),
    "gaitopt.plots.animation": ("animate",),
}
"""Each public name and the module that defines it (tests/test_architecture.py checks
that each is defined there)."""
_WHERE = {name: module for module, names in PUBLIC.items() for name in names}

SAVED_KINDS_FROM = ("gaitopt.powered.saved",)
"""Modules above the continuation layer that add their saved kinds to `load_result`
(continuation.saved.register_kind); imported with it."""

__all__ = sorted(_WHERE) + ["PUBLIC", "__version__"]


def __getattr__(name: str):
    """Import a public name's module when the name is first used (PEP 562)."""
    if name not in _WHERE:
        raise AttributeError(f"module 'gaitopt' has no attribute '{name}'")
    value = getattr(importlib.import_module(_WHERE[name]), name)
    if name == "load_result":
        for module in SAVED_KINDS_FROM:
            importlib.import_module(module)
    globals()[name] = value
    return value


def __dir__():
    return __all__
