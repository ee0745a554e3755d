"""Runs of models with implicit constraints (runtime stage): initial state, residuals, singularities.

A model with implicit constraints (:mod:`lagrange_gen.derivation.multipliers`) is integrated as
``[M -G^T; G 0] [q''; lambda] = [f; gamma]`` in compiled code.  Around the integration:

- the initial state must satisfy the constraints: ``phi(q0, t0) = 0`` and ``phi'(q0, q0', t0) = 0``
  for a holonomic one, ``psi(q0, q0', t0) = 0`` for a velocity one, within the run's tolerance
  (:func:`constraint_tolerance`); otherwise the run is refused, naming the constraint and the
  residual, or, with ``project=True``, the state is projected onto the constraints
  (:func:`project_state`: Gauss-Newton with the minimum-norm correction ``dq = -G^+ phi`` on the
  positions, then ``dv = -G_all^+ r`` on the rates);
- along the run the residuals are evaluated at the output times (``result.constraint_residuals``)
  and a warning is raised where one exceeds its tolerance;
- the rank of ``G`` is watched: a configuration where it drops (the augmented matrix is singular,
  the multipliers are not determined) stops the run with an error naming the constraints involved,
  the time and the state.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import sympy as sp

from lagrange_gen.common.errors import SimulationError
from lagrange_gen.derivation.multipliers import dependent_rows

__all__ = ["ConstraintWarning", "constraint_tolerance", "check_initial", "project_state", "residuals",
           "check_singular", "SINGULAR_TOL"]

#: Relative smallest singular value of the row-normalised ``G`` at which a configuration is singular.
SINGULAR_TOL = 1e-7


class ConstraintWarning(RuntimeWarning):
    """A constraint residual exceeded its tolerance along a run (drift beyond the stabilisation)."""


@dataclass
class _Lambdified:
    names: tuple
    kinds: tuple
    res: object      # (t, q, u, w, wd, p) -> m residuals (phi or psi)
    rate: object     # -> m rate residuals (phi' or psi)
    G: object        # -> m x n
    scale: object    # -> m sizes of the residual expressions (sum of the magnitudes of their terms)


_CACHE: dict = {}


def _lambdified(eom) -> _Lambdified:
    import weakref

    hit = _CACHE.get(id(eom))
    if hit is not None and hit[0]() is eom:
        return hit[1]
    rows = eom.constraints
    args = [eom.t, list(eom.qs), list(eom.us), list(eom.ws), list(eom.wds), list(eom.params)]

    def lam(exprs):
        return sp.lambdify(args, list(exprs), modules="numpy")

    scale = [sp.Add(*[sp.Abs(a) for a in sp.Add.make_args(e)]) for e in rows.residual]
    out = _Lambdified(rows.names, rows.kinds, lam(rows.residual), lam(rows.rate), lam(list(rows.G)), lam(scale))
    _CACHE[id(eom)] = (weakref.ref(eom, lambda _r, k=id(eom): _CACHE.pop(k, None)), out)
    return out


def _eval(fn, shape_m: int, t, Q, U, W, WD, p) -> np.ndarray:
    """``fn`` at the columns of (Q, U, W, WD) (each (k, nt)), as an array (shape_m, nt)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    with np.errstate(all="ignore"):
        vals = fn(t, list(Q), list(U), list(W), list(WD), list(p))
    return np.array([np.broadcast_to(np.asarray(v, dtype=float), t.shape) for v in vals]).reshape(shape_m, t.size)


def _full_rates(system, X: np.ndarray) -> np.ndarray:
    """All rates ``q'`` (n, ...) from states ``X`` (nx, ...): the half-DOF rates as zeros (no implicit
    constraint involves a half DOF, so no residual or ``G`` reads them)."""
    X = np.asarray(X, dtype=float)
    U = np.zeros((system.n,) + X.shape[1:])
    U[_full_index(system)] = X[system.n:]
    return U


def _full_index(system) -> list:
    """Positions of the coordinates with inertia (the rate states) among the ``n``."""
    idx = getattr(system, "full_index", None)
    if idx is None:
        half = set(system.eom.half_dof)
        idx = [i for i, c in enumerate(system.eom.q) if c not in half]
    return list(idx)


def constraint_tolerance(scale: np.ndarray, rtol: float, atol: float) -> np.ndarray:
    """The residual a run accepts: ``100 (atol + rtol s)`` with ``s`` the size of the constraint expression
    (a global error: the integrators hold the local error per step to ``atol + rtol |x|``)."""
    return 100.0 * (atol + rtol * np.asarray(scale, dtype=float))


def _violations(system, x: np.ndarray, t0: float, w: np.ndarray, wd: np.ndarray, p: np.ndarray, rtol: float,
                atol: float) -> list:
    lm = _lambdified(system.eom)
    m, n = len(lm.names), system.n
    Q, U = x[:n, None], _full_rates(system, x[:, None])
    W, WD = w[:, None], wd[:, None]
    r = _eval(lm.res, m, t0, Q, U, W, WD, p)[:, 0]
    rd = _eval(lm.rate, m, t0, Q, U, W, WD, p)[:, 0]
    s = _eval(lm.scale, m, t0, Q, U, W, WD, p)[:, 0]
    tol = constraint_tolerance(np.maximum(s, 1.0), rtol, atol)
    bad = []
    for k, (name, kind) in enumerate(zip(lm.names, lm.kinds)):
        if not np.isfinite(r[k]) or abs(r[k]) > tol[k]:
            bad.append((name, "phi" if kind == "holonomic" else "psi", r[k], tol[k]))
        elif kind == "holonomic" and (not np.isfinite(rd[k]) or abs(rd[k]) > tol[k]):
            bad.append((name, "phi'", rd[k], tol[k]))
    return bad


def check_initial(system, x0: np.ndarray, t0: float, w0: np.ndarray, wd0: np.ndarray, p: np.ndarray, rtol: float,
                  atol: float, project: bool) -> np.ndarray:
    """The initial state of a constrained run: checked, or projected when ``project`` (see the module docstring).

    Raises
    ------
    SimulationError
        Naming each violated constraint, the residual and the tolerance (and how to project).
    """
    x = np.array(x0, dtype=float)
    if project:
        x = project_state(system, x, t0, w0, wd0, p, rtol, atol)
    bad = _violations(system, x, t0, w0, wd0, p, rtol, atol)
    if bad:
        what = "; ".join(f"constraint {n!r}: {lvl} = {v:.6g} (tolerance {tol:.3g})" for n, lvl, v, tol in bad)
        hint = ("the projection did not converge (start closer to the constraints)" if project else
                "give a consistent y0 (all q and q'), or simulate(..., project=True) (command line: --project) to project "
                "it onto the constraints")
        raise SimulationError(f"the initial state of {system.name!r} violates its constraints at t = {t0:.9g} s: "
                              f"{what}; {hint}")
    _check_rank(system, x[:, None], np.array([t0]), w0[:, None], wd0[:, None], p, "at the initial state")
    return x


def project_state(system, x: np.ndarray, t0: float, w: np.ndarray, wd: np.ndarray, p: np.ndarray, rtol: float,
                  atol: float, maxiter: int = 50) -> np.ndarray:
    """``x`` projected onto the constraints: positions by Gauss-Newton ``dq = -G_h^+ phi`` (minimum norm),
    then the rates by ``dv = -G^+ r`` (``r``: ``phi'`` and ``psi``, linear in the rates)."""
    lm = _lambdified(system.eom)
    m, n = len(lm.names), system.n
    hol = [k for k, kd in enumerate(lm.kinds) if kd == "holonomic"]
    x = np.array(x, dtype=float)
    W, WD = w[:, None], wd[:, None]
    full = _full_index(system)
    for _ in range(maxiter if hol else 0):
        Q, U = x[:n, None], _full_rates(system, x[:, None])
        r = _eval(lm.res, m, t0, Q, U, W, WD, p)[hol, 0]
        s = _eval(lm.scale, m, t0, Q, U, W, WD, p)[hol, 0]
        if np.all(np.abs(r) <= 1e-14 * np.maximum(s, 1.0)):
            break
        G = _eval(lm.G, m * n, t0, Q, U, W, WD, p)[:, 0].reshape(m, n)[hol]
        dq = np.linalg.lstsq(G, r, rcond=None)[0]
        x[:n] -= dq
        if np.all(np.abs(dq) <= 1e-15 * (1.0 + np.abs(x[:n]))):
            break
    for _ in range(3):  # linear in the rates: one step, repeated against round-off
        Q, U = x[:n, None], _full_rates(system, x[:, None])
        r = _eval(lm.rate, m, t0, Q, U, W, WD, p)[:, 0]
        G = _eval(lm.G, m * n, t0, Q, U, W, WD, p)[:, 0].reshape(m, n)[:, full]
        x[n:] -= np.linalg.lstsq(G, r, rcond=None)[0]
    return x


def residuals(system, t: np.ndarray, X: np.ndarray, Y: np.ndarray, WD: np.ndarray, p: np.ndarray, rtol: float,
              atol: float) -> tuple[dict, dict]:
    """The residuals at the output times ``{name: (nt,)}`` (phi or psi) and their tolerances; warns beyond them.

    ``X`` is the state (nx, nt), ``Y`` and ``WD`` the input samples and rates (nt, nw).
    """
    lm = _lambdified(system.eom)
    m, n = len(lm.names), system.n
    Q, U = X[:n], _full_rates(system, X)
    W, WDT = np.asarray(Y, dtype=float).reshape(t.size, -1).T, np.asarray(WD, dtype=float).reshape(t.size, -1).T
    r = _eval(lm.res, m, t, Q, U, W, WDT, p)
    s = _eval(lm.scale, m, t, Q, U, W, WDT, p)
    tol = constraint_tolerance(np.maximum(s.max(axis=1), 1.0), rtol, atol)
    out = {name: r[k] for k, name in enumerate(lm.names)}
    tols = {name: float(tol[k]) for k, name in enumerate(lm.names)}
    for k, name in enumerate(lm.names):
        worst = int(np.argmax(np.abs(r[k])))
        if not abs(r[k, worst]) <= tol[k]:
            warnings.warn(f"simulation of {system.name!r}: the residual of constraint {name!r} reached "
                          f"{r[k, worst]:.3g} at t = {t[worst]:.9g} s, beyond its tolerance {tol[k]:.3g} (drift); tighten "
                          f"rtol/atol or raise the constraint's stabilization", ConstraintWarning, stacklevel=3)
    _check_rank(system, X, t, W, WDT, p, "")
    return out, tols


def _check_rank(system, X: np.ndarray, t: np.ndarray, W: np.ndarray, WD: np.ndarray, p: np.ndarray, where: str,
                upto: float | None = None) -> None:
    """Stop at the first sample where ``G`` (row-normalised) loses rank, naming the constraints involved."""
    lm = _lambdified(system.eom)
    m, n = len(lm.names), system.n
    keep = np.ones(t.size, bool) if upto is None else t < upto
    if not keep.any():
        return
    t, X, W, WD = t[keep], X[:, keep], W[:, keep], WD[:, keep]
    G = _eval(lm.G, m * n, t, X[:n], _full_rates(system, X), W, WD, p).reshape(m, n, t.size)
    Gt = np.moveaxis(G, 2, 0)
    norms = np.linalg.norm(Gt, axis=2)
    with np.errstate(all="ignore"):
        Gs = Gt / np.where(norms > 0, norms, 1.0)[:, :, None]
    sv = np.linalg.svd(Gs, compute_uv=False)
    smin = np.where(np.all(np.isfinite(Gs), axis=(1, 2)), sv[:, -1] if m <= n else 0.0, 0.0)
    bad = np.flatnonzero(smin < SINGULAR_TOL)
    if not bad.size:
        return
    j = int(bad[0])
    rank, dep = dependent_rows(np.nan_to_num(Gt[j]), 1e-6)
    names = [lm.names[k] for k in range(m)]
    state = ", ".join(f"{c} = {X[i, j]:.9g}" for i, c in enumerate(system.coordinates))
    raise SimulationError(
        f"simulation of {system.name!r} reached a singular configuration of its constraints "
        f"{where or f'at t = {t[j]:.9g} s'}: the constraint Jacobian G of {', '.join(map(repr, names))} has rank "
        f"{rank} < {m} there ({', '.join(repr(lm.names[k]) for k in dep)} no longer independent of the others); "
        f"state {state}. The multipliers are not determined there; avoid the configuration or constrain the "
        f"mechanism differently")


def check_singular(system, t: np.ndarray, X: np.ndarray, Y: np.ndarray, WD: np.ndarray, p: np.ndarray,
                   t_fail: float) -> None:
    """A constrained run that failed at ``t_fail``: if ``G`` lost rank (within 1e-4) before it, say so."""
    lm = _lambdified(system.eom)
    m, n = len(lm.names), system.n
    keep = t < t_fail
    if not keep.any():
        return
    Xk = X[:, keep]
    W = np.asarray(Y, dtype=float).reshape(t.size, -1).T[:, keep]
    WDT = np.asarray(WD, dtype=float).reshape(t.size, -1).T[:, keep]
    G = _eval(lm.G, m * n, t[keep], Xk[:n], _full_rates(system, Xk), W, WDT, p).reshape(m, n, -1)
    Gt = np.moveaxis(G, 2, 0)
    norms = np.linalg.norm(Gt, axis=2)
    with np.errstate(all="ignore"):
        sv = np.linalg.svd(np.nan_to_num(Gt / np.where(norms > 0, norms, 1.0)[:, :, None]), compute_uv=False)
    j = int(np.argmin(sv[:, -1]))
    if sv[j, -1] < 1e-4:
        rank, dep = dependent_rows(Gt[j], 1e-3)
        state = ", ".join(f"{c} = {Xk[i, j]:.9g}" for i, c in enumerate(system.coordinates))
        raise SimulationError(
            f"simulation of {system.name!r} failed at t = {t_fail:.9g} s next to a singular configuration of its "
            f"constraints (t = {t[keep][j]:.9g} s): the constraint Jacobian G of {', '.join(map(repr, lm.names))} "
            f"is close to rank {rank} < {m} ({', '.join(repr(lm.names[k]) for k in dep)} nearly dependent on the "
            f"others, smallest relative singular value {sv[j, -1]:.2g}); state {state}")
