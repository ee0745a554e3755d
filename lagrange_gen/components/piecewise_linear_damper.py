"""Piecewise-linear damper from a table of velocity ranges: ``F = a_i v + b_i``."""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Sequence

import sympy as sp

from lagrange_gen.common.errors import ModelError
from lagrange_gen.components import ForceLaw, numbers, register, table_factor

__all__ = ["PiecewiseLinearDamper", "TABLE3_PRIMARY", "TABLE3_SECONDARY"]

#: Seed 000 (Sayyaadi & Shokouhi 2009), Table 3, primary vertical dampers:
#: |v| <= 0.1 m/s: a = 40800 N s/m, b = 0; v > 0.1: 19163, 2163.7 N; v < -0.1: 19025, -2177.5 N.
#: F(+-0.1 m/s) = +-4080 N.
TABLE3_PRIMARY: dict = dict(knees=(-0.1, 0.1), slopes=(19025.0, 40800.0, 19163.0), offsets=(-2177.5, 0.0, 2163.7))

#: Seed 000, Table 3, secondary vertical/lateral dampers:
#: |v| <= 0.05 m/s: a = 61375 N s/m, b = 0; v > 0.05: 18221, 2157.7 N; v < -0.05: 14143, -2361.6 N.
#: F(+-0.05 m/s) = +-3068.75 N.
TABLE3_SECONDARY: dict = dict(knees=(-0.05, 0.05), slopes=(14143.0, 61375.0, 18221.0), offsets=(-2361.6, 0.0, 2157.7))


@register
@dataclass
class PiecewiseLinearDamper(ForceLaw):
    r"""Damper whose force is linear in the velocity on each range of a table.

    .. math:: F(v) = a_i v + b_i \quad \text{for } k_i < v \le k_{i+1},\;
              i = 0, \dots, n, \quad k_0 = -\infty,\; k_{n+1} = +\infty

    with the ``n`` knee velocities ``k_1 < ... < k_n`` and ``n + 1`` slopes ``a_i`` and offsets
    ``b_i``.  ``v`` is the rate of the element's deflection and ``F`` acts against it, as every
    ``element(force=...)`` law does.  The table must be continuous at every knee,
    ``a_{i-1} k_i + b_{i-1} = a_i k_i + b_i`` (to ``rtol``), else construction fails: a jump
    would be a force discontinuity the paper's bilinear law does not have.  The outer ranges
    extend to +-infinity.  The law is a sympy ``Piecewise`` (exact, differentiable on each range;
    the generated code is a chain of conditional expressions).

    Parameters
    ----------
    knees : sequence of float
        The knee velocities, strictly increasing, in ``velocity_unit`` (may be empty: a linear
        damper).
    slopes : sequence of float
        ``a_0 .. a_n`` (one more than the knees) in ``force_unit / velocity_unit``.
    offsets : sequence of float
        ``b_0 .. b_n`` in ``force_unit``.
    velocity_unit : str
        Unit of the knees, default ``"m/s"``.
    force_unit : str
        Unit of the forces, default ``"N"``.
    rtol : float
        Relative tolerance of the continuity check, on the larger of the two forces at a knee
        (tables print rounded values; at a knee where both forces are near zero, on 1e-9 times
        the table's force scale); default 1e-6.
    negative_slopes : bool
        Accept a negative slope (default False: refused).  On such a range the force grows
        with the velocity in the direction of the motion, so the damper feeds energy in; set
        True only for a characteristic that really has one (a fitted or measured table).

    Notes
    -----
    Everything is stored in SI (knees in m/s, slopes in N s/m, offsets in N).  The table must
    hold numbers: the continuity check needs values.

    Source: H. Sayyaadi, N. Shokouhi, "A new model in rail-vehicles dynamics considering
    nonlinear suspension components behavior", Int. J. Mech. Sci. 51 (2009) 222-232 (seed 000),
    eq. (7) and Table 3: :data:`TABLE3_PRIMARY` (+-4080 N at the +-0.1 m/s knees) and
    :data:`TABLE3_SECONDARY` (+-3068.75 N at +-0.05 m/s).
    """

    knees: Sequence[float]
    slopes: Sequence[float]
    offsets: Sequence[float]
    velocity_unit: str = "m/s"
    force_unit: str = "N"
    rtol: float = 1e-6
    negative_slopes: bool = False
    name: ClassVar[str] = "piecewise_linear_damper"
    units: ClassVar[dict[str, str]] = {"knees": "m/s", "slopes": "N*s/m", "offsets": "N"}

    def __post_init__(self) -> None:
        where = "piecewise-linear damper"
        fv = table_factor(self.velocity_unit, "m/s", f"{where} velocity_unit")
        ff = table_factor(self.force_unit, "N", f"{where} force_unit")
        k = numbers(self.knees, f"{where} knees")
        a = numbers(self.slopes, f"{where} slopes")
        b = numbers(self.offsets, f"{where} offsets")
        if len(a) != len(k) + 1 or len(b) != len(k) + 1:
            raise ModelError(f"{where}: {len(k)} knee(s) need {len(k) + 1} slopes and offsets "
                             f"(one per velocity range), got {len(a)} slopes and {len(b)} offsets")
        if any(k2 <= k1 for k1, k2 in zip(k, k[1:])):
            raise ModelError(f"{where}: the knees must be strictly increasing, got {list(k)}")
        if not (isinstance(self.rtol, (int, float)) and 0 <= self.rtol < 1):
            raise ModelError(f"{where}: rtol must be a number in [0, 1), got {self.rtol!r}")
        neg = [i for i, x in enumerate(a) if x < 0]
        if neg and not self.negative_slopes:
            i = neg[0]
            rng = ("below the first knee" if i == 0 else "above the last knee" if i == len(k)
                   else f"between knees {i} and {i + 1}")
            raise ModelError(f"{where}: slopes[{i}] = {a[i]:g} {self.force_unit}/({self.velocity_unit}) is negative "
                             f"({rng}): there the damper would feed energy into the motion instead of dissipating it; "
                             f"fix the table, or pass negative_slopes=True if the characteristic really has it")
        self.negative_slopes = bool(self.negative_slopes)
        self.knees = tuple(x * fv for x in k)
        self.slopes = tuple(x * ff / fv for x in a)
        self.offsets = tuple(x * ff for x in b)
        self.velocity_unit, self.force_unit = "m/s", "N"
        # force scale of the table, so that a knee at v = 0 (forces near 0) is judged fairly
        scale = max([abs(x) for x in self.offsets] + [abs(a * kv) for a in self.slopes for kv in self.knees] + [0.0])
        for i, kv in enumerate(self.knees):
            left = self.slopes[i] * kv + self.offsets[i]
            right = self.slopes[i + 1] * kv + self.offsets[i + 1]
            if abs(left - right) > self.rtol * max(abs(left), abs(right), 1e-9 * scale):
                raise ModelError(
                    f"{where}: the table is not continuous at knee {i + 1} (v = {kv:g} m/s): the range "
                    f"below gives {left:.6g} N, the range above {right:.6g} N (jump {right - left:.3g} N); "
                    f"fix slopes[{i}], offsets[{i}] or slopes[{i + 1}], offsets[{i + 1}]")

    @classmethod
    def example(cls) -> "PiecewiseLinearDamper":
        """Seed 000's primary vertical damper, :data:`TABLE3_PRIMARY`."""
        return cls(**TABLE3_PRIMARY)

    def force(self, d: sp.Expr, v: sp.Expr) -> sp.Expr:
        """``a_i v + b_i`` on the range of ``v``; the deflection ``d`` is unused."""
        lines = [a * v + b for a, b in zip(self.slopes, self.offsets)]
        if not self.knees:
            return lines[0]
        pieces = [(line, v <= kv) for line, kv in zip(lines, self.knees)]
        return sp.Piecewise(*pieces, (lines[-1], True))

    def knee_forces(self) -> tuple[float, ...]:
        """The force at each knee (N), e.g. ``(-4080.0, 4080.0)`` for :data:`TABLE3_PRIMARY`."""
        return tuple(a * kv + b for a, b, kv in zip(self.slopes, self.offsets, self.knees))
