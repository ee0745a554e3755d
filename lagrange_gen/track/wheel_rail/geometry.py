r"""Rigid contact geometry of a wheelset on two rails, from wheel and rail profiles.

Track axes: ``Y`` lateral, positive toward the **right** rail; ``Z`` vertical, positive **down**;
the rails' origins at ``Z = 0``.  The right rail's profile is placed so that its gauge point (the
point of its gauge face ``gauge_height`` below its top) lies at ``Y = gauge/2``; the left rail is
its mirror.  The wheelset, displaced ``y`` toward the right rail and rolled ``phi`` (right side
up), carries the right wheel's taping line at ``flange_back/2 + taping_offset`` from its centre;
a point of the right wheel's profile ``(u, z_w(u))`` (lateral, radius excess) lies at

.. math::
    Y = y + (d + u)\cos\phi + (r_0 + z_w)\sin\phi, \qquad
    Z = Z_c - (d + u)\sin\phi + (r_0 + z_w)\cos\phi

(``d`` the taping-line offset, ``r_0`` the wheel radius, ``Z_c`` the axle's height).  The left
side is the same with ``y -> -y``, ``phi -> -phi`` in its mirrored axes.  Without yaw the contact
lies in the vertical plane of the axle, where the wheel's section *is* its profile.

Method (``solve``):

1. Both profiles are sampled as polylines (every ``resolution``, 0.1 mm, and at their own points).  For a given ``y, phi`` the
   vertical gap ``g = Z_rail(Y) - Z_wheel`` is evaluated at every wheel vertex (rail interpolated)
   and at every rail vertex (wheel interpolated); its minimum is then exact for the polylines
   (the vertical gap of two polylines is smallest at a vertex of one of them) and within
   ``h^2 kappa / 8 ~ 1e-9`` m of the smooth surfaces.  The wheel touches its rail when
   ``Z_c = min g``.
2. The roll is the root of ``F(phi) = m_R(y, phi) - m_L(-y, -phi)`` (both wheels touch at one
   ``Z_c``): safeguarded Newton on all ``y`` at once, the derivative from the envelope theorem
   (at the contact, ``dm/dphi = s_t dY/dphi - dZ/dphi``, ``s_t`` the common tangent's slope),
   bisection whenever Newton leaves the bracket; ``|F| < 1e-12`` m.  Three more Newton steps
   then use the gaps of the smooth surfaces at the refined points (step 3).
3. Each contact point is refined on the smooth (PCHIP) surfaces: the root of ``dg/du`` within four
   samples of the polyline minimum, by the Illinois variant of regula falsi (14 steps).  The rolling radius is ``r_0 + z_w(u)``, the
   contact angle ``atan(-z_w'(u)) + phi`` (right; ``- phi`` left), the angle of the common tangent,
   positive when the surface falls toward the track centre (the flange: ~ 70 degrees).
4. A second local minimum of the gap more than 3 mm away on the wheel whose gap is below
   ``multi_point_gap`` (10 um) is a second contact point (tread and flange).  Rigid profiles touch
   at two points only at isolated ``y`` (where the contact jumps); the tolerance stands for the
   elastic approach that makes real two-point contact last.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from lagrange_gen.track._validation import TrackError
from lagrange_gen.track.wheel_rail.profiles_io import RailProfile, WheelProfile

__all__ = ["ContactGeometry", "ContactState", "SideContact", "ContactPoint", "parse_cant"]

_SEPARATION = 3.0e-3       # two local gap minima this far apart on the wheel are distinct contacts
_ROLL_BRACKET = 0.08       # rad: the roll is sought in [-0.08, 0.08]


def parse_cant(cant: Any) -> float:
    """A rail inclination in rad from a number (rad) or a ratio string ``"1:40"``."""
    if isinstance(cant, str):
        try:
            a, b = cant.split(":")
            return math.atan(float(a) / float(b))
        except (ValueError, ZeroDivisionError):
            raise TrackError(f"cant: give radians or a ratio such as '1:40', got {cant!r}") from None
    try:
        c = float(cant)
    except (TypeError, ValueError):
        raise TrackError(f"cant: give radians or a ratio such as '1:40', got {cant!r}") from None
    if not (math.isfinite(c) and abs(c) < 0.2):
        raise TrackError(f"cant: {c!r} rad is not a rail inclination (|cant| < 0.2 rad; 1:40 = 0.025)")
    return c


@dataclass(frozen=True)
class ContactPoint:
    """One contact point of one side.

    Attributes
    ----------
    wheel_y, rail_y : float
        Lateral position of the point in the wheel's and the rail's profile coordinates (m).
    rolling_radius : float
        Distance of the point from the axle (m).
    contact_angle : float
        Angle of the common tangent (rad), positive when it falls toward the track centre.
    gap : float
        Vertical gap at the point (m): 0 at the main point, up to ``multi_point_gap`` at a second one.
    track_y, track_z : float
        Position in the track axes (m; for the left side ``track_y < 0``).
    """

    wheel_y: float
    rail_y: float
    rolling_radius: float
    contact_angle: float
    gap: float
    track_y: float
    track_z: float


@dataclass(frozen=True)
class SideContact:
    """The contact of one wheel: its main point's fields, and ``points`` (every point, by wheel_y)."""

    rolling_radius: float
    contact_angle: float
    wheel_y: float
    rail_y: float
    points: tuple


@dataclass(frozen=True)
class ContactState:
    """The rigid contact at one lateral displacement ``y`` (m, toward the right rail).

    Attributes
    ----------
    y, roll : float
        Lateral displacement (m) and roll (rad, > 0 when the right side rises).
    z : float
        Height of the axle centre in the track axes (m, Z down: about ``-wheel_radius``).
    right, left : SideContact
    """

    y: float
    roll: float
    z: float
    right: SideContact
    left: SideContact

    @property
    def delta_r(self) -> float:
        """Rolling radius right minus left (m)."""
        return self.right.rolling_radius - self.left.rolling_radius


class ContactGeometry:
    """Wheelset-on-track rigid contact from a wheel and a rail profile.

    Parameters
    ----------
    wheel : WheelProfile
        The (right) wheel; the left is its mirror.
    rail : RailProfile
        The (right) rail; the left is its mirror.
    gauge : float
        Track gauge (m) between the gauge points of the two rails.
    gauge_height : float
        Depth of the gauge point below the rail's top (m).
    flange_back : float
        Distance between the backs of the two flanges (m).
    wheel_radius : float
        Radius at the wheel profile's ``z = 0`` (m).
    cant : float or str
        Rail inclination toward the track centre added to the rail profile (rad or ``"1:40"``);
        0 for a profile already canted.
    taping_offset : float
        Distance of the wheel profile's origin (taping line) from the back of the flange (m).
    resolution : float
        Sampling step of the polylines (m).
    multi_point_gap : float
        Largest gap (m) at which a second local minimum counts as a contact point.

    Raises
    ------
    TrackError
        On arguments out of range, a rail that does not reach ``gauge_height`` below its top, a
        wheel that never touches the rail, or flanges that overlap the rails.
    """

    def __init__(self, wheel: WheelProfile, rail: RailProfile, gauge: float = 1.435,
                 gauge_height: float = 0.014, flange_back: float = 1.360, wheel_radius: float = 0.46,
                 cant: Any = 0.0, *, taping_offset: float = 0.070, resolution: float = 1.0e-4,
                 multi_point_gap: float = 1.0e-5) -> None:
        if not isinstance(wheel, WheelProfile):
            raise TrackError(f"ContactGeometry: wheel must be a WheelProfile (track.WheelProfile.read), got {type(wheel).__name__}")
        if not isinstance(rail, RailProfile):
            raise TrackError(f"ContactGeometry: rail must be a RailProfile (track.RailProfile.read), got {type(rail).__name__}")
        vals = {}
        for k, v, lo, hi in (("gauge", gauge, 0.5, 2.0), ("gauge_height", gauge_height, 0.0, 0.05),
                             ("flange_back", flange_back, 0.3, 2.0), ("wheel_radius", wheel_radius, 0.1, 1.5),
                             ("taping_offset", taping_offset, 0.0, 0.2), ("resolution", resolution, 1e-6, 1e-3),
                             ("multi_point_gap", multi_point_gap, 0.0, 1e-3)):
            try:
                f = float(v)
            except (TypeError, ValueError):
                raise TrackError(f"ContactGeometry: {k} must be a number (m), got {v!r}") from None
            if not (math.isfinite(f) and lo <= f <= hi):
                raise TrackError(f"ContactGeometry: {k} = {f!r} m is out of range [{lo}, {hi}] m (SI: metres)")
            vals[k] = f
        self.gauge, self.gauge_height = vals["gauge"], vals["gauge_height"]
        self.flange_back, self.wheel_radius = vals["flange_back"], vals["wheel_radius"]
        self.taping_offset, self.resolution = vals["taping_offset"], vals["resolution"]
        self.multi_point_gap = vals["multi_point_gap"]
        self.cant = parse_cant(cant)
        self.wheel = wheel
        self.rail = rail.canted(self.cant) if self.cant else rail
        self.d = self.flange_back / 2 + self.taping_offset
        self._place_rail()
        self._sample()
        self._check_set_up()

    # ------------------------------------------------------------------ set-up
    def _place_rail(self) -> None:
        rail = self.rail
        y_top, z_top = rail.top()
        yy = np.linspace(rail.y[0], y_top, 200001)
        zz = rail._pchip(yy)
        deep = np.flatnonzero(zz >= z_top + self.gauge_height)
        if deep.size == 0:
            raise TrackError(f"{rail.name}: the rail's gauge face does not reach gauge_height = "
                             f"{self.gauge_height * 1e3:.4g} mm below its top (it reaches "
                             f"{(zz.max() - z_top) * 1e3:.4g} mm): profile cut short or wrong units?")
        k = int(deep[-1])
        z0, z1 = zz[k], zz[k + 1]
        frac = (z_top + self.gauge_height - z0) / (z1 - z0) if z1 != z0 else 0.0
        self.rail_gauge_y = float(yy[k] + frac * (yy[k + 1] - yy[k]))
        self.rail_top = (y_top, z_top)
        self.rail_offset = self.gauge / 2 - self.rail_gauge_y   # track Y of the rail profile's origin

    def _sample(self) -> None:
        h = self.resolution
        w = self.wheel
        uw = np.union1d(np.arange(w.y[0], w.y[-1], h), w.y)    # the points themselves are vertices too
        sl = w._d1(uw)
        ok = np.flatnonzero(np.abs(sl) <= 10.0)          # drop near-vertical ends (flange back)
        if ok.size < 10:
            raise TrackError(f"{w.name}: the wheel profile is nearly vertical everywhere")
        uw = uw[ok[0]:ok[-1] + 1]
        self._u = uw
        self._zw = w._pchip(uw)
        self._zw1 = w._d1(uw)
        r = self.rail
        yr = np.union1d(np.arange(r.y[0], r.y[-1], h), r.y)
        self._yr = yr
        self._zr = r._pchip(yr)
        self._YR = self.rail_offset + yr

    def _check_set_up(self) -> None:
        Y_top = self.rail_offset + self.rail_top[0]
        lo, hi = self.d + self._u[0], self.d + self._u[-1]
        if not lo < Y_top < hi:
            raise TrackError(f"the wheel never touches the rail: with gauge = {self.gauge} m and flange_back = "
                             f"{self.flange_back} m the right rail's top is at {Y_top * 1e3:.1f} mm from the track "
                             f"centre but the wheel spans {lo * 1e3:.1f} to {hi * 1e3:.1f} mm (check gauge, "
                             f"flange_back, taping_offset and the profiles' units)")
        # flangeway clearance: the flange face at gauge_height below the taping line against the gauge point
        z0 = float(np.interp(0.0, self._u, self._zw))
        flank = np.flatnonzero((self._u < 0) & (self._zw - z0 >= self.gauge_height))
        if flank.size and abs(self._zw1[int(flank[-1])]) > 1.0:      # a flange face (steeper than 45 deg)
            k = int(flank[-1])
            u0, u1, a, b = self._u[k], self._u[k + 1], self._zw[k] - z0, self._zw[k + 1] - z0
            uf = u0 + (self.gauge_height - a) / (b - a) * (u1 - u0) if b != a else u0
            self.flangeway_clearance = self.gauge / 2 - (self.d + uf)
            if self.flangeway_clearance <= 0:
                raise TrackError(f"flange_back = {self.flange_back} m: the flanges' faces are "
                                 f"{2 * (self.d + uf) * 1e3:.1f} mm apart {self.gauge_height * 1e3:.0f} mm below "
                                 f"the taping line, more than the gauge {self.gauge * 1e3:.1f} mm: the flanges "
                                 f"would overlap the rails (clearance {self.flangeway_clearance * 1e3:.2f} mm per side)")
        else:
            self.flangeway_clearance = float("nan")

    # ------------------------------------------------------------------ one side, vectorised
    def _side(self, y: np.ndarray, phi: np.ndarray) -> dict:
        """Gap minimum and contact of the right side at ``y, phi`` (arrays); left: ``(-y, -phi)``."""
        c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
        yc = y[:, None]
        A = self.d + self._u[None, :]
        R = self.wheel_radius + self._zw[None, :]
        Y = yc + c * A + s * R
        Zw = -s * A + c * R
        G1 = np.interp(Y, self._YR, self._zr, left=np.inf, right=np.inf) - Zw
        # rail vertices: the wheel point above each (fixed point on u; contraction ~ |s z_w'|)
        YR = self._YR[None, :]
        u = (YR - yc - s * self.wheel_radius) / c - self.d
        for _ in range(3):
            zw = np.interp(u, self._u, self._zw)
            u = (YR - yc - s * (self.wheel_radius + zw)) / c - self.d
        zw = np.interp(u, self._u, self._zw)
        G2 = self._zr[None, :] - (-s * (self.d + u) + c * (self.wheel_radius + zw))
        G2 = np.where((u < self._u[0]) | (u > self._u[-1]), np.inf, G2)
        i1 = np.argmin(G1, axis=1)
        i2 = np.argmin(G2, axis=1)
        rows = np.arange(y.size)
        m1, m2 = G1[rows, i1], G2[rows, i2]
        use2 = m2 < m1
        m = np.where(use2, m2, m1)
        uc = np.where(use2, u[rows, i2], self._u[i1])
        return {"m": m, "u": uc, "G1": G1}

    def _dm_dphi(self, y: np.ndarray, phi: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Envelope derivative of the gap minimum with respect to the roll, at the contact ``u``."""
        c, s = np.cos(phi), np.sin(phi)
        zw = np.interp(u, self._u, self._zw)
        z1 = np.interp(u, self._u, self._zw1)
        A, R = self.d + u, self.wheel_radius + zw
        st = (-s + c * z1) / (c + s * z1)          # slope dZ/dY of the wheel surface at the contact
        return st * (-s * A + c * R) + (c * A + s * R)

    def _refine(self, y: np.ndarray, phi: np.ndarray, u0: np.ndarray) -> np.ndarray:
        """The root of dg/du on the smooth surfaces within four samples of ``u0`` (Illinois regula falsi)."""
        c, s = np.cos(phi), np.sin(phi)
        w, r = self.wheel, self.rail

        def dg(u):
            z1 = w._d1(u)
            zw = w._pchip(u)
            Y = y + c * (self.d + u) + s * (self.wheel_radius + zw)
            zr1 = r._d1(np.clip(Y - self.rail_offset, r.y[0], r.y[-1]))
            return zr1 * (c + s * z1) - (-s + c * z1)

        h = 4 * self.resolution
        lo = np.clip(u0 - h, w.y[0], w.y[-1])
        hi = np.clip(u0 + h, w.y[0], w.y[-1])
        glo, ghi = dg(lo), dg(hi)
        ok = (glo < 0) & (ghi > 0) & np.isfinite(glo) & np.isfinite(ghi)
        # Illinois (modified regula falsi) on the bracket: superlinear, never leaves it
        a, fa = lo.copy(), np.where(ok, glo, -1.0)
        b, fb = hi.copy(), np.where(ok, ghi, 1.0)
        for _ in range(14):
            with np.errstate(divide="ignore", invalid="ignore"):
                x = b - fb * (b - a) / (fb - fa)
            x = np.where(np.isfinite(x) & (x >= np.minimum(a, b)) & (x <= np.maximum(a, b)), x, 0.5 * (a + b))
            fx = dg(x)
            fx = np.where(np.isfinite(fx), fx, 0.0)
            flip = fx * fb < 0
            a, fa = np.where(flip, b, a), np.where(flip, fb, 0.5 * fa)
            b, fb = x, fx
        return np.where(ok, b, u0)

    def _point(self, y, phi, u, zc) -> dict:
        """Fields of the contact point ``u`` of the right side (mirrored for the left)."""
        c, s = np.cos(phi), np.sin(phi)
        w, r = self.wheel, self.rail
        zw, z1 = w._pchip(u), w._d1(u)
        A, R = self.d + u, self.wheel_radius + zw
        Y = y + c * A + s * R
        Z = zc - s * A + c * R
        ry = Y - self.rail_offset
        zr = r._pchip(np.clip(ry, r.y[0], r.y[-1]))
        return {"wheel_y": u, "rail_y": ry, "rolling_radius": R, "contact_angle": np.arctan(-z1) + phi,
                "gap": zr - Z, "track_y": Y, "track_z": Z}

    def _gap_at(self, y, phi, u) -> np.ndarray:
        """The vertical gap between the smooth surfaces at the wheel point ``u`` (relative to ``Z_c = 0``)."""
        c, s = np.cos(phi), np.sin(phi)
        A, R = self.d + u, self.wheel_radius + self.wheel._pchip(u)
        ry = y + c * A + s * R - self.rail_offset
        zr = self.rail._pchip(np.clip(ry, self.rail.y[0], self.rail.y[-1]))
        return zr - (-s * A + c * R)

    def _candidates(self, y, phi, start: tuple | None = None) -> tuple:
        """Main and second contact of the right side at ``y, phi``: ``(u1, g1, u2, g2, start)``, refined.

        Candidates: the polyline's global minimum and its best other local minimum more than 3 mm
        away on the wheel; both are refined on the smooth surfaces and the one with the smaller
        smooth gap is the main point (so that the choice near a jump does not hang on the
        polylines).  ``start`` (the last element returned) restarts the refinement from earlier
        candidates instead of searching the polylines again (for small changes of ``phi``).
        """
        if start is None:
            d = self._side(y, phi)
            ua0 = d["u"]
            G1 = d["G1"]
            loc = np.zeros_like(G1, dtype=bool)
            loc[:, 1:-1] = (G1[:, 1:-1] <= G1[:, :-2]) & (G1[:, 1:-1] < G1[:, 2:])
            loc &= np.abs(self._u[None, :] - ua0[:, None]) > _SEPARATION
            cand = np.where(loc, G1, np.inf)
            k = np.argmin(cand, axis=1)
            has = np.isfinite(cand[np.arange(y.size), k])
            ub0 = self._u[k]
        else:
            ua0, ub0, has = start
        ua, ga = self._refined(y, phi, ua0)
        ub, gb = self._refined(y, phi, ub0)
        gb = np.where(has, gb, np.inf)
        swap = gb < ga
        return (np.where(swap, ub, ua), np.where(swap, gb, ga), np.where(swap, ua, ub), np.where(swap, ga, gb),
                (ua, ub, has))

    def _refined(self, y, phi, u0) -> tuple[np.ndarray, np.ndarray]:
        """The refined point and its gap, or the polyline point where that gap is smaller (a kink)."""
        u = self._refine(y, phi, u0)
        g, g0 = self._gap_at(y, phi, u), self._gap_at(y, phi, u0)
        better = g0 < g
        return np.where(better, u0, u), np.where(better, g0, g)

    def _contacts(self, y, phi, zc, side: str, ys, start: tuple | None = None) -> dict:
        """Main and second contact of one side at the solved roll (arrays)."""
        u1, g1, u2, g2, _ = self._candidates(y, phi, start)
        main = self._point(y, phi, u1, zc)
        self._check_edge(u1, main["rail_y"], side, ys)
        has2 = (g2 - g1) <= self.multi_point_gap
        second = self._point(y, phi, np.where(has2, u2, u1), zc)
        for key in second:
            second[key] = np.where(has2, second[key], np.nan)
        return {"main": main, "second": second}

    def _check_edge(self, u, ry, side: str, ys) -> None:
        h = 2 * self.resolution
        bad = (u <= self._u[0] + h) | (u >= self._u[-1] - h)
        badr = (ry <= self._yr[0] + h) | (ry >= self._yr[-1] - h)
        if np.any(bad | badr):
            i = int(np.flatnonzero(bad | badr)[0])
            where = "its wheel profile (flange climbed: derailment, or the wheel off the rail)" if bad[i] \
                else "the rail profile"
            raise TrackError(f"at y = {float(ys[i]) * 1e3:.3f} mm the {side} wheel meets the rail at the edge of "
                             f"{where}: no contact on the profiles there (check gauge = {self.gauge} m, "
                             f"flange_back = {self.flange_back} m, the profiles' units, or reduce y)")

    # ------------------------------------------------------------------ the solver
    def _roll(self, y: np.ndarray, phi0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, dict, dict]:
        """The roll making both wheels touch, and the axle height, for every ``y`` (safeguarded Newton).

        Returns ``(phi, Z_c, right, left)`` with the last gap evaluations of each side.
        """
        n = y.size
        lo = np.full(n, -_ROLL_BRACKET)
        hi = np.full(n, _ROLL_BRACKET)
        phi = np.zeros(n) if phi0 is None else np.clip(np.asarray(phi0, dtype=float), lo, hi)
        zc = np.zeros(n)
        sides: dict = {"R": {"m": np.zeros(n), "u": np.zeros(n)}, "L": {"m": np.zeros(n), "u": np.zeros(n)}}
        todo = np.arange(n)
        for _ in range(100):
            yt, pt = y[todo], phi[todo]
            a, b = self._side(yt, pt), self._side(-yt, -pt)
            for key, d in (("R", a), ("L", b)):
                sides[key]["m"][todo], sides[key]["u"][todo] = d["m"], d["u"]
            f = a["m"] - b["m"]
            zc[todo] = a["m"]
            done = np.abs(f) < 1e-12
            neg = f < 0
            lo[todo] = np.where(neg, pt, lo[todo])
            hi[todo] = np.where(neg, hi[todo], pt)
            D = self._dm_dphi(yt, pt, a["u"]) + self._dm_dphi(-yt, -pt, b["u"])
            with np.errstate(divide="ignore", invalid="ignore"):
                step = pt - f / D
            inside = (step > lo[todo]) & (step < hi[todo]) & (D > 0)
            new = np.where(inside, step, 0.5 * (lo[todo] + hi[todo]))
            done |= (hi[todo] - lo[todo]) < 1e-14
            phi[todo] = np.where(done, pt, new)
            todo = todo[~done]
            if todo.size == 0:
                break
        res = np.abs(sides["R"]["m"] - sides["L"]["m"])
        if np.any(res > 1e-9) or todo.size:
            i = int(np.flatnonzero(res > 1e-9)[0]) if np.any(res > 1e-9) else int(todo[0])
            raise TrackError(f"at y = {y[i] * 1e3:.3f} mm no roll within +-{_ROLL_BRACKET} rad lets both wheels "
                             f"touch their rails: the wheelset is off the track (reduce y)")
        return phi, zc, sides["R"], sides["L"]

    def _polish(self, y: np.ndarray, phi: np.ndarray, steps: int = 3) -> tuple:
        """Newton steps on the roll with the gaps of the smooth surfaces (the polylines' are within
        ``h^2 kappa / 8`` of them, up to ~1e-7 m in a concave flange root).

        Returns ``(phi, Z_c, start_right, start_left)``: the candidates to restart from.
        """
        sR = sL = None
        for _ in range(steps):
            uR, mR, _, _, sR = self._candidates(y, phi, sR)
            uL, mL, _, _, sL = self._candidates(-y, -phi, sL)
            D = self._dm_dphi(y, phi, uR) + self._dm_dphi(-y, -phi, uL)
            step = np.where(D > 0, (mR - mL) / np.where(D > 0, D, 1.0), 0.0)
            phi = phi - np.clip(step, -1e-4, 1e-4)
        _, mR, _, _, sR = self._candidates(y, phi, sR)
        return phi, mR, sR, sL

    def _main_wheel_y(self, y: np.ndarray, phi0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Roll and the main contacts' wheel positions (as :meth:`solve` finds them): for locating jumps."""
        phi, _, _, _ = self._roll(y, phi0)
        phi, _, sR, sL = self._polish(y, phi, steps=2)
        return phi, self._candidates(y, phi, sR)[0], self._candidates(-y, -phi, sL)[0]

    def _arrays(self, y, roll=None) -> dict:
        y = np.atleast_1d(np.asarray(y, dtype=float))
        if y.ndim != 1 or not np.all(np.isfinite(y)):
            raise TrackError("ContactGeometry: y must be finite numbers (m)")
        if np.any(np.abs(y) > 0.05):
            raise TrackError(f"ContactGeometry: y = {float(y[np.argmax(np.abs(y))])} m: a wheelset's lateral "
                             f"displacement is a few mm (|y| <= 0.05 m); mm given as m?")
        if roll is None:
            phi, _, _, _ = self._roll(y)
            phi, zc, sR, sL = self._polish(y, phi)
            zl = zc
        else:
            phi = np.full(y.size, float(roll))
            *_, sR = self._candidates(y, phi)
            *_, sL = self._candidates(-y, -phi)
            zc = self._candidates(y, phi, sR)[1]
            zl = self._candidates(-y, -phi, sL)[1]
        right = self._contacts(y, phi, zc, "right", y, sR)
        left = self._contacts(-y, -phi, zl, "left", y, sL)
        for part in left.values():
            part["track_y"] = -part["track_y"]
        return {"y": y, "roll": phi, "z": zc, "right": right, "left": left}

    def solve(self, y: float, roll: float | None = None) -> ContactState:
        """The rigid contact at the lateral displacement ``y`` (m, toward the right rail).

        ``roll`` fixes the roll instead of solving for it (each wheel then touches at its own
        height; ``z`` is the right one's), for checks against closed forms.
        """
        a = self._arrays([y], roll)

        def side(d):
            pts = []
            for part in (d["main"], d["second"]):
                if np.isfinite(part["wheel_y"][0]):
                    pts.append(ContactPoint(*(float(part[k][0]) for k in
                                              ("wheel_y", "rail_y", "rolling_radius", "contact_angle", "gap",
                                               "track_y", "track_z"))))
            m = d["main"]
            pts.sort(key=lambda p: p.wheel_y)
            return SideContact(float(m["rolling_radius"][0]), float(m["contact_angle"][0]),
                               float(m["wheel_y"][0]), float(m["rail_y"][0]), tuple(pts))

        return ContactState(float(a["y"][0]), float(a["roll"][0]), float(a["z"][0]),
                            side(a["right"]), side(a["left"]))

    def table(self, y_max: float = 0.015, step: float = 5.0e-5) -> "ContactTable":
        """The contact over ``-y_max..y_max`` at ``step`` (m), with splines: see :class:`ContactTable`."""
        from lagrange_gen.track.wheel_rail.table import ContactTable

        return ContactTable(self, y_max, step)

    def equivalent_conicity(self, amplitude, y_max: float | None = None) -> Any:
        """EN 15302 equivalent conicity at ``amplitude`` (m; scalar or array), see :mod:`.table`."""
        a = np.asarray(amplitude, dtype=float)
        if not np.all(np.isfinite(a)) or np.any(a <= 0):
            raise TrackError(f"equivalent_conicity: the amplitude must be > 0 (m), got {amplitude!r}")
        ym = float(np.max(a)) if y_max is None else float(y_max)
        key = round(ym * 1e6)
        cache = self.__dict__.setdefault("_tables", {})
        if key not in cache:
            cache[key] = self.table(y_max=max(ym, 1e-3) + 1e-4, step=5.0e-5)
        return cache[key].equivalent_conicity(amplitude)

    def __repr__(self) -> str:
        return (f"ContactGeometry({self.wheel.name} on {self.rail.name}, gauge {self.gauge} m, flange back "
                f"{self.flange_back} m, r0 {self.wheel_radius} m)")
