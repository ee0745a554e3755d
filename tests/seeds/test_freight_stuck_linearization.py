"""The freight car on true dry friction, linearised about the stuck state (issue 26, item 4).

The smoothed law ``F tanh(v / v_f)`` linearises to the viscous slope ``F / v_f``; as ``v_f`` and
``w_f`` go to zero that coupling becomes rigid, so the smoothed car's modes must tend to those of
the true-friction car with its ten contacts held stuck (``lg.modes``' default).  No compiled module.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import lagrange_gen as lg

MODEL = Path(__file__).resolve().parents[2] / "examples" / "freight_18_9996.py"
V100 = 100.0 / 3.6


def _derive(friction: str):
    old = os.environ.get("LAGRANGE_GEN_FREIGHT_FRICTION")
    os.environ["LAGRANGE_GEN_FREIGHT_FRICTION"] = friction
    try:
        return lg.derive(lg.load_model(str(MODEL)))
    finally:
        if old is None:
            os.environ.pop("LAGRANGE_GEN_FREIGHT_FRICTION", None)
        else:
            os.environ["LAGRANGE_GEN_FREIGHT_FRICTION"] = old


@pytest.fixture(scope="module")
def eoms():
    return {"smooth": _derive("smooth"), "true": _derive("true")}


def test_true_friction_is_the_default_and_the_variants_hash_apart(eoms, monkeypatch):
    """Without the variable the file is the true-friction car; the smoothed one (the variable, or
    examples/freight_18_9996_smooth.py) has other equations, so the build cache keeps two modules."""
    from lagrange_gen.codegen.key import content_key

    monkeypatch.delenv("LAGRANGE_GEN_FREIGHT_FRICTION", raising=False)
    default = lg.derive(lg.load_model(str(MODEL)))
    smooth_file = lg.derive(lg.load_model(str(MODEL.with_name("freight_18_9996_smooth.py"))))
    keys = {k: content_key(e) for k, e in (("default", default), ("smooth_file", smooth_file), *eoms.items())}
    assert len(default.contacts) == 10 and not smooth_file.contacts
    assert keys["default"] == keys["true"] and keys["smooth_file"] == keys["smooth"]
    assert keys["true"] != keys["smooth"]
    monkeypatch.setenv("LAGRANGE_GEN_FREIGHT_FRICTION", "tanh")
    with pytest.raises(lg.ModelError, match="must be 'true' or 'smooth', got 'tanh'"):
        lg.load_model(str(MODEL))


def test_all_ten_contacts_are_held_stuck_at_rest(eoms):
    lin = lg.linearize(eoms["true"], {"V": V100})
    assert len(lin.stuck) == 10 and set(lin.stuck) == {c.name for c in eoms["true"].contacts}
    # ten velocity rows, eight independent: a bogie's two lateral wedges (sides 1 and 2) share one
    # relative motion (bolster against the side frames), so the reduced system has eight rate states fewer
    by = {c.name: c.G for c in eoms["true"].contacts}
    assert by["wy_11"] == by["wy_12"] and by["wy_21"] == by["wy_22"] and by["wz_11"] != by["wz_12"]
    assert lin.A_reduced.shape[0] == lin.A.shape[0] - 8
    # F_cpsi = 0 (and no elastic bearers): the centre-plate contacts have zero limits and slide
    assert len(lg.linearize(eoms["true"], {"V": V100, "F_cpsi": 0.0}).stuck) == 8


def test_smoothed_modes_tend_to_the_stuck_ones_as_v_f_goes_to_zero(eoms):
    stuck = [m for m in lg.modes(eoms["true"], {"V": V100}) if m.natural_frequency < 3.0]
    assert len(stuck) == 4
    smooth = [m for m in lg.modes(eoms["smooth"], {"V": V100, "v_f": 1e-6, "w_f": 1e-6})
              if 0.1 < m.natural_frequency < 3.0]
    np.testing.assert_allclose([m.natural_frequency for m in smooth], [m.natural_frequency for m in stuck],
                               rtol=3e-3)
    np.testing.assert_allclose([m.damping_ratio for m in smooth], [m.damping_ratio for m in stuck], atol=2e-3)
    # and the model default v_f = 0.01 m/s is far from stuck (its hunting mode is at 1.17 Hz)
    default = [m.natural_frequency for m in lg.modes(eoms["smooth"], {"V": V100}) if 0.1 < m.natural_frequency < 3.0]
    assert len(default) != len(stuck)


def test_stuck_and_sliding_critical_speeds(eoms):
    stuck = lg.critical_speed(eoms["true"], "V", (20 / 3.6, 250 / 3.6))
    sliding = lg.critical_speed(eoms["true"], "V", (20 / 3.6, 250 / 3.6), friction="sliding")
    smooth_sliding_like = lg.critical_speed(eoms["smooth"], "V", (20 / 3.6, 250 / 3.6), params={"v_f": 1e3, "w_f": 1e3})
    assert stuck.speed * 3.6 == pytest.approx(110.4, abs=0.2)
    assert sliding.speed * 3.6 == pytest.approx(55.9, abs=0.2)
    # sliding: no friction at all, as the smoothed law with a huge smoothing velocity (slope F / v_f ~ 0)
    assert sliding.speed == pytest.approx(smooth_sliding_like.speed, rel=2e-3)
