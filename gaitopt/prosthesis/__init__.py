"""The prosthetic foot: gait data, roll-over fits, ground reactions, keels and their
stiffness fit."""
