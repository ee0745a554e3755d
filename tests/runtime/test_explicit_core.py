"""The plain-C explicit integrators (templates/integrator_core.c.j2) against a line-by-line NumPy
statement of the same methods on the same compiled right-hand side: Dormand-Prince 5(4) with Hairer's
step control and dense output, and the classical RK4 on a fixed step.  Step, evaluation and rejection
counts must be identical and the states equal to round-off: moving the methods (Cython to C, a new
caller such as the FMU) must not change what they compute."""
from __future__ import annotations

import numpy as np
import pytest

from lagrange_gen.runtime.simulate import spline_coefficients

pytestmark = pytest.mark.slow  # compiles two models

A = [[], [0.2], [3 / 40, 9 / 40], [44 / 45, -56 / 15, 32 / 9],
     [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729],
     [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]]
C = [0.0, 0.2, 0.3, 0.8, 8 / 9, 1.0]
B = [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]
E = [71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40]
D = [-12715105075 / 11282082432, 0.0, 87487479700 / 32700410799, -10690763975 / 1880347072,
     701980252875 / 199316789632, -1453857185 / 822651844, 69997945 / 29380423]


class Rhs:
    """x' = F(t, x) of a compiled module with its inputs on cubic-spline coefficients (as the core reads them)."""

    def __init__(self, system, tb, cf):
        self.mod, self.p, self.tb, self.nw = system.module, system.defaults, tb, len(system.inputs)
        self.cf = cf.reshape(-1, self.nw, 4) if self.nw else cf
        self.nfev = 0

    def __call__(self, t, x):
        self.nfev += 1
        if self.nw:
            i = int(np.clip(np.searchsorted(self.tb, t, side="right") - 1, 0, len(self.tb) - 2))
            c, dt = self.cf[i], t - self.tb[i]
            w = ((c[:, 0] * dt + c[:, 1]) * dt + c[:, 2]) * dt + c[:, 3]
            wd = (3.0 * c[:, 0] * dt + 2.0 * c[:, 1]) * dt + c[:, 2]
            wdd = 6.0 * c[:, 0] * dt + 2.0 * c[:, 1]
        else:
            w = wd = wdd = np.zeros(0)
        return self.mod.rhs(float(t), np.ascontiguousarray(x), self.p, w, wd, wdd)


def _norm(e, y0, y1, rtol, atol):
    return np.sqrt(np.mean((e / (atol + rtol * np.maximum(np.abs(y0), np.abs(y1)))) ** 2))


def dopri5(f, tout, y0, rtol, atol):
    """DOPRI5 (Hairer's control: fac = err^0.17 / facold^0.04, clamped to [0.1, 5] / 0.9) with dense output."""
    n, t, tend = len(y0), tout[0], tout[-1]
    X = np.empty((len(tout), n))
    X[0] = y = np.array(y0, float)
    k1 = f(t, y)
    hmax = tend - t
    sk = atol + rtol * np.abs(y)
    d0, d1 = np.sqrt(np.mean((y / sk) ** 2)), np.sqrt(np.mean((k1 / sk) ** 2))
    h0 = min(1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1, hmax)
    d2 = np.sqrt(np.mean(((f(t + h0, y + h0 * k1) - k1) / sk) ** 2)) / h0
    h1 = max(1e-6, h0 * 1e-3) if max(d1, d2) <= 1e-15 else (0.01 / max(d1, d2)) ** (1 / 5)
    h = min(100 * h0, h1, hmax)
    facold, reject, j, nsteps, nrej = 1e-4, False, 1, 0, 0
    while j < len(tout):
        last = t + 1.01 * h >= tend
        if last:
            h = tend - t
        k = [k1]
        for s in range(1, 6):
            k.append(f(t + C[s] * h, y + h * sum(a * kk for a, kk in zip(A[s], k))))
        y1 = y + h * sum(b * kk for b, kk in zip(B, k))
        k.append(f(t + h, y1))
        err = _norm(h * sum(e * kk for e, kk in zip(E, k)), y, y1, rtol, atol)
        fac11 = err ** 0.17
        fac = max(0.1, min(5.0, fac11 / facold ** 0.04 / 0.9))
        hnew = h / fac
        if err <= 1.0:
            facold, nsteps = max(err, 1e-4), nsteps + 1
            ydiff = y1 - y
            bspl = h * k1 - ydiff
            r = (y, ydiff, bspl, ydiff - h * k[6] - bspl, h * sum(d * kk for d, kk in zip(D, k)))
            while j < len(tout) and (tout[j] <= t + h or last):
                th = (tout[j] - t) / h
                X[j] = r[0] + th * (r[1] + (1 - th) * (r[2] + th * (r[3] + (1 - th) * r[4])))
                j += 1
            if last:
                X[-1] = y1
                break
            t, y, k1 = t + h, y1, k[6]
            hnew = min(hnew, hmax)
            if reject:
                hnew = min(hnew, h)
            reject = False
        else:
            hnew, reject, nrej = h / min(5.0, fac11 / 0.9), True, nrej + 1
        h = hnew
    return X, nsteps, nrej


def rk4(f, tout, y0, dt):
    """Classical RK4 with ceil(span / dt) equal steps between consecutive output times."""
    X = np.empty((len(tout), len(y0)))
    X[0] = y = np.array(y0, float)
    nsteps = 0
    for j in range(len(tout) - 1):
        m = max(1, int(np.ceil((tout[j + 1] - tout[j]) / dt - 1e-9)))
        h = (tout[j + 1] - tout[j]) / m
        for s in range(m):
            t = tout[j] + s * h
            a = f(t, y)
            b = f(t + 0.5 * h, y + 0.5 * h * a)
            c = f(t + 0.5 * h, y + 0.5 * h * b)
            d = f(t + h, y + h * c)
            y = y + h / 6.0 * (a + 2.0 * b + 2.0 * c + d)
            nsteps += 1
        X[j + 1] = y
    return X, nsteps


def _compiled(system, code, t, y0, tb, cf, rtol=1e-6, atol=1e-8, dt=0.0):
    X = np.empty((t.size, system.nx))
    out = system.module.integrate(code, t, np.asarray(y0, float), system.defaults, tb, cf, rtol, atol, 0.0, 0.0,
                                  dt, 10 ** 6, np.full(system.nx, 1e8), X)
    assert out[0] == 0, out
    return X, out


CASES = {"double_pendulum": ([1.2, -0.4, 0.0, 0.5], None), "quarter_car": ([0.01, 0.0, 0.0, 0.0], 1.7)}


@pytest.mark.parametrize("key", sorted(CASES))
@pytest.mark.parametrize("rtol,atol", [(1e-6, 1e-8), (1e-10, 1e-12)])
def test_compiled_dopri5_is_the_method(key, rtol, atol, systems):
    s = systems(key)
    y0, om = CASES[key]
    t = np.linspace(0.0, 2.0, 41)
    Y = (0.02 * np.sin(om * 2 * np.pi * t))[:, None] if om else np.zeros((t.size, 0))
    tb, cf = spline_coefficients(t, Y, s.module)
    X, out = _compiled(s, 1, t, y0, tb, cf, rtol, atol)
    f = Rhs(s, tb, cf)
    Xp, nsteps, nrej = dopri5(f, t, y0, rtol, atol)
    assert (out[4], out[5], out[7]) == (nsteps, f.nfev, nrej)  # steps, evaluations, rejections
    assert nsteps > 20
    np.testing.assert_allclose(X, Xp, rtol=0, atol=1e-12 * np.max(np.abs(Xp)))


@pytest.mark.parametrize("key", sorted(CASES))
def test_compiled_rk4_is_the_method(key, systems):
    s = systems(key)
    y0, om = CASES[key]
    t = np.linspace(0.0, 1.0, 11)
    Y = (0.02 * np.sin(om * 2 * np.pi * t))[:, None] if om else np.zeros((t.size, 0))
    tb, cf = spline_coefficients(t, Y, s.module)
    X, out = _compiled(s, 0, t, y0, tb, cf, dt=7e-3)
    f = Rhs(s, tb, cf)
    Xp, nsteps = rk4(f, t, y0, 7e-3)
    assert (out[4], out[5]) == (nsteps, f.nfev) and nsteps == 10 * 15
    np.testing.assert_allclose(X, Xp, rtol=0, atol=1e-12 * np.max(np.abs(Xp)))
