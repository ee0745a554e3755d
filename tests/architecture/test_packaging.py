"""The wheel carries every subpackage: pyproject's package list equals the package folders."""
from __future__ import annotations

from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib")  # Python 3.11+

ROOT = Path(__file__).resolve().parents[2]


def test_every_subpackage_is_listed():
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(conf["packages"]) - set(conf.get("package-dir", {}))
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "lagrange_gen").rglob("__init__.py")}
    assert listed == found, f"missing from pyproject: {sorted(found - listed)}; listed but absent: {sorted(listed - found)}"


def test_templates_are_package_data():
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert conf["package-dir"]["lagrange_gen.templates"] == "templates"
    assert list((ROOT / "templates").glob("*.j2"))


def test_a_run_function_using_lg_pickles_for_dask_workers():
    """A sweep's ``run`` written in a script (pickled by value) refers to ``lg``: the package pickles by name."""
    import pickle

    import cloudpickle

    import lagrange_gen as lg

    namespace = {"__name__": "__main__", "lg": lg}
    exec("def run(system, params, seed):\n    return {'model': lg.Model.__name__}", namespace)
    assert pickle.loads(pickle.dumps(lg)) is lg
    assert pickle.loads(cloudpickle.dumps(namespace["run"]))(None, None, 0) == {"model": "Model"}
