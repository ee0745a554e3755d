r"""Linear coupling blocks: the parts of the forcing rows that are linear in the state with constant coefficients.

Large linear models couple many coordinates through constant numbers times a parameter: the
pads of a modal rail on sleeper masses give every mode equation ``k_pad sum_j phi_k(x_j) z_j``
and every sleeper equation ``k_pad sum_k phi_k(x_j) q_k`` (``2 N n_s`` products, and as many in
the rates through ``c_pad``).  Printed as straight-line code they cost the compiler time
superlinear in their number; as a loop over a constant matrix they cost nothing to compile and
the same flops at run time.

:func:`find_blocks` splits each forcing row ``f_r`` (rows of the coordinates with inertia) as

.. math::

    f_r = g_r(q, q', u, t) + \sum_b c_b \sum_j B^{(b)}_{r j} x_j ,

where ``x`` is the state ``[q, q'_f]``, every ``c_b`` is a parameter-only factor (a run-time
parameter, a monomial of them, or any expression of parameters) and every ``B^(b)`` is a matrix
of numbers.  A factor is taken as a block only when it has at least :data:`BLOCK_MIN_NNZ`
non-zero coefficients and at least :data:`BLOCK_MIN_ROW_NNZ` per row on average (diagonal or
banded couplings, as short as the straight-line code, stay in ``g_r``).  The rows then read
``g_r + sum_b c_b y^(b)_r`` with the symbols ``y^(b)_r`` (:attr:`LinearBlock.symbols`), computed
by a mat-vec over static data at the start of the right-hand side; the Jacobian adds
``c_b B^(b)`` to ``df/dx``.  The search is syntactic: it walks the sums and products of each
row, distributing numbers and parameter factors into sums, and never expands anything else.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from mpmath.libmp import to_float as _mpf_to_float

__all__ = ["LinearBlock", "find_blocks", "BLOCK_MIN_NNZ", "BLOCK_MIN_ROW_NNZ", "BLOCK_DENSE_FILL"]

#: A parameter factor becomes a block only with at least this many non-zero coefficients.
BLOCK_MIN_NNZ = 256
#: ... and at least this many per row on average (a diagonal or tridiagonal coupling stays unrolled).
BLOCK_MIN_ROW_NNZ = 4.0
#: A block whose non-zeros fill at least this fraction of its (rows x columns) is stored dense
#: (gathered columns, row-major values); below, as compressed sparse rows.
BLOCK_DENSE_FILL = 0.75


@dataclass(frozen=True)
class LinearBlock:
    """One block ``f[rows[i]] += factor * sum_j B[i, j] x[j]`` (CSR over its rows).

    Attributes
    ----------
    factor : sympy expression
        Parameter-only factor ``c_b``.
    rows : tuple of int
        The forcing rows (indices into the rows of the coordinates with inertia) the block adds to.
    indptr : tuple of int
        ``len(rows) + 1`` offsets into ``indices`` / ``data`` (CSR).
    indices : tuple of int
        State positions ``j`` (into ``x = [q, q'_f]``) of the non-zeros, row by row, increasing.
    data : tuple of float
        The coefficients ``B[i, j]``.
    symbols : tuple
        The sympy symbols ``y_i`` standing for ``sum_j B[i, j] x_j`` in the rewritten rows.
    """

    factor: sp.Expr
    rows: tuple
    indptr: tuple
    indices: tuple
    data: tuple
    symbols: tuple

    @property
    def nnz(self) -> int:
        """Number of non-zero coefficients."""
        return len(self.data)

    @property
    def columns(self) -> tuple:
        """The state positions the block reads, increasing."""
        return tuple(sorted(set(self.indices)))

    @property
    def fill(self) -> float:
        """``nnz / (rows x columns)``."""
        return self.nnz / max(1, len(self.rows) * len(self.columns))

    def dense(self) -> list:
        """The values as a row-major ``len(rows) x len(columns)`` list (zeros filled in)."""
        cols = {c: k for k, c in enumerate(self.columns)}
        out = [0.0] * (len(self.rows) * len(cols))
        for i in range(len(self.rows)):
            for p in range(self.indptr[i], self.indptr[i + 1]):
                out[i * len(cols) + cols[self.indices[p]]] = self.data[p]
        return out


def _float(a) -> float:
    """``float(a)`` of a sympy number, without sympy's renormalisation for the common Floats and Integers."""
    if a.is_Float and a._prec <= 53:
        return _mpf_to_float(a._mpf_)  # exact: the mantissa fits a double
    if a.is_Integer:
        return float(a.p)
    return float(a)


class _Splitter:
    """Splits expressions into linear state terms with parameter factors, and the rest."""

    def __init__(self, states: dict, params: frozenset) -> None:
        self.S = states
        self.P = params
        self.kind: dict = {}

    def _kind(self, e) -> int:
        """0: no symbols, 1: parameters only, 2: anything else (memoised: shared subtrees are walked once)."""
        if not e.args:
            if e.is_Symbol:
                return 1 if e in self.P else 2
            return 0 if e.is_number else 2
        k = self.kind.get(e)
        if k is None:
            k = 0
            for a in e.args:
                k = max(k, self._kind(a))
                if k == 2:
                    break
            self.kind[e] = k
        return k

    def split(self, e, coef: float, factor, lin: list, rest: list) -> None:
        """Append ``(factor, state position, coef)`` of each linear term of ``coef * factor * e`` to
        ``lin``, and every other term (times ``coef * factor``) to ``rest`` (``coef`` a float)."""
        if e.is_Add:
            for a in e.args:
                self.split(a, coef, factor, lin, rest)
            return
        if e.is_Symbol:
            pos = self.S.get(e)
            if pos is not None:
                lin.append((factor, pos, coef))
                return
        elif e.is_Mul:
            c, fac, other = coef, [], []
            for a in e.args:
                if a.is_Number:
                    c *= _float(a)
                elif self._kind(a) < 2:
                    fac.append(a)
                else:
                    other.append(a)
            if len(other) == 1 and (other[0].is_Add or other[0] in self.S):
                if fac:
                    factor = fac[0] if len(fac) == 1 and factor is sp.S.One else factor * sp.Mul(*fac)
                self.split(other[0], c, factor, lin, rest)
                return
        rest.append(e if coef == 1.0 and factor is sp.S.One else sp.Float(coef) * factor * e)


def find_blocks(rows: list, states: dict, params, *, min_nnz: int | None = None,
                min_row_nnz: float | None = None) -> tuple[list, list]:
    """The linear coupling blocks of the forcing ``rows``, and the rows rewritten with them.

    Parameters
    ----------
    rows : list of sympy expressions
        The forcing rows ``f_r`` of the coordinates with inertia.
    states : dict
        State symbol -> its position in ``x = [q, q'_f]`` (the coordinates and the rates of the
        coordinates with inertia; not the half-DOF rates, inputs or time).
    params : iterable of sympy symbols
        The run-time parameters.
    min_nnz, min_row_nnz : optional
        Override :data:`BLOCK_MIN_NNZ` and :data:`BLOCK_MIN_ROW_NNZ`.

    Returns
    -------
    (list, list of LinearBlock)
        The rows, with ``g_r + sum_b c_b y^(b)_r`` where a block applies (other rows are returned
        unchanged, as the same objects), and the blocks, ordered by their first appearance.
    """
    min_nnz = BLOCK_MIN_NNZ if min_nnz is None else min_nnz
    min_row_nnz = BLOCK_MIN_ROW_NNZ if min_row_nnz is None else min_row_nnz
    sp_ = _Splitter(states, frozenset(params))
    parts = []
    groups: dict = {}  # factor -> {(row, pos): coefficient}
    for r, e in enumerate(rows):
        lin: list = []
        rest: list = []
        e = sp.sympify(e)
        sp_.split(e, 1.0, sp.S.One, lin, rest)
        parts.append((lin, rest))
        for factor, pos, coef in lin:
            g = groups.setdefault(factor, {})
            g[(r, pos)] = g.get((r, pos), 0.0) + coef
    chosen = {}
    for factor, entries in groups.items():
        nz = {k: v for k, v in entries.items() if v != 0.0}
        nrows = len({r for r, _ in nz})
        if len(nz) >= min_nnz and len(nz) >= min_row_nnz * nrows:
            chosen[factor] = nz
    if not chosen:
        return list(rows), []
    blocks = []
    local: dict = {}  # (factor, row) -> symbol
    for b, (factor, nz) in enumerate(chosen.items()):
        by_row: dict = {}
        for (r, pos), v in nz.items():
            by_row.setdefault(r, []).append((pos, v))
        brows = sorted(by_row)
        syms = tuple(sp.Symbol(f"_lb{b}_{i}") for i in range(len(brows)))
        indptr, indices, data = [0], [], []
        for i, r in enumerate(brows):
            for pos, v in sorted(by_row[r]):
                indices.append(pos)
                data.append(v)
            indptr.append(len(indices))
            local[(factor, r)] = syms[i]
        blocks.append(LinearBlock(factor, tuple(brows), tuple(indptr), tuple(indices), tuple(data), syms))
    pos_sym = {p: s for s, p in states.items()}
    out = []
    for r, e in enumerate(rows):
        lin, rest = parts[r]
        if not any((factor, r) in local for factor, _, _ in lin):
            out.append(e)
            continue
        left: dict = {}  # the linear terms of factors that are not blocks, regrouped by factor
        for factor, pos, coef in lin:
            if factor not in chosen:
                left.setdefault(factor, []).append(sp.Float(coef) * pos_sym[pos])
        terms = list(rest)
        terms += [factor * sp.Add(*ts) for factor, ts in left.items()]
        terms += [factor * local[(factor, r)] for factor in chosen if (factor, r) in local]
        out.append(sp.Add(*terms))
    return out, blocks
