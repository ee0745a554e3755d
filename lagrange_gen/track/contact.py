r"""Moving wheel–rail contacts on a modal rail: one-sided Hertz (or linearised) contact.

A wheel at the track coordinate ``x_c(t) = x0 + V t`` touches the rail; with every vertical
displacement positive **down**, the penetration is

.. math:: \delta(t) = z_w(t) - w(x_c(t), t) - r(t),
          \qquad w(x_c, t) = \sum_k q_k(t) \sin(k \pi x_c(t) / L),

where ``z_w`` is the wheel's vertical displacement and ``r(t)`` the combined irregularity /
defect input under that wheel (positive down: a dip or a wheel flat opens the gap, a bump closes
it; :mod:`.defects`).  The contact force ``F = law(delta, delta')`` acts to reduce ``delta``: on
the wheel ``-F dδ/dz_w = -F`` (pushes it up), on rail mode ``k`` ``+F sin(k pi x_c/L)`` (pushes
the rail down at the contact).  With :class:`lagrange_gen.components.Hertz`,
``F = C_H max(0, delta)^(3/2)``: the wheel leaves the rail when ``delta < 0``.

The shape functions depend on time explicitly; :func:`lagrange_gen.derivation.derive` forms the
penetration rate with the partial time derivative
``delta' = z_w' - sum_k [q_k' sin(k pi x_c/L) + q_k (k pi V/L) cos(k pi x_c/L)] - r'``, used by
rate-dependent laws and contact damping.

On a :class:`.FiniteElementRail` the contact is one element ``<name>_e<k>`` per rail element
``k``, each acting only while the wheel is on that element (:meth:`.FiniteElementRail.element_pieces`);
``F_<name>`` is their sum.

Outputs declared by :meth:`MovingContact.add_to` (``name`` is the contact's name):
``F_<name>`` (contact force, N), ``w_<name>`` (rail deflection under the wheel, m, positive
down), ``delta_<name>`` (penetration, m) and ``x_<name>`` (contact position, m).
"""
from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np
import sympy as sp

from lagrange_gen.common.errors import ModelError
from lagrange_gen.common.numbers import finite
from lagrange_gen.track._validation import TrackError
from lagrange_gen.track.rail import ModalRail, _param

__all__ = ["MovingContact", "linearised_hertz_stiffness", "OneSidedLinear"]


def linearised_hertz_stiffness(C_H: float, load: float) -> float:
    """Zhai's linearised Hertz stiffness ``k_H = 3/2 C_H^(2/3) P0^(1/3)`` (N/m) at the static load ``P0`` (N).

    It is the tangent ``dF/d delta`` of ``F = C_H delta^(3/2)`` at ``F = P0``.
    """
    c = finite(C_H, "linearised_hertz_stiffness: C_H", TrackError)
    p = finite(load, "linearised_hertz_stiffness: load", TrackError)
    if not (c > 0 and p > 0):
        raise TrackError(f"linearised_hertz_stiffness: C_H and load must be > 0, got C_H={c!r}, load={p!r}")
    return 1.5 * c ** (2.0 / 3.0) * p ** (1.0 / 3.0)


class OneSidedLinear:
    """A one-sided linear contact law ``F = k max(0, delta)`` (the linearised Hertz spring that can still lift off).

    Parameters
    ----------
    k : float or sympy expression
        Contact stiffness (N/m), > 0.
    """

    def __init__(self, k: Any) -> None:
        if not isinstance(k, sp.Basic):
            kv = finite(k, "OneSidedLinear: k (N/m)", TrackError)
            if not kv > 0:
                raise TrackError(f"OneSidedLinear: k must be > 0, got {kv!r}")
            k = kv
        self.k = k

    def __call__(self, d, v) -> sp.Expr:
        return self.k * sp.Max(sp.S.Zero, d)


class MovingContact:
    """A wheel contact moving along a modal rail at ``x_c = x0 + V t`` (see the module docstring).

    Parameters
    ----------
    name : str
        The contact's name: element ``<name>`` and outputs ``F_<name>``, ``w_<name>``,
        ``delta_<name>``, ``x_<name>``.
    rail : ModalRail
        A rail already added to the model.
    wheel : sympy expression
        The wheel's vertical displacement at the contact (positive down): a coordinate or an
        expression in coordinates (e.g. ``z_b + a theta_b`` for a wheel on a bogie).
    x0 : float
        Contact position at ``t = 0`` (m), ``0 <= x0 <= L``.
    speed : float or sympy expression
        Vehicle speed ``V`` (m/s), >= 0; a parameter symbol lets one compiled model run at any
        speed.  A number is declared as the parameter ``V_<name>``.
    law : callable
        The force law ``F(delta, delta')`` (:class:`lagrange_gen.components.Hertz`,
        :class:`OneSidedLinear`, or any ``model.element`` force callable).
    irregularity : sympy expression, optional
        ``r(t)`` (m, positive down): typically a model input, e.g. ``model.input("r1")``.

    Notes
    -----
    Contact damping: give a rate-dependent ``law`` (``lambda d, v: ...``); keep it one-sided.
    """

    def __init__(self, name: str, rail: ModalRail, wheel, x0: float, speed: Any, law: Callable,
                 irregularity=None) -> None:
        if not isinstance(rail, ModalRail):
            raise TrackError(f"contact {name!r}: rail must be a ModalRail, got {type(rail).__name__}")
        if not rail.coordinates:
            raise TrackError(f"contact {name!r}: add the rail to the model first (rail.add_to(model))")
        self.name = name
        self.rail = rail
        self.x0 = rail.check_point(x0, f"contact {name!r} start position x0")
        if not isinstance(speed, sp.Basic):
            sv = finite(speed, f"contact {name!r}: speed V (m/s, or a parameter)", TrackError)
            if sv < 0:
                raise TrackError(f"contact {name!r}: speed V must be >= 0 m/s (the vehicle runs towards +x), got {sv!r}")
            speed = sv
        self.speed = speed
        if law is None or not callable(law):
            raise TrackError(f"contact {name!r}: law must be a force law F(delta, delta'), e.g. components.Hertz(C_H=...)")
        self.law = law
        self.wheel = sp.sympify(wheel)
        self.irregularity = None if irregularity is None else sp.sympify(irregularity)
        self.position: sp.Expr | None = None
        self.deflection: sp.Expr | None = None

    def speed_value(self, params: dict | None = None) -> float:
        """The speed (m/s) at the model defaults, or from ``params`` by parameter name."""
        if isinstance(self.speed, sp.Symbol):
            if params and self.speed.name in params:
                return float(params[self.speed.name])
            return float(self.rail.model.defaults[self.speed])
        if isinstance(self.speed, sp.Basic):
            return float(self.speed.subs(self.rail.model.defaults))
        return float(self.speed)

    def time_on_rail(self, params: dict | None = None) -> float:
        """The time (s) at which the contact reaches the rail end ``x = L`` (inf at V = 0)."""
        v = self.speed_value(params)
        if v < 0:
            raise TrackError(f"contact {self.name!r}: speed V = {v!r} m/s is negative; the contact runs towards +x")
        return math.inf if v == 0 else (self.rail.length - self.x0) / v

    def check_run(self, t_end: float, params: dict | None = None) -> None:
        """Refuse a run whose end time would carry the contact beyond the rail end.

        Raises
        ------
        TrackError
            Saying when the contact leaves the rail and how to fix it (longer rail, later start,
            shorter run).
        """
        t_leave = self.time_on_rail(params)
        if float(t_end) > t_leave:
            v = self.speed_value(params)
            raise TrackError(
                f"contact {self.name!r} leaves rail {self.rail.prefix!r} at t = {t_leave:.4g} s (x0 = {self.x0:g} m, "
                f"V = {v:g} m/s, L = {self.rail.length:g} m) but the run lasts until t = {float(t_end):.4g} s: "
                f"lengthen the rail, start the contact earlier on it or shorten the run")

    def add_to(self, model) -> "MovingContact":
        """Declare the speed (if numeric), the contact element and its outputs; returns ``self``."""
        n = self.name
        speed = self.speed
        if not isinstance(speed, sp.Basic):
            speed = _param(model, f"V_{n}", speed, "speed (m/s)")
            self.speed = speed
        x_c = sp.Float(self.x0) + speed * model.t
        self.position = x_c
        w = self.rail.deflection(x_c)
        self.deflection = w
        delta = self.wheel - w - (self.irregularity if self.irregularity is not None else sp.S.Zero)
        # a run past the rail end is refused by lagrange_gen.simulate (check_run by hand is no longer needed)
        if isinstance(speed, sp.Basic) and speed != 0:
            model.time_limits.append(((sp.Float(self.rail.length) - sp.Float(self.x0)) / speed,
                                      f"contact {n!r} leaves rail {self.rail.prefix!r} (x0 = {self.x0:g} m, "
                                      f"L = {self.rail.length:g} m, V = {speed})"))
        try:
            pieces = getattr(self.rail, "element_pieces", None)
            if pieces is None or not x_c.free_symbols:   # a modal rail, or a contact that stays put
                model.element(n, deflection=delta, force=self.law)
                force = model.force_of(n)
            else:   # a finite-element rail: one contact per element ahead of x0, acting while the wheel is on it
                r = self.irregularity if self.irregularity is not None else sp.S.Zero
                forces = []
                for e, on, w_e in pieces(x_c, start=self.x0):
                    model.element(f"{n}_e{e}", deflection=self.wheel - w_e - r,
                                  force=lambda d, v, on=on: sp.Piecewise((self.law(d, v), on), (sp.S.Zero, True)))
                    forces.append(model.force_of(f"{n}_e{e}"))
                force = sp.Add(*forces)
            model.output(f"F_{n}", force)
            model.output(f"w_{n}", w)
            model.output(f"delta_{n}", delta)
            model.output(f"x_{n}", x_c)
        except ModelError as exc:
            raise TrackError(f"contact {n!r}: {exc}") from None
        return self

    def positions(self, t, params: dict | None = None) -> np.ndarray:
        """Contact positions ``x0 + V t`` (m) at the times ``t``."""
        return self.x0 + self.speed_value(params) * np.asarray(t, dtype=float)

    def rail_deflection_from(self, result, params: dict | None = None) -> np.ndarray:
        """Rail deflection under the wheel after a run (m), recomputed from the modal coordinates."""
        x = self.positions(result.t, params)
        if np.any(x > self.rail.length) or np.any(x < 0):
            raise TrackError(f"contact {self.name!r}: the run carried the contact outside the rail (x up to {x.max():g} m, "
                             f"L = {self.rail.length:g} m)")
        q = np.vstack([np.asarray(result[nm], dtype=float) for nm in self.rail.modal_names()])
        return np.einsum("tk,kt->t", self.rail.mode_values(x), q)
