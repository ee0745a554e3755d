"""Stage 2, the derivation: Lagrange's equations, constraints, reduction and decoupling, the EOM object."""
