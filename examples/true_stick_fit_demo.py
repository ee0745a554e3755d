"""Closing the loop on records simulated with true stick (issue 26, item 6).

Two records of a friction that really sticks (``components.DryFriction``: the element's rate is
exactly zero while the force needed stays within the static limit; stick/slip located as events):

- ``quarter``: the quarter car of the identify tests (``ks`` 1.6e4 N/m, ``cs`` 1000 N s/m) with a
  friction damper in the suspension, static 255 N, kinetic 250 N (``--static`` changes it); road input low-passed at 3 Hz;
  20 s at 250 Hz, 2 % noise on ``acc_body``, ``acc_wheel``, ``defl``;
- ``dmu``: the DMU vertical trailer car (``dmu_trailer_vertical.py``, the truth's suspension values
  of ``dmu_fit_demo.py``) with a friction in each secondary suspension (static 3000 N, kinetic
  2500 N), track content up to 8 Hz at 20 m/s; 20 s at 200 Hz, 1 % noise on five accelerations.

Each is fitted with its declared model (no friction) by :func:`lagrange_gen.identify.identify`;
the figures printed as JSON: the stuck share of the record, NRMSE before/after against the noise
floor, the friction force found against the kinetic limit, the fitted ``v0``, and whether the
report says a smoothed kind stands in for a sticking one.

Usage: ``python examples/true_stick_fit_demo.py quarter|dmu [--out DIR]``
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
from scipy.interpolate import interp1d
from scipy.signal import butter, lfilter

import lagrange_gen as lg
from lagrange_gen import components

HERE = Path(__file__).resolve().parent

QUARTER_CAR = '''"""Quarter car: body and wheel masses, suspension spring+damper, tyre spring, road input."""
from lagrange_gen import Model
model = Model("quarter_car")
t = model.t
ms, mu = model.parameters(ms=300.0, mu=40.0)
ks = model.parameter("ks", 2.0e4, free=True)
cs = model.parameter("cs", 1500.0, free=True)
kt = model.parameter("kt", 1.8e5)
z_s, z_u = model.coordinates("z_s z_u")
w = model.input("w")
model.kinetic_energy = (ms*z_s.diff(t)**2 + mu*z_u.diff(t)**2)/2
model.element("susp", deflection=z_s - z_u, stiffness=ks, damping=cs)
model.element("tyre", deflection=z_u - w, stiffness=kt)
model.output("acc_body", z_s.diff(t, 2))
model.output("acc_wheel", z_u.diff(t, 2))
model.output("defl", z_s - z_u)
'''
QC = {"true": {"ks": 1.6e4, "cs": 1000.0}, "static": 255.0, "kinetic": 250.0, "noise": 0.02,
      "channels": ["acc_body", "acc_wheel", "defl"], "site": "susp"}
DMU_CHANNELS = ["acc_body_center", "acc_body_b1", "acc_body_b2", "acc_bogie1", "acc_bogie2"]
DMU = {"true": {"ks": 0.9 * 461629.0, "cs": 1.15 * 61375.0, "kp": 1.1 * 1509460.0, "cp": 0.9 * 40800.0},
       "static": 3000.0, "kinetic": 2500.0, "noise": 0.01, "channels": DMU_CHANNELS, "site": ("sec1", "sec2")}


def stuck_share(events: list, name: str, t_end: float, t0: float = 0.0) -> float:
    """Share of ``[t0, t_end]`` the contact ``name`` spends stuck, from its stick/slip events.

    A contact stuck at the start (its first event a ``slip``) counts as stuck from ``t0``.
    """
    own = [e for e in events if e.name == name]
    stuck, since = 0.0, (t0 if own and own[0].kind == "slip" else None)
    for e in own:
        if e.kind == "stick" and since is None:
            since = e.t
        elif e.kind == "slip" and since is not None:
            stuck += e.t - since
            since = None
    if since is not None:
        stuck += t_end - since
    return stuck / (t_end - t0)


def _write(path: Path, t: np.ndarray, inputs: dict, r, channels: list, noise: float, rng) -> None:
    cols = {"t": t, **inputs}
    for c in channels:
        y = r.outputs[c]
        cols[c] = y + noise * np.std(y) * rng.standard_normal(t.size)
    np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="",
               fmt="%.12g")


def quarter_record(folder: Path, seconds: float = 20.0, rate: float = 250.0, seed: int = 2,
                   amp: float = 0.012, static: float | None = None) -> tuple[Path, Path, dict]:
    """The quarter car with a DryFriction in the suspension: (model file, record CSV, record facts).

    The declared model file (no friction) is written to ``folder/quarter_car.py``; the truth adds
    ``DryFriction(static=255, kinetic=250)`` (``static`` overrides the static limit) on the
    suspension's deflection ``z_s - z_u``.
    """
    folder.mkdir(parents=True, exist_ok=True)
    mp = folder / "quarter_car.py"
    mp.write_text(QUARTER_CAR)
    m = lg.load_model(mp)
    m.element("true_fric", deflection=m.elements["susp"].deflection,
              force=components.DryFriction(static=QC["static"] if static is None else static, kinetic=QC["kinetic"]))
    n = int(round(seconds * rate))
    t = np.arange(n) / rate
    rng = np.random.default_rng(seed)
    b, a = butter(2, 2 * 3.0 / rate)                      # road content up to ~3 Hz
    w = lfilter(b, a, rng.standard_normal(n)) * amp
    r = lg.simulate(lg.build(lg.derive(m)), t, inputs={"w": w}, params=QC["true"], rtol=1e-9, atol=1e-12)
    data = folder / "quarter_stick.csv"
    _write(data, t, {"w": w}, r, QC["channels"], QC["noise"], rng)
    facts = {"stuck_share": {"susp": stuck_share(r.events, "true_fric", float(t[-1]), float(t[0]))},
             "events": len(r.events), "kinds": sorted({e.kind for e in r.events})}
    return mp, data, facts


def dmu_record(folder: Path, seconds: float = 20.0, rate: float = 200.0, speed: float = 20.0, seed: int = 0,
               amp: float = 0.004) -> tuple[Path, Path, dict]:
    """The DMU vertical car with a DryFriction in each secondary suspension: (model file, CSV, facts)."""
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    n = int(round(seconds * rate))
    t = np.arange(n) / rate
    lc, lw = 9.5, 1.25
    lag = [0.0, 2 * lw, 2 * lc, 2 * lc + 2 * lw]
    pad = int(np.ceil(max(lag) / speed * rate)) + 10
    b, a = butter(2, 8.0 / (rate / 2))
    z = lfilter(b, a, rng.standard_normal(n + pad)) * amp
    f = interp1d((np.arange(n + pad) - pad) / rate, z)
    w = {f"w{i + 1}": f(t - lag[i] / speed) for i in range(4)}
    mp = HERE / "dmu_trailer_vertical.py"
    m = lg.load_model(mp)
    for s in DMU["site"]:
        m.element(s + "_fric", deflection=m.elements[s].deflection,
                  force=components.DryFriction(static=DMU["static"], kinetic=DMU["kinetic"]))
    r = lg.simulate(lg.build(lg.derive(m)), t, inputs=w, params=DMU["true"], rtol=1e-9, atol=1e-12)
    data = folder / "dmu_stick.csv"
    _write(data, t, w, r, DMU["channels"], DMU["noise"], rng)
    facts = {"stuck_share": {s: stuck_share(r.events, s + "_fric", float(t[-1]), float(t[0])) for s in DMU["site"]},
             "events": len(r.events), "kinds": sorted({e.kind for e in r.events})}
    return mp, data, facts


def run(case: str, out: Path, rate: float | None = None, static: float | None = None,
        max_effects: int | None = None) -> dict:
    """Make the record of ``case``, fit it, write the report to ``out/fit-<case>``; the figures."""
    from lagrange_gen.identify import identify, write_report

    cfg = QC if case == "quarter" else DMU
    t0 = time.time()
    kw = {"rate": rate} if rate else {}
    if case == "quarter" and static:
        kw["static"] = static
    mp, data, facts = (quarter_record if case == "quarter" else dmu_record)(out, **kw)
    t1 = time.time()
    o = identify(str(mp), [str(data)], log=lambda m: print(m, file=sys.stderr, flush=True),
                 max_effects=max_effects or (2 if case == "quarter" else 3))
    rep_dir = write_report(o, out / f"fit-{case}", replace=True)
    rep = json.loads((rep_dir / "report.json").read_text())
    md = (rep_dir / "report.md").read_text()
    fr = [e for e in rep["effects"] if e["kind"] in ("coulomb_friction", "stribeck_friction")]
    return {"case": case, "record": facts, "noise_floor": cfg["noise"],
            "nrmse_before": rep["before"]["nrmse_total"], "nrmse_after": rep["after"]["nrmse_total"],
            "nrmse_after_channels": rep["after"]["nrmse"],
            "effects": [(e["kind"], e["site"]) for e in rep["effects"]],
            "friction": [{"site": e["site"], "force": e["params"].get("force"), "v0": e["params"].get("v0"),
                          "kinetic_true": cfg["kinetic"],
                          "force_error": abs(e["params"].get("force", 0.0)) / cfg["kinetic"] - 1.0} for e in fr],
            "params_after": {k: v for k, v in rep["after"]["params"].items() if k in cfg["true"]},
            "params_true": cfg["true"],
            "stand_ins": [{k: s[k] for k in ("site", "looks_like_stick", "v0_over_rate", "held_share",
                                             "hold_excess")} for s in rep.get("stand_ins", [])],
            "stand_in_sentence_in_report_md": "stands in for a friction that sticks" in md,
            "report": str(rep_dir), "record_s": round(t1 - t0, 1), "fit_s": round(time.time() - t1, 1)}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("case", choices=["quarter", "dmu"])
    p.add_argument("--out", default="true-stick-fit")
    p.add_argument("--rate", type=float, default=None, help="sample rate [Hz] (default 250 quarter, 200 dmu)")
    p.add_argument("--static", type=float, default=None, help="quarter car: the static limit [N] (default 255)")
    p.add_argument("--max-effects", type=int, default=None)
    a = p.parse_args()
    print(json.dumps(run(a.case, Path(a.out), a.rate, a.static, a.max_effects), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
