"""The layers of docs/architecture.md hold: import-linter's contracts (pyproject.toml),
no private name imported from another module, no module over 500 lines."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "gaitopt"


def python_files(*folders):
    return sorted(p for folder in folders for p in (ROOT / folder).rglob("*.py"))


def test_import_contracts_are_kept():
    """Each layer imports only from the layers below it; the library never imports the studies."""
    lint = Path(sys.executable).with_name("lint-imports")
    done = subprocess.run([str(lint), "--no-cache"], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "broken" in done.stdout and "0 broken" in done.stdout


def private_imports(path: Path, root: Path = ROOT) -> list[str]:
    """`from X import _name` where X is another module (`__future__` and dunders aside)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module != "__future__":
            found += [f"{path.relative_to(root)}:{node.lineno}: {alias.name} from {node.module or '.'}"
                      for alias in node.names
                      if alias.name.startswith("_") and not (alias.name.startswith("__") and alias.name.endswith("__"))]
    return found


def test_no_private_name_is_imported_across_modules():
    found = [hit for path in python_files("gaitopt", "tests", "examples") for hit in private_imports(path)]
    assert found == []


def test_private_import_check_finds_one(tmp_path):
    """The check above can fail: a module importing a private name is found."""
    module = tmp_path / "m.py"
    module.write_text("from gaitopt.periodic.orbit import _secret, solve\nfrom . import __version__\n")
    assert [hit.split(": ")[1] for hit in private_imports(module, tmp_path)] == ["_secret from gaitopt.periodic.orbit"]


def test_no_module_is_over_500_lines():
    long = {str(p.relative_to(ROOT)): n for p in python_files("gaitopt")
            if (n := len(p.read_text().splitlines())) > 500}
    assert long == {}


def test_public_api_names_are_defined_where_listed():
    """`import gaitopt` gives each public name from the module that defines it (not
    from one that merely imports it), and nothing is loaded before it is used."""
    import importlib

    import gaitopt

    for module, names in gaitopt.PUBLIC.items():
        for name in names:
            value = getattr(importlib.import_module(module), name)
            assert getattr(value, "__module__", module) == module, f"{name} is defined in {value.__module__}"
            assert getattr(gaitopt, name) is value
    assert sorted(set(gaitopt.__all__) - {"PUBLIC", "__version__"}) == sorted(n for ns in gaitopt.PUBLIC.values() for n in ns)


def test_import_gaitopt_loads_no_numerics():
    """`import gaitopt` (and the command's entry) load neither CasADi nor NumPy: the
    command answers Ctrl-C and --version at once."""
    code = "import sys, gaitopt, gaitopt.cli; print(any(m in sys.modules for m in ('casadi', 'numpy')))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"


def test_no_two_classes_share_a_name():
    """A name means one thing: no two public classes of the package are called alike."""
    where: dict[str, list[str]] = {}
    for path in python_files("gaitopt"):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                where.setdefault(node.name, []).append(str(path.relative_to(ROOT)))
    assert {name: paths for name, paths in where.items() if len(paths) > 1} == {}


def test_every_module_imports():
    """Each module of the package loads on its own (an import of a name a module no
    longer has fails here, whichever test would have met it first)."""
    code = ("import importlib, pkgutil, gaitopt\n"
            "for m in pkgutil.walk_packages(gaitopt.__path__, 'gaitopt.'):\n"
            "    if m.name != 'gaitopt.__main__':\n"
            "        importlib.import_module(m.name)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
