"""The numpy evaluator: every expression of an EOM turned into numpy code by :func:`sympy.lambdify`.

Slow per point but needs no compiler, and vectorised: :meth:`NumpyEvaluator.rates` and
:meth:`NumpyEvaluator.signals` take states of shape ``(nx, *batch)`` and parameters of shape
``(n_params, *batch)`` (a batch of parameter sets, of times, or both), which is what the fit's
batched integrator (:mod:`lagrange_gen.identify.sim`) runs on.  The state is

    x = [q (all independent coordinates, half DOF included), q'_f (coordinates with inertia)]

and the right-hand side computes, in order, the half-DOF rates from ``A(q) q'_h = b(q, q'_f, u, t)``
and the accelerations from ``M_ff(q) q''_f = f_f(q, q', u, t)`` (numerical solves, never a
symbolic inverse).
"""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np
import sympy as sp

from lagrange_gen.common.errors import SimulationError
from lagrange_gen.definition.params import parameter_vector, rules_of
from lagrange_gen.definition.symbolic import T

__all__ = ["NumpyEvaluator", "EVALUATOR"]


def _stack(vals, shape) -> np.ndarray:
    """The lambdified values (scalars or arrays) broadcast to ``shape`` and stacked on axis 0."""
    return np.stack([np.broadcast_to(np.asarray(v, dtype=float), shape) for v in vals]) if len(vals) else \
        np.zeros((0,) + tuple(shape))


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``A[:, :, ...] y = b[:, ...]`` for every batch entry (A: (k, k, *s), b: (k, *s))."""
    y = np.linalg.solve(np.moveaxis(A, (0, 1), (-2, -1)), np.moveaxis(b, 0, -1)[..., None])[..., 0]
    return np.moveaxis(y, -1, 0)


class NumpyEvaluator:
    """:class:`~lagrange_gen.runtime.evaluators.Evaluator` over lambdified numpy code of an EOM.

    Parameters
    ----------
    eom : EOM
        The equations.
    """

    def __init__(self, eom) -> None:
        self.eom = eom
        self.name = eom.name
        half = set(eom.half_dof)
        self.coordinates = tuple(c.func.__name__ for c in eom.q)
        self.half_dof = tuple(c.func.__name__ for c in eom.half_dof)
        self.params = tuple(p.name for p in eom.params)
        self.inputs = tuple(f.func.__name__ for f in eom.inputs)
        self.outputs = tuple(eom.outputs)
        self.elements = tuple(e.name for e in eom.elements.values())
        self.h_idx = [i for i, c in enumerate(eom.q) if c in half]
        self.f_idx = [i for i, c in enumerate(eom.q) if c not in half]
        self.full_index, self.half_index = tuple(self.f_idx), tuple(self.h_idx)
        self.n, self.nf, self.nh = eom.n, len(self.f_idx), len(self.h_idx)
        self.nx = self.n + self.nf
        self.state_names = self.coordinates + tuple(f"{self.coordinates[i]}_dot" for i in self.f_idx)
        self.defaults = np.array([float(eom.defaults[p]) for p in eom.params])
        self._lambdify()

    @classmethod
    def from_eom(cls, eom) -> "NumpyEvaluator":
        """The evaluator of ``eom``."""
        return cls(eom)

    # aliases kept for the callers of the former ReferenceSystem
    @property
    def output_names(self) -> list:
        """The declared output names (list)."""
        return list(self.outputs)

    @property
    def element_names(self) -> list:
        """The element names (list)."""
        return list(self.elements)

    def _lambdify(self) -> None:
        eom = self.eom
        qs, us = eom.qs, eom.us
        self._args = [T] + qs + us + eom.ws + eom.wds + eom.wdds + list(eom.params)
        self._np = len(eom.params)
        fi = self.f_idx
        M = eom.mass.extract(fi, fi) if fi else sp.zeros(0, 0)
        f = [eom.forcing[i] for i in fi]
        rows = getattr(eom, "constraints", None)
        self.nc = rows.m if rows is not None else 0
        lams = list(rows.lams) if rows is not None else []
        if self.nc:
            # the augmented system [M -G^T; G 0] [q''; lambda] = [f; gamma] (lagrange_gen.derivation.multipliers)
            G = rows.G.extract(list(range(self.nc)), fi)
            M = M.row_join(-G.T).col_join(G.row_join(sp.zeros(self.nc, self.nc)))
            f = f + list(rows.gamma)
        self.const_mass = not self.nc and not (M.free_symbols & set(qs + us + eom.ws + [T]))
        self._Mf = sp.lambdify(self._args, list(M), modules="numpy", cse=True)
        self._ff = sp.lambdify(self._args, f, modules="numpy", cse=True)
        if self.h_idx:
            A, b = eom.half_dof_system()
            self._A = sp.lambdify(self._args, list(A), modules="numpy", cse=True)
            self._b = sp.lambdify(self._args, list(b), modules="numpy", cse=True)
        self._out = sp.lambdify(self._args + eom.accs + lams, [eom.outputs[k] for k in self.outputs],
                                modules="numpy", cse=True)
        el = list(eom.elements.values())
        self._el = sp.lambdify(self._args, [e.deflection for e in el] + [e.rate for e in el] + [e.force for e in el],
                               modules="numpy", cse=True)

    def param_vector(self, params: Mapping[Any, float] | np.ndarray | None = None) -> np.ndarray:
        """Defaults overridden by ``params``."""
        return parameter_vector(self.params, self.defaults, params, self.name,
                                rules=None if params is None else rules_of(self.eom))

    # ------------------------------------------------------------------ batched core
    def _call_args(self, t, q, u, w, wd, wdd, P) -> list:
        P = list(P)
        if len(P) < self._np:  # the user's parameters only: the trailing mode parameters (lg_mode_*,
            P += [0.0] * (self._np - len(P))  # lg_stick_*) at their default 0, the laws evaluated freely
        return [t] + list(q) + list(u) + list(w) + list(wd) + list(wdd) + P

    def rates(self, t, x, w, wd, wdd, P, Minv: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
        """All rates ``q'`` (n, *s) and the accelerations ``q''_f`` (nf, *s; None without inertia).

        ``x`` is (nx, *s), ``P`` (n_params, *s) or (n_params,), inputs (nw, *s) or (nw,);
        ``Minv`` (nf, nf, B) is a constant mass matrix's inverse per parameter set
        (:meth:`mass_inverse`), for batches of shape (B, ...).  With implicit constraints the
        accelerations come from the augmented solve ``[M -G^T; G 0] [q''; lambda] = [f; gamma]``.
        """
        u, acc, _ = self._rates(t, x, w, wd, wdd, P, Minv)
        return u, acc

    def _rates(self, t, x, w, wd, wdd, P, Minv=None) -> tuple:
        """:meth:`rates` and the multipliers (nc, *s) of the implicit constraints."""
        n = self.n
        x = np.asarray(x, dtype=float)
        shape = x.shape[1:]
        q = list(x[:n])
        u = [np.zeros(shape)] * n
        for k, i in enumerate(self.f_idx):
            u[i] = x[n + k]
        args = self._call_args(t, q, u, w, wd, wdd, P)
        if self.h_idx:
            nh = self.nh
            A = _stack(self._A(*args), shape).reshape((nh, nh) + shape)
            uh = _solve(A, _stack(self._b(*args), shape))
            for k, i in enumerate(self.h_idx):
                u[i] = uh[k]
            args = self._call_args(t, q, u, w, wd, wdd, P)
        nf = self.nf
        acc, lam = None, np.zeros((0,) + shape)
        if nf:
            f = _stack(self._ff(*args), shape)
            if Minv is None:
                na = nf + self.nc
                try:
                    acc = _solve(_stack(self._Mf(*args), shape).reshape((na, na) + shape), f)
                except np.linalg.LinAlgError:
                    what = "the augmented matrix [M -G^T; G 0] (the constraint Jacobian G loses rank, or M)" \
                        if self.nc else "the mass matrix"
                    raise SimulationError(f"{self.name!r}: {what} is singular at the state evaluated") from None
                if self.nc:
                    acc, lam = acc[:nf], acc[nf:]
            else:
                B = Minv.shape[-1]
                acc = np.einsum("ijb,jbk->ibk", Minv, f.reshape(nf, B, -1)).reshape(f.shape)
        return np.stack(u) if n else np.zeros((0,) + shape), acc, lam

    def mass_inverse(self, P: np.ndarray) -> np.ndarray | None:
        """Inverse (nf, nf, B) of a constant mass matrix for each of the B parameter sets ``P``
        (n_params, B); None if the mass matrix varies or there is no inertia."""
        if not self.const_mass or not self.f_idx:
            return None
        nf, B = self.nf, P.shape[1]
        z = np.zeros(B)
        args = [0.0] + [z] * (2 * self.n) + [z] * (3 * len(self.inputs)) + list(P) + [0.0] * (self._np - len(P))
        M = _stack(self._Mf(*args), (B,)).reshape(nf, nf, B)
        return np.moveaxis(np.linalg.inv(np.moveaxis(M, -1, 0)), 0, -1)

    def signals(self, t, X, w, wd, wdd, P, Minv: np.ndarray | None = None) -> dict:
        """Everything at states ``X`` (nx, *s): ``q``, ``qd``, ``qdd`` (n, *s), ``outputs``
        (n_out, *s), element ``d``, ``v``, ``force`` (n_el, *s)."""
        n = self.n
        X = np.asarray(X, dtype=float)
        shape = X.shape[1:]
        u, a, lam = self._rates(t, X, w, wd, wdd, P, Minv)
        acc = np.zeros((n,) + shape)
        if a is not None:
            acc[self.f_idx] = a
        args = self._call_args(t, X[:n], u, w, wd, wdd, P)
        outs = _stack(self._out(*(args + list(acc) + list(lam))), shape) if self.outputs else np.zeros((0,) + shape)
        els = _stack(self._el(*args), shape) if self.elements else np.zeros((0,) + shape)
        ne = len(self.elements)
        return {"q": X[:n], "qd": u, "qdd": acc, "outputs": outs, "d": els[:ne], "v": els[ne:2 * ne],
                "force": els[2 * ne:]}

    # ------------------------------------------------------------------ the protocol (one point)
    def velocities(self, t: float, x, p, w, wd, wdd) -> np.ndarray:
        """All rates ``q'`` (half-DOF rates solved from their equations)."""
        return self.rates(t, x, w, wd, wdd, p)[0]

    def accelerations(self, t: float, x, p, w, wd, wdd) -> tuple[np.ndarray, np.ndarray]:
        """``(q', q'')`` at state ``x``; ``q''`` is zero for half DOF."""
        u, a = self.rates(t, x, w, wd, wdd, p)
        acc = np.zeros(self.n)
        if a is not None:
            acc[self.f_idx] = a
        return u, acc

    def rhs(self, t: float, x, p, w, wd, wdd) -> np.ndarray:
        """``x' = [q', q''_f]`` at time ``t``."""
        u, a = self.rates(t, x, w, wd, wdd, p)
        return np.concatenate([u, a]) if a is not None else u

    def jacobian(self, t: float, x, p, w, wd, wdd) -> np.ndarray:
        """``dx'/dx`` by central differences (step ``1e-6 (1 + |x_j|)``), all columns in one batch."""
        x = np.asarray(x, dtype=float)
        nx = self.nx
        h = 1e-6 * (1.0 + np.abs(x))
        X = np.repeat(x[:, None], 2 * nx, axis=1)
        j = np.arange(nx)
        X[j, j] += h
        X[j, nx + j] -= h
        u, a = self.rates(t, X, np.asarray(w, dtype=float), np.asarray(wd, dtype=float),
                          np.asarray(wdd, dtype=float), np.asarray(p, dtype=float))
        F = np.concatenate([u, a]) if a is not None else u
        return (F[:, :nx] - F[:, nx:]) / (2.0 * h)

    def output_values(self, t: float, x, p, w, wd, wdd) -> np.ndarray:
        """The declared outputs at one instant."""
        if not self.outputs:
            return np.zeros(0)
        return np.asarray(self.signals(t, x, w, wd, wdd, p)["outputs"], dtype=float).reshape(-1)

    def element_forces(self, t: float, x, p, w, wd, wdd) -> np.ndarray:
        """The element forces at one instant."""
        return np.asarray(self.signals(t, x, w, wd, wdd, p)["force"], dtype=float).reshape(-1)


EVALUATOR = NumpyEvaluator
