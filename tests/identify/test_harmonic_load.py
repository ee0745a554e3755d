"""A harmonic load is found at its frequency wherever its line lies, and the
false-alarm control does not raise the bar for one kind when others are added.

* The spectral-line estimator (:func:`~lagrange_gen.identify.trace.strongest_line`) on and off the
  record's frequency grid, from 0.5 Hz to 0.4 x the sampling rate, records of 10-120 s sampled at
  100-2000 Hz, against the true frequency (a closed form: the sinusoid itself).
* The at-bound test of the ``determined`` gate on a narrow interval (a frequency within 2 bins of
  50 Hz): before, 0.1 % of the bound (0.05 Hz) was wider than the interval and every value was at it.
* The coherence level: a 1000-sample record has one 1024-sample Welch segment, where every
  coherence is 1 (before: "explained by the inputs").
* The regression (slow): the vertical half car of ``examples/dmu_trailer_vertical.py`` (6 DOF, four
  track inputs, five accelerometers, 3 % noise) with an undeclared 1200 N unbalance at 50 Hz, 3 m
  behind the body centre, 20 s at 400 Hz.  On the main before this fix ``fit`` refitted it to the
  noise floor and rejected it ("frequency = 50 ended at the upper bound (50.05) of its refit").
* The design property (slow): a kind's p-values do not change when kinds are added to the library;
  and a record without any effect gets nothing.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import interp1d
from scipy.signal import butter, lfilter

import lagrange_gen as lg
from lagrange_gen.identify import identify
from lagrange_gen.identify import effects as effects_pkg
from lagrange_gen.identify.gates import BOUND_TOL, bound_tolerance
from lagrange_gen.identify.noise import NoiseModel, ar_fit
from lagrange_gen.identify.trace import input_coherence, strongest_line

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _tone(fs: float, T: float, f: float, snr_noise: float = 0.3, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(T * fs))) / fs
    x = np.sin(2 * np.pi * f * t + 0.7) + snr_noise * rng.standard_normal(t.size)
    return np.vstack([x, 0.5 * np.sin(2 * np.pi * f * t - 0.2) + snr_noise * rng.standard_normal(t.size)])


@pytest.mark.parametrize("fs,T", [(100.0, 10.0), (400.0, 40.0), (1000.0, 16.0), (2000.0, 120.0), (100.0, 120.0),
                                  (2000.0, 10.0)])
def test_line_frequency_on_and_off_the_grid(fs, T):
    df = 1.0 / T                     # the record's frequency grid
    tol = 0.01 * 40.0 / T            # within 0.01 Hz on a 40 s record, scaling with the resolution
    for f in (0.5, 50.0 if 50.0 < 0.4 * fs else 7.3, 0.4 * fs, 13 * df, 13.5 * df, 13.37 * df, 0.4 * fs - 0.5 * df):
        est, ratio = strongest_line(_tone(fs, T, f), fs)
        assert abs(est - f) < min(tol, 0.1 * df), (fs, T, f, est)
        assert ratio > 100.0


def test_line_frequency_between_bins_is_not_pulled_to_a_bin():
    fs, T = 400.0, 40.0
    for off in np.linspace(0.0, 1.0, 11):       # a line moved across one bin 1/T
        f = 50.0 + off / T
        est, _ = strongest_line(_tone(fs, T, f, snr_noise=0.05), fs)
        assert abs(est - f) < 2e-4, (off, est - f)


def test_bound_tolerance_relative_to_a_narrow_interval():
    lo, hi = 49.95, 50.05               # a frequency within 2 bins of 50 Hz on a 40 s record
    assert bound_tolerance(lo, hi, lo) == pytest.approx(BOUND_TOL * 0.1)
    # before: 0.1 % of the bound (0.05 Hz) covered the whole interval; now 50.0 is not at a bound
    assert abs(50.0 - lo) > bound_tolerance(lo, hi, lo) and abs(hi - 50.0) > bound_tolerance(lo, hi, hi)
    # a wide interval keeps the tolerance relative to the bound (a smoothing 0.001..5 x a scale)
    assert bound_tolerance(1e-3, 5.0, 1e-3) == pytest.approx(BOUND_TOL * 1e-3)
    assert bound_tolerance(0.0, np.inf, 0.0) == pytest.approx(BOUND_TOL * 1e-12)


def test_coherence_level_counts_the_segments():
    fs = 100.0
    rng = np.random.default_rng(3)
    t = np.arange(1000) / fs
    res = [np.sin(2 * np.pi * 20.3 * t) + 0.2 * rng.standard_normal(t.size)]
    u = [rng.standard_normal(t.size)]       # an input unrelated to the residual's line
    coh, level = input_coherence(res, u, fs, 20.3)
    assert coh < level                      # not "explained" by chance
    # a residual that is the input's filtered response is coherent with it
    y = lfilter(*butter(2, 0.3), u[0])
    coh2, level2 = input_coherence([y + 0.05 * rng.standard_normal(t.size)], u, fs, 10.0)
    assert coh2 >= level2


def test_ar_noise_model_whitens_and_leaves_white_noise_alone():
    rng = np.random.default_rng(1)
    w = rng.standard_normal(20000)
    e = lfilter([1.0], [1.0, -1.5, 0.7], w)
    a = ar_fit(e)
    assert a.size == 3 and np.allclose(a, [1.0, -1.5, 0.7], atol=0.02)
    assert ar_fit(w).size == 1                       # white: order 0, the plain F test
    nm = NoiseModel.fit([(2, 20000)], np.concatenate([e, w]))
    assert nm.orders == [2, 0] and nm.n == 39998
    ww = nm.whiten(np.concatenate([e, w]))
    assert abs(np.std(ww[:19998]) - 1.0) < 0.03     # the innovations of the coloured block
    with pytest.raises(ValueError, match="does not match"):
        nm.whiten(np.zeros(10))


# --------------------------------------------------------------------------- the half-car regression
CHANNELS = ["acc_body_center", "acc_body_b1", "acc_body_b2", "acc_bogie1", "acc_bogie2"]
TRUE = {"ks": 0.9 * 461629.0, "cs": 1.15 * 61375.0, "kp": 1.1 * 1509460.0, "cp": 0.9 * 40800.0}


def half_car_record(path: Path, seconds: float, rate: float, amp: float = 1200.0, freq: float = 50.0,
                    noise: float = 0.03, seed: int = 0) -> Path:
    """The DMU half car with the unbalance ``amp`` N at ``freq`` Hz 3 m behind the centre, as a CSV."""
    rng = np.random.default_rng(seed)
    n = int(round(seconds * rate))
    t = np.arange(n) / rate
    lc, lw, speed = 9.5, 1.25, 20.0
    lag = [0.0, 2 * lw, 2 * lc, 2 * lc + 2 * lw]
    pad = int(np.ceil(max(lag) / speed * rate)) + 10
    b, a = butter(2, 8.0 / (rate / 2))
    z = lfilter(b, a, rng.standard_normal(n + pad)) * 0.004
    f = interp1d((np.arange(n + pad) - pad) / rate, z)
    w = {f"w{i + 1}": f(t - lag[i] / speed) for i in range(4)}
    system = lg.build(lg.derive(lg.load_model(EXAMPLES / "dmu_trailer_vertical_apu.py")))
    me = amp / (2 * np.pi * freq) ** 2
    r = lg.simulate(system, t, inputs=w, params={**TRUE, "me_apu": me, "f_apu": freq}, rtol=1e-9, atol=1e-12)
    cols = {"t": t, **w}
    for c in CHANNELS:
        y = r.outputs[c]
        cols[c] = y + noise * np.std(y) * rng.standard_normal(n)
    np.savetxt(path, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="",
               fmt="%.12g")
    return path


@pytest.mark.slow
def test_half_car_unbalance_is_found_at_its_frequency(tmp_path):
    data = half_car_record(tmp_path / "hc.csv", 20.0, 400.0)
    o = identify(str(EXAMPLES / "dmu_trailer_vertical.py"), [str(data)], log=lambda m: None, max_effects=1)
    assert [(s.scored.cand.kind, s.scored.cand.site) for s in o.steps] == [("harmonic_force", "z_c")]
    rep = o.steps[0].scored.cand.spec.report_params(o.steps[0].scored.cand, o.steps[0].values)
    assert abs(rep["frequency"] - 50.0) < 0.01
    assert abs(rep["amplitude"] - 1200.0) < 0.05 * 1200.0
    assert abs(rep["arm_theta_c"] + 3.0) < 0.1
    assert o.after.nrmse_total < 1.1 * 0.03                     # the noise floor


# --------------------------------------------------------------------------- the design property
QC = '''from lagrange_gen import Model
model = Model("qc")
t = model.t
ms, mu = model.parameters(ms=300.0, mu=40.0)
ks = model.parameter("ks", 2.0e4, free=True)
cs = model.parameter("cs", 1500.0, free=True)
kt = model.parameter("kt", 1.8e5)
z_s, z_u = model.coordinates("z_s z_u")
w = model.input("w")
model.kinetic_energy = (ms*z_s.diff(t)**2 + mu*z_u.diff(t)**2)/2
model.element("susp", deflection=z_s - z_u, stiffness=ks, damping=cs)
model.element("tyre", deflection=z_u - w, stiffness=kt)
model.output("acc_body", z_s.diff(t, 2))
model.output("defl", z_s - z_u)
'''


def _qc_record(tmp: Path, friction: float, seed: int = 4, n: int = 3000, dt: float = 0.002) -> tuple[Path, Path]:
    import sympy as sp
    mp = tmp / "qc.py"
    mp.write_text(QC)
    m = lg.load_model(mp)
    if friction:
        m.element("true_fric", deflection=m.elements["susp"].deflection, force=lambda d, v: friction * sp.tanh(v / 0.003))
    t = np.arange(n) * dt
    rng = np.random.default_rng(seed)
    w = lfilter(*butter(2, 0.06), rng.standard_normal(n)) * 0.0035
    r = lg.simulate(lg.build(lg.derive(m)), t, inputs={"w": w}, params={"ks": 1.6e4, "cs": 1000.0}, rtol=1e-10,
                    atol=1e-12)
    cols = {"t": t, "w": w}
    for c in ("acc_body", "defl"):
        y = r.outputs[c]
        cols[c] = y + 0.02 * np.std(y) * rng.standard_normal(n)
    data = tmp / "data.csv"
    np.savetxt(data, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="")
    return mp, data


@pytest.mark.slow
def test_added_kinds_do_not_change_another_kinds_test(tmp_path, monkeypatch):
    """Scoring and refit p-values of the friction with the whole library and with a library of 4 kinds."""
    from lagrange_gen.identify import search
    from lagrange_gen.identify.fit import fit
    from lagrange_gen.identify.trace import score_candidates

    mp, data = _qc_record(tmp_path, 120.0)
    _, free, _, setup = search.prepare(str(mp), [str(data)], None, "auto")
    res = fit(setup)

    def friction_test():
        scored, peak = score_candidates(setup, res, set())
        s = next(x for x in scored if (x.cand.kind, x.cand.site) == ("coulomb_friction", "susp"))
        st = search.SearchState(setup, res, res, free, {n: setup.model.parameter_info[n].value for n in free},
                                set(), float(setup.records[0].t[-1]))
        res2, st2 = search.refit_candidate(st, s, lambda m: None)
        fam = search.family_sizes(scored)
        n_tests = fam[s.cand.kind] * s.cand.spec.search_width(peak)
        ok, _ = search.judge(st, s, res2, n_tests, search.noise_rss(setup, res.residual), lambda m: None, st2.bounds)
        return s.p_value, s.refit["p"], ok, len(scored)

    full = friction_test()
    others = [k for k in effects_pkg.KINDS if k not in ("coulomb_friction", "cubic_stiffness", "constant_force",
                                                          "sensor_offset")]
    with effects_pkg.KINDS.without(others):
        small = friction_test()
    assert small[3] < full[3]                         # fewer candidates scored
    assert full[2] and small[2]                       # accepted either way
    assert small[0] == pytest.approx(full[0], rel=1e-9, abs=1e-300)
    assert small[1] == pytest.approx(full[1], rel=1e-6, abs=1e-300)


@pytest.mark.slow
def test_null_record_gets_nothing(tmp_path):
    mp, data = _qc_record(tmp_path, 0.0, seed=7)
    o = identify(str(mp), [str(data)], log=lambda m: None, max_effects=2)
    assert o.steps == []
    assert o.after.nrmse_total < 1.1 * 0.02
