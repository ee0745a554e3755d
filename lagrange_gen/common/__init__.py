"""Shared helpers every stage may use: errors, finite-number checks, CSV reading, the file-write guard."""
