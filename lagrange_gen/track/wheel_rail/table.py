r"""Contact tables over the lateral displacement, their splines, and EN 15302's equivalent conicity.

A :class:`ContactTable` solves the rigid contact (:class:`~.geometry.ContactGeometry`) at every
``y`` of ``-y_max..y_max`` (step ``step``) in one vectorised pass, then finds the **jumps** of the
contact point: where the main contact of either wheel moves by more than 1 mm on the wheel between
two neighbouring samples (the rigid two-point contact: tread and flange, or two tread points), it
bisects in ``y`` (all jumps at once, 22 halvings: 1e-11 m) to the jump's position ``y*`` and keeps the values
1e-9 m before and after it.  Each quantity is then interpolated between jumps by the modified
Akima spline (``scipy.interpolate.Akima1DInterpolator(method="makima")``: C1, local, without the
overshoot of a cubic spline at kinks), one spline per segment: continuous where the geometry is,
with the jumps kept exactly, never smoothed over.

Equivalent conicity (EN 15302, harmonic linearisation of the rolling-radius difference): for a
lateral motion ``y = A sin(theta)``, the first harmonic of ``Delta r(A sin theta)`` is matched by a
linear cone pair, ``Delta r = 2 lambda_e y``:

.. math::
    \lambda_e(A) = \frac{1}{2\pi A}\int_0^{2\pi} \Delta r(A\sin\theta)\,\sin\theta\,d\theta
                 = \frac{1}{\pi A}\int_{-\pi/2}^{\pi/2} \Delta r(A\sin\theta)\,\sin\theta\,d\theta .

The integral is taken by Gauss-Legendre quadrature (64 nodes) on each piece of ``theta`` between
the jumps of ``Delta r`` (``theta* = asin(y*/A)``), so a jump costs no accuracy; a linear
``Delta r = 2 lambda y`` gives ``lambda`` to rounding.  Choices (``docs/wheel_rail.md``): the
``Delta r`` used is the one of the rigid contact with the roll solved (it includes the roll's
effect on the contact positions); only its odd part contributes (the ``sin`` harmonic); the
amplitude is that of the wheelset centre; EN 15302's usual reference amplitude is 3 mm.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from lagrange_gen.track._validation import TrackError

__all__ = ["ContactTable", "QUANTITIES"]

#: tabulated quantities: name -> (side, field) of the geometry's arrays, or a derived one
QUANTITIES = ("roll", "z", "delta_r", "r_right", "r_left", "angle_right", "angle_left",
              "tan_right", "tan_left", "wheel_y_right", "wheel_y_left", "rail_y_right", "rail_y_left",
              "rise_right", "rise_left")
_JUMP = 1.0e-3


def _flatten(a: dict) -> dict[str, np.ndarray]:
    R, L = a["right"]["main"], a["left"]["main"]
    return {"roll": a["roll"], "z": a["z"], "delta_r": R["rolling_radius"] - L["rolling_radius"],
            "r_right": R["rolling_radius"], "r_left": L["rolling_radius"],
            "angle_right": R["contact_angle"], "angle_left": L["contact_angle"],
            "tan_right": np.tan(R["contact_angle"]), "tan_left": np.tan(L["contact_angle"]),
            "wheel_y_right": R["wheel_y"], "wheel_y_left": L["wheel_y"],
            "rail_y_right": R["rail_y"], "rail_y_left": L["rail_y"],
            # height of the wheel's nominal-circle axle point above its rail (continuous at the jumps)
            "rise_right": R["rolling_radius"] - R["track_z"] - R["wheel_y"] * a["roll"],
            "rise_left": L["rolling_radius"] - L["track_z"] + L["wheel_y"] * a["roll"]}


class ContactTable:
    """The rigid contact of a :class:`~.geometry.ContactGeometry` tabulated over ``y``, with splines.

    Parameters
    ----------
    geometry : ContactGeometry
    y_max : float
        Half range (m): the table covers ``-y_max..y_max``.
    step : float
        Sampling step (m).

    Attributes
    ----------
    y : ndarray
        The samples (m).
    values : dict
        ``{quantity: ndarray}`` at the samples (see :data:`QUANTITIES`; angles in rad, lengths m).
    second : dict
        ``{"right"|"left": {field: ndarray}}``: the second contact point where there is one (NaN elsewhere).
    jumps : ndarray
        Positions ``y*`` (m) where a main contact point jumps.
    """

    def __init__(self, geometry, y_max: float = 0.015, step: float = 5.0e-5) -> None:
        for k, v, lo, hi in (("y_max", y_max, 1e-4, 0.05), ("step", step, 1e-6, 1e-3)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                raise TrackError(f"ContactTable: {k} = {v!r} m is out of range [{lo}, {hi}] m")
        n = int(round(y_max / step))
        if n < 2:
            raise TrackError(f"ContactTable: y_max = {y_max} m and step = {step} m give fewer than 5 samples")
        self.geometry = geometry
        self.y = np.linspace(-n * step, n * step, 2 * n + 1)
        self.y_max = float(self.y[-1])
        # the left wheel and rail are the mirrors of the right ones: solve y >= 0, mirror the rest
        a = geometry._arrays(self.y[n:])
        self._pos = a
        half = _flatten(a)
        self.values = {q: _mirror(q, half, n) for q in QUANTITIES}
        self.second = {}
        for s, o in (("right", "left"), ("left", "right")):
            self.second[s] = {k: np.concatenate([a[o]["second"][k][:0:-1] * (-1 if k == "track_y" else 1),
                                                 a[s]["second"][k]]) for k in a[s]["second"]}
        self._find_jumps()
        self._build_splines()

    # ------------------------------------------------------------------ jumps
    def _find_jumps(self) -> None:
        v = self.values
        n = (self.y.size - 1) // 2
        yp = self.y[n:]
        wr, wl = v["wheel_y_right"][n:], v["wheel_y_left"][n:]
        moved = np.maximum(np.abs(np.diff(wr)), np.abs(np.diff(wl)))
        idx = np.flatnonzero(moved > _JUMP)
        a, b = yp[idx].copy(), yp[idx + 1].copy()
        if idx.size:
            ref_r, ref_l = wr[idx], wl[idx]
            pa, pb = v["roll"][n:][idx], v["roll"][n:][idx + 1]
            for _ in range(22):
                mid = 0.5 * (a + b)
                _, ur, ul = self.geometry._main_wheel_y(mid, 0.5 * (pa + pb))
                same = (np.abs(ur - ref_r) < _JUMP) & (np.abs(ul - ref_l) < _JUMP)
                a, b = np.where(same, mid, a), np.where(same, b, mid)
            # the limits on either side, taken 1e-9 m away from the bracket (where the two minima are
            # equal within rounding, which one is the main point is not reproducible)
            lv, rv = _flatten(self.geometry._arrays(a - 1e-9)), _flatten(self.geometry._arrays(b + 1e-9))
            # extra samples approaching each jump (the geometry changes fast next to one)
            step = float(yp[1] - yp[0])
            offs = step * 0.5 ** np.arange(1, 7)
            ex = np.concatenate([(a[:, None] - offs[None, :]).ravel(), (b[:, None] + offs[None, :]).ravel()])
            lo_i = np.concatenate([np.repeat(yp[idx], offs.size), np.repeat(yp[idx], offs.size)])
            hi_i = np.concatenate([np.repeat(yp[idx + 1], offs.size), np.repeat(yp[idx + 1], offs.size)])
            ex = ex[(ex > lo_i) & (ex < hi_i)]
            ev = _flatten(self.geometry._arrays(ex))
            self._extra_y = np.concatenate([-ex, ex])
            self._extra = {q: np.concatenate([_sign(q) * _swap(q, ev), ev[q]]) for q in QUANTITIES}
            # mirrored jumps at -y*: the value before (toward -y) is the mirror of the one after +y*
            order = np.argsort(-a)
            js = np.concatenate([-0.5 * (a + b)[order], 0.5 * (a + b)])
            self._left_vals = {q: np.concatenate([_sign(q) * _swap(q, rv)[order], lv[q]]) for q in QUANTITIES}
            self._right_vals = {q: np.concatenate([_sign(q) * _swap(q, lv)[order], rv[q]]) for q in QUANTITIES}
        else:
            js = np.zeros(0)
            self._extra_y, self._extra = np.zeros(0), {q: np.zeros(0) for q in QUANTITIES}
        self.jumps = js

    def _build_splines(self) -> None:
        from scipy.interpolate import Akima1DInterpolator

        self._breaks = np.concatenate(([self.y[0]], self.jumps, [self.y[-1]]))
        self._splines: dict[str, list] = {q: [] for q in QUANTITIES}
        nseg = self._breaks.size - 1
        for k in range(nseg):
            lo, hi = self._breaks[k], self._breaks[k + 1]
            su = (self.y > lo) & (self.y < hi) if k > 0 else (self.y >= lo) & (self.y < hi)
            if k == nseg - 1:
                su |= self.y == hi
            se = (self._extra_y > lo) & (self._extra_y < hi)
            yy = np.concatenate([self.y[su], self._extra_y[se]])
            if k > 0:
                yy = np.append(yy, lo)
            if k < nseg - 1:
                yy = np.append(yy, hi)
            order = np.argsort(yy, kind="stable")
            for q in QUANTITIES:
                vv = np.concatenate([self.values[q][su], self._extra[q][se]])
                if k > 0:
                    vv = np.append(vv, self._right_vals[q][k - 1])
                if k < nseg - 1:
                    vv = np.append(vv, self._left_vals[q][k])
                yk, vk = _dedupe(yy[order], vv[order])
                f = Akima1DInterpolator(yk, vk, method="makima") if yk.size >= 3 else _Linear(yk, vk)
                self._splines[q].append(f)

    # ------------------------------------------------------------------ evaluation
    def __call__(self, quantity: str, y, derivative: int = 0) -> Any:
        """A tabulated quantity (or its ``derivative``-th derivative in y) at ``y`` (m).

        At a jump ``y*`` itself the value after the jump (toward +y) is returned.

        Raises
        ------
        TrackError
            For an unknown quantity, or ``y`` beyond the table.
        """
        if quantity not in self._splines:
            raise TrackError(f"ContactTable: unknown quantity {quantity!r}; tabulated: {', '.join(QUANTITIES)}")
        ya = np.asarray(y, dtype=float)
        if not np.all(np.isfinite(ya)):
            raise TrackError("ContactTable: y must be finite (m)")
        if np.any(np.abs(ya) > self.y_max + 1e-12):
            bad = float(ya.ravel()[np.argmax(np.abs(ya.ravel()))])
            raise TrackError(f"ContactTable: y = {bad * 1e3:.4g} mm is beyond the table (+-{self.y_max * 1e3:.4g} mm); "
                             f"build a wider one (geometry.table(y_max=...))")
        flat = np.atleast_1d(ya).ravel()
        seg = np.clip(np.searchsorted(self._breaks, flat, side="right") - 1, 0, len(self._breaks) - 2)
        out = np.empty_like(flat)
        for k in np.unique(seg):
            sel = seg == k
            f = self._splines[quantity][k]
            out[sel] = f(flat[sel], nu=derivative) if derivative else f(flat[sel])
        return out.reshape(ya.shape) if ya.ndim else float(out[0])

    def segments(self) -> list[tuple[float, float]]:
        """The ``(y_start, y_end)`` intervals between jumps (m)."""
        b = self._breaks
        return [(float(b[k]), float(b[k + 1])) for k in range(b.size - 1)]

    def flange_contact_onset(self, min_angle: float = math.radians(15.0)) -> float:
        """The smallest ``y > 0`` (m) at which the right wheel's contact angle reaches ``min_angle``.

        At a jump (two-point contact: the flange root starts touching) it is the jump's position.
        """
        yy = np.linspace(0.0, self.y_max, 20001)
        ang = self("angle_right", yy)
        k = np.flatnonzero(ang >= min_angle)
        if k.size == 0:
            raise TrackError(f"no flange contact within the table (+-{self.y_max * 1e3:.3g} mm): the right contact "
                             f"angle stays below {math.degrees(min_angle):.3g} degrees")
        i = int(k[0])
        near = self.jumps[(self.jumps > yy[max(i - 1, 0)] - 1e-12) & (self.jumps <= yy[i] + 1e-12)]
        return float(near[0]) if near.size else float(yy[i])

    # ------------------------------------------------------------------ conicity
    def equivalent_conicity(self, amplitude) -> Any:
        """EN 15302 equivalent conicity ``lambda_e(A)`` by harmonic linearisation (module docstring).

        ``amplitude`` (m) may be a scalar or an array (the curve over amplitude).
        """
        amp = np.asarray(amplitude, dtype=float)
        flat = np.atleast_1d(amp).ravel()
        if not np.all(np.isfinite(flat)) or np.any(flat <= 0):
            raise TrackError(f"equivalent_conicity: the amplitude must be > 0 (m), got {amplitude!r}")
        if np.any(flat > self.y_max + 1e-12):
            raise TrackError(f"equivalent_conicity: amplitude {float(flat.max()) * 1e3:.4g} mm is beyond the table "
                             f"(+-{self.y_max * 1e3:.4g} mm); build a wider one")
        x, w = np.polynomial.legendre.leggauss(64)
        out = np.empty_like(flat)
        for k, A in enumerate(flat):
            cuts = [math.asin(j / A) for j in self.jumps if abs(j) < A]
            th = np.array([-math.pi / 2] + sorted(cuts) + [math.pi / 2])
            total = 0.0
            for t0, t1 in zip(th[:-1], th[1:]):
                if t1 - t0 <= 0:
                    continue
                t = 0.5 * (t1 - t0) * x + 0.5 * (t1 + t0)
                yy = np.clip(A * np.sin(t), -self.y_max, self.y_max)
                total += 0.5 * (t1 - t0) * float(np.sum(w * self("delta_r", yy) * np.sin(t)))
            out[k] = total / (math.pi * A)
        return out.reshape(amp.shape) if amp.ndim else float(out[0])


_ODD = {"roll", "delta_r"}
_PAIRS = {"r_right": "r_left", "angle_right": "angle_left", "tan_right": "tan_left",
          "wheel_y_right": "wheel_y_left", "rail_y_right": "rail_y_left", "rise_right": "rise_left"}
_PAIRS.update({v: k for k, v in _PAIRS.items()})


def _sign(q: str) -> float:
    return -1.0 if q in _ODD else 1.0


def _swap(q: str, vals: dict) -> np.ndarray:
    """The values at -y of quantity ``q`` from those at +y, before the sign: right and left swap."""
    return vals[_PAIRS.get(q, q)]


def _mirror(q: str, half: dict, n: int) -> np.ndarray:
    """``q`` over the whole table from its values at y >= 0 (index n is y = 0)."""
    neg = _sign(q) * _swap(q, half)[:0:-1]
    return np.concatenate([neg, half[q]])


class _Linear:
    """Linear interpolation with the spline call signature (segments of fewer than 3 points)."""

    def __init__(self, y, v):
        self.y, self.v = y, v

    def __call__(self, x, nu: int = 0):
        if self.y.size == 1:
            return np.full_like(np.asarray(x, dtype=float), self.v[0]) if nu == 0 else np.zeros_like(x)
        if nu == 0:
            return np.interp(x, self.y, self.v)
        if nu == 1:
            return np.full_like(np.asarray(x, dtype=float), (self.v[-1] - self.v[0]) / (self.y[-1] - self.y[0]))
        return np.zeros_like(np.asarray(x, dtype=float))


def _dedupe(y: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop samples closer than 1e-9 m to the previous one (a jump end on a sample)."""
    keep = np.concatenate(([True], np.diff(y) > 1e-9))
    return y[keep], v[keep]
