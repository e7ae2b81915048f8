"""`parallel_map`: the results of a serial run, in order, on worker processes; a part's
error raised in the caller; the number of workers from GAITOPT_WORKERS."""

import math
import operator

import pytest

from gaitopt.studies.parallel import default_workers, parallel_map


@pytest.mark.parametrize("workers", [1, 2])
def test_results_in_the_order_of_the_items(workers):
    seen = []
    results = parallel_map(operator.neg, list(range(7)), workers=workers, progress=seen.append, describe=str)
    assert results == [-k for k in range(7)]
    assert sorted(seen) == sorted(str(k) for k in range(7))


def test_an_error_in_a_part_is_raised_here():
    with pytest.raises(ValueError, match="math domain error"):
        parallel_map(math.sqrt, [4.0, -1.0, 9.0], workers=2)


def test_workers_from_the_environment(monkeypatch):
    monkeypatch.setenv("GAITOPT_WORKERS", "3")
    assert default_workers() == 3
    for bad in ("0", "two"):
        monkeypatch.setenv("GAITOPT_WORKERS", bad)
        with pytest.raises(ValueError, match="GAITOPT_WORKERS"):
            default_workers()
    monkeypatch.delenv("GAITOPT_WORKERS")
    assert default_workers() >= 1
    with pytest.raises(ValueError, match="workers"):
        parallel_map(abs, [1, 2], workers=0)
