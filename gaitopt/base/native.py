"""CasADi functions compiled to C once and kept in a per-user cache
(docs/performance.md#native-code).

CasADi evaluates an SX function in its virtual machine, one instruction at a time.
For small scalar arithmetic called very often (the pivot model's segment map: an
8th-order Runge-Kutta step of the double pendulum, thousands of times a step) the
same function compiled from CasADi's generated C is about five times faster.  A
compile takes about a second, so the library is kept under a key of the generated
source, CasADi's version, the compiler and its flags, and later processes load it.

The numbers are those of the virtual machine: the generated C performs the same
operations in the same order, and `-ffp-contract=off` keeps the compiler from fusing
a multiply and an add into one rounding (which some processors' default builds do).

Everything that stops a compile leaves the function as it is, in the virtual machine:
no compiler, a compile that fails, a cache folder that cannot be written, or
`GAITOPT_NATIVE=0`.  `Native.source` and `Native.reason` say which happened
(`gaitopt bench` prints them).

Environment: `GAITOPT_NATIVE` (0 to switch compiling off), `GAITOPT_CACHE_DIR` (the
cache folder; default `$XDG_CACHE_HOME/gaitopt`, else `~/.cache/gaitopt`), `CC` (the
compiler; default `cc`, else `gcc`, else `clang` on the PATH).
"""

from __future__ import annotations

import enum
import functools
import hashlib
import os
import shlex
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

FLAGS = ("-O2", "-fPIC", "-shared", "-ffp-contract=off")
"""-ffp-contract=off: no fused multiply-add, so that the rounding is the virtual machine's."""

COMPILE_TIMEOUT = 600.0
"""Seconds a compile may take before the function stays in the virtual machine."""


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


def cache_folder() -> Path:
    """Where compiled functions are kept (`GAITOPT_CACHE_DIR`, else the user's cache)."""
    chosen = os.environ.get("GAITOPT_CACHE_DIR")
    if chosen:
        return Path(chosen) / "native"
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "gaitopt" / "native"


def compiler() -> list[str] | None:
    """The C compiler's command (`CC`, else cc, gcc or clang on the PATH), or None."""
    chosen = os.environ.get("CC")
    if chosen:
        return shlex.split(chosen)
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return [found]
    return None


def native(function: ca.Function) -> Native:
    """`function` compiled (or loaded from the cache), else `function` itself."""
    if os.environ.get("GAITOPT_NATIVE", "1").strip() == "0":
        return Native(function, NativeSource.VIRTUAL_MACHINE, "GAITOPT_NATIVE=0")
    return compiled_once(function)


@functools.lru_cache(maxsize=None)
def compiled_once(function: ca.Function) -> Native:
    """`native` without the switch, kept per function object for the life of the process."""
    command = compiler()
    if command is None:
        return Native(function, NativeSource.VIRTUAL_MACHINE, "no C compiler found (set CC)")
    name = function.name()
    generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    generator.add(function)
    source = generator.dump()
    key = hashlib.sha256("\n".join([ca.__version__, shlex.join(command), *FLAGS, source]).encode()).hexdigest()
    library = cache_folder() / f"{name}_{key[:24]}.so"
    if library.exists():
        loaded = _load(name, library)
        if loaded is not None:
            return Native(loaded, NativeSource.CACHE)
        library.unlink(missing_ok=True)   # damaged (a copy cut short elsewhere): compiled again
    try:
        _compile(command, source, name, library)
    except (OSError, subprocess.SubprocessError) as error:
        return Native(function, NativeSource.VIRTUAL_MACHINE, f"the compile failed: {_first_line(error)}")
    loaded = _load(name, library)
    if loaded is None:
        return Native(function, NativeSource.VIRTUAL_MACHINE, f"CasADi could not load {library}")
    return Native(loaded, NativeSource.COMPILED)


def _compile(command: list[str], source: str, name: str, library: Path) -> None:
    """Compile `source` into `library`, which appears whole or not at all (two processes
    compiling the same function each write their own copy and the last rename wins)."""
    library.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=library.parent, prefix=".build-") as build:
        code, built = Path(build) / f"{name}.c", Path(build) / f"{name}.so"
        code.write_text(source)
        subprocess.run([*command, *FLAGS, str(code), "-o", str(built), "-lm"], check=True,
                       capture_output=True, text=True, timeout=COMPILE_TIMEOUT)
        os.replace(built, library)


def _load(name: str, library: Path) -> ca.Function | None:
    try:
        return ca.external(name, str(library))
    except RuntimeError:
        return None


def _first_line(error: BaseException) -> str:
    if isinstance(error, subprocess.CalledProcessError):
        lines = [line for line in (error.stderr or "").splitlines() if line.strip()]
        return lines[0] if lines else f"exit status {error.returncode}"
    if isinstance(error, subprocess.TimeoutExpired):
        return f"still running after {COMPILE_TIMEOUT:.0f} s"
    return str(error)
