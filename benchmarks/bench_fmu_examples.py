"""Every shipped example exports as an FMU, or is refused by design (issue 27, "every shipped example exports").

For each file under ``examples/`` that binds a module-level ``model`` (found by parsing the file, not by
running it), in a fresh subprocess: ``lg.load_model`` -> ``lg.derive`` -> ``lg.export_fmu`` -> FMPy's
``validate_fmu`` and ``read_model_description(validate=True)``.  Each example gets one status:

- ``exported``: the archive was written and FMPy's validation reports no problem (the states, inputs,
  outputs, parameters and event indicators of the archive are listed);
- ``refused``: the export stopped with the one-line ``ModelError`` of a feature the FMI mapping does not
  express (DryFriction stick/slip contacts; implicit constraints export since issue 27's second part), the
  reason given;
- ``failed``: anything else (a bug; the one-line error is given), including a validation problem.

Run from the repository root (a model's first export compiles it; later runs hit the FMU cache):

    PYTHONPATH=$PWD LAGRANGE_GEN_BUILD_DIR=/tmp/bench_fmu nice python benchmarks/bench_fmu_examples.py \
        [--out docs/results/fmu_examples.json] [--timeout 900] [EXAMPLE.py ...]

``derive_cpu_s`` is the load and derivation's CPU time, ``export_wall_s`` the export's wall time (the C
compiler runs as a child process; a cached archive is only copied, so use an empty build folder to time the
compilation).  Prints JSON {example: {...}} (and writes it to ``--out`` when given).
"""
from __future__ import annotations

import argparse
import ast
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFUSALS = ("does not map implicit constraints", "does not map DryFriction")


def defines_model(path: Path) -> bool:
    """True when the file binds the module-level name ``model`` (what ``lg.load_model`` needs)."""
    try:
        tree = ast.parse(path.read_text(), filename=str(path))
    except (OSError, SyntaxError):
        return False
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(
            node, (ast.AnnAssign, ast.AugAssign)) else []
        if any(isinstance(t, ast.Name) and t.id == "model" for t in targets):
            return True
    return False


def example_files() -> list[Path]:
    """The model files of ``examples/`` (sub-folders included), sorted."""
    return sorted(p for p in (ROOT / "examples").rglob("*.py") if defines_model(p))


def one(path: str) -> dict:
    """Export one example; return its status record (runs in the child process)."""
    import lagrange_gen as lg
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    from lagrange_gen.common.errors import LagrangeGenError

    rec: dict = {}
    t0 = time.process_time()
    try:
        eom = lg.derive(lg.load_model(path))
        rec["derive_cpu_s"] = round(time.process_time() - t0, 2)
        out = Path(tempfile.mkdtemp(prefix="bench_fmu_ex_")) / f"{eom.name}.fmu"
        t1 = time.perf_counter()
        fmu = lg.export_fmu(eom, out)
        rec["export_wall_s"] = round(time.perf_counter() - t1, 2)  # the C compiler runs in a child process
    except LagrangeGenError as exc:
        msg = str(exc)
        rec.update(status="refused" if any(r in msg for r in REFUSALS) else "failed",
                   error_type=type(exc).__name__, reason=msg, one_line="\n" not in msg)
        return rec
    except Exception as exc:  # a bug: report it, keep going
        rec.update(status="failed", error_type=type(exc).__name__, reason=str(exc).splitlines()[0] if str(exc) else "")
        return rec
    problems = validate_fmu(str(fmu))
    md = read_model_description(str(fmu), validate=True)
    kinds: dict[str, int] = {}
    for v in md.modelVariables:
        kinds[v.causality] = kinds.get(v.causality, 0) + 1
    rec.update(status="exported" if not problems else "failed", validation_problems=list(problems),
               size_kB=round(os.path.getsize(fmu) / 1024, 1), model_exchange=md.modelExchange is not None,
               co_simulation=md.coSimulation is not None, states=len(md.derivatives),
               event_indicators=md.numberOfEventIndicators, variables=kinds)
    return rec


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("examples", nargs="*", help="example files (default: every model file of examples/)")
    ap.add_argument("--out", help="also write the JSON here")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per example (default 900)")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.one:
        print(json.dumps(one(a.one)))
        return 0
    files = [Path(f).resolve() for f in a.examples] or example_files()
    res: dict = {}
    for f in files:
        key = str(f.relative_to(ROOT)) if f.is_relative_to(ROOT) else str(f)
        t0 = time.time()
        try:
            r = subprocess.run([sys.executable, __file__, "--one", str(f)], capture_output=True, text=True,
                               timeout=a.timeout, cwd=ROOT)
            lines = [ln for ln in r.stdout.splitlines() if ln.startswith("{")]
            rec = json.loads(lines[-1]) if r.returncode == 0 and lines else {
                "status": "failed", "reason": (r.stderr.strip().splitlines() or ["no output"])[-1]}
        except subprocess.TimeoutExpired:
            rec = {"status": "failed", "reason": f"did not finish in {a.timeout:.0f} s"}
        rec["wall_s"] = round(time.time() - t0, 1)
        res[key] = rec
        print(f"{key}: {rec['status']} ({rec['wall_s']} s)", file=sys.stderr, flush=True)
        if a.out:  # write as we go: a long run keeps what it measured
            Path(a.out).write_text(json.dumps(res, indent=1) + "\n")
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
