"""``python -m lagrange_gen sweep MODEL.py --grid V=60:150:10@km/h --seeds 20 --metric rms:S_cz11 ...``.

Runs :func:`lagrange_gen.sweeps.sweep.sweep` with a built-in ``run`` (:class:`MetricRun`): simulate
``--t-end`` seconds at the case's parameters and return statistics of outputs (or coordinates):
``rms`` (root mean square), ``max``, ``min``, ``absmax`` (max |x|), ``p2p`` (max - min), ``mean``.
Inputs are zero (``--inputs zero``) or random track irregularities (``--track SPECTRUM``), one
realisation per seed (:func:`track_inputs`).  Prints a table of the metrics' mean and standard
deviation over the seeds at every grid point; ``--plot FILE`` draws each metric against the first
grid axis with its mean +- std band; ``--out FILE`` (``.parquet``/``.nc``) keeps every case.
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from lagrange_gen.common.choices import INTEGRATORS, cli_choices, cli_help
from lagrange_gen.common.errors import DataError
from lagrange_gen.common.numbers import positive

__all__ = ["add_arguments", "main", "MetricRun", "parse_grid", "track_inputs", "STATISTICS"]

#: Statistics of a signal ``x`` over the simulation.
STATISTICS = {
    "rms": lambda x: float(np.sqrt(np.mean(np.square(x)))),
    "max": lambda x: float(np.max(x)),
    "min": lambda x: float(np.min(x)),
    "absmax": lambda x: float(np.max(np.abs(x))),
    "p2p": lambda x: float(np.max(x) - np.min(x)),
    "mean": lambda x: float(np.mean(x)),
}


def parse_grid(text: str, units: Mapping[str, str | None] | None = None,
               quantities: Mapping[str, str] | None = None) -> tuple[str, list[float]]:
    """``NAME=lo:hi:step`` (``hi`` included), ``NAME=a,b,c`` or ``NAME=lo:hi:step@UNIT`` -> (name, SI values).

    The shared parser :func:`lagrange_gen.cli.ranges.parse_axis`: finite values, a normal step, at most
    100 000 values, and ``@UNIT`` of the quantity of the parameter's declared unit (``units``).
    """
    from lagrange_gen.cli.ranges import parse_axis

    return parse_axis(text, "--grid", units, quantities)


def _parse_metric(text: str) -> tuple[str, str]:
    kind, sep, name = text.partition(":")
    if not sep or kind not in STATISTICS or not name:
        raise DataError(f"--metric {text!r}: write KIND:NAME with KIND one of {', '.join(STATISTICS)} "
                        f"and NAME an output or coordinate of the model")
    return kind, name


def _parse_seeds(text: str | None):
    from lagrange_gen.cli.ranges import MAX_POINTS, parse_count

    if text is None:
        return None
    if "," not in text:
        return parse_count(text, "--seeds")
    items = [s.strip() for s in text.split(",")]
    if len(items) > MAX_POINTS:
        raise DataError(f"--seeds: {len(items)} seeds, more than {MAX_POINTS}")
    seeds = [parse_count(s, "--seeds", low=0, high=2**63 - 1) for s in items]
    if len(set(seeds)) != len(seeds):
        raise DataError(f"--seeds {text!r}: a seed is given more than once")
    return seeds


def track_inputs(system, t: np.ndarray, speed: float, seed, spectrum: str, sigma: float | None,
                 params: Mapping[str, float]) -> dict[str, np.ndarray]:
    """Random track irregularities for every input of ``system``, one realisation per ``seed``.

    The model may declare where its inputs are: ``model.track_layout = {input: (rail, direction, xi)}``
    (``direction`` ``"vertical"`` or ``"alignment"``, ``xi`` the distance in m of the wheel behind the
    first one, a number or a parameter name).  Inputs on the same ``(rail, direction)`` see one profile,
    delayed by ``xi / speed``: ``u_j(t) = z(speed t - xi_j)``.  Without a layout (the documented
    limitation) every input gets its own independent vertical profile, without delays.
    The profiles are seeded by the children of ``SeedSequence(seed)``, one per rail and direction
    in sorted order.
    """
    from lagrange_gen import track

    layout = getattr(getattr(system.eom, "model", None), "track_layout", None) or {}
    pv = {n: float(system.defaults[i]) for n, i in system.param_index.items()}
    pv.update({k: float(v) for k, v in params.items() if k in pv})
    chans = {}
    for name in system.inputs:
        rail, direction, xi = layout.get(name, (name, "vertical", 0.0))
        if isinstance(xi, str):
            if xi not in pv:
                raise DataError(f"track_layout[{name!r}]: wheel position {xi!r} is not a parameter of the model")
            xi = pv[xi]
        chans[name] = (str(rail), str(direction), float(xi))
    positive(speed, "--track: the running speed", DataError, what="speed in m/s")
    keys = sorted({(r, d) for r, d, _ in chans.values()})
    xis = [x for _, _, x in chans.values()] or [0.0]
    x_range = (speed * t[0] - max(xis) - 1.0, speed * t[-1] - min(xis) + 1.0)
    children = np.random.SeedSequence(seed if seed is not None else 0).spawn(len(keys))
    nyq = math.pi / (speed * float(np.median(np.diff(t)))) * (1 - 1e-9)
    profiles = {}
    for key, ss in zip(keys, children):
        psd = track.track_psd(spectrum, "alignment" if key[1].startswith("align") else "vertical")
        profiles[key] = track.random_profile(psd, x_range, sigma=sigma, seed=ss, max_wavenumber=nyq)
    return {name: profiles[(r, d)](speed * t - xi) for name, (r, d, xi) in chans.items()}


@dataclass
class MetricRun:
    """The CLI's ``run(system, params, seed)``: simulate and return statistics of signals."""

    metrics: list
    t_end: float
    dt: float = 1e-3
    method: str = "dopri5"
    track: str | None = None
    sigma: float | None = None
    speed_param: str = "V"
    speed: float | None = None
    fixed: dict = field(default_factory=dict)

    def __call__(self, system, params: Mapping, seed) -> dict:
        from lagrange_gen.runtime.simulate import simulate

        p = {**self.fixed, **params}
        t = np.arange(int(round(self.t_end / self.dt)) + 1) * self.dt
        inputs = {n: np.zeros_like(t) for n in system.inputs}
        if self.track and system.inputs:
            speed = self.speed
            if self.speed_param in p:
                speed = float(p[self.speed_param])
            elif speed is None and self.speed_param in system.param_index:
                speed = float(system.defaults[system.param_index[self.speed_param]])
            if speed is None:
                raise DataError(f"--track needs the running speed: a grid axis or parameter {self.speed_param!r}, "
                                f"or --speed")
            inputs = track_inputs(system, t, speed, seed, self.track, self.sigma, p)
        model_params = {k: v for k, v in p.items() if k in system.param_index}
        r = simulate(system, t, inputs=inputs, params=model_params, method=self.method)
        out = {}
        for kind, name in self.metrics:
            if name in r.outputs:
                x = r.outputs[name]
            elif name in system.coordinates:
                x = r.q[system.coordinates.index(name)]
            else:
                raise DataError(f"--metric {kind}:{name}: {name!r} is neither an output nor a coordinate of "
                                f"{system.name!r} (outputs: {', '.join(system.outputs) or 'none'})")
            out[f"{kind}:{name}"] = STATISTICS[kind](np.asarray(x))
        return out


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``sweep``."""
    p.add_argument("model", help="model file (Python, binds `model`)")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=SPEC",
                   help="grid axis: NAME=lo:hi:step (hi included) or NAME=a,b,c, optionally @UNIT (V=60:150:10@km/h "
                        "gives m/s); repeat for more axes (cartesian product)")
    p.add_argument("--seeds", metavar="N|LIST", help="number of seeds (0..N-1) or a list 1,2,5 (default: none)")
    p.add_argument("--metric", action="append", default=[], metavar="KIND:NAME",
                   help=f"a metric, KIND one of {', '.join(STATISTICS)}, NAME an output or coordinate; repeatable")
    p.add_argument("--t-end", type=float, default=5.0, help="simulated time per case in s (default 5)")
    p.add_argument("--dt", type=float, default=1e-3, help="output spacing in s (default 1e-3)")
    p.add_argument("--method", default="dopri5", choices=cli_choices(INTEGRATORS),
                   help=cli_help("integrator", INTEGRATORS))
    p.add_argument("--params", default="", help="fixed parameter overrides for every case: name=value,...")
    p.add_argument("--inputs", default="zero", choices=["zero", "track"],
                   help="model inputs: zero (default) or random track irregularities (see --track)")
    p.add_argument("--track", metavar="SPECTRUM",
                   help="random track irregularities from SPECTRUM (paper, fra1..fra6, german-low, german-high), "
                        "one realisation per seed; implies --inputs track")
    p.add_argument("--sigma", type=float, help="standard deviation of the irregularities in m (default: the spectrum's)")
    p.add_argument("--speed-param", default="V", help="grid axis or parameter that is the running speed, m/s (default V)")
    p.add_argument("--speed", type=float, help="running speed in m/s when no grid axis or parameter gives it")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler (tcp://host:port); default: a local cluster")
    p.add_argument("--workers", type=int, help="worker processes of the local cluster (default: CPU count)")
    p.add_argument("--batch", type=int, default=1, help="cases per Dask task (default 1; more for short cases)")
    p.add_argument("--serial", action="store_true", help="no Dask: run the cases in this process")
    p.add_argument("--out", metavar="FILE", help="every case to FILE (.csv, .parquet or .nc)")
    p.add_argument("--resume", action="store_true", help="skip the cases --out already holds (status ok)")
    p.add_argument("--plot", metavar="FILE", help="each metric against the first grid axis, mean +- std over seeds")
    p.add_argument("--progress", action="store_true", default=None, help="show a progress bar (default: on a terminal)")


def summary(df, axes: list[str], metrics: list[str]) -> str:
    """Mean and standard deviation over the seeds of every metric at every grid point, as text."""
    ok = df[df["status"] == "ok"]
    g = ok.groupby(axes, sort=True)[metrics]
    mean, std, cnt = g.mean(), g.std(ddof=1), g.count()
    head = [*axes, "n"] + [f"{m} mean" for m in metrics] + [f"{m} std" for m in metrics]
    rows = []
    for key in mean.index:
        k = key if isinstance(key, tuple) else (key,)
        rows.append([f"{v:.6g}" for v in k] + [str(int(cnt.loc[key].iloc[0]))]
                    + [f"{mean.loc[key, m]:.6g}" for m in metrics] + [f"{std.loc[key, m]:.3g}" for m in metrics])
    width = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(head, width))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(r, width)) for r in rows]
    return "\n".join(lines)


def plot(df, axes: list[str], metrics: list[str], path: str) -> None:
    """Each metric against ``axes[0]``: mean over seeds with a +- std band, one line per other-axes point."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = df[df["status"] == "ok"]
    fig, axs = plt.subplots(len(metrics), 1, figsize=(6.4, 2.6 * len(metrics) + 0.6), squeeze=False)
    others = axes[1:]
    groups = ok.groupby(others, sort=True) if others else [((), ok)]
    for ax, m in zip(axs[:, 0], metrics):
        for key, sub in groups:
            g = sub.groupby(axes[0], sort=True)[m]
            x, mu, sd = g.mean().index.to_numpy(float), g.mean().to_numpy(), g.std(ddof=1).fillna(0).to_numpy()
            k = key if isinstance(key, tuple) else (key,)
            label = ", ".join(f"{a}={v:g}" for a, v in zip(others, k)) or None
            line, = ax.plot(x, mu, marker="o", ms=3, label=label)
            ax.fill_between(x, mu - sd, mu + sd, color=line.get_color(), alpha=0.25, lw=0)
        ax.set_ylabel(m)
        ax.grid(alpha=0.3)
        if others:
            ax.legend(fontsize=7)
    axs[-1, 0].set_xlabel(f"{axes[0]} (SI)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _check_options(args, info: Mapping, grid: Mapping[str, list]) -> dict:
    """The checks of ``--params``, ``--speed-param``, ``--seeds`` and ``--inputs`` against the model (before the work)."""
    from lagrange_gen.cli.options import parse_params
    from lagrange_gen.definition.units import same_dimension

    fixed = parse_params(args.params)
    unknown = [k for k in fixed if k not in info]
    if unknown:
        from lagrange_gen.common.csvio import close_match

        hints = [f"{k!r}" + (f" (did you mean {m!r}?)" if (m := close_match(k, list(info))) else "") for k in unknown]
        raise DataError(f"--params: {', '.join(hints)} is not a parameter of {args.model} (parameters: "
                        f"{', '.join(sorted(info))})")
    both = [k for k in fixed if k in grid]
    if both:
        raise DataError(f"--params {', '.join(both)}: also a --grid axis; give each parameter in one of them")
    sp_name = args.speed_param
    unit = getattr(info.get(sp_name), "unit", None)
    if unit is not None:
        try:
            ok = same_dimension(unit, "m/s")
        except Exception:  # noqa: BLE001 - the model's unit parsed when it loaded
            ok = True
        if not ok:
            raise DataError(f"--speed-param {sp_name}: {sp_name!r} is in {unit!r}, not a speed; name the parameter "
                            f"(or grid axis) that is the running speed in m/s")
    if args.speed is not None:
        positive(args.speed, "--speed", DataError, what="running speed in m/s")
    return fixed


def _warnings(args, model, seeds, track) -> None:
    """Warn of sweeps that run but cannot mean what was asked."""
    inputs = [getattr(f, "func", f) for f in model.u]
    inputs = [getattr(f, "__name__", str(f)) for f in inputs]
    if seeds is not None and track is None:
        n = seeds if isinstance(seeds, int) else len(seeds)
        print(f"warning: --seeds {args.seeds} without random inputs (--track): the seed reaches no input, so "
              f"the {n} seeds of each grid point run the same case", file=sys.stderr)
    if track is None and inputs:
        layout = " (it declares a track_layout)" if getattr(model, "track_layout", None) else ""
        print(f"warning: {args.model} has inputs ({', '.join(map(str, inputs))}){layout} and --inputs zero holds "
              f"them at 0: a model at rest stays at rest; give --track SPECTRUM for track irregularities",
              file=sys.stderr)


def _write_plot(df, axes, names, target) -> None:
    from lagrange_gen.common.safe_write import write_atomic

    write_atomic(target, lambda tmp: plot(df, axes, names, str(tmp)))


def main(args) -> int:
    """Run the sweep, print the summary, write ``--out`` and ``--plot``."""
    from lagrange_gen.definition.loader import load_model
    from lagrange_gen.common.safe_write import FIGURE_SUFFIXES, TABLE_SUFFIXES, check_all, model_files
    from lagrange_gen.sweeps.sweep import sweep

    if not args.grid:
        raise DataError("sweep: give at least one --grid NAME=lo:hi:step")
    if not args.metric:
        raise DataError("sweep: give at least one --metric KIND:NAME (e.g. rms:acc)")
    positive(args.t_end, "--t-end", DataError, what="time")
    positive(args.dt, "--dt", DataError, what="time step")
    if not args.dt < args.t_end:
        raise DataError(f"--dt ({args.dt:g} s) must be shorter than --t-end ({args.t_end:g} s)")
    if args.t_end / args.dt > 1e8:
        raise DataError(f"--t-end {args.t_end:g} s at --dt {args.dt:g} s is more than 1e8 samples per case")
    if args.workers is not None and not 1 <= args.workers <= 4096:
        raise DataError(f"--workers {args.workers}: give a positive number of worker processes")
    if args.batch < 1:
        raise DataError(f"--batch {args.batch}: give a positive number of cases per task")
    metrics = [_parse_metric(m) for m in args.metric]
    protected = model_files(args.model)
    check_all([(args.out, "--out", TABLE_SUFFIXES), (args.plot, "--plot", FIGURE_SUFFIXES)], protected)
    model = load_model(args.model)
    info = dict(model.parameter_info)
    units = {k: p.unit for k, p in info.items()}
    grid: dict = {}
    for g in args.grid:
        name, vals = parse_grid(g, units, {args.speed_param: "m/s"})
        if name in grid:
            raise DataError(f"--grid {name}: the axis is given more than once")
        grid[name] = vals
    unknown = [a for a in grid if a not in info and a != args.speed_param]
    if unknown:
        raise DataError(f"--grid {', '.join(unknown)}: not a parameter of {args.model} (parameters: "
                        f"{', '.join(sorted(info))}) nor the speed (--speed-param {args.speed_param})")
    fixed = _check_options(args, info, grid)
    seeds = _parse_seeds(args.seeds)
    track = args.track or ("paper" if args.inputs == "track" else None)
    _warnings(args, model, seeds, track)
    run = MetricRun(metrics=metrics, t_end=args.t_end, dt=args.dt, method=args.method, track=track,
                    sigma=args.sigma, speed_param=args.speed_param, speed=args.speed, fixed=fixed)
    client = "serial" if args.serial else args.scheduler
    df = sweep(args.model, grid=grid, run=run, seeds=seeds, client=client, out=args.out,
               resume=args.resume, workers=args.workers, progress=args.progress, batch=args.batch)
    names = [f"{k}:{n}" for k, n in metrics]
    bad = df[df["status"] != "ok"]
    n_ok = len(df) - len(bad)
    print(f"sweep of {args.model}: {len(df)} cases, {n_ok} ok, {len(bad)} failed")
    if n_ok:
        print(summary(df, list(grid), names))
    for _, r in bad.head(5).iterrows():
        where = ", ".join(f"{a}={r[a]:g}" for a in grid)
        print(f"  failed: case {r['case']} ({where}, seed {r['seed']}): {r['error']}", file=sys.stderr)
    if args.out:
        print(f"wrote {args.out}")
    if args.plot and n_ok:
        _write_plot(df, list(grid), names, args.plot)
        print(f"wrote {args.plot}")
    return 0 if n_ok == len(df) else 1
