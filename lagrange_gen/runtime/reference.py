"""A plain reference simulation of an :class:`~lagrange_gen.derivation.eom.EOM`, on any evaluator.

:func:`reference_simulate` integrates the equations of any
:class:`~lagrange_gen.runtime.evaluators.Evaluator` with :func:`scipy.integrate.solve_ivp`; with the
:class:`~lagrange_gen.runtime.evaluators.numpy_eval.NumpyEvaluator` (:class:`ReferenceSystem`) it is the
slow but simple yardstick the compiled modules are tested against, and a fallback simulator.
The state vector is ``x = [q (all coordinates, half DOF included), q'_f (those with inertia)]``.
"""
from __future__ import annotations

from typing import Mapping

import numpy as np
from scipy.interpolate import CubicSpline

from lagrange_gen.derivation.constraints import check_constraint_domains
from lagrange_gen.common.errors import SimulationError
from lagrange_gen.runtime.evaluators.numpy_eval import NumpyEvaluator
from lagrange_gen.definition.inputs import input_samples

__all__ = ["ReferenceSystem", "InputSplines", "reference_simulate"]


class InputSplines:
    """Cubic interpolation of sampled inputs, with first and second derivatives.

    Parameters
    ----------
    names : sequence of str
        Input names in the order the equations use.
    t : array
        Sample times (strictly increasing).
    inputs : mapping
        ``{name: samples on t}`` or ``{name: callable(t)}`` (checked by
        :func:`lagrange_gen.definition.inputs.input_samples`).
    """

    def __init__(self, names, t: np.ndarray, inputs: Mapping[str, object] | None, model: str = "the model") -> None:
        t = np.asarray(t, dtype=float)
        self.names = list(names)
        self.samples = input_samples(self.names, t, inputs, model)
        self.splines = [CubicSpline(t, self.samples[:, k]) if t.size > 1 else None for k in range(len(self.names))]

    def __call__(self, tt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Values, first and second derivatives of every input at time ``tt``."""
        if not self.splines:
            return np.zeros(0), np.zeros(0), np.zeros(0)
        return tuple(np.array([s(tt, d) for s in self.splines]) for d in (0, 1, 2))  # type: ignore[return-value]


def reference_simulate(ev, t: np.ndarray, inputs: Mapping | None = None, params=None, y0=None,
                       rtol: float = 1e-8, atol: float = 1e-10, method: str = "DOP853"):
    """Integrate the equations of the evaluator ``ev`` with :func:`scipy.integrate.solve_ivp`.

    Returns
    -------
    tuple
        ``(q, qd, outputs)``: arrays (n, nt) and ``{output name: array (nt,)}``.

    Raises
    ------
    SimulationError
        If the integration fails, or drives an explicit constraint through a singular
        configuration (:func:`lagrange_gen.derivation.constraints.check_constraint_domains`).
    """
    from scipy.integrate import solve_ivp

    t = np.asarray(t, dtype=float)
    p = ev.param_vector(params)
    spl = InputSplines(ev.inputs, t, inputs, ev.name)
    x0 = np.zeros(ev.nx) if y0 is None else np.asarray(y0, dtype=float)
    t0 = float(t[0])

    def fun(tt, x):  # integrated in t - t0; the equations see the user's time
        return ev.rhs(tt + t0, x, p, *spl(tt + t0))

    sol = solve_ivp(fun, (0.0, t[-1] - t0), x0, t_eval=t - t0, rtol=rtol, atol=atol, method=method)
    if not sol.success:
        eom = getattr(ev, "eom", None)
        if eom is not None and sol.y.size:
            check_constraint_domains(eom, sol.t + t0, sol.y[:ev.n], p, spl.samples[:sol.t.size], ev.name, tol=1e-3)
        raise SimulationError(f"reference integration of {ev.name!r} failed: {sol.message}")
    X = sol.y
    eom = getattr(ev, "eom", None)
    if eom is not None:
        check_constraint_domains(eom, t, X[:ev.n], p, spl.samples, ev.name)
    qd = np.zeros((ev.n, t.size))
    outs = np.zeros((len(ev.outputs), t.size))
    for k, tt in enumerate(t):
        ins = spl(tt)
        qd[:, k] = ev.accelerations(tt, X[:, k], p, *ins)[0]
        if ev.outputs:
            outs[:, k] = ev.output_values(tt, X[:, k], p, *ins)
    return X[:ev.n], qd, {n: outs[i] for i, n in enumerate(ev.outputs)}


class ReferenceSystem:
    """The numpy evaluator of an EOM with the reference simulator (the yardstick of the tests).

    Parameters
    ----------
    eom : EOM
        The equations.
    """

    def __init__(self, eom) -> None:
        self.eom = eom
        self.evaluator = ev = NumpyEvaluator(eom)
        self.n, self.nf = ev.n, ev.nf
        self.h_idx, self.f_idx = ev.h_idx, ev.f_idx
        self.output_names = list(ev.outputs)

    def velocities(self, t: float, x: np.ndarray, p, w, wd, wdd) -> np.ndarray:
        """All rates ``q'`` (half-DOF rates solved from their equations)."""
        return self.evaluator.velocities(t, x, p, w, wd, wdd)

    def accelerations(self, t: float, x: np.ndarray, p, w, wd, wdd) -> tuple[np.ndarray, np.ndarray]:
        """``(q', q'')`` at state ``x``; ``q''`` is zero for half DOF."""
        return self.evaluator.accelerations(t, x, p, w, wd, wdd)

    def rhs(self, t: float, x: np.ndarray, p, w, wd, wdd) -> np.ndarray:
        """``x' = [q', q''_f]`` at time ``t``."""
        return self.evaluator.rhs(t, x, p, w, wd, wdd)

    def outputs(self, t: float, x: np.ndarray, p, w, wd, wdd) -> np.ndarray:
        """The declared outputs at one instant."""
        return self.evaluator.output_values(t, x, p, w, wd, wdd)

    def simulate(self, t: np.ndarray, inputs: Mapping | None = None, params: Mapping | None = None,
                 y0: np.ndarray | None = None, rtol: float = 1e-8, atol: float = 1e-10, method: str = "DOP853"):
        """Integrate with :func:`scipy.integrate.solve_ivp`; returns ``(q, qd, outputs)``."""
        return reference_simulate(self.evaluator, t, inputs, params, y0, rtol, atol, method)
