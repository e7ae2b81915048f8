"""`python -m gaitopt` is the `gaitopt` command."""

import sys

from gaitopt.cli import main

sys.exit(main())
