r"""Wheel and rail defects as contact inputs ``r(t)`` (m, positive down) under each wheel.

Every function returns samples of the irregularity that enters the contact penetration
``delta = z_w - w(x_c) - r`` of :mod:`.contact`: **positive down**, like the rest of
:mod:`lagrange_gen.track` (a dip or a flat opens the gap; a bump, which raises the rail
top, is negative).  Pass ``positive_down=False`` for the geometric height (positive up).

* :func:`flat_depth`: depth of a wheel flat of length ``L_f`` on a wheel of radius ``R``,
  ``d = L_f^2 / (16 R)`` (Zhai's value for the rounded flat; ``form="chord"`` gives the
  geometric sagitta of a fresh flat, ``L_f^2 / (8 R)``).
* :func:`wheel_flat`: the flat under the contact once per wheel revolution
  (period ``2 pi R / V``), either *rounded* (haversine) ``r = d/2 (1 - cos(2 pi s / L_f))`` or
  *sharp* (the chord's parabolic gap, slope discontinuities at the edges)
  ``r = d (1 - (2 s / L_f - 1)^2)``, for ``0 <= s <= L_f`` the rolled distance into the flat.
* :func:`dipped_joint`: a rail joint dipped by ``depth`` over ``length``, ``"cosine"``
  (``depth/2 (1 + cos(2 pi (x - x_j)/length))``) or ``"v"`` (linear on each side).
* :func:`bump`: the bump of seed 003, height ``y = H sin(pi v (t - tau) / L_b)`` for
  ``0 <= t - tau <= L_b / v``, delayed per axle by ``tau = xi / v`` (:func:`axle_delays`).

Random irregularities come from :func:`lagrange_gen.track.random_profile` and
:func:`lagrange_gen.track.vehicle_inputs`; add their samples to these.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from lagrange_gen.common.numbers import finite
from lagrange_gen.track._validation import TrackError

__all__ = ["flat_depth", "wheel_flat", "dipped_joint", "bump", "axle_delays"]


def _num(name: str, value, *, positive: bool = True, allow_zero: bool = False) -> float:
    v = finite(value, name, TrackError)
    if positive and (v < 0 or (v == 0 and not allow_zero)):
        raise TrackError(f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {v!r}")
    return v


def _times(t) -> np.ndarray:
    try:
        ta = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise TrackError("defect times t must be an array of numbers (s)") from None
    if not np.all(np.isfinite(ta)):
        raise TrackError("defect times t must be finite")
    return ta


def flat_depth(length: float, radius: float, form: str = "rounded") -> float:
    """Depth (m) of a wheel flat of ``length`` (m) on a wheel of ``radius`` (m).

    ``form="rounded"``: ``L_f^2 / (16 R)`` (Zhai); ``form="chord"``: ``L_f^2 / (8 R)``, the
    sagitta of the chord of a fresh flat.
    """
    Lf = _num("wheel flat length L_f (m)", length)
    R = _num("wheel radius R (m)", radius)
    if Lf >= 2 * R:
        raise TrackError(f"wheel flat length L_f = {Lf:g} m must be shorter than the wheel diameter {2 * R:g} m")
    if form == "rounded":
        return Lf * Lf / (16.0 * R)
    if form == "chord":
        return Lf * Lf / (8.0 * R)
    raise TrackError(f"flat_depth form must be 'rounded' or 'chord', got {form!r}")


def wheel_flat(t, speed: float, radius: float, length: float, *, depth: float | None = None,
               shape: str = "rounded", t_first: float = 0.0, repeat: bool = True,
               positive_down: bool = True) -> np.ndarray:
    """Irregularity samples of a wheel flat under its contact (m).

    Parameters
    ----------
    t : array
        Times (s).
    speed : float
        Vehicle speed ``V`` (m/s), > 0.
    radius, length : float
        Wheel radius ``R`` and flat length ``L_f`` (m).
    depth : float, optional
        Flat depth (m); default :func:`flat_depth` ``(L_f, R)`` = ``L_f^2/(16 R)``.
    shape : {"rounded", "sharp"}
        Haversine ``d/2 (1 - cos 2 pi s/L_f)`` or parabolic chord gap ``d (1 - (2 s/L_f - 1)^2)``.
    t_first : float
        Time (s) at which the flat's leading edge first reaches the contact.
    repeat : bool
        Repeat once per revolution (period ``2 pi R / V``).
    positive_down : bool
        Sign convention of the result (default positive down: the flat opens the gap).
    """
    ta = _times(t)
    V = _num("wheel_flat speed V (m/s)", speed)
    R = _num("wheel radius R (m)", radius)
    Lf = _num("wheel flat length L_f (m)", length)
    if Lf >= 2 * math.pi * R:
        raise TrackError(f"wheel flat length L_f = {Lf:g} m is not shorter than the wheel's circumference "
                         f"2 pi R = {2 * math.pi * R:.4g} m (R = {R:g} m): the wheel would be 'in the flat' all the time; "
                         f"check the length and the radius (both in m)")
    d = flat_depth(Lf, R) if depth is None else _num("wheel flat depth (m)", depth)
    if d >= R:
        raise TrackError(f"wheel flat depth {d:g} m is not smaller than the wheel radius R = {R:g} m")
    if shape not in ("rounded", "sharp"):
        raise TrackError(f"wheel_flat shape must be 'rounded' or 'sharp', got {shape!r}")
    s = V * (ta - _num("wheel_flat t_first (s)", t_first, positive=False))
    if repeat:
        s = np.where(s >= 0, np.mod(s, 2 * math.pi * R), s)
    inside = (s >= 0) & (s <= Lf)
    u = np.clip(s / Lf, 0.0, 1.0)
    prof = 0.5 * d * (1 - np.cos(2 * math.pi * u)) if shape == "rounded" else d * (1 - (2 * u - 1) ** 2)
    r = np.where(inside, prof, 0.0)
    return r if positive_down else -r


def dipped_joint(t, speed: float, x_joint: float, depth: float, length: float, *, x0: float = 0.0,
                 shape: str = "cosine", positive_down: bool = True) -> np.ndarray:
    """Irregularity samples of a dipped rail joint at ``x_joint`` seen by a wheel at ``x0 + V t`` (m).

    ``shape="cosine"``: ``depth/2 (1 + cos(2 pi (x - x_joint)/length))`` for
    ``|x - x_joint| <= length/2``; ``shape="v"``: ``depth (1 - 2 |x - x_joint| / length)``.
    """
    ta = _times(t)
    V = _num("dipped_joint speed V (m/s)", speed, allow_zero=True)
    D = _num("dipped joint depth (m)", depth)
    Lj = _num("dipped joint length (m)", length)
    xj = _num("dipped joint position x_joint (m)", x_joint, positive=False)
    if shape not in ("cosine", "v"):
        raise TrackError(f"dipped_joint shape must be 'cosine' or 'v', got {shape!r}")
    xi = _num("dipped_joint wheel start x0 (m)", x0, positive=False) + V * ta - xj
    inside = np.abs(xi) <= Lj / 2
    prof = 0.5 * D * (1 + np.cos(2 * math.pi * xi / Lj)) if shape == "cosine" else D * (1 - 2 * np.abs(xi) / Lj)
    r = np.where(inside, prof, 0.0)
    return r if positive_down else -r


def bump(t, speed: float, height: float, length: float, *, delay: float = 0.0, positive_down: bool = True) -> np.ndarray:
    """The bump of seed 003: height ``H sin(pi v (t - tau) / L_b)`` for ``0 <= t - tau <= L_b / v``.

    Returned positive down by default, i.e. ``-H sin(...)`` (a bump raises the rail top and
    closes the contact gap); ``positive_down=False`` gives the height itself.
    """
    ta = _times(t)
    v = _num("bump speed v (m/s)", speed)
    H = _num("bump height H (m)", height)
    Lb = _num("bump length L_b (m)", length)
    tau = _num("bump delay tau (s)", delay, positive=False)
    s = ta - tau
    y = np.where((s >= 0) & (s <= Lb / v), H * np.sin(math.pi * v * s / Lb), 0.0)
    return -y if positive_down else y


def axle_delays(offsets: Sequence[float], speed: float) -> np.ndarray:
    """Delays ``tau_j = xi_j / V`` (s) of wheels ``xi_j`` (m, >= 0) behind the leading one."""
    V = _num("axle_delays speed V (m/s)", speed)
    try:
        xi = np.asarray(offsets, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise TrackError(f"axle offsets must be numbers (m), got {offsets!r}") from None
    if not np.all(np.isfinite(xi)) or np.any(xi < 0):
        raise TrackError(f"axle offsets must be finite and >= 0 m (behind the leading wheel), got {xi.tolist()}")
    return xi / V
