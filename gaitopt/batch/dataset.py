"""The sweep's results on disk: a Parquet dataset of one file per finished
batch, written atomically; reading it back, the keys already done, and corrupt
files set aside (docs/theory/sweeps.md).

The files are read one by one rather than as one `pyarrow.dataset`: a truncated
batch must be named and set aside while the others are read, and a retried point's
newer row must win over its older one, which a dataset read as one table does not
say."""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

from gaitopt.base.files import atomic_path


@dataclass(frozen=True)
class Dataset:
    """The finished batches of a sweep's output folder: their rows (one per point key:
    a converged row wins over a failed one, else the newest file's) and the batch files
    that could not be read (truncated or not Parquet)."""

    rows: tuple[dict, ...]
    corrupt: tuple[Path, ...]

    def keys(self, failed: bool = True) -> set[str]:
        """The keys of the rows (without the failed ones, with `failed` False)."""
        return {r["key"] for r in self.rows if failed or r.get("status") == "converged"}


def batch_files(out: Path) -> list[Path]:
    """The dataset's batch files, oldest first (a retried point's newer row supersedes the older)."""
    return sorted(Path(out).glob("batch-*.parquet"), key=lambda p: (p.stat().st_mtime_ns, p.name))


def read_dataset_files(out: Path, columns=None) -> Dataset:
    """Read every finished batch file of `out` (module docstring); see `Dataset`."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    by_key: dict[str, dict] = {}
    corrupt = []
    for path in batch_files(out):
        try:
            rows = pq.read_table(path, columns=columns).to_pylist()
        except (OSError, pa.ArrowException, ValueError):
            corrupt.append(path)
            continue
        for row in rows:
            old = by_key.get(row["key"])
            if old is None or row.get("status") == "converged" or old.get("status") != "converged":
                by_key[row["key"]] = row
    places = point_order(out)
    if places and (columns is None or "point" in columns):
        for key, row in by_key.items():
            row["point"] = places.get(key, row.get("point"))
    return Dataset(tuple(by_key.values()), tuple(corrupt))


POINT_ORDER = ".points.json"
"""The keys of the sweep's points in their order, as of its last run: a row computed
before the sweep file changed (a value added to a [[vary]] list) takes its place now
(an outside trial exported two rows of point 2 and none of 6)."""


def write_point_order(out: Path, keys) -> None:
    """Record the sweep's point keys in their order (`POINT_ORDER`)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / POINT_ORDER) as tmp:
        Path(tmp).write_text(json.dumps({"keys": list(keys)}))


def point_order(out: Path) -> dict[str, int]:
    """{key: place} from `POINT_ORDER` ({} where there is none, or it cannot be read)."""
    try:
        keys = json.loads((Path(out) / POINT_ORDER).read_text())["keys"]
    except (OSError, ValueError, KeyError, TypeError):
        return {}
    return {key: place for place, key in enumerate(keys)} if isinstance(keys, list) else {}


def done_keys(out: Path) -> set[str]:
    """Keys of the rows already in the dataset (readable finished batch files only)."""
    return read_dataset_files(out, columns=["key"]).keys()


def write_batch(out: Path, rows: list[dict]) -> Path:
    """One finished batch as a Parquet file, written under a temporary name and renamed."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = hashlib.sha256("".join(sorted(r["key"] for r in rows)).encode()).hexdigest()[:16]
    path = out / f"batch-{name}.parquet"
    columns = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    table = pa.table({c: [row.get(c) for row in rows] for c in columns})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return path


def read_dataset(out: Path) -> list[dict]:
    """Every row of the dataset (readable finished batches; one row per point)."""
    return list(read_dataset_files(out).rows)


def set_aside(paths) -> list[Path]:
    """Rename unreadable batch files out of the dataset (`.corrupt-<name>`): their
    points are then computed again.  Returns the new paths."""
    moved = []
    for path in paths:
        target = path.with_name(f".corrupt-{path.name}")
        os.replace(path, target)
        moved.append(target)
    return moved


def export_rows(rows) -> list[dict]:
    """A sweep's rows as a table for users (`gaitopt sweep-export`): in the sweep's point
    order (column `point`; rows of a dataset written before it came, by point key, last),
    the multipliers' JSON lists as columns multiplier_<i>_re and multiplier_<i>_im (as in
    a branch's table); each row keeps the versions that computed it."""
    def order(row):
        index = row.get("point")
        return (index is None, index if index is not None else 0, row["key"])

    out = []
    for row in sorted(rows, key=order):
        row = dict(row)
        parts = {part: row.pop(f"multipliers_{part}", None) for part in ("re", "im")}
        expanded = {}
        for part, text in parts.items():
            for i, value in enumerate(json.loads(text) if text else [], 1):
                expanded[f"multiplier_{i}_{part}"] = value
        count = len(expanded) // 2
        ordered = {f"multiplier_{i}_{part}": expanded.get(f"multiplier_{i}_{part}")
                   for i in range(1, count + 1) for part in ("re", "im")}
        versions = {k: row.pop(k) for k in list(row) if k.endswith("_version")}
        out.append({**row, **ordered, **versions})
    return out
