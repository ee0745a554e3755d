"""lagrange_gen: symbolic Lagrangian models to compiled simulation code.

The front door: the public functions of ``../shared/design/python-api.md``.  The package is a
house of wings, one per stage, importing one way, down the stages (``lagrange_gen._wings``):

    common -> definition -> components -> track -> derivation -> codegen -> builder -> runtime
    -> fmu -> analysis -> sweeps -> identify -> cli

:mod:`~lagrange_gen.definition.model` (definition) -> :mod:`~lagrange_gen.derivation.derive`
(Lagrange's equations, constraints, half DOF, decoupling) -> :mod:`~lagrange_gen.codegen` (Cython
and C from templates) -> :mod:`~lagrange_gen.builder.build` (compile, cache) ->
:mod:`~lagrange_gen.runtime.simulate` (integration) -> :mod:`~lagrange_gen.analysis`,
:mod:`~lagrange_gen.identify` (fit, residual tracing) -> :mod:`~lagrange_gen.cli` (commands).
No stage imports this front door.
"""
from __future__ import annotations

import importlib as _importlib
import sys as _sys
import types as _types

from lagrange_gen._version import __version__
from lagrange_gen.common.errors import BuildError, DataError, DerivationError, LagrangeGenError, ModelError, SimulationError

# The package imports lazily (PEP 562): ``Model``, ``load_model``, ``derive`` and ``decouple``
# (sympy) are imported on first use, so that ``import lagrange_gen`` and a cache hit of the
# command line (``python -m lagrange_gen MODEL.py``) import neither sympy nor Cython nor Jinja2.
_LAZY = {
    "Model": "lagrange_gen.definition.model",
    "load_model": "lagrange_gen.definition.loader",
    "derive": "lagrange_gen.derivation.derive",
    "decouple": "lagrange_gen.derivation.reduce",
}

#: Modules reached as attributes of the front door (``from lagrange_gen import ride``), by wing.
_MODULES = {
    "ride": "lagrange_gen.analysis.ride",
    "track": "lagrange_gen.track",
    "components": "lagrange_gen.components",
    "analysis": "lagrange_gen.analysis",
    "identify": "lagrange_gen.identify",
    "codegen": "lagrange_gen.codegen",
    "fmu": "lagrange_gen.fmu",
}


class _Package(_types.ModuleType):
    """The package module, pickled by name like a plain module: a sweep's ``run`` that uses ``lg.``
    travels to the workers."""

    def __reduce__(self):
        return (_importlib.import_module, (self.__name__,))


_sys.modules[__name__].__class__ = _Package


def __getattr__(name: str):
    """The lazily imported public names and wing modules."""
    if name in _LAZY:
        value = getattr(_importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if name in _MODULES:
        value = _importlib.import_module(_MODULES[name])
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY) | set(_MODULES))


# ``build`` imports sympy, Cython and Jinja2 only when it generates
from lagrange_gen.builder.build import build  # noqa: E402


def simulate(system, t, inputs=None, params=None, **kwargs):
    """Integrate a built system over the output times ``t``.

    See :func:`lagrange_gen.runtime.simulate.simulate`.
    """
    from lagrange_gen.runtime.simulate import simulate as _simulate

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

    See :func:`lagrange_gen.runtime.linear.linearize` (``lin.A``, ``lin.states``).
    """
    from lagrange_gen.runtime.linear import linearize as _linearize

    return _linearize(eom, params, **kwargs)


__all__.append("linearize")


def modes(eom, params=None, **kwargs):
    """The modes of ``eom`` about its static equilibrium, sorted by natural frequency.

    See :func:`lagrange_gen.analysis.modes.modes`.
    """
    from lagrange_gen.analysis.modes import modes as _modes

    return _modes(eom, params, **kwargs)


def critical_speed(eom, parameter="V", bounds=(1.0, 100.0), params=None, **kwargs):
    """The linear critical value of ``parameter`` in ``bounds`` (None if no mode goes unstable).

    See :func:`lagrange_gen.analysis.stability.critical_speed`.
    """
    from lagrange_gen.analysis.stability import critical_speed as _critical_speed

    return _critical_speed(eom, parameter, bounds, params, **kwargs)


__all__ += ["modes", "critical_speed"]


def sweep(model_or_path, grid=None, run=None, seeds=None, client=None, **kwargs):
    """One case per grid point (and seed), ``run(system, params, seed) -> {metric: float}`` on Dask.

    See :func:`lagrange_gen.sweeps.sweep.sweep` (returns a pandas DataFrame, one row per case).
    """
    from lagrange_gen.sweeps.sweep import sweep as _sweep

    return _sweep(model_or_path, grid=grid, run=run, seeds=seeds, client=client, **kwargs)


__all__.append("sweep")


def export_fmu(eom, path, **kwargs):
    """Write the FMI 2.0 FMU (model exchange and co-simulation) of ``eom`` to ``path``; returns the path.

    See :func:`lagrange_gen.fmu.export.export_fmu` (``docs/fmu.md``).
    """
    from lagrange_gen.fmu.export import export_fmu as _export_fmu

    return _export_fmu(eom, path, **kwargs)


__all__.append("export_fmu")
