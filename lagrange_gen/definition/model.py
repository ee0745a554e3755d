"""The model definition stage: :class:`Model`, the object a model file builds.

A model collects generalised coordinates, parameters (with SI defaults),
known inputs, energies, named elements, loads, holonomic constraints and
outputs.  Nothing is derived here; :func:`lagrange_gen.derivation.derive` turns a model
into equations of motion.  Every definition is checked when it is made, so a
mistake is reported at the line of the model file that made it.
"""
from __future__ import annotations

import keyword
import re
from dataclasses import dataclass
from types import MappingProxyType
from typing import Callable, Iterable, Mapping, Sequence

import sympy as sp
from sympy.core.function import AppliedUndef

from lagrange_gen.common.errors import ModelError
from lagrange_gen.common.numbers import check_finite_expr, finite
from lagrange_gen.definition.params import law_requirements, warn_negative_damping
from lagrange_gen.definition.params import si_bounds as _si_bounds
from lagrange_gen.definition.quadratic import QuadraticForm, parse_matrix
from lagrange_gen.definition.implicit import ConstraintForce, ImplicitConstraint, ImplicitConstraintsMixin
from lagrange_gen.definition.symbolic import dependence
from lagrange_gen.definition.units import si_factor

__all__ = ["Model", "Element", "Load", "Parameter", "ElementForce", "ConstraintForce", "ImplicitConstraint",
           "check_name", "MAX_MODEL_NAME"]

_IDENT = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_RESERVED = {"t"}

#: The time symbol, ``sympy.physics.vector.dynamicsymbols._t`` (a plain ``Symbol('t')``); built here
#: so that loading a model does not import sympy.physics (and with it sympy.physics.units).
T = sp.Symbol("t")


class ElementForce(sp.Function):
    """Placeholder for the force of a named element inside an output expression.

    ``model.force_of("sec")`` returns ``ElementForce(Symbol("sec"))``; it is
    replaced by the element's total force ``k d + c d' + F(d, d')`` when the
    equations are derived, so elements may be defined after the output.
    """

    nargs = 1

    @classmethod
    def eval(cls, arg):  # noqa: D102 - sympy hook
        return None

    def _latex(self, printer):  # pragma: no cover - cosmetic
        return r"F_{\mathrm{%s}}" % self.args[0].name

    def _sympystr(self, printer):
        return f"force_of({self.args[0].name})"


@dataclass
class Parameter:
    """A model parameter: its symbol, SI default, unit as given and fit settings."""

    symbol: sp.Symbol
    value: float
    unit: str | None = None
    free: bool = False
    bounds: tuple[float, float] | None = None
    description: str = ""


@dataclass
class Element:
    """A named connection acting on a deflection ``d(q, inputs, t)``.

    Its force is ``F = k d + c d' + f(d, d')`` and acts to reduce ``d``:
    the generalised force is ``Q_i = -F * dd/dq_i``.  ``law`` holds ``f`` as an
    expression in the two placeholder symbols ``law_args = (d, v)``.
    """

    name: str
    deflection: sp.Expr
    stiffness: sp.Expr | None = None
    damping: sp.Expr | None = None
    law: sp.Expr | None = None
    law_args: tuple[sp.Symbol, sp.Symbol] | None = None


@dataclass
class Load:
    """A named applied force ``F`` acting along a displacement ``r(q)``: ``Q_i = F dr/dq_i``."""

    name: str
    along: sp.Expr
    force: sp.Expr


MAX_MODEL_NAME = 64
"""Longest model name: it becomes ``<name>_<12 hex>`` plus an extension suffix, a file name."""


def check_name(name, what: str, *, max_length: int | None = None, reserved: bool = True) -> None:
    """Refuse a name that cannot become a Python/C identifier and a file name.

    One rule for every name of a model (the model itself, coordinates, parameters,
    inputs, elements, loads, outputs): an ASCII identifier that starts with a letter
    (letters, digits and '_', e.g. 'theta_c' or 'z_K11'), not a Python keyword.

    Parameters
    ----------
    name : str
        The name to check.
    what : str
        What it names ('model', 'coordinate', ...), for the message.
    max_length : int, optional
        The longest allowed name.
    reserved : bool
        Also refuse the names reserved in a model's namespace (``t``).

    Raises
    ------
    ModelError
        Saying which name and why.
    """
    if not isinstance(name, str) or not _IDENT.fullmatch(name):
        why = ""
        if isinstance(name, str) and name and not name.isascii():
            why = " (non-ASCII characters: names become C and Python identifiers and file names)"
        raise ModelError(
            f"{what} name {name!r} is not usable{why}: names must be valid Python identifiers in ASCII that "
            f"start with a letter (letters A-Z/a-z, digits and '_', e.g. 'theta_c' or 'z_K11')"
        )
    if keyword.iskeyword(name):
        raise ModelError(f"{what} name {name!r} is a Python keyword; choose another name")
    if reserved and name in _RESERVED:
        raise ModelError(f"{what} name {name!r} is reserved for the time symbol (model.t); choose another name")
    if max_length is not None and len(name) > max_length:
        raise ModelError(
            f"{what} name {name[:20]!r}... is {len(name)} characters long; at most {max_length} are allowed "
            f"(it names the generated module file)"
        )


_check_name = check_name


def _terms(terms) -> str:
    """'the term X' / 'the terms X, Y' for messages (at most three shown)."""
    terms = list(terms)
    shown = ", ".join(str(x) for x in terms[:3]) + (", ..." if len(terms) > 3 else "")
    return f"the term{'s' if len(terms) > 1 else ''} {shown}"



#: ``element_deflection(name, given, between, direction)`` of :mod:`lagrange_gen.definition.bodies`,
#: registered there on import (bodies build on Model, so Model does not import them).
_BETWEEN_DEFLECTION = None

class Model(ImplicitConstraintsMixin):
    """A lumped-parameter mechanical model described by energies and elements.

    Lagrange's equations of the second kind with Rayleigh dissipation,
    ``d/dt(dT/dq') - dT/dq + dV/dq + dD/dq' = Q``, are derived from it by
    :func:`lagrange_gen.derivation.derive`.

    Parameters
    ----------
    name : str
        An ASCII identifier of at most 64 characters (see :func:`check_name`); it names
        the generated module.
    description : str, optional
        One line saying what the model is.

    Attributes
    ----------
    check_mass : bool
        Whether :func:`lagrange_gen.derivation.derive` checks the mass matrix numerically (default
        True).  A model file may set ``model.check_mass = False`` when its mass matrix is
        singular where the check looks and the motion never goes there.
    """

    def __init__(self, name: str, description: str = "") -> None:
        check_name(name, "model", max_length=MAX_MODEL_NAME, reserved=False)
        self.name = name
        self.description = description
        self.t: sp.Symbol = T
        self._names: dict[str, str] = {}
        self._params: dict[str, Parameter] = {}
        self._coords: list[sp.Function] = []
        self._inputs: list[sp.Function] = []
        self.intersample: dict[str, str] = {}  # input name -> "zoh" | "foh" | "spline" (declared ones)
        self._kinetic: sp.Expr = sp.S.Zero
        self._potential: sp.Expr = sp.S.Zero
        self._dissipation: sp.Expr = sp.S.Zero
        self.elements: dict[str, Element] = {}
        self.loads: dict[str, Load] = {}
        self._constraints: list[tuple[sp.Function, sp.Expr]] = []
        self._implicit: dict[str, ImplicitConstraint] = {}
        self.outputs: dict[str, sp.Expr] = {}
        self._quadratic: list[QuadraticForm] = []
        #: ``(expression, what, strict)``: parameter expressions the model needs > 0 (strict) or >= 0 (a
        #: component quantity given as a parameter); checked at the defaults here, at run time by
        #: lagrange_gen.definition.params
        self.requirements: list[tuple[sp.Expr, str, bool]] = []
        #: ``(t_max, what)``: the latest time (a parameter expression, s) a run may reach, and why (a
        #: moving contact leaves its rail then); lagrange_gen.simulate refuses a longer run
        self.time_limits: list[tuple[sp.Expr, str]] = []
        self.source: str | None = None
        self.check_mass: bool = True

    # ------------------------------------------------------------------ names
    @property
    def names(self) -> Mapping[str, str]:
        """Every name defined so far and what it names ('coordinate', 'parameter', ...); read-only."""
        return MappingProxyType(self._names)

    def _claim(self, name: str, what: str) -> None:
        check_name(name, what)
        if name in self._names:
            raise ModelError(
                f"{what} name {name!r} is already used by a {self._names[name]}: coordinates, parameters, "
                f"inputs, elements, loads and outputs share one namespace"
            )
        self._check_columns(name, what)
        self._names[name] = what

    def _check_columns(self, name: str, what: str) -> None:
        """Refuse a coordinate or output name that repeats a generated result-column name.

        Result tables (``simulate --out``, the compiled module's ``STATE_NAMES``) name their
        columns ``t``, the coordinates, ``<coordinate>_dot`` for the rates, then the outputs.
        """
        if what not in ("coordinate", "output"):
            return
        coords = [n for n, k in self._names.items() if k == "coordinate"]
        if name.endswith("_dot") and name[:-4] in coords:
            raise ModelError(
                f"{what} name {name!r} is the generated result column of the rate of coordinate "
                f"{name[:-4]!r} (results name the rates '<coordinate>_dot'); choose another name"
            )
        if what == "coordinate":
            clash = [n for n, k in self._names.items() if k in ("coordinate", "output") and n == f"{name}_dot"]
            if clash:
                raise ModelError(
                    f"coordinate name {name!r} would name its rate column {clash[0]!r}, which is already a "
                    f"{self._names[clash[0]]}; choose another name"
                )

    # ------------------------------------------------------------- parameters
    def parameter(
        self,
        name: str,
        value: float,
        unit: str | None = None,
        free: bool = False,
        bounds: tuple | None = None,
        description: str = "",
    ) -> sp.Symbol:
        """Declare one parameter and return its Symbol.

        Parameters
        ----------
        name : str
            The parameter's name.
        value : float or (float, str)
            Default value, optionally with its unit as a tuple ``(value, unit)``.
        unit : str, optional
            Unit of ``value`` (sympy.physics.units spelling); converted to SI once, here.
        free : bool
            Whether ``fit`` estimates it.
        bounds : (low, high), optional
            Physical bounds for fitting, in the same unit as ``value`` (like the value, they
            are converted to SI once, here).  Each bound may instead carry its own unit as a
            pair ``(number, unit)``, e.g. ``bounds=((1e4, "N/m"), (30, "kN/m"))``; use
            ``-inf``/``inf`` for a missing side.  The default must lie within the bounds
            and ``low < high``.  Without bounds: ``(0, inf)`` for a positive default value
            and unbounded otherwise.
        description : str
            Free text for reports.
        """
        if isinstance(value, tuple):
            if len(value) != 2 or unit is not None:
                raise ModelError(f"parameter {name!r}: give a value, or (value, unit), not {value!r}")
            value, unit = value
        self._claim(name, "parameter")
        try:
            val = finite(value, f"parameter {name!r}: default value")
            factor = 1.0
            if unit is not None:
                try:
                    factor = si_factor(unit)
                except ModelError as exc:
                    raise ModelError(f"parameter {name!r}: {exc}") from None
            val = finite(val * factor, f"parameter {name!r}: default value {value!r} {unit or ''}".rstrip())
            si_bounds = None if bounds is None else _si_bounds(name, bounds, unit, factor, val)
        except ModelError:
            del self._names[name]
            raise
        sym = sp.Symbol(name)
        self._params[name] = Parameter(sym, val, unit, bool(free), si_bounds, description)
        return sym

    def parameters(self, **values) -> tuple[sp.Symbol, ...]:
        """Declare several parameters ``name=value`` or ``name=(value, unit)``.

        Returns
        -------
        tuple of Symbol
            In keyword order, even for one keyword.
        """
        return tuple(self.parameter(n, v) for n, v in values.items())

    # ------------------------------------------------------ coordinates/inputs
    def _functions(self, names: str | Sequence[str], what: str, store: list):
        if isinstance(names, str):
            parts = names.replace(",", " ").split()
        else:
            parts = list(names)
        if not parts:
            raise ModelError(f"no {what} names given")
        objs = []
        for n in parts:
            self._claim(n, what)
            f = sp.Function(n)(T)  # what dynamicsymbols(n) returns for one identifier
            store.append(f)
            objs.append(f)
        if isinstance(names, str) and len(parts) == 1:
            return objs[0]
        return tuple(objs)

    def coordinates(self, names: str | Sequence[str]):
        """Declare generalised coordinates (functions of time).

        Follows :func:`sympy.symbols`: one name gives one object, several a tuple.
        """
        return self._functions(names, "coordinate", self._coords)

    def coordinate(self, name: str):
        """Declare one generalised coordinate."""
        return self._functions(name, "coordinate", self._coords)

    def inputs(self, names: str | Sequence[str], intersample: str | None = None):
        """Declare known inputs: functions of time given at run time (samples or callables).

        ``intersample`` (``"zoh"``, ``"foh"`` or ``"spline"``, the default) is how sampled values
        are joined between the samples (:data:`lagrange_gen.definition.inputs.INTERSAMPLE`).
        """
        mode = self._intersample_mode(intersample)
        out = self._functions(names, "input", self._inputs)
        if mode is not None:
            for f in (out if isinstance(out, tuple) else (out,)):
                self.intersample[f.func.__name__] = mode
        return out

    def input(self, name: str, intersample: str | None = None):
        """Declare one known input (``intersample`` as in :meth:`inputs`)."""
        return self.inputs(name, intersample=intersample)

    @staticmethod
    def _intersample_mode(intersample) -> str | None:
        from lagrange_gen.definition.inputs import INTERSAMPLE

        if intersample is None:
            return None
        key = intersample.strip().lower() if isinstance(intersample, str) else None
        if key not in INTERSAMPLE:
            raise ModelError(f"model.inputs(intersample={intersample!r}): unknown inter-sample behaviour; use one "
                             f"of {', '.join(INTERSAMPLE)}")
        return key

    # ------------------------------------------------------------- energies
    @property
    def kinetic_energy(self) -> sp.Expr:
        """Kinetic energy ``T(q, q', inputs, t)``."""
        return self._kinetic

    @kinetic_energy.setter
    def kinetic_energy(self, expr) -> None:
        self._kinetic = self._checked(expr, "the kinetic energy", previous=self._kinetic)

    @property
    def potential_energy(self) -> sp.Expr:
        """Potential energy ``V(q, inputs, t)``; a term with a coordinate rate is refused."""
        return self._potential

    @potential_energy.setter
    def potential_energy(self, expr) -> None:
        e = self._checked(expr, "the potential energy", previous=self._potential)
        new = self._added_terms(self._potential, e)
        bad = [term for term in (sp.Add.make_args(e) if new is None else new) if self._depends(term).rates]
        if bad:
            raise ModelError(
                f"the potential energy has {_terms(bad)} with coordinate rates, which Lagrange's equations "
                f"would not treat as a potential (V(q, inputs, t) must not depend on q'); put velocity-dependent "
                f"terms in the kinetic energy, the dissipation function or a load"
            )
        self._potential = e

    @property
    def dissipation(self) -> sp.Expr:
        """Rayleigh dissipation function ``D(q, q', inputs, t)``.

        Only ``dD/dq'`` enters the equations, so a term that depends on the coordinates but
        not on their rates (it would be dropped) is refused.
        """
        return self._dissipation

    @dissipation.setter
    def dissipation(self, expr) -> None:
        full = self._checked(expr, "the dissipation function", previous=self._dissipation)
        new = self._added_terms(self._dissipation, full)
        # ``D += more`` checks the added terms only (the terms before passed already, with a rate)
        e = full if new is None else sp.Add(*new)
        dep = self._depends(e)
        if e != 0 and not dep.rates and new is None:
            raise ModelError(
                f"the dissipation function {e} contains no coordinate rate; only dD/dq' enters the equations, "
                f"so it would be dropped. Put position-dependent energy in the potential energy"
            )
        rest = sp.expand(e.xreplace({r: 0 for r in dep.rates})) if dep.coordinates else sp.S.Zero
        dropped = [term for term in sp.Add.make_args(rest) if self._depends(term).coordinates]
        if dropped:
            raise ModelError(
                f"the dissipation function has {_terms(dropped)} without a coordinate rate; only dD/dq' "
                f"enters the equations, so such a term would be dropped. Put position-dependent energy in "
                f"the potential energy or an element stiffness"
            )
        self._dissipation = full

    # ------------------------------------------------------ quadratic forms
    def quadratic_potential(self, K, coordinates, factor=1) -> QuadraticForm:
        """Add ``factor * q^T K q / 2`` to the potential energy, with ``K`` given as a matrix.

        For a large constant linear coupling (rail pads between every mode of a modal rail and
        every sleeper) this is much cheaper than the same energy written in sympy: the derivation
        adds the generalised forces ``-factor K q`` to the rows of ``q`` directly, never expanding
        the energy nor differentiating it (:mod:`lagrange_gen.definition.quadratic`).  The equations, their
        linearisation (``K`` of ``M q'' + C q' + K q = Q``) and the generated code are the same as
        with ``model.potential_energy += factor * q^T K q / 2``.  The form is not part of
        :attr:`potential_energy`; it is listed in :attr:`quadratic_forms`.

        Parameters
        ----------
        K : array-like, scipy.sparse matrix or sympy Matrix
            Constant symmetric ``n x n`` matrix: numbers or expressions of parameters only (no
            coordinates, inputs or ``t``).  Numeric entries may be asymmetric by rounding
            (:data:`lagrange_gen.definition.quadratic.SYMMETRY_RTOL` of the largest entry); ``(K + K^T)/2``
            is used.
        coordinates : sequence
            ``n`` distinct declared coordinates (dynamicsymbols or their names); row and column
            ``i`` of ``K`` refer to ``coordinates[i]``.  They must stay independent (not the
            dependent side of a constraint).
        factor : sympy expression or number
            A parameter expression multiplying ``K`` (e.g. a stiffness parameter, so that ``K``
            stays numeric and the value can change at run time).  Default 1.

        Returns
        -------
        QuadraticForm
            The stored form.

        Raises
        ------
        ModelError
            Naming the call: not square, the wrong size, not symmetric, a non-finite entry, an
            entry or factor that depends on coordinates, inputs or ``t``, an unknown or repeated
            coordinate.
        """
        return self._quadratic_form("potential", K, coordinates, factor)

    def quadratic_dissipation(self, C, coordinates, factor=1) -> QuadraticForm:
        """Add ``factor * q'^T C q' / 2`` to the Rayleigh dissipation function, with ``C`` given as a matrix.

        The generalised forces ``-factor C q'`` go to the rows of ``q`` directly (see
        :meth:`quadratic_potential`, which takes the same arguments); the linearisation's damping
        matrix gets ``factor C``.  Not part of :attr:`dissipation`; listed in :attr:`quadratic_forms`.
        """
        return self._quadratic_form("dissipation", C, coordinates, factor)

    @property
    def quadratic_forms(self) -> tuple[QuadraticForm, ...]:
        """The forms declared with :meth:`quadratic_potential` / :meth:`quadratic_dissipation`, in order."""
        return tuple(self._quadratic)

    def _quadratic_form(self, kind: str, A, coordinates, factor) -> QuadraticForm:
        method = "quadratic_potential" if kind == "potential" else "quadratic_dissipation"
        call = f"model.{method}(...) #{1 + sum(f.kind == kind for f in self._quadratic)}"
        if isinstance(coordinates, (str, sp.Basic)) or not hasattr(coordinates, "__iter__"):
            raise ModelError(f"{call}: coordinates must be a sequence of declared coordinates (or their names), "
                             f"got {coordinates!r}")
        by_name = {c.func.__name__: c for c in self._coords}
        coord_set = self._coordinate_set()
        coords = []
        for c in coordinates:
            key = c if isinstance(c, str) else None
            obj = by_name.get(key) if key is not None else (c if isinstance(c, AppliedUndef) and c in coord_set else None)
            if obj is None:
                raise ModelError(f"{call}: {c!r} is not a declared coordinate of model {self.name!r} (a quadratic "
                                 f"form acts on coordinates, not on their rates, inputs or expressions)")
            coords.append(obj)
        seen = set()
        for c in coords:
            if c in seen:
                raise ModelError(f"{call}: coordinate {c.func.__name__!r} is given twice; each row and column of the "
                                 f"matrix refers to one coordinate")
            seen.add(c)

        def constant(expr, where):
            e = self._checked(expr, where)
            if e.atoms(AppliedUndef) or e.has(sp.Derivative) or e.has(T):
                raise ModelError(f"{where} = {e} depends on coordinates, inputs or t; the matrix of a quadratic form "
                                 f"must be constant (numbers and parameters); write such terms in the energy instead")
            return e

        fac = constant(factor, f"{call}: factor")
        rows = parse_matrix(A, len(coords), call, constant)
        form = QuadraticForm(kind, tuple(coords), rows, fac, call)
        self._quadratic.append(form)
        return form

    # -------------------------------------------------------- elements, loads
    def element(
        self,
        name: str,
        deflection=None,
        stiffness=None,
        damping=None,
        force: Callable[[sp.Expr, sp.Expr], sp.Expr] | sp.Expr | None = None,
        *,
        between=None,
        direction=None,
    ) -> sp.Expr:
        """Declare a named connection acting on ``deflection``.

        Its force ``F = k d + c d' + force(d, d')`` acts to reduce ``d``, so the
        generalised force is ``Q_i = -F dd/dq_i`` (``k d^2/2`` in V, ``c d'^2/2`` in D).
        At least one of ``stiffness``, ``damping`` and ``force`` is required, and the
        deflection may depend on the coordinates, inputs and t only (not on rates).

        Instead of ``deflection``, ``between=(point_a, point_b), direction=...`` gives
        ``d = n.(u_a - u_b)`` from two :mod:`lagrange_gen.definition.bodies` points
        (:func:`lagrange_gen.definition.bodies.deflection`).

        Returns
        -------
        sympy expression
            ``force_of(name)``, the element's force, usable in outputs.
        """
        if between is not None or direction is not None:
            if _BETWEEN_DEFLECTION is None:
                raise ModelError(f"element {name!r}: between= takes points of bodies (Body(...).point(...) or "
                                 f"ground(...) from lagrange_gen.definition.bodies); no body is declared")
            deflection = _BETWEEN_DEFLECTION(name, deflection, between, direction)
        self._claim(name, "element")
        try:
            if stiffness is None and damping is None and force is None:
                raise ModelError(
                    f"element {name!r} has no stiffness, damping or force: its force would always be zero; "
                    f"give stiffness=, damping= and/or force="
                )
            d = self._checked(deflection, f"element {name!r} deflection")
            self._position_only(d, f"element {name!r}: its deflection", "d(q, inputs, t)")
            if d == 0:
                raise ModelError(f"element {name!r}: its deflection is identically 0 (the same point at both ends, "
                                 f"or terms that cancel), so the element would never act; check between= or "
                                 f"deflection=")
            k = self._checked(stiffness, f"element {name!r} stiffness") if stiffness is not None else None
            c = self._checked(damping, f"element {name!r} damping") if damping is not None else None
            law = None
            args = None
            if force is not None:
                dsym = sp.Symbol(f"{name}__d", real=True)
                vsym = sp.Symbol(f"{name}__v", real=True)
                if callable(force) and not isinstance(force, sp.Basic):
                    try:
                        law = force(dsym, vsym)
                    except Exception as exc:  # the user's callable failed on sympy arguments
                        raise ModelError(
                            f"element {name!r}: the force law raised {type(exc).__name__}: {exc}. It is called "
                            f"with sympy expressions (deflection, rate); use sympy functions such as sp.tanh, "
                            f"sp.Abs, sp.Piecewise instead of Python if/abs/math"
                        ) from None
                else:
                    law = force
                law = self._checked(law, f"element {name!r} force law", extra={dsym, vsym})
                args = (dsym, vsym)
                needs = law_requirements(name, force, law, {p.symbol: sp.Float(p.value) for p in self._params.values()})
            for what, ex in (("stiffness", k), ("damping", c)):
                if ex is not None and ex.atoms(AppliedUndef):
                    raise ModelError(f"element {name!r}: the {what} must be a parameter expression, not depend on coordinates or inputs; use force= for a nonlinear law")
        except ModelError:
            del self._names[name]
            raise
        if c is not None:
            warn_negative_damping(name, c, {p.symbol: sp.Float(p.value) for p in self._params.values()})
        self.elements[name] = Element(name, d, k, c, law, args)
        if force is not None:
            self.requirements.extend(needs)
        return self.force_of(name)

    def force_of(self, name: str) -> sp.Expr:
        """The force of element ``name`` (``k d + c d' + f(d, d')``), for outputs."""
        if not isinstance(name, str):
            raise ModelError(f"force_of takes an element name, got {name!r}")
        return ElementForce(sp.Symbol(name))

    def load(self, name: str, along, force) -> None:
        """Declare an applied force ``force`` acting along the displacement ``along``.

        The generalised force is ``Q_i = F dr/dq_i`` with ``r = along``.
        """
        self._claim(name, "load")
        try:
            r = self._checked(along, f"load {name!r} displacement ('along')")
            self._position_only(r, f"load {name!r}: its displacement 'along'", "r(q, inputs, t)")
            f = self._checked(force, f"load {name!r} force")
        except ModelError:
            del self._names[name]
            raise
        self.loads[name] = Load(name, r, f)

    # ------------------------------------------------------------ constraints
    def constrain(self, dependent, expression) -> None:
        """Declare a holonomic constraint ``dependent = expression``.

        ``dependent`` must be a declared coordinate, constrained only once;
        ``expression`` may use other coordinates (also dependent ones, as long
        as the chain does not loop), parameters, inputs and t.
        """
        if not (isinstance(dependent, AppliedUndef) and dependent in self._coords):
            raise ModelError(
                f"constraint on {dependent!r}: the dependent side must be a declared coordinate "
                f"(declare it with model.coordinates(...) first)"
            )
        for dep, _ in self._constraints:
            if dep == dependent:
                raise ModelError(f"coordinate {dependent.func.__name__!r} is constrained twice; give one constraint per dependent coordinate")
        expr = self._checked(expression, f"the constraint on {dependent.func.__name__!r}")
        if expr.has(sp.Derivative):
            raise ModelError(f"the constraint on {dependent.func.__name__!r} contains a rate: only holonomic (position) constraints are supported")
        if dependent in expr.atoms(AppliedUndef) and sp.simplify(expr - dependent) != 0:
            raise ModelError(f"the constraint on {dependent.func.__name__!r} refers to the coordinate itself; write it as dependent = expression in other coordinates")
        self._constraints.append((dependent, expr))


    # ----------------------------------------------------------------- outputs
    def output(self, name: str, expression) -> None:
        """Declare a sensor ``name`` = expression in q, q', q'', inputs, t and element forces.

        ``q''`` of a half DOF is allowed: derivation replaces it by the time derivative of the
        half-DOF rate equation.  The name may not be ``<coordinate>_dot``, the result column of
        a coordinate's rate.
        """
        self._claim(name, "output")
        try:
            self.outputs[name] = self._checked(expression, f"output {name!r}", allow_forces=True, max_order=2)
        except ModelError:
            del self._names[name]
            self.outputs.pop(name, None)
            raise

    # -------------------------------------------------------------- checking
    def _depends(self, expr: sp.Expr):
        """What ``expr`` depends on (:func:`lagrange_gen.definition.symbolic.dependence`)."""
        return dependence(expr, self._coords, self._inputs)

    def _position_only(self, expr: sp.Expr, where: str, form: str) -> None:
        """Refuse coordinate rates or accelerations in ``expr`` (a deflection or displacement)."""
        dep = self._depends(expr)
        found = sorted(map(str, dep.rates | dep.accelerations))
        if found:
            raise ModelError(
                f"{where} contains {', '.join(found)}: it must be a function {form} of the coordinates, "
                f"inputs and t only, not of coordinate rates (the rate is formed by the tool; use damping= "
                f"or force=lambda d, v: ... for velocity-dependent forces)"
            )

    @staticmethod
    def _added_terms(old: sp.Expr, e: sp.Expr) -> tuple | None:
        """The terms of ``e`` that ``old`` lacks, when ``e = old + more`` kept every term of ``old``; else None."""
        if old == 0 or not isinstance(e, sp.Add):
            return None
        mine = sp.Add.make_args(old)
        have = set(e.args)
        if not all(a in have for a in mine):
            return None
        mine = set(mine)
        return tuple(a for a in e.args if a not in mine)

    def _coordinate_set(self) -> frozenset:
        """The declared coordinates as a set (cached; membership in the list compares sympy objects)."""
        cached = getattr(self, "_coord_set", None)
        if cached is None or cached[0] != len(self._coords):
            cached = (len(self._coords), frozenset(self._coords))
            self._coord_set = cached
        return cached[1]

    def _checked(self, expr, where: str, extra: Iterable[sp.Symbol] = (), allow_forces: bool = False, max_order: int = 1,
                 previous: sp.Expr | None = None) -> sp.Expr:
        """Sympify ``expr`` and check it uses only declared names.

        With ``previous`` (an energy already checked) and ``expr = previous + more`` keeping every
        term of ``previous``, only the added terms are walked: adding to an energy term by term
        (``model.kinetic_energy += ...``) then costs the new terms, not the whole energy again.
        """
        if expr is None or expr is Ellipsis:
            raise ModelError(f"{where}: no expression given")
        try:
            e = sp.sympify(expr)
        except (sp.SympifyError, TypeError) as exc:
            raise ModelError(f"{where}: not a sympy expression ({exc})") from None
        if not isinstance(e, sp.Expr):
            raise ModelError(f"{where}: expected a scalar sympy expression, got {type(e).__name__}")
        result = e
        if previous is not None:
            new = self._added_terms(previous, e)
            if new is not None:
                e = sp.Tuple(*new)
        check_finite_expr(e if e is not sp.nan else result, where)
        forces = e.atoms(ElementForce) | e.atoms(ConstraintForce)
        if forces:
            if not allow_forces:
                raise ModelError(f"{where}: element forces (force_of) and constraint forces (constraint_force) may "
                                 f"only be used in outputs")
            e_plain = e.xreplace({f: sp.Symbol("__force__") for f in forces})
            extra = set(extra) | {sp.Symbol("__force__")}
        else:
            e_plain = e
        allowed = {p.symbol for p in self._params.values()} | {T} | set(extra)
        unknown = sorted(str(s) for s in e_plain.free_symbols - allowed)
        if unknown:
            raise ModelError(
                f"{where} uses {', '.join(repr(s) for s in unknown)}, which "
                f"{'is' if len(unknown) == 1 else 'are'} not a declared parameter, coordinate or input "
                f"(declare it with model.parameter(...) / model.coordinates(...) / model.inputs(...))"
            )
        coords = self._coordinate_set()
        funcs = coords | set(self._inputs)
        for f in e.atoms(AppliedUndef):
            if f not in funcs:
                fname = getattr(f.func, "__name__", str(f))
                raise ModelError(
                    f"{where} uses {fname!r} ({f}), which is not a declared coordinate or input of model {self.name!r}"
                )
        for dv in e.atoms(sp.Derivative):
            if len(dv.variables) and any(v != T for v in dv.variables):
                raise ModelError(f"{where}: derivative {dv} is not a time derivative")
            base = dv.expr
            order = len(dv.variables)
            limit = max_order if base in coords else 2
            if order > limit:
                raise ModelError(f"{where}: {dv} is a derivative of order {order}; at most {limit} is allowed here")
        return result

    # ---------------------------------------------------------------- views
    @property
    def q(self) -> tuple:
        """The declared coordinates, in declaration order."""
        return tuple(self._coords)

    @property
    def u(self) -> tuple:
        """The declared inputs, in declaration order."""
        return tuple(self._inputs)

    @property
    def constraints(self) -> tuple:
        """The declared constraints as ``(dependent coordinate, expression)`` pairs."""
        return tuple(self._constraints)

    @property
    def implicit_constraints(self) -> tuple:
        """The implicit constraints (:class:`ImplicitConstraint`), in declaration order."""
        return tuple(self._implicit.values())

    @property
    def parameter_info(self) -> dict[str, Parameter]:
        """Parameter records by name, in declaration order."""
        return dict(self._params)

    @property
    def params(self) -> tuple[sp.Symbol, ...]:
        """Parameter symbols in declaration order."""
        return tuple(p.symbol for p in self._params.values())

    @property
    def defaults(self) -> dict[sp.Symbol, float]:
        """``{parameter Symbol: default value in SI}``."""
        return {p.symbol: p.value for p in self._params.values()}

    @property
    def free_parameters(self) -> tuple[sp.Symbol, ...]:
        """Parameters declared with ``free=True``."""
        return tuple(p.symbol for p in self._params.values() if p.free)

    def name_kind(self, name: str) -> str | None:
        """What ``name`` is in this model ('coordinate', 'parameter', ...) or None."""
        return self._names.get(name)

    def __repr__(self) -> str:
        return (
            f"Model({self.name!r}: {len(self._coords)} coordinates, {len(self._constraints)} constraints, "
            f"{len(self._implicit)} implicit constraints, {len(self._params)} parameters, {len(self._inputs)} inputs, {len(self.elements)} elements, "
            f"{len(self.loads)} loads, {len(self.outputs)} outputs)"
        )
