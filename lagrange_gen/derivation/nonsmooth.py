"""Switching relations of the force laws as event functions, and their modes (derivation stage).

Every condition of a ``Piecewise`` in the forcing, the element forces, the loads and the outputs
(``Max``, ``Min``, ``Abs``, ``sign`` and ``Heaviside`` are ``Piecewise`` there, see
:func:`lagrange_gen.derivation.differentiate.smooth_pieces`) that depends on the state, the inputs or the time
is a *switching relation* ``g_k(t, x) > 0`` (or ``>= 0``).  :func:`freeze_relations` gives each one

- an event function ``g_k`` (sign-normalised, so that ``g`` and ``-g`` are one relation), that
  the compiled integrators watch and locate (``templates/integrators.pyx.j2``), and
- a mode parameter ``m_k`` (an extra, trailing parameter of the EOM, default 0): the condition
  in the equations becomes ``s (m_k + (1 - m_k^2) g_k) > 0``.  With ``m_k = 0`` ("free") it is the
  original condition, so every tool that does not drive the modes (linearisation, static
  equilibrium, the numpy evaluator, ``fit``'s sensitivities) sees the equations as before; with
  ``m_k = +1`` or ``-1`` the relation is frozen to that side, and a step of the integrator
  integrates one smooth mode.  :func:`lagrange_gen.runtime.simulate.simulate` sets the modes from the
  initial state, stops each step at the located sign change and restarts in the new mode.

A relation that sits in the base of a fractional power (``max(0, d)^(3/2)``, Hertz) or in the
argument of ``log``/``asin``/``acos`` is located but not frozen: frozen on the contact side past
its root the base would be negative.  Such laws are C1 at the switch, so evaluating them freely
on both sides of it costs no accuracy.  Their ``Piecewise`` conditions and the power's base are two
different sums here; the code generator rewrites the condition over the base
(:mod:`lagrange_gen.codegen.domains`), so that at a restart on the switch (``|d|`` at round-off)
the branch is never taken with a negative computed base.

Each ``components.DryFriction`` contact adds two relations: its rate ``v`` (watched while it slips)
and its stick relation ``g = F_s (1 + STICK_RTOL) + STICK_ATOL - |lam|`` (watched while it is
stuck).  A stuck contact holds while ``g >= 0``: its force within the static limit up to the band
``STICK_RTOL F_s + STICK_ATOL`` that the consistency checks at a switch allow (with equal static
and kinetic limits the force needed at the switch is the limit itself, and a slip there has no
acceleration of either sign).  The relation's zero is that same bound, so a contact stuck inside the
band does not see its relation already switched at the restart, and one that slips from the band's
edge does so with an acceleration ``(|lam| - F_k) / m`` of at least ``STICK_RTOL F_s / m``, not a
round-off: without the band in the relation, a wedge whose needed force crosses its limit slowly
sticks and slips every 1e-13 s, an event storm (the freight car's ramp-down, issue 26).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import sympy as sp
from sympy.core.relational import Relational

from lagrange_gen.derivation.differentiate import smooth_pieces
from lagrange_gen.derivation.eom import EOM, MODE_PREFIX
from lagrange_gen.common.errors import ModelError

__all__ = ["Relation", "Contact", "freeze_relations", "friction_symbol", "MODE_PREFIX", "STICK_RTOL", "STICK_ATOL"]

#: a stuck contact holds while its force is within the static limit times (1 + STICK_RTOL), plus STICK_ATOL N:
#: the zero of its stick relation (module docstring)
STICK_RTOL, STICK_ATOL = 1e-9, 1e-12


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
    role: str = ""
    contact: int = -1

    def kind(self, sign: float) -> str:
        """``"close"`` when the relation goes to its ``close`` side, else ``"open"``."""
        return "close" if sign * self.close > 0 else "open"


@dataclass(frozen=True)
class Contact:
    """A :class:`~lagrange_gen.components.DryFriction` element: its stuck row and its modes.

    Attributes
    ----------
    name : str
        The element.
    index : int
        Position in ``eom.contacts`` (and of its multiplier ``c->lam[index]`` in generated code).
    rate, static, kinetic : sympy.Expr
        The element's rate ``v = G q' + b`` and its limits ``F_s``, ``F_k`` (free, plain symbols).
    G : tuple
        ``dv/dq'_f`` (one entry per coordinate with inertia): the row of the stuck constraint.
    gamma : sympy.Expr
        ``-(dv/dq q' + dv/dt)`` (inputs' rates included): stuck, ``G q''_f = gamma``.
    stick, lam : sympy.Symbol
        The stick parameter (1 stuck, 0 not) and the multiplier's symbol (the friction force while stuck).
    rate_relation, stick_relation : int
        Indices in ``eom.events`` of ``g = v`` (watched while slipping, its mode the slip direction)
        and ``g = F_s (1 + STICK_RTOL) + STICK_ATOL - |lam|`` (watched while stuck: it holds while
        ``g >= 0``).
    """

    name: str
    index: int
    rate: sp.Expr
    static: sp.Expr
    kinetic: sp.Expr
    G: tuple
    gamma: sp.Expr
    stick: sp.Symbol
    lam: sp.Symbol
    rate_relation: int
    stick_relation: int


def friction_symbol(name: str) -> sp.Symbol:
    """The placeholder of a DryFriction element's force in the derived forcing (replaced here)."""
    return sp.Symbol(f"lg_friction_{name}", real=True)


def _contact_rows(eom: EOM, name: str, v: sp.Expr) -> tuple[tuple, sp.Expr]:
    """``G = dv/dq'_f`` and ``gamma = -(dv/dq q' + dv/dt)`` of a DryFriction rate ``v`` (ModelError if
    ``v`` involves a half-DOF rate or is not linear in the rates)."""
    qs, us = eom.qs, eom.us
    half = set(eom.half_dof)
    full = [i for i, c in enumerate(eom.q) if c not in half]
    for i, c in enumerate(eom.q):
        if c in half and v.has(us[i]):
            raise ModelError(f"element {name!r}: DryFriction on a deflection that moves a half DOF "
                             f"({c.func.__name__}, no inertia) is not supported: its stuck state needs inertia")
    G = tuple(sp.diff(v, us[i]) for i in full)
    if any(sp.diff(gi, u) != 0 for gi in G for u in us):
        raise ModelError(f"element {name!r}: the DryFriction rate is not linear in the velocities")
    gamma = sum((sp.diff(v, qs[i]) * us[i] for i in range(len(qs)) if v.has(qs[i])), sp.S.Zero)
    for w, wd, wdd in zip(eom.ws, eom.wds, eom.wdds):
        gamma += sp.diff(v, w) * wd + sp.diff(v, wd) * wdd
    gamma += sp.diff(v, eom.t)
    return G, -gamma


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
        # a base positive for every value of its symbols (1 + f^2, f real) stays in its domain frozen
        out = [p.base for p in e.atoms(sp.Pow) if p.exp.is_number and not p.exp.is_Integer and not p.base.is_positive]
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


def _check_limits(eom: EOM, name: str, fs: sp.Expr, fk: sp.Expr) -> None:
    """Limits of a DryFriction element at the default parameters: finite, >= 0 and static >= kinetic."""
    ps = set(eom.params)
    vals = {}
    for what, e in (("static", fs), ("kinetic", fk)):
        if e.free_symbols <= ps:
            x = float(e.xreplace({p: eom.defaults[p] for p in e.free_symbols}))
            if not (x == x and abs(x) != float("inf")) or x < 0:
                raise ModelError(f"element {name!r}: the DryFriction {what} limit is {x:g} at the default parameters; "
                                 f"it must be finite and non-negative")
            vals[what] = x
    if len(vals) == 2 and vals["static"] < vals["kinetic"]:
        raise ModelError(f"element {name!r}: the DryFriction static limit {vals['static']:g} is below the kinetic "
                         f"one {vals['kinetic']:g} at the default parameters; static >= kinetic")


def _identically_zero(g: sp.Expr) -> bool:
    """Whether the switching function ``g`` is identically zero (it would never switch).

    A value at two sets of irrational-ish sample values that is clearly nonzero settles it at once;
    only a ``g`` that vanishes there (or cannot be evaluated) is expanded, as before.  Above 200
    operations ``g`` is taken as nonzero without expanding.
    """
    if sp.count_ops(g) >= 200:
        return False
    syms = sorted(g.free_symbols, key=lambda x: x.name)
    terms = sp.Add.make_args(g)
    for base in (0.6180339887, 1.4142135623):
        vals = {x: sp.Float(base + 0.0731 * k, 30) for k, x in enumerate(syms)}
        try:
            parts = [a.xreplace(vals).evalf(30) for a in terms]
            total = complex(sp.Add(*parts).evalf(30))
            size = sum(abs(complex(x)) for x in parts)
        except (TypeError, ValueError):
            break
        # 30 digits: a sum that cancels to zero leaves far less than 1e-20 of its terms' size
        if abs(total) > 1e-20 * max(1.0, size):
            return False
    return sp.expand(g) == 0


def freeze_relations(eom: EOM) -> EOM:
    """Give every switching relation of ``eom`` an event function and a mode parameter (module docstring).

    Returns the same EOM, changed in place: the element forces and outputs with ``Max``, ``Min``,
    ``Abs``, ``sign``, ``Heaviside`` written as ``Piecewise``, every frozen condition rewritten over
    its mode, the mode parameters appended to ``eom.params`` (defaults 0) and ``eom.events`` set
    (a tuple of :class:`Relation`).  A model without switching relations is left as it was.
    """
    from lagrange_gen.components._dry_friction import StickSlip

    params = set(eom.params)
    fric = [(k, v) for k, v in eom.elements.items() if isinstance(v.law, StickSlip)]
    limits = {}
    for k, el in fric:
        rate, fs, fk = el.law.args
        _check_limits(eom, k, fs, fk)
        limits[k] = (rate, smooth_pieces(fs), smooth_pieces(fk))
    elements = {k: (replace(v, force=smooth_pieces(v.force)) if v.force.has(*_NONSMOOTH) else v)
                for k, v in eom.elements.items()}
    outputs = {k: (smooth_pieces(sp.sympify(v)) if sp.sympify(v).has(*_NONSMOOTH) else sp.sympify(v))
               for k, v in eom.outputs.items()}
    sources: list = [(f"element {k}", k, v.force) for k, v in elements.items()]
    sources += [(f"element {k}", k, e) for k, (_, fs, fk) in limits.items() for e in (fs, fk)]
    sources += [(f"load {k}", k, smooth_pieces(v.force)) for k, v in eom.loads.items()]
    sources += [(f"output {k}", k, v) for k, v in outputs.items()]
    sources += [("forcing", "forcing", e) for e in eom.forcing]
    info: dict = {}  # relational -> (key of g, name)
    keys: dict = {}  # normalised g -> index
    gs: list = []
    names: list = []
    closes: dict = {}
    bad: set = set()
    never: set = set()  # normalised g that never switch (on parameters alone, or identically zero)
    for _, name, e in sources:
        if not e.has(sp.Piecewise):
            continue
        bad |= _unfreezable(e)
        for r in _relationals(e):
            if r in info:
                continue
            g, _, _ = _normal(r)
            if g in never:
                continue
            if g not in keys:
                if not (g.free_symbols - params) or _identically_zero(g):
                    # a condition on parameters alone never switches during a run; an identically
                    # zero one never switches either (kept as the free condition)
                    never.add(g)
                    continue
                keys[g] = len(gs)
                gs.append(g)
                names.append(name)
            info[r] = keys[g]
        for r, side in _close_sides(e, info).items():
            closes.setdefault(info[r], side)
    if not gs and not fric:
        eom.events = ()
        eom.contacts = ()
        return eom
    observe = {info[r] for r in bad if r in info}
    # each contact: its rate relation (frozen: the slip direction) and its stick relation (located only)
    nrel = len(gs)
    cinfo = []
    for j, (k, _) in enumerate(fric):
        rate, fs, fk = limits[k]
        lam = sp.Symbol(f"lg_lam_{j}", real=True)
        cinfo.append((k, j, rate, fs, fk, lam, len(gs), len(gs) + 1))
        gs += [rate, fs * (1 + sp.Float(STICK_RTOL)) + sp.Float(STICK_ATOL) - sp.Abs(lam)]
        names += [k, k]
        observe.add(len(gs) - 1)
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

    slip, total, contacts, sticks = {}, {}, [], []
    for k, j, rate, fs, fk, lam, kv, ks in cinfo:
        m, st = modes[kv], sp.Symbol(f"lg_stick_{j}", real=True)
        z = m + (1 - m ** 2) * rate
        sgn = sp.Piecewise((1, z > 0), (-1, z < 0), (0, True))
        fslip = (1 - st) * put(fk) * sgn
        slip[friction_symbol(k)] = fslip
        total[friction_symbol(k)] = fslip + st * lam
        G, gamma = _contact_rows(eom, k, rate)
        contacts.append(Contact(k, j, rate, fs, fk, G, gamma, st, lam, kv, ks))
        sticks.append(st)
    eom.forcing = eom.forcing.applyfunc(put)
    eom.elements = {k: (replace(v, force=put(v.force)) if v.force.has(sp.Piecewise) else v) for k, v in elements.items()}
    eom.outputs = {k: put(v) for k, v in outputs.items()}
    if fric:
        by_name = {k.name: v for k, v in slip.items()}  # the forcing's placeholders came back from the fast backend
        fsyms = set().union(*(e.free_symbols for e in eom.forcing)) if len(eom.forcing) else set()
        eom.forcing = eom.forcing.xreplace({s: by_name[s.name] for s in fsyms if s.name in by_name})
        eom.elements = {k: replace(v, force=v.force.xreplace(total)) for k, v in eom.elements.items()}
        eom.outputs = {k: sp.sympify(v).xreplace(total) for k, v in eom.outputs.items()}
    eom.params = tuple(eom.params) + tuple(modes) + tuple(sticks)
    eom.defaults = {**eom.defaults, **{m: 0.0 for m in modes + sticks}}
    roles = {kv: ("rate", j) for _, j, _, _, _, _, kv, _ in cinfo}
    roles.update({ks: ("stick", j) for _, j, _, _, _, _, _, ks in cinfo})
    eom.events = tuple(Relation(k, gs[k], modes[k], names[k], closes.get(k, 1), k not in observe,
                                *roles.get(k, ("", -1))) for k in range(len(gs)))
    eom.contacts = tuple(contacts)
    # what was derived from the forcing before (the half-DOF rows A, b of classify_massless) holds the
    # free conditions: drop it, so that the half-DOF rates see the modes too
    eom._cache = {}
    return eom
