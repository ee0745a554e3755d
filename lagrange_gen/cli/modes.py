"""``python -m lagrange_gen modes MODEL.py``: the modes table, an eigenvalue sweep, figures.

::

    python -m lagrange_gen modes MODEL.py [--params a=1,b=2] [--sweep V=10:60:2] [--plot FILE]
                                          [--json] [--fmax HZ] [--q0 0,0.01,...]

Without ``--sweep``: the modes of the linearisation about the static equilibrium at the given
parameters (natural and damped frequency, damping ratio, dominant coordinates by kinetic-energy
share). With ``--sweep NAME=LO:HI:STEP``: the same at each value, a summary (least damped mode
per value) and, with ``--plot``, damped frequency and damping ratio against the parameter and the
root locus. ``--plot`` without ``--sweep`` draws the mode shapes' energy shares.
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from lagrange_gen.common.errors import DataError

__all__ = ["add_arguments", "main", "parse_sweep", "load_eom", "positive_hz"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``modes`` arguments to ``parser``."""
    parser.add_argument("model", help="model file (Python, binds `model`)")
    parser.add_argument("--params", default="", help="parameter overrides: name=value,name=value")
    parser.add_argument("--friction", choices=("stuck", "sliding"), default="stuck",
                        help="DryFriction contacts in the linearisation: held stuck where they can stick "
                             "(default) or sliding (docs/modes.md)")
    parser.add_argument("--sweep", metavar="NAME=LO:HI:STEP", default=None,
                        help="sweep one parameter, e.g. V=10:60:2 (HI included; V=36:216:36@km/h converts to SI; "
                             "at most 100000 values)")
    parser.add_argument("--plot", metavar="FILE", default=None,
                        help="write a figure (.png/.pdf/.svg; never onto the model or a module it imports)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--fmax", type=positive_hz, default=None,
                        help="list/plot only modes up to this natural frequency (Hz, > 0)")
    parser.add_argument("--q0", default=None, help="start of the equilibrium search: n comma-separated values")


def positive_hz(text: str) -> float:
    """An ``--fmax`` value: a finite frequency > 0 in Hz (argparse names the option on error)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (Hz)") from None
    if not (np.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite frequency > 0 (Hz): it keeps the modes up to it")
    return v


def parse_sweep(text: str, units=None) -> tuple[str, np.ndarray]:
    """``"V=10:60:2"`` -> ``("V", [10, 12, ..., 60])`` (``HI`` included when on the step; ``@UNIT`` converts to SI).

    The shared parser :func:`lagrange_gen.cli.ranges.parse_axis` (finite values, a normal step, at most
    100 000 values, a unit of the parameter's quantity).
    """
    from lagrange_gen.cli.ranges import parse_axis

    if "=" not in text or len(text.split("=", 1)[1].split("@", 1)[0].split(":")) != 3:
        raise DataError(f"--sweep: {text!r} is not NAME=LO:HI:STEP (e.g. V=10:60:2)")
    name, vals = parse_axis(text, "--sweep", units)
    return name, np.asarray(vals, dtype=float)


def load_eom(path: str):
    """Load and derive a model file."""
    from lagrange_gen.definition.loader import load_model
    from lagrange_gen.derivation.derive import derive

    return derive(load_model(path))


def parse_q0(text: str | None, n: int):
    """The ``--q0`` values (None when not given)."""
    if not text:
        return None
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise DataError(f"--q0: {text!r} is not a comma-separated list of numbers") from None
    if len(vals) != n:
        raise DataError(f"--q0 needs {n} values (one per coordinate), got {len(vals)}")
    return np.array(vals)


def _plot_energy(mode_list, path, title: str) -> None:
    from lagrange_gen.analysis.stability import _plt

    plt = _plt()
    ms = mode_list[:12]
    coords = sorted({c for m in ms for c, e in m.energy.items() if e >= 0.05})
    fig, ax = plt.subplots(figsize=(max(6, 0.55 * len(ms) + 3), 4.5))
    bottom = np.zeros(len(ms))
    for c in coords:
        vals = np.array([max(m.energy.get(c, 0.0), 0.0) for m in ms])
        ax.bar(range(len(ms)), vals, bottom=bottom, label=c)
        bottom += vals
    ax.set_xticks(range(len(ms)))
    ax.set_xticklabels([f"{m.natural_frequency:.3g} Hz\nzeta {m.damping_ratio:.2f}" for m in ms], fontsize=7)
    ax.set_ylabel("kinetic-energy share")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _save(target: str, draw) -> None:
    """Draw a figure into a temporary file beside ``target``, then rename it (:mod:`lagrange_gen.common.safe_write`)."""
    from lagrange_gen.common.safe_write import write_atomic

    write_atomic(target, lambda tmp: draw(str(tmp)))


def main(args: argparse.Namespace) -> int:
    """Print the modes (or the sweep); 0 on success."""
    from lagrange_gen.cli.options import parse_params
    from lagrange_gen.analysis.modes import LinearPoint, mode_table
    from lagrange_gen.analysis.stability import STABILITY_RTOL, eigen_sweep, plot_sweep

    from lagrange_gen.common.safe_write import FIGURE_SUFFIXES, check_target, model_files

    params = parse_params(args.params)
    if args.plot:
        check_target(args.plot, option="--plot", protected=model_files(args.model), suffixes=FIGURE_SUFFIXES,
                     what="the figure")
    eom = load_eom(args.model)
    info = getattr(eom.model, "parameter_info", None) or {}
    sweep = parse_sweep(args.sweep, {k: p.unit for k, p in dict(info).items()}) if args.sweep else None
    lp = LinearPoint(eom, params, q0=parse_q0(args.q0, eom.n), friction=args.friction)
    fmax = args.fmax

    def keep(ms):
        return [m for m in ms if fmax is None or m.natural_frequency <= fmax]

    if sweep is None:
        ms = keep(lp.modes())
        if args.json:
            print(json.dumps({"model": eom.name, "params": params, "modes": [m.as_dict() for m in ms]}, indent=1))
        else:
            print(f"model {eom.name}: {len(lp.coordinates)} coordinates ({len(lp.half_index)} half DOF), "
                  f"{len(ms)} modes (rigid-body modes left out)")
            print(mode_table(ms))
        if args.plot:
            _save(args.plot, lambda tmp: _plot_energy(ms, tmp, f"{eom.name}: modes"))
            if not args.json:
                print(f"figure: {args.plot}")
        return 0
    name, values = sweep
    sw = eigen_sweep(lp, name, values)
    sw.modes = [keep(ms) for ms in sw.modes]
    if args.json:
        print(json.dumps({"model": eom.name, "params": params, **sw.as_dict()}, indent=1))
    else:
        print(f"model {eom.name}: modes against {name} ({values.size} values); least damped mode per value")
        print(f"{name:>10}  {'zeta_min':>9}  {'f_d (Hz)':>9}  {'Re (1/s)':>10}  mode")
        for v, ms in zip(sw.values, sw.modes):
            if not ms:
                print(f"{v:10.4g}  (no modes)")
                continue
            m = min(ms, key=lambda mm: mm.damping_ratio)
            flag = "  UNSTABLE" if m.eigenvalue.real > STABILITY_RTOL * abs(m.eigenvalue) else ""
            print(f"{v:10.4g}  {m.damping_ratio:9.4f}  {m.frequency:9.4g}  {m.eigenvalue.real:10.4g}  {m.name}{flag}")
    if args.plot:
        _save(args.plot, lambda tmp: plot_sweep(sw, tmp, fmax=fmax, title=f"{eom.name}: modes against {name}"))
        if not args.json:
            print(f"figure: {args.plot}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    from lagrange_gen.cli.main import main as _main

    sys.exit(_main(["modes", *sys.argv[1:]]))
