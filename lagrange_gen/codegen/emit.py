"""Emit a module: the :class:`~.spec.ModuleSpec` of an EOM rendered through the templates."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from ..eom import EOM
from .key import TEMPLATE_DIR, content_key
from .sections import module_spec
from .spec import ModuleSpec

__all__ = ["Generated", "generate", "render", "BODY_HEADER", "BODY_PARTS"]

#: The header of the expression bodies, declared by the Cython module (``cdef extern from``).
BODY_HEADER = "lg_body.h"
#: The translation units of the expression bodies (``templates/body.c.j2``, one per ``part``):
#: ``lg_<part>.c``, compiled apart and in parallel.
BODY_PARTS = ("setup", "rhs", "post", "jac")


@dataclass
class Generated:
    """Emitted source and what describes it.

    Attributes
    ----------
    source : str
        The complete ``.pyx`` text (header included): the Cython module (integrators, Python API),
        which declares the expression bodies from :data:`BODY_HEADER`.
    c_sources : dict
        File name -> text of the plain C of the expression bodies: :data:`BODY_HEADER` and one
        ``lg_<part>.c`` per part of :data:`BODY_PARTS` (``jac`` only with the analytic Jacobian).
    hash : str
        Content hash (SHA-256 hex) of the equations, the settings, the generator and the
        ``fingerprint`` (:func:`~.key.content_key`).
    module_name : str
        ``<model>_<hash[:12]>``.
    ops_before, ops_after : int
        Operation counts of all emitted expressions before and after hoisting and CSE.
    info : dict
        Sizes, names and structure (``mass_kind``, ``half_kind`` ...).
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
    """The Jinja2 environment of the templates (made once per process; templates are re-read when edited)."""
    global _ENV
    if _ENV is None:
        import jinja2

        _ENV = jinja2.Environment(
            loader=jinja2.FileSystemLoader(str(TEMPLATE_DIR)),
            undefined=jinja2.StrictUndefined,
            keep_trailing_newline=True,
            trim_blocks=True,
            lstrip_blocks=True,
        )
    return _ENV


def render(spec: ModuleSpec, template: str = "module.pyx.j2", **context) -> str:
    """The text of ``template`` for ``spec`` and the extra ``context`` (undefined names are errors)."""
    return _environment().get_template(template).render(spec=spec, **context)


def render_bodies(spec: ModuleSpec) -> dict:
    """File name -> C text of the expression bodies (see :attr:`Generated.c_sources`)."""
    out = {BODY_HEADER: render(spec, "body.h.j2")}
    for part in BODY_PARTS:
        if part != "jac" or spec.has_jac:
            out[f"lg_{part}.c"] = render(spec, "body.c.j2", part=part, header=BODY_HEADER)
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
    source = render(spec)
    c_sources = render_bodies(spec)
    info = dict(
        n=spec.n, nf=spec.nf, nh=spec.nh, nx=spec.nx, mass_kind=spec.mass.kind, half_kind=spec.half.kind,
        n_constants=spec.nk, n_temporaries=len(rd.rrep), cse=cse, jacobian=jacobian,
        rhs_temporaries=len(spec.rhs.tmp0) + len(spec.rhs.tmp1),
    )
    return Generated(source, h, f"{eom.name}_{h[:12]}", rd.ops_before, rd.ops_after, info,
                     time.perf_counter() - t0, spec, c_sources)
