"""CasADi functions evaluated on NumPy arrays without the conversions of an ordinary
call (docs/performance.md).

Calling a CasADi `Function` with NumPy arguments converts every argument to a `DM`
and every result back, some 30 microseconds a call whatever the function computes;
the walker's event functions themselves take under 2.  `NumericFunction` evaluates
through `Function.buffer()` instead: the arguments are copied into preallocated
arrays that CasADi reads in place and the results are read from arrays it writes,
so the numbers are bit for bit those of an ordinary call.  The buffers belong to
one thread each (Dask workers may run threads), and a `NumericFunction` pickles as
its function.  `ExpandingFunction` expands an MX function to SX when it is first
called.
"""

from __future__ import annotations

import functools
import threading

import casadi as ca
import numpy as np


class NumericFunction:
    """`f(*args) -> tuple of arrays`, the results of the CasADi function `function`.

    `inputs` names the arguments taken, in order (default: all of the function's
    inputs); the others stay zero (an integrator's z0, u and adjoint seeds).  A result
    that is a column comes back as a 1-D array, any other as a 2-D array (a sparse
    result, such as a Jacobian, filled into a dense one).
    """

    def __init__(self, function: ca.Function, inputs: tuple[str, ...] | None = None):
        self.function = function
        self.inputs = inputs
        self._order = (list(range(function.n_in())) if inputs is None
                       else [function.index_in(name) for name in inputs])
        for i in range(function.n_in()):
            if function.nnz_in(i) != function.numel_in(i):
                raise ValueError(f"{function.name()}: input {function.name_in(i)} is sparse; "
                                 "NumericFunction takes dense inputs only")
        self._shapes = [(function.size1_out(i), function.size2_out(i)) for i in range(function.n_out())]
        self._dense = [function.nnz_out(i) == function.numel_out(i) for i in range(function.n_out())]
        self._triplets = [None if dense else function.sparsity_out(i).get_triplet()
                          for i, dense in enumerate(self._dense)]
        self._local = threading.local()

    def _buffers(self):
        local = self._local
        if not hasattr(local, "trigger"):
            f = self.function
            buffer, local.trigger = f.buffer()
            local.args = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
            local.results = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
            for i, array in enumerate(local.args):
                buffer.set_arg(i, memoryview(array))
            for i, array in enumerate(local.results):
                buffer.set_res(i, memoryview(array))
            local.buffer = buffer   # the buffer must outlive the trigger's calls
        return local

    def __call__(self, *args) -> tuple[np.ndarray, ...]:
        local = self._buffers()
        for i, value in zip(self._order, args):
            local.args[i][:] = np.ravel(value, order="F")   # a wrong size raises ValueError
        local.trigger()
        return tuple(self._result(i, values) for i, values in enumerate(local.results))

    def _result(self, i: int, values: np.ndarray) -> np.ndarray:
        rows, cols = self._shapes[i]
        if not self._dense[i]:
            dense = np.zeros((rows, cols))
            r, c = self._triplets[i]
            dense[r, c] = values
            return dense
        if cols == 1:
            return values.copy()
        return values.reshape(cols, rows).T.copy()

    def __getstate__(self):
        return {"function": self.function, "inputs": self.inputs}

    def __setstate__(self, state):
        self.__init__(state["function"], state["inputs"])


class ExpandingFunction:
    """A `NumericFunction` of an MX function expanded to SX on its first call.

    Expanding a large MX function (the continuation's second-order terms, say) takes
    0.1-0.3 s and makes every evaluation about twice as fast.  Expanding it only when
    first called keeps that cost out of a command that does not need it; the numbers
    are always those of the expanded function, whatever ran before.
    """

    def __init__(self, function: ca.Function):
        self._mx, self._numeric = function, None

    @property
    def expanded(self) -> bool:
        return self._numeric is not None

    def __call__(self, *args) -> tuple[np.ndarray, ...]:
        if self._numeric is None:
            self._numeric = NumericFunction(self._mx.expand())
        return self._numeric(*args)


@functools.lru_cache(maxsize=128)
def mapped(function: ca.Function, n: int) -> NumericFunction:
    """`function` mapped serially over n columns of its first input, the other inputs
    shared, evaluated on arrays (cached: building a map costs more than evaluating it on
    a few dozen points)."""
    shared = list(range(1, function.n_in()))
    return NumericFunction(function.map(f"{function.name()}_map{n}", "serial", n, shared, []))
