"""Linear Kalker creep: creep forces proportional to the creepages (f11, f22, f23, f33 form)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import sympy as sp

from lagrange_gen.components import ForceLaw, quantity, register

__all__ = ["KalkerCreep", "kalker_linear"]


def kalker_linear(xi_x, xi_y, xi_sp, f11, f22, f23, f33):
    r"""Kalker's linear creep forces and spin moment on one wheel.

    .. math::
        F_x = -f_{11} \xi_x, \quad F_y = -f_{22} \xi_y - f_{23} \xi_{sp}, \quad
        M_z = f_{23} \xi_y - f_{33} \xi_{sp}

    Parameters
    ----------
    xi_x, xi_y : sympy expression or float
        Longitudinal and lateral creepages (-), e.g. ``xi_y = y'/V - psi`` for a wheelset.
    xi_sp : sympy expression or float
        Spin creepage (1/m).
    f11, f22 : float or sympy expression
        Longitudinal and lateral creep coefficients (N), ``G a b c11``, ``G a b c22``.
    f23 : float or sympy expression
        Lateral/spin coefficient (N m), ``G (ab)^(3/2) c23``.
    f33 : float or sympy expression
        Spin coefficient (N m^2), ``G (ab)^2 c33``.

    Returns
    -------
    tuple
        ``(F_x, F_y, M_z)`` acting on the wheel (N, N, N m), usable as ``model.load`` forces.
    """
    return (-f11 * xi_x, -f22 * xi_y - f23 * xi_sp, f23 * xi_y - f33 * xi_sp)


@register
@dataclass
class KalkerCreep(ForceLaw):
    r"""Linear Kalker creep force along one direction, for a pure-velocity creepage.

    .. math:: F = f\, \xi, \qquad \xi = \frac{\dot d}{V}

    The element's rate ``v = d'`` is the slip velocity in the creep direction (e.g. the
    longitudinal sliding velocity of a wheel on the rail), ``V`` the rolling speed, so the
    creepage is ``xi = v / V``; the force opposes the slip.  For creepages with a position
    term (the lateral ``y'/V - psi``) or spin, use :func:`kalker_linear` in a ``model.load``.

    Parameters
    ----------
    f : float, (float, str) or sympy expression
        Creep coefficient ``f11`` or ``f22`` (N), > 0 (e.g. ``G a b c11``).
    V : float, (float, str) or sympy expression
        Rolling speed (m/s), > 0.

    Notes
    -----
    Closed form tested: ``F = f v / V``; it is the small-creepage limit of
    :class:`~lagrange_gen.components.polach_creep.PolachCreep`.  Source: J. J. Kalker, Three-
    dimensional elastic bodies in rolling contact (1990); linear theory with the coefficients
    ``c_ij`` of Kalker's tables.  Issue 12, section 2.
    """

    f: Any
    V: Any
    name: ClassVar[str] = "kalker_creep"
    units: ClassVar[dict[str, str]] = {"f": "N", "V": "m/s"}

    def __post_init__(self) -> None:
        self.f = quantity(self.f, "N", "KalkerCreep f", positive=True)
        self.V = quantity(self.V, "m/s", "KalkerCreep V", positive=True)

    @classmethod
    def example(cls) -> "KalkerCreep":
        """``f = 8 MN`` (a wheel under ~ 80 kN), ``V = 20 m/s``."""
        return cls(f=8.0e6, V=20.0)

    def force(self, d: sp.Expr, v: sp.Expr) -> sp.Expr:
        """``f v / V``."""
        return self.f * v / self.V
