"""Event-driven runs: the compiled integrators stopped at each located switch, restarted in the new mode.

A model with switching relations (:mod:`lagrange_gen.derivation.nonsmooth`) is integrated in segments of
constant mode.  The compiled integrator (any of ``rk4``, ``dopri5``, ``rosenbrock``, ``rosw``)
checks the event functions ``g_k(t, x)`` after every accepted step; the first step on which one
leaves its side is cut at the sign change, located by an Anderson-Bjorck (regula falsi) iteration on
the step's interpolant (Dormand-Prince's dense output, or the cubic Hermite interpolant of the step's ends) to
:data:`EVENT_TOL` of the run's length.  A simple switch (one relation, its natural new mode
consistent) is resolved there, in compiled code, and the integrator restarts itself; its record
(time, relation, new side, output row) is replayed here after the call (:func:`_switch_tables`,
templates/integrator_switches.c.j2).  Any other switch returns here with the state there: the
modes are resolved consistently (:class:`_Friction`), the event recorded (:class:`Event`), and the
integrator restarted from the event.  Between events every step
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

from lagrange_gen.common.errors import SimulationError
from lagrange_gen.derivation.nonsmooth import STICK_ATOL, STICK_RTOL
from lagrange_gen.builder.system import System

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
# a stuck contact holds while its force is within the static limit times (1 + STICK_RTOL), plus STICK_ATOL N
# (lagrange_gen.derivation.nonsmooth): while its stick relation g = F_s (1 + STICK_RTOL) + STICK_ATOL - |lam| >= 0


@dataclass(frozen=True)
class Event:
    """One switch of a run: time ``t`` (s), the element or relation ``name``, ``kind`` ("close"/"open",
    "stick"/"slip"), and ``relation``, its index in ``eom.events``."""

    t: float
    name: str
    kind: str
    relation: int = -1


_NO_INPUTS = (np.zeros(0), np.zeros(0), np.zeros(0))


def inputs_at(tb: np.ndarray, cf: np.ndarray, nw: int, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The inputs and their first two derivatives at ``t`` from the run's spline coefficients."""
    if nw == 0:
        return _NO_INPUTS
    nseg = tb.size - 1
    i = min(max(int(tb.searchsorted(t, side="right")) - 1, 0), nseg - 1)
    c = cf[i * nw * 4:(i + 1) * nw * 4].reshape(nw, 4)
    d = t - tb[i]
    w = ((c[:, 0] * d + c[:, 1]) * d + c[:, 2]) * d + c[:, 3]
    wd = (3.0 * c[:, 0] * d + 2.0 * c[:, 1]) * d + c[:, 2]
    wdd = 6.0 * c[:, 0] * d + 2.0 * c[:, 1]
    return w, wd, wdd


class _InputSplines:
    """:func:`inputs_at` of one run, its coefficients reshaped once and the last few times remembered
    (a switch evaluates the inputs at the same time for every trial of the contacts' modes)."""

    def __init__(self, tb: np.ndarray, cf: np.ndarray, nw: int) -> None:
        self.tb, self.nw = np.asarray(tb, dtype=float), nw
        self.nseg = max(self.tb.size - 1, 1)
        self.c = np.asarray(cf, dtype=float)[:self.nseg * nw * 4].reshape(self.nseg, nw, 4) if nw else None
        self.memo: dict = {}

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self.nw == 0:
            return _NO_INPUTS
        hit = self.memo.get(t)
        if hit is not None:
            return hit
        i = min(max(int(self.tb.searchsorted(t, side="right")) - 1, 0), self.nseg - 1)
        c = self.c[i]
        d = t - self.tb[i]
        a, b, e = c[:, 0], c[:, 1], c[:, 2]
        out = (((a * d + b) * d + e) * d + c[:, 3], (3.0 * a * d + 2.0 * b) * d + e, 6.0 * a * d + 2.0 * b)
        if len(self.memo) > 8:
            self.memo.clear()
        self.memo[t] = out
        return out


_RATE_ROWS: dict = {}


def _rate_rows(eom, t: float, x: np.ndarray, inputs: tuple, p: np.ndarray) -> list:
    """``G = dv/dq'_f`` of every DryFriction contact at ``(t, x)`` (lambdified once per EOM)."""
    import weakref

    import sympy as sp

    hit = _RATE_ROWS.get(id(eom))
    if hit is None or hit[0]() is not eom:
        fn = sp.lambdify([eom.t, list(eom.qs), list(eom.us), list(eom.ws), list(eom.wds), list(eom.params)],
                         [list(c.G) for c in eom.contacts], modules="numpy")
        hit = (weakref.ref(eom, lambda _r, k=id(eom): _RATE_ROWS.pop(k, None)), fn)
        _RATE_ROWS[id(eom)] = hit
    n = len(eom.q)
    half = set(eom.half_dof)
    full = [i for i, c in enumerate(eom.q) if c not in half]
    u = np.zeros(n)
    u[full] = x[n:n + len(full)]
    w, wd, _ = inputs
    vals = hit[1](float(t), list(x[:n]), list(u), list(w), list(wd), list(p))
    return [np.array([float(v) for v in row]) for row in vals]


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


class _Friction:
    """The stick/slip state of a run's DryFriction contacts and its resolution at a switch.

    ``stuck[c]`` and ``dirn[c]`` (the slip direction, +1/-1) per contact; :meth:`resolve` sets the
    modes of the contacts at rest together, consistently (stuck: ``|lam| <= F_s``; slipping with
    direction s under the kinetic force: ``s v' > 0``), every contact judged on the same trial
    evaluation, so that the result does not depend on the order of the contacts.
    """

    def __init__(self, system: System, p: np.ndarray, tb, cf) -> None:
        self.sys, self.mod = system, system.module
        self.cs = system.eom.contacts
        idx = self.mod.PARAM_INDEX
        self.ist = np.array([idx[c.stick.name] for c in self.cs], dtype=int)
        self.idir = np.array([idx[system.eom.events[c.rate_relation].mode.name] for c in self.cs], dtype=int)
        self.kv = np.array([c.rate_relation for c in self.cs], dtype=int)
        self.iel = np.array([list(self.mod.ELEMENTS).index(c.name) for c in self.cs], dtype=int)
        self.ks = np.array([c.stick_relation for c in self.cs], dtype=int)
        self.stuck = np.zeros(len(self.cs), dtype=bool)
        self.dirn = np.ones(len(self.cs))
        self.tb, self.cf, self.nw = tb, cf, system.module.NW
        self.inp = _InputSplines(tb, cf, system.module.NW)

    def apply(self, p: np.ndarray, sg: np.ndarray) -> None:
        """Write the modes into the parameters and the watched sides."""
        p[self.ist] = self.stuck.astype(float)
        p[self.idir] = self.dirn
        sg[self.kv] = np.where(self.stuck, 0.0, self.dirn)
        sg[self.ks] = np.where(self.stuck, 1.0, 0.0)

    def settle(self, t: float, x: np.ndarray, g: np.ndarray, vtol: float, fresh: set | tuple = ()) -> None:
        """Put the rate of each contact that slips from rest with its rate a round-off on the far side of
        zero (``dirn v < 0``, ``|v| <= vtol``: a located stick leaves the rate just past zero, and a stuck
        rate is held there) just on its slip side, in place in ``x``: the rate of the coordinate with the
        largest coefficient in ``v = G q' + b`` is moved by ``(dirn e - v) / G_k``, ``e`` a few hundred
        round-offs of ``v`` (at most ``vtol``).  Otherwise the restart would see the relation already
        switched: with a slip acceleration near zero (equal static and kinetic limits) that repeats at
        every restart, 1e-12 s apart, an event storm.  The contacts ``fresh`` (that slip from stuck at
        this switch) are settled whatever ``|v|``: a stuck rate is held at zero at the acceleration level
        only (``G q'' = gamma``), so over a long stuck stretch it drifts by the integrator's error, beyond
        ``vtol`` (1.6e-8 m/s after 0.22 s at atol 1e-8 in the freight car's wedge ``wz_12``)."""
        n = self.sys.n
        rows = None
        for c in range(len(self.cs)):
            if self.stuck[c]:
                continue
            v = g[self.kv[c]]
            if not (self.dirn[c] * v < 0 and (abs(v) <= vtol or c in fresh)):
                continue
            if rows is None:
                rows = _rate_rows(self.sys.eom, t, x, self.inp(t), self.p)
            G = rows[c]
            k = int(np.argmax(np.abs(G)))
            if G[k] == 0:
                continue
            scale = float(np.sum(np.abs(G * x[n:n + G.size]))) + abs(v)
            e = min(vtol, max(512 * np.finfo(float).eps * scale, 1e-300))
            x[n + k] += (self.dirn[c] * e - v) / G[k]

    def _trial(self, t: float, x: np.ndarray, p: np.ndarray, Z, modes) -> tuple | None:
        """Per contact of ``Z`` under ``modes`` (0 stuck, +1/-1 slipping that way): (consistent flags,
        lam, the static limit with its band ``F_s (1 + STICK_RTOL) + STICK_ATOL``); None if the stuck rows
        are singular."""
        mod = self.mod
        q = p.copy()
        for c, m in zip(Z, modes):
            q[self.ist[c]] = 1.0 if m == 0 else 0.0
            if m:
                q[self.idir[c]] = float(m)
        w, wd, wdd = self.inp(t)
        slipping = any(modes)
        try:
            xd = np.asarray(mod.rhs(t, x, q, w, wd, wdd)) if slipping else None
            lam = np.asarray(mod.contact_forces(t, x, q, w, wd, wdd))
            g = np.asarray(mod.event_values(t, x, q, w, wd, wdd))
        except ArithmeticError:
            return None
        kz = self.kv[Z]
        if slipping:  # a slipping candidate: the rates' accelerations (a central difference along the flow)
            h = 1e-7 * max(1.0, abs(t))
            n = self.sys.n
            vel = np.empty_like(x)
            vel[:n] = xd[:n]
            vel[n:] = xd[n:][:x.size - n]
            gp = np.asarray(mod.event_values(t + h, x + h * vel, q, *self.inp(t + h)))
            gm = np.asarray(mod.event_values(t - h, x - h * vel, q, *self.inp(t - h)))
            acc = (gp[kz] - gm[kz]) / (2 * h)
        else:
            acc = np.zeros(len(Z))
        ok = np.zeros(len(Z), dtype=bool)
        lz, fz = np.zeros(len(Z)), np.zeros(len(Z))
        for a, (c, m) in enumerate(zip(Z, modes)):
            if m == 0:
                lz[a] = lam[c]
                fz[a] = g[self.ks[c]] + abs(lam[c])
                # within the band of the static limit counts as holding (with static = kinetic the force
                # needed at the switch is the limit itself, and slip there has no acceleration of either
                # sign): the stick relation g = F_s (1 + STICK_RTOL) + STICK_ATOL - |lam| is not negative
                ok[a] = g[self.ks[c]] >= 0.0
            else:
                ok[a] = m * acc[a] > 0
        self._acc = acc
        return ok, lz, fz

    def _box(self, t: float, x: np.ndarray, p: np.ndarray, Z: list) -> list | None:
        """The modes of ``Z`` from the friction forces that keep as many at rest as the static limits allow:
        ``a = b - W F`` (the contacts' accelerations, affine in their forces; ``W = G M^-1 G^T`` probed by
        flipping each contact's kinetic force), ``F`` = argmin 1/2 F W F - b F over ``|F| <= F_s`` (a box QP,
        strictly convex: one solution, whatever the order of the contacts; projected Gauss-Seidel).
        Stuck where ``|F| < F_s``, else slipping the way ``F`` points.  A contact whose limits are zero
        (``F_cpsi = 0`` of the freight car's centre plates) carries no force: ``F = 0``, not probed, it slips the
        way its acceleration under the others' forces points.  None if it cannot be probed."""
        n = len(Z)
        base = [1] * n
        r = self._trial(t, x, p, Z, base)
        if r is None:
            return None
        a0 = self._acc.copy()
        w_, wd_, wdd_ = self.inp(t)
        q = p.copy()
        q[self.ist[Z]] = 1.0
        # the static limits (with their band) F_s = g + |lam| from the stick relation g and lam both taken
        # with every contact of Z stuck (g taken with the current modes would add the stuck lam to a limit
        # that holds none)
        g = np.asarray(self.mod.event_values(t, x, q, w_, wd_, wdd_))
        lam = np.asarray(self.mod.contact_forces(t, x, q, w_, wd_, wdd_))
        fs = np.array([max(0.0, g[self.ks[c]] + abs(lam[c])) for c in Z])
        fk = np.array([self._kinetic(t, x, p, c) for c in Z])
        # no friction at all (kinetic force zero, static limit zero up to the band's STICK_ATOL): F = 0
        free = (fk <= 0) & (fs <= 2 * STICK_ATOL)
        if np.any((fk <= 0) & ~free):
            return None
        act = np.flatnonzero(~free)
        W = np.zeros((n, n))
        for j in act:
            m = list(base)
            m[j] = -1
            if self._trial(t, x, p, Z, m) is None:
                return None
            W[:, j] = (self._acc - a0) / (2 * fk[j])
        Wa = W[np.ix_(act, act)]
        W[np.ix_(act, act)] = (Wa + Wa.T) / 2   # the free contacts' rows: their accelerations under the others' forces
        b = a0 + W @ fk
        F = np.zeros(n)
        d = np.diag(W).copy()
        if np.any(d[act] <= 0):
            return None
        for _ in range(2000):
            old = F.copy()
            for j in act:  # np.clip's minimum(maximum(.)), on scalars
                F[j] = min(max(F[j] + (b[j] - W[j] @ F) / d[j], -fs[j]), fs[j])
            if np.max(np.abs(F - old)) <= 1e-13 * max(1.0, np.max(np.abs(F))):
                break
        acc = b - W @ F
        modes = []
        for j in range(n):
            if free[j]:
                modes.append(0 if acc[j] == 0 else (1 if acc[j] > 0 else -1))
            elif abs(F[j]) < fs[j] * (1 - 1e-9) or (fs[j] == 0 and acc[j] == 0):
                modes.append(0)
            else:
                modes.append(1 if (F[j] > 0 or (F[j] == 0 and acc[j] > 0)) else -1)
        return modes

    def _kinetic(self, t: float, x: np.ndarray, p: np.ndarray, c: int) -> float:
        """The kinetic limit of contact ``c`` at (t, x): its slipping force's magnitude."""
        q = p.copy()
        q[self.ist[c]] = 0.0
        q[self.idir[c]] = 1.0
        w_, wd_, wdd_ = self.inp(t)
        fr = np.asarray(self.mod.element_forces(t, x, q, w_, wd_, wdd_))
        return abs(float(fr[self.iel[c]]))

    def resolve(self, t: float, x: np.ndarray, p: np.ndarray, Z: list, where: str, start: dict | None = None) -> list:
        """Set the modes of the contacts ``Z`` (at rest, or just switched) consistently at (t, x);
        returns the contacts whose state changed.

        First the natural assignment (``start``: contact -> mode; the others keep theirs, stuck when
        at rest): every contact found inconsistent is changed at once (a stuck one beyond F_s slips
        in the direction of its force, a slipping one that does not leave rest sticks, then
        reverses), until all are consistent. If that does not settle, every assignment is tried
        (at most 8 contacts) and the one with the most contacts stuck, then the smallest sum of
        ``|lam| / F_s``, is taken; with more contacts, or when no assignment is consistent (contacts
        with equal static and kinetic limits at their limit are stuck and slipping at once within
        round-off), the box QP of :meth:`_box` decides. All are independent of the order of the
        contacts."""
        import itertools

        if not Z:
            return []
        start = start or {}
        modes = [start.get(c, 0 if self.stuck[c] else int(self.dirn[c])) for c in Z]
        tried: set = set()
        best, singular = None, 0
        for _ in range(3 * len(Z) + 2):
            key = tuple(modes)
            if key in tried:
                break
            tried.add(key)
            r = self._trial(t, x, p, Z, modes)
            if r is None:
                singular += 1
                break
            ok, lz, _ = r
            if ok.all():
                best = key
                break
            new = list(modes)
            for a in np.flatnonzero(~ok):
                m = modes[a]
                if m == 0:
                    new[a] = 1 if lz[a] > 0 else -1
                elif not any(k[a] == 0 for k in tried):
                    new[a] = 0
                else:
                    new[a] = -m
            modes = new
        if best is None and len(Z) > 8:
            box = self._box(t, x, p, Z)
            if box is not None:
                best = tuple(box)
        if best is None and len(Z) <= 8:
            # every assignment, the most stuck first (product order within a count: the first best of the
            # full search); a consistent one ends the search at the next count, which cannot score higher
            score = None
            cands = sorted(itertools.product((0, 1, -1), repeat=len(Z)), key=lambda m: -m.count(0))
            for cand in cands:
                if score is not None and cand.count(0) < score[0]:
                    break
                r = self._trial(t, x, p, Z, cand)
                if r is None:
                    singular += 1
                    continue
                ok, lz, fz = r
                if ok.all():
                    sc = (cand.count(0), -float(np.sum(np.abs(lz) / np.where(fz > 0, fz, 1.0))))
                    if score is None or sc > score:
                        best, score = cand, sc
        if best is None and len(Z) <= 8:
            # none strictly consistent: contacts at their limit with equal static and kinetic limits are
            # stuck and slipping within round-off at once; the box QP's forces decide (one solution)
            box = self._box(t, x, p, Z)
            if box is not None:
                best = tuple(box)
        if best is None:
            if len(Z) > 8 and not singular:
                why = (f"the {len(Z)} contacts at rest did not settle on a consistent state (natural switches, "
                       f"then the box QP of their forces)")
            elif singular:
                why = "their stuck rows are redundant (G M^-1 G^T singular)"
            else:
                why = "no assignment of stick and slip is consistent (Painleve-type indeterminacy)"
            names = ", ".join(repr(self.cs[c].name) for c in Z)
            raise SimulationError(f"{where}: the DryFriction contacts {names} have no consistent stick/slip state at "
                                  f"t = {t:.9g} s: {why}")
        changed = []
        for c, m in zip(Z, best):
            new_stuck, new_dir = m == 0, (self.dirn[c] if m == 0 else float(m))
            if new_stuck != self.stuck[c] or (not new_stuck and new_dir != self.dirn[c]):
                changed.append(c)
            self.stuck[c], self.dirn[c] = new_stuck, new_dir
        return changed

    def required(self, t: float, x: np.ndarray, p: np.ndarray, names, vtol: float, rest: list) -> list:
        """The contacts ``names`` that must start stuck, checked at rest (rate within ``vtol``)."""
        if isinstance(names, str):
            names = (names,)
        byname = {c.name: i for i, c in enumerate(self.cs)}
        out = []
        for n in names:
            if n not in byname:
                raise SimulationError(f"stuck={n!r}: {self.sys.name!r} has no DryFriction element {n!r}; its "
                                      f"DryFriction elements: {', '.join(byname) or 'none'}")
            c = byname[n]
            if c not in rest:
                w, wd, wdd = self.inp(t)
                v = float(np.asarray(self.mod.event_values(t, x, p, w, wd, wdd))[self.kv[c]])
                raise SimulationError(f"the initial state of {self.sys.name!r} is inconsistent with the stuck contact "
                                      f"{n!r}: its rate is {v:.6g} (a stuck contact's rate is 0, within atol "
                                      f"{vtol:g}); set y0 so that its deflection rate is zero")
            out.append(c)
        return out

    def check_required(self, t: float, x: np.ndarray, p: np.ndarray, must: list) -> None:
        """After the initial resolution: each required contact stuck, else an error with its force."""
        for c in must:
            if not self.stuck[c]:
                q = p.copy()
                q[self.ist[c]] = 1.0
                w, wd, wdd = self.inp(t)
                lam = float(np.asarray(self.mod.contact_forces(t, x, q, w, wd, wdd))[c])
                fs = float(np.asarray(self.mod.event_values(t, x, q, w, wd, wdd))[self.ks[c]]) + abs(lam)
                raise SimulationError(f"the initial state of {self.sys.name!r} is inconsistent with the stuck contact "
                                      f"{self.cs[c].name!r}: holding it needs a friction force of {lam:.6g} N, beyond "
                                      f"its static limit {fs:.6g} N")

    def at_rest(self, t: float, x: np.ndarray, p: np.ndarray, vtol: float, g: np.ndarray | None = None) -> list:
        """The contacts stuck or slipping with ``|v| <= vtol`` at (t, x) (``g``: the event functions there,
        if known; the rates do not depend on the modes)."""
        if g is None:
            w, wd, wdd = self.inp(t)
            g = np.asarray(self.mod.event_values(t, x, p, w, wd, wdd))
        return [c for c in range(len(self.cs)) if self.stuck[c] or abs(g[self.kv[c]]) <= vtol]


#: Room for the switches one call of the compiled integrator resolves itself before it returns here
#: (where the storm and event-count checks run on them).
SWITCH_ROOM = 256
#: The entries of ``swd`` before its records (``_switch_tables``; ``templates/integrators.pyx.j2``).
SWD_HEAD = 10


def _switch_tables(system: System, rels, mi: np.ndarray, frozen: np.ndarray, fr, vtol: float, tol: float,
                   fixed: bool) -> tuple:
    """The tables of ``lg_sw_try`` (templates/integrator_switches.c.j2), the switches resolved in compiled code:
    ``sw`` (float64 of integers: the contacts, the first-step-fixed flag, 0; per relation its mode parameter,
    frozen, role (0 a law's, 1 a contact's rate, 2 its stick limit), contact; per contact its stick flag and
    direction parameters, its rate and stick relations) and ``swd`` (vtol, the stuck-force tolerances, the
    smallest restart step; then out: the switches recorded, the start and the steps of the last stretch,
    DOPRI5's proposed step and its step-size controller's memory at the returned event; then in: the
    controller's memory to start from; then room for :data:`SWITCH_ROOM` records of 4 from ``SWD_HEAD``)."""
    roles = {"": 0, "rate": 1, "stick": 2}
    nc = len(fr.cs) if fr is not None else 0
    rows = [float(nc), float(fixed), 0.0]
    for k, r in enumerate(rels):
        rows += [float(mi[k]), float(frozen[k]), float(roles.get(r.role, 0)), float(r.contact)]
    for c in range(nc):
        rows += [float(fr.ist[c]), float(fr.idir[c]), float(fr.kv[c]), float(fr.ks[c])]
    swd = np.zeros(SWD_HEAD + 4 * SWITCH_ROOM)
    swd[:4] = (vtol, STICK_RTOL, STICK_ATOL, 1e3 * tol)
    return np.array(rows), swd


def run_segments(system: System, method: int, ts: np.ndarray, x0: np.ndarray, p: np.ndarray, tb, cf,
                 rtol: float, atol: float, steps: dict, max_steps: int, lim: np.ndarray, X: np.ndarray,
                 held: int, jac_every: int, jac_tol: float, t0: float, stuck: tuple = ()) -> tuple:
    """Integrate ``system`` over ``ts`` in segments of constant mode (module docstring) into ``X`` (nt x nx).

    Returns ``(status, t_fail, i_fail, v_fail, nsteps, nfev, njev, nrej, events, segments)``:
    the integrator's status and statistics summed over the segments, the :class:`Event` list (times
    in the user's clock, ``ts + t0``), and ``segments``, ``(first row, end row, parameter vector)`` of
    the output rows each mode produced (for the outputs and element forces).  ``stuck``: names of
    DryFriction contacts that must start stuck (their rates at most ``atol``, their forces within
    the static limits), else a SimulationError naming the contact and the residual.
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
    fr = _Friction(system, p, tb, cf) if system.eom.contacts else None
    vtol = max(atol, 1e-12)
    if fr is not None:
        fr.dirn[:] = np.where(sg[fr.kv] < 0, -1.0, 1.0)
        fr.apply(p, sg)
        rest = fr.at_rest(float(ts[0]), x0, p, vtol)
        must = fr.required(float(ts[0]), x0, p, stuck, vtol, rest)
        fr.resolve(float(ts[0]), x0, p, rest, f"the initial state of {system.name!r}", {c: 0 for c in rest})
        fr.check_required(float(ts[0]), x0, p, must)
        fr.apply(p, sg)
    tol = max(EVENT_TOL * span, 8 * np.finfo(float).eps * float(max(abs(ts[0]), abs(ts[-1]))))
    window = min(1e-3, STORM_WINDOW * span)
    recent: dict = {}  # element name -> its recent switch times
    events: list[Event] = []
    segments: list = []
    xe, ge = np.empty(nx), np.empty(nev)
    tot = np.zeros(4, dtype=np.int64)
    X[0] = x0
    # a restart at t_e (between output rows jn - 1 and jn) integrates over [t_e, ts[jn:]] straight into the
    # rows jn - 1 ... of X (row jn - 1 kept aside and put back: it is the output at ts[jn - 1]); tbuf holds
    # ts with the restart time in slot jn - 1: no per-restart copies of the output times or the rows
    tbuf = np.array(ts, dtype=float)
    row = 0          # the next global row to fill (row 0 is x0)
    t_start, x_start = float(ts[0]), np.array(x0, dtype=float)
    h_hint = steps["first_step"]
    sw, swd = _switch_tables(system, rels, mi, frozen, fr, vtol, tol, bool(steps["first_step"]))

    names = [r.name for r in rels]

    def record(k: int, kind: str, t_e: float) -> None:
        """Append the switch of relation ``k`` at ``t_e`` to ``events``; an event storm or too many events stop."""
        name = names[k]
        events.append(Event(t_e + t0, name, kind, int(k)))
        q = recent.get(name)
        if q is None:
            q = recent[name] = deque()
        q.append(t_e)
        while q and q[0] < t_e - window:
            q.popleft()
        if len(q) >= STORM_COUNT:
            rel = rels[k]
            raise SimulationError(
                f"event storm in {system.name!r}: {rel.name!r} (relation {k}: g = {rel.g}) switched {len(q)} times "
                f"within {t_e - q[0]:.3g} s up to t = {t_e + t0:.9g} s (chattering or Zeno "
                f"behaviour: its law switches back as soon as it has switched); smooth the law, or model the "
                f"stuck state (components.DryFriction)")
        if len(events) > MAX_EVENTS:
            raise SimulationError(f"simulation of {system.name!r} stopped at t = {t_e + t0:.9g} s: more than "
                                  f"{MAX_EVENTS} events")

    # the replay's lookups as plain lists: per relation its contact (-1: a law's relation), per contact the
    # positions of its stick flag and direction parameters, its rate and stick relations
    contact_of = [int(r.contact) if r.role else -1 for r in rels]
    ist, idir, kv, ks = ((fr.ist.tolist(), fr.idir.tolist(), fr.kv.tolist(), fr.ks.tolist()) if fr is not None
                         else ([], [], [], []))

    while True:
        first = row == 0
        jn = 0 if first else int(np.searchsorted(ts, t_start, side="right"))
        if jn >= nt:
            break
        if first:
            tout, Xs = ts, X
        else:
            keep = X[jn - 1].copy()
            tbuf[jn - 1] = t_start
            tout, Xs = tbuf[jn - 1:], X[jn - 1:]
            Xs[0] = x_start
        status, t_fail, i_fail, v_fail, ns, nf, nj, nr, t_ev, j_ev = mod.integrate(
            method, tout, x_start, p, tb, cf, rtol, atol, h_hint, steps["max_step"], steps["dt"],
            max(1, max_steps - int(tot[0])), lim, Xs, held, jac_every, jac_tol, sg, xe, ge, tol, sw, swd)
        if not first:
            X[jn - 1] = keep
        tot += (ns, nf, nj, nr)
        off = 0 if first else 1   # segment row k (k >= off) is global row jn + k - off
        # the simple switches the compiled integrator resolved and restarted from (in order): their modes
        # replayed here (sg is already at the last one's), each one's output rows a segment
        for t_r, k_r, v_r, row_r in swd[SWD_HEAD:SWD_HEAD + 4 * int(swd[4])].reshape(-1, 4).tolist():
            k = int(k_r)
            last = jn - off + int(row_r)
            if last > row:
                segments.append((row, last, p.copy()))
                row = last
            c = contact_of[k]
            if c >= 0:  # as _Friction.apply, for the one contact that switched (plain-int indices: 2 000 a run)
                now = v_r == 0
                fr.stuck[c] = now
                d = fr.dirn[c] = fr.dirn[c] if now else v_r
                p[ist[c]] = 1.0 if now else 0.0
                p[idir[c]] = d
                sg[kv[c]] = 0.0 if now else d
                sg[ks[c]] = 1.0 if now else 0.0
                kind = "stick" if now else "slip"
            else:
                sg[k] = v_r
                if frozen[k]:
                    p[mi[k]] = v_r
                kind = rels[k].kind(v_r)
            record(k, kind, t_r)
        if status not in (0, 9):
            done = max(0, row)
            return (status, t_fail, i_fail, v_fail, *tot, events, segments + [(0, 0, p.copy())], done)
        last = nt if status == 0 else jn + j_ev - off
        if last > row:
            segments.append((row, last, p.copy()))
            row = last
        if status == 0:
            break
        if not steps["first_step"]:
            # DOPRI5 continues its step-size control across the switch (as after one resolved in compiled code):
            # the step it proposed after the step that crossed the event, and its controller's memory.  The
            # other methods: the mean step of this stretch (the integrator still caps it at the watched event
            # functions' reach); after a stretch of a few location tolerances (switches in a row), the
            # integrator's own choice (the last stretch: from the last switch resolved in compiled code, if any)
            if swd[7] > 1e3 * tol:
                h_hint, swd[9] = float(swd[7]), swd[8]
            else:
                ns_last = int(swd[6])
                hm = (float(t_ev) - float(swd[5])) / ns_last if ns_last else 0.0
                h_hint, swd[9] = (hm if hm > 1e3 * tol else 0.0), 0.0
        flipped = np.flatnonzero(sg * ge < 0)
        if flipped.size == 0:  # located on a relation that is back on its side: treat as a switch of the nearest
            watched = np.flatnonzero(sg != 0)
            flipped = watched[[int(np.argmin(np.abs(ge[watched])))]]
        switched = []
        for k in flipped:
            rel = rels[k]
            if rel.role:
                continue
            new = np.sign(ge[k]) if ge[k] != 0 else -sg[k]
            sg[k] = new
            if frozen[k]:
                p[mi[k]] = new
            switched.append((k, rel.kind(new)))
        if fr is not None:
            hit = sorted({rels[k].contact for k in flipped if rels[k].role})
            Z = sorted(set(hit) | set(fr.at_rest(float(t_ev), xe, p, vtol, ge)))
            # the natural switch of each triggered contact: a slipping one sticks, a stuck one slips
            # the way its force pushes (resolve corrects it if inconsistent)
            lam_now = None
            start = {}
            for c in hit:
                if fr.stuck[c]:
                    if lam_now is None:
                        w_, wd_, wdd_ = fr.inp(float(t_ev))
                        lam_now = np.asarray(mod.contact_forces(float(t_ev), xe, p, w_, wd_, wdd_))
                    start[c] = 1 if lam_now[c] > 0 else -1
                else:
                    start[c] = 0
            was_stuck = fr.stuck.copy()
            for c in fr.resolve(float(t_ev), xe, p, Z, f"simulation of {system.name!r}", start):
                k = int(fr.ks[c] if fr.stuck[c] else fr.kv[c])
                switched.append((k, "stick" if fr.stuck[c] else "slip"))
            fr.apply(p, sg)
            if not switched and hit:  # a contact located at its switch but kept in its mode: count it as chattering
                switched = [(int(fr.kv[c]), "slip") for c in hit]
        for k, kind in switched:
            record(k, kind, float(t_ev))
        t_start, x_start = float(t_ev), xe.copy()
        if fr is not None:
            fr.p = p
            fresh = {c for c in range(len(fr.cs)) if was_stuck[c] and not fr.stuck[c]}
            fr.settle(t_start, x_start, ge, vtol, fresh)
        if t_start >= ts[-1]:
            X[row:] = x_start
            if row < nt:
                segments.append((row, nt, p.copy()))
            break
    return (0, 0.0, -1, 0.0, *tot, events, segments, nt)
