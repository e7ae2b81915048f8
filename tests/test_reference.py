"""The committed reference pages are what the code generates (docs/reference)."""

from gaitopt import cli
from gaitopt.problem import key_reference
from gaitopt.reference import DOCS, commands_page, keys_page, stale_pages


def test_committed_reference_pages_are_current():
    assert stale_pages(DOCS) == [], "run `gaitopt reference` and commit docs/reference"


def test_pages_cover_every_key_and_command():
    keys = keys_page()
    assert all(f"`{path}`" in keys for path, _ in key_reference())
    commands = commands_page()
    parser = cli.build_parser()
    names = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction").choices
    assert all(f"## `gaitopt {name}`" in commands for name in names)


def test_api_page_documents_every_public_name():
    """Every public class and function of the listed modules is on the page, with a docstring."""
    import importlib

    from gaitopt.reference import API_MODULES, _members, api_page

    page = api_page()
    assert "(no docstring)" not in page
    for name in API_MODULES:
        module = importlib.import_module(f"gaitopt.{name}")
        assert f"## gaitopt.{name}" in page
        for member, _ in _members(module):
            assert f" {member}" in page, f"gaitopt.{name}.{member} missing from api.md"


def test_package_docstring_example_runs():
    """The three-step example in `gaitopt/__init__.py` (what `help(gaitopt)` shows)."""
    import doctest

    import gaitopt

    result = doctest.testmod(gaitopt, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 4 and result.failed == 0
