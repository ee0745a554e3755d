"""Runtime: the per-model setup of a first run, done once before a timed run (issue 26 item 5).

:func:`prepare` builds what :func:`lagrange_gen.runtime.simulate.simulate` otherwise builds inside
its first run of a system (sympy work, kept per EOM), and can freeze the loaded symbolic heap out of
Python's cycle collector.  The equations integrated, ``x' = F(t, x)`` of
``M(q) q'' = f(q, q', u, u', u'', t)``, and every result are unchanged by it.
"""
from __future__ import annotations

import numpy as np

from lagrange_gen.common.errors import SimulationError
from lagrange_gen.definition.params import rules_of
from lagrange_gen.derivation.constraints import check_constraint_domains
from lagrange_gen.builder.system import System
from lagrange_gen.runtime.simulate import _explicit_time

__all__ = ["prepare"]


def prepare(system: System, freeze_heap: bool = False) -> float:
    """Do once the per-model work :func:`lagrange_gen.runtime.simulate.simulate` otherwise does inside its first run.

    On the first run of a system, :func:`simulate` builds and keeps (per EOM) what every later run
    reuses: the parameter rules (:func:`lagrange_gen.definition.params.rules_of`: which parameters
    must be positive), the lambdified domain conditions of the explicit constraints
    (:func:`lagrange_gen.derivation.constraints.check_constraint_domains`), whether the equations
    contain the time itself, and for a model with DryFriction contacts the lambdified rate rows
    ``G = dv/dq'_f`` (:mod:`lagrange_gen.runtime.eventloop`) and the event loop's import.  For the
    freight car (examples/freight_18_9996.py) that is ~0.06 s of sympy on a first run of ~0.13 s.
    Calling this after :func:`lagrange_gen.builder.build` does it there (a warm-up at load), so
    that a timed run measures the run; a run without it does the same work itself.  The
    equations, the results and every later run are unchanged.

    Parameters
    ----------
    system : System
        From :func:`lagrange_gen.builder.build`.
    freeze_heap : bool
        Also collect, then freeze the objects alive now (:func:`gc.freeze`: the model's symbolic
        equations, ~10^5 sympy objects for the freight car) out of the cycle collector's
        generations, so that the allocations of a later run (an event-driven run makes a few
        thousand :class:`~lagrange_gen.runtime.eventloop.Event` objects) never trigger a full
        collection through them: measured 0.15 s inside a 0.09 s run of the freight car, at random
        runs.  Process-wide (for a script that times runs after loading its models); the frozen
        objects are still freed by reference counting, only cycles among them are no longer
        collected.

    Returns
    -------
    float
        The seconds (wall clock) it took; about 0 once done for ``system``'s EOM.
    """
    import gc
    import time

    if not isinstance(system, System):
        raise SimulationError(f"prepare() takes the System returned by lagrange_gen.builder.build, got "
                              f"{type(system).__name__}")
    t0 = time.perf_counter()
    eom = system.eom
    rules_of(eom)
    nw = len(system.inputs)
    p = system.param_vector()
    check_constraint_domains(eom, np.zeros(0), np.zeros((system.n, 0)), p, np.zeros((0, nw)), system.name)
    _explicit_time(system)
    if getattr(eom, "events", ()):
        from lagrange_gen.runtime import eventloop

        if getattr(eom, "contacts", ()):
            z = np.zeros(system.module.NW)
            eventloop._rate_rows(eom, 0.0, np.zeros(system.nx), (z, z, z), p)
    if freeze_heap:
        gc.collect()
        gc.freeze()
    return time.perf_counter() - t0
