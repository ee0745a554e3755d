"""Inputs as applied: zero-order hold, first-order hold and spline inputs.

Closed forms: the exact discretisation of a held input is the textbook c2d (scipy's
``cont2discrete``: ``zoh`` Phi = e^{Ah}, Gamma = int_0^h e^{As} ds B; ``foh`` the triangle hold,
whose state is ``xi = x - Dd u``); the spline one is checked against a fine adaptive run on the
same spline.  The integrators must not step over a zoh jump: they end their steps at the knots.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline
from scipy.signal import cont2discrete

import lagrange_gen as lg
from lagrange_gen.common.errors import DataError, ModelError, SimulationError
from lagrange_gen.identify import identify, write_report
from lagrange_gen.cli import fit as cli
from lagrange_gen.identify.sim import Simulator, TrialInputs

from _holds import TRUE, model_file, record, system

H = 0.01
A = np.array([[0.0, 1.0], [-TRUE["k"] / TRUE["M"], -TRUE["c"] / TRUE["M"]]])
B = np.array([[0.0], [1.0 / TRUE["M"]]])


@pytest.fixture(scope="module")
def msd(tmp_path_factory):
    return system(tmp_path_factory.mktemp("msd"))


def _u(n=200, seed=0):
    return np.arange(n) * H, 10.0 * np.random.default_rng(seed).normal(size=n)


def _c2d(U, mode):
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), H, method=mode)
    X = np.zeros((U.size, 2))
    if mode == "zoh":
        for k in range(U.size - 1):
            X[k + 1] = Ad @ X[k] + Bd[:, 0] * U[k]
        return X
    xi = -Dd[:, 0] * U[0]  # x_0 = 0 = Cd xi_0 + Dd u_0
    for k in range(U.size):
        X[k] = Cd @ xi + Dd[:, 0] * U[k]
        xi = Ad @ xi + Bd[:, 0] * U[k]
    return X


@pytest.mark.parametrize("mode", ["zoh", "foh"])
def test_exact_discretisation_is_the_textbook_hold(msd, mode):
    t, U = _u()
    X = _c2d(U, mode)
    r = lg.simulate(msd, t, {"u": U}, params=TRUE, method="exact", intersample=mode)
    scale = np.max(np.abs(X[:, 0]))
    assert np.max(np.abs(r.outputs["pos"] - X[:, 0])) < 1e-9 * scale
    assert np.max(np.abs(np.asarray(r.qd)[0] - X[:, 1])) < 1e-9 * np.max(np.abs(X[:, 1]))


def test_spline_exact_against_a_fine_reference(msd):
    t, U = _u(100)
    cs = CubicSpline(t, U)
    ref = solve_ivp(lambda s, x: A @ x + B[:, 0] * cs(s), (t[0], t[-1]), [0.0, 0.0], t_eval=t, rtol=1e-11,
                    atol=1e-14, max_step=H / 4, method="DOP853")
    r = lg.simulate(msd, t, {"u": U}, params=TRUE, method="exact", intersample="spline")
    assert np.max(np.abs(r.outputs["pos"] - ref.y[0])) < 1e-7 * np.max(np.abs(ref.y[0]))
    # the three reconstructions differ by far more than that on this input
    z = lg.simulate(msd, t, {"u": U}, params=TRUE, method="exact", intersample="zoh")
    assert np.max(np.abs(z.outputs["pos"] - ref.y[0])) > 0.05 * np.max(np.abs(ref.y[0]))


@pytest.mark.parametrize("method, tol", [("rk4", 2e-4), ("dopri5", 1e-8), ("rosenbrock", 1e-7)])
def test_integrators_with_zoh_equal_c2d(msd, method, tol):
    """Steps end at the knots: a zoh jump is never integrated across (RK4 h*omega = 0.2 here)."""
    t, U = _u()
    X = _c2d(U, "zoh")
    r = lg.simulate(msd, t, {"u": U}, params=TRUE, method=method, intersample="zoh", rtol=1e-10, atol=1e-13)
    assert np.max(np.abs(r.outputs["pos"] - X[:, 0])) < tol * np.max(np.abs(X[:, 0]))
    # output times between the knots: the adaptive steppers still stop at every knot
    if method != "rk4":
        tf = np.linspace(t[0], t[-1], 3 * t.size - 2)
        Uf = np.repeat(U, 3)[:tf.size]  # the same held values, three output times per sample
        rf = lg.simulate(msd, tf, {"u": Uf}, params=TRUE, method=method, intersample="zoh", rtol=1e-10, atol=1e-13)
        assert np.max(np.abs(rf.outputs["pos"][::3] - X[:, 0])) < tol * np.max(np.abs(X[:, 0]))


def test_numpy_fit_path_uses_the_same_hold(msd):
    """The fit's batched numpy RK4 (``TrialInputs``) reconstructs the input as the compiled run does."""
    t, U = _u()
    X = _c2d(U, "zoh")
    sim = Simulator(msd.eom, backend="numpy")
    P = np.array(sim.eom.parameter_vector(TRUE), dtype=float)[:, None]
    out = sim.simulate_batch(TrialInputs(t, {"u": U}, {"u": "zoh"}), P, np.zeros((2, 1)), sub=4)
    assert np.max(np.abs(out["outputs"][0, 0] - X[:, 0])) < 1e-5 * np.max(np.abs(X[:, 0]))
    spl = sim.simulate_batch(TrialInputs(t, {"u": U}), P, np.zeros((2, 1)), sub=4)
    assert np.max(np.abs(spl["outputs"][0, 0] - X[:, 0])) > 0.05 * np.max(np.abs(X[:, 0]))


def test_model_file_keyword_is_the_default_of_a_run(msd, tmp_path):
    from lagrange_gen.definition.loader import load_model

    m = load_model(str(model_file(tmp_path, "zoh")))
    assert m.intersample == {"u": "zoh"}
    s = lg.build(lg.derive(m))
    t, U = _u()
    a = lg.simulate(s, t, {"u": U}, params=TRUE, method="exact")
    b = lg.simulate(msd, t, {"u": U}, params=TRUE, method="exact", intersample={"u": "zoh"})
    assert np.array_equal(a.outputs["pos"], b.outputs["pos"])


def test_bad_intersample_names(msd, tmp_path):
    m = lg.Model("c1_bad")
    with pytest.raises(ModelError, match="unknown inter-sample behaviour.*zoh, foh, spline"):
        m.inputs("u", intersample="square")
    t, U = _u(10)
    with pytest.raises(SimulationError, match="unknown inter-sample behaviour 'cubic'"):
        lg.simulate(msd, t, {"u": U}, intersample="cubic")
    with pytest.raises(SimulationError, match="unknown input"):
        lg.simulate(msd, t, {"u": U}, intersample={"v": "zoh"})
    with pytest.raises(SystemExit):
        cli_parser().parse_args(["fit", "m.py", "d.csv", "--intersample", "square"])


def cli_parser():
    from lagrange_gen.cli.main import make_parser

    return make_parser("fit")


def test_simulate_cli_intersample(msd, tmp_path):
    """``simulate --inputs F.csv --intersample zoh --method exact`` writes the c2d solution."""
    from lagrange_gen.cli.main import main

    t, U = _u(50)
    inp = tmp_path / "in.csv"
    inp.write_text("t,u\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, U)))
    out = tmp_path / "out.csv"
    assert main(["simulate", str(model_file(tmp_path)), "--inputs", str(inp), "--dt", repr(H), "--method", "exact",
                 "--intersample", "zoh", "--params", ",".join(f"{k}={v}" for k, v in TRUE.items()),
                 "--out", str(out)]) == 0
    data = np.genfromtxt(out, delimiter=",", names=True)
    X = _c2d(U, "zoh")
    assert np.max(np.abs(data["pos"] - X[:, 0])) < 1e-6 * np.max(np.abs(X[:, 0]))


def test_empty_input_cell_is_refused(tmp_path):
    """simulate --inputs needs complete inputs; fit reads an empty input cell as multi-rate (no sample
    there) and refuses an input with fewer than 2 samples."""
    mf = model_file(tmp_path)
    p = tmp_path / "gap.csv"
    rows = ["t,u,pos"] + [f"{k * H},{'' if k == 5 else 1.0},{0.001 * k}" for k in range(20)]
    p.write_text("\n".join(rows) + "\n")
    from lagrange_gen.identify.data import check_against

    assert np.isnan(check_against(p, ["u"], ["pos", "vel"]).inputs["u"]).sum() == 1
    one = tmp_path / "one.csv"
    one.write_text("\n".join(["t,u,pos"] + [f"{k * H},{'' if k else 1.0},{0.001 * k}" for k in range(20)]) + "\n")
    with pytest.raises(DataError, match=r"input column\(s\) 'u' \(1\) have fewer than 2 samples"):
        check_against(one, ["u"], ["pos", "vel"])
    from lagrange_gen.common.csvio import read_table

    with pytest.raises(DataError, match="empty cell"):
        read_table(p)
    assert mf.is_file()


@pytest.mark.slow
def test_null_case_zoh_inputs_nothing_added(msd, tmp_path):
    """zoh data, zoh declared, no effect: nothing added, the spline candidate is not taken."""
    rec = record(msd, tmp_path / "a.csv", H, 4.0, 11)
    o = identify(str(model_file(tmp_path, "zoh")), [str(rec)], log=lambda m: None)
    d = json.loads((write_report(o, tmp_path / "out") / "report.json").read_text())
    assert d["intersample"] == {"u": "zoh"}
    assert d["effects"] == []
    assert d["after"] == d["before"]
    iv = [c for c in d["candidates"] if c["kind"] == "intersample"]
    assert sorted((c["site"], c["mode"]) for c in iv) == [("u", "foh"), ("u", "spline")]
    assert o.hold["accepted"] is False and o.hold["bic_change"] > 0
    for n, v in TRUE.items():
        assert d["after"]["params"][n] == pytest.approx(v, rel=0.01)


@pytest.mark.slow
def test_zoh_record_fitted_with_splines_gets_the_intersample_effect(msd, tmp_path):
    rec = record(msd, tmp_path / "a.csv", H, 4.0, 12)
    o = identify(str(model_file(tmp_path)), [str(rec)], log=lambda m: None)
    d = json.loads((write_report(o, tmp_path / "out") / "report.json").read_text())
    assert d["effects"][0]["kind"] == "intersample"
    assert d["effects"][0]["site"] == "u" and d["effects"][0]["params"] == {"mode": "zoh"}
    assert d["intersample"] == {"u": "zoh"}
    assert d["candidates"][0]["kind"] == "intersample"
    assert d["before"]["nrmse_total"] > 5 * d["after"]["nrmse_total"]
    assert d["after"]["nrmse_total"] < 0.015  # the noise floor (1 %)
    for n, v in TRUE.items():
        assert d["after"]["params"][n] == pytest.approx(v, rel=0.01)
