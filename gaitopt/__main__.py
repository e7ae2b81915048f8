"""`python -m gaitopt` is the `gaitopt` command."""

import sys

from gaitopt.cli import console

sys.exit(console())
