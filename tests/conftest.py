"""Shared fixtures: small models, built once per test session into one temporary build directory.

Compiled-module tests share the cache: ``LAGRANGE_GEN_BUILD_DIR`` points to one session-wide
temporary directory, and every distinct model is built once (session-scoped fixtures).
Golden files of the emitted code are refreshed with ``pytest --update-golden`` or
``LAGRANGE_GEN_UPDATE_GOLDEN=1``.
"""
from __future__ import annotations

import os

# one BLAS thread per test process, unless the caller chose: the suite runs one xdist worker per core, and
# OpenBLAS's own threads then compete with the other worker (a quarter-car fit: 38.8 s with 2 threads,
# 30.5 s with 1, alone on 2 cores). Set before numpy loads here, and inherited by the workers.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import pytest  # noqa: E402
import sympy as sp  # noqa: E402

import lagrange_gen as lg  # noqa: E402


def pytest_addoption(parser):
    parser.addoption("--update-golden", action="store_true", default=False,
                     help="rewrite tests/golden/ from the current code generator")


@pytest.fixture(scope="session")
def update_golden(request) -> bool:
    return bool(request.config.getoption("--update-golden")) or os.environ.get("LAGRANGE_GEN_UPDATE_GOLDEN") == "1"


@pytest.fixture(scope="session", autouse=True)
def lg_build_dir(tmp_path_factory):
    """One build directory for the whole session (set before any build), shared by xdist workers."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        # pytest-xdist: the workers of one run share one build folder and one translation cache
        # (each worker's base temp is a sibling under the run's own folder); concurrent builds of
        # one module serialise on the build's own lock
        root = tmp_path_factory.getbasetemp().parent
        d, translations = root / "lg_build", root / "lg_translations"
        d.mkdir(exist_ok=True)
        translations.mkdir(exist_ok=True)
    else:
        d = tmp_path_factory.mktemp("lg_build")
        translations = tmp_path_factory.mktemp("lg_translations")
    # the Cython translation cache too: the suite neither reads nor fills the user's ~/.cache
    saved = {k: os.environ.get(k) for k in ("LAGRANGE_GEN_BUILD_DIR", "LAGRANGE_GEN_CACHE_DIR")}
    os.environ["LAGRANGE_GEN_BUILD_DIR"] = str(d)
    os.environ["LAGRANGE_GEN_CACHE_DIR"] = str(translations)
    yield d
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


# ------------------------------------------------------------------ models
def oscillator_model() -> lg.Model:
    """One mass on a spring and damper over a base input w (smallest model; golden file)."""
    m = lg.Model("lg_oscillator")
    t = m.t
    mass, k, c = m.parameters(mass=2.0, k=800.0, c=3.0)
    z = m.coordinates("z")
    w = m.input("w")
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2
    m.element("spring", deflection=z - w, stiffness=k, damping=c)
    m.output("acc", z.diff(t, 2))
    return m


def quarter_car_model() -> lg.Model:
    """Quarter car with a cubic tyre law and a road input (nonlinear f, constant diagonal M)."""
    m = lg.Model("lg_quarter_car")
    t = m.t
    mb, mw, ks, cs, kt, k3 = m.parameters(mb=300.0, mw=40.0, ks=2.0e4, cs=1500.0, kt=2.0e5, k3=1.0e7)
    zb, zw = m.coordinates("z_b z_w")
    w = m.input("w")
    m.kinetic_energy = (mb * zb.diff(t) ** 2 + mw * zw.diff(t) ** 2) / 2
    m.element("susp", deflection=zb - zw, stiffness=ks, damping=cs)
    m.element("tyre", deflection=zw - w, stiffness=kt, force=lambda d, v: k3 * d ** 3)
    m.output("acc_body", zb.diff(t, 2))
    m.output("f_susp", m.force_of("susp"))
    return m


def double_pendulum_model() -> lg.Model:
    """Undamped planar double pendulum (state-dependent, full mass matrix)."""
    m = lg.Model("lg_double_pendulum")
    t = m.t
    m1, m2, l1, l2, g = m.parameters(m1=1.0, m2=0.7, l1=1.0, l2=0.8, g=9.81)
    th1, th2 = m.coordinates("th1 th2")
    x1, y1 = l1 * sp.sin(th1), -l1 * sp.cos(th1)
    x2, y2 = x1 + l2 * sp.sin(th2), y1 - l2 * sp.cos(th2)
    m.kinetic_energy = (m1 * (x1.diff(t) ** 2 + y1.diff(t) ** 2) + m2 * (x2.diff(t) ** 2 + y2.diff(t) ** 2)) / 2
    m.potential_energy = g * (m1 * y1 + m2 * y2)
    m.output("y_tip", y2)
    return m


def chain_model() -> lg.Model:
    """Damped linear 3-mass chain, no inputs (exact solution by the matrix exponential)."""
    m = lg.Model("lg_chain")
    t = m.t
    m1, m2, m3, k1, k2, k3, c1, c2 = m.parameters(m1=1.0, m2=2.0, m3=1.5, k1=100.0, k2=60.0, k3=80.0, c1=0.8, c2=0.5)
    q1, q2, q3 = m.coordinates("q1 q2 q3")
    m.kinetic_energy = (m1 * q1.diff(t) ** 2 + m2 * q2.diff(t) ** 2 + m3 * q3.diff(t) ** 2) / 2
    m.element("s1", deflection=q1, stiffness=k1, damping=c1)
    m.element("s2", deflection=q2 - q1, stiffness=k2, damping=c2)
    m.element("s3", deflection=q3 - q2, stiffness=k3)
    return m


def half_dof_model(nonlinear: bool = True) -> lg.Model:
    """Mass on a spring, in parallel with a spring in series with a damper (massless node: half DOF).

    ``nonlinear=False``: the linear variant (a plain viscous orifice, no force output), an LTI
    model whose forcing depends on the base rate w' through the damper.
    """
    m = lg.Model("lg_half_dof" if nonlinear else "lg_maxwell_lti")
    t = m.t
    mass, k, kr, cr, c0 = m.parameters(mass=5.0, k=2000.0, kr=1500.0, cr=60.0, c0=2.0)
    z, zh = m.coordinates("z z_h")
    w = m.input("w")
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2
    m.element("main", deflection=z - w, stiffness=k, damping=c0)
    m.element("relax", deflection=z - zh, stiffness=kr)
    if not nonlinear:
        m.element("orifice", deflection=zh - w, damping=cr)
        m.output("acc", z.diff(t, 2))
        return m
    m.element("orifice", deflection=zh - w, damping=cr, force=lambda d, v: 3.0e4 * d ** 3 + 100.0 * d ** 2 * v)
    m.output("acc", z.diff(t, 2))
    m.output("f_orifice", m.force_of("orifice"))
    return m


def contact_model() -> lg.Model:
    """A ball dropping onto stiff, damped ground contact (one-sided Piecewise law): stiff."""
    m = lg.Model("lg_contact")
    t = m.t
    mass, g, kc, cc = m.parameters(mass=1.0, g=9.81, kc=1.0e9, cc=3.0e4)
    z = m.coordinates("z")
    m.kinetic_energy = mass * z.diff(t) ** 2 / 2
    m.potential_energy = mass * g * z
    m.element("ground", deflection=-z, force=lambda d, v: sp.Piecewise((kc * d + cc * v, d > 0), (0, True)))
    m.output("f_ground", m.force_of("ground"))
    return m


MODELS = {
    "oscillator": oscillator_model,
    "quarter_car": quarter_car_model,
    "double_pendulum": double_pendulum_model,
    "chain": chain_model,
    "half_dof": half_dof_model,
    "contact": contact_model,
}

_eoms: dict = {}
_systems: dict = {}


def eom_of(key: str):
    """The EOM of MODELS[key] (derived once per session)."""
    if key not in _eoms:
        _eoms[key] = lg.derive(MODELS[key]())
    return _eoms[key]


def system_of(key: str, **kw):
    """The built System of MODELS[key] (built once per session and settings)."""
    k = (key, tuple(sorted(kw.items())))
    if k not in _systems:
        _systems[k] = lg.build(eom_of(key), **kw)
    return _systems[k]


@pytest.fixture(scope="session")
def systems():
    """Accessor: ``systems("quarter_car", cse=False)`` -> System (shared within the session)."""
    return system_of


@pytest.fixture(scope="session")
def eoms():
    """Accessor: ``eoms("chain")`` -> EOM."""
    return eom_of
