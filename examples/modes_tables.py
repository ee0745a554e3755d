"""Write docs/modes.md: the modes table of every seed model file in examples/.

For each model: ``lg.modes`` at the default parameters (the linearisation about the static
equilibrium, half DOF as first-order states, rigid-body modes left out), natural and damped
frequency, damping ratio and the dominant coordinates by kinetic-energy share. The freight car
is tabulated at 100 km/h on true friction about its stuck state (the default) and under three
linearisations of its smoothed friction law (stuck, describing
function at a velocity amplitude, sliding), and its body modes are set against the dominant
frequencies of the paper's Table 3.

Run: ``python examples/modes_tables.py [--out docs/modes.md]``.
"""
from __future__ import annotations

import argparse
import importlib.util
import time
from pathlib import Path

import numpy as np

import lagrange_gen as lg
from lagrange_gen.analysis import mode_table

HERE = Path(__file__).resolve().parent
SEEDS = ("freight_18_9996", "dmu_trailer_vertical", "dmu_trailer_vertical_apu", "air_spring_bayraktar",
         "lateral_35dof")
# vehicle_track_talebitooti (seed 002) is left out: its one-sided Hertz contacts are open at q = 0, and its
# 90 coordinates are mostly rail modes; docs/studies/vehicle_track.md reports that model.
FMAX = 40.0        #: Hz: higher modes (wheel/track) are summarised by their count
#: the freight friction linearisations: F tanh(v / v_f) -> F / v_f; the describing function of
#: Coulomb friction at velocity amplitude U is 4 F / (pi U), i.e. v_f = pi U / 4
FRICTION = {"smoothed, stuck (v_f = 0.01 m/s)": {},
            "smoothed, describing function at U = 0.05 m/s": {"v_f": np.pi * 0.05 / 4, "w_f": np.pi * 0.05 / 4},
            "smoothed, sliding (no friction damping)": {"v_f": 1e9, "w_f": 1e9}}
TRUE_LABEL = "true, contacts held stuck (model default)"   #: the true-friction car about its stuck state


def _freight_run():
    spec = importlib.util.spec_from_file_location("freight_run", HERE / "freight_run.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def section(name: str, eom, ms, params: dict | None = None, note: str = "") -> list[str]:
    """Markdown lines of one model's table."""
    low = [m for m in ms if m.natural_frequency <= FMAX]
    lines = [f"| model | coordinates | half DOF | modes | modes above {FMAX:g} Hz |", "|---|---|---|---|---|",
             f"| `{name}` | {eom.n} | {len(eom.half_dof)} | {len(ms)} | {len(ms) - len(low)} |", ""]
    if params:
        lines += ["Parameters: " + ", ".join(f"{k} = {v:.4g}" for k, v in params.items()), ""]
    if note:
        lines += [note, ""]
    lines += [mode_table(low, markdown=True), ""]
    return lines


def freight_section(fr) -> list[str]:
    """Freight car at 100 km/h: the model's default, true friction linearised about its stuck state
    (``lg.modes(eom)``), and its smoothed friction law (examples/freight_18_9996_smooth.py) under three
    linearisations; the Table 3 check of all four."""
    true = fr.load_eom("true")
    ms = lg.modes(true, {"V": 100 / 3.6}, labels=fr.LABELS)
    stuck = lg.linearize(true, {"V": 100 / 3.6}).stuck
    out = [f"### freight_18_9996, 100 km/h, friction {TRUE_LABEL}", ""]
    out += section("freight_18_9996", true, ms, {"V": 100 / 3.6},
                   note=f"DryFriction contacts held stuck ({len(stuck)}): {', '.join(stuck)}.")
    body = {TRUE_LABEL: ms}
    eom = fr.load_eom("smooth")
    for label, pv in FRICTION.items():
        ms = lg.modes(eom, {"V": 100 / 3.6, **pv}, labels=fr.LABELS)
        out += [f"### freight_18_9996, 100 km/h, friction {label}", ""]
        out += section("freight_18_9996", eom, ms, {"V": 100 / 3.6, **pv})
        body[label] = ms
    # the body modes: per body motion, the oscillatory mode of the largest share in it
    out += ["### freight_18_9996: body modes against the paper's Table 3", "",
            "Table 3 of the paper gives no modal frequencies; it lists the dominant frequencies of the "
            "measured and simulated time histories. At 100 km/h: 1.02 / 1.02 Hz (simulation / experiment) in "
            "the spring deflection Delta_cz11 (bounce), 0.98 / 0.97 Hz in the bolster-body roll Delta_theta1 and "
            "0.87 / 0.97 Hz in the yaw Delta_psi1 (hunting; rising with speed to 1.51 Hz at 150 km/h). "
            "Per body motion, the oscillatory mode of the largest kinetic-energy share in it "
            "(f_d in Hz, damping ratio in brackets; `overdamped`: only real eigenvalues carry it):", "",
            "| body motion | Table 3, 100 km/h (sim / exp) | " + " | ".join(body) + " |",
            "|---|---|" + "---|" * len(body)]
    ref = {"q1": "1.02 / 1.02 (Delta_cz11)", "q3": "0.98 / 0.97 (Delta_theta1)", "q4": "-",
           "q5": "0.87 / 0.97 (Delta_psi1)", "q2": "-"}
    for q in ("q1", "q2", "q3", "q4", "q5"):
        cells = []
        for ms in body.values():
            osc = [m for m in ms if m.kind == "oscillatory" and m.energy.get(q, 0.0) >= 0.3]
            if not osc:
                cells.append("overdamped")
                continue
            m = max(osc, key=lambda mm: mm.energy.get(q, 0.0))
            cells.append(f"{m.frequency:.2f} ({m.damping_ratio:.2f}): {m.name}")
        out.append(f"| {fr.LABELS[q]} | {ref[q]} | " + " | ".join(cells) + " |")
    out += ["", "With the smoothed law stuck (small amplitudes) the friction wedges lock the "
            "spring nests: body bounce and pitch become stiff 12-13 Hz modes, and the lightly damped body modes "
            "are the lateral/yaw ones at 0.97 and 1.17 Hz (the second is the hunting mode that goes unstable "
            "at 100 km/h), within 20 % of Table 3's roll and yaw frequencies (0.87-0.98 Hz). At larger "
            "amplitudes (describing function) bounce and pitch are overdamped; with sliding friction the body "
            "bounces on the springs at 2.1 Hz, well above Table 3's 1.02 Hz, which docs/studies/freight_results.md "
            "traces to the dip-passing frequency V/L_B = 1.11 Hz at 100 km/h rather than to a body mode.", ""]
    cs = fr.critical(eom)
    cs_true = fr.critical(true)
    out += ["", "Nonlinear critical speed: `python examples/freight_run.py ramp` runs the ramp-down method "
            "(`lagrange_gen.analysis.nonlinear_critical_speed`: a hunting cycle started at 130 km/h on smooth "
            "track, the speed lowered by 2 km/h every 3 s) and plots the cycle amplitude against speed with "
            "the linear critical speed (figures/freight_ramp.png).", ""]
    out += ["", f"Linear critical speed (`lg.critical_speed(eom, \"V\", (20/3.6, 250/3.6))`): true friction about "
            f"the stuck state {cs_true.speed * 3.6:.1f} km/h at {cs_true.frequency:.2f} Hz, mode {cs_true.mode.name}; "
            f"the smoothed law (stuck, v_f = 0.01 m/s) {cs.speed * 3.6:.1f} km/h at {cs.frequency:.2f} Hz, "
            f"mode {cs.mode.name}.", ""]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=HERE.parent / "docs" / "modes.md")
    a = ap.parse_args()
    lines = ["# Modes of the seed models", "",
             "Generated by `python examples/modes_tables.py` (do not edit by hand). Each table is "
             "`lg.modes(eom, params)`: the eigenvalues of the linearisation about the static "
             "equilibrium (half DOF as first-order states, inputs at zero), conjugate pairs folded, "
             "rigid-body zeros left out, sorted by natural frequency f_n = |lambda|/2pi. f_d = Im lambda/2pi "
             "is the damped frequency (`real`: a real eigenvalue, an overdamped or first-order mode), zeta = "
             "-Re lambda/|lambda|. The mode is named by its largest shares of the modal kinetic energy. "
             f"Modes above {FMAX:g} Hz are counted, not listed. The same table on the command line: "
             "`python -m lagrange_gen modes examples/MODEL.py`.", ""]
    fr = _freight_run()
    for name in SEEDS:
        t0 = time.perf_counter()
        lines += [f"## {name}", ""]
        if name == "freight_18_9996":
            lines += freight_section(fr)
        else:
            eom = lg.derive(lg.load_model(str(HERE / f"{name}.py")))
            ms = lg.modes(eom)
            lines += section(name, eom, ms)
        print(f"{name}: {time.perf_counter() - t0:.1f} s", flush=True)
    a.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
