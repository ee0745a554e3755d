"""Tests of lagrange_gen.analysis.ride: weightings, Sperling, N_MV, a_w, Y/Q, Nadal.

Ride and safety indices; weighting filters against the standards' defining transfer
functions; Sperling and N_MV against hand-computed cases; a sampling rate too low for a
weighting's band.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from lagrange_gen.analysis import ride
from lagrange_gen.common.errors import DataError, LagrangeGenError, ModelError

INF = math.inf


# ----------------------------------------------------------------------------
# the standards' defining transfer functions, transcribed here independently of
# lagrange_gen.analysis.ride (ISO 2631-1:1997 Annex A notation, p = j 2 pi f)
# ----------------------------------------------------------------------------
# name: f1, f2, f3, f4, Q4, f5, Q5, f6, Q6, K  (ISO 2631-1 Table A.2, ISO 8041 Table)
ISO_FORM = {
    "Wk": (0.4, 100, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0),
    "Wd": (0.4, 100, 2.0, 2.0, 0.63, INF, 1, INF, 1, 1.0),
    "Wc": (0.4, 100, 8.0, 8.0, 0.63, INF, 1, INF, 1, 1.0),
    "We": (0.4, 100, 1.0, 1.0, 0.63, INF, 1, INF, 1, 1.0),
    "Wj": (0.4, 100, INF, INF, 1, 3.75, 0.91, 5.32, 0.91, 1.0),
    "Wf": (0.08, 0.63, INF, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80, 1.0),
    "Wb_iso2631_4": (0.4, 100, 16, 16, 0.55, 2.5, 0.9, 4.0, 0.95, 1.024),
}


def iso_response(f, f1, f2, f3, f4, q4, f5, q5, f6, q6, k):
    """ISO 2631-1 Annex A: H = Hh Hl Ht Hs (Hs normalised to 1 at high frequency)."""
    p = 2j * np.pi * np.asarray(f, float)
    w = {i: 2 * np.pi * v for i, v in enumerate((f1, f2, f3, f4, f5, f6), start=1)}
    hh = 1 / (1 + math.sqrt(2) * w[1] / p + (w[1] / p) ** 2) if f1 > 0 else 1
    hl = 1 / (1 + math.sqrt(2) * p / w[2] + (p / w[2]) ** 2) if f2 < INF else 1
    ht = (1 + p / w[3]) / (1 + p / (q4 * w[4]) + (p / w[4]) ** 2)
    hs = ((1 + p / (q5 * w[5]) + (p / w[5]) ** 2) / (1 + p / (q6 * w[6]) + (p / w[6]) ** 2)
          * (w[5] / w[6]) ** 2) if f5 < INF else 1
    return k * hh * hl * ht * hs


def en12299_response(f, f1, f2, f3, f4, q4, f5, q5, f6, q6, k):
    """EN 12299 Annex A form: the step without (w5/w6)^2, gain K = 0.4 for Wb."""
    s = 2j * np.pi * np.asarray(f, float)
    w1, w2, w3, w4, w5, w6 = (2 * np.pi * v for v in (f1, f2, f3, f4, f5, f6))
    hh = s**2 / (s**2 + w1 * s / (1 / math.sqrt(2)) + w1**2) if f1 > 0 else 1
    hl = w2**2 / (s**2 + w2 * s / (1 / math.sqrt(2)) + w2**2)
    ht = (w4**2 / w3 * s + w4**2) / (s**2 + w4 / q4 * s + w4**2)
    hs = k * (s**2 / w5**2 + s / (q5 * w5) + 1) / (s**2 / w6**2 + s / (q6 * w6) + 1) \
        if f5 < INF else k
    return hh * hl * ht * hs


EN_FORM = {
    "Wb": (0.4, 100, 16, 16, 0.63, 2.5, 0.8, 4.0, 0.8, 0.4),
    "Wc": (0.4, 100, 8, 8, 0.63, INF, 1, INF, 1, 1.0),
    "Wd": (0.4, 100, 2, 2, 0.63, INF, 1, INF, 1, 1.0),
    "Wp": (0.0, 100, 2, 2, 0.63, INF, 1, INF, 1, 1.0),
}

FREQS = np.geomspace(0.05, 400, 97)


def steady_amplitude(y, fs, seconds):
    """Amplitude of the last ``seconds`` (an integer number of periods) of a sine."""
    n = int(round(seconds * fs))
    return math.sqrt(2) * float(np.sqrt(np.mean(y[-n:] ** 2)))


# ----------------------------------------------------------------------------
# weightings in the frequency domain
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(ISO_FORM))
def test_iso_weightings_match_defining_transfer_function(name):
    assert ride.weighting(name, FREQS) == pytest.approx(
        iso_response(FREQS, *ISO_FORM[name]), rel=1e-10)


@pytest.mark.parametrize("name", sorted(EN_FORM))
def test_en12299_weightings_match_defining_transfer_function(name):
    assert ride.weighting(name, FREQS) == pytest.approx(
        en12299_response(FREQS, *EN_FORM[name]), rel=1e-10)


def test_en12299_wb_differs_from_bs6841_wb():
    # same corners, different Q4/Q5/Q6: a few per cent apart around the step
    f = np.array([4.0, 16.0, 31.5])
    ratio = np.abs(ride.weighting("Wb", f)) / np.abs(ride.weighting("Wb_iso2631_4", f))
    assert np.all(np.abs(ratio - 1) > 0.05)
    # EN 12299's Wb: below the step its gain is K (w5/w6)^2 = 1.024 * (2.5/4)^2 = 0.4,
    # and the 0.4 Hz high-pass removes what is below
    assert abs(ride.weighting("Wb", 1.0)) == pytest.approx(0.39, abs=0.01)
    assert abs(ride.weighting("Wb", 0.01)) < 0.01


# ISO 2631-1:1997 Table 3 (weighting factors x 1000 at one-third-octave centres)
ISO_TABLE_WK = {0.5: 418, 1.0: 482, 2.0: 531, 4.0: 967, 5.0: 1039, 6.3: 1054, 8.0: 1036,
                16.0: 768, 31.5: 405, 63.0: 186}
ISO_TABLE_WD = {0.5: 853, 1.0: 1011, 2.0: 890, 4.0: 512, 8.0: 253, 16.0: 125, 31.5: 63.2}


@pytest.mark.parametrize("name,table", [("Wk", ISO_TABLE_WK), ("Wd", ISO_TABLE_WD)])
def test_weighting_magnitude_at_tabulated_frequencies(name, table):
    f = np.array(list(table))
    got = np.abs(ride.weighting(name, f)) * 1000
    # the table is rounded to three figures: within 1.5 units of the last one
    assert got == pytest.approx(np.array(list(table.values())), abs=1.5)


def test_wk_flat_4_to_8_hz_and_wd_flat_05_to_2_hz():
    # ISO 2631-1 Table 3: Wk 0.967..1.054 over 4-8 Hz, Wd 0.944..1.011 over 0.63-1.6 Hz
    assert np.all(np.abs(20 * np.log10(np.abs(ride.weighting("Wk", [4, 5, 6.3, 8])))) < 0.5)
    assert np.all(np.abs(20 * np.log10(np.abs(ride.weighting("Wd", [0.63, 1, 1.6])))) < 0.6)


def test_weighting_shape_and_case_insensitive():
    f = np.ones((2, 3))
    assert ride.weighting("wk", f).shape == (2, 3)
    assert ride.weighting("Wk", 4.0) == pytest.approx(ride.weighting("WK", np.array(4.0)))
    assert set(ride.weighting_names()) >= {"Wb", "Wc", "Wd", "Wp", "Wk", "Wb_iso2631_4"}


# ----------------------------------------------------------------------------
# weightings in the time domain
# ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["Wk", "Wd", "Wb", "Wc", "Wp", "Wb_iso2631_4"])
@pytest.mark.parametrize("f", [1.0, 4.0, 8.0, 16.0])
def test_filtered_sine_amplitude_equals_weighting(name, f):
    fs = 1000.0
    t = np.arange(0, 30, 1 / fs)
    y = ride.apply_weighting(name, np.sin(2 * np.pi * f * t), fs)
    assert steady_amplitude(y, fs, 10.0) == pytest.approx(
        abs(ride.weighting(name, f)), rel=3e-3)


def test_filtered_phase_matches_weighting():
    fs, f = 1000.0, 4.0
    t = np.arange(0, 30, 1 / fs)
    y = ride.apply_weighting("Wk", np.sin(2 * np.pi * f * t), fs)
    h = ride.weighting("Wk", f)
    expect = abs(h) * np.sin(2 * np.pi * f * t + np.angle(h))
    assert np.max(np.abs(y[-5000:] - expect[-5000:])) < 3e-3


def test_prewarp_is_more_accurate_than_plain_bilinear():
    fs = 250.0
    f = np.array([20.0, 40.0])
    _, h_pw = signal.sosfreqz(ride.weighting_sos("Wk", fs), worN=f, fs=fs)
    _, h_pl = signal.sosfreqz(ride.weighting_sos("Wk", fs, prewarp=False), worN=f, fs=fs)
    ref = np.abs(ride.weighting("Wk", f))
    assert np.all(np.abs(np.abs(h_pw) / ref - 1) < np.abs(np.abs(h_pl) / ref - 1))


@pytest.mark.parametrize("fs", [100.0, 150.0, 200.0])
def test_sampling_rate_too_low_for_band(fs):
    x = np.zeros(1000)
    with pytest.raises(DataError, match=r"too low for weighting Wk.*f2 = 100"):
        ride.apply_weighting("Wk", x, fs)
    with pytest.raises(DataError, match="too low"):
        ride.weighted_rms("Wd", x, fs)
    with pytest.raises(DataError, match="too low"):
        ride.nmv(x, x, x, fs)


def test_sampling_rate_just_above_band_is_accepted():
    y = ride.apply_weighting("Wk", np.ones(500), 201.0)
    assert y.shape == (500,) and np.all(np.isfinite(y))


def test_wf_band_is_its_own():  # Wf's f2 is 0.63 Hz, not 100 Hz
    assert np.all(np.isfinite(ride.apply_weighting("Wf", np.ones(100), 10.0)))
    with pytest.raises(DataError, match="f2 = 0.63"):
        ride.apply_weighting("Wf", np.ones(100), 1.0)


def test_unknown_weighting_lists_known_ones():
    with pytest.raises(ModelError, match=r"unknown frequency weighting 'Wz'.*Wk.*Wb_iso2631_4"):
        ride.weighting("Wz", [1.0])
    with pytest.raises(ModelError, match="known weightings"):
        ride.apply_weighting("W_bogus", np.zeros(10), 1000)


@pytest.mark.parametrize("bad,match", [
    (np.array([0.0, np.nan, 1.0]), "non-finite sample.*index 1"),
    (np.zeros((3, 4)), "1-D"),
    (np.zeros(1), "at least 2 samples"),
    (["a", "b"], "numbers"),
])
def test_bad_signals_are_rejected(bad, match):
    with pytest.raises(DataError, match=match):
        ride.apply_weighting("Wd", bad, 1000)


@pytest.mark.parametrize("fs", [0.0, -5.0, float("nan"), "fast"])
def test_bad_sampling_rate(fs):
    with pytest.raises(DataError, match="sampling rate"):
        ride.apply_weighting("Wd", np.zeros(10), fs)


def test_sampling_rate_of_time_vector():
    assert ride.sampling_rate(np.arange(0, 2, 0.002)) == pytest.approx(500.0)
    with pytest.raises(DataError, match="not uniformly spaced"):
        ride.sampling_rate([0.0, 0.1, 0.25, 0.3])
    with pytest.raises(DataError, match="strictly increasing"):
        ride.sampling_rate([0.0, 0.1, 0.1])


def test_bad_frequencies_for_weighting():
    with pytest.raises(DataError, match="finite"):
        ride.weighting("Wk", [1.0, np.inf])


# ----------------------------------------------------------------------------
# a_w from time histories and from a PSD; vibration total value
# ----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def noise():
    """600 s of 0.5-20 Hz band-limited noise at 500 Hz and its Welch PSD."""
    fs = 500.0
    rng = np.random.default_rng(11)
    b, a = signal.butter(4, [0.5, 20.0], "bandpass", fs=fs)
    x = signal.lfilter(b, a, rng.standard_normal(int(600 * fs)))
    f, g = signal.welch(x, fs, nperseg=int(20 * fs))
    return x, fs, f, g


def test_weighted_rms_of_sine_by_hand():
    fs, f, amp = 500.0, 4.0, 0.7
    t = np.arange(0, 40, 1 / fs)
    expect = amp / math.sqrt(2) * abs(iso_response(f, *ISO_FORM["Wk"]))
    assert ride.weighted_rms("Wk", amp * np.sin(2 * np.pi * f * t), fs, settle=20) == \
        pytest.approx(expect, rel=2e-3)


@pytest.mark.parametrize("name", ["Wk", "Wd", "Wb"])
def test_weighted_rms_time_and_psd_agree(noise, name):
    x, fs, f, g = noise
    assert ride.weighted_rms(name, x, fs, settle=10) == pytest.approx(
        ride.weighted_rms_psd(name, f, g), rel=0.01)


def test_weighted_rms_psd_line_by_hand():
    # a sine of amplitude A as one PSD line of height A^2 / (2 df) on a uniform grid
    f = np.linspace(0, 50, 501)
    df = f[1] - f[0]
    g = np.zeros_like(f)
    g[80] = 0.5**2 / (2 * df)                # 8 Hz, A = 0.5 m/s^2
    expect = 0.5 / math.sqrt(2) * abs(iso_response(8.0, *ISO_FORM["Wk"]))
    assert ride.weighted_rms_psd("Wk", f, g) == pytest.approx(expect, rel=1e-12)
    assert ride.weighted_rms_psd("Wk", f, g, band=(10, 50)) == 0.0


def test_vibration_total_value_by_hand():
    aw = (0.1, 0.2, 0.3)
    assert ride.vibration_total_value(aw) == pytest.approx(math.sqrt(0.14))
    assert ride.vibration_total_value(aw, "health") == pytest.approx(
        math.sqrt(1.96 * 0.01 + 1.96 * 0.04 + 0.09))
    assert ride.vibration_total_value(aw, (2, 0, 1)) == pytest.approx(math.sqrt(0.04 + 0.09))
    with pytest.raises(DataError, match="one axis factor per"):
        ride.vibration_total_value(aw, (1, 1))
    with pytest.raises(ModelError, match="comfort, health"):
        ride.vibration_total_value(aw, "sitting")


@pytest.mark.parametrize("f,g,match", [
    (np.arange(5.0), np.ones(4), "same length"),
    (np.arange(5.0), np.ones((5, 2)), "1-D"),
    (np.array([0.0, 2.0, 1.0]), np.ones(3), "strictly increasing"),
    (np.array([0.0, 1.0, 2.0]), np.array([1.0, -1.0, 1.0]), ">= 0"),
    (np.array([-1.0, 1.0, 2.0]), np.ones(3), "one-sided"),
    (np.array([0.0, 1.0, 2.0]), np.array([1.0, np.nan, 1.0]), "non-finite"),
    (np.array([1.0]), np.array([1.0]), "at least 2"),
])
def test_bad_psd_is_rejected(f, g, match):
    with pytest.raises(DataError, match=match):
        ride.weighted_rms_psd("Wk", f, g)
    with pytest.raises(DataError, match=match):
        ride.sperling_psd(f, g)


# ----------------------------------------------------------------------------
# Sperling
# ----------------------------------------------------------------------------
def sperling_b(f, lateral=False):
    """Sperling's weighting magnitude as usually tabulated (0.588; lateral x 1.25)."""
    b = 0.588 * math.sqrt((1.911 * f**2 + (0.25 * f**2) ** 2)
                          / ((1 - 0.277 * f**2) ** 2 + (1.563 * f - 0.0368 * f**3) ** 2))
    return 1.25 * b if lateral else b


@pytest.mark.parametrize("direction,lateral", [("vertical", False), ("lateral", True)])
def test_sperling_pure_sine_by_hand(direction, lateral):
    fs, f, amp = 500.0, 4.0, 0.4          # 0.4 m/s^2 = 40 cm/s^2 at 4 Hz
    t = np.arange(0, 40, 1 / fs)
    expect = (40.0 * sperling_b(f, lateral)) ** 0.3        # Wz = (A_cm B)^0.3
    x = amp * np.sin(2 * np.pi * f * t)
    assert ride.sperling(x, fs, direction, settle=10) == pytest.approx(expect, rel=2e-3)
    fg = np.linspace(0, 50, 1001)
    g = np.zeros_like(fg)
    g[80] = amp**2 / (2 * (fg[1] - fg[0]))                # the same sine as a PSD line
    assert fg[80] == pytest.approx(f)
    assert ride.sperling_psd(fg, g, direction) == pytest.approx(expect, rel=1e-12)


def test_sperling_weighting_magnitude_is_the_tabulated_formula():
    f = np.geomspace(0.3, 40, 50)
    assert np.abs(ride.sperling_weighting(f)) == pytest.approx(
        [sperling_b(v) for v in f], rel=1e-12)
    assert np.abs(ride.sperling_weighting(f, "y")) == pytest.approx(
        [sperling_b(v, True) for v in f], rel=1e-12)


@pytest.mark.parametrize("direction", ["vertical", "lateral"])
def test_sperling_agrees_with_classic_correction_factor_form(direction):
    # Sperling's single-frequency form Wz = 0.896 (A_cm^3 F(f) / f)^(1/10) with the
    # tabulated correction factors F(f); the continuous B(f) is its smooth fit.
    def F(f):
        if direction == "vertical":
            return 0.325 * f**2 if f < 5.9 else (400 / f**2 if f < 20 else 1.0)
        return 0.8 * f**2 if f < 5.4 else (650 / f**2 if f < 26 else 1.0)
    a_cm = 50.0
    for f in (1.0, 2.0, 4.0, 8.0, 12.0):
        classic = 0.896 * (a_cm**3 * F(f) / f) ** 0.1
        ours = (a_cm * abs(ride.sperling_weighting(f, direction))) ** 0.3
        assert ours == pytest.approx(classic, rel=0.03)


@pytest.mark.parametrize("direction", ["vertical", "lateral"])
def test_sperling_time_and_psd_routes_agree(noise, direction):
    x, fs, f, g = noise
    assert ride.sperling(x, fs, direction, settle=10) == pytest.approx(
        ride.sperling_psd(f, g, direction), rel=3e-3)


def test_sperling_bad_input():
    with pytest.raises(DataError, match="too low for Sperling"):
        ride.sperling(np.zeros(100), 50.0)
    with pytest.raises(ModelError, match="vertical"):
        ride.sperling(np.zeros(100), 500.0, "sideways")
    with pytest.raises(DataError, match="non-finite"):
        ride.sperling(np.array([0.0, np.inf, 0.0]), 500.0)
    with pytest.raises(DataError, match="settle"):
        ride.sperling(np.zeros(100), 500.0, settle=1.0)


# ----------------------------------------------------------------------------
# EN 12299 N_MV
# ----------------------------------------------------------------------------
def test_nmv_constant_amplitude_sines_by_hand():
    fs = 500.0
    t = np.arange(0, 300, 1 / fs)                          # 5 min, 60 blocks of 5 s
    (ax, fx), (ay, fy), (az, fz) = (0.3, 1.0), (0.2, 2.0), (0.5, 4.0)
    res = ride.mean_comfort(ax * np.sin(2 * np.pi * fx * t), ay * np.sin(2 * np.pi * fy * t),
                            az * np.sin(2 * np.pi * fz * t), fs)
    # by hand: r.m.s. of a weighted sine = A |W(f)| / sqrt(2), the same in every block
    a95 = np.array([ax * abs(en12299_response(fx, *EN_FORM["Wd"])),
                    ay * abs(en12299_response(fy, *EN_FORM["Wd"])),
                    az * abs(en12299_response(fz, *EN_FORM["Wb"]))]) / math.sqrt(2)
    assert res.rms.shape == (60, 3)
    assert np.array(res.a95) == pytest.approx(a95, rel=2e-3)
    assert res.nmv == pytest.approx(6 * math.sqrt(np.sum(a95**2)), rel=2e-3)
    assert ride.nmv(ax * np.sin(2 * np.pi * fx * t), 0 * t, 0 * t, fs) == pytest.approx(
        6 * a95[0], rel=2e-3)


def test_nmv_takes_the_95th_percentile_of_block_rms():
    # 20 blocks: 18 quiet, 2 loud (10 %) -> the 95th percentile lies between the
    # 19th and 20th sorted values, i.e. among the loud blocks, not at the quiet level
    fs = 500.0
    t = np.arange(0, 100, 1 / fs)
    z = 0.05 * np.sin(2 * np.pi * 4 * t)
    z[(t >= 50) & (t < 60)] *= 10
    res = ride.mean_comfort(0 * t, 0 * t, z, fs, settle=0)
    loud = 0.5 / math.sqrt(2) * abs(ride.weighting("Wb", 4.0))
    # (the block that starts at the jump carries a filter transient: within 2 %)
    assert res.a95[2] == pytest.approx(loud, rel=0.02)
    sorted_z = np.sort(res.rms[:, 2])
    assert sorted_z[-2] <= res.a95[2] <= sorted_z[-1]
    assert np.percentile(res.rms[:, 2], 50) < 0.2 * loud


def test_nmv_bad_input():
    z = np.zeros(1000)
    with pytest.raises(DataError, match="equal length"):
        ride.nmv(z, z, z[:-1], 500.0)
    with pytest.raises(DataError, match="full 5-s block"):
        ride.nmv(z, z, z, 500.0)
    with pytest.raises(DataError, match=r"y acceleration.*non-finite"):
        ride.nmv(z, np.where(np.arange(1000) == 7, np.nan, 0.0), z, 500.0)


# ----------------------------------------------------------------------------
# Y/Q, Delta Q / Q, Nadal
# ----------------------------------------------------------------------------
def test_nadal_by_hand():
    t = math.tan(math.radians(70))
    assert ride.nadal(70, 0.3) == pytest.approx((t - 0.3) / (1 + 0.3 * t))
    assert ride.nadal(70, 0.3) == pytest.approx(1.3416, abs=1e-4)
    assert ride.nadal(60, 0.0) == pytest.approx(math.sqrt(3))
    assert ride.nadal([70, 75], [0.3, 0.3]) == pytest.approx(
        [ride.nadal(70, 0.3), ride.nadal(75, 0.3)])


@pytest.mark.parametrize("angle,mu,match", [
    (90, 0.3, "flange angle"), (0, 0.3, "flange angle"), (float("nan"), 0.3, "flange angle"),
    (70, -0.1, "friction"), (70, float("inf"), "friction"),
])
def test_nadal_bad_input(angle, mu, match):
    with pytest.raises(ModelError, match=match):
        ride.nadal(angle, mu)


def test_y_over_q_and_wheel_unloading_by_hand():
    Y = np.array([[10e3, -5e3], [20e3, 0.0]])
    Q = np.array([[50e3, 40e3], [40e3, 60e3]])
    assert ride.y_over_q(Y, Q) == pytest.approx(np.array([[0.2, -0.125], [0.5, 0.0]]))
    # static loads 50 kN each: (Q0 - Q) / Q0
    assert ride.wheel_unloading(Q, 50e3) == pytest.approx(np.array([[0.0, 0.2], [0.2, -0.2]]))
    # default Q0: mean over time (45 and 50 kN)
    assert ride.wheel_unloading(Q) == pytest.approx(
        np.array([[-5 / 45, 0.2], [5 / 45, -0.2]]))


def test_y_over_q_bad_input():
    with pytest.raises(DataError, match=r"Q <= 0 at index \(2,\)"):
        ride.y_over_q([1.0, 2.0, 3.0], [10.0, 5.0, 0.0])
    with pytest.raises(DataError, match="same shape"):
        ride.y_over_q([1.0, 2.0], [1.0, 2.0, 3.0])
    with pytest.raises(DataError, match="non-finite"):
        ride.y_over_q([1.0, np.nan], [1.0, 2.0])
    with pytest.raises(DataError, match="Q0 must be > 0"):
        ride.wheel_unloading([1.0, 2.0], 0.0)


def test_errors_are_lagrange_gen_errors():
    for call in (lambda: ride.weighting("nope", 1.0),
                 lambda: ride.apply_weighting("Wk", [0.0, 1.0], 10.0),
                 lambda: ride.nadal(95, 0.3)):
        with pytest.raises(LagrangeGenError):
            call()
