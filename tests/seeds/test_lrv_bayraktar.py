"""Seed 004 (examples/lrv_bayraktar.py): the articulated light-rail vehicle in both of the paper's
variants, 16 DOF with a simple air spring and 16 + 3 half DOF with the Nishimura air spring; under
the 0.1 m, 20 m sine at 60 km/h the body moves about 0.05 m while bogies and wheelsets follow the
track, and the Nishimura variant has the higher frequencies.  One compiled module per variant."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import lagrange_gen as lg

FILE = Path(__file__).resolve().parents[2] / "examples" / "lrv_bayraktar.py"


@pytest.fixture(scope="module")
def lrv():
    spec = importlib.util.spec_from_file_location("lrv_bayraktar_example", FILE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def runs(lrv):
    """Both variants: EOM, linearisation and a 12 s run under the paper's sine."""
    out = {}
    t = np.linspace(0.0, 12.0, 2401)
    for key, model in (("simple", lrv.simple_model), ("nishimura", lrv.model)):
        eom = lg.derive(model)
        r = lg.simulate(lg.build(eom), t, inputs=lrv.track_inputs())
        out[key] = (eom, lg.linearize(eom), r)
    return out


def _amplitude(r, name, after=6.0):
    y = r.outputs[name][r.t > after]
    return (y.max() - y.min()) / 2


@pytest.mark.slow
def test_lrv_structure(lrv, runs):
    e_s, e_n = runs["simple"][0], runs["nishimura"][0]
    assert len(e_s.q) == 16 and e_s.half_dof == ()
    assert len(e_n.q) == 19 and [str(q.func) for q in e_n.half_dof] == ["as1_h", "as2_h", "as3_h"]
    x = lrv.wheelset_positions()
    np.testing.assert_allclose(x, [0.0, -1.8, -6.4, -8.2, -12.8, -14.6])
    with pytest.raises(lg.ModelError, match="variant"):
        lrv.build_model("vampire")


@pytest.mark.slow
@pytest.mark.parametrize("variant", ["simple", "nishimura"])
def test_lrv_body_moves_about_5cm(runs, variant):
    """Paper: 'the displacements of car bodies are about 0.05 m for the sinus function input ...
    0.1 m amplitude, but the displacements of the bogies and the wheelsets are the same'.  Here
    the section centre averages its two bogies, 6.4 m apart on a 20 m wave: |cos(pi 6.4/20)| =
    0.54 of 0.1 m."""
    r = runs[variant][2]
    assert 0.04 < _amplitude(r, "disp_g1") < 0.065
    assert 0.04 < _amplitude(r, "disp_g2") < 0.065
    assert _amplitude(r, "disp_t1") == pytest.approx(0.1, rel=1e-3)  # on the stiff Hertz spring
    assert _amplitude(r, "disp_b1") == pytest.approx(0.1 * np.cos(np.pi * 1.8 / 20), rel=0.03)


@pytest.mark.slow
def test_lrv_nishimura_has_the_higher_frequencies(runs):
    """Paper: comparing Figs. 6 and 8 'the frequencies have increased'.  The body modes (damped
    frequencies below 20 Hz) of the Nishimura variant lie above those of the simple one
    (kes = 7244 N/m against kt + ks = 1.668 MN/m static)."""
    def body_modes(lin):
        lam = np.linalg.eigvals(lin.A)
        f = np.sort(lam.imag[lam.imag > 1e-6] / (2 * np.pi))
        return f[f < 20.0]
    fs, fn = body_modes(runs["simple"][1]), body_modes(runs["nishimura"][1])
    assert fn[0] > 2.0 * fs[0]          # 2.72 Hz against 1.03 Hz
    assert len(fn) >= len(fs)
    # the body acceleration carries more high-frequency content
    a_s = runs["simple"][2].outputs["acc_g1"][runs["simple"][2].t > 6.0]
    a_n = runs["nishimura"][2].outputs["acc_g1"][runs["nishimura"][2].t > 6.0]
    assert np.std(a_n) > np.std(a_s)
