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

The jumps of two-point contact are switching relations (``located=True``, the default): the
segment is chosen by a ``Piecewise`` of numbers over the jumps (:meth:`ProfileContact.selector`),
which ``freeze_relations`` turns into events the compiled integrators locate; one search per
evaluation point serves a side's rolling radius, contact angle, rise and lever arm, one more the
axle's rise and roll (:meth:`ProfileContact.index`: in C one floor on a uniform grid of cells and
a bisection of the cell's few pieces, the same piece as a binary search of the whole group).
A ``transfer`` band replaces each jump by a C1 blend over ``+-w`` where an exact jump would drive
a massless coordinate into a sliding mode (docs/wheel_rail.md, section 6).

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

__all__ = ["ProfileContact", "nadal_limit", "creep_saturation", "BETA_0"]

#: the version of the table functions' C forms, part of their names: the build cache is keyed on the
#: equations (their function names), not on a function's ``_ccode``, so a changed C form needs a new name
C_FORM = b"cell-grid-1"

#: ``S^(i)(u)`` of the smoothstep ``S(u) = u^2 (3 - 2u)`` in C (of ``u_``), i = 0..3 (0 beyond)
S_C = ("u_ * u_ * (3.0 - 2.0 * u_)", "6.0 * u_ * (1.0 - u_)", "(6.0 - 12.0 * u_)", "(-12.0)")


def _smoothstep(u, i: int):
    """``S^(i)(u)`` of the smoothstep ``S(u) = u^2 (3 - 2u)`` (numpy)."""
    u = np.asarray(u, dtype=float)
    return (u * u * (3 - 2 * u), 6 * u * (1 - u), 6 - 12 * u, np.full_like(u, -12.0))[i] if i < 4 else np.zeros_like(u)


def _poly_derivative(c, s, k: int):
    """``k``-th derivative of ``c0 + c1 s + c2 s^2 + c3 s^3`` (``c`` of shape (..., 4); numpy)."""
    c0, c1, c2, c3 = c[..., 0], c[..., 1], c[..., 2], c[..., 3]
    return (c0 + s * (c1 + s * (c2 + s * c3)), c1 + s * (2 * c2 + 3 * c3 * s), 2 * c2 + 6 * c3 * s,
            6 * c3 + 0 * s)[k] if k < 4 else 0 * s


def _c_derivatives(order: int) -> str:
    """C statements filling ``d_[b_][0..order]`` with the cubic's derivatives at ``t_`` (coefficients ``c_``)."""
    forms = ("c_[0] + t_ * (c_[1] + t_ * (c_[2] + t_ * c_[3]))", "c_[1] + t_ * (2.0 * c_[2] + 3.0 * t_ * c_[3])",
             "2.0 * c_[2] + 6.0 * t_ * c_[3]", "6.0 * c_[3]")
    return " ".join(f"d_[b_][{k}] = {forms[k] if k < 4 else '0.0'};" for k in range(order + 1))


def _c_table(printer: Any, ctype: str, name: str, values: list[str]) -> str:
    """A C declaration of the constant array ``name`` (pointer ``name`` to it): the module-level
    copy the code generator collects (``printer.c_array``, one per distinct array) where the
    printer offers one, else a ``static const`` array at this call site."""
    glob = getattr(printer, "c_array", None)
    ref = glob(ctype, tuple(values)) if glob is not None else None
    if ref is not None:
        return "const %s *%s = %s;" % (ctype, name, ref)
    return "static const %s %s[%d] = {%s};" % (ctype, name, len(values), ", ".join(values))


def _c_grid_decls(printer: Any, bk: dict[str, Any]) -> str:
    """C declarations of the cell grid of :meth:`ProfileContact._buckets` (``A_``, ``E_``, ``B_``, ``F_``, ``L_``)."""
    return " ".join([_c_table(printer, "int", n, [str(int(v)) for v in bk[k]])
                     for n, k in (("F_", "first"), ("L_", "last"), ("B_", "cell"))]
                    + [_c_table(printer, "double", n, [repr(float(v)) for v in bk[k]]) for n, k in (("A_", "lo"), ("E_", "hi"))])


def _c_grid_find(bk: dict[str, Any], group: str, out: str) -> str:
    """C statements setting the int ``out`` to the piece of group ``group`` (a C int) that ``y_`` falls
    in, on the cell grid ``bk`` (:meth:`ProfileContact._buckets`; arrays ``X_``, ``O_`` and
    :func:`_c_grid_decls`'): the same piece as a binary search of the group's pieces."""
    last = bk["ncell"] - 1
    return ("if (!(y_ >= A_[%(g)s])) %(o)s = O_[%(g)s]; else if (y_ >= E_[%(g)s]) %(o)s = O_[%(g)s + 1] - 1; "
            "else { int k_ = (int)((y_ - %(y0)r) * %(ih)r); int hi_; if (k_ > %(n)d) k_ = %(n)d; %(o)s = B_[k_]; "
            "hi_ = B_[k_ + 1] + 2; if (%(o)s < F_[%(g)s]) %(o)s = F_[%(g)s]; if (hi_ > L_[%(g)s] + 1) hi_ = L_[%(g)s] + 1; "
            "while (hi_ - %(o)s > 1) { const int m_ = (%(o)s + hi_) >> 1; if (y_ < X_[m_]) hi_ = m_; else %(o)s = m_; } } "
            % {"g": group, "o": out, "y0": bk["y0"], "ih": bk["inv_h"], "n": last})


def nadal_limit(contact_angle: float, mu: float) -> float:
    """Nadal's limit ``Y/Q = (tan d - mu) / (1 + mu tan d)`` for a flange angle ``d`` (rad)."""
    t = math.tan(contact_angle)
    return (t - mu) / (1 + mu * t)


#: regularisation of the creep-force ratio at zero creepage (:meth:`ProfileContact.wheel_forces`)
BETA_0 = 1e-3
_SAT: dict[int, type] = {}


def _saturation_class(order: int) -> type:
    r"""The sympy function class of the ``order``-th derivative of :func:`creep_saturation`'s factor.

    ``e(b) = 1 - b/3 + b^2/27`` for ``b < 3``, ``1/b`` beyond (C2 at ``b = 3``); derivatives
    ``-1/3 + 2b/27``, ``2/27``, 0 below and ``(-1)^k k! / b^(k+1)`` above.  Prints as C (a GNU
    statement expression), evaluates through ``_imp_``; no ``Piecewise``, so no switching relation.
    """
    if order in _SAT:
        return _SAT[order]
    poly = ("1.0 - b_ / 3.0 + b_ * b_ / 27.0", "-1.0 / 3.0 + 2.0 * b_ / 27.0", repr(2.0 / 27.0))
    low_c = poly[order] if order < 3 else "0.0"
    high_c = "%r / pow(b_, %d)" % ((-1.0) ** order * math.factorial(order), order + 1)

    def _imp_(bv):
        b = np.asarray(bv, dtype=float)
        low = ((1 - b / 3 + b * b / 27), (-1 / 3 + 2 * b / 27), np.full_like(b, 2 / 27))[order] if order < 3 else 0 * b
        with np.errstate(divide="ignore", invalid="ignore"):
            high = (-1.0) ** order * math.factorial(order) / b ** (order + 1)
        out = np.where(b < 3.0, low, high)
        return float(out) if out.ndim == 0 else out

    def _ccode(self_, printer):
        return "({ const double b_ = (%s); b_ < 3.0 ? (%s) : (%s); })" % (printer._print(self_.args[0]), low_c, high_c)

    cls = type(f"creep_saturation_d{order}", (sp.Function,),
               {"nargs": 1, "fdiff": lambda self_, argindex=1: _saturation_class(order + 1)(*self_.args),
                "_ccode": _ccode, "is_real": True, "_imp_": staticmethod(_imp_), "__module__": __name__})
    _SAT[order] = cls
    return cls


def creep_saturation(beta: Any) -> sp.Expr:
    r"""Shen, Hedrick and Elkins' saturation factor of Kalker's linear creep force, at the ratio ``beta``.

    .. math::
        \varepsilon(\beta) = \frac{F}{\mu N\,\beta} = \begin{cases} 1 - \beta/3 + \beta^2/27, & \beta < 3 \\
        1/\beta, & \beta \ge 3 \end{cases}, \qquad \beta = \frac{|F_{lin}|}{\mu N},

    so that the saturated force ``F = varepsilon F_lin`` has the magnitude
    ``mu N (beta - beta^2/3 + beta^3/27)`` (Kalker's below, ``mu N`` from ``beta = 3`` on: the
    cubic of Johnson and Vermeulen; Shen, Hedrick and Elkins 1983 scale both components by it).
    C2 at ``beta = 3``; a sympy function (no switching relation).
    """
    return _saturation_class(0)(sp.sympify(beta))


class ProfileContact:
    """The tabulated contact of one wheel-rail pair, as sympy expressions for model files.

    Parameters
    ----------
    table : ContactTable
        From ``ContactGeometry.table(...)``.
    knot : float
        Spacing of the cubic pieces (m) inside each segment between jumps.
    located : bool
        True (default): :meth:`expr` selects the segment between the jumps by a ``Piecewise`` of
        numbers (:meth:`selector`), so that the derivation (``freeze_relations``) makes each jump
        (each end of a ``transfer`` band) a switching relation the compiled integrators locate as
        an event and restart at (``docs/events.md``); each segment's function is C1 and continues
        its end values and slopes linearly beyond its ends (what a frozen mode evaluates while a
        step straddles the jump before it is located).  False: no switching relation; with a
        ``transfer`` band the segment is chosen inside the C function (the band's blend is C1),
        without one the whole table's function (the jumps inside it, not located).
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
            segs.append(out)
        self._segment_pieces[quantity] = segs
        return segs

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
        """``quantity`` at ``y`` (numbers) as the model's :meth:`expr` gives it, NaN beyond the table."""
        ya = np.asarray(y, dtype=float)
        if not self.breaks(quantity) or not (self.located or self.transfer):
            return np.asarray(self.function(quantity)._imp_(ya))
        cuts = np.array(self.breaks(quantity))
        w = self.transfer
        if w == 0.0:
            sel = np.searchsorted(cuts, ya, side="right").astype(float)
        else:
            lo = np.searchsorted(cuts - w, ya, side="right")
            hi = np.searchsorted(cuts + w, ya, side="right")
            sel = np.where(lo > hi, hi + 0.5, lo).astype(float)
        return np.asarray(self.function(quantity, 0, True)._imp_(ya, sel))

    def breaks(self, quantity: str) -> list[float]:
        """The jumps ``y*`` (m) at which ``quantity`` changes segment in :meth:`expr`.

        A quantity of one side (``r_right``, ``tan_left``, ``rise_right``, ...) changes only at the
        jumps of that side's own contact (where its rolling radius jumps by more than 0.1 um or the
        tangent of its contact angle by more than 1e-5: the other wheel's jumps leave them
        continuous to ~1e-9); ``roll``, ``z``, ``delta_r`` at every jump.
        """
        side = next((sd for sd in ("right", "left") if quantity.endswith("_" + sd)), None)
        jumps = [float(j) for j in self.table.jumps]
        if side is None or not jumps:
            return jumps
        lv, rv = self.table._left_vals, self.table._right_vals
        dr = np.abs(rv[f"r_{side}"] - lv[f"r_{side}"])
        dt = np.abs(rv[f"tan_{side}"] - lv[f"tan_{side}"])
        return [j for j, a, b in zip(jumps, dr, dt) if a > 1e-7 or b > 1e-5]

    def family(self, quantity: str) -> tuple[str, ...]:
        """The quantities whose pieces share ``quantity``'s knots (and so one search per evaluation):
        ``r_s``, ``tan_s``, ``rise_s`` and ``arm_s`` of one side ``s`` (they change segment at that
        side's jumps); ``z`` and ``roll`` (at every jump); any other quantity alone."""
        for fam in ((f"r_{sd}", f"tan_{sd}", f"rise_{sd}", f"arm_{sd}") for sd in ("right", "left")):
            if quantity in fam:
                return fam
        if quantity in ("z", "roll"):
            return ("z", "roll")
        return (quantity,)

    def _groups(self, quantity: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, c, offsets)``: the pieces of each group of segments between :meth:`breaks`.

        The knots are those of :meth:`segment_pieces` of every quantity of :meth:`family` (so the
        family shares them), the coefficients the cubic Hermite ones of ``quantity`` on them.
        Group ``g`` holds the pieces ``offsets[g] .. offsets[g + 1] - 1`` of ``c`` (``(n, 4)``,
        ``c0 + c1 s + c2 s^2 + c3 s^3`` with ``s = y - x[i]``, ``x[i]`` the start of piece ``i``;
        ``x[n]`` the end of the last).  Each group goes on beyond its ends, out to the table's,
        with one linear piece of its end value and slope (C1 there): what a frozen mode evaluates
        while a step straddles the jump before it is located.
        """
        segs = self.table.segments()
        y0, y1 = segs[0][0], segs[-1][1]
        cuts = self.breaks(quantity)
        fam = self.family(quantity)
        knots = [np.unique(np.concatenate([[p[0] for p in self.segment_pieces(q)[k]] + [self.segment_pieces(q)[k][-1][1]]
                                           for q in fam])) for k in range(len(segs))]
        groups: list[list] = [[]]
        for k, (lo, hi) in enumerate(segs):
            xs = knots[k]
            eps = 1e-12 * (hi - lo)
            inner = np.clip(xs, lo + eps, hi - eps)
            v = np.asarray(self._values(quantity, inner), dtype=float)
            d = np.asarray(self._values(quantity, inner, 1), dtype=float)
            h = np.diff(xs)
            c2 = (3 * (v[1:] - v[:-1]) / h - 2 * d[:-1] - d[1:]) / h
            c3 = (2 * (v[:-1] - v[1:]) / h + d[:-1] + d[1:]) / (h * h)
            groups[-1].extend((float(xs[i]), float(xs[i + 1]), (float(v[i]), float(d[i]), float(c2[i]), float(c3[i])))
                              for i in range(h.size))
            if any(abs(hi - cut) < 1e-15 for cut in cuts):
                groups.append([])
        xs_all: list = []
        cs: list = []
        offs = [0]
        for ps in groups:
            x0, _, (v0, d0, _, _) = ps[0]
            if x0 > y0:
                ps.insert(0, (y0, x0, (v0 - d0 * (x0 - y0), d0, 0.0, 0.0)))
            xa, xb, (c0, c1, c2, c3) = ps[-1]
            if xb < y1:
                hh = xb - xa
                ps.append((xb, y1, (c0 + hh * (c1 + hh * (c2 + hh * c3)), c1 + hh * (2 * c2 + 3 * c3 * hh), 0.0, 0.0)))
            xs_all.extend(q[0] for q in ps)
            cs.extend(q[2] for q in ps)
            offs.append(offs[-1] + len(ps))
        xs_all.append(y1)
        return np.array(xs_all), np.array(cs, dtype=float), np.array(offs, dtype=int)

    def _buckets(self, x: np.ndarray, offs: np.ndarray) -> dict[str, Any]:
        """The uniform-grid index of the pieces of :meth:`_groups` (``x``, ``offs``) for :meth:`index`'s C form.

        Group ``g``'s own pieces (without its linear continuations before and after, which only
        ``y`` beyond its own range ``[a_g, b_g)`` reaches) are ``f_g .. l_g``; the own pieces of all
        groups, in order, have increasing starts over the whole table.  Cells of width ``h``
        (``knot / 8``, at most 4096 cells) from the table's start ``y0``: ``B[k]`` is the last own
        piece that starts at or before cell ``k``'s left edge (less ``1e-9 h``, so that the C
        floor never lands past it; ``ncell + 1`` entries).  The piece of ``y`` in group ``g`` is
        then: the first piece below ``a_g``, the last from ``b_g`` on, else the last own piece
        that starts at or before ``y``, searched in ``max(B[k], f_g) .. min(B[k+1] + 1, l_g)``
        (bisection of those few: a cell holds one or two knots, up to ~30 where the pieces were
        halved toward a flange): the same piece as a binary search over the whole group.
        """
        ng = len(offs) - 1
        first = np.array([offs[g] + (1 if g > 0 else 0) for g in range(ng)], dtype=int)
        last = np.array([offs[g + 1] - 1 - (1 if g < ng - 1 else 0) for g in range(ng)], dtype=int)
        lo_own = x[first]
        hi_own = x[last + 1]
        y0, y1 = float(x[0]), float(x[-1])
        ncell = int(min(4096, max(1, math.ceil((y1 - y0) / (self.knot / 8.0)))))
        h = (y1 - y0) / ncell
        own = np.concatenate([np.arange(first[g], last[g] + 1) for g in range(ng)])
        edges = y0 + np.arange(ncell + 1) * h - 1e-9 * h
        pos = np.searchsorted(x[own], edges, side="right") - 1
        cell = own[np.clip(pos, 0, own.size - 1)]
        return {"first": first, "last": last, "lo": lo_own, "hi": hi_own, "y0": y0, "inv_h": 1.0 / h,
                "ncell": ncell, "cell": cell}

    def index(self, quantity: str, y: Any) -> sp.Expr:
        """The piece of :meth:`_groups` that ``y`` falls in, in the group the :meth:`selector` picks
        (a number; the same expression for the quantities of one :meth:`family`: one search).

        In C the piece is found on a uniform grid of cells (:meth:`_buckets`: one floor, one load
        and a bisection of the cell's one or few pieces) instead of a binary search of the group's ~350 pieces; the
        same piece (tested against the binary search of ``_imp_`` at every knot)."""
        y = sp.sympify(y)
        fam = self.family(quantity)
        key = ("index", fam)
        cache = self.__dict__.setdefault("_functions", {})
        if key not in cache:
            x, _, offs = self._groups(fam[0])
            ng = len(offs) - 1
            bk = self._buckets(x, offs)
            tag = hashlib.sha1(x.tobytes() + offs.tobytes() + C_FORM).hexdigest()[:10]

            def _imp_(yv, sv):
                ya, sa = np.broadcast_arrays(np.asarray(yv, dtype=float), np.asarray(sv, dtype=float))
                g = np.clip(np.floor(sa).astype(int), 0, ng - 1)
                out = np.zeros(ya.shape)
                for gg in np.unique(g):
                    sel = g == gg
                    i = np.searchsorted(x[offs[gg]:offs[gg + 1]], ya[sel], side="right") - 1
                    out[sel] = offs[gg] + np.clip(i, 0, offs[gg + 1] - offs[gg] - 1)
                return float(out) if out.ndim == 0 else out

            xs = [repr(float(v)) for v in x]
            os_ = [str(int(v)) for v in offs]
            def _ccode(self_, printer):
                return ("({ %s %s %s "
                        "const double y_ = (%s); int g_ = (int)(%s); int lo_; "
                        "if (g_ < 0) g_ = 0; if (g_ > %d) g_ = %d; %s(double)lo_; })"
                        % (_c_table(printer, "double", "X_", xs), _c_table(printer, "int", "O_", os_),
                           _c_grid_decls(printer, bk), printer._print(self_.args[0]), printer._print(self_.args[1]),
                           ng - 1, ng - 1, _c_grid_find(bk, "g_", "lo_")))

            cache[key] = type(f"wr_index_{fam[0]}_{tag}", (sp.Function,),
                              {"nargs": 2, "fdiff": lambda self_, argindex=1: sp.S.Zero, "_ccode": _ccode,
                               "is_real": True, "_imp_": staticmethod(_imp_), "__module__": __name__})
        return cache[key](y, self.selector(quantity, y))

    def selector(self, quantity: str, y: Any) -> sp.Expr:
        """The segment selector of ``quantity`` at ``y``: a ``Piecewise`` of numbers over :meth:`breaks`.

        ``g`` in group ``g`` (between break ``g`` and ``g + 1``); with a ``transfer`` band ``w``,
        ``g + 1/2`` over ``|y - y*_{g+1}| < w``.  Its conditions are the switching relations of the
        jumps; it holds no function call, so that the compiled code evaluates each quantity once,
        in the segment its mode selects.
        """
        y = sp.sympify(y)
        w = self.transfer
        cuts = self.breaks(quantity)
        if not self.located:
            return self._free_selector(quantity)(y) if cuts else sp.S.Zero
        branches = []
        for g, cut in enumerate(cuts):
            if w == 0.0:
                branches.append((sp.Integer(g), sp.StrictLessThan(y, sp.Float(cut))))
            else:
                branches.append((sp.Integer(g), sp.StrictLessThan(y, sp.Float(cut - w))))
                branches.append((sp.Rational(2 * g + 1, 2), sp.StrictLessThan(y, sp.Float(cut + w))))
        if not branches:
            return sp.S.Zero
        return sp.Piecewise(*branches, (sp.Integer(len(cuts)), sp.true))

    def _free_selector(self, quantity: str) -> type:
        """The :meth:`selector`'s value as a function of ``y`` computed in C (``located=False`` with a
        ``transfer`` band): no ``Piecewise``, so no switching relation; the band's blend is C1.

        In C, read from a grid of cells over the table where no band end falls in the cell, else
        counted over the band ends (the same value: tested at the ends and either side of them)."""
        cuts = tuple(self.breaks(quantity))
        key = ("select", cuts)
        cache = self.__dict__.setdefault("_functions", {})
        if key not in cache:
            w = self.transfer
            lo_c, hi_c = np.array(cuts) - w, np.array(cuts) + w

            def _imp_(yv):
                ya = np.asarray(yv, dtype=float)
                lo, hi = np.searchsorted(lo_c, ya, side="right"), np.searchsorted(hi_c, ya, side="right")
                out = np.where(lo > hi, hi + 0.5, lo).astype(float)
                return float(out) if out.ndim == 0 else out

            # a grid of cells over the table (as :meth:`_buckets`'): twice the selector's value in each
            # cell that no band end reaches (within 1e-9 of a cell), -1 in the others (the loop decides)
            segs = self.table.segments()
            y0, y1 = float(segs[0][0]), float(segs[-1][1])
            ncell = int(min(4096, max(1, math.ceil((y1 - y0) / (self.knot / 8.0)))))
            h = (y1 - y0) / ncell
            edges = y0 + np.arange(ncell + 1) * h
            ends = np.sort(np.concatenate([lo_c, hi_c]))
            first = np.searchsorted(ends, edges[:-1] - 1e-9 * h, side="left")
            past = np.searchsorted(ends, edges[1:] + 1e-9 * h, side="right")
            code = np.where(past > first, -1, np.round(2.0 * _imp_(0.5 * (edges[:-1] + edges[1:]))).astype(int))
            cells = [str(int(v)) for v in code]

            def _ccode(self_, printer):
                return ("({ %s %s %s "
                        "const double y_ = (%s); double s_ = -1.0; int k_; "
                        "if (y_ >= %r && y_ < %r) { k_ = (int)((y_ - %r) * %r); if (k_ > %d) k_ = %d; s_ = 0.5 * S_[k_]; } "
                        "if (!(s_ >= 0.0)) { s_ = 0.0; "
                        "for (k_ = 0; k_ < %d; ++k_) { if (y_ >= H_[k_]) s_ += 1.0; else { if (y_ >= L_[k_]) s_ += 0.5; break; } } } "
                        "s_; })" % (_c_table(printer, "double", "L_", list(map(repr, map(float, lo_c)))),
                                    _c_table(printer, "double", "H_", list(map(repr, map(float, hi_c)))),
                                    _c_table(printer, "int", "S_", cells), printer._print(self_.args[0]),
                                    y0, y1, y0, 1.0 / h, ncell - 1, ncell - 1, len(cuts)))

            tag = hashlib.sha1(repr((cuts, w, y0, y1, ncell)).encode() + C_FORM).hexdigest()[:10]
            cache[key] = type(f"wr_select_{tag}", (sp.Function,),
                              {"nargs": 1, "fdiff": lambda self_, argindex=1: sp.S.Zero, "_ccode": _ccode,
                               "is_real": True, "_imp_": staticmethod(_imp_), "__module__": __name__})
        return cache[key]

    def function(self, quantity: str, order: int = 0, segments: bool = False) -> type:
        r"""The sympy function class of ``quantity`` (its ``order``-th derivative in y).

        ``segments=False``: a function of ``y``, the pieces over the whole table (the jumps inside
        it).  ``segments=True``: a function of ``(y, s, i)``, ``s`` the :meth:`selector` and ``i``
        the :meth:`index`: piece ``i`` of :meth:`_groups` for an integer ``s``; for ``s = g + 1/2``
        the C1 blend :math:`f_g + (f_{g+1} - f_g) S(u)`, :math:`u = (y - y^*_{g+1} + w) / (2w)`,
        :math:`S(u) = u^2 (3 - 2u)` of the two neighbours (its derivatives by Leibniz' rule).

        Either is a :class:`sympy.Function` subclass whose derivative in ``y`` is the class of the
        next order (0 in ``s`` and ``i``), that evaluates numerically through ``_imp_``
        (``lambdify``, the linearisation) and prints as a C expression (GNU statement expression:
        static tables of the pieces, the polynomial in Horner form; NaN beyond the table).
        """
        key = (quantity, order, segments)
        cache = self.__dict__.setdefault("_functions", {})
        if key in cache:
            return cache[key]
        if segments:
            x, c, offs = self._groups(quantity)
            cuts = np.array(self.breaks(quantity), dtype=float)
        else:
            ps = self.pieces(quantity)
            x = np.array([p[0] for p in ps] + [ps[-1][1]])
            c = np.array([p[2] for p in ps], dtype=float)
            offs, cuts = np.array([0, len(ps)]), np.zeros(0)
        w = self.transfer if segments else 0.0
        ng = len(offs) - 1
        bk = self._buckets(x, offs) if segments and w > 0 else None     # the blend's search in the next group
        lo_y, hi_y = float(x[0]), float(x[-1])
        owner = self
        # a name fixed by the data (not Python's per-process hash): the build cache key stays stable
        tag = hashlib.sha1(quantity.encode() + x.tobytes() + c.tobytes() + repr((order, w)).encode()
                           + C_FORM).hexdigest()[:10]

        def piece(ya: np.ndarray, g: int) -> np.ndarray:
            """The piece of group ``g`` at ``ya`` (global index)."""
            i = np.searchsorted(x[offs[g]:offs[g + 1]], ya, side="right") - 1
            return offs[g] + np.clip(i, 0, offs[g + 1] - offs[g] - 1)

        def _imp_(yv, sv=0.0, iv=None):
            ya, sa = np.broadcast_arrays(np.asarray(yv, dtype=float), np.asarray(sv, dtype=float))
            out = np.full(ya.shape, np.nan)
            inside = (ya >= lo_y) & (ya <= hi_y)
            g0 = np.clip(np.floor(sa).astype(int), 0, ng - 1)
            for g in np.unique(g0[inside]):
                sel = inside & (g0 == g)
                yy = ya[sel]
                i0 = piece(yy, g)
                val = _poly_derivative(c[i0], yy - x[i0], order)
                band = sa[sel] > g
                if w > 0 and g + 1 < ng and np.any(band):
                    i1 = piece(yy, g + 1)
                    u = (yy - (cuts[g] - w)) / (2 * w)
                    blend = val + sum(math.comb(order, k) * (_poly_derivative(c[i1], yy - x[i1], order - k)
                                                             - _poly_derivative(c[i0], yy - x[i0], order - k))
                                      * _smoothstep(u, k) / (2 * w) ** k for k in range(order + 1))
                    val = np.where(band, blend, val)
                out[sel] = val
            return float(out) if out.ndim == 0 else out

        def fdiff(self_, argindex=1):
            if argindex != 1 or (order >= 3 and w == 0.0):
                return sp.S.Zero
            return owner.function(quantity, order + 1, segments)(*self_.args)

        xs = [repr(float(v)) for v in x]
        cs = [repr(float(v)) for v in c.ravel()]
        os_ = [str(int(v)) for v in offs]
        js = [repr(float(v - w)) for v in cuts] or ["0.0"]
        blend_fmt = ""
        if w > 0:
            terms = " + ".join(f"{math.comb(order, k)}.0 * (d_[1][{order - k}] - d_[0][{order - k}]) * ({S_C[k]})"
                               f" * {1.0 / (2 * w) ** k!r}" for k in range(min(order, 3) + 1))
            blend_fmt = ("if (s_ > g_ && g_ + 1 < %d) { %%s %%s %%s "
                         "int lo_; { const int G_ = g_ + 1; %%s} "
                         "{ const double t_ = y_ - X_[lo_]; const double *c_ = C_ + 4 * lo_; %s } "
                         "{ const double u_ = (y_ - J_[g_]) * %r; r_ = d_[0][%d] + %s; } } else "
                         % (ng, _c_derivatives(order).replace("d_[b_]", "d_[1]"), 1.0 / (2 * w), order, terms))

        def _ccode(self_, printer):
            arg = printer._print(self_.args[0])
            if segments:
                sel, idx = printer._print(self_.args[1]), printer._print(self_.args[2])
                find = "const int i_ = (int)(%s); const int g_ = (int)s_; " % idx
            else:
                sel = "0"
                find = ("int i_; { int lo_ = 0, hi_ = %d; while (hi_ - lo_ > 1) { const int m_ = (lo_ + hi_) >> 1; "
                        "if (y_ < X_[m_]) hi_ = m_; else lo_ = m_; } i_ = lo_; } " % len(c))
            blend_c = blend_fmt % (_c_table(printer, "double", "J_", js), _c_table(printer, "int", "O_", os_),
                                   _c_grid_decls(printer, bk), _c_grid_find(bk, "G_", "lo_")) if blend_fmt else ""
            return ("({ %s %s "
                    "const double y_ = (%s); const double s_ = (%s); double r_ = NAN; (void)s_; "
                    "if (y_ >= %r && y_ <= %r) { double d_[2][%d]; %s"
                    "{ const double t_ = y_ - X_[i_]; const double *c_ = C_ + 4 * i_; %s } "
                    "%sr_ = d_[0][%d]; } r_; })"
                    % (_c_table(printer, "double", "X_", xs), _c_table(printer, "double", "C_", cs),
                       arg, sel, lo_y, hi_y, order + 1, find,
                       _c_derivatives(order).replace("d_[b_]", "d_[0]"), blend_c, order))

        name = f"wr_{quantity}_{'g' if segments else 't'}{order}_{tag}"
        cls = type(name, (sp.Function,), {"nargs": 3 if segments else 1, "fdiff": fdiff, "_ccode": _ccode,
                                          "is_real": True, "_imp_": staticmethod(_imp_), "__module__": __name__})
        cache[key] = cls
        return cls

    def expr(self, quantity: str, y: Any) -> sp.Expr:
        r"""The tabulated ``quantity`` at the sympy expression ``y``.

        With ``located`` (the default) and jumps of the quantity in the table: ``F(y, s(y), i)``,
        ``s`` the :meth:`selector` (a ``Piecewise`` of numbers whose conditions ``y < y*`` are the
        switching relations of the jumps, located as events: ``docs/events.md``), ``i`` the
        :meth:`index` (one search, shared by the quantities of a :meth:`family`) and ``F``
        the :meth:`function` of the segments: the table's values on each side of a jump, exact (at
        ``y = y*`` itself the value after it, as the table gives it), and with a ``transfer``
        band ``w > 0`` the C1 blend of the two sides over ``|y - y*| < w``.  ``located=False``:
        the same with the selector computed in C (no switching relation) when there is a band,
        else the whole table's function of ``y``; the jumps are not located.
        """
        y = sp.sympify(y)
        if not self.breaks(quantity) or not (self.located or self.transfer):
            return self.function(quantity)(y)
        return self.function(quantity, 0, True)(y, self.selector(quantity, y), self.index(quantity, y))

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
        jumps, where the rolling radius is not (two contact points touch at once); its slope is
        the side's ``tan(delta)`` near the centre and departs from it toward the flange (it is
        the two-wheel contact's, at the table's roll).  A diagnostic of the table (and a vertical
        contact for a model with one wheel per rail and no wheelset roll): the freight and DMU
        cars use :meth:`approach`, whose one potential also gives the lateral normal force and a
        symmetric stiffness; a vertical deflection from ``Delta r`` would jump at the jumps.
        """
        self._side(side)
        return self.expr(f"rise_{side}", y) - sp.Float(self.h0[side])

    def tan_angle(self, side: str, y: Any) -> sp.Expr:
        """``tan`` of the contact angle of ``side``."""
        self._side(side)
        return self.expr(f"tan_{side}", y)

    def centre_rise(self, y: Any) -> sp.Expr:
        """The wheelset centre's rise ``h_c(y) = -(z(y) - z(0))`` on the rigid contact (m, up).

        Continuous at the jumps (both contact points touch there), its slope not; the
        :meth:`approach` linearises about it.  Not the per-wheel :meth:`rise`."""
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
        return -(sp.sympify(rise) - self.centre_rise(y)) - s * self.arm(side, y) * (sp.sympify(roll) - self.expr("roll", y))

    def wheel_forces(self, side: str, y: Any, Q: Any, xi_x: Any, xi_y: Any, *, f11: Any, f22: Any,
                     mu: Any = 0.3, law: str = "polach", saturation_creepage: tuple[Any, Any] | None = None,
                     saturation_load: Any = None) -> dict[str, sp.Expr]:
        r"""The forces on one wheel (module docstring): ``{"Fx", "Fy", "Yn", "N", "Y", "YQ", "tan"}``.

        ``Fx`` acts along the longitudinal creep direction, ``Fy`` (creep) and ``Yn`` (normal
        force) laterally, toward +y; ``Y = Fy + Yn`` is the lateral force of the rail on the wheel
        and ``YQ = -s Y / Q`` its derailment quotient, positive when the rail pushes the wheel
        toward the track centre (a flanging wheel).  In a model whose vertical contact is
        :meth:`approach`, ``Yn`` comes with that element: load the wheel with ``Fx`` and ``Fy``
        and keep ``Yn``, ``Y``, ``YQ`` for outputs.

        ``law="saturated"``: Kalker's linear forces ``-f11 xi_x``, ``-f22 xi_y`` times the
        :func:`creep_saturation` factor ``varepsilon(beta)``,

        .. math::
            \beta = \frac{b^2}{\sqrt{b^2 + \beta_0^2}}, \qquad b^2 = \frac{(f_{11}\,\zeta_x)^2 + (f_{22}\,\zeta_y)^2}{(\mu N_s)^2},

        ``(zeta_x, zeta_y)`` = ``saturation_creepage`` (default ``(xi_x, xi_y)``), ``N_s`` =
        ``saturation_load`` (default ``N``), ``beta_0`` = :data:`BETA_0` (smooth at zero creepage,
        where ``varepsilon = 1`` exactly: the linearisation is Kalker's; ``beta`` departs from
        ``b`` by ``beta_0^2 / (2 b)``, so the saturated force exceeds ``mu N`` by at most 6e-8 of it).  A model whose creepage
        holds a massless coordinate's rate gives the saturation a creepage without it (and a load
        without rates), so that the force stays linear in that rate, with the positive slope
        ``varepsilon f``: the derivation solves the half-DOF equations as a linear system.
        """
        s = self._side(side)
        if law not in ("polach", "kalker", "saturated"):
            raise TrackError(f"ProfileContact: law must be 'polach', 'kalker' or 'saturated', got {law!r}")
        if law != "saturated" and (saturation_creepage is not None or saturation_load is not None):
            raise TrackError("ProfileContact: saturation_creepage and saturation_load are for law='saturated' only")
        tan = self.tan_angle(side, y)
        cos = 1 / sp.sqrt(1 + tan ** 2)
        N = Q / cos
        if law == "polach":
            from lagrange_gen.components.polach_creep import polach_force

            Fx = -polach_force(xi_x, N, mu, f11)
            Fc = -polach_force(xi_y, N, mu, f22)
        else:
            Fx, Fc = -f11 * xi_x, -f22 * xi_y
        if law == "saturated":
            sx, sy = (xi_x, xi_y) if saturation_creepage is None else saturation_creepage
            Ns = N if saturation_load is None else saturation_load
            b2 = ((f11 * sx) ** 2 + (f22 * sy) ** 2) / (mu * Ns) ** 2
            beta = b2 / sp.sqrt(b2 + BETA_0 ** 2)
            sat = creep_saturation(beta)
            Fx, Fc = sat * Fx, sat * Fc
        Fy = Fc * cos
        Yn = -s * Q * tan
        return {"Fx": Fx, "Fy": Fy, "Yn": Yn, "N": N, "Y": Fy + Yn, "YQ": -s * (Fy + Yn) / Q, "tan": tan}
