"""Polynomial buffer: a preloaded polynomial force beyond a gap, with an optional stop."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Sequence

import sympy as sp

from lagrange_gen.common.errors import ModelError
from lagrange_gen.components import ForceLaw, number, register, table_factor

__all__ = ["PolynomialBuffer", "EQ8_LATERAL_BUFFER"]

#: Seed 000 (Sayyaadi & Shokouhi 2009), eq. (8), one lateral buffer: x in mm, F in kN,
#: F = 5e-5 (x-17)^4 - 0.0019 (x-17)^3 + 0.0144 (x-17)^2 + 1.1525 (x-17) + 0.100 on 17 <= x <= 40,
#: F = 0 for x < 17 (the 17 mm air gap); 0.100 kN is the 100 N preload.  F(40 mm) = 25.10 kN.
#: The stopper beyond 40 mm has no stiffness in the paper, so no ``stop`` is set here.
EQ8_LATERAL_BUFFER: dict = dict(coefficients=(1.1525, 0.0144, -0.0019, 5.0e-5), gap=17.0, preload=0.100,
                                length_unit="mm", force_unit="kN")


def _in_si(value, factor: float, where: str):
    """A table number (in the table's units) times ``factor``; a sympy expression as it is (SI)."""
    if isinstance(value, sp.Basic) and not value.is_number:
        return value
    if isinstance(value, tuple):
        raise ModelError(f"{where}: give a number in the table's units (length_unit, force_unit) "
                         f"or a sympy expression (SI), not {value!r}")
    return number(value, where) * factor


@register
@dataclass
class PolynomialBuffer(ForceLaw):
    r"""Buffer (bump stop) that engages after a gap, with a preload and a polynomial law.

    .. math::
        F(\delta) = \begin{cases}
          0 & \delta < g \\
          F_0 + \sum_{k=1}^{n} c_k (\delta - g)^k & g \le \delta \le s \\
          F(s) + k_s (\delta - s) & \delta > s
        \end{cases}

    with the gap ``g``, the preload ``F_0`` (the force jumps from 0 to ``F_0`` at first contact,
    as a preloaded buffer does), the coefficients ``c_k`` and an optional stop at ``s`` beyond
    which the force grows with the stop stiffness ``k_s`` (continuous at ``s``).  ``delta`` is
    the element's deflection and ``F`` acts to reduce it.  With ``two_sided=True`` the law is
    odd, ``F(-delta) = -F(delta)``: one element for a pair of buffers left and right.  The law
    is a sympy ``Piecewise`` (exact; one-sided derivatives at the gap).

    Parameters
    ----------
    coefficients : sequence
        ``c_1 .. c_n`` in ``force_unit / length_unit**k``: numbers, or sympy expressions (model
        parameters) holding SI values.
    gap : float
        ``g`` in ``length_unit``, >= 0.
    preload : float or sympy expression
        ``F_0`` in ``force_unit`` (a sympy expression: SI); default 0.
    stop : float, optional
        ``s`` in ``length_unit``, > ``gap``; then ``stop_stiffness`` is required.
    stop_stiffness : float, optional
        ``k_s`` in ``force_unit / length_unit``, > 0.
    length_unit, force_unit : str
        Units of the numbers above (default SI: ``"m"``, ``"N"``); stored in SI.
    two_sided : bool
        Act on both sides of zero (odd law).

    Notes
    -----
    Source: H. Sayyaadi, N. Shokouhi, Int. J. Mech. Sci. 51 (2009) 222-232 (seed 000),
    sec. 3.3.3 and eq. (8), given as :data:`EQ8_LATERAL_BUFFER`.  The extracted text of eq. (8)
    reads ``5e-5 (x-17)^4 - 0.0019 (x-17)^3 + 0.0144 (x-17)^2 + 1.1525 (x-17) + 0.100`` for
    ``17 <= x <= 40`` (x in mm, F in kN) and 0 below; these coefficients give
    F(40 mm) = 25.09985 kN, the 25.10 kN issue 12 quotes for 40 mm (Fig. 19, the measured
    curve, is not in the extracted text), and 100 N at contact, the preload the text states;
    the polynomial rises monotonically over 17..40 mm.  So the reading is taken as exact.  The
    paper says the carbody is stopped beyond 40 mm ("restricted over 40 mm by two stoppers";
    the extracted text garbles it to 740 mm) but gives no stopper stiffness: a model that
    reaches 40 mm must choose ``stop=40, stop_stiffness=...`` itself.
    """

    coefficients: Sequence[Any]
    gap: float = 0.0
    preload: Any = 0.0
    stop: float | None = None
    stop_stiffness: float | None = None
    length_unit: str = "m"
    force_unit: str = "N"
    two_sided: bool = False
    name: ClassVar[str] = "polynomial_buffer"
    units: ClassVar[dict[str, str]] = {"coefficients": "N/m**k", "gap": "m", "preload": "N", "stop": "m",
                                       "stop_stiffness": "N/m"}

    def __post_init__(self) -> None:
        where = "polynomial buffer"
        fx = table_factor(self.length_unit, "m", f"{where} length_unit")
        ff = table_factor(self.force_unit, "N", f"{where} force_unit")
        coeffs = tuple(self.coefficients) if hasattr(self.coefficients, "__iter__") else None
        if not coeffs or isinstance(self.coefficients, (str, bytes)):
            raise ModelError(f"{where}: coefficients must be a non-empty sequence c_1..c_n, got {self.coefficients!r}")
        self.coefficients = tuple(_in_si(c, ff / fx ** (i + 1), f"{where} coefficients[{i}]")
                                  for i, c in enumerate(coeffs))
        gap = number(self.gap, f"{where} gap")
        if gap < 0:
            raise ModelError(f"{where}: the gap must be >= 0, got {gap} {self.length_unit}")
        self.gap = gap * fx
        self.preload = _in_si(self.preload, ff, f"{where} preload")
        if self.stop is not None:
            stop = number(self.stop, f"{where} stop")
            if stop * fx <= self.gap:
                raise ModelError(f"{where}: the stop ({stop} {self.length_unit}) must lie beyond the gap")
            if self.stop_stiffness is None:
                raise ModelError(f"{where}: a stop needs stop_stiffness (force_unit/length_unit) beyond it")
            ks = number(self.stop_stiffness, f"{where} stop_stiffness")
            if not ks > 0:
                raise ModelError(f"{where}: stop_stiffness must be > 0, got {ks}")
            self.stop, self.stop_stiffness = stop * fx, ks * ff / fx
        elif self.stop_stiffness is not None:
            raise ModelError(f"{where}: stop_stiffness is given without a stop")
        if not isinstance(self.two_sided, bool):
            raise ModelError(f"{where}: two_sided must be True or False, got {self.two_sided!r}")
        self.length_unit, self.force_unit = "m", "N"

    def engaged(self, x: sp.Expr) -> sp.Expr:
        """``F_0 + sum c_k x^k``: the force at ``x = delta - gap >= 0`` (SI), before the stop."""
        return self.preload + sum(c * x ** (k + 1) for k, c in enumerate(self.coefficients))

    def _one_side(self, d: sp.Expr) -> list[tuple[sp.Expr, sp.Expr]]:
        pieces = []
        if self.stop is not None:
            f_stop = self.engaged(sp.Float(self.stop - self.gap))
            pieces.append((f_stop + self.stop_stiffness * (d - self.stop), d > self.stop))
        pieces.append((self.engaged(d - self.gap), d >= self.gap))
        return pieces

    @classmethod
    def example(cls) -> "PolynomialBuffer":
        """Seed 000's lateral buffers left and right, eq. (8), with a 5 kN/mm stop at 40 mm (assumed)."""
        return cls(**EQ8_LATERAL_BUFFER, stop=40.0, stop_stiffness=5.0, two_sided=True)

    def force(self, d: sp.Expr, v: sp.Expr) -> sp.Expr:
        """The buffer force at the deflection ``d``; the rate ``v`` is unused."""
        pieces = self._one_side(d)
        if self.two_sided:
            pieces += [(-f, c) for f, c in self._one_side(-d)]
        return sp.Piecewise(*pieces, (sp.S.Zero, True))
