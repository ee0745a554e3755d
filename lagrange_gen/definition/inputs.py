"""The one input check: sampled or callable inputs on the output times, checked and stacked.

Every evaluator and simulator (:mod:`lagrange_gen.runtime.simulate`, :mod:`lagrange_gen.runtime.reference`)
takes its inputs through :func:`input_samples`, so a missing, unknown, mis-sized or non-finite
input gets the same message everywhere.
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from lagrange_gen.common.choices import INTERSAMPLE  # noqa: F401  (the modes' table; re-exported)
from lagrange_gen.common.errors import LagrangeGenError, SimulationError

__all__ = ["input_samples", "INTERSAMPLE", "DEFAULT_INTERSAMPLE", "check_intersample", "intersample_modes",
           "resample", "hold_coefficients", "piecewise_eval"]


def input_samples(names: Sequence[str], t: np.ndarray, inputs: Mapping[str, Any] | None,
                  model: str = "the model") -> np.ndarray:
    """Samples ``(nt, nw)`` of every input ``names`` on the times ``t``, checked.

    Parameters
    ----------
    names : sequence of str
        The model's input names, in the order of the columns.
    t : ndarray (nt,)
        The times.
    inputs : mapping or None
        ``{input name: samples on t, a constant, or callable(t)}`` for every input.
    model : str
        Model name, for the messages.

    Raises
    ------
    SimulationError
        If ``inputs`` is not a mapping, an input is missing or unknown, cannot be evaluated,
        has the wrong number of samples or holds NaN or infinite values.
    """
    names = list(names)
    listed = ", ".join(names) or "none"
    if inputs is not None and not isinstance(inputs, Mapping):
        raise SimulationError(f"inputs must be a dict {{input name: samples on t or callable(t)}}, got "
                              f"{type(inputs).__name__}; the inputs of {model!r} are {listed}")
    inputs = dict(inputs or {})
    extra = [k for k in inputs if k not in names]
    if extra:
        raise SimulationError(f"unknown input(s) {', '.join(map(repr, extra))} for model {model!r}; "
                              f"its inputs are {listed}")
    missing = [k for k in names if k not in inputs]
    if missing:
        raise SimulationError(f"inputs missing: {', '.join(missing)} (model {model!r} has inputs {listed})")
    t = np.asarray(t, dtype=float)
    Y = np.zeros((t.size, len(names)))
    for k, name in enumerate(names):
        v = inputs[name]
        try:
            y = np.asarray(v(t) if callable(v) else v, dtype=float)
        except LagrangeGenError:
            raise
        except Exception as exc:
            raise SimulationError(f"input {name!r}: cannot evaluate it on t ({type(exc).__name__}: {exc})") from None
        if y.ndim == 0:
            y = np.full(t.size, float(y))
        if y.shape != t.shape:
            raise SimulationError(f"input {name!r} has {y.size} samples (shape {y.shape}), but t has {t.size}")
        bad = ~np.isfinite(y)
        if bad.any():
            k0 = int(np.flatnonzero(bad)[0])
            raise SimulationError(f"input {name!r} contains NaN or infinite samples (first at t = {t[k0]})")
        Y[:, k] = y
    return Y


#: The inter-sample behaviour of a sampled input when none is given (MATLAB iddata's InterSample;
#: the modes are :data:`lagrange_gen.common.choices.INTERSAMPLE_MODES`: ``zoh`` holds each sample
#: until the next one, ``foh`` joins the samples by straight lines, ``spline`` by a not-a-knot cubic spline).
DEFAULT_INTERSAMPLE = "spline"


def check_intersample(mode: Any, where: str = "intersample") -> str:
    """The inter-sample behaviour ``mode`` in lower case, or a :class:`SimulationError` naming ``where``."""
    key = str(mode).strip().lower() if isinstance(mode, str) else None
    if key not in INTERSAMPLE:
        raise SimulationError(f"{where}: unknown inter-sample behaviour {mode!r}; use one of "
                              f"{', '.join(INTERSAMPLE)}")
    return key


def intersample_modes(names: Sequence[str], declared: Mapping[str, str] | None = None,
                      override: str | Mapping[str, str] | None = None) -> dict[str, str]:
    """``{input: mode}`` for every input ``names``: ``override`` (one mode for all, or by name) over
    ``declared`` (the model file's ``model.inputs(..., intersample=...)``) over ``spline``."""
    modes = {n: check_intersample((declared or {}).get(n, DEFAULT_INTERSAMPLE), f"input {n!r}") for n in names}
    if override is None:
        return modes
    if isinstance(override, Mapping):
        extra = [k for k in override if k not in modes]
        if extra:
            raise SimulationError(f"intersample: unknown input(s) {', '.join(map(repr, extra))}; the inputs are "
                                  f"{', '.join(names) or 'none'}")
        modes.update({k: check_intersample(v, f"input {k!r}") for k, v in override.items()})
        return modes
    mode = check_intersample(override)
    return {n: mode for n in names}


def resample(t: np.ndarray, y: np.ndarray, mode: str, s: np.ndarray) -> np.ndarray:
    """The input sampled as ``y`` on ``t`` (NaN: no sample there), reconstructed as ``mode``, at times ``s``.

    The one input resampler: ``simulate --inputs`` on output times other than the file's and the
    fit's multi-rate and delayed inputs (:class:`lagrange_gen.identify.sim.TrialInputs`) both call it.
    From the input's own samples ``(t_i, y_i)`` (the finite ones): ``zoh`` the last sample at or
    before ``s``, ``w(s) = y_k`` for ``t_k <= s < t_{k+1}``; ``foh`` straight lines between the
    samples, ``w(s) = y_k + (y_{k+1} - y_k) (s - t_k) / (t_{k+1} - t_k)``; ``spline`` the
    not-a-knot cubic spline through them (straight lines for two samples).  Before the first own
    sample the input holds its first value, after the last one its last value.

    Parameters
    ----------
    t : ndarray (n,)
        Sample times, strictly increasing.
    y : ndarray (n,)
        Samples; NaN where the input has no sample.
    mode : {"zoh", "foh", "spline"}
        The inter-sample behaviour (:data:`INTERSAMPLE`).
    s : ndarray
        Times to evaluate the reconstruction at.

    Returns
    -------
    ndarray
        The reconstruction at ``s`` (same shape).  Values too large to interpolate give
        infinities: callers check the result (and scipy's ``ValueError`` for unusable times).
    """
    from scipy.interpolate import CubicSpline  # scipy only when a spline is asked for

    y = np.asarray(y, dtype=float)
    ok = np.isfinite(y)
    tt, yy = np.asarray(t, dtype=float)[ok], y[ok]
    s = np.asarray(s, dtype=float)
    if mode == "zoh":
        return yy[np.clip(np.searchsorted(tt, s, side="right") - 1, 0, None)]
    if mode == "foh" or tt.size < 3:
        return np.interp(s, tt, yy)
    return CubicSpline(tt, yy)(np.clip(s, tt[0], tt[-1]))


def hold_coefficients(t: np.ndarray, y: np.ndarray, mode: str) -> np.ndarray:
    """Cubic-layout coefficients ``(nseg, 4)`` of a zero- or first-order hold of samples ``y`` on ``t``.

    On segment ``k`` (``t_k <= s < t_{k+1}``, ``dt = s - t_k``) the input is
    ``w = c0 dt^3 + c1 dt^2 + c2 dt + c3``: ``zoh`` ``w = y_k`` (``c = [0, 0, 0, y_k]``),
    ``foh`` ``w = y_k + (y_{k+1} - y_k) dt / (t_{k+1} - t_k)`` (``c = [0, 0, slope_k, y_k]``).
    """
    y = np.asarray(y, dtype=float)
    c = np.zeros((t.size - 1, 4))
    c[:, 3] = y[:-1]
    if mode == "foh":
        c[:, 2] = np.diff(y) / np.diff(t)
    elif mode != "zoh":
        raise SimulationError(f"hold_coefficients: {mode!r} is not a hold (zoh or foh)")
    return c


def piecewise_eval(t: np.ndarray, c: np.ndarray, seg: np.ndarray, tt: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value, rate and second rate of the piecewise cubic ``c`` (nseg, 4) at ``tt`` on segments ``seg``.

    ``seg`` names the segment of each time (the left one at a knot gives the left limit).
    """
    dt = tt - t[seg]
    cc = c[seg]
    w = ((cc[..., 0] * dt + cc[..., 1]) * dt + cc[..., 2]) * dt + cc[..., 3]
    wd = (3.0 * cc[..., 0] * dt + 2.0 * cc[..., 1]) * dt + cc[..., 2]
    wdd = 6.0 * cc[..., 0] * dt + 2.0 * cc[..., 1]
    return w, wd, wdd
