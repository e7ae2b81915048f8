"""The committed reference pages are what the code generates (docs/reference)."""

from gaitopt.cli.app import build_parser
from gaitopt.cli.reference import DOCS, commands_page, keys_page, stale_pages
from gaitopt.model.keys import key_reference


def test_committed_reference_pages_are_current():
    assert stale_pages(build_parser(), DOCS) == [], "run `gaitopt reference` and commit docs/reference"


def test_pages_cover_every_key_and_command():
    keys = keys_page()
    assert all(f"`{path}`" in keys for path, _ in key_reference())
    parser = build_parser()
    commands = commands_page(parser)
    names = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction").choices
    assert all(f"## `gaitopt {name}`" in commands for name in names)


def test_api_page_documents_every_public_name():
    """Every public class and function of the listed modules is on the page, with a docstring."""
    import importlib

    from gaitopt.cli.reference import api_modules, api_page, public_members

    page = api_page()
    assert "(no docstring)" not in page
    for name in api_modules():
        module = importlib.import_module(f"gaitopt.{name}")
        assert f"## gaitopt.{name}" in page
        for member, _ in public_members(module):
            assert f" {member}" in page, f"gaitopt.{name}.{member} missing from api.md"


def test_package_docstring_example_runs():
    """The three-step example in `gaitopt/__init__.py` (what `help(gaitopt)` shows)."""
    import doctest

    import gaitopt

    result = doctest.testmod(gaitopt, optionflags=doctest.ELLIPSIS)
    assert result.attempted >= 4 and result.failed == 0
