"""Generation through symengine (its build speed): printing from symengine, the inertia strings, the template cache.

The emitted code changes only in form (term order); what it computes must not.  The printers are
checked by evaluating their C text (no conditionals in these cases, so it is also Python) against
the expression's own value, including the quotients by integer powers, which sympy's code printer
printed as ``x/y*y``.
"""
from __future__ import annotations

import math
import re

import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen.definition.symbolic import T as _symT
from lagrange_gen.codegen import emit
from lagrange_gen.codegen.printer import CPrinter, FastCPrinter

se = pytest.importorskip("symengine")

_C_MATH = {"sin": math.sin, "cos": math.cos, "tan": math.tan, "exp": math.exp, "log": math.log,
           "sqrt": math.sqrt, "cbrt": lambda v: math.copysign(abs(v) ** (1 / 3), v), "pow": math.pow,
           "fabs": math.fabs, "fmax": max, "fmin": min, "atan2": math.atan2, "tanh": math.tanh,
           "atan": math.atan, "M_PI": math.pi, "M_E": math.e}

X, Y, Z = sp.symbols("x y z")
VALUES = {"x": 0.7, "y": -1.3, "z": 2.1}
CASES = [X / Y**2, X / (Y**2 * Z), -X / Y**3, 1 / Y**2, Y / sp.cos(X)**2, -2 * X * Y / (Z + 1)**2,
         X * Y**2 - Z, sp.Rational(-1, 3) * X + sp.Rational(5, 2) / Z, sp.sqrt(Z) / Y**5, (X * Y)**-3,
         X**sp.Rational(3, 2) / Y, Z**sp.Rational(-3, 2) * X, sp.exp(-X) * sp.pi / (Y * Z), sp.Abs(Y) / Z**2,
         sp.atan2(Y, X) - sp.Max(X, Z) / sp.Min(Y, Z), -(X + Y) / (X - Z)**4, 2.5 * X / (3 * Y),
         1 / (1 + X**2)**2, -1 / Y, sp.tanh(X) ** 3 / (Y**2 * Z**3)]


def _c_value(text: str) -> float:
    env = dict(_C_MATH, x=VALUES["x"], y=VALUES["y"], z=VALUES["z"])
    return float(eval(text, {"__builtins__": {}}, env))  # noqa: S307 - the C of arithmetic only


@pytest.mark.parametrize("expr", CASES, ids=[str(c) for c in CASES])
def test_fast_printer_computes_the_expression(expr):
    names = {s: s.name for s in (X, Y, Z)}
    fast = FastCPrinter({s.name: s.name for s in (X, Y, Z)}, CPrinter(names))
    expected = float(expr.subs({X: VALUES["x"], Y: VALUES["y"], Z: VALUES["z"]}))
    text = fast.doprint(se.sympify(expr))
    assert _c_value(text) == pytest.approx(expected, rel=1e-13), text
    # the sympy printer (the fallback path) computes the same
    assert _c_value(CPrinter(names).doprint(expr)) == pytest.approx(expected, rel=1e-13)


def test_fast_printer_quotient_by_a_power_is_parenthesised():
    fast = FastCPrinter({"x": "x", "y": "y"}, CPrinter({X: "x", Y: "y"}))
    assert fast.doprint(se.sympify(X / Y**2)) == "x/(y*y)"
    assert CPrinter({X: "x", Y: "y"}).doprint(X / Y**2) == "x/(y*y)"


def test_fast_printer_conditionals_and_unknown_symbols():
    fast = FastCPrinter({"x": "x[0]", "y": "y"}, CPrinter({X: "x[0]", Y: "y"}))
    pw = se.sympify(sp.Piecewise((X, X < Y), (Y**2, True)))
    assert fast.doprint(pw) == "((x[0] < y) ? (x[0]) : (y*y))"
    with pytest.raises(lg.BuildError, match="symbol z"):
        fast.doprint(se.sympify(X + Z))


def test_generated_bodies_use_no_sympy_round_trip(eoms):
    """The elimination keeps symengine's expressions (nothing converted back before printing)."""
    from lagrange_gen.codegen.cse import reduce_groups
    from lagrange_gen.codegen.layout import StateLayout
    from lagrange_gen.codegen.sections import _equations

    eom = eoms("quarter_car")
    lay = StateLayout.from_eom(eom)
    eq = _equations(eom, lay)
    syms = [_symT, *eom.qs, *eom.us, *eom.accs, *eom.ws, *eom.wds, *eom.wdds, *eom.params]
    rd, fast = reduce_groups(eq["groups"], None, list(eom.params), lay.nf, True, syms)
    assert fast
    assert rd.red["f"] and all(isinstance(e, se.Basic) for e in rd.red["f"])
    assert rd.rrep and all(isinstance(e, se.Basic) for _, e in rd.rrep)


def test_inertia_strings_are_the_readable_entries(eoms):
    """Each inertia string parses back to the mass-matrix entry in display symbols."""
    from lagrange_gen.codegen.sections import _inertia_entries
    from lagrange_gen.derivation.inspection import readable

    eom = eoms("double_pendulum")
    entries = _inertia_entries(eom)
    names = [c.func.__name__ for c in eom.q]
    assert entries
    for a, b, text in entries:
        i, j = names.index(a), names.index(b)
        want = readable(eom.table.to_user(eom.mass[i, j]))
        got = sp.sympify(eval(text), locals={s.name: s for s in want.free_symbols})  # noqa: S307 - a repr of a str
        assert sp.simplify(got - want) == 0


def test_templates_compiled_once_into_the_cache(tmp_path, monkeypatch, eoms):
    """The compiled templates are kept (Jinja2's bytecode cache) and give the same text; a damaged
    cache entry is ignored."""
    monkeypatch.setenv("LAGRANGE_GEN_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(emit, "_ENV", None)
    eom = eoms("oscillator")
    first = lg.codegen.generate(eom)
    cached = sorted((tmp_path / "jinja").iterdir())
    assert cached, "no compiled template was kept"
    monkeypatch.setattr(emit, "_ENV", None)
    assert lg.codegen.generate(eom).source == first.source
    for p in cached:
        p.write_bytes(b"garbage")
    monkeypatch.setattr(emit, "_ENV", None)
    again = lg.codegen.generate(eom)
    assert again.source == first.source and again.c_sources == first.c_sources
    assert re.search(r"x\[\d\]", first.c_sources["lg_rhs.c"])
