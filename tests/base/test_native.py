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
    NoNativeCode,
    cache_folder,
    compiled_once,
    compiler,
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
        need_a_compiler()
        pytest.fail(f"this machine has a C compiler and should compile: {result.reason}")
    return function, result.function


def need_a_compiler():
    """Tests of compiled code need a C compiler (the development and CI machines have gcc)."""
    try:
        compiler()
    except NoNativeCode as why:
        pytest.skip(str(why))


values = st.floats(-50, 50, allow_nan=False)


@settings(max_examples=60, deadline=None)
@given(st.lists(values, min_size=2, max_size=2), st.lists(values, min_size=16, max_size=16))
def test_a_compiled_function_gives_the_virtual_machines_numbers_bit_for_bit(pair, x, p):
    """The generated C performs the virtual machine's operations in its order, and
    -ffp-contract=off keeps each multiply and add its own rounding."""
    vm, compiled = pair
    np.testing.assert_array_equal(np.array(compiled(x, p)), np.array(vm(x, p)))


def test_the_next_process_loads_the_compiled_function_from_the_cache(cache):
    need_a_compiler()
    function = scalar_arithmetic()
    first = native(function)
    assert first.source is NativeSource.COMPILED
    assert len(list(cache.glob("test_steps_*.so"))) == 1
    compiled_once.cache_clear()   # as a new process starts
    second = native(scalar_arithmetic())
    assert second.source is NativeSource.CACHE and second.reason == ""
    args = ([0.3, -0.2], np.linspace(-1, 2, 16))
    np.testing.assert_array_equal(np.array(second.function(*args)), np.array(function(*args)))


@pytest.mark.parametrize("kept", [0.0, 0.01, 0.25, 0.5, 0.9])
def test_a_library_cut_short_in_the_cache_is_compiled_again(cache, kept):
    """A library cut short (a copy interrupted elsewhere) fails its checksum and is
    compiled again; loading it would crash the process (SIGBUS) for most lengths."""
    need_a_compiler()
    native(scalar_arithmetic())
    (library,) = cache.glob("test_steps_*.so")
    damaged = library.with_suffix(".damaged")
    whole = library.read_bytes()
    damaged.write_bytes(whole[:int(kept * len(whole))])   # replaced, not changed in place: the
    damaged.replace(library)                              # loaded one is mapped
    compiled_once.cache_clear()
    again = native(scalar_arithmetic())
    assert again.source is NativeSource.COMPILED
    args = ([0.3, -0.2], np.linspace(-1, 2, 16))
    np.testing.assert_array_equal(np.array(again.function(*args)), np.array(scalar_arithmetic()(*args)))
    compiled_once.cache_clear()
    assert native(scalar_arithmetic()).source is NativeSource.CACHE


def stays_in_the_virtual_machine(result: Native, function: ca.Function, reason: str) -> None:
    assert result.source is NativeSource.VIRTUAL_MACHINE and not result.compiled
    assert result.function is function
    assert reason in result.reason


@pytest.mark.parametrize("word", ["0", "false", "OFF", " no "])
def test_switched_off_by_the_environment(cache, monkeypatch, word):
    monkeypatch.setenv("GAITOPT_NATIVE", word)
    function = scalar_arithmetic()
    stays_in_the_virtual_machine(native(function), function, "GAITOPT_NATIVE=")
    assert not cache.exists()


def test_without_a_compiler_on_the_path(cache, monkeypatch):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", "")
    function = scalar_arithmetic()
    stays_in_the_virtual_machine(native(function), function, "no C compiler found")


@pytest.mark.parametrize("command, reason", [("false", "the compile failed: exit status 1"),
                                             ("/no/such/compiler", "the compile failed"),
                                             ("cc -no-such-flag-at-all", "the compile failed: "),
                                             ('gcc "', "is not a command line"),
                                             ("cc -ffast-math", "flush subnormal numbers to zero"),
                                             ("cc -O2 -fassociative-math -fno-signed-zeros -fno-trapping-math",
                                              "rounds differently")])
def test_a_compile_that_fails_leaves_the_function_in_the_virtual_machine(cache, monkeypatch, command, reason):
    if command.startswith("cc "):   # the machine's own compiler, given flags
        need_a_compiler()
        command = command.replace("cc", compiler()[0], 1)
    monkeypatch.setenv("CC", command)
    function = scalar_arithmetic()
    result = native(function)
    stays_in_the_virtual_machine(result, function, reason)
    assert "\n" not in result.reason
    assert np.nextafter(0.0, 1.0) > 0   # this process still has subnormal numbers (-ffast-math)
    assert not list(cache.glob("*.so")) and not list(cache.glob(".build-*"))


def test_a_cache_folder_that_cannot_be_written(tmp_path, monkeypatch):
    need_a_compiler()   # without one, the cache is never reached
    blocked = tmp_path / "a file"
    blocked.write_text("not a folder")
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(blocked))
    compiled_once.cache_clear()
    function = scalar_arithmetic()
    try:
        stays_in_the_virtual_machine(native(function), function, f"the cache {blocked / 'native'}: Not a directory")
    finally:
        compiled_once.cache_clear()


def test_a_ctrl_c_that_kills_the_compiler_stops_the_command(cache, monkeypatch):
    """Under `interrupts.deferred` a Ctrl-C is a flag, and the compiler, in the same
    process group, dies of the signal: that is an interrupt, not a failed compile."""
    import signal
    import sys

    from gaitopt.base import interrupts

    script = cache.parent / "compiler_hit_by_ctrl_c.py"
    script.write_text("import os, signal\nos.kill(os.getppid(), signal.SIGINT)\nos.kill(os.getpid(), signal.SIGINT)\n")
    monkeypatch.setenv("CC", f"{sys.executable} {script}")
    handler = signal.getsignal(signal.SIGINT)
    with pytest.raises(KeyboardInterrupt):
        with interrupts.deferred():
            native(scalar_arithmetic())
    assert not list(cache.glob("*.so")) and not list(cache.glob(".build-*"))
    assert signal.getsignal(signal.SIGINT) is handler
