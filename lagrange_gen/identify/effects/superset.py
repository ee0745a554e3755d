"""One compiled model for the whole search: the declared model plus every effect at every site."""
from __future__ import annotations

import dataclasses

import sympy as sp

from lagrange_gen.identify.effects._place import ObjectBuilder, SourceBuilder
from lagrange_gen.identify.effects.base import KINDS, Candidate, coordinate_law, unique_label

__all__ = ["Superset", "delayable_inputs", "own_stiffness"]


def delayable_inputs(model) -> list[str]:
    """The inputs of ``model`` a rig can deliver late: the sites of the input kinds (a transport delay).

    An input that the model uses kinematically (in an element's deflection, a load's ``along``, an
    energy or a constraint: a prescribed displacement, a road or track profile, an actuator's
    stroke) is a signal whose measurement and action can be apart in time (an actuator's latency,
    an unsynchronised acquisition); so is an input the model file names in ``model.input_delays``
    (e.g. a commanded force: ``model.input_delays = {"u": 0.0}``).  An input that enters only as
    the force of a load is the measured force acting on the model: the record's channels share one
    time base, so it has no delay of its own, and a delay fitted there would stand in for missing
    physics (a hysteretic restoring force looks like a lag of the force).
    """
    declared = set(getattr(model, "input_delays", None) or {})
    exprs = [e.deflection for e in model.elements.values()] + [ld.along for ld in model.loads.values()]
    exprs += [model.kinetic_energy, model.potential_energy, model.dissipation] + [ex for _, ex in model.constraints]
    out = []
    for f in model.u:
        name = f.func.__name__
        if name in declared or any(sp.sympify(ex).has(f) for ex in exprs):
            out.append(name)
    return out


def own_stiffness(model, free) -> set[str]:
    """The elements of ``model`` whose stiffness is a free parameter of their own.

    The stiffness is exactly one parameter in ``free`` that nothing else of the model uses: no other
    element's stiffness, no damping (the element's own included: a stiffness-proportional damping
    ``chi k``), no element law, load, energy, dissipation function, constraint or output. There a
    hysteretic kind may carve its loop out of the element's stiffness (the refit raises that
    parameter by the loop's amplitude, which must change nothing else); elsewhere (a parameter
    shared or used elsewhere, an expression, a fixed value) the loop acts in parallel with the
    declared spring (:func:`~lagrange_gen.identify.effects.base.loop_law`).
    """
    free = set(free)

    def syms(*exprs) -> set:
        out: set = set()
        for ex in exprs:
            if ex is not None:
                out |= sp.sympify(ex).free_symbols
        return out

    # every use of a symbol but the elements' stiffnesses, then each element's stiffness apart
    shared = syms(model.kinetic_energy, model.potential_energy, model.dissipation,
                  *(e.damping for e in model.elements.values()), *(e.law for e in model.elements.values()),
                  *(e.deflection for e in model.elements.values()),
                  *(ld.force for ld in model.loads.values()), *(ld.along for ld in model.loads.values()),
                  *model.outputs.values(), *(ex for _, ex in getattr(model, "_constraints", ())))
    stiff = {n: syms(e.stiffness) for n, e in model.elements.items() if e.stiffness is not None}
    out = set()
    for n, e in model.elements.items():
        k = e.stiffness
        if (isinstance(k, sp.Symbol) and k.name in free and k not in shared
                and not any(k in s for m, s in stiff.items() if m != n)):
            out.add(n)
    return out


class Superset:
    """One compiled model for the whole search: the declared model plus every effect at every site.

    Every effect kind of :data:`KINDS` is appended at every site where it can act, with
    its own parameters at values that switch it off (amplitudes 0).  Scoring, refits
    and later rounds then only change parameter values of this one model: a candidate
    is switched on by :meth:`expand`, which maps its parameters (by key) onto the
    superset's.  Element and output kinds get one set of parameters per site; coordinate
    kinds get ``kind.slots`` slots, each with per-slot settings (e.g. the frequency) and
    per-coordinate amplitudes, so that a load at a point is the slot's amplitudes on
    several coordinates scaled by lever arms.  A coordinate kind with extra coordinates
    (``kind.states``, e.g. a flexible mode's mass) gets its own per site, and all its
    parameters per site (settings included): at zero amplitude they move but load nothing
    of the declared model.  Input kinds (a delay) get one parameter per input, read by the
    simulator (:meth:`delay_params`); they add nothing to the equations.

    Parameters
    ----------
    elements : dict
        ``{element name: has a stiffness}`` of the declared model.
    coords : list of str
        The declared (independent) coordinates.
    taken : set
        Names in use in the declared model (the prefix avoids them).
    rate_linear : set, optional
        Elements that must stay linear in their rate (they move a half degree of freedom,
        whose equation must be linear in the rates): no rate-nonlinear kinds there.
    outputs : list of str, optional
        The declared outputs (sites of the output kinds).
    inputs : list of str, optional
        The declared inputs (each gets a delay parameter, read by the simulator).
    delayable : list of str, optional
        The inputs where an input kind is a candidate (default: all; see :func:`delayable_inputs`).
    parallel : set of str, optional
        Elements whose hysteretic kinds act in parallel with the declared spring (their stiffness is
        not a free parameter of their own: see :func:`own_stiffness` and
        :func:`~lagrange_gen.identify.effects.base.loop_law`); default none.
    """

    def __init__(self, elements: dict, coords: list[str], taken: set, rate_linear: set | None = None,
                 outputs: list[str] | None = None, inputs: list[str] | None = None,
                 delayable: list[str] | None = None, parallel: set | None = None) -> None:
        self.inputs = list(inputs or ())
        #: the inputs where an input kind is a candidate (:func:`delayable_inputs`); every input keeps its
        #: delay parameter for the simulator (the comparison of a hold with a delay uses it)
        self.delayable = list(self.inputs if delayable is None else [i for i in self.inputs if i in delayable])
        self.elements = dict(elements)
        #: elements where the hysteretic kinds act in parallel with the declared spring (``aux["parallel"]``)
        self.parallel = set(parallel or ()) & set(self.elements)
        self.rate_linear = set(rate_linear or ())
        self.coords = list(coords)
        self.outputs = list(outputs or ())
        self.prefix = unique_label("lgs", set(taken))
        #: the names of the declared model (set by the search: the model object then gains the superset's)
        self.declared_names = frozenset(taken)

    def sites(self, kind: str) -> list[str]:
        """Sites where ``kind`` can act (elements, coordinates for loads, or output channels)."""
        k = KINDS[kind]
        if k.acts == "coordinate":
            return list(self.coords)
        if k.acts == "output":
            return list(self.outputs)
        if k.acts == "input":
            return list(self.delayable)
        return [e for e, stiff in self.elements.items() if (stiff or not k.needs_stiffness)
                and not (k.nonlinear_in_rate and e in self.rate_linear)]

    def site_aux(self, element: str) -> dict:
        """The settings every element kind at ``element`` is placed with: ``{"parallel": True}`` there (else none)."""
        return {"parallel": True} if element in self.parallel else {}

    def pname(self, kind: str, key: str, site: str | None = None, slot: int = 0) -> str:
        """Superset parameter of ``kind``'s ``key`` at ``site`` (element, channel, or coordinate of a slot amplitude)."""
        k = KINDS[kind]
        if k.acts != "coordinate" or k.states:  # a kind with its own coordinates is one object per site
            return f"{self.prefix}_{k.short}_{site}_{key}"
        amp = key in k.amplitude_keys()
        return f"{self.prefix}_{k.short}{slot}_{site}_{key}" if amp else f"{self.prefix}_{k.short}{slot}_{key}"

    def place(self, b) -> None:
        """Add every effect at every site (all switched off) through builder ``b`` (see :mod:`._place`).

        Per declared element one element ``<prefix>_<element>`` carries the sum of the element
        kinds' forces (the internal states of the stateful kinds declared first, per site); per
        coordinate one load ``<prefix>_<coordinate>`` the sum of the coordinate kinds' loads; per
        output channel one added term; per input a delay parameter (read by the simulator).
        """
        seen: dict = {}

        def par(name: str, amp: bool):
            if name not in seen:
                seen[name] = b.par(name, 0.0 if amp else 1.0)
            return seen[name]

        def kinds(acts: str, site: str) -> list:
            return [(kind, k) for kind, k in KINDS.items() if k.acts == acts and site in self.sites(kind)]

        for el in self.elements:
            laws, states = [], []
            for kind, k in kinds("element", el):
                var = {s.key: par(self.pname(kind, s.key, el), s.amplitude) for s in k.params}
                aux = self.site_aux(el)
                st = ()
                if k.states:
                    st = b.element_states([f"{self.prefix}_{k.short}_{el}_s{i}" for i in range(k.states)], el,
                                          lambda at, k=k, var=var, aux=aux: k.state_laws(var, aux, at))
                laws.append((k, var, len(states), len(st), aux))
                states.extend(st)
            if laws:
                def force(at, laws=laws):
                    return sum((k.law(var, aux, dataclasses.replace(at, s=at.s[i0:i0 + n]))
                                for k, var, i0, n, aux in laws), sp.S.Zero)
                b.element(f"{self.prefix}_{el}", el, force, tuple(states))
        for c in self.coords:
            ts = []
            for kind, k in kinds("coordinate", c):
                for slot in range(k.slots):
                    var = {s.key: par(self.pname(kind, s.key, c, slot), s.amplitude) for s in k.params}
                    ts.append(coordinate_law(b, k, var, {}, c, f"{self.prefix}_{k.short}{slot}_{c}"))
            if ts:
                b.load(f"{self.prefix}_{c}", b.q(c)[0], sum(ts, sp.S.Zero))
        for ch in self.outputs:
            terms = [(k, {s.key: par(self.pname(kind, s.key, ch), s.amplitude) for s in k.params})
                     for kind, k in kinds("output", ch)]
            if terms:
                b.output(ch, lambda at, terms=terms: sum((k.law(var, {}, at) for k, var in terms), sp.S.Zero))
        for name in self.delay_params().values():  # read by the simulator, not by the equations
            par(name, True)

    def attach(self, model) -> None:
        """Add every effect at every site (switched off) to the :class:`~lagrange_gen.definition.model.Model` object ``model``."""
        self.place(ObjectBuilder(model))

    def lines(self) -> list[str]:
        """The same as model-file source (relies on :data:`~._place.PREAMBLE`)."""
        b = SourceBuilder()
        self.place(b)
        return b.lines

    def state_coords(self) -> dict[str, tuple[str, str]]:
        """``{coordinate name: (kind, site)}`` of the coordinates the superset adds (the kinds' states)."""
        out = {}
        for kind, k in KINDS.items():
            if not k.states:
                continue
            for site in self.sites(kind):
                if k.acts == "element":
                    out.update({f"{self.prefix}_{k.short}_{site}_s{i}": (kind, site) for i in range(k.states)})
                elif k.acts == "coordinate":
                    out.update({f"{self.prefix}_{k.short}{slot}_{site}_z{i}": (kind, site)
                                for slot in range(k.slots) for i in range(k.states)})
        return out

    def delay_params(self) -> dict[str, str]:
        """``{input: superset parameter}`` of the delay of every input (the input kind's parameter)."""
        out = {}
        for kind, k in KINDS.items():
            if k.acts == "input":
                for site in self.inputs:
                    out[site] = self.pname(kind, k.params[0].key, site)
        return out

    def expand(self, c: Candidate, keyvals: dict) -> dict:
        """Superset parameter values that put candidate ``c`` with ``keyvals`` (by key) in the model."""
        k = c.spec
        out = {}

        def val(s) -> float:
            return float(keyvals.get(s.key, c.aux.get(s.key, 0.0 if s.amplitude else 1.0)))

        if k.acts != "coordinate" or k.states:
            for site in c.sites:
                for s in k.params:
                    out[self.pname(c.kind, s.key, site)] = val(s)
            return out
        main = c.sites[0]
        arms = {q: float(keyvals.get(f"arm_{q}", a)) for q, a in c.aux.get("arms", {}).items()}
        for s in k.params:
            v = val(s)
            if s.amplitude:
                out[self.pname(c.kind, s.key, main, c.slot)] = v
                for q, arm in arms.items():
                    out[self.pname(c.kind, s.key, q, c.slot)] = arm * v
            else:
                out[self.pname(c.kind, s.key, None, c.slot)] = v
        return out
