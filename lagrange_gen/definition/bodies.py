"""Rigid bodies and markers on top of the model-file interface.

A :class:`Body` declares the mass, the inertia tensor and the coordinates of one rigid
body of a :class:`~lagrange_gen.definition.model.Model` and adds its kinetic energy (and, when given a
gravity vector, its gravitational potential) to the model's energies.  Points fixed on a body,
on the ground or moving with an input (a track) are :class:`Point` objects with a position,
velocity and acceleration in global axes; :func:`deflection` turns two points and a direction
into the deflection of a :meth:`Model.element <lagrange_gen.definition.model.Model.element>`
(``model.element(name, between=(a, b), direction="z", ...)``).

Conventions
-----------
* Global axes are whatever right-handed frame the model file uses (z up or z down); the body's
  reference point is its **centre of mass**, and its axes are its principal axes at rest.
* A body's translation slots ``x, y, z`` are the displacement of its centre of mass from the
  rest position ``at``; its rotation slots ``roll, pitch, yaw`` turn about x, y and z.
* Finite rotations (``small_angles=False``) are the Tait-Bryan z-y-x sequence: yaw about the
  global z, then pitch about the once-turned y, then roll about the twice-turned x, so
  ``R = Rz(yaw) Ry(pitch) Rx(roll)`` maps body axes to global axes, and the angular velocity
  in body axes is ``w = (roll' - yaw' sin(pitch), pitch' cos(roll) + yaw' sin(roll) cos(pitch),
  yaw' cos(roll) cos(pitch) - pitch' sin(roll))``.
* Small angles (``small_angles=True``, the default) use the linearised rotation
  ``R = I + [a]x`` with ``a = (roll, pitch, yaw)`` and ``w = a'``: a body-fixed point ``r`` moves
  by ``(x + pitch r_z - yaw r_y, y + yaw r_x - roll r_z, z + roll r_y - pitch r_x)``.  This is
  the linearisation of the finite form at zero angles (same mass matrix and stiffness at q = 0).
"""
from __future__ import annotations

import weakref
from typing import Callable, Mapping, Sequence

import sympy as sp
from sympy.core.function import AppliedUndef

from lagrange_gen.common.errors import ModelError
from lagrange_gen.common.numbers import check_finite_expr
from lagrange_gen.definition.model import T, Model, check_name

__all__ = ["Body", "Point", "ground", "deflection", "connect", "element_deflection", "bodies_of", "rotation_matrix",
           "angular_velocity", "SLOTS"]

SLOTS = ("x", "y", "z", "roll", "pitch", "yaw")
_AXES = {"x": 0, "y": 1, "z": 2}
_BODIES: "weakref.WeakKeyDictionary[Model, dict[str, Body]]" = weakref.WeakKeyDictionary()


def _vec(v, where: str) -> sp.Matrix:
    """A 3 x 1 sympy column from a 3-sequence (or a Matrix)."""
    try:
        items = list(v)
    except TypeError:
        raise ModelError(f"{where}: expected three components (x, y, z), got {v!r}") from None
    if len(items) != 3:
        raise ModelError(f"{where}: expected three components (x, y, z), got {len(items)}")
    out = []
    for axis, c in zip("xyz", items):
        try:
            e = sp.sympify(c)
        except (sp.SympifyError, TypeError) as exc:
            raise ModelError(f"{where}: the {axis} component is not a sympy expression ({exc})") from None
        if not isinstance(e, sp.Expr):
            raise ModelError(f"{where}: the {axis} component is {c!r}, not a number or a scalar expression; give "
                             f"the three components one each, as (x, y, z) or point(x, y, z)")
        out.append(check_finite_expr(e, f"{where}: the {axis} component"))
    return sp.Matrix(out)


def _rest(expr):
    """``expr`` with every coordinate and input (functions of t) set to zero: the rest value."""
    return sp.sympify(expr).xreplace({f: 0 for f in sp.sympify(expr).atoms(AppliedUndef)})


def rotation_matrix(roll, pitch, yaw, small_angles: bool = False) -> sp.Matrix:
    """Rotation matrix from body axes to global axes.

    ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (Tait-Bryan z-y-x), or for small angles its
    linearisation ``I + [a]x`` with ``a = (roll, pitch, yaw)`` and ``[a]x b = a x b``.
    """
    if small_angles:
        return sp.Matrix([[1, -yaw, pitch], [yaw, 1, -roll], [-pitch, roll, 1]])
    cr, sr, cp, spp, cy, sy = sp.cos(roll), sp.sin(roll), sp.cos(pitch), sp.sin(pitch), sp.cos(yaw), sp.sin(yaw)
    rz = sp.Matrix([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = sp.Matrix([[cp, 0, spp], [0, 1, 0], [-spp, 0, cp]])
    rx = sp.Matrix([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz * ry * rx


def angular_velocity(roll, pitch, yaw, small_angles: bool = False) -> sp.Matrix:
    """Angular velocity in body axes of the z-y-x sequence (``a'`` for small angles).

    ``w = (roll' - yaw' sin(pitch), pitch' cos(roll) + yaw' sin(roll) cos(pitch),
    yaw' cos(roll) cos(pitch) - pitch' sin(roll))``, i.e. the axial vector of ``R^T R'``.
    """
    dr, dp, dy = (sp.diff(a, T) for a in (roll, pitch, yaw))
    if small_angles:
        return sp.Matrix([dr, dp, dy])
    return sp.Matrix([dr - dy * sp.sin(pitch),
                      dp * sp.cos(roll) + dy * sp.sin(roll) * sp.cos(pitch),
                      dy * sp.cos(roll) * sp.cos(pitch) - dp * sp.sin(roll)])


class Point:
    """A point (marker) with a position in global axes.

    Parameters
    ----------
    position : 3-sequence of sympy expressions
        Global position ``r(q, inputs, t)``: constants for a ground point, inputs for a point
        moved by a known input (a track), coordinates for a point on a body.
    name : str, optional
        For messages and default output names.
    body : Body, optional
        The body the point is fixed on (set by :meth:`Body.point`).

    Attributes
    ----------
    position, displacement, velocity, acceleration : sympy 3 x 1 Matrix
        ``r``, ``u = r - r_rest`` (the rest position has every coordinate and input at zero),
        ``r'`` and ``r''``.
    """

    def __init__(self, position, name: str = "", body: "Body | None" = None) -> None:
        self.position = _vec(position, f"point {name or ''}".strip())
        self.name = name
        self.body = body
        self.rest = self.position.applyfunc(_rest)

    def _memo(self, kind: str, compute: Callable[[], sp.Matrix]) -> sp.Matrix:
        """``compute()``, kept until :attr:`position` changes; a copy is returned (Matrices are mutable)."""
        key = (tuple(self.position), tuple(self.rest))
        memo = self.__dict__.setdefault("_memos", {})
        hit = memo.get(kind)
        if hit is None or hit[0] != key:
            hit = memo[kind] = (key, compute())
        return hit[1].copy()

    @property
    def displacement(self) -> sp.Matrix:
        """``u = r - r_rest``: the displacement from the rest position."""
        return self._memo("u", lambda: (self.position - self.rest).applyfunc(sp.expand))

    @property
    def translation(self) -> dict[str, sp.Expr]:
        """``{"x": u_x, "y": u_y, "z": u_z}``: the displacement as :class:`Body` coordinate slots."""
        return dict(zip("xyz", self.displacement))

    @property
    def velocity(self) -> sp.Matrix:
        """``r'`` in global axes."""
        # element-wise: Matrix.diff goes through sympy's array-derivative machinery, ~10x slower
        return self._memo("v", lambda: self.position.applyfunc(lambda e: e.diff(T)))

    @property
    def acceleration(self) -> sp.Matrix:
        """``r''`` in global axes."""
        return self._memo("a", lambda: self.position.applyfunc(lambda e: e.diff(T, 2)))

    def __repr__(self) -> str:
        on = f" on {self.body.name}" if self.body is not None else ""
        return f"Point({self.name or '?'}{on}: {list(self.position)})"


def ground(x=0, y=0, z=0, name: str = "ground") -> Point:
    """A fixed point of the ground at ``(x, y, z)``; give inputs for a moving (track) point."""
    return Point((x, y, z), name)


class Body:
    """A rigid body of ``model``: mass, inertia, coordinates; adds its energies to the model.

    Kinetic energy ``T = m v_c.v_c / 2 + w.J w / 2`` (``v_c`` the centre-of-mass velocity,
    ``w`` the angular velocity in body axes, ``J`` the inertia tensor about the centre of mass
    in body axes); gravitational potential ``V = -m g.u_c`` (``g`` the gravity vector,
    ``u_c`` the centre-of-mass displacement).  Both are added to ``model.kinetic_energy`` and
    ``model.potential_energy`` (sums: terms set before stay; add hand-written terms later with
    ``+=``, since assigning ``=`` would replace the bodies' terms).

    Parameters
    ----------
    model : Model
        The model the body belongs to.
    name : str
        A valid identifier, unique among the model's bodies (it names default outputs).
    mass : sympy expression
        The mass (a parameter expression; refused when negative at the parameter defaults).
    inertia : 3-sequence or 3 x 3
        Principal moments ``(Ixx, Iyy, Izz)`` or the full symmetric tensor in body axes, about
        the centre of mass.  A moment whose rotation slot is absent may be 0.
    coords : mapping
        Any subset of ``x, y, z, roll, pitch, yaw``, each a declared coordinate or an
        expression in coordinates, inputs and parameters (e.g. a constrained combination);
        an absent slot is 0.
    small_angles : bool
        Linearised rotation (default) or finite Tait-Bryan z-y-x rotations (module docstring).
    at : 3-sequence
        Rest position of the centre of mass in global axes (default the origin).
    gravity : 3-sequence, optional
        Gravity acceleration vector in global axes, e.g. ``(0, 0, -g)`` with z up; none by
        default (deflections then count from the static equilibrium).
    add : bool
        Add the energies to the model now (default); else call :meth:`add_to` later.
    """

    def __init__(self, model: Model, name: str, mass, inertia, coords: Mapping | None = None, *,
                 small_angles: bool = True, at: Sequence = (0, 0, 0), gravity: Sequence | None = None,
                 add: bool = True) -> None:
        if not isinstance(model, Model):
            raise ModelError(f"body {name!r}: the first argument must be the Model, got {type(model).__name__}")
        check_name(name, "body")
        registry = _BODIES.setdefault(model, {})
        if name in registry:
            raise ModelError(f"body name {name!r} is already used by another body of model {model.name!r}")
        self.model, self.name, self.small_angles = model, name, bool(small_angles)
        where = f"body {name!r}"
        self.mass = model._checked(mass, f"{where} mass")
        self._check_nonnegative(self.mass, f"{where}: the mass")
        self.inertia = self._inertia(inertia, where)
        coords = dict(coords or {})
        bad = sorted(set(coords) - set(SLOTS), key=str)
        if bad:
            raise ModelError(f"{where}: unknown coordinate slot(s) {', '.join(map(repr, bad))}; the slots are "
                             f"{', '.join(SLOTS)} (translations of the centre of mass, rotations about x, y, z)")
        self.coords: dict[str, sp.Expr] = {}
        for slot in SLOTS:
            e = model._checked(coords.get(slot, 0), f"{where} coordinate slot {slot!r}")
            model._position_only(e, f"{where}: its slot {slot!r}", "of (q, inputs, t)")
            self.coords[slot] = e
        self.at = _vec(at, f"{where} rest position 'at'")
        for c in self.at:
            model._checked(c, f"{where} rest position 'at'")
        self.gravity = None if gravity is None else _vec(gravity, f"{where} gravity")
        if self.gravity is not None:
            for c in self.gravity:
                model._checked(c, f"{where} gravity")
        angles = [self.coords[s] for s in ("roll", "pitch", "yaw")]
        self.R = rotation_matrix(*angles, small_angles=self.small_angles)
        self.omega = angular_velocity(*angles, small_angles=self.small_angles)
        self.centre = Point(self.at + sp.Matrix([self.coords[s] for s in "xyz"]), f"{name}_cg", self)
        v = self.centre.velocity
        self.kinetic_energy = ((self.mass * v.dot(v) + (self.omega.T * self.inertia * self.omega)[0, 0]) / 2)
        self.potential_energy = (sp.S.Zero if self.gravity is None
                                 else -self.mass * self.gravity.dot(self.centre.displacement))
        self.added = False
        registry[name] = self
        if add:
            self.add_to(model)

    # ----------------------------------------------------------------- checks
    def _defaults(self, expr) -> dict:
        """``{parameter: sympy Float default}`` of the parameters in ``expr``, for numeric checks."""
        defaults = self.model.defaults
        return {k: sp.Float(defaults[k]) for k in sp.sympify(expr).free_symbols if k in defaults}

    def _check_nonnegative(self, expr: sp.Expr, what: str) -> None:
        """Refuse a quantity that is negative at the parameter defaults."""
        val = expr.xreplace(self._defaults(expr))
        if val.is_number and val.is_real and float(val) < 0:
            raise ModelError(f"{what} {expr} is negative ({float(val):g} at the parameter defaults)")

    def _inertia(self, inertia, where: str) -> sp.Matrix:
        """The 3 x 3 inertia tensor from principal moments or a full tensor, checked."""
        try:
            J = sp.Matrix(inertia)
        except (TypeError, ValueError, sp.SympifyError) as exc:
            raise ModelError(f"{where}: inertia must be (Ixx, Iyy, Izz) or a 3 x 3 tensor ({exc})") from None
        if J.shape in ((3, 1), (1, 3)):
            J = sp.diag(*J)
        if J.shape != (3, 3):
            raise ModelError(f"{where}: inertia must be (Ixx, Iyy, Izz) or a 3 x 3 tensor, got shape {J.shape}")
        for k in range(9):
            J[k] = self.model._checked(J[k], f"{where} inertia")
            if J[k].atoms(AppliedUndef):
                raise ModelError(f"{where}: the inertia must be a parameter expression, not depend on coordinates or inputs")
        asym = [(i, j) for i in range(3) for j in range(i + 1, 3) if sp.simplify(J[i, j] - J[j, i]) != 0]
        if asym:
            i, j = asym[0]
            raise ModelError(f"{where}: the inertia tensor is not symmetric: J[{i}][{j}] = {J[i, j]} but "
                             f"J[{j}][{i}] = {J[j, i]}")
        for k, ax in enumerate("xyz"):
            self._check_nonnegative(J[k, k], f"{where}: the moment of inertia about {ax}")
        num = J.xreplace(self._defaults(J))
        if all(c.is_number for c in num):
            import numpy as np
            ev = np.linalg.eigvalsh(np.array(num, dtype=float))
            if ev.min() < -1e-9 * max(1.0, abs(ev).max()):
                raise ModelError(f"{where}: the inertia tensor is not positive semi-definite at the parameter "
                                 f"defaults (eigenvalues {', '.join(f'{e:g}' for e in ev)})")
        return J

    # ----------------------------------------------------------------- use
    def add_to(self, model: Model | None = None) -> None:
        """Add ``T`` and ``V`` of the body to the model's energies (once)."""
        model = model or self.model
        if model is not self.model:
            raise ModelError(f"body {self.name!r} belongs to model {self.model.name!r}, not {model.name!r}")
        if self.added:
            raise ModelError(f"body {self.name!r} has already been added to model {model.name!r}")
        model.kinetic_energy = model.kinetic_energy + self.kinetic_energy
        if self.potential_energy != 0:
            model.potential_energy = model.potential_energy + self.potential_energy
        self.added = True

    def point(self, x=0, y=0, z=0, name: str = "") -> Point:
        """The body-fixed point at ``(x, y, z)`` in body axes from the centre of mass.

        Its global position is ``at + (x, y, z)_slots + R r``.
        """
        r = _vec((x, y, z), f"body {self.name!r} point")
        return Point(self.centre.position + self.R * r, name or f"{self.name}_point", self)

    def axis(self, direction) -> sp.Matrix:
        """A body-fixed unit direction ('x', 'y', 'z' or a vector in body axes) in global axes.

        For small angles the rest direction is returned (the linearised form: deflections and
        accelerations along body axes are then linear).
        """
        e = _unit(direction, f"body {self.name!r} axis")
        return e if self.small_angles else self.R * e

    def angle(self, slot: str) -> sp.Expr:
        """The expression in rotation slot 'roll', 'pitch' or 'yaw'."""
        if slot not in ("roll", "pitch", "yaw"):
            raise ModelError(f"body {self.name!r}: angle slot must be 'roll', 'pitch' or 'yaw', got {slot!r}")
        return self.coords[slot]

    def acceleration_output(self, name: str, point=None, direction="z") -> sp.Expr:
        """Declare output ``name``: the acceleration of ``point`` (default the centre) along ``direction``.

        ``point`` may be a :class:`Point` or body coordinates ``(x, y, z)``; ``direction`` as in
        :func:`deflection` (a body-fixed axis is ``(body, "z")``).  Returns the expression.
        """
        if point is None:
            point = self.centre
        elif not isinstance(point, Point):
            point = self.point(*point)
        n = _direction(direction, f"output {name!r}")
        expr = sp.expand(n.dot(point.acceleration))
        self.model.output(name, expr)
        return expr

    def __repr__(self) -> str:
        used = ", ".join(s for s in SLOTS if self.coords[s] != 0)
        return f"Body({self.name}: {used or 'no coordinates'}, {'small' if self.small_angles else 'finite'} angles)"


def _unit(direction, where: str) -> sp.Matrix:
    """Unit vector from 'x'/'y'/'z' (also '-x' ...) or a 3-vector."""
    if isinstance(direction, str):
        sign, ax = (-1, direction[1:]) if direction.startswith("-") else (1, direction)
        if ax not in _AXES:
            raise ModelError(f"{where}: direction {direction!r} is not 'x', 'y', 'z' (or '-x', '-y', '-z'), "
                             f"(body, 'x'|'y'|'z') or a vector")
        e = sp.zeros(3, 1)
        e[_AXES[ax]] = sign
        return e
    v = _vec(direction, where)
    norm = sp.sqrt(v.dot(v))
    if norm == 0:
        raise ModelError(f"{where}: the direction vector is zero")
    return v if norm == 1 else v / norm


def _direction(direction, where: str) -> sp.Matrix:
    """Global unit direction from 'x'/'y'/'z', a vector, or ``(body, axis)`` (body-fixed)."""
    if isinstance(direction, tuple) and len(direction) == 2 and isinstance(direction[0], Body):
        return direction[0].axis(direction[1])
    return _unit(direction, where)


def deflection(a, b, direction) -> sp.Expr:
    """Deflection ``d = n.(u_a - u_b)`` of point ``a`` relative to point ``b`` along ``direction``.

    ``u`` is a point's displacement from rest (so ``d = 0`` at rest), ``n`` the unit direction:
    'x', 'y', 'z' or a vector in global axes, or ``(body, 'z')`` along a body-fixed axis
    (``n = R e`` for finite rotations, ``e`` for small angles).  A point may be a :class:`Point`
    or a fixed ground position ``(x, y, z)``.  With ``d = z_a - z_b`` a positive element force
    pushes ``a`` towards ``-n`` and ``b`` towards ``+n``.
    """
    pa = a if isinstance(a, Point) else ground(*_vec(a, "between: first point"))
    pb = b if isinstance(b, Point) else ground(*_vec(b, "between: second point"))
    n = _direction(direction, "element direction")
    return sp.expand(n.dot(pa.displacement - pb.displacement))


def connect(model: Model, name: str, a, b, direction, stiffness=None, damping=None,
            force: Callable | sp.Expr | None = None) -> sp.Expr:
    """``model.element(name, deflection(a, b, direction), ...)``; returns the element's force."""
    return model.element(name, deflection(a, b, direction), stiffness=stiffness, damping=damping, force=force)


def bodies_of(model: Model) -> dict[str, Body]:
    """The bodies declared on ``model`` by name, in declaration order."""
    return dict(_BODIES.get(model, {}))


def element_deflection(name: str, given, between, direction) -> sp.Expr:
    """The deflection of ``model.element(name, between=(a, b), direction=...)``, checked."""
    if given is not None:
        raise ModelError(f"element {name!r}: give either deflection= or between=(a, b) with direction=, not both")
    if between is None or direction is None:
        raise ModelError(f"element {name!r}: between=(point_a, point_b) needs direction= ('x', 'y', 'z', "
                         f"(body, 'z') or a vector), and direction= needs between=")
    try:
        a, b = between
    except (TypeError, ValueError):
        raise ModelError(f"element {name!r}: between= must be a pair (point_a, point_b), got {between!r}") from None
    if a is b:
        raise ModelError(f"element {name!r}: between= names the same point twice ({a!r}): an element between a point "
                         f"and itself never deflects; give two different points")
    return deflection(a, b, direction)


def _register() -> None:
    """Let ``Model.element(between=...)`` reach :func:`element_deflection` (Model does not import bodies)."""
    from lagrange_gen.definition import model as _model

    _model._BETWEEN_DEFLECTION = element_deflection


_register()
