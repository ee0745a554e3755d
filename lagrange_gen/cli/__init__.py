"""Stage 7, the command line: one module per command (python -m lagrange_gen ...)."""
