"""Powered walking: actuators on the walker and optimal actuated gaits by trajectory
optimisation on the shooting system (docs/theory/powered-walking.md)."""
