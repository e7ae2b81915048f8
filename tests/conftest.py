"""Fixtures shared by the tests of every layer: the shipped problems the tests use
most, loaded once, and their gaits, solved once per session (each test that reads
one checks its own facts about it)."""

import os
import shutil
import tempfile

import pytest

from gaitopt.base.threads import one_blas_thread
from gaitopt.model.problem import load
from gaitopt.periodic.orbit import solve


@pytest.fixture(scope="session")
def goswami():
    """Goswami et al.'s compass gait walker (point feet, 3 deg)."""
    return load("goswami")


@pytest.fixture(scope="session")
def rollover():
    """The compass gait walker on roll-over feet of gain 0.8 (problems/rollover_gain08.toml)."""
    return load("rollover_gain08")


@pytest.fixture(scope="session")
def goswami_gait(goswami):
    """The gait the Goswami walker walks (period 1, stable)."""
    gait = solve(goswami)
    assert gait.converged, gait.reason
    return gait


@pytest.fixture(scope="session")
def rollover_gait(rollover):
    """The gait the walker on roll-over feet walks."""
    gait = solve(rollover)
    assert gait.converged, gait.reason
    return gait


def pytest_configure(config):
    """The tests run as the command does, on one BLAS thread (gaitopt.base.threads): the
    same numbers, and pytest-xdist's worker per core does not oversubscribe the cores.

    Their per-user caches (compiled functions, default starts) are a folder of this run,
    made by the controller and inherited by its workers and their subprocesses: every
    search and compile runs once in each test run, never read from an earlier one's."""
    one_blas_thread()
    if not os.environ.get("PYTEST_XDIST_WORKER"):   # the controller, or a run without xdist
        os.environ["GAITOPT_CACHE_DIR"] = tempfile.mkdtemp(prefix="gaitopt-test-cache-")


def pytest_unconfigure(config):
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        shutil.rmtree(os.environ["GAITOPT_CACHE_DIR"], ignore_errors=True)


def pytest_collection_modifyitems(items):
    """Start the tests marked `long` first (stable order otherwise): under pytest-xdist the
    one collected last would run alone at the end while the other workers idle."""
    items.sort(key=lambda item: item.get_closest_marker("long") is None)
