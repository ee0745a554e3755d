"""Test helper for tests/fuzz/test_random_models_and_records.py: random small models and random corruptions of a CSV record.

Part 1: :func:`model_specs` is a hypothesis strategy of :class:`ModelSpec`,
a plain description of a small lumped-parameter model (1-4 coordinates with positive masses, cart
or fixed pendulums, linear and nonlinear elements, an optional input, load, constraint, Rayleigh
dissipation and half DOF).  :func:`build_model` turns a spec into a :class:`lagrange_gen.Model`
through the public model-file API only, and :func:`energy_function` gives the total mechanical
energy of a conservative spec as a numpy function of the reference state vector.

Part 2: :class:`Table` is a CSV record held as cells (text), :func:`serialise` writes it with a
separator, a BOM, CRLF and blank lines, and :func:`expectation` says what a correct reader must
return for a table, or that it must refuse it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy as sp
from hypothesis import strategies as st

import lagrange_gen as lg

__all__ = [
    "ElementSpec", "ModelSpec", "model_specs", "random_spec", "build_model", "energy_function",
    "Table", "serialise", "expectation", "ERROR",
]

LAWS = ("cubic", "friction", "quadratic", "sine", "mixed")
"""Nonlinear force laws F(d, v): k3 d^3, F0 tanh(v/eps), c2 v|v|, k sin(d), k d^2 v."""

CONSERVATIVE_LAWS = ("cubic", "sine")


# ====================================================================== models
@dataclass(frozen=True)
class ElementSpec:
    """One element: deflection ``sum(coef * q_i) (- w)`` or ``l sin(q_i) - q_j``, and its force terms."""

    terms: tuple            # ((coordinate index, coefficient), ...)
    sine: bool              # deflection = coef0 * sin(q_i0) - q_i1 (if any) instead of the linear sum
    base: bool              # subtract the input w from the deflection
    stiffness: float | None
    damping: float | None
    law: str | None
    law_coef: float


@dataclass(frozen=True)
class ModelSpec:
    """A small random model (see :func:`build_model`)."""

    coords: tuple           # ("mass", m) | ("pendulum", m, l, parent index or None)
    elements: tuple         # ElementSpec, ...
    with_input: bool
    load: tuple | None      # (coordinate index, amplitude): force amplitude * w along q_i
    constraint: tuple | None  # (mass, kind, i, j, a, k): q_c = ... ; element q_c - q_k of stiffness k
    half: tuple | None      # (i, kh, ch, k3, base): massless q_h, spring q_i - q_h, damper on q_h (- w)
    dissipation: tuple | None  # (i, c): D = c q_i'^2 / 2
    gravity: float = 9.81

    @property
    def conservative(self) -> bool:
        """True when energy is conserved: no damping, friction, dissipation, load, input or half DOF."""
        return (not self.with_input and self.load is None and self.half is None and self.dissipation is None
                and all(e.damping is None and e.law in (None, *CONSERVATIVE_LAWS) for e in self.elements))


def _positive(lo: float, hi: float):
    return st.floats(min_value=lo, max_value=hi, allow_nan=False, allow_infinity=False)


@st.composite
def _coords(draw, n: int):
    out = []
    for i in range(n):
        translational = [j for j, c in enumerate(out) if c[0] == "mass"]
        kind = draw(st.sampled_from(["mass", "mass", "pendulum"]))
        if kind == "mass":
            out.append(("mass", draw(_positive(0.5, 5.0))))
        else:
            parent = draw(st.sampled_from([None] + translational))
            out.append(("pendulum", draw(_positive(0.2, 3.0)), draw(_positive(0.3, 1.5)), parent))
    return tuple(out)


@st.composite
def _element(draw, n: int, with_input: bool, conservative: bool):
    idx = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=2, unique=True))
    coefs = [draw(st.sampled_from([1.0, -1.0, 0.5, 2.0])) for _ in idx]
    sine = draw(st.booleans()) and draw(st.booleans())
    base = with_input and draw(st.booleans())
    laws = CONSERVATIVE_LAWS if conservative else LAWS
    law = draw(st.one_of(st.none(), st.sampled_from(laws)))
    stiff = draw(st.one_of(st.none(), _positive(10.0, 800.0)))
    damp = None if conservative else draw(st.one_of(st.none(), _positive(0.1, 20.0)))
    if stiff is None and damp is None and law is None:
        stiff = draw(_positive(10.0, 800.0))
    return ElementSpec(tuple(zip(idx, coefs)), sine, base, stiff, damp, law, draw(_positive(0.5, 50.0)))


@st.composite
def model_specs(draw, max_coords: int = 4, conservative: bool | None = None, rich: bool = False):
    """Strategy of :class:`ModelSpec`.

    ``conservative=True`` draws only energy-conserving models; ``rich=True`` at least two
    coordinates and two elements and, unless conservative, an input (for the few compiled examples).
    """
    cons = draw(st.booleans()) if conservative is None else conservative
    n = draw(st.integers(2 if rich else 1, max_coords))
    coords = draw(_coords(n))
    with_input = not cons and (rich or draw(st.booleans()))
    elements = tuple(draw(st.lists(_element(n, with_input, cons), min_size=2 if rich else 0, max_size=4)))
    load = (draw(st.integers(0, n - 1)), draw(_positive(0.5, 20.0))) if with_input and draw(st.booleans()) else None
    constraint = None
    if n >= 2 and draw(st.booleans()):
        i, j = draw(st.lists(st.integers(0, n - 1), min_size=2, max_size=2, unique=True))
        constraint = (draw(_positive(0.2, 3.0)), draw(st.sampled_from(["mean", "lever", "sine"])), i, j,
                      draw(_positive(0.2, 1.5)), draw(st.integers(0, n - 1)), draw(_positive(10.0, 500.0)))
    half = None
    if not cons and draw(st.booleans()):
        half = (draw(st.integers(0, n - 1)), draw(_positive(50.0, 1000.0)), draw(_positive(1.0, 30.0)),
                draw(st.one_of(st.none(), _positive(10.0, 1000.0))), with_input and draw(st.booleans()))
    dissipation = None if cons or not draw(st.booleans()) else (draw(st.integers(0, n - 1)), draw(_positive(0.1, 5.0)))
    return ModelSpec(coords, elements, with_input, load, constraint, half, dissipation, draw(_positive(1.0, 10.0)))


def random_spec(rng: np.random.Generator, n: int = 2, pendulums: int = 0, cart: bool = False,
                laws: tuple = (), with_input: bool = False, load: bool = False, constraint: str | None = None,
                half: bool = False, half_base: bool = False, dissipation: bool = False) -> ModelSpec:
    """A :class:`ModelSpec` with the structure asked for and random values (seeded, for the compiled test).

    ``n`` coordinates, the last ``pendulums`` of them pendulums (hung from coordinate 0, a mass, if
    ``cart``); one element per entry of ``laws`` (a law name, or None for a linear spring-damper)
    plus one linear spring per mass; ``constraint`` is "mean", "lever", "sine" or None.
    """
    def u(lo, hi):
        return float(rng.uniform(lo, hi))

    coords = []
    for i in range(n):
        if i >= n - pendulums:
            coords.append(("pendulum", u(0.2, 3.0), u(0.3, 1.5), 0 if cart and i > 0 else None))
        else:
            coords.append(("mass", u(0.5, 5.0)))
    elements = []
    for i, c in enumerate(coords):
        if c[0] == "mass":
            elements.append(ElementSpec(((i, 1.0),), False, with_input and i == 0, u(10, 800), u(0.1, 20), None, 1.0))
    for law in laws:
        idx = [int(j) for j in rng.choice(n, size=min(n, int(rng.integers(1, 3))), replace=False)]
        terms = tuple((j, float(rng.choice([1.0, -1.0, 0.5, 2.0]))) for j in idx)
        elements.append(ElementSpec(terms, bool(rng.random() < 0.3), with_input and bool(rng.random() < 0.5),
                                    u(10, 800) if rng.random() < 0.5 else None,
                                    u(0.1, 20) if rng.random() < 0.5 or law is None else None, law, u(0.5, 50)))
    cons = None
    if constraint is not None:
        i, j = (int(v) for v in rng.choice(n, size=2, replace=False))
        cons = (u(0.2, 3.0), constraint, i, j, u(0.2, 1.5), int(rng.integers(0, n)), u(10, 500))
    return ModelSpec(
        tuple(coords), tuple(elements), with_input,
        (int(rng.integers(0, n)), u(0.5, 20)) if load else None, cons,
        (int(rng.integers(0, n)), u(50, 1000), u(1, 30), u(10, 1000) if rng.random() < 0.5 else None, half_base)
        if half else None,
        (int(rng.integers(0, n)), u(0.1, 5)) if dissipation else None, u(1.0, 10.0))


def _law(kind: str, a):
    if kind == "cubic":
        return lambda d, v: a * d ** 3
    if kind == "friction":
        return lambda d, v: a * sp.tanh(v / sp.Rational(1, 20))
    if kind == "quadratic":
        return lambda d, v: a * v * sp.Abs(v)
    if kind == "sine":
        return lambda d, v: a * sp.sin(d)
    if kind == "mixed":
        return lambda d, v: a * d ** 2 * v
    raise ValueError(kind)


def build_model(spec: ModelSpec, name: str = "fz", model: lg.Model | None = None,
                prefix: str = "") -> tuple[lg.Model, dict]:
    """The :class:`lagrange_gen.Model` of ``spec`` and its parts for the energy check.

    With ``model`` given, the spec is added to it as one more (uncoupled) subsystem, every name
    prefixed by ``prefix``: several random models then share one compiled module.

    Returns
    -------
    model : Model
    parts : dict
        ``{"q": declared coordinates, "T": kinetic, "V": potential incl. element springs and laws}``
        in the user's dynamicsymbols (before constraints are substituted).
    """
    m = lg.Model(name) if model is None else model
    t = m.t
    counter = iter(range(1000))
    pre = prefix

    def par(value: float):
        return m.parameter(f"{pre}p{next(counter)}", float(value))

    n = len(spec.coords)
    q = list(m.coordinates([f"{pre}q{i}" for i in range(n)]))
    w = m.input(f"{pre}w") if spec.with_input else sp.S.Zero
    g = par(spec.gravity)
    T = sp.S.Zero
    V = sp.S.Zero
    for i, c in enumerate(spec.coords):
        if c[0] == "mass":
            T += par(c[1]) * q[i].diff(t) ** 2 / 2
        else:
            mass, length = par(c[1]), par(c[2])
            x0 = q[c[3]] if c[3] is not None else sp.S.Zero
            x, y = x0 + length * sp.sin(q[i]), -length * sp.cos(q[i])
            T += mass * (x.diff(t) ** 2 + y.diff(t) ** 2) / 2
            V += mass * g * y
    springs = sp.S.Zero
    if spec.constraint is not None:
        mc, kind, i, j, a, k_idx, kc = spec.constraint
        qc = m.coordinate(f"{pre}qc")
        a_s = par(a)
        expr = {"mean": (q[i] + q[j]) / 2, "lever": q[i] + a_s * q[j], "sine": q[i] + a_s * sp.sin(q[j])}[kind]
        m.constrain(qc, expr)
        T += par(mc) * qc.diff(t) ** 2 / 2
        kcs = par(kc)
        d = qc - q[k_idx]
        m.element(f"{pre}ec", deflection=d, stiffness=kcs)
        springs += kcs * d ** 2 / 2
    for e_i, e in enumerate(spec.elements):
        if e.sine:
            (i0, c0), *rest = e.terms
            d = par(abs(c0)) * sp.sin(q[i0]) - (q[rest[0][0]] if rest else 0)
        else:
            d = sum(cf * q[i] for i, cf in e.terms)
        if e.base:
            d = d - w
        k = par(e.stiffness) if e.stiffness is not None else None
        c = par(e.damping) if e.damping is not None else None
        law = _law(e.law, par(e.law_coef)) if e.law is not None else None
        m.element(f"{pre}e{e_i}", deflection=d, stiffness=k, damping=c, force=law)
        if k is not None:
            springs += k * d ** 2 / 2
        if law is not None:
            s = sp.Symbol("s", real=True)
            springs += sp.integrate(law(s, 0), (s, 0, d))
    if spec.load is not None:
        i, amp = spec.load
        m.load(f"{pre}drive", along=q[i], force=par(amp) * w)
    if spec.half is not None:
        i, kh, ch, k3, base = spec.half
        qh = m.coordinate(f"{pre}qh")
        m.element(f"{pre}h_spring", deflection=q[i] - qh, stiffness=par(kh))
        law = _law("cubic", par(k3)) if k3 is not None else None
        m.element(f"{pre}h_damper", deflection=qh - w if base else qh, damping=par(ch), force=law)
    if spec.dissipation is not None:
        i, c = spec.dissipation
        m.dissipation = m.dissipation + par(c) * q[i].diff(t) ** 2 / 2
    m.kinetic_energy = m.kinetic_energy + T
    if V != 0:
        m.potential_energy = m.potential_energy + V
    m.output(f"{pre}pos0", q[0])
    m.output(f"{pre}acc0", q[0].diff(t, 2))
    if spec.elements:
        m.output(f"{pre}f_e0", m.force_of(f"{pre}e0"))
    return m, {"q": m.q, "T": T, "V": V + springs}


def energy_function(model: lg.Model, parts: dict, eom):
    """``E(x)``: kinetic plus potential energy (springs and force laws included) at a reference state.

    The state is that of :class:`lagrange_gen.runtime.reference.ReferenceSystem`, ``x = [q, q']`` over the
    independent coordinates ``eom.q`` (no half DOF in a conservative model).
    """
    t = model.t
    E = parts["T"] + parts["V"]
    for dep, expr in model.constraints:
        E = E.subs({dep.diff(t): expr.diff(t)}).subs({dep: expr})
    qs = [sp.Symbol(f"_x{i}") for i in range(len(eom.q))]
    us = [sp.Symbol(f"_v{i}") for i in range(len(eom.q))]
    E = E.subs({c.diff(t): u for c, u in zip(eom.q, us)}).subs({c: s for c, s in zip(eom.q, qs)})
    E = E.subs(model.defaults)
    f = sp.lambdify([qs + us], E, modules="numpy")
    return lambda x: float(f(list(x)))


# ====================================================================== CSV tables
ERROR = "error"


@dataclass
class Table:
    """A CSV record as text cells: ``header`` and ``rows`` (the logical content of a file)."""

    header: list
    rows: list
    sep: str = ","
    bom: bool = False
    crlf: bool = False
    blank_at: list = field(default_factory=list)   # line positions (0 = before the header) of blank lines
    truncate_at: int | None = None                 # cut the last data line after this many characters
    raw: bytes | None = None                       # the whole file, when the corruption is below text level
    located: bool = False                          # the damage is in given lines (a refusal must name one)

    def copy(self) -> "Table":
        return Table(list(self.header), [list(r) for r in self.rows], self.sep, self.bom, self.crlf,
                     list(self.blank_at), self.truncate_at, self.raw, self.located)

    @classmethod
    def from_columns(cls, cols: dict) -> "Table":
        names = list(cols)
        arr = np.column_stack([np.asarray(cols[n], dtype=float) for n in names])
        return cls(names, [[repr(float(v)) for v in row] for row in arr])

    def effective_rows(self) -> list:
        """The data rows as a reader sees them after truncation (cells split on the separator)."""
        rows = [list(r) for r in self.rows]
        if self.truncate_at is not None and rows:
            line = self.sep.join(rows[-1])[: self.truncate_at]
            rows[-1] = line.split(self.sep)
        return rows


def serialise(tab: Table) -> bytes:
    """The bytes of the file ``tab`` describes."""
    if tab.raw is not None:
        return tab.raw
    lines = [tab.sep.join(tab.header)] + [tab.sep.join(r) for r in tab.rows]
    tail = ""
    if tab.truncate_at is not None:
        tail = lines.pop()[: tab.truncate_at]
    for k in sorted(tab.blank_at, reverse=True):
        lines.insert(min(k, len(lines)), "" if k % 2 else "  ")
    nl = "\r\n" if tab.crlf else "\n"
    text = nl.join(lines) + nl + tail
    return (("\ufeff" if tab.bom else "") + text).encode("utf-8")


def _number(cell: str) -> float | None:
    """The value of a cell as a careful reader takes it, or None when it is not a finite number."""
    s = cell.strip()
    if not s or "_" in s:
        return None
    try:
        v = float(s)
    except ValueError:
        return None
    return v if np.isfinite(v) else None


def expectation(tab: Table, inputs: list, outputs: list | None, min_rows: int):
    """What a correct reader returns for ``tab``: ``ERROR`` or ``{column: samples}``.

    ``outputs=None`` is the ``simulate --inputs`` view (only ``t`` and the inputs matter; trouble in
    another column may be refused or ignored, so those columns are left out of the answer).  With
    ``outputs`` a list, the ``fit`` view: ``t``, every input (an empty cell is no sample there; at
    least 2 samples) and at least one output, all finite and the measured channels not constant; the answer then also carries ``"__ignored__"``, the other
    columns.
    """
    if tab.raw is not None:
        return ERROR
    header = [h.strip() for h in tab.header]
    if len(set(header)) != len(header):
        return ERROR
    rows = tab.effective_rows()
    if any(len(r) != len(header) for r in rows) or len(rows) < min_rows:
        return ERROR
    need = ["t"] + list(inputs)
    if any(n not in header for n in need):
        return ERROR
    keep = need + ([h for h in header if h in outputs] if outputs is not None else [])
    if outputs is not None and len(keep) == len(need):
        return ERROR
    cols = {}
    for name in keep:
        j = header.index(name)
        vals = [_number(r[j]) for r in rows]
        if outputs is not None and name != "t":  # fit view, multi-rate: an empty cell is "no sample" (NaN)
            vals = [np.nan if v is None and not r[j].strip() else v for v, r in zip(vals, rows)]
        if any(v is None for v in vals):
            return ERROR
        cols[name] = np.array(vals, dtype=float)
        if name in inputs and outputs is not None and np.isfinite(cols[name]).sum() < 2:
            return ERROR  # an input needs 2 samples of its own to be reconstructed
    if np.any(np.diff(cols["t"]) <= 0):
        return ERROR
    if outputs is not None:
        with np.errstate(over="ignore"):  # a huge value's spread overflows to inf: still not constant
            spread = [np.nanstd(cols[n]) for n in keep[len(need):]]
        if any(not s > 0 for s in spread):  # constant, or no sample at all
            return ERROR
        cols["__ignored__"] = [h for h in header if h not in keep]
    return cols


# ====================================================================== bad values in model files
#: A model file with one slot: ``{site}`` lines are swapped for the drawn value (non-finite numbers, unit strings).
MODEL_FILE = '''"""Quarter car with one drawn value (fuzz)."""
import math
import numpy as np
import sympy as sp
from lagrange_gen import Model, components
model = Model("fz_values")
t = model.t
ms = model.parameter("ms", {P})
mu = model.parameter("mu", 40.0)
ks = model.parameter("ks", 16.0, unit={U})
cs = model.parameter("cs", 1.0, unit="kN*s/m", bounds=({B}, 10))
kt = model.parameter("kt", 160.0, unit="kN/m")
zs, zu = model.coordinates("z_s z_u")
w = model.inputs("w")
model.kinetic_energy = (ms * zs.diff(t)**2 + {T} * mu * zu.diff(t)**2) / 2
model.element("susp", deflection=zs - zu, stiffness=ks * {E}, damping=cs)
model.element("tyre", deflection=zu - w, stiffness=kt)
model.element("flange", deflection=zs, force=components.FlangeContact(k=({C}, {CU}), clearance=0.008))
model.load("push", along=zs, force={L} * w)
model.quadratic_potential([[{Q}, 0], [0, 0]], [zs, zu], factor=1)
model.output("acc_body", {O} * zs.diff(t, 2))
'''

#: The slots' values that give the plain quarter car.
MODEL_DEFAULTS = {"P": "250.0", "U": '"kN/m"', "B": "0.1", "T": "1", "E": "1", "C": "50.0", "CU": '"MN/m"',
                  "L": "1.0", "Q": "1000.0", "O": "1"}

#: Python expressions of non-finite numbers a model file may compute.
NONFINITE = ('float("nan")', 'float("inf")', '-float("inf")', "math.inf", "-math.inf", "np.nan", "1e308 * 10",
             "sp.nan", "sp.oo", "-sp.oo", "sp.zoo", 'np.float64("nan")', "math.nan * 2")

#: Unit strings: ones of the dimension of a stiffness (N/m), and ones no parameter may have.
GOOD_UNITS = ("kN/m", "N/mm", "MN/m", "N/m", "kg/s**2", "kN/mm")
BAD_UNITS = ("kN//m", "furlongz", "", " ", "nan", "inf", "N/m**nan", "1/0", "N/(m-m)", "0*N/m", "kN/m; import os",
             "N/m**inf", "__import__('os')", "kN/m=1", "N/m/0", "m**(1/0)", "kN/m**-nan", "1e999*N/m")


@st.composite
def bad_model_files(draw):
    """``(source, slot, value, expect_ok)``: :data:`MODEL_FILE` with one slot given an odd value.

    The slot is a number slot (a parameter default, a bound, an energy, element, load, matrix or
    output coefficient, a component quantity) given a non-finite number, or a unit slot (a
    parameter's unit, a component quantity's unit) given a unit string.  ``expect_ok`` is what
    the documented rules say: a non-finite number is refused anywhere but as a missing bound
    (``-inf`` as the low bound), a unit string is accepted when it is a unit (of a stiffness,
    where the slot needs one).
    """
    kind = draw(st.sampled_from(("number", "unit")))
    if kind == "number":
        slot = draw(st.sampled_from(("P", "B", "T", "E", "C", "L", "Q", "O")))
        value = draw(st.sampled_from(NONFINITE))
        expect_ok = slot == "B" and value in ('-float("inf")', "-math.inf", "-sp.oo")
    else:
        slot = draw(st.sampled_from(("U", "CU")))
        unit = draw(st.sampled_from(GOOD_UNITS + BAD_UNITS))
        value = repr(unit)
        expect_ok = unit in GOOD_UNITS
    fill = dict(MODEL_DEFAULTS)
    fill[slot] = value
    return MODEL_FILE.format(**fill), slot, value, expect_ok
