"""One-sided Hertz contact: ``F = C_H max(0, delta)^(3/2)``."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import sympy as sp

from lagrange_gen.components import ForceLaw, quantity, register

__all__ = ["Hertz"]


@register
@dataclass
class Hertz(ForceLaw):
    r"""One-sided Hertz contact with loss of contact.

    .. math:: F(\delta) = C_H \max(0, \delta)^{3/2}

    The element's deflection ``delta`` is the *penetration* (positive when the bodies
    overlap), so the force pushes them apart (it acts to reduce ``delta``, as every
    ``element(force=...)`` law does).  For ``delta <= 0`` the bodies are apart and the force is
    exactly zero: contact is lost and regained without any smoothing.  The law is written with
    ``Max`` so that it stays an exact expression sympy can differentiate
    (``dF/d delta = 3/2 C_H max(0, delta)^{1/2}``, continuous).  The derivation writes ``max`` as a
    ``Piecewise`` (its switch a located event); the code generator compares the branch's condition
    on the power's base itself (:mod:`lagrange_gen.codegen.domains`), so the power is never taken
    of a negative computed base, on the switch included.

    Parameters
    ----------
    C_H : float, (float, str) or sympy expression
        Hertz contact constant in N/m^(3/2) (e.g. ``(1.2e5, "N/mm**1.5")``), > 0.  For two
        elastic bodies touching at one point, ``C_H = 4/3 E* sqrt(R*)`` with the contact
        modulus ``E*`` and the effective radius ``R*`` (Johnson, eq. 4.22).

    Notes
    -----
    Closed forms used by the tests: under a static load ``W`` the deflection is
    ``(W / C_H)^(2/3)`` (:meth:`static_deflection`); a mass ``m`` dropped from rest at a height
    ``h`` above first contact, under gravity ``g``, reaches the largest penetration
    ``delta_max`` with ``m g (h + delta_max) = 2/5 C_H delta_max^(5/2)`` (energy) and, without
    damping, rebounds to ``h``.

    Source: H. Hertz, Ueber die Beruehrung fester elastischer Koerper, J. reine angew. Math. 92
    (1882); K. L. Johnson, Contact Mechanics (1985), sec. 4.2.  Issue 12, section 2.
    """

    C_H: Any
    name: ClassVar[str] = "hertz"
    units: ClassVar[dict[str, str]] = {"C_H": "N/m**(3/2)"}

    def __post_init__(self) -> None:
        self.C_H = quantity(self.C_H, self.units["C_H"], "Hertz contact C_H", positive=True)

    @classmethod
    def example(cls) -> "Hertz":
        """A stiff steel-like contact, ``C_H = 1e9 N/m^(3/2)``."""
        return cls(C_H=1.0e9)

    def force(self, d: sp.Expr, v: sp.Expr) -> sp.Expr:
        """``C_H max(0, d)^(3/2)``; the rate ``v`` is unused."""
        return self.C_H * sp.Max(sp.S.Zero, d) ** sp.Rational(3, 2)

    def static_deflection(self, load):
        """The penetration ``(load / C_H)^(2/3)`` under a static ``load`` (N, > 0)."""
        w = quantity(load, "N", "Hertz static_deflection load", positive=True)
        return (w / self.C_H) ** sp.Rational(2, 3) if isinstance(self.C_H, sp.Basic) else (w / self.C_H) ** (2.0 / 3.0)
