"""Four-axle coach, coupled lateral-vertical: 23 vehicle DOF on a 3-layer (rail, sleeper, ballast) track, lumped (35 DOF) or modal rails on discrete sleepers."""
# Seed paper: "Lateral dynamic analysis of rail road vehicle through bond graph modeling"
# (typical Indian broad-gauge coach, bond graph in Symbols Shakti). Lagrange form of the same
# physical model; the bond graph itself is not reproduced.  Run script: examples/lateral_35dof.py
# is also runnable: `python examples/lateral_35dof.py [--speeds 15 30 45 60] [--bump left|both|opposite|all]
# [--lateral body|vehicle]` (the lateral input forces: lateral_forces).
#
# DOF (reconstructed): the paper lists car body and bogie bounce, pitch, roll, yaw and wheelset
# bounce and roll, studies lateral dynamics and states 35 DOF with a 3-layer track:
#   car body   y_c z_c phi_c theta_c psi_c        5
#   bogies     y_b z_b phi_b theta_b psi_b (x2)  10
#   wheelsets  z_w phi_w (x4)                     8
#   track="lumped": z_rail z_slp z_bal (x4 wheelsets) 12   -> the paper's 35
#   track="modal" (default): per bogie and rail, a modal Euler-Bernoulli rail segment on
#     discrete sleepers, each a rail pad, a sleeper mass, ballast spring, ballast mass, subgrade
#     spring (lagrange_gen.track, three layers): 23 + 4 x (n_modes + 2 n_sleepers) coordinates.
# Wheelset lateral motion is not a DOF: it is the input yt_i (lateral track alignment /
# prescribed wheelset lateral displacement). No creep forces (none in the paper's parameters).
#
# Kinematics: x forward, y left, z UP for the vehicle; roll phi about x, pitch theta about y,
# yaw psi about z.  A point (x, y, z) of a body relative to its centre of mass moves laterally
# by Y + x psi - z phi and vertically by Z + y phi - x theta.  Bogie 1 at x = +c, bogie 2 at
# x = -c; wheelsets at +-b on their bogie; primary springs at y = +-f, secondary at y = +-d,
# wheel-rail contacts at y = +-e.  The track (lagrange_gen.track) counts rail, sleeper and
# ballast displacements positive DOWN; the contacts convert.
#
# Parameter table of the paper, garbled rows reconstructed (labels and symbols shifted against
# the values; values assigned by magnitude and by the text's naming):
#   Kp  = 2.984e6 N/m  primary vertical, per axle box;     Cp = 0 N s/m (as printed)
#   Ks  = 8.788e6 N/m  secondary vertical, per side;       Cs = 0 N s/m (as printed)
#   Kpy = 4.5e6   N/m  primary lateral, per axle box;      Cpy = 0 N s/m
#   Ksy = 8.465e5 N/m  secondary lateral, per side;        Csy = 3.0e4 N s/m
#   b = 1.448 m (semi wheelbase), c = 7.315 m (semi bogie centres), d = 0.794 m, e = 0.864 m
#   (semi contact distance), f = 1.127 m (semi primary spacing).
#   Table 1: car body 48 200 kg, Ixx 8.167e5, Iyy 2.99e6, Izz 4.5e6 kg m^2; bogie 3086 kg,
#   Ixx 2.312e3, Iyy "4.73e6" read as 4.73e3 (typo: equals Izz), Izz 4.73e3 kg m^2; wheelset
#   1675 kg, Ixx 900 kg m^2.  Track: rail 60 kg/m, sleeper 349 kg, ballast 466 kg; Kpv = 7.8e7
#   N/m, Cpv = 5e4 N s/m (rail pad), Kbv = 2.947e7 N/m, Cbv = 5e4 N s/m (ballast under the
#   sleeper), subgrade printed "Kfj = 7e5 N/m", read 7e7 N/m (ASSUMED typo: 7e5 would sag
#   several cm), damping 5e4 N s/m.
# ASSUMED (not in the paper): track springs per rail seat; sleeper and ballast masses per
# sleeper (both rails: half of each per rail in the modal track, whose two rails do not share a
# sleeper body); sleeper spacing 0.6 m; UIC60-type rail EI = 6.4e6 N m^2 (60 kg/m); lumped
# variant: n_eff = 3 sleepers per wheelset; modal variant: a rail segment of 2b + 2 x 1.8 m per
# bogie (the rail coupling across the 11.7 m between bogies is neglected), 10 sleepers and
# n_modes = 10 per segment, the wheels fixed on it while the bump passes at the vehicle speed
# (as the paper's time-delayed axle inputs do: no sleeper-passing excitation); heights: car-body
# CG 0.9 m above the secondary springs, these 0.1 m above the bogie CG, primary lateral springs
# 0.1425 m below it, floor 0.8 m below the car-body CG; Hertz contact C_H = G^-1.5,
# G = 4.57e-8 R^-0.149 (Zhai), R = 0.4575 m.  Gravity acts on every mass: the runs start from
# the static equilibrium (lagrange_gen.runtime.simulate.static_equilibrium).
from __future__ import annotations

import numpy as np
import sympy as sp

from lagrange_gen import Model
from lagrange_gen.components import Hertz
from lagrange_gen.track import DiscreteSupports, EulerBernoulliRail, MovingContact

G_ACC = 9.81
MASSES = dict(Mc=48200.0, Mb=3086.0, Mw=1675.0)
MASS_TOTAL = MASSES["Mc"] + 2 * MASSES["Mb"] + 4 * MASSES["Mw"]
P0 = G_ACC * MASS_TOTAL / 8.0                     # static wheel load, N (74.9 kN)
R_WHEEL = 0.4575
C_HERTZ = (4.57e-8 * R_WHEEL ** -0.149) ** -1.5   # N/m^(3/2)
K_HERTZ = 1.5 * C_HERTZ ** (2 / 3) * P0 ** (1 / 3)  # linearised at P0 (lumped variant)
GEOMETRY = dict(b=1.448, c=7.315, d=0.794, e=0.864, f=1.127)
SPACING, MARGIN = 0.6, 1.8                        # sleeper spacing; rail beyond the outer wheelsets (m)
TRACK = dict(EI=6.4e6, mr=60.0, ms=349.0, mbal=466.0, Kpv=7.8e7, Cpv=5.0e4, Kbv=2.947e7, Cbv=5.0e4,
             Kfj=7.0e7, Cfj=5.0e4)


def segment_length() -> float:
    """Rail segment under one bogie: 2 b + 2 MARGIN (m)."""
    return 2 * GEOMETRY["b"] + 2 * MARGIN


def axle_offsets() -> list[float]:
    """Distance of each wheelset behind the leading one (m): 0, 2b, 2c, 2c + 2b."""
    b, c = GEOMETRY["b"], GEOMETRY["c"]
    return [0.0, 2 * b, 2 * c, 2 * c + 2 * b]


def _vehicle(model: Model):
    """Parameters, 23 coordinates, energies and suspension elements of the coach (z up)."""
    t = model.t
    Mc, Jcx, Jcy, Jcz = model.parameters(Mc=(MASSES["Mc"], "kg"), Jcx=(8.167e5, "kg*m**2"),
                                         Jcy=(2.99e6, "kg*m**2"), Jcz=(4.5e6, "kg*m**2"))
    Mb, Jbx, Jby, Jbz = model.parameters(Mb=(MASSES["Mb"], "kg"), Jbx=(2.312e3, "kg*m**2"),
                                         Jby=(4.73e3, "kg*m**2"), Jbz=(4.73e3, "kg*m**2"))
    Mw, Jwx = model.parameters(Mw=(MASSES["Mw"], "kg"), Jwx=(900.0, "kg*m**2"))
    Kp, Cp, Ks, Cs = model.parameters(Kp=(2.984e6, "N/m"), Cp=(0.0, "N*s/m"), Ks=(8.788e6, "N/m"), Cs=(0.0, "N*s/m"))
    Kpy, Cpy, Ksy, Csy = model.parameters(Kpy=(4.5e6, "N/m"), Cpy=(0.0, "N*s/m"),
                                          Ksy=(8.465e5, "N/m"), Csy=(3.0e4, "N*s/m"))
    b, c, dd, e, f = model.parameters(**{k: (v, "m") for k, v in GEOMETRY.items()})
    h_cs, h_bs, h_bp, h_cf = model.parameters(h_cs=(0.9, "m"), h_bs=(0.1, "m"), h_bp=(0.1425, "m"), h_cf=(0.8, "m"))
    g = model.parameter("g", G_ACC, unit="m/s**2")
    yc, zc, phic, thc, psic = model.coordinates("y_c z_c phi_c theta_c psi_c")
    bog = [model.coordinates(f"y_b{j} z_b{j} phi_b{j} theta_b{j} psi_b{j}") for j in (1, 2)]
    ws = [model.coordinates(f"z_w{i} phi_w{i}") for i in (1, 2, 3, 4)]
    yt = model.inputs("yt1 yt2 yt3 yt4")
    D = lambda q: q.diff(t)
    T = (Mc * (D(yc)**2 + D(zc)**2) + Jcx * D(phic)**2 + Jcy * D(thc)**2 + Jcz * D(psic)**2) / 2
    Vg = g * (Mc * zc + Mw * sum(z for z, _ in ws))
    for (yb, zb, phib, thb, psib) in bog:
        T += (Mb * (D(yb)**2 + D(zb)**2) + Jbx * D(phib)**2 + Jby * D(thb)**2 + Jbz * D(psib)**2) / 2
        Vg += g * Mb * zb
    for (zw, phiw) in ws:
        T += (Mw * D(zw)**2 + Jwx * D(phiw)**2) / 2
    model.kinetic_energy = model.kinetic_energy + T
    model.potential_energy = model.potential_energy + Vg

    def body_lat(x, z):
        return yc + x * psic - z * phic

    def body_vert(x, y):
        return zc + y * phic - x * thc

    wheels = []        # (wheelset index k, side sign, vertical displacement UP of the contact point)
    for j, (yb, zb, phib, thb, psib) in enumerate(bog, start=1):
        xj = c if j == 1 else -c
        for s, sg in (("L", 1), ("R", -1)):
            model.element(f"sec_v{j}{s}", deflection=(zb + sg * dd * phib) - body_vert(xj, sg * dd), stiffness=Ks, damping=Cs)
        model.element(f"sec_y{j}", deflection=(yb - h_bs * phib) - body_lat(xj, -h_cs), stiffness=2 * Ksy, damping=2 * Csy)
        for k, xw in ((2 * j - 1, b), (2 * j, -b)):
            zw, phiw = ws[k - 1]
            for s, sg in (("L", 1), ("R", -1)):
                model.element(f"prim_v{k}{s}", deflection=(zw + sg * f * phiw) - (zb + sg * f * phib - xw * thb),
                              stiffness=Kp, damping=Cp)
                wheels.append((k, s, zw + sg * e * phiw))
            model.element(f"prim_y{k}", deflection=yt[k - 1] - (yb + xw * psib + h_bp * phib), stiffness=2 * Kpy, damping=2 * Cpy)
    model.output("acc_body_vert", zc.diff(t, 2))                       # floor, at the CG
    model.output("acc_body_lat", body_lat(0, -h_cf).diff(t, 2))       # floor, below the CG
    model.output("acc_body_pitch", thc.diff(t, 2))
    model.output("acc_body_roll", phic.diff(t, 2))
    return wheels


LATERAL_INPUTS = ("Fy_c", "Fy_b1", "Fy_b2")
A_LAT_PAPER = -0.0036          # the paper's initial lateral floor acceleration, m/s^2
LATERAL_READINGS = ("body", "vehicle")


def lateral_forces(reading: str = "body", a0: float = A_LAT_PAPER) -> dict:
    """Constant lateral input forces (N) that give the floor an initial lateral acceleration ``a0``.

    From rest (static equilibrium or unloaded: the lateral springs carry no force, by symmetry)
    the mass matrix is diagonal, so at ``t = 0`` a force ``F`` at the car body's centre of mass
    gives ``y_c'' = F / M_c`` and ``phi_c'' = 0``, and the floor point below the centre of mass
    (``y_c + h_cf phi_c``) accelerates at ``F / M_c``.  Hence:

    ``"body"``: a single force on the car body, ``F_c = M_c a0`` (-173.5 N for ``a0`` =
    -0.0036 m/s^2), bogies unloaded.

    ``"vehicle"``: a uniform lateral field on every body (a cant deficiency, or the track
    tilted by ``a0 / g``), ``F_c = M_c a0``, ``F_b = M_b a0`` on each bogie (-11.1 N); the
    wheelsets' share ``4 M_w a0`` goes straight into the track (their lateral motion is the
    prescribed input ``yt``).  Either way the floor starts at ``a0``.

    Returns
    -------
    dict
        ``{"Fy_c": ..., "Fy_b1": ..., "Fy_b2": ...}`` in N, +y to the left.
    """
    if reading not in LATERAL_READINGS:
        raise ValueError(f"lateral reading must be one of {', '.join(LATERAL_READINGS)}, got {reading!r}")
    if not np.isfinite(a0):
        raise ValueError(f"lateral acceleration a0 must be finite, got {a0!r}")
    Fb = MASSES["Mb"] * a0 if reading == "vehicle" else 0.0
    return {"Fy_c": MASSES["Mc"] * a0, "Fy_b1": Fb, "Fy_b2": Fb}


def _lumped_track(model: Model, wheels, r) -> None:
    """A rail/sleeper/ballast column under each wheelset (n_eff = 3 sleepers), linearised Hertz (35 DOF)."""
    t = model.t
    tr = TRACK
    mr, ms, mbal = model.parameters(mr=(tr["mr"], "kg/m"), ms=(tr["ms"], "kg"), mbal=(tr["mbal"], "kg"))
    Kpv, Cpv, Kbv, Cbv, Kfj, Cfj = model.parameters(
        Kpv=(tr["Kpv"], "N/m"), Cpv=(tr["Cpv"], "N*s/m"), Kbv=(tr["Kbv"], "N/m"), Cbv=(tr["Cbv"], "N*s/m"),
        Kfj=(tr["Kfj"], "N/m"), Cfj=(tr["Cfj"], "N*s/m"))
    n_eff, a_sl = model.parameters(n_eff=3.0, a_sl=(SPACING, "m"))
    kH = model.parameter("kH", K_HERTZ, unit="N/m")
    g = [p for p in model.params if p.name == "g"][0]
    cols = [model.coordinates(f"z_rail{i} z_slp{i} z_bal{i}") for i in (1, 2, 3, 4)]    # z up
    m_rail = 2 * mr * n_eff * a_sl
    model.kinetic_energy = model.kinetic_energy + sum(
        (m_rail * zr.diff(t)**2 + n_eff * ms * zs.diff(t)**2 + n_eff * mbal * zb.diff(t)**2) / 2 for zr, zs, zb in cols)
    model.potential_energy = model.potential_energy + g * sum(m_rail * zr + n_eff * (ms * zs + mbal * zb) for zr, zs, zb in cols)
    for k, s, zup in wheels:
        zr = cols[k - 1][0]
        # penetration: wheel down relative to the rail top (rail up by -r, r positive down)
        model.element(f"contact{k}{s}", deflection=(zr - r[(k, s)]) - zup, stiffness=kH)
    for k, (zr, zs, zb) in enumerate(cols, start=1):
        model.element(f"pad{k}", deflection=zs - zr, stiffness=2 * n_eff * Kpv, damping=2 * n_eff * Cpv)
        model.element(f"slp_bal{k}", deflection=zb - zs, stiffness=2 * n_eff * Kbv, damping=2 * n_eff * Cbv)
        model.element(f"subgrade{k}", deflection=-zb, stiffness=2 * n_eff * Kfj, damping=2 * n_eff * Cfj)
    model.output("rail_defl1", -cols[0][0])                                 # positive down


def _modal_track(model: Model, wheels, r, n_modes: int) -> dict:
    """Per bogie and rail side, a modal rail segment on 3-layer discrete supports; Hertz contacts."""
    tr = TRACK
    shared = dict(EI=model.parameter("EI", tr["EI"], unit="N*m**2"), mass=model.parameter("mr", tr["mr"], unit="kg/m"))
    sup = dict(k_pad=model.parameter("Kpv", tr["Kpv"], unit="N/m"), c_pad=model.parameter("Cpv", tr["Cpv"], unit="N*s/m"),
               sleeper_mass=model.parameter("ms_half", tr["ms"] / 2, unit="kg"),
               k_ballast=model.parameter("Kbv", tr["Kbv"], unit="N/m"), c_ballast=model.parameter("Cbv", tr["Cbv"], unit="N*s/m"),
               ballast_mass=model.parameter("mbal_half", tr["mbal"] / 2, unit="kg"),
               k_subgrade=model.parameter("Kfj", tr["Kfj"], unit="N/m"), c_subgrade=model.parameter("Cfj", tr["Cfj"], unit="N*s/m"))
    law = Hertz(C_H=model.parameter("C_H", C_HERTZ, unit="N/m**1.5"))
    L = segment_length()
    xs = np.arange(L / 2 - 4.5 * SPACING, L / 2 + 4.6 * SPACING, SPACING)        # 10 sleepers, centred
    rails, contacts = {}, {}
    for j in (1, 2):
        for s in ("L", "R"):
            rail = EulerBernoulliRail(L, n_modes, gravity=True, prefix=f"r{s}{j}", **shared).add_to(model)
            DiscreteSupports(xs, gravity=True, prefix=f"s{s}{j}", **sup).add_to(model, rail)
            rails[(j, s)] = rail
    b = GEOMETRY["b"]
    for k, s, zup in wheels:
        j = 1 if k <= 2 else 2
        x0 = L / 2 + (b if k % 2 == 1 else -b)           # leading wheelset of the bogie ahead
        contacts[(k, s)] = MovingContact(f"c{k}{s}", rails[(j, s)], wheel=-zup, x0=x0, speed=sp.S.Zero,
                                         law=law, irregularity=r[(k, s)]).add_to(model)
    model.output("rail_defl1", contacts[(1, "L")].deflection)              # positive down
    return {"rails": rails, "contacts": contacts}


def build_model(track: str = "modal", n_modes: int = 10, name: str | None = None,
                lateral_loads: bool = False) -> Model:
    """The coach on its track.

    Parameters
    ----------
    track : {"modal", "lumped"}
        Modal rail segments on discrete 3-layer supports (Hertz contacts), or one lumped
        rail/sleeper/ballast column per wheelset (linearised Hertz): the paper's 35 DOF.
    n_modes : int
        Rail modes per segment (modal track).
    lateral_loads : bool
        Add the lateral input forces ``Fy_c`` (on the car body), ``Fy_b1``, ``Fy_b2`` (on the
        bogies), each applied at the body's centre of mass along its lateral coordinate
        (generalised force ``Q_y = F``, no moment): the paper's "input lateral forces"
        (:func:`lateral_forces`).  Off by default (the model, and its cached build, unchanged).

    Returns
    -------
    Model
        Inputs: ``rL1..rL4``, ``rR1..rR4`` (vertical irregularity under the left/right wheel of
        wheelset i, positive down: a bump is negative) and ``yt1..yt4`` (lateral), and with
        ``lateral_loads`` ``Fy_c, Fy_b1, Fy_b2`` (N, +y to the left).  Attribute
        ``model.track`` holds the lagrange_gen.track objects (modal).
    """
    if track not in ("modal", "lumped"):
        raise ValueError(f"track must be 'modal' or 'lumped', got {track!r}")
    base = "lateral_35dof" if track == "lumped" else f"lateral_coach_modal{n_modes}"
    model = Model(name or (base + ("_lat" if lateral_loads else "")))
    wheels = _vehicle(model)
    if lateral_loads:
        ys = {q.func.__name__: q for q in model.q}
        for inp, coord in zip(model.inputs(LATERAL_INPUTS), ("y_c", "y_b1", "y_b2")):
            model.load(f"lat_{coord}", along=ys[coord], force=inp)
    r = {}
    for s in ("L", "R"):
        for k, inp in enumerate(model.inputs(f"r{s}1 r{s}2 r{s}3 r{s}4"), start=1):
            r[(k, s)] = inp
    if track == "lumped":
        _lumped_track(model, wheels, r)
        model.track = None
    else:
        model.track = _modal_track(model, wheels, r, n_modes)
    return model


model = build_model("lumped")    # the paper's 35 DOF; the study (below) builds the modal track


# --------------------------------------------------------------------------- study
BUMP_READINGS = ("left", "both", "opposite")


def bump_inputs(t: np.ndarray, speed: float, height: float = 0.005, length: float = 1.0, t_start: float = 0.1,
                reading: str = "left") -> dict:
    """The paper's bump y = H sin(pi v (t - tau) / L_b) under every wheel, delayed by tau = A_i / v.

    ``reading="left"``: the bump on the left rail only (the paper's assumption list and
    conclusion); ``"both"``: the same bump on both rails, in phase (a vertical-profile bump);
    ``"opposite"``: +bump on the left, -bump on the right (Section 4's "opposite on left and
    right rail").  Values positive down (a bump is negative).
    """
    if reading not in BUMP_READINGS:
        raise ValueError(f"bump reading must be one of {', '.join(BUMP_READINGS)}, got {reading!r}")
    from lagrange_gen.track import bump

    out = {}
    for k, tau in enumerate(axle_offsets(), start=1):
        y = bump(t, speed, height, length, delay=t_start + tau / speed)
        out[f"rL{k}"] = y
        out[f"rR{k}"] = {"left": np.zeros_like(t), "both": y.copy(), "opposite": -y}[reading]
        out[f"yt{k}"] = np.zeros_like(t)
    return out


def run_speeds(speeds=(15.0, 30.0, 45.0, 60.0), reading: str = "left", track: str = "modal", height: float = 0.005,
               length: float = 1.0, start: str = "static", bump_start: float | None = None,
               lateral: str | None = None, a_lat: float = A_LAT_PAPER, t_end: float | None = None) -> dict:
    """Rail deflection under the leading wheels against speed: static, maximum, dynamic part.

    ``start="static"``: every run starts at rest in the static equilibrium (the bump reaches the
    leading wheel at ``bump_start``, default 0.1 s).  ``start="unloaded"``: the paper's start,
    every coordinate zero (springs unloaded, wheels touching the rails) with gravity acting, so
    the vehicle first drops onto the track (body acceleration ``-g`` at ``t = 0``); the bump
    starts at ``bump_start``, default 0 (the paper's ``y = H sin(pi v t / L)`` for
    ``0 <= t <= L / v`` under the leading wheel).  ``lateral`` (``"body"`` or ``"vehicle"``,
    :func:`lateral_forces`): constant lateral input forces from ``t = 0`` giving the floor the
    initial lateral acceleration ``a_lat`` (the static equilibrium is the one without them).
    ``t_end``: run length (s), default long enough for the last axle to leave the bump.

    Per speed: ``rail_defl_*`` under the leading left wheel (``rail_defl1``), and
    ``rail_defl_right_*`` under the leading right wheel (the modal track's right rail; the
    lumped track has one column per wheelset, so the two are the same there).
    """
    import lagrange_gen as lg
    from lagrange_gen.runtime.simulate import static_equilibrium

    if start not in ("static", "unloaded"):
        raise ValueError(f"start must be 'static' or 'unloaded', got {start!r}")
    forces = None if lateral is None else lateral_forces(lateral, a_lat)
    t_bump = (0.1 if start == "static" else 0.0) if bump_start is None else float(bump_start)
    m = build_model(track, lateral_loads=forces is not None)
    system = lg.build(lg.derive(m))
    q0 = np.array([-1e-3 if n.startswith(("z_w", "z_b", "z_c", "z_rail", "z_slp", "z_bal")) else
                   (1e-3 if n.startswith(("zs_", "zb_")) else 0.0) for n in system.coordinates])
    qe = static_equilibrium(system, q0=q0)
    y0 = np.concatenate([qe, np.zeros_like(qe)]) if start == "static" else np.zeros(2 * qe.size)
    right = _right_deflection(m, system)
    out = {"n_coordinates": system.n, "track": track, "bump_reading": reading, "bump_H_mm": 1e3 * height,
           "bump_L_m": length, "start": start, "bump_start_s": t_bump, "by_speed": {}}
    if forces is not None:
        out.update(lateral_reading=lateral, lateral_a0=a_lat, lateral_forces_N=forces)
    w_static = _static_deflection(system, qe)
    w_static_r = float(right(qe[:, None])[0])
    for v in speeds:
        t_stop = max(t_bump + (axle_offsets()[-1] + length) / v + 0.4, 1.2) if t_end is None else float(t_end)
        t = np.linspace(0.0, t_stop, int(t_stop * 5000) + 1)
        inputs = bump_inputs(t, v, height, length, t_start=t_bump, reading=reading)
        if forces is not None:
            inputs.update({k: np.full_like(t, f) for k, f in forces.items()})
        # the Hertz lift-offs are located as events (the default); stepping through them
        # (events=False) gives the same deflections to 1e-5 mm (benchmarks/bench_hertz_restarts.py)
        res = lg.simulate(system, t, inputs=inputs, y0=y0, max_step=1e-4)
        w = res.outputs["rail_defl1"]
        w_r = right(res.q)
        lat = res.outputs["acc_body_lat"]
        tail = t >= t[-1] - 0.2
        out["by_speed"][f"{v:g}"] = {"rail_defl_static_mm": 1e3 * w_static, "rail_defl_max_mm": 1e3 * float(w.max()),
                                     "rail_defl_max_time_s": float(t[int(np.argmax(w))]),
                                     "rail_defl_dynamic_mm": 1e3 * float(w.max() - w_static),
                                     "rail_defl_right_static_mm": 1e3 * w_static_r,
                                     "rail_defl_right_max_mm": 1e3 * float(w_r.max()),
                                     "rail_defl_right_dynamic_mm": 1e3 * float(w_r.max() - w_static_r),
                                     "acc_body_vert_max": float(np.abs(res.outputs["acc_body_vert"]).max()),
                                     "acc_body_vert_t0": float(res.outputs["acc_body_vert"][0]),
                                     "acc_body_lat_max": float(np.abs(lat).max()),
                                     "acc_body_lat_t0": float(lat[0]),
                                     "acc_body_lat_last_0.2s_max": float(np.abs(lat[tail]).max()),
                                     "acc_body_roll_max": float(np.abs(res.outputs["acc_body_roll"]).max()),
                                     "_t": t, "_w": w, "_w_right": w_r, "_lat": lat}
    return out


def _right_deflection(m: Model, system):
    """A function of ``q`` (n, nt) giving the rail deflection (m, down) under the leading right wheel."""
    if m.track is None:                                    # lumped: one rail column per wheelset
        i = list(system.coordinates).index("z_rail1")
        return lambda q: -np.asarray(q)[i]
    expr = m.track["contacts"][(1, "R")].deflection
    funcs = sorted(expr.atoms(sp.core.function.AppliedUndef), key=lambda f: f.func.__name__)
    idx = [list(system.coordinates).index(f.func.__name__) for f in funcs]
    syms = sp.symbols(f"x0:{len(funcs)}")
    fn = sp.lambdify(syms, expr.subs(dict(zip(funcs, syms))), "numpy")
    return lambda q: np.asarray(fn(*np.asarray(q)[idx]), dtype=float) * np.ones(np.shape(q)[1:])


def _static_deflection(system, qe) -> float:
    """``rail_defl1`` (m) in the static equilibrium ``qe``: a one-sample run at rest."""
    import lagrange_gen as lg

    t = np.array([0.0, 1e-6])
    zero = {n: np.zeros(2) for n in system.inputs}
    return float(lg.simulate(system, t, inputs=zero, y0=np.concatenate([qe, np.zeros_like(qe)])).outputs["rail_defl1"][0])


def _figure_one(out: dict, a, path) -> None:
    """Deflection histories and maximum against speed, one bump reading."""
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(7.5, 3.0))
    for v, row in out["by_speed"].items():
        ax1.plot(row["_t"], 1e3 * row["_w"], lw=0.8, label=f"{v} m/s")
    ax1.set_xlabel("t (s)")
    ax1.set_ylabel("rail deflection, wheel 1 left (mm)")
    ax1.legend(fontsize=7)
    vs = [float(v) for v in out["by_speed"]]
    ax2.plot(vs, [r["rail_defl_max_mm"] for r in out["by_speed"].values()], "o-", label="this model, max")
    ax2.plot([15.0], [1.5], "k*", ms=10, label="paper: max ~1.5 mm at 15 m/s")
    ax2.set_xlabel("speed (m/s)")
    ax2.set_ylabel("max rail deflection (mm)")
    ax2.legend(fontsize=7)
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.suptitle(f"Seed 003: {1e3 * a.height:g} mm x {a.length:g} m bump ({a.bump} rail), {out['track']} track, "
                 f"start {a.start}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _figure_readings(outs: dict, a, path) -> None:
    """Static, maximum and dynamic part of the rail deflection against speed, per bump reading."""
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(7.5, 3.0))
    for (reading, out), mk in zip(outs.items(), "osd"):
        vs = [float(v) for v in out["by_speed"]]
        rows = list(out["by_speed"].values())
        mx = [max(r["rail_defl_max_mm"], r["rail_defl_right_max_mm"]) for r in rows]
        ax1.plot(vs, mx, mk + "-", label=f"{reading}: max")
        ax2.plot(vs, [m - r["rail_defl_static_mm"] for m, r in zip(mx, rows)], mk + "-", label=reading)
    static = next(iter(outs.values()))["by_speed"]
    ax1.axhline(next(iter(static.values()))["rail_defl_static_mm"], color="0.5", ls="--", lw=0.8, label="static sag")
    ax1.plot([15.0], [1.5], "k*", ms=10, label="paper: ~1.5 mm at 15 m/s")
    ax1.set_ylabel("max deflection, lead wheels (mm)")
    ax2.set_ylabel("dynamic part (mm)")
    for ax in (ax1, ax2):
        ax.set_xlabel("speed (m/s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"Seed 003: {1e3 * a.height:g} mm x {a.length:g} m bump, three readings, {a.track} track, "
                 f"start {a.start}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _main(argv=None) -> int:
    import argparse
    import json
    from pathlib import Path

    ap = argparse.ArgumentParser(description="Seed 003: rail deflection against speed over the bump")
    ap.add_argument("--speeds", type=float, nargs="+", default=[15.0, 30.0, 45.0, 60.0])
    ap.add_argument("--bump", choices=list(BUMP_READINGS) + ["all"], default="left",
                    help="bump on the left rail, both rails in phase, opposite phases, or all three in turn")
    ap.add_argument("--track", choices=["modal", "lumped"], default="modal")
    ap.add_argument("--start", choices=["static", "unloaded"], default="static",
                    help="start at rest in the static equilibrium, or unloaded (the paper's drop under gravity)")
    ap.add_argument("--bump-start", type=float, default=None, help="time the bump reaches the leading wheel (s)")
    ap.add_argument("--height", type=float, default=0.005, help="bump height H (m)")
    ap.add_argument("--length", type=float, default=1.0, help="bump length L_b (m)")
    ap.add_argument("--lateral", choices=["none"] + list(LATERAL_READINGS), default="none",
                    help="constant lateral input forces from t = 0: on the car body, or on every body (lateral_forces)")
    ap.add_argument("--lateral-acc", type=float, default=A_LAT_PAPER,
                    help="initial lateral floor acceleration the forces give (m/s^2, default the paper's -0.0036)")
    ap.add_argument("--t-end", type=float, default=None, help="run length (s); default until the last axle has passed")
    ap.add_argument("--figure-name", default=None,
                    help="default vt_rail_deflection_speed.png, or vt_rail_deflection_readings.png with --bump all")
    ap.add_argument("--figures", default=str(Path(__file__).resolve().parent.parent / "docs" / "figures"))
    ap.add_argument("--save-json", default=None, help="merge the result into this JSON file under --json-key")
    ap.add_argument("--json-key", default=None, help="key for --save-json (required with it)")
    a = ap.parse_args(argv)
    for name in ("height", "length"):
        if not (np.isfinite(getattr(a, name)) and getattr(a, name) > 0):
            ap.error(f"--{name} must be a positive number, got {getattr(a, name)}")
    if a.bump_start is not None and not (np.isfinite(a.bump_start) and a.bump_start >= 0):
        ap.error(f"--bump-start must be a time >= 0 s, got {a.bump_start}")
    if a.t_end is not None and not (np.isfinite(a.t_end) and a.t_end > 0):
        ap.error(f"--t-end must be a positive time (s), got {a.t_end}")
    if not np.isfinite(a.lateral_acc):
        ap.error(f"--lateral-acc must be a finite acceleration (m/s^2), got {a.lateral_acc}")
    if not all(np.isfinite(v) and v > 0 for v in a.speeds):
        ap.error(f"--speeds must hold positive speeds (m/s), got {a.speeds}")
    if (a.save_json is None) != (a.json_key is None):
        ap.error("--save-json and --json-key go together: give both or neither")
    lateral = None if a.lateral == "none" else a.lateral
    readings = BUMP_READINGS if a.bump == "all" else (a.bump,)
    outs = {r: run_speeds(a.speeds, r, a.track, a.height, a.length, a.start, a.bump_start, lateral, a.lateral_acc,
                          a.t_end) for r in readings}
    if a.figures:
        import matplotlib
        matplotlib.use("Agg")
        name = a.figure_name or ("vt_rail_deflection_readings.png" if a.bump == "all" else "vt_rail_deflection_speed.png")
        path = Path(a.figures) / name
        (_figure_readings(outs, a, path) if a.bump == "all" else _figure_one(outs[a.bump], a, path))
        for out in outs.values():
            out["figure"] = str(Path("docs/figures") / name)
    for out in outs.values():
        for row in out["by_speed"].values():
            for k in [k for k in row if k.startswith("_")]:
                row.pop(k)
    result = outs if a.bump == "all" else outs[a.bump]
    if a.save_json:
        p = Path(a.save_json)
        data = json.loads(p.read_text()) if p.exists() else {}
        data[a.json_key] = result
        p.write_text(json.dumps(data, indent=1) + "\n")
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(_main())
