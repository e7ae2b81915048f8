"""Batch work: sweeps of problems on Dask."""
