"""One table per choice (lagrange_gen/common/choices.py) pinned to everything that offers or acts on it:
the rendered dispatch of the compiled ``integrate``, the runtime's accepted names, every CLI's choices."""
from __future__ import annotations

import argparse
import re

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.cli.main import COMMANDS, make_parser
from lagrange_gen.codegen import generate
from lagrange_gen.common import choices
from lagrange_gen.common.choices import BACKENDS, FIT_BACKENDS, INTEGRATORS, INTERSAMPLE, INTERSAMPLE_MODES
from lagrange_gen.common.errors import SimulationError
from lagrange_gen.definition import inputs as _inputs
from lagrange_gen.identify import sim as _sim
from lagrange_gen.runtime import simulate as _simulate

#: option -> (its table, the commands that must offer it)
OPTIONS = {"--method": (INTEGRATORS, {"simulate", "sweep"}),
           "--intersample": (INTERSAMPLE_MODES, {"simulate", "fit"}),
           "--backend": (FIT_BACKENDS, {"fit"})}


def _options_of_every_command() -> dict[str, dict[str, argparse.Action]]:
    """command -> {option string: action} of each subcommand, its lazy arguments loaded."""
    out = {}
    for name in COMMANDS:
        parser = make_parser(active=name)
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        out[name] = {s: a for a in sub.choices[name]._actions for s in a.option_strings}
    return out


def test_every_cli_takes_its_choices_and_help_from_the_tables():
    found = {opt: set() for opt in OPTIONS}
    for command, opts in _options_of_every_command().items():
        for opt, (table, _) in OPTIONS.items():
            if opt not in opts:
                continue
            action = opts[opt]
            assert list(action.choices) == [r.name for r in table], f"{command} {opt}"
            for row in table:  # the help names every choice with its table description
                assert f"{row.name}: {row.description}" in action.help, f"{command} {opt} help misses {row.name}"
            found[opt].add(command)
    for opt, (_, commands) in OPTIONS.items():
        assert commands <= found[opt], f"{opt} expected on {sorted(commands)}, found on {sorted(found[opt])}"


def test_runtime_names_come_from_the_integrator_table():
    assert _simulate.METHODS == {n: r.code for r in INTEGRATORS for n in (r.name, *r.aliases)}
    assert set(_simulate.STIFF_METHODS) == {n for r in INTEGRATORS if r.needs_jacobian for n in r.names}
    assert _inputs.INTERSAMPLE == INTERSAMPLE == tuple(c.name for c in INTERSAMPLE_MODES)
    assert _sim.BACKENDS == BACKENDS == tuple(c.name for c in FIT_BACKENDS)


def _dispatch(text: str) -> dict[int, tuple[str, str]]:
    """code -> (the name in its comment, the function called) of integrate()'s rendered dispatch."""
    block = text[text.index("def integrate("):]
    pairs = re.findall(r"^ +(?:if|elif) method == (\d+):  # (\w+)\n +r = (\w+)\(", block, flags=re.M)
    return {int(c): (n, f) for c, n, f in pairs}


def test_rendered_dispatch_is_the_table(eoms):
    text = generate(eoms("oscillator")).source
    rows = [r for r in INTEGRATORS if r.function]
    assert _dispatch(text) == {r.code: (r.name, r.function) for r in rows}
    # each dispatched function exists: a C function of the core or a cdef function of the module
    for r in rows:
        extern = re.search(rf"^    int {r.function} \"(lg_\w+)\"\(", text, flags=re.M)
        if extern:
            assert re.search(rf"^LG_CORE_FN int {extern.group(1)}\(", text, flags=re.M), r.function
        else:
            assert re.search(rf"^cdef int {r.function}\(", text, flags=re.M), r.function
    # the code check before the dispatch and the docstring list the same rows
    assert f"if method not in {tuple(r.code for r in rows)!r}:" in text
    for r in rows:
        assert f"    {r.code} {r.name}, {r.description}." in text


def test_table_rows_are_consistent():
    rows = INTEGRATORS
    assert len({r.code for r in rows}) == len(rows)
    assert len({n for r in rows for n in r.names}) == sum(len(r.names) for r in rows)
    for r in rows:
        assert set(r.args) <= set(choices.INTEGRATOR_ARGS)
        assert (r.reuses_jacobian <= r.needs_jacobian) and (r.implicit <= r.needs_jacobian)
        assert ("dt" in r.args) == (bool(r.function) and not r.adaptive)
        assert {"rtol", "atol"} <= set(r.args) or not r.adaptive
        assert choices.integrator(r.code) is r and all(choices.integrator(n.upper()) is r for n in r.names)
    with pytest.raises(KeyError):
        choices.integrator("euler")


@pytest.mark.slow  # compiles a model
def test_every_name_and_alias_runs_its_row(systems):
    s = systems("oscillator")
    t = np.linspace(0.0, 1.0, 51)
    for r in INTEGRATORS:
        runs = [lg.simulate(s, t, inputs={"w": 0.01 * np.sin(3.0 * t)}, y0=[0.1, 0.0], method=n,
                            dt=1e-3 if not r.adaptive else None) for n in r.names]
        for n, res in zip(r.names, runs):
            assert res.stats["method"] == n
            assert np.array_equal(res.x, runs[0].x), f"{n} is not the same integrator as {r.name}"
    with pytest.raises(SimulationError, match="unknown method 'euler'; use one of " +
                       re.escape(", ".join(sorted(_simulate.METHODS)))):
        lg.simulate(s, t, inputs={"w": 0 * t}, method="euler")


@pytest.mark.slow  # compiles a model
def test_compiled_integrate_refuses_a_code_outside_the_table(systems):
    s = systems("oscillator")
    t = np.linspace(0.0, 1.0, 5)
    X = np.empty((t.size, s.nx))
    bad = max(r.code for r in INTEGRATORS) + 1
    with pytest.raises(ValueError, match=f"unknown method code {bad}: the compiled integrators are 0 rk4"):
        s.module.integrate(bad, t, np.zeros(s.nx), s.defaults, np.array([0.0, 1.0]), np.zeros(0), 1e-6, 1e-8,
                           0.0, 0.0, 0.0, 1000, np.full(s.nx, 1e8), X)
