r"""A finite-element rail: Euler–Bernoulli (Hermite cubic) or Timoshenko beam elements.

The rail ``0 <= x <= L`` is cut into ``n_e`` equal elements of length ``l_e = L / n_e`` with the
nodes ``x_i = i l_e`` (``i = 0..n_e``).  Each node carries the deflection ``w_i`` (positive
**down**, the convention of :mod:`lagrange_gen.track`) and the cross-section rotation
``theta_i`` (``= w'`` at the node for Euler–Bernoulli).  On element ``e`` (nodes ``e``,
``e + 1``, local coordinate ``xi = (x - x_e) / l_e``)

.. math:: w(x, t) = \sum_{a=1}^{4} N_a(\xi)\, d_a(t), \qquad
          \psi(x, t) = \sum_{a=1}^{4} H_a(\xi)\, d_a(t), \qquad
          d = [w_e, \theta_e, w_{e+1}, \theta_{e+1}],

with the shear parameter ``Phi = 12 EI / (kappa G A l_e^2)`` and (the interdependent
interpolation of Timoshenko elements; ``Phi = 0`` gives the Hermite cubics and ``psi = w'``)

.. math::
    N_1 = \frac{2\xi^3 - 3\xi^2 - \Phi\xi + 1 + \Phi}{1 + \Phi}, \quad
    N_2 = l_e \frac{\xi^3 - (2 + \Phi/2)\xi^2 + (1 + \Phi/2)\xi}{1 + \Phi}, \quad
    N_3 = \frac{-2\xi^3 + 3\xi^2 + \Phi\xi}{1 + \Phi}, \quad
    N_4 = l_e \frac{\xi^3 - (1 - \Phi/2)\xi^2 - (\Phi/2)\xi}{1 + \Phi},

    H_1 = \frac{6(\xi^2 - \xi)}{(1 + \Phi) l_e}, \quad
    H_2 = \frac{3\xi^2 - (4 + \Phi)\xi + 1 + \Phi}{1 + \Phi}, \quad
    H_3 = -H_1, \quad
    H_4 = \frac{3\xi^2 - (2 - \Phi)\xi}{1 + \Phi}.

The energies are assembled from the element integrals (Gauss quadrature, exact for these
polynomials):

.. math::
    T = \tfrac12 \dot d^T (m M_w + \rho I M_\psi) \dot d, \qquad
    V = \tfrac12 d^T (EI K_b + \kappa G A K_s) d - m g f^T d, \qquad
    D = \tfrac12 c\, \dot d^T M_w \dot d,

``M_w = int N^T N dx``, ``M_psi = int H^T H dx``, ``K_b = int H'^T H' dx``,
``K_s = int (N' - H)^T (N' - H) dx`` and ``f = int N dx`` (the weight, ``gravity=True`` only).
``K_b`` and ``K_s`` (and the damping) reach the model as constant quadratic forms
(:meth:`lagrange_gen.Model.quadratic_potential` / ``quadratic_dissipation``, factors the
parameters ``<p>_EI``, ``<p>_kGA``, ``<p>_c``): no sympy energy is built or differentiated for
them; the kinetic energy is written out (banded, ``O(n)`` terms).  For Timoshenko elements the
shape functions are fixed at the default ``Phi``: changing ``<p>_EI`` or ``<p>_kGA`` at run time
keeps a valid Ritz approximation on that basis, exact only at the defaults.

Boundary conditions (``ends``): ``"pinned"`` (``w_0 = w_n = 0``, as the modal rails; the default),
``"clamped"`` (``w`` and ``theta`` zero at both ends) or ``"free"``.  The fixed nodal values are
not coordinates.

Supports (:class:`.DiscreteSupports`) and moving wheels (:class:`.MovingContact`) use the rail
through its interpolation: a fixed point ``x_j`` gives the constant row ``N(x_j)`` (a support at a
node couples that node's deflection alone; anywhere else, the four values of its element).  A
moving point ``x_c(t) = x0 + V t`` gives, for every coordinate, a ``Piecewise`` over the two
elements that coordinate belongs to, the branch chosen by ``x_c(t) < x_i`` (:meth:`shape`, used
by loads and outputs).  A moving contact instead gets one contact element per rail element
(:meth:`element_pieces`): element ``e``'s force is ``law(delta_e)`` while ``x_e <= x_c < x_{e+1}``
and zero otherwise, with ``delta_e`` the penetration on that element's polynomial interpolation.
The derivation turns each condition ``x_c(t) - x_i`` into a located event
(:mod:`lagrange_gen.derivation.nonsmooth`): the element switch is located, not sampled.  With a
law that can be frozen (no fractional power) the integrators stop at the crossing and continue
on the next element; a Hertz law's relations are located but not frozen (issue 26), and its
force, C1 across a node, is evaluated freely through the crossing (``events=False`` then gives
the same run, faster).  Usage::

    from lagrange_gen.track import DiscreteSupports, FiniteElementRail, MovingContact
    rail = FiniteElementRail(length=24.6, n_elements=43, EI=6.625e6, mass=60.64).add_to(model)
    DiscreteSupports([0.6 * j for j in range(1, 41)], k_pad=7.8e7, c_pad=5e4).add_to(model, rail)
    MovingContact("c1", rail, wheel=zw, x0=5.0, speed=V, law=law).add_to(model)
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
import sympy as sp

from lagrange_gen.common.errors import ModelError
from lagrange_gen.track._validation import TrackError
from lagrange_gen.track.rail import GRAVITY, ModalRail, _param, _value

__all__ = ["FiniteElementRail", "ELEMENTS", "ENDS"]

ELEMENTS = ("euler-bernoulli", "timoshenko")
"""The element types of :class:`FiniteElementRail`."""

ENDS = ("pinned", "clamped", "free")
"""The end conditions of :class:`FiniteElementRail`."""

_GAUSS = np.polynomial.legendre.leggauss(6)  # exact to degree 11 on [-1, 1]


def _local_shapes(le: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (4 shapes x powers xi^0..xi^3) of ``N_a(xi)`` and ``H_a(xi)`` (module docstring)."""
    s = 1.0 / (1.0 + phi)
    N = s * np.array([[1 + phi, -phi, -3.0, 2.0],
                      [0.0, le * (1 + phi / 2), -le * (2 + phi / 2), le],
                      [0.0, phi, 3.0, -2.0],
                      [0.0, -le * phi / 2, -le * (1 - phi / 2), le]])
    H = s * np.array([[0.0, -6.0 / le, 6.0 / le, 0.0],
                      [1 + phi, -(4 + phi), 3.0, 0.0],
                      [0.0, 6.0 / le, -6.0 / le, 0.0],
                      [0.0, -(2 - phi), 3.0, 0.0]])
    return N, H


def _poly(c: np.ndarray, xi: np.ndarray) -> np.ndarray:
    """Values of the cubics with coefficient rows ``c`` (k, 4) at ``xi``: array (len(xi), k)."""
    return np.power.outer(np.asarray(xi, dtype=float), np.arange(4)) @ c.T


def _dpoly(c: np.ndarray) -> np.ndarray:
    """Coefficients of the xi-derivatives of the cubics ``c`` (k, 4)."""
    d = np.zeros_like(c)
    d[:, :3] = c[:, 1:] * np.arange(1, 4)
    return d


def element_matrices(le: float, phi: float = 0.0) -> dict[str, np.ndarray]:
    """The 4x4 element integrals ``Mw, Mpsi, Kb, Ks`` and the 4-vector ``f`` (module docstring).

    ``Kb`` and ``Ks`` are per unit ``EI`` and ``kappa G A``; ``Mw`` and ``Mpsi`` per unit ``m``
    and ``rho I``; ``f = int N dx``.  With ``phi = 0``, ``EI Kb`` is the Hermite stiffness
    ``EI / l^3 [[12, 6l, -12, 6l], [6l, 4l^2, -6l, 2l^2], ...]`` and ``m Mw`` the consistent mass
    ``m l / 420 [[156, 22l, 54, -13l], ...]``.
    """
    N, H = _local_shapes(le, phi)
    g, wts = _GAUSS
    xi, wq = (g + 1) / 2, wts / 2 * le   # dx = le dxi
    Nv, Hv = _poly(N, xi), _poly(H, xi)
    dN, dH = _poly(_dpoly(N), xi) / le, _poly(_dpoly(H), xi) / le
    gam = dN - Hv
    return {"Mw": (Nv * wq[:, None]).T @ Nv, "Mpsi": (Hv * wq[:, None]).T @ Hv,
            "Kb": (dH * wq[:, None]).T @ dH, "Ks": (gam * wq[:, None]).T @ gam, "f": wq @ Nv}


class FiniteElementRail(ModalRail):
    """A rail of beam finite elements (see the module docstring).

    Parameters
    ----------
    length : float
        ``L`` (m), > 0.
    n_elements : int
        Number of equal elements ``n_e`` (>= 1); ``n_e + 1`` nodes.
    EI : float, (float, unit) or sympy expression
        Bending stiffness (N m^2), > 0; parameter ``<prefix>_EI``.
    mass : float, (float, unit) or sympy expression
        Mass per unit length (kg/m), > 0; parameter ``<prefix>_m``.
    damping : float, optional
        Viscous damping per unit length (N s/m^2), >= 0; parameter ``<prefix>_c``.
    gravity : bool
        Add the rail's weight (default False).
    prefix : str
        Name prefix: coordinates ``w_<prefix><i>`` and ``th_<prefix><i>`` (node ``i``), parameters
        ``<prefix>_EI``, ... (default ``"r"``).
    element : {"euler-bernoulli", "timoshenko"}
        Element type (default Euler–Bernoulli, Hermite cubic).
    kappa_GA, rotary_inertia : float, optional
        Shear stiffness ``kappa G A`` (N) and rotary inertia ``rho I`` (kg m), > 0: needed by
        (and only by) Timoshenko elements; parameters ``<prefix>_kGA``, ``<prefix>_rhoI``.
    ends : {"pinned", "clamped", "free"}
        End conditions at ``x = 0`` and ``x = L`` (default pinned, as the modal rails).

    Attributes
    ----------
    coordinates : list
        The free nodal values, in node order ``w_0, th_0, w_1, th_1, ...`` (the fixed ones left
        out), once :meth:`add_to` has run.
    n_modes : int
        The number of those coordinates (the length of every interpolation row).
    """

    def __init__(self, length: float, n_elements: int, EI: Any, mass: Any, damping: Any = None,
                 gravity: bool = False, prefix: str = "r", element: str = "euler-bernoulli",
                 kappa_GA: Any = None, rotary_inertia: Any = None, ends: str = "pinned") -> None:
        if isinstance(n_elements, bool) or not isinstance(n_elements, (int, np.integer)) or n_elements < 1:
            raise TrackError(f"finite-element rail: n_elements must be an integer >= 1, got {n_elements!r}")
        if element not in ELEMENTS:
            raise TrackError(f"finite-element rail: element must be one of {', '.join(ELEMENTS)}, got {element!r}")
        if ends not in ENDS:
            raise TrackError(f"finite-element rail: ends must be one of {', '.join(ENDS)}, got {ends!r}")
        super().__init__(length, 1, prefix)
        self.n_elements = int(n_elements)
        self.element = element
        self.ends = ends
        self.EI = _value("rail bending stiffness EI (N m^2)", EI)
        self.mass = _value("rail mass per length m (kg/m)", mass)
        self.damping = None if damping is None else _value("rail damping per length c (N s/m^2)", damping, allow_zero=True)
        self.gravity = bool(gravity)
        if element == "timoshenko":
            if kappa_GA is None or rotary_inertia is None:
                raise TrackError("finite-element rail: Timoshenko elements need kappa_GA (N) and rotary_inertia (kg m)")
            self.kappa_GA = _value("rail shear stiffness kappa G A (N)", kappa_GA)
            self.rotary_inertia = _value("rail rotary inertia rho I (kg m)", rotary_inertia)
            for nm, v in (("EI", self.EI), ("kappa_GA", self.kappa_GA)):
                if isinstance(v, sp.Basic) and not v.is_number:
                    raise TrackError(f"finite-element rail: Timoshenko elements need a numeric {nm} (their shape "
                                     f"functions depend on 12 EI / (kappa G A l_e^2)); declare the parameter yourself "
                                     f"only for Euler-Bernoulli elements")
        else:
            if kappa_GA is not None or rotary_inertia is not None:
                raise TrackError("finite-element rail: kappa_GA and rotary_inertia are for element='timoshenko' only")
            self.kappa_GA = self.rotary_inertia = None
        self.symbols: dict[str, sp.Expr] = {}
        # global numbering: node i has local dofs (2i, 2i + 1) = (w_i, theta_i); fixed ones map to -1
        fixed = set()
        if ends in ("pinned", "clamped"):
            fixed |= {0, 2 * self.n_elements}
        if ends == "clamped":
            fixed |= {1, 2 * self.n_elements + 1}
        self._dof = -np.ones(2 * (self.n_elements + 1), dtype=int)
        free = [k for k in range(self._dof.size) if k not in fixed]
        self._dof[free] = np.arange(len(free))
        self._names = [f"{'w' if k % 2 == 0 else 'th'}_{prefix}{k // 2}" for k in free]
        self.n_modes = len(free)
        if self.n_modes == 0:  # pragma: no cover - n_e >= 1 always leaves the rotations of pinned ends
            raise TrackError("finite-element rail: no free nodal value is left")

    # ------------------------------------------------------------ geometry and shapes
    @property
    def element_length(self) -> float:
        """``l_e = L / n_e`` (m)."""
        return self.length / self.n_elements

    def node_positions(self) -> np.ndarray:
        """The node positions ``x_i = i l_e`` (m), ``i = 0..n_e``."""
        return np.linspace(0.0, self.length, self.n_elements + 1)

    def shear_parameter(self) -> float:
        """``Phi = 12 EI / (kappa G A l_e^2)`` at the defaults (0 for Euler–Bernoulli elements)."""
        if self.element != "timoshenko":
            return 0.0
        return 12.0 * float(self.EI) / (float(self.kappa_GA) * self.element_length ** 2)

    def wavenumbers(self) -> np.ndarray:
        """Not defined for a finite-element rail (it has nodes, not sine modes)."""
        raise TrackError(f"rail {self.prefix!r} is a finite-element rail: it has nodal coordinates, no wavenumbers")

    def modal_names(self) -> list[str]:
        """Names of the rail's coordinates (the free nodal values, ``w_<p><i>`` / ``th_<p><i>``)."""
        return list(self._names)

    dof_names = modal_names

    def _locate(self, xv: float) -> tuple[int, float]:
        """Element index ``e`` and local ``xi`` of a point (the left element at an inner node)."""
        e = min(int(xv / self.element_length), self.n_elements - 1)
        return e, xv / self.element_length - e

    def mode_values(self, x) -> np.ndarray:
        """The interpolation rows at the points ``x``: ``(len(x), n_modes)``, ``w(x) = row @ coordinates``."""
        xs = np.atleast_1d(np.asarray(x, dtype=float))
        N, _ = _local_shapes(self.element_length, self.shear_parameter())
        out = np.zeros((xs.size, self.n_modes))
        for r, xv in enumerate(xs):
            e, xi = self._locate(self.check_point(xv))
            vals = _poly(N, [xi])[0]
            for a, k in enumerate(range(2 * e, 2 * e + 4)):
                if self._dof[k] >= 0:
                    out[r, self._dof[k]] += vals[a]
        out[np.abs(out) < 1e-13] = 0.0
        return out

    def shape(self, x) -> list:
        """The interpolation of ``w`` at ``x``, one entry per coordinate.

        A number ``x`` (checked to lie on the rail) gives floats, exact zeros off its element; a
        sympy expression (a moving point ``x0 + V t``) gives for each coordinate the
        ``Piecewise`` of its shape functions on the (at most two) elements holding its node,
        chosen by ``x < x_i`` conditions on the node positions, zero elsewhere.
        """
        if not (isinstance(x, sp.Basic) and x.free_symbols):
            return [sp.Float(v) if v != 0.0 else sp.S.Zero for v in self.mode_values(x)[0]]
        le, ne = self.element_length, self.n_elements
        N, _ = _local_shapes(le, self.shear_parameter())
        nodes = self.node_positions()
        xis = [sp.Float(1.0 / le) * (x - sp.Float(nodes[e])) for e in range(ne)]
        below = [x < sp.Float(nodes[i]) for i in range(ne + 1)]
        below[ne] = x <= sp.Float(self.length)
        out = [sp.S.Zero] * self.n_modes
        for k in range(self._dof.size):
            c = self._dof[k]
            if c < 0:
                continue
            node = k // 2
            pieces = []
            if node > 0:   # the element on the left of the node: local dof 2 or 3
                e, a = node - 1, 2 + k % 2
                if e > 0:
                    pieces.append((sp.S.Zero, below[e]))
                pieces.append((_cubic(N[a], xis[e]), below[node]))
            if node < ne:  # the element on the right: local dof 0 or 1
                e, a = node, k % 2
                if not pieces and e > 0:
                    pieces.append((sp.S.Zero, below[e]))
                pieces.append((_cubic(N[a], xis[e]), below[node + 1]))
            pieces.append((sp.S.Zero, True))
            out[c] = sp.Piecewise(*pieces)
        return out

    def element_pieces(self, x: sp.Expr, start: float = 0.0) -> list[tuple]:
        """For a moving point ``x``: ``[(e, on_e, w_e), ...]``, one per element ``e`` it can reach from ``start``.

        ``on_e`` is the condition ``x_e <= x < x_{e+1}`` (``x <= L`` on the last element) and
        ``w_e`` the element's interpolation ``sum_a N_a(xi_e) d_a`` (a polynomial in ``x``, no
        ``Piecewise``).  :class:`.MovingContact` gives each element a contact of its own, acting
        only while ``on_e`` holds, so that a one-sided law ``max(0, delta)`` never wraps a
        ``Piecewise`` of the whole rail (whose folding grows exponentially with the elements).
        A point moving towards ``+x`` from ``start`` never reaches the elements behind it: they
        are left out (the first element kept has no lower bound).
        """
        self._require()
        le, ne = self.element_length, self.n_elements
        N, _ = _local_shapes(le, self.shear_parameter())
        nodes = self.node_positions()
        first = self._locate(self.check_point(start, "moving point start"))[0]
        out = []
        for e in range(first, ne):
            xi = sp.Float(1.0 / le) * (x - sp.Float(nodes[e]))
            terms = []
            for a, k in enumerate(range(2 * e, 2 * e + 4)):
                if self._dof[k] >= 0:
                    terms.append(_cubic(N[a], xi) * self.coordinates[self._dof[k]])
            upper = x <= sp.Float(self.length) if e == ne - 1 else x < sp.Float(nodes[e + 1])
            cond = upper if e == first else sp.And(x >= sp.Float(nodes[e]), upper)
            out.append((e, cond, sp.Add(*terms)))
        return out

    def deflection(self, x) -> sp.Expr:
        """``w(x, t)`` (positive down) as a sympy expression: the interpolation of the nodal values."""
        self._require()
        return sp.Add(*[c * s for c, s in zip(self.coordinates, self.shape(x)) if s != 0])

    def static_deflection_from(self, q, x) -> np.ndarray:
        """``w(x)`` from a vector of the rail's coordinates ``q`` (n_modes,) (e.g. a static equilibrium)."""
        qv = np.asarray(q, dtype=float).reshape(-1)
        if qv.size != self.n_modes:
            raise TrackError(f"static_deflection_from: expected the {self.n_modes} nodal values of rail "
                             f"{self.prefix!r}, got {qv.size}")
        return self.mode_values(x) @ qv

    def support_allowed(self, x: float) -> bool:
        """Whether a discrete support may sit at ``x``: anywhere on the rail but on a fixed end node."""
        if self.ends == "free":
            return 0.0 <= x <= self.length
        return 0.0 < x < self.length

    # ------------------------------------------------------------ assembly
    def matrices(self) -> dict[str, np.ndarray]:
        """The assembled numeric matrices over :attr:`coordinates` (per unit of their factors).

        Returns
        -------
        dict
            ``Mw`` (per unit ``m``), ``Mpsi`` (per unit ``rho I``), ``Kb`` (per unit ``EI``),
            ``Ks`` (per unit ``kappa G A``), ``f`` (``int N dx``), and ``M``, ``K`` at the
            numeric defaults (``m Mw + rho I Mpsi``, ``EI Kb + kappa G A Ks``; numbers only).
        """
        loc = element_matrices(self.element_length, self.shear_parameter())
        n = self.n_modes
        out = {k: np.zeros((n, n)) for k in ("Mw", "Mpsi", "Kb", "Ks")}
        out["f"] = np.zeros(n)
        for e in range(self.n_elements):
            idx = self._dof[2 * e:2 * e + 4]
            keep = idx >= 0
            gi = idx[keep]
            for k in ("Mw", "Mpsi", "Kb", "Ks"):
                out[k][np.ix_(gi, gi)] += loc[k][np.ix_(keep, keep)]
            out["f"][gi] += loc["f"][keep]
        for k in ("Mw", "Mpsi", "Kb", "Ks"):
            A = out[k]
            A[np.abs(A) < 1e-14 * max(1.0, float(np.abs(A).max()))] = 0.0
            out[k] = (A + A.T) / 2
        try:
            m, ei = float(self.mass), float(self.EI)
            timo = self.element == "timoshenko"
            out["M"] = m * out["Mw"] + (float(self.rotary_inertia) * out["Mpsi"] if timo else 0.0)
            out["K"] = ei * out["Kb"] + (float(self.kappa_GA) * out["Ks"] if timo else 0.0)
        except TypeError:
            pass  # symbolic EI or m: the factors are the user's parameters
        return out

    def natural_frequencies(self, count: int | None = None) -> np.ndarray:
        """The rail's own natural frequencies (rad/s, ascending) at the numeric defaults, no supports."""
        from scipy.linalg import eigh

        A = self.matrices()
        if "K" not in A:
            raise TrackError("natural_frequencies: EI or the mass is symbolic; give numbers")
        w2 = eigh(A["K"], A["M"], eigvals_only=True)
        w = np.sqrt(np.clip(w2, 0.0, None))
        return w if count is None else w[:int(count)]

    def add_to(self, model) -> "FiniteElementRail":
        """Declare the nodal coordinates, the parameters and the energies in ``model``; returns ``self``."""
        p = self.prefix
        EI, m = self._bending_parameters(model)
        self.symbols = {"EI": EI, "m": m}
        timo = self.element == "timoshenko"
        if timo:
            self.symbols["kGA"] = _param(model, f"{p}_kGA", self.kappa_GA, "rail shear stiffness kappa G A (N)")
            self.symbols["rhoI"] = _param(model, f"{p}_rhoI", self.rotary_inertia, "rail rotary inertia rho I (kg m)")
        try:
            self.coordinates = list(model.coordinates(self._names))
        except ModelError as exc:
            raise TrackError(f"rail {p!r}: {exc}") from None
        self.model = model
        A = self.matrices()
        t = model.t
        rates = [c.diff(t) for c in self.coordinates]
        kin = m * _form(A["Mw"], rates)
        if timo:
            kin = kin + self.symbols["rhoI"] * _form(A["Mpsi"], rates)
        try:
            model.quadratic_potential(A["Kb"], self.coordinates, factor=EI)
            if timo:
                model.quadratic_potential(A["Ks"], self.coordinates, factor=self.symbols["kGA"])
            if self.damping is not None:
                c_r = _param(model, f"{p}_c", self.damping, "rail viscous damping per length (N s/m^2)")
                self.symbols["c"] = c_r
                model.quadratic_dissipation(A["Mw"], self.coordinates, factor=c_r)
        except ModelError as exc:
            raise TrackError(f"rail {p!r}: {exc}") from None
        model.kinetic_energy = model.kinetic_energy + kin
        if self.gravity:
            g = sp.Float(GRAVITY)
            model.potential_energy = model.potential_energy - m * g * sp.Add(
                *[sp.Float(v) * c for v, c in zip(A["f"], self.coordinates) if v != 0.0])
        return self


def _cubic(c: np.ndarray, xi: sp.Expr) -> sp.Expr:
    """``c0 + c1 xi + c2 xi^2 + c3 xi^3`` in Horner form, zero coefficients dropped."""
    out = sp.S.Zero
    for v in c[::-1]:
        out = out * xi + (sp.Float(v) if abs(v) > 1e-15 else sp.S.Zero)
    return out


def _form(A: np.ndarray, xs: list) -> sp.Expr:
    """``x^T A x / 2`` for a symmetric numeric ``A``, written out over its upper triangle."""
    terms = []
    n = A.shape[0]
    for i in range(n):
        if A[i, i] != 0.0:
            terms.append(sp.Float(A[i, i] / 2) * xs[i] ** 2)
        for j in np.nonzero(A[i, i + 1:])[0] + i + 1:
            terms.append(sp.Float(A[i, j]) * xs[i] * xs[j])
    return sp.Add(*terms)


def winkler_point_load(x, P: float, EI: float, k: float) -> np.ndarray:
    """Deflection of an infinite Euler–Bernoulli beam on a Winkler foundation under a point load.

    ``w(x) = P beta / (2 k) exp(-beta |x|) (cos beta|x| + sin beta|x|)``, ``beta = (k / 4EI)^(1/4)``
    (``x`` measured from the load, m; ``k`` the foundation modulus, N/m^2).
    """
    beta = (k / (4.0 * EI)) ** 0.25
    ax = np.abs(np.asarray(x, dtype=float))
    return P * beta / (2.0 * k) * np.exp(-beta * ax) * (np.cos(beta * ax) + np.sin(beta * ax))


def pinned_frequencies(L: float, EI: float, m: float, count: int) -> np.ndarray:
    """Pinned–pinned Euler–Bernoulli frequencies ``(k pi / L)^2 sqrt(EI/m)``, ``k = 1..count`` (rad/s)."""
    return (np.arange(1, count + 1) * math.pi / L) ** 2 * math.sqrt(EI / m)
