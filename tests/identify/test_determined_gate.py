"""The 'determined' gate: an effect whose fitted parameter ended at a bound of its refit is refused.

A flexible mode's damping ratio at the lower bound of its refit (0.002) means the data did not
determine it: a lightly damped resonance fitted to a line of a periodic input (EMPS, docs/studies/emps.md).
No simulation: the gates see a synthetic refit context.
"""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from lagrange_gen.identify.effects import Candidate
from lagrange_gen.identify.effects.coulomb_friction import V0_BOUNDS
from lagrange_gen.identify.effects.flexible_mode import ZETA_BOUNDS
from lagrange_gen.identify.gates import BOUND_TOL, GATES, RefitContext, evaluate, rules_text

STATS = {"p": 1e-12, "F": 80.0, "share": 0.8, "contribution": 50.0, "signal": 0.1}


def _ctx(zeta: float, frequency: float = 0.48, at_bound: dict | None = None) -> RefitContext:
    # the scoring started the mode at 0.48 Hz: the refit keeps it within a factor 1.25 of that
    cand = Candidate("flexible_mode", ("q",), {"frequency": 0.48, "damping_ratio": 0.03}, label="q_flex",
                     init={"mass": 0.02, "frequency": 0.48, "damping_ratio": 0.03})
    refit = SimpleNamespace(at_bound=at_bound or {})
    ctx = RefitContext(None, None, cand, refit, {"mass": 0.02, "frequency": frequency, "damping_ratio": zeta}, 24.8)
    ctx.stats = dict(STATS)
    return ctx


def _gate(name: str):
    return next(g for g in GATES if g.name == name)


def test_damping_ratio_at_its_lower_bound_is_refused():
    lo = ZETA_BOUNDS[0]
    got = evaluate(_ctx(lo * (1 + 1e-12)))
    assert [(g.gate, g.passed) for g in got][-1] == ("determined", False)
    assert "damping_ratio" in got[-1].reason and "lower bound" in got[-1].reason
    # within the tolerance of the bound counts as at it; clearly inside the range does not
    assert not _gate("determined").check(_ctx(lo * (1 + 0.5 * BOUND_TOL))).passed
    assert _gate("determined").check(_ctx(lo * (1 + 20 * BOUND_TOL))).passed
    assert _gate("determined").check(_ctx(0.03)).passed


def test_frequency_at_its_upper_bound_and_the_optimisers_flag_are_refused():
    bad = _gate("determined").check(_ctx(0.03, frequency=0.48 * 1.25))
    assert not bad.passed and "frequency" in bad.reason and "upper bound" in bad.reason
    # the fit's own at_bound verdict is honoured even beyond the relative tolerance
    flagged = _gate("determined").check(_ctx(0.05, at_bound={"q_flex_damping_ratio": ("lower", 0.002)}))
    assert not flagged.passed and "lower bound" in flagged.reason


def test_kinds_without_refit_bounds_pass_and_the_rules_name_the_gate():
    cand = Candidate("coulomb_friction", ("guide",), {"v0": 1e-4}, label="guide_fric", init={"force": 18.0})
    ctx = RefitContext(None, None, cand, SimpleNamespace(at_bound={}), {"force": 18.7, "v0": 1e-4}, 24.8)
    assert _gate("determined").check(ctx).passed
    assert "determined by the data" in rules_text()
    assert [g.name for g in GATES].index("determined") < [g.name for g in GATES].index("plausible")


@pytest.mark.parametrize("zeta", [ZETA_BOUNDS[1], ZETA_BOUNDS[1] * (1 - 0.1 * BOUND_TOL)])
def test_damping_ratio_at_its_upper_bound_is_refused(zeta):
    r = _gate("determined").check(_ctx(zeta))
    assert not r.passed and "upper bound" in r.reason


def test_a_bound_that_is_a_limit_of_the_law_passes():
    # a Coulomb friction's smoothing v0 at its lower bound is practically sign(v): an answer, not a
    # failure; at its upper bound (friction saturating only at the largest rates) it is refused
    sv = 0.05
    cand = Candidate("coulomb_friction", ("guide",), {"v0": 0.1 * sv, "rate_rms": sv}, label="guide_fric",
                     init={"force": 18.0, "v0": 0.1 * sv})
    lo, hi = V0_BOUNDS[0] * sv, V0_BOUNDS[1] * sv
    ctx = RefitContext(None, None, cand, SimpleNamespace(at_bound={"guide_fric_v0": ("lower", lo)}),
                       {"force": 18.7, "v0": lo}, 24.8)
    assert _gate("determined").check(ctx).passed
    ctx.values = {"force": 18.7, "v0": hi}
    ctx.refit = SimpleNamespace(at_bound={})
    r = _gate("determined").check(ctx)
    assert not r.passed and "v0" in r.reason and "upper bound" in r.reason
