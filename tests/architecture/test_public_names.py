"""The public names of the fixed interfaces (``../shared/design/*.md``) resolve after the regrouping into wings.

The design notes use ``import lagrange_gen as lg`` with ``lg.<function>``, and ``from lagrange_gen import
Model, track, ride, components``; these must keep working whatever the package's inner layout.
"""
from __future__ import annotations

import importlib

import pytest

import lagrange_gen as lg

FRONT_DOOR = ["Model", "load_model", "derive", "decouple", "build", "simulate", "linearize", "modes",
              "critical_speed", "sweep", "export_fmu", "LagrangeGenError", "ModelError", "DerivationError",
              "BuildError", "SimulationError", "DataError", "__version__"]
MODULE_NAMES = {
    "track": ["EulerBernoulliRail", "FiniteElementRail", "DiscreteSupports", "ContactGeometry", "RailProfile",
              "WheelProfile"],
    "ride": ["nadal", "weighting"],
    "components": ["DryFriction"],
}


@pytest.mark.parametrize("name", FRONT_DOOR)
def test_front_door_name(name):
    assert getattr(lg, name) is not None
    assert name in dir(lg)


@pytest.mark.parametrize("module", sorted(MODULE_NAMES))
def test_from_lagrange_gen_import_module(module):
    mod = importlib.import_module("lagrange_gen")
    ns: dict = {}
    exec(f"from lagrange_gen import {module}", ns)  # the design notes' own spelling
    assert ns[module] is getattr(mod, module)
    for attr in MODULE_NAMES[module]:
        assert callable(getattr(ns[module], attr)), f"{module}.{attr}"


def test_functions_are_functions_not_modules():
    """``lg.build``, ``lg.derive`` and ``lg.sweep`` are the functions (no module of the same name shadows them)."""
    import types

    for name in ("build", "derive", "sweep", "simulate", "modes"):
        assert isinstance(getattr(lg, name), types.FunctionType), name
