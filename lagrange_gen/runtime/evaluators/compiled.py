"""The compiled evaluator: the built Cython module of a :class:`~lagrange_gen.builder.system.System`."""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

__all__ = ["CompiledEvaluator", "EVALUATOR"]


def _arr(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


class CompiledEvaluator:
    """:class:`~lagrange_gen.runtime.evaluators.Evaluator` over a built system's compiled module.

    Parameters
    ----------
    system : System
        From :func:`lagrange_gen.builder.build`.
    """

    def __init__(self, system) -> None:
        self.system = system
        self.module = system.module
        for k in ("name", "coordinates", "half_dof", "params", "inputs", "outputs", "elements", "state_names",
                  "full_index", "half_index", "n", "nf", "nh", "nx", "defaults"):
            setattr(self, k, getattr(system, k))
        self.eom = system.eom

    @classmethod
    def from_eom(cls, eom, **build_options) -> "CompiledEvaluator":
        """Build ``eom`` (content-hash cache) and wrap its module."""
        from lagrange_gen.builder.build import build

        return cls(build(eom, **build_options))

    def param_vector(self, params: Mapping[Any, float] | np.ndarray | None = None) -> np.ndarray:
        """Defaults overridden by ``params``."""
        return self.system.param_vector(params)

    def rhs(self, t: float, x, p, w, wd, wdd) -> np.ndarray:
        """``x' = [q', q''_f]``."""
        return self.module.rhs(float(t), _arr(x), _arr(p), _arr(w), _arr(wd), _arr(wdd))

    def jacobian(self, t: float, x, p, w, wd, wdd) -> np.ndarray:
        """``dx'/dx``: analytic if generated, else finite differences in compiled code."""
        return self.module.jacobian(float(t), _arr(x), _arr(p), _arr(w), _arr(wd), _arr(wdd))

    def accelerations(self, t: float, x, p, w, wd, wdd) -> tuple[np.ndarray, np.ndarray]:
        """``(q', q'')`` of all coordinates."""
        u, a = self.module.accelerations(float(t), _arr(x), _arr(p), _arr(w), _arr(wd), _arr(wdd))
        return np.asarray(u), np.asarray(a)

    def output_values(self, t: float, x, p, w, wd, wdd) -> np.ndarray:
        """The declared outputs."""
        return np.asarray(self.module.outputs(float(t), _arr(x), _arr(p), _arr(w), _arr(wd), _arr(wdd)))

    def element_forces(self, t: float, x, p, w, wd, wdd) -> np.ndarray:
        """The element forces."""
        return np.asarray(self.module.element_forces(float(t), _arr(x), _arr(p), _arr(w), _arr(wd), _arr(wdd)))


EVALUATOR = CompiledEvaluator
