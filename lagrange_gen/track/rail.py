r"""Modal rails for vehicle–track models: Euler–Bernoulli and Timoshenko, simply supported.

A rail of length ``L``, simply supported at ``x = 0`` and ``x = L``, is described by ``N``
modal coordinates (Zhai's approach).  Its vertical deflection, positive **downwards** (the
convention of :mod:`lagrange_gen.track`: a dip, a flat and a rail deflection are all positive
down), is

.. math:: w(x, t) = \sum_{k=1}^{N} q_k(t) \, \phi_k(x), \qquad \phi_k(x) = \sin(k \pi x / L).

With the orthogonality ``int_0^L phi_j phi_k dx = L/2 delta_jk`` the energies of an
Euler–Bernoulli rail (mass per length ``m``, bending stiffness ``EI``) are diagonal:

.. math::
    T = \tfrac12 \, m \tfrac{L}{2} \sum_k \dot q_k^2, \qquad
    V = \tfrac12 \, EI \, (k\pi/L)^4 \tfrac{L}{2} \sum_k q_k^2 ,

i.e. modal mass ``m L/2`` and modal stiffness ``EI (k pi/L)^4 L/2``.  The optional rail weight
adds ``-sum_k q_k m g L (1 - cos k pi)/(k pi)`` to ``V`` (the work of the distributed weight,
positive down).  An optional viscous damping ``c`` per unit length gives the Rayleigh function
``D = 1/2 c L/2 sum_k qdot_k^2``.

:class:`TimoshenkoRail` adds the cross-section rotation ``psi(x, t) = sum_k p_k cos(k pi x/L)``
(shear deformation and rotary inertia): with shear stiffness ``kappa G A`` and rotary inertia
``rho I`` per length,

.. math::
    T = \tfrac12 \tfrac{L}{2} \sum_k (m \dot q_k^2 + \rho I \dot p_k^2), \qquad
    V = \tfrac12 \tfrac{L}{2} \sum_k [EI (k\pi/L)^2 p_k^2 + \kappa G A (k\pi q_k/L - p_k)^2],

which is exact for the simply supported Timoshenko beam (the sine/cosine pairs are its modes).

Supports (:mod:`.supports`) and moving wheels (:mod:`.contact`) act on the rail through
``w(x, t)`` at fixed points ``x_j`` or at the moving contact point ``x_c(t) = x0 + V t``; the
derivation (Lagrange's equations with explicit time) handles the time-varying shape functions
``phi_k(x_c(t))``.  Usage::

    import numpy as np
    import lagrange_gen as lg
    from lagrange_gen import components
    from lagrange_gen.runtime.simulate import static_equilibrium
    from lagrange_gen.track import EulerBernoulliRail, DiscreteSupports, MovingContact

    model = lg.Model("wheel_on_track")
    rail = EulerBernoulliRail(length=24 * 0.6, n_modes=40, EI=6.625e6, mass=60.64).add_to(model)
    DiscreteSupports(np.arange(0.3, 14.4, 0.6), k_pad=1.2e8, c_pad=5e4, sleeper_mass=125.0,
                     k_ballast=1.8e8, c_ballast=6e4).add_to(model, rail)
    zw = model.coordinate("z_w")                       # wheel, positive down
    model.kinetic_energy += model.parameter("m_w", 900.0) / 2 * zw.diff(model.t) ** 2
    V = model.parameter("V", 20.0, description="speed (m/s)")
    contact = MovingContact("c1", rail, wheel=zw, x0=3.0, speed=V,
                            law=components.Hertz(C_H=8.7e10)).add_to(model)
    model.load("W", along=zw, force=60e3)              # static axle load share
    rail.output_deflection(model, "w_mid", 7.2)       # rail deflection at a fixed point
    # outputs: F_c1 (contact force), w_c1 (rail under the wheel), delta_c1 (penetration)
    system = lg.build(lg.derive(model), jacobian=False)  # explicit DOPRI5 runs need no Jacobian
    contact.check_run(0.5)                             # TrackError if the wheel would leave the rail
    guess = np.zeros(system.n)
    guess[list(system.coordinates).index("z_w")] = 1e-3   # start Newton in contact (Hertz has a tangent)
    q0 = static_equilibrium(system, q0=guess)          # from lagrange_gen.runtime.simulate
    res = lg.simulate(system, np.linspace(0, 0.5, 2001), y0=np.concatenate([q0, 0 * q0]))
    w = rail.deflection_from(res, [3.0, 7.2])          # (2, nt), any points after the run

Large models: keep ``DiscreteSupports(pad_elements=False)`` (the default: the pads as matrix forms),
build with ``jacobian=False``, and take ``N >= 3 L / a`` modes when the sleeper-passing
excitation matters (``docs/studies/vehicle_track.md``).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
import sympy as sp

from lagrange_gen.common.errors import ModelError
from lagrange_gen.common.numbers import finite
from lagrange_gen.track._validation import TrackError

__all__ = ["ModalRail", "EulerBernoulliRail", "TimoshenkoRail", "GRAVITY"]

GRAVITY = 9.81
"""Acceleration of gravity (m/s^2) used by the ``gravity=True`` options."""


def _value(name: str, value, *, positive: bool = True, allow_zero: bool = False):
    """Check a numeric property: a number in SI, ``(number, unit)`` (converted to SI) or a sympy expression."""
    if isinstance(value, tuple):
        if len(value) != 2 or not isinstance(value[1], str):
            raise TrackError(f"{name}: give a number or (number, unit), got {value!r}")
        from lagrange_gen.definition.units import si_factor
        try:
            factor = si_factor(value[1])
        except ModelError as exc:
            raise TrackError(f"{name}: {exc}") from None
        return _value(name, float(_value(name, value[0], positive=positive, allow_zero=allow_zero)) * factor,
                      positive=positive, allow_zero=allow_zero)
    if isinstance(value, sp.Basic):
        return value
    v = finite(value, name, TrackError, what="real number")
    if positive and (v < 0 or (v == 0 and not allow_zero)):
        raise TrackError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {v!r}")
    return v


def _param(model, name: str, value, description: str = "") -> sp.Expr:
    """A model parameter ``name`` with default ``value`` (a sympy expression is used as given)."""
    if isinstance(value, sp.Basic):
        return value
    try:
        return model.parameter(name, value, description=description)
    except ModelError as exc:
        raise TrackError(f"track parameter {name!r}: {exc}") from None


class ModalRail:
    """Base of the simply supported modal rails: shape functions and deflection outputs.

    Parameters
    ----------
    length : float
        Rail length ``L`` (m), > 0.
    n_modes : int
        Number of bending modes ``N`` (>= 1).
    prefix : str
        Prefix of the coordinate names (``q_<prefix><k>``) and of the parameter names
        (``<prefix>_EI``, ...); default ``"r"``.

    Attributes
    ----------
    coordinates : list
        The modal coordinates ``q_k`` (sympy functions of time) once :meth:`add_to` has run.
    """

    def __init__(self, length: float, n_modes: int, prefix: str = "r") -> None:
        self.length = float(_value("rail length L (m)", length))
        if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 1:
            raise TrackError(f"rail number of modes n_modes must be an integer >= 1, got {n_modes!r}")
        self.n_modes = int(n_modes)
        if not isinstance(prefix, str) or not prefix.isidentifier():
            raise TrackError(f"rail prefix must be an identifier (it starts coordinate names), got {prefix!r}")
        self.prefix = prefix
        self.coordinates: list = []
        self.model = None

    # ------------------------------------------------------------ shape functions
    def wavenumbers(self) -> np.ndarray:
        """``k pi / L`` for ``k = 1..N`` (rad/m)."""
        return np.arange(1, self.n_modes + 1) * math.pi / self.length

    def check_point(self, x, where: str = "point") -> float:
        """Check a fixed point ``0 <= x <= L`` and return it as a float (TrackError otherwise)."""
        try:
            xv = float(x)
        except (TypeError, ValueError):
            raise TrackError(f"{where} x={x!r} on rail {self.prefix!r} must be a number (m)") from None
        if not math.isfinite(xv) or xv < 0.0 or xv > self.length:
            raise TrackError(f"{where} x={xv!r} m lies outside rail {self.prefix!r} (0 <= x <= L = {self.length:g} m)")
        return xv

    def shape(self, x) -> list:
        """The shape functions ``[phi_1(x), ..., phi_N(x)]``.

        A number ``x`` (checked to lie on the rail) gives floats, exact zeros at the nodes; a
        sympy expression (e.g. ``x0 + V t``) gives ``sin(k pi x / L)`` expressions.
        """
        if isinstance(x, sp.Basic) and x.free_symbols:
            # a Float wavenumber: no multiple of pi to find.  sin(b x) with b > 0 and x not
            # extracting a minus sign is what sympy's evaluation returns unchanged, after ~15 ms
            # of assumption queries per mode (the model stage of a 100-mode rail): skip it then
            args = [sp.Float(b) * x for b in self.wavenumbers()]
            plain = not x.could_extract_minus_sign()
            return [sp.sin(a, evaluate=False) if plain else sp.sin(a) for a in args]
        xv = self.check_point(x)
        vals = np.sin(self.wavenumbers() * xv)
        vals[np.abs(vals) < 1e-13] = 0.0
        return [sp.Float(v) if v != 0.0 else sp.S.Zero for v in vals]

    def mode_values(self, x) -> np.ndarray:
        """Numeric shape functions at the points ``x``: array ``(len(x), N)``."""
        xs = np.atleast_1d(np.asarray(x, dtype=float))
        for xv in xs:
            self.check_point(xv)
        return np.sin(np.outer(xs, self.wavenumbers()))

    def support_allowed(self, x: float) -> bool:
        """Whether a discrete support may sit at ``x``: strictly inside (the ends are nodes of every mode)."""
        return 0.0 < x < self.length

    def _require(self) -> None:
        if not self.coordinates:
            raise TrackError(f"rail {self.prefix!r} is not in a model yet: call rail.add_to(model) first")

    def deflection(self, x) -> sp.Expr:
        """``w(x, t) = sum_k q_k phi_k(x)`` (positive down) as a sympy expression."""
        self._require()
        return sp.Add(*[c * s for c, s in zip(self.coordinates, self.shape(x)) if s != 0])

    def output_deflection(self, model, name: str, x) -> sp.Expr:
        """Declare the output ``name`` = rail deflection ``w(x, t)`` at a fixed point ``x`` (m)."""
        self.check_point(x, f"deflection output {name!r}")
        expr = self.deflection(x)
        model.output(name, expr)
        return expr

    def modal_names(self) -> list[str]:
        """Names of the bending-mode coordinates, ``q_<prefix>1 .. q_<prefix>N``."""
        return [f"q_{self.prefix}{k}" for k in range(1, self.n_modes + 1)]

    def deflection_from(self, result, x) -> np.ndarray:
        """Rail deflection ``w(x, t)`` (m, positive down) after a run, at any points ``x``.

        Parameters
        ----------
        result : lagrange_gen.runtime.simulate.Result
            A run of a model holding this rail.
        x : float or array
            Points on the rail (m).

        Returns
        -------
        ndarray (len(x), nt)
        """
        try:
            q = np.vstack([np.asarray(result[n], dtype=float) for n in self.modal_names()])
        except (KeyError, TypeError) as exc:
            raise TrackError(f"deflection_from: the result does not hold the modes of rail {self.prefix!r} ({exc})") from None
        return self.mode_values(x) @ q

    def static_deflection_from(self, q, x) -> np.ndarray:
        """``w(x)`` from a vector of modal amplitudes ``q`` (N,) (e.g. a static equilibrium)."""
        qv = np.asarray(q, dtype=float).reshape(-1)
        if qv.size != self.n_modes:
            raise TrackError(f"static_deflection_from: expected {self.n_modes} modal amplitudes, got {qv.size}")
        return self.mode_values(x) @ qv

    def add_to(self, model):  # pragma: no cover - abstract
        raise NotImplementedError

    def _bending_parameters(self, model) -> tuple[sp.Expr, sp.Expr]:
        """The parameters ``<prefix>_EI`` and ``<prefix>_m`` declared in ``model`` (the start of every
        ``add_to``); a rail already in a model is refused."""
        if self.coordinates:
            raise TrackError(f"rail {self.prefix!r} is already in model {self.model.name!r}")
        p = self.prefix
        return (_param(model, f"{p}_EI", self.EI, "rail bending stiffness (N m^2)"),
                _param(model, f"{p}_m", self.mass, "rail mass per length (kg/m)"))


class EulerBernoulliRail(ModalRail):
    """An Euler–Bernoulli rail, simply supported, in ``N`` sine modes (see the module docstring).

    Parameters
    ----------
    length : float
        ``L`` (m).
    n_modes : int
        ``N``.
    EI : float, (float, unit) or sympy expression
        Bending stiffness (N m^2), > 0; becomes the parameter ``<prefix>_EI``.
    mass : float, (float, unit) or sympy expression
        Mass per unit length (kg/m), > 0; parameter ``<prefix>_m``.
    damping : float, optional
        Viscous damping per unit length (N s/m^2), >= 0; parameter ``<prefix>_c``.
    gravity : bool
        Add the rail's weight (generalised forces on the odd modes).
    prefix : str
        Name prefix (default ``"r"``).
    """

    def __init__(self, length: float, n_modes: int, EI: Any, mass: Any, damping: Any = None,
                 gravity: bool = False, prefix: str = "r") -> None:
        super().__init__(length, n_modes, prefix)
        self.EI = _value("rail bending stiffness EI (N m^2)", EI)
        self.mass = _value("rail mass per length m (kg/m)", mass)
        self.damping = None if damping is None else _value("rail damping per length c (N s/m^2)", damping, allow_zero=True)
        self.gravity = bool(gravity)
        self.symbols: dict[str, sp.Expr] = {}

    def add_to(self, model) -> "EulerBernoulliRail":
        """Declare the modal coordinates, parameters and energies in ``model``; returns ``self``."""
        p = self.prefix
        EI, m = self._bending_parameters(model)
        self.symbols = {"EI": EI, "m": m}
        try:
            self.coordinates = list(model.coordinates(self.modal_names()))
        except ModelError as exc:
            raise TrackError(f"rail {p!r}: {exc}") from None
        self.model = model
        half = sp.Float(self.length / 2)
        t = model.t
        qd2 = sp.Add(*[c.diff(t) ** 2 for c in self.coordinates])
        kin = m * half / 2 * qd2
        pot = sp.Add(*[EI * sp.Float(b ** 4) * half / 2 * c ** 2 for b, c in zip(self.wavenumbers(), self.coordinates)])
        return self._add_energies(model, m, kin, pot, qd2)

    def _add_energies(self, model, m, kin: sp.Expr, pot: sp.Expr, qd2: sp.Expr) -> "EulerBernoulliRail":
        """Add ``kin``, ``pot`` and the rail's weight to the model, and the modal damping
        ``D = c_r L/4 sum q_k'^2`` (``qd2`` = the sum of the squared modal rates).

        The weight per length ``m g`` does work ``m g int_0^L w dx = m g sum_k q_k 2L/(k pi)`` over the
        odd modes ``k``.
        """
        p = self.prefix
        half = sp.Float(self.length / 2)
        if self.gravity:
            g = sp.Float(GRAVITY)
            pot -= sp.Add(*[m * g * sp.Float(2 * self.length / (k * math.pi)) * c
                            for k, c in enumerate(self.coordinates, start=1) if k % 2 == 1])
        model.kinetic_energy = model.kinetic_energy + kin
        model.potential_energy = model.potential_energy + pot
        if self.damping is not None:
            c_r = _param(model, f"{p}_c", self.damping, "rail viscous damping per length (N s/m^2)")
            self.symbols["c"] = c_r
            model.dissipation = model.dissipation + c_r * half / 2 * qd2
        return self


class TimoshenkoRail(EulerBernoulliRail):
    r"""A Timoshenko rail, simply supported: ``w = sum q_k sin(k pi x/L)``, ``psi = sum p_k cos(k pi x/L)``.

    Parameters
    ----------
    length, n_modes, EI, mass, damping, gravity, prefix
        As :class:`EulerBernoulliRail`.
    kappa_GA : float
        Shear stiffness ``kappa G A`` (N), > 0; parameter ``<prefix>_kGA``.
    rotary_inertia : float
        ``rho I`` (kg m), > 0; parameter ``<prefix>_rhoI``.

    Notes
    -----
    The rotation coordinates are ``p_<prefix><k>``.  As ``kappa G A -> inf`` and
    ``rho I -> 0`` the bending frequencies tend to the Euler–Bernoulli ones
    ``(k pi / L)^2 sqrt(EI/m)``; for finite values each mode pair has the Timoshenko
    frequencies (the roots of the 2x2 modal eigenproblem), lower than Euler–Bernoulli's.
    """

    def __init__(self, length: float, n_modes: int, EI: Any, mass: Any, kappa_GA: Any, rotary_inertia: Any,
                 damping: Any = None, gravity: bool = False, prefix: str = "r") -> None:
        super().__init__(length, n_modes, EI, mass, damping, gravity, prefix)
        self.kappa_GA = _value("rail shear stiffness kappa G A (N)", kappa_GA)
        self.rotary_inertia = _value("rail rotary inertia rho I (kg m)", rotary_inertia)
        self.rotations: list = []

    def rotation_names(self) -> list[str]:
        """Names of the rotation coordinates, ``p_<prefix>1 .. p_<prefix>N``."""
        return [f"p_{self.prefix}{k}" for k in range(1, self.n_modes + 1)]

    def add_to(self, model) -> "TimoshenkoRail":
        """Declare both coordinate sets, the parameters and the energies; returns ``self``."""
        p = self.prefix
        EI, m = self._bending_parameters(model)
        kGA = _param(model, f"{p}_kGA", self.kappa_GA, "rail shear stiffness kappa G A (N)")
        rI = _param(model, f"{p}_rhoI", self.rotary_inertia, "rail rotary inertia rho I (kg m)")
        self.symbols = {"EI": EI, "m": m, "kGA": kGA, "rhoI": rI}
        try:
            self.coordinates = list(model.coordinates(self.modal_names()))
            self.rotations = list(model.coordinates(self.rotation_names()))
        except ModelError as exc:
            raise TrackError(f"rail {p!r}: {exc}") from None
        self.model = model
        half = sp.Float(self.length / 2)
        t = model.t
        kin = half / 2 * sp.Add(*[m * c.diff(t) ** 2 + rI * r.diff(t) ** 2 for c, r in zip(self.coordinates, self.rotations)])
        pot = half / 2 * sp.Add(*[EI * sp.Float(b ** 2) * r ** 2 + kGA * (sp.Float(b) * c - r) ** 2
                                  for b, c, r in zip(self.wavenumbers(), self.coordinates, self.rotations)])
        return self._add_energies(model, m, kin, pot, sp.Add(*[c.diff(t) ** 2 for c in self.coordinates]))

    def modal_frequencies(self) -> np.ndarray:
        """Lower (bending) natural frequency of each mode pair (rad/s), numeric defaults."""
        EI, m, kGA, rI = float(self.EI), float(self.mass), float(self.kappa_GA), float(self.rotary_inertia)
        out = []
        for b in self.wavenumbers():
            K = np.array([[kGA * b * b, -kGA * b], [-kGA * b, EI * b * b + kGA]])
            Mm = np.diag([m, rI])
            w2 = np.sort(np.real(np.linalg.eigvals(np.linalg.solve(Mm, K))))
            out.append(math.sqrt(w2[0]))
        return np.array(out)
