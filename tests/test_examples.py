"""Every tutorial's script runs in its quick mode and prints the number its page quotes.

Each page of docs/tutorials names its script (examples/NN_*.py) and the checked
quantity (`<!-- checked: NAME -->` above its output block, which holds the line
`NAME = VALUE` from the full run). The script runs here with --quick in a child
process, as a user runs it, and must print the same VALUE to within one unit of
its last printed digit: the quick modes do the same computation for that number
(or a subset that contains it), so only rounding at the last digit may differ.
"""

import re
import subprocess
import sys
from decimal import Decimal
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = sorted((ROOT / "docs" / "tutorials").glob("[0-9][0-9]-*.md"))


def quoted(page: Path) -> tuple[Path, str, str]:
    text = page.read_text()
    script = re.search(r"\(\.\./\.\./(examples/\d\d_\w+\.py)\)", text)
    checked = re.search(r"<!-- checked: (\w+) -->", text)
    assert script and checked, f"{page.name}: names no script or no checked number"
    value = re.search(rf"^{checked.group(1)} = (\S+)$", text, re.MULTILINE)
    assert value, f"{page.name}: its output block has no line '{checked.group(1)} = ...'"
    return ROOT / script.group(1), checked.group(1), value.group(1)


def test_every_example_has_a_page():
    scripts = {quoted(page)[0].name for page in PAGES}
    assert scripts == {path.name for path in (ROOT / "examples").glob("[0-9][0-9]_*.py")}
    assert len(PAGES) >= 6


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.stem)
def test_example_matches_its_page(page, tmp_path):
    script, name, page_value = quoted(page)
    run = subprocess.run([sys.executable, str(script), "--quick", "--out", str(tmp_path)], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    printed = re.search(rf"^{name} = (\S+)$", run.stdout, re.MULTILINE)
    assert printed, f"{script.name} --quick printed no '{name} = ...':\n{run.stdout}"
    unit = Decimal(1).scaleb(Decimal(page_value).as_tuple().exponent)
    assert abs(Decimal(printed.group(1)) - Decimal(page_value)) <= unit, (name, printed.group(1), page_value)
    for figure in re.findall(r"results/examples/(\w+\.png)", page.read_text()):  # the figures the page shows
        assert (tmp_path / figure).is_file(), f"{script.name} --quick did not draw {figure}"


def python_blocks(page: Path) -> str:
    """The page's ```python blocks in order, as one script."""
    return "\n".join(re.findall(r"```python\n(.*?)```", page.read_text(), re.S))


@pytest.mark.parametrize("page", [ROOT / "README.md", *PAGES], ids=lambda p: p.stem)
def test_a_pages_python_runs_as_shown(page, tmp_path):
    """What a reader copies runs: every name imported, every attribute there (the README
    printed `foot.walkable` after SymmetryResult's field became `walked`).  The page's
    folder /tmp/gaitopt-tutorial is this test's; a page that starts Dask's workers runs
    under the `__main__` guard it tells the reader to use."""
    code = python_blocks(page).replace("/tmp/gaitopt-tutorial", str(tmp_path))
    if "dask_client" in code:
        assert 'if __name__ == "__main__"' in page.read_text()
        code = 'if __name__ == "__main__":\n' + "".join(f"    {line}\n" for line in code.splitlines())
    script = tmp_path / "page.py"
    script.write_text(code)
    run = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, f"{page.name}:\n{run.stderr[-3000:]}"
