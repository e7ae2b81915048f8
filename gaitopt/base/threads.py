"""One BLAS thread in every gaitopt process (docs/performance.md#blas-threads).

NumPy and SciPy each carry an OpenBLAS, which runs a linear solve of a few hundred
unknowns (the shooting Jacobian of a multi-step gait) on a thread per core.  With a
worker process per core those threads oversubscribe the cores, and OpenBLAS's threads
wait by spinning: two processes continuing a four-step gait side by side on a 2-core
machine took 12-19 s each against 6 s alone.  One process alone is as fast with one
BLAS thread as with two.  A threaded solve also rounds by its thread count, so that
the numbers would depend on the machine's cores, and a figure set's parts on whether
they ran in a worker.  So the `gaitopt` command, its worker processes and the tests
keep BLAS to one thread, as Dask does for its workers (its
`distributed.nanny.pre-spawn-environ`).  The Python API leaves a user's process as it
is; `one_blas_thread()` gives it the command's numbers.

threadpoolctl (the limits scikit-learn uses) sets the limit in libraries already
loaded, which the environment variables, read when a library loads, cannot do.
"""

from __future__ import annotations

import os

BLAS_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def one_blas_thread() -> None:
    """Keep this process's BLAS libraries, and those of the processes it starts, to one
    thread each from now on."""
    for name in BLAS_VARIABLES:   # libraries loaded from now on, and child processes
        os.environ[name] = "1"
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")   # libraries loaded already
