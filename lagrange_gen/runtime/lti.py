"""Exact discretisation of linear time-invariant models (``simulate(..., method="exact")``).

For a model whose equations are affine in the states and inputs with constant coefficients,

    x' = A x + B0 w + B1 w' + B2 w'' + b0,

and cubic-spline inputs (a cubic polynomial on each output interval), the states at the output
times follow exactly from ``x_{k+1} = Phi x_k + d_k`` with ``Phi = e^{A h}`` and ``d_k`` linear in
the spline coefficients of segment k (:func:`_lti_step_matrices`: one Van Loan matrix exponential
per parameter set and step size).  The recursion runs in compiled code: modal (O(nx) per step on
the real block-diagonal form of A, the states back by one matrix product; for uniform t the whole
pass runs in cache-sized blocks with BLAS products, ``lti_modal_run``) when A is diagonalisable
with a well-conditioned basis, else dense (O(nx^2) per step).  Every output time is checked by the
same divergence guard as the integrators.

Held inputs (``simulate(..., intersample=...)``) come in the same cubic layout
(:func:`lagrange_gen.definition.inputs.hold_coefficients`): a zero-order hold ``c = [0, 0, 0, w_k]`` makes
``d_k = Gamma w_k`` with ``Gamma = int_0^h e^{As} ds B0`` (the textbook c2d), a first-order hold
``c = [0, 0, s_k, w_k]`` the triangle hold (``w' = s_k`` feeds ``B1``); the recursion is unchanged.
"""
from __future__ import annotations

import threading
from dataclasses import dataclass, field

import numpy as np

from lagrange_gen.common.errors import SimulationError
from lagrange_gen.builder.system import PerSystem, System

__all__ = ["check_lti", "lti_matrices", "lti_cache", "LTICache", "ScratchPool", "SCRATCH", "MODAL_COND_MAX",
           "MODAL_PHI_TOL"]


class ScratchPool:
    """Work arrays kept between runs of one system (fresh pages are slow to fault in).

    :meth:`take` removes the array from the pool, so two threads never share one; :meth:`give`
    puts it back for the next run.
    """

    def __init__(self) -> None:
        self._arrays: dict[str, np.ndarray] = {}
        self._lock = threading.Lock()

    def take(self, name: str, shape: tuple) -> np.ndarray:
        """The pooled array ``name`` if it has ``shape``, else a new one."""
        with self._lock:
            a = self._arrays.pop(name, None)
        return a if a is not None and a.shape == shape else np.empty(shape)

    def give(self, name: str, a: np.ndarray) -> None:
        """Keep ``a`` as the array ``name`` for the next run."""
        with self._lock:
            self._arrays[name] = a

    def names(self) -> tuple:
        """Names of the pooled arrays."""
        return tuple(self._arrays)


#: The scratch pool of each system (used by :func:`lagrange_gen.runtime.simulate.simulate` and ``"exact"``).
SCRATCH: PerSystem[ScratchPool] = PerSystem(ScratchPool)


@dataclass
class LTICache:
    """What ``method="exact"`` keeps per system for one parameter set.

    Attributes
    ----------
    p : bytes or None
        The parameter vector (bytes) the entries belong to; another one clears them.
    L : dict or None
        :func:`lti_matrices` at ``p``.
    steps : dict
        Step size -> ``(Phi, Gam)`` (:func:`_lti_step_matrices`).
    dense : dict
        Step size -> input maps of the dense recursion.
    modal : tuple, None or False
        The modal basis (:func:`_modal_basis`), None when A is ill suited, False until computed.
    modal_steps : dict
        Step size -> modal step data.
    """

    p: bytes | None = None
    L: dict | None = None
    steps: dict = field(default_factory=dict)
    dense: dict = field(default_factory=dict)
    modal: object = False
    modal_steps: dict = field(default_factory=dict)

    def reset(self, pkey: bytes) -> None:
        """Forget everything; the entries to come belong to the parameter set ``pkey``."""
        self.p, self.L, self.modal = pkey, None, False
        self.steps.clear()
        self.dense.clear()
        self.modal_steps.clear()


_LTI: PerSystem[LTICache] = PerSystem(LTICache)  # lti_cache(system); _LTI.clear(system) forgets it


def lti_cache(system: System) -> LTICache:
    """The :class:`LTICache` of ``system``."""
    return _LTI(system)



def check_lti(system: System) -> None:
    """Raise :class:`SimulationError` unless ``system`` is linear time-invariant.

    Required for ``method="exact"``: a constant mass matrix, a forcing affine in the states
    ``(q, q')`` and the inputs ``(w, w', w'')`` jointly (no products of states and inputs,
    ``eom.is_linear()`` plus the inputs), and no explicit time ``t`` (time enters only through
    the inputs).  The half-DOF rows are part of the forcing, so their matrix is then constant.
    The symbolic check is cached on the EOM.
    """
    eom = system.eom
    reason = eom._cache.get("lti_check")
    if reason is None:
        reason = _lti_reason(eom)
        eom._cache["lti_check"] = reason
    if reason:
        raise SimulationError(f"method='exact' needs a linear time-invariant model, but {system.name!r} {reason}; "
                              f"use method='dopri5' (or 'rosenbrock' if it is stiff)")


def _lti_reason(eom) -> str:
    """Why ``eom`` is not linear time-invariant ('' if it is)."""
    import sympy as sp

    def user(s):
        return str(eom.table.to_user(s))

    if not eom.is_linear():
        return "is not linear in its coordinates and rates (eom.is_linear() is False)"
    params = set(eom.params)
    for e in eom.mass:
        extra = e.free_symbols - params
        if extra:
            return f"has a mass matrix depending on {', '.join(sorted(map(user, extra)))}"
    varying = list(eom.qs) + list(eom.us) + list(eom.ws) + list(eom.wds) + list(eom.wdds)
    vs = set(varying)
    for i, fi in enumerate(eom.forcing):
        if eom.t in fi.free_symbols:
            return f"depends explicitly on time t (in the equation of {user(eom.qs[i])})"
        for a in [a for a in varying if a in fi.free_symbols]:
            dep = sp.diff(fi, a).free_symbols & vs
            if dep:
                return (f"is not affine in its states and inputs (in the equation of {user(eom.qs[i])}, the "
                        f"coefficient of {user(a)} depends on {', '.join(sorted(map(user, dep)))})")
    return ""


def lti_matrices(system: System, params=None) -> dict:
    """The constant matrices of ``x' = A x + B0 w + B1 w' + B2 w'' + b0`` of an LTI system.

    Taken from the compiled module at ``x = 0`` (exact for an affine right-hand side): ``A`` is
    the compiled Jacobian (differences of unit steps if none was generated: still exact for an
    affine model, up to rounding), the ``B`` columns are the responses to unit inputs.

    Returns
    -------
    dict
        ``A`` (nx, nx), ``B0``, ``B1``, ``B2`` (nx, nw), ``b0`` (nx,), ``nfev``, ``njev``.
    """
    from lagrange_gen.runtime.evaluators.compiled import CompiledEvaluator
    from lagrange_gen.runtime.linear import state_space

    check_lti(system)
    p = system.param_vector(params)
    mod = system.module
    if getattr(mod, "HAS_JACOBIAN", False):
        return state_space(CompiledEvaluator(system), p)
    # no analytic Jacobian: differences of unit steps (exact for an affine model, up to rounding)
    nx, nw = system.nx, len(system.inputs)
    z = np.zeros(nw)
    x = np.zeros(nx)
    b0 = mod.rhs(0.0, x, p, z, z, z)
    A = np.empty((nx, nx))
    for j in range(nx):
        A[:, j] = mod.rhs(0.0, np.eye(nx)[j].copy(), p, z, z, z) - b0
    L = state_space(_NoJacobian(CompiledEvaluator(system), A), p)
    L["nfev"] += nx
    L["njev"] = 0
    return L


class _NoJacobian:
    """An evaluator whose Jacobian is a given matrix (the differences of a module without one)."""

    def __init__(self, ev, A: np.ndarray) -> None:
        self._ev, self._A = ev, A
        self.nx, self.inputs = ev.nx, ev.inputs

    def rhs(self, *a) -> np.ndarray:
        return self._ev.rhs(*a)

    def jacobian(self, *a) -> np.ndarray:
        return self._A


def _lti_step_matrices(L: dict, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Transition ``Phi = e^{A h}`` and input map ``Gam`` (nx, 4 nw + 1) of one step h (Van Loan).

    On a step the forcing is ``P v(s)`` with ``v`` = the values of ``w_i, w_i', w_i'', w_i'''``
    (per input) and 1, ``v' = N v`` (N nilpotent: the cubic's derivative chain) and
    ``P = [B0_i, B1_i, B2_i, 0 (per input), b0]``.  Then ``expm(h [[A, P], [0, N]])`` is
    ``[[Phi, Gam], [0, e^{N h}]]`` and ``x(h) = Phi x(0) + Gam v(0)`` exactly.  This is the
    polynomial form ``sum_j G_j beta_j``, ``G_j = int_0^h e^{A(h-s)} s^j ds``, with ``B``
    folded in: the block matrix has size ``nx + 4 nw + 1`` instead of ``5 nx``.
    """
    from scipy.linalg import expm

    A = L["A"]
    nx, nw = A.shape[0], L["B0"].shape[1]
    m = 4 * nw + 1
    H = np.zeros((nx + m, nx + m))
    H[:nx, :nx] = A
    for i in range(nw):
        c = nx + 4 * i
        H[:nx, c] = L["B0"][:, i]
        H[:nx, c + 1] = L["B1"][:, i]
        H[:nx, c + 2] = L["B2"][:, i]
        H[c, c + 1] = H[c + 1, c + 2] = H[c + 2, c + 3] = 1.0
    H[:nx, nx + m - 1] = L["b0"]
    E = expm(H * h)
    return E[:nx, :nx], E[:nx, nx:]


def _step_groups(tt: np.ndarray) -> tuple[list, np.ndarray]:
    """Distinct output spacings (equal to relative 1e-10: rounding of t) and each step's group."""
    hs = np.diff(tt)
    lo, hi = hs.min(), hs.max()
    # equal steps differ by the rounding of t itself (large at epoch times) and of the spacing
    tol = max(1e-10 * lo, 8 * np.finfo(float).eps * float(np.max(np.abs(tt))))
    if hi - lo <= tol:  # uniform t (the usual case): one group
        return [float(np.mean(hs))], np.zeros(hs.size)
    idx = np.empty(hs.size)
    order = np.argsort(hs, kind="stable")
    srt = hs[order]
    jumps = np.flatnonzero(np.diff(srt) > np.maximum(1e-10 * srt[:-1], tol)) + 1
    bounds = np.concatenate([[0], jumps, [srt.size]])
    if bounds.size - 1 > 16:
        raise SimulationError(
            f"method='exact' needs output times with few distinct spacings (uniform t is typical); t has "
            f"{bounds.size - 1} distinct steps from {hs.min():.6g} to {hs.max():.6g} s: resample t uniformly "
            f"(e.g. np.linspace) or use method='dopri5'")
    groups = []
    for g in range(bounds.size - 1):
        sel = order[bounds[g]:bounds[g + 1]]
        idx[sel] = g
        groups.append(float(np.mean(hs[sel])))
    return groups, idx


#: Largest condition number (1-norm, balanced) of the real modal basis for the modal recursion of
#: ``method="exact"``; above it (or with repeated eigenvalues) the dense recursion is used.
MODAL_COND_MAX = 1e6


def _modal_basis(A: np.ndarray):
    """Real block-diagonal form of ``A`` (``A W = W Blk``), or None if it is ill suited.

    For each real eigenvalue a real eigenvector; for each complex pair ``alpha +- i beta`` the
    columns ``Re v, Im v`` (``Blk`` = ``[[alpha, beta], [-beta, alpha]]``).  The eigenproblem is
    solved on the balanced matrix ``S^-1 A S`` (``W = S W_b``, columns of ``W_b`` scaled to unit
    max norm, the two of a pair alike).  None (use the dense recursion) when the conjugate pairs do not match or
    ``cond_1(W_b) > MODAL_COND_MAX``: a defective eigenvalue (rigid-body modes, Jordan blocks)
    gives nearly parallel eigenvectors and so a huge condition number.  Repeated eigenvalues
    with independent eigenvectors (identical, decoupled subsystems: the rail model's symmetric
    bogies and rails) are kept.  :func:`_exact` also checks ``W e^{Blk h} W^-1`` against the
    ``expm`` transition matrix of every step size before using the modal form.

    Returns ``(W, Winv, lam, pj)``: ``lam`` the eigenvalue of each real mode and of the first
    column of each pair (``alpha + i beta``, beta > 0; the second column carries the same),
    ``pj`` the partner column of each column (itself for a real mode).
    """
    from scipy.linalg import matrix_balance

    nx = A.shape[0]
    if nx == 0 or not np.all(np.isfinite(A)):
        return None
    Ab, T = matrix_balance(A, permute=False)
    sc = np.diag(T).copy()
    try:
        lam, Vb = np.linalg.eig(Ab)
    except np.linalg.LinAlgError:
        return None
    real = np.flatnonzero(lam.imag == 0.0)
    pos = np.flatnonzero(lam.imag > 0.0)
    if real.size + 2 * pos.size != nx:
        return None
    nr = real.size
    W = np.empty((nx, nx))
    W[:, :nr] = Vb[:, real].real
    W[:, nr::2] = Vb[:, pos].real
    W[:, nr + 1::2] = Vb[:, pos].imag
    lm = np.empty(nx, dtype=complex)
    lm[:nr] = lam[real].real
    lm[nr::2] = lm[nr + 1::2] = lam[pos]
    pj = np.arange(nx, dtype=float)
    pj[nr::2] += 1.0
    pj[nr + 1::2] -= 1.0
    cm = np.max(np.abs(W), axis=0)
    j = pj.astype(int)
    W /= np.maximum(cm, cm[j])  # the same factor on both columns of a pair keeps its rotation block
    try:
        Wi = np.linalg.inv(W)
    except np.linalg.LinAlgError:
        return None
    cond = np.linalg.norm(W, 1) * np.linalg.norm(Wi, 1)
    if not np.isfinite(cond) or cond > MODAL_COND_MAX:
        return None
    W = sc[:, None] * W
    Wi = Wi / sc[None, :]
    return W, Wi, lm, pj


def _modal_step(lm: np.ndarray, pj: np.ndarray, h: float) -> np.ndarray:
    """Diagonal then off-diagonal values (2 nx) of ``e^{Blk h}`` (see :func:`_modal_basis`)."""
    nx = lm.size
    e = np.exp(lm * h)
    dg = e.real.copy()
    od = np.zeros(nx)
    first = np.flatnonzero(pj > np.arange(nx))
    od[first] = e[first].imag  # z_c' = a z_c + b z_{c+1}
    od[first + 1] = -e[first].imag  # z_{c+1}' = -b z_c + a z_{c+1}
    return np.concatenate([dg, od])


#: Largest max-norm difference, relative to max|Phi|, between the modal transition matrix
#: ``W e^{Blk h} W^-1`` and ``expm(A h)`` for the modal recursion to be used.
MODAL_PHI_TOL = 1e-12


def _modal_agrees(modal, mu: np.ndarray, Phi: np.ndarray) -> bool:
    """Whether the modal form reproduces the transition matrix Phi (to MODAL_PHI_TOL)."""
    W, Wi, _, pj = modal
    nx = W.shape[0]
    dg, od = mu[:nx], mu[nx:]
    # W Blk: column c is dg[c] W[:, c] + (coefficient of z_c in row pj[c]) W[:, pj[c]]
    j = pj.astype(int)
    WB = W * dg + W[:, j] * od[j]
    err = np.max(np.abs(WB @ Wi - Phi))
    return bool(np.isfinite(err) and err <= MODAL_PHI_TOL * max(np.max(np.abs(Phi)), 1e-300))


def _input_maps(G: np.ndarray, nw: int, left: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """The input map ``Gam`` of one step rearranged to act on the spline coefficients directly.

    With ``c = [c0, c1, c2, c3]`` per input (``cf`` of segment k, :func:`spline_coefficients`) the
    step's input vector is ``v = [c3, c2, 2 c1, 6 c0, ...]`` and ``d_k = Gam v = Gc c + g``:
    returns ``(Gc^T, g)`` (``g`` None when zero), both premultiplied by ``left`` if given.
    """
    Gm = G if left is None else left @ G
    Gc = np.empty((Gm.shape[0], 4 * nw))
    for i in range(nw):
        Gc[:, 4 * i] = 6.0 * Gm[:, 4 * i + 3]
        Gc[:, 4 * i + 1] = 2.0 * Gm[:, 4 * i + 2]
        Gc[:, 4 * i + 2] = Gm[:, 4 * i + 1]
        Gc[:, 4 * i + 3] = Gm[:, 4 * i]
    g = Gm[:, -1].copy()
    return np.ascontiguousarray(Gc.T), (g if np.any(g) else None)


def _exact(system: System, tt: np.ndarray, p: np.ndarray, cf: np.ndarray, x0: np.ndarray, lim: np.ndarray,
           xT: np.ndarray):
    """``method="exact"``: fills xT (nx, nt), the states column-major; returns the status tuple.

    Uniform ``t`` and ``A`` diagonalisable with a well-conditioned basis (:func:`_modal_basis`):
    the modal recursion ``z_{k+1} = e^{Blk h} z_k + W^-1 d_k`` (2 x 2 blocks: O(nx) per step) and
    ``x^T = W z^T``, in one compiled pass over cache-sized blocks (``lti_modal_run``, guarded).
    Otherwise (several step sizes, defective or ill-conditioned ``A``) the dense recursion
    ``x_{k+1} = Phi_g x_k + d_k`` (O(nx^2) per step, guarded as it goes), its input terms from
    one matrix product per step size with the spline coefficients.
    """
    check_lti(system)
    nw = len(system.inputs)
    nx = system.nx
    groups, idx = _step_groups(tt)
    cache = lti_cache(system)
    pkey = p.tobytes()
    if cache.p != pkey:
        cache.reset(pkey)
        cache.L = lti_matrices(system, p)
    L = cache.L
    for h in groups:
        if h not in cache.steps:
            cache.steps[h] = _lti_step_matrices(L, h)
    nseg = tt.size - 1
    mod = system.module
    Cf = cf.reshape(nseg, 4 * nw)
    if len(groups) == 1 and getattr(mod, "lti_modal_run", None) is not None:
        if cache.modal is False:
            cache.modal = _modal_basis(L["A"])
        modal, h = cache.modal, groups[0]
        if modal is not None and h not in cache.modal_steps:
            Phi, G = cache.steps[h]
            mu = _modal_step(modal[2], modal[3], h)
            if _modal_agrees(modal, mu, Phi):
                cache.modal_steps[h] = (mu, *_input_maps(G, nw, modal[1]))
            else:
                modal = cache.modal = None
        if modal is not None:
            mu, GcT, gc = cache.modal_steps[h]
            xT[:, 0] = x0
            st, kf, i_fail, v_fail = mod.lti_modal_run(GcT, np.zeros(nx) if gc is None else gc,
                                                       Cf if nw else np.zeros(0), mu, modal[3], modal[0],
                                                       modal[1] @ x0, lim, xT)
            t_fail = float(tt[kf]) if st else float(tt[0])
            return st, t_fail, i_fail, v_fail, nseg, L["nfev"], L["njev"]
    # dense recursion
    pool = SCRATCH(system)
    X = pool.take("Z", (tt.size, nx))
    X[0] = x0
    for g, h in enumerate(groups):
        if h not in cache.dense:
            cache.dense[h] = _input_maps(cache.steps[h][1], nw)
        GcT, gc = cache.dense[h]
        uniform = len(groups) == 1
        sel = slice(1, None) if uniform else np.flatnonzero(idx == g) + 1  # rows k + 1 of the steps k
        X[sel] = ((Cf if uniform else Cf[sel - 1]) @ GcT) if nw else 0.0
        if gc is not None:
            X[sel] += gc
    phit = np.ascontiguousarray(np.stack([cache.steps[h][0].T for h in groups]).reshape(-1))
    st, kf, i_fail, v_fail = mod.lti_recur(phit, idx, X, lim)
    if not st:
        np.copyto(xT, X.T)
    pool.give("Z", X)
    t_fail = float(tt[kf]) if st else float(tt[0])
    return st, t_fail, i_fail, v_fail, nseg, L["nfev"], L["njev"]
