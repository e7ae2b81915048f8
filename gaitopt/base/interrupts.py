"""Ctrl-C at safe points (docs/architecture.md).

A Ctrl-C that lands inside a CasADi evaluation (a CVODES right-hand side, say) is
turned by CasADi into a failure of that evaluation, printed by it and raised as a
RuntimeError: the interrupt would look like a numerical failure.  Under `deferred`
(the `gaitopt` command runs in it) the first Ctrl-C only sets a flag, and gaitopt's
own loops raise KeyboardInterrupt at their next `check` (every integrator call,
Newton iteration and continuation step), where nothing is half done; a second
Ctrl-C interrupts at once.  Outside `deferred` (gaitopt used as a library) Python's
own handling applies, and `is_interrupt` recognises CasADi's wrapped interrupts.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

_state = {"pending": False, "active": False}


class LateInterrupt(KeyboardInterrupt):
    """A Ctrl-C that came after the work was done but before `deferred` ended: what the
    command wrote is complete (the `gaitopt` command says so, exit 130)."""


def _handler(signum, frame):
    if _state["pending"]:
        raise KeyboardInterrupt   # a second Ctrl-C: now
    _state["pending"] = True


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
    """Ctrl-C sets a flag that `check` raises at the next safe point (main thread only)."""
    if threading.current_thread() is not threading.main_thread() or _state["active"]:
        yield
        return
    previous = signal.signal(signal.SIGINT, _handler)
    _state.update(pending=False, active=True)
    try:
        yield
        if _state["pending"]:
            raise LateInterrupt
    finally:
        signal.signal(signal.SIGINT, previous)
        _state.update(pending=False, active=False)


@contextlib.contextmanager
def immediate():
    """Within `deferred`: Ctrl-C raises at once (for waits that never reach a `check`,
    such as waiting on a Dask cluster)."""
    if not _state["active"]:
        yield
        return
    check()
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def quiet_exit() -> None:
    """After a Ctrl-C the command has said in one line what happened: nothing more on
    stderr as Python exits.  Worker pools stopped mid-way leave threads and pipes behind,
    and Python 3.11 can report a race among them at exit ("Exception ignored ... Bad file
    descriptor" from concurrent.futures).  `GAITOPT_DEBUG=1` keeps such reports."""
    if not os.environ.get("GAITOPT_DEBUG"):
        sys.unraisablehook = lambda unraisable: None
