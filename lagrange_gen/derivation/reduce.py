"""Reduction: massless coordinates, mass-matrix checks and inertial decoupling.

After derivation some coordinates may carry no inertia.  A massless coordinate
whose rate appears in its own equation (it is damped) is a *half degree of
freedom*: its equation ``0 = f_h(q, q', ...)`` is linear in the half-DOF rates
and is integrated as a first-order state.  A massless, undamped coordinate that
enters its equations linearly is solved algebraically (static condensation)
and substituted everywhere.  Anything else is refused.

:func:`decouple` removes a constant inertial coupling by the change of
coordinate ``q_b -> q_b + R q_a`` with ``R = M_bb^{-1} M_ba`` (for one pair,
``r = a_ab / a_bb``), applied as the congruence ``M~ = P^T M P``,
``f~ = P^T f`` with ``P = dq_old/dq_new``.
"""
from __future__ import annotations

import warnings
from typing import Sequence

import numpy as np
import sympy as sp

from lagrange_gen.derivation.differentiate import HAVE_SYMENGINE, to_fast
from lagrange_gen.derivation.eom import EOM, Removed
from lagrange_gen.common.errors import DerivationError, ModelError

if HAVE_SYMENGINE:
    import symengine as _se

__all__ = ["classify_massless", "check_mass_matrix", "decouple", "numeric_matrix"]


def _name(c) -> str:
    return c.func.__name__


def numeric_matrix(eom: EOM, mat: sp.Matrix, params: dict | None = None) -> np.ndarray:
    """Evaluate a plain-symbol matrix at the default parameters with every state and input at zero."""
    vals = dict(eom.defaults)
    if params:
        vals.update(params)
    syms = set().union(*(e.free_symbols for e in mat)) if mat.shape[0] and mat.shape[1] else set()
    sub = {s: vals.get(s, 0.0) for s in syms}
    out = np.zeros(mat.shape)
    for i in range(mat.shape[0]):
        for j in range(mat.shape[1]):
            e = mat[i, j]
            if e != 0:
                try:
                    out[i, j] = float(e.xreplace(sub))
                except TypeError:
                    out[i, j] = complex(e.xreplace(sub).evalf()).real
    return out


def _drop(eom: EOM, keep: list[int]) -> tuple[sp.Matrix, sp.Matrix]:
    M = eom.mass.extract(keep, keep)
    f = eom.forcing.extract(keep, [0])
    return M, f


def _solve_algebraic(eom: EOM, G: list[int]) -> EOM:
    """Static condensation of the massless, undamped coordinates ``G``."""
    qs, us, accs = eom.qs, eom.us, eom.accs
    qg = [qs[i] for i in G]
    fg = [eom.forcing[i] for i in G]
    for i, fi in zip(G, fg):
        for s in qg:
            if sp.diff(fi, s, 2) != 0 or any(sp.diff(fi, s, s2) != 0 for s2 in qg if s2 != s):
                raise ModelError(
                    f"coordinate {_name(eom.q[i])!r} has no inertia and no damping, and its equation is "
                    f"nonlinear in the massless coordinates; give it a mass, a damper, or write it as a constraint"
                )
    A = sp.Matrix([[sp.diff(fi, s) for s in qg] for fi in fg])
    b = sp.Matrix([fi.xreplace({s: 0 for s in qg}) for fi in fg])
    An = numeric_matrix(eom, A)
    if np.linalg.matrix_rank(An) < len(G):
        names = ", ".join(_name(eom.q[i]) for i in G)
        raise ModelError(
            f"massless, undamped coordinate(s) {names} are not held by any stiffness (their static equations "
            f"are singular): give them a mass, a damper or a spring, or constrain them"
        )
    sol = A.LUsolve(-b)
    mapping = {}
    removed = list(eom.removed)
    tab = eom.table
    for k, i in enumerate(G):
        e = sp.expand(sol[k]) if sol[k].count_ops() < 400 else sol[k]
        mapping[qs[i]] = e
    for k, i in enumerate(G):
        e = mapping[qs[i]]
        rate = tab.time_derivative(e, f"coordinate {_name(eom.q[i])!r}")
        mapping[us[i]] = rate
        mapping[accs[i]] = tab.time_derivative(rate, f"coordinate {_name(eom.q[i])!r}")
        removed.append(Removed(eom.q[i], tab.to_user(e), "massless and undamped: solved from its static equation"))
    keep = [i for i in range(eom.n) if i not in set(G)]
    M, f = _drop(eom, keep)
    new = eom.substituted(mapping)
    new.mass = M.xreplace(mapping)
    new.forcing = f.xreplace(mapping)
    new.q = tuple(eom.q[i] for i in keep)
    new.removed = tuple(removed)
    if new.constraints is not None:  # G loses the condensed columns (zero: no constraint involves them)
        import dataclasses

        rows = new.constraints
        new.constraints = dataclasses.replace(rows, G=rows.G.extract(list(range(rows.m)), keep))
    return new


#: functions whose symengine derivative is not simplified (see :func:`classify_massless`)
_PIECES = (sp.Piecewise, sp.Abs, sp.sign, sp.Heaviside, sp.Max, sp.Min)


def _held_by_multipliers(eom: EOM) -> set:
    """Indices of the coordinates that an implicit constraint involves (a non-zero column of ``G``):
    such a coordinate may carry no inertia of its own (the augmented system determines its
    acceleration), so it is neither a half DOF nor condensed."""
    rows = getattr(eom, "constraints", None)
    if rows is None:
        return set()
    return {j for j in range(rows.G.shape[1]) if any(rows.G[k, j] != 0 for k in range(rows.m))}


def _massless_held(eom: EOM) -> set:
    """The coordinates held by multipliers whose row of ``M`` is zero (see :func:`_held_by_multipliers`)."""
    n = eom.n
    return {i for i in _held_by_multipliers(eom) if all(eom.mass[i, j] == 0 for j in range(n))}


def classify_massless(eom: EOM, check_mass: bool = True) -> EOM:
    """Find half DOF, condense massless undamped coordinates, check the mass matrix.

    Parameters
    ----------
    eom : EOM
        Equations straight from derivation (``half_dof`` empty).
    check_mass : bool
        Check the mass matrix of the coordinates with inertia (:func:`check_mass_matrix`).
    """
    n = eom.n
    held = _held_by_multipliers(eom)
    zero_rows = [i for i in range(n) if i not in held and all(eom.mass[i, j] == 0 for j in range(n))]
    us = eom.us
    H = [i for i in zero_rows if us[i] in eom.forcing[i].free_symbols]
    G = [i for i in zero_rows if i not in H]
    if G:
        eom = _solve_algebraic(eom, G)
        n = eom.n
        us = eom.us
        zero_rows = [i for i in range(n) if i not in held and all(eom.mass[i, j] == 0 for j in range(n))]
        H = [i for i in zero_rows if us[i] in eom.forcing[i].free_symbols]
        left = [i for i in zero_rows if i not in H]
        if left:
            raise ModelError(
                f"coordinate(s) {', '.join(_name(eom.q[i]) for i in left)} carry no inertia and no damping even after "
                f"condensation; give them a mass or a damper"
            )
    uh = [us[i] for i in H]
    uh_names = {s.name for s in uh}
    for i in H:
        fi = eom.forcing[i]
        fs = fi.free_symbols
        # differentiated in symengine (it matches symbols by name) unless fi has pieces: symengine
        # leaves the derivative of a piece as Piecewise((0, c), (0, True)), which would still show u_h
        smooth = len({s.name for s in fs}) == len(fs) and not fi.has(*_PIECES)
        fast = to_fast(fi) if smooth else fi
        for s in uh:
            if s not in fs:
                continue
            d = fast.diff(to_fast(s)) if smooth else sp.diff(fi, s)
            if smooth and not isinstance(d, sp.Basic) and d.atoms(_se.Derivative, _se.Subs):
                d = sp.diff(fi, s)
            if {x.name for x in d.free_symbols} & uh_names:
                raise ModelError(
                    f"half degree of freedom {_name(eom.q[i])!r}: its equation (no inertia) must be linear in the "
                    f"half-DOF rates, but it is nonlinear in {eom.table.to_user(s)}; use a linear damper on it or give it a mass"
                )
    eom.half_dof = tuple(eom.q[i] for i in H)
    eom._cache = {}
    if H:
        A, _ = eom.half_dof_system()
        An = numeric_matrix(eom, A)
        if np.linalg.matrix_rank(An) < len(H):
            raise DerivationError(
                f"the damping that drives the half DOF {', '.join(_name(eom.q[i]) for i in H)} is singular at the defaults"
            )
        eom = _half_dof_accelerations_in_outputs(eom)
    if check_mass:
        check_mass_matrix(eom)
    return eom


def _half_dof_accelerations_in_outputs(eom: EOM) -> EOM:
    """Replace half-DOF accelerations in the outputs by their value.

    The half-DOF rates solve ``A(q, ...) u_h = b(q, u_f, w, w', t)``; differentiating in
    time, ``A a_h = D(b) - D(A) u_h`` with ``D`` the total time derivative, which brings in
    the full-DOF accelerations, the half-DOF rates and the input rates, all of which the
    evaluators compute.
    """
    idx = [eom.index(c) for c in eom.half_dof]
    ah = [eom.accs[i] for i in idx]
    used = set().union(*(sp.sympify(e).free_symbols for e in eom.outputs.values())) if eom.outputs else set()
    if not used & set(ah):
        return eom
    A, b = eom.half_dof_system()
    uh = sp.Matrix([eom.us[i] for i in idx])
    tab = eom.table
    where = "the acceleration of half DOF " + ", ".join(_name(eom.q[i]) for i in idx)
    rhs = b.applyfunc(lambda e: tab.time_derivative(e, where)) - A.applyfunc(lambda e: tab.time_derivative(e, where)) * uh
    sol = sp.Matrix([rhs[0] / A[0, 0]]) if len(idx) == 1 else A.LUsolve(rhs)
    mapping = {a: sol[k] for k, a in enumerate(ah) if a in used}
    eom.outputs = {k: (v.xreplace(mapping) if v.free_symbols & set(mapping) else v) for k, v in eom.outputs.items()}
    return eom


def _generic_point(eom: EOM, seed: int) -> dict:
    """Generic values of the states, inputs and t (no special configuration such as q = 0)."""
    rng = np.random.default_rng(seed)
    syms = list(eom.qs) + list(eom.us) + list(eom.ws) + list(eom.wds) + list(eom.wdds) + [eom.t]
    vals = rng.uniform(0.05, 0.3, len(syms)) * rng.choice([-1.0, 1.0], len(syms))
    return dict(zip(syms, vals))


class _FastMatrix:
    """The non-zero entries of a sympy matrix compiled once by symengine (``Lambdify``, complex
    arithmetic), evaluated at several points: one conversion instead of a substitution and a sympy
    evaluation per entry and point (the mass check took most of a 20-link pendulum's derivation).

    ``None`` from :meth:`make` when symengine is missing, cannot hold an entry, or two symbols share
    a name (symengine's symbols are matched by name)."""

    def __init__(self, shape, index, syms, fn) -> None:
        self.shape, self.index, self.syms, self.fn = shape, index, syms, fn

    @classmethod
    def make(cls, mat: sp.Matrix):
        from lagrange_gen.derivation.differentiate import HAVE_SYMENGINE

        if not HAVE_SYMENGINE or not mat.shape[0]:
            return None
        import symengine as se

        nz = [(ij, e) for ij, e in mat.todok().items() if e != 0]
        syms = sorted(set().union(*(e.free_symbols for _, e in nz)), key=str) if nz else []
        if len({s.name for s in syms}) != len(syms):
            return None
        try:
            fast = [se.sympify(e) for _, e in nz]
            fn = se.Lambdify([se.Symbol(s.name) for s in syms], fast, real=False) if nz else None
        except Exception:  # a function symengine cannot hold or evaluate: the sympy path
            return None
        return cls(mat.shape, [ij for ij, _ in nz], syms, fn)

    def __call__(self, vals: dict) -> np.ndarray | None:
        out = np.zeros(self.shape)
        if self.fn is None:
            return out
        v = np.asarray(self.fn([complex(vals.get(s, 0.0)) for s in self.syms]), dtype=complex).ravel()
        if np.any(np.abs(v.imag) > 1e-12 * np.maximum(1.0, np.abs(v.real))):
            return None
        for (i, j), x in zip(self.index, v.real):
            out[i, j] = x
        return out if np.all(np.isfinite(out)) else None


def _real_matrix(eom: EOM, mat: sp.Matrix, point: dict, fast: _FastMatrix | None = None) -> np.ndarray | None:
    """``mat`` at the default parameters and ``point``; None where it is not real and finite there.

    With ``fast`` (:class:`_FastMatrix` of ``mat``) it is evaluated by symengine."""
    vals = {**eom.defaults, **point}
    if fast is not None:
        return fast(vals)
    out = np.zeros(mat.shape)
    for i in range(mat.shape[0]):
        for j in range(mat.shape[1]):
            e = mat[i, j]
            if e == 0:
                continue
            v = e.xreplace({s: vals.get(s, 0.0) for s in e.free_symbols})
            try:
                out[i, j] = float(v)
            except TypeError:
                c = complex(v.evalf())
                if abs(c.imag) > 1e-12 * max(1.0, abs(c.real)):
                    return None
                out[i, j] = c.real
    return out if np.all(np.isfinite(out)) else None


def _mass_state(Mn: np.ndarray) -> tuple[str, np.ndarray, float]:
    """('ok' | 'singular' | 'negative' | 'nonfinite', eigenvector of the worst mode, its eigenvalue)."""
    if not np.all(np.isfinite(Mn)):
        return "nonfinite", np.zeros(Mn.shape[0]), float("nan")
    w, V = np.linalg.eigh((Mn + Mn.T) / 2)
    scale = max(np.abs(w).max(), 1e-300)
    k = int(np.argmin(w))
    if w[k] < -1e-10 * scale:
        return "negative", V[:, k], float(w[k])
    if w[k] <= 1e-10 * scale:
        return "singular", V[:, k], float(w[k])
    return "ok", V[:, k], float(w[k])


def check_mass_matrix(eom: EOM, at: dict | None = None) -> None:
    """Check the mass matrix of the coordinates with inertia, at the default parameters.

    It is evaluated at ``q = q' = 0`` (inputs and t at zero), at two generic points and, if
    given, at the state ``at``.  Singular at every point checked means a missing inertia
    (an error); singular at ``q = 0`` only, a coordinate singularity such as the pole of a
    spherical pendulum's angles (a warning: the motion must not go there); not positive
    definite, a negative mass or inertia (an error naming the parameters with a negative
    default).

    Parameters
    ----------
    eom : EOM
        The equations, half DOF classified.
    at : dict, optional
        ``{coordinate name or plain symbol: value}``; e.g. the initial state of a simulation.
        There, a singular mass matrix is an error.

    Raises
    ------
    DerivationError
        Missing or negative inertia, or singular at ``at``.
    """
    half = set(eom.half_dof)
    skip = _massless_held(eom)  # no inertia of their own: the constraints carry them
    full = [i for i in range(eom.n) if eom.q[i] not in half and i not in skip]
    if not full:
        return
    Msub = eom.mass.extract(full, full)
    coords = [eom.q[i] for i in full]
    points = [("q = 0", {})] + [("a generic configuration", _generic_point(eom, s)) for s in (1, 2)]
    if at:
        by_name = {_name(c): s for c, s in zip(eom.q, eom.qs)}
        pt = {by_name.get(k, k): float(v) for k, v in at.items()}
        points.append(("the given state", pt))
    states = []
    fast = _FastMatrix.make(Msub)
    for label, pt in points:
        Mn = _real_matrix(eom, Msub, pt, fast)
        if Mn is None and label == "a generic configuration":
            continue  # outside the domain of the model's expressions: no information
        states.append((label, pt, _mass_state(numeric_matrix(eom, Msub, pt) if Mn is None else Mn)))
    zero_singular = states[0][2][0] == "singular"
    for label, _, (kind, vec, w) in states:
        if kind == "nonfinite":
            raise DerivationError(f"the mass matrix of {eom.name!r} is not finite at the default parameters ({label})")
        # at a generic point only if q = 0 tells nothing (the point may lie outside the model's domain)
        if kind == "negative" and (label != "a generic configuration" or zero_singular):
            raise DerivationError(_negative_message(eom, Msub, coords, vec, w, label))
    singular = [label for label, _, st in states if st[0] == "singular"]
    combo = ", ".join(_combination(coords, states[0][2][1]))
    if at and "the given state" in singular:
        raise DerivationError(
            f"the mass matrix of {eom.name!r} is singular at the given state: the combination of "
            f"{', '.join(_combination(coords, states[-1][2][1]))} carries no inertia there (a coordinate "
            f"singularity); start from another state or use other coordinates"
        )
    generic = [st for label, _, st in states if label == "a generic configuration"]
    if all(st[0] == "singular" for st in generic) and (generic or "q = 0" in singular):
        combo = ", ".join(_combination(coords, (generic[0] if generic else states[0][2])[1]))
        raise DerivationError(
            f"the mass matrix of {eom.name!r} is singular at the default parameters, at q = 0 and at generic "
            f"configurations: the combination of {combo} carries no inertia. Give these coordinates mass or "
            f"inertia in the kinetic energy, damp them to make them half DOF, or remove them with a constraint"
        )
    if "q = 0" in singular and not at:
        warnings.warn(
            f"the mass matrix of {eom.name!r} is singular at q = 0 but regular at generic configurations: a "
            f"coordinate singularity (as at the pole of spherical angles), where the combination of {combo} "
            f"carries no inertia. The equations are valid elsewhere; a motion that reaches it fails there. "
            f"derive(model, check_mass=False) or model.check_mass = False silences this check",
            stacklevel=4,
        )


def _combination(coords: list, vec: np.ndarray) -> list[str]:
    return [_name(coords[k]) for k in np.argsort(-np.abs(vec)) if abs(vec[k]) > 1e-3]


def _negative_message(eom: EOM, Msub: sp.Matrix, coords: list, vec: np.ndarray, w: float, label: str) -> str:
    names = _combination(coords, vec)
    rows = [k for k in range(len(coords)) if abs(vec[k]) > 1e-3]
    syms = set().union(*(Msub[i, j].free_symbols for i in rows for j in rows))
    neg = [(p.name, eom.defaults[p]) for p in eom.params if p in syms and eom.defaults[p] < 0]
    if neg:
        who = "; ".join(f"parameter {n!r} has the negative default {v:g}" for n, v in neg)
        why = f"{who}: a mass or inertia must be positive"
    else:
        why = "check the signs in the kinetic energy (T must be positive for every motion)"
    return (
        f"the mass matrix of {eom.name!r} is not positive definite at the default parameters ({label}): the "
        f"combination of {', '.join(names)} has a negative inertia (eigenvalue {w:.4g}); {why}"
    )


def _as_list(x) -> list:
    if isinstance(x, (list, tuple)):
        return list(x)
    return [x]


def decouple(eom: EOM, qa, qb=None, *, pairs: Sequence | None = None, simplify: bool = True) -> EOM:
    """Remove the constant inertial coupling between ``qa`` and ``qb`` by a change of coordinate.

    Afterwards ``qb`` stands for ``qb + R qa`` with ``R = M_bb^{-1} M_ba`` (one pair:
    ``qb + (a_ab / a_bb) qa``); the equations are transformed by the congruence
    ``M~ = P^T M P``, ``f~ = P^T f``, ``P = dq_old/dq_new``, so that ``a~_ab = 0`` and
    ``a~_aa = a_aa - a_ab^2 / a_bb``.

    Parameters
    ----------
    eom : EOM
        The equations.
    qa, qb : coordinate or sequence of coordinates
        The block whose coupling is removed (``qb`` absorbs it); coordinates of ``eom.q``.
    pairs : sequence of (qa, qb), optional
        Decouple several pairs one after the other (``qa``/``qb`` then omitted).
    simplify : bool
        Cancel the constant entries of the transformed mass matrix.

    Returns
    -------
    EOM
        New equations; ``q`` keeps the names and order of ``eom.q``.
    """
    if pairs is not None:
        out = eom
        if qa is not None and qb is not None:
            out = decouple(out, qa, qb, simplify=simplify)
        for a, b in pairs:
            out = decouple(out, a, b, simplify=simplify)
        return out
    if getattr(eom, "constraints", None) is not None:
        raise ModelError(f"decouple: {eom.name!r} has implicit constraints (model.constraint); a change of coordinate "
                         f"of a model held by multipliers is not supported")
    if qb is None:
        raise ModelError("decouple(eom, qa, qb): give the two coordinates (or blocks), or pairs=[(qa, qb), ...]")
    A = [eom.index(c) for c in _as_list(qa)]
    B = [eom.index(c) for c in _as_list(qb)]
    if set(A) & set(B):
        raise ModelError("decouple: qa and qb must be different coordinates")
    half = set(eom.half_dof)
    for i in A + B:
        if eom.q[i] in half:
            raise ModelError(f"decouple: {_name(eom.q[i])!r} is a half DOF (no inertia); there is nothing to decouple")
    qs = eom.qs
    MBB = eom.mass.extract(B, B)
    MBA = eom.mass.extract(B, A)
    states = set(qs) | set(eom.us)
    for e in list(MBB) + list(MBA):
        if e.free_symbols & states:
            raise ModelError(
                f"decouple: the inertial coupling of {', '.join(_name(eom.q[i]) for i in A)} with "
                f"{', '.join(_name(eom.q[i]) for i in B)} depends on the coordinates ({eom.table.to_user(e)}); "
                f"a change of coordinate removes only a constant coupling"
            )
    if all(e == 0 for e in MBA):
        return eom
    if MBB.is_diagonal():
        R = sp.Matrix(len(B), len(A), lambda r, c: MBA[r, c] / MBB[r, r])
    else:
        R = MBB.LUsolve(MBA)
    n = eom.n
    P = sp.eye(n)
    for r, bi in enumerate(B):
        for c, ai in enumerate(A):
            P[bi, ai] = -R[r, c]
    tab = eom.table
    mapping = {}
    for r, bi in enumerate(B):
        for vec in (eom.qs, eom.us, eom.accs):
            mapping[vec[bi]] = vec[bi] - sum(R[r, c] * vec[ai] for c, ai in enumerate(A))
    new = eom.substituted(mapping)
    Mt = P.T * eom.mass.xreplace(mapping) * P
    if simplify:
        Mt = Mt.applyfunc(lambda e: sp.cancel(e) if not (e.free_symbols & states) else e)
    # The decoupled block in its textbook form (exactly what the congruence gives):
    # M~_AA = M_AA - M_AB M_BB^-1 M_BA, M~_AB = 0.
    MAA = eom.mass.extract(A, A)
    schur = MAA - MBA.T * R
    if len(A) == 1 and len(B) == 1:
        schur = sp.Matrix([[eom.mass[A[0], A[0]] - eom.mass[A[0], B[0]] ** 2 / eom.mass[B[0], B[0]]]])
    for r, ai in enumerate(A):
        for c, aj in enumerate(A):
            Mt[ai, aj] = schur[r, c]
        for bj in B:
            Mt[ai, bj] = Mt[bj, ai] = sp.S.Zero
    new.mass = Mt
    new.forcing = P.T * eom.forcing.xreplace(mapping)
    note = "; ".join(
        f"{_name(eom.q[bi])} now stands for {_name(eom.q[bi])} + ({tab.to_user(sum(R[r, c] * sp.Symbol(_name(eom.q[ai])) for c, ai in enumerate(A)))})"
        for r, bi in enumerate(B)
    )
    new.notes = eom.notes + (f"decoupled: {note}",)
    new.model = eom.model
    return new
