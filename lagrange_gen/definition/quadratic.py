r"""Constant quadratic forms: stiffness and damping given as matrices, not as energy terms.

A large linear coupling (the rail pads of a modal rail on sleepers: every mode to every
sleeper) written as a sympy energy costs ``O(nnz)`` sympy products to build and then a
differentiation of the whole Lagrangian.  :meth:`lagrange_gen.Model.quadratic_potential` and
:meth:`lagrange_gen.Model.quadratic_dissipation` take the matrix instead:

.. math::

    V \mathrel{+}= \tfrac12\, s\, q_c^T K q_c, \qquad
    D \mathrel{+}= \tfrac12\, s\, \dot q_c^T C \dot q_c ,

over a list ``q_c`` of the model's coordinates, with ``K`` and ``C`` constant symmetric
matrices (numbers or parameter expressions) and ``s`` a parameter factor.  Lagrange's equations
then get the generalised forces ``-s K q_c`` and ``-s C q_c'`` in the rows of ``q_c``
(``dV/dq = s K q``, ``dD/dq' = s C q'``, by the symmetry of ``K`` and ``C``).  The derivation
(:func:`form_rows`) adds them to the forcing rows directly, built once from the non-zeros, so
they are never expanded into energy terms nor differentiated; the linearisation, the code
generator's linear coupling blocks (:mod:`lagrange_gen.codegen.blocks`) and every evaluator see
them as part of the forcing ``f`` of ``M q'' = f``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy as sp
from mpmath.libmp import from_float as _from_float
from sympy.core.function import AppliedUndef

try:  # sympy's private term sort (sympy 1.12-1.14); without it the sums are built by sp.Add itself
    from sympy.core.add import _addsort
except ImportError:  # pragma: no cover - depends on the installed sympy
    _addsort = None

from lagrange_gen.common.errors import ModelError
from lagrange_gen.common.numbers import finite

__all__ = ["QuadraticForm", "parse_matrix", "form_rows"]

SYMMETRY_RTOL = 1e-10
"""Numeric entries count as symmetric when ``|K_ij - K_ji| <= SYMMETRY_RTOL * max |K|`` (the
stored form is then ``(K + K^T) / 2``), so a matrix computed as ``Phi^T Phi`` is accepted."""


@dataclass(frozen=True)
class QuadraticForm:
    """``(1/2) factor x^T A x`` over ``coordinates`` (``x = q`` for a potential, ``q'`` for a dissipation).

    Attributes
    ----------
    kind : str
        ``"potential"`` (``A = K``) or ``"dissipation"`` (``A = C``).
    coordinates : tuple
        The model's coordinates (dynamicsymbols) the matrix rows and columns refer to.
    rows : tuple
        Row ``i`` of the (symmetric) matrix as a tuple of ``(j, value)``, non-zeros only; values
        are Python floats or ints (a numeric matrix) or sympy expressions of parameters.
    factor : sympy expression
        Parameter factor ``s`` multiplying the matrix.
    call : str
        The call that declared it (``"model.quadratic_potential(...) #1"``), for messages.
    """

    kind: str
    coordinates: tuple
    rows: tuple
    factor: sp.Expr
    call: str

    @property
    def nnz(self) -> int:
        """Number of non-zero entries of the matrix."""
        return sum(len(r) for r in self.rows)

    def matrix(self) -> sp.Matrix:
        """The full matrix ``factor * A`` as a sympy Matrix (for inspection and tests)."""
        n = len(self.coordinates)
        A = sp.zeros(n, n)
        for i, row in enumerate(self.rows):
            for j, v in row:
                A[i, j] = self.factor * sp.sympify(v)
        return A

    def energy(self, t) -> sp.Expr:
        """The energy ``(1/2) factor x^T A x`` written out in sympy (for comparisons; ``O(nnz)``)."""
        xs = [c if self.kind == "potential" else c.diff(t) for c in self.coordinates]
        return self.factor * sp.Add(*[sp.sympify(v) * xs[i] * xs[j] for i, row in enumerate(self.rows) for j, v in row]) / 2


def _real(v, call: str, i: int, j: int):
    """A numeric entry as a sympy number (integers stay exact), refusing NaN, infinities and complex values."""
    if isinstance(v, (bool, np.bool_)):
        raise ModelError(f"{call}: entry ({i}, {j}) is a boolean, not a number")
    if isinstance(v, (int, np.integer)):
        return sp.Integer(int(v))
    if isinstance(v, (complex, np.complexfloating)):
        raise ModelError(f"{call}: entry ({i}, {j}) = {v} is complex; the matrix entries must be real")
    return sp.Float(finite(v, f"{call}: entry ({i}, {j})", what="number or parameter expression"))


def _not_square(call: str, shape) -> ModelError:
    return ModelError(f"{call}: the matrix must be square (n x n for n coordinates), got shape {tuple(shape)}")


def _numeric_rows(arr: np.ndarray, call: str) -> tuple:
    """Rows of a numeric square array: finite, symmetric to :data:`SYMMETRY_RTOL`, stored as ``(A + A^T)/2``."""
    if arr.dtype.kind == "c":
        raise ModelError(f"{call}: the matrix is complex; the entries must be real")
    exact = arr.dtype.kind in "iu"
    a = arr.astype(float)
    bad = ~np.isfinite(a)
    if bad.any():
        i, j = map(int, np.argwhere(bad)[0])
        raise ModelError(f"{call}: entry ({i}, {j}) is {a[i, j]}; the matrix entries must be finite")
    scale = float(np.abs(a).max()) if a.size else 0.0
    asym = np.abs(a - a.T)
    if asym.size and float(asym.max()) > SYMMETRY_RTOL * scale:
        i, j = map(int, np.unravel_index(int(np.argmax(asym)), asym.shape))
        raise ModelError(f"{call}: the matrix is not symmetric: entry ({i}, {j}) = {a[i, j]:g} but ({j}, {i}) = "
                         f"{a[j, i]:g}; a quadratic form q^T K q / 2 has a symmetric matrix (use (K + K^T)/2)")
    if not exact:
        a = (a + a.T) / 2
    rows = []
    for i in range(a.shape[0]):
        js = np.nonzero(a[i])[0].tolist()
        vals = arr[i, js].tolist() if exact else a[i, js].tolist()  # Python ints / floats
        rows.append(tuple(zip(js, vals)))
    return tuple(rows)


def _symbolic_rows(A, call: str, check_expr) -> tuple:
    """Rows of a sympy matrix or object array: each entry checked, exact symmetry (``expand(a - b) == 0``)."""
    n = A.shape[0]
    if isinstance(A, sp.MatrixBase):
        items = A.todok().items()
    else:
        items = [((i, j), A[i, j]) for i in range(n) for j in range(n)]
    vals: dict = {}
    for (i, j), v in items:
        if isinstance(v, sp.Basic) or isinstance(v, str):
            e = check_expr(v, f"{call}: entry ({i}, {j})")
            if e.has(sp.nan, sp.zoo, sp.oo, -sp.oo) or e.is_real is False:
                raise ModelError(f"{call}: entry ({i}, {j}) = {e} is not a finite real number")
        else:
            e = _real(v, call, i, j)
        if e != 0:
            vals[(i, j)] = e
    rows: list = [[] for _ in range(n)]
    for (i, j), v in vals.items():
        w = vals.get((j, i), sp.S.Zero)
        if v != w and sp.expand(v - w) != 0:
            raise ModelError(f"{call}: the matrix is not symmetric: entry ({i}, {j}) = {v} but ({j}, {i}) = {w}; "
                             f"a quadratic form q^T K q / 2 has a symmetric matrix (use (K + K^T)/2)")
        rows[i].append((j, v if j >= i else vals[(j, i)]))
    return tuple(tuple(sorted(r, key=lambda p: p[0])) for r in rows)


def parse_matrix(A, n: int, call: str, check_expr) -> tuple:
    """The validated, symmetric rows of ``A`` (see :class:`QuadraticForm`).

    Parameters
    ----------
    A : array-like, scipy.sparse matrix or sympy Matrix
        An ``n x n`` symmetric matrix of numbers or parameter expressions.
    n : int
        The number of coordinates.
    call : str
        The call, for messages.
    check_expr : callable
        ``check_expr(expr, where) -> sympy expression``: the model's check of a symbolic entry
        (declared names; it must also refuse coordinates, inputs and ``t``).

    Raises
    ------
    ModelError
        Not square, the wrong size, not symmetric, a non-finite entry, or a symbolic entry that
        uses anything but parameters.
    """
    if hasattr(A, "tocoo") and hasattr(A, "nnz") and not isinstance(A, sp.MatrixBase):  # scipy.sparse
        A = A.toarray()
    if not isinstance(A, sp.MatrixBase):
        try:
            A = np.asarray(A)
        except Exception as exc:  # ragged lists and the like
            raise ModelError(f"{call}: the matrix is not a 2-D array ({exc})") from None
        if A.dtype.kind not in "iufcO":
            raise ModelError(f"{call}: the matrix must hold numbers or parameter expressions, got dtype {A.dtype}")
    shape = A.shape
    if len(shape) != 2 or shape[0] != shape[1]:
        raise _not_square(call, shape)
    if shape[0] != n:
        raise ModelError(f"{call}: the matrix is {shape[0]} x {shape[1]} but {n} coordinate{'s are' if n != 1 else ' is'} "
                         f"given; row and column i refer to coordinate i")
    if isinstance(A, np.ndarray) and A.dtype.kind != "O":
        return _numeric_rows(A, call)
    return _symbolic_rows(A, call, check_expr)


def _float_symbol_key(t):
    """Sort key reproducing :meth:`sympy.Basic.compare` on ``Float * Symbol`` products (see :func:`_canonical_sum`)."""
    c, x = t.args
    hc = x._hashable_content()
    return (c._mpf_, c._prec, len(hc), hc)


def _canonical_sum(terms: list) -> sp.Expr:
    """``Add(*terms)`` for distinct terms ``number * symbol``, without sympy's term collection.

    sympy's ``Add`` sorts its terms with :meth:`sympy.Basic.compare`, which for two products
    ``Float * Symbol`` compares the Floats' ``(_mpf_, _prec)`` tuples, then the symbols'
    hashable contents (length first): :func:`_float_symbol_key` gives that order directly, at
    Python tuple-comparison speed; other terms go through sympy's own sort.  The result equals
    ``sp.Add(*terms)`` (tested), in ``O(n log n)`` instead of sympy's flattening.
    """
    if len(terms) == 1:
        return terms[0]
    if _addsort is None:  # pragma: no cover - depends on the installed sympy
        return sp.Add(*terms)
    terms = list(terms)
    if all(t.is_Mul and len(t.args) == 2 and t.args[0].is_Float and t.args[1].is_Symbol for t in terms):
        terms.sort(key=_float_symbol_key)
    else:
        _addsort(terms)
    return sp.Add._from_args(terms, True)


def _new_float(x: float) -> sp.Float:
    """``sp.Float(x)`` for a finite Python float, without Float's argument parsing (the same object)."""
    return sp.Float._new(_from_float(x, 53, "n"), 53)


def _term(c, s) -> sp.Expr:
    """``c * s`` for a sympy number ``c != 0`` and a symbol ``s``, built without Mul's flattening."""
    if c is sp.S.One:
        return s
    return sp.Mul._from_args((c, s), True)


def form_rows(forms, position: dict, table, where_dep: dict) -> dict:
    """The generalised forces of the quadratic forms, per coordinate row.

    For each form ``(1/2) s x^T A x`` the row of coordinate ``q_i`` gets ``-s sum_j A_ij x_j``
    (``x`` the positions for a potential, the rates for a dissipation).  Entries are grouped by
    their parameter factor (``A_ij s = c_ij p``, ``c_ij`` a number), giving ``p * sum_j (-c_ij) x_j``
    with the sum built once in canonical order: ``O(nnz log)`` work, no expansion and no
    differentiation.

    Parameters
    ----------
    forms : sequence of QuadraticForm
    position : dict
        Independent coordinate (dynamicsymbol) -> row index.
    table : SymbolTable
        The plain symbols (``table.q``, ``table.rates``).
    where_dep : dict
        Coordinates removed by constraints -> the expression they equal (refused here).

    Returns
    -------
    dict
        Row index -> list of sympy terms to add to that forcing row.

    Raises
    ------
    ModelError
        When a form involves a coordinate a constraint eliminates.
    """
    out: dict = {}
    for form in forms:
        for c in form.coordinates:
            if c in where_dep:
                raise ModelError(
                    f"{form.call} acts on coordinate {c.func.__name__!r}, which the constraint "
                    f"{c.func.__name__} = {where_dep[c]} eliminates; quadratic forms over constrained coordinates are "
                    f"not supported: write this part as model.potential_energy / model.dissipation, or give the form "
                    f"over independent coordinates only"
                )
        xs = [table.q[c] if form.kind == "potential" else table.rates[c] for c in form.coordinates]
        c0, p0 = form.factor.as_coeff_Mul()
        for i, row in enumerate(form.rows):
            if not row:
                continue
            groups: dict = {}
            for j, v in row:
                if isinstance(v, float):
                    c, p = (_new_float(-v) if c0 is sp.S.One else -c0 * _new_float(v)), p0
                elif isinstance(v, int):
                    c, p = -c0 * sp.Integer(v), p0
                elif v.is_Number:
                    c, p = -c0 * v, p0
                else:
                    c, p = (-v * form.factor).as_coeff_Mul()
                if c != 0:
                    groups.setdefault(p, []).append(_term(c, xs[j]))
            terms = out.setdefault(position[form.coordinates[i]], [])
            for p, ts in groups.items():
                if p == 1:
                    terms.extend(ts)
                else:
                    terms.append(sp.Mul(p, _canonical_sum(ts)))
    return out
