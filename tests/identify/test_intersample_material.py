"""Another reconstruction of the inputs is taken only for a material share of the excess over the noise.

The grid's ``coulomb_friction_02`` (a wheelset, 60 s at 200 Hz) switched its inputs to a first-order
hold before any effect, for an NRMSE 0.03407 -> 0.03397 (BIC -206 on 36000 correlated samples,
0.9 % of the residual beyond the noise), and then found the friction beside it: the switch was a
sliver of the missing friction.  The switch now meets the rule every effect meets (at least
``MIN_SHARE`` of the excess).  The fits are replaced by stand-ins: only the decision is tested.
"""
from __future__ import annotations

from types import SimpleNamespace

import pytest

from lagrange_gen.identify import holdout
from lagrange_gen.identify.trace import MIN_SHARE


class _Res:
    def __init__(self, rss: float, nrmse: float, bic: float):
        self.rss, self.nrmse_total, self._bic, self.residual, self.values = rss, nrmse, bic, None, {}

    def bic(self) -> float:
        return self._bic


def _run(monkeypatch, rss_alt: float, bic_alt: float, rss_noise: float = 0.4):
    base = _Res(1.0, 0.034, 0.0)
    alt = {"foh": _Res(rss_alt, 0.034 * rss_alt ** 0.5, bic_alt), "zoh": _Res(3.0, 0.06, 4e4)}
    monkeypatch.setattr(holdout, "_with_modes", lambda setup, modes: SimpleNamespace(mode=modes["u"]))
    monkeypatch.setattr(holdout, "noise_rss", lambda setup, r: (rss_noise, {}))
    monkeypatch.setattr(holdout, "fit", lambda setup, start=None, max_nfev=None: alt[setup.mode])
    monkeypatch.setattr(holdout, "_delay_instead", lambda st, best, log: None)
    monkeypatch.setattr(holdout, "_linear_share", lambda setup, base, rss_noise: 1.0)   # always refitted
    st = SimpleNamespace(setup=SimpleNamespace(trials=[SimpleNamespace(intersample={"u": "spline"})]),
                         current=base)
    return holdout.intersample_candidate(st, lambda m: None), st


def test_material_share_closed_form():
    assert holdout.material_share(1.0, 0.7, 0.4) == pytest.approx(0.5)
    assert holdout.material_share(0.4, 0.39, 0.4) == 0.0  # at the noise already
    assert holdout.material_share(1.0, float("nan"), 0.4) == 0.0


def test_a_sliver_of_the_excess_is_not_taken(monkeypatch):
    """BIC -206 and a lower NRMSE, but 0.9 % of the excess: refused, and the evidence says why."""
    out, st = _run(monkeypatch, rss_alt=1.0 - 0.009 * 0.6, bic_alt=-206.0)
    assert out["modes"] == {"u": "foh"} and out["accepted"] is False
    assert "0.9 % of the excess over the noise" in out["evidence"]
    assert f"at least {100 * MIN_SHARE:.0f} % of the excess" in out["evidence"]
    assert not hasattr(st.current, "mode")  # the state keeps the declared reconstruction


def test_a_record_held_otherwise_is_still_switched(monkeypatch):
    """A switch that removes most of the excess (a record whose inputs are held otherwise) is taken."""
    out, st = _run(monkeypatch, rss_alt=0.45, bic_alt=-5000.0)
    assert out["accepted"] is True and out["modes"] == {"u": "foh"}
    assert st.setup.mode == "foh"
