"""A second effect that re-describes one already in the model is refused (issue 22, the brief's items 1 and 3).

Two rules, checked here on synthetic refit contexts (no simulation; the fits that motivated them
are ``tests/identify/test_quarter_car_friction.py`` and the Stribeck records of the detection benchmark):

- a saturating hysteresis loop (softening Bouc-Wen, Jenkins) whose loop force is within the kinetic
  level of a friction already at its element is that friction's pre-sliding shape (Dahl's model is
  the Bouc-Wen law at exponent 1), not a restoring force with memory (``plausible``);
- a refit that collapses a positive amplitude of an effect already in the model (a Coulomb friction
  taking over a Stribeck friction's kinetic level) re-describes that effect (``physical``).
"""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from lagrange_gen.identify.effects import KINDS, Candidate
from lagrange_gen.identify.effects.base import loop_within_friction
from lagrange_gen.identify.gates import COLLAPSE, GATES, RefitContext

STATS = {"p": 1e-12, "F": 80.0, "share": 0.8, "contribution": 50.0, "signal": 0.1}
#: the atan-friction quarter car's spurious loop (tests/identify/test_quarter_car_friction.py, before the rule)
BW = {"alpha": 3914.0, "beta_gamma": 250.58, "beta_delta": 2010.7}


def _gate(name: str):
    return next(g for g in GATES if g.name == name)


def _friction(site: str = "susp") -> Candidate:
    return Candidate("coulomb_friction", (site,), {"v0": 0.02, "rate_rms": 0.02}, label=f"{site}_friction",
                     init={"force": 200.0, "v0": 0.02})


def _ctx(cand: Candidate, values: dict, effects: list, refit_values: dict, current_values: dict) -> RefitContext:
    setup = SimpleNamespace(effects=effects)
    names = cand.param_names()
    refit = SimpleNamespace(values={**refit_values, **{names[k]: v for k, v in values.items()}}, at_bound={})
    ctx = RefitContext(setup, SimpleNamespace(values=current_values), cand, refit, values, 6.0)
    ctx.stats = dict(STATS)
    return ctx


def test_loop_forces_of_the_hysteresis_kinds():
    bw = Candidate("bouc_wen", ("susp",), {}, label="susp_boucwen")
    assert KINDS["bouc_wen"].loop_force(bw, BW) == pytest.approx(3914.0 / (250.58 + 2010.7))  # 1.73 N
    assert KINDS["bouc_wen"].loop_force(bw, {"alpha": 400.0, "beta_gamma": 14.0, "beta_delta": -33.0}) == float("inf")
    jk = Candidate("jenkins", ("susp",), {}, label="susp_jenkins")
    assert KINDS["jenkins"].loop_force(jk, {"stiffness": 600.0, "slip_deflection": 0.01}) == pytest.approx(6.0)
    fr = _friction()
    assert KINDS["coulomb_friction"].friction_level(fr, {"force": 205.0, "v0": 0.008}) == 205.0
    st = Candidate("stribeck_friction", ("susp",), {}, label="susp_stribeck")
    assert KINDS["stribeck_friction"].friction_level(st, {"force": 55.0, "dstatic": 44.0}) == 55.0
    for k in ("cubic_stiffness", "harmonic_force", "quadratic_damping"):  # no friction, no loop
        assert KINDS[k].friction_level(None, {}) == 0.0 and KINDS[k].loop_force(None, {}) == 0.0


@pytest.mark.parametrize("kind,values", [("bouc_wen", BW), ("jenkins", {"stiffness": 3000.0, "slip_deflection": 5e-4})])
def test_a_small_loop_at_a_friction_element_is_refused(kind, values):
    cand = Candidate(kind, ("susp",), {}, label=f"susp_{KINDS[kind].short}")
    fr = _friction()
    ctx = _ctx(cand, values, [fr], {"susp_friction_force": 205.0, "susp_friction_v0": 0.008},
               {"susp_friction_force": 206.6, "susp_friction_v0": 0.0084})
    r = _gate("plausible").check(ctx)
    assert not r.passed and "coulomb_friction of 205 N already at susp" in r.reason and "Dahl" in r.reason, r.reason
    # the same loop elsewhere, or larger than the friction, or with no friction in the model, is a loop
    assert loop_within_friction(cand, values, [(_friction("tyre"), {"force": 205.0})]) == ""
    assert loop_within_friction(cand, values, [(fr, {"force": 1.0})]) == ""
    assert _gate("plausible").check(_ctx(cand, values, [], {}, {})).passed


def test_a_stiffening_loop_does_not_saturate_and_is_kept():
    cand = Candidate("bouc_wen", ("susp",), {}, label="susp_boucwen")
    values = {"alpha": 400.0, "beta_gamma": 14.0, "beta_delta": -33.0}
    assert loop_within_friction(cand, values, [(_friction(), {"force": 205.0})]) == ""


def test_a_refit_that_collapses_an_effect_already_in_the_model_is_refused():
    """The Stribeck record's round 2 (detection benchmark, stribeck_friction_04 before the fix): the Coulomb
    refit took over the Stribeck's kinetic level (55 N -> 2.8e-8 N)."""
    st = Candidate("stribeck_friction", ("susp",), {"v0": 0.011, "stribeck_velocity": 0.07, "rate_rms": 0.2},
                   label="susp_stribeck", init={"force": 50.0, "dstatic": 40.0, "stribeck_velocity": 0.07, "v0": 0.011})
    cand = _friction()
    before = {"susp_stribeck_force": 55.0, "susp_stribeck_dstatic": 45.0}
    ctx = _ctx(cand, {"force": 55.6, "v0": 0.0052}, [st], {"susp_stribeck_force": 2.8e-8,
                                                           "susp_stribeck_dstatic": 45.8}, before)
    r = _gate("physical").check(ctx)
    assert not r.passed and "collapses stribeck_friction at susp" in r.reason, r.reason
    # a refit that only shrinks it (not by COLLAPSE) adds to it
    ctx = _ctx(cand, {"force": 55.6, "v0": 0.0052}, [st], {"susp_stribeck_force": 100 * COLLAPSE * 55.0,
                                                           "susp_stribeck_dstatic": 45.8}, before)
    assert _gate("physical").check(ctx).passed


def test_the_stribeck_smoothing_is_fitted_and_its_sharp_limit_is_an_answer():
    k = KINDS["stribeck_friction"]
    st = Candidate("stribeck_friction", ("susp",), {"v0": 0.01, "stribeck_velocity": 0.06, "rate_rms": 0.2},
                   label="susp_stribeck")
    assert "v0" not in st.fixed_keys()
    lo, hi = k.refit_bounds(st, 10.0)["v0"]
    assert lo == pytest.approx(2e-4) and hi == pytest.approx(1.0)
    assert ("v0", "lower") in k.limit_bounds
