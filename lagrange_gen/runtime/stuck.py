"""The linearisation of a model with DryFriction contacts about the stuck state, or sliding.

A :class:`~lagrange_gen.components.DryFriction` contact at rest either sticks (its rate is held
at zero, its force is the multiplier that holds it) or slides (Coulomb's force ``F_k sign(v)``,
constant in ``v``, so it adds neither stiffness nor damping to a linearisation).  This module
turns the linearisation of the free equations (the friction forces left out) into either one.

**Sliding** (``friction="sliding"``): ``x' = A x`` with ``A`` the Jacobian of the equations whose
friction forces are left out (at a rest state the slip force ``F_k sign(0)`` is zero, and its
slope is zero on either side).  A central difference across ``v = 0`` would see the jump of
``sign``: :func:`free_jacobian` averages the Jacobians with every contact's rate relation frozen
to ``v > 0`` and to ``v < 0`` (the slip forces ``+-F_k`` and their slopes cancel).

**Stuck** (``friction="stuck"``, the default of ``lg.linearize``, ``lg.modes`` and
``lg.critical_speed``): each stuck contact ``j`` adds the row ``v_j = H_j x = 0`` (``H_j =
[dv_j/dq, dv_j/dq'_f]`` at the rest state; at rest ``dv_j/dq'_f = G_j``) and the generalised force
``G_j^T lam_j`` (``lam_j`` its multiplier).  The linear equations

    x' = A x + B lam,     H x = 0,      B = [0; M_ff^-1 G^T]

(with implicit constraints ``B`` is the accelerations' response to ``G^T lam`` under them, from
``[M -G_c^T; G_c 0]``) give ``lam = -(H B)^+ H A x``, so ``x' = P A x`` with the projector
``P = I - B (H B)^+ H``.  ``H P = 0``: the admissible deviations ``H x = 0`` are invariant, and
with an orthonormal basis ``T`` of them (intersected with the implicit constraints' tangent space
when there are any) the reduced state matrix is ``A_r = T^T P A T`` (the reduced linear system on
the stuck rows' null space), returned on the full state as ``T A_r T^T`` (the constrained
directions become zero eigenvalues, dropped as rigid by the mode tables).  The deflection at which
a contact sticks is arbitrary: it is a zero eigenvalue of ``A_r`` (a family of equilibria).

A contact counts as stuck at the operating point when its static limit there is positive (at the
rest state the force needed to hold it is the one of the equilibrium found with the friction
forces left out, zero); with a zero limit (``F_s = 0``, or a normal force that lifted off) it
cannot stick and is taken sliding.  ``friction`` may also be a mapping ``{contact: "stuck" or
"sliding"}`` for a choice per contact (the others take the default rule).
"""
from __future__ import annotations

import weakref
from typing import Mapping

import numpy as np

from lagrange_gen.common.errors import ModelError

__all__ = ["FRICTION_CHOICES", "friction_choice", "free_jacobian", "stuck_contacts", "stuck_projection"]

#: The accepted values of the ``friction`` keyword of the linear tools.
FRICTION_CHOICES = ("stuck", "sliding")


def friction_choice(eom, friction) -> dict:
    """``{contact name: "stuck" | "sliding" | None}`` (None: the default rule) from the keyword.

    Raises
    ------
    ModelError
        If ``friction`` is not ``"stuck"``, ``"sliding"`` or a mapping of contact names to them,
        or names a contact the model does not have.
    """
    names = [c.name for c in getattr(eom, "contacts", ())]
    if isinstance(friction, str):
        if friction not in FRICTION_CHOICES:
            raise ModelError(f"friction must be 'stuck' or 'sliding' (or a mapping of DryFriction contacts to "
                             f"them), got {friction!r}")
        return {n: (None if friction == "stuck" else "sliding") for n in names}
    if isinstance(friction, Mapping):
        unknown = [k for k in friction if k not in names]
        if unknown:
            raise ModelError(f"friction names {', '.join(map(repr, unknown))}, not a DryFriction contact of model "
                             f"{eom.name!r}; its contacts: {', '.join(names) or 'none'}")
        bad = {k: v for k, v in friction.items() if v not in FRICTION_CHOICES}
        if bad:
            k, v = next(iter(bad.items()))
            raise ModelError(f"friction[{k!r}] must be 'stuck' or 'sliding', got {v!r}")
        return {n: friction.get(n) for n in names}
    raise ModelError(f"friction must be 'stuck' or 'sliding' (or a mapping of DryFriction contacts to them), "
                     f"got {friction!r}")


class _ContactFunctions:
    """Lambdified rows of the contacts, per EOM (weakly held): the static limits, ``dv/dq``,
    ``dv/dq'_f`` and the mass matrix ``M(q)`` of the coordinates with inertia."""

    def __init__(self) -> None:
        self._by_id: dict[int, tuple] = {}

    def get(self, eom) -> dict:
        hit = self._by_id.get(id(eom))
        if hit is not None and hit[0]() is eom:
            return hit[1]
        import sympy as sp

        from lagrange_gen.derivation.differentiate import smooth_pieces

        args = [eom.t, list(eom.qs), list(eom.us), list(eom.ws), list(eom.wds), list(eom.params)]
        cs = eom.contacts
        half = set(eom.half_dof)
        fi = [i for i, c in enumerate(eom.q) if c not in half]
        fns = {
            "static": sp.lambdify(args, [smooth_pieces(sp.sympify(c.static)) for c in cs], modules="numpy"),
            "dq": sp.lambdify(args, [[sp.diff(c.rate, s) for s in eom.qs] for c in cs], modules="numpy"),
            "G": sp.lambdify(args, [list(c.G) for c in cs], modules="numpy"),
            "M": sp.lambdify(args, list(eom.mass.extract(fi, fi)), modules="numpy", cse=True),
            "full": fi,
        }
        self._by_id[id(eom)] = (weakref.ref(eom, lambda _r, k=id(eom): self._by_id.pop(k, None)), fns)
        return fns


_FUNCTIONS = _ContactFunctions()


def _full(eom, p) -> np.ndarray:
    """The parameter vector with the trailing mode and stick parameters (default 0) if left out."""
    p = np.asarray(p, dtype=float).reshape(-1)
    extra = len(eom.params) - p.size
    return np.concatenate([p, np.zeros(extra)]) if extra > 0 else p


def _at(eom, q, p, w) -> list:
    """The arguments ``(t, q, q' = 0, w, w' = 0, p)`` of the lambdified rows at a rest state."""
    p = _full(eom, p)
    n = len(eom.q)
    nw = len(eom.inputs)
    w = np.zeros(nw) if w is None else np.asarray(w, dtype=float).reshape(nw)
    return [0.0, list(np.asarray(q, dtype=float)), [0.0] * n, list(w), [0.0] * nw, list(np.asarray(p, dtype=float))]


def stuck_contacts(eom, q, p, w=None, friction="stuck") -> tuple[str, ...]:
    """The names of the contacts held stuck in the linearisation at the rest state ``(q, 0)``.

    ``friction`` as :func:`friction_choice`; under the default rule a contact is stuck when its
    static limit at ``(q, 0)`` is positive (module docstring).
    """
    cs = getattr(eom, "contacts", ())
    if not cs:
        friction_choice(eom, friction)
        return ()
    choice = friction_choice(eom, friction)
    if all(v == "sliding" for v in choice.values()):
        return ()
    fs = np.asarray(_FUNCTIONS.get(eom)["static"](*_at(eom, q, p, w)), dtype=float).reshape(len(cs))
    out = []
    for c, f in zip(cs, fs):
        ch = choice[c.name]
        if ch == "stuck" or (ch is None and f > 0):
            out.append(c.name)
    return tuple(out)


def _rate_modes(eom) -> list[int]:
    """Positions in ``eom.params`` of the mode parameters of the contacts' rate relations."""
    pos = {s: k for k, s in enumerate(eom.params)}
    return [pos[eom.events[c.rate_relation].mode] for c in eom.contacts]


def free_jacobian(ev, eom, x, p, w=None) -> np.ndarray:
    """The evaluator's Jacobian at ``x`` with the contacts' friction forces left out (rest states).

    Without contacts it is ``ev.jacobian``.  With contacts it is the mean of the Jacobians with
    every rate relation frozen to ``v > 0`` and to ``v < 0`` (module docstring): at a rest state the
    slip forces ``+-F_k(q)`` and their slopes cancel, leaving the equations without friction.
    """
    nw = len(ev.inputs)
    w = np.zeros(nw) if w is None else np.asarray(w, dtype=float)
    z = np.zeros(nw)
    if not getattr(eom, "contacts", ()):
        return np.asarray(ev.jacobian(0.0, x, np.asarray(p, dtype=float), w, z, z), dtype=float)
    p = _full(eom, p)
    idx = _rate_modes(eom)
    out = np.zeros((ev.nx, ev.nx))
    for side in (1.0, -1.0):
        ps = p.copy()
        ps[idx] = side
        out += 0.5 * np.asarray(ev.jacobian(0.0, x, ps, w, z, z), dtype=float)
    return out


def _force_response(eom, q, p, w, G: np.ndarray, fns: dict) -> np.ndarray:
    """The accelerations of the coordinates with inertia per unit multiplier: ``M_ff^-1 G^T``, or
    under implicit constraints the acceleration part of ``[M -G_c^T; G_c 0]^-1 [G^T; 0]``."""
    nf = len(fns["full"])
    M = np.asarray(fns["M"](*_at(eom, q, p, w)), dtype=float).reshape(nf, nf)
    rows = getattr(eom, "constraints", None)
    if rows is None:
        Aug, rhs = M, G.T
    else:
        from lagrange_gen.derivation.multipliers import numeric_rows

        n = len(eom.q)
        nw = len(eom.inputs)
        Gc = numeric_rows(eom, 0.0, q, np.zeros(n), np.zeros(nw) if w is None else w, p)[:, fns["full"]]
        m = Gc.shape[0]
        Aug = np.block([[M, -Gc.T], [Gc, np.zeros((m, m))]])
        rhs = np.vstack([G.T, np.zeros((m, G.shape[0]))])
    try:
        return np.linalg.solve(Aug, rhs)[:nf]
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(Aug, rhs, rcond=None)[0][:nf]


def stuck_projection(eom, A: np.ndarray, q, p, names, w=None, basis: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The state matrix with the contacts ``names`` stuck: ``(T A_r T^T, T, A_r)``, ``A_r = T^T P A T``.

    Parameters
    ----------
    eom : EOM
        The equations (with ``eom.contacts``).
    A : ndarray (nx, nx)
        The linearisation without friction forces (``x = [q, q'_f]``; on the implicit constraints'
        manifold when there are any, see ``basis``).
    q : array (n,)
        The rest state's coordinates.
    p : array
        The full parameter vector.
    names : sequence of str
        The contacts held stuck (:func:`stuck_contacts`).
    basis : ndarray (nx, nr), optional
        The orthonormal basis of the implicit constraints' admissible deviations
        (:func:`lagrange_gen.runtime.linear.on_manifold`); the stuck basis is taken inside it.

    Returns
    -------
    (A_full, T, A_r)
        As :func:`~lagrange_gen.runtime.linear.on_manifold`: ``T`` (nx, nr) orthonormal, ``A_r``
        (nr, nr) and ``A_full = T A_r T^T``.
    """
    from scipy.linalg import null_space

    cs = [c for c in eom.contacts if c.name in set(names)]
    k = [c.index for c in cs]
    fns = _FUNCTIONS.get(eom)
    n = len(eom.q)
    at = _at(eom, q, p, w)
    nc = len(eom.contacts)
    nf = len(fns["full"])
    Gall = np.asarray(fns["G"](*at), dtype=float).reshape(nc, nf)
    Dq = np.asarray(fns["dq"](*at), dtype=float).reshape(nc, n)
    G, H = Gall[k], np.hstack([Dq[k], Gall[k]])
    nx = A.shape[0]
    B = np.zeros((nx, len(k)))
    B[n:] = _force_response(eom, q, p, w, G, fns)
    P = np.eye(nx) - B @ np.linalg.pinv(H @ B) @ H
    T0 = np.eye(nx) if basis is None else basis
    T = T0 @ null_space(H @ T0)
    Ar = T.T @ (P @ A) @ T
    return T @ Ar @ T.T, T, Ar
