"""Seed 000's shear (lateral/longitudinal) Berg air spring (eqs. 4-5) and Haupt-Sedlan bush (eq. 9)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import sympy as sp

from lagrange_gen.components import Component, quantity, register_component

__all__ = ["HauptSedlanBush", "BergShearAirSpring", "haupt_sedlan_branch"]


def haupt_sedlan_branch(model, name: str, deflection, k_h, c_h, zeta, v_eps) -> str:
    r"""Add the Haupt-Sedlan branch (Fig. 11) on ``deflection``; return its spring's element name.

    .. math::

        k_h (r - x_2) = \frac{c_h \dot x_2}{\sqrt{\dot r^2 + v_\epsilon^2} - v_\epsilon + \zeta}

    ``<name>_x2`` is a half DOF (massless, damped); ``<name>_hs_spring`` is the spring
    ``k_h (r - x_2)`` on ``r = deflection`` and ``<name>_hs_visco`` the viscoelastic load on
    ``x_2``.  ``|r'|`` is smoothed as in :class:`~lagrange_gen.components.BergAirSpring`.
    """
    t = model.t
    r = sp.sympify(deflection)
    x2 = model.coordinate(f"{name}_x2")
    speed = sp.sqrt(r.diff(t) ** 2 + v_eps ** 2) - v_eps
    model.element(f"{name}_hs_spring", deflection=r - x2, stiffness=k_h)
    model.load(f"{name}_hs_visco", along=x2, force=-c_h * x2.diff(t) / (speed + zeta))
    return f"{name}_hs_spring"


@register_component
@dataclass
class HauptSedlanBush(Component):
    r"""Rubber bush: a linear spring in parallel with the Haupt-Sedlan viscoelastic branch (seed 000, eq. 9).

    .. math::

        F = F_0 + K r + k_h (r - x_2), \qquad
        k_h (r - x_2) = \frac{c_h\,\dot x_2}{|\dot r| + \zeta}

    ``r`` is the bush's radial deflection (the ``deflection`` given to :meth:`attach`), ``x_2``
    the Haupt-Sedlan node ``<name>_x2`` (a half DOF).  ``|r'|`` is smoothed to
    ``sqrt(r'^2 + v_eps^2) - v_eps`` (exact at rest, differentiable at 0).

    Parameters
    ----------
    K : float, (float, str) or sympy expression
        Static radial stiffness (N/m).
    k_h : float, ...
        Haupt-Sedlan spring (N/m).
    c_h : float, ...
        Haupt-Sedlan coefficient (N; ``c x2'/(|r1'| + zeta)`` is a force, so Table 4's
        "3.8 kN s/m" is read as 3800 N).
    zeta : float, ...
        Rate constant (m/s).
    preload : float, ...
        Constant force at zero deflection (N).
    v_eps : float
        Smoothing rate of ``|r'|`` (m/s).

    Notes
    -----
    :meth:`seed000_link` holds Table 4 (k_h = 9 kN/mm, c_h = 3.8 kN, zeta = 0.00063 m/s,
    K_radial = 2222.2 N/mm).  Source: H. Sayyaadi, N. Shokouhi, Int. J. Mech. Sci. 51 (2009)
    222-232, eq. 9, Table 4; Haupt & Sedlan (2001).
    """

    K: Any
    k_h: Any
    c_h: Any
    zeta: Any = 0.00063
    preload: Any = 0.0
    v_eps: float = 1.0e-4
    name: ClassVar[str] = "haupt_sedlan_bush"
    units: ClassVar[dict[str, str]] = {"K": "N/m", "k_h": "N/m", "c_h": "N", "zeta": "m/s",
                                       "preload": "N", "v_eps": "m/s"}

    def __post_init__(self) -> None:
        w = type(self).__name__
        self.K = quantity(self.K, "N/m", f"{w} K")
        self.k_h = quantity(self.k_h, "N/m", f"{w} k_h", positive=True)
        self.c_h = quantity(self.c_h, "N", f"{w} c_h", positive=True)
        self.zeta = quantity(self.zeta, "m/s", f"{w} zeta", positive=True)
        self.preload = quantity(self.preload, "N", f"{w} preload")
        self.v_eps = quantity(self.v_eps, "m/s", f"{w} v_eps", positive=True)

    @classmethod
    def seed000_link(cls, n_series: int = 1, **changes) -> "HauptSedlanBush":
        """Table 4's connection-link bush; ``n_series`` equal bushes in series as one (stiffnesses
        and ``c_h`` divided by ``n_series``)."""
        n = float(n_series)
        vals = dict(K=2222.2e3 / n, k_h=9e6 / n, c_h=3800.0 / n, zeta=0.00063)
        vals.update(changes)
        return cls(**vals)

    @classmethod
    def example(cls) -> "HauptSedlanBush":
        """Table 4's bush."""
        return cls.seed000_link()

    def attach(self, model, name: str, deflection) -> sp.Expr:
        """Declare ``<name>_x2`` (half DOF), the elements ``<name>_K`` (with the preload) and
        ``<name>_hs_spring`` and the load ``<name>_hs_visco``; return ``F`` on ``deflection``."""
        r = sp.sympify(deflection)
        pre = self.preload
        model.element(f"{name}_K", deflection=r, stiffness=self.K,
                      force=(lambda d, v: pre) if pre != 0 else None)
        hs = haupt_sedlan_branch(model, name, r, self.k_h, self.c_h, self.zeta, self.v_eps)
        return model.force_of(f"{name}_K") + model.force_of(hs)


@register_component
@dataclass
class BergShearAirSpring(Component):
    r"""Lateral or longitudinal Berg air spring with the Haupt-Sedlan part (seed 000, eqs. 4-5).

    .. math::

        F_w = K_{ew} w + K_{vw} (w - u) + k_h (w - x_2), \qquad
        C_w \dot u = K_{vw} (w - u), \qquad
        k_h (w - x_2) = \frac{c_h \dot x_2}{|\dot w| + \zeta}, \qquad w = x, y

    ``w`` is the shear deflection of the spring (top against bottom, the ``deflection`` given to
    :meth:`attach`).  Internal coordinates, both half DOF: ``<name>_u`` (the node between the
    volume spring ``K_vw`` and the air-flow damper ``C_w``) and ``<name>_x2`` (Haupt-Sedlan).
    The paper's eq. (4) also carries a term ``K_ewx w chi`` (garbled; a coupling with the
    tilt ``chi`` of Fig. 10, "approximated by 0.7 (K + load)") for which no value is printed:
    it is left out.

    Parameters
    ----------
    Kew, Kvw : float, (float, str) or sympy expression
        Effective and volume shear stiffness (N/m).
    Cw : float, ...
        Air-flow damping (N s/m).
    k_h, c_h, zeta : float, ...
        Haupt-Sedlan spring (N/m), coefficient (N; the caption's "1.52 kN s/m" read as
        1520 N) and rate constant (m/s).
    v_eps : float
        Smoothing rate of ``|w'|`` (m/s).

    Notes
    -----
    :meth:`seed000` holds the Fig. 16 caption (lateral): K_ey = 154 kN/m, K_vy = 82.26 kN/m,
    C_y = 1.109 kN s/m, k_h = 96 kN/m, c_h = 1.52 kN, zeta = 0.00063 m/s.  The paper prints
    no longitudinal values; ``seed000()`` is also used for x (ASSUMED: a bellows is
    isotropic in shear).  Source: H. Sayyaadi, N. Shokouhi, Int. J. Mech. Sci. 51 (2009)
    222-232, eqs. 4-5, Figs. 10, 12, 16; A. Berg (1998).
    """

    Kew: Any
    Kvw: Any
    Cw: Any
    k_h: Any = 0.0
    c_h: Any = 0.0
    zeta: Any = 0.00063
    v_eps: float = 1.0e-4
    name: ClassVar[str] = "berg_shear_air_spring"
    units: ClassVar[dict[str, str]] = {"Kew": "N/m", "Kvw": "N/m", "Cw": "N*s/m", "k_h": "N/m",
                                       "c_h": "N", "zeta": "m/s", "v_eps": "m/s"}

    def __post_init__(self) -> None:
        w = type(self).__name__
        for f in ("Kew", "Kvw", "Cw"):
            setattr(self, f, quantity(getattr(self, f), self.units[f], f"{w} {f}", positive=True))
        self.k_h = quantity(self.k_h, "N/m", f"{w} k_h")
        self.c_h = quantity(self.c_h, "N", f"{w} c_h")
        self.zeta = quantity(self.zeta, "m/s", f"{w} zeta", positive=True)
        self.v_eps = quantity(self.v_eps, "m/s", f"{w} v_eps", positive=True)

    @classmethod
    def seed000(cls, **changes) -> "BergShearAirSpring":
        """Fig. 16's lateral air spring (also used longitudinally, see the class notes)."""
        vals = dict(Kew=154e3, Kvw=82.26e3, Cw=1109.0, k_h=96e3, c_h=1520.0, zeta=0.00063)
        vals.update(changes)
        return cls(**vals)

    @classmethod
    def example(cls) -> "BergShearAirSpring":
        """The seed-000 lateral air spring."""
        return cls.seed000()

    def relaxation_rate(self) -> float:
        """``K_vw / C_w`` (1/s), the rate of the volume branch's node."""
        return float(self.Kvw) / float(self.Cw)

    def attach(self, model, name: str, deflection) -> sp.Expr:
        """Declare ``<name>_u`` and ``<name>_x2`` (half DOF), the elements ``<name>_Kew``,
        ``<name>_Kvw``, ``<name>_Cw``, ``<name>_hs_spring`` and the load ``<name>_hs_visco``;
        return ``F_w`` on ``deflection``."""
        w = sp.sympify(deflection)
        u = model.coordinate(f"{name}_u")
        model.element(f"{name}_Kew", deflection=w, stiffness=self.Kew)
        model.element(f"{name}_Kvw", deflection=w - u, stiffness=self.Kvw)
        model.element(f"{name}_Cw", deflection=u, damping=self.Cw)
        parts = [f"{name}_Kew", f"{name}_Kvw"]
        if self.k_h != 0:
            parts.append(haupt_sedlan_branch(model, name, w, self.k_h, self.c_h, self.zeta, self.v_eps))
        return sum((model.force_of(p) for p in parts), sp.S.Zero)
