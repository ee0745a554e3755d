"""``DryFriction``: Coulomb friction with true stick (a constraint while stuck), no smoothing velocity."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import sympy as sp

from lagrange_gen.common.errors import ModelError

__all__ = ["DryFriction", "StickSlip"]


class StickSlip(sp.Function):
    """The force of a :class:`DryFriction` element before its modes are known: ``StickSlip(v, F_s, F_k)``.

    ``v`` the element's rate, ``F_s`` and ``F_k`` its static and kinetic limits (N, non-negative
    expressions).  The derivation (:func:`lagrange_gen.derivation.derive.derive`) replaces it by the friction
    force of the element's mode (:mod:`lagrange_gen.derivation.nonsmooth`): ``F_k`` against the rate while
    slipping, the multiplier of the stuck rate while stuck.  It never reaches generated code.
    """

    nargs = 3

    @classmethod
    def eval(cls, v, fs, fk):  # noqa: D102  (kept unevaluated)
        return None


def _limit(value: Any, what: str) -> sp.Expr:
    """A limit (force or coefficient) as a sympy expression; a number is checked (finite, >= 0)."""
    if isinstance(value, (bool, str)) or value is None:
        raise ModelError(f"DryFriction: {what} must be a number or a sympy expression, got {value!r}")
    try:
        e = sp.sympify(value)
    except (sp.SympifyError, TypeError, ValueError):
        raise ModelError(f"DryFriction: {what} must be a number or a sympy expression, got {value!r}") from None
    if e.is_number:
        try:
            x = float(e)
        except TypeError:
            raise ModelError(f"DryFriction: {what} must be real, got {value!r}") from None
        if not math.isfinite(x):
            raise ModelError(f"DryFriction: {what} must be finite, got {value!r}")
        if x < 0:
            raise ModelError(f"DryFriction: {what} must be non-negative, got {x:g}")
    return e


@dataclass
class DryFriction:
    r"""Dry (Coulomb) friction with true stick.

    .. math::

        \text{slip: } F = F_k \operatorname{sign}(v), \qquad
        \text{stick: } v = 0,\ |F| \le F_s,

    with ``F`` the force that acts to reduce the element's deflection ``d`` (``v = d'``).  Without
    ``normal``, ``static`` and ``kinetic`` are the limits ``F_s``, ``F_k`` in N; with ``normal=N``
    (an expression of the state, inputs and time, positive in compression) they are friction
    coefficients and the limits are ``F_s = static max(N, 0)``, ``F_k = kinetic max(N, 0)``: at
    lift-off the friction vanishes, it never reverses.

    Stick: the element's rate is held at zero (a velocity constraint ``G q' + b = 0`` with ``G =
    dd/dq``) and ``F`` is its multiplier, solved with the mass matrix at each evaluation
    (``[M G^T; G 0]``).  Stick ends when ``|F|`` would exceed ``F_s``; slip ends when ``v`` crosses
    zero and the force needed to stay stuck is within ``F_s`` (otherwise the rate reverses).
    ``model.force_of(name)`` is ``F`` in both modes.  Several contacts switching at once are
    resolved together (:mod:`lagrange_gen.runtime.eventloop`).

    Parameters
    ----------
    static, kinetic : float or sympy expression
        Limits (N), or coefficients (dimensionless) with ``normal``; numbers must be finite,
        non-negative and ``static >= kinetic``.
    normal : sympy expression, optional
        The normal force (N), positive in compression.

    Source: Coulomb's law with Leine & Nijmeijer's switch conditions (*Dynamics and Bifurcations
    of Non-Smooth Mechanical Systems*, 2004, ch. 2), as the design note
    ``constraints-and-events.md`` fixes them.
    """

    static: Any
    kinetic: Any
    normal: Any = None

    name = "dry_friction"
    units = {"static": "N", "kinetic": "N"}

    def __post_init__(self) -> None:
        self.static = _limit(self.static, "static")
        self.kinetic = _limit(self.kinetic, "kinetic")
        if self.static.is_number and self.kinetic.is_number and float(self.static) < float(self.kinetic):
            raise ModelError(f"DryFriction: the static limit {float(self.static):g} is below the kinetic one "
                             f"{float(self.kinetic):g}; static >= kinetic")
        if self.normal is not None:
            try:
                self.normal = sp.sympify(self.normal)
            except (sp.SympifyError, TypeError, ValueError):
                raise ModelError(f"DryFriction: normal must be a sympy expression, got {self.normal!r}") from None
            if self.normal.is_number and not math.isfinite(float(self.normal)):
                raise ModelError(f"DryFriction: normal must be finite, got {self.normal!r}")

    def limits(self) -> tuple[sp.Expr, sp.Expr]:
        """``(F_s, F_k)`` in N: the limits, or the coefficients times ``max(N, 0)``."""
        if self.normal is None:
            return self.static, self.kinetic
        n = sp.Max(self.normal, 0)
        return self.static * n, self.kinetic * n

    def __call__(self, d, v) -> sp.Expr:
        """The element's force placeholder ``StickSlip(v, F_s, F_k)`` (see :class:`StickSlip`)."""
        fs, fk = self.limits()
        return StickSlip(sp.sympify(v), fs, fk)

    def parameters(self) -> dict:
        """The law's parameters (SI), by name."""
        return {"static": self.static, "kinetic": self.kinetic, "normal": self.normal}

    @classmethod
    def example(cls) -> "DryFriction":
        """The stick-slip oscillator's belt contact of the tests: 6 N static, 4 N kinetic."""
        return cls(static=6.0, kinetic=4.0)
