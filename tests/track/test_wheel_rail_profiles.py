"""Wheel and rail profiles: readers, header options, checks, smoothing, shipped data."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from lagrange_gen import track
from lagrange_gen.track import TrackError
from lagrange_gen.track.wheel_rail import data_file, read_points
from lagrange_gen.track.wheel_rail.profiles_io import DATA_DIR

WHEEL = data_file("MBench_S1002_v3.prw")
RAIL = data_file("MBench_UIC60_v3.prr")
SHARED = Path("/work/shared/data/profiles")


def _raw_points(path: Path) -> np.ndarray:
    pts, inside = [], False
    for line in path.read_text().splitlines():
        s = line.strip()
        if s.startswith("point.begin"):
            inside = True
        elif s.startswith("point.end"):
            inside = False
        elif inside and s and not s.startswith("!"):
            pts.append([float(v) for v in s.split()[:2]])
    return np.array(pts)


def _with_option(tmp_path: Path, src: Path, key: str, value: str) -> Path:
    text = src.read_text()
    text, n = re.subn(rf"(^\s*{re.escape(key)}\s*=\s*)\S+", rf"\g<1>{value}", text, flags=re.M)
    assert n == 1
    out = tmp_path / src.name
    out.write_text(text)
    return out


def test_simpack_wheel_header_options_applied():
    w = track.WheelProfile.read(WHEEL)
    raw = _raw_points(WHEEL)
    assert w.y.size == raw.shape[0] == 399
    # mirror.y = 1 and units.len.f = 1000: y = -y_file / 1000, ordered by increasing y
    np.testing.assert_allclose(np.sort(-raw[:, 0] / 1000.0), w.y, rtol=0, atol=1e-15)
    assert np.all(np.diff(w.y) > 0)
    i, k = int(np.argmax(w.z)), int(np.argmax(raw[:, 1]))
    assert w.y[i] == pytest.approx(-raw[k, 0] / 1000.0, abs=1e-15) and w.y[i] < -0.05   # flange on the gauge side
    assert w.z[i] == pytest.approx(raw[k, 1] / 1000.0, abs=1e-15)
    assert abs(w.height(0.0)) < 1e-4                            # origin at the taping line


def test_simpack_rail_read():
    r = track.RailProfile.read(RAIL)
    raw = _raw_points(RAIL)
    np.testing.assert_allclose(r.y, raw[:, 0] / 1000.0, atol=1e-15)
    y_top, z_top = r.top()
    assert abs(z_top) < 1e-6 and -1e-3 < y_top < 1e-3           # origin at the top of the canted head


def test_mirror_option_is_honoured(tmp_path):
    bad = _with_option(tmp_path, WHEEL, "mirror.y", "0")
    with pytest.raises(TrackError, match=r"MBench_S1002_v3.prw.*flange.*gauge side y < 0.*mirror"):
        track.WheelProfile.read(bad)
    # ... and that mirroring it back by hand gives the shipped profile
    w = track.WheelProfile.read(bad, mirror_y=True, check=True)
    np.testing.assert_allclose(w.y, track.WheelProfile.read(WHEEL).y)


def test_unit_factor_is_honoured(tmp_path):
    bad = _with_option(tmp_path, WHEEL, "units.len.f", "+1.0e+00")
    with pytest.raises(TrackError, match=r"MBench_S1002_v3.prw: the profile spans 129.6 m.*mm read as m"):
        track.WheelProfile.read(bad)


def test_inversion_reverses_the_order(tmp_path):
    y1, *_ = read_points(WHEEL)
    y0, *_ = read_points(_with_option(tmp_path, WHEEL, "inversion", "0"))
    np.testing.assert_allclose(y0, y1[::-1])


def test_simpack_shift_and_rotate(tmp_path):
    p = _with_option(tmp_path, RAIL, "shift.z", "+2.0e+00")
    y, z, *_ = read_points(p)
    base_y, base_z, *_ = read_points(RAIL)
    np.testing.assert_allclose(z, base_z + 2e-3)
    with pytest.raises(TrackError, match="do not pass units"):
        read_points(RAIL, units="mm")


def test_two_column_table_needs_its_unit(tmp_path):
    w = track.WheelProfile.read(WHEEL)
    p = tmp_path / "s1002.txt"
    p.write_text("y_mm z_mm\n" + "\n".join(f"{a * 1e3:.9f}, {b * 1e3:.9f}" for a, b in zip(w.y, w.z)))
    t = track.WheelProfile.read(p, units="mm")
    np.testing.assert_allclose(t.y, w.y, atol=1e-12)
    np.testing.assert_allclose(t.z, w.z, atol=1e-12)
    with pytest.raises(TrackError, match=r"s1002.txt: a two-column table must state its unit"):
        track.WheelProfile.read(p)
    with pytest.raises(TrackError, match=r"s1002.txt: the profile spans 129.6 m laterally.*mm read as m"):
        track.WheelProfile.read(p, units="m")


def test_miniprof_wheel(tmp_path):
    w = track.WheelProfile.read(WHEEL)
    p = tmp_path / "wheel.whl"
    head = "Version=4.0\nDate=2026-12-24\nColumnSeparator=;\nXY=mm\n"
    p.write_text(head + "\n".join(f"{a * 1e3:.6f};{-b * 1e3:.6f}" for a, b in zip(w.y, w.z)))  # MiniProf: z up
    m = track.WheelProfile.read(p)
    np.testing.assert_allclose(m.z, w.z, atol=1e-9)
    with pytest.raises(TrackError, match=r"wheel.whl: .*flange.*z up \(z_up=True\)"):
        track.WheelProfile.read(p, z_up=False)


def _points_file(tmp_path, y_mm, z_mm, name="bad.txt"):
    p = tmp_path / name
    p.write_text("\n".join(f"{a:.6f} {b:.6f}" for a, b in zip(y_mm, z_mm)))
    return p


@pytest.mark.parametrize("defect, message", [
    ("swap", r"bad.txt line 101 \(point 101, y = .* y does not increase"),
    ("gap", r"bad.txt line 81 \(point 81, .* a gap of .* mm"),
    ("spike", r"bad.txt line 201 \(point 201, .* a spike"),
])
def test_bad_profiles_name_file_and_point(tmp_path, defect, message):
    r = track.RailProfile.read(RAIL)
    y, z = r.y * 1e3, r.z * 1e3
    if defect == "swap":
        y[99], y[100] = y[100], y[99]
    elif defect == "gap":
        keep = np.r_[0:80, 95:y.size]
        y, z = y[keep], z[keep]
    else:
        z[200] += 1.0
    with pytest.raises(TrackError, match=message):
        track.RailProfile.read(_points_file(tmp_path, y, z), units="mm")


def test_rail_upside_down_and_too_few_points(tmp_path):
    r = track.RailProfile.read(RAIL)
    with pytest.raises(TrackError, match=r"bad.txt: a rail profile's head must be its highest part.*z_up"):
        track.RailProfile.read(_points_file(tmp_path, r.y * 1e3, -r.z * 1e3), units="mm")
    with pytest.raises(TrackError, match="at least 8 points"):
        track.RailProfile.from_points([0, 1, 2], [0, 1, 2], units="mm")


def test_smoothing_removes_noise_keeps_shape():
    w = track.WheelProfile.read(WHEEL)
    y = np.arange(w.y[0], w.y[-1], 1e-4)                    # a dense "measured" profile, 0.1 mm apart
    clean = track.WheelProfile(y, w.height(y), name="dense")
    rng = np.random.default_rng(3)
    noisy = track.WheelProfile(y, clean.z + rng.normal(0.0, 10e-6, y.size), name="noisy")
    sm = noisy.smoothed(1e-11)
    err_noisy = np.sqrt(np.mean((noisy.z - clean.z) ** 2))
    err_sm = np.sqrt(np.mean((sm.height(y[5:-5]) - clean.z[5:-5]) ** 2))
    assert err_sm < err_noisy / 2
    assert np.max(np.abs(clean.smoothed(1e-11).height(y[5:-5]) - clean.z[5:-5])) < 5e-6
    with pytest.raises(TrackError, match="penalty must be a finite number > 0"):
        clean.smoothed(-1.0)


def test_shipped_files_unchanged_with_licence():
    assert (DATA_DIR / "LICENSE-CONTACT.md").is_file()
    readme = (DATA_DIR / "README.md").read_text()
    assert "Apache License 2.0" in readme and "CONTACT" in readme and "unchanged" in readme
    if not SHARED.is_dir():
        pytest.skip("shared profile folder not present")
    for name in ("MBench_S1002_v3.prw", "MBench_UIC60_v3.prr", "LICENSE-CONTACT.md"):
        assert (DATA_DIR / name).read_bytes() == (SHARED / name).read_bytes()
