"""The one registry helper (lagrange_gen.common.registry) and the four registries built on it."""
from __future__ import annotations

import sys
import textwrap

import pytest

from lagrange_gen.common.errors import ModelError
from lagrange_gen.common.registry import Registry, import_modules


class _Entry:
    def __init__(self, name: str, order: int = 0):
        self.name, self.order = name, order
        self.__name__ = f"Entry_{name}"


def test_register_get_names_and_mapping():
    reg = Registry("widget")
    a, b = _Entry("alpha"), _Entry("beta")
    assert reg.register(a) is a
    reg.register(b)
    assert reg.get("alpha") is a and reg["beta"] is b
    assert reg.names() == ("alpha", "beta") and list(reg) == ["alpha", "beta"] and len(reg) == 2
    assert "alpha" in reg and "gamma" not in reg
    assert dict(reg.items()) == {"alpha": a, "beta": b}
    assert reg.get("gamma", None) is None
    assert reg.register(a) is a and len(reg) == 2  # the same object again: nothing changes


def test_unknown_name_says_which_registry_what_it_holds_and_the_closest():
    reg = Registry("widget")
    reg.register(_Entry("hertz"))
    reg.register(_Entry("polach"))
    with pytest.raises(ModelError, match=r"^unknown widget 'herz'; available: hertz, polach \(did you mean 'hertz'\?\)$"):
        reg.get("herz")
    with pytest.raises(ModelError, match=r"^unknown widget 'zzz'; available: hertz, polach$"):
        reg.get("zzz")
    with pytest.raises(ModelError, match="unknown widget"):
        reg.get(["not", "hashable"])
    with pytest.raises(KeyError):
        reg["herz"]
    with pytest.raises(LookupError, match="unknown gadget 'x'; available: none"):
        Registry("gadget", error=TypeError, unknown=LookupError).get("x")


def test_duplicates_names_and_checks_refused():
    reg = Registry("widget", identifier=True)
    reg.register(_Entry("alpha"))
    with pytest.raises(ModelError, match=r"widget name 'alpha' is used twice \(Entry_alpha, Entry_alpha\)"):
        reg.register(_Entry("alpha"))
    with pytest.raises(ModelError, match="lower-case identifier, got 'Bad-Name'"):
        reg.register(_Entry("Bad-Name"))
    with pytest.raises(ModelError, match="name must be a non-empty string, got None"):
        Registry("widget").register(object())
    other = Registry("gadget", exclusive=(reg,))
    with pytest.raises(ModelError, match="gadget name 'alpha' is already used by the widget Entry_alpha"):
        other.register(_Entry("alpha"))

    def no_beta(obj):
        if obj.name == "beta":
            raise TypeError("no beta here")
    checked = Registry("widget", check=no_beta, error=TypeError)
    with pytest.raises(TypeError, match="no beta here"):
        checked.register(_Entry("beta"))
    assert "beta" not in checked


def test_order_make_pop_and_named_decorator():
    reg = Registry("widget", order=lambda name, e: (e[1].order, name), make=lambda o: ("made", o))
    z, a = _Entry("zeta", order=1), _Entry("alpha", order=5)
    reg.register(a)
    reg.register(z)
    assert reg.names() == ("zeta", "alpha")  # kept in (order, name), not registration order
    assert reg["zeta"] == ("made", z)
    deco = reg.register(name="other")
    assert deco(_Entry("ignored")).name == "ignored" and "other" in reg
    assert reg.pop("other")[0] == "made" and "other" not in reg
    assert reg.pop("missing", 7) == 7
    with pytest.raises(ModelError, match="unknown widget 'missing'"):
        reg.pop("missing")


def test_discover_imports_every_module_and_registers_by_attribute(tmp_path, monkeypatch):
    pkg = tmp_path / "lg_test_regpkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "one.py").write_text(textwrap.dedent('''
        class A:
            name = "a"
        ENTRY = A
    '''))
    (pkg / "two.py").write_text("ENTRY = None\n")
    (pkg / "_private.py").write_text("raise RuntimeError('never imported')\n")
    (pkg / "skipped.py").write_text("raise RuntimeError('never imported either')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        import lg_test_regpkg

        reg = Registry("thing")
        mods = reg.discover("lg_test_regpkg", lg_test_regpkg.__path__, skip=("skipped",), attribute="ENTRY")
        assert [m.__name__ for m in mods] == ["lg_test_regpkg.one", "lg_test_regpkg.two"]
        assert reg.names() == ("one",) and reg["one"].name == "a"
        assert [m.__name__ for m in import_modules("lg_test_regpkg", lg_test_regpkg.__path__, ("skipped",))] == \
            ["lg_test_regpkg.one", "lg_test_regpkg.two"]
    finally:
        for name in [m for m in sys.modules if m.startswith("lg_test_regpkg")]:
            sys.modules.pop(name)


def test_the_four_registries_are_registries_and_keep_their_public_names():
    from lagrange_gen import components as comp
    from lagrange_gen.identify import effects
    from lagrange_gen.runtime import evaluators

    assert isinstance(comp.LAWS, Registry) and comp.available() == comp.LAWS.names() == tuple(sorted(comp.LAWS))
    assert isinstance(comp.COMPONENTS, Registry) and comp.available_components() == comp.COMPONENTS.names()
    assert comp.get("hertz") is comp.Hertz is comp.LAWS["hertz"]
    with pytest.raises(ModelError, match="did you mean 'hertz'"):
        comp.get("herz")
    with pytest.raises(ModelError, match="unknown component 'berg_air_sprng'.*did you mean 'berg_air_spring'"):
        comp.get_component("berg_air_sprng")
    assert isinstance(effects.KINDS, Registry)
    kinds = list(effects.KINDS.values())
    assert [(k.order, k.name) for k in kinds] == sorted((k.order, k.name) for k in kinds)
    assert {"coulomb_friction", "input_delay"} <= set(effects.KINDS)
    with pytest.raises(ModelError, match="unknown effect kind 'colomb_friction'.*did you mean 'coulomb_friction'"):
        effects.KINDS.get("colomb_friction")
    coulomb = type(effects.KINDS["coulomb_friction"])
    assert effects.register(coulomb) is coulomb and len(effects.KINDS) == len(kinds)  # the same class again: no-op

    class Again(coulomb):
        short = "again"
    with pytest.raises(TypeError, match=r"effect kind name 'coulomb_friction' is used twice \(CoulombFriction, Again\)"):
        effects.register(Again)
    assert isinstance(evaluators.EVALUATORS, Registry)
    assert evaluators.available() == {"compiled": evaluators.CompiledEvaluator, "numpy_eval": evaluators.NumpyEvaluator}
