"""The C expression printer of the code generator (Cython-compatible C99)."""
from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar
from typing import Iterator

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.precedence import PRECEDENCE, precedence

from lagrange_gen.common.errors import BuildError

__all__ = ["CythonPrinter", "CPrinter", "MAX_PRODUCT_POWER", "collect_c_arrays"]

#: Integer powers up to this magnitude are written as products.
MAX_PRODUCT_POWER = 32

_C_ARRAYS: ContextVar[dict | None] = ContextVar("lagrange_gen_c_arrays", default=None)
"""While :func:`collect_c_arrays` runs: ``{(ctype, values): name}`` of the constant arrays printed."""


@contextmanager
def collect_c_arrays() -> Iterator[dict]:
    """Collect the constant arrays that functions print through :meth:`CPrinter.c_array`.

    Yields ``{(ctype, values): name}`` (insertion order = first use): the code generator defines
    each once at module level (``lg_data.c``), and every call site reads it by ``name``.
    """
    arrays: dict = {}
    token = _C_ARRAYS.set(arrays)
    try:
        yield arrays
    finally:
        _C_ARRAYS.reset(token)


class CythonPrinter(C99CodePrinter):
    """C99 printer emitting Cython-compatible expressions.

    Integer powers are products (``x*x*x``, ``1.0/(x*x)``), ``Piecewise`` becomes a
    conditional expression ``(a if c else b)``, logical operators are ``and``/``or``/``not``,
    and every symbol is printed through ``names`` (a plain-symbol -> C lvalue map).
    """

    def __init__(self, names: dict, settings: dict | None = None) -> None:
        super().__init__({"order": "none", **(settings or {})})  # args in their canonical order: no sort per Add/Mul
        self._names = names

    def parenthesize(self, item, level, strict=False):  # noqa: D102
        # an integer power printed as a product is parenthesised as a factor of a product: sympy's
        # printer gives it the precedence of a power, so x/y**2 would print as x/y*y
        if level in (PRECEDENCE["Mul"], PRECEDENCE["Add"]) and getattr(item, "is_Pow", False) and \
                item.exp.is_Integer and 1 < int(item.exp) <= MAX_PRODUCT_POWER:
            return f"({self._print(item)})"
        return super().parenthesize(item, level, strict)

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

    @staticmethod
    def c_array(ctype: str, values: tuple[str, ...]) -> str | None:
        """The module-level name of the constant array ``values`` (C literals of ``ctype``), or None.

        Inside :func:`collect_c_arrays` (the code generator), one name per distinct array, which
        a function's ``_ccode`` reads instead of printing a ``static const`` copy at every call
        site (a contact table's pieces: 10.8 MB of C for the freight car, one copy per call);
        elsewhere None: the function prints its array inline.
        """
        arrays = _C_ARRAYS.get()
        if arrays is None:
            return None
        key = (ctype, tuple(values))
        if key not in arrays:
            arrays[key] = f"lg_tab{len(arrays)}"
        return arrays[key]


#: functions printed as ``name(args)`` by :class:`FastCPrinter` (symengine class name -> C99 name)
_C_FUNCTIONS = {"sin": "sin", "cos": "cos", "tan": "tan", "asin": "asin", "acos": "acos", "atan": "atan",
                "atan2": "atan2", "sinh": "sinh", "cosh": "cosh", "tanh": "tanh", "asinh": "asinh",
                "acosh": "acosh", "atanh": "atanh", "log": "log", "floor": "floor", "ceiling": "ceil",
                "erf": "erf", "erfc": "erfc", "gamma": "tgamma", "loggamma": "lgamma"}
_REL = {"StrictLessThan": "<", "LessThan": "<=", "Equality": "==", "Unequality": "!="}
_P_OR, _P_AND, _P_REL, _P_ADD, _P_MUL, _P_POW, _P_FUNC, _P_ATOM = 20, 30, 35, 40, 50, 60, 70, 1000


class FastCPrinter:
    """Prints symengine expressions as plain C, as :class:`CPrinter` prints their sympy forms.

    Generation keeps the reduced expressions in symengine and prints them here, without the
    conversion back to sympy and sympy's printer (most of the generation time of a large model).
    The conventions are :class:`CPrinter`'s: integer powers up to :data:`MAX_PRODUCT_POWER` as
    products, ``1.0/(...)`` for negative ones, ``sqrt``/``cbrt``, ``c ? a : b`` conditionals,
    numbers as doubles, symbols through ``names`` (symbol name -> C lvalue).  A product is printed
    as ``sign numerator/denominator`` with the factors of negative exponent in the denominator,
    parenthesised whenever it has more than one factor or a factor printed as a product.  A node
    of any other kind (a function symengine holds but this printer does not know) is converted to
    sympy and printed by ``fallback`` (a :class:`CPrinter` with the same names).

    Parameters
    ----------
    names : dict
        Symbol name -> C lvalue.
    fallback : CPrinter
        The printer of the nodes this one does not know.
    """

    def __init__(self, names: dict, fallback: CPrinter) -> None:
        import symengine as se

        self.se = se
        self._names = names
        self._fallback = fallback
        self._memo: dict = {}

    # -- precedence, as sympy's printer assigns it to the same nodes ------------------------
    def prec(self, e) -> int:
        """The precedence of ``e`` (sympy's values: Add 40, Mul 50, Pow 60, function 70, atom 1000)."""
        se = self.se
        if isinstance(e, se.Add):
            return _P_ADD
        if isinstance(e, se.Mul):
            c = e.args[0]
            return _P_ADD if isinstance(c, se.Number) and c.is_negative else _P_MUL
        if isinstance(e, se.Pow):
            return _P_FUNC if e.args[0] == se.E else _P_POW
        if isinstance(e, (se.Integer, se.RealDouble)):
            return _P_ADD if e.is_negative else _P_ATOM
        if isinstance(e, se.Rational):
            return _P_ADD if e.is_negative else _P_MUL
        name = type(e).__name__
        if isinstance(e, se.Symbol) or name in ("Pi", "Exp1"):
            return _P_ATOM
        if name == "And":
            return _P_AND
        if name == "Or":
            return _P_OR
        if name in _REL:
            return _P_REL
        return _P_FUNC

    def paren(self, e, level: int) -> str:
        """``e`` printed, in parentheses if its precedence is at most ``level``."""
        s = self.doprint(e)
        return f"({s})" if self.prec(e) <= level else s

    def doprint(self, e) -> str:
        """The C text of the symengine expression ``e``."""
        r = self._memo.get(e)
        if r is None:
            r = self._memo[e] = self._print(e)
        return r

    __call__ = doprint

    def _print(self, e) -> str:  # noqa: C901 - one dispatch over the node kinds
        se = self.se
        if isinstance(e, se.Symbol):
            try:
                return self._names[e.name]
            except KeyError:
                raise BuildError(f"code generation: symbol {e} is not a coordinate, rate, input, parameter or time") from None
        if isinstance(e, se.Integer):
            v = int(e)
            return f"{v}.0" if abs(v) < 2**52 else repr(float(v))
        if isinstance(e, se.Rational):
            p, q = e.get_num_den()
            return f"({int(p)}.0/{int(q)}.0)"
        if isinstance(e, se.RealDouble):
            return repr(float(e))
        if isinstance(e, se.Add):
            return self._add(e)
        if isinstance(e, se.Mul):
            return self._mul(e)
        if isinstance(e, se.Pow):
            return self._pow(*e.args)
        name = type(e).__name__
        if name in _C_FUNCTIONS:
            return f"{_C_FUNCTIONS[name]}({', '.join(self.doprint(a) for a in e.args)})"
        if name == "Abs":
            return f"fabs({self.doprint(e.args[0])})"
        if name in ("Max", "Min"):
            out = self.doprint(e.args[0])
            for a in e.args[1:]:
                out = f"f{name.lower()}({out}, {self.doprint(a)})"
            return out
        if name == "sign":
            return CPrinter.SIGN.format(a=self.doprint(e.args[0]))
        if name == "Pi":
            return "M_PI"
        if name == "Exp1":
            return "M_E"
        if name in _REL:
            return f"{self.doprint(e.args[0])} {_REL[name]} {self.doprint(e.args[1])}"
        if name == "And":
            return "(" + CPrinter.AND.join(self.doprint(a) for a in e.args) + ")"
        if name == "Or":
            return "(" + CPrinter.OR.join(self.doprint(a) for a in e.args) + ")"
        if name == "Not":
            return CPrinter.NOT.format(self.doprint(e.args[0]))
        if name == "BooleanTrue":
            return CPrinter.TRUE
        if name == "BooleanFalse":
            return CPrinter.FALSE
        if name == "Piecewise":
            return self._piecewise(e.args)
        return self._fallback.doprint(sp.sympify(e))

    def _piecewise(self, args) -> str:
        pairs = list(zip(args[::2], args[1::2]))
        if pairs[-1][1] == self.se.true:
            out = self.doprint(pairs.pop()[0])
        else:
            out = "NAN"
        for e, c in reversed(pairs):
            out = CPrinter.ternary(self.doprint(c), self.doprint(e), out)
        return out

    def _add(self, e) -> str:
        parts: list[str] = []
        for term in e.args:
            t = self.doprint(term)
            if t.startswith("-"):
                sign, t = "-", t[1:]
            else:
                sign = "+"
            if self.prec(term) < _P_ADD:
                t = f"({t})"
            parts.extend((sign, t))
        first = parts.pop(0)
        return ("" if first == "+" else first) + " ".join(parts)

    def _mul(self, e) -> str:
        se = self.se
        args = list(e.args)
        sign = ""
        if isinstance(args[0], se.Number) and args[0].is_negative:
            c = -args[0]
            sign = "-"
            args = args[1:] if c == 1 else [c] + args[1:]
        num, den = [], []
        for a in args:
            if isinstance(a, se.Pow) and isinstance(a.args[1], se.Rational) and a.args[1].is_negative:
                den.append((a.args[0], -a.args[1]))
            else:
                num.append(a)
        if not num:
            num_s = ["1.0"]
        elif len(num) == 1 and sign:
            num_s = [self.paren(num[0], (_P_POW + _P_MUL) // 2)]
        else:
            num_s = [self.paren(a, _P_MUL) for a in num]
        out = sign + "*".join(num_s)
        if not den:
            return out
        den_s = [self._pow(b, x) if x != 1 else self.paren(b, _P_MUL) for b, x in den]
        if len(den) == 1 and (den[0][1] == 1 or not self._is_product_power(den[0][1])):
            return f"{out}/{den_s[0]}"
        return f"{out}/({'*'.join(den_s)})"

    def _is_product_power(self, x) -> bool:
        return isinstance(x, self.se.Integer) and 1 < abs(int(x)) <= MAX_PRODUCT_POWER

    def _pow(self, b, x) -> str:
        se = self.se
        if b == se.E:
            return f"exp({self.doprint(x)})"
        if isinstance(x, se.Integer) and 0 < abs(int(x)) <= MAX_PRODUCT_POWER:
            k = abs(int(x))
            base = self.paren(b, _P_MUL + 1)
            prod = "*".join([base] * k)
            return prod if x > 0 else f"1.0/({prod})"
        if x == se.Rational(1, 2):
            return f"sqrt({self.doprint(b)})"
        if x == se.Rational(-1, 2):
            return f"1.0/sqrt({self.doprint(b)})"
        if x == se.Rational(1, 3):
            return f"cbrt({self.doprint(b)})"
        xs = repr(float(x)) if isinstance(x, se.Rational) else self.doprint(x)
        return f"pow({self.doprint(b)}, {xs})"
