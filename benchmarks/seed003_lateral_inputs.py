"""Seed 003: which lateral inputs give the paper's initial floor lateral acceleration -0.0036 m/s^2 (issue 28, item 3).

The paper: the floor lateral acceleration is "initially nearly equal to -0.0036 m/s^2, which is
mainly the acceleration due to input lateral forces", then goes to zero.  The forces themselves
are not printed.  Three readings, each run on the modal track (``examples/lateral_35dof.py``,
static start, the 5 mm x 1 m bump on the left rail at 15 m/s, as the default study):

- ``body``: one constant lateral force at the car body's centre of mass from t = 0,
  ``F_c = M_c a0`` (closed form, ``lateral_forces("body")``);
- ``vehicle``: a uniform lateral field ``a0`` on the car body and both bogies
  (``F_c = M_c a0``, ``F_b = M_b a0``; ``lateral_forces("vehicle")``);
- ``wheelsets``: a lateral step ``yt`` of every wheelset (the model's lateral inputs), 1 mm to
  the right: the floor acceleration at t = 0 is 0 (two springs in series, at rest), and its
  first extreme is reported per mm.

Per reading: the floor lateral acceleration at t = 0, its largest magnitude, the largest
magnitude over the last 0.5 s of a 6 s run (does it go to zero?).  Prints JSON; ``--save`` merges
it into ``docs/results/vt_rail_deflection_seed003.json`` under ``lateral_inputs``.  Run::

    nice python benchmarks/seed003_lateral_inputs.py [--save]
"""
from __future__ import annotations

import argparse
import importlib.util
import json
from pathlib import Path

import numpy as np

import lagrange_gen as lg
from lagrange_gen.runtime.simulate import static_equilibrium

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("c", ROOT / "examples" / "lateral_35dof.py")
c = importlib.util.module_from_spec(spec)
spec.loader.exec_module(c)

T_END, V = 6.0, 15.0


def _system(lateral_loads: bool):
    m = c.build_model("modal", lateral_loads=lateral_loads)
    system = lg.build(lg.derive(m))
    q0 = np.array([-1e-3 if n.startswith(("z_w", "z_b", "z_c")) else (1e-3 if n.startswith(("zs_", "zb_")) else 0.0)
                   for n in system.coordinates])
    return system, static_equilibrium(system, q0=q0)


def _summary(t, lat) -> dict:
    i = int(np.argmax(np.abs(lat[t < 1.0])))
    return {"acc_lat_t0": float(lat[0]), "acc_lat_first_extreme": float(lat[i]), "first_extreme_time_s": float(t[i]),
            "acc_lat_max_abs": float(np.abs(lat).max()),
            "acc_lat_last_0.5s_max_abs": float(np.abs(lat[t >= t[-1] - 0.5]).max())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--save", action="store_true", help="merge into docs/results/vt_rail_deflection_seed003.json")
    a = ap.parse_args(argv)
    t = np.linspace(0.0, T_END, int(T_END * 2000) + 1)
    base = c.bump_inputs(t, V, t_start=0.1, reading="left")
    out = {"a0_paper": c.A_LAT_PAPER, "speed": V, "track": "modal", "start": "static", "bump": "left 5 mm x 1 m at 0.1 s",
           "t_end_s": T_END, "readings": {}}
    system, qe = _system(True)
    y0 = np.concatenate([qe, np.zeros_like(qe)])
    for reading in c.LATERAL_READINGS:
        forces = c.lateral_forces(reading)
        inputs = dict(base, **{k: np.full_like(t, f) for k, f in forces.items()})
        res = lg.simulate(system, t, inputs=inputs, y0=y0, max_step=1e-4)
        out["readings"][reading] = dict(forces_N=forces, **_summary(t, res.outputs["acc_body_lat"]))
        no_bump = dict(inputs, **{k: np.zeros_like(t) for k in base if k.startswith("r")})
        res0 = lg.simulate(system, t, inputs=no_bump, y0=y0, max_step=1e-4)
        out["readings"][reading]["without_bump"] = _summary(t, res0.outputs["acc_body_lat"])
    system, qe = _system(False)
    y0 = np.concatenate([qe, np.zeros_like(qe)])
    step = -1e-3
    inputs = dict(base, **{f"yt{k}": np.full_like(t, step) for k in (1, 2, 3, 4)})
    res = lg.simulate(system, t, inputs=inputs, y0=y0, max_step=1e-4)
    row = _summary(t, res.outputs["acc_body_lat"])
    row["yt_step_m"] = step
    row["yt_step_for_paper_first_extreme_m"] = step * c.A_LAT_PAPER / row["acc_lat_first_extreme"]
    out["readings"]["wheelsets"] = row
    print(json.dumps(out, indent=1))
    if a.save:
        p = ROOT / "docs" / "results" / "vt_rail_deflection_seed003.json"
        data = json.loads(p.read_text())
        data["lateral_inputs"] = out
        p.write_text(json.dumps(data, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
