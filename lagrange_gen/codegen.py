"""Code generation: Cython source for an :class:`~lagrange_gen.eom.EOM`, from Jinja2 templates.

The emitted module evaluates the first-order system of

    M(q) q'' = f(q, q', u, u', u'', t)        (rows of coordinates with inertia)
    0 = f_h(q, q', u, t),  i.e.  A(q) q'_h = b (half degrees of freedom)

with the state ``x = [q (all coordinates of eom.q), q'_f (coordinates with inertia)]``, so

    x' = [q', q''_f],   q'_h = A^-1 b,   q''_f = M_ff^-1 f_f.

``M`` is never inverted symbolically; the module solves it numerically, using its structure:
a constant ``M`` (only parameters) is LU-factored once per parameter set, a diagonal ``M`` is
divided through, a general ``M(q)`` is LU-factored at each call.  The same holds for ``A``.

Every parameter-only subexpression is hoisted out of the right-hand side into a table of
constants computed once per parameter set; the remaining expressions (rates, accelerations,
outputs, element forces and the pieces of the Jacobian) share one common-subexpression
elimination.  Differentiation, hoisting and elimination run in symengine (C++; :func:`symengine.cse`),
and only the reduced expressions are converted back to sympy for printing; a model with a
function symengine cannot hold goes through the same steps in sympy (:func:`sympy.cse`).
The content hash written into the header is computed from the equations (:func:`content_key`),
so a build can look up its cache without generating.  The Jacobian of the right-hand side is
assembled numerically:

    D q'_h = A^-1 [df_h/dq, df_h/dq'_f]                     (implicit differentiation)
    D q''_f = M^-1 ([df_f/dq - d(M a)/dq, df_f/dq'_f] + df_f/dq'_h D q'_h)

with ``a`` the current accelerations.  Templates (``templates/`` at the repository top) hold
only loops and conditionals; every name, index and printed expression is prepared here.
"""
from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

import sympy as sp

from . import __version__
from .backend import HAVE_SYMENGINE, to_fast, to_sympy
from .eom import EOM
from .errors import BuildError
from .printer import MAX_PRODUCT_POWER, CythonPrinter  # noqa: F401  (re-exported)
from .symbolic import T

__all__ = ["Generated", "generate", "content_key", "generator_fingerprint", "CythonPrinter", "TEMPLATE_DIR", "source_hash"]

if HAVE_SYMENGINE:
    import symengine as _se

TEMPLATE_DIR = Path(__file__).resolve().parent.parent / "templates"
if not TEMPLATE_DIR.is_dir():  # installed package: templates shipped inside it
    TEMPLATE_DIR = Path(__file__).resolve().parent / "templates"

# ------------------------------------------------------------------ backends
class _NoFast(Exception):
    """An expression symengine cannot hold: generation falls back to sympy."""


class _SympyOps:
    """Expression operations of the sympy path (fallback when symengine cannot be used)."""

    fast = False
    zero = sp.S.Zero

    def conv(self, e):  # noqa: D102
        return sp.sympify(e)

    conv_diff = conv

    def symbol(self, name: str):  # noqa: D102
        return sp.Symbol(name, real=True)

    def is_symbol(self, e) -> bool:  # noqa: D102
        return bool(getattr(e, "is_Symbol", False))

    def diff(self, e, s):  # noqa: D102
        return sp.diff(e, s)

    def rebuild(self, e, args):  # noqa: D102
        if isinstance(e, sp.Piecewise):
            return sp.Piecewise(*[(a.args[0], a.args[1]) for a in args])
        return e.func(*args)

    def is_addmul(self, e) -> bool:  # noqa: D102
        return isinstance(e, (sp.Add, sp.Mul))

    def count_ops(self, exprs) -> int:  # noqa: D102
        return int(sum(sp.count_ops(e) for e in exprs if e != 0))

    def cse(self, exprs, prefix: str):  # noqa: D102
        return sp.cse(exprs, symbols=sp.numbered_symbols(prefix, real=True), order="canonical")

    def to_sympy(self, e):  # noqa: D102
        return e


class _SymengineOps(_SympyOps):
    """Expression operations in symengine (C++): differentiation, hoisting, CSE, counting."""

    fast = True

    def __init__(self) -> None:
        self.zero = _se.Integer(0)

    def conv(self, e):  # noqa: D102
        try:
            r = _se.sympify(e)
        except Exception:  # a function symengine does not know
            raise _NoFast(str(e)[:80]) from None
        return r

    def conv_diff(self, e):  # noqa: D102
        r = to_fast(e)  # non-smooth functions as Piecewise: one-sided derivatives
        if not isinstance(r, _se.Basic):
            raise _NoFast(str(e)[:80])
        return r

    def symbol(self, name: str):  # noqa: D102
        return _se.Symbol(name)

    def is_symbol(self, e) -> bool:  # noqa: D102
        return isinstance(e, _se.Symbol)

    def diff(self, e, s):  # noqa: D102
        d = e.diff(s)
        if d.atoms(_se.Derivative, _se.Subs):  # derivatives of steps: resolved in sympy
            d = self.conv_diff(to_sympy(d))
        return d

    def rebuild(self, e, args):  # noqa: D102
        if isinstance(e, _se.Piecewise):
            return _se.Piecewise(*zip(args[::2], args[1::2]))
        return type(e)(*args)

    def is_addmul(self, e) -> bool:  # noqa: D102
        return isinstance(e, (_se.Add, _se.Mul))

    def count_ops(self, exprs) -> int:  # noqa: D102
        exprs = [e for e in exprs if e != 0]
        return int(_se.count_ops(*exprs)) if exprs else 0

    def cse(self, exprs, prefix: str):  # noqa: D102
        return _se.cse(list(exprs))

    def to_sympy(self, e):  # noqa: D102
        return sp.sympify(e)


class _Hoister:
    """Replace maximal parameter-only subexpressions by constants ``_k<i>`` (either backend)."""

    def __init__(self, params: Iterable, ops: _SympyOps) -> None:
        self.P = frozenset(params)
        self.ops = ops
        self.defs: dict = {}
        self.memo: dict = {}
        self.kind: dict = {}

    def _kind(self, e) -> int:
        """0: no symbols, 1: parameters only, 2: depends on the state, inputs or time."""
        k = self.kind.get(e)
        if k is None:
            if not e.args:
                k = (1 if e in self.P else 2) if self.ops.is_symbol(e) else 0
            else:
                k = max(self._kind(a) for a in e.args)
            self.kind[e] = k
        return k

    def _const(self, e):
        if not e.args or self._kind(e) == 0:
            return e
        s = self.defs.get(e)
        if s is None:
            s = self.ops.symbol(f"_k{len(self.defs)}")
            self.defs[e] = s
        return s

    def __call__(self, e):
        if not e.args:
            return e
        r = self.memo.get(e)
        if r is not None:
            return e if r is _SAME else r
        k = self._kind(e)
        args = e.args
        if k == 0:
            r = e
        elif k == 1:
            r = self._const(e)
        elif self.ops.is_addmul(e):
            cargs = [a for a in args if self._kind(a) < 2]
            vargs = [a for a in args if self._kind(a) == 2]
            new = [self(a) for a in vargs]
            if len(cargs) <= 1 and all(not c.args for c in cargs) and all(a is b for a, b in zip(new, vargs)):
                r = e
            else:
                r = e.func(*(([self._const(e.func(*cargs))] if cargs else []) + new))
        else:
            new = [self(a) for a in args]
            r = e if all(a is b for a, b in zip(new, args)) else self.ops.rebuild(e, new)
        self.memo[e] = _SAME if r is e else r
        return r


_SAME = object()


def _reduce(ops: _SympyOps, groups: dict, jac: dict | None, params: list, nf: int, cse: bool) -> tuple:
    """Differentiate, hoist and eliminate common subexpressions in the backend ``ops``.

    Parameters
    ----------
    ops : _SympyOps
        The expression backend (:class:`_SymengineOps` or :class:`_SympyOps`).
    groups : dict
        Group name -> list of sympy expressions (``A``, ``b``, ``M``, ``f``, ``out``).
    jac : dict or None
        What the Jacobian pieces need (``fh``, ``xs``, ``uh``, ``af``, ``m_state``); None: no Jacobian.
    params : list
        Parameter symbols (sympy).
    nf : int
        Number of coordinates with inertia.
    cse : bool
        Eliminate common subexpressions (one CSE over all state-dependent groups, one over
        the parameter constants).

    Returns
    -------
    tuple
        ``(kdefs, srep, sred, rrep, red, ops_before, ops_after)`` in sympy: the constant
        symbols in order, the setup CSE (replacements, reduced constants), the runtime CSE
        replacements and the reduced groups (``ph``, ``r``, ``fuh`` added).
    """
    bg = {k: [ops.conv(e) for e in v] for k, v in groups.items()}
    bg["ph"], bg["r"], bg["fuh"] = [], [], []
    if jac is not None:
        diff = ops.diff
        F = [ops.conv_diff(e) for e in groups["f"]]
        FH = [ops.conv_diff(e) for e in jac["fh"]]
        MB = [ops.conv_diff(e) for e in groups["M"]]
        xs = [ops.conv(s) for s in jac["xs"]]
        uh = [ops.conv(s) for s in jac["uh"]]
        af = [ops.conv(s) for s in jac["af"]]
        nq = len(xs) - nf
        bg["ph"] = [diff(e, s) for e in FH for s in xs]
        for r in range(nf):
            for cidx, s in enumerate(xs):
                e = diff(F[r], s)
                if jac["m_state"] and cidx < nq:
                    for j in range(nf):
                        if MB[r * nf + j] != 0:
                            e = e - diff(MB[r * nf + j], s) * af[j]
                bg["r"].append(e)
            bg["fuh"].extend(diff(F[r], s) for s in uh)
    order = list(bg)
    ops_before = sum(ops.count_ops(v) for v in bg.values())

    hoist = _Hoister([ops.conv(p) for p in params], ops)
    flat = [hoist(e) for k in order for e in bg[k]]
    kexprs = list(hoist.defs)
    srep, sred = ops.cse(kexprs, "_s") if cse and kexprs else ([], kexprs)
    rrep, rred = ops.cse(flat, "_v") if cse and flat else ([], flat)
    ops_after = (ops.count_ops(sred) + ops.count_ops([e for _, e in srep]) + ops.count_ops(rred)
                 + ops.count_ops([e for _, e in rrep]))
    sy = ops.to_sympy
    red: dict = {}
    pos = 0
    for k in order:
        red[k] = [sy(e) for e in rred[pos:pos + len(bg[k])]]
        pos += len(bg[k])
    return ([sy(s) for s in hoist.defs.values()], [(sy(a), sy(e)) for a, e in srep], [sy(e) for e in sred],
            [(sy(a), sy(e)) for a, e in rrep], red, ops_before, ops_after)


def _ops(exprs: Iterable[sp.Expr]) -> int:
    return int(sum(sp.count_ops(e) for e in exprs if e != 0))


def _is_const(e: sp.Expr, P: frozenset) -> bool:
    return e.free_symbols <= P


def _decl(names: list[str], per_line: int = 16) -> list[str]:
    """``cdef double a, b, ...`` declaration lines for the temporaries ``names``."""
    return [f"cdef double {', '.join(names[i:i + per_line])}" for i in range(0, len(names), per_line)]


def source_hash(text: str) -> str:
    """SHA-256 hex digest of ``text``."""
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass
class Generated:
    """Emitted source and what describes it.

    Attributes
    ----------
    source : str
        The complete ``.pyx`` text (header included).
    hash : str
        Content hash (SHA-256 hex) of the equations, the settings, the generator and the
        ``fingerprint`` (:func:`content_key`).
    module_name : str
        ``<model>_<hash[:12]>``.
    ops_before, ops_after : int
        Operation counts of all emitted expressions before and after hoisting and CSE.
    info : dict
        Sizes, names and structure (``mass_kind``, ``half_kind`` ...).
    """

    source: str
    hash: str
    module_name: str
    ops_before: int
    ops_after: int
    info: dict = field(default_factory=dict)
    seconds: float = 0.0


def _matrix_kind(mat: sp.Matrix, P: frozenset) -> str:
    n = mat.shape[0]
    if n == 0:
        return "none"
    diag = all(mat[i, j] == 0 for i in range(n) for j in range(n) if i != j)
    const = all(_is_const(e, P) for e in mat)
    return ("diag_" if diag else "") + ("const" if const else "state") if diag or const else "general"


def _lti_block(nx: int) -> int:
    """Steps per block of the compiled modal recursion: up to 256, and a block's states (block x nx)
    within about 100 kB, so that the block stays in cache between its two products."""
    return max(16, min(256, 12_800 // max(1, nx)))


def _render(name: str, ctx: dict) -> str:
    import jinja2

    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    return env.get_template(name).render(**ctx)


def generator_fingerprint() -> str:
    """What the emitted text depends on besides the equations: this generator and its templates.

    The SHA-256 of ``codegen.py``, ``printer.py``, ``backend.py`` and every template file (read on each call, so
    an edited template is noticed), and the versions of lagrange_gen, sympy, symengine and
    Jinja2 (printing and elimination depend on them).
    """
    import jinja2

    h = hashlib.sha256()
    here = Path(__file__).resolve().parent
    files = [here / "codegen.py", here / "backend.py", here / "printer.py"] + sorted(p for p in TEMPLATE_DIR.iterdir() if p.is_file())
    for p in files:
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    se_version = _se.__version__ if HAVE_SYMENGINE else "none"
    return (f"lagrange_gen={__version__};sympy={sp.__version__};symengine={se_version};"
            f"jinja2={jinja2.__version__};generator={h.hexdigest()}")


def _names(items) -> str:
    return ",".join(getattr(getattr(c, "func", None), "__name__", None) or str(c) for c in items)


class _Serializer:
    """Canonical text of sympy expressions as a DAG: one line per distinct subexpression.

    Nodes are numbered in the order of a depth-first walk over ``args`` (sympy's canonical,
    hash-seed independent order); atoms are written with :func:`sympy.srepr` (assumptions and
    exact float precision included).  Shared subexpressions are written once, so the cost is
    linear in the number of distinct nodes, not in the size of the expanded trees.
    """

    def __init__(self) -> None:
        self.ids: dict = {}
        self.nodes: list[str] = []

    def node(self, e) -> int:
        """Number of the node ``e`` (written on first sight)."""
        i = self.ids.get(e)
        if i is None:
            if e.args:
                text = f"{type(e).__name__}({','.join(str(self.node(a)) for a in e.args)})"
            else:
                text = sp.srepr(e)
            i = self.ids[e] = len(self.nodes)
            self.nodes.append(text)
        return i

    def many(self, exprs: list, labels: list | None = None) -> str:
        """Node numbers of ``exprs`` (with their ``labels``), as one line."""
        labels = labels if labels is not None else range(len(exprs))
        return ";".join(f"{k}={self.node(sp.sympify(e))}" for k, e in zip(labels, exprs))


def content_key(eom: EOM, *, cse: bool = True, jacobian: bool = True, fingerprint: str = "") -> str:
    """Content hash of the module of ``eom``, computed from the equations without generating.

    A canonical serialisation (:class:`_Serializer`: a DAG walk over sympy's canonical,
    hash-seed independent argument order, atoms by :func:`sympy.srepr`) of the mass matrix, the forcing (which determines the
    half-DOF system), the outputs and the element forces, with the names and order of the
    coordinates, half DOF, inputs and parameters, the parameter defaults, the generation
    settings, :func:`generator_fingerprint` and ``fingerprint`` (compiler, flags, versions).

    Parameters
    ----------
    eom : EOM
        The equations.
    cse, jacobian : bool
        Generation settings.
    fingerprint : str
        Extra text (the build adds compiler, flags and Python/Cython/NumPy versions).

    Returns
    -------
    str
        SHA-256 hex digest.
    """
    h = hashlib.sha256()

    def put(tag: str, text: str) -> None:
        b = text.encode()
        h.update(f"{tag}:{len(b)}:".encode() + b)

    put("name", eom.name)
    put("q", _names(eom.q))
    put("half", _names(eom.half_dof))
    put("inputs", _names(eom.inputs))
    put("params", ",".join(p.name for p in eom.params))
    put("defaults", ",".join(repr(float(eom.defaults[p])) for p in eom.params))
    put("plain", ",".join(sp.srepr(s) for s in [*eom.qs, *eom.us, *eom.accs, *eom.ws, *eom.wds, *eom.wdds, *eom.params]))
    put("shape", f"{eom.mass.shape};{eom.forcing.shape}")
    ser = _Serializer()
    put("M", ser.many(list(eom.mass)))
    put("f", ser.many(list(eom.forcing)))
    put("out", ser.many([sp.sympify(v) for v in eom.outputs.values()], list(eom.outputs)))
    put("el", ser.many([v.force for v in eom.elements.values()], list(eom.elements)))
    put("nodes", "\n".join(ser.nodes))
    put("settings", f"cse={bool(cse)};jacobian={bool(jacobian)}")
    put("generator", generator_fingerprint())
    put("fingerprint", fingerprint)
    return h.hexdigest()


def _inertia_entries(eom: EOM) -> list[tuple[str, str, str]]:
    """Non-zero inertial coefficients ``a_ij`` (j >= i) as ``(q_i, q_j, repr(expression))``."""
    from .inspection import readable

    names = [c.func.__name__ for c in eom.q]
    out = []
    for i in range(eom.n):
        for j in range(i, eom.n):
            e = eom.mass[i, j]
            if e != 0:
                out.append((names[i], names[j], repr(sp.sstr(readable(eom.table.to_user(e))))))
    return out


def generate(eom: EOM, *, cse: bool = True, jacobian: bool = True, fingerprint: str = "",
             key: str | None = None) -> Generated:
    """Emit the Cython module of ``eom``.

    Parameters
    ----------
    eom : EOM
        Equations ``M(q) q'' = f`` (half-DOF rows ``0 = f_h``).
    cse : bool
        Eliminate common subexpressions (one CSE over all matrices: :func:`symengine.cse`,
        or :func:`sympy.cse` for expressions symengine cannot hold).
    jacobian : bool
        Emit the analytic Jacobian of the right-hand side (otherwise the module falls back
        to finite differences of the compiled right-hand side).
    fingerprint : str
        Extra text entering the content hash (the build adds compiler, flags and versions).
    key : str, optional
        The content hash, if already computed by :func:`content_key` with the same arguments.

    Returns
    -------
    Generated
    """
    t0 = time.perf_counter()
    n = eom.n
    half = set(eom.half_dof)
    hidx = [i for i, c in enumerate(eom.q) if c in half]
    fidx = [i for i, c in enumerate(eom.q) if c not in half]
    nf, nh = len(fidx), len(hidx)
    nx = n + nf
    qs, us, accs = eom.qs, eom.us, eom.accs
    params = list(eom.params)
    P = frozenset(params)
    ws, wds, wdds = eom.ws, eom.wds, eom.wdds

    # symbol -> C lvalue
    names: dict = {T: "t"}
    for i, s in enumerate(qs):
        names[s] = f"x[{i}]"
    for k, i in enumerate(fidx):
        names[us[i]] = f"x[{n + k}]"
        names[accs[i]] = f"xd[{n + k}]"
    for i in hidx:
        names[us[i]] = f"xd[{i}]"
    for k, (a, b, c) in enumerate(zip(ws, wds, wdds)):
        names[a], names[b], names[c] = f"w[{k}]", f"wd[{k}]", f"wdd[{k}]"
    for j, p in enumerate(params):
        names[p] = f"c.p[{j}]"
    zero_acc_h = {accs[i]: 0 for i in hidx}

    # the matrices -----------------------------------------------------------
    M = eom.mass.extract(fidx, fidx) if nf else sp.zeros(0, 0)
    f = eom.forcing.extract(fidx, [0]) if nf else sp.zeros(0, 1)
    if nh:
        A, b = eom.half_dof_system()
        fh = eom.forcing.extract(hidx, [0])
    else:
        A, b, fh = sp.zeros(0, 0), sp.zeros(0, 1), sp.zeros(0, 1)
    mass_kind = _matrix_kind(M, P)
    half_kind = _matrix_kind(A, P)
    out_names = list(eom.outputs)
    el_names = list(eom.elements)
    outs = [sp.sympify(eom.outputs[k]).xreplace(zero_acc_h) for k in out_names]
    forces = [eom.elements[k].force for k in el_names]
    for e in list(eom.mass) + list(eom.forcing):
        if e.free_symbols & set(accs):
            raise BuildError("code generation: the forcing or mass matrix contains accelerations (internal error)")

    # Jacobian pieces, hoisting and CSE (symengine; sympy if an expression needs it) ---------
    uh = [us[i] for i in hidx]
    syms = [T, *qs, *us, *accs, *ws, *wds, *wdds, *params]
    groups = {"A": list(A) if nh else [], "b": list(b), "M": list(M) if nf else [], "f": list(f),
              "out": outs + forces}
    jac = dict(fh=list(fh), xs=list(qs) + [us[i] for i in fidx], uh=uh, af=[accs[i] for i in fidx],
               m_state=mass_kind in ("general", "diag_state")) if jacobian else None
    use_fast = HAVE_SYMENGINE and len({s.name for s in syms}) == len(set(syms))
    red_all = None
    if use_fast:
        try:
            red_all = _reduce(_SymengineOps(), groups, jac, params, nf, cse)
        except _NoFast:
            red_all = None
    if red_all is None:
        red_all = _reduce(_SympyOps(), groups, jac, params, nf, cse)
    kdefs, srep, sred, rrep, red, ops_before, ops_after = red_all
    if use_fast:  # converted symbols carry no assumptions: map them by name
        for s in syms:
            if s in names:
                names[sp.Symbol(s.name)] = names[s]
    for j, ks in enumerate(kdefs):
        names[ks] = f"c.k[{j}]"
    names_setup = dict(names)
    for i, (s, _) in enumerate(srep):
        names_setup[s] = f"s{i}"
    for i, (s, _) in enumerate(rrep):
        names[s] = f"v{i}"

    pr = CythonPrinter(names)
    pr_setup = CythonPrinter(names_setup)

    def cp(e) -> str:
        return pr.doprint(e)

    # temporaries needed by a set of expressions, in CSE order, with their stage
    tmp_def = {s: e for s, e in rrep}
    tmp_order = {s: i for i, (s, _) in enumerate(rrep)}
    uh_set = set(uh) | {sp.Symbol(s.name) for s in uh}

    def needed(exprs: list) -> list:
        seen: set = set()
        stack = [s for e in exprs for s in e.free_symbols if s in tmp_def]
        while stack:
            s = stack.pop()
            if s in seen:
                continue
            seen.add(s)
            stack.extend(x for x in tmp_def[s].free_symbols if x in tmp_def and x not in seen)
        return sorted(seen, key=tmp_order.__getitem__)

    stage1: set = set()
    for s, e in rrep:
        if (e.free_symbols & uh_set) or (e.free_symbols & stage1):
            stage1.add(s)

    def assigns(syms: list) -> list[str]:
        return [f"{names[s]} = {cp(tmp_def[s])}" for s in syms]

    def sparse(lhs_fmt: str, exprs: list, width: int | None = None) -> list[str]:
        out = []
        for idx, e in enumerate(exprs):
            if e == 0:
                continue
            key = (idx // width, idx % width) if width else (idx,)
            out.append(f"{lhs_fmt.format(*key, idx=idx)} = {cp(e)}")
        return out

    # setup: constants, then constant matrices
    setup_tmps = [names_setup[s] for s, _ in srep]
    setup_lines = [f"{names_setup[s]} = {pr_setup.doprint(e)}" for s, e in srep]
    setup_lines += [f"c.k[{j}] = {pr_setup.doprint(e)}" for j, e in enumerate(sred)]
    m_const = mass_kind in ("const", "diag_const")
    a_const = half_kind in ("const", "diag_const")
    mset = []
    if m_const:
        if mass_kind == "diag_const":
            mset = [f"c.minv[{i}] = 1.0/({cp(red['M'][i * nf + i])})" for i in range(nf)]
        else:
            mset = sparse("c.mlu[{idx}]", red["M"])
    aset = []
    if a_const:
        if half_kind == "diag_const":
            aset = [f"c.ainv[{i}] = 1.0/({cp(red['A'][i * nh + i])})" for i in range(nh)]
        else:
            aset = sparse("c.alu[{idx}]", red["A"])

    # rhs
    rhs_exprs_0 = red["b"] + ([] if a_const else red["A"])
    rhs_exprs_1 = red["f"] + ([] if m_const else red["M"])
    need_rhs = needed(rhs_exprs_0 + rhs_exprs_1)
    rhs_tmp0 = [s for s in need_rhs if s not in stage1]
    rhs_tmp1 = [s for s in need_rhs if s in stage1]
    if needed(rhs_exprs_0) and set(needed(rhs_exprs_0)) & stage1:
        raise BuildError("code generation: the half-DOF system depends on the half-DOF rates (internal error)")

    def diag_or_full(kind: str, key: str, lhs: str, size: int) -> list[str]:
        if kind in ("diag_state",):
            return [f"{lhs}[{i}] = {cp(red[key][i * size + i])}" for i in range(size)]
        if kind == "general":
            return sparse(lhs + "[{idx}]", red[key])
        return []

    ctx = dict(
        header=[],
        name=eom.name,
        version=__version__,
        hash="",
        n=n, nf=nf, nh=nh, nx=nx,
        np=len(params), nw=len(ws), nout=len(out_names), ne=len(el_names), nk=len(kdefs),
        np1=max(1, len(params)), nw1=max(1, len(ws)), nf1=max(1, nf), nh1=max(1, nh),
        nk1=max(1, len(kdefs)), ny1=max(1, len(out_names) + len(el_names)),
        fidx=fidx, hidx=hidx,
        lti_block=_lti_block(nx),
        coord_names=[c.func.__name__ for c in eom.q],
        half_names=[c.func.__name__ for c in eom.half_dof],
        param_names=[p.name for p in params],
        defaults=[repr(float(eom.defaults[p])) for p in params],
        input_names=[u.func.__name__ for u in eom.inputs],
        output_names=out_names,
        element_names=el_names,
        inertia_entries=_inertia_entries(eom),
        state_names=[c.func.__name__ for c in eom.q] + [f"{eom.q[i].func.__name__}_dot" for i in fidx],
        mass_kind=mass_kind, half_kind=half_kind,
        has_jac=bool(jacobian),
        setup_decl=_decl(setup_tmps), setup_lines=setup_lines, mset=mset, aset=aset,
        rhs_decl=_decl([names[s] for s in need_rhs]),
        rhs_qd=[f"xd[{i}] = x[{n + k}]" for k, i in enumerate(fidx)],
        rhs_scatter=[f"xd[{i}] = bh[{k}]" for k, i in enumerate(hidx)],
        rhs_tmp0=assigns(rhs_tmp0), rhs_tmp1=assigns(rhs_tmp1),
        rhs_b=[f"bh[{i}] = {cp(e)}" for i, e in enumerate(red["b"])],
        rhs_a=diag_or_full(half_kind, "A", "Ah", nh),
        rhs_f=[f"xd[{n + i}] = {cp(e)}" for i, e in enumerate(red["f"])],
        rhs_m=diag_or_full(mass_kind, "M", "Mm", nf),
    )
    # rhs then outputs in one function: the output temporaries not already computed by the rhs,
    # in CSE order (after the mass solve: they may use the accelerations)
    rhs_set = set(need_rhs)
    rp_tmp = [s for s in needed(red["out"]) if s not in rhs_set]
    ctx.update(
        rp_decl=_decl([names[s] for s in need_rhs + rp_tmp]),
        rp_tmp=assigns(rp_tmp),
        out_lines=[f"y[{i}] = {cp(e)}" for i, e in enumerate(red["out"])],
    )
    if jacobian:
        jexprs = red["ph"] + red["r"] + red["fuh"] + ([] if a_const else red["A"]) + ([] if m_const else red["M"])
        need_jac = needed(jexprs)
        ctx.update(
            jac_decl=_decl([names[s] for s in need_jac]),
            jac_one=[f"J[{i * nx + n + k}] = 1.0" for k, i in enumerate(fidx)],
            jac_hrows=[(k, i) for k, i in enumerate(hidx)],
            jac_tmp=assigns(need_jac),
            jac_ph=sparse("Ph[{idx}]", red["ph"]),
            jac_r=sparse("R[{idx}]", red["r"]),
            jac_fuh=sparse("Fuh[{idx}]", red["fuh"]),
            jac_a=diag_or_full(half_kind, "A", "Ah", nh),
            jac_m=diag_or_full(mass_kind, "M", "Mm", nf),
        )
    settings = f"cse={cse};jacobian={jacobian}"
    h = key or content_key(eom, cse=cse, jacobian=jacobian, fingerprint=fingerprint)
    ctx["hash"] = h
    ctx["header"] = [
        f"# generated by lagrange_gen {__version__}, do not edit",
        f"# model: {eom.name}; content hash: {h}",
        f"# settings: {settings}",
    ]
    source = _render("module.pyx.j2", ctx)
    info = dict(
        n=n, nf=nf, nh=nh, nx=nx, mass_kind=mass_kind, half_kind=half_kind, n_constants=len(kdefs),
        n_temporaries=len(rrep), cse=cse, jacobian=jacobian, rhs_temporaries=len(need_rhs),
    )
    return Generated(source, h, f"{eom.name}_{h[:12]}", ops_before, ops_after, info, time.perf_counter() - t0)
