"""The contract every effect kind of ``lagrange_gen.identify.effects`` keeps.

Parametrised over every registered kind, so a new kind (one module of the package) is checked
without editing this file: the superset with every kind at every site compiles, the kind's
parameter names round-trip (candidate <-> superset <-> report vocabulary), its appended model
source (what ``model_augmented.py`` holds) loads and derives, and ``fit`` recovers it, at its
site, from data simulated with it.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.signal import butter, lfilter

import lagrange_gen as lg
from _records import write_record
from lagrange_gen.identify import identify, write_report
from lagrange_gen.identify.effects import KINDS, PREAMBLE, Candidate, Superset, attach, source_lines
from lagrange_gen.identify.fit import Setup
from lagrange_gen.identify.data import Record

MODEL = '''"""Two masses on a base input (the effect contract's model)."""
from lagrange_gen import Model
model = Model("lg_contract2")
t = model.t
m1, m2 = model.parameters(m1=100.0, m2=20.0)
k1 = model.parameter("k1", 3.5e4, free=True)
c1 = model.parameter("c1", 300.0, free=True)
k2, c2 = model.parameters(k2=2.0e4, c2=100.0)
x1, x2 = model.coordinates("x1 x2")
w = model.input("w")
model.kinetic_energy = (m1*x1.diff(t)**2 + m2*x2.diff(t)**2)/2
model.element("susp", deflection=x1 - x2, stiffness=k1, damping=c1)
model.element("tyre", deflection=x2 - w, stiffness=k2, damping=c2)
model.output("acc1", x1.diff(t, 2))
model.output("defl", x1 - x2)
model.output("defl_tyre", x2 - w)  # without it, a constant load on x1 and an offset of defl look the same
'''
#: the design vocabulary (docs/closing_the_loop.md): every kind reports at least these keys
VOCAB = {"coulomb_friction": {"force"}, "cubic_stiffness": {"k3"}, "quadratic_damping": {"c2"},
         "clearance": {"gap", "stiffness"}, "harmonic_force": {"frequency", "amplitude"},
         "constant_force": {"force"}, "sensor_offset": {"offset"}, "sensor_gain": {"gain"},
         "asymmetric_damping": {"c_compression", "c_rebound"},
         "stribeck_friction": {"force", "static_force", "stribeck_velocity"}, "backlash": {"gap"},
         "flexible_mode": {"mass", "frequency", "damping_ratio"}, "input_delay": {"delay", "samples"},
         "bouc_wen": {"alpha", "beta_gamma", "beta_delta"},
         "jenkins": {"stiffness", "slip_force", "slip_deflection"}}
SITE = {"element": "susp", "coordinate": "x1", "output": "defl", "input": "w"}
N, DT, NOISE = 2500, 0.002, 0.01


def _truth(kind: str, st: dict) -> tuple[dict, dict, float | dict]:
    """(aux, true values by key, relative tolerance (or one per key)) of ``kind``, sized from the base response ``st``."""
    F, d, v = st["F"], st["d"], st["v"]
    return {
        "coulomb_friction": ({"v0": 0.2 * v}, {"force": 0.3 * F, "v0": 0.2 * v}, 0.1),
        "cubic_stiffness": ({}, {"k3": 0.3 * F / d ** 3}, 0.15),
        "quadratic_damping": ({}, {"c2": 0.3 * F / v ** 2}, 0.15),
        "clearance": ({"gap": d}, {"gap": d, "stiffness": 7.0e4}, 0.25),
        "harmonic_force": ({"frequency": 12.5}, {"a": 0.0, "b": 0.3 * F, "frequency": 12.5}, 0.1),
        "constant_force": ({}, {"force": 0.5 * 3.5e4 * d}, 0.1),
        "sensor_offset": ({}, {"offset": 0.5 * d}, 0.1),
        # gain 1.2 on defl: within 2 % (dgain = gain - 1 within ~12 %)
        "sensor_gain": ({}, {"dgain": 0.2}, 0.02),
        # the contract model's c1 = 300 N s/m: 180 in compression, 420 in rebound
        "asymmetric_damping": ({"c_base": 300.0}, {"asym": 120.0}, 0.05),
        "stribeck_friction": ({"v0": 0.05 * v, "stribeck_velocity": 0.3 * v},
                              {"force": 0.2 * F, "dstatic": 0.3 * F, "v0": 0.05 * v, "stribeck_velocity": 0.3 * v},
                              0.15),
        "backlash": ({}, {"gap": 0.5 * d}, 0.05),
        # a 10 kg mode at 10 Hz on x1 (m1 = 100 kg): frequency within 3 %, mass within 20 %
        "flexible_mode": ({"frequency": 10.0, "damping_ratio": 0.03},
                          {"mass": 10.0, "frequency": 10.0, "damping_ratio": 0.03},
                          {"mass": 0.2, "frequency": 0.03, "damping_ratio": 0.5}),
        # 2.5 samples of latency on the (spline) base input: within 5 %
        "input_delay": ({"dt": DT}, {"tau": 2.5 * DT}, 0.05),
        # a softening Bouc-Wen loop (the identifiable combinations alpha, beta*gamma, beta*delta): within 5 %
        "bouc_wen": ({"d_rms": d}, {"alpha": 0.3 * F / d, "beta_gamma": 1.0 / d, "beta_delta": 0.5 / d}, 0.05),
        # a spring of 0.3 F/d that slips at half the RMS deflection: within 5 %
        "jenkins": ({"d_rms": d}, {"stiffness": 0.3 * F / d, "slip_deflection": 0.5 * d}, 0.05),
    }[kind]


@pytest.fixture(scope="module")
def superset(tmp_path_factory):
    """The contract model with every kind at every site, compiled once, and its base response."""
    tmp = tmp_path_factory.mktemp("contract")
    mp = tmp / "contract.py"
    mp.write_text(MODEL)
    model = lg.load_model(mp)
    eom = lg.derive(model)
    sup = Superset({n: e.stiffness is not None for n, e in model.elements.items()},
                   [c.func.__name__ for c in eom.q], set(model._names), outputs=list(model.outputs),
                   inputs=[f.func.__name__ for f in model.u])
    sup.attach(model)  # the effects attach to the Model object, as components do
    t = np.arange(N) * DT
    rng = np.random.default_rng(11)
    b, a = butter(2, 0.04)
    w = lfilter(b, a, rng.standard_normal(N)) * 0.02
    rec = Record("base", t, {"w": w}, {c: np.zeros(N) for c in model.outputs})
    setup = Setup.create(model, [rec], ["k1", "c1"], superset=sup)
    p = setup.vector({})
    o = setup.sim.simulate_batch(setup.trials[0], p[:, None], np.zeros((setup.sim.nx, 1)))
    i = setup.sim.element_names.index("susp")
    st = {"F": float(np.std(o["force"][i, 0])), "d": float(np.sqrt(np.mean(o["d"][i, 0] ** 2))),
          "v": float(np.sqrt(np.mean(o["v"][i, 0] ** 2)))}
    return {"tmp": tmp, "model_path": mp, "setup": setup, "w": w, "t": t, "stats": st}


def test_registry_is_complete_and_consistent():
    assert set(KINDS) >= set(VOCAB)
    assert len({k.short for k in KINDS.values()}) == len(KINDS)
    for k in KINDS.values():
        assert k.acts in SITE and k.params, k.name
        assert set(VOCAB.get(k.name, ())) or k.name in VOCAB, f"add {k.name!r} and its vocabulary to VOCAB"


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(KINDS))
def test_superset_holds_the_kind_at_its_site(superset, kind):
    setup = superset["setup"]
    sup = setup.superset
    site = SITE[KINDS[kind].acts]
    assert site in sup.sites(kind)
    cand = Candidate(kind, (site,), {})
    names = set(setup.sim.param_names)
    assert set(sup.expand(cand, {})) <= names


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(KINDS))
def test_names_round_trip(superset, kind):
    k = KINDS[kind]
    aux, truth, _ = _truth(kind, superset["stats"])
    cand = Candidate(kind, (SITE[k.acts],), dict(aux), label=f"{SITE[k.acts]}_{k.short}")
    names = cand.param_names()
    assert set(names) >= {s.key for s in k.params}
    assert all(n.startswith(cand.label + "_") for n in names.values())
    rep = cand.report_params({key: truth.get(key, 0.0) for key in names})
    assert set(rep) >= VOCAB[kind] and all(isinstance(v, float) for v in rep.values())
    # a candidate switched on in the superset carries exactly its values
    on = superset["setup"].superset.expand(cand, truth)
    for s in k.params:
        if s.key in truth:
            assert truth[s.key] in on.values()


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(KINDS))
def test_appended_source_reloads(superset, kind, tmp_path):
    k = KINDS[kind]
    aux, truth, _ = _truth(kind, superset["stats"])
    cand = Candidate(kind, (SITE[k.acts],), dict(aux), label=f"{SITE[k.acts]}_{k.short}")
    src = MODEL + "\n" + "\n".join(PREAMBLE + source_lines(cand, truth, True)) + "\n"
    path = tmp_path / "model_augmented.py"
    path.write_text(src)
    aug = lg.load_model(path)
    for key, n in cand.param_names().items():
        assert n in aug.parameter_info and aug.parameter_info[n].free
        assert aug.parameter_info[n].value == pytest.approx(truth.get(key, aux.get(key, 0.0)))
    lg.derive(aug)


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(KINDS))
def test_written_source_derives_to_the_attached_objects(superset, kind, tmp_path):
    """The model-file lines of a placed effect (``model_augmented.py``) and the same effect attached
    to a ``Model`` object (what ``fit`` compiles) give the same equations, term for term."""
    k = KINDS[kind]
    aux, truth, _ = _truth(kind, superset["stats"])
    cand = Candidate(kind, (SITE[k.acts],), dict(aux), label=f"{SITE[k.acts]}_{k.short}")
    path = tmp_path / "model_augmented.py"
    path.write_text(MODEL + "\n" + "\n".join(PREAMBLE + source_lines(cand, truth, True)) + "\n")
    written = lg.derive(lg.load_model(path))
    obj = lg.load_model(superset["model_path"])
    attach(obj, cand, truth, free=True)
    attached = lg.derive(obj)
    assert [str(q) for q in written.q] == [str(q) for q in attached.q]
    assert written.mass == attached.mass
    assert list(written.forcing) == list(attached.forcing)
    assert written.outputs == attached.outputs
    assert written.parameter_vector() == pytest.approx(attached.parameter_vector())


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(KINDS))
def test_recovered_from_simulated_data(superset, kind, tmp_path):
    k = KINDS[kind]
    site = SITE[k.acts]
    aux, truth, tol = _truth(kind, superset["stats"])
    setup = superset["setup"]
    cand = Candidate(kind, (site,), dict(aux))
    p = setup.vector({})
    pidx = {n: i for i, n in enumerate(setup.sim.param_names)}
    for n, v in setup.superset.expand(cand, truth).items():
        p[pidx[n]] = v
    o = setup.sim.simulate_batch(setup.trials[0], p[:, None], np.zeros((setup.sim.nx, 1)))
    rng = np.random.default_rng(5)
    cols = {"t": superset["t"], "w": superset["w"]}
    for i, c in enumerate(setup.sim.output_names):
        y = o["outputs"][i, 0]
        cols[c] = y + NOISE * np.std(y) * rng.standard_normal(y.size)
    data = write_record(tmp_path / "d.csv", cols)
    out = identify(str(superset["model_path"]), [str(data)], log=lambda m: None, max_effects=1)
    rep = json.loads((write_report(out, tmp_path / "fit") / "report.json").read_text())
    assert [(e["kind"], e["site"]) for e in rep["effects"]] == [(kind, site)], rep["effects"]
    got = rep["effects"][0]["params"]
    want = cand.report_params(truth)
    for key in VOCAB[kind]:
        rel = tol[key] if isinstance(tol, dict) else tol
        assert got[key] == pytest.approx(want[key], rel=rel, abs=1e-9), (key, got, want)
    assert rep["after"]["nrmse_total"] < 2 * NOISE
