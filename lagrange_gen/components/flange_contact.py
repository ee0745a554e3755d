"""Flange contact as a stiff clearance: force only beyond the flangeway clearance."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import sympy as sp

from lagrange_gen.components import ForceLaw, quantity, register

__all__ = ["FlangeContact"]


@register
@dataclass
class FlangeContact(ForceLaw):
    r"""Flange contact: a stiff spring beyond a clearance, on one or both sides.

    .. math::
        F(d) = k\,\big(\max(0, d - g) - \max(0, -d - g)\big)

    with the flangeway clearance ``g`` (two-sided: the left and right flanges; one-sided:
    the first term only) and the contact stiffness ``k`` (rail + flange, lateral).  The
    deflection ``d`` is the lateral displacement of the wheelset relative to the track.
    ``smoothing = s > 0`` replaces ``max(0, x)`` by ``(x + sqrt(x^2 + s^2)) / 2`` (smooth
    corners, at most ``k s / 2`` from the exact law, at the corner itself; it leaks
    ``k (sqrt(g^2 + s^2) - g) / 2 ~ k s^2 / (4 g)`` inside the clearance, cancelled at
    ``d = 0`` for the two-sided law); ``s = 0`` (default) keeps the exact ``Max``.

    Parameters
    ----------
    k : float, (float, str) or sympy expression
        Contact stiffness (N/m), > 0.
    clearance : float, (float, str) or sympy expression
        Flangeway clearance ``g`` (m), >= 0.
    two_sided : bool
        Both flanges (default) or one.
    smoothing : float, (float, str)
        Corner width ``s`` (m), >= 0; default 0.

    Notes
    -----
    Typical values: ``g`` 6-10 mm, ``k`` ~ 1e7-1e8 N/m (e.g. Garg & Dukkipati).  Source: the
    flange-contact spring of linear wheelset models (V. K. Garg, R. V. Dukkipati, Dynamics of
    railway vehicle systems, 1984, ch. 5); issue 12, section 2.
    """

    k: Any
    clearance: Any
    two_sided: bool = True
    smoothing: Any = 0.0
    name: ClassVar[str] = "flange_contact"
    units: ClassVar[dict[str, str]] = {"k": "N/m", "clearance": "m", "smoothing": "m"}

    def __post_init__(self) -> None:
        self.k = quantity(self.k, "N/m", "FlangeContact k", positive=True)
        self.clearance = quantity(self.clearance, "m", "FlangeContact clearance")
        self.smoothing = quantity(self.smoothing, "m", "FlangeContact smoothing")
        from lagrange_gen.common.errors import ModelError
        for what in ("clearance", "smoothing"):
            val = getattr(self, what)
            if not isinstance(val, sp.Basic) and val < 0:
                raise ModelError(f"FlangeContact {what}: must be >= 0, got {val} m")
        self.two_sided = bool(self.two_sided)

    @classmethod
    def example(cls) -> "FlangeContact":
        """``k = 50 MN/m``, clearance 8 mm, two-sided, exact corners."""
        return cls(k=5.0e7, clearance=0.008)

    def _ramp(self, x):
        s = self.smoothing
        if isinstance(s, sp.Basic) or s > 0:
            return (x + sp.sqrt(x ** 2 + s ** 2)) / 2
        return sp.Max(sp.S.Zero, x)

    def force(self, d: sp.Expr, v: sp.Expr) -> sp.Expr:
        """``k (ramp(d - g) - ramp(-d - g))``; the rate ``v`` is unused."""
        g = self.clearance
        f = self._ramp(d - g)
        if self.two_sided:
            f = f - self._ramp(-d - g)
        return self.k * f
