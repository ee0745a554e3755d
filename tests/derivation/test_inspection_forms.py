"""Inspection output: text, LaTeX and JSON forms of the derived coefficients."""
from __future__ import annotations

import json

import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.derivation.inspection import to_json, to_latex, to_text


def model() -> lg.Model:
    m = lg.Model("inspect_me")
    t = m.t
    mw, ms, k, c, h = m.parameters(mw=1200.0, ms=400.0, k=1.0e6, c=2.0e3, h=0.3)
    z1, z2, zs, th = m.coordinates("z_w1 z_w2 z_s theta")
    m.constrain(zs, (z1 + z2) / 2)
    m.kinetic_energy = (mw * z1.diff(t) ** 2 + mw * z2.diff(t) ** 2 + ms * zs.diff(t) ** 2
                        + ms * (zs.diff(t) + h * th.diff(t)) ** 2) / 2
    m.element("spring", zs, stiffness=k, damping=c)
    m.element("roll", th, stiffness=k)
    return m


def test_text_lists_coordinates_removed_and_coefficients():
    eom = lg.derive(model())
    txt = to_text(eom)
    assert "3 DOF + 0 half DOF" in txt
    assert "z_s = z_w1/2 + z_w2/2" in txt and "[constraint]" in txt
    assert "a_1,1 [z_w1, z_w1] = " in txt
    assert "a_1,3 [z_w1, theta] = h*ms/2" in txt
    assert "k_1,1 [z_w1, z_w1] = k/4" in txt
    assert "c_1,2 [z_w1, z_w2] = c/4" in txt


def test_json_is_machine_readable_and_consistent():
    eom = lg.derive(model())
    doc = json.loads(to_json(eom))
    assert doc["dof"] == 3 and doc["half_dof"] == []
    assert [c["name"] for c in doc["coordinates"]] == ["z_w1", "z_w2", "theta"]
    a = {(e["qi"], e["qj"]): sp.sympify(e["value"]) for e in doc["inertia"]}
    assert sp.simplify(a[("z_w1", "theta")] - eom.inertia(*[q for q in eom.q if q.func.__name__ in ("z_w1", "theta")])) == 0
    assert doc["removed"][0]["name"] == "z_s"


def test_latex_has_one_block_per_matrix():
    tex = to_latex(lg.derive(model()))
    assert tex.count(r"\begin{align*}") == 4
    assert "a_{1,3}" in tex


@pytest.mark.slow
def test_inspect_command_line(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    model_file = root / "examples" / "dmu_trailer_vertical.py"
    out = subprocess.run([sys.executable, "-m", "lagrange_gen", "inspect", str(model_file), "--json"],
                         capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["dof"] == 6 and doc["inertia"]
    bad = subprocess.run([sys.executable, "-m", "lagrange_gen", "inspect", str(tmp_path / "missing.py")],
                         capture_output=True, text=True, cwd=tmp_path)
    assert bad.returncode != 0 and "does not exist" in bad.stderr and "Traceback" not in bad.stderr
