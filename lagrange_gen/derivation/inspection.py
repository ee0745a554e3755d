"""Inspection: the derived equations in readable, LaTeX or JSON form.

``python -m lagrange_gen inspect MODEL.py`` prints the independent
coordinates (half DOF marked), the coordinates the constraints and the
reduction removed, the non-zero inertial coefficients ``a_ij`` of
``M q'' + C q' + K q = Q(t)``, and the non-zero stiffness ``k_ij`` and damping
``c_ij`` coefficients.  Indices are 1-based positions in ``eom.q``.
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any

import sympy as sp

from lagrange_gen.derivation.eom import EOM

__all__ = ["summary", "to_text", "to_latex", "to_json", "add_arguments", "main"]


def _name(c) -> str:
    return c.func.__name__


def readable(expr: sp.Expr) -> sp.Expr:
    """Write ``q(t)`` as ``q`` and ``Derivative(q(t), t)`` as ``q'`` for display."""
    from sympy.core.function import AppliedUndef

    e = sp.sympify(expr)
    rep = {}
    for d in e.atoms(sp.Derivative):
        if isinstance(d.expr, AppliedUndef):
            rep[d] = sp.Symbol(d.expr.func.__name__ + "'" * sum(c for _, c in d.variable_count))
    e = e.xreplace(rep)
    return e.xreplace({f: sp.Symbol(f.func.__name__) for f in e.atoms(AppliedUndef)})


def display_symbols(table) -> dict:
    """Internal symbol -> display symbol of a :class:`~lagrange_gen.definition.symbolic.SymbolTable`: ``q``,
    ``q'`` and ``q''`` for a coordinate's position, rate and acceleration (inputs likewise).

    ``expr.xreplace(display_symbols(table))`` is ``readable(table.to_user(expr))`` in one pass
    over ``expr``, without building the dynamicsymbols in between."""
    out: dict = {}
    for f in table.coords:
        n = f.func.__name__
        out[table.q[f]], out[table.rates[f]], out[table.a[f]] = sp.Symbol(n), sp.Symbol(n + "'"), sp.Symbol(n + "''")
    for f in table.inputs:
        n = f.func.__name__
        out[table.w[f]], out[table.wd[f]], out[table.wdd[f]] = sp.Symbol(n), sp.Symbol(n + "'"), sp.Symbol(n + "''")
    return out


def _latex(expr: sp.Expr) -> str:
    from sympy.physics.vector.printing import vlatex

    return vlatex(expr)


def _entries(mat: sp.Matrix, symmetric: bool) -> list[tuple[int, int, sp.Expr]]:
    out = []
    n, m = mat.shape
    for i in range(n):
        for j in range(i if symmetric else 0, m):
            e = mat[i, j]
            if e != 0:
                out.append((i, j, sp.factor_terms(sp.expand(e)) if e.count_ops() < 300 else e))
    return out


def summary(eom: EOM) -> dict[str, Any]:
    """The inspectable content of ``eom`` as plain Python objects (sympy expressions inside)."""
    half = set(eom.half_dof)
    M = eom.M
    K = eom.K
    C = eom.C
    return {
        "model": eom.name,
        "coordinates": [(i + 1, _name(c), c in half) for i, c in enumerate(eom.q)],
        "removed": [(_name(r.coordinate), r.expression, r.reason) for r in eom.removed],
        "notes": list(eom.notes),
        "inertia": _entries(M, True),
        "stiffness": _entries(K, K.is_symmetric()),
        "stiffness_symmetric": bool(K.is_symmetric()),
        "damping": _entries(C, C.is_symmetric()),
        "damping_symmetric": bool(C.is_symmetric()),
        "forcing": [(i, eom.Q[i]) for i in range(eom.n) if eom.Q[i] != 0],
        "implicit": _implicit(eom),
    }


def _implicit(eom: EOM) -> list[tuple[str, str, sp.Expr, list]]:
    """``(name, kind, expression, G row)`` of each implicit constraint (user symbols)."""
    rows = getattr(eom, "constraints", None)
    if rows is None:
        return []
    return [(n, k, readable(rows.user[i]) if rows.user else readable(eom.table.to_user(rows.residual[i])),
             [readable(eom.table.to_user(g)) for g in rows.G.row(i)]) for i, (n, k) in enumerate(zip(rows.names, rows.kinds))]


def _implicit_header(eom: EOM) -> str:
    rows = getattr(eom, "constraints", None)
    if rows is None:
        return ""
    nh = len(rows.holonomic)
    nv = rows.m - nh
    return (f"; {rows.m} implicit constraints ({nh} holonomic, {nv} velocity) held by multipliers: "
            f"{eom.n - nh} DOF of position, {eom.n - rows.m} of velocity")


def _coef(letter: str, i: int, j: int) -> str:
    return f"{letter}_{i + 1},{j + 1}"


def to_text(eom: EOM) -> str:
    """Readable plain-text report."""
    s = summary(eom)
    lines = [f"model {s['model']}: {len(eom.full_dof)} DOF + {len(eom.half_dof)} half DOF "
             f"({eom.n} independent coordinates){_implicit_header(eom)}"]
    lines.append("")
    lines.append("independent coordinates (* = half DOF, a first-order state):")
    for k, name, h in s["coordinates"]:
        lines.append(f"  {k:3d}  {name}{'  *' if h else ''}")
    if s["removed"]:
        lines.append("")
        lines.append(f"removed coordinates ({len(s['removed'])}):")
        for name, expr, why in s["removed"]:
            lines.append(f"  {name} = {sp.sstr(readable(expr))}    [{why}]")
    if s["implicit"]:
        lines.append("")
        lines.append(f"implicit constraints ({len(s['implicit'])}; M q'' = f + G^T lambda, G q'' = gamma; the "
                     f"coefficients below are those of M q'' = f, before the constraint forces):")
        for name, kind, expr, g in s["implicit"]:
            what = "phi" if kind == "holonomic" else "psi"
            lines.append(f"  {name} [{kind}]: {what} = {sp.sstr(expr)} = 0")
            label = "dphi/dq" if kind == "holonomic" else "dpsi/dq'"
            lines.append(f"      G row ({label}): [{', '.join(sp.sstr(x) for x in g)}]")
    if s["notes"]:
        lines.append("")
        lines.extend(f"note: {n}" for n in s["notes"])
    names = [_name(c) for c in eom.q]
    for title, key, letter in (("inertial coefficients a_ij", "inertia", "a"),
                               ("stiffness coefficients k_ij", "stiffness", "k"),
                               ("damping coefficients c_ij", "damping", "c")):
        lines.append("")
        sym = s.get(f"{key}_symmetric", True)
        tag = " (symmetric: j >= i shown)" if sym else " (unsymmetric: all shown)"
        lines.append(f"{title}{tag}:")
        if not s[key]:
            lines.append("  (none)")
        for i, j, e in s[key]:
            lines.append(f"  {_coef(letter, i, j):>9} [{names[i]}, {names[j]}] = {sp.sstr(e)}")
    if s["forcing"]:
        lines.append("")
        lines.append("forcing Q(t) at q = q' = 0:")
        for i, e in s["forcing"]:
            lines.append(f"  Q_{i + 1} [{names[i]}] = {sp.sstr(readable(e))}")
    return "\n".join(lines) + "\n"


def to_latex(eom: EOM) -> str:
    """LaTeX report: one ``align*`` block per matrix."""
    s = summary(eom)
    out = [f"% model {s['model']}: {len(eom.full_dof)} DOF + {len(eom.half_dof)} half DOF"]
    coords = ", ".join(sp.latex(sp.Symbol(n)) + (r"^{*}" if h else "") for _, n, h in s["coordinates"])
    out.append(r"\text{independent coordinates: } " + coords)
    for title, key, letter in (("inertia", "inertia", "a"), ("stiffness", "stiffness", "k"), ("damping", "damping", "c")):
        out.append(r"\begin{align*}")
        rows = [f"{letter}_{{{i + 1},{j + 1}}} &= {_latex(e)}" for i, j, e in s[key]]
        out.append(" \\\\\n".join(rows) if rows else r"&\text{(no %s coefficients)}" % title)
        out.append(r"\end{align*}")
    if s["removed"]:
        out.append(r"\begin{align*}")
        out.append(" \\\\\n".join(f"{sp.latex(sp.Symbol(n))} &= {_latex(e)}" for n, e, _ in s["removed"]))
        out.append(r"\end{align*}")
    if s["implicit"]:
        out.append(r"\begin{align*}")
        out.append(" \\\\\n".join(f"0 &= {_latex(e)} && \\text{{({n}, {k})}}" for n, k, e, _ in s["implicit"]))
        out.append(r"\end{align*}")
    return "\n".join(out) + "\n"


def to_json(eom: EOM) -> str:
    """JSON report: expressions as sympy strings, indices 1-based."""
    s = summary(eom)
    doc = {
        "model": s["model"],
        "dof": len(eom.full_dof),
        "half_dof": [_name(c) for c in eom.half_dof],
        "coordinates": [{"index": k, "name": n, "half_dof": h} for k, n, h in s["coordinates"]],
        "removed": [{"name": n, "expression": sp.sstr(readable(e)), "reason": w} for n, e, w in s["removed"]],
        "notes": s["notes"],
    }
    if s["implicit"]:
        doc["implicit_constraints"] = [{"name": n, "kind": k, "expression": sp.sstr(e), "G": [sp.sstr(x) for x in g]}
                                       for n, k, e, g in s["implicit"]]
    names = [_name(c) for c in eom.q]
    for key in ("inertia", "stiffness", "damping"):
        doc[key] = [{"i": i + 1, "j": j + 1, "qi": names[i], "qj": names[j], "value": sp.sstr(e)} for i, j, e in s[key]]
    doc["forcing"] = [{"i": i + 1, "qi": names[i], "value": sp.sstr(readable(e))} for i, e in s["forcing"]]
    return json.dumps(doc, indent=2) + "\n"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``python -m lagrange_gen inspect``."""
    parser.add_argument("model", help="the model file (Python, binds `model`)")
    fmt = parser.add_mutually_exclusive_group()
    fmt.add_argument("--latex", action="store_true", help="print LaTeX instead of plain text")
    fmt.add_argument("--json", action="store_true", help="print JSON instead of plain text")
    parser.add_argument("--decouple", action="append", default=[], metavar="QA,QB",
                        help="remove the inertial coupling of QA with QB first (QB absorbs it); repeatable")


def main(args: argparse.Namespace) -> int:
    """Run ``inspect``: load, derive, optionally decouple, print."""
    from lagrange_gen.derivation.derive import derive
    from lagrange_gen.definition.loader import load_model
    from lagrange_gen.derivation.reduce import decouple

    model = load_model(args.model)
    eom = derive(model, check_mass=False if getattr(args, "no_check_mass", False) else None)
    for pair in args.decouple:
        parts = [p.strip() for p in pair.split(",")]
        if len(parts) != 2:
            from lagrange_gen.common.errors import ModelError

            raise ModelError(f"--decouple takes two coordinate names separated by a comma, got {pair!r}")
        eom = decouple(eom, eom.q[eom.index(parts[0])], eom.q[eom.index(parts[1])])
    if args.json:
        sys.stdout.write(to_json(eom))
    elif args.latex:
        sys.stdout.write(to_latex(eom))
    else:
        sys.stdout.write(to_text(eom))
    return 0
