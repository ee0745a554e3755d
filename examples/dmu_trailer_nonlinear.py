"""IRICo DMU trailer car, vertical pitch plane, with the nonlinear components of seed 000 (Sayyaadi & Shokouhi 2009).

The geometry and masses of ``dmu_trailer_vertical.py`` (car body bounce/pitch, two bogie frames
bounce/pitch, wheelsets prescribed by w1..w4), with the paper's components instead of linear
springs and dampers:

* four Berg air springs with the Haupt-Sedlan viscoelastic part
  (:class:`lagrange_gen.components.BergAirSpring`, the Fig. 14/15 caption values, preload
  (p0 - pa) Ae = 81.27 kN from Table 2), two per bogie: each adds its air mass ``as<i><s>_ws``
  (a full DOF) and its Haupt-Sedlan node ``as<i><s>_x2`` (a half DOF); 6 + 8 + 4 half = 14 + 4;
* the bilinear secondary (2 per bogie) and primary (2 per wheelset) dampers of Table 3
  (:class:`~lagrange_gen.components.PiecewiseLinearDamper`);
* the primary coil + leaf springs of Table 5 (linear, 2 coil + 2 leaf per axle box);
* gravity: the car body hangs on the air springs' preload, the bogies on the primary springs.

Check (tests/components/test_internal_coordinates.py): at the static equilibrium each air spring carries a
quarter of the body weight, 33 142 kg * 9.81 / 4 = 81.28 kN, which its preload (81.27 kN) almost
equals, so the springs sag only (81.28 - 81.27) kN / Kez = 0.025 mm (at rest the Kvz and
Haupt-Sedlan branches relax: w_s = x_2 = z, so only Kez is static).
ASSUMED as in ``dmu_trailer_vertical.py``: lc = 9.5 m, lw = 1.25 m; the two air springs of a bogie
move together (no roll), both are kept so that every component of the paper is present.
"""
from lagrange_gen import Model
from lagrange_gen import components

model = Model("dmu_trailer_nonlinear")
t = model.t
mc = model.parameter("mc", 33142.0, unit="kg")
Jc = model.parameter("Jc", 687231.0, unit="kg*m**2")
mb = model.parameter("mb", 2841.3, unit="kg")
Jb = model.parameter("Jb", 1054.0, unit="kg*m**2")
kp = model.parameter("kp", 1509.4636, unit="N/mm")   # one axle box: 2 coil + 2 leaf (Table 5)
lc = model.parameter("lc", 9.5, unit="m")
lw = model.parameter("lw", 1.25, unit="m")
g = model.parameter("g", 9.81, unit="m/s**2")

zc, thc, zb1, thb1, zb2, thb2 = model.coordinates("z_c theta_c z_b1 theta_b1 z_b2 theta_b2")
w = model.inputs("w1 w2 w3 w4")
d = lambda q: q.diff(t)  # noqa: E731
model.kinetic_energy = (mc * d(zc) ** 2 + Jc * d(thc) ** 2 + mb * d(zb1) ** 2 + Jb * d(thb1) ** 2
                        + mb * d(zb2) ** 2 + Jb * d(thb2) ** 2) / 2
model.potential_energy = g * (mc * zc + mb * zb1 + mb * zb2)

air_spring = components.BergAirSpring.seed000()
secondary = components.PiecewiseLinearDamper(**components.piecewise_linear_damper.TABLE3_SECONDARY)
primary = components.PiecewiseLinearDamper(**components.piecewise_linear_damper.TABLE3_PRIMARY)

bogies = ((zb1, thb1, +1), (zb2, thb2, -1))
for i, (zb, thb, side) in enumerate(bogies, start=1):
    defl = zb - (zc + side * lc * thc)               # secondary compression
    forces = [air_spring.attach(model, f"as{i}{s}", deflection=defl) for s in "LR"]
    model.output(f"f_as{i}", forces[0])              # one air spring
    for s in "LR":
        model.element(f"sd{i}{s}", deflection=defl, force=secondary)
    for j, x in ((2 * i - 1, lw), (2 * i, -lw)):
        pdefl = w[j - 1] - (zb + x * thb)
        model.element(f"prim{j}", deflection=pdefl, stiffness=2 * kp, force=lambda dd, v: 2 * primary(dd, v))

model.output("acc_body_center", zc.diff(t, 2))
model.output("acc_body_b1", (zc + lc * thc).diff(t, 2))
model.output("acc_bogie1", zb1.diff(t, 2))
