"""One table per choice: the integrators, the input intersample modes and the fit back ends.

Each table is a tuple of frozen rows, read by every place that offers or acts on the choice: the
integrator table by the code generator (``templates/integrators.pyx.j2`` renders the dispatch of
``integrate(method, ...)`` by looping over :data:`INTEGRATORS`), by the runtime
(:func:`lagrange_gen.runtime.simulate.simulate` accepts :func:`method_names`) and by the command
lines (``--method`` takes its ``choices=`` and help from :func:`cli_choices` and :func:`cli_help`);
the intersample table by the input splines, the simulator, the fit and the CLIs; the back-end table
by :func:`lagrange_gen.identify.sim.choose_backend` and ``fit --backend``.

Adding an integrator is its compiled function (a C function of ``templates/integrator_core.c.j2``
or a ``cdef`` function of ``templates/integrators_stiff.pyx.j2``) plus one :class:`Integrator` row.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Integrator", "INTEGRATORS", "integrator", "method_names", "compiled_integrators", "Choice",
           "INTERSAMPLE_MODES", "INTERSAMPLE", "FIT_BACKENDS", "BACKENDS", "cli_choices", "cli_help",
           "INTEGRATOR_ARGS"]

#: The arguments a compiled integrator may take, as the dispatch of ``integrate`` names them
#: (``c``: the parameter context, ``&s``: the input splines, ``pt``/``nt``: the output times,
#: ``pX``: the output rows, ``&st``: the counters, ``&g``: the divergence guard).
INTEGRATOR_ARGS = ("c", "&s", "pt", "nt", "rtol", "atol", "h0", "hmax", "dt", "max_steps", "jac_every",
                   "jac_tol", "pX", "&st", "&g")


@dataclass(frozen=True)
class Integrator:
    """One integration method of the compiled module.

    Attributes
    ----------
    name : str
        The name ``simulate(method=...)`` and ``--method`` take.
    code : int
        The integer ``integrate(method, ...)`` of the compiled module dispatches on.
    aliases : tuple of str
        Other names accepted for it (not offered by the command lines).
    adaptive : bool
        Step size chosen by an error estimate (``rtol``, ``atol``); else a fixed step ``dt``.
    implicit : bool
        Linearly implicit (Rosenbrock): for stiff models.
    needs_jacobian : bool
        Uses the Jacobian of the right-hand side (analytic, or finite differences).
    reuses_jacobian : bool
        Keeps the Jacobian over several steps (``jac_every``, ``jac_tol`` apply).
    order : int
        Order of accuracy of the solution (0: exact discretisation of a linear model).
    function : str
        The compiled function the dispatch calls (``""``: none, the method runs in Python, as the
        exact discretisation of a linear time-invariant model does).
    args : tuple of str
        The arguments of ``function`` in order, each one of :data:`INTEGRATOR_ARGS`.
    description : str
        One line for help texts.
    """

    name: str
    code: int
    aliases: tuple[str, ...]
    adaptive: bool
    implicit: bool
    needs_jacobian: bool
    reuses_jacobian: bool
    order: int
    function: str
    args: tuple[str, ...]
    description: str

    @property
    def names(self) -> tuple[str, ...]:
        """The name and the aliases."""
        return (self.name, *self.aliases)

    @property
    def call(self) -> str:
        """The C call of the dispatch: ``function(arg, ...)`` (``""`` for a method run in Python)."""
        return f"{self.function}({', '.join(self.args)})" if self.function else ""


_FIXED = ("c", "&s", "pt", "nt", "dt", "max_steps", "pX", "&st", "&g")
_ADAPTIVE = ("c", "&s", "pt", "nt", "rtol", "atol", "h0", "hmax", "max_steps", "pX", "&st", "&g")

#: The integrators, by code.
INTEGRATORS: tuple[Integrator, ...] = (
    Integrator("rk4", 0, (), False, False, False, False, 4, "_rk4", _FIXED,
               "classical Runge-Kutta 4 on a fixed step (at most dt between output times)"),
    Integrator("dopri5", 1, ("rk45",), True, False, False, False, 5, "_dopri5g", _ADAPTIVE,
               "Dormand-Prince 5(4), adaptive, dense output (the default)"),
    Integrator("rosenbrock", 2, ("rodas4", "stiff"), True, True, True, False, 4, "_rodas4g", _ADAPTIVE,
               "Rosenbrock RODAS4, adaptive, L-stable: for stiff models"),
    Integrator("exact", 3, ("lti",), False, False, False, False, 0, "", (),
               "exact discretisation of a linear time-invariant model (matrix exponential)"),
    Integrator("rosw", 4, ("ros34pw2",), True, True, True, True, 3, "_roswg",
               ("c", "&s", "pt", "nt", "rtol", "atol", "h0", "hmax", "max_steps", "jac_every", "jac_tol", "pX",
                "&st", "&g"),
               "Rosenbrock-W ROS34PW2, adaptive, the Jacobian kept over steps: for stiff models"),
)


def _check_integrators(rows: tuple[Integrator, ...]) -> None:
    """The table's own consistency (checked at import): codes and names unique, arguments known."""
    codes = [r.code for r in rows]
    names = [n for r in rows for n in r.names]
    if len(set(codes)) != len(codes) or len(set(names)) != len(names):
        raise RuntimeError("lagrange_gen.common.choices.INTEGRATORS: a code or a name is used twice")
    for r in rows:
        bad = [a for a in r.args if a not in INTEGRATOR_ARGS]
        if bad or bool(r.function) != bool(r.args) or r.name != r.name.lower():
            raise RuntimeError(f"lagrange_gen.common.choices.INTEGRATORS: row {r.name!r} has a bad function or "
                               f"arguments {bad}")


_check_integrators(INTEGRATORS)


def method_names() -> dict[str, int]:
    """Every accepted method name (aliases included) -> its code."""
    return {n: r.code for r in INTEGRATORS for n in r.names}


def integrator(name_or_code) -> Integrator:
    """The row of a method name (any case; aliases too) or code; KeyError if there is none."""
    for r in INTEGRATORS:
        if name_or_code == r.code if isinstance(name_or_code, int) else str(name_or_code).lower() in r.names:
            return r
    raise KeyError(name_or_code)


def compiled_integrators() -> tuple[Integrator, ...]:
    """The rows the compiled ``integrate`` dispatches to (those with a compiled function)."""
    return tuple(r for r in INTEGRATORS if r.function)


@dataclass(frozen=True)
class Choice:
    """One value of a simple choice (an intersample mode, a fit back end).

    Attributes
    ----------
    name : str
        The value as given to the API and the command lines.
    description : str
        One line for help texts.
    """

    name: str
    description: str


#: How a sampled input is joined between its samples.
INTERSAMPLE_MODES: tuple[Choice, ...] = (
    Choice("zoh", "zero-order hold: each sample held until the next (steps end at the samples)"),
    Choice("foh", "first-order hold: straight lines between the samples"),
    Choice("spline", "not-a-knot cubic spline through the samples (the default)"),
)
#: Their names.
INTERSAMPLE: tuple[str, ...] = tuple(c.name for c in INTERSAMPLE_MODES)

#: The back ends of ``fit`` (and of ``identify``'s simulator).
FIT_BACKENDS: tuple[Choice, ...] = (
    Choice("auto", "compiled if a C compiler works, else numpy"),
    Choice("numpy", "the numpy reference evaluator (no compiler needed)"),
    Choice("compiled", "the compiled module (lagrange_gen.builder.build)"),
)
#: Their names.
BACKENDS: tuple[str, ...] = tuple(c.name for c in FIT_BACKENDS)


def cli_choices(table: tuple) -> list[str]:
    """The ``choices=`` of a command-line option over ``table`` (the rows' names, aliases left out)."""
    return [r.name for r in table]


def cli_help(what: str, table: tuple) -> str:
    """The help text of an option over ``table``: ``what``, then each name with its description."""
    return f"{what}: " + "; ".join(f"{r.name}: {r.description}" for r in table)
