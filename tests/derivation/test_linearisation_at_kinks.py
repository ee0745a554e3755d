"""The linearisation at a kink (Max/Min/Abs/Piecewise at q = 0): one-sided derivatives.

A two-sided FlangeContact of zero clearance is the linear spring ``k y``; eom.K and lg.modes must
hold it (they held 0: 'one side of the corner').  Where the two sides differ (a one-sided
contact at zero clearance, ``|y|``) the linearisation is their mean, with a warning.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
import sympy as sp

import lagrange_gen as lg
from lagrange_gen import Model

K_FLANGE, MASS = 5e7, 100.0


def _flange(two_sided=True, clearance=0.0, law=None):
    m = Model("kink")
    t = m.t
    mw = m.parameter("mw", MASS)
    y = m.coordinates("y")
    m.kinetic_energy = mw * y.diff(t) ** 2 / 2
    m.element("fl", deflection=y, force=law or lg.components.FlangeContact(k=K_FLANGE, clearance=clearance,
                                                                           two_sided=two_sided))
    return lg.derive(m)


def test_a_two_sided_contact_of_zero_clearance_is_the_linear_spring():
    eom = _flange()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        K = float(eom.K[0, 0])
    assert K == pytest.approx(K_FLANGE)
    f = [md.frequency for md in lg.modes(eom)]
    assert f == pytest.approx([math.sqrt(K_FLANGE / MASS) / (2 * math.pi)], rel=1e-9)   # 112.54 Hz


def test_a_clearance_keeps_the_contact_out_of_the_linearisation():
    eom = _flange(clearance=0.008)
    assert eom.K[0, 0] == 0


def test_a_kink_with_different_sides_gives_their_mean_and_a_warning():
    with pytest.warns(UserWarning, match=r"lies on a kink of a non-smooth force .* K\[y, y\]: 5e\+07 from above, "
                                         r"0 from below; eom.K and eom.C hold the mean"):
        K = float(_flange(two_sided=False).K[0, 0])
    assert K == pytest.approx(K_FLANGE / 2)
    k = sp.Symbol("k")
    with pytest.warns(UserWarning, match=r"K\[y, y\]: 1000 from above, -1000 from below"):
        assert float(_flange(law=lambda d, v: 1000 * sp.Abs(d)).K[0, 0]) == 0.0


def test_a_symbolic_kink_stays_symbolic():
    m = Model("kinksym")
    t = m.t
    mw, kf = m.parameters(mw=MASS, kf=K_FLANGE)
    y = m.coordinates("y")
    m.kinetic_energy = mw * y.diff(t) ** 2 / 2
    m.element("fl", deflection=y, force=lg.components.FlangeContact(k=kf, clearance=0.0))
    eom = lg.derive(m)
    assert sp.simplify(eom.K[0, 0] - kf) == 0
    A = __import__("lagrange_gen.runtime.linear", fromlist=["x"]).linear_matrices(eom, {"kf": 2e7})[2]
    assert A[0, 0] == pytest.approx(2e7)
