"""The sections of a module: from an EOM to the printed lines (C) of a :class:`~.spec.ModuleSpec`.

The equations are split into the matrices solved at run time (``M``, ``A``) and the vectors
(``f``, ``b``, outputs, element forces, Jacobian pieces); :func:`~.cse.reduce_groups` hoists and
eliminates; :class:`_Printer` prints each section with the temporaries it needs, in elimination
order.  The matrix kind is decided once (:func:`matrix_kind`), and the only lines that depend on
it are :func:`_matrix`'s ``setup`` and ``fill``; the templates do the rest per kind.
"""
from __future__ import annotations

import re
import dataclasses
from dataclasses import dataclass

import sympy as sp

from lagrange_gen._version import __version__
from lagrange_gen.derivation.eom import EOM
from lagrange_gen.common.errors import BuildError
from lagrange_gen.definition.symbolic import T
from lagrange_gen.codegen import blocks as _blocks
from lagrange_gen.codegen.blocks import LinearBlock, find_blocks
from lagrange_gen.codegen.cse import Reduced, reduce_groups
from lagrange_gen.codegen.layout import StateLayout
from lagrange_gen.derivation.differentiate import HAVE_SYMENGINE
from lagrange_gen.codegen.printer import CPrinter, FastCPrinter, collect_c_arrays
from lagrange_gen.codegen.spec import (EXPLICIT_INVERSE_MAX, ArraySpec, BlockSpec, ConstraintSpec, ContactSpec, EventSpec, JacSpec,
                                       MatrixSpec, ModuleSpec, NamesSpec, PostSpec, RhsSpec, SetupSpec)

__all__ = ["module_spec", "matrix_kind", "lti_block", "split_rhs", "RhsSplit", "RhsPiece", "SPLIT_RHS_LINES",
           "RHS_PIECE_LINES", "plain_c"]


def matrix_kind(mat: sp.Matrix, P: frozenset) -> str:
    """The structure of ``mat`` given the parameter symbols ``P`` (see :data:`~.spec.MATRIX_KINDS`)."""
    n = mat.shape[0]
    if n == 0:
        return "none"
    nz = mat.todok()  # the non-zero entries: O(nnz), not O(n^2) element look-ups
    diag = all(i == j for i, j in nz)
    const = all(e.free_symbols <= P for e in nz.values())
    return ("diag_" if diag else "") + ("const" if const else "state") if diag or const else "general"


def lti_block(nx: int) -> int:
    """Steps per block of the compiled modal recursion: up to 256, and a block's states (block x nx)
    within about 100 kB, so that the block stays in cache between its two products."""
    return max(16, min(256, 12_800 // max(1, nx)))


def _decl(names: list[str], per_line: int = 16) -> tuple[str, ...]:
    """``double a, b, ...`` declaration lines (C) for the temporaries ``names``."""
    return tuple(f"double {', '.join(names[i:i + per_line])}" for i in range(0, len(names), per_line))


def _inertia_entries(eom: EOM) -> tuple:
    """Non-zero inertial coefficients ``a_ij`` (j >= i) as ``(q_i, q_j, repr(expression))``.

    The expression is sympy's string of the entry in display symbols (``q``, ``q'``), its terms in
    sympy's argument order (``order="none"``: sorting the terms of every sum for display took
    most of the generation time of a 20-link pendulum's entries)."""
    from lagrange_gen.derivation.inspection import display_symbols

    names = [c.func.__name__ for c in eom.q]
    disp = display_symbols(eom.table)
    nz = sorted((ij, e) for ij, e in eom.mass.todok().items() if ij[1] >= ij[0] and e != 0)
    return tuple((names[i], names[j], repr(sp.sstr(e.xreplace(disp), order="none"))) for (i, j), e in nz)


def _symbol_names(eom: EOM, lay: StateLayout) -> dict:
    """Symbol -> C lvalue: time, the state, the rates and accelerations, the inputs, the parameters."""
    names: dict = {T: "t"}
    n = lay.n
    for i, s in enumerate(eom.qs):
        names[s] = f"x[{i}]"
    for k, i in enumerate(lay.full_index):
        names[eom.us[i]] = f"x[{n + k}]"
        names[eom.accs[i]] = f"xd[{n + k}]"
    for i in lay.half_index:
        names[eom.us[i]] = f"xd[{i}]"
    for k, (a, b, c) in enumerate(zip(eom.ws, eom.wds, eom.wdds)):
        names[a], names[b], names[c] = f"w[{k}]", f"wd[{k}]", f"wdd[{k}]"
    for j, p in enumerate(eom.params):
        names[p] = f"c->p[{j}]"
    for c in getattr(eom, "contacts", ()):
        names[c.lam] = f"c->lam[{c.index}]"
    return names


def plain_c(eom: EOM, exprs) -> tuple[str, ...]:
    """``exprs`` (sympy, in the EOM's plain symbols) printed as plain C over the names of the expression
    bodies: ``t``, ``x[i]`` (``q``, ``q'_f``), ``xd[i]`` (the half-DOF rates), ``w[k]``, ``wd[k]``,
    ``wdd[k]`` and ``c->p[j]`` (no elimination): for C beside the bodies, e.g. the FMU's check of the
    implicit constraints at its initial state."""
    pr = CPrinter(_symbol_names(eom, StateLayout.from_eom(eom)))
    return tuple(pr.doprint(sp.sympify(e)) for e in exprs)


def _printer(names: dict):
    """A printer of both backends' expressions: symengine's by :class:`FastCPrinter` (by symbol
    name), sympy's by :class:`CPrinter` (by symbol)."""
    pr = CPrinter(names)
    if not HAVE_SYMENGINE:
        return pr.doprint
    fast = FastCPrinter({s.name: v for s, v in names.items() if getattr(s, "is_Symbol", False)}, pr)
    basic = sp.Basic

    def doprint(e) -> str:
        return pr.doprint(e) if isinstance(e, basic) else fast.doprint(e)

    return doprint


def _with_sympy_keys(names: dict, syms) -> None:
    """Also key ``names`` by the sympy twin of each symengine symbol of ``syms`` (for the nodes
    :class:`FastCPrinter` hands to :class:`CPrinter`)."""
    for s in syms:
        if not isinstance(s, sp.Basic):
            names[sp.Symbol(s.name)] = names[s]


class _Printer:
    """Prints reduced expressions and the elimination temporaries they need."""

    def __init__(self, names: dict, rd: Reduced, uh: list) -> None:
        self.names = names
        self.pr = _printer(names)
        self.tmp_def = {s: e for s, e in rd.rrep}
        self.tmp_order = {s: i for i, (s, _) in enumerate(rd.rrep)}
        uh_names = {s.name for s in uh}
        self.stage1: set = set()  # temporaries that need the half-DOF rates (after the solve of A)
        stage1_names: set = set()
        for s, e in rd.rrep:
            if any(x.name in uh_names or x.name in stage1_names for x in e.free_symbols):
                self.stage1.add(s)
                stage1_names.add(s.name)

    def __call__(self, e) -> str:
        return self.pr(e)

    def needed(self, exprs: list) -> list:
        """The temporaries ``exprs`` need (transitively), in elimination order."""
        seen: set = set()
        stack = [s for e in exprs for s in e.free_symbols if s in self.tmp_def]
        while stack:
            s = stack.pop()
            if s in seen:
                continue
            seen.add(s)
            stack.extend(x for x in self.tmp_def[s].free_symbols if x in self.tmp_def and x not in seen)
        return sorted(seen, key=self.tmp_order.__getitem__)

    def assigns(self, syms: list) -> tuple[str, ...]:
        return tuple(f"{self.names[s]} = {self(self.tmp_def[s])}" for s in syms)

    def decl(self, syms: list) -> tuple[str, ...]:
        return _decl([self.names[s] for s in syms])

    def sparse(self, lhs: str, exprs: list) -> tuple[str, ...]:
        """``lhs[idx] = e`` for the non-zero ``exprs``."""
        return tuple(f"{lhs}[{idx}] = {self(e)}" for idx, e in enumerate(exprs) if e != 0)


def _matrix(label: str, kind: str, size: int, exprs: list, cp: _Printer, ncol: int, n: int,
            vec: str | None = None) -> MatrixSpec:
    """The :class:`MatrixSpec` of ``M`` (label ``"M"``) or ``A``: the one place the kind picks lines.

    ``vec`` names the vector solved in place instead of ``xd + n`` (the augmented system of a model
    with implicit constraints solves the local ``lg_xa = [q''_f, lambda]``)."""
    lo = label.lower()
    setup: tuple = ()
    fill: tuple = ()
    diag = [exprs[i * size + i] for i in range(size)]
    if kind == "const":
        # a small one (MatrixSpec.explicit) is filled into a local array first: factored and inverted only
        # when it differs from the one of the last setup (a switch of an event-driven run changes modes only)
        setup = cp.sparse(f"lg_{lo}r" if size <= EXPLICIT_INVERSE_MAX else f"c->{lo}lu", exprs)
    elif kind == "diag_const":
        setup = tuple(f"c->{lo}inv[{i}] = 1.0/({cp(e)})" for i, e in enumerate(diag))
    elif kind == "general":
        fill = cp.sparse(f"{label}{'m' if label == 'M' else 'h'}", exprs)
    elif kind == "diag_state":
        fill = tuple(f"{label}{'m' if label == 'M' else 'h'}[{i}] = {cp(e)}" for i, e in enumerate(diag))
    if label == "M":
        return MatrixSpec("M", kind, size, 1, "c->mlu", "c->mpiv", "c->minv", "Mm", "pm", vec or f"xd + {n}",
                          f"{vec}[i]" if vec else f"xd[{n} + i]", "R", ncol, setup, fill, "c->minvt", "lg_mr",
                          "c->mraw", "c->mok")
    return MatrixSpec("A", kind, size, 2, "c->alu", "c->apiv", "c->ainv", "Ah", "pa", "bh", "bh[i]", "Ph",
                      ncol, setup, fill, "c->ainvt", "lg_ar", "c->araw", "c->aok")


def _uses(exprs: list, syms: set) -> bool:
    """Whether any of ``exprs`` contains one of ``syms`` (each shared subexpression walked once)."""
    memo: dict = {}

    def walk(e) -> bool:
        if not e.args:
            return e in syms
        r = memo.get(e)
        if r is None:
            r = memo[e] = any(walk(a) for a in e.args)
        return r

    return any(walk(sp.sympify(e)) for e in exprs)


def _equations(eom: EOM, lay: StateLayout) -> dict:
    """The groups of expressions to reduce, and the matrix kinds."""
    fidx, hidx = list(lay.full_index), list(lay.half_index)
    nf, nh = lay.nf, lay.nh
    P = frozenset(eom.params)
    M = eom.mass.extract(fidx, fidx) if nf else sp.zeros(0, 0)
    f = eom.forcing.extract(fidx, [0]) if nf else sp.zeros(0, 1)
    if nh:
        A, b = eom.half_dof_system()
        fh = eom.forcing.extract(hidx, [0])
    else:
        A, b, fh = sp.zeros(0, 0), sp.zeros(0, 1), sp.zeros(0, 1)
    if _uses(list(eom.mass.todok().values()) + list(eom.forcing), set(eom.accs)):
        raise BuildError("code generation: the forcing or mass matrix contains accelerations (internal error)")
    cons = getattr(eom, "constraints", None)
    if cons is not None and cons.m:
        # the augmented system [M -G^T; G 0] [q''_f; lambda] = [f; gamma] (lagrange_gen.derivation.multipliers)
        m = cons.m  # (the constraints involve no half DOF: derive checks it; their rates are solved before)
        G = cons.G.extract(list(range(m)), fidx)
        M = M.row_join(-G.T).col_join(G.row_join(sp.zeros(m, m)))
        f = f.col_join(cons.gamma)
    zero_acc_h = {eom.accs[i]: 0 for i in hidx}
    outs = [sp.sympify(v).xreplace(zero_acc_h) for v in eom.outputs.values()]
    forces = [el.force for el in eom.elements.values()]
    groups = {"A": list(A) if nh else [], "b": list(b), "M": list(M) if nf else [], "f": list(f), "out": outs + forces,
              "ev": [r.g for r in getattr(eom, "events", ())],
              "gc": [g for c in getattr(eom, "contacts", ()) for g in c.G],
              "gam": [c.gamma for c in getattr(eom, "contacts", ())]}
    return dict(groups=groups, fh=list(fh), mass_kind=matrix_kind(M, P), half_kind=matrix_kind(A, P))


def _array(ctype: str, name: str, values: list, per_line: int) -> ArraySpec:
    """The :class:`ArraySpec` of ``values`` (doubles exactly as ``repr`` prints them, or ints)."""
    text = [repr(float(v)) if ctype == "double" else str(int(v)) for v in values]
    lines = tuple(", ".join(text[i:i + per_line]) + "," for i in range(0, len(text), per_line))
    return ArraySpec(ctype, name, len(text), lines)


def _block_spec(b: int, blk: LinearBlock, factor: str) -> BlockSpec:
    """The :class:`BlockSpec` of block number ``b``: dense when it fills :data:`~.blocks.BLOCK_DENSE_FILL`."""
    dense = blk.fill >= _blocks.BLOCK_DENSE_FILL
    pre = f"lg_blk{b}"
    row = _array("int", f"{pre}_row", list(blk.rows), 16)
    if dense:
        arrays = (_array("double", f"{pre}_val", blk.dense(), 8), _array("int", f"{pre}_col", list(blk.columns), 16), row)
    else:
        arrays = (_array("double", f"{pre}_val", list(blk.data), 8), _array("int", f"{pre}_col", list(blk.indices), 16),
                  _array("int", f"{pre}_ptr", list(blk.indptr), 16), row)
    return BlockSpec(dense=dense, nrows=len(blk.rows), ncols=len(blk.columns), nnz=blk.nnz, out=f"lb{b}",
                     gather=f"lg{b}", val=f"{pre}_val", col=f"{pre}_col", ptr=f"{pre}_ptr" if not dense else "",
                     row=f"{pre}_row", factor=factor, arrays=arrays)


def _state_positions(eom: EOM, lay: StateLayout) -> dict:
    """State symbol -> position in ``x = [q, q'_f]`` (the states a linear block may read)."""
    pos = {s: i for i, s in enumerate(eom.qs)}
    pos.update({eom.us[i]: lay.n + k for k, i in enumerate(lay.full_index)})
    return pos


def _reads_rhs(lines) -> bool:
    """Whether emitted C lines read a result of ``lg_rhs``: the rates ``xd[...]`` (the names of the
    accelerations and half-DOF rates) or the stuck contacts' forces ``c->lam[...]``."""
    return any(re.search(r"\bxd\[|c->lam\[", line) for line in lines)


def _setup_section(names: dict, rd: Reduced) -> SetupSpec:
    names_setup = dict(names)
    for i, (s, _) in enumerate(rd.srep):
        names_setup[s] = f"s{i}"
    _with_sympy_keys(names_setup, [s for s, _ in rd.srep])
    pr = _printer(names_setup)
    lines = [f"{names_setup[s]} = {pr(e)}" for s, e in rd.srep]
    lines += [f"c->k[{j}] = {pr(e)}" for j, e in enumerate(rd.sred)]
    return SetupSpec(decl=_decl([names_setup[s] for s, _ in rd.srep]), lines=tuple(lines))


def _moving(eom) -> set:
    """The parameters a switch changes: the relations' mode parameters and the contacts' stick flags."""
    return {r.mode for r in getattr(eom, "events", ())} | {c.stick for c in getattr(eom, "contacts", ())}


def _rows_constant(eom) -> bool:
    """True if every DryFriction contact's rate row ``G`` depends on parameters alone, none of them a mode
    parameter or stick flag (then ``G`` is a constant of the parameter set and of the modes)."""
    moving = _moving(eom)
    fixed = set(eom.params) - moving
    return all(sp.sympify(g).free_symbols <= fixed for c in eom.contacts for g in c.G)


def _rhs_sections(cp: _Printer, red: dict, lay: StateLayout, mass: MatrixSpec, half: MatrixSpec,
                  cons: ConstraintSpec | None = None) -> tuple:
    """``_rhs`` and ``_rhs_post``; also the temporaries of the right-hand side."""
    n = lay.n
    target = (lambda i: f"{cons.vec}[{i}]") if cons is not None else (lambda i: f"xd[{n + i}]")
    exprs_0 = red["b"] + ([] if half.constant else red["A"])
    exprs_1 = red["f"] + ([] if mass.constant else red["M"]) + red.get("gc", []) + red.get("gam", [])
    need = cp.needed(exprs_0 + exprs_1)
    if set(cp.needed(exprs_0)) & cp.stage1:
        raise BuildError("code generation: the half-DOF system depends on the half-DOF rates (internal error)")
    rhs = RhsSpec(
        decl=cp.decl(need),
        qd=tuple(f"xd[{i}] = x[{n + k}]" for k, i in enumerate(lay.full_index)),
        tmp0=cp.assigns([s for s in need if s not in cp.stage1]),
        b=tuple(f"bh[{i}] = {cp(e)}" for i, e in enumerate(red["b"])),
        scatter=tuple(f"xd[{i}] = bh[{k}]" for k, i in enumerate(lay.half_index)),
        tmp1=cp.assigns([s for s in need if s in cp.stage1]),
        f=tuple(f"{target(i)} = {cp(e)}" for i, e in enumerate(red["f"])),
    )
    # the output temporaries not already computed by the rhs, in elimination order (after the
    # mass solve: they may use the accelerations)
    in_rhs = set(need)
    tmp = [s for s in cp.needed(red["out"]) if s not in in_rhs]
    post = PostSpec(decl=cp.decl(need + tmp), tmp=cp.assigns(tmp),
                    out=tuple(f"y[{i}] = {cp(e)}" for i, e in enumerate(red["out"])))
    return rhs, post


def _jac_section(cp: _Printer, red: dict, lay: StateLayout, mass: MatrixSpec, half: MatrixSpec, block_syms: set) -> JacSpec:
    n, nx = lay.n, lay.nx
    exprs = (red["ph"] + red["r"] + red["fuh"] + red["blk"] + ([] if half.constant else red["A"])
             + ([] if mass.constant else red["M"]))
    need = cp.needed(exprs)
    used = set().union(*(e.free_symbols for e in exprs), *(cp.tmp_def[s].free_symbols for s in need))
    if {s.name for s in used} & {s.name for s in block_syms}:  # d(c_b y_b)/dx is added by the block's loop; y_b itself is not computed here
        raise BuildError("code generation: the Jacobian depends on the values of a linear block (internal error)")
    return JacSpec(
        decl=cp.decl(need), tmp=cp.assigns(need),
        r=cp.sparse("R", red["r"]), ph=cp.sparse("Ph", red["ph"]), fuh=cp.sparse("Fuh", red["fuh"]),
        hrows=tuple(f"memcpy(J + {i * nx}, Ph + {k * nx}, sizeof(double) * {nx})" for k, i in enumerate(lay.half_index)),
        one=tuple(f"J[{i * nx + n + k}] = 1.0" for k, i in enumerate(lay.full_index)),
    )


def module_spec(eom: EOM, *, cse: bool, jacobian: bool, key: str) -> tuple[ModuleSpec, Reduced]:
    """The :class:`ModuleSpec` of ``eom`` (content hash ``key``), and the reduction it was printed from.

    The constant arrays that functions print by name while it is printed
    (:func:`~.printer.collect_c_arrays`) become ``spec.tables`` (one copy each, in ``lg_data.c``).
    """
    with collect_c_arrays() as arrays:
        spec, rd = _module_spec(eom, cse=cse, jacobian=jacobian, key=key)
    if not arrays:
        return spec, rd
    tables = []
    for (ctype, values), name in arrays.items():
        lines = tuple(", ".join(values[i:i + 8]) + "," for i in range(0, len(values), 8))
        tables.append(ArraySpec(ctype, name, len(values), lines))
    return dataclasses.replace(spec, tables=tuple(tables)), rd


def _module_spec(eom: EOM, *, cse: bool, jacobian: bool, key: str) -> tuple[ModuleSpec, Reduced]:
    """:func:`module_spec` without the collection of its constant arrays."""
    lay = StateLayout.from_eom(eom)
    eq = _equations(eom, lay)
    fidx = list(lay.full_index)
    uh = [eom.us[i] for i in lay.half_index]
    rows = getattr(eom, "constraints", None)
    lams = list(rows.lams) if rows is not None else []
    if rows is not None:
        jacobian = False  # the module differentiates the augmented solve by finite differences
    jac = dict(fh=eq["fh"], xs=list(eom.qs) + [eom.us[i] for i in fidx], uh=uh, af=[eom.accs[i] for i in fidx],
               m_state=eq["mass_kind"] in ("general", "diag_state")) if jacobian else None
    syms = [T, *eom.qs, *eom.us, *eom.accs, *eom.ws, *eom.wds, *eom.wdds, *eom.params, *lams]
    eq["groups"]["f"], lblocks = find_blocks(eq["groups"]["f"], _state_positions(eom, lay), eom.params)
    eq["groups"]["blk"] = [b.factor for b in lblocks]
    bsyms = [s for b in lblocks for s in b.symbols]
    moving = _moving(eom)
    k_syms = set().union(*(sp.sympify(e).free_symbols for e in eq["groups"]["M"]))
    rd, _ = reduce_groups(eq["groups"], jac, list(eom.params), lay.nf, cse, syms + bsyms)
    names = _symbol_names(eom, lay)
    cons = None
    if rows is not None:
        cons = ConstraintSpec(m=rows.m, vec="lg_xa", size=lay.nf + rows.m, names=tuple(rows.names),
                              copy=tuple(f"xd[{lay.n + k}] = lg_xa[{k}]" for k in range(lay.nf)))
        for k, lam in enumerate(lams):
            names[lam] = f"lg_xa[{lay.nf + k}]"
    for b, blk in enumerate(lblocks):
        names.update({s: f"lb{b}[{i}]" for i, s in enumerate(blk.symbols)})
    if len({s.name for s in syms}) == len(set(syms)):  # symengine's symbols carry no assumptions: map by name
        for s in syms:
            if s in names:
                names[sp.Symbol(s.name)] = names[s]
    for j, ks in enumerate(rd.kdefs):
        names[ks] = f"c->k[{j}]"
    _with_sympy_keys(names, rd.kdefs)
    setup = _setup_section(names, rd)  # before the runtime temporaries are named
    for i, (s, _) in enumerate(rd.rrep):
        names[s] = f"v{i}"
    _with_sympy_keys(names, [s for s, _ in rd.rrep])
    cp = _Printer(names, rd, uh)
    red = rd.red
    mass = _matrix("M", eq["mass_kind"], cons.size if cons else lay.nf, red["M"], cp, lay.nx, lay.n,
                   cons.vec if cons else None)
    half = _matrix("A", eq["half_kind"], lay.nh, red["A"], cp, lay.nx, lay.n)
    rhs, post = _rhs_sections(cp, red, lay, mass, half, cons)
    blocks = tuple(_block_spec(b, blk, cp(f)) for b, (blk, f) in enumerate(zip(lblocks, red["blk"])))
    nc = len(getattr(eom, "contacts", ()))
    pidx = {p: j for j, p in enumerate(eom.params)}
    clines = tuple(f"lg_G[{k}] = {cp(e)}" for k, e in enumerate(red["gc"]) if e != 0)
    cgam = tuple(f"lg_gam[{k}] = {cp(e)}" for k, e in enumerate(red["gam"]))
    contacts = ContactSpec(n=nc, stick=tuple(pidx[c.stick] for c in getattr(eom, "contacts", ())), lines=clines,
                           gam=cgam,
                           vec=mass.vec, size=cons.size if cons else max(1, lay.nf),
                           cache=bool(nc) and mass.constant and _rows_constant(eom),
                           keep=bool(nc) and mass.constant and _rows_constant(eom) and not (k_syms & moving),
                           pmove=", ".join("1" if p in moving else "0" for p in eom.params) or "0")
    ev_need = cp.needed(red["ev"])
    ev_tmp = cp.assigns(ev_need)
    ev_g = tuple(f"g[{k}] = {cp(e)}" for k, e in enumerate(red["ev"]))
    ev_each = tuple(int(_reads_rhs(cp.assigns(cp.needed([e])) + (line,))) for e, line in zip(red["ev"], ev_g))
    events = EventSpec(decl=cp.decl(ev_need), tmp=ev_tmp, g=ev_g, rhs=_reads_rhs(ev_tmp + ev_g),
                       rhs_each=", ".join(map(str, ev_each)) or "0")
    params = list(eom.params)
    spec = ModuleSpec(
        name=eom.name, version=__version__, hash=key,
        header=(f"# generated by lagrange_gen {__version__}, do not edit",
                f"# model: {eom.name}; content hash: {key}",
                f"# settings: cse={cse};jacobian={jacobian}"),
        cheader=(f"/* generated by lagrange_gen {__version__}, do not edit */",
                 f"/* model: {eom.name}; content hash: {key} */",
                 f"/* settings: cse={cse};jacobian={jacobian} */"),
        layout=lay,
        names=NamesSpec(params=tuple(p.name for p in params),
                        defaults=tuple(repr(float(eom.defaults[p])) for p in params),
                        inputs=tuple(u.func.__name__ for u in eom.inputs), outputs=tuple(eom.outputs),
                        elements=tuple(eom.elements), inertia=_inertia_entries(eom)),
        np=len(params), nw=len(eom.ws), nout=len(eom.outputs), ne=len(eom.elements), nk=len(rd.kdefs),
        lti_block=lti_block(lay.nx), mass=mass, half=half, setup=setup, rhs=rhs, post=post,
        jac=_jac_section(cp, red, lay, mass, half, set(bsyms)) if jacobian else None, blocks=blocks, cons=cons,
        events=events, contacts=contacts,
    )
    return spec, rd


#: A right-hand side with more temporaries than this is split into functions (:func:`split_rhs`):
#: gcc's time on one long straight-line function grows faster than its length (the combiner and
#: the register allocator; docs/benchmarks.md, issue 16, "splitrhs").
SPLIT_RHS_LINES = 1500
#: The temporaries of one piece of a split right-hand side.
RHS_PIECE_LINES = 200

_IDENT = re.compile(r"[A-Za-z_]\w*")


@dataclass(frozen=True)
class RhsPiece:
    """One function of a split right-hand side: ``lines`` (temporaries) after ``load``
    (``v = lg_T[i]``, the temporaries of earlier pieces it uses), then ``store`` (``lg_T[i] = v``, those
    later code uses); ``stage`` 0 before the solve of ``A``, 1 after."""

    name: str
    stage: int
    decl: tuple
    load: tuple
    lines: tuple
    store: tuple


@dataclass(frozen=True)
class RhsSplit:
    """A right-hand side split into :class:`RhsPiece` functions passing the live temporaries
    through the local array ``lg_T[size]``; ``decl`` declares the temporaries ``lg_rhs`` itself
    reads, ``load0`` / ``load1`` read them from ``lg_T`` after the pieces of stage 0 / 1."""

    size: int
    pieces: tuple
    decl: tuple
    load0: tuple
    load1: tuple


def split_rhs(spec: ModuleSpec, max_lines: int | None = None, piece_lines: int | None = None) -> RhsSplit | None:
    """The split of ``spec``'s right-hand side into functions, or None if it has at most ``max_lines``
    temporaries (default :data:`SPLIT_RHS_LINES`; pieces of ``piece_lines``, default
    :data:`RHS_PIECE_LINES`).

    The statements and their order are those of the unsplit body (each temporary assigned once, by
    the same printed expression), so the results are the same bit for bit; only where a temporary
    lives between pieces changes (``lg_T``).
    """
    max_lines = SPLIT_RHS_LINES if max_lines is None else max_lines
    piece_lines = RHS_PIECE_LINES if piece_lines is None else piece_lines
    rhs = spec.rhs
    if len(rhs.tmp0) + len(rhs.tmp1) <= max_lines or piece_lines < 1:
        return None
    chunks = [(st, lines[i:i + piece_lines]) for st, lines in ((0, rhs.tmp0), (1, rhs.tmp1))
              for i in range(0, len(lines), piece_lines)]
    defined = [[ln.split("=", 1)[0].strip() for ln in lines] for _, lines in chunks]
    tmp_names = {nm for d in defined for nm in d}
    owner = {nm: k for k, d in enumerate(defined) for nm in d}

    def used(lines) -> set:
        return {w for ln in lines for w in _IDENT.findall(ln.split("=", 1)[1] if "=" in ln else ln)} & tmp_names

    uses = [used(lines) for _, lines in chunks]
    tail0 = used(rhs.b + spec.half.fill)
    tail1 = used(rhs.f + spec.mass.fill + spec.contacts.lines + spec.contacts.gam) - tail0
    exported = sorted({nm for k, u in enumerate(uses) for nm in u if owner[nm] != k} | tail0 | tail1,
                      key=lambda nm: (owner[nm], defined[owner[nm]].index(nm)))
    slot = {nm: i for i, nm in enumerate(exported)}
    pieces = []
    for k, ((st, lines), d, u) in enumerate(zip(chunks, defined, uses)):
        imp = sorted((nm for nm in u if owner[nm] < k), key=slot.__getitem__)
        own = set(d)
        pieces.append(RhsPiece(
            name=f"lg_rhs_piece{k}", stage=st, decl=_decl(imp + d),
            load=tuple(f"{nm} = lg_T[{slot[nm]}]" for nm in imp), lines=tuple(lines),
            store=tuple(f"lg_T[{slot[nm]}] = {nm}" for nm in exported if nm in own)))
    order = sorted(tail0 | tail1, key=slot.__getitem__)
    return RhsSplit(size=max(1, len(exported)), pieces=tuple(pieces), decl=_decl(order),
                    load0=tuple(f"{nm} = lg_T[{slot[nm]}]" for nm in order if nm in tail0),
                    load1=tuple(f"{nm} = lg_T[{slot[nm]}]" for nm in order if nm in tail1))
