"""Compile generated C with cffi and prove it equal to the Python reference."""
