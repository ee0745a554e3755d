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
``"rosenbrock"``
    L-stable Rosenbrock 2(3) pair (Shampine-Reichelt) with the compiled Jacobian, for stiff
    models (contact).
``"exact"`` (alias ``"lti"``)
    Exact discretisation of a linear time-invariant model (see :func:`lti_matrices`): with
    cubic-spline inputs the forcing is a cubic polynomial on each output interval, so
    ``x_{k+1} = Phi x_k + d_k`` is the exact solution at the output times, whatever the
    stiffness.  One matrix exponential per (parameter set, step), the input terms of all steps
    in one matrix product, the recursion in compiled code: modal (O(nx) per step, on the real
    block-diagonal form of A, states back by one matrix product) when A is diagonalisable with a
    well-conditioned basis, else dense (O(nx^2) per step).

Divergence guard: every accepted step (every output time for ``"exact"``) is checked; a run
stops with :class:`SimulationError` naming the time and the coordinate when a state component
becomes non-finite or exceeds the ``blowup`` bound (default ``1e8 * max(1, max|y0|, max|inputs|)``
on every component of ``x = [q, q'_f]``; see :func:`simulate`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from .build import System
from .errors import LagrangeGenError, SimulationError

__all__ = ["Result", "simulate", "simulate_many", "static_equilibrium", "spline_coefficients", "lti_matrices",
           "check_lti", "METHODS", "BLOWUP_FACTOR"]

METHODS = {"rk4": 0, "dopri5": 1, "rk45": 1, "rosenbrock": 2, "ros23": 2, "stiff": 2, "exact": 3, "lti": 3}

#: Default divergence bound: this factor times max(1, max|y0|, max|input samples|).
BLOWUP_FACTOR = 1e8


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
        ``nsteps``, ``nfev``, ``njev``, ``nrejected``, ``method``.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    x: np.ndarray
    outputs: dict
    forces: dict
    stats: dict = field(default_factory=dict)
    coordinates: tuple = ()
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
    """Samples (nt x nw) of every input on t, checked."""
    names = system.inputs
    if inputs is not None and not isinstance(inputs, Mapping):
        raise SimulationError(f"inputs must be a dict {{input name: samples on t or callable(t)}}, got "
                              f"{type(inputs).__name__}; the inputs of {system.name!r} are {', '.join(names) or 'none'}")
    inputs = dict(inputs or {})
    extra = [k for k in inputs if k not in names]
    if extra:
        raise SimulationError(f"unknown input(s) {', '.join(map(repr, extra))} for model {system.name!r}; "
                              f"its inputs are {', '.join(names) or 'none'}")
    missing = [k for k in names if k not in inputs]
    if missing:
        raise SimulationError(f"inputs missing: {', '.join(missing)} (model {system.name!r} has inputs {', '.join(names)})")
    Y = np.zeros((t.size, len(names)))
    for k, name in enumerate(names):
        v = inputs[name]
        try:
            y = v(t) if callable(v) else v
            y = np.asarray(y, dtype=float)
        except LagrangeGenError:
            raise
        except Exception as exc:
            raise SimulationError(f"input {name!r}: cannot evaluate it on t ({type(exc).__name__}: {exc})") from None
        if y.ndim == 0:
            y = np.full(t.size, float(y))
        if y.shape != t.shape:
            raise SimulationError(f"input {name!r} has {y.size} samples (shape {y.shape}), but t has {t.size}")
        bad = ~np.isfinite(y)
        if bad.any():
            k0 = int(np.flatnonzero(bad)[0])
            raise SimulationError(f"input {name!r} contains NaN or infinite samples (first at t = {t[k0]})")
        Y[:, k] = y
    return Y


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


def _splines(system: System, t: np.ndarray, inputs, Y: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    if Y is None:
        Y = _input_samples(system, t, inputs)
    cache = system._cache.get("splines")
    if cache is not None and cache[0].shape == t.shape and np.array_equal(cache[0], t) and np.array_equal(cache[1], Y):
        return cache[2], cache[3]
    tb, cf = spline_coefficients(t, Y, system.module)
    system._cache["splines"] = (t.copy(), Y, tb, cf)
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
        3: f"{where} became non-finite (the model blew up)",
        4: f"the step size underflowed (the solution is blowing up or the model is too stiff for {method!r}); "
           f"the largest error was in {where}",
        5: f"the step limit ({max_steps}) was reached",
        8: f"the model blew up: {where} reached {v_fail:.6g}, beyond the divergence bound {bound:.3g} "
           f"(set blowup= to change it)",
    }.get(status, system.module.STATUS.get(status, f"status {status}"))
    if status == 4 and method not in ("rosenbrock", "ros23", "stiff"):
        reason += "; try method='rosenbrock' for a stiff model"
    return f"simulation of {system.name!r} failed at t = {t_fail:.9g} s: {reason}"


def simulate(system: System, t, inputs: Mapping[str, Any] | None = None, params: Mapping | np.ndarray | None = None,
             y0=None, rtol: float = 1e-6, atol: float = 1e-8, method: str = "dopri5", max_step: float | None = None,
             dt: float | None = None, first_step: float | None = None, max_steps: int = 50_000_000,
             blowup=None) -> Result:
    """Integrate ``system`` over the output times ``t`` in compiled code.

    Parameters
    ----------
    system : System
        From :func:`lagrange_gen.build`.
    t : array (nt,)
        Strictly increasing output times; the run starts at ``t[0]``.
    inputs : dict, optional
        ``{input name: samples on t (array) or callable(t)}`` for every input of the model.
        Interpolated by cubic splines; their first and second derivatives feed ``u'``, ``u''``.
    params : dict or array, optional
        Parameter values by name (others keep their defaults), or a full vector.
    y0 : array, optional
        Initial ``[q, q']`` (2 n values; half-DOF rates are ignored, they follow from the
        state) or the internal state ``[q, q'_f]``; default: at rest at ``q = 0``.
    rtol, atol : float
        Error tolerances of the adaptive methods (unused by ``"exact"``).
    method : {"dopri5", "rk4", "rosenbrock", "exact"}
        Integrator (see the module docstring).  ``"exact"`` (alias ``"lti"``) needs a linear
        time-invariant model (:func:`check_lti`) and output times with at most 16 distinct
        spacings (uniform ``t`` is the intended use).
    max_step : float, optional
        Largest step of the adaptive methods.
    dt : float, optional
        Step of ``"rk4"`` (default: the spacing of ``t``); steps never straddle output times.
    first_step : float, optional
        Initial step of the adaptive methods (default: estimated).
    max_steps : int
        Limit on the number of steps.
    blowup : None, float, array (nx,) or False
        Divergence bound on ``|x_i|`` for every state component ``x = [q, q'_f]`` (SI units of
        the coordinates and their rates), checked after every accepted step.  Default (None):
        ``BLOWUP_FACTOR * max(1, max|y0|, max|input samples|)``, i.e. ``1e8`` for a model
        started near rest with inputs below 1.  ``False`` or ``np.inf``: only non-finite values
        stop the run.

    Returns
    -------
    Result

    Raises
    ------
    SimulationError
        On bad input (missing or unknown input, wrong lengths, NaN, non-increasing t), when
        the run blows up (a state component non-finite or beyond ``blowup``; step-size
        underflow), saying at which time and in which coordinate, and for ``"exact"`` on a
        model that is not linear time-invariant.
    ModelError
        On an unknown parameter name.
    """
    if not isinstance(system, System):
        raise SimulationError(f"simulate() takes the System returned by lagrange_gen.build, got {type(system).__name__}")
    key = str(method).lower()
    if key not in METHODS:
        raise SimulationError(f"unknown method {method!r}; use one of {', '.join(sorted(set(METHODS)))}")
    try:
        rtol, atol = float(rtol), float(atol)
    except (TypeError, ValueError):
        raise SimulationError(f"rtol and atol must be positive numbers, got rtol={rtol!r}, atol={atol!r}") from None
    if not (rtol > 0 and atol > 0):
        raise SimulationError(f"rtol and atol must be positive, got rtol={rtol}, atol={atol}")
    tt = _times(t)
    p = system.param_vector(params)
    Yin = _input_samples(system, tt, inputs)
    tb, cf = _splines(system, tt, inputs, Yin)
    x0 = _initial_state(system, y0)
    lim = _blowup_bound(system, blowup, x0, Yin)
    mod = system.module
    if dt is not None and not dt > 0:
        raise SimulationError(f"dt must be positive, got {dt}")
    buf = np.empty((_rows(system), tt.size))  # the Result's arrays are row blocks (views) of this one buffer
    xT = buf[:system.nx]
    if METHODS[key] == 3:
        status, t_fail, i_fail, v_fail, nsteps, nfev, njev = _exact(system, tt, p, cf, x0, lim, xT)
        nrej = 0
    else:
        X = _scratch(system, "X", (tt.size, system.nx))
        status, t_fail, i_fail, v_fail, nsteps, nfev, njev, nrej = mod.integrate_guarded(
            METHODS[key], tt, x0, p, tb, cf, float(rtol), float(atol), float(first_step or 0.0),
            float(max_step or 0.0), float(dt or 0.0), int(max_steps), lim, X)
        if not status:
            np.copyto(xT, X.T)
        system._cache["scratch_X"] = X  # reused by the next run (fresh pages are slow to fault in)
    if status:
        raise SimulationError(_fail_message(system, key, status, t_fail, i_fail, v_fail, lim, max_steps))
    return _result(system, tt, buf, p, tb, cf, {"nsteps": nsteps, "nfev": nfev, "njev": njev, "nrejected": nrej,
                                                "method": key})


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


def _scratch(system: System, name: str, shape: tuple) -> np.ndarray:
    """A work array of ``shape`` kept on the system between runs (taken, so threads never share one)."""
    a = system._cache.pop(f"scratch_{name}", None)
    if a is None or a.shape != shape:
        a = np.empty(shape)
    return a


def _result(system: System, tt: np.ndarray, buf: np.ndarray, p: np.ndarray, tb, cf, stats: dict) -> Result:
    """The Result of a run whose states (column-major) fill ``buf[:nx]``: rates, accelerations,
    outputs and element forces at the output times evaluated in compiled code into the rest of
    ``buf`` (see :func:`_rows`), checked."""
    mod = system.module
    nt, n, nx = tt.size, system.n, system.nx
    full = list(system.full_index)
    xT = buf[:nx]

    def post(XDT: np.ndarray, YT: np.ndarray) -> None:
        st, jf = mod.post_t(tt, xT, p, tb, cf, XDT, YT)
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


# ------------------------------------------------------------------ exact discretisation (LTI)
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
    check_lti(system)
    p = system.param_vector(params)
    mod = system.module
    nx, nw = system.nx, len(system.inputs)
    z = np.zeros(nw)
    x = np.zeros(nx)
    b0 = mod.rhs(0.0, x, p, z, z, z)
    nfev, njev = 1 + 3 * nw, 0
    if getattr(mod, "HAS_JACOBIAN", False):
        A = mod.jacobian(0.0, x, p, z, z, z)
        njev = 1
    else:
        A = np.empty((nx, nx))
        for j in range(nx):
            e = np.zeros(nx)
            e[j] = 1.0
            A[:, j] = mod.rhs(0.0, e, p, z, z, z) - b0
        nfev += nx
    B = []
    for slot in range(3):
        Bk = np.empty((nx, nw))
        for j in range(nw):
            args = [z, z, z]
            args[slot] = np.eye(nw)[j].copy()
            Bk[:, j] = mod.rhs(0.0, x, p, *args) - b0
        B.append(Bk)
    return {"A": A, "B0": B[0], "B1": B[1], "B2": B[2], "b0": b0, "nfev": nfev, "njev": njev}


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
    if hi - lo <= 1e-10 * lo:  # uniform t (the usual case): one group
        return [float(np.mean(hs))], np.zeros(hs.size)
    idx = np.empty(hs.size)
    order = np.argsort(hs, kind="stable")
    srt = hs[order]
    jumps = np.flatnonzero(np.diff(srt) > 1e-10 * srt[:-1]) + 1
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

    Modal recursion when ``A`` is diagonalisable with a well-conditioned basis (:func:`_modal_basis`):
    ``z_{k+1} = e^{Blk h} z_k + W^-1 d_k`` (2 x 2 blocks: O(nx) per step), then ``x^T = W Z^T`` in
    one matrix product and the divergence guard on it; otherwise the dense recursion
    ``x_{k+1} = Phi x_k + d_k`` (O(nx^2) per step, guarded as it goes).  The input terms
    ``d_k`` of all steps come from one matrix product with the spline coefficients.
    """
    check_lti(system)
    nw = len(system.inputs)
    nx = system.nx
    groups, idx = _step_groups(tt)
    cache = system._cache.setdefault("lti", {})
    pkey = p.tobytes()
    if cache.get("p") != pkey:
        cache.clear()
        cache["p"] = pkey
        cache["L"] = lti_matrices(system, p)
        cache["modal"] = _modal_basis(cache["L"]["A"]) if getattr(system.module, "lti_modal", None) else None
    L = cache["L"]
    modal = cache["modal"]
    mats = []
    for h in groups:
        if h not in cache:
            Phi, G = _lti_step_matrices(L, h)
            mu = None
            if modal is not None:
                mu = _modal_step(modal[2], modal[3], h)
                if not _modal_agrees(modal, mu, Phi):
                    modal = cache["modal"] = None
            cache[h] = (Phi, G, mu)
        mats.append(cache[h])
    key = "maps_modal" if modal is not None else "maps"
    maps = cache.setdefault(key, {})
    for h, (_, G, _) in zip(groups, mats):
        if h not in maps:
            maps[h] = _input_maps(G, nw, modal[1] if modal is not None else None)
    nseg = tt.size - 1
    mod = system.module
    Cf = cf.reshape(nseg, 4 * nw)
    if modal is not None and len(groups) == 1:
        # uniform t: one compiled pass, in blocks kept in cache (input terms, recursion, x = W z, guard)
        GcT, gc = maps[groups[0]]
        xT[:, 0] = x0
        st, kf, i_fail, v_fail = mod.lti_modal_run(GcT, np.zeros(nx) if gc is None else gc, Cf if nw else np.zeros(0),
                                                   mats[0][2], modal[3], modal[0], modal[1] @ x0, lim, xT)
        t_fail = float(tt[kf]) if st else float(tt[0])
        return st, t_fail, i_fail, v_fail, nseg, L["nfev"], L["njev"]
    Z = _scratch(system, "Z", (tt.size, nx))  # modal states z, or the states x (dense)
    Z[0] = modal[1] @ x0 if modal is not None else x0
    for g, h in enumerate(groups):
        GcT, gc = maps[h]
        if len(groups) == 1:
            rows = Z[1:]
            np.matmul(Cf, GcT, out=rows) if nw else rows.fill(0.0)
        else:
            sel = np.flatnonzero(idx == g) + 1
            rows = Cf[sel - 1] @ GcT if nw else np.zeros((sel.size, nx))
        if gc is not None:
            rows += gc
        if len(groups) > 1:
            Z[sel] = rows
    if modal is not None:
        mu = np.ascontiguousarray(np.concatenate([m for _, _, m in mats]))
        mod.lti_modal(mu, modal[3], idx, Z)
        np.matmul(modal[0], Z.T, out=xT)
        xT[:, 0] = x0
        st, kf, i_fail, v_fail = mod.lti_guard_t(xT, lim)
    else:
        phit = np.ascontiguousarray(np.stack([Phi.T for Phi, _, _ in mats]).reshape(-1))
        st, kf, i_fail, v_fail = mod.lti_recur(phit, idx, Z, lim)
        if not st:
            np.copyto(xT, Z.T)
    system._cache["scratch_Z"] = Z
    t_fail = float(tt[kf]) if st else float(tt[0])
    return st, t_fail, i_fail, v_fail, nseg, L["nfev"], L["njev"]


def simulate_many(system: System, t, param_sets: Sequence[Mapping | np.ndarray], inputs=None, **kw) -> list[Result]:
    """Run :func:`simulate` once per parameter set (splines are computed once)."""
    return [simulate(system, t, inputs=inputs, params=ps, **kw) for ps in param_sets]


def static_equilibrium(system: System, inputs_at_t0: Mapping[str, float] | None = None, params=None,
                       q0=None, t0: float = 0.0, tol: float = 1e-10, maxiter: int = 50) -> np.ndarray:
    """Coordinates ``q`` at rest: Newton on the compiled right-hand side with all rates zero.

    Solves ``q''_f(q, 0) = 0`` and ``q'_h(q, 0) = 0`` (the half-DOF rates at rest) for all ``n``
    coordinates, with the inputs held at ``inputs_at_t0`` (values; rates zero).

    Returns
    -------
    ndarray (n,)
        The equilibrium coordinates (ordered as ``eom.q``); ``np.concatenate([q, zeros(n)])``
        is a ``y0`` for :func:`simulate`.
    """
    names = system.inputs
    vals = dict(inputs_at_t0 or {})
    extra = [k for k in vals if k not in names]
    if extra:
        raise SimulationError(f"unknown input(s) {', '.join(map(repr, extra))}; inputs: {', '.join(names) or 'none'}")
    w = np.array([float(np.ravel(vals.get(k, 0.0))[0]) for k in names])
    if not np.all(np.isfinite(w)):
        raise SimulationError("inputs_at_t0 contains NaN or infinite values")
    z = np.zeros(len(names))
    p = system.param_vector(params)
    n, nx = system.n, system.nx
    mod = system.module
    rows = list(system.half_index) + list(range(n, nx))
    x = np.zeros(nx)
    if q0 is not None:
        x[:n] = np.asarray(q0, dtype=float).reshape(n)

    def resid(xx):
        return mod.rhs(t0, xx, p, w, z, z)[rows]

    r = resid(x)
    scale = 1.0 + np.abs(r)
    for _ in range(maxiter):
        J = mod.jacobian(t0, x, p, w, z, z)[np.ix_(rows, range(n))]
        try:
            dq = np.linalg.solve(J, -r)
        except np.linalg.LinAlgError:
            dq = np.linalg.lstsq(J, -r, rcond=None)[0]
        if not np.any(dq) and np.any(r):
            raise SimulationError(
                f"static equilibrium of {system.name!r}: the Jacobian is singular at q = {x[:n].tolist()} "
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
        raise SimulationError(f"static equilibrium of {system.name!r}: Newton did not converge in {maxiter} iterations "
                              f"(residual {np.max(np.abs(r)):.3g})")
    if not np.all(np.isfinite(x)):
        raise SimulationError(f"static equilibrium of {system.name!r} is not finite")
    return x[:n].copy()
