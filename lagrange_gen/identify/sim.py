"""The simulation adapter used by :mod:`lagrange_gen.identify`.

The fit's hot loop needs many simulations of one model with different
parameter sets and initial states.  :class:`Simulator` offers exactly that,
``simulate_batch(trial, P, X0)``, on top of one of two back ends:

* ``compiled``: :func:`lagrange_gen.builder.build` / :func:`lagrange_gen.simulate`
  (the Cython path), one call per parameter set;
* ``numpy``: a batched fixed-step Runge-Kutta 4 integrator over
  :func:`sympy.lambdify` code, vectorised across the parameter sets.  It
  integrates on the sample grid with enough sub-steps for the fastest mode
  of the linearisation, so it needs no compiler and serves as the fallback.

``backend="numpy"`` or ``"compiled"`` picks a back end; with ``"auto"`` (the
default) ``LAGRANGE_GEN_FIT_BACKEND=numpy|compiled`` picks it, else the compiled
one is used when :mod:`lagrange_gen.runtime.simulate` imports and builds the model (with
a warning when it does not), the numpy one otherwise.  The equations come from
one :class:`~lagrange_gen.runtime.evaluators.numpy_eval.NumpyEvaluator`.
"""
from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline

from lagrange_gen.derivation.eom import EOM
from lagrange_gen.common.choices import BACKENDS  # noqa: F401  (the back ends' table; re-exported)
from lagrange_gen.common.errors import SimulationError
from lagrange_gen.runtime.evaluators.numpy_eval import NumpyEvaluator
from lagrange_gen.definition.inputs import hold_coefficients, piecewise_eval, resample
from lagrange_gen.runtime.linear import first_order_matrix, linear_matrices, static_equilibrium

__all__ = ["Simulator", "TrialInputs"]


#: a delayed input's shifted sample times closer than this fraction of the smallest sample interval to
#: a sample time are merged with it (no sliver intervals)
MERGE_TOL = 1e-6
#: delayed copies of a trial kept (the fit's Jacobian uses two: the delay and the delay + its step)
DELAY_CACHE = 6


#: most RK4 sub-steps per sample interval.  RK4 is stable for ``h |lambda| < 2.78``: a smoothed
#: friction ``F tanh(v/v0)`` standing in for one that sticks is the stiff coupling ``F/v0`` at rest,
#: and a cap of 64 held its ``v0`` above ``~F dt / (2.78 * 64 m)`` (issue 26 item 6: a quarter car on
#: true stick stalled at 1.3x its noise floor).  Only runs whose fastest rate asks for more than 64
#: sub-steps take more.
MAX_SUBSTEPS = 256


@dataclass
class TrialInputs:
    """Sampled inputs of one record, interpolated for the integrator.

    Multi-rate inputs: an input with NaN samples (no sample at that time) is reconstructed from
    its own samples, as its mode says (:func:`resample`), on every time of ``t``: exactly for
    ``zoh`` and ``foh`` (a hold of the own samples is a hold on the finer grid), and for
    ``spline`` the spline through the own samples evaluated on ``t`` (then joined by the spline
    through those values: the difference is the second spline's interpolation error).
    :attr:`raw` keeps the samples as given.

    Attributes
    ----------
    t : ndarray
        Sample times.
    inputs : dict
        ``{input name: samples on t}`` (complete: the gaps of a multi-rate input filled).
    intersample : dict
        ``{input name: "zoh" | "foh" | "spline"}`` (default ``spline``).
    """

    t: np.ndarray
    inputs: dict
    intersample: dict = field(default_factory=dict)
    _cache: dict = field(default_factory=dict, repr=False)
    raw: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float)
        self.raw = {n: np.asarray(v, dtype=float) for n, v in self.inputs.items()}
        self.inputs = {n: (v if np.all(np.isfinite(v)) else resample(self.t, v, self.mode(n), self.t))
                       for n, v in self.raw.items()}

    def delayed(self, taus: dict) -> tuple["TrialInputs", np.ndarray]:
        """This trial with input ``n`` delayed by ``taus[n]`` seconds: ``w_n(t - tau_n)``, and where ``t`` sits in it.

        The delayed trial's times are ``t`` and every ``t + tau_n`` inside ``[t_0, t_N-1]`` (a shifted
        sample time within :data:`MERGE_TOL` of a sample interval of a sample time is merged with
        it), so that a held input's jumps and kinks fall on its knots; each input is its
        reconstruction (:func:`resample` of :attr:`raw`) at the shifted times: a ``zoh`` input takes
        its value at the middle of each interval, so that rounding cannot pick the neighbouring
        sample.  Returns ``(trial, idx)`` with ``trial.t[idx] == t``.
        """
        key = ("delay",) + tuple(sorted((n, float(v)) for n, v in taus.items()))
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        t = self.t
        tol = MERGE_TOL * float(np.min(np.diff(t)))
        shifted = np.concatenate([t + float(v) for v in taus.values() if v != 0.0] or [np.zeros(0)])
        shifted = shifted[(shifted > t[0]) & (shifted < t[-1])]
        j = np.clip(np.searchsorted(t, shifted), 1, t.size - 1)
        near = np.minimum(np.abs(shifted - t[j - 1]), np.abs(t[j] - shifted))
        s = np.unique(np.concatenate([t, shifted[near >= tol]]))
        s = s[np.concatenate([[True], np.diff(s) >= tol])]
        idx = np.searchsorted(s, t)
        mid = np.append(0.5 * (s[:-1] + s[1:]), s[-1])
        vals = {}
        for n, y in self.raw.items():
            tau = float(taus.get(n, 0.0))
            m = self.mode(n)
            if m == "zoh":
                v = resample(t, y, m, mid - tau)
            else:
                v = resample(t, y, m, s - tau)
            vals[n] = v
        out = (TrialInputs(s, vals, dict(self.intersample)), idx)
        dk = [k for k in self._cache if isinstance(k, tuple) and k and k[0] == "delay"]
        if len(dk) >= DELAY_CACHE:
            del self._cache[dk[0]]
        self._cache[key] = out
        return out

    def mode(self, name: str) -> str:
        """The inter-sample behaviour of input ``name`` (``zoh``, ``foh``; default ``spline``)."""
        return self.intersample.get(name, "spline")

    def held(self) -> bool:
        """Whether some input is a zero- or first-order hold (piecewise, kinks or jumps at the samples)."""
        return any(m != "spline" for m in self.intersample.values())

    def _piecewise(self, name: str) -> np.ndarray:
        """Cubic-layout coefficients ``(N-1, 4)`` of input ``name`` (:func:`~lagrange_gen.definition.inputs.hold_coefficients`
        for a hold, the not-a-knot spline otherwise)."""
        key = ("coef", name, self.mode(name))
        if key not in self._cache:
            y = np.asarray(self.inputs[name], dtype=float)
            if self.mode(name) == "spline":
                c = np.transpose(CubicSpline(self.t, y).c)  # (nseg, 4), highest power first
            else:
                c = hold_coefficients(self.t, y, self.mode(name))
            self._cache[key] = np.ascontiguousarray(c)
        return self._cache[key]

    def at(self, names: list[str], sub: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Times and input values/rates/second rates on the RK4 stage grid.

        Returns arrays of shape ``(N-1, 2*sub)`` for the times and
        ``(n_inputs, N-1, 2*sub)`` for the values: stage ``j`` of interval ``k``
        is at ``t_k + j * dt_k / (2 sub)``.
        """
        key = (tuple(names), sub)
        if key in self._cache:
            return self._cache[key]
        t = self.t
        frac = np.arange(2 * sub) / (2.0 * sub)
        tt = t[:-1, None] + np.diff(t)[:, None] * frac[None, :]
        w = np.zeros((len(names),) + tt.shape)
        wd = np.zeros_like(w)
        wdd = np.zeros_like(w)
        seg = np.broadcast_to(np.arange(t.size - 1)[:, None], tt.shape)
        for i, n in enumerate(names):
            w[i], wd[i], wdd[i] = piecewise_eval(t, self._piecewise(n), seg, tt)
        self._cache[key] = (tt, w, wd, wdd)
        return self._cache[key]

    def ends(self, names: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Input values and rates at the end of each interval as its own segment gives them (the
        left limits at ``t_1 .. t_N-1``; a zoh still holds ``w_k`` there), shape ``(n_inputs, N-1)``."""
        key = ("ends", tuple(names))
        if key not in self._cache:
            seg = np.arange(self.t.size - 1)
            out = [np.zeros((len(names), seg.size)) for _ in range(3)]
            for i, n in enumerate(names):
                for a, v in zip(out, piecewise_eval(self.t, self._piecewise(n), seg, self.t[1:])):
                    a[i] = v
            self._cache[key] = tuple(out)
        return self._cache[key]

    def on_samples(self, names: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Input values and rates at the sample times, shape ``(n_inputs, N)``."""
        key = ("samples", tuple(names))
        if key not in self._cache:
            w = np.zeros((len(names), self.t.size))
            wd, wdd = np.zeros_like(w), np.zeros_like(w)
            seg = np.minimum(np.arange(self.t.size), self.t.size - 2)  # the last sample: the last segment's end
            for i, n in enumerate(names):
                if self.mode(n) == "spline":
                    s = CubicSpline(self.t, np.asarray(self.inputs[n], dtype=float))
                    w[i], wd[i], wdd[i] = s(self.t), s(self.t, 1), s(self.t, 2)
                else:
                    w[i], wd[i], wdd[i] = piecewise_eval(self.t, self._piecewise(n), seg, self.t)
            self._cache[key] = (w, wd, wdd)
        return self._cache[key]




def _backend_choice(backend: str | None) -> str:
    """The back end to use: an explicit ``"numpy"`` or ``"compiled"`` wins; ``"auto"`` (or None)
    defers to ``LAGRANGE_GEN_FIT_BACKEND`` if set, else stays ``"auto"``."""
    choice = "auto" if backend is None else str(backend).lower()
    if choice not in BACKENDS:
        raise SimulationError(f"unknown back end {backend!r}; use one of {', '.join(BACKENDS)}")
    if choice == "auto":
        env = os.environ.get("LAGRANGE_GEN_FIT_BACKEND", "").strip().lower()
        if env:
            if env not in BACKENDS:
                raise SimulationError(f"LAGRANGE_GEN_FIT_BACKEND={env!r} is not a back end; use one of "
                                      f"{', '.join(BACKENDS)}")
            choice = env
    return choice


class Simulator:
    """Batched simulation of one EOM for the fit.

    Parameters
    ----------
    eom : EOM
        The equations.
    backend : {'auto', 'numpy', 'compiled'}
        Which integrator to use (see the module docstring).  An explicit ``'numpy'`` or
        ``'compiled'`` wins over ``LAGRANGE_GEN_FIT_BACKEND``; ``'auto'`` defers to it.
    """

    def __init__(self, eom: EOM, backend: str | None = "auto") -> None:
        self.eom = eom
        backend = _backend_choice(backend)
        self.evaluator = ev = NumpyEvaluator(eom)
        self.input_names = list(ev.inputs)
        self.param_names = list(ev.params)
        self.coord_names = list(ev.coordinates)
        self.output_names = list(ev.outputs)
        self.element_names = list(ev.elements)
        self.f_idx, self.h_idx = list(ev.f_idx), list(ev.h_idx)
        self.n, self.nx = ev.n, ev.nx
        self.const_mass = ev.const_mass
        #: ``{input: index in the parameter vector}`` of the inputs' delays (input effect kinds); set by
        #: :meth:`~lagrange_gen.identify.fit.Setup.create` from the superset
        self.delays: dict[str, int] = {}
        self.system = None
        self.backend = "numpy"
        #: implicit constraints: the estimated initial states are projected onto them (the optimiser
        #: moves x0 in the full state space)
        self.constrained = getattr(eom, "constraints", None) is not None
        self._project = {"project": True} if self.constrained else {}
        if backend in ("auto", "compiled"):
            try:
                import lagrange_gen.runtime.simulate  # noqa: F401
                from lagrange_gen.builder.build import build

                self.system = build(eom)
                self.backend = "compiled"
            except Exception as exc:  # noqa: BLE001 - fall back, but not when forced
                if backend == "compiled":
                    raise SimulationError(f"the compiled back end is not usable: {exc}") from None
                warnings.warn(f"the compiled back end is not usable ({type(exc).__name__}: {exc}); the fit runs on "
                              f"the numpy back end (slower)", RuntimeWarning, stacklevel=2)

    def linear_matrices(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Numeric ``M, C, K`` of the linearisation at parameter vector ``p``."""
        return linear_matrices(self.eom, np.asarray(p, dtype=float))

    def max_rate(self, p: np.ndarray) -> float:
        """Largest eigenvalue magnitude of the linearisation (1/s), for the step size.

        The last parameter vector's value is kept: a fit asks for it at the same point for the
        residual and again for the Jacobian's batch.
        """
        p = np.asarray(p, dtype=float)
        key = p.tobytes()
        last = getattr(self, "_last_rate", None)
        if last is not None and last[0] == key:
            return last[1]
        lam = self._max_rate(p)
        self._last_rate = (key, lam)
        return lam

    def _max_rate(self, p: np.ndarray) -> float:
        M, C, K = self.linear_matrices(p)
        fi, hi = self.f_idx, self.h_idx
        # crude bound for half DOF: damping-to-stiffness ratios
        rates = [abs(K[i, i] / C[i, i]) for i in hi if C[i, i] != 0]
        try:
            # the coordinates with inertia alone (the half DOF held): first_order_matrix of the ff blocks
            ix = np.ix_(fi, fi)
            A = first_order_matrix(M[ix], C[ix], K[ix])
            lam = np.abs(np.linalg.eigvals(A)) if A.size else np.zeros(1)
            return float(max([lam.max()] + rates))
        except (np.linalg.LinAlgError, SimulationError):
            return 0.0

    def _rhs(self, t, x, w, wd, wdd, P, Minv=None):
        """State derivative for states ``x`` (nx, *shape); P is (np, *shape) (the numpy evaluator)."""
        return self.evaluator.rates(t, x, w, wd, wdd, P, Minv)

    def _mass_inverse(self, P: np.ndarray) -> np.ndarray | None:
        return self.evaluator.mass_inverse(P)

    def _simulate_numpy(self, trial: TrialInputs, P: np.ndarray, X0: np.ndarray, sub: int):
        B = P.shape[1]
        tt, W, WD, WDD = trial.at(self.input_names, sub)
        dt = np.diff(trial.t)
        N = trial.t.size
        n, nf = self.n, len(self.f_idx)
        X = np.zeros((self.nx, B, N))
        x = np.array(X0, dtype=float).copy()
        if self.constrained:  # start on the implicit constraints (as the compiled runs do)
            from types import SimpleNamespace

            from lagrange_gen.runtime.constrained_run import project_state

            view = SimpleNamespace(eom=self.eom, n=self.n, name=self.eom.name)
            for b in range(B):
                x[:, b] = project_state(view, x[:, b], float(tt[0, 0]), W[:, 0, 0], WD[:, 0, 0], P[:, b], 1e-10, 1e-12)
        X[:, :, 0] = x
        Minv = self._mass_inverse(P)

        def F(j, k, xx):
            u, a = self._rhs(tt[k, j], xx, W[:, k, j], WD[:, k, j], WDD[:, k, j], P, Minv)
            return np.concatenate([u, a]) if nf else u

        with np.errstate(all="ignore"):
            for k in range(N - 1):
                h = dt[k] / sub
                for s in range(sub):
                    j0 = 2 * s
                    k1 = F(j0, k, x)
                    k2 = F(j0 + 1, k, x + 0.5 * h * k1)
                    k3 = F(j0 + 1, k, x + 0.5 * h * k2)
                    if s + 1 < sub:
                        k4 = F(j0 + 2, k, x + h * k3)
                    else:
                        k4 = self._end(trial, k + 1, x + h * k3, P, Minv)
                    x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
                X[:, :, k + 1] = x
                if not np.all(np.isfinite(x)) or np.abs(x).max() > 1e12:
                    X[:, :, k + 1:] = np.nan
                    break
        return X

    def _end(self, trial: TrialInputs, k: int, x, P, Minv):
        if trial.held():  # the step's last stage on the step's own segment (a zoh jump comes after it)
            w, wd, wdd = trial.ends(self.input_names)
            u, a = self._rhs(trial.t[k], x, w[:, k - 1], wd[:, k - 1], wdd[:, k - 1], P, Minv)
            return np.concatenate([u, a]) if len(self.f_idx) else u
        w, wd, wdd = trial.on_samples(self.input_names)
        u, a = self._rhs(trial.t[k], x, w[:, k], wd[:, k], wdd[:, k], P, Minv)
        return np.concatenate([u, a]) if len(self.f_idx) else u

    def _post(self, trial: TrialInputs, P: np.ndarray, X: np.ndarray) -> dict:
        """Outputs, rates, accelerations and element signals from states X (nx, B, N)."""
        w, wd, wdd = trial.on_samples(self.input_names)
        with np.errstate(all="ignore"):
            return self.evaluator.signals(trial.t, X, w[:, None, :], wd[:, None, :], wdd[:, None, :], P[:, :, None],
                                          self._mass_inverse(P))

    # ----------------------------------------------------------- public API
    def substeps(self, trial: TrialInputs, p: np.ndarray) -> int:
        """Number of RK4 sub-steps per sample interval for accuracy at parameters ``p``."""
        with np.errstate(all="ignore"):
            lam = self.max_rate(p)
        if not np.isfinite(lam):
            return 64  # an unknown rate: the former cap
        dt = float(np.max(np.diff(trial.t)))
        return int(max(1, np.ceil(lam * dt / 0.8)))

    def simulate_batch(self, trial: TrialInputs, P: np.ndarray, X0: np.ndarray, sub: int | None = None,
                       signals: bool = True) -> dict:
        """Simulate ``B`` parameter sets / initial states on one trial.

        Parameters
        ----------
        trial : TrialInputs
            Times and sampled inputs.
        P : ndarray, shape (n_params, B)
            Full parameter vectors (ordered as ``eom.params``), one column per run.
        X0 : ndarray, shape (nx, B)
            Initial states ``[q, q'_f]``.
        sub : int, optional
            RK4 sub-steps per sample (numpy back end); by default from the fastest mode.
        signals : bool
            Also the first run's states, rates and element signals (the compiled back end then
            evaluates them in numpy, which on a long record costs more than the runs); False:
            ``outputs`` only (what a residual needs).

        Returns
        -------
        dict
            ``outputs`` (n_out, B, N), ``q``, ``qd``, ``qdd`` (n, B', N), element ``d``, ``v``,
            ``force`` (n_el, B', N), with ``B' = B`` on the numpy back end and ``B' = 1`` (the
            first run only) on the compiled one. Runs that blew up hold NaN.

        A run whose delay parameters (:attr:`delays`) are not all zero is driven by the delayed
        inputs (:meth:`TrialInputs.delayed`: its grid holds the shifted sample times too) and its
        signals are returned at the record's times.
        """
        P = np.asarray(P, dtype=float)
        X0 = np.asarray(X0, dtype=float)
        if sub is None:
            sub = min(self.substeps(trial, P[:, 0]), MAX_SUBSTEPS)
        h = float(np.min(np.diff(trial.t))) / sub  # the compiled RK4 step: from the record's own grid
        names = list(self.delays)
        taus = P[[self.delays[n] for n in names]] if names else None
        if taus is None or not np.any(taus):
            return self._run(trial, P, X0, sub, h, signals)
        # runs with the same delays share one delayed trial (a Jacobian has two groups: with and
        # without the delay's step)
        groups: dict = {}
        for b in range(P.shape[1]):
            groups.setdefault(taus[:, b].tobytes(), []).append(b)
        parts = []
        for cols in groups.values():
            tv = taus[:, cols[0]]
            if np.any(tv):
                tr, idx = trial.delayed({n: float(v) for n, v in zip(names, tv) if v != 0.0})
                o = self._run(tr, P[:, cols], X0[:, cols], sub, h, signals)
                o = {k: v[..., idx] for k, v in o.items()}
            else:
                o = self._run(trial, P[:, cols], X0[:, cols], sub, h, signals)
            parts.append((cols, o))
        return self._merge(parts, P.shape[1])

    def _run(self, trial: TrialInputs, P: np.ndarray, X0: np.ndarray, sub: int, h: float,
             signals: bool = True) -> dict:
        if self.backend == "compiled":
            return self._simulate_compiled(trial, P, X0, sub, h, signals)
        X = self._simulate_numpy(trial, P, X0, sub)
        return self._post(trial, P, X)

    def _merge(self, parts: list, B: int) -> dict:
        """The outputs of runs done in column groups ``[(columns, out)]``, in column order (the first
        group holds column 0: the compiled back end's full signals of the first run come from it)."""
        out = {}
        for key, first in parts[0][1].items():
            if self.backend == "compiled" and key != "outputs":
                out[key] = first
                continue
            a = np.full((first.shape[0], B) + first.shape[2:], np.nan)
            for cols, o in parts:
                a[:, cols] = o[key]
            out[key] = a
        return out

    def _simulate_compiled(self, trial: TrialInputs, P: np.ndarray, X0: np.ndarray, sub: int,
                           h: float | None = None, signals: bool = True) -> dict:
        from lagrange_gen.runtime.simulate import simulate

        # fixed-step RK4 on the sample grid: deterministic, so finite differences are clean; the laws'
        # corners evaluated freely (events=False), as the numpy back end does: both back ends give one run,
        # and no switch costs a return to Python in the thousands of runs of a fit (issue 26)
        dt = float(np.min(np.diff(trial.t))) / sub if h is None else h

        B, N, n = P.shape[1], trial.t.size, self.n
        X = np.full((self.nx, 1, N), np.nan)
        Y = np.full((len(self.output_names), B, N), np.nan)
        # the full vector when the compiled module orders its parameters as the evaluator does (the
        # same values and checks as by name, without a dict per run)
        by_vector = tuple(self.param_names) == tuple(self.system.params)
        for b in range(B):
            params = np.array(P[:, b]) if by_vector else dict(zip(self.param_names, P[:, b]))
            try:
                r = simulate(self.system, trial.t, inputs=trial.inputs, params=params, y0=X0[:, b], method="rk4", dt=dt,
                             intersample={n: trial.mode(n) for n in self.input_names}, events=False, **self._project)
            except Exception:  # noqa: BLE001 - a failed run is a NaN run for the optimiser
                continue
            for i, name in enumerate(self.output_names):
                Y[i, b] = r.outputs[name]
            if b == 0:
                X[:n, 0] = r.q
                X[n:, 0] = np.asarray(r.qd)[self.f_idx]
        if not signals:
            return {"outputs": Y}
        # the compiled module's outputs for every run; the full signals (rates, element deflections)
        # of the first run only, which is all the callers use of them
        out = self._post(trial, P[:, :1], X)
        out["outputs"] = Y
        return out

    def equilibrium(self, trial: TrialInputs, p: np.ndarray) -> np.ndarray:
        """Static equilibrium state (q' = 0) under the first input samples, ``x0`` of length nx.

        :func:`lagrange_gen.runtime.linear.static_equilibrium` on the numpy evaluator; a model without a
        reachable equilibrium starts from rest at ``q = 0``.
        """
        w, _, _ = trial.on_samples(self.input_names)
        x = np.zeros(self.nx)
        try:
            x[:self.n] = static_equilibrium(self.evaluator, np.asarray(p, dtype=float), w[:, 0], t=float(trial.t[0]))
        except SimulationError:
            pass
        return x
