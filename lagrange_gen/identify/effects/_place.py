"""Placing effects: one description, two targets (a :class:`~lagrange_gen.definition.model.Model` object, or model-file source).

A kind's law is a function of sympy objects (:class:`At`: the element's deflection ``d`` and rate
``v``, the site coordinate ``x``, the output ``y``, ...) returning a sympy expression.  The placing
code (:func:`~.base.attach`, :class:`~.superset.Superset`) talks to a *builder*:

* :class:`ObjectBuilder` adds parameters, coordinates, elements, loads and outputs to a ``Model``
  object, the way components attach (``model.element(...)``, ``model.load(...)``), with the
  law evaluated on the model's own expressions.  This is what ``fit`` compiles.
* :class:`SourceBuilder` evaluates the *same* law on placeholder symbols whose names are the
  model-file source of those objects (``d``, ``_lg_q['x']``, ``_lg_el.stiffness``) and prints the
  result (:class:`SourcePrinter`) as lines of a model file of the documented format: the
  ``model_augmented.py`` that reproduces the fitted model.

Because both run the same placing code and the same law, the written file derives to the
equations of the in-memory model (``tests/identify/test_effects_on_model_objects.py`` checks it).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import sympy as sp
from sympy.printing.precedence import precedence
from sympy.printing.str import StrPrinter

__all__ = ["At", "ObjectBuilder", "SourceBuilder", "SourcePrinter", "PREAMBLE", "to_source"]

#: lines that every block of written effect source relies on
PREAMBLE = ["import sympy as _lg_sp", "_lg_q = {_c.func.__name__: _c for _c in model.q}"]

#: the damping of the unit damper that makes an element kind's internal state a first-order state
STATE_DAMPING = 1


@dataclass
class At:
    """What a kind's law may use where it acts (sympy expressions; unused ones are None).

    Attributes
    ----------
    d, v : sympy.Expr
        Element kinds: the element's deflection and its rate.
    stiffness, damping : sympy.Expr or None
        Element kinds: the declared element's stiffness and damping expressions.
    s : tuple
        Element kinds with internal states (:attr:`~.base.EffectKind.states`): the state coordinates.
    x, xd : sympy.Expr
        Coordinate kinds: the site coordinate and its rate.
    z, zd : tuple
        Coordinate kinds with extra coordinates: those coordinates and their rates.
    t : sympy.Expr
        Time.
    y : sympy.Expr
        Output kinds: the channel's declared expression.
    """

    d: sp.Expr | None = None
    v: sp.Expr | None = None
    stiffness: sp.Expr | None = None
    damping: sp.Expr | None = None
    s: tuple = ()
    x: sp.Expr | None = None
    xd: sp.Expr | None = None
    z: tuple = ()
    zd: tuple = ()
    t: sp.Expr | None = None
    y: sp.Expr | None = None


class SourcePrinter(StrPrinter):
    """Python source of a sympy expression for a model file that imports sympy as ``_lg_sp``.

    Symbols print as their names (the placeholders are named by their source), functions as
    ``_lg_sp.<name>(...)``, rationals as ``_lg_sp.Rational(p, q)`` (never a Python float
    division), floats by ``repr`` (every bit kept), ``pi`` as ``_lg_sp.pi``.
    """

    def _print_Symbol(self, expr):
        return expr.name

    def _print_Function(self, expr):
        return f"_lg_sp.{expr.func.__name__}({', '.join(self._print(a) for a in expr.args)})"

    _print_Heaviside = _print_Function

    def _print_MinMaxBase(self, expr):
        return f"_lg_sp.{type(expr).__name__}({', '.join(self._print(a) for a in expr.args)})"

    _print_Max = _print_MinMaxBase
    _print_Min = _print_MinMaxBase

    def _print_Rational(self, expr):
        return f"_lg_sp.Rational({expr.p}, {expr.q})"

    def _print_Half(self, expr):
        return "_lg_sp.Rational(1, 2)"

    def _print_Float(self, expr):
        return repr(float(expr))

    def _print_Pi(self, expr):
        return "_lg_sp.pi"

    def _print_Exp1(self, expr):
        return "_lg_sp.E"

    def _print_Infinity(self, expr):
        return "_lg_sp.oo"

    def _print_Pow(self, expr, rational=False):
        b, e = expr.as_base_exp()
        prec = precedence(expr)
        return f"{self.parenthesize(b, prec, strict=True)}**{self.parenthesize(e, prec, strict=True)}"

    def _print_Relational(self, expr):
        return f"_lg_sp.{type(expr).__name__}({self._print(expr.lhs)}, {self._print(expr.rhs)})"

    def _print_Derivative(self, expr):
        raise TypeError(f"a derivative ({expr}) cannot be written as effect source: use the placeholders of At")

    def _print_Mul(self, expr):
        # a Rational coefficient printed as a division keeps an exact sympy Rational only when the
        # numerator is a sympy object: print it as a factor instead
        c, rest = expr.as_coeff_Mul()
        if isinstance(c, sp.Rational) and not isinstance(c, sp.Integer) and rest != 1:
            return f"{self._print_Rational(c)}*{self.parenthesize(rest, precedence(expr), strict=False)}"
        return super()._print_Mul(expr)


_PRINTER = SourcePrinter()


def to_source(expr) -> str:
    """Model-file source of ``expr`` (see :class:`SourcePrinter`)."""
    return _PRINTER.doprint(sp.sympify(expr))


def _sym(src: str) -> sp.Symbol:
    """A placeholder: a symbol named by its own source."""
    return sp.Symbol(src)


class ObjectBuilder:
    """Places effects on a :class:`~lagrange_gen.definition.model.Model` object (what ``fit`` compiles)."""

    source = False

    def __init__(self, model) -> None:
        self.model = model
        self.t = model.t
        self._q = {c.func.__name__: c for c in model.q}

    def par(self, name: str, value: float, free: bool = False):
        """Declare parameter ``name``; returns its symbol."""
        return self.model.parameter(name, float(value), free=bool(free))

    def num(self, value: float):
        """A fixed number in a law."""
        return sp.Float(float(value))

    def q(self, site: str) -> tuple:
        """``(coordinate, rate)`` of declared coordinate ``site``."""
        c = self._q[site]
        return c, c.diff(self.t)

    def element_at(self, el: str, states: tuple = ()) -> Callable:
        """``at(d, v)`` for a force law on element ``el``'s deflection."""
        e = self.model.elements[el]
        return lambda d, v: At(d=d, v=v, stiffness=e.stiffness, damping=e.damping, s=tuple(states), t=self.t)

    def element(self, name: str, el: str, force: Callable, states: tuple = ()) -> None:
        """Element ``name`` on ``el``'s deflection with ``force(at)``."""
        at = self.element_at(el, states)
        self.model.element(name, deflection=self.model.elements[el].deflection, force=lambda d, v: force(at(d, v)))

    def element_states(self, names: list[str], el: str, rates: Callable) -> tuple:
        """First-order internal states of an element kind: ``s_i' = rates(at)[i]``.

        Each state is a coordinate with no inertia, a unit damper (``STATE_DAMPING``) and the load
        ``STATE_DAMPING*rate`` along it: its equation ``0 = -s_i' + rate_i`` is linear in its rate,
        a half degree of freedom integrated as a first-order state (as the stateful components'
        internal nodes are).
        """
        s = tuple(self.model.coordinate(n) for n in names)
        D = self.model.elements[el].deflection
        at = At(d=D, v=D.diff(self.t), stiffness=self.model.elements[el].stiffness,
                damping=self.model.elements[el].damping, s=s, t=self.t)
        for n, si, r in zip(names, s, rates(at)):
            self.model.element(f"{n}_c", deflection=si, damping=STATE_DAMPING)
            self.model.load(f"{n}_drive", along=si, force=STATE_DAMPING * r)
        return s

    def coord_states(self, names: list[str]) -> tuple:
        """Extra coordinates of unit mass (kinetic energy ``z'^2/2`` each); returns ``(z, z')``."""
        z = tuple(self.model.coordinate(n) for n in names)
        self.model.kinetic_energy = self.model.kinetic_energy + sum(c.diff(self.t) ** 2 for c in z) / 2
        return z, tuple(c.diff(self.t) for c in z)

    def load(self, name: str, along, force) -> None:
        """Load ``name`` of ``force`` along ``along``."""
        self.model.load(name, along=along, force=force)

    def output(self, ch: str, term: Callable) -> None:
        """Add ``term(at)`` (``at.y`` the channel's declared expression) to output ``ch``."""
        self.model.outputs[ch] = self.model.outputs[ch] + term(At(y=self.model.outputs[ch], t=self.t))

    def delay(self, inp: str, tau) -> None:
        """Record the delay parameter of input ``inp`` (read by ``fit``'s simulator, not by the equations)."""
        self.model.input_delays = {**getattr(self.model, "input_delays", {}), inp: tau}


@dataclass
class SourceBuilder:
    """Writes the same placement as model-file lines (``lines``), on placeholder symbols."""

    lines: list = field(default_factory=list)
    source = True

    def __post_init__(self) -> None:
        self.t = _sym("model.t")

    def par(self, name: str, value: float, free: bool = False):
        v = f"_lg_{name}"
        self.lines.append(f"{v} = model.parameter({name!r}, {float(value)!r}, free={bool(free)})")
        return _sym(v)

    def num(self, value: float):
        return _sym(repr(float(value)))

    def q(self, site: str) -> tuple:
        return _sym(f"_lg_q[{site!r}]"), _sym(f"_lg_q[{site!r}].diff(model.t)")

    @staticmethod
    def _states(n: int, var: str = "s") -> tuple:
        return tuple(_sym(f"{var}[{i}]") for i in range(n))

    def element(self, name: str, el: str, force: Callable, states: tuple = ()) -> None:
        at = At(d=_sym("d"), v=_sym("v"), stiffness=_sym("_lg_el.stiffness"), damping=_sym("_lg_el.damping"),
                s=self._states(len(states)), t=self.t)
        bind = f", s={states[0].name.split('[')[0]}" if states else ""
        self.lines.append(f"model.element({name!r}, deflection=model.elements[{el!r}].deflection, "
                          f"force=lambda d, v, _lg_el=model.elements[{el!r}]{bind}: {to_source(force(at))})")

    def element_states(self, names: list[str], el: str, rates: Callable) -> tuple:
        var = f"_lg_s_{names[0]}"
        self.lines.append(f"{var} = tuple(model.coordinate(_n) for _n in {list(names)!r})")
        at = At(d=_sym("d"), v=_sym("v"), stiffness=_sym("_lg_el.stiffness"), damping=_sym("_lg_el.damping"),
                s=self._states(len(names)), t=self.t)
        ref = f"model.elements[{el!r}]"
        for i, (n, r) in enumerate(zip(names, rates(at))):
            self.lines.append(f"model.element({n + '_c'!r}, deflection={var}[{i}], damping={STATE_DAMPING!r})")
            self.lines.append(f"model.load({n + '_drive'!r}, along={var}[{i}], force=(lambda d, v, s, _lg_el={ref}: "
                              f"{STATE_DAMPING!r}*({to_source(r)}))({ref}.deflection, {ref}.deflection.diff(model.t), "
                              f"{var}))")
        return tuple(_sym(f"{var}[{i}]") for i in range(len(names)))

    def coord_states(self, names: list[str]) -> tuple:
        var = f"_lg_z_{names[0]}"
        self.lines.append(f"{var} = tuple(model.coordinate(_n) for _n in {list(names)!r})")
        self.lines.append(f"model.kinetic_energy = model.kinetic_energy + sum(_z.diff(model.t)**2 for _z in {var})/2")
        return (tuple(_sym(f"{var}[{i}]") for i in range(len(names))),
                tuple(_sym(f"{var}[{i}].diff(model.t)") for i in range(len(names))))

    def load(self, name: str, along, force) -> None:
        self.lines.append(f"model.load({name!r}, along={to_source(along)}, force={to_source(force)})")

    def output(self, ch: str, term: Callable) -> None:
        self.lines.append(f"model.outputs[{ch!r}] = (lambda y: y + {to_source(term(At(y=_sym('y'), t=self.t)))})"
                          f"(model.outputs[{ch!r}])")

    def delay(self, inp: str, tau) -> None:
        self.lines.append(f"model.input_delays = {{**getattr(model, 'input_delays', {{}}), {inp!r}: {to_source(tau)}}}"
                          f"  # the model sees {inp}(t - delay): shift that input column by the delay to simulate it")
