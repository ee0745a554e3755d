"""What an effect kind is, the registry of kinds, and how a placed effect attaches to a model.

An :class:`EffectKind` says where it acts (``acts``: an element's deflection, a load on a
coordinate, or an output channel), which parameters it has (:class:`ParamSpec`), its force
(or, on an output, its additive term) as a sympy expression (:meth:`EffectKind.law`), which
:func:`attach` declares on a :class:`~lagrange_gen.definition.model.Model` object as components do and
:func:`source_lines` writes as model-file source (the same placement, :mod:`._place`),
and carries the hooks the scorer, the refit, the plausibility gate and the report call:
:meth:`~EffectKind.variants`, :meth:`~EffectKind.init_values`, :meth:`~EffectKind.refit_bounds`,
:meth:`~EffectKind.implausible`, :meth:`~EffectKind.report_params`, ...  Nothing outside a kind's
own module knows about a particular kind: every caller loops over :data:`KINDS`.

A kind registers itself with the :func:`register` class decorator; the package ``__init__``
imports every module of the package, so a new kind is one new file (plus its test).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lagrange_gen.common.errors import ModelError
from lagrange_gen.common.registry import Registry
from lagrange_gen.identify.effects._place import PREAMBLE, At, ObjectBuilder, SourceBuilder

__all__ = ["ParamSpec", "EffectKind", "Candidate", "SiteStats", "KINDS", "register", "source_lines",
           "unique_label", "PREAMBLE", "ACTS", "fmt", "attach", "place", "At", "coordinate_law",
           "loop_within_friction", "loop_law", "parallel_start"]

#: where a kind can act: an element's deflection, a load on a coordinate, an output channel, an input
#: channel (its timing: the simulator reads the kind's parameter, see :attr:`EffectKind.acts`)
ACTS = ("element", "coordinate", "output", "input")

def _check_kind(cls: type) -> None:
    """Refuse an effect-kind class without name, short, acts and params, or whose short name is taken."""
    if not (isinstance(cls, type) and issubclass(cls, EffectKind)):
        raise TypeError(f"register() takes an EffectKind subclass, got {cls!r}")
    if not cls.name or not cls.short or cls.acts not in ACTS or not cls.params:
        raise TypeError(f"effect kind {cls.__name__}: name, short, acts (one of {ACTS}) and params are required")
    if any(o.short == cls.short for o in KINDS.values()):
        raise TypeError(f"effect kind {cls.name!r}: short name {cls.short!r} is taken")


#: every registered kind (an instance) by name, ordered by ``(order, name)`` (see :func:`register`)
KINDS: Registry["EffectKind"] = Registry("effect kind", error=TypeError, unknown=ModelError, check=_check_kind, make=lambda cls: cls(),
                                         order=lambda name, k: (k.order, k.name))


def fmt(x: float) -> str:
    """Python source of a float."""
    return repr(float(x))


@dataclass(frozen=True)
class ParamSpec:
    """A parameter of an effect kind.

    Attributes
    ----------
    key : str
        Name in ``report.json`` (the design vocabulary, SI).
    sign : str
        ``'+'`` for physically positive parameters, ``'any'`` otherwise.
    amplitude : bool
        The force is linear in it and vanishes at zero: the scoring regression estimates it.
    fitted : bool
        Estimated in the refit (False: a fixed setting, e.g. the friction smoothing ``v0``).
    """

    key: str
    sign: str = "+"
    amplitude: bool = True
    fitted: bool = True


@dataclass
class SiteStats:
    """What the scorer knows about a site of the current fit, for the kinds' scales and variants.

    Attributes
    ----------
    site : str
        Element, coordinate or output channel name.
    d_rms, v_rms : float
        RMS deflection and deflection rate (elements).
    force_std : float
        Standard deviation of the element's force, or of ``M_jj q_j''`` on a coordinate.
    channel_std : float
        Standard deviation of the measured channel (outputs).
    peak : dict or None
        The residual's spectral line not explained by the inputs (coordinates), see
        :func:`~lagrange_gen.identify.trace.residual_peak`.
    slot : int
        The first free slot of the kind (kinds with several slots per site).
    mass : float
        The coordinate's diagonal entry of the mass matrix (coordinates).
    dt : float
        The median sample interval of the records (inputs).
    """

    site: str
    d_rms: float = 1e-6
    v_rms: float = 1e-6
    force_std: float = 1.0
    channel_std: float = 1.0
    peak: dict | None = None
    slot: int = 0
    mass: float = 1.0
    dt: float = 0.0


class EffectKind:
    """One kind of effect: its definition and the hooks every stage of ``fit`` calls.

    Subclass it in a module of this package, set the class attributes and decorate the class
    with :func:`register`.  ``law(p, aux, at)`` returns a sympy expression, with ``p`` mapping
    parameter keys to sympy expressions (the model's parameter symbols, or numbers) and ``at``
    (:class:`~._place.At`) what it acts on: element kinds ``at.d``, ``at.v`` (deflection and rate;
    the force acts to reduce ``d``), ``at.stiffness``, ``at.damping`` (the declared element's)
    and ``at.s`` (their internal states, :attr:`states`); coordinate kinds (the load) ``at.x``,
    ``at.xd``, ``at.z``, ``at.zd`` and ``at.t``; output kinds ``at.y``, the channel's declared
    expression (a term proportional to it is a gain error).  Input kinds (``acts = "input"``) act
    on an input channel's timing: they have one parameter, which the simulator reads as the
    channel's delay (:class:`~lagrange_gen.identify.sim.Simulator` ``delays``); ``law`` returns
    that parameter (``at`` is None).  Laws use sympy functions only (``sp.tanh``, ``sp.Abs``):
    the same law is evaluated on the model's objects and on source placeholders.
    """

    #: vocabulary name (``report.json`` ``kind``)
    name: str = ""
    #: short stem of parameter and element names (unique among the kinds)
    short: str = ""
    #: one of :data:`ACTS`
    acts: str = "element"
    params: tuple = ()
    #: evidence template; ``{site}`` and ``{frequency}`` are filled in
    evidence: str = ""
    #: element kinds that need the element to have a stiffness
    needs_stiffness: bool = False
    #: slots per site (a kind that may act several times at one site, e.g. two harmonic lines)
    slots: int = 1
    #: the force is nonlinear in the rate (not allowed on elements moving a half DOF)
    nonlinear_in_rate: bool = False
    #: element kinds: may act as one shared effect in a group of elements sharing parameters
    shared: bool = True
    #: sentence on what makes a fitted value implausible, for the report's rules ('' = none)
    plausibility_rule: str = ""
    #: ``(key, side)`` pairs of refit bounds (``"lower"``/``"upper"``) that are a limit of the law itself:
    #: a fitted value there is an answer, not a parameter the data failed to determine (a friction
    #: smoothing at its sharpest is ``sign(v)``), so the ``determined`` gate lets it pass
    limit_bounds: tuple = ()
    #: position in :data:`KINDS` (superset source order, candidate order at equal scores)
    order: int = 100
    #: element kinds: the family of laws of one element variable ('' = none): ``"restoring"`` (a force of
    #: the deflection, with or without memory: cubic, clearance, backlash, Bouc-Wen, Jenkins) or
    #: ``"dissipative"`` (a force of the rate: frictions and nonlinear dampings).  At one site the output
    #: sensitivities of a family's kinds are nearly collinear at the scoring's operating point, so their
    #: first-order scores do not rank them; when a round's best refit is of a family, the search refits
    #: every other kind of that family at its site too (:func:`~lagrange_gen.identify.search.site_alternatives`)
    family: str = ""
    #: coordinate kinds: extra coordinates the kind adds at its site (e.g. a flexible mode's mass).
    #: Each extra coordinate ``z[i]`` gets the kinetic energy ``z[i]'**2/2`` (unit mass) and the load
    #: :meth:`state_laws` ``[i]`` along it; :meth:`law` (the load on the site) and the state laws may
    #: use ``at.x`` (the site coordinate) and ``at.z`` (the tuple of extra coordinates).
    #: Element kinds: internal first-order states ``s[i]`` per element (a hysteresis variable), each a
    #: coordinate without inertia driven by a unit damper, ``s[i]' = state_laws(...)[i]`` (a half
    #: degree of freedom, as the stateful components' internal nodes); the laws use ``at.s``
    states: int = 0

    # ------------------------------------------------------------------ source
    def law(self, p: dict, aux: dict, at) -> Any:
        """The force (or output term, or the input's delay) as a sympy expression (see the class docstring)."""
        raise NotImplementedError

    def state_laws(self, p: dict, aux: dict, at) -> list:
        """Coordinate kinds: the load along each extra coordinate; element kinds: the rate of each internal
        state (see :attr:`states`); sympy expressions."""
        return []

    def amplitude_keys(self) -> list[str]:
        """Keys of the parameters the scoring regression estimates."""
        return [s.key for s in self.params if s.amplitude]

    def extra_param_names(self, cand: "Candidate") -> dict[str, str]:
        """Model parameters beyond :attr:`params` (e.g. lever arms of a load at a point), by key."""
        return {}

    # ----------------------------------------------------------------- scoring
    def variants(self, stats: SiteStats) -> list[tuple[dict, float]]:
        """Candidates to score at one site: ``[(aux settings, amplitude step for the sensitivity)]``."""
        return []

    def search_width(self, peak: dict | None) -> int:
        """Tests one candidate stands for in the Bonferroni correction (e.g. the frequencies scanned)."""
        return 1

    def combine(self, cands: list, perp, r_p, mass: dict, peak: dict | None) -> list:
        """Candidates built from several per-site ones (e.g. a load at a point), with their columns.

        ``cands``: ``[(candidate, sensitivity columns)]`` of this kind's per-site candidates; ``perp``
        projects out the existing parameters; ``r_p`` the projected residual; ``mass`` the diagonal
        of the mass matrix by coordinate.  Returns ``[(candidate, columns, keys, extra)]``.
        """
        return []

    def merge_aux(self, sel: list["Candidate"]) -> dict:
        """Settings of one shared effect from the per-element candidates ``sel`` (means of the floats)."""
        aux = dict(sel[0].aux)
        for k, v in aux.items():
            if isinstance(v, float):
                aux[k] = float(sum(c.aux[k] for c in sel) / len(sel))
        return aux

    def init_values(self, cand: "Candidate", beta: list[float], peak: dict | None) -> dict:
        """Initial values (by key) from the scoring regression's estimates ``beta`` of the amplitudes."""
        init = {k: float(b) for k, b in zip(self.amplitude_keys(), beta)}
        for s in self.params:
            if not s.amplitude and s.key in cand.aux:
                init[s.key] = float(cand.aux[s.key])
        return init

    def describe(self, cand: "Candidate", peak: dict | None) -> str:
        """The evidence sentence of a scored candidate."""
        return self.evidence.format(site=cand.site, frequency=cand.aux.get("frequency", 0.0))

    def variant_label(self, cand: "Candidate") -> str:
        """How the variants of one (kind, site) are told apart in the evidence."""
        return self.name

    # ------------------------------------------------------------------- refit
    def refit_bounds(self, cand: "Candidate", record_s: float) -> dict[str, tuple[float, float]]:
        """Bounds of the refit on the kind's parameters (by key); ``record_s`` the shortest record."""
        return {}

    def refit_starts(self, cand: "Candidate", setup: Any, values: dict) -> list[dict]:
        """Extra starts of the refit besides the current fit (``values``, by model parameter name): a
        list of ``{name: value}`` overrides, each refitted in full (the lowest residual is kept); none by default."""
        return []

    def state_bound(self, cand: "Candidate", values: dict) -> float:
        """Element kinds with internal states: the largest ``|s|`` a record may start from at parameter
        ``values`` (by key), ``inf`` when any start is safe (the default).

        A state started beyond it runs away (a law whose solution is unbounded from there) or relaxes
        at a rate no fixed-step integrator follows; :func:`~lagrange_gen.identify.fit.fit` starts
        such a state at the bound instead (``sign(s_0) * bound``)."""
        return float("inf")

    def implausible(self, ctx: Any) -> str:
        """Why the fitted effect is not physically plausible ('' when it is); see ``search.RefitContext``."""
        return ""

    def friction_level(self, cand: "Candidate", values: dict) -> float:
        """A friction kind's kinetic level [N]: the force its law tends to at large rates; 0 for other kinds."""
        return 0.0

    def loop_force(self, cand: "Candidate", values: dict) -> float:
        """A hysteretic kind's loop force [N]: the force its state saturates to (a softening loop's asymptote,
        a slider's slip force), ``inf`` for a loop that does not saturate (a stiffening one); 0 for other kinds."""
        return 0.0

    # ------------------------------------------------------------------ report
    def finalise(self, cand: "Candidate", setup, result) -> None:
        """Refresh what :meth:`report_params` reads besides the effect's own values (``cand.aux``)
        from the final fit ``result`` of ``setup`` (later effects refit the declared parameters);
        by default nothing."""

    def report_params(self, cand: "Candidate", values: dict[str, float]) -> dict[str, float]:
        """Parameters in the design vocabulary (SI) from fitted values by key."""
        return {k: float(v) for k, v in values.items()}


def register(cls: type) -> type:
    """Class decorator: add an instance of the :class:`EffectKind` subclass ``cls`` to :data:`KINDS`."""
    return KINDS.register(cls)


@dataclass
class Candidate:
    """A candidate effect placed at a site.

    Attributes
    ----------
    kind : str
        Key of :data:`KINDS`.
    sites : tuple of str
        Element names (several: one shared effect), or for loads the coordinate the load acts
        on first, then coordinates it also moves (``arms``), or an output channel.
    aux : dict
        Fixed settings (``v0`` of the friction smoothing, initial ``gap``, ``frequency``, lever
        ``arms`` of a load at a point).
    label : str
        Unique identifier stem for the parameters and elements it adds.
    init : dict
        Initial values of the parameters by key (set from the scoring regression).
    slot : int
        Slot of the superset it occupies (kinds with several slots per site).
    """

    kind: str
    sites: tuple
    aux: dict = field(default_factory=dict)
    label: str = ""
    init: dict = field(default_factory=dict)
    slot: int = 0

    @property
    def spec(self) -> EffectKind:
        """The kind's definition."""
        return KINDS[self.kind]

    @property
    def site(self) -> str:
        """The site as reported: the element name(s) joined by ',', the coordinate or the channel."""
        if self.spec.acts == "element":
            return ",".join(self.sites)
        return self.sites[0]

    def fixed_keys(self) -> list[str]:
        """Keys of the settings that the refit keeps fixed."""
        return [s.key for s in self.spec.params if not s.fitted]

    def param_names(self) -> dict[str, str]:
        """Model parameter name of every parameter key (the kind's extra ones included)."""
        names = {s.key: f"{self.label}_{s.key}" for s in self.spec.params}
        names.update(self.spec.extra_param_names(self))
        return names

    def report_params(self, values: dict[str, float]) -> dict[str, float]:
        """Parameters in the design vocabulary from fitted values by key."""
        return self.spec.report_params(self, values)


def _default(c: Candidate, key: str) -> float:
    if key.startswith("arm_"):
        return float(c.aux.get("arms", {}).get(key[4:], 0.0))
    return float(c.aux.get(key, 0.0))


def place(b, c: Candidate, values: dict[str, float], free: bool, fixed: tuple = ()) -> None:
    """Place candidate ``c`` with parameter ``values`` (by key) through builder ``b`` (see :mod:`._place`).

    The one placing code of a single effect: :func:`attach` runs it on a ``Model`` object and
    :func:`source_lines` on model-file source.  Element kinds add an element ``<label>`` (or
    ``<label>_<element>`` per element of a shared effect) on the element's deflection, with the
    kind's internal states (:attr:`EffectKind.states`) ``<label>_s<i>``; coordinate kinds a load
    ``<label>`` along the site (plus lever arms), with their extra coordinates ``<label>_z<i>``;
    output kinds a term added to the channel; input kinds the input's delay.
    """
    kind = c.spec
    var: dict = {}
    for key, pname in c.param_names().items():
        val = values.get(key, _default(c, key))
        var[key] = b.num(val) if key in fixed else b.par(pname, val, free)
    if kind.acts == "element":
        for el in c.sites:
            ename = f"{c.label}_{el}" if len(c.sites) > 1 else c.label
            s = ()
            if kind.states:
                s = b.element_states([f"{ename}_s{i}" for i in range(kind.states)], el,
                                     lambda at: kind.state_laws(var, c.aux, at))
            b.element(ename, el, lambda at: kind.law(var, c.aux, at), s)
        return
    if kind.acts == "output":
        b.output(c.sites[0], lambda at: kind.law(var, c.aux, at))
        return
    if kind.acts == "input":
        b.delay(c.sites[0], kind.law(var, c.aux, None))
        return
    x, xd = b.q(c.sites[0])
    along = x
    for k in c.aux.get("arms", {}):
        along = along + var["arm_" + k] * b.q(k)[0]
    law = coordinate_law(b, kind, var, c.aux, c.sites[0], c.label)
    b.load(c.label, along, law)


def coordinate_law(b, kind: EffectKind, var: dict, aux: dict, site: str, stem: str):
    """A coordinate kind's load on ``site``, its extra coordinates (``<stem>_z<i>``) and their loads placed first."""
    x, xd = b.q(site)
    z, zd = b.coord_states([f"{stem}_z{i}" for i in range(kind.states)]) if kind.states else ((), ())
    at = At(x=x, xd=xd, z=z, zd=zd, t=b.t)
    for i, sl in enumerate(kind.state_laws(var, aux, at) if kind.states else ()):
        b.load(f"{stem}_z{i}_load", z[i], sl)
    return kind.law(var, aux, at)


def attach(model, c: Candidate, values: dict[str, float], free: bool = False) -> None:
    """Add candidate ``c`` to the :class:`~lagrange_gen.definition.model.Model` object ``model``, ``values`` (by key) as defaults.

    As components attach: parameters, elements, loads, coordinates and output terms are declared
    on the object (:class:`~._place.ObjectBuilder`); nothing is written or executed.
    """
    place(ObjectBuilder(model), c, values, free)


def source_lines(c: Candidate, values: dict[str, float], free: bool, fixed: tuple = ()) -> list[str]:
    """Model-file lines adding candidate ``c`` with parameter ``values`` (by key) as defaults.

    The same placement as :func:`attach`, written as source (:class:`~._place.SourceBuilder`);
    the lines rely on :data:`PREAMBLE`.

    Parameters
    ----------
    c : Candidate
        The effect and its site.
    values : dict
        Parameter values by key; missing amplitude keys default to 0.
    free : bool
        Declare the new parameters ``free=True``.
    fixed : tuple of str
        Keys written as numbers instead of parameters.
    """
    b = SourceBuilder()
    place(b, c, values, free, fixed)
    return b.lines


def unique_label(stem: str, taken: set) -> str:
    """``stem`` or ``stem_2``, ``stem_3``... not in ``taken`` (names and prefixes in use)."""
    lab = stem
    i = 2
    while any(t == lab or t.startswith(lab + "_") for t in taken):
        lab = f"{stem}_{i}"
        i += 1
    taken.add(lab)
    return lab


def loop_law(a, s, d, aux: dict):
    r"""The force of a hysteretic element kind of amplitude ``a`` and internal state ``s`` on deflection ``d``.

    ``a (s - d)`` (the loop carved out of the element's stiffness ``k``: the element carries
    ``(k - a) d + a s``, stuck stiffness ``k``, slipping ``k - a``) at an element whose stiffness is
    its own free parameter, where the refit starts with ``k + a`` (:func:`parallel_start`); ``a s``
    (the loop in parallel with the declared spring: stuck ``k + a``, slipping ``k``) where
    ``aux["parallel"]`` is set: at an element whose stiffness the fit cannot raise for it alone (a
    parameter shared with other elements, as the two secondary suspensions of a half car share
    ``ks``, or a fixed one), where the carved-out form could only soften the element
    (:attr:`Superset.parallel <lagrange_gen.identify.effects.superset.Superset.parallel>`).
    """
    return a * s if aux.get("parallel") else a * (s - d)


def parallel_start(cand: Candidate, setup: Any, values: dict, amplitude: str) -> list[dict]:
    """The start of a hysteretic element kind whose force ``a (s - d)`` keeps the element's stiffness ``k``
    as the initial one: ``k + a`` for the element's stiffness (a single free parameter), i.e. the loop
    added in parallel to the current fit's spring rather than carved out of it.

    The current fit's ``k`` is the best linear stiffness: a softening or slipping loop left it near
    the post-yield (secant) stiffness, a stiffening one above the initial stiffness; the refit is
    started from both (``values``: the current fit's, by model parameter name).  None at an element
    whose loop acts in parallel already (``cand.aux["parallel"]``, :func:`loop_law`): its stiffness
    is shared or fixed, and raising a shared one would stiffen the other elements too.
    """
    if cand.aux.get("parallel"):
        return []
    a = float(cand.init.get(amplitude, 0.0))
    out = []
    for el in cand.sites:
        k = setup.model.elements[el].stiffness if el in setup.model.elements else None
        name = getattr(k, "name", None)
        if name in values and name in setup.free and a > 0:
            out.append({name: float(values[name]) + a})
    return out[:1]


def loop_within_friction(cand: "Candidate", values: dict, others: list) -> str:
    """Why the hysteresis loop ``cand`` (fitted ``values``) re-describes a friction at its element ('' if not).

    A loop whose state saturates, ``F_h = a (s - d)`` with ``|a s| -> F_loop``, is a friction with
    a pre-sliding stiffness ``a``: the Bouc-Wen law at exponent 1 with ``beta_delta = 0`` is Dahl's
    friction model, a Jenkins element a spring in series with a Coulomb slider.  At an element that
    already carries a friction (``others``: ``[(candidate, values)]`` of the effects already in the
    model) of kinetic level ``F_c >= F_loop``, the loop adds a pre-sliding transition of at most
    half the combined level to that friction's reversals: the shape of the friction law, which the
    smoothing of a friction kind also describes, not a restoring force with memory of its own.
    """
    f_loop = cand.spec.loop_force(cand, values)
    if not f_loop > 0:
        return ""
    for c, vals in others:
        if set(c.sites) & set(cand.sites):
            f_c = c.spec.friction_level(c, vals)
            if f_c > 0 and f_loop <= f_c:
                return (f"its loop force {f_loop:.4g} N is within the {c.kind} of {f_c:.4g} N already at "
                        f"{c.site}: a saturating loop is a friction with a pre-sliding stiffness (Dahl's model), "
                        f"so it re-describes that friction's shape, not a restoring force with memory")
    return ""
