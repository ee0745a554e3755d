"""Spatial irregularity profiles: deterministic joint dips and grid/harmonic random profiles."""
from __future__ import annotations

from typing import Iterable, Optional

import numpy as np
from scipy.fft import irfft, rfft

from lagrange_gen.track._validation import TWO_PI, ArrayLike, TrackError, _finite_scalar, _nonnegative, _positive

class Profile:
    """A spatial irregularity profile ``z(x)`` (m) of the track coordinate ``x`` (m).

    Callable on arrays of any shape; :meth:`derivative` returns ``dz/dx``.
    Profiles add (``p + q``) and scale (``2.0 * p``).
    """

    def __call__(self, x: ArrayLike) -> np.ndarray:
        return self._eval(np.asarray(x, dtype=float))

    def derivative(self, x: ArrayLike) -> np.ndarray:
        """Slope ``dz/dx`` (m/m) at ``x``."""
        return self._slope(np.asarray(x, dtype=float))

    def _eval(self, x: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _slope(self, x: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def __add__(self, other: "Profile") -> "SumProfile":
        if not isinstance(other, Profile):
            return NotImplemented
        return SumProfile((self, other))

    def __mul__(self, factor: float) -> "ScaledProfile":
        return ScaledProfile(self, _finite_scalar("factor", factor))

    __rmul__ = __mul__

    def __neg__(self) -> "ScaledProfile":
        return ScaledProfile(self, -1.0)


class ZeroProfile(Profile):
    """The perfect track: ``z(x) = 0``."""

    def _eval(self, x):
        return np.zeros_like(x)

    def _slope(self, x):
        return np.zeros_like(x)

    def __repr__(self):
        return "ZeroProfile()"


class SumProfile(Profile):
    """Superposition of profiles, e.g. a deterministic dip plus a random profile."""

    def __init__(self, terms: Iterable[Profile]):
        flat = []
        for p in terms:
            if not isinstance(p, Profile):
                raise TrackError(f"terms must be Profile objects, got {p!r}")
            flat.extend(p.terms if isinstance(p, SumProfile) else (p,))
        self.terms = tuple(flat)

    def _eval(self, x):
        out = np.zeros_like(x)
        for p in self.terms:
            out += p._eval(x)
        return out

    def _slope(self, x):
        out = np.zeros_like(x)
        for p in self.terms:
            out += p._slope(x)
        return out

    def __repr__(self):
        return f"SumProfile({list(self.terms)!r})"


class ScaledProfile(Profile):
    """``factor * base(x)``."""

    def __init__(self, base: Profile, factor: float):
        if not isinstance(base, Profile):
            raise TrackError(f"base must be a Profile, got {base!r}")
        self.base, self.factor = base, float(factor)

    def _eval(self, x):
        return self.factor * self.base._eval(x)

    def _slope(self, x):
        return self.factor * self.base._slope(x)

    def __repr__(self):
        return f"ScaledProfile({self.base!r}, {self.factor!r})"


class JointDipProfile(Profile):
    """Deterministic isolated unevenness at the rail joints (eq. (11) of the paper).

    Within each rail of length ``L_B`` the first ``lambda`` metres after the
    joint carry a raised-cosine dip of depth ``d``::

        eta(x) = d/2 (1 - cos(2 pi s / lambda))   for 0 <= s < lambda,   0 otherwise,
        s = (x - offset) mod L_B

    which is 0 with zero slope at both ends of the dip, ``d`` at its centre
    ``s = lambda / 2``, and periodic with period ``L_B``.  See
    :func:`deterministic_irregularity` for the reconstruction from the paper.

    Parameters
    ----------
    depth : float
        Dip depth ``d = eta_B0`` (m), >= 0.
    rail_length : float
        Rail length ``L_B`` (m), the period; default 25 m.
    wavelength : float
        Dip length ``lambda`` (m), ``0 < lambda <= L_B``; default 3 m.
    offset : float
        Position of the first joint (m).
    n_joints : int or None
        None: infinitely many joints (periodic).  Otherwise only the joints at
        ``offset + k L_B``, ``k = 0 .. n_joints - 1`` (``n_joints=2`` is eq. (11)
        literally).
    positive_down : bool
        True (paper): the dip is positive.  False: rail-top elevation, the dip
        is negative.
    """

    def __init__(self, depth: float, rail_length: float = 25.0, wavelength: float = 3.0, *,
                 offset: float = 0.0, n_joints: Optional[int] = None, positive_down: bool = True):
        self.depth = _nonnegative("depth", depth, "m")
        self.rail_length = _positive("rail_length", rail_length, "m")
        self.wavelength = _positive("wavelength", wavelength, "m")
        if self.wavelength > self.rail_length:
            raise TrackError(
                f"wavelength (dip length, {self.wavelength!r} m) must not exceed "
                f"rail_length ({self.rail_length!r} m)"
            )
        self.offset = _finite_scalar("offset", offset)
        if n_joints is not None:
            if isinstance(n_joints, bool) or not isinstance(n_joints, (int, np.integer)) or n_joints < 0:
                raise TrackError(f"n_joints must be None or a non-negative integer, got {n_joints!r}")
            n_joints = int(n_joints)
        self.n_joints = n_joints
        self.positive_down = bool(positive_down)

    def _local(self, x):
        s = x - self.offset
        if self.n_joints is None:
            s = np.mod(s, self.rail_length)
            inside = s < self.wavelength
        else:
            k = np.floor(s / self.rail_length)
            s = s - k * self.rail_length
            inside = (k >= 0) & (k < self.n_joints) & (s < self.wavelength)
        return s, inside

    def _eval(self, x):
        s, inside = self._local(x)
        sign = 1.0 if self.positive_down else -1.0
        val = 0.5 * self.depth * (1.0 - np.cos(TWO_PI * s / self.wavelength))
        return np.where(inside, sign * val, 0.0)

    def _slope(self, x):
        s, inside = self._local(x)
        sign = 1.0 if self.positive_down else -1.0
        k = TWO_PI / self.wavelength
        val = 0.5 * self.depth * k * np.sin(k * s)
        return np.where(inside, sign * val, 0.0)

    def __repr__(self):
        return (f"JointDipProfile(depth={self.depth!r}, rail_length={self.rail_length!r}, "
                f"wavelength={self.wavelength!r}, offset={self.offset!r}, "
                f"n_joints={self.n_joints!r}, positive_down={self.positive_down!r})")


def deterministic_irregularity(x: ArrayLike, depth: float, rail_length: float = 25.0,
                               wavelength: float = 3.0, *, offset: float = 0.0,
                               n_joints: Optional[int] = None,
                               positive_down: bool = True) -> np.ndarray:
    """Joint-dip irregularity of eq. (11) of Malik et al., sampled at ``x`` (m).

    The paper writes (reconstructed from the garbled text; ``G0`` is the unit
    step, ``d = eta_B0`` the depth)::

        eta(x) = d/2 (1 - cos(2 pi x / lambda)) [G0(x) - G0(x - lambda)
                                               + G0(x - L_B) - G0(x - L_B - lambda)]

    i.e. a raised-cosine dip of length ``lambda`` after the joint at ``x = 0``
    and again after the next joint at ``x = L_B``.  Implemented as (see
    :class:`JointDipProfile`)::

        eta(x) = d/2 (1 - cos(2 pi s / lambda)) if 0 <= s < lambda else 0,
        s = (x - offset) mod L_B

    Assumptions: (a) the cosine of the second dip is taken relative to its own
    joint (``x - L_B``); with ``L_B / lambda = 25/3`` not an integer, the literal
    ``cos(2 pi x / lambda)`` would make the second dip jump at its edges; (b) the
    two bracketed joints stand for a periodic train of joints, one per rail
    length (``n_joints=None``; ``n_joints=2`` gives the literal two dips);
    (c) ``eta`` is positive downwards (the depth), as the formula is >= 0.

    Parameters
    ----------
    x : array_like
        Track coordinate (m), any shape.
    depth : float
        ``eta_B0`` (m), >= 0 (the paper uses 5 and 10 mm).
    rail_length : float, default 25.0
        ``L_B`` (m): period.
    wavelength : float, default 3.0
        ``lambda`` (m): length of the dip.
    offset, n_joints, positive_down
        See :class:`JointDipProfile`.

    Returns
    -------
    numpy.ndarray
        ``eta(x)`` (m), same shape as ``x``.
    """
    return JointDipProfile(depth, rail_length, wavelength, offset=offset,
                           n_joints=n_joints, positive_down=positive_down)(x)


class GridProfile(Profile):
    """A periodic random profile stored on a uniform grid (result of the FFT method).

    ``z(x) = sum_k a_k cos(Omega_k (x - x_start) + phi_k)`` with
    ``Omega_k = 2 pi k / (n dx)``; it is evaluated exactly at the grid nodes
    ``x_start + i dx`` and by linear interpolation between them; it is periodic
    with period ``n dx`` (so it is defined for every ``x``).  The slope is the
    exact (spectral) derivative, interpolated likewise.

    Attributes
    ----------
    x_start, dx : float
        First node and spacing (m).
    values : numpy.ndarray
        The ``n`` node values (m).
    """

    def __init__(self, x_start: float, dx: float, spectrum: np.ndarray, n: int):
        self.x_start = float(x_start)
        self.dx = float(dx)
        self.n = int(n)
        self.values = irfft(spectrum, self.n)
        self._slopes = None  # computed on first use (the spectrum is not kept: memory)

    @property
    def period(self) -> float:
        """Period ``n dx`` (m)."""
        return self.n * self.dx

    @property
    def x(self) -> np.ndarray:
        """The grid nodes (m)."""
        return self.x_start + self.dx * np.arange(self.n)

    def _interp(self, v, x):
        u = np.mod((x - self.x_start) / self.dx, self.n)
        i = np.floor(u).astype(np.intp)
        f = u - i
        i %= self.n
        j = i + 1
        j[j == self.n] = 0
        return v[i] * (1.0 - f) + v[j] * f

    def _eval(self, x):
        return self._interp(self.values, np.atleast_1d(x)).reshape(np.shape(x))

    def _slope(self, x):
        if self._slopes is None:
            spectrum = rfft(self.values)
            om = TWO_PI * np.arange(spectrum.size) / (self.n * self.dx)
            self._slopes = irfft(1j * om * spectrum, self.n)
        return self._interp(self._slopes, np.atleast_1d(x)).reshape(np.shape(x))

    def __repr__(self):
        return f"GridProfile(x_start={self.x_start!r}, dx={self.dx!r}, n={self.n})"


class HarmonicProfile(Profile):
    """``z(x) = sum_k a_k cos(Omega_k x + phi_k)``, exact at any ``x`` (sum-of-harmonics method).

    Evaluated in chunks so that memory stays bounded (about 1 M temporaries)
    whatever the number of points; the cost is ``O(len(x) * n_harmonics)``.
    """

    _CHUNK_ELEMENTS = 1 << 20

    def __init__(self, amplitudes: np.ndarray, wavenumbers: np.ndarray, phases: np.ndarray):
        self.amplitudes = np.asarray(amplitudes, dtype=float)
        self.wavenumbers = np.asarray(wavenumbers, dtype=float)
        self.phases = np.asarray(phases, dtype=float)
        if not (self.amplitudes.shape == self.wavenumbers.shape == self.phases.shape):
            raise TrackError("amplitudes, wavenumbers and phases must have the same shape")

    def _sum(self, x, deriv: bool):
        flat = np.atleast_1d(x).ravel()
        out = np.empty_like(flat)
        nh = max(self.amplitudes.size, 1)
        step = max(1, self._CHUNK_ELEMENTS // nh)
        a = -self.amplitudes * self.wavenumbers if deriv else self.amplitudes
        fn = np.sin if deriv else np.cos
        for s in range(0, flat.size, step):
            arg = np.multiply.outer(flat[s:s + step], self.wavenumbers)
            arg += self.phases
            out[s:s + step] = fn(arg) @ a
        return out.reshape(np.shape(x))

    def _eval(self, x):
        return self._sum(x, False)

    def _slope(self, x):
        return self._sum(x, True)

    def __repr__(self):
        return f"HarmonicProfile(n_harmonics={self.amplitudes.size})"
