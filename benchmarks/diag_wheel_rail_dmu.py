"""Diagnosis of the DMU car's divergence on S1002/UIC60 contact tables (issue 29, item 4); JSON out.

Two parts.

1. **One wheelset** (lateral ``y``, bounce ``z``, roll ``phi``, yaw ``psi``; the DMU's masses,
   primary springs to a fixed frame, track-bed springs ``k_tz`` preloaded with the wheel load
   ``Q0``, Kalker's linear creep at ``V``) with three normal contacts: ``conicity`` (the cone
   ``dr = s lam y`` as the wheel's rise, lam = 0.15), ``tables_rolling_radius`` (the table's
   rolling-radius change as the wheel's rise and the lateral normal force ``-s Q tan(delta)`` as a
   load at the contact point: the formulation of the DMU and freight cars before the fix) and
   ``tables_rigid_contact`` (``ProfileContact.approach``: the rigid contact's axle rise and roll,
   one potential).  For each: the stiffness and damping blocks, the asymmetry of the stiffness
   with the creep off (its conservative part), the lateral stiffness left when bounce and roll
   are condensed out, and the eigenvalue with the largest real part at ``V``.
2. ``--model FILE`` (e.g. ``examples/dmu_trailer_profiles.py``, or main's copy with
   ``PYTHONPATH`` on main): the whole car's linearisation about ``q = 0`` at ``V``: the largest
   eigenvalues with and without creep, the growing mode's main coordinates, the sign of its
   potential energy ``v^T K v`` (negative: a static divergence, not flutter) and the largest
   asymmetry of ``K`` with the creep off.
3. ``--freight``: the freight car's linear critical speed on the tables and on its conicity law
   (``examples/freight_run.critical_speed``), the check that the fix holds there too.

Run: ``python benchmarks/diag_wheel_rail_dmu.py [--speed KMH] [--model FILE] [--no-wheelset] [--freight] [--out FILE]``.
"""
from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import track
from lagrange_gen.runtime.evaluators import NumpyEvaluator
from lagrange_gen.runtime.linear import first_order_matrix, linear_matrices
from lagrange_gen.track.wheel_rail import data_file
from lagrange_gen.track.wheel_rail.model_contact import ProfileContact
from _report import emit  # noqa: E402

G = 9.81
Q0 = (33142.0 + 2 * 2841.3 + 4 * 1747.0) * G / 8      # the DMU's static wheel load (N)
B0, R0, Y_P = 0.7465, 0.43, 1.0
K_TZ, C_TZ, LAM = 1.0e8, 6.0e4, 0.15
KPX, KPY, KPZ = 2 * (365.69 + 44145.0) * 1e3, 2 * (365.69 + 2118.0) * 1e3, 2 * (682.77 + 71.9618) * 1e3
F11, F22 = 9.0e6, 8.0e6


def _contact() -> ProfileContact:
    geo = track.ContactGeometry(track.WheelProfile.read(data_file("MBench_S1002_v3.prw")),
                                track.RailProfile.read(data_file("MBench_UIC60_v3.prr")),
                                gauge=1.435, gauge_height=0.014, flange_back=1.360, wheel_radius=R0)
    return ProfileContact(geo.table(y_max=0.015, step=5e-5))


def wheelset(kind: str, pc: ProfileContact):
    """The one-wheelset model in table axes (y toward the right rail, z up, roll right side up)."""
    model = lg.Model(f"diag_wheelset_{kind}")
    t = model.t
    V = model.parameter("V", 10.0)
    f11, f22 = model.parameter("f11", F11), model.parameter("f22", F22)
    y, z, phi, psi = model.coordinates("y z phi psi")
    model.kinetic_energy = (1747.0 * (y.diff(t) ** 2 + z.diff(t) ** 2) + 1098.0 * phi.diff(t) ** 2
                            + 1098.0 * psi.diff(t) ** 2) / 2
    model.potential_energy = 2 * Q0 * z                   # the axle-box loads, balanced by the rails
    for s, side in ((1, "right"), (-1, "left")):
        zbox = z + s * Y_P * phi                          # axle box of this side (up)
        model.element(f"py_{side}", deflection=y, stiffness=KPY)
        model.element(f"pz_{side}", deflection=zbox, stiffness=KPZ)
        model.element(f"px_{side}", deflection=s * Y_P * psi, stiffness=KPX)
        zc = z + s * B0 * phi                             # the wheel's bottom point (up)
        yc = y + R0 * phi                                 # ... laterally: roll right side up moves it right
        if kind == "conicity":
            dr = s * LAM * y
            pen = -zc + dr
        elif kind == "tables_rolling_radius":
            dr = pc.delta_radius(side, y)
            pen = -zc + dr
        else:
            dr = pc.delta_radius(side, y)
            pen = pc.approach(side, y, z, phi)
        model.element(f"tz_{side}", deflection=pen, stiffness=K_TZ, damping=C_TZ, force=lambda dd, v: Q0)
        Q = Q0 + K_TZ * pen + C_TZ * pen.diff(t)
        xi_x = -s * B0 * psi.diff(t) / V - dr / R0        # longitudinal creepage (forward x)
        xi_y = yc.diff(t) / V - psi                        # lateral creepage
        model.load(f"cx_{side}", along=-s * B0 * psi, force=-f11 * xi_x)
        model.load(f"cy_{side}", along=yc, force=-f22 * xi_y)
        if kind == "tables_rolling_radius":               # the lateral normal force, as a load
            model.load(f"yn_{side}", along=yc, force=-s * Q * pc.tan_angle(side, y))
    return lg.derive(model)


def _blocks(eom, V: float) -> dict:
    names = [str(q).replace("(t)", "") for q in eom.q]
    M, C, K = linear_matrices(eom, {"V": V})
    _, _, K0 = linear_matrices(eom, {"V": V, "f11": 0.0, "f22": 0.0})
    lam = np.linalg.eigvals(first_order_matrix(M, C, K, NumpyEvaluator(eom).half_index))
    top = lam[np.argmax(lam.real)]
    kc = K0[0, 0] - K0[0, 1:3] @ np.linalg.solve(K0[1:3, 1:3], K0[1:3, 0])
    return {"coordinates": names, "K": np.round(K, 1).tolist(), "C": np.round(C, 1).tolist(),
            "K_creep_off_asymmetry": float(np.abs(K0 - K0.T).max()),
            "K_creep_off_yy": float(K0[0, 0]), "K_creep_off_y_phi": float(K0[0, 2]),
            "K_creep_off_phi_y": float(K0[2, 0]),
            "lateral_stiffness_condensed": float(kc - 2 * KPY),       # the contact's own, primary removed
            "largest_eigenvalue": [float(top.real), float(abs(top.imag))]}


def whole_car(path: str, V: float) -> dict:
    t0 = time.process_time()
    eom = lg.derive(lg.load_model(path))
    names = [str(q).replace("(t)", "") for q in eom.q]
    half = NumpyEvaluator(eom).half_index
    out: dict = {"model": path}
    for tag, extra in (("with_creep", {}), ("creep_off", {"f11": 0.0, "f22": 0.0})):
        M, C, K = linear_matrices(eom, {"V": V, **extra})
        lam, vec = np.linalg.eig(first_order_matrix(M, C, K, half))
        order = np.argsort(-lam.real)
        v = vec[:eom.n, order[0]]
        v = v / v[np.argmax(np.abs(v))]
        main = np.argsort(-np.abs(v))[:6]
        row = {"largest_eigenvalues": [[round(float(x.real), 4), round(float(abs(x.imag)), 4)] for x in lam[order[:4]]],
               "mode": [(names[k], round(float(abs(v[k])), 3)) for k in main]}
        if tag == "creep_off":
            vr = v.real
            row["vKv_over_vMv"] = float(vr @ K @ vr / (vr @ M @ vr)) if np.any(vr) else None
            asym = np.abs(K - K.T)
            i, j = np.unravel_index(np.argmax(asym), K.shape)
            row["K_asymmetry"] = {"max": float(asym.max()), "at": [names[i], names[j]],
                                  "K_ij": float(K[i, j]), "K_ji": float(K[j, i])}
            row["K_yy_wheelsets"] = [float(K[names.index(f"y_w{k}"), names.index(f"y_w{k}")]) for k in range(1, 5)]
        out[tag] = row
    out["cpu_s"] = round(time.process_time() - t0, 1)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=36.0, help="km/h")
    ap.add_argument("--model", default=None, help="a whole car's model file (part 2)")
    ap.add_argument("--no-wheelset", action="store_true", help="skip part 1")
    ap.add_argument("--freight", action="store_true", help="part 3: the freight car's linear critical speeds")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    V = args.speed / 3.6
    warnings.filterwarnings("ignore", message="q = q' = 0 is not an equilibrium")
    res: dict = {"speed_kmh": args.speed}
    if not args.no_wheelset:
        pc = _contact()
        d = {f"r_{s}'": float(pc.function(f"r_{s}", 1)._imp_(0.0)) for s in ("right", "left")}
        d.update({f"tan_{s}": float(pc.evaluate(f"tan_{s}", 0.0)) for s in ("right", "left")})
        d.update({f"r_{s}''": float(pc.function(f"r_{s}", 2)._imp_(0.0)) for s in ("right", "left")})
        d["h_c''"] = -float(pc.function("z", 2)._imp_(0.0))
        d["roll_c'"] = float(pc.function("roll", 1)._imp_(0.0))
        d["arm_right"] = float(pc.evaluate("arm_right", 0.0))
        d["Q0 (r_R + r_L)''"] = Q0 * (d["r_right''"] + d["r_left''"])
        d["2 Q0 h_c''"] = 2 * Q0 * d["h_c''"]
        res["table_at_y0"] = d
        res["wheelset"] = {k: _blocks(wheelset(k, pc), V)
                           for k in ("conicity", "tables_rolling_radius", "tables_rigid_contact")}
    if args.model:
        res["whole_car"] = whole_car(args.model, V)
    if args.freight:
        import sys

        examples = Path(__file__).resolve().parents[1] / "examples"
        sys.path.insert(0, str(examples))
        import freight_run as fr

        res["freight_linear_critical"] = {}
        for name in ("freight_18_9996.py", "freight_18_9996_profiles.py"):
            feom = lg.derive(lg.load_model(str(examples / name)))
            vc, fc = fr.critical_speed(feom)
            _, _, K = linear_matrices(feom, {"V": 100 / 3.6, "F_0": 0.0})     # creep off: conservative
            res["freight_linear_critical"][name] = {"kmh": round(vc, 2), "hz": round(fc, 3),
                                                    "K_asymmetry_creep_off": float(np.abs(K - K.T).max()),
                                                    "K_max": float(np.abs(K).max())}
    emit(res, args.out, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
