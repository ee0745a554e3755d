"""The command line: build (cache hit on the second run), simulate to CSV, one-line errors."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow  # every test builds and simulates through the command line

ROOT = Path(__file__).resolve().parents[2]

MODEL = '''"""One mass on a spring and damper over a base input."""
from lagrange_gen import Model
model = Model("lg_cli_osc")
t = model.t
m, k, c = model.parameters(m=2.0, k=800.0, c=3.0)
z = model.coordinates("z")
w = model.input("w")
model.kinetic_energy = m * z.diff(t) ** 2 / 2
model.element("spring", deflection=z - w, stiffness=k, damping=c)
model.output("acc", z.diff(t, 2))
'''


def _run(*args, cwd):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "lagrange_gen", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


def test_cli_build_simulate_and_errors(tmp_path, lg_build_dir):
    model = tmp_path / "osc.py"
    model.write_text(MODEL)
    r1 = _run(model, cwd=tmp_path)
    assert r1.returncode == 0, r1.stderr
    assert "1 DOF + 0 half DOF" in r1.stdout and "operations" in r1.stdout and "compiled in" in r1.stdout
    assert str(lg_build_dir) in r1.stdout
    r2 = _run("build", model, cwd=tmp_path)
    assert r2.returncode == 0 and "cache hit" in r2.stdout
    t = np.linspace(0.0, 1.0, 101)
    np.savetxt(tmp_path / "in.csv", np.c_[t, 0.01 * np.sin(5 * t)], delimiter=",", header="t,w", comments="")
    r3 = _run("simulate", model, "--inputs", "in.csv", "--dt", "1e-3", "--params", "k=1000", "--out", "out.csv", cwd=tmp_path)
    assert r3.returncode == 0, r3.stderr
    out = np.genfromtxt(tmp_path / "out.csv", delimiter=",", names=True)
    assert out.dtype.names == ("t", "z", "z_dot", "acc") and out.size == 1001
    assert np.max(np.abs(out["z"])) > 1e-4
    for args, msg in ((("missing.py",), "does not exist"),
                      (("simulate", model, "--inputs", "in.csv", "--params", "kk=1"), "unknown parameter 'kk'"),
                      (("simulate", model, "--t-end", "1"), "give --inputs")):
        r = _run(*args, cwd=tmp_path)
        assert r.returncode != 0 and msg in r.stderr and "Traceback" not in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
    for cmd in ("build", "simulate", "inspect", "fit"):
        h = _run(cmd, "--help", cwd=tmp_path)
        assert h.returncode == 0 and "usage" in h.stdout


def test_cli_simulate_bad_numbers(tmp_path, lg_build_dir):
    model = tmp_path / "osc.py"
    model.write_text(MODEL)
    t = np.linspace(0.0, 1.0, 101)
    w = 0.01 * np.sin(5 * t)
    np.savetxt(tmp_path / "in.csv", np.c_[t, w], delimiter=",", header="t,w", comments="")
    w[7] = np.nan
    np.savetxt(tmp_path / "in_nan.csv", np.c_[t, w], delimiter=",", header="t,w", comments="")
    for args, msg in ((("--inputs", "in_nan.csv"), "line 9, column 'w': NaN"),
                      (("--inputs", "in.csv", "--dt", "-1"), "--dt must be a positive"),
                      (("--inputs", "in.csv", "--dt", "0"), "--dt must be a positive"),
                      (("--inputs", "in.csv", "--t-end", "-2"), "must be after the first input time")):
        r = _run("simulate", model, *args, cwd=tmp_path)
        assert r.returncode != 0 and msg in r.stderr and "Traceback" not in r.stderr, (args, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1
