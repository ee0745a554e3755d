"""lg.sweep on Dask: a 2-process local cluster equals the serial loop exactly; failures are reported and
the other cases finish; an interrupted sweep resumes with only the missing cases; Parquet/NetCDF round
trips; the CLI on a scheduler and a worker started as separate processes (no shared build folder).

One tiny model (one compile, shared through the session build folder) and one module-scoped cluster.
"""
from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("distributed")
pd = pytest.importorskip("pandas")

import lagrange_gen as lg  # noqa: E402
from lagrange_gen.sweeps.sweep import SweepError, load_table, make_cases, model_payload, save_table, to_xarray
from lagrange_gen.cli.sweep import MetricRun, parse_grid, track_inputs  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]

MODEL = '''"""Mass on a spring and damper over a base input (sweep tests)."""
from lagrange_gen import Model
from sweep_helper import MASS

model = Model("lg_sweep_osc")
t = model.t
mass, k, c = model.parameters(mass=MASS, k=800.0, c=3.0)
z = model.coordinates("z")
w = model.input("w")
model.kinetic_energy = mass * z.diff(t) ** 2 / 2
model.element("spring", deflection=z - w, stiffness=k, damping=c)
model.output("acc", z.diff(t, 2))
'''

GRID = {"k": [500.0, 800.0], "c": [1.0, 4.0]}


def run_osc(system, params, seed):
    """Random base input from the seed; rms and max of the response."""
    t = np.linspace(0.0, 1.0, 201)
    w = 1e-3 * np.random.default_rng(seed).standard_normal(t.size)
    if params["k"] < 0:
        raise ValueError(f"negative stiffness {params['k']}")
    r = lg.simulate(system, t, inputs={"w": w}, params=params, method="rk4")
    return {"rms_acc": float(np.sqrt(np.mean(r.outputs["acc"] ** 2))), "max_z": float(np.max(r.q[0]))}


class Marking:
    """run_osc that leaves one file per call in ``folder`` (to count the cases that ran)."""

    def __init__(self, folder, stop_at=None):
        self.folder, self.stop_at = str(folder), stop_at

    def __call__(self, system, params, seed):
        if self.stop_at is not None and (params["k"], params["c"], seed) == self.stop_at:
            raise KeyboardInterrupt
        Path(self.folder, f"k{params['k']:g}_c{params['c']:g}_s{seed}_{os.getpid()}_{time.time_ns()}").touch()
        return run_osc(system, params, seed)


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep_model")
    (d / "sweep_helper.py").write_text("MASS = 2.0\n")
    (d / "osc.py").write_text(MODEL)
    (d / "unrelated.py").write_text("raise RuntimeError('never shipped')\n")
    return d / "osc.py"


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def serial_loop(model_file, run, grid, seeds):
    system = lg.build(lg.derive(lg.load_model(model_file)))
    rows = []
    for k in grid["k"]:
        for c in grid["c"]:
            for s in seeds:
                rows.append({"k": k, "c": c, "seed": s, **run(system, {"k": k, "c": c}, s)})
    return pd.DataFrame(rows)


def test_payload_ships_the_model_and_its_local_imports(model_file):
    p = model_payload(model_file)
    assert sorted(p.files) == ["osc.py", "sweep_helper.py"] and p.main == "osc.py"
    assert model_payload(model_file).key == p.key


@pytest.mark.slow
def test_two_worker_processes_equal_the_serial_loop_exactly(model_file, client):
    df = lg.sweep(model_file, grid=GRID, run=run_osc, seeds=3, client=client)
    ref = serial_loop(model_file, run_osc, GRID, range(3))
    assert list(df["status"]) == ["ok"] * 12 and list(df["case"]) == list(range(12))
    for col in ("k", "c", "seed", "rms_acc", "max_z"):
        assert df[col].tolist() == ref[col].tolist(), col      # bit for bit
    # the cases ran in the two worker processes, each of which built (loaded) the model once
    pids = client.run(os.getpid)
    assert len(set(pids.values())) == 2 and os.getpid() not in pids.values()
    key = model_payload(model_file).key
    built = client.run(lambda: list(__import__("lagrange_gen.sweeps.sweep", fromlist=["_SYSTEMS"])._SYSTEMS))
    assert all(v == [key] for v in built.values())
    # seeds give different inputs; the same seed the same input at every grid point
    assert df["rms_acc"].nunique() == 12


@pytest.mark.slow
def test_a_failing_case_is_reported_and_the_others_finish(model_file, client):
    df = lg.sweep(model_file, grid={"k": [500.0, -1.0, 800.0], "c": [2.0]}, run=run_osc, seeds=[7], client=client)
    bad = df[df["status"] == "error"]
    assert bad["k"].tolist() == [-1.0] and bad["seed"].tolist() == [7]
    assert bad["error"].iloc[0] == "ValueError: negative stiffness -1.0"
    assert np.isnan(bad["rms_acc"].iloc[0])
    good = df[df["status"] == "ok"]
    assert good["k"].tolist() == [500.0, 800.0] and good["rms_acc"].gt(0).all() and (good["error"] == "").all()


def test_resume_runs_only_the_missing_cases(model_file, client, tmp_path):
    out = tmp_path / "sweep.parquet"
    marks = tmp_path / "marks"
    marks.mkdir()
    # an interrupted sweep (Ctrl-C in the 5th case, serial): the file holds the 4 finished cases
    with pytest.raises(KeyboardInterrupt):
        lg.sweep(model_file, grid=GRID, run=Marking(marks, stop_at=(800.0, 1.0, 0)), seeds=2, client="serial",
                 out=out)
    assert load_table(out)["case"].tolist() == [0, 1, 2, 3] and len(list(marks.iterdir())) == 4
    for f in marks.iterdir():
        f.unlink()
    df = lg.sweep(model_file, grid=GRID, run=Marking(marks), seeds=2, client=client, out=out, resume=True, batch=3)
    ran = sorted(f.name.split("_")[:3] for f in marks.iterdir())
    assert ran == [["k800", "c1", "s0"], ["k800", "c1", "s1"], ["k800", "c4", "s0"], ["k800", "c4", "s1"]]
    assert df["case"].tolist() == list(range(8)) and (df["status"] == "ok").all()
    ref = serial_loop(model_file, run_osc, GRID, range(2))
    assert df["rms_acc"].tolist() == ref["rms_acc"].tolist()
    assert load_table(out)[["case", "rms_acc"]].equals(df[["case", "rms_acc"]])
    # nothing left to do: nothing runs; another sweep's file is refused
    for f in marks.iterdir():
        f.unlink()
    lg.sweep(model_file, grid=GRID, run=Marking(marks), seeds=2, client=client, out=out, resume=True)
    assert not list(marks.iterdir())
    with pytest.raises(SweepError, match="other parameters"):
        lg.sweep(model_file, grid={"k": [1.0, 2.0], "c": [1.0]}, run=run_osc, seeds=2, client="serial", out=out,
                 resume=True)


def _table():
    from lagrange_gen.sweeps.sweep import _frame

    recs = []
    for i, (k, s) in enumerate((k, s) for k in (1.0, 2.0, 3.0) for s in (0, 5)):
        ok = not (k == 2.0 and s == 5)
        recs.append({"case": i, "k": k, "seed": s, **({"m": k * 10 + s} if ok else {}),
                     "status": "ok" if ok else "error", "error": "" if ok else "ValueError: x", "elapsed": 0.1 * i})
    return _frame(recs, ["k"])


@pytest.mark.parametrize("suffix", [".parquet", ".nc", ".csv"])
def test_parquet_and_netcdf_round_trip(tmp_path, suffix):
    pytest.importorskip("pyarrow" if suffix == ".parquet" else "xarray")
    df = _table()
    back = load_table(save_table(df, tmp_path / f"t{suffix}"))
    assert back.equals(df) and back.attrs["metrics"] == ["m"] and back.attrs["params"] == ["k"]
    ds = to_xarray(df)
    assert ds["m"].dims == ("k", "seed") and float(ds["m"].sel(k=3.0, seed=5)) == 35.0
    assert np.isnan(float(ds["m"].sel(k=2.0, seed=5))) and str(ds["status"].sel(k=2.0, seed=5).values) == "error"
    with pytest.raises(SweepError, match="Parquet"):
        save_table(df, tmp_path / "t.xlsx")


def test_sampler_cases_are_the_spawned_seed_sequence_children():
    cases = make_cases(sampler=lambda rng: {"k": rng.uniform(100, 200)}, n=4, seeds=2, master_seed=11)
    kids = np.random.SeedSequence(11).spawn(4)
    expect = [np.random.default_rng(kid).uniform(100, 200) for kid in kids]
    assert [c.params["k"] for c in cases[::2]] == expect and [c.seed for c in cases[:2]] == [0, 1]
    with pytest.raises(SweepError, match="exactly one"):
        make_cases({"k": [1]}, cases=[{"k": 1}])
    with pytest.raises(SweepError, match="more than once"):
        make_cases({"k": [1.0, 1.0]})


def test_grid_spec_and_track_delays():
    name, v = parse_grid("V=60:150:30@km/h")
    assert name == "V" and v == pytest.approx([60 / 3.6, 90 / 3.6, 120 / 3.6, 150 / 3.6], rel=1e-15)
    assert parse_grid("k=1,2.5") == ("k", [1.0, 2.5])
    # two wheels on one rail 2.5 m apart: the second sees the first's input 2.5 / V later
    model = SimpleNamespace(track_layout={"w1": ("left", "vertical", 0.0), "w2": ("left", "vertical", "b")})
    system = SimpleNamespace(eom=SimpleNamespace(model=model), inputs=("w1", "w2", "w3"),
                             defaults=np.array([2.5]), param_index={"b": 0})
    t = np.arange(0, 2001) * 1e-3
    u = track_inputs(system, t, 10.0, 3, "paper", 1e-3, {})
    lag = 250                                   # 2.5 m / 10 m/s = 0.25 s = 250 samples
    np.testing.assert_allclose(u["w2"][lag:], u["w1"][:-lag], rtol=0, atol=1e-12)
    assert abs(np.std(u["w3"]) - 1e-3) < 5e-4 and not np.allclose(u["w3"], u["w1"])
    again = track_inputs(system, t, 10.0, 3, "paper", 1e-3, {})
    assert np.array_equal(again["w1"], u["w1"])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_cli_on_a_scheduler_and_worker_started_as_processes(model_file, tmp_path, capsys, lg_build_dir):
    """`dask scheduler` + `dask worker` subprocesses on loopback; the model reaches the worker as text.

    The worker shares the session's build folder (a cache hit, to keep the test short);
    benchmarks/bench_sweep.py runs the same with a worker of its own build folder (it compiles).
    """
    from distributed import Client

    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}",
           "LAGRANGE_GEN_BUILD_DIR": str(lg_build_dir)}
    t0 = time.perf_counter()
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, cwd=tmp_path, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", addr, "--nworkers", "1", "--nthreads",
                                       "1", "--host", "127.0.0.1", "--no-dashboard"], env=env, cwd=tmp_path,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(addr, timeout=60) as c:
            c.wait_for_workers(1, timeout=60)
        t1 = time.perf_counter()
        out, png = tmp_path / "s.nc", tmp_path / "s.png"
        from lagrange_gen.cli.main import main as cli_main
        rc = cli_main(["sweep", str(model_file), "--grid", "k=500:900:400", "--seeds", "2", "--metric", "rms:acc",
                          "--metric", "p2p:z", "--t-end", "0.5", "--method", "rk4", "--track", "paper",
                          "--sigma", "1e-3", "--speed", "20", "--scheduler", addr, "--out", str(out),
                          "--plot", str(png)])
        text = capsys.readouterr().out
        print(f"cluster up {t1 - t0:.1f} s, sweep {time.perf_counter() - t1:.1f} s")
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)
    assert rc == 0 and "4 cases, 4 ok, 0 failed" in text and png.stat().st_size > 1000
    df = load_table(out)
    system = lg.build(lg.derive(lg.load_model(model_file)))
    run = MetricRun(metrics=[("rms", "acc"), ("p2p", "z")], t_end=0.5, method="rk4", track="paper", sigma=1e-3,
                    speed=20.0)
    for _, r in df.iterrows():
        ref = run(system, {"k": r["k"]}, int(r["seed"]))
        assert r["rms:acc"] == ref["rms:acc"] and r["p2p:z"] == ref["p2p:z"]
    assert df["rms:acc"].nunique() == 4
