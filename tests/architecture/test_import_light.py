"""``import lagrange_gen`` and loading a model file stay light.

Each check runs in a fresh interpreter and looks at ``sys.modules``: the package import must not
pull in sympy or any heavy optional dependency, and loading a model file must not import the
optional dependencies nor ``sympy.physics`` (its unit systems cost ~0.5 s) once the unit records
are in the cache folder.  The unit records themselves must equal a fresh parse.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import sympy as sp

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("scipy", "pandas", "dask", "matplotlib", "jinja2", "Cython")

_PROBE = r"""
import json, sys
import lagrange_gen as lg
before = sorted(sys.modules)
if len(sys.argv) > 1:
    lg.load_model(sys.argv[1])
print(json.dumps({"after_import": before, "after_load": sorted(sys.modules)}))
"""


def _probe(tmp_path: Path, *args: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), LAGRANGE_GEN_CACHE_DIR=str(tmp_path / "cache"),
               LAGRANGE_GEN_BUILD_DIR=str(tmp_path / "build"))
    out = subprocess.run([sys.executable, "-c", _PROBE, *args], env=env, capture_output=True, text=True,
                         check=True, cwd=str(tmp_path))
    data = json.loads(out.stdout.strip().splitlines()[-1])
    return {k: set(v) for k, v in data.items()}


def _top(mods: set[str], names) -> list[str]:
    return sorted(m for m in mods if m.split(".")[0] in names)


def test_import_lagrange_gen_imports_no_sympy_nor_optional_modules(tmp_path):
    mods = _probe(tmp_path)["after_import"]
    assert _top(mods, HEAVY + ("sympy",)) == []


@pytest.mark.slow
def test_loading_the_freight_model_imports_no_optional_modules_nor_sympy_physics(tmp_path):
    model = str(ROOT / "examples" / "freight_18_9996.py")
    first = _probe(tmp_path, model)["after_load"]
    assert _top(first, HEAVY) == []
    # the first run parses the units with sympy.physics.units and keeps the records ...
    assert "sympy.physics.units" in first
    stored = list((tmp_path / "cache" / "units").glob("units-*.json"))
    assert len(stored) == 1 and "kg" in json.loads(stored[0].read_text())
    # ... so that the next run needs no sympy.physics at all
    second = _probe(tmp_path, model)["after_load"]
    assert _top(second, HEAVY) == []
    assert [m for m in second if m.startswith("sympy.physics")] == []


@pytest.fixture
def units_store(tmp_path, monkeypatch):
    """lagrange_gen.definition.units with an empty store in ``tmp_path`` and cleared memos."""
    from lagrange_gen.definition import units

    monkeypatch.setenv("LAGRANGE_GEN_CACHE_DIR", str(tmp_path))

    units._forget()
    yield units
    monkeypatch.undo()
    units._forget()


UNITS = ["kg", "N/mm", "kN*s/m", "kg*m**2", "mm", "deg", "mrad", "percent", "N*m/rad", "m/s**2", "MN/m"]


def test_stored_unit_records_equal_a_fresh_parse(units_store):
    u = units_store
    fresh = {name: (u.si_factor(name), u._in_base_units(name)[1], u.dimension(name)) for name in UNITS}
    assert fresh["N/mm"][0] == pytest.approx(1000.0)
    assert fresh["deg"][0] == pytest.approx(3.141592653589793 / 180)
    assert fresh["kN*s/m"][1] == (("kilogram", sp.Integer(1)), ("second", sp.Integer(-1)))
    assert fresh["deg"][2] == {} and fresh["percent"][0] == pytest.approx(0.01)
    assert u.same_dimension("N/mm", "MN/m") and not u.same_dimension("N/mm", "kN*s/m")
    # a new process (memos cleared) reads the store and gets the same answers
    u._forget()
    assert set(json.loads(u._store_path().read_text())) == set(UNITS)
    again = {name: (u.si_factor(name), u._in_base_units(name)[1], u.dimension(name)) for name in UNITS}
    assert again == fresh


def test_a_damaged_unit_store_is_recomputed_and_bad_units_still_fail(units_store):
    from lagrange_gen.common.errors import ModelError

    u = units_store
    path = u._store_path()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"mm": {"factor": "wrong"}, "kN": {"factor": 1.0}}))
    with pytest.warns(UserWarning, match="held a bad record for 'mm'"):   # named, not used
        assert u.si_factor("mm") == pytest.approx(1e-3)
    with pytest.warns(UserWarning, match="held a bad record for 'kN'"):
        assert u.si_factor("kN") == pytest.approx(1e3)
    path.write_text("{not json")
    u._forget()
    assert u.si_factor("kN/mm") == pytest.approx(1e6)
    with pytest.raises(ModelError, match="unknown unit 'furlongz'"):
        u.si_factor("furlongz")
    with pytest.raises(ModelError, match="unknown unit 'furlongz'"):  # errors are not stored
        u.si_factor("furlongz")
    assert "furlongz" not in json.loads(path.read_text())


def test_point_rates_equal_the_matrix_derivative():
    """The element-wise velocity and acceleration equal sympy's Matrix.diff (finite angles)."""
    from lagrange_gen import Model
    from lagrange_gen.definition.bodies import Body
    from lagrange_gen.definition.model import T

    m = Model("rates")
    x, phi, psi = m.coordinates("x phi psi")
    b = Body(m, "b", 2.0, (1.0, 2.0, 3.0), {"x": x, "roll": phi, "yaw": psi}, small_angles=False)
    p = b.point(0.5, -0.2, 0.3)
    assert p.velocity == p.position.diff(T)
    assert p.acceleration == p.position.diff(T, 2)
    # closed form: a point at body (0, r, 0) of a body moving along x and yawing by psi
    c = Body(m, "c", 1.0, (1.0, 1.0, 1.0), {"x": x, "yaw": psi}, small_angles=False)
    r = 0.7
    q = c.point(0, r, 0)
    xd, pd = x.diff(T), psi.diff(T)
    want_v = [xd - r * sp.cos(psi) * pd, -r * sp.sin(psi) * pd, 0]
    want_a = [x.diff(T, 2) + r * sp.sin(psi) * pd**2 - r * sp.cos(psi) * psi.diff(T, 2),
              -r * sp.cos(psi) * pd**2 - r * sp.sin(psi) * psi.diff(T, 2), 0]
    assert [sp.simplify(a - b) for a, b in zip(q.velocity, want_v)] == [0, 0, 0]
    assert [sp.simplify(a - b) for a, b in zip(q.acceleration, want_a)] == [0, 0, 0]


def test_point_memos_follow_the_position_and_are_copies():
    """Displacement, velocity and acceleration are kept per point, recomputed when the position changes."""
    from lagrange_gen import Model
    from lagrange_gen.definition.bodies import Point
    from lagrange_gen.definition.model import T

    m = Model("memo")
    x, y = m.coordinates("x y")
    p = Point((x + 1, 2 * y, 0), "p")
    u = p.displacement
    assert list(u) == [x, 2 * y, 0] and list(p.velocity) == [x.diff(T), 2 * y.diff(T), 0]
    u[0] = 99  # the caller's copy; the kept one is unchanged
    assert list(p.displacement) == [x, 2 * y, 0]
    p.position = sp.Matrix([3 * x, y, 1])  # a new position gives new results (rest stays (1, 0, 0))
    assert list(p.displacement) == [3 * x - 1, y, 1] and list(p.acceleration) == [3 * x.diff(T, 2), y.diff(T, 2), 0]
    p.position[2] = y**2  # also when changed in place
    assert p.displacement[2] == y**2


def test_unit_store_follows_the_cache_setting(tmp_path, monkeypatch):
    """The store is where LAGRANGE_GEN_CACHE_DIR points at the time of the parse, not at the first one."""
    from lagrange_gen.definition import units

    for name in ("a", "b"):
        monkeypatch.setenv("LAGRANGE_GEN_CACHE_DIR", str(tmp_path / name))
        units._forget()
        units.si_factor("kN/mm")
        assert units._store_path().parent == tmp_path / name / "units"
        assert "kN/mm" in json.loads(units._store_path().read_text())
    units._forget()
