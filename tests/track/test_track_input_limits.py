"""Track inputs that cannot be: a wheel flat longer than the wheel's circumference, and a run that
carries a moving contact past the rail's end (refused by lg.simulate itself, no check_run by hand).
"""
from __future__ import annotations

import numpy as np
import pytest

import lagrange_gen as lg
from lagrange_gen.common.errors import SimulationError
from lagrange_gen.track import EulerBernoulliRail, MovingContact, OneSidedLinear, wheel_flat
from lagrange_gen.track._validation import TrackError


def test_a_wheel_flat_longer_than_the_circumference_is_refused():
    with pytest.raises(TrackError, match=r"wheel flat length L_f = 4 m is not shorter than the wheel's circumference "
                                         r"2 pi R = 2.89 m"):
        wheel_flat(np.linspace(0, 1, 11), 20.0, 0.46, 4.0, depth=0.001)
    with pytest.raises(TrackError, match=r"depth 0.5 m is not smaller than the wheel radius"):
        wheel_flat(np.linspace(0, 1, 11), 20.0, 0.46, 0.05, depth=0.5)
    r = wheel_flat(np.linspace(0, 1, 1001), 20.0, 0.46, 0.05, depth=0.001)
    assert 0 < np.mean(r > 0) < 0.05                                   # in the flat ~ L_f / (2 pi R) of the time


@pytest.fixture(scope="module")
def wheel_on_rail():
    m = lg.Model("contact_end")
    rail = EulerBernoulliRail(length=10.0, n_modes=2, EI=6.625e6, mass=60.64).add_to(m)
    zw = m.coordinate("z_w")
    m.kinetic_energy += 900.0 / 2 * zw.diff(m.t) ** 2
    V = m.parameter("V", 3.0)
    MovingContact("c", rail, wheel=zw, x0=1.0, speed=V, law=OneSidedLinear(1e9)).add_to(m)
    return lg.build(lg.derive(m), jacobian=False)


@pytest.mark.slow
def test_a_run_past_the_rail_end_is_refused_by_simulate(wheel_on_rail):
    sys_ = wheel_on_rail
    with pytest.raises(SimulationError, match=r"contact 'c' leaves rail .* at t = 3 s, but the run lasts until t = 5 s"):
        lg.simulate(sys_, np.linspace(0.0, 5.0, 51))
    with pytest.raises(SimulationError, match=r"at t = 0.9 s, but the run lasts until t = 2 s"):
        lg.simulate(sys_, np.linspace(0.0, 2.0, 21), params={"V": 10.0})   # the run's speed counts
    res = lg.simulate(sys_, np.linspace(0.0, 2.0, 21))                      # 1 + 3*2 = 7 m < 10 m
    assert np.all(np.isfinite(res.q))
