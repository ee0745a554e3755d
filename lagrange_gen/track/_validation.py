"""Shared validation helpers, type aliases and random-number plumbing of :mod:`lagrange_gen.track`."""
from __future__ import annotations

import math
from typing import Sequence, Tuple, Union

import numpy as np

from lagrange_gen.common.errors import LagrangeGenError
from lagrange_gen.common.numbers import finite, finite_array

__all__ = ["TrackError"]


class TrackError(LagrangeGenError, ValueError):
    """A track-irregularity argument is invalid (bad band, spectrum, seed, profile...).

    A :class:`~lagrange_gen.common.errors.LagrangeGenError` like every error lagrange_gen raises on
    purpose, and a :class:`ValueError` as before, so existing ``except ValueError`` keeps working.
    """


ArrayLike = Union[float, Sequence[float], np.ndarray]
SeedLike = Union[None, int, np.random.Generator, np.random.SeedSequence]
Band = Tuple[float, float]

TWO_PI = 2.0 * math.pi


def _finite_scalar(name: str, value) -> float:
    return finite(value, name, TrackError, what="real number")


def _positive(name: str, value, unit: str = "") -> float:
    v = _finite_scalar(name, value)
    if v <= 0.0:
        raise TrackError(f"{name} must be > 0{(' ' + unit) if unit else ''}, got {v!r}")
    return v


def _nonnegative(name: str, value, unit: str = "") -> float:
    v = _finite_scalar(name, value)
    if v < 0.0:
        raise TrackError(f"{name} must be >= 0{(' ' + unit) if unit else ''}, got {v!r}")
    return v


def _as_1d(name: str, value, *, min_len: int = 1) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TrackError(f"{name} must be a 1-D array of real numbers") from None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise TrackError(f"{name} must be 1-D, got an array of shape {arr.shape}")
    if arr.size < min_len:
        raise TrackError(f"{name} must have at least {min_len} element(s), got {arr.size}")
    return finite_array(arr, name, TrackError)


def _check_time(t) -> np.ndarray:
    t = _as_1d("t", t, min_len=2)
    d = np.diff(t)
    if np.any(d <= 0.0):
        i = int(np.flatnonzero(d <= 0.0)[0])
        raise TrackError(
            "t must be strictly increasing; "
            f"t[{i}] = {t[i]!r} is followed by t[{i + 1}] = {t[i + 1]!r}"
        )
    return t


def _rng(seed: SeedLike) -> np.random.Generator:
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None or isinstance(seed, (int, np.integer, np.random.SeedSequence)):
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed < 0:
            raise TrackError(f"seed must be a non-negative integer, got {seed!r}")
        return np.random.default_rng(seed)
    raise TrackError(
        f"seed must be None, a non-negative int, a numpy SeedSequence or Generator, got {seed!r}"
    )


def _child_rngs(seed: SeedLike, n: int) -> list:
    """``n`` independent generators derived from one seed (stable order)."""
    if isinstance(seed, np.random.Generator):
        ss = np.random.SeedSequence(seed.integers(0, 2**63 - 1, size=4).tolist())
    elif isinstance(seed, np.random.SeedSequence):
        ss = seed
    else:
        _rng(seed)  # validates
        ss = np.random.SeedSequence(seed)
    return [np.random.default_rng(c) for c in ss.spawn(n)]
