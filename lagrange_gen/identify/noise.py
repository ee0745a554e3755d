"""A noise model for the significance tests: prediction-error whitening of an output-error residual.

The fit is output error: the simulated outputs against the measured ones, and the report's
NRMSE is that simulation error.  Its residual is not white: a slow model error integrates
(a position record simulated open loop), so neighbouring samples are far from independent.
An F test that counts every sample as independent would call any slow improvement certain;
one that counts an "effective" few from the autocorrelation (Bartlett) is so weak on such a
record that a real effect fails it, and a Bonferroni count over the library then makes every
added kind raise the bar for the others.

System-identification practice (the prediction-error method with a noise model, as in
Box-Jenkins structures) tests on the *innovations* instead: the residual ``e`` of the model is
described as coloured noise ``e = H(q) w``, ``w`` white, with ``H = 1 / A(q)`` an
autoregressive model ``A(q) = 1 + a_1 q^-1 + ... + a_p q^-p`` per record and channel; ``A(q) e``
is then (nearly) white and has as many independent samples as it has samples.  A candidate's
gain is judged on the whitened residuals of both models, with the noise model of the larger
one (its residual is the noise when the candidate is real; when it is not, both residuals
are the same noise): ``F = ((|A e_0|^2 - |A e_1|^2) / m) / (|A e_1|^2 / (n - k))``.

The order ``p`` of each filter is chosen by BIC (Yule-Walker, Levinson-Durbin) up to
:data:`AR_MAX`; white residuals get ``p = 0`` and the test is the plain F test.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal, stats

__all__ = ["AR_MAX", "NoiseModel", "ar_fit", "f_test"]

#: the highest order of an autoregressive whitening filter (per record and channel)
AR_MAX = 30


def ar_fit(e: np.ndarray, max_order: int = AR_MAX) -> np.ndarray:
    """Autoregressive whitening filter ``[1, a_1, ..., a_p]`` of a series, order by BIC.

    Yule-Walker equations on the biased autocorrelation, solved for every order up to
    ``min(max_order, N // 20)`` by the Levinson-Durbin recursion; the order minimising
    ``N ln sigma_p^2 + p ln N`` (``sigma_p^2`` the one-step prediction error variance) is kept.

    Parameters
    ----------
    e : ndarray, shape (N,)
        The series (its mean is removed).
    max_order : int
        Highest order tried.

    Returns
    -------
    ndarray
        The filter's coefficients, ``a[0] = 1`` (``[1.0]`` for a white or constant series).
    """
    e = np.asarray(e, dtype=float)
    e = e - e.mean()
    N = e.size
    pmax = int(min(max_order, N // 20))
    r0 = float(e @ e) / max(N, 1)
    if pmax < 1 or not r0 > 0 or not np.isfinite(r0):
        return np.ones(1)
    f = np.fft.rfft(e, 2 * N)
    ac = np.fft.irfft(f * np.conj(f))[: pmax + 1] / N
    a = np.ones(1)
    err = ac[0]
    best, best_bic = a.copy(), N * np.log(err)
    for p in range(1, pmax + 1):
        k = -(ac[p] + a[1:] @ ac[p - 1:0:-1]) / err if a.size > 1 else -ac[1] / err
        if not np.isfinite(k) or abs(k) >= 1.0:
            break
        a = np.concatenate([a, [0.0]])
        a = a + k * a[::-1]
        err *= (1.0 - k * k)
        if not err > 0:
            break
        bic = N * np.log(err) + p * np.log(N)
        if bic < best_bic:
            best, best_bic = a.copy(), bic
    return best


@dataclass
class NoiseModel:
    """Whitening filters ``A(q)`` per (record, channel) block of a stacked weighted residual.

    Attributes
    ----------
    sizes : list of (int, int)
        ``(channels, samples)`` of each record, in the residual's stacking order
        (record by record, channel by channel).
    filters : list of ndarray
        One filter ``[1, a_1, ..., a_p]`` per record and channel, in the same order.
    """

    sizes: list
    filters: list

    @classmethod
    def fit(cls, sizes: list, r: np.ndarray, max_order: int = AR_MAX) -> "NoiseModel":
        """The noise model of residual ``r`` (stacked as ``sizes`` says): one BIC-ordered AR filter per block."""
        filters = [ar_fit(b, max_order) for b in _split(sizes, np.asarray(r, dtype=float))]
        return cls(list(sizes), filters)

    @property
    def n(self) -> int:
        """Number of whitened samples (each block loses its filter's first ``p`` samples)."""
        out, i = 0, 0
        for nch, N in self.sizes:
            for _ in range(nch):
                out += N - (self.filters[i].size - 1)
                i += 1
        return int(out)

    @property
    def orders(self) -> list:
        """The order ``p`` of each block's filter."""
        return [f.size - 1 for f in self.filters]

    def whiten(self, v: np.ndarray) -> np.ndarray:
        """``A(q) v`` block by block (``v`` of shape ``(n_obs,)`` or ``(n_obs, m)``), start-up samples dropped."""
        v = np.asarray(v, dtype=float)
        out = []
        for a, seg in zip(self.filters, _split(self.sizes, v)):
            p = a.size - 1
            out.append(signal.lfilter(a, [1.0], seg, axis=0)[p:] if p else seg)
        return np.concatenate(out, axis=0)


def _split(sizes: list, v: np.ndarray) -> list:
    """The (record, channel) segments of a stacked vector or matrix (rows = observations)."""
    out, off = [], 0
    for nch, N in sizes:
        for _ in range(nch):
            out.append(v[off: off + N])
            off += N
    if off != v.shape[0]:
        raise ValueError(f"residual of {v.shape[0]} values does not match the records' {off} samples x channels")
    return out


def f_test(rss0: float, rss1: float, m: int, n: int, k: int) -> tuple[float, float]:
    """F test of a gain ``rss0 - rss1`` for ``m`` added parameters on ``n`` samples, ``k`` estimated in all.

    ``F = ((rss0 - rss1) / m) / (rss1 / (n - k))`` against ``F(m, n - k)``; returns ``(F, p)``.
    """
    m = max(int(m), 1)
    dof = max(n - k, 1)
    gain = max(rss0 - rss1, 0.0)
    fst = (gain / m) / max(rss1 / dof, 1e-300)
    return float(fst), float(stats.f.sf(fst, m, dof))
