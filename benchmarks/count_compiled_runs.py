"""Run ``bench_identify_grid.py`` with a count of the compiled runs: a load-independent measure of a record's cost.

Every simulation of the fitter on the compiled back end is one call of
:func:`lagrange_gen.runtime.simulate.simulate` (one per column of a batch); the wrapper counts the calls
and the samples they integrated and prints ``COUNT {"calls": ..., "samples": ...}`` after the
benchmark's own output.  The arguments are the benchmark's::

    python benchmarks/count_compiled_runs.py --out DIR --ids quadratic_damping_05
"""
from __future__ import annotations

import json
import runpy
import sys
from pathlib import Path

import lagrange_gen.runtime.simulate as _simulate

HERE = Path(__file__).resolve().parent
COUNT = {"calls": 0, "samples": 0}
_orig = _simulate.simulate


def _counted(system, t, *args, **kwargs):
    COUNT["calls"] += 1
    COUNT["samples"] += len(t)
    return _orig(system, t, *args, **kwargs)


def main(argv: list[str]) -> int:
    """Run the grid benchmark with ``argv`` and print the count."""
    _simulate.simulate = _counted  # the fitter imports it at each call (identify/sim.py)
    sys.argv = [str(HERE / "bench_identify_grid.py")] + argv
    sys.path.insert(0, str(HERE))
    try:
        runpy.run_path(str(HERE / "bench_identify_grid.py"), run_name="__main__")
    except SystemExit:
        pass
    print("COUNT", json.dumps(COUNT))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
