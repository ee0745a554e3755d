"""Spatial power spectral densities of track irregularities (paper, FRA, German)."""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Callable, Iterable, Mapping, Optional, Tuple

import numpy as np
from scipy import integrate

from lagrange_gen.track._validation import TWO_PI, ArrayLike, Band, TrackError, _nonnegative, _positive

_PSD_DIR_ALIASES = {
    "vertical": "vertical", "z": "vertical", "v": "vertical", "profile": "vertical",
    "alignment": "alignment", "y": "alignment", "lateral": "alignment",
    "horizontal": "alignment", "a": "alignment",
    "crosslevel": "crosslevel", "cross-level": "crosslevel", "cross_level": "crosslevel",
    "c": "crosslevel",
    "gauge": "gauge", "g": "gauge",
}


def _resolve_band(band, psd: "TrackPSD", name: str = "band") -> Band:
    if band is None:
        band = psd.default_band
    try:
        lo, hi = band
    except (TypeError, ValueError):
        raise TrackError(f"{name} must be a pair (Omega_min, Omega_max) in rad/m, got {band!r}") from None
    lo = _nonnegative(f"{name}[0] (Omega_min)", lo, "rad/m")
    hi = _positive(f"{name}[1] (Omega_max)", hi, "rad/m")
    if not hi > lo:
        raise TrackError(f"{name} must satisfy Omega_min < Omega_max, got ({lo!r}, {hi!r}) rad/m")
    if lo == 0.0 and not psd.finite_at_zero:
        raise TrackError(
            f"{name}: the {psd.name} spectrum diverges at Omega = 0 (infinite variance); "
            "give a lower limit Omega_min > 0 rad/m"
        )
    return lo, hi


def _norm_psd_dir(value, allowed: Iterable[str], name: str = "direction") -> str:
    key = str(value).strip().lower()
    canon = _PSD_DIR_ALIASES.get(key)
    allowed = tuple(allowed)
    if canon is None or canon not in allowed:
        raise TrackError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")
    return canon


def wavelength_band(min_wavelength: float, max_wavelength: float) -> Band:
    """Wavenumber band (rad/m) covering wavelengths ``[min_wavelength, max_wavelength]`` (m).

    ``Omega = 2 pi / L``, so the band is ``(2 pi / max_wavelength, 2 pi / min_wavelength)``.
    """
    lmin = _positive("min_wavelength", min_wavelength, "m")
    lmax = _positive("max_wavelength", max_wavelength, "m")
    if not lmax > lmin:
        raise TrackError(f"max_wavelength must exceed min_wavelength, got {lmin!r} and {lmax!r} m")
    return TWO_PI / lmax, TWO_PI / lmin


def frequency_band(max_frequency: float, speed: float, min_frequency: float = 0.0) -> Band:
    """Wavenumber band (rad/m) seen as temporal frequencies ``[f_min, f_max]`` (Hz) at speed ``C``.

    A wavenumber ``Omega`` (rad/m) passed at speed ``C`` (m/s) is a circular
    frequency ``omega = C Omega`` (rad/s), i.e. ``f = C Omega / (2 pi)`` Hz.  The
    paper's random inputs cover 0-100 Hz: ``frequency_band(100.0, C)``.
    """
    fmax = _positive("max_frequency", max_frequency, "Hz")
    fmin = _nonnegative("min_frequency", min_frequency, "Hz")
    c = _positive("speed", speed, "m/s")
    if not fmax > fmin:
        raise TrackError(f"max_frequency must exceed min_frequency, got {fmin!r} and {fmax!r} Hz")
    return TWO_PI * fmin / c, TWO_PI * fmax / c


# --------------------------------------------------------------------------
# spectra
# --------------------------------------------------------------------------
class TrackPSD:
    """One-sided spatial power spectral density of a track irregularity.

    ``S(Omega)`` with the spatial circular frequency (wavenumber) ``Omega`` in
    rad/m (``Omega = 2 pi / wavelength``) and ``S`` in m^2/(rad/m) (rad^2/(rad/m)
    for the German cross-level angle).  One-sided means

    .. math:: \\sigma^2 = \\int_0^\\infty S(\\Omega)\\, d\\Omega .

    Seen from a vehicle running at constant speed ``C`` the same irregularity
    has the temporal one-sided PSD ``S_t(omega) = S(omega / C) / C`` in
    m^2/(rad/s) (see :meth:`temporal`).

    Subclasses implement :meth:`_evaluate`; instances are callables.

    Attributes
    ----------
    name : str
        Human-readable name, used in messages.
    default_band : tuple of float
        Wavenumber band (rad/m) used for synthesis and :meth:`variance` when
        none is given.
    finite_at_zero : bool
        False when ``S`` diverges at ``Omega = 0`` (FRA spectra); a band with a
        zero lower limit is then rejected.
    """

    name: str = "track"
    default_band: Band = wavelength_band(1.0, 100.0)
    finite_at_zero: bool = True

    def _evaluate(self, omega: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def __call__(self, omega: ArrayLike) -> np.ndarray:
        """Evaluate ``S(Omega)`` (m^2/(rad/m)) at wavenumbers ``omega`` >= 0 (rad/m)."""
        om = np.asarray(omega, dtype=float)
        if np.any(np.isnan(om)) or np.any(om < 0.0):
            raise TrackError("omega must be >= 0 rad/m (the spectrum is one-sided)")
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            out = np.asarray(self._evaluate(om), dtype=float)
        return out[()] if out.ndim == 0 else out

    def temporal(self, omega_t: ArrayLike, speed: float) -> np.ndarray:
        """Temporal one-sided PSD ``S_t(omega) = S(omega / C) / C`` in m^2/(rad/s).

        Parameters
        ----------
        omega_t : array_like
            Circular frequency (rad/s), >= 0.
        speed : float
            Vehicle speed ``C`` (m/s), > 0.
        """
        c = _positive("speed", speed, "m/s")
        return self(np.asarray(omega_t, dtype=float) / c) / c

    def variance(self, band: Optional[Band] = None) -> float:
        """Variance ``integral S dOmega`` (m^2) over ``band`` (rad/m; default :attr:`default_band`).

        The upper limit may be ``numpy.inf`` for spectra that decay fast enough.
        """
        if band is not None and np.isinf(band[1]):
            lo = _nonnegative("band[0] (Omega_min)", band[0], "rad/m")
            if lo == 0.0 and not self.finite_at_zero:
                raise TrackError(f"band: the {self.name} spectrum diverges at Omega = 0")
            hi = math.inf
        else:
            lo, hi = _resolve_band(band, self)
        return self._integrate(lo, hi)

    def _integrate(self, lo: float, hi: float) -> float:
        def f_log(u):
            w = math.exp(u)
            return float(self(w)) * w

        total = 0.0
        split = 1e-3
        if lo < split:
            top = min(hi, split)
            total += integrate.quad(lambda w: float(self(w)), lo, top, limit=200)[0]
            lo = top
        if hi > lo:
            if math.isinf(hi):
                total += integrate.quad(f_log, math.log(lo), math.inf, limit=400)[0]
            else:
                total += integrate.quad(f_log, math.log(lo), math.log(hi), limit=400)[0]
        return total

    def std(self, band: Optional[Band] = None) -> float:
        """Standard deviation ``sqrt(variance(band))`` (m)."""
        return math.sqrt(self.variance(band))

    def scaled(self, factor: float) -> "ScaledPSD":
        """This spectrum multiplied by ``factor`` (>= 0); the std scales by ``sqrt(factor)``."""
        return ScaledPSD(self, _nonnegative("factor", factor))

    def scaled_to(self, sigma: float, band: Optional[Band] = None) -> "ScaledPSD":
        """This spectrum rescaled so that its std over ``band`` equals ``sigma`` (m)."""
        sigma = _nonnegative("sigma", sigma, "m")
        var = self.variance(band)
        if not var > 0.0:
            raise TrackError(f"sigma: the {self.name} spectrum has zero variance in the band")
        return ScaledPSD(self, sigma**2 / var)

    def __repr__(self) -> str:  # dataclasses override this
        return f"<{type(self).__name__} {self.name}>"


@dataclass(frozen=True, repr=True)
class PaperPSD(TrackPSD):
    """Spectrum of the random irregularities of Malik et al. (first-order filtered white noise).

    The paper (its text is garbled) gives the spectral density of an
    irregularity as a white noise of intensity ``N0`` shaped by a first-order
    circuit, decreasing with frequency:

    .. math:: S_\\eta(\\omega) = \\frac{N_0 \\tilde D}{1 + \\chi\\, \\omega^2}

    (``omega`` temporal, rad/s; ``chi`` in s^2).  Written for the track
    coordinate (``omega = C Omega``, ``S(Omega) = C S_eta(C Omega)``) it is a
    Lorentzian in the wavenumber,

    .. math:: S(\\Omega) = \\frac{S_0}{1 + (\\Omega / \\Omega_c)^2},
              \\qquad \\Omega_c = \\frac{1}{C\\sqrt{\\chi}},\\quad S_0 = C N_0 \\tilde D,

    whose correlation function is ``sigma^2 exp(-Omega_c |dx|)`` and whose
    total variance is ``sigma^2 = S0 Omega_c pi / 2``.  The paper gives neither
    ``N0``, ``D~`` nor ``chi``: the level is fixed through the standard
    deviation (0.5-2 mm in the paper) and the corner is an assumption (default
    ``Omega_c = 0.8246 rad/m``, the corner shared by the FRA and German
    spectra).  See :meth:`from_temporal` to reproduce a time-domain setting.

    Parameters
    ----------
    s0 : float
        Low-wavenumber level ``S0`` (m^2/(rad/m)).
    corner : float
        Corner wavenumber ``Omega_c`` (rad/m).
    """

    s0: float = 2.0 * (1e-3) ** 2 / (math.pi * 0.8246)
    corner: float = 0.8246
    name: str = field(default="paper (Lorentzian)", init=False, repr=False, compare=False)
    default_band: Band = field(default=(0.0, TWO_PI / 1.0), init=False, repr=False, compare=False)
    finite_at_zero: bool = field(default=True, init=False, repr=False, compare=False)

    def __post_init__(self):
        _nonnegative("s0", self.s0, "m^2/(rad/m)")
        _positive("corner", self.corner, "rad/m")

    @classmethod
    def from_sigma(cls, sigma: float, corner: float = 0.8246) -> "PaperPSD":
        """Lorentzian whose *total* (0..inf) standard deviation is ``sigma`` (m)."""
        sigma = _nonnegative("sigma", sigma, "m")
        corner = _positive("corner", corner, "rad/m")
        return cls(s0=2.0 * sigma**2 / (math.pi * corner), corner=corner)

    @classmethod
    def from_temporal(cls, n0: float, chi: float, speed: float, gain: float = 1.0) -> "PaperPSD":
        """Spatial spectrum equivalent to the paper's ``N0 D~ / (1 + chi omega^2)`` at speed ``C``.

        Parameters
        ----------
        n0 : float
            White-noise intensity ``N0`` (m^2 s/rad, one-sided).
        chi : float
            Shaping-circuit constant ``chi`` (s^2), > 0.
        speed : float
            Vehicle speed ``C`` (m/s) at which the temporal spectrum applies.
        gain : float
            Circuit gain ``D~`` (dimensionless), default 1.
        """
        n0 = _nonnegative("n0", n0)
        chi = _positive("chi", chi, "s^2")
        c = _positive("speed", speed, "m/s")
        gain = _nonnegative("gain", gain)
        return cls(s0=c * n0 * gain, corner=1.0 / (c * math.sqrt(chi)))

    def temporal_parameters(self, speed: float) -> Tuple[float, float]:
        """``(N0 D~, chi)`` of the paper's temporal form at speed ``C`` (m/s)."""
        c = _positive("speed", speed, "m/s")
        return self.s0 / c, 1.0 / (c * self.corner) ** 2

    @property
    def sigma(self) -> float:
        """Total (0..inf) standard deviation ``sqrt(S0 Omega_c pi / 2)`` (m)."""
        return math.sqrt(self.s0 * self.corner * math.pi / 2.0)

    def _evaluate(self, omega):
        return self.s0 / (1.0 + (omega / self.corner) ** 2)

    def _integrate(self, lo, hi):
        up = math.pi / 2.0 if math.isinf(hi) else math.atan(hi / self.corner)
        return self.s0 * self.corner * (up - math.atan(lo / self.corner))


#: FRA six-class parameters (Hamid & Yang 1981 / Garg & Dukkipati 1984 tables),
#: converted to SI: ``A_v``, ``A_a`` in m^2 rad/m (tabulated in cm^2 rad/m, x 1e-4),
#: ``Omega_c``, ``Omega_s`` in rad/m.  ``k = 0.25``.
FRA_PARAMETERS: Mapping[int, Mapping[str, float]] = {
    1: {"A_v": 1.2107e-4, "A_a": 3.3634e-4, "Omega_s": 0.6046, "Omega_c": 0.8245},
    2: {"A_v": 1.0181e-4, "A_a": 1.2107e-4, "Omega_s": 0.9308, "Omega_c": 0.8245},
    3: {"A_v": 0.6816e-4, "A_a": 0.4128e-4, "Omega_s": 0.8520, "Omega_c": 0.8245},
    4: {"A_v": 0.5376e-4, "A_a": 0.3027e-4, "Omega_s": 1.1312, "Omega_c": 0.8245},
    5: {"A_v": 0.2095e-4, "A_a": 0.0762e-4, "Omega_s": 0.8209, "Omega_c": 0.8245},
    6: {"A_v": 0.0339e-4, "A_a": 0.0339e-4, "Omega_s": 0.4380, "Omega_c": 0.8245},
}

#: German (DB / ERRI B176) spectra, SI: ``A_v``, ``A_a``, ``A_g`` in m^2 rad/m,
#: ``Omega_c``, ``Omega_r``, ``Omega_s`` in rad/m; ``b`` = half distance between
#: the rails' contact points (m) used for the cross-level angle.
GERMAN_PARAMETERS: Mapping[str, Mapping[str, float]] = {
    "low": {"A_v": 4.032e-7, "A_a": 2.119e-7, "A_g": 5.32e-8,
            "Omega_c": 0.8246, "Omega_r": 0.0206, "Omega_s": 0.4380, "b": 0.75},
    "high": {"A_v": 1.080e-6, "A_a": 6.125e-7, "A_g": 1.032e-7,
             "Omega_c": 0.8246, "Omega_r": 0.0206, "Omega_s": 0.4380, "b": 0.75},
}


@dataclass(frozen=True, repr=True)
class FRAPSD(TrackPSD):
    """FRA (US Federal Railroad Administration) track spectrum of class 1-6.

    With ``k = 0.25`` and the class parameters of :data:`FRA_PARAMETERS`
    (SI units: ``A`` in m^2 rad/m, ``Omega`` in rad/m, ``S`` in m^2/(rad/m)):

    * vertical profile:  ``S_v = k A_v Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2))``
    * alignment:         ``S_a = k A_a Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2))``
    * cross-level / gauge (height / gauge difference, m):
      ``S_c = S_g = 4 k A_v Omega_c^2 / ((Omega^2 + Omega_c^2)(Omega^2 + Omega_s^2))``

    The literature tabulates ``A`` in cm^2 rad/m and ``S`` in cm^2/(rad/m); the
    values here are multiplied by 1e-4.  A higher class is a smoother track.
    The vertical and alignment spectra diverge as ``1/Omega^2`` at
    ``Omega -> 0``; the default band is the stated validity range of the FRA
    spectra, wavelengths 1.524-304.8 m (5-1000 ft).

    Parameters
    ----------
    track_class : int
        FRA track class, 1 (worst) ... 6 (best).
    direction : {'vertical', 'alignment', 'crosslevel', 'gauge'}
    k : float
        Safety factor, 0.25 by default (the usual choice); 1.0 gives the
        unreduced spectrum.
    """

    track_class: int = 4
    direction: str = "vertical"
    k: float = 0.25
    name: str = field(default="", init=False, repr=False, compare=False)
    default_band: Band = field(default=wavelength_band(1.524, 304.8), init=False, repr=False,
                               compare=False)
    finite_at_zero: bool = field(default=False, init=False, repr=False, compare=False)

    def __post_init__(self):
        tc = self.track_class
        if isinstance(tc, bool) or not isinstance(tc, (int, np.integer)) or int(tc) not in FRA_PARAMETERS:
            raise TrackError(f"track_class must be an FRA track class 1..6, got {tc!r}")
        object.__setattr__(self, "track_class", int(tc))
        d = _norm_psd_dir(self.direction, ("vertical", "alignment", "crosslevel", "gauge"))
        object.__setattr__(self, "direction", d)
        _positive("k", self.k)
        object.__setattr__(self, "finite_at_zero", d in ("crosslevel", "gauge"))
        if not self.name:
            object.__setattr__(self, "name", f"FRA class {self.track_class} {d}")

    @property
    def parameters(self) -> Mapping[str, float]:
        """``A_v``, ``A_a`` (m^2 rad/m), ``Omega_s``, ``Omega_c`` (rad/m) of this class."""
        return FRA_PARAMETERS[self.track_class]

    def _evaluate(self, omega):
        p = self.parameters
        oc2 = p["Omega_c"] ** 2
        w2 = omega**2
        if self.direction == "vertical":
            return self.k * p["A_v"] * oc2 / (w2 * (w2 + oc2))
        if self.direction == "alignment":
            return self.k * p["A_a"] * oc2 / (w2 * (w2 + oc2))
        return 4.0 * self.k * p["A_v"] * oc2 / ((w2 + oc2) * (w2 + p["Omega_s"] ** 2))


@dataclass(frozen=True, repr=True)
class GermanPSD(TrackPSD):
    """German (DB / ERRI) track spectrum, low or high disturbance level.

    With the parameters of :data:`GERMAN_PARAMETERS` (SI: ``A`` in m^2 rad/m,
    ``Omega`` in rad/m, ``S`` in m^2/(rad/m)):

    * vertical:  ``S_v = A_v Omega_c^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2))``
    * alignment: ``S_a = A_a Omega_c^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2))``
    * cross-level angle (rad^2/(rad/m)):
      ``S_c = (A_v / b^2) Omega_c^2 Omega^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2)(Omega^2 + Omega_s^2))``
    * gauge: ``S_g = A_g Omega_c^2 Omega^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2)(Omega^2 + Omega_s^2))``

    The default band (wavelengths 1-100 m) is a convention of this module.

    Parameters
    ----------
    level : {'low', 'high'}
        Disturbance level ('low' = good track, used for high-speed lines).
    direction : {'vertical', 'alignment', 'crosslevel', 'gauge'}
    """

    level: str = "low"
    direction: str = "vertical"
    name: str = field(default="", init=False, repr=False, compare=False)
    default_band: Band = field(default=wavelength_band(1.0, 100.0), init=False, repr=False,
                               compare=False)
    finite_at_zero: bool = field(default=True, init=False, repr=False, compare=False)

    def __post_init__(self):
        lv = str(self.level).strip().lower()
        if lv not in GERMAN_PARAMETERS:
            raise TrackError(f"level must be 'low' or 'high' (German disturbance level), got {self.level!r}")
        object.__setattr__(self, "level", lv)
        d = _norm_psd_dir(self.direction, ("vertical", "alignment", "crosslevel", "gauge"))
        object.__setattr__(self, "direction", d)
        if not self.name:
            object.__setattr__(self, "name", f"German {lv} disturbance {d}")

    @property
    def parameters(self) -> Mapping[str, float]:
        """The level's parameters (see :data:`GERMAN_PARAMETERS`)."""
        return GERMAN_PARAMETERS[self.level]

    def _evaluate(self, omega):
        p = self.parameters
        w2 = omega**2
        oc2 = p["Omega_c"] ** 2
        base = oc2 / ((w2 + p["Omega_r"] ** 2) * (w2 + oc2))
        if self.direction == "vertical":
            return p["A_v"] * base
        if self.direction == "alignment":
            return p["A_a"] * base
        shaped = base * w2 / (w2 + p["Omega_s"] ** 2)
        if self.direction == "crosslevel":
            return p["A_v"] / p["b"] ** 2 * shaped
        return p["A_g"] * shaped


@dataclass(frozen=True, repr=True)
class ScaledPSD(TrackPSD):
    """``factor * base(Omega)``; band and zero-behaviour are those of ``base``."""

    base: TrackPSD = None  # type: ignore[assignment]
    factor: float = 1.0
    name: str = field(default="", init=False, repr=False, compare=False)

    def __post_init__(self):
        if not isinstance(self.base, TrackPSD):
            raise TrackError(f"base must be a TrackPSD, got {self.base!r}")
        _nonnegative("factor", self.factor)
        if not self.name:
            object.__setattr__(self, "name", f"{self.factor:.4g} x {self.base.name}")

    @property
    def default_band(self) -> Band:  # type: ignore[override]
        return self.base.default_band

    @property
    def finite_at_zero(self) -> bool:  # type: ignore[override]
        return self.base.finite_at_zero

    def _evaluate(self, omega):
        return self.factor * self.base._evaluate(omega)


class CallablePSD(TrackPSD):
    """A user function ``S(Omega)`` (rad/m -> m^2/(rad/m)) wrapped as a :class:`TrackPSD`."""

    def __init__(self, func: Callable[[np.ndarray], np.ndarray], name: str = "custom",
                 default_band: Band = wavelength_band(1.0, 100.0), finite_at_zero: bool = True):
        if not callable(func):
            raise TrackError(f"func must be callable, got {func!r}")
        self.func = func
        self.name = name
        self.finite_at_zero = bool(finite_at_zero)
        self.default_band = _resolve_band(default_band, self, "default_band")

    def _evaluate(self, omega):
        out = np.asarray(self.func(omega), dtype=float)
        return np.broadcast_to(out, np.shape(omega)).astype(float)


def paper_psd(sigma: float = 1e-3, corner: float = 0.8246) -> PaperPSD:
    """The paper's spectrum (:class:`PaperPSD`) with total std ``sigma`` (m, default 1 mm)."""
    return PaperPSD.from_sigma(sigma, corner)


def fra_psd(track_class: int, direction: str = "vertical", k: float = 0.25) -> FRAPSD:
    """FRA spectrum of ``track_class`` 1-6 in ``direction`` (see :class:`FRAPSD`)."""
    return FRAPSD(track_class=track_class, direction=direction, k=k)


def german_psd(level: str = "low", direction: str = "vertical") -> GermanPSD:
    """German low/high disturbance spectrum in ``direction`` (see :class:`GermanPSD`)."""
    return GermanPSD(level=level, direction=direction)


_FRA_RE = re.compile(r"^(?:fra|us|usa|american)(?:class)?([0-9]+)$")
_GERMAN_RE = re.compile(r"^(?:german|db|erri|germany|ore)(low|high)$")


def track_psd(spec, direction: str = "vertical") -> TrackPSD:
    """Resolve a spectrum specification to a :class:`TrackPSD`.

    Parameters
    ----------
    spec : TrackPSD, str or callable
        A :class:`TrackPSD` is returned unchanged; a callable ``S(Omega)`` is
        wrapped in :class:`CallablePSD`; a string names a spectrum:
        ``'paper'`` (1 mm default level), ``'fra1'`` ... ``'fra6'`` (also
        ``'FRA class 4'``, ``'fra-4'``), ``'german-low'``, ``'german-high'``
        (also ``'db_low'``, ``'erri high'``).  ``'spec:direction'`` overrides
        ``direction`` (e.g. ``'fra4:alignment'``).
    direction : str
        ``'vertical'`` or ``'alignment'`` (FRA/German also ``'crosslevel'``,
        ``'gauge'``); ignored for the paper's spectrum and callables.

    Raises
    ------
    TrackError (a ValueError)
        Unknown spectrum name or FRA class outside 1..6 (the message names
        ``spectrum``).
    """
    if isinstance(spec, TrackPSD):
        return spec
    if isinstance(spec, str):
        text = spec
        if ":" in text:
            text, direction = text.split(":", 1)
        key = re.sub(r"[\s_\-]+", "", text.strip().lower())
        if key in ("paper", "malik", "lorentzian"):
            return paper_psd()
        m = _FRA_RE.match(key)
        if m:
            cls = int(m.group(1))
            if cls not in FRA_PARAMETERS:
                raise TrackError(f"spectrum {spec!r}: unknown FRA track class {cls}; classes are 1..6")
            return fra_psd(cls, direction)
        m = _GERMAN_RE.match(key)
        if m:
            return german_psd(m.group(1), direction)
        raise TrackError(
            f"spectrum {spec!r} is unknown; use 'paper', 'fra1'..'fra6', 'german-low', "
            "'german-high', a TrackPSD or a callable S(Omega)"
        )
    if callable(spec):
        return CallablePSD(spec)
    raise TrackError(f"spectrum must be a TrackPSD, a name or a callable, got {spec!r}")
