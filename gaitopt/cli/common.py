"""What every command shares: the exit-status contract, option types, checked outputs,
problem loading with its warnings, progress bars (docs/reference/commands.md).

Exit status: 0 success; 1 no solution or a numerical failure (`Failure`, with the
solver's status); 2 bad input or usage (`UsageError` and the library's input
errors); 130 interrupted (`Interrupted` says what was kept and where).  Every
failure is one line on stderr.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from gaitopt.base.files import (
    FIGURE_SUFFIXES,
    OutputError,
    check_output,
    check_output_folder,
)
from gaitopt.model.key_paths import parse_override
from gaitopt.model.problem import Problem, load

STATE_CONVENTION = ("post-impact state (theta_stance, theta_swing, omega_stance, omega_swing): "
                    "leg angles in rad from the slope normal, positive in the walking direction; "
                    "rates in rad/s")


class UsageError(Exception):
    """A command-line option that cannot be accepted (exit 2)."""


class Failure(Exception):
    """No solution, or a numerical failure, explained (exit 1)."""


class Interrupted(Exception):
    """Ctrl-C, after the command kept what it could; the message says what and where (exit 130)."""


# ---------------------------------------------------------------------------
# Option types: argparse names the option as the user typed it in its message
# ---------------------------------------------------------------------------

def integer(minimum: int, maximum: int | None = None):
    """An argparse type: an integer >= minimum (and <= maximum)."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not an integer") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} must be >= {minimum}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"{value} must be <= {maximum}")
        return value
    parse.__name__ = f"integer >= {minimum}"
    return parse


def number(low: float | None = None, high: float | None = None, low_open: bool = False,
           high_open: bool = False):
    """An argparse type: a finite number within the bounds given."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text} is not a finite number")
        if low is not None and (value < low or (low_open and value == low)):
            raise argparse.ArgumentTypeError(f"{text} must be {'>' if low_open else '>='} {low:g}")
        if high is not None and (value > high or (high_open and value == high)):
            raise argparse.ArgumentTypeError(f"{text} must be {'<' if high_open else '<='} {high:g}")
        return value
    parse.__name__ = "number"
    return parse


POSITIVE = number(0, low_open=True)


# ---------------------------------------------------------------------------
# Inputs and outputs
# ---------------------------------------------------------------------------

def add_problem(parser) -> None:
    """The problem argument and --set, shared by the commands that take a walker."""
    parser.add_argument("problem", help="problem file (TOML), or a shipped problem's name (e.g. goswami)")
    parser.add_argument("--set", action="append", metavar="KEY=VALUE",
                        help="override a problem key, e.g. slope_deg=4 or leg.foot.gain=1.2 (repeatable)")


def load_problem(args, warn: bool = True) -> Problem:
    """The problem of `args`, validated; its plausibility warnings on stderr."""
    overrides = {}
    for text in args.set or []:
        key, value = parse_override(text)
        overrides[key] = value
    problem = load(args.problem, overrides)
    if warn:
        for line in problem.warnings():
            print(f"gaitopt: warning: {line}", file=sys.stderr)
    return problem


def output_file(path: str | None, option: str, suffixes: tuple[str, ...] | None) -> Path | None:
    """An output file option, checked before any work (None if not given)."""
    if path is None:
        return None
    try:
        return check_output(path, suffixes, what=f"{option} {path}")
    except OutputError as error:
        raise UsageError(str(error)) from None


def figure_file(path: str | None, option: str = "--plot") -> Path | None:
    """A figure output (PNG, PDF or SVG by its suffix), checked before any work."""
    return output_file(path, option, FIGURE_SUFFIXES)


def output_folder(path: str, option: str = "--out") -> Path:
    try:
        return check_output_folder(path, what=f"{option} {path}")
    except OutputError as error:
        raise UsageError(str(error)) from None


MAX_PERIOD = 64
"""--period: the longest gait a command solves (a K-step shooting system grows with K;
the attractor search looks up to 32)."""

MAX_RATE = 100.0
"""--state rates are refused beyond this many times the walker's pendulum rate sqrt(g / L)."""


def parse_state(given: list[str] | str | None, problem: Problem | None = None):
    """--state: four finite numbers (four arguments, or one with commas), the leg angles
    within +-pi/2 and (with `problem`) the rates within `MAX_RATE` pendulum rates."""
    if given is None:
        return None
    text = " ".join(given) if isinstance(given, list) else given     # as typed, for the messages
    try:
        values = [float(v) for v in ",".join(text.split()).split(",")]
    except ValueError:
        raise UsageError(f"--state '{text}': expected four numbers theta_stance theta_swing omega_stance "
                         "omega_swing (separated by spaces or commas)") from None
    if len(values) != 4:
        raise UsageError(f"--state '{text}': expected four numbers, got {len(values)}")
    if not all(math.isfinite(v) for v in values):
        raise UsageError(f"--state '{text}': the state must be finite")
    if abs(values[0]) >= math.pi / 2 or abs(values[1]) > math.pi:
        raise UsageError(f"--state '{text}': the stance leg angle must lie within +-pi/2 rad of the slope normal "
                         "and the swing leg angle within +-pi")
    if problem is not None:
        unit = math.sqrt(problem.gravity / min(leg.length for leg in problem.legs))
        if max(abs(v) for v in values[2:]) > MAX_RATE * unit:
            raise UsageError(f"--state '{text}': rates beyond {MAX_RATE:g} x the walker's pendulum rate "
                             f"sqrt(g / L) = {unit:.4g} rad/s are outside what the model walks")
    return values


def strict(value):
    """`value` with every non-finite number as null and numpy numbers as Python ones:
    JSON that every reader accepts (NaN and Infinity are not JSON)."""
    if isinstance(value, dict):
        return {k: strict(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):   # numpy scalars
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def print_json(result: dict) -> None:
    """A result as one JSON object on stdout, with the versions that made it."""
    import json

    from gaitopt.base.tables import versions

    print(json.dumps(strict({**result, "versions": versions()}), indent=1, allow_nan=False))


def add_max_steps(parser, what: str) -> None:
    """--max-steps: how far the walk from the default start is followed."""
    from gaitopt.periodic.attractor import AttractorSettings

    parser.add_argument("--max-steps", type=integer(1), default=AttractorSettings().max_steps, metavar="N",
                        help=f"simulate at most N steps from the default start to {what}")


BAR_DELAY = 1.0
"""Seconds of work before a progress bar appears: a quick command shows none."""


def add_quiet(parser) -> None:
    """--quiet: no progress bar (bars are drawn on stderr, and only when it is a terminal)."""
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr (a bar is drawn "
                        "only when stderr is a terminal)")


def progress_bar(enabled: bool = True, **options):
    """A tqdm bar on a terminal (shown only if the work lasts over `BAR_DELAY`); None when
    stderr is not a terminal or `enabled` is false."""
    if not (enabled and sys.stderr.isatty()):
        return None
    from tqdm import tqdm

    return tqdm(file=sys.stderr, dynamic_ncols=True, delay=BAR_DELAY, **options)


def task_progress(enabled: bool = True, total: int | None = None, unit: str = " parts", desc: str | None = None):
    """(callback(what=None), close()): a bar that advances by one per call of the callback
    and shows `what` (the part just done); the callback is None when no bar is drawn, so
    that a library function's `progress=None` costs nothing."""
    bar = progress_bar(enabled, total=total, unit=unit, desc=desc)
    if bar is None:
        return None, (lambda: None)

    def update(what: str | None = None) -> None:
        if what:
            bar.set_postfix_str(str(what), refresh=False)
        bar.update(1)
    return update, bar.close


def walk_progress(enabled: bool = True):
    """(callback(steps), close()) showing the walk from the default start as it grows."""
    bar = progress_bar(enabled, unit=" steps", desc="walking from the default start")
    if bar is None:
        return None, (lambda: None)

    def update(steps: int) -> None:
        bar.n = steps
        bar.refresh()
    return update, bar.close


def counted(n: int, noun: str) -> str:
    """'1 step', '3 steps'."""
    return f"{n} {noun}" + ("" if n == 1 else "s")

