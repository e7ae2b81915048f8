"""The thesis' studies and the benchmarks, built on the library (which never imports them)."""
