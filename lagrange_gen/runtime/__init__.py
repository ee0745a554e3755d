"""Stage 5, the thin runtime: integrate the compiled right-hand side, locate events, linear and LTI runs."""
