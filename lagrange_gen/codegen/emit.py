"""Emit a module: the :class:`~.spec.ModuleSpec` of an EOM rendered through the templates."""
from __future__ import annotations

import ast
import json
import time
from dataclasses import dataclass, field

from lagrange_gen.common.choices import compiled_integrators
from lagrange_gen.derivation.eom import EOM
from lagrange_gen.codegen.key import TEMPLATE_DIR, content_key
from lagrange_gen.codegen.sections import module_spec, split_rhs
from lagrange_gen.codegen.spec import ModuleSpec

__all__ = ["Generated", "generate", "render", "render_module", "render_bodies", "module_meta", "BODY_HEADER",
           "BODY_PARTS", "WRAPPER_NAME", "WRAPPER_HEADER", "SIZES", "render_wrapper_header", "integrator_dispatch"]

#: The header of the expression bodies (sizes, parameter context, LU), included by their translation units.
BODY_HEADER = "lg_body.h"
#: The header the Cython module declares the bodies from (``cdef extern from``): the same text for
#: every model (sizes read at run time from ``lg_sizes``, the context opaque), so that the module's
#: compiled object is shared by every model of one feature set.
WRAPPER_HEADER = "lg_wrapper.h"
#: The translation units of the expression bodies (``templates/body.c.j2``, one per ``part``):
#: ``lg_<part>.c``, compiled apart and in parallel (``jac`` only with the analytic Jacobian,
#: ``data``, the static matrices of the linear coupling blocks, only with blocks).
BODY_PARTS = ("setup", "rhs", "post", "jac", "data")
#: The name the Cython module is translated under (its C is shared by the models of one structure);
#: ``lg_meta.c`` gives each extension module its own init function, which calls this one's.
WRAPPER_NAME = "lg_wrapper"
#: The sizes of :class:`~.spec.ModuleSpec` that the Cython module's text names as macros ``LG_<NAME>``
#: (in this order in ``lg_sizes``, defined by ``lg_meta.c``).
SIZES = ("n", "nf", "nh", "nx", "np", "nw", "nout", "ne", "lti_block", "np1", "nw1", "nf1", "nh1", "nk_cap", "ny1", "nev", "nev1", "nc")


class _Size:
    """A size rendered into the Cython module: printed as its C macro, computed and compared as its value.

    Arithmetic gives the parenthesised C expression (``(LG_NW * 4)``); truth, comparison and
    ``int()`` use the value, so a branch of a template on a size is taken as for the plain number
    (and shows in the rendered text, which keys the shared translation).
    """

    __slots__ = ("text", "value")

    def __init__(self, text: str, value: int) -> None:
        self.text, self.value = text, int(value)

    def __str__(self) -> str:
        return self.text

    def __int__(self) -> int:
        return self.value

    __index__ = __int__

    def __bool__(self) -> bool:
        return bool(self.value)

    def __hash__(self) -> int:
        return hash(self.value)

    def __eq__(self, other) -> bool:
        return self.value == int(other)

    def __lt__(self, other) -> bool:
        return self.value < int(other)

    def __le__(self, other) -> bool:
        return self.value <= int(other)

    def __gt__(self, other) -> bool:
        return self.value > int(other)

    def __ge__(self, other) -> bool:
        return self.value >= int(other)

    def _op(self, other, sym: str, fn, swap: bool = False) -> "_Size":
        ot, ov = (other.text, other.value) if isinstance(other, _Size) else (str(int(other)), int(other))
        a, b = (ot, self.text) if swap else (self.text, ot)
        va, vb = (ov, self.value) if swap else (self.value, ov)
        return _Size(f"({a} {sym} {b})", fn(va, vb))

    def __add__(self, o):
        return self._op(o, "+", lambda a, b: a + b)

    def __radd__(self, o):
        return self._op(o, "+", lambda a, b: a + b, True)

    def __sub__(self, o):
        return self._op(o, "-", lambda a, b: a - b)

    def __rsub__(self, o):
        return self._op(o, "-", lambda a, b: a - b, True)

    def __mul__(self, o):
        return self._op(o, "*", lambda a, b: a * b)

    def __rmul__(self, o):
        return self._op(o, "*", lambda a, b: a * b, True)

    def __floordiv__(self, o):
        return self._op(o, "//", lambda a, b: a // b)

    def __mod__(self, o):
        return self._op(o, "%", lambda a, b: a % b)


class _WrapperSpec:
    """The :class:`~.spec.ModuleSpec` as the Cython module's templates see it: :data:`SIZES` as :class:`_Size`."""

    def __init__(self, spec: ModuleSpec) -> None:
        self._spec = spec

    wrapper_name = WRAPPER_NAME

    def __getattr__(self, name: str):
        value = getattr(self._spec, name)
        return _Size(f"LG_{name.upper()}", value) if name in SIZES else value


@dataclass
class Generated:
    """Emitted source and what describes it.

    Attributes
    ----------
    source : str
        The complete ``.pyx`` text (header included): the Cython module (integrators, Python API),
        which declares the expression bodies from :data:`WRAPPER_HEADER`.
    c_sources : dict
        File name -> text of the plain C of the expression bodies: :data:`BODY_HEADER`, one
        ``lg_<part>.c`` per part of :data:`BODY_PARTS` (``jac`` only with the analytic Jacobian,
        ``data`` only with linear coupling blocks), ``lg_meta.c`` (sizes, names, init function) and
        :data:`WRAPPER_HEADER` (model-independent).
    hash : str
        Content hash (SHA-256 hex) of the equations, the settings, the generator and the
        ``fingerprint`` (:func:`~.key.content_key`).
    module_name : str
        ``<model>_<hash[:12]>``.
    ops_before, ops_after : int
        Operation counts of all emitted expressions before and after hoisting and CSE (the loops
        of the linear coupling blocks, two flops per non-zero of ``info["block_nnz"]``, are not
        expressions and not counted).
    info : dict
        Sizes, names and structure (``mass_kind``, ``half_kind``, ``linear_blocks``, ``block_nnz`` ...).
    seconds : float
        Time spent generating.
    spec : ModuleSpec or None
        What the templates were given.
    """

    source: str
    hash: str
    module_name: str
    ops_before: int
    ops_after: int
    info: dict = field(default_factory=dict)
    seconds: float = 0.0
    spec: ModuleSpec | None = field(default=None, repr=False)
    c_sources: dict = field(default_factory=dict, repr=False)

    @property
    def body_source(self) -> str:
        """The C of the expression bodies in one text (the header, then each translation unit)."""
        return "\n".join(self.c_sources.values())


_ENV = None


def _environment():
    """The Jinja2 environment of the templates (made once per process; templates are re-read when edited).

    The compiled templates are kept in ``jinja/`` of the translation cache (Jinja2's
    ``FileSystemBytecodeCache``, keyed by the template's name and checked against its source's
    checksum and the Python version): compiling the templates took a third of the freight car's
    generation, in every process."""
    global _ENV
    if _ENV is None:
        import jinja2

        from lagrange_gen.common.cache import cache_dir

        bcc = None
        jdir = cache_dir("jinja")
        if jdir is not None:  # else an unwritable cache: compile the templates in memory
            bcc = jinja2.FileSystemBytecodeCache(str(jdir))
        _ENV = jinja2.Environment(
            loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
            undefined=jinja2.StrictUndefined,
            keep_trailing_newline=True,
            trim_blocks=True,
            lstrip_blocks=True,
            bytecode_cache=bcc,
        )
    return _ENV


def render(spec: ModuleSpec, template: str = "module.pyx.j2", **context) -> str:
    """The text of ``template`` for ``spec`` and the extra ``context`` (undefined names are errors)."""
    return _environment().get_template(template).render(spec=spec, **context)


def integrator_dispatch() -> dict:
    """What the dispatch of ``integrate(method, ...)`` (``templates/integrators.pyx.j2``) is rendered
    from: ``integrators``, one dict per compiled row of :data:`lagrange_gen.common.choices.INTEGRATORS`
    (its ``code``, ``name``, ``description``, C ``call``, and the ``keyword`` of its branch, ``if``
    then ``elif``), ``integrator_codes``, the Python tuple of their codes, and ``integrator_names``,
    ``"code name"`` of each for the error message."""
    rows = compiled_integrators()
    return dict(integrators=[dict(keyword="elif" if i else "if", code=r.code, name=r.name, description=r.description,
                                  call=r.call) for i, r in enumerate(rows)],
                integrator_codes=repr(tuple(r.code for r in rows)),
                integrator_names=", ".join(f"{r.code} {r.name}" for r in rows))


def render_module(spec: ModuleSpec) -> str:
    """The ``.pyx`` text of the Cython module: the sizes as the macros ``LG_<NAME>`` of :data:`BODY_HEADER`;
    the integrators' dispatch from :func:`integrator_dispatch`."""
    return render(_WrapperSpec(spec), **integrator_dispatch())  # type: ignore[arg-type]


def module_doc(spec: ModuleSpec) -> str:
    """The docstring of the compiled module."""
    params = "\n".join(f"    {i}: {p} = {d}" for i, (p, d) in enumerate(zip(spec.names.params, spec.names.defaults)))
    return (f"Compiled equations of motion of model {spec.name} (lagrange_gen {spec.version}).\n\n"
            "Equations: M(q) q'' = f(q, q', u, u', u'', t) for the coordinates with inertia and\n"
            "A(q) q'_h = b(q, q'_f, u, t) for the half degrees of freedom.\n"
            f"State x = [q ({spec.n} coordinates, half DOF included), q'_f ({spec.nf} rates of the coordinates with\n"
            "inertia)]; rhs(t, x, p, w, wd, wdd) returns x' = [q', q''_f].\n"
            f"Mass matrix: {spec.mass.kind}; half-DOF matrix: {spec.half.kind}.\n\n"
            f"Parameter vector p (index: name = default):\n{params}\n")


def module_meta(spec: ModuleSpec) -> dict:
    """The model data the compiled module reads at import (``lg_meta``, JSON)."""
    lay, nm = spec.layout, spec.names
    return dict(
        name=spec.name, version=spec.version, hash=spec.hash, mass=spec.mass.kind, half=spec.half.kind,
        coordinates=list(lay.coordinates), half_dof=list(lay.half_dof), full_index=list(lay.full_index),
        half_index=list(lay.half_index), state_names=list(lay.state_names), params=list(nm.params),
        defaults=[float(d) for d in nm.defaults], inputs=list(nm.inputs), outputs=list(nm.outputs),
        elements=list(nm.elements), inertia=[[a, b, ast.literal_eval(e)] for a, b, e in nm.inertia],
        doc=module_doc(spec))


def c_string_lines(text: str, width: int = 96) -> list[str]:
    """``text`` (UTF-8) as the lines of a C string literal: quotes, backslashes and every byte outside
    printable ASCII escaped (octal), at most about ``width`` characters a line."""
    out, cur = [], ""
    for byte in text.encode("utf-8"):
        ch = chr(byte)
        esc = "\\" + ch if ch in '"\\' else ch if 32 <= byte < 127 and ch != "?" else f"\\{byte:03o}"
        cur += esc
        if len(cur) >= width:
            out.append(f'"{cur}"')
            cur = ""
    if cur or not out:
        out.append(f'"{cur}"')
    return out


def _size_table() -> list[dict]:
    return [{"macro": f"LG_{name.upper()}", "index": i} for i, name in enumerate(SIZES)]


def render_wrapper_header(spec: ModuleSpec) -> str:
    """The text of :data:`WRAPPER_HEADER`: after its ``len(spec.cheader)`` header lines (which name the
    model), the same for every model."""
    return _environment().get_template("wrapper.h.j2").render(cheader=spec.cheader, sizes=_size_table())


def render_bodies(spec: ModuleSpec, module_name: str) -> dict:
    """File name -> C text of the expression bodies and the model data (see :attr:`Generated.c_sources`)."""
    out = {BODY_HEADER: render(spec, "body.h.j2"), WRAPPER_HEADER: render_wrapper_header(spec)}
    for part in BODY_PARTS:
        if (part != "jac" or spec.has_jac) and (part != "data" or spec.blocks or spec.tables):
            out[f"lg_{part}.c"] = render(spec, "body.c.j2", part=part, header=BODY_HEADER,
                                         split=split_rhs(spec) if part == "rhs" else None)
    meta = json.dumps(module_meta(spec), sort_keys=True, separators=(",", ":"))
    out["lg_meta.c"] = render(spec, "meta.c.j2", header=BODY_HEADER, meta=c_string_lines(meta),
                              module=module_name, wrapper=WRAPPER_NAME, sizes=_size_table())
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
        The content hash, if already computed by :func:`~.key.content_key` with the same arguments.

    Returns
    -------
    Generated
    """
    t0 = time.perf_counter()
    h = key or content_key(eom, cse=cse, jacobian=jacobian, fingerprint=fingerprint)
    spec, rd = module_spec(eom, cse=cse, jacobian=jacobian, key=h)
    source = render_module(spec)
    c_sources = render_bodies(spec, f"{eom.name}_{h[:12]}")
    info = dict(
        n=spec.n, nf=spec.nf, nh=spec.nh, nx=spec.nx, mass_kind=spec.mass.kind, half_kind=spec.half.kind,
        n_constants=spec.nk, n_temporaries=len(rd.rrep), cse=cse, jacobian=spec.has_jac,
        constraints=spec.cons.m if spec.cons else 0,
        rhs_temporaries=len(spec.rhs.tmp0) + len(spec.rhs.tmp1),
        linear_blocks=[dict(factor=b.factor, rows=b.nrows, columns=b.ncols, nnz=b.nnz, dense=b.dense)
                       for b in spec.blocks],
        block_nnz=sum(b.nnz for b in spec.blocks),
    )
    return Generated(source, h, f"{eom.name}_{h[:12]}", rd.ops_before, rd.ops_after, info,
                     time.perf_counter() - t0, spec, c_sources)
