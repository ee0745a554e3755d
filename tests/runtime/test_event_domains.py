"""Located restarts on a Hertz contact never evaluate its power outside its domain (issue 26 defect).

A mass drops onto a one-sided Hertz contact ``C_H max(0, d)^(3/2)`` on a damped 4-mode plate and
bounces, settling through hundreds of ever slower contacts: every close is a located event and
the run restarts with ``|d|`` a few round-offs.  Before ``codegen/domains.py`` the condition
(``0 <= a``) and the power's base (``b = -a``, another sum) were rounded apart there and the
branch took ``pow(-1e-20, 1.5)``: "the rate of 'z' became non-finite" at 0.66 s (dopri5),
"coordinate 'z' became non-finite" at 1.28 s (rk4), a step-size underflow at 1.91 s (rosenbrock).  Checked: the run completes, closes and opens alternate, the
motion equals the run without events while the bounces are distinct, the energy never rises
(the plate's dampers) and equals the free run's over the distinct bounces; and seed 003's coach
at 60 m/s (it stopped at 0.167 s) against its run without events.
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.components import Hertz
from _contact_models import plate_contact_model

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
M, G, CH, MQ, KQ = 10.0, 9.81, 1e9, 5.0, 2e6
NM = 4


@pytest.fixture(scope="module")
def plate():
    return lg.build(lg.derive(plate_contact_model("evd_plate")))


def energy(r) -> np.ndarray:
    """Kinetic + gravity + plate strain + Hertz energy ``2/5 C_H d^(5/2) = 2/5 F^(5/3) / C_H^(2/3)``."""
    n = 1 + NM
    z, qs, zd, qd = r.q[0], r.q[1:n], r.x[n], r.x[n + 1:2 * n]
    e = M * zd ** 2 / 2 + MQ * (qd ** 2).sum(0) / 2 + M * G * z
    e = e + sum((k + 1) ** 4 * KQ * qs[k] ** 2 / 2 for k in range(NM))
    return e + 0.4 * r.forces["contact"] ** (5 / 3) / CH ** (2 / 3)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["dopri5", "rk4", "rosenbrock"])
def test_bouncing_hertz_contact_with_events(plate, method):
    t = np.linspace(0.0, 2.0, 4001)
    kw = {"dt": 1e-5} if method == "rk4" else {"rtol": 1e-8, "atol": 1e-10}
    y0 = [0.02] + [0.0] * NM + [0.0] * (NM + 1)
    a = lg.simulate(plate, t, y0=y0, method=method, **kw)
    b = lg.simulate(plate, t, y0=y0, method=method, events=False, **kw)
    assert np.isfinite(a.x).all()
    kinds = [e.kind for e in a.events]
    assert kinds[0] == "close" and kinds.count("close") >= 80
    assert all(k1 != k2 for k1, k2 in zip(kinds, kinds[1:]))  # no mode flipped twice
    early = t <= 0.25
    np.testing.assert_allclose(a.q[:, early], b.q[:, early], atol=2e-6)
    # the distinct bounces: every located close and open is a contact onset / end of the free run,
    # seen on a 10 us grid (the shortest flight between two contacts here is 0.18 ms)
    tf = np.linspace(0.0, 0.25, 25001)
    on = lg.simulate(plate, tf, y0=y0, method=method, events=False, **kw).forces["contact"] > 0
    free = np.concatenate([tf[1:][on[1:] & ~on[:-1]], tf[1:][~on[1:] & on[:-1]]])
    located = np.array([e.t for e in a.events if e.t <= 0.25])
    assert located.size == free.size >= 10
    np.testing.assert_allclose(np.sort(located), np.sort(free), rtol=0, atol=1e-5)
    ea, eb = energy(a), energy(b)
    e0 = ea[0]
    assert np.diff(ea).max() <= 1e-9 * e0                      # dissipative: never rises
    np.testing.assert_allclose(ea[early], eb[early], rtol=0, atol=1e-5 * e0)
    assert ea[-1] < 0.2 * e0                                     # most of the drop's energy is gone


@pytest.mark.slow
def test_seed003_coach_at_60_m_s_runs_with_events():
    spec = importlib.util.spec_from_file_location("lateral_35dof", EXAMPLES / "lateral_35dof.py")
    coach = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(coach)
    from lagrange_gen.runtime.simulate import static_equilibrium

    system = lg.build(lg.derive(coach.build_model("modal")))
    q0 = np.array([-1e-3 if n.startswith(("z_w", "z_b", "z_c")) else 0.0 for n in system.coordinates])
    qe = static_equilibrium(system, q0=q0)
    y0 = np.concatenate([qe, np.zeros_like(qe)])
    v = 60.0
    t_end = max(0.1 + (coach.axle_offsets()[-1] + 1.0) / v + 0.4, 1.2)
    t = np.linspace(0.0, t_end, int(t_end * 5000) + 1)
    kw = dict(inputs=coach.bump_inputs(t, v, 0.005, 1.0, t_start=0.1, reading="left"), y0=y0, max_step=1e-4)
    a = lg.simulate(system, t, **kw)                 # stopped at 0.167 s: "the rate of 'z_w2' became non-finite"
    b = lg.simulate(system, t, events=False, **kw)
    assert len(a.events) >= 4 and {e.name for e in a.events} <= {f"c{k}{s}" for k in range(1, 5) for s in "LR"}
    np.testing.assert_allclose(a.outputs["rail_defl1"], b.outputs["rail_defl1"], rtol=0, atol=1e-8)  # 1e-5 mm
