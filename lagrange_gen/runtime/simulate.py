"""Runtime: integrate a built system in compiled code.

The compiled module integrates the first-order system ``x' = F(t, x)`` of

    M(q) q'' = f(q, q', u, u', u'', t),    A(q) q'_h = b     (half degrees of freedom)

with state ``x = [q, q'_f]``.  Sampled inputs are interpolated by cubic splines (coefficients
computed here with scipy, evaluated in compiled code with their first and second derivatives)
and the whole integration loop runs in C, without a Python call per step:

``"rk4"``
    classical Runge-Kutta 4, fixed step (the spacing of ``t`` or ``dt=``).
``"dopri5"``
    Dormand-Prince 5(4) with error control and dense output at the output times.
``"rosenbrock"`` (alias ``"rodas4"``)
    RODAS4 (Hairer & Wanner): stiffly accurate, L-stable Rosenbrock method of order 4 with an
    embedded order-3 error estimate, the compiled Jacobian and one LU per step, for stiff models
    (contact).
``"rosw"`` (alias ``"ros34pw2"``)
    ROS34PW2 (Rang & Angermann 2005): a Rosenbrock-W method of order 3 with an embedded
    order-2 estimate, stiffly accurate and L-stable, whose order holds for any matrix in place of
    the Jacobian.  The compiled Jacobian is kept across steps and the LU of
    ``W = I/(gamma h) - J`` is reused while the step is unchanged; ``J`` is re-evaluated when it
    no longer predicts the change of ``F`` over an accepted step
    (``|F(y1) - F(y) - h F_t - J (y1 - y)| > jac_tol |F(y1) - F(y) - h F_t|``), after a rejected
    step taken with an old ``J``, and every ``jac_every`` steps.  For stiff models whose
    Jacobian changes slowly (linear or mildly nonlinear stiff springs): one Jacobian serves many
    steps.  Where the Jacobian changes from step to step (smoothed friction sticking and
    slipping) it is re-evaluated about as often as ``"rosenbrock"`` does.
``"exact"`` (alias ``"lti"``)
    Exact discretisation of a linear time-invariant model (:mod:`lagrange_gen.runtime.lti`): with
    cubic-spline inputs the forcing is a cubic polynomial on each output interval, so
    ``x_{k+1} = Phi x_k + d_k`` is the exact solution at the output times, whatever the
    stiffness.  One matrix exponential per (parameter set, step), the recursion in compiled code:
    modal for uniform t when A is diagonalisable with a well-conditioned basis (O(nx) per step
    and BLAS products, in cache-sized blocks), else dense (O(nx^2) per step).

Times: unless the equations contain the time ``t`` itself, a run is integrated in ``t - t[0]``
(the inputs and outputs stay at the user's times), so epoch time stamps (t ~ 1.7e9 s) keep the
steps resolvable.  Tolerances are checked (``RTOL_MIN <= rtol < 1``, ``atol > 0``), and so are
``max_step``, ``first_step``, ``dt`` (positive) and ``max_steps``.

Constraint domains: after a run (and on a run that failed), the trajectory is checked against
the domain of every explicit constraint expression (square-root and log arguments, acos/asin
arguments, denominators): a run that drives a constraint into a singular configuration stops
with a :class:`SimulationError` naming the constraint, the time and the state.

Divergence guard: every accepted step (every output time for ``"exact"``) is checked; a run
stops with :class:`SimulationError` naming the time and the coordinate when a state component
becomes non-finite or exceeds the ``blowup`` bound (default ``1e8 * max(1, max|y0|, max|inputs|)``
on every component of ``x = [q, q'_f]``; see :func:`simulate`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from lagrange_gen.derivation.constraints import check_constraint_domains
from lagrange_gen.common.choices import INTEGRATORS, integrator, method_names
from lagrange_gen.common.errors import SimulationError
from lagrange_gen.definition.inputs import hold_coefficients, input_samples, intersample_modes
from lagrange_gen.definition.params import time_limit_exceeded
from lagrange_gen.runtime.lti import SCRATCH, _exact, check_lti, lti_matrices  # noqa: F401  (re-exported)
from lagrange_gen.builder.system import PerSystem, System

__all__ = ["Result", "simulate", "simulate_many", "static_equilibrium", "spline_coefficients", "input_coefficients",
           "run_modes", "lti_matrices",
           "check_lti", "METHODS", "STIFF_METHODS", "BLOWUP_FACTOR", "RTOL_MIN", "RunCache", "run_cache"]

#: Every accepted method name (aliases included) -> the code ``integrate`` of the compiled module
#: dispatches on: from the one table :data:`lagrange_gen.common.choices.INTEGRATORS`.
METHODS = method_names()

#: The methods that use the compiled Jacobian (for messages: "too stiff for ...").
STIFF_METHODS = tuple(n for r in INTEGRATORS if r.needs_jacobian for n in r.names)
#: The code of the exact discretisation (run in Python, not by the compiled ``integrate``).
_EXACT = next(r.code for r in INTEGRATORS if not r.function)
#: For messages: the methods a stiff model is pointed to, and the event-driven (compiled) ones,
#: default first.
_IMPLICIT = tuple(r.name for r in INTEGRATORS if r.implicit)
_EVENT_DRIVEN = tuple(sorted((r.name for r in INTEGRATORS if r.function), key=lambda n: n != "dopri5"))

#: Defaults of the Jacobian reuse of ``"rosw"``: re-evaluated at least every JAC_EVERY steps, and
#: when it mispredicts the change of F over a step by more than JAC_TOL (relative).
JAC_EVERY, JAC_TOL = 1000, 0.1

#: Default divergence bound: this factor times max(1, max|y0|, max|input samples|).
BLOWUP_FACTOR = 1e8

#: Smallest relative tolerance the adaptive methods accept (100 machine epsilons: below it the
#: error test asks for more digits than a double holds, and the step size underflows).
RTOL_MIN = 100 * np.finfo(float).eps


@dataclass
class SplineCache:
    """The input splines of the last run: reused when the next run has the same times and samples.

    Attributes
    ----------
    t, Y : ndarray
        The output times (as given) and the input samples (nt, nw) they were fitted to.
    tb, cf : ndarray
        Breaks (shifted to start at 0 when the run is shifted) and coefficients
        (:func:`spline_coefficients`).
    t0 : float
        The time origin of ``tb``.
    """

    t: np.ndarray
    Y: np.ndarray
    tb: np.ndarray
    cf: np.ndarray
    t0: float
    modes: tuple = ()


@dataclass
class RunCache:
    """What :func:`simulate` keeps per :class:`System` between runs.

    Attributes
    ----------
    splines : SplineCache or None
        The input splines of the last run.
    explicit_time : bool or None
        Whether the equations contain the time ``t`` itself (then the run cannot be shifted to
        start at 0); None until the first run.
    """

    splines: SplineCache | None = None
    explicit_time: bool | None = None


#: The run cache of each system (see :func:`run_cache`).
_RUNS: PerSystem[RunCache] = PerSystem(RunCache)


def run_cache(system: System) -> RunCache:
    """The :class:`RunCache` that :func:`simulate` keeps for ``system``."""
    return _RUNS(system)


@dataclass
class Result:
    """A simulation run.

    Attributes
    ----------
    t : ndarray (nt,)
        Output times.
    q, qd, qdd : ndarray (n, nt)
        Coordinates, rates and accelerations, rows ordered as ``eom.q`` (half-DOF rates solved
        from their equations; half-DOF accelerations are zero).  ``q`` is a view of ``x``; like
        the outputs and forces, the arrays are row blocks of one buffer (no copies).
    x : ndarray (nx, nt)
        The internal state ``[q, q'_f]``.
    outputs : dict
        ``{output name: ndarray (nt,)}`` for the declared outputs.
    forces : dict
        ``{element name: ndarray (nt,)}``: the element forces.
    stats : dict
        ``nsteps``, ``nfev``, ``njev``, ``nrejected``, ``method`` (and ``nevents`` for an event-driven run).
    constraint_residuals : dict
        ``{constraint name: ndarray (nt,)}``: ``phi`` (holonomic) or ``psi`` (velocity) along the
        run, for a model with implicit constraints (:mod:`lagrange_gen.runtime.constrained_run`).
    constraint_tolerances : dict
        ``{constraint name: float}``: the residual the run accepts (beyond it: a warning).
    events : list of Event
        What switched during the run, in time order (:class:`lagrange_gen.runtime.eventloop.Event`: ``.t``,
        ``.name``, ``.kind``); empty for a model without switching relations.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    x: np.ndarray
    outputs: dict
    forces: dict
    stats: dict = field(default_factory=dict)
    coordinates: tuple = ()
    constraint_residuals: dict = field(default_factory=dict)
    constraint_tolerances: dict = field(default_factory=dict)
    events: list = field(default_factory=list)
    _qdd: np.ndarray | None = field(default=None, repr=False)
    _make_qdd: Any = field(default=None, repr=False, compare=False)

    @property
    def qdd(self) -> np.ndarray:
        """Accelerations (n, nt); for a model without outputs and half DOF computed on first use."""
        if self._qdd is None and self._make_qdd is not None:
            self._qdd = self._make_qdd()
            self._make_qdd = None
        return self._qdd

    def __getitem__(self, name: str) -> np.ndarray:
        """A coordinate (``q``), an output or an element force by name."""
        if name in self.outputs:
            return self.outputs[name]
        if name in self.forces:
            return self.forces[name]
        if name in self.coordinates:
            return self.q[self.coordinates.index(name)]
        raise KeyError(name)


def _times(t) -> np.ndarray:
    try:
        tt = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise SimulationError("t must be a 1-D array of times") from None
    if tt.ndim != 1 or tt.size < 2:
        raise SimulationError(f"t must be a 1-D array of at least two times, got shape {tt.shape}")
    if not np.all(np.isfinite(tt)):
        raise SimulationError("t contains NaN or infinite values")
    d = np.diff(tt)
    if np.any(d <= 0):
        k = int(np.flatnonzero(d <= 0)[0])
        raise SimulationError(f"t must be strictly increasing: t[{k}] = {tt[k]} and t[{k + 1}] = {tt[k + 1]}")
    return np.ascontiguousarray(tt)


def _input_samples(system: System, t: np.ndarray, inputs: Mapping[str, Any] | None) -> np.ndarray:
    """Samples (nt x nw) of every input on t, checked (:func:`lagrange_gen.definition.inputs.input_samples`)."""
    return input_samples(system.inputs, t, inputs, system.name)


def spline_coefficients(t: np.ndarray, Y: np.ndarray, module=None) -> tuple[np.ndarray, np.ndarray]:
    """Breaks and coefficients ``(nseg, nw, 4)`` (flattened) of not-a-knot cubic splines of ``Y`` on ``t``.

    On segment ``k``, ``w(s) = c0 dt^3 + c1 dt^2 + c2 dt + c3`` with ``dt = s - t[k]``: scipy's
    ``CubicSpline`` (natural for two knots).  With a compiled ``module`` of as many inputs as
    ``Y`` has columns and at least four knots, the same splines are fitted in compiled code
    (``module.spline_fit``: one tridiagonal sweep over all inputs), else by scipy.
    """
    nw = Y.shape[1]
    if nw == 0:
        return np.ascontiguousarray(t), np.zeros(0)
    fit = getattr(module, "spline_fit", None)
    if fit is not None and t.size >= 4 and getattr(module, "NW", None) == nw:
        cf = np.empty((t.size - 1) * nw * 4)
        fit(t, np.ascontiguousarray(Y, dtype=float), cf)
        return np.ascontiguousarray(t, dtype=float), cf
    from scipy.interpolate import CubicSpline

    if t.size == 2:
        cs = CubicSpline(t, Y, axis=0, bc_type="natural")
    else:
        cs = CubicSpline(t, Y, axis=0)
    c = np.ascontiguousarray(np.transpose(cs.c, (1, 2, 0)))  # (nseg, nw, 4)
    return np.ascontiguousarray(cs.x, dtype=float), c.reshape(-1)


def input_coefficients(t: np.ndarray, Y: np.ndarray, modes: Sequence[str] | None = None,
                       module=None) -> tuple[np.ndarray, np.ndarray]:
    """Breaks and coefficients ``(nseg, nw, 4)`` (flattened) of the inputs ``Y`` as reconstructed
    between the samples: column ``i`` by ``modes[i]`` (``"spline"``: :func:`spline_coefficients`;
    ``"zoh"``/``"foh"``: :func:`lagrange_gen.definition.inputs.hold_coefficients`, the same cubic layout with
    ``c0 = c1 = 0``, and for ``zoh`` ``c2 = 0``)."""
    modes = list(modes) if modes is not None else ["spline"] * Y.shape[1]
    if all(m == "spline" for m in modes):
        return spline_coefficients(t, Y, module)
    tb = np.ascontiguousarray(t, dtype=float)
    cf = np.empty((t.size - 1, Y.shape[1], 4))
    spl = [i for i, m in enumerate(modes) if m == "spline"]
    if spl:
        _, c = spline_coefficients(t, np.ascontiguousarray(Y[:, spl]), None)
        cf[:, spl] = c.reshape(t.size - 1, len(spl), 4)
    for i, m in enumerate(modes):
        if m != "spline":
            cf[:, i] = hold_coefficients(tb, Y[:, i], m)
    return tb, cf.reshape(-1)


def run_modes(system: System, intersample=None) -> tuple[str, ...]:
    """The inter-sample behaviour of each input of ``system`` for a run: ``intersample`` (one mode
    for all, or ``{input: mode}``) over the model file's ``model.inputs(..., intersample=...)``."""
    declared = getattr(getattr(system.eom, "model", None), "intersample", None)
    m = intersample_modes(system.inputs, declared, intersample)
    return tuple(m[n] for n in system.inputs)


def _explicit_time(system: System) -> bool:
    """Whether the equations of ``system`` contain the time ``t`` itself (cached per system)."""
    rc = run_cache(system)
    if rc.explicit_time is None:
        eom = system.eom
        exprs = list(eom.mass) + list(eom.forcing) + list(eom.outputs.values())
        for e in eom.elements.values():
            exprs += [e.deflection, e.rate, e.force]
        rc.explicit_time = any(eom.t in getattr(e, "free_symbols", ()) for e in exprs)
    return rc.explicit_time


def _time_origin(system: System, t: np.ndarray) -> float:
    """The origin the run is integrated from: ``t[0]`` (integrating in ``t - t0`` keeps the steps
    resolvable at epoch times), or 0 when the equations contain ``t`` itself."""
    return 0.0 if _explicit_time(system) else float(t[0])


def _splines(system: System, t: np.ndarray, inputs, Y: np.ndarray | None = None,
             t0: float = 0.0, modes: tuple = ()) -> tuple[np.ndarray, np.ndarray]:
    """Breaks (from ``t - t0``) and coefficients of the input reconstructions (``modes``, one per
    input; empty: splines), reused from the last run if equal."""
    if Y is None:
        Y = _input_samples(system, t, inputs)
    modes = tuple(modes) or ("spline",) * Y.shape[1]
    rc = run_cache(system)
    c = rc.splines
    if (c is not None and c.t0 == t0 and c.modes == modes and c.t.shape == t.shape and np.array_equal(c.t, t)
            and np.array_equal(c.Y, Y)):
        return c.tb, c.cf
    tb, cf = input_coefficients(np.ascontiguousarray(t - t0) if t0 else t, Y, modes, system.module)
    rc.splines = SplineCache(t.copy(), Y, tb, cf, t0, modes)
    return tb, cf


def _initial_state(system: System, y0) -> np.ndarray:
    n, nx = system.n, system.nx
    if y0 is None:
        return np.zeros(nx)
    try:
        y = np.asarray(y0, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise SimulationError(f"y0 must be numbers: [q, q'] ({2 * n} values) or the state [q, q'_f] ({nx} values), "
                              f"got {y0!r}") from None
    if y.size == 2 * n:
        x = np.concatenate([y[:n], y[n:][list(system.full_index)]])
    elif y.size == nx:
        x = y.copy()
    else:
        raise SimulationError(f"y0 must hold [q, q'] ({2 * n} values) or the state [q, q'_f] ({nx} values), got {y.size}")
    if not np.all(np.isfinite(x)):
        raise SimulationError("y0 contains NaN or infinite values")
    return np.ascontiguousarray(x)


def _what(system: System, i: int) -> str:
    if i is None or i < 0 or i >= system.nx:
        return "the state"
    name = system.state_names[i]
    return f"coordinate {name!r}" if i < system.n else f"the rate of {name[:-4]!r}"


def _blowup_bound(system: System, blowup, x0: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Per-component divergence bound (nx,) from the ``blowup`` argument of :func:`simulate`."""
    nx = system.nx
    if blowup is None:
        scale = max(1.0, float(np.max(np.abs(x0), initial=0.0)), float(np.max(np.abs(Y), initial=0.0)))
        return np.full(nx, BLOWUP_FACTOR * scale)
    if blowup is False:
        return np.full(nx, np.inf)
    try:
        lim = np.asarray(blowup, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise SimulationError(f"blowup must be None, a number or {nx} numbers, got {blowup!r}") from None
    if lim.size == 1:
        lim = np.full(nx, lim[0])
    if lim.size != nx or np.any(np.isnan(lim)) or np.any(lim <= 0):
        raise SimulationError(f"blowup must be a positive bound or {nx} positive bounds (one per state "
                              f"{', '.join(system.state_names)}), got {blowup!r}")
    over = np.flatnonzero(np.abs(x0) > lim)
    if over.size:
        i = int(over[0])
        raise SimulationError(f"y0 already exceeds the blow-up bound: {_what(system, i)} = {x0[i]:.6g} "
                              f"(bound {lim[i]:.3g}); raise blowup=")
    return np.ascontiguousarray(lim)


def _fail_message(system: System, method: str, status: int, t_fail: float, i_fail: int, v_fail: float,
                  lim: np.ndarray, max_steps: int) -> str:
    where = _what(system, i_fail)
    bound = lim[i_fail] if 0 <= i_fail < lim.size else float("nan")
    reason = {
        3: (f"{where} became non-finite (the model blew up)" if i_fail is not None and i_fail >= 0 else
            "every step from there, however small, gives a non-finite right-hand side: a tabulated "
            "function evaluated beyond its table (e.g. a wheel-rail contact table's lateral range: "
            "a wheel beyond it), a function outside its domain, or the model blew up"),
        4: f"the step size underflowed (the solution is blowing up or the model is too stiff for {method!r}); "
           f"the largest error was in {where}",
        5: f"the step limit ({max_steps}) was reached",
        8: f"the model blew up: {where} reached {v_fail:.6g}, beyond the divergence bound {bound:.3g} "
           f"(set blowup= to change it)",
    }.get(status, system.module.STATUS.get(status, f"status {status}"))
    if status == 4 and method not in STIFF_METHODS:
        reason += (f"; try method={_IMPLICIT[0]!r} (or {', '.join(map(repr, _IMPLICIT[1:]))}) "
                   f"for a stiff model")
    return f"simulation of {system.name!r} failed at t = {t_fail:.9g} s: {reason}"


def simulate(system: System, t, inputs: Mapping[str, Any] | None = None, params: Mapping | np.ndarray | None = None,
             y0=None, rtol: float = 1e-6, atol: float = 1e-8, method: str = "dopri5", max_step: float | None = None,
             dt: float | None = None, first_step: float | None = None, max_steps: int = 50_000_000,
             blowup=None, intersample: str | Mapping[str, str] | None = None, jac_every: int | None = None,
             jac_tol: float | None = None, project: bool = False, events: bool = True,
             stuck: Sequence[str] | str = ()) -> Result:
    """Integrate ``system`` over the output times ``t`` in compiled code.

    Parameters
    ----------
    system : System
        From :func:`lagrange_gen.builder.build`.
    t : array (nt,)
        Strictly increasing output times; the run starts at ``t[0]``.
    inputs : dict, optional
        ``{input name: samples on t (array) or callable(t)}`` for every input of the model.
        Reconstructed between the samples as ``intersample`` says (default: cubic splines);
        their first and second derivatives feed ``u'``, ``u''``.
    params : dict or array, optional
        Parameter values by name (others keep their defaults), or a full vector.
    y0 : array, optional
        Initial ``[q, q']`` (2 n values; half-DOF rates are ignored, they follow from the
        state) or the internal state ``[q, q'_f]``; default: at rest at ``q = 0``.
    rtol, atol : float
        Error tolerances of the adaptive methods (unused by ``"exact"``): positive and finite,
        ``RTOL_MIN <= rtol < 1``.
    method : {"dopri5", "rk4", "rosenbrock", "rosw", "exact"}
        Integrator (see the module docstring; the names, aliases and options are the rows of
        :data:`lagrange_gen.common.choices.INTEGRATORS`).  ``"exact"`` (alias ``"lti"``) needs a linear
        time-invariant model (:func:`check_lti`) and output times with at most 16 distinct
        spacings (uniform ``t`` is the intended use).
    max_step : float, optional
        Largest step of the adaptive methods (positive).
    dt : float, optional
        Step of ``"rk4"`` (positive; default: the spacing of ``t``); steps never straddle output
        times.
    first_step : float, optional
        Initial step of the adaptive methods (positive; default: estimated).
    max_steps : int
        Limit on the number of steps (positive).
    blowup : None, float, array (nx,) or False
        Divergence bound on ``|x_i|`` for every state component ``x = [q, q'_f]`` (SI units of
        the coordinates and their rates), checked after every accepted step.  Default (None):
        ``BLOWUP_FACTOR * max(1, max|y0|, max|input samples|)``, i.e. ``1e8`` for a model
        started near rest with inputs below 1.  ``False`` or ``np.inf``: only non-finite values
        stop the run.
    intersample : {"zoh", "foh", "spline"} or dict, optional
        How the samples are joined, for all inputs or ``{input: mode}``; default: the model file's
        ``model.inputs(..., intersample=...)``, else ``"spline"``.  ``"zoh"`` holds ``w_k`` on
        ``[t_k, t_k+1)`` (rates 0), ``"foh"`` joins the samples by straight lines; with either,
        the integrators end their steps at the sample times and ``"exact"`` is the textbook
        zero-/first-order-hold discretisation (``x_k+1 = Phi x_k + Gamma w_k``).
    jac_every : int, optional
        ``"rosw"`` only: re-evaluate the Jacobian at least every ``jac_every`` accepted steps
        (positive; default :data:`JAC_EVERY`; 1: every step, i.e. a plain Rosenbrock method).
    jac_tol : float, optional
        ``"rosw"`` only: re-evaluate the Jacobian when it mispredicts the change of ``F`` over an
        accepted step by more than this fraction (positive; default :data:`JAC_TOL`).
    events : bool
        For a model with switching relations (``system.eom.events``: the conditions of its
        ``Max``/``Min``/``Piecewise``/``sign``/``abs`` laws, :mod:`lagrange_gen.derivation.nonsmooth`), locate
        every switch and restart there in the new mode (:mod:`lagrange_gen.runtime.eventloop`; the switches
        in ``Result.events``).  ``False``: integrate through them with the laws evaluated freely
        (the behaviour before events; ``Result.events`` empty).  ``"exact"`` refuses a model that
        has any.
    stuck : str or sequence of str
        DryFriction elements that must start stuck: each must be at rest in ``y0`` (its deflection
        rate within ``atol``) and held within its static limit, else a SimulationError names it and
        the residual.  Without it the stuck set is inferred (every contact at rest that the static
        limits can hold).

    Returns
    -------
    Result

    Raises
    ------
    SimulationError
        On bad input (missing or unknown input, wrong lengths, NaN, non-increasing t, a
        tolerance or step option out of range), when an explicit constraint reaches a singular
        configuration (:func:`lagrange_gen.derivation.constraints.check_constraint_domains`), when
        the run blows up (a state component non-finite or beyond ``blowup``; step-size
        underflow), saying at which time and in which coordinate, and for ``"exact"`` on a
        model that is not linear time-invariant.
    ModelError
        On an unknown parameter name.
    """
    if not isinstance(system, System):
        raise SimulationError(f"simulate() takes the System returned by lagrange_gen.builder.build, got {type(system).__name__}")
    key = str(method).lower()
    if key not in METHODS:
        raise SimulationError(f"unknown method {method!r}; use one of {', '.join(sorted(set(METHODS)))}")
    rtol, atol = _tolerances(rtol, atol)
    steps = {name: _step_option(name, v) for name, v in (("max_step", max_step), ("first_step", first_step),
                                                          ("dt", dt))}
    max_steps = _step_count(max_steps)
    jac_every, jac_tol = _jacobian_reuse(key, jac_every, jac_tol)
    tt = _times(t)
    p = system.param_vector(params)
    late = time_limit_exceeded(system.eom, system.params, p, float(tt[-1]))
    if late is not None:
        raise SimulationError(f"simulation of {system.name!r}: {late}")
    Yin = _input_samples(system, tt, inputs)
    t0 = _time_origin(system, tt)
    ts = np.ascontiguousarray(tt - t0) if t0 else tt  # integrate in t - t0 (inputs and outputs at user times)
    modes = run_modes(system, intersample)
    tb, cf = _splines(system, tt, inputs, Yin, t0, modes)
    held = int(any(m != "spline" for m in modes))
    x0 = _initial_state(system, y0)
    cons = getattr(system.eom, "constraints", None)
    if cons is not None:
        from lagrange_gen.runtime import constrained_run as _cr

        WD = _input_rates(tt, Yin)
        x0 = np.ascontiguousarray(_cr.check_initial(system, x0, float(tt[0]), Yin[0] if Yin.size else np.zeros(0),
                                                    WD[0] if WD.size else np.zeros(0), p, rtol, atol, bool(project)))
    elif project:
        raise SimulationError(f"project=True projects y0 onto implicit constraints, and {system.name!r} has none")
    lim = _blowup_bound(system, blowup, x0, Yin)
    mod = system.module
    buf = np.empty((_rows(system), tt.size))  # the Result's arrays are row blocks (views) of this one buffer
    xT = buf[:system.nx]
    pool = SCRATCH(system)
    rels = tuple(getattr(system.eom, "events", ()) or ())
    if stuck and not getattr(system.eom, "contacts", ()):
        raise SimulationError(f"stuck={stuck!r}: {system.name!r} has no DryFriction elements")
    evlist: list = []
    segments = None
    if METHODS[key] == _EXACT and rels:
        names = sorted({r.name for r in rels})
        raise SimulationError(f"method={method!r} needs a linear time-invariant model; {system.name!r} has "
                              f"{len(rels)} switching relation(s) (in {', '.join(map(repr, names[:6]))}"
                              f"{' ...' if len(names) > 6 else ''}): use an event-driven method "
                              f"({', '.join(_EVENT_DRIVEN)})")
    if METHODS[key] == _EXACT:
        status, t_fail, i_fail, v_fail, nsteps, nfev, njev = _exact(system, ts, p, cf, x0, lim, xT)
        nrej = 0
    elif rels and events:
        from lagrange_gen.runtime.eventloop import run_segments

        X = pool.take("X", (tt.size, system.nx))
        (status, t_fail, i_fail, v_fail, nsteps, nfev, njev, nrej, evlist, segments, _) = run_segments(
            system, METHODS[key], ts, x0, p, tb, cf, rtol, atol, steps, max_steps, lim, X, held, jac_every,
            jac_tol, t0, tuple([stuck] if isinstance(stuck, str) else stuck))
        if not status:
            np.copyto(xT, X.T)
        else:
            _check_failed_run(system, tt, X, p, Yin, float(t_fail) + t0)
        pool.give("X", X)
    else:
        X = pool.take("X", (tt.size, system.nx))
        status, t_fail, i_fail, v_fail, nsteps, nfev, njev, nrej = mod.integrate(
            METHODS[key], ts, x0, p, tb, cf, rtol, atol, steps["first_step"], steps["max_step"], steps["dt"],
            max_steps, lim, X, held, jac_every, jac_tol)[:8]
        if not status:
            np.copyto(xT, X.T)
        else:
            _check_failed_run(system, tt, X, p, Yin, float(t_fail) + t0)
            if cons is not None:
                _cr.check_singular(system, tt, X.T, Yin, WD, p, float(t_fail) + t0)
        pool.give("X", X)  # reused by the next run (fresh pages are slow to fault in)
    if status:
        raise SimulationError(_fail_message(system, key, status, float(t_fail) + t0, i_fail, v_fail, lim, max_steps))
    stats = {"nsteps": int(nsteps), "nfev": int(nfev), "njev": int(njev), "nrejected": int(nrej), "method": key}
    if rels and events and METHODS[key] != _EXACT:
        stats["nevents"] = len(evlist)
    res = _result(system, tt, ts, buf, p, tb, cf, stats, segments)
    res.events = evlist
    check_constraint_domains(system.eom, tt, res.x[:system.n], p, Yin, system.name)
    if cons is not None:
        res.constraint_residuals, res.constraint_tolerances = _cr.residuals(system, tt, res.x, Yin, WD, p, rtol, atol)
    return res


def _input_rates(t: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Rates of the input samples (nt, nw) at ``t``: the derivative of their not-a-knot cubic spline."""
    Y = np.asarray(Y, dtype=float).reshape(t.size, -1)
    if not Y.shape[1]:
        return Y
    from scipy.interpolate import CubicSpline

    return CubicSpline(t, Y, axis=0)(t, 1) if t.size > 2 else np.gradient(Y, t, axis=0)


def _check_failed_run(system: System, tt: np.ndarray, X: np.ndarray, p: np.ndarray, Y: np.ndarray,
                      t_fail: float) -> None:
    """A run that failed at ``t_fail``: if it was heading into a singular configuration of a
    constraint (within 1e-3 of the edge of its domain before the failure), say so instead."""
    if not (t_fail > tt[0]):
        return
    check_constraint_domains(system.eom, tt, X[:, :system.n].T, p, Y, system.name, tol=1e-3, upto=t_fail)


def _tolerances(rtol, atol) -> tuple[float, float]:
    """``rtol`` and ``atol`` as floats, refused unless the adaptive methods can meet them."""
    try:
        rtol, atol = float(rtol), float(atol)
    except (TypeError, ValueError):
        raise SimulationError(f"rtol and atol must be positive numbers, got rtol={rtol!r}, atol={atol!r}") from None
    if not (np.isfinite(rtol) and np.isfinite(atol) and rtol > 0 and atol > 0):
        raise SimulationError(f"rtol and atol must be positive finite numbers, got rtol={rtol}, atol={atol}")
    if rtol >= 1.0:
        raise SimulationError(f"rtol={rtol:g} asks for no correct digit: a relative tolerance must be below 1 "
                              f"(1e-6 is the default, 1e-3 a loose one)")
    if rtol < RTOL_MIN:
        raise SimulationError(f"rtol={rtol:g} asks for more digits than a double holds: the smallest relative "
                              f"tolerance is {RTOL_MIN:.3g} (100 machine epsilons)")
    return rtol, atol


def _step_option(name: str, value) -> float:
    """``max_step``, ``first_step`` or ``dt`` as a float (0.0: not given), refused unless positive."""
    if value is None:
        return 0.0
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise SimulationError(f"{name} must be a positive number of seconds, got {value!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise SimulationError(f"{name} must be a positive finite number of seconds, got {value!r}")
    return v


def _jacobian_reuse(method: str, jac_every, jac_tol) -> tuple[int, float]:
    """``jac_every`` and ``jac_tol`` of ``"rosw"`` (defaults filled in), refused for other methods or
    unless positive."""
    if not integrator(method).reuses_jacobian:
        given = [n for n, v in (("jac_every", jac_every), ("jac_tol", jac_tol)) if v is not None]
        if given:
            reusing = " or ".join(f"method={r.name!r}" for r in INTEGRATORS if r.reuses_jacobian)
            raise SimulationError(f"{' and '.join(given)} set the Jacobian reuse of {reusing}; "
                                  f"method={method!r} does not reuse a Jacobian")
        return JAC_EVERY, JAC_TOL
    every = JAC_EVERY if jac_every is None else jac_every
    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise SimulationError(f"jac_every must be a positive integer (steps between Jacobians), got {jac_every!r}")
    tol = JAC_TOL if jac_tol is None else jac_tol
    try:
        tol = float(tol)
    except (TypeError, ValueError):
        raise SimulationError(f"jac_tol must be a positive number, got {jac_tol!r}") from None
    if not (np.isfinite(tol) and tol > 0):
        raise SimulationError(f"jac_tol must be a positive finite number (a relative misprediction), got {jac_tol!r}")
    return int(min(every, 2**62)), tol


def _step_count(max_steps) -> int:
    """``max_steps`` as an int, refused unless positive."""
    try:
        v = int(max_steps)
    except (TypeError, ValueError, OverflowError):
        raise SimulationError(f"max_steps must be a positive integer, got {max_steps!r}") from None
    if v <= 0 or v != max_steps:
        raise SimulationError(f"max_steps must be a positive integer, got {max_steps!r}")
    return v


def _lazy(system: System) -> bool:
    """Whether nothing but the states is needed at the output times (no outputs, forces or half DOF)."""
    return not system.outputs and not system.elements and list(system.full_index) == list(range(system.n))


def _rows(system: System) -> int:
    """Rows of a Result buffer: the states, then (unless lazy) their rates (only the accelerations
    without half DOF: the rates are states), the outputs and forces."""
    if _lazy(system):
        return system.nx
    return system.nx + _nxd(system) + len(system.outputs) + len(system.elements)


def _nxd(system: System) -> int:
    """Rows of x' kept at the output times: all (half DOF: their rates are solved), else q''_f only."""
    return system.nx - (system.n if list(system.full_index) == list(range(system.n)) else 0)


def _result(system: System, tt: np.ndarray, ts: np.ndarray, buf: np.ndarray, p: np.ndarray, tb, cf,
            stats: dict, segments: list | None = None) -> Result:
    """The Result of a run whose states (column-major) fill ``buf[:nx]``: rates, accelerations,
    outputs and element forces at the output times evaluated in compiled code into the rest of
    ``buf`` (see :func:`_rows`), checked.  ``tt`` are the user's times, ``ts`` the times the
    run was integrated in (``tt - t0``)."""
    mod = system.module
    nt, n, nx = tt.size, system.n, system.nx
    full = list(system.full_index)
    xT = buf[:nx]

    def post(XDT: np.ndarray, YT: np.ndarray) -> None:
        spans = [(a, b, pp) for a, b, pp in segments or () if b > a]
        if spans and spans[0][0] == 0 and spans[-1][1] == nt and all(
                spans[i][1] == spans[i + 1][0] for i in range(len(spans) - 1)):
            # an event-driven run whose stretches of constant mode tile the output times: one call, each
            # stretch with the modes that produced it (the parameter set changed at its first time)
            P = np.array([pp for _, _, pp in spans], dtype=float)
            starts = np.array([a for a, _, _ in spans], dtype=float)
            st, jf = mod.post_t(ts, xT, p, tb, cf, XDT, YT, P, starts)
        elif segments:  # each stretch of output times with the modes that produced it
            for a, b, pp in segments:
                xd = np.empty((XDT.shape[0], b - a))
                yy = np.empty((YT.shape[0], b - a))
                st, jf = mod.post_t(np.ascontiguousarray(ts[a:b]), np.ascontiguousarray(xT[:, a:b]), pp, tb, cf,
                                    xd, yy)
                if st:
                    jf += a
                    break
                XDT[:, a:b] = xd
                YT[:, a:b] = yy
        else:
            st, jf = mod.post_t(ts, xT, p, tb, cf, XDT, YT)
        if st:
            raise SimulationError(f"evaluating the outputs of {system.name!r} failed at t = {tt[jf]:.9g} s: {mod.STATUS.get(st, st)}")

    nxd = _nxd(system)

    def accelerations(XDT: np.ndarray) -> np.ndarray:
        if nxd < nx:
            return XDT  # no half DOF: q''_f only (a view)
        qdd = np.zeros((n, nt))
        qdd[full] = XDT[n:]
        return qdd

    if _lazy(system):
        # nothing to evaluate at the output times: the rates are states; accelerations on demand
        def make_qdd() -> np.ndarray:
            XDT = np.empty((nxd, nt))
            post(XDT, np.empty((0, nt)))
            return accelerations(XDT)

        return Result(t=tt, q=xT[:n], qd=xT[n:], x=xT, outputs={}, forces={}, stats=stats,
                      coordinates=system.coordinates, _make_qdd=make_qdd)
    XDT, YT = buf[nx:nx + nxd], buf[nx + nxd:]
    post(XDT, YT)
    no = len(system.outputs)
    res = Result(
        t=tt, q=xT[:n], qd=xT[n:] if nxd < nx else XDT[:n], x=xT, _qdd=accelerations(XDT),
        outputs={k: YT[i] for i, k in enumerate(system.outputs)},
        forces={k: YT[no + i] for i, k in enumerate(system.elements)},
        stats=stats, coordinates=system.coordinates,
    )
    bad = ~np.isfinite(YT)
    if bad.any():
        i, j = map(int, np.argwhere(bad)[0])
        name = (list(system.outputs) + list(system.elements))[i]
        raise SimulationError(f"output {name!r} of {system.name!r} is not finite at t = {tt[j]:.9g} s")
    return res


def simulate_many(system: System, t, param_sets: Sequence[Mapping | np.ndarray], inputs=None, **kw) -> list[Result]:
    """Run :func:`simulate` once per parameter set (splines are computed once)."""
    return [simulate(system, t, inputs=inputs, params=ps, **kw) for ps in param_sets]


def static_equilibrium(system: System, inputs_at_t0: Mapping[str, float] | None = None, params=None,
                       q0=None, t0: float = 0.0, tol: float = 1e-10, maxiter: int = 50) -> np.ndarray:
    """Coordinates ``q`` at rest: Newton on the compiled right-hand side with all rates zero
    (:func:`lagrange_gen.runtime.linear.static_equilibrium` on the compiled evaluator).

    Solves ``q''_f(q, 0) = 0`` and ``q'_h(q, 0) = 0`` (the half-DOF rates at rest) for all ``n``
    coordinates, with the inputs held at ``inputs_at_t0`` (values; rates zero).

    Returns
    -------
    ndarray (n,)
        The equilibrium coordinates (ordered as ``eom.q``); ``np.concatenate([q, zeros(n)])``
        is a ``y0`` for :func:`simulate`.
    """
    from lagrange_gen.runtime.evaluators.compiled import CompiledEvaluator
    from lagrange_gen.runtime.linear import static_equilibrium as _equilibrium

    names = system.inputs
    if inputs_at_t0 is not None and not isinstance(inputs_at_t0, Mapping):
        raise SimulationError(f"inputs_at_t0 must be a dict {{input name: value}}; inputs: {', '.join(names) or 'none'}")
    vals = dict(inputs_at_t0 or {})
    extra = [k for k in vals if k not in names]
    if extra:
        raise SimulationError(f"unknown input(s) {', '.join(map(repr, extra))}; inputs: {', '.join(names) or 'none'}")
    try:
        w = np.array([float(np.ravel(vals.get(k, 0.0))[0]) for k in names])
    except (TypeError, ValueError, IndexError):
        raise SimulationError(f"inputs_at_t0 must map input names to numbers, got {inputs_at_t0!r}") from None
    if not np.all(np.isfinite(w)):
        raise SimulationError("inputs_at_t0 contains NaN or infinite values")
    return _equilibrium(CompiledEvaluator(system), system.param_vector(params), w, q0=q0, t=t0, tol=tol,
                        maxiter=maxiter)
