r"""Wheel and rail profiles: readers (SIMPACK, MiniProf, two-column tables), checks, smoothing.

Convention of a profile after reading (every reader ends there, in metres):

* ``y`` lateral, **positive toward the field side** (away from the track centre) for the right
  wheel or rail; the left side is its mirror.  A wheel's origin is its taping line (70 mm from
  the back of the flange by default), so its flange lies at ``y < 0``; a rail's origin is
  wherever its file puts it (the contact geometry places the rail by its gauge point).
* ``z`` vertical, **positive downward**.  For a wheel, ``z(y)`` is the radius in excess of the
  radius at ``z = 0`` (the flange tip has the largest ``z``); for a rail, ``z(y)`` is the depth
  below the profile's origin (the rail head's top has the smallest ``z``).

These are SIMPACK's conventions once a ``.prw`` file's own options (mirroring, inversion) are
applied.  A profile is a function ``z(y)``: ``y`` must increase strictly along the points.  The
surface between the points is the monotone piecewise-cubic Hermite interpolant (PCHIP, C1, no
overshoot), so a near-vertical gauge face or flange back does not ring as a cubic spline would.

Checks (each failure is a :class:`~lagrange_gen.track.TrackError` naming the file and the point):
at least 8 points, finite numbers, ``y`` strictly increasing, no gap longer than ``max_gap``
(5 mm) between neighbours, no spike (a point where the polyline turns by more than 90 degrees
and stands more than 0.05 mm off the chord of its neighbours), a lateral extent of 15 to
350 mm (a wider profile is a mm file read as m, a narrower one m read as mm), and an orientation
that fits the kind (a wheel's flange below its tread and on the gauge side, a rail's head on top).

Smoothing (``Profile.smoothed(lam)``): cubic smoothing splines of ``y(s)`` and ``z(s)`` along the
arc length ``s`` (scipy's ``make_smoothing_spline``, penalty ``lam`` on the integral of the
second derivative squared, in m^3) re-sampled at the points' own ``s``; meant for measured profiles, never applied unless asked (or unless a SIMPACK file
states a non-zero ``approx.smooth``, which is then used as ``lam`` in the file's length unit, m^3
after conversion; SIMPACK's own smoothing algorithm is not published, so results differ).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from lagrange_gen.track._validation import TrackError

__all__ = ["Profile", "WheelProfile", "RailProfile", "read_points", "DATA_DIR", "data_file"]

#: the folder of the profile files shipped with the package (S1002 wheel, UIC60 rail 1:40)
DATA_DIR = Path(__file__).resolve().parent / "data"

_UNITS = {"m": 1.0, "mm": 1.0e-3, "cm": 1.0e-2}
_MAX_GAP = 5.0e-3
_SPIKE_TURN_DEG = 90.0
_SPIKE_OFFSET = 5.0e-5
_EXTENT = (0.015, 0.35)


def data_file(name: str) -> Path:
    """The path of a profile file shipped with the package (``MBench_S1002_v3.prw`` ...)."""
    p = DATA_DIR / name
    if not p.is_file():
        have = ", ".join(sorted(x.name for x in DATA_DIR.glob("*.pr?")))
        raise TrackError(f"no shipped profile {name!r}; shipped: {have}")
    return p


# ------------------------------------------------------------------ readers
@dataclass
class _Raw:
    y: np.ndarray
    z: np.ndarray
    lines: np.ndarray          # line number (1-based) of each point in its file, 0 if none
    options: dict = field(default_factory=dict)


def _float(tok: str, where: str) -> float:
    try:
        return float(tok.replace("D", "E").replace("d", "e"))
    except ValueError:
        raise TrackError(f"{where}: {tok!r} is not a number") from None


def _read_simpack(path: Path, text: str) -> _Raw:
    """Points and options of a SIMPACK ``.prw``/``.prr`` file (the ``spline`` block)."""
    opts: dict[str, str] = {}
    ys, zs, ln = [], [], []
    inside = False
    for no, raw in enumerate(text.splitlines(), start=1):
        s = raw.split("!", 1)[0].strip()
        if not s:
            continue
        low = s.lower()
        if low.startswith("point.begin"):
            inside = True
            continue
        if low.startswith("point.end"):
            inside = False
            continue
        if inside:
            tok = s.replace(",", " ").split()
            if len(tok) < 2:
                raise TrackError(f"{path.name} line {no}: a profile point needs y and z, got {raw.strip()!r}")
            ys.append(_float(tok[0], f"{path.name} line {no}"))
            zs.append(_float(tok[1], f"{path.name} line {no}"))
            ln.append(no)
        elif "=" in s:
            k, v = s.split("=", 1)
            opts[k.strip().lower()] = v.strip().strip("'\"")
    if not ys:
        raise TrackError(f"{path.name}: no profile points between 'point.begin' and 'point.end'")
    return _Raw(np.array(ys), np.array(zs), np.array(ln), opts)


def _opt(opts: dict, key: str, default: float, path: Path) -> float:
    if key not in opts:
        return default
    return _float(opts[key], f"{path.name}: option {key}")


def _apply_simpack(raw: _Raw, path: Path) -> tuple[_Raw, float]:
    """Apply a SIMPACK file's processing options, in the order the file numbers them (1-7).

    1 ``point.dist.min`` (drop points nearer than this to the last kept one), 2 ``shift.y/z``,
    3 ``rotate`` (about x, in the angle unit), 4 ``bound.y/z.min/max`` (applied when min < max),
    5 ``mirror.y/z``, 6 ``inversion`` (reverse the order), 7 ``units.len.f`` (file length unit per
    metre; 1000 for mm).  Returns the processed points (still in file units) and the factor to m.
    """
    o = raw.options
    y, z, ln = raw.y.copy(), raw.z.copy(), raw.lines.copy()
    dmin = _opt(o, "point.dist.min", 0.0, path)
    if dmin > 0:
        keep = [0]
        for i in range(1, y.size):
            if math.hypot(y[i] - y[keep[-1]], z[i] - z[keep[-1]]) >= dmin:
                keep.append(i)
        y, z, ln = y[keep], z[keep], ln[keep]
    y = y + _opt(o, "shift.y", 0.0, path)
    z = z + _opt(o, "shift.z", 0.0, path)
    fang = _opt(o, "units.ang.f", 1.0, path)
    if fang <= 0:
        raise TrackError(f"{path.name}: units.ang.f must be > 0, got {fang}")
    rot = _opt(o, "rotate", 0.0, path) / fang
    if rot:
        c, s = math.cos(rot), math.sin(rot)
        y, z = c * y - s * z, s * y + c * z
    for ax, arr in (("y", y), ("z", z)):
        lo, hi = _opt(o, f"bound.{ax}.min", 1.0, path), _opt(o, f"bound.{ax}.max", 0.0, path)
        if lo < hi:
            keep = (arr >= lo) & (arr <= hi)
            y, z, ln = y[keep], z[keep], ln[keep]
            arr = y if ax == "y" else z
    if int(_opt(o, "mirror.y", 0, path)):
        y = -y
    if int(_opt(o, "mirror.z", 0, path)):
        z = -z
    if int(_opt(o, "inversion", 0, path)):
        y, z, ln = y[::-1], z[::-1], ln[::-1]
    flen = _opt(o, "units.len.f", 1.0, path)
    if flen <= 0:
        raise TrackError(f"{path.name}: units.len.f must be > 0 (file length unit per metre), got {flen}")
    return _Raw(y, z, ln, o), 1.0 / flen


def _read_columns(path: Path, text: str, *, header_ok: bool) -> _Raw:
    """Rows of at least two numbers; ``key=value`` and text lines are header (MiniProf)."""
    ys, zs, ln = [], [], []
    opts: dict[str, str] = {}
    num = re.compile(r"^[\s]*[-+]?(\d+\.?\d*|\.\d+)([eEdD][-+]?\d+)?([\s,;\t]+[-+]?(\d+\.?\d*|\.\d+)([eEdD][-+]?\d+)?)+[\s,;]*$")
    for no, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s or s.startswith(("#", "!", "%")):
            continue
        if num.match(s):
            tok = re.split(r"[\s,;]+", s.strip(" ,;"))
            ys.append(_float(tok[0], f"{path.name} line {no}"))
            zs.append(_float(tok[1], f"{path.name} line {no}"))
            ln.append(no)
            continue
        if ys:
            raise TrackError(f"{path.name} line {no}: expected two numbers (y z), got {s!r}")
        if not header_ok and "=" not in s:
            # a table may have one header line naming its columns
            if opts.get("_header"):
                raise TrackError(f"{path.name} line {no}: expected two numbers (y z), got {s!r}")
            opts["_header"] = s
            continue
        if "=" in s:
            k, v = s.split("=", 1)
            opts[k.strip().lower()] = v.strip()
    if not ys:
        raise TrackError(f"{path.name}: no rows of numbers (y z) found")
    return _Raw(np.array(ys), np.array(zs), np.array(ln), opts)


def read_points(path, *, units: str | None = None, z_up: bool | None = None,
                mirror_y: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict]:
    """Read a profile file into ``(y, z, line numbers, options)``, in metres, z down.

    Parameters
    ----------
    path : str or Path
        ``.prw``/``.prr`` (SIMPACK), ``.whl``/``.ban`` (MiniProf) or any other extension (a
        two-column table ``y z``, separated by blanks, commas or semicolons).
    units : {"m", "mm", "cm"}, optional
        Length unit of a MiniProf file (default mm) or a table (required: a table states it).
        A SIMPACK file carries its own (``units.len.f``); giving ``units`` for it is refused.
    z_up : bool, optional
        The file's z axis points up (flipped to down).  Default: False for SIMPACK and tables,
        True for MiniProf (its heights are measured upward).
    mirror_y : bool
        Mirror the lateral axis (e.g. a left-hand profile, or a table whose y points inward).

    Returns
    -------
    y, z : ndarray
        Points in m, z down, ordered as in the file after its options.
    lines : ndarray
        The file line of each point (for error messages).
    options : dict
        The header options read (lower-case keys), with ``"_smooth"`` (m^3) when a SIMPACK file
        states a non-zero ``approx.smooth``.
    """
    p = Path(path)
    if not p.is_file():
        raise TrackError(f"profile file {str(p)!r} does not exist")
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise TrackError(f"profile file {p.name}: cannot read it ({exc.strerror})") from None
    ext = p.suffix.lower()
    if ext in (".prw", ".prr"):
        if units is not None:
            raise TrackError(f"{p.name}: a SIMPACK file states its unit (units.len.f); do not pass units=")
        raw, f = _apply_simpack(_read_simpack(p, text), p)
        flip = bool(z_up)
        sm = _opt(raw.options, "approx.smooth", 0.0, p)
        if sm:
            raw.options["_smooth"] = sm * f ** 3
    else:
        mini = ext in (".whl", ".ban")
        raw = _read_columns(p, text, header_ok=mini)
        if units is None and not mini:
            raise TrackError(f"{p.name}: a two-column table must state its unit: pass units='mm' or units='m'")
        u = units or "mm"
        if u not in _UNITS:
            raise TrackError(f"{p.name}: units must be one of {', '.join(_UNITS)}, got {u!r}")
        f = _UNITS[u]
        flip = (mini if z_up is None else bool(z_up))
    y, z = raw.y * f, raw.z * f
    if flip:
        z = -z
    if mirror_y:
        y = -y
    return y, z, raw.lines, raw.options


# ------------------------------------------------------------------ checks
def _where(name: str, lines: np.ndarray, i: int, y: np.ndarray, z: np.ndarray) -> str:
    at = f" line {int(lines[i])}" if lines is not None and lines.size > i and lines[i] else ""
    return f"{name}{at} (point {i + 1}, y = {y[i] * 1e3:.4g} mm, z = {z[i] * 1e3:.4g} mm)"


def check_points(name: str, kind: str, y: np.ndarray, z: np.ndarray, lines: np.ndarray | None = None,
                 *, max_gap: float = _MAX_GAP) -> tuple[np.ndarray, np.ndarray]:
    """Check a profile's points; return them ordered by increasing ``y``.

    A profile listed from the field side to the gauge side (``y`` decreasing throughout) is
    reversed; otherwise ``y`` must increase strictly.  See the module docstring for the checks.
    """
    y = np.asarray(y, dtype=float)
    z = np.asarray(z, dtype=float)
    if lines is None:
        lines = np.zeros(y.size, dtype=int)
    if y.ndim != 1 or y.shape != z.shape:
        raise TrackError(f"{name}: y and z must be 1-D arrays of the same length, got {y.shape} and {z.shape}")
    if y.size < 8:
        raise TrackError(f"{name}: a profile needs at least 8 points, got {y.size}")
    bad = np.flatnonzero(~(np.isfinite(y) & np.isfinite(z)))
    if bad.size:
        raise TrackError(f"{name}: point {bad[0] + 1} is not finite (y = {y[bad[0]]}, z = {z[bad[0]]})")
    ext = float(y.max() - y.min())
    if ext > _EXTENT[1]:
        raise TrackError(f"{name}: the profile spans {ext:.4g} m laterally, a wheel or rail spans 0.05-0.2 m: "
                         f"mm read as m? (state the unit: units='mm', or the file's units.len.f)")
    if ext < _EXTENT[0]:
        raise TrackError(f"{name}: the profile spans only {ext * 1e3:.4g} mm laterally, a wheel or rail spans "
                         f"50-200 mm: m read as mm? (state the unit: units='m')")
    dy = np.diff(y)
    if np.all(dy < 0):
        y, z, lines = y[::-1], z[::-1], lines[::-1]
        dy = -dy[::-1]
    nonmono = np.flatnonzero(dy <= 0)
    if nonmono.size:
        i = int(nonmono[0]) + 1
        raise TrackError(f"{_where(name, lines, i, y, z)}: y does not increase (previous point y = "
                         f"{y[i - 1] * 1e3:.6g} mm); a profile must be a function z(y) (no overhang, no repeated point)")
    seg = np.hypot(np.diff(y), np.diff(z))
    gaps = np.flatnonzero(seg > max_gap)
    if gaps.size:
        i = int(gaps[0]) + 1
        raise TrackError(f"{_where(name, lines, i, y, z)}: a gap of {seg[i - 1] * 1e3:.4g} mm from the previous "
                         f"point (more than {max_gap * 1e3:.4g} mm): missing points?")
    # spikes: the polyline turns back (angle between segments > 120 deg) and the point stands off its chord
    ax, az = y[1:-1] - y[:-2], z[1:-1] - z[:-2]
    bx, bz = y[2:] - y[1:-1], z[2:] - z[1:-1]
    cosang = (ax * bx + az * bz) / (np.hypot(ax, az) * np.hypot(bx, bz))
    cx, cz = y[2:] - y[:-2], z[2:] - z[:-2]
    off = np.abs(ax * cz - az * cx) / np.maximum(np.hypot(cx, cz), 1e-300)
    spikes = np.flatnonzero((cosang < math.cos(math.radians(_SPIKE_TURN_DEG))) & (off > _SPIKE_OFFSET))
    if spikes.size:
        i = int(spikes[0]) + 1
        raise TrackError(f"{_where(name, lines, i, y, z)}: a spike ({off[i - 1] * 1e3:.3g} mm off the line of its "
                         f"neighbours, turning back by more than {_SPIKE_TURN_DEG:.0f} degrees): a bad measurement point")
    if kind == "wheel":
        i_top = int(np.argmax(z))           # flange tip: largest radius
        if not (y[i_top] < 0.0 < y[-1] and y[0] < 0.0):
            raise TrackError(f"{name}: a wheel profile must have its taping line (y = 0) inside it and its "
                             f"flange (largest z, at y = {y[i_top] * 1e3:.4g} mm) on the gauge side y < 0; "
                             f"mirrored (mirror_y=True) or z up (z_up=True)?")
        tread = float(np.interp(0.0, y, z))
        if z[i_top] - tread < 0.01:
            raise TrackError(f"{name}: no flange found (the largest z is only {(z[i_top] - tread) * 1e3:.3g} mm "
                             f"below the taping line): z up (z_up=True)?")
    elif kind == "rail":
        i_top = int(np.argmin(z))
        if i_top in (0, y.size - 1) or min(z[0], z[-1]) - z[i_top] < 0.005:
            raise TrackError(f"{name}: a rail profile's head must be its highest part (smallest z, z down); "
                             f"the smallest z is at the profile's end or the sides do not fall away: z up (z_up=True)?")
    return y, z


# ------------------------------------------------------------------ the profile objects
class Profile:
    """A checked wheel or rail profile ``z(y)`` in m (see the module docstring for the axes).

    Parameters
    ----------
    y, z : array_like
        The points (m, axes of the module docstring).
    name : str
        Where it came from (file name), for messages.
    lines : array_like, optional
        The file line of each point (for messages).
    smooth : float, optional
        Smoothing penalty (m^3), see :meth:`smoothed`.
    check : bool
        Run the checks (off only for synthetic test shapes such as a flangeless cylinder).
    linear : bool
        Interpolate linearly between the points instead of PCHIP (a polyline: cones, knife edges).

    Attributes
    ----------
    y, z : ndarray
        The points, ``y`` strictly increasing.
    """

    kind = "profile"

    def __init__(self, y, z, *, name: str = "profile", lines=None, smooth: float | None = None,
                 check: bool = True, linear: bool = False) -> None:
        y = np.asarray(y, dtype=float)
        z = np.asarray(z, dtype=float)
        if check:
            y, z = check_points(name, self.kind, y, z,
                                None if lines is None else np.asarray(lines, dtype=int))
        self.name = name
        self.y, self.z = y, z
        self.smoothing = None
        if smooth:
            self.y, self.z = self._smooth(float(smooth))
            self.smoothing = float(smooth)
        self.linear = bool(linear)
        if self.linear:                  # a polyline (cones, knife edges: exact checks)
            from scipy.interpolate import make_interp_spline

            self._pchip = make_interp_spline(self.y, self.z, k=1)
            self._pchip.extrapolate = False
        else:
            from scipy.interpolate import PchipInterpolator

            self._pchip = PchipInterpolator(self.y, self.z, extrapolate=False)
        self._d1 = self._pchip.derivative(1)

    # -- construction
    @classmethod
    def read(cls, path, *, units: str | None = None, z_up: bool | None = None, mirror_y: bool = False,
             smooth: float | None = None, **kw) -> "Profile":
        """Read and check a profile file (SIMPACK ``.prw``/``.prr``, MiniProf ``.whl``/``.ban``, table).

        See :func:`read_points` for ``units``, ``z_up`` and ``mirror_y``; ``smooth`` is the
        smoothing-spline penalty ``lam`` (m^3, see :meth:`smoothed`), default none (or the
        SIMPACK file's ``approx.smooth``).
        """
        y, z, lines, opts = read_points(path, units=units, z_up=z_up, mirror_y=mirror_y)
        if smooth is None:
            smooth = opts.get("_smooth")
        return cls(y, z, name=Path(path).name, lines=lines, smooth=smooth, **kw)

    @classmethod
    def from_points(cls, y: Sequence[float], z: Sequence[float], *, units: str, name: str = "points",
                    **kw) -> "Profile":
        """A profile from arrays ``y``, ``z`` (z down) in ``units`` (``"m"`` or ``"mm"``, stated)."""
        if units not in _UNITS:
            raise TrackError(f"{name}: units must be one of {', '.join(_UNITS)}, got {units!r}")
        f = _UNITS[units]
        return cls(np.asarray(y, dtype=float) * f, np.asarray(z, dtype=float) * f, name=name, **kw)

    def _smooth(self, lam: float) -> tuple[np.ndarray, np.ndarray]:
        if not (lam > 0 and math.isfinite(lam)):
            raise TrackError(f"{self.name}: the smoothing penalty must be a finite number > 0, got {lam!r}")
        from scipy.interpolate import make_smoothing_spline

        s = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(self.y), np.diff(self.z)))))
        ys = make_smoothing_spline(s, self.y, lam=lam)(s)
        zs = make_smoothing_spline(s, self.z, lam=lam)(s)
        bad = np.flatnonzero(np.diff(ys) <= 0)
        if bad.size:
            raise TrackError(f"{self.name}: smoothing with lam = {lam:.3g} m^3 makes the profile overhang near "
                             f"y = {ys[bad[0]] * 1e3:.4g} mm; use a smaller lam")
        return ys, zs

    def smoothed(self, lam: float) -> "Profile":
        """The profile smoothed by cubic smoothing splines of penalty ``lam`` (m^3) along its arc length.

        With ``s`` the arc length along the points, ``y_s(s)`` and ``z_s(s)`` each minimise
        ``sum (v_i - v_s(s_i))^2 + lam * integral v_s''(s)^2 ds``, re-sampled at the same ``s_i``
        (arc length, not ``y``, so that a steep gauge face or flange is smoothed across its
        surface, not along ``y``).  ``lam = 1e-11`` m^3 on points 0.1 mm apart removes over half of a
        10 um (rms) measurement noise and moves a clean S1002 profile by less than 2 um.
        """
        ys, zs = self._smooth(float(lam))
        out = type(self).__new__(type(self))
        Profile.__init__(out, ys, zs, name=self.name, check=False)
        out.smoothing = float(lam)
        return out

    # -- evaluation (m)
    @property
    def bounds(self) -> tuple[float, float]:
        """The lateral range ``(y_first, y_last)`` (m)."""
        return float(self.y[0]), float(self.y[-1])

    def _in(self, y, what: str) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        lo, hi = self.bounds
        if np.any((y < lo - 1e-12) | (y > hi + 1e-12)):
            bad = float(y[(y < lo) | (y > hi)].ravel()[0])
            raise TrackError(f"{self.name}: {what} at y = {bad * 1e3:.4g} mm, outside the profile "
                             f"[{lo * 1e3:.4g}, {hi * 1e3:.4g}] mm")
        return np.clip(y, lo, hi)

    def height(self, y) -> np.ndarray:
        """``z(y)`` (m, down) on the PCHIP surface."""
        return self._pchip(self._in(y, "height"))

    def slope(self, y) -> np.ndarray:
        """``dz/dy`` (-)."""
        return self._d1(self._in(y, "slope"))

    def curvature(self, y, window: float = 1.0e-3) -> np.ndarray:
        """Curvature ``z'' / (1 + z'^2)^(3/2)`` (1/m, > 0 where the surface is concave seen from +z).

        ``z''`` is the slope of a least-squares parabola through the points within ``window``
        (arc) of ``y``, so that the PCHIP's piecewise second derivative does not make it jump.
        """
        ys = np.atleast_1d(self._in(y, "curvature")).astype(float)
        out = np.empty_like(ys)
        for k, y0 in enumerate(ys):
            lo, hi = y0 - window, y0 + window
            yy = np.linspace(max(lo, self.y[0]), min(hi, self.y[-1]), 41)
            c = np.polyfit(yy - y0, self._pchip(yy), 2)
            zpp, zp = 2 * c[0], c[1]
            out[k] = zpp / (1 + zp * zp) ** 1.5
        return out if np.ndim(y) else float(out[0])

    def __repr__(self) -> str:
        lo, hi = self.bounds
        return f"{type(self).__name__}({self.name!r}, {self.y.size} points, y {lo * 1e3:.1f}..{hi * 1e3:.1f} mm)"


class WheelProfile(Profile):
    """A wheel profile: ``z`` is the radius in excess of the radius at ``z = 0``, origin at the taping line."""

    kind = "wheel"


class RailProfile(Profile):
    """A rail profile: ``z`` is the depth below the profile's origin (the head's top has the smallest ``z``)."""

    kind = "rail"

    def top(self) -> tuple[float, float]:
        """The highest point of the head ``(y, z)`` (m), on the PCHIP surface."""
        i = int(np.argmin(self.z))
        lo, hi = self.y[max(i - 2, 0)], self.y[min(i + 2, self.y.size - 1)]
        yy = np.linspace(lo, hi, 401)
        zz = self._pchip(yy)
        k = int(np.argmin(zz))
        return float(yy[k]), float(zz[k])

    def canted(self, cant: float) -> "RailProfile":
        """The profile inclined toward the track centre by ``cant`` (rad), about its origin.

        ``(y, z) -> (y cos c + z sin c, -y sin c + z cos c)``: the foot moves to the field side,
        the head's top toward the field side of the rail axis, as a rail on a 1:40 tie plate.
        Parts that overhang once inclined (a near-vertical lower gauge face) are dropped: the
        profile is kept from the top outward as long as ``y`` keeps increasing strictly; they
        can never be touched from above.
        """
        c, s = math.cos(cant), math.sin(cant)
        y, z = c * self.y + s * self.z, -s * self.y + c * self.z
        i = int(np.argmin(z))
        lo = i
        while lo > 0 and y[lo - 1] < y[lo]:
            lo -= 1
        hi = i
        while hi < y.size - 1 and y[hi + 1] > y[hi]:
            hi += 1
        return RailProfile(y[lo:hi + 1], z[lo:hi + 1], name=f"{self.name} canted {cant:.5g} rad", check=False)
