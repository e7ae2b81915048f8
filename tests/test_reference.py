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
