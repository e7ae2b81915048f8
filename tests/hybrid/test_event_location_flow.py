"""`StepIntegrator.near`, the flow over a fraction of a scan interval where events are
located: two 8th-order Runge-Kutta steps agree with CVODES (rtol 1e-12) over any
fraction of an interval, and a duration too long for them falls back to CVODES itself."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gaitopt
from gaitopt.hybrid.integrator import StepIntegrator
from gaitopt.hybrid.steps import SimulationSettings
from gaitopt.model.walker import WalkerModel


@pytest.fixture(scope="module", params=["goswami", "rollover_gain08", "amputee_mid"])
def stepping(request):
    problem = gaitopt.load(request.param)
    run = gaitopt.simulate(problem, None, 2)
    integ = StepIntegrator(WalkerModel(problem), problem.first_stance, SimulationSettings())
    return integ, run


@settings(max_examples=25, deadline=None)
@given(fraction=st.floats(0.0, 1.0), where=st.floats(0.0, 1.0))
def test_near_agrees_with_cvodes_within_a_scan_interval(stepping, fraction, where):
    integ, run = stepping
    step = run.steps[0]
    # a state along the first phase of the first step: CVODES from its start
    phase = step.phase_indices[0]
    x = integ.flow(np.array(step.phase_states[0]), phase, where * step.phase_durations[0])
    h = integ.settings.scan_interval * integ.tau
    near, cvodes = integ.near(x, phase, fraction * h), integ.flow(x, phase, fraction * h)
    # CVODES' own error at rtol = atol = 1e-12 over one interval is of order 1e-12
    np.testing.assert_allclose(near, cvodes, rtol=0, atol=5e-11)


def test_a_long_duration_falls_back_to_cvodes(stepping):
    integ, run = stepping
    step = run.steps[0]
    j = int(np.argmax(step.phase_durations))   # the longest phase of the step
    phase = step.phase_indices[j]
    x0, long = np.array(step.phase_states[j]), 0.9 * step.phase_durations[j]
    tools = integ.tools[integ.phases.kinds[phase]]
    _, difference = tools.short(x0, integ.body, integ.phases.segments[phase], long)
    assert np.max(np.abs(difference)) > 1e-12   # two RK8 steps over most of a phase are not enough
    assert np.array_equal(integ.near(x0, phase, long), integ.flow(x0, phase, long))
