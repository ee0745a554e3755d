"""Seed 002 on the finite-element rail: wheel flat, sleeper count, PID gains per actuator by a genetic algorithm.

Run::

    python examples/vehicle_track_fe_run.py flat      [--speeds 10 20 30]
    python examples/vehicle_track_fe_run.py sleepers  [--counts 20 30 40 50] [--rail fe|modal]
    python examples/vehicle_track_fe_run.py ga        [--generations 100] [--workers 2] [--speeds 10 20 30 40]

Each prints one JSON document (``--out FILE`` writes it too).  The model is
``examples/vehicle_track_talebitooti.py`` with ``rail="fe"``: the paper's NJ = 44 nodes (43
Hermite cubic elements of 0.572 m) on N = 40 sleepers at 0.6 m (the sleepers fall between nodes
and are interpolated on their elements).

* ``flat``: the 50 mm wheel flat of ``vehicle_track_run.py flat`` (moving Hertz contacts, one
  contact element per rail element, the element switch a located event), on the FE rail.
* ``sleepers``: car-body displacement and acceleration against the number of sleepers (rail
  (N + 1) a long, nodes at the same spacing): the static car-body displacement under gravity
  (the track's share of it), and the RMS car-body displacement and acceleration over 4 s of the
  FRA class-4 random profile at 20 m/s (the moving-irregularity model, bilateral linearised
  Hertz: linear time-invariant, ``scipy.signal.lsim``).
* ``ga``: the two PID actuators with gains of their own (``per_actuator=True``), tuned by a
  genetic algorithm with the paper's Table 1 settings: 3 variables per actuator, population 20,
  100 generations, crossover fraction 0.8 for u1 and 0.4 for u2.  Cost: RMS car-body
  acceleration under the 12 m harmonic irregularity at 10 m/s, relative to the passive vehicle:
  by default its steady state (``--evaluator steady``, a complex solve per individual, the gains
  entering the linear model linearly), or the 4 s time-domain run over 1-4 s with each
  generation's population spread by ``lg.sweep`` on a local Dask cluster (``--evaluator sweep``;
  about 3 s per evaluation on the shared machine).  Then the time-domain reduction at every speed
  under the harmonic and the random input.

ASSUMED (the paper's GA description is garbled; the reading): the two actuators are tuned one
after the other, u1 first with u2 passive (crossover 0.8), then u2 with u1 at its tuned gains
(crossover 0.4); the GA is MATLAB-like: one elite, tournament selection of size 2, scattered
crossover, Gaussian mutation shrinking linearly to zero over the generations, bounds as
``vehicle_track_run.GAIN_BOUNDS``.
"""
from __future__ import annotations

import os

# one BLAS thread: the GA's thousands of 274 x 274 eigenvalue problems are ten times slower with
# a multithreaded BLAS on a shared machine (set before numpy is imported; an explicit setting wins)
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse
import importlib.util
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import lagrange_gen as lg

HERE = Path(__file__).resolve().parent


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, HERE / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


RUN = _load("vehicle_track_run")
VT = RUN.VT
_BUILT: dict = {}


def built(**kw):
    """(model, eom, system) of ``VT.build_model(**kw)`` (once per process; cached on disk)."""
    key = tuple(sorted(kw.items()))
    if key not in _BUILT:
        model = VT.build_model(**kw)
        eom = lg.derive(model)
        _BUILT[key] = (model, eom, lg.build(eom, jacobian=False))
    return _BUILT[key]


def equilibrium(system) -> np.ndarray:
    """The static equilibrium under gravity (integrators frozen, ``pid_on = 0``), started 1 mm inside the contacts."""
    from lagrange_gen.runtime.simulate import static_equilibrium

    q0 = np.array([1e-3 if n.startswith(("Z_", "zs_")) else 0.0 for n in system.coordinates])
    p = {"pid_on": 0.0} if "pid_on" in system.params else {}
    if "V" in system.params:
        p["V"] = 0.0
    return static_equilibrium(system, params=p, q0=q0)


class LTIRun:
    """The linear time-invariant response of a moving-irregularity model about its equilibrium.

    Picklable (plain arrays): ``lg.sweep`` ships it to the Dask workers as the ``run`` callable,
    ``run(system, params, seed) -> {"cost": ...}``, the RMS car-body acceleration over
    ``t >= t_settle`` relative to ``passive``.
    """

    def __init__(self, system, irregularity: str, speed: float, t_end: float = 4.0, dt: float = 4e-3,
                 t_settle: float = 1.0, base: dict | None = None) -> None:
        self.t = np.arange(0.0, t_end + 0.5 * dt, dt)
        self.mask = self.t >= t_settle
        qe = equilibrium(system)
        self.names = list(system.coordinates)
        self.n, self.nx = system.n, system.nx
        self.xe = np.concatenate([qe, np.zeros(system.nx - system.n)])
        self.qe = qe
        ic, it = self.names.index("Z_c"), self.names.index("theta_c")
        l1 = VT.VEHICLE["l1"]
        self.base = dict(base or {})
        if "zref1" in system.params:
            self.base.update(zref1=qe[ic] - l1 * qe[it], zref2=qe[ic] + l1 * qe[it])
        if "V" in system.params:
            self.base["V"] = 0.0
        w = (RUN.harmonic_inputs(self.t, speed) if irregularity == "harmonic" else RUN.irregularity_inputs(self.t, speed))
        ins = list(system.inputs)
        W = np.column_stack([w[k] for k in ins])
        self.U = np.hstack([W, np.gradient(W, self.t, axis=0)])
        self.passive = 1.0

    def response(self, system, params: dict) -> dict:
        """``{"Z_c": ..., "acc_body": ...}`` (m, m/s^2) about the equilibrium for the parameters ``params``."""
        from scipy.signal import lsim

        from lagrange_gen.runtime.evaluators.compiled import CompiledEvaluator
        from lagrange_gen.runtime.linear import state_space

        ev = CompiledEvaluator(system)
        ss = state_space(ev, system.param_vector(dict(self.base, **params)), x=self.xe)
        A, B = ss["A"], np.hstack([ss["B0"], ss["B1"]])
        iz = self.names.index("Z_c")
        iv = self.n + ev.full_index.index(iz)
        C = np.zeros((2, A.shape[0]))
        C[0, iz] = 1.0
        C[1] = A[iv]
        D = np.vstack([np.zeros(B.shape[1]), B[iv]])
        _, y, _ = lsim((A, B, C, D), self.U, self.t, interp=True)
        if not np.all(np.isfinite(y)) or np.abs(y).max() > 1e6:
            raise lg.LagrangeGenError("run diverged")
        return {"Z_c": y[:, 0], "acc_body": y[:, 1]}

    def rms(self, y) -> float:
        return float(np.sqrt(np.mean(y[self.mask] ** 2)))

    def __call__(self, system, params, seed) -> dict:
        try:
            a = self.rms(self.response(system, params)["acc_body"])
        except (lg.LagrangeGenError, np.linalg.LinAlgError, ValueError):
            return {"cost": 10.0}
        return {"cost": a / self.passive if math.isfinite(a) else 10.0}


class SteadyHarmonicCost:
    """The GA's fast cost: the steady-state RMS car-body acceleration under the harmonic input, relative to passive.

    Once faded in, ``harmonic_inputs`` is the single frequency ``omega = 2 pi V / lambda`` with
    the phasor ``a exp(2 pi i x_i / lambda)`` under wheel ``i``; the steady response is
    ``x = (i omega I - A)^-1 sum_i (B0_i + i omega B1_i) u_i`` and the acceleration
    ``A_v x + B_v u``.  The gains enter the equations linearly, so ``A(g) = A_0 + sum_k g_k (A_k - A_0)``
    with ``A_k`` the matrix at unit gain ``k``: ``state_space`` runs once per gain, then one
    evaluation is a complex linear solve.
    """

    def __init__(self, system, run: LTIRun, speed, gain_names: list,
                 wavelength: float = RUN.COSINE_DIP["wavelength"], amplitude: float = 0.5 * RUN.COSINE_DIP["depth"]) -> None:
        from lagrange_gen.runtime.evaluators.compiled import CompiledEvaluator
        from lagrange_gen.runtime.linear import state_space

        ev = CompiledEvaluator(system)
        base = dict(run.base, **{g: 0.0 for g in gain_names})
        ss0 = state_space(ev, system.param_vector(base), x=run.xe)
        self.A0 = ss0["A"]
        self.dA = {}
        for g in gain_names:
            Ag = state_space(ev, system.param_vector(dict(base, **{g: 1.0})), x=run.xe)["A"]
            self.dA[g] = Ag - self.A0
        speeds = np.atleast_1d(np.asarray(speed, dtype=float))
        self.omegas = 2 * math.pi * speeds / wavelength
        ins = list(system.inputs)
        u = np.array([amplitude * np.exp(2j * math.pi * VT.WHEEL_X[i] / wavelength) for i in range(4)])
        cols = [ins.index(f"r{i + 1}") for i in range(4)]
        self.bs = [(ss0["B0"][:, cols] + 1j * w * ss0["B1"][:, cols]) @ u for w in self.omegas]
        self.iv = system.n + ev.full_index.index(run.names.index("Z_c"))
        self.passive = np.ones(len(self.omegas))
        self.passive = self.rms({})
        self.evaluations = 0

    def rms(self, gains: dict) -> np.ndarray:
        """Steady RMS car-body acceleration (m/s^2) at each speed with the gains ``gains`` (the others zero)."""
        A = self.A0 + sum(v * self.dA[k] for k, v in gains.items())
        out = []
        for w, b in zip(self.omegas, self.bs):
            x = np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, b)
            out.append(abs(A[self.iv] @ x + b[self.iv]) / math.sqrt(2.0))
        return np.array(out)

    def stable(self, gains: dict) -> bool:
        A = self.A0 + sum(v * self.dA[k] for k, v in gains.items())
        return bool(np.linalg.eigvals(A).real.max() < 1e-9)

    def __call__(self, gains: dict) -> float:
        self.evaluations += 1
        if not self.stable(gains):
            return 10.0
        return float(np.mean(self.rms(gains) / self.passive))


# --------------------------------------------------------------------------- genetic algorithm
def genetic_algorithm(evaluate, bounds, population: int = 20, generations: int = 100, crossover: float = 0.8,
                      elite: int = 1, seed: int = 0, progress: bool = False) -> dict:
    """Minimise ``evaluate(X) -> costs`` (a whole population at once) over the box ``bounds``.

    Each generation keeps ``elite`` best, makes ``round(crossover (P - elite))`` children by
    scattered crossover of two tournament winners and the rest by Gaussian mutation of one
    (standard deviation ``(1 - g / G)`` times the bound range, clipped to the bounds).

    Returns
    -------
    dict
        ``x`` (best), ``cost``, ``history`` (best cost after each generation), ``evaluations``.
    """
    rng = np.random.default_rng(seed)
    lo, hi = np.array(bounds, dtype=float).T
    X = lo + rng.random((population, lo.size)) * (hi - lo)
    F = np.asarray(evaluate(X), dtype=float)
    hist, nev = [float(F.min())], population
    n_cx = int(round(crossover * (population - elite)))
    for g in range(generations):
        order = np.argsort(F)
        keep_x, keep_f = X[order[:elite]], F[order[:elite]]

        def pick() -> np.ndarray:
            i, j = rng.integers(0, population, 2)
            return X[i] if F[i] <= F[j] else X[j]

        kids = []
        for _ in range(n_cx):
            a, b = pick(), pick()
            kids.append(np.where(rng.random(lo.size) < 0.5, a, b))
        scale = (1.0 - g / generations) * (hi - lo)
        for _ in range(population - elite - n_cx):
            kids.append(np.clip(pick() + rng.normal(0.0, 1.0, lo.size) * scale, lo, hi))
        K = np.array(kids)
        FK = np.asarray(evaluate(K), dtype=float)
        nev += len(K)
        X, F = np.vstack([keep_x, K]), np.concatenate([keep_f, FK])
        hist.append(float(F.min()))
        if progress:
            print(f"generation {g + 1}/{generations}: best {hist[-1]:.5g}", file=sys.stderr, flush=True)
    i = int(np.argmin(F))
    return {"x": [float(v) for v in X[i]], "cost": float(F[i]), "history": hist, "evaluations": nev}


def tune_per_actuator(args) -> dict:
    """Both actuators' gains by the GA (module docstring).

    ``args.evaluator``: ``"steady"`` (:class:`SteadyHarmonicCost`, in this process: the full
    budget in seconds) or ``"sweep"`` (the 4 s time-domain run of :class:`LTIRun` for each
    individual, every generation's population spread by ``lg.sweep`` over a local Dask cluster of
    ``args.workers`` processes: about 3 s per evaluation on the shared 2-core machine, so only a
    reduced budget fits).
    """
    kw = dict(n_sleepers=40, rail="fe", contact="bilateral", active=True, moving=False, per_actuator=True)
    model, eom, system = built(**kw)
    cost = LTIRun(system, "harmonic", args.tune_speed)
    cost.passive = cost.rms(cost.response(system, {})["acc_body"])
    names = [[f"Kp{j}", f"Ki{j}", f"Kd{j}"] for j in (1, 2)]
    fixed: dict = {}
    out: dict = {"passive_rms_acc": cost.passive, "tuned_at_m_s": args.tune_speed, "evaluator": args.evaluator,
                 "stages": []}
    client = cluster = None
    if args.evaluator == "sweep":
        from distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True)
        client = Client(cluster)
    else:
        speeds = args.tune_speeds or [args.tune_speed]
        steady = SteadyHarmonicCost(system, cost, speeds, names[0] + names[1])
        out["passive_steady_rms_acc"] = dict(zip(map(str, speeds), steady.passive.tolist()))
        out["steady_cost_speeds_m_s"] = speeds
    if args.joint:   # one GA over both actuators' six gains (crossover 0.8)
        names = [names[0] + names[1]]
    stages = ((0, 0.8),) if args.joint else ((0, 0.8), (1, 0.4))
    bounds = RUN.GAIN_BOUNDS * (2 if args.joint else 1)
    try:
        for j, cx in stages:
            def evaluate(X, j=j):
                cases = [dict(fixed, **dict(zip(names[j], map(float, x)))) for x in X]
                if client is None:
                    return np.array([steady(c) for c in cases])
                df = lg.sweep(eom, cases=cases, run=cost, client=client, progress=False, batch=5,
                              build_options={"jacobian": False})
                return df.sort_values("case")["cost"].fillna(10.0).to_numpy()
            t0 = time.perf_counter()
            r = genetic_algorithm(evaluate, bounds, population=20, generations=args.generations,
                                  crossover=cx, seed=j, progress=True)
            fixed.update(dict(zip(names[j], r["x"])))
            out["stages"].append({"actuator": "both" if args.joint else j + 1, "crossover_fraction": cx, "generations": args.generations,
                                  "population": 20, "evaluations": r["evaluations"], "cost": r["cost"],
                                  "gains": dict(zip(names[j], r["x"])), "best_by_generation": r["history"],
                                  "wall_s": time.perf_counter() - t0})
    finally:
        if client is not None:
            client.close()
            cluster.close()
    out["gains"] = fixed
    run_active = cost.rms(cost.response(system, fixed)["acc_body"])
    out["time_domain_check"] = {"rms_acc_passive": cost.passive, "rms_acc_active": run_active,
                                "cost": run_active / cost.passive}
    return out


def reductions(gains: dict, speeds, rail: str = "fe") -> dict:
    """Reduction ``1 - rms(active)/rms(passive)`` of the car-body acceleration at each speed, harmonic and random input."""
    kw = dict(n_sleepers=40, rail=rail, contact="bilateral", active=True, moving=False, per_actuator=True)
    _, _, system = built(**kw)
    rows: dict = {}
    for kind in ("harmonic", "random"):
        for v in speeds:
            st = LTIRun(system, kind, v)
            p, a = st.rms(st.response(system, {})["acc_body"]), st.rms(st.response(system, gains)["acc_body"])
            rows.setdefault(kind, {})[f"{v:g}"] = {"rms_acc_passive": p, "rms_acc_active": a,
                                                   "reduction_pct": 100 * (1 - a / p)}
    return rows


# --------------------------------------------------------------------------- sleeper count
def sleeper_study(counts, rail: str = "fe", speed: float = 20.0) -> dict:
    """Car-body displacement and acceleration against the number of sleepers (module docstring)."""
    rows = {}
    for n in counts:
        extra = {"rail": rail, "n_nodes": VT.fe_nodes(n)} if rail == "fe" else {}
        model, _, system = built(n_sleepers=n, contact="bilateral", moving=False, **extra)
        st = LTIRun(system, "random", speed)
        y = st.response(system, {})
        ic = list(system.coordinates).index("Z_c")
        rows[str(n)] = {"rail_length_m": VT.rail_length(n), "n_coordinates": system.n,
                        "static_body_displacement_mm": 1e3 * float(st.qe[ic]),
                        "rms_body_displacement_mm": 1e3 * st.rms(y["Z_c"]), "rms_body_acc": st.rms(y["acc_body"]),
                        "max_body_acc": float(np.abs(y["acc_body"][st.mask]).max())}
    return {"rail": rail, "speed_m_s": speed, "input": "FRA class 4, 1-60 m, 4 s", "by_sleepers": rows}


def cmd_flat(args) -> dict:
    out = {}
    for v in args.speeds:
        r = RUN.flat_run(40, v, rail="fe")
        out[f"V={v:g}"] = {k: val for k, val in r.items() if not k.startswith("_")}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    f = sub.add_parser("flat")
    f.add_argument("--speeds", type=float, nargs="+", default=[10.0, 20.0, 30.0])
    s = sub.add_parser("sleepers")
    s.add_argument("--counts", type=int, nargs="+", default=[20, 30, 40, 50])
    s.add_argument("--rail", choices=("fe", "modal"), default="fe")
    g = sub.add_parser("ga")
    g.add_argument("--generations", type=int, default=100)
    g.add_argument("--workers", type=int, default=2)
    g.add_argument("--evaluator", choices=("steady", "sweep"), default="steady")
    g.add_argument("--joint", action="store_true",
                   help="one GA over both actuators' six gains instead of one GA per actuator in turn")
    g.add_argument("--tune-speed", type=float, default=10.0)
    g.add_argument("--tune-speeds", type=float, nargs="+", default=None,
                   help="steady cost: the mean of the active/passive ratios at these speeds (default: --tune-speed)")
    g.add_argument("--speeds", type=float, nargs="+", default=[10.0, 20.0, 30.0, 40.0])
    for p in (f, s, g):
        p.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    if a.cmd == "flat":
        doc = cmd_flat(a)
    elif a.cmd == "sleepers":
        if any(n < 15 for n in a.counts):
            ap.error("--counts: at least 15 sleepers (the 6.2 m wheel span, 1.5 m behind mid-rail, must fit on the rail)")
        doc = sleeper_study(a.counts, a.rail)
    else:
        if a.generations < 1 or a.workers < 1:
            ap.error("--generations and --workers must be >= 1")
        doc = tune_per_actuator(a)
        doc["reduction_fe"] = reductions(doc["gains"], a.speeds, "fe")
        doc["reduction_modal_same_gains"] = reductions(doc["gains"], a.speeds, "modal")
    text = json.dumps(doc, indent=1, default=float)
    print(text)
    if a.out:
        Path(a.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
