"""Loaded gondola car on two 18-9996 three-piece bogies (Malik et al. 2026): 22 full + 8 half DOF, spatial."""
# Seed paper: A. Malik, N. Makhmetova, J. Musayev, V. Solonenko, S. Akhatov, N. Ivanovtseva,
# "Dynamics of an Innovative Railway Bogie: Modeling and Experimental Validation",
# Appl. Sci. 2026, 16, 4702, section 2. The full reconstruction (every constraint, the
# kinetic energy (4), the inertial coefficients, the forces, the parameter sources and every
# departure from the printed text) is written down in docs/studies/freight_18_9996.md.
#
# Axes (right-handed, as the paper's constraint equations imply): x forward, y to the right,
# z DOWN. Roll theta about x (right side goes down), pitch phi about y (front goes up),
# yaw psi about z (nose to the right). Indices: i = bogie (1 front at x = +l, 2 rear),
# m = wheelset in the bogie (1 front at +l1, 2 rear), j = side (1 left at y < 0, 2 right),
# so a point at lateral position (-1)**j*a moves vertically by (-1)**j*a*theta.
#
# Declared: the 54 coordinates of the original vehicle (car body 6 + 3 elastic, common
# longitudinal x, bolster roll and yaw, side frames 5 each, wheelsets 5 each) and the 8 lateral
# rail displacements; 32 constraints leave q1..q30: 22 DOF with inertia and 8 half DOF
# (q22..q29: massless, damped rails). T is the sum of 11 small-angle rigid bodies
# (lagrange_gen.definition.bodies); motions the paper gives no coordinate (bolster translation and pitch,
# which follow the body; wheelset spin, tied to x by rolling; the body centre of gravity h above
# the centre plate) enter as expressions in their coordinate slots.
# All values are SI defaults; the car itself has no figures in the paper (see the doc).
import os

import sympy as sp

from lagrange_gen import Model
from lagrange_gen.components import DryFriction, FlangeContact
from lagrange_gen.definition.bodies import Body

# Dry friction of the wedges and of the centre plate in yaw: "true" (default: components.DryFriction,
# stick as a constraint, no smoothing velocity; issue 26) or "smooth" (the earlier model,
# F tanh(v / v_f), kept for comparison). Chosen by the global FRICTION when the file is run with
# runpy.run_path(..., init_globals={"FRICTION": "smooth"}) (examples/freight_18_9996_smooth.py does
# that), else by the environment variable LAGRANGE_GEN_FREIGHT_FRICTION, read when the file is loaded.
# The two variants derive different equations, so their compiled modules hash differently.
FRICTION = str(globals().get("FRICTION") or os.environ.get("LAGRANGE_GEN_FREIGHT_FRICTION") or "true").strip().lower()
if FRICTION not in ("smooth", "true"):
    raise ValueError(f"the freight car's friction (FRICTION or LAGRANGE_GEN_FREIGHT_FRICTION) must be "
                     f"'true' or 'smooth', got {FRICTION!r}")
TRUE_FRICTION = FRICTION == "true"

# wheel-rail contact: "conicity" (default: the paper's gamma and a flange spring) or "profiles"
# (S1002 on UIC60 1:40 contact tables: rolling radii, contact angles, the normal load, the flange
# force from the contact angle; Kalker's linear creep with F_0 as in the paper, saturated at mu N
# unless CREEP = "kalker"; docs/wheel_rail.md). examples/freight_18_9996_profiles.py
# runs this file with WHEEL_RAIL = "profiles".
WHEEL_RAIL = globals().get("WHEEL_RAIL", "conicity")
if WHEEL_RAIL not in ("conicity", "profiles"):
    raise ValueError(f"WHEEL_RAIL must be 'conicity' or 'profiles', got {WHEEL_RAIL!r}")
PROFILES = WHEEL_RAIL == "profiles"

model = Model("freight_18_9996_profiles" if PROFILES else "freight_18_9996",
              "Gondola car on 18-9996 bogies, spatial, Malik et al. 2026"
              + (", S1002/UIC60 contact tables" if PROFILES else ""))
t = model.t
I, M, J = (1, 2), (1, 2), (1, 2)          # bogie, wheelset-in-bogie and side indices


def sgn(k: int) -> int:
    """Return (-1)**k, the side/end sign used throughout the paper."""
    return -1 if k % 2 else 1


def ramp(u: sp.Expr, s: sp.Expr) -> sp.Expr:
    """Smooth max(u, 0): (u + sqrt(u**2 + s**2))/2, width s, no overflow in generated code."""
    return (u + sp.sqrt(u**2 + s**2)) / 2


# ------------------------------------------------------------------ parameters (paper's names)
# masses and inertias (loaded car, 94 t gross = 4 x 23.5 t axle load; see the doc for sources)
m = model.parameter("m", 85600.0, unit="kg")            # car body with cargo
m1 = model.parameter("m1", 600.0, unit="kg")            # bolster
m_b = model.parameter("m_b", 400.0, unit="kg")          # side frame
m_K = model.parameter("m_K", 1400.0, unit="kg")         # wheelset with axle boxes/adapters
KGM2 = "kg*m**2"                                        # principal inertias, body by body:
J_x, J_y, J_z = model.parameters(J_x=(1.10e5, KGM2), J_y=(1.40e6, KGM2), J_z=(1.40e6, KGM2))  # car body
J_x1, J_y1, J_z1 = model.parameters(J_x1=(300.0, KGM2), J_y1=(40.0, KGM2), J_z1=(300.0, KGM2))  # bolster
J_yb, J_zb = model.parameters(J_yb=(200.0, KGM2), J_zb=(200.0, KGM2))  # side frame pitch, yaw
J_xK, J_yK, J_zK = model.parameters(J_xK=(750.0, KGM2), J_yK=(110.0, KGM2), J_zK=(750.0, KGM2))  # wheelset, J_yK spin
# geometry
h = model.parameter("h", 1.25, unit="m")        # body c.g. above the centre plate
l = model.parameter("l", 4.325, unit="m")       # half bogie-centre distance (8.65 m)
l1 = model.parameter("l1", 0.925, unit="m")     # half wheelbase (1.85 m)
b = model.parameter("b", 1.018, unit="m")       # half lateral spacing of the spring nests
b_2 = model.parameter("b_2", 1.018, unit="m")   # half spacing of side frames / axle journals
b_0 = model.parameter("b_0", 0.79, unit="m")    # half distance of the wheel-rail contacts
b_s = model.parameter("b_s", 0.762, unit="m")   # half spacing of the side bearers
r = model.parameter("r", 0.475, unit="m")       # nominal rolling radius
R_cp = model.parameter("R_cp", 0.15, unit="m")  # centre-plate (bowl) radius
g = model.parameter("g", 9.81, unit="m/s**2")
V = model.parameter("V", 100.0, unit="km/hour")  # running speed C of the paper
# wheel-rail contact and track (eqs. 5, 9, 10)
F_0 = model.parameter("F_0", 1.0e7, unit="N")           # constant pseudo-slip (creep) coefficient
gamma = model.parameter("gamma", 0.10)                  # effective conicity: r_imj = (-1)^j gamma Delta
D_1z = model.parameter("D_1z", 80.0, unit="MN/m")       # vertical track stiffness under one wheel
D_1y = model.parameter("D_1y", 20.0, unit="MN/m")       # lateral track stiffness under one wheel
chi = model.parameter("chi", 1.0e-3, unit="s")          # track damping time constant: c = chi*D
# central (bolster) suspension: spring nest + friction wedges, per side frame
K_cz = model.parameter("K_cz", 4000.0, unit="kN/m", free=True)
K_cy = model.parameter("K_cy", 2000.0, unit="kN/m")
phi_0 = model.parameter("phi_0", 0.12, free=True)       # relative friction coefficient 4 F_cz / P_K
phi_y = model.parameter("phi_y", 0.10)                  # same for the lateral wedge friction
v_f = model.parameter("v_f", 0.01, unit="m/s")          # friction smoothing velocity
K_wpsi = model.parameter("K_wpsi", 1000.0, unit="kN*m/rad")  # nest yaw (bolster vs side frame)
K_bpsi = model.parameter("K_bpsi", 4000.0, unit="kN*m/rad")  # diagonal brace, per axle box
# body-bolster connection: centre plate and side bearers
K_cpsi = model.parameter("K_cpsi", 500.0, unit="kN*m/rad")   # angular stiffness K_cpsi
F_cpsi = model.parameter("F_cpsi", 20.0, unit="kN*m")        # friction moment in yaw
w_f = model.parameter("w_f", 0.01, unit="rad/s")             # its smoothing angular rate
K_cp = model.parameter("K_cp", 2.0e4, unit="kN*m/rad")       # centre-plate roll (before rocking)
K_sb = model.parameter("K_sb", 50.0, unit="MN/m")            # typical side bearer after the gap
Delta_0 = model.parameter("Delta_0", 7.0, unit="mm")         # side-bearer gap
s_g = model.parameter("s_g", 0.2, unit="mm")                 # gap smoothing width
K_0 = model.parameter("K_0", 0.0, unit="kN/m")               # elastic roller bearer (2000 kN/m)
mu_C = model.parameter("mu_C", 0.3)                          # its friction wedge coefficient
dz_0 = model.parameter("dz_0", 15.0, unit="mm")              # its initial spring compression
# bevelled-wedge yaw characteristic of the body-bogie connection (paper, Figure 20): the
# angular stiffness is K_cpsi + K_cpsi1 for a positive deflection, K_cpsi + K_cpsi2 for a negative
# one (single bevel: K_cpsi2 = 0; double bevel: K_cpsi1 = K_cpsi2), plus the friction moment F_cpsi.
# Default 0 / 0 keeps the plain linear K_cpsi of the earlier model; the paper's bevelled wedge is
# K_cpsi1 = 500 kN*m/rad (examples/freight_studies.py, PAPER).
K_cpsi1 = model.parameter("K_cpsi1", 0.0, unit="kN*m/rad")  # extra stiffness for deflection > 0
K_cpsi2 = model.parameter("K_cpsi2", 0.0, unit="kN*m/rad")  # extra stiffness for deflection < 0
s_psi = model.parameter("s_psi", 0.1, unit="mrad")           # corner smoothing of the bevel
# flange contact (paper: "track clearance" 7 or 9 mm): each wheel's flange meets its rail once the
# wheel has moved delta_fl towards that rail; K_fl is the flange-rail contact stiffness in series
# with the rail's lateral stiffness D_1y. Default K_fl = 0: no flange (the earlier model).
K_fl = model.parameter("K_fl", 0.0, unit="MN/m")             # flange contact stiffness (50 MN/m)
delta_fl = model.parameter("delta_fl", 7.0, unit="mm")       # track (flangeway) clearance

# ------------------------------------------------------------------ coordinates
# q1..q30 as the paper numbers them (the independent ones after the constraints)
q = (None,) + model.coordinates(" ".join(f"q{n}" for n in range(1, 31)))
z_K, phi_K, theta_K, y_K, psi_K = q[1:6]            # car body (c.g.)
theta = {1: q[6], 2: q[7]}                          # bolster roll theta_i
psi = {1: q[8], 2: q[9]}                            # bolster yaw = wheelset yaw psi_i
psi_b = {1: q[10], 2: q[11]}                        # side-frame yaw psi_bi (of side frame j = 1)
y_b = {1: q[12], 2: q[13]}                          # side-frame lateral y_bi (of side frame j = 1)
IM = [(i, mm) for i in I for mm in M]
IMJ = [(i, mm, j) for i in I for mm in M for j in J]
IJ = [(i, j) for i in I for j in J]
z_W = {im: q[14 + k] for k, im in enumerate(IM)}   # wheelset bounce z_Kim
th_W = {im: q[18 + k] for k, im in enumerate(IM)}  # wheelset roll theta_Kim
y_p = {imj: q[22 + k] for k, imj in enumerate(IMJ)}  # rail lateral displacement (half DOF)
x = q[30]                                           # common longitudinal displacement

# the other original coordinates (eliminated by the 32 constraints below)
x_Kb = model.coordinate("x_K")                      # car body longitudinal (at centre plate level)
q_z, q_y, q_theta = model.coordinates("q_z q_y q_theta")  # body bending/torsion amplitudes
x_W, y_W, psi_W = ({k: model.coordinate("%s_K%d%d" % (c, *k)) for k in IM} for c in ("x", "y", "psi"))
x_S, z_S, phi_S = ({k: model.coordinate("%s_b%d%d" % (c, *k)) for k in IJ} for c in ("x", "z", "phi"))
y_S, psi_S = ({(i, 1): v[i] for i in I} for v in (y_b, psi_b))
for i in I:                                         # side frame 2 (constrained to side frame 1)
    y_S[(i, 2)], psi_S[(i, 2)] = model.coordinates(f"y_b{i}2 psi_b{i}2")

# ------------------------------------------------------------------ inputs
# track irregularities under wheel imj: vertical eta_B (dip positive, z down) and lateral eta_p
eta_z = {imj: model.input("eta_z%d%d%d" % imj) for imj in IMJ}
eta_y = {imj: model.input("eta_y%d%d%d" % imj) for imj in IMJ}

# ------------------------------------------------------------------ constraints (32)
model.constrain(x_Kb, x)                                   # body moves with the running gear
for im in IM:
    model.constrain(x_W[im], x)                            # 4: wheelsets, x_K = x_Kim
for i in I:
    for j in J:                                            # 4: side frames ride on the journals
        model.constrain(x_S[(i, j)], x - sgn(j) * b_2 * psi[i])
    model.constrain(y_S[(i, 2)], y_b[i])                   # 2: hinged side frames, y_bi1 = y_bi2
    model.constrain(psi_S[(i, 2)], psi_b[i])               # 2: diagonal braces, psi_bi1 = psi_bi2
    for j in J:
        z_box = {mm: z_W[(i, mm)] + sgn(j) * b_2 * th_W[(i, mm)] for mm in M}  # z_imj
        model.constrain(z_S[(i, j)], (z_box[1] + z_box[2]) / 2)            # 4
        model.constrain(phi_S[(i, j)], (z_box[2] - z_box[1]) / (2 * l1))    # 4
    for mm in M:
        model.constrain(psi_W[(i, mm)], psi[i])            # 4: psi_i = psi_Ki1 = psi_Ki2
        model.constrain(y_W[(i, mm)], y_b[i] - sgn(mm) * l1 * psi_b[i])  # 4
for qe in (q_z, q_y, q_theta):
    model.constrain(qe, 0)                                 # 3: rigid car body

# ------------------------------------------------------------------ rigid bodies (T)
# the body reference is the c.g.: x_K is taken at the centre plate, h below the c.g. (z down)
car = Body(model, "car", m, (J_x, J_y, J_z),
           dict(x=x_Kb - h * phi_K, y=y_K, z=z_K, roll=theta_K, pitch=phi_K, yaw=psi_K))
plate = {i: car.point(-sgn(i) * l, 0, h) for i in I}       # centre plate i on the body
bolster = {i: Body(model, f"bolster{i}", m1, (J_x1, J_y1, J_z1),
                   dict(plate[i].translation, roll=theta[i], pitch=phi_K, yaw=psi[i])) for i in I}
frame = {k: Body(model, "frame%d%d" % k, m_b, (0, J_yb, J_zb),
                 dict(x=x_S[k], y=y_S[k], z=z_S[k], pitch=phi_S[k], yaw=psi_S[k])) for k in IJ}
wheelset = {k: Body(model, "wheelset%d%d" % k, m_K, (J_xK, J_yK, J_zK),  # spin: rolls without slip
                    dict(x=x_W[k], y=y_W[k], z=z_W[k], roll=th_W[k], pitch=-x_W[k] / r, yaw=psi_W[k]))
            for k in IM}

# gravity: the body's c.g. stands h above the centre plate it rocks on (inverted pendulum)
model.potential_energy += -m * g * h * theta_K**2 / 2

# ------------------------------------------------------------------ central suspension
P_K = m * g                                                # weight of body with cargo
for i in I:
    for j in J:
        ij = f"{i}{j}"
        nest = (bolster[i].point(0, sgn(j) * b, 0), frame[(i, j)].centre)  # spring nest ij
        if TRUE_FRICTION:  # the spring nest and its wedges' friction as two elements on one deflection
            model.element(f"cz_{ij}", between=nest, direction="z", stiffness=K_cz)
            model.element(f"wz_{ij}", between=nest, direction="z",
                          force=DryFriction(static=phi_0 * P_K / 4, kinetic=phi_0 * P_K / 4))
            model.element(f"cy_{ij}", between=nest, direction="y", stiffness=K_cy)
            model.element(f"wy_{ij}", between=nest, direction="y",
                          force=DryFriction(static=phi_y * P_K / 4, kinetic=phi_y * P_K / 4))
        else:
            model.element(f"cz_{ij}", between=nest, direction="z",
                          stiffness=K_cz, force=lambda dd, v: phi_0 * P_K / 4 * sp.tanh(v / v_f))
            model.element(f"cy_{ij}", between=nest, direction="y",
                          stiffness=K_cy, force=lambda dd, v: phi_y * P_K / 4 * sp.tanh(v / v_f))
        model.element(f"cw_{ij}", psi[i] - psi_S[(i, j)], stiffness=K_wpsi)
        for mm in M:                                       # diagonal braces / axle-box stage
            model.element(f"bpsi_{i}{mm}{j}", psi_S[(i, j)] - psi_W[(i, mm)], stiffness=K_bpsi)

# ------------------------------------------------------------------ body on bolster
M_cp = P_K * R_cp / 2                                      # rocking moment of one centre plate
F_sb = 2 * mu_C * K_0 * dz_0 * b_s                         # yaw friction of two elastic bearers
for i in I:
    if TRUE_FRICTION:
        model.element(f"cpsi_{i}", psi_K - psi[i], stiffness=K_cpsi,   # bevelled wedge
                      force=lambda dd, v: (K_cpsi1 * (ramp(dd, s_psi) - s_psi / 2)
                                           - K_cpsi2 * (ramp(-dd, s_psi) - s_psi / 2)))
        model.element(f"wpsi_{i}", psi_K - psi[i],                      # its friction moment
                      force=DryFriction(static=F_cpsi + F_sb, kinetic=F_cpsi + F_sb))
    else:
        model.element(f"cpsi_{i}", psi_K - psi[i], stiffness=K_cpsi,   # bevelled wedge + friction
                      force=lambda dd, v: (K_cpsi1 * (ramp(dd, s_psi) - s_psi / 2)
                                           - K_cpsi2 * (ramp(-dd, s_psi) - s_psi / 2)
                                           + (F_cpsi + F_sb) * sp.tanh(v / w_f)))
    model.element(f"cp_{i}", theta_K - theta[i], force=lambda dd, v: M_cp * sp.tanh(K_cp * dd / M_cp))
    for j in J:
        gap = sgn(j) * b_s * (theta_K - theta[i])          # closing of side bearer ij
        model.element(f"sb_{i}{j}", gap, force=lambda dd, v: K_sb * ramp(dd - Delta_0, s_g))
        model.element(f"sbe_{i}{j}", gap,
                      force=lambda dd, v: K_0 * (ramp(dd + dz_0, s_g) - ramp(dz_0, s_g)))

# ------------------------------------------------------------------ wheel-rail contact, track
if PROFILES:
    from lagrange_gen import track
    from lagrange_gen.track.wheel_rail import data_file
    from lagrange_gen.track.wheel_rail.model_contact import ProfileContact

    _geo = track.ContactGeometry(track.WheelProfile.read(data_file("MBench_S1002_v3.prw")),
                                 track.RailProfile.read(data_file("MBench_UIC60_v3.prr")),
                                 gauge=globals().get("GAUGE", 1.435), gauge_height=0.014, flange_back=1.360,
                                 wheel_radius=0.475)  # GAUGE: a wider track widens the flangeway
    # each contact jump passes from one side's value to the other's over +-TRANSFER (m): with exact
    # jumps the massless rails' lateral rate jumps there and holds the wheel at two-point contact
    # from both sides (a sliding mode the event location cannot integrate: docs/wheel_rail.md);
    # LOCATED = True makes the band's ends switching relations (located events), False leaves the
    # C1 blend to the error control (the same steps, no events: faster)
    TRANSFER = globals().get("TRANSFER", 5e-6)
    LOCATED = globals().get("LOCATED", False)
    # +-25 mm: a wheel at its flange (+-6.2 mm) spreads the elastic rails (D_1y) by up to ~9 mm, and its
    # mate then rolls that far out on its field-side tread (a +-15 mm table was left at 80 and 100 km/h)
    CONTACT = ProfileContact(_geo.table(y_max=0.025, step=5e-5), transfer=TRANSFER, located=LOCATED)
    # creep: "saturated" (default: Kalker's linear forces times Shen-Hedrick-Elkins' factor, which caps
    # them at mu N; the factor from the wheel's own creepage and the elastic wheel load, so the
    # massless rails' equations stay linear in their rates) or "kalker" (linear, unsaturated: the
    # earlier model; 50 kN per wheel at 5 mrad of yaw against mu Q = 35 kN)
    CREEP = globals().get("CREEP", "saturated")
    if CREEP not in ("saturated", "kalker"):
        raise ValueError(f"the freight car's CREEP must be 'saturated' or 'kalker', got {CREEP!r}")
    mu_wr = 0.3                                                    # wheel-rail friction coefficient
    Q_0 = (m + 2 * m1 + 4 * m_b + 4 * m_K) * g / 8                 # static wheel load
    # normal load (track.wheel_rail.wheel_load): "static" (default: the static wheel load Q_0 in the
    # track-bed element's potential Q_0 d, with the weight Q_0 carried on the wheelset, so that the lateral
    # normal force is -(-1)^j Q tan(delta) with the whole load: the gravitational stiffness and the flange
    # force), "unilateral" (the same, the elastic load kept >= 0: lift-off, smoothed over LIFT_WIDTH; the
    # damping part can still make the load negative in a fast unloading: wheel_load's docstring) or
    # "incremental" (the model before session 8: the element's force k d + c d' only, so that only the
    # load's change pushed a wheel off its flange)
    from lagrange_gen.track.wheel_rail.wheel_load import NORMAL_MODES, elastic_load, wheel_load
    NORMAL = globals().get("NORMAL", "static")
    if NORMAL not in NORMAL_MODES:
        raise ValueError(f"the freight car's NORMAL must be one of {NORMAL_MODES}, got {NORMAL!r}")
    LIFT_WIDTH = globals().get("LIFT_WIDTH", 1.0e3)                 # N, the lift-off's smoothing
for imj in IMJ:
    i, mm, j = imj
    n = "%d%d%d" % imj
    im = (i, mm)
    u_x, u_y, u_z = wheelset[im].point(0, sgn(j) * b_0, r).displacement  # wheel-rail contact
    lat = u_y - y_p[imj]                                   # contact point relative to the rail
    Delta_p = lat - eta_y[imj]                             # eq. (6)
    side = "right" if j == 2 else "left"
    if PROFILES:
        # the table at the wheelset centre's displacement relative to this rail (the table's roll
        # already moves the contact point); the rail's deflection from the rigid contact's approach
        # (axle rise and roll: one potential with the lateral normal force; table roll is right side
        # up, th_W lowers the right side); the rolling radius only in the creepage
        Delta_c = y_W[im] - y_p[imj] - eta_y[imj]
        r_imj = CONTACT.delta_radius(side, Delta_c)
        z_p = CONTACT.approach(side, Delta_c, -z_W[im], -th_W[im]) - eta_z[imj]
    else:
        r_imj = sgn(j) * gamma * Delta_p                   # rolling-radius change f(Delta_p)
        z_p = u_z + r_imj - eta_z[imj]                     # rail deflection under the wheel
    if PROFILES:
        F_tz, Q = wheel_load(z_p, z_p.diff(t), Q0=Q_0, k=D_1z, c=chi * D_1z, mode=NORMAL, width=LIFT_WIDTH)
        model.element(f"tz_{n}", z_p, force=lambda dd, v, F_tz=F_tz: F_tz)  # eqs. (5), (9) (+ Q_0)
        if NORMAL != "incremental" and j == 1:
            model.potential_energy += -2 * Q_0 * z_W[im]  # the weight on the wheelset's two wheels (z down)
    else:
        model.element(f"tz_{n}", z_p, stiffness=D_1z, damping=chi * D_1z)     # eqs. (5), (9)
    model.element(f"ty_{n}", y_p[imj], stiffness=D_1y, damping=chi * D_1y)
    eps_x = u_x.diff(t) / V - r_imj / r                    # eq. (10)
    eps_y = lat.diff(t) / V - psi_W[im]
    if PROFILES:
        # Kalker's linear creep with the paper's F_0, saturated (CREEP; Polach's law at the full creepage
        # would make the massless rails' half-DOF equations nonlinear in their rates); the normal force's lateral part
        # -(-1)^j Q tan(delta) (the gravitational stiffness and, at 70 degrees, the flange force)
        # comes with the tz element's approach, so only the creep force Fy is loaded here
        # Q (above): the vertical load, static + the track bed's change (NORMAL)
        if CREEP == "saturated":
            # the saturation at the wheel's own creepage (the rail's lateral rate left out of it, not out
            # of the force) and at the elastic normal load, kept positive (bilateral: Q_0/20; unilateral:
            # the lift-off's smoothing, so that the creep force vanishes with the load)
            Q_el = (elastic_load(z_p, Q0=Q_0, k=D_1z, mode=NORMAL, width=LIFT_WIDTH) if NORMAL == "unilateral"
                    else ramp(Q_0 + D_1z * z_p, Q_0 / 20))
            N_s = Q_el * sp.sqrt(1 + CONTACT.tan_angle(side, Delta_c) ** 2)
            fw = CONTACT.wheel_forces(side, Delta_c, Q, eps_x, eps_y, f11=F_0, f22=F_0, mu=mu_wr, law="saturated",
                                      saturation_creepage=(eps_x, u_y.diff(t) / V - psi_W[im]), saturation_load=N_s)
        else:
            fw = CONTACT.wheel_forces(side, Delta_c, Q, eps_x, eps_y, f11=F_0, f22=F_0, mu=mu_wr, law="kalker")
        model.load(f"X_{n}", along=u_x, force=fw["Fx"])
        model.load(f"Y_{n}", along=lat, force=fw["Fy"])
        if im == (1, 1):
            model.output(f"YQ_{n}", fw["YQ"])               # derailment quotient of the leading wheels
            model.output(f"Yn_{n}", fw["Yn"])
            # diagnosis (docs/wheel_rail.md, section 6): the load, the contact angle, the creep, and the
            # lateral force of the rail on the wheel as loaded (the element's -F dz_p/dy plus Fy)
            Y_app = fw["Fy"] - F_tz * z_p.diff(y_W[im])
            model.output(f"Q_{n}", Q)
            model.output(f"tan_{n}", fw["tan"])
            model.output(f"Fy_{n}", fw["Fy"])
            model.output(f"Fx_{n}", fw["Fx"])
            model.output(f"xiy_{n}", eps_y)
            model.output(f"Ya_{n}", Y_app)
            # s = sgn(j): +1 right; the bilateral load Q can cross zero, so the quotient is taken of a load kept
            # above Q_0/2000 (58 N), smoothly: ramp(Q, Q_0/1000) + Q_0/2000 = Q + 58 N for Q >> 115 N (0.05 % at
            # Q_0, 1 % at 5.8 kN); a wheel off its rail reads a large finite quotient, not a division by zero
            model.output(f"YQa_{n}", -sgn(j) * Y_app / (ramp(Q, Q_0 / 1000) + Q_0 / 2000))
        continue
    model.load(f"X_{n}", along=u_x, force=-F_0 * eps_x)   # u_x = -(-1)^j b_0 psi_K: spin cancels x
    model.load(f"Y_{n}", along=lat, force=-F_0 * eps_y)
    # flange of wheel imj against its rail: the right wheel (j = 2) when Delta_p > delta_fl, the
    # left wheel (j = 1) when Delta_p < -delta_fl; exact Max corners (components.FlangeContact)
    model.element(f"fl_{n}", sgn(j) * Delta_p,
                  force=FlangeContact(k=K_fl, clearance=delta_fl, two_sided=False))

# ------------------------------------------------------------------ outputs
for out, el in (("S_cz11", "cz_11"), ("S_cz21", "cz_21"), ("S_cy11", "cy_11")):
    # the nest's force: spring and wedge friction (one element when smoothed, two with true friction)
    model.output(out, model.force_of(el) + (model.force_of("w" + el[1:]) if TRUE_FRICTION else 0))
model.output("Delta_cz11", model.elements["cz_11"].deflection)
model.output("Delta_theta1", theta_K - theta[1])
model.output("Delta_psi1", psi_K - psi_b[1])
model.output("theta_K", theta_K)
model.output("psi_K", psi_K)
model.output("S_Bz111", model.force_of("tz_111"))
if not PROFILES:
    for n in ("111", "112"):                                # flange forces, leading wheelset
        model.output(f"S_fl{n}", model.force_of(f"fl_{n}"))
    model.output("d_fl111", model.elements["fl_111"].deflection)  # wheel 111 towards its rail (m)
else:
    model.output("d_fl111", -(y_W[(1, 1)] - y_p[(1, 1, 1)] - eta_y[(1, 1, 1)]))  # wheel 111 towards its rail (m)
car.acceleration_output("acc_z_body", None, "z")
car.acceleration_output("acc_y_body", None, "y")
car.acceleration_output("acc_z_body_1", plate[1], "z")      # above bogie 1 (centre plate)
car.acceleration_output("acc_y_body_1", plate[1], "y")
frame[(1, 1)].acceleration_output("acc_z_frame11", None, "z")
frame[(1, 1)].acceleration_output("acc_y_bogie1", None, "y")
wheelset[(1, 1)].acceleration_output("acc_z_box111", (0, -b_2, 0), "z")
wheelset[(1, 1)].acceleration_output("acc_y_axle11", None, "y")
