"""The freight car's FMU against lg.simulate at 100 km/h over the paper's track (issue 27, check 3).

Drives ``benchmarks/bench_fmu_freight.py`` (one copy of the driver): ``examples/freight_18_9996.py`` on the
smoothed friction law (``friction="smooth"``: the model's default is true stick), exported (its eight flange contacts' switching relations as event indicators),
2 s of co-simulation on 1 ms communication steps through FMPy's raw API (the 16 track inputs with their
companions ``*_dot`` and their first and second derivatives from a cubic spline of the samples), against
``lg.simulate`` (DOPRI5, rtol 1e-8, spline inputs).  Measured on this branch: largest difference of an
output 1.24 % of its range (``S_cz21``), median over the outputs 0.027 %; ``lg.simulate``'s own spread
between spline and first-order-hold inputs is 1.0 %.
"""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

pytest.importorskip("fmpy")
ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_fmu_freight  # noqa: E402

#: the stated tolerance (docs/fmu.md, "The freight car at 100 km/h"): largest output difference, of its range
MAX_REL = 1.5e-2
MEDIAN_REL = 1e-3


@pytest.mark.slow
def test_freight_fmu_cosimulation_matches_lg_simulate():
    r = bench_fmu_freight.main(t_end=2.0, dt=1e-3, speed=100.0, friction="smooth")
    assert r["event_indicators"] == 8  # the flange contacts' switches, located by a model-exchange importer
    assert r["max_rel_error"] < MAX_REL, (r["worst_output"], r["max_rel_error"])
    assert r["median_rel_error"] < MEDIAN_REL, r["median_rel_error"]
    # the difference is the size of lg.simulate's own spread between two joins of the samples, not larger
    assert r["max_rel_error"] < 1.5 * r["spline_vs_foh_spread_max"], r
