"""Exceptions raised by lagrange_gen.

Every error the tool raises on bad input derives from :class:`LagrangeGenError`
and carries a message that names the culprit (which symbol, which element,
which file) and, where possible, how to fix it.
"""
from __future__ import annotations


class LagrangeGenError(Exception):
    """Base class of every error lagrange_gen raises on purpose."""


class ModelError(LagrangeGenError, ValueError):
    """A model definition is invalid (bad name, undefined symbol, bad unit...)."""


class DerivationError(ModelError):
    """The equations of motion cannot be formed (singular mass matrix, ...)."""


class BuildError(LagrangeGenError, RuntimeError):
    """Code generation or compilation failed."""


class SimulationError(LagrangeGenError, RuntimeError):
    """A simulation failed (blow-up, bad inputs, ...)."""


class DataError(LagrangeGenError, ValueError):
    """Measured data is unusable (unreadable, NaN, missing column, ...)."""


class OutputPathError(LagrangeGenError, ValueError):
    """An output path would overwrite or delete a file that lagrange_gen did not write."""
