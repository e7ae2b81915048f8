"""Continuation of gaits in a parameter: branches, special points, branch switching."""
