"""Output files: checked before any work, written atomically, nothing left behind
(docs/architecture.md).

Every file gaitopt writes (tables, figures, foot tables, sweep batches) goes
through `atomic_path`: the content is written to a temporary file in the target's
own folder and renamed onto the target only when complete (atomic on POSIX), and
the temporary file is removed if writing fails or is interrupted.  So a reader
never sees half a file and a failed run leaves no `.tmp` behind.

`check_output` runs before a computation: it refuses a path whose suffix the
writer cannot produce, a path that is a folder, and a folder that cannot be
written (tested by creating and removing a probe file there, since permission
bits do not tell for every user or file system).
"""

from __future__ import annotations

import contextlib
import errno
import os
import tempfile
from pathlib import Path

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
"""Figure formats, chosen by the file's suffix (matplotlib's writers)."""


class OutputError(ValueError):
    """An output path that cannot be written; the message names it and says why."""


def _existing_folder(path: Path) -> Path:
    """The nearest existing ancestor of `path` (the folder a write would start in)."""
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return folder


WRITE_FAILURES = {
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.EROFS: "a read-only file system",
    errno.ENOSPC: "no space left on the device",
    getattr(errno, "EDQUOT", errno.ENOSPC): "no space left on the device",     # a quota (not on every system)
}
"""Why a folder takes no files, in words, by the error creating one there; any other error
(e.g. /proc's 'No such file or directory', which reads as if the folder were missing):
not a writable folder."""


def _probe(folder: Path, what: str) -> None:
    if not folder.is_dir():
        raise OutputError(f"{what}: '{folder}' is not a folder")
    try:
        handle, probe = tempfile.mkstemp(prefix=".gaitopt-probe-", dir=folder)
    except OSError as error:
        why = WRITE_FAILURES.get(error.errno, "not a writable folder")
        raise OutputError(f"{what}: cannot create files in '{folder}': {why}") from None
    os.close(handle)
    os.unlink(probe)


def _nameable(path: Path, what: str) -> None:
    """An OutputError for a path the system cannot even look up (a name too long, say)."""
    try:
        os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        pass
    except OSError as error:
        raise OutputError(f"{what}: {error.strerror or error}") from None


def check_output(path, suffixes: tuple[str, ...] | None = None, what: str | None = None) -> Path:
    """`path` as a Path if a file can be written there (its folder exists and takes
    files, the suffix is one the writer knows), else an OutputError naming it."""
    if not str(path).strip():
        raise OutputError(f"{(what or 'the output file').strip()}: an empty path; name a file")
    path = Path(path)
    what = what or str(path)
    _nameable(path, what)
    if path.is_symlink():   # the file written is the link's target: its folder must take it
        try:
            target = path.resolve(strict=False)
        except (RuntimeError, OSError):   # Python 3.11-3.12: RuntimeError; 3.13: OSError
            raise OutputError(f"{what}: '{path}' is a loop of symbolic links; name a file") from None
        if target != path:
            check_output(target, None, what)
    if path.is_dir():
        raise OutputError(f"{what}: '{path}' is a folder, not a file")
    if path.exists() and not path.is_file():
        raise OutputError(f"{what}: '{path}' is {NOT_A_FILE}")
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise OutputError(f"{what}: the suffix '{path.suffix}' is not one gaitopt writes here; allowed: "
                          + ", ".join(suffixes))
    folder = path.parent
    if not folder.exists():
        existing = _existing_folder(path)
        if existing.is_dir():
            raise OutputError(f"{what}: there is no folder '{folder}' (create it first)")
        folder = existing
    _probe(folder, what)
    return path


FILE_SUFFIXES = {".png", ".pdf", ".svg", ".jpg", ".gif", ".mp4", ".csv", ".json", ".toml", ".txt", ".md"}
"""Suffixes of the files gaitopt writes: a new output folder named so is a mistaken file name."""


def check_output_folder(path, what: str | None = None) -> Path:
    """`path` as a Path if it is, or can be made (with its missing parents), a folder
    gaitopt can write in."""
    if not str(path).strip():
        raise OutputError(f"{(what or 'the output folder').strip()}: an empty path; name a folder ('.' for "
                          "this one)")
    path = Path(path)
    what = what or str(path)
    _nameable(path, what)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{what}: '{path}' exists and is not a folder")
    if not path.exists() and path.suffix.lower() in FILE_SUFFIXES:
        raise OutputError(f"{what}: '{path}' is named like a {path.suffix} file; the output is a folder that "
                          "several files are written into: name a folder")
    _probe(path if path.is_dir() else _existing_folder(path / "x"), what)
    return path


NOT_A_FILE = "not a regular file (a device, pipe or socket): name a file"
"""Why an output path that exists as something else is refused: a file written beside it
and renamed onto it would take its place (/dev/full made a regular file)."""


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path` (same suffix); on success it is renamed onto
    `path`, on any failure or interruption removed.  A `path` that is a symbolic link is
    written through: the file it points to is replaced, the link stays."""
    path = Path(path)
    suffix = path.suffix   # the name asked for decides the format, not a link's target's
    if path.is_symlink():
        try:
            path = path.resolve()
        except (RuntimeError, OSError):
            raise OutputError(f"{path}: a loop of symbolic links; name a file") from None
    if path.is_dir():   # os.replace would fail only after the work, with IsADirectoryError
        raise OutputError(f"{path}: '{path}' is a folder, not a file; name a file in it")
    if path.exists() and not path.is_file():   # os.replace would put a file in a device's place
        raise OutputError(f"{path}: '{path}' is {NOT_A_FILE}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # Hidden, with the output's suffix last (writers that go by the suffix see the right one).
        handle, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=suffix, dir=path.parent)
    except OSError as error:   # a folder that cannot be made or written (a file in the way, /proc, ...)
        check_output(path)      # its words for the common cases
        raise OutputError(f"{path}: cannot write a file there ({error.strerror or error})") from None
    os.close(handle)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())   # mkstemp's 0600 is not what the user's umask gives
        os.replace(tmp, path)
    except BaseException as error:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        # Name the file asked for, not the temporary one (a full disk's error names no file at all).
        if isinstance(error, OSError) and error.filename in (tmp, None):
            raise type(error)(error.errno, error.strerror, str(path)) from None
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path, text: str) -> Path:
    """Write a text file atomically (`atomic_path`)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path
