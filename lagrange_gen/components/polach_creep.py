"""Polach's creep-force law: Kalker's slope at small creepage, saturation at mu Q."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import sympy as sp

from lagrange_gen.common.errors import ModelError
from lagrange_gen.components import ForceLaw, number, quantity, register

__all__ = ["PolachCreep", "polach_force"]


def polach_force(xi, Q, mu, f, k_A=1.0, k_S=1.0):
    r"""Polach's creep force for the creepage ``xi`` (sympy or numbers).

    .. math::
        F = \frac{2 Q \mu}{\pi}\Big(\frac{k_A \varepsilon}{1 + (k_A \varepsilon)^2}
            + \arctan(k_S \varepsilon)\Big), \qquad \varepsilon = \frac{\pi f \xi}{4 Q \mu}

    ``f`` is Kalker's creep coefficient (N); ``epsilon`` is Polach's gradient of the tangential
    stress, ``(2/3) C pi a^2 b xi / (Q mu)`` with ``C = 3/8 G c_jj / a``.  Small ``xi``:
    ``F = (k_A + k_S)/2 f xi`` (Kalker's for ``k_A = k_S = 1``); large: ``F -> mu Q``.
    """
    eps = sp.pi * f * xi / (4 * Q * mu)
    return 2 * Q * mu / sp.pi * (k_A * eps / (1 + (k_A * eps) ** 2) + sp.atan(k_S * eps))


@register
@dataclass
class PolachCreep(ForceLaw):
    r"""Polach's nonlinear creep force for a pure-velocity creepage, saturating at ``mu Q``.

    .. math::
        F = \frac{2 Q \mu}{\pi}\Big(\frac{k_A \varepsilon}{1 + (k_A \varepsilon)^2}
            + \arctan(k_S \varepsilon)\Big), \quad \varepsilon = \frac{\pi f}{4 Q \mu}\frac{\dot d}{V}

    The element's rate is the slip velocity, ``xi = v / V`` the creepage (as in
    :class:`~lagrange_gen.components.kalker_creep.KalkerCreep`); the force opposes the slip.
    Limits (tested): ``dF/dxi(0) = (k_A + k_S)/2 f`` (Kalker's linear slope when
    ``k_A = k_S = 1``), ``F -> mu Q`` as ``xi -> infinity``.  For creepages with a position
    term use :func:`polach_force` in a ``model.load``.

    Parameters
    ----------
    f : float, (float, str) or sympy expression
        Kalker creep coefficient (N), > 0.
    Q : float, (float, str) or sympy expression
        Wheel load (N), > 0.
    mu : float
        Coefficient of friction (-), > 0.
    V : float, (float, str) or sympy expression
        Rolling speed (m/s), > 0.
    k_A, k_S : float
        Polach's reduction factors in the adhesion and slip areas (-), ``0 < k_A <= k_S <= 1``;
        1 (default) for a dry, clean contact.

    Notes
    -----
    Friction constant in the slip velocity (Polach's falling-friction extension is not
    included).  Source: O. Polach, A fast wheel-rail forces calculation computer code, Veh.
    Syst. Dyn. Suppl. 33 (1999) 728-739; seed 000 computes its contact forces with it.
    """

    f: Any
    Q: Any
    mu: Any
    V: Any
    k_A: float = 1.0
    k_S: float = 1.0
    name: ClassVar[str] = "polach_creep"
    units: ClassVar[dict[str, str]] = {"f": "N", "Q": "N", "mu": "1", "V": "m/s"}

    def __post_init__(self) -> None:
        self.f = quantity(self.f, "N", "PolachCreep f", positive=True)
        self.Q = quantity(self.Q, "N", "PolachCreep Q", positive=True)
        self.mu = quantity(self.mu, "1", "PolachCreep mu", positive=True)
        self.V = quantity(self.V, "m/s", "PolachCreep V", positive=True)
        self.k_A = number(self.k_A, "PolachCreep k_A")
        self.k_S = number(self.k_S, "PolachCreep k_S")
        if not 0.0 < self.k_A <= self.k_S <= 1.0:
            raise ModelError(f"PolachCreep: need 0 < k_A <= k_S <= 1, got k_A={self.k_A}, k_S={self.k_S}")

    @classmethod
    def example(cls) -> "PolachCreep":
        """A wheel: ``f = 8 MN``, ``Q = 80 kN``, ``mu = 0.3``, ``V = 20 m/s``."""
        return cls(f=8.0e6, Q=8.0e4, mu=0.3, V=20.0)

    def force(self, d: sp.Expr, v: sp.Expr) -> sp.Expr:
        """Polach's force at the creepage ``v / V``."""
        return polach_force(v / self.V, self.Q, self.mu, self.f, self.k_A, self.k_S)
