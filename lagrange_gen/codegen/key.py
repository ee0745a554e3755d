"""The cache key of a module: a content hash of the equations, the settings and the generator.

:func:`content_key` hashes a canonical serialisation of the equations; :func:`generator_fingerprint`
hashes everything else the emitted text depends on: every file of the code generator package
(``lagrange_gen/codegen/``, found by a glob, so a new or split file is covered), the expression
backend it calls (``lagrange_gen/derivation/differentiate.py``), every template, and the versions of the libraries
that print and eliminate.
"""
from __future__ import annotations

import hashlib
import inspect
from pathlib import Path

import sympy as sp

from lagrange_gen._version import __version__
from lagrange_gen.derivation.differentiate import HAVE_SYMENGINE
from lagrange_gen.derivation.eom import EOM
from lagrange_gen.codegen import blocks as _blocks

__all__ = ["ccode_sources", "content_key", "generator_fingerprint", "generator_files", "TEMPLATE_DIR"]

_PACKAGE = Path(__file__).resolve().parent
TEMPLATE_DIR = _PACKAGE.parent.parent / "templates"
if not TEMPLATE_DIR.is_dir():  # installed package: templates shipped inside it
    TEMPLATE_DIR = _PACKAGE.parent / "templates"


def generator_files() -> list[Path]:
    """The files the emitted text depends on: the codegen package, the differentiation, the choice
    tables (the integrators' dispatch is rendered from them), the templates."""
    files = sorted(_PACKAGE.rglob("*.py")) + [_PACKAGE.parent / "derivation" / "differentiate.py",
                                               _PACKAGE.parent / "common" / "choices.py"]
    return files + sorted(p for p in TEMPLATE_DIR.rglob("*") if p.is_file() and p.suffix == ".j2")


def generator_fingerprint() -> str:
    """What the emitted text depends on besides the equations: this generator and its templates.

    The SHA-256 of every file of :func:`generator_files` (read on each call, so an edited
    template is noticed), and the versions of lagrange_gen, sympy, symengine and Jinja2
    (printing and elimination depend on them).
    """
    import jinja2

    h = hashlib.sha256()
    for p in generator_files():
        rel = p.relative_to(TEMPLATE_DIR) if p.is_relative_to(TEMPLATE_DIR) else p.relative_to(_PACKAGE.parent)
        h.update(str(rel).encode() + b"\0" + p.read_bytes() + b"\0")
    if HAVE_SYMENGINE:
        import symengine

        se_version = symengine.__version__
    else:
        se_version = "none"
    return (f"lagrange_gen={__version__};sympy={sp.__version__};symengine={se_version};"
            f"jinja2={jinja2.__version__};generator={h.hexdigest()}")


def _names(items) -> str:
    return ",".join(getattr(getattr(c, "func", None), "__name__", None) or str(c) for c in items)


def ccode_sources(methods: dict) -> str:
    """What the C forms of functions printed by their own ``_ccode`` method depend on.

    The equations name such a function (a contact table's lookup, a user's C function) but not the
    C text it prints, and that text is written by the function's own code, outside the code
    generator that :func:`generator_fingerprint` covers: an edited C form would otherwise reuse a
    module built from the old one.  Per function (sorted by name): the SHA-256 of the source file
    that defines its ``_ccode`` (so an edit anywhere in that file, helpers included, counts), and of
    the method's byte code and constants (for a method without a file, e.g. defined interactively).
    """
    parts = []
    for name in sorted(methods):
        fn = getattr(methods[name], "__func__", methods[name])
        h = hashlib.sha256()
        try:
            src = inspect.getsourcefile(fn)
        except TypeError:
            src = None
        if src and Path(src).is_file():
            h.update(Path(src).read_bytes())
        code = getattr(fn, "__code__", None)
        if code is not None:
            h.update(code.co_code + repr(code.co_consts).encode())
        parts.append(f"{name}={h.hexdigest()}")
    return ";".join(parts)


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
        #: functions with a C form of their own (a ``_ccode`` method, e.g. the contact tables' lookups):
        #: name -> the method; their C text is not in the equations, so :func:`ccode_sources` hashes it
        self.ccode: dict = {}

    def node(self, e) -> int:
        """Number of the node ``e`` (written on first sight)."""
        i = self.ids.get(e)
        if i is None:
            cc = getattr(type(e), "_ccode", None)
            if cc is not None:
                self.ccode.setdefault(type(e).__name__, cc)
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
    half-DOF system; its rows A, b are hashed too), the outputs and the element forces, with the names and order of the
    coordinates, half DOF, inputs and parameters, the parameter defaults, the generation
    settings, the thresholds of the linear coupling blocks (:mod:`.blocks`, read at each call),
    :func:`generator_fingerprint` and ``fingerprint`` (compiler, flags, versions).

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
    rows = getattr(eom, "constraints", None)
    if rows is not None:  # the implicit constraints (only then: the keys of other models do not move)
        put("cons", ",".join(f"{n}:{k}" for n, k in zip(rows.names, rows.kinds)))
        put("G", ser.many(list(rows.G)))
        put("gamma", ser.many(list(rows.gamma)))
    if eom.half_dof:  # the emitted half-DOF rows (A u_h = b): a stale A, b of an unfrozen forcing gave another module
        A, b = eom.half_dof_system()
        put("half_rows", ser.many(list(A) + list(b)))
    put("ev", ser.many([r.g for r in getattr(eom, "events", ())]))
    put("contacts", ser.many([e for c in getattr(eom, "contacts", ()) for e in (*c.G, c.gamma, c.stick)]))
    put("nodes", "\n".join(ser.nodes))
    if ser.ccode:  # only then: the keys of models without such functions do not move
        put("ccode", ccode_sources(ser.ccode))
    put("settings", f"cse={bool(cse)};jacobian={bool(jacobian)}")
    put("blocks", f"{_blocks.BLOCK_MIN_NNZ};{_blocks.BLOCK_MIN_ROW_NNZ};{_blocks.BLOCK_DENSE_FILL}")
    put("generator", generator_fingerprint())
    put("fingerprint", fingerprint)
    return h.hexdigest()
