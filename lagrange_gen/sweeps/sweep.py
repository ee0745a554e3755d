"""Parameter and seed sweeps on Dask: :func:`sweep` runs one case per grid point (and seed).

A *case* is a parameter set ``params`` (a dict) and a seed.  The cases come from a grid (the
cartesian product of the value lists, the first axis varying slowest), an explicit list, or a
sampler ``sampler(rng) -> params`` called ``n`` times; each is crossed with the seeds.  The user's
``run(system, params, seed) -> {metric: float}`` runs where Dask puts it, on a :class:`System`
built on that worker; it applies the parameters itself through
``lg.simulate(system, t, params=params, ...)``.

How the model reaches the workers
---------------------------------
The model file's source text, and the ``.py`` files of its folder it imports (found by reading
its ``import`` statements, transitively), travel to the workers as text; each worker writes
them to a private temporary folder, loads, derives and builds the model through the
content-hash cache (``$LAGRANGE_GEN_BUILD_DIR`` of the worker, else a folder in the worker's
temporary directory) once per worker process, and keeps the :class:`System` in a module-level
dict keyed by the content hash of the shipped files.  No shared file system is assumed.  This
route was chosen over shipping the compiled ``.so``: a ``System`` needs the EOM as well as the
module (so the worker derives anyway), and source text is independent of the worker's Python
version, ABI and C library, which a multi-node cluster need not share with the client; the
cost is one compile per worker machine (a cache hit for every later worker on a machine that
shares its build folder, and for every later sweep).

Randomness
----------
``seeds=n`` gives the seeds ``0 .. n-1``, a list gives those; ``run`` receives the seed
itself, so every grid point sees the same random input for the same seed (common random
numbers).  A sampler's case ``i`` draws its parameters from
``numpy.random.default_rng(SeedSequence(master_seed, spawn_key=(i,)))``, the ``i``-th child of
``SeedSequence(master_seed)``: the same numbers whatever the worker or the order.

Results, failures, resumption
-----------------------------
The result is a pandas DataFrame, one row per case: ``case``, the parameters, ``seed``, the
metrics, ``status`` (``"ok"`` or ``"error"``), ``error`` (the message, empty when ok) and
``elapsed`` (s spent in ``run``).  A case whose ``run`` raises is recorded with its parameters
and the message and the others go on.  With ``out=`` (``.parquet`` or ``.nc``) the table is
written every ``checkpoint`` seconds, at the end and when the sweep is interrupted;
``resume=True`` reads that file and runs only the cases that are not in it with status ok.
:func:`to_xarray` turns a gridded table into an :class:`xarray.Dataset` with one dimension per
grid axis (and ``seed``).
"""
from __future__ import annotations

import ast
import hashlib
import itertools
import math
import os
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from lagrange_gen.common.errors import LagrangeGenError
from lagrange_gen.common.numbers import finite
from lagrange_gen.sweeps.table import STATUS_ERROR, STATUS_OK, SweepError, _TAIL, _frame, _kind, _message, _need_writer, csv_text, load_table, save_table, to_xarray

__all__ = ["sweep", "make_cases", "ModelPayload", "model_payload", "to_xarray", "save_table", "load_table", "csv_text",
           "SweepError", "STATUS_OK", "STATUS_ERROR"]

#: Most cases of one sweep (grid points times seeds), and most values of one grid axis or range
#: (the same cap as ``modes --sweep`` and ``critical-speed --grid``: :data:`lagrange_gen.cli.ranges.MAX_POINTS`).
MAX_CASES = 100_000
#: Largest total size of the files shipped to the workers (bytes).
MAX_PAYLOAD = 20_000_000
_FIXED = ("case",)


# ----------------------------------------------------------------------------- cases
@dataclass(frozen=True)
class Case:
    """One case: its index, parameters and seed."""

    index: int
    params: dict
    seed: int | None


def _check_values(name: str, values) -> list:
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise SweepError(f"grid[{name!r}] must be a list of values, got {values!r}")
    vals = list(values.tolist() if isinstance(values, np.ndarray) else values)
    if not vals:
        raise SweepError(f"grid[{name!r}] is empty")
    for i, v in enumerate(vals):
        if isinstance(v, (float, np.floating)):
            finite(v, f"grid[{name!r}][{i}]", SweepError)
    if len(set(map(repr, vals))) != len(vals):
        raise SweepError(f"grid[{name!r}] holds a value more than once")
    return [v.item() if isinstance(v, np.generic) else v for v in vals]


def _family(v) -> str:
    """The table column type a value needs: number, bool, text or other."""
    if isinstance(v, (bool, np.bool_)):
        return "bool"
    if isinstance(v, (int, float, np.integer, np.floating)):
        return "number"
    if isinstance(v, str):
        return "text"
    return type(v).__name__


def _check_types(psets: list[dict], what: str) -> None:
    """One type per parameter: a table column (Parquet, NetCDF, CSV) holds one type."""
    fams: dict = {}
    for p in psets:
        for k, v in p.items():
            if v is None or (isinstance(v, float) and math.isnan(v)):
                continue
            fams.setdefault(k, {}).setdefault(_family(v), v)
    for k, f in fams.items():
        if len(f) > 1:
            shown = ", ".join(f"{fam} ({v!r})" for fam, v in f.items())
            raise SweepError(f"{what} {k!r} mixes value types: {shown}; a table column holds one type: give "
                             f"every value of {k!r} as a number (or every one as text)")


def _seed_list(seeds) -> list:
    if seeds is None:
        return [None]
    if isinstance(seeds, (bool, np.bool_)):
        raise SweepError(f"seeds must be None, a count or a list of non-negative integers, got {seeds!r}")
    if isinstance(seeds, (int, np.integer)):
        if seeds < 1:
            raise SweepError(f"seeds={seeds}: give a positive count of seeds (or a list, or None)")
        if seeds > MAX_CASES:
            raise SweepError(f"seeds={seeds}: more than {MAX_CASES} seeds; a sweep holds at most {MAX_CASES} cases")
        return list(range(int(seeds)))
    if isinstance(seeds, Iterable) and not isinstance(seeds, (str, bytes)) and hasattr(seeds, "__len__") \
            and len(seeds) > MAX_CASES:
        raise SweepError(f"seeds: {len(seeds)} seeds, more than {MAX_CASES}; a sweep holds at most {MAX_CASES} cases")
    try:
        out = [int(s) for s in seeds]
    except (TypeError, ValueError):
        raise SweepError(f"seeds must be None, a count or a list of non-negative integers, got {seeds!r}") from None
    if not out or any(s < 0 for s in out) or len(set(out)) != len(out):
        raise SweepError(f"seeds {seeds!r}: give distinct non-negative integers")
    return out


def make_cases(grid: Mapping[str, Sequence] | None = None, *, cases: Sequence[Mapping] | None = None,
               sampler: Callable[[np.random.Generator], Mapping] | None = None, n: int | None = None,
               seeds=None, master_seed: int = 0) -> list[Case]:
    """The cases of a sweep, numbered ``0, 1, ...`` (parameters outer, seeds inner).

    Exactly one of ``grid`` (cartesian product, first axis slowest), ``cases`` (a list of
    parameter dicts) and ``sampler`` (``sampler(rng) -> params``, called ``n`` times with the
    generator of :class:`numpy.random.SeedSequence` ``(master_seed, spawn_key=(i,))``) gives
    the parameter sets; each is crossed with the ``seeds`` (None, a count or a list).
    """
    given = [k for k, v in (("grid", grid), ("cases", cases), ("sampler", sampler)) if v is not None]
    if len(given) != 1:
        raise SweepError(f"give exactly one of grid=, cases= or sampler= (got {', '.join(given) or 'none'})")
    seed_list = _seed_list(seeds)
    if grid is not None:
        if not isinstance(grid, Mapping) or not grid:
            raise SweepError(f"grid must be a non-empty dict {{name: values}}, got {grid!r}")
        names = [str(k) for k in grid]
        axes = [_check_values(k, grid[k]) for k in grid]
        total = math.prod(len(a) for a in axes) * len(seed_list)
        if total > MAX_CASES:
            sizes = " x ".join([*(f"{len(a)} ({k})" for k, a in zip(names, axes)), f"{len(seed_list)} (seeds)"])
            raise SweepError(f"the grid and seeds make {sizes} = {total} cases, more than {MAX_CASES}: "
                             f"use fewer values per axis or fewer seeds (or split the sweep)")
        psets = [dict(zip(names, combo)) for combo in itertools.product(*axes)]
        _check_types(psets, "grid axis")
    elif cases is not None:
        psets = []
        for i, c in enumerate(cases):
            if not isinstance(c, Mapping):
                raise SweepError(f"cases[{i}] must be a dict {{name: value}}, got {c!r}")
            psets.append({str(k): v for k, v in c.items()})
        if not psets:
            raise SweepError("cases is empty")
        if len(psets) * len(seed_list) > MAX_CASES:
            raise SweepError(f"{len(psets)} cases x {len(seed_list)} seeds = {len(psets) * len(seed_list)} cases, "
                             f"more than {MAX_CASES}")
        _check_types(psets, "parameter")
    else:
        if not callable(sampler):
            raise SweepError(f"sampler must be callable(rng) -> dict, got {sampler!r}")
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise SweepError(f"a sampler needs n=, a positive number of samples, got {n!r}")
        if int(n) * len(seed_list) > MAX_CASES:
            raise SweepError(f"n={n} samples x {len(seed_list)} seeds = {int(n) * len(seed_list)} cases, more than "
                             f"{MAX_CASES}")
        psets = []
        for i in range(int(n)):
            rng = np.random.default_rng(np.random.SeedSequence(int(master_seed), spawn_key=(i,)))
            p = sampler(rng)
            if not isinstance(p, Mapping):
                raise SweepError(f"sampler returned {p!r} for sample {i}; it must return a dict {{name: value}}")
            psets.append({str(k): (v.item() if isinstance(v, np.generic) else v) for k, v in p.items()})
        _check_types(psets, "sampled parameter")
    out = []
    for p in psets:
        for s in seed_list:
            out.append(Case(len(out), dict(p), s))
    return out


# ----------------------------------------------------------------------------- the model on the workers
@dataclass(frozen=True)
class ModelPayload:
    """What a worker needs to build the model: file texts (relative names) or a picklable object."""

    key: str
    main: str | None = None
    files: dict = field(default_factory=dict)
    obj: Any = None
    build_options: dict = field(default_factory=dict)


def model_payload(model_or_path, build_options: Mapping | None = None) -> ModelPayload:
    """The payload of a model file (its text and the local files it imports) or of a Model/EOM object."""
    from lagrange_gen.derivation.eom import EOM
    from lagrange_gen.definition.model import Model

    opts = dict(build_options or {})
    src = model_or_path
    if isinstance(model_or_path, Model) and getattr(model_or_path, "source", None):
        src = model_or_path.source
    elif isinstance(model_or_path, EOM) and getattr(getattr(model_or_path, "model", None), "source", None):
        src = model_or_path.model.source
    if isinstance(src, (Model, EOM)):
        import cloudpickle

        blob = cloudpickle.dumps(src)
        return ModelPayload(key=hashlib.sha256(blob + repr(sorted(opts.items())).encode()).hexdigest(),
                            obj=src, build_options=opts)
    if not isinstance(src, (str, os.PathLike)):
        raise SweepError(f"sweep needs a model file path, a Model or an EOM, got {type(src).__name__}")
    path = Path(src).resolve()
    if not path.is_file():
        raise SweepError(f"model file {str(src)!r} does not exist")
    from lagrange_gen.definition.loader import folder_imports

    folder = path.parent
    files = {p.relative_to(folder).as_posix(): p.read_text(encoding="utf-8") for p in [path, *folder_imports(path)]}
    size = sum(len(v) for v in files.values())
    if size > MAX_PAYLOAD:
        raise SweepError(f"model file {path} and the files it imports total {size} bytes, more than {MAX_PAYLOAD}")
    h = hashlib.sha256()
    for k in sorted(files):
        h.update(k.encode() + b"\0" + files[k].encode() + b"\0")
    h.update(repr(sorted(opts.items())).encode())
    return ModelPayload(key=h.hexdigest(), main=path.relative_to(folder).as_posix(), files=files, build_options=opts)


#: Systems built in this (worker) process, by payload key.
_SYSTEMS: dict = {}


def worker_build_dir() -> Path:
    """The build folder of a worker: ``$LAGRANGE_GEN_BUILD_DIR``, else one in its temporary directory."""
    env = os.environ.get("LAGRANGE_GEN_BUILD_DIR")
    if env:
        return Path(env)
    uid = getattr(os, "getuid", lambda: 0)()
    return Path(tempfile.gettempdir()) / f"lagrange_gen_build_{uid}"


def system_for(payload: ModelPayload):
    """The System of ``payload``, built once per process (content-hash cache in :func:`worker_build_dir`)."""
    sysm = _SYSTEMS.get(payload.key)
    if sysm is not None:
        return sysm
    from lagrange_gen.definition.loader import load_model
    from lagrange_gen.derivation.derive import derive
    from lagrange_gen.builder.build import build
    from lagrange_gen.derivation.eom import EOM

    if payload.obj is not None:
        eom = payload.obj if isinstance(payload.obj, EOM) else derive(payload.obj)
        sysm = build(eom, out=worker_build_dir(), **payload.build_options)
    else:  # the shipped files live in a private folder only while the model loads and builds
        with tempfile.TemporaryDirectory(prefix=f"lg_sweep_{payload.key[:12]}_") as tmp:
            folder = Path(tmp)
            for rel, text in payload.files.items():
                f = folder / rel
                f.parent.mkdir(parents=True, exist_ok=True)
                f.write_text(text, encoding="utf-8")
            eom = derive(load_model(folder / payload.main))
            sysm = build(eom, out=worker_build_dir(), **payload.build_options)
    _SYSTEMS[payload.key] = sysm
    return sysm


def run_case(payload: ModelPayload, run: Callable, case: Case, on_worker: bool = False) -> dict:
    """Run one case where it is called; never raises for an error of the model or of ``run``.

    A ``run`` that calls ``sys.exit`` is that case's failure; so is a ``KeyboardInterrupt`` it
    raises on a Dask worker (``on_worker``), where it cannot be the user's Ctrl-C.  A metric that
    is NaN or infinite makes the case a failure (status ``"error"``, the values kept): it is run
    again by ``resume`` and left out of the summaries.
    """
    rec = {"case": case.index, **case.params, "seed": case.seed}
    t0 = time.perf_counter()
    try:
        system = system_for(payload)
        t0 = time.perf_counter()
        metrics = run(system, dict(case.params), case.seed)
        if not isinstance(metrics, Mapping):
            raise SweepError(f"run returned {type(metrics).__name__}, not a dict {{metric: float}}")
        clash = [k for k in metrics if k in rec or k in _TAIL]
        if clash:
            raise SweepError(f"run returned metric names that are also columns: {', '.join(map(str, clash))}")
        vals = {}
        for k, v in metrics.items():
            try:
                vals[str(k)] = float(v)
            except (TypeError, ValueError):
                raise SweepError(f"run returned metric {str(k)!r} = {v!r}, not a number") from None
    except (SystemExit, KeyboardInterrupt) as exc:
        if isinstance(exc, KeyboardInterrupt) and not on_worker:
            raise  # the user's Ctrl-C in a serial sweep
        rec.update(status=STATUS_ERROR, error=f"run raised {type(exc).__name__}({', '.join(map(repr, exc.args))}): a "
                   f"run must return its metrics, not stop its process", elapsed=time.perf_counter() - t0)
        return rec
    except Exception as exc:  # reported, the sweep goes on
        rec.update(status=STATUS_ERROR, error=_message(exc), elapsed=time.perf_counter() - t0)
        return rec
    rec.update(vals)
    bad = [f"{k} = {v!r}" for k, v in vals.items() if not math.isfinite(v)]
    if bad:
        rec.update(status=STATUS_ERROR, error=f"run returned a non-finite metric: {', '.join(bad)}",
                   elapsed=time.perf_counter() - t0)
        return rec
    rec.update(status=STATUS_OK, error="", elapsed=time.perf_counter() - t0)
    return rec


# ----------------------------------------------------------------------------- running
def _progress(total: int, initial: int, progress):
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, initial=initial, unit="case", file=sys.stderr, desc="sweep")


def _ship_by_value(fn) -> None:
    """Pickle ``fn``'s module by value when workers may not be able to import it (scripts, tests)."""
    mod = sys.modules.get(getattr(fn, "__module__", None) or "")
    if mod is None or mod.__name__ == "__main__" or mod.__name__.split(".")[0] == "lagrange_gen":
        return
    f = str(getattr(mod, "__file__", "") or "")
    if not f or "site-packages" in f or "dist-packages" in f:
        return
    try:
        import cloudpickle

        cloudpickle.register_pickle_by_value(mod)
    except Exception:  # noqa: BLE001 - an optimisation of reach only
        pass


def _resume_done(out: Path, cases: list[Case]) -> dict[int, dict]:
    """Finished (status ok) records of ``out`` by case index, checked against the planned cases."""
    if not out.exists():
        return {}
    old = load_table(out)
    by_index = {c.index: c for c in cases}
    done = {}
    for rec in old.to_dict("records"):
        i = int(rec["case"])
        c = by_index.get(i)
        seed = None if rec["seed"] is None or _isna(rec["seed"]) else int(rec["seed"])
        same = c is not None and seed == c.seed and all(
            k in rec and _same(rec[k], v) for k, v in c.params.items())
        if not same:
            raise SweepError(f"resume: {out} holds case {i} with other parameters or seed than this sweep's "
                             f"(planned: {c.params if c else 'no such case'}, seed {c.seed if c else None}); "
                             f"give another out= or resume=False to overwrite it")
        if rec["status"] == STATUS_OK:
            rec["seed"] = seed
            done[i] = rec
    return done


def _isna(v) -> bool:
    try:
        import pandas as pd

        return bool(pd.isna(v))
    except (TypeError, ValueError):
        return False


def _same(a, b) -> bool:
    if isinstance(a, (float, int, np.number)) and isinstance(b, (float, int, np.number)):
        return float(a) == float(b)
    return a == b


def _unguarded_main_line() -> int | None:
    """The line of the script's top-level code that called :func:`sweep` outside ``if __name__ == "__main__":``.

    A local cluster starts its workers with the *spawn* method: each worker runs the script's
    top-level code again, and a sweep there starts a cluster of its own in every worker.  None when
    the call is guarded, in a function, or not from a script file (an interactive session, ``-c``).
    """
    import inspect

    import dask

    if dask.config.get("distributed.worker.multiprocessing-method", "spawn") == "fork":
        return None  # forked workers do not run the script again
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if not path or not os.path.isfile(path):
        return None
    spec = getattr(main, "__spec__", None)
    if spec is not None and (spec.name == "__main__" or spec.name.endswith(".__main__")):
        return None  # `python -m package`: multiprocessing does not run a package's __main__ again
    frame = inspect.currentframe()
    try:
        while frame is not None:
            if frame.f_globals.get("__name__") in ("__main__", "__mp_main__") and frame.f_code.co_name == "<module>" \
                    and os.path.abspath(frame.f_code.co_filename) == os.path.abspath(path):
                line = frame.f_lineno
                break
            frame = frame.f_back
        else:
            return None
    finally:
        del frame
    try:
        tree = ast.parse(Path(path).read_text(encoding="utf-8"))
    except (OSError, SyntaxError, UnicodeDecodeError, ValueError):
        return None
    for node in tree.body:
        if isinstance(node, ast.If) and node.lineno <= line <= (node.end_lineno or node.lineno) and _is_main_test(node.test):
            return None
    return line


def _is_main_test(test) -> bool:
    if not (isinstance(test, ast.Compare) and len(test.ops) == 1 and isinstance(test.ops[0], ast.Eq)):
        return False
    sides = [test.left, test.comparators[0]]
    return any(isinstance(a, ast.Name) and a.id == "__name__" for a in sides) and \
        any(isinstance(a, ast.Constant) and a.value == "__main__" for a in sides)


def _local_client(workers: int | None):
    import logging
    import signal
    import threading

    import dask
    from distributed import Client, LocalCluster

    line = _unguarded_main_line()
    if line is not None:
        script = getattr(sys.modules["__main__"], "__file__", "the script")
        # SystemExit: one line, not a traceback (the script cannot go on; a worker would re-run it anyway)
        raise SystemExit(f"error: {script}:{line}: lg.sweep on a local cluster is called at the top level of the "
                         f"script; its worker processes run the script again when they start: put the sweep under "
                         f"`if __name__ == \"__main__\":` (see docs/sweeps.md)")
    n = int(workers) if workers else max(1, os.cpu_count() or 1)
    # the workers ignore SIGINT (they inherit it at their start): Ctrl-C stops this process only, which
    # saves the table and closes the cluster, without a traceback from every worker
    main_thread = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main_thread else None
    try:
        # one task at a time per worker: when a worker dies (a run that kills its process), only the
        # case it was running is blamed; the scheduler runs every other case again elsewhere
        with dask.config.set({"distributed.scheduler.worker-saturation": 1.0}):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                   silence_logs=logging.ERROR)
    finally:
        if main_thread:
            signal.signal(signal.SIGINT, old)
    return Client(cluster), cluster


def run_cases(payload: ModelPayload, run: Callable, cases: Sequence[Case]) -> list[dict]:
    """:func:`run_case` for a batch of cases (one Dask task)."""
    return [run_case(payload, run, c, on_worker=True) for c in cases]


def _identity(x):
    return x


def _lost(exc: BaseException) -> str:
    name = type(exc).__name__
    if name == "KilledWorker":
        return ("the worker process died each time it ran this case (a run that calls os._exit, a crash of "
                "compiled code, or out of memory); the other cases went on")
    return _message(exc)


def _execute(client, payload, run, todo, on_record, progress_bar, batch: int) -> None:
    from distributed import as_completed

    stamp = time.time_ns()
    # the payload is a task of its own, not scattered data: when the worker that holds it dies, the
    # scheduler computes it again from the task (scattered data would be lost with the worker, and
    # every case waiting on it with it); a case whose worker dies is run again on another worker
    pf = client.submit(_identity, payload, pure=False, key=f"lg-sweep-payload-{payload.key[:8]}-{stamp}")
    chunks = [todo[i:i + batch] for i in range(0, len(todo), batch)]
    futures = {client.submit(run_cases, pf, run, ch, pure=False, retries=2,
                             key=f"lg-sweep-{payload.key[:8]}-{ch[0].index}-{stamp}"): ch for ch in chunks}
    try:
        for fut in as_completed(futures):
            try:
                recs = fut.result()
            except Exception as exc:  # the worker died or the task could not run
                recs = [{"case": c.index, **c.params, "seed": c.seed, "status": STATUS_ERROR,
                         "error": _lost(exc), "elapsed": float("nan")} for c in futures[fut]]
            for rec in recs:
                on_record(rec)
            if progress_bar is not None:
                progress_bar.update(len(recs))
    finally:
        client.cancel([*futures, pf])


def _check_client(client, workers) -> None:
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, (int, np.integer))
                                or not 1 <= workers <= 4096):
        raise SweepError(f"workers={workers!r}: give a positive number of worker processes (at most 4096)")
    if client is None or isinstance(client, str):
        if isinstance(client, str) and client != "serial" and "://" not in client and ":" not in client:
            raise SweepError(f"client={client!r}: give a scheduler address (tcp://host:port), a distributed.Client, "
                             f"'serial' or None (a local cluster)")
        return
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - distributed is a dependency
        Client = ()
    if not isinstance(client, Client):
        raise SweepError(f"client={client!r}: give a distributed.Client, a scheduler address (tcp://host:port), "
                         f"'serial' or None (a local cluster), not a {type(client).__name__}")


def _check_picklable(run) -> None:
    import cloudpickle

    try:
        cloudpickle.dumps(run)
    except Exception as exc:  # noqa: BLE001 - any pickling failure is the user's run
        raise SweepError(f"run={run!r} cannot be sent to the Dask workers (pickling it failed: {_message(exc)}); "
                         f"make run a module-level function or an object of picklable attributes, or use "
                         f"client='serial'") from None


def sweep(model_or_path, grid: Mapping[str, Sequence] | None = None, run: Callable | None = None, seeds=None,
          client=None, *, cases: Sequence[Mapping] | None = None, sampler: Callable | None = None,
          n: int | None = None, master_seed: int = 0, out: str | os.PathLike | None = None,
          resume: bool = False, workers: int | None = None, progress: bool | None = None,
          checkpoint: float = 30.0, batch: int = 1, build_options: Mapping | None = None):
    """Run ``run(system, params, seed) -> {metric: float}`` once per case, on Dask.

    Parameters
    ----------
    model_or_path : path, Model or EOM
        The model file (shipped to the workers as text with the local files it imports), or a
        Model/EOM object (pickled to the workers).
    grid : dict, optional
        ``{name: values}``: one case per point of the cartesian product (first axis slowest).
    run : callable
        ``run(system, params, seed) -> {metric: float}``; must be picklable (a module-level
        function or object; scripts' and tests' modules are shipped by value).
    seeds : None, int or list of int
        Seeds crossed with every parameter set: ``n`` -> ``0..n-1``.  ``run`` gets the seed.
    client : distributed.Client, str, or None
        None: a local cluster of ``workers`` processes (one thread each), closed afterwards;
        a scheduler address (``"tcp://host:port"``) or a Client: that cluster; ``"serial"``:
        no Dask, a loop in this process (same code path per case).
    cases, sampler, n, master_seed
        Instead of ``grid``: a list of parameter dicts, or ``sampler(rng) -> params`` called for
        ``n`` samples (see :func:`make_cases`).
    out : path, optional
        ``.parquet`` or ``.nc``: the table, written every ``checkpoint`` s, at the end and on
        interruption.
    resume : bool
        Read ``out`` and run only the cases not in it with status ok.
    workers : int, optional
        Worker processes of the local cluster (default: the CPU count).
    progress : bool, optional
        A progress bar (tqdm) on stderr; default: when stderr is a terminal.
    batch : int
        Cases per Dask task (default 1).  Dask costs of the order of a millisecond per task (more on a
        loaded machine): batches of cases amortise it when one case is short.
    build_options : dict, optional
        Passed to :func:`lagrange_gen.builder.build` on the workers (``cse``, ``jacobian``).

    Returns
    -------
    pandas.DataFrame
        One row per case: ``case``, the parameters, ``seed``, the metrics, ``status``,
        ``error``, ``elapsed``; ``df.attrs["params"]`` and ``df.attrs["metrics"]`` name them.
    """
    if isinstance(batch, bool) or not isinstance(batch, (int, np.integer)) or batch < 1:
        raise SweepError(f"batch must be a positive number of cases per task, got {batch!r}")
    if not callable(run):
        raise SweepError(f"run must be callable(system, params, seed) -> dict, got {run!r}")
    all_cases = make_cases(grid, cases=cases, sampler=sampler, n=n, seeds=seeds, master_seed=master_seed)
    param_names: list = []
    for c in all_cases:
        param_names.extend(k for k in c.params if k not in param_names)
    bad = [k for k in param_names if k in ("case", "seed", *_TAIL)]
    if bad:
        raise SweepError(f"parameter names {bad} clash with the table's own columns")
    _check_client(client, workers)
    outp = Path(out) if out is not None else None
    if outp is not None:
        _check_out(outp, model_or_path)
    elif resume:
        raise SweepError("resume=True needs out=, the file of the interrupted sweep")
    done = _resume_done(outp, all_cases) if (resume and outp is not None) else {}
    todo = [c for c in all_cases if c.index not in done]
    payload = model_payload(model_or_path, build_options)
    if todo and not (isinstance(client, str) and client == "serial"):
        _check_picklable(run)
    records = dict(done)
    last = [time.monotonic()]

    def on_record(rec: dict) -> None:
        records[rec["case"]] = rec
        if outp is not None and time.monotonic() - last[0] > checkpoint:
            try:
                save_table(_frame(records.values(), param_names), outp)
            except (OSError, LagrangeGenError, ValueError) as exc:  # the final write reports it
                print(f"warning: checkpoint of {outp} failed ({_message(exc)}); the sweep goes on", file=sys.stderr)
            last[0] = time.monotonic()

    bar = _progress(len(all_cases), len(done), progress)
    own = None
    try:
        if todo and isinstance(client, str) and client == "serial":
            for c in todo:
                on_record(run_case(payload, run, c))
                if bar is not None:
                    bar.update(1)
        elif todo:
            _ship_by_value(run)
            if client is None:
                cl, cluster = _local_client(workers)
                own = [cl, cluster]
            elif isinstance(client, str):
                from distributed import Client

                cl = Client(client)
                own = [cl]
            else:
                cl = client
            _execute(cl, payload, run, todo, on_record, bar, batch)
    except BaseException:
        _finish(bar, own, outp, records, param_names, todo, failing=True)
        raise
    _finish(bar, own, outp, records, param_names, todo, failing=False)
    return _frame(records.values(), param_names)


def _check_out(outp: Path, model_or_path) -> None:
    """The checks of ``out=`` before any case runs (:func:`lagrange_gen.common.safe_write.check_target`)."""
    from lagrange_gen.common.outdir import OutputPathError
    from lagrange_gen.common.safe_write import check_target, model_files

    kind = _kind(outp)
    _need_writer(outp, kind)
    try:  # a path, or a Model / EOM loaded from a file (model_files reads its source)
        check_target(outp, option="out=", protected=model_files(model_or_path), what="the sweep table")
    except OutputPathError as exc:
        raise SweepError(str(exc)) from None


def _finish(bar, own, outp, records, param_names, todo, failing: bool) -> None:
    """Close the bar and the cluster; write the table (to a rescue file, named, if ``out`` fails)."""
    if bar is not None:
        bar.close()
    if own is not None:
        _close(own)
    if outp is None or not records or not (todo or not outp.exists()):
        return
    df = _frame(records.values(), param_names)
    try:
        save_table(df, outp)
    except Exception as exc:  # noqa: BLE001 - a late failure: the results are kept elsewhere
        from lagrange_gen.common.safe_write import rescue

        where = rescue(csv_text(df), outp.name)
        msg = (f"writing the sweep table to {str(outp)!r} failed ({_message(exc)}); its {len(df)} cases were saved "
               f"to {where} (CSV; lagrange_gen.sweeps.table.load_table reads it)")
        if failing:
            print(f"error: {msg}", file=sys.stderr)
            return
        raise SweepError(msg) from None


def _close(own: list) -> None:
    for obj in own:
        try:
            obj.close()
        except Exception:  # noqa: BLE001 - closing is best effort
            traceback.print_exc(file=sys.stderr)


class _CallableModule(type(sys)):
    """This module, callable as :func:`sweep`: importing ``lagrange_gen.sweeps.sweep`` binds the module over
    the package's ``sweep`` function, so ``lg.sweep(...)`` must work on either."""

    def __call__(self, *args, **kwargs):
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
