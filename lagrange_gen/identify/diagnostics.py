"""Warnings about what a fit can and cannot tell: too few samples, a record that does not fit the
model's time scales, parameters at a bound or not determined by the outputs.

Each check returns plain sentences; :func:`~lagrange_gen.identify.search.identify` logs them
(``warning: ...``) and the report lists them (``report.json`` ``warnings``, ``report.md``).
"""
from __future__ import annotations

import numpy as np
import scipy.linalg

from lagrange_gen.identify.fit import FitResult, Setup

__all__ = ["modal_rates", "record_warnings", "time_scale_warnings", "fit_warnings", "MIN_OBS_PER_ESTIMATE"]

#: fewer measured values (samples x channels) than this many per estimated quantity (free parameters
#: and initial states) leave the estimate to the bounds and the start
MIN_OBS_PER_ESTIMATE = 10


def modal_rates(M: np.ndarray, C: np.ndarray, K: np.ndarray) -> np.ndarray:
    """Magnitudes |lambda| (1/s) of the finite, non-zero eigenvalues of ``M q'' + C q' + K q = 0``.

    The generalised eigenproblem of the first-order form ``[[0, I], [-K, -C]] x = lambda
    [[I, 0], [0, M]] x`` (a singular ``M``, from half degrees of freedom, gives infinite
    eigenvalues, which are dropped; so are rigid-body zeros).

    Note: a small local helper (``eom.M/C/K`` via ``scipy.linalg.eig``); once
    ``lagrange_gen.runtime.linear`` owns the first-order matrix, route this through it.
    """
    n = M.shape[0]
    if n == 0 or not (np.all(np.isfinite(M)) and np.all(np.isfinite(C)) and np.all(np.isfinite(K))):
        return np.zeros(0)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])
    B = np.block([[np.eye(n), np.zeros((n, n))], [np.zeros((n, n)), M]])
    try:
        lam = scipy.linalg.eig(A, B, right=False)
    except (np.linalg.LinAlgError, ValueError):
        return np.zeros(0)
    mag = np.abs(lam[np.isfinite(lam)])
    mag = mag[mag < 1e12]
    if not mag.size or mag.max() == 0:
        return np.zeros(0)
    return np.sort(mag[mag > 1e-9 * mag.max()])


def record_warnings(setup: Setup, res: FitResult, p_declared: np.ndarray) -> list[str]:
    """Warnings on the records against the free parameters and the declared model's time scales."""
    out = []
    n_obs = setup.n_samples * len(setup.channels)
    if n_obs < MIN_OBS_PER_ESTIMATE * res.n_params:
        out.append(f"too few samples for the free parameters: {setup.n_samples} sample(s) x {len(setup.channels)} "
                   f"channel(s) = {n_obs} measured values for {res.n_params} estimated quantities "
                   f"({res.n_theta} free parameters and the initial states); at least "
                   f"{MIN_OBS_PER_ESTIMATE} values per estimated quantity are needed for the estimate to rest on "
                   f"the data rather than on the start and the bounds")
    return out + time_scale_warnings(setup, setup.records, p_declared)


def time_scale_warnings(setup: Setup, records, p_declared: np.ndarray, what: str = "record") -> list[str]:
    """Records that are shorter than the slowest time constant or sampled slower than the fastest mode.

    Both mean, most often, a time column that is not in seconds (milliseconds give a record 1000
    times too long and a sampling 1000 times too slow).  ``what`` names the kind of record
    (``"record"``, ``"validation record"``).
    """
    out: list[str] = []
    try:
        M, C, K = setup.sim.linear_matrices(p_declared)
        rates = modal_rates(M, C, K)
    except Exception:  # noqa: BLE001 - a model without a usable linearisation: nothing to check
        rates = np.zeros(0)
    if not rates.size:
        return out
    slow, fast = 1.0 / rates[0], rates[-1]
    for rec in records:
        T = float(rec.t[-1] - rec.t[0])
        dt = float(np.median(np.diff(rec.t)))
        if T < slow:
            out.append(f"{what} {rec.path!r} lasts {T:.4g} s, shorter than the model's slowest time constant "
                       f"({slow:.4g} s, from the eigenvalues of its linearisation at the declared values): the "
                       f"record cannot show the slow dynamics; check the time unit of column 't' (seconds)")
        if fast * dt > np.pi:
            out.append(f"{what} {rec.path!r} is sampled every {dt:.4g} s, slower than the model's fastest mode "
                       f"({fast / (2 * np.pi):.4g} Hz needs a sample at least every {np.pi / fast:.4g} s): that "
                       f"mode is aliased; check the time unit of column 't' (seconds)")
    return out


def fit_warnings(res: FitResult, what: str) -> list[str]:
    """Warnings on a fit's parameters: not determined by the outputs, or ended at a bound."""
    out = []
    for n in res.unidentifiable:
        out.append(f"{what}: parameter {n!r} is unidentifiable: the measured outputs do not determine it (it does "
                   f"not change them, or only together with other parameters); its value is no estimate (one that "
                   f"changes no output keeps its start) and its standard error is reported as infinite. Fix it or "
                   f"measure a channel it affects")
    for n, (side, b) in res.at_bound.items():
        out.append(f"{what}: parameter {n!r} ended at its {side} bound ({b:.6g}): the data pull it beyond the "
                   f"range allowed; the value is not an estimate")
    if "simulation budget" in res.message:
        out.append(f"{what}: stopped before convergence: {res.message}; the equations turned stiff at these "
                   f"values (the estimates are the last accepted point)")
    return out
