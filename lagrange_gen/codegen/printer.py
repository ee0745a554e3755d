"""The C expression printer of the code generator (Cython-compatible C99)."""
from __future__ import annotations

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import precedence

from ..errors import BuildError

__all__ = ["CythonPrinter", "CPrinter", "MAX_PRODUCT_POWER"]

#: Integer powers up to this magnitude are written as products.
MAX_PRODUCT_POWER = 32


class CythonPrinter(C99CodePrinter):
    """C99 printer emitting Cython-compatible expressions.

    Integer powers are products (``x*x*x``, ``1.0/(x*x)``), ``Piecewise`` becomes a
    conditional expression ``(a if c else b)``, logical operators are ``and``/``or``/``not``,
    and every symbol is printed through ``names`` (a plain-symbol -> C lvalue map).
    """

    def __init__(self, names: dict, settings: dict | None = None) -> None:
        super().__init__({"order": "none", **(settings or {})})  # args in their canonical order: no sort per Add/Mul
        self._names = names

    def _print_Symbol(self, expr):  # noqa: D102
        try:
            return self._names[expr]
        except KeyError:
            raise BuildError(f"code generation: symbol {expr} is not a coordinate, rate, input, parameter or time") from None

    _print_Dummy = _print_Symbol

    def _print_Pow(self, expr):  # noqa: D102
        b, e = expr.base, expr.exp
        if e.is_Integer and 0 < abs(int(e)) <= MAX_PRODUCT_POWER:
            k = abs(int(e))
            base = self.parenthesize(b, precedence(sp.Mul(2, sp.Symbol("z"), evaluate=False)) + 1)
            prod = "*".join([base] * k)
            return prod if e > 0 else f"1.0/({prod})"
        if e == sp.S.Half:
            return f"sqrt({self._print(b)})"
        if e == -sp.S.Half:
            return f"1.0/sqrt({self._print(b)})"
        if e == sp.Rational(1, 3):
            return f"cbrt({self._print(b)})"
        return f"pow({self._print(b)}, {self._print(sp.Float(e) if e.is_Rational else e)})"

    def _print_Rational(self, expr):  # noqa: D102
        return f"({int(expr.p)}.0/{int(expr.q)}.0)"

    def _print_Integer(self, expr):  # noqa: D102
        return f"{int(expr)}.0" if abs(int(expr)) < 2**52 else repr(float(expr))

    def _print_Float(self, expr):  # noqa: D102
        return repr(float(expr))

    #: the dialect: logical operators, Boolean constants (:class:`CPrinter` overrides them)
    AND, OR, NOT, TRUE, FALSE = " and ", " or ", "(not {})", "True", "False"
    SIGN = "(1.0 if ({a}) > 0 else (-1.0 if ({a}) < 0 else 0.0))"
    HEAVISIDE = "(1.0 if ({a}) > 0 else ({h0} if ({a}) == 0 else 0.0))"

    @staticmethod
    def ternary(cond: str, a: str, b: str) -> str:
        """The conditional expression ``a if cond else b`` in the dialect."""
        return f"(({a}) if ({cond}) else ({b}))"

    def _print_Piecewise(self, expr):  # noqa: D102
        args = list(expr.args)
        if args[-1].cond != sp.true:
            out = "NAN"
        else:
            out = self._print(args.pop().expr)
        for e, c in reversed(args):
            out = self.ternary(self._print(c), self._print(e), out)
        return out

    def _print_And(self, expr):  # noqa: D102
        return "(" + self.AND.join(self._print(a) for a in expr.args) + ")"

    def _print_Or(self, expr):  # noqa: D102
        return "(" + self.OR.join(self._print(a) for a in expr.args) + ")"

    def _print_Not(self, expr):  # noqa: D102
        return self.NOT.format(self._print(expr.args[0]))

    def _print_BooleanTrue(self, expr):  # noqa: D102
        return self.TRUE

    def _print_BooleanFalse(self, expr):  # noqa: D102
        return self.FALSE

    def _print_sign(self, expr):  # noqa: D102
        a = self._print(expr.args[0])
        return self.SIGN.format(a=a)

    def _print_Heaviside(self, expr):  # noqa: D102
        a = self._print(expr.args[0])
        h0 = self._print(expr.args[1]) if len(expr.args) > 1 else "0.5"
        return self.HEAVISIDE.format(a=a, h0=h0)

    def _print_DiracDelta(self, expr):  # noqa: D102
        return "0.0"

    def _print_Max(self, expr):  # noqa: D102
        out = self._print(expr.args[0])
        for a in expr.args[1:]:
            out = f"fmax({out}, {self._print(a)})"
        return out

    def _print_Min(self, expr):  # noqa: D102
        out = self._print(expr.args[0])
        for a in expr.args[1:]:
            out = f"fmin({out}, {self._print(a)})"
        return out

    def _print_Abs(self, expr):  # noqa: D102
        return f"fabs({self._print(expr.args[0])})"


class CPrinter(CythonPrinter):
    """:class:`CythonPrinter` for plain C: the expression bodies (``templates/body.c.j2``).

    The same products for integer powers and the same names; conditionals are ``c ? a : b``,
    logical operators ``&&``/``||``/``!`` and the Boolean constants ``1``/``0``.
    """

    AND, OR, NOT, TRUE, FALSE = " && ", " || ", "(!({}))", "1", "0"
    SIGN = "((({a}) > 0) ? 1.0 : ((({a}) < 0) ? -1.0 : 0.0))"
    HEAVISIDE = "((({a}) > 0) ? 1.0 : ((({a}) == 0) ? {h0} : 0.0))"

    @staticmethod
    def ternary(cond: str, a: str, b: str) -> str:
        """The conditional expression ``cond ? a : b``."""
        return f"(({cond}) ? ({a}) : ({b}))"
