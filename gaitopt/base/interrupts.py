"""Ctrl-C at safe points (docs/architecture.md).

A Ctrl-C that lands inside a CasADi evaluation (a CVODES right-hand side, say) is
turned by CasADi into a failure of that evaluation, printed by it and raised as a
RuntimeError: the interrupt would look like a numerical failure.  Under `deferred`
(the `gaitopt` command runs in it) the first Ctrl-C only sets a flag, and gaitopt's
own loops raise KeyboardInterrupt at their next `check` (every integrator call,
Newton iteration and continuation step), where nothing is half done; a second
Ctrl-C interrupts at once.  SIGTERM (what `timeout`, `kill` and batch schedulers send
at a time limit) is taken as a Ctrl-C, so that a run stopped that way keeps what it
finished too; the command's exit status says which came (`exit_status`: 130, 143).
Outside `deferred` (gaitopt used as a library) Python's own handling applies, and
`is_interrupt` recognises CasADi's wrapped interrupts.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

_state = {"pending": False, "active": False, "signal": signal.SIGINT}

SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""The signals `deferred` takes as a Ctrl-C."""


class LateInterrupt(KeyboardInterrupt):
    """A Ctrl-C that came after the work was done but before `deferred` ended: what the
    command wrote is complete (the `gaitopt` command says so, exit 130)."""


def _handler(signum, frame):
    if _state["pending"]:
        raise KeyboardInterrupt   # a second Ctrl-C: now
    _state.update(pending=True, signal=signum)


def exit_status(signum: int | None = None) -> int:
    """The exit status of a command stopped by `signum` (by default the last signal
    `deferred` took): 130 for Ctrl-C (SIGINT), 143 for SIGTERM, as a shell reports a
    process those signals end."""
    return 128 + int(_state["signal"] if signum is None else signum)


def interrupted_words(signum: int | None = None) -> str:
    """'interrupted', or 'interrupted by SIGTERM': the start of the command's last line
    (for `signum`, by default the last signal `deferred` took)."""
    signum = _state["signal"] if signum is None else signum
    return "interrupted" if signum == signal.SIGINT else f"interrupted by {signal.Signals(signum).name}"


def pending() -> bool:
    """Whether a Ctrl-C is waiting for the next `check` (a long solver polls this to stop
    early, e.g. Ipopt's iteration callback in gaitopt.powered)."""
    return bool(_state["pending"])


def check() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C is pending (under `deferred`)."""
    if _state["pending"]:
        _state["pending"] = False
        raise KeyboardInterrupt


def is_interrupt(error: BaseException) -> bool:
    """Is this CasADi error a Ctrl-C that struck inside one of its evaluations?"""
    return "KeyboardInterrupt" in str(error)


@contextlib.contextmanager
def deferred():
    """Ctrl-C (or SIGTERM) sets a flag that `check` raises at the next safe point (main
    thread only)."""
    if threading.current_thread() is not threading.main_thread() or _state["active"]:
        yield
        return
    previous = {signum: signal.signal(signum, _handler) for signum in SIGNALS}
    _state.update(pending=False, active=True, signal=signal.SIGINT)
    try:
        yield
        if _state["pending"]:
            raise LateInterrupt
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        _state.update(pending=False, active=False)   # `signal` stays: the exit status reads it


@contextlib.contextmanager
def immediate():
    """Within `deferred`: Ctrl-C (or SIGTERM) raises at once (for waits that never reach a `check`,
    such as waiting on a Dask cluster)."""
    if not _state["active"]:
        yield
        return
    check()
    previous = {signum: signal.signal(signum, _at_once) for signum in SIGNALS}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _at_once(signum, frame):
    _state["signal"] = signum
    raise KeyboardInterrupt


@contextlib.contextmanager
def ignored_by_new_processes():
    """Worker processes started within ignore Ctrl-C (they inherit the ignored SIGINT
    through exec: a Ctrl-C to the process group is this process's to handle), and a Ctrl-C
    meanwhile is held for this process, not lost: SIGINT is blocked here too, and on Linux a
    blocked signal is never discarded, so it is taken when the block ends (a sweep's
    cluster takes a second or two to start, and a Ctrl-C then ran the whole sweep: an
    outside trial).  The block is this thread's: the `gaitopt` command has no other then,
    but a thread that a library started earlier without blocking SIGINT (an OpenBLAS pool)
    can still take the signal and lose it.  Main thread only; elsewhere nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    # multiprocessing's resource tracker, started with the first worker, blocks SIGINT for its
    # own start and then unblocks it, which would end the block below and lose a Ctrl-C
    # meanwhile: started first, it does not start again.
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)


def quiet_exit() -> None:
    """After a Ctrl-C the command has said in one line what happened: nothing more on
    stderr as Python exits.  Worker pools stopped mid-way leave threads and pipes behind,
    and Python 3.11 can report a race among them at exit ("Exception ignored ... Bad file
    descriptor" from concurrent.futures).  `GAITOPT_DEBUG=1` keeps such reports."""
    if not os.environ.get("GAITOPT_DEBUG"):
        sys.unraisablehook = lambda unraisable: None
