"""Files shipped with gaitopt, found by name: the problem files (`problems/`, with the
feet, the materials catalogue and the sweeps) and the measured test trial
(docs/problem-files.md).

In a source checkout (or an editable install) they are the repository's folders; a
regular `pip install .` installs them as package data beside the modules
(`gaitopt/problems`, `gaitopt/trial`: the package-dir mapping in pyproject.toml).
"""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]
"""The installed package folder (gaitopt/); its parent is the repository in a checkout."""


def _folder(repo_relative: str, installed: str) -> Path:
    in_repo = PACKAGE.parent / repo_relative
    return in_repo if in_repo.is_dir() else PACKAGE / installed


PROBLEMS = _folder("problems", "problems")
"""The shipped problem files."""
TRIAL_DIR = _folder("tests/data/csu-hmc-gait2d", "trial")
"""The CSU human gait trial (Apache-2.0, its LICENSE.txt beside it)."""
TRIAL = TRIAL_DIR / "rawdata.txt"
"""The trial's data file (Moore et al. 2015, `gaitopt.prosthesis.gait_data` reads it)."""
TRIAL_MASS = 67.2
"""The trial subject's body mass (kg), from the data set's README."""


def problem(name: str) -> Path:
    """A shipped problem file by name, e.g. problem("goswami") or problem("feet/esar_1")."""
    path = PROBLEMS / (name if name.endswith(".toml") else f"{name}.toml")
    if not path.is_file():
        raise FileNotFoundError(f"no shipped problem '{name}' in {PROBLEMS}")
    return path


def resolve(path) -> Path:
    """`path` itself if it exists; else `path` with ".toml" added if that file exists
    ("./goswami" or "my walker" for the user's own file, which comes before a shipped
    one of the same name); else, for a relative name such as "goswami", "feet/esar_1"
    or "sweeps/population", the shipped file of that name if there is one; else `path`
    unchanged (its reader then reports it missing)."""
    written, path = str(path), Path(path)
    try:
        os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):
        pass
    except OSError:   # a name the system cannot take (too long, say): its reader reports why
        return path
    if not written.strip() or path.is_file() or path.is_symlink():   # a broken link is the user's, reported
        return path
    with_suffix = Path(f"{path}.toml")
    if path.suffix != ".toml" and (with_suffix.is_file() or with_suffix.is_symlink()):
        return with_suffix
    if path.exists():   # a folder of that name is not the user's problem file: a shipped one may be
        candidate = PROBLEMS / path.with_suffix(".toml")
        return candidate if candidate.is_file() and not written.startswith((".", "~")) else path
    if path.suffix in ("", ".toml") and not path.is_absolute() and not written.startswith((".", "~")):
        candidate = PROBLEMS / path.with_suffix(".toml")
        if candidate.is_file():
            return candidate
    return path


def shipped_names(folder: str = "") -> list[str]:
    """The names of the shipped files in `folder` of problems/ ("" the problems themselves,
    "feet", "sweeps"), as `resolve` takes them ("goswami", "feet/esar_1")."""
    return sorted(str(found.relative_to(PROBLEMS).with_suffix("")) for found in (PROBLEMS / folder).glob("*.toml"))


def missing_file_hint(path, what: str) -> str:
    """' (...)' for a file that does not exist: the shipped file of its name in another
    folder, else the closest shipped names, and for a problem file the shipped problems."""
    like = shipped_names_like(path)
    if like:
        return f" (a shipped one is named {' or '.join(repr(n) for n in like)})"
    path = Path(path)
    if path.is_absolute() or path.suffix not in ("", ".toml"):
        return ""
    import difflib

    every = sorted(str(found.relative_to(PROBLEMS).with_suffix("")) for found in PROBLEMS.rglob("*.toml"))
    close = difflib.get_close_matches(str(path.with_suffix("")), every, n=3, cutoff=0.6)
    hints = [f"did you mean {' or '.join(repr(n) for n in close)}?"] if close else []
    if what == "problem file" and path.parent == Path("."):
        hints.append(("the " if not close else "The ") + "shipped problems: " + ", ".join(shipped_names()))
    return f" ({' '.join(hints)})" if hints else ""


def shipped_names_like(path) -> list[str]:
    """The names of shipped files with the stem of `path` in any folder ("tutorial" ->
    ["sweeps/tutorial"]), for the message about a missing file."""
    path = Path(path)
    if path.is_absolute() or path.suffix not in ("", ".toml"):
        return []
    return sorted(str(found.relative_to(PROBLEMS).with_suffix("")) for found in PROBLEMS.rglob(f"{path.stem}.toml")
                  if found.relative_to(PROBLEMS) != path.with_suffix(".toml"))
