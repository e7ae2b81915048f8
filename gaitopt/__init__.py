"""gaitopt: passive bipedal walking with rolling feet and unequal legs.

The path of a user is three steps: load a problem, pick a method, solve.

>>> import gaitopt
>>> problem = gaitopt.load("problems/goswami.toml")
>>> run = gaitopt.simulate(problem, steps=20)
>>> run.steps[-1].step_period
"""

__version__ = "0.1.0"

from .problem import Problem, ProblemError, load, loads  # noqa: E402
from .simulate import Simulation, SimulationSettings, default_state, simulate  # noqa: E402

__all__ = ["Problem", "ProblemError", "Simulation", "SimulationSettings", "default_state",
           "load", "loads", "simulate", "__version__"]
