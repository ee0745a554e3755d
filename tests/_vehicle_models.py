"""A wheelset on linear creep forces (Carter/Kalker), shared by the derivation and analysis tests and by
the model files those tests write (which put tests/ on ``sys.path``)."""
from __future__ import annotations

import lagrange_gen as lg


def wheelset() -> lg.Model:
    """Wheelset on lateral and yaw springs with linear creep: lateral y, yaw psi, speed V a parameter."""
    m = lg.Model("wheelset")
    t = m.t
    mw, Iw, ky, kpsi = m.parameters(mw=1250.0, Iw=700.0, ky=(0.8, "MN/m"), kpsi=(4.0, "MN*m"))
    f11, f22, lam, b, r0, V = m.parameters(f11=(7.0, "MN"), f22=(7.5, "MN"), lam=0.15, b=0.75, r0=0.46, V=30.0)
    y, psi = m.coordinates("y psi")
    m.kinetic_energy = (mw * y.diff(t) ** 2 + Iw * psi.diff(t) ** 2) / 2
    m.element("lateral_spring", y, stiffness=ky)
    m.element("yaw_spring", psi, stiffness=kpsi)
    # linear creep forces (Carter/Kalker): lateral creepage y'/V - psi, longitudinal b psi'/V + lam y/r0
    m.load("lateral_creep", along=y, force=-2 * f11 * (y.diff(t) / V - psi))
    m.load("yaw_creep", along=psi, force=-2 * f22 * b * (b * psi.diff(t) / V + lam * y / r0))
    return m
