"""Switching relations of the force laws as event functions, and their modes (derivation stage).

Every condition of a ``Piecewise`` in the forcing, the element forces, the loads and the outputs
(``Max``, ``Min``, ``Abs``, ``sign`` and ``Heaviside`` are ``Piecewise`` there, see
:func:`lagrange_gen.backend.smooth_pieces`) that depends on the state, the inputs or the time
is a *switching relation* ``g_k(t, x) > 0`` (or ``>= 0``).  :func:`freeze_relations` gives each one

- an event function ``g_k`` (sign-normalised, so that ``g`` and ``-g`` are one relation), that
  the compiled integrators watch and locate (``templates/integrators.pyx.j2``), and
- a mode parameter ``m_k`` (an extra, trailing parameter of the EOM, default 0): the condition
  in the equations becomes ``s (m_k + (1 - m_k^2) g_k) > 0``.  With ``m_k = 0`` ("free") it is the
  original condition, so every tool that does not drive the modes (linearisation, static
  equilibrium, the numpy evaluator, ``fit``'s sensitivities) sees the equations as before; with
  ``m_k = +1`` or ``-1`` the relation is frozen to that side, and a step of the integrator
  integrates one smooth mode.  :func:`lagrange_gen.runtime.simulate` sets the modes from the
  initial state, stops each step at the located sign change and restarts in the new mode.

A relation that sits in the base of a fractional power (``max(0, d)^(3/2)``, Hertz) or in the
argument of ``log``/``asin``/``acos`` is located but not frozen: frozen on the contact side past
its root the base would be negative.  Such laws are C1 at the switch, so evaluating them freely
on both sides of it costs no accuracy.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import sympy as sp
from sympy.core.relational import Relational

from .backend import smooth_pieces
from .eom import EOM

__all__ = ["Relation", "freeze_relations", "MODE_PREFIX"]

#: Names of the mode parameters: ``MODE_PREFIX + str(k)``.
MODE_PREFIX = "lg_mode_"

_NONSMOOTH = (sp.Abs, sp.sign, sp.Heaviside, sp.Max, sp.Min)
_GT = (sp.StrictGreaterThan, sp.GreaterThan)
_LT = (sp.StrictLessThan, sp.LessThan)


@dataclass(frozen=True)
class Relation:
    """A switching relation of the equations.

    Attributes
    ----------
    index : int
        Position in ``eom.events`` (and of ``g`` in the compiled event functions).
    g : sympy.Expr
        The event function in plain symbols; the relation switches where it changes sign.
    mode : sympy.Symbol
        Its mode parameter (0 free, +1 frozen to ``g > 0``, -1 to ``g < 0``).
    name : str
        The element (or load, output) whose force holds it.
    close : int
        The sign of ``g`` on the side where the law's non-zero branch acts (a contact or gap
        closed); +1 when the law does not say.
    frozen : bool
        Whether the mode enters the equations (False: located and recorded only).
    """

    index: int
    g: sp.Expr
    mode: sp.Symbol
    name: str
    close: int = 1
    frozen: bool = True

    def kind(self, sign: float) -> str:
        """``"close"`` when the relation goes to its ``close`` side, else ``"open"``."""
        return "close" if sign * self.close > 0 else "open"


def _normal(r: Relational):
    """``(g, sgn, op)`` with the relation ``r`` equivalent to ``op(sgn * g, 0)``, ``op`` a greater-than."""
    if isinstance(r, _GT):
        g0, op = r.lhs - r.rhs, type(r)
    else:
        g0 = r.rhs - r.lhs
        op = sp.StrictGreaterThan if isinstance(r, sp.StrictLessThan) else sp.GreaterThan
    if g0.could_extract_minus_sign():
        return -g0, -1, op
    return g0, 1, op


def _relationals(expr) -> list:
    """The relationals of the ``Piecewise`` conditions of ``expr`` (each once, in a stable order)."""
    out: list = []
    seen: set = set()
    for pw in sorted(expr.atoms(sp.Piecewise), key=sp.default_sort_key):
        for _, cond in pw.args:
            if cond in (sp.true, sp.false):
                continue
            for r in sorted(cond.atoms(Relational), key=sp.default_sort_key):
                if isinstance(r, _GT + _LT) and r not in seen:
                    seen.add(r)
                    out.append(r)
    return out


def _unfreezable(expr) -> set:
    """Relationals inside the base of a fractional power or a ``log``/``asin``/``acos`` argument."""
    def restricted(e) -> list:
        """The arguments of ``e`` that must stay in a domain: fractional-power bases, log/asin/acos args."""
        out = [p.base for p in e.atoms(sp.Pow) if p.exp.is_number and not p.exp.is_Integer]
        return out + [f.args[0] for f in e.atoms(sp.log, sp.asin, sp.acos)]

    bad: set = set()
    for a in restricted(expr):
        bad |= a.atoms(Relational)
    for pw in expr.atoms(sp.Piecewise):  # a branch with a restricted argument: frozen past the switch it may leave the domain
        if any(restricted(e) for e, _ in pw.args):
            for _, cond in pw.args:
                bad |= cond.atoms(Relational)
    return bad


def _close_sides(expr, info: dict) -> dict:
    """For two-piece laws with one zero branch: the relational -> the sign of g where the other acts."""
    out: dict = {}
    for pw in expr.atoms(sp.Piecewise):
        if len(pw.args) != 2 or pw.args[1][1] != sp.true or not isinstance(pw.args[0][1], _GT + _LT):
            continue
        (e1, c1), (e2, _) = pw.args
        if (e1 == 0) == (e2 == 0):
            continue
        r = c1
        if r not in info:
            continue
        _, sgn, _ = _normal(r)
        out[r] = sgn if e2 == 0 else -sgn  # nonzero branch where the condition holds (sgn g > 0) or fails
    return out


def freeze_relations(eom: EOM) -> EOM:
    """Give every switching relation of ``eom`` an event function and a mode parameter (module docstring).

    Returns the same EOM, changed in place: the element forces and outputs with ``Max``, ``Min``,
    ``Abs``, ``sign``, ``Heaviside`` written as ``Piecewise``, every frozen condition rewritten over
    its mode, the mode parameters appended to ``eom.params`` (defaults 0) and ``eom.events`` set
    (a tuple of :class:`Relation`).  A model without switching relations is left as it was.
    """
    params = set(eom.params)
    elements = {k: (replace(v, force=smooth_pieces(v.force)) if v.force.has(*_NONSMOOTH) else v)
                for k, v in eom.elements.items()}
    outputs = {k: (smooth_pieces(sp.sympify(v)) if sp.sympify(v).has(*_NONSMOOTH) else sp.sympify(v))
               for k, v in eom.outputs.items()}
    sources: list = [(f"element {k}", k, v.force) for k, v in elements.items()]
    sources += [(f"load {k}", k, smooth_pieces(v.force)) for k, v in eom.loads.items()]
    sources += [(f"output {k}", k, v) for k, v in outputs.items()]
    sources += [("forcing", "forcing", e) for e in eom.forcing]
    info: dict = {}  # relational -> (key of g, name)
    keys: dict = {}  # normalised g -> index
    gs: list = []
    names: list = []
    closes: dict = {}
    bad: set = set()
    for _, name, e in sources:
        if not e.has(sp.Piecewise):
            continue
        bad |= _unfreezable(e)
        for r in _relationals(e):
            g, _, _ = _normal(r)
            if not (g.free_symbols - params):
                continue  # a condition on parameters alone never switches during a run
            if g not in keys:
                keys[g] = len(gs)
                gs.append(g)
                names.append(name)
            info[r] = keys[g]
        for r, side in _close_sides(e, info).items():
            closes.setdefault(info[r], side)
    if not gs:
        eom.events = ()
        return eom
    observe = {info[r] for r in bad if r in info}
    modes = [sp.Symbol(f"{MODE_PREFIX}{k}", real=True) for k in range(len(gs))]
    repl: dict = {}
    for r, k in info.items():
        if k in observe:
            continue
        g, sgn, op = _normal(r)
        m = modes[k]
        repl[r] = op(sgn * (m + (1 - m ** 2) * gs[k]), 0)

    def put(e):
        return e.xreplace(repl) if repl and e.has(sp.Piecewise) else e

    eom.forcing = eom.forcing.applyfunc(put)
    eom.elements = {k: (replace(v, force=put(v.force)) if v.force.has(sp.Piecewise) else v) for k, v in elements.items()}
    eom.outputs = {k: put(v) for k, v in outputs.items()}
    eom.params = tuple(eom.params) + tuple(modes)
    eom.defaults = {**eom.defaults, **{m: 0.0 for m in modes}}
    eom.events = tuple(Relation(k, gs[k], modes[k], names[k], closes.get(k, 1), k not in observe)
                       for k in range(len(gs)))
    return eom
