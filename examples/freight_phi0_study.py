"""The phi0 x K_cz optimisation of seed 001 (Malik et al., section 5) as an lg.sweep, planar and spatial.

Criterion (the paper's): ``Q_g = max(|S_cz11| + |S_cz21|)``, the largest sum of the dynamic
vertical forces of the first spring nests of the two bogies, at C = 100 km/h over the eq. (11)
joint dips of 10 mm, on a grid of the relative friction coefficient ``phi_0`` (3-15 %) and the
bogie's vertical spring stiffness ``2 K_cz`` (the model's ``K_cz`` is one nest, two per bogie).

* **Spatial model**: examples/freight_18_9996.py with the issue-14 set
  (``freight_studies.PAPER``: flange contact at 7 mm, single bevelled wedge, gamma = 0.05), over
  the 10 mm dips plus the paper's random vertical and horizontal irregularities (1 mm).
* **Planar model**: the *restriction* of the same model to its pitch plane (no separate file):
  both rails get the mean of the two vertical inputs and no lateral input, so by symmetry the
  car's roll, yaw and lateral motion stay zero (the run reports ``peak_theta_K`` to show it).
  That is the paper's "plane problem": body bounce and pitch, bogie and wheelset bounce.

Both see the same seeds (common random numbers). The sweep runs on a local Dask cluster of
``--workers`` (2) processes, or on ``--scheduler ADDRESS``::

    python examples/freight_phi0_study.py                     # 5 x 5 grid x 2 models x 2 seeds
    python examples/freight_phi0_study.py --seeds 1 --duration 8   # quicker
    python examples/freight_phi0_study.py --resume            # only the cases missing from the table

Writes ``<out-dir>/freight_phi0.parquet`` and ``.nc`` (dims phi_0, K_cz, planar, seed), the figure
``docs/figures/freight_phi0_qg.png`` (Q_g contours, the optimum phi_0 per stiffness) and prints
the tables recorded in docs/studies/freight_results.md (section 9).
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))
import freight_studies as fs  # noqa: E402

PHI0 = (0.03, 0.06, 0.09, 0.12, 0.15)                  #: relative friction coefficients
K2 = (4000.0, 8000.0, 12000.0, 16000.0, 20800.0)       #: 2 K_cz (kN/m), the bogie's spring stiffness
SPEED_KMH = 100.0
#: the reference car of the model: 2 K_cz = 8000 kN/m, phi_0 = 12 % (docs/studies/freight_18_9996.md)
REFERENCE = (0.12, 8000.0)


def study(seeds: Sequence[int], duration: float, workers: int, scheduler: str | None, out_dir: Path,
          resume: bool = False) -> Any:
    """Run the sweep and return its table (one row per phi_0, K_cz, planar, seed)."""
    import cloudpickle

    cloudpickle.register_pickle_by_value(fs)
    run = fs.TrackRun(duration=duration, settle=2.0, depth=10e-3, sigma=1e-3,
                      base={**fs.PAPER, "V": SPEED_KMH / fs.KMH})
    grid = {"phi_0": list(PHI0), "K_cz": [k * 1e3 / 2 for k in K2], "planar": [0.0, 1.0]}
    out = fs.table_path(out_dir, "freight_phi0")       # CSV when pyarrow is not installed
    df = fs.run_sweep(run, grid=grid, seeds=seeds, out=out, client=scheduler, workers=workers, resume=resume)
    try:
        from lagrange_gen.sweeps.sweep import to_xarray

        to_xarray(df[df["status"] == "ok"]).to_netcdf(out.with_suffix(".nc"))
        print(f"tables: {out}, {out.with_suffix('.nc')}")
    except Exception as exc:  # noqa: BLE001 - NetCDF needs xarray + a backend; the table is written anyway
        print(f"table: {out} (NetCDF not written: {exc})")
    return df


def qg_surface(df: Any, planar: float) -> np.ndarray:
    """Seed-mean Q_g (N) on the grid, shape (len(K2), len(PHI0))."""
    ok = df[(df["status"] == "ok") & (df["planar"] == planar)]
    m = ok.groupby(["K_cz", "phi_0"])["Q_g"].mean()
    return np.array([[m.get((k * 1e3 / 2, p), np.nan) for p in PHI0] for k in K2])


def report(df: Any) -> dict[str, Any]:
    """Print the Q_g tables, the optimum phi_0 per stiffness and the planar/spatial difference."""
    out: dict[str, Any] = {}
    for planar, name in ((1.0, "planar"), (0.0, "spatial")):
        q = qg_surface(df, planar)
        out[name] = q
        print(f"\nQ_g (kN), {name} model, mean over seeds; rows 2K_cz (kN/m), columns phi_0:")
        print("| 2K_cz \\ φ0 | " + " | ".join(f"{p * 100:.0f} %" for p in PHI0) + " | φ_opt |")
        print("|---" * (len(PHI0) + 2) + "|")
        for k, row in zip(K2, q):
            best = PHI0[int(np.nanargmin(row))] if np.isfinite(row).any() else np.nan
            print(f"| {k:.0f} | " + " | ".join(f"{v * 1e-3:.1f}" for v in row) + f" | {best * 100:.0f} % |")
    ok = df[df["status"] == "ok"]
    print(f"\nlargest |theta_K| in the planar runs: {ok[ok['planar'] == 1.0]['peak_theta_K'].max():.2e} rad "
          f"(spatial: {ok[ok['planar'] == 0.0]['peak_theta_K'].max():.2e} rad)")
    i, j = K2.index(REFERENCE[1]), PHI0.index(REFERENCE[0])
    qp, qs = out["planar"][i, j], out["spatial"][i, j]
    print(f"reference car (2K_cz = {REFERENCE[1]:.0f} kN/m, phi_0 = {REFERENCE[0] * 100:.0f} %): Q_g planar "
          f"{qp * 1e-3:.1f} kN, spatial {qs * 1e-3:.1f} kN: spatial {100 * (qs / qp - 1):+.0f} % (paper: 38 %)")
    ratio = out["spatial"] / out["planar"]
    print(f"spatial / planar over the grid: {np.nanmin(ratio):.2f} .. {np.nanmax(ratio):.2f}")
    sd = ok.groupby(["planar", "K_cz", "phi_0"])["Q_g"].std(ddof=1)
    if sd.notna().any():
        print(f"seed spread of Q_g (sd over seeds): up to {sd.max() * 1e-3:.1f} kN")
    return out


def plot(surf: dict[str, np.ndarray], path: Path) -> None:
    """Contours of Q_g over (phi_0, 2K_cz) for the planar and spatial models, with phi_opt."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(1, 2, figsize=(11, 4.3), sharey=True)
    P = np.array(PHI0) * 100
    for ax, name in zip(axs, ("planar", "spatial")):
        q = surf[name] * 1e-3
        top = min(np.nanmax(q), 2.5 * np.nanmin(q[np.isfinite(q)]))   # the resonant corner saturates
        lev = np.linspace(np.nanmin(q), top, 13)
        cs = ax.contourf(P, K2, q, levels=lev, cmap="viridis", extend="max")
        ax.contour(P, K2, q, levels=lev, colors="k", linewidths=0.4)
        fig.colorbar(cs, ax=ax, label="Q_g (kN)")
        best = [P[int(np.nanargmin(r))] for r in q]
        ax.plot(best, K2, "w*-", ms=10, label="φ_opt per 2K_cz")
        ax.plot([REFERENCE[0] * 100], [REFERENCE[1]], "rs", label="model car (12 %, 8000 kN/m)")
        ax.plot([9.0], [8000.0], "r^", label="paper point 1 (9 %, 8000 kN/m)")
        ax.set_title(f"{name} model, {SPEED_KMH:.0f} km/h, 10 mm dips + 1 mm random")
        ax.set_xlabel("φ0 (%)")
    axs[0].set_ylabel("2K_cz (kN/m)")
    axs[0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    print(f"figure: {path}")


def main(argv: Sequence[str] | None = None) -> int:
    """Command line (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--duration", type=float, default=12.0, help="simulated s per run (first 2 s dropped)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scheduler", default=None, help="address of a running Dask scheduler")
    ap.add_argument("--out-dir", type=Path, default=Path("freight_studies_out"))
    ap.add_argument("--figure", type=Path, default=fs.FIG_DIR / "freight_phi0_qg.png")
    ap.add_argument("--resume", action="store_true", help="run only the cases missing from the saved table")
    a = ap.parse_args(argv)
    # the study of section 9 was run on the smoothed friction law (the model's default is true friction);
    # read by the model file in this process and the workers
    os.environ.setdefault("LAGRANGE_GEN_FREIGHT_FRICTION", "smooth")
    a.out_dir.mkdir(parents=True, exist_ok=True)
    df = study(a.seeds, a.duration, a.workers, a.scheduler, a.out_dir, a.resume)
    surf = report(df)
    a.figure.parent.mkdir(parents=True, exist_ok=True)
    plot(surf, a.figure)
    print(f"wall: {df.attrs.get('wall', float('nan')):.0f} s for {len(df)} cases")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
