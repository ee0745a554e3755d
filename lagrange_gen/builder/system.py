"""The built model: :class:`System` (the compiled module of an EOM and how to address it).

Run-time state that belongs to a system but not to its definition (input splines of the last
run, the exact method's matrices, scratch buffers) is not kept on it: each owner holds its own
typed cache in a :class:`PerSystem` map (:mod:`lagrange_gen.runtime.simulate`, :mod:`lagrange_gen.runtime.lti`),
freed with the system.
"""
from __future__ import annotations

import threading
import weakref
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Generic, Mapping, TypeVar

import numpy as np

from lagrange_gen.derivation.eom import EOM
from lagrange_gen.definition.params import parameter_vector, rules_of

__all__ = ["System", "PerSystem"]

_C = TypeVar("_C")


@dataclass
class System:
    """A built model: the EOM, its compiled module and how to address it.

    Attributes
    ----------
    eom : EOM
        The equations ``M(q) q'' = f`` the module evaluates.
    module : module
        The compiled extension (``rhs``, ``jacobian``, ``evaluate``, ``integrate``, ``post``...).
    name, module_name, hash : str
        Model name, module name ``<name>_<hash12>`` and the full content hash.
    source_path, module_path : Path
        The emitted ``.pyx`` and the compiled extension.
    cache_hit : bool
        True when the module was already compiled (nothing was built).
    coordinates, half_dof, params, inputs, outputs, elements, state_names : tuple of str
        Names; the state is ``x = [q (coordinates), q'_f]`` as ``state_names``.
    param_index : dict
        Parameter name -> position in the parameter vector.
    defaults : ndarray
        Default parameter vector.
    full_index, half_index : tuple of int
        Positions (in ``coordinates``) of the coordinates with inertia and of the half DOF.
    n, nf, nh, nx : int
        Coordinates, coordinates with inertia, half DOF, state size ``n + nf``.
    ops_before, ops_after : int
        Operation counts of the emitted expressions before and after hoisting and CSE.
    timings : dict
        Seconds spent: ``generate``, ``compile`` (0 on a cache hit), ``import``, ``total``.
    settings : dict
        Generation settings (``cse``, ``jacobian``).
    info : dict
        Structure of the equations (``mass_kind``, ``half_kind``, temporaries...).
    """

    eom: EOM
    module: ModuleType
    name: str
    module_name: str
    hash: str
    source_path: Path
    module_path: Path
    cache_hit: bool
    coordinates: tuple
    half_dof: tuple
    params: tuple
    param_index: dict
    defaults: np.ndarray
    inputs: tuple
    outputs: tuple
    elements: tuple
    state_names: tuple
    full_index: tuple
    half_index: tuple
    n: int
    nf: int
    nh: int
    nx: int
    ops_before: int
    ops_after: int
    timings: dict
    settings: dict
    info: dict

    def param_vector(self, params: Mapping[Any, float] | np.ndarray | None = None) -> np.ndarray:
        """The parameter vector (ordered as :attr:`params`): defaults overridden by ``params``.

        ``params`` maps names (or parameter Symbols) to values, or is a full vector
        (:func:`lagrange_gen.definition.params.parameter_vector`).
        """
        return parameter_vector(self.params, self.defaults, params, self.name,
                                rules=None if params is None else rules_of(self.eom))

    def rhs(self, t: float, x, params=None, w=None, wd=None, wdd=None) -> np.ndarray:
        """``x' = [q', q''_f]`` at one point (convenience; inputs default to zero)."""
        z = np.zeros(len(self.inputs))
        return self.module.rhs(float(t), np.ascontiguousarray(x, dtype=float), self.param_vector(params),
                               *(np.ascontiguousarray(a if a is not None else z, dtype=float) for a in (w, wd, wdd)))

    def summary(self) -> str:
        """A few lines describing the build."""
        hit = "cache hit (not recompiled)" if self.cache_hit else f"compiled in {self.timings.get('compile', 0.0):.2f} s"
        return "\n".join([
            f"model {self.name}: {self.nf} DOF + {self.nh} half DOF (state of {self.nx})",
            f"  mass matrix: {self.info.get('mass_kind')}; operations {self.ops_before} -> {self.ops_after} after CSE"
            f"{'' if self.settings.get('cse') else ' (CSE off)'}",
            f"  module {self.module_name}: {self.module_path}",
            f"  {hit}; total {self.timings.get('total', 0.0):.2f} s (generation {self.timings.get('generate', 0.0):.2f} s)",
        ])

    def __repr__(self) -> str:
        return f"System({self.module_name!r}, {self.nf} DOF + {self.nh} half DOF, cache_hit={self.cache_hit})"


class PerSystem(Generic[_C]):
    """A typed cache object per :class:`System`, created on first use and freed with the system.

    Parameters
    ----------
    factory : callable
        Makes the cache object of a system (called with no arguments).
    """

    def __init__(self, factory: Callable[[], _C]) -> None:
        self._factory = factory
        self._items: dict[int, _C] = {}
        self._lock = threading.Lock()

    def __call__(self, system: System) -> _C:
        """The cache object of ``system``."""
        key = id(system)
        obj = self._items.get(key)
        if obj is None:
            with self._lock:
                obj = self._items.get(key)
                if obj is None:
                    obj = self._factory()
                    self._items[key] = obj
                    weakref.finalize(system, self._items.pop, key, None)
        return obj

    def clear(self, system: System) -> None:
        """Forget the cache object of ``system`` (the next call makes a fresh one)."""
        self._items.pop(id(system), None)
