"""Pitch-plane 10-DOF half vehicle on a modal Euler-Bernoulli rail over discrete sleepers (after Talebitooti et al. 2018)."""
# Seed paper: R. Talebitooti, R. Bayat et al., "Active-suspension design for a special road-rail
# vehicle based on vehicle-track coupled model using genetic algorithm", Int. J. Acoust. Vib.
# 23(1), 9-15, 2018.  The run script is examples/vehicle_track_run.py.
#
# WHAT THE PAPER GIVES (text extraction, garbled): a 10-DOF half vehicle (car body bounce Zc and
# pitch thc, two bogies Zb/thb, four wheelsets Zw; half masses and inertias), primary K1/C1 per
# wheel, secondary K2/C2 per bogie, l1 semi bogie distance, l2 semi wheelbase; the front-bogie
# equation, reconstructed as
#   Mb Zb1'' + (C2 + 2C1) Zb1' + (K2 + 2K1) Zb1 - C2 (Zc' + l1 thc') - K2 (Zc + l1 thc)
#       - C1 (Zw1' + Zw2') - K1 (Zw1 + Zw2) (+ bogie pitch terms) = 0,
# so one K2 per bogie at x = +-l1 and one K1 per wheelset at +-l2 on its bogie; the rail an
# Euler-Bernoulli beam on N = 40 sleeper supports (NJ = 44 nodes), Zhai's Hertz contact; a wheel
# flat makes the contact force drop to zero (separation), then peak on impact, with a dominant
# period of ~10 ms afterwards; a PID actuator in each secondary suspension (3 gains each, tuned
# by a genetic algorithm) cuts the car-body acceleration by more than 60 % at low speed, less as
# the speed rises.  The parameter tables did not survive the extraction.
#
# THIS MODEL.  Vehicle: the paper's 10 DOF.  Track (one rail, the half vehicle's side), built with
# lagrange_gen.track: a rail of length L = (N + 1) a, simply supported at its ends, in n_modes
# Euler-Bernoulli modes w(x, t) = sum_k q_k(t) sin(k pi x / L) (Zhai's approach), on N sleepers
# at x_j = j a (a rail pad to a half-sleeper mass on a ballast spring + damper: two layers).
# Contact i at x_i(t) = x0_i + V t, penetration delta_i = Zw_i - w(x_i, t) - r_i(t), one-sided
# Hertz F = C_H max(0, delta)^(3/2) with C_H = G**-1.5, G = 4.57e-8 R**-0.149 m/N^(2/3) (Zhai),
# or Zhai's linearised spring k_H = 3/2 C_H^(2/3) P0^(1/3) (one-sided too).  Every vertical
# displacement is positive DOWN (the convention of lagrange_gen.track); r_i is the wheel's
# defect/irregularity input (positive down: a flat opens the gap).  Gravity acts on every mass
# and on the rail; the runs start from the static equilibrium.
#
# ACTIVE SUSPENSION (active=True): a force u_j in parallel with secondary suspension j (pushing
# the body up, the bogie down), u_j = Kp e_j + Ki s_j + Kd e_j' with the error e_j = z_j - zref_j
# (downward displacement of the body point above bogie j from its reference) and the integral
# s_j' = e_j a first-order state: s_j is a massless coordinate with a "damper" tau_s s_j'
# balanced by the load pid_on tau_s e_j, i.e. a half DOF of the project (eom.half_dof).  zref_j
# is the static position (set by the run script); pid_on = 0 freezes the integrators for the
# static equilibrium.
#
# ASSUMED VALUES (the paper's table is lost; a road-rail vehicle is short, so a 6.2 m wheel span
# fits on the paper's 40-sleeper rail): half vehicle Mc 8000 kg, Ic 4.0e4 kg m^2, Mb 600 kg,
# Ib 250 kg m^2, Mw 400 kg, K1 8e5 N/m, C1 1e4 N s/m, K2 2e5 N/m, C2 1.5e4 N s/m, l1 2.5 m,
# l2 0.6 m, wheel radius 0.42 m; UIC60 rail EI 6.625e6 N m^2, 60.64 kg/m; sleeper spacing
# 0.6 m, pad 7.8e7 N/m / 5e4 N s/m, half sleeper 125.5 kg, ballast + subgrade 4.78e7 N/m /
# 6e4 N s/m per half sleeper (Zhai-type data).
from __future__ import annotations

import math

import sympy as sp

from lagrange_gen import Model
from lagrange_gen.components import Hertz
from lagrange_gen.track import DiscreteSupports, EulerBernoulliRail, FiniteElementRail, MovingContact, OneSidedLinear

G_ACC = 9.81
# ---- assumed data (plain floats, SI)
VEHICLE = dict(Mc=8000.0, Ic=4.0e4, Mb=600.0, Ib=250.0, Mw=400.0, K1=8.0e5, C1=1.0e4,
               K2=2.0e5, C2=1.5e4, l1=2.5, l2=0.6)
TRACK = dict(EI=6.625e6, mr=60.64, a=0.6, kp=7.8e7, cp=5.0e4, ms=125.5, kb=4.78e7, cb=6.0e4)
R_WHEEL = 0.42
G_HERTZ = 4.57e-8 * R_WHEEL ** -0.149          # m/N^(2/3), Zhai
C_HERTZ = G_HERTZ ** -1.5                       # N/m^(3/2): F = C_H delta^(3/2)
WHEEL_X = (VEHICLE["l1"] + VEHICLE["l2"], VEHICLE["l1"] - VEHICLE["l2"],
           -VEHICLE["l1"] + VEHICLE["l2"], -VEHICLE["l1"] - VEHICLE["l2"])   # wheel 1 leads


def static_wheel_load() -> float:
    """Static load of one wheel of the half vehicle, N: g (Mc + 2 Mb + 4 Mw) / 4."""
    v = VEHICLE
    return G_ACC * (v["Mc"] + 2 * v["Mb"] + 4 * v["Mw"]) / 4.0


def linear_hertz_stiffness(load: float | None = None) -> float:
    """Zhai's linearised Hertz stiffness 3/2 P0^(1/3) / G at the static wheel load P0 (N/m)."""
    p0 = static_wheel_load() if load is None else load
    return 1.5 * p0 ** (1.0 / 3.0) / G_HERTZ


def rail_length(n_sleepers: int) -> float:
    """L = (N + 1) a: N sleepers at x_j = j a, the rail ends half-way to the next one."""
    return (n_sleepers + 1) * TRACK["a"]


def fe_nodes(n_sleepers: int) -> int:
    """Nodes of the finite-element rail: the paper's 44 for 40 sleepers, the same spacing (24.6/43 m) otherwise."""
    return int(round((n_sleepers + 1) * 43 / 41)) + 1


def vehicle_start(n_sleepers: int, x_centre: float | None = None) -> float:
    """Body-centre position at t = 0 (default: 1.5 m behind mid-rail)."""
    return rail_length(n_sleepers) / 2 - 1.5 if x_centre is None else x_centre


def build_model(n_sleepers: int = 40, n_modes: int | None = None, contact: str = "hertz",
                active: bool = False, x_centre: float | None = None, moving: bool = True,
                name: str | None = None, rail: str = "modal", n_nodes: int = 44,
                per_actuator: bool = False) -> Model:
    """The vehicle-track model (coordinates positive down).

    Parameters
    ----------
    n_sleepers : int
        Number N of sleeper supports (rail length (N + 1) a).
    n_modes : int, optional
        Rail modes (default N; ``rail="modal"`` only).
    contact : {"hertz", "linear", "bilateral"}
        One-sided Hertz ``C_H max(0, d)^(3/2)``, Zhai's linearised spring ``k_H max(0, d)``, or
        the same spring bilateral ``k_H d`` (never separates; LTI at ``V = 0``).
    active : bool
        Add the two PID secondary actuators and their integral states (2 half DOF).
    x_centre : float, optional
        Body-centre position at t = 0 (default :func:`vehicle_start`).
    moving : bool
        True: contacts at ``x0 + V t``.  False: the moving-irregularity model, the contacts
        stay at ``x0`` on the rail while the irregularity inputs pass at the vehicle speed
        (no sleeper-passing excitation; any run length; LTI with the bilateral contact).
    rail : {"modal", "fe"}
        The simply supported modal Euler-Bernoulli rail (``n_modes`` sine modes), or the paper's
        finite-element rail: ``n_nodes`` equally spaced nodes (Hermite cubic elements, pinned
        ends, the sleepers interpolated on the elements they fall on).
    n_nodes : int
        Nodes of the finite-element rail (default 44, the paper's NJ).
    per_actuator : bool
        With ``active``: separate gains ``Kp1, Ki1, Kd1`` and ``Kp2, Ki2, Kd2`` for the two
        actuators (the paper tunes each by its own GA); default one shared set ``Kp, Ki, Kd``.

    Returns
    -------
    Model
        With the attributes ``rail``, ``supports`` and ``contacts`` (lagrange_gen.track objects).
    """
    if contact not in ("hertz", "linear", "bilateral"):
        raise ValueError(f"contact must be 'hertz', 'linear' or 'bilateral', got {contact!r}")
    if rail not in ("modal", "fe"):
        raise ValueError(f"rail must be 'modal' or 'fe', got {rail!r}")
    n_modes = n_sleepers if n_modes is None else int(n_modes)
    track = f"{n_modes}m" if rail == "modal" else f"{n_nodes}n"
    pid = ("_pid2" if per_actuator else "_pid") if active else ""
    tag = f"{n_sleepers}s{track}_{contact}{pid}{'' if moving else '_fixed'}"
    model = Model(name or f"vt_talebitooti_{tag}")
    t = model.t
    v, tr = VEHICLE, TRACK
    Mc, Ic, Mb, Ib, Mw = model.parameters(Mc=(v["Mc"], "kg"), Ic=(v["Ic"], "kg*m**2"), Mb=(v["Mb"], "kg"),
                                          Ib=(v["Ib"], "kg*m**2"), Mw=(v["Mw"], "kg"))
    K1, C1, K2, C2 = model.parameters(K1=(v["K1"], "N/m"), C1=(v["C1"], "N*s/m"),
                                      K2=(v["K2"], "N/m"), C2=(v["C2"], "N*s/m"))
    l1, l2 = model.parameters(l1=(v["l1"], "m"), l2=(v["l2"], "m"))
    g = model.parameter("g", G_ACC, unit="m/s**2")
    V = model.parameter("V", 20.0, unit="m/s")                       # vehicle speed
    L = rail_length(n_sleepers)
    if rail == "modal":
        rail = EulerBernoulliRail(L, n_modes, EI=tr["EI"], mass=tr["mr"], gravity=True).add_to(model)
    else:
        rail = FiniteElementRail(L, n_nodes - 1, EI=tr["EI"], mass=tr["mr"], gravity=True).add_to(model)
    sup = DiscreteSupports([j * tr["a"] for j in range(1, n_sleepers + 1)], k_pad=tr["kp"], c_pad=tr["cp"],
                           sleeper_mass=tr["ms"], k_ballast=tr["kb"], c_ballast=tr["cb"], gravity=True)
    sup.add_to(model, rail)
    Zc, thc, Zb1, thb1, Zb2, thb2 = model.coordinates("Z_c theta_c Z_b1 theta_b1 Z_b2 theta_b2")
    Zw = model.coordinates("Z_w1 Z_w2 Z_w3 Z_w4")
    r = model.inputs("r1 r2 r3 r4")
    d = lambda q: q.diff(t)
    # pitch positive nose up: a point at x ahead of the centre moves down by Z - x theta
    model.kinetic_energy = model.kinetic_energy + (
        Mc * d(Zc)**2 + Ic * d(thc)**2 + Mb * (d(Zb1)**2 + d(Zb2)**2) + Ib * (d(thb1)**2 + d(thb2)**2)
        + Mw * sum(d(z)**2 for z in Zw)) / 2
    model.potential_energy = model.potential_energy - g * (Mc * Zc + Mb * (Zb1 + Zb2) + Mw * sum(Zw))
    # suspension (deflections positive in compression: upper body down relative to lower)
    model.element("sec1", deflection=(Zc - l1 * thc) - Zb1, stiffness=K2, damping=C2)
    model.element("sec2", deflection=(Zc + l1 * thc) - Zb2, stiffness=K2, damping=C2)
    for i, (zb, thb, sg) in enumerate([(Zb1, thb1, 1), (Zb1, thb1, -1), (Zb2, thb2, 1), (Zb2, thb2, -1)], start=1):
        model.element(f"prim{i}", deflection=(zb - sg * l2 * thb) - Zw[i - 1], stiffness=K1, damping=C1)
    if contact == "hertz":
        law = Hertz(C_H=model.parameter("C_H", C_HERTZ, unit="N/m**1.5"))
    elif contact == "linear":
        law = OneSidedLinear(model.parameter("k_H", linear_hertz_stiffness(), unit="N/m"))
    else:       # bilateral linear spring: with V = 0 the model is linear time-invariant
        kH = model.parameter("k_H", linear_hertz_stiffness(), unit="N/m")
        law = lambda dl, vl: kH * dl
    xc0 = vehicle_start(n_sleepers, x_centre)
    contacts = []
    for i in range(4):
        c = MovingContact(f"c{i + 1}", rail, wheel=Zw[i], x0=xc0 + WHEEL_X[i], speed=V if moving else sp.S.Zero, law=law, irregularity=r[i])
        contacts.append(c.add_to(model))
    if active:
        _add_pid(model, Zc, thc, Zb1, Zb2, l1, per_actuator)
    model.output("acc_body", Zc.diff(t, 2))
    model.output("acc_body_pitch", thc.diff(t, 2))
    model.output("acc_bogie1", Zb1.diff(t, 2))
    model.rail, model.supports, model.contacts = rail, sup, contacts
    return model


def _add_pid(model: Model, Zc, thc, Zb1, Zb2, l1, per_actuator: bool = False) -> None:
    """Two PID actuators across the secondary suspensions, with their integral states as half DOF.

    Error of actuator j: the downward displacement of the body point above bogie j from its
    reference, ``e_j = (Zc -+ l1 thc) - zref_j``; force up on the body (down on the bogie)
    ``u_j = Kp e_j + Ki s_j + Kd e_j'`` with ``s_j' = e_j``.  The integral ``s_j`` is a massless
    coordinate with the damper ``tau_s s_j'`` and the load ``pid_on tau_s e_j`` along it, so its
    equation is the first-order ``tau_s (s_j' - pid_on e_j) = 0``: a half DOF (``eom.half_dof``).
    ``pid_on = 0`` (for the static equilibrium only) freezes the integrators.  ``per_actuator``:
    gains ``Kp<j>, Ki<j>, Kd<j>`` of their own for actuator ``j``.
    """
    t = model.t
    if per_actuator:
        gains = [model.parameters(**{f"Kp{j}": (0.0, "N/m"), f"Ki{j}": (0.0, "N/(m*s)"), f"Kd{j}": (0.0, "N*s/m")})
                 for j in (1, 2)]
    else:
        gains = [model.parameters(Kp=(0.0, "N/m"), Ki=(0.0, "N/(m*s)"), Kd=(0.0, "N*s/m"))] * 2
    tau = model.parameter("tau_s", 1.0, unit="N*s/m")     # scale of the integrator equation (any > 0)
    # pid_on = 0 freezes the integrators (s' = 0): the static equilibrium of the passive vehicle
    # is then found with s = 0, and zref set from it (at rest s' = e would pin the body at zref)
    on = model.parameter("pid_on", 1.0)
    zref = model.parameters(zref1=(0.0, "m"), zref2=(0.0, "m"))
    s = model.coordinates("s_1 s_2")
    for j, (zb, sg) in enumerate([(Zb1, -1), (Zb2, 1)]):
        zbody = Zc + sg * l1 * thc
        e = zbody - zref[j]
        model.element(f"int{j + 1}", deflection=s[j], damping=tau)
        model.load(f"int_in{j + 1}", along=s[j], force=on * tau * e)
        Kp, Ki, Kd = gains[j]
        u = Kp * e + Ki * s[j] + Kd * e.diff(t)
        model.load(f"act{j + 1}", along=zb - zbody, force=u)      # up on the body, down on the bogie
        model.output(f"u{j + 1}", u)
        model.output(f"e{j + 1}", e)


model = build_model()      # the paper's N = 40 sleepers: 90 coordinates
