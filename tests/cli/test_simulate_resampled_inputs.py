"""One input resampler: ``simulate --inputs F.csv --dt DT`` reconstructs the inputs on its output
times with :func:`lagrange_gen.definition.inputs.resample`, the function the fit's inputs use
(:mod:`lagrange_gen.identify.sim`), and its results are those of the command's former own
zoh/foh/spline code."""
from __future__ import annotations

import inspect

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

import lagrange_gen as lg
from lagrange_gen.cli import main as cli_main
from lagrange_gen.definition.inputs import resample
from lagrange_gen.identify import sim as identify_sim

from _holds import model_file, system


def _former(tin, y, mode, t):
    """The reconstruction ``simulate`` computed by itself before (for the comparison)."""
    if mode == "zoh":
        return y[np.clip(np.searchsorted(tin, t, side="right") - 1, 0, tin.size - 1)]
    if mode == "foh":
        return np.interp(t, tin, y)
    return CubicSpline(tin, y)(t)


@pytest.fixture(scope="module")
def msd(tmp_path_factory):
    d = tmp_path_factory.mktemp("resample")
    return d, system(d)


def test_there_is_one_resampler():
    assert identify_sim.resample is resample
    src = inspect.getsource(cli_main._cmd_simulate)
    assert "CubicSpline" not in src and "np.interp" not in src and "searchsorted" not in src


@pytest.mark.slow  # builds the mass-spring-damper (cached with tests/runtime/test_intersample_inputs.py)
@pytest.mark.parametrize("mode", ["zoh", "foh", "spline"])
def test_simulate_inputs_on_other_times_equal_the_api_run_on_the_shared_resampler(msd, tmp_path, mode):
    d, sys_ = msd
    tin = np.arange(60) * 0.01
    u = 20.0 * np.sin(2 * np.pi * 3.0 * tin) + 5.0 * np.random.default_rng(3).normal(size=tin.size)
    inp = tmp_path / "in.csv"
    inp.write_text("t,u\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(tin.tolist(), u.tolist())))
    out = tmp_path / "out.csv"
    assert cli_main.main(["simulate", str(model_file(d)), "--inputs", str(inp), "--dt", "0.003",
                          "--intersample", mode, "--out", str(out)]) == 0
    data = np.genfromtxt(out, delimiter=",", names=True)
    t = data["t"]
    assert t.size == 197 and t[-1] == pytest.approx(0.588)
    w = resample(tin, u, mode, t)
    if mode == "spline":  # between the samples the reconstruction is not the samples' straight line
        assert np.max(np.abs(w - np.interp(t, tin, u))) > 0.1
    assert np.allclose(w, _former(tin, u, mode, t), rtol=1e-12, atol=1e-12)
    api = lg.simulate(sys_, t, inputs={"u": w}, intersample=mode, rtol=1e-6, atol=1e-8)
    assert np.array_equal(data["pos"], np.asarray(api.outputs["pos"]))
    former = lg.simulate(sys_, t, inputs={"u": _former(tin, u, mode, t)}, intersample=mode, rtol=1e-6, atol=1e-8)
    scale = np.max(np.abs(former.outputs["pos"]))
    assert scale > 0 and np.max(np.abs(data["pos"] - former.outputs["pos"])) <= 1e-9 * scale
