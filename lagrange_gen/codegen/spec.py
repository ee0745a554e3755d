"""The typed description of an emitted module: what the templates receive.

A :class:`ModuleSpec` holds every name, size, index and printed line of one module; the
templates (``templates/*.j2``) only loop over its lists and branch on its kinds.  It is built by
:func:`lagrange_gen.codegen.sections.module_spec` and serialises to JSON (:meth:`ModuleSpec.to_dict`)
for the per-model golden files of the tests.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from lagrange_gen.codegen.layout import StateLayout

__all__ = ["MATRIX_KINDS", "EXPLICIT_INVERSE_MAX", "MatrixSpec", "NamesSpec", "SetupSpec", "RhsSpec", "PostSpec", "JacSpec", "ArraySpec",
           "BlockSpec", "ConstraintSpec", "EventSpec", "ContactSpec", "ModuleSpec"]

#: The structures of a matrix solved at run time (``templates/matrix.c.j2`` has one macro per kind):
#: ``none`` (empty), ``const`` (only parameters: LU-factored once per parameter set), ``diag_const``
#: (inverted once per parameter set), ``diag_state`` (divided through at each call), ``general``
#: (LU-factored at each call).
MATRIX_KINDS = ("none", "const", "diag_const", "diag_state", "general")
#: Largest constant matrix whose explicit inverse replaces the LU solve in ``_rhs`` (:attr:`MatrixSpec.explicit`);
#: beyond it the inverse costs ``n**3`` per parameter set (and per switch of an event-driven run) for an
#: ``n**2`` product that no longer gains over the solve.
EXPLICIT_INVERSE_MAX = 64


@dataclass(frozen=True)
class MatrixSpec:
    """A matrix solved numerically: the mass matrix ``M`` or the half-DOF matrix ``A``.

    Attributes
    ----------
    label : str
        ``"M"`` or ``"A"``.
    kind : str
        One of :data:`MATRIX_KINDS`.
    size : int
        Rows (= columns).
    status : int
        Status code returned when it is singular.
    lu, piv, inv : str
        The members of the parameter context holding its LU factors, pivots and inverse diagonal.
    local, lpiv : str
        The local array and pivots of a state-dependent matrix.
    vec, vec_i : str
        The right-hand-side vector solved in place by ``_rhs``, and its element ``i``.
    mat : str
        The Jacobian block (``size`` x ``ncol``, row-major) solved in place by ``_jac``.
    ncol : int
        Columns of ``mat`` (the state size).
    setup : tuple of str
        Lines of ``_setup`` filling ``lu`` (``const``; ``raw_local`` when :attr:`explicit`) or ``inv``
        (``diag_const``).
    fill : tuple of str
        Lines filling ``local`` (``general``: row-major, ``diag_state``: the diagonal).
    invt : str
        The context's member holding the transposed inverse (:attr:`explicit`).
    raw_local, raw, ok : str
        (:attr:`explicit`) The local array ``_setup`` fills, the context's copy of the matrix last
        factored, and its flag (0 in a zeroed context): the factors and the inverse are kept when the
        matrix is the same to the bit (a switch of an event-driven run sets up the constants of its new
        modes, the matrix unchanged).
    """

    label: str
    kind: str
    size: int
    status: int
    lu: str
    piv: str
    inv: str
    local: str
    lpiv: str
    vec: str
    vec_i: str
    mat: str
    ncol: int
    setup: tuple = ()
    fill: tuple = ()
    invt: str = ""
    raw_local: str = ""
    raw: str = ""
    ok: str = ""

    def __post_init__(self) -> None:
        if self.kind not in MATRIX_KINDS:
            raise ValueError(f"matrix kind {self.kind!r} is not one of {MATRIX_KINDS}")

    @property
    def nn(self) -> int:
        """Entries of the full matrix."""
        return self.size * self.size

    @property
    def explicit(self) -> bool:
        """Whether ``_rhs`` applies the explicit inverse (``invt``, transposed: ``invt[j * size + i]``
        is ``(M^-1)_ij``) instead of the LU solve: a constant matrix of at most
        :data:`EXPLICIT_INVERSE_MAX` rows.  The inverse is formed once per parameter set from the LU
        factors (all columns at once, row operations); applied as ``y = sum_j invt[j] x_j`` its
        products are independent, where the two triangular solves are a chain of dependent sums
        (~0.6 us of the freight car's ~1 us right-hand side, 22 rows)."""
        return self.kind == "const" and self.size <= EXPLICIT_INVERSE_MAX and bool(self.invt and self.raw_local)

    @property
    def ninvt(self) -> int:
        """Entries of the context's ``invt`` array (1 when :attr:`explicit` is off)."""
        return self.nn if self.explicit else 1

    @property
    def constant(self) -> bool:
        """Factored once per parameter set (``const``, ``diag_const``)."""
        return self.kind in ("const", "diag_const")


@dataclass(frozen=True)
class NamesSpec:
    """The names of the module's vectors, and its inertial coefficients.

    ``defaults`` are the printed default values (ordered as ``params``); ``inertia`` holds
    ``(q_i, q_j, repr of the sympy string)`` of every non-zero ``a_ij`` with ``j >= i``.
    """

    params: tuple
    defaults: tuple
    inputs: tuple
    outputs: tuple
    elements: tuple
    inertia: tuple


@dataclass(frozen=True)
class SetupSpec:
    """``_setup``: declarations of the setup temporaries, then the lines computing the constants ``c.k``."""

    decl: tuple
    lines: tuple


@dataclass(frozen=True)
class RhsSpec:
    """``_rhs``: ``q'_f`` copied, stage-0 temporaries, ``b``, the solve of ``A``, ``q'_h`` scattered,
    stage-1 temporaries (those needing ``q'_h``), ``f``, the solve of ``M``."""

    decl: tuple
    qd: tuple
    tmp0: tuple
    b: tuple
    scatter: tuple
    tmp1: tuple
    f: tuple


@dataclass(frozen=True)
class PostSpec:
    """``_rhs_post``: the right-hand side, then the output temporaries not computed by it and the outputs ``y``."""

    decl: tuple
    tmp: tuple
    out: tuple


@dataclass(frozen=True)
class EventSpec:
    """``lg_events``: the event functions ``g`` of the switching relations (:mod:`lagrange_gen.derivation.nonsmooth`),
    evaluated after ``lg_rhs`` at the same point: declarations, the temporaries they need, ``g[k] = ...``;
    ``rhs``: whether any of them reads what only ``lg_rhs`` gives (the rates ``xd``: accelerations and
    half-DOF rates, or the stuck contacts' forces ``c->lam``).  Without, the event location evaluates
    ``lg_events`` alone at the interpolated states.  ``rhs_each``: the same per relation, as the C
    initialiser of ``lg_ev_rhs`` (``"0, 1, ..."``, 1 where ``g[k]`` reads a result of ``lg_rhs``): a step
    whose switched relations read none is located on ``lg_events`` alone."""

    decl: tuple = ()
    tmp: tuple = ()
    g: tuple = ()
    rhs: bool = True
    rhs_each: str = "0"


@dataclass(frozen=True)
class ContactSpec:
    """The stuck rows of the DryFriction contacts (:class:`lagrange_gen.derivation.nonsmooth.Contact`): more
    rows ``G_S q'' = gamma_S`` of the one linear system of ``_rhs``,

        [ K      -B_S^T ] [ z     ]   [ r       ]
        [ B_S     0     ] [ lam_S ] = [ gamma_S ],   B_S = [G_S 0],

    with ``K z = r`` the system already solved there (``K = M``, ``z = q''``; with implicit
    constraints ``K = [M -G^T; G 0]``, ``z = [q''; lambda]``).  It is solved by block elimination on
    the factored ``K``: ``Y = K^-1 B_S^T``, ``(G_S Y_q) lam_S = G_S z_0 - gamma_S`` over the stuck set
    ``S``, ``z = z_0 - Y lam_S`` (``lam`` into ``c->lam``, the friction forces; the implicit
    multipliers in ``z`` include the stuck contacts' share).

    ``stick`` holds the parameter index of each contact's stick flag; ``lines`` fill ``lg_G``
    (row-major, ``n x nf``) and ``gam`` ``lg_gam``; ``vec`` the vector ``z`` solved by ``K`` and ``size``
    its length (``nf``, or ``nf + m``).  ``cache``: ``K`` and ``G`` are constants of the parameter set
    (a constant or constant-diagonal mass matrix, rows of parameters other than the modes), so ``Y`` and
    the factored ``G_S Y_q`` are constants of the stuck set ``S``: ``lg_rhs`` keeps those of the last set
    in the context and refactors only when the set changes.  ``keep``: besides, ``K`` depends on no mode
    parameter or stick flag, so every contact's column ``K^-1 [G_a^T; 0]`` and the products ``G_a Y_b`` are
    formed once for the other parameters (``pmove``: the C initialiser of one flag per parameter, 1 for a
    mode parameter or stick flag) and a new stuck set only gathers them and factors ``G_S Y_q``."""

    n: int = 0
    stick: tuple = ()
    lines: tuple = ()
    vec: str = ""
    size: int = 1
    cache: bool = False
    gam: tuple = ()
    keep: bool = False
    pmove: str = "0"


@dataclass(frozen=True)
class JacSpec:
    """``_jac``: temporaries, the pieces ``R``, ``Ph`` and ``Fuh``, the half-DOF rows and the unit entries."""

    decl: tuple
    tmp: tuple
    r: tuple
    ph: tuple
    fuh: tuple
    hrows: tuple
    one: tuple


@dataclass(frozen=True)
class ArraySpec:
    """A constant array of the expression bodies: ``LG_HIDDEN const <ctype> <name>[<size>] = {<lines>};``
    (defined once, in ``lg_data.c``; declared ``extern`` by the other translation units)."""

    ctype: str
    name: str
    size: int
    lines: tuple


@dataclass(frozen=True)
class BlockSpec:
    """A linear coupling block (:class:`~.blocks.LinearBlock`): ``out[r] = sum_j B[r, j] x[j]`` over
    static data at the start of ``_rhs``, and ``J[row[r], j] += factor B[r, j]`` in ``_jac``.

    Attributes
    ----------
    dense : bool
        ``val`` is row-major ``nrows x ncols`` over the gathered columns ``col`` (else CSR:
        ``ptr`` offsets, ``col`` and ``val`` per non-zero).
    nrows, ncols, nnz : int
        Rows, gathered columns (dense) and non-zeros.
    out : str
        The local array of the block's values (named by the printed forcing rows).
    gather : str
        The local array of the gathered state (dense).
    val, col, ptr, row : str
        The names of the static arrays (``ptr`` empty for dense); ``row`` holds the forcing
        row (row of the Jacobian block ``R``) of each block row.
    factor : str
        The printed parameter factor (a parameter or a hoisted constant).
    arrays : tuple of ArraySpec
        The static data.
    """

    dense: bool
    nrows: int
    ncols: int
    nnz: int
    out: str
    gather: str
    val: str
    col: str
    ptr: str
    row: str
    factor: str
    arrays: tuple


@dataclass(frozen=True)
class ConstraintSpec:
    """The implicit constraints of a module (:mod:`lagrange_gen.derivation.multipliers`): ``_rhs`` fills the local
    ``vec[size]`` with ``[f; gamma]``, the mass matrix spec solves the augmented system
    ``[M -G^T; G 0] [q''_f; lambda] = [f; gamma]`` in it, and ``copy`` moves ``q''_f`` into ``xd``;
    the multipliers stay in ``vec[nf + k]`` for the outputs.

    Attributes
    ----------
    m : int
        Constraint rows.
    vec : str
        The local array.
    size : int
        ``nf + m``.
    names : tuple of str
        The constraint of each row.
    copy : tuple of str
        ``xd[n + i] = vec[i]`` lines.
    """

    m: int
    vec: str
    size: int
    names: tuple
    copy: tuple


@dataclass(frozen=True)
class ModuleSpec:
    """Everything one emitted module is made of (see the module docstring).

    Attributes
    ----------
    name, version, hash : str
        Model name, lagrange_gen version and content hash.
    header : tuple of str
        The comment lines opening the ``.pyx`` file.
    cheader : tuple of str
        The same, as C comments: the lines opening each C file of the expression bodies.
    layout : StateLayout
        The state ``x = [q, q'_f]``.
    names : NamesSpec
        Parameters, inputs, outputs, elements, inertial coefficients.
    np, nw, nout, ne, nk : int
        Parameters, inputs, outputs, elements, hoisted constants.
    lti_block : int
        Steps per block of the compiled modal recursion.
    mass, half : MatrixSpec
        ``M`` (coordinates with inertia) and ``A`` (half DOF).
    setup, rhs, post : SetupSpec, RhsSpec, PostSpec
        The bodies of ``_setup``, ``_rhs`` and ``_rhs_post``.
    jac : JacSpec or None
        The analytic Jacobian (None: finite differences).
    blocks : tuple of BlockSpec
        The linear coupling blocks of the forcing (:mod:`.blocks`); their data is ``lg_data.c``.
    cons : ConstraintSpec or None
        The implicit constraints (None: ``mass`` is ``M`` alone).
    tables : tuple of ArraySpec
        Constant arrays that functions of the expressions print by name
        (:meth:`~.printer.CPrinter.c_array`: a contact table's pieces), one copy each in
        ``lg_data.c``, declared ``extern`` by the other translation units.
    """

    name: str
    version: str
    hash: str
    header: tuple
    cheader: tuple
    layout: StateLayout
    names: NamesSpec
    np: int
    nw: int
    nout: int
    ne: int
    nk: int
    lti_block: int
    mass: MatrixSpec
    half: MatrixSpec
    setup: SetupSpec
    rhs: RhsSpec
    post: PostSpec
    jac: JacSpec | None
    blocks: tuple = ()
    cons: ConstraintSpec | None = None
    events: EventSpec = EventSpec()
    contacts: ContactSpec = ContactSpec()
    tables: tuple = ()

    # sizes read by the templates (arrays of C need at least one entry)
    @property
    def n(self) -> int:  # noqa: D102
        return self.layout.n

    @property
    def nf(self) -> int:  # noqa: D102
        return self.layout.nf

    @property
    def nh(self) -> int:  # noqa: D102
        return self.layout.nh

    @property
    def nx(self) -> int:  # noqa: D102
        return self.layout.nx

    @property
    def np1(self) -> int:  # noqa: D102
        return max(1, self.np)

    @property
    def nw1(self) -> int:  # noqa: D102
        return max(1, self.nw)

    @property
    def nf1(self) -> int:  # noqa: D102
        return max(1, self.nf)

    @property
    def nm1(self) -> int:
        """Rows of the matrix solved for the accelerations (``nf``, or ``nf + m`` augmented), at least 1."""
        return max(1, self.mass.size)

    @property
    def nh1(self) -> int:  # noqa: D102
        return max(1, self.nh)

    @property
    def nk_cap(self) -> int:
        """Room for the hoisted constants in the parameter context: ``nk`` rounded up to a power of two
        (kept from when the module's object was shared only by models of one size; the context is now
        opaque to the module, allocated with ``lg_ctx_size``, so this only fixes the layout)."""
        return 1 << max(0, self.nk - 1).bit_length()

    @property
    def ny1(self) -> int:  # noqa: D102
        return max(1, self.nout + self.ne)

    @property
    def nev(self) -> int:
        """Event functions (switching relations)."""
        return len(self.events.g)

    @property
    def nev1(self) -> int:  # noqa: D102
        return max(1, self.nev)

    @property
    def nc(self) -> int:
        """DryFriction contacts (stuck rows)."""
        return self.contacts.n

    @property
    def nc1(self) -> int:  # noqa: D102
        return max(1, self.contacts.n)

    @property
    def has_jac(self) -> bool:
        """An analytic Jacobian is emitted."""
        return self.jac is not None

    def to_dict(self) -> dict:
        """Plain data (tuples as lists), for JSON (``cons`` only when there are implicit constraints)."""
        d = dataclasses.asdict(self)
        if d.get("cons") is None:
            d.pop("cons", None)
        return d
