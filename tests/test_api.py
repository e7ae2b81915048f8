"""The Python API used wrongly: one error that says what is wrong, never an
AttributeError from deep inside (a new user's trial: `gaitopt.solve("goswami")` said
"'str' object has no attribute 'identical_legs'", `solve(p, tol="1e-9")` "'>' not
supported between 'str' and 'int'", `solve(p, period=True)` spoke of `simulate`'s
steps, and `load(path, [("slope_deg", 3)])` "'list' object has no attribute 'items'")."""

import functools
import json
from pathlib import Path

import numpy as np
import pytest

import gaitopt
from gaitopt.periodic.settings import GaitError
from gaitopt.plots.asymmetry import asymmetry_figure
from gaitopt.plots.branches import branch_figure
from gaitopt.plots.gaits import phase_plane

GOSWAMI = gaitopt.load("goswami")


@functools.cache
def goswami_gait():
    """The Goswami gait, solved once for the cases that need a gait (not at collection)."""
    return gaitopt.solve(GOSWAMI)


@pytest.mark.parametrize("call, error, fragment", [
    (lambda: gaitopt.solve("goswami"), TypeError, "solve(problem): the problem must be a gaitopt Problem, not str "
                                                  "'goswami': load it first, gaitopt.load('goswami')"),
    (lambda: gaitopt.solve(Path("walker.toml")), TypeError, "gaitopt.load('walker.toml')"),
    (lambda: gaitopt.solve(None), TypeError, "not NoneType None"),
    (lambda: gaitopt.simulate("goswami"), TypeError, "simulate(problem): the problem must be"),
    (lambda: gaitopt.continue_gait("goswami", "slope_deg", 3.0, 4.0), TypeError, "continue_gait(problem)"),
    (lambda: gaitopt.symmetrize("amputee_mid", "period"), TypeError, "symmetrize(problem)"),
    (lambda: gaitopt.optimize("goswami"), TypeError, "optimize(problem)"),
    (lambda: gaitopt.solve(GOSWAMI, tol="1e-9"), GaitError, "OrbitSettings.tol = '1e-9': must be a finite number > 0"),
    (lambda: gaitopt.solve(GOSWAMI, tol=float("nan")), GaitError, "OrbitSettings.tol = nan"),
    (lambda: gaitopt.solve(GOSWAMI, period=True), GaitError, "period = True: must be an integer from 1 to 64"),
    # The command's cap (--period) is the library's (a solve of 65 steps built its system first).
    (lambda: gaitopt.solve(GOSWAMI, period=65), GaitError, "period = 65: must be an integer from 1 to 64"),
    (lambda: gaitopt.continue_gait(GOSWAMI, "slope_deg", 3.0, 4.0, max_period=128), GaitError,
     "max_period from 1 to 64, got 500 and 128"),
    (lambda: gaitopt.solve(GOSWAMI, max_iter=2.5), GaitError, "OrbitSettings.max_iter = 2.5: must be an integer"),
    (lambda: gaitopt.solve(GOSWAMI, simulation=None), GaitError, "OrbitSettings.simulation = None: must be a "
                                                                 "SimulationSettings"),
    (lambda: gaitopt.load("goswami", [("slope_deg", 3)]), TypeError, "overrides must be a dict of dotted keys"),
    (lambda: gaitopt.load(None), TypeError, "load(path): a problem file's path or a shipped problem's name"),
    (lambda: gaitopt.load_result(5), TypeError, "load_result(path): the path of a saved result, not int 5"),
    (lambda: gaitopt.default_state(None), TypeError, "default_state(problem): the problem must be"),
    (lambda: gaitopt.asymmetry(GOSWAMI), TypeError, "asymmetry(gait): the gait must be a gaitopt Gait, not "
                                                    "Problem: solve it first"),
    (lambda: gaitopt.gait_sensitivity(None), TypeError, "gait_sensitivity(gait): the gait must be"),
    (lambda: gaitopt.solve_near(None, GOSWAMI), TypeError, "solve_near(gait, problem): the gait must be"),
    (lambda: gaitopt.continue_gait(GOSWAMI, None, 3.0, 4.0), TypeError, "the continued parameter is a key, e.g. "
                                                                         "'slope_deg'"),
    (lambda: gaitopt.continue_gait(GOSWAMI, "slope_deg", "3", 4.0), TypeError, "continue_gait: start = '3': must "
                                                                               "be a number"),
    (lambda: gaitopt.symmetrize(gaitopt.load("amputee_mid"), None), GaitError, "(both at once: both_symmetries)"),
    (lambda: gaitopt.symmetrize(GOSWAMI, "period"), gaitopt.ProblemError,
     "the two legs are identical; symmetrize needs an amputee problem"),
    (lambda: gaitopt.symmetrize(gaitopt.load("amputee_mid"), "period", vary="legs.left.foot.gain"),
     gaitopt.ProblemError, "varied key 'legs.left.foot.gain': no leg 'left'; legs are physiological, prosthetic"),
    # an outside trial: 'leg.' varied the first (physiological) leg, silently, and found no gait
    (lambda: gaitopt.symmetrize(gaitopt.load("amputee_mid"), "period", vary="leg.foot.gain"),
     gaitopt.ProblemError, "varied key 'leg.foot.gain': this problem's legs differ: name the leg, "
                           "'legs.physiological.foot.gain' or 'legs.prosthetic.foot.gain'"),
    (lambda: gaitopt.simulate(GOSWAMI, "abcd"), ValueError, "a state is 4 numbers (theta_stance"),
    (lambda: gaitopt.asymmetry(gaitopt.solve(GOSWAMI)), GaitError, "asymmetry compares the two legs' steps: this "
                                                                   "walker's legs are identical and its gait has 1 step"),
    (lambda: gaitopt.solve(GOSWAMI).save(Path(__file__).parent), gaitopt.OutputError, "is a folder, not a file"),
    # a second trial of the Python API: raw TypeErrors, AttributeErrors and matplotlib's own words
    (lambda: gaitopt.animate(goswami_gait(), "walk.gif", fps="10"), ValueError, "fps = '10': must be a finite number > 0"),
    (lambda: gaitopt.animate(goswami_gait(), "walk.gif", dpi=0), ValueError, "dpi = 0: must be a finite number > 0"),
    (lambda: gaitopt.animate(goswami_gait(), "walk.gif", steps=1.5), ValueError, "steps = 1.5: must be a whole number"),
    (lambda: phase_plane(GOSWAMI), TypeError, "phase_plane(gait): the gait must be a gaitopt Gait, not Problem"),
    (lambda: branch_figure(goswami_gait()), TypeError, "branch_figure: the branch must be a gaitopt Branch"),
    (lambda: asymmetry_figure([("own foot", goswami_gait())]), TypeError, "each case is a (name, Asymmetry) pair"),
    (lambda: gaitopt.optimize(gaitopt.load("goswami", {"slope_deg": 0}), sped=0.6), TypeError,
     "optimize() got unexpected keyword argument(s) 'sped'; the options of PoweredSettings are actuators"),
    (lambda: gaitopt.load("amputee_mid").with_foot("point", leg="prosthetic"), TypeError,
     "with_foot: the foot is a table of keys"),
    (lambda: gaitopt.load("amputee_mid").with_foot({"kind": "point"}), gaitopt.ProblemError,
     "with_foot: name the leg, leg='physiological' or 'prosthetic'"),
    (lambda: gaitopt.load("amputee_mid", {"first_stance": 1}), gaitopt.ProblemError,
     "key 'first_stance' = 1: must be a string; the quoted name of one of the file's legs"),
    (lambda: gaitopt.continue_gait(gaitopt.load("able_72kg"), "person.heigth", 1.75, 1.85), gaitopt.ProblemError,
     "'person.heigth': not a person key (did you mean 'person.height'?)"),
    (lambda: gaitopt.continue_gait(GOSWAMI, "person.heigth", 1.75, 1.85), gaitopt.ProblemError,
     "this problem has no [person]"),
    (lambda: gaitopt.continue_gait(gaitopt.load("amputee_mid"), "legs.prosthetic.prosthesis_mas", 1.2, 2.0),
     gaitopt.ProblemError, "(did you mean 'legs.prosthetic.prosthesis_mass'?) (numeric keys: foot.gain"),
    (lambda: gaitopt.solve_near(goswami_gait(), gaitopt.load("rollover_gain08")), GaitError,
     "has another structure (feet or contact model) than the gait's problem"),
])
def test_a_wrong_argument_is_named(call, error, fragment):
    with pytest.raises(error) as raised:
        call()
    assert fragment in str(raised.value)


def test_numpy_numbers_are_numbers_and_the_problem_stays_plain_data():
    """np.int64 was refused as "must be a number" where np.float64 was taken; both are
    numbers, and the problem's tables keep Python numbers (they are saved as JSON)."""
    problem = gaitopt.load("goswami", {"slope_deg": np.int64(3), "hip_mass": np.float32(10.0)})
    assert problem.slope_deg == pytest.approx(3.0) and problem.hip_mass == 10.0
    assert type(problem.raw["slope_deg"]) is int and type(problem.raw["hip_mass"]) is float
    json.dumps(problem.raw)
    with pytest.raises(gaitopt.ProblemError, match="slope_deg"):
        gaitopt.load("goswami", {"slope_deg": np.bool_(True)})
    zero_d = gaitopt.load("goswami", {"slope_deg": np.array(3.5), "hip_mass": np.array(12)})
    assert type(zero_d.raw["slope_deg"]) is float and type(zero_d.raw["hip_mass"]) is int
    assert zero_d.slope_deg == 3.5
    for refused in (np.array([3.5]), np.array(True), np.array("3.5")):
        with pytest.raises(gaitopt.ProblemError, match="slope_deg"):
            gaitopt.load("goswami", {"slope_deg": refused})
