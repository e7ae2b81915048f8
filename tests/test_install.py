"""`pip install .` gives a working gaitopt without the Makefile, with its package data.

A regular (non-editable) install of a copy of the source into a fresh folder, used
from another folder: the modules, the shipped problems, feet, sweeps, the materials
catalogue and the test trial must all come from the installed copy. Dependencies are
the test environment's (`--no-deps`); pip fetches only the build backend.
"""

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CHECK = """
import gaitopt, gaitopt.model.shipped as shipped
from pathlib import Path
target = Path({target!r})
assert Path(gaitopt.__file__).is_relative_to(target), gaitopt.__file__
assert shipped.PROBLEMS.is_relative_to(target) and shipped.TRIAL_DIR.is_relative_to(target)
gait = gaitopt.solve(gaitopt.load("goswami"))
assert gait.converged
from gaitopt.prosthesis.keel import load_keel, load_materials
from gaitopt.batch.sweep_files import load_sweep
from gaitopt.prosthesis.rollover_fit import measure_rollover
assert load_keel("feet/esar_1").keel.parts and load_materials()
assert len(load_sweep("sweeps/tutorial").points) == 12
assert measure_rollover(shipped.TRIAL, shipped.TRIAL_MASS).stances
assert (shipped.TRIAL_DIR / "LICENSE.txt").is_file()
print("step_period", gait.step_period)
"""


def test_pip_install_gives_a_working_gaitopt(tmp_path):
    source = tmp_path / "source"
    for name in ("pyproject.toml", "README.md", "LICENSE", "gaitopt", "problems", "tests/data"):
        path = ROOT / name
        copy = shutil.copytree if path.is_dir() else shutil.copy2
        (source / name).parent.mkdir(parents=True, exist_ok=True)
        copy(path, source / name, **({"ignore": shutil.ignore_patterns("__pycache__")} if path.is_dir() else {}))
    target = tmp_path / "installed"
    build = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target",
                            str(target), str(source)], capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr[-3000:]
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    run = subprocess.run([sys.executable, "-c", CHECK.format(target=str(target))], cwd=elsewhere, env=env,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "step_period 0.734" in run.stdout
    version = subprocess.run([sys.executable, "-m", "gaitopt", "--version"], cwd=elsewhere, env=env,
                             capture_output=True, text=True, timeout=120)
    assert version.returncode == 0 and "0.1.0" in version.stdout + version.stderr
    assert (target / "bin" / "gaitopt").is_file()   # the console script
