"""Bad model, build and run input: each gives a one-line lagrange_gen error, never a deep Python traceback."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.common.errors import DataError, ModelError, SimulationError
from lagrange_gen.identify.data import check_against
from lagrange_gen.definition.units import si_factor

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("kw,msg", [
    (dict(y0="ab"), "y0 must be numbers"),
    (dict(rtol="a"), "rtol and atol must be positive numbers"),
    (dict(atol=None), "rtol and atol must be positive numbers"),
    (dict(inputs=[np.zeros(11)]), "inputs must be a dict"),
    (dict(params=["a", "b"]), "params must be {name: value} or a vector"),
])
def test_simulate_rejects_malformed_arguments(kw, msg, systems):
    s = systems("quarter_car")
    t = np.linspace(0.0, 1.0, 11)
    kw = dict(kw)
    kw.setdefault("inputs", {n: np.zeros(11) for n in s.inputs})
    with pytest.raises((SimulationError, ModelError), match=msg.replace("{", r"\{").replace("}", r"\}")):
        lg.simulate(s, t, **kw)


def test_parameter_bounds_that_are_not_numbers_are_refused():
    m = lg.Model("lg_bounds")
    with pytest.raises(ModelError, match="bounds must be two numbers"):
        m.parameter("k", 1.0, unit="N/mm", bounds=(0, "x"))
    assert m.name_kind("k") is None  # the name is not taken by the failed definition
    k = m.parameter("k", 1.0, unit="N/mm", bounds=(0.5, 2.0))
    assert m.parameter_info["k"].bounds == (500.0, 2000.0) and k.name == "k"


def test_dimensionless_units_convert():
    assert si_factor("percent") == pytest.approx(0.01)
    assert si_factor("permille") == pytest.approx(0.001)
    m = lg.Model("lg_units_pct")
    (mu,) = m.parameters(mu=(30.0, "percent"))
    assert m.defaults[mu] == pytest.approx(0.3)


def test_repeated_time_message_is_plain(tmp_path):
    p = tmp_path / "d.csv"
    t = np.arange(12) * 0.5
    t[5] = t[4]
    np.savetxt(p, np.c_[t, np.sin(t)], delimiter=",", header="t,y", comments="")
    with pytest.raises(DataError) as ei:
        check_against(p, [], ["y"])
    assert "t = 2.0 after 2.0" in str(ei.value) and "np.float64" not in str(ei.value)
