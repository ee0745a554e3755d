"""lagrange_gen: symbolic Lagrangian models to compiled simulation code.

Pipeline, one module per stage: :mod:`~lagrange_gen.model` (definition) ->
:mod:`~lagrange_gen.derive` (Lagrange's equations) -> :mod:`~lagrange_gen.reduce`
(constraints, half DOF, decoupling) -> :mod:`~lagrange_gen.codegen` (Cython
from templates) -> :mod:`~lagrange_gen.build` (compile, cache) ->
:mod:`~lagrange_gen.runtime` (integration) -> :mod:`~lagrange_gen.identify`
(fit, residual tracing) -> :mod:`~lagrange_gen.cli`.
"""
from __future__ import annotations

import importlib as _importlib
import sys as _sys
import types as _types

from ._version import __version__

from .errors import (  # noqa: E402
    BuildError,
    DataError,
    DerivationError,
    LagrangeGenError,
    ModelError,
    SimulationError,
)

# The package imports lazily (PEP 562): ``Model``, ``load_model``, ``derive`` and ``decouple``
# (sympy) are imported on first use, so that ``import lagrange_gen`` and a cache hit of the
# command line (``python -m lagrange_gen MODEL.py``) import neither sympy nor Cython nor Jinja2.
_LAZY = {"Model": ".model", "load_model": ".loader", "derive": ".derive", "decouple": ".reduce"}

#: Public functions named like a submodule of the package.  Importing the submodule makes the
#: import system bind it as an attribute of the package; :class:`_Package` keeps the function.
_FUNCTIONS_OVER_MODULES = frozenset({"build", "derive", "sweep"})


class _Package(_types.ModuleType):
    """The package module: setting a name of :data:`_FUNCTIONS_OVER_MODULES` to its submodule is ignored."""

    def __setattr__(self, name, value):
        if name in _FUNCTIONS_OVER_MODULES and isinstance(value, _types.ModuleType):
            return  # the function stays; the submodule is reached by ``from lagrange_gen.<name> import ...``
        super().__setattr__(name, value)

    def __reduce__(self):
        # pickled by name, like a plain module: a sweep's ``run`` that uses ``lg.`` travels to the workers
        return (_importlib.import_module, (self.__name__,))


_sys.modules[__name__].__class__ = _Package


def __getattr__(name: str):
    """The lazily imported public names, and submodules on first attribute access (``lg.lti``)."""
    if name in _LAZY:
        value = getattr(_importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    if not name.startswith("__"):
        try:
            return _importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


# ``lagrange_gen.build`` is the function (build.py imports sympy, Cython and Jinja2 only when it
# generates); the submodule is reached by name (``from lagrange_gen.build import build_dir``).
from .build import build  # noqa: E402


def simulate(system, t, inputs=None, params=None, **kwargs):
    """Integrate a built system over the output times ``t``.

    See :func:`lagrange_gen.runtime.simulate`.
    """
    from .runtime import simulate as _simulate

    return _simulate(system, t, inputs=inputs, params=params, **kwargs)


__all__ = [
    "Model",
    "load_model",
    "derive",
    "decouple",
    "build",
    "simulate",
    "LagrangeGenError",
    "ModelError",
    "DerivationError",
    "BuildError",
    "SimulationError",
    "DataError",
    "__version__",
]


def linearize(eom, params=None, **kwargs):
    """The linearisation ``x' = A x`` of ``eom`` about its static equilibrium under zero inputs.

    See :func:`lagrange_gen.linear.linearize` (``lin.A``, ``lin.states``).
    """
    from .linear import linearize as _linearize

    return _linearize(eom, params, **kwargs)


__all__.append("linearize")


def modes(eom, params=None, **kwargs):
    """The modes of ``eom`` about its static equilibrium, sorted by natural frequency.

    See :func:`lagrange_gen.analysis.modes.modes`.
    """
    from .analysis.modes import modes as _modes

    return _modes(eom, params, **kwargs)


def critical_speed(eom, parameter="V", bounds=(1.0, 100.0), params=None, **kwargs):
    """The linear critical value of ``parameter`` in ``bounds`` (None if no mode goes unstable).

    See :func:`lagrange_gen.analysis.stability.critical_speed`.
    """
    from .analysis.stability import critical_speed as _critical_speed

    return _critical_speed(eom, parameter, bounds, params, **kwargs)


__all__ += ["modes", "critical_speed"]


def sweep(model_or_path, grid=None, run=None, seeds=None, client=None, **kwargs):
    """One case per grid point (and seed), ``run(system, params, seed) -> {metric: float}`` on Dask.

    See :func:`lagrange_gen.sweep.sweep` (returns a pandas DataFrame, one row per case).
    """
    from .sweep import sweep as _sweep

    return _sweep(model_or_path, grid=grid, run=run, seeds=seeds, client=client, **kwargs)


__all__.append("sweep")


def export_fmu(eom, path, **kwargs):
    """Write the FMI 2.0 FMU (model exchange and co-simulation) of ``eom`` to ``path``; returns the path.

    See :func:`lagrange_gen.fmu.export.export_fmu` (``docs/fmu.md``).
    """
    from .fmu.export import export_fmu as _export_fmu

    return _export_fmu(eom, path, **kwargs)


__all__.append("export_fmu")
