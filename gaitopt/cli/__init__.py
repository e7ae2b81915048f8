"""The `gaitopt` command (the parser and the commands: `gaitopt.cli.app`).

Exit status, for every command: 0 success; 1 no solution or a numerical failure
(with the solver's status), or an output the system could not write (a full
disk); 2 bad input or usage; 130 interrupted by Ctrl-C, 143 by SIGTERM (with what was
kept and where).  Every failure is one line on stderr, never a traceback (set
GAITOPT_DEBUG=1 to see the traceback of an internal error).
"""

from __future__ import annotations

import signal
import sys
import threading

from gaitopt.base import interrupts
from gaitopt.base.threads import one_blas_thread


def main(argv: list[str] | None = None, *, exiting: bool = False) -> int:
    """Run the `gaitopt` command (`run_command`); after a Ctrl-C, quietly to the end.
    `exiting`: the process ends with the command (`console`)."""
    code = run_command(argv, exiting)
    if code in INTERRUPTED:
        interrupts.quiet_exit()
    return code


def console() -> int:
    """The `gaitopt` console script and `python -m gaitopt`: `main`, after which a Ctrl-C is
    ignored while Python exits.  Python's finalisation resets a handled SIGINT to the
    system default, so a Ctrl-C in its last milliseconds killed the process silently
    (status 130, with the output complete; found by a new user's trial)."""
    return main(exiting=True)


def run_command(argv: list[str] | None = None, exiting: bool = False) -> int:
    """Run the `gaitopt` command.  The commands (and CasADi, NumPy, ...) are imported
    here rather than at the top so that Ctrl-C while they load is answered too.  While
    they load, Ctrl-C only sets a flag: a library's import that catches every exception
    would otherwise swallow the KeyboardInterrupt and the command would run on.  The
    flag stays in place after the command's own handling (`interrupts.deferred`) ends,
    so that a Ctrl-C as the command finishes is answered too, not raised in the return."""
    pending = []
    main_thread = threading.current_thread() is threading.main_thread()
    previous = ({signum: signal.signal(signum, lambda signum, frame: pending.append(signum))
                 for signum in interrupts.SIGNALS} if main_thread else {})
    try:
        try:
            one_blas_thread()   # before NumPy loads (gaitopt.base.threads)
            from gaitopt.cli.app import main as run
        except KeyboardInterrupt:
            pending.append(signal.SIGINT)
        if pending:
            print(f"gaitopt: {interrupts.interrupted_words(pending[0])}; nothing was written", file=sys.stderr)
            return interrupts.exit_status(pending[0])
        code = run(argv)
        if pending and code not in INTERRUPTED:
            print(LATE_INTERRUPT.format(interrupted=interrupts.interrupted_words(pending[0])), file=sys.stderr)
            return interrupts.exit_status(pending[0])
        return code
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_IGN if exiting else handler)


INTERRUPTED = tuple(interrupts.exit_status(signum) for signum in interrupts.SIGNALS)
"""The exit statuses of a command stopped by Ctrl-C (130) or SIGTERM (143)."""


LATE_INTERRUPT = "gaitopt: {interrupted} as the command finished; what it printed and wrote is complete"
"""The line for a Ctrl-C that came after the work was done (exit 130)."""


if __name__ == "__main__":
    sys.exit(console())
