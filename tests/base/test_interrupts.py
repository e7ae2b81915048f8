"""Ctrl-C and SIGTERM at safe points (gaitopt.base.interrupts): a signal while worker
processes start is held for this process, and the workers ignore Ctrl-C."""

import os
import signal
import subprocess
import sys

import pytest

from gaitopt.base import interrupts

HELD = """
import multiprocessing, os, signal
from gaitopt.base import interrupts

def child(queue):
    queue.put(signal.getsignal(signal.SIGINT) is signal.SIG_IGN)

if __name__ == "__main__":
    context = multiprocessing.get_context("spawn")
    queue = context.Queue()
    try:
        with interrupts.deferred():
            with interrupts.ignored_by_new_processes():
                worker = context.Process(target=child, args=(queue,))
                worker.start()
                os.kill(os.getpid(), signal.SIGINT)
                held = not interrupts.pending()
                ignored = queue.get(timeout=60)
                worker.join(timeout=60)
            print(held, ignored, interrupts.pending())
    except interrupts.LateInterrupt:
        print("late interrupt", interrupts.exit_status())
"""


def test_a_ctrl_c_while_workers_start_is_held_and_they_ignore_it(tmp_path):
    """An outside trial: a Ctrl-C in the 1.5 s of a sweep's cluster start was lost (SIGINT
    was ignored then, and multiprocessing's resource tracker, started with the first worker,
    unblocks SIGINT behind its own start) and the whole sweep ran.  In a process of one
    thread, as the `gaitopt` command's is then (a test process has others)."""
    script = tmp_path / "held.py"
    script.write_text(HELD)
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert run.stdout.split("\n")[:2] == ["True True True", "late interrupt 130"], run.stdout + run.stderr


def test_sigterm_is_taken_as_ctrl_c_with_its_own_status():
    with pytest.raises(interrupts.LateInterrupt), interrupts.deferred():
        os.kill(os.getpid(), signal.SIGTERM)
        assert interrupts.pending()
    assert interrupts.exit_status() == 143 and interrupts.interrupted_words() == "interrupted by SIGTERM"
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
