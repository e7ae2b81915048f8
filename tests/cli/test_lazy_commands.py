"""`gaitopt COMMAND` imports only its own command group: the table of groups in
gaitopt.cli.app is what the groups register, and a cold `solve` imports none of the
symmetry, continuation, sweep or figure modules."""

import argparse
import importlib
import subprocess
import sys

import gaitopt
from gaitopt.cli.app import GROUPS, VERSION_ONLY, build_parser, command_of


def test_the_group_table_is_what_the_groups_register():
    for name, commands in GROUPS.items():
        sub = argparse.ArgumentParser().add_subparsers()
        importlib.import_module(f"gaitopt.cli.{name}").register(sub)
        assert tuple(sub.choices) == commands, name


def test_one_command_parser_and_the_full_one():
    full = build_parser()
    choices = next(a for a in full._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert list(choices) == [c for commands in GROUPS.values() for c in commands]
    solve_only = build_parser("solve")
    only = next(a for a in solve_only._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert "solve" in only and "symmetrize" not in only
    reference = build_parser("reference")   # it documents every command
    assert next(a for a in reference._actions if isinstance(a, argparse._SubParsersAction)).choices.keys() == \
        choices.keys()
    assert command_of(["--help"]) is None and command_of(["solve", "x.toml", "--json"]) == "solve"
    assert command_of(["--version"]) == VERSION_ONLY and command_of(["--version", "--help"]) is None


def test_the_version_imports_no_command_group():
    code = ("import sys\nfrom gaitopt.cli.app import main\nassert main(['--version']) == 0\n"
            "print('IMPORTED:' + ','.join(m for m in sys.modules if m.startswith('gaitopt.cli.') and "
            "m.split('.')[2] in " + repr(list(GROUPS)) + "))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip().splitlines() == [f"gaitopt {gaitopt.__version__}", "IMPORTED:"]


def test_a_solve_imports_no_other_group():
    code = ("import sys\nfrom gaitopt.cli.app import main\nmain(['solve', '--help'])\n"
            "heavy = ['gaitopt.amputee.symmetrize', 'gaitopt.continuation.gaits', 'gaitopt.batch.sweeps',"
            " 'gaitopt.plots.style', 'matplotlib', 'dask', 'pyarrow', 'scipy']\n"
            "print('IMPORTED:' + ','.join(m for m in heavy if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "IMPORTED:"


def test_bad_worker_counts_are_bad_input(tmp_path, monkeypatch, capsys):
    from gaitopt.cli.app import main

    assert main(["figures-ch3", "--quick", "--out", str(tmp_path), "--workers", "0"]) == 2
    monkeypatch.setenv("GAITOPT_WORKERS", "zero")
    assert main(["figures-ch3", "--quick", "--out", str(tmp_path)]) == 2
    assert "GAITOPT_WORKERS='zero'" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []   # refused before any work
