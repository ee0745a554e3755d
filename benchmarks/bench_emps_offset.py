"""EMPS: a constant offset or an asymmetric damping next to the Coulomb friction? (docs/emps.md, issue 22).

Declares the candidate models and fits each directly (output error on ``qm``, ``tau`` as a
zero-order hold, initial state estimated; no search), on the whole training record and on its
first half with the second half as validation::

    M q'' + Fv q' + Fc tanh(q'/v0) + X = tau,   X in {OFF, FA |tanh(q'/v0)|, A |q'|, OFF + A |q'|}

The output-error surface of this record has several minima, so the fits are chained: on the first
half each starts from the values of the one before it (the published IDIM-LS values for the first),
and each whole-record fit from the same model's first-half fit.  Prints one JSON
object (per model and record: parameters, NRMSE, BIC, validation NRMSE).

Usage::

    python benchmarks/bench_emps_offset.py [--mat ../shared/data/emps/nlid_emps_sim_data_training.mat]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
V0 = 1e-4  # the smoothing of the Coulomb friction [m/s]: practically sign(q')

HEAD = '''from lagrange_gen import Model
import sympy as sp
model = Model("emps_{name}")
t = model.t
M = model.parameter("M", {M}, unit="kg", free=True)
Fv = model.parameter("Fv", {Fv}, unit="N*s/m", free=True)
Fc = model.parameter("Fc", {Fc}, unit="N", free=True)
q = model.coordinate("q")
tau = model.input("tau")
model.kinetic_energy = M*q.diff(t)**2/2
model.element("guide", deflection=q, damping=Fv)
model.element("coulomb", deflection=q, force=lambda d, v: Fc*sp.tanh(v/{v0}))
model.load("drive", along=q, force=tau)
model.output("qm", q)
'''
TERMS = {
    "offset": 'OFF = model.parameter("OFF", {OFF}, unit="N", free=True)\nmodel.load("offset", along=q, force=OFF)\n',
    "offset_moving": ('FA = model.parameter("FA", {FA}, unit="N", free=True)\n'
                      'model.element("asymc", deflection=q, force=lambda d, v: FA*sp.Abs(sp.tanh(v/{v0})))\n'),
    "asymmetric_damping": ('A = model.parameter("A", {A}, unit="N*s/m", free=True)\n'
                           'model.element("asym", deflection=q, force=lambda d, v: A*sp.Abs(v))\n'),
}
MODELS = {"offset": ["offset"], "offset_moving": ["offset_moving"], "asymmetric_damping": ["asymmetric_damping"],
          "both": ["offset", "asymmetric_damping"]}


def fit_model(name: str, start: dict, folder: Path, train: Path, val: Path | None) -> dict:
    """Fit model ``name`` from ``start`` on ``train``; NRMSE on ``val`` with the parameters held."""
    from lagrange_gen.definition.loader import load_model
    from lagrange_gen.identify.data import check_against
    from lagrange_gen.identify.fit import Setup, fit
    from lagrange_gen.identify.holdout import _eval

    vals = {"M": 95.11, "Fv": 203.5, "Fc": 20.39, "OFF": 3.165, "FA": -3.165, "A": -38.0, **start}
    src = HEAD.format(name=name, v0=V0, **vals) + "".join(TERMS[t].format(v0=V0, **vals) for t in MODELS[name])
    path = folder / f"emps_{name}.py"
    path.write_text(src)
    m = load_model(path)
    free = [n for n, i in m.parameter_info.items() if i.free]
    setup = Setup.create(m, [check_against(str(train), ["tau"], ["qm"])], free, intersample={"tau": "zoh"})
    r = fit(setup, {n: float(m.parameter_info[n].value) for n in free}, max_nfev=200)
    out = {"params": dict(r.values), "nrmse": r.nrmse_total, "bic": r.bic()}
    if val is not None:
        out["validation_nrmse"] = _eval(setup, r, [check_against(str(val), ["tau"], ["qm"])],
                                        {"tau": "zoh"})["nrmse_total"]
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    mat = HERE.parents[2] / "shared" / "data" / "emps" / "nlid_emps_sim_data_training.mat"
    p.add_argument("--mat", default=str(mat), help="the EMPS training record (.mat)")
    a = p.parse_args()
    res: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        csv = {}
        for half in (None, "first", "second"):
            f = folder / f"emps_{half or 'whole'}.csv"
            cmd = [sys.executable, str(HERE.parent / "examples" / "emps" / "make_csv.py"), a.mat, str(f)]
            subprocess.run(cmd + (["--half", half] if half else []), check=True, capture_output=True)
            csv[half or "whole"] = f
        start: dict = {}
        for name in ("offset", "offset_moving", "both", "asymmetric_damping"):
            r = fit_model(name, start, folder, csv["first"], csv["second"])
            res[f"{name}/first_half"] = r
            start = {k: v for k, v in r["params"].items() if k in ("M", "Fv", "Fc", "A")}
            print(f"{name} on the first half: NRMSE {r['nrmse']:.5f}", file=sys.stderr, flush=True)
        for name in ("offset", "offset_moving", "both", "asymmetric_damping"):
            # each whole-record fit starts from the same model's fit on the first half
            r = fit_model(name, dict(res[f"{name}/first_half"]["params"]), folder, csv["whole"], None)
            res[f"{name}/whole"] = r
            print(f"{name} on the whole record: NRMSE {r['nrmse']:.5f}", file=sys.stderr, flush=True)
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
