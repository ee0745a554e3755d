"""FMU export: the archive passes FMPy's validation, and FMPy's simulation of it in both
interfaces equals lg.simulate; bad input gets a clear error and no file is overwritten."""
from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.common.errors import ModelError
from lagrange_gen.common.outdir import OutputPathError

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

README_QUARTER_CAR = '''"""Vertical quarter car on a road input."""
from lagrange_gen import Model

model = Model("quarter_car")
t = model.t
ms, mu = model.parameters(ms=250.0, mu=40.0)
ks = model.parameter("ks", 16.0, unit="kN/m", free=True, description="suspension stiffness")
cs = model.parameter("cs", 1.0, unit="kN*s/m", free=True)
kt = model.parameter("kt", 160.0, unit="kN/m")
zs, zu = model.coordinates("z_s z_u")
w = model.inputs("w")
model.kinetic_energy = (ms * zs.diff(t)**2 + mu * zu.diff(t)**2) / 2
model.element("susp", deflection=zs - zu, stiffness=ks, damping=cs)
model.element("tyre", deflection=zu - w, stiffness=kt)
model.output("acc_body", zs.diff(t, 2))
model.output("f_susp", model.force_of("susp"))
'''


def _half_dof_model() -> lg.Model:
    """Mass on a spring, with a spring in series with a nonlinear damper to the base (node z_h: a half DOF);
    the damper's rate reads the input's rate w'."""
    m = lg.Model("fmu_half_dof")
    t = m.t
    mass, k, kr, cr, c0 = m.parameters(mass=5.0, k=2000.0, kr=1500.0, cr=60.0, c0=2.0)
    z, zh = m.coordinates("z z_h")
    w = m.input("w")
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2
    m.element("main", deflection=z - w, stiffness=k, damping=c0)
    m.element("relax", deflection=z - zh, stiffness=kr)
    m.element("orifice", deflection=zh - w, damping=cr, force=lambda d, v: 3.0e4 * d ** 3 + 100.0 * d ** 2 * v)
    m.output("acc", z.diff(t, 2))
    m.output("f_orifice", m.force_of("orifice"))
    return m


@pytest.fixture(scope="module")
def quarter_car(tmp_path_factory):
    d = tmp_path_factory.mktemp("fmu_qc")
    f = d / "quarter_car.py"
    f.write_text(README_QUARTER_CAR)
    eom = lg.derive(lg.load_model(f))
    return f, eom, lg.export_fmu(eom, d / "quarter_car.fmu")


@pytest.fixture(scope="module")
def half_dof(tmp_path_factory):
    eom = lg.derive(_half_dof_model())
    return eom, lg.export_fmu(eom, tmp_path_factory.mktemp("fmu_half") / "half.fmu")


def _signal(t, names, cols):
    sig = np.zeros(len(t), dtype=[("time", float)] + [(n, float) for n in names])
    sig["time"] = t
    for n, c in zip(names, cols):
        sig[n] = c
    return sig


def _cs_with_rates(fmu, t, values, rates, names, params):
    """Co-simulation through FMPy's raw API, the input's rates given by fmi2SetRealInputDerivatives
    (FMPy's simulate_fmu(set_input_derivatives=True) sizes its buffer for nine inputs only)."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="lg")
    slave.instantiate()
    slave.setupExperiment(tolerance=1e-9, startTime=0.0)
    slave.enterInitializationMode()
    for k, v in (params or {}).items():
        slave.setReal([vr[k]], [v])
    out = np.zeros((len(t), len(names)))
    for i, ti in enumerate(t):
        for n, col in values.items():
            slave.setReal([vr[n]], [float(col[i])])
        if i == 0:
            slave.exitInitializationMode()
        out[i] = slave.getReal([vr[n] for n in names])
        if i + 1 < len(t):
            for n, (d1, d2) in rates.items():
                slave.setRealInputDerivatives([vr[n], vr[n]], [1, 2], [float(d1[i]), float(d2[i])])
            slave.doStep(currentCommunicationPoint=ti, communicationStepSize=t[i + 1] - ti)
    slave.terminate()
    slave.freeInstance()
    return {n: out[:, j] for j, n in enumerate(names)}


def _compare(system, fmu, t, inputs, fmu_inputs, names, rates, params=None, tol=5e-3, rate_tol=1e-4):
    """lg.simulate against FMPy's model exchange (CVode), FMPy's co-simulation (the FMU's DOPRI5, inputs held
    over a step) and a co-simulation given the input rates; errors relative to each signal's range."""
    ref = lg.simulate(system, t, inputs=inputs, params=params, rtol=1e-9, atol=1e-11)
    sig = _signal(t, list(fmu_inputs), list(fmu_inputs.values()))
    start = dict(params or {})
    runs = {}
    # FMPy sets the inputs at its output points only (held between them): a finer grid
    for kind in ("ModelExchange", "CoSimulation"):
        res = simulate_fmu(str(fmu), fmi_type=kind, start_time=0.0, stop_time=t[-1], relative_tolerance=1e-9,
                           output_interval=(t[1] - t[0]) / 10, input=sig, output=names, start_values=start)
        runs[kind] = {n: np.interp(t, res["time"], res[n]) for n in names}
    runs["CoSimulation with input derivatives"] = _cs_with_rates(fmu, t, fmu_inputs, rates, names, params)
    for kind, got in runs.items():
        for n in names:
            want = np.asarray(ref[n])
            err = np.max(np.abs(got[n] - want)) / (np.ptp(want) or 1.0)
            assert err < tol, f"{kind} {n}: max error {err:.2e} of its range"
    # with the rates (a second-order Taylor model of the input over each step), co-simulation on the coarse
    # grid is far closer than with held inputs
    got = runs["CoSimulation with input derivatives"]
    assert max(np.max(np.abs(got[n] - np.asarray(ref[n]))) / (np.ptp(ref[n]) or 1.0) for n in names) < rate_tol


def test_quarter_car_archive_validates(quarter_car):
    _, eom, fmu = quarter_car
    assert validate_fmu(str(fmu)) == []
    md = read_model_description(str(fmu), validate=True)
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.coSimulation.canInterpolateInputs
    byname = {v.name: v for v in md.modelVariables}
    assert byname["ks"].causality == "parameter" and byname["ks"].variability == "tunable"
    assert float(byname["ks"].start) == 16000.0 and byname["ks"].unit == "kg.s-2"
    assert byname["ks"].description == "suspension stiffness"
    assert byname["w"].causality == "input" and "w_dot" not in byname  # the tyre has no damper: w' unread
    assert [v.variable.name for v in md.outputs] == ["acc_body", "f_susp"]
    assert [v.variable.name for v in md.derivatives] == ["der(z_s)", "der(z_u)", "der(z_s_dot)", "der(z_u_dot)"]
    names = set(zipfile.ZipFile(fmu).namelist())
    assert {"sources/lg_rhs.c", "sources/fmu_wrapper.c", "sources/lg_integrator_core.h",
            "binaries/linux64/quarter_car.so"} <= names
    assert not any(n.endswith("fmi2Functions.h") for n in names)  # FMPy's headers are not shipped


@pytest.mark.slow
def test_quarter_car_simulates_as_lg(quarter_car):
    _, eom, fmu = quarter_car
    system = lg.build(eom)
    t = np.linspace(0.0, 1.0, 501)
    om = 2 * np.pi * 1.3
    w, wd, wdd = 0.02 * np.sin(om * t), 0.02 * om * np.cos(om * t), -0.02 * om**2 * np.sin(om * t)
    _compare(system, fmu, t, {"w": w}, {"w": w}, ["z_s", "z_u", "acc_body", "f_susp"], {"w": (wd, wdd)})
    # tunable parameters: a stiffer suspension through start values gives lg.simulate's run with that value
    _compare(system, fmu, t, {"w": w}, {"w": w}, ["z_s", "acc_body"], {"w": (wd, wdd)}, params={"ks": 30000.0})


@pytest.mark.slow
def test_half_dof_with_input_rate(half_dof):
    eom, fmu = half_dof
    md = read_model_description(str(fmu), validate=True)
    byname = {v.name: v for v in md.modelVariables}
    assert byname["w_dot"].causality == "input" and "w_ddot" not in byname
    assert "z_h" in byname and "z_h_dot" not in byname  # a half DOF is a first-order state
    system = lg.build(eom)
    t = np.linspace(0.0, 1.0, 501)
    om = 2 * np.pi * 2.0
    w, wd, wdd = 0.01 * np.sin(om * t), 0.01 * om * np.cos(om * t), -0.01 * om**2 * np.sin(om * t)
    _compare(system, fmu, t, {"w": w}, {"w": w, "w_dot": wd}, ["z", "z_h", "acc", "f_orifice"], {"w": (wd, wdd)})


def test_export_is_cached(quarter_car, tmp_path):
    _, eom, fmu = quarter_car
    other = lg.export_fmu(eom, tmp_path / "again.fmu")
    assert other.read_bytes() == Path(fmu).read_bytes()  # the cached archive, not a new build


def test_name_clash_refused(tmp_path):
    m = lg.Model("fmu_clash")
    t = m.t
    z = m.coordinates("z")
    w = m.input("w")
    m.kinetic_energy = z.diff(t) ** 2 / 2
    m.element("e", deflection=z - w, stiffness=10.0, damping=1.0)
    m.output("w_dot", z.diff(t))  # the companion input of w is w_dot: two variables under one name
    with pytest.raises(ModelError, match="two variables named 'w_dot'"):
        lg.export_fmu(lg.derive(m), tmp_path / "c.fmu")
    assert list(tmp_path.iterdir()) == []


def test_bad_out(quarter_car, tmp_path):
    f, eom, _ = quarter_car
    with pytest.raises(OutputPathError, match="is a folder"):
        lg.export_fmu(eom, tmp_path)
    with pytest.raises(OutputPathError, match="extension"):
        lg.export_fmu(eom, tmp_path / "x.zip")
    before = f.read_bytes()
    r = subprocess.run([sys.executable, "-m", "lagrange_gen", "fmu", str(f), "--out", str(f)],  # the model file
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 1 and "is the model file" in r.stderr and "Traceback" not in r.stderr
    assert f.read_bytes() == before
    r = subprocess.run([sys.executable, "-m", "lagrange_gen", "fmu", str(f), "--out", str(tmp_path)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 1 and "is a folder" in r.stderr


def test_cli_writes_fmu(quarter_car, tmp_path):
    f, _, _ = quarter_car
    out = tmp_path / "qc.fmu"
    r = subprocess.run([sys.executable, "-m", "lagrange_gen", "fmu", str(f), "--out", str(out)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert validate_fmu(str(out)) == []


@pytest.mark.slow
def test_switching_relations_export_as_event_indicators(tmp_path):
    """A one-sided bump stop (Max law): exported with its event function as an FMI event indicator, the
    law evaluated as written; both interfaces follow lg.simulate (which locates the switches)."""
    m = lg.Model("fmu_stop")
    t = m.t
    mass, k, c, ks = m.parameters(mass=1.0, k=400.0, c=2.0, ks=4.0e4)
    x = m.coordinates("x")
    w = m.input("w")
    m.kinetic_energy = mass * x.diff(t) ** 2 / 2
    m.element("spring", deflection=x - w, stiffness=k, damping=c)
    m.element("stop", deflection=x - 0.01, force=lambda d, v: ks * sp.Max(0, d))
    m.output("f_stop", m.force_of("stop"))
    eom = lg.derive(m)
    fmu = lg.export_fmu(eom, tmp_path / "stop.fmu")
    md = read_model_description(str(fmu), validate=True)
    assert md.numberOfEventIndicators == 1
    assert not any(v.name.startswith("lg_mode") for v in md.modelVariables)  # the modes stay internal
    assert validate_fmu(str(fmu)) == []
    tt = np.linspace(0.0, 1.0, 501)
    om = 2 * np.pi * 3.0
    wv, wd, wdd = 0.02 * np.sin(om * tt), 0.02 * om * np.cos(om * tt), -0.02 * om**2 * np.sin(om * tt)
    # the stiff stop (4e4 N/m on 1 kg) magnifies the held-input error of FMPy's runs in f_stop: 3 % of its range
    _compare(lg.build(eom), fmu, tt, {"w": wv}, {"w": wv, "w_dot": wd}, ["x", "f_stop"], {"w": (wd, wdd)},
             tol=3e-2, rate_tol=1e-3)  # the DOPRI5 core steps over the kink without locating it


def test_missing_fmpy_names_the_extra(quarter_car, tmp_path, monkeypatch):
    import importlib.util

    from lagrange_gen.common.errors import BuildError

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "fmpy" else real(name, *a))
    _, eom, _ = quarter_car
    with pytest.raises(BuildError, match=r"lagrange_gen\[fmu\]"):
        lg.export_fmu(eom, tmp_path / "q.fmu", force=True)
    assert not (tmp_path / "q.fmu").exists()


@pytest.mark.slow
def test_free_response_from_start_values_and_rebuild_from_sources(quarter_car, tmp_path):
    """States set as start values, FMPy's default steps (CS: many communication steps, the step carried
    over); then the archive rebuilt from its own sources (the docs' command) gives the same run."""
    import os
    import shutil

    _, eom, fmu = quarter_car
    system = lg.build(eom)
    start = {"z_s": 0.01, "z_u_dot": -0.2}
    runs = {k: simulate_fmu(str(fmu), fmi_type=k, stop_time=2.0, start_values=start, output=["z_s", "z_u"],
                            relative_tolerance=1e-8) for k in ("ModelExchange", "CoSimulation")}
    t = runs["CoSimulation"]["time"]
    ref = lg.simulate(system, t, inputs={"w": np.zeros_like(t)}, y0=[0.01, 0.0, 0.0, -0.2], rtol=1e-10, atol=1e-13)
    for k, r in runs.items():
        for n in ("z_s", "z_u"):
            got = np.interp(t, r["time"], r[n])
            assert np.max(np.abs(got - ref[n])) < 1e-5 * np.ptp(ref[n]), (k, n)
    d = tmp_path / "unz"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(d)
    shutil.rmtree(d / "binaries")
    (d / "binaries" / "linux64").mkdir(parents=True)
    src = [str(d / "sources" / f) for f in ("lg_setup.c", "lg_rhs.c", "lg_post.c", "fmu_wrapper.c")]
    cc = os.environ.get("CC", "cc").split()
    subprocess.run(cc + ["-O2", "-shared", "-fPIC", f"-I{Path(fmpy.__file__).parent / 'c-code'}", f"-I{d / 'sources'}",
                         *src, "-o", str(d / "binaries" / "linux64" / "quarter_car.so"), "-lm"], check=True)
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for f in d.rglob("*"):
            if f.is_file():
                z.write(f, f.relative_to(d).as_posix())
    r = simulate_fmu(str(rebuilt), fmi_type="CoSimulation", stop_time=2.0, start_values=start, output=["z_s"],
                     relative_tolerance=1e-8)
    assert np.max(np.abs(r["z_s"] - runs["CoSimulation"]["z_s"])) < 1e-12


def test_binary_exports_only_the_fmi_functions(quarter_car, half_dof, tmp_path):
    """The expression bodies (lg_rhs, lg_setup, ...) are hidden in the binary, the fmi2* functions exported:
    two FMUs loaded with RTLD_GLOBAL in one process keep their own right-hand sides (no interposition)."""
    import ctypes

    libs = []
    for fmu in (quarter_car[2], half_dof[1]):
        d = tmp_path / Path(fmu).stem
        with zipfile.ZipFile(fmu) as z:
            z.extractall(d)
        so = next((d / "binaries").rglob("*.so"))
        libs.append(ctypes.CDLL(str(so), mode=ctypes.RTLD_GLOBAL))
    for lib in libs:
        assert hasattr(lib, "fmi2GetDerivatives") and hasattr(lib, "fmi2DoStep")
        for hidden in ("lg_rhs", "lg_setup", "lg_rhs_post", "lg_dopri5"):
            assert not hasattr(lib, hidden), hidden


def test_input_derivatives_to_third_order(quarter_car):
    """fmi2SetRealInputDerivatives takes orders 1 to 3: over the step u(t) = u + u1 s + u2 s^2/2 + u3 s^3/6, so a
    cubic input (the piece of a cubic spline) is followed exactly: one 50 ms co-simulation step under
    w = c t^3 (given as its third derivative 6c at t = 0) ends where lg.simulate ends with w = c t^3."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    _, eom, fmu = quarter_car
    c, h = 2.0, 0.05
    t = np.linspace(0.0, h, 51)
    ref = lg.simulate(lg.build(eom), t, inputs={"w": c * t**3}, rtol=1e-11, atol=1e-13)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    end = {}
    for order in (2, 3):
        slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(fmu)), modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName="lg")
        slave.instantiate()
        slave.setupExperiment(tolerance=1e-11, startTime=0.0)
        slave.enterInitializationMode()
        slave.setReal([vr["w"]], [0.0])
        slave.exitInitializationMode()
        orders = list(range(1, order + 1))
        slave.setRealInputDerivatives([vr["w"]] * order, orders, [0.0, 0.0, 6.0 * c][:order])
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=h)
        end[order] = slave.getReal([vr["z_u"], vr["z_s"]])
        slave.terminate()
        slave.freeInstance()
    want = [ref["z_u"][-1], ref["z_s"][-1]]
    scale = max(abs(ref["z_u"]).max(), abs(ref["z_s"]).max())
    assert np.max(np.abs(np.subtract(end[3], want))) < 1e-8 * scale, (end[3], want)
    assert np.max(np.abs(np.subtract(end[2], want))) > 1e-2 * scale  # without u3 the input stays at 0
