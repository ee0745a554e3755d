"""Output-error estimation of a model's free parameters from measured records.

The measured inputs drive the model; the free parameters (and, per record, the
initial state) are chosen to minimise the sum over records and channels of

    sum_k ((y_sim - y_meas) / std(y_meas))^2,

i.e. the total NRMSE squared.  Physically positive parameters are fitted as
``theta = theta0 * exp(z)`` (they cannot change sign); others linearly with a
scale.  :func:`scipy.optimize.least_squares` (trust region reflective) runs on
``z`` with a finite-difference Jacobian computed as one batched simulation per
record; it stops once neither the last step nor the Gauss-Newton step from the
current point changes the BIC by ``STOP_BIC`` (:func:`gain_below_noise`), not at
the rounding level its own tolerances wait for.  Standard errors come from the
Jacobian at the optimum, ``cov = s^2 (J^T J)^-1`` with ``s^2 = RSS / (N - p)``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import warnings

import numpy as np
from scipy.optimize import least_squares

from lagrange_gen.derivation.derive import derive
from lagrange_gen.common.errors import DataError, LagrangeGenError, ModelError
from lagrange_gen.definition.model import Model
from lagrange_gen.identify.data import Record
from lagrange_gen.identify.effects import KINDS, Candidate, Superset
from lagrange_gen.identify.sim import MAX_SUBSTEPS, Simulator, TrialInputs

__all__ = ["Setup", "FitResult", "fit"]

#: a declared positive parameter without declared bounds is fitted within this many decades of its
#: declared value
DECADES = 3.0
_FAIL = 10.0  # residual value (in measured-std units) standing in for a run that blew up
#: an effect's internal state starts within this fraction of its kind's start bound
#: (:meth:`~lagrange_gen.identify.effects.EffectKind.state_bound`)
STATE_MARGIN = 0.99
#: the optimiser stops once the last step lowered the BIC (``N ln(RSS/N)``, i.e. ``N dRSS/RSS``) by
#: less than this and the Gauss-Newton step from the current point would too: the remaining distance
#: to the optimum is then below ``sqrt(STOP_BIC)`` = 0.03 standard errors in every direction
STOP_BIC = 1e-3
#: ... unless a variable (or its Gauss-Newton step) is within this fraction (of ``max(1, |bound|)``)
#: of a bound: its approach to the bound (the ``at_bound`` flag) is left to the optimiser's own tolerances
BOUND_ZONE = 1e-2
#: the simulation work of one fit (RK4 sub-steps times samples times runs) is bounded by what its
#: evaluation budget costs at ``max(WORK_FACTOR * s_ref, WORK_MIN_SUBSTEPS)`` sub-steps per sample, with
#: ``s_ref`` the sub-steps of the declared model.  A trial that stiffens the equations beyond that (a
#: smoothed friction whose ``v0`` the optimiser drives towards zero at a site where nothing sticks asked
#: for 192 sub-steps on a half car at 200 Hz, and one polish of it ran for over an hour: issue 22, session
#: 9) stops on the budget, at its last accepted point, like a fit that used up its evaluations.  A fit
#: that stays within that many sub-steps is never stopped by it.
WORK_FACTOR = 4
WORK_MIN_SUBSTEPS = 16
#: a Jacobian column below this fraction of the largest is left out of that test: a quantity the outputs
#: do not see (an initial state of an unobserved coordinate) has a column of finite-difference rounding
#: noise (~1e-10 of the others), which "explains" a chi-square share of the noise by chance
FLOOR_COL = 1e-6


@dataclass
class Transform:
    """Map between a physical parameter and its optimisation variable ``z``."""

    kind: str  # 'log' | 'lin'
    ref: float
    scale: float = 1.0

    def value(self, z: float) -> float:
        """Physical value at ``z``."""
        return self.ref * float(np.exp(z)) if self.kind == "log" else self.ref + self.scale * z

    def z(self, value: float) -> float:
        """``z`` of a physical value."""
        if self.kind == "log":
            return float(np.log(max(value / self.ref, 1e-300)))
        return (value - self.ref) / self.scale

    def deriv(self, z: float) -> float:
        """d value / d z."""
        return self.value(z) if self.kind == "log" else self.scale


@dataclass
class Setup:
    """A model, its records and what is free: everything a fit needs.

    Attributes
    ----------
    model : Model
        The (possibly augmented) model.
    sim : Simulator
        Its simulator.
    records : list of Record
        The trials.
    channels : list of str
        Measured outputs (common to all records).
    free : list of str
        Names of the parameters to estimate.
    signs : dict
        ``{name: '+' or 'any'}`` for parameters added by effects.
    """

    model: Model
    sim: Simulator
    records: list
    channels: list
    free: list
    signs: dict = field(default_factory=dict)
    trials: list = field(default_factory=list)
    scales: dict = field(default_factory=dict)
    superset: Superset | None = None
    effects: list = field(default_factory=list)
    bounds: dict = field(default_factory=dict)

    @classmethod
    def create(cls, model: Model, records: list[Record], free: list[str], signs: dict | None = None,
               backend: str = "auto", superset: Superset | None = None, intersample: dict | None = None,
               eom=None) -> "Setup":
        """Derive (unless ``eom``, its derivation, is given), build the simulator and check the records.

        ``intersample`` (``{input: "zoh" | "foh" | "spline"}``) is how each input is reconstructed
        between its samples (:class:`~lagrange_gen.identify.sim.TrialInputs`).

        ``superset`` says that ``model`` is the declared model with every candidate effect
        attached, switched off (see :class:`~lagrange_gen.identify.effects.Superset`): the one
        model the search compiles.
        """
        if eom is None:
            try:
                eom = derive(model)
            except LagrangeGenError as exc:
                if superset is None:
                    raise
                raise type(exc)(f"model {model.name!r} with the candidate effects of fit attached: {exc}") from None
            except Exception as exc:  # noqa: BLE001 - a model that does not derive is bad input
                what = " with the candidate effects of fit attached" if superset is not None else ""
                raise ModelError(f"model {model.name!r}{what} does not derive: {type(exc).__name__}: {exc}") from None
        sim = Simulator(eom, backend=backend)
        if superset is not None:
            sim.delays = {n: sim.param_names.index(pn) for n, pn in superset.delay_params().items()
                          if pn in sim.param_names and n in sim.input_names}
        chans = records[0].channels
        for r in records[1:]:
            if r.channels != chans:
                raise DataError(f"records measure different channels: {r.path!r} has {', '.join(r.channels)}, "
                                f"{records[0].path!r} has {', '.join(chans)}")
        trials = [TrialInputs(r.t, r.inputs, dict(intersample or {})) for r in records]
        allm = {c: np.concatenate([r.measured[c] for r in records]) for c in chans}
        scales = {c: float(np.nanstd(allm[c])) for c in chans}  # multi-rate: over each channel's own samples
        return cls(model, sim, records, chans, list(free), dict(signs or {}), trials, scales, superset)

    def with_effect(self, cand: Candidate, bounds: dict | None = None) -> "Setup":
        """This setup with effect ``cand`` switched on and its non-fixed parameters free.

        The simulator (one compiled superset module) is shared; nothing is rebuilt.
        """
        if self.superset is None:
            raise ModelError("effects can only be switched on in a superset model")
        names = cand.param_names()
        fixed = set(cand.fixed_keys())
        new = [n for k, n in names.items() if k not in fixed]
        signs = dict(self.signs)
        signs.update({names[p.key]: p.sign for p in cand.spec.params})
        for k, n in names.items():
            if k.startswith("arm_"):
                signs[n] = "any"
        b = dict(self.bounds)
        b.update(bounds or {})
        return Setup(self.model, self.sim, self.records, self.channels, self.free + new, signs, self.trials,
                     self.scales, self.superset, self.effects + [cand], b)

    def without_effect(self, cand: Candidate) -> "Setup":
        """This setup with effect ``cand`` (one of :attr:`effects`) switched off again and its parameters fixed.

        The inverse of :meth:`with_effect`: its parameters leave :attr:`free`, :attr:`signs` and
        :attr:`bounds`, so a fit falls back on the superset's defaults for them (the effect off).
        """
        if not any(c is cand for c in self.effects):
            raise ModelError(f"{cand.kind} at {cand.site} is not switched on in this setup")
        names = set(cand.param_names().values())
        return Setup(self.model, self.sim, self.records, self.channels, [n for n in self.free if n not in names],
                     {k: v for k, v in self.signs.items() if k not in names}, self.trials, self.scales,
                     self.superset, [c for c in self.effects if c is not cand],
                     {k: v for k, v in self.bounds.items() if k not in names})

    def estimated_states(self) -> np.ndarray:
        """Indices of the state vector whose initial value the fit estimates.

        Every state of the model, except those of the superset's switched-off effects (a flexible
        mode's coordinate, a hysteresis variable at an element where no effect is on): they do not
        change the outputs, so their initial values are no estimates, and leaving them out keeps
        the batch of the Jacobian (one simulation column per estimated quantity) to the live ones.
        """
        sim = self.sim
        if self.superset is None:
            return np.arange(sim.nx)
        active = {(c.kind, s) for c in self.effects for s in c.sites}
        off = {n for n, owner in self.superset.state_coords().items() if owner not in active}
        if not off:
            return np.arange(sim.nx)
        keep = [j for j, n in enumerate(sim.coord_names) if n not in off]
        keep += [sim.n + i for i, j in enumerate(sim.f_idx) if sim.coord_names[j] not in off]
        return np.array(keep, dtype=int)

    def neutral_states(self, est: np.ndarray) -> list[tuple[int, int, bool]]:
        """``(state index, element signal index, parallel)`` of the element kinds' internal states not in ``est``.

        Such a state (of an effect switched off) is given the start at which its force is zero in each
        record, so that a refit switching the effect on from this fit starts without a spurious initial
        force: its element's deflection at the record's start where the loop is carved out of the
        element's stiffness (``a (s - d)``), zero where it acts in parallel with the spring (``a s``,
        ``parallel`` true: :func:`~lagrange_gen.identify.effects.base.loop_law`).
        """
        sup = self.superset
        if sup is None:
            return []
        sim, live = self.sim, set(int(i) for i in est)
        out = []
        for n, (kind, site) in sup.state_coords().items():
            if KINDS[kind].acts != "element" or n not in sim.coord_names:
                continue
            j = sim.coord_names.index(n)
            el = f"{sup.prefix}_{site}"
            if j not in live and el in sim.element_names:
                out.append((j, sim.element_names.index(el), site in sup.parallel))
        return out

    def state_limits(self, vals: dict) -> list[tuple[int, float]]:
        """``(state index, bound)`` of the switched-on effects' internal states with a finite start bound.

        The bound is the kind's :meth:`~.effects.EffectKind.state_bound` at the effect's values in
        ``vals`` (by model parameter name; the candidate's start values otherwise).
        """
        sup, sim = self.superset, self.sim
        if sup is None:
            return []
        out = []
        for c in self.effects:
            if not c.spec.states or c.spec.acts != "element":
                continue
            names = c.param_names()
            kv = {**c.init, **{k: vals[n] for k, n in names.items() if n in vals}}
            b = float(c.spec.state_bound(c, kv))
            if not np.isfinite(b):
                continue
            for site in c.sites:
                for i in range(c.spec.states):
                    n = f"{sup.prefix}_{c.spec.short}_{site}_s{i}"
                    if n in sim.coord_names:
                        out.append((sim.coord_names.index(n), b))
        return out

    def param_values(self, vals: dict) -> dict:
        """All model parameter values: defaults, then ``vals`` (free names), then the active effects."""
        d = dict(zip(self.sim.param_names, self.sim.eom.parameter_vector()))
        d.update({n: v for n, v in vals.items() if n in d})
        for c in self.effects:
            names = c.param_names()
            kv = {k: vals[n] for k, n in names.items() if n in vals}
            kv = {**c.init, **kv}
            d.update(self.superset.expand(c, kv))
        return d

    def vector(self, vals: dict) -> np.ndarray:
        """Full parameter vector (ordered as the EOM) for free values ``vals``."""
        return self.full_params(self.param_values(vals))

    @property
    def n_samples(self) -> int:
        """Total samples over the records."""
        return int(sum(r.t.size for r in self.records))

    def full_params(self, values: dict) -> np.ndarray:
        """Full parameter vector (ordered as the EOM) with ``values`` by name."""
        return np.array(self.sim.eom.parameter_vector(values, check=False), dtype=float)

    def residual(self, k: int, out: dict, b: int | slice = 0) -> np.ndarray:
        """Weighted residual (sim - meas)/std of record ``k`` for batch member(s) ``b``."""
        rec = self.records[k]
        idx = [self.sim.output_names.index(c) for c in self.channels]
        ys = out["outputs"][idx][:, b]
        meas = np.stack([rec.measured[c] for c in self.channels])
        sc = np.array([self.scales[c] for c in self.channels])
        gaps = ~np.isfinite(meas)  # multi-rate: a channel without a sample at a time adds nothing there
        meas = np.where(gaps, 0.0, meas)
        if ys.ndim == 3:
            r = (ys - meas[:, None, :]) / sc[:, None, None]
            r = np.where(gaps[:, None, :], 0.0, r)
            r = np.moveaxis(r, 1, 0).reshape(ys.shape[1], -1)
        else:
            r = np.where(gaps, 0.0, (ys - meas) / sc[:, None]).reshape(-1)
        r = np.where(np.isfinite(r), r, _FAIL)
        return r


@dataclass
class FitResult:
    """The outcome of :func:`fit`.

    Attributes
    ----------
    values : dict
        Fitted free parameters (SI) by name.
    se : dict
        Their standard errors.
    params : dict
        All parameter values by name (defaults for the fixed ones).
    nrmse : dict
        Per-channel NRMSE over all records.
    nrmse_total : float
        RMS of the channels' NRMSE.
    residual : ndarray
        Weighted residual vector (all records, channels, samples).
    jac : ndarray
        Its Jacobian with respect to ``z`` (free parameters then initial states).
    sims : list of dict
        The simulation of each record at the optimum (see ``Simulator.simulate_batch``).
    x0 : list of ndarray
        Initial state of each record.
    n_params : int
        Number of estimated quantities (parameters + initial states).
    unidentifiable : list of str
        Free parameters the outputs do not determine (their column of the Jacobian is zero, or
        lies in its null space): their standard error is ``inf``.
    at_bound : dict
        ``{name: (side, bound)}`` of the free parameters that ended at a bound of the fit.
    """

    values: dict
    se: dict
    params: dict
    nrmse: dict
    nrmse_total: float
    residual: np.ndarray
    jac: np.ndarray
    sims: list
    x0: list
    n_params: int
    n_theta: int
    nfev: int = 0
    message: str = ""
    status: int = 1
    unidentifiable: list = field(default_factory=list)
    at_bound: dict = field(default_factory=dict)

    @property
    def converged(self) -> bool:
        """False when the optimiser stopped on its evaluation budget."""
        return self.status != 0

    @property
    def diverged(self) -> bool:
        """Whether a simulation of the fit blew up: some residual is the stand-in of a diverged run."""
        return bool(np.any(self.residual == _FAIL))

    @property
    def rss(self) -> float:
        """Sum of squared weighted residuals."""
        return float(self.residual @ self.residual)

    def bic(self) -> float:
        """Bayesian information criterion ``N ln(RSS/N) + k ln N``."""
        n = self.residual.size
        return float(n * np.log(max(self.rss, 1e-300) / n) + self.n_params * np.log(n))



class _OverBudget(Exception):
    """Raised by the Jacobian callback of :func:`fit` when the simulation work is spent (stop at ``z``)."""

    def __init__(self, z: np.ndarray):
        super().__init__("over budget")
        self.z = np.array(z, dtype=float)


def reference_substeps(setup: Setup) -> int:
    """RK4 sub-steps per sample interval of the declared model (the defaults), the most over the trials.

    The declared model is ``setup``'s simulator at its default parameters: for a superset, every
    candidate effect switched off.
    """
    sim = setup.sim
    key = tuple(float(np.max(np.diff(trial.t))) if trial.t.size > 1 else 0.0 for trial in setup.trials)
    memo = sim.__dict__.setdefault("_reference_substeps", {})  # one simulator serves every fit of a search
    if key not in memo:
        p = np.asarray(sim.eom.parameter_vector(), dtype=float)
        memo[key] = max([min(sim.substeps(trial, p), MAX_SUBSTEPS) for trial in setup.trials] + [1])
    return memo[key]


class _Converged(Exception):
    """Raised by the Jacobian callback of :func:`fit` to stop the optimiser at ``z`` (see :func:`gain_below_noise`)."""

    def __init__(self, z: np.ndarray):
        super().__init__("converged")
        self.z = np.array(z, dtype=float)


def gain_below_noise(r: np.ndarray, J: np.ndarray, z: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                     prev_cost: float | None, stop_bic: float = STOP_BIC, zone: float = BOUND_ZONE) -> bool:
    """Whether a fit at ``z`` (residual ``r``, Jacobian ``J``) is converged to within the noise.

    In BIC units (``N ln(RSS/N)`` changes by ``N dC / C`` when the cost ``C = r^T r / 2`` changes by
    ``dC``; ``N = r.size``) both must hold:

    - the step that led here (from the accepted point of cost ``prev_cost``) lowered it by less
      than ``stop_bic``;
    - the Gauss-Newton step ``p = -(J^T J)^+ J^T r`` from here would lower it by less than
      ``stop_bic``: ``dC = (J^T r)^T (J^T J)^+ (J^T r) / 2`` on the column-scaled Jacobian, its
      columns below ``FLOOR_COL`` of the largest and its directions below ``1e-12`` of the largest
      eigenvalue left out;

    and neither ``z`` nor ``z + p`` is within ``zone * max(1, |bound|)`` of a finite bound (there the
    optimiser's own tolerances decide how close the bound is approached).  scipy's trust-region
    ``ftol`` test also needs the step's actual/predicted ratio above 0.25, which the
    finite-difference Jacobian's errors deny near the optimum: measured on a half car, its fits
    went on for 10-20 evaluations at cost changes of ``1e-13``.
    """
    cost = 0.5 * float(r @ r)
    n = r.size
    if prev_cost is None or not (np.isfinite(cost) and cost > 0 and n and np.all(np.isfinite(J))):
        return False
    if not (n * (prev_cost - cost) / cost < stop_bic):
        return False
    d = np.linalg.norm(J, axis=0)
    live = d > FLOOR_COL * max(float(d.max()), 1e-300)  # a column at the differences' rounding level is no direction
    if not np.any(live):
        return False
    Jl = J[:, live] / d[live]
    g = Jl.T @ r
    w, V = np.linalg.eigh(Jl.T @ Jl)
    keep = w > 1e-12 * max(float(w[-1]), 1e-300)
    c = V[:, keep].T @ g
    dec = 0.5 * float(np.sum(c * c / w[keep]))
    if not (n * dec / cost < stop_bic):
        return False
    p = np.zeros(z.size)
    p[live] = -(V[:, keep] @ (c / w[keep])) / d[live]
    for x in (z, z + p):
        for edge, dist in ((lo, x - lo), (hi, hi - x)):
            fin = np.isfinite(edge)
            if np.any(dist[fin] < zone * np.maximum(1.0, np.abs(edge[fin]))):
                return False
    return True


def _transforms(setup: Setup, start: dict) -> list[Transform]:
    info = setup.model.parameter_info
    out = []
    for name in setup.free:
        v = float(start[name])
        sign = setup.signs.get(name)
        bounds = info[name].bounds if name in info else None
        positive = (sign == "+") or (sign is None and v > 0 and (bounds is None or bounds[0] >= 0))
        if positive and v > 0:
            out.append(Transform("log", v))
        else:
            out.append(Transform("lin", v, max(abs(v), 1.0)))
    return out


def fit(setup: Setup, start: dict | None = None, estimate_x0: bool = True, max_nfev: int = 40,
        x0_start: list | None = None) -> FitResult:
    """Estimate ``setup.free`` (and the initial states) by output-error least squares.

    Parameters
    ----------
    setup : Setup
        Model, simulator, records and free parameters.
    start : dict, optional
        Starting values by name (defaults: the model's).
    estimate_x0 : bool
        Estimate each record's initial state (its live part, :meth:`Setup.estimated_states`);
        otherwise start from the static equilibrium under the first input samples.
    max_nfev : int
        Function evaluation budget of the optimiser.
    x0_start : list of ndarray, optional
        Initial states to start from (one per record).
    """
    sim = setup.sim
    defaults = {p.name: v for p, v in zip(sim.eom.params, sim.eom.parameter_vector())}
    for c in setup.effects:
        defaults.update({n: c.init.get(k, 0.0) for k, n in c.param_names().items()})
    names = {p.name for p in sim.eom.params}
    sim.eom.parameter_vector({k: v for k, v in (start or {}).items() if k in names})  # the rules of the defaults
    start = {**defaults, **(start or {})}
    tr = _transforms(setup, start)
    nth = len(tr)
    p0 = setup.vector(start)
    if x0_start is None:
        x0_start = [sim.equilibrium(trial, p0) for trial in setup.trials]
    xsc = []
    est = setup.estimated_states() if estimate_x0 else np.zeros(0, dtype=int)
    nx = int(est.size)  # initial states estimated per record
    x0_start = [np.array(x, dtype=float) for x in x0_start]
    for j, b in setup.state_limits(start):  # an internal state started where its law runs away: at its bound
        for x in x0_start:
            if abs(x[j]) > STATE_MARGIN * b:
                x[j] = np.sign(x[j]) * STATE_MARGIN * b
    neutral = setup.neutral_states(est)
    if estimate_x0:
        for k, trial in enumerate(setup.trials):
            o = sim.simulate_batch(trial, p0[:, None], x0_start[k][:, None])
            st = np.concatenate([o["q"][:, 0], o["qd"][sim.f_idx, 0]])
            with warnings.catch_warnings():  # a row that is all NaN (a diverged start) falls back below
                warnings.simplefilter("ignore", RuntimeWarning)
                s = np.nanstd(st, axis=1)
            s = np.where(np.isfinite(s) & (s > 0), s, 1e-6)
            xsc.append(s[est])
    nt = len(setup.trials)

    def unpack(z):
        vals = {n: t.value(zz) for n, t, zz in zip(setup.free, tr, z[:nth])}
        p = setup.vector({**start, **vals})
        x0s = []
        for k in range(nt):
            x = np.array(x0_start[k], dtype=float)
            if nx:
                x[est] += xsc[k] * z[nth + k * nx: nth + (k + 1) * nx]
            x0s.append(x)
        return vals, p, x0s

    cache: dict = {}
    work = [0.0]  # RK4 sub-steps x samples x runs simulated so far
    h = 1e-6
    offsets = np.cumsum([0] + [len(setup.channels) * rec.t.size for rec in setup.records])  # records in r

    def run(z, with_jac, full=False):
        # full: the runs' states and signals too (the optimiser's calls need the residual only)
        zb = z.tobytes()
        for key in ((zb, with_jac, full), (zb, True, full), (zb, with_jac, True), (zb, True, True)):
            if key in cache:
                return cache[key]
        key = (zb, with_jac, full)
        if with_jac and full and (zb, True, False) in cache:
            # the optimiser's last Jacobian is at this point: only the base runs' signals are missing
            res0, jac0, _ = cache[(zb, True, False)]
            out = (res0, jac0, run(z, False, True)[2])
            cache[key] = out
            return out
        _, p, x0s = unpack(z)
        # the optimiser asks for the Jacobian where it has just evaluated the residual: that run is
        # the base of the differences (the compiled back end runs each column on its own, so the
        # base is the same run; the sub-steps are those of the base parameters either way)
        known = cache.get((zb, False, False)) if with_jac and not full else None
        res, jac, sims = [], [], []
        for k, trial in enumerate(setup.trials):
            cols = list(range(nth)) + ([nth + k * nx + j for j in range(nx)] if with_jac else [])
            if not with_jac:
                cols = []
            first = 0 if known is None else 1
            P = np.repeat(p[:, None], 1 + len(cols) - first, axis=1)
            X = np.repeat(x0s[k][:, None], 1 + len(cols) - first, axis=1)
            for b, c in enumerate(cols, start=1 - first):
                zz = z.copy()
                zz[c] += h
                _, pp, xx = unpack(zz)
                P[:, b] = pp
                X[:, b] = xx[k]
            sub = min(sim.substeps(trial, p), MAX_SUBSTEPS)  # of the base parameters (column 0 when it is run)
            work[0] += float(trial.t.size) * sub * P.shape[1]
            if known is None:
                o = sim.simulate_batch(trial, P, X, sub=sub, signals=full)
                R = setup.residual(k, o, slice(None))
                sims.append({key2: val[:, 0] for key2, val in o.items()})
            else:
                o = sim.simulate_batch(trial, P, X, sub=sub, signals=False)
                R = np.vstack([known[0][offsets[k]:offsets[k + 1]][None, :], setup.residual(k, o, slice(None))])
                sims.append(known[2][k])
            res.append(R[0])
            if with_jac:
                Jk = np.zeros((R.shape[1], z.size))
                D = (R[1:] - R[0][None, :]) / h
                for b, c in enumerate(cols):
                    Jk[:, c] = D[b]
                jac.append(Jk)
        out = (np.concatenate(res), np.vstack(jac) if with_jac else None, sims)
        if len(cache) > 4:
            cache.clear()
        cache[key] = out
        return out

    z0 = np.zeros(nth + nt * nx)
    lo, hi = _z_bounds(setup, tr, z0.size)

    batch_cheap = sim.backend == "numpy"
    budget_sub = max(WORK_FACTOR * reference_substeps(setup), WORK_MIN_SUBSTEPS)
    budget = float(max_nfev) * (1 + z0.size) * setup.n_samples * budget_sub

    nfev = [0]

    def fun(z):
        nfev[0] += 1
        return run(z, batch_cheap)[0]

    accepted: list = []  # cost at each point the optimiser accepted (it asks for the Jacobian there)

    def jac(z):
        r_, J_, _ = run(z, True)
        prev = accepted[-1] if accepted else None
        accepted.append(0.5 * float(r_ @ r_))
        if gain_below_noise(r_, J_, z, lo, hi, prev, STOP_BIC):
            raise _Converged(z)  # the optimiser's own tolerances would go on to the rounding level
        if work[0] > budget:
            raise _OverBudget(z)  # an accepted point: the lowest cost so far
        return J_

    with np.errstate(all="ignore"):
        try:
            sol = least_squares(fun, z0, jac=jac, bounds=(lo, hi), method="trf", x_scale=1.0,
                                max_nfev=max_nfev, ftol=1e-10, xtol=1e-10, gtol=1e-10)
            z, n_ev, message, status = sol.x, int(sol.nfev), str(sol.message), int(sol.status)
        except _Converged as stop:
            z, n_ev, status = stop.z, nfev[0], 2
            message = (f"the last step and the Gauss-Newton step change the BIC by less than {STOP_BIC:g} "
                       f"(cost changes below {STOP_BIC:g} x cost / N), no variable near a bound")
        except _OverBudget as stop:
            z, n_ev, status = stop.z, nfev[0], 0
            message = (f"the simulation budget is spent ({max_nfev} evaluations at {budget_sub} RK4 sub-steps per "
                       f"sample; the last ones needed {min(sim.substeps(setup.trials[0], unpack(stop.z)[1]), MAX_SUBSTEPS)})")
    r, J, sims = run(z, True, True)
    vals, p, x0s = unpack(z)
    norms = np.linalg.norm(J, axis=0)
    unseen = (norms == 0) | ((np.arange(z.size) >= nth) & (norms <= FLOOR_COL * max(float(norms.max(initial=0.0)), 1e-300)))
    dead = np.flatnonzero(unseen)
    if dead.size:
        # a parameter (or initial state, e.g. of an effect's coordinate switched off) that does not
        # change the outputs at all keeps its start (the optimiser's scaling may have moved it where
        # nothing pulls): its value is no estimate.  So does an initial state whose column is at the
        # differences' rounding level (a bogie's pitch under accelerometers at the bogie centres):
        # the optimiser moved it chasing rounding noise, and the screen would score the candidates
        # that couple it to the outputs from wherever it drifted (issue 22, session 7: the truth at
        # `prim1` of `clearance_05` scored 0.05-0.07 from the drifted pitch, 0.41-0.45 from its start)
        moved = np.flatnonzero(z[dead] != 0.0)
        z = z.copy()
        z[dead] = 0.0
        vals, p, x0s = unpack(z)
        if moved.size and np.any(np.arange(z.size)[dead][moved] >= nth):
            r, _, sims = run(z, False, True)  # the states and signals from the start the states keep
    for k in range(nt):  # a switched-off hysteresis state starts where its force is zero (no output change)
        for j, el, parallel in neutral:
            d0 = 0.0 if parallel else float(sims[k]["d"][el][0]) if "d" in sims[k] else float("nan")
            if np.isfinite(d0):
                x0s[k][j] = d0
    se, unident = _standard_errors(setup.free, tr, z, r, J)
    nr, tot = _nrmse(setup, r)
    allp = dict(zip(sim.param_names, p.tolist()))
    at_bound = {}
    for i, n in enumerate(setup.free):
        for side, edge in (("lower", lo[i]), ("upper", hi[i])):
            if np.isfinite(edge) and abs(edge) > 1e-9 and abs(z[i] - edge) <= 1e-6 * max(1.0, abs(edge)):
                at_bound[n] = (side, tr[i].value(edge))
    return FitResult(vals, se, allp, nr, tot, r, J, sims, x0s, z.size, nth, n_ev, message, status, unident,
                     at_bound)


def _z_bounds(setup: Setup, tr: list[Transform], size: int) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the optimisation variables: declared or search bounds, else DECADES around the declared value."""
    lo = np.full(size, -np.inf)
    hi = np.full(size, np.inf)
    info = setup.model.parameter_info
    for i, (n, t) in enumerate(zip(setup.free, tr)):
        b = setup.bounds.get(n) or (info[n].bounds if n in info else None)
        if b is None and t.kind == "log" and n in info and float(info[n].value) > 0:
            # a declared positive parameter stays within DECADES of its declared value: a missing
            # effect can otherwise drive it to ~0 (a stiffness standing in for friction), from
            # where the log-parameterised refit with the effect cannot come back
            dv = float(info[n].value)
            b = (dv * 10.0 ** -DECADES, dv * 10.0 ** DECADES)
        if b is not None:
            if t.kind == "log":
                lo[i] = np.log(b[0] / t.ref) if b[0] > 0 else -np.inf
                hi[i] = np.log(b[1] / t.ref) if np.isfinite(b[1]) and b[1] > 0 else np.inf
            else:
                lo[i], hi[i] = t.z(b[0]), t.z(b[1])
    return np.minimum(lo, -1e-12), np.maximum(hi, 1e-12)


#: a free parameter whose normalised Jacobian direction has a singular value below this fraction of
#: the largest one (or whose column is zero) is not determined by the outputs
NULL_TOL = 1e-8


def _standard_errors(free: list, tr: list[Transform], z: np.ndarray, r: np.ndarray,
                     J: np.ndarray) -> tuple[dict, list]:
    """Standard errors ``s^2 (J^T J)^-1`` of the free parameters, and those the outputs do not determine.

    A parameter whose Jacobian column is zero, or that takes part in a null direction of the
    (column-normalised) Jacobian, is unidentifiable: its standard error is ``inf``, not the 0
    that the pseudo-inverse would give.
    """
    nth = len(free)
    dof = max(r.size - z.size, 1)
    s2 = float(r @ r) / dof
    norms = np.linalg.norm(J, axis=0)
    big = float(norms.max()) if norms.size else 0.0
    dead = norms <= 1e-12 * max(big, 1e-300)
    unident = {free[i] for i in range(nth) if dead[i]}
    live = np.flatnonzero(~dead)
    if live.size:
        Jn = J[:, live] / norms[live]
        _, sv, Vt = np.linalg.svd(Jn, full_matrices=False)
        for k in np.flatnonzero(sv < NULL_TOL * sv[0]):
            for j, col in enumerate(live):
                if col < nth and abs(Vt[k, j]) > 0.1:
                    unident.add(free[col])
    se = {}
    try:
        cov = s2 * np.linalg.pinv(J.T @ J)
        for i, n in enumerate(free):
            se[n] = float(np.sqrt(max(cov[i, i], 0.0)) * abs(tr[i].deriv(z[i])))
    except np.linalg.LinAlgError:
        se = {n: float("nan") for n in free}
    for n in unident:
        se[n] = float("inf")
    return se, [n for n in free if n in unident]


def _nrmse(setup: Setup, r: np.ndarray) -> tuple[dict, float]:
    """Per-channel NRMSE over all records of weighted residual ``r``, and their RMS."""
    nch = len(setup.channels)
    per: dict = {c: [] for c in setup.channels}
    off = 0
    for rec in setup.records:
        N = rec.t.size
        blk = r[off: off + nch * N].reshape(nch, N)
        off += nch * N
        for i, c in enumerate(setup.channels):
            per[c].append(blk[i][np.isfinite(rec.measured[c])])  # multi-rate: the channel's own samples
    nr = {c: float(np.sqrt(np.mean(np.concatenate(per[c]) ** 2))) for c in setup.channels}
    return nr, float(np.sqrt(np.mean(np.array(list(nr.values())) ** 2)))
