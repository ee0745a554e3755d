r"""Contact tables in models: sympy expressions of the tabulated geometry, and the wheel's forces.

:class:`ProfileContact` turns a :class:`~.table.ContactTable` into sympy expressions of a lateral
displacement ``y`` (an expression in the model's coordinates and inputs) that the code generator
prints as plain C: each segment between jumps is re-sampled at ``knot`` (0.25 mm, and at
``knot/2 .. knot/256`` from each end, where the geometry changes fast next to a jump) as cubic Hermite
pieces (values and slopes of the table's spline: C1 inside a segment, the jumps kept at their
exact positions; pieces are halved until within 2 um of the table), wrapped in a sympy function
of one argument whose derivative is the next-order table (so that sympy never differentiates a
``Piecewise`` of hundreds of branches: that took ~20 s per table) and whose C form is a static
table plus a binary search (~8 comparisons for ~260 pieces) and a cubic in Horner form (a GNU C
statement expression: gcc and clang).  Beyond the table the value is NaN, so a run that leaves
it fails (the runtime reports the non-finite state) instead of extrapolating.

Forces on one wheel (side ``s = +1`` right, ``-1`` left; y toward the right rail), with the
contact angle ``delta(y)`` and the vertical wheel load ``Q`` (N):

.. math::
    N = Q\sqrt{1 + \tan^2\delta}, \qquad Y_n = -s\,Q\tan\delta, \qquad
    F_x = -F(\xi_x; N), \quad F_y = -F(\xi_y; N)\cos\delta,

``Y_n`` the lateral component of the normal force (the gravitational stiffness near the tread
and the flange force when ``delta`` reaches the flange's 70 degrees: one law, no separate
spring), ``F`` Polach's creep law (:func:`~lagrange_gen.components.polach_creep.polach_force`,
``law="polach"``) or Kalker's linear one (``law="kalker"``) at the normal load ``N``; the
lateral creep force acts in the contact plane, its lateral component is ``cos(delta)`` of it
(the vertical ``sin(delta)`` part is left to the vertical contact).  The derailment quotient of
the wheel is ``Y/Q = -s (Y_n + F_y) / Q`` (positive for a flanging wheel; Nadal's limit
``(tan delta - mu) / (1 + mu tan delta)`` is 1.21 for 70 degrees and mu = 0.3).
"""
from __future__ import annotations

import hashlib
import math
from typing import Any

import numpy as np
import sympy as sp

from lagrange_gen.track._validation import TrackError
from lagrange_gen.track.wheel_rail.table import ContactTable

__all__ = ["ProfileContact", "nadal_limit"]


def nadal_limit(contact_angle: float, mu: float) -> float:
    """Nadal's limit ``Y/Q = (tan d - mu) / (1 + mu tan d)`` for a flange angle ``d`` (rad)."""
    t = math.tan(contact_angle)
    return (t - mu) / (1 + mu * t)


class ProfileContact:
    """The tabulated contact of one wheel-rail pair, as sympy expressions for model files.

    Parameters
    ----------
    table : ContactTable
        From ``ContactGeometry.table(...)``.
    knot : float
        Spacing of the cubic pieces (m) inside each segment between jumps.
    located : bool
        True (default): :meth:`expr` is a ``Piecewise`` over the segments between the jumps,
        ``f_0(y) if y < y*_1 else f_1(y) if y < y*_2 ... else f_n(y)``, so that the derivation
        (``freeze_relations``) makes each jump ``y = y*_k`` a switching relation the compiled
        integrators locate as an event and restart at (``docs/events.md``); each ``f_k`` is C1
        and continues its segment's end values and slopes linearly beyond its ends (what a
        frozen mode evaluates while a step straddles the jump before it is located).  False:
        one function over the whole table (the jumps inside it, not located).
    transfer : float
        Half width ``w`` (m) of a band about each jump over which the value passes from one
        side's to the other's by a C1 blend (:meth:`expr`); 0 (default): the jumps exact.  An
        exact jump in a law that drives a first-order (massless, damped) coordinate can attract
        the motion from both sides (a sliding mode: the rigid two-point contact held while the
        rail deflects), which the event location cannot integrate (an event storm); a band of a
        few um, far narrower than the range over which an elastic contact shares the load between
        the two points, gives that state a smooth, mildly stiff equation.
    """

    def __init__(self, table: ContactTable, knot: float = 2.5e-4, located: bool = True,
                 transfer: float = 0.0) -> None:
        if not isinstance(table, ContactTable):
            raise TrackError(f"ProfileContact: give a ContactTable (geometry.table()), got {type(table).__name__}")
        if not (isinstance(knot, (int, float)) and 1e-5 <= knot <= 2e-3):
            raise TrackError(f"ProfileContact: knot = {knot!r} m is out of range [1e-5, 2e-3] m")
        if not isinstance(located, bool):
            raise TrackError(f"ProfileContact: located must be True or False, got {located!r}")
        narrow = min(hi - lo for lo, hi in table.segments())
        if not (isinstance(transfer, (int, float)) and not isinstance(transfer, bool) and math.isfinite(transfer)
                and 0.0 <= transfer < 0.25 * narrow):
            raise TrackError(f"ProfileContact: transfer = {transfer!r} m must be >= 0 and below a quarter of the "
                             f"narrowest segment between jumps ({narrow * 1e3:.4g} mm)")
        if transfer and not located:
            raise TrackError("ProfileContact: a transfer band needs located=True (it is a branch of the located form)")
        self.table = table
        self.knot = float(knot)
        self.located = located
        self.transfer = float(transfer)
        self._pieces: dict[str, list] = {}
        self._segment_pieces: dict[str, list] = {}
        self.r0 = {s: float(table(f"r_{s}", 0.0)) for s in ("right", "left")}
        self.h0 = {s: float(table(f"rise_{s}", 0.0)) for s in ("right", "left")}

    # ------------------------------------------------------------------ pieces
    def pieces(self, quantity: str) -> list[tuple[float, float, tuple[float, float, float, float]]]:
        """``[(x0, x1, (c0, c1, c2, c3))]``: ``q = c0 + c1 s + c2 s^2 + c3 s^3``, ``s = y - x0``.

        Knots every ``knot`` and graded toward each segment's ends; a piece is halved (up to 10
        times) while it departs from the table's spline by more than ``tol`` (2 um for lengths,
        2e-3 for tangents, 2e-6 rad for the roll) at its quarter points.
        """
        if quantity not in self._pieces:
            self._pieces[quantity] = [p for seg in self.segment_pieces(quantity) for p in seg]
        return self._pieces[quantity]

    def segment_pieces(self, quantity: str) -> list[list[tuple[float, float, tuple[float, float, float, float]]]]:
        """The pieces of :meth:`pieces`, one list per segment between jumps (``table.segments()``)."""
        if quantity in self._segment_pieces:
            return self._segment_pieces[quantity]
        tol = 2e-3 if quantity.startswith(("tan", "angle")) else 2e-6
        segs = []
        for lo, hi in self.table.segments():
            out = []
            n = max(1, int(math.ceil((hi - lo) / self.knot - 1e-9)))
            grade = self.knot * 0.5 ** np.arange(1, 9)       # finer toward the ends (next to a jump)
            xs = np.union1d(np.linspace(lo, hi, n + 1), np.concatenate([lo + grade, hi - grade]))
            xs = xs[(xs >= lo) & (xs <= hi)]
            eps = 1e-12 * (hi - lo)
            for _ in range(10):
                inner = np.clip(xs, lo + eps, hi - eps)          # values inside this segment at its ends
                v = np.asarray(self.table(quantity, inner), dtype=float)
                d = np.asarray(self.table(quantity, inner, derivative=1), dtype=float)
                h = np.diff(xs)
                c0, c1 = v[:-1], d[:-1]
                c2 = (3 * (v[1:] - v[:-1]) / h - 2 * d[:-1] - d[1:]) / h
                c3 = (2 * (v[:-1] - v[1:]) / h + d[:-1] + d[1:]) / (h * h)
                bad = np.zeros(h.size, dtype=bool)
                for f in (0.25, 0.5, 0.75):
                    sx = f * h
                    approx = c0 + sx * (c1 + sx * (c2 + sx * c3))
                    bad |= np.abs(approx - self.table(quantity, xs[:-1] + sx)) > tol
                if not bad.any():
                    break
                xs = np.union1d(xs, 0.5 * (xs[:-1] + xs[1:])[bad])
            out.extend((float(xs[k]), float(xs[k + 1]), (float(c0[k]), float(c1[k]), float(c2[k]), float(c3[k])))
                       for k in range(h.size))
            segs.append(out)
        self._segment_pieces[quantity] = segs
        return segs

    def evaluate(self, quantity: str, y) -> np.ndarray:
        """The piecewise cubic (as the model sees it) at ``y`` (numbers), NaN beyond the table."""
        ps = self.pieces(quantity)
        x0 = np.array([p[0] for p in ps])
        ya = np.asarray(y, dtype=float)
        k = np.clip(np.searchsorted(x0, ya, side="right") - 1, 0, len(ps) - 1)
        c = np.array([p[2] for p in ps])[k]
        s = ya - x0[k]
        out = c[..., 0] + s * (c[..., 1] + s * (c[..., 2] + s * c[..., 3]))
        return np.where((ya < ps[0][0]) | (ya > ps[-1][1]), np.nan, out)

    def _knots(self, quantity: str, segment: int | None) -> tuple[np.ndarray, np.ndarray]:
        """``(x, c)``: the ``n + 1`` piece boundaries and the ``(n, 4)`` coefficients of one function.

        ``segment=None``: the whole table.  A segment's pieces, with one linear piece on each side
        that has a neighbour, out to the table's ends: ``v(y*) + v'(y*) (y - y*)`` from the
        segment's end value and slope ``v(y*)``, ``v'(y*)`` (C1 at the segment's ends).
        """
        if segment is None:
            ps = self.pieces(quantity)
        else:
            segs = self.segment_pieces(quantity)
            if not (isinstance(segment, int) and 0 <= segment < len(segs)):
                raise TrackError(f"ProfileContact: segment = {segment!r} is not one of the table's "
                                 f"{len(segs)} segments (0..{len(segs) - 1})")
            ps = list(segs[segment])
            y0, y1 = self.table.segments()[0][0], self.table.segments()[-1][1]
            x0, _, (v0, d0, _, _) = ps[0]
            if x0 > y0:
                ps.insert(0, (y0, x0, (v0 - d0 * (x0 - y0), d0, 0.0, 0.0)))
            xa, xb, (c0, c1, c2, c3) = ps[-1]
            if xb < y1:
                h = xb - xa
                ps.append((xb, y1, (c0 + h * (c1 + h * (c2 + h * c3)), c1 + h * (2 * c2 + 3 * c3 * h), 0.0, 0.0)))
        x = np.array([p[0] for p in ps] + [ps[-1][1]])
        return x, np.array([p[2] for p in ps], dtype=float)

    def function(self, quantity: str, order: int = 0, segment: int | None = None) -> type:
        """The sympy function class of ``quantity`` (its ``order``-th derivative in y).

        A :class:`sympy.Function` subclass of one argument: its derivative is the class of the
        next order (piecewise quadratic, linear, constant, then 0), it evaluates numerically
        through ``_imp_`` (so ``lambdify`` and the linearisation see the pieces) and it prints as
        a C expression (GNU statement expression: a static table of the piece boundaries and
        coefficients, a binary search, the polynomial in Horner form; NaN beyond the table).
        ``segment`` (an index into ``table.segments()``): that segment's pieces only, continued
        linearly beyond its ends (:meth:`_knots`); None: the whole table.
        """
        key = (quantity, order, segment)
        cache = self.__dict__.setdefault("_functions", {})
        if key in cache:
            return cache[key]
        x, c = self._knots(quantity, segment)                  # c: (n, 4), c0 + c1 s + c2 s^2 + c3 s^3
        n = len(c)
        for _ in range(order):                                  # derivative coefficients
            c = np.column_stack([c[:, 1], 2 * c[:, 2], 3 * c[:, 3], np.zeros(n)])
        owner = self
        # a name fixed by the data (not Python's per-process hash): the build cache key stays stable
        tag = hashlib.sha1(quantity.encode() + x.tobytes() + c.tobytes()).hexdigest()[:10]
        xs = ", ".join(repr(float(v)) for v in x)
        cs = ", ".join(repr(float(v)) for v in c.ravel())

        def _imp_(yv):
            ya = np.asarray(yv, dtype=float)
            k = np.clip(np.searchsorted(x, ya, side="right") - 1, 0, n - 1)
            sv = ya - x[k]
            cc = c[k]
            out = cc[..., 0] + sv * (cc[..., 1] + sv * (cc[..., 2] + sv * cc[..., 3]))
            out = np.where((ya < x[0]) | (ya > x[-1]), np.nan, out)
            return float(out) if out.ndim == 0 else out

        def fdiff(self_, argindex=1):
            if order >= 3:
                return sp.S.Zero
            return owner.function(quantity, order + 1, segment)(self_.args[0])

        def _ccode(self_, printer):
            arg = printer._print(self_.args[0])
            return ("({ static const double X_[%d] = {%s}; static const double C_[%d] = {%s}; "
                    "const double y_ = (%s); double r_ = NAN; "
                    "if (y_ >= X_[0] && y_ <= X_[%d]) { int lo_ = 0, hi_ = %d; "
                    "while (hi_ - lo_ > 1) { const int m_ = (lo_ + hi_) >> 1; if (y_ < X_[m_]) hi_ = m_; else lo_ = m_; } "
                    "const double s_ = y_ - X_[lo_]; const double *c_ = C_ + 4 * lo_; "
                    "r_ = c_[0] + s_ * (c_[1] + s_ * (c_[2] + s_ * c_[3])); } r_; })"
                    % (n + 1, xs, 4 * n, cs, arg, n, n))

        seg = "" if segment is None else f"s{segment}_"
        name = f"wr_{quantity}_{seg}d{order}_{tag}"
        cls = type(name, (sp.Function,), {"nargs": 1, "fdiff": fdiff, "_ccode": _ccode, "is_real": True,
                                          "_imp_": staticmethod(_imp_), "__module__": __name__})
        cache[key] = cls
        return cls

    def expr(self, quantity: str, y: Any) -> sp.Expr:
        r"""The tabulated ``quantity`` at the sympy expression ``y``.

        With ``located`` (the default) and jumps in the table, the ``Piecewise``
        ``(f_0(y), y < y*_1), (f_1(y), y < y*_2), ..., (f_n(y), True)`` of the segments'
        functions (:meth:`function` with ``segment=k``): each jump a switching relation
        ``y - y*_k`` (``docs/events.md``); at ``y = y*_k`` itself the value after the jump, as
        the table gives it.  With a ``transfer`` band ``w > 0`` each jump becomes the C1 blend

        .. math::
            f_{k-1}(y) + (f_k(y) - f_{k-1}(y))\,S(u), \quad u = \frac{y - y^*_k + w}{2w},
            \quad S(u) = u^2 (3 - 2u)

        over ``|y - y*_k| < w`` (its two ends the switching relations), the table's values
        outside it.  ``located=False``: the whole table's function of ``y``.
        """
        y = sp.sympify(y)
        segs = self.table.segments()
        if not self.located or len(segs) == 1:
            return self.function(quantity)(y)
        w = self.transfer
        f = [self.function(quantity, 0, k)(y) for k in range(len(segs))]
        branches = []
        for k, (_, hi) in enumerate(segs[:-1]):
            if w == 0.0:
                branches.append((f[k], sp.StrictLessThan(y, sp.Float(hi))))
                continue
            u = (y - sp.Float(hi - w)) / sp.Float(2 * w)
            branches.append((f[k], sp.StrictLessThan(y, sp.Float(hi - w))))
            branches.append((f[k] + (f[k + 1] - f[k]) * u ** 2 * (3 - 2 * u), sp.StrictLessThan(y, sp.Float(hi + w))))
        return sp.Piecewise(*branches, (f[-1], sp.true))

    # ------------------------------------------------------------------ wheel forces
    @staticmethod
    def _side(side: str) -> int:
        if side not in ("right", "left"):
            raise TrackError(f"ProfileContact: side must be 'right' or 'left', got {side!r}")
        return 1 if side == "right" else -1

    def delta_radius(self, side: str, y: Any) -> sp.Expr:
        """Rolling radius of ``side`` minus its value at ``y = 0`` (m)."""
        self._side(side)
        return self.expr(f"r_{side}", y) - sp.Float(self.r0[side])

    def rise(self, side: str, y: Any) -> sp.Expr:
        """Rise of the wheel of ``side`` over its rail, minus its value at ``y = 0`` (m).

        The height above the rail of the wheel's axle point at its nominal rolling circle,
        ``r - Z_c -+ w phi`` (rolling radius ``r``, contact point depth ``Z_c`` in track axes,
        wheel position ``w`` of the contact point, the table's roll ``phi``): continuous at the
        jumps, where the rolling radius is not (two contact points touch at once), with slope
        ``tan(delta)`` of the side's contact angle between them.  The vertical contact of a wheel
        uses this, not the rolling-radius change: a vertical deflection that jumped with
        ``Delta r`` at the jumps would make the vertical force jump.
        """
        self._side(side)
        return self.expr(f"rise_{side}", y) - sp.Float(self.h0[side])

    def tan_angle(self, side: str, y: Any) -> sp.Expr:
        """``tan`` of the contact angle of ``side``."""
        self._side(side)
        return self.expr(f"tan_{side}", y)

    def wheel_forces(self, side: str, y: Any, Q: Any, xi_x: Any, xi_y: Any, *, f11: Any, f22: Any,
                     mu: Any = 0.3, law: str = "polach") -> dict[str, sp.Expr]:
        """The forces on one wheel (module docstring): ``{"Fx", "Fy", "Yn", "N", "Y", "YQ", "tan"}``.

        ``Fx`` acts along the longitudinal creep direction, ``Fy`` (creep) and ``Yn`` (normal
        force) laterally, toward +y; ``Y = Fy + Yn`` is the lateral force of the rail on the wheel
        and ``YQ = -s Y / Q`` its derailment quotient, positive when the rail pushes the wheel
        toward the track centre (a flanging wheel).
        """
        s = self._side(side)
        if law not in ("polach", "kalker"):
            raise TrackError(f"ProfileContact: law must be 'polach' or 'kalker', got {law!r}")
        tan = self.tan_angle(side, y)
        cos = 1 / sp.sqrt(1 + tan ** 2)
        N = Q / cos
        if law == "polach":
            from lagrange_gen.components.polach_creep import polach_force

            Fx = -polach_force(xi_x, N, mu, f11)
            Fc = -polach_force(xi_y, N, mu, f22)
        else:
            Fx, Fc = -f11 * xi_x, -f22 * xi_y
        Fy = Fc * cos
        Yn = -s * Q * tan
        return {"Fx": Fx, "Fy": Fy, "Yn": Yn, "N": N, "Y": Fy + Yn, "YQ": -s * (Fy + Yn) / Q, "tan": tan}
