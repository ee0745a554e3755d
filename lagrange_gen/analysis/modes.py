"""Modes of the linearisation about the static equilibrium.

The state matrix ``A`` of ``x' = A x``, ``x = [q (all n coordinates, half DOF included),
q'_f (the coordinates with inertia)]`` comes from :func:`lagrange_gen.runtime.linear.linearize` (or, in
sweeps, from :class:`LinearPoint`, which lambdifies ``M, C, K`` once).  Its eigenvalues
``lambda`` give the modes:

* a complex pair ``lambda, conj(lambda)`` (folded into one :class:`Mode`, ``Im lambda > 0``):
  natural frequency ``|lambda| / 2 pi``, damped frequency ``Im lambda / 2 pi``, damping ratio
  ``-Re lambda / |lambda|``;
* a real eigenvalue (an overdamped pair's member, or a first-order mode of the half DOF):
  ``frequency = 0``, ``damping_ratio = +1`` (decaying) or ``-1`` (divergent), ``kind = "real"``;
* rigid-body (zero) eigenvalues, ``|lambda| <= rigid_tol * max(1, sqrt(max |A_ij|))``, are left
  out (a free coordinate's double zero is exact or of the order of ``sqrt(eps |A|)``).

The shape is the coordinate part of the eigenvector scaled so that its largest entry is ``1``;
the energy shares split the modal kinetic energy ``v^H M_ff v`` (``v`` the modal velocities of the
coordinates with inertia) by rows, ``e_i = Re(conj(v_i) (M_ff v)_i) / v^H M_ff v``; they sum to 1.
A mode with no kinetic energy (a pure half-DOF relaxation) gets the shares of ``|shape|^2``.
The mass matrix of the shares is ``eom.M`` (the mass at ``q = 0``), also when the equilibrium lies
elsewhere.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from lagrange_gen.common.errors import ModelError, SimulationError

__all__ = ["Mode", "modes", "modes_of", "LinearPoint", "mode_table"]

RIGID_TOL = 1e-6


@dataclass
class Mode:
    """One mode of ``x' = A x`` (a complex pair folded, or a real eigenvalue).

    Attributes
    ----------
    eigenvalue : complex
        ``lambda`` (of a pair, the member with ``Im lambda > 0``), 1/s.
    natural_frequency : float
        ``|lambda| / 2 pi`` (Hz).
    frequency : float
        Damped frequency ``Im lambda / 2 pi`` (Hz); 0 for a real eigenvalue.
    damping_ratio : float
        ``-Re lambda / |lambda|``; negative: unstable.
    shape : dict
        ``{coordinate name: complex amplitude}``, the largest ``1``.
    energy : dict
        ``{coordinate name (with inertia): share of the modal kinetic energy}``, summing to 1.
    name : str
        The dominant coordinates by energy share, e.g. ``"q4 80 %, q5 10 %"`` (labels used when given).
    kind : str
        ``"oscillatory"`` or ``"real"`` (overdamped or first-order).
    vector : ndarray
        The state eigenvector (``x = [q, q'_f]``).
    """

    eigenvalue: complex
    natural_frequency: float
    frequency: float
    damping_ratio: float
    shape: dict
    energy: dict
    name: str = ""
    kind: str = "oscillatory"
    vector: np.ndarray = field(default=None, repr=False)  # type: ignore[assignment]

    @property
    def stable(self) -> bool:
        """``Re lambda < 0``."""
        return self.eigenvalue.real < 0

    def as_dict(self) -> dict:
        """JSON-ready: numbers and the shape as ``[abs, phase (deg)]`` pairs."""
        return {"name": self.name, "kind": self.kind, "eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag],
                "natural_frequency": self.natural_frequency, "frequency": self.frequency,
                "damping_ratio": self.damping_ratio,
                "shape": {k: [abs(v), float(np.degrees(np.angle(v)))] for k, v in self.shape.items()},
                "energy": dict(self.energy)}


def rigid_threshold(A: np.ndarray, rigid_tol: float = RIGID_TOL) -> float:
    """``rigid_tol * max(1, sqrt(max |A_ij|))``: eigenvalues at most this large are rigid-body."""
    scale = float(np.abs(A).max()) if A.size else 1.0
    return rigid_tol * max(1.0, np.sqrt(scale))


def _label(name: str, labels: Mapping[str, str] | None) -> str:
    return str(labels.get(name, name)) if labels else name


def mode_name(energy: Mapping[str, float], labels: Mapping[str, str] | None = None, top: int = 3,
              min_share: float = 0.05) -> str:
    """``"a 80 %, b 10 %"``: the up to ``top`` largest shares of at least ``min_share``."""
    items = sorted(energy.items(), key=lambda kv: -kv[1])
    parts = [f"{_label(k, labels)} {100 * v:.0f} %" for k, v in items[:top] if v >= min_share]
    if not parts and items:
        parts = [f"{_label(items[0][0], labels)} {100 * items[0][1]:.0f} %"]
    return ", ".join(parts)


def modes_of(A: np.ndarray, M_ff: np.ndarray, coordinates: Sequence[str], full_index: Sequence[int],
             labels: Mapping[str, str] | None = None, rigid_tol: float = RIGID_TOL,
             eig: tuple | None = None) -> list[Mode]:
    """The modes of a state matrix ``A`` (``x = [q (n), q'_f]``), sorted by natural frequency.

    Parameters
    ----------
    A : ndarray (nx, nx)
        State matrix.
    M_ff : ndarray (nf, nf)
        Mass matrix of the coordinates with inertia (for the kinetic-energy shares).
    coordinates : sequence of str
        The ``n`` coordinate names (rows ``0..n-1`` of ``A``).
    full_index : sequence of int
        Positions of the coordinates with inertia among the ``n``.
    labels : dict, optional
        Readable names of coordinates for :attr:`Mode.name` (e.g. ``{"q4": "body lateral"}``).
    rigid_tol : float
        Relative size of an eigenvalue taken as a rigid-body zero (see :func:`rigid_threshold`).
    eig : (w, v), optional
        Eigenvalues and eigenvectors of ``A`` if already computed.
    """
    n = len(coordinates)
    fi = list(full_index)
    w, v = eig if eig is not None else np.linalg.eig(A)
    thr = rigid_threshold(A, rigid_tol)
    out = []
    for k in range(w.size):
        lam = complex(w[k])
        mag = abs(lam)
        if mag <= thr:
            continue
        real = abs(lam.imag) <= 1e-9 * mag
        if not real and lam.imag < 0:
            continue                               # the conjugate of a kept pair
        vec = v[:, k]
        qv = vec[:n]
        j = int(np.argmax(np.abs(qv)))
        if abs(qv[j]) == 0:
            continue
        sc = qv[j]
        shape = {coordinates[i]: complex(qv[i] / sc) for i in range(n)}
        vel = vec[n:n + len(fi)]
        Mv = M_ff @ vel
        parts = np.real(np.conj(vel) * Mv)
        tot = float(parts.sum())
        if tot > 1e-12 * float(np.sum(np.abs(vel) ** 2) * max(np.abs(M_ff).max(initial=0.0), 1e-300)) and tot > 0:
            energy = {coordinates[i]: float(p / tot) for i, p in zip(fi, parts)}
        else:
            a2 = np.abs(qv) ** 2
            energy = {coordinates[i]: float(a2[i] / a2.sum()) for i in range(n)}
        if real:
            lam = complex(lam.real, 0.0)
        out.append(Mode(eigenvalue=lam, natural_frequency=mag / (2 * np.pi),
                        frequency=max(lam.imag, 0.0) / (2 * np.pi), damping_ratio=-lam.real / mag,
                        shape=shape, energy=energy, name=mode_name(energy, labels),
                        kind="real" if real else "oscillatory", vector=vec))
    out.sort(key=lambda m: (m.natural_frequency, -m.eigenvalue.imag))
    return out


class LinearPoint:
    """Fast linearisations of one EOM at many parameter sets (sweeps, critical speeds).

    ``M, C, K`` are lambdified once (:func:`lagrange_gen.runtime.linear.linear_matrices`); at each
    parameter set the static equilibrium is checked with one right-hand-side evaluation: when
    ``q = 0`` is at rest the state matrix is :func:`~lagrange_gen.runtime.linear.first_order_matrix` of the
    numeric ``M, C, K`` (no sympy in the loop), otherwise Newton finds the equilibrium and ``A``
    is the evaluator's Jacobian there.

    Parameters
    ----------
    eom : EOM
        The equations.
    params : dict, optional
        Base parameter values (by name); :meth:`state_matrix` overrides some of them.
    q0 : array, optional
        Starting point of the equilibrium search.
    evaluator : Evaluator, optional
        Default: the numpy evaluator of ``eom``.
    inputs : dict, optional
        Input values held during the linearisation (default all zero).
    friction : {"stuck", "sliding"} or dict
        DryFriction contacts held stuck where they can stick (default) or sliding, or a choice per
        contact (:func:`lagrange_gen.runtime.linear.linearize`, :mod:`lagrange_gen.runtime.stuck`).
    """

    def __init__(self, eom, params: Mapping | None = None, q0=None, evaluator=None,
                 inputs: Mapping[str, float] | None = None, friction: str | Mapping[str, str] = "stuck") -> None:
        from lagrange_gen.runtime.stuck import friction_choice

        friction_choice(eom, friction)             # validates the choice
        self.friction = friction
        self.last_stuck: tuple = ()
        self.eom = eom
        self._ev = evaluator
        self.names = tuple(p.name for p in eom.params)
        self._defaults = [eom.defaults[p] for p in eom.params]
        self.base = dict(params or {})
        self.param_vector(self.base)               # validates names and values
        self.q0 = q0
        half = set(eom.half_dof)
        self.coordinates = tuple(c.func.__name__ for c in eom.q)
        self.full_index = tuple(i for i, c in enumerate(eom.q) if c not in half)
        self.half_index = tuple(i for i, c in enumerate(eom.q) if c in half)
        self.input_names = tuple(f.func.__name__ for f in eom.inputs)
        self.last_q = None
        self.w = np.zeros(len(self.input_names))
        for k, val in (inputs or {}).items():
            if k not in self.input_names:
                raise ModelError(f"model {eom.name!r} has no input {k!r}; its inputs: "
                                 f"{', '.join(self.input_names) or 'none'}")
            self.w[self.input_names.index(k)] = float(val)
        # q = 0 is at rest for every parameter set when the generalised forces vanish there
        # identically (or the model is linear: a constant load only shifts the rest point)
        self.zero_is_rest = False
        self.linear = False
        self.constrained = getattr(eom, "constraints", None) is not None
        if q0 is None and not np.any(self.w) and not self.constrained:
            at0 = {s: 0 for s in list(eom.qs) + list(eom.us) + list(eom.ws) + list(eom.wds) + list(eom.wdds)}
            self.zero_is_rest = all(e == 0 for e in eom.forcing.xreplace(at0))
            if not self.zero_is_rest:
                try:
                    self.linear = bool(eom.is_linear())
                except Exception:  # noqa: BLE001 - an undecidable model takes the general path
                    self.linear = False

    @property
    def ev(self):
        """The evaluator (the numpy one of the EOM unless given), created on first use."""
        if self._ev is None:
            from lagrange_gen.runtime.evaluators import NumpyEvaluator

            self._ev = NumpyEvaluator(self.eom)
        return self._ev

    def param_vector(self, params: Mapping | None = None) -> np.ndarray:
        """Defaults overridden by ``params`` (validated: unknown names raise :class:`ModelError`)."""
        from lagrange_gen.definition.params import parameter_vector, rules_of

        return parameter_vector(self.names, self._defaults, params, self.eom.name, rules=rules_of(self.eom))

    def with_params(self, params: Mapping | None) -> "LinearPoint":
        """A copy with other base parameters (sharing the evaluator and the lambdified matrices)."""
        import copy

        new = copy.copy(self)
        new.base = dict(params or {})
        new.param_vector(new.base)
        new.last_q = None
        return new

    def check_parameter(self, name: str) -> None:
        """Raise :class:`ModelError` naming the parameters if ``name`` is not one of them."""
        if name not in self.names:
            raise ModelError(f"model {self.eom.name!r} has no parameter {name!r}; its parameters: "
                             f"{', '.join(self.names) or 'none'}")

    def _matrices(self, p: np.ndarray):
        from lagrange_gen.runtime.linear import linear_matrices

        if self.constrained:  # only M enters (energy shares): q = 0 need not be a rest state
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return linear_matrices(self.eom, p)
        return linear_matrices(self.eom, p)

    def state_matrix(self, over: Mapping | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(A, M_ff, q_eq)`` at the base parameters overridden by ``over``."""
        from lagrange_gen.runtime.linear import first_order_matrix, static_equilibrium
        from lagrange_gen.runtime.stuck import free_jacobian, stuck_contacts, stuck_projection

        basis = None
        p = self.param_vector({**self.base, **(over or {})})
        with np.errstate(all="ignore"):
            M, C, K = self._matrices(p)
        bad = [nm for nm, X in (("M", M), ("C", C), ("K", K)) if not np.all(np.isfinite(X))]
        if bad:
            at = ", ".join(f"{k} = {v:g}" for k, v in (over or {}).items()) or "the given parameters"
            raise ModelError(f"the linearisation of {self.eom.name!r} at {at} is not finite ({', '.join(bad)} "
                             f"{'hold' if len(bad) > 1 else 'holds'} NaN or infinite entries: a parameter value divides by zero there, as a speed V = 0 in a "
                             f"creepage v/V); choose values away from it")
        n = len(self.coordinates)
        if self.linear or self.zero_is_rest:
            q = np.zeros(n)
            A = first_order_matrix(M, C, K, self.half_index)
        else:
            ev = self.ev
            nx = ev.nx
            z = np.zeros(len(self.input_names))
            w = self.w
            rows = list(self.half_index) + list(range(n, nx))
            with np.errstate(all="ignore"):  # (q = 0 need not satisfy implicit constraints: not tried then)
                r0 = ev.rhs(0.0, np.zeros(nx), p, w, z, z)[rows] if not self.constrained else np.array([np.nan])
            if (self.q0 is None and not np.any(w) and np.all(np.isfinite(r0)) and not self.constrained
                    and float(np.abs(r0).max(initial=0.0)) <= 1e-10):
                q = np.zeros(n)
                A = first_order_matrix(M, C, K, self.half_index)
            else:
                start = self.q0 if self.q0 is not None else self.last_q
                try:
                    q = static_equilibrium(ev, p, w=w, q0=start)
                except SimulationError as exc:
                    where = "q = 0" if start is None else f"q = {list(np.round(start, 6))}"
                    raise SimulationError(f"no static equilibrium of {self.eom.name!r} found near {where}: "
                                          f"{exc}; give a starting point q0 near the rest position") from None
                self.last_q = q
                x = np.zeros(nx)
                x[:n] = q
                A = free_jacobian(ev, self.eom, x, p, w)
            if self.constrained:  # the linearisation on the constraint manifold (lagrange_gen.runtime.linear.on_manifold)
                from lagrange_gen.runtime.linear import on_manifold

                A, basis, _ = on_manifold(self.eom, A, q, p, w)
        self.last_stuck = stuck_contacts(self.eom, q, p, self.w, self.friction) if getattr(self.eom, "contacts", ()) else ()
        if self.last_stuck:  # DryFriction contacts held stuck: their rates as constraints (lagrange_gen.runtime.stuck)
            A = stuck_projection(self.eom, A, q, p, self.last_stuck, w=self.w, basis=basis)[0]
        fi = list(self.full_index)
        return A, M[np.ix_(fi, fi)], q

    def modes(self, over: Mapping | None = None, labels: Mapping[str, str] | None = None,
              rigid_tol: float = RIGID_TOL) -> list[Mode]:
        """:func:`modes_of` the state matrix at ``over``."""
        A, Mff, _ = self.state_matrix(over)
        return modes_of(A, Mff, self.coordinates, self.full_index, labels, rigid_tol)


def modes(eom, params: Mapping | None = None, labels: Mapping[str, str] | None = None,
          rigid_tol: float = RIGID_TOL, q0=None, evaluator=None,
          inputs: Mapping[str, float] | None = None, friction: str | Mapping[str, str] = "stuck") -> list[Mode]:
    """The modes of ``eom`` linearised about its static equilibrium, sorted by natural frequency.

    The linearisation ``x' = A x`` (``x = [q, q'_f]``, half DOF as first-order states, inputs
    held at zero) is taken about the equilibrium under gravity and preloads (Newton from ``q0``
    or ``q = 0``); conjugate pairs are folded into one :class:`Mode`; rigid-body (zero)
    eigenvalues are left out.

    Parameters
    ----------
    eom : EOM
        From :func:`lagrange_gen.derivation.derive`.
    params : dict, optional
        Parameter values by name (others keep their defaults).
    labels : dict, optional
        Readable coordinate names for :attr:`Mode.name`.
    rigid_tol : float
        See :func:`rigid_threshold`.
    q0 : array, optional
        Starting point of the equilibrium search.
    evaluator : Evaluator, optional
        The equations to linearise (default: the numpy evaluator).
    inputs : dict, optional
        Input values held during the linearisation (default all zero).
    friction : {"stuck", "sliding"} or dict
        DryFriction contacts: held stuck where they can stick (default: their rates zero, their
        forces multipliers), sliding (no friction in the linearisation), or per contact
        (:func:`lagrange_gen.runtime.linear.linearize`).

    Returns
    -------
    list of Mode

    Raises
    ------
    ModelError
        Unknown parameter names or bad values, or a bad ``friction`` choice.
    SimulationError
        No static equilibrium found near the starting point.
    """
    return LinearPoint(eom, params, q0=q0, evaluator=evaluator, inputs=inputs,
                       friction=friction).modes(None, labels, rigid_tol)


def mode_table(mode_list: Sequence[Mode], markdown: bool = False) -> str:
    """A text (or Markdown) table: natural and damped frequency, damping ratio, name."""
    head = ("#", "f_n (Hz)", "f_d (Hz)", "zeta", "Re (1/s)", "mode (kinetic-energy shares)")
    rows = [(str(k + 1), f"{m.natural_frequency:.4g}", f"{m.frequency:.4g}" if m.kind == "oscillatory" else "real",
             f"{m.damping_ratio:.4f}", f"{m.eigenvalue.real:.4g}", m.name) for k, m in enumerate(mode_list)]
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines)
    w = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(head)]
    fmt = "  ".join(f"{{:>{x}}}" if i < 5 else "{}" for i, x in enumerate(w))
    return "\n".join([fmt.format(*head)] + [fmt.format(*r) for r in rows])
