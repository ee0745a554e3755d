"""Force laws for ``model.element(..., force=law)``: one file per law, found automatically.

Every law is a small dataclass deriving from :class:`ForceLaw`.  An instance is the callable
that :meth:`lagrange_gen.Model.element` takes as ``force=``: called with the element's
deflection ``d`` and rate ``v`` (sympy expressions) it returns the force ``F(d, v)`` that acts
to *reduce* ``d`` (generalised force ``Q_i = -F dd/dq_i``)::

    from lagrange_gen import Model, components

    model = Model("drop")
    ...
    model.element("contact", deflection=-z, force=components.Hertz(C_H=(1.2e5, "N/mm**1.5")))

Parameter values
    A plain number is in SI.  A tuple ``(value, "unit")`` is converted to SI once, at
    construction, through :func:`lagrange_gen.definition.units.si_factor`, after checking that the unit
    has the dimension the parameter needs (``N/mm`` for a ``N/m**(3/2)`` parameter is refused).
    A sympy expression (typically a model parameter, e.g. one declared ``free=True`` for
    ``fit``) is used as it is and must hold an SI value.  Tabulated laws take the table in the
    units named by their ``*_unit`` fields instead.

Adding a law
    Write one module in this package (``lagrange_gen/components/<law>.py``) holding a dataclass
    that derives from :class:`ForceLaw`, decorated with :func:`register`, with a numpydoc
    docstring stating the equation, units and source, and the methods ``force`` and
    ``example``; add its tests to ``tests/components/test_force_laws.py``.  Nothing else changes: the package imports every module in
    it (:func:`available` lists the laws) and exports each law class under its own name.
"""
from __future__ import annotations

import functools
from contextvars import ContextVar
from dataclasses import fields, is_dataclass
from typing import Any, ClassVar

import sympy as sp

from lagrange_gen.common.errors import ModelError
from lagrange_gen.common.numbers import check_finite_expr, finite
from lagrange_gen.common.registry import Registry
from lagrange_gen.definition.units import dimension as _unit_dimension, si_factor

__all__ = ["ForceLaw", "LAWS", "COMPONENTS", "register", "available", "get", "quantity", "table_factor", "number",
           "numbers", "Component", "register_component", "available_components", "get_component"]

_POSITIVE: ContextVar[list | None] = ContextVar("lagrange_gen_positive_quantities", default=None)
"""While a law is constructed: the symbolic quantities it asked to be > 0 (``(where, expr)``)."""


class ForceLaw:
    """Base of the element force laws: ``law(d, v)`` gives ``F(d, v)`` as a sympy expression.

    Subclasses are dataclasses whose fields are the law's parameters.  They set the class
    attributes ``name`` (registry key, a lower-case identifier) and ``units`` (parameter name ->
    SI unit string, for documentation and :meth:`parameters`), convert and check their values in
    ``__post_init__``, and implement :meth:`force` and :meth:`example` (a typical instance, which
    the contract test puts into a model).

    Attributes
    ----------
    name : str
        Registry key (``lagrange_gen.components.get(name)``).
    units : dict
        ``{parameter: SI unit}``.
    """

    name: ClassVar[str] = ""
    units: ClassVar[dict[str, str]] = {}

    def force(self, d: sp.Expr, v: sp.Expr) -> sp.Expr:
        """Return ``F(d, v)`` for the deflection ``d`` and its rate ``v`` (SI)."""
        raise NotImplementedError

    @classmethod
    def example(cls) -> "ForceLaw":
        """A typical instance (the paper's values where there are some), for the contract test."""
        raise NotImplementedError(f"force law {cls.__name__} does not define example()")

    def __call__(self, d, v) -> sp.Expr:
        """The force law as ``element(force=...)`` calls it: sympy deflection and rate in."""
        return sp.sympify(self.force(sp.sympify(d), sp.sympify(v)))

    def parameters(self) -> dict[str, Any]:
        """The law's parameters in SI (numbers or sympy expressions), by field name."""
        return {f.name: getattr(self, f.name) for f in fields(self)}  # type: ignore[arg-type]

    def requirements(self) -> tuple[tuple[str, sp.Expr], ...]:
        """``(where, expression)`` of each symbolic parameter this law needs > 0.

        A number is checked when the law is made; a sympy expression (a model parameter) has no
        value yet, so :meth:`lagrange_gen.Model.element` checks it at the model's defaults and
        the run-time parameter check (:mod:`lagrange_gen.definition.params`) at every run-time value.
        """
        return getattr(self, "_positive", ())

    def evaluate(self, d, v=0.0):
        """Evaluate the law numerically (numpy broadcasting) at deflections ``d``, rates ``v``.

        Raises
        ------
        ModelError
            If the law holds sympy parameters, which have no value here.
        """
        import numpy as np

        ds, vs = sp.Symbol("d", real=True), sp.Symbol("v", real=True)
        expr = self(ds, vs)
        left = expr.free_symbols - {ds, vs}
        if left:
            raise ModelError(f"{self.name}: cannot evaluate numerically, the law uses the symbols "
                             f"{', '.join(sorted(map(str, left)))}; give numbers instead")
        f = sp.lambdify((ds, vs), expr, modules="numpy")
        d_arr, v_arr = np.broadcast_arrays(np.asarray(d, dtype=float), np.asarray(v, dtype=float))
        out = np.vectorize(lambda a, b: float(f(a, b)), otypes=[float])(d_arr, v_arr)
        return float(out) if out.ndim == 0 else out


def _check_law(cls: type[ForceLaw]) -> None:
    """Refuse a force-law class without a docstring, ``force`` and ``example``, or not a dataclass."""
    if not (cls.__doc__ or "").strip():
        raise ModelError(f"force law {cls.__name__} needs a docstring stating its equation, units and source")
    if cls.example.__func__ is ForceLaw.example.__func__ or cls.force is ForceLaw.force:
        raise ModelError(f"force law {cls.__name__} must define force(d, v) and the classmethod example()")
    if not is_dataclass(cls):
        raise ModelError(f"force law {cls.__name__} must be a dataclass (its fields are its parameters)")


#: The force laws by name (:class:`~lagrange_gen.common.registry.Registry`, sorted by name).
LAWS: Registry[type[ForceLaw]] = Registry("force law", check=_check_law, order=lambda name, cls: name,
                                          identifier=True)


def register(cls: type[ForceLaw]) -> type[ForceLaw]:
    """Class decorator: add a :class:`ForceLaw` subclass to :data:`LAWS` under ``cls.name``.

    Raises
    ------
    ModelError
        If ``cls`` is not a ForceLaw dataclass with a docstring, ``force`` and ``example``, or
        its name is not a lower-case identifier or is taken by another law.
    """
    if not (isinstance(cls, type) and issubclass(cls, ForceLaw)):
        raise ModelError(f"register() takes a ForceLaw subclass, got {cls!r}")
    LAWS.register(cls)
    if getattr(cls, "__post_init__", None) is not None:
        cls.__post_init__ = _collecting(cls.__post_init__)
    return cls


def _collecting(post):
    """``__post_init__`` that records the symbolic quantities :func:`quantity` was asked to keep > 0."""
    if getattr(post, "_collects", False):
        return post

    @functools.wraps(post)
    def wrapped(self) -> None:
        box: list = []
        token = _POSITIVE.set(box)
        try:
            post(self)
        finally:
            _POSITIVE.reset(token)
        self._positive = tuple(box)

    wrapped._collects = True
    return wrapped


def available() -> tuple[str, ...]:
    """Names of the registered force laws, sorted."""
    return LAWS.names()


def get(name: str) -> type[ForceLaw]:
    """The force-law class registered as ``name``.

    Raises
    ------
    ModelError
        For an unknown name (the message lists the available ones and the closest).
    """
    return LAWS.get(name)


# ------------------------------------------------------------------ components with states
class Component:
    """Base of the components that add internal coordinates and elements of their own.

    A :class:`ForceLaw` only maps ``(d, d') -> F``.  A component such as an air spring with an
    air mass or a massless viscoelastic node needs coordinates of its own: its
    :meth:`attach` declares them (with the names ``<name>_<state>``), adds their kinetic
    energy to ``model.kinetic_energy`` and declares its elements (``<name>_<part>``) acting on
    the given ``deflection`` (an expression in the model's coordinates and inputs, positive in
    the component's compression sense).  The total force of the component on that deflection
    is returned, for outputs::

        spring = components.BergAirSpring.seed000()
        model.kinetic_energy = ...                     # assign T first: attach adds to it
        F = spring.attach(model, "as1", deflection=z_bogie - z_body)
        model.output("f_as1", F)

    A massless internal coordinate that is damped becomes a half DOF (first-order state) of
    the model; one with a mass is a full DOF.  Subclasses are dataclasses (fields = parameters,
    converted with :func:`quantity`), set ``name`` and ``units`` like a force law, are
    decorated with :func:`register_component`, and live in ``lagrange_gen/components/stateful/``
    (one file each), which the package imports by itself.
    """

    name: ClassVar[str] = ""
    units: ClassVar[dict[str, str]] = {}

    def attach(self, model, name: str, deflection) -> sp.Expr:
        """Add the component to ``model`` as ``name`` on ``deflection``; return its force."""
        raise NotImplementedError

    @classmethod
    def example(cls) -> "Component":
        """A typical instance (the paper's values)."""
        raise NotImplementedError(f"component {cls.__name__} does not define example()")

    def parameters(self) -> dict[str, Any]:
        """The component's parameters in SI, by field name."""
        return {f.name: getattr(self, f.name) for f in fields(self)}  # type: ignore[arg-type]

    @staticmethod
    def _add_kinetic_energy(model, expr: sp.Expr) -> None:
        """``model.kinetic_energy += expr`` (T may not have been assigned yet)."""
        try:
            current = model.kinetic_energy
        except Exception:  # noqa: BLE001 - no T assigned yet
            current = sp.S.Zero
        model.kinetic_energy = (current if current is not None else sp.S.Zero) + expr


def _check_component(cls: type[Component]) -> None:
    """Refuse a component class that is not a documented dataclass with ``attach`` and ``example``."""
    if not (cls.__doc__ or "").strip() or not is_dataclass(cls):
        raise ModelError(f"component {cls.__name__} must be a documented dataclass")
    if cls.attach is Component.attach or cls.example.__func__ is Component.example.__func__:
        raise ModelError(f"component {cls.__name__} must define attach(model, name, deflection) and example()")


#: The components with internal states by name (sorted); their names may not be force laws' names.
COMPONENTS: Registry[type[Component]] = Registry("component", check=_check_component,
                                                 order=lambda name, cls: name, identifier=True, exclusive=(LAWS,))


def register_component(cls: type[Component]) -> type[Component]:
    """Class decorator: add a :class:`Component` dataclass to :data:`COMPONENTS`.

    Raises
    ------
    ModelError
        If ``cls`` is not a documented Component dataclass with ``attach`` and ``example`` and a
        fresh lower-case identifier as ``name``.
    """
    if not (isinstance(cls, type) and issubclass(cls, Component)):
        raise ModelError(f"register_component() takes a Component subclass, got {cls!r}")
    return COMPONENTS.register(cls)


def available_components() -> tuple[str, ...]:
    """Names of the registered components with internal states, sorted."""
    return COMPONENTS.names()


def get_component(name: str) -> type[Component]:
    """The component class registered as ``name`` (ModelError listing the others if unknown)."""
    return COMPONENTS.get(name)


# ------------------------------------------------------------------ units
def _dimension(unit: str) -> dict[str, sp.Rational]:
    """The SI dimension of a unit string as ``{base dimension name: exponent}``."""
    return _unit_dimension(unit)  # validates the string with the project's messages


def _check_dimension(unit: str, expected: str, where: str) -> None:
    if _dimension(unit) != _dimension(expected):
        raise ModelError(f"{where}: unit {unit!r} does not have the dimension of {expected!r}")


def quantity(value, si_unit: str, where: str, positive: bool = False):
    """Convert a parameter value to SI.

    Parameters
    ----------
    value : float, (float, str) or sympy expression
        A number (SI), a number with its unit, or a sympy expression (kept as it is, SI).
    si_unit : str
        The parameter's SI unit; a given unit must have its dimension.
    where : str
        Names the parameter in error messages.
    positive : bool
        Refuse numbers that are not > 0.

    Returns
    -------
    float or sympy expression

    Raises
    ------
    ModelError
        On a value that is not a finite number, a unit of the wrong dimension, or a number
        <= 0 where ``positive`` is asked.
    """
    if isinstance(value, sp.Basic) and not value.is_number:
        if not isinstance(value, sp.Expr):
            raise ModelError(f"{where}: expected a number or a sympy expression, got {value!r}")
        check_finite_expr(value, where)
        box = _POSITIVE.get()
        if positive and box is not None:   # checked at the model's defaults and at run time (requirements())
            box.append((where, value))
        return value
    unit = None
    if isinstance(value, tuple):
        if len(value) != 2 or not isinstance(value[1], str):
            raise ModelError(f"{where}: give a number (SI) or (number, 'unit'), not {value!r}")
        value, unit = value
    val = finite(value, where)
    if unit is not None:
        _check_dimension(unit, si_unit, where)
        val = finite(val * si_factor(unit), f"{where} ({value!r} {unit})")
    if positive and not val > 0:
        raise ModelError(f"{where}: the value must be > 0, got {val} {si_unit}")
    return val


def table_factor(unit: str, si_unit: str, where: str) -> float:
    """SI factor of the unit a table is written in, after checking its dimension."""
    if not isinstance(unit, str):
        raise ModelError(f"{where}: a unit must be a string such as 'mm' or 'kN', got {unit!r}")
    _check_dimension(unit, si_unit, where)
    return si_factor(unit)


def number(value, where: str) -> float:
    """A finite float, or a ModelError naming ``where``."""
    return finite(value, where)


def numbers(values, where: str) -> tuple[float, ...]:
    """A sequence of finite floats (a table column), or a ModelError naming ``where``."""
    if isinstance(values, (str, bytes)) or not hasattr(values, "__iter__"):
        raise ModelError(f"{where}: expected a sequence of numbers, got {values!r}")
    return tuple(number(x, f"{where}[{i}]") for i, x in enumerate(values))


# ------------------------------------------------------------------ discovery
def _discover() -> None:
    """Import every law module of this package and export each law class by its name."""
    LAWS.discover(__name__, __path__)
    from lagrange_gen.components import stateful  # components with internal coordinates, one file each

    COMPONENTS.discover(stateful.__name__, stateful.__path__)

    for cls in list(LAWS.values()) + list(COMPONENTS.values()):
        globals()[cls.__name__] = cls
        if cls.__name__ not in __all__:
            __all__.append(cls.__name__)


_discover()

# dry friction with true stick is a constraint while stuck, not a plain F(d, v) law: exported
# beside the registered laws, outside the force-law contract (see _dry_friction.py)
from lagrange_gen.components._dry_friction import DryFriction, StickSlip  # noqa: E402

__all__ += ["DryFriction", "StickSlip"]
