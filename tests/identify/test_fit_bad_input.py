"""Bad input to ``fit``: a clear message, a non-zero exit, nothing written in the output folder."""
from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from lagrange_gen.cli import fit as cli
from lagrange_gen.identify.data import check_against
from lagrange_gen.common.errors import DataError

MODEL = '''"""One mass on a spring driven by a force."""
from lagrange_gen import Model
model = Model("one")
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

GOOD = "t,f,pos\n" + "".join(f"{0.01 * i},{(i % 7) - 3},{0.001 * ((i * 3) % 5)}\n" for i in range(50))


def _args(model, data, out, free=None):
    p = argparse.ArgumentParser()
    cli.add_arguments(p)
    argv = [str(model), str(data), "--out", str(out), "--quiet"] + (["--free", free] if free else [])
    return p.parse_args(argv)


@pytest.mark.parametrize("text, needle", [
    ("t,pos\n0,1\n0.1,2\n" * 1, "lacks the input column"),
    ("t,f,other\n" + "".join(f"{i},{i},{i}\n" for i in range(20)), "no measured output"),
    (GOOD.replace("\n0.05,", "\n0.05,nan,", 1).replace(",nan,", ",nan,", 1), None),
    ("t,f,pos\n" + "".join(f"{min(i, 5)},{i},{i % 3}\n" for i in range(20)), "strictly increasing"),
    ("t,f,pos\n" + "".join(f"{20 - i},{i},{i % 3}\n" for i in range(20)), "strictly increasing"),
    ("\x00\x01\x02garbage", None),
])
def test_bad_csv(tmp_path, capsys, text, needle):
    mp = tmp_path / "one.py"
    mp.write_text(MODEL)
    data = tmp_path / "d.csv"
    data.write_text(text)
    if "nan" in text:
        lines = GOOD.splitlines()
        lines[5] = "0.04,nan,0.0"
        data.write_text("\n".join(lines) + "\n")
        needle = "NaN"
    out = tmp_path / "out"
    rc = cli.main(_args(mp, data, out))
    err = capsys.readouterr().err
    assert rc != 0
    assert "error" in err
    if needle:
        assert needle in err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]


def test_missing_file_unknown_free_bad_model(tmp_path, capsys):
    mp = tmp_path / "one.py"
    mp.write_text(MODEL)
    data = tmp_path / "d.csv"
    data.write_text(GOOD)
    out = tmp_path / "out"
    assert cli.main(_args(mp, tmp_path / "nope.csv", out)) != 0
    assert "does not exist" in capsys.readouterr().err
    assert cli.main(_args(mp, data, out, free="k,bogus")) != 0
    assert "bogus" in capsys.readouterr().err
    bad = tmp_path / "bad.py"
    bad.write_text(MODEL.replace("deflection=x,", "deflection=x + undefined_thing,"))
    assert cli.main(_args(bad, data, out)) != 0
    assert "bad.py" in capsys.readouterr().err
    assert not out.exists()


def test_repeated_time_message(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("t,f,pos\n" + "".join(f"{i if i != 4 else 3},{i},{i % 3}\n" for i in range(20)))
    with pytest.raises(DataError, match="repeated"):
        check_against(p, ["f"], ["pos"])


def test_model_that_does_not_derive(tmp_path, capsys):
    """A model file that loads but whose equations cannot be formed: a message, exit 1, no output."""
    mp = tmp_path / "nomass.py"
    mp.write_text(MODEL.replace("model.kinetic_energy = m*x.diff(t)**2/2\n", ""))
    data = tmp_path / "d.csv"
    data.write_text(GOOD)
    out = tmp_path / "out"
    assert cli.main(_args(mp, data, out)) == 1  # bad input exits 1 in every command
    err = capsys.readouterr().err
    assert "error" in err and "'x'" in err
    assert not out.exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]
