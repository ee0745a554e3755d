"""Implicit constraints of a model: ``model.constraint``, ``model.velocity_constraint`` and
``model.constraint_force`` (the model definition stage; see ``docs/constraints.md``).

An implicit constraint is held by a Lagrange multiplier instead of being substituted: every
declared coordinate stays a state, and the multiplier ``lambda`` of a constraint acts through the
generalised force ``Q_i = lambda dphi/dq_i`` (holonomic ``phi(q, inputs, t) = 0``) or
``Q_i = lambda dpsi/dq'_i`` (velocity ``psi(q, q', inputs, t) = 0``, linear in ``q'``).  The
equations are formed by :mod:`lagrange_gen.derivation.multipliers`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp
from sympy.core.function import AppliedUndef

from lagrange_gen.common.errors import ModelError

__all__ = ["ConstraintForce", "ImplicitConstraint", "ImplicitConstraintsMixin"]


class ConstraintForce(sp.Function):
    """Placeholder for the multiplier of a named implicit constraint inside an output expression.

    ``model.constraint_force("loop")`` returns ``ConstraintForce(Symbol("loop"))``: the
    multiplier ``lambda`` whose generalised force is ``Q_i = lambda dphi/dq_i`` (a velocity
    constraint: ``lambda dpsi/dq'_i``).  Replaced by the run-time multiplier when the
    equations are derived, so the constraint may be declared after the output.
    """

    nargs = 1

    @classmethod
    def eval(cls, arg):  # noqa: D102 - sympy hook
        return None

    def _latex(self, printer):  # pragma: no cover - cosmetic
        return r"\lambda_{\mathrm{%s}}" % self.args[0].name

    def _sympystr(self, printer):
        return f"constraint_force({self.args[0].name})"


@dataclass(frozen=True)
class ImplicitConstraint:
    """A named implicit constraint, held by a Lagrange multiplier.

    ``kind`` is ``"holonomic"`` (``expression`` is ``phi(q, inputs, t) = 0``) or ``"velocity"``
    (``expression`` is ``psi(q, q', inputs, t) = 0``, linear in ``q'``).  ``stabilization`` is
    the Baumgarte rate ``alpha`` (1/s) or None for the model's default.
    """

    name: str
    kind: str
    expression: sp.Expr
    stabilization: float | None = None


class ImplicitConstraintsMixin:
    """The implicit-constraint calls of :class:`lagrange_gen.definition.model.Model` (uses its name checks)."""

    _implicit: dict

    def constraint(self, name: str, phi, *, stabilization: float | None = None) -> sp.Expr:
        """Declare a named implicit holonomic constraint ``phi(q, inputs, t) = 0``.

        The constraint is held by a Lagrange multiplier ``lambda`` (no coordinate is removed:
        every declared coordinate stays a state): ``M q'' = f + G^T lambda`` with
        ``G = dphi/dq``, and ``phi'' = 0`` (index reduction) with Baumgarte stabilisation
        ``phi'' + 2 alpha phi' + alpha^2 phi = 0`` (``docs/constraints.md``).

        Parameters
        ----------
        name : str
            The constraint's name (shares the model's namespace).
        phi : sympy expression
            In the coordinates, parameters, inputs and t; no rates.
        stabilization : float, optional
            Baumgarte rate ``alpha`` in 1/s (default :data:`lagrange_gen.derivation.multipliers.BAUMGARTE`;
            0 turns stabilisation off).

        Returns
        -------
        sympy expression
            ``constraint_force(name)``, the multiplier, usable in outputs.
        """
        return self._implicit_constraint(name, phi, "holonomic", stabilization)

    def velocity_constraint(self, name: str, psi, *, stabilization: float | None = None) -> sp.Expr:
        """Declare a named nonholonomic constraint ``psi(q, q', inputs, t) = 0``, linear in ``q'``.

        Held by a multiplier with the generalised force ``Q_i = lambda dpsi/dq'_i``; ``psi' = 0``
        with the stabilisation ``psi' + alpha psi = 0``.  A ``psi`` nonlinear in the rates is
        refused when the equations are derived (the multiplier form needs ``psi = A(q, t) q' + b``).
        """
        return self._implicit_constraint(name, psi, "velocity", stabilization)

    def _implicit_constraint(self, name: str, expr, kind: str, stabilization) -> sp.Expr:
        call = f"model.{'constraint' if kind == 'holonomic' else 'velocity_constraint'}({name!r}, ...)"
        self._claim(name, "constraint")
        try:
            e = self._checked(expr, call)
            if kind == "holonomic":
                dep = self._depends(e)
                found = sorted(map(str, dep.rates | dep.accelerations))
                if found:
                    raise ModelError(
                        f"{call} contains {', '.join(found)}: a holonomic constraint phi(q, inputs, t) = 0 may not use "
                        f"coordinate rates; write a constraint on the rates with model.velocity_constraint")
            else:
                dep = self._depends(e)
                if dep.accelerations:
                    raise ModelError(f"{call} contains the accelerations {', '.join(sorted(map(str, dep.accelerations)))}: "
                                     f"a velocity constraint psi(q, q', inputs, t) = 0 may use rates, not accelerations")
                if not dep.rates:
                    raise ModelError(f"{call} contains no coordinate rate: it is a holonomic constraint; declare it with "
                                     f"model.constraint")
            if e.free_symbols <= {p.symbol for p in self._params.values()} and not e.atoms(AppliedUndef):
                raise ModelError(f"{call} is constant ({e}): it constrains no coordinate")
            alpha = None
            if stabilization is not None:
                try:
                    alpha = float(stabilization)
                except (TypeError, ValueError):
                    raise ModelError(f"{call}: stabilization must be a rate in 1/s (a number), got {stabilization!r}") from None
                if not (math.isfinite(alpha) and alpha >= 0):
                    raise ModelError(f"{call}: stabilization must be a finite rate >= 0 (1/s), got {stabilization!r}")
        except ModelError:
            del self._names[name]
            raise
        self._implicit[name] = ImplicitConstraint(name, kind, e, alpha)
        return self.constraint_force(name)

    def constraint_force(self, name: str) -> sp.Expr:
        """The multiplier ``lambda`` of the implicit constraint ``name``, for outputs.

        Its generalised force is ``Q_i = lambda dphi/dq_i`` (a velocity constraint:
        ``lambda dpsi/dq'_i``); sympy's ``LagrangesMethod.lam_vec`` has the opposite sign.
        """
        if not isinstance(name, str):
            raise ModelError(f"constraint_force takes a constraint name, got {name!r}")
        return ConstraintForce(sp.Symbol(name))
