"""Tabulated bump stop: force interpolated from force-deflection points (linear or PCHIP)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Sequence

import sympy as sp

from lagrange_gen.common.errors import ModelError
from lagrange_gen.components import ForceLaw, numbers, register, table_factor

__all__ = ["TabulatedBumpStop"]


@register
@dataclass
class TabulatedBumpStop(ForceLaw):
    r"""Bump stop whose force is interpolated from measured force-deflection points.

    .. math::
        F(d) = \begin{cases} 0 & d < d_0 \\ P(d) & d_0 \le d \le d_n \\
        F_n + F'_n (d - d_n) & d > d_n \end{cases}

    ``P`` interpolates the points ``(d_i, F_i)``: piecewise linear (``method="linear"``) or the
    monotone piecewise-cubic Hermite interpolant of Fritsch and Carlson (``"pchip"``, scipy's
    ``PchipInterpolator``; it never overshoots a monotone table).  Before the first point
    the stop is not touched (``F = 0``; ``F_0 > 0`` is a preload, the force jumps to it at
    contact); beyond the last one the law continues with the end slope ``F'_n``.  The result
    is a sympy ``Piecewise`` of polynomials, which the code generator prints as branches.

    Parameters
    ----------
    deflections : sequence
        ``d_0 < d_1 < ... < d_n`` in ``length_unit`` (at least two points).
    forces : sequence
        ``F_0 <= F_1 <= ... <= F_n`` in ``force_unit`` (a monotone, non-negative table).
    method : str
        ``"linear"`` or ``"pchip"``.
    length_unit, force_unit : str
        Units of the table (default m and N).

    Notes
    -----
    Tests: the table points are reproduced exactly, the PCHIP law is monotone, and on points
    sampled from seed 000's eq. (8) buffer it gives F(40 mm) = 25.10 kN and stays within 2 %
    of the polynomial in between (seven points, 3-4 mm apart).  Source: issue 12, section 2 (tabulated bump stop); PCHIP:
    F. N. Fritsch, R. E. Carlson, SIAM J. Numer. Anal. 17 (1980) 238-246.
    """

    deflections: Sequence[float]
    forces: Sequence[float]
    method: str = "pchip"
    length_unit: str = "m"
    force_unit: str = "N"
    name: ClassVar[str] = "tabulated_bump_stop"
    units: ClassVar[dict[str, str]] = {}

    def __post_init__(self) -> None:
        w = "TabulatedBumpStop"
        fl = table_factor(self.length_unit, "m", f"{w} length_unit")
        ff = table_factor(self.force_unit, "N", f"{w} force_unit")
        x = numbers(self.deflections, f"{w} deflections")
        f = numbers(self.forces, f"{w} forces")
        if len(x) < 2 or len(x) != len(f):
            raise ModelError(f"{w}: give at least two points and as many forces as deflections "
                             f"(got {len(x)} deflections, {len(f)} forces)")
        for i in range(1, len(x)):
            if not x[i] > x[i - 1]:
                raise ModelError(f"{w}: deflections must increase strictly; point {i} ({x[i]}) is not above {x[i - 1]}")
            if f[i] < f[i - 1]:
                raise ModelError(f"{w}: forces must not decrease (a bump stop table); point {i} ({f[i]}) is below {f[i - 1]}")
        if f[0] < 0:
            raise ModelError(f"{w}: forces must be >= 0, got {f[0]} at the first point")
        if self.method not in ("linear", "pchip"):
            raise ModelError(f"{w}: method must be 'linear' or 'pchip', got {self.method!r}")
        self.deflections = tuple(v * fl for v in x)
        self.forces = tuple(v * ff for v in f)

    @classmethod
    def example(cls) -> "TabulatedBumpStop":
        """A stop touching at 17 mm with 0.1 kN and stiffening to 25 kN at 40 mm."""
        return cls(deflections=(17.0, 25.0, 32.0, 40.0), forces=(0.1, 9.6, 17.2, 25.1),
                   length_unit="mm", force_unit="kN")

    def _pieces(self) -> list[tuple[float, float, tuple[float, ...]]]:
        """``[(x_i, x_(i+1), (c0, c1, c2, c3))]``: ``P = sum c_k (d - x_i)^k`` on each interval."""
        x, f = self.deflections, self.forces
        if self.method == "linear":
            return [(x[i], x[i + 1], (f[i], (f[i + 1] - f[i]) / (x[i + 1] - x[i]), 0.0, 0.0))
                    for i in range(len(x) - 1)]
        from scipy.interpolate import PchipInterpolator

        c = PchipInterpolator(x, f).c  # (4, n-1), highest power first
        return [(x[i], x[i + 1], (float(c[3, i]), float(c[2, i]), float(c[1, i]), float(c[0, i])))
                for i in range(len(x) - 1)]

    def end_slope(self) -> float:
        """``F'_n``, the slope the law continues with beyond the last point (N/m)."""
        x0, x1, c = self._pieces()[-1]
        h = x1 - x0
        return c[1] + 2 * c[2] * h + 3 * c[3] * h * h

    def force(self, d: sp.Expr, v: sp.Expr) -> sp.Expr:
        """The ``Piecewise`` law; the rate ``v`` is unused."""
        pieces = [(sp.S.Zero, d < self.deflections[0])]
        for x0, x1, c in self._pieces():
            s = d - x0
            pieces.append((c[0] + s * (c[1] + s * (c[2] + s * c[3])), d <= x1))
        xn, fn = self.deflections[-1], self.forces[-1]
        pieces.append((fn + self.end_slope() * (d - xn), True))
        return sp.Piecewise(*pieces)
