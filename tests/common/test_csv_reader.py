"""One CSV reader for ``fit`` and ``simulate --inputs``: the same messages and line numbers.

One reader (``;``, BOM, header-only, ragged rows, empty and non-numeric cells, duplicate names,
non-increasing time); a misspelled output column is refused unless ignored; extra columns are
reported (rows of docs/bad_inputs.md).
"""
from __future__ import annotations

import re

import numpy as np
import pytest

from lagrange_gen.cli import main as cli
from lagrange_gen.common.errors import DataError
from lagrange_gen.identify.data import check_against

MODEL = '''"""One mass on a spring over a base input."""
from lagrange_gen import Model
model = Model("lg_csv_osc")
t = model.t
m, k = model.parameters(m=2.0, k=800.0)
z = model.coordinates("z")
w = model.input("w")
model.kinetic_energy = m * z.diff(t) ** 2 / 2
model.element("spring", deflection=z - w, stiffness=k)
model.output("acc_body", z.diff(t, 2))
'''

ROWS = [(i / 100, (i % 5) / 1000, ((i * 7) % 11) / 10 - 0.5) for i in range(20)]


def _text(sep: str = ",", rows=ROWS, header=("t", "w", "acc_body")) -> str:
    return sep.join(header) + "\n" + "".join(sep.join(repr(v) for v in r) + "\n" for r in rows)


def _fit_error(path) -> str:
    with pytest.raises(DataError) as ei:
        check_against(path, ["w"], ["acc_body"])
    return str(ei.value)


def _simulate_error(tmp_path, path, capsys) -> str:
    mp = tmp_path / "osc.py"
    mp.write_text(MODEL)
    rc = cli.main(["simulate", str(mp), "--inputs", str(path)])
    err = capsys.readouterr().err
    assert rc == 1 and "Traceback" not in err, err
    return err


def _same(fit_msg: str, sim_msg: str) -> None:
    """The simulate message (one line on stderr, whitespace collapsed) is the fit message."""
    assert " ".join(fit_msg.split()) in sim_msg, (fit_msg, sim_msg)


# each corruption gives the same message, with the line it is on, in fit and simulate
@pytest.mark.parametrize("name, text, needle", [
    ("header_only", "t,w,acc_body\n", r"header row \(t, w, acc_body\) but no data rows"),
    ("empty", "\n  \n", "is empty"),
    ("ragged", _text().replace("\n0.03,0.003,", "\n0.03,0.003,1.0,", 1), r"line 5: 4 fields, but the header has 3"),
    ("short_row", _text().replace("\n0.05,0.0,", "\n0.05,", 1), r"line 7: 2 fields, but the header has 3"),
    ("nan", _text().replace("\n0.04,0.004,", "\n0.04,nan,", 1), r"line 6, column 'w': NaN or infinite"),
    # an empty input cell is a multi-rate input in fit (tests/identify/test_rig_records.py); an empty time cell is not
    ("empty_cell", _text().replace("\n0.04,0.004,", "\n,0.004,", 1), r"line 6, column 't': empty cell"),
    ("not_a_number", _text().replace("\n0.04,0.004,", "\n0.04,abc,", 1), r"line 6, column 'w': 'abc' is not a number"),
    ("duplicate", _text(header=("t", "w", "w")), r"'w' appear more than once"),
    ("decreasing", _text().replace("\n0.06,", "\n0.01,", 1), r"line 8: time is decreasing"),
    ("repeated", _text().replace("\n0.06,", "\n0.05,", 1), r"line 8: time is repeated"),
    ("decimal_comma", _text(";").replace(".", ","), r"line 2, column 't': '0,0' has a decimal comma"),
    ("no_time", _text(header=("time", "w", "acc_body")), r"no time column 't'.*is 'time' the time"),
])
def test_one_reader_same_messages(tmp_path, capsys, name, text, needle):
    p = tmp_path / f"{name}.csv"
    p.write_text(text, encoding="utf-8")
    fit_msg = _fit_error(p)
    assert re.search(needle, fit_msg), fit_msg
    _same(fit_msg, _simulate_error(tmp_path, p, capsys))


def test_blank_lines_keep_editor_line_numbers(tmp_path):
    p = tmp_path / "blank.csv"
    p.write_text(_text().replace("\n0.02,", "\n\n\n0.02,", 1).replace("\n0.05,0.0,", "\n0.05,x,", 1))
    assert "line 9, column 'w': 'x' is not a number" in _fit_error(p)


@pytest.mark.parametrize("sep", [";", "\t", " "])
def test_other_separators_with_decimal_point_are_read(tmp_path, sep):
    p = tmp_path / "semi.csv"
    p.write_text(_text(sep))
    rec = check_against(p, ["w"], ["acc_body"])
    assert rec.t.size == 20 and np.allclose(rec.measured["acc_body"], [r[2] for r in ROWS])
    assert np.allclose(rec.inputs["w"], [r[1] for r in ROWS])


def test_trailing_separators_and_leading_blank_lines(tmp_path):
    p = tmp_path / "trail.csv"
    p.write_text("\n" + _text(";").replace("\n", ";\n"))
    rec = check_against(p, ["w"], ["acc_body"])
    assert rec.t.size == 20 and rec.ignored == []
    q = tmp_path / "trail_bad.csv"
    q.write_text("\n" + _text(";").replace("\n", ";\n").replace(";\n0.04;0.004;0.09999999999999998;\n", ";\n0.04;0.004;0.1;7\n"))
    assert "line 2: column(s) 4 of the header have no name" in _fit_error(q)  # a value under no name


def test_excel_byte_order_mark(tmp_path):  # was "no time column 't' (columns: \ufefft, ...)"
    p = tmp_path / "excel.csv"
    p.write_bytes(b"\xef\xbb\xbf" + _text(";").replace("\n", "\r\n").encode())
    rec = check_against(p, ["w"], ["acc_body"])
    assert rec.t[0] == 0.0 and rec.channels == ["acc_body"]
    utf16 = tmp_path / "u16.csv"
    utf16.write_bytes(_text().encode("utf-16"))
    assert "UTF-16" in _fit_error(utf16)


@pytest.mark.slow
def test_simulate_reads_what_fit_reads(tmp_path, capsys):
    """A ';'-separated input file with a BOM simulates as the ','-separated one does."""
    mp = tmp_path / "osc.py"
    mp.write_text(MODEL)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    a.write_text(_text())
    b.write_bytes(b"\xef\xbb\xbf" + _text(";").encode())
    outs = []
    for src in (a, b):
        out = tmp_path / f"out_{src.stem}.csv"
        assert cli.main(["simulate", str(mp), "--inputs", str(src), "--dt", "0.01", "--out", str(out)]) == 0
        outs.append(np.genfromtxt(out, delimiter=",", names=True))
    capsys.readouterr()
    assert outs[0].dtype.names == outs[1].dtype.names and np.array_equal(outs[0]["z"], outs[1]["z"])


def test_misspelled_output_column_is_refused(tmp_path):
    p = tmp_path / "typo.csv"
    p.write_text(_text(header=("t", "w", "acc_Body")))
    msg = _fit_error(p)
    assert "'acc_Body' (did you mean 'acc_body'?)" in msg and "--ignore-columns" in msg
    # a near name of an output that is there is a second channel, not a typo: ignored and reported
    both = tmp_path / "both.csv"
    both.write_text(_text(header=("t", "w", "acc_body", "acc_bdy"), rows=[r + (r[2],) for r in ROWS]))
    assert check_against(both, ["w"], ["acc_body"]).ignored == ["acc_bdy"]


def test_ignore_unknown_and_extra_columns_are_reported(tmp_path):
    rows = [r + (r[2], 20.0 + r[0]) for r in ROWS]
    p = tmp_path / "extra.csv"
    p.write_text(_text(header=("t", "w", "acc_body", "acc_Wheel", "temperature"), rows=rows))
    with pytest.raises(DataError, match="acc_Wheel"):
        check_against(p, ["w"], ["acc_body", "acc_wheel"])
    said = []
    rec = check_against(p, ["w"], ["acc_body", "acc_wheel"], ignore_unknown=True, log=said.append)
    assert rec.channels == ["acc_body"] and rec.ignored == ["acc_Wheel", "temperature"]
    assert len(said) == 1 and "acc_Wheel" in said[0] and "temperature" in said[0]
    plain = tmp_path / "plain.csv"
    plain.write_text(_text(header=("t", "w", "acc_body", "gps", "temperature"), rows=rows))
    said.clear()
    rec = check_against(plain, ["w"], ["acc_body"], log=said.append)
    assert rec.ignored == ["gps", "temperature"] and "gps" in said[0]


@pytest.mark.slow
def test_missing_input_column_suggests_the_close_name(tmp_path, capsys, lg_build_dir):
    p = tmp_path / "inp.csv"
    p.write_text(_text(header=("t", "W", "acc_body")))
    msg = _fit_error(p)
    assert "'w' (is 'W' it?)" in msg
    _same(msg, _simulate_error(tmp_path, p, capsys))  # simulate says it in the same words (after the build)


def test_long_files_take_the_fast_path_with_the_same_answers(tmp_path, monkeypatch):
    """A long complete file is read by numpy's parser: the same table as the careful path; a long
    file with a bad cell falls back and gets the careful path's message (its line and column)."""
    import lagrange_gen.common.csvio as csvio

    n = csvio.FAST_ROWS + 10
    rng = np.random.default_rng(0)
    rows = ["t;u;pos"] + [f"{k * 0.01!r};{rng.normal()!r};{rng.normal()!r}" for k in range(n)]
    p = tmp_path / "long.csv"
    p.write_text("\ufeff" + "\n".join(rows) + "\n\n")
    fast = csvio.read_table(p)
    monkeypatch.setattr(csvio, "FAST_ROWS", 10 ** 9)
    slow = csvio.read_table(p)
    assert fast.header == slow.header == ["t", "u", "pos"] and fast.delimiter == slow.delimiter == ";"
    assert np.array_equal(fast.data, slow.data) and np.array_equal(fast.lines, slow.lines)
    monkeypatch.undo()
    rows[500] = rows[500].replace(";", ";x", 1)
    p.write_text("\n".join(rows) + "\n")
    with pytest.raises(DataError, match=r"line 501, column 'u': 'x.*' is not a number"):
        csvio.read_table(p)
    rows[500] = f"{499 * 0.01 + 0.005!r};nan;1.0"
    p.write_text("\n".join(rows) + "\n")
    with pytest.raises(DataError, match=r"line 501, column 'u': NaN or infinite value"):
        csvio.read_table(p)
