"""One numeric evaluation protocol for the equations of an EOM.

An :class:`Evaluator` evaluates the first-order system ``x' = F(t, x)`` (``x = [q, q'_f]``) of
an EOM at one point: its right-hand side, its Jacobian, the rates and accelerations, the
declared outputs and the element forces, with the same names and orderings as the compiled
module.  Implementations, one module each in this package:

* :class:`~lagrange_gen.runtime.evaluators.compiled.CompiledEvaluator`: the built Cython module
  (:func:`lagrange_gen.builder.build`), fast;
* :class:`~lagrange_gen.runtime.evaluators.numpy_eval.NumpyEvaluator`: :func:`sympy.lambdify` code, no
  compiler needed, vectorised over batches of states and parameter sets (the fit's fallback
  integrator and the yardstick the compiled modules are tested against).

To add one, add a module here that defines a class following :class:`Evaluator`, with a
classmethod ``from_eom(eom)``, and names it ``EVALUATOR``: :data:`EVALUATORS` (:func:`available`) finds it, and the contract test (``tests/runtime/test_evaluator_contract.py``)
checks it against the others.  Everything that consumes equations numerically
(:mod:`lagrange_gen.runtime.linear`, :mod:`lagrange_gen.runtime.reference`) takes any evaluator.
"""
from __future__ import annotations

from typing import Any, Mapping, Protocol, runtime_checkable

import numpy as np

from lagrange_gen.common.errors import SimulationError
from lagrange_gen.common.registry import Registry
from lagrange_gen.runtime.evaluators.compiled import CompiledEvaluator
from lagrange_gen.runtime.evaluators.numpy_eval import NumpyEvaluator

__all__ = ["Evaluator", "CompiledEvaluator", "NumpyEvaluator", "EVALUATORS", "available"]


@runtime_checkable
class Evaluator(Protocol):
    """The equations of one model, evaluated numerically at a point.

    Attributes
    ----------
    name : str
        Model name.
    coordinates, half_dof, params, inputs, outputs, elements, state_names : tuple of str
        Names, ordered as the compiled module orders them (``state_names`` is ``x``).
    full_index, half_index : tuple of int
        Positions (in ``coordinates``) of the coordinates with inertia and of the half DOF.
    n, nx : int
        Number of coordinates and of states.
    defaults : ndarray
        Default parameter vector.
    """

    name: str
    coordinates: tuple
    half_dof: tuple
    params: tuple
    inputs: tuple
    outputs: tuple
    elements: tuple
    state_names: tuple
    full_index: tuple
    half_index: tuple
    n: int
    nx: int
    defaults: np.ndarray

    @classmethod
    def from_eom(cls, eom) -> "Evaluator":
        """The evaluator of the equations ``eom`` (building whatever it needs)."""

    def param_vector(self, params: Mapping[Any, float] | np.ndarray | None = None) -> np.ndarray:
        """Defaults overridden by ``params`` (:func:`lagrange_gen.definition.params.parameter_vector`)."""

    def rhs(self, t: float, x, p, w, wd, wdd) -> np.ndarray:
        """``x' = [q', q''_f]`` (nx,)."""

    def jacobian(self, t: float, x, p, w, wd, wdd) -> np.ndarray:
        """``dx'/dx`` (nx, nx)."""

    def accelerations(self, t: float, x, p, w, wd, wdd) -> tuple[np.ndarray, np.ndarray]:
        """``(q', q'')`` of all coordinates (half-DOF accelerations zero)."""

    def output_values(self, t: float, x, p, w, wd, wdd) -> np.ndarray:
        """The declared outputs (ordered as ``outputs``)."""

    def element_forces(self, t: float, x, p, w, wd, wdd) -> np.ndarray:
        """The element forces (ordered as ``elements``)."""


#: Every evaluator class of this package, by module name (the modules that define ``EVALUATOR``).
EVALUATORS: Registry[type] = Registry("evaluator", error=SimulationError)


def available() -> dict[str, type]:
    """Every evaluator class of this package, by module name (modules defining ``EVALUATOR``)."""
    return dict(EVALUATORS.items())


EVALUATORS.discover(__name__, __path__, attribute="EVALUATOR")
