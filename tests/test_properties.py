"""Properties that no list of cases covers (Hypothesis), drawn from the key tables.

* Any problem the key tables allow either loads, or is refused by a ProblemError
  naming a key; a problem that loads never makes `solve` or `simulate` raise:
  `solve` gives a verified gait (verification error within its tolerance, finite
  multipliers, the attractor judged) or a failure with a reason, and the command
  exits 0 or 1 with JSON on stdout and no traceback.
* Any value outside a key's allowed range (or of the wrong type, or not finite)
  is refused by `gaitopt check` with exit 2 and one line naming the key.

The examples are derandomised (the same ones in every run, so CI is repeatable);
`HYPOTHESIS_PROFILE=explore` draws new ones, more of them.
"""

import json
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

from gaitopt.cli import main
from gaitopt.hybrid.simulation import simulate
from gaitopt.model.keys import FOOT_KEYS, LEG_KEYS, TOP_KEYS, ProblemError
from gaitopt.model.problem import from_dict
from gaitopt.model.shapes import FootKind
from gaitopt.periodic.attractor import AttractorSettings
from gaitopt.periodic.orbit import solve
from gaitopt.periodic.settings import OrbitSettings

PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "ci")
settings.register_profile("ci", derandomize=True, database=None, deadline=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("explore", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(PROFILE)
SCALE = 12 if PROFILE == "explore" else 1     # examples per test: the counts below, times this

JUDGE = OrbitSettings(attractor=AttractorSettings(max_steps=60))
KEYS = {k.name: k for k in TOP_KEYS + LEG_KEYS}


def within(key, low=None, high=None):
    """Floats inside a key's range from the table, narrowed to [low, high]."""
    lo = key.low if key.low is not None else -1e3
    hi = key.high if key.high is not None else 1e3
    lo, hi = max(lo, low if low is not None else lo), min(hi, high if high is not None else hi)
    return st.floats(lo, hi, exclude_min=key.low_open and lo == key.low,
                     exclude_max=key.high_open and hi == key.high, allow_nan=False)


@st.composite
def feet(draw):
    kind = draw(st.sampled_from([k for k in FootKind]))
    table = {"kind": kind.value}
    if kind is FootKind.ARC:
        radius = draw(st.floats(0.02, 2.0))
        table.update(radius=radius, hindfoot_arc=draw(st.floats(0, 0.9 * math.pi / 2 * radius)),
                     forefoot_arc=draw(st.floats(0, 0.9 * math.pi / 2 * radius)))
    elif kind is FootKind.PARABOLA:
        table.update(gain=draw(st.floats(0.05, 5.0)), vertex_offset=draw(st.floats(-0.05, 0.05)),
                     hindfoot_arc=draw(st.floats(0, 0.15)), forefoot_arc=draw(st.floats(0, 0.3)))
    elif kind is FootKind.ROLLOVER:
        table.update(hindfoot_gain=draw(st.floats(0.05, 3.0)), forefoot_gain=draw(st.floats(0.05, 3.0)),
                     hindfoot_length=draw(st.floats(0, 0.2)), forefoot_length=draw(st.floats(0, 0.25)))
        if draw(st.booleans()):
            length = draw(st.floats(0.001, 0.1))
            table.update(midfoot_length=length, midfoot_gain=draw(st.floats(0.05, 3.0)),
                         midfoot_centre=draw(st.floats(-length / 2, length / 2)),
                         midfoot_vertex_offset=draw(st.floats(-0.05, 0.05)))
    return table


@st.composite
def legs(draw):
    length = draw(within(KEYS["length"], 0.3, 1.5))
    return {"mass": draw(within(KEYS["mass"], 0.05, 30.0)), "length": length,
            "com_from_ankle": draw(st.floats(0.0, 0.95)) * length, "foot": draw(feet())}


@st.composite
def problems(draw):
    raw = {"slope_deg": draw(st.one_of(within(KEYS["slope_deg"], 0.0, 8.0), within(KEYS["slope_deg"]))),
           "gravity": draw(within(KEYS["gravity"], 1.0, 25.0)),
           "hip_mass": draw(within(KEYS["hip_mass"], 0.05, 200.0))}
    if draw(st.booleans()):
        raw["leg"] = draw(legs())
    else:
        raw["legs"] = {"physiological": draw(legs()), "prosthetic": draw(legs())}
    return raw


def toml_text(raw: dict, prefix: str = "") -> str:
    """A problem dict as TOML (scalars, then each table under its dotted name)."""
    def value(v):
        return f'"{v}"' if isinstance(v, str) else repr(v)

    lines = [f"{k} = {value(v)}" for k, v in raw.items() if not isinstance(v, dict)]
    text = (f"[{prefix}]\n" if prefix and lines else "") + "".join(line + "\n" for line in lines)
    for k, v in raw.items():
        if isinstance(v, dict):
            text += "\n" + toml_text(v, f"{prefix}.{k}" if prefix else k)
    return text


def load_or_refuse(raw):
    """The problem, or None after checking that the refusal names a key."""
    try:
        return from_dict(raw, source="<drawn>")
    except ProblemError as error:
        assert error.key, f"a refusal must name its key: {error}"
        return None


# Found by this test (HYPOTHESIS_PROFILE=explore): a shooting root with the swing leg past
# 90 deg; rates that carry the stance leg through the slope between two samples of the
# simulator's event scan; a heel strike on a 43 deg slope onto a leg lying on the slope.
# Each must fail with a reason, not raise.
ARC_LEG = {"mass": 10.278890193389396, "length": 1.1985509394659655, "com_from_ankle": 0.37079771669629463}


@pytest.mark.long
@settings(max_examples=15 * SCALE)
@given(problems())
@example({"slope_deg": 5.296824595625259, "gravity": 17.29646275455536, "hip_mass": 33.66729386232526,
          "leg": {**ARC_LEG, "foot": {"kind": "arc", "radius": 1.8732485187966423,
                                      "hindfoot_arc": 0.7356828458488301, "forefoot_arc": 1.4890386682361216}}})
@example({"slope_deg": 0.0, "gravity": 1.0, "hip_mass": 33.66729386232526,
          "leg": {**ARC_LEG, "foot": {"kind": "arc", "radius": 1.8732485187966423, "hindfoot_arc": 1.0,
                                      "forefoot_arc": 1.0}}})
@example({"slope_deg": 43.41330546560539, "gravity": 2.575213403906137, "hip_mass": 90.87796187477863,
          "leg": {"mass": 17.12320268307321, "length": 0.9911778186579734, "com_from_ankle": 0.9344441838910957,
                  "foot": {"kind": "rollover", "hindfoot_gain": 1.5, "forefoot_gain": 1.933674647746552,
                           "hindfoot_length": 0.17868315627260967, "forefoot_length": 0.0,
                           "midfoot_length": 0.04208465926228839, "midfoot_gain": 3.0, "midfoot_centre": 0.0,
                           "midfoot_vertex_offset": 0.0}}})
def test_a_drawn_problem_solves_or_fails_with_a_reason(raw):
    problem = load_or_refuse(raw)
    event("refused" if problem is None else "loaded")
    if problem is None:
        return
    run = simulate(problem, steps=3)
    assert len(run.steps) == 3 or run.outcome.ended_early
    gait = solve(problem, JUDGE)
    assert gait.attractor is not None
    event(f"attractor {gait.attractor.kind.value}; gait {'converged' if gait.converged else 'failed'}")
    if gait.converged:
        assert gait.verification_error <= 1e-8 and len(gait.steps) == gait.period
        assert np.all(np.isfinite(gait.floquet_multipliers)) and np.all(np.isfinite(gait.state0))
        assert gait.walked in (True, False)
    else:
        assert gait.reason and gait.walked is False


@settings(max_examples=5 * SCALE)
@given(problems())
def test_the_solve_command_exits_0_or_1_with_json_and_no_traceback(tmp_path_factory, raw):
    problem = load_or_refuse(raw)
    if problem is None:
        return
    path = tmp_path_factory.mktemp("drawn") / "drawn.toml"
    path.write_text(toml_text(raw))
    with pytest.MonkeyPatch.context() as patch, CaptureBoth() as streams:
        patch.setattr("sys.argv", ["gaitopt"])
        code = main(["solve", str(path), "--max-steps", "60", "--json"])
    out, err = streams.values()
    assert code in (0, 1) and "Traceback" not in err
    assert json.loads(out)["converged"] is (code == 0)


# ---------------------------------------------------------------------------
# Values outside the tables are refused naming the key
# ---------------------------------------------------------------------------

def bad_values(key):
    """Values a key must refuse: outside its range, not finite, of another type."""
    options = [st.just("nan"), st.just("inf"), st.just('"abc"'), st.just("true"), st.just("[1, 2]")]
    if key.low is not None:
        options.append(st.floats(-1e6, key.low, exclude_max=not key.low_open).map(repr))
    if key.high is not None:
        options.append(st.floats(key.high, 1e6, exclude_min=not key.high_open).map(repr))
    return st.one_of(options)


NUMERIC = [(f"leg.{k.name}", k) for k in LEG_KEYS] + [(k.name, k) for k in TOP_KEYS if k.type is float]
FOOT = {"rollover_gain08": ("leg.foot", FOOT_KEYS[FootKind.ROLLOVER]),
        "amputee_mid": ("legs.prosthetic.foot", FOOT_KEYS[FootKind.PARABOLA])}


@st.composite
def invalid_settings(draw):
    problem = draw(st.sampled_from(["goswami", "rollover_gain08", "amputee_mid"]))
    choices = [(path, key) for path, key in NUMERIC if problem != "amputee_mid" or not path.startswith("leg.")]
    if problem in FOOT:
        prefix, keys = FOOT[problem]
        choices += [(f"{prefix}.{k.name}", k) for k in keys if k.low is not None or k.high is not None]
    path, key = draw(st.sampled_from(choices))
    if problem == "amputee_mid" and path in ("hip_mass",):   # derived from [person]
        path = "slope_deg"
        key = KEYS["slope_deg"]
    return problem, path, draw(bad_values(key))


@settings(max_examples=40 * SCALE)
@given(invalid_settings())
def test_an_invalid_value_is_refused_with_exit_2_naming_the_key(case):
    problem, path, value = case
    with CaptureBoth() as streams:
        code = main(["check", problem, "--set", f"{path}={value}"])
    _, err = streams.values()
    assert code == 2, (problem, path, value, err)
    assert err.count("\n") == 1 and err.startswith("gaitopt: error:") and path.split(".")[-1] in err


class CaptureBoth:
    """Capture stdout and stderr inside a Hypothesis example (pytest's capsys is per test)."""

    def __enter__(self):
        import contextlib
        import io

        self._out, self._err = io.StringIO(), io.StringIO()
        self._stack = contextlib.ExitStack()
        self._stack.enter_context(contextlib.redirect_stdout(self._out))
        self._stack.enter_context(contextlib.redirect_stderr(self._err))
        return self

    def __exit__(self, *exc):
        self._stack.close()
        return False

    def values(self):
        return self._out.getvalue(), self._err.getvalue()


# ---------------------------------------------------------------------------
# Continuation and symmetrize on drawn problems: a result or a stated failure
# ---------------------------------------------------------------------------

MAIN_FOOT_KEY = {"rollover": "forefoot_gain", "parabola": "gain", "arc": "radius"}


@settings(max_examples=4 * SCALE)
@given(problems())
def test_continuation_of_a_drawn_problem_gives_a_branch_or_says_why_not(raw):
    from gaitopt.continuation.branch import ContinuationSettings
    from gaitopt.continuation.gaits import continue_gait
    from gaitopt.periodic.settings import NoGaitError

    problem = load_or_refuse(raw)
    if problem is None:
        return
    start = problem.slope_deg
    stop = min(start + 0.2, 44.9)
    if stop <= start:
        return
    try:
        root = continue_gait(problem, "slope_deg", start, stop, ContinuationSettings(max_points=6, switch_branches=False), JUDGE)
    except NoGaitError as error:
        assert "no gait at slope_deg" in str(error)
        return
    assert root.points and all(p.gait.converged for p in root.points)
    assert root.end is not None and root.end_reason


@settings(max_examples=4 * SCALE)
@given(problems().filter(lambda raw: "legs" in raw and raw["legs"]["prosthetic"]["foot"]["kind"] != "point"))
def test_symmetrize_on_a_drawn_amputee_gives_an_answer_or_says_why_not(raw):
    from gaitopt.amputee.asymmetry import SymmetryTarget
    from gaitopt.amputee.symmetrize import SymmetrySettings, symmetrize
    from gaitopt.periodic.settings import NoGaitError

    problem = load_or_refuse(raw)
    if problem is None or problem.identical_legs:
        return
    key = MAIN_FOOT_KEY[raw["legs"]["prosthetic"]["foot"]["kind"]]
    nominal = raw["legs"]["prosthetic"]["foot"][key]
    name = f"legs.prosthetic.foot.{key}"
    lower = 0.5 * nominal
    if key == "radius":   # bounds must keep the arcs within a quarter circle (else refused, tested elsewhere)
        foot = next(leg.foot for leg in problem.legs if leg.name == "prosthetic")
        lower = max(lower, 1.01 * 2 * max(foot.hindfoot_arc, foot.forefoot_arc) / math.pi)
    try:
        result = symmetrize(problem, SymmetryTarget.PERIOD, (name,),
                            SymmetrySettings(max_iter=60, attractor=AttractorSettings(max_steps=40)),
                            bounds={name: (lower, 1.5 * nominal)})
    except NoGaitError as error:
        assert "no stride gait to start" in str(error)
        return
    if result.converged:
        assert abs(result.asymmetry.period_difference) <= 1e-10 and result.gait.converged
        assert result.walked in (True, False)
    else:
        assert result.reason


@settings(max_examples=15 * SCALE)
@given(problems(), st.integers(0, 2**32 - 1))
def test_the_chained_shooting_derivatives_are_casadis_ad_for_any_walker(raw, seed):
    """For any walker, feet and plan a walk gives, the Jacobian and continuation terms
    assembled by the chain rule over the interval maps (`ChainedDerivatives`) are CasADi's
    AD of the whole shooting graph, to rounding, at the guess and off it."""
    import casadi as ca

    from gaitopt.base.evaluation import NumericFunction
    from gaitopt.hybrid.simulation import candidate_poses
    from gaitopt.periodic.guesses import guess_from_steps
    from gaitopt.periodic.orbit import system_for
    from gaitopt.periodic.shooting import parameter_vector

    problem = load_or_refuse(raw)
    if problem is None or not problem.model.continuous:
        return
    # The first candidate pose of the default start that completes a step (most walkers
    # drawn here fall from the default start itself).
    run = next((r for r in (simulate(problem, post, 1) for _, post in candidate_poses(problem)
                            if np.all(np.isfinite(post))) if r.steps), None)
    event("a candidate walked a step" if run is not None else "no step")
    if run is None:
        return
    # The system of that one step (for different legs too: square, and as exact to differentiate).
    guess = guess_from_steps(problem, list(run.steps), OrbitSettings())
    system = system_for(problem, guess.plan, OrbitSettings())
    z_sym, p_sym = system.z_symbol, system.p_symbol
    dp_sym = ca.MX.sym("dp", p_sym.size1())
    g = system.equations
    reference = NumericFunction(ca.Function("ad", [z_sym, p_sym, dp_sym],
                                            [g, ca.jacobian(g, z_sym), ca.jtimes(g, p_sym, dp_sym)]).expand())
    rng = np.random.default_rng(seed)
    p0 = np.asarray(parameter_vector(problem))
    z = guess.z + 1e-3 * rng.normal(size=guess.z.size)
    dp = rng.normal(size=p0.size)
    expected = reference(z, p0, dp)
    event("finite" if all(np.all(np.isfinite(e)) for e in expected) else "not finite")
    if not all(np.all(np.isfinite(e)) for e in expected):
        return
    got = system.continuation_values(z, p0, dp)
    newton = system.evaluate(z, p0)
    for a, b in list(zip(got, expected)) + list(zip(newton, expected[:2])):
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, float(np.max(np.abs(b))))
