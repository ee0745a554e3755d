"""File safety, sweeps and command-line options (rows of docs/bad_inputs.md).

Every file the tool writes goes through one guard (lagrange_gen.common.safe_write): no model file, no
module it imports, no input, no symlink to these; the target and the writer checked before the
work; a late failure keeps the table elsewhere and names it; the umask followed.  Clean-up by
marker.  One parser for ranges, counts and units.  Dask faults fail only their own case.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.cli.main import main as cli_main
from lagrange_gen.common.errors import DataError

ROOT = Path(__file__).resolve().parents[2]

QC = '''"""Quarter car (README), importing its sprung mass from a module of its folder."""
from lagrange_gen import Model
import qc_params
model = Model("qc")
t = model.t
ms, mu = model.parameters(ms=qc_params.MS, mu=40.0)
ks = model.parameter("ks", 16.0, unit="kN/m", free=True)
cs = model.parameter("cs", 1.0, unit="kN*s/m", free=True)
kt = model.parameter("kt", 160.0, unit="kN/m")
V = model.parameter("V", 20.0, unit="m/s")
zs, zu = model.coordinates("z_s z_u")
w = model.inputs("w")
model.kinetic_energy = (ms * zs.diff(t)**2 + mu * zu.diff(t)**2) / 2
model.element("susp", deflection=zs - zu, stiffness=ks, damping=cs)
model.element("tyre", deflection=zu - w, stiffness=kt)
model.output("acc_body", zs.diff(t, 2))
'''

# the model of tests/sweeps/test_dask_sweep.py (the same module: one compile for both files)
OSC = '''"""Mass on a spring and damper over a base input (sweep tests)."""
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


@pytest.fixture
def qc(tmp_path, monkeypatch):
    (tmp_path / "qc_params.py").write_text("MS = 250.0\n")
    (tmp_path / "qc.py").write_text(QC)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture(scope="module")
def osc(tmp_path_factory):
    d = tmp_path_factory.mktemp("h23_osc")
    (d / "sweep_helper.py").write_text("MASS = 2.0\n")
    (d / "osc.py").write_text(OSC)
    return d / "osc.py"


def _err(capsys) -> str:
    return capsys.readouterr().err.strip()


def _snapshot(d: Path) -> dict:
    return {p.name: p.read_bytes() for p in d.iterdir() if p.is_file() and not p.is_symlink()}


# ----------------------------------------------------------------------------- one guard for every file written
@pytest.mark.parametrize("cmd", [["modes", "qc.py"], ["critical-speed", "qc.py", "--range", "1,50"],
                                 ["sweep", "qc.py", "--grid", "V=1,2", "--metric", "rms:acc_body", "--serial"]])
def test_a_plot_symlinked_to_the_model_or_its_import_is_refused(qc, capsys, cmd):
    before = _snapshot(qc)
    for target in ("qc.py", "qc_params.py"):
        link = qc / "p.png"
        link.unlink(missing_ok=True)
        link.symlink_to(target)
        assert cli_main([*cmd, "--plot", "p.png"]) == 1
        err = _err(capsys)
        assert err.startswith("error: --plot 'p.png' is the ") and "would destroy it" in err, err
        assert "\n" not in err
    assert _snapshot(qc) == before


def test_simulate_out_is_never_a_module_the_model_imports(qc, capsys):
    before = _snapshot(qc)
    assert cli_main(["simulate", "qc.py", "--t-end", "0.1", "--out", "qc_params.py"]) == 1
    assert "the module 'qc_params.py' that the model file imports" in _err(capsys)
    (qc / "link.csv").symlink_to("qc_params.py")
    assert cli_main(["simulate", "qc.py", "--t-end", "0.1", "--out", "link.csv"]) == 1
    assert "would destroy it" in _err(capsys)
    os.link(qc / "qc_params.py", qc / "hard.csv")     # a hard link is the same file too
    assert cli_main(["simulate", "qc.py", "--t-end", "0.1", "--out", "hard.csv"]) == 1
    assert "would destroy it" in _err(capsys)
    assert _snapshot(qc) == {**before, "hard.csv": before["qc_params.py"]}


@pytest.mark.parametrize("plot, message", [("myfig", "--plot 'myfig': no file extension"),
                                           (".", "--plot '.' is a folder"),
                                           ("fig.docx", "--plot 'fig.docx': unknown extension '.docx'")])
def test_plot_names_are_checked_and_name_plot(qc, capsys, plot, message):
    for cmd in (["modes", "qc.py"], ["sweep", "qc.py", "--grid", "V=1,2", "--metric", "rms:acc_body", "--serial"]):
        assert cli_main([*cmd, "--plot", plot]) == 1
        err = _err(capsys)
        assert message in err and "--out" not in err, err


# ----------------------------------------------------------------------------- the target checked before the work
class Counting:
    """A sweep run that counts its calls in a file (0 calls: refused before the work)."""

    def __init__(self, folder, value=1.0):
        self.folder, self.value = str(folder), value

    def __call__(self, system, params, seed):
        Path(self.folder, f"ran_{params['k']}_{seed}_{time.time_ns()}").touch()
        return {"m": self.value * params["k"]}


def test_sweep_out_is_checked_before_any_case_runs(osc, tmp_path, monkeypatch):
    from lagrange_gen.common import safe_write
    from lagrange_gen.sweeps.sweep import SweepError

    marks = tmp_path / "marks"
    marks.mkdir()
    run = Counting(marks)
    ro = tmp_path / "ro"
    ro.mkdir()
    (tmp_path / "d.parquet").mkdir()
    real_access = os.access
    monkeypatch.setattr(safe_write.os, "access", lambda p, m: False if Path(p) == ro else real_access(p, m))
    for out, message in ((ro / "y.parquet", "is not writable"), (ro / "y.nc", "is not writable"),
                         (tmp_path / "d.parquet", "is a folder"), (osc, "CSV"), (tmp_path / "no" / "y.csv", "does not exist")):
        with pytest.raises(SweepError, match=message):
            lg.sweep(osc, grid={"k": [1.0, 2.0]}, run=run, client="serial", out=out)
    link = tmp_path / "link.csv"
    link.symlink_to(osc)
    with pytest.raises(SweepError, match="is the model file"):
        lg.sweep(osc, grid={"k": [1.0, 2.0]}, run=run, client="serial", out=link)
    with pytest.raises(SweepError, match="mixes value types"):
        lg.sweep(osc, grid={"k": [1.0, "soft"]}, run=run, client="serial", out=tmp_path / "y.parquet")
    # a plain install (no pyarrow): the message names the extra, before the work
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    with pytest.raises(SweepError, match=r"needs the package pyarrow.*pip install 'lagrange_gen\[sweep\]'"):
        lg.sweep(osc, grid={"k": [1.0, 2.0]}, run=run, client="serial", out=tmp_path / "y.parquet")
    assert not list(marks.iterdir())


@pytest.mark.slow
def test_a_late_write_failure_keeps_the_table_and_names_it(osc, tmp_path, monkeypatch):
    import importlib

    sweep_mod = importlib.import_module("lagrange_gen.sweeps.sweep")

    def broken(df, out):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(sweep_mod, "save_table", broken)
    with pytest.raises(sweep_mod.SweepError, match="were saved to") as info:
        lg.sweep(osc, grid={"k": [1.0, 2.0, 3.0]}, run=Counting(tmp_path, 2.0), client="serial",
                 out=tmp_path / "y.csv")
    saved = Path(str(info.value).split("were saved to ")[1].split(" (CSV")[0])
    try:
        back = sweep_mod.load_table(saved)
        assert back["m"].tolist() == [2.0, 4.0, 6.0] and (back["status"] == "ok").all()
    finally:
        saved.unlink()


def test_simulate_out_checked_before_and_rescued_after(qc, capsys, monkeypatch):
    from lagrange_gen.cli import main as cli
    from lagrange_gen.common import safe_write

    ro = qc / "ro"
    ro.mkdir()
    real_access = os.access
    monkeypatch.setattr(safe_write.os, "access", lambda p, m: False if Path(p) == ro else real_access(p, m))
    ran = []
    monkeypatch.setattr(cli, "_sim_times", lambda *a: ran.append(1))
    assert cli_main(["simulate", "qc.py", "--t-end", "0.1", "--out", "ro/y.csv"]) == 1
    assert "is not writable" in _err(capsys) and not ran
    # a late failure: the text is kept in the temporary folder, and the message says where
    monkeypatch.setattr(safe_write, "write_atomic", lambda out, w: (_ for _ in ()).throw(OSError(28, "disk full")))
    with pytest.raises(DataError, match="it was saved to") as info:
        cli._write_result("y.csv", "t,z\n0,1\n")
    saved = Path(str(info.value).split("it was saved to ")[1])
    assert saved.read_text() == "t,z\n0,1\n"
    saved.unlink()


def test_files_follow_the_umask(tmp_path):
    from lagrange_gen.sweeps.sweep import _frame, save_table

    df = _frame([{"case": 0, "k": 1.0, "seed": None, "m": 2.0, "status": "ok", "error": "", "elapsed": 0.1}], ["k"])
    old = os.umask(0o022)
    try:
        for suffix in (".csv", ".parquet"):
            p = save_table(df, tmp_path / f"t{suffix}")
            assert p.stat().st_mode & 0o777 == 0o644, suffix
        os.umask(0o027)
        p = save_table(df, tmp_path / "u.csv")
        assert p.stat().st_mode & 0o777 == 0o640
    finally:
        os.umask(old)


# ----------------------------------------------------------------------------- clean-up by marker
def test_only_what_a_marker_shows_lagrange_gen_wrote_is_deleted(tmp_path):
    from lagrange_gen.builder.build import STALE_SECONDS, reap_stale
    from lagrange_gen.builder.toolchain import TMP_DIR, mark_dir, prune_cache, _store_file

    dead = 2 ** 22 + 12345          # above the default pid_max: no such process
    old = time.time() - STALE_SECONDS - 60
    user = [tmp_path / f".build_mine_{dead}", tmp_path / f".notes.{dead}.tmp"]
    user[0].mkdir()
    (user[0] / "thesis.tex").write_text("mine")
    user[1].write_text("mine")
    ours = tmp_path / f".build_qc_abc_{dead}"
    ours.mkdir()
    mark_dir(ours, "build of qc")
    tmpdir = tmp_path / TMP_DIR
    tmpdir.mkdir()
    mark_dir(tmpdir, "temporary files")
    (tmpdir / f"qc.json.{dead}.tmp").write_text("{}")
    for p in [*user, ours, tmpdir / f"qc.json.{dead}.tmp"]:
        os.utime(p, (old, old))
    removed = reap_stale(tmp_path)
    assert sorted(p.name for p in removed) == sorted([ours.name, f"qc.json.{dead}.tmp"])
    assert all(p.exists() for p in user) and (user[0] / "thesis.tex").read_text() == "mine"
    # the translation cache's pruning: the user's files in cython/ stay
    cache = tmp_path / "cython"
    cache.mkdir()
    (cache / "notes.json").write_text('{"sha256": "x"}')
    (cache / "notes").write_text("mine")
    (cache / "data.json").write_text('{"a": 1}')
    for i in range(4):
        _store_file(cache, f"{i:064x}.c", f"text {i}".encode())
        time.sleep(0.01)
    gone = prune_cache(cache, keep=1)
    assert {p.name for p in gone} == {f"{i:064x}.c{s}" for i in range(3) for s in ("", ".json")}
    assert (cache / "notes").read_text() == "mine" and (cache / "notes.json").exists() and (cache / "data.json").exists()
    assert (cache / f"{3:064x}.c").read_bytes() == b"text 3"


# ----------------------------------------------------------------------------- one parser for ranges, counts and units
@pytest.mark.parametrize("spec, message", [
    ("V=0:1e400:1", "HI '1e400' is not a finite number"),
    ("V=0:1:1e-320", "denormal"),
    ("V=0:1e308:1e-300", "below the resolution of doubles"),
    ("V=1e300:2e300:1", "below the resolution of doubles"),
    ("V=0:1:1e-6", "more than 100000"),
    ("V=60:120:30@kN", "'kN' does not measure the same quantity as the unit of 'V', 'm/s'"),
    ("ks=10:20:10@km/h", "'km/h' does not measure the same quantity as the unit of 'ks', 'kN/m'"),
    ("ks=1e306,2@kN/m", "overflows in SI"),
])
def test_ranges_and_units_are_refused_with_the_option(spec, message):
    from lagrange_gen.cli.ranges import parse_axis

    with pytest.raises(DataError, match="^--grid '.*'") as info:
        parse_axis(spec, "--grid", {"V": "m/s", "ks": "kN/m"})
    assert message in str(info.value)


def test_counts_and_caps_are_the_same_everywhere(qc, capsys):
    from lagrange_gen.sweeps.sweep import SweepError, make_cases

    assert cli_main(["sweep", "qc.py", "--grid", "V=1,2", "--metric", "rms:acc_body", "--seeds",
                     "99999999999999999999999"]) == 1
    assert _err(capsys) == "error: --seeds: 99999999999999999999999 is more than 100000"
    assert cli_main(["critical-speed", "qc.py", "--range", "1,50", "--grid", "100000000"]) == 1
    assert _err(capsys) == "error: --grid: 100000000 is more than 100000"
    assert cli_main(["modes", "qc.py", "--sweep", "ks=0:1e308:1e-308"]) == 1
    assert _err(capsys).startswith("error: --sweep 'ks=0:1e308:1e-308': STEP")
    with pytest.raises(SweepError, match=r"1000 \(a\) x 1000 \(b\) x 1 \(seeds\) = 1000000 cases, more than 100000"):
        make_cases({"a": range(1000), "b": range(1000)})
    with pytest.raises(SweepError, match="more than 100000"):
        make_cases({"a": [1.0]}, seeds=10 ** 30)


def test_sweep_params_and_speed_param_are_checked_against_the_model(qc, capsys):
    base = ["sweep", "qc.py", "--grid", "V=1,2", "--metric", "rms:acc_body", "--serial"]
    assert cli_main([*base, "--params", "Ks=4"]) == 1
    assert "'Ks' (did you mean 'ks'?) is not a parameter of qc.py" in _err(capsys)
    assert cli_main([*base, "--params", "V=4"]) == 1
    assert "also a --grid axis" in _err(capsys)
    assert cli_main([*base, "--speed-param", "ks"]) == 1
    assert _err(capsys).startswith("error: --speed-param ks: 'ks' is in 'kN/m', not a speed")
    assert cli_main(["sweep", "qc.py", "--grid", "U=1,2@kN", "--speed-param", "U", "--metric", "rms:acc_body"]) == 1
    assert "does not measure the same quantity as a 'm/s'" in _err(capsys)


@pytest.mark.slow
def test_sweep_params_reach_the_run(osc, capsys, tmp_path):
    from lagrange_gen.sweeps.sweep import load_table

    common = ["sweep", str(osc), "--grid", "c=1,4", "--metric", "rms:acc", "--t-end", "0.3", "--method", "rk4",
              "--track", "paper", "--sigma", "1e-3", "--speed", "20", "--serial"]
    assert cli_main([*common, "--out", str(tmp_path / "a.csv")]) == 0
    assert cli_main([*common, "--params", "k=4000", "--out", str(tmp_path / "b.csv")]) == 0
    a, b = load_table(tmp_path / "a.csv"), load_table(tmp_path / "b.csv")
    assert (a["status"] == "ok").all() and (b["status"] == "ok").all()
    assert np.all(np.abs(b["rms:acc"].to_numpy() / a["rms:acc"].to_numpy() - 1) > 0.05)


# ----------------------------------------------------------------------------- failing cases of a serial sweep
class NanAt:
    def __init__(self, k_bad):
        self.k_bad = k_bad

    def __call__(self, system, params, seed):
        return {"m": float("nan") if params["k"] == self.k_bad else params["k"], "n": 1.0}


@pytest.mark.slow
def test_a_non_finite_metric_is_a_failure_rerun_by_resume(osc, tmp_path):
    out = tmp_path / "t.csv"
    df = lg.sweep(osc, grid={"k": [1.0, 2.0, 3.0]}, run=NanAt(2.0), client="serial", out=out)
    assert df["status"].tolist() == ["ok", "error", "ok"]
    assert df["error"].iloc[1] == "run returned a non-finite metric: m = nan"
    df2 = lg.sweep(osc, grid={"k": [1.0, 2.0, 3.0]}, run=NanAt(None), client="serial", out=out, resume=True)
    assert df2["status"].tolist() == ["ok"] * 3 and df2["m"].tolist() == [1.0, 2.0, 3.0]
    from lagrange_gen.cli.sweep import summary

    rows = summary(df, ["k"], ["m"]).splitlines()[1:]
    assert [r.split()[0] for r in rows] == ["1", "3"]       # the NaN case is not in the means


def test_bad_workers_client_and_run_are_refused_at_once(osc):
    import threading

    from lagrange_gen.sweeps.sweep import SweepError

    class Unpicklable:
        def __init__(self):
            self.lock = threading.Lock()

        def __call__(self, system, params, seed):
            return {}

    t0 = time.perf_counter()
    with pytest.raises(SweepError, match="workers=-1: give a positive number"):
        lg.sweep(osc, grid={"k": [1.0]}, run=Counting("."), workers=-1)
    with pytest.raises(SweepError, match="client=42: give a distributed.Client"):
        lg.sweep(osc, grid={"k": [1.0]}, run=Counting("."), client=42)
    with pytest.raises(SweepError, match=r"^run=.*Unpicklable.* cannot be sent to the Dask workers"):
        lg.sweep(osc, grid={"k": [1.0]}, run=Unpicklable(), workers=1)
    assert time.perf_counter() - t0 < 5        # no cluster was started


@pytest.mark.slow
def test_a_sweep_leaves_no_model_folder_and_warns_of_inputs_it_cannot_vary(osc, capsys, tmp_path):
    import tempfile

    from lagrange_gen.sweeps.sweep import _SYSTEMS, model_payload

    key = model_payload(osc).key
    _SYSTEMS.pop(key, None)
    before = set(Path(tempfile.gettempdir()).glob(f"lg_sweep_{key[:12]}_*"))
    assert cli_main(["sweep", str(osc), "--grid", "k=500,800", "--seeds", "2", "--metric", "rms:acc",
                     "--t-end", "0.05", "--serial", "--out", str(tmp_path / "s.csv")]) == 0
    err = _err(capsys)
    assert "warning: --seeds 2 without random inputs (--track)" in err
    assert "has inputs (w) and --inputs zero holds them at 0" in err
    assert key in _SYSTEMS and set(Path(tempfile.gettempdir()).glob(f"lg_sweep_{key[:12]}_*")) == before


# ----------------------------------------------------------------------------- the __main__ guard
def test_an_unguarded_script_gets_one_line(osc, tmp_path):
    script = tmp_path / "study.py"
    script.write_text(f"import lagrange_gen as lg\n\ndef run(system, params, seed):\n    return {{}}\n\n"
                      f"df = lg.sweep({str(osc)!r}, grid={{'k': [1.0, 2.0]}}, run=run, workers=1)\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 1 and "Nanny" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {script}:6: lg.sweep on a local cluster is called at the "
                                                   f"top level of the script"), r.stderr
    assert 'if __name__ == "__main__":' in lines[0]


# ----------------------------------------------------------------------------- Dask faults fail only their own case
class Faulty:
    """Case k=2 calls sys.exit, k=3 raises KeyboardInterrupt, k=4 calls os._exit (every time), k=5
    SIGKILLs its worker the first time only (a marker file), the others return k."""

    def __init__(self, folder):
        self.folder = str(folder)

    def __call__(self, system, params, seed):
        import signal

        k = params["k"]
        if k == 2:
            sys.exit(3)
        if k == 3:
            raise KeyboardInterrupt
        if k == 4:
            os._exit(7)
        mark = Path(self.folder, "killed_once")
        if k == 5 and not mark.exists():
            mark.touch()
            os.kill(os.getpid(), signal.SIGKILL)
        return {"m": float(k)}


@pytest.mark.slow
def test_dask_faults_fail_only_their_own_case(osc, tmp_path):
    import dask

    # the sweep's own local cluster; one retry of a case whose worker died (the default, 3, costs two
    # more worker starts here)
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        df = lg.sweep(osc, grid={"k": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]}, run=Faulty(tmp_path), workers=2)
    st = dict(zip(df["k"], df["status"]))
    assert st == {1.0: "ok", 2.0: "error", 3.0: "error", 4.0: "error", 5.0: "ok", 6.0: "ok", 7.0: "ok"}, df
    err = dict(zip(df["k"], df["error"]))
    assert err[2.0].startswith("run raised SystemExit(3)") and err[3.0].startswith("run raised KeyboardInterrupt")
    assert "worker process died each time it ran this case" in err[4.0]
    assert df.loc[df["k"] == 5.0, "m"].item() == 5.0 and (tmp_path / "killed_once").exists()


# ----------------------------------------------------------------------------- optional writers, result times, Ctrl-C
def test_freight_studies_write_csv_without_pyarrow(monkeypatch):
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import freight_studies as fs
    finally:
        sys.path.remove(str(ROOT / "examples"))
    assert fs.table_path(Path("o"), "freight_x").suffix == ".parquet"
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    assert fs.table_path(Path("o"), "freight_x") == Path("o/freight_x.csv")


@pytest.mark.slow
def test_simulate_writes_on_the_input_files_own_times(qc, capsys):
    t = [0.0, 0.013, 0.05, 0.0501, 0.1]
    (qc / "in.csv").write_text("t,w\n" + "".join(f"{x!r},{1e-3 * i}\n" for i, x in enumerate(t)))
    assert cli_main(["simulate", "qc.py", "--inputs", "in.csv", "--out", "o.csv"]) == 0
    got = np.loadtxt(qc / "o.csv", delimiter=",", skiprows=1)[:, 0]
    assert got.tolist() == t
    assert cli_main(["simulate", "qc.py", "--inputs", "in.csv", "--out", "o.csv", "--dt", "0.01"]) == 0
    assert np.loadtxt(qc / "o.csv", delimiter=",", skiprows=1).shape[0] == 11


SLOW_STUDY = '''import sys, time
from pathlib import Path
import lagrange_gen as lg

def run(system, params, seed):
    Path(sys.argv[2], f"started_{params['k']}").touch()
    time.sleep(0.5 if params["k"] < 3 else 120)
    return {"m": params["k"]}

if __name__ == "__main__":
    lg.sweep(sys.argv[1], grid={"k": [0.0, 1.0, 2.0, 3.0]}, run=run, workers=2, out=sys.argv[3], checkpoint=1e9)
'''


@pytest.mark.slow
def test_ctrl_c_saves_the_table_without_worker_tracebacks(osc, tmp_path):
    import signal

    from lagrange_gen.sweeps.sweep import load_table

    script, marks, out = tmp_path / "study.py", tmp_path / "marks", tmp_path / "t.csv"
    script.write_text(SLOW_STUDY)
    marks.mkdir()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.Popen([sys.executable, str(script), str(osc), str(marks), str(out)], env=env, text=True,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        t0 = time.monotonic()
        # the quick cases 0, 1, 2 ran and the long one, 3, is running (in whatever order they started)
        while not all((marks / f"started_{k}").exists() for k in ("0.0", "1.0", "2.0", "3.0")):
            assert p.poll() is None and time.monotonic() - t0 < 120, p.communicate()
            time.sleep(0.1)
        time.sleep(4.0)                          # the quick results reach the client (a loaded machine)
        os.killpg(p.pid, signal.SIGINT)          # Ctrl-C reaches the whole process group
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode != 0 and err.count("Traceback") <= 1, err   # the script's own KeyboardInterrupt only
    assert "KeyboardInterrupt" in err and len(err.splitlines()) < 25, err
    # the workers were not interrupted (on the old code their running tasks were cancelled by the
    # signal and the nanny had to kill them: "ended with CancelledError", "still alive after")
    assert "CancelledError" not in err and "still alive" not in err, err
    assert out.exists(), err
    assert load_table(out)["k"].tolist() == [0.0, 1.0, 2.0] and (load_table(out)["status"] == "ok").all()
