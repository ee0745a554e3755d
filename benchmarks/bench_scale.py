"""Scale benchmark (issue 16, targets 4 and 5): cost of each stage against model size, growth
exponents and peak memory.

Families:

- ``chain``: n equal masses in a line, each joined to the next by a spring and a damper, the
  first to a moving base (input ``w``): M diagonal and constant, K and C tridiagonal
  (nnz(K) = nnz(C) = 3n - 2), linear.
- ``pendulum``: the n-link planar pendulum of ``bench_runtime.py`` (full state-dependent M,
  nonlinear).
- ``track`` (hook): the modal track models of ``benchmarks/bench_track.py`` when that file
  exists: its ``scale_model(n) -> lagrange_gen.Model`` if defined, else
  ``vehicle_track(n, "pads")`` (n degrees of freedom); every input of the model gets the
  chain's base signal, and the run is 1 s (``run_simulated_s``: the contacts must stay on the
  rail).  Skipped (with a note) while the file does not exist.

For each (family, n) a fresh Python process (so that its peak resident memory is that model's)
measures: derivation (``lg.derive``), generation and compile (``lg.build(force=True)``, cold),
microseconds per right-hand-side call from Python, and a 10 s DOPRI5 run (track: 1 s) at rtol 1e-6,
atol 1e-8 (inputs: a 1 mm, 2 Hz sine; pendulum: all links at 0.1 rad, at rest).
Memory: the process's peak RSS after derivation and after generation (``getrusage(RUSAGE_SELF)``;
Cython runs in-process, so the generation figure includes it) and the peak RSS of the compiler
(``getrusage(RUSAGE_CHILDREN)``: the largest gcc process).  The growth exponent of a stage is
the slope of log(cost) against log(n) by least squares over the sizes measured; for the linear
families also the slope of the rhs cost against nnz(K) + nnz(C).

Targets checked (``"targets"`` in the JSON): the 300-DOF chain builds (derive + generate +
compile) in under 60 s cold; its rhs cost grows at most linearly in nnz(K) + nnz(C); no stage
of any model needs more than 4 GB.  The figures depend on the machine's load: ``load_avg`` is
recorded per model.

Run (the whole study, as in ``docs/benchmarks.md``)::

    python benchmarks/bench_scale.py --plot docs/figures/bench_scale.png > scale.json

Options: ``--chain 10 30 100 300 --pendulum 10 20 30 [--track 10 30 100 300] --timeout 1800
[--freight]``; ``--freight`` adds the freight car's CLI cold build and cache hit (wall and CPU
seconds of the whole process); ``--markdown`` prints the table of ``docs/benchmarks.md``
instead of the JSON; ``--from FILE`` re-renders a saved JSON document (table, figure, targets).
Prints one JSON document (``docs/results/benchmarks.json`` keeps one under
``"scale"``).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _growth import growth_exponent  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
T_END, RTOL, ATOL = 10.0, 1e-6, 1e-8
FAMILIES = ("chain", "pendulum", "track")
TRACK_T_END = 1.0  #: the track family's run (s): at 300 km/h the contacts cover 83 m of the 90 m rail
BUILD_TARGET_S, MEMORY_TARGET_MB = 60.0, 4096.0


def chain(n: int):
    """n masses in a line on springs and dampers, the first on a moving base ``w``."""
    import lagrange_gen as lg

    m = lg.Model(f"scale_chain{n}")
    t = m.t
    mass, k, c = m.parameters(m=10.0, k=1.0e4, c=5.0)
    zs = m.coordinates([f"z{i}" for i in range(n)])
    w = m.input("w")
    m.kinetic_energy = sum(mass * z.diff(t) ** 2 for z in zs) / 2
    m.element("base", deflection=zs[0] - w, stiffness=k, damping=c)
    for i in range(1, n):
        m.element(f"s{i}", deflection=zs[i] - zs[i - 1], stiffness=k, damping=c)
    return m


def track_model(n: int):
    """The modal track model of ``benchmarks/bench_track.py`` with n coordinates: its
    ``scale_model(n)`` if it has one, else ``vehicle_track(n, "pads")`` (a bogie on a modal rail
    on 150 discrete pads, two moving Hertz contacts; n = 4 + rail modes)."""
    import bench_track

    if hasattr(bench_track, "scale_model"):
        return bench_track.scale_model(n)
    return bench_track.vehicle_track(n, "pads")[0]


def _maxrss_mb(who: int) -> float:
    return resource.getrusage(who).ru_maxrss / 1024.0  # Linux: kB


def measure_one(family: str, n: int) -> dict:
    """All stages for one model, in this process (run it in a fresh one)."""
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import lagrange_gen as lg

    out: dict = {"family": family, "n": n}
    if family == "chain":
        model = chain(n)
    elif family == "track":
        model = track_model(n)
    else:
        from bench_runtime import pendulum

        model = pendulum(n)
    t0 = time.perf_counter()
    eom = lg.derive(model)
    out["derive_s"] = time.perf_counter() - t0
    out["rss_derive_mb"] = _maxrss_mb(resource.RUSAGE_SELF)
    if eom.is_linear():
        from lagrange_gen.derivation.reduce import numeric_matrix

        out["nnz_K"] = int(np.count_nonzero(numeric_matrix(eom, eom.K)))
        out["nnz_C"] = int(np.count_nonzero(numeric_matrix(eom, eom.C)))
    print(json.dumps(out), file=sys.stderr, flush=True)  # partial row: kept if the compile times out
    t1 = time.perf_counter()
    s = lg.build(eom, force=True)
    out["build_call_s"] = time.perf_counter() - t1
    out["rss_generate_compile_mb"] = _maxrss_mb(resource.RUSAGE_SELF)
    out["rss_compiler_mb"] = _maxrss_mb(resource.RUSAGE_CHILDREN)
    out.update(generate_s=s.timings["generate"], compile_s=s.timings["compile"], ops_after=s.ops_after,
               mass_kind=s.info["mass_kind"], nx=s.nx)
    out["build_s"] = out["derive_s"] + out["generate_s"] + out["compile_s"]
    rng = np.random.default_rng(0)
    x = rng.normal(size=s.nx) * 0.01
    nw = len(s.inputs)
    w, z, buf = np.full(nw, 1e-3), np.zeros(nw), np.empty(s.nx)
    f = s.module.rhs
    args = (0.1, x, s.defaults, w, z, z, buf)
    f(*args)
    number = 2000
    out["rhs_us"] = min(timeit.repeat(lambda: f(*args), number=number, repeat=5)) / number * 1e6
    t_end = TRACK_T_END if family == "track" else T_END  # the contacts stay on the 90 m rail
    out["run_simulated_s"] = t_end
    t = np.linspace(0.0, t_end, int(t_end * 1000) + 1)
    if family == "pendulum":
        inputs = {}
        y0 = np.r_[np.full(s.n, 0.1), np.zeros(s.nf)]
    else:
        inputs = {k: 1e-3 * np.sin(2 * np.pi * 2.0 * t) for k in s.inputs}
        y0 = np.zeros(s.nx)
    lg.simulate(s, t[:11], inputs={k: v[:11] for k, v in inputs.items()}, y0=y0, rtol=RTOL, atol=ATOL)  # warm imports
    t1 = time.perf_counter()
    r = lg.simulate(s, t, inputs=inputs, y0=y0, rtol=RTOL, atol=ATOL)
    out["run_10s_s"] = time.perf_counter() - t1
    out["run_steps"] = int(r.stats["nsteps"])
    out["load_avg"] = os.getloadavg()[0]
    return out


STAGES = ("derive_s", "generate_s", "compile_s", "build_s", "rhs_us", "run_10s_s", "rss_generate_compile_mb",
          "rss_compiler_mb")


def exponents(rows: list[dict]) -> dict:
    """Growth exponents per stage (cost ~ n^p), and for linear models rhs ~ (nnz K + nnz C)^p."""
    ns = [r["n"] for r in rows]
    out = {k: growth_exponent(ns, [r.get(k) for r in rows]) for k in STAGES}
    if rows and "nnz_K" in rows[0]:
        out["rhs_us_vs_nnz_KC"] = growth_exponent([r["nnz_K"] + r["nnz_C"] for r in rows], [r["rhs_us"] for r in rows])
    return out


def plot(results: dict, path: Path) -> str:
    """One PNG: per family (a row), the stage times (left) and the rhs cost and peak memory
    (right) against n on log-log axes, the fitted exponents in the legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fams = [f for f, rows in results.items() if any("error" not in r for r in rows)]  # rows: the finished
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(max(len(fams), 1), 2, figsize=(11, 3.6 * max(len(fams), 1)), squeeze=False)
    for ax, fam in zip(axes, fams):
        rows = [r for r in results[fam] if "error" not in r]
        ns = [r["n"] for r in rows]
        ex = exponents(rows)
        for k, lab in (("derive_s", "derive"), ("generate_s", "generate"), ("compile_s", "compile"),
                       ("build_s", "cold build"), ("run_10s_s", "10 s run")):
            e = ex.get(k)
            ax[0].loglog(ns, [r[k] for r in rows], "o-", label=f"{lab} (n^{e:.2f})" if e is not None else lab)
        if fam == "chain":
            ax[0].axhline(BUILD_TARGET_S, color="k", ls=":", lw=1, label="target: build < 60 s at n = 300")
        ax[0].set_xlabel("n (degrees of freedom)")
        ax[0].set_ylabel("wall seconds")
        ax[0].set_title(f"{fam}: stage times")
        ax[0].legend(fontsize=7)
        ax[0].grid(True, which="both", alpha=0.3)
        e = ex.get("rhs_us")
        ax[1].loglog(ns, [r["rhs_us"] for r in rows], "o-", label=f"rhs call, us (n^{e:.2f})" if e is not None else "rhs call, us")
        ax[1].loglog(ns, [r["rss_generate_compile_mb"] for r in rows], "s--", label="peak RSS lagrange_gen, MB")
        ax[1].loglog(ns, [r["rss_compiler_mb"] for r in rows], "^--", label="peak RSS gcc, MB")
        stopped = [r for r in results[fam] if r.get("peak_rss_seen_mb")]
        if stopped:
            ax[1].loglog([r["n"] for r in stopped], [r["peak_rss_seen_mb"] for r in stopped], "rx", ms=9,
                         label="peak RSS seen, stopped at timeout, MB")
        ax[1].axhline(MEMORY_TARGET_MB, color="k", ls=":", lw=1, label="4 GB limit")
        ax[1].set_xlabel("n (degrees of freedom)")
        ax[1].set_title(f"{fam}: rhs cost and memory")
        ax[1].legend(fontsize=7)
        ax[1].grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return str(path)


def targets(results: dict) -> dict:
    """The issue-16 targets 4 and 5 against the measured rows."""
    chain300 = [r for r in results.get("chain", []) if r.get("n") == 300 and "error" not in r]
    ok = [r for rows in results.values() for r in rows if "error" not in r]
    peaks = [max(r["rss_generate_compile_mb"], r["rss_compiler_mb"]) for r in ok]
    peaks += [r["peak_rss_seen_mb"] for rows in results.values() for r in rows if r.get("peak_rss_seen_mb")]
    peak = max(peaks, default=None)
    ex = exponents([r for r in results.get("chain", []) if "error" not in r])
    out = {"build_300_dof_s": chain300[0]["build_s"] if chain300 else None,
           "build_300_dof_target_s": BUILD_TARGET_S,
           "rhs_vs_nnz_KC_exponent": ex.get("rhs_us_vs_nnz_KC"),
           "peak_memory_mb": peak, "memory_target_mb": MEMORY_TARGET_MB,
           "unfinished": [f"{r['family']} n={r['n']}: {r['error'][-200:]}" for rows in results.values() for r in rows
                          if "error" in r]}
    lin = [r for r in results.get("chain", []) if "error" not in r and "nnz_K" in r]
    if len(lin) >= 3:
        nnz = np.array([r["nnz_K"] + r["nnz_C"] for r in lin], float)
        us = np.array([r["rhs_us"] for r in lin])
        b, a = np.polyfit(nnz, us, 1)  # rhs = a (the Python call) + b nnz
        out["rhs_fit_vs_nnz_KC"] = {"call_us": float(a), "ns_per_nonzero": float(b * 1e3),
                                    "max_rel_residual": float(np.max(np.abs(a + b * nnz - us) / us))}
    out["build_met"] = None if out["build_300_dof_s"] is None else out["build_300_dof_s"] < BUILD_TARGET_S
    out["rhs_linear_met"] = None if out["rhs_vs_nnz_KC_exponent"] is None else out["rhs_vs_nnz_KC_exponent"] <= 1.1
    # (the log-log slope is below 1 because the fixed cost of the Python call dominates the small
    # models; rhs_fit_vs_nnz_KC is the straight-line fit rhs = call + per-non-zero cost x nnz)
    out["memory_met"] = None if peak is None else peak < MEMORY_TARGET_MB and not out["unfinished"]
    return out


def markdown(doc: dict) -> str:
    """The table of ``docs/benchmarks.md`` (one row per model) and the exponents."""
    lines = ["| model | load | derive (s) | generate (s) | compile (s) | cold build (s) | rhs (us) | 10 s run (s), steps "
             "| ops after CSE | peak RSS derive / build / gcc (MB) |", "|" + "---|" * 10]
    for fam, rows in doc["results"].items():
        for r in rows:
            if "error" in r:
                der = f"{r['derive_s']:.2f}" if "derive_s" in r else ""
                mem = f"peak RSS seen {r['peak_rss_seen_mb']:.0f} MB" if r.get("peak_rss_seen_mb") else ""
                lines.append(f"| {fam} n={r['n']} | {r.get('load_avg', 0):.1f} | {der} | did not finish: "
                             f"{r['error'][-120:]} | | | | | | {mem} |")
                continue
            lines.append(f"| {fam} n={r['n']} | {r['load_avg']:.1f} | {r['derive_s']:.2f} | {r['generate_s']:.2f} | "
                         f"{r['compile_s']:.1f} | {r['build_s']:.1f} | {r['rhs_us']:.2f} | {r['run_10s_s']:.3f}, "
                         f"{r['run_steps']} | {r['ops_after']} | {r['rss_derive_mb']:.0f} / "
                         f"{r['rss_generate_compile_mb']:.0f} / {r['rss_compiler_mb']:.0f} |")
    lines += ["", "| growth exponent (cost ~ n^p) | " + " | ".join(k for k in STAGES) + " | rhs vs nnz(K)+nnz(C) |",
              "|" + "---|" * (len(STAGES) + 2)]
    for fam, ex in doc["exponents"].items():
        if any(v is not None for v in ex.values()):
            vals = [ex.get(k) for k in STAGES] + [ex.get("rhs_us_vs_nnz_KC")]
            lines.append(f"| {fam} | " + " | ".join("" if v is None else f"{v:.2f}" for v in vals) + " |")
    return "\n".join(lines)


def freight_cli(runs: int = 5, installed_cache: str | None = None) -> dict:
    """The freight car through the CLI (wall and CPU seconds of the whole ``python -m lagrange_gen``
    process): a cold build in an empty build folder with an empty translation cache
    (``cold_wall_s``: nothing compiled before on the machine); with ``installed_cache`` (a
    translation cache filled by ``python -m lagrange_gen warm``) also a build in another empty
    build folder with a copy of it (``installed_wall_s``); then cache hits (best of ``runs``)."""
    import shutil

    model = ROOT / "examples" / "freight_18_9996.py"
    env = dict(os.environ, PYTHONPATH=str(ROOT), LAGRANGE_GEN_BUILD_DIR=tempfile.mkdtemp(prefix="lg_freight_"),
               LAGRANGE_GEN_CACHE_DIR=tempfile.mkdtemp(prefix="lg_freight_tcache_"))

    def run() -> tuple[float, float, str]:
        c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "lagrange_gen", str(model)], capture_output=True, text=True, env=env)
        wall = time.perf_counter() - t0
        c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        if r.returncode != 0:
            raise RuntimeError(r.stderr)
        return wall, (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime), r.stdout

    cold = run()
    out = {"cold_wall_s": cold[0], "cold_cpu_s": cold[1]}
    if installed_cache is not None:
        cache = Path(tempfile.mkdtemp(prefix="lg_freight_installed_")) / "c"
        shutil.copytree(installed_cache, cache)
        env.update(LAGRANGE_GEN_BUILD_DIR=tempfile.mkdtemp(prefix="lg_freight_"), LAGRANGE_GEN_CACHE_DIR=str(cache))
        inst = run()
        out.update(installed_wall_s=inst[0], installed_cpu_s=inst[1])
    hits = [run() for _ in range(runs)]
    return {**out, "hit_wall_s": min(h[0] for h in hits),
            "hit_cpu_s": min(h[1] for h in hits), "hit_by_source_key": "cache hit on the model's source" in hits[-1][2],
            "load_avg": os.getloadavg()[0]}


def _run_one(fam: str, n: int, env: dict, timeout: float) -> dict:
    """``measure_one`` in a fresh process (its own process group: on a timeout the compiler it
    started is stopped with it)."""
    proc = subprocess.Popen([sys.executable, __file__, "--one", fam, str(n)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    peak = {"mb": 0.0}
    deadline = time.monotonic() + timeout
    while True:
        try:
            out, err = proc.communicate(timeout=min(5.0, max(deadline - time.monotonic(), 0.01)))
            break
        except subprocess.TimeoutExpired:
            peak["mb"] = max(peak["mb"], _group_peak_mb(proc.pid))
            if time.monotonic() < deadline:
                continue
            os.killpg(proc.pid, signal.SIGKILL)
            _, err = proc.communicate()
            return _timed_out(fam, n, err, timeout, peak["mb"])
    if proc.returncode != 0 or not out.strip():
        return {"family": fam, "n": n, "error": err.strip()[-2000:]}
    return json.loads(out.strip().splitlines()[-1])


def _group_peak_mb(pgid: int) -> float:
    """Largest peak resident size (VmHWM, MB) of the live processes of process group pgid (Linux)."""
    best = 0.0
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            if int((d / "stat").read_text().rsplit(")", 1)[1].split()[2]) != pgid:
                continue
            for line in (d / "status").read_text().splitlines():
                if line.startswith("VmHWM:"):
                    best = max(best, int(line.split()[1]) / 1024.0)
        except (OSError, ValueError, IndexError):
            continue
    return best


def _timed_out(fam: str, n: int, err: str, timeout: float, peak_mb: float) -> dict:
    """The row of a model stopped at the timeout: the stages that finished, and the peak memory
    of its processes seen while it ran."""
    row = {"family": fam, "n": n}
    for line in reversed(err.strip().splitlines()):  # the stages that finished (derivation)
        if line.startswith("{"):
            row.update(json.loads(line))
            break
    row.update(error=f"timeout after {timeout:.0f} s (in generation or compile)", load_avg=os.getloadavg()[0],
               peak_rss_seen_mb=peak_mb)
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--chain", type=int, nargs="*", default=[10, 30, 100, 300])
    ap.add_argument("--pendulum", type=int, nargs="*", default=[10, 20, 30])
    ap.add_argument("--track", type=int, nargs="*", default=[10, 30, 100, 300],
                    help="sizes of the modal track family (needs benchmarks/bench_track.py: scale_model(n))")
    ap.add_argument("--plot", metavar="PNG", help="write the figure there (e.g. docs/figures/bench_scale.png)")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per model")
    ap.add_argument("--freight", action="store_true", help="also the freight car's CLI cold build and cache hit")
    ap.add_argument("--markdown", action="store_true", help="print the docs table instead of the JSON")
    ap.add_argument("--from", dest="source", metavar="JSON", help="re-render (table, figure) a saved run")
    ap.add_argument("--one", nargs=2, metavar=("FAMILY", "N"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.source:
        doc = json.loads(Path(args.source).read_text())
        doc["exponents"] = {f: exponents([r for r in rows if "error" not in r]) for f, rows in doc["results"].items()}
        doc["targets"] = targets(doc["results"])
        if args.plot:
            doc["figure"] = plot(doc["results"], Path(args.plot))
        print(markdown(doc) if args.markdown else json.dumps(doc, indent=1))
        return 0
    if args.one:
        print(json.dumps(measure_one(args.one[0], int(args.one[1]))))
        return 0
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.setdefault("LAGRANGE_GEN_BUILD_DIR", tempfile.mkdtemp(prefix="lg_scale_"))
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    has_track = (ROOT / "benchmarks" / "bench_track.py").exists()
    results: dict = {f: [] for f in FAMILIES}
    sizes = {"chain": args.chain, "pendulum": args.pendulum, "track": args.track if has_track else []}
    for fam in FAMILIES:
        for n in sizes[fam]:
            row = _run_one(fam, n, env, args.timeout)
            results[fam].append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
    doc = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]}, "results": results,
           "track_family": "measured" if has_track else "skipped: benchmarks/bench_track.py not present",
           "freight_cli": freight_cli() if args.freight else None,
           "exponents": {f: exponents([r for r in rows if "error" not in r]) for f, rows in results.items()},
           "targets": targets(results)}
    if args.plot:
        doc["figure"] = plot(results, Path(args.plot))
    print(markdown(doc) if args.markdown else json.dumps(doc, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
