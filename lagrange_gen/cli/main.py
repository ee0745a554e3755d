"""Command line: ``python -m lagrange_gen [build|simulate|inspect|fit|modes|critical-speed|sweep|warm|fmu] ...``.

``python -m lagrange_gen MODEL.py [--out DIR] [--no-cse]`` (a path first, no subcommand) builds:
it derives the equations, generates and compiles the module and prints a summary.
``simulate`` runs a model from the command line (inputs from a CSV with a ``t`` column, outputs
to a CSV).  Every other command lives in its own module, named in :data:`LAZY_COMMANDS` and
imported only when that command runs.  Errors are one line on stderr and a
non-zero exit code: 1 for every error lagrange_gen detects (bad model, bad data, bad option value, a
failed build), 2 only for a command line argparse cannot parse (its usage message).
"""
from __future__ import annotations

import argparse
import csv
import io
import sys
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from lagrange_gen.cli.options import parse_params
from lagrange_gen.common.choices import INTEGRATORS, INTERSAMPLE_MODES, cli_choices, cli_help
from lagrange_gen.common.errors import DataError, LagrangeGenError
from lagrange_gen.common.numbers import finite, positive

__all__ = ["main", "make_parser"]

#: Commands whose arguments and code live in their own module: ``add_arguments(parser)`` and ``main(args)``.
#: The module is imported only when its command runs (a missing optional dependency stays local to it).
LAZY_COMMANDS = {
    "inspect": ("lagrange_gen.derivation.inspection", "show the derived equations of a model"),
    "fit": ("lagrange_gen.cli.fit", "fit free parameters to measured data"),
    "modes": ("lagrange_gen.cli.modes", "modes of the linearised model (table, sweep, plot)"),
    "critical-speed": ("lagrange_gen.cli.critical_speed", "linear (and nonlinear) critical speed"),
    "sweep": ("lagrange_gen.cli.sweep", "run a parameter/seed sweep on Dask"),
    "warm": ("lagrange_gen.builder.warm", "compile the shared Cython modules ahead of first use"),
    "fmu": ("lagrange_gen.cli.fmu", "export an FMI 2.0 FMU (model exchange and co-simulation)"),
}
COMMANDS = ("build", "simulate", *LAZY_COMMANDS)


def _add_build_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", help="build directory (default: $LAGRANGE_GEN_BUILD_DIR or generated/)")
    p.add_argument("--no-cse", action="store_true", help="do not eliminate common subexpressions")
    p.add_argument("--no-jacobian", action="store_true", help="do not emit the analytic Jacobian")
    p.add_argument("--force", action="store_true", help="recompile even if the module is cached")
    _add_check_mass(p)


def _add_check_mass(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-check-mass", action="store_true",
                   help="do not refuse a mass matrix that is singular (e.g. at a coordinate singularity such as a "
                        "spherical pendulum's q = 0); derive(check_mass=False)")


def make_parser(active: str | None = None) -> argparse.ArgumentParser:
    """The argument parser with its subcommands.

    A command module of :data:`LAZY_COMMANDS` is imported only when ``active`` names its command.
    """
    parser = argparse.ArgumentParser(
        prog="python -m lagrange_gen",
        description="Lagrangian models to compiled simulation code. `python -m lagrange_gen MODEL.py` builds MODEL.py.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    b = sub.add_parser("build", help="derive, generate and compile a model (the default command)",
                       description="Derive the equations of MODEL.py, generate the Cython module and compile it.")
    b.add_argument("model", help="model file (Python, binds `model`)")
    _add_build_options(b)
    s = sub.add_parser("simulate", help="simulate a model; inputs from a CSV, results to a CSV",
                       description="Build (cached) and simulate MODEL.py; writes t, the coordinates and the outputs.")
    s.add_argument("model", help="model file")
    s.add_argument("--t-end", type=float, default=None, help="end time in s (default: the last time of --inputs)")
    s.add_argument("--dt", type=float, default=None,
                   help="output spacing in s (default: the --inputs file's own times, else 1e-3)")
    s.add_argument("--inputs", metavar="CSV", help="CSV with a column t and one column per model input")
    s.add_argument("--params", default="", help="parameter overrides: name=value,name=value")
    s.add_argument("--method", default="dopri5", choices=cli_choices(INTEGRATORS),
                   help=cli_help("integrator", INTEGRATORS))
    s.add_argument("--rtol", type=float, default=1e-6, help="relative tolerance (adaptive methods)")
    s.add_argument("--atol", type=float, default=1e-8, help="absolute tolerance (adaptive methods)")
    s.add_argument("--out", metavar="CSV", help="result CSV (default: print a summary only)")
    s.add_argument("--y0", default=None, metavar="Q..,QD..",
                   help="initial state: every coordinate, then every rate, comma-separated (default: rest at q = 0)")
    s.add_argument("--project", action="store_true",
                   help="project the initial state onto the model's implicit constraints (docs/constraints.md)")
    s.add_argument("--intersample", choices=cli_choices(INTERSAMPLE_MODES), default=None,
                   help=cli_help("how every input is joined between its samples (default: the model file's, else "
                                 "spline)", INTERSAMPLE_MODES))
    s.add_argument("--build-dir", metavar="DIR", help="build directory")
    _add_check_mass(s)
    for name, (modname, helptext) in LAZY_COMMANDS.items():
        p = sub.add_parser(name, help=helptext, description=f"{helptext[0].upper()}{helptext[1:]} ({modname}).")
        p.set_defaults(_module=modname)
        if active != name:
            p.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
            continue
        try:
            import importlib

            importlib.import_module(modname).add_arguments(p)
            if name == "inspect":
                _add_check_mass(p)
        except ImportError as exc:
            p.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
            p.set_defaults(_missing=f"{exc}")
    return parser


def _cmd_build(args) -> int:
    from lagrange_gen.builder.build import cached_summary, lookup_source, record_source  # light: no sympy, Cython or Jinja2

    t0 = time.perf_counter()
    settings = {"cse": not args.no_cse, "jacobian": not args.no_jacobian, "check_mass": not args.no_check_mass}
    meta = None if args.force else lookup_source(args.model, settings, out=args.out)
    if meta is not None:  # the model file and what it imports are unchanged: no derivation
        print(cached_summary(meta))
        print(f"  wall time {time.perf_counter() - t0:.2f} s")
        print(f"  import it: sys.path.insert(0, {str(Path(meta['module_path']).parent)!r}); import {meta['module_name']}")
        return 0
    from lagrange_gen.definition.loader import load_model
    from lagrange_gen.derivation.derive import derive
    from lagrange_gen.builder.build import build as _build

    model = load_model(args.model)
    eom = derive(model, check_mass=False if args.no_check_mass else None)
    td = time.perf_counter() - t0
    system = _build(eom, out=args.out, cse=not args.no_cse, jacobian=not args.no_jacobian, force=args.force)
    record_source(args.model, getattr(model, "local_sources", ()), settings, system, out=args.out)
    total = time.perf_counter() - t0
    print(system.summary())
    print(f"  derivation {td:.2f} s; wall time {total:.2f} s")
    print(f"  import it: sys.path.insert(0, {str(system.module_path.parent)!r}); import {system.module_name}")
    return 0


#: Most output samples ``simulate`` writes (100 million rows is about 10 GB of CSV).
MAX_SAMPLES = 1e8


def _samples(t0: float, t_end: float, dt: float, what: str) -> np.ndarray:
    """Output times ``t0, t0 + dt, ...`` up to ``t_end``; at least two of them."""
    steps = (t_end - t0) / dt * (1 + 1e-12) + 1e-9
    if not np.isfinite(steps) or steps > MAX_SAMPLES:
        raise DataError(f"{what} ({t_end - t0:g} s) at --dt {dt:g} s would be {steps:.3g} output samples, more "
                        f"than {MAX_SAMPLES:.0e}: check the time column's unit, or give --t-end or a larger --dt")
    n = int(np.floor(steps))
    if n < 1:
        raise DataError(f"--dt {dt:g} s is longer than {what} ({t_end - t0:g} s): give a smaller --dt")
    return np.arange(n + 1) * dt + t0


def _sim_times(args, tin: np.ndarray | None) -> np.ndarray:
    """The output times: the --inputs file's own (up to --t-end) unless --dt is given, else a grid of --dt."""
    if args.dt is None and tin is not None:
        t_end = finite(args.t_end, "--t-end", DataError, what="time") if args.t_end is not None else float(tin[-1])
        if t_end <= tin[0]:
            raise DataError(f"--t-end {t_end} must be after the first input time {tin[0]}")
        if t_end > tin[-1] * (1 + 1e-12) + 1e-12:
            raise DataError(f"--t-end {t_end} is beyond the last input time {tin[-1]}")
        t = tin[tin <= t_end * (1 + 1e-12) + 1e-12]
        if t.size < 2:
            raise DataError(f"--t-end {t_end} leaves fewer than two samples of --inputs")
        return t
    if args.dt is None:
        args.dt = 1e-3
    positive(args.dt, "--dt", DataError, what="time step")
    if args.t_end is not None:
        finite(args.t_end, "--t-end", DataError, what="time")
    if tin is None:
        if args.t_end is None:
            raise DataError("give --t-end (or --inputs)")
        if args.t_end <= 0:
            raise DataError(f"--t-end must be positive, got {args.t_end}")
        return _samples(0.0, args.t_end, args.dt, f"--t-end {args.t_end:g}")
    t_end = args.t_end if args.t_end is not None else float(tin[-1])
    if t_end <= tin[0]:
        raise DataError(f"--t-end {t_end} must be after the first input time {tin[0]}")
    if t_end > tin[-1] * (1 + 1e-12) + 1e-12:
        raise DataError(f"--t-end {t_end} is beyond the last input time {tin[-1]}")
    span = "the span of --inputs" if args.t_end is None else f"the time from {tin[0]:g} to --t-end"
    return _samples(float(tin[0]), min(t_end, float(tin[-1])), args.dt, span)


def _cmd_simulate(args) -> int:
    from lagrange_gen.definition.loader import load_model
    from lagrange_gen.derivation.derive import derive
    from lagrange_gen.builder.build import build as _build
    from lagrange_gen.common.csvio import read_table, require_inputs
    from lagrange_gen.runtime.simulate import simulate
    from lagrange_gen.common.safe_write import check_target, model_files

    params = parse_params(args.params)
    protected = {"the --inputs file": args.inputs, **model_files(args.model)}
    if args.out:
        check_target(args.out, option="--out", protected=protected, what="the result CSV")
    tab = read_table(args.inputs, time="t", min_rows=2) if args.inputs else None
    t = _sim_times(args, tab.column("t") if tab else None)
    model = load_model(args.model)
    if args.out:  # the files the model file imported as it ran (a sys.path it extended itself, too)
        for f in getattr(model, "local_sources", ()) or ():
            protected[f"the module {Path(f).name!r} that the model file imports"] = f
        check_target(args.out, option="--out", protected=protected, what="the result CSV")
    eom = derive(model, check_mass=False if args.no_check_mass else None)
    system = _build(eom, out=args.build_dir)
    if tab is not None:
        tin = tab.column("t")
        require_inputs(tab, system.inputs)
        if args.dt is None or (t.shape == tin.shape and np.allclose(t, tin, rtol=0, atol=1e-9 * args.dt)):
            inputs = {n: tab.column(n)[:t.size] for n in system.inputs}
            t = tin[:t.size]
        else:  # resample the inputs on the output times (cubic, or as --intersample holds them)
            from lagrange_gen.definition.inputs import resample
            from lagrange_gen.runtime.simulate import run_modes

            modes = dict(zip(system.inputs, run_modes(system, args.intersample)))
            inputs = {}
            for n in system.inputs:
                with np.errstate(over="ignore", invalid="ignore"):
                    try:
                        v = resample(tin, tab.column(n), modes[n], t)
                    except ValueError as exc:
                        v, why = None, str(exc)
                    else:
                        why = "its values are too large to interpolate"
                if v is None or not np.all(np.isfinite(v)):
                    raise DataError(f"{args.inputs}: input column {n!r} cannot be resampled on the output times "
                                    f"({' '.join(why.split())}): check its values, or give --dt equal to the file's step")
                inputs[n] = v
    else:
        if system.inputs:
            raise DataError(f"model {system.name!r} has inputs ({', '.join(system.inputs)}): give --inputs CSV")
        inputs = {}
    t0 = time.perf_counter()
    y0 = None
    if args.y0:
        try:
            y0 = [float(v) for v in args.y0.split(",")]
        except ValueError:
            raise DataError(f"--y0 {args.y0!r}: give numbers separated by commas (every coordinate, then every "
                            f"rate: {', '.join(system.coordinates)}, then their rates)") from None
    r = simulate(system, t, inputs=inputs, params=params, method=args.method, rtol=args.rtol, atol=args.atol,
                 intersample=args.intersample, y0=y0, project=args.project)
    el = time.perf_counter() - t0
    print(f"simulated {system.name} over {t[0]:g}..{t[-1]:g} s ({t.size} samples, {args.method}, "
          f"{r.stats['nsteps']} steps) in {el * 1e3:.1f} ms")
    if args.out:
        names = ["t"] + list(system.coordinates) + [f"{c}_dot" for c in system.coordinates] + list(system.outputs)
        cols = [t] + list(r.q) + list(r.qd) + [r.outputs[k] for k in system.outputs]
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(names)
        for row in np.array(cols).T:
            w.writerow([repr(float(v)) for v in row])
        _write_result(args.out, buf.getvalue())
        print(f"wrote {args.out}")
    return 0


def _write_result(out: str, text: str) -> None:
    """Write the result CSV (:func:`lagrange_gen.common.safe_write.write_atomic`); on a failure keep it elsewhere, named."""
    from lagrange_gen.common.safe_write import rescue, write_atomic

    try:
        write_atomic(out, lambda tmp: tmp.write_text(text, encoding="utf-8", newline=""))
    except OSError as exc:
        where = rescue(text, out)
        raise DataError(f"--out {out!r}: writing the result failed ({exc.strerror or exc}); it was saved to "
                        f"{where}") from None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] not in COMMANDS and not argv[0].startswith("-"):
        argv.insert(0, "build")
    parser = make_parser(argv[0] if argv else None)
    if not argv:
        parser.print_help()
        return 2
    args = parser.parse_args(argv)
    try:
        if args.command == "build":
            return _cmd_build(args)
        if args.command == "simulate":
            return _cmd_simulate(args)
        if getattr(args, "_missing", False):
            print(f"error: the {args.command!r} command needs {args._module}, which cannot be imported ({args._missing})",
                  file=sys.stderr)
            return 1
        import importlib

        return int(importlib.import_module(args._module).main(args) or 0)
    except LagrangeGenError as exc:
        msg = " ".join(str(exc).split()) if args.command != "build" or "compiler output" not in str(exc) else str(exc)
        print(f"error: {msg}", file=sys.stderr)
        return 1
    except (OSError, ValueError) as exc:
        print(f"error: {type(exc).__name__}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
