"""The hybrid dynamics: stance phases, events, heel strikes and simulations."""
