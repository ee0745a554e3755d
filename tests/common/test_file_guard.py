"""One guard for every file the tool writes (lagrange_gen.common.safe_write): the FMU export from
Python, the fit's report folder, figures and the unit store never overwrite the model file, a
module it imports or a command's input, and say so in one line."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.cli import main as cli_main
from lagrange_gen.common.errors import OutputPathError
from lagrange_gen.common.outdir import check_report_dir, write_report_dir
from lagrange_gen.common.safe_write import check_target, model_files, save_figure
from lagrange_gen.definition.loader import load_model

MODEL = '''"""One mass on a spring, driven by a force f; its position measured."""
from lagrange_gen import Model
from springs import K
model = Model("guard_one")
t = model.t
m = model.parameter("m", 2.0)
k = model.parameter("k", K, free=True)
x = model.coordinate("x")
f = model.input("f")
model.kinetic_energy = m*x.diff(t)**2/2
model.element("spring", deflection=x, stiffness=k, damping=3.0)
model.load("drive", along=x, force=f)
model.output("pos", x)
'''


@pytest.fixture
def work(tmp_path):
    (tmp_path / "springs.py").write_text("K = 800.0\n")
    (tmp_path / "one.py").write_text(MODEL)
    t = np.arange(200) * 0.01
    rows = "".join(f"{a!r},{b!r},{c!r}\n" for a, b, c in zip(t.tolist(), np.sin(7 * t).tolist(),
                                                              (1e-3 * np.sin(7 * t - 0.3)).tolist()))
    (tmp_path / "rec.csv").write_text("t,f,pos\n" + rows)
    return tmp_path


def _intact(work: Path) -> dict:
    return {n: (work / n).read_bytes() for n in ("one.py", "springs.py", "rec.csv")}


def test_export_fmu_from_python_refuses_the_model_file_its_imports_and_links(work):
    before = _intact(work)
    eom = lg.derive(load_model(work / "one.py"))
    with pytest.raises(OutputPathError, match=r"^path '.*one\.py' is the model file \(.*\); writing the FMU there "
                                              r"would destroy it: give another file name$"):
        lg.export_fmu(eom, work / "one.py")
    (work / "model.fmu").symlink_to(work / "one.py")
    with pytest.raises(OutputPathError, match="model.fmu' is the model file"):
        lg.export_fmu(eom, work / "model.fmu")
    (work / "springs.fmu").symlink_to(work / "springs.py")
    with pytest.raises(OutputPathError, match="is the module 'springs.py' that the model file imports"):
        lg.export_fmu(eom, work / "springs.fmu")
    assert _intact(work) == before and (work / "model.fmu").is_symlink()


def test_model_files_of_a_loaded_model(work):
    model = load_model(work / "one.py")
    files = model_files(lg.derive(model))
    assert Path(files["the model file"]).resolve() == (work / "one.py").resolve()
    assert any(Path(p).name == "springs.py" for p in files.values())
    assert model_files(lg.Model("in_python")) == {}


@pytest.mark.parametrize("target,named", [("one.py", "is the model file"), ("springs.py", "that the model file imports"),
                                          ("rec.csv", r"is the fit's record 1 \('rec.csv'\)")])
def test_fit_out_onto_an_input_is_refused_in_one_line(work, capsys, monkeypatch, target, named):
    monkeypatch.chdir(work)
    before = _intact(work)
    assert cli_main.main(["fit", "one.py", "rec.csv", "--out", target, "--backend", "numpy", "--max-effects", "0"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert f"--out '{target}'" in err and re.search(named, err), err
    assert _intact(work) == before


def test_report_folder_never_replaces_the_model_it_holds(work):
    """An earlier report's ``model_augmented.py``, fitted again with ``--out`` that report and
    ``--force``: replacing the report would overwrite the model being fitted."""
    d = work / "fit-guard_one"
    write_report_dir(d, lambda tmp: (tmp / "model_augmented.py").write_text(MODEL), model="guard_one", version="0")
    model = d / "model_augmented.py"
    before = model.read_bytes()
    with pytest.raises(OutputPathError, match=r"the report file 'model_augmented.py' is the model file .*would replace "
                                              r"or delete it: give another folder"):
        check_report_dir(d, replace=True, protected=model_files(model))
    with pytest.raises(OutputPathError, match="'model_augmented.py' is the model file"):
        write_report_dir(d, lambda tmp: (tmp / "model_augmented.py").write_text("# new\n"), model="guard_one",
                         replace=True, protected=model_files(model))
    assert model.read_bytes() == before
    # a new report file that would land on a protected file is refused too, the folder left as it was
    other = work / "other.py"
    other.write_text("x = 1\n")
    empty = work / "empty"
    empty.mkdir()
    with pytest.raises(OutputPathError, match="'other.py' is the record"):
        write_report_dir(empty, lambda tmp: (tmp / "other.py").write_text("y"), model="m",
                         protected={"the record": empty / "other.py"})
    assert list(empty.iterdir()) == []


def test_check_target_names_a_protected_file_before_its_extension(work, monkeypatch):
    monkeypatch.chdir(work)
    with pytest.raises(OutputPathError, match="--plot 'one.py' is the model file"):
        check_target("one.py", option="--plot", protected=model_files("one.py"), suffixes={".png": "png"})


def test_figures_go_through_the_guard(work):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    (work / "fig.png").symlink_to(work / "one.py")
    before = _intact(work)
    with pytest.raises(OutputPathError, match="is the model file"):
        save_figure(fig, work / "fig.png", option="--plot", protected=model_files(work / "one.py"))
    with pytest.raises(OutputPathError, match="no file extension"):
        save_figure(fig, work / "figure")
    with pytest.raises(OutputPathError, match="is a folder"):
        save_figure(fig, work)
    assert save_figure(fig, work / "ok.png") == work / "ok.png" and (work / "ok.png").read_bytes()[:4] == b"\x89PNG"
    plt.close(fig)
    assert _intact(work) == before


def test_sweep_out_protects_the_file_of_a_loaded_model(work):
    from lagrange_gen.sweeps.sweep import _check_out
    from lagrange_gen.sweeps.table import SweepError

    (work / "table.csv").symlink_to(work / "one.py")
    before = _intact(work)
    with pytest.raises(SweepError, match="out= '.*table.csv' is the model file"):
        _check_out(work / "table.csv", load_model(work / "one.py"))  # a Model, not a path
    _check_out(work / "fresh.csv", lg.Model("in_python"))  # a model built in Python protects nothing
    assert _intact(work) == before
