"""Code generation: compiled right-hand side against the lambdify reference, CSE, printer, golden files."""
from __future__ import annotations

import json
import difflib
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

import _constrained_models as _cm
import lagrange_gen as lg
from lagrange_gen import components
from lagrange_gen.definition.symbolic import T as _symT
from lagrange_gen.codegen import MATRIX_KINDS, TEMPLATE_DIR, CPrinter, CythonPrinter, ModuleSpec, StateLayout, generate
from lagrange_gen.codegen import key as codegen_key
from lagrange_gen.codegen import blocks as codegen_blocks
from lagrange_gen.codegen import sections
from lagrange_gen.codegen.emit import module_meta
from lagrange_gen.runtime.reference import ReferenceSystem

GOLDEN = Path(__file__).resolve().parents[1] / "golden"
ROOT = Path(__file__).resolve().parents[2]
ALL = ["oscillator", "quarter_car", "double_pendulum", "chain", "half_dof", "contact"]


def _points(system, rng, k=6, scale=0.3):
    nw = len(system.inputs)
    for _ in range(k):
        x = rng.normal(size=system.nx) * scale
        yield 0.1 + rng.random(), x, rng.normal(size=nw), rng.normal(size=nw), rng.normal(size=nw)


def _close(a, b, rel=1e-12):
    a, b = np.asarray(a), np.asarray(b)
    scale = max(np.max(np.abs(b)), 1e-300)
    assert np.all(np.abs(a - b) <= rel * np.maximum(np.abs(b), 1e-3 * scale)), (a, b)


@pytest.mark.slow
@pytest.mark.parametrize("key", ALL)
def test_rhs_matches_reference(key, systems, eoms):
    s = systems(key)
    ref = ReferenceSystem(eoms(key))
    rng = np.random.default_rng(7)
    # random parameters around the defaults, too (exercises the per-parameter-set setup)
    for p in (s.defaults, s.defaults * (1.0 + 0.2 * rng.random(s.defaults.size))):
        for t, x, w, wd, wdd in _points(s, rng):
            _close(s.module.rhs(t, x, p, w, wd, wdd), ref.rhs(t, x, p, w, wd, wdd))
            if s.outputs:
                _close(s.module.outputs(t, x, p, w, wd, wdd), ref.outputs(t, x, p, w, wd, wdd))


def test_element_forces_and_accelerations(systems, eoms):
    s = systems("quarter_car")
    eom = eoms("quarter_car")
    ref = ReferenceSystem(eom)
    args = [eom.t, eom.qs, eom.us, eom.ws, eom.wds, eom.wdds, list(eom.params)]
    F = sp.lambdify(args, [eom.elements[k].force for k in s.elements])
    rng = np.random.default_rng(3)
    for t, x, w, wd, wdd in _points(s, rng):
        qd, qdd, _, forces = s.module.evaluate(t, x, s.defaults, w, wd, wdd)
        u, a = ref.accelerations(t, x, s.defaults, w, wd, wdd)
        _close(qd, u)
        _close(qdd, a)
        _close(forces, F(t, x[:2], u, w, wd, wdd, s.defaults))


@pytest.mark.slow
@pytest.mark.parametrize("key", ["quarter_car", "double_pendulum", "half_dof", "contact"])
def test_jacobian_matches_differences(key, systems):
    s = systems(key)
    rng = np.random.default_rng(11)
    p = s.defaults
    for t, x, w, wd, wdd in _points(s, rng, k=4, scale=0.05 if key == "contact" else 0.3):
        J = s.module.jacobian(t, x, p, w, wd, wdd)
        Jc = np.empty_like(J)
        for j in range(s.nx):
            h = 1e-6 * (1.0 + abs(x[j]))
            xp, xm = x.copy(), x.copy()
            xp[j] += h
            xm[j] -= h
            Jc[:, j] = (s.module.rhs(t, xp, p, w, wd, wdd) - s.module.rhs(t, xm, p, w, wd, wdd)) / (2 * h)
        assert np.max(np.abs(J - Jc)) <= 1e-6 * np.max(np.abs(J)), key


@pytest.mark.slow
def test_cse_on_and_off_give_the_same_numbers(systems):
    on, off = systems("double_pendulum"), systems("double_pendulum", cse=False)
    assert on.module_name != off.module_name
    assert on.ops_after < off.ops_after
    rng = np.random.default_rng(5)
    for t, x, w, wd, wdd in _points(on, rng, scale=1.0):
        a = on.module.rhs(t, x, on.defaults, w, wd, wdd)
        b = off.module.rhs(t, x, on.defaults, w, wd, wdd)
        _close(a, b, rel=1e-12)
        _close(on.module.jacobian(t, x, on.defaults, w, wd, wdd), off.module.jacobian(t, x, on.defaults, w, wd, wdd), rel=1e-11)


def test_printer_integer_powers_are_products():
    x, y = sp.symbols("x y", real=True)
    pr = CythonPrinter({x: "x[0]", y: "y"})
    assert pr.doprint(x ** 3) == "x[0]*x[0]*x[0]"
    assert pr.doprint((x + y) ** 2) == "(x[0] + y)*(x[0] + y)"
    assert pr.doprint(x ** -2) == "1.0/(x[0]*x[0])"
    assert pr.doprint(sp.sqrt(x)) == "sqrt(x[0])"
    assert "pow" not in pr.doprint(x ** 5 * y ** 4)
    assert pr.doprint(sp.Piecewise((x, y > 0), (0, True))) == "((x[0]) if (y > 0.0) else (0.0))"
    c = CPrinter({x: "x[0]", y: "y"})  # the expression bodies are plain C
    assert c.doprint(x ** 3) == "x[0]*x[0]*x[0]"
    assert c.doprint(sp.Piecewise((x, (y > 0) & (x < 1)), (0, True))) == "(((y > 0.0 && x[0] < 1.0)) ? (x[0]) : (0.0))"
    assert c.doprint(sp.sign(x)) == "(((x[0]) > 0) ? 1.0 : (((x[0]) < 0) ? -1.0 : 0.0))"
    with pytest.raises(lg.BuildError, match="z"):
        pr.doprint(sp.Symbol("z"))


def test_generated_header_and_parameter_table(eoms):
    g = generate(eoms("quarter_car"))
    lines = g.source.splitlines()
    assert lines[0] == f"# generated by lagrange_gen {lg.__version__}, do not edit"
    assert g.hash in lines[1]
    assert not re.search(r"\d{4}-\d{2}-\d{2}|\d{2}:\d{2}:\d{2}", "\n".join(lines[:5]))
    meta = module_meta(g.spec)  # the names and defaults reach the module as JSON, from lg_meta.c
    assert meta["params"].index("ks") == 2 and "0: mb = 300.0" in meta["doc"]
    assert "const char lg_meta[]" in g.c_sources["lg_meta.c"] and f"PyInit_{g.module_name}(void)" in g.c_sources["lg_meta.c"]
    # the Cython module's text (after its header) names no model: models of one structure share its translation
    body = g.source.split("\n", len(g.spec.header))[-1]
    assert g.spec.name not in body and g.hash not in body and "LG_NX" in body
    assert g.module_name == f"lg_quarter_car_{g.hash[:12]}"
    rhs_src = g.c_sources["lg_rhs.c"]
    assert "int lg_rhs(" in rhs_src and "pow(" not in rhs_src
    # the sizes reach the Cython module at run time, from lg_meta.c
    assert f"LG_NX," in g.c_sources["lg_meta.c"] and "lg_sizes[" in g.c_sources["lg_wrapper.h"]
    # every C file of the expression bodies opens with the same header, as C comments
    for text in g.c_sources.values():
        head = text.splitlines()[:3]
        assert head[0] == f"/* generated by lagrange_gen {lg.__version__}, do not edit */" and g.hash in head[1]


def test_models_of_one_feature_set_emit_one_cython_module(eoms):
    """The .pyx text and lg_wrapper.h after their headers are the same for models of other sizes, names
    and parameters (chain: 3 DOF, constant diagonal M; double pendulum: 2 DOF, full M(q)), so that
    the Cython module is translated and compiled once for both."""
    from lagrange_gen.codegen.emit import WRAPPER_HEADER

    a, b = generate(eoms("chain")), generate(eoms("double_pendulum"))
    assert (a.spec.nx, a.spec.np) != (b.spec.nx, b.spec.np) and a.spec.has_jac == b.spec.has_jac
    assert bool(a.spec.nw) == bool(b.spec.nw)
    strip = len(a.spec.header)
    assert a.source.split("\n", strip)[-1] == b.source.split("\n", strip)[-1]
    hl = len(a.spec.cheader)
    ha, hb = a.c_sources[WRAPPER_HEADER], b.c_sources[WRAPPER_HEADER]
    assert ha.split("\n", hl)[-1] == hb.split("\n", hl)[-1] and a.hash in ha and b.hash in hb
    # the model-specific data are in lg_meta.c: its sizes, names and defaults
    assert a.c_sources["lg_meta.c"] != b.c_sources["lg_meta.c"]


def test_regeneration_is_byte_identical(eoms):
    eom = eoms("half_dof")
    a, b = generate(eom), generate(eom)
    assert a.source == b.source and a.hash == b.hash
    assert generate(eom, cse=False).hash != a.hash
    # a fresh process with another hash seed derives and emits the same bytes
    code = (
        "import sys; sys.path.insert(0, %r); import conftest as C; from lagrange_gen.codegen import generate; "
        "print(generate(C.eom_of('half_dof')).hash)" % str(Path(__file__).resolve().parents[1])
    )
    env = dict(os.environ, PYTHONHASHSEED="12345", PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == a.hash


def _spec_json(spec: ModuleSpec) -> str:
    """The spec as JSON, the content hash masked (it changes with every edit of the generator)."""
    d = spec.to_dict()
    d["hash"] = "<content hash>"
    d["header"] = [line.replace(spec.hash, "<content hash>") for line in d["header"]]
    return _without_hash(json.dumps(d, indent=1, sort_keys=True) + "\n")  # the C header lines ("cheader") too


def _without_hash(text: str) -> str:
    """The emitted text with its model hash blanked: a golden changes only when the emitted code does."""
    return re.sub(r"content hash: [0-9a-f]{64}", "content hash: <hash>", text)


def _dry_friction_belt() -> lg.Model:
    """A mass on a spring, dragged by a belt through Coulomb friction with true stick (events, contacts)."""
    m = lg.Model("lg_belt")
    mass, k, vb = m.parameters(mass=1.0, k=100.0, vb=0.1)
    x = m.coordinates("x")
    m.kinetic_energy = mass * x.diff(m.t) ** 2 / 2
    m.element("spring", deflection=x, stiffness=k)
    m.element("belt", deflection=x - vb * m.t, force=components.DryFriction(static=6.0, kinetic=4.0))
    m.output("f_belt", m.force_of("belt"))
    return m


def _coupled_ring() -> lg.Model:
    """Four masses, every pair coupled by one stiffness k (a dense 4 x 4 factor of k), neighbours damped
    by one c (a tridiagonal factor of c, sparse), each grounded by k0 (diagonal: stays straight-line)."""
    m = lg.Model("lg_coupled_ring")
    mass, k, c, k0 = m.parameters(mass=1.0, k=50.0, c=0.4, k0=10.0)
    zs = m.coordinates("z1 z2 z3 z4")
    m.kinetic_energy = sum(mass * z.diff(m.t) ** 2 for z in zs) / 2
    for i, z in enumerate(zs):
        m.element(f"ground{i}", deflection=z, stiffness=k0)
    for i in range(4):
        for j in range(i + 1, 4):
            m.element(f"e{i}{j}", deflection=zs[j] - zs[i], stiffness=k, damping=c if j == i + 1 else None)
    return m


_golden_eoms: dict = {}


def _golden_eom(key: str, eoms):
    """The EOM of a golden case (the fixture models by their key, the structural ones derived once)."""
    builders = {"pendulum_constraint": _cm.pendulum, "sleigh_velocity_constraint": _cm.sleigh,
                "dry_friction_belt": _dry_friction_belt, "coupling_blocks": _coupled_ring}
    if key in builders:
        if key not in _golden_eoms:
            _golden_eoms[key] = lg.derive(builders[key]())
        return _golden_eoms[key]
    return eoms({"split_rhs": "quarter_car"}.get(key, key))


def _force_split(monkeypatch):
    """Split the right-hand side of a small model: no threshold, pieces of three statements."""
    monkeypatch.setattr(sections, "SPLIT_RHS_LINES", 0)
    monkeypatch.setattr(sections, "RHS_PIECE_LINES", 3)


def _force_blocks(monkeypatch):
    """Take a factor as a coupling block from 8 non-zeros and 2 per row (the defaults suit large models)."""
    monkeypatch.setattr(codegen_blocks, "BLOCK_MIN_NNZ", 8)
    monkeypatch.setattr(codegen_blocks, "BLOCK_MIN_ROW_NNZ", 2.0)


def _has_half_dof(g):
    return g.spec.nh == 1 and g.spec.half.kind == "diag_state"


def _has_constraint(names):
    return lambda g: g.spec.cons is not None and g.spec.cons.names == names


def _has_split(g):
    pieces = sections.split_rhs(g.spec)
    return pieces is not None and len(pieces.pieces) >= 2 and "lg_rhs_piece" in g.c_sources["lg_rhs.c"]


def _has_blocks(g):
    return sorted(b["dense"] for b in g.info["linear_blocks"]) == [False, True] and "lg_data.c" in g.c_sources


def _has_stick_contact(g):
    return g.spec.contacts.n == 1 and len(g.spec.events.g) >= 1


#: golden case -> (settings forced on the generator, the structure it must exercise, goldens kept):
#: ``.body.c`` (the C of the expression bodies) and ``.spec.json`` for every case, the Cython
#: module ``.pyx`` once per feature set (inputs or none, analytic Jacobian or none, events:
#: models of one feature set share its text; :data:`PYX_SHARED_WITH`)
GOLDEN_CASES = {
    "oscillator": (None, lambda g: g.spec.nw == 1 and g.spec.cons is None, (".pyx", ".body.c", ".spec.json")),
    "half_dof": (None, _has_half_dof, (".pyx", ".body.c", ".spec.json")),
    "pendulum_constraint": (None, _has_constraint(("rod",)), (".pyx", ".body.c", ".spec.json")),
    "sleigh_velocity_constraint": (None, _has_constraint(("blade",)), (".body.c", ".spec.json")),
    "split_rhs": (_force_split, _has_split, (".body.c", ".spec.json")),
    "coupling_blocks": (_force_blocks, _has_blocks, (".pyx", ".body.c", ".spec.json")),
    "dry_friction_belt": (None, _has_stick_contact, (".pyx", ".body.c", ".spec.json")),
}


def _golden_generated(key: str, eoms, monkeypatch):
    """The emitted module of a golden case, its structure checked."""
    force, has, _ = GOLDEN_CASES[key]
    if force is not None:
        force(monkeypatch)
    g = generate(_golden_eom(key, eoms))
    assert has(g), f"golden case {key} no longer exercises the structure it is named after"
    return g


def _golden_texts(key: str, eoms, monkeypatch) -> dict:
    """Suffix -> emitted text of a golden case (hash masked)."""
    g = _golden_generated(key, eoms, monkeypatch)
    texts = {".pyx": _without_hash(g.source), ".body.c": _without_hash(g.body_source), ".spec.json": _spec_json(g.spec)}
    return {s: texts[s] for s in GOLDEN_CASES[key][2]}


def _check_golden(path: Path, text: str, update: bool, key: str) -> None:
    if update or not path.exists():
        if not update:
            pytest.fail(f"golden file {path} is missing; run pytest --update-golden to create it")
        path.write_text(text)
    expected = path.read_text()
    if path.suffix != ".json":
        expected = _without_hash(expected)
    if text != expected:
        diff = "".join(difflib.unified_diff(expected.splitlines(True), text.splitlines(True),
                                            f"{path.name} (golden)", f"{path.name} (emitted now)", n=2))
        pytest.fail(f"emitted code of {key} differs from {path} (first 60 lines of the diff below); "
                    f"if intended, run: python -m pytest -n 0 {Path(__file__).name} -k golden --update-golden\n"
                    + "".join(diff.splitlines(True)[:60]))


@pytest.mark.parametrize("key", list(GOLDEN_CASES))
def test_golden_emitted_code(key, eoms, update_golden, monkeypatch):
    """The emitted Cython module, C bodies and ModuleSpec of each case equal tests/golden/ (hash masked)."""
    for suffix, text in _golden_texts(key, eoms, monkeypatch).items():
        _check_golden(GOLDEN / f"{key}{suffix}", text, update_golden, key)


#: golden case kept without a .pyx -> the case of its feature set, whose .pyx golden covers it
PYX_SHARED_WITH = {"sleigh_velocity_constraint": "pendulum_constraint", "split_rhs": "oscillator"}


@pytest.mark.parametrize("key", list(PYX_SHARED_WITH))
def test_golden_case_without_pyx_emits_the_cython_text_of_its_feature_set(key, eoms, monkeypatch):
    """The Cython text after the header equals that of a case whose .pyx is kept."""
    assert ".pyx" not in GOLDEN_CASES[key][2] and ".pyx" in GOLDEN_CASES[PYX_SHARED_WITH[key]][2]

    def body(k):
        with monkeypatch.context() as mp:
            g = _golden_generated(k, eoms, mp)
        return g.source.split("\n", len(g.spec.header))[-1]

    assert body(key) == body(PYX_SHARED_WITH[key])
    without = {k for k, v in GOLDEN_CASES.items() if ".pyx" not in v[2]}
    assert without == set(PYX_SHARED_WITH)


def test_structure_is_exploited(systems):
    assert systems("chain").info["mass_kind"] == "diag_const"
    assert systems("double_pendulum").info["mass_kind"] == "general"
    hd = systems("half_dof")
    assert hd.info["half_kind"] == "diag_state" and hd.nh == 1 and hd.nx == 3
    # a constant, diagonal mass matrix is divided through: no LU in the right-hand side
    body = hd.source_path.with_name(f"{hd.module_name}_body.c").read_text()
    rhs_src = body.split("\nint lg_rhs(Ctx* c")[1].split("\nint lg_rhs_post(Ctx* c")[0]
    assert "lg_lu(" not in rhs_src and "c->minv[" in rhs_src


def test_state_layout(eoms):
    lay = StateLayout.from_eom(eoms("half_dof"))
    assert lay.coordinates == ("z", "z_h") and lay.half_dof == ("z_h",)
    assert lay.full_index == (0,) and lay.half_index == (1,) and lay.state_names == ("z", "z_h", "z_dot")
    assert (lay.n, lay.nf, lay.nh, lay.nx) == (2, 1, 1, 3) and lay.rate_slot(0) == 2
    spec = generate(eoms("half_dof")).spec
    assert spec.layout == lay and spec.mass.kind == "diag_const" and spec.half.kind == "diag_state"


def test_one_template_macro_per_matrix_kind():
    text = (TEMPLATE_DIR / "matrix.c.j2").read_text()
    for kind in MATRIX_KINDS:
        assert f"{{% macro kind_{kind}(m, op) %}}" in text, kind
    # the kind is dispatched once, in matrix.c.j2; the other templates never branch on it
    for p in TEMPLATE_DIR.glob("*.j2"):
        if p.name != "matrix.c.j2":
            text = p.read_text()
            assert ".kind ==" not in text and "mass_kind" not in text and "half_kind" not in text, p.name


def test_generator_fingerprint_covers_every_generator_file(tmp_path, monkeypatch):
    pkg = Path(codegen_key.__file__).resolve().parent
    files = set(codegen_key.generator_files())
    assert set(pkg.rglob("*.py")) <= files and set(TEMPLATE_DIR.glob("*.j2")) <= files
    assert pkg.parent / "derivation" / "differentiate.py" in files
    assert pkg.parent / "common" / "choices.py" in files  # the integrators' dispatch is rendered from its table
    # a template added later (found by the glob, not a list) changes the fingerprint
    tdir = tmp_path / "templates"
    tdir.mkdir()
    for p in TEMPLATE_DIR.glob("*.j2"):
        (tdir / p.name).write_text(p.read_text())
    monkeypatch.setattr(codegen_key, "TEMPLATE_DIR", tdir)
    before = codegen_key.generator_fingerprint()
    (tdir / "extra.pyx.j2").write_text("# new\n")
    assert codegen_key.generator_fingerprint() != before


def _evaluate_reduced(rd, base: dict) -> dict:
    """The reduced groups of an elimination evaluated at the symbol values ``base`` (by name)."""
    def ev(e, env):
        return complex(sp.sympify(e).xreplace({s: env[s.name] for s in sp.sympify(e).free_symbols}))

    setup = dict(base)
    for s, e in rd.srep:
        setup[s.name] = ev(e, setup)
    run = dict(base)
    run.update({k.name: ev(e, setup) for k, e in zip(rd.kdefs, rd.sred)})
    for s, e in rd.rrep:
        run[s.name] = ev(e, run)
    return {g: np.array([ev(e, run) for e in exprs]) for g, exprs in rd.red.items()}


@pytest.mark.parametrize("key", ["quarter_car", "half_dof", "double_pendulum"])
def test_sympy_elimination_path_matches_symengine(key, eoms):
    """The sympy path (kept for expressions symengine cannot hold) reduces to the same numbers."""
    from lagrange_gen.codegen import cse as C
    from lagrange_gen.codegen.layout import StateLayout as L
    from lagrange_gen.codegen.sections import _equations

    eom = eoms(key)
    lay = L.from_eom(eom)
    eq = _equations(eom, lay)
    fidx = list(lay.full_index)
    jac = dict(fh=eq["fh"], xs=list(eom.qs) + [eom.us[i] for i in fidx], uh=[eom.us[i] for i in lay.half_index],
               af=[eom.accs[i] for i in fidx], m_state=eq["mass_kind"] in ("general", "diag_state"))
    params = list(eom.params)
    fast = C.eliminate(C._SymengineOps(), eq["groups"], jac, params, lay.nf, True)
    slow = C.eliminate(C._SympyOps(), eq["groups"], jac, params, lay.nf, True)
    rng = np.random.default_rng(2)
    syms = [_symT, *eom.qs, *eom.us, *eom.accs, *eom.ws, *eom.wds, *eom.wdds]
    base = {s.name: 0.3 * rng.normal() for s in syms}
    base.update({p.name: float(eom.defaults[p]) * (1.0 + 0.1 * rng.random()) for p in params})
    a, b = _evaluate_reduced(fast, base), _evaluate_reduced(slow, base)
    assert set(a) == set(b) and sum(len(v) for v in a.values()) > 0
    for g in a:
        np.testing.assert_allclose(a[g], b[g], rtol=1e-10, atol=1e-12 * (1 + np.max(np.abs(a[g]), initial=0)), err_msg=g)
    # and both agree with the expressions before elimination
    for g in ("f", "b", "out"):
        direct = np.array([complex(sp.sympify(e).xreplace({s: base[s.name] for s in sp.sympify(e).free_symbols}))
                           for e in eq["groups"][g]])
        np.testing.assert_allclose(a[g], direct, rtol=1e-10, atol=1e-12 * (1 + np.max(np.abs(direct), initial=0)))


@pytest.mark.slow
def test_nested_max_min_force_law_builds_and_matches_the_closed_form():
    """A saturating spring max(-F, min(F, k d)) (a Piecewise with parameter-only conditions after the
    derivation): the hoisting of parameter-only temporaries left its (expression, condition) pairs
    alone (it used to hoist a pair and fail with IndexError), and the compiled force equals the closed
    form on both plateaus and the linear part."""
    m = lg.Model("lg_sat_spring")
    t = m.t
    k, F = m.parameters(k=100.0, F=1.0)
    x = m.coordinates("x")
    m.kinetic_energy = x.diff(t) ** 2 / 2
    m.element("e", deflection=x, stiffness=k, force=lambda d, v: sp.Max(-F, sp.Min(F, k * d)))
    system = lg.build(lg.derive(m))
    p = np.array(system.module.DEFAULTS, dtype=float)
    z = np.zeros(system.module.NW)
    for xv in (-0.05, -0.004, 0.0, 0.007, 0.05):
        xd = system.module.rhs(0.0, np.array([xv, 0.0]), p, z, z, z)
        assert xd[1] == pytest.approx(-(100.0 * xv + max(-1.0, min(1.0, 100.0 * xv))), rel=1e-12, abs=1e-12)


def coupled_masses_model() -> lg.Model:
    """Three masses with constant inertia coupling (x1'x2', x2'x3'): a constant, full mass matrix."""
    m = lg.Model("lg_coupled_masses")
    t = m.t
    m1, m2, m3, c12, c23, k1, k2, k3 = m.parameters(m1=2.0, m2=1.5, m3=1.0, c12=0.4, c23=-0.3, k1=100.0, k2=50.0,
                                                    k3=80.0)
    x1, x2, x3 = m.coordinates("x1 x2 x3")
    w = m.inputs("w")
    v1, v2, v3 = (x.diff(t) for x in (x1, x2, x3))
    m.kinetic_energy = (m1 * v1 ** 2 + m2 * v2 ** 2 + m3 * v3 ** 2) / 2 + c12 * v1 * v2 + c23 * v2 * v3
    m.element("s1", deflection=x1 - w, stiffness=k1)
    m.element("s2", deflection=x2 - x1, stiffness=k2)
    m.element("s3", deflection=x3 - x2, stiffness=k3, damping=0.5)
    return m


def test_small_constant_mass_matrix_is_applied_as_its_inverse():
    """A constant mass matrix of at most EXPLICIT_INVERSE_MAX rows: inverted once per parameter set
    (lg_lu_inverse_t in lg_setup), applied in lg_rhs as a product (lg_inv_apply), no LU solve there;
    the right-hand side is the reference's (and with other parameters: the inverse follows them)."""
    from lagrange_gen.codegen.spec import EXPLICIT_INVERSE_MAX, MatrixSpec

    eom = lg.derive(coupled_masses_model())
    s = lg.build(eom)
    assert s.info["mass_kind"] == "const"
    body = s.source_path.with_name(f"{s.module_name}_body.c").read_text()
    rhs_src = body.split("\nint lg_rhs(Ctx* c")[1].split("\nint lg_rhs_post(Ctx* c")[0]
    setup_src = body.split("\nint lg_setup(Ctx* c")[1].split("\n}\n")[0]
    assert "lg_inv_apply(c->minvt, 3," in rhs_src and "lg_lu_solve(" not in rhs_src
    assert "lg_lu_inverse_t(c->mlu, c->mpiv, 3, c->minvt)" in setup_src
    # refactored only when the matrix differs from the last setup's (kept over a switch of modes)
    assert "memcmp(lg_mr, c->mraw, sizeof(lg_mr)) != 0" in setup_src
    ref = ReferenceSystem(eom)
    rng = np.random.default_rng(3)
    p1 = s.defaults * (1.0 + 0.3 * rng.random(s.defaults.size))
    p2 = s.defaults * (1.0 + 0.3 * rng.random(s.defaults.size))
    k_only = s.defaults.copy()
    k_only[list(s.module.PARAM_INDEX).index("k2")] *= 1.7   # the matrix of the defaults, other constants
    for p in (s.defaults, p1, p2, p1, k_only, s.defaults):   # each a setup of the one context of module.rhs
        for t, x, w, wd, wdd in _points(s, rng, k=3):
            _close(s.module.rhs(t, x, p, w, wd, wdd), ref.rhs(t, x, p, w, wd, wdd))
    # beyond the size limit the LU solve stays (its n**3 inverse per parameter set would not pay)
    big = MatrixSpec("M", "const", EXPLICIT_INVERSE_MAX + 1, 1, "c->mlu", "c->mpiv", "c->minv", "Mm", "pm", "xd",
                     "xd[i]", "R", 1, invt="c->minvt", raw_local="lg_mr", raw="c->mraw", ok="c->mok")
    small = MatrixSpec("M", "const", EXPLICIT_INVERSE_MAX, 1, "c->mlu", "c->mpiv", "c->minv", "Mm", "pm", "xd",
                       "xd[i]", "R", 1, invt="c->minvt", raw_local="lg_mr", raw="c->mraw", ok="c->mok")
    assert not big.explicit and big.ninvt == 1 and small.explicit and small.ninvt == EXPLICIT_INVERSE_MAX ** 2


def test_cache_key_follows_a_functions_own_c_form(tmp_path, eoms):
    """A function printed by its own ``_ccode`` (a contact table's lookup) is named in the equations but
    its C text is not: the key hashes the file that defines the C form, so an edited C form under the
    same function name gives another module (it reused the stale one: the tables' cell-grid index)."""
    import dataclasses
    import importlib.util

    def load(text: str, tag: str):
        path = tmp_path / f"cform_{tag}.py"
        path.write_text(text)
        spec = importlib.util.spec_from_file_location(f"cform_{tag}", path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod.tab

    src = ("import sympy as sp\n"
           "def _c(self, printer):\n    return '(2.0 * (%s))' % printer._print(self.args[0])\n"
           "tab = type('lg_tab_cform', (sp.Function,), {'nargs': 1, '_ccode': _c})\n")
    eom = eoms("oscillator")
    q = eom.qs[0]

    def key(fn):
        return codegen_key.content_key(dataclasses.replace(eom, outputs={**eom.outputs, "tab": fn(q)}))

    k1 = key(load(src, "a"))
    assert key(load(src, "b")) == k1  # the same C form in another file: the same module
    assert key(load(src.replace("2.0 *", "3.0 *"), "c")) != k1
    assert codegen_key.content_key(eom) != k1
