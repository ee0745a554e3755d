"""Berg air spring with a Haupt-Sedlan viscoelastic part (seed 000, eqs. 2-3), and Presthus' eq. 6."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import sympy as sp

from lagrange_gen.components import Component, number, quantity, register_component

__all__ = ["BergAirSpring", "presthus", "SEED000_TABLE2", "P_ATM"]

P_ATM = 101325.0
"""Atmospheric pressure p_a (Pa) used for the preload (p0 - pa) Ae."""

SEED000_TABLE2: dict[str, float] = {
    "l_s": 3.2, "A_s": 0.001359, "A_e": 0.291, "p0": 3.806e5, "rho": 4.523,
    "V_r0": 0.04, "V_b0": 0.064, "k_t": 3.4727, "K_aux": 8234e3,
}
"""Seed 000, Table 2 (SI): pipe length and section, effective area, absolute pressure, air
density at p0, reservoir and bag volumes (printed "m2", read as m^3), pipe loss coefficient,
auxiliary (emergency) spring stiffness."""


def presthus(l_s: float, A_s: float, A_e: float, p0: float, rho: float, V_r0: float, V_b0: float,
             k_t: float, K_aux: float, n: float = 1.4, pg_dAe_dz: float = 0.0,
             p_a: float = P_ATM) -> dict[str, float]:
    r"""Berg air-spring parameters from the air-spring geometry (Presthus; seed 000, eq. 6).

    .. math::

        M = l_s A_s \rho \Big(\frac{A_e}{A_s}\frac{V_{r0}}{V_{b0}+V_{r0}}\Big)^2, \quad
        K_{ez} = \Big(\frac{1}{p_0 A_e^2 n/(V_{b0}+V_{r0}) + p_g\,dA_e/dz} + \frac{1}{K_{aux}}\Big)^{-1}

        K_{vz} = \Big(\frac{1}{p_0 A_e^2 n/V_{b0} + p_g\,dA_e/dz} + \frac{1}{K_{aux}}\Big)^{-1} - K_{ez},
        \quad C_{z,2} = \tfrac12 \rho k_t A_s \Big(\frac{A_e}{A_s}\frac{V_{r0}}{V_{b0}+V_{r0}}\Big)^{3}

    Parameters
    ----------
    l_s, A_s : float
        Connecting-pipe length (m) and cross-section (m^2).
    A_e : float
        Effective area (m^2).
    p0, p_a : float
        Absolute air pressure and atmospheric pressure (Pa).
    rho : float
        Air density at p0 (kg/m^3).
    V_r0, V_b0 : float
        Reservoir and bag volumes (m^3).
    k_t : float
        Pipe loss coefficient (-).
    K_aux : float
        Auxiliary spring stiffness in series (N/m).
    n : float
        Polytropic index; not in the paper's Table 2 (ASSUMED 1.4, adiabatic).
    pg_dAe_dz : float
        Gauge pressure times the effective-area slope (N/m); not given (ASSUMED 0).

    Returns
    -------
    dict
        ``M`` (kg), ``Kez``, ``Kvz`` (N/m), ``C_z2`` (N s^2/m^2, beta = 2), ``preload`` (N) =
        ``(p0 - p_a) A_e``.

    Notes
    -----
    With Table 2 (:data:`SEED000_TABLE2`) this gives M = 133.4 kg, Kez = 412 kN/m, Kvz = 237
    kN/m and the preload 81.27 kN.  The Fig. 14/15 captions use M = 198.385 kg, Kez = 461.629
    N/mm, Kvz = 351.185 N/mm and C_z,1.8 = 11.508 kN s/m^1.8: the paper estimates the parameters
    with eq. 6 "and then they are tuned based on the experimental data" (abstract; the
    ContiTech rig test, Fig. 13), so the captions' values, not eq. 6's, reproduce the measured
    loss angle and dynamic stiffness.  The tuned air mass is larger (the effective pipe length
    of the real installation, bends and the bag inlet, is longer than the 3.2 m pipe), and the
    tuned damping has beta = 1.8 instead of 2, so the two C values cannot be compared.
    """
    vals = {k: number(v, f"presthus {k}") for k, v in dict(
        l_s=l_s, A_s=A_s, A_e=A_e, p0=p0, rho=rho, V_r0=V_r0, V_b0=V_b0, k_t=k_t, K_aux=K_aux, n=n).items()}
    for k, v in vals.items():
        quantity(v, "1", f"presthus {k}", positive=True)
    g = vals["A_e"] / vals["A_s"] * vals["V_r0"] / (vals["V_b0"] + vals["V_r0"])
    pneu = vals["p0"] * vals["A_e"] ** 2 * vals["n"]
    kez = 1.0 / (1.0 / (pneu / (vals["V_b0"] + vals["V_r0"]) + pg_dAe_dz) + 1.0 / vals["K_aux"])
    kb = 1.0 / (1.0 / (pneu / vals["V_b0"] + pg_dAe_dz) + 1.0 / vals["K_aux"])
    return {
        "M": vals["l_s"] * vals["A_s"] * vals["rho"] * g ** 2,
        "Kez": kez,
        "Kvz": kb - kez,
        "C_z2": 0.5 * vals["rho"] * vals["k_t"] * vals["A_s"] * g ** 3,
        "preload": (vals["p0"] - number(p_a, "presthus p_a")) * vals["A_e"],
    }


@register_component
@dataclass
class BergAirSpring(Component):
    r"""Vertical Berg air spring with the Haupt-Sedlan viscoelastic part (seed 000, eqs. 2-3).

    .. math::

        M \ddot w_s = K_{vz}(z - w_s) - C_{z\beta}\,|\dot w_s|^\beta \operatorname{sign}\dot w_s,
        \qquad k_h (z - x_2) = \frac{c_h\,\dot x_2}{|\dot z| + \zeta}

        F_z = F_0 + K_{ez} z + K_{vz}(z - w_s) + k_h (z - x_2)

    ``z`` is the spring's compression (the ``deflection`` given to :meth:`attach`), ``F_z`` the
    force it pushes the two ends apart with.  Internal coordinates: the air-mass displacement
    ``<name>_ws`` (mass ``M``, a full DOF) and the Haupt-Sedlan node ``<name>_x2`` (no mass,
    damped: a half DOF).  Haupt-Sedlan (Fig. 11): a spring ``k_h`` in series with the
    viscoelastic element of coefficient ``c_h / (|x1'| + zeta)`` (eq. 2); in series, its force
    equals the spring's, so eq. 3's ``c x2'/(|z'| + zeta)`` is written as ``k_h (z - x2)``.  The
    half-DOF equation is linear in ``x2'`` as the solver needs.

    Smoothing (documented choice): ``|v|^beta sign(v)`` is replaced by
    ``v (v^2 + v_eps^2)^((beta-1)/2)``, equal to it for ``|v| >> v_eps`` (relative error
    below 1 % for ``|v| > 10 v_eps``), smooth at 0, with the small-rate slope
    ``C v_eps^(beta-1)``.  ``|z'|`` in the Haupt-Sedlan element is replaced by
    ``sqrt(z'^2 + v_eps^2) - v_eps``: exact at rest (the damping there stays ``c_h / zeta``),
    within ``v_eps`` of ``|z'|`` everywhere, and differentiable at ``z' = 0`` (the Jacobian
    the implicit solvers and the linearisation need; ``Abs`` has none there).

    Parameters
    ----------
    Kez, Kvz : float, (float, str) or sympy expression
        Effective-area and volume stiffness (N/m).
    M : float, ...
        Air mass (kg).
    C_beta : float, ...
        Air-flow damping coefficient (N (s/m)^beta).
    beta : float
        Its exponent (-), 1.8 in seed 000.
    k_h : float, ...
        Haupt-Sedlan spring (N/m).
    c_h : float, ...
        Haupt-Sedlan coefficient (N: ``c x2'/(|x1'| + zeta)`` is a force; the caption prints
        "1.52 kN s/m", read as 1520 N).
    zeta : float, ...
        Haupt-Sedlan rate constant (m/s).
    preload : float, ...
        Static force ``(p0 - pa) Ae`` (N).
    v_eps : float
        Smoothing rate of the ``|v|^beta`` damper (m/s), default 1e-4.

    Notes
    -----
    :meth:`seed000` holds the Fig. 14/15 caption values with the preload of Table 2.
    Source: H. Sayyaadi, N. Shokouhi, Int. J. Mech. Sci. 51 (2009) 222-232, eqs. 2, 3, 6,
    Table 2, Figs. 11, 14, 15; A. Berg, Veh. Syst. Dyn. 29 (1998); Haupt & Sedlan (2001).
    """

    Kez: Any
    Kvz: Any
    M: Any
    C_beta: Any
    beta: float = 1.8
    k_h: Any = 0.0
    c_h: Any = 0.0
    zeta: Any = 1.0e-3
    preload: Any = 0.0
    v_eps: float = 1.0e-4
    name: ClassVar[str] = "berg_air_spring"
    units: ClassVar[dict[str, str]] = {"Kez": "N/m", "Kvz": "N/m", "M": "kg", "k_h": "N/m",
                                       "c_h": "N", "zeta": "m/s", "preload": "N", "v_eps": "m/s"}

    def __post_init__(self) -> None:
        w = "BergAirSpring"
        for f in ("Kez", "Kvz", "M"):
            setattr(self, f, quantity(getattr(self, f), self.units[f], f"{w} {f}", positive=True))
        self.beta = number(self.beta, f"{w} beta")
        if not 1.0 <= self.beta <= 3.0:
            from lagrange_gen.common.errors import ModelError
            raise ModelError(f"{w} beta: expected an exponent in [1, 3], got {self.beta}")
        self.C_beta = quantity(self.C_beta, "1", f"{w} C_beta (SI number, N (s/m)^beta)", positive=True) \
            if not isinstance(self.C_beta, sp.Basic) else self.C_beta
        self.k_h = quantity(self.k_h, "N/m", f"{w} k_h")
        self.c_h = quantity(self.c_h, "N", f"{w} c_h")
        self.zeta = quantity(self.zeta, "m/s", f"{w} zeta", positive=True)
        self.preload = quantity(self.preload, "N", f"{w} preload")
        self.v_eps = quantity(self.v_eps, "m/s", f"{w} v_eps", positive=True)

    @classmethod
    def seed000(cls, **changes) -> "BergAirSpring":
        """Seed 000's vertical air spring: the Fig. 14/15 captions, preload (p0 - pa) Ae of Table 2."""
        vals = dict(Kez=(461.629, "N/mm"), Kvz=(351.185, "N/mm"), M=198.385, C_beta=11508.0, beta=1.8,
                    k_h=96e3, c_h=1520.0, zeta=0.00063,
                    preload=(SEED000_TABLE2["p0"] - P_ATM) * SEED000_TABLE2["A_e"])
        vals.update(changes)
        return cls(**vals)

    @classmethod
    def example(cls) -> "BergAirSpring":
        """The seed-000 air spring."""
        return cls.seed000()

    def resonance_hz(self) -> float:
        """The air-mass resonance ``sqrt(Kvz / M) / (2 pi)`` (Hz)."""
        return math.sqrt(float(self.Kvz) / float(self.M)) / (2.0 * math.pi)

    def damper_force(self, v):
        """The smoothed ``C v (v^2 + v_eps^2)^((beta - 1)/2)`` (sympy or float)."""
        if isinstance(v, sp.Basic):
            return self.C_beta * v * (v ** 2 + self.v_eps ** 2) ** ((sp.Float(self.beta) - 1) / 2)
        return self.C_beta * v * (v * v + self.v_eps ** 2) ** ((self.beta - 1.0) / 2.0)

    def attach(self, model, name: str, deflection) -> sp.Expr:
        """Declare ``<name>_ws`` (mass M), ``<name>_x2`` (half DOF) and the elements
        ``<name>_Kez`` (with the preload), ``<name>_Kvz``, ``<name>_flow``, ``<name>_hs_spring``
        and the load ``<name>_hs_visco`` on ``x2``; return ``F_z`` (the sum of the forces on ``deflection``)."""
        t = model.t
        z = sp.sympify(deflection)
        ws = model.coordinate(f"{name}_ws")
        self._add_kinetic_energy(model, self.M * ws.diff(t) ** 2 / 2)
        pre = self.preload
        model.element(f"{name}_Kez", deflection=z, stiffness=self.Kez,
                      force=(lambda d, v: pre) if pre != 0 else None)
        model.element(f"{name}_Kvz", deflection=z - ws, stiffness=self.Kvz)
        model.element(f"{name}_flow", deflection=ws, force=lambda d, v: self.damper_force(v))
        parts = [f"{name}_Kez", f"{name}_Kvz"]
        if self.k_h != 0:
            x2 = model.coordinate(f"{name}_x2")
            zdot = z.diff(t)
            c_h, zeta, eps = self.c_h, self.zeta, self.v_eps
            speed = sp.sqrt(zdot ** 2 + eps ** 2) - eps  # smooth |z'| (see the class notes)
            model.element(f"{name}_hs_spring", deflection=z - x2, stiffness=self.k_h)
            # a load, not an element: its force depends on z' as well as on x2' (an element
            # force law sees only its own deflection and rate)
            model.load(f"{name}_hs_visco", along=x2, force=-c_h * x2.diff(t) / (speed + zeta))
            parts.append(f"{name}_hs_spring")
        return sum((model.force_of(p) for p in parts), sp.S.Zero)

