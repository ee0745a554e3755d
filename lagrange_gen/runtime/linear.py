"""Linear algebra of the equations: the first-order state matrix, the static equilibrium and the
linearisation about it.

One home for what the runtime, the exact LTI method, the fit and the analysis layer each need:

* :func:`first_order_matrix`: ``A`` of ``x' = A x`` (``x = [q, q'_f]``, half DOF included) from
  the numeric ``M, C, K`` of a linearisation (the half-DOF rows solved for their rates);
* :func:`linear_matrices`: the numeric ``eom.M, eom.C, eom.K`` at a parameter set;
* :func:`state_space`: ``A, B0, B1, B2, b0`` of ``x' = A x + B0 w + B1 w' + B2 w'' + b0`` from
  any :class:`~lagrange_gen.runtime.evaluators.Evaluator` at a point (its Jacobian and unit inputs);
* :func:`static_equilibrium`: Newton on an evaluator's right-hand side with all rates zero;
* :func:`linearize`: the state matrix about the static equilibrium under zero inputs.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from lagrange_gen.common.errors import SimulationError

__all__ = ["first_order_matrix", "linear_matrices", "state_space", "static_equilibrium", "linearize",
           "Linearization", "on_manifold"]


def linear_matrices(eom, params: Mapping | np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Numeric ``M, C, K`` of ``eom`` (the linearisation about ``q = q' = 0``, inputs 0) at ``params``.

    The lambdified matrices are cached here (this module owns them), per EOM object.
    """
    fn = _LINEAR.get(eom)
    p = np.asarray(eom.parameter_vector(params), dtype=float)
    return tuple(np.array(np.broadcast_to(np.asarray(f(*p), dtype=float), (eom.n, eom.n)))  # type: ignore
                 for f in fn)


class _LambdifiedLinear:
    """``(M, C, K)`` functions of the parameter vector, one set per EOM object (weakly held)."""

    def __init__(self) -> None:
        self._by_id: dict[int, tuple] = {}

    def get(self, eom) -> tuple:
        hit = self._by_id.get(id(eom))
        if hit is not None and hit[0]() is eom:
            return hit[1]
        import weakref

        import sympy as sp

        args = list(eom.params)
        fns = tuple(_lambdify_sparse(args, m) for m in (eom.M, eom.C, eom.K))
        self._by_id[id(eom)] = (weakref.ref(eom, lambda _r, k=id(eom): self._by_id.pop(k, None)), fns)
        return fns


def _lambdify_sparse(args: list, mat) -> callable:
    """``f(*params) -> ndarray`` of a sympy matrix, lambdifying only its non-zero entries.

    A vehicle's ``M, C, K`` are mostly zeros and repeat a few expressions; printing each distinct
    non-zero entry once makes the lambdification of a 150 x 150 matrix many times faster than
    ``lambdify`` of the matrix.
    """
    import sympy as sp

    shape = tuple(mat.shape)
    dok = mat.todok() if hasattr(mat, "todok") else {(i, j): mat[i, j] for i in range(shape[0])
                                                      for j in range(shape[1])}
    dok = {k: v for k, v in dok.items() if v != 0}
    idx = sorted(dok)
    rows = np.array([i for i, _ in idx], dtype=int)
    cols = np.array([j for _, j in idx], dtype=int)
    unique: dict = {}
    which = np.array([unique.setdefault(dok[k], len(unique)) for k in idx], dtype=int)
    f = sp.lambdify(args, list(unique), modules="numpy") if idx else None

    def fn(*p):
        out = np.zeros(shape)
        if f is not None:
            out[rows, cols] = np.asarray(f(*p), dtype=float)[which]
        return out

    return fn


_LINEAR = _LambdifiedLinear()


def first_order_matrix(M: np.ndarray, C: np.ndarray, K: np.ndarray, half_index: Sequence[int] = ()) -> np.ndarray:
    """State matrix ``A`` of ``x' = A x``, ``x = [q (all n), q'_f (coordinates with inertia)]``.

    The half DOF ``h`` have zero rows and columns in ``M``; their rows of the linearisation
    ``C_hf q'_f + C_hh q'_h + K_h q = 0`` are solved for ``q'_h = G_q q + G_v q'_f`` and substituted
    into the rows with inertia ``M_ff q''_f + C_ff q'_f + C_fh q'_h + K_f q = 0``.

    Parameters
    ----------
    M, C, K : ndarray (n, n)
        Mass, damping and stiffness matrices of ``M q'' + C q' + K q = 0``.
    half_index : sequence of int
        Positions of the half DOF among the ``n`` coordinates.

    Raises
    ------
    SimulationError
        If a half DOF carries inertia, ``C_hh`` or ``M_ff`` is singular.
    """
    M, C, K = (np.asarray(a, dtype=float) for a in (M, C, K))
    n = M.shape[0]
    hi = [int(i) for i in half_index]
    fi = [i for i in range(n) if i not in hi]
    if hi and (np.abs(M[hi]).max() > 0 or np.abs(M[:, hi]).max() > 0):
        raise SimulationError("a half DOF carries inertia in M: it is not a first-order state")
    nf = len(fi)
    A = np.zeros((n + nf, n + nf))
    Cfh = C[np.ix_(fi, hi)]
    if hi:
        Chh = C[np.ix_(hi, hi)]
        if np.linalg.cond(Chh) > 1e14:
            raise SimulationError("the half-DOF damping block C_hh is singular: the half-DOF rates are undetermined")
        Gq = -np.linalg.solve(Chh, K[hi])
        Gv = -np.linalg.solve(Chh, C[np.ix_(hi, fi)])
    else:
        Gq, Gv = np.zeros((0, n)), np.zeros((0, nf))
    for k, i in enumerate(fi):
        A[i, n + k] = 1.0
    for k, i in enumerate(hi):
        A[i, :n] = Gq[k]
        A[i, n:] = Gv[k]
    if nf:
        try:
            Minv = np.linalg.inv(M[np.ix_(fi, fi)])
        except np.linalg.LinAlgError:
            raise SimulationError("the mass matrix of the coordinates with inertia is singular") from None
        A[n:, :n] = -Minv @ (K[fi] + Cfh @ Gq)
        A[n:, n:] = -Minv @ (C[np.ix_(fi, fi)] + Cfh @ Gv)
    return A


def state_space(ev, p: np.ndarray, x: np.ndarray | None = None, w: np.ndarray | None = None,
                t: float = 0.0) -> dict:
    """The matrices of ``x' = A x + B0 w + B1 w' + B2 w'' + b0`` about ``(x, w)`` from an evaluator.

    ``A`` is the evaluator's Jacobian; the ``B`` columns are the responses to unit steps of each
    input value, rate and second rate (exact for a model affine in its inputs), ``b0`` the
    right-hand side at the point.

    Returns
    -------
    dict
        ``A`` (nx, nx), ``B0``, ``B1``, ``B2`` (nx, nw), ``b0`` (nx,), ``nfev``, ``njev``.
    """
    nx, nw = ev.nx, len(ev.inputs)
    x = np.zeros(nx) if x is None else np.asarray(x, dtype=float)
    w = np.zeros(nw) if w is None else np.asarray(w, dtype=float)
    z = np.zeros(nw)
    b0 = ev.rhs(t, x, p, w, z, z)
    A = ev.jacobian(t, x, p, w, z, z)
    B = []
    for slot in range(3):
        Bk = np.empty((nx, nw))
        for j in range(nw):
            args = [w.copy(), z.copy(), z.copy()]
            args[slot] = args[slot] + np.eye(nw)[j]
            Bk[:, j] = ev.rhs(t, x, p, *args) - b0
        B.append(Bk)
    return {"A": A, "B0": B[0], "B1": B[1], "B2": B[2], "b0": b0, "nfev": 1 + 3 * nw, "njev": 1}


def static_equilibrium(ev, p: np.ndarray, w: np.ndarray | None = None, q0=None, t: float = 0.0,
                       tol: float = 1e-10, maxiter: int = 50) -> np.ndarray:
    """Coordinates ``q`` at rest: Newton on the evaluator's right-hand side with all rates zero.

    Solves ``q''_f(q, 0) = 0`` and ``q'_h(q, 0) = 0`` (the half-DOF rates at rest) for all ``n``
    coordinates, with the inputs held at ``w`` (rates zero), by damped Newton steps on the
    evaluator's Jacobian.

    Parameters
    ----------
    ev : Evaluator
        The equations (compiled or numpy, :mod:`lagrange_gen.runtime.evaluators`).
    p : ndarray
        Parameter vector.
    w : ndarray, optional
        Input values (default zero).
    q0 : array, optional
        Starting point (default ``q = 0``).

    Returns
    -------
    ndarray (n,)
        The equilibrium coordinates (ordered as ``eom.q``).

    Raises
    ------
    SimulationError
        If the Jacobian is singular where Newton stands, Newton does not converge, or the
        result is not finite.
    """
    n, nx = ev.n, ev.nx
    nw = len(ev.inputs)
    w = np.zeros(nw) if w is None else np.asarray(w, dtype=float).reshape(nw)
    z = np.zeros(nw)
    rows = list(ev.half_index) + list(range(n, nx))
    x = np.zeros(nx)
    if q0 is not None:
        try:
            x[:n] = np.asarray(q0, dtype=float).reshape(n)
        except (TypeError, ValueError):
            raise SimulationError(f"q0 must hold {n} numbers (one per coordinate), got {q0!r}") from None

    def resid(xx):
        return ev.rhs(t, xx, p, w, z, z)[rows]

    with np.errstate(all="ignore"):
        r = resid(x)
        scale = 1.0 + np.abs(r)
        for _ in range(maxiter):
            J = ev.jacobian(t, x, p, w, z, z)[np.ix_(rows, range(n))]
            try:
                dq = np.linalg.solve(J, -r)
            except np.linalg.LinAlgError:
                dq = np.linalg.lstsq(J, -r, rcond=None)[0]
            if not np.any(dq) and np.any(r):
                raise SimulationError(
                    f"static equilibrium of {ev.name!r}: the Jacobian is singular at q = {x[:n].tolist()} "
                    f"(residual {np.max(np.abs(r)):.3g}); give a starting point q0 (e.g. inside a contact)")
            lam = 1.0
            rn = np.linalg.norm(r / scale)
            while True:
                xn = x.copy()
                xn[:n] += lam * dq
                r_new = resid(xn)
                if np.linalg.norm(r_new / scale) < rn or lam < 1e-4:
                    break
                lam *= 0.5
            x, r = xn, r_new
            if np.linalg.norm(lam * dq) <= tol * (1.0 + np.linalg.norm(x[:n])) or np.max(np.abs(r)) == 0.0:
                break
        else:
            raise SimulationError(f"static equilibrium of {ev.name!r}: Newton did not converge in {maxiter} "
                                  f"iterations (residual {np.max(np.abs(r)):.3g})")
    if not np.all(np.isfinite(x)):
        raise SimulationError(f"static equilibrium of {ev.name!r} is not finite")
    return x[:n].copy()


@dataclass
class Linearization:
    """The linearisation ``x' = A x`` (deviations) about a static equilibrium.

    Attributes
    ----------
    A : ndarray (nx, nx)
        State matrix of ``x = [q, q'_f]`` (half DOF included).
    states : tuple of str
        Names of the rows of ``A``: the coordinates, then ``<name>_dot`` of those with inertia.
    q0 : ndarray (n,)
        The equilibrium coordinates it is taken about.
    params : ndarray
        The parameter vector (ordered as ``eom.params``).
    coordinates : tuple of str
        Names of the coordinates (``eom.q``).
    half_dof : tuple of str
        Names of the half DOF.
    basis : ndarray (nx, nr) or None
        With implicit constraints: the orthonormal basis of the admissible deviations
        (:func:`on_manifold`); ``A = basis A_reduced basis^T``.
    A_reduced : ndarray (nr, nr) or None
        The state matrix in the coordinates of ``basis``.
    stuck : tuple of str
        The DryFriction contacts held stuck (their rates as constraints, :mod:`lagrange_gen.runtime.stuck`);
        with stuck contacts ``basis`` spans the deviations that keep their rates zero.
    """

    A: np.ndarray
    states: tuple
    q0: np.ndarray
    params: np.ndarray
    coordinates: tuple
    half_dof: tuple
    basis: np.ndarray | None = None
    A_reduced: np.ndarray | None = None
    stuck: tuple = ()


def on_manifold(eom, A: np.ndarray, q: np.ndarray, p: np.ndarray, w: np.ndarray | None = None,
                t: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The linearisation of a model with implicit constraints restricted to its constraint manifold.

    At a rest state ``(q, 0)`` on the constraints the admissible deviations are ``dq`` in the null
    space of the holonomic rows ``G_h`` and ``dq'_f`` in the null space of all rows ``G``
    (holonomic and velocity; the columns of the rate states ``q'_f``):
    ``T = blockdiag(N(G_h), N(G_f))`` with orthonormal columns.  The
    manifold is invariant under the flow (the Baumgarte terms vanish on it), so its tangent space
    is invariant under ``A`` and ``A_r = T^T A T`` is the linearisation on it, free of the
    artificial transverse dynamics of the stabilisation.

    Returns
    -------
    (A_full, T, A_r)
        ``A_full = T A_r T^T`` (nx, nx): the same dynamics on the full state ``[q, q']``, with zero
        eigenvalues for the constrained directions (dropped as rigid by the mode tables); the
        basis ``T`` (nx, nr) and ``A_r`` (nr, nr).
    """
    from scipy.linalg import block_diag, null_space

    from lagrange_gen.derivation.multipliers import numeric_rows

    n = len(eom.q)
    half = set(eom.half_dof)
    full = [i for i, c in enumerate(eom.q) if c not in half]
    G = numeric_rows(eom, t, q, np.zeros(n), np.zeros(len(eom.inputs)) if w is None else w, p)
    hol = eom.constraints.holonomic
    Nh = null_space(G[hol]) if hol else np.eye(n)
    Na = null_space(G[:, full])  # the rate states: the coordinates with inertia (no constraint reads a half DOF)
    T = block_diag(Nh, Na)
    Ar = T.T @ A @ T
    return T @ Ar @ T.T, T, Ar


def linearize(eom, params: Mapping | np.ndarray | None = None, q0=None, evaluator=None,
              friction: str | Mapping[str, str] = "stuck") -> Linearization:
    """The linearisation of ``eom`` about its static equilibrium under zero inputs.

    The equilibrium is found by Newton (:func:`static_equilibrium`, from ``q0`` or ``q = 0``).
    When it is ``q = 0`` the state matrix is :func:`first_order_matrix` of the exact symbolic
    ``eom.M, eom.C, eom.K``; elsewhere it is the evaluator's Jacobian at the equilibrium.  With
    implicit constraints it is the Jacobian restricted to the constraint manifold
    (:func:`on_manifold`: ``lin.basis``, ``lin.A_reduced``).  With DryFriction contacts the
    friction forces are left out of that matrix and the contacts stuck at the equilibrium (a
    positive static limit there) are held stuck: their rates ``v_j = 0`` are constraints, their
    forces the multipliers, and ``A = T A_r T^T`` with ``A_r`` the reduced linear system on the
    stuck rows' null space ``T`` (:func:`lagrange_gen.runtime.stuck.stuck_projection`).

    Parameters
    ----------
    eom : EOM
        From :func:`lagrange_gen.derivation.derive`.
    params : dict or array, optional
        Parameter values by name (others keep their defaults), or a full vector.
    q0 : array, optional
        Starting point of the equilibrium search.
    evaluator : Evaluator, optional
        The equations to use (default: :class:`~lagrange_gen.runtime.evaluators.numpy_eval.NumpyEvaluator`
        of ``eom``, no compiler needed; a compiled one is faster for large models).
    friction : {"stuck", "sliding"} or dict, optional
        DryFriction contacts: ``"stuck"`` (default: held stuck where they can stick),
        ``"sliding"`` (all sliding: Coulomb's constant force adds nothing to the linearisation),
        or ``{contact name: "stuck" | "sliding"}`` per contact (the others by the default rule).
        No effect on a model without contacts.

    Returns
    -------
    Linearization
        ``lin.A`` and ``lin.states`` among others; ``lin.stuck`` the contacts held stuck.

    Raises
    ------
    ModelError
        A ``friction`` value other than those, or naming a contact the model does not have.
    """
    from lagrange_gen.runtime.evaluators import NumpyEvaluator
    from lagrange_gen.runtime.stuck import free_jacobian, friction_choice, stuck_contacts, stuck_projection

    friction_choice(eom, friction)
    ev = evaluator if evaluator is not None else NumpyEvaluator(eom)
    p = ev.param_vector(params)
    q = static_equilibrium(ev, p, q0=q0)
    nx = ev.nx
    stuck = stuck_contacts(eom, q, p, None, friction)
    basis = Ar = None
    x = np.zeros(nx)
    x[:ev.n] = q
    if getattr(eom, "constraints", None) is not None:
        A, basis, Ar = on_manifold(eom, free_jacobian(ev, eom, x, p), q, p)
    elif not np.any(q):
        M, C, K = linear_matrices(eom, p)
        A = first_order_matrix(M, C, K, ev.half_index)
    else:
        A = free_jacobian(ev, eom, x, p)
    if stuck:
        A, basis, Ar = stuck_projection(eom, A, q, p, stuck, basis=basis)
    return Linearization(A=A, states=tuple(ev.state_names), q0=q, params=p, coordinates=tuple(ev.coordinates),
                         half_dof=tuple(ev.half_dof), basis=basis, A_reduced=Ar, stuck=stuck)
