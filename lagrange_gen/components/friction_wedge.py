"""Friction wedge of a freight bogie: Coulomb friction phi0 P_K / 4, smoothed with tanh."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import sympy as sp

from lagrange_gen.components import ForceLaw, quantity, register

__all__ = ["FrictionWedge"]


@register
@dataclass
class FrictionWedge(ForceLaw):
    r"""Friction-wedge damping of a three-piece bogie, with the freight car's smoothing.

    .. math:: F(\dot d) = F_c \tanh(\dot d / v_f), \qquad F_c = \varphi_0 P_K / 4

    ``phi0 = 4 F_cz / P_K`` is the relative friction coefficient of the wedges (friction force
    per spring nest over a quarter of the body weight ``P_K = m g``; four nests per car), as in
    ``examples/freight_18_9996.py``.  Smoothing choices (the same as that file): Coulomb's
    ``F_c sign(v)`` becomes ``F_c tanh(v / v_f)``; ``v_f`` (default 0.01 m/s) is the rate at
    which 76 % of the friction force is reached; below it the wedge acts as a viscous damper of
    slope ``F_c / v_f`` (the small-amplitude friction damping of the linearisation), above
    ``3 v_f`` it is within 0.5 % of Coulomb.  No stick-slip state: the wedge never locks, so
    a spring nest under a friction force smaller than ``F_c`` creeps at a rate ``< v_f``.

    Parameters
    ----------
    phi0 : float or sympy expression
        Relative friction coefficient ``4 F_cz / P_K`` (-), > 0 (0.12 in the freight file).
    P_K : float, (float, str) or sympy expression
        Weight of the body with cargo (N), > 0.
    v_f : float, (float, str) or sympy expression
        Smoothing velocity (m/s), > 0.

    Notes
    -----
    Source: the central suspension of the 18-9996 freight car (seed 001 as rebuilt in
    ``examples/freight_18_9996.py``, docs/studies/freight_18_9996.md: ``S_cz = K_cz D + F_cz
    tanh(D'/v_f)``, ``F_cz = phi0 P_K / 4``); issue 12, section 2.
    """

    phi0: Any
    P_K: Any
    v_f: Any = 0.01
    name: ClassVar[str] = "friction_wedge"
    units: ClassVar[dict[str, str]] = {"phi0": "1", "P_K": "N", "v_f": "m/s"}

    def __post_init__(self) -> None:
        self.phi0 = quantity(self.phi0, "1", "FrictionWedge phi0", positive=True)
        self.P_K = quantity(self.P_K, "N", "FrictionWedge P_K", positive=True)
        self.v_f = quantity(self.v_f, "m/s", "FrictionWedge v_f", positive=True)

    @classmethod
    def example(cls) -> "FrictionWedge":
        """The freight car's default: ``phi0 = 0.12``, a 80 t car (``P_K = 80e3 * 9.81 N``)."""
        return cls(phi0=0.12, P_K=80.0e3 * 9.81)

    @property
    def friction_force(self):
        """``F_c = phi0 P_K / 4`` (N)."""
        return self.phi0 * self.P_K / 4

    def force(self, d: sp.Expr, v: sp.Expr) -> sp.Expr:
        """``phi0 P_K / 4 tanh(v / v_f)``; the deflection is unused."""
        return self.friction_force * sp.tanh(v / self.v_f)
