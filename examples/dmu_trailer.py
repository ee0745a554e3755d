"""IRICo DMU trailer car at the paper's fidelity (Sayyaadi & Shokouhi 2009): 42 body DOF + 28 internal DOF.

Seed 000: H. Sayyaadi, N. Shokouhi, "A new model in rail-vehicles dynamics considering nonlinear
suspension components behavior", Int. J. Mech. Sci. 51 (2009) 222-232.  Documentation, DOF
table, assumptions and check figures: ``docs/studies/dmu_trailer.md``; checks printed by
``python examples/dmu_trailer_run.py``.

Bodies (``lagrange_gen.definition.bodies``, small angles, gravity (0, 0, -g), z up, x forward, y left):
car body ``c``, bogie frames ``b1`` (front, x = +lc), ``b2``, wheelsets ``w1..w4`` (w1 front),
each with x, y, z, roll phi, pitch, yaw psi: 7 x 6 = 42 DOF (Fig. 9).  The wheelset's pitch slot
``beta_w<j>`` is the perturbation of its spin angle (the nominal spin V t / r0 is removed).

Internal states (Table 6, 28): per air spring (4) the vertical Berg air mass ``as<i><s>_ws``
(full DOF) and Haupt-Sedlan node ``as<i><s>_x2``, the lateral and longitudinal Berg nodes
``asy<i><s>_u``, ``asy<i><s>_x2``, ``asx<i><s>_u``, ``asx<i><s>_x2`` (half DOF); per connection
link (2 per bogie) its bush's Haupt-Sedlan node ``zl<i><s>_x2`` (half DOF).
70 coordinates: 46 with mass, 24 half DOF (state dimension 116).

Components (docs/components.md): Berg air springs vertical (``BergAirSpring.seed000``, Fig.
14/15, preload (p0 - pa) Ae) and lateral/longitudinal (``BergShearAirSpring.seed000``, eqs.
4-5, Fig. 16); Table 3 bilinear dampers (2 secondary vertical + 2 secondary lateral per bogie, 1
primary vertical per axle box); eq. (8) lateral buffers with the 17 mm gap (one two-sided
element per bogie = its 2 buffers); connection links with Table 4 bushes
(``HauptSedlanBush.seed000_link``); primary coil + leaf springs of Table 5 (2 + 2 per axle box,
the leaf's vertical value from eq. (10) as corrected, see ``leaf_spring_stiffness``); the APU
(50 Hz unbalance force on the car body); a steady lateral load ``mc ay_c`` on the car body
(``ay_c`` = 0 by default; for the buffer check); wheel-rail contact by equivalent conicity ``lam``
with Polach creep (``polach_force``; longitudinal and lateral, no spin), a viscoelastic track
bed under each wheel (preloaded with the static wheel load), and a flange clearance.

Inputs (``lagrange_gen.track`` names ``eta_{d}_{wheel1}_{s}``): rail-top elevation (up
positive: ``vehicle_inputs(..., positive_down=False)``) ``eta_z_<j>_<l|r>`` and alignment
``eta_y_<j>_<l|r>`` under wheelset j = 1..4 (at 0, 2 lw, 2 lc, 2 lc + 2 lw behind wheelset 1).

ASSUMED values (the paper gives no geometry and no track/contact values) are marked below and
listed in docs/studies/dmu_trailer.md.
"""
import sympy as sp

from lagrange_gen import Model
from lagrange_gen import components
from lagrange_gen.definition.bodies import Body, deflection
from lagrange_gen.components.polach_creep import polach_force

G = 9.81
M_C, M_B, M_W = 33142.0, 2841.3, 1747.0                      # Table 1
W_WHEEL = (M_C + 2 * M_B + 4 * M_W) * G / 8                  # static wheel load (N)
F_BOX = (M_C + 2 * M_B) * G / 8                              # static load of one axle box (N)
AIR_SPRING = components.BergAirSpring.seed000()
SHEAR_SPRING = components.BergShearAirSpring.seed000()
LINK_BUSH = components.HauptSedlanBush.seed000_link(n_series=2)  # 2 bushes per link, in series


def leaf_spring_stiffness(EI: float, L: float, k_ty: float) -> float:
    r"""Vertical stiffness of a leaf spring clamped at the axle box, on a bush of torsional stiffness ``k_ty`` at the frame.

    .. math::  k^{-1} = \frac{1}{EI}\Big[\frac{L^3}{3} - \frac{L^4 k_{ty}}{4 (L k_{ty} + EI)}\Big]

    Seed 000, eq. (10) with its sign corrected: as printed, ``L^4 k/(4(Lk + EI)) - L^3/3`` is
    negative for every ``k_ty``.  The corrected form is a cantilever (``k_ty = 0``:
    ``3 EI / L^3``) that tends to the guided beam (``k_ty -> inf``: ``12 EI / L^3``).  EI in
    N m^2, L in m, k_ty in N m/rad; returns N/m.  The paper prints only the result, Table 5's
    K_z,leaf = 71.9618 N/mm, which the model uses.
    """
    return 1.0 / ((L ** 3 / 3.0 - L ** 4 * k_ty / (4.0 * (L * k_ty + EI))) / EI)


# wheel-rail contact: "conicity" (default: lam and a flange clearance) or "profiles" (S1002 on
# UIC60 1:40 contact tables, docs/wheel_rail.md); examples/dmu_trailer_profiles.py runs this file
# with WHEEL_RAIL = "profiles".
WHEEL_RAIL = globals().get("WHEEL_RAIL", "conicity")
if WHEEL_RAIL not in ("conicity", "profiles"):
    raise ValueError(f"WHEEL_RAIL must be 'conicity' or 'profiles', got {WHEEL_RAIL!r}")
PROFILES = WHEEL_RAIL == "profiles"
if PROFILES:
    from lagrange_gen import track
    from lagrange_gen.track.wheel_rail import data_file
    from lagrange_gen.track.wheel_rail.model_contact import ProfileContact

    _geo = track.ContactGeometry(track.WheelProfile.read(data_file("MBench_S1002_v3.prw")),
                                 track.RailProfile.read(data_file("MBench_UIC60_v3.prr")),
                                 gauge=1.435, gauge_height=0.014, flange_back=1.360, wheel_radius=0.43)
    # TRANSFER (m): half width of the C1 load-transfer band at each contact jump (0: exact jumps);
    # LOCATED: the jumps (or the band's ends) as switching relations located as events
    # (docs/wheel_rail.md, section 6)
    TRANSFER = globals().get("TRANSFER", 0.0)
    LOCATED = globals().get("LOCATED", True)
    CONTACT = ProfileContact(_geo.table(y_max=0.015, step=5e-5), transfer=TRANSFER, located=LOCATED)

model = Model("dmu_trailer_profiles" if PROFILES else "dmu_trailer")
t = model.t
P = model.parameter
g = P("g", G, unit="m/s**2")
mc, mb, mw = P("mc", M_C, unit="kg"), P("mb", M_B, unit="kg"), P("mw", M_W, unit="kg")
V = P("V", 100.0, unit="km/hour")                                 # running speed
lc = P("lc", 9.5, unit="m")                                       # ASSUMED semi bogie-centre distance
lw = P("lw", 1.25, unit="m")                                      # ASSUMED semi wheelbase
b0 = P("b0", 0.7465, unit="m")                                    # ASSUMED semi contact distance (1435 mm gauge)
r0 = P("r0", 0.43, unit="m")                                      # ASSUMED wheel radius
lam = P("lam", 0.15)                                              # ASSUMED equivalent conicity
mu = P("mu", 0.3)                                                 # ASSUMED friction coefficient
f11 = P("f11", 9.0e6, unit="N")                                   # ASSUMED Kalker coefficients (Q = 52 kN)
f22 = P("f22", 8.0e6, unit="N")
Q0 = P("Q0", W_WHEEL, unit="N")                                   # static wheel load (Table 1 masses)
k_tz = P("k_tz", 1.0e8, unit="N/m")                               # ASSUMED track bed + contact, per wheel
c_tz = P("c_tz", 6.0e4, unit="N*s/m")
k_fl = P("k_fl", 4.0e7, unit="N/m")                               # ASSUMED flange / rail lateral stiffness
g_fl = 7.5e-3                                                     # ASSUMED flangeway clearance (m)
# primary suspension, one axle box = 2 coil + 2 leaf springs (Table 5)
kpx = P("kpx", 2 * (365.69 + 44145.0), unit="N/mm")
kpy = P("kpy", 2 * (365.69 + 2118.0), unit="N/mm")
kpz = P("kpz", 2 * (682.77 + 71.9618), unit="N/mm")
Fbox = P("Fbox", F_BOX, unit="N")                                 # spring preload = static box load
me_apu = P("me_apu", 0.02, unit="kg*m")                           # ASSUMED APU unbalance (as the vertical file)
f_apu = P("f_apu", 50.0, unit="Hz")                               # paper: 50 Hz
x_apu = P("x_apu", -3.0, unit="m")                                # ASSUMED APU position on the car body
ay_c = P("ay_c", 0.0, unit="m/s**2")                             # steady lateral load on the car body / mc

# ASSUMED heights above the rail top (m) and lateral semi-spacings (m)
H_C, H_B, H_AS, H_LINK, H_BUF = 1.80, 0.65, 0.90, 0.75, 0.85
Y_AS, Y_SD, Y_LD, Y_P, Y_LINK = 1.0, 1.1, 0.5, 1.0, 0.3


def coords(tag: str, rot=("phi", "th", "psi")):
    q = model.coordinates(" ".join(f"{s}_{tag}" for s in ("x", "y", "z", *rot)))
    return dict(zip(("x", "y", "z", "roll", "pitch", "yaw"), q))


car = Body(model, "car", mc, (30000.0, 687231.0, 687231.0), coords("c"), at=(0, 0, H_C), gravity=(0, 0, -g))
bogies, wheelsets = [], []
for i, xb in ((1, lc), (2, -lc)):
    bogies.append(Body(model, f"bogie{i}", mb, (1030.0, 1054.0, 2003.0), coords(f"b{i}"),
                       at=(xb, 0, H_B), gravity=(0, 0, -g)))
    for j, xw in ((2 * i - 1, xb + lw), (2 * i, xb - lw)):
        wheelsets.append(Body(model, f"wheelset{j}", mw, (1098.0, 191.0, 1098.0),
                              coords(f"w{j}", ("phi", "beta", "psi")), at=(xw, 0, r0), gravity=(0, 0, -g)))


def at(body: Body, X, Y, Z):
    """The point of ``body`` at the global rest position (X, Y, Z)."""
    c = body.centre.rest
    return body.point(X - c[0], Y - c[1], Z - c[2])


secondary = components.PiecewiseLinearDamper(**components.piecewise_linear_damper.TABLE3_SECONDARY)
primary = components.PiecewiseLinearDamper(**components.piecewise_linear_damper.TABLE3_PRIMARY)
buffer = components.PolynomialBuffer(**components.polynomial_buffer.EQ8_LATERAL_BUFFER, two_sided=True,
                                     stop=40.0, stop_stiffness=5.0)   # ASSUMED stop: 5 kN/mm beyond 40 mm
flange = components.FlangeContact(k=k_fl, clearance=g_fl, smoothing=0.5e-3)

# ---- secondary suspension: air springs, dampers, lateral buffers, connection links
for i, (bogie, xb) in enumerate(zip(bogies, (lc, -lc)), start=1):
    for s, sy in (("L", 1), ("R", -1)):
        top, bot = at(car, xb, sy * Y_AS, H_AS), at(bogie, xb, sy * Y_AS, H_AS)
        fz = AIR_SPRING.attach(model, f"as{i}{s}", deflection=deflection(bot, top, "z"))
        SHEAR_SPRING.attach(model, f"asy{i}{s}", deflection=deflection(top, bot, "y"))
        SHEAR_SPRING.attach(model, f"asx{i}{s}", deflection=deflection(top, bot, "x"))
        model.output(f"f_as{i}{s}", fz)
        model.element(f"sd{i}{s}", between=(at(bogie, xb, sy * Y_SD, H_AS), at(car, xb, sy * Y_SD, H_AS)),
                      direction="z", force=secondary)
        model.element(f"ld{i}{s}", between=(at(car, xb, sy * Y_LD, H_BUF), at(bogie, xb, sy * Y_LD, H_BUF)),
                      direction="y", force=secondary)
        LINK_BUSH.attach(model, f"zl{i}{s}", deflection=deflection(
            at(car, xb, sy * Y_LINK, H_LINK), at(bogie, xb, sy * Y_LINK, H_LINK), "x"))
    model.element(f"buf{i}", between=(at(car, xb, 0, H_BUF), at(bogie, xb, 0, H_BUF)), direction="y", force=buffer)
    model.output(f"f_buf{i}", model.force_of(f"buf{i}"))

# ---- primary suspension, wheel-rail contact, track
for j, (ws, bogie) in enumerate(zip(wheelsets, (bogies[0], bogies[0], bogies[1], bogies[1])), start=1):
    X = ws.centre.rest[0]
    for s, sy in (("L", 1), ("R", -1)):
        box, frame = at(ws, X, sy * Y_P, r0), at(bogie, X, sy * Y_P, r0)
        for d, k in (("x", kpx), ("y", kpy)):
            model.element(f"p{d}{j}{s}", between=(box, frame), direction=d, stiffness=k)
        model.element(f"pz{j}{s}", between=(box, frame), direction="z", stiffness=kpz, force=lambda dd, v: Fbox)
        model.element(f"pd{j}{s}", between=(box, frame), direction="z", force=primary)
    zr = {s: model.input(f"eta_z_{j}_{s}") for s in "lr"}
    yr = {s: model.input(f"eta_y_{j}_{s}") for s in "lr"}
    y_rel = ws.centre.displacement[1] - (yr["l"] + yr["r"]) / 2     # lateral, against the track centre line
    psi = ws.angle("yaw")
    for s, sy in (("l", 1), ("r", -1)):
        cp = ws.point(0, sy * b0, -r0)
        side = "left" if s == "l" else "right"
        # rolling-radius change: the cone (larger radius on the side the wheelset moves to), or the
        # table's, at the displacement toward the right rail (-y_rel: this model's y points left)
        dr = CONTACT.delta_radius(side, -y_rel) if PROFILES else sy * lam * y_rel
        if PROFILES:
            # the rigid contact's approach (axle rise and roll from the table, one potential with the
            # lateral normal force); the rolling-radius change is not the wheel's rise. Table axes:
            # y toward the right rail, roll right side up (this model's phi lifts the left side)
            pen = zr[s] + CONTACT.approach(side, -y_rel, ws.centre.displacement[2], -ws.angle("roll"))
        else:
            pen = zr[s] - cp.displacement[2] + dr                   # penetration: rail top - contact point
        model.element(f"tz{j}{s}", deflection=pen, stiffness=k_tz, damping=c_tz,
                      force=lambda dd, v: Q0)
        xi_x = cp.velocity[0] / V - dr / r0                         # longitudinal creepage
        xi_y = cp.velocity[1] / V - psi                             # lateral creepage
        if PROFILES:
            # Polach at the normal load Q / cos(delta); the normal force's lateral part (gravitational
            # stiffness, flange force) comes with the tz element's approach; forces toward the right
            # rail, so -Fy, -Y here
            Q = Q0 + k_tz * pen + c_tz * pen.diff(t)
            fw = CONTACT.wheel_forces(side, -y_rel, Q, xi_x, -xi_y, f11=f11, f22=f22, mu=mu)
            model.load(f"cx{j}{s}", along=cp.displacement[0], force=fw["Fx"])
            model.load(f"cy{j}{s}", along=cp.displacement[1], force=-fw["Fy"])
            model.output(f"fy{j}{s}", -fw["Y"])
            if j == 1:
                model.output(f"YQ{j}{s}", fw["YQ"])
            continue
        Fx = polach_force(xi_x, Q0, mu, f11)
        Fy = polach_force(xi_y, Q0, mu, f22)
        model.load(f"cx{j}{s}", along=cp.displacement[0], force=-Fx)
        model.load(f"cy{j}{s}", along=cp.displacement[1], force=-Fy)
        model.output(f"fy{j}{s}", -Fy)
    if not PROFILES:
        model.element(f"flange{j}", deflection=y_rel, force=flange)

# ---- APU: vertical unbalance force on the car body
apu = at(car, x_apu, 0, H_C)
model.load("apu", along=apu.displacement[2], force=me_apu * (2 * sp.pi * f_apu) ** 2 * sp.sin(2 * sp.pi * f_apu * t))

# ---- a steady lateral load on the car body (wind, cant deficiency): mc ay_c at its centre of mass
model.load("lateral_load", along=car.centre.displacement[1], force=mc * ay_c)

# ---- outputs (accelerometers: car-body floor over the centre and the bogies, frames, axles 2 and 3)
H_FLOOR = 1.1
car.acceleration_output("acc_c_z", at(car, 0, 0, H_FLOOR), "z")
car.acceleration_output("acc_c_y", at(car, 0, 0, H_FLOOR), "y")
car.acceleration_output("acc_c1_z", at(car, lc, 0, H_FLOOR), "z")
car.acceleration_output("acc_c2_z", at(car, -lc, 0, H_FLOOR), "z")
for i, bogie in enumerate(bogies, start=1):
    bogie.acceleration_output(f"acc_b{i}_z", None, "z")
    bogie.acceleration_output(f"acc_b{i}_y", None, "y")
for j in (2, 3):
    wheelsets[j - 1].acceleration_output(f"acc_w{j}_z", None, "z")
    wheelsets[j - 1].acceleration_output(f"acc_w{j}_y", None, "y")

WHEEL_POSITIONS = (0.0, 2 * 1.25, 2 * 9.5, 2 * 9.5 + 2 * 1.25)
"""Wheelset positions behind wheelset 1 (m) at the default lc, lw: the track-input delays."""
