"""Code generation: a Cython module and the plain C of its expression bodies for an :class:`~lagrange_gen.derivation.eom.EOM`, from Jinja2 templates.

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
and the reduced expressions are printed from symengine (:class:`~.printer.FastCPrinter`), without a
conversion back to sympy; a model with a function symengine cannot hold goes through the same
steps in sympy (:func:`sympy.cse`) and sympy's printer.
The content hash written into the header is computed from the equations (:func:`content_key`),
so a build can look up its cache without generating.  The Jacobian of the right-hand side is
assembled numerically:

    D q'_h = A^-1 [df_h/dq, df_h/dq'_f]                     (implicit differentiation)
    D q''_f = M^-1 ([df_f/dq - d(M a)/dq, df_f/dq'_f] + df_f/dq'_h D q'_h)

with ``a`` the current accelerations.  Templates (``templates/`` at the repository top) hold
only loops and conditionals; every name, index and printed expression is prepared in Python
and handed over as a typed :class:`~lagrange_gen.codegen.spec.ModuleSpec`.

The package:

- :mod:`.layout`: :class:`StateLayout`, the state ``x = [q, q'_f]`` (shared with the evaluators);
- :mod:`.cse`: differentiation, hoisting and elimination (:func:`~.cse.eliminate`);
- :mod:`.printer`: :class:`FastCPrinter` (symengine to plain C), :class:`CPrinter` (sympy to plain C, its
  fallback) and :class:`CythonPrinter`;
- :mod:`.spec` and :mod:`.sections`: the :class:`ModuleSpec` and how it is built from an EOM;
- :mod:`.key`: :func:`content_key` and :func:`generator_fingerprint` (over this whole package and
  every template);
- :mod:`.emit`: :func:`generate`, rendering the templates.
"""
from __future__ import annotations

from lagrange_gen.codegen.emit import Generated, generate, render
from lagrange_gen.codegen.key import TEMPLATE_DIR, content_key, generator_fingerprint
from lagrange_gen.codegen.layout import StateLayout
from lagrange_gen.codegen.printer import MAX_PRODUCT_POWER, CPrinter, CythonPrinter
from lagrange_gen.codegen.sections import module_spec, plain_c
from lagrange_gen.codegen.spec import MATRIX_KINDS, ModuleSpec

__all__ = ["Generated", "generate", "render", "content_key", "generator_fingerprint", "CythonPrinter", "CPrinter",
           "MAX_PRODUCT_POWER", "TEMPLATE_DIR", "StateLayout", "ModuleSpec", "MATRIX_KINDS", "module_spec", "plain_c"]
