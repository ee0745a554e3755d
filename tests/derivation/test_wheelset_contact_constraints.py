"""A wheelset held on its rails by two implicit contact constraints: Q and Y/Q."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import fsolve

import lagrange_gen as lg

from _constrained_models import EXAMPLES

PAR = dict(m=1800.0, I=1000.0, g=9.81, P=80e3, ky=1e6, cy=2e4, b=0.75, r0=0.46, Rw=0.5, Rr=0.3, delta=0.025)


def _geometry(y, z, phi, side):
    """Tread arc centre minus rail head centre, and the tread centre relative to the axle (numpy)."""
    p = PAR
    s, c = np.sin(p["delta"]), np.cos(p["delta"])
    cw = np.array([side * p["b"] + side * p["Rw"] * s, -p["r0"] - p["Rw"] * c])
    cr = np.array([side * p["b"] + side * p["Rr"] * s, -p["r0"] - p["Rr"] * c])
    rot = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    arm = rot @ cw
    return np.array([y, z]) + arm - cr, arm


def _static(w):
    """The wheelset at rest with the bogie displaced by w: two tangency conditions and the balance of
    lateral force, vertical force and roll moment, the contact forces along the common normals."""
    p = PAR

    def eqs(v):
        y, z, phi, fr, fl = v
        out, Fy, Fz, Mx = [], -p["ky"] * (y - w), -p["m"] * p["g"] - p["P"], 0.0
        for side, f in ((1, fr), (-1, fl)):
            d, arm = _geometry(y, z, phi, side)
            out.append(d @ d - (p["Rw"] - p["Rr"]) ** 2)
            F = f * d / np.linalg.norm(d)  # the force of the rail on the wheel, along the normal
            Fy, Fz, Mx = Fy + F[0], Fz + F[1], Mx + arm[0] * F[1] - arm[1] * F[0]
        return out + [Fy, Fz, Mx]

    W = p["m"] * p["g"] + p["P"]
    sol, info, ok, msg = fsolve(eqs, [w, 0.0, 0.0, -W / 2, -W / 2], full_output=True, xtol=1e-14)
    assert ok == 1, msg
    y, z, phi, fr, fl = sol
    out = {}
    for side, f, name in ((1, fr, "right"), (-1, fl, "left")):
        d, _ = _geometry(y, z, phi, side)
        F = f * d / np.linalg.norm(d)
        out[f"Q_{name}"], out[f"Y_{name}"] = F[1], F[0]
    return sol[:3], out


@pytest.mark.slow
def test_wheelset_contact_forces():
    s = lg.build(lg.derive(lg.load_model(EXAMPLES / "wheelset_contact.py")))
    t = np.linspace(0.0, 3.0, 601)
    w = 0.005 * np.clip(t / 0.2, 0.0, 1.0) ** 2 * (3 - 2 * np.clip(t / 0.2, 0.0, 1.0))  # smooth 5 mm step
    r = lg.simulate(s, t, inputs={"w_bogie": w}, y0=[0.0] * 6, rtol=1e-10, atol=1e-12)
    o = r.outputs
    p = PAR
    # the force balance along the run: m y'' = Y_R + Y_L - F_primary, m z'' = Q_R + Q_L - W
    lat = o["Y_right"] + o["Y_left"] - r.forces["primary_lateral"]
    assert np.abs(p["m"] * r.qdd[0] - lat).max() < 1e-6
    vert = o["Q_right"] + o["Q_left"] - p["m"] * p["g"] - p["P"]
    assert np.abs(p["m"] * r.qdd[1] - vert).max() < 1e-6
    assert np.allclose(o["YQ_right"], o["Y_right"] / o["Q_right"], rtol=1e-12)
    # settled: the static solution of the same geometry
    q_static, F = _static(0.005)
    assert np.allclose(r.q[:, -1], q_static, rtol=1e-7, atol=1e-12)
    for k, v in F.items():
        assert o[k][-1] == pytest.approx(v, rel=1e-7, abs=1e-6)
    # the wheel pushed toward its flange carries more load and a larger Y/Q
    assert o["Q_right"][-1] > o["Q_left"][-1] and abs(o["YQ_right"][-1]) > abs(o["YQ_left"][-1])
    assert o["Q_right"][0] == pytest.approx((p["m"] * p["g"] + p["P"]) / 2, rel=1e-2)
