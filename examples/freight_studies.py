"""Freight car fidelity studies of issue 14 (seed 001, Malik et al.): flange contact, bevelled wedge.

The model (examples/freight_18_9996.py) carries, switched off by default so that the earlier
results stay as they were:

* **flange contact** ``fl_imj``: each wheel's flange meets its rail once the wheel has moved the
  track clearance ``delta_fl`` (7 or 9 mm) towards it; stiffness ``K_fl`` (in series with the
  rail's lateral stiffness ``D_1y``), exact ``max`` corners (:class:`lagrange_gen.components.FlangeContact`);
* the **bevelled-wedge yaw characteristic** of the body-bogie connection ``cpsi_i``: moment
  ``K_cpsi d + K_cpsi1 max(d, 0) + K_cpsi2 min(d, 0) + F_cpsi tanh(d'/w_f)`` (corners smoothed
  over ``s_psi`` = 0.1 mrad), so the angular stiffness is ``K_cpsi + K_cpsi1`` for ``d > 0``
  and ``K_cpsi + K_cpsi2`` for ``d < 0`` (single bevel: ``K_cpsi2 = 0``; double: equal).

:data:`PAPER` is the parameter set of these studies: the paper's single bevelled wedge
(``K_cpsi1`` = 500 kN·m/rad, ``K_cpsi2`` = 0, ``F_cpsi`` = 20 kN·m), flange contact at 7 mm with
``K_fl`` = 50 MN/m, and the conicity 0.05 that reproduces the paper's hunting wavelength
(docs/studies/freight_results.md, section 4). Every study is an :func:`lagrange_gen.sweeps.sweep` (a local Dask
cluster, ``--workers 2`` by default; ``--scheduler ADDRESS`` for a running cluster):

    python examples/freight_studies.py clearance   # 7 vs 9 mm, 5 mm dips, 60-150 km/h, 3 seeds
    python examples/freight_studies.py gap120      # 120 km/h: side-bearer closing vs clearance 7-15 mm
    python examples/freight_studies.py gamma150    # gamma = 0.05 at 150 km/h with / without flange
    python examples/freight_studies.py yaw         # bevelled-wedge variants at 100/120/140 km/h
    python examples/freight_studies.py table3      # Table 3 frequencies, 5 seeds x 60 s
    python examples/freight_studies.py fmoment     # issue 26: F_cpsi 20-60 kN·m at 120 km/h (--friction smooth|true)
    python examples/freight_studies.py k0          # issue 26: K_0 570-2000 kN/m at 120 km/h
    python examples/freight_studies.py sbgap       # issue 26: side-bearer gap 7 -> 0 mm at 120 km/h
    python examples/freight_studies.py friction_table   # the three, smoothed against true (their JSON)
    python examples/freight_studies.py linear      # linear critical speeds: smoothed, true stuck, true sliding
    python examples/freight_studies.py all

Each writes its table (Parquet; CSV when pyarrow is not installed) to ``--out-dir`` (default ``freight_studies_out``), prints the
Markdown tables recorded in docs/studies/freight_results.md (section 8) and a figure
``docs/figures/freight_<study>.png``.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))
import freight_run as fr  # noqa: E402

MODEL_FILE = HERE / "freight_18_9996.py"
FIG_DIR = HERE.parent / "docs" / "figures"

#: the parameter set of the issue-14 studies (SI)
PAPER = {"gamma": 0.05, "K_fl": 50e6, "delta_fl": 7e-3, "K_cpsi1": 500e3, "K_cpsi2": 0.0, "F_cpsi": 20e3}
#: outputs whose peaks (max |x| after the settling time) and RMS (about the mean) are reported
OUTPUTS = ("S_cz11", "S_cz21", "S_cy11", "Delta_cz11", "Delta_theta1", "Delta_psi1", "theta_K", "psi_K")
#: a wheelset lateral excursion (m) beyond which a run counts as diverged (no flange: 0.2 m and more)
DIVERGED = 0.05
KMH = 3.6
RESUME = [False]        #: set by --resume: each sweep reads its table and runs only the missing cases
SUFFIX = [""]           #: "_true" with --friction true: the tables and figures of the true-friction runs


# ----------------------------------------------------------------------------- one case
@dataclass
class TrackRun:
    r"""``run(system, params, seed)`` of the sweeps: one compiled run over the paper's track.

    Input: the eq. (11) joint dips of depth ``depth`` on both rails plus the paper's random
    vertical and horizontal irregularities at ``sigma`` (seed ``seed``), built by
    :func:`freight_run.track_inputs`. ``planar=True`` restricts the car to its pitch plane: the
    two rails' vertical inputs are replaced by their mean and the lateral ones by zero, so by
    symmetry roll, yaw and lateral motion stay zero (checked: ``max|theta_K|`` is returned).

    Metrics: ``peak_<out>`` = max |out| after ``settle`` and ``rms_<out>`` (about the mean) for
    :data:`OUTPUTS`; ``Q_g = max(|S_cz11| + |S_cz21|)`` (the paper's criterion);
    ``sb_close`` = b_s max|Delta_theta1| - Delta_0 (m, > 0: the side-bearer gap closed);
    ``fl_max`` (N), the largest flange force of the leading wheelset; ``y_max`` (m), the largest
    wheel-to-rail excursion; ``diverged`` (1 if ``y_max`` > :data:`DIVERGED`); with ``freqs``
    the three dominant frequencies ``f1_<out>..f3_<out>`` (Hz; left out when fewer, so NaN in the
    table: a metric returned as NaN would make the case a failure) of the Table 3
    processes (Welch, 20 s segments, :func:`freight_run.dominant_frequencies`).

    Parameters in ``params`` override :attr:`base`; ``V`` (m/s) is the speed, else ``speed_kmh``;
    the key ``planar`` (0/1) in ``params`` overrides :attr:`planar`.
    """

    duration: float = 30.0
    settle: float = 5.0
    dt: float = 5e-3
    depth: float = 5e-3
    sigma: float | None = 1e-3
    spectrum: str = "paper"
    base: Mapping[str, float] = field(default_factory=dict)
    planar: bool = False
    freqs: bool = False
    speed_kmh: float = 100.0
    method: str = "dopri5"

    def params_of(self, params: Mapping[str, Any]) -> tuple[dict[str, float], bool]:
        """Model parameters (SI) of a case and whether it runs planar."""
        p = {**self.base, **{k: float(v) for k, v in params.items()}}
        planar = bool(p.pop("planar", self.planar))
        p.setdefault("V", self.speed_kmh / KMH)
        return p, planar

    def inputs(self, system: Any, p: Mapping[str, float], planar: bool, seed: int | None,
               t: np.ndarray) -> dict[str, np.ndarray]:
        """The 16 track inputs of the case (restricted to the pitch plane if ``planar``)."""
        inp = fr.track_inputs(t, p["V"] * KMH, depth=self.depth, sigma=self.sigma, spectrum=self.spectrum,
                              seed=seed, eom=system.eom, params=p)
        if planar:
            for i, m in fr.IM:
                mean = 0.5 * (inp[f"eta_z{i}{m}1"] + inp[f"eta_z{i}{m}2"])
                for j in (1, 2):
                    inp[f"eta_z{i}{m}{j}"] = mean
                    inp[f"eta_y{i}{m}{j}"] = np.zeros_like(mean)
        return inp

    def __call__(self, system: Any, params: Mapping[str, Any], seed: int | None) -> dict[str, float]:
        import lagrange_gen as lg

        p, planar = self.params_of(params)
        t = np.arange(0.0, self.duration + 0.5 * self.dt, self.dt)
        res = lg.simulate(system, t, inputs=self.inputs(system, p, planar, seed, t), params=p,
                          method=self.method, rtol=1e-5, atol=1e-7)
        return metrics(res, t >= self.settle, fr.param_values(system.eom, p), self.dt, self.freqs)


def metrics(res: Any, keep: np.ndarray, pv: Mapping[str, float], dt: float, freqs: bool) -> dict[str, float]:
    """The metrics of :class:`TrackRun` from a result ``res`` (samples ``keep`` after settling)."""
    o = {k: np.asarray(v)[keep] for k, v in res.outputs.items()}
    out: dict[str, float] = {}
    for name in OUTPUTS:
        y = o[name]
        out[f"peak_{name}"] = float(np.abs(y).max())
        out[f"rms_{name}"] = float(np.sqrt(np.mean((y - y.mean()) ** 2)))
    out["Q_g"] = float(np.max(np.abs(o["S_cz11"]) + np.abs(o["S_cz21"])))
    out["sb_close"] = float(pv["b_s"] * out["peak_Delta_theta1"] - pv["Delta_0"])
    out["fl_max"] = float(max(np.abs(o["S_fl111"]).max(), np.abs(o["S_fl112"]).max()))
    out["y_max"] = float(np.abs(o["d_fl111"]).max())
    out["diverged"] = float(not np.all(np.isfinite(o["d_fl111"])) or out["y_max"] > DIVERGED)
    if freqs:
        for name in fr.TABLE3:
            fl = fr.dominant_frequencies(o[name], dt) if np.all(np.isfinite(o[name])) else []
            for k in range(min(3, len(fl))):
                out[f"f{k + 1}_{name}"] = float(fl[k])
    return out


# ----------------------------------------------------------------------------- sweeps
def table_path(out_dir: Path, name: str) -> Path:
    """Where a study's table goes: Parquet when pyarrow is installed, else CSV (a plain install)."""
    from lagrange_gen.common.safe_write import missing_writer

    return out_dir / f"{name}{SUFFIX[0]}{'.parquet' if missing_writer('parquet') is None else '.csv'}"


def figure_path(path: Path) -> Path:
    """A figure's file, ``_true`` appended to its name for the true-friction runs (``--friction true``)."""
    return path.with_name(f"{path.stem}{SUFFIX[0]}{path.suffix}")


def run_sweep(run: TrackRun, *, grid: Mapping[str, Sequence] | None = None,
              cases: Sequence[Mapping] | None = None, seeds: Sequence[int] = (1, 2, 3),
              out: Path | None = None, client: Any = None, workers: int = 2, resume: bool = False) -> Any:
    """:func:`lagrange_gen.sweeps.sweep` of ``run`` over the freight model file (local Dask cluster)."""
    import cloudpickle

    import lagrange_gen as lg

    cloudpickle.register_pickle_by_value(fr)       # the workers need not import examples/
    resume = resume or RESUME[0]
    t0 = time.perf_counter()
    df = lg.sweep(str(MODEL_FILE), grid=grid, cases=cases, run=run, seeds=list(seeds), client=client,
                  workers=workers, out=out, progress=False, resume=resume and out is not None and out.exists())
    bad = df[df["status"] != "ok"]
    print(f"  {len(df)} cases in {time.perf_counter() - t0:.0f} s wall, {len(bad)} failed", flush=True)
    for _, r in bad.iterrows():
        print(f"  FAILED case {r['case']}: {r['error']}")
    df.attrs["wall"] = time.perf_counter() - t0
    return df


def seed_stats(df: Any, keys: Sequence[str], cols: Sequence[str]) -> Any:
    """Mean and standard deviation over the seeds of ``cols``, per value of ``keys``."""
    ok = df[df["status"] == "ok"]
    g = ok.groupby(list(keys))[list(cols)]
    return g.mean().join(g.std(ddof=1).add_suffix("_sd"))


def _fmt(m: float, s: float, fac: float = 1.0, nd: str = ".3g") -> str:
    if not np.isfinite(m):
        return "-"
    return f"{m * fac:{nd}} ± {s * fac:.2g}" if np.isfinite(s) else f"{m * fac:{nd}}"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# ----------------------------------------------------------------------------- studies
CLEARANCE_COLS = ("peak_S_cz11", "peak_S_cy11", "peak_Delta_cz11", "peak_Delta_theta1", "peak_theta_K",
                  "peak_Delta_psi1", "peak_psi_K", "sb_close", "fl_max", "y_max")


def study_clearance(a: argparse.Namespace) -> Any:
    """7 vs 9 mm track clearance over 5 mm dips (+ 1 mm random), 60-150 km/h (paper Figs. 16-17)."""
    speeds = [60.0, 80.0, 100.0, 120.0, 140.0, 150.0]
    run = TrackRun(duration=a.duration, depth=5e-3, sigma=1e-3, base=PAPER)
    df = run_sweep(run, grid={"V": [s / KMH for s in speeds], "delta_fl": [7e-3, 9e-3]}, seeds=a.seeds,
                   out=table_path(a.out_dir, "freight_clearance"), client=a.scheduler, workers=a.workers)
    df["kmh"] = (df["V"] * KMH).round()
    df["closed"] = (df["sb_close"] > 0).astype(float)
    st = seed_stats(df, ["kmh", "delta_fl"], [*CLEARANCE_COLS, "closed"])
    print("\n| km/h | clearance (mm) | S_cz11 peak (kN) | S_cy11 peak (kN) | Δθ1 peak (mrad) | θ_K peak (mrad) "
          "| Δψ1 peak (mrad) | side-bearer closing b_s·Δθ1 − Δ0 (mm) | seeds closed | flange force (kN) |")
    print("|---" * 10 + "|")
    for (kmh, dfl), r in st.iterrows():
        print(f"| {kmh:.0f} | {dfl * 1e3:.0f} | {_fmt(r.peak_S_cz11, r.peak_S_cz11_sd, 1e-3)} | "
              f"{_fmt(r.peak_S_cy11, r.peak_S_cy11_sd, 1e-3)} | {_fmt(r.peak_Delta_theta1, r.peak_Delta_theta1_sd, 1e3)} | "
              f"{_fmt(r.peak_theta_K, r.peak_theta_K_sd, 1e3)} | {_fmt(r.peak_Delta_psi1, r.peak_Delta_psi1_sd, 1e3)} | "
              f"{_fmt(r.sb_close, r.sb_close_sd, 1e3, '+.2f')} | {r.closed * len(a.seeds):.0f}/{len(a.seeds)} | "
              f"{_fmt(r.fl_max, r.fl_max_sd, 1e-3)} |")
    print("\n9 mm against 7 mm (ratio of the seed means):")
    print("| km/h | S_cz11 | S_cy11 | Δθ1 | θ_K | Δψ1 |\n|---|---|---|---|---|---|")
    for kmh in speeds:
        r7, r9 = st.loc[(kmh, 7e-3)], st.loc[(kmh, 9e-3)]
        cells = [f"{r9[c] / r7[c]:.2f}" for c in ("peak_S_cz11", "peak_S_cy11", "peak_Delta_theta1",
                                                    "peak_theta_K", "peak_Delta_psi1")]
        print(f"| {kmh:.0f} | " + " | ".join(cells) + " |")
    plot_lines(st, "delta_fl", {7e-3: "7 mm", 9e-3: "9 mm"}, FIG_DIR / "freight_clearance.png",
               "Track clearance, 5 mm dips + 1 mm random (PAPER set)")
    return df


def study_gap120(a: argparse.Namespace) -> Any:
    """At 120 km/h (5 mm dips + 1 mm random): the side-bearer closing against the track clearance,
    up to a clearance the flange never reaches (1 m, the car without flange contact)."""
    clear = [7e-3, 9e-3, 11e-3, 13e-3, 15e-3, 1.0]
    run = TrackRun(duration=a.duration, depth=5e-3, sigma=1e-3, base={**PAPER, "V": 120.0 / KMH})
    df = run_sweep(run, grid={"delta_fl": clear}, seeds=a.seeds, out=table_path(a.out_dir, "freight_gap120"),
                   client=a.scheduler, workers=a.workers)
    df["closed"] = (df["sb_close"] > 0).astype(float)
    st = seed_stats(df, ["delta_fl"], ["peak_Delta_theta1", "peak_theta_K", "sb_close", "closed", "y_max",
                                        "peak_S_cz11", "peak_S_cy11"])
    print("\n| clearance (mm) | Δθ1 peak (mrad) | θ_K peak (mrad) | closing b_s·Δθ1 − Δ0 (mm) | seeds closed "
          "| wheel-rail excursion (mm) | S_cz11 peak (kN) | S_cy11 peak (kN) |\n|---|---|---|---|---|---|---|---|")
    for dfl, r in st.iterrows():
        lab = "none (1 m)" if dfl > 0.5 else f"{dfl * 1e3:.0f}"
        print(f"| {lab} | {_fmt(r.peak_Delta_theta1, r.peak_Delta_theta1_sd, 1e3)} | "
              f"{_fmt(r.peak_theta_K, r.peak_theta_K_sd, 1e3)} | {_fmt(r.sb_close, r.sb_close_sd, 1e3, '+.2f')} | "
              f"{r.closed * len(a.seeds):.0f}/{len(a.seeds)} | {_fmt(r.y_max, r.y_max_sd, 1e3)} | "
              f"{_fmt(r.peak_S_cz11, r.peak_S_cz11_sd, 1e-3)} | {_fmt(r.peak_S_cy11, r.peak_S_cy11_sd, 1e-3)} |")
    return df


def plot_lines(st: Any, key: str, labels: Mapping[Any, str], path: Path, title: str) -> None:
    """Peaks against speed for each value of ``key``, with the seed spread (±1 sd)."""
    plt = _plt()
    cols = (("peak_S_cz11", 1e-3, "S_cz11 (kN)"), ("peak_S_cy11", 1e-3, "S_cy11 (kN)"),
            ("peak_Delta_theta1", 1e3, "Δθ1 (mrad)"), ("peak_Delta_psi1", 1e3, "Δψ1 (mrad)"))
    fig, axs = plt.subplots(1, 4, figsize=(14, 3.6))
    for val, lab in labels.items():
        sub = st.xs(val, level=key)
        x = np.asarray(sub.index, float)
        for ax, (c, fac, unit) in zip(axs, cols):
            ax.errorbar(x, sub[c] * fac, yerr=np.nan_to_num(sub[c + "_sd"]) * fac, marker="o", capsize=3, label=lab)
            ax.set_title(unit)
            ax.set_xlabel("km/h")
    axs[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    path = figure_path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(f"figure: {path}")


def study_gamma150(a: argparse.Namespace) -> Any:
    """gamma = 0.05 at 150 km/h, 10 mm dips + 1 mm random: with the flange (7 mm) and without."""
    run = TrackRun(duration=60.0, depth=10e-3, sigma=1e-3, base={**PAPER, "V": 150.0 / KMH})
    df = run_sweep(run, grid={"K_fl": [0.0, PAPER["K_fl"]], "K_cpsi1": [0.0, PAPER["K_cpsi1"]]}, seeds=a.seeds,
                   out=table_path(a.out_dir, "freight_gamma150"), client=a.scheduler, workers=a.workers)
    print("\n| flange | K_cpsi1 (kN·m/rad) | seed | status | wheel-rail excursion max (mm) | flange force max (kN) | S_cy11 peak (kN) "
          "| S_cz11 peak (kN) | Δψ1 peak (mrad) | diverged |\n|---|---|---|---|---|---|---|---|---|---|")
    for _, r in df.iterrows():
        lab = "none" if r["K_fl"] == 0 else "50 MN/m, 7 mm"
        if r["status"] != "ok":
            print(f"| {lab} | {r['K_cpsi1'] * 1e-3:.0f} | {r['seed']} | error: {str(r['error'])[-95:]} | | | | | | |")
            continue
        print(f"| {lab} | {r['K_cpsi1'] * 1e-3:.0f} | {r['seed']} | ok | {r['y_max'] * 1e3:.3g} | {r['fl_max'] * 1e-3:.3g} | "
              f"{r['peak_S_cy11'] * 1e-3:.3g} | {r['peak_S_cz11'] * 1e-3:.3g} | {r['peak_Delta_psi1'] * 1e3:.3g} | "
              f"{'yes' if r['diverged'] else 'no'} |")
    return df


#: the yaw-characteristic variants of the paper's Figure 20 (SI)
YAW_CASES = {
    "single bevel K1=500, K2=0, F=20": {"K_cpsi1": 500e3, "K_cpsi2": 0.0, "F_cpsi": 20e3},
    "double bevel K1=K2=500, F=20": {"K_cpsi1": 500e3, "K_cpsi2": 500e3, "F_cpsi": 20e3},
    "K1=K2=0, F=0": {"K_cpsi1": 0.0, "K_cpsi2": 0.0, "F_cpsi": 0.0},
    "K_cpsi=0, K1=K2=0, F=20": {"K_cpsi": 0.0, "K_cpsi1": 0.0, "K_cpsi2": 0.0, "F_cpsi": 20e3},
}


def study_yaw(a: argparse.Namespace) -> Any:
    """The bevelled-wedge variants (paper Fig. 20) at 100/120/140 km/h, 5 mm dips + 1 mm random."""
    speeds = (100.0, 120.0, 140.0)
    names = list(YAW_CASES)
    cases = [{"variant": float(k), "V": s / KMH, **YAW_CASES[n]} for s in speeds for k, n in enumerate(names)]
    run = TrackRun(duration=a.duration, depth=5e-3, sigma=1e-3, base=PAPER)
    run_v = _VariantRun(run)
    df = run_sweep(run_v, cases=cases, seeds=a.seeds, out=table_path(a.out_dir, "freight_yaw"),
                   client=a.scheduler, workers=a.workers)
    df["kmh"] = (df["V"] * KMH).round()
    cols = ("peak_S_cz11", "peak_S_cy11", "rms_S_cz11", "rms_S_cy11", "peak_Delta_psi1", "peak_Delta_theta1")
    st = seed_stats(df, ["kmh", "variant"], cols)
    print("\n| km/h | variant | S_cz11 peak (kN) | S_cy11 peak (kN) | S_cz11 RMS (kN) | S_cy11 RMS (kN) | Δψ1 peak (mrad) "
          "| peak ratio to single bevel z / y |\n|---|---|---|---|---|---|---|---|")
    for (kmh, k), r in st.iterrows():
        ref = st.loc[(kmh, 0.0)]
        print(f"| {kmh:.0f} | {names[int(k)]} | {_fmt(r.peak_S_cz11, r.peak_S_cz11_sd, 1e-3)} | "
              f"{_fmt(r.peak_S_cy11, r.peak_S_cy11_sd, 1e-3)} | {_fmt(r.rms_S_cz11, r.rms_S_cz11_sd, 1e-3)} | "
              f"{_fmt(r.rms_S_cy11, r.rms_S_cy11_sd, 1e-3)} | {_fmt(r.peak_Delta_psi1, r.peak_Delta_psi1_sd, 1e3)} | "
              f"{r.peak_S_cz11 / ref.peak_S_cz11:.2f} / {r.peak_S_cy11 / ref.peak_S_cy11:.2f} |")
    plot_lines(st, "variant", dict(enumerate(names)), FIG_DIR / "freight_yaw.png",
               "Yaw characteristic of the bevelled wedge, 5 mm dips + 1 mm random")
    return df


@dataclass
class _VariantRun:
    """A :class:`TrackRun` whose cases carry a ``variant`` label (dropped before the run)."""

    run: TrackRun

    def __call__(self, system: Any, params: Mapping[str, Any], seed: int | None) -> dict[str, float]:
        return self.run(system, {k: v for k, v in params.items() if k != "variant"}, seed)


def study_table3(a: argparse.Namespace) -> Any:
    """Table 3: dominant frequencies at 100/120/140/150 km/h, spread over 5 seeds of 60 s."""
    speeds = (100.0, 120.0, 140.0, 150.0)
    seeds = a.seeds if len(a.seeds) >= 5 else list(range(1, 6))
    run = TrackRun(duration=60.0, settle=5.0, depth=5e-3, sigma=1e-3, base=PAPER, freqs=True)
    df = run_sweep(run, grid={"V": [s / KMH for s in speeds]}, seeds=seeds,
                   out=table_path(a.out_dir, "freight_table3"), client=a.scheduler, workers=a.workers)
    df["kmh"] = (df["V"] * KMH).round()
    ok = df[df["status"] == "ok"]
    print("\n| km/h | process | f1 mean ± sd over seeds (Hz) | per seed: f1 (f2, f3) | paper sim / exp |")
    print("|---|---|---|---|---|")
    for s in speeds:
        sub = ok[ok["kmh"] == s]
        for name in fr.TABLE3:
            f1 = sub[f"f1_{name}"].to_numpy()
            per = "; ".join(
                f"{r[f'f1_{name}']:.2f}" + (f" ({', '.join(f'{r[c]:.2f}' for c in (f'f2_{name}', f'f3_{name}') if np.isfinite(r[c]))})"
                                            if np.isfinite(r[f"f2_{name}"]) else "")
                for _, r in sub.iterrows())
            sim, exp = fr.TABLE3[name][int(s)]
            print(f"| {s:.0f} | {name} | {np.nanmean(f1):.2f} ± {np.nanstd(f1, ddof=1):.2f} | {per} | "
                  f"{', '.join(map(str, sim))} / {', '.join(map(str, exp))} |")
    plot_table3(ok, speeds, FIG_DIR / "freight_table3_seeds.png")
    return df


def plot_table3(ok: Any, speeds: Sequence[float], path: Path) -> None:
    """The seeds' dominant frequencies against Table 3 (simulation and experiment)."""
    plt = _plt()
    fig, axs = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    for ax, name in zip(axs, fr.TABLE3):
        for s in speeds:
            sub = ok[ok["kmh"] == s]
            f1 = sub[f"f1_{name}"].to_numpy()
            ax.plot([s] * len(f1), f1, "bo", ms=5)
            for c in (f"f2_{name}", f"f3_{name}"):
                ax.plot([s + 1.5] * len(sub), sub[c], "b.", ms=3)
            sim, exp = fr.TABLE3[name][int(s)]
            ax.plot([s - 1.5] * len(sim), sim, "gs", mfc="none")
            ax.plot([s - 3.0] * len(exp), exp, "r^")
        ax.set_title(name)
        ax.set_xlabel("km/h")
    axs[0].set_ylabel("dominant frequency (Hz)")
    axs[0].plot([], [], "bo", label="model f1, each seed (dots: f2, f3)")
    axs[0].plot([], [], "gs", mfc="none", label="paper, simulation")
    axs[0].plot([], [], "r^", label="paper, experiment")
    axs[0].legend(fontsize=7)
    fig.tight_layout()
    path = figure_path(path)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(f"figure: {path}")


# ----------------------------------------------------------------------------- issue 26: friction sweeps
RESULTS_DIR = HERE.parent / "docs" / "results"
#: the three friction-dependent sweeps of the paper (section 3, Figs. 18-20 text), at 120 km/h on the
#: PAPER set: (parameter, values (SI), label scale, unit, the paper's statement)
FRICTION_SWEEPS = {
    "fmoment": ("F_cpsi", [20e3, 30e3, 40e3, 50e3, 60e3], 1e-3, "kN·m",
                "the friction moment in the range 20-60 kN·m has little effect on the results"),
    "k0": ("K_0", [570e3, 1000e3, 1500e3, 2000e3], 1e-3, "kN/m",
           "elastic roller bearers of 570-2000 kN/m: the results are practically the same"),
    "sbgap": ("Delta_0", [7e-3, 5e-3, 3e-3, 1e-3, 0.0], 1e3, "mm",
              "gap 7 -> 0 mm: body roll, vertical and horizontal forces decrease; the yaw (wobble) increases"),
}
#: the outputs the paper reports for these studies (peaks after settling)
SWEEP_COLS = ("peak_S_cz11", "peak_S_cy11", "peak_Delta_cz11", "peak_Delta_psi1", "peak_psi_K",
              "peak_Delta_theta1", "peak_theta_K")
#: their units in the tables: (scale, unit)
SWEEP_UNITS = {"peak_S_cz11": (1e-3, "kN"), "peak_S_cy11": (1e-3, "kN"), "peak_Delta_cz11": (1e3, "mm"),
               "peak_Delta_psi1": (1e3, "mrad"), "peak_psi_K": (1e3, "mrad"), "peak_Delta_theta1": (1e3, "mrad"),
               "peak_theta_K": (1e3, "mrad")}


def friction_sweep(a: argparse.Namespace, name: str) -> Any:
    """One of :data:`FRICTION_SWEEPS` in the time domain (``--duration`` s per case, 120 km/h, 5 mm
    dips + 1 mm random, PAPER set); writes ``docs/results/freight_sweep_<name>[_true].json``
    (seed means and sd per value) for :func:`study_friction_table`."""
    import json

    param, values, scale, unit, statement = FRICTION_SWEEPS[name]
    kmh = float(getattr(a, "kmh", 120.0))
    tag = "" if kmh == 120.0 else f"_{kmh:g}"
    run = TrackRun(duration=a.duration, settle=min(2.0, a.duration / 4), depth=5e-3, sigma=1e-3,
                   base={**PAPER, "V": kmh / KMH})
    df = run_sweep(run, grid={param: values}, seeds=a.seeds,
                   out=table_path(a.out_dir, f"freight_sweep_{name}{tag}"), client=a.scheduler, workers=a.workers)
    st = seed_stats(df, [param], SWEEP_COLS)
    rows = []
    for val, r in st.iterrows():
        rows.append({"value": float(val), **{c: float(r[c]) for c in SWEEP_COLS},
                     **{f"{c}_sd": float(r[f"{c}_sd"]) for c in SWEEP_COLS},
                     "seeds_ok": int(((df[param] == val) & (df["status"] == "ok")).sum())})
    failed = [{"value": float(r[param]), "seed": int(r["seed"]), "error": str(r["error"])[-200:]}
              for _, r in df[df["status"] != "ok"].iterrows()]
    friction = "true" if SUFFIX[0] else "smooth"
    out = {"study": name, "parameter": param, "unit": unit, "scale": scale, "statement": statement,
           "friction": friction, "speed_kmh": kmh, "duration_s": a.duration, "settle_s": run.settle,
           "seeds": list(a.seeds), "wall_s": df.attrs.get("wall"), "rows": rows, "failed": failed,
           "command": f"python examples/freight_studies.py {name} --friction {friction} --duration {a.duration:g} "
                      f"--seeds {' '.join(map(str, a.seeds))}" + (f" --kmh {kmh:g}" if tag else "")}
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    path = RESULTS_DIR / f"freight_sweep_{name}{tag}{SUFFIX[0]}.json"
    path.write_text(json.dumps(out, indent=1))
    print(f"\n{name} ({friction} friction, {kmh:g} km/h): {param} ({unit})")
    print("| " + " | ".join([f"{param} ({unit})"] + [f"{c[5:]} ({SWEEP_UNITS[c][1]})" for c in SWEEP_COLS]) + " |")
    print("|---" * (1 + len(SWEEP_COLS)) + "|")
    for r in rows:
        print(f"| {r['value'] * scale:g} | " + " | ".join(_fmt(r[c], r[f'{c}_sd'], SWEEP_UNITS[c][0]) for c in SWEEP_COLS)
              + " |")
    print(f"json: {path}")
    return df


def study_fmoment(a: argparse.Namespace) -> Any:
    """The centre-plate friction moment F_cpsi 20-60 kN·m at 120 km/h (:func:`friction_sweep`)."""
    return friction_sweep(a, "fmoment")


def study_k0(a: argparse.Namespace) -> Any:
    """Elastic roller side bearers K_0 570-2000 kN/m at 120 km/h (:func:`friction_sweep`)."""
    return friction_sweep(a, "k0")


def study_sbgap(a: argparse.Namespace) -> Any:
    """The side-bearer gap Delta_0 from 7 to 0 mm at 120 km/h (:func:`friction_sweep`)."""
    return friction_sweep(a, "sbgap")


def study_friction_table(a: argparse.Namespace) -> Any:
    """The three sweeps side by side, smoothed against true friction, from their JSON files: the change
    of each output from the first to the last value of the parameter in :data:`FRICTION_SWEEPS`' order
    (20 -> 60 kN·m, 570 -> 2000 kN/m, 7 -> 0 mm; % of the first)."""
    import json

    kmh = float(getattr(a, "kmh", 120.0))
    tag = "" if kmh == 120.0 else f"_{kmh:g}"
    print(f"\n{kmh:g} km/h\n| study | output | smoothed: first -> last | change | true: first -> last | change |")
    print("|---|---|---|---|---|---|")
    for name in FRICTION_SWEEPS:
        got = {}
        for fr_, suf in (("smooth", ""), ("true", "_true")):
            path = RESULTS_DIR / f"freight_sweep_{name}{tag}{suf}.json"
            got[fr_] = json.loads(path.read_text()) if path.exists() else None
        for c in SWEEP_COLS:
            cells = []
            for fr_ in ("smooth", "true"):
                d = got[fr_]
                if d is None or len(d["rows"]) < 2:
                    cells += ["not run", ""]
                    continue
                by_value = {r["value"]: r for r in d["rows"]}
                first, last = FRICTION_SWEEPS[name][1][0], FRICTION_SWEEPS[name][1][-1]  # the study's order
                if first not in by_value or last not in by_value:
                    cells += ["incomplete", ""]
                    continue
                f, l = by_value[first][c], by_value[last][c]
                sc = SWEEP_UNITS[c][0]
                cells += [f"{f * sc:.3g} -> {l * sc:.3g}", f"{100 * (l - f) / f:+.0f} %" if f else "-"]
            print(f"| {name} | {c[5:]} ({SWEEP_UNITS[c][1]}) | " + " | ".join(cells) + " |")
    return None


def study_linear(a: argparse.Namespace) -> Any:
    """Linear critical speeds (lg.critical_speed, 20-250 km/h) of the smoothed model and of the true-
    friction one about the stuck state and sliding, for the default set, PAPER and the paper's
    variants (braces, elastic bearers, friction moment); writes docs/results/freight_linear_stuck.json."""
    import json

    import lagrange_gen as lg

    variants = {"default": {}, "PAPER": dict(PAPER), "K_bpsi = 1 MN·m/rad": {"K_bpsi": 1e6},
                "K_bpsi = 16 MN·m/rad": {"K_bpsi": 16e6}, "K_0 = 570 kN/m": {"K_0": 570e3},
                "K_0 = 2000 kN/m": {"K_0": 2e6}, "F_cpsi = 0": {"F_cpsi": 0.0}, "F_cpsi = 40 kN·m": {"F_cpsi": 40e3},
                "F_cpsi = 60 kN·m": {"F_cpsi": 60e3}}
    models = {}
    for fr_ in ("smooth", "true"):
        os.environ["LAGRANGE_GEN_FREIGHT_FRICTION"] = fr_
        models[fr_] = lg.derive(lg.load_model(str(MODEL_FILE)))
    os.environ["LAGRANGE_GEN_FREIGHT_FRICTION"] = a.friction
    cols = [("smoothed (F tanh(v/v_f), v_f = 0.01)", "smooth", "stuck", {}),
            ("true friction, stuck", "true", "stuck", {}),
            ("true friction, sliding", "true", "sliding", {})]
    out: dict = {"bounds_kmh": [20.0, 250.0], "columns": [c[0] for c in cols], "rows": {},
                 "command": "python examples/freight_studies.py linear"}
    print("\n| variant | " + " | ".join(c[0] for c in cols) + " |\n|---" + "|---" * len(cols) + "|")
    for vname, over in variants.items():
        cells, rec = [], {}
        for label, fr_, fric, extra in cols:
            t0 = time.perf_counter()
            info: dict = {}
            cs = lg.critical_speed(models[fr_], "V", (20.0 / KMH, 250.0 / KMH), params={**over, **extra},
                                   friction=fric, info=info)
            dt_ = time.perf_counter() - t0
            if cs is None:
                rec[label] = {"kmh": None, "reason": info.get("reason"), "cpu_s": dt_}
                cells.append(info.get("reason", "none"))
            else:
                rec[label] = {"kmh": cs.speed * KMH, "hz": cs.frequency, "mode": cs.mode.name, "cpu_s": dt_}
                cells.append(f"{cs.speed * KMH:.1f} km/h, {cs.frequency:.2f} Hz")
        out["rows"][vname] = rec
        print(f"| {vname} | " + " | ".join(cells) + " |", flush=True)
    # the check: the smoothed law's viscous slope F / v_f grows without bound as v_f -> 0, and its
    # modes tend to the stuck ones (the slow creep modes of the smoothed deflections, below 0.1 Hz, left out)
    v100 = {"V": 100.0 / KMH}
    stuck = [m for m in lg.modes(models["true"], v100) if m.natural_frequency < 3.0]
    out["limit_check"] = {"speed_kmh": 100.0, "true_stuck": [[m.natural_frequency, m.damping_ratio] for m in stuck]}
    print("\nmodes below 3 Hz at 100 km/h (f_n Hz / zeta), smoothed as v_f = w_f -> 0 against true friction stuck:")
    print("  true stuck:   " + "  ".join(f"{m.natural_frequency:.4f}/{m.damping_ratio:.4f}" for m in stuck))
    for vf in (1e-2, 1e-4, 1e-6):
        sm = [m for m in lg.modes(models["smooth"], {**v100, "v_f": vf, "w_f": vf}) if 0.1 < m.natural_frequency < 3.0]
        out["limit_check"][f"smoothed_{vf:g}"] = [[m.natural_frequency, m.damping_ratio] for m in sm]
        print(f"  v_f = {vf:<6g}: " + "  ".join(f"{m.natural_frequency:.4f}/{m.damping_ratio:.4f}" for m in sm))
    RESULTS_DIR.mkdir(parents=True, exist_ok=True)
    path = RESULTS_DIR / "freight_linear_stuck.json"
    path.write_text(json.dumps(out, indent=1))
    print(f"json: {path}")
    return out


STUDIES = {"clearance": study_clearance, "gap120": study_gap120, "gamma150": study_gamma150, "yaw": study_yaw,
           "table3": study_table3, "fmoment": study_fmoment, "k0": study_k0, "sbgap": study_sbgap,
           "friction_table": study_friction_table, "linear": study_linear}


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: one study or ``all`` (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=(*STUDIES, "all"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--duration", type=float, default=30.0, help="simulated s per run (clearance, yaw)")
    ap.add_argument("--kmh", type=float, default=120.0, help="speed of the friction sweeps fmoment, k0, sbgap (km/h)")
    ap.add_argument("--workers", type=int, default=2, help="local Dask workers")
    ap.add_argument("--scheduler", default=None, help="address of a running Dask scheduler")
    ap.add_argument("--out-dir", type=Path, default=Path("freight_studies_out"))
    ap.add_argument("--resume", action="store_true", help="run only the cases missing from --out-dir's tables")
    ap.add_argument("--friction", choices=("smooth", "true"), default="smooth",
                    help="the model's dry friction: smoothed F tanh(v/v_f) (default) or true stick (DryFriction: "
                         "wedges and centre plate; tables and figures get the suffix _true)")
    a = ap.parse_args(argv)
    RESUME[0] = a.resume
    os.environ["LAGRANGE_GEN_FREIGHT_FRICTION"] = a.friction  # read by the model file, in this process and the workers
    SUFFIX[0] = "_true" if a.friction == "true" else ""
    a.out_dir.mkdir(parents=True, exist_ok=True)
    FIG_DIR.mkdir(parents=True, exist_ok=True)
    for name in (STUDIES if a.what == "all" else (a.what,)):
        print(f"== {name}", flush=True)
        STUDIES[name](a)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
