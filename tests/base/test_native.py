"""`native`: a CasADi function compiled to C gives the virtual machine's numbers bit for
bit, is kept in the cache for the next process, and stays in the virtual machine, with
the reason, whenever a compile cannot be had."""

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gaitopt.base.native import (
    Native,
    NativeSource,
    cache_folder,
    compiled_once,
    native,
)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A cache of this test's own, and no function remembered from an earlier test."""
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("GAITOPT_NATIVE", raising=False)
    compiled_once.cache_clear()
    yield cache_folder()
    compiled_once.cache_clear()


def scalar_arithmetic() -> ca.Function:
    """A small map of the kind the pivot model compiles: elementary functions, a branch
    (fmax), a division, accumulated over columns by mapaccum."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p")
    step = ca.vertcat(x[0] + 0.1 * ca.sin(x[1]) * ca.sqrt(ca.fmax(p, 0)),
                      x[1] + ca.atan2(x[0], 1 + p**2) / (2 + ca.cos(x[0] * p)) + ca.exp(-x[0] ** 2))
    segment = ca.Function("test_step", [x, p], [step])
    return segment.mapaccum("test_steps", 16)


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """(virtual machine, compiled) of `scalar_arithmetic`, compiled once for the module."""
    mp = pytest.MonkeyPatch()
    mp.setenv("GAITOPT_CACHE_DIR", str(tmp_path_factory.mktemp("native")))
    mp.delenv("GAITOPT_NATIVE", raising=False)
    function = scalar_arithmetic()
    result = native(function)
    mp.undo()
    if not result.compiled:
        pytest.fail(f"this machine should compile (it has a C compiler): {result.reason}")
    return function, result.function


values = st.floats(-50, 50, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(values, min_size=2, max_size=2), st.lists(values, min_size=16, max_size=16))
def test_a_compiled_function_gives_the_virtual_machines_numbers_bit_for_bit(pair, x, p):
    """The generated C performs the virtual machine's operations in its order, and
    -ffp-contract=off keeps each multiply and add its own rounding."""
    vm, compiled = pair
    np.testing.assert_array_equal(np.array(compiled(x, p)), np.array(vm(x, p)))


def test_the_next_process_loads_the_compiled_function_from_the_cache(cache):
    function = scalar_arithmetic()
    first = native(function)
    assert first.source is NativeSource.COMPILED
    assert len(list(cache.glob("test_steps_*.so"))) == 1
    compiled_once.cache_clear()   # as a new process starts
    second = native(scalar_arithmetic())
    assert second.source is NativeSource.CACHE and second.reason == ""
    args = ([0.3, -0.2], np.linspace(-1, 2, 16))
    np.testing.assert_array_equal(np.array(second.function(*args)), np.array(function(*args)))


def test_a_damaged_library_in_the_cache_is_compiled_again(cache):
    native(scalar_arithmetic())
    (library,) = cache.glob("test_steps_*.so")
    damaged = library.with_suffix(".damaged")
    damaged.write_bytes(library.read_bytes()[:100])   # a copy cut short; replaced, as the loaded one
    damaged.replace(library)                           # is mapped and must not change in place
    compiled_once.cache_clear()
    again = native(scalar_arithmetic())
    assert again.source is NativeSource.COMPILED
    args = ([0.3, -0.2], np.linspace(-1, 2, 16))
    np.testing.assert_array_equal(np.array(again.function(*args)), np.array(scalar_arithmetic()(*args)))


def stays_in_the_virtual_machine(result: Native, function: ca.Function, reason: str) -> None:
    assert result.source is NativeSource.VIRTUAL_MACHINE and not result.compiled
    assert result.function is function
    assert reason in result.reason


def test_switched_off_by_the_environment(cache, monkeypatch):
    monkeypatch.setenv("GAITOPT_NATIVE", "0")
    function = scalar_arithmetic()
    stays_in_the_virtual_machine(native(function), function, "GAITOPT_NATIVE=0")
    assert not cache.exists()


def test_without_a_compiler_on_the_path(cache, monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", "")
    function = scalar_arithmetic()
    stays_in_the_virtual_machine(native(function), function, "no C compiler found")


@pytest.mark.parametrize("command, reason", [("false", "the compile failed: exit status 1"),
                                             ("/no/such/compiler", "the compile failed"),
                                             ("cc -no-such-flag-at-all", "the compile failed: ")])
def test_a_compile_that_fails_leaves_the_function_in_the_virtual_machine(cache, monkeypatch, command, reason):
    monkeypatch.setenv("CC", command)
    function = scalar_arithmetic()
    result = native(function)
    stays_in_the_virtual_machine(result, function, reason)
    assert "\n" not in result.reason
    assert not list(cache.glob("*.so")) and not list(cache.glob(".build-*"))


def test_a_cache_folder_that_cannot_be_written(tmp_path, monkeypatch):
    blocked = tmp_path / "a file"
    blocked.write_text("not a folder")
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(blocked))
    compiled_once.cache_clear()
    function = scalar_arithmetic()
    try:
        stays_in_the_virtual_machine(native(function), function, "the compile failed")
    finally:
        compiled_once.cache_clear()
