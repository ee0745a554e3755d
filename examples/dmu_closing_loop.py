"""Closing the loop on seed 000: data from the nonlinear DMU trailer car, fitted with the vertical linear one.

1. The "truth" is a nonlinear model of the IRICo DMU trailer car (Sayyaadi & Shokouhi 2009):
   ``--truth nonlinear`` (default) is ``examples/dmu_trailer_nonlinear.py`` (Berg air springs
   with their air masses and Haupt-Sedlan nodes, the bilinear Table 3 dampers, gravity);
   ``--truth full`` is the spatial model ``examples/dmu_trailer.py`` (42 body DOF + 28 internal
   states, creep contact on a track bed; both rails get the same elevation, no alignment). Both
   carry the APU load of ``dmu_trailer_vertical_apu.py`` (a rotating unbalance m e = 0.02 kg m at
   50 Hz, F0 = 1974 N, vertical, at x = -3 m on the car body; the script adds it to the first).
2. It runs the car over a random vertical track (the German high-disturbance spectrum, one profile
   under all four wheelsets, delayed by their distance at the speed), starting from the static
   equilibrium, and writes five car-body and bogie-frame accelerations with Gaussian sensor noise
   (``--noise`` times each channel's standard deviation) and the four wheelset inputs to a CSV.
3. It fits ``examples/dmu_trailer_vertical.py`` (6 DOF, linear springs and dampers, no APU, no
   gravity; ks, cs, kp, cp free) to that record with ``python -m lagrange_gen fit`` and prints
   the NRMSE before and after, the effects ``fit`` added and the best candidates it tried.

Usage (one command; the report lands in ``--out``)::

    python examples/dmu_closing_loop.py [--truth nonlinear|full] [--speed 44] [--seconds 16]
                                        [--rate 1000] [--noise 0.02] [--track-scale 1]
                                        [--out fit-dmu-loop]

What was found and what the effect vocabulary cannot express: ``docs/studies/closing_the_loop_dmu.md``.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import track
from lagrange_gen.runtime.simulate import static_equilibrium

HERE = Path(__file__).resolve().parent
CHANNELS = ["acc_body_center", "acc_body_b1", "acc_body_b2", "acc_bogie1", "acc_bogie2"]
LC, LW = 9.5, 1.25                        # ASSUMED semi bogie-centre distance, semi wheelbase (m)
WHEELSETS = (0.0, 2 * LW, 2 * LC, 2 * LC + 2 * LW)   # distance behind the first wheelset (m)
APU = {"me": 0.02, "f": 50.0, "x": -3.0}  # kg m, Hz, m (docs/studies/seed_models.md, ASSUMED)


#: The full model's channels (examples/dmu_trailer.py) under the vertical model's names.
FULL_CHANNELS = {"acc_body_center": "acc_c_z", "acc_body_b1": "acc_c1_z", "acc_body_b2": "acc_c2_z",
                 "acc_bogie1": "acc_b1_z", "acc_bogie2": "acc_b2_z"}


def truth_model(kind: str = "nonlinear") -> tuple[lg.Model, dict[str, str]]:
    """The nonlinear DMU model with the APU unbalance load on its car body, and its channel names.

    Parameters
    ----------
    kind : {"nonlinear", "full"}
        ``dmu_trailer_nonlinear.py`` (vertical, 10 DOF + 4 half DOF), to which
        ``model.load("apu", along=z_c + x_apu theta_c, force=F0 sin(2 pi f t))``,
        ``F0 = m e (2 pi f)^2``, and the missing channels are added; or ``dmu_trailer.py``
        (spatial, 46 DOF + 24 half DOF), which holds the same APU load already.

    Returns
    -------
    (Model, dict)
        The model and ``{vertical model's channel: truth's output}``.
    """
    if kind == "full":
        path = HERE / "dmu_trailer.py"
        if not path.is_file():
            raise SystemExit(f"dmu_closing_loop: {path.name} is not in {HERE} (use --truth nonlinear)")
        return lg.load_model(path), dict(FULL_CHANNELS)
    model = lg.load_model(HERE / "dmu_trailer_nonlinear.py")
    names = {str(getattr(q, "func", q)): q for q in model.q}
    zc, thc, zb1, zb2 = (names[n] for n in ("z_c", "theta_c", "z_b1", "z_b2"))
    t = model.t
    me = model.parameter("me_apu", APU["me"], unit="kg*m")
    f = model.parameter("f_apu", APU["f"], unit="Hz")
    x = model.parameter("x_apu", APU["x"], unit="m")
    model.load("apu", along=zc + x * thc, force=me * (2 * sp.pi * f) ** 2 * sp.sin(2 * sp.pi * f * t))
    wanted = {"acc_body_center": zc, "acc_body_b1": zc + LC * thc, "acc_body_b2": zc - LC * thc,
              "acc_bogie1": zb1, "acc_bogie2": zb2}
    for name, expr in wanted.items():
        if name not in model.outputs:
            model.output(name, expr.diff(t, 2))
    return model, {c: c for c in CHANNELS}


def truth_inputs(kind: str, w: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The truth's inputs from the wheelset elevations ``w1..w4``: the spatial model gets the same
    elevation under both rails of a wheelset and no alignment (a purely vertical track)."""
    if kind != "full":
        return dict(w)
    out = {}
    for j in range(1, 5):
        for s in "lr":
            out[f"eta_z_{j}_{s}"] = w[f"w{j}"]
            out[f"eta_y_{j}_{s}"] = np.zeros_like(w[f"w{j}"])
    return out


def track_inputs(t: np.ndarray, speed: float, level: str = "high", seed: int = 1,
                 scale: float = 1.0) -> dict[str, np.ndarray]:
    """Vertical rail-top elevation (m, up positive) under wheelsets 1..4 at ``speed`` (m/s): one
    realisation of the German ``level`` spectrum, times ``scale``, delayed by each wheelset's distance."""
    prof = track.random_profile(track.german_psd(level), (-max(WHEELSETS) - 5.0, speed * t[-1] + 5.0), seed=seed)
    return {f"w{i + 1}": -scale * np.asarray(prof(speed * t - xi)) for i, xi in enumerate(WHEELSETS)}


def make_data(path: Path, kind: str = "nonlinear", seconds: float = 16.0, rate: float = 1000.0,
              speed: float = 44.0, noise: float = 0.02, seed: int = 0, scale: float = 1.0) -> dict:
    """Simulate the truth from its static equilibrium and write the CSV; return run facts."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(seconds * rate))) / rate
    w = track_inputs(t, speed, seed=seed + 1, scale=scale)
    t0 = time.perf_counter()
    model, chan = truth_model(kind)
    system = lg.build(lg.derive(model))
    t_build = time.perf_counter() - t0
    u = truth_inputs(kind, w)
    params = {"V": speed} if kind == "full" else {}
    q0 = static_equilibrium(system, {k: v[0] for k, v in u.items()}, params=params)
    t0 = time.perf_counter()
    tol = (1e-6, 1e-9) if kind == "full" else (1e-8, 1e-10)
    r = lg.simulate(system, t, inputs=u, params=params, y0=np.concatenate([q0, np.zeros_like(q0)]),
                    rtol=tol[0], atol=tol[1])
    t_sim = time.perf_counter() - t0
    cols = {"t": t, **w}
    for c in CHANNELS:
        y = np.asarray(r.outputs[chan[c]])
        cols[c] = y + noise * np.std(y) * rng.standard_normal(t.size)
    np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="",
               fmt="%.12g")
    return {"truth": system.name, "coordinates": len(q0), "build_s": round(t_build, 2), "simulate_s": round(t_sim, 2),
            "track_std_mm": round(1e3 * float(np.std(w["w1"])), 3), **damper_rates(r)}


def damper_rates(r) -> dict:
    """How far the run goes into a secondary Table 3 damper's high-velocity branch (knee 3068.75 N)."""
    forces = getattr(r, "forces", {}) or {}
    if "sd1L" not in forces:
        return {}
    f = np.abs(np.asarray(forces["sd1L"]))
    return {"secondary_damper_force_max_N": round(float(f.max()), 1),
            "secondary_damper_share_beyond_knee": round(float(np.mean(f > 3068.75)), 4)}


def summary(report: dict) -> dict:
    """NRMSE before/after, the effects added, the eight best candidates (from report.json)."""
    return {"nrmse_before": report["before"]["nrmse_total"], "nrmse_after": report["after"]["nrmse_total"],
            "nrmse_before_by_channel": report["before"]["nrmse"], "nrmse_after_by_channel": report["after"]["nrmse"],
            "fitted_before": report["before"]["params"],
            "effects": [{"kind": e["kind"], "site": e["site"], "params": e["params"]} for e in report["effects"]],
            "candidates": report.get("candidates", [])[:8]}


def main(argv: list[str] | None = None) -> int:
    """Make the record, run ``python -m lagrange_gen fit`` on it, print the summary; fit's exit status."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--truth", choices=["nonlinear", "full"], default="nonlinear")
    p.add_argument("--seconds", type=float, default=16.0)
    p.add_argument("--rate", type=float, default=1000.0)
    p.add_argument("--speed", type=float, default=44.0, help="m/s (44 m/s = 160 km/h)")
    p.add_argument("--noise", type=float, default=0.02, help="sensor noise, fraction of each channel's std")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--track-scale", type=float, default=1.0,
                   help="multiply the track irregularity (3 drives the Table 3 dampers past their knees)")
    p.add_argument("--out", default="fit-dmu-loop")
    p.add_argument("--data", default=None, help="CSV path (default: <out>.csv)")
    p.add_argument("--max-effects", type=int, default=3)
    a = p.parse_args(argv)
    data = Path(a.data or f"{a.out}.csv")
    facts = make_data(data, a.truth, a.seconds, a.rate, a.speed, a.noise, a.seed, a.track_scale)
    print("data:", json.dumps(facts))
    cmd = [sys.executable, "-m", "lagrange_gen", "fit", str(HERE / "dmu_trailer_vertical.py"), str(data),
           "--out", a.out, "--force", "--max-effects", str(a.max_effects)]
    print("$", " ".join(cmd), flush=True)
    t0 = time.perf_counter()
    rc = subprocess.call(cmd)
    if rc != 0:
        return rc
    report = json.loads((Path(a.out) / "report.json").read_text())
    s = summary(report)
    s["fit_wall_s"] = round(time.perf_counter() - t0, 1)
    print(f"NRMSE total: before {s['nrmse_before']:.4f} -> after {s['nrmse_after']:.4f}")
    for e in s["effects"]:
        print(f"effect found: {e['kind']} at {e['site']}: {e['params']}")
    if not s["effects"]:
        print("effect found: none")
    print(json.dumps(s, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
