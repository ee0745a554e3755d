"""Articulated light-rail vehicle, vertical (seed 004, Bayraktar, Guclu & Metin): both of the paper's variants.

``build_model("simple")``: the 16 DOF model of the paper's Fig. 3, the secondary suspension a simple
spring-damper (kes1..3 with c1, c4, c7).  ``build_model("nishimura")``: the 16 full + 3 half DOF model
of Fig. 4, one :class:`lagrange_gen.components.NishimuraAirSpring` per bogie (ks, ksr, kt, Bsr), whose
orifice strokes ``as1_h .. as3_h`` are the 3 half DOF.  ``model`` (what ``lagrange_gen`` loads) is the
Nishimura variant, ``simple_model`` the other.  :func:`track_inputs` gives the paper's excitation:
a 0.1 m amplitude, 20 m wavelength sine at V = 60 km/h, delayed from wheelset to wheelset.

Vehicle: two body sections g1 (front), g2 (rear) joined by an articulation over the Jacobs bogie b2;
b1 under the front of g1, b3 under the rear of g2; wheelsets t1..t6 (two per bogie, front first) on
linearised Hertz springs kh over the track inputs w1..w6.  z up, x forward, a body point at x moves
by z + x theta.

Reconstructed / ASSUMED (see docs/studies/seed_models.md, section 004):
* Geometry: the table gives L = 3.2 m and La = 0.9 m only; read as the semi-distance from a section's
  centre to its bogie / articulation and the semi wheelbase.  Bogie centres are then 2L = 6.4 m apart.
* ka: printed "8.10°N/m", the exponent lost in the extraction; ASSUMED 8e6 N/m (a stiff vertical
  articulation: the body-section ends move together to within ~1 mm in the runs here).
* "Jg1 = 37550 kg/m^2": read as kg m^2.  Bs1..Bs3 of the text = Bsr1..Bsr3 of the table.
* Damping values as printed, although some look like typos: simple variant c2 = c3 = 1.1e6 N s/m on
  bogie 1 against 1.1e5 on the others, c7 = 4e4 against c1 = c4 = 4e5; Nishimura variant c11 = c12 =
  4e5 N s/m.  kes = 7244 N/m is very soft: the simple variant's secondary acts almost as a damper.
* The middle (Jacobs) secondary suspension acts at the mean of the two section ends.
"""
from __future__ import annotations

import numpy as np

from lagrange_gen import Model
from lagrange_gen import components

V_KMH = 60.0          # paper: V = 60 km/h
AMPLITUDE = 0.1       # m, the sine irregularity of the paper
WAVELENGTH = 20.0     # m


def wheelset_positions(L: float = 3.2, La: float = 0.9) -> np.ndarray:
    """Longitudinal position (m, forward positive, front wheelset at 0) of wheelsets 1..6."""
    bogies = np.array([0.0, -2 * L, -4 * L]) - La
    return np.array([[b + La, b - La] for b in bogies]).ravel()


def track_inputs(v_kmh: float = V_KMH, amplitude: float = AMPLITUDE, wavelength: float = WAVELENGTH) -> dict:
    """``{w1..w6: callable(t)}``: ``w_j(t) = a sin(2 pi (V t + x_j) / lambda)`` for ``V t + x_j >= 0``,
    zero before the wheelset reaches the start of the sine (x_j from :func:`wheelset_positions`)."""
    v = v_kmh / 3.6
    out = {}
    for j, x in enumerate(wheelset_positions(), start=1):
        def w(t, x=x):
            s = v * np.asarray(t, dtype=float) + x
            return np.where(s >= 0.0, amplitude * np.sin(2 * np.pi * s / wavelength), 0.0)
        out[f"w{j}"] = w
    return out


def build_model(variant: str = "nishimura") -> Model:
    """The seed-004 vehicle; ``variant`` is ``"simple"`` (16 DOF) or ``"nishimura"`` (16 + 3 half DOF)."""
    if variant not in ("simple", "nishimura"):
        from lagrange_gen import ModelError
        raise ModelError(f"lrv_bayraktar: variant must be 'simple' or 'nishimura', got {variant!r}")
    model = Model("lrv_bayraktar" if variant == "nishimura" else "lrv_bayraktar_simple")
    t = model.t
    Mg1, Mg2 = model.parameters(Mg1=(6500.0, "kg"), Mg2=(6500.0, "kg"))
    Jg1, Jg2 = model.parameters(Jg1=(37550.0, "kg*m**2"), Jg2=(37550.0, "kg*m**2"))
    Mb = model.parameters(Mb1=(1750.0, "kg"), Mb2=(1000.0, "kg"), Mb3=(1750.0, "kg"))
    Jb = model.parameters(Jb1=(1121.0, "kg*m**2"), Jb2=(640.0, "kg*m**2"), Jb3=(1121.0, "kg*m**2"))
    Mt = model.parameters(Mt1=275.0, Mt2=275.0, Mt3=200.0, Mt4=200.0, Mt5=275.0, Mt6=275.0)
    L = model.parameter("L", 3.2, unit="m")
    La = model.parameter("La", 0.9, unit="m")
    ka = model.parameter("ka", 8.0e6, unit="N/m")  # ASSUMED exponent, see the module docstring
    kh = model.parameter("kh", 1015549009.0, unit="N/m")  # kh1..kh6, all equal
    if variant == "simple":
        kp = model.parameters(k3=1.6e6, k4=1.6e6, k7=1.6e6, k8=1.6e6, k11=1.6e6, k12=1.6e6)
        cp = model.parameters(c2=1.1e6, c3=1.1e6, c5=1.1e5, c6=1.1e5, c8=1.1e5, c9=1.1e5)
        kes = model.parameters(kes1=7244.0, kes2=7244.0, kes3=7244.0)
        cs = model.parameters(c1=4.0e5, c4=4.0e5, c7=4.0e4)
    else:
        kp = model.parameters(k11=1.6e6, k12=1.6e6, k13=1.6e6, k14=1.6e6, k15=1.6e6, k16=1.6e6)
        cp = model.parameters(c11=4.0e5, c12=4.0e5, c13=1.1e5, c14=1.1e5, c15=1.1e5, c16=1.1e5)
        springs = []
        for i in (1, 2, 3):
            ks, ksr, kt, bsr = model.parameters(**{f"ks{i}": 1.16e6, f"ksr{i}": 4.88e5, f"kt{i}": 5.08e5,
                                                    f"Bsr{i}": (3.5e5, "N*s/m")})
            springs.append(components.NishimuraAirSpring(kt=kt, ks=ks, ksr=ksr, Bsr=bsr))

    Zg1, Zg2, thg1, thg2 = model.coordinates("Zg1 Zg2 theta_g1 theta_g2")
    Zb = model.coordinates("Zb1 Zb2 Zb3")
    thb = model.coordinates("theta_b1 theta_b2 theta_b3")
    Zt = model.coordinates("Zt1 Zt2 Zt3 Zt4 Zt5 Zt6")
    w = model.inputs("w1 w2 w3 w4 w5 w6")
    d = lambda q: q.diff(t)  # noqa: E731
    model.kinetic_energy = (Mg1 * d(Zg1) ** 2 + Mg2 * d(Zg2) ** 2 + Jg1 * d(thg1) ** 2 + Jg2 * d(thg2) ** 2
                            + sum(m * d(z) ** 2 for m, z in zip(Mb, Zb)) + sum(j * d(a) ** 2 for j, a in zip(Jb, thb))
                            + sum(m * d(z) ** 2 for m, z in zip(Mt, Zt))) / 2

    zE1, zE2 = Zg1 - L * thg1, Zg2 + L * thg2          # section ends at the articulation
    body_points = (Zg1 + L * thg1, (zE1 + zE2) / 2, Zg2 - L * thg2)
    model.element("artic", deflection=zE1 - zE2, stiffness=ka)
    for i, zA in enumerate(body_points, start=1):
        defl = Zb[i - 1] - zA                           # secondary compression
        if variant == "simple":
            model.element(f"sec{i}", deflection=defl, stiffness=kes[i - 1], damping=cs[i - 1])
            model.output(f"f_sec{i}", model.force_of(f"sec{i}"))
        else:
            model.output(f"f_as{i}", springs[i - 1].attach(model, f"as{i}", deflection=defl))
    for j in range(6):
        b = j // 2
        x = La if j % 2 == 0 else -La
        model.element(f"prim{j + 1}", deflection=Zt[j] - (Zb[b] + x * thb[b]), stiffness=kp[j], damping=cp[j])
        model.element(f"contact{j + 1}", deflection=w[j] - Zt[j], stiffness=kh)
    for name, q in (("g1", Zg1), ("g2", Zg2), ("b1", Zb[0]), ("t1", Zt[0])):
        model.output(f"disp_{name}", q)
        model.output(f"acc_{name}", q.diff(t, 2))
    model.output("f_artic", model.force_of("artic"))
    return model


model = build_model("nishimura")
simple_model = build_model("simple")
