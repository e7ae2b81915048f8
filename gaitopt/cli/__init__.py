"""The `gaitopt` command (the parser and the commands: `gaitopt.cli.app`).

Exit status, for every command: 0 success; 1 no solution or a numerical failure
(with the solver's status); 2 bad input or usage; 130 interrupted (with what was
kept and where).  Every failure is one line on stderr, never a traceback (set
GAITOPT_DEBUG=1 to see the traceback of an internal error).
"""

from __future__ import annotations

import signal
import sys
import threading


def main(argv: list[str] | None = None) -> int:
    """Run the `gaitopt` command.  The commands (and CasADi, NumPy, ...) are imported
    here rather than at the top so that Ctrl-C while they load is answered too.  While
    they load, Ctrl-C only sets a flag: a library's import that catches every exception
    would otherwise swallow the KeyboardInterrupt and the command would run on."""
    pending = []
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, lambda signum, frame: pending.append(signum)) if main_thread else None
    try:
        from gaitopt.cli.app import main as run
    except KeyboardInterrupt:
        pending.append(signal.SIGINT)
    finally:
        if main_thread:
            signal.signal(signal.SIGINT, previous)
    if pending:
        print("gaitopt: interrupted; nothing was written", file=sys.stderr)
        return 130
    return run(argv)


if __name__ == "__main__":
    sys.exit(main())
