"""``python -m lagrange_gen critical-speed MODEL.py --speed V --range LO,HI``: linear critical speed.

::

    python -m lagrange_gen critical-speed MODEL.py --speed V --range LO,HI [--params a=1] [--json]
                                                   [--plot FILE] [--grid N]

Prints the lowest speed in ``[LO, HI]`` at which a mode of the linearisation about the static
equilibrium becomes unstable, its frequency and the mode (dominant coordinates); says plainly
when no mode goes unstable in the range (or the model is already unstable at ``LO``). ``--plot``
draws frequency and damping of the modes against the speed with the crossing marked.
``--nonlinear COORD`` adds the ramp-down nonlinear critical speed (the model is compiled; a
cycle of ``COORD`` is started at ``HI`` and the speed lowered in ``--steps`` steps to ``LO``);
with ``--plot`` the figure is then the cycle amplitude against speed beside the linear value.
"""
from __future__ import annotations

import argparse
import json

import numpy as np

from lagrange_gen.common.errors import DataError, ModelError
from lagrange_gen.common.numbers import finite
from lagrange_gen.cli.modes import positive_hz

__all__ = ["add_arguments", "main", "parse_range"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``critical-speed`` arguments to ``parser``."""
    parser.add_argument("model", help="model file (Python, binds `model`)")
    parser.add_argument("--speed", default="V", help="name of the speed parameter (m/s; default V)")
    parser.add_argument("--range", dest="range_", metavar="LO,HI", required=True, help="speeds searched (m/s)")
    parser.add_argument("--params", default="", help="parameter overrides: name=value,name=value")
    parser.add_argument("--friction", choices=("stuck", "sliding"), default="stuck",
                        help="DryFriction contacts in the linearisation: held stuck where they can stick "
                             "(default) or sliding (docs/modes.md)")
    parser.add_argument("--grid", default="41", help="grid points that bracket the first crossing (default 41, at most 100000)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    parser.add_argument("--plot", metavar="FILE", default=None, help="figure of the modes against speed")
    parser.add_argument("--fmax", type=positive_hz, default=None, help="plot only modes up to this frequency (Hz, > 0)")
    parser.add_argument("--nonlinear", metavar="COORD", default=None,
                        help="also the nonlinear critical speed by ramp-down from HI to LO (compiles the model), "
                             "watching coordinate COORD")
    parser.add_argument("--kick", type=float, default=1e-3, help="initial displacement of COORD (default 1e-3)")
    parser.add_argument("--steps", default="40", help="speed steps of the ramp (default 40, at most 100000)")
    parser.add_argument("--segment", type=float, default=2.0, help="seconds per speed step (default 2)")
    parser.add_argument("--settle", type=float, default=10.0, help="seconds at HI before the ramp (default 10)")


def parse_range(text: str) -> tuple[float, float]:
    """``"LO,HI"`` -> ``(lo, hi)``, ``lo < hi``."""
    from lagrange_gen.cli.ranges import parse_number

    parts = text.replace(":", ",").split(",")
    if len(parts) != 2:
        raise DataError(f"--range: {text!r} is not LO,HI (two numbers, m/s)")
    lo, hi = (parse_number(p, f"--range {text!r}", w) for p, w in zip(parts, ("LO", "HI")))
    if not lo < hi:
        raise DataError(f"--range: need finite LO < HI, got {text!r}")
    return lo, hi


#: Sampling step (s) of the ramp-down runs.
RAMP_DT = 0.01


def _check_ramp(args: argparse.Namespace) -> None:
    """Refuse ramp options that cannot give an amplitude, naming the option."""
    from lagrange_gen.analysis.stability import MIN_SAMPLES

    if args.steps < 1:
        raise DataError(f"--steps must be >= 1, got {args.steps}")
    for opt, val in (("--segment", args.segment), ("--settle", args.settle)):
        if not finite(val, opt, DataError, what="time") >= MIN_SAMPLES * RAMP_DT:
            raise DataError(f"{opt} {val:g} s is shorter than {MIN_SAMPLES} steps of the ramp's {RAMP_DT:g} s sampling: "
                            f"an amplitude needs several periods; give {opt} of a few seconds (default "
                            f"{'2' if opt == '--segment' else '10'})")
    if finite(args.kick, "--kick", DataError, what="displacement") == 0:
        raise DataError(f"--kick must be a non-zero finite displacement of {args.nonlinear}, got {args.kick:g}: a "
                        f"limit cycle needs a start")


def main(args: argparse.Namespace) -> int:
    """Print the critical speed (or that there is none in the range); 0 on success."""
    from lagrange_gen.cli.options import parse_params
    from lagrange_gen.cli.modes import load_eom
    from lagrange_gen.analysis.modes import LinearPoint
    from lagrange_gen.analysis.stability import critical_speed, eigen_sweep, plot_sweep

    from lagrange_gen.cli.ranges import parse_count
    from lagrange_gen.common.safe_write import FIGURE_SUFFIXES, check_target, model_files
    from lagrange_gen.cli.modes import _save

    params = parse_params(args.params)
    lo, hi = parse_range(args.range_)
    args.grid = parse_count(args.grid, "--grid", low=2)
    args.steps = parse_count(args.steps, "--steps")
    if args.plot:
        check_target(args.plot, option="--plot", protected=model_files(args.model), suffixes=FIGURE_SUFFIXES,
                     what="the figure")
    eom = load_eom(args.model)
    lp = LinearPoint(eom, params, friction=args.friction)
    info: dict = {}
    if args.nonlinear:
        _check_ramp(args)
    try:
        cs = critical_speed(lp, args.speed, (lo, hi), n_grid=args.grid, info=info)
    except ModelError as exc:
        if "is not finite" not in str(exc):
            raise
        raise DataError(f"--range {args.range_}: {exc}") from None
    ramp = None
    if args.nonlinear:
        from lagrange_gen.builder.build import build
        from lagrange_gen.analysis.stability import nonlinear_critical_speed

        ramp = nonlinear_critical_speed(build(eom), args.speed, hi, lo, coordinate=args.nonlinear, params=params,
                                        perturbation={args.nonlinear: args.kick}, settle=args.settle,
                                        segment=args.segment, step=(hi - lo) / args.steps, dt=RAMP_DT)
    if args.json:
        out = {"model": eom.name, "parameter": args.speed, "range": [lo, hi], "params": params}
        out.update(cs.as_dict() if cs is not None else {"speed": None, "reason": info.get("reason")})
        if ramp is not None:
            out["nonlinear"] = ramp.as_dict()
        print(json.dumps(out, indent=1))
    elif cs is None:
        if info.get("reason") == "unstable_at_lo":
            print(f"no critical speed in [{lo:g}, {hi:g}] m/s: {eom.name} is already unstable at {args.speed} = "
                  f"{lo:g} (max Re lambda = {info['g_lo']:.4g} 1/s); lower LO")
        else:
            print(f"no critical speed in [{lo:g}, {hi:g}] m/s: every mode of {eom.name} stays stable "
                  f"(max Re lambda at {hi:g} = {info.get('g_hi', float('nan')):.4g} 1/s)")
    else:
        m = cs.mode
        print(f"linear critical speed of {eom.name}: {args.speed} = {cs.speed:.6g} m/s ({cs.speed * 3.6:.5g} km/h)")
        print(f"unstable mode: {m.frequency:.4g} Hz, {m.name}")
    if ramp is not None and not args.json:
        if ramp.reason == "no_cycle":
            print(f"nonlinear (ramp-down {hi:g} -> {lo:g}, {ramp.coordinate}): no limit cycle at {args.speed} = {hi:g}: "
                  f"the kick of {args.kick:g} decayed to {ramp.start_amplitude:.3g} in --settle {args.settle:g} s, so "
                  f"there is no nonlinear critical speed to find (start above the linear critical speed, or kick "
                  f"harder)")
        elif ramp.speed is None:
            print(f"nonlinear (ramp-down {hi:g} -> {lo:g}, {ramp.coordinate}): the cycle did not die "
                  f"(start amplitude {ramp.start_amplitude:.3g})")
        else:
            print(f"nonlinear critical speed (ramp-down, {ramp.coordinate} cycle dies): {ramp.speed:.4g} m/s "
                  f"({ramp.speed * 3.6:.4g} km/h)")
    if args.plot and ramp is not None:
        from lagrange_gen.analysis.stability import plot_ramp

        _save(args.plot, lambda tmp: plot_ramp(ramp, tmp, linear=cs.speed if cs is not None else None))
        if not args.json:
            print(f"figure: {args.plot}")
        return 0
    if args.plot:
        pad = 0.0
        sw = eigen_sweep(lp, args.speed, np.linspace(lo, hi + pad, max(args.grid, 41)))
        _save(args.plot, lambda tmp: plot_sweep(sw, tmp, critical=cs, fmax=args.fmax,
                                                title=f"{eom.name}: modes against {args.speed}", unit="(m/s)"))
        if not args.json:
            print(f"figure: {args.plot}")
    return 0
