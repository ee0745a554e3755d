"""Event-driven runs: the compiled integrators stopped at each located switch, restarted in the new mode.

A model with switching relations (:mod:`lagrange_gen.nonsmooth`) is integrated in segments of
constant mode.  The compiled integrator (any of ``rk4``, ``dopri5``, ``rosenbrock``, ``rosw``)
checks the event functions ``g_k(t, x)`` after every accepted step; the first step on which one
leaves its side is cut at the sign change, located by bisection on the step's interpolant
(Dormand-Prince's dense output, or the cubic Hermite interpolant of the step's ends) to
:data:`EVENT_TOL` of the run's length, and the run returns here with the state there.  The mode
of the relation is flipped (a parameter of the compiled module), the event recorded
(:class:`Event`), and the integrator restarted from the event.  Between events every step
integrates one smooth mode, so neither the error control nor the dense output ever straddles a
kink.

An event storm (chattering, Zeno behaviour: a relation switching :data:`STORM_COUNT` times
within :data:`STORM_WINDOW` of the run's length) stops the run with a :class:`SimulationError`
naming the element and the time, instead of an endless run of ever smaller segments.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from .errors import SimulationError
from .system import System

__all__ = ["Event", "EVENT_TOL", "STORM_COUNT", "STORM_WINDOW", "MAX_EVENTS", "run_segments", "initial_modes",
           "inputs_at"]

#: Time resolution of an event's location, relative to the run's length (and at least 8 ulps of t).
EVENT_TOL = 1e-13
#: An event storm: this many switches of one relation ...
STORM_COUNT = 50
#: ... within this fraction of the run's length (and at most 1 ms).
STORM_WINDOW = 1e-6
#: Switches in one run beyond which it stops (whatever their spacing).
MAX_EVENTS = 1_000_000


@dataclass(frozen=True)
class Event:
    """One switch of a run: time ``t`` (s), the element or relation ``name``, ``kind`` ("close"/"open",
    "stick"/"slip"), and ``relation``, its index in ``eom.events``."""

    t: float
    name: str
    kind: str
    relation: int = -1


def inputs_at(tb: np.ndarray, cf: np.ndarray, nw: int, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The inputs and their first two derivatives at ``t`` from the run's spline coefficients."""
    if nw == 0:
        z = np.zeros(0)
        return z, z, z
    nseg = tb.size - 1
    i = int(np.clip(np.searchsorted(tb, t, side="right") - 1, 0, nseg - 1))
    c = cf.reshape(nseg, nw, 4)[i]
    d = t - tb[i]
    w = ((c[:, 0] * d + c[:, 1]) * d + c[:, 2]) * d + c[:, 3]
    wd = (3.0 * c[:, 0] * d + 2.0 * c[:, 1]) * d + c[:, 2]
    wdd = 6.0 * c[:, 0] * d + 2.0 * c[:, 1]
    return w, wd, wdd


def _mode_index(system: System) -> np.ndarray:
    """Positions of the mode parameters of ``system``'s relations in its parameter vector."""
    idx = system.module.PARAM_INDEX
    return np.array([idx[r.mode.name] for r in system.eom.events], dtype=int)


def initial_modes(system: System, t: float, x: np.ndarray, p: np.ndarray, tb, cf) -> np.ndarray:
    """The side (+1/-1) of every relation at the start: the sign of ``g``; on ``g = 0`` exactly, the
    sign ``g`` takes a moment later along the rates, else the relation's open side."""
    mod = system.module
    w, wd, wdd = inputs_at(tb, cf, system.module.NW, t)
    g = np.asarray(mod.event_values(t, x, p, w, wd, wdd))
    side = np.sign(g)
    if np.any(side == 0):
        xd = np.asarray(mod.rhs(t, x, p, w, wd, wdd))
        h = 1e-9 * max(1.0, abs(t))
        x1 = x + h * np.concatenate([xd[:system.n], xd[system.n:]])[:x.size]
        w1, wd1, wdd1 = inputs_at(tb, cf, system.module.NW, t + h)
        g1 = np.asarray(mod.event_values(t + h, x1, p, w1, wd1, wdd1))
        for k in np.flatnonzero(side == 0):
            rel = system.eom.events[k]
            side[k] = np.sign(g1[k]) if g1[k] != 0 else -rel.close
    return side


def run_segments(system: System, method: int, ts: np.ndarray, x0: np.ndarray, p: np.ndarray, tb, cf,
                 rtol: float, atol: float, steps: dict, max_steps: int, lim: np.ndarray, X: np.ndarray,
                 held: int, jac_every: int, jac_tol: float, t0: float) -> tuple:
    """Integrate ``system`` over ``ts`` in segments of constant mode (module docstring) into ``X`` (nt x nx).

    Returns ``(status, t_fail, i_fail, v_fail, nsteps, nfev, njev, nrej, events, segments)``:
    the integrator's status and statistics summed over the segments, the :class:`Event` list (times
    in the user's clock, ``ts + t0``), and ``segments``, ``(first row, end row, parameter vector)`` of
    the output rows each mode produced (for the outputs and element forces).
    """
    mod = system.module
    rels = system.eom.events
    nev, nx, nt = len(rels), system.nx, ts.size
    span = float(ts[-1] - ts[0])
    p = np.array(p, dtype=float)
    mi = _mode_index(system)
    frozen = np.array([r.frozen for r in rels], dtype=bool)
    sg = initial_modes(system, float(ts[0]), x0, p, tb, cf).astype(float)
    p[mi[frozen]] = sg[frozen]
    tol = max(EVENT_TOL * span, 8 * np.finfo(float).eps * float(max(abs(ts[0]), abs(ts[-1]))))
    window = min(1e-3, STORM_WINDOW * span)
    recent = [deque() for _ in range(nev)]
    events: list[Event] = []
    segments: list = []
    xe, ge = np.empty(nx), np.empty(nev)
    tot = np.zeros(4, dtype=np.int64)
    X[0] = x0
    row = 0          # the next global row to fill (row 0 is x0)
    t_start, x_start = float(ts[0]), np.array(x0, dtype=float)
    while True:
        first = row == 0
        jn = 0 if first else int(np.searchsorted(ts, t_start, side="right"))
        if jn >= nt:
            break
        tout = np.ascontiguousarray(ts[jn:] if first else np.concatenate([[t_start], ts[jn:]]))
        Xs = np.empty((tout.size, nx))
        Xs[0] = x_start
        status, t_fail, i_fail, v_fail, ns, nf, nj, nr, t_ev, j_ev = mod.integrate(
            method, tout, x_start, p, tb, cf, rtol, atol, steps["first_step"], steps["max_step"], steps["dt"],
            max(1, max_steps - int(tot[0])), lim, Xs, held, jac_every, jac_tol, sg, xe, ge, tol)
        tot += (ns, nf, nj, nr)
        off = 0 if first else 1   # segment row k (k >= off) is global row jn + k - off
        if status not in (0, 9):
            done = max(0, row)
            return (status, t_fail, i_fail, v_fail, *tot, events, segments + [(0, 0, p.copy())], done)
        last = nt if status == 0 else jn + j_ev - off
        if first:
            X[:last] = Xs[:last]
        elif last > jn:
            X[jn:last] = Xs[off:off + last - jn]
        if last > row:
            segments.append((row, last, p.copy()))
            row = last
        if status == 0:
            break
        flipped = np.flatnonzero(sg * ge < 0)
        if flipped.size == 0:  # located on a relation that is back on its side: treat as a switch of the nearest
            flipped = np.array([int(np.argmin(np.abs(ge)))])
        for k in flipped:
            new = np.sign(ge[k]) if ge[k] != 0 else -sg[k]
            sg[k] = new
            if frozen[k]:
                p[mi[k]] = new
            rel = rels[k]
            events.append(Event(float(t_ev) + t0, rel.name, rel.kind(new), int(k)))
            q = recent[k]
            q.append(float(t_ev))
            while q and q[0] < t_ev - window:
                q.popleft()
            if len(q) >= STORM_COUNT:
                raise SimulationError(
                    f"event storm in {system.name!r}: {rel.name!r} (relation {k}: g = {rel.g}) switched {len(q)} times "
                    f"within {float(t_ev) - q[0]:.3g} s up to t = {float(t_ev) + t0:.9g} s (chattering or Zeno "
                    f"behaviour: its law switches back as soon as it has switched); smooth the law, or model the "
                    f"stuck state (components.DryFriction)")
        if len(events) > MAX_EVENTS:
            raise SimulationError(f"simulation of {system.name!r} stopped at t = {float(t_ev) + t0:.9g} s: more than "
                                  f"{MAX_EVENTS} events")
        t_start, x_start = float(t_ev), xe.copy()
        if t_start >= ts[-1]:
            X[row:] = x_start
            if row < nt:
                segments.append((row, nt, p.copy()))
            break
    return (0, 0.0, -1, 0.0, *tot, events, segments, nt)
