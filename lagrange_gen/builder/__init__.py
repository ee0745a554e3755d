"""Stage 4, build and cache: compile the emitted Cython, cache by content hash, load the System."""
