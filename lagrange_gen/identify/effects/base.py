"""What an effect kind is, the registry of kinds, and the model-file source of a placed effect.

An :class:`EffectKind` says where it acts (``acts``: an element's deflection, a load on a
coordinate, or an output channel), which parameters it has (:class:`ParamSpec`), how its
force (or, on an output, its additive term) reads as model-file source (:meth:`EffectKind.law`),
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

__all__ = ["ParamSpec", "EffectKind", "Candidate", "SiteStats", "KINDS", "register", "source_lines",
           "unique_label", "PREAMBLE", "ACTS", "fmt", "state_source"]

#: lines that every block of appended effect source relies on
PREAMBLE = ["import sympy as _lg_sp", "_lg_q = {_c.func.__name__: _c for _c in model.q}"]

#: where a kind can act: an element's deflection, a load on a coordinate, an output channel, an input
#: channel (its timing: the simulator reads the kind's parameter, see :attr:`EffectKind.acts`)
ACTS = ("element", "coordinate", "output", "input")

#: every registered kind by name, in registration order (see :func:`register`)
KINDS: dict[str, "EffectKind"] = {}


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
    with :func:`register`.  ``law(p, aux)`` returns Python source in the names ``d`` and ``v``
    (element kinds: deflection and rate; the force acts to reduce ``d``), ``model.t``
    (coordinate kinds: the load) or none (output kinds: a term added to the channel), with
    ``p`` mapping parameter keys to variable names.  Element laws may also use ``_lg_el``, the
    declared element they act on (its ``stiffness`` and ``damping`` expressions), and output
    laws ``y``, the channel's declared expression (a term proportional to it is a gain error).
    Input kinds (``acts = "input"``) act on an input channel's timing: they have one parameter,
    which the simulator reads as the channel's delay (:class:`~lagrange_gen.identify.sim.Simulator`
    ``delays``); ``law`` returns that parameter's variable.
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
    #: coordinate kinds: extra coordinates the kind adds at its site (e.g. a flexible mode's mass).
    #: Each extra coordinate ``z[i]`` gets the kinetic energy ``z[i]'**2/2`` (unit mass) and the load
    #: :meth:`state_laws` ``[i]`` along it; :meth:`law` (the load on the site) and the state laws may
    #: use ``x`` (the site coordinate) and ``z`` (the tuple of extra coordinates)
    states: int = 0

    # ------------------------------------------------------------------ source
    def law(self, p: dict, aux: dict) -> str:
        """Source of the force (or output term) in the parameter variables ``p``."""
        raise NotImplementedError

    def state_laws(self, p: dict, aux: dict) -> list[str]:
        """Source of the load along each extra coordinate (see :attr:`states`), in ``x``, ``z`` and ``p``."""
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

    def implausible(self, ctx: Any) -> str:
        """Why the fitted effect is not physically plausible ('' when it is); see ``search.RefitContext``."""
        return ""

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
    k = cls()
    if not k.name or not k.short or k.acts not in ACTS or not k.params:
        raise TypeError(f"effect kind {cls.__name__}: name, short, acts (one of {ACTS}) and params are required")
    if k.name in KINDS:
        raise TypeError(f"effect kind {k.name!r} registered twice")
    if any(o.short == k.short for o in KINDS.values()):
        raise TypeError(f"effect kind {k.name!r}: short name {k.short!r} is taken")
    KINDS[k.name] = k
    return cls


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


def source_lines(c: Candidate, values: dict[str, float], free: bool, fixed: tuple = ()) -> list[str]:
    """Model-file lines adding candidate ``c`` with parameter ``values`` (by key) as defaults.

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
    kind = c.spec
    lines: list[str] = []
    var: dict[str, str] = {}
    for key, pname in c.param_names().items():
        val = values.get(key, _default(c, key))
        if key in fixed:
            var[key] = fmt(val)
            continue
        v = f"_lg_{pname}"
        lines.append(f"{v} = model.parameter({pname!r}, {fmt(val)}, free={bool(free)})")
        var[key] = v
    if kind.acts == "element":
        law = kind.law(var, c.aux)
        binds = ", ".join(f"{v}={v}" for v in var.values() if v.startswith("_lg_"))
        for el in c.sites:
            ename = f"{c.label}_{el}" if len(c.sites) > 1 else c.label
            lines.append(f"model.element({ename!r}, deflection=model.elements[{el!r}].deflection, "
                         f"force=lambda d, v, _lg_el=model.elements[{el!r}]{', ' + binds if binds else ''}: {law})")
        return lines
    if kind.acts == "output":
        return lines + [output_line(c.sites[0], kind.law(var, c.aux))]
    if kind.acts == "input":
        return lines + [f"model.input_delays = {{**getattr(model, 'input_delays', {{}}), {c.sites[0]!r}: "
                        f"{kind.law(var, c.aux)}}}  # the model sees {c.sites[0]}(t - delay): shift that input "
                        f"column by the delay to simulate it"]
    along = f"_lg_q[{c.sites[0]!r}]"
    for k in c.aux.get("arms", {}):
        along += f" + {var['arm_' + k]}*_lg_q[{k!r}]"
    pre, law = state_source(kind, var, c.aux, c.sites[0], c.label)
    lines += pre
    lines.append(f"model.load({c.label!r}, along={along}, force={law})")
    return lines


def state_source(kind: EffectKind, var: dict, aux: dict, site: str, stem: str) -> tuple[list[str], str]:
    """Source declaring a coordinate kind's extra coordinates at ``site``, and its load on the site.

    Returns ``(lines, load source)``: without :attr:`EffectKind.states` no lines and the plain law;
    otherwise coordinates ``<stem>_z<i>`` with unit-mass kinetic energy and their loads (``<stem>_z<i>_load``), and the law
    evaluated with ``x`` = the site coordinate and ``z`` = the extra coordinates.
    """
    law = kind.law(var, aux)
    if not kind.states:
        return [], law
    names = [f"{stem}_z{i}" for i in range(kind.states)]
    zt = f"_lg_z_{stem}"
    lines = [f"{zt} = tuple(model.coordinate(_n) for _n in {names!r})",
             f"model.kinetic_energy = model.kinetic_energy + sum(_z.diff(model.t)**2 for _z in {zt})/2"]
    for n, sl in zip(names, kind.state_laws(var, aux)):
        lines.append(f"model.load({n + '_load'!r}, along={zt}[{names.index(n)}], "
                     f"force=(lambda x, z: {sl})(_lg_q[{site!r}], {zt}))")
    return lines, f"(lambda x, z: {law})(_lg_q[{site!r}], {zt})"


def output_line(channel: str, term: str) -> str:
    """Source adding ``term`` (in ``y``, the channel's declared expression) to output ``channel``."""
    return f"model.outputs[{channel!r}] = (lambda y: y + {term})(model.outputs[{channel!r}])"


def unique_label(stem: str, taken: set) -> str:
    """``stem`` or ``stem_2``, ``stem_3``... not in ``taken`` (names and prefixes in use)."""
    lab = stem
    i = 2
    while any(t == lab or t.startswith(lab + "_") for t in taken):
        lab = f"{stem}_{i}"
        i += 1
    taken.add(lab)
    return lab
