"""The FMI 2.0 variables of an EOM and its ``modelDescription.xml``.

The state of the FMU is the state of the compiled module, ``x = [q, q'_f]`` (all coordinates,
half DOF included, then the rates of the coordinates with inertia), with ``x' = [q', q''_f]`` from

    M(q) q'' = f(q, q', u, u', u'', t),   A(q) q'_h = b(q, q'_f, u, t)   (half DOF).

Value references, in this order: the parameters (``causality="parameter"``, tunable, SI unit and
description from the model file), the inputs ``u`` (continuous real), the companion inputs
``u_dot`` then ``u_ddot`` of the inputs whose rates the equations read, the states (named as the
module's ``STATE_NAMES``: ``q`` and ``q_dot``), their derivatives ``der(...)``, and the outputs
under the model file's names.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

from lagrange_gen.common.errors import ModelError

__all__ = ["Variable", "FmuInterface", "interface", "model_description", "NAME_RE", "KINDS"]

#: Names the FMU accepts for parameters, inputs, states and outputs (C-identifier-like, so that
#: every importer, including those that map names to Modelica or Simulink identifiers, takes them).
NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
#: The kinds of variables, as numbered in the C wrapper (``templates/fmu_wrapper.c.j2``).
KINDS = ("parameter", "input", "input_dot", "input_ddot", "state", "derivative", "output")
#: The prefixes of the internal mode parameters of switching relations and DryFriction contacts.
MODE_PREFIXES = ("lg_mode_", "lg_stick_")
_BASE = {"mass": "kg", "length": "m", "time": "s", "current": "A", "temperature": "K",
         "amount_of_substance": "mol", "luminous_intensity": "cd"}


@dataclass(frozen=True)
class Variable:
    """One ScalarVariable: its name, kind (index into :data:`KINDS`), index among its kind and XML attributes."""

    name: str
    kind: int
    index: int
    description: str = ""
    start: float | None = None
    unit: str | None = None
    derivative_of: int | None = None  # 1-based index of the state (derivatives only)


@dataclass(frozen=True)
class FmuInterface:
    """The variables of the FMU and what the XML needs besides them."""

    name: str
    identifier: str
    description: str
    variables: tuple
    units: dict  # unit name -> {base unit: exponent}
    nx: int
    rates: tuple  # (input name, order) of the companion inputs
    nev: int = 0  # event indicators: the event functions of the switching relations

    def of_kind(self, kind: str) -> list[tuple[int, Variable]]:
        """``(1-based index, variable)`` of every variable of ``kind``."""
        k = KINDS.index(kind)
        return [(i + 1, v) for i, v in enumerate(self.variables) if v.kind == k]


def _si_unit(unit: str | None, where: str) -> tuple[str | None, dict]:
    """The SI unit (name and base-unit exponents) of a parameter declared with ``unit``."""
    if not unit:
        return None, {}
    from lagrange_gen.definition.units import dimension

    dims = dimension(unit)
    exps = {}
    for d, e in dims.items():
        if d not in _BASE:
            raise ModelError(f"{where}: the unit {unit!r} has the dimension {d!r}, which FMI's base units cannot express")
        if e != int(e):
            raise ModelError(f"{where}: the unit {unit!r} has a fractional exponent, which FMI's base units cannot express")
        exps[_BASE[d]] = int(e)
    if not exps:
        return "1", {}
    name = ".".join(f"{b}{'' if e == 1 else e}" for b, e in sorted(exps.items(), key=lambda kv: (-kv[1] > 0, kv[0])))
    return name, exps


def needed_rates(eom) -> dict[str, int]:
    """``{input name: highest rate the equations read}`` (1: ``u'``, 2: ``u''``) for the inputs whose rates appear."""
    syms = set()
    rows = getattr(eom, "constraints", None)
    for m in (eom.mass, eom.forcing) + ((rows.G, rows.gamma) if rows is not None else ()):
        syms |= m.free_symbols
    for e in eom.outputs.values():
        syms |= getattr(e, "free_symbols", set())
    out = {}
    for f in eom.inputs:
        name = f.func.__name__
        if eom.table.wdd[f] in syms:
            out[name] = 2
        elif eom.table.wd[f] in syms:
            out[name] = 1
    return out


def interface(eom, state_names: tuple, defaults: tuple, nev: int = 0) -> FmuInterface:
    """The FMU variables of ``eom`` (state named as the compiled module's ``state_names``).

    Raises
    ------
    ModelError
        A name FMI importers cannot take (see :data:`NAME_RE`), two variables under one name, or a
        parameter unit outside FMI's base units.
    """
    info = getattr(eom, "parameter_info", None) or {}
    rates = needed_rates(eom)
    vs: list[Variable] = []
    units: dict = {}
    for i, p in enumerate(eom.params):
        if p.name.startswith(MODE_PREFIXES):  # the switching relations' modes: internal, kept 0 (free)
            continue
        pi = info.get(p.name)
        declared = getattr(pi, "unit", None)
        desc = getattr(pi, "description", "") or ""
        try:
            unit, exps = _si_unit(declared, f"parameter {p.name!r}")
        except ModelError:  # a fractional power (N/m**1.5): no FMI unit; the SI unit named in the description
            unit, exps = None, {}
            desc = f"{desc} (SI value of {declared}; FMI base units have integer exponents)".strip()
        if unit:
            units[unit] = exps
        vs.append(Variable(p.name, 0, i, desc, float(defaults[i]), unit))
    inputs = [u.func.__name__ for u in eom.inputs]
    for i, u in enumerate(inputs):
        vs.append(Variable(u, 1, i, f"input {u}", 0.0))
    comp = []
    for order, suffix in ((1, "_dot"), (2, "_ddot")):
        for i, u in enumerate(inputs):
            if rates.get(u, 0) >= order:
                vs.append(Variable(u + suffix, 1 + order, i, f"{'first' if order == 1 else 'second'} time derivative "
                                   f"of input {u} (the equations read it)", 0.0))
                comp.append((u, order))
    n = len(eom.q)
    for i, s in enumerate(state_names):
        vs.append(Variable(s, 4, i, "coordinate" if i < n else f"rate of coordinate {s[:-4]}", 0.0))
    first = len(vs) - len(state_names)
    for i, s in enumerate(state_names):
        vs.append(Variable(f"der({s})", 5, i, f"time derivative of {s}", None, None, first + i + 1))
    for i, o in enumerate(eom.outputs):
        vs.append(Variable(o, 6, i, f"output {o}"))
    seen: dict = {}
    for v in vs:
        base = v.name[4:-1] if v.kind == 5 else v.name
        if not NAME_RE.match(base):
            raise ModelError(f"{KINDS[v.kind]} name {base!r} is not a valid FMI variable name for this export "
                             f"(letters, digits and '_', not starting with a digit): rename it in the model file")
        if v.name in seen:
            raise ModelError(f"the FMU would have two variables named {v.name!r} ({seen[v.name]} and {KINDS[v.kind]}); "
                             f"rename one in the model file")
        seen[v.name] = KINDS[v.kind]
    ident = eom.name if NAME_RE.match(eom.name) else None
    if ident is None:
        raise ModelError(f"model name {eom.name!r} is not a valid FMI model identifier (a C name): rename the model")
    doc = getattr(getattr(eom, "model", None), "description", "") or f"lagrange_gen model {eom.name}"
    return FmuInterface(eom.name, ident, doc, tuple(vs), units, len(state_names), tuple(comp), nev)


def model_description(fi: FmuInterface, guid: str, version: str, generated: str, sources: tuple) -> str:
    """The text of ``modelDescription.xml`` (FMI 2.0, model exchange and co-simulation)."""
    q = quoteattr
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<fmiModelDescription fmiVersion="2.0" modelName={q(fi.name)} guid={q(guid)} '
             f'description={q(fi.description)} generationTool={q("lagrange_gen " + version)} '
             f'generationDateAndTime={q(generated)} variableNamingConvention="flat" numberOfEventIndicators="{fi.nev}">',
             f'  <ModelExchange modelIdentifier={q(fi.identifier)} canNotUseMemoryManagementFunctions="true"'
             ' canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false">',
             '    <SourceFiles>', *(f'      <File name="{f}"/>' for f in sources), '    </SourceFiles>',
             '  </ModelExchange>',
             f'  <CoSimulation modelIdentifier={q(fi.identifier)} canHandleVariableCommunicationStepSize="true"'
             ' canInterpolateInputs="true" maxOutputDerivativeOrder="0" canNotUseMemoryManagementFunctions="true"'
             ' canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false">',
             '    <SourceFiles>', *(f'      <File name="{f}"/>' for f in sources), '    </SourceFiles>',
             '  </CoSimulation>']
    if fi.units:
        lines.append('  <UnitDefinitions>')
        for name, exps in fi.units.items():
            attrs = " ".join(f'{b}="{e}"' for b, e in exps.items())
            lines.append(f'    <Unit name={q(name)}><BaseUnit {attrs}/></Unit>')
        lines.append('  </UnitDefinitions>')
    lines.append('  <DefaultExperiment startTime="0.0" stopTime="10.0" tolerance="1e-06"/>')
    lines.append('  <ModelVariables>')
    for i, v in enumerate(fi.variables):
        kind = KINDS[v.kind]
        if kind == "parameter":
            head = 'causality="parameter" variability="tunable"'
        elif kind.startswith("input"):
            head = 'causality="input" variability="continuous"'
        elif kind == "state":
            head = 'causality="local" variability="continuous" initial="exact"'
        elif kind == "derivative":
            head = 'causality="local" variability="continuous" initial="calculated"'
        else:
            head = 'causality="output" variability="continuous" initial="calculated"'
        real = ["<Real"]
        if v.unit:
            real.append(f"unit={q(v.unit)}")
        if v.derivative_of is not None:
            real.append(f'derivative="{v.derivative_of}"')
        if v.start is not None:
            real.append(f'start="{v.start!r}"')
        desc = f" description={q(v.description)}" if v.description else ""
        lines.append(f'    <!-- {i + 1} --><ScalarVariable name={q(v.name)} valueReference="{i}"{desc} {head}>'
                     f'{" ".join(real)}/></ScalarVariable>')
    lines.append('  </ModelVariables>')
    lines.append('  <ModelStructure>')
    outs, ders = fi.of_kind("output"), fi.of_kind("derivative")
    if outs:
        lines += ['    <Outputs>', *(f'      <Unknown index="{i}"/>' for i, _ in outs), '    </Outputs>']
    lines += ['    <Derivatives>', *(f'      <Unknown index="{i}"/>' for i, _ in ders), '    </Derivatives>']
    lines += ['    <InitialUnknowns>', *(f'      <Unknown index="{i}"/>' for i, _ in sorted(outs + ders)),
              '    </InitialUnknowns>']
    lines += ['  </ModelStructure>', '</fmiModelDescription>', '']
    return "\n".join(lines)

