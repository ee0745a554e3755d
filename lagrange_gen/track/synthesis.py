"""Synthesis of stationary random profiles from a spectrum (FFT or sum of harmonics)."""
from __future__ import annotations

import math
from typing import Optional, Tuple

import numpy as np
from scipy.fft import irfft, next_fast_len

from lagrange_gen.track._validation import TWO_PI, ArrayLike, Band, SeedLike, _as_1d, _finite_scalar, _nonnegative, _positive, TrackError, _rng
from lagrange_gen.track.profiles import GridProfile, HarmonicProfile, Profile
from lagrange_gen.track.spectra import TrackPSD, _resolve_band, track_psd

_MAX_GRID = 1 << 27  # 134 M nodes: beyond this the FFT grid is refused


def _synthesis_band(psd: TrackPSD, band, max_wavenumber: Optional[float]) -> Band:
    lo, hi = _resolve_band(band, psd)
    if max_wavenumber is not None and hi > max_wavenumber:
        hi = max_wavenumber
        if not hi > lo:
            raise TrackError(
                f"band: Omega_max is limited to {max_wavenumber:.4g} rad/m by the sampling, "
                f"which is below Omega_min = {lo:.4g} rad/m; sample more finely or lower the band"
            )
    return lo, hi


def _check_method(method: str) -> str:
    m = str(method).strip().lower()
    if m in ("fft", "ifft"):
        return "fft"
    if m in ("harmonics", "sum", "sum-of-harmonics", "sum_of_harmonics", "harmonic"):
        return "harmonics"
    raise TrackError(f"method must be 'fft' or 'harmonics', got {method!r}")


def _check_amplitudes(amplitudes: str) -> str:
    a = str(amplitudes).strip().lower()
    if a not in ("fixed", "rayleigh"):
        raise TrackError(f"amplitudes must be 'fixed' or 'rayleigh', got {amplitudes!r}")
    return a


def _fft_spectrum(psd, n, dx, lo, hi, rng, amplitudes, sigma):
    """Half-spectrum X (irfft convention) of a random-phase realisation on n nodes."""
    d_om = TWO_PI / (n * dx)
    k = np.arange(n // 2 + 1)
    om = k * d_om
    use = (k > 0) & (2 * k < n) & (om >= lo) & (om <= hi)
    S = np.zeros(om.size)
    S[use] = psd(om[use])
    if not np.all(np.isfinite(S)):
        raise TrackError(f"psd: the {psd.name} spectrum is not finite in the band ({lo:.4g}, {hi:.4g}) rad/m")
    if np.any(S < 0):
        raise TrackError(f"psd: the {psd.name} spectrum is negative somewhere in the band")
    amp = np.sqrt(2.0 * S * d_om)
    var = 0.5 * float(np.sum(amp**2))
    if not var > 0.0:
        raise TrackError(
            f"band: no harmonic of the grid (spacing {d_om:.4g} rad/m up to {om[-1]:.4g} rad/m) "
            f"falls inside ({lo:.4g}, {hi:.4g}) rad/m with nonzero {psd.name} spectrum"
        )
    if sigma is not None:
        amp *= sigma / math.sqrt(var)
    phase = rng.uniform(0.0, TWO_PI, size=om.size)
    coef = amp * np.exp(1j * phase)
    if amplitudes == "rayleigh":
        coef *= np.sqrt(rng.exponential(1.0, size=om.size))
    coef *= 0.5 * n
    coef[~use] = 0.0
    return coef


def _fft_grid_length(span: float, dx: float, lo: float, hi: float) -> int:
    """Grid size: covers the span and resolves the lower band edge (dOmega <= lo / 8)."""
    if lo > 0:
        length = max(span + dx, 8.0 * TWO_PI / lo)
    else:
        length = max(span + dx, 1024.0 * TWO_PI / hi)
    n = next_fast_len(int(math.ceil(length / dx)) + 1)
    if n > _MAX_GRID:
        raise TrackError(
            f"dx: an FFT grid of {n} nodes would be needed (span {span:.4g} m, spacing {dx:.4g} m, "
            f"lowest wavenumber {lo:.4g} rad/m); increase dx, raise band[0] or use method='harmonics'"
        )
    return n


def random_profile(psd, x_range: Tuple[float, float], *, sigma: Optional[float] = None,
                   seed: SeedLike = None, method: str = "fft", band: Optional[Band] = None,
                   dx: Optional[float] = None, n_harmonics: int = 2000,
                   amplitudes: str = "fixed",
                   max_wavenumber: Optional[float] = None) -> Profile:
    """Synthesise one realisation of a stationary random profile as a callable :class:`Profile`.

    The profile is a sum of harmonics with random phases ``phi_k ~ U(0, 2 pi)``::

        z(x) = sum_k a_k cos(Omega_k x + phi_k),   a_k = sqrt(2 S(Omega_k) dOmega_k),

    so that ``var z = sum_k a_k^2 / 2 ~ integral_band S dOmega`` (one-sided PSD).

    * ``method='fft'`` (default): ``Omega_k = k dOmega`` on a uniform grid of
      spacing ``dx`` and length ``n dx >= span`` (and ``>= 8 * 2 pi / Omega_min``
      so the lower band edge is resolved), summed by one inverse real FFT:
      ``O(n log n)``, suited to 10^6+ samples.  Returns a :class:`GridProfile`.
    * ``method='harmonics'``: ``n_harmonics`` wavenumbers, one per equal bin of
      the band, placed at a uniformly random point of its bin (which avoids the
      periodicity of an equally spaced comb).  Exact at any ``x``; cost
      ``O(len(x) * n_harmonics)``.  Returns a :class:`HarmonicProfile`.

    Parameters
    ----------
    psd : TrackPSD, str or callable
        Target one-sided spectrum (m^2/(rad/m)), see :func:`track_psd`.
    x_range : (float, float)
        Track interval (m) the profile must cover (the FFT profile is periodic
        outside it; the harmonic one is defined everywhere).
    sigma : float, optional
        Standard deviation (m).  If given, the amplitudes are scaled so that
        ``sum a_k^2 / 2 = sigma^2`` (the spectrum shape is kept, its level is
        changed).  For ``method='fft'`` with fixed amplitudes this is the exact
        variance over one period of the grid.
    seed : None, int, SeedSequence or Generator
        Source of randomness; an int or SeedSequence makes the result
        reproducible, a Generator is drawn from (and advanced).
    band : (float, float), optional
        Wavenumber band (rad/m); default ``psd.default_band``.
    dx : float, optional
        FFT grid spacing (m); default ``(2 pi / Omega_max) / 16``, i.e. 16 nodes
        per shortest wavelength (the linear interpolation error is then < 2 %
        at the shortest wavelength).  ``Omega_max`` is lowered to the Nyquist
        wavenumber ``pi / dx`` if needed.
    n_harmonics : int, default 2000
        Number of harmonics for ``method='harmonics'``.
    amplitudes : {'fixed', 'rayleigh'}
        'fixed' (default): deterministic amplitudes, random phases (the usual
        random-phase method; std exact).  'rayleigh': amplitudes also random
        (Rayleigh distributed, a Gaussian process; std random around sigma).
    max_wavenumber : float, optional
        Additional upper limit on ``Omega`` (rad/m), e.g. the Nyquist
        wavenumber of a time sampling.

    Returns
    -------
    Profile
    """
    spec = track_psd(psd)
    method = _check_method(method)
    amplitudes = _check_amplitudes(amplitudes)
    try:
        x_lo, x_hi = x_range
    except (TypeError, ValueError):
        raise TrackError(f"x_range must be a pair (x_min, x_max) in m, got {x_range!r}") from None
    x_lo = _finite_scalar("x_range[0]", x_lo)
    x_hi = _finite_scalar("x_range[1]", x_hi)
    if x_hi < x_lo:
        raise TrackError(f"x_range must satisfy x_min <= x_max, got ({x_lo!r}, {x_hi!r})")
    if sigma is not None:
        sigma = _nonnegative("sigma", sigma, "m")
    lo, hi = _synthesis_band(spec, band, max_wavenumber)
    rng = _rng(seed)

    if method == "harmonics":
        if isinstance(n_harmonics, bool) or not isinstance(n_harmonics, (int, np.integer)) or n_harmonics < 1:
            raise TrackError(f"n_harmonics must be a positive integer, got {n_harmonics!r}")
        nh = int(n_harmonics)
        width = (hi - lo) / nh
        om = lo + width * (np.arange(nh) + rng.uniform(1e-9, 1.0, size=nh))
        S = spec(om)
        if not np.all(np.isfinite(S)) or np.any(S < 0):
            raise TrackError(f"psd: the {spec.name} spectrum is not finite and >= 0 in the band")
        amp = np.sqrt(2.0 * S * width)
        var = 0.5 * float(np.sum(amp**2))
        if not var > 0.0:
            raise TrackError(f"band: the {spec.name} spectrum is zero in ({lo:.4g}, {hi:.4g}) rad/m")
        if sigma is not None:
            amp *= sigma / math.sqrt(var)
        phase = rng.uniform(0.0, TWO_PI, size=nh)
        if amplitudes == "rayleigh":
            amp = amp * np.sqrt(rng.exponential(1.0, size=nh))
        return HarmonicProfile(amp, om, phase)

    if dx is None:
        dx = TWO_PI / hi / 16.0
    else:
        dx = _positive("dx", dx, "m")
        nyq = math.pi / dx
        if hi >= nyq:
            hi = nyq * (1.0 - 1e-9)
            if not hi > lo:
                raise TrackError(f"dx: the Nyquist wavenumber pi/dx = {nyq:.4g} rad/m is below band[0]")
    n = _fft_grid_length(x_hi - x_lo, dx, lo, hi)
    coef = _fft_spectrum(spec, n, dx, lo, hi, rng, amplitudes, sigma)
    return GridProfile(x_lo, dx, coef, n)


def random_irregularity(x: ArrayLike, psd, sigma: Optional[float] = None, seed: SeedLike = None,
                        *, method: str = "fft", band: Optional[Band] = None,
                        dx: Optional[float] = None, n_harmonics: int = 2000,
                        amplitudes: str = "fixed") -> np.ndarray:
    """Stationary random irregularity with one-sided spectrum ``psd``, sampled at ``x`` (m).

    See :func:`random_profile` for the synthesis.  When ``x`` is uniformly
    spaced and increasing (and ``dx`` is not given) the FFT grid is ``x``
    itself (extended if a longer period is needed to resolve the lower band
    edge), so the samples are exact and no interpolation occurs; the upper band
    edge is then limited to the Nyquist wavenumber ``pi / (x[1] - x[0])``.

    Parameters
    ----------
    x : array_like
        1-D track coordinates (m).
    psd : TrackPSD, str or callable
        Target spectrum (see :func:`track_psd`), m^2/(rad/m) vs rad/m.
    sigma : float, optional
        Target standard deviation (m); the paper uses 0.5-2 mm.
    seed : None, int, SeedSequence or Generator
        Randomness; pass an int for reproducible results.
    method, band, dx, n_harmonics, amplitudes
        See :func:`random_profile`.

    Returns
    -------
    numpy.ndarray
        ``z(x)`` (m), same length as ``x``.

    Examples
    --------
    >>> x = np.arange(0.0, 2000.0, 0.05)
    >>> z = random_irregularity(x, fra_psd(4), sigma=1e-3, seed=1)
    """
    xs = _as_1d("x", x)
    method = _check_method(method)
    spec = track_psd(psd)
    if method == "fft" and dx is None and xs.size >= 2:
        step = np.diff(xs)
        h = float(step[0])
        if h > 0 and np.allclose(step, h, rtol=1e-9, atol=0.0):
            amplitudes = _check_amplitudes(amplitudes)
            if sigma is not None:
                sigma = _nonnegative("sigma", sigma, "m")
            lo, hi = _synthesis_band(spec, band, math.pi / h * (1.0 - 1e-9))
            n = max(xs.size, _fft_grid_length(xs[-1] - xs[0], h, lo, hi))
            coef = _fft_spectrum(spec, n, h, lo, hi, _rng(seed), amplitudes, sigma)
            return irfft(coef, n)[: xs.size].copy()
    prof = random_profile(spec, (float(xs.min()), float(xs.max())), sigma=sigma, seed=seed,
                          method=method, band=band, dx=dx, n_harmonics=n_harmonics,
                          amplitudes=amplitudes)
    return prof(xs)
