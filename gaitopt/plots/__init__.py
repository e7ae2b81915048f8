"""Figures of gaits, branches, basins and sweeps."""
