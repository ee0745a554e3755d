"""Response PSD of the DMU trailer car (examples/dmu_trailer_vertical.py) under a track spectrum.

The car runs at 100 km/h over one vertical irregularity profile with the ERRI/German low-disturbance
spectrum (``"german-low"``, wavelengths 1-100 m). Its four wheelsets see that profile delayed by
``xi / V`` with ``xi = 0, 2 lw, 2 lc, 2 lc + 2 lw`` (the front wheelset of bogie 1 first). The script
computes, in the frequency domain (:mod:`lagrange_gen.analysis.frequency`):

* the one-sided PSDs of the floor accelerations at the body centre and over bogie 1 and of the
  bogie-1 frame acceleration;
* their RMS values and the ride indices from the PSD (ISO 2631-1 ``a_w`` with Wk, Sperling Wz);
* the figure ``docs/figures/psd_dmu_body_acceleration.png`` (PSDs, and the wheelbase/bogie-spacing
  filter ``|H_tot| / |H_w1|`` of the body-centre acceleration).

Run::

    python examples/psd_response.py            # prints the table, writes the figure
    python examples/psd_response.py --speed 160 --spectrum german-high --no-plot
    python examples/psd_response.py --check    # + the same RMS from a time-domain simulation
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import lagrange_gen as lg
from lagrange_gen.analysis import frequency as fq

HERE = Path(__file__).resolve().parent
MODEL = HERE / "dmu_trailer_vertical.py"
FIGURE = HERE.parent / "docs" / "figures" / "psd_dmu_body_acceleration.png"
OUTPUTS = ["acc_body_center", "acc_body_b1", "acc_bogie1"]
INPUTS = ["w1", "w2", "w3", "w4"]


def wheel_positions(eom) -> list[float]:
    """``xi`` (m) of wheelsets 1..4 behind wheelset 1: 0, 2 lw, 2 lc, 2 lc + 2 lw."""
    p = {s.name: float(eom.defaults[s]) for s in eom.params}
    lc, lw = p["lc"], p["lw"]
    return [0.0, 2 * lw, 2 * lc, 2 * lc + 2 * lw]


def run(speed_kmh: float = 100.0, spectrum: str = "german-low", plot: bool = True,
        figure: Path = FIGURE) -> dict:
    """Response PSDs and ride indices at ``speed_kmh``; returns ``{output: {rms, a_w, sperling}}``."""
    eom = lg.derive(lg.load_model(MODEL))
    V = speed_kmh / 3.6
    xi = wheel_positions(eom)
    exc = fq.wheel_excitation(spectrum, INPUTS, xi)
    ss = fq.state_space_model(eom, OUTPUTS)          # linearised once, reused below
    f = fq.frequency_grid(V, exc, n=4000)
    res = fq.response_psd(ss, excitation=exc, speed=V, f=f)
    table = {}
    print(f"{eom.name}: {spectrum} vertical profile at {speed_kmh:g} km/h, wheels at xi = "
          f"{', '.join(f'{x:g}' for x in xi)} m; band {f[0]:.3g}-{f[-1]:.3g} Hz")
    print(f"{'output':18s} {'RMS m/s^2':>10s} {'a_w (Wk)':>10s} {'Wz':>6s}")
    for name in OUTPUTS:
        ri = fq.ride_indices(ss, name, V, exc, f=f)
        table[name] = {"rms": ri["rms"], "a_w": ri["a_w"], "sperling": ri["sperling"]}
        print(f"{name:18s} {ri['rms']:10.4f} {ri['a_w']:10.4f} {ri['sperling']:6.2f}")
    if plot:
        _plot(ss, res, exc, V, speed_kmh, spectrum, figure)
        print(f"figure: {figure}")
    return table


def check(speed_kmh: float = 100.0, spectrum: str = "german-low", duration: float = 300.0,
          dt: float = 0.002, seed: int = 1) -> dict:
    """The same RMS values from a time-domain run: build, one random profile, ``method="exact"``.

    Returns ``{output: (rms frequency domain, rms time domain)}`` (the first 20 s are discarded).
    """
    from lagrange_gen.analysis import ride
    from lagrange_gen import track

    eom = lg.derive(lg.load_model(MODEL))
    V = speed_kmh / 3.6
    xi = wheel_positions(eom)
    exc = fq.wheel_excitation(spectrum, INPUTS, xi)
    res = fq.response_psd(eom, OUTPUTS, exc, V)
    system = lg.build(eom)
    t = np.arange(0.0, duration, dt)
    names = {(j, "left", "vertical"): nm for j, nm in enumerate(INPUTS)}
    inputs = track.vehicle_inputs(t, V, xi, names, vertical_psd=spectrum, seed=seed)
    r = lg.simulate(system, t, inputs=inputs, method="exact")
    keep = t > 20.0
    out = {}
    print(f"{'output':18s} {'RMS (PSD)':>10s} {'RMS (sim)':>10s} {'diff %':>7s} {'Wz PSD':>7s} {'Wz sim':>7s}")
    for name in OUTPUTS:
        y = np.asarray(r.outputs[name])
        td = float(np.std(y[keep]))
        fd = res.rms(name)
        wz_f = fq.ride_indices(eom, name, V, exc)["sperling"]
        wz_t = ride.sperling(y, 1.0 / dt, settle=20.0)
        out[name] = (fd, td)
        print(f"{name:18s} {fd:10.4f} {td:10.4f} {100 * (td / fd - 1):7.2f} {wz_f:7.3f} {wz_t:7.3f}")
    return out


def _plot(ss, res, exc, V, speed_kmh, spectrum, figure: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = res.f
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 7), sharex=True,
                                   gridspec_kw={"height_ratios": [2.2, 1]})
    labels = {"acc_body_center": "floor, body centre", "acc_body_b1": "floor over bogie 1",
              "acc_bogie1": "bogie 1 frame"}
    for name in OUTPUTS:
        rms = res.rms(name)
        ax1.loglog(f, res[name], label=f"{labels[name]} (RMS {rms:.3f} m/s$^2$)")
    ax1.set_ylabel("acceleration PSD  [(m/s$^2$)$^2$/Hz]")
    ax1.set_title(f"DMU trailer car, {spectrum} vertical track spectrum, {speed_kmh:g} km/h")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend(loc="lower left", fontsize=9)
    top = res["acc_body_center"].max()
    ax1.set_ylim(top * 1e-8, top * 10)
    H1 = ss.response(f, "w1", "acc_body_center")[0, 0]
    ratio = np.abs(res.transfer[0, 0]) / np.maximum(np.abs(H1), 1e-300)
    w = 2 * np.pi * f
    xi = [c[1] for c in exc.channels]
    geo = np.abs(1 + np.exp(-1j * w * xi[1] / V)) * np.abs(1 + np.exp(-1j * w * xi[2] / V))
    ax2.semilogx(f, ratio, color="k", lw=0.8, label="from the model")
    ax2.semilogx(f, geo, color="tab:red", lw=1.6, ls=(0, (2, 3)),
                 label=r"$|1+e^{-j\omega 2l_w/V}|\,|1+e^{-j\omega 2l_c/V}|$")
    ax2.legend(loc="upper left", fontsize=8)
    ax2.set_ylabel("|H$_{tot}$| / |H$_{w1}$|\n(body centre)")
    ax2.set_xlabel("frequency  [Hz]")
    ax2.grid(True, which="both", alpha=0.3)
    ax2.set_ylim(0, 4.2)
    fig.tight_layout()
    figure.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(figure, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--speed", type=float, default=100.0, help="km/h (default 100)")
    ap.add_argument("--spectrum", default="german-low", help="track spectrum name (lagrange_gen.track)")
    ap.add_argument("--no-plot", action="store_true")
    ap.add_argument("--figure", type=Path, default=FIGURE)
    ap.add_argument("--check", action="store_true",
                    help="also simulate (compiled, method='exact') and compare the RMS values")
    a = ap.parse_args(argv)
    run(a.speed, a.spectrum, plot=not a.no_plot, figure=a.figure)
    if a.check:
        check(a.speed, a.spectrum)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
