"""Seed 002 on the finite-element rail (examples/vehicle_track_talebitooti.py rail="fe", examples/vehicle_track_fe_run.py).

- the model has the paper's 44 nodes and 40 sleepers: 86 free nodal values (pinned ends), 40
  sleepers and the 10 vehicle DOF, and per-actuator PID gains when asked;
- the genetic algorithm of the GA study: keeps its elite (the best cost never rises), makes
  round(crossover (P - 1)) children by crossover, and finds the minimum of a bowl;
- the steady-state harmonic cost the GA uses equals the time-domain run's cost (small model,
  compiled: slow).
"""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _example(name: str):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def fe_run():
    return _example("vehicle_track_fe_run")


def test_fe_model_has_the_papers_nodes_and_sleepers(fe_run):
    VT = fe_run.VT
    assert VT.fe_nodes(40) == 44
    m = VT.build_model(rail="fe", active=True, per_actuator=True, moving=False, contact="bilateral")
    names = m.rail.modal_names()
    assert len(names) == len(m.rail.coordinates) == 2 * 44 - 2 and "w_r0" not in names and "th_r0" in names
    assert len(m.supports.sleepers) == 40
    assert {"Kp1", "Ki1", "Kd1", "Kp2", "Ki2", "Kd2"} <= {p.name for p in m.defaults}
    assert m.rail.n_elements == 43 and m.rail.length == pytest.approx(24.6)


def test_genetic_algorithm_keeps_its_elite_and_finds_a_bowl(fe_run):
    calls = []

    def bowl(X):
        calls.append(len(X))
        return ((X - np.array([0.3, -0.2, 0.1])) ** 2).sum(axis=1)

    r = fe_run.genetic_algorithm(bowl, [(-1, 1)] * 3, population=20, generations=60, crossover=0.8, seed=3)
    assert calls[0] == 20 and all(c == 19 for c in calls[1:]) and r["evaluations"] == 20 + 60 * 19
    assert all(b >= a for a, b in zip(r["history"][1:], r["history"][:-1]))   # elitism: never worse
    np.testing.assert_allclose(r["x"], [0.3, -0.2, 0.1], atol=0.05)
    assert r["history"][-1] < 1e-2 * r["history"][0]


@pytest.mark.slow
def test_steady_harmonic_cost_equals_the_time_domain_run(fe_run):
    """Small FE model (16 sleepers): the GA's steady-state cost against the 4 s lsim run over 1-4 s."""
    kw = dict(n_sleepers=16, rail="fe", n_nodes=fe_run.VT.fe_nodes(16), contact="bilateral", active=True,
              moving=False, per_actuator=True)
    _, _, system = fe_run.built(**kw)
    run = fe_run.LTIRun(system, "harmonic", 10.0)
    run.passive = run.rms(run.response(system, {})["acc_body"])
    names = ["Kp1", "Ki1", "Kd1", "Kp2", "Ki2", "Kd2"]
    steady = fe_run.SteadyHarmonicCost(system, run, 10.0, names)
    for gains in ({"Kd1": 1e5, "Kd2": 1e5}, {"Kp1": 5e4, "Ki1": 1e4, "Kd1": 1.4e5, "Kd2": 8e4}):
        assert steady(gains) == pytest.approx(run(system, gains, 0)["cost"], abs=0.05)
    assert steady({}) == pytest.approx(1.0)
    both = fe_run.SteadyHarmonicCost(system, run, [10.0, 30.0], names)
    g = {"Kd1": 1e5, "Kd2": 1e5}
    assert both(g) == pytest.approx((steady(g) + fe_run.SteadyHarmonicCost(system, run, 30.0, names)(g)) / 2, rel=1e-9)
