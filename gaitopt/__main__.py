"""`python -m gaitopt` is the `gaitopt` command."""

import sys

from .cli import main

sys.exit(main())
