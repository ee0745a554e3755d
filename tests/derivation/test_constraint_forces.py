"""Constraint forces as outputs: model.output(name, model.constraint_force(c))."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import lagrange_gen as lg

from _constrained_models import hoop_bead, surface_particle

R, M, G, OMEGA = 0.4, 0.05, 9.81, 4.0


@pytest.mark.slow
def test_bead_on_a_rotating_hoop():
    """Cartesian bead held on a spinning hoop by two constraints (one time-dependent): the polar angle
    against theta'' = sin(theta) (Omega^2 cos(theta) - g/R), and both multipliers against their closed
    forms: lambda_sphere = -m (R theta'^2 + R Omega^2 sin^2 theta + g cos theta) / (2 R) (the radial
    force is 2 R lambda) and lambda_plane = 2 m R Omega cos(theta) theta' (the Coriolis force)."""
    s = lg.build(lg.derive(hoop_bead(OMEGA)))
    th0, w0 = 1.0, 0.5
    y0 = [R * np.sin(th0), 0.0, -R * np.cos(th0), R * np.cos(th0) * w0, R * np.sin(th0) * OMEGA, R * np.sin(th0) * w0]
    t = np.linspace(0.0, 3.0, 301)
    r = lg.simulate(s, t, y0=y0, rtol=1e-11, atol=1e-12)

    def f(_t, z):
        return [z[1], np.sin(z[0]) * (OMEGA ** 2 * np.cos(z[0]) - G / R)]

    ref = solve_ivp(f, (0, 3), [th0, w0], t_eval=t, rtol=1e-12, atol=1e-13, method="DOP853")
    th, w = ref.y
    rho = r.q[0] * np.cos(OMEGA * t) + r.q[1] * np.sin(OMEGA * t)  # signed distance from the axis, in the hoop
    assert np.abs(np.arctan2(rho, -r.q[2]) - th).max() < 1e-8
    # the bead stays in the turning hoop's plane
    assert np.abs(-r.q[0] * np.sin(OMEGA * t) + r.q[1] * np.cos(OMEGA * t)).max() < 1e-10
    lam1 = -M * (R * w ** 2 + R * OMEGA ** 2 * np.sin(th) ** 2 + G * np.cos(th)) / (2 * R)
    lam2 = 2 * M * R * OMEGA * np.cos(th) * w
    assert np.abs(r.outputs["lam_sphere"] - lam1).max() < 1e-7 * np.abs(lam1).max()
    assert np.abs(r.outputs["lam_plane"] - lam2).max() < 1e-7 * np.abs(lam2).max()


@pytest.mark.slow
def test_normal_force_of_a_particle_in_a_bowl():
    """Frictionless particle in z = a (x^2 + y^2) / 2: N = m (g + a |v_h|^2) / sqrt(1 + a^2 (x^2 + y^2))."""
    a, m, g = 0.8, 0.7, 9.81
    s = lg.build(lg.derive(surface_particle(a)))
    x0 = 0.3
    t = np.linspace(0.0, 4.0, 401)
    r = lg.simulate(s, t, y0=[x0, 0.0, a * x0 ** 2 / 2, 0.0, 0.9, 0.0], rtol=1e-11, atol=1e-12)
    x, y = r.q[0], r.q[1]
    xd, yd = r.qd[0], r.qd[1]
    N = m * (g + a * (xd ** 2 + yd ** 2)) / np.sqrt(1 + a ** 2 * (x ** 2 + y ** 2))
    assert np.abs(r.outputs["N1"] - N).max() < 1e-8 * N.max()
    assert np.abs(r.outputs["lam1"] - r.outputs["N1"] / np.sqrt(1 + a ** 2 * (x ** 2 + y ** 2))).max() < 1e-12
    # energy conserved: the normal force does no work
    E = m * (xd ** 2 + yd ** 2 + r.qd[2] ** 2) / 2 + m * g * r.q[2]
    assert np.ptp(E) < 1e-9
    assert np.abs(r.constraint_residuals["contact1"]).max() < 1e-10
