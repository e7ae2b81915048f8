"""gaitopt: passive bipedal walking with rolling feet and unequal legs.

The path of a user is three steps: load a problem, pick a method, solve.

>>> import gaitopt
>>> problem = gaitopt.load("goswami")                  # a shipped name or a file's path
>>> gait = gaitopt.solve(problem, gaitopt.OrbitSettings(method=gaitopt.SolveMethod.NEWTON))
>>> round(gait.step_period, 4), gait.stable
(0.7343, True)
>>> run = gaitopt.simulate(problem, gait.state0, steps=1)  # the same gait, simulated

Tutorials and theory: docs/README.md.
"""

__version__ = "0.1.0"

from .problem import Problem, ProblemError, load, loads  # noqa: E402
from .simulate import Simulation, SimulationSettings, default_state, simulate  # noqa: E402
from .orbit import Gait, OrbitSettings, SolveMethod, solve, solve_near  # noqa: E402

__all__ = ["Gait", "OrbitSettings", "Problem", "ProblemError", "Simulation", "SimulationSettings", "SolveMethod",
           "default_state", "load", "loads", "simulate", "solve", "solve_near", "__version__"]
