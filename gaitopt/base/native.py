"""CasADi functions compiled to C once and kept in a per-user cache
(docs/performance.md#native-code).

CasADi evaluates an SX function in its virtual machine, one instruction at a time.
For small scalar arithmetic called very often (the pivot model's segment map: an
8th-order Runge-Kutta step of the double pendulum, thousands of times a step) the
same function compiled from CasADi's generated C is about five times faster.  A
compile takes 1-2 s, so the library is kept under a key of the generated source,
CasADi's version, the compiler, its flags and the machine, with the checksum of the
library beside it; later processes check the checksum and load it.

The numbers are those of the virtual machine: the generated C performs the same
operations in the same order, and `-ffp-contract=off` keeps the compiler from fusing
a multiply and an add into one rounding.  A compiler given flags that do fuse them
anyway (`CC="gcc -march=native"`, `-mfma`, `-ffast-math`) is caught by a check on
random inputs before the library is kept: it must give the virtual machine's
numbers bit for bit.

Everything that stops a compile leaves the function as it is, in the virtual machine:
no compiler, a compile that fails, a library that rounds differently, a cache folder
that cannot be written, or `GAITOPT_NATIVE=0`.  `Native.source` and `Native.reason`
say which happened (`gaitopt bench` prints them).  A Ctrl-C during a compile stops
the command (the compiler, in the same process group, dies of it too).

Environment: `GAITOPT_NATIVE` (0, false, off or no: no compiling), `GAITOPT_CACHE_DIR`
(the libraries go in its `native` folder; default `$XDG_CACHE_HOME/gaitopt/native`,
else `~/.cache/gaitopt/native`), `CC` (the compiler command; default `cc`, else
`gcc`, else `clang` on the PATH).
"""

from __future__ import annotations

import contextlib
import enum
import functools
import hashlib
import os
import platform
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from gaitopt.base import interrupts
from gaitopt.base.user_cache import cache_root, prune_folder, switched_off

FLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off")
"""-ffp-contract=off: no fused multiply-add, so that the rounding is the virtual machine's."""

COMPILE_TIMEOUT = 600.0
"""Seconds a compile may take before the function stays in the virtual machine."""

STALE_BUILD_SECONDS = 3600.0
"""A build folder this old was left by a process killed while compiling: removed."""

MAX_LIBRARIES = 256
"""Compiled libraries the cache keeps (about 100 kB each): past it, the least recently
used half goes (every edit of the generated code, CasADi or the compiler makes libraries of
its own)."""

SELF_CHECKS = 8
"""Random inputs on which a new library must give the virtual machine's numbers."""


class NativeSource(enum.Enum):
    COMPILED = "compiled now"
    CACHE = "loaded from the cache"
    VIRTUAL_MACHINE = "CasADi's virtual machine"


@dataclass(frozen=True)
class Native:
    """A function to evaluate, and where its code came from."""

    function: ca.Function
    source: NativeSource
    reason: str = ""   # why it stayed in the virtual machine

    @property
    def compiled(self) -> bool:
        return self.source is not NativeSource.VIRTUAL_MACHINE


class NoNativeCode(Exception):
    """Why a function stays in the virtual machine (one line)."""


def cache_folder() -> Path:
    """Where compiled functions are kept (`GAITOPT_CACHE_DIR`/native, else the user's cache)."""
    return cache_root() / "native"


def compiler() -> list[str]:
    """The C compiler's command (`CC`, else cc, gcc or clang on the PATH)."""
    chosen = os.environ.get("CC", "").strip()
    if chosen:
        try:
            return shlex.split(chosen)
        except ValueError as error:
            raise NoNativeCode(f"CC={chosen!r} is not a command line ({error})") from None
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return [found]
    raise NoNativeCode("no C compiler found (set CC)")


def native(function: ca.Function) -> Native:
    """`function` compiled (or loaded from the cache), else `function` itself."""
    if switched_off("GAITOPT_NATIVE"):
        return Native(function, NativeSource.VIRTUAL_MACHINE, "GAITOPT_NATIVE=" + os.environ["GAITOPT_NATIVE"])
    return compiled_once(function)


@functools.lru_cache(maxsize=None)
def compiled_once(function: ca.Function) -> Native:
    """`native` without the switch, kept per function object for the life of the process."""
    try:
        command = compiler()
        name = function.name()
        generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        generator.add(function)
        source = generator.dump()
        key = hashlib.sha256("\n".join([ca.__version__, shlex.join(command), *FLAGS, platform.machine(),
                                        platform.system(), source]).encode()).hexdigest()
        library = cache_folder() / f"{name}_{key[:24]}.so"
        loaded = _load_checked(name, library)
        if loaded is not None:
            return Native(loaded, NativeSource.CACHE)
        return Native(_compile(command, source, function, library), NativeSource.COMPILED)
    except NoNativeCode as why:
        return Native(function, NativeSource.VIRTUAL_MACHINE, str(why))
    except OSError as error:   # the cache folder: not writable, not a folder, full
        return Native(function, NativeSource.VIRTUAL_MACHINE, f"the cache {cache_folder()}: {error.strerror or error}")


def _load_checked(name: str, library: Path) -> ca.Function | None:
    """The cached library, if it is there whole: its checksum is the one written beside
    it when it was compiled (a library cut short would crash the process that loads it)."""
    checksum = _checksum_file(library)
    if not library.is_file() or not checksum.is_file():
        return None
    if checksum.read_text().strip() != _digest(library):
        return None   # damaged, or replaced by another process's copy: compiled again
    try:
        loaded = ca.external(name, str(library))
    except RuntimeError:
        return None
    with contextlib.suppress(OSError):
        os.utime(library)   # used: the last to be pruned
    return loaded


def _compile(command: list[str], source: str, function: ca.Function, library: Path) -> ca.Function:
    """Compile `source`, check the library against `function` and put it in the cache
    with its checksum.  Each is replaced whole (a rename), never written in place: a
    library that another process has loaded must not change under it."""
    folder = library.parent
    folder.mkdir(parents=True, exist_ok=True)
    _remove_stale_builds(folder)
    interrupts.check()
    name = function.name()
    with tempfile.TemporaryDirectory(dir=folder, prefix=".build-") as build:
        code, built = Path(build) / f"{name}.c", Path(build) / f"{name}.so"
        code.write_text(source)
        try:
            subprocess.run([*command, *FLAGS, str(code), "-o", str(built), "-lm"], check=True,
                           capture_output=True, text=True, timeout=COMPILE_TIMEOUT)
        except subprocess.CalledProcessError as error:
            interrupts.check()   # a Ctrl-C killed the compiler too: the command stops
            if error.returncode == -signal.SIGINT:
                raise KeyboardInterrupt from None
            raise NoNativeCode(f"the compile failed: {_first_line(error)}") from None
        except subprocess.TimeoutExpired:
            raise NoNativeCode(f"the compile was still running after {COMPILE_TIMEOUT:.0f} s") from None
        except OSError as error:   # no such compiler
            raise NoNativeCode(f"the compile failed: {error}") from None
        _try_library(function, built, Path(build))
        try:
            loaded = ca.external(name, str(built))
        except RuntimeError:
            raise NoNativeCode(f"CasADi could not load the library {command[0]} built") from None
        checksum = Path(build) / "checksum"
        checksum.write_text(_digest(built) + "\n")
        os.replace(checksum, _checksum_file(library))
        os.replace(built, library)   # the loaded library keeps its file (the same inode)
    # A library another process has loaded keeps its file open, so removing it is safe.
    prune_folder(folder, ".so", MAX_LIBRARIES, companion=".sha256")
    return loaded


TRIAL = """
import sys
import casadi as ca
import numpy as np
name, library, saved, checks = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
function, compiled = ca.Function.load(saved), ca.external(name, library)
if not np.nextafter(0.0, 1.0) > 0:
    sys.exit(3)
generator = np.random.default_rng(2026)
for _ in range(checks):
    args = [generator.standard_normal((function.size1_in(i), function.size2_in(i))) for i in range(function.n_in())]
    for ours, theirs in zip(compiled.call(args), function.call(args)):
        if not np.array_equal(np.array(ours), np.array(theirs), equal_nan=True):
            sys.exit(4)
"""
"""Run in a process of its own, so that a library built with flags that change the whole
process (-ffast-math links code that flushes subnormals to zero when the library loads;
-mfma on a processor without it stops the process) never touches this one."""


def _try_library(function: ca.Function, built: Path, build: Path) -> None:
    """The new library gives the virtual machine's numbers bit for bit on random inputs,
    tried in a child process (`TRIAL`), or NoNativeCode says why not."""
    saved = build / "function.casadi"
    function.save(str(saved))
    try:
        trial = subprocess.run([sys.executable, "-c", TRIAL, function.name(), str(built), str(saved),
                                str(SELF_CHECKS)], capture_output=True, text=True, timeout=COMPILE_TIMEOUT)
    except subprocess.TimeoutExpired:
        raise NoNativeCode("the compiled code was still being tried after "
                           f"{COMPILE_TIMEOUT:.0f} s") from None
    interrupts.check()
    if trial.returncode == -signal.SIGINT:
        raise KeyboardInterrupt
    if trial.returncode == 3:
        raise NoNativeCode("the compiled code makes its process flush subnormal numbers to zero "
                           "(-ffast-math or -Ofast in CC?)")
    if trial.returncode == 4:
        raise NoNativeCode("the compiled code rounds differently from CasADi's virtual machine "
                           "(compiler flags such as -ffast-math or -mfma in CC?)")
    if trial.returncode != 0:
        lines = [line for line in trial.stderr.splitlines() if line.strip()]
        raise NoNativeCode("the compiled code failed when tried ("
                           + (lines[-1] if lines else f"exit status {trial.returncode}") + ")")


def _checksum_file(library: Path) -> Path:
    return library.with_name(library.name + ".sha256")


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _remove_stale_builds(folder: Path) -> None:
    """Build folders of processes killed while compiling (SIGTERM skips the clean-up)."""
    now = time.time()
    for build in folder.glob(".build-*"):
        try:
            if now - build.stat().st_mtime > STALE_BUILD_SECONDS:
                shutil.rmtree(build, ignore_errors=True)
        except OSError:
            pass


def _first_line(error: subprocess.CalledProcessError) -> str:
    lines = [line for line in (error.stderr or "").splitlines() if line.strip()]
    if lines:
        return lines[0]
    return f"killed by signal {-error.returncode}" if error.returncode < 0 else f"exit status {error.returncode}"
