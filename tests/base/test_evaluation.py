"""`NumericFunction` and `ExpandingFunction` give the numbers of an ordinary CasADi call,
bit for bit, for every kind of function the library evaluates this way."""

import pickle
import threading

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitopt.base.evaluation import ExpandingFunction, NumericFunction


def ordinary(function, *args):
    """An ordinary CasADi call, its results as dense arrays (columns as 1-D)."""
    out = function(*args)
    out = out if isinstance(out, (list, tuple)) else [out]
    return [np.array(o, dtype=float).ravel() if o.shape[1] == 1 else np.array(o, dtype=float) for o in out]


def sample_function():
    x = ca.SX.sym("x", 3)
    a = ca.SX.sym("a", 2, 2)
    y = ca.vertcat(ca.sin(x[0]) * x[1], x[2] ** 2)
    jac = ca.jacobian(ca.vertcat(x[0] * x[1], ca.exp(x[2]), x[0]), x)   # sparse, 3 x 3
    return ca.Function("f", [x, a], [y, (a @ ca.vertcat(y[0], x[1])) @ ca.DM([[1, 2, 3]]), jac])


finite = st.floats(-3, 3, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(st.lists(finite, min_size=3, max_size=3), st.lists(finite, min_size=4, max_size=4))
def test_numeric_function_equals_an_ordinary_call(x, a):
    f = sample_function()
    a = np.array(a).reshape(2, 2)
    ours, theirs = NumericFunction(f)(x, a), ordinary(f, x, a)
    assert [o.shape for o in ours] == [t.shape for t in theirs]
    for o, t in zip(ours, theirs):
        assert np.array_equal(o, t)


def test_a_function_mapped_with_a_shared_input():
    """As the event tables are mapped: over the states, the other inputs taken once."""
    x = ca.SX.sym("x", 2)
    c = ca.SX.sym("c", 2)
    mapped = ca.Function("g", [x, c], [x * c + c[0]]).map("g_map", "serial", 5, [1], [])
    xs = np.arange(10.0).reshape(2, 5)
    ours = NumericFunction(mapped)(xs, [2.0, -1.0])[0]
    assert ours.shape == (2, 5)
    assert np.array_equal(ours, np.array(mapped(xs, [2.0, -1.0])))
    with pytest.raises(ValueError):   # a wrong size is an error, never silently repeated
        NumericFunction(mapped)(xs[:, :4], [2.0, -1.0])


def test_named_inputs_of_an_integrator():
    x, p = ca.SX.sym("x"), ca.SX.sym("p")
    integrator = ca.integrator("decay", "cvodes", {"x": x, "p": p, "ode": -p * x}, 0.0, 1.0,
                               {"abstol": 1e-12, "reltol": 1e-12})
    ours = NumericFunction(integrator, ("x0", "p"))(2.0, 0.5)[0]
    assert np.array_equal(ours, np.array(integrator(x0=2.0, p=0.5)["xf"]).ravel())
    assert ours[0] == pytest.approx(2.0 * np.exp(-0.5), rel=1e-10)   # the analytic solution


def test_integrator_failure_is_a_runtime_error():
    x = ca.SX.sym("x")
    integrator = ca.integrator("blowup", "cvodes", {"x": x, "ode": x ** 2}, 0.0, 10.0, {"max_num_steps": 50})
    with pytest.raises(RuntimeError):
        NumericFunction(integrator, ("x0",))(1.0)


def test_pickles_and_threads():
    f = sample_function()
    numeric = pickle.loads(pickle.dumps(NumericFunction(f)))
    results, errors = {}, []

    def work(k):
        try:
            results[k] = [numeric([k, 1.0, 2.0], np.eye(2))[0].copy() for _ in range(200)][-1]
        except Exception as error:   # pragma: no cover - reported below
            errors.append(error)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors
    for k, value in results.items():
        assert np.array_equal(value, ordinary(f, [k, 1.0, 2.0], np.eye(2))[0])


def test_sparse_inputs_are_refused():
    x = ca.SX.sym("x", ca.Sparsity.diag(2))
    with pytest.raises(ValueError, match="sparse"):
        NumericFunction(ca.Function("h", [x], [ca.sum1(ca.sum2(x))]))


def test_expanding_function_expands_on_its_first_call():
    y = ca.SX.sym("y", 2)
    phi = ca.Function("phi", [y], [ca.vertcat(ca.sin(y[0]) * y[1], ca.cos(y[1]))])
    x = ca.MX.sym("x", 2)
    mx = ca.Function("f", [x], [phi(phi(x)), ca.jacobian(phi(phi(x)), x)])
    expanding = ExpandingFunction(mx)
    assert not expanding.expanded
    first = expanding([0.3, -1.2])
    assert expanding.expanded
    for a, b in zip(first, NumericFunction(mx.expand())([0.3, -1.2])):
        assert np.array_equal(a, b)


def test_shooting_jacobian_before_and_after_expansion(goswami_gait):
    from gaitopt.periodic.shooting import parameter_vector

    system, z = goswami_gait.system, goswami_gait.z
    p = parameter_vector(goswami_gait.problem)
    mx = NumericFunction(system.residual_jacobian)(z, p)
    sx = NumericFunction(system.residual_jacobian.expand())(z, p)
    for a, b in zip(mx, sx):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)
