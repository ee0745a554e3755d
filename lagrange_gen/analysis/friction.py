"""Linearisations of smoothed friction: stuck, and by describing function at a velocity amplitude.

A smoothed dry-friction law ``f(v) = F tanh(v / v_s)`` (``v_s`` a model parameter, e.g. the
freight car's ``v_f``, ``w_f``) linearises about ``v = 0`` to the viscous slope ``F / v_s``: the
**stuck** linearisation, valid for motions whose velocity stays well below ``v_s``. For an
oscillation of velocity amplitude ``U`` the **describing function** (first-harmonic balance,
``v = U sin(theta)``) gives the equivalent viscous coefficient

    c_eq(U) = (2 / (pi U)) * integral_0^pi f(U sin theta) sin theta dtheta,

which for the ideal Coulomb law ``F sign(v)`` is ``4 F / (pi U)``. Since both laws are ``F`` times
a shape, the equivalent linearisation is the model itself with the smoothing parameter replaced by

    v_eq = F / c_eq(U)     (Coulomb: v_eq = pi U / 4; tanh: from the integral, v_eq -> v_s as U -> 0),

so any linear analysis (``lg.modes``, ``lg.critical_speed``, sweeps) runs on the describing-function
linearisation through ``params`` (:func:`friction_params`).
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from lagrange_gen.common.errors import ModelError

__all__ = ["equivalent_smoothing", "friction_params"]


def equivalent_smoothing(v_s: float, amplitude: float, law: str = "tanh") -> float:
    """The smoothing velocity ``v_eq`` whose slope ``F / v_eq`` is the describing function at ``amplitude``.

    Parameters
    ----------
    v_s : float
        The law's own smoothing velocity (``law="tanh"``; unused for ``"coulomb"``).
    amplitude : float
        Velocity amplitude ``U`` (> 0) of the oscillation.
    law : {"tanh", "coulomb"}
        ``F tanh(v / v_s)`` (integral by Gauss-Legendre quadrature) or ``F sign(v)`` (``pi U / 4``).
    """
    U = float(amplitude)
    if not (np.isfinite(U) and U > 0):
        raise ModelError(f"the velocity amplitude must be positive and finite, got {amplitude!r}")
    if law == "coulomb":
        return np.pi * U / 4.0
    if law != "tanh":
        raise ModelError(f"unknown friction law {law!r}; use 'tanh' or 'coulomb'")
    vs = float(v_s)
    if not (np.isfinite(vs) and vs > 0):
        raise ModelError(f"the smoothing velocity must be positive and finite, got {v_s!r}")
    x, w = np.polynomial.legendre.leggauss(200)
    th = 0.5 * np.pi * (x + 1.0)
    integral = 0.5 * np.pi * float(np.sum(w * np.tanh(U * np.sin(th) / vs) * np.sin(th)))
    return U / ((2.0 / np.pi) * integral)


def friction_params(smoothing: Mapping[str, float] | Sequence[str], amplitude: float | None,
                    law: str = "tanh", defaults: Mapping[str, float] | None = None) -> dict:
    """Parameter overrides that turn the stuck linearisation into the describing-function one.

    Parameters
    ----------
    smoothing : dict or sequence of str
        ``{parameter name: its smoothing velocity}``, or names looked up in ``defaults``.
    amplitude : float or None
        Velocity amplitude ``U``; ``None``: stuck (no overrides).
    law : {"tanh", "coulomb"}
        See :func:`equivalent_smoothing`.
    defaults : dict, optional
        Parameter values by name (e.g. ``{p.name: v for p, v in eom.defaults.items()}``).

    Returns
    -------
    dict
        ``{name: v_eq}``, to merge into ``params``.
    """
    if amplitude is None:
        return {}
    if not isinstance(smoothing, Mapping):
        defaults = dict(defaults or {})
        missing = [n for n in smoothing if n not in defaults]
        if missing:
            raise ModelError(f"no value for the smoothing parameter(s) {', '.join(missing)}")
        smoothing = {n: defaults[n] for n in smoothing}
    return {name: equivalent_smoothing(v, amplitude, law) for name, v in smoothing.items()}
