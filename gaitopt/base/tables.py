"""Result tables and saved results: CSV and JSON written atomically, with the
versions that made them (docs/problem-files.md).

Every CSV gaitopt writes carries the versions of gaitopt, CasADi and Ipopt in columns
of every row (`gaitopt_version`, `casadi_version`, `ipopt_version`), as every JSON
result carries them under "versions", so that a number can be traced to the code
that produced it.  A row that brings its own versions (a sweep's row, computed
earlier) keeps them.
"""

from __future__ import annotations

import csv
import functools
import json
import math
import re
import subprocess
import sys
from pathlib import Path

from gaitopt import __version__
from gaitopt.base.files import atomic_path

# CasADi's Python API does not expose the version of the Ipopt it loads; Ipopt's own
# banner does.  It is printed by the C library straight to file descriptor 1, so the
# probe runs in a child process and reads its output.
_IPOPT_PROBE = """
import casadi
x = casadi.SX.sym("x")
solver = casadi.nlpsol("probe", "ipopt", {"x": x, "f": x**2},
                       {"print_time": False, "ipopt.print_level": 5, "ipopt.max_iter": 0})
solver(x0=1)
"""


@functools.lru_cache(maxsize=1)
def ipopt_version() -> str:
    """Ipopt's version from its banner ("This is Ipopt version 3.14.19, ..."), or
    "unknown" when the probe cannot run."""
    try:
        run = subprocess.run([sys.executable, "-c", _IPOPT_PROBE], capture_output=True,
                             text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    found = re.search(r"Ipopt version (\S+?),", run.stdout)
    return found.group(1) if found else "unknown"


def versions() -> dict:
    """Versions recorded in every result gaitopt writes."""
    import casadi

    return {"gaitopt": __version__, "casadi": casadi.__version__, "ipopt": ipopt_version()}


def finite(value) -> bool:
    """A real, finite number (a CSV cell read back may be a string or empty)."""
    return isinstance(value, (int, float)) and math.isfinite(value)


def write_csv(path, rows: list[dict], columns=None) -> Path:
    """Rows to `path` (temporary file, then renamed), with the version columns; the
    columns are `columns` (extra keys ignored) or every key in order of appearance."""
    path = Path(path)
    stamp = {f"{name}_version": value for name, value in versions().items()}
    if columns is None:
        columns = list(dict.fromkeys(k for row in rows for k in row))
    columns = list(columns) + [k for k in stamp if k not in columns]
    with atomic_path(path) as tmp, tmp.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows({**stamp, **row} for row in rows)
    return path


def json_ready(value):
    """`value` with numpy numbers as Python ones and every non-finite number as null:
    JSON that every reader accepts (NaN and Infinity are not JSON)."""
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):   # numpy scalars
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_text(data: dict) -> str:
    """`data` as the text of one JSON object (indented, one final newline), with the
    versions under "versions" unless it has them: what every JSON result is written as,
    to a file or to stdout (so the two are the same bytes)."""
    return json.dumps(json_ready({**data, "versions": data.get("versions") or versions()}), indent=1,
                      allow_nan=False) + "\n"


def write_text(path, text: str) -> Path:
    """`text` in `path` (temporary file, then renamed)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path


def write_json(path, data: dict) -> Path:
    """`data` as one JSON object in `path` (`json_text`; temporary file, then renamed)."""
    return write_text(path, json_text(data))


def read_csv(path) -> list[dict]:
    """Rows with numbers and booleans converted back (the version columns dropped)."""
    def convert(value):
        for kind in (int, float):
            try:
                return kind(value)
            except ValueError:
                pass
        return {"True": True, "False": False}.get(value, value)

    with Path(path).open() as handle:
        return [{k: convert(v) for k, v in row.items() if not k.endswith("_version")}
                for row in csv.DictReader(handle)]


def format_cell(value) -> str:
    """A value as a report's table shows it: yes/no, six significant digits, text as is."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def markdown_table(rows: list[dict], columns: list[str]) -> str:
    """`rows` as a Markdown table of `columns` (a missing value is an empty cell)."""
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(format_cell(r.get(c, "")) for c in columns) + " |" for r in rows]
    return "\n".join(lines)

