"""Periodic gaits: the shooting system, Newton and Ipopt solves, Floquet multipliers,
attractors and basins."""
