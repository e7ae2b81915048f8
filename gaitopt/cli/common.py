"""What every command shares: the exit-status contract, option types, checked outputs,
problem loading with its warnings, progress bars (docs/reference/commands.md).

Exit status: 0 success; 1 no solution or a numerical failure (`Failure`, with the
solver's status), or an output the system could not write (an OSError: a full
disk); 2 bad input or usage (`UsageError` and the library's input
errors); 130 interrupted by Ctrl-C, 143 by SIGTERM (`Interrupted` says what was kept and where).  Every
failure is one line on stderr.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import threading
import time
from pathlib import Path

from gaitopt.base.files import (
    FIGURE_SUFFIXES,
    OutputError,
    check_output,
    check_output_folder,
)
from gaitopt.model.key_paths import parse_override
from gaitopt.model.problem import Problem, load


class UsageError(Exception):
    """A command-line option that cannot be accepted (exit 2)."""


class Failure(Exception):
    """No solution, or a numerical failure, explained (exit 1)."""


class Interrupted(Exception):
    """Ctrl-C, after the command kept what it could; the message says what and where (exit 130; 143 after SIGTERM)."""


# ---------------------------------------------------------------------------
# Option types: argparse names the option as the user typed it in its message
# ---------------------------------------------------------------------------

def points_kept(paths, printed_json: bool, unsaved: str) -> Interrupted:
    """Ctrl-C in a continuation: where the points computed so far are (the files written,
    the JSON printed; a figure only draws them), or `unsaved` and how to keep them next time."""
    given = [Path(p) for p in paths if p]
    data = [str(p) for p in given if p.suffix.lower() not in FIGURE_SUFFIXES] + (
        ["the JSON above"] if printed_json else [])
    figures = [str(p) for p in given if p.suffix.lower() in FIGURE_SUFFIXES]
    drawn = f" (drawn in {' and '.join(figures)})" if figures else ""
    if data:
        return Interrupted("the points computed so far are in " + " and ".join(data) + drawn)
    return Interrupted(unsaved + drawn + " (give --csv FILE or --json to keep them)")


def folder_snapshot(folder: Path) -> dict[Path, int]:
    """The files under `folder` with their modification times (ns), for `written_since`."""
    if not folder.is_dir():
        return {}
    return {path: path.stat().st_mtime_ns for path in folder.rglob("*") if path.is_file()}


def written_since(folder: Path, before: dict[Path, int]) -> Interrupted:
    """Ctrl-C in a figure set: the files of `folder` written since `before`, or that
    nothing was."""
    now = folder_snapshot(folder)
    written = sorted(str(path.relative_to(folder)) for path, mtime in now.items() if before.get(path) != mtime)
    if not written:
        return Interrupted(f"nothing was written to {folder}")
    shown = ", ".join(written[:8]) + (f" and {len(written) - 8} more" if len(written) > 8 else "")
    return Interrupted(f"kept in {folder}: {shown} (the parts not finished were not written)")


def integer(minimum: int, maximum: int | None = None):
    """An argparse type: an integer >= minimum (and <= maximum)."""
    def parse(text: str) -> int:
        if not re.fullmatch(r"[+-]?[0-9]+", text.strip()):   # int() also takes '1_0' and other scripts' digits
            raise argparse.ArgumentTypeError(f"'{text}' is not an integer")
        value = int(text)
        if value < minimum:
            raise argparse.ArgumentTypeError(f"{value} must be >= {minimum}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"{value} must be <= {maximum}")
        return value
    parse.__name__ = f"integer >= {minimum}"
    return parse


NUMBER = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?|[+-]?(inf|infinity|nan)", re.IGNORECASE)
"""A number as the options take it (no digit separators: '1_0' is no 10 typed by mistake)."""


def number(low: float | None = None, high: float | None = None, low_open: bool = False,
           high_open: bool = False):
    """An argparse type: a finite number within the bounds given."""
    def parse(text: str) -> float:
        if not NUMBER.fullmatch(text.strip()):   # float() also takes '1_0'
            raise argparse.ArgumentTypeError(f"'{text}' is not a number")
        value = float(text)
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

def add_problem(parser, saved: bool = False) -> None:
    """The problem argument and --set, shared by the commands that take a walker (with
    `saved`, also a saved result's .json file)."""
    parser.add_argument("problem", help="problem file (TOML), or a shipped problem's name (e.g. goswami)"
                        + ("; or a saved gait or powered gait (.json: solve --json, optimize --save), drawn as "
                           "saved" if saved else ""))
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
        warn_about(problem)
    return problem


def warn_about(problem: Problem) -> Problem:
    """The problem's plausibility warnings on stderr (a leg in centimetres, ...)."""
    for line in problem.warnings():
        print(f"gaitopt: warning: {line}", file=sys.stderr)
    return problem


def unwalkable(contact, what: str, status: str = "") -> Failure | None:
    """The failure for a solved gait whose feet would lift off or slip (None if they hold
    or nothing was computed): `what` names the gait ("Goswami ...: the period-1 gait above"),
    `status` the solver's, if the line should say it."""
    if contact is None or contact.walkable:
        return None
    said = [f"solver status: {status}"] if status else []
    holds = (["the model holds the stance foot on the slope without slip, which this motion would need the ground "
              "to do"] if contact.lifts_off or contact.slips else [])
    if contact.trailing_foot_stays:
        holds.append("the model's heel strike lets the trailing foot leave the slope without an impulse")
    notes = "; ".join(said + holds)
    return Failure(f"{what} is no walk of the model: " + "; ".join(contact.violations())
                   + (f" ({notes})" if notes else ""))


def ground_contact_line(contact) -> str:
    """A solved gait's `ground_contact` in one line (solve, symmetrize)."""
    return (f"ground contact: least normal reaction {contact.least_normal_reaction:.4g} N "
            f"({contact.least_normal_reaction / contact.body_weight:.3g} of the body weight); friction needed "
            f"{contact.friction_needed:.4g} (heel strike {contact.impact_friction_needed:.4g}); heel-strike "
            f"impulse normal {contact.least_impact_normal:.4g} N s; trailing foot leaves at "
            f"{contact.least_trailing_lift_off:.3g} m/s"
            # A knee-less swing foot passing through the slope is followed (assumption A1), but
            # said: a new user's walker passed 10 mm below it, beyond the heel-strike gap.
            + (f"; the swing foot passes {-1000 * contact.swing_clearance:.3g} mm below the slope ahead of the "
               "stance foot (scuffing, which the model ignores: assumption A1)" if contact.swing_foot_touches else ""))


def distinct_files(*named: tuple[str, str | Path | None]) -> None:
    """Refuse two (option, path) pairs that name one file: an output written over another
    output or over an input would lose it (links followed; paths not given are skipped)."""
    seen: dict[str, str] = {}
    for option, path in named:
        if path is None:
            continue
        real = os.path.realpath(path)
        if real in seen:
            raise UsageError(f"{option} {path}: the same file as {seen[real]}; name another file")
        seen[real] = f"{option} {path}" if option else str(path)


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


MAX_RATE = 100.0
"""--state rates are refused beyond this many times the walker's pendulum rate sqrt(g / L)."""
MAX_START_DEPTH = 1e-3
"""--state is refused where its trailing (swing) foot starts deeper below the slope than this
part of the shortest leg's length (1 mm for a 1 m leg): a post-impact state has that foot
on the slope, and a state typed to a few digits misses it by far less."""


def parse_state(given: list[str] | str | None, problem: Problem | None = None):
    """--state: four finite numbers (four arguments, or one with commas), the leg angles
    within +-pi/2 and (with `problem`) the rates within `MAX_RATE` pendulum rates and the
    swing foot not below the slope (`MAX_START_DEPTH`)."""
    if given is None:
        return None
    text = " ".join(given) if isinstance(given, list) else given     # as typed, for the messages
    try:
        words = re.split(r"\s*,\s*|\s+", text.strip())
        if not all(NUMBER.fullmatch(word) for word in words):   # float() also takes '1_0' and 'nan'
            raise ValueError
        values = [float(v) for v in words]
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
        from gaitopt.hybrid.ground_contact import swing_foot_place

        # The pivot model's feet lie on the rolling feet's shapes (to micrometres).
        shapes = problem if problem.model.continuous else problem.rolling_limit()
        height, ahead = swing_foot_place(shapes, values, problem.first_stance)
        shortest = min(leg.length for leg in problem.legs)
        if -height > MAX_START_DEPTH * shortest:
            raise UsageError(f"--state '{text}': the swing foot starts {-1000 * height:.3g} mm below the slope; a "
                             "post-impact state has the trailing foot on the slope (its height there is 0)")
        if abs(height) <= MAX_START_DEPTH * shortest and ahead > 0:
            # The state at heel strike, before the impact: nothing would carry the leading foot
            # onto the slope again, and the walk falls at once.
            raise UsageError(f"--state '{text}': the swing foot is on the slope {100 * ahead:.3g} cm ahead of the "
                             "stance foot, as before a heel strike; a post-impact state has the trailing foot "
                             "on the slope behind it (solve --json gives one as state0)")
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

BAR_TICK = 1.0
"""Seconds between redraws of a bar's elapsed time while nothing finishes."""

BAR_FALLBACK_SIZE = (80, 24)
"""Columns and rows of a bar on a terminal that reports no size (0 x 0, e.g. under `script`)."""


def add_quiet(parser) -> None:
    """--quiet: no progress bar (bars are drawn on stderr, and only when it is a terminal)."""
    parser.add_argument("--quiet", action="store_true", help="no progress bar on stderr (a bar is drawn "
                        "only when stderr is a terminal)")


def _sized(columns, rows) -> tuple[int, int]:
    """A terminal's size, `BAR_FALLBACK_SIZE` where it reports none (0 or less)."""
    return (columns if columns and columns > 1 else BAR_FALLBACK_SIZE[0],
            rows if rows and rows > 1 else BAR_FALLBACK_SIZE[1])


def speed(rate: float | None, unit: str) -> str:
    """A bar's rate in words: '5.92 steps/s', or '1.39 s/stage' below one a second."""
    if not rate:
        return f"? {unit}/s"
    if rate >= 1:
        return f"{rate:.3g} {unit}/s"
    return f"{1 / rate:.3g} s/{unit.removesuffix('s')}"


_BAR_CLASS = []


def _bar_class():
    """tqdm with three things put right, made on first use (tqdm is imported only when a
    bar is drawn): a bar drawn by `refresh` (after setting `n`) is finished on `close`
    (tqdm's close leaves a line only `update` drew unfinished, so the next output was
    glued to it) and waits for `delay` too; the unit is spaced ('5.92 steps/s',
    '1.39 s/stage', not '1.39s/ stages'); a terminal of no size gets `BAR_FALLBACK_SIZE`
    (tqdm drew nothing but blank lines)."""
    if _BAR_CLASS:
        return _BAR_CLASS[0]
    from tqdm import tqdm

    class Bar(tqdm):
        def __init__(self, *args, **kwargs):
            self._drawing = threading.RLock()
            super().__init__(*args, **kwargs)
            if self.disable:
                return
            measure = self.dynamic_ncols
            if measure:
                self.dynamic_ncols = lambda fp: _sized(*measure(fp))
            self.ncols, self.nrows = _sized(self.ncols, self.nrows)
            # tqdm draws only when updated: a figure set's first part can take 40 s, so the
            # elapsed time is redrawn every BAR_TICK meanwhile
            threading.Thread(target=self._tick, daemon=True, name="progress-bar").start()

        def _tick(self):
            while not self.disable:
                time.sleep(BAR_TICK)
                self.refresh()

        def refresh(self, nolock=False, lock_args=None):
            with self._drawing:    # not while close() finishes the line
                start = getattr(self, "start_t", None)   # None while tqdm's __init__ draws a bar of no delay
                if self.disable or (start is not None and self._time() < start + self.delay):
                    return False       # not yet shown: a quick piece of work draws no bar
                shown = super().refresh(nolock, lock_args)
                self.last_print_t = self._time()     # what close() goes by to finish the line
                return shown

        def close(self):
            with self._drawing:
                super().close()

        @property
        def format_dict(self):
            values = super().format_dict
            if "ncols" not in values:       # a bar disabled from the start: tqdm's placeholder
                return values
            rate = values["rate"]
            if rate is None and values["elapsed"]:
                rate = (values["n"] - values["initial"]) / values["elapsed"]
            counted = self.total and values["n"] < self.total + 0.5
            lead = f"{values['prefix']}: " if values["prefix"] else ""
            values["bar_format"] = (
                "{l_bar}{bar}| {n_fmt}/{total_fmt} {unit} [{elapsed}<{remaining}, {speed}{postfix}]" if counted
                else lead + "{n_fmt} {unit} [{elapsed}, {speed}{postfix}]")
            values["speed"] = speed(rate, values["unit"])
            return values

    _BAR_CLASS.append(Bar)
    return Bar


def progress_bar(enabled: bool = True, **options):
    """A tqdm bar on a terminal (shown only if the work lasts over `BAR_DELAY`); None when
    stderr is not a terminal or `enabled` is false.  Close it (`close()`, or use it as a
    context manager) before printing results: its line is then finished."""
    if not (enabled and sys.stderr.isatty()):
        return None
    options["unit"] = str(options.get("unit", "parts")).strip()
    return _bar_class()(file=sys.stderr, dynamic_ncols=True, delay=BAR_DELAY, **options)


def task_progress(enabled: bool = True, total: int | None = None, unit: str = "parts", desc: str | None = None):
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
    """(callback(steps), close()) showing the walk from the default start as it grows;
    `callback.note(text)` shows what the solve does after the walk (its candidate search)."""
    bar = progress_bar(enabled, unit="steps", desc="walking from the default start")
    if bar is None:
        return None, (lambda: None)

    def update(steps: int) -> None:
        bar.update(steps - bar.n)

    def note(text: str) -> None:   # the walk is over: what follows takes the bar's name
        bar.set_description_str(text, refresh=False)
    update.note = note
    return update, bar.close


def counted(n: int, noun: str) -> str:
    """'1 step', '3 steps'."""
    return f"{n} {noun}" + ("" if n == 1 else "s")

