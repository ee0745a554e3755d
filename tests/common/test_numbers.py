"""The one finite-number check (lagrange_gen.common.numbers) and the places routed through it:
``--params`` (lagrange_gen.cli.options), the sweep's options and grid, parameter vectors."""
from __future__ import annotations

import math

import numpy as np
import pytest

from lagrange_gen.cli import main as cli_main
from lagrange_gen.cli.options import parse_params
from lagrange_gen.common.errors import DataError, ModelError
from lagrange_gen.common.numbers import finite, finite_array, parse_finite, positive
from lagrange_gen.definition.params import parameter_vector
from lagrange_gen.sweeps.table import SweepError


def test_parse_finite_positive_and_finite_messages():
    assert parse_finite(" 2.5e3 ", "--x", DataError) == 2500.0
    with pytest.raises(DataError, match=r"^--x: the value 'abc' is not a number$"):
        parse_finite("abc", "--x", DataError)
    with pytest.raises(DataError, match=r"^--x: the HI '1e400' is not a finite number \(a double holds at most 1\.798e\+308\)$"):
        parse_finite("1e400", "--x", DataError, what="HI")
    with pytest.raises(DataError, match="'-inf' is not a finite number"):
        parse_finite("-inf", "--x", DataError)
    assert positive(0.25, "--dt", DataError, what="time step") == 0.25
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(DataError, match=r"^--dt must be a positive time step, got "):
            positive(bad, "--dt", DataError, what="time step")
    with pytest.raises(ModelError, match="is a boolean"):
        positive(True, "--dt")
    with pytest.raises(ModelError, match=r"^k must be finite, got nan$"):
        finite(float("nan"), "k")
    with pytest.raises(DataError, match=r"^--t-end must be a finite time, got inf$"):
        finite(math.inf, "--t-end", DataError, what="time")


def test_finite_array_names_the_bad_entries():
    assert finite_array([1.0, 2.0], "v").tolist() == [1.0, 2.0]
    with pytest.raises(ModelError, match=r"^parameter vector: k is not finite \(nan\)$"):
        finite_array([1.0, np.nan], "parameter vector", names=["m", "k"])
    with pytest.raises(ModelError, match=r"^p: m, k are not finite \(inf, nan\)$"):
        finite_array([np.inf, np.nan], "p", names=["m", "k"])
    with pytest.raises(ModelError, match=r"v must be finite; v\[1, 0\] = nan"):
        finite_array([[1.0], [np.nan]], "v")
    with pytest.raises(ModelError, match="parameter vector: k is not finite"):
        parameter_vector(["m", "k"], [1.0, 2.0], np.array([1.0, np.nan]))


def test_parse_params_is_the_cli_wings_one_parser():
    assert parse_params("") == {} and parse_params(" a = 1 , ,b=2e3,") == {"a": 1.0, "b": 2000.0}
    for text, msg in [("a", "'a' is not name=value"), ("=1", "'=1' has no parameter name"),
                      ("a=1,a=2", "'a' is given more than once"), ("a=x", "the value of a 'x' is not a number"),
                      ("a=nan", "the value of a 'nan' is not a finite number")]:
        with pytest.raises(DataError, match=f"^--params: {msg}"):
            parse_params(text)
    import lagrange_gen.cli.critical_speed as cs
    import lagrange_gen.cli.modes as modes
    import lagrange_gen.cli.sweep as sweep_cli
    import inspect

    for mod in (cli_main, cs, modes, sweep_cli):  # every command reads --params with it
        assert "_parse_params" not in inspect.getsource(mod) and "parse_params(args.params)" in inspect.getsource(mod)


def test_sweep_options_and_grid_values_go_through_the_check(tmp_path, capsys):
    base = ["sweep", str(tmp_path / "m.py"), "--grid", "k=1:2:1", "--metric", "rms:x"]
    assert cli_main.main([*base, "--t-end", "1", "--dt", "2"]) == 1
    assert "error: --dt (2 s) must be shorter than --t-end (1 s)" in capsys.readouterr().err
    assert cli_main.main([*base, "--t-end", "nan"]) == 1
    assert "error: --t-end must be a positive time, got nan" in capsys.readouterr().err
    from lagrange_gen.sweeps.sweep import _check_values

    assert _check_values("k", [1.0, 2]) == [1.0, 2]
    with pytest.raises(SweepError, match=r"^grid\['k'\]\[1\] must be finite, got nan$"):
        _check_values("k", [800.0, float("nan")])
