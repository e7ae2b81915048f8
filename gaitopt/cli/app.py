"""The `gaitopt` command's parser and its one exit-status contract; one module per
command group (gait, branches, amputee, ...), each adding its own subcommands
(docs/reference/commands.md).

Exit status, for every command: 0 success; 1 no solution or a numerical failure
(with the solver's status), or an output the system could not write (a full
disk); 2 bad input or usage; 130 interrupted by Ctrl-C, 143 by SIGTERM (with what was
kept and where).  Every failure is one line on stderr, never a traceback (set
GAITOPT_DEBUG=1 to see the traceback of an internal error).
"""

from __future__ import annotations

import argparse
import errno
import importlib
import os
import re
import sys

from gaitopt import __version__
from gaitopt.base import interrupts
from gaitopt.base.files import OutputError
from gaitopt.cli import LATE_INTERRUPT
from gaitopt.cli.common import Failure, Interrupted, UsageError
from gaitopt.model.anthropometry import AnthropometryError
from gaitopt.model.keys import ProblemError
from gaitopt.periodic.settings import GaitError, NoGaitError
from gaitopt.prosthesis.gait_data import TrialError

GROUPS = {
    "gait": ("check", "describe", "keys", "simulate", "solve"),
    "animate": ("animate",),
    "branches": ("continue", "orbit-diagram"),
    "curves": ("continue2",),
    "amputee": ("symmetrize",),
    "powered": ("optimize",),
    "prosthesis": ("rollover", "fit-foot"),
    "batch": ("sweep", "sweep-report", "sweep-export", "basin"),
    "studies": ("figures-ch3", "figures-ch4", "figures-ch5", "critical-values", "stability-regions", "powered-study", "pivot-study", "reference",
                "bench"),
}
"""The command groups (modules of gaitopt.cli), in the order `gaitopt --help` lists them, and
their commands.  A command imports only its own group (a cold `gaitopt solve` does not
import the symmetry, continuation, sweep and figure modules); a test keeps this table
equal to what the groups register."""

BAD_INPUT = (ProblemError, UsageError, GaitError, TrialError, OutputError, AnthropometryError)


class Parser(argparse.ArgumentParser):
    """argparse with its usage errors in one line (exit 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command, or of `command` alone (when it is one)."""
    parser = Parser(prog="gaitopt", description="Bipedal walking with rolling feet and unequal legs: the gait "
                    "a walker settles into, its stability, and the prosthetic foot that makes it symmetric.")
    parser.add_argument("--version", action="version", version=f"gaitopt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    # `reference` documents every command, so it needs them all; `--version` alone needs none.
    if command == VERSION_ONLY:
        groups = []
    else:
        groups = ([name for name, commands in GROUPS.items() if command in commands] if command != "reference"
                  else []) or list(GROUPS)
    for name in groups:
        importlib.import_module(f"gaitopt.cli.{name}").register(sub)
    parser.set_defaults(parser=parser)     # `gaitopt reference` documents this parser
    return parser


VERSION_ONLY = "--version"
"""`command_of` a command line that asks for the version only (no command group is imported)."""


def command_of(argv: list[str]) -> str | None:
    """The command word of a command line (its first word that is not an option), or
    `VERSION_ONLY` for `gaitopt --version`."""
    word = next((word for word in argv if not word.startswith("-")), None)
    return VERSION_ONLY if word is None and "--version" in argv and "--help" not in argv and "-h" not in argv \
        else word


def join_negative_values(argv: list[str]) -> list[str]:
    """Let '--state -0.27,0.27,1.09,0.38' (or '--span -1,0.5') through: argparse would take a
    comma-separated value that starts with a minus sign for an option (four separate
    numbers, '--state -0.27 0.27 1.09 0.38', need no help)."""
    joined, i = [], 0
    while i < len(argv):
        if (argv[i].startswith("--") and "=" not in argv[i] and i + 1 < len(argv) and "," in argv[i + 1]
                and re.match(r"-\.?\d", argv[i + 1])):
            option, value, i = argv[i], argv[i + 1], i + 2
            while value.endswith(",") and i < len(argv):   # typed with spaces: '-0.27, 0.27, 1.09, 0.38'
                value, i = value + argv[i], i + 1
            joined.append(f"{option}={value}")
        else:
            joined.append(argv[i])
            i += 1
    return joined


def _error(message: str) -> None:
    """One line on stderr (a multi-line message, e.g. CasADi's, keeps its last line)."""
    lines = [line.strip() for line in str(message).splitlines() if line.strip()]
    print(f"gaitopt: error: {lines[-1] if len(lines) > 1 else (lines or [''])[0]}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    try:
        # The parser imports the command's group (CasADi, ...): a Ctrl-C there stops it too.
        with interrupts.deferred():
            argv = join_negative_values(sys.argv[1:] if argv is None else argv)
            args, extras = build_parser(command_of(argv)).parse_known_args(argv)
            if extras:   # named by the command's own help, where its options are
                Parser(prog=f"gaitopt {args.command}").error(f"unrecognized arguments: {' '.join(extras)}")
            if sys.stdout is None:   # started with stdout closed (`>&-`): print() would drop every line
                _error("the standard output is closed: nothing could be printed (redirect it to a file or "
                       "/dev/null instead)")
                return 1
            return args.run(args)
    except SystemExit as stop:     # argparse: --help, --version (0) and usage errors (2)
        return stop.code if isinstance(stop.code, int) else 2
    except BAD_INPUT as error:
        _error(str(error))
        return 2
    except (Failure, NoGaitError) as error:
        _error(str(error))
        return 1
    except Interrupted as stop:
        print(f"gaitopt: {interrupts.interrupted_words()}; {stop}", file=sys.stderr)
        return interrupts.exit_status()
    except interrupts.LateInterrupt:
        print(LATE_INTERRUPT.format(interrupted=interrupts.interrupted_words()), file=sys.stderr)
        return interrupts.exit_status()
    except KeyboardInterrupt:
        print(f"gaitopt: {interrupts.interrupted_words()}; nothing was written", file=sys.stderr)
        return interrupts.exit_status()
    except BrokenPipeError:        # the reader of our output went away (e.g. `| head`)
        _quiet_stdout()
        return 0
    except OSError as error:   # e.g. a full disk under a file or under the printed output (stdout)
        full = error.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
        where = f"{error.filename}: " if error.filename else ("writing the output: " if full else "")
        _error(f"{where}{error.strerror or error}")
        return 1
    except Exception as error:     # a bug: still one line, unless a developer asks for more
        if os.environ.get("GAITOPT_DEBUG"):
            raise
        _error(f"internal error, please report it: {type(error).__name__}: {error} "
               "(GAITOPT_DEBUG=1 shows the traceback)")
        return 1


def _quiet_stdout() -> None:
    """After a broken pipe, point stdout at /dev/null so that Python's exit flush is silent."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())
