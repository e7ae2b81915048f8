"""A per-user cache of results that depend only on their inputs and on the code
(docs/performance.md#start-cache).

Some answers cost a second to compute and never change for the same inputs: the
default start of a problem (a deterministic search through up to 221 simulated
walks) is the same in every process that asks for it.  Such an answer is kept as a
small JSON file under a key that hashes the inputs' `repr` together with a
fingerprint of everything that could change it: the source of every gaitopt module,
the versions of Python, CasADi and NumPy, and the machine.  A process that finds the
file reads the same numbers the computation would give, bit for bit (JSON writes a
float by its shortest exact `repr`).

A cache only saves time: a folder that cannot be written, a file cut short or edited
by hand, or `GAITOPT_START_CACHE=0` (or false, off, no) leave the answer to be
computed as if there were no cache.

Environment: `GAITOPT_CACHE_DIR` (the root of every gaitopt cache; default
`$XDG_CACHE_HOME/gaitopt`, else `~/.cache/gaitopt`), `GAITOPT_START_CACHE`.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import platform
import sys
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

PACKAGE = Path(__file__).resolve().parents[1]
"""gaitopt's own folder, whose modules the fingerprint hashes."""

OFF = ("0", "false", "off", "no")
"""Values of a switch (`GAITOPT_NATIVE`, `GAITOPT_START_CACHE`) that turn it off."""


def cache_root() -> Path:
    """The folder of gaitopt's per-user caches (`GAITOPT_CACHE_DIR`, else the user's cache)."""
    chosen = os.environ.get("GAITOPT_CACHE_DIR")
    if chosen:
        return Path(chosen)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "gaitopt"


def switched_off(variable: str) -> bool:
    """Whether the environment `variable` turns its feature off (0, false, off or no)."""
    return os.environ.get(variable, "").strip().lower() in OFF


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """`fingerprint` of the gaitopt this process runs (a few milliseconds, once a process)."""
    return fingerprint(PACKAGE)


def fingerprint(package: Path) -> str:
    """A hash of the source of every module in `package`, the versions of Python, CasADi
    and NumPy, and the machine (its name too): any edit to any module changes it, so a cached answer
    never outlives the code that computed it."""
    digest = hashlib.sha256()
    # The host's name too: a home folder shared by a cluster's nodes may meet CPUs whose
    # libm rounds differently (FMA variants), and an answer is kept only for its own machine.
    for part in (sys.version, ca.__version__, np.__version__, platform.machine(), platform.system(),
                 platform.node()):
        digest.update(part.encode() + b"\0")
    for module in sorted(package.rglob("*.py")):
        digest.update(module.relative_to(package).as_posix().encode() + b"\0")
        digest.update(module.read_bytes() + b"\0")
    return digest.hexdigest()


MAX_ENTRIES = 4096
"""Answers a cache keeps: past it, the least recently used half goes (a few MB)."""


class JsonCache:
    """Answers kept as JSON files in `cache_root() / name`, one per key.

    `get` returns None for anything that is not a stored answer; `put` stores one if
    the folder can be written and otherwise does nothing.  A read marks the file as
    used; the first `put` of a process prunes a folder grown past `MAX_ENTRIES` (a
    population sweep leaves one answer per person, and every edit of the code makes
    the answers before it unreachable)."""

    def __init__(self, name: str, switch: str):
        self.name = name
        self.switch = switch
        self.pruned = False

    @property
    def on(self) -> bool:
        return not switched_off(self.switch)

    def path(self, inputs: str) -> Path:
        key = hashlib.sha256((code_fingerprint() + "\0" + inputs).encode()).hexdigest()
        return cache_root() / self.name / f"{key[:32]}.json"

    def get(self, inputs: str):
        if not self.on:
            return None
        try:
            stored = json.loads(self.path(inputs).read_text())
        except (OSError, ValueError):   # none yet, unreadable, cut short
            return None
        # The inputs are stored beside the answer: a hash collision returns nothing.
        if not isinstance(stored, dict) or stored.get("inputs") != inputs:
            return None
        with contextlib.suppress(OSError):
            os.utime(self.path(inputs))
        return stored.get("answer")

    def put(self, inputs: str, answer) -> None:
        if not self.on:
            return
        path = self.path(inputs)
        try:
            text = json.dumps({"inputs": inputs, "answer": answer}, allow_nan=False)
        except ValueError:   # NaN or infinity: not an answer worth keeping
            return
        tmp = None
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            handle, tmp = tempfile.mkstemp(prefix=".", suffix=".json", dir=path.parent)
            with os.fdopen(handle, "w") as file:
                file.write(text)
            os.replace(tmp, path)   # atomic: a reader sees the whole answer or none
            tmp = None
            if not self.pruned:
                self.pruned = True
                self.prune(path.parent)
        except OSError:   # not writable, full, a file in the way: the cache only saves time
            pass
        finally:   # also on Ctrl-C: no half-written file left behind
            if tmp is not None:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)

    @staticmethod
    def prune(folder: Path, keep: int | None = None) -> None:
        """Remove the least recently used answers of a `folder` that holds more than
        `MAX_ENTRIES`, down to `keep` (half of them)."""
        prune_folder(folder, ".json", MAX_ENTRIES, keep)


def prune_folder(folder: Path, suffix: str, limit: int, keep: int | None = None, companion: str = "") -> None:
    """Remove the least recently used files ending in `suffix` of a `folder` that holds
    more than `limit` of them, down to `keep` (half the limit), each with its `companion`
    (a file of the same name with that ending added, such as a checksum).  A file's
    modification time is its last use (its readers touch it)."""
    keep = limit // 2 if keep is None else keep
    with os.scandir(folder) as entries:
        files = [entry for entry in entries if entry.name.endswith(suffix) and entry.is_file()]
    if len(files) <= limit:
        return
    for entry in sorted(files, key=lambda entry: entry.stat().st_mtime)[:len(files) - keep]:
        for path in [entry.path] + ([entry.path + companion] if companion else []):
            with contextlib.suppress(OSError):   # another process pruned it first
                os.unlink(path)
