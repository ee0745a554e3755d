"""Files and the command line: no user file lost, bad option values refused, one exit-code rule.

fit --out never deletes a user's files, simulate --out never overwrites its inputs; bad --dt,
--free, --max-effects, --t-end, --params are refused; fit exits 1 like the other commands; track
errors are lagrange_gen errors; python-api.md cites files that exist; --no-check-mass (rows of
docs/bad_inputs.md).
"""
from __future__ import annotations

import argparse
import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

from lagrange_gen.cli import main as cli
from lagrange_gen.common.errors import LagrangeGenError
from lagrange_gen.cli import fit as fit_cli

ROOT = Path(__file__).resolve().parents[2]

FIT_MODEL = '''"""One mass on a spring driven by a force."""
from lagrange_gen import Model
model = Model("lg_hard_one")
t = model.t
m = model.parameter("m", 2.0)
k = model.parameter("k", 100.0, free=True)
x = model.coordinate("x")
f = model.input("f")
model.kinetic_energy = m*x.diff(t)**2/2
model.element("spring", deflection=x, stiffness=k)
model.load("drive", along=x, force=f)
model.output("pos", x)
'''

SIM_MODEL = '''"""One mass on a spring over a base input."""
from lagrange_gen import Model
model = Model("lg_hard_osc")
t = model.t
m, k = model.parameters(m=2.0, k=800.0)
z = model.coordinates("z")
w = model.input("w")
model.kinetic_energy = m * z.diff(t) ** 2 / 2
model.element("spring", deflection=z - w, stiffness=k)
model.output("acc", z.diff(t, 2))
'''

SPHERICAL = '''"""Spherical pendulum: its mass matrix is singular at th = 0, a point the motion need not visit."""
import sympy as sp
from lagrange_gen import Model
model = Model("lg_hard_sph")
t = model.t
m, L, g = model.parameters(m=1.0, L=1.0, g=9.81)
th, ph = model.coordinates("th ph")
model.kinetic_energy = m * L**2 / 2 * (th.diff(t)**2 + sp.sin(th)**2 * ph.diff(t)**2)
model.potential_energy = -m * g * L * sp.cos(th)
'''

GOOD = "t,f,pos\n" + "".join(f"{i / 100},{(i % 7) - 3},{((i * 3) % 5) / 1000}\n" for i in range(50))


def _fit(argv: list[str]) -> int:
    p = argparse.ArgumentParser()
    fit_cli.add_arguments(p)
    return fit_cli.main(p.parse_args([str(a) for a in argv] + ["--quiet", "--backend", "numpy",
                                                               "--max-effects", "0"]))


def _snapshot(d: Path) -> dict:
    return {p.relative_to(d).as_posix(): p.read_bytes() for p in sorted(d.rglob("*")) if p.is_file()}


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A working folder with the user's model, data and notes; the current folder."""
    (tmp_path / "one.py").write_text(FIT_MODEL)
    (tmp_path / "d.csv").write_text(GOOD)
    (tmp_path / "notes.txt").write_text("my notes\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_fit_out_dot_keeps_the_working_folder(work, capsys):
    before = _snapshot(work)
    rc = _fit(["one.py", "d.csv", "--out", "."])
    err = capsys.readouterr().err
    assert rc == 1, err
    assert "not empty and is not a lagrange_gen report" in err and "notes.txt" in err
    assert _snapshot(work) == before


def test_fit_out_user_folder_and_file_are_refused(work, capsys):
    user = work / "results"
    user.mkdir()
    (user / "old_plot.png").write_bytes(b"png")
    before = _snapshot(work)
    assert _fit(["one.py", "d.csv", "--out", "results", "--force"]) == 1  # --force does not help
    assert "old_plot.png" in capsys.readouterr().err
    assert _fit(["one.py", "d.csv", "--out", "d.csv"]) == 1
    assert "--out 'd.csv' is the fit's record 1 ('d.csv')" in capsys.readouterr().err
    assert _snapshot(work) == before


@pytest.mark.slow
def test_fit_replaces_an_earlier_report_only_when_asked(work, capsys):
    (work / "empty").mkdir()
    assert _fit(["one.py", "d.csv", "--out", "empty"]) == 0  # an empty folder is fine
    assert _fit(["one.py", "d.csv", "--out", "rep"]) == 0
    marker = json.loads((work / "rep" / ".lagrange_gen_report").read_text())
    assert marker["model"] == "lg_hard_one" and "report.json" in marker["files"] and marker["version"]
    assert sorted(marker["files"]) == sorted(p.name for p in (work / "rep").iterdir() if p.name[0] != ".")
    first = _snapshot(work / "rep")
    assert _fit(["one.py", "d.csv", "--out", "rep"]) == 1
    assert "--force" in capsys.readouterr().err
    assert _snapshot(work / "rep") == first
    (work / "rep" / "stale.png").write_bytes(b"an earlier figure")  # claim: lagrange_gen wrote it
    marker["files"]["stale.png"] = __import__("hashlib").sha256(b"an earlier figure").hexdigest()
    (work / "rep" / ".lagrange_gen_report").write_text(json.dumps(marker))
    assert _fit(["one.py", "d.csv", "--out", "rep", "--force"]) == 0
    assert not (work / "rep" / "stale.png").exists()  # listed by the marker: replaced
    assert json.loads((work / "rep" / "report.json").read_text())["model"] == "lg_hard_one"
    (work / "rep" / "mine.txt").write_text("keep me")
    assert _fit(["one.py", "d.csv", "--out", "rep", "--force"]) == 1
    assert "mine.txt" in capsys.readouterr().err and (work / "rep" / "mine.txt").read_text() == "keep me"
    (work / "rep" / "mine.txt").unlink()
    with (work / "rep" / "report.md").open("a") as fh:
        fh.write("my comments\n")
    assert _fit(["one.py", "d.csv", "--out", "rep", "--force"]) == 1
    assert "report.md were changed" in capsys.readouterr().err
    assert (work / "rep" / "report.md").read_text().endswith("my comments\n")
    assert not [p for p in work.rglob(".lagrange_gen_tmp*")]


@pytest.mark.slow
def test_fit_reports_ignored_columns(work, capsys):
    lines = GOOD.splitlines()
    (work / "x.csv").write_text("\n".join([lines[0] + ",temperature"] + [r + ",21.5" for r in lines[1:]]) + "\n")
    p = argparse.ArgumentParser()
    fit_cli.add_arguments(p)
    assert fit_cli.main(p.parse_args(["one.py", "x.csv", "--out", "r", "--backend", "numpy", "--max-effects", "0"])) == 0
    assert "ignored column(s) temperature" in capsys.readouterr().err
    assert json.loads((work / "r" / "report.json").read_text())["ignored_columns"] == {"x.csv": ["temperature"]}
    (work / "y.csv").write_text(GOOD.replace("t,f,pos", "t,f,Pos"))
    assert _fit(["one.py", "y.csv", "--out", "r2"]) == 1
    assert "'Pos' (did you mean 'pos'?)" in capsys.readouterr().err
    assert _fit(["one.py", "y.csv", "--out", "r2", "--ignore-columns"]) == 1  # then no output is left
    assert "no measured output" in capsys.readouterr().err


def test_write_report_replace_keyword(tmp_path):  # the Python side
    from lagrange_gen.common.outdir import OutputPathError, write_report_dir

    def write(d):
        (d / "a.txt").write_text("a")
        (d / "figs").mkdir()
        (d / "figs" / "b.png").write_bytes(b"b")

    out = write_report_dir(tmp_path / "r", write, model="m", version="0")
    with pytest.raises(OutputPathError, match="replace"):
        write_report_dir(tmp_path / "r", write, model="m", flag="replace=True")
    write_report_dir(tmp_path / "r", lambda d: (d / "c.txt").write_text("c"), model="m", replace=True)
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == [".lagrange_gen_report", "c.txt"]

    def fail(d):
        (d / "x.txt").write_text("x")
        raise RuntimeError("figure failed")

    with pytest.raises(RuntimeError):
        write_report_dir(tmp_path / "new", fail, model="m")
    assert not (tmp_path / "new").exists()


def _simulate(argv, capsys) -> tuple[int, str]:
    rc = cli.main(["simulate", *map(str, argv)])
    return rc, capsys.readouterr().err


def test_simulate_out_is_not_an_input(tmp_path, capsys):
    mp = tmp_path / "osc.py"
    mp.write_text(SIM_MODEL)
    t = np.linspace(0, 1, 101)
    np.savetxt(tmp_path / "in.csv", np.c_[t, 0.01 * np.sin(5 * t)], delimiter=",", header="t,w", comments="")
    before = _snapshot(tmp_path)
    for out in (tmp_path / "in.csv", tmp_path / "sub" / ".." / "in.csv", mp, tmp_path):
        rc, err = _simulate([mp, "--inputs", tmp_path / "in.csv", "--out", out], capsys)
        assert rc == 1 and "Traceback" not in err, err
    link = tmp_path / "link.csv"
    os.symlink(tmp_path / "in.csv", link)
    rc, err = _simulate([mp, "--inputs", link, "--out", tmp_path / "in.csv"], capsys)
    assert rc == 1 and "the --inputs file" in err
    (tmp_path / "link.csv").unlink()
    assert _snapshot(tmp_path) == before


@pytest.mark.parametrize("args, msg", [
    (["--dt", "5"], r"--dt 5 s is longer than the span of --inputs \(1 s\)"),
    (["--dt", "nan"], "--dt must be a positive"),
    (["--t-end", "inf"], "--t-end must be a finite"),
    (["--t-end", "0.5", "--dt", "0.7"], "--dt 0.7 s is longer than the time from 0 to --t-end"),
    (["--t-end", "3"], "beyond the last input time"),
    (["--params", "k=1,m"], "'m' is not name=value"),
    (["--params", "k=1,=3"], "'=3' has no parameter name"),
    (["--params", "k=1,k=2"], "'k' is given more than once"),
    (["--params", "k=abc"], r"--params: the value of k 'abc' is not a number"),
    (["--params", "k=nan"], "not a finite number"),
])
def test_simulate_bad_option_values(tmp_path, capsys, args, msg):
    mp = tmp_path / "osc.py"
    mp.write_text(SIM_MODEL)
    t = np.linspace(0, 1, 101)
    np.savetxt(tmp_path / "in.csv", np.c_[t, 0.01 * np.sin(5 * t)], delimiter=",", header="t,w", comments="")
    rc, err = _simulate([mp, "--inputs", tmp_path / "in.csv", *args], capsys)
    assert rc == 1 and re.search(msg, err) and "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1


def test_simulate_dt_longer_than_t_end_without_inputs(tmp_path, capsys):
    mp = tmp_path / "free.py"
    mp.write_text(SIM_MODEL.replace('w = model.input("w")', "w = 0"))
    rc, err = _simulate([mp, "--t-end", "0.001", "--dt", "0.01"], capsys)
    assert rc == 1 and "--dt 0.01 s is longer than --t-end" in err, err


@pytest.mark.parametrize("args, msg", [
    (["--free", "k,k"], "--free names k more than once"),
    (["--free", " , "], "names no parameter"),
    (["--max-effects", "-1"], "--max-effects must be 0 or more"),
])
def test_fit_bad_option_values(work, capsys, args, msg):  # each exits 1
    p = argparse.ArgumentParser()
    fit_cli.add_arguments(p)
    rc = fit_cli.main(p.parse_args(["one.py", "d.csv", "--out", "o", "--quiet", *args]))
    err = capsys.readouterr().err
    assert rc == 1 and msg in err, err
    assert not (work / "o").exists()


def test_fit_exits_1_on_bad_input_like_every_command(work, capsys):
    (work / "bad.csv").write_text("t,f,pos\n0,1\n")
    codes = {
        "fit": cli.main(["fit", "one.py", "bad.csv", "--out", "o", "--quiet"]),
        "simulate": cli.main(["simulate", "one.py", "--inputs", "bad.csv"]),
        "build": cli.main(["build", "missing.py"]),
        "inspect": cli.main(["inspect", "missing.py"]),
    }
    capsys.readouterr()
    assert codes == {"fit": 1, "simulate": 1, "build": 1, "inspect": 1}
    with pytest.raises(SystemExit) as ei:  # argparse's usage error keeps its conventional 2
        cli.main(["fit", "one.py", "d.csv", "--no-such-option"])
    assert ei.value.code == 2


def test_track_raises_lagrange_gen_errors():
    from lagrange_gen import track

    for call in (lambda: track.track_psd("nonsense", "vertical"),
                 lambda: track.random_profile("paper", (0.0, -1.0)),
                 lambda: track.vehicle_inputs(np.array([0.0, 1.0]), -3.0, [0.0, 2.5])):
        with pytest.raises(LagrangeGenError) as ei:
            call()
        assert isinstance(ei.value, ValueError)  # still a ValueError for existing callers


def test_python_api_doc_cites_files_that_exist():
    text = (ROOT / "docs" / "python-api.md").read_text()
    cited = set(re.findall(r"\(([\w.-]+\.md)\)", text)) | set(re.findall(r"\b([\w-]+\.md)\b", text))
    assert cited
    for name in cited:
        assert (ROOT / "docs" / name).exists(), name


def test_no_check_mass_reaches_derive(tmp_path, capsys):
    mp = tmp_path / "sph.py"
    mp.write_text(SPHERICAL)
    import warnings

    # singular only at q = 0: derived, with a warning naming the coordinate singularity
    with pytest.warns(UserWarning, match="coordinate singularity"):
        assert cli.main(["inspect", str(mp)]) == 0
    capsys.readouterr()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # --no-check-mass: the check does not run, so no warning
        assert cli.main(["inspect", str(mp), "--no-check-mass"]) == 0
    assert "th" in capsys.readouterr().out
    for cmd in ("build", "simulate"):
        args = cli.make_parser(cmd).parse_args([cmd, str(mp), "--no-check-mass"])
        assert args.no_check_mass is True
