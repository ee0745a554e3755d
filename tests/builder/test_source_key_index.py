"""The source-key index: a CLI rebuild of an unchanged model file is found without deriving, and
an edit of a file the model imports from its folder is noticed."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from lagrange_gen.builder.build import lookup_source, source_key

ROOT = Path(__file__).resolve().parents[2]

PARAMS = "K = 800.0\n"
MODEL = '''from lagrange_gen import Model
import src_key_params
model = Model("lg_src_key_osc")
t = model.t
m, k = model.parameters(m=2.0, k=src_key_params.K)
z = model.coordinates("z")
model.kinetic_energy = m * z.diff(t) ** 2 / 2
model.element("spring", deflection=z, stiffness=k)
'''
SETTINGS = {"cse": True, "jacobian": True, "check_mass": True}


def _run(model, cwd):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "lagrange_gen", str(model)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)


@pytest.mark.slow
def test_source_key_hit_and_imported_file_change(tmp_path, lg_build_dir):
    params = tmp_path / "src_key_params.py"
    params.write_text(PARAMS)
    model = tmp_path / "osc.py"
    model.write_text(MODEL)
    assert lookup_source(model, SETTINGS) is None
    r1 = _run(model, tmp_path)
    assert r1.returncode == 0, r1.stderr
    assert "derivation" in r1.stdout
    hit = lookup_source(model, SETTINGS)
    assert hit is not None and hit["module_name"].startswith("lg_src_key_osc_")
    r2 = _run(model, tmp_path)
    assert r2.returncode == 0 and "cache hit on the model's source" in r2.stdout and "derivation" not in r2.stdout
    # the hit imports none of the heavy libraries (lazy package import): it stays a fraction of a second
    code = ("import sys; from lagrange_gen.cli.main import main; rc = main([%r]); "
            "print(rc, sorted(m for m in ('sympy', 'symengine', 'jinja2', 'scipy', 'Cython.Compiler') if m in sys.modules))"
            % str(model))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=300,
                       env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert r.returncode == 0 and r.stdout.strip().splitlines()[-1] == "0 []", (r.stdout, r.stderr)
    # other settings: not the same key
    assert lookup_source(model, dict(SETTINGS, cse=False)) is None
    # the imported file changes (a different stiffness): the source key misses, the model is derived again
    k1 = source_key(model, [str(params.resolve())], SETTINGS)
    params.write_text("K = 900.0\n")
    assert source_key(model, [str(params.resolve())], SETTINGS) != k1
    assert lookup_source(model, SETTINGS) is None
    r3 = _run(model, tmp_path)
    assert r3.returncode == 0 and "derivation" in r3.stdout, r3.stderr
    assert hit["module_name"] not in r3.stdout  # a new module: k = 900 is a different default
    # the edited file is now the recorded one: found again without deriving
    r4 = _run(model, tmp_path)
    assert "cache hit on the model's source" in r4.stdout and hit["module_name"] not in r4.stdout


def test_size_optimise_wraps_only_long_cold_functions():
    from lagrange_gen.builder.build import size_optimise

    def fn(name, n):
        body = "".join(f'  /* "m.pyx":{i}\n *     v{i} = x[{i}]\n */\n  __pyx_v_v{i} = x[{i}];\n' for i in range(n))
        return f"static int __pyx_f_1m_{name}(double *x) {{\n{body}  return 0;\n}}\n"

    text = fn("_jac", 40) + fn("_rhs", 40) + fn("_lu", 3)
    out, names = size_optimise(text, max_lines=100)
    assert names == ["__pyx_f_1m__jac"]
    jac, rest = out.split("#pragma GCC pop_options\n#endif\n")
    assert '#pragma GCC optimize ("O1")' in jac and '"m.pyx"' not in jac and jac.count("__pyx_v_v") == 40
    assert rest == fn("_rhs", 40) + fn("_lu", 3)  # the right-hand side and short functions untouched
    assert size_optimise(text, max_lines=10_000) == (text, [])
