"""Result tables: CSV written atomically, with the versions that made them.

Every CSV gaitopt writes carries the versions of gaitopt and CasADi in columns of
every row (`gaitopt_version`, `casadi_version`), as every JSON result carries them
under "versions", so that a number can be traced to the code that produced it.
"""

from __future__ import annotations

import csv
from pathlib import Path

from . import __version__


def versions() -> dict:
    """Versions recorded in every result gaitopt writes."""
    import casadi

    return {"gaitopt": __version__, "casadi": casadi.__version__}


def write_csv(path, rows: list[dict], columns=None) -> Path:
    """Rows to `path` (temporary file, then renamed), with the version columns; the
    columns are `columns` (extra keys ignored) or every key in order of appearance."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    stamp = {f"{name}_version": value for name, value in versions().items()}
    if columns is None:
        columns = list(dict.fromkeys(k for row in rows for k in row))
    columns = list(columns) + [k for k in stamp if k not in columns]
    tmp = path.with_suffix(path.suffix + ".tmp")
    with tmp.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows({**row, **stamp} for row in rows)
    tmp.replace(path)
    return path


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
