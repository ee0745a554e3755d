"""The build cache under bad conditions: corrupt modules, interrupted builds, a read-only
build folder, no compiler, and the compiled back end of the fit failing (rows of docs/bad_inputs.md)."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import pytest

import lagrange_gen as lg
from lagrange_gen.builder.build import STALE_SECONDS, reap_stale

ROOT = Path(__file__).resolve().parents[2]
TESTS = Path(__file__).resolve().parents[1]
EXT = sysconfig.get_config_var("EXT_SUFFIX")

# derive the oscillator of conftest and build it into argv[1] (or the session build folder);
# prints "<cache_hit> <z'' at z = 0.1>"
_BUILD = r"""
import sys
sys.path.insert(0, {tests!r})
import numpy as np
import conftest as C
import lagrange_gen as lg
m = C.oscillator_model()
if len(sys.argv) > 2:
    m.name = sys.argv[2]
eom = lg.derive(m)
try:
    s = lg.build(eom, out=sys.argv[1] if sys.argv[1] != "-" else None)
except lg.BuildError as exc:
    print("BuildError:", exc)
    sys.exit(3)
print(s.cache_hit, float(s.module.rhs(0.0, np.array([0.1, 0.0]), s.defaults, np.zeros(1), np.zeros(1), np.zeros(1))[1]))
"""


def _script(tmp_path: Path) -> Path:
    p = tmp_path / "build_osc.py"
    p.write_text(_BUILD.format(tests=str(TESTS)))
    return p


def _run(tmp_path: Path, *args: str, env: dict | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    e = dict(os.environ, PYTHONPATH=str(ROOT))
    e.update(env or {})
    return subprocess.run([sys.executable, str(_script(tmp_path)), *args], capture_output=True, text=True,
                          env=e, timeout=timeout)


def _copy_module(system, dest: Path) -> Path:
    """The files of a built module copied to dest (never truncate a library this process has mapped)."""
    dest.mkdir(parents=True, exist_ok=True)
    for p in (system.module_path, system.source_path, system.module_path.with_name(f"{system.module_name}.json")):
        shutil.copy2(p, dest / p.name)
    return dest / system.module_path.name


# a truncated or empty cached module is detected by its recorded size and
# SHA-256 and rebuilt, not imported (a bus error) or reported as a raw ImportError
@pytest.mark.slow
@pytest.mark.parametrize("size", ["half", "zero"])
def test_corrupt_cached_module_is_rebuilt(size, systems, tmp_path):
    s = systems("oscillator")
    so = _copy_module(s, tmp_path / "out")
    with open(so, "r+b") as f:
        f.truncate(0 if size == "zero" else so.stat().st_size // 2)
    r = _run(tmp_path, str(tmp_path / "out"))
    assert r.returncode == 0, (r.returncode, r.stdout, r.stderr)  # main: bus error (-7) or a raw ImportError
    hit, acc = r.stdout.split()
    assert hit == "False" and float(acc) == pytest.approx(-800.0 * 0.1 / 2.0)
    meta = json.loads(so.with_name(f"{s.module_name}.json").read_text())
    assert meta["so_size"] == so.stat().st_size > 0 and len(meta["so_sha256"]) == 64
    # the rebuilt module is a cache hit again
    r2 = _run(tmp_path, str(tmp_path / "out"))
    assert r2.returncode == 0 and r2.stdout.split()[0] == "True", r2.stderr


def _wait_for(pred, timeout: float = 120.0) -> None:
    end = time.time() + timeout
    while time.time() < end:
        if pred():
            return
        time.sleep(0.1)
    raise AssertionError("timed out")


# an interrupted build (Ctrl-C) removes its .build_* folder; a killed one
# (SIGKILL) leaves it, and the next build in the folder reaps it once its process is gone
@pytest.mark.slow
def test_interrupted_builds_leave_no_build_folders(tmp_path):
    marker = tmp_path / "cc_started"
    cc = tmp_path / "slowcc"
    cc.write_text(f'#!/bin/sh\n[ "$1" = --version ] && echo "slowcc 1.0" && exit 0\ntouch {marker}\nsleep 60\nexit 1\n')
    cc.chmod(0o755)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT), CC=str(cc))

    def start() -> subprocess.Popen:
        marker.unlink(missing_ok=True)
        # SIGINT back to its default in the child: a suite started from a background shell job inherits
        # it ignored, and Python then installs no KeyboardInterrupt handler (the Ctrl-C would be lost)
        p = subprocess.Popen([sys.executable, str(_script(tmp_path)), str(out), "lg_interrupted"], env=env,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        _wait_for(lambda: marker.exists() or p.poll() is not None)
        assert p.poll() is None, p.communicate()
        return p

    def leftovers() -> list[Path]:
        return [p for p in out.iterdir() if p.name.startswith(".build_")]

    p = start()
    assert leftovers()
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=60)
    assert p.returncode != 0
    assert leftovers() == []

    p = start()
    p.kill()
    p.communicate(timeout=60)
    left = leftovers()
    assert len(left) == 1 and left[0].name.endswith(f"_{p.pid}")
    # a live process's folder, or a recent one, is left alone
    assert reap_stale(out) == [] and left[0].exists()
    old = time.time() - STALE_SECONDS - 60
    os.utime(left[0], (old, old))
    mine = out / f".build_other_{os.getpid()}"
    mine.mkdir()
    os.utime(mine, (old, old))
    # the next build (here one that fails at once: the folder is reaped before compiling) cleans up
    bad = tmp_path / "badcc"
    bad.write_text("#!/bin/sh\nexit 1\n")
    bad.chmod(0o755)
    r = subprocess.run([sys.executable, str(_script(tmp_path)), str(out), "lg_interrupted"],
                       env=dict(env, CC=str(bad)), capture_output=True, text=True, timeout=300)
    assert r.returncode == 3 and "BuildError" in r.stdout
    assert not left[0].exists() and mine.exists()


def _readonly_folder(tmp_path: Path) -> Path:
    if os.geteuid() != 0:
        d = tmp_path / "ro"
        d.mkdir()
        d.chmod(0o555)
        return d
    # root writes through permission bits; /sys is read-only for root too
    d = Path("/sys/kernel")
    if not d.is_dir():
        pytest.skip("no read-only folder for root")
    return d


# a read-only build folder is a BuildError naming the folder and LAGRANGE_GEN_BUILD_DIR
def test_readonly_build_folder_is_a_build_error(tmp_path, eoms, monkeypatch):
    d = _readonly_folder(tmp_path)
    try:
        monkeypatch.setenv("LAGRANGE_GEN_BUILD_DIR", str(d))
        with pytest.raises(lg.BuildError) as ei:
            lg.build(eoms("oscillator"))
        msg = str(ei.value)
        assert str(d) in msg and "LAGRANGE_GEN_BUILD_DIR" in msg and "writ" in msg
    finally:
        if d.is_relative_to(tmp_path):
            d.chmod(0o755)


# without a C compiler on PATH, a cached module is still a cache hit, and a
# model that is not cached yet says plainly that a C compiler is needed
@pytest.mark.slow
def test_no_compiler_on_path(systems, tmp_path, lg_build_dir):
    systems("oscillator")  # cached in the session build folder
    empty = tmp_path / "empty_path"
    empty.mkdir()
    env = {"PATH": str(empty), "LAGRANGE_GEN_BUILD_DIR": str(lg_build_dir)}
    env_cc = {k: v for k, v in os.environ.items() if k != "CC"}
    r = subprocess.run([sys.executable, str(_script(tmp_path)), "-"], capture_output=True, text=True, timeout=300,
                       env=dict(env_cc, PYTHONPATH=str(ROOT), **env))
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert r.stdout.split()[0] == "True"
    r = subprocess.run([sys.executable, str(_script(tmp_path)), "-", "lg_never_built"], capture_output=True, text=True,
                       timeout=300, env=dict(env_cc, PYTHONPATH=str(ROOT), **env))
    assert r.returncode == 3, (r.stdout, r.stderr)
    assert "needs a C compiler" in r.stdout and "PATH" in r.stdout and "Traceback" not in r.stderr


# backend="auto" says why it falls back to numpy
def test_auto_backend_warns_when_the_build_fails(eoms, monkeypatch):
    from lagrange_gen.identify.sim import Simulator

    def failing_build(eom, **kw):
        raise lg.BuildError("simulated build failure 17")

    monkeypatch.delenv("LAGRANGE_GEN_FIT_BACKEND", raising=False)
    monkeypatch.setattr("lagrange_gen.builder.build.build", failing_build)
    with pytest.warns(RuntimeWarning, match="simulated build failure 17"):
        sim = Simulator(eoms("oscillator"), backend="auto")
    assert sim.backend == "numpy"


# the integrator's docstring names the Rosenbrock method it runs
def test_integrator_docstring_names_rodas4(eoms):
    from lagrange_gen.codegen import generate

    src = generate(eoms("oscillator")).source
    doc = src.split("def integrate(")[1].split('"""')[1]
    assert "RODAS4" in doc and "2(3)" not in src


# Cython that cannot be imported: a clear error naming it and how to install it, not a traceback
def test_missing_cython_is_a_clear_build_error(tmp_path):
    shadow = tmp_path / "shadow" / "Cython"
    shadow.mkdir(parents=True)
    (shadow / "__init__.py").write_text("raise ImportError('No module named Cython (shadowed by the test)')\n")
    model = tmp_path / "nocython.py"
    model.write_text(
        "import lagrange_gen as lg\n"
        "model = m = lg.Model('nocython')\nmass, k = m.parameters(mass=1.0, k=100.0)\nz = m.coordinates('z')\n"
        "m.kinetic_energy = mass * z.diff(m.t) ** 2 / 2\nm.potential_energy = k * z ** 2 / 2\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path / "shadow"), str(ROOT)]),
               LAGRANGE_GEN_BUILD_DIR=str(tmp_path / "build"))
    r = subprocess.run([sys.executable, "-m", "lagrange_gen", str(model)], capture_output=True, text=True,
                       timeout=300, env=env, cwd=tmp_path)
    assert r.returncode == 1, (r.stdout, r.stderr)
    out = r.stdout + r.stderr
    assert "needs Cython" in out and "pip install cython" in out, out
    assert "Traceback" not in out, out
