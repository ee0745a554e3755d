"""Derivation: Lagrange's equations of the second kind with Rayleigh dissipation.

For the independent coordinates q left after the constraints are substituted,

    d/dt(dT/dq') - dT/dq + dV/dq + dD/dq' = Q,

with ``Q_i = -sum_e F_e dd_e/dq_i + sum_l F_l dr_l/dq_i`` from the named
elements (force ``F_e = k d + c d' + f(d, d')`` on deflection ``d_e``) and loads
(force ``F_l`` along ``r_l``).  The equations are put in the form
``M(q) q'' = f(q, q', u, t)`` with ``M_ij = d^2 T / dq_i' dq_j'`` (never
inverted symbolically), then reduced (:mod:`lagrange_gen.derivation.reduce`).
"""
from __future__ import annotations

import time

import sympy as sp

from lagrange_gen.derivation.constraints import eliminate
from lagrange_gen.derivation.eom import EOM, ElementTerms, LoadTerms, Removed
from lagrange_gen.common.errors import DerivationError, ModelError
from lagrange_gen.definition.model import ConstraintForce, ElementForce, Model
from lagrange_gen.derivation.multipliers import check_rank, constraint_rows
from lagrange_gen.definition.quadratic import form_rows
from lagrange_gen.components._dry_friction import StickSlip
from lagrange_gen.derivation.nonsmooth import freeze_relations, friction_symbol
from lagrange_gen.derivation.reduce import classify_massless
from lagrange_gen.definition.symbolic import T, SymbolTable
from lagrange_gen.derivation.differentiate import to_fast, to_sympy

__all__ = ["derive"]

_SHARED_FORCE_ROWS = 16
"""An element whose deflection involves more coordinates than this enters the equations as one
shared sympy force object times its lever in each row: converting every row back from the fast
backend would rebuild (and re-ask sympy's assumptions about) a copy of the force per row,
``O(rows x size)`` sympy work, the cost of moving contacts on modal rails (issue 13)."""


def _fmt(c) -> str:
    return c.func.__name__


class _Fast:
    """Backend (symengine) view of the plain symbols, with the total time derivative."""

    def __init__(self, table: SymbolTable, qs, us, accs) -> None:
        self.table = table
        self.plain_qs = list(qs)
        self.qs = [to_fast(s) for s in qs]
        self.us = [to_fast(s) for s in us]
        self.t = to_fast(T)
        rate = {}
        for sym, r in table._rate.items():
            rate[to_fast(sym)] = to_fast(r)
        self.rate = rate
        self.acc = {to_fast(s) for s in table._accels}
        self.coord_acc = {to_fast(a) for a in accs}

    def __call__(self, expr):
        return to_fast(expr)

    def dt(self, e, skip_acc: bool = False):
        """Total time derivative; with ``skip_acc`` the coordinate-acceleration terms are left out."""
        syms = e.free_symbols
        out = e.diff(self.t) if self.t in syms else 0
        for s in syms:
            if s in self.acc:
                raise ModelError(f"an expression needs a third time derivative of {self.table._back.get(to_sympy(s), s)}")
            r = self.rate.get(s)
            if r is None or (skip_acc and r in self.coord_acc):
                continue
            out = out + e.diff(s) * r
        return out


def derive(model: Model, *, check_mass: bool | None = None) -> EOM:
    """Derive the equations of motion of ``model``.

    Parameters
    ----------
    model : Model
        The model definition.
    check_mass : bool, optional
        Check numerically, at the default parameters, the mass matrix of the coordinates
        with inertia (:func:`lagrange_gen.derivation.reduce.check_mass_matrix`): at q = 0 and at generic
        configurations.  Singular everywhere (a missing inertia) or not positive definite
        (a negative mass) is an error; singular at q = 0 only (a coordinate singularity, such
        as the pole of a spherical pendulum) is a warning.  ``False`` skips the check.
        Default: the model's ``check_mass`` attribute (True unless the model file sets
        ``model.check_mass = False``).

    Returns
    -------
    EOM
        ``M(q) q'' = f(q, q', u, t)`` for the independent coordinates, plus the
        linearisation ``M q'' + C q' + K q = Q(t)`` (attributes ``M, C, K, Q``).

    Raises
    ------
    ModelError
        On an ill-posed model: kinetic energy not quadratic in the velocities, singular
        mass matrix (naming the coordinates), a massless coordinate that is neither
        damped nor linear, an element force used before its element exists.
    """
    if not isinstance(model, Model):
        raise ModelError(f"derive() takes a lagrange_gen.Model, got {type(model).__name__}")
    if not model.q:
        raise ModelError(f"model {model.name!r} declares no coordinates")
    t0 = time.perf_counter()
    table = SymbolTable.for_functions(model.q, model.u)
    elim = eliminate(model.constraints, table)
    sub = elim.mapping
    dep = set(elim.dependent)
    indep = tuple(c for c in model.q if c not in dep)
    if not indep:
        raise ModelError(f"model {model.name!r}: every coordinate is constrained; nothing is left to move")

    def conv(expr, where):
        e = table.to_internal(expr, where)
        return e.xreplace(sub) if sub else e

    Tk = conv(model.kinetic_energy, "the kinetic energy")
    V = conv(model.potential_energy, "the potential energy")
    Dd = conv(model.dissipation, "the dissipation function")

    qs = table.qs(indep)
    us = table.us(indep)
    accs = table.accs(indep)

    # everything that is differentiated goes through the fast backend --------
    F = _Fast(table, qs, us, accs)
    Tf, Vf, Df = F(Tk), F(V), F(Dd)

    elements, loads, Q = _generalised_forces(model, conv, F)
    M, f = _lagrange(F, Tf, Vf, Df, Q, indep, table)
    f = _add_quadratic_forms(f, model, indep, table, elim.expressions)
    rows = None
    if model.implicit_constraints:
        rows = constraint_rows(model.implicit_constraints, conv, table, qs, us, accs)
        check_rank(rows, qs, us, [table.w[f] for f in model.u],
                   list(model.params), model.defaults, model.name)
    outputs = _outputs(model, conv, elements, rows)

    removed = tuple(Removed(c, elim.expressions[c], "constraint") for c in elim.dependent)
    eom = EOM(
        name=model.name,
        table=table,
        q=indep,
        half_dof=(),
        inputs=model.u,
        params=model.params,
        defaults=model.defaults,
        free=model.free_parameters,
        mass=M,
        forcing=f,
        outputs=outputs,
        elements=elements,
        loads=loads,
        removed=removed,
        parameter_info=model.parameter_info,
        model=model,
        constraints=rows,
    )
    if check_mass is None:
        check_mass = bool(getattr(model, "check_mass", True))
    eom = classify_massless(eom, check_mass=check_mass)
    if not eom.q:
        gone = ", ".join(repr(getattr(r.coordinate.func, '__name__', str(r.coordinate))) for r in eom.removed
                         if r.reason != "constraint")
        why = ("it has no kinetic energy (model.kinetic_energy is 0) and no damping"
               if model.kinetic_energy == 0 else "no coordinate has inertia or damping")
        raise DerivationError(
            f"model {model.name!r} has no equation of motion left: {why}, so every coordinate ({gone}) was removed "
            f"as massless and static. Give the kinetic energy (model.kinetic_energy = ..., or Body objects) or "
            f"damping to the coordinates that move"
        )
    eom = freeze_relations(eom)  # stuck DryFriction contacts: more rows of the constraints' solve (codegen.spec.ContactSpec)
    eom.notes = eom.notes + (f"derived in {time.perf_counter() - t0:.3f} s",)
    return eom


def _add_quadratic_forms(f: sp.Matrix, model: Model, indep: tuple, table: SymbolTable, removed: dict) -> sp.Matrix:
    """Add the forces ``-s K q`` and ``-s C q'`` of the model's matrix quadratic forms to the forcing rows.

    The forms (:meth:`Model.quadratic_potential`, :meth:`Model.quadratic_dissipation`) are
    ``V += s q^T K q / 2`` and ``D += s q'^T C q' / 2`` with constant symmetric ``K``, ``C``:
    ``dV/dq = s K q`` and ``dD/dq' = s C q'`` are formed from the non-zeros
    (:func:`lagrange_gen.definition.quadratic.form_rows`), not by differentiation.
    """
    forms = getattr(model, "quadratic_forms", ())
    if not forms:
        return f
    rows = form_rows(forms, {c: i for i, c in enumerate(indep)}, table, removed)
    for i, terms in rows.items():
        f[i] = sp.Add(f[i], *terms)
    return f


_NON_SMOOTH = (sp.Abs, sp.sign, sp.Heaviside, sp.Max, sp.Min)
"""Functions the fast backend rewrites as ``Piecewise`` (:func:`lagrange_gen.derivation.differentiate.smooth_pieces`)."""


def _put_in(expr: sp.Expr, mapping: dict) -> sp.Expr:
    """``expr.xreplace(mapping)``, but a ``Max``/``Min`` whose arguments change is built unevaluated.

    sympy's ``Max(delta, 0)`` of a long ``delta`` (a moving contact's penetration, ``N`` modal
    terms) runs ``factor_terms`` and relational assumption queries on it to look for a
    simplification, seconds per contact at ``N = 100``, and finds none for a deflection of unknown
    sign; unevaluated it is the same object sympy returns when it finds none.  Used for every element
    law (a finite-element rail's moving contacts are one element per rail element, each ``Max``
    of a deflection over the element's nodes: seconds in all when evaluated).
    """
    memo: dict = {}

    def walk(e):
        if e in mapping:
            return mapping[e]
        if not e.args:
            return e
        r = memo.get(e)
        if r is None:
            args = [walk(a) for a in e.args]
            if all(a is b for a, b in zip(args, e.args)):
                r = e
            elif isinstance(e, (sp.Max, sp.Min)):
                r = e.func(*args, evaluate=False)
            else:
                r = e.func(*args)
            memo[e] = r
        return r

    return walk(expr)


def _linear_levers(d: sp.Expr, syms: list) -> list:
    """``-dd/ds`` for each ``s`` of ``syms`` read off the terms of ``d`` where ``d`` is linear in ``s``, else None.

    A moving contact's penetration ``z_w - sum_k sin(b_k (x0 + V t)) q_k`` gives the levers
    ``sin(b_k (x0 + V t))`` as the very sympy objects of ``d``: converting them back from the fast
    backend rebuilt each ``sin`` and re-ran sympy's evaluation of it (about 15 ms a mode).
    """
    want = set(syms)
    found: dict = {s: [] for s in syms}
    bad: set = set()
    for term in sp.Add.make_args(d):
        hit = term.free_symbols & want
        if not hit:
            continue
        if len(hit) > 1:
            bad |= hit
            continue
        s = hit.pop()
        if term == s:
            found[s].append(sp.S.One)
        elif term.is_Mul and sum(a == s for a in term.args) == 1 and not any(a.has(s) for a in term.args if a != s):
            found[s].append(sp.Mul(*[a for a in term.args if a != s]))
        else:
            bad.add(s)
    # a coefficient with a non-smooth function would reach the rows as the backend's Piecewise
    bad |= {s for s, cs in found.items() if any(c.has(*_NON_SMOOTH) for c in cs)}
    return [None if s in bad or not found[s] else -sp.Add(*found[s]) for s in syms]


def _generalised_forces(model: Model, conv, F: _Fast) -> tuple[dict, dict, list]:
    """Element and load terms, and their generalised forces ``Q_i``.

    An element of deflection ``d`` and force ``F_e = k d + c d' + F(d, d')`` gives
    ``Q_i = -F_e dd/dq_i``; a load ``F_l`` along ``r(q)`` gives ``Q_i = F_l dr/dq_i``.
    """
    qf = F.qs
    elements: dict[str, ElementTerms] = {}
    Q = [0] * len(qf)
    shared: list[list] = [[] for _ in qf]
    shared_forces: list = []
    for name, el in model.elements.items():
        d = conv(el.deflection, f"element {name!r} deflection")
        dfast = F(d)
        dsyms = dfast.free_symbols
        rows = [i for i, s in enumerate(qf) if s in dsyms]
        big = len(rows) > _SHARED_FORCE_ROWS
        vfast = F.dt(dfast)
        v = to_sympy(vfast)
        force = sp.S.Zero
        if el.stiffness is not None:
            force += el.stiffness * d
        if el.damping is not None:
            force += el.damping * v
        law = None
        if el.law is not None:
            # the law may use coordinates, rates and inputs besides (d, d'): convert those too
            law = conv(el.law, f"element {name!r} force law")
            law = _put_in(law, {el.law_args[0]: d, el.law_args[1]: v})
            if law.has(StickSlip):
                if not isinstance(law, StickSlip):
                    raise ModelError(f"element {name!r}: a DryFriction law cannot be combined with other terms in "
                                     f"one force expression; declare the other terms as their own element")
                force += friction_symbol(name)  # the friction force, given by its mode (lagrange_gen.derivation.nonsmooth)
            else:
                force += law
        elements[name] = ElementTerms(name, d, v, force, el.stiffness, el.damping, law)
        if big:
            # a force acting on many coordinates (a moving contact on a modal rail: N rows, each
            # with the N-term deflection inside the force): each row gets the one sympy force
            # object times its (small) lever, instead of N conversions of the force back from
            # the fast backend, each rebuilding it and re-asking sympy's assumptions
            levers = _linear_levers(d, [F.plain_qs[i] for i in rows])
            for k, i in enumerate(rows):
                shared[i].append(levers[k] if levers[k] is not None else to_sympy(-dfast.diff(qf[i])))
            shared_forces.append((to_sympy(F(force)), rows))  # as the rows would hold it (Max -> Piecewise)
            continue
        Ff = F(force)
        for i in rows:
            Q[i] = Q[i] - Ff * dfast.diff(qf[i])
    loads: dict[str, LoadTerms] = {}
    for name, ld in model.loads.items():
        r = conv(ld.along, f"load {name!r} displacement")
        Fl = conv(ld.force, f"load {name!r} force")
        loads[name] = LoadTerms(name, r, Fl)
        rf, Flf = F(r), F(Fl)
        rs = rf.free_symbols
        for i, s in enumerate(qf):
            if s in rs:
                Q[i] = Q[i] + Flf * rf.diff(s)
    return elements, loads, (Q, shared, shared_forces)


def _lagrange(F: _Fast, Tf, Vf, Df, Q: tuple, indep: tuple, table: SymbolTable) -> tuple[sp.Matrix, sp.Matrix]:
    """Lagrange's equations in the form ``M(q) q'' = f(q, q', u, t)``.

    ``Q = (fast, levers, forces)``: the generalised forces in the fast backend, and the element
    forces kept apart (:data:`_SHARED_FORCE_ROWS`) with their levers ``-dd/dq_i`` per row.

    ``M_ij = d2T/dq'_i dq'_j`` and ``f_i = Q_i - [d/dt(dT/dq'_i)]_(q''=0) + dT/dq_i - dV/dq_i - dD/dq'_i``.
    """
    Q, shared, shared_forces = Q
    qf, uf = F.qs, F.us
    n = len(qf)
    memo: dict = {}  # the rows share most subexpressions: each converted back to sympy once
    p = [Tf.diff(s) for s in uf]
    M = sp.zeros(n, n)
    uset = set(uf)
    for i in range(n):
        if p[i] == 0:
            continue
        for j in range(i, n):
            mij = p[i].diff(uf[j])
            if mij == 0:
                continue
            if mij.free_symbols & uset:
                raise ModelError(
                    f"the kinetic energy is not a quadratic form in the velocities: its coefficient of "
                    f"{_fmt(indep[i])}'*{_fmt(indep[j])}' depends on velocities ({table.to_user(to_sympy(mij))}); "
                    f"T must be (1/2) q'^T M(q) q' plus terms linear in q' and terms free of q'"
                )
            M[i, j] = M[j, i] = to_sympy(mij, memo)
    f = sp.zeros(n, 1)
    Tq, Vq, Dq = Tf.free_symbols, Vf.free_symbols, Df.free_symbols
    for i in range(n):
        lhs = 0
        if p[i] != 0:
            lhs = lhs + F.dt(p[i], skip_acc=True)
        if qf[i] in Tq:
            lhs = lhs - Tf.diff(qf[i])
        if qf[i] in Vq:
            lhs = lhs + Vf.diff(qf[i])
        if uf[i] in Dq:
            lhs = lhs + Df.diff(uf[i])
        f[i] = to_sympy(Q[i] - lhs, memo)
    # the shared forces: F_e placed as one object, Q_i += F_e * (-dd_e/dq_i)
    fsym = [sp.Dummy(f"F{k}") for k in range(len(shared_forces))]
    for k, (force, rows) in enumerate(shared_forces):
        for i in rows:
            f[i] = f[i] + fsym[k] * shared[i].pop(0)
    if shared_forces:
        f = f.xreplace({s: force for s, (force, _) in zip(fsym, shared_forces)})
    return M, f


def _outputs(model: Model, conv, elements: dict, rows=None) -> dict:
    """The outputs in internal symbols, with ``force_of(name)`` replaced by the element's force and
    ``constraint_force(name)`` by the multiplier's symbol (:func:`lagrange_gen.derivation.multipliers.lambda_symbol`)."""
    outputs = {}
    lams = dict(zip(rows.names, rows.lams)) if rows is not None else {}
    for name, expr in model.outputs.items():
        cforces = expr.atoms(ConstraintForce)
        if cforces:
            crepl = {}
            for cf in cforces:
                cn = cf.args[0].name
                if cn not in lams:
                    raise ModelError(f"output {name!r} uses constraint_force({cn!r}), but model {model.name!r} has no "
                                     f"implicit constraint {cn!r}; implicit constraints: {', '.join(lams) or 'none'} "
                                     f"(model.constrain(dep, expr) removes a coordinate and has no multiplier)")
                crepl[cf] = lams[cn]
            expr = expr.xreplace(crepl)
        forces = expr.atoms(ElementForce)
        repl = {}
        for fo in forces:
            en = fo.args[0].name
            if en not in elements:
                raise ModelError(f"output {name!r} uses force_of({en!r}), but model {model.name!r} has no element "
                                 f"{en!r}; elements: {', '.join(elements) or 'none'}")
            repl[fo] = sp.Dummy(en)
        e = conv(expr.xreplace(repl) if repl else expr, f"output {name!r}")
        if repl:
            e = e.xreplace({dm: elements[fo.args[0].name].force for fo, dm in repl.items()})
        outputs[name] = e
    return outputs
