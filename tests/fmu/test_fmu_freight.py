"""The freight car's FMU against lg.simulate at 100 km/h over the paper's track (issue 27, check 3).

Drives ``benchmarks/bench_fmu_freight.py`` (one copy of the driver): ``examples/freight_18_9996.py`` on the
smoothed friction law (``friction="smooth"``: the model's default is true stick), exported (its eight flange contacts' switching relations as event indicators),
2 s of co-simulation on 1 ms communication steps through FMPy's raw API (the 16 track inputs with their
companions ``*_dot`` and their first, second and third derivatives from a cubic spline of the samples: over
a step the inputs are the spline's own cubic), against ``lg.simulate`` (DOPRI5, rtol 1e-8, spline inputs).
Measured on this branch: largest difference of an output 2.8e-7 of its range (``S_cz11``), median 5.4e-8;
with the derivatives to second order only (before h27m) 1.24 % and 2.7e-4, the size of ``lg.simulate``'s
own spread between spline and first-order-hold inputs (1.0 %).  And the car with true stick in both
interfaces.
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
    # the inputs over each step are the spline's cubic (derivatives to third order): the two runs differ by
    # their integrations only (to second order the difference was 1.24 %, the inputs' third-order term)
    assert r["max_rel_error"] < 1e-5, (r["worst_output"], r["max_rel_error"])
    assert r["median_rel_error"] < 1e-6, r["median_rel_error"]


@pytest.mark.slow
def test_freight_true_friction_model_exchange_and_cosimulation_match_lg_simulate():
    """The car with true stick (``LAGRANGE_GEN_FREIGHT_FRICTION=true``: 10 DryFriction contacts), 2 s at 100 km/h
    on 1 ms output intervals / communication steps, in FMPy's model exchange (CVode, rtol 1e-8) and the FMU's
    co-simulation, against lg.simulate (380 switches).  Model exchange used to chatter after the first wedge
    slipped from rest (CVode's error of 3e-9 m/s in the rate against a margin of 1e-14) and did not reach 0.3 s
    in 10 min; now it has lg.simulate's switches and its outputs agree to the smoothed car's tolerances
    (FMPy interpolates the inputs linearly).  Co-simulation, with the inputs' derivatives to third order,
    agrees to the integration."""
    runs = bench_fmu_freight.main(t_end=2.0, dt=1e-3, speed=100.0, friction="true", interface=("me", "cs"),
                                  timeout=300.0)
    me, cs = runs["me"], runs["cs"]
    assert me["event_indicators"] == 28  # the 8 flange relations and 2 per contact
    n_lg = me["lg_simulate_switches"]
    assert abs(me["fmu_me_events"] - n_lg) <= 0.05 * n_lg, (me["fmu_me_events"], n_lg)
    for r in (me, cs):
        assert r["median_rel_error"] < MEDIAN_REL, (r["interface"], r["median_rel_error"])
    assert me["max_rel_error"] < MAX_REL, (me["worst_output"], me["max_rel_error"])
    assert me["max_rel_error"] < 1.5 * me["spline_vs_foh_spread_max"], me
    # co-simulation with the spline's cubic over each step: lg.simulate's switches, to its integration
    # (measured 1.1e-6; with derivatives to second order 7.1 %, extra short slips of wedges at their limit)
    assert cs["max_rel_error"] < 1e-5, (cs["worst_output"], cs["max_rel_error"])
