r"""Discrete rail supports: rail pads, sleepers, ballast and subgrade (the 3-layer track).

Each support ``j`` at a fixed point ``x_j`` of a modal rail (:mod:`.rail`) is a chain of
spring–damper elements, every displacement positive **down**:

* the rail pad, deflection ``w(x_j, t) - z_s,j`` (stiffness ``k_pad``, damping ``c_pad``):
  by default as constant matrix quadratic forms (:meth:`DiscreteSupports.pad_matrix`, handed
  to :meth:`lagrange_gen.Model.quadratic_potential` / ``quadratic_dissipation``), with
  ``pad_matrix=False`` as the expanded sympy energy and dissipation of
  :meth:`DiscreteSupports._pad_forms`, with ``pad_elements=True`` as the element ``pad_<p><j>``;
* ``bal_<p><j>``: the ballast under the sleeper, deflection ``z_s,j - z_b,j``;
* ``sub_<p><j>``: the subgrade under the ballast block, deflection ``z_b,j``;
* optionally ``shr_<p><j>``: the shear spring–damper between neighbouring ballast blocks,
  deflection ``z_b,j+1 - z_b,j`` (Zhai's ballast shear coupling).

The number of layers follows from the masses given: without ``sleeper_mass`` the pad ties the
rail to the ground (deflection ``w(x_j)``, one layer); with ``sleeper_mass`` only, the ballast
spring ties the sleeper (coordinate ``zs_<p><j>``) to the ground (two layers); with
``ballast_mass`` too, the ballast block (``zb_<p><j>``) rests on the subgrade (three layers, seed
003).  Each element gives the generalised forces ``Q_i = -F dd/dq_i``; the pad couples every
rail mode ``k`` through the constant ``phi_k(x_j) = sin(k pi x_j / L)``.

The property values are shared by all supports and become model parameters ``<p>_kp``,
``<p>_cp``, ``<p>_ms``, ``<p>_kb``, ``<p>_cb``, ``<p>_mb``, ``<p>_kf``, ``<p>_cf``, ``<p>_kw``,
``<p>_cw`` (prefix ``p``, default ``"s"``), so they can be changed at run time.

For the closed-form checks, the pads of a one-layer support at spacing ``a`` smear into a
Winkler foundation of modulus ``k = k_pad / a`` (:meth:`DiscreteSupports.foundation_modulus`).
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
import sympy as sp

from lagrange_gen.common.errors import ModelError
from lagrange_gen.track._validation import TrackError
from lagrange_gen.track.rail import GRAVITY, ModalRail, _param, _value

__all__ = ["DiscreteSupports", "uniform_positions"]


def uniform_positions(length: float, spacing: float, first: float | None = None) -> np.ndarray:
    """Support positions ``first, first + a, ...`` inside ``(0, L)``; default ``first = a/2``.

    Raises
    ------
    TrackError
        For a non-positive spacing or length, or a first position outside the rail.
    """
    L = float(_value("rail length L (m)", length))
    a = float(_value("support spacing (m)", spacing))
    x0 = a / 2 if first is None else float(_value("first support position (m)", first, allow_zero=True))
    if x0 > L:
        raise TrackError(f"first support position {x0:g} m lies beyond the rail end L = {L:g} m")
    xs = np.arange(x0, L + 1e-12 * L, a)
    return xs[(xs > 0) & (xs < L)] if xs.size else xs


class DiscreteSupports:
    """Sleeper supports of a modal rail (see the module docstring for the layers).

    Parameters
    ----------
    positions : sequence of float
        Support points ``x_j`` (m), strictly inside the rail, strictly increasing.
    k_pad, c_pad : float
        Rail-pad stiffness (N/m, > 0) and damping (N s/m, >= 0).
    sleeper_mass : float, optional
        Sleeper mass per support and rail (kg); gives the sleeper coordinates ``zs_<p><j>``.
    k_ballast, c_ballast : float, optional
        Ballast stiffness and damping under a sleeper (needed with ``sleeper_mass``).
    ballast_mass : float, optional
        Vibrating ballast mass per support (kg); gives ``zb_<p><j>`` (needs ``sleeper_mass``).
    k_subgrade, c_subgrade : float, optional
        Subgrade stiffness and damping under a ballast block (needed with ``ballast_mass``).
    k_shear, c_shear : float, optional
        Shear coupling between neighbouring ballast blocks (three layers only).
    gravity : bool
        Add the weights of sleepers and ballast blocks (positive down).
    prefix : str
        Name prefix (default ``"s"``).
    pad_elements : bool
        Declare each pad as a named element ``pad_<p><j>`` (its force in ``result.forces``).
        Default False: the pads enter as quadratic forms (potential and Rayleigh dissipation),
        which keeps large models small; use :meth:`output_pad_force` for the force of a chosen pad.
    pad_matrix : bool
        With ``pad_elements=False``: hand the pad forms to the model as matrices
        (:meth:`pad_matrix`, default True), which the derivation turns into generalised forces
        without building or differentiating sympy energy terms; False writes them as expanded
        sympy energies (:meth:`_pad_forms`), the same equations at a much higher sympy cost.
    """

    def __init__(self, positions: Sequence[float], k_pad: Any, c_pad: Any = 0.0, sleeper_mass: Any = None,
                 k_ballast: Any = None, c_ballast: Any = 0.0, ballast_mass: Any = None, k_subgrade: Any = None,
                 c_subgrade: Any = 0.0, k_shear: Any = None, c_shear: Any = 0.0, gravity: bool = False,
                 prefix: str = "s", pad_elements: bool = False, pad_matrix: bool = True) -> None:
        try:
            xs = np.asarray(positions, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise TrackError(f"support positions must be numbers (m), got {positions!r}") from None
        if xs.size == 0:
            raise TrackError("support positions: at least one support is needed")
        if not np.all(np.isfinite(xs)):
            raise TrackError(f"support positions must be finite, got {xs.tolist()}")
        if xs.size > 1 and np.any(np.diff(xs) <= 0):
            i = int(np.argmax(np.diff(xs) <= 0))
            raise TrackError(f"support positions must increase strictly: x[{i}] = {xs[i]:g} m, x[{i + 1}] = {xs[i + 1]:g} m")
        self.positions = xs
        self.k_pad = _value("rail-pad stiffness k_pad (N/m)", k_pad)
        self.c_pad = _value("rail-pad damping c_pad (N s/m)", c_pad, allow_zero=True)
        self.sleeper_mass = None if sleeper_mass is None else _value("sleeper mass (kg)", sleeper_mass)
        self.ballast_mass = None if ballast_mass is None else _value("ballast mass (kg)", ballast_mass)
        if self.ballast_mass is not None and self.sleeper_mass is None:
            raise TrackError("supports: ballast_mass needs sleeper_mass (the ballast block carries a sleeper)")
        if self.sleeper_mass is not None and k_ballast is None:
            raise TrackError("supports: sleeper_mass needs k_ballast (the spring under the sleeper)")
        if self.ballast_mass is not None and k_subgrade is None:
            raise TrackError("supports: ballast_mass needs k_subgrade (the spring under the ballast block)")
        self.k_ballast = None if k_ballast is None else _value("ballast stiffness k_ballast (N/m)", k_ballast)
        self.c_ballast = _value("ballast damping c_ballast (N s/m)", c_ballast, allow_zero=True)
        self.k_subgrade = None if k_subgrade is None else _value("subgrade stiffness k_subgrade (N/m)", k_subgrade)
        self.c_subgrade = _value("subgrade damping c_subgrade (N s/m)", c_subgrade, allow_zero=True)
        if k_shear is not None and self.ballast_mass is None:
            raise TrackError("supports: k_shear couples ballast blocks; it needs ballast_mass")
        self.k_shear = None if k_shear is None else _value("ballast shear stiffness k_shear (N/m)", k_shear)
        self.c_shear = _value("ballast shear damping c_shear (N s/m)", c_shear, allow_zero=True)
        self.gravity = bool(gravity)
        if not isinstance(prefix, str) or not prefix.isidentifier():
            raise TrackError(f"supports prefix must be an identifier, got {prefix!r}")
        self.prefix = prefix
        self.pad_elements = bool(pad_elements)
        self.pad_matrix_forms = bool(pad_matrix)
        self.symbols: dict[str, sp.Expr] = {}
        self._pad_dissipation = None
        self.sleepers: list = []
        self.ballast: list = []
        self.rail: ModalRail | None = None

    @property
    def layers(self) -> int:
        """1 (pads only), 2 (pads, sleepers, ballast springs) or 3 (with ballast masses)."""
        return 1 if self.sleeper_mass is None else (2 if self.ballast_mass is None else 3)

    @property
    def spacing(self) -> float:
        """Mean support spacing (m); the rail length for a single support."""
        xs = self.positions
        return float(np.mean(np.diff(xs))) if xs.size > 1 else float("nan")

    def foundation_modulus(self) -> float:
        """Smeared Winkler modulus ``k_pad / spacing`` (N/m^2) of a one-layer support (numbers only)."""
        if self.positions.size < 2:
            raise TrackError("foundation_modulus: a single support has no spacing to smear its pad over")
        if isinstance(self.k_pad, sp.Basic):
            raise TrackError("foundation_modulus: k_pad is a symbolic expression; give a number")
        return float(self.k_pad) / self.spacing

    def n_coordinates(self) -> int:
        """How many coordinates the supports add (sleepers and ballast blocks)."""
        return self.positions.size * (self.layers - 1)

    def coupling_matrices(self, rail: ModalRail) -> tuple[np.ndarray, np.ndarray]:
        """``Phi`` (n_supports, N) with ``Phi_jk = sin(k pi x_j / L)`` and ``G = Phi^T Phi`` (N, N)."""
        Phi = rail.mode_values(self.positions)
        Phi[np.abs(Phi) < 1e-13] = 0.0
        G = Phi.T @ Phi
        G[np.abs(G) < 1e-12 * max(1.0, float(np.abs(G).max()))] = 0.0
        return Phi, G

    def pad_matrix(self, rail: ModalRail) -> tuple[list, np.ndarray]:
        """The pads' constant quadratic form: ``(coordinates, A)`` with ``sum_j (w_j - z_s,j)^2 = x^T A x``.

        ``x = [q_1..q_N, z_s,1..z_s,n]`` and ``A = [[G, -Phi^T], [-Phi, I]]`` (two or three
        layers), or ``x = q`` and ``A = G`` (one layer), with ``Phi`` and ``G = Phi^T Phi`` of
        :meth:`coupling_matrices`.  The pad potential is ``k_pad x^T A x / 2`` and the pad
        dissipation ``c_pad x'^T A x' / 2``.
        """
        Phi, G = self.coupling_matrices(rail)
        coords = list(rail.coordinates)
        if not self.sleepers:
            return coords, G
        n = len(self.sleepers)
        A = np.block([[G, -Phi.T], [-Phi, np.eye(n)]])
        return coords + list(self.sleepers), A

    def _pad_forms(self, rail: ModalRail, t) -> tuple[sp.Expr, sp.Expr]:
        """``sum_j (w_j - z_s,j)^2 / 2`` expanded with numeric coefficients, and the same in the rates.

        Expanded, the pad potential ``k_pad/2 [q^T G q - 2 q^T Phi^T z_s + z_s^T z_s]`` gives each
        modal equation ``N + n_supports`` terms instead of ``n_supports`` copies of the ``N``-term
        deflection: the generated code stays of size ``O(N (N + n_supports))``.  The cross term is
        written ``-sum_j z_j (sum_k Phi_jk q_k)`` (one product per sleeper, half the sympy
        products of the fully expanded ``-sum_jk Phi_jk q_k z_j``); its constant coefficients
        reach the generated code as a linear coupling block (:mod:`lagrange_gen.codegen.blocks`).
        """
        Phi, G = self.coupling_matrices(rail)
        N = rail.n_modes

        def form(qs, zs):
            terms = []
            for k in range(N):
                if G[k, k] != 0.0:
                    terms.append(sp.Float(G[k, k] / 2) * qs[k] ** 2)
                for m in range(k + 1, N):
                    if G[k, m] != 0.0:
                        terms.append(sp.Float(G[k, m]) * qs[k] * qs[m])
            for j, z in enumerate(zs):
                terms.append(z ** 2 / 2)
                # - z_j w(x_j): one product with the N-term deflection (not N products with z_j)
                w = sp.Add(*[sp.Mul(sp.Float(-Phi[j, k]), qs[k]) for k in range(N) if Phi[j, k] != 0.0])
                terms.append(sp.Mul(w, z))
            return sp.Add(*terms)

        qs = rail.coordinates
        zs = self.sleepers
        return form(qs, zs), form([c.diff(t) for c in qs], [z.diff(t) for z in zs])

    def pad_deflection(self, j: int) -> sp.Expr:
        """Deflection of pad ``j`` (0-based): ``w(x_j, t) - z_s,j`` (positive when compressed)."""
        if self.rail is None:
            raise TrackError(f"supports {self.prefix!r} are not in a model yet: call add_to(model, rail) first")
        if not (isinstance(j, (int, np.integer)) and 0 <= j < self.positions.size):
            raise TrackError(f"pad index {j!r} is not one of the {self.positions.size} supports (0..{self.positions.size - 1})")
        below = self.sleepers[j] if self.sleepers else sp.S.Zero
        return self.rail.deflection(float(self.positions[j])) - below

    def output_pad_force(self, model, name: str, j: int) -> sp.Expr:
        """Declare the output ``name`` = force of pad ``j``, ``k_pad d + c_pad d'`` (N, compression positive)."""
        d = self.pad_deflection(j)
        expr = self.symbols["kp"] * d + self.symbols["cp"] * d.diff(model.t)
        model.output(name, expr)
        return expr

    def add_to(self, model, rail: ModalRail) -> "DiscreteSupports":
        """Declare the support coordinates, parameters and elements on ``rail``; returns ``self``."""
        if self.rail is not None:
            raise TrackError(f"supports {self.prefix!r} are already in a model")
        if not isinstance(rail, ModalRail) or not rail.coordinates:
            raise TrackError("supports.add_to(model, rail): rail must be a modal or finite-element rail already added to the model (rail.add_to(model))")
        for j, x in enumerate(self.positions):
            if not rail.support_allowed(float(x)):
                raise TrackError(f"support {j} at x = {x:g} m lies outside rail {rail.prefix!r} (0 < x < L = {rail.length:g} m; "
                                 f"a support at a pinned or clamped end would act on a fixed node)")
        p, t, n = self.prefix, model.t, self.positions.size
        kp = _param(model, f"{p}_kp", self.k_pad, "rail-pad stiffness (N/m)")
        cp = _param(model, f"{p}_cp", self.c_pad, "rail-pad damping (N s/m)")
        self.symbols = {"kp": kp, "cp": cp}
        try:
            if self.layers >= 2:
                ms = _param(model, f"{p}_ms", self.sleeper_mass, "sleeper mass (kg)")
                kb = _param(model, f"{p}_kb", self.k_ballast, "ballast stiffness (N/m)")
                cb = _param(model, f"{p}_cb", self.c_ballast, "ballast damping (N s/m)")
                self.sleepers = list(model.coordinates([f"zs_{p}{j + 1}" for j in range(n)]))
            if self.layers == 3:
                mb = _param(model, f"{p}_mb", self.ballast_mass, "ballast mass (kg)")
                kf = _param(model, f"{p}_kf", self.k_subgrade, "subgrade stiffness (N/m)")
                cf = _param(model, f"{p}_cf", self.c_subgrade, "subgrade damping (N s/m)")
                self.ballast = list(model.coordinates([f"zb_{p}{j + 1}" for j in range(n)]))
            kin, pot = sp.S.Zero, sp.S.Zero
            g = sp.Float(GRAVITY)
            if self.pad_elements:
                for j, x in enumerate(self.positions):
                    below = self.sleepers[j] if self.sleepers else sp.S.Zero
                    model.element(f"pad_{p}{j + 1}", deflection=rail.deflection(float(x)) - below, stiffness=kp, damping=cp)
            elif self.pad_matrix_forms:
                coords, A = self.pad_matrix(rail)
                model.quadratic_potential(A, coords, factor=kp)
                model.quadratic_dissipation(A, coords, factor=cp)
            else:
                vq, dq = self._pad_forms(rail, t)
                pot += kp * vq
                self._pad_dissipation = cp * dq
            for j, x in enumerate(self.positions):
                if self.sleepers:
                    zs = self.sleepers[j]
                    kin += ms / 2 * zs.diff(t) ** 2
                    zb = self.ballast[j] if self.ballast else sp.S.Zero
                    model.element(f"bal_{p}{j + 1}", deflection=zs - zb, stiffness=kb, damping=cb)
                    if self.gravity:
                        pot -= ms * g * zs
                if self.ballast:
                    zb = self.ballast[j]
                    kin += mb / 2 * zb.diff(t) ** 2
                    model.element(f"sub_{p}{j + 1}", deflection=zb, stiffness=kf, damping=cf)
                    if self.gravity:
                        pot -= mb * g * zb
            if self.k_shear is not None:
                kw = _param(model, f"{p}_kw", self.k_shear, "ballast shear stiffness (N/m)")
                cw = _param(model, f"{p}_cw", self.c_shear, "ballast shear damping (N s/m)")
                for j in range(n - 1):
                    model.element(f"shr_{p}{j + 1}", deflection=self.ballast[j + 1] - self.ballast[j], stiffness=kw, damping=cw)
        except ModelError as exc:
            raise TrackError(f"supports {p!r}: {exc}") from None
        if getattr(self, "_pad_dissipation", None) is not None:
            model.dissipation = model.dissipation + self._pad_dissipation
        if kin != 0:
            model.kinetic_energy = model.kinetic_energy + kin
        if pot != 0:
            model.potential_energy = model.potential_energy + pot
        self.rail = rail
        return self
