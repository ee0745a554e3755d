"""Nishimura air spring: bellows, bag volume and a reservoir behind an orifice (seed 004)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import sympy as sp

from lagrange_gen.components import Component, quantity, register_component

__all__ = ["NishimuraAirSpring", "SEED004_PER_BOGIE"]

SEED004_PER_BOGIE: dict[str, float] = {"ks": 1.16e6, "ksr": 4.88e5, "kt": 5.08e5, "Bsr": 3.5e5}
"""Seed 004's table, the same for each of the three bogies (ks1..3, ksr1..3, kt1..3, Bsr1..3), SI."""


@register_component
@dataclass
class NishimuraAirSpring(Component):
    r"""Vertical Nishimura air spring with its own half DOF (seed 004, Fig. 2b and Fig. 4).

    .. math::

        F = (k_t + k_s)\, z + k_{sr} (z - h), \qquad k_{sr} (z - h) = B_{sr}\, \dot h

    ``z`` is the spring's compression (the ``deflection`` given to :meth:`attach`), ``F`` the
    force pushing its ends apart.  ``k_t`` (bellows: change of effective area) and ``k_s`` (air
    volume of the bag) act on the full compression; the reservoir stiffness ``k_sr`` sits in
    series with the surge-pipe orifice damping ``B_sr``.  The internal coordinate ``<name>_h``
    is the orifice's stroke (compression carried by the damper): it has no mass and is damped,
    a half DOF, so three air springs give the paper's "16 full + 3 half DOF".  Dynamic
    stiffness (closed form, the tests' reference):

    .. math:: K(\omega) = k_t + k_s + \frac{k_{sr}\, i\omega B_{sr}}{k_{sr} + i\omega B_{sr}}

    from ``k_t + k_s`` (static, orifice open) to ``k_t + k_s + k_sr`` (orifice locked), corner
    frequency ``k_sr / (2 pi B_sr)``.

    Parameters
    ----------
    kt, ks, ksr : float, (float, str) or sympy expression
        Bellows, bag-volume and reservoir stiffness (N/m).
    Bsr : float, ...
        Orifice (surge pipe) damping (N s/m).
    preload : float, ...
        Static force (N), e.g. the share of the body weight, default 0.

    Notes
    -----
    Reconstruction: the paper names the parameters (ks, ksr, kt, Bsr per bogie) and draws the
    model, the drawing is not in the extracted text; the series/parallel arrangement above is
    the standard Nishimura one (J. Nishimura et al., 1993; also in the Vampire and Simpack
    models of the paper's Fig. 2).  Source: M. Bayraktar, R. Guclu, M. Metin, "Modelling of air
    springs in a rail vehicle", parameter table (:data:`SEED004_PER_BOGIE`).
    """

    kt: Any
    ks: Any
    ksr: Any
    Bsr: Any
    preload: Any = 0.0
    name: ClassVar[str] = "nishimura_air_spring"
    units: ClassVar[dict[str, str]] = {"kt": "N/m", "ks": "N/m", "ksr": "N/m", "Bsr": "N*s/m", "preload": "N"}

    def __post_init__(self) -> None:
        for f in ("kt", "ks", "ksr", "Bsr"):
            setattr(self, f, quantity(getattr(self, f), self.units[f], f"NishimuraAirSpring {f}", positive=True))
        self.preload = quantity(self.preload, "N", "NishimuraAirSpring preload")

    @classmethod
    def seed004(cls, **changes) -> "NishimuraAirSpring":
        """One bogie's air spring of seed 004 (ks = 1.16e6, ksr = 4.88e5, kt = 5.08e5 N/m, Bsr = 3.5e5 N s/m)."""
        vals = dict(SEED004_PER_BOGIE)
        vals.update(changes)
        return cls(**vals)

    @classmethod
    def example(cls) -> "NishimuraAirSpring":
        """The seed-004 air spring."""
        return cls.seed004()

    def dynamic_stiffness(self, f_hz):
        """The complex ``K(omega)`` of the closed form above at ``f_hz`` (numbers only)."""
        import numpy as np

        jw = 2j * np.pi * np.asarray(f_hz, dtype=float)
        kt, ks, ksr, b = (float(x) for x in (self.kt, self.ks, self.ksr, self.Bsr))
        return kt + ks + ksr * jw * b / (ksr + jw * b)

    def attach(self, model, name: str, deflection) -> sp.Expr:
        """Declare ``<name>_h`` (half DOF) and the elements ``<name>_kt`` (with the preload),
        ``<name>_ks``, ``<name>_ksr``, ``<name>_orifice``; return ``F`` (forces on ``deflection``)."""
        z = sp.sympify(deflection)
        h = model.coordinate(f"{name}_h")
        pre = self.preload
        model.element(f"{name}_kt", deflection=z, stiffness=self.kt,
                      force=(lambda d, v: pre) if pre != 0 else None)
        model.element(f"{name}_ks", deflection=z, stiffness=self.ks)
        model.element(f"{name}_ksr", deflection=z - h, stiffness=self.ksr)
        model.element(f"{name}_orifice", deflection=h, damping=self.Bsr)
        return model.force_of(f"{name}_kt") + model.force_of(f"{name}_ks") + model.force_of(f"{name}_ksr")
