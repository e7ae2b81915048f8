"""Files, tables and interrupts: the plumbing every layer uses."""
