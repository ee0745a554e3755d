"""The freight car on S1002/UIC60 tables: the static wheel load is in the contact (issue 29, session 8).

Before session 8 each wheel's track-bed element carried only the load's change ``k d + c d'``: the
lateral normal force ``-s Q tan(delta)`` lacked the static load's share, so that a wheel on its
flange with less than the static load was pushed *toward* derailment (docs/wheel_rail.md, section 6).
"""
from __future__ import annotations

import re
import runpy
import warnings
from pathlib import Path

import pytest

import lagrange_gen as lg

CAR = Path(__file__).parents[2] / "examples" / "freight_18_9996.py"


@pytest.mark.slow
def test_static_wheel_load_pushes_the_rails_apart_and_balances_the_wheelsets():
    """At q = 0 (the wheelsets centred, the rails undeflected) the static load's lateral part
    ``Q0 tan(delta_0)`` pushes each rail outward (tan delta_0 = 0.024 on the 1:40 rail: 2.8 kN): the
    derivation's equilibrium check names the rails q22..q29 and nothing else, so that on each
    wheelset the weight and the two loads balance (vertical, roll and lateral)."""
    ns = runpy.run_path(str(CAR), init_globals={"WHEEL_RAIL": "profiles", "FRICTION": "smooth"})
    assert ns["NORMAL"] == "static"
    eom = lg.derive(ns["model"])
    Q0 = (85600.0 + 2 * 600.0 + 4 * 400.0 + 4 * 1400.0) * 9.81 / 8
    tan0 = float(ns["CONTACT"].evaluate("tan_left", 0.0))
    assert 0.02 < tan0 < 0.03
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        eom.K
    msg = [str(w.message) for w in caught if "is not an equilibrium" in str(w.message)]
    assert len(msg) == 1, msg                                   # the old element: no such force, no warning
    m = re.search(r"generalised force on (q\d+) is .* = (-?[0-9.e+]+) at the default parameters "
                  r"\(and on ([q0-9, ]+)\)", msg[0])
    assert m is not None, msg[0]
    assert m.group(1) == "q22" and float(m.group(2)) == pytest.approx(-Q0 * tan0, rel=0.01)  # left rail, outward
    assert m.group(3).split(", ") == [f"q{k}" for k in range(23, 30)]
