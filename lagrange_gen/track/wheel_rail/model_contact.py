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

The normal contact in a model (:meth:`ProfileContact.approach`): the wheel's approach toward its
rail, linearised in the wheelset's rise ``h`` (up) and roll ``phi`` (right side up) about the
rigid contact ``h_c(y) = -(z(y) - z(0))``, ``phi_c(y)`` of the table,

.. math::
    a_s = -(h - h_c(y)) - s\,A_s(y)\,(\phi - \phi_c(y)), \qquad
    A_s = \Delta Y_s - \Delta Z_s \tan\delta_s,

``Delta Y, Delta Z`` the contact point's offsets from the wheelset centre (lateral, down) and
``A_s`` the lever of the normal force (per unit vertical load) about the centre.  A wheel load
``Q = Q_0 + k a_s`` of the track bed (a potential ``Q_0 a + k a^2 / 2``) then gives the vertical
load, the roll moment ``Q A_s`` and, through ``-Q da/dy``, the lateral normal force
``-s Q tan(delta)`` (the rigid contact's identity ``tan delta_s = s h_c' + A_s phi_c'``): all
three from one potential, so the contact's stiffness matrix is symmetric.  The rolling-radius
change is not the rise of the wheel: using it as the vertical contact gives a lateral stiffness
``Q_0 (r_R + r_L)''`` (-3e7 N/m per wheelset for S1002/UIC60 at y = 0) that the rigid contact
does not have; it belongs in the longitudinal creepage only.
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
    """

    def __init__(self, table: ContactTable, knot: float = 2.5e-4) -> None:
        if not isinstance(table, ContactTable):
            raise TrackError(f"ProfileContact: give a ContactTable (geometry.table()), got {type(table).__name__}")
        if not (isinstance(knot, (int, float)) and 1e-5 <= knot <= 2e-3):
            raise TrackError(f"ProfileContact: knot = {knot!r} m is out of range [1e-5, 2e-3] m")
        self.table = table
        self.knot = float(knot)
        self._pieces: dict[str, list] = {}
        self.r0 = {s: float(table(f"r_{s}", 0.0)) for s in ("right", "left")}

    # ------------------------------------------------------------------ pieces
    def pieces(self, quantity: str) -> list[tuple[float, float, tuple[float, float, float, float]]]:
        """``[(x0, x1, (c0, c1, c2, c3))]``: ``q = c0 + c1 s + c2 s^2 + c3 s^3``, ``s = y - x0``.

        Knots every ``knot`` and graded toward each segment's ends; a piece is halved (up to 10
        times) while it departs from the table's spline by more than ``tol`` (2 um for lengths,
        2e-3 for tangents, 2e-6 rad for the roll) at its quarter points.
        """
        if quantity in self._pieces:
            return self._pieces[quantity]
        tol = 2e-3 if quantity.startswith(("tan", "angle")) else 2e-6
        out = []
        for lo, hi in self.table.segments():
            n = max(1, int(math.ceil((hi - lo) / self.knot - 1e-9)))
            grade = self.knot * 0.5 ** np.arange(1, 9)       # finer toward the ends (next to a jump)
            xs = np.union1d(np.linspace(lo, hi, n + 1), np.concatenate([lo + grade, hi - grade]))
            xs = xs[(xs >= lo) & (xs <= hi)]
            eps = 1e-12 * (hi - lo)
            for _ in range(10):
                inner = np.clip(xs, lo + eps, hi - eps)          # values inside this segment at its ends
                v = np.asarray(self._values(quantity, inner), dtype=float)
                d = np.asarray(self._values(quantity, inner, 1), dtype=float)
                h = np.diff(xs)
                c0, c1 = v[:-1], d[:-1]
                c2 = (3 * (v[1:] - v[:-1]) / h - 2 * d[:-1] - d[1:]) / h
                c3 = (2 * (v[:-1] - v[1:]) / h + d[:-1] + d[1:]) / (h * h)
                bad = np.zeros(h.size, dtype=bool)
                for f in (0.25, 0.5, 0.75):
                    sx = f * h
                    approx = c0 + sx * (c1 + sx * (c2 + sx * c3))
                    bad |= np.abs(approx - self._values(quantity, xs[:-1] + sx)) > tol
                if not bad.any():
                    break
                xs = np.union1d(xs, 0.5 * (xs[:-1] + xs[1:])[bad])
            out.extend((float(xs[k]), float(xs[k + 1]), (float(c0[k]), float(c1[k]), float(c2[k]), float(c3[k])))
                       for k in range(h.size))
        self._pieces[quantity] = out
        return out

    def _values(self, quantity: str, y, derivative: int = 0) -> np.ndarray:
        """The table's ``quantity`` (or its first derivative) at ``y``; also the derived ``arm_<side>``.

        ``arm_<side>`` is the normal force's lever ``A_s`` (:meth:`arm`), from the table's contact
        position, rolling radius, contact angle and roll, its derivative by the chain rule.
        """
        if not quantity.startswith("arm_"):
            return self.table(quantity, y, derivative=derivative)
        side = quantity[4:]
        s = self._side(side)
        T = self.table
        d = float(T.geometry.d)
        A, R, t, ph = (np.asarray(T(q, y), dtype=float) for q in (f"wheel_y_{side}", f"r_{side}", f"tan_{side}", "roll"))
        A, ph = d + A, s * ph
        c, sn = np.cos(ph), np.sin(ph)
        dZ = R * c - A * sn
        if derivative == 0:
            return A * c + R * sn - dZ * t
        A1, R1, t1, ph1 = (np.asarray(T(q, y, derivative=1), dtype=float)
                           for q in (f"wheel_y_{side}", f"r_{side}", f"tan_{side}", "roll"))
        ph1 = s * ph1
        dY1 = A1 * c - A * sn * ph1 + R1 * sn + R * c * ph1
        dZ1 = R1 * c - R * sn * ph1 - A1 * sn - A * c * ph1
        return dY1 - dZ1 * t - dZ * t1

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

    def function(self, quantity: str, order: int = 0) -> type:
        """The sympy function class of ``quantity`` (its ``order``-th derivative in y).

        A :class:`sympy.Function` subclass of one argument: its derivative is the class of the
        next order (piecewise quadratic, linear, constant, then 0), it evaluates numerically
        through ``_imp_`` (so ``lambdify`` and the linearisation see the pieces) and it prints as
        a C expression (GNU statement expression: a static table of the piece boundaries and
        coefficients, a binary search, the polynomial in Horner form; NaN beyond the table).
        """
        key = (quantity, order)
        cache = self.__dict__.setdefault("_functions", {})
        if key in cache:
            return cache[key]
        ps = self.pieces(quantity)
        x = np.array([p[0] for p in ps] + [ps[-1][1]])
        c = np.array([p[2] for p in ps], dtype=float)          # (n, 4): c0 + c1 s + c2 s^2 + c3 s^3
        for _ in range(order):                                  # derivative coefficients
            c = np.column_stack([c[:, 1], 2 * c[:, 2], 3 * c[:, 3], np.zeros(len(ps))])
        owner = self
        n = len(ps)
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
            return owner.function(quantity, order + 1)(self_.args[0])

        def _ccode(self_, printer):
            arg = printer._print(self_.args[0])
            return ("({ static const double X_[%d] = {%s}; static const double C_[%d] = {%s}; "
                    "const double y_ = (%s); double r_ = NAN; "
                    "if (y_ >= X_[0] && y_ <= X_[%d]) { int lo_ = 0, hi_ = %d; "
                    "while (hi_ - lo_ > 1) { const int m_ = (lo_ + hi_) >> 1; if (y_ < X_[m_]) hi_ = m_; else lo_ = m_; } "
                    "const double s_ = y_ - X_[lo_]; const double *c_ = C_ + 4 * lo_; "
                    "r_ = c_[0] + s_ * (c_[1] + s_ * (c_[2] + s_ * c_[3])); } r_; })"
                    % (n + 1, xs, 4 * n, cs, arg, n, n))

        name = f"wr_{quantity}_d{order}_{tag}"
        cls = type(name, (sp.Function,), {"nargs": 1, "fdiff": fdiff, "_ccode": _ccode,
                                          "_imp_": staticmethod(_imp_), "__module__": __name__})
        cache[key] = cls
        return cls

    def expr(self, quantity: str, y: Any) -> sp.Expr:
        """The tabulated ``quantity`` at the sympy expression ``y`` (see :meth:`function`)."""
        return self.function(quantity)(sp.sympify(y))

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

    def tan_angle(self, side: str, y: Any) -> sp.Expr:
        """``tan`` of the contact angle of ``side``."""
        self._side(side)
        return self.expr(f"tan_{side}", y)

    def rise(self, y: Any) -> sp.Expr:
        """The wheelset centre's rise above its height at ``y = 0`` on the rigid contact (m, up)."""
        return -(self.expr("z", y) - sp.Float(float(self.table("z", 0.0))))

    def arm(self, side: str, y: Any) -> sp.Expr:
        r"""Lever ``A_s = Delta Y - Delta Z tan(delta)`` of the normal force about the wheelset centre (m).

        Per unit vertical load: the roll moment (right side up) of the rail's normal force on the
        right wheel is ``Q A_R`` (on the left wheel, ``-Q A_L``).  ``Delta Y = (d + u) cos(phi) +
        r sin(phi)`` and ``Delta Z = r cos(phi) - (d + u) sin(phi)`` (``d`` the taping line's
        offset, ``u`` the contact on the wheel profile, ``r`` the rolling radius, ``phi = s roll``)
        in the side's own axes; ``A_s`` is the gap's derivative in the roll at fixed rise.  Tabulated
        as a quantity of its own (``arm_right``, ``arm_left``: cubic pieces as the others), so that
        the model's derivatives stay single table lookups.
        """
        self._side(side)
        return self.expr(f"arm_{side}", y)

    def approach(self, side: str, y: Any, rise: Any, roll: Any) -> sp.Expr:
        r"""The wheel's approach toward its rail (m, > 0 closing), for the track-bed element's deflection.

        ``a_s = -(rise - h_c(y)) - s A_s(y) (roll - phi_c(y))`` (module docstring): ``y`` the
        wheelset centre's displacement toward the right rail relative to the rails, ``rise`` its
        centre's vertical displacement (up) and ``roll`` its roll (right side up), both from the
        rest position at ``y = 0``.  Zero on the rigid contact; its gradient is the normal force's
        direction (vertical 1, lateral ``-s tan(delta)``, roll ``-s A_s``).  Apply the lateral
        creep force ``Fy`` of :meth:`wheel_forces` beside it, not ``Y`` (which holds ``Yn``, the
        lateral normal force that this element already gives).
        """
        s = self._side(side)
        return -(sp.sympify(rise) - self.rise(y)) - s * self.arm(side, y) * (sp.sympify(roll) - self.expr("roll", y))

    def wheel_forces(self, side: str, y: Any, Q: Any, xi_x: Any, xi_y: Any, *, f11: Any, f22: Any,
                     mu: Any = 0.3, law: str = "polach") -> dict[str, sp.Expr]:
        """The forces on one wheel (module docstring): ``{"Fx", "Fy", "Yn", "N", "Y", "YQ", "tan"}``.

        ``Fx`` acts along the longitudinal creep direction, ``Fy`` (creep) and ``Yn`` (normal
        force) laterally, toward +y; ``Y = Fy + Yn`` is the lateral force of the rail on the wheel
        and ``YQ = -s Y / Q`` its derailment quotient, positive when the rail pushes the wheel
        toward the track centre (a flanging wheel).  In a model whose vertical contact is
        :meth:`approach`, ``Yn`` comes with that element: load the wheel with ``Fx`` and ``Fy``
        and keep ``Yn``, ``Y``, ``YQ`` for outputs.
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
