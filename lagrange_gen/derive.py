"""Derivation: Lagrange's equations of the second kind with Rayleigh dissipation.

For the independent coordinates q left after the constraints are substituted,

    d/dt(dT/dq') - dT/dq + dV/dq + dD/dq' = Q,

with ``Q_i = -sum_e F_e dd_e/dq_i + sum_l F_l dr_l/dq_i`` from the named
elements (force ``F_e = k d + c d' + f(d, d')`` on deflection ``d_e``) and loads
(force ``F_l`` along ``r_l``).  The equations are put in the form
``M(q) q'' = f(q, q', u, t)`` with ``M_ij = d^2 T / dq_i' dq_j'`` (never
inverted symbolically), then reduced (:mod:`lagrange_gen.reduce`).
"""
from __future__ import annotations

import time

import sympy as sp

from .constraints import eliminate
from .eom import EOM, ElementTerms, LoadTerms, Removed
from .errors import ModelError
from .model import ElementForce, Model
from .reduce import classify_massless
from .symbolic import T, SymbolTable
from .backend import to_fast, to_sympy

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
        with inertia (:func:`lagrange_gen.reduce.check_mass_matrix`): at q = 0 and at generic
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
    outputs = _outputs(model, conv, elements)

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
    )
    if check_mass is None:
        check_mass = bool(getattr(model, "check_mass", True))
    eom = classify_massless(eom, check_mass=check_mass)
    eom.notes = eom.notes + (f"derived in {time.perf_counter() - t0:.3f} s",)
    return eom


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
            law = conv(el.law, f"element {name!r} force law").xreplace({el.law_args[0]: d, el.law_args[1]: v})
            force += law
        elements[name] = ElementTerms(name, d, v, force, el.stiffness, el.damping, law)
        dsyms = dfast.free_symbols
        rows = [i for i, s in enumerate(qf) if s in dsyms]
        if len(rows) > _SHARED_FORCE_ROWS:
            # a force acting on many coordinates (a moving contact on a modal rail: N rows, each
            # with the N-term deflection inside the force): each row gets the one sympy force
            # object times its (small) lever, instead of N conversions of the force back from
            # the fast backend, each rebuilding it and re-asking sympy's assumptions
            for i in rows:
                shared[i].append(to_sympy(-dfast.diff(qf[i])))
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


def _outputs(model: Model, conv, elements: dict) -> dict:
    """The outputs in internal symbols, with ``force_of(name)`` replaced by the element's force."""
    outputs = {}
    for name, expr in model.outputs.items():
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
