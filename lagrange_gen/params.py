"""The one parameter-vector builder: defaults overridden by named values, or a full vector.

:meth:`lagrange_gen.eom.EOM.parameter_vector` and :meth:`lagrange_gen.system.System.param_vector`
are thin calls into :func:`parameter_vector`, so both accept the same spellings and refuse the
same mistakes with the same messages.
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from .errors import ModelError

__all__ = ["parameter_vector"]


def _key(k: Any) -> str:
    """The parameter name of a dict key (a name or a parameter Symbol)."""
    return k if isinstance(k, str) else getattr(k, "name", str(k))


def _hidden(name: str) -> bool:
    """A mode parameter appended by :func:`lagrange_gen.nonsmooth.freeze_relations` (not the user's)."""
    return name.startswith(("lg_mode_", "lg_stick_"))


def parameter_vector(names: Sequence[str], defaults: Sequence[float] | np.ndarray, params: Any = None,
                     model: str = "the model") -> np.ndarray:
    """The parameter vector ordered as ``names``: ``defaults`` overridden by ``params``.

    Parameters
    ----------
    names : sequence of str
        Parameter names, in vector order.
    defaults : sequence of float
        Default values, in the same order.
    params : mapping, array or None
        ``{name or parameter Symbol: value}`` (the others keep their defaults), or a full vector
        of ``len(names)`` values; None gives the defaults.
    model : str
        Model name, for the messages.

    Returns
    -------
    ndarray
        A fresh float vector.

    Raises
    ------
    ModelError
        On an unknown name, a value that is not a number or not finite, or a vector of the
        wrong length.
    """
    names = tuple(names)
    base = np.array(defaults, dtype=float).reshape(-1)
    if params is None:
        return base
    if not isinstance(params, Mapping):
        try:
            p = np.asarray(params, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ModelError(f"params must be {{name: value}} or a vector of {len(names)} numbers "
                             f"({', '.join(names)}), got {params!r}") from None
        hidden = [i for i, n in enumerate(names) if _hidden(n)]
        if hidden and p.size == len(names) - len(hidden) and hidden == list(range(p.size, len(names))):
            # the user's parameters only: the trailing mode parameters of the switching relations
            # (lagrange_gen.nonsmooth: lg_mode_*, lg_stick_*) keep their defaults
            p = np.concatenate([p, base[p.size:]])
        if p.size != len(names):
            raise ModelError(f"a parameter vector for {model!r} needs {len(names)} values, got {p.size}")
        bad = [names[i] for i in np.flatnonzero(~np.isfinite(p))]
        if bad:
            raise ModelError(f"parameter(s) {', '.join(bad)} are not finite")
        return p.copy()
    index = {n: i for i, n in enumerate(names)}
    for k, v in params.items():
        key = _key(k)
        i = index.get(key)
        if i is None:
            raise ModelError(f"unknown parameter {key!r} for model {model!r}; parameters: {', '.join(names) or 'none'}")
        try:
            val = float(v)
        except (TypeError, ValueError):
            raise ModelError(f"parameter {key!r}: value {v!r} is not a number") from None
        if not np.isfinite(val):
            raise ModelError(f"parameter {key!r} is not finite ({val})")
        base[i] = val
    return base
