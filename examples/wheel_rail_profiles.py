"""S1002 wheel on UIC60 1:40 rail (Manchester benchmark set-up): contact geometry figures and numbers.

Writes ``docs/figures/wheel_rail_*.png`` (profiles in place, delta_r / roll / contact angles over
+-10 mm, contact positions on wheel and rail, EN 15302 conicity over amplitude, FASTSIM beside
Polach) and prints a JSON summary (flange-contact onset, jumps, conicity at 1..6 mm, the table's
build time).  Run: ``python examples/wheel_rail_profiles.py [--figures DIR] [--json FILE]``.
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from lagrange_gen import track
from lagrange_gen.components.polach_creep import polach_force
from lagrange_gen.track.wheel_rail import data_file
from lagrange_gen.track.wheel_rail.tangential import STEEL, fastsim, hertz_at, kalker_coefficients

FIG = Path(__file__).resolve().parent.parent / "docs" / "figures"


def geometry() -> track.ContactGeometry:
    """The benchmark's set-up: gauge 1435 mm at 14 mm, flange back 1360 mm, r0 = 460 mm."""
    wheel = track.WheelProfile.read(data_file("MBench_S1002_v3.prw"))
    rail = track.RailProfile.read(data_file("MBench_UIC60_v3.prr"))
    return track.ContactGeometry(wheel, rail, gauge=1.435, gauge_height=0.014, flange_back=1.360,
                                 wheel_radius=0.46, cant=0.0)


def summary(geo: track.ContactGeometry) -> tuple[dict, track.ContactTable]:
    t0, c0 = time.perf_counter(), time.process_time()
    table = geo.table(y_max=0.015, step=5e-5)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    amps = [1e-3, 2e-3, 3e-3, 4e-3, 5e-3, 6e-3]
    h0 = hertz_at(geo, 0.0, 1.0e4)
    out = {
        "table": {"range_mm": 15.0, "step_mm": 0.05, "samples": int(table.y.size), "wall_s": round(wall, 3),
                  "cpu_s": round(cpu, 3)},
        "flangeway_clearance_mm": round(geo.flangeway_clearance * 1e3, 3),
        "flange_contact_onset_mm": round(table.flange_contact_onset() * 1e3, 4),
        "jumps_mm": [round(j * 1e3, 4) for j in table.jumps if j > 0],
        "rolling_radius_y0_mm": round(geo.solve(0.0).right.rolling_radius * 1e3, 4),
        "equivalent_conicity": {f"{a * 1e3:.0f}mm": round(float(table.equivalent_conicity(a)), 4) for a in amps},
        "delta_r_mm": {f"{y:.0f}mm": round(float(table("delta_r", y * 1e-3)) * 1e3, 4) for y in (1, 3, 5, 8, 10)},
        "roll_mrad": {f"{y:.0f}mm": round(float(table("roll", y * 1e-3)) * 1e3, 4) for y in (1, 3, 5, 8, 10)},
        "hertz_y0_10kN_mm": {"a": round(h0.a * 1e3, 3), "b": round(h0.b * 1e3, 3), "p0_MPa": round(h0.p0 / 1e6, 1)},
    }
    return out, table


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def figures(geo: track.ContactGeometry, table: track.ContactTable, out: Path) -> list[Path]:
    plt = _plt()
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    # 1: profiles in place at y = 0 (right side) and at the flange-contact onset
    fig, ax = plt.subplots(figsize=(7, 4))
    ry = np.linspace(geo.rail.y[0], geo.rail.y[-1], 800)
    ax.plot((geo.rail_offset + ry) * 1e3, -geo.rail.height(ry) * 1e3, "k", label="UIC60 1:40 (right rail)")
    u = np.linspace(geo.wheel.y[0], geo.wheel.y[-1], 1200)
    for yy, style in ((0.0, "C0"), (table.flange_contact_onset() + 1e-6, "C3")):
        s = geo.solve(yy)
        c, sn = math.cos(s.roll), math.sin(s.roll)
        A, R = geo.d + u, geo.wheel_radius + geo.wheel.height(u)
        ax.plot((yy + c * A + sn * R) * 1e3, -(s.z - sn * A + c * R) * 1e3, style,
                label=f"S1002 at y = {yy * 1e3:.2f} mm")
        for p in s.right.points:
            ax.plot(p.track_y * 1e3, -p.track_z * 1e3, "o", color=style)
    ax.set(xlabel="Y from the track centre (mm)", ylabel="height (mm)", xlim=(690, 800), ylim=(-40, 32),
           title="S1002 on UIC60 1:40, gauge 1435 mm, flange back 1360 mm")
    ax.set_aspect("equal")
    ax.legend(fontsize=8)
    paths.append(out / "wheel_rail_profiles.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    # 2: delta_r, roll, contact angles over +-10 mm
    yy = np.linspace(-0.01, 0.01, 4001)
    fig, axs = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    axs[0].plot(yy * 1e3, table("delta_r", yy) * 1e3)
    axs[0].set(ylabel="delta r (mm)")
    axs[1].plot(yy * 1e3, table("roll", yy) * 1e3)
    axs[1].set(ylabel="roll (mrad)")
    axs[2].plot(yy * 1e3, np.degrees(table("angle_right", yy)), label="right")
    axs[2].plot(yy * 1e3, np.degrees(table("angle_left", yy)), label="left")
    axs[2].set(ylabel="contact angle (deg)", xlabel="lateral displacement y (mm)")
    axs[2].legend()
    for a in axs:
        for j in table.jumps[np.abs(table.jumps) < 0.01]:
            a.axvline(j * 1e3, color="0.8", lw=0.8, zorder=0)
        a.grid(alpha=0.3)
    axs[0].set_title("rigid contact (grey: jumps of the contact point, two-point contact)")
    paths.append(out / "wheel_rail_delta_r.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    # 3: contact positions on the wheel and on the rail
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(yy * 1e3, table("wheel_y_right", yy) * 1e3, ".", ms=1.5, label="on the wheel (from the taping line)")
    ax.plot(yy * 1e3, table("rail_y_right", yy) * 1e3, ".", ms=1.5, label="on the rail (from the head's top)")
    ax.set(xlabel="y (mm)", ylabel="contact position, right side (mm)")
    ax.legend()
    ax.grid(alpha=0.3)
    paths.append(out / "wheel_rail_contact_points.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    # 4: conicity over amplitude
    amps = np.linspace(0.25e-3, 10e-3, 80)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(amps * 1e3, table.equivalent_conicity(amps))
    ax.axvline(3.0, color="0.7", lw=0.8)
    ax.set(xlabel="amplitude (mm)", ylabel="equivalent conicity (-)", title="EN 15302, harmonic linearisation")
    ax.grid(alpha=0.3)
    paths.append(out / "wheel_rail_conicity.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    # 5: FASTSIM beside Polach (one patch: the Hertz ellipse at y = 0 under 10 kN)
    h = hertz_at(geo, 0.0, 1.0e4)
    E, nu = STEEL
    G = E / (2 * (1 + nu))
    c11 = kalker_coefficients(h.a, h.b, nu)[0]
    xs = np.linspace(0.0, 0.01, 60)
    fs = [-fastsim(h.a, h.b, x, 0.0, 0.0, 1.0e4, 0.3)[0] for x in xs]
    ps = [float(polach_force(x, 1.0e4, 0.3, G * h.a * h.b * c11)) for x in xs]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(xs * 1e3, np.array(fs) / 1e3, label="FASTSIM")
    ax.plot(xs * 1e3, np.array(ps) / 1e3, "--", label="Polach")
    ax.plot(xs * 1e3, G * h.a * h.b * c11 * xs / 1e3, ":", label="Kalker linear")
    ax.set(ylim=(0, 3.5), xlabel="longitudinal creepage (1e-3)", ylabel="creep force (kN)",
           title=f"one patch: a = {h.a * 1e3:.2f} mm, b = {h.b * 1e3:.2f} mm, N = 10 kN, mu = 0.3")
    ax.legend()
    ax.grid(alpha=0.3)
    paths.append(out / "wheel_rail_fastsim.png")
    fig.tight_layout()
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figures", type=Path, default=FIG)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--no-figures", action="store_true")
    args = ap.parse_args(argv)
    geo = geometry()
    out, table = summary(geo)
    if not args.no_figures:
        out["figures"] = [str(p) for p in figures(geo, table, args.figures)]
    text = json.dumps(out, indent=2)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
