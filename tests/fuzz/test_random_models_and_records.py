"""A net for what no list of bad inputs names: a fuzz test of random models and of corrupted CSV records.

Part 1, random small models (tests/_fuzz_models.py draws them through the public model-file API):
  * compiled: a few models are built, and the compiled right-hand side and outputs must equal the
    numpy reference evaluator (lagrange_gen.runtime.reference) at many random states and parameter sets;
  * derive only (no compiler, so many models): the mass matrix is symmetric and positive definite,
    the linearised K and C are symmetric (no circulatory or gyroscopic forces are drawn), and the
    reference evaluator conserves the energy of a conservative model.
Part 2, random corruptions of a valid measured record, fed to the data loading of ``fit`` and to
``simulate --inputs``: the answer is a clear error (a LagrangeGenError naming the file; on the
command line a non-zero exit and one ``error:`` line, no traceback) or the correct data (the
corruptions it found are rows of docs/bad_inputs.md).

Everything is deterministic (hypothesis with ``derandomize=True``, no example database, no
shrinking, so a failure costs no extra compilations); the file runs in well under 90 s.
"""
from __future__ import annotations

import inspect
import io
import os
import re
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, Phase, assume, given, note, settings
from hypothesis.errors import InvalidArgument
from hypothesis import strategies as st

import lagrange_gen as lg
from lagrange_gen.cli import main as cli
from lagrange_gen.common.errors import LagrangeGenError
from lagrange_gen.identify.data import check_against
from lagrange_gen.runtime.reference import ReferenceSystem

from conftest import quarter_car_model
from _fuzz_models import (ERROR, Table, bad_model_files, build_model, energy_function, expectation, model_specs, random_spec,
                          serialise)

ROOT = Path(__file__).resolve().parents[2]


def _fuzz_settings(n: int) -> settings:
    return settings(max_examples=n, derandomize=True, deadline=None, database=None, print_blob=False,
                    phases=[Phase.explicit, Phase.generate],
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much, HealthCheck.function_scoped_fixture])


def _close(a, b, rel: float = 1e-9, what: str = "") -> None:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (what, a.shape, b.shape)
    scale = max(float(np.max(np.abs(b))) if b.size else 0.0, 1e-300)
    err = np.abs(a - b)
    ok = err <= rel * np.maximum(np.abs(b), 1e-3 * scale)
    assert np.all(ok), f"{what}: compiled {a} != reference {b} (worst relative error {np.max(err) / scale:.3g})"


def _states(rng, nx: int, nw: int, k: int):
    for _ in range(k):
        yield (float(rng.uniform(0.0, 2.0)), rng.normal(size=nx) * 0.5, rng.normal(size=nw),
               rng.normal(size=nw), rng.normal(size=nw))


# ============================================================ part 1: random models, compiled
# Structures of the random models compiled (the values are random).  Each compilation costs
# ~4-10 s, so the models of one group are put side by side (uncoupled) into one module.
COMPILED = {
    "a": {
        "cart_pendulum_friction_load": dict(n=2, pendulums=1, cart=True, laws=("friction", "quadratic"),
                                            with_input=True, load=True),
        "constraint_half_dof_dissipation": dict(n=3, laws=("mixed", "cubic"), with_input=True, constraint="sine",
                                                half=True, half_base=True, dissipation=True),
        "four_coordinates_lever": dict(n=4, pendulums=2, laws=("cubic", "sine", None), constraint="lever"),
    },
    "b": {
        "one_mass_half_dof": dict(n=1, laws=("friction",), with_input=True, half=True),
        "two_pendulums_mean": dict(n=3, pendulums=2, laws=("quadratic", "sine"), constraint="mean", dissipation=True),
        "everything": dict(n=4, pendulums=1, cart=True, laws=("cubic", "friction", "quadratic", "sine", "mixed"),
                           with_input=True, load=True, constraint="mean", half=True, dissipation=True),
    },
}


# compiled right-hand side == reference evaluator
@pytest.mark.slow
@pytest.mark.parametrize("group", list(COMPILED))
def test_compiled_rhs_equals_reference_on_random_models(group):
    model = lg.Model(f"fz_{group}")
    specs = {}
    for k, (key, structure) in enumerate(COMPILED[group].items()):
        specs[key] = random_spec(np.random.default_rng([90, ord(group), k]), **structure)
        build_model(specs[key], model=model, prefix=f"s{k}_")
    spec = specs  # named in the failure messages
    eom = lg.derive(model)
    system = lg.build(eom)
    ref = ReferenceSystem(eom)
    rng = np.random.default_rng([7, ord(group)])
    p0 = system.defaults
    for p in (p0, p0 * rng.uniform(0.7, 1.3, size=p0.size), p0 * rng.uniform(0.5, 2.0, size=p0.size)):
        for t, x, w, wd, wdd in _states(rng, system.nx, len(system.inputs), 25):
            where = f"{model!r} {spec} at t={t}, x={list(x)}, w={list(w)}, wd={list(wd)}, wdd={list(wdd)}, p={list(p)}"
            _close(system.module.rhs(t, x, p, w, wd, wdd), ref.rhs(t, x, p, w, wd, wdd), what=f"rhs of {where}")
            _close(system.module.outputs(t, x, p, w, wd, wdd), ref.outputs(t, x, p, w, wd, wdd),
                   what=f"outputs of {where}")
    # the System convenience wrapper (names, defaults) agrees with the raw module
    t, x, w, wd, wdd = next(_states(rng, system.nx, len(system.inputs), 1))
    _close(system.rhs(t, x, None, w, wd, wdd), ref.rhs(t, x, p0, w, wd, wdd), what="System.rhs")


# ============================================================ part 1: random models, derive only
def _mass_function(eom):
    full = [i for i, c in enumerate(eom.q) if c not in set(eom.half_dof)]
    M = eom.mass.extract(full, full)
    return sp.lambdify([eom.qs, list(eom.params)], M, modules="numpy"), full


# invariants of the derived equations
@pytest.mark.slow
@_fuzz_settings(80)
@given(spec=model_specs())
def test_derived_invariants_of_random_models(spec):
    model, _ = build_model(spec)
    eom = lg.derive(model)
    n_full = len(eom.q) - len(eom.half_dof)
    assert n_full == len(spec.coords), spec  # a constrained coordinate is eliminated
    assert len(eom.half_dof) == (spec.half is not None), spec
    Mf, full = _mass_function(eom)
    p = eom.parameter_vector()
    rng = np.random.default_rng(len(str(spec)))
    for _ in range(5):
        q = rng.normal(size=eom.n)
        M = np.atleast_2d(np.asarray(Mf(q, p), dtype=float))
        assert np.allclose(M, M.T, rtol=1e-12, atol=1e-12 * np.max(np.abs(M))), (spec, q, M)
        assert np.min(np.linalg.eigvalsh(M)) > 0, (spec, q, M)
    subs = eom.defaults
    M0 = np.array(eom.M.subs(subs), dtype=float)
    K = np.array(eom.K.subs(subs), dtype=float)
    C = np.array(eom.C.subs(subs), dtype=float)
    assert np.allclose(M0[np.ix_(full, full)], np.atleast_2d(Mf(np.zeros(eom.n), p)), rtol=1e-12), spec
    # no follower loads, no creep, no gyroscopic terms are drawn: K and C are symmetric
    for name, A in (("K", K), ("C", C)):
        tol = 1e-10 * max(np.max(np.abs(A)), 1.0)
        assert np.allclose(A, A.T, rtol=0, atol=tol), (spec, name, A)


# the reference evaluator conserves energy without damping
@pytest.mark.slow
@_fuzz_settings(25)
@given(spec=model_specs(max_coords=3, conservative=True))
def test_reference_conserves_energy_of_random_conservative_models(spec):
    assert spec.conservative
    model, parts = build_model(spec)
    eom = lg.derive(model)
    assert not eom.half_dof
    ref = ReferenceSystem(eom)
    energy = energy_function(model, parts, eom)
    rng = np.random.default_rng(len(str(spec)))
    x0 = rng.normal(size=2 * eom.n) * 0.3
    t = np.linspace(0.0, 0.2, 5)
    q, qd, _ = ref.simulate(t, y0=x0, method="RK45", rtol=1e-10, atol=1e-12)
    e0 = energy(x0)
    scale = max(abs(e0), 1e-12)
    for k in range(t.size):
        e = energy(np.concatenate([q[:, k], qd[:, k]]))
        assert abs(e - e0) <= 1e-8 * scale, (spec, t[k], e, e0)


# ============================================================ part 2: corrupted CSV records
# The record's model is the conftest quarter car (a road input w, outputs acc_body and f_susp), so
# that in the whole suite its module is already compiled (one session-wide build directory).
RECORD_MODEL = "import sympy as sp\nimport lagrange_gen as lg\n\n\n" + inspect.getsource(quarter_car_model) + \
    "\n\nmodel = quarter_car_model()\n"
INPUTS, OUTPUTS = ["w"], ["acc_body", "f_susp"]
N_ROWS = 40

KINDS = ["delete_column", "rename_column", "bad_cell", "huge_number", "shuffle_rows", "duplicate_row",
         "truncate_last_line", "ragged_row", "header_only", "zero_bytes", "binary_garbage", "duplicate_header",
         "blank_lines", "bom", "semicolon", "crlf", "combined"]
BENIGN = ["blank_lines", "bom", "semicolon", "crlf"]
LOCATED = ["bad_cell", "huge_number", "shuffle_rows", "duplicate_row", "truncate_last_line", "ragged_row",
           "duplicate_header"]  # damage in given rows: a refusal must say which line
BAD_CELLS = ["nan", "NaN", "", " ", "abc", "inf", "-inf", "1e400", "0x10", "--1", "1.2.3", "N/A", "#DIV/0!", "1e", "."]
HUGE = ["1e308", "-1.7976931348623157e308", "1e-320", "1e309", "9" * 400, "-1e400", "123456789" * 30 + ".5"]
NEW_NAMES = ["acc_Body", "T", "time", "F_susp", "z_b", "t ", " w", "", "acc_body", "t", "f_susp", "w", "t\u00e9"]


@pytest.fixture(scope="module")
def record(tmp_path_factory):
    """The model file and a valid measured record of it (the reference evaluator, no compiler)."""
    d = tmp_path_factory.mktemp("fuzz_csv")
    mp = d / "fz_record.py"
    mp.write_text(RECORD_MODEL)
    eom = lg.derive(lg.load_model(mp))
    t = 0.02 * np.arange(N_ROWS)
    w = 0.01 * np.sin(9.0 * t) + np.where(t > 0.3, 0.005, 0.0)
    _, _, outs = ReferenceSystem(eom).simulate(t, inputs={"w": w})
    base = Table.from_columns({"t": t, "w": w, "acc_body": outs["acc_body"], "f_susp": outs["f_susp"]})
    return _Record({"dir": d, "model": mp, "base": base, "sim_cache": {}})


class _Record(dict):
    """The record fixture (a dict with a short repr for hypothesis' reports)."""

    def __repr__(self) -> str:
        return "<record fixture>"


def _corrupt(kind: str, data, base: Table) -> Table:
    """Apply one corruption of class ``kind`` to a copy of ``base`` (values drawn from ``data``)."""
    tab = base.copy()
    ncol, nrow = len(tab.header), len(tab.rows)
    draw = data.draw
    if kind == "delete_column":
        j = draw(st.integers(0, ncol - 1), label="column")
        del tab.header[j]
        for r in tab.rows:
            del r[j]
    elif kind == "rename_column":
        j = draw(st.integers(0, ncol - 1), label="column")
        tab.header[j] = draw(st.sampled_from(NEW_NAMES), label="new name")
    elif kind in ("bad_cell", "huge_number"):
        for _ in range(draw(st.integers(1, 3), label="cells")):
            i, j = draw(st.integers(0, nrow - 1), label="row"), draw(st.integers(0, ncol - 1), label="column")
            tab.rows[i][j] = draw(st.sampled_from(BAD_CELLS if kind == "bad_cell" else HUGE), label="value")
    elif kind == "shuffle_rows":
        perm = draw(st.permutations(range(nrow)).filter(lambda p: list(p) != sorted(p)), label="order")
        tab.rows = [tab.rows[i] for i in perm]
    elif kind == "duplicate_row":
        i = draw(st.integers(0, nrow - 1), label="row")
        tab.rows.insert(draw(st.sampled_from([i + 1, nrow])), list(tab.rows[i]))
    elif kind == "truncate_last_line":
        line = tab.sep.join(tab.rows[-1])
        tab.truncate_at = draw(st.integers(1, len(line) - 1), label="cut after")
    elif kind == "ragged_row":
        i = draw(st.integers(0, nrow - 1), label="row")
        if draw(st.booleans(), label="extra field"):
            tab.rows[i].append(draw(st.sampled_from(["7", "0.5", "", "x"])))
        else:
            del tab.rows[i][draw(st.integers(0, ncol - 1), label="dropped field")]
    elif kind == "header_only":
        tab.rows = []
        if draw(st.booleans(), label="no final newline"):
            tab.raw = tab.sep.join(tab.header).encode()
    elif kind == "zero_bytes":
        tab.raw = b""
    elif kind == "binary_garbage":
        text = serialise(tab)
        junk = b"\x00\xff" + draw(st.binary(min_size=0, max_size=64), label="junk")
        where = draw(st.sampled_from(["whole", "prepend", "insert", "append"]), label="where")
        k = draw(st.integers(0, len(text)), label="offset")
        tab.raw = {"whole": junk, "prepend": junk + text, "insert": text[:k] + junk + text[k:],
                   "append": text + junk}[where]
    elif kind == "duplicate_header":
        tab.rows.insert(draw(st.integers(0, nrow), label="at row"), list(tab.header))
    elif kind == "blank_lines":
        tab.blank_at = draw(st.lists(st.integers(0, nrow + 1), min_size=1, max_size=4), label="blank lines at")
    elif kind == "bom":
        tab.bom = True
    elif kind == "semicolon":
        tab.sep = ";"
    elif kind == "crlf":
        tab.crlf = True
    elif kind == "combined":
        for b in draw(st.lists(st.sampled_from(BENIGN), min_size=1, max_size=4, unique=True), label="benign"):
            tab = _corrupt(b, data, tab)
        bad = draw(st.sampled_from([k for k in KINDS if k not in BENIGN and k != "combined"]), label="damage")
        tab = _corrupt(bad, data, tab)
    else:  # pragma: no cover
        raise AssertionError(kind)
    if kind in LOCATED:
        tab.located = True
    return tab


def _note(text: str) -> None:
    """``hypothesis.note`` inside a hypothesis test, nothing outside one."""
    try:
        note(text)
    except InvalidArgument:
        pass


def _check_message(msg: str, fname: str, must_name_file: bool, what: str, located: bool = False) -> None:
    """A clear refusal: printable, names the file (and the line, for damage in given rows)."""
    assert msg.strip(), f"{what}: an empty error message"
    assert not re.search(r"[\ufeff\x00-\x08\x0b-\x1f]", msg), f"{what}: invisible characters in the message {msg!r}"
    if must_name_file:
        assert fname in msg, f"{what}: the message does not name the file {fname!r}: {msg!r}"
    if located:
        assert re.search(r"\b(line|row)s? \d+", msg), f"{what}: the message does not say which line: {msg!r}"


# fit's data loading on corrupted records
@pytest.mark.parametrize("kind", KINDS)
@_fuzz_settings(25)
@given(data=st.data())
def test_fit_loader_on_corrupted_csv(record, kind, data):
    _check_fit_loader(record, kind, _corrupt(kind, data, record["base"]))


def _check_fit_loader(record, kind: str, tab: Table) -> None:
    """The data loading of ``fit`` on ``tab``: a clear DataError, or exactly the data the file holds."""
    path = record["dir"] / f"fit_{kind}.csv"
    path.write_bytes(serialise(tab))
    _note(f"file bytes: {path.read_bytes()[:400]!r}")
    want = expectation(tab, INPUTS, OUTPUTS, min_rows=10)
    try:
        rec = check_against(path, INPUTS, OUTPUTS)
    except LagrangeGenError as exc:
        _check_message(str(exc), path.name, True, f"fit loader, {kind}", located=tab.located and want is ERROR)
        return
    except Exception as exc:  # noqa: BLE001 - the point of the test
        pytest.fail(f"fit loader, {kind}: raw {type(exc).__name__}: {exc}")
    assert want is not ERROR, f"fit loader, {kind}: accepted a record that must be refused (read {rec})"
    assert np.array_equal(rec.t, want["t"]), f"fit loader, {kind}: t read wrongly"
    assert set(rec.inputs) == set(INPUTS) and all(np.array_equal(rec.inputs[n], want[n], equal_nan=True) for n in INPUTS)
    expected_channels = [n for n in want if n in OUTPUTS]
    assert sorted(rec.measured) == sorted(expected_channels), (kind, rec.measured.keys(), expected_channels)
    for n in expected_channels:
        assert np.array_equal(rec.measured[n], want[n], equal_nan=True), f"fit loader, {kind}: channel {n!r} read wrongly"
    ignored = getattr(rec, "ignored", None)
    if ignored is not None:
        assert sorted(ignored) == sorted(want["__ignored__"]), (kind, ignored, want["__ignored__"])


def _run_cli(argv: list) -> tuple[int, str, str]:
    """``cli.main(argv)`` in this process: (exit code, stdout, stderr); an escaping exception fails."""
    out, err = io.StringIO(), io.StringIO()
    try:
        with redirect_stdout(out), redirect_stderr(err):
            rc = cli.main(argv)
    except SystemExit as exc:
        rc = exc.code if isinstance(exc.code, int) else 1
    except Exception as exc:  # noqa: BLE001 - a traceback on the command line
        pytest.fail(f"`python -m lagrange_gen {' '.join(map(str, argv))}` would print a Traceback: "
                    f"{type(exc).__name__}: {exc}")
    return int(rc or 0), out.getvalue(), err.getvalue()


def _check_cli_error(rc: int, err: str, fname: str | None, what: str, located: bool = False) -> None:
    assert rc != 0, f"{what}: exit code 0 on an error"
    assert "Traceback" not in err, f"{what}: a traceback on stderr:\n{err}"
    lines = [ln for ln in err.splitlines() if ln.strip() and not re.match(r"(?i)(\S+: )?warning\b", ln)]
    assert len(lines) == 1, f"{what}: stderr is not one error line (warnings aside):\n{err}"
    m = re.match(r"^(lagrange_gen fit: )?error: (.*)$", lines[0])
    assert m, f"{what}: stderr is not an 'error:' line: {lines[0]!r}"
    assert not re.match(r"[A-Za-z]*(Error|Exception): ", m.group(2)), f"{what}: a raw exception leaks: {lines[0]!r}"
    _check_message(m.group(2), fname or "", fname is not None, what, located)


def _simulate(record, csv_path: Path) -> tuple[int, str, str | None]:
    """Run ``simulate MODEL --inputs csv_path --out ...``: (exit code, stderr, result CSV text or None)."""
    out = csv_path.with_suffix(".out.csv")
    if out.exists():
        out.unlink()
    rc, _, err = _run_cli(["simulate", str(record["model"]), "--inputs", str(csv_path), "--out", str(out)])
    return rc, err, out.read_text() if rc == 0 and out.exists() else None


def _simulate_expected(record, want: dict) -> tuple[int, str | None]:
    """The result of ``simulate`` on a clean file holding ``want`` (t and the inputs), cached."""
    tab = Table.from_columns({n: want[n] for n in ["t"] + INPUTS})
    key = serialise(tab)
    cache = record["sim_cache"]
    if key not in cache:
        p = record["dir"] / f"clean_{len(cache)}.csv"
        p.write_bytes(key)
        rc, _, text = _simulate(record, p)
        cache[key] = (rc, text)
    return cache[key]


# `simulate --inputs` on corrupted records
@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
@_fuzz_settings(6)
@given(data=st.data())
def test_simulate_inputs_on_corrupted_csv(record, kind, data):
    _check_simulate(record, kind, _corrupt(kind, data, record["base"]))


def _check_simulate(record, kind: str, tab: Table) -> None:
    """``simulate --inputs`` on ``tab``: a clear one-line error, or the result of the same data in a clean file."""
    path = record["dir"] / f"sim_{kind}.csv"
    path.write_bytes(serialise(tab))
    _note(f"file bytes: {path.read_bytes()[:400]!r}")
    want = expectation(tab, INPUTS, None, min_rows=2)
    rc, err, text = _simulate(record, path)
    what = f"simulate --inputs, {kind}"
    if rc != 0:
        _check_cli_error(rc, err, path.name if want is ERROR else None, what, located=tab.located and want is ERROR)
        return
    assert want is not ERROR, f"{what}: accepted inputs that must be refused"
    rc0, text0 = _simulate_expected(record, want)
    assert rc0 == 0, f"{what}: the corrupted file simulated, but the same data in a clean file does not"
    assert text == text0, f"{what}: the result differs from that of the same data in a clean file"


# `fit MODEL DATA` (in this process) on records it must refuse
@_fuzz_settings(12)
@given(data=st.data())
def test_fit_command_on_corrupted_csv(record, data):
    kind = data.draw(st.sampled_from([k for k in KINDS if k not in BENIGN]), label="kind")
    tab = _corrupt(kind, data, record["base"])
    assume(expectation(tab, INPUTS, OUTPUTS, min_rows=10) is ERROR)  # a valid record would run a whole fit
    path = record["dir"] / f"fitcli_{kind}.csv"
    path.write_bytes(serialise(tab))
    _note(f"file bytes: {path.read_bytes()[:400]!r}")
    out = record["dir"] / "fit_report"
    rc, _, err = _run_cli(["fit", str(record["model"]), str(path), "--out", str(out), "--quiet", "--backend", "numpy"])
    _check_cli_error(rc, err, path.name, f"fit command, {kind}", tab.located)
    assert not out.exists(), f"fit command, {kind}: wrote {out} although it failed"


def _set_cell(row: int, column: str, value: str):
    def edit(tab: Table) -> Table:
        tab.rows[row][tab.header.index(column)] = value
        return tab
    return edit


def _rename(column: str, new: str):
    def edit(tab: Table) -> Table:
        tab.header[tab.header.index(column)] = new
        return tab
    return edit


# Corruptions that the random draws may or may not hit, each found by this fuzz test on the code
# before the one CSV reader (simulate: a traceback, a raw ValueError, an input column read from the wrong column).
KNOWN = {
    "t_last_1e308": _set_cell(-1, "t", "1e308"),
    "input_value_1e308": _set_cell(5, "w", "1e308"),
    "input_column_twice": _rename("acc_body", "w"),
    "t_column_twice": _rename("w", "t"),
    "excel_bom_semicolon_crlf": lambda tab: Table(tab.header, tab.rows, sep=";", bom=True, crlf=True),
}


# known corruptions, on both paths
@pytest.mark.slow
@pytest.mark.parametrize("path", ["fit", "simulate"])
@pytest.mark.parametrize("kind", list(KNOWN))
def test_known_corruptions(record, kind, path):
    tab = KNOWN[kind](record["base"].copy())
    (_check_fit_loader if path == "fit" else _check_simulate)(record, kind, tab)


@pytest.mark.slow
def test_clean_record_reads_back_exactly(record):
    """The control: the uncorrupted record is read exactly by both paths (so the fuzz tests can pass)."""
    path = record["dir"] / "clean.csv"
    path.write_bytes(serialise(record["base"]))
    want = expectation(record["base"], INPUTS, OUTPUTS, min_rows=10)
    rec = check_against(path, INPUTS, OUTPUTS)
    assert np.array_equal(rec.t, want["t"]) and np.array_equal(rec.measured["acc_body"], want["acc_body"])
    rc, err, text = _simulate(record, path)
    assert rc == 0, err
    assert text == _simulate_expected(record, want)[1]


# a few real command-line runs (a separate process: no traceback, one line)
@pytest.mark.slow
@pytest.mark.parametrize("command, kind", [("simulate", "binary_garbage"), ("fit", "bad_cell")])
def test_command_line_on_corrupted_csv(record, command, kind):
    @_fuzz_settings(1)
    @given(data=st.data())
    def one(data):
        tab = _corrupt(kind, data, record["base"])
        path = record["dir"] / f"cli_{command}_{kind}.csv"
        path.write_bytes(serialise(tab))
        assume(expectation(tab, INPUTS, OUTPUTS if command == "fit" else None, 10) is ERROR)  # (empty output cells: multi-rate)
        out = record["dir"] / f"cli_{command}_{kind}.out"
        extra = ["--out", str(out)] + (["--quiet"] if command == "fit" else [])
        p = subprocess.run([sys.executable, "-m", "lagrange_gen", command, str(record["model"])]
                           + (["--inputs", str(path)] if command == "simulate" else [str(path)]) + extra,
                           capture_output=True, text=True, timeout=120, cwd=record["dir"],
                           env={**os.environ, "PYTHONPATH": str(ROOT)})
        _check_cli_error(p.returncode, p.stderr, path.name, f"{command} CLI, {kind}", tab.located)
        assert not out.exists(), f"{command} CLI, {kind}: wrote {out} although it failed"
    one()


# non-finite numbers and unit strings in model files
@_fuzz_settings(60)
@given(case=bad_model_files())
def test_model_files_with_nonfinite_numbers_or_odd_units(tmp_path_factory, case):
    """A model file holding a non-finite number or a unit string either loads and derives to finite
    matrices (the value is allowed: a missing bound, a real unit) or is refused with a one-line
    error naming the file and line; never a traceback, never a NaN in the equations."""
    source, slot, value, expect_ok = case
    note(f"slot {slot} = {value}")
    path = tmp_path_factory.mktemp("fz_values") / "m.py"
    path.write_text(source)
    try:
        model = lg.load_model(path)
        eom = lg.derive(model)
        M, C, K = (np.array(X.subs(eom.defaults), dtype=float) for X in (eom.M, eom.C, eom.K))
    except LagrangeGenError as exc:
        msg = str(exc)
        assert not expect_ok, f"slot {slot} = {value} was refused: {msg}"
        assert "\n" not in msg and msg.startswith(f"{path}:"), msg    # names the file and the line
        assert "Traceback" not in msg
        return
    assert expect_ok, f"slot {slot} = {value} was accepted"
    for name, X in (("M", M), ("C", C), ("K", K)):
        assert np.all(np.isfinite(X)), (slot, value, name, X)
    assert np.all(np.isfinite(list(eom.defaults.values())))
    if slot == "U":
        from lagrange_gen.definition.units import si_factor

        assert model.parameter_info["ks"].value == pytest.approx(16.0 * si_factor(eval(value)))
