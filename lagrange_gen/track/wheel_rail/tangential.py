r"""Normal and tangential contact of one wheel-rail patch: Hertz ellipse, Kalker's coefficients, FASTSIM.

Hertz (Johnson, Contact Mechanics, sec. 4.2): two bodies with relative curvatures
``A = (k_1x + k_2x)/2`` (rolling direction x) and ``B = (k_1y + k_2y)/2`` (lateral y) pressed by
``N`` touch over an ellipse of semi-axes ``a`` (x) and ``b`` (y).  With ``e^2 = 1 - (b'/a')^2``
(``a' >= b'`` the longer and shorter semi-axes, the longer along the smaller curvature) and the
complete elliptic integrals ``K(e)``, ``E(e)``:

.. math::
    \frac{B'}{A'} = \frac{E(e)/(1-e^2) - K(e)}{K(e) - E(e)}, \qquad
    a'^3 = \frac{3 N (K - E)}{2\pi e^2 E^* A'}, \qquad
    \delta = \frac{3 N K(e)}{2\pi a' E^*}, \qquad p_0 = \frac{3N}{2\pi a b},

``A' <= B'`` the smaller and larger of ``A, B``, ``1/E^* = (1-\nu_1^2)/E_1 + (1-\nu_2^2)/E_2``.
For ``A = B`` this is the sphere: ``a = (3 N R / 4 E*)^(1/3)``, ``R = 1/(2A)``.

Kalker's creep coefficients ``c11, c22, c23, c33`` (linear theory, Kalker 1967/1990, as tabulated in
Garg & Dukkipati 1984 and Iwnicki's handbook) for ``nu = 0, 0.25, 0.5`` and ``a/b`` 0.1..1, ``b/a``
1..0.1, interpolated linearly in both.  Linear theory: ``F_x = -G a b c11 xi``,
``F_y = -G a b c22 eta - G (ab)^(3/2) c23 phi``.

FASTSIM (Kalker's simplified theory, 1982): the patch is a bed of independent springs of
flexibilities ``L1 = 8a/(3 c11 G)``, ``L2 = 8a/(3 c22 G)``, ``L3 = pi a sqrt(a/b)/(4 c23 G)``,
chosen so that full adhesion gives the linear theory.  Along each strip ``y`` from the leading edge
``x = a(y)`` the traction grows as ``dp_x/dx = (xi - phi y)/L``-type slip terms,

.. math::
    p_x(x - dx) = p_x(x) - \Big(\frac{\xi}{L_1} - \frac{\phi y}{L_3}\Big) dx, \qquad
    p_y(x - dx) = p_y(x) - \Big(\frac{\eta}{L_2} + \frac{\phi\,\bar x}{L_3}\Big) dx,

and is capped at ``mu p_n`` with FASTSIM's parabolic pressure ``p_n = 2N/(pi a b) (1 - x^2/a^2 -
y^2/b^2)`` (the cap keeps the direction).  Tractions are taken at the element centres (midpoint
rule along x, exact for the linear adhesion profile; the spin term's ``x`` is the mean over each
step) and strips at their centres (midpoint rule across).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lagrange_gen.track._validation import TrackError

__all__ = ["kalker_coefficients", "HertzEllipse", "hertz_ellipse", "hertz_at", "fastsim", "STEEL"]

#: steel: Young's modulus (Pa), Poisson's ratio
STEEL = (2.1e11, 0.28)

# Kalker's table: rows a/b = 0.1..1.0 then b/a = 0.9..0.1; columns nu = 0, 0.25, 0.5
_G = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9])
_NU = np.array([0.0, 0.25, 0.5])
_C11 = np.array([[2.51, 3.31, 4.85], [2.59, 3.37, 4.81], [2.68, 3.44, 4.80], [2.78, 3.53, 4.82], [2.88, 3.62, 4.83],
                 [2.98, 3.72, 4.91], [3.09, 3.81, 4.97], [3.19, 3.91, 5.05], [3.29, 4.01, 5.12], [3.40, 4.12, 5.20],
                 [3.51, 4.22, 5.30], [3.65, 4.36, 5.42], [3.82, 4.54, 5.58], [4.06, 4.78, 5.80], [4.37, 5.10, 6.11],
                 [4.84, 5.57, 6.57], [5.57, 6.34, 7.34], [6.96, 7.78, 8.82], [10.7, 11.7, 12.9]])
_C22 = np.array([[2.51, 2.52, 2.53], [2.59, 2.63, 2.66], [2.68, 2.75, 2.81], [2.78, 2.88, 2.98], [2.88, 3.01, 3.14],
                 [2.98, 3.14, 3.31], [3.09, 3.28, 3.48], [3.19, 3.41, 3.65], [3.29, 3.54, 3.82], [3.40, 3.67, 3.98],
                 [3.51, 3.81, 4.16], [3.65, 3.99, 4.39], [3.82, 4.21, 4.67], [4.06, 4.50, 5.04], [4.37, 4.90, 5.56],
                 [4.84, 5.48, 6.31], [5.57, 6.40, 7.51], [6.96, 8.14, 9.79], [10.7, 12.8, 16.0]])
_C23 = np.array([[0.334, 0.473, 0.731], [0.483, 0.603, 0.809], [0.607, 0.715, 0.889], [0.720, 0.823, 0.977],
                 [0.827, 0.929, 1.07], [0.930, 1.03, 1.18], [1.03, 1.14, 1.29], [1.13, 1.25, 1.40],
                 [1.23, 1.36, 1.51], [1.33, 1.47, 1.63], [1.44, 1.57, 1.77], [1.58, 1.75, 1.94], [1.76, 1.95, 2.18],
                 [2.01, 2.23, 2.50], [2.35, 2.62, 2.96], [2.88, 3.24, 3.70], [3.79, 4.32, 5.01], [5.72, 6.63, 7.89],
                 [12.2, 14.6, 18.0]])
_C33 = np.array([[6.42, 8.28, 11.7], [3.46, 4.27, 5.66], [2.49, 2.96, 3.72], [2.02, 2.32, 2.77], [1.74, 1.93, 2.22],
                 [1.56, 1.68, 1.86], [1.43, 1.50, 1.60], [1.34, 1.37, 1.42], [1.27, 1.27, 1.27], [1.21, 1.19, 1.16],
                 [1.16, 1.11, 1.06], [1.10, 1.04, 0.954], [1.05, 0.965, 0.852], [1.01, 0.892, 0.751],
                 [0.958, 0.819, 0.650], [0.912, 0.747, 0.549], [0.868, 0.674, 0.446], [0.828, 0.601, 0.341],
                 [0.795, 0.526, 0.228]])


def kalker_coefficients(a: float, b: float, nu: float = 0.28) -> tuple[float, float, float, float]:
    """Kalker's ``(c11, c22, c23, c33)`` for the semi-axes ``a`` (rolling), ``b`` (lateral) and ``nu``.

    Linear interpolation in Kalker's table (``a/b`` from 0.1 to 10, ``nu`` from 0 to 0.5).
    """
    if not (a > 0 and b > 0 and math.isfinite(a) and math.isfinite(b)):
        raise TrackError(f"kalker_coefficients: the semi-axes must be > 0 (m), got a={a!r}, b={b!r}")
    if not 0.0 <= nu <= 0.5:
        raise TrackError(f"kalker_coefficients: Poisson's ratio must be within [0, 0.5], got {nu!r}")
    g = a / b if a <= b else 2.0 - b / a
    if not _G[0] - 1e-12 <= g <= _G[-1] + 1e-12:
        raise TrackError(f"kalker_coefficients: a/b = {a / b:.4g} is outside Kalker's table (0.1..10)")
    out = []
    for tab in (_C11, _C22, _C23, _C33):
        col = np.array([np.interp(g, _G, tab[:, k]) for k in range(3)])
        out.append(float(np.interp(nu, _NU, col)))
    return tuple(out)  # type: ignore[return-value]


@dataclass(frozen=True)
class HertzEllipse:
    """A Hertz contact: semi-axes ``a`` (rolling, x) and ``b`` (lateral, y), m; approach ``delta`` (m);
    peak pressure ``p0`` (Pa); the relative curvatures ``A``, ``B`` (1/m) and the load ``N`` (N)."""

    a: float
    b: float
    delta: float
    p0: float
    A: float
    B: float
    N: float


def hertz_ellipse(A: float, B: float, N: float, E: float = STEEL[0], nu: float = STEEL[1]) -> HertzEllipse:
    """The Hertz ellipse for relative curvatures ``A`` (x), ``B`` (y) (1/m), load ``N`` (N), both bodies ``E, nu``."""
    from scipy.optimize import brentq
    from scipy.special import ellipe, ellipk

    for k, v in (("A", A), ("B", B), ("N", N), ("E", E)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise TrackError(f"hertz_ellipse: {k} must be a finite number > 0, got {v!r}"
                             + (" (a conformal or concave contact is not Hertzian)" if k in "AB" else ""))
    Es = E / (2.0 * (1.0 - nu * nu))
    lo, hi = min(A, B), max(A, B)
    ratio = hi / lo
    if ratio - 1.0 < 1e-10:
        e2 = 0.0
        a_long = (3.0 * N / (8.0 * Es * lo)) ** (1.0 / 3.0)
        K = math.pi / 2
    else:
        def f(m):
            K, Ee = ellipk(m), ellipe(m)
            return (Ee / (1.0 - m) - K) / (K - Ee) - ratio

        e2 = brentq(f, 1e-12, 1.0 - 1e-15, xtol=1e-15, rtol=1e-14)
        K, Ee = float(ellipk(e2)), float(ellipe(e2))
        a_long = (3.0 * N * (K - Ee) / (2.0 * math.pi * e2 * Es * lo)) ** (1.0 / 3.0)
    b_short = a_long * math.sqrt(1.0 - e2)
    a, b = (a_long, b_short) if A <= B else (b_short, a_long)
    delta = 3.0 * N * K / (2.0 * math.pi * a_long * Es)
    return HertzEllipse(a, b, delta, 3.0 * N / (2.0 * math.pi * a * b), A, B, N)


def hertz_at(geometry, y: float, N: float, side: str = "right", E: float = STEEL[0], nu: float = STEEL[1],
             window: float = 1.0e-3) -> HertzEllipse:
    """The Hertz ellipse at the main contact point of ``side`` at the lateral displacement ``y``.

    Curvatures: wheel rolling ``cos(delta)/r`` (delta the contact angle, r the rolling radius), rail
    rolling 0; lateral, the profiles' curvatures at the contact (``Profile.curvature``, a parabola
    fitted within ``window``): the wheel's ``-z_w''/(1+z_w'^2)^(3/2)`` (convex tread > 0), the rail's
    ``z_r''/(1+z_r'^2)^(3/2)`` (convex head > 0).
    """
    if side not in ("right", "left"):
        raise TrackError(f"hertz_at: side must be 'right' or 'left', got {side!r}")
    s = geometry.solve(y)
    c = getattr(s, side)
    kw = -float(geometry.wheel.curvature(c.wheel_y, window))
    kr = float(geometry.rail.curvature(c.rail_y, window))
    A = 0.5 * math.cos(c.contact_angle) / c.rolling_radius
    B = 0.5 * (kw + kr)
    if B <= 0:
        raise TrackError(f"hertz_at: at y = {y * 1e3:.3f} mm the {side} contact is conformal or concave "
                         f"(lateral curvatures wheel {kw:.4g}, rail {kr:.4g} 1/m): not a Hertz contact")
    return hertz_ellipse(A, B, N, E, nu)


def fastsim(a: float, b: float, xi: float, eta: float, phi: float, N: float, mu: float,
            G: float = STEEL[0] / (2 * (1 + STEEL[1])), nu: float = STEEL[1], nx: int = 60,
            ny: int = 60) -> tuple[float, float, float]:
    """Creep forces ``(F_x, F_y, adhesion share)`` on the wheel by FASTSIM (module docstring).

    Parameters
    ----------
    a, b : float
        Semi-axes along and across the rolling direction (m).
    xi, eta : float
        Longitudinal and lateral creepages (-).
    phi : float
        Spin creepage (1/m).
    N : float
        Normal load (N), ``mu`` the friction coefficient, ``G`` the shear modulus (Pa), ``nu`` Poisson's ratio.
    nx, ny : int
        Elements along a strip and strips.

    Returns
    -------
    tuple
        ``F_x, F_y`` (N; ``-G a b c11 xi`` ... at small creepage, ``|F| -> mu N`` at large) and
        the share of the patch's area in adhesion.
    """
    for k, v in (("a", a), ("b", b), ("N", N), ("mu", mu), ("G", G)):
        if not (math.isfinite(v) and v > 0):
            raise TrackError(f"fastsim: {k} must be a finite number > 0, got {v!r}")
    if not (isinstance(nx, int) and isinstance(ny, int) and nx >= 4 and ny >= 4):
        raise TrackError(f"fastsim: nx and ny must be integers >= 4, got {nx!r}, {ny!r}")
    c11, c22, c23, _ = kalker_coefficients(a, b, nu)
    L1 = 8.0 * a / (3.0 * c11 * G)
    L2 = 8.0 * a / (3.0 * c22 * G)
    L3 = math.pi * a * math.sqrt(a / b) / (4.0 * c23 * G)
    dy = 2.0 * b / ny
    yj = -b + (np.arange(ny) + 0.5) * dy
    aj = a * np.sqrt(1.0 - (yj / b) ** 2)
    dx = 2.0 * aj / nx
    p0 = 2.0 * N / (math.pi * a * b)
    px = np.zeros(ny)
    py = np.zeros(ny)
    x_prev = aj.copy()
    Fx = Fy = 0.0
    stick = 0.0
    for i in range(nx):
        xc = aj - (i + 0.5) * dx                     # element centres along each strip
        step, xm = x_prev - xc, 0.5 * (x_prev + xc)
        qx = px - (xi / L1 - phi * yj / L3) * step
        qy = py - (eta / L2 + phi * xm / L3) * step
        bound = mu * p0 * np.maximum(1.0 - (xc / a) ** 2 - (yj / b) ** 2, 0.0)
        mag = np.hypot(qx, qy)
        slip = mag > bound
        scale = np.where(slip, bound / np.where(mag > 0, mag, 1.0), 1.0)
        px, py = qx * scale, qy * scale
        Fx += float(np.sum(px * dx)) * dy
        Fy += float(np.sum(py * dx)) * dy
        stick += float(np.sum(np.where(slip, 0.0, dx))) * dy
        x_prev = xc
    return Fx, Fy, stick / (math.pi * a * b)
