"""Ride comfort and running safety indices of rail vehicles.

Frequency weightings of ISO 2631-1 / ISO 8041 and EN 12299 from their defining
transfer functions, their time-domain (bilinear) realisation, and the indices
built on them:

* ISO 2631-1 weighted r.m.s. acceleration ``a_w`` and the vibration total value
  with axis factors (:func:`weighted_rms`, :func:`weighted_rms_psd`,
  :func:`vibration_total_value`);
* Sperling's ride index ``Wz``, vertical and lateral (:func:`sperling`,
  :func:`sperling_psd`);
* the EN 12299 mean comfort index ``N_MV``, standard method (:func:`mean_comfort`,
  :func:`nmv`);
* the derailment quotient ``Y/Q``, the wheel unloading ``Delta Q / Q0`` and
  Nadal's limit (:func:`y_over_q`, :func:`wheel_unloading`, :func:`nadal`).

Everything is in SI units: frequencies in Hz, accelerations in m/s^2, one-sided
acceleration PSDs in (m/s^2)^2/Hz. The constants and their sources are listed in
``docs/ride.md``. Bad data (NaN, wrong shapes, a sampling rate too low for a
weighting's band) raise :class:`~lagrange_gen.common.errors.DataError`; bad names and
parameters (unknown weighting, flange angle out of range) raise
:class:`~lagrange_gen.common.errors.ModelError`. Both are ``ValueError`` subclasses.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy import signal as _signal

from lagrange_gen.common.errors import DataError, ModelError

__all__ = [
    "WeightingParams", "WEIGHTINGS", "weighting_names", "weighting", "weighting_sos",
    "sampling_rate", "apply_weighting", "weighted_rms", "weighted_rms_psd", "AXIS_FACTORS",
    "vibration_total_value", "sperling_weighting", "sperling", "sperling_psd",
    "MeanComfort", "mean_comfort", "nmv", "y_over_q", "wheel_unloading", "nadal",
]

_INF = math.inf
_Q1 = 1.0 / math.sqrt(2.0)          # band limiting: 2nd-order Butterworth
SPERLING_UPPER_HZ = 30.0            # upper end of the band Sperling's index is defined on
_trapezoid = getattr(np, "trapezoid", None) or np.trapz   # numpy < 2 has only trapz


# ----------------------------------------------------------------------------
# weighting constants
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class WeightingParams:
    """Constants of one frequency weighting in the ISO 2631-1 Annex A form.

    ``H(s) = K * Hh(s) * Hl(s) * Ht(s) * Hs(s)`` with

    * ``Hh = s^2 / (s^2 + w1 s / Q1 + w1^2)`` (high-pass, omitted if ``f1 == 0``),
    * ``Hl = w2^2 / (s^2 + w2 s / Q1 + w2^2)`` (low-pass, omitted if ``f2 == inf``),
      ``Q1 = 1/sqrt(2)``,
    * ``Ht = (1 + s/w3) / (1 + s/(Q4 w4) + s^2/w4^2)`` (acceleration-velocity
      transition; ``f3 == inf`` drops the numerator term, ``f4 == inf`` the section),
    * ``Hs = (1 + s/(Q5 w5) + s^2/w5^2) / (1 + s/(Q6 w6) + s^2/w6^2) * (w5/w6)^2``
      (upward step, unity gain at high frequency; omitted if ``f5 == inf``),

    where ``w_i = 2 pi f_i``.
    """

    name: str
    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float
    q5: float
    f6: float
    q6: float
    k: float
    source: str


def _w(name, f1, f2, f3, f4, q4, f5, q5, f6, q6, k, source) -> WeightingParams:
    return WeightingParams(name, f1, f2, f3, f4, q4, f5, q5, f6, q6, k, source)


#: every weighting this module knows, by name (see docs/ride.md for the sources)
WEIGHTINGS: dict[str, WeightingParams] = {p.name: p for p in (
    _w("Wk", 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0,
       "ISO 2631-1:1997 Table A.2 (vertical, seat/standing/recumbent)"),
    _w("Wd", 0.4, 100.0, 2.0, 2.0, 0.63, _INF, 1.0, _INF, 1.0, 1.0,
       "ISO 2631-1:1997 Table A.2 = EN 12299:2009 Annex A (horizontal)"),
    _w("Wc", 0.4, 100.0, 8.0, 8.0, 0.63, _INF, 1.0, _INF, 1.0, 1.0,
       "ISO 2631-1:1997 Table A.2 = EN 12299:2009 Annex A (seat back, x)"),
    _w("We", 0.4, 100.0, 1.0, 1.0, 0.63, _INF, 1.0, _INF, 1.0, 1.0,
       "ISO 2631-1:1997 Table A.2 (rotational)"),
    _w("Wj", 0.4, 100.0, _INF, _INF, 1.0, 3.75, 0.91, 5.32, 0.91, 1.0,
       "ISO 2631-1:1997 Table A.2 (vertical, head of recumbent person)"),
    _w("Wf", 0.08, 0.63, _INF, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80, 1.0,
       "ISO 2631-1:1997 Table A.2 (motion sickness)"),
    _w("Wb", 0.4, 100.0, 16.0, 16.0, 0.63, 2.5, 0.8, 4.0, 0.8, 1.024,
       "EN 12299:2009 Annex A (vertical, floor); K = 0.4 there with the step "
       "written without the (w5/w6)^2 factor, i.e. 1.024 in the form used here"),
    _w("Wb_iso2631_4", 0.4, 100.0, 16.0, 16.0, 0.55, 2.5, 0.9, 4.0, 0.95, 1.024,
       "ISO 2631-4:2001 / BS 6841:1987 Wb, as tabulated in ISO 8041:2005"),
    _w("Wp", 0.0, 100.0, 2.0, 2.0, 0.63, _INF, 1.0, _INF, 1.0, 1.0,
       "EN 12299:2009 Annex A (lateral, comfort on curve transitions and "
       "discrete events): Wd without the high-pass"),
)}


def weighting_names() -> list[str]:
    """Names accepted by :func:`weighting` and the functions built on it."""
    return list(WEIGHTINGS)


def _params(name: str) -> WeightingParams:
    if isinstance(name, WeightingParams):
        return name
    if isinstance(name, str):
        if name in WEIGHTINGS:
            return WEIGHTINGS[name]
        folded = {k.lower(): k for k in WEIGHTINGS}
        if name.lower() in folded:
            return WEIGHTINGS[folded[name.lower()]]
    raise ModelError(
        f"unknown frequency weighting {name!r}; known weightings: "
        f"{', '.join(WEIGHTINGS)} (Wb is EN 12299's; BS 6841 / ISO 2631-4's is "
        f"'Wb_iso2631_4')")


# ----------------------------------------------------------------------------
# analog sections
# ----------------------------------------------------------------------------
def _sections(p: WeightingParams, warp=None) -> list[tuple[np.ndarray, np.ndarray]]:
    """Analog second-order sections ``(b, a)`` in descending powers of s (rad/s).

    ``warp`` maps an angular frequency to the one used in the section (identity by
    default; the bilinear realisation pre-warps each corner frequency with it).
    """
    wf = (lambda w: w) if warp is None else warp
    two_pi = 2.0 * math.pi
    out = []
    if p.f1 > 0:
        w1 = wf(two_pi * p.f1)
        out.append((np.array([1.0, 0.0, 0.0]), np.array([1.0, w1 / _Q1, w1 * w1])))
    if math.isfinite(p.f2):
        w2 = wf(two_pi * p.f2)
        out.append((np.array([w2 * w2]), np.array([1.0, w2 / _Q1, w2 * w2])))
    if math.isfinite(p.f4):
        w4 = wf(two_pi * p.f4)
        b = np.array([1.0 / wf(two_pi * p.f3), 1.0]) if math.isfinite(p.f3) else np.array([1.0])
        out.append((b, np.array([1.0 / w4**2, 1.0 / (p.q4 * w4), 1.0])))
    if math.isfinite(p.f5):
        w5, w6 = wf(two_pi * p.f5), wf(two_pi * p.f6)
        # the (w5/w6)^2 factor is taken from the unwarped frequencies: it is the exact
        # low-frequency gain, which the bilinear map keeps at z = 1
        g = (p.f5 / p.f6) ** 2
        out.append((g * np.array([1.0 / w5**2, 1.0 / (p.q5 * w5), 1.0]),
                    np.array([1.0 / w6**2, 1.0 / (p.q6 * w6), 1.0])))
    return out


def _as_frequencies(f, what: str = "f") -> np.ndarray:
    arr = np.asarray(f, dtype=float) if not isinstance(f, np.ndarray) else f.astype(float)
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = np.argwhere(bad)[0]
        raise DataError(f"{what} must be finite frequencies in Hz; entry {tuple(idx)} is "
                        f"{arr[tuple(idx)]!r}")
    return arr


def weighting(name: str, f) -> np.ndarray:
    """Complex frequency response of the frequency weighting ``name`` at ``f`` Hz.

    Parameters
    ----------
    name : str
        ``"Wb"``, ``"Wc"``, ``"Wd"``, ``"Wp"`` as EN 12299 defines them; ``"Wk"``,
        ``"We"``, ``"Wj"``, ``"Wf"`` as ISO 2631-1; ``"Wb_iso2631_4"`` for the Wb
        of BS 6841 / ISO 2631-4 (it differs from EN 12299's in Q4, Q5, Q6). See
        :data:`WEIGHTINGS`. Case is ignored.
    f : float or array_like
        Frequencies in Hz (any shape).

    Returns
    -------
    numpy.ndarray
        ``H(j 2 pi f)`` including band limiting and the gain K, shape of ``f``.

    Raises
    ------
    ModelError
        Unknown name (the message lists the known ones).
    DataError
        Non-finite frequency.
    """
    p = _params(name)
    s = 2j * math.pi * _as_frequencies(f)
    h = np.full(s.shape, p.k, dtype=complex)
    for b, a in _sections(p):
        h = h * np.polyval(b, s) / np.polyval(a, s)
    return h


# ----------------------------------------------------------------------------
# time domain
# ----------------------------------------------------------------------------
def _check_fs(fs, what: str) -> float:
    try:
        val = float(fs)
    except (TypeError, ValueError):
        raise DataError(f"sampling rate fs must be a number in Hz, got {fs!r} ({what})") from None
    if not math.isfinite(val) or val <= 0:
        raise DataError(f"sampling rate fs must be finite and > 0 Hz, got {fs!r} ({what})")
    return val


def sampling_rate(t, rtol: float = 1e-6) -> float:
    """Sampling rate (Hz) of a uniformly spaced time vector such as ``Result.t``.

    Raises
    ------
    DataError
        Fewer than 2 times, non-finite or non-increasing times, or spacing that
        varies by more than ``rtol`` (resample onto a uniform grid first).
    """
    tt = np.asarray(t, dtype=float)
    if tt.ndim != 1 or tt.size < 2 or not np.all(np.isfinite(tt)):
        raise DataError(f"time vector must be 1-D, finite, with at least 2 entries; got "
                        f"shape {tt.shape}")
    dt = np.diff(tt)
    if np.any(dt <= 0):
        raise DataError(f"time vector must be strictly increasing (index "
                        f"{int(np.argmax(dt <= 0)) + 1})")
    mean = float(np.mean(dt))
    worst = int(np.argmax(np.abs(dt - mean)))
    if abs(dt[worst] - mean) > rtol * mean:
        raise DataError(f"time vector is not uniformly spaced: step {dt[worst]:.9g} s at index "
                        f"{worst} against a mean of {mean:.9g} s; the weighting filters need "
                        f"a uniform grid (resample, e.g. with numpy.interp)")
    return 1.0 / mean


def _as_signal(x, what: str) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DataError(f"{what} must be a 1-D array of numbers: {exc}") from None
    if arr.ndim != 1:
        raise DataError(f"{what} must be a 1-D time history, got shape {arr.shape}")
    if arr.size < 2:
        raise DataError(f"{what} needs at least 2 samples, got {arr.size}")
    bad = ~np.isfinite(arr)
    if bad.any():
        i = int(np.argmax(bad))
        raise DataError(f"{what} has {int(bad.sum())} non-finite sample(s), the first at "
                        f"index {i} ({arr[i]!r}); remove or fill them before weighting")
    return arr


def _check_band(p: WeightingParams, fs: float) -> None:
    upper = p.f2 if math.isfinite(p.f2) else max(
        v for v in (p.f1, p.f3, p.f4, p.f5, p.f6) if math.isfinite(v))
    if fs / 2.0 <= upper:
        raise DataError(
            f"sampling rate {fs:g} Hz is too low for weighting {p.name}: its band reaches "
            f"f2 = {upper:g} Hz, so the Nyquist frequency fs/2 = {fs / 2:g} Hz must exceed "
            f"it; sample (or resample) above {2 * upper:g} Hz, better at 5-10 times f2")


def weighting_sos(name: str, fs: float, prewarp: bool = True) -> np.ndarray:
    """Digital realisation of a weighting as second-order sections (bilinear map).

    Parameters
    ----------
    name : str
        Weighting name, see :func:`weighting`.
    fs : float
        Sampling rate in Hz; its Nyquist frequency must exceed the weighting's upper
        band limit f2 (issue 11 item 9).
    prewarp : bool
        Pre-warp every corner frequency ``w`` to ``2 fs tan(w / (2 fs))`` so the
        digital filter keeps the analog corners (default). Without it the plain
        bilinear transform of :func:`scipy.signal.bilinear` is used.

    Returns
    -------
    numpy.ndarray
        ``(n_sections, 6)`` array for :func:`scipy.signal.sosfilt`.
    """
    p = _params(name)
    fs = _check_fs(fs, f"weighting {p.name}")
    _check_band(p, fs)
    warp = (lambda w: 2.0 * fs * math.tan(w / (2.0 * fs))) if prewarp else None
    rows = []
    for b, a in _sections(p, warp):
        bd, ad = _signal.bilinear(b, a, fs)   # every section is 2nd order: 3 + 3
        rows.append(np.concatenate([bd / ad[0], ad / ad[0]]))
    sos = np.array(rows)
    sos[0, :3] *= p.k
    return sos


def apply_weighting(name: str, signal, fs: float, prewarp: bool = True) -> np.ndarray:
    """Frequency-weighted time history of ``signal`` (bilinear IIR filter).

    Parameters
    ----------
    name : str
        Weighting name, see :func:`weighting`.
    signal : array_like
        1-D acceleration time history sampled at ``fs`` (finite values).
    fs : float
        Sampling rate in Hz. Must satisfy ``fs / 2 > f2`` of the weighting (100 Hz
        for all but Wf), else :class:`DataError`.
    prewarp : bool
        See :func:`weighting_sos`.

    Returns
    -------
    numpy.ndarray
        Weighted signal, same length. The filter starts at rest, so the first
        seconds (a few times ``1/f1``, about 5-10 s for the 0.4 Hz high-pass) carry
        its start-up transient.
    """
    p = _params(name)
    x = _as_signal(signal, f"signal for weighting {p.name}")
    return _signal.sosfilt(weighting_sos(p, fs, prewarp), x)


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def _skip(x: np.ndarray, fs: float, settle: float, what: str) -> np.ndarray:
    if not (math.isfinite(settle) and settle >= 0):
        raise DataError(f"settle must be a time >= 0 s, got {settle!r} ({what})")
    n = int(round(settle * fs))
    if n >= x.size - 1:
        raise DataError(f"settle = {settle:g} s leaves fewer than 2 samples of the "
                        f"{x.size / fs:g}-s record ({what})")
    return x[n:]


def weighted_rms(name: str, signal, fs: float, settle: float = 0.0) -> float:
    """ISO 2631-1 weighted r.m.s. acceleration ``a_w`` of a time history.

    Parameters
    ----------
    name : str
        Weighting name (e.g. ``"Wk"`` vertical, ``"Wd"`` horizontal).
    signal : array_like
        Acceleration in m/s^2.
    fs : float
        Sampling rate in Hz.
    settle : float
        Seconds discarded at the start (filter start-up transient).

    Returns
    -------
    float
        ``a_w = sqrt(mean(a_weighted^2))`` in m/s^2.
    """
    y = apply_weighting(name, signal, fs)
    return _rms(_skip(y, float(fs), settle, f"weighting {name}"))


def _as_psd(f, psd, what: str) -> tuple[np.ndarray, np.ndarray]:
    f = np.asarray(f, dtype=float)
    g = np.asarray(psd, dtype=float)
    if f.ndim != 1 or g.ndim != 1:
        raise DataError(f"{what}: f and psd must be 1-D arrays, got shapes {f.shape} and "
                        f"{g.shape} (one channel at a time)")
    if f.shape != g.shape:
        raise DataError(f"{what}: f and psd must have the same length, got {f.size} "
                        f"frequencies and {g.size} PSD values")
    if f.size < 2:
        raise DataError(f"{what}: need at least 2 frequencies to integrate, got {f.size}")
    for arr, lab in ((f, "f"), (g, "psd")):
        bad = ~np.isfinite(arr)
        if bad.any():
            raise DataError(f"{what}: {lab} has a non-finite value at index "
                            f"{int(np.argmax(bad))}")
    if np.any(np.diff(f) <= 0):
        raise DataError(f"{what}: f must be strictly increasing (first offending index "
                        f"{int(np.argmax(np.diff(f) <= 0)) + 1})")
    if f[0] < 0:
        raise DataError(f"{what}: f must be >= 0 Hz (one-sided PSD), got f[0] = {f[0]:g}")
    if np.any(g < 0):
        raise DataError(f"{what}: psd must be >= 0, got {g.min():g} at index "
                        f"{int(np.argmin(g))}")
    return f, g


def _band_mask(f: np.ndarray, band, what: str) -> np.ndarray:
    if band is None:
        return np.ones(f.shape, bool)
    lo, hi = (float(v) for v in band)
    if not lo < hi:
        raise DataError(f"{what}: band must be (low, high) with low < high, got {band!r}")
    m = (f >= lo) & (f <= hi)
    if m.sum() < 2:
        raise DataError(f"{what}: fewer than 2 PSD frequencies inside band {band!r}")
    return m


def weighted_rms_psd(name: str, f, psd, band=None) -> float:
    """``a_w`` from a one-sided acceleration PSD: ``sqrt(int |W(f)|^2 G(f) df)``.

    Parameters
    ----------
    name : str
        Weighting name.
    f, psd : array_like
        1-D frequency grid (Hz, strictly increasing, >= 0) and the one-sided PSD in
        (m/s^2)^2/Hz on it; integrated by the trapezoidal rule.
    band : (float, float), optional
        Restrict the integral to ``low <= f <= high``.
    """
    what = f"weighted_rms_psd({name!r})"
    p = _params(name)
    f, g = _as_psd(f, psd, what)
    m = _band_mask(f, band, what)
    w2 = np.abs(weighting(p, f[m])) ** 2
    return float(math.sqrt(_trapezoid(w2 * g[m], f[m])))


#: ISO 2631-1 axis multiplying factors (x, y, z) for translational seat vibration
AXIS_FACTORS: dict[str, tuple[float, float, float]] = {
    "comfort": (1.0, 1.0, 1.0),     # clause 8.2.3, seat surface, seated person
    "health": (1.4, 1.4, 1.0),      # clause 7.2.3, seat surface
}


def vibration_total_value(aw: Sequence[float], k: Sequence[float] | str = "comfort") -> float:
    """ISO 2631-1 vibration total value ``a_v = sqrt(sum_i k_i^2 a_wi^2)``.

    Parameters
    ----------
    aw : sequence of float
        Weighted r.m.s. values per axis (e.g. ``(a_wx, a_wy, a_wz)``), m/s^2.
    k : sequence of float or str
        Axis factors, one per entry of ``aw``, or a key of :data:`AXIS_FACTORS`
        (``"comfort"``: 1, 1, 1; ``"health"``: 1.4, 1.4, 1).
    """
    a = np.asarray(aw, dtype=float)
    if isinstance(k, str):
        if k not in AXIS_FACTORS:
            raise ModelError(f"unknown axis-factor set {k!r}; known: {', '.join(AXIS_FACTORS)}")
        kk = np.asarray(AXIS_FACTORS[k], dtype=float)
    else:
        kk = np.asarray(k, dtype=float)
    if a.ndim != 1 or kk.shape != a.shape:
        raise DataError(f"vibration_total_value needs one axis factor per weighted value: "
                        f"aw has shape {a.shape}, k has shape {kk.shape}")
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(kk))) or np.any(a < 0):
        raise DataError(f"vibration_total_value: aw must be finite and >= 0 and k finite, "
                        f"got aw={a.tolist()}, k={kk.tolist()}")
    return float(np.sqrt(np.sum((kk * a) ** 2)))


# ----------------------------------------------------------------------------
# Sperling's ride index
# ----------------------------------------------------------------------------
_SPERLING_GAIN = {"vertical": 0.588, "lateral": 0.588 * 1.25}


def _direction(direction: str) -> str:
    d = str(direction).lower()
    alias = {"z": "vertical", "vertical": "vertical", "y": "lateral", "lateral": "lateral"}
    if d not in alias:
        raise ModelError(f"Sperling direction must be 'vertical' (or 'z') or 'lateral' "
                         f"(or 'y'), got {direction!r}")
    return alias[d]


def _sperling_poly(direction: str) -> tuple[np.ndarray, np.ndarray]:
    """Numerator and denominator of B in powers of ``p = j f`` (descending)."""
    g = _SPERLING_GAIN[_direction(direction)]
    num = g * np.array([0.25, math.sqrt(1.911), 0.0])
    den = np.array([0.0368, 0.277, 1.563, 1.0])
    return num, den


def sperling_weighting(f, direction: str = "vertical") -> np.ndarray:
    """Complex response of Sperling's frequency weighting ``B(f)``.

    ``|B(f)|^2 = c^2 (1.911 f^2 + (0.25 f^2)^2) / ((1 - 0.277 f^2)^2 +
    (1.563 f - 0.0368 f^3)^2)``, ``c = 0.588`` vertical, ``1.25 * 0.588`` lateral,
    realised as the stable rational function
    ``B = c (1.3824 p + 0.25 p^2) / (1 + 1.563 p + 0.277 p^2 + 0.0368 p^3)``,
    ``p = j f``, ``1.3824 = sqrt(1.911)``.

    Parameters
    ----------
    f : float or array_like
        Frequencies in Hz.
    direction : {"vertical", "lateral"}
        Also ``"z"`` / ``"y"``.
    """
    num, den = _sperling_poly(direction)
    p = 1j * _as_frequencies(f)
    return np.polyval(num, p) / np.polyval(den, p)


def _wz(a_b_rms: float) -> float:
    # Wz = (A B)^0.3 with A the amplitude in cm/s^2 of a sine; for any signal the
    # amplitude is replaced by sqrt(2) * rms: Wz = (sqrt(2) * 100 * a_B)^0.3 = 4.42 a_B^0.3
    return float((math.sqrt(2.0) * 100.0 * a_b_rms) ** 0.3)


def sperling(signal, fs: float, direction: str = "vertical", settle: float = 0.0) -> float:
    """Sperling's ride index ``Wz`` of an acceleration time history.

    Definition used: ``Wz = (sqrt(2) * 100 * a_B)^0.3 = 4.42 * a_B^0.3`` with
    ``a_B`` the r.m.s. (m/s^2) of the acceleration weighted by Sperling's ``B(f)``
    (:func:`sperling_weighting`). For a sine of amplitude ``A`` (m/s^2) at ``f``
    this is Sperling's ``Wz = (A_cm B(f))^0.3 = (A_cm^3 B^3)^(1/10)`` with
    ``A_cm = 100 A``; for a spectrum it is ``(2 int (100 B)^2 G df)^0.15``, which
    :func:`sperling_psd` computes. The weighting is applied by a bilinear IIR
    filter; ``fs / 2`` must exceed 30 Hz, the upper end of Sperling's band.

    Parameters
    ----------
    signal : array_like
        Vertical or lateral car-body acceleration, m/s^2.
    fs : float
        Sampling rate, Hz.
    direction : {"vertical", "lateral"}
    settle : float
        Seconds discarded at the start (filter start-up).
    """
    d = _direction(direction)
    x = _as_signal(signal, f"signal for Sperling ({d})")
    fs = _check_fs(fs, f"Sperling ({d})")
    if fs / 2.0 <= SPERLING_UPPER_HZ:
        raise DataError(f"sampling rate {fs:g} Hz is too low for Sperling's index: it is "
                        f"defined up to {SPERLING_UPPER_HZ:g} Hz, so fs/2 must exceed that "
                        f"(sample above {2 * SPERLING_UPPER_HZ:g} Hz, better at 200 Hz or more)")
    num, den = _sperling_poly(d)
    tp = 2.0 * math.pi
    # p = s / (2 pi): coefficient of s^k is c_k / (2 pi)^k
    b = num * np.array([tp**-2, tp**-1, 1.0])
    a = den * np.array([tp**-3, tp**-2, tp**-1, 1.0])
    bd, ad = _signal.bilinear(b, a, fs)
    y = _signal.sosfilt(_signal.tf2sos(bd, ad), x)
    return _wz(_rms(_skip(y, fs, settle, f"Sperling ({d})")))


def sperling_psd(f, psd, direction: str = "vertical", band=None) -> float:
    """Sperling's ``Wz`` from a one-sided acceleration PSD (m/s^2)^2/Hz.

    ``Wz = (2 int (100 |B(f)|)^2 G(f) df)^0.15``, trapezoidal rule on the grid;
    the same index as :func:`sperling` (see there). ``band=(0.5, 30)`` restricts
    the integral to Sperling's band if the grid extends beyond it.
    """
    d = _direction(direction)
    what = f"sperling_psd({d})"
    f, g = _as_psd(f, psd, what)
    m = _band_mask(f, band, what)
    b2 = np.abs(sperling_weighting(f[m], d)) ** 2
    return _wz(math.sqrt(_trapezoid(b2 * g[m], f[m])))


# ----------------------------------------------------------------------------
# EN 12299 mean comfort, standard method
# ----------------------------------------------------------------------------
@dataclass(frozen=True)
class MeanComfort:
    """EN 12299 mean comfort, standard method.

    Attributes
    ----------
    nmv : float
        ``N_MV = 6 sqrt(a_XP95^2 + a_YP95^2 + a_ZP95^2)``.
    a95 : tuple of float
        95th percentiles (x Wd, y Wd, z Wb) of the window r.m.s. values, m/s^2.
    rms : numpy.ndarray
        ``(n_windows, 3)`` r.m.s. values of the weighted accelerations per window.
    window : float
        Window length in s (5 s in the standard).
    """

    nmv: float
    a95: tuple[float, float, float]
    rms: np.ndarray
    window: float


def mean_comfort(ax, ay, az, fs: float, window: float = 5.0, settle: float = 0.0) -> MeanComfort:
    """EN 12299 mean comfort ``N_MV`` (standard method) from floor accelerations.

    The longitudinal ``ax`` and lateral ``ay`` accelerations are weighted by Wd,
    the vertical ``az`` by Wb (EN 12299's); each is cut into consecutive,
    non-overlapping ``window``-second blocks (an incomplete last block is dropped),
    the r.m.s. of each block is taken and the 95th percentile of those values over
    the record (:func:`numpy.percentile`, linear interpolation) enters
    ``N_MV = 6 sqrt(a_XP95^2 + a_YP95^2 + a_ZP95^2)``. EN 12299 asks for 5-minute
    records (60 blocks).

    Parameters
    ----------
    ax, ay, az : array_like
        Floor accelerations (m/s^2), equal length, sampled at ``fs``.
    fs : float
        Sampling rate, Hz (fs/2 must exceed 100 Hz, the weightings' f2).
    window : float
        Block length in s (5 s in EN 12299).
    settle : float
        Seconds discarded at the start (filter start-up) before cutting blocks.
    """
    fs = _check_fs(fs, "mean_comfort")
    xs = [_as_signal(v, f"{lab} acceleration for N_MV") for v, lab in
          ((ax, "x"), (ay, "y"), (az, "z"))]
    if len({v.size for v in xs}) != 1:
        raise DataError(f"N_MV needs x, y, z records of equal length, got "
                        f"{[v.size for v in xs]} samples")
    if not (math.isfinite(window) and window > 0):
        raise DataError(f"window must be a time > 0 s, got {window!r}")
    weighted = [apply_weighting(w, v, fs) for w, v in zip(("Wd", "Wd", "Wb"), xs)]
    weighted = [_skip(v, fs, settle, "mean_comfort") for v in weighted]
    n = int(round(window * fs))
    blocks = weighted[0].size // n
    if blocks < 1:
        raise DataError(f"N_MV needs at least one full {window:g}-s block; the record "
                        f"(after settle) is {weighted[0].size / fs:g} s long")
    rms = np.column_stack([np.sqrt(np.mean(v[:blocks * n].reshape(blocks, n) ** 2, axis=1))
                           for v in weighted])
    a95 = np.percentile(rms, 95.0, axis=0)
    return MeanComfort(float(6.0 * np.sqrt(np.sum(a95**2))),
                       (float(a95[0]), float(a95[1]), float(a95[2])), rms, float(window))


def nmv(ax, ay, az, fs: float, window: float = 5.0, settle: float = 0.0) -> float:
    """EN 12299 ``N_MV`` as a number; see :func:`mean_comfort`."""
    return mean_comfort(ax, ay, az, fs, window, settle).nmv


# ----------------------------------------------------------------------------
# running safety: Y/Q, Delta Q / Q, Nadal
# ----------------------------------------------------------------------------
def _as_forces(x, what: str) -> np.ndarray:
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DataError(f"{what} must be an array of forces in N: {exc}") from None
    if arr.size == 0:
        raise DataError(f"{what} is empty")
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise DataError(f"{what} has a non-finite value at index {idx}")
    return arr


def y_over_q(Y, Q) -> np.ndarray:
    """Derailment quotient ``Y/Q`` of wheel forces, sample by sample.

    Parameters
    ----------
    Y, Q : array_like
        Lateral (``Y``) and vertical (``Q``, > 0) wheel-rail forces in N, same
        shape (e.g. time x wheels).

    Raises
    ------
    DataError
        Shapes differ, non-finite values, or ``Q <= 0`` somewhere (the wheel is
        unloaded there and ``Y/Q`` is undefined; look at :func:`wheel_unloading`).
    """
    y = _as_forces(Y, "Y (lateral wheel force)")
    q = _as_forces(Q, "Q (vertical wheel force)")
    if y.shape != q.shape:
        raise DataError(f"Y and Q must have the same shape, got {y.shape} and {q.shape}")
    if np.any(q <= 0):
        idx = tuple(int(i) for i in np.argwhere(q <= 0)[0])
        raise DataError(f"Q <= 0 at index {idx} (Q = {q[idx]:g} N): the wheel is unloaded "
                        f"and Y/Q is undefined there")
    return y / q


def wheel_unloading(Q, Q0=None) -> np.ndarray:
    """Wheel unloading ``Delta Q / Q0 = (Q0 - Q) / Q0``.

    Parameters
    ----------
    Q : array_like
        Vertical wheel force history in N (time along axis 0).
    Q0 : float or array_like, optional
        Static wheel load(s) in N (> 0). Default: the mean of ``Q`` along axis 0,
        a stand-in for the static load on level, straight track.
    """
    q = _as_forces(Q, "Q (vertical wheel force)")
    q0 = np.mean(q, axis=0) if Q0 is None else _as_forces(Q0, "Q0 (static wheel load)")
    if np.any(q0 <= 0):
        raise DataError(f"static wheel load Q0 must be > 0 N, got {np.asarray(q0).tolist()}")
    try:
        return (q0 - q) / q0
    except ValueError as exc:
        raise DataError(f"Q0 of shape {np.shape(q0)} does not fit Q of shape {q.shape}: "
                        f"{exc}") from None


def nadal(flange_angle_deg, mu):
    """Nadal's limit of the derailment quotient Y/Q.

    ``(Y/Q)_lim = (tan(gamma) - mu) / (1 + mu tan(gamma))`` with ``gamma`` the
    flange contact angle and ``mu`` the wheel-rail friction coefficient at the
    flange.

    Parameters
    ----------
    flange_angle_deg : float or array_like
        Flange angle in degrees, 0 < gamma < 90.
    mu : float or array_like
        Friction coefficient, >= 0.

    Returns
    -------
    float or numpy.ndarray
        The limit (e.g. 1.34 for 70 deg and mu = 0.3).
    """
    g = np.asarray(flange_angle_deg, dtype=float)
    m = np.asarray(mu, dtype=float)
    if not np.all(np.isfinite(g)) or np.any((g <= 0) | (g >= 90)):
        raise ModelError(f"flange angle must be in (0, 90) degrees, got {g.tolist()}")
    if not np.all(np.isfinite(m)) or np.any(m < 0):
        raise ModelError(f"friction coefficient mu must be finite and >= 0, got {m.tolist()}")
    t = np.tan(np.radians(g))
    out = (t - m) / (1.0 + m * t)
    return float(out) if out.ndim == 0 else out
