r"""The normal load of a wheel on a track-bed element under the rigid contact's approach.

A model whose vertical wheel-rail contact is the track bed's deflection ``d`` under the wheel
(:meth:`~lagrange_gen.track.wheel_rail.model_contact.ProfileContact.approach` minus the vertical
irregularity, ``d > 0`` closing) and whose coordinates are measured from the static equilibrium
without gravity (the freight car of Malik et al.) loads the element with

.. math::
    Q = Q_0 + k\,d + c\,\dot d \qquad \text{(``static``, bilateral)},

the static wheel load ``Q_0`` included: its potential ``Q_0 d`` is what gives the lateral normal
force ``-s Q_0 \tan\delta`` (the gravitational stiffness on the tread, the flange force at 70
degrees) and the roll moment ``Q_0 A_s``; the model must then carry the weight ``Q_0`` on the
wheelset (a potential ``-Q_0 z`` of its centre, ``z`` down), so that the vertical forces balance
at ``d = 0``.  Without ``Q_0`` (``Q = k d + c d'``, the element's force alone: "incremental")
only the load's change pushes the wheel back from its flange, and a flange climb is resisted by
the suspension's stiffness, not by the weight.

``mode="unilateral"`` keeps the elastic load non-negative and lets the damping vanish with it,
smoothly over ``width`` (N):

.. math::
    Q = \rho(Q_0 + k d) + c\,\dot d\,\sigma(Q_0 + k d), \qquad
    \rho(u) = \tfrac12\bigl(u + \sqrt{u^2 + w^2}\bigr), \quad \sigma = \rho'(u),

linear in the rate (a massless coordinate's rate may enter ``d'``: the half-DOF equations stay
linear in their rates); ``rho(Q_0) - Q_0 ~ w^2 / (4 Q_0)`` is the smoothing's bias at rest.
Only the elastic part is kept non-negative: while the wheel is in contact (``sigma ~ 1``) a fast
unloading, ``c d' < -rho(Q_0 + k d)``, still gives a negative ``Q`` (with ``Q_0`` = 100 kN,
``k`` = 80 MN/m, ``c`` = 80 kN s/m: ``Q = -20`` kN at ``d = 0``, ``d' = -1.5`` m/s). Keeping the
whole load non-negative would make it nonlinear in the rate, which the half-DOF equations of a
massless track bed cannot carry; a model that needs it must give the track bed a mass.
"""
from __future__ import annotations

from typing import Any

import sympy as sp

from lagrange_gen.track._validation import TrackError

__all__ = ["wheel_load", "elastic_load", "NORMAL_MODES"]

#: the normal-load modes of :func:`wheel_load`
NORMAL_MODES = ("incremental", "static", "unilateral")


def _ramp(u: Any, w: Any) -> sp.Expr:
    """Smooth ``max(u, 0)``: ``(u + sqrt(u^2 + w^2)) / 2``."""
    return (u + sp.sqrt(u ** 2 + w ** 2)) / 2


def elastic_load(deflection: Any, *, Q0: Any, k: Any, mode: str = "static", width: Any = None) -> sp.Expr:
    """The elastic part of the wheel load (no rate): ``Q_0 + k d``, ``rho(Q_0 + k d)`` when unilateral.

    For ``mode="incremental"`` it is ``Q_0 + k d`` as well (the wheel's load; the element's force
    is ``k d`` only): the load a creep law saturates at.
    """
    _check(mode, width)
    u = Q0 + k * sp.sympify(deflection)
    return _ramp(u, width) if mode == "unilateral" else u


def wheel_load(deflection: Any, rate: Any, *, Q0: Any, k: Any, c: Any, mode: str = "static",
               width: Any = None) -> tuple[sp.Expr, sp.Expr]:
    r"""``(element force, wheel load Q)`` of a track-bed element at deflection ``d`` and rate ``d'``.

    Parameters
    ----------
    deflection, rate : sympy expressions
        ``d`` (m, > 0 closing: the approach minus the vertical irregularity) and ``d'``.
    Q0, k, c : sympy expressions or floats
        Static wheel load (N), the element's stiffness (N/m) and damping (N s/m).
    mode : {"incremental", "static", "unilateral"}
        ``"incremental"``: force ``k d + c d'`` (the static load left out of the potential: the
        freight car before session 8), load ``Q_0 + k d + c d'``; ``"static"``: force = load =
        ``Q_0 + k d + c d'`` (bilateral: may go negative); ``"unilateral"``: force = load =
        ``rho(Q_0 + k d) + c d' sigma(Q_0 + k d)`` (module docstring), lift-off where the elastic
        load reaches 0 (its damping part may still make ``Q`` negative in a fast unloading).
    width : float or sympy expression
        Smoothing width ``w`` (N) of the unilateral load; required for ``"unilateral"`` only.

    Returns
    -------
    (F, Q) : the element's force (its potential and damping act on ``d``) and the wheel's load.
    """
    _check(mode, width)
    for name, val, strict in (("Q0", Q0, True), ("k", k, False), ("c", c, False)):
        x = sp.sympify(val)
        if x.is_number and not (float(x) > 0 if strict else float(x) >= 0):
            raise TrackError(f"wheel_load: {name} = {val!r} must be {'> 0' if strict else '>= 0'} "
                             f"(the static wheel load in N, the track bed's stiffness in N/m and damping in N s/m)")
    d, v = sp.sympify(deflection), sp.sympify(rate)
    if mode == "incremental":
        return k * d + c * v, Q0 + k * d + c * v
    if mode == "static":
        Q = Q0 + k * d + c * v
        return Q, Q
    u = Q0 + k * d
    Q = _ramp(u, width) + c * v * (1 + u / sp.sqrt(u ** 2 + width ** 2)) / 2
    return Q, Q


def _check(mode: str, width: Any) -> None:
    if mode not in NORMAL_MODES:
        raise TrackError(f"wheel_load: mode must be one of {', '.join(map(repr, NORMAL_MODES))}, got {mode!r}")
    if mode == "unilateral":
        if width is None:
            raise TrackError("wheel_load: mode='unilateral' needs width= (N), the lift-off smoothing")
        w = sp.sympify(width)
        if w.is_number and not float(w) > 0:
            raise TrackError(f"wheel_load: width = {width!r} N must be > 0")
